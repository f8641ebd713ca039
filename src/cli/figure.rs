//! `glossa figure chapter --out DIR`: the chapter's Figures 6 to 9 from
//! fresh runs on the default tongue, with a markdown table of the numbers
//! beside the chapter's statements.
//!
//! Fig. 6, 7, 8: each of the eleven muscles at a = 0.1 for 500 ms (hyoid,
//! mandible, mylohyoid-line and sublingual insertions fixed, styloid anchors, obstacles
//! in contact, no gravity, as the chapter's section 3.3), mid-sagittal cut (TRANS: front view), coloured by
//! displacement (mm), von Mises strain (%) and von Mises stress (kPa); the
//! muscle opaque, the rest of the tongue translucent, the rest shape as an
//! outline. Fig. 9: no activation, gravity along -x (supine), for the soft
//! tissue C10/C20 = 192/90 Pa and the toned one 1037/486 Pa, coloured by
//! u_x (the vertical of a supine subject) on one shared scale.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use glossa::mesh::tongue::{generate, landmarks, Resolution, TongueModel};
use glossa::mesh::vtu::{read_frame, Frame};
use glossa::mesh::Obstacle;
use glossa::model::{Model, ModelConfig};
use glossa::muscle_names::{Muscle, MuscleName};
use glossa::render::{
    grid, render_frame, rest_points, text, write_atomic, write_png, FieldKind, Gpu, Highlight,
    RenderOptions, Renderer, Title, View,
};
use glossa::run::{drive, Backend, Run};
use glossa::terms::activation::ActivationCurve;
use image::RgbaImage;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Which figure set: `chapter` (Figures 6 to 9 of the reference chapter).
    pub set: String,
    /// Output folder for the PNGs and the markdown table.
    #[arg(long)]
    pub out: PathBuf,
    /// Where the runs' final frames (.vtu) go (default: OUT/runs).
    #[arg(long)]
    pub runs: Option<PathBuf>,
    /// Render the frames already in the runs folder instead of simulating
    /// again (those missing are simulated).
    #[arg(long)]
    pub reuse: bool,
    /// The tongue: full (the default model) or coarse (fast).
    #[arg(long, default_value = "full")]
    pub mesh: Resolution,
    /// Activation level of each muscle run.
    #[arg(long, default_value_t = 0.1)]
    pub activation: f64,
    /// Duration of each muscle run, s (the chapter: 500 ms).
    #[arg(long, default_value_t = 0.5)]
    pub duration: f64,
    /// Duration of the supine gravity runs, s (long enough to settle).
    #[arg(long, default_value_t = 1.0)]
    pub gravity_duration: f64,
    /// Size of one grid panel, WIDTHxHEIGHT.
    #[arg(long, default_value = "640x480")]
    pub panel: String,
}

/// What one run gave.
struct FigureRun {
    muscle: Option<Muscle>,
    frame: Frame,
    time_s: f64,
    wall_s: f64,
    /// Why the run stopped before its end, if it did.
    failure: Option<String>,
}

/// The default tongue's boundary conditions, as `glossa simulate` takes
/// them: the hyoid, mandible, mylohyoid-line and sublingual insertions fixed, the
/// styloid anchors, contact with the obstacles.
fn config(model: &TongueModel) -> ModelConfig {
    ModelConfig::for_tongue(model)
}

/// What a run ended with: its last frame, the time of that frame, and why
/// it stopped early if it did.
struct Outcome {
    frame: Frame,
    time_s: f64,
    failure: Option<String>,
}

/// Chunk of simulated time between the checkpoints a failed run falls back
/// to, s.
const CHECKPOINT_S: f64 = 0.01;

