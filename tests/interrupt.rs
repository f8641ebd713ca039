//! Runs and sweeps stopped at random moments, by SIGINT, SIGTERM and
//! SIGKILL, must leave folders a reader can trust: summary.json (a sweep's
//! manifest) parses and says running, completed, failed or interrupted;
//! every frame result.pvd lists exists; a completed run lists all its
//! frames; a caught signal leaves no temporary file and exits 128 + its
//! number; a sweep's rows are whole and `--resume` finishes it with each
//! pattern once. The delays come from a fixed seed (printed), so a failure
//! can be replayed.

#![cfg(unix)]

mod common;

use common::Rng;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus};
use std::time::{Duration, Instant};

const SEED: u64 = 0x5eed_2026_1217;
const SIGNALS: [(i32, &str); 3] = [
    (libc::SIGINT, "SIGINT"),
    (libc::SIGTERM, "SIGTERM"),
    (libc::SIGKILL, "SIGKILL"),
];

/// The quick form on the coarse tongue, 10 ms with a frame every 1 ms (11
/// frames), on the CPU, into `dir`.
fn simulate(dir: &Path) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_glossa"));
    cmd.args([
        "simulate",
        "--mesh",
        "coarse",
        "--muscle",
        "HG",
        "--activation",
        "0.1",
        "--duration",
        "0.01",
        "--frame-interval",
        "0.001",
        "--backend",
        "cpu",
        "--threads",
        "1",
        "--quiet",
        "--out",
    ])
    .arg(dir)
    .stdout(std::process::Stdio::null())
    .stderr(std::process::Stdio::null());
    cmd
}
const FRAMES: usize = 11;

/// Sends `signal` to `child` after `delay`, and waits for it.
fn kill_after(mut child: Child, delay: Duration, signal: i32) -> ExitStatus {
    let deadline = Instant::now() + delay;
    while Instant::now() < deadline {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        std::thread::sleep(Duration::from_millis(2).min(deadline - Instant::now()));
    }
    // SAFETY: kill(2) on our own child's id.
    unsafe {
        libc::kill(child.id() as i32, signal);
    }
    child.wait().unwrap()
}

/// The temporary files under `dir` (an atomic write cut short) of the
/// process `pid` (named `.NAME.PID-N.tmp`), or of any process.
fn temporaries(dir: &Path, pid: Option<u32>) -> Vec<PathBuf> {
    let mine = pid.map(|p| format!(".{p}-"));
    let mut found = Vec::new();
    for d in [dir.to_path_buf(), dir.join("frames")] {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries {
            let p = e.unwrap().path();
            let name = p.to_string_lossy();
            if name.ends_with(".tmp") && mine.as_ref().is_none_or(|m| name.contains(m.as_str())) {
                found.push(p);
            }
        }
    }
    found
}

/// What is wrong with the run folder `dir` after `signal` ended `status`.
/// `pid` is the run's process (None: no temporary file of any process may
/// be left).
fn run_folder_violations(
    dir: &Path,
    signal: i32,
    status: ExitStatus,
    pid: Option<u32>,
) -> Vec<String> {
    use std::os::unix::process::ExitStatusExt;
    let mut bad = Vec::new();
    let summary: serde_json::Value = match std::fs::read_to_string(dir.join("summary.json"))
        .map_err(|e| e.to_string())
        .and_then(|t| serde_json::from_str(&t).map_err(|e| e.to_string()))
    {
        Ok(v) => v,
        Err(e) => return vec![format!("summary.json: {e}")],
    };
    let state = summary["status"].as_str().unwrap_or("").to_string();
    if !["running", "completed", "failed", "interrupted"].contains(&state.as_str()) {
        bad.push(format!("status {state:?}"));
    }
    let pvd = match glossa::mesh::vtu::read_pvd(&dir.join("result.pvd")) {
        Ok(p) => p,
        Err(e) => return vec![format!("result.pvd: {e}")],
    };
    for (_, f) in &pvd {
        if !f.is_file() {
            bad.push(format!(
                "result.pvd lists {}, which is missing",
                f.display()
            ));
        }
    }
    let listed: Vec<PathBuf> = summary["frames"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|f| f.as_str())
                .map(|f| dir.join(f))
                .collect()
        })
        .unwrap_or_default();
    for f in &listed {
        if !f.is_file() {
            bad.push(format!(
                "summary.json lists {}, which is missing",
                f.display()
            ));
        }
    }
    let in_pvd: Vec<PathBuf> = pvd.iter().map(|(_, f)| f.clone()).collect();
    // While running, the summary may be a frame behind result.pvd.
    if !in_pvd.starts_with(&listed) || (state != "running" && in_pvd != listed) {
        bad.push(format!(
            "{state}: summary.json lists {} frames, result.pvd {}",
            listed.len(),
            in_pvd.len()
        ));
    }
    if state == "completed" && listed.len() != FRAMES {
        bad.push(format!(
            "completed with {} of {FRAMES} frames",
            listed.len()
        ));
    }
    // A caught signal lets the process finish its writes; a kill may cut
    // one short (the next run removes what it left).
    if signal != libc::SIGKILL {
        let tmp = temporaries(dir, pid);
        if !tmp.is_empty() {
            bad.push(format!("temporary files left: {tmp:?}"));
        }
        // Exit 0 (done first), 128 + the signal (caught), or death by the
        // signal before simulate had started (nothing written yet).
        let caught = status.code() == Some(128 + signal);
        if !(status.success() || caught || status.signal() == Some(signal)) {
            bad.push(format!("exit {status}"));
        }
        if state == "interrupted" && !caught {
            bad.push(format!("interrupted but exit {status}"));
        }
    }
    bad
}

