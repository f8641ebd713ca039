//! Pass `element_forces` (twin of `shaders/element_forces.wgsl`).
//!
//! For element e with reference gradients B_a, volume V0, fibres (a0, c):
//!
//! F = I + sum_a u_a (x) B_a,  J = det F (refused if J <= 0),
//! P = P_yeoh(F) + P_v + sum_fibres (s / lambda) (F a0) (x) a0,
//! s = sigma_max (a_c fL(lambda) fV(lambda_dot) + fP(lambda)),
//! f_a = -V0 P B_a - sum_k gamma_ka K_hg q_k,  q_k = sum_b gamma_kb u_b,
//!
//! f_a being the force the element exerts on its node a.
//!
//! Viscoelastic tissue (a Prony series, [`crate::material::viscoelastic`])
//! adds P_v = F sum_i Q_i, the Q_i being per-element internal variables:
//! the pass reads those of the previous pass ([`Internal::prony`], the
//! flat array of `Model::history_stride()` floats per element, written
//! h = t(n) - t(n-1) before) and writes the new ones
//! ([`InternalMut::prony`]), with S_iso = F^-1 P_iso(F). Each element
//! writes only its own slots; the two arrays are swapped after the pass
//! (ping-pong), so that the pass can be repeated on the same inputs.
//! The output pass and the energy synchronisation make the same update
//! as a trial (nothing stored).

use super::deformation_gradient;
use crate::material::{muscle, viscoelastic, yeoh};
use crate::solver::Model;
use glam::{DMat3, DVec3};
use rayon::prelude::*;

/// The internal variables as the previous element pass left them, flat
/// over every element, and the time h = t(n) - t(n-1) since it ran.
#[derive(Clone, Copy, Debug)]
pub struct Internal<'a> {
    /// h, s (0 at the first step).
    pub h: f64,
    /// Prony internal variables, `Model::history_stride()` floats per
    /// element (empty when the tissue is elastic).
    pub prony: &'a [f64],
}

impl<'a> Internal<'a> {
    /// No internal variables: valid for an elastic model only.
    pub const NONE: Internal<'static> = Internal { h: 0.0, prony: &[] };

    /// Element `e`'s slices.
    #[inline]
    pub fn of(&self, model: &Model, e: usize) -> Internal<'a> {
        let s = model.history_stride();
        Internal {
            h: self.h,
            prony: if s == 0 {
                &[]
            } else {
                &self.prony[e * s..(e + 1) * s]
            },
        }
    }
}

/// Where an element pass writes the new internal variables (as [`Internal`]).
#[derive(Debug)]
pub struct InternalMut<'a> {
    pub prony: &'a mut [f64],
}

impl<'a> InternalMut<'a> {
    /// Each element's slices, in element order.
    fn split(self, model: &Model) -> Vec<InternalMut<'a>> {
        let s = model.history_stride();
        if s == 0 {
            (0..model.n_elements)
                .map(|_| InternalMut { prony: &mut [] })
                .collect()
        } else {
            self.prony
                .chunks_mut(s)
                .map(|prony| InternalMut { prony })
                .collect()
        }
    }
}

/// Rest internal variables of `model`: zero Prony history.
pub fn rest_internal(model: &Model) -> Vec<f64> {
    vec![0.0; model.history_stride() * model.n_elements]
}

/// The total first Piola-Kirchhoff stress of element `e` at F, Fdot, with
/// its internal variables `prev` (the element's slices, see [`Internal::of`])
/// and the largest fibre stretch; writes the new internal variables to
/// `next` (None: a trial, nothing is stored). Shared with the output pass.
#[inline]
pub fn element_stress(
    model: &Model,
    e: usize,
    f: DMat3,
    f_dot: DMat3,
    activation: &[f64],
    prev: Internal,
    next: Option<InternalMut>,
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
    if !prev.prony.is_empty() {
        let mut scratch = [0.0; viscoelastic::HISTORY_STRIDE];
        let out = match next {
            Some(n) => n.prony,
            None => &mut scratch[..prev.prony.len()],
        };
        p += viscous_stress(model, f, prev.h, prev.prony, out);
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
/// (or not finite), from its internal variables `prev` (its slices, see
/// [`Internal::of`]); the new ones go to `next` (None: a trial update,
/// nothing stored, as the energy synchronisation needs).
#[inline]
pub fn element_force(
    model: &Model,
    e: usize,
    u: &[[f64; 3]],
    v: &[[f64; 3]],
    activation: &[f64],
    prev: Internal,
    next: Option<InternalMut>,
) -> Result<[[f64; 3]; 8], f64> {
    let conn = &model.elements[e];
    let b = &model.gradients[e];
    let (f, f_dot) = deformation_gradient(conn, b, u, v);
    let j = f.determinant();
    if !(j > 0.0) || !j.is_finite() {
        return Err(j);
    }
    let (p, _) = element_stress(model, e, f, f_dot, activation, prev, next);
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

/// Runs the pass over all elements in parallel: reads the internal
/// variables `prev`, writes the new ones to `next` (same sizes). On
/// inversion, reports the lowest-numbered inverted element (deterministic
/// whatever the threads).
pub fn element_forces_with_internal(
    model: &Model,
    u: &[[f64; 3]],
    v: &[[f64; 3]],
    activation: &[f64],
    prev: Internal,
    next: InternalMut,
    forces: &mut [[[f64; 3]; 8]],
) -> Result<(), InvertedElement> {
    let next = next.split(model);
    let pass = |(e, (out, next)): (usize, (&mut [[f64; 3]; 8], InternalMut))| match element_force(
        model,
        e,
        u,
        v,
        activation,
        prev.of(model, e),
        Some(next),
    ) {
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
            .zip(next.into_par_iter())
            .with_min_len(256)
            .enumerate()
            .filter_map(pass)
            .min_by_key(|b| b.element)
    } else {
        forces
            .iter_mut()
            .zip(next)
            .enumerate()
            .filter_map(pass)
            .min_by_key(|b| b.element)
    };
    match bad {
        Some(b) => Err(b),
        None => Ok(()),
    }
}

/// The pass from rest internal variables (see [`rest_internal`]) with
/// h = 0, the new ones discarded: the forces of a first step. For an
/// elastic model, simply the element forces of (u, v).
pub fn element_forces(
    model: &Model,
    u: &[[f64; 3]],
    v: &[[f64; 3]],
    activation: &[f64],
    forces: &mut [[[f64; 3]; 8]],
) -> Result<(), InvertedElement> {
    let prev = rest_internal(model);
    let mut next = prev.clone();
    element_forces_with_internal(
        model,
        u,
        v,
        activation,
        Internal {
            h: 0.0,
            prony: &prev,
        },
        InternalMut { prony: &mut next },
        forces,
    )
}
