//! Pass `element_forces` (twin of `shaders/element_forces.wgsl`).
//!
//! For element e with reference gradients B_a, volume V0, fibres (a0, c):
//!
//! F = I + sum_a u_a (x) B_a,  J = det F (refused if J <= 0),
//! P = P_yeoh(F) + sum_fibres (s / lambda) (F a0) (x) a0,
//! s = sigma_max (a_c fL(lambda) fV(lambda_dot) + fP(lambda)),
//! f_a = -V0 P B_a - sum_k gamma_ka K_hg q_k,  q_k = sum_b gamma_kb u_b,
//!
//! f_a being the force the element exerts on its node a.
//!
//! Viscoelastic tissue (a Prony series, [`crate::material::viscoelastic`])
//! adds P_v = F sum_i Q_i, the Q_i being per-element internal variables:
//! the pass reads those of the previous step (`history_prev`, the flat
//! array of `Model::history_stride()` floats per element) and writes the
//! new ones (`history_next`), with h = t(n) - t(n-1) and
//! S_iso = F^-1 P_iso(F). Each element writes only its own slots.

use super::deformation_gradient;
use crate::material::{muscle, viscoelastic, yeoh};
use crate::solver::Model;
use glam::{DMat3, DVec3};
use rayon::prelude::*;

/// The total first Piola-Kirchhoff stress of element `e`, with F and the
/// largest fibre stretch. Shared with the output pass.
#[inline]
pub fn element_stress(
    model: &Model,
    e: usize,
    f: DMat3,
    f_dot: DMat3,
    activation: &[f64],
) -> (DMat3, f64) {
    let mut p = yeoh::first_piola(&model.tissue, f);
    let mut max_stretch: f64 = 0.0;
    let lo = model.fibre_offsets[e] as usize;
    let hi = model.fibre_offsets[e + 1] as usize;
    for fibre in &model.fibres[lo..hi] {
        let a0 = DVec3::from_array(fibre.direction);
        let (stretch, rate) = muscle::fibre_stretch(f, f_dot, a0);
        let s = muscle::fibre_nominal_stress(
            &model.muscle,
            stretch,
            rate,
            activation[fibre.channel as usize],
        );
        p += muscle::fibre_first_piola(f, a0, s, stretch);
        max_stretch = max_stretch.max(stretch);
    }
    (p, max_stretch)
}

/// The viscous first Piola-Kirchhoff stress F sum_i Q_i(n) of element `e`
/// at deformation `f`, from the internal variables `prev` of the previous
/// step, `h` seconds before; writes the new internal variables to `next`.
/// Zero (and `next` untouched) when the tissue has no Prony terms.
#[inline]
pub fn viscous_stress(model: &Model, f: DMat3, h: f64, prev: &[f64], next: &mut [f64]) -> DMat3 {
    if !model.tissue.prony.is_active() {
        return DMat3::ZERO;
    }
    let s_iso = f.inverse() * yeoh::first_piola_isochoric(&model.tissue, f);
    f * viscoelastic::update(&model.tissue.prony, s_iso, h, prev, next)
}

/// Element-local nodal forces of element `e`, or its Jacobian when J <= 0
/// (or not finite). The equilibrium (elastic) response: without the
/// viscous stresses, see [`element_force_with_history`].
#[inline]
pub fn element_force(
    model: &Model,
    e: usize,
    u: &[[f64; 3]],
    v: &[[f64; 3]],
    activation: &[f64],
) -> Result<[[f64; 3]; 8], f64> {
    element_force_with_history(model, e, u, v, activation, 0.0, &[], &mut [])
}

