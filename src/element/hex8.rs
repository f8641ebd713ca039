//! Shape functions, Jacobians and precomputed reference data of the hex8.

/// Natural coordinates (xi, eta, zeta) of the eight nodes.
pub const NODE_NATURAL: [[f64; 3]; 8] = [
    [-1.0, -1.0, -1.0],
    [1.0, -1.0, -1.0],
    [1.0, 1.0, -1.0],
    [-1.0, 1.0, -1.0],
    [-1.0, -1.0, 1.0],
    [1.0, -1.0, 1.0],
    [1.0, 1.0, 1.0],
    [-1.0, 1.0, 1.0],
];

/// The six faces of the hexahedron (VTK cell type 12 order of nodes), each
/// ordered so that its right-hand normal points out of a positively
/// oriented element: zeta = -1, zeta = +1, eta = -1, xi = +1, eta = +1,
/// xi = -1.
pub const FACES: [[usize; 4]; 6] = [
    [0, 3, 2, 1],
    [4, 5, 6, 7],
    [0, 1, 5, 4],
    [1, 2, 6, 5],
    [2, 3, 7, 6],
    [3, 0, 4, 7],
];

/// The element (i, j, k) of a structured grid whose node (i, j, k) is
/// `node(i, j, k)`, in this element's node order (the order of
/// [`NODE_NATURAL`], i along xi, j along eta, k along zeta).
pub fn grid_cell(
    i: usize,
    j: usize,
    k: usize,
    node: impl Fn(usize, usize, usize) -> u32,
) -> [u32; 8] {
    let mut cell = [0; 8];
    for (c, xi) in cell.iter_mut().zip(NODE_NATURAL) {
        let step = |x: f64| usize::from(x > 0.0);
        *c = node(i + step(xi[0]), j + step(xi[1]), k + step(xi[2]));
    }
    cell
}

/// The four hourglass base vectors h_k (Flanagan & Belytschko 1981): the
/// nodal patterns xi*eta, eta*zeta, zeta*xi and xi*eta*zeta, which one-point
/// integration cannot see.
pub const HOURGLASS_BASE: [[f64; 8]; 4] = [
    [1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0],
    [1.0, 1.0, -1.0, -1.0, -1.0, -1.0, 1.0, 1.0],
    [1.0, -1.0, -1.0, 1.0, -1.0, 1.0, 1.0, -1.0],
    [-1.0, 1.0, -1.0, 1.0, 1.0, -1.0, 1.0, -1.0],
];

/// The 2x2x2 Gauss points, at +-1/sqrt(3).
pub fn gauss_points() -> [[f64; 3]; 8] {
    let g = 1.0 / 3f64.sqrt();
    let mut p = [[0.0; 3]; 8];
    for (a, n) in NODE_NATURAL.iter().enumerate() {
        p[a] = [n[0] * g, n[1] * g, n[2] * g];
    }
    p
}

/// Trilinear shape functions N_a(xi) = (1 + xi xi_a)(1 + eta eta_a)(1 + zeta zeta_a) / 8.
pub fn shape_functions(xi: [f64; 3]) -> [f64; 8] {
    let mut n = [0.0; 8];
    for (a, na) in NODE_NATURAL.iter().enumerate() {
        n[a] = 0.125 * (1.0 + xi[0] * na[0]) * (1.0 + xi[1] * na[1]) * (1.0 + xi[2] * na[2]);
    }
    n
}

/// Derivatives dN_a / dxi_j of the shape functions at `xi`.
pub fn shape_derivatives(xi: [f64; 3]) -> [[f64; 3]; 8] {
    let mut d = [[0.0; 3]; 8];
    for (a, na) in NODE_NATURAL.iter().enumerate() {
        let fx = 1.0 + xi[0] * na[0];
        let fy = 1.0 + xi[1] * na[1];
        let fz = 1.0 + xi[2] * na[2];
        d[a] = [
            0.125 * na[0] * fy * fz,
            0.125 * fx * na[1] * fz,
            0.125 * fx * fy * na[2],
        ];
    }
    d
}

/// The Jacobian matrix J_ij = dX_i / dxi_j at `xi` for nodal positions `x`.
pub fn jacobian(x: &[[f64; 3]; 8], xi: [f64; 3]) -> [[f64; 3]; 3] {
    let d = shape_derivatives(xi);
    let mut j = [[0.0; 3]; 3];
    for a in 0..8 {
        for r in 0..3 {
            for c in 0..3 {
                j[r][c] += x[a][r] * d[a][c];
            }
        }
    }
    j
}

/// Determinant of a 3x3 matrix.
pub fn det3(m: &[[f64; 3]; 3]) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

