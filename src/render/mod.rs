//! Off-screen rendering of result frames to images: no window, no display.
//!
//! A frame (`glossa::mesh::vtu::Frame`: deformed points, hexahedra, point
//! and cell fields) becomes triangles on the CPU ([`geometry`]): the
//! boundary faces of the mesh (faces used by one element), the boundary of
//! the highlighted muscle, and, for the sagittal view, the polygons where
//! the mid-sagittal plane y = 0 cuts the elements. They are drawn by a wgpu
//! render pipeline ([`gpu`], `shaders/render/mesh.wgsl`) into a 4x
//! multisampled texture, resolved, copied to a buffer (rows padded to 256
//! bytes and stripped) and read back. The colour bar, its ticks, units and
//! the title are then drawn on the CPU ([`text`], DejaVu Sans via ab_glyph).
//!
//! Transparency: the highlighted muscle is drawn opaque with depth writes,
//! then the rest of the tongue (and, in uncut views, the obstacles) as
//! translucent triangles sorted back to front along the view direction,
//! depth-tested against the opaque part but not writing depth. Sorting per
//! triangle is exact for the nearly convex shells drawn here and, unlike
//! weighted blended OIT, keeps the colours of the colour map readable.
//!
//! Determinism: the same frame and options give the same bytes on the same
//! adapter (stable sorts, no time-dependent state); other adapters differ in
//! the last bits of rasterisation, which is why the golden tests carry a
//! tolerance and the name of the adapter that set them.
//!
//! Errors: without any adapter every entry point fails with
//! [`RenderError::NoAdapter`], which says how to install one, before any
//! file is touched; images are written atomically ([`write_png`]).

pub mod anim;
pub mod camera;
pub mod colormap;
pub mod geometry;
pub mod gpu;
pub mod text;

use std::io;
use std::path::{Path, PathBuf};

use image::RgbaImage;

use crate::mesh::vtu::Frame;
use crate::mesh::{MeshError, Obstacle};
use crate::muscle_names::{MuscleName, Side};

pub use camera::{Camera, Projection, View};
pub use geometry::{ClipPlane, DrawList, Scalar};
pub use gpu::{AdapterDescription, Gpu, Rect, Renderer, INSTALL_HINT};

/// Everything rendering can fail with.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No GPU and no software driver: nothing can be drawn.
    #[error("no wgpu adapter found ({detail}): {INSTALL_HINT}")]
    NoAdapter { detail: String },
    #[error("GPU error: {0}")]
    Gpu(String),
    /// Options that cannot be honoured (size, range, camera).
    #[error("{0}")]
    Options(String),
    /// A field or muscle the frame does not have.
    #[error("{0}")]
    Field(String),
    #[error(transparent)]
    Mesh(#[from] MeshError),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: io::Error,
    },
    #[error("{path}: encoding the image: {message}")]
    Encode { path: PathBuf, message: String },
}

fn io_err(path: &Path) -> impl FnOnce(io::Error) -> RenderError + '_ {
    move |source| RenderError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The fields the renderer knows, with their display units.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FieldKind {
    /// |u|, mm (point field `displacement`).
    Displacement,
    /// u_x (anterior +), mm: the vertical of a supine subject.
    DisplacementX,
    /// u_y (left +), mm.
    DisplacementY,
    /// u_z (up +), mm.
    DisplacementZ,
    /// Von Mises equivalent strain, % (cell field `von_mises_strain`).
    VonMisesStrain,
    /// Von Mises stress, kPa (cell field `von_mises_stress`, Pa).
    VonMisesStress,
    /// Fibre stretch lambda, 1 (cell field `fibre_stretch`).
    FibreStretch,
    /// Muscle activation a, 1 (cell field `activation`).
    Activation,
    /// The hourglass springs' share of the element's strain energy, %
    /// (cell field `hourglass_share`, 0 to 1).
    HourglassShare,
}

