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

/// Flanagan-Belytschko hourglass shape vectors gamma_k = (h_k - (h_k . x_i) B_i) / 8
/// in the reference configuration: they are orthogonal to every linear field,
/// so they measure only the hourglass part of a displacement.
pub fn hourglass_vectors(x: &[[f64; 3]; 8], b: &[[f64; 3]; 8]) -> [[f64; 8]; 4] {
    let mut gamma = [[0.0; 8]; 4];
    for (k, h) in HOURGLASS_BASE.iter().enumerate() {
        let mut hx = [0.0; 3];
        for a in 0..8 {
            for i in 0..3 {
                hx[i] += h[a] * x[a][i];
            }
        }
        for a in 0..8 {
            gamma[k][a] = 0.125 * (h[a] - (hx[0] * b[a][0] + hx[1] * b[a][1] + hx[2] * b[a][2]));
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