/// Element volume by 2x2x2 Gauss quadrature (exact for the trilinear map).
pub fn volume(x: &[[f64; 3]; 8]) -> f64 {
    gauss_points().iter().map(|&g| det3(&jacobian(x, g))).sum()
}

/// The uniform-strain gradient operator of Flanagan & Belytschko:
/// B_a = (1/V) integral of dN_a/dX over the element, so that the element's
/// mean deformation gradient is F = sum_a x_a (x) B_a exactly.
/// Returns (B, V). Integrated by 2x2x2 Gauss quadrature, exact here.
pub fn uniform_gradient(x: &[[f64; 3]; 8]) -> ([[f64; 3]; 8], f64) {
    let mut b = [[0.0; 3]; 8];
    let mut vol = 0.0;
    for g in gauss_points() {
        let j = jacobian(x, g);
        let detj = det3(&j);
        let jinv = inverse3(&j, detj);
        let d = shape_derivatives(g);
        for a in 0..8 {
            // dN/dX_i = dN/dxi_k * dxi_k/dX_i = d[a][k] * Jinv[k][i]
            for i in 0..3 {
                let mut s = 0.0;
                for k in 0..3 {
                    s += d[a][k] * jinv[k][i];
                }
                b[a][i] += s * detj;
            }
        }
        vol += detj;
    }
    for ba in b.iter_mut() {
        for v in ba.iter_mut() {
            *v /= vol;
        }
    }
    (b, vol)
}

/// Inverse of a 3x3 matrix given its determinant.
pub fn inverse3(m: &[[f64; 3]; 3], det: f64) -> [[f64; 3]; 3] {
    let inv_det = 1.0 / det;
    [
        [
            (m[1][1] * m[2][2] - m[1][2] * m[2][1]) * inv_det,
            (m[0][2] * m[2][1] - m[0][1] * m[2][2]) * inv_det,
            (m[0][1] * m[1][2] - m[0][2] * m[1][1]) * inv_det,
        ],
        [
            (m[1][2] * m[2][0] - m[1][0] * m[2][2]) * inv_det,
            (m[0][0] * m[2][2] - m[0][2] * m[2][0]) * inv_det,
            (m[0][2] * m[1][0] - m[0][0] * m[1][2]) * inv_det,
        ],
        [
            (m[1][0] * m[2][1] - m[1][1] * m[2][0]) * inv_det,
            (m[0][1] * m[2][0] - m[0][0] * m[2][1]) * inv_det,
            (m[0][0] * m[1][1] - m[0][1] * m[1][0]) * inv_det,
        ],
    ]
}

/// The hourglass moments d_k = (h_k . x) / 8 of the nodal positions `x`:
/// per base vector h_k, the 3-vector sum_a h_ka x_a / 8. Zero for a
/// parallelepiped, whose positions are linear in the natural coordinates.
pub fn hourglass_moments(x: &[[f64; 3]; 8]) -> [[f64; 3]; 4] {
    let mut d = [[0.0; 3]; 4];
    for (dk, h) in d.iter_mut().zip(&HOURGLASS_BASE) {
        for a in 0..8 {
            for i in 0..3 {
                dk[i] += 0.125 * h[a] * x[a][i];
            }
        }
    }
    d
}

/// The sums h_k . u = sum_a h_ka u_a of eight nodal vectors for the four
/// hourglass base vectors (signed sums: every h_ka is +-1). Generic over
/// the vector: glam's `DVec3` for one element, the lane vectors of
/// [`crate::simd`] for several at once.
#[inline(always)]
pub fn hourglass_sums<V>(u: &[V; 8]) -> [V; 4]
where
    V: Copy + std::ops::Add<Output = V> + std::ops::Sub<Output = V> + std::ops::Neg<Output = V>,
{
    // Shared partial sums of the sign patterns of HOURGLASS_BASE.
    let (s01, d01) = (u[0] + u[1], u[0] - u[1]);
    let (s23, d23) = (u[2] + u[3], u[2] - u[3]);
    let (s45, d45) = (u[4] + u[5], u[4] - u[5]);
    let (s67, d67) = (u[6] + u[7], u[6] - u[7]);
    [
        (d01 + d23) + (d45 + d67),
        (s01 - s23) - (s45 - s67),
        (d01 - d23) - (d45 - d67),
        -(d01 + d23) + (d45 + d67),
    ]
}

/// Flanagan-Belytschko hourglass shape vectors gamma_k = (h_k - (h_k . x_i) B_i) / 8
/// in the reference configuration: they are orthogonal to every linear field,
/// so they measure only the hourglass part of a displacement.
/// gamma_ka = h_ka / 8 - B_a . d_k with d_k the [`hourglass_moments`].
pub fn hourglass_vectors(x: &[[f64; 3]; 8], b: &[[f64; 3]; 8]) -> [[f64; 8]; 4] {
    let mut gamma = [[0.0; 8]; 4];
    let d = hourglass_moments(x);
    for (k, h) in HOURGLASS_BASE.iter().enumerate() {
        for a in 0..8 {
            gamma[k][a] =
                0.125 * h[a] - (d[k][0] * b[a][0] + d[k][1] * b[a][1] + d[k][2] * b[a][2]);
        }
    }
    gamma
}