/// Runs to `duration` and writes the last frame to `path`; with `series`
/// (a .pvd path and an interval), also every interval's frame beside it.
///
/// A run the solver stops (an inverted element) does not stop the figure
/// set: its last checkpoint (every [`CHECKPOINT_S`]) is written instead,
/// with the reason in `path` + `.stopped.txt`, and the figure and the table
/// say so.
fn simulate(
    model: &TongueModel,
    config: ModelConfig,
    duration: f64,
    path: &Path,
    series: Option<(&Path, f64)>,
) -> anyhow::Result<Outcome> {
    let m = Model::new(&model.mesh, &config)?;
    let mut run = Run::start(m, &Backend::Cpu)?;
    let reference = run.model().reference_positions.clone();
    let (dir, stem, frame_dt) = match series {
        Some((pvd, dt)) => {
            let dir = pvd.with_extension("");
            std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
            let stem = dir
                .file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned();
            (Some(dir), stem, dt)
        }
        None => (None, String::new(), duration),
    };
    // Checkpoints every CHECKPOINT_S or less, landing on every frame time.
    let n_frames = (duration / frame_dt).round().max(1.0) as usize;
    let chunks_per_frame = ((duration / n_frames as f64) / CHECKPOINT_S)
        .ceil()
        .max(1.0) as usize;
    let times: Vec<f64> = std::iter::once(0.0)
        .chain((1..=n_frames * chunks_per_frame).map(|i| {
            let (k, c) = ((i - 1) / chunks_per_frame, (i - 1) % chunks_per_frame + 1);
            duration * (k as f64 + c as f64 / chunks_per_frame as f64) / n_frames as f64
        }))
        .collect();
    let mut entries = Vec::new();
    let mut out = Vec::new();
    let mut good = (0.0, Vec::new(), Vec::new());
    let failure = drive(&mut run, &times, duration, &mut |_| {}, &mut |i, run| {
        run.element_outputs(&mut out)?;
        good = (times[i], run.displacements()?.to_vec(), out.clone());
        let frame = (i % chunks_per_frame == 0).then_some(i / chunks_per_frame);
        if let (Some(dir), Some(k)) = (&dir, frame) {
            let name = format!("frame_{k:04}.vtu");
            let p = dir.join(&name);
            glossa::output::write_frame_of(&p, &model.mesh, &reference, &good.1, &out)
                .map_err(glossa::error::io_error(&p))?;
            entries.push((good.0, format!("{stem}/{name}")));
        }
        Ok(())
    })?
    .map(|e| e.to_string());
    if let Some((pvd, _)) = series {
        glossa::mesh::vtu::write_pvd(pvd, &entries)
            .with_context(|| format!("writing {}", pvd.display()))?;
    }
    let (time_s, u, out) = good;
    glossa::output::write_frame_of(path, &model.mesh, &reference, &u, &out)
        .with_context(|| format!("writing {}", path.display()))?;
    let note = stopped_note(path);
    match &failure {
        Some(why) => write_atomic(&note, format!("{time_s}\n{why}\n").as_bytes())?,
        None => {
            if note.exists() {
                std::fs::remove_file(&note)
                    .with_context(|| format!("removing {}", note.display()))?;
            }
        }
    }
    let frame = read_frame(path).with_context(|| format!("reading back {}", path.display()))?;
    Ok(Outcome {
        frame,
        time_s,
        failure,
    })
}

/// The note beside a run's frame that says why and when it stopped.
fn stopped_note(path: &Path) -> PathBuf {
    let mut p = path.as_os_str().to_owned();
    p.push(".stopped.txt");
    PathBuf::from(p)
}

fn run_or_reuse(
    reuse: bool,
    path: &Path,
    label: &str,
    duration: f64,
    f: impl FnOnce() -> anyhow::Result<Outcome>,
) -> anyhow::Result<(Outcome, f64)> {
    let start = Instant::now();
    if reuse && path.exists() {
        eprintln!("glossa figure: {label}: reusing {}", path.display());
        let frame = read_frame(path)?;
        let note = stopped_note(path);
        let (time_s, failure) = match std::fs::read_to_string(&note) {
            Ok(text) => {
                let (t, why) = text.split_once('\n').unwrap_or((text.as_str(), ""));
                let t: f64 = t
                    .trim()
                    .parse()
                    .with_context(|| format!("{}: line 1 is not a time", note.display()))?;
                (t, Some(why.trim().to_string()))
            }
            Err(_) => (duration, None),
        };
        return Ok((
            Outcome {
                frame,
                time_s,
                failure,
            },
            0.0,
        ));
    }
    eprint!("glossa figure: {label}: simulating... ");
    let outcome = f()?;
    let wall = start.elapsed().as_secs_f64();
    match &outcome.failure {
        Some(why) => eprintln!(
            "{wall:.1} s; stopped, the frame of t = {:.3} s is kept: {why}",
            outcome.time_s
        ),
        None => eprintln!("{wall:.1} s"),
    }
    Ok((outcome, wall))
}

