//! [`Simulation::advance_to`] on a stepping team ([`crate::backend::cpu::team`]).
//!
//! Each of the team's threads runs the whole step loop. Per step:
//!
//! 1. element pass: work items of [`ELEMENTS_PER_ITEM`] elements;
//!    barrier (forces and new internal variables complete);
//! 2. node pass: work items of [`NODES_PER_ITEM`] nodes, each thread's
//!    largest new displacement merged under a lock; barrier (u, v
//!    complete);
//! 3. on a check step, the stable time step: work items of elements, each
//!    thread's minimum merged under a lock; barrier.
//!
//! The clock (t, n, dt and the check counter) and the activations are
//! evaluated by every thread alike from the same values, so they agree to
//! the bit without being shared; the first thread writes them back to the
//! simulation. An inverted element or a diverged node is recorded before
//! the barrier that ends its pass, and every thread stops after it.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

use super::{check_due, diverged, inverted, node_step, short_of, Simulation};
use crate::backend::cpu::passes::element_forces::{
    element_forces_range, Internal, InternalMut, InvertedElement,
};
use crate::backend::cpu::passes::node_update::{node_update_range, DivergedNode, NodeFactors};
use crate::backend::cpu::passes::stable_time_step::{element_critical_step, smaller};
use crate::backend::cpu::team::{PoisonOnPanic, SharedSlice, SpinBarrier, WorkItems};
use crate::model::state::{LargestDisplacement, MusclePeaks};
use crate::model::{DisplacementPeak, Model, SolverError};

/// Elements per work item of the element pass and the stable step: about
/// 10 us of work, the most one thread can be left waiting for at a barrier.
pub const ELEMENTS_PER_ITEM: usize = 64;
/// Nodes per work item of the node pass.
pub const NODES_PER_ITEM: usize = 256;

/// The lowest-numbered failure of a pass (an inverted element, a diverged
/// node) that any thread found. Read after every pass by every thread, so
/// the common answer, none, is one atomic load; the lock is taken only
/// when something failed.
struct Failure<T> {
    any: AtomicBool,
    lowest: Mutex<Option<T>>,
}

impl<T: Copy> Failure<T> {
    fn new() -> Failure<T> {
        Failure {
            any: AtomicBool::new(false),
            lowest: Mutex::new(None),
        }
    }

    /// Keeps `new` if it is the lowest so far by `index`.
    fn record(&self, new: T, index: impl Fn(&T) -> usize) {
        let mut lowest = self.lowest.lock().unwrap_or_else(|p| p.into_inner());
        if lowest.as_ref().is_none_or(|old| index(&new) < index(old)) {
            *lowest = Some(new);
        }
        self.any.store(true, Ordering::Relaxed);
    }

