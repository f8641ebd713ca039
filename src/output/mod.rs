//! Running a scenario to its outputs: .vtu frames with a .pvd time series,
//! and a summary JSON.
//!
//! Frames hold the point field `displacement` (m) and the cell fields
//! `von_mises_strain` (logarithmic, dimensionless), `von_mises_stress`
//! (Cauchy, Pa), `fibre_stretch` and `activation`, with the mesh's muscle
//! membership arrays. Every file is written atomically, and the .pvd and
//! summary are rewritten as the run goes, so a run that stops (by an error
//! or an interrupt) leaves valid files describing what it did.

use crate::backend::cpu::element_outputs::ElementOutput;
use crate::backend::gpu::{Backend, GpuContext, GpuError, GpuSimulation};
use crate::mesh::vtu::{self, Field};
use crate::scenario::Scenario;
use crate::solver::simulation::TimeStepStats;
use crate::solver::{Energies, Model, Simulation, SolverError};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Per-muscle extremes over the run.
#[derive(Clone, Debug, Default, Serialize)]
pub struct MuscleSummary {
    pub elements: usize,
    pub max_von_mises_strain: f64,
    pub max_von_mises_stress_pa: f64,
}

/// Volume of the tongue.
#[derive(Clone, Debug, Default, Serialize)]
pub struct VolumeSummary {
    pub reference_m3: f64,
    pub final_m3: f64,
    /// (final - reference) / reference.
    pub final_change: f64,
    /// Largest |V(t) - V0| / V0 over the frames.
    pub max_abs_change: f64,
}

/// How much of the strain energy the hourglass control held, over the
/// frames: the share sum_e E_hg / sum_e E_strain at each frame, and its
/// largest value. One-point hexahedra are usually trusted while it stays
/// under [`HOURGLASS_SHARE_RULE`].
#[derive(Clone, Debug, Default, Serialize)]
pub struct HourglassSummary {
    pub max_share: f64,
    pub max_share_time_s: f64,
    pub final_share: f64,
}

/// The height of the tongue's mid-sagittal upper outline over one point
/// of the head (a station), at rest and now: see
/// [`crate::mesh::outline`]. Unlike a landmark's displacement, which
/// follows one material point, this says how much higher the surface
/// stands over a fixed place, as a picture or an MRI contour shows it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct OutlineStation {
    /// The station's x in the head frame (fixed in space), m.
    pub x_m: f64,
    /// Height of the upper outline over it at rest, m.
    pub rest_z_m: f64,
    /// Height now (at the end of the run), m; null where the section no
    /// longer reaches the station.
    pub z_m: Option<f64>,
    /// z_m - rest_z_m, m (positive: the surface stands higher).
    pub change_m: Option<f64>,
}

/// The usual limit of the hourglass energy's share of the strain energy
/// for one-point elements (a tenth).
pub const HOURGLASS_SHARE_RULE: f64 = 0.1;

/// The run's summary, written to summary.json.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub scenario: String,
    /// The activation dynamics the curves went through (null: applied as
    /// written).
    pub activation_dynamics: Option<crate::solver::activation_dynamics::ActivationDynamics>,
    /// "completed" or "failed".
    pub status: String,
    pub error: Option<String>,
    pub mesh: String,
    pub nodes: usize,
    pub elements: usize,
    pub backend: String,
    pub threads: usize,
    pub duration_s: f64,
    pub simulated_s: f64,
    pub steps: u64,
    pub time_step: TimeStepStats,
    pub wall_time_s: f64,
    pub steps_per_s: f64,
    pub element_updates_per_s: f64,
    pub max_displacement_m: f64,
    /// Node (file id) with the largest displacement, and when.
    pub max_displacement_node: u64,
    pub max_displacement_time_s: f64,
    pub muscles: BTreeMap<String, MuscleSummary>,
    pub volume: VolumeSummary,
    /// The hourglass springs' share of the strain energy over the frames.
    pub hourglass: HourglassSummary,
    /// Energies at the end: kinetic, strain (with its hourglass part),
    /// contact, gravity potential, damping work.
    pub energies: Energies,
    /// Final displacement of the tongue's landmarks (tip, blade, dorsum, root), m.
    pub landmarks: BTreeMap<String, [f64; 3]>,
    /// The mid-sagittal upper outline at fixed stations under the palate
    /// (see [`outline_stations`]): the dorsum, palatal, blade and front
    /// stations. Empty when the plane y = 0 does not cut the mesh.
    pub outline: BTreeMap<String, OutlineStation>,
    pub frames: Vec<String>,
}

