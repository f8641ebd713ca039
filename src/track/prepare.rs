//! Before the inverse: the recording read, the frames registered, each
//! target sensor attached to the model, the jaw's path estimated from its
//! sensors, and the reference sensors' displacements (what the residual
//! is tested against).

use super::analysis::Covariate;
use super::file::{JawRest, Role, Tracking};
use super::inverse::Target;
use super::jaw::{self, JawPose};
use super::recording::{self, FilledGap, ReadSpec, Recording};
use super::registration::{self, Registration};
use super::TrackError;
use crate::model::boundary::RigidTrajectory;

/// Where a target sensor sits on the model.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Placement {
    pub name: String,
    /// Its first measured position in the model's frame, m.
    pub registered_m: [f64; 3],
    /// The material point it is attached to, m.
    pub attached_m: [f64; 3],
    /// The distance between the two, mm.
    pub distance_mm: f64,
    /// Whether the file gave the point (`attach_m`).
    pub given: bool,
}

/// Everything the trials share.
#[derive(Clone, Debug)]
pub struct Prepared {
    pub recording: Recording,
    pub registration: Registration,
    pub targets: Vec<Target>,
    pub placements: Vec<Placement>,
    /// The jaw's poses at the samples (from the model's rest: the first
    /// sample, or the most closed with `[jaw] rest = "closest"`) and its
    /// path in the model's clock, when jaw sensors are given.
    pub jaw_poses: Option<Vec<JawPose>>,
    pub jaw_path: Option<RigidTrajectory>,
    /// The sample the model's rest mandible stands for, with its opening
    /// there (from the rest to the first sample's pose), when jaw sensors
    /// are given.
    pub jaw_rest: Option<JawRestSample>,
    /// The reference and jaw sensors' displacements from the first sample,
    /// by axis.
    pub covariates: Vec<Covariate>,
    pub filled: Vec<FilledGap>,
}

/// Reads and registers `tracking`'s recording.
pub fn prepare(tracking: &Tracking) -> Result<Prepared, TrackError> {
    let spec = read_spec(tracking);
    let rec = recording::read(&tracking.recording_file, &spec)?;
    let reg = registration_of(tracking)?;
    let (targets, placements) = attach_targets(tracking, &rec, &reg)?;
    let (jaw_poses, jaw_path, jaw_rest) = jaw_from_sensors(tracking, &rec, &reg)?;
    let covariates = displacement_covariates(tracking, &rec);
    Ok(Prepared {
        filled: rec.filled.clone(),
        recording: rec,
        registration: reg,
        targets,
        placements,
        jaw_poses,
        jaw_rest,
        jaw_path,
        covariates,
    })
}

/// What to read of the recording: the time column, each sensor's three
/// columns, the unit, the longest gap filled and the time window.
fn read_spec(tracking: &Tracking) -> ReadSpec<'_> {
    ReadSpec {
        time_column: &tracking.time_column,
        sensors: tracking
            .sensors
            .iter()
            .map(|s| (s.name.clone(), s.columns.clone()))
            .collect(),
        mm_per_unit: tracking.mm_per_unit,
        max_gap_s: tracking.recording.max_gap_s,
        window_s: tracking.window_s,
    }
}

/// The registration of the recording's frame to the model's: by the
/// upper incisor (given, or that of the obstacle upper_teeth) and scale.
fn registration_of(tracking: &Tracking) -> Result<Registration, TrackError> {
    let incisor_m = match tracking.incisor_m {
        Some(i) => i,
        None => registration::upper_incisor(&tracking.scenario.config.obstacles).ok_or_else(|| {
            TrackError::File {
                file: tracking.file.clone(),
                message: "the model has no obstacle named upper_teeth to register the recording by: give [registration] incisor_m".into(),
            }
        })?,
    };
    Ok(Registration {
        incisor_m,
        scale: tracking.registration.scale,
    })
}

/// Each target sensor attached to the model's upper surface (at its first
/// registered position, or where `attach_m` says) and where it sits;
/// a sensor further than `registration.max_distance_m` is refused.
fn attach_targets(
    tracking: &Tracking,
    rec: &Recording,
    reg: &Registration,
) -> Result<(Vec<Target>, Vec<Placement>), TrackError> {
    let surface = registration::upper_surface(&tracking.scenario.mesh, 0.0);
    let mut targets = Vec::new();
    let mut placements = Vec::new();
    for s in tracking.sensors_of(Role::Target) {
        let track = &rec.positions_mm[&s.name];
        let registered = reg.to_model(track[0]);
        let point = s.attach_m.unwrap_or(registered);
        let attachment = registration::attach(&tracking.scenario.mesh, &surface, point)
            .ok_or_else(|| TrackError::Sensor {
                file: tracking.file.clone(),
                sensor: s.name.clone(),
                message: "the model has no upper surface to attach it to".into(),
            })?;
        let distance = {
            let d: f64 = (0..3)
                .map(|a| (attachment.point_m[a] - registered[a]).powi(2))
                .sum();
            d.sqrt()
        };
        let limit = tracking.registration.max_distance_m;
        if s.attach_m.is_none() && distance > limit {
            return Err(TrackError::Sensor {
                file: tracking.file.clone(),
                sensor: s.name.clone(),
                message: format!(
                    "after registration it lies {:.1} mm from the model's upper surface (registration.max_distance_m = {} m): \
                     check the recording's frame and unit, [registration] incisor_m and scale, or give attach_m",
                    distance * 1e3,
                    limit
                ),
            });
        }
        placements.push(Placement {
            name: s.name.clone(),
            registered_m: registered,
            attached_m: attachment.point_m,
            distance_mm: distance * 1e3,
            given: s.attach_m.is_some(),
        });
        targets.push(Target {
            name: s.name.clone(),
            attachment,
            measured_mm: track.clone(),
        });
    }
    Ok((targets, placements))
}

