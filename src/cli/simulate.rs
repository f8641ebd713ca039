//! `glossa simulate`: a scenario file, or one muscle on the default tongue.

use anyhow::Context;
use glossa::backend::gpu::GpuOptions;
use glossa::output;
use glossa::run::{self, BackendChoice, Progress};
use glossa::scenario::Scenario;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// A scenario file (TOML). Without it, the quick form below is used.
    pub scenario: Option<PathBuf>,
    /// Quick form: the muscle to activate (GGA GGM GGP STY HG VERT TRANS SL IL GH MH, or e.g. STY_L).
    #[arg(long, default_value = "GGP")]
    pub muscle: String,
    /// Quick form: its constant activation, 0 to 1.
    #[arg(long, default_value_t = 0.1)]
    pub activation: f64,
    /// Quick form: take --activation as a neural excitation, which the
    /// muscle's activation follows by first-order dynamics (tau_act 15 ms,
    /// tau_deact 50 ms, Zajac 1989). A scenario file says it with an
    /// [activation_dynamics] table.
    #[arg(long)]
    pub dynamics: bool,
    /// Quick form: simulated time, s.
    #[arg(long, default_value_t = 0.5)]
    pub duration: f64,
    /// Quick form: coarse, full (the default tongue), artisynth, or a mesh file.
    #[arg(long, default_value = "full")]
    pub mesh: String,
    /// Output folder (default: the scenario's [output] dir, or out/<muscle>_<activation>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Time between frames, s (overrides the scenario).
    #[arg(long)]
    pub frame_interval: Option<f64>,
    /// Worker threads for the CPU backend (default: all cores; at most 4 per core).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Run even when the run is estimated at more than 10^7 steps, or at
    /// more than 16 GiB of frames (see README, "Limits").
    #[arg(long)]
    pub allow_long: bool,
    /// auto: a hardware GPU when there is one, else the CPU (a software
    /// adapter such as lavapipe only with GLOSSA_ALLOW_SOFTWARE_GPU=1; the
    /// log says why the CPU was taken); gpu: a GPU or an error; cpu: the CPU.
    #[arg(long, default_value = "auto")]
    pub backend: BackendChoice,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Also render every frame to DIR as frame_NNNN.png (sagittal view,
    /// displacement, the activated muscle opaque; one colour scale for the
    /// run). Needs a wgpu adapter (a GPU, or lavapipe/llvmpipe).
    #[arg(long, value_name = "DIR")]
    pub png: Option<std::path::PathBuf>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let stop = super::stop::on_interrupt_stop();
    let clock = std::time::Instant::now();
    let mut scenario = scenario_of(&args)?;
    // The renderer's device first, so that a missing adapter fails before
    // the run rather than after it.
    let gpu = match &args.png {
        Some(_) => Some(glossa::render::Gpu::new()?),
        None => None,
    };
    let renderer = match &gpu {
        Some(gpu) => Some(glossa::render::Renderer::new(gpu, 4)?),
        None => None,
    };
    apply_run_flags(&args, &mut scenario)?;
    eprintln!(
        "glossa: scenario and mesh ready in {:.2} s",
        clock.elapsed().as_secs_f64()
    );
    let backend = run::select_logged(args.backend, &GpuOptions::default(), &mut |note| {
        eprintln!("glossa: {note}")
    })
    .context("--backend gpu: no usable GPU")?;
    eprintln!(
        "glossa: {} on {} ({} hexahedra, {} nodes), {} s, backend {}, output {}",
        scenario.name,
        scenario.mesh.source,
        scenario.mesh.elements.len(),
        scenario.mesh.nodes.len(),
        scenario.duration_s,
        backend.describe(),
        scenario.output.dir.display()
    );
    // The simulated time, in millionths of the run.
    let bar = super::progress_bar(
        args.quiet,
        1_000_000,
        "{bar:40} {percent:>3}% t = {msg} [{elapsed_precise} < {eta_precise}]",
    );
    let mut on_progress = |p: Progress| {
        bar.set_position((1e6 * p.time_s / p.duration_s) as u64);
        bar.set_message(format!(
            "{:.4} s, {} steps, {:.0} steps/s",
            p.time_s,
            p.steps,
            p.steps as f64 / p.wall_s.max(1e-9)
        ));
    };
    let before = Written::now(&scenario.output.dir);
    let result = run::simulate::run_scenario_until(&scenario, &backend, stop, &mut on_progress);
    bar.finish_and_clear();
    let summary = result.with_context(|| before.what_the_run_left())?;
    print_summary(&summary, &scenario);
    if let (Some(dir), Some(renderer)) = (&args.png, &renderer) {
        render_pictures(renderer, &scenario, dir)?;
    }
    Ok(())
}

