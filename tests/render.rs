//! The off-screen renderer: pixels of small known meshes, golden images, the
//! error without an adapter, atomic files and animations.
//!
//! Tests that find no wgpu adapter print `SKIPPED (no wgpu adapter): NAME`
//! and return: a skipped test is not a pass. CI installs lavapipe
//! (`apt-get install mesa-vulkan-drivers libvulkan1`) and sets
//! `GLOSSA_REQUIRE_ADAPTER=1`, under which a missing adapter fails them.
//! `GLOSSA_BLESS=1 cargo test --test render` rewrites the golden images in
//! tests/golden/ with the adapter that made them.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use glossa::mesh::vtu::Frame;
use glossa::render::colormap::{lut, lut_rgb8};
use glossa::render::{
    render_frame, write_png, FieldKind, Gpu, Highlight, RenderError, RenderOptions, Rendered,
    Renderer, Title, View,
};
use image::RgbaImage;

fn gpu(name: &str) -> Option<Gpu> {
    match Gpu::new() {
        Ok(g) => Some(g),
        Err(e) => {
            common::skip_without_adapter(name, &e.to_string());
            None
        }
    }
}

/// A block of hexahedra with its cells and no fields.
fn block_frame(n: [usize; 3], l: [f64; 3], origin: [f64; 3]) -> Frame {
    let m = glossa::mesh::block(n, l);
    Frame {
        points: m
            .nodes
            .iter()
            .map(|p| [p[0] + origin[0], p[1] + origin[1], p[2] + origin[2]])
            .collect(),
        cells: m.elements,
        point_data: BTreeMap::new(),
        cell_data: BTreeMap::new(),
    }
}

fn centroid(f: &Frame, e: usize) -> [f64; 3] {
    let mut c = [0.0; 3];
    for &n in &f.cells[e] {
        for k in 0..3 {
            c[k] += f.points[n as usize][k] / 8.0;
        }
    }
    c
}

fn cell_field(f: &mut Frame, name: &str, value: impl Fn([f64; 3]) -> f64) {
    let v = (0..f.cells.len()).map(|e| value(centroid(f, e))).collect();
    f.cell_data.insert(name.into(), (1, v));
}

fn merge(a: Frame, b: Frame) -> Frame {
    let off = a.points.len() as u32;
    let mut out = a;
    out.points.extend(b.points);
    out.cells.extend(b.cells.iter().map(|c| c.map(|n| n + off)));
    out
}

/// Flat colours, no text, no rest outline: pixels straight from the map.
fn plain(view: View, field: FieldKind) -> RenderOptions {
    RenderOptions {
        width: 320,
        height: 240,
        view,
        field,
        highlight: Highlight::None,
        show_rest: false,
        show_colorbar: false,
        show_obstacles: false,
        title: Title::None,
        lighting: false,
        ..RenderOptions::default()
    }
}

fn px(img: &RgbaImage, x: u32, y: u32) -> [u8; 3] {
    let p = img.get_pixel(x, y).0;
    [p[0], p[1], p[2]]
}

fn dist(a: [u8; 3], b: [u8; 3]) -> i32 {
    (0..3)
        .map(|k| (a[k] as i32 - b[k] as i32).abs())
        .max()
        .unwrap()
}

fn dump(name: &str, img: &RgbaImage) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("render");
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(format!("{name}.png"));
    write_png(img, &p).unwrap();
    p
}

fn render(gpu: &Gpu, frame: &Frame, opts: &RenderOptions) -> Rendered {
    let r = Renderer::new(gpu, opts.msaa).unwrap();
    render_frame(&r, frame, &[], opts).unwrap()
}

/// The pixel where a world point lands.
fn pixel_of(r: &Rendered, p: [f64; 3]) -> (u32, u32) {
    let q = r.info.projection.to_pixel(p, r.info.viewport);
    (q[0] as u32, q[1] as u32)
}

