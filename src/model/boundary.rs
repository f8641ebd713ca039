//! Boundary conditions on node sets: fixed, or moved rigidly.

use serde::{Deserialize, Serialize};

/// The largest translation of a prescribed motion along each axis, m.
pub const MAX_TRANSLATION_M: f64 = 1.0;

/// A prescribed rigid motion x(t) = c + R(t) (X - c) + d(t) of a node set:
/// a rotation by angle(t) about an axis through `centre_m`, then a
/// translation (jaw rotation, hyoid translation). Angle and translation
/// grow linearly over [start_s, start_s + duration_s] to their final values
/// and are held after.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigidMotion {
    #[serde(default)]
    pub centre_m: [f64; 3],
    #[serde(default = "default_axis")]
    pub axis: [f64; 3],
    #[serde(default)]
    pub angle_deg: f64,
    #[serde(default)]
    pub translation_m: [f64; 3],
    #[serde(default)]
    pub start_s: f64,
    pub duration_s: f64,
}

fn default_axis() -> [f64; 3] {
    [0.0, 1.0, 0.0]
}

impl RigidMotion {
    /// Fraction of the motion done at time t.
    fn progress(&self, t: f64) -> f64 {
        if self.duration_s <= 0.0 {
            return if t >= self.start_s { 1.0 } else { 0.0 };
        }
        ((t - self.start_s) / self.duration_s).clamp(0.0, 1.0)
    }

    /// Rotation matrix (rows) and translation at time t.
    pub fn at(&self, t: f64) -> ([[f64; 3]; 3], [f64; 3]) {
        self.at_progress(self.progress(t))
    }

    /// Rotation matrix (rows) and translation at a fraction `s` of the motion
    /// (s may lie outside [0, 1] when a [`ProgressHistory`] drives it).
    pub fn at_progress(&self, s: f64) -> ([[f64; 3]; 3], [f64; 3]) {
        let n = self.axis;
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        let n = if len > 0.0 {
            [n[0] / len, n[1] / len, n[2] / len]
        } else {
            [0.0, 1.0, 0.0]
        };
        let th = (self.angle_deg * s).to_radians();
        let (c, si) = (th.cos(), th.sin());
        let k = 1.0 - c;
        let r = [
            [
                c + n[0] * n[0] * k,
                n[0] * n[1] * k - n[2] * si,
                n[0] * n[2] * k + n[1] * si,
            ],
            [
                n[1] * n[0] * k + n[2] * si,
                c + n[1] * n[1] * k,
                n[1] * n[2] * k - n[0] * si,
            ],
            [
                n[2] * n[0] * k - n[1] * si,
                n[2] * n[1] * k + n[0] * si,
                c + n[2] * n[2] * k,
            ],
        ];
        let d = self.translation_m.map(|v| v * s);
        (r, d)
    }

    /// Displacement of a point with reference position `x` at time t.
    pub fn displacement(&self, x: [f64; 3], t: f64) -> [f64; 3] {
        self.displacement_at_progress(x, self.progress(t))
    }

    /// Displacement of a point with reference position `x` at a fraction
    /// `s` of the motion.
    pub fn displacement_at_progress(&self, x: [f64; 3], s: f64) -> [f64; 3] {
        let (r, d) = self.at_progress(s);
        let p = [
            x[0] - self.centre_m[0],
            x[1] - self.centre_m[1],
            x[2] - self.centre_m[2],
        ];
        let mut out = [0.0; 3];
        for i in 0..3 {
            out[i] =
                self.centre_m[i] + r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2] + d[i] - x[i];
        }
        out
    }

    /// Checks that the motion is well formed: every value finite, start
    /// and duration not negative, each translation component at most
    /// [`MAX_TRANSLATION_M`], the angle within 360 degrees, an axis when
    /// there is an angle. Returns a message naming the fault.
    pub fn validate(&self) -> Result<(), String> {
        let scalars = [self.angle_deg, self.start_s, self.duration_s];
        let mut all = self
            .centre_m
            .iter()
            .chain(&self.axis)
            .chain(&self.translation_m)
            .chain(scalars.iter());
        if all.any(|v| !v.is_finite()) {
            return Err("every value must be finite".into());
        }
        if self.duration_s < 0.0 || self.start_s < 0.0 {
            return Err("start_s and duration_s must be >= 0".into());
        }
        // Bounds far beyond any jaw or hyoid motion, so that a slip of the
        // exponent is refused here rather than met as a diverged solution.
        if self
            .translation_m
            .iter()
            .any(|t| t.abs() > MAX_TRANSLATION_M)
        {
            return Err(format!(
                "translation_m must be at most {MAX_TRANSLATION_M} m along each axis (a head is 0.2 m)"
            ));
        }
        if self.angle_deg.abs() > 360.0 {
            return Err("angle_deg must be within [-360, 360]".into());
        }
        if self.angle_deg != 0.0 && self.axis.iter().all(|&v| v == 0.0) {
            return Err("axis must be non-zero when angle_deg is set".into());
        }
        Ok(())
    }
}

