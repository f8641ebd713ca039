//! Packing the model for the GPU: its static arrays as the `#[repr(C)]`
//! records of [`super::layout`], the terms' parameters as their f32 twins
//! ([`term_uniforms`]), the activation curves of a batch of patterns and
//! the prescribed motions of a step.

use super::layout::{self, ElementData, Fibre, ModelParams, Motion, NodeData};
use crate::model::Model;
use crate::terms::activation::ActivationCurve;
use crate::terms::contact::contact_stiffness;

/// f32 of every f64 of a slice of 3-vectors, flat.
pub fn flat_f32(v: &[[f64; 3]]) -> Vec<f32> {
    v.iter().flat_map(|x| x.map(|c| c as f32)).collect()
}

/// f32 values and their Kahan residuals (f32(x) - x), so that the GPU's
/// u - u_err starts at the f64 value.
pub fn split_f32(x: &[[f64; 3]]) -> (Vec<f32>, Vec<f32>) {
    let hi = flat_f32(x);
    let lo = x
        .iter()
        .flatten()
        .zip(&hi)
        .map(|(&x, &h)| (h as f64 - x) as f32)
        .collect();
    (hi, lo)
}

/// One term's parameters as the uniform its WGSL binds under `name`: the
/// bytes of its f32 twin, and the twin's WGSL struct name and members (for
/// the layout test).
#[derive(Clone, Debug)]
pub struct TermUniform {
    /// The binding's name in the term's WGSL (`yeoh`).
    pub name: &'static str,
    /// The WGSL struct of the binding (`YeohParams`).
    pub wgsl_struct: &'static str,
    pub bytes: Vec<u8>,
    /// The twin's members and offsets.
    pub members: Vec<(&'static str, usize)>,
}

/// The terms' parameter uniforms of `model` (group 1 of the passes): one
/// line per term that has parameters on the GPU.
pub fn term_uniforms(model: &Model) -> Vec<TermUniform> {
    use crate::terms::{anisotropy, fibre, hourglass, ogden, prony, volumetric, yeoh};
    fn term<T: bytemuck::Pod>(
        name: &'static str,
        wgsl_struct: &'static str,
        twin: T,
        members: Vec<(&'static str, usize)>,
    ) -> TermUniform {
        TermUniform {
            name,
            wgsl_struct,
            bytes: bytemuck::bytes_of(&twin).to_vec(),
            members,
        }
    }
    let t = &model.tissue;
    vec![
        term("yeoh", "YeohParams", t.yeoh.gpu(), yeoh::YeohGpu::members()),
        term(
            "ogden",
            "OgdenParams",
            t.ogden.gpu(),
            ogden::OgdenGpu::members(),
        ),
        term(
            "volumetric",
            "VolumetricParams",
            t.volumetric.gpu(),
            volumetric::VolumetricGpu::members(),
        ),
        term(
            "fibre",
            "FibreParams",
            model.fibre.gpu(),
            fibre::FibreGpu::members(),
        ),
        term(
            "prony",
            "PronyParams",
            t.prony.gpu(),
            prony::PronyGpu::members(),
        ),
        term(
            "hourglass",
            "HourglassParams",
            model.hourglass.gpu(),
            hourglass::HourglassGpu::members(),
        ),
        term(
            "anisotropy",
            "AnisotropyParams",
            t.anisotropy.gpu(),
            anisotropy::AnisotropyGpu::members(),
        ),
    ]
}

/// The counts and loads of `model` for a chunk of `batch` patterns.
pub fn model_params(model: &Model, batch: usize, n_motions: usize) -> ModelParams {
    let g = model.solver.gravity_m_s2;
    ModelParams {
        n_nodes: model.n_nodes as u32,
        n_elements: model.n_elements as u32,
        n_channels: model.channels.len() as u32,
        batch: batch as u32,
        n_obstacles: model.obstacles.len() as u32,
        n_motions: n_motions as u32,
        history_stride: model.history_stride() as u32,
        n_fibres: model.fibres.len() as u32,
        has_friction: model.has_friction() as u32,
        density_kg_m3: model.tissue.mass.density_kg_m3 as f32,
        damping_alpha_per_s: model.solver.damping_alpha_per_s as f32,
        gravity_x: g[0] as f32,
        gravity_y: g[1] as f32,
        gravity_z: g[2] as f32,
        ..Default::default()
    }
}

/// The model's static arrays, as the passes read them.
pub struct StaticData {
    pub elements: Vec<ElementData>,
    pub fibres: Vec<Fibre>,
    pub nodes: Vec<NodeData>,
    pub strands: Vec<layout::AnchorStrand>,
    pub obstacles: Vec<layout::Obstacle>,
    pub distances: Vec<f32>,
}

impl StaticData {
    /// Packs `model`, with the contact stiffness of its first step `dt`.
    pub fn pack(model: &Model, dt: f64) -> StaticData {
        let mut obstacles = Vec::new();
        let mut distances: Vec<f32> = Vec::new();
        for g in &model.obstacles {
            obstacles.push(layout::Obstacle {
                origin_x: g.origin_m()[0] as f32,
                origin_y: g.origin_m()[1] as f32,
                origin_z: g.origin_m()[2] as f32,
                spacing: g.spacing_m() as f32,
                dims_x: g.dims()[0],
                dims_y: g.dims()[1],
                dims_z: g.dims()[2],
                offset: distances.len() as u32,
                thickness: g.thickness_m as f32,
                friction: g.friction_coefficient as f32,
                motion: g.motion.unwrap_or(u32::MAX),
                ..Default::default()
            });
            distances.extend(g.distance_m().iter().map(|&d| d as f32));
        }
        StaticData {
            elements: (0..model.n_elements).map(|e| element(model, e)).collect(),
            fibres: model
                .fibres
                .iter()
                .map(|f| Fibre {
                    dir_x: f.direction[0] as f32,
                    dir_y: f.direction[1] as f32,
                    dir_z: f.direction[2] as f32,
                    channel: f.channel,
                })
                .collect(),
            nodes: (0..model.n_nodes).map(|n| node(model, n, dt)).collect(),
            strands: strands(model),
            obstacles,
            distances,
        }
    }
}

fn element(model: &Model, k: usize) -> ElementData {
    let mut d: ElementData = bytemuck::Zeroable::zeroed();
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
    d.mass_scale = model.mass_scale[k] as f32;
    d
}

fn node(model: &Model, k: usize, dt: f64) -> NodeData {
    let c = model.node_constraint[k];
    let x = model.reference_positions[k];
    NodeData {
        ref_x: x[0] as f32,
        ref_y: x[1] as f32,
        ref_z: x[2] as f32,
        mass: model.mass[k] as f32,
        contact_k: contact_stiffness(model.mass[k], dt, model.contact.stiffness_factor) as f32,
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
}

/// The anchor strands in the CPU's table order (`AnchorTable::entries`),
/// each with its anchor's point and channel copied in.
fn strands(model: &Model) -> Vec<layout::AnchorStrand> {
    model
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
        .collect()
}

/// The activation curves of a chunk of patterns: for pattern b, channel
/// ch, `records[ranges[b * channels + ch] .. ranges[b * channels + ch + 1]]`,
/// piecewise points in `points`.
pub struct CurveTables {
    pub ranges: Vec<u32>,
    pub records: Vec<layout::Curve>,
    pub points: Vec<[f32; 2]>,
}

impl CurveTables {
    /// The tables of `patterns`, each its curves per channel.
    pub fn pack(patterns: &[Vec<Vec<ActivationCurve>>]) -> CurveTables {
        let mut t = CurveTables {
            ranges: vec![0],
            records: Vec::new(),
            points: Vec::new(),
        };
        for pattern in patterns {
            for ch in pattern {
                for c in ch {
                    let record = curve_record(c, &mut t.points);
                    t.records.push(record);
                }
                t.ranges.push(t.records.len() as u32);
            }
        }
        t
    }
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

/// The largest activation a set of channel curves reaches (as
/// `Model::max_activation`).
pub fn max_activation(curves: &[Vec<ActivationCurve>]) -> f64 {
    curves
        .iter()
        .map(|c| c.iter().map(|k| k.max_level()).sum::<f64>().min(1.0))
        .fold(0.0, f64::max)
}

/// The prescribed motions of `model` at `time_next`: rows of R - I with the
/// translation, and the centre.
pub fn motions_at(model: &Model, time_next: f64) -> Vec<Motion> {
    model
        .prescribed
        .iter()
        .map(|m| {
            let pose = m.pose(time_next);
            let (r, d, c) = (pose.rotation, pose.translation_m, pose.centre_m);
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
        .collect()
}
