//! The GPU side: device creation (kept apart from the work so that tests and
//! callers inject their own device, as wgpu's examples do), the render
//! pipelines, the off-screen pass into a multisampled texture and its
//! read-back with rows padded to 256 bytes.

use std::fmt;

use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

use super::colormap::{lut, LUT_SIZE};
use super::geometry::{DrawList, Vertex};
use super::RenderError;

/// Which adapter a [`Gpu`] runs on; golden images record it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AdapterDescription {
    pub name: String,
    pub backend: String,
    pub device_type: String,
    pub driver: String,
}

impl fmt::Display for AdapterDescription {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} ({}, {}, driver {})",
            self.name, self.backend, self.device_type, self.driver
        )
    }
}

impl From<&wgpu::AdapterInfo> for AdapterDescription {
    fn from(i: &wgpu::AdapterInfo) -> Self {
        AdapterDescription {
            name: i.name.clone(),
            backend: format!("{:?}", i.backend),
            device_type: format!("{:?}", i.device_type),
            driver: format!("{} {}", i.driver, i.driver_info).trim().to_string(),
        }
    }
}

/// A device and its queue. Create one with [`Gpu::new`] or wrap your own
/// with [`Gpu::from_device`].
pub struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub adapter: AdapterDescription,
}

/// How to get an adapter on a machine without a GPU.
pub const INSTALL_HINT: &str = "install a software Vulkan driver (Debian/Ubuntu: \
     `apt-get install mesa-vulkan-drivers libvulkan1`) or a GPU driver, or check \
     WGPU_BACKEND (vulkan, gl)";

impl Gpu {
    /// The default adapter of the backends that `WGPU_BACKEND` names (all
    /// compiled-in backends when unset), without any display.
    pub fn new() -> Result<Gpu, RenderError> {
        let desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        Gpu::with_instance(desc)
    }

    /// The default adapter of the given backends only.
    pub fn with_backends(backends: wgpu::Backends) -> Result<Gpu, RenderError> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = backends;
        Gpu::with_instance(desc)
    }

    fn with_instance(desc: wgpu::InstanceDescriptor) -> Result<Gpu, RenderError> {
        let backends = desc.backends;
        let instance = wgpu::Instance::new(desc);
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            apply_limit_buckets: false,
        }))
        .map_err(|e| RenderError::NoAdapter {
            detail: format!("backends {backends:?}: {e}"),
        })?;
        let info = adapter.get_info();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("glossa render"),
            required_features: wgpu::Features::empty(),
            required_limits: adapter.limits(),
            ..Default::default()
        }))
        .map_err(|e| RenderError::Gpu(format!("{}: request_device: {e}", info.name)))?;
        Ok(Gpu::from_device(device, queue, &info))
    }

    /// Wraps a device the caller made.
    pub fn from_device(device: wgpu::Device, queue: wgpu::Queue, info: &wgpu::AdapterInfo) -> Gpu {
        Gpu {
            device,
            queue,
            adapter: AdapterDescription::from(info),
        }
    }
}

/// The uniform block. Keep in sync with `Uniforms` in shaders/render/mesh.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub struct Uniforms {
    pub view_proj: [[f32; 4]; 4],
    pub light_dir: [f32; 4],
    pub clip: [f32; 4],
    pub range: [f32; 4],
    pub lut: [[f32; 4]; LUT_SIZE],
}

/// A sub-rectangle of the image, pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rect {
    pub x: u32,
    pub y: u32,
    pub width: u32,
    pub height: u32,
}

impl Rect {
    pub fn contains(&self, x: u32, y: u32) -> bool {
        x >= self.x && y >= self.y && x < self.x + self.width && y < self.y + self.height
    }
}

/// One draw: triangles, the transform, and where they go.
pub struct Pass<'a> {
    pub list: &'a DrawList,
    pub uniforms: Uniforms,
    pub viewport: Rect,
    /// Sort key per translucent triangle: larger is farther, drawn first.
    pub depth_of: &'a dyn Fn(&[Vertex; 3]) -> f64,
}