#[test]
fn runs_stopped_at_random_moments_leave_a_folder_to_trust() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    // A completed run first: the folder is reused from then on, as a user
    // reruns into the same one.
    let first = simulate(&dir).status().unwrap();
    assert!(first.success(), "{first}");
    assert!(run_folder_violations(&dir, libc::SIGINT, first, None).is_empty());
    // Timed the second time, when the binary is in the page cache.
    let start = Instant::now();
    assert!(simulate(&dir).status().unwrap().success());
    let full = start.elapsed();
    println!(
        "seed {SEED:#x}, a whole run takes {:.2} s",
        full.as_secs_f64()
    );
    let mut rng = Rng(SEED);
    let budget = Duration::from_secs(45);
    let loop_start = Instant::now();
    let (mut tries, mut violations) = (0, Vec::new());
    let mut seen = std::collections::BTreeMap::<String, usize>::new();
    while tries < 36 && loop_start.elapsed() < budget {
        let (signal, name) = SIGNALS[tries % 3];
        // Anywhere from the start-up to a little past the end.
        let delay = full.mul_f64(1.1 * rng.unit());
        let child = simulate(&dir).spawn().unwrap();
        let pid = child.id();
        let status = kill_after(child, delay, signal);
        let bad = run_folder_violations(&dir, signal, status, Some(pid));
        let state = std::fs::read_to_string(dir.join("summary.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|v| v["status"].as_str().map(String::from))
            .unwrap_or_default();
        *seen.entry(format!("{name} -> {state}")).or_default() += 1;
        for b in bad {
            violations.push(format!(
                "try {tries} ({name} after {:.3} s): {b}",
                delay.as_secs_f64()
            ));
        }
        tries += 1;
    }
    println!("{tries} tries: {seen:?}");
    // A run after them all cleans up what the SIGKILLs left half-written.
    let last = simulate(&dir).status().unwrap();
    assert!(last.success(), "{last}");
    for b in run_folder_violations(&dir, libc::SIGINT, last, None) {
        violations.push(format!("the run after: {b}"));
    }
    assert!(tries >= 9, "only {tries} tries in {budget:?}");
    assert!(
        violations.is_empty(),
        "{} violations in {tries} tries (seed {SEED:#x}):\n{}",
        violations.len(),
        violations.join("\n")
    );
}

/// A sweep of eight patterns on the coarse tongue, 3 ms each, on the CPU,
/// resumed from whatever rows its folder holds.
fn sweep(file: &Path) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_glossa"));
    cmd.args(["sweep", "--resume", "--backend", "cpu", "--quiet"])
        .arg(file)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null());
    cmd
}
const PATTERNS: usize = 8;

