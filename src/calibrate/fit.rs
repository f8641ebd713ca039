//! Bounded Levenberg-Marquardt on weighted residuals, with standard errors
//! from the Jacobian at the solution.
//!
//! Parameters are fitted in internal coordinates: log p for those that
//! span decades and must stay positive (C10, the bulk modulus, relaxation
//! times), p / scale for the others, clamped to their bounds after every
//! step (a projected step). The damping is Marquardt's, lambda diag(J^T J).
//! Standard errors: cov = s^2 (J^T J)^-1, s^2 = RSS / (n - k), mapped back
//! to the parameters by the derivative of the transform.

use nalgebra::{DMatrix, DVector};

/// A free parameter.
#[derive(Clone, Debug)]
pub struct FreeParam {
    pub name: String,
    pub start: f64,
    pub lo: f64,
    pub hi: f64,
    /// Fit log p (p > 0).
    pub log: bool,
    /// Scale of a linear parameter.
    pub scale: f64,
}

impl FreeParam {
    fn to_x(&self, p: f64) -> f64 {
        if self.log {
            p.ln()
        } else {
            p / self.scale
        }
    }
    fn to_p(&self, x: f64) -> f64 {
        let p = if self.log { x.exp() } else { x * self.scale };
        p.clamp(self.lo, self.hi)
    }
    fn x_bounds(&self) -> (f64, f64) {
        (
            self.to_x(self.lo.max(if self.log { 1e-300 } else { f64::MIN })),
            self.to_x(self.hi),
        )
    }
    /// dp/dx at p.
    fn dp_dx(&self, p: f64) -> f64 {
        if self.log {
            p
        } else {
            self.scale
        }
    }
}

/// The result of a fit.
#[derive(Clone, Debug)]
pub struct FitResult {
    pub params: Vec<f64>,
    /// Standard errors (NaN where J^T J is singular).
    pub std_errors: Vec<f64>,
    /// Weighted residuals at the solution.
    pub residuals: Vec<f64>,
    /// Sum of squared weighted residuals.
    pub cost: f64,
    pub iterations: usize,
    pub converged: bool,
    /// Names of parameters that ended on a bound.
    pub at_bounds: Vec<String>,
}

/// A forward model's weighted residual vector at parameters p, or a message
/// when it fails.
pub type Residual<'a> = dyn Fn(&[f64]) -> Result<Vec<f64>, String> + 'a;

/// Minimises |r(p)|^2. `residual` returns the weighted residual vector or
/// a message when the forward model fails; `rel_step` is the relative
/// finite-difference step of the Jacobian.
pub fn levenberg_marquardt(
    params: &[FreeParam],
    residual: &Residual,
    rel_step: f64,
    max_iterations: usize,
) -> Result<FitResult, String> {
    let k = params.len();
    let problem = Problem {
        params,
        residual,
        rel_step,
    };
    let x = DVector::from_iterator(k, params.iter().map(|p| p.to_x(p.start.clamp(p.lo, p.hi))));
    let (r, cost) = problem
        .eval(&x)
        .map_err(|e| format!("the model fails at the start values: {e}"))?;
    let n = r.len();
    if n <= k {
        return Err(format!("{n} samples cannot determine {k} parameters"));
    }
    let mut at = Iterate { x, r, cost };
    let mut lambda = 1e-3;
    let mut converged = false;
    let mut last_rel = 1.0;
    let mut iterations = 0;
    let mut j = problem.jacobian(&at.x, &at.r, n)?;
    for it in 0..max_iterations {
        iterations = it + 1;
        let (jtj, g) = problem.projected_normal_equations(&at, &j);
        if g.norm() == 0.0 {
            converged = true;
            break;
        }
        let (improved, step_converged) =
            problem.damped_descent(&mut at, &jtj, &g, &mut lambda, &mut last_rel);
        converged = step_converged;
        if !improved {
            // No descent at any damping: a (local) minimum, or a model that
            // cannot be moved.
            converged = g.norm() < 1e-6 * (1.0 + at.cost) || lambda > 1e6;
            break;
        }
        if converged {
            break;
        }
        j = problem.jacobian(&at.x, &at.r, n)?;
    }
    // Out of iterations while still creeping: converged in cost.
    if !converged && last_rel < 1e-7 {
        converged = true;
    }
    let Iterate { x, r, cost } = at;
    let p = problem.to_p(&x);
    let j = problem.jacobian(&x, &r, n)?;
    Ok(FitResult {
        std_errors: standard_errors(params, &p, &j, cost / (n - k) as f64),
        at_bounds: at_bounds(params, &p),
        params: p,
        residuals: r,
        cost,
        iterations,
        converged,
    })
}