/// A piecewise-linear history of a motion's progress, replacing its linear
/// ramp: progress(t) interpolates `values` at `times_s` (increasing) and is
/// held constant before the first and after the last time. Calibration uses
/// it to drive a plate with a measured displacement history (progress =
/// displacement / final translation). Attach it with
/// [`crate::model::Model::set_progress_history`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProgressHistory {
    pub times_s: Vec<f64>,
    pub values: Vec<f64>,
}

impl ProgressHistory {
    /// The progress at time t.
    pub fn at(&self, t: f64) -> f64 {
        let ts = &self.times_s;
        let n = ts.len();
        if n == 0 {
            return 0.0;
        }
        if t <= ts[0] {
            return self.values[0];
        }
        if t >= ts[n - 1] {
            return self.values[n - 1];
        }
        // First index with ts[k] > t.
        let k = ts.partition_point(|&x| x <= t);
        let (t0, t1) = (ts[k - 1], ts[k]);
        let (v0, v1) = (self.values[k - 1], self.values[k]);
        if t1 <= t0 {
            return v1;
        }
        v0 + (v1 - v0) * (t - t0) / (t1 - t0)
    }

    /// Checks lengths, finiteness and strictly increasing times.
    pub fn validate(&self) -> Result<(), String> {
        if self.times_s.len() != self.values.len() || self.times_s.is_empty() {
            return Err("times_s and values must have the same, non-zero length".into());
        }
        if self
            .times_s
            .iter()
            .chain(&self.values)
            .any(|v| !v.is_finite())
        {
            return Err("every time and value must be finite".into());
        }
        if self.times_s.windows(2).any(|w| w[1] <= w[0]) {
            return Err("times_s must increase strictly".into());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn progress_history_interpolates_and_holds() {
        let h = ProgressHistory {
            times_s: vec![0.0, 1.0, 3.0],
            values: vec![0.0, 1.0, -1.0],
        };
        assert!(h.validate().is_ok());
        assert_eq!(h.at(-1.0), 0.0);
        assert!((h.at(0.5) - 0.5).abs() < 1e-15);
        assert!((h.at(2.0) - 0.0).abs() < 1e-15);
        assert_eq!(h.at(9.0), -1.0);
        let m = RigidMotion {
            centre_m: [0.0; 3],
            axis: [0.0, 1.0, 0.0],
            angle_deg: 0.0,
            translation_m: [0.0, 0.0, 0.002],
            start_s: 0.0,
            duration_s: 1.0,
        };
        assert!((m.displacement_at_progress([0.0; 3], -0.5)[2] + 0.001).abs() < 1e-15);
    }

    #[test]
    fn rotation_about_y() {
        let m = RigidMotion {
            centre_m: [0.0; 3],
            axis: [0.0, 1.0, 0.0],
            angle_deg: 90.0,
            translation_m: [0.0; 3],
            start_s: 0.0,
            duration_s: 1.0,
        };
        let d = m.displacement([1.0, 0.0, 0.0], 1.0);
        // Right-handed about +y: x -> -z.
        assert!((d[0] + 1.0).abs() < 1e-12 && (d[2] + 1.0).abs() < 1e-12);
        let half = m.displacement([1.0, 0.0, 0.0], 0.5);
        assert!(half[0] < 0.0 && half[0] > -1.0);
    }
}
