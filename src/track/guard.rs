//! The strain guard of a window's least squares.
//!
//! The chapter's tissue is very soft beside its muscles (shear modulus
//! 2 C10 = 384 Pa against an active stress of up to sigma_max = 100 kPa),
//! so nothing in the tissue stops a muscle from straining elements without
//! bound: a window whose sensors move out of the muscles' reach raises the
//! activations that move them most, the elements under them distort, and
//! one turns inside out and stops the run. The guard keeps each element's
//! von Mises strain e_k (the `von_mises_strain` output, its largest at the
//! window's samples) under a limit e_max by a one-sided penalty added to
//! the window's least squares ([`super::qp`]):
//!
//! w^2 sum_k max(0, e_k(x) - e_max)^2,  e_k(x) ~ e_k(x0) + g_k . (x - x0),
//!
//! w in mm of sensor error per unit of strain, g_k = d e_k / dx from the
//! batch's perturbed runs, as the sensors' sensitivities are. The hinge is
//! met by an active set: the rows of the elements over the limit at x0, then
//! of those the last solution predicts over it, solved again until the set
//! stops growing.

use super::qp;

/// The elements' strains of one window's batch.
pub struct Strains<'a> {
    /// Each element's largest von Mises strain in the branch's nominal run.
    pub nominal: &'a [f64],
    /// The same in the nominal run the perturbed runs were perturbed from
    /// (the tracking's; a fold borrows its sensitivities).
    pub base: &'a [f64],
    /// The same in each control's perturbed run, with its step (None: the
    /// run failed, no sensitivity).
    pub perturbed: &'a [Option<(Vec<f64>, f64)>],
}

/// The guard's limit and weight.
#[derive(Clone, Copy, Debug)]
pub struct Guard {
    /// e_max, von Mises strain.
    pub limit: f64,
    /// w, mm per unit of strain (0: no guard).
    pub weight_mm: f64,
}

/// Most solves of one window's active set.
const MAX_SOLVES: usize = 8;

/// A window's solution under the guard.
pub struct Guarded {
    pub x: Vec<f64>,
    /// The elements whose rows were in the last solve.
    pub guarded_elements: usize,
}

impl Strains<'_> {
    /// g_k: the sensitivity of element `k`'s strain to each control.
    fn sensitivity(&self, k: usize) -> Vec<f64> {
        self.perturbed
            .iter()
            .map(|p| match p {
                Some((s, delta)) => (s[k] - self.base[k]) / delta,
                None => 0.0,
            })
            .collect()
    }

    /// e_k(x0) + g_k . (x - x0).
    fn predicted(&self, k: usize, x: &[f64], x0: &[f64]) -> f64 {
        self.nominal[k]
            + self
                .sensitivity(k)
                .iter()
                .zip(x.iter().zip(x0))
                .map(|(g, (a, b))| g * (a - b))
                .sum::<f64>()
    }
}

/// Solves `problem` with the guard's rows added for the elements of
/// `strains` over the limit (at the nominal controls or predicted at the
/// solution). Without a guard (`weight_mm` 0) or elements near the limit,
/// the problem's own solution.
pub fn solve(problem: &qp::Problem, strains: &Strains, guard: Guard) -> Guarded {
    let x0 = problem.nominal;
    let mut active: Vec<usize> = if guard.weight_mm > 0.0 {
        (0..strains.nominal.len())
            .filter(|&k| strains.nominal[k] > guard.limit)
            .collect()
    } else {
        Vec::new()
    };
    let mut x = solve_with(problem, strains, guard, &active);
    if guard.weight_mm <= 0.0 {
        return Guarded {
            x,
            guarded_elements: 0,
        };
    }
    for _ in 1..MAX_SOLVES {
        let newly: Vec<usize> = (0..strains.nominal.len())
            .filter(|k| !active.contains(k))
            .filter(|&k| strains.predicted(k, &x, x0) > guard.limit)
            .collect();
        if newly.is_empty() {
            break;
        }
        active.extend(newly);
        x = solve_with(problem, strains, guard, &active);
    }
    Guarded {
        x,
        guarded_elements: active.len(),
    }
}

/// The problem's solution with the rows w (e_k(x0) - e_max) + w g_k (x - x0)
/// of the elements `active` added.
fn solve_with(
    problem: &qp::Problem,
    strains: &Strains,
    guard: Guard,
    active: &[usize],
) -> Vec<f64> {
    if active.is_empty() {
        return qp::solve(problem).x;
    }
    let w = guard.weight_mm;
    let mut jacobian = problem.jacobian.to_vec();
    let mut residual = problem.residual.to_vec();
    for &k in active {
        residual.push(w * (strains.nominal[k] - guard.limit));
        jacobian.push(strains.sensitivity(k).iter().map(|g| w * g).collect());
    }
    qp::solve(&qp::Problem {
        jacobian: &jacobian,
        residual: &residual,
        ..*problem
    })
    .x
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One control moves a sensor 10 mm per unit and strains one element
    /// by 2 per unit; the sensor wants 8 mm. Unguarded the control goes to
    /// 0.8 (strain 1.6); guarded at 1.0 it stops near 0.5.
    fn problem_and_strains() -> (
        Vec<Vec<f64>>,
        Vec<f64>,
        Vec<f64>,
        Vec<Option<(Vec<f64>, f64)>>,
    ) {
        let jacobian = vec![vec![10.0]];
        let residual = vec![-8.0];
        let nominal_strain = vec![0.0, 0.1];
        let perturbed = vec![Some((vec![0.02, 0.1], 0.01))];
        (jacobian, residual, nominal_strain, perturbed)
    }

    fn solve_at(weight_mm: f64) -> Guarded {
        let (jacobian, residual, nominal, perturbed) = problem_and_strains();
        let problem = qp::Problem {
            jacobian: &jacobian,
            residual: &residual,
            nominal: &[0.0],
            previous: &[0.0],
            size_weight: &[0.0],
            change_weight: &[1e-6],
            lower: &[0.0],
            upper: &[1.0],
        };
        let strains = Strains {
            nominal: &nominal,
            base: &nominal,
            perturbed: &perturbed,
        };
        solve(
            &problem,
            &strains,
            Guard {
                limit: 1.0,
                weight_mm,
            },
        )
    }

    #[test]
    fn without_the_guard_the_sensor_is_reached() {
        let g = solve_at(0.0);
        assert!((g.x[0] - 0.8).abs() < 1e-6, "{}", g.x[0]);
        assert_eq!(g.guarded_elements, 0);
    }

    #[test]
    fn the_guard_holds_the_strain_near_its_limit() {
        let g = solve_at(1000.0);
        // The strain 2 x stays within a hundredth of the limit 1.
        assert!(2.0 * g.x[0] < 1.01, "strain {}", 2.0 * g.x[0]);
        assert!(2.0 * g.x[0] > 0.99, "strain {}", 2.0 * g.x[0]);
        assert_eq!(
            g.guarded_elements, 1,
            "the unstrained element is not guarded"
        );
    }

    #[test]
    fn a_weak_guard_trades_strain_for_sensor_error() {
        // w = 10 mm per unit strain: the minimiser of
        // (10 x - 8)^2 + (10 (2 x - 1))^2 is x = 0.56.
        let g = solve_at(10.0);
        assert!((g.x[0] - 0.56).abs() < 1e-4, "{}", g.x[0]);
    }
}
