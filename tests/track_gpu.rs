//! The tracking's windows with their batches on the GPU ([`glossa::track::gpu_batch`])
//! against the same tracking on the CPU: the GPU's patterns continue from
//! the branches' states, so the two find the same activations and the
//! same sensor paths up to the GPU's f32 rounding. On lavapipe here; a
//! test that finds no adapter says so (and fails with
//! GLOSSA_REQUIRE_ADAPTER=1).

mod common;

use glossa::backend::cpu::Simulation;
use glossa::backend::gpu::GpuContext;
use glossa::mesh::tongue::Resolution;
use glossa::terms::activation::ActivationCurve;
use glossa::track::controls::{self, ControlKind};
use glossa::track::file::{Effect, Tracking};
use glossa::track::select::{self, Trial};
use glossa::track::{effects, gpu_batch, inverse, prepare, synthetic};
use std::path::Path;

/// A 0.1 s recording of the coarse tongue with a jaw opening, its three
/// dorsal targets and two jaw references, tracked on the coarse tongue
/// by five free muscles with the leave-one-out folds.
fn case(dir: &Path) -> Tracking {
    let mut spec = synthetic::Spec::standard(Resolution::Coarse, 6.0);
    spec.duration_s = 0.1;
    let rec = synthetic::record(&spec).unwrap();
    std::fs::write(dir.join("rec.csv"), &rec.csv).unwrap();
    let text = r#"
[mesh]
builtin = "coarse"

[recording]
file = "rec.csv"
noise_mm = 0.3

[[sensor]]
name = "TT"
[[sensor]]
name = "TB"
[[sensor]]
name = "TD"
[[sensor]]
name = "JAW"
role = "jaw"
[[sensor]]
name = "JAWL"
role = "jaw"

[registration]
reference_s = 0.02

[tracking]
muscles = ["GGP", "STY", "VERT", "GGA", "HG"]
"#;
    let file = dir.join("track.toml");
    std::fs::write(&file, text).unwrap();
    Tracking::from_file(&file).unwrap()
}

/// The largest distance between two sets of paths, mm.
fn largest_gap(a: &[Vec<[f64; 3]>], b: &[Vec<[f64; 3]>]) -> f64 {
    assert_eq!(a.len(), b.len());
    let mut gap: f64 = 0.0;
    for (pa, pb) in a.iter().zip(b) {
        assert_eq!(pa.len(), pb.len(), "the paths reach the same samples");
        for (x, y) in pa.iter().zip(pb) {
            let d = ((x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2) + (x[2] - y[2]).powi(2)).sqrt();
            gap = gap.max(d);
        }
    }
    gap
}

