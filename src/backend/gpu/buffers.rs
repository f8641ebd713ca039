//! The GPU's buffers and their bindings: the pipelines with bind group
//! layouts read from each pass's WGSL ([`super::reflect`]), the buffers
//! shared by the whole batch, the buffers of each chunk of patterns, and the
//! bind groups that join them by the WGSL variables' names.
//!
//! Group 0 holds the model, the step and the state; group 1 the terms'
//! parameters ([`super::pack::term_uniforms`]). The `step` uniform is bound
//! at a dynamic offset, one 256-byte slot per step of a submitted block.

use super::layout::{self, StepParams};
use super::pack::{self, CurveTables, StaticData};
use super::reflect::{self, Binding, BindingKind};
use super::shaders::Pass;
use super::{GpuContext, GpuError};
use crate::backend::cpu::passes::element_outputs::ElementOutputGpu;
use crate::model::Model;
use crate::terms::activation::ActivationCurve;
use wgpu::util::DeviceExt;

/// The most steps one submission carries.
pub const MAX_BLOCK: usize = 256;
/// Bytes per step-uniform slot (the largest min_uniform_buffer_offset_alignment).
pub const SLOT: u64 = 256;
/// The spare slot used by single passes and outputs.
pub const SPARE: usize = MAX_BLOCK;
/// The uniform bound at a dynamic offset.
const DYNAMIC: &str = "step";

/// One pass's pipeline and the layouts of its bind groups.
pub struct PassPipeline {
    pub pipeline: wgpu::ComputePipeline,
    pub bindings: Vec<Binding>,
    pub layouts: Vec<wgpu::BindGroupLayout>,
}

/// Every pass's pipeline, in the order of [`Pass::ALL`].
pub struct Pipelines {
    pub passes: Vec<PassPipeline>,
}

fn layout_entry(b: &Binding) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding: b.binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: match b.kind {
                BindingKind::Uniform => wgpu::BufferBindingType::Uniform,
                BindingKind::Storage { read_only } => {
                    wgpu::BufferBindingType::Storage { read_only }
                }
            },
            has_dynamic_offset: b.name == DYNAMIC,
            min_binding_size: None,
        },
        count: None,
    }
}

impl Pipelines {
    /// Compiles every pass, its bind group layouts from its own bindings.
    pub fn new(ctx: &GpuContext) -> Result<Pipelines, GpuError> {
        let device = &ctx.device;
        let storage_needed = Pass::ALL
            .iter()
            .map(|p| {
                let b = reflect::bindings(p.name(), &p.source())?;
                Ok(b.iter()
                    .filter(|b| matches!(b.kind, BindingKind::Storage { .. }))
                    .count() as u32)
            })
            .collect::<Result<Vec<u32>, GpuError>>()?
            .into_iter()
            .max()
            .unwrap_or(0);
        if ctx.limits.max_storage_buffers_per_shader_stage < storage_needed {
            return Err(GpuError::Limits(format!(
                "the adapter allows {} storage buffers per stage, glossa needs {storage_needed}",
                ctx.limits.max_storage_buffers_per_shader_stage
            )));
        }
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let mut passes = Vec::new();
        for p in Pass::ALL {
            let source = p.source();
            let bindings = reflect::bindings(p.name(), &source)?;
            let layouts: Vec<wgpu::BindGroupLayout> = (0..reflect::group_count(&bindings))
                .map(|g| {
                    let entries: Vec<_> = bindings
                        .iter()
                        .filter(|b| b.group == g)
                        .map(layout_entry)
                        .collect();
                    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                        label: Some(p.name()),
                        entries: &entries,
                    })
                })
                .collect();
            let refs: Vec<Option<&wgpu::BindGroupLayout>> = layouts.iter().map(Some).collect();
            let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some(p.name()),
                bind_group_layouts: &refs,
                immediate_size: 0,
            });
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(p.name()),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            });
            let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(p.name()),
                layout: Some(&pl),
                module: &module,
                entry_point: Some(p.name()),
                compilation_options: Default::default(),
                cache: None,
            });
            passes.push(PassPipeline {
                pipeline,
                bindings,
                layouts,
            });
        }
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Wgpu(format!("building the pipelines: {e}")));
        }
        Ok(Pipelines { passes })
    }

    pub fn of(&self, pass: Pass) -> &PassPipeline {
        let k = Pass::ALL
            .iter()
            .position(|p| *p == pass)
            .expect("every pass");
        &self.passes[k]
    }

    /// The bind group `group` of `pass`, each binding given the buffer that
    /// `buffer_of` names for it; a binding without a buffer is an error
    /// that names it.
    pub fn bind<'a>(
        &self,
        ctx: &GpuContext,
        pass: Pass,
        group: u32,
        buffer_of: &dyn Fn(&str) -> Option<wgpu::BindingResource<'a>>,
    ) -> Result<wgpu::BindGroup, GpuError> {
        let p = self.of(pass);
        let mut entries = Vec::new();
        for b in p.bindings.iter().filter(|b| b.group == group) {
            let resource = buffer_of(&b.name).ok_or_else(|| {
                GpuError::Wgpu(format!(
                    "pass {}: no buffer for its binding '{}' (@group({group}) @binding({}))",
                    pass.name(),
                    b.name,
                    b.binding
                ))
            })?;
            entries.push(wgpu::BindGroupEntry {
                binding: b.binding,
                resource,
            });
        }
        Ok(ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(pass.name()),
            layout: &p.layouts[group as usize],
            entries: &entries,
        }))
    }
}

