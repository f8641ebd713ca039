//! Rigid poses: where a rigidly moved body (a node set, an obstacle) is,
//! and the rotation matrices they are made of.

/// The rotation matrix (rows) of the rotation vector `w` (axis times
/// angle, rad), by Rodrigues' formula.
pub fn rotation_matrix(w: [f64; 3]) -> [[f64; 3]; 3] {
    let th = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
    if th == 0.0 {
        return [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    }
    let n = [w[0] / th, w[1] / th, w[2] / th];
    let (c, si) = (th.cos(), th.sin());
    let k = 1.0 - c;
    [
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
    ]
}

/// Where a rigidly moved body is at one time: a point at rest position X
/// is at x = c + R (X - c) + d.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidPose {
    /// R, by rows.
    pub rotation: [[f64; 3]; 3],
    /// The centre c of the rotation, m.
    pub centre_m: [f64; 3],
    /// The translation d, m.
    pub translation_m: [f64; 3],
}

impl RigidPose {
    /// The current position of the rest position `x`.
    #[inline]
    pub fn apply(&self, x: [f64; 3]) -> [f64; 3] {
        let p = [
            x[0] - self.centre_m[0],
            x[1] - self.centre_m[1],
            x[2] - self.centre_m[2],
        ];
        let r = &self.rotation;
        let mut out = [0.0; 3];
        for i in 0..3 {
            out[i] = self.centre_m[i]
                + r[i][0] * p[0]
                + r[i][1] * p[1]
                + r[i][2] * p[2]
                + self.translation_m[i];
        }
        out
    }

    /// The rest position of the current position `x`: X = c + R^T (x - c - d).
    #[inline]
    pub fn to_rest(&self, x: [f64; 3]) -> [f64; 3] {
        let p = [
            x[0] - self.centre_m[0] - self.translation_m[0],
            x[1] - self.centre_m[1] - self.translation_m[1],
            x[2] - self.centre_m[2] - self.translation_m[2],
        ];
        let r = &self.rotation;
        let mut out = [0.0; 3];
        for j in 0..3 {
            out[j] = self.centre_m[j] + r[0][j] * p[0] + r[1][j] * p[1] + r[2][j] * p[2];
        }
        out
    }

    /// The rotation of a vector (a normal, a force) from the rest frame.
    #[inline]
    pub fn rotate(&self, v: [f64; 3]) -> [f64; 3] {
        let r = &self.rotation;
        [
            r[0][0] * v[0] + r[0][1] * v[1] + r[0][2] * v[2],
            r[1][0] * v[0] + r[1][1] * v[1] + r[1][2] * v[2],
            r[2][0] * v[0] + r[2][1] * v[1] + r[2][2] * v[2],
        ]
    }

    /// The rotation of a vector back into the rest frame (R^T v).
    #[inline]
    pub fn unrotate(&self, v: [f64; 3]) -> [f64; 3] {
        let r = &self.rotation;
        [
            r[0][0] * v[0] + r[1][0] * v[1] + r[2][0] * v[2],
            r[0][1] * v[0] + r[1][1] * v[1] + r[2][1] * v[2],
            r[0][2] * v[0] + r[1][2] * v[1] + r[2][2] * v[2],
        ]
    }
}
