//! A scenario run to its outputs: `.vtu` frames with a `.pvd` time series
//! and `summary.json` ([`crate::output`]), the run driven by
//! [`super::drive_until`].
//!
//! The folder is always in a state a reader can trust: the earlier run's
//! complete set, or this run's, its summary saying how far it got. In order:
//!
//! 1. everything the run needs of the folder is checked (it can be made and
//!    written to, nothing stands in the way of its files) before any file
//!    of an earlier run is touched: a run that cannot start leaves the
//!    earlier one as it was;
//! 2. summary.json says `running`: from here the folder is this run's;
//! 3. the earlier run's result.pvd (emptied) and frames go, with the
//!    temporary files of a run that was killed while writing;
//! 4. at each frame: the frame, result.pvd, then summary.json (still
//!    `running`, with what the run has reached);
//! 5. at the end summary.json says `completed`, `failed` (with the error)
//!    or `interrupted` (a stop asked for by SIGINT or SIGTERM, see
//!    [`super::StopRequest`]).
//!
//! Every file is written atomically (a temporary file renamed), so a run
//! killed outright (SIGKILL) leaves its last `running` summary, and every
//! frame that result.pvd lists exists.

use super::{
    checkpoints, drive_until, signal_name, Backend, Ended, Progress, Run, RunError, StopRequest,
};
use crate::backend::cpu::passes::element_outputs::ElementOutput;
use crate::error::io_error;
use crate::mesh::vtu;
use crate::model::Model;
use crate::output::{
    remove_leftover_temporaries, remove_stale_frames, write_frame_of, write_summary, Summary,
    SummaryTracker,
};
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
    run_scenario_until(scenario, backend, &StopRequest::new(0), progress)
}

/// [`run_scenario`], stopping between steps once `stop` asks it to (the
/// run then ends [`RunError::Interrupted`], its summary `interrupted`).
pub fn run_scenario_until(
    scenario: &Scenario,
    backend: &Backend,
    stop: &StopRequest,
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
        // The threads have their own field; the lanes say which element
        // pass ran.
        Backend::Cpu => format!("cpu ({} lanes)", crate::simd::Isa::detect().name()),
        gpu => gpu.describe(),
    };
    run_to_outputs_until(scenario, &mut run, &label, stop, progress)
}

/// Drives a started run through the scenario's duration, writing its
/// frames and summary.
pub fn run_to_outputs(
    scenario: &Scenario,
    run: &mut Run,
    backend: &str,
    progress: &mut dyn FnMut(Progress),
) -> Result<Summary, RunError> {
    run_to_outputs_until(scenario, run, backend, &StopRequest::new(0), progress)
}

