//! [`GpuSimulation`]: one model, B activation patterns, advanced together on
//! the GPU with the WGSL twins of the CPU passes.
//!
//! Time stepping follows [`crate::solver::Simulation`] exactly (same first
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

use super::layout::{self, ElementData, Fibre, ModelParams, Motion, NodeData, StepParams};
use super::shaders::Pass;
use super::{GpuContext, GpuError};
use crate::backend::cpu::element_forces::InternalState;
use crate::backend::cpu::element_outputs::ElementOutput;
use crate::backend::cpu::node_update::NodeStep;
use crate::backend::cpu::stable_time_step::stable_time_step;
use crate::muscle_names::MuscleName;
use crate::solver::contact::contact_stiffness;
use crate::solver::control::ActivationCurve;
use crate::solver::simulation::TimeStepStats;
use crate::solver::{Model, SolverError};
use wgpu::util::DeviceExt;

/// The most steps one submission carries.
pub const MAX_BLOCK: usize = 256;
/// Bytes per step-uniform slot (the largest min_uniform_buffer_offset_alignment).
const SLOT: u64 = 256;
/// Threads per workgroup along x (WG in common.wgsl).
const WG: u32 = 64;
/// The spare slot used by single passes and outputs.
const SPARE: usize = MAX_BLOCK;
/// Storage buffers in the bind group (bindings 2-22).
const STORAGE_BINDINGS: u32 = 21;

/// An activation pattern: muscles and their curves, as in
/// [`crate::solver::ModelConfig::activations`].
pub type Pattern = Vec<(MuscleName, ActivationCurve)>;

/// Sizing of the batch.
#[derive(Clone, Debug, Default)]
pub struct BatchOptions {
    /// At most this many patterns per chunk (one set of buffers and one
    /// dispatch per pass each); `None`: as many as the adapter's
    /// max_storage_buffer_binding_size and max_buffer_size allow.
    pub max_chunk: Option<usize>,
}

struct Pipelines {
    layout: wgpu::BindGroupLayout,
    element_forces: wgpu::ComputePipeline,
    node_update: wgpu::ComputePipeline,
    stable_time_step: wgpu::ComputePipeline,
    element_outputs: wgpu::ComputePipeline,
}

struct Chunk {
    /// First pattern and pattern count.
    first: usize,
    batch: usize,
    params: wgpu::Buffer,
    u: wgpu::Buffer,
    u_err: wgpu::Buffer,
    v: wgpu::Buffer,
    forces: wgpu::Buffer,
    status: wgpu::Buffer,
    dt_min: wgpu::Buffer,
    outputs: wgpu::Buffer,
    /// Prony internal variables, two halves (ping-pong, see common.wgsl).
    history: wgpu::Buffer,
    /// The fibres' contractile rates, two halves as `history`.
    fibre_rate: wgpu::Buffer,
    /// Coulomb stick anchors, max(1, obstacles) vec4 per node (w: in contact).
    stick: wgpu::Buffer,
    /// Status words then the critical step, for the per-block readback.
    small_readback: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    // Kept alive for the bind group.
    _curves: [wgpu::Buffer; 3],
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
    pipelines: Pipelines,
    chunks: Vec<Chunk>,
    step_params: wgpu::Buffer,
    motions: wgpu::Buffer,
    n_motions: usize,
    _statics: Vec<wgpu::Buffer>,
    staging: Option<wgpu::Buffer>,
    time: f64,
    step: u64,
    dt_previous: f64,
    dt: f64,
    steps_since_check: u32,
    stats: TimeStepStats,
    errors: Vec<Option<SolverError>>,
}

fn ceil_div(a: usize, b: u32) -> u32 {
    a.div_ceil(b as usize) as u32
}

/// f32 of every f64 of a slice of 3-vectors, flat.
fn flat_f32(v: &[[f64; 3]]) -> Vec<f32> {
    v.iter().flat_map(|x| x.map(|c| c as f32)).collect()
}

fn curve_record(c: &ActivationCurve, points: &mut Vec<[f32; 2]>) -> layout::Curve {
    match c {
        ActivationCurve::Constant { level, start_s } => layout::Curve {
            kind: 0,
            level: *level as f32,
            start: *start_s as f32,
            ..Default::default()
        },
        ActivationCurve::Ramp {
            level,
            start_s,
            rise_s,
        } => layout::Curve {
            kind: 1,
            level: *level as f32,
            start: *start_s as f32,
            rise: *rise_s as f32,
            ..Default::default()
        },
        ActivationCurve::Piecewise { points: p } => {
            let first = points.len() as u32;
            points.extend(p.iter().map(|q| [q[0] as f32, q[1] as f32]));
            layout::Curve {
                kind: 2,
                first_point: first,
                n_points: p.len() as u32,
                ..Default::default()
            }
        }
    }
}

