//! [`GpuSimulation`]: one model, B activation patterns, advanced together on
//! the GPU with the WGSL twins of the CPU passes.
//!
//! Time stepping follows [`crate::backend::cpu::Simulation`] exactly (same first
//! step, same check interval, same shortened last step), with one step size
//! shared by the batch: the smallest critical step over every element of
//! every live pattern. The CPU plans a block of steps (up to the next
//! critical-step check, at most [`MAX_BLOCK`]), writes their uniforms
//! (times, dt, D, the prescribed motions at t(n+1)) into one slot each of a
//! uniform buffer read at a dynamic offset, encodes two dispatches per step
//! and chunk (`element_forces`, `node_update`) and, at a check, one
//! `stable_time_step`; submits once; and reads back only the per-pattern
//! status words and the new critical step. Displacements and element
//! outputs are read back in bulk only when asked for.
//!
//! Internal variables (the Prony history of a viscoelastic tissue, the
//! fibres' contractile rates) live in ping-pong buffers of two halves, as
//! the CPU's two [`InternalState`]s: the element
//! pass of step n reads half n mod 2 and writes the other, with
//! h = t(n) - t(n-1) in the step's uniforms; the output pass reads the
//! half the last element pass wrote and stores nothing. The Coulomb stick
//! anchors of contact friction (one per node and obstacle, as the CPU's)
//! are updated in place by each node's own update in the node pass.

use super::buffers::{self, Chunk, Pipelines, SharedBuffers, MAX_BLOCK, SLOT, SPARE};
use super::layout::{self, StepParams};
use super::pack;
use super::shaders::Pass;
use super::{GpuContext, GpuError};
use crate::backend::cpu::passes::element_forces::InternalState;
use crate::backend::cpu::passes::element_outputs::{ElementOutput, ElementOutputGpu};
use crate::backend::cpu::passes::node_update::NodeStep;
use crate::backend::cpu::passes::stable_time_step::first_time_step;
use crate::model::{Model, SolverError, StepClock, TimeStepStats};
use crate::muscle_names::MuscleName;
use crate::terms::activation::ActivationCurve;

/// Threads per workgroup along x (WG in shaders/common/bindings.wgsl).
const WG: u32 = 64;

/// An activation pattern: muscles and their curves, as in
/// [`crate::model::ModelConfig::activations`].
pub type Pattern = Vec<(MuscleName, ActivationCurve)>;

/// Sizing of the batch.
#[derive(Clone, Debug, Default)]
pub struct BatchOptions {
    /// At most this many patterns per chunk (one set of buffers and one
    /// dispatch per pass each); `None`: as many as the adapter's
    /// max_storage_buffer_binding_size and max_buffer_size allow.
    pub max_chunk: Option<usize>,
}

/// One planned step.
#[derive(Clone, Copy, Debug)]
struct PlannedStep {
    time: f64,
    dt: f64,
    step: u64,
}

/// B patterns of one model on the GPU.
pub struct GpuSimulation {
    ctx: GpuContext,
    model: Model,
    patterns: usize,
    pipelines: std::sync::Arc<Pipelines>,
    chunks: Vec<Chunk>,
    shared: SharedBuffers,
    n_motions: usize,
    staging: Option<wgpu::Buffer>,
    time: f64,
    step: u64,
    dt_previous: f64,
    dt: f64,
    steps_since_check: u32,
    stats: TimeStepStats,
    errors: Vec<Option<SolverError>>,
    /// Dispatches encoded so far (every pass, every chunk).
    dispatches: std::sync::atomic::AtomicU64,
}

/// What one dispatch of a pass touches at most, bytes: the buffers it
/// reads and writes (naga's analysis of the pass, [`super::reflect`]),
/// whole, split into those the batch shares (the model's tables, the terms'
/// parameters, the step uniforms: read once per dispatch, whatever the
/// batch) and the chunk's own (the patterns' state, forces and curves),
/// the latter per pattern. An upper bound on the distinct bytes: the
/// passes touch less (a node's stick anchors and the obstacles' distance
/// grids only near an obstacle, a curve's points near t).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PassTraffic {
    pub pass: &'static str,
    pub shared_read: u64,
    pub per_pattern_read: u64,
    pub per_pattern_written: u64,
    /// Each buffer the pass uses: name, bytes (the chunk's per pattern),
    /// read, written.
    pub buffers: Vec<(String, u64, bool, bool)>,
}

fn ceil_div(a: usize, b: u32) -> u32 {
    a.div_ceil(b as usize) as u32
}

impl GpuSimulation {
    /// The model with its own activations ([`Model::channels`]) as a batch of one.
    pub fn single(ctx: &GpuContext, model: &Model) -> Result<GpuSimulation, GpuError> {
        let curves = vec![model.channels.iter().map(|c| c.curves.clone()).collect()];
        GpuSimulation::from_channel_curves(ctx, model, curves, &BatchOptions::default())
    }

