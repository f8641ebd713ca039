//! The jaw's rigid motion from its sensors (the `jaw` effect).
//!
//! The mandible's sensors (the lower incisors, a canine) give its motion
//! in the mid-sagittal plane: a rotation theta about the y axis through a
//! hinge c near the condyles, and a translation d = (dx, dz) (the condyles
//! glide forward as the jaw opens). With the sensors' positions p_s at a
//! sample and p_s0 at the first one (x and z), each sample's pose solves
//!
//! min over theta, d: sum_s |R(theta) (p_s0 - c) + c + d - p_s|^2 + w N |d|^2,
//!
//! w the translation's cost (`translation_weight`; 0: a free rigid fit). Two
//! sensors a few millimetres apart fix a rotation poorly on their own (a
//! sensor's noise over their spacing), so the hinge and the weight carry
//! the rotation by the incisors' arc about the condyles. The minimum is in
//! closed form ([`fit_pose`]).
//! The poses are then smoothed in time by a Gaussian of standard
//! deviation `smoothing_s`, and the first is made the rest pose.

use super::registration::Registration;
use crate::model::boundary::RigidTrajectory;

/// A planar jaw pose: rotation about y (rad) and translation (mm) in x and z.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct JawPose {
    pub theta_rad: f64,
    pub dx_mm: f64,
    pub dz_mm: f64,
}

/// Rotates (x, z) by theta about y (right-handed: x' = c x + s z, z' = -s x + c z).
fn rotate(theta: f64, x: f64, z: f64) -> (f64, f64) {
    let (s, c) = theta.sin_cos();
    (c * x + s * z, -s * x + c * z)
}

/// The pose that moves the points `p0` (x, z) to `p` about `hinge` (x, z).
///
/// With a_s = p0_s - c and b_s = p_s - c, their means A and B, the
/// translation for a rotation held is d = (B - R A) / (1 + w), and putting
/// it back leaves a cost of the angle alone,
///
/// f(theta) = const - 2 [cos(theta) (S_c - k A.B) + sin(theta) (S_s - k A x B)],
///
/// with S_c = sum a_s . b_s, S_s = sum (a_z b_x - a_x b_z), A x B = A_z B_x -
/// A_x B_z and k = N / (1 + w): its minimum is theta = atan2(S_s - k A x B,
/// S_c - k A.B), in closed form (for w = 0 the centred Procrustes angle).
pub fn fit_pose(p0: &[[f64; 2]], p: &[[f64; 2]], hinge: [f64; 2], weight: f64) -> JawPose {
    let n = p0.len() as f64;
    let (mut sc, mut ss) = (0.0, 0.0);
    let (mut mean_a, mut mean_b) = ([0.0; 2], [0.0; 2]);
    for (a, b) in p0.iter().zip(p) {
        let (ax, az) = (a[0] - hinge[0], a[1] - hinge[1]);
        let (bx, bz) = (b[0] - hinge[0], b[1] - hinge[1]);
        sc += ax * bx + az * bz;
        ss += az * bx - ax * bz;
        mean_a = [mean_a[0] + ax / n, mean_a[1] + az / n];
        mean_b = [mean_b[0] + bx / n, mean_b[1] + bz / n];
    }
    let k = n / (1.0 + weight);
    let dot = mean_a[0] * mean_b[0] + mean_a[1] * mean_b[1];
    let cross = mean_a[1] * mean_b[0] - mean_a[0] * mean_b[1];
    let theta = (ss - k * cross).atan2(sc - k * dot);
    let (rx, rz) = rotate(theta, mean_a[0], mean_a[1]);
    JawPose {
        theta_rad: theta,
        dx_mm: (mean_b[0] - rx) / (1.0 + weight),
        dz_mm: (mean_b[1] - rz) / (1.0 + weight),
    }
}

