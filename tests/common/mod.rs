//! Fixtures shared by more than one test file.

// Each test file compiles this module on its own and uses part of it.
#![allow(dead_code)]

use glossa::backend::gpu::{GpuContext, GpuOptions};
use glossa::mesh::Obstacle;
use glossa::model::Model;

/// A rigid square floor 20 cm wide in the plane z = 0, its normal +z
/// (a block resting on it at z >= 0 is outside), 5 mm thick.
pub fn floor() -> Obstacle {
    Obstacle {
        name: "floor".into(),
        vertices: vec![
            [-0.1, -0.1, 0.0],
            [0.1, -0.1, 0.0],
            [0.1, 0.1, 0.0],
            [-0.1, 0.1, 0.0],
        ],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        thickness: 0.005,
    }
}

/// The mass-weighted mean x displacement of the nodal displacements `u`
/// of `model`, m.
pub fn mean_x_displacement(model: &Model, u: &[[f64; 3]]) -> f64 {
    u.iter()
        .zip(&model.mass)
        .map(|(u, m)| u[0] * m)
        .sum::<f64>()
        / model.total_mass()
}

/// Set (to 1) where every test must run: CI installs a software Vulkan
/// driver, so a test that finds no wgpu adapter there is a failure, not a
/// skip.
pub const REQUIRE_ADAPTER_ENV: &str = "GLOSSA_REQUIRE_ADAPTER";

/// Set (to 1) where the shared data must be present: CI has
/// ../shared/data, so a test that finds it missing there is a failure.
pub const REQUIRE_DATA_ENV: &str = "GLOSSA_REQUIRE_DATA";

fn required(var: &str) -> bool {
    std::env::var(var).is_ok_and(|v| v.trim() == "1")
}

/// A test that cannot run without a wgpu adapter: prints
/// `SKIPPED (no wgpu adapter): NAME` and returns, or, with
/// `GLOSSA_REQUIRE_ADAPTER=1`, fails naming the test and why.
pub fn skip_without_adapter(name: &str, why: &str) {
    if required(REQUIRE_ADAPTER_ENV) {
        panic!("{name} needs a wgpu adapter and found none ({REQUIRE_ADAPTER_ENV}=1): {why}");
    }
    eprintln!("SKIPPED (no wgpu adapter): {name}: {why}");
    println!("SKIPPED (no wgpu adapter): {name}");
}

/// A test that cannot run without the shared data at `path`: prints
/// `SKIPPED (no data): NAME` and returns, or, with `GLOSSA_REQUIRE_DATA=1`,
/// fails naming the test and the missing path.
pub fn skip_without_data(name: &str, path: &std::path::Path) {
    if required(REQUIRE_DATA_ENV) {
        panic!(
            "{name} needs {} and it is missing ({REQUIRE_DATA_ENV}=1)",
            path.display()
        );
    }
    eprintln!("SKIPPED (no data): {name}: {} not found", path.display());
    println!("SKIPPED (no data): {name}: {} not found", path.display());
}

/// xorshift64: a small deterministic generator for seeded tests.
pub struct Rng(pub u64);

impl Rng {
    pub fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The wgpu device (a software adapter such as lavapipe accepted), made
/// once per test file; None without an adapter (the reason is printed).
pub fn gpu_context() -> Option<&'static GpuContext> {
    static CTX: std::sync::OnceLock<Option<GpuContext>> = std::sync::OnceLock::new();
    CTX.get_or_init(|| {
        let options = GpuOptions {
            allow_software: true,
            ..Default::default()
        };
        match GpuContext::new(&options) {
            Ok(c) => {
                eprintln!("wgpu adapter: {}", c.describe());
                Some(c)
            }
            Err(e) => {
                eprintln!("no wgpu adapter: {e}");
                None
            }
        }
    })
    .as_ref()
}
