//! Animations of a run: every frame of a `.pvd` rendered with one colour
//! range (so that colours compare across frames), as a PNG sequence and/or
//! an animated GIF.

use std::path::{Path, PathBuf};

use image::RgbaImage;

use super::{render_frame, write_atomic, write_png, RenderError, RenderOptions, Renderer};
use crate::mesh::vtu::{read_frame, Frame};
use crate::mesh::Obstacle;

/// Where the frames go.
#[derive(Clone, Debug, Default)]
pub struct AnimationOutput {
    /// Writes `frame_0000.png`, ... here.
    pub frames_dir: Option<PathBuf>,
    /// Writes an animated GIF here.
    pub gif: Option<PathBuf>,
    /// Milliseconds per GIF frame (default: the run's own pace, clamped to
    /// 20..1000 ms per frame, when 0).
    pub gif_delay_ms: u32,
}

/// The colour range over all frames, display units.
pub fn series_range(frames: &[Frame], opts: &RenderOptions) -> Result<(f64, f64), RenderError> {
    let mut r: Option<(f64, f64)> = None;
    for f in frames {
        if let Some((a, b)) = opts.field.extract(f)?.range() {
            r = Some(match r {
                None => (a, b),
                Some((x, y)) => (x.min(a), y.max(b)),
            });
        }
    }
    let (a, b) = r.unwrap_or((0.0, 1.0));
    Ok(if b > a { (a, b) } else { (a, a + 1.0) })
}

/// Renders the `(time, file)` entries of a collection (as
/// `glossa::mesh::vtu::read_pvd` gives them) and writes what `out` asks for.
/// All frames are rendered before anything is written. Returns the PNG paths
/// written.
pub fn render_series(
    renderer: &Renderer,
    entries: &[(f64, PathBuf)],
    obstacles: &[Obstacle],
    opts: &RenderOptions,
    out: &AnimationOutput,
) -> Result<Vec<PathBuf>, RenderError> {
    render_series_warning(renderer, entries, obstacles, opts, out, &mut |_| {})
}

/// [`render_series`], telling `warn` of each frame's field that holds NaN
/// or infinite values ("FILE: field ...": its picture is not to be
/// trusted).
pub fn render_series_warning(
    renderer: &Renderer,
    entries: &[(f64, PathBuf)],
    obstacles: &[Obstacle],
    opts: &RenderOptions,
    out: &AnimationOutput,
    warn: &mut dyn FnMut(String),
) -> Result<Vec<PathBuf>, RenderError> {
    if entries.is_empty() {
        return Err(RenderError::Field("the collection has no frames".into()));
    }
    let frames: Vec<Frame> = entries
        .iter()
        .map(|(_, p)| read_frame(p))
        .collect::<Result<_, _>>()?;
    for ((_, path), frame) in entries.iter().zip(&frames) {
        for field in frame.non_finite_fields() {
            warn(format!("{}: {field}", path.display()));
        }
    }
    let range = match opts.range {
        Some(r) => r,
        None => series_range(&frames, opts)?,
    };
    let mut images = Vec::with_capacity(frames.len());
    for ((t, _), frame) in entries.iter().zip(&frames) {
        let o = RenderOptions {
            range: Some(range),
            time_s: Some(*t),
            ..opts.clone()
        };
        images.push(render_frame(renderer, frame, obstacles, &o)?.image);
    }
    let mut written = Vec::new();
    if let Some(dir) = &out.frames_dir {
        std::fs::create_dir_all(dir).map_err(super::io_err(dir))?;
        for (k, img) in images.iter().enumerate() {
            let p = dir.join(format!("frame_{k:04}.png"));
            write_png(img, &p)?;
            written.push(p);
        }
        // Pictures of an earlier, longer series beyond this one's.
        crate::output::remove_stale_frames(dir, "png", images.len()).map_err(super::io_err(dir))?;
    }
    if let Some(gif) = &out.gif {
        let delay = if out.gif_delay_ms > 0 {
            out.gif_delay_ms
        } else if entries.len() > 1 {
            let span = entries[entries.len() - 1].0 - entries[0].0;
            ((span / (entries.len() - 1) as f64 * 1e3).round() as u32).clamp(20, 1000)
        } else {
            100
        };
        write_gif(&images, delay, gif)?;
    }
    Ok(written)
}

/// Writes an endlessly looping GIF of the images, `delay_ms` per frame,
/// atomically.
pub fn write_gif(images: &[RgbaImage], delay_ms: u32, path: &Path) -> Result<(), RenderError> {
    use image::codecs::gif::{GifEncoder, Repeat};
    use image::{Delay, Frame as ImageFrame};
    let encode_err = |e: image::ImageError| RenderError::Encode {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let mut bytes = Vec::new();
    {
        // Speed 10 of 1..30: good palettes at a tenth of the slowest's time.
        let mut enc = GifEncoder::new_with_speed(&mut bytes, 10);
        enc.set_repeat(Repeat::Infinite).map_err(encode_err)?;
        for img in images {
            let frame = ImageFrame::from_parts(
                img.clone(),
                0,
                0,
                Delay::from_numer_denom_ms(delay_ms.max(10), 1),
            );
            enc.encode_frame(frame).map_err(encode_err)?;
        }
    }
    write_atomic(path, &bytes)
}