/// A storage buffer holding `bytes` (at least 64 bytes, a multiple of 16).
fn storage(device: &wgpu::Device, label: &str, bytes: &[u8]) -> wgpu::Buffer {
    let mut data = bytes.to_vec();
    data.resize(data.len().max(64).next_multiple_of(16), 0);
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents: &data,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
    })
}

/// A state buffer (read back, overwritten) holding `data`.
fn state(device: &wgpu::Device, label: &str, data: &[f32]) -> wgpu::Buffer {
    let mut bytes = bytemuck::cast_slice::<f32, u8>(data).to_vec();
    bytes.resize(bytes.len().max(64), 0);
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents: &bytes,
        usage: wgpu::BufferUsages::STORAGE
            | wgpu::BufferUsages::COPY_DST
            | wgpu::BufferUsages::COPY_SRC,
    })
}

/// A zeroed state buffer of `size` bytes.
fn zeroed(device: &wgpu::Device, label: &str, size: usize) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size.max(64) as u64,
        usage: wgpu::BufferUsages::STORAGE
            | wgpu::BufferUsages::COPY_DST
            | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    })
}

/// The buffers of the whole batch: the model's static arrays, the terms'
/// parameters, the step uniforms and the prescribed motions of each slot.
pub struct SharedBuffers {
    pub step_params: wgpu::Buffer,
    pub motions: wgpu::Buffer,
    elements: wgpu::Buffer,
    fibres: wgpu::Buffer,
    nodes: wgpu::Buffer,
    node_entries: wgpu::Buffer,
    obstacles: wgpu::Buffer,
    distances: wgpu::Buffer,
    anchor_strands: wgpu::Buffer,
    /// The terms' uniforms, by their binding names.
    terms: Vec<(&'static str, wgpu::Buffer)>,
}

impl SharedBuffers {
    /// Uploads `model` (with the contact stiffness of its first step `dt`),
    /// checking each array against the adapter's binding limit.
    pub fn new(ctx: &GpuContext, model: &Model, dt: f64) -> Result<SharedBuffers, GpuError> {
        let device = &ctx.device;
        let data = StaticData::pack(model, dt);
        let check_size = |what: &str, bytes: u64| -> Result<(), GpuError> {
            let l = &ctx.limits;
            if bytes > l.max_storage_buffer_binding_size || bytes > l.max_buffer_size {
                Err(GpuError::Limits(format!(
                    "{what} needs {bytes} bytes, above the adapter's binding limit {}",
                    l.max_storage_buffer_binding_size
                )))
            } else {
                Ok(())
            }
        };
        check_size(
            "the element table",
            (data.elements.len() * size_of::<layout::ElementData>()) as u64,
        )?;
        check_size("the distance grids", (data.distances.len() * 4) as u64)?;
        let n_motions = model.prescribed.len();
        if n_motions > 0xffff {
            return Err(GpuError::Config(
                "more than 65535 prescribed motions".into(),
            ));
        }
        let terms = pack::term_uniforms(model)
            .into_iter()
            .map(|t| {
                let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(t.name),
                    contents: &t.bytes,
                    usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                });
                (t.name, buffer)
            })
            .collect();
        Ok(SharedBuffers {
            step_params: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("step_params"),
                size: (MAX_BLOCK as u64 + 1) * SLOT,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            motions: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("motions"),
                size: ((MAX_BLOCK + 1) * n_motions.max(1) * size_of::<layout::Motion>()) as u64,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            elements: storage(device, "elements", bytemuck::cast_slice(&data.elements)),
            fibres: storage(device, "fibres", bytemuck::cast_slice(&data.fibres)),
            nodes: storage(device, "nodes", bytemuck::cast_slice(&data.nodes)),
            node_entries: storage(
                device,
                "node_entries",
                bytemuck::cast_slice(&model.node_entries),
            ),
            obstacles: storage(device, "obstacles", bytemuck::cast_slice(&data.obstacles)),
            distances: storage(device, "distances", bytemuck::cast_slice(&data.distances)),
            anchor_strands: storage(
                device,
                "anchor_strands",
                bytemuck::cast_slice(&data.strands),
            ),
            terms,
        })
    }

    /// The buffer bound as `name`, if it is one of these (the step
    /// uniform is bound at a dynamic offset: see [`SharedBuffers::resource`]).
    pub fn buffer(&self, name: &str) -> Option<&wgpu::Buffer> {
        match name {
            "step" => Some(&self.step_params),
            "motions" => Some(&self.motions),
            "elements" => Some(&self.elements),
            "fibres" => Some(&self.fibres),
            "nodes" => Some(&self.nodes),
            "node_entries" => Some(&self.node_entries),
            "obstacles" => Some(&self.obstacles),
            "distances" => Some(&self.distances),
            "anchor_strands" => Some(&self.anchor_strands),
            other => self.terms.iter().find(|(n, _)| *n == other).map(|(_, b)| b),
        }
    }

    /// The binding of `name`, if it is one of these: the whole buffer,
    /// except the step uniform (one slot, at a dynamic offset).
    fn resource(&self, name: &str) -> Option<wgpu::BindingResource<'_>> {
        if name == DYNAMIC {
            return Some(wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                buffer: &self.step_params,
                offset: 0,
                size: wgpu::BufferSize::new(size_of::<StepParams>() as u64),
            }));
        }
        self.buffer(name).map(|b| b.as_entire_binding())
    }
}

