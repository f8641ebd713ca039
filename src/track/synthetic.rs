//! A recording made by glossa itself: a run with a known activation
//! history (and, optionally, a jaw that opens and closes), its sensors
//! sampled like an articulograph's, with seeded noise. What the tracking
//! must find is then known: the tests track such recordings on another
//! mesh, declared without the jaw's motion.
//!
//! The sensors: `TT`, `TB`, `TD`, three dorsal points of the mid-line of the
//! tongue's upper surface (1, 2.5 and 4 cm behind its tip), and `JAW`,
//! `JAWL` on the mandible (below the lower incisors' edge, and at the left
//! premolars), in the articulograph's frame: mm from the model's upper
//! incisor, x forward, y left, z up.

use super::registration::{self, upper_surface, Registration};
use super::TrackError;
use crate::backend::cpu::Simulation;
use crate::mesh::tongue::{self, Resolution};
use crate::model::boundary::RigidTrajectory;
use crate::model::{Model, ModelConfig};
use crate::muscle_names::MuscleName;
use crate::terms::activation::ActivationCurve;

/// What to record.
#[derive(Clone, Debug)]
pub struct Spec {
    pub resolution: Resolution,
    pub duration_s: f64,
    pub sample_interval_s: f64,
    pub activations: Vec<(MuscleName, ActivationCurve)>,
    /// The jaw's opening at the lower incisors, mm (0: no jaw motion); it
    /// opens and closes as sin^2 from `jaw_start_s` to the end.
    pub jaw_opening_mm: f64,
    pub jaw_start_s: f64,
    /// The jaw's hinge, mm in the recording's frame.
    pub hinge_mm: [f64; 3],
    /// Gaussian noise on every coordinate, standard deviation, mm.
    pub noise_mm: f64,
    /// A constant offset added to the target sensors' recorded positions,
    /// mm: a registration that puts them off the points that moved.
    pub sensor_shift_mm: [f64; 3],
    pub seed: u64,
}

impl Spec {
    /// The tests' recording: rest for 50 ms, then genioglossus posterior,
    /// styloglossus and verticalis in turn, over 0.3 s at 100 Hz, with the
    /// jaw opening by `jaw_opening_mm`, 0.3 mm of noise.
    pub fn standard(resolution: Resolution, jaw_opening_mm: f64) -> Spec {
        let name = |s: &str| MuscleName::parse(s).expect("a muscle");
        let piecewise = |points: &[[f64; 2]]| ActivationCurve::Piecewise {
            points: points.to_vec(),
        };
        Spec {
            resolution,
            duration_s: 0.3,
            sample_interval_s: 0.01,
            activations: vec![
                (
                    name("GGP"),
                    piecewise(&[[0.05, 0.0], [0.15, 0.08], [0.3, 0.04]]),
                ),
                (
                    name("STY"),
                    piecewise(&[[0.1, 0.0], [0.2, 0.06], [0.3, 0.02]]),
                ),
                (name("VERT"), piecewise(&[[0.15, 0.0], [0.25, 0.05]])),
            ],
            jaw_opening_mm,
            jaw_start_s: 0.05,
            hinge_mm: [-85.0, 0.0, 25.0],
            noise_mm: 0.3,
            sensor_shift_mm: [0.0; 3],
            seed: 2026,
        }
    }
}

/// The recorded sensors' names: three targets, two on the jaw.
pub const TARGETS: [&str; 3] = ["TT", "TB", "TD"];
pub const JAW_SENSORS: [&str; 2] = ["JAW", "JAWL"];

/// A recording and what made it.
#[derive(Clone, Debug)]
pub struct Synthetic {
    /// The CSV text: `t_s` and `NAME_c1..3` per sensor, mm.
    pub csv: String,
    /// The noise-free positions of each sensor (targets, then jaw), mm
    /// (the targets' shifted by [`Spec::sensor_shift_mm`]).
    pub truth_mm: Vec<Vec<[f64; 3]>>,
    pub times_s: Vec<f64>,
}

/// A deterministic normal sequence (splitmix64 and Box-Muller).
struct Normal(u64);