/// What the progress callback is told.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    pub time_s: f64,
    pub duration_s: f64,
    pub steps: u64,
    pub wall_s: f64,
}

/// Runs `scenario` on the CPU backend, writing into `scenario.output.dir`.
pub fn run_scenario(
    scenario: &Scenario,
    progress: &mut dyn FnMut(Progress),
) -> Result<Summary, crate::Error> {
    let clock = std::time::Instant::now();
    let model = Model::new(&scenario.mesh, &scenario.config)?;
    let mut sim = Simulation::new(model)?;
    progress(Progress {
        time_s: 0.0,
        duration_s: scenario.duration_s,
        steps: 0,
        wall_s: clock.elapsed().as_secs_f64(),
    });
    run(scenario, &mut sim, "cpu", progress)
}

/// What [`run`] drives: a single run on one backend. The CPU's
/// [`Simulation`] and the GPU's [`GpuRun`] implement it, so that frames and
/// summaries come out the same whichever backend ran.
pub trait RunDriver {
    /// Why a step or a read-back failed.
    type Error: From<crate::Error> + std::fmt::Display;
    /// The model being run.
    fn model(&self) -> &Model;
    /// t(n), s (for a failed run: where it stopped).
    fn time(&self) -> f64;
    /// n.
    fn steps(&self) -> u64;
    fn time_step_stats(&self) -> TimeStepStats;
    /// Steps until t = `time` exactly (the last step shortened).
    fn advance_to(&mut self, time: f64) -> Result<(), Self::Error>;
    /// Displacements u(n), m.
    fn displacements(&mut self) -> Result<&[[f64; 3]], Self::Error>;
    /// Element output fields at the current state.
    fn element_outputs(&mut self, out: &mut Vec<ElementOutput>) -> Result<(), Self::Error>;
    /// Energies at the current state.
    fn energies(&mut self) -> Energies;
}

impl RunDriver for Simulation {
    type Error = crate::Error;
    fn model(&self) -> &Model {
        &self.model
    }
    fn time(&self) -> f64 {
        self.state.time
    }
    fn steps(&self) -> u64 {
        self.state.step
    }
    fn time_step_stats(&self) -> TimeStepStats {
        Simulation::time_step_stats(self)
    }
    fn advance_to(&mut self, time: f64) -> Result<(), crate::Error> {
        Ok(Simulation::advance_to(self, time)?)
    }
    fn displacements(&mut self) -> Result<&[[f64; 3]], crate::Error> {
        Ok(&self.state.u)
    }
    fn element_outputs(&mut self, out: &mut Vec<ElementOutput>) -> Result<(), crate::Error> {
        Simulation::element_outputs(self, out);
        Ok(())
    }
    fn energies(&mut self) -> Energies {
        Simulation::energies(self)
    }
}

/// Why a run on a chosen backend failed: the run's own errors, or the GPU's.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Glossa(#[from] crate::Error),
    #[error(transparent)]
    Gpu(#[from] GpuError),
}

impl From<SolverError> for RunError {
    fn from(e: SolverError) -> RunError {
        RunError::Glossa(e.into())
    }
}

/// A single run on the GPU backend ([`GpuSimulation`], a batch of one),
/// with the last displacements read back.
pub struct GpuRun {
    sim: GpuSimulation,
    u: Vec<[f64; 3]>,
    /// The time `u` was read at (NaN: not yet).
    u_time: f64,
    /// Where the run stopped, when it failed.
    failed_at: Option<(f64, u64)>,
}