const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Render pipelines on one device.
pub struct Renderer<'g> {
    gpu: &'g Gpu,
    layout: wgpu::BindGroupLayout,
    opaque: wgpu::RenderPipeline,
    translucent: wgpu::RenderPipeline,
    samples: u32,
}

impl<'g> Renderer<'g> {
    /// Builds the pipelines with `samples` MSAA samples (1 or 4).
    pub fn new(gpu: &'g Gpu, samples: u32) -> Result<Renderer<'g>, RenderError> {
        let samples = if samples >= 4 { 4 } else { 1 };
        let device = &gpu.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("render/mesh.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("../../shaders/render/mesh.wgsl").into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("render uniforms"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("render"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let attributes = wgpu::vertex_attr_array![
            0 => Float32x3, 1 => Float32, 2 => Float32x3, 3 => Uint32, 4 => Float32x4
        ];
        let make = |label: &str, blend: Option<wgpu::BlendState>, depth_write: bool| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers: &[Some(wgpu::VertexBufferLayout {
                        array_stride: std::mem::size_of::<Vertex>() as u64,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: &attributes,
                    })],
                },
                primitive: wgpu::PrimitiveState {
                    topology: wgpu::PrimitiveTopology::TriangleList,
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(depth_write),
                    depth_compare: Some(wgpu::CompareFunction::LessEqual),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: wgpu::MultisampleState {
                    count: samples,
                    mask: !0,
                    alpha_to_coverage_enabled: false,
                },
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some("fs_main"),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: COLOR_FORMAT,
                        blend,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let opaque = make("render opaque", None, true);
        let translucent = make(
            "render translucent",
            Some(wgpu::BlendState {
                color: wgpu::BlendComponent {
                    src_factor: wgpu::BlendFactor::SrcAlpha,
                    dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
                    operation: wgpu::BlendOperation::Add,
                },
                alpha: wgpu::BlendComponent::OVER,
            }),
            false,
        );
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(RenderError::Gpu(format!(
                "building the render pipelines: {e}"
            )));
        }
        Ok(Renderer {
            gpu,
            layout,
            opaque,
            translucent,
            samples,
        })
    }

    pub fn adapter(&self) -> &AdapterDescription {
        &self.gpu.adapter
    }

