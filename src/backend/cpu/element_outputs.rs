//! Pass `element_outputs` (twin of `shaders/element_outputs.wgsl`): the
//! fields written at output times, per element.

use super::deformation_gradient;
use super::element_forces::{element_stress, Internal};
use crate::element::hex8;
use crate::material::{measures, muscle, yeoh};
use crate::solver::Model;
use glam::{DMat3, DVec3};
use rayon::prelude::*;

/// Output fields of one element.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ElementOutput {
    /// Von Mises equivalent logarithmic strain, dimensionless.
    pub von_mises_strain: f64,
    /// Von Mises Cauchy stress, Pa.
    pub von_mises_stress: f64,
    /// Largest fibre stretch of the element's fibres (1 without fibres).
    pub fibre_stretch: f64,
    /// Largest activation among the element's fibres.
    pub activation: f64,
    /// det F of the mean deformation gradient.
    pub jacobian: f64,
    /// Stored energy: V0 (W_yeoh + sum W_passive fibre) + hourglass energy, J.
    pub strain_energy: f64,
    /// Exact current volume of the deformed trilinear hexahedron, m^3.
    pub current_volume: f64,
    /// The part of `strain_energy` held by the hourglass springs,
    /// 1/2 sum_k q_k . K q_k (J): the energy of the modes the one-point
    /// gradient does not see. Its share of the strain energy says how much
    /// of the answer the stabilisation, not the material, carries.
    pub hourglass_energy: f64,
}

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
    let (p, max_stretch) = element_stress(model, e, f, f_dot, activation, prev, None);
    let lo = model.fibre_offsets[e] as usize;
    let hi = model.fibre_offsets[e + 1] as usize;
    let mut energy = yeoh::strain_energy(&model.tissue, f);
    let mut act: f64 = 0.0;
    for fibre in &model.fibres[lo..hi] {
        let stretch = (f * DVec3::from_array(fibre.direction)).length();
        energy += muscle::passive_energy(&model.muscle, stretch);
        act = act.max(activation[fibre.channel as usize]);
    }
    let k = super::element_forces::hourglass_tensor(&model.hourglass_stiffness[e]);
    let ua = conn.map(|n| DVec3::from_array(u[n as usize]));
    let modes = super::element_forces::hourglass_modes(
        &ua,
        f - DMat3::IDENTITY,
        &model.hourglass_moments[e],
    );
    let hg: f64 = 0.5 * modes.iter().map(|q| q.dot(k * *q)).sum::<f64>();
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
        fibre_stretch: if hi > lo { max_stretch } else { 1.0 },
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
    if super::parallel(out.len()) {
        out.par_iter_mut()
            .with_min_len(256)
            .enumerate()
            .for_each(pass);
    } else {
        out.iter_mut().enumerate().for_each(pass);
    }
}
