//! The command line, run as a user runs it.

mod common;

use std::process::Command;

fn glossa() -> Command {
    Command::new(env!("CARGO_BIN_EXE_glossa"))
}

#[test]
fn mesh_info_prints_counts_volume_and_quality() {
    let out = glossa().args(["mesh", "info", "coarse"]).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    for needle in [
        "nodes",
        "elements",
        "volume",
        "cm^3",
        "worst scaled Jacobian",
        "shortest edge (mm)",
        "edge ratio",
        "uniform:",
        "critical step",
        "step (us)",
        "limited by its",
        "GGP",
        "hyoid",
        "mandible",
    ] {
        assert!(text.contains(needle), "missing {needle} in:\n{text}");
    }
    let json = glossa()
        .args(["mesh", "info", "coarse", "--json"])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    let mesh = glossa::mesh::tongue::generate(glossa::mesh::tongue::Resolution::Coarse).mesh;
    assert_eq!(
        v["elements"].as_u64().unwrap() as usize,
        mesh.elements.len()
    );
    let share = v["quality"]["uniform_share"].as_f64().unwrap();
    assert!(share > 0.0 && share <= 1.0, "{share}");
    // The smallest critical step is the spread's minimum, and a cause is
    // named for it.
    let steps = &v["critical_step"];
    let worst = steps["worst"]["step_s"].as_f64().unwrap();
    assert_eq!(worst, steps["step_s"]["min"].as_f64().unwrap());
    assert!(worst > 0.0 && worst < steps["step_s"]["median"].as_f64().unwrap());
    let cause = steps["worst"]["limited_by"].as_str().unwrap();
    assert!(
        [
            "size",
            "bulk modulus",
            "shear modulus",
            "hourglass control",
            "fibre stiffness"
        ]
        .contains(&cause),
        "{cause}"
    );
    // An activation stiffens the fibres and shortens the steps.
    let active = glossa()
        .args(["mesh", "info", "coarse", "--json", "--activation", "0.5"])
        .output()
        .unwrap();
    let a: serde_json::Value = serde_json::from_slice(&active.stdout).unwrap();
    assert!(a["critical_step"]["step_s"]["min"].as_f64().unwrap() < worst);
    let bad = glossa()
        .args(["mesh", "info", "coarse", "--activation", "2"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--activation"));
}

/// The quick form on the coarse tongue: `muscle` at 0.1 for 5 ms, quiet,
/// into `out_dir`.
fn quick(muscle: &str, out_dir: &std::path::Path) -> Command {
    let mut cmd = glossa();
    cmd.args([
        "simulate",
        "--mesh",
        "coarse",
        "--muscle",
        muscle,
        "--activation",
        "0.1",
        "--duration",
        "0.005",
        "--quiet",
        "--out",
    ])
    .arg(out_dir);
    cmd
}

#[test]
fn quick_simulate_writes_its_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("run");
    let out = quick("SL", &out_dir).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out_dir.join("result.pvd").exists());
    assert!(out_dir.join("summary.json").exists());
    assert!(String::from_utf8_lossy(&out.stdout).contains("max displacement"));
}

/// On a machine without a desktop session, Mesa's Vulkan device-select
/// layer would print "error: XDG_RUNTIME_DIR is invalid or not set" while
/// the backend is chosen (where lavapipe or a GPU driver is installed, as
/// in CI); glossa turns the layer off there, so stderr has none of it.
#[test]
fn a_headless_run_prints_no_device_select_noise() {
    let dir = tempfile::tempdir().unwrap();
    let out = quick("SL", &dir.path().join("run"))
        .env_remove("XDG_RUNTIME_DIR")
        .env_remove("NODEVICE_SELECT")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(!err.contains("XDG_RUNTIME_DIR"), "{err}");
}