impl GpuRun {
    /// The model with its own activations on `ctx`; refuses a model the
    /// WGSL passes do not cover with [`GpuError::Unsupported`].
    pub fn new(ctx: &GpuContext, model: &Model) -> Result<GpuRun, GpuError> {
        let sim = GpuSimulation::single(ctx, model)?;
        Ok(GpuRun {
            u: vec![[0.0; 3]; model.n_nodes],
            u_time: f64::NAN,
            sim,
            failed_at: None,
        })
    }

    pub fn simulation(&self) -> &GpuSimulation {
        &self.sim
    }
}

/// A copy of a solver error (the GPU keeps its own).
fn copy_solver_error(e: &SolverError) -> SolverError {
    match e {
        SolverError::ElementInverted {
            element,
            time_s,
            step,
            jacobian,
            dt_s,
        } => SolverError::ElementInverted {
            element: *element,
            time_s: *time_s,
            step: *step,
            jacobian: *jacobian,
            dt_s: *dt_s,
        },
        SolverError::Diverged { node, time_s, step } => SolverError::Diverged {
            node: *node,
            time_s: *time_s,
            step: *step,
        },
        other => SolverError::Config(other.to_string()),
    }
}

impl RunDriver for GpuRun {
    type Error = RunError;
    fn model(&self) -> &Model {
        self.sim.model()
    }
    fn time(&self) -> f64 {
        self.failed_at.map_or(self.sim.time(), |(t, _)| t)
    }
    fn steps(&self) -> u64 {
        self.failed_at.map_or(self.sim.step_count(), |(_, n)| n)
    }
    fn time_step_stats(&self) -> TimeStepStats {
        self.sim.time_step_stats()
    }
    fn advance_to(&mut self, time: f64) -> Result<(), RunError> {
        self.sim.advance_to(time)?;
        if let Some(e) = self.sim.pattern_error(0) {
            let e = copy_solver_error(e);
            if let SolverError::ElementInverted { time_s, step, .. }
            | SolverError::Diverged { time_s, step, .. } = e
            {
                self.failed_at = Some((time_s, step));
            }
            return Err(e.into());
        }
        Ok(())
    }
    fn displacements(&mut self) -> Result<&[[f64; 3]], RunError> {
        if self.u_time.to_bits() != self.sim.time().to_bits() {
            self.u = self.sim.displacements_of(0)?;
            self.u_time = self.sim.time();
        }
        Ok(&self.u)
    }
    fn element_outputs(&mut self, out: &mut Vec<ElementOutput>) -> Result<(), RunError> {
        *out = self.sim.element_outputs()?.swap_remove(0);
        Ok(())
    }
    /// Kinetic, strain, contact and gravity energies from the GPU's state,
    /// evaluated by the CPU's [`Simulation::energies`]; the GPU does not
    /// tally the damping work, so `damping_work_j` is NaN (null in JSON).
    fn energies(&mut self) -> Energies {
        let state = self
            .displacements()
            .map(|u| u.to_vec())
            .and_then(|u| Ok((u, self.sim.velocities_of(0)?)));
        let Ok((u, v)) = state else {
            return Energies {
                damping_work_j: f64::NAN,
                ..Default::default()
            };
        };
        match Simulation::new(self.sim.model().clone()) {
            Ok(mut cpu) => {
                cpu.state.u = u;
                cpu.state.v = v;
                cpu.state.time = self.sim.time();
                cpu.state.step = self.sim.step_count();
                cpu.state.dt_previous = self.sim.time_step();
                Energies {
                    damping_work_j: f64::NAN,
                    ..cpu.energies()
                }
            }
            Err(_) => Energies {
                damping_work_j: f64::NAN,
                ..Default::default()
            },
        }
    }
}

