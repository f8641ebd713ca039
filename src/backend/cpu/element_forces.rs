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

use super::deformation_gradient;
use crate::material::{muscle, yeoh};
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

/// Element-local nodal forces of element `e`, or its Jacobian when J <= 0
/// (or not finite).
#[inline]
pub fn element_force(
    model: &Model,
    e: usize,
    u: &[[f64; 3]],
    v: &[[f64; 3]],
    activation: &[f64],
) -> Result<[[f64; 3]; 8], f64> {
    let conn = &model.elements[e];
    let b = &model.gradients[e];
    let (f, f_dot) = deformation_gradient(conn, b, u, v);
    let j = f.determinant();
    if !(j > 0.0) || !j.is_finite() {
        return Err(j);
    }
    let (p, _) = element_stress(model, e, f, f_dot, activation);
    let v0 = model.volumes[e];
    let mut out = [[0.0; 3]; 8];
    for a in 0..8 {
        let fa = p * DVec3::from_array(b[a]) * (-v0);
        out[a] = fa.to_array();
    }
    let k = hourglass_tensor(&model.hourglass_stiffness[e]);
    for g in &model.hourglass[e] {
        let mut q = DVec3::ZERO;
        for a in 0..8 {
            q += DVec3::from_array(u[conn[a] as usize]) * g[a];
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