fn panel_size(s: &str) -> anyhow::Result<(u32, u32)> {
    super::render::parse_size("--panel", s)
}

fn flags(frame: &Frame, muscle: Muscle) -> Vec<bool> {
    frame
        .cell_data
        .get(&format!("muscle_{muscle}"))
        .map(|(_, v)| v.iter().map(|&x| x != 0.0).collect())
        .unwrap_or_else(|| vec![false; frame.cells.len()])
}

fn max_over(frame: &Frame, name: &str, mask: Option<&[bool]>) -> f64 {
    frame.cell_data.get(name).map_or(f64::NAN, |(_, v)| {
        v.iter()
            .enumerate()
            .filter(|(e, _)| mask.is_none_or(|m| m[*e]))
            .map(|(_, x)| *x)
            .fold(0.0, f64::max)
    })
}

fn max_displacement(frame: &Frame) -> f64 {
    frame
        .point_data
        .get("displacement")
        .map_or(f64::NAN, |(_, u)| {
            u.chunks_exact(3)
                .map(|d| (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt())
                .fold(0.0, f64::max)
        })
}

/// The smallest signed distance of a tongue node to the obstacle, m.
fn min_distance(frame: &Frame, obstacle: &Obstacle) -> f64 {
    frame
        .points
        .iter()
        .map(|&p| obstacle.signed_distance(p).0)
        .filter(|d| d.abs() < obstacle.thickness)
        .fold(f64::INFINITY, f64::min)
}

/// The chapter's description (section 3.4) of each muscle's action.
fn chapter_statement(m: Muscle) -> &'static str {
    match m {
        Muscle::GGP => "global forward movement of the tongue body, elevation of its anterior part",
        Muscle::GGM => "lowers the mid-part of the tongue around the mid-sagittal plane (grooving)",
        Muscle::GGA => "lowers the anterior part of the tongue around the mid-sagittal plane (grooving)",
        Muscle::VERT => "slight downward movement of the anterior part, grooving of the posterior part",
        Muscle::TRANS => "shrinks the tongue transversally in its palatal region, slight forward movement of the tip",
        Muscle::SL => "elevation of the tongue tip",
        Muscle::IL => "lowering and backward movement of the tongue tip",
        Muscle::STY => "elevates the dorsum and pulls the tongue body backwards; strain 120%, stress 90 kPa",
        Muscle::HG => "pulls the tongue backward and downward, narrowing the pharyngeal region",
        Muscle::GH | Muscle::MH => "(not described in section 3.4)",
    }
}

/// The muscle whose run is also written as an animation.
const ANIMATED: Muscle = Muscle::GGP;

const LETTERS: &str = "abcdefghijk";
const TEXT: [u8; 3] = [20, 20, 20];

/// The twelfth cell of a grid: the caption.
fn caption_panel(w: u32, h: u32, lines: &[String]) -> RgbaImage {
    let mut img = RgbaImage::from_pixel(w, h, image::Rgba([255, 255, 255, 255]));
    let px = h as f32 / 24.0;
    let mut y = h as f32 * 0.12;
    for (k, l) in lines.iter().enumerate() {
        let size = if k == 0 { px * 1.25 } else { px };
        text::draw(
            &mut img,
            l,
            w as f32 * 0.06,
            y,
            size,
            TEXT,
            text::Align::Left,
        );
        y += size * 1.45;
    }
    img
}

