//! `glossa render`: a result frame (.vtu) or run (.pvd) to PNG, a PNG
//! sequence or an animated GIF, off screen.

use std::path::{Path, PathBuf};

use anyhow::Context;
use glossa::mesh::vtu::{read_frame, read_pvd};
use glossa::mesh::Obstacle;
use glossa::render::anim::{render_series_warning, AnimationOutput};
use glossa::render::{
    render_frame, write_png, Camera, FieldKind, Gpu, Highlight, RenderOptions, Rendered, Renderer,
    Title, View,
};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// A result frame (.vtu) or a run's collection (.pvd).
    pub result: PathBuf,
    /// displacement, displacement_x|y|z, von_mises_strain, von_mises_stress, fibre_stretch, activation, hourglass_share.
    #[arg(long, default_value = "displacement")]
    pub field: FieldKind,
    /// sagittal (mid-sagittal cut), front, lateral, top, oblique.
    #[arg(long, default_value = "sagittal")]
    pub view: View,
    /// The PNG to write (for a .pvd: its last frame, or the frame at --time).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// For a .pvd: the frame nearest this time, s (for a .vtu: its time, for the title).
    #[arg(long)]
    pub time: Option<f64>,
    /// For a .pvd: write every frame as DIR/frame_0000.png, ...
    #[arg(long)]
    pub frames: Option<PathBuf>,
    /// For a .pvd: write an animated GIF of every frame.
    #[arg(long)]
    pub gif: Option<PathBuf>,
    /// Milliseconds per GIF frame (default: the run's pace).
    #[arg(long, default_value_t = 0)]
    pub gif_delay_ms: u32,
    /// Image size WIDTHxHEIGHT.
    #[arg(long, default_value = "1600x1200")]
    pub size: String,
    /// Background colour, #rrggbb or white/black.
    #[arg(long, default_value = "white")]
    pub background: String,
    /// The muscle drawn opaque (the rest translucent): a name (GGP, STY_L...),
    /// auto (the most activated one in the frame) or none (all opaque).
    #[arg(long, default_value = "auto")]
    pub muscle: String,
    /// Folder of the obstacle surfaces (*.obj); `none` to draw none; `auto`:
    /// those the run used (its obstacles/ folder, or for a run of the
    /// generated tongue written before there was one, the built-in ones).
    #[arg(long, default_value = "auto")]
    pub obstacles: String,
    /// Draw the rest shape's outline (on by default).
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub rest: bool,
    /// Colour range MIN:MAX in display units (mm, %, kPa); default the field's extremes.
    #[arg(long)]
    pub range: Option<String>,
    /// Camera azimuth from +x toward +y, degrees (overrides the view's).
    #[arg(long)]
    pub azimuth: Option<f64>,
    /// Camera elevation toward +z, degrees.
    #[arg(long)]
    pub elevation: Option<f64>,
    /// Magnification (1: the tongue fills the view).
    #[arg(long)]
    pub zoom: Option<f64>,
    /// Title text (default: muscle, activation, time and field).
    #[arg(long)]
    pub title: Option<String>,
    /// No shading: colours straight from the colour map.
    #[arg(long)]
    pub flat: bool,
}

/// An image size WIDTHxHEIGHT given to `flag` (64x48 to 8192x8192).
pub fn parse_size(flag: &str, s: &str) -> anyhow::Result<(u32, u32)> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .with_context(|| format!("{flag} '{s}' is not WIDTHxHEIGHT"))?;
    let w: u32 = w
        .trim()
        .parse()
        .with_context(|| format!("{flag} '{s}': width"))?;
    let h: u32 = h
        .trim()
        .parse()
        .with_context(|| format!("{flag} '{s}': height"))?;
    anyhow::ensure!(
        (64..=8192).contains(&w) && (48..=8192).contains(&h),
        "{flag} {w}x{h}: 64x48 to 8192x8192"
    );
    Ok((w, h))
}

pub fn parse_colour(s: &str) -> anyhow::Result<[u8; 3]> {
    match s.trim().to_ascii_lowercase().as_str() {
        "white" => return Ok([255; 3]),
        "black" => return Ok([0; 3]),
        _ => {}
    }
    let hex = s.trim().trim_start_matches('#');
    let bad = || format!("colour '{s}' is not #rrggbb, white or black");
    anyhow::ensure!(
        hex.len() == 6 && hex.bytes().all(|b| b.is_ascii_hexdigit()),
        bad()
    );
    let c = |i: usize| u8::from_str_radix(&hex[i..i + 2], 16).with_context(bad);
    Ok([c(0)?, c(2)?, c(4)?])
}