/// The buffers of one chunk of patterns: its counts, its activation
/// curves and its state, with a bind group of each pass's group 0.
pub struct Chunk {
    /// First pattern and pattern count.
    pub first: usize,
    pub batch: usize,
    pub params: wgpu::Buffer,
    pub u: wgpu::Buffer,
    pub u_err: wgpu::Buffer,
    pub v: wgpu::Buffer,
    pub forces: wgpu::Buffer,
    pub status: wgpu::Buffer,
    pub dt_min: wgpu::Buffer,
    pub outputs: wgpu::Buffer,
    /// Prony internal variables, two halves (ping-pong, see terms/prony.wgsl).
    pub history: wgpu::Buffer,
    /// The fibres' contractile rates, two halves as `history`.
    pub fibre_rate: wgpu::Buffer,
    /// Coulomb stick anchors, max(1, obstacles) vec4 per node (w: in contact).
    pub stick: wgpu::Buffer,
    /// Status words then the critical step, for the per-block readback.
    pub small_readback: wgpu::Buffer,
    curve_ranges: wgpu::Buffer,
    curves: wgpu::Buffer,
    curve_points: wgpu::Buffer,
    /// Each pass's bind groups, in the order of [`Pass::ALL`].
    pub groups: Vec<Vec<wgpu::BindGroup>>,
}