/// A shorter run into the folder of a longer one leaves only its own
/// frames, so that frames/ and result.pvd tell the same story; files that
/// are not frames stay.
#[test]
fn a_rerun_replaces_the_earlier_runs_frames() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("run");
    let frames = |d: &std::path::Path| {
        let mut names: Vec<String> = std::fs::read_dir(d.join("frames"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    };
    let long = quick("SL", &out_dir)
        .args(["--frame-interval", "0.001"])
        .output()
        .unwrap();
    assert!(
        long.status.success(),
        "{}",
        String::from_utf8_lossy(&long.stderr)
    );
    assert_eq!(frames(&out_dir).len(), 6, "{:?}", frames(&out_dir));
    std::fs::write(out_dir.join("frames/notes.txt"), "mine").unwrap();
    let short = quick("GGP", &out_dir)
        .args(["--frame-interval", "0.0025"])
        .output()
        .unwrap();
    assert!(
        short.status.success(),
        "{}",
        String::from_utf8_lossy(&short.stderr)
    );
    assert_eq!(
        frames(&out_dir),
        [
            "frame_0000.vtu",
            "frame_0001.vtu",
            "frame_0002.vtu",
            "notes.txt"
        ]
    );
    let pvd = glossa::mesh::vtu::read_pvd(&out_dir.join("result.pvd")).unwrap();
    assert_eq!(pvd.len(), 3);
}

/// Every file under `dir` (and its frames/) with its bytes.
fn files_of(dir: &std::path::Path) -> std::collections::BTreeMap<std::path::PathBuf, Vec<u8>> {
    let mut files = std::collections::BTreeMap::new();
    for d in [dir.to_path_buf(), dir.join("frames")] {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_file() {
                files.insert(p.clone(), std::fs::read(&p).unwrap());
            }
        }
    }
    files
}

/// Makes a folder refuse new files for as long as it lives: read-only, and
/// for root (whom permissions do not stop) immutable where the file system
/// allows it. `blocked` says whether it worked.
#[cfg(unix)]
struct Unwritable {
    dir: std::path::PathBuf,
    immutable: bool,
    blocked: bool,
}

#[cfg(unix)]
impl Unwritable {
    fn new(dir: &std::path::Path) -> Unwritable {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(dir, std::fs::Permissions::from_mode(0o555)).unwrap();
        let probe = dir.join("probe");
        let mut immutable = false;
        if std::fs::write(&probe, "").is_ok() {
            std::fs::remove_file(&probe).unwrap();
            immutable = Command::new("chattr")
                .arg("+i")
                .arg(dir)
                .status()
                .is_ok_and(|s| s.success());
        }
        let blocked = std::fs::write(&probe, "").is_err();
        Unwritable {
            dir: dir.to_path_buf(),
            immutable,
            blocked,
        }
    }
}

#[cfg(unix)]
impl Drop for Unwritable {
    fn drop(&mut self) {
        use std::os::unix::fs::PermissionsExt;
        if self.immutable {
            let _ = Command::new("chattr").arg("-i").arg(&self.dir).status();
        }
        let _ = std::fs::set_permissions(&self.dir, std::fs::Permissions::from_mode(0o755));
    }
}

