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
use crate::mesh::vtu::{self, Field};
use crate::scenario::Scenario;
use crate::solver::simulation::TimeStepStats;
use crate::solver::{Energies, Model, Simulation};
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

/// The run's summary, written to summary.json.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub scenario: String,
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
    /// Energies at the end: kinetic, strain, contact, gravity potential, damping work.
    pub energies: Energies,
    /// Final displacement of the tongue's landmarks (tip, blade, dorsum, root), m.
    pub landmarks: BTreeMap<String, [f64; 3]>,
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

/// Drives a built simulation through the scenario's duration and outputs.
pub fn run(
    scenario: &Scenario,
    sim: &mut Simulation,
    backend: &str,
    progress: &mut dyn FnMut(Progress),
) -> Result<Summary, crate::Error> {
    let dir = &scenario.output.dir;
    let frames_dir = dir.join("frames");
    let mkdir = |p: &Path| std::fs::create_dir_all(p).map_err(crate::error::io_error(p));
    mkdir(dir)?;
    if scenario.output.frames {
        mkdir(&frames_dir)?;
    }
    let mesh = &scenario.mesh;
    let reference_volume = mesh.volume();
    let landmarks = landmark_nodes(mesh);
    let mut summary = Summary {
        scenario: scenario.name.clone(),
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
        energies: Energies::default(),
        landmarks: BTreeMap::new(),
        frames: vec![],
    };
    let start = std::time::Instant::now();
    let mut pvd: Vec<(f64, String)> = Vec::new();
    let mut outputs: Vec<ElementOutput> = Vec::new();
    let interval = scenario.output.frame_interval_s;
    let n_frames = (scenario.duration_s / interval - 1e-9).ceil().max(1.0) as usize;
    let report_every = (scenario.duration_s / 200.0).max(1e-6);
    let mut record = |sim: &Simulation,
                      summary: &mut Summary,
                      pvd: &mut Vec<(f64, String)>,
                      index: usize|
     -> Result<(), crate::Error> {
        sim.element_outputs(&mut outputs);
        observe(sim, &outputs, summary, reference_volume, &landmarks);
        if scenario.output.frames {
            let name = format!("frame_{index:04}.vtu");
            let path = frames_dir.join(&name);
            write_frame(&path, scenario, sim, &outputs).map_err(crate::error::io_error(&path))?;
            pvd.push((sim.state.time, format!("frames/{name}")));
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
        while sim.state.time < target - 1e-12 {
            let next = (sim.state.time + report_every).min(target);
            if let Err(e) = sim.advance_to(next) {
                failure = Some(e);
                break 'frames;
            }
            progress(Progress {
                time_s: sim.state.time,
                duration_s: scenario.duration_s,
                steps: sim.state.step,
                wall_s: start.elapsed().as_secs_f64(),
            });
        }
        record(sim, &mut summary, &mut pvd, k)?;
    }
    let wall = start.elapsed().as_secs_f64();
    summary.simulated_s = sim.state.time;
    summary.steps = sim.state.step;
    summary.time_step = sim.time_step_stats();
    summary.wall_time_s = wall;
    summary.steps_per_s = sim.state.step as f64 / wall.max(1e-9);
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
        Some(e) => Err(e.into()),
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

/// Updates the running extremes from the current state.
fn observe(
    sim: &Simulation,
    outputs: &[ElementOutput],
    summary: &mut Summary,
    reference_volume: f64,
    landmarks: &[(String, usize)],
) {
    for (n, u) in sim.state.u.iter().enumerate() {
        let d = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
        if d > summary.max_displacement_m {
            summary.max_displacement_m = d;
            summary.max_displacement_node = sim.model.node_ids[n];
            summary.max_displacement_time_s = sim.state.time;
        }
    }
    for (name, elements) in &sim.model.muscle_sets {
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
    for (name, n) in landmarks {
        summary.landmarks.insert(name.clone(), sim.state.u[*n]);
    }
}

/// Writes one .vtu frame of the current state.
pub fn write_frame(
    path: &Path,
    scenario: &Scenario,
    sim: &Simulation,
    outputs: &[ElementOutput],
) -> std::io::Result<()> {
    let positions = sim.positions();
    let displacement: Vec<f64> = sim.state.u.iter().flatten().copied().collect();
    let take = |f: fn(&ElementOutput) -> f64| outputs.iter().map(f).collect::<Vec<f64>>();
    let strain = take(|o| o.von_mises_strain);
    let stress = take(|o| o.von_mises_stress);
    let stretch = take(|o| o.fibre_stretch);
    let activation = take(|o| o.activation);
    vtu::write_frame(
        path,
        &scenario.mesh,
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
        ],
    )
}

/// The default output folder for a quick run: `out/<name>`.
pub fn default_dir(name: &str) -> PathBuf {
    PathBuf::from("out").join(name)
}
