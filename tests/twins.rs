//! Every physics term and every pass exists on both sides, the f64 Rust law
//! and the f32 WGSL one, in matching places of the layout:
//!
//! - `src/terms/<term>.rs` (or `<term>/mod.rs`) with `shaders/terms/<term>.wgsl`,
//!   listed in `glossa::terms::TERMS`;
//! - `src/backend/cpu/passes/<pass>.rs` with `shaders/passes/<pass>.wgsl`,
//!   listed in `glossa::backend::cpu::passes::PASSES`, in
//!   `shaders/passes.txt` and as a GPU `Pass`.
//!
//! A term or a pass on one side only fails here.

use std::collections::BTreeSet;
use std::path::Path;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The stems of the `.ext` files of a folder (and, with `dirs`, its
/// sub-folders that hold a `mod.rs`), `mod` left out.
fn stems(dir: &str, ext: &str, dirs: bool) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for entry in std::fs::read_dir(root().join(dir)).unwrap_or_else(|e| panic!("{dir}: {e}")) {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if path.is_dir() {
            if dirs && path.join("mod.rs").exists() {
                out.insert(name);
            }
        } else if let Some(stem) = name.strip_suffix(&format!(".{ext}")) {
            if stem != "mod" {
                out.insert(stem.to_string());
            }
        }
    }
    out
}

fn set(names: &[&str]) -> BTreeSet<String> {
    names.iter().map(|s| s.to_string()).collect()
}

#[test]
fn every_term_has_its_rust_law_and_its_wgsl_law() {
    let listed = set(&glossa::terms::TERMS);
    let rust = stems("src/terms", "rs", true);
    let wgsl = stems("shaders/terms", "wgsl", false);
    assert_eq!(
        rust, listed,
        "src/terms/ and glossa::terms::TERMS differ (a term without its listing, or a listing without its file)"
    );
    assert_eq!(
        wgsl, listed,
        "shaders/terms/ and glossa::terms::TERMS differ: a term with one law only"
    );
}

#[test]
fn every_pass_has_its_cpu_twin_and_its_wgsl_twin() {
    let listed = set(&glossa::backend::cpu::passes::PASSES);
    let rust = stems("src/backend/cpu/passes", "rs", false);
    let wgsl = stems("shaders/passes", "wgsl", false);
    let manifest: BTreeSet<String> = glossa::backend::gpu::shaders::passes()
        .into_iter()
        .map(|p| p.pass)
        .collect();
    let gpu: BTreeSet<String> = glossa::backend::gpu::shaders::Pass::ALL
        .iter()
        .map(|p| p.name().to_string())
        .collect();
    assert_eq!(rust, listed, "src/backend/cpu/passes/ and PASSES differ");
    assert_eq!(wgsl, listed, "shaders/passes/ and the CPU passes differ");
    assert_eq!(
        manifest, listed,
        "shaders/passes.txt and the CPU passes differ"
    );
    assert_eq!(gpu, listed, "the GPU's Pass and the CPU passes differ");
}

#[test]
fn each_pass_file_says_whose_twin_it_is() {
    for pass in glossa::backend::cpu::passes::PASSES {
        let wgsl =
            std::fs::read_to_string(root().join(format!("shaders/passes/{pass}.wgsl"))).unwrap();
        assert!(
            wgsl.contains(&format!("src/backend/cpu/passes/{pass}.rs")),
            "shaders/passes/{pass}.wgsl does not name its CPU twin"
        );
        let rust =
            std::fs::read_to_string(root().join(format!("src/backend/cpu/passes/{pass}.rs")))
                .unwrap();
        assert!(
            rust.contains(&format!("shaders/passes/{pass}.wgsl")),
            "src/backend/cpu/passes/{pass}.rs does not name its WGSL twin"
        );
    }
    for term in glossa::terms::TERMS {
        let wgsl =
            std::fs::read_to_string(root().join(format!("shaders/terms/{term}.wgsl"))).unwrap();
        assert!(
            wgsl.contains("src/terms/"),
            "shaders/terms/{term}.wgsl does not name its Rust twin"
        );
    }
}