    /// Draws the passes in order into one `width` x `height` image cleared to
    /// `background` (RGB), and reads it back as tightly packed RGBA8 rows.
    pub fn draw(
        &self,
        width: u32,
        height: u32,
        background: [u8; 3],
        passes: &[Pass],
    ) -> Result<Vec<u8>, RenderError> {
        let device = &self.gpu.device;
        let max = device.limits().max_texture_dimension_2d;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(RenderError::Options(format!(
                "image size {width}x{height} is outside 1..={max} on this adapter"
            )));
        }
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let targets = Targets::new(device, width, height, self.samples);
        let prepared = passes
            .iter()
            .map(|pass| self.prepare(pass, width, height))
            .collect::<Result<Vec<_>, _>>()?;
        let mut encoder = device.create_command_encoder(&Default::default());
        self.encode(&mut encoder, &targets, &prepared, background);
        let readback = Readback::new(device, width, height);
        readback.copy_from(&mut encoder, &targets);
        self.gpu.queue.submit([encoder.finish()]);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(RenderError::Gpu(format!("rendering: {e}")));
        }
        readback.read(device)
    }

    /// A pass's uniforms and vertex buffers: the opaque triangles, then the
    /// translucent ones sorted back to front. Its viewport must lie inside
    /// the `width` x `height` image.
    fn prepare(&self, pass: &Pass, width: u32, height: u32) -> Result<PreparedPass, RenderError> {
        let device = &self.gpu.device;
        let ubuf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("render uniforms"),
            contents: bytemuck::bytes_of(&pass.uniforms),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("render uniforms"),
            layout: &self.layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: ubuf.as_entire_binding(),
            }],
        });
        let sorted = back_to_front(pass);
        let vp = pass.viewport;
        if vp.width == 0 || vp.height == 0 || vp.x + vp.width > width || vp.y + vp.height > height {
            return Err(RenderError::Options(format!(
                "viewport {vp:?} is outside the {width}x{height} image"
            )));
        }
        Ok(PreparedPass {
            bind,
            opaque: vertex_buffer(device, &pass.list.opaque),
            translucent: vertex_buffer(device, &sorted),
            viewport: vp,
        })
    }

    /// Records one render pass that clears the targets to `background` and
    /// draws the prepared passes in order, each in its viewport.
    fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        targets: &Targets,
        prepared: &[PreparedPass],
        background: [u8; 3],
    ) {
        let bg = wgpu::Color {
            r: background[0] as f64 / 255.0,
            g: background[1] as f64 / 255.0,
            b: background[2] as f64 / 255.0,
            a: 1.0,
        };
        let (view, resolve_target) = match &targets.msaa_view {
            Some(m) => (m, Some(&targets.resolved_view)),
            None => (&targets.resolved_view, None),
        };
        let mut rp = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("render"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(bg),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &targets.depth_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        for p in prepared {
            let v = p.viewport;
            rp.set_viewport(
                v.x as f32,
                v.y as f32,
                v.width as f32,
                v.height as f32,
                0.0,
                1.0,
            );
            // No scissor: the viewport already bounds the geometry, and on
            // wgpu's GL backend a scissor left by one pass also limits the
            // next pass's clear.
            rp.set_bind_group(0, &p.bind, &[]);
            if let Some((b, n)) = &p.opaque {
                rp.set_pipeline(&self.opaque);
                rp.set_vertex_buffer(0, b.slice(..));
                rp.draw(0..*n, 0..1);
            }
            if let Some((b, n)) = &p.translucent {
                rp.set_pipeline(&self.translucent);
                rp.set_vertex_buffer(0, b.slice(..));
                rp.draw(0..*n, 0..1);
            }
        }
    }
}

/// A pass ready to draw: its uniforms bound, its triangles in vertex buffers
/// (with vertex counts; `None` when there are none).
struct PreparedPass {
    bind: wgpu::BindGroup,
    opaque: Option<(wgpu::Buffer, u32)>,
    translucent: Option<(wgpu::Buffer, u32)>,
    viewport: Rect,
}

/// The translucent triangles of a pass, back to front; ties keep their order
/// (a stable sort) so that the image is the same on every run.
fn back_to_front(pass: &Pass) -> Vec<[Vertex; 3]> {
    let mut keyed: Vec<(f64, usize)> = pass
        .list
        .translucent
        .iter()
        .enumerate()
        .map(|(i, t)| ((pass.depth_of)(t), i))
        .collect();
    keyed.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    keyed
        .iter()
        .map(|&(_, i)| pass.list.translucent[i])
        .collect()
}

/// A vertex buffer of triangles and its vertex count; `None` for no triangles.
fn vertex_buffer(device: &wgpu::Device, tris: &[[Vertex; 3]]) -> Option<(wgpu::Buffer, u32)> {
    if tris.is_empty() {
        return None;
    }
    let b = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("render vertices"),
        contents: bytemuck::cast_slice(tris),
        usage: wgpu::BufferUsages::VERTEX,
    });
    Some((b, 3 * tris.len() as u32))
}

/// The textures drawn into: the single-sampled colour texture that is read
/// back, the multisampled one resolved into it (when MSAA is on), and depth.
struct Targets {
    size: wgpu::Extent3d,
    resolved: wgpu::Texture,
    resolved_view: wgpu::TextureView,
    msaa_view: Option<wgpu::TextureView>,
    depth_view: wgpu::TextureView,
    /// The multisampled and depth textures, held for as long as their views.
    _msaa: Option<wgpu::Texture>,
    _depth: wgpu::Texture,
}

