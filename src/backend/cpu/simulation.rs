//! The CPU simulation: the state, the time-step control and the step loop.

use super::passes::element_forces::{
    element_force, element_forces_observed, Internal, InternalState, InvertedElement,
};
use super::passes::element_outputs::{element_outputs, ElementOutput};
use super::passes::node_update::{
    external_force, gather_force, model_anchor_force, node_update_with_friction, DivergedNode,
    NodeStep,
};
use super::passes::stable_time_step::{first_time_step, stable_time_step};
use crate::model::state::MusclePeaks;
use crate::model::{DisplacementPeak, Energies, Model, SolverError, StepClock, TimeStepStats};
use crate::terms::contact::contact_stiffness;

mod team;

/// The node update's timing for the step from t(n) = `time` (step `step`,
/// the previous one `dt_previous` long) to t(n) + `dt`: D = dt / 2 at the
/// first step (from rest), (dt(n-1/2) + dt) / 2 after.
pub(crate) fn node_step(time: f64, step: u64, dt_previous: f64, dt: f64) -> NodeStep {
    let dt_velocity = if step == 0 {
        0.5 * dt
    } else {
        0.5 * (dt_previous + dt)
    };
    NodeStep {
        time,
        time_next: time + dt,
        dt,
        dt_velocity,
    }
}

/// Whether a run at t = `time` is still short of `target` (by more than
/// the rounding of the times summed so far): the step loops' condition.
fn short_of(time: f64, target: f64) -> bool {
    time < target - 1e-12 * target.abs().max(1e-9)
}

/// Counts a finished step toward the next check of the stable step
/// (every `check_interval` steps, none with a fixed dt): true, and the
/// count restarted, when one is due.
fn check_due(model: &Model, steps_since_check: &mut u32) -> bool {
    *steps_since_check += 1;
    let due = *steps_since_check >= model.time_step.check_interval
        && model.time_step.fixed_dt_s.is_none();
    if due {
        *steps_since_check = 0;
    }
    due
}

/// The error of an element pass that found `bad` inverted in the step
/// from t(n) = `time` (step `step`, `dt` long).
fn inverted(model: &Model, bad: InvertedElement, time: f64, step: u64, dt: f64) -> SolverError {
    SolverError::ElementInverted {
        element: model.element_ids[bad.element],
        time_s: time,
        step,
        jacobian: bad.jacobian,
        dt_s: dt,
    }
}

/// The error of a node update whose node `bad` diverged in the step from
/// t(n) = `time` (step `step`).
fn diverged(model: &Model, bad: DivergedNode, time: f64, step: u64) -> SolverError {
    SolverError::Diverged {
        node: model.node_ids[bad.node],
        time_s: time,
        step,
    }
}

/// The evolving state: u(n), v(n - 1/2) and the damping tally.
#[derive(Clone, Debug)]
pub struct State {
    /// t(n), s.
    pub time: f64,
    /// n.
    pub step: u64,
    /// Nodal displacements u(n), m.
    pub u: Vec<[f64; 3]>,
    /// Nodal velocities v(n - 1/2), m/s.
    pub v: Vec<[f64; 3]>,
    /// Damping work done so far at each node, J.
    pub damping_work: Vec<f64>,
    /// dt(n - 1/2), s (0 before the first step).
    pub dt_previous: f64,
}

/// A model with its state, advanced by explicit central differences. A
/// clone continues from the same state to the bit (the tracking's
/// perturbed runs branch from one state).
#[derive(Clone)]
pub struct Simulation {
    pub model: Model,
    pub state: State,
    forces: Vec<[[f64; 3]; 8]>,
    /// The internal variables as of the last element pass (the Prony
    /// history, `Model::history_stride()` floats per element, empty when
    /// the tissue is elastic; the fibres' contractile rates), and the
    /// buffers the next pass writes (swapped after it: ping-pong).
    internal: InternalState,
    internal_next: InternalState,
    activation: Vec<f64>,
    contact_k: Vec<f64>,
    /// Coulomb stick anchors, max(1, obstacles) per node (NaN: not in
    /// contact; see [`crate::terms::contact`]).
    stick: Vec<[f64; 3]>,
    dt: f64,
    steps_since_check: u32,
    stats: TimeStepStats,
    /// The largest displacement so far, checked after every step (by the
    /// node pass).
    peak: DisplacementPeak,
    /// Each muscle's largest von Mises strain and stress so far, kept by
    /// every step's element pass.
    muscle_peaks: MusclePeaks,
}