/// A fit's current point: the internal coordinates x, the residual there
/// and its cost |r|^2.
struct Iterate {
    x: DVector<f64>,
    r: Vec<f64>,
    cost: f64,
}

/// The least squares of a fit, in the parameters' internal coordinates x.
struct Problem<'a, 'r> {
    params: &'a [FreeParam],
    residual: &'a Residual<'r>,
    rel_step: f64,
}

impl Problem<'_, '_> {
    /// The parameters at x.
    fn to_p(&self, x: &DVector<f64>) -> Vec<f64> {
        (0..self.params.len())
            .map(|i| self.params[i].to_p(x[i]))
            .collect()
    }

    /// The residual at x and its cost |r|^2 (refused when not finite).
    fn eval(&self, x: &DVector<f64>) -> Result<(Vec<f64>, f64), String> {
        let r = (self.residual)(&self.to_p(x))?;
        let c: f64 = r.iter().map(|v| v * v).sum();
        if !c.is_finite() {
            return Err("the residual is not finite".into());
        }
        Ok((r, c))
    }

    /// The Jacobian dr/dx (n residuals) at x, whose residual is r, by
    /// one-sided differences of step `rel_step` |x| (at least `rel_step`).
    fn jacobian(&self, x: &DVector<f64>, r: &[f64], n: usize) -> Result<DMatrix<f64>, String> {
        let k = self.params.len();
        let mut j = DMatrix::zeros(n, k);
        for c in 0..k {
            let (lo, hi) = self.params[c].x_bounds();
            let h = self.rel_step * x[c].abs().max(1.0);
            let mut xp = x.clone();
            // Step inward at an upper bound.
            let sign = if x[c] + h > hi && x[c] - h >= lo {
                -1.0
            } else {
                1.0
            };
            xp[c] += sign * h;
            // A step the model refuses (a joint constraint the box bounds do
            // not know, e.g. the material's kappa >= C10, with the fit on its
            // edge) is taken to the other side instead.
            let (rp, sign) = match (self.residual)(&self.to_p(&xp)) {
                Ok(rp) => (rp, sign),
                Err(first) => {
                    xp[c] = x[c] - sign * h;
                    match (self.residual)(&self.to_p(&xp)) {
                        Ok(rp) => (rp, -sign),
                        Err(_) => return Err(first),
                    }
                }
            };
            for i in 0..n {
                j[(i, c)] = (rp[i] - r[i]) / (sign * h);
            }
        }
        Ok(j)
    }

    /// The Gauss-Newton normal equations J^T J and gradient J^T r at `at`,
    /// projected: a parameter on a bound whose gradient pushes it outward
    /// does not move this iteration (its row and column are those of the
    /// identity, its gradient 0).
    fn projected_normal_equations(
        &self,
        at: &Iterate,
        j: &DMatrix<f64>,
    ) -> (DMatrix<f64>, DVector<f64>) {
        let k = self.params.len();
        let x = &at.x;
        let jt = j.transpose();
        let jtj = &jt * j;
        let g = &jt * DVector::from_vec(at.r.clone());
        // Active set: a parameter on a bound whose gradient pushes it
        // outward does not move this iteration (projected step).
        let active: Vec<bool> = (0..k)
            .map(|d| {
                let (lo, hi) = self.params[d].x_bounds();
                let tol = 1e-12 * (1.0 + x[d].abs());
                (x[d] <= lo + tol && g[d] > 0.0) || (x[d] >= hi - tol && g[d] < 0.0)
            })
            .collect();
        let mut g = g.clone();
        let mut jtj = jtj.clone();
        for d in 0..k {
            if active[d] {
                g[d] = 0.0;
                for e in 0..k {
                    jtj[(d, e)] = 0.0;
                    jtj[(e, d)] = 0.0;
                }
                jtj[(d, d)] = 1.0;
            }
        }
        (jtj, g)
    }