#[test]
fn background_where_nothing_is() {
    let Some(gpu) = gpu("background_where_nothing_is") else {
        return;
    };
    let mut f = block_frame([2, 2, 2], [1.0, 1.0, 1.0], [-0.5, -0.5, -0.5]);
    cell_field(&mut f, "activation", |c| c[2] + 0.5);
    // An odd width: 4 * 333 bytes per row is not a multiple of 256, so the
    // read-back padding must be stripped or the image shears.
    let opts = RenderOptions {
        width: 333,
        background: [10, 200, 30],
        ..plain(View::Front, FieldKind::Activation)
    };
    let r = render(&gpu, &f, &opts);
    let img = &r.image;
    for (x, y) in [(0, 0), (332, 0), (0, 239), (332, 239), (5, 120), (327, 120)] {
        assert_eq!(
            px(img, x, y),
            [10, 200, 30],
            "pixel ({x}, {y}) is not background"
        );
    }
    // The cube is centred: its coverage is left-right symmetric, row by row.
    let covered = |x: u32, y: u32| px(img, x, y) != [10, 200, 30];
    for y in (0..240).step_by(7) {
        let row: Vec<u32> = (0..333).filter(|&x| covered(x, y)).collect();
        if let (Some(a), Some(b)) = (row.first(), row.last()) {
            assert!(
                (*a as i64 + *b as i64 - 332).abs() <= 2,
                "row {y} spans {a}..{b}: sheared"
            );
        }
    }
    assert!(covered(166, 120), "the cube is not drawn");
}

#[test]
fn colour_bar_ends_match_the_field_extremes() {
    let Some(gpu) = gpu("colour_bar_ends_match_the_field_extremes") else {
        return;
    };
    let mut f = block_frame([4, 1, 1], [4.0, 1.0, 1.0], [-2.0, -0.5, -0.5]);
    // Stress from 1 kPa (x < -1.5) to 4 kPa (x > 1.5).
    cell_field(&mut f, "von_mises_stress", |c| 1000.0 * (c[0] + 2.5));
    let opts = RenderOptions {
        show_colorbar: true,
        title: Title::Text("bar".into()),
        ..plain(View::Lateral, FieldKind::VonMisesStress)
    };
    let r = render(&gpu, &f, &opts);
    assert_eq!(r.info.range, (1.0, 4.0));
    let bar = r.info.colorbar.expect("a colour bar");
    let table = lut();
    let top = px(&r.image, bar.x + bar.width / 2, bar.y);
    let bottom = px(&r.image, bar.x + bar.width / 2, bar.y + bar.height - 1);
    assert_eq!(top, lut_rgb8(&table, 1.0));
    assert_eq!(bottom, lut_rgb8(&table, 0.0));
    // The element with the largest value shows the bar's top colour, the
    // smallest the bottom colour (flat shading, the face looks at the camera).
    let (hx, hy) = pixel_of(&r, [1.5, -0.5, 0.0]);
    let (lx, ly) = pixel_of(&r, [-1.5, -0.5, 0.0]);
    let (hi, lo) = (px(&r.image, hx, hy), px(&r.image, lx, ly));
    if dist(hi, top) > 2 || dist(lo, bottom) > 2 {
        let p = dump("colour_bar", &r.image);
        panic!(
            "max {hi:?} vs bar top {top:?}, min {lo:?} vs bar bottom {bottom:?}; see {}",
            p.display()
        );
    }
}