impl FieldKind {
    pub const ALL: [FieldKind; 9] = [
        FieldKind::Displacement,
        FieldKind::DisplacementX,
        FieldKind::DisplacementY,
        FieldKind::DisplacementZ,
        FieldKind::VonMisesStrain,
        FieldKind::VonMisesStress,
        FieldKind::FibreStretch,
        FieldKind::Activation,
        FieldKind::HourglassShare,
    ];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            FieldKind::Displacement => "displacement",
            FieldKind::DisplacementX => "displacement_x",
            FieldKind::DisplacementY => "displacement_y",
            FieldKind::DisplacementZ => "displacement_z",
            FieldKind::VonMisesStrain => "von_mises_strain",
            FieldKind::VonMisesStress => "von_mises_stress",
            FieldKind::FibreStretch => "fibre_stretch",
            FieldKind::Activation => "activation",
            FieldKind::HourglassShare => "hourglass_share",
        }
    }

    pub fn parse(s: &str) -> Option<FieldKind> {
        FieldKind::ALL
            .into_iter()
            .find(|f| f.name().eq_ignore_ascii_case(s.trim()))
    }

    /// Words for the title.
    pub fn label(self) -> &'static str {
        match self {
            FieldKind::Displacement => "displacement",
            FieldKind::DisplacementX => "displacement along x",
            FieldKind::DisplacementY => "displacement along y",
            FieldKind::DisplacementZ => "vertical displacement",
            FieldKind::VonMisesStrain => "von Mises strain",
            FieldKind::VonMisesStress => "von Mises stress",
            FieldKind::FibreStretch => "fibre stretch",
            FieldKind::Activation => "activation",
            FieldKind::HourglassShare => "hourglass share of the strain energy",
        }
    }

    /// The unit shown on the colour bar.
    pub fn unit(self) -> &'static str {
        match self {
            FieldKind::Displacement
            | FieldKind::DisplacementX
            | FieldKind::DisplacementY
            | FieldKind::DisplacementZ => "mm",
            FieldKind::VonMisesStrain | FieldKind::HourglassShare => "%",
            FieldKind::VonMisesStress => "kPa",
            FieldKind::FibreStretch | FieldKind::Activation => "1",
        }
    }

    /// SI value to display unit.
    pub fn scale(self) -> f64 {
        match self {
            FieldKind::Displacement
            | FieldKind::DisplacementX
            | FieldKind::DisplacementY
            | FieldKind::DisplacementZ => 1e3,
            FieldKind::VonMisesStrain | FieldKind::HourglassShare => 100.0,
            FieldKind::VonMisesStress => 1e-3,
            FieldKind::FibreStretch | FieldKind::Activation => 1.0,
        }
    }

    /// The field's values in display units.
    pub fn extract(self, frame: &Frame) -> Result<Scalar, RenderError> {
        let s = self.scale();
        let missing = |name: &str| {
            let mut have: Vec<&str> = frame
                .point_data
                .keys()
                .chain(frame.cell_data.keys())
                .map(|k| k.as_str())
                .filter(|k| {
                    !k.starts_with("muscle_") && !k.starts_with("set_") && !k.starts_with("fibre_")
                })
                .collect();
            have.sort_unstable();
            RenderError::Field(format!(
                "the frame has no field '{name}' (it has: {})",
                have.join(", ")
            ))
        };
        let component = match self {
            FieldKind::Displacement => None,
            FieldKind::DisplacementX => Some(0),
            FieldKind::DisplacementY => Some(1),
            FieldKind::DisplacementZ => Some(2),
            _ => {
                let name = self.name();
                let values = |(n, v): &(usize, Vec<f64>)| -> Vec<f64> {
                    v.chunks_exact((*n).max(1))
                        .map(|c| {
                            s * c
                                .iter()
                                .map(|x| x * x)
                                .sum::<f64>()
                                .sqrt()
                                .copysign(if *n == 1 { c[0] } else { 1.0 })
                        })
                        .collect()
                };
                if let Some(d) = frame.cell_data.get(name) {
                    return Ok(Scalar::Cell(values(d)));
                }
                if let Some(d) = frame.point_data.get(name) {
                    return Ok(Scalar::Point(values(d)));
                }
                return Err(missing(name));
            }
        };
        let (n, v) = frame
            .point_data
            .get("displacement")
            .ok_or_else(|| missing("displacement"))?;
        if *n != 3 {
            return Err(RenderError::Field(format!(
                "the point field 'displacement' has {n} components, expected 3"
            )));
        }
        Ok(Scalar::Point(
            v.chunks_exact(3)
                .map(|u| match component {
                    None => s * (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt(),
                    Some(k) => s * u[k],
                })
                .collect(),
        ))
    }
}

impl std::str::FromStr for FieldKind {
    type Err = String;
    fn from_str(s: &str) -> Result<FieldKind, String> {
        FieldKind::parse(s).ok_or_else(|| {
            let names: Vec<&str> = FieldKind::ALL.iter().map(|f| f.name()).collect();
            format!("unknown field '{s}' (one of {})", names.join(", "))
        })
    }
}

/// Which muscle to draw opaque.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Highlight {
    /// The muscle with the highest mean activation in the frame, if any is
    /// active (cell field `activation`); else none.
    Auto,
    /// Everything opaque.
    None,
    /// This muscle (`GGP`, `STY`, `STY_L`...).
    Muscle(String),
}

/// The title line above the image.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Title {
    /// Muscle, activation, time and field, from the frame.
    Auto,
    None,
    Text(String),
}