    /// Up to 12 steps of Marquardt's damping lambda diag(J^T J), projected
    /// onto the bounds, until one lowers the cost: that step moves `at`
    /// and lowers lambda, each refused one raises it. Whether a step was
    /// taken, and whether it converged (a relative decrease of the cost or
    /// a move below 1e-10).
    fn damped_descent(
        &self,
        at: &mut Iterate,
        jtj: &DMatrix<f64>,
        g: &DVector<f64>,
        lambda: &mut f64,
        last_rel: &mut f64,
    ) -> (bool, bool) {
        let k = self.params.len();
        for _ in 0..12 {
            let mut a = jtj.clone();
            for d in 0..k {
                a[(d, d)] += *lambda * jtj[(d, d)].max(1e-12 * (1.0 + jtj.diagonal().max()));
            }
            let step = match a.clone().cholesky() {
                Some(ch) => ch.solve(&(-g)),
                None => {
                    *lambda *= 10.0;
                    continue;
                }
            };
            let mut xn = &at.x + &step;
            for d in 0..k {
                let (lo, hi) = self.params[d].x_bounds();
                xn[d] = xn[d].clamp(lo, hi);
            }
            match self.eval(&xn) {
                Ok((rn, cn)) if cn < at.cost => {
                    let rel = (at.cost - cn) / at.cost.max(1e-300);
                    let moved = (&xn - &at.x).norm();
                    at.x = xn;
                    at.r = rn;
                    at.cost = cn;
                    *lambda = (*lambda * 0.3).max(1e-12);
                    *last_rel = rel;
                    let converged = rel < 1e-10 || moved < 1e-10 * (1.0 + at.x.norm());
                    return (true, converged);
                }
                _ => *lambda *= 8.0,
            }
        }
        (false, false)
    }
}

/// The parameters' standard errors from cov = s2 (J^T J)^-1 in x, mapped
/// by dp/dx (NaN where J^T J is singular or a variance is negative).
fn standard_errors(params: &[FreeParam], p: &[f64], j: &DMatrix<f64>, s2: f64) -> Vec<f64> {
    let k = params.len();
    let jtj = j.transpose() * j;
    match jtj.clone().try_inverse() {
        Some(inv) => (0..k)
            .map(|i| {
                let v = inv[(i, i)] * s2;
                if v >= 0.0 {
                    v.sqrt() * params[i].dp_dx(p[i])
                } else {
                    f64::NAN
                }
            })
            .collect(),
        None => vec![f64::NAN; k],
    }
}

/// The names of the parameters that ended on a bound.
fn at_bounds(params: &[FreeParam], p: &[f64]) -> Vec<String> {
    params
        .iter()
        .zip(p)
        .filter(|(fp, v)| {
            let tol = 1e-9 * (fp.hi - fp.lo).abs().min(1e12);
            (**v - fp.lo).abs() <= tol.max(1e-300) || (**v - fp.hi).abs() <= tol
        })
        .map(|(fp, _)| fp.name.clone())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fits_an_exponential_with_bounds() {
        let t: Vec<f64> = (0..40).map(|i| i as f64 * 0.1).collect();
        let data: Vec<f64> = t.iter().map(|t| 3.0 * (-t / 0.7).exp() + 1.0).collect();
        let params = vec![
            FreeParam {
                name: "a".into(),
                start: 1.0,
                lo: 0.0,
                hi: 10.0,
                log: false,
                scale: 1.0,
            },
            FreeParam {
                name: "tau".into(),
                start: 3.0,
                lo: 1e-3,
                hi: 100.0,
                log: true,
                scale: 1.0,
            },
            FreeParam {
                name: "c".into(),
                start: 0.0,
                lo: -5.0,
                hi: 5.0,
                log: false,
                scale: 1.0,
            },
        ];
        let f = |p: &[f64]| -> Result<Vec<f64>, String> {
            Ok(t.iter()
                .zip(&data)
                .map(|(t, d)| p[0] * (-t / p[1]).exp() + p[2] - d)
                .collect())
        };
        let r = levenberg_marquardt(&params, &f, 1e-6, 200).unwrap();
        assert!((r.params[0] - 3.0).abs() < 1e-5, "{:?}", r.params);
        assert!((r.params[1] - 0.7).abs() < 1e-5);
        assert!((r.params[2] - 1.0).abs() < 1e-5);
    }
}
