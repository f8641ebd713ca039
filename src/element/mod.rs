//! The Total Lagrangian 8-node hexahedron.
//!
//! glossa integrates each hexahedron at one point (its centroid) with the
//! uniform-strain gradient of Flanagan & Belytschko (1981), and stabilises the
//! four zero-energy hourglass modes with a stiffness proportional to the
//! shear modulus, as TLED does (Joldes, Wittek & Miller 2009). The
//! hourglass stiffness is a tensor, K_hg = (32/5) mu V sum_a B_a (x) B_a,
//! which makes a rectangular element of any aspect ratio exact in pure
//! bending of an incompressible beam (the derivation is at
//! [`crate::terms::hourglass`]); a scalar stiffness
//! would be exact for one aspect ratio only. Why this element and not full
//! 2x2x2 integration:
//!
//! - Near incompressibility: with a single volumetric sample per element the
//!   volumetric constraint count equals the element count (as for mean
//!   dilatation), so the element does not lock; 2x2x2 full integration
//!   imposes eight constraints per element and locks.
//! - Cost: one stress evaluation per element instead of eight, which is what
//!   makes thousands of activation patterns affordable, on the CPU and on GPUs.
//! - Hourglass modes are isochoric to first order, so stabilising them with
//!   the shear modulus (not the bulk modulus) adds no volumetric stiffness.
//!
//! The price is that the stabilisation, not the material law, holds
//! whatever part of the shape lies in the hourglass modes. Each element
//! reports the energy of its hourglass springs, 1/2 sum_k q_k . K_hg q_k
//! (`ElementOutput::hourglass_energy`), and a run reports that energy's
//! share of the strain energy (`Summary::hourglass`); one-point elements
//! are usually trusted while the share stays under a tenth. With this
//! stiffness the share is not all error: an element bent within itself
//! stores its bending energy in these springs, rightly for a rectangle of
//! linear material in pure bending. But the springs are linear, with the
//! shear modulus at rest, so where the share is large the answer rests on
//! that calibration rather than on the Yeoh and fibre laws, and a finer
//! mesh, which bends across elements instead, is the check.
//!
//! The passes never form the hourglass shape vectors gamma_k = h_k / 8 -
//! B (h_k . X) / 8. They keep each element's hourglass moments
//! d_k = (h_k . X) / 8 ([`hex8::hourglass_moments`]) and write the modes
//! as q_k = (h_k . u) / 8 - (F - I) d_k. The h_k are +-1 patterns, so the
//! modes and their forces become signed sums of nodal vectors, the part
//! along B joins the stress term, and an element stores 12 numbers for its
//! hourglass modes instead of 32 (the test
//! `hourglass_forces_equal_the_shape_vector_form` checks the two forms).
//!
//! Node order is that of VTK and Abaqus C3D8: nodes 0-3 on the face
//! zeta = -1, counter-clockwise seen from +zeta, nodes 4-7 above them.

pub mod hex8;

use glam::{DMat3, DVec3};

/// The mean deformation gradient F = I + sum_a u_a (x) B_a of an element
/// with nodes `conn` and uniform-strain gradients `b`, and its rate
/// Fdot = sum_a v_a (x) B_a.
#[inline(always)]
pub fn deformation_gradient(
    conn: &[u32; 8],
    b: &[[f64; 3]; 8],
    u: &[[f64; 3]],
    v: &[[f64; 3]],
) -> (DMat3, DMat3) {
    let mut f = DMat3::IDENTITY;
    let mut f_dot = DMat3::ZERO;
    for a in 0..8 {
        let n = conn[a] as usize;
        let ua = DVec3::from_array(u[n]);
        let va = DVec3::from_array(v[n]);
        let ba = b[a];
        // outer(ua, ba): column j is ua * ba[j].
        f.x_axis += ua * ba[0];
        f.y_axis += ua * ba[1];
        f.z_axis += ua * ba[2];
        f_dot.x_axis += va * ba[0];
        f_dot.y_axis += va * ba[1];
        f_dot.z_axis += va * ba[2];
    }
    (f, f_dot)
}

/// F^-T and J = det F from the cofactor matrix cof F = J F^-T, whose columns
/// are cross products of the columns of F (cheaper than det plus inverse).
#[inline(always)]
pub fn inverse_transpose_and_det(f: DMat3) -> (DMat3, f64) {
    let cof = DMat3::from_cols(
        f.y_axis.cross(f.z_axis),
        f.z_axis.cross(f.x_axis),
        f.x_axis.cross(f.y_axis),
    );
    let j = f.x_axis.dot(cof.x_axis);
    (cof * (1.0 / j), j)
}

/// tr(F^T F).
#[inline]
pub fn trace_ftf(f: DMat3) -> f64 {
    f.x_axis.length_squared() + f.y_axis.length_squared() + f.z_axis.length_squared()
}