/// The sample the model's rest mandible stands for (`[jaw] rest`) and the
/// first sample's pose from there.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct JawRestSample {
    pub rest: JawRest,
    pub sample: usize,
    pub time_s: f64,
    /// The first sample's pose from the rest (the identity for `first`).
    pub first_pose: JawPose,
}

/// Knots of the mandible's opening before the first sample (`[jaw] rest =
/// "closest"`): enough for the smooth step to be smooth at 100 Hz.
const OPENING_KNOTS: usize = 20;

/// The jaw's poses at the samples and its path in the model's clock
/// (after `track.settle_s`), estimated from the jaw sensors; `None`
/// without jaw sensors. With `[jaw] rest = "closest"` the poses are
/// referred to the jaw's most closed sample (the model's rest), and the
/// path opens the mandible from rest to the first sample's pose over the
/// first half of the settling, holding it for the second.
#[allow(clippy::type_complexity)]
fn jaw_from_sensors(
    tracking: &Tracking,
    rec: &Recording,
    reg: &Registration,
) -> Result<
    (
        Option<Vec<JawPose>>,
        Option<RigidTrajectory>,
        Option<JawRestSample>,
    ),
    TrackError,
> {
    let times = &rec.times_s;
    let model_times: Vec<f64> = times
        .iter()
        .map(|t| tracking.track.settle_s + (t - times[0]))
        .collect();
    let jaw_tracks: Vec<&[[f64; 3]]> = tracking
        .sensors_of(Role::Jaw)
        .map(|s| rec.positions_mm[&s.name].as_slice())
        .collect();
    Ok(if jaw_tracks.is_empty() {
        (None, None, None)
    } else {
        let hinge = tracking.jaw.hinge_mm;
        let mut poses = jaw::estimate(
            &jaw_tracks,
            times,
            hinge,
            tracking.jaw.translation_weight,
            tracking.jaw.smoothing_s,
        );
        let mut knots: Vec<(f64, JawPose)> = Vec::new();
        let mut sample = 0;
        if tracking.jaw_rest == JawRest::Closest {
            let incisor = [jaw_tracks[0][0][0], jaw_tracks[0][0][2]];
            sample = jaw::most_closed(&poses, incisor, [hinge[0], hinge[2]]);
            poses = jaw::rebase(&poses, sample);
            // (A file whose jaw effect is unused may leave settle_s at 0:
            // its path then starts open.)
            if tracking.track.settle_s > 0.0 {
                knots = jaw::opening(poses[0], 0.5 * tracking.track.settle_s, OPENING_KNOTS);
            }
        }
        let rest = JawRestSample {
            rest: tracking.jaw_rest,
            sample,
            time_s: times[sample],
            first_pose: poses[0],
        };
        knots.extend(model_times.iter().copied().zip(poses.iter().copied()));
        let (knot_times, knot_poses): (Vec<f64>, Vec<JawPose>) = knots.into_iter().unzip();
        let path = jaw::trajectory(&knot_poses, &knot_times, hinge, reg);
        path.validate().map_err(|m| TrackError::File {
            file: tracking.file.clone(),
            message: format!("the jaw's path from its sensors: {m}"),
        })?;
        (Some(poses), Some(path), Some(rest))
    })
}

/// The reference and jaw sensors' displacements (mm) from the first
/// sample, one covariate per sensor and axis.
fn displacement_covariates(tracking: &Tracking, rec: &Recording) -> Vec<Covariate> {
    let mut covariates = Vec::new();
    for s in tracking.sensors.iter().filter(|s| s.role != Role::Target) {
        let track = &rec.positions_mm[&s.name];
        for (a, axis) in ["x", "y", "z"].iter().enumerate() {
            covariates.push(Covariate {
                name: format!("{} {axis} displacement", s.name),
                values: track.iter().map(|p| p[a] - track[0][a]).collect(),
            });
        }
    }
    covariates
}