impl Simulation {
    /// Starts from rest. The first step is `safety` times the critical step
    /// of the undeformed mesh at the run's largest activation (or the fixed
    /// or initial step: [`first_time_step`]).
    pub fn new(model: Model) -> Result<Simulation, SolverError> {
        let n = model.n_nodes;
        let mut activation = Vec::new();
        model.activations_at(0.0, &mut activation);
        let (dt, element) = first_time_step(&model, model.max_activation(), &activation)?;
        let contact_k = model
            .mass
            .iter()
            .map(|&m| contact_stiffness(m, dt, model.contact.stiffness_factor))
            .collect();
        let state = State {
            time: 0.0,
            step: 0,
            // Prescribed nodes start at their motion's t = 0 position.
            u: model.initial_displacements(),
            v: vec![[0.0; 3]; n],
            damping_work: vec![0.0; n],
            dt_previous: 0.0,
        };
        let internal = InternalState::rest(&model);
        let mut peak = DisplacementPeak::default();
        peak.observe(&state.u, 0.0);
        Ok(Simulation {
            peak,
            muscle_peaks: MusclePeaks::new(model.n_elements, &model.muscle_sets),
            internal_next: internal.clone(),
            internal,
            forces: vec![[[0.0; 3]; 8]; model.n_elements],
            activation,
            contact_k,
            stick: vec![[f64::NAN; 3]; n * model.obstacles.len().max(1)],
            dt,
            steps_since_check: 0,
            stats: TimeStepStats {
                initial_s: dt,
                min_s: dt,
                max_s: dt,
                critical_element: model.element_ids[element],
                min_element: Some(model.element_ids[element]),
            },
            model,
            state,
        })
    }

    /// The step the next call to [`Simulation::step`] will take, s.
    pub fn time_step(&self) -> f64 {
        self.dt
    }

    pub fn time_step_stats(&self) -> TimeStepStats {
        self.stats
    }

    /// Where the run stands in time ([`StepClock`]).
    pub fn clock(&self) -> StepClock {
        StepClock {
            time_s: self.state.time,
            step: self.state.step,
            dt_previous_s: self.state.dt_previous,
            dt_s: self.dt,
            steps_since_check: self.steps_since_check,
            initial_dt_s: self.stats.initial_s,
        }
    }

    /// The largest displacement reached so far, checked after every step
    /// (and at the start).
    pub fn displacement_peak(&self) -> DisplacementPeak {
        self.peak
    }

    /// Each muscle's largest von Mises strain and stress so far (in the
    /// order of `Model::muscle_sets`): those of the state at the start of
    /// every step taken (its element pass), and of every state whose
    /// element outputs were read ([`Simulation::element_outputs`]).
    pub fn muscle_peaks(&self) -> &MusclePeaks {
        &self.muscle_peaks
    }

    /// Activation of each channel at the current time.
    pub fn activations(&self) -> &[f64] {
        &self.activation
    }

    /// One step of at most `max_dt` (to land on output times).
    pub fn step_at_most(&mut self, max_dt: f64) -> Result<(), SolverError> {
        let dt = self.dt.min(max_dt);
        let model = &self.model;
        let state = &mut self.state;
        model.activations_at(state.time, &mut self.activation);
        // The history was written at t(n-1) = t(n) - dt(n-1/2).
        if let Err(bad) = element_forces_observed(
            model,
            &state.u,
            &state.v,
            &self.activation,
            self.internal.view(model, state.dt_previous),
            self.internal_next.view_mut(),
            Some(&self.muscle_peaks),
            &mut self.forces,
        ) {
            return Err(inverted(model, bad, state.time, state.step, dt));
        }
        std::mem::swap(&mut self.internal, &mut self.internal_next);
        let step = node_step(state.time, state.step, state.dt_previous, dt);
        let largest = match node_update_with_friction(
            model,
            step,
            &self.forces,
            &self.contact_k,
            &mut state.u,
            &mut state.v,
            &mut state.damping_work,
            &mut self.stick,
        ) {
            Ok(largest) => largest,
            Err(bad) => return Err(diverged(model, bad, state.time, state.step)),
        };
        state.time += dt;
        state.step += 1;
        state.dt_previous = dt;
        self.peak.observe_largest(largest, state.time);
        if check_due(model, &mut self.steps_since_check) {
            model.activations_at(state.time, &mut self.activation);
            let (critical, element) = stable_time_step(model, &state.u, &self.activation);
            // An inverted element has no critical step (0): keep the step,
            // and let the next element pass report the inversion with the
            // step that led to it, as the GPU does.
            if critical.is_finite() && critical > 0.0 {
                self.dt = model.time_step.safety * critical;
                if self.dt < self.stats.min_s {
                    self.stats.min_s = self.dt;
                    self.stats.min_element = Some(model.element_ids[element]);
                }
                self.stats.max_s = self.stats.max_s.max(self.dt);
            }
        }
        Ok(())
    }

