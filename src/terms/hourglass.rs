//! Hourglass control of the one-point hexahedron (see [`crate::element`]):
//! the stiffness that holds the four modes the centroid gradient does not
//! see.
//!
//! With the uniform-strain gradients B_a of an element, its hourglass
//! moments d_k = (h_k . X) / 8 and the shape vectors
//! gamma_ka = h_ka / 8 - B_a . d_k, the modes of a displacement u are
//!
//! q_k = sum_a gamma_ka u_a = (h_k . u) / 8 - (F - I) d_k,
//!
//! and the hourglass forces f_a = -sum_k gamma_ka K q_k, with the tensor
//! stiffness
//!
//! K = c_hg (32/5) mu V sum_a B_a (x) B_a
//!
//! (c_hg the coefficient, mu the shear modulus, V the volume). The factor
//! 32/5 makes a rectangular element of any aspect ratio exact in pure
//! bending of an incompressible beam: for a box, sum_a B_a (x) B_a =
//! diag(1/a^2, 1/b^2, 1/c^2) / 2, so the stiffness of every hourglass mode
//! in displacement component i is (16/5) mu V / l_i^2, which is what the
//! bending energy 1/2 (3 mu) kappa^2 I of the element demands once the
//! anticlastic (Poisson) companion mode, of relative amplitude nu = 1/2, is
//! counted: 4 mu V / l_i^2 / (1 + nu^2). The energy of the springs is
//! 1/2 sum_k q_k . K q_k. The WGSL twin is `shaders/terms/hourglass.wgsl`.

use crate::element::hex8;
use crate::params::Range;
use glam::{DMat3, DVec3};

/// The bending factor 32/5 of the stiffness (see the module doc).
pub const HOURGLASS_BENDING_FACTOR: f64 = 32.0 / 5.0;

crate::params::parameters! {
    /// The hourglass stiffness (scenario section `[solver]`).
    pub struct HourglassParams {
        /// c_hg: the stiffness as a fraction of the value that makes a
        /// rectangular element exact in pure bending of an incompressible
        /// beam.
        hourglass_coefficient: f64 = 1.0, unit "-", range Range::closed(0.0, 10.0),
            source "1: exact in pure bending (the module doc)";
    }
    gpu HourglassGpu;
}

/// The stiffness tensor K = c_hg (32/5) mu V sum_a B_a (x) B_a of an element
/// of gradients `b` and volume `volume`, N/m, as [xx, yy, zz, xy, yz, zx].
pub fn element_stiffness(
    p: &HourglassParams,
    b: &[[f64; 3]; 8],
    volume: f64,
    shear_modulus_pa: f64,
) -> [f64; 6] {
    let mut k = [0.0; 6];
    for ba in b {
        k[0] += ba[0] * ba[0];
        k[1] += ba[1] * ba[1];
        k[2] += ba[2] * ba[2];
        k[3] += ba[0] * ba[1];
        k[4] += ba[1] * ba[2];
        k[5] += ba[2] * ba[0];
    }
    let scale = p.hourglass_coefficient * HOURGLASS_BENDING_FACTOR * shear_modulus_pa * volume;
    k.map(|x| x * scale)
}

/// An upper bound of the hourglass modes' share of an element's wave
/// modulus, Pa: their frequencies are omega^2 = lambda(K) |gamma|^2 / m
/// <= c_hg (32/5) mu sum |B|^2 / (8 rho), below this modulus in the
/// volumetric bound 8 c^2 sum |B|^2 of the stable step.
#[inline]
pub fn wave_modulus_pa(p: &HourglassParams, shear_modulus_pa: f64) -> f64 {
    p.hourglass_coefficient * HOURGLASS_BENDING_FACTOR * shear_modulus_pa / 8.0
}

/// The symmetric stiffness [xx, yy, zz, xy, yz, zx] as a matrix.
#[inline(always)]
pub fn tensor(k: &[f64; 6]) -> DMat3 {
    DMat3::from_cols(
        DVec3::new(k[0], k[3], k[5]),
        DVec3::new(k[3], k[1], k[4]),
        DVec3::new(k[5], k[4], k[2]),
    )
}

/// The modes q_k = (h_k . u) / 8 - (F - I) d_k of an element with nodal
/// displacements `ua`, displacement gradient F - I and hourglass moments d_k.
#[inline(always)]
pub fn modes(ua: &[DVec3; 8], displacement_gradient: DMat3, moments: &[[f64; 3]; 4]) -> [DVec3; 4] {
    let h_dot_u = hex8::hourglass_sums(ua);
    // A loop, not `array::from_fn`: the latter stayed out of line and read
    // the gradient back from memory (a store-forwarding stall per mode).
    let mut q = [DVec3::ZERO; 4];
    for (k, qk) in q.iter_mut().enumerate() {
        *qk = h_dot_u[k] * 0.125 - displacement_gradient * DVec3::from_array(moments[k]);
    }
    q
}

/// The hourglass part of an element's nodal forces, in the form the
/// element pass assembles them: with w_k = K q_k, adds
/// sum_k w_k (x) d_k to `gradient_term` (the matrix M whose M B_a is the
/// gradient part of f_a) and returns the w_k / 8, so that
/// f_a = M B_a - sum_k h_ka w_k / 8. The same forces as
/// -sum_k gamma_ka K q_k, but the h_ka are +-1: adds instead of multiplies.
#[inline(always)]
pub fn accumulate_forces(
    k: DMat3,
    q: &[DVec3; 4],
    moments: &[[f64; 3]; 4],
    gradient_term: &mut DMat3,
) -> [DVec3; 4] {
    let mut w = [DVec3::ZERO; 4];
    for mode in 0..4 {
        let d = DVec3::from_array(moments[mode]);
        let wk = k * q[mode];
        // M += w_k (x) d_k: column j is w_k d_kj.
        *gradient_term += DMat3::from_cols(wk * d.x, wk * d.y, wk * d.z);
        w[mode] = wk * 0.125;
    }
    w
}

/// The energy 1/2 sum_k q_k . K q_k of the springs, J.
#[inline]
pub fn energy(k: DMat3, q: &[DVec3; 4]) -> f64 {
    0.5 * q.iter().map(|q| q.dot(k * *q)).sum::<f64>()
}