/// The poses at every sample from the jaw sensors' tracks (each a track
/// of positions, mm), smoothed, the first made the rest pose.
pub fn estimate(
    tracks: &[&[[f64; 3]]],
    times_s: &[f64],
    hinge_mm: [f64; 3],
    weight: f64,
    smoothing_s: f64,
) -> Vec<JawPose> {
    let hinge = [hinge_mm[0], hinge_mm[2]];
    let p0: Vec<[f64; 2]> = tracks.iter().map(|t| [t[0][0], t[0][2]]).collect();
    let raw: Vec<JawPose> = (0..times_s.len())
        .map(|k| {
            let p: Vec<[f64; 2]> = tracks.iter().map(|t| [t[k][0], t[k][2]]).collect();
            fit_pose(&p0, &p, hinge, weight)
        })
        .collect();
    let smooth = |f: &dyn Fn(&JawPose) -> f64| -> Vec<f64> {
        let v: Vec<f64> = raw.iter().map(f).collect();
        gaussian_smooth(times_s, &v, smoothing_s)
    };
    let (th, dx, dz) = (
        smooth(&|p| p.theta_rad),
        smooth(&|p| p.dx_mm),
        smooth(&|p| p.dz_mm),
    );
    (0..times_s.len())
        .map(|k| JawPose {
            theta_rad: th[k] - th[0],
            dx_mm: dx[k] - dx[0],
            dz_mm: dz[k] - dz[0],
        })
        .collect()
}

/// Smooths `v` at `t` with a Gaussian of standard deviation `sigma_s`
/// (weights renormalised at the ends); unchanged for sigma 0.
pub fn gaussian_smooth(t: &[f64], v: &[f64], sigma_s: f64) -> Vec<f64> {
    if sigma_s <= 0.0 {
        return v.to_vec();
    }
    (0..t.len())
        .map(|i| {
            let (mut sw, mut s) = (0.0, 0.0);
            for j in 0..t.len() {
                let x = (t[j] - t[i]) / sigma_s;
                // Four standard deviations, the same on both sides for
                // evenly spaced samples despite the times' round-off.
                if x.abs() > 4.0 + 1e-9 {
                    continue;
                }
                let w = (-0.5 * x * x).exp();
                sw += w;
                s += w * v[j];
            }
            s / sw
        })
        .collect()
}

/// The sample whose pose raises the point `p0_mm` (x, z: the incisor
/// sensor at the first sample) highest about `hinge`: the jaw's most
/// closed sample. Ties go to the earliest.
pub fn most_closed(poses: &[JawPose], p0_mm: [f64; 2], hinge: [f64; 2]) -> usize {
    let height = |p: &JawPose| {
        let (_, z) = rotate(p.theta_rad, p0_mm[0] - hinge[0], p0_mm[1] - hinge[1]);
        z + hinge[1] + p.dz_mm
    };
    let mut best = 0;
    for (k, p) in poses.iter().enumerate() {
        if height(p) > height(&poses[best]) {
            best = k;
        }
    }
    best
}

/// The poses referred to sample `k` instead of the first: with P_t(x) =
/// R(theta_t) (x - c) + c + d_t the motion from the first sample to
/// sample t, Q_t = P_t o P_k^-1 moves the jaw from its pose at sample k:
///
/// Q_t(y) = R(theta_t - theta_k) (y - c) + c + d_t - R(theta_t - theta_k) d_k,
///
/// so Q_k is the identity and Q_0 = P_k^-1.
pub fn rebase(poses: &[JawPose], k: usize) -> Vec<JawPose> {
    let pk = poses[k];
    poses
        .iter()
        .map(|p| {
            let theta = p.theta_rad - pk.theta_rad;
            let (rx, rz) = rotate(theta, pk.dx_mm, pk.dz_mm);
            JawPose {
                theta_rad: theta,
                dx_mm: p.dx_mm - rx,
                dz_mm: p.dz_mm - rz,
            }
        })
        .collect()
}

/// Knots of the opening before the first sample: from the rest pose
/// (identity) at t = 0 to `first` at `open_s`, by the smooth step s(t) =
/// (1 - cos(pi t / open_s)) / 2 of the angle and the translation (no jump
/// in the mandible's velocity at either end), `knots` + 1 of them.
pub fn opening(first: JawPose, open_s: f64, knots: usize) -> Vec<(f64, JawPose)> {
    (0..=knots)
        .map(|i| {
            let t = open_s * i as f64 / knots as f64;
            let s = 0.5 * (1.0 - (std::f64::consts::PI * t / open_s).cos());
            (
                t,
                JawPose {
                    theta_rad: s * first.theta_rad,
                    dx_mm: s * first.dx_mm,
                    dz_mm: s * first.dz_mm,
                },
            )
        })
        .collect()
}