pub fn run(args: Args) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.set == "chapter",
        "unknown figure set '{}' (the one set is `chapter`)",
        args.set
    );
    anyhow::ensure!(
        args.activation > 0.0 && args.activation <= 1.0,
        "--activation must be in (0, 1]"
    );
    anyhow::ensure!(
        args.duration > 0.0 && args.gravity_duration > 0.0,
        "durations must be > 0"
    );
    let panel = panel_size(&args.panel)?;
    // The device first: without one, nothing is simulated or written.
    let gpu = Gpu::new()?;
    let renderer = Renderer::new(&gpu, 4)?;
    let runs_dir = args.runs.clone().unwrap_or_else(|| args.out.join("runs"));
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    std::fs::create_dir_all(&runs_dir)
        .with_context(|| format!("creating {}", runs_dir.display()))?;
    let tongue = generate(args.mesh);
    eprintln!(
        "glossa figure: {} tongue ({} hexahedra), a = {}, {} s per muscle, renderer on {}",
        args.mesh,
        tongue.mesh.elements.len(),
        args.activation,
        args.duration,
        gpu.adapter
    );

    let runs = muscle_runs(&args, &tongue, &runs_dir)?;
    let cases = gravity_cases();
    let gravity = gravity_runs(&args, &tongue, &runs_dir, &cases)?;
    for figure in MUSCLE_FIGURES {
        muscle_figure(&args, &renderer, &tongue, &runs, &figure, panel)?;
    }
    let contact = gravity_figure(&args, &renderer, &tongue, &cases, &gravity, panel)?;
    animation(&args, &renderer, &tongue, &runs_dir, panel)?;

    let mut md = String::new();
    write_introduction(&mut md, &args, &gpu, &tongue);
    write_muscle_table(&mut md, &tongue, &runs);
    write_gravity_table(&mut md, &args, &contact);
    write_wall_time(&mut md, &runs, &gravity, &runs_dir);
    let table = args.out.join("chapter_figures.md");
    write_atomic(&table, md.as_bytes())?;
    eprintln!("glossa figure: {}", table.display());
    Ok(())
}

/// Fig. 6-8 runs: each muscle alone at the activation level, for the
/// duration; the animated muscle also keeps its frames every 50 ms.
fn muscle_runs(
    args: &Args,
    tongue: &TongueModel,
    runs_dir: &Path,
) -> anyhow::Result<Vec<FigureRun>> {
    let mut runs = Vec::new();
    for m in Muscle::ALL {
        let path = runs_dir.join(format!("{m}.vtu"));
        let mut cfg = config(tongue);
        cfg.activations = vec![(
            MuscleName {
                muscle: m,
                side: None,
            },
            ActivationCurve::Constant {
                level: args.activation,
                start_s: 0.0,
            },
        )];
        // The animation's muscle also keeps its frames every 50 ms.
        let pvd = runs_dir.join(format!("{m}.pvd"));
        let series =
            (m == ANIMATED && !(args.reuse && pvd.exists())).then_some((pvd.as_path(), 0.05));
        let reuse = args.reuse && (m != ANIMATED || pvd.exists());
        let (o, wall) = run_or_reuse(reuse, &path, m.abbreviation(), args.duration, || {
            simulate(tongue, cfg, args.duration, &path, series)
        })?;
        runs.push(FigureRun {
            muscle: Some(m),
            frame: o.frame,
            time_s: o.time_s,
            wall_s: wall,
            failure: o.failure,
        });
    }
    Ok(runs)
}

/// One supine run of Fig. 9: a tissue, with or without the passive fibres.
struct GravityCase {
    /// Names the run's files (`supine_<key>.vtu`).
    key: &'static str,
    label: &'static str,
    tissue: glossa::model::TissueParams,
    passive_fibres: bool,
}

/// Fig. 9 runs: the two tissues, each with the chapter's passive law (the
/// Yeoh matrix alone: the passive fibre curve off) and with glossa's
/// default model (the matrix plus Blemker's passive fibres).
fn gravity_cases() -> [GravityCase; 4] {
    [
        GravityCase {
            key: "soft_matrix",
            label: "C10/C20 = 192/90 Pa, matrix only",
            tissue: glossa::model::TissueParams::default(),
            passive_fibres: false,
        },
        GravityCase {
            key: "tone_matrix",
            label: "C10/C20 = 1037/486 Pa, matrix only",
            tissue: glossa::model::TissueParams::muscle_tone(),
            passive_fibres: false,
        },
        GravityCase {
            key: "soft",
            label: "C10/C20 = 192/90 Pa, with passive fibres",
            tissue: glossa::model::TissueParams::default(),
            passive_fibres: true,
        },
        GravityCase {
            key: "tone",
            label: "C10/C20 = 1037/486 Pa, with passive fibres",
            tissue: glossa::model::TissueParams::muscle_tone(),
            passive_fibres: true,
        },
    ]
}

