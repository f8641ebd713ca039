//! Validates every WGSL shader under shaders/ with naga, so that a broken
//! shader fails the build (with naga's annotated message) instead of the
//! first run.
//!
//! The compute passes (`element_forces`, `node_update`, `stable_time_step`,
//! `element_outputs`) are validated as the GPU backend loads them: each
//! with `shaders/common.wgsl` in front (see `src/backend/gpu/shaders.rs`).
//! Every other `*.wgsl` (the renderer's `render_*.wgsl`) is validated as a
//! module of its own.

use std::path::Path;

/// The passes that are concatenated after common.wgsl (keep in sync with
/// src/backend/gpu/shaders.rs).
const PASSES: [&str; 4] = [
    "element_forces",
    "node_update",
    "stable_time_step",
    "element_outputs",
];
const COMMON: &str = "common";

fn validate(label: &str, source: &str) -> Result<(), String> {
    let module = naga::front::wgsl::parse_str(source)
        .map_err(|e| e.emit_to_string_with_path(source, label))?;
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::empty(),
    )
    .validate(&module)
    .map_err(|e| e.emit_to_string_with_path(source, label))?;
    Ok(())
}

fn main() {
    let dir = Path::new("shaders");
    println!("cargo:rerun-if-changed=shaders");
    println!("cargo:rerun-if-changed=build.rs");
    let common_path = dir.join(format!("{COMMON}.wgsl"));
    let common = std::fs::read_to_string(&common_path)
        .unwrap_or_else(|e| panic!("{}: {e}", common_path.display()));
    let mut failures = Vec::new();
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .expect("shaders/ is readable")
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "wgsl"))
        .collect();
    entries.sort();
    for path in entries {
        println!("cargo:rerun-if-changed={}", path.display());
        let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
        if stem == COMMON {
            continue;
        }
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) => {
                failures.push(format!("{}: {e}", path.display()));
                continue;
            }
        };
        let (label, source) = if PASSES.contains(&stem.as_str()) {
            (
                format!("shaders/{COMMON}.wgsl + {}", path.display()),
                format!("{common}\n{text}"),
            )
        } else {
            (path.display().to_string(), text)
        };
        if let Err(msg) = validate(&label, &source) {
            failures.push(msg);
        }
    }
    for pass in PASSES {
        if !dir.join(format!("{pass}.wgsl")).exists() {
            failures.push(format!("shaders/{pass}.wgsl is missing"));
        }
    }
    if !failures.is_empty() {
        panic!("WGSL validation failed:\n{}", failures.join("\n"));
    }
}