/// Element-local nodal forces of element `e` including the viscous stress
/// of its internal variables: `prev` and `next` are the element's slices of
/// the history arrays (empty for the elastic response), `h` the time since
/// `prev` was written.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn element_force_with_history(
    model: &Model,
    e: usize,
    u: &[[f64; 3]],
    v: &[[f64; 3]],
    activation: &[f64],
    h: f64,
    prev: &[f64],
    next: &mut [f64],
) -> Result<[[f64; 3]; 8], f64> {
    let conn = &model.elements[e];
    let b = &model.gradients[e];
    let (f, f_dot) = deformation_gradient(conn, b, u, v);
    let j = f.determinant();
    if !(j > 0.0) || !j.is_finite() {
        return Err(j);
    }
    let (mut p, _) = element_stress(model, e, f, f_dot, activation);
    if !prev.is_empty() {
        p += viscous_stress(model, f, h, prev, next);
    }
    let v0 = model.volumes[e];
    let mut out = [[0.0; 3]; 8];
    for a in 0..8 {
        let fa = p * DVec3::from_array(b[a]) * (-v0);
        out[a] = fa.to_array();
    }
    let k = hourglass_tensor(&model.hourglass_stiffness[e]);
    let ua = conn.map(|n| DVec3::from_array(u[n as usize]));
    for g in &model.hourglass[e] {
        let mut q = DVec3::ZERO;
        for a in 0..8 {
            q += ua[a] * g[a];
        }
        let kq = k * q;
        for a in 0..8 {
            let h = kq * (-g[a]);
            out[a][0] += h.x;
            out[a][1] += h.y;
            out[a][2] += h.z;
        }
    }
    Ok(out)
}

/// The symmetric hourglass stiffness [xx, yy, zz, xy, yz, zx] as a matrix.
#[inline]
pub fn hourglass_tensor(k: &[f64; 6]) -> DMat3 {
    DMat3::from_cols(
        DVec3::new(k[0], k[3], k[5]),
        DVec3::new(k[3], k[1], k[4]),
        DVec3::new(k[5], k[4], k[2]),
    )
}

/// An element whose Jacobian became <= 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InvertedElement {
    pub element: usize,
    pub jacobian: f64,
}

/// Runs the pass over all elements in parallel. On inversion, reports the
/// lowest-numbered inverted element (deterministic whatever the threads).
pub fn element_forces(
    model: &Model,
    u: &[[f64; 3]],
    v: &[[f64; 3]],
    activation: &[f64],
    forces: &mut [[[f64; 3]; 8]],
) -> Result<(), InvertedElement> {
    let pass =
        |(e, out): (usize, &mut [[f64; 3]; 8])| match element_force(model, e, u, v, activation) {
            Ok(f) => {
                *out = f;
                None
            }
            Err(j) => Some(InvertedElement {
                element: e,
                jacobian: j,
            }),
        };
    let bad = if super::parallel(forces.len()) {
        forces
            .par_iter_mut()
            .with_min_len(256)
            .enumerate()
            .filter_map(pass)
            .min_by_key(|b| b.element)
    } else {
        forces
            .iter_mut()
            .enumerate()
            .filter_map(pass)
            .min_by_key(|b| b.element)
    };
    match bad {
        Some(b) => Err(b),
        None => Ok(()),
    }
}

/// The pass with viscoelastic internal variables: reads `history_prev`,
/// writes `history_next` (both `Model::history_stride()` floats per
/// element), `h` = t(n) - t(n-1). Falls back to [`element_forces`] when
/// the stride is 0.
#[allow(clippy::too_many_arguments)]
pub fn element_forces_with_history(
    model: &Model,
    u: &[[f64; 3]],
    v: &[[f64; 3]],
    activation: &[f64],
    h: f64,
    history_prev: &[f64],
    history_next: &mut [f64],
    forces: &mut [[[f64; 3]; 8]],
) -> Result<(), InvertedElement> {
    let stride = model.history_stride();
    if stride == 0 {
        return element_forces(model, u, v, activation, forces);
    }
    let pass = |(e, (out, next)): (usize, (&mut [[f64; 3]; 8], &mut [f64]))| {
        let prev = &history_prev[e * stride..(e + 1) * stride];
        match element_force_with_history(model, e, u, v, activation, h, prev, next) {
            Ok(f) => {
                *out = f;
                None
            }
            Err(j) => Some(InvertedElement {
                element: e,
                jacobian: j,
            }),
        }
    };
    let bad = if super::parallel(forces.len()) {
        forces
            .par_iter_mut()
            .zip(history_next.par_chunks_mut(stride))
            .with_min_len(256)
            .enumerate()
            .filter_map(pass)
            .min_by_key(|b| b.element)
    } else {
        forces
            .iter_mut()
            .zip(history_next.chunks_mut(stride))
            .enumerate()
            .filter_map(pass)
            .min_by_key(|b| b.element)
    };
    match bad {
        Some(b) => Err(b),
        None => Ok(()),
    }
}
