//! Pass `element_outputs` (twin of `shaders/passes/element_outputs.wgsl`): the
//! fields written at output times, per element.

use super::element_forces::{element_stress, Internal};
use crate::element::{deformation_gradient, hex8};
use crate::model::Model;
use crate::terms::{anisotropy, fibre, hourglass, measures, ogden, volumetric, yeoh};
use glam::{DMat3, DVec3};
use rayon::prelude::*;

/// Declares the output fields of an element once: the f64 struct the CPU
/// fills, its f32 twin that the WGSL pass writes (`ElementOutput` in
/// `shaders/passes/element_outputs.wgsl`, the same names in the same
/// order; the layout test checks it), and the conversion between them.
macro_rules! element_output_fields {
    ($( $(#[doc = $doc:literal])* $field:ident ),* $(,)?) => {
        /// Output fields of one element.
        #[derive(Clone, Copy, Debug, Default, PartialEq)]
        pub struct ElementOutput {
            $( $(#[doc = $doc])* pub $field: f64, )*
        }

        /// The f32 twin of [`ElementOutput`] that the GPU pass writes.
        #[repr(C)]
        #[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
        pub struct ElementOutputGpu {
            $( pub $field: f32, )*
        }

        impl ElementOutputGpu {
            /// In f64.
            pub fn to_f64(&self) -> ElementOutput {
                ElementOutput { $( $field: self.$field as f64, )* }
            }

            /// Each member's name and byte offset, for the layout test.
            pub fn members() -> Vec<(&'static str, usize)> {
                vec![$( (stringify!($field), std::mem::offset_of!(ElementOutputGpu, $field)), )*]
            }
        }
    };
}

element_output_fields! {
    /// Von Mises equivalent logarithmic strain, dimensionless.
    von_mises_strain,
    /// Von Mises Cauchy stress, Pa.
    von_mises_stress,
    /// Largest fibre stretch of the element's fibres (1 without fibres).
    fibre_stretch,
    /// Largest activation among the element's fibres.
    activation,
    /// det F of the mean deformation gradient.
    jacobian,
    /// Stored energy: V0 (W_yeoh + sum W_passive fibre) + hourglass energy, J.
    strain_energy,
    /// Exact current volume of the deformed trilinear hexahedron, m^3.
    current_volume,
    /// The part of `strain_energy` held by the hourglass springs,
    /// 1/2 sum_k q_k . K q_k (J): the energy of the modes the one-point
    /// gradient does not see. Its share of the strain energy says how much
    /// of the answer the stabilisation, not the material, carries.
    hourglass_energy,
}

impl ElementOutput {
    /// The share of the element's strain energy held by its hourglass
    /// springs, in [0, 1]; 0 for an element that stores no energy.
    pub fn hourglass_share(&self) -> f64 {
        if self.strain_energy > 0.0 {
            self.hourglass_energy / self.strain_energy
        } else {
            0.0
        }
    }
}

/// The cell fields of a frame (`frames/frame_NNNN.vtu`), by name, each
/// read from an element's outputs.
pub const FRAME_FIELDS: &[(&str, fn(&ElementOutput) -> f64)] = &[
    ("von_mises_strain", |o| o.von_mises_strain),
    ("von_mises_stress", |o| o.von_mises_stress),
    ("fibre_stretch", |o| o.fibre_stretch),
    ("activation", |o| o.activation),
    ("hourglass_share", ElementOutput::hourglass_share),
];

/// Output fields of element `e` with its internal variables `prev` (its
/// slices, see [`Internal::of`]): the stress is that of a trial update of
/// the internal variables (the Prony terms' viscous stress, the fibres'
/// contractile rates advanced over h), nothing stored: the rates are read,
/// never advanced. The strain energy is the
/// equilibrium one (the energy held in the Prony terms is not counted).
pub fn element_output(
    model: &Model,
    e: usize,
    u: &[[f64; 3]],
    v: &[[f64; 3]],
    activation: &[f64],
    prev: Internal,
) -> ElementOutput {
    let conn = &model.elements[e];
    let (f, f_dot) = deformation_gradient(conn, &model.gradients[e], u, v);
    let j = f.determinant();
    // The viscous update needs F^-1: skipped (as the stress is) when J <= 0.
    let prev = if j > 0.0 {
        prev
    } else {
        Internal { prony: &[], ..prev }
    };
    let stress = element_stress(model, e, f, f_dot, activation, prev, None);
    let (p, max_stretch) = (stress.first_piola, stress.max_fibre_stretch);
    let lo = model.fibre_offsets[e] as usize;
    let hi = model.fibre_offsets[e + 1] as usize;
    let t = &model.tissue;
    // The elastic energy at the element's present stiffening.
    let mut energy = (yeoh::strain_energy(&t.yeoh, f) + ogden::strain_energy(&t.ogden, f))
        * stress.stiffening
        + volumetric::strain_energy(&t.volumetric, j.ln());
    let mut act: f64 = 0.0;
    for entry in &model.fibres[lo..hi] {
        let stretch = (f * DVec3::from_array(entry.direction)).length();
        if entry.channel == anisotropy::TISSUE_FIBRE {
            energy += anisotropy::energy(&t.anisotropy, stretch);
            continue;
        }
        energy += fibre::passive_energy(&model.fibre, stretch);
        act = act.max(activation[entry.channel as usize]);
    }
    let k = hourglass::tensor(&model.hourglass_stiffness[e]) * stress.stiffening;
    let ua = conn.map(|n| DVec3::from_array(u[n as usize]));
    let modes = hourglass::modes(&ua, f - DMat3::IDENTITY, &model.hourglass_moments[e]);
    let hg = hourglass::energy(k, &modes);
    let mut x = [[0.0; 3]; 8];
    for a in 0..8 {
        let n = conn[a] as usize;
        let r = model.reference_positions[n];
        x[a] = [r[0] + u[n][0], r[1] + u[n][1], r[2] + u[n][2]];
    }
    ElementOutput {
        von_mises_strain: measures::von_mises_strain(f),
        von_mises_stress: if j > 0.0 {
            measures::von_mises_stress(measures::cauchy(p, f))
        } else {
            f64::NAN
        },
        // A muscle's fibre has a positive stretch; the tissue's reinforcement
        // is not counted.
        fibre_stretch: if max_stretch > 0.0 { max_stretch } else { 1.0 },
        activation: act,
        jacobian: j,
        strain_energy: model.volumes[e] * energy + hg,
        current_volume: hex8::volume(&x),
        hourglass_energy: hg,
    }
}

/// Runs the pass over all elements with the internal variables `internal`
/// as the last element pass left them.
pub fn element_outputs(
    model: &Model,
    u: &[[f64; 3]],
    v: &[[f64; 3]],
    activation: &[f64],
    internal: Internal,
    out: &mut Vec<ElementOutput>,
) {
    out.resize(model.n_elements, ElementOutput::default());
    let pass = |(e, o): (usize, &mut ElementOutput)| {
        *o = element_output(model, e, u, v, activation, internal.of(model, e))
    };
    if crate::backend::cpu::parallel(out.len()) {
        out.par_iter_mut()
            .with_min_len(256)
            .enumerate()
            .for_each(pass);
    } else {
        out.iter_mut().enumerate().for_each(pass);
    }
}