    /// One full step.
    pub fn step(&mut self) -> Result<(), SolverError> {
        self.step_at_most(f64::INFINITY)
    }

    /// Steps until t = `time` exactly (the last step is shortened).
    ///
    /// Called from outside the thread pool on a model large enough for
    /// parallel passes ([`crate::backend::cpu::parallel`]), the steps run
    /// on a stepping team of as many threads as the pool has (see
    /// [`crate::backend::cpu::team`]): the same results to the bit as
    /// [`Simulation::step`] repeated, without waking the pool twice per
    /// step. Inside the pool (a sweep's patterns, say) each step's passes
    /// use the pool as [`Simulation::step`] does.
    pub fn advance_to(&mut self, time: f64) -> Result<(), SolverError> {
        if !short_of(self.state.time, time) {
            return Ok(());
        }
        let threads = rayon::current_num_threads();
        if rayon::current_thread_index().is_none()
            && crate::backend::cpu::parallel(self.model.n_elements)
        {
            return self.advance_to_with_threads(time, threads);
        }
        while short_of(self.state.time, time) {
            let remaining = time - self.state.time;
            self.step_at_most(remaining)?;
        }
        Ok(())
    }

    /// [`Simulation::advance_to`], stopping early, between two steps, once
    /// `go_on` says no: the same steps to the bit while it says yes. It is
    /// asked before every step, except where [`Simulation::advance_to`]
    /// steps on a team (outside the thread pool, on a large model): there
    /// only before the call.
    pub fn advance_to_while(
        &mut self,
        time: f64,
        go_on: &dyn Fn() -> bool,
    ) -> Result<(), SolverError> {
        if rayon::current_thread_index().is_none()
            && crate::backend::cpu::parallel(self.model.n_elements)
        {
            return if go_on() {
                self.advance_to(time)
            } else {
                Ok(())
            };
        }
        while short_of(self.state.time, time) && go_on() {
            let remaining = time - self.state.time;
            self.step_at_most(remaining)?;
        }
        Ok(())
    }

    /// Element output fields at the current state, taken into the
    /// muscles' maxima ([`Simulation::muscle_peaks`]): the state a run ends
    /// in has no element pass of its own.
    pub fn element_outputs(&self, out: &mut Vec<ElementOutput>) {
        let mut act = Vec::new();
        self.model.activations_at(self.state.time, &mut act);
        element_outputs(
            &self.model,
            &self.state.u,
            &self.state.v,
            &act,
            self.internal_view(),
            out,
        );
        self.muscle_peaks.observe_outputs(out);
    }

    /// The viscoelastic internal variables as of the last element pass
    /// (empty when the tissue is elastic).
    pub fn history(&self) -> &[f64] {
        &self.internal.prony
    }

    /// The fibres' contractile rates as of the last element pass, 1/s (one
    /// per entry of `Model::fibres`; see [`crate::terms::fibre`]).
    pub fn contractile_rates(&self) -> &[f64] {
        &self.internal.rates
    }

    /// Every internal variable as of the last element pass.
    pub fn internal_state(&self) -> &InternalState {
        &self.internal
    }

    /// Replaces the internal variables (as the last element pass left
    /// them), e.g. with a GPU run's, sized as [`InternalState::rest`].
    pub fn set_internal_state(&mut self, internal: InternalState) {
        assert_eq!(internal.prony.len(), self.internal.prony.len());
        assert_eq!(internal.rates.len(), self.internal.rates.len());
        self.internal_next = internal.clone();
        self.internal = internal;
    }

    /// Element-local forces of element `e` at the current state, with the
    /// viscous stress of a trial update of its internal variables (nothing
    /// is stored).
    fn current_element_force(&self, e: usize, act: &[f64]) -> Result<[[f64; 3]; 8], f64> {
        let prev = self.internal_view().of(&self.model, e);
        let mut out = [[0.0; 3]; 8];
        element_force(
            &self.model,
            e,
            &self.state.u,
            &self.state.v,
            act,
            prev,
            None,
            None,
            &mut out,
        )?;
        Ok(out)
    }

