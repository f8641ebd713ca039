//! Boundary conditions on node sets: fixed, or moved rigidly, by a ramp
//! ([`RigidMotion`], its progress optionally driven by a
//! [`ProgressHistory`]) or along a measured path ([`RigidTrajectory`]: the
//! jaw of an articulography recording). A moving obstacle follows one of
//! these motions ([`RigidPose`]).

pub use crate::geometry::{rotation_matrix, RigidPose};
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
    pub fn progress(&self, t: f64) -> f64 {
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

/// A rigid motion given along a path, as a measured jaw moves: at time
/// `times_s[i]` the body has turned by the rotation vector `rotation_rad[i]`
/// (axis times angle) about `centre_m` and moved by `translation_m[i]`;
/// linear between the knots (in the rotation vector, exact for a fixed
/// axis), held before the first and after the last.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigidTrajectory {
    #[serde(default)]
    pub centre_m: [f64; 3],
    pub times_s: Vec<f64>,
    pub rotation_rad: Vec<[f64; 3]>,
    pub translation_m: Vec<[f64; 3]>,
}

impl RigidTrajectory {
    /// The pose at time t.
    pub fn at(&self, t: f64) -> RigidPose {
        let ts = &self.times_s;
        let (w, d) = if ts.is_empty() {
            ([0.0; 3], [0.0; 3])
        } else if t <= ts[0] {
            (self.rotation_rad[0], self.translation_m[0])
        } else if t >= ts[ts.len() - 1] {
            let n = ts.len() - 1;
            (self.rotation_rad[n], self.translation_m[n])
        } else {
            let k = ts.partition_point(|&x| x <= t);
            let (t0, t1) = (ts[k - 1], ts[k]);
            let f = if t1 > t0 { (t - t0) / (t1 - t0) } else { 1.0 };
            let lerp = |a: [f64; 3], b: [f64; 3]| {
                [
                    a[0] + f * (b[0] - a[0]),
                    a[1] + f * (b[1] - a[1]),
                    a[2] + f * (b[2] - a[2]),
                ]
            };
            (
                lerp(self.rotation_rad[k - 1], self.rotation_rad[k]),
                lerp(self.translation_m[k - 1], self.translation_m[k]),
            )
        };
        RigidPose {
            rotation: rotation_matrix(w),
            centre_m: self.centre_m,
            translation_m: d,
        }
    }

    /// Checks lengths, finiteness, increasing times and the bounds of a
    /// [`RigidMotion`] (each translation at most [`MAX_TRANSLATION_M`], each
    /// rotation at most 2 pi); the message names the fault.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.times_s.len();
        if n == 0 || self.rotation_rad.len() != n || self.translation_m.len() != n {
            return Err(format!(
                "times_s, rotation_rad and translation_m must have the same, non-zero length ({}, {}, {})",
                n,
                self.rotation_rad.len(),
                self.translation_m.len()
            ));
        }
        let values = self
            .times_s
            .iter()
            .chain(self.centre_m.iter())
            .chain(self.rotation_rad.iter().flatten())
            .chain(self.translation_m.iter().flatten());
        if values.clone().any(|v| !v.is_finite()) {
            return Err("every value must be finite".into());
        }
        if let Some(k) = (1..n).find(|&k| self.times_s[k] <= self.times_s[k - 1]) {
            return Err(format!(
                "times_s must increase: {} after {} at knot {}",
                self.times_s[k],
                self.times_s[k - 1],
                k + 1
            ));
        }
        if self
            .translation_m
            .iter()
            .flatten()
            .any(|t| t.abs() > MAX_TRANSLATION_M)
        {
            return Err(format!(
                "translation_m must be at most {MAX_TRANSLATION_M} m along each axis"
            ));
        }
        if self
            .rotation_rad
            .iter()
            .any(|w| (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt() > std::f64::consts::TAU)
        {
            return Err("each rotation must be at most 2 pi rad".into());
        }
        Ok(())
    }
}

/// How a node set (and the obstacles that go with it) is moved.
#[derive(Clone, Debug, PartialEq)]
pub enum Motion {
    /// A ramp to a final pose ([`RigidMotion`]), its progress optionally
    /// driven by a [`ProgressHistory`].
    Ramp(RigidMotion, Option<ProgressHistory>),
    /// A path of poses ([`RigidTrajectory`]).
    Path(RigidTrajectory),
}

impl Motion {
    /// The pose at time t.
    pub fn pose(&self, t: f64) -> RigidPose {
        match self {
            Motion::Ramp(m, progress) => {
                let (rotation, translation_m) = match progress {
                    Some(h) => m.at_progress(h.at(t)),
                    None => m.at(t),
                };
                RigidPose {
                    rotation,
                    centre_m: m.centre_m,
                    translation_m,
                }
            }
            Motion::Path(p) => p.at(t),
        }
    }

    /// The displacement at time t of the point at rest position `x`.
    #[inline]
    pub fn displacement(&self, x: [f64; 3], t: f64) -> [f64; 3] {
        match self {
            Motion::Ramp(m, Some(h)) => m.displacement_at_progress(x, h.at(t)),
            Motion::Ramp(m, None) => m.displacement(x, t),
            Motion::Path(p) => {
                let y = p.at(t).apply(x);
                [y[0] - x[0], y[1] - x[1], y[2] - x[2]]
            }
        }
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
    fn a_trajectory_interpolates_its_poses_and_inverts_them() {
        let t = RigidTrajectory {
            centre_m: [0.1, 0.0, 0.05],
            times_s: vec![0.0, 1.0],
            rotation_rad: vec![[0.0; 3], [0.0, 0.2, 0.0]],
            translation_m: vec![[0.0; 3], [0.002, 0.0, -0.004]],
        };
        assert!(t.validate().is_ok());
        let half = t.at(0.5);
        let x = [0.03, 0.01, 0.02];
        let moved = half.apply(x);
        let back = half.to_rest(moved);
        for i in 0..3 {
            assert!((back[i] - x[i]).abs() < 1e-15, "{back:?}");
        }
        // Half way: half the angle about y, half the translation.
        let m = RigidMotion {
            centre_m: t.centre_m,
            axis: [0.0, 1.0, 0.0],
            angle_deg: 0.1f64.to_degrees(),
            translation_m: [0.001, 0.0, -0.002],
            start_s: 0.0,
            duration_s: 1.0,
        };
        let d = m.displacement(x, 1.0);
        for i in 0..3 {
            assert!((moved[i] - x[i] - d[i]).abs() < 1e-15);
        }
        assert_eq!(t.at(-1.0).translation_m, [0.0; 3]);
        assert_eq!(t.at(5.0).translation_m, [0.002, 0.0, -0.004]);
        let bad = RigidTrajectory {
            times_s: vec![0.0, 0.0],
            ..t
        };
        assert!(bad.validate().unwrap_err().contains("increase"));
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