fn compare(name: &str, effects: &[Effect]) {
    let Some(ctx) = common::gpu_context() else {
        common::skip_without_adapter(name, "no adapter for the GPU batch");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let tracking = case(dir.path());
    let prepared = prepare::prepare(&tracking).unwrap();
    let run = |gpu: Option<&GpuContext>| -> Trial {
        select::trial(
            &tracking,
            &prepared,
            effects,
            Default::default(),
            gpu,
            &|_, _, _| {},
        )
        .unwrap()
    };
    let cpu = run(None);
    let gpu = run(Some(ctx));
    assert!(cpu.tracked.stopped.is_none(), "{:?}", cpu.tracked.stopped);
    assert!(gpu.tracked.stopped.is_none(), "{:?}", gpu.tracked.stopped);
    assert_eq!(cpu.tracked.windows, gpu.tracked.windows);
    // The tracking moved the sensors by millimetres: a batch that ran from
    // the wrong state or with the wrong curves would not agree to a tenth
    // of that.
    let moved = largest_gap(
        &cpu.tracked.model_mm,
        &cpu.tracked
            .model_mm
            .iter()
            .map(|p| vec![p[0]; p.len()])
            .collect::<Vec<_>>(),
    );
    assert!(moved > 1.0, "the sensors moved {moved} mm only");
    let paths = largest_gap(&cpu.tracked.model_mm, &gpu.tracked.model_mm);
    let held_out = largest_gap(
        cpu.tracked.held_out_mm.as_ref().unwrap(),
        gpu.tracked.held_out_mm.as_ref().unwrap(),
    );
    let mut activation: f64 = 0.0;
    for (a, b) in cpu.tracked.values.iter().zip(&gpu.tracked.values) {
        for (x, y) in a.iter().zip(b) {
            activation = activation.max((x - y).abs());
        }
    }
    eprintln!(
        "{name}: sensors moved {moved:.2} mm; CPU and GPU batches: paths {paths:.2e} mm, held out {held_out:.2e} mm, controls {activation:.2e}; rmse {:.4} / {:.4} mm, held out {:.4} / {:.4} mm",
        cpu.errors.rmse_mm, gpu.errors.rmse_mm,
        cpu.held_out.as_ref().unwrap().rmse_mm, gpu.held_out.as_ref().unwrap().rmse_mm,
    );
    // The least squares of each window amplifies what differs between the
    // batches (f32 rounding, a tenth of a per cent of a sensitivity, a few
    // 1e-4 mm of a nominal path in this recording's windows: the test
    // below): the two find slightly different activations, as the CPU's
    // own tracking does when its nominal observations are moved by a few
    // 1e-5 mm. The paths agree within the recording's noise (0.3 mm per
    // coordinate), and the errors, the selection's criteria, within 5 %.
    assert!(paths < 0.3, "the tracked paths differ by {paths} mm");
    let close = |a: f64, b: f64| (a - b).abs() <= 0.05 * a;
    assert!(
        close(cpu.errors.rmse_mm, gpu.errors.rmse_mm),
        "rmse {} mm on the CPU, {} mm on the GPU",
        cpu.errors.rmse_mm,
        gpu.errors.rmse_mm
    );
    let (ho_cpu, ho_gpu) = (
        cpu.held_out.as_ref().unwrap().rmse_mm,
        gpu.held_out.as_ref().unwrap().rmse_mm,
    );
    assert!(
        close(ho_cpu, ho_gpu),
        "held-out rmse {ho_cpu} mm on the CPU, {ho_gpu} mm on the GPU"
    );
}

/// With the jaw moving (prescribed mandible nodes and obstacles, the same
/// for every pattern) and activation dynamics (knots every few ms, and the
/// lookahead's held excitations).
#[test]
fn the_gpu_batch_tracks_as_the_cpu_batch_with_jaw_and_dynamics() {
    compare(
        "the_gpu_batch_tracks_as_the_cpu_batch_with_jaw_and_dynamics",
        &[Effect::Jaw, Effect::ActivationDynamics],
    );
}

/// One window's batch, as the inverse runs it: from a state at t0 with
/// the jaw moving, a nominal pattern and one with GGP raised by the
/// inverse's perturbation (0.02), over two samples and a lookahead of two
/// more with the controls held. The GPU's patterns, continuing from the
/// CPU's state, observe the targets where CPU runs of the same curves do,
/// and so give the same sensitivity.
#[test]
fn a_window_batch_on_the_gpu_observes_as_the_cpu() {
    let name = "a_window_batch_on_the_gpu_observes_as_the_cpu";
    let Some(ctx) = common::gpu_context() else {
        common::skip_without_adapter(name, "no adapter for the GPU batch");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let tracking = case(dir.path());
    let prepared = prepare::prepare(&tracking).unwrap();
    let setup = effects::setup(&tracking, &[Effect::Jaw], prepared.jaw_path.as_ref()).unwrap();
    let ggp = controls::controls(&setup.model, &["GGP".to_string()], true, None).unwrap();
    let ControlKind::Muscle { channels } = &ggp[0].kind else {
        panic!("GGP is a muscle")
    };
    let drive = |model: &mut glossa::model::Model, points: Vec<[f64; 2]>| {
        for &k in channels {
            model.channels[k].curves = vec![ActivationCurve::Piecewise {
                points: points.clone(),
            }];
        }
    };
    let mut start = Simulation::new(setup.model.clone()).unwrap();
    drive(&mut start.model, vec![[0.0, 0.0], [0.03, 0.08]]);
    start.advance_to(0.03).unwrap();
    let (t0, t1) = (0.03, 0.05);
    let samples = [0.04, t1];
    let ahead = [0.06, 0.07];
    let levels = [0.12, 0.14];
    let curves_of = |level: f64| {
        let mut model = start.model.clone();
        drive(&mut model, vec![[t0, 0.08], [t1, level]]);
        model
            .channels
            .into_iter()
            .map(|c| c.curves)
            .collect::<Vec<_>>()
    };
    let gpu = gpu_batch::run(
        ctx,
        levels
            .iter()
            .map(|&l| gpu_batch::WindowPattern {
                from: &start,
                curves: curves_of(l),
            })
            .collect(),
        &samples,
        &ahead,
        &prepared.targets,
        &prepared.registration,
    )
    .unwrap();
    let cpu: Vec<gpu_batch::PatternRun> = levels
        .iter()
        .map(|&l| {
            let mut sim = start.clone();
            drive(&mut sim.model, vec![[t0, 0.08], [t1, l]]);
            let mut run = gpu_batch::PatternRun {
                positions: Vec::new(),
                velocities: Vec::new(),
                peak_strain: vec![0.0; sim.model.n_elements],
            };
            let mut outputs = Vec::new();
            for (i, &t) in samples.iter().chain(&ahead).enumerate() {
                sim.advance_to(t).unwrap();
                run.positions.push(inverse::sensor_positions_of(
                    &sim.state.u,
                    &prepared.targets,
                    &prepared.registration,
                ));
                sim.element_outputs(&mut outputs);
                for (p, o) in run.peak_strain.iter_mut().zip(&outputs) {
                    *p = p.max(o.von_mises_strain);
                }
                if i + 1 == samples.len() {
                    run.velocities = inverse::sensor_velocities_of(
                        &sim.state.v,
                        &prepared.targets,
                        &prepared.registration,
                    );
                }
            }
            run
        })
        .collect();
    let gpu: Vec<gpu_batch::PatternRun> = gpu.into_iter().map(|r| r.unwrap()).collect();
    let delta = levels[1] - levels[0];
    let (mut position_gap, mut velocity_gap, mut strain_gap): (f64, f64, f64) = (0.0, 0.0, 0.0);
    let (mut sensitivity_gap, mut sensitivity_size): (f64, f64) = (0.0, 0.0);
    let mut motion: f64 = 0.0;
    for (c, g) in cpu.iter().zip(&gpu) {
        position_gap = position_gap.max(largest_gap(&c.positions, &g.positions));
        velocity_gap = velocity_gap.max(largest_gap(
            std::slice::from_ref(&c.velocities),
            std::slice::from_ref(&g.velocities),
        ));
        for (a, b) in c.peak_strain.iter().zip(&g.peak_strain) {
            strain_gap = strain_gap.max((a - b).abs());
        }
        motion = motion.max(largest_gap(
            &c.positions,
            &vec![
                inverse::sensor_positions_of(
                    &start.state.u,
                    &prepared.targets,
                    &prepared.registration
                );
                c.positions.len()
            ],
        ));
    }
    for k in 0..cpu[0].positions.len() {
        for i in 0..prepared.targets.len() {
            for a in 0..3 {
                let j_cpu = (cpu[1].positions[k][i][a] - cpu[0].positions[k][i][a]) / delta;
                let j_gpu = (gpu[1].positions[k][i][a] - gpu[0].positions[k][i][a]) / delta;
                sensitivity_gap = sensitivity_gap.max((j_cpu - j_gpu).abs());
                sensitivity_size = sensitivity_size.max(j_cpu.abs());
            }
        }
    }
    eprintln!(
        "window batch: targets moved {motion:.3} mm; GPU against CPU: positions {position_gap:.2e} mm, velocities {velocity_gap:.2e} mm/s, strains {strain_gap:.2e}, sensitivities {sensitivity_gap:.2e} of {sensitivity_size:.2} mm per unit activation"
    );
    assert!(motion > 0.5, "the targets moved {motion} mm only");
    assert!(
        sensitivity_size > 1.0,
        "GGP moves the targets {sensitivity_size} mm per unit"
    );
    // f32 state and forces over 40 ms: a few 1e-5 mm (the continuation's
    // own gap, the same as a GPU run's from rest over as long).
    assert!(position_gap < 1e-3, "positions differ by {position_gap} mm");
    assert!(
        velocity_gap < 0.1,
        "velocities differ by {velocity_gap} mm/s"
    );
    assert!(strain_gap < 5e-3, "strains differ by {strain_gap}");
    assert!(
        sensitivity_gap < 1e-2 * sensitivity_size,
        "sensitivities differ by {sensitivity_gap} of {sensitivity_size} mm per unit"
    );
}
