//! Muscle activation as a function of time: constant, ramp, piecewise
//! linear ([`ActivationCurve`]), and the excitation-activation dynamics
//! that turn an excitation into such a curve ([`dynamics`]). The WGSL twin
//! of the curves is `shaders/terms/activation.wgsl` (the dynamics are
//! integrated before a run, into a piecewise curve).

pub mod dynamics;

use crate::params::short_number;
use serde::{Deserialize, Serialize};

/// An activation history a(t) in [0, 1].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ActivationCurve {
    /// a(t) = level for t >= start_s (0 before).
    Constant {
        level: f64,
        #[serde(default)]
        start_s: f64,
    },
    /// 0 before start_s, rising linearly to `level` at start_s + rise_s,
    /// then held.
    Ramp {
        level: f64,
        #[serde(default)]
        start_s: f64,
        rise_s: f64,
    },
    /// Linear between (time_s, level) points, held flat outside them.
    Piecewise { points: Vec<[f64; 2]> },
}

impl ActivationCurve {
    /// The activation at time `t` (s), clamped to [0, 1].
    pub fn at(&self, t: f64) -> f64 {
        let a = match self {
            ActivationCurve::Constant { level, start_s } => {
                if t >= *start_s {
                    *level
                } else {
                    0.0
                }
            }
            ActivationCurve::Ramp {
                level,
                start_s,
                rise_s,
            } => {
                if t < *start_s {
                    0.0
                } else if *rise_s <= 0.0 || t >= start_s + rise_s {
                    *level
                } else {
                    level * (t - start_s) / rise_s
                }
            }
            ActivationCurve::Piecewise { points } => match points.as_slice() {
                [] => 0.0,
                [first, ..] if t <= first[0] => first[1],
                [.., last] if t >= last[0] => last[1],
                pts => {
                    let k = pts.partition_point(|p| p[0] <= t).max(1);
                    let (p0, p1) = (pts[k - 1], pts[k]);
                    let w = if p1[0] > p0[0] {
                        (t - p0[0]) / (p1[0] - p0[0])
                    } else {
                        1.0
                    };
                    p0[1] + w * (p1[1] - p0[1])
                }
            },
        };
        a.clamp(0.0, 1.0)
    }

    /// The largest activation the curve ever reaches.
    pub fn max_level(&self) -> f64 {
        match self {
            ActivationCurve::Constant { level, .. } | ActivationCurve::Ramp { level, .. } => *level,
            ActivationCurve::Piecewise { points } => {
                points.iter().map(|p| p[1]).fold(0.0, f64::max)
            }
        }
        .clamp(0.0, 1.0)
    }

    /// Checks levels in [0, 1], times finite, piecewise times increasing.
    /// Returns a message naming the fault.
    pub fn validate(&self) -> Result<(), String> {
        let level_ok = |l: f64| l.is_finite() && (0.0..=1.0).contains(&l);
        match self {
            ActivationCurve::Constant { level, start_s } => {
                if !level_ok(*level) {
                    return Err(format!("level {} is outside [0, 1]", short_number(*level)));
                }
                if !start_s.is_finite() || *start_s < 0.0 {
                    return Err(format!("start_s {} must be >= 0", short_number(*start_s)));
                }
            }
            ActivationCurve::Ramp {
                level,
                start_s,
                rise_s,
            } => {
                if !level_ok(*level) {
                    return Err(format!("level {} is outside [0, 1]", short_number(*level)));
                }
                if !start_s.is_finite() || *start_s < 0.0 {
                    return Err(format!("start_s {} must be >= 0", short_number(*start_s)));
                }
                if !rise_s.is_finite() || *rise_s < 0.0 {
                    return Err(format!("rise_s {rise_s} must be >= 0"));
                }
            }
            ActivationCurve::Piecewise { points } => {
                if points.is_empty() {
                    return Err("piecewise activation needs at least one point".into());
                }
                for (i, p) in points.iter().enumerate() {
                    if !p[0].is_finite() || !level_ok(p[1]) {
                        return Err(format!(
                            "point {} = [{}, {}]: time must be finite, level in [0, 1]",
                            i + 1,
                            p[0],
                            p[1]
                        ));
                    }
                    if i > 0 && p[0] <= points[i - 1][0] {
                        return Err(format!(
                            "point {}: times must increase ({} after {})",
                            i + 1,
                            p[0],
                            points[i - 1][0]
                        ));
                    }
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn curves() {
        let c = ActivationCurve::Constant {
            level: 0.1,
            start_s: 0.0,
        };
        assert_eq!(c.at(0.3), 0.1);
        let r = ActivationCurve::Ramp {
            level: 0.2,
            start_s: 0.1,
            rise_s: 0.1,
        };
        assert_eq!(r.at(0.05), 0.0);
        assert!((r.at(0.15) - 0.1).abs() < 1e-12);
        assert_eq!(r.at(1.0), 0.2);
        let p = ActivationCurve::Piecewise {
            points: vec![[0.0, 0.0], [0.1, 0.5], [0.2, 0.0]],
        };
        assert!((p.at(0.05) - 0.25).abs() < 1e-12);
        assert!((p.at(0.15) - 0.25).abs() < 1e-12);
        assert_eq!(p.at(0.5), 0.0);
        assert_eq!(p.max_level(), 0.5);
        let bad = ActivationCurve::Piecewise {
            points: vec![[0.0, 0.0], [0.0, 0.5]],
        };
        assert!(bad.validate().is_err());
    }

    /// A level of 1e9 is named as 1e9, not as ten digits.
    #[test]
    fn bad_levels_are_named_short() {
        let c = ActivationCurve::Constant {
            level: 1e9,
            start_s: -1e-300,
        };
        assert_eq!(c.validate().unwrap_err(), "level 1e9 is outside [0, 1]");
        let c = ActivationCurve::Constant {
            level: 0.1,
            start_s: -1e-300,
        };
        assert_eq!(c.validate().unwrap_err(), "start_s -1e-300 must be >= 0");
    }
}