    /// B patterns on one model, each resolved to the model's channels as
    /// [`Model::new`] resolves its activations.
    pub fn new(
        ctx: &GpuContext,
        model: &Model,
        patterns: &[Pattern],
        options: &BatchOptions,
    ) -> Result<GpuSimulation, GpuError> {
        let curves = patterns
            .iter()
            .map(|p| model.channel_curves(p))
            .collect::<Result<Vec<_>, _>>()?;
        GpuSimulation::from_channel_curves(ctx, model, curves, options)
    }

    /// B patterns given as curves per channel (in [`Model::channels`] order).
    pub fn from_channel_curves(
        ctx: &GpuContext,
        model: &Model,
        curves: Vec<Vec<Vec<ActivationCurve>>>,
        options: &BatchOptions,
    ) -> Result<GpuSimulation, GpuError> {
        check_batch(model, &curves)?;
        let (dt, element) = first_step(model, &curves)?;
        GpuSimulation::build(ctx, model, curves, options, dt, model.element_ids[element])
    }

    /// B patterns given as curves per channel that continue from a state
    /// at `clock` (a CPU simulation's, [`crate::backend::cpu::Simulation::clock`]):
    /// the batch's clock is set to it, so that its steps are the ones that
    /// simulation would take, and its contact stiffness is sized by the
    /// same first step. Each pattern's state is then written with
    /// [`GpuSimulation::set_state`], [`GpuSimulation::set_internal`] and
    /// [`GpuSimulation::set_stick_anchors`] (until then it is the model's
    /// initial state).
    pub fn continuing(
        ctx: &GpuContext,
        model: &Model,
        curves: Vec<Vec<Vec<ActivationCurve>>>,
        clock: StepClock,
        options: &BatchOptions,
    ) -> Result<GpuSimulation, GpuError> {
        check_batch(model, &curves)?;
        let non_negative = |x: f64| x.is_finite() && x >= 0.0;
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if !(non_negative(clock.time_s)
            && non_negative(clock.dt_previous_s)
            && positive(clock.dt_s)
            && positive(clock.initial_dt_s))
        {
            return Err(GpuError::Config(format!(
                "a batch cannot continue from the clock {clock:?}"
            )));
        }
        let first = model.element_ids.first().copied().unwrap_or(0);
        let mut sim = GpuSimulation::build(ctx, model, curves, options, clock.initial_dt_s, first)?;
        sim.time = clock.time_s;
        sim.step = clock.step;
        sim.dt_previous = clock.dt_previous_s;
        sim.dt = clock.dt_s;
        sim.steps_since_check = clock.steps_since_check;
        sim.stats.min_s = clock.dt_s.min(clock.initial_dt_s);
        sim.stats.max_s = clock.dt_s.max(clock.initial_dt_s);
        sim.stats.min_element = None;
        Ok(sim)
    }

    /// The batch with first step `dt` (set by element `critical_element`, a file id).
    fn build(
        ctx: &GpuContext,
        model: &Model,
        curves: Vec<Vec<Vec<ActivationCurve>>>,
        options: &BatchOptions,
        dt: f64,
        critical_element: u64,
    ) -> Result<GpuSimulation, GpuError> {
        ctx.check()?;
        let patterns = curves.len();
        let (n, e) = (model.n_nodes, model.n_elements);
        if ceil_div(e.max(n), WG) > ctx.limits.max_compute_workgroups_per_dimension {
            return Err(GpuError::Limits(format!(
                "{} elements exceed the adapter's dispatch size",
                e.max(n)
            )));
        }
        let shared = SharedBuffers::new(ctx, model, dt)?;
        let pipelines = ctx.pipelines()?;
        let mut chunk_size = buffers::chunk_capacity(ctx, model, &curves)?.min(patterns);
        if let Some(m) = options.max_chunk {
            chunk_size = chunk_size.min(m.max(1));
        }
        let chunks = curves
            .chunks(chunk_size)
            .enumerate()
            .map(|(k, c)| Chunk::new(ctx, model, &pipelines, &shared, k * chunk_size, c))
            .collect::<Result<Vec<_>, _>>()?;
        ctx.check()?;
        Ok(GpuSimulation {
            ctx: ctx.clone(),
            model: model.clone(),
            patterns,
            pipelines,
            chunks,
            shared,
            n_motions: model.prescribed.len(),
            staging: None,
            time: 0.0,
            step: 0,
            dt_previous: 0.0,
            dt,
            steps_since_check: 0,
            stats: TimeStepStats {
                initial_s: dt,
                min_s: dt,
                max_s: dt,
                critical_element,
                min_element: Some(critical_element),
            },
            errors: (0..patterns).map(|_| None).collect(),
            dispatches: std::sync::atomic::AtomicU64::new(0),
        })
    }

