//! A scenario run to its outputs: `.vtu` frames with a `.pvd` time series
//! and `summary.json` ([`crate::output`]), the run driven by [`super::drive`].
//!
//! Every file is written atomically, and the .pvd and summary are rewritten
//! as the run goes, so a run that stops (by an error or an interrupt)
//! leaves valid files describing what it did.

use super::{checkpoints, drive, Backend, Progress, Run, RunError};
use crate::backend::cpu::passes::element_outputs::ElementOutput;
use crate::error::io_error;
use crate::mesh::vtu;
use crate::model::Model;
use crate::output::{remove_stale_frames, write_frame_of, write_summary, Summary, SummaryTracker};
use crate::scenario::Scenario;
use std::path::Path;

/// Runs `scenario` on `backend` (see [`super::select_backend`]), writing
/// into `scenario.output.dir`. The summary's `backend` says which ran:
/// `cpu`, or `gpu: <adapter> (<type>, <API>)`.
pub fn run_scenario(
    scenario: &Scenario,
    backend: &Backend,
    progress: &mut dyn FnMut(Progress),
) -> Result<Summary, RunError> {
    let clock = std::time::Instant::now();
    let model = Model::new(&scenario.mesh, &scenario.config)?;
    let what = scenario.name.as_str();
    super::budget::Estimate::of(&model, scenario.duration_s)
        .check(what, scenario.limits)
        .map_err(crate::Error::from)?;
    if scenario.output.frames {
        let frames = checkpoints(scenario.duration_s, scenario.output.frame_interval_s).len();
        super::budget::check_frames(what, &scenario.mesh, frames, scenario.limits)
            .map_err(crate::Error::from)?;
    }
    let mut run = Run::start(model, backend)?;
    progress(Progress {
        time_s: 0.0,
        duration_s: scenario.duration_s,
        steps: 0,
        wall_s: clock.elapsed().as_secs_f64(),
    });
    let label = match backend {
        Backend::Cpu => "cpu".to_string(),
        gpu => gpu.describe(),
    };
    run_to_outputs(scenario, &mut run, &label, progress)
}

/// Drives a started run through the scenario's duration, writing its
/// frames and summary.
pub fn run_to_outputs(
    scenario: &Scenario,
    run: &mut Run,
    backend: &str,
    progress: &mut dyn FnMut(Progress),
) -> Result<Summary, RunError> {
    let dir = &scenario.output.dir;
    let frames_dir = dir.join("frames");
    let mkdir = |p: &Path| std::fs::create_dir_all(p).map_err(io_error(p));
    mkdir(dir)?;
    if scenario.output.frames {
        mkdir(&frames_dir)?;
        // This run's frames replace an earlier run's: none of those may stay
        // among them (frame_0000.vtu on is rewritten as the run goes).
        remove_stale_frames(&frames_dir, "vtu", 0).map_err(io_error(&frames_dir))?;
        // The obstacles beside the frames, for the renderer.
        let obstacles = dir.join(crate::mesh::obstacle::RUN_OBSTACLES_DIR);
        crate::mesh::obstacle::write_obstacles(&obstacles, &scenario.config.obstacles)
            .map_err(io_error(&obstacles))?;
    }
    let mesh = &scenario.mesh;
    let mut tracker = SummaryTracker::new(
        &scenario.name,
        mesh,
        run.model(),
        scenario.duration_s,
        backend,
        scenario.activation_dynamics,
        run.time_step_stats(),
    );
    let start = std::time::Instant::now();
    let mut pvd: Vec<(f64, String)> = Vec::new();
    let mut outputs: Vec<ElementOutput> = Vec::new();
    let reference = run.model().reference_positions.clone();
    let times = checkpoints(scenario.duration_s, scenario.output.frame_interval_s);
    let report_every = (scenario.duration_s / 200.0).max(1e-6);
    let failure = drive(run, &times, report_every, progress, &mut |index, run| {
        run.element_outputs(&mut outputs)?;
        let time = run.time();
        let u = run.displacements()?;
        tracker.observe(u, time, &outputs);
        if scenario.output.frames {
            let name = format!("frame_{index:04}.vtu");
            let path = frames_dir.join(&name);
            write_frame_of(&path, mesh, &reference, u, &outputs).map_err(io_error(&path))?;
            pvd.push((time, format!("frames/{name}")));
            let pvd_path = dir.join("result.pvd");
            vtu::write_pvd(&pvd_path, &pvd).map_err(io_error(&pvd_path))?;
            tracker.summary.frames.push(format!("frames/{name}"));
        }
        Ok(())
    })?;
    let wall = start.elapsed().as_secs_f64();
    let summary = &mut tracker.summary;
    summary.simulated_s = run.time();
    summary.steps = run.steps();
    summary.time_step = run.time_step_stats();
    summary.wall_time_s = wall;
    summary.steps_per_s = run.steps() as f64 / wall.max(1e-9);
    summary.element_updates_per_s = summary.steps_per_s * mesh.elements.len() as f64;
    summary.energies = run.energies();
    match &failure {
        None => summary.status = "completed".into(),
        Some(e) => {
            summary.status = "failed".into();
            summary.error = Some(e.to_string());
        }
    }
    write_summary(&dir.join("summary.json"), summary)?;
    match failure {
        None => Ok(tracker.summary),
        Some(e) => Err(e),
    }
}