/// Runs `scenario` on `backend` (see [`crate::backend::gpu::select_backend`]).
/// On the GPU, a model the WGSL passes do not cover is refused with
/// [`GpuError::Unsupported`] before anything is written; the caller may
/// then run it on the CPU. The summary's `backend` says which ran: `cpu`,
/// or `gpu: <adapter> (<type>, <API>)`.
pub fn run_scenario_on(
    scenario: &Scenario,
    backend: &Backend,
    progress: &mut dyn FnMut(Progress),
) -> Result<Summary, RunError> {
    match backend {
        Backend::Cpu => Ok(run_scenario(scenario, progress)?),
        Backend::Gpu(ctx) => {
            let clock = std::time::Instant::now();
            let model = Model::new(&scenario.mesh, &scenario.config)?;
            let mut sim = GpuRun::new(ctx, &model)?;
            progress(Progress {
                time_s: 0.0,
                duration_s: scenario.duration_s,
                steps: 0,
                wall_s: clock.elapsed().as_secs_f64(),
            });
            run(scenario, &mut sim, &backend.describe(), progress)
        }
    }
}

/// Drives a built simulation through the scenario's duration and outputs.
pub fn run<D: RunDriver + ?Sized>(
    scenario: &Scenario,
    sim: &mut D,
    backend: &str,
    progress: &mut dyn FnMut(Progress),
) -> Result<Summary, D::Error> {
    let dir = &scenario.output.dir;
    let frames_dir = dir.join("frames");
    let mkdir = |p: &Path| std::fs::create_dir_all(p).map_err(crate::error::io_error(p));
    mkdir(dir)?;
    if scenario.output.frames {
        mkdir(&frames_dir)?;
        // This run's frames replace an earlier run's: none of those may stay
        // among them (frame_0000.vtu on is rewritten as the run goes).
        remove_stale_frames(&frames_dir, "vtu", 0).map_err(crate::error::io_error(&frames_dir))?;
    }
    let mesh = &scenario.mesh;
    let reference_volume = mesh.volume();
    let landmarks = landmark_nodes(mesh);
    let outline = OutlineProbe::new(mesh);
    let mut summary = Summary {
        scenario: scenario.name.clone(),
        activation_dynamics: scenario.activation_dynamics,
        status: "running".into(),
        error: None,
        mesh: mesh.source.clone(),
        nodes: mesh.nodes.len(),
        elements: mesh.elements.len(),
        backend: backend.into(),
        threads: rayon::current_num_threads(),
        duration_s: scenario.duration_s,
        simulated_s: 0.0,
        steps: 0,
        time_step: sim.time_step_stats(),
        wall_time_s: 0.0,
        steps_per_s: 0.0,
        element_updates_per_s: 0.0,
        max_displacement_m: 0.0,
        max_displacement_node: 0,
        max_displacement_time_s: 0.0,
        muscles: mesh
            .muscles
            .iter()
            .map(|m| {
                (
                    m.name.to_string(),
                    MuscleSummary {
                        elements: m.elements.len(),
                        ..Default::default()
                    },
                )
            })
            .collect(),
        volume: VolumeSummary {
            reference_m3: reference_volume,
            final_m3: reference_volume,
            ..Default::default()
        },
        hourglass: HourglassSummary::default(),
        energies: Energies::default(),
        landmarks: BTreeMap::new(),
        outline: outline
            .stations
            .iter()
            .map(|(name, x, z)| {
                let station = OutlineStation {
                    x_m: *x,
                    rest_z_m: *z,
                    z_m: Some(*z),
                    change_m: Some(0.0),
                };
                (name.clone(), station)
            })
            .collect(),
        frames: vec![],
    };
    let start = std::time::Instant::now();
    let mut pvd: Vec<(f64, String)> = Vec::new();
    let mut outputs: Vec<ElementOutput> = Vec::new();
    let interval = scenario.output.frame_interval_s;
    let n_frames = (scenario.duration_s / interval - 1e-9).ceil().max(1.0) as usize;
    let report_every = (scenario.duration_s / 200.0).max(1e-6);
    let node_ids = sim.model().node_ids.clone();
    let muscle_sets = sim.model().muscle_sets.clone();
    let reference = sim.model().reference_positions.clone();
    let mut record = |sim: &mut D,
                      summary: &mut Summary,
                      pvd: &mut Vec<(f64, String)>,
                      index: usize|
     -> Result<(), D::Error> {
        sim.element_outputs(&mut outputs)?;
        let time = sim.time();
        let u = sim.displacements()?;
        observe(
            u,
            time,
            &outputs,
            summary,
            reference_volume,
            &landmarks,
            &node_ids,
            &muscle_sets,
        );
        for ((name, _, rest), z) in outline.stations.iter().zip(outline.heights(&reference, u)) {
            if let Some(s) = summary.outline.get_mut(name) {
                s.z_m = z;
                s.change_m = z.map(|z| z - rest);
            }
        }
        if scenario.output.frames {
            let name = format!("frame_{index:04}.vtu");
            let path = frames_dir.join(&name);
            write_frame_of(&path, &scenario.mesh, &reference, u, &outputs)
                .map_err(crate::error::io_error(&path))?;
            pvd.push((time, format!("frames/{name}")));
            let pvd_path = dir.join("result.pvd");
            vtu::write_pvd(&pvd_path, pvd).map_err(crate::error::io_error(&pvd_path))?;
            summary.frames.push(format!("frames/{name}"));
        }
        Ok(())
    };
    record(sim, &mut summary, &mut pvd, 0)?;
    let mut failure = None;
    'frames: for k in 1..=n_frames {
        let target = (k as f64 * interval).min(scenario.duration_s);
        while sim.time() < target - 1e-12 {
            let next = (sim.time() + report_every).min(target);
            if let Err(e) = sim.advance_to(next) {
                failure = Some(e);
                break 'frames;
            }
            progress(Progress {
                time_s: sim.time(),
                duration_s: scenario.duration_s,
                steps: sim.steps(),
                wall_s: start.elapsed().as_secs_f64(),
            });
        }
        record(sim, &mut summary, &mut pvd, k)?;
    }
    let wall = start.elapsed().as_secs_f64();
    summary.simulated_s = sim.time();
    summary.steps = sim.steps();
    summary.time_step = sim.time_step_stats();
    summary.wall_time_s = wall;
    summary.steps_per_s = sim.steps() as f64 / wall.max(1e-9);
    summary.element_updates_per_s = summary.steps_per_s * mesh.elements.len() as f64;
    summary.energies = sim.energies();
    match &failure {
        None => summary.status = "completed".into(),
        Some(e) => {
            summary.status = "failed".into();
            summary.error = Some(e.to_string());
        }
    }
    write_summary(&dir.join("summary.json"), &summary)?;
    match failure {
        None => Ok(summary),
        Some(e) => Err(e),
    }
}