    /// The internal variables as the last element pass left them, with
    /// the time since it ran.
    fn internal_view(&self) -> Internal<'_> {
        self.internal.view(&self.model, self.state.dt_previous)
    }

    /// Energies at t(n). The velocity is synchronised to t(n) with the
    /// half step of the update itself, v(n) = [v(n-1/2) + (D/2) f(n)/m] / (1 + alpha D/2)
    /// with D the last step, which costs one extra force evaluation.
    pub fn energies(&self) -> Energies {
        let model = &self.model;
        let state = &self.state;
        let mut act = Vec::new();
        model.activations_at(state.time, &mut act);
        let mut outputs = Vec::new();
        self.element_outputs(&mut outputs);
        let strain: f64 = outputs.iter().map(|o| o.strain_energy).sum();
        let hourglass: f64 = outputs.iter().map(|o| o.hourglass_energy).sum();
        let mut forces = vec![[[0.0; 3]; 8]; model.n_elements];
        for (e, f) in forces.iter_mut().enumerate() {
            if let Ok(fe) = self.current_element_force(e, &act) {
                *f = fe;
            }
        }
        let half = 0.5 * state.dt_previous;
        let alpha = model.solver.damping_alpha_per_s;
        let g = model.solver.gravity_m_s2;
        let poses = model.obstacle_poses(state.time);
        let mut kinetic = 0.0;
        let mut contact = 0.0;
        let mut gravity = 0.0;
        for n in 0..model.n_nodes {
            let m = model.mass[n];
            let (fe, ec) = external_force(model, &self.contact_k, &poses, n, state.u[n]);
            contact += ec;
            gravity -= m * (g[0] * state.u[n][0] + g[1] * state.u[n][1] + g[2] * state.u[n][2]);
            let c = model.node_constraint[n];
            let fi = gather_force(model, &forces, n);
            // The anchors' pull belongs in the synchronisation too.
            let fa = model_anchor_force(model, n, state.u[n], state.v[n], state.time);
            let fe = [fe[0] + fa[0], fe[1] + fa[1], fe[2] + fa[2]];
            let mut v2 = 0.0;
            for i in 0..3 {
                if (c.fixed_mask | c.motion_mask) & (1 << i) != 0 {
                    let vi = state.v[n][i];
                    v2 += vi * vi;
                    continue;
                }
                let vn = ((1.0 - 0.5 * alpha * half) * state.v[n][i] + half * (fi[i] + fe[i]) / m)
                    / (1.0 + 0.5 * alpha * half);
                v2 += vn * vn;
            }
            kinetic += 0.5 * m * v2;
        }
        Energies {
            kinetic_j: kinetic,
            strain_j: strain,
            hourglass_j: hourglass,
            contact_j: contact,
            gravity_potential_j: gravity,
            damping_work_j: state.damping_work.iter().sum(),
        }
    }

    /// The force the tissue exerts on a set of nodes (the sum of their
    /// gathered element forces at the current state), N. At equilibrium it
    /// is minus the reaction of the constraint that holds them.
    pub fn tissue_force_on(&self, nodes: &[u32]) -> [f64; 3] {
        let mut act = Vec::new();
        self.model.activations_at(self.state.time, &mut act);
        let mut total = [0.0; 3];
        for &n in nodes {
            let lo = self.model.node_offsets[n as usize] as usize;
            let hi = self.model.node_offsets[n as usize + 1] as usize;
            for &entry in &self.model.node_entries[lo..hi] {
                let e = (entry / 8) as usize;
                if let Ok(fe) = self.current_element_force(e, &act) {
                    let f = fe[(entry % 8) as usize];
                    for i in 0..3 {
                        total[i] += f[i];
                    }
                }
            }
        }
        total
    }

    /// The Coulomb stick anchors, max(1, obstacles) per node, node-major
    /// (NaN: not in contact with that obstacle); see [`crate::terms::contact`].
    pub fn stick_anchors(&self) -> &[[f64; 3]] {
        &self.stick
    }

    /// Current node positions x = X + u.
    pub fn positions(&self) -> Vec<[f64; 3]> {
        self.model
            .reference_positions
            .iter()
            .zip(&self.state.u)
            .map(|(x, u)| [x[0] + u[0], x[1] + u[1], x[2] + u[2]])
            .collect()
    }
}