/// A rerun that cannot write its files fails before it touches the earlier
/// run's: a folder that takes no new files (a permission error), or a
/// folder standing where result.pvd goes. The earlier frames, result.pvd
/// and summary stay as they were, byte for byte.
#[cfg(unix)]
#[test]
fn a_rerun_that_cannot_write_leaves_the_earlier_run_whole() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("run");
    let first = quick("SL", &out_dir)
        .args(["--frame-interval", "0.001"])
        .output()
        .unwrap();
    assert!(
        first.status.success(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let before = files_of(&out_dir);
    assert_eq!(before.len(), 8, "{:?}", before.keys());
    {
        let lock = Unwritable::new(&out_dir);
        if lock.blocked {
            let rerun = quick("GGP", &out_dir).output().unwrap();
            let err = String::from_utf8_lossy(&rerun.stderr);
            assert_eq!(rerun.status.code(), Some(1), "{err}");
            let folder = format!("{}: ", out_dir.display());
            assert!(err.contains(&folder) && !err.contains("probe"), "{err}");
            drop(lock);
            assert!(files_of(&out_dir) == before, "the earlier run was changed");
        } else {
            eprintln!("a folder cannot be made unwritable here: the read-only case is not run");
        }
    }
    let pvd = out_dir.join("result.pvd");
    let kept = std::fs::read(&pvd).unwrap();
    std::fs::remove_file(&pvd).unwrap();
    std::fs::create_dir_all(pvd.join("in_the_way")).unwrap();
    let before = files_of(&out_dir);
    let rerun = quick("GGP", &out_dir).output().unwrap();
    let err = String::from_utf8_lossy(&rerun.stderr);
    assert_eq!(rerun.status.code(), Some(1), "{err}");
    assert!(err.contains("result.pvd"), "{err}");
    assert!(files_of(&out_dir) == before, "the earlier run was changed");
    std::fs::remove_dir_all(&pvd).unwrap();
    std::fs::write(&pvd, kept).unwrap();
    for (_, f) in glossa::mesh::vtu::read_pvd(&pvd).unwrap() {
        glossa::mesh::vtu::read_frame(&f).unwrap();
    }
}

#[test]
fn quick_simulate_with_dynamics_takes_the_level_as_an_excitation() {
    let dir = tempfile::tempdir().unwrap();
    let run = |dynamics: bool| {
        let out_dir = dir.path().join(format!("run_{dynamics}"));
        let mut cmd = quick("GGP", &out_dir);
        if dynamics {
            cmd.arg("--dynamics");
        }
        let out = cmd.output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = std::fs::read_to_string(out_dir.join("summary.json")).unwrap();
        serde_json::from_str::<serde_json::Value>(&text).unwrap()
    };
    let plain = run(false);
    let with = run(true);
    assert!(plain["activation_dynamics"].is_null());
    assert_eq!(
        with["activation_dynamics"]["activation_time_constant_s"].as_f64(),
        Some(0.015)
    );
    // After 5 ms the activation has reached 28% of the level (1 - exp(-1/3)),
    // so the tongue has moved much less.
    let (a, b) = (
        plain["max_displacement_m"].as_f64().unwrap(),
        with["max_displacement_m"].as_f64().unwrap(),
    );
    assert!(b < 0.6 * a, "with dynamics {b} m, without {a} m");
    // With a scenario file, the table belongs in the file.
    let f = dir.path().join("s.toml");
    std::fs::write(&f, "[mesh]\nbuiltin = \"coarse\"\n").unwrap();
    let out = glossa()
        .arg("simulate")
        .arg(&f)
        .arg("--dynamics")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("[activation_dynamics]"));
}

#[test]
fn bad_input_is_a_clear_error_and_exit_code_one() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("bad.toml");
    std::fs::write(&f, "[solver]\nduration_s = -1.0\n").unwrap();
    let out = glossa().arg("simulate").arg(&f).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.toml:2") && err.contains("solver.duration_s"),
        "{err}"
    );
    let out = glossa()
        .args([
            "simulate",
            "--mesh",
            "coarse",
            "--muscle",
            "XYZ",
            "--duration",
            "0.01",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    // The quick form names the flag, not a line of a file the user never wrote.
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--muscle XYZ: unknown muscle 'XYZ'") && !err.contains("command line"),
        "{err}"
    );
    for (flag, value, says) in [
        (
            "--activation",
            "1.5",
            "--activation 1.5: level 1.5 is outside [0, 1]",
        ),
        ("--activation", "nan", "--activation NaN: not a number"),
        (
            "--duration",
            "-1",
            "--duration -1: -1 must be in (0, 1000] s",
        ),
        (
            "--frame-interval",
            "1e-9",
            "--frame-interval 1e-9: a frame every 1e-9 s over 0.5 s",
        ),
    ] {
        let out = glossa()
            .args(["simulate", "--mesh", "coarse", "--quiet"])
            .arg(format!("{flag}={value}"))
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(says), "{flag} {value}: {err}");
    }
    let out = glossa()
        .args(["mesh", "info", "/does/not/exist.inp"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    // The file once, its cause once.
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/does/not/exist.inp: cannot read"), "{err}");
    assert_eq!(err.matches("No such file or directory").count(), 1, "{err}");
}

/// Bad render flags are refused by name before any device is opened or any
/// file read.
#[test]
fn render_refuses_bad_flags_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let frame = dir.path().join("f.vtu");
    glossa::mesh::vtu::write_mesh(&glossa::mesh::block([1, 1, 1], [0.01; 3]), &frame).unwrap();
    let png = dir.path().join("f.png");
    for (flag, value, says) in [
        ("--range", "5:1", "--range '5:1': MIN must be below MAX"),
        ("--range", "a:b", "--range 'a:b' is not MIN:MAX"),
        ("--range", "nan:1", "--range 'nan:1' is not MIN:MAX"),
        ("--azimuth", "nan", "--azimuth NaN: not a finite number"),
        ("--elevation", "inf", "--elevation inf: not a finite number"),
        ("--time", "nan", "--time NaN: not a finite number"),
        ("--zoom", "inf", "--zoom inf: must be a finite number > 0"),
        ("--background", "#gggggg", "colour '#gggggg' is not #rrggbb"),
        ("--size", "10x10", "--size 10x10: 64x48 to 8192x8192"),
    ] {
        let out = glossa()
            .arg("render")
            .arg(&frame)
            .arg("--out")
            .arg(&png)
            .args(["--obstacles", "none"])
            .arg(format!("{flag}={value}"))
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1), "{flag} {value}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(says), "{flag} {value}: {err}");
        assert!(!png.exists(), "{flag} {value}: wrote a picture");
    }
}