/// What to draw and how.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderOptions {
    pub width: u32,
    pub height: u32,
    pub view: View,
    /// Replaces the view's camera (the cut still follows `view`).
    pub camera: Option<Camera>,
    /// RGB.
    pub background: [u8; 3],
    pub field: FieldKind,
    /// Colour map range in display units; the field's extremes when `None`.
    pub range: Option<(f64, f64)>,
    pub highlight: Highlight,
    /// Opacity of the part of the tongue that is not highlighted.
    pub tongue_alpha: f32,
    pub show_obstacles: bool,
    /// The rest shape (points - displacement) as a thin outline.
    pub show_rest: bool,
    pub show_colorbar: bool,
    pub title: Title,
    /// Simulated time of the frame, s, for the title.
    pub time_s: Option<f64>,
    /// Headlight shading (off: flat colours straight from the colour map).
    pub lighting: bool,
    /// MSAA samples, 1 or 4.
    pub msaa: u32,
    /// Text size relative to the default (1).
    pub text_scale: f32,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            width: 1600,
            height: 1200,
            view: View::Sagittal,
            camera: None,
            background: [255, 255, 255],
            field: FieldKind::Displacement,
            range: None,
            highlight: Highlight::Auto,
            tongue_alpha: 0.28,
            show_obstacles: true,
            show_rest: true,
            show_colorbar: true,
            title: Title::Auto,
            time_s: None,
            lighting: true,
            msaa: 4,
            text_scale: 1.0,
        }
    }
}

/// What a render produced besides the pixels, for callers and tests.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderInfo {
    /// The colour map's range, display units: the bar's bottom and top.
    pub range: (f64, f64),
    /// Where the 3-D view lies in the image.
    pub viewport: Rect,
    /// The colour bar's gradient (top = range.1, bottom = range.0).
    pub colorbar: Option<Rect>,
    /// The highlighted muscle and its mean activation.
    pub muscle: Option<(String, f64)>,
    pub title: String,
    pub projection: Projection,
    pub adapter: AdapterDescription,
}

/// An image and what went into it.
#[derive(Clone, Debug)]
pub struct Rendered {
    pub image: RgbaImage,
    pub info: RenderInfo,
}

/// Elements of a muscle: `muscle_<NAME>` flags, restricted to one side
/// (element centroid y > 0 for `_L`, < 0 for `_R`, at rest) when named.
pub fn muscle_mask(frame: &Frame, name: &str) -> Result<Vec<bool>, RenderError> {
    let m = MuscleName::parse(name).ok_or_else(|| {
        RenderError::Field(format!(
            "unknown muscle '{name}' (GGA, GGM, GGP, STY, HG, VERT, TRANS, SL, IL, GH, MH, with _L/_R for a side)"
        ))
    })?;
    let key = format!("muscle_{}", m.muscle);
    let (_, flags) = frame
        .cell_data
        .get(&key)
        .ok_or_else(|| RenderError::Field(format!("the frame has no membership array '{key}'")))?;
    let rest = rest_points(frame);
    Ok(frame
        .cells
        .iter()
        .zip(flags)
        .map(|(c, &f)| {
            if f == 0.0 {
                return false;
            }
            let y: f64 = c.iter().map(|&n| rest[n as usize][1]).sum::<f64>() / 8.0;
            match m.side {
                None => true,
                Some(Side::Left) => y > 0.0,
                Some(Side::Right) => y < 0.0,
            }
        })
        .collect())
}

/// The muscle with the highest mean activation (cell field `activation`)
/// and that activation, when one is above 1e-6.
pub fn active_muscle(frame: &Frame) -> Option<(String, f64)> {
    let (n, act) = frame.cell_data.get("activation")?;
    if *n != 1 {
        return None;
    }
    let mut best: Option<(String, f64)> = None;
    for (key, (_, flags)) in &frame.cell_data {
        let Some(name) = key.strip_prefix("muscle_") else {
            continue;
        };
        let (sum, count) = flags
            .iter()
            .zip(act)
            .filter(|(f, _)| **f != 0.0)
            .fold((0.0, 0usize), |(s, c), (_, a)| (s + a, c + 1));
        if count == 0 {
            continue;
        }
        let mean = sum / count as f64;
        if mean > 1e-6 && best.as_ref().is_none_or(|b| mean > b.1) {
            best = Some((name.to_string(), mean));
        }
    }
    best
}

/// Node positions at rest: points minus `displacement` (the points
/// themselves when the frame has no displacement).
pub fn rest_points(frame: &Frame) -> Vec<[f64; 3]> {
    match frame.point_data.get("displacement") {
        Some((3, u)) if u.len() == 3 * frame.points.len() => frame
            .points
            .iter()
            .zip(u.chunks_exact(3))
            .map(|(p, u)| [p[0] - u[0], p[1] - u[1], p[2] - u[2]])
            .collect(),
        _ => frame.points.clone(),
    }
}

/// The title [`Title::Auto`] makes.
pub fn auto_title(field: FieldKind, muscle: Option<&(String, f64)>, time_s: Option<f64>) -> String {
    let mut parts = Vec::new();
    if let Some((m, a)) = muscle {
        parts.push(format!("{m}, a = {a:.2}"));
    }
    if let Some(t) = time_s {
        parts.push(format!("t = {:.0} ms", t * 1e3));
    }
    let mut label = field.label().to_string();
    if parts.is_empty() {
        if let Some(c) = label.get_mut(0..1) {
            c.make_ascii_uppercase();
        }
        return label;
    }
    label.insert_str(0, ": ");
    parts.join(", ") + &label
}