/// Writes summary.json atomically.
pub fn write_summary(path: &Path, summary: &Summary) -> Result<(), crate::Error> {
    let text = serde_json::to_string_pretty(summary).expect("a summary always serialises");
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, text).map_err(crate::error::io_error(&tmp))?;
    std::fs::rename(&tmp, path).map_err(crate::error::io_error(path))?;
    Ok(())
}

fn landmark_nodes(mesh: &crate::mesh::Mesh) -> Vec<(String, usize)> {
    let l = crate::mesh::tongue::landmarks(mesh);
    vec![
        ("tip".into(), l.tip),
        ("blade".into(), l.blade),
        ("dorsum".into(), l.dorsum),
        ("root".into(), l.root),
    ]
}

/// The stations of [`Summary::outline`], from the tongue's landmarks at
/// rest: `dorsum` (over the top of the dorsum), `palatal` (half way from
/// there to the blade: the middle of the palatal region), `blade` and
/// `front` (half way from the blade to the tip). Each with its x and the
/// upper outline's height there at rest, m.
pub fn outline_stations(mesh: &crate::mesh::Mesh) -> Vec<(String, f64, f64)> {
    let l = crate::mesh::tongue::landmarks(mesh);
    let x = |n: usize| mesh.nodes[n][0];
    let rest = crate::mesh::outline::SagittalOutline::of_mesh(mesh, &mesh.nodes, 0.0);
    let at = [
        x(l.dorsum),
        0.5 * (x(l.dorsum) + x(l.blade)),
        x(l.blade),
        0.5 * (x(l.blade) + x(l.tip)),
    ];
    OUTLINE_STATIONS
        .into_iter()
        .zip(at)
        .filter_map(|(name, x)| rest.upper(x).map(|z| (name.to_string(), x, z)))
        .collect()
}