#[test]
fn simulate_png_renders_every_frame() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("run");
    let pictures = dir.path().join("pictures");
    let out = glossa()
        .args([
            "simulate",
            "--mesh",
            "coarse",
            "--muscle",
            "SL",
            "--duration",
            "0.004",
            "--frame-interval",
            "0.002",
            "--quiet",
            "--out",
        ])
        .arg(&out_dir)
        .arg("--png")
        .arg(&pictures)
        .env("NODEVICE_SELECT", "1")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() && err.contains("mesa-vulkan-drivers") {
        common::skip_without_adapter("simulate_png_renders_every_frame", &err);
        return;
    }
    assert!(out.status.success(), "{err}");
    for k in 0..3 {
        let p = pictures.join(format!("frame_{k:04}.png"));
        let img = image::open(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert_eq!((img.width(), img.height()), (1600, 1200));
    }
}

/// `glossa figure chapter` end to end on the coarse tongue with short runs:
/// every figure, the GGP animation and the table with a row per muscle and
/// per supine case; then `--reuse` renders again without simulating.
#[test]
fn figure_chapter_writes_every_figure_and_the_table() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("figures");
    let run = |reuse: bool| {
        let mut cmd = glossa();
        cmd.args([
            "figure",
            "chapter",
            "--mesh",
            "coarse",
            "--duration",
            "0.01",
            "--gravity-duration",
            "0.01",
            "--panel",
            "160x120",
            "--out",
        ])
        .arg(&out_dir)
        .env("NODEVICE_SELECT", "1");
        if reuse {
            cmd.arg("--reuse");
        }
        cmd.output().unwrap()
    };
    let out = run(false);
    let err = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() && err.contains("mesa-vulkan-drivers") {
        common::skip_without_adapter("figure_chapter_writes_every_figure_and_the_table", &err);
        return;
    }
    assert!(out.status.success(), "{err}");
    for f in [
        "fig6_displacement.png",
        "fig7_von_mises_strain.png",
        "fig8_von_mises_stress.png",
        "fig9_supine_gravity.png",
    ] {
        let p = out_dir.join(f);
        let img = image::open(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        // Grids of 160x120 panels, at least two across and two down.
        assert!(
            img.width() >= 320 && img.height() >= 240,
            "{f}: {}x{}",
            img.width(),
            img.height()
        );
    }
    // The animation: frames of 3/4 of a panel, one per 50 ms of the run
    // and its first (the run is 10 ms: two frames).
    let gif = std::fs::File::open(out_dir.join("ggp_displacement.gif")).unwrap();
    let frames = image::AnimationDecoder::into_frames(
        image::codecs::gif::GifDecoder::new(std::io::BufReader::new(gif)).unwrap(),
    )
    .collect_frames()
    .unwrap();
    assert!(frames.len() >= 2, "{} frames", frames.len());
    assert_eq!(frames[0].buffer().dimensions(), (120, 90));
    let table = std::fs::read_to_string(out_dir.join("chapter_figures.md")).unwrap();
    for m in [
        "GGA", "GGM", "GGP", "STY", "HG", "VERT", "TRANS", "SL", "IL", "GH", "MH",
    ] {
        assert!(
            table.lines().any(|l| l.starts_with(&format!("| {m} "))),
            "no row for {m} in\n{table}"
        );
    }
    let supine_rows = table
        .lines()
        .filter(|l| l.starts_with("| C10/C20 = "))
        .count();
    assert_eq!(supine_rows, 4, "{table}");
    // Reuse: nothing is simulated again.
    let again = run(true);
    let err = String::from_utf8_lossy(&again.stderr);
    assert!(again.status.success(), "{err}");
    assert!(!err.contains("simulating"), "{err}");
    assert!(err.contains("reusing"), "{err}");
}

