//! Excitation-activation dynamics: the delay between a muscle's neural
//! excitation u(t) and its activation a(t), the first-order law of Zajac
//! (1989) and He et al. (1991):
//!
//! da/dt = (u - a) / tau,  tau = tau_act while u > a (rising), tau_deact
//! otherwise (falling),
//!
//! with a(0) = 0 (the muscle at rest when the run starts). Without it, an
//! activation curve is applied as it is: a step of activation is a step of
//! active stress, which sets the tissue ringing (a step of GGP at 0.1 on the
//! coarse tongue reaches 8.2 mm within 7.5 ms and swings back to 6.0 mm by
//! 15 ms before it creeps on to 12 mm).
//! With it, the curves of a scenario's `[[activation]]` entries are
//! excitations, and the active stress follows them within tens of
//! milliseconds, as a muscle's does.
//!
//! # How it runs
//!
//! The law is integrated once, before the run, into a piecewise-linear
//! activation curve ([`ActivationDynamics::activation_curve`]) that both
//! backends evaluate as any other curve (a binary search per evaluation),
//! so that the element passes stay as they are. The curve has a knot every
//! [`KNOT_SPACING_S`] and at every break of the excitation (the start of a
//! constant, both ends of a ramp, every point of a piecewise curve). Between
//! knots the law is advanced in sub-steps of [`SUBSTEP_S`] or less, each
//! exactly for the excitation at its midpoint:
//! a <- u_mid + (a - u_mid) exp(-h / tau(u_mid, a)),
//! which is exact where the excitation is constant and second-order where
//! it ramps. Linear interpolation between knots departs from the
//! exponential by at most (spacing / tau)^2 / 8 of the step: 1.4e-4 for
//! tau = 15 ms.

use super::ActivationCurve;
use crate::params::Range;

/// Spacing of the activation curve's knots, s.
pub const KNOT_SPACING_S: f64 = 5e-4;

/// Largest integration sub-step, s.
pub const SUBSTEP_S: f64 = KNOT_SPACING_S / 8.0;

/// Range of both time constants, s: from 0.1 ms (a near step) to 1 s.
pub const TIME_CONSTANT_RANGE_S: (f64, f64) = (1e-4, 1.0);

crate::params::parameters! {
    /// The two time constants of the first-order law (scenario section
    /// `[activation_dynamics]`).
    pub struct ActivationDynamics {
        /// tau_act, s: while the excitation exceeds the activation.
        activation_time_constant_s: f64 = 0.015, unit "s", range Range::closed(TIME_CONSTANT_RANGE_S.0, TIME_CONSTANT_RANGE_S.1),
            source "Zajac (1989): 12 to 20 ms for fast and slow muscle";
        /// tau_deact, s: while the activation exceeds the excitation.
        deactivation_time_constant_s: f64 = 0.05, unit "s", range Range::closed(TIME_CONSTANT_RANGE_S.0, TIME_CONSTANT_RANGE_S.1),
            source "Zajac (1989): about 2.5 to 3 times tau_act; Thelen (2003) uses 15 and 50 ms";
    }
}

impl ActivationDynamics {
    /// One exact step of the law over `h` s at the excitation `u`.
    #[inline]
    pub fn advance(&self, a: f64, u: f64, h: f64) -> f64 {
        let tau = if u > a {
            self.activation_time_constant_s
        } else {
            self.deactivation_time_constant_s
        };
        u + (a - u) * (-h / tau).exp()
    }

    /// The activation a(t), 0 <= t <= `end_s`, that the excitation
    /// u(t) = min(sum of `excitation`, 1) drives from a(0) = 0: a
    /// piecewise-linear curve, held at a(end_s) afterwards (see the module
    /// doc for its knots and accuracy).
    pub fn activation_curve(&self, excitation: &[ActivationCurve], end_s: f64) -> ActivationCurve {
        let u = |t: f64| {
            excitation
                .iter()
                .map(|c| c.at(t))
                .sum::<f64>()
                .clamp(0.0, 1.0)
        };
        let end_s = end_s.max(0.0);
        let mut knots: Vec<f64> = (0..)
            .map(|k| k as f64 * KNOT_SPACING_S)
            .take_while(|&t| t < end_s)
            .collect();
        knots.push(end_s);
        for c in excitation {
            knots.extend(breaks(c).into_iter().filter(|&t| t > 0.0 && t < end_s));
        }
        knots.sort_by(f64::total_cmp);
        knots.dedup_by(|b, a| *b - *a < 1e-9);
        let mut points = Vec::with_capacity(knots.len());
        let mut a = 0.0;
        points.push([0.0, 0.0]);
        for w in knots.windows(2) {
            let (t0, t1) = (w[0], w[1]);
            let n = ((t1 - t0) / SUBSTEP_S).ceil().max(1.0) as usize;
            let h = (t1 - t0) / n as f64;
            for i in 0..n {
                let mid = t0 + (i as f64 + 0.5) * h;
                a = self.advance(a, u(mid), h);
            }
            points.push([t1, a.clamp(0.0, 1.0)]);
        }
        ActivationCurve::Piecewise { points }
    }
}