/// The names of the outline stations, from the back: the order of
/// [`outline_stations`], of the run's printed line and of the sweep CSV.
pub const OUTLINE_STATIONS: [&str; 4] = ["dorsum", "palatal", "blade", "front"];

/// What it takes to read the outline at the stations of
/// [`outline_stations`] from a displacement field: the mesh's boundary
/// quadrilaterals and the stations.
#[derive(Clone, Debug)]
pub struct OutlineProbe {
    surface: Vec<[u32; 4]>,
    /// (name, x, rest height), m.
    pub stations: Vec<(String, f64, f64)>,
}

impl OutlineProbe {
    pub fn new(mesh: &crate::mesh::Mesh) -> OutlineProbe {
        OutlineProbe {
            surface: crate::mesh::boundary_faces(&mesh.elements, None)
                .into_iter()
                .map(|(_, f)| f)
                .collect(),
            stations: outline_stations(mesh),
        }
    }

    /// The upper outline's height (m) over each station for the shape
    /// `reference` + `u`, in the order of [`OutlineProbe::stations`]; None
    /// where the section no longer reaches a station.
    pub fn heights(&self, reference: &[[f64; 3]], u: &[[f64; 3]]) -> Vec<Option<f64>> {
        if self.stations.is_empty() {
            return Vec::new();
        }
        let x: Vec<[f64; 3]> = reference
            .iter()
            .zip(u)
            .map(|(p, d)| [p[0] + d[0], p[1] + d[1], p[2] + d[2]])
            .collect();
        let now = crate::mesh::outline::SagittalOutline::new(&self.surface, &x, 0.0);
        self.stations.iter().map(|s| now.upper(s.1)).collect()
    }
}

/// Updates the running extremes from the current state (displacements
/// `u` at time `time`), with the model's node ids and muscle sets.
#[allow(clippy::too_many_arguments)]
fn observe(
    u: &[[f64; 3]],
    time: f64,
    outputs: &[ElementOutput],
    summary: &mut Summary,
    reference_volume: f64,
    landmarks: &[(String, usize)],
    node_ids: &[u64],
    muscle_sets: &[(crate::muscle_names::MuscleName, Vec<u32>)],
) {
    for (n, u) in u.iter().enumerate() {
        let d = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
        if d > summary.max_displacement_m {
            summary.max_displacement_m = d;
            summary.max_displacement_node = node_ids[n];
            summary.max_displacement_time_s = time;
        }
    }
    for (name, elements) in muscle_sets {
        let entry = summary.muscles.entry(name.to_string()).or_default();
        for &e in elements {
            let o = &outputs[e as usize];
            entry.max_von_mises_strain = entry.max_von_mises_strain.max(o.von_mises_strain);
            entry.max_von_mises_stress_pa = entry.max_von_mises_stress_pa.max(o.von_mises_stress);
        }
    }
    let volume: f64 = outputs.iter().map(|o| o.current_volume).sum();
    let change = (volume - reference_volume) / reference_volume;
    summary.volume.final_m3 = volume;
    summary.volume.final_change = change;
    summary.volume.max_abs_change = summary.volume.max_abs_change.max(change.abs());
    if let Some(share) = total_hourglass_share(outputs) {
        summary.hourglass.final_share = share;
        if share > summary.hourglass.max_share {
            summary.hourglass.max_share = share;
            summary.hourglass.max_share_time_s = time;
        }
    }
    for (name, n) in landmarks {
        summary.landmarks.insert(name.clone(), u[*n]);
    }
}