/// docs/parameters.md is what `glossa params` prints: the registry's own
/// table, kept current.
#[test]
fn the_parameter_table_in_docs_is_current() {
    let out = glossa().arg("params").output().unwrap();
    assert!(out.status.success());
    let printed = String::from_utf8(out.stdout).unwrap();
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/parameters.md");
    let written = std::fs::read_to_string(&path).unwrap();
    assert!(
        printed == written,
        "docs/parameters.md is not what `glossa params` prints: run `glossa params > docs/parameters.md`"
    );
    for key in [
        "material.c10_pa",
        "muscle.sigma_max_pa",
        "solver.time_step.safety",
        "sweep.batch_size",
    ] {
        assert!(printed.contains(key), "{key} is not in the table");
    }
}

/// `cmd`'s output, or a failure naming it when it is still running after
/// `secs` seconds (it is killed): an input that starts a run without end
/// fails the test instead of hanging it.
fn output_within(cmd: &mut Command, secs: u64) -> std::process::Output {
    let mut child = cmd
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed().as_secs() >= secs {
            child.kill().unwrap();
            let out = child.wait_with_output().unwrap();
            panic!(
                "{cmd:?} still running after {secs} s; stderr:\n{}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    child.wait_with_output().unwrap()
}

/// Writes `text` as `name` in `dir`.
fn scenario_file(dir: &std::path::Path, name: &str, text: &str) -> std::path::PathBuf {
    let f = dir.join(name);
    std::fs::write(&f, text).unwrap();
    f
}

/// `glossa calibrate` checks its output folder before the fit: a folder
/// that cannot be made is refused at once, with no fit reported.
#[test]
fn calibrate_checks_its_output_folder_before_the_fit() {
    let dir = tempfile::tempdir().unwrap();
    let not_a_folder = dir.path().join("file");
    std::fs::write(&not_a_folder, "").unwrap();
    let csv = dir.path().join("u.csv");
    let mut text = String::from("time_s,stretch,nominal_stress_pa\n");
    for k in 0..10 {
        let l = 1.0 - 0.02 * k as f64;
        text += &format!("{k},{l},{}\n", -600.0 * (1.0 - l));
    }
    std::fs::write(&csv, text).unwrap();
    let exp = scenario_file(
        dir.path(),
        "exp.toml",
        "[[dataset]]\nkind = \"uniaxial\"\nfile = \"u.csv\"\nnoise = 1\n\n[model]\nmaterial = \"yeoh\"\nfit = [\"c10\", \"c20\"]\n[model.start]\nc10 = 300.0\nc20 = 50.0\n",
    );
    let out = glossa()
        .arg("calibrate")
        .arg(&exp)
        .arg("--out")
        .arg(not_a_folder.join("report"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--out") && err.contains("cannot make the folder"),
        "{err}"
    );
    assert!(
        out.stdout.is_empty(),
        "the fit ran: {}",
        String::from_utf8_lossy(&out.stdout)
    );
}

/// A run that stops before it wrote anything (a fixed step above the
/// critical one, an unknown node set, a folder that cannot be made) says
/// so, instead of promising files that are not there.
#[test]
fn a_run_that_stops_before_writing_says_that_nothing_was_written() {
    let dir = tempfile::tempdir().unwrap();
    let not_a_folder = dir.path().join("file");
    std::fs::write(&not_a_folder, "").unwrap();
    let cases = [
        (
            "unstable.toml",
            "[mesh]\nbuiltin = \"coarse\"\n[solver.time_step]\nfixed_dt_s = 0.5\n".to_string(),
            "critical",
        ),
        (
            "unknown_set.toml",
            "[mesh]\nbuiltin = \"coarse\"\n[[boundary.fixed]]\nset = \"nope\"\n".to_string(),
            "nope",
        ),
        (
            "unwritable.toml",
            format!(
                "[mesh]\nbuiltin = \"coarse\"\n[solver]\nduration_s = 0.002\n[output]\ndir = \"{}\"\n",
                not_a_folder.join("run").display()
            ),
            "file/run",
        ),
    ];
    for (name, text, cause) in cases {
        let f = scenario_file(dir.path(), name, &text);
        let mut cmd = glossa();
        cmd.arg("simulate").arg(&f).arg("--quiet");
        if name != "unwritable.toml" {
            cmd.arg("--out")
                .arg(dir.path().join(name).with_extension("out"));
        }
        let out = output_within(&mut cmd, 120);
        assert_eq!(out.status.code(), Some(1), "{name}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("the run stopped before writing anything")
                && !err.contains("stays valid")
                && err.contains(cause),
            "{name}: {err}"
        );
    }
}

/// Inputs that would run without end (a picosecond step, a checkpoint every
/// picosecond with frames off, ten thousand threads) are refused before
/// anything runs, naming the value, the estimate and the limit; nothing is
/// written.
#[test]
fn inputs_that_would_run_without_end_are_refused_before_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("run");
    let dt = scenario_file(
        dir.path(),
        "dt.toml",
        &format!(
            "[mesh]\nbuiltin = \"coarse\"\n[solver.time_step]\nfixed_dt_s = 1e-12\n[output]\ndir = \"{}\"\n",
            out_dir.display()
        ),
    );
    let out = output_within(glossa().arg("simulate").arg(&dt).arg("--quiet"), 120);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("about 5.00e11 steps (0.5 s at the fixed step 1.000e-12 s), above the limit of 1e7; pass --allow-long"),
        "{err}"
    );
    assert!(err.contains("before writing anything"), "{err}");
    assert!(!out_dir.exists(), "the refused run made its folder");

    let frames_off = scenario_file(
        dir.path(),
        "frames_off.toml",
        "[mesh]\nbuiltin = \"coarse\"\n[output]\nframes = false\nframe_interval_s = 1e-12\n",
    );
    let out = output_within(
        glossa().arg("simulate").arg(&frames_off).arg("--quiet"),
        120,
    );
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("frames_off.toml:5: key 'output.frame_interval_s': a frame every 1e-12 s over 0.5 s is 5.000e11 frames"),
        "{err}"
    );

    for threads in ["10000", "100000"] {
        let out = output_within(
            quick("SL", &dir.path().join("threads")).args(["--threads", threads]),
            120,
        );
        assert_eq!(out.status.code(), Some(1), "--threads {threads}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(&format!("--threads {threads}: at most")) && err.contains("per core"),
            "{err}"
        );
    }
}