/// The supine runs: no activation, gravity along -x, one per case.
fn gravity_runs(
    args: &Args,
    tongue: &TongueModel,
    runs_dir: &Path,
    cases: &[GravityCase],
) -> anyhow::Result<Vec<FigureRun>> {
    let mut gravity = Vec::new();
    for case in cases {
        let path = runs_dir.join(format!("supine_{}.vtu", case.key));
        let mut cfg = config(tongue);
        cfg.tissue = case.tissue;
        if !case.passive_fibres {
            cfg.fibre.passive_p1 = 0.0;
        }
        cfg.solver.gravity_m_s2 = [-9.81, 0.0, 0.0];
        let label = format!("supine {}", case.key);
        let (o, wall) = run_or_reuse(args.reuse, &path, &label, args.gravity_duration, || {
            simulate(tongue, cfg, args.gravity_duration, &path, None)
        })?;
        gravity.push(FigureRun {
            muscle: None,
            frame: o.frame,
            time_s: o.time_s,
            wall_s: wall,
            failure: o.failure,
        });
    }
    Ok(gravity)
}

/// One of Fig. 6-8: the field shown, the file and the caption's first line.
struct MuscleFigure {
    field: FieldKind,
    file: &'static str,
    caption: &'static str,
}

const MUSCLE_FIGURES: [MuscleFigure; 3] = [
    MuscleFigure {
        field: FieldKind::Displacement,
        file: "fig6_displacement.png",
        caption: "Fig. 6: displacement (mm)",
    },
    MuscleFigure {
        field: FieldKind::VonMisesStrain,
        file: "fig7_von_mises_strain.png",
        caption: "Fig. 7: von Mises strain (%)",
    },
    MuscleFigure {
        field: FieldKind::VonMisesStress,
        file: "fig8_von_mises_stress.png",
        caption: "Fig. 8: von Mises stress (kPa)",
    },
];

/// A grid of the muscle runs, one panel each (`panel` pixels), with a
/// caption panel last.
fn muscle_figure(
    args: &Args,
    renderer: &Renderer,
    tongue: &TongueModel,
    runs: &[FigureRun],
    figure: &MuscleFigure,
    panel: (u32, u32),
) -> anyhow::Result<()> {
    let (pw, ph) = panel;
    let mut panels = Vec::new();
    for (k, r) in runs.iter().enumerate() {
        let m = r.muscle.expect("a muscle run");
        let view = if m == Muscle::TRANS {
            View::Front
        } else {
            View::Sagittal
        };
        let opts = RenderOptions {
            width: pw,
            height: ph,
            view,
            field: figure.field,
            highlight: Highlight::Muscle(m.abbreviation().into()),
            title: Title::Text(format!(
                "({}) {} ({}){}{}",
                &LETTERS[k..k + 1],
                m.abbreviation(),
                m.full_name(),
                if view == View::Front {
                    ", front view"
                } else {
                    ""
                },
                if r.failure.is_some() {
                    ", STOPPED (see the table)"
                } else {
                    ""
                }
            )),
            time_s: Some(r.time_s),
            text_scale: 1.15,
            ..RenderOptions::default()
        };
        panels.push(render_frame(renderer, &r.frame, &tongue.obstacles, &opts)?.image);
    }
    panels.push(caption_panel(
        pw,
        ph,
        &[
            figure.caption.to_string(),
            format!(
                "Each muscle alone, a = {}, {} ms;",
                args.activation,
                args.duration * 1e3
            ),
            "hyoid, mandible, mylohyoid lines and".into(),
            "sublingual underside fixed.".into(),
            "Mid-sagittal cut, seen from the right".into(),
            "(anterior to the right); (g): front view.".into(),
            "Muscle opaque, rest of the tongue".into(),
            "translucent; palate, mandible, teeth and".into(),
            "pharynx grey; black line: rest shape.".into(),
            format!(
                "{} tongue, {} hexahedra.",
                args.mesh,
                tongue.mesh.elements.len()
            ),
        ],
    ));
    let img = grid(&panels, 4, [255, 255, 255]);
    let path = args.out.join(figure.file);
    write_png(&img, &path)?;
    eprintln!("glossa figure: {}", path.display());
    Ok(())
}

/// A supine run's row of the Fig. 9 table.
struct ContactRow {
    key: &'static str,
    label: String,
    /// Smallest signed distance of a tongue node to the pharynx at the end, m.
    distance_m: f64,
    /// The same at rest, m.
    rest_distance_m: f64,
    max_displacement_m: f64,
}

