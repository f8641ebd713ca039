//! The GPU driver itself: every compute pass compiled on the adapter under
//! valgrind's memcheck, which must find no invalid access. Mesa 22.3's
//! lavapipe (Debian 12's own) writes memory it has freed while compiling
//! some of glossa's passes; the heap it corrupts crashed one test binary in
//! five to twenty, at random, long after the compile (docs/gpu-lavapipe.md).
//! Under memcheck the same fault shows on every run.
//!
//! Needs `valgrind` (CI installs it) and a wgpu adapter; without either it
//! prints `SKIPPED` and returns, or fails under `GLOSSA_REQUIRE_ADAPTER=1`.

mod common;

use std::process::Command;

#[test]
fn every_pass_compiles_on_the_adapter_without_touching_freed_memory() {
    let name = "every_pass_compiles_on_the_adapter_without_touching_freed_memory";
    if common::gpu_context().is_none() {
        common::skip_without_adapter(name, "no adapter to compile on");
        return;
    }
    if Command::new("valgrind").arg("--version").output().is_err() {
        common::skip_without_adapter(name, "valgrind is not installed (apt-get install valgrind)");
        return;
    }
    let suppressions = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/valgrind.supp");
    let out = Command::new("valgrind")
        .args(["--error-exitcode=97", "--error-limit=no", "--num-callers=8"])
        .arg(format!("--suppressions={suppressions}"))
        .arg(env!("CARGO_BIN_EXE_glossa"))
        .args(["gpu", "--allow-software"])
        // A compile from Mesa's disk cache would not run the compiler.
        .env("MESA_SHADER_CACHE_DISABLE", "true")
        .output()
        .expect("valgrind runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "glossa gpu under memcheck: {}\n{stdout}\n{stderr}",
        out.status
    );
    assert!(stdout.contains("compute passes compiled"), "{stdout}");
    assert!(
        !stderr.contains("Invalid write") && !stderr.contains("Invalid read"),
        "{stderr}"
    );
}
