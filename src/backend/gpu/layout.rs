//! The structs shared with WGSL: `#[repr(C)]` plain old data, each the twin
//! of the struct of the same name in `shaders/common/structs.wgsl` or in a
//! term's `shaders/terms/<term>.wgsl` (the terms' parameter twins are in
//! their own modules, `src/terms/<term>.rs`).
//!
//! KEEP IN SYNC with the WGSL: `tests/gpu.rs` checks every
//! member's offset and every struct's size against naga's reflection of the
//! WGSL. Only 4-byte scalars and `vec4<f32>` members are used, so the WGSL
//! layout rules (alignment of vec4 is 16) and C's agree once the structs are
//! padded to 16 bytes.

use crate::backend::cpu::passes::element_outputs::ElementOutputGpu;
use bytemuck::{Pod, Zeroable};

/// The counts of the model and the chunk, and the loads (`model`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct ModelParams {
    pub n_nodes: u32,
    pub n_elements: u32,
    pub n_channels: u32,
    /// Patterns in this chunk.
    pub batch: u32,
    pub n_obstacles: u32,
    pub n_motions: u32,
    /// `Model::history_stride()`: floats of Prony internal variables per element.
    pub history_stride: u32,
    /// Entries of `Model::fibres`.
    pub n_fibres: u32,
    /// `Model::has_friction()` as 0 or 1.
    pub has_friction: u32,
    pub density_kg_m3: f32,
    pub damping_alpha_per_s: f32,
    pub _pad0: u32,
    pub gravity_x: f32,
    pub gravity_y: f32,
    pub gravity_z: f32,
    pub _pad1: u32,
}

/// One step's uniforms (`step`, at a dynamic offset).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct StepParams {
    pub time: f32,
    pub time_next: f32,
    pub dt: f32,
    pub dt_velocity: f32,
    pub step: u32,
    pub motion_base: u32,
    /// h = t(n) - t(n-1), s.
    pub dt_previous: f32,
    /// The half of the ping-pong internal variables the previous element
    /// pass wrote (n mod 2).
    pub parity: u32,
}

/// Static data of one element (`elements`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct ElementData {
    pub nodes: [u32; 8],
    pub b: [f32; 24],
    pub hg_moments: [f32; 12],
    pub k_hg: [f32; 6],
    pub volume: f32,
    pub fibre_start: u32,
    pub fibre_count: u32,
    /// The element's density over the tissue's (mass scaling), for its
    /// critical step.
    pub mass_scale: f32,
    pub _pad1: u32,
    pub _pad2: u32,
}

/// One fibre of an element (`fibres`, shaders/terms/fibre.wgsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Fibre {
    pub dir_x: f32,
    pub dir_y: f32,
    pub dir_z: f32,
    pub channel: u32,
}

/// Static data of one node (`nodes`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct NodeData {
    pub ref_x: f32,
    pub ref_y: f32,
    pub ref_z: f32,
    pub mass: f32,
    pub contact_k: f32,
    /// fixed_mask | 0x80 on the surface | motion_mask << 8 | motion << 16.
    pub constraint: u32,
    pub gather_start: u32,
    pub gather_count: u32,
    /// The node's anchor strands: `anchor_strands[anchor_start ..][.. anchor_count]`.
    pub anchor_start: u32,
    pub anchor_count: u32,
    pub _pad0: u32,
    pub _pad1: u32,
}

/// One strand of an external muscle anchor on one node (`anchor_strands`, shaders/terms/anchors.wgsl): the
/// resolved [`crate::terms::anchors::AnchorEntry`] with its anchor's
/// point and channel copied in, so that the node pass reads one record.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct AnchorStrand {
    /// The anchor point A, m.
    pub pos_x: f32,
    pub pos_y: f32,
    pub pos_z: f32,
    /// The activation channel of the anchor's muscle.
    pub channel: u32,
    /// w_i F_max, N.
    pub max_force: f32,
    /// L_i = |A - X_i|, m.
    pub rest_length: f32,
    pub _pad0: u32,
    pub _pad1: u32,
}