/// The scenario to run: the file's, or the quick form's one muscle (with
/// first-order activation dynamics under `--dynamics`), written to `--out`
/// where given.
fn scenario_of(args: &Args) -> anyhow::Result<Scenario> {
    let mut scenario = match &args.scenario {
        Some(path) => {
            anyhow::ensure!(
                !args.dynamics,
                "--dynamics is for the quick form: put an [activation_dynamics] table in {}",
                path.display()
            );
            Scenario::from_file(path)?
        }
        None => {
            let mut s =
                Scenario::single_muscle(&args.mesh, &args.muscle, args.activation, args.duration)?;
            if args.dynamics {
                s = s.with_activation_dynamics(Default::default())?;
            }
            s.output.dir = output::default_dir(&s.name);
            s
        }
    };
    if let Some(out) = &args.out {
        scenario.output.dir = out.clone();
    }
    Ok(scenario)
}

/// When a run's summary and .pvd were last written (None: not there),
/// to tell afterwards what a stopped run left.
struct Written {
    dir: PathBuf,
    summary: Option<std::time::SystemTime>,
    pvd: Option<std::time::SystemTime>,
}

impl Written {
    fn modified(dir: &std::path::Path, name: &str) -> Option<std::time::SystemTime> {
        std::fs::metadata(dir.join(name))
            .and_then(|m| m.modified())
            .ok()
    }

    fn now(dir: &std::path::Path) -> Written {
        Written {
            dir: dir.to_path_buf(),
            summary: Written::modified(dir, "summary.json"),
            pvd: Written::modified(dir, "result.pvd"),
        }
    }

    /// What the stopped run left in the folder, by what it (re)wrote there:
    /// a summary saying where it stopped, frames only, or nothing.
    fn what_the_run_left(&self) -> String {
        let rewritten = |name: &str, before: Option<std::time::SystemTime>| {
            Written::modified(&self.dir, name).is_some_and(|t| Some(t) != before)
        };
        let dir = self.dir.display();
        if rewritten("summary.json", self.summary) {
            format!(
                "the run stopped; what it wrote before stays valid in {dir} (summary.json says where it stopped)"
            )
        } else if rewritten("result.pvd", self.pvd) {
            format!(
                "the run stopped; the frames it wrote before stay valid in {dir} (result.pvd lists them; no summary.json)"
            )
        } else {
            format!("the run stopped before writing anything to {dir}")
        }
    }
}

/// `--frame-interval` (s, checked against the frame count) into the
/// scenario, `--allow-long` into its limits, and `--threads` (at most
/// [`glossa::run::budget::THREADS_PER_CORE`] per core) into the thread pool.
fn apply_run_flags(args: &Args, scenario: &mut Scenario) -> anyhow::Result<()> {
    if let Some(dt) = args.frame_interval {
        let shown = glossa::params::short_number(dt);
        anyhow::ensure!(dt > 0.0, "--frame-interval {shown}: must be > 0");
        glossa::scenario::check_frame_count(scenario.duration_s, dt)
            .map_err(|m| anyhow::anyhow!("--frame-interval {shown}: {m}"))?;
        scenario.output.frame_interval_s = dt;
    }
    scenario.limits.allow_long = args.allow_long;
    if let Some(t) = args.threads {
        glossa::run::budget::check_threads(t)?;
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build_global()
            .context("setting the thread count")?;
    }
    Ok(())
}

