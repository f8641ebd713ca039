//! Fixtures shared by more than one test file.

// Each test file compiles this module on its own and uses part of it.
#![allow(dead_code)]

use glossa::mesh::Obstacle;
use glossa::solver::Model;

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