/// A tiny frame interval is named compactly, not as a 300-digit decimal.
#[test]
fn numbers_in_errors_are_short() {
    let dir = tempfile::tempdir().unwrap();
    let f = scenario_file(
        dir.path(),
        "tiny.toml",
        "[mesh]\nbuiltin = \"coarse\"\n[output]\nframe_interval_s = 1e-300\n",
    );
    let out = output_within(glossa().arg("simulate").arg(&f).arg("--quiet"), 60);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("a frame every 1e-300 s over 0.5 s") && err.len() < 300,
        "{err}"
    );
}

/// An empty scenario file is refused, not run as the full tongue for 0.5 s.
#[test]
fn an_empty_scenario_file_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let f = scenario_file(dir.path(), "empty.toml", "# nothing yet\n\n");
    let out = output_within(glossa().arg("simulate").arg(&f).arg("--quiet"), 60);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("empty.toml: the scenario file is empty"),
        "{err}"
    );
}

/// `mesh convert` onto a folder is refused before anything is written, and
/// leaves no temporary file.
#[test]
fn mesh_convert_onto_a_folder_is_refused_and_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("out.inp");
    std::fs::create_dir(&target).unwrap();
    let out = glossa()
        .args(["mesh", "convert", "coarse"])
        .arg(&target)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("out.inp: is a folder"), "{err}");
    let left: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(left, vec!["out.inp".to_string()]);
}

