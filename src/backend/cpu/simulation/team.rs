//! [`Simulation::advance_to`] on a stepping team ([`crate::backend::cpu::team`]).
//!
//! Each of the team's threads runs the whole step loop. Per step:
//!
//! 1. element pass: work items of [`ELEMENTS_PER_ITEM`] elements;
//!    barrier (forces and new internal variables complete);
//! 2. node pass: work items of [`NODES_PER_ITEM`] nodes; barrier (u, v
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
use crate::model::SolverError;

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
        let model = &self.model;
        let n_elements = model.n_elements;
        let n_nodes = model.n_nodes;
        let stride = model.history_stride();
        let per = model.obstacles.len().max(1);
        let element_items = n_elements.div_ceil(ELEMENTS_PER_ITEM);
        let node_items = n_nodes.div_ceil(NODES_PER_ITEM);
        let safety = model.time_step.safety;

        // The two internal-variable buffers: a pass reads `cur` and
        // writes the other, and `cur` flips after each element pass.
        let (a, b) = (&mut self.internal, &mut self.internal_next);
        let prony = [
            SharedSlice::new(&mut a.prony),
            SharedSlice::new(&mut b.prony),
        ];
        let rates = [
            SharedSlice::new(&mut a.rates),
            SharedSlice::new(&mut b.rates),
        ];
        let forces = SharedSlice::new(&mut self.forces);
        let u = SharedSlice::new(&mut self.state.u);
        let v = SharedSlice::new(&mut self.state.v);
        let damping = SharedSlice::new(&mut self.state.damping_work);
        let stick = SharedSlice::new(&mut self.stick);
        let contact_k = &self.contact_k;

        let barrier = SpinBarrier::new(threads);
        let (element_work, node_work, stable_work) = (
            WorkItems::default(),
            WorkItems::default(),
            WorkItems::default(),
        );
        let inverted_at: Failure<InvertedElement> = Failure::new();
        let diverged_at: Failure<DivergedNode> = Failure::new();
        let critical: Mutex<(f64, usize)> = Mutex::new((f64::INFINITY, usize::MAX));

        /// What a thread knows of the run when it stops; the first
        /// thread's is written back.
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
        }
        let start = Clock {
            time: self.state.time,
            step: self.state.step,
            dt_previous: self.state.dt_previous,
            dt: self.dt,
            steps_since_check: self.steps_since_check,
            min_dt: self.stats.min_s,
            min_element: self.stats.min_element,
            max_dt: self.stats.max_s,
            cur: 0,
        };
        let leader_activation = &mut self.activation;

        let run = |leader: bool, activation: &mut Vec<f64>| -> (Clock, Result<(), SolverError>) {
            let _guard = PoisonOnPanic(&barrier);
            let mut c = start;
            while short_of(c.time, time) {
                let dt = c.dt.min(time - c.time);
                model.activations_at(c.time, activation);
                // 1. Element forces.
                {
                    let (read, write) = (c.cur, 1 - c.cur);
                    // SAFETY: the pass reads only buffer `read`, which no
                    // thread writes until after the barrier below.
                    let prev =
                        Internal::new(model, c.dt_previous, unsafe { prony[read].get() }, unsafe {
                            rates[read].get()
                        });
                    // SAFETY (all four): nodes' u and v are written only in
                    // the node pass, after the barrier.
                    let (u_all, v_all) = unsafe { (u.get(), v.get()) };
                    while let Some(i) = element_work.claim(element_items) {
                        let lo = i * ELEMENTS_PER_ITEM;
                        let hi = (lo + ELEMENTS_PER_ITEM).min(n_elements);
                        let (f_lo, f_hi) = (
                            model.fibre_offsets[lo] as usize,
                            model.fibre_offsets[hi] as usize,
                        );
                        // SAFETY: item i, and so these ranges of the
                        // forces and of buffer `write`, are this thread's
                        // alone in this pass.
                        let next = unsafe {
                            InternalMut {
                                prony: prony[write].range_mut(lo * stride, hi * stride),
                                rates: rates[write].range_mut(f_lo, f_hi),
                            }
                        };
                        let out = unsafe { forces.range_mut(lo, hi) };
                        if let Some(bad) = element_forces_range(
                            model, lo, u_all, v_all, activation, prev, next, out,
                        ) {
                            inverted_at.record(bad, |b| b.element);
                        }
                    }
                }
                barrier.wait();
                if leader {
                    // Nobody claims element or stable-step items until
                    // after the next barrier, nor reads `critical`.
                    element_work.reset();
                    stable_work.reset();
                    *critical.lock().unwrap_or_else(|p| p.into_inner()) =
                        (f64::INFINITY, usize::MAX);
                }
                if let Some(bad) = inverted_at.get() {
                    return (c, Err(inverted(model, bad, c.time, c.step, dt)));
                }
                c.cur = 1 - c.cur;
                // 2. Node update.
                {
                    let k = NodeFactors::new(model, node_step(c.time, c.step, c.dt_previous, dt));
                    // SAFETY: the forces were completed before the barrier
                    // and are written again only after the next one.
                    let forces_all = unsafe { forces.get() };
                    while let Some(i) = node_work.claim(node_items) {
                        let lo = i * NODES_PER_ITEM;
                        let hi = (lo + NODES_PER_ITEM).min(n_nodes);
                        // SAFETY: item i's nodes are this thread's alone in
                        // this pass, and each node's update reads only its
                        // own u, v and anchors.
                        let (un, vn, wn, an) = unsafe {
                            (
                                u.range_mut(lo, hi),
                                v.range_mut(lo, hi),
                                damping.range_mut(lo, hi),
                                stick.range_mut(lo * per, hi * per),
                            )
                        };
                        if let Some(bad) =
                            node_update_range(model, &k, forces_all, contact_k, lo, un, vn, wn, an)
                        {
                            diverged_at.record(bad, |b| b.node);
                        }
                    }
                }
                barrier.wait();
                if leader {
                    // Nobody claims node items until after the next
                    // element pass's barrier.
                    node_work.reset();
                }
                if let Some(bad) = diverged_at.get() {
                    return (c, Err(diverged(model, bad, c.time, c.step)));
                }
                c.time += dt;
                c.step += 1;
                c.dt_previous = dt;
                // 3. The stable time step, on check steps.
                if check_due(model, &mut c.steps_since_check) {
                    model.activations_at(c.time, activation);
                    // SAFETY: nobody writes u until the next node pass.
                    let u_all = unsafe { u.get() };
                    let mut mine = (f64::INFINITY, usize::MAX);
                    while let Some(i) = stable_work.claim(element_items) {
                        let lo = i * ELEMENTS_PER_ITEM;
                        let hi = (lo + ELEMENTS_PER_ITEM).min(n_elements);
                        for e in lo..hi {
                            let step = element_critical_step(model, e, u_all, activation);
                            mine = smaller(mine, (step, e));
                        }
                    }
                    {
                        let mut all = critical.lock().unwrap_or_else(|p| p.into_inner());
                        *all = smaller(*all, mine);
                    }
                    barrier.wait();
                    let (step, element) = *critical.lock().unwrap_or_else(|p| p.into_inner());
                    // As the step loop: an inverted element (no critical
                    // step) keeps the step, for the element pass to report.
                    if step.is_finite() && step > 0.0 {
                        c.dt = safety * step;
                        if c.dt < c.min_dt {
                            c.min_dt = c.dt;
                            c.min_element = Some(model.element_ids[element]);
                        }
                        c.max_dt = c.max_dt.max(c.dt);
                    }
                }
            }
            (c, Ok(()))
        };

        let (clock, result) = std::thread::scope(|s| {
            let run = &run;
            let helpers: Vec<_> = (1..threads)
                .map(|_| s.spawn(move || run(false, &mut Vec::new()).1))
                .collect();
            let mine = run(true, leader_activation);
            for h in helpers {
                // A helper that panicked has poisoned the barrier, and
                // the leader has panicked too; otherwise it stopped where
                // the leader did, for the same reason.
                if let Err(panic) = h.join() {
                    std::panic::resume_unwind(panic);
                }
            }
            mine
        });
        self.state.time = clock.time;
        self.state.step = clock.step;
        self.state.dt_previous = clock.dt_previous;
        self.dt = clock.dt;
        self.steps_since_check = clock.steps_since_check;
        self.stats.min_s = clock.min_dt;
        self.stats.min_element = clock.min_element;
        self.stats.max_s = clock.max_dt;
        if clock.cur == 1 {
            std::mem::swap(&mut self.internal, &mut self.internal_next);
        }
        result
    }
}