/// Times where the curve's slope changes or it jumps, s.
fn breaks(c: &ActivationCurve) -> Vec<f64> {
    match c {
        ActivationCurve::Constant { start_s, .. } => vec![*start_s],
        ActivationCurve::Ramp {
            start_s, rise_s, ..
        } => vec![*start_s, start_s + rise_s],
        ActivationCurve::Piecewise { points } => points.iter().map(|p| p[0]).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::ParamSet;

    fn step(level: f64, start_s: f64) -> ActivationCurve {
        ActivationCurve::Constant { level, start_s }
    }

    #[test]
    fn a_step_rises_with_tau_act_and_falls_with_tau_deact() {
        let d = ActivationDynamics::default();
        // Excitation 0.1 from 10 ms to 100 ms.
        let on = ActivationCurve::Piecewise {
            points: vec![
                [0.0, 0.0],
                [0.01, 0.0],
                [0.01 + 1e-12, 0.1],
                [0.1, 0.1],
                [0.1 + 1e-12, 0.0],
            ],
        };
        let a = d.activation_curve(&[on], 0.3);
        for k in 0..=600 {
            let t = k as f64 * 5e-4;
            let want = if t <= 0.01 {
                0.0
            } else if t <= 0.1 {
                0.1 * (1.0 - (-(t - 0.01) / 0.015).exp())
            } else {
                let top = 0.1 * (1.0 - (-0.09f64 / 0.015).exp());
                top * (-(t - 0.1) / 0.05).exp()
            };
            let got = a.at(t);
            assert!(
                (got - want).abs() < 2e-4 * 0.1,
                "t = {t}: a = {got}, want {want}"
            );
        }
        // Between knots, the linear interpolation stays within its bound.
        let t = 0.01 + 0.75 * KNOT_SPACING_S;
        let want = 0.1 * (1.0 - (-(t - 0.01) / 0.015).exp());
        let bound = 0.1 * (KNOT_SPACING_S / 0.015f64).powi(2) / 8.0;
        assert!((a.at(t) - want).abs() <= bound + 1e-9);
    }

    #[test]
    fn a_constant_from_zero_starts_the_muscle_at_rest() {
        let d = ActivationDynamics::default();
        let a = d.activation_curve(&[step(0.2, 0.0)], 0.1);
        assert_eq!(a.at(0.0), 0.0);
        let t = 0.015;
        let want = 0.2 * (1.0 - (-1.0f64).exp());
        assert!((a.at(t) - want).abs() < 1e-6, "{} vs {want}", a.at(t));
        // Held after the end.
        assert_eq!(a.at(5.0), a.at(0.1));
        assert!(a.validate().is_ok());
    }

    #[test]
    fn a_ramp_is_followed_with_its_lag() {
        // u = r t from 0: a = r (t - tau (1 - exp(-t / tau))).
        let d = ActivationDynamics::default();
        let ramp = ActivationCurve::Ramp {
            level: 0.5,
            start_s: 0.0,
            rise_s: 0.5,
        };
        let a = d.activation_curve(&[ramp], 0.4);
        for t in [0.005, 0.02, 0.1, 0.3, 0.4] {
            let tau: f64 = 0.015;
            let want = t - tau * (1.0 - (-t / tau).exp());
            assert!(
                (a.at(t) - want).abs() < 1e-5,
                "t = {t}: {} vs {want}",
                a.at(t)
            );
        }
    }

    #[test]
    fn summed_excitations_saturate_at_one() {
        let d = ActivationDynamics {
            activation_time_constant_s: 1e-4,
            deactivation_time_constant_s: 1e-4,
        };
        let a = d.activation_curve(&[step(0.7, 0.0), step(0.7, 0.0)], 0.05);
        assert!((a.at(0.05) - 1.0).abs() < 1e-9);
    }

    #[test]
    fn time_constants_out_of_range_are_named() {
        let bad = ActivationDynamics {
            activation_time_constant_s: 0.0,
            ..Default::default()
        };
        let msg = bad.validate().unwrap_err().to_string();
        assert!(msg.contains("activation_time_constant_s = 0"), "{msg}");
        assert!(msg.contains("must be in [1e-4, 1] s"), "{msg}");
        let bad = ActivationDynamics {
            deactivation_time_constant_s: f64::NAN,
            ..Default::default()
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("deactivation_time_constant_s"));
        assert!(ActivationDynamics::default().validate().is_ok());
    }
}