/// Writes one .vtu frame of the current state.
pub fn write_frame(
    path: &Path,
    scenario: &Scenario,
    sim: &Simulation,
    outputs: &[ElementOutput],
) -> std::io::Result<()> {
    write_frame_of(
        path,
        &scenario.mesh,
        &sim.model.reference_positions,
        &sim.state.u,
        outputs,
    )
}

/// Writes one .vtu frame of displacements `u` from the reference positions
/// `reference` (positions X + u).
pub fn write_frame_of(
    path: &Path,
    mesh: &crate::mesh::Mesh,
    reference: &[[f64; 3]],
    u: &[[f64; 3]],
    outputs: &[ElementOutput],
) -> std::io::Result<()> {
    let positions: Vec<[f64; 3]> = reference
        .iter()
        .zip(u)
        .map(|(x, u)| [x[0] + u[0], x[1] + u[1], x[2] + u[2]])
        .collect();
    let displacement: Vec<f64> = u.iter().flatten().copied().collect();
    let take = |f: fn(&ElementOutput) -> f64| outputs.iter().map(f).collect::<Vec<f64>>();
    let strain = take(|o| o.von_mises_strain);
    let stress = take(|o| o.von_mises_stress);
    let stretch = take(|o| o.fibre_stretch);
    let activation = take(|o| o.activation);
    let hourglass = take(hourglass_share);
    vtu::write_frame(
        path,
        mesh,
        &positions,
        &[Field {
            name: "displacement",
            components: 3,
            values: &displacement,
        }],
        &[
            Field {
                name: "von_mises_strain",
                components: 1,
                values: &strain,
            },
            Field {
                name: "von_mises_stress",
                components: 1,
                values: &stress,
            },
            Field {
                name: "fibre_stretch",
                components: 1,
                values: &stretch,
            },
            Field {
                name: "activation",
                components: 1,
                values: &activation,
            },
            Field {
                name: "hourglass_share",
                components: 1,
                values: &hourglass,
            },
        ],
    )
}

/// The share of the strain energy of all `outputs` held by their hourglass
/// springs, sum_e E_hg / sum_e E_strain; None when they store no energy.
pub fn total_hourglass_share(outputs: &[ElementOutput]) -> Option<f64> {
    let strain: f64 = outputs.iter().map(|o| o.strain_energy).sum();
    (strain > 0.0).then(|| outputs.iter().map(|o| o.hourglass_energy).sum::<f64>() / strain)
}

/// The share of an element's strain energy held by its hourglass springs,
/// in [0, 1]; 0 for an element that stores no energy.
pub fn hourglass_share(o: &ElementOutput) -> f64 {
    if o.strain_energy > 0.0 {
        o.hourglass_energy / o.strain_energy
    } else {
        0.0
    }
}

/// Removes the files `frame_NNNN.EXT` (four or more digits) of `dir` whose
/// index is `from` or more: the frames an earlier, longer run left in the
/// same folder, which would otherwise sit among the new ones. Other files
/// are left alone. Returns how many were removed.
pub fn remove_stale_frames(dir: &Path, ext: &str, from: usize) -> std::io::Result<usize> {
    let entries = match std::fs::read_dir(dir) {
        Ok(entries) => entries,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(0),
        Err(e) => return Err(e),
    };
    let suffix = format!(".{ext}");
    let mut removed = 0;
    for entry in entries {
        let entry = entry?;
        let name = entry.file_name();
        let Some(index) = name
            .to_str()
            .and_then(|n| n.strip_prefix("frame_"))
            .and_then(|n| n.strip_suffix(suffix.as_str()))
            .filter(|d| d.len() >= 4 && d.bytes().all(|b| b.is_ascii_digit()))
            .and_then(|d| d.parse::<usize>().ok())
        else {
            continue;
        };
        if index >= from && entry.file_type()?.is_file() {
            std::fs::remove_file(entry.path())?;
            removed += 1;
        }
    }
    Ok(removed)
}

/// The default output folder for a quick run: `out/<name>`.
pub fn default_dir(name: &str) -> PathBuf {
    PathBuf::from("out").join(name)
}