/// An activation curve (`curves`, shaders/terms/activation.wgsl): kind 0 constant, 1 ramp, 2 piecewise.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Curve {
    pub kind: u32,
    pub level: f32,
    pub start: f32,
    pub rise: f32,
    pub first_point: u32,
    pub n_points: u32,
    pub _pad0: u32,
    pub _pad1: u32,
}

/// A prescribed motion at one step (`motions`): rows of R - I with the
/// translation in the fourth column, and the centre.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Motion {
    pub r0: [f32; 4],
    pub r1: [f32; 4],
    pub r2: [f32; 4],
    pub centre: [f32; 4],
}

/// A signed-distance grid header (`obstacles`, shaders/terms/contact.wgsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Obstacle {
    pub origin_x: f32,
    pub origin_y: f32,
    pub origin_z: f32,
    pub spacing: f32,
    pub dims_x: u32,
    pub dims_y: u32,
    pub dims_z: u32,
    pub offset: u32,
    pub thickness: f32,
    /// Coulomb friction coefficient mu_f.
    pub friction: f32,
    /// The prescribed motion the obstacle moves with (`u32::MAX`: none).
    pub motion: u32,
    pub _pad2: u32,
}

/// A pattern's first failure (`status`); `u32::MAX` is none.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Pod, Zeroable)]
pub struct Status {
    pub inverted_step: u32,
    pub inverted_element: u32,
    pub diverged_step: u32,
    pub diverged_node: u32,
}

impl Status {
    pub const NONE: Status = Status {
        inverted_step: u32::MAX,
        inverted_element: u32::MAX,
        diverged_step: u32::MAX,
        diverged_node: u32::MAX,
    };
}

/// A shared struct's WGSL name, size in bytes and (member, offset) pairs.
pub type StructLayout = (&'static str, usize, Vec<(&'static str, usize)>);

/// Every shared struct with its WGSL name, size and member offsets, for
/// the layout test.
pub fn reflection() -> Vec<StructLayout> {
    use std::mem::{offset_of, size_of};
    macro_rules! layout {
        ($t:ident { $($f:ident),* $(,)? }) => {
            (stringify!($t), size_of::<$t>(), vec![$((stringify!($f), offset_of!($t, $f))),*])
        };
    }
    vec![
        layout!(ModelParams {
            n_nodes,
            n_elements,
            n_channels,
            batch,
            n_obstacles,
            n_motions,
            history_stride,
            n_fibres,
            has_friction,
            density_kg_m3,
            damping_alpha_per_s,
            _pad0,
            gravity_x,
            gravity_y,
            gravity_z,
            _pad1
        }),
        layout!(StepParams {
            time,
            time_next,
            dt,
            dt_velocity,
            step,
            motion_base,
            dt_previous,
            parity
        }),
        layout!(ElementData {
            nodes,
            b,
            hg_moments,
            k_hg,
            volume,
            fibre_start,
            fibre_count,
            mass_scale,
            _pad1,
            _pad2
        }),
        layout!(Fibre {
            dir_x,
            dir_y,
            dir_z,
            channel
        }),
        layout!(NodeData {
            ref_x,
            ref_y,
            ref_z,
            mass,
            contact_k,
            constraint,
            gather_start,
            gather_count,
            anchor_start,
            anchor_count,
            _pad0,
            _pad1
        }),
        layout!(AnchorStrand {
            pos_x,
            pos_y,
            pos_z,
            channel,
            max_force,
            rest_length,
            _pad0,
            _pad1
        }),
        layout!(Curve {
            kind,
            level,
            start,
            rise,
            first_point,
            n_points,
            _pad0,
            _pad1
        }),
        layout!(Motion { r0, r1, r2, centre }),
        layout!(Obstacle {
            origin_x,
            origin_y,
            origin_z,
            spacing,
            dims_x,
            dims_y,
            dims_z,
            offset,
            thickness,
            friction,
            motion,
            _pad2
        }),
        layout!(Status {
            inverted_step,
            inverted_element,
            diverged_step,
            diverged_node
        }),
        (
            "ElementOutput",
            size_of::<ElementOutputGpu>(),
            ElementOutputGpu::members(),
        ),
    ]
}