/// `--range MIN:MAX`, both finite (the renderer refuses an empty range).
pub fn parse_range(r: &str) -> anyhow::Result<(f64, f64)> {
    let bad = || format!("--range '{r}' is not MIN:MAX with two finite numbers");
    let (a, b) = r.split_once(':').with_context(bad)?;
    let a: f64 = a.trim().parse().with_context(bad)?;
    let b: f64 = b.trim().parse().with_context(bad)?;
    anyhow::ensure!(a.is_finite() && b.is_finite(), bad());
    anyhow::ensure!(a < b, "--range '{r}': MIN must be below MAX");
    Ok((a, b))
}

/// A finite value of `flag`.
fn finite(flag: &str, v: f64) -> anyhow::Result<f64> {
    anyhow::ensure!(v.is_finite(), "{flag} {v}: not a finite number");
    Ok(v)
}

/// The obstacles of a folder: every `*.obj` in it, by file name order.
pub fn load_obstacles(dir: &Path) -> anyhow::Result<Vec<Obstacle>> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("reading obstacles from {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x.eq_ignore_ascii_case("obj")))
        .collect();
    paths.sort();
    let mut out = Vec::new();
    for p in paths {
        let text =
            std::fs::read_to_string(&p).with_context(|| format!("reading {}", p.display()))?;
        let name = p
            .file_stem()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned();
        let o = Obstacle::from_obj(
            &text,
            &p.display().to_string(),
            &name,
            glossa::mesh::tongue::OBSTACLE_THICKNESS,
        )
        .with_context(|| format!("reading {}", p.display()))?;
        out.push(o);
    }
    Ok(out)
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let (width, height) = parse_size("--size", &args.size)?;
    let is_pvd = args
        .result
        .extension()
        .is_some_and(|x| x.eq_ignore_ascii_case("pvd"));
    anyhow::ensure!(
        args.out.is_some() || args.frames.is_some() || args.gif.is_some(),
        "nothing to write: give --out FILE.png (or --frames DIR / --gif FILE.gif for a .pvd)"
    );
    anyhow::ensure!(
        is_pvd || (args.frames.is_none() && args.gif.is_none()),
        "--frames and --gif need a .pvd run"
    );
    let range = args.range.as_deref().map(parse_range).transpose()?;
    let camera = camera_of(&args)?;
    if let Some(t) = args.time {
        finite("--time", t)?;
    }
    let highlight = match args.muscle.to_ascii_lowercase().as_str() {
        "auto" => Highlight::Auto,
        "none" => Highlight::None,
        _ => Highlight::Muscle(args.muscle.clone()),
    };
    let obstacles = obstacles_of(&args.obstacles, &args.result)?;
    let opts = RenderOptions {
        width,
        height,
        view: args.view,
        camera: Some(camera),
        background: parse_colour(&args.background)?,
        field: args.field,
        range,
        highlight,
        show_rest: args.rest,
        title: args.title.clone().map_or(Title::Auto, Title::Text),
        lighting: !args.flat,
        ..RenderOptions::default()
    };

    // The device first: without one, fail before reading or writing anything.
    let gpu = Gpu::new()?;
    let renderer = Renderer::new(&gpu, opts.msaa)?;
    if is_pvd {
        render_run(&args, &gpu, &renderer, &obstacles, &opts)
    } else {
        let frame = read_frame(&args.result)?;
        warn_non_finite(&args.result, &frame);
        // A lone frame does not know its time: --time names it for the title.
        let opts = RenderOptions {
            time_s: args.time,
            ..opts
        };
        let r = render_frame(&renderer, &frame, &obstacles, &opts)?;
        let out = args.out.as_ref().expect("checked above");
        write_and_report(&r, out, &gpu)
    }
}

/// The view's camera with `--azimuth`, `--elevation` and `--zoom` applied.
fn camera_of(args: &Args) -> anyhow::Result<Camera> {
    let mut camera: Camera = args.view.camera();
    if let Some(a) = args.azimuth {
        camera.azimuth_deg = finite("--azimuth", a)?;
    }
    if let Some(e) = args.elevation {
        camera.elevation_deg = finite("--elevation", e)?;
    }
    if let Some(z) = args.zoom {
        anyhow::ensure!(
            z > 0.0 && z.is_finite(),
            "--zoom {z}: must be a finite number > 0"
        );
        camera.zoom = z;
    }
    Ok(camera)
}