#[test]
fn a_near_object_hides_a_far_one() {
    let Some(gpu) = gpu("a_near_object_hides_a_far_one") else {
        return;
    };
    // Lateral view: the camera looks along +y. The near block (y < 0,
    // value 0) is drawn before the far, larger one (y > 0, value 1).
    let far = block_frame([1, 1, 1], [2.0, 1.0, 2.0], [-1.0, 2.0, -1.0]);
    let near = block_frame([1, 1, 1], [1.0, 1.0, 1.0], [-0.5, -2.0, -0.5]);
    let mut f = merge(near, far);
    cell_field(&mut f, "activation", |c| if c[1] > 0.0 { 1.0 } else { 0.0 });
    let r = render(&gpu, &f, &plain(View::Lateral, FieldKind::Activation));
    let table = lut();
    let (cx, cy) = pixel_of(&r, [0.0, 0.0, 0.0]);
    let (ex, ey) = pixel_of(&r, [0.8, 0.0, 0.8]);
    let centre = px(&r.image, cx, cy);
    let edge = px(&r.image, ex, ey);
    if dist(centre, lut_rgb8(&table, 0.0)) > 2 || dist(edge, lut_rgb8(&table, 1.0)) > 2 {
        let p = dump("near_far", &r.image);
        panic!(
            "centre {centre:?} should be the near block's, edge {edge:?} the far one's; see {}",
            p.display()
        );
    }
}

#[test]
fn the_translucent_part_lets_the_opaque_muscle_show_through() {
    let Some(gpu) = gpu("the_translucent_part_lets_the_opaque_muscle_show_through") else {
        return;
    };
    let mut f = block_frame([3, 3, 3], [3.0, 3.0, 3.0], [-1.5, -1.5, -1.5]);
    let inner = |c: [f64; 3]| c.iter().all(|x| x.abs() < 0.6);
    cell_field(&mut f, "activation", |c| if inner(c) { 0.1 } else { 0.0 });
    cell_field(&mut f, "muscle_GGP", |c| if inner(c) { 1.0 } else { 0.0 });
    let table = lut();
    let (muscle_rgb, tissue_rgb) = (lut_rgb8(&table, 1.0), lut_rgb8(&table, 0.0));

    let all_opaque = render(&gpu, &f, &plain(View::Lateral, FieldKind::Activation));
    let opts = RenderOptions {
        highlight: Highlight::Auto,
        ..plain(View::Lateral, FieldKind::Activation)
    };
    let r = render(&gpu, &f, &opts);
    assert_eq!(r.info.muscle.as_ref().map(|m| m.0.as_str()), Some("GGP"));
    let (cx, cy) = pixel_of(&r, [0.0, 0.0, 0.0]);
    let (ox, oy) = pixel_of(&r, [1.2, 0.0, 1.2]);
    // Without the muscle highlighted the outside hides it.
    assert!(dist(px(&all_opaque.image, cx, cy), tissue_rgb) <= 2);
    // With it, the centre is mostly the muscle's colour, and the tissue
    // around it is a light wash of its own colour over the background.
    let centre = px(&r.image, cx, cy);
    let outside = px(&r.image, ox, oy);
    let ok = dist(centre, muscle_rgb) < dist(centre, tissue_rgb)
        && dist(centre, muscle_rgb) < 90
        && outside.iter().map(|&c| c as i32).sum::<i32>() > 3 * 150
        && outside != [255, 255, 255];
    if !ok {
        let p = dump("translucent", &r.image);
        panic!(
            "centre {centre:?} (muscle {muscle_rgb:?}), outside {outside:?}; see {}",
            p.display()
        );
    }
}

