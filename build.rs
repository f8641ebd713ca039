//! Validates every WGSL shader under shaders/ with naga, so that a broken
//! shader fails the build (with naga's annotated message, at the file and
//! line it comes from) instead of the first run; and embeds the shader
//! files for the GPU backend.
//!
//! The compute passes are assembled from the files that
//! `shaders/passes.txt` lists for each (read here and by the GPU backend
//! through the same parser, `src/backend/gpu/manifest.rs`), and each
//! assembly is validated. Every file of `shaders/common/`, `shaders/terms/`
//! and `shaders/passes/` must be used by a pass, and a binding number
//! names one variable in every pass. The renderer's `shaders/render/*.wgsl`
//! are validated as modules of their own.
//!
//! Output: `$OUT_DIR/shader_files.rs`, the (path, text) of every `.wgsl`
//! file, which `src/backend/gpu/shaders.rs` includes.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[path = "src/backend/gpu/manifest.rs"]
#[allow(dead_code)]
mod manifest;

/// Validates `source`; on failure, the message with the location mapped
/// through `starts` to the file and line it comes from.
fn validate(label: &str, source: &str, starts: &[(String, usize)]) -> Result<naga::Module, String> {
    let located = |line: Option<usize>, message: String| -> String {
        match line.and_then(|l| manifest::locate(starts, l)) {
            Some((file, l)) => format!("{file}:{l} (in {label}):\n{message}"),
            None => message,
        }
    };
    let module = naga::front::wgsl::parse_str(source).map_err(|e| {
        let line = e.location(source).map(|l| l.line_number as usize);
        located(line, e.emit_to_string_with_path(source, label))
    })?;
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::empty(),
    )
    .validate(&module)
    .map_err(|e| {
        let line = e
            .spans()
            .next()
            .map(|(span, _)| span.location(source).line_number as usize);
        located(line, e.emit_to_string_with_path(source, label))
    })?;
    Ok(module)
}

/// Every `.wgsl` file under `dir`, as (path under shaders/ without
/// `.wgsl`, absolute path).
fn wgsl_files(dir: &Path, prefix: &str, out: &mut Vec<(String, PathBuf)>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let mut entries: Vec<PathBuf> = entries.filter_map(|e| e.ok()).map(|e| e.path()).collect();
    entries.sort();
    for path in entries {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if path.is_dir() {
            wgsl_files(&path, &format!("{prefix}{name}/"), out);
        } else if let Some(stem) = name.strip_suffix(".wgsl") {
            out.push((format!("{prefix}{stem}"), path));
        }
    }
}

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets it"));
    let dir = root.join("shaders");
    println!("cargo:rerun-if-changed=shaders");
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=src/backend/gpu/manifest.rs");
    let mut files = Vec::new();
    wgsl_files(&dir, "", &mut files);
    let mut failures = Vec::new();
    let mut text: BTreeMap<String, String> = BTreeMap::new();
    for (name, path) in &files {
        println!("cargo:rerun-if-changed={}", path.display());
        match std::fs::read_to_string(path) {
            Ok(t) => {
                text.insert(name.clone(), t);
            }
            Err(e) => failures.push(format!("{}: {e}", path.display())),
        }
    }
    let manifest_text = std::fs::read_to_string(dir.join("passes.txt"))
        .unwrap_or_else(|e| panic!("shaders/passes.txt: {e}"));
    let passes = manifest::parse(&manifest_text).unwrap_or_else(|e| panic!("{e}"));

    // Each pass's assembly, and the binding numbers of every pass.
    let mut bindings: BTreeMap<(u32, u32), (String, String)> = BTreeMap::new();
    let mut used = std::collections::BTreeSet::new();
    for p in &passes {
        used.extend(p.files.iter().cloned());
        let (source, starts) = match manifest::assemble(&p.files, |f| text.get(f).cloned()) {
            Ok(a) => a,
            Err(e) => {
                failures.push(format!("pass {}: {e}", p.pass));
                continue;
            }
        };
        let label = format!("pass {} (shaders/passes.txt)", p.pass);
        let module = match validate(&label, &source, &starts) {
            Ok(m) => m,
            Err(e) => {
                failures.push(e);
                continue;
            }
        };
        let mut seen: BTreeMap<(u32, u32), String> = BTreeMap::new();
        for (_, var) in module.global_variables.iter() {
            let (Some(b), Some(name)) = (&var.binding, &var.name) else {
                continue;
            };
            let key = (b.group, b.binding);
            if let Some(other) = seen.insert(key, name.clone()) {
                failures.push(format!(
                    "pass {}: @group({}) @binding({}) is both {other} and {name}",
                    p.pass, b.group, b.binding
                ));
            }
            match bindings.get(&key) {
                Some((other, in_pass)) if other != name => failures.push(format!(
                    "@group({}) @binding({}) is {other} in pass {in_pass} and {name} in pass {}",
                    b.group, b.binding, p.pass
                )),
                _ => {
                    bindings.insert(key, (name.clone(), p.pass.clone()));
                }
            }
        }
    }
    for name in text.keys() {
        let compute = ["common/", "terms/", "passes/"]
            .iter()
            .any(|d| name.starts_with(d));
        if compute && !used.contains(name) {
            failures.push(format!(
                "shaders/{name}.wgsl is used by no pass of shaders/passes.txt"
            ));
        }
        if name.starts_with("render/") {
            if let Err(e) = validate(&format!("shaders/{name}.wgsl"), &text[name], &[]) {
                failures.push(e);
            }
        }
    }
    if !failures.is_empty() {
        panic!("WGSL validation failed:\n{}", failures.join("\n"));
    }

    let mut out = String::from(
        "/// Every `.wgsl` file under shaders/: (path under shaders/ without `.wgsl`, text).\n\
         pub const SHADER_FILES: &[(&str, &str)] = &[\n",
    );
    for (name, path) in &files {
        out.push_str(&format!(
            "    ({name:?}, include_str!({:?})),\n",
            path.display().to_string()
        ));
    }
    out.push_str("];\n");
    let dest =
        PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets it")).join("shader_files.rs");
    std::fs::write(&dest, out).unwrap_or_else(|e| panic!("{}: {e}", dest.display()));
}