/// The range of u_x over all the supine runs (display units), one scale
/// for every panel of Fig. 9.
fn shared_ux_range(gravity: &[FigureRun]) -> anyhow::Result<(f64, f64)> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for r in gravity {
        if let Some((a, b)) = FieldKind::DisplacementX.extract(&r.frame)?.range() {
            lo = lo.min(a);
            hi = hi.max(b);
        }
    }
    if !(hi > lo) {
        hi = lo + 1.0;
    }
    Ok((lo, hi))
}

/// Fig. 9: the supine runs on one shared scale of u_x, two across, with the
/// caption below; returns each run's contact with the pharynx for the table.
fn gravity_figure(
    args: &Args,
    renderer: &Renderer,
    tongue: &TongueModel,
    cases: &[GravityCase],
    gravity: &[FigureRun],
    panel: (u32, u32),
) -> anyhow::Result<Vec<ContactRow>> {
    let (pw, ph) = panel;
    let (lo, hi) = shared_ux_range(gravity)?;
    let pharynx = tongue.obstacles.iter().find(|o| o.name == "pharynx");
    let mut panels = Vec::new();
    let mut contact = Vec::new();
    for (k, (case, r)) in cases.iter().zip(gravity).enumerate() {
        let label = case.label;
        let d = pharynx.map_or(f64::NAN, |p| min_distance(&r.frame, p));
        // Rest distance, for the table.
        let rest = Frame {
            points: rest_points(&r.frame),
            ..r.frame.clone()
        };
        let d0 = pharynx.map_or(f64::NAN, |p| min_distance(&rest, p));
        let row_label = match &r.failure {
            Some(why) => format!(
                "{label} (stopped: the frame of t = {:.0} ms is shown; {why})",
                1e3 * r.time_s
            ),
            None => label.to_string(),
        };
        contact.push(ContactRow {
            key: case.key,
            label: row_label,
            distance_m: d,
            rest_distance_m: d0,
            max_displacement_m: max_displacement(&r.frame),
        });
        let opts = RenderOptions {
            width: pw * 3 / 2,
            height: ph * 3 / 2,
            view: View::Sagittal,
            field: FieldKind::DisplacementX,
            range: Some((lo, hi)),
            highlight: Highlight::None,
            title: Title::Text(format!("({}) supine, {label}", ["a", "b", "c", "d"][k])),
            time_s: Some(r.time_s),
            ..RenderOptions::default()
        };
        panels.push(render_frame(renderer, &r.frame, &tongue.obstacles, &opts)?.image);
    }
    let fig9 = with_gravity_caption(&grid(&panels, 2, [255, 255, 255]));
    let path9 = args.out.join("fig9_supine_gravity.png");
    write_png(&fig9, &path9)?;
    eprintln!("glossa figure: {}", path9.display());
    Ok(contact)
}

/// The grid of Fig. 9 with a strip of caption text below it.
fn with_gravity_caption(row: &RgbaImage) -> RgbaImage {
    let strip = row.height() / 10;
    let mut fig9 = RgbaImage::from_pixel(
        row.width(),
        row.height() + strip,
        image::Rgba([255, 255, 255, 255]),
    );
    image::imageops::overlay(&mut fig9, row, 0, 0);
    let (w9, h9) = (fig9.width() as f32, row.height() as f32);
    let lines = [
        "Fig. 9: gravity along -x (supine), no activation. Top: the chapter's passive law (Yeoh matrix only);",
        "bottom: with Blemker's passive fibres (glossa's default). Colour: u_x in mm, the vertical of a supine subject",
        "(negative: toward the pharynx), one scale for all.",
    ];
    let size = strip as f32 * 0.22;
    for (k, line) in lines.iter().enumerate() {
        text::draw(
            &mut fig9,
            line,
            w9 / 2.0,
            h9 + strip as f32 * 0.1 + k as f32 * size * 1.3,
            size,
            TEXT,
            text::Align::Centre,
        );
    }
    fig9
}

