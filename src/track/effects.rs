//! The candidate effects as extensions of the simulation, each made of
//! features any scenario has:
//!
//! - `jaw`: the tongue's mandible-attached node sets (the mental spine,
//!   the mylohyoid lines, the sublingual underside) and the mandible's
//!   obstacle follow the jaw's measured path ([`super::jaw`]): a
//!   `[[boundary.prescribed]]` path per set, the obstacles moving with it;
//! - `hyoid`: the hyoid seat translates along x and z, two more unknowns
//!   of the inverse per window (a path of translations, piecewise linear
//!   between the windows' ends: a `[[boundary.prescribed]]` path);
//! - `activation_dynamics`: the unknowns are neural excitations, held over
//!   each window, and each muscle's activation follows them by the
//!   first-order law of [`crate::terms::activation::dynamics`] (the
//!   scenario's `[activation_dynamics]`; its time constants when the
//!   file gives the table, Zajac's otherwise);
//! - `active_stiffening`: the tissue's isochoric and hourglass stiffness
//!   grows with the activation of the element's muscles
//!   ([`crate::terms::fibre::active_stiffening`], the scenario's
//!   `[muscle] active_stiffness_ratio`; where the file leaves it at 1,
//!   Duck's contracted over relaxed muscle, 17.7).
//!
//! The fifth candidate, `attachment`, changes nothing of the model: it
//! moves the sensors on it ([`super::placement`]).

use super::file::{Effect, Tracking};
use super::TrackError;
use crate::model::boundary::RigidTrajectory;
use crate::model::Model;
use crate::terms::activation::dynamics::ActivationDynamics;
use crate::terms::fibre;

/// The model of a set of effects, and how the inverse reaches them.
#[derive(Clone, Debug)]
pub struct Setup {
    pub effects: Vec<Effect>,
    pub model: Model,
    /// The prescribed motion (index into the model's motions) of the
    /// hyoid seat, with the `hyoid` effect.
    pub hyoid_motion: Option<usize>,
    /// The law from excitations to activations, with `activation_dynamics`.
    pub dynamics: Option<ActivationDynamics>,
    /// The jaw's path, with `jaw`.
    pub jaw_path: Option<RigidTrajectory>,
}

/// The ratio of active to passive tissue stiffness the
/// `active_stiffening` effect takes: the scenario's
/// `[muscle] active_stiffness_ratio`, or where it is 1 (the default)
/// [`fibre::CONTRACTED_OVER_RELAXED`].
pub fn stiffness_ratio(tracking: &Tracking) -> f64 {
    let r = tracking.scenario.config.fibre.active_stiffness_ratio;
    if r != 1.0 {
        r
    } else {
        fibre::CONTRACTED_OVER_RELAXED
    }
}

/// A path that holds the rest pose (the start of one the inverse extends).
pub fn rest_path() -> RigidTrajectory {
    RigidTrajectory {
        centre_m: [0.0; 3],
        times_s: vec![0.0],
        rotation_rad: vec![[0.0; 3]],
        translation_m: vec![[0.0; 3]],
    }
}

/// The model of `tracking`'s scenario with `effects`; `jaw_path` (in the
/// model's times and frame) is needed with `jaw`.
pub fn setup(
    tracking: &Tracking,
    effects: &[Effect],
    jaw_path: Option<&RigidTrajectory>,
) -> Result<Setup, TrackError> {
    let mut effects = effects.to_vec();
    effects.sort();
    effects.dedup();
    let scenario = &tracking.scenario;
    let mut config = scenario.config.clone();
    let file_err = |message: String| TrackError::File {
        file: tracking.file.clone(),
        message,
    };
    let mut jaw = None;
    if effects.contains(&Effect::Jaw) {
        let path = jaw_path
            .ok_or_else(|| file_err("the jaw effect needs the jaw sensors' path".into()))?
            .clone();
        let first = config.prescribed.len() + config.trajectories.len();
        for set in &tracking.jaw_sets {
            config.trajectories.push((set.clone(), 0b111, path.clone()));
        }
        if tracking.jaw_sets.is_empty() {
            return Err(file_err(
                "the jaw effect has no node set to move (jaw.sets is empty, and the mesh has none of mandible, mylohyoid_line, sublingual)".into(),
            ));
        }
        for o in &tracking.jaw_obstacles {
            config.moving_obstacles.push((o.clone(), first));
        }
        jaw = Some(path);
    }
    let mut hyoid_motion = None;
    if effects.contains(&Effect::Hyoid) {
        hyoid_motion = Some(config.prescribed.len() + config.trajectories.len());
        config
            .trajectories
            .push((tracking.hyoid_set.clone(), 0b111, rest_path()));
    }
    let dynamics = effects
        .contains(&Effect::ActivationDynamics)
        .then(|| scenario.activation_dynamics.clone().unwrap_or_default());
    config.fibre.active_stiffness_ratio = if effects.contains(&Effect::ActiveStiffening) {
        stiffness_ratio(tracking)
    } else {
        1.0
    };
    // The inverse sets every channel's curve itself.
    config.activations.clear();
    let model = Model::new(&scenario.mesh, &config).map_err(|e| TrackError::Run {
        context: format!(
            "building the model with effects [{}]",
            effects
                .iter()
                .map(|e| e.name())
                .collect::<Vec<_>>()
                .join(", ")
        ),
        source: e,
    })?;
    Ok(Setup {
        effects,
        model,
        hyoid_motion,
        dynamics,
        jaw_path: jaw,
    })
}