/// The path of the poses in the model's frame, at the model's times
/// `model_times_s` (one per pose: the samples, and any knots before them):
/// a rotation about y through the registered hinge, the translation
/// registered.
pub fn trajectory(
    poses: &[JawPose],
    model_times_s: &[f64],
    hinge_mm: [f64; 3],
    registration: &Registration,
) -> RigidTrajectory {
    RigidTrajectory {
        centre_m: registration.to_model(hinge_mm),
        times_s: model_times_s.to_vec(),
        rotation_rad: poses.iter().map(|p| [0.0, p.theta_rad, 0.0]).collect(),
        translation_m: poses
            .iter()
            .map(|p| registration.displacement_to_model([p.dx_mm, 0.0, p.dz_mm]))
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rotation_about_the_hinge_is_recovered() {
        let hinge = [-85.0, 25.0];
        let p0 = [[-6.0, -28.0], [-10.0, -25.0]];
        let theta = -0.07;
        let p: Vec<[f64; 2]> = p0
            .iter()
            .map(|a| {
                let (x, z) = rotate(theta, a[0] - hinge[0], a[1] - hinge[1]);
                [x + hinge[0], z + hinge[1]]
            })
            .collect();
        for w in [0.0, 1.0] {
            let pose = fit_pose(&p0, &p, hinge, w);
            assert!((pose.theta_rad - theta).abs() < 1e-9, "{pose:?}");
            assert!(
                pose.dx_mm.abs() < 1e-6 && pose.dz_mm.abs() < 1e-6,
                "{pose:?}"
            );
        }
        // A pure translation with no cost is a translation.
        let q: Vec<[f64; 2]> = p0.iter().map(|a| [a[0] + 1.0, a[1] - 2.0]).collect();
        let pose = fit_pose(&p0, &q, hinge, 0.0);
        assert!(pose.theta_rad.abs() < 1e-9 && (pose.dx_mm - 1.0).abs() < 1e-9);
    }

    /// Referring the poses to a later sample composes the motions: a
    /// point carried by Q_t from where sample k put it lands where P_t
    /// puts it from the first sample.
    #[test]
    fn rebased_poses_compose_to_the_same_motion() {
        let hinge = [-85.0, 25.0];
        let poses = [
            JawPose::default(),
            JawPose {
                theta_rad: 0.05,
                dx_mm: 0.8,
                dz_mm: -0.4,
            },
            JawPose {
                theta_rad: -0.09,
                dx_mm: -1.1,
                dz_mm: 0.6,
            },
        ];
        let apply = |p: &JawPose, x: [f64; 2]| {
            let (rx, rz) = rotate(p.theta_rad, x[0] - hinge[0], x[1] - hinge[1]);
            [rx + hinge[0] + p.dx_mm, rz + hinge[1] + p.dz_mm]
        };
        let x0 = [-6.0, -28.0];
        let q = rebase(&poses, 2);
        assert_eq!(q[2], JawPose::default());
        let at_k = apply(&poses[2], x0);
        for (p, qt) in poses.iter().zip(&q) {
            let want = apply(p, x0);
            let got = apply(qt, at_k);
            assert!(
                (want[0] - got[0]).abs() < 1e-12 && (want[1] - got[1]).abs() < 1e-12,
                "{want:?} {got:?}"
            );
        }
        // theta > 0 turns the front down about a hinge behind and above
        // it (the jaw opens): the third pose, turned up and raised, is the
        // most closed.
        assert_eq!(most_closed(&poses, x0, hinge), 2);
        // The opening starts at rest, ends at the pose, and is smooth.
        let knots = opening(q[0], 0.1, 10);
        assert_eq!(knots[0].1, JawPose::default());
        assert!((knots[10].0 - 0.1).abs() < 1e-15);
        assert!((knots[10].1.theta_rad - q[0].theta_rad).abs() < 1e-15);
        assert!((knots[1].1.dz_mm / q[0].dz_mm) < 0.03);
    }

    #[test]
    fn smoothing_keeps_a_line_and_damps_noise() {
        let t: Vec<f64> = (0..101).map(|k| k as f64 * 0.01).collect();
        let line: Vec<f64> = t.iter().map(|x| 2.0 * x).collect();
        let s = gaussian_smooth(&t, &line, 0.02);
        assert!((s[50] - 1.0).abs() < 1e-12);
        let zigzag: Vec<f64> = (0..101)
            .map(|k| if k % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let z = gaussian_smooth(&t, &zigzag, 0.02);
        assert!(z[50].abs() < 0.01, "{}", z[50]);
    }
}