/// The animation: the animated muscle's run, one colour scale over the
/// frames, frames of 3/4 of a panel.
fn animation(
    args: &Args,
    renderer: &Renderer,
    tongue: &TongueModel,
    runs_dir: &Path,
    panel: (u32, u32),
) -> anyhow::Result<()> {
    let (pw, ph) = panel;
    let pvd = runs_dir.join(format!("{ANIMATED}.pvd"));
    let entries = glossa::mesh::vtu::read_pvd(&pvd)?;
    let gif = args.out.join(format!(
        "{}_displacement.gif",
        ANIMATED.abbreviation().to_ascii_lowercase()
    ));
    let opts = RenderOptions {
        width: pw * 3 / 4,
        height: ph * 3 / 4,
        highlight: Highlight::Muscle(ANIMATED.abbreviation().into()),
        ..RenderOptions::default()
    };
    glossa::render::anim::render_series(
        renderer,
        &entries,
        &tongue.obstacles,
        &opts,
        &glossa::render::anim::AnimationOutput {
            frames_dir: None,
            gif: Some(gif.clone()),
            gif_delay_ms: 150,
        },
    )?;
    eprintln!("glossa figure: {}", gif.display());
    Ok(())
}

/// The table's title, what it was made by and from, and the figures.
fn write_introduction(md: &mut String, args: &Args, gpu: &Gpu, tongue: &TongueModel) {
    let _ = writeln!(md, "# The chapter's Figures 6 to 9, reproduced by glossa\n");
    let _ = writeln!(
        md,
        "Made by `glossa figure chapter --mesh {}` on the {} tongue ({} hexahedra): each muscle alone at a = {} for {} ms, \
         hyoid, mandible, mylohyoid-line and sublingual insertions fixed, styloid anchors, contact with the obstacles, \
         no gravity (the chapter's section 3.3). \
         Strain is the von Mises equivalent logarithmic strain, stress the von Mises Cauchy stress, both the maximum \
         over the activated muscle's elements at the end of the run; displacement the maximum over all nodes. \
         Tip and dorsum: displacement (x forward, z up) of the most anterior and the highest mid-sagittal node. \
         Outline: how much higher (+) or lower the mid-sagittal upper outline stands at the end over the palatal, \
         blade and front stations (fixed points of the head; `summary.json`'s `outline`). \
         Renderer: {}.\n",
        args.mesh,
        args.mesh,
        tongue.mesh.elements.len(),
        args.activation,
        args.duration * 1e3,
        gpu.adapter
    );
    let _ = writeln!(md, "![Fig. 6](fig6_displacement.png)\n![Fig. 7](fig7_von_mises_strain.png)\n![Fig. 8](fig8_von_mises_stress.png)\n![Fig. 9](fig9_supine_gravity.png)\n![GGP, animated](ggp_displacement.gif)\n");
}

/// The Fig. 6-8 section of the table: a row per muscle run beside the
/// chapter's statement, with the ranges of strain and stress after it.
fn write_muscle_table(md: &mut String, tongue: &TongueModel, runs: &[FigureRun]) {
    let _ = writeln!(md, "## Figures 6 to 8: one muscle at a time\n");
    let _ = writeln!(
        md,
        "| muscle | max displacement (mm) | max von Mises strain (%) | max von Mises stress (kPa) | tip dx, dz (mm) | dorsum dx, dz (mm) | outline palatal, blade, front (mm) | the chapter (section 3.4) |"
    );
    let _ = writeln!(md, "|---|---:|---:|---:|---:|---:|---:|---|");
    let lm = landmarks(&tongue.mesh);
    let probe = glossa::output::OutlineProbe::new(&tongue.mesh);
    let mut strain_range = (f64::INFINITY, 0.0f64);
    let mut stress_max = (0.0f64, "");
    for r in runs {
        let m = r.muscle.expect("muscle");
        let mask = flags(&r.frame, m);
        let strain = 100.0 * max_over(&r.frame, "von_mises_strain", Some(&mask));
        let stress = 1e-3 * max_over(&r.frame, "von_mises_stress", Some(&mask));
        strain_range = (strain_range.0.min(strain), strain_range.1.max(strain));
        if stress > stress_max.0 {
            stress_max = (stress, m.abbreviation());
        }
        let u = |n: usize| -> [f64; 3] {
            r.frame
                .point_data
                .get("displacement")
                .map_or([f64::NAN; 3], |(_, u)| {
                    [1e3 * u[3 * n], 1e3 * u[3 * n + 1], 1e3 * u[3 * n + 2]]
                })
        };
        let (tip, dorsum) = (u(lm.tip), u(lm.dorsum));
        let u_m: Vec<[f64; 3]> = (0..tongue.mesh.nodes.len())
            .map(|n| u(n).map(|c| 1e-3 * c))
            .collect();
        let outline: Vec<String> = probe
            .stations
            .iter()
            .zip(probe.heights(&tongue.mesh.nodes, &u_m))
            .filter(|((name, _, _), _)| name != "dorsum")
            .map(|((_, _, rest), z)| match z {
                Some(z) => format!("{:+.1}", 1e3 * (z - rest)),
                None => "-".into(),
            })
            .collect();
        let _ = writeln!(
            md,
            "| {}{} | {:.1} | {:.0} | {:.1} | {:+.1}, {:+.1} | {:+.1}, {:+.1} | {} | {} |",
            m.abbreviation(),
            match &r.failure {
                Some(why) => format!(
                    " (stopped: the frame of t = {:.0} ms is shown; {why})",
                    1e3 * r.time_s
                ),
                None => String::new(),
            },
            1e3 * max_displacement(&r.frame),
            strain,
            stress,
            tip[0],
            tip[2],
            dorsum[0],
            dorsum[2],
            outline.join(", "),
            chapter_statement(m)
        );
    }
    let _ = writeln!(
        md,
        "\nThe chapter: maximum strains of 50 to 120% across the muscles (120% for STY); glossa: {:.0} to {:.0}%.  \n\
         The chapter: maximum stresses below 100 kPa, about 90 kPa for STY; glossa: largest {:.1} kPa ({}).\n",
        strain_range.0, strain_range.1, stress_max.0, stress_max.1
    );
}