/// Scaled Jacobian quality of an element: the smallest, over its eight
/// corners, of det[e1 e2 e3] / (|e1||e2||e3|) for the three edges leaving
/// the corner. 1 for a cube, <= 0 for an inverted corner.
pub fn scaled_jacobian(x: &[[f64; 3]; 8]) -> f64 {
    // For each corner, its three neighbours in right-handed order.
    const CORNERS: [[usize; 4]; 8] = [
        [0, 1, 3, 4],
        [1, 2, 0, 5],
        [2, 3, 1, 6],
        [3, 0, 2, 7],
        [4, 7, 5, 0],
        [5, 4, 6, 1],
        [6, 5, 7, 2],
        [7, 6, 4, 3],
    ];
    let mut worst = f64::INFINITY;
    for c in CORNERS {
        let e = |n: usize| {
            [
                x[n][0] - x[c[0]][0],
                x[n][1] - x[c[0]][1],
                x[n][2] - x[c[0]][2],
            ]
        };
        let (e1, e2, e3) = (e(c[1]), e(c[2]), e(c[3]));
        let m = [
            [e1[0], e2[0], e3[0]],
            [e1[1], e2[1], e3[1]],
            [e1[2], e2[2], e3[2]],
        ];
        let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        let denom = norm(e1) * norm(e2) * norm(e3);
        let q = if denom > 0.0 { det3(&m) / denom } else { 0.0 };
        worst = worst.min(q);
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_cube(scale: f64) -> [[f64; 3]; 8] {
        let mut x = [[0.0; 3]; 8];
        for (a, n) in NODE_NATURAL.iter().enumerate() {
            x[a] = [
                scale * 0.5 * (n[0] + 1.0),
                scale * 0.5 * (n[1] + 1.0),
                scale * 0.5 * (n[2] + 1.0),
            ];
        }
        x
    }

    #[test]
    fn cube_volume_quality_and_gradient() {
        let x = unit_cube(2.0);
        assert!((volume(&x) - 8.0).abs() < 1e-12);
        assert!((scaled_jacobian(&x) - 1.0).abs() < 1e-12);
        let (b, v) = uniform_gradient(&x);
        assert!((v - 8.0).abs() < 1e-12);
        // sum_a x_a (x) B_a = identity for the reference positions.
        for r in 0..3 {
            for c in 0..3 {
                let s: f64 = (0..8).map(|a| x[a][r] * b[a][c]).sum();
                assert!((s - if r == c { 1.0 } else { 0.0 }).abs() < 1e-12);
            }
        }
        // Hourglass vectors are orthogonal to linear fields.
        let g = hourglass_vectors(&x, &b);
        for gk in g {
            for i in 0..3 {
                let s: f64 = (0..8).map(|a| gk[a] * x[a][i]).sum();
                assert!(s.abs() < 1e-12);
            }
            assert!(gk.iter().sum::<f64>().abs() < 1e-12);
        }
    }

    #[test]
    fn hourglass_sums_are_the_base_vectors_dot_the_nodal_vectors() {
        let u: [glam::DVec3; 8] = std::array::from_fn(|a| {
            let s = (a as f64 + 0.3).sin() * 1000.0;
            glam::DVec3::new(s.fract(), (2.0 * s).fract(), (3.0 * s).fract())
        });
        let sums = hourglass_sums(&u);
        for (k, h) in HOURGLASS_BASE.iter().enumerate() {
            let want: glam::DVec3 = (0..8).map(|a| u[a] * h[a]).sum();
            assert!((sums[k] - want).length() < 1e-14, "mode {k}");
        }
        // The moments of a parallelepiped vanish.
        let mut x = unit_cube(1.0);
        for p in x.iter_mut() {
            *p = [p[0] + 0.3 * p[1], p[1] + 0.2 * p[2], p[2] - 0.1 * p[0]];
        }
        for d in hourglass_moments(&x) {
            assert!(d.iter().all(|v| v.abs() < 1e-15), "{d:?}");
        }
    }

    #[test]
    fn inverted_element_has_negative_quality() {
        let mut x = unit_cube(1.0);
        x.swap(0, 4);
        x.swap(1, 5);
        x.swap(2, 6);
        x.swap(3, 7);
        assert!(scaled_jacobian(&x) < 0.0);
        assert!(volume(&x) < 0.0);
    }
}