#[test]
fn the_sagittal_cut_shows_only_one_half() {
    let Some(gpu) = gpu("the_sagittal_cut_shows_only_one_half") else {
        return;
    };
    let mut f = block_frame([2, 4, 2], [2.0, 2.0, 1.0], [-1.0, -1.0, -0.5]);
    // The right half (y < 0) is taller, and has the low value.
    for p in &mut f.points {
        if p[1] < -0.1 {
            p[2] *= 2.0;
        }
    }
    cell_field(&mut f, "activation", |c| if c[1] > 0.0 { 1.0 } else { 0.0 });
    let table = lut();
    let sag = render(&gpu, &f, &plain(View::Sagittal, FieldKind::Activation));
    let lat = render(&gpu, &f, &plain(View::Lateral, FieldKind::Activation));
    let bg = [255, 255, 255];
    let covered = |img: &RgbaImage| -> Vec<[u8; 3]> {
        let mut v = Vec::new();
        for y in 0..img.height() {
            for x in 0..img.width() {
                let c = px(img, x, y);
                if c != bg {
                    v.push(c);
                }
            }
        }
        v
    };
    // Only the kept half's colour on the cut face (edge pixels blend with
    // the background, so count the clear ones).
    let s = covered(&sag.image);
    let purple = s
        .iter()
        .filter(|&&c| dist(c, lut_rgb8(&table, 0.0)) <= 8)
        .count();
    let yellow = s
        .iter()
        .filter(|&&c| dist(c, lut_rgb8(&table, 1.0)) <= 8)
        .count();
    // Uncut, the camera sees the tall right half (low value).
    let l = covered(&lat.image);
    let lat_purple = l
        .iter()
        .filter(|&&c| dist(c, lut_rgb8(&table, 0.0)) <= 8)
        .count();
    // The cut view's vertical extent is that of the left half: the top
    // of the image (above the left half's top, z = 0.5) stays empty.
    let (_, top_y) = pixel_of(&sag, [0.0, 0.5, 0.5]);
    let above: usize = (0..top_y.saturating_sub(3))
        .map(|y| (0..320).filter(|&x| px(&sag.image, x, y) != bg).count())
        .sum();
    if purple != 0 || yellow < 1000 || lat_purple < 1000 || above != 0 {
        let p = dump("sagittal", &sag.image);
        dump("sagittal_lateral", &lat.image);
        panic!(
            "cut: {yellow} kept-half pixels, {purple} of the cut-away half, {above} above the kept half; \
             uncut: {lat_purple} of the near half; see {}",
            p.display()
        );
    }
}

#[test]
fn renders_are_deterministic() {
    let Some(gpu) = gpu("renders_are_deterministic") else {
        return;
    };
    let f = tongue_frame();
    let opts = RenderOptions {
        width: 400,
        height: 300,
        ..RenderOptions::default()
    };
    let a = render(&gpu, &f, &opts);
    let b = render(&gpu, &f, &opts);
    assert!(a.image.as_raw() == b.image.as_raw(), "two renders differ");
}

/// A tongue-like dome defined here (not by the tongue generator, which other
/// work changes, so that the golden images only move when the renderer
/// does): 10 x 6 x 4 hexahedra over x in [-5, 5] cm, narrowing toward the
/// tip, arched on top; "GGP" is the mid-line fan of the posterior half.
fn toy_tongue() -> (glossa::mesh::Mesh, Vec<glossa::mesh::Obstacle>) {
    use std::f64::consts::PI;
    let mut m = glossa::mesh::block([10, 6, 4], [1.0, 1.0, 1.0]);
    let height = |s: f64| 0.012 + 0.02 * (PI * (0.15 + 0.7 * s)).sin();
    for p in &mut m.nodes {
        let (s, t, r) = (p[0], p[1], p[2]);
        let half_width = 0.025 * (1.0 - 0.5 * s * s);
        *p = [
            -0.05 + 0.1 * s,
            half_width * (2.0 * t - 1.0),
            r * height(s) * (1.0 - 0.3 * (2.0 * t - 1.0).powi(2)),
        ];
    }
    let ggp: Vec<u32> = (0..m.elements.len() as u32)
        .filter(|&e| {
            let c = m.element_centroid(e as usize);
            c[1].abs() < 0.006 && c[0] < 0.01
        })
        .collect();
    m.muscles.push(glossa::mesh::MuscleSet {
        name: glossa::muscle_names::MuscleName::parse("GGP").unwrap(),
        fibres: vec![[0.0, 0.0, 1.0]; ggp.len()],
        elements: ggp,
    });
    let grid_surface = |name: &str, f: &dyn Fn(f64, f64) -> [f64; 3]| {
        let n = 12u32;
        let mut vertices = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                vertices.push(f(i as f64 / n as f64, j as f64 / n as f64));
            }
        }
        let id = |i: u32, j: u32| i + (n + 1) * j;
        let mut triangles = Vec::new();
        for j in 0..n {
            for i in 0..n {
                triangles.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                triangles.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        glossa::mesh::Obstacle {
            name: name.into(),
            vertices,
            triangles,
            thickness: 0.01,
        }
    };
    let palate = grid_surface("palate", &|a, b| {
        [
            -0.04 + 0.09 * a,
            0.03 * (2.0 * b - 1.0),
            height(0.1 + 0.9 * a) + 0.006,
        ]
    });
    let pharynx = grid_surface("pharynx", &|a, b| {
        [-0.057, 0.03 * (2.0 * b - 1.0), -0.01 + 0.05 * a]
    });
    (m, vec![palate, pharynx])
}