/// The Fig. 9 section of the table: a row per supine run, its contact with
/// the pharynx beside the chapter's statement.
fn write_gravity_table(md: &mut String, args: &Args, contact: &[ContactRow]) {
    let _ = writeln!(md, "## Figure 9: the supine tongue under gravity\n");
    let _ = writeln!(
        md,
        "Gravity 9.81 m/s^2 along -x, no activation, {} s. Contact: the smallest signed distance of a tongue node to the \
         pharyngeal wall (negative: pressed into it by the penalty contact); it touches when that is below 0.5 mm.\n",
        args.gravity_duration
    );
    let _ = writeln!(
        md,
        "The chapter's passive law is the Yeoh matrix alone (\"a purely passive constitutive law\", section 3.4), \
         so panels (a) and (b) switch the passive fibre curve off (`passive_p1 = 0`). Panels (c) and (d) are \
         glossa's default model, whose passive fibre curve (Blemker et al. 2005, P1 = 0.05) adds a fibre modulus \
         sigma_max P1 P2 = 33 kPa, 86 times the soft matrix's shear modulus, and holds the tongue up whichever the \
         matrix. The default keeps it because without it the active muscles have nothing but the 384 Pa matrix to \
         work against: at a = 0.1 (10 kPa of active stress) SL inverts elements of the coarse tongue within 0.1 s.\n"
    );
    let _ = writeln!(md, "| tissue | max displacement (mm) | distance to the pharynx at rest (mm) | at the end (mm) | touches the pharynx | the chapter |");
    let _ = writeln!(md, "|---|---:|---:|---:|---|---|");
    for row in contact {
        let expect = if row.key.starts_with("soft") {
            "falls back in contact with the pharyngeal wall"
        } else {
            "muscle tone keeps it off the pharynx"
        };
        let _ = writeln!(
            md,
            "| {} | {:.1} | {:.1} | {:.2} | {} | {expect} |",
            row.label,
            1e3 * row.max_displacement_m,
            1e3 * row.rest_distance_m,
            1e3 * row.distance_m,
            if row.distance_m < 0.5e-3 { "yes" } else { "no" }
        );
    }
}

/// The last line of the table: the runs' simulation wall time, and how many
/// were reused.
fn write_wall_time(md: &mut String, runs: &[FigureRun], gravity: &[FigureRun], runs_dir: &Path) {
    let wall: f64 = runs.iter().chain(gravity).map(|r| r.wall_s).sum();
    let reused = runs
        .iter()
        .chain(gravity)
        .filter(|r| r.wall_s == 0.0)
        .count();
    let note = if reused > 0 {
        format!(
            " ({reused} of the {} runs reused from {} with --reuse)",
            runs.len() + gravity.len(),
            runs_dir.display()
        )
    } else {
        String::new()
    };
    let _ = writeln!(md, "\nSimulation wall time: {wall:.0} s{note}.");
}