/// Colours for the painted groups, RGBA in [0, 1].
const OBSTACLE_RGB: [f32; 3] = [0.74, 0.72, 0.68];
const SECTION_RGB: [f32; 3] = [0.42, 0.40, 0.37];
const REST_LINE_RGB: [u8; 3] = [25, 25, 25];
const TEXT_RGB: [u8; 3] = [20, 20, 20];

/// Renders one frame with the obstacles around it.
pub fn render_frame(
    renderer: &Renderer,
    frame: &Frame,
    obstacles: &[Obstacle],
    opts: &RenderOptions,
) -> Result<Rendered, RenderError> {
    check_frame_and_size(frame, opts)?;
    let scalar = opts.field.extract(frame)?;
    let range = colour_range(opts.range, &scalar)?;
    let Highlighted { muscle, mask } = Highlighted::new(frame, &opts.highlight)?;
    let title = frame_title(opts, muscle.as_ref());
    let layout = Layout::new(opts, !title.is_empty());

    let clip = opts.view.cuts().then(ClipPlane::mid_sagittal);
    let rest = rest_points(frame);
    let scene = Scene::new(
        frame,
        &rest,
        &scalar,
        mask.as_deref(),
        clip,
        obstacles,
        opts,
    );
    let projection = scene.fit_camera(frame, &rest, clip, opts, layout.viewport);
    let view = ViewSetup::new(&projection, clip, range);
    let mut image = draw_scene(
        renderer,
        &scene.list,
        &projection,
        &view,
        layout.viewport,
        opts,
    )?;
    if opts.show_rest && frame.point_data.contains_key("displacement") {
        draw_rest_outline(
            renderer,
            &mut image,
            frame,
            &rest,
            clip,
            &view,
            layout.viewport,
        )?;
    }

    let colorbar = if opts.show_colorbar {
        Some(draw_colorbar(
            &mut image,
            layout.viewport,
            range,
            opts.field,
            layout.text_scale,
        ))
    } else {
        None
    };
    if !title.is_empty() {
        layout.draw_title(&mut image, &title);
    }
    Ok(Rendered {
        image,
        info: RenderInfo {
            range,
            viewport: layout.viewport,
            colorbar,
            muscle,
            title,
            projection,
            adapter: renderer.adapter().clone(),
        },
    })
}

/// Refuses a frame without cells or with cells beyond its points, and an
/// image smaller than 64x48.
fn check_frame_and_size(frame: &Frame, opts: &RenderOptions) -> Result<(), RenderError> {
    if frame.cells.is_empty() {
        return Err(RenderError::Field("the frame has no cells".into()));
    }
    if frame
        .cells
        .iter()
        .flatten()
        .any(|&n| n as usize >= frame.points.len())
    {
        return Err(RenderError::Field(
            "the frame's cells refer to missing points".into(),
        ));
    }
    let (w, h) = (opts.width, opts.height);
    if w < 64 || h < 48 {
        return Err(RenderError::Options(format!(
            "image size {w}x{h} is too small (at least 64x48)"
        )));
    }
    Ok(())
}

/// The colour map's range, display units: the one asked for (which must be
/// finite and not empty), else the field's extremes (0..1 without values).
fn colour_range(asked: Option<(f64, f64)>, scalar: &Scalar) -> Result<(f64, f64), RenderError> {
    match asked {
        Some((a, b)) if a.is_finite() && b.is_finite() && b > a => Ok((a, b)),
        Some((a, b)) => Err(RenderError::Options(format!(
            "colour range {a}..{b} is empty or not finite"
        ))),
        None => Ok(scalar.range().unwrap_or((0.0, 1.0))),
    }
}

/// The highlighted muscle and its elements.
struct Highlighted {
    /// The muscle's name and mean activation (NaN for a named muscle when
    /// the frame has no activation).
    muscle: Option<(String, f64)>,
    mask: Option<Vec<bool>>,
}

impl Highlighted {
    /// The muscle the option names or picks; a muscle without elements in
    /// the frame is refused.
    fn new(frame: &Frame, highlight: &Highlight) -> Result<Highlighted, RenderError> {
        let muscle = match highlight {
            Highlight::None => None,
            Highlight::Auto => active_muscle(frame),
            Highlight::Muscle(name) => {
                let mask = muscle_mask(frame, name)?;
                let act = frame.cell_data.get("activation").and_then(|(n, a)| {
                    let (s, c) = a
                        .iter()
                        .zip(&mask)
                        .filter(|(_, m)| **m)
                        .fold((0.0, 0usize), |(s, c), (x, _)| (s + x, c + 1));
                    (*n == 1 && c > 0).then(|| s / c as f64)
                });
                Some((name.to_ascii_uppercase(), act.unwrap_or(f64::NAN)))
            }
        };
        let mask = match &muscle {
            Some((name, _)) => Some(muscle_mask(frame, name)?),
            None => None,
        };
        if mask.as_ref().is_some_and(|m| !m.iter().any(|&x| x)) {
            return Err(RenderError::Field(format!(
                "muscle {} has no elements in this frame",
                muscle.as_ref().map(|m| m.0.as_str()).unwrap_or("")
            )));
        }
        Ok(Highlighted { muscle, mask })
    }
}