impl Targets {
    fn new(device: &wgpu::Device, width: u32, height: u32, samples: u32) -> Targets {
        let size = wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        };
        let texture = |label: &str, format, samples, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size,
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let resolved = texture(
            "render resolved",
            COLOR_FORMAT,
            1,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        );
        let msaa = (samples > 1).then(|| {
            texture(
                "render msaa",
                COLOR_FORMAT,
                samples,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
            )
        });
        let depth = texture(
            "render depth",
            DEPTH_FORMAT,
            samples,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        );
        let resolved_view = resolved.create_view(&Default::default());
        let msaa_view = msaa.as_ref().map(|t| t.create_view(&Default::default()));
        let depth_view = depth.create_view(&Default::default());
        Targets {
            size,
            resolved,
            resolved_view,
            msaa_view,
            depth_view,
            _msaa: msaa,
            _depth: depth,
        }
    }
}

/// The buffer the image is copied into to be read on the CPU. Rows of a
/// texture-to-buffer copy must be a multiple of 256 bytes, so each row of
/// `unpadded` bytes is stored in `padded` bytes.
struct Readback {
    buffer: wgpu::Buffer,
    unpadded: u32,
    padded: u32,
    height: u32,
}

impl Readback {
    fn new(device: &wgpu::Device, width: u32, height: u32) -> Readback {
        let unpadded = 4 * width;
        let padded = unpadded.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("render readback"),
            size: padded as u64 * height as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        Readback {
            buffer,
            unpadded,
            padded,
            height,
        }
    }

    /// Records the copy of the resolved colour texture into the buffer.
    fn copy_from(&self, encoder: &mut wgpu::CommandEncoder, targets: &Targets) {
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &targets.resolved,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &self.buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(self.padded),
                    rows_per_image: Some(self.height),
                },
            },
            targets.size,
        );
    }

    /// Waits for the submitted copy and returns the image as tightly packed
    /// RGBA8 rows, opaque.
    fn read(self, device: &wgpu::Device) -> Result<Vec<u8>, RenderError> {
        let (tx, rx) = std::sync::mpsc::channel();
        self.buffer.map_async(wgpu::MapMode::Read, .., move |r| {
            let _ = tx.send(r);
        });
        device
            .poll(wgpu::PollType::Wait {
                submission_index: None,
                timeout: None,
            })
            .map_err(|e| RenderError::Gpu(format!("waiting for the render: {e}")))?;
        rx.recv()
            .map_err(|e| RenderError::Gpu(format!("read-back callback lost: {e}")))?
            .map_err(|e| RenderError::Gpu(format!("mapping the read-back buffer: {e}")))?;
        let mut out = Vec::with_capacity((self.unpadded * self.height) as usize);
        {
            let data = self
                .buffer
                .get_mapped_range(..)
                .map_err(|e| RenderError::Gpu(format!("reading the read-back buffer: {e}")))?;
            for row in data.chunks_exact(self.padded as usize) {
                out.extend_from_slice(&row[..self.unpadded as usize]);
            }
            // The images are opaque: what blending leaves in alpha (which
            // differs between backends) is not part of the picture.
            for px in out.chunks_exact_mut(4) {
                px[3] = 255;
            }
        }
        self.buffer.unmap();
        Ok(out)
    }
}

/// Uniforms for a camera matrix with the shared colour table.
pub fn uniforms(
    view_proj: [[f32; 4]; 4],
    light_dir: [f32; 3],
    clip: Option<([f64; 3], f64)>,
    range: (f64, f64),
    ambient: f32,
    diffuse: f32,
) -> Uniforms {
    let table = lut();
    let mut lut_arr = [[0.0f32; 4]; LUT_SIZE];
    lut_arr.copy_from_slice(&table);
    let (lo, hi) = range;
    let span = hi - lo;
    let inv = if span > 0.0 && span.is_finite() {
        1.0 / span
    } else {
        0.0
    };
    let clip = match clip {
        Some((n, d)) => [n[0] as f32, n[1] as f32, n[2] as f32, d as f32],
        None => [0.0, 0.0, 0.0, -1.0],
    };
    Uniforms {
        view_proj,
        light_dir: [light_dir[0], light_dir[1], light_dir[2], 0.0],
        clip,
        range: [lo as f32, inv as f32, ambient, diffuse],
        lut: lut_arr,
    }
}
