//! The command line, run as a user runs it.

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
    assert_eq!(
        v["elements"].as_u64().unwrap() as usize,
        glossa::mesh::tongue::generate(glossa::mesh::tongue::Resolution::Coarse)
            .mesh
            .elements
            .len()
    );
}

#[test]
fn quick_simulate_writes_its_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("run");
    let out = glossa()
        .args([
            "simulate",
            "--mesh",
            "coarse",
            "--muscle",
            "SL",
            "--activation",
            "0.1",
            "--duration",
            "0.005",
            "--quiet",
            "--out",
        ])
        .arg(&out_dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out_dir.join("result.pvd").exists());
    assert!(out_dir.join("summary.json").exists());
    assert!(String::from_utf8_lossy(&out.stdout).contains("max displacement"));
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
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown muscle 'XYZ'"));
    let out = glossa()
        .args(["mesh", "info", "/does/not/exist.inp"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/does/not/exist.inp"));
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
        println!("SKIPPED (no wgpu adapter): simulate_png_renders_every_frame: {err}");
        return;
    }
    assert!(out.status.success(), "{err}");
    for k in 0..3 {
        let p = pictures.join(format!("frame_{k:04}.png"));
        let img = image::open(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert_eq!((img.width(), img.height()), (1600, 1200));
    }
}