/// The obstacles of `--obstacles`: none for `none`, those of the run of
/// `result` for `auto` ([`run_obstacles`]), else the folder's.
fn obstacles_of(arg: &str, result: &Path) -> anyhow::Result<Vec<Obstacle>> {
    if arg.eq_ignore_ascii_case("none") {
        return Ok(vec![]);
    }
    if arg.eq_ignore_ascii_case("auto") {
        return run_obstacles(result);
    }
    let dir = Path::new(arg);
    if dir.is_dir() {
        load_obstacles(dir)
    } else {
        anyhow::bail!(
            "--obstacles {}: not a folder (give `none` to draw no obstacles)",
            dir.display()
        );
    }
}

/// The obstacles the run of `result` (its result.pvd, or one of its
/// frames/*.vtu) used: its obstacles/ folder; for a run of the generated
/// tongue without one (written before runs kept their obstacles), the
/// tongue's built-in obstacles; otherwise none, with a note.
fn run_obstacles(result: &Path) -> anyhow::Result<Vec<Obstacle>> {
    let parent = result.parent().unwrap_or(Path::new("."));
    let run_dir = if parent.file_name().is_some_and(|n| n == "frames") {
        parent.parent().unwrap_or(Path::new("."))
    } else {
        parent
    };
    let kept = run_dir.join(glossa::mesh::obstacle::RUN_OBSTACLES_DIR);
    if kept.is_dir() {
        return load_obstacles(&kept);
    }
    let mesh = std::fs::read_to_string(run_dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v["mesh"].as_str().map(String::from));
    use glossa::mesh::tongue::{try_generate, Resolution};
    let resolution = match mesh.as_deref() {
        Some("generated:tongue_coarse") => Some(Resolution::Coarse),
        Some("generated:tongue_full") => Some(Resolution::Full),
        _ => None,
    };
    match resolution {
        Some(r) => Ok(try_generate(r)?.obstacles),
        None => {
            eprintln!(
                "glossa render: no obstacles drawn: {} has no {}/ folder (give --obstacles DIR to draw some)",
                run_dir.display(),
                glossa::mesh::obstacle::RUN_OBSTACLES_DIR
            );
            Ok(vec![])
        }
    }
}

/// A .pvd run: its frames as PNGs and/or a GIF, and one frame (the last, or
/// the one nearest `--time`) as `--out`.
fn render_run(
    args: &Args,
    gpu: &Gpu,
    renderer: &Renderer,
    obstacles: &[Obstacle],
    opts: &RenderOptions,
) -> anyhow::Result<()> {
    let entries = read_pvd(&args.result)?;
    anyhow::ensure!(!entries.is_empty(), "{}: no frames", args.result.display());
    if args.frames.is_some() || args.gif.is_some() {
        let out = AnimationOutput {
            frames_dir: args.frames.clone(),
            gif: args.gif.clone(),
            gif_delay_ms: args.gif_delay_ms,
        };
        let written = render_series_warning(renderer, &entries, obstacles, opts, &out, &mut |w| {
            eprintln!("glossa: warning: {w}")
        })?;
        if let Some(d) = &args.frames {
            eprintln!("glossa render: {} frames in {}", written.len(), d.display());
        }
        if let Some(g) = &args.gif {
            eprintln!("glossa render: {}", g.display());
        }
    }
    if let Some(out) = &args.out {
        let (t, path) = match args.time {
            None => entries.last().cloned().expect("not empty"),
            Some(t) => entries
                .iter()
                .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
                .cloned()
                .expect("not empty"),
        };
        let frame = read_frame(&path)?;
        warn_non_finite(&path, &frame);
        let o = RenderOptions {
            time_s: Some(t),
            ..opts.clone()
        };
        let r = render_frame(renderer, &frame, obstacles, &o)?;
        write_and_report(&r, out, gpu)?;
    }
    Ok(())
}

/// Warns of each field of `frame` (read from `path`) that holds NaN or
/// infinite values: the picture of such a frame is not to be trusted.
fn warn_non_finite(path: &std::path::Path, frame: &glossa::mesh::vtu::Frame) {
    for field in frame.non_finite_fields() {
        eprintln!("glossa: warning: {}: {field}", path.display());
    }
}

/// Writes the image to `out` and says so, with its title and the adapter.
fn write_and_report(r: &Rendered, out: &Path, gpu: &Gpu) -> anyhow::Result<()> {
    write_png(&r.image, out)?;
    eprintln!(
        "glossa render: {} ({}, on {})",
        out.display(),
        r.info.title,
        gpu.adapter
    );
    Ok(())
}