/// What is wrong with the sweep folder `dir` after `signal` ended `status`.
fn sweep_folder_violations(
    dir: &Path,
    signal: i32,
    status: ExitStatus,
    pid: Option<u32>,
) -> Vec<String> {
    use std::os::unix::process::ExitStatusExt;
    let mut bad = Vec::new();
    let manifest = std::fs::read_to_string(dir.join("manifest.json"));
    let Ok(manifest) = manifest else {
        // Stopped before the sweep had started writing.
        if dir.join("rows.jsonl").exists() {
            bad.push("rows.jsonl without manifest.json".into());
        }
        return bad;
    };
    let manifest: serde_json::Value = match serde_json::from_str(&manifest) {
        Ok(v) => v,
        Err(e) => return vec![format!("manifest.json: {e}")],
    };
    let state = manifest["status"].as_str().unwrap_or("");
    if !["running", "completed", "failed", "interrupted"].contains(&state) {
        bad.push(format!("manifest status {state:?}"));
    }
    let text = std::fs::read_to_string(dir.join("rows.jsonl")).unwrap_or_default();
    let lines: Vec<&str> = text.lines().collect();
    let mut ids = std::collections::BTreeSet::new();
    for (i, l) in lines.iter().enumerate() {
        match serde_json::from_str::<serde_json::Value>(l) {
            Ok(row) => {
                if !ids.insert(row["pattern"].as_u64().unwrap_or(u64::MAX)) {
                    bad.push(format!("pattern {} twice", row["pattern"]));
                }
            }
            // Only a kill can cut the last row short.
            Err(_) if signal == libc::SIGKILL && i + 1 == lines.len() => {}
            Err(e) => bad.push(format!("rows.jsonl line {}: {e}", i + 1)),
        }
    }
    if state != "running" && manifest["rows_done"].as_u64() != Some(ids.len() as u64) {
        bad.push(format!(
            "{state}: manifest says {} rows, rows.jsonl holds {}",
            manifest["rows_done"],
            ids.len()
        ));
    }
    if state == "completed" && ids.len() != PATTERNS {
        bad.push(format!("completed with {} of {PATTERNS} rows", ids.len()));
    }
    // A caught signal lets the process finish its writes; a kill may cut
    // one short (the next run removes what it left).
    if signal != libc::SIGKILL {
        let tmp = temporaries(dir, pid);
        if !tmp.is_empty() {
            bad.push(format!("temporary files left: {tmp:?}"));
        }
        let caught = status.code() == Some(128 + signal);
        if !(status.success() || caught || status.signal() == Some(signal)) {
            bad.push(format!("exit {status}"));
        }
        if state == "interrupted" && !caught {
            bad.push(format!("interrupted but exit {status}"));
        }
    }
    bad
}

#[test]
fn sweeps_stopped_at_random_moments_resume_to_every_pattern_once() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("sweep");
    let file = tmp.path().join("sweep.toml");
    std::fs::write(
        &file,
        format!(
            "[mesh]\nbuiltin = \"coarse\"\n[solver]\nduration_s = 0.003\n\
             [patterns]\nkind = \"grid\"\nmuscles = [\"GGP\", \"HG\", \"SL\"]\nlevels = [0.05, 0.1]\n\
             [sweep]\ndir = \"{}\"\n",
            dir.display()
        ),
    )
    .unwrap();
    // How long the whole sweep takes, in a folder of its own.
    let timing = tmp.path().join("timing.toml");
    std::fs::write(
        &timing,
        std::fs::read_to_string(&file).unwrap().replace(
            &dir.display().to_string(),
            &tmp.path().join("t").display().to_string(),
        ),
    )
    .unwrap();
    let start = Instant::now();
    assert!(sweep(&timing).status().unwrap().success());
    let full = start.elapsed();
    println!(
        "seed {SEED:#x}, a whole sweep takes {:.2} s",
        full.as_secs_f64()
    );
    let mut rng = Rng(SEED ^ 1);
    let (budget, loop_start) = (Duration::from_secs(25), Instant::now());
    let (mut tries, mut violations) = (0, Vec::new());
    let mut seen = std::collections::BTreeMap::<String, usize>::new();
    while tries < 24 && loop_start.elapsed() < budget {
        let (signal, name) = SIGNALS[tries % 3];
        // Each try carries on from the rows the earlier ones left.
        let delay = full.mul_f64(0.5 * rng.unit());
        let child = sweep(&file).spawn().unwrap();
        let pid = child.id();
        let status = kill_after(child, delay, signal);
        let state = std::fs::read_to_string(dir.join("manifest.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|v| v["status"].as_str().map(String::from))
            .unwrap_or_default();
        *seen.entry(format!("{name} -> {state}")).or_default() += 1;
        for b in sweep_folder_violations(&dir, signal, status, Some(pid)) {
            violations.push(format!(
                "try {tries} ({name} after {:.3} s): {b}",
                delay.as_secs_f64()
            ));
        }
        if state == "completed" {
            // Done: the next tries start a new sweep.
            std::fs::remove_dir_all(&dir).unwrap();
        }
        tries += 1;
    }
    println!("{tries} tries: {seen:?}");
    let last = sweep(&file).status().unwrap();
    assert!(last.success(), "{last}");
    for b in sweep_folder_violations(&dir, libc::SIGINT, last, None) {
        violations.push(format!("the resumed sweep: {b}"));
    }
    let rows = glossa::sweep::read_rows(&dir.join("rows.jsonl")).unwrap();
    assert_eq!(rows.len(), PATTERNS, "each pattern once after --resume");
    assert!(tries >= 6, "only {tries} tries in {budget:?}");
    assert!(
        violations.is_empty(),
        "{} violations in {tries} tries (seed {SEED:#x}):\n{}",
        violations.len(),
        violations.join("\n")
    );
}