/// The toy tongue with a made-up smooth displacement (up and forward,
/// growing toward the tip), activation in GGP and strain in it.
fn tongue_frame() -> Frame {
    let m = toy_tongue().0;
    let u: Vec<[f64; 3]> = m
        .nodes
        .iter()
        .map(|p| {
            let s = ((p[0] + 0.05) / 0.1).clamp(0.0, 1.0);
            [0.003 * s, 0.0, 0.004 * s * s]
        })
        .collect();
    let points = m
        .nodes
        .iter()
        .zip(&u)
        .map(|(p, d)| [p[0] + d[0], p[1] + d[1], p[2] + d[2]])
        .collect();
    let mut f = Frame {
        points,
        cells: m.elements.clone(),
        point_data: BTreeMap::new(),
        cell_data: BTreeMap::new(),
    };
    f.point_data.insert(
        "displacement".into(),
        (3, u.iter().flatten().copied().collect()),
    );
    let ggp = m.muscle("GGP").expect("GGP");
    let mut flags = vec![0.0; m.elements.len()];
    for &e in &ggp.elements {
        flags[e as usize] = 1.0;
    }
    for mu in &m.muscles {
        let mut fl = vec![0.0; m.elements.len()];
        for &e in &mu.elements {
            fl[e as usize] = 1.0;
        }
        f.cell_data.insert(format!("muscle_{}", mu.name), (1, fl));
    }
    f.cell_data.insert(
        "activation".into(),
        (1, flags.iter().map(|x| 0.1 * x).collect()),
    );
    f.cell_data.insert(
        "von_mises_strain".into(),
        (
            1,
            flags
                .iter()
                .enumerate()
                .map(|(e, x)| 0.2 * x + 0.01 * (e % 7) as f64)
                .collect(),
        ),
    );
    f
}

/// Compares with tests/golden/NAME.png: the mean absolute channel
/// difference must stay under 1.0 (of 255) and under 1% of the pixels may
/// differ by more than 48 in a channel (edges move by a pixel between
/// rasterisers). GLOSSA_BLESS=1 rewrites the image and its adapter note.
fn check_golden(name: &str, gpu: &Gpu, img: &RgbaImage) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden");
    let path = dir.join(format!("{name}.png"));
    let note = dir.join(format!("{name}.txt"));
    if std::env::var("GLOSSA_BLESS").is_ok_and(|v| v == "1") {
        std::fs::create_dir_all(&dir).unwrap();
        write_png(img, &path).unwrap();
        std::fs::write(
            &note,
            format!(
                "{name}.png was set on: {}\nmetric: mean |difference| <= 1.0 per channel, \
                 at most 1% of pixels off by more than 48\n",
                gpu.adapter
            ),
        )
        .unwrap();
        eprintln!("blessed {}", path.display());
        return;
    }
    let expected = image::open(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (GLOSSA_BLESS=1 makes it)", path.display()))
        .to_rgba8();
    let set_on = std::fs::read_to_string(&note).unwrap_or_default();
    let fail = |why: String| -> ! {
        let a = dump(&format!("{name}.actual"), img);
        let e = dump(&format!("{name}.expected"), &expected);
        panic!(
            "golden {name}: {why}\nadapter now: {}\n{set_on}actual {}, expected {}",
            gpu.adapter,
            a.display(),
            e.display()
        );
    };
    if expected.dimensions() != img.dimensions() {
        fail(format!(
            "size {:?} vs {:?}",
            img.dimensions(),
            expected.dimensions()
        ));
    }
    let mut sum = 0u64;
    let mut bad = 0usize;
    for (a, b) in img.pixels().zip(expected.pixels()) {
        let d = (0..3)
            .map(|k| (a.0[k] as i32 - b.0[k] as i32).unsigned_abs())
            .collect::<Vec<_>>();
        sum += d.iter().map(|&x| x as u64).sum::<u64>();
        if d.iter().any(|&x| x > 48) {
            bad += 1;
        }
    }
    let n = (img.width() * img.height()) as f64;
    let mean = sum as f64 / (3.0 * n);
    let frac = bad as f64 / n;
    if mean > 1.0 || frac > 0.01 {
        fail(format!(
            "mean difference {mean:.3}, {:.2}% of pixels off",
            100.0 * frac
        ));
    }
}