/// Prints what the run did: its steps and time step, the largest
/// displacement (mm) and the volume change, the hourglass energy's share,
/// the mid-sagittal outline's heights, each active muscle's largest strain
/// and stress, and where the outputs are.
fn print_summary(summary: &output::Summary, scenario: &Scenario) {
    let ts = &summary.time_step;
    println!(
        "done: {} steps in {:.2} s wall ({:.0} steps/s, {:.3e} element updates/s), dt {:.3e} s at the start (set by element {}), min {:.3e} s{}",
        summary.steps,
        summary.wall_time_s,
        summary.steps_per_s,
        summary.element_updates_per_s,
        ts.initial_s,
        ts.critical_element,
        ts.min_s,
        match ts.min_element {
            Some(e) => format!(" (element {e})"),
            None => String::new(),
        }
    );
    if let Some(m) = &summary.mass_scaling {
        println!(
            "mass scaling to dt {:.3e} s (the smallest step was {:.3e} s): {:.3} g added to {} elements, {:.3}% of the model's {:.2} g (density up to {:.2} times the tissue's)",
            m.target_dt_s,
            m.smallest_step_before_s,
            1e3 * m.added_kg,
            m.elements,
            100.0 * m.added_fraction,
            1e3 * m.mass_kg,
            m.largest_scale
        );
        let per_muscle: Vec<String> = m
            .muscles
            .iter()
            .filter(|s| s.added_kg > 0.0)
            .map(|s| {
                format!(
                    "{} {:.3} g ({:.2}%)",
                    s.muscle,
                    1e3 * s.added_kg,
                    100.0 * s.added_fraction
                )
            })
            .collect();
        if !per_muscle.is_empty() {
            println!("  added per muscle: {}", per_muscle.join(", "));
        }
    }
    println!(
        "max displacement {:.2} mm, volume change {:+.3}%",
        1e3 * summary.max_displacement_m,
        100.0 * summary.volume.final_change
    );
    let hg = &summary.hourglass;
    println!(
        "hourglass energy at most {:.1}% of the strain energy (t = {:.3} s), {:.1}% at the end{}",
        100.0 * hg.max_share,
        hg.max_share_time_s,
        100.0 * hg.final_share,
        if hg.max_share > glossa::output::HOURGLASS_SHARE_RULE {
            ": above the usual tenth, the hourglass control holds part of the shape (a finer mesh holds less)"
        } else {
            ""
        }
    );
    let outline: Vec<String> = glossa::output::OUTLINE_STATIONS
        .iter()
        .filter_map(|k| {
            let s = summary.outline.get(*k)?;
            let c = s.change_m?;
            Some(format!(
                "{k} {:+.2} mm (x = {:.1} cm)",
                1e3 * c,
                1e2 * s.x_m
            ))
        })
        .collect();
    if !outline.is_empty() {
        println!(
            "mid-sagittal outline height over fixed points: {}",
            outline.join(", ")
        );
    }
    for (name, m) in &summary.muscles {
        if m.max_von_mises_strain > 0.0 {
            println!(
                "  {name:8} max von Mises strain {:6.1}%  stress {:8.2} kPa",
                100.0 * m.max_von_mises_strain,
                1e-3 * m.max_von_mises_stress_pa
            );
        }
    }
    println!(
        "outputs: {}/result.pvd (frames in frames/), {}/summary.json",
        scenario.output.dir.display(),
        scenario.output.dir.display()
    );
}

/// Renders every frame of the run's `result.pvd` to `dir` (`--png`).
fn render_pictures(
    renderer: &glossa::render::Renderer,
    scenario: &Scenario,
    dir: &std::path::Path,
) -> anyhow::Result<()> {
    let entries = glossa::mesh::vtu::read_pvd(&scenario.output.dir.join("result.pvd"))?;
    let out = glossa::render::anim::AnimationOutput {
        frames_dir: Some(dir.to_path_buf()),
        gif: None,
        gif_delay_ms: 0,
    };
    let written = glossa::render::anim::render_series(
        renderer,
        &entries,
        &scenario.config.obstacles,
        &glossa::render::RenderOptions::default(),
        &out,
    )?;
    println!("pictures: {} frames in {}", written.len(), dir.display());
    Ok(())
}
