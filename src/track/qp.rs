//! The bounded linearised least squares of one window.
//!
//! With the window's sensor residual at the nominal controls x0,
//! r0 = y(x0) - target (mm), and the sensitivities J = dy/dx (mm per unit
//! of each control), the new controls minimise
//!
//! |r0 + J (x - x0)|^2 + sum_i s_i x_i^2 + sum_i c_i (x_i - x_prev,i)^2,
//! lo <= x <= hi,
//!
//! (s: the size weights, c: the change weights, mm^2 per unit^2). The
//! objective is a convex quadratic, 1/2 x^T H x - b^T x + const with
//! H = 2 (J^T J + diag(s + c)), b = 2 (J^T (J x0 - r0) + c x_prev); it is
//! minimised over the box by cyclic coordinate descent (each coordinate set
//! to its exact minimiser, clamped), which converges for a positive
//! definite H (any s + c > 0) and needs no factorisation of the small,
//! often ill-conditioned H.

/// The problem of one window.
pub struct Problem<'a> {
    /// Rows: residual components (mm); one column per control.
    pub jacobian: &'a [Vec<f64>],
    /// r0, mm.
    pub residual: &'a [f64],
    /// The controls the residual and sensitivities are taken at.
    pub nominal: &'a [f64],
    /// The previous window's controls (for the change penalty).
    pub previous: &'a [f64],
    pub size_weight: &'a [f64],
    pub change_weight: &'a [f64],
    pub lower: &'a [f64],
    pub upper: &'a [f64],
}

/// The solution and its predicted residual.
#[derive(Clone, Debug)]
pub struct Solution {
    pub x: Vec<f64>,
    /// r0 + J (x - x0), mm.
    pub predicted_residual: Vec<f64>,
    /// Coordinate sweeps used.
    pub sweeps: usize,
}

/// Minimises the window's objective over its box.
pub fn solve(p: &Problem) -> Solution {
    let n = p.nominal.len();
    let m = p.residual.len();
    // H/2 and b/2.
    let mut h = vec![vec![0.0; n]; n];
    let mut b = vec![0.0; n];
    let jx0: Vec<f64> = (0..m)
        .map(|r| (0..n).map(|j| p.jacobian[r][j] * p.nominal[j]).sum())
        .collect();
    for i in 0..n {
        for j in 0..n {
            h[i][j] = (0..m).map(|r| p.jacobian[r][i] * p.jacobian[r][j]).sum();
        }
        h[i][i] += p.size_weight[i] + p.change_weight[i];
        b[i] = (0..m)
            .map(|r| p.jacobian[r][i] * (jx0[r] - p.residual[r]))
            .sum::<f64>()
            + p.change_weight[i] * p.previous[i];
    }
    let mut x: Vec<f64> = (0..n)
        .map(|i| p.nominal[i].clamp(p.lower[i], p.upper[i]))
        .collect();
    let mut sweeps = 0;
    let scale = h
        .iter()
        .enumerate()
        .map(|(i, r)| r[i])
        .fold(0.0, f64::max)
        .max(1e-300);
    for _ in 0..10_000 {
        sweeps += 1;
        let mut largest = 0.0f64;
        for i in 0..n {
            if !(h[i][i] > 0.0) {
                continue;
            }
            let off: f64 = (0..n).filter(|&j| j != i).map(|j| h[i][j] * x[j]).sum();
            let next = ((b[i] - off) / h[i][i]).clamp(p.lower[i], p.upper[i]);
            largest = largest.max((next - x[i]).abs() * h[i][i] / scale);
            x[i] = next;
        }
        if largest < 1e-13 {
            break;
        }
    }
    let predicted_residual = (0..m)
        .map(|r| {
            p.residual[r]
                + (0..n)
                    .map(|j| p.jacobian[r][j] * (x[j] - p.nominal[j]))
                    .sum::<f64>()
        })
        .collect();
    Solution {
        x,
        predicted_residual,
        sweeps,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_unbounded_problem_meets_its_normal_equations() {
        // Two controls, three residuals.
        let j = vec![vec![1.0, 0.5], vec![0.0, 2.0], vec![1.0, -1.0]];
        let r0 = vec![-1.0, 0.4, 0.3];
        let x0 = vec![0.2, 0.1];
        let w = vec![1e-3, 2e-3];
        let c = vec![0.0, 0.0];
        let lo = vec![-10.0; 2];
        let hi = vec![10.0; 2];
        let s = solve(&Problem {
            jacobian: &j,
            residual: &r0,
            nominal: &x0,
            previous: &x0,
            size_weight: &w,
            change_weight: &c,
            lower: &lo,
            upper: &hi,
        });
        // Gradient: J^T (r0 + J (x - x0)) + diag(w) x = 0.
        for i in 0..2 {
            let g: f64 = (0..3)
                .map(|r| j[r][i] * s.predicted_residual[r])
                .sum::<f64>()
                + w[i] * s.x[i];
            assert!(g.abs() < 1e-10, "gradient {i}: {g}");
        }
    }

    #[test]
    fn bounds_hold_and_the_free_coordinate_is_optimal() {
        // The residual wants x = (-1, 0.5): the first is held at 0.
        let j = vec![vec![1.0, 0.0], vec![0.0, 1.0]];
        let r0 = vec![1.0, -0.5];
        let x0 = vec![0.0, 0.0];
        let z = vec![0.0; 2];
        let s = solve(&Problem {
            jacobian: &j,
            residual: &r0,
            nominal: &x0,
            previous: &x0,
            size_weight: &[1e-12, 1e-12],
            change_weight: &z,
            lower: &[0.0, 0.0],
            upper: &[1.0, 1.0],
        });
        assert!(s.x[0].abs() < 1e-12, "{:?}", s.x);
        assert!((s.x[1] - 0.5).abs() < 1e-9, "{:?}", s.x);
        // The change penalty pulls toward the previous controls.
        let prev = vec![0.0, 1.0];
        let s = solve(&Problem {
            jacobian: &j,
            residual: &r0,
            nominal: &x0,
            previous: &prev,
            size_weight: &z,
            change_weight: &[1.0, 1.0],
            lower: &[0.0, 0.0],
            upper: &[1.0, 1.0],
        });
        assert!((s.x[1] - 0.75).abs() < 1e-9, "{:?}", s.x);
    }
}