#[test]
fn golden_tongue_sagittal() {
    let Some(gpu) = gpu("golden_tongue_sagittal") else {
        return;
    };
    let opts = RenderOptions {
        width: 480,
        height: 360,
        time_s: Some(0.5),
        ..RenderOptions::default()
    };
    // With the obstacles: their mid-sagittal sections are drawn.
    let obstacles = toy_tongue().1;
    let renderer = Renderer::new(&gpu, opts.msaa).unwrap();
    let r = render_frame(&renderer, &tongue_frame(), &obstacles, &opts).unwrap();
    check_golden("tongue_sagittal", &gpu, &r.image);
}

#[test]
fn golden_tongue_oblique_strain() {
    let Some(gpu) = gpu("golden_tongue_oblique_strain") else {
        return;
    };
    let opts = RenderOptions {
        width: 480,
        height: 360,
        view: View::Oblique,
        field: FieldKind::VonMisesStrain,
        time_s: Some(0.5),
        ..RenderOptions::default()
    };
    let r = render(&gpu, &tongue_frame(), &opts);
    check_golden("tongue_oblique_strain", &gpu, &r.image);
}

#[test]
fn no_adapter_is_a_clear_error() {
    // No Metal on Linux: an instance with only that backend finds nothing.
    if !cfg!(target_os = "linux") {
        return;
    }
    match Gpu::with_backends(wgpu::Backends::METAL) {
        Err(e @ RenderError::NoAdapter { .. }) => {
            let msg = e.to_string();
            assert!(msg.contains("apt-get install mesa-vulkan-drivers"), "{msg}");
        }
        Err(e) => panic!("expected NoAdapter, got {e}"),
        Ok(_) => panic!("a Metal adapter on Linux?"),
    }
}

#[test]
fn the_cli_without_an_adapter_fails_and_writes_nothing() {
    if !cfg!(target_os = "linux") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let vtu = dir.path().join("f.vtu");
    let t = glossa::mesh::tongue::generate(glossa::mesh::tongue::Resolution::Coarse);
    let u = vec![0.0; 3 * t.mesh.nodes.len()];
    glossa::mesh::vtu::write_frame(
        &vtu,
        &t.mesh,
        &t.mesh.nodes,
        &[glossa::mesh::vtu::Field {
            name: "displacement",
            components: 3,
            values: &u,
        }],
        &[],
    )
    .unwrap();
    let png = dir.path().join("out.png");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_glossa"))
        .args([
            "render",
            vtu.to_str().unwrap(),
            "--obstacles",
            "none",
            "--out",
            png.to_str().unwrap(),
        ])
        .env("WGPU_BACKEND", "metal")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "render succeeded without an adapter");
    assert!(stderr.contains("mesa-vulkan-drivers"), "{stderr}");
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left.len(), 1, "files left: {left:?}");
}