/// `glossa render RUN/result.pvd` from a folder other than the
/// repository's finds the obstacles the run used (kept in RUN/obstacles/).
#[test]
fn render_finds_the_runs_obstacles_from_any_folder() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("run");
    let out = quick("SL", &out_dir).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut kept: Vec<String> = std::fs::read_dir(out_dir.join("obstacles"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    kept.sort();
    assert_eq!(
        kept,
        [
            "mandible.obj",
            "palate.obj",
            "pharynx.obj",
            "upper_teeth.obj"
        ]
    );
    let elsewhere = tempfile::tempdir().unwrap();
    let png = dir.path().join("run.png");
    let out = glossa()
        .current_dir(elsewhere.path())
        .arg("render")
        .arg(out_dir.join("result.pvd"))
        .args(["--size", "320x240", "--out"])
        .arg(&png)
        .env("NODEVICE_SELECT", "1")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() && err.contains("mesa-vulkan-drivers") {
        common::skip_without_adapter("render_finds_the_runs_obstacles_from_any_folder", &err);
        return;
    }
    assert!(out.status.success(), "{err}");
    assert!(png.exists() && !err.contains("no obstacles drawn"), "{err}");
}

/// A whole run on the processor's widest lanes writes the frames of the
/// run element by element to the byte (GLOSSA_CPU_ISA = scalar), and the
/// same largest displacement: the lane pass computes each element's
/// forces to the bit, so the runs cannot drift apart.
#[test]
fn a_run_on_lanes_writes_the_frames_of_the_scalar_run_to_the_byte() {
    let dir = tempfile::tempdir().unwrap();
    let run = |isa: Option<&str>, name: &str| {
        let out_dir = dir.path().join(name);
        let mut cmd = glossa();
        cmd.args([
            "simulate",
            "--mesh",
            "coarse",
            "--muscle",
            "GGP",
            "--activation",
            "0.1",
            "--duration",
            "0.03",
            "--frame-interval",
            "0.01",
            "--quiet",
            "--out",
        ])
        .arg(&out_dir);
        match isa {
            Some(isa) => cmd.env("GLOSSA_CPU_ISA", isa),
            None => cmd.env_remove("GLOSSA_CPU_ISA"),
        };
        let out = cmd.output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let summary: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out_dir.join("summary.json")).unwrap()).unwrap();
        let mut files = files_of(&out_dir);
        files.retain(|p, _| p.file_name().unwrap() != "summary.json");
        (summary, files.into_values().collect::<Vec<_>>())
    };
    let (s_scalar, f_scalar) = run(Some("scalar"), "scalar");
    let (s_lanes, f_lanes) = run(None, "lanes");
    let backend = |s: &serde_json::Value| s["backend"].as_str().unwrap().to_string();
    assert!(
        backend(&s_scalar).contains("scalar lanes"),
        "{}",
        backend(&s_scalar)
    );
    let widest = glossa::simd::Isa::best_available().name();
    assert!(
        backend(&s_lanes).contains(&format!("{widest} lanes")),
        "{}",
        backend(&s_lanes)
    );
    assert!(f_scalar.len() >= 4, "frames written: {}", f_scalar.len());
    assert!(f_scalar == f_lanes, "the frames differ");
    assert_eq!(
        s_scalar["max_displacement_m"],
        s_lanes["max_displacement_m"]
    );
    assert_eq!(s_scalar["steps"], s_lanes["steps"]);
    // Each muscle's largest strain and stress, taken at every step by the
    // element pass (on the lanes, all of a register's elements at once).
    assert_eq!(s_scalar["muscles"], s_lanes["muscles"]);
    assert!(
        s_scalar["muscles"]["GGP"]["max_von_mises_stress_pa"]
            .as_f64()
            .unwrap()
            > 0.0
    );
    assert!(s_scalar["max_displacement_m"].as_f64().unwrap() > 1e-5);
}