/// The title line the options ask for.
fn frame_title(opts: &RenderOptions, muscle: Option<&(String, f64)>) -> String {
    match &opts.title {
        Title::None => String::new(),
        Title::Text(t) => t.clone(),
        Title::Auto => {
            let m = muscle.map(|(n, a)| (n.clone(), if a.is_finite() { *a } else { 0.0 }));
            auto_title(
                opts.field,
                m.as_ref().filter(|m| m.1 > 0.0).or(m.as_ref()),
                opts.time_s,
            )
        }
    }
}

/// Where things go in the image: a title strip on top, a colour bar strip on
/// the right, the 3-D view in the rest.
struct Layout {
    width: u32,
    /// Text size relative to the default, at least 0.2.
    text_scale: f32,
    /// Title text size, pixels.
    title_px: f32,
    /// Height of the title strip (0 without a title), pixels.
    title_h: u32,
    viewport: Rect,
}

impl Layout {
    fn new(opts: &RenderOptions, has_title: bool) -> Layout {
        let (w, h) = (opts.width, opts.height);
        let ts = opts.text_scale.max(0.2);
        let title_px = (h as f32 / 30.0 * ts).max(12.0);
        let title_h = if has_title {
            (title_px * 1.7) as u32
        } else {
            0
        };
        let bar_w = if opts.show_colorbar {
            (w as f32 * 0.15).max(90.0) as u32
        } else {
            0
        };
        let viewport = Rect {
            x: 0,
            y: title_h,
            width: w - bar_w.min(w / 2),
            height: h - title_h,
        };
        Layout {
            width: w,
            text_scale: ts,
            title_px,
            title_h,
            viewport,
        }
    }

    /// Draws the title centred in its strip.
    fn draw_title(&self, image: &mut RgbaImage, title: &str) {
        text::draw(
            image,
            title,
            self.width as f32 / 2.0,
            (self.title_h as f32 - self.title_px * 1.2) / 2.0,
            self.title_px,
            TEXT_RGB,
            text::Align::Centre,
        );
    }
}

/// The triangles of a frame's view, and the points the camera must hold.
struct Scene {
    list: DrawList,
    /// Points inside the depth range: the tongue, deformed and at rest, and
    /// (uncut) the obstacles.
    depth_points: Vec<[f64; 3]>,
    /// Points of the obstacles' sections near the tongue (cut views), framed
    /// with it.
    extra_frame: Vec<[f64; 3]>,
}

impl Scene {
    /// The tongue (the highlighted muscle opaque, the rest translucent) and,
    /// when shown, the obstacles: their sections in cut views, their
    /// translucent surfaces otherwise.
    fn new(
        frame: &Frame,
        rest: &[[f64; 3]],
        scalar: &Scalar,
        mask: Option<&[bool]>,
        clip: Option<ClipPlane>,
        obstacles: &[Obstacle],
        opts: &RenderOptions,
    ) -> Scene {
        use geometry::{mesh_draw_list, MeshPaint, Paint};
        let alpha = opts.tongue_alpha.clamp(0.0, 1.0);
        let paint = MeshPaint {
            opaque: Paint {
                color: [1.0, 1.0, 1.0, 1.0],
                field: true,
                lit: opts.lighting,
            },
            translucent: Paint {
                color: [1.0, 1.0, 1.0, alpha],
                field: true,
                lit: opts.lighting,
            },
        };
        let list = mesh_draw_list(
            &frame.points,
            &frame.cells,
            Some(scalar),
            mask,
            clip,
            &paint,
        );
        let mut scene = Scene {
            list,
            depth_points: frame.points.iter().chain(rest).copied().collect(),
            extra_frame: Vec::new(),
        };
        if opts.show_obstacles {
            match clip {
                Some(plane) => scene.add_obstacle_sections(obstacles, plane, &frame.points),
                None => scene.add_obstacle_surfaces(obstacles),
            }
        }
        scene
    }