#[test]
fn png_writes_are_atomic_and_gif_animations_have_every_frame() {
    let Some(gpu) = gpu("png_writes_are_atomic_and_gif_animations_have_every_frame") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let t = glossa::mesh::tongue::generate(glossa::mesh::tongue::Resolution::Coarse);
    let mut entries = Vec::new();
    for k in 0..3 {
        let s = k as f64 / 2.0;
        let u: Vec<f64> = t
            .mesh
            .nodes
            .iter()
            .flat_map(|_| [0.0, 0.0, 0.002 * s])
            .collect();
        let pos: Vec<[f64; 3]> = t
            .mesh
            .nodes
            .iter()
            .map(|p| [p[0], p[1], p[2] + 0.002 * s])
            .collect();
        let name = format!("f{k}.vtu");
        glossa::mesh::vtu::write_frame(
            &dir.path().join(&name),
            &t.mesh,
            &pos,
            &[glossa::mesh::vtu::Field {
                name: "displacement",
                components: 3,
                values: &u,
            }],
            &[],
        )
        .unwrap();
        entries.push((0.1 * k as f64, name));
    }
    let pvd = dir.path().join("run.pvd");
    glossa::mesh::vtu::write_pvd(&pvd, &entries).unwrap();
    let entries = glossa::mesh::vtu::read_pvd(&pvd).unwrap();
    let renderer = Renderer::new(&gpu, 4).unwrap();
    let frames = dir.path().join("frames");
    // Pictures of an earlier, longer series, and a file that is not one.
    std::fs::create_dir_all(&frames).unwrap();
    for k in 0..5 {
        std::fs::write(frames.join(format!("frame_{k:04}.png")), b"old").unwrap();
    }
    std::fs::write(frames.join("keep.png"), b"mine").unwrap();
    let gif = dir.path().join("run.gif");
    let opts = RenderOptions {
        width: 200,
        height: 150,
        ..RenderOptions::default()
    };
    let written = glossa::render::anim::render_series(
        &renderer,
        &entries,
        &t.obstacles,
        &opts,
        &glossa::render::anim::AnimationOutput {
            frames_dir: Some(frames.clone()),
            gif: Some(gif.clone()),
            gif_delay_ms: 0,
        },
    )
    .unwrap();
    assert_eq!(written.len(), 3);
    for p in &written {
        let img = image::open(p).unwrap();
        assert_eq!((img.width(), img.height()), (200, 150));
    }
    // The earlier series' frame_0003 and frame_0004 are gone, keep.png stays.
    let mut names: Vec<String> = std::fs::read_dir(&frames)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "frame_0000.png",
            "frame_0001.png",
            "frame_0002.png",
            "keep.png"
        ]
    );
    use image::AnimationDecoder;
    let dec = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(
        std::fs::File::open(&gif).unwrap(),
    ))
    .unwrap();
    assert_eq!(dec.into_frames().count(), 3);
    // No temporary files are left beside the outputs.
    for d in [dir.path(), frames.as_path()] {
        for e in std::fs::read_dir(d).unwrap() {
            let n = e.unwrap().file_name().to_string_lossy().into_owned();
            assert!(
                !n.contains(".tmp"),
                "temporary file {n} left in {}",
                d.display()
            );
        }
    }
}

#[test]
fn the_cli_renders_a_frame_with_the_shipped_obstacles() {
    let Some(_gpu) = gpu("the_cli_renders_a_frame_with_the_shipped_obstacles") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let vtu = dir.path().join("f.vtu");
    let t = glossa::mesh::tongue::generate(glossa::mesh::tongue::Resolution::Coarse);
    let u: Vec<f64> = t
        .mesh
        .nodes
        .iter()
        .flat_map(|p| [0.0, 0.0, 0.05 * (p[0] + 0.05)])
        .collect();
    let pos: Vec<[f64; 3]> = t
        .mesh
        .nodes
        .iter()
        .map(|p| [p[0], p[1], p[2] + 0.05 * (p[0] + 0.05)])
        .collect();
    glossa::mesh::vtu::write_frame(
        &vtu,
        &t.mesh,
        &pos,
        &[glossa::mesh::vtu::Field {
            name: "displacement",
            components: 3,
            values: &u,
        }],
        &[],
    )
    .unwrap();
    let meshes = Path::new(env!("CARGO_MANIFEST_DIR")).join("meshes");
    let png = dir.path().join("out.png");
    let args = [
        "--field",
        "displacement_z",
        "--view",
        "oblique",
        "--muscle",
        "SL",
        "--obstacles",
        meshes.to_str().unwrap(),
    ];
    cli_render_320x240(&vtu, &args, &png);
}