/// [`run_to_outputs`], stopping between steps once `stop` asks it to.
pub fn run_to_outputs_until(
    scenario: &Scenario,
    run: &mut Run,
    backend: &str,
    stop: &StopRequest,
    progress: &mut dyn FnMut(Progress),
) -> Result<Summary, RunError> {
    let dir = &scenario.output.dir;
    let frames_dir = dir.join("frames");
    let summary_path = dir.join("summary.json");
    let pvd_path = dir.join("result.pvd");
    // 1. Nothing of an earlier run is touched until this run can write.
    prepare_folder(
        dir,
        &frames_dir,
        scenario.output.frames,
        &[&summary_path, &pvd_path],
    )?;
    if let Some(signal) = super::stop_requested(stop) {
        return Err(RunError::Interrupted {
            signal,
            time_s: run.time(),
        });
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
    let report_every = (scenario.duration_s / 200.0).max(1e-6);
    let checked = if run.peak_every_step() {
        "every step".to_string()
    } else {
        format!("every {report_every} s")
    };
    let start = std::time::Instant::now();
    // 2. The folder is this run's from here.
    checkpoint(&mut tracker, run, &checked, start, mesh.elements.len());
    write_summary(&summary_path, &tracker.summary)?;
    // 3. The earlier run's frames go (none of them may sit among this
    // run's), and what a killed run left half-written.
    let cleared =
        clear_earlier_run(dir, &frames_dir, &pvd_path, scenario.output.frames).and_then(|()| {
            if !scenario.output.frames {
                return Ok(());
            }
            // The obstacles beside the frames, for the renderer.
            let obstacles = dir.join(crate::mesh::obstacle::RUN_OBSTACLES_DIR);
            crate::mesh::obstacle::write_obstacles(&obstacles, &scenario.config.obstacles)
                .map_err(io_error(&obstacles))
                .map_err(RunError::from)
        });
    let mut pvd: Vec<(f64, String)> = Vec::new();
    let mut outputs: Vec<ElementOutput> = Vec::new();
    let reference = run.model().reference_positions.clone();
    let times = checkpoints(scenario.duration_s, scenario.output.frame_interval_s);
    // 4. The time loop, a frame and the summary at each checkpoint.
    let ended = cleared.and_then(|()| {
        drive_until(
            run,
            &times,
            report_every,
            stop,
            progress,
            &mut |index, run| {
                run.element_outputs(&mut outputs)?;
                let time = run.time();
                let u = run.displacements()?;
                tracker.observe(u, time, &outputs);
                if scenario.output.frames {
                    let name = format!("frame_{index:04}.vtu");
                    let path = frames_dir.join(&name);
                    write_frame_of(&path, mesh, &reference, u, &outputs)
                        .map_err(io_error(&path))?;
                    pvd.push((time, format!("frames/{name}")));
                    vtu::write_pvd(&pvd_path, &pvd).map_err(io_error(&pvd_path))?;
                    tracker.summary.frames.push(format!("frames/{name}"));
                }
                checkpoint(&mut tracker, run, &checked, start, mesh.elements.len());
                write_summary(&summary_path, &tracker.summary)?;
                Ok(())
            },
        )
    });
    // 5. How it ended.
    checkpoint(&mut tracker, run, &checked, start, mesh.elements.len());
    let summary = &mut tracker.summary;
    let error = match ended {
        Ok(Ended::Completed) => {
            summary.status = "completed".into();
            None
        }
        Ok(Ended::Stopped(e)) => {
            summary.status = "interrupted".into();
            if let RunError::Interrupted { signal, time_s } = &e {
                summary.error = Some(format!(
                    "stopped by {} at t = {time_s} s",
                    signal_name(*signal)
                ));
            }
            Some(e)
        }
        Ok(Ended::Failed(e)) | Err(e) => {
            summary.status = "failed".into();
            summary.error = Some(e.to_string());
            Some(e)
        }
    };
    write_summary(&summary_path, summary)?;
    match error {
        None => Ok(tracker.summary),
        Some(e) => Err(e),
    }
}

/// Makes the run's folders and checks that they take new files, and that
/// no folder stands where one of `files` goes: what would otherwise fail
/// only after an earlier run's files had been replaced.
fn prepare_folder(
    dir: &Path,
    frames_dir: &Path,
    frames: bool,
    files: &[&Path],
) -> Result<(), RunError> {
    let mkdir = |p: &Path| std::fs::create_dir_all(p).map_err(io_error(p));
    mkdir(dir)?;
    let mut writable = vec![dir];
    if frames {
        mkdir(frames_dir)?;
        writable.push(frames_dir);
    }
    for d in writable {
        // The folder is named in the error: the probe is ours, not the user's.
        let probe = d.join(format!(".write-probe.{}.tmp", std::process::id()));
        std::fs::File::create(&probe).map_err(io_error(d))?;
        std::fs::remove_file(&probe).map_err(io_error(d))?;
    }
    for &f in files {
        if std::fs::symlink_metadata(f).is_ok_and(|m| m.is_dir()) {
            return Err(io_error(f)(std::io::Error::new(
                std::io::ErrorKind::IsADirectory,
                "a folder is in the way of this file",
            ))
            .into());
        }
    }
    Ok(())
}

/// Empties result.pvd (removes it when the run writes no frames), then
/// removes the earlier run's frames and the temporary files a killed run
/// left, in that order: result.pvd never lists a missing frame.
fn clear_earlier_run(
    dir: &Path,
    frames_dir: &Path,
    pvd_path: &Path,
    frames: bool,
) -> Result<(), RunError> {
    if frames {
        vtu::write_pvd(pvd_path, &[]).map_err(io_error(pvd_path))?;
    } else {
        match std::fs::remove_file(pvd_path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(io_error(pvd_path)(e).into())
            }
            _ => {}
        }
    }
    remove_stale_frames(frames_dir, "vtu", 0).map_err(io_error(frames_dir))?;
    for d in [dir, frames_dir] {
        remove_leftover_temporaries(d).map_err(io_error(d))?;
    }
    Ok(())
}

/// What the summary says of the run as it stands: its time, steps, time
/// step, speed, energies and largest displacement.
fn checkpoint(
    tracker: &mut SummaryTracker,
    run: &mut Run,
    checked: &str,
    start: std::time::Instant,
    elements: usize,
) {
    tracker.peak(run.displacement_peak(), checked);
    tracker.muscle_peaks(&run.muscle_peaks(), checked);
    let wall = start.elapsed().as_secs_f64();
    let summary = &mut tracker.summary;
    summary.simulated_s = run.time();
    summary.steps = run.steps();
    summary.time_step = run.time_step_stats();
    summary.wall_time_s = wall;
    summary.steps_per_s = run.steps() as f64 / wall.max(1e-9);
    summary.element_updates_per_s = summary.steps_per_s * elements as f64;
    summary.energies = run.energies();
}