    /// Cut views: the obstacles' own mid-sagittal sections, as ribbons in
    /// the cut plane just behind the tongue's cut face (the classic
    /// mid-sagittal contours of palate, teeth, mandible, pharynx). Ribbon
    /// points less than 10 % of the tongue's extent outside the box of its
    /// `points` are framed too.
    fn add_obstacle_sections(
        &mut self,
        obstacles: &[Obstacle],
        plane: ClipPlane,
        points: &[[f64; 3]],
    ) {
        use geometry::Paint;
        let (lo, hi) = bounds(points);
        let extent = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
        let paint = Paint {
            color: [SECTION_RGB[0], SECTION_RGB[1], SECTION_RGB[2], 1.0],
            field: false,
            lit: false,
        };
        let at_zero = ClipPlane {
            offset: 0.0,
            ..plane
        };
        let grow = 0.1 * extent;
        let near = |p: [f32; 3]| {
            (0..3).all(|k| (p[k] as f64) > lo[k] - grow && (p[k] as f64) < hi[k] + grow)
        };
        for o in obstacles {
            let ribbons = geometry::section_ribbons(
                &o.vertices,
                &o.triangles,
                at_zero,
                0.014 * extent,
                1.5e-7,
                &paint,
            );
            // Frame the sections near the tongue too (the pharyngeal
            // wall behind the root, the palate above the dorsum).
            self.extra_frame.extend(
                ribbons
                    .iter()
                    .flatten()
                    .map(|v| v.position)
                    .filter(|&p| near(p))
                    .map(|p| p.map(f64::from)),
            );
            self.list.opaque.extend(ribbons);
        }
    }

    /// Uncut views: the obstacles as translucent surfaces, inside the depth
    /// range.
    fn add_obstacle_surfaces(&mut self, obstacles: &[Obstacle]) {
        use geometry::{surface_triangles, Paint};
        let paint = Paint {
            color: [OBSTACLE_RGB[0], OBSTACLE_RGB[1], OBSTACLE_RGB[2], 0.15],
            field: false,
            lit: true,
        };
        for o in obstacles {
            self.depth_points.extend(o.vertices.iter().copied());
            self.list
                .translucent
                .extend(surface_triangles(&o.vertices, &o.triangles, &paint));
        }
    }

    /// The camera fitted to the tongue, deformed and at rest (the kept half
    /// when cut), with the obstacles inside the depth range.
    fn fit_camera(
        &self,
        frame: &Frame,
        rest: &[[f64; 3]],
        clip: Option<ClipPlane>,
        opts: &RenderOptions,
        viewport: Rect,
    ) -> Projection {
        let camera = opts.camera.unwrap_or_else(|| opts.view.camera());
        let keep = |p: &&[f64; 3]| clip.is_none_or(|c| c.distance(**p) >= -1e-3);
        let frame_pts: Vec<[f64; 3]> = frame
            .points
            .iter()
            .chain(rest)
            .filter(keep)
            .chain(&self.extra_frame)
            .copied()
            .collect();
        let aspect = viewport.width as f64 / viewport.height as f64;
        camera.fit(
            frame_pts.iter().copied(),
            self.depth_points.iter().copied(),
            aspect,
        )
    }
}

/// What the passes of a frame share: the camera matrix, the headlight
/// (pointing back along the view), the clip plane and the colour range.
struct ViewSetup {
    matrix: [[f32; 4]; 4],
    light: [f32; 3],
    clip: Option<([f64; 3], f64)>,
    range: (f64, f64),
}

impl ViewSetup {
    fn new(projection: &Projection, clip: Option<ClipPlane>, range: (f64, f64)) -> ViewSetup {
        ViewSetup {
            matrix: projection.matrix(),
            light: [
                -projection.forward[0] as f32,
                -projection.forward[1] as f32,
                -projection.forward[2] as f32,
            ],
            clip: clip.map(|c| (c.normal, c.offset)),
            range,
        }
    }

    /// The uniforms with the given ambient and diffuse light.
    fn uniforms(&self, ambient: f32, diffuse: f32) -> gpu::Uniforms {
        gpu::uniforms(
            self.matrix,
            self.light,
            self.clip,
            self.range,
            ambient,
            diffuse,
        )
    }
}

/// Draws the scene's triangles (translucent ones sorted by their mean depth)
/// into an image of the options' size and background.
fn draw_scene(
    renderer: &Renderer,
    list: &DrawList,
    projection: &Projection,
    view: &ViewSetup,
    viewport: Rect,
    opts: &RenderOptions,
) -> Result<RgbaImage, RenderError> {
    let (w, h) = (opts.width, opts.height);
    let depth_of = |t: &[geometry::Vertex; 3]| -> f64 {
        t.iter()
            .map(|v| {
                projection.depth_of([
                    v.position[0] as f64,
                    v.position[1] as f64,
                    v.position[2] as f64,
                ])
            })
            .sum::<f64>()
            / 3.0
    };
    let pass = gpu::Pass {
        list,
        uniforms: view.uniforms(0.55, 0.45),
        viewport,
        depth_of: &depth_of,
    };
    let pixels = renderer.draw(w, h, opts.background, &[pass])?;
    RgbaImage::from_raw(w, h, pixels)
        .ok_or_else(|| RenderError::Gpu("read back a buffer of the wrong size".into()))
}