    /// The lowest failure recorded before the last barrier.
    fn get(&self) -> Option<T> {
        if !self.any.load(Ordering::Relaxed) {
            return None;
        }
        *self.lowest.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// What a thread knows of the run when it stops; the first thread's is
/// written back.
#[derive(Clone, Copy)]
struct Clock {
    time: f64,
    step: u64,
    dt_previous: f64,
    dt: f64,
    steps_since_check: u32,
    min_dt: f64,
    /// The element whose critical step set `min_dt`.
    min_element: Option<u64>,
    max_dt: f64,
    /// Whether the buffers were swapped an odd number of times.
    cur: usize,
    /// The largest displacement so far (kept by the first thread).
    peak: DisplacementPeak,
}

impl Clock {
    /// The simulation's clock as the call begins.
    fn of(sim: &Simulation) -> Clock {
        Clock {
            time: sim.state.time,
            step: sim.state.step,
            dt_previous: sim.state.dt_previous,
            dt: sim.dt,
            steps_since_check: sim.steps_since_check,
            min_dt: sim.stats.min_s,
            min_element: sim.stats.min_element,
            max_dt: sim.stats.max_s,
            cur: 0,
            peak: sim.peak,
        }
    }

    /// Takes `safety` times the team's smallest critical step `step` (of
    /// element index `element`) as the time step. As the step loop: an
    /// inverted element (no critical step) keeps the step, for the element
    /// pass to report.
    fn adopt_critical_step(&mut self, model: &Model, step: f64, element: usize) {
        if step.is_finite() && step > 0.0 {
            self.dt = model.time_step.safety * step;
            if self.dt < self.min_dt {
                self.min_dt = self.dt;
                self.min_element = Some(model.element_ids[element]);
            }
            self.max_dt = self.max_dt.max(self.dt);
        }
    }

    /// Writes the clock back to the simulation, with the internal-variable
    /// buffers the way round the last element pass left them.
    fn write_back(self, sim: &mut Simulation) {
        sim.state.time = self.time;
        sim.state.step = self.step;
        sim.state.dt_previous = self.dt_previous;
        sim.dt = self.dt;
        sim.steps_since_check = self.steps_since_check;
        sim.stats.min_s = self.min_dt;
        sim.stats.min_element = self.min_element;
        sim.stats.max_s = self.max_dt;
        sim.peak = self.peak;
        if self.cur == 1 {
            std::mem::swap(&mut sim.internal, &mut sim.internal_next);
        }
    }
}

/// What the threads of a stepping team share: the model, the simulation's
/// buffers (each pass writes disjoint ranges of them, claimed as work
/// items), the passes' work queues, the barrier between passes, the
/// failures found and the smallest critical step.
struct Team<'a> {
    model: &'a Model,
    /// The time to step to, s.
    until: f64,
    element_items: usize,
    node_items: usize,
    /// Prony history floats per element.
    stride: usize,
    /// Stick anchors per node: max(1, obstacles).
    per: usize,
    /// The two internal-variable buffers: a pass reads `cur` and
    /// writes the other, and `cur` flips after each element pass.
    prony: [SharedSlice<'a, f64>; 2],
    rates: [SharedSlice<'a, f64>; 2],
    forces: SharedSlice<'a, [[f64; 3]; 8]>,
    u: SharedSlice<'a, [f64; 3]>,
    v: SharedSlice<'a, [f64; 3]>,
    damping: SharedSlice<'a, f64>,
    stick: SharedSlice<'a, [f64; 3]>,
    contact_k: &'a [f64],
    /// The muscles' maxima, which the element pass keeps.
    muscle_peaks: &'a MusclePeaks,
    barrier: SpinBarrier,
    element_work: WorkItems,
    node_work: WorkItems,
    stable_work: WorkItems,
    inverted_at: Failure<InvertedElement>,
    diverged_at: Failure<DivergedNode>,
    /// The smallest critical step of a check step and its element index.
    critical: Mutex<(f64, usize)>,
    /// The largest new displacement of the node pass, merged over the
    /// threads (read and reset by the leader after the pass's barrier).
    largest: Mutex<LargestDisplacement>,
}

impl<'a> Team<'a> {
    /// A team of `threads` threads stepping `sim` to t = `until`, and the
    /// simulation's activation buffer, which the first thread uses.
    fn new(sim: &'a mut Simulation, until: f64, threads: usize) -> (Team<'a>, &'a mut Vec<f64>) {
        let Simulation {
            model,
            state,
            forces,
            internal: a,
            internal_next: b,
            activation,
            contact_k,
            stick,
            muscle_peaks,
            ..
        } = sim;
        let model: &'a Model = model;
        let team = Team {
            model,
            until,
            element_items: model.n_elements.div_ceil(ELEMENTS_PER_ITEM),
            node_items: model.n_nodes.div_ceil(NODES_PER_ITEM),
            stride: model.history_stride(),
            per: model.obstacles.len().max(1),
            prony: [
                SharedSlice::new(&mut a.prony),
                SharedSlice::new(&mut b.prony),
            ],
            rates: [
                SharedSlice::new(&mut a.rates),
                SharedSlice::new(&mut b.rates),
            ],
            forces: SharedSlice::new(forces),
            u: SharedSlice::new(&mut state.u),
            v: SharedSlice::new(&mut state.v),
            damping: SharedSlice::new(&mut state.damping_work),
            stick: SharedSlice::new(stick),
            contact_k,
            muscle_peaks,
            barrier: SpinBarrier::new(threads),
            element_work: WorkItems::default(),
            node_work: WorkItems::default(),
            stable_work: WorkItems::default(),
            inverted_at: Failure::new(),
            diverged_at: Failure::new(),
            critical: Mutex::new((f64::INFINITY, usize::MAX)),
            largest: Mutex::new(LargestDisplacement::default()),
        };
        (team, activation)
    }

    /// One thread's step loop from `start`: the three passes of each step,
    /// with the barriers between them. After each barrier the leader resets
    /// the work queues that nobody claims from until the next one, and
    /// every thread reads the pass's failures and stops alike.
    fn run(
        &self,
        leader: bool,
        start: Clock,
        activation: &mut Vec<f64>,
    ) -> (Clock, Result<(), SolverError>) {
        let model = self.model;
        let _guard = PoisonOnPanic(&self.barrier);
        let mut c = start;
        while short_of(c.time, self.until) {
            let dt = c.dt.min(self.until - c.time);
            model.activations_at(c.time, activation);
            // 1. Element forces.
            self.element_pass(c.cur, c.dt_previous, activation);
            self.barrier.wait();
            if leader {
                // Nobody claims element or stable-step items until
                // after the next barrier, nor reads `critical`.
                self.element_work.reset();
                self.stable_work.reset();
                *self.critical.lock().unwrap_or_else(|p| p.into_inner()) =
                    (f64::INFINITY, usize::MAX);
            }
            if let Some(bad) = self.inverted_at.get() {
                return (c, Err(inverted(model, bad, c.time, c.step, dt)));
            }
            c.cur = 1 - c.cur;
            // 2. Node update.
            let k = NodeFactors::new(model, node_step(c.time, c.step, c.dt_previous, dt));
            self.node_pass(&k);
            self.barrier.wait();
            if leader {
                // Nobody claims node items until after the next
                // element pass's barrier.
                self.node_work.reset();
            }
            if let Some(bad) = self.diverged_at.get() {
                return (c, Err(diverged(model, bad, c.time, c.step)));
            }
            c.time += dt;
            c.step += 1;
            c.dt_previous = dt;
            if leader {
                // Merged into again only in the next node pass, after the
                // next element pass's barrier.
                let mut largest = self.largest.lock().unwrap_or_else(|p| p.into_inner());
                c.peak.observe_largest(*largest, c.time);
                *largest = LargestDisplacement::default();
            }
            // 3. The stable time step, on check steps.
            if check_due(model, &mut c.steps_since_check) {
                model.activations_at(c.time, activation);
                self.stable_step_pass(activation);
                self.barrier.wait();
                let (step, element) = *self.critical.lock().unwrap_or_else(|p| p.into_inner());
                c.adopt_critical_step(model, step, element);
            }
        }
        (c, Ok(()))
    }

    /// The element pass: claims items of [`ELEMENTS_PER_ITEM`] elements
    /// until none are left; each item's forces and new internal variables
    /// (buffer `1 - cur`) from buffer `cur`, u and v. An inverted element is
    /// recorded. The caller then waits at the barrier.
    fn element_pass(&self, cur: usize, dt_previous: f64, activation: &[f64]) {
        let model = self.model;
        let n_elements = model.n_elements;
        let stride = self.stride;
        let (read, write) = (cur, 1 - cur);
        // SAFETY: the pass reads only buffer `read`, which no thread writes
        // until after the barrier that ends this pass.
        let prev = Internal::new(
            model,
            dt_previous,
            unsafe { self.prony[read].get() },
            unsafe { self.rates[read].get() },
        );
        // SAFETY (both): nodes' u and v are written only in the node pass,
        // after the barrier.
        let (u_all, v_all) = unsafe { (self.u.get(), self.v.get()) };
        while let Some(i) = self.element_work.claim(self.element_items) {
            let lo = i * ELEMENTS_PER_ITEM;
            let hi = (lo + ELEMENTS_PER_ITEM).min(n_elements);
            let (f_lo, f_hi) = (
                model.fibre_offsets[lo] as usize,
                model.fibre_offsets[hi] as usize,
            );
            // SAFETY: item i, and so these ranges of the forces and of
            // buffer `write`, are this thread's alone in this pass.
            let next = unsafe {
                InternalMut {
                    prony: self.prony[write].range_mut(lo * stride, hi * stride),
                    rates: self.rates[write].range_mut(f_lo, f_hi),
                }
            };
            let out = unsafe { self.forces.range_mut(lo, hi) };
            let peaks = Some(self.muscle_peaks);
            if let Some(bad) =
                element_forces_range(model, lo, u_all, v_all, activation, prev, next, peaks, out)
            {
                self.inverted_at.record(bad, |b| b.element);
            }
        }
    }

    /// The node pass: claims items of [`NODES_PER_ITEM`] nodes until none
    /// are left; each item's new u, v, damping work and stick anchors from
    /// the forces. A diverged node is recorded; the largest new
    /// displacement of this thread's items is merged into `largest`. The
    /// caller then waits at the barrier.
    fn node_pass(&self, k: &NodeFactors) {
        let (model, n_nodes, per) = (self.model, self.model.n_nodes, self.per);
        // SAFETY: the forces were completed before the barrier and are
        // written again only after the next one.
        let forces_all = unsafe { self.forces.get() };
        let mut mine = LargestDisplacement::default();
        while let Some(i) = self.node_work.claim(self.node_items) {
            let lo = i * NODES_PER_ITEM;
            let hi = (lo + NODES_PER_ITEM).min(n_nodes);
            // SAFETY: item i's nodes are this thread's alone in this pass,
            // and each node's update reads only its own u, v and anchors.
            let (un, vn, wn, an) = unsafe {
                (
                    self.u.range_mut(lo, hi),
                    self.v.range_mut(lo, hi),
                    self.damping.range_mut(lo, hi),
                    self.stick.range_mut(lo * per, hi * per),
                )
            };
            match node_update_range(model, k, forces_all, self.contact_k, lo, un, vn, wn, an) {
                Ok(largest) => mine = mine.merge(largest),
                Err(bad) => self.diverged_at.record(bad, |b| b.node),
            }
        }
        let mut all = self.largest.lock().unwrap_or_else(|p| p.into_inner());
        *all = all.merge(mine);
    }

    /// The stable time step: claims items of elements until none are left,
    /// and merges this thread's smallest critical step into `critical`
    /// under its lock. The team's smallest is read after the barrier that
    /// follows.
    fn stable_step_pass(&self, activation: &[f64]) {
        let (model, n_elements) = (self.model, self.model.n_elements);
        // SAFETY: nobody writes u until the next node pass.
        let u_all = unsafe { self.u.get() };
        let mut mine = (f64::INFINITY, usize::MAX);
        while let Some(i) = self.stable_work.claim(self.element_items) {
            let lo = i * ELEMENTS_PER_ITEM;
            let hi = (lo + ELEMENTS_PER_ITEM).min(n_elements);
            for e in lo..hi {
                let step = element_critical_step(model, e, u_all, activation);
                mine = smaller(mine, (step, e));
            }
        }
        let mut all = self.critical.lock().unwrap_or_else(|p| p.into_inner());
        *all = smaller(*all, mine);
    }
}

impl Simulation {
    /// Steps until t = `time` on a stepping team of `threads` threads (the
    /// caller's and `threads - 1` more; 0 is taken as 1), whatever the
    /// model's size: [`Simulation::advance_to`] with the thread count
    /// chosen. The results are the same to the bit as
    /// [`Simulation::step`]'s for any count.
    pub fn advance_to_with_threads(
        &mut self,
        time: f64,
        threads: usize,
    ) -> Result<(), SolverError> {
        let threads = threads.max(1);
        let start = Clock::of(self);
        let (clock, result) = {
            let (team, leader_activation) = Team::new(self, time, threads);
            let team = &team;
            std::thread::scope(|s| {
                let helpers: Vec<_> = (1..threads)
                    .map(|_| s.spawn(move || team.run(false, start, &mut Vec::new()).1))
                    .collect();
                let mine = team.run(true, start, leader_activation);
                for h in helpers {
                    // A helper that panicked has poisoned the barrier, and
                    // the leader has panicked too; otherwise it stopped where
                    // the leader did, for the same reason.
                    if let Err(panic) = h.join() {
                        std::panic::resume_unwind(panic);
                    }
                }
                mine
            })
        };
        clock.write_back(self);
        result
    }
}