/// `glossa render VTU ARGS... --size 320x240 --out PNG` must succeed and
/// write a 320 x 240 picture.
fn cli_render_320x240(vtu: &Path, args: &[&str], png: &Path) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_glossa"))
        .arg("render")
        .arg(vtu)
        .args(args)
        .args(["--size", "320x240", "--out", png.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = image::open(png).unwrap();
    assert_eq!((img.width(), img.height()), (320, 240));
}

/// A run's frame carries the hourglass share, and `render` draws it.
#[test]
fn the_cli_renders_the_hourglass_share_of_a_run() {
    let Some(_gpu) = gpu("the_cli_renders_the_hourglass_share_of_a_run") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let mut s = glossa::scenario::Scenario::single_muscle("coarse", "GGA", 0.1, 0.01).unwrap();
    s.output.dir = dir.path().join("run");
    s.output.frame_interval_s = 0.01;
    glossa::run::simulate::run_scenario(&s, &glossa::run::Backend::Cpu, &mut |_| {}).unwrap();
    let vtu = s.output.dir.join("frames/frame_0001.vtu");
    let frame = glossa::mesh::vtu::read_frame(&vtu).unwrap();
    let share = FieldKind::HourglassShare.extract(&frame).unwrap();
    let glossa::render::Scalar::Cell(values) = share else {
        panic!("the hourglass share is a cell field");
    };
    assert!(values.iter().all(|v| (0.0..=100.0).contains(v)));
    assert!(values.iter().any(|&v| v > 1.0), "no element above 1 %");
    let png = dir.path().join("share.png");
    cli_render_320x240(&vtu, &["--field", "hourglass_share"], &png);
}

/// A series whose frame holds NaN displacements is drawn with a warning
/// that names the file, the field and the first point.
#[test]
fn a_series_with_non_finite_values_is_drawn_with_a_warning() {
    let Some(gpu) = gpu("a_series_with_non_finite_values_is_drawn_with_a_warning") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let t = glossa::mesh::tongue::generate(glossa::mesh::tongue::Resolution::Coarse);
    let mut entries = Vec::new();
    for k in 0..2 {
        let mut u = vec![0.0; 3 * t.mesh.nodes.len()];
        if k == 1 {
            u[3 * 4 + 2] = f64::NAN;
        }
        let name = format!("f{k}.vtu");
        glossa::mesh::vtu::write_frame(
            &dir.path().join(&name),
            &t.mesh,
            &t.mesh.nodes,
            &[glossa::mesh::vtu::Field {
                name: "displacement",
                components: 3,
                values: &u,
            }],
            &[],
        )
        .unwrap();
        entries.push((0.1 * k as f64, name));
    }
    let pvd = dir.path().join("run.pvd");
    glossa::mesh::vtu::write_pvd(&pvd, &entries).unwrap();
    let entries = glossa::mesh::vtu::read_pvd(&pvd).unwrap();
    let renderer = Renderer::new(&gpu, 1).unwrap();
    let mut warnings = Vec::new();
    let _ = glossa::render::anim::render_series_warning(
        &renderer,
        &entries,
        &[],
        &RenderOptions {
            width: 120,
            height: 90,
            ..RenderOptions::default()
        },
        &glossa::render::anim::AnimationOutput {
            frames_dir: Some(dir.path().join("frames")),
            gif: None,
            gif_delay_ms: 0,
        },
        &mut |w| warnings.push(w),
    );
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(
        warnings[0].contains("f1.vtu")
            && warnings[0].contains("displacement")
            && warnings[0].contains("point 4"),
        "{warnings:?}"
    );
}