/// The rest outline: the silhouette of the rest shape (same cut), drawn as a
/// thin dark line over the image.
fn draw_rest_outline(
    renderer: &Renderer,
    image: &mut RgbaImage,
    frame: &Frame,
    rest: &[[f64; 3]],
    clip: Option<ClipPlane>,
    view: &ViewSetup,
    viewport: Rect,
) -> Result<(), RenderError> {
    use geometry::{mesh_draw_list, MeshPaint, Paint};
    let (w, h) = (image.width(), image.height());
    let white = Paint {
        color: [1.0, 1.0, 1.0, 1.0],
        field: false,
        lit: false,
    };
    let rest_list = mesh_draw_list(
        rest,
        &frame.cells,
        None,
        None,
        clip,
        &MeshPaint {
            opaque: white,
            translucent: white,
        },
    );
    let none = |_: &[geometry::Vertex; 3]| 0.0;
    let pass = gpu::Pass {
        list: &rest_list,
        uniforms: view.uniforms(1.0, 0.0),
        viewport,
        depth_of: &none,
    };
    let mask = renderer.draw(w, h, [0, 0, 0], &[pass])?;
    let radius = ((h as f32 / 700.0).round() as i32).max(1);
    draw_outline(image, &mask, viewport, radius, REST_LINE_RGB);
    Ok(())
}

