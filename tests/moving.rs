//! Node sets moved along a path of poses, and obstacles that move with a
//! motion (the jaw of an articulography recording carries the mandible's
//! wall and floor): a block rides on a rising floor, a frictional floor
//! drags a block along, a path is followed exactly, a scenario names both,
//! and the GPU's node pass agrees with the CPU's.

use glossa::backend::cpu::Simulation;
use glossa::mesh::block;
use glossa::model::boundary::RigidTrajectory;
use glossa::model::{Model, ModelConfig, SolverParams, TissueParams};
use glossa::terms::contact::ContactParams;

mod common;
use common::{floor, mean_x_displacement};

const G_N: f64 = 9.81;

/// A smooth translation of the floor along `axis` by `amount` over the
/// 100 ms after `start` (smoothstep, a knot every 5 ms), held after.
fn floor_path(start: f64, axis: usize, amount: f64) -> RigidTrajectory {
    let mut path = RigidTrajectory {
        centre_m: [0.0; 3],
        times_s: vec![0.0],
        rotation_rad: vec![[0.0; 3]],
        translation_m: vec![[0.0; 3]],
    };
    for k in 0..=20 {
        let s = k as f64 / 20.0;
        let mut d = [0.0; 3];
        d[axis] = amount * s * s * (3.0 - 2.0 * s);
        path.times_s.push(start + 0.1 * s);
        path.rotation_rad.push([0.0; 3]);
        path.translation_m.push(d);
    }
    path
}

/// A 1 x 1 x 0.5 cm block resting on the floor under gravity, heavily
/// damped, the floor moving along `path`; the floor's friction `mu`.
/// An empty node set carries the path (only the obstacle moves).
fn block_on_moving_floor(path: RigidTrajectory, mu: f64) -> Model {
    let mut mesh = block([2, 2, 1], [0.01, 0.01, 0.005]);
    mesh.node_sets.insert("none".into(), vec![]);
    let config = ModelConfig {
        solver: SolverParams {
            damping_alpha_per_s: 300.0,
            gravity_m_s2: [0.0, 0.0, -G_N],
        },
        tissue: TissueParams {
            yeoh: glossa::terms::yeoh::YeohParams {
                c10_pa: 2e4,
                c20_pa: 0.0,
                ..Default::default()
            },
            ..Default::default()
        },
        obstacles: vec![floor()],
        contact: ContactParams {
            friction_coefficient: mu,
            ..Default::default()
        },
        trajectories: vec![("none".into(), 7, path)],
        moving_obstacles: vec![("floor".into(), 0)],
        ..Default::default()
    };
    Model::new(&mesh, &config).unwrap()
}

fn mean_z(model: &Model, u: &[[f64; 3]]) -> f64 {
    u.iter()
        .zip(&model.mass)
        .map(|(u, m)| u[2] * m)
        .sum::<f64>()
        / model.total_mass()
}

#[test]
fn a_block_rides_on_a_rising_floor() {
    let rise = 0.002;
    let mut sim = Simulation::new(block_on_moving_floor(floor_path(0.05, 2, rise), 0.0)).unwrap();
    sim.advance_to(0.05).unwrap();
    let settled = mean_z(&sim.model, &sim.state.u);
    sim.advance_to(0.3).unwrap();
    let after = mean_z(&sim.model, &sim.state.u);
    println!("settled {settled:.4e} m, after the floor rose {rise} m: {after:.4e} m");
    // The block rises with the floor, to within the penalty's sag change (< 2%).
    assert!(
        ((after - settled) / rise - 1.0).abs() < 0.02,
        "{}",
        after - settled
    );
    // A floor that stands still leaves it where it settled.
    let mut still = Simulation::new(block_on_moving_floor(floor_path(0.05, 2, 0.0), 0.0)).unwrap();
    still.advance_to(0.3).unwrap();
    assert!((mean_z(&still.model, &still.state.u) - settled).abs() < 1e-3 * rise);
}

#[test]
fn a_frictional_floor_drags_the_block_and_a_frictionless_one_does_not() {
    let shift = 0.003;
    let run = |mu: f64| {
        let mut sim =
            Simulation::new(block_on_moving_floor(floor_path(0.05, 0, shift), mu)).unwrap();
        sim.advance_to(0.05).unwrap();
        // Mass damping acts on the absolute velocity: light, so that the
        // friction (mu g m) can carry the block, 20 times the damping's pull.
        sim.model.solver.damping_alpha_per_s = 20.0;
        let x0 = mean_x_displacement(&sim.model, &sim.state.u);
        sim.advance_to(0.35).unwrap();
        mean_x_displacement(&sim.model, &sim.state.u) - x0
    };
    let stuck = run(1.0);
    let free = run(0.0);
    println!(
        "floor shifted {shift} m: block moved {stuck:.4e} m with mu 1, {free:.4e} m with mu 0"
    );
    // Sticking, the block follows the floor (the stick regularisation
    // mu f_n / k_t is micrometres); without friction it stays.
    assert!((stuck / shift - 1.0).abs() < 0.02, "{stuck}");
    assert!(free.abs() < 0.01 * shift, "{free}");
}