/// The largest activation a set of channel curves reaches (as Model::max_activation).
fn max_activation(curves: &[Vec<ActivationCurve>]) -> f64 {
    curves
        .iter()
        .map(|c| c.iter().map(|k| k.max_level()).sum::<f64>().min(1.0))
        .fold(0.0, f64::max)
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
        ctx.check()?;
        let patterns = curves.len();
        if patterns == 0 {
            return Err(GpuError::Config(
                "a batch needs at least one pattern".into(),
            ));
        }
        for c in &curves {
            if c.len() != model.channels.len() {
                return Err(GpuError::Config(format!(
                    "a pattern has {} channels, the model {}",
                    c.len(),
                    model.channels.len()
                )));
            }
        }
        let limits = &ctx.limits;
        if limits.max_storage_buffers_per_shader_stage < STORAGE_BINDINGS {
            return Err(GpuError::Limits(format!(
                "the adapter allows {} storage buffers per stage, glossa needs {STORAGE_BINDINGS}",
                limits.max_storage_buffers_per_shader_stage
            )));
        }
        let device = &ctx.device;
        let (n, e) = (model.n_nodes, model.n_elements);

        // The first step, as Simulation::new, at the batch's largest activation.
        let max_act = curves.iter().map(|c| max_activation(c)).fold(0.0, f64::max);
        let zero = vec![[0.0; 3]; n];
        let full = vec![max_act; model.channels.len()];
        let (critical, element) = stable_time_step(model, &zero, &full);
        let dt = match model.time_step.fixed_dt_s {
            Some(fixed) if fixed > critical => {
                return Err(SolverError::UnstableTimeStep {
                    fixed_s: fixed,
                    critical_s: critical,
                    element: model.element_ids[element],
                }
                .into())
            }
            Some(fixed) => fixed,
            None => model.time_step.safety * critical,
        };

        // Static data.
        let elements: Vec<ElementData> = (0..e)
            .map(|k| {
                let mut d = ElementData::zeroed_default();
                d.nodes = model.elements[k];
                for a in 0..8 {
                    for i in 0..3 {
                        d.b[3 * a + i] = model.gradients[k][a][i] as f32;
                    }
                }
                for m in 0..4 {
                    for i in 0..3 {
                        d.hg_moments[3 * m + i] = model.hourglass_moments[k][m][i] as f32;
                    }
                }
                d.k_hg = model.hourglass_stiffness[k].map(|x| x as f32);
                d.volume = model.volumes[k] as f32;
                d.fibre_start = model.fibre_offsets[k];
                d.fibre_count = model.fibre_offsets[k + 1] - model.fibre_offsets[k];
                d
            })
            .collect();
        let fibres: Vec<Fibre> = model
            .fibres
            .iter()
            .map(|f| Fibre {
                dir_x: f.direction[0] as f32,
                dir_y: f.direction[1] as f32,
                dir_z: f.direction[2] as f32,
                channel: f.channel,
            })
            .collect();
        let nodes: Vec<NodeData> = (0..n)
            .map(|k| {
                let c = model.node_constraint[k];
                let x = model.reference_positions[k];
                NodeData {
                    ref_x: x[0] as f32,
                    ref_y: x[1] as f32,
                    ref_z: x[2] as f32,
                    mass: model.mass[k] as f32,
                    contact_k: contact_stiffness(model.mass[k], dt, model.contact.stiffness_factor)
                        as f32,
                    constraint: (c.fixed_mask & 7) as u32
                        | if model.on_surface[k] { 0x80 } else { 0 }
                        | (c.motion_mask as u32) << 8
                        | (c.motion.min(0xffff)) << 16,
                    gather_start: model.node_offsets[k],
                    gather_count: model.node_offsets[k + 1] - model.node_offsets[k],
                    anchor_start: model.anchors.node_offsets.get(k).copied().unwrap_or(0),
                    anchor_count: model.anchors.node_entries(k).len() as u32,
                    _pad0: 0,
                    _pad1: 0,
                }
            })
            .collect();
        // The anchor strands in the CPU's table order (AnchorTable::entries).
        let strands: Vec<layout::AnchorStrand> = model
            .anchors
            .entries
            .iter()
            .map(|s| {
                let a = &model.anchors.anchors[s.anchor as usize];
                layout::AnchorStrand {
                    pos_x: a.position_m[0] as f32,
                    pos_y: a.position_m[1] as f32,
                    pos_z: a.position_m[2] as f32,
                    channel: a.channel,
                    max_force: s.max_force_n as f32,
                    rest_length: s.rest_length_m as f32,
                    ..Default::default()
                }
            })
            .collect();
        let mut obstacles = Vec::new();
        let mut distances: Vec<f32> = Vec::new();
        for g in &model.obstacles {
            obstacles.push(layout::Obstacle {
                origin_x: g.origin_m[0] as f32,
                origin_y: g.origin_m[1] as f32,
                origin_z: g.origin_m[2] as f32,
                spacing: g.spacing_m as f32,
                dims_x: g.dims[0],
                dims_y: g.dims[1],
                dims_z: g.dims[2],
                offset: distances.len() as u32,
                thickness: g.thickness_m as f32,
                friction: g.friction_coefficient as f32,
                ..Default::default()
            });
            distances.extend(g.distance_m.iter().map(|&d| d as f32));
        }
        let n_motions = model.prescribed.len();
        if n_motions > 0xffff {
            return Err(GpuError::Config(
                "more than 65535 prescribed motions".into(),
            ));
        }

        let storage = |label: &str, bytes: &[u8]| -> wgpu::Buffer {
            let mut data = bytes.to_vec();
            data.resize(data.len().max(64).next_multiple_of(16), 0);
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: &data,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            })
        };
        let check_size = |what: &str, bytes: u64| -> Result<(), GpuError> {
            if bytes > limits.max_storage_buffer_binding_size || bytes > limits.max_buffer_size {
                Err(GpuError::Limits(format!(
                    "{what} needs {bytes} bytes, above the adapter's binding limit {}",
                    limits.max_storage_buffer_binding_size
                )))
            } else {
                Ok(())
            }
        };
        check_size("the element table", (e * size_of::<ElementData>()) as u64)?;
        check_size("the distance grids", (distances.len() * 4) as u64)?;
        let b_elements = storage("elements", bytemuck::cast_slice(&elements));
        let b_fibres = storage("fibres", bytemuck::cast_slice(&fibres));
        let b_nodes = storage("nodes", bytemuck::cast_slice(&nodes));
        let b_entries = storage("node_entries", bytemuck::cast_slice(&model.node_entries));
        let b_obstacles = storage("obstacles", bytemuck::cast_slice(&obstacles));
        let b_distances = storage("distances", bytemuck::cast_slice(&distances));
        let b_strands = storage("anchor_strands", bytemuck::cast_slice(&strands));
        let motions = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("motions"),
            size: ((MAX_BLOCK + 1) * n_motions.max(1) * size_of::<Motion>()) as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let step_params = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("step_params"),
            size: (MAX_BLOCK as u64 + 1) * SLOT,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });

        let pipelines = Pipelines::new(ctx)?;

        // Chunks: the largest per-pattern array is the element-local forces,
        // or, for long piecewise curves (activation dynamics put a knot
        // every 0.5 ms), the curve points.
        let stride = model.history_stride();
        let curve_points = curves
            .iter()
            .map(|pattern| {
                pattern
                    .iter()
                    .flatten()
                    .map(|c| match c {
                        ActivationCurve::Piecewise { points } => points.len(),
                        _ => 0,
                    })
                    .sum::<usize>()
            })
            .max()
            .unwrap_or(0);
        let per_pattern_max = [
            e * 24 * 4,
            curve_points * size_of::<[f32; 2]>(),
            n * 12,
            e * size_of::<layout::ElementOutput>(),
            2 * e * stride * 4,
            2 * model.fibres.len() * 4,
            n * model.obstacles.len().max(1) * 16,
        ]
        .into_iter()
        .max()
        .unwrap()
        .max(1) as u64;
        let binding = limits
            .max_storage_buffer_binding_size
            .min(limits.max_buffer_size);
        let mut chunk_size = ((binding / per_pattern_max) as usize)
            .min(limits.max_compute_workgroups_per_dimension as usize)
            .min(patterns);
        if let Some(m) = options.max_chunk {
            chunk_size = chunk_size.min(m.max(1));
        }
        if chunk_size == 0 {
            return Err(GpuError::Limits(format!(
                "one pattern needs {per_pattern_max} bytes in one binding, above the adapter's {binding}"
            )));
        }
        if ceil_div(e.max(n), WG) > limits.max_compute_workgroups_per_dimension {
            return Err(GpuError::Limits(format!(
                "{} elements exceed the adapter's dispatch size",
                e.max(n)
            )));
        }

        // Initial displacement: prescribed nodes at their t = 0 position.
        let u0 = model.initial_displacements();
        let (u0_f32, u0_err) = split_f32(&u0);

        let mut chunks = Vec::new();
        let mut first = 0;
        while first < patterns {
            let batch = chunk_size.min(patterns - first);
            let params = model_params(model, batch, n_motions);
            let b_params = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("model_params"),
                contents: bytemuck::bytes_of(&params),
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            });
            let mut ranges = vec![0u32];
            let mut records = Vec::new();
            let mut points = Vec::new();
            for pattern in &curves[first..first + batch] {
                for ch in pattern {
                    for c in ch {
                        records.push(curve_record(c, &mut points));
                    }
                    ranges.push(records.len() as u32);
                }
            }
            let b_ranges = storage("curve_ranges", bytemuck::cast_slice(&ranges));
            let b_curves = storage("curves", bytemuck::cast_slice(&records));
            let b_points = storage("curve_points", bytemuck::cast_slice(&points));
            let tile = |x: &[f32]| -> Vec<f32> {
                let mut out = Vec::with_capacity(x.len() * batch);
                for _ in 0..batch {
                    out.extend_from_slice(x);
                }
                out
            };
            let state = |label: &str, data: &[f32]| -> wgpu::Buffer {
                let mut bytes = bytemuck::cast_slice::<f32, u8>(data).to_vec();
                bytes.resize(bytes.len().max(64), 0);
                device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents: &bytes,
                    usage: wgpu::BufferUsages::STORAGE
                        | wgpu::BufferUsages::COPY_DST
                        | wgpu::BufferUsages::COPY_SRC,
                })
            };
            let u = state("u", &tile(&u0_f32));
            let u_err = state("u_err", &tile(&u0_err));
            let v = state("v", &vec![0.0; batch * n * 3]);
            let zeroed = |label: &str, size: usize| {
                device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(label),
                    size: size.max(64) as u64,
                    usage: wgpu::BufferUsages::STORAGE
                        | wgpu::BufferUsages::COPY_DST
                        | wgpu::BufferUsages::COPY_SRC,
                    mapped_at_creation: false,
                })
            };
            let forces = zeroed("forces", batch * e * 96);
            let outputs = zeroed("outputs", batch * e * size_of::<layout::ElementOutput>());
            // Rest internal variables (zero) in both halves.
            let history = state("history", &vec![0.0; 2 * batch * e * stride]);
            let fibre_rate = state("fibre_rate", &vec![0.0; 2 * batch * model.fibres.len()]);
            // No node in contact (w = 0).
            let stick = state(
                "stick",
                &vec![0.0; 4 * batch * n * model.obstacles.len().max(1)],
            );
            let status = state(
                "status",
                bytemuck::cast_slice(&vec![layout::Status::NONE; batch]),
            );
            let dt_min = state("dt_min", &[f32::INFINITY; 4]);
            let small_readback = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("status_readback"),
                size: (batch * 16 + 16) as u64,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let buffers: [&wgpu::Buffer; 23] = [
                &b_params,
                &step_params,
                &b_elements,
                &b_fibres,
                &b_ranges,
                &b_curves,
                &b_points,
                &b_nodes,
                &b_entries,
                &b_obstacles,
                &b_distances,
                &motions,
                &u,
                &u_err,
                &v,
                &forces,
                &status,
                &dt_min,
                &outputs,
                &b_strands,
                &history,
                &fibre_rate,
                &stick,
            ];
            let entries: Vec<wgpu::BindGroupEntry> = buffers
                .iter()
                .enumerate()
                .map(|(i, b)| wgpu::BindGroupEntry {
                    binding: i as u32,
                    resource: if i == 1 {
                        wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                            buffer: b,
                            offset: 0,
                            size: wgpu::BufferSize::new(size_of::<StepParams>() as u64),
                        })
                    } else {
                        b.as_entire_binding()
                    },
                })
                .collect();
            let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("glossa_chunk"),
                layout: &pipelines.layout,
                entries: &entries,
            });
            chunks.push(Chunk {
                first,
                batch,
                params: b_params,
                u,
                u_err,
                v,
                forces,
                status,
                dt_min,
                outputs,
                history,
                fibre_rate,
                stick,
                small_readback,
                bind_group,
                _curves: [b_ranges, b_curves, b_points],
            });
            first += batch;
        }
        ctx.check()?;
        Ok(GpuSimulation {
            ctx: ctx.clone(),
            model: model.clone(),
            patterns,
            pipelines,
            chunks,
            step_params,
            motions,
            n_motions,
            _statics: vec![
                b_elements,
                b_fibres,
                b_nodes,
                b_entries,
                b_obstacles,
                b_distances,
                b_strands,
            ],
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
                critical_element: model.element_ids[element],
                min_element: Some(model.element_ids[element]),
            },
            errors: (0..patterns).map(|_| None).collect(),
        })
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
    /// shortened), as [`crate::solver::Simulation::advance_to`]. Device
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
                &self.step_params,
                slot as u64 * SLOT,
                bytemuck::bytes_of(&params),
            );
            if self.n_motions > 0 {
                let m: Vec<Motion> = self
                    .model
                    .prescribed
                    .iter()
                    .enumerate()
                    .map(|(k, rm)| {
                        let (r, d) = match &self.model.prescribed_progress[k] {
                            Some(h) => rm.at_progress(h.at(time_next)),
                            None => rm.at(time_next),
                        };
                        let c = rm.centre_m;
                        let row = |i: usize| {
                            let mut x = [0.0f32; 4];
                            for j in 0..3 {
                                x[j] = (r[i][j] - if i == j { 1.0 } else { 0.0 }) as f32;
                            }
                            x[3] = d[i] as f32;
                            x
                        };
                        Motion {
                            r0: row(0),
                            r1: row(1),
                            r2: row(2),
                            centre: [c[0] as f32, c[1] as f32, c[2] as f32, 0.0],
                        }
                    })
                    .collect();
                self.ctx.queue.write_buffer(
                    &self.motions,
                    (slot * self.n_motions * size_of::<Motion>()) as u64,
                    bytemuck::cast_slice(&m),
                );
            }
        }
    }

    fn dispatch(&self, pass: &mut wgpu::ComputePass, chunk: &Chunk, slot: usize, which: Pass) {
        let (pipeline, items) = match which {
            Pass::ElementForces => (&self.pipelines.element_forces, self.model.n_elements),
            Pass::NodeUpdate => (&self.pipelines.node_update, self.model.n_nodes),
            Pass::StableTimeStep => (&self.pipelines.stable_time_step, self.model.n_elements),
            Pass::ElementOutputs => (&self.pipelines.element_outputs, self.model.n_elements),
        };
        if items == 0 {
            return;
        }
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &chunk.bind_group, &[(slot as u64 * SLOT) as u32]);
        pass.dispatch_workgroups(ceil_div(items, WG), chunk.batch as u32, 1);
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
            let (f, _) = crate::backend::cpu::deformation_gradient(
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
            let bytes = self.read_back(&ob, 0, (batch * e * 32) as u64)?;
            let o: &[layout::ElementOutput] = bytemuck::cast_slice(&bytes);
            for b in 0..batch {
                out.push(
                    o[b * e..(b + 1) * e]
                        .iter()
                        .map(|x| ElementOutput {
                            von_mises_strain: x.von_mises_strain as f64,
                            von_mises_stress: x.von_mises_stress as f64,
                            fibre_stretch: x.fibre_stretch as f64,
                            activation: x.activation as f64,
                            jacobian: x.jacobian as f64,
                            strain_energy: x.strain_energy as f64,
                            current_volume: x.current_volume as f64,
                            hourglass_energy: x.hourglass_energy as f64,
                        })
                        .collect(),
                );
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
        let (uf, ue) = split_f32(u);
        let vf = flat_f32(v);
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
            time: (s.time_next - s.dt) as f32,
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

    /// Rewrites the uniforms (e.g. after changing nothing: for tests of
    /// chunking, kept for symmetry).
    #[doc(hidden)]
    pub fn params_of_chunk(&self, k: usize) -> ModelParams {
        let _ = &self.chunks[k].params;
        model_params(&self.model, self.chunks[k].batch, self.n_motions)
    }
}

/// f32 values and their Kahan residuals (f32(x) - x), so that the GPU's
/// u - u_err starts at the f64 value.
fn split_f32(x: &[[f64; 3]]) -> (Vec<f32>, Vec<f32>) {
    let hi = flat_f32(x);
    let lo = x
        .iter()
        .flatten()
        .zip(&hi)
        .map(|(&x, &h)| (h as f64 - x) as f32)
        .collect();
    (hi, lo)
}

fn model_params(model: &Model, batch: usize, n_motions: usize) -> ModelParams {
    let t = &model.tissue;
    let m = &model.muscle;
    let (p3, p4) = crate::material::muscle::passive_linear_coefficients(m);
    ModelParams {
        n_nodes: model.n_nodes as u32,
        n_elements: model.n_elements as u32,
        n_channels: model.channels.len() as u32,
        batch: batch as u32,
        n_obstacles: model.obstacles.len() as u32,
        n_motions: n_motions as u32,
        c10: t.c10_pa as f32,
        c20: t.c20_pa as f32,
        c30: t.c30_pa as f32,
        c01: t.c01_pa as f32,
        kappa: t.bulk_modulus_pa as f32,
        density: t.density_kg_m3 as f32,
        hourglass_mu: model.hourglass_coefficient_mu() as f32,
        alpha: model.damping_alpha_per_s as f32,
        safety: model.time_step.safety as f32,
        sigma_max: m.sigma_max_pa as f32,
        optimal_stretch: m.optimal_stretch as f32,
        p1: m.passive_p1 as f32,
        p2: m.passive_p2 as f32,
        linear_stretch: m.passive_linear_stretch as f32,
        p3: p3 as f32,
        p4: p4 as f32,
        vmax: m.vmax_per_s as f32,
        hill_k: m.hill_k as f32,
        f_ecc: m.eccentric_plateau as f32,
        k_e: ((m.eccentric_plateau - 1.0) * m.hill_k / (1.0 + m.hill_k)) as f32,
        gravity_x: model.gravity_m_s2[0] as f32,
        gravity_y: model.gravity_m_s2[1] as f32,
        gravity_z: model.gravity_m_s2[2] as f32,
        history_stride: model.history_stride() as u32,
        n_fibres: model.fibres.len() as u32,
        has_friction: model.has_friction() as u32,
        ce_tau: crate::material::muscle::contractile_time_constant(m) as f32,
        se_modulus: (m.sigma_max_pa / m.series_elastic_strain) as f32,
        prony_factor: t.prony.instantaneous_factor() as f32,
        prony_g0: t.prony.g[0] as f32,
        prony_g1: t.prony.g[1] as f32,
        prony_g2: t.prony.g[2] as f32,
        prony_tau0: t.prony.tau_s[0] as f32,
        prony_tau1: t.prony.tau_s[1] as f32,
        prony_tau2: t.prony.tau_s[2] as f32,
        ..Default::default()
    }
}

impl ElementData {
    fn zeroed_default() -> ElementData {
        bytemuck::Zeroable::zeroed()
    }
}

impl Pipelines {
    fn new(ctx: &GpuContext) -> Result<Pipelines, GpuError> {
        let device = &ctx.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let entry =
            |binding: u32, ty: wgpu::BufferBindingType, dynamic: bool| wgpu::BindGroupLayoutEntry {
                binding,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty,
                    has_dynamic_offset: dynamic,
                    min_binding_size: None,
                },
                count: None,
            };
        let mut entries = vec![
            entry(0, wgpu::BufferBindingType::Uniform, false),
            entry(1, wgpu::BufferBindingType::Uniform, true),
        ];
        for b in 2..=11 {
            entries.push(entry(
                b,
                wgpu::BufferBindingType::Storage { read_only: true },
                false,
            ));
        }
        for b in 12..=18 {
            entries.push(entry(
                b,
                wgpu::BufferBindingType::Storage { read_only: false },
                false,
            ));
        }
        entries.push(entry(
            19,
            wgpu::BufferBindingType::Storage { read_only: true },
            false,
        ));
        for b in 20..=22 {
            entries.push(entry(
                b,
                wgpu::BufferBindingType::Storage { read_only: false },
                false,
            ));
        }
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("glossa"),
            entries: &entries,
        });
        let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("glossa"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let make = |p: Pass| {
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(p.name()),
                source: wgpu::ShaderSource::Wgsl(p.source().into()),
            });
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(p.name()),
                layout: Some(&pl),
                module: &module,
                entry_point: Some(p.name()),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        let pipelines = Pipelines {
            element_forces: make(Pass::ElementForces),
            node_update: make(Pass::NodeUpdate),
            stable_time_step: make(Pass::StableTimeStep),
            element_outputs: make(Pass::ElementOutputs),
            layout,
        };
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Wgpu(format!("building the pipelines: {e}")));
        }
        Ok(pipelines)
    }
}