    /// The dispatches encoded since the batch was made: two per step and
    /// chunk, one more per chunk at each critical-step check, and those of
    /// outputs and single passes.
    pub fn dispatch_count(&self) -> u64 {
        self.dispatches.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// What one dispatch of each pass touches at most ([`PassTraffic`]),
    /// from the passes' reflected bindings and the first chunk's buffers.
    pub fn pass_traffic(&self) -> Vec<PassTraffic> {
        let Some(chunk) = self.chunks.first() else {
            return Vec::new();
        };
        Pass::ALL
            .iter()
            .map(|&pass| {
                let mut out = PassTraffic {
                    pass: pass.name(),
                    shared_read: 0,
                    per_pattern_read: 0,
                    per_pattern_written: 0,
                    buffers: Vec::new(),
                };
                for b in &self.pipelines.of(pass).bindings {
                    if !(b.read || b.written) {
                        continue;
                    }
                    let bytes = if let Some(buf) = chunk.buffer(&b.name) {
                        let per = buf.size().div_ceil(chunk.batch as u64);
                        out.per_pattern_read += if b.read { per } else { 0 };
                        out.per_pattern_written += if b.written { per } else { 0 };
                        per
                    } else if let Some(buf) = self.shared.buffer(&b.name) {
                        // A dispatch reads one slot of the step uniforms and
                        // of the motions.
                        let size = match b.name.as_str() {
                            "step" => SLOT,
                            "motions" => buf.size() / (MAX_BLOCK as u64 + 1),
                            _ => buf.size(),
                        };
                        out.shared_read += size;
                        size
                    } else {
                        0
                    };
                    out.buffers.push((b.name.clone(), bytes, b.read, b.written));
                }
                out
            })
            .collect()
    }

    /// Number of patterns.
    pub fn patterns(&self) -> usize {
        self.patterns
    }

    /// Number of chunks (one dispatch per pass each).
    pub fn chunks(&self) -> usize {
        self.chunks.len()
    }

    pub fn model(&self) -> &Model {
        &self.model
    }

    pub fn context(&self) -> &GpuContext {
        &self.ctx
    }

    /// The adapter's name.
    pub fn adapter_name(&self) -> &str {
        self.ctx.adapter_name()
    }

    /// t(n), s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// n.
    pub fn step_count(&self) -> u64 {
        self.step
    }

    /// The step the next step will take, s.
    pub fn time_step(&self) -> f64 {
        self.dt
    }

    pub fn time_step_stats(&self) -> TimeStepStats {
        self.stats
    }

    /// Why pattern `b` stopped (element inverted, diverged), if it did. A
    /// failed pattern is frozen at its failing state; the others go on.
    pub fn pattern_error(&self, b: usize) -> Option<&SolverError> {
        self.errors[b].as_ref()
    }

    /// The first pattern that failed, with its error.
    pub fn first_error(&self) -> Option<(usize, &SolverError)> {
        self.errors
            .iter()
            .enumerate()
            .find_map(|(b, e)| e.as_ref().map(|e| (b, e)))
    }

    /// Steps every live pattern until t = `time` exactly (the last step is
    /// shortened), as [`crate::backend::cpu::Simulation::advance_to`]. Device
    /// failures are errors; a pattern's own failure is recorded and read
    /// with [`GpuSimulation::pattern_error`].
    pub fn advance_to(&mut self, time: f64) -> Result<(), GpuError> {
        let eps = 1e-12 * time.abs().max(1e-9);
        while self.time < time - eps {
            if self.errors.iter().all(|e| e.is_some()) {
                return Ok(());
            }
            let fixed = self.model.time_step.fixed_dt_s.is_some();
            let interval = self.model.time_step.check_interval;
            let mut plan = Vec::new();
            let mut t = self.time;
            let mut dtp = self.dt_previous;
            let mut n = self.step;
            let mut since = self.steps_since_check;
            let mut check = false;
            while plan.len() < MAX_BLOCK && t < time - eps {
                let dt = self.dt.min(time - t);
                plan.push(PlannedStep {
                    time: t,
                    dt,
                    step: n,
                });
                t += dt;
                n += 1;
                dtp = dt;
                since += 1;
                if since >= interval && !fixed {
                    since = 0;
                    check = true;
                    break;
                }
            }
            let critical = self.run_block(&plan, check)?;
            self.time = t;
            self.step = n;
            self.dt_previous = dtp;
            self.steps_since_check = since;
            if let Some(c) = critical {
                if c.is_finite() && c > 0.0 {
                    self.dt = self.model.time_step.safety * c;
                    if self.dt < self.stats.min_s {
                        // The reduction gives the step, not its element.
                        self.stats.min_s = self.dt;
                        self.stats.min_element = None;
                    }
                    self.stats.max_s = self.stats.max_s.max(self.dt);
                }
            }
        }
        Ok(())
    }

    fn step_uniform(
        &self,
        p: &PlannedStep,
        dt_velocity: f64,
        dt_previous: f64,
        slot: usize,
    ) -> StepParams {
        StepParams {
            time: p.time as f32,
            time_next: (p.time + p.dt) as f32,
            dt: p.dt as f32,
            dt_velocity: dt_velocity as f32,
            step: p.step.min(u32::MAX as u64 - 1) as u32,
            motion_base: (slot * self.n_motions) as u32,
            dt_previous: dt_previous as f32,
            parity: (p.step % 2) as u32,
        }
    }

    /// Writes the uniforms of `steps` (slot k for step k) and their motions.
    fn write_steps(&self, uniforms: &[(usize, StepParams, f64)]) {
        for &(slot, params, time_next) in uniforms {
            self.ctx.queue.write_buffer(
                &self.shared.step_params,
                slot as u64 * SLOT,
                bytemuck::bytes_of(&params),
            );
            if self.n_motions > 0 {
                let m = pack::motions_at(&self.model, time_next);
                self.ctx.queue.write_buffer(
                    &self.shared.motions,
                    (slot * self.n_motions * size_of::<layout::Motion>()) as u64,
                    bytemuck::cast_slice(&m),
                );
            }
        }
    }

    fn dispatch(&self, pass: &mut wgpu::ComputePass, chunk: &Chunk, slot: usize, which: Pass) {
        let items = match which {
            Pass::NodeUpdate => self.model.n_nodes,
            _ => self.model.n_elements,
        };
        if items == 0 {
            return;
        }
        let k = Pass::ALL
            .iter()
            .position(|p| *p == which)
            .expect("every pass");
        pass.set_pipeline(&self.pipelines.of(which).pipeline);
        for (g, group) in chunk.groups[k].iter().enumerate() {
            // Only group 0 holds the step uniform at a dynamic offset.
            let offsets: &[u32] = if g == 0 {
                &[(slot as u64 * SLOT) as u32]
            } else {
                &[]
            };
            pass.set_bind_group(g as u32, group, offsets);
        }
        pass.dispatch_workgroups(ceil_div(items, WG), chunk.batch as u32, 1);
        self.dispatches
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    }

    /// Runs a planned block; returns the smallest critical step after it when `check`.
    fn run_block(&mut self, plan: &[PlannedStep], check: bool) -> Result<Option<f64>, GpuError> {
        let mut uniforms = Vec::with_capacity(plan.len());
        let mut dtp = self.dt_previous;
        for (k, p) in plan.iter().enumerate() {
            let dv = if p.step == 0 {
                0.5 * p.dt
            } else {
                0.5 * (dtp + p.dt)
            };
            uniforms.push((k, self.step_uniform(p, dv, dtp, k), p.time + p.dt));
            dtp = p.dt;
        }
        self.write_steps(&uniforms);
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        for chunk in &self.chunks {
            if check {
                self.ctx
                    .queue
                    .write_buffer(&chunk.dt_min, 0, bytemuck::bytes_of(&f32::INFINITY));
            }
            {
                let mut pass = enc.begin_compute_pass(&Default::default());
                for k in 0..plan.len() {
                    self.dispatch(&mut pass, chunk, k, Pass::ElementForces);
                    self.dispatch(&mut pass, chunk, k, Pass::NodeUpdate);
                }
                if check && !plan.is_empty() {
                    self.dispatch(&mut pass, chunk, plan.len() - 1, Pass::StableTimeStep);
                }
            }
            enc.copy_buffer_to_buffer(
                &chunk.status,
                0,
                &chunk.small_readback,
                0,
                (chunk.batch * 16) as u64,
            );
            enc.copy_buffer_to_buffer(
                &chunk.dt_min,
                0,
                &chunk.small_readback,
                (chunk.batch * 16) as u64,
                4,
            );
        }
        let sub = self.ctx.queue.submit([enc.finish()]);
        let mut critical = f64::INFINITY;
        let mut failed = Vec::new();
        for chunk in &self.chunks {
            let (status, dt_bits) =
                self.ctx
                    .read_buffer(&chunk.small_readback, sub.clone(), |bytes| {
                        let s: Vec<layout::Status> =
                            bytemuck::cast_slice(&bytes[..chunk.batch * 16]).to_vec();
                        let d = u32::from_le_bytes(
                            bytes[chunk.batch * 16..chunk.batch * 16 + 4]
                                .try_into()
                                .unwrap(),
                        );
                        (s, d)
                    })?;
            critical = critical.min(f32::from_bits(dt_bits) as f64);
            for (i, s) in status.iter().enumerate() {
                let b = chunk.first + i;
                if *s != layout::Status::NONE && self.errors[b].is_none() {
                    failed.push((b, *s));
                }
            }
        }
        for (b, s) in failed {
            let err = self.describe_failure(b, s, plan)?;
            self.errors[b] = Some(err);
        }
        Ok(if check { Some(critical) } else { None })
    }

    fn describe_failure(
        &mut self,
        b: usize,
        s: layout::Status,
        plan: &[PlannedStep],
    ) -> Result<SolverError, GpuError> {
        let at = |step: u32| {
            plan.iter()
                .find(|p| p.step as u32 == step)
                .copied()
                .unwrap_or(PlannedStep {
                    time: self.time,
                    dt: self.dt,
                    step: step as u64,
                })
        };
        if s.inverted_step <= s.diverged_step {
            let p = at(s.inverted_step);
            let e = s.inverted_element as usize;
            // The pattern is frozen at the failing state: J from it, in f64.
            let u = self.displacements_of(b)?;
            let v = vec![[0.0; 3]; self.model.n_nodes];
            let (f, _) = crate::element::deformation_gradient(
                &self.model.elements[e],
                &self.model.gradients[e],
                &u,
                &v,
            );
            Ok(SolverError::ElementInverted {
                element: self.model.element_ids[e],
                time_s: p.time,
                step: p.step,
                jacobian: f.determinant(),
                dt_s: p.dt,
            })
        } else {
            let p = at(s.diverged_step);
            Ok(SolverError::Diverged {
                node: self.model.node_ids[s.diverged_node as usize],
                time_s: p.time,
                step: p.step,
            })
        }
    }

    fn chunk_of(&self, b: usize) -> (usize, usize) {
        for (k, c) in self.chunks.iter().enumerate() {
            if b >= c.first && b < c.first + c.batch {
                return (k, b - c.first);
            }
        }
        panic!("pattern {b} is out of range ({} patterns)", self.patterns)
    }

    fn staging(&mut self, size: u64) -> wgpu::Buffer {
        match &self.staging {
            Some(s) if s.size() >= size => s.clone(),
            _ => {
                let s = self.ctx.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("staging"),
                    size,
                    usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                self.staging = Some(s.clone());
                s
            }
        }
    }

    /// Copies `[offset, offset + size)` of a buffer back.
    fn read_back(
        &mut self,
        src: &wgpu::Buffer,
        offset: u64,
        size: u64,
    ) -> Result<Vec<u8>, GpuError> {
        let staging = self.staging(size.max(4));
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        enc.copy_buffer_to_buffer(src, offset, &staging, 0, size);
        let sub = self.ctx.queue.submit([enc.finish()]);
        self.ctx
            .read_buffer(&staging, sub, |bytes| bytes[..size as usize].to_vec())
    }

    /// Displacements u(n) of pattern `b`, m (u - the Kahan compensation, in f64).
    pub fn displacements_of(&mut self, b: usize) -> Result<Vec<[f64; 3]>, GpuError> {
        let (k, i) = self.chunk_of(b);
        let n = self.model.n_nodes;
        let bytes = (n * 12) as u64;
        let off = i as u64 * bytes;
        let (u, e) = {
            let ub = self.chunks[k].u.clone();
            let eb = self.chunks[k].u_err.clone();
            (
                self.read_back(&ub, off, bytes)?,
                self.read_back(&eb, off, bytes)?,
            )
        };
        let u: &[f32] = bytemuck::cast_slice(&u);
        let e: &[f32] = bytemuck::cast_slice(&e);
        Ok((0..n)
            .map(|j| [0, 1, 2].map(|c| u[3 * j + c] as f64 - e[3 * j + c] as f64))
            .collect())
    }

    /// Displacements of every pattern, read back in bulk (one copy per chunk and array).
    pub fn displacements(&mut self) -> Result<Vec<Vec<[f64; 3]>>, GpuError> {
        let n = self.model.n_nodes;
        let mut out = Vec::with_capacity(self.patterns);
        for k in 0..self.chunks.len() {
            let (ub, eb, batch) = (
                self.chunks[k].u.clone(),
                self.chunks[k].u_err.clone(),
                self.chunks[k].batch,
            );
            let bytes = (batch * n * 12) as u64;
            let u = self.read_back(&ub, 0, bytes)?;
            let e = self.read_back(&eb, 0, bytes)?;
            let u: &[f32] = bytemuck::cast_slice(&u);
            let e: &[f32] = bytemuck::cast_slice(&e);
            for b in 0..batch {
                out.push(
                    (0..n)
                        .map(|j| {
                            let i = 3 * (b * n + j);
                            [0, 1, 2].map(|c| u[i + c] as f64 - e[i + c] as f64)
                        })
                        .collect(),
                );
            }
        }
        Ok(out)
    }

    /// Current node positions x = X + u of every pattern.
    pub fn positions(&mut self) -> Result<Vec<Vec<[f64; 3]>>, GpuError> {
        let x0 = self.model.reference_positions.clone();
        Ok(self
            .displacements()?
            .into_iter()
            .map(|u| {
                u.iter()
                    .zip(&x0)
                    .map(|(u, x)| [x[0] + u[0], x[1] + u[1], x[2] + u[2]])
                    .collect()
            })
            .collect())
    }

    /// Velocities v(n - 1/2) of pattern `b`, m/s.
    pub fn velocities_of(&mut self, b: usize) -> Result<Vec<[f64; 3]>, GpuError> {
        let (k, i) = self.chunk_of(b);
        let n = self.model.n_nodes;
        let bytes = (n * 12) as u64;
        let vb = self.chunks[k].v.clone();
        let v = self.read_back(&vb, i as u64 * bytes, bytes)?;
        let v: &[f32] = bytemuck::cast_slice(&v);
        Ok((0..n)
            .map(|j| [0, 1, 2].map(|c| v[3 * j + c] as f64))
            .collect())
    }

    /// The `element_outputs` pass at the current state and time, for every
    /// pattern, read back in bulk.
    pub fn element_outputs(&mut self) -> Result<Vec<Vec<ElementOutput>>, GpuError> {
        let t = self.time;
        self.run_single(Pass::ElementOutputs, t, t)?;
        self.read_outputs()
    }

    fn read_outputs(&mut self) -> Result<Vec<Vec<ElementOutput>>, GpuError> {
        let e = self.model.n_elements;
        let mut out = Vec::with_capacity(self.patterns);
        for k in 0..self.chunks.len() {
            let (ob, batch) = (self.chunks[k].outputs.clone(), self.chunks[k].batch);
            let bytes =
                self.read_back(&ob, 0, (batch * e * size_of::<ElementOutputGpu>()) as u64)?;
            let o: &[ElementOutputGpu] = bytemuck::cast_slice(&bytes);
            for b in 0..batch {
                out.push(o[b * e..(b + 1) * e].iter().map(|x| x.to_f64()).collect());
            }
        }
        Ok(out)
    }

    /// Runs one pass alone on every chunk with the spare uniform slot.
    fn run_single(&mut self, which: Pass, time: f64, time_next: f64) -> Result<(), GpuError> {
        let h = self.dt_previous;
        self.run_single_after(which, time, time_next, h)
    }

    /// As `run_single`, the internal variables having been written `h` s before.
    fn run_single_after(
        &mut self,
        which: Pass,
        time: f64,
        time_next: f64,
        h: f64,
    ) -> Result<(), GpuError> {
        let params = StepParams {
            time: time as f32,
            time_next: time_next as f32,
            dt: (time_next - time) as f32,
            dt_velocity: 0.0,
            step: self.step.min(u32::MAX as u64 - 1) as u32,
            motion_base: (SPARE * self.n_motions) as u32,
            dt_previous: h as f32,
            parity: (self.step % 2) as u32,
        };
        self.run_single_with(which, params, time_next)
    }

    fn run_single_with(
        &mut self,
        which: Pass,
        params: StepParams,
        time_next: f64,
    ) -> Result<(), GpuError> {
        self.write_steps(&[(SPARE, params, time_next)]);
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        for chunk in &self.chunks {
            if which == Pass::StableTimeStep {
                self.ctx
                    .queue
                    .write_buffer(&chunk.dt_min, 0, bytemuck::bytes_of(&f32::INFINITY));
            }
            let mut pass = enc.begin_compute_pass(&Default::default());
            self.dispatch(&mut pass, chunk, SPARE, which);
        }
        let sub = self.ctx.queue.submit([enc.finish()]);
        self.ctx.wait(sub)
    }

    // ------------------------------------------------ single passes (tests)

    /// Overwrites pattern `b`'s state u(n), v(n - 1/2) (and clears its status).
    pub fn set_state(&mut self, b: usize, u: &[[f64; 3]], v: &[[f64; 3]]) -> Result<(), GpuError> {
        let (k, i) = self.chunk_of(b);
        let n = self.model.n_nodes;
        assert!(u.len() == n && v.len() == n, "state of {n} nodes expected");
        let (uf, ue) = pack::split_f32(u);
        let vf = pack::flat_f32(v);
        let off = (i * n * 12) as u64;
        let c = &self.chunks[k];
        let q = &self.ctx.queue;
        q.write_buffer(&c.u, off, bytemuck::cast_slice(&uf));
        q.write_buffer(&c.u_err, off, bytemuck::cast_slice(&ue));
        q.write_buffer(&c.v, off, bytemuck::cast_slice(&vf));
        q.write_buffer(
            &c.status,
            (i * 16) as u64,
            bytemuck::bytes_of(&layout::Status::NONE),
        );
        self.errors[b] = None;
        Ok(())
    }

    /// Overwrites pattern `b`'s Coulomb stick anchors, max(1, obstacles)
    /// per node, node-major as `Simulation::stick_anchors` (NaN: not in
    /// contact).
    pub fn set_stick_anchors(&mut self, b: usize, stick: &[[f64; 3]]) -> Result<(), GpuError> {
        let (k, i) = self.chunk_of(b);
        let per = self.model.n_nodes * self.model.obstacles.len().max(1);
        assert_eq!(stick.len(), per, "{per} stick anchors expected");
        let data: Vec<[f32; 4]> = stick
            .iter()
            .map(|a| {
                if a[0].is_nan() {
                    [0.0; 4]
                } else {
                    [a[0] as f32, a[1] as f32, a[2] as f32, 1.0]
                }
            })
            .collect();
        self.ctx.queue.write_buffer(
            &self.chunks[k].stick,
            (i * per * 16) as u64,
            bytemuck::cast_slice(&data),
        );
        Ok(())
    }

    /// Pattern `b`'s Coulomb stick anchors (as [`GpuSimulation::set_stick_anchors`]).
    pub fn stick_anchors_of(&mut self, b: usize) -> Result<Vec<[f64; 3]>, GpuError> {
        let (k, i) = self.chunk_of(b);
        let per = self.model.n_nodes * self.model.obstacles.len().max(1);
        let sb = self.chunks[k].stick.clone();
        let bytes = self.read_back(&sb, (i * per * 16) as u64, (per * 16) as u64)?;
        Ok(bytemuck::cast_slice::<u8, [f32; 4]>(&bytes)
            .iter()
            .map(|a| {
                if a[3] == 0.0 {
                    [f64::NAN; 3]
                } else {
                    [a[0] as f64, a[1] as f64, a[2] as f64]
                }
            })
            .collect())
    }

    /// Overwrites pattern `b`'s element-local forces.
    pub fn set_forces(&mut self, b: usize, forces: &[[[f64; 3]; 8]]) -> Result<(), GpuError> {
        let (k, i) = self.chunk_of(b);
        let e = self.model.n_elements;
        let f: Vec<f32> = forces
            .iter()
            .flat_map(|fe| fe.iter().flat_map(|x| x.map(|c| c as f32)))
            .collect();
        self.ctx.queue.write_buffer(
            &self.chunks[k].forces,
            (i * e * 96) as u64,
            bytemuck::cast_slice(&f),
        );
        Ok(())
    }

    /// Pattern `b`'s element-local forces as last written by `element_forces`.
    pub fn forces_of(&mut self, b: usize) -> Result<Vec<[[f64; 3]; 8]>, GpuError> {
        let (k, i) = self.chunk_of(b);
        let e = self.model.n_elements;
        let fb = self.chunks[k].forces.clone();
        let bytes = self.read_back(&fb, (i * e * 96) as u64, (e * 96) as u64)?;
        let f: &[f32] = bytemuck::cast_slice(&bytes);
        Ok((0..e)
            .map(|el| {
                let mut out = [[0.0; 3]; 8];
                for a in 0..8 {
                    for c in 0..3 {
                        out[a][c] = f[24 * el + 3 * a + c] as f64;
                    }
                }
                out
            })
            .collect())
    }

    /// The `element_forces` pass alone, at activation time `time`.
    pub fn run_element_forces(&mut self, time: f64) -> Result<(), GpuError> {
        self.run_single(Pass::ElementForces, time, time)
    }

    /// The `element_forces` pass alone, at activation time `time`, the
    /// internal variables ([`GpuSimulation::set_internal`]) having been
    /// written `h` s before. It reads the current half and writes the
    /// other ([`GpuSimulation::internal_next_of`]); nothing advances.
    pub fn run_element_forces_after(&mut self, time: f64, h: f64) -> Result<(), GpuError> {
        self.run_single_after(Pass::ElementForces, time, time, h)
    }

    /// The `element_outputs` pass alone as [`GpuSimulation::element_outputs`],
    /// the internal variables having been written `h` s before.
    pub fn element_outputs_after(&mut self, h: f64) -> Result<Vec<Vec<ElementOutput>>, GpuError> {
        let t = self.time;
        self.run_single_after(Pass::ElementOutputs, t, t, h)?;
        self.read_outputs()
    }

    /// Overwrites pattern `b`'s current internal variables (the half the
    /// next element pass reads): the Prony history and the contractile
    /// rates, sized as [`InternalState::rest`].
    pub fn set_internal(&mut self, b: usize, internal: &InternalState) -> Result<(), GpuError> {
        let (k, i) = self.chunk_of(b);
        let (e, stride) = (self.model.n_elements, self.model.history_stride());
        let nf = self.model.fibres.len();
        assert_eq!(
            internal.prony.len(),
            e * stride,
            "history of {e} x {stride} floats expected"
        );
        assert_eq!(internal.rates.len(), nf, "{nf} contractile rates expected");
        let half = (self.step % 2) as usize;
        let batch = self.chunks[k].batch;
        let q = &self.ctx.queue;
        let f32s = |x: &[f64]| -> Vec<f32> { x.iter().map(|&x| x as f32).collect() };
        if stride > 0 {
            let off = ((half * batch + i) * e * stride * 4) as u64;
            q.write_buffer(
                &self.chunks[k].history,
                off,
                bytemuck::cast_slice(&f32s(&internal.prony)),
            );
        }
        if nf > 0 {
            let off = ((half * batch + i) * nf * 4) as u64;
            q.write_buffer(
                &self.chunks[k].fibre_rate,
                off,
                bytemuck::cast_slice(&f32s(&internal.rates)),
            );
        }
        Ok(())
    }

    /// Pattern `b`'s internal variables as the last element pass left them
    /// (what the next one reads), in f64.
    pub fn internal_of(&mut self, b: usize) -> Result<InternalState, GpuError> {
        let half = (self.step % 2) as usize;
        self.internal_half(b, half)
    }

    /// What the last single `run_element_forces*` wrote (the other half).
    pub fn internal_next_of(&mut self, b: usize) -> Result<InternalState, GpuError> {
        let half = ((self.step + 1) % 2) as usize;
        self.internal_half(b, half)
    }

    fn internal_half(&mut self, b: usize, half: usize) -> Result<InternalState, GpuError> {
        let (k, i) = self.chunk_of(b);
        let batch = self.chunks[k].batch;
        let (hb, rb) = (
            self.chunks[k].history.clone(),
            self.chunks[k].fibre_rate.clone(),
        );
        let per_history = self.model.n_elements * self.model.history_stride();
        let per_rate = self.model.fibres.len();
        let mut read = |buffer: wgpu::Buffer, per: usize| -> Result<Vec<f64>, GpuError> {
            if per == 0 {
                return Ok(vec![]);
            }
            let off = ((half * batch + i) * per * 4) as u64;
            let data = self.read_back(&buffer, off, (per * 4) as u64)?;
            Ok(bytemuck::cast_slice::<u8, f32>(&data)
                .iter()
                .map(|&x| x as f64)
                .collect())
        };
        let prony = read(hb, per_history)?;
        let rates = read(rb, per_rate)?;
        Ok(InternalState { prony, rates })
    }

    /// The `node_update` pass alone with the given step, numbered `step`.
    pub fn run_node_update(&mut self, s: NodeStep, step: u64) -> Result<(), GpuError> {
        let params = StepParams {
            time: s.time as f32,
            time_next: s.time_next as f32,
            dt: s.dt as f32,
            dt_velocity: s.dt_velocity as f32,
            step: step.min(u32::MAX as u64 - 1) as u32,
            motion_base: (SPARE * self.n_motions) as u32,
            dt_previous: self.dt_previous as f32,
            parity: (self.step % 2) as u32,
        };
        self.run_single_with(Pass::NodeUpdate, params, s.time_next)
    }

    /// The `stable_time_step` pass alone: the smallest critical step over
    /// every element and live pattern at the current state, activation at `time`.
    pub fn run_stable_time_step(&mut self, time: f64) -> Result<f64, GpuError> {
        self.run_single(Pass::StableTimeStep, time, time)?;
        let mut m = f64::INFINITY;
        for k in 0..self.chunks.len() {
            let b = self.chunks[k].dt_min.clone();
            let bytes = self.read_back(&b, 0, 4)?;
            m = m.min(f32::from_bits(u32::from_le_bytes(bytes[..4].try_into().unwrap())) as f64);
        }
        Ok(m)
    }

    /// The raw status words of every pattern.
    pub fn status(&mut self) -> Result<Vec<layout::Status>, GpuError> {
        let mut out = Vec::new();
        for k in 0..self.chunks.len() {
            let (sb, batch) = (self.chunks[k].status.clone(), self.chunks[k].batch);
            let bytes = self.read_back(&sb, 0, (batch * 16) as u64)?;
            out.extend_from_slice(bytemuck::cast_slice::<u8, layout::Status>(&bytes));
        }
        Ok(out)
    }
}

/// Checks a batch's shape: at least one pattern, each with the model's channels.
fn check_batch(model: &Model, curves: &[Vec<Vec<ActivationCurve>>]) -> Result<(), GpuError> {
    if curves.is_empty() {
        return Err(GpuError::Config(
            "a batch needs at least one pattern".into(),
        ));
    }
    for c in curves {
        if c.len() != model.channels.len() {
            return Err(GpuError::Config(format!(
                "a pattern has {} channels, the model {}",
                c.len(),
                model.channels.len()
            )));
        }
    }
    Ok(())
}

/// The first step, as the CPU's `Simulation::new` ([`first_time_step`]):
/// at the batch's largest activation, or for an initial step at the
/// largest of the patterns' activations of t = 0 per channel; and the
/// element that sets it.
fn first_step(
    model: &Model,
    curves: &[Vec<Vec<ActivationCurve>>],
) -> Result<(f64, usize), GpuError> {
    let max_act = curves
        .iter()
        .map(|c| pack::max_activation(c))
        .fold(0.0, f64::max);
    let mut starting = vec![0.0f64; model.channels.len()];
    for pattern in curves {
        for (a, channel) in starting.iter_mut().zip(pattern) {
            *a = a.max(channel.iter().map(|k| k.at(0.0)).sum::<f64>().min(1.0));
        }
    }
    Ok(first_time_step(model, max_act, &starting)?)
}