impl Normal {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    fn sample(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// The mid-line node of the upper surface nearest to `x` (m) among the
/// highest of their column (no mid-line node above them at their x).
fn dorsal_node(mesh: &crate::mesh::Mesh, surface: &[[u32; 3]], x: f64) -> Option<u32> {
    let mut midline: Vec<u32> = surface
        .iter()
        .flatten()
        .copied()
        .filter(|&n| mesh.nodes[n as usize][1].abs() < 1e-4)
        .collect();
    midline.sort_unstable();
    midline.dedup();
    let top = |n: u32| {
        let p = mesh.nodes[n as usize];
        !midline.iter().any(|&m| {
            let q = mesh.nodes[m as usize];
            (q[0] - p[0]).abs() < 1e-4 && q[2] > p[2]
        })
    };
    midline
        .iter()
        .copied()
        .filter(|&n| top(n))
        .min_by(|&a, &b| {
            let da = (mesh.nodes[a as usize][0] - x).abs();
            let db = (mesh.nodes[b as usize][0] - x).abs();
            da.total_cmp(&db)
        })
}

/// Runs `spec` and samples its sensors.
pub fn record(spec: &Spec) -> Result<Synthetic, TrackError> {
    let t = tongue::generate(spec.resolution);
    let mut config = ModelConfig::for_tongue(&t);
    config.activations = spec.activations.clone();
    let reg = Registration {
        incisor_m: registration::upper_incisor(&t.obstacles).expect("the tongue's upper teeth"),
        scale: 1.0,
    };
    let lower = registration::lower_incisor(&t.obstacles).expect("the tongue's mandible");
    let hinge_m = reg.to_model(spec.hinge_mm);
    let radius = ((lower[0] - hinge_m[0]).powi(2) + (lower[2] - hinge_m[2]).powi(2)).sqrt();
    let theta_max = 2.0 * (spec.jaw_opening_mm * 1e-3 / (2.0 * radius)).asin();
    let span = spec.duration_s - spec.jaw_start_s;
    let jaw_theta = |time: f64| {
        if time <= spec.jaw_start_s {
            0.0
        } else {
            theta_max
                * (std::f64::consts::PI * (time - spec.jaw_start_s) / span)
                    .sin()
                    .powi(2)
        }
    };
    let knots: Vec<f64> = (0..=((spec.duration_s / 0.005).round() as usize))
        .map(|k| k as f64 * 0.005)
        .collect();
    let path = RigidTrajectory {
        centre_m: hinge_m,
        times_s: knots.clone(),
        rotation_rad: knots.iter().map(|&x| [0.0, jaw_theta(x), 0.0]).collect(),
        translation_m: vec![[0.0; 3]; knots.len()],
    };
    if spec.jaw_opening_mm > 0.0 {
        let first = config.prescribed.len() + config.trajectories.len();
        for set in ["mandible", "mylohyoid_line", "sublingual"] {
            config.trajectories.push((set.into(), 0b111, path.clone()));
        }
        config.moving_obstacles.push(("mandible".into(), first));
    }
    let model = Model::new(&t.mesh, &config).map_err(|e| TrackError::Run {
        context: "building the synthetic recording's model".into(),
        source: e,
    })?;
    let surface = upper_surface(&t.mesh, 0.0);
    let x_tip = t
        .mesh
        .nodes
        .iter()
        .map(|p| p[0])
        .fold(f64::NEG_INFINITY, f64::max);
    let mut nodes = Vec::new();
    for back_mm in [10.0, 25.0, 40.0] {
        nodes.push(
            dorsal_node(&t.mesh, &surface, x_tip - back_mm * 1e-3).ok_or_else(|| {
                TrackError::File {
                    file: "synthetic recording".into(),
                    message: format!(
                        "no mid-line node of the upper surface {back_mm} mm behind the tip"
                    ),
                }
            })?,
        );
    }
    // On the mandible: 2 mm below the incisors' edge, and the left premolars.
    let jaw_points = [
        [lower[0] - 1e-3, 0.0, lower[2] - 2e-3],
        [lower[0] - 15e-3, 12e-3, lower[2] - 3e-3],
    ];
    let mut sim = Simulation::new(model).map_err(|e| TrackError::Run {
        context: "starting the synthetic recording".into(),
        source: e,
    })?;
    let n = (spec.duration_s / spec.sample_interval_s).round() as usize + 1;
    let mut truth: Vec<Vec<[f64; 3]>> = vec![Vec::with_capacity(n); nodes.len() + jaw_points.len()];
    let mut times = Vec::with_capacity(n);
    for k in 0..n {
        let time = k as f64 * spec.sample_interval_s;
        sim.advance_to(time).map_err(|e| TrackError::Run {
            context: format!("the synthetic recording at t = {time:.3} s"),
            source: e,
        })?;
        times.push(time);
        for (i, &node) in nodes.iter().enumerate() {
            let x = t.mesh.nodes[node as usize];
            let u = sim.state.u[node as usize];
            let p = reg.to_recording([x[0] + u[0], x[1] + u[1], x[2] + u[2]]);
            truth[i].push([0, 1, 2].map(|a| p[a] + spec.sensor_shift_mm[a]));
        }
        let pose = path.at(if spec.jaw_opening_mm > 0.0 { time } else { 0.0 });
        for (j, p) in jaw_points.iter().enumerate() {
            truth[nodes.len() + j].push(reg.to_recording(pose.apply(*p)));
        }
    }
    let mut noise = Normal(spec.seed);
    let names: Vec<&str> = TARGETS.iter().chain(JAW_SENSORS.iter()).copied().collect();
    let mut csv = String::from("t_s");
    for name in &names {
        for c in 1..=3 {
            csv.push_str(&format!(",{name}_c{c}"));
        }
    }
    csv.push('\n');
    for (k, time) in times.iter().enumerate() {
        csv.push_str(&format!("{time:.3}"));
        for track in &truth {
            for a in 0..3 {
                csv.push_str(&format!(
                    ",{:.4}",
                    track[k][a] + spec.noise_mm * noise.sample()
                ));
            }
        }
        csv.push('\n');
    }
    Ok(Synthetic {
        csv,
        truth_mm: truth,
        times_s: times,
    })
}