impl Chunk {
    /// The patterns `first .. first + curves.len()`, from the model's
    /// initial state, bound to `pipelines` with the `shared` buffers.
    pub fn new(
        ctx: &GpuContext,
        model: &Model,
        pipelines: &Pipelines,
        shared: &SharedBuffers,
        first: usize,
        curves: &[Vec<Vec<ActivationCurve>>],
    ) -> Result<Chunk, GpuError> {
        let device = &ctx.device;
        let batch = curves.len();
        let (n, e) = (model.n_nodes, model.n_elements);
        let params = pack::model_params(model, batch, model.prescribed.len());
        let tables = CurveTables::pack(curves);
        // Initial displacement: prescribed nodes at their t = 0 position.
        let (u0, u0_err) = pack::split_f32(&model.initial_displacements());
        let tile = |x: &[f32]| -> Vec<f32> {
            let mut out = Vec::with_capacity(x.len() * batch);
            for _ in 0..batch {
                out.extend_from_slice(x);
            }
            out
        };
        let stride = model.history_stride();
        let mut chunk = Chunk {
            first,
            batch,
            params: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("model_params"),
                contents: bytemuck::bytes_of(&params),
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            }),
            u: state(device, "u", &tile(&u0)),
            u_err: state(device, "u_err", &tile(&u0_err)),
            v: state(device, "v", &vec![0.0; batch * n * 3]),
            forces: zeroed(device, "forces", batch * e * 96),
            outputs: zeroed(device, "outputs", batch * e * size_of::<ElementOutputGpu>()),
            // Rest internal variables (zero) in both halves.
            history: state(device, "history", &vec![0.0; 2 * batch * e * stride]),
            fibre_rate: state(
                device,
                "fibre_rate",
                &vec![0.0; 2 * batch * model.fibres.len()],
            ),
            // No node in contact (w = 0).
            stick: state(
                device,
                "stick",
                &vec![0.0; 4 * batch * n * model.obstacles.len().max(1)],
            ),
            status: state(
                device,
                "status",
                bytemuck::cast_slice(&vec![layout::Status::NONE; batch]),
            ),
            dt_min: state(device, "dt_min", &[f32::INFINITY; 4]),
            small_readback: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("status_readback"),
                size: (batch * 16 + 16) as u64,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            curve_ranges: storage(device, "curve_ranges", bytemuck::cast_slice(&tables.ranges)),
            curves: storage(device, "curves", bytemuck::cast_slice(&tables.records)),
            curve_points: storage(device, "curve_points", bytemuck::cast_slice(&tables.points)),
            groups: Vec::new(),
        };
        let mut groups = Vec::new();
        for pass in Pass::ALL {
            let count = pipelines.of(pass).layouts.len() as u32;
            let mut of_pass = Vec::new();
            for g in 0..count {
                of_pass.push(pipelines.bind(ctx, pass, g, &|name| {
                    chunk.resource(name).or_else(|| shared.resource(name))
                })?);
            }
            groups.push(of_pass);
        }
        chunk.groups = groups;
        Ok(chunk)
    }

    /// The buffer bound as `name`, if it is one of the chunk's.
    pub fn buffer(&self, name: &str) -> Option<&wgpu::Buffer> {
        Some(match name {
            "model" => &self.params,
            "u" => &self.u,
            "u_err" => &self.u_err,
            "v" => &self.v,
            "forces" => &self.forces,
            "status" => &self.status,
            "dt_min" => &self.dt_min,
            "outputs" => &self.outputs,
            "history" => &self.history,
            "fibre_rate" => &self.fibre_rate,
            "stick" => &self.stick,
            "curve_ranges" => &self.curve_ranges,
            "curves" => &self.curves,
            "curve_points" => &self.curve_points,
            _ => return None,
        })
    }

    fn resource(&self, name: &str) -> Option<wgpu::BindingResource<'_>> {
        self.buffer(name).map(|b| b.as_entire_binding())
    }
}

/// The most patterns one chunk may hold: its largest per-pattern array
/// (the element-local forces, or for long piecewise curves the curve
/// points; activation dynamics put a knot every 0.5 ms) must fit one
/// binding, and its patterns one dispatch dimension.
pub fn chunk_capacity(
    ctx: &GpuContext,
    model: &Model,
    curves: &[Vec<Vec<ActivationCurve>>],
) -> Result<usize, GpuError> {
    let limits = &ctx.limits;
    let (n, e) = (model.n_nodes, model.n_elements);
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
        e * size_of::<ElementOutputGpu>(),
        2 * e * model.history_stride() * 4,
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
    let capacity = ((binding / per_pattern_max) as usize)
        .min(limits.max_compute_workgroups_per_dimension as usize);
    if capacity == 0 {
        return Err(GpuError::Limits(format!(
            "one pattern needs {per_pattern_max} bytes in one binding, above the adapter's {binding}"
        )));
    }
    Ok(capacity)
}