fn bounds(points: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

/// Paints pixels of `mask` (RGBA, lit where R > 127) that have an unlit
/// pixel within `radius`, inside `vp`.
fn draw_outline(img: &mut RgbaImage, mask: &[u8], vp: Rect, radius: i32, rgb: [u8; 3]) {
    let w = img.width() as i32;
    let on = |x: i32, y: i32| -> bool {
        if x < vp.x as i32
            || y < vp.y as i32
            || x >= (vp.x + vp.width) as i32
            || y >= (vp.y + vp.height) as i32
        {
            return false;
        }
        mask[4 * (y * w + x) as usize] > 127
    };
    for y in vp.y as i32..(vp.y + vp.height) as i32 {
        for x in vp.x as i32..(vp.x + vp.width) as i32 {
            if !on(x, y) {
                continue;
            }
            let edge =
                (-radius..=radius).any(|dy| (-radius..=radius).any(|dx| !on(x + dx, y + dy)));
            if edge {
                let p = img.get_pixel_mut(x as u32, y as u32);
                p.0 = [rgb[0], rgb[1], rgb[2], 255];
            }
        }
    }
}

/// Tick values: a 1-2-5 step giving about five ticks inside [lo, hi].
pub fn nice_ticks(lo: f64, hi: f64) -> (Vec<f64>, f64) {
    let span = hi - lo;
    if !(span > 0.0) || !span.is_finite() {
        return (vec![lo], 1.0);
    }
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .into_iter()
        .map(|m| m * mag)
        .find(|s| span / s <= 6.0)
        .unwrap_or(10.0 * mag);
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    ((first..=last).map(|k| k as f64 * step).collect(), step)
}

/// Formats a value with as many decimals as the tick step needs.
pub fn format_tick(v: f64, step: f64) -> String {
    let mut decimals = 0usize;
    while decimals < 6 {
        let scaled = step * 10f64.powi(decimals as i32);
        if (scaled - scaled.round()).abs() <= 1e-6 * scaled.abs().max(1.0) {
            break;
        }
        decimals += 1;
    }
    let v = if v.abs() < step * 1e-9 { 0.0 } else { v };
    format!("{v:.decimals$}")
}

fn format_extreme(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 10.0 {
        format!("{v:.1}")
    } else if a >= 0.1 {
        format!("{v:.2}")
    } else {
        format!("{v:.3}")
    }
}

/// Draws the vertical colour bar right of the viewport: the gradient from
/// the shared table, tick marks and labels, the unit above and the
/// extremes below. Returns the gradient's rectangle.
fn draw_colorbar(
    img: &mut RgbaImage,
    vp: Rect,
    range: (f64, f64),
    field: FieldKind,
    ts: f32,
) -> Rect {
    let (w, h) = (img.width(), img.height());
    let strip_x = vp.x + vp.width;
    let strip_w = w - strip_x;
    let px = (h as f32 / 40.0 * ts).max(11.0);
    let bar = Rect {
        x: strip_x + (strip_w as f32 * 0.12) as u32,
        y: vp.y + (vp.height as f32 * 0.14) as u32,
        width: ((strip_w as f32 * 0.16) as u32).max(10),
        height: (vp.height as f32 * 0.68) as u32,
    };
    let table = colormap::lut();
    for y in 0..bar.height {
        let t = 1.0 - y as f64 / (bar.height - 1).max(1) as f64;
        let c = colormap::lut_rgb8(&table, t);
        for x in 0..bar.width {
            img.put_pixel(bar.x + x, bar.y + y, image::Rgba([c[0], c[1], c[2], 255]));
        }
    }
    // Frame.
    let dark = image::Rgba([TEXT_RGB[0], TEXT_RGB[1], TEXT_RGB[2], 255]);
    for x in bar.x.saturating_sub(1)..=bar.x + bar.width {
        img.put_pixel(x, bar.y.saturating_sub(1), dark);
        img.put_pixel(x, bar.y + bar.height, dark);
    }
    for y in bar.y.saturating_sub(1)..=bar.y + bar.height {
        img.put_pixel(bar.x.saturating_sub(1), y, dark);
        img.put_pixel(bar.x + bar.width, y, dark);
    }
    let (lo, hi) = range;
    let (ticks, step) = nice_ticks(lo, hi);
    let tick_len = (bar.width / 3).max(4);
    for v in ticks {
        let t = if hi > lo { (v - lo) / (hi - lo) } else { 0.0 };
        let y = bar.y as f64 + (1.0 - t) * (bar.height - 1) as f64;
        let y = y.round() as u32;
        for x in bar.x + bar.width..bar.x + bar.width + tick_len {
            if x < w {
                img.put_pixel(x, y, dark);
            }
        }
        text::draw(
            img,
            &format_tick(v, step),
            (bar.x + bar.width + tick_len + 4) as f32,
            y as f32 - 0.6 * px,
            px,
            TEXT_RGB,
            text::Align::Left,
        );
    }
    // Unit above, extremes below.
    let cx = bar.x as f32 + bar.width as f32 / 2.0;
    text::draw(
        img,
        field.unit(),
        cx,
        bar.y as f32 - 2.2 * px,
        px * 1.1,
        TEXT_RGB,
        text::Align::Centre,
    );
    let small = px * 0.85;
    let left = bar.x as f32 - 2.0;
    text::draw(
        img,
        &format!("max {}", format_extreme(hi)),
        left,
        (bar.y + bar.height) as f32 + 0.6 * px,
        small,
        TEXT_RGB,
        text::Align::Left,
    );
    text::draw(
        img,
        &format!("min {}", format_extreme(lo)),
        left,
        (bar.y + bar.height) as f32 + 1.8 * px,
        small,
        TEXT_RGB,
        text::Align::Left,
    );
    bar
}

/// Encodes `img` as PNG and writes it atomically: a temporary file in the
/// same directory, then a rename, so a reader never sees a partial image.
pub fn write_png(img: &RgbaImage, path: &Path) -> Result<(), RenderError> {
    use image::ImageEncoder;
    let mut bytes = Vec::new();
    image::codecs::png::PngEncoder::new(&mut bytes)
        .write_image(
            img.as_raw(),
            img.width(),
            img.height(),
            image::ExtendedColorType::Rgba8,
        )
        .map_err(|e| RenderError::Encode {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
    write_atomic(path, &bytes)
}

/// Writes bytes to `path` through a temporary sibling and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), RenderError> {
    use std::io::Write;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .ok_or_else(|| RenderError::Options(format!("{}: not a file name", path.display())))?;
    let tmp = dir.join(format!(
        ".{}.tmp-{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(io_err(path)(e));
    }
    Ok(())
}

/// Lays images out in a grid (row-major, `cols` wide) on `background`;
/// cells take the size of the largest image.
pub fn grid(images: &[RgbaImage], cols: u32, background: [u8; 3]) -> RgbaImage {
    let cols = cols.max(1);
    let cw = images.iter().map(|i| i.width()).max().unwrap_or(1);
    let ch = images.iter().map(|i| i.height()).max().unwrap_or(1);
    let rows = (images.len() as u32).div_ceil(cols).max(1);
    let mut out = RgbaImage::from_pixel(
        cw * cols,
        ch * rows,
        image::Rgba([background[0], background[1], background[2], 255]),
    );
    for (k, img) in images.iter().enumerate() {
        let (c, r) = (k as u32 % cols, k as u32 / cols);
        image::imageops::overlay(&mut out, img, (c * cw) as i64, (r * ch) as i64);
    }
    out
}

/// Draws a panel label ("(a) GGP") in the top-left corner.
pub fn label_panel(img: &mut RgbaImage, label: &str, px: f32) {
    text::draw(
        img,
        label,
        px * 0.5,
        px * 0.3,
        px,
        TEXT_RGB,
        text::Align::Left,
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_inside_the_range() {
        let (t, step) = nice_ticks(0.0, 4.96);
        assert_eq!(step, 1.0);
        assert_eq!(t, vec![0.0, 1.0, 2.0, 3.0, 4.0]);
        let (t, step) = nice_ticks(-4.42, 0.0);
        assert_eq!(step, 1.0);
        assert_eq!(t.first().copied(), Some(-4.0));
        assert_eq!(format_tick(2.5, 2.5), "2.5");
        assert_eq!(format_tick(0.05, 0.05), "0.05");
        assert_eq!(format_tick(10.0, 5.0), "10");
    }

    #[test]
    fn auto_title_names_muscle_activation_time_and_field() {
        let t = auto_title(
            FieldKind::VonMisesStress,
            Some(&("STY".into(), 0.1)),
            Some(0.5),
        );
        assert_eq!(t, "STY, a = 0.10, t = 500 ms: von Mises stress");
        assert_eq!(
            auto_title(FieldKind::Displacement, None, None),
            "Displacement"
        );
    }
}