#[test]
fn a_node_set_follows_its_path_exactly() {
    let mesh = block([2, 2, 2], [0.01; 3]);
    let path = RigidTrajectory {
        centre_m: [0.0, 0.005, 0.0],
        times_s: vec![0.0, 0.01, 0.02],
        rotation_rad: vec![[0.0; 3], [0.0, 0.05, 0.0], [0.0, 0.02, 0.0]],
        translation_m: vec![[0.0; 3], [0.001, 0.0, -0.001], [0.0, 0.0, 0.0005]],
    };
    let config = ModelConfig {
        trajectories: vec![("z0".into(), 7, path.clone())],
        ..Default::default()
    };
    let mut sim = Simulation::new(Model::new(&mesh, &config).unwrap()).unwrap();
    for t in [0.004, 0.013, 0.02, 0.03] {
        sim.advance_to(t).unwrap();
        let pose = path.at(t);
        for &n in &mesh.node_sets["z0"] {
            let x = mesh.nodes[n as usize];
            let want = pose.apply(x);
            let u = sim.state.u[n as usize];
            for i in 0..3 {
                assert!(
                    (x[i] + u[i] - want[i]).abs() < 1e-15,
                    "node {n} at {t}: {u:?}"
                );
            }
        }
    }
}

#[test]
fn a_scenario_moves_a_set_along_a_file_and_an_obstacle_with_it() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("jaw.csv"),
        "t_s,rx_rad,ry_rad,rz_rad,dx_m,dy_m,dz_m\n0,0,0,0,0,0,0\n0.1,0,0.05,0,0,0,-0.001\n",
    )
    .unwrap();
    let text = "[mesh]\nbuiltin = \"coarse\"\n\n[[boundary.prescribed]]\nset = \"mandible\"\n\
                centre_m = [-0.08, 0.0, 0.03]\ntrajectory_csv = \"jaw.csv\"\nobstacles = [\"mandible\"]\n";
    let s = glossa::scenario::Scenario::from_str(text, "jaw.toml", dir.path(), "jaw").unwrap();
    assert_eq!(s.config.trajectories.len(), 1);
    assert_eq!(s.config.moving_obstacles, vec![("mandible".to_string(), 0)]);
    let model = Model::new(&s.mesh, &s.config).unwrap();
    let mandible = model
        .obstacles
        .iter()
        .find(|g| g.name == "mandible")
        .unwrap();
    assert_eq!(mandible.motion, Some(0));
    // A ramp's keys with a path, and a bad file, are refused with the entry.
    let both = text.replace("obstacles =", "duration_s = 0.1\nobstacles =");
    let e = glossa::scenario::Scenario::from_str(&both, "jaw.toml", dir.path(), "jaw")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("boundary.prescribed[1]") && e.contains("duration_s"),
        "{e}"
    );
    std::fs::write(dir.path().join("jaw.csv"), "t_s,rx_rad\n0,0\n").unwrap();
    let e = glossa::scenario::Scenario::from_str(text, "jaw.toml", dir.path(), "jaw")
        .unwrap_err()
        .to_string();
    assert!(e.contains("jaw.csv:1") && e.contains("header"), "{e}");
    // An obstacle that does not exist is named.
    std::fs::write(
        dir.path().join("jaw.csv"),
        "t_s,rx_rad,ry_rad,rz_rad,dx_m,dy_m,dz_m\n0,0,0,0,0,0,0\n",
    )
    .unwrap();
    let nowhere = text.replace("[\"mandible\"]\n", "[\"chin\"]\n");
    let s = glossa::scenario::Scenario::from_str(&nowhere, "jaw.toml", dir.path(), "jaw").unwrap();
    let e = Model::new(&s.mesh, &s.config).unwrap_err().to_string();
    assert!(e.contains("chin"), "{e}");
}

/// The GPU's node pass moves the obstacle as the CPU's does: whole runs of
/// the rising floor and of the dragging floor agree to f32 precision.
#[test]
fn the_gpu_moves_obstacles_as_the_cpu_does() {
    use glossa::backend::gpu::{GpuContext, GpuOptions, GpuSimulation};
    let ctx = match GpuContext::new(&GpuOptions {
        allow_software: true,
        ..Default::default()
    }) {
        Ok(c) => c,
        Err(e) => {
            common::skip_without_adapter("the_gpu_moves_obstacles_as_the_cpu_does", &e.to_string());
            return;
        }
    };
    for (axis, mu) in [(2usize, 0.0), (0, 1.0)] {
        let model = block_on_moving_floor(floor_path(0.02, axis, 0.002), mu);
        let mut cpu = Simulation::new(model.clone()).unwrap();
        let mut gpu = GpuSimulation::single(&ctx, &model).unwrap();
        let t = 0.12;
        cpu.advance_to(t).unwrap();
        gpu.advance_to(t).unwrap();
        assert!(gpu.pattern_error(0).is_none());
        let ug = gpu.displacements_of(0).unwrap();
        let scale = cpu
            .state
            .u
            .iter()
            .map(|u| u[axis].abs())
            .fold(0.0, f64::max);
        let diff = cpu
            .state
            .u
            .iter()
            .zip(&ug)
            .map(|(a, b)| (0..3).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max))
            .fold(0.0, f64::max);
        println!("axis {axis}, mu {mu}: largest |u| {scale:.3e} m, cpu - gpu {diff:.3e} m");
        assert!(scale > 1e-3, "the floor moved the block");
        assert!(diff < 1e-3 * scale, "{diff} against {scale}");
    }
}
