//! The GPU backend against its CPU twin: the WGSL struct layouts, each pass
//! alone on random but valid inputs, and whole runs.
//!
//! These tests need a wgpu adapter; software ones are accepted (CI installs
//! Debian's mesa-vulkan-drivers: lavapipe). Without any adapter each test
//! prints `SKIPPED (no wgpu adapter): <name>` and returns: a skipped test
//! is not a pass, read the log.
//!
//! Tolerances. The GPU computes in f32 (unit roundoff 6e-8), the CPU in
//! f64. One element pass is ~300 flops from the displacements to the nodal
//! forces with the cancellation of the deviatoric stress (F - tr C/3 F^-T is
//! ~strain while its terms are ~1) and of the nodal sums: at strains of
//! 0.01-0.1 that loses up to a factor 10^2-10^3 of f32's precision, so the
//! per-element forces agree to ~1e-5 relative to the element's largest
//! nodal force at 1% gradients (measured 2e-7); at the 10% gradients of
//! the test, where the passive fibre stress is a sixth of the stress,
//! lavapipe gives 6e-4 (not from exp/log, which the shaders evaluate by
//! their own polynomials; not yet explained), so the test allows 1e-3. The node pass is a few flops per
//! component: 1e-5 relative to the state's scale. Whole runs integrate
//! ~10^4 steps of a damped system whose errors do not grow (mass damping);
//! the issue asks 1e-3 of the largest displacement.

mod common;

use glossa::backend::cpu::passes::element_forces::{element_forces_with_internal, InternalState};
use glossa::backend::cpu::passes::element_outputs::{element_outputs, ElementOutput};
use glossa::backend::cpu::passes::node_update::{node_update, node_update_with_friction, NodeStep};
use glossa::backend::cpu::passes::stable_time_step::stable_time_step;
use glossa::backend::cpu::Simulation;
use glossa::backend::gpu::{BatchOptions, GpuContext, GpuSimulation, Pattern};
use glossa::mesh::tongue::{self, Resolution};
use glossa::model::boundary::RigidMotion;
use glossa::model::{Model, ModelConfig, SolverError};
use glossa::muscle_names::MuscleName;
use glossa::terms::activation::dynamics::ActivationDynamics;
use glossa::terms::activation::ActivationCurve;
use glossa::terms::contact::contact_stiffness;

/// A deterministic generator (SplitMix64), uniform in [-1, 1).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

use common::gpu_context as context;

macro_rules! gpu_or_skip {
    ($name:expr) => {
        match context() {
            Some(c) => c,
            None => {
                common::skip_without_adapter($name, "no adapter found");
                return;
            }
        }
    };
}

fn m(s: &str) -> MuscleName {
    MuscleName::parse(s).unwrap()
}

fn constant(level: f64) -> ActivationCurve {
    ActivationCurve::Constant {
        level,
        start_s: 0.0,
    }
}

fn coarse_config() -> (glossa::mesh::Mesh, ModelConfig) {
    let t = tongue::generate(Resolution::Coarse);
    let config = ModelConfig {
        fixed_sets: vec![("hyoid".into(), 7), ("mandible".into(), 7)],
        ..Default::default()
    };
    (t.mesh, config)
}

/// A coarse model with every kind of activation curve, obstacles, gravity,
/// a prescribed motion and the styloid anchors: the inputs of the
/// pass-by-pass tests.
fn rich_model() -> Model {
    let (mesh, config) = rich_config();
    Model::new(&mesh, &config).unwrap()
}

/// The configuration of [`rich_model`].
fn rich_config() -> (glossa::mesh::Mesh, ModelConfig) {
    let t = tongue::generate(Resolution::Coarse);
    let config = ModelConfig {
        solver: glossa::model::SolverParams {
            gravity_m_s2: [-9.81, 0.0, 0.0],
            ..Default::default()
        },
        fixed_sets: vec![("hyoid".into(), 7)],
        prescribed: vec![(
            "mandible".into(),
            7,
            RigidMotion {
                centre_m: [-0.08, 0.0, 0.02],
                axis: [0.0, 1.0, 0.0],
                angle_deg: 5.0,
                translation_m: [0.0, 0.0, -0.002],
                start_s: 0.0,
                duration_s: 0.1,
            },
        )],
        obstacles: t.obstacles.clone(),
        // The styloid anchors of the default tongue (node pass: anchor_force).
        anchors: t.anchors.clone(),
        activations: vec![
            (m("GGP"), constant(0.1)),
            (m("STY_R"), constant(0.2)),
            (
                m("STY_L"),
                ActivationCurve::Ramp {
                    level: 0.3,
                    start_s: 0.01,
                    rise_s: 0.05,
                },
            ),
            // A piecewise excitation through the activation dynamics: a
            // curve with a knot every 0.5 ms, which the passes bisect.
            (
                m("SL"),
                ActivationDynamics::default().activation_curve(
                    &[ActivationCurve::Piecewise {
                        points: vec![[0.0, 0.0], [0.02, 0.4], [0.05, 0.1]],
                    }],
                    0.3,
                ),
            ),
            (m("HG"), constant(0.05)),
        ],
        ..Default::default()
    };
    (t.mesh, config)
}

/// A Prony series with three active terms, fast to slow, strong enough
/// that the viscous stress is a good share of the element forces (the
/// volumetric stress, kappa = 2500 mu, dominates them otherwise).
/// Three Prony terms whose weights depend on the strain (beta = 10: the
/// weights grow by 10-60% at the strains of these tests).
fn three_term_prony() -> glossa::terms::prony::PronySeries {
    glossa::terms::prony::PronySeries {
        g: [4.0, 2.0, 1.0],
        tau_s: [0.004, 0.05, 1.0],
        strain_sensitivity: 10.0,
    }
}

/// A random valid state: an affine field of gradient ~0.1 with noise, and
/// velocities of ~1 cm/s (enough to reach the force-velocity branches).
fn random_state(model: &Model, rng: &mut Rng) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let mut a = [[0.0; 3]; 3];
    for r in a.iter_mut() {
        for c in r.iter_mut() {
            *c = 0.1 * rng.next();
        }
    }
    let x0 = model.reference_positions[0];
    let u = model
        .reference_positions
        .iter()
        .map(|x| {
            let d = [x[0] - x0[0], x[1] - x0[1], x[2] - x0[2]];
            [0, 1, 2].map(|i| a[i][0] * d[0] + a[i][1] * d[1] + a[i][2] * d[2] + 2e-4 * rng.next())
        })
        .collect();
    let v = (0..model.n_nodes)
        .map(|_| [0.0; 3].map(|_: f64| 0.01 * rng.next()))
        .collect();
    (u, v)
}

/// u rounded to what the GPU holds (f32 plus its Kahan residual is exact,
/// but v is f32), so that both sides start from the same numbers.
fn round_v(v: &[[f64; 3]]) -> Vec<[f64; 3]> {
    v.iter().map(|x| x.map(|c| c as f32 as f64)).collect()
}

/// Random contractile rates, rounded to f32, of up to 1.2 v_max l_opt in
/// either direction: every branch of fV (beyond u = -1 too).
fn random_rates(model: &Model, rng: &mut Rng) -> Vec<f64> {
    let scale = 1.2 * model.fibre.vmax_per_s * model.fibre.optimal_stretch;
    (0..model.fibres.len())
        .map(|_| (scale * rng.next()) as f32 as f64)
        .collect()
}

/// The largest difference of two arrays relative to the largest of `want`.
/// Random element-local forces of ~1e-4 N, exactly representable in f32.
fn random_forces(model: &Model, rng: &mut Rng) -> Vec<[[f64; 3]; 8]> {
    (0..model.n_elements)
        .map(|_| [[0.0; 3]; 8].map(|r| r.map(|_: f64| (1e-4 * rng.next()) as f32 as f64)))
        .collect()
}

fn relative_difference(got: &[f64], want: &[f64]) -> f64 {
    assert_eq!(got.len(), want.len());
    let scale = want.iter().fold(0.0f64, |s, x| s.max(x.abs())).max(1e-30);
    got.iter()
        .zip(want)
        .map(|(g, w)| (g - w).abs() / scale)
        .fold(0.0, f64::max)
}

/// Checks every struct of `layouts` against its WGSL twin in `module`:
/// size, array stride, and each non-padding member's offset.
fn check_layouts(module: &naga::Module, layouts: &[(&str, usize, Vec<(&str, usize)>)]) {
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(module.to_ctx()).unwrap();
    for (name, size, fields) in layouts {
        let (handle, ty) = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some(*name))
            .unwrap_or_else(|| panic!("struct {name} is in no pass's WGSL"));
        let naga::TypeInner::Struct { members, span } = &ty.inner else {
            panic!("{name} is not a struct in WGSL");
        };
        assert_eq!(
            *span as usize, *size,
            "{name}: WGSL size {span}, Rust size_of {size}"
        );
        // The array stride (size rounded to the alignment) is what a runtime array uses.
        let stride = layouter[handle].to_stride() as usize;
        assert_eq!(
            stride, *size,
            "{name}: WGSL array stride {stride}, Rust {size}"
        );
        let named: Vec<&naga::StructMember> = members
            .iter()
            .filter(|m| !m.name.as_deref().unwrap_or("_").starts_with('_'))
            .collect();
        let fields: Vec<&(&str, usize)> =
            fields.iter().filter(|(f, _)| !f.starts_with('_')).collect();
        assert_eq!(
            named.len(),
            fields.len(),
            "{name}: {} WGSL members, {} Rust fields",
            named.len(),
            fields.len()
        );
        for (mem, (field, offset)) in named.iter().zip(&fields) {
            assert_eq!(mem.name.as_deref(), Some(*field), "{name}: member order");
            assert_eq!(
                mem.offset as usize, *offset,
                "{name}.{field}: WGSL offset {}, Rust offset_of {offset}",
                mem.offset
            );
        }
    }
}

/// The constants the shaders spell out for the CPU's: the slot of I1bar - 3
/// among the Prony internal variables and the reinforcement's channel,
/// in every pass that declares them (and at least one does).
#[test]
fn wgsl_constants_agree_with_rust() {
    use glossa::backend::gpu::shaders::Pass;
    let want = [
        (
            "PRONY_STRAIN_SLOT",
            glossa::terms::prony::STRAIN_SLOT as u32,
        ),
        ("TISSUE_FIBRE", glossa::terms::anisotropy::TISSUE_FIBRE),
    ];
    let mut seen = [0usize; 2];
    for pass in Pass::ALL {
        let module = naga::front::wgsl::parse_str(&pass.source()).expect("the pass parses");
        for (_, c) in module.constants.iter() {
            for (k, (name, value)) in want.iter().enumerate() {
                if c.name.as_deref() == Some(*name) {
                    match module.global_expressions[c.init] {
                        naga::Expression::Literal(naga::Literal::U32(v)) => {
                            assert_eq!(v, *value, "{name} in {pass:?}")
                        }
                        ref other => panic!("{name} in {pass:?} is {other:?}, not a u32"),
                    }
                    seen[k] += 1;
                }
            }
        }
    }
    assert!(seen.iter().all(|&n| n > 0), "declared in no pass: {seen:?}");
}

#[test]
fn wgsl_struct_layouts_agree_with_rust() {
    use glossa::backend::gpu::shaders::Pass;
    // The element outputs pass and the node pass between them hold every struct.
    let mut layouts = glossa::backend::gpu::layout::reflection();
    let model = Model::new(
        &glossa::mesh::block([1, 1, 1], [0.01; 3]),
        &ModelConfig::default(),
    )
    .unwrap();
    for t in glossa::backend::gpu::pack::term_uniforms(&model) {
        layouts.push((t.wgsl_struct, t.bytes.len(), t.members));
    }
    for pass in Pass::ALL {
        let module = naga::front::wgsl::parse_str(&pass.source()).expect("the pass parses");
        let here: Vec<_> = layouts
            .iter()
            .filter(|(name, _, _)| {
                module
                    .types
                    .iter()
                    .any(|(_, t)| t.name.as_deref() == Some(*name))
            })
            .cloned()
            .collect();
        check_layouts(&module, &here);
    }
    for (name, _, _) in &layouts {
        assert!(
            Pass::ALL.iter().any(|p| {
                let m = naga::front::wgsl::parse_str(&p.source()).unwrap();
                let found = m
                    .types
                    .iter()
                    .any(|(_, t)| t.name.as_deref() == Some(*name));
                found
            }),
            "{name} is in no pass"
        );
    }
}

#[test]
fn element_forces_pass_matches_cpu() {
    let ctx = gpu_or_skip!("element_forces_pass_matches_cpu");
    let model = rich_model();
    let mut gpu = GpuSimulation::single(ctx, &model).unwrap();
    let mut rng = Rng(1);
    let mut act = Vec::new();
    // h = 0 (the first step: the rates stay), h << tau and h ~ tau of the
    // contractile element.
    for (trial, (time, h)) in [(0.0, 0.0), (0.03, 2e-5), (0.2, 0.01)]
        .into_iter()
        .enumerate()
    {
        let (u, v) = random_state(&model, &mut rng);
        let v = round_v(&v);
        let prev = InternalState {
            prony: vec![],
            rates: random_rates(&model, &mut rng),
        };
        gpu.set_state(0, &u, &v).unwrap();
        gpu.set_internal(0, &prev).unwrap();
        gpu.run_element_forces_after(time, h).unwrap();
        let got = gpu.forces_of(0).unwrap();
        let got_next = gpu.internal_next_of(0).unwrap();
        model.activations_at(time, &mut act);
        let mut want = vec![[[0.0; 3]; 8]; model.n_elements];
        let mut want_next = prev.clone();
        element_forces_with_internal(
            &model,
            &u,
            &v,
            &act,
            prev.view(&model, h),
            want_next.view_mut(),
            &mut want,
        )
        .unwrap();
        // Contractile rates: a few flops from f32 inputs.
        let rates = relative_difference(&got_next.rates, &want_next.rates);
        eprintln!("element_forces trial {trial}: contractile rates {rates:.2e} of the largest");
        assert!(rates < 1e-5, "trial {trial}: rates {rates:e}");
        let mut worst: f64 = 0.0;
        let mut worst_e = 0;
        for e in 0..model.n_elements {
            let before = worst;
            let scale = want[e]
                .iter()
                .flatten()
                .fold(0.0f64, |s, x| s.max(x.abs()))
                .max(1e-30);
            for a in 0..8 {
                for i in 0..3 {
                    worst = worst.max((got[e][a][i] - want[e][a][i]).abs() / scale);
                }
            }
            if worst > before {
                worst_e = e;
            }
        }
        eprintln!("element_forces trial {trial}: worst relative difference {worst:.2e}");
        let _ = worst_e;
        // Measured on lavapipe: 6e-4 at these 10% gradients with the passive
        // fibre stress large (2e-7 at 1% gradients): see the note in the
        // module comment.
        assert!(worst < 1e-3, "trial {trial}: {worst:e}");
    }
}

#[test]
fn node_update_pass_matches_cpu() {
    let ctx = gpu_or_skip!("node_update_pass_matches_cpu");
    let model = rich_model();
    let mut gpu = GpuSimulation::single(ctx, &model).unwrap();
    let dt = gpu.time_step();
    let contact_k: Vec<f64> = model
        .mass
        .iter()
        .map(|&mass| contact_stiffness(mass, dt, model.contact.stiffness_factor))
        .collect();
    let mut rng = Rng(2);
    for trial in 0..3 {
        let (u, v) = random_state(&model, &mut rng);
        // Small displacements keep most nodes out of the obstacles; some are in.
        let u: Vec<[f64; 3]> = u.iter().map(|x| x.map(|c| 0.05 * c)).collect();
        let v = round_v(&v);
        let forces = random_forces(&model, &mut rng);
        gpu.set_state(0, &u, &v).unwrap();
        gpu.set_forces(0, &forces).unwrap();
        let step = NodeStep {
            time: 0.02,
            time_next: 0.02 + dt,
            dt,
            dt_velocity: dt,
        };
        gpu.run_node_update(step, 7).unwrap();
        let gu = gpu.displacements_of(0).unwrap();
        let gv = gpu.velocities_of(0).unwrap();
        let (mut cu, mut cv) = (u.clone(), v.clone());
        let mut work = vec![0.0; model.n_nodes];
        node_update(
            &model, step, &forces, &contact_k, &mut cu, &mut cv, &mut work,
        )
        .unwrap();
        let vscale = cv.iter().flatten().fold(0.0f64, |s, x| s.max(x.abs()));
        let uscale = dt * vscale;
        let (mut du, mut dv) = (0.0f64, 0.0f64);
        for n in 0..model.n_nodes {
            for i in 0..3 {
                du = du.max((gu[n][i] - cu[n][i]).abs() / uscale);
                dv = dv.max((gv[n][i] - cv[n][i]).abs() / vscale);
            }
        }
        eprintln!("node_update trial {trial}: worst relative difference u {du:.2e}, v {dv:.2e}");
        assert!(du < 1e-3 && dv < 1e-5, "trial {trial}: u {du:e}, v {dv:e}");
    }
}

/// Coulomb friction in the node pass (friction_force, stick anchors per
/// node and obstacle) against the CPU's node_update_with_friction. The
/// anchors are random: for each surface node in contact with an obstacle,
/// none (contact begins: the anchor is set to u), or u plus a tangential
/// offset of up to twice the stick limit mu_f |d| (sticking and sliding
/// nodes); for nodes out of contact, none or a stale one (forgotten by the
/// update). Tolerances: u and v as node_update_pass_matches_cpu; the new
/// anchors, displacements formed in f32 from f32 u, to 1e-5 of the
/// largest displacement (f32's 6e-8 with the slide's short sums).
#[test]
fn node_update_pass_with_friction_matches_cpu() {
    let ctx = gpu_or_skip!("node_update_pass_with_friction_matches_cpu");
    let (mesh, mut config) = rich_config();
    config.contact.friction_coefficient = 0.3;
    let mut model = Model::new(&mesh, &config).unwrap();
    // One obstacle frictionless: it keeps no anchors.
    let first = model.obstacles[0].name.clone();
    model.set_obstacle_friction(&first, 0.0).unwrap();
    assert!(model.has_friction() && model.obstacles.len() > 1);
    let per = model.obstacles.len();
    let mut gpu = GpuSimulation::single(ctx, &model).unwrap();
    let dt = gpu.time_step();
    let contact_k: Vec<f64> = model
        .mass
        .iter()
        .map(|&mass| contact_stiffness(mass, dt, model.contact.stiffness_factor))
        .collect();
    let mut rng = Rng(21);
    let (mut sticking, mut sliding, mut beginning, mut forgotten) = (0, 0, 0, 0);
    for trial in 0..3 {
        let (u, v) = random_state(&model, &mut rng);
        let mut u: Vec<[f64; 3]> = u.iter().map(|x| x.map(|c| 0.05 * c)).collect();
        let v = round_v(&v);
        // Push half of the surface nodes within 1 cm of an obstacle (the
        // rest posture keeps 4 mm or more from each) into it, by up to 0.5 mm.
        for n in 0..model.n_nodes {
            if !model.on_surface[n] || rng.next() < 0.0 {
                continue;
            }
            let x0 = model.reference_positions[n];
            let x = [0, 1, 2].map(|i| x0[i] + u[n][i]);
            for grid in &model.obstacles {
                if let Some((d, g)) = grid.sample(x) {
                    let len = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
                    if d < 1e-2 && d > -grid.thickness_m && len > 0.0 {
                        let push = d + 2.5e-4 * (1.0 + rng.next());
                        for i in 0..3 {
                            u[n][i] -= push * g[i] / len;
                        }
                        break;
                    }
                }
            }
        }
        // Anchors rounded to f32 (what the GPU holds).
        let mut stick = vec![[f64::NAN; 3]; model.n_nodes * per];
        for n in 0..model.n_nodes {
            if !model.on_surface[n] {
                continue;
            }
            let x0 = model.reference_positions[n];
            let x = [0, 1, 2].map(|i| x0[i] + u[n][i]);
            for (o, grid) in model.obstacles.iter().enumerate() {
                let contact = match grid.sample(x) {
                    Some((d, _)) if d < 0.0 && d > -grid.thickness_m => Some(-d),
                    _ => None,
                };
                let a = &mut stick[n * per + o];
                match contact {
                    Some(depth) if rng.next() > -0.6 => {
                        let r = 2.0 * 0.3 * depth * (0.5 + 0.5 * rng.next());
                        let dir = [rng.next(), rng.next(), rng.next()];
                        let len = (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]).sqrt();
                        *a = [0, 1, 2].map(|i| (u[n][i] + r * dir[i] / len) as f32 as f64);
                    }
                    None if rng.next() > 0.5 => {
                        *a = u[n].map(|c| (c + 1e-4) as f32 as f64);
                    }
                    _ => {}
                }
            }
        }
        let forces = random_forces(&model, &mut rng);
        gpu.set_state(0, &u, &v).unwrap();
        gpu.set_forces(0, &forces).unwrap();
        gpu.set_stick_anchors(0, &stick).unwrap();
        let step = NodeStep {
            time: 0.02,
            time_next: 0.02 + dt,
            dt,
            dt_velocity: dt,
        };
        gpu.run_node_update(step, 7).unwrap();
        let gu = gpu.displacements_of(0).unwrap();
        let gv = gpu.velocities_of(0).unwrap();
        let gs = gpu.stick_anchors_of(0).unwrap();
        let (mut cu, mut cv, mut cs) = (u.clone(), v.clone(), stick.clone());
        let mut work = vec![0.0; model.n_nodes];
        node_update_with_friction(
            &model, step, &forces, &contact_k, &mut cu, &mut cv, &mut work, &mut cs,
        )
        .unwrap();
        // What the CPU did with each anchor.
        for (before, after) in stick.iter().zip(&cs) {
            match (before[0].is_nan(), after[0].is_nan()) {
                (true, false) => beginning += 1,
                (false, true) => forgotten += 1,
                (false, false) if before == after => sticking += 1,
                (false, false) => sliding += 1,
                _ => {}
            }
        }
        let vscale = cv.iter().flatten().fold(0.0f64, |s, x| s.max(x.abs()));
        let uscale = dt * vscale;
        let big = cu.iter().flatten().fold(0.0f64, |s, x| s.max(x.abs()));
        let (mut du, mut dv, mut ds) = (0.0f64, 0.0f64, 0.0f64);
        for n in 0..model.n_nodes {
            for i in 0..3 {
                du = du.max((gu[n][i] - cu[n][i]).abs() / uscale);
                dv = dv.max((gv[n][i] - cv[n][i]).abs() / vscale);
            }
        }
        for (k, (g, c)) in gs.iter().zip(&cs).enumerate() {
            assert_eq!(
                g[0].is_nan(),
                c[0].is_nan(),
                "trial {trial}: anchor {k} (node {}, obstacle {}): gpu {g:?} cpu {c:?}",
                k / per,
                k % per
            );
            if !c[0].is_nan() {
                for i in 0..3 {
                    ds = ds.max((g[i] - c[i]).abs() / big);
                }
            }
        }
        eprintln!(
            "node_update with friction, trial {trial}: u {du:.2e}, v {dv:.2e}, anchors {ds:.2e} of max |u|"
        );
        assert!(du < 1e-3 && dv < 1e-5, "trial {trial}: u {du:e}, v {dv:e}");
        assert!(ds < 1e-5, "trial {trial}: anchors {ds:e}");
    }
    eprintln!(
        "anchors: {beginning} set, {sticking} sticking, {sliding} sliding, {forgotten} forgotten"
    );
    assert!(
        beginning > 0 && sticking > 0 && sliding > 0 && forgotten > 0,
        "every case of the law must occur"
    );
}

/// The anchors' term of the node pass alone: no element forces, so the
/// velocity change is gravity, contact and the anchors' pull; the test
/// checks that the pull is there (against the same model without anchors)
/// and that the GPU's matches the CPU's `anchor_force`, at a time when the
/// left styloglossus ramp is still off (t < 10 ms) and when it is on.
#[test]
fn anchor_force_in_node_update_matches_cpu() {
    let ctx = gpu_or_skip!("anchor_force_in_node_update_matches_cpu");
    let model = rich_model();
    assert!(
        !model.anchors.is_empty(),
        "the default tongue has styloid anchors"
    );
    let mut bare = model.clone();
    bare.anchors = Default::default();
    let mut gpu = GpuSimulation::single(ctx, &model).unwrap();
    let mut gpu_bare = GpuSimulation::single(ctx, &bare).unwrap();
    let dt = gpu.time_step();
    let contact_k: Vec<f64> = model
        .mass
        .iter()
        .map(|&mass| contact_stiffness(mass, dt, model.contact.stiffness_factor))
        .collect();
    let forces = vec![[[0.0; 3]; 8]; model.n_elements];
    let mut rng = Rng(5);
    for (trial, t) in [0.005, 0.04].into_iter().enumerate() {
        let (u, v) = random_state(&model, &mut rng);
        let u: Vec<[f64; 3]> = u.iter().map(|x| x.map(|c| 0.05 * c)).collect();
        let v = round_v(&v);
        gpu.set_state(0, &u, &v).unwrap();
        gpu.set_forces(0, &forces).unwrap();
        let step = NodeStep {
            time: t,
            time_next: t + dt,
            dt,
            dt_velocity: dt,
        };
        gpu.run_node_update(step, 3).unwrap();
        let gv = gpu.velocities_of(0).unwrap();
        gpu_bare.set_state(0, &u, &v).unwrap();
        gpu_bare.set_forces(0, &forces).unwrap();
        gpu_bare.run_node_update(step, 3).unwrap();
        let gv_bare = gpu_bare.velocities_of(0).unwrap();
        let run = |m: &Model| {
            let (mut cu, mut cv) = (u.clone(), v.clone());
            let mut work = vec![0.0; m.n_nodes];
            node_update(m, step, &forces, &contact_k, &mut cu, &mut cv, &mut work).unwrap();
            cv
        };
        let cv = run(&model);
        let without = run(&bare);
        // The velocity change due to the anchors alone on each side.
        let delta = |a: &[[f64; 3]], b: &[[f64; 3]]| -> Vec<[f64; 3]> {
            a.iter()
                .zip(b)
                .map(|(x, y)| [x[0] - y[0], x[1] - y[1], x[2] - y[2]])
                .collect()
        };
        let (cpu_pull, gpu_pull) = (delta(&cv, &without), delta(&gv, &gv_bare));
        let pull = max_norm(&cpu_pull);
        let err = max_difference(&gpu_pull, &cpu_pull);
        let whole = max_difference(&gv, &cv);
        let vscale = max_norm(&cv);
        eprintln!(
            "anchors trial {trial} (t = {t} s): their velocity change {pull:.3e} m/s, gpu - cpu {err:.2e} of it {:.1e}; whole update gpu - cpu {whole:.2e} m/s (max |v| {vscale:.2e})",
            err / pull
        );
        assert!(
            pull > 1e-3,
            "trial {trial}: the anchors do not pull ({pull:e} m/s)"
        );
        // f32: the pull's own rounding (1e-7) and that of the velocities it
        // is the difference of (|v| ~ 0.01-0.1 m/s at the anchored nodes).
        assert!(err < 1e-4 * pull, "trial {trial}: {err:e} vs {pull:e}");
        assert!(
            whole < 1e-6 * vscale,
            "trial {trial}: {whole:e} vs {vscale:e}"
        );
    }
}

#[test]
fn stable_time_step_pass_matches_cpu() {
    let ctx = gpu_or_skip!("stable_time_step_pass_matches_cpu");
    let model = rich_model();
    let mut gpu = GpuSimulation::single(ctx, &model).unwrap();
    let mut rng = Rng(3);
    let mut act = Vec::new();
    for time in [0.0, 0.03, 0.2] {
        let (u, v) = random_state(&model, &mut rng);
        gpu.set_state(0, &u, &round_v(&v)).unwrap();
        let got = gpu.run_stable_time_step(time).unwrap();
        model.activations_at(time, &mut act);
        let (want, _) = stable_time_step(&model, &u, &act);
        let rel = (got - want).abs() / want;
        eprintln!("stable_time_step at t = {time}: {got:.6e} vs {want:.6e} ({rel:.1e})");
        assert!(rel < 1e-5, "{got} vs {want}");
    }
}

/// The stable step with mass scaling: both sides take the element's
/// density as the tissue's times its mass scale. The scaled model's step
/// must differ from the unscaled one's for the test to mean anything.
#[test]
fn stable_time_step_pass_with_mass_scaling_matches_cpu() {
    let ctx = gpu_or_skip!("stable_time_step_pass_with_mass_scaling_matches_cpu");
    let (mesh, mut config) = rich_config();
    let plain = Model::new(&mesh, &config).unwrap();
    let rest = vec![[0.0; 3]; plain.n_nodes];
    let full = vec![plain.max_activation(); plain.channels.len()];
    let (unscaled, _) = stable_time_step(&plain, &rest, &full);
    // Scale to 1.5 times the smallest step: several elements get mass.
    config.time_step.mass_scaling_dt_s = Some(1.5 * plain.time_step.safety * unscaled);
    config.time_step.mass_scaling_above_cap = true;
    let model = Model::new(&mesh, &config).unwrap();
    let scaled = model.mass_scaling.as_ref().unwrap();
    assert!(scaled.elements > 0);
    let mut gpu = GpuSimulation::single(ctx, &model).unwrap();
    let mut rng = Rng(5);
    let mut act = Vec::new();
    for time in [0.0, 0.03] {
        let (u, v) = random_state(&model, &mut rng);
        gpu.set_state(0, &u, &round_v(&v)).unwrap();
        let got = gpu.run_stable_time_step(time).unwrap();
        model.activations_at(time, &mut act);
        let (want, _) = stable_time_step(&model, &u, &act);
        let (without, _) = stable_time_step(&plain, &u, &act);
        let rel = (got - want).abs() / want;
        eprintln!(
            "stable_time_step with mass scaling at t = {time}: {got:.6e} vs {want:.6e} ({rel:.1e}); unscaled {without:.6e}"
        );
        assert!(rel < 1e-5, "{got} vs {want}");
        assert!(
            (want - without).abs() > 1e-3 * without,
            "scaling changed nothing"
        );
    }
}

/// A mass-scaled run, CPU against GPU: the GPU reads the scaled node
/// masses from its node data and the mass scales from its element data,
/// and takes the same steps.
#[test]
fn mass_scaled_ggp_on_the_coarse_tongue_matches_cpu() {
    let ctx = gpu_or_skip!("mass_scaled_ggp_on_the_coarse_tongue_matches_cpu");
    let (mesh, mut config) = coarse_config();
    config.activations = vec![(m("GGP"), constant(0.1))];
    let plain = Model::new(&mesh, &config).unwrap();
    let dt0 = Simulation::new(plain).unwrap().time_step_stats().initial_s;
    config.time_step.mass_scaling_dt_s = Some(1.3 * dt0);
    config.time_step.mass_scaling_above_cap = true;
    let model = Model::new(&mesh, &config).unwrap();
    assert!(model.mass_scaling.as_ref().unwrap().elements > 0);
    let mut cpu = Simulation::new(model.clone()).unwrap();
    cpu.advance_to(0.1).unwrap();
    let (gpu, gu) = gpu_run(ctx, &model, 0.1);
    let scale = max_norm(&cpu.state.u);
    let diff = max_difference(&gu, &cpu.state.u);
    eprintln!(
        "GGP 0.1 with mass scaling, 100 ms, coarse: max |u| {:.4} mm, max |u_gpu - u_cpu| {:.3e} mm ({:.2e} of max); steps cpu {} gpu {}",
        scale * 1e3,
        diff * 1e3,
        diff / scale,
        cpu.state.step,
        gpu.step_count()
    );
    assert!(scale > 1e-4, "GGP should move the tongue: {scale}");
    assert!(diff <= 1e-3 * scale, "{diff} vs {scale}");
}

/// The viscoelastic term of `element_forces` (and the trial update of
/// `element_outputs`) on random Prony histories. The history is that of a
/// random earlier state (S_iso of that state and the instantaneous Q_i)
/// with the Q_i then perturbed at random by 30% of the element's stress,
/// rounded to f32 so that both sides start from the same numbers; h spans
/// the first step (0), h << tau_1 and h ~ tau_1.
///
/// Tolerances, f32 against f64: the forces as in
/// element_forces_pass_matches_cpu (1e-3 of the element's largest nodal
/// force; the viscous stress is of the order of the elastic one and is
/// formed from it, so it adds no worse cancellation). The new internal
/// variables relative to the element's largest one: S_iso = F^-1 P_iso
/// carries the deviatoric cancellation of P_iso (~1e-5 relative at these
/// 10% gradients), and Q_i(n) = decay Q_i(n-1) + g_i factor (S_iso(n) -
/// S_iso(n-1)) adds a difference of two such numbers: 1e-4. The factors
/// exp(-x) and (1 - exp(-x)) / x come from the shaders' own polynomials
/// (relative error ~1e-7).
#[test]
fn element_forces_pass_with_prony_history_matches_cpu() {
    let ctx = gpu_or_skip!("element_forces_pass_with_prony_history_matches_cpu");
    let (mesh, mut config) = rich_config();
    config.tissue.prony = three_term_prony();
    let model = Model::new(&mesh, &config).unwrap();
    let stride = model.history_stride();
    assert!(stride > 0);
    let mut gpu = GpuSimulation::single(ctx, &model).unwrap();
    let mut rng = Rng(11);
    let mut act = Vec::new();
    for (trial, (time, h)) in [(0.0, 0.0), (0.03, 1e-5), (0.2, 3e-3)]
        .into_iter()
        .enumerate()
    {
        // The history of an earlier state, perturbed.
        let (u0, v0) = random_state(&model, &mut rng);
        model.activations_at(time, &mut act);
        let rest = InternalState::rest(&model);
        let mut earlier = rest.clone();
        let mut scratch = vec![[[0.0; 3]; 8]; model.n_elements];
        element_forces_with_internal(
            &model,
            &u0,
            &v0,
            &act,
            rest.view(&model, 0.0),
            earlier.view_mut(),
            &mut scratch,
        )
        .unwrap();
        let mut history = earlier.prony;
        let slot = glossa::terms::prony::STRAIN_SLOT;
        for el in history.chunks_mut(stride) {
            let scale = el[..6].iter().fold(0.0f64, |s, x| s.max(x.abs()));
            for q in el[6..slot].iter_mut() {
                *q += 0.3 * scale * rng.next();
            }
            // I1bar - 3 of the earlier state, perturbed by 30% and kept >= 0.
            el[slot] = (el[slot] * (1.0 + 0.3 * rng.next())).max(0.0);
            for x in el.iter_mut() {
                *x = *x as f32 as f64;
            }
        }
        let (u, v) = random_state(&model, &mut rng);
        let v = round_v(&v);
        let prev = InternalState {
            prony: history,
            rates: random_rates(&model, &mut rng),
        };
        gpu.set_state(0, &u, &v).unwrap();
        gpu.set_internal(0, &prev).unwrap();
        gpu.run_element_forces_after(time, h).unwrap();
        let got = gpu.forces_of(0).unwrap();
        let got_next = gpu.internal_next_of(0).unwrap().prony;
        let mut want = vec![[[0.0; 3]; 8]; model.n_elements];
        let mut next = prev.clone();
        element_forces_with_internal(
            &model,
            &u,
            &v,
            &act,
            prev.view(&model, h),
            next.view_mut(),
            &mut want,
        )
        .unwrap();
        let want_next = next.prony;
        // The viscous stress must matter for the test to mean anything.
        let mut elastic = vec![[[0.0; 3]; 8]; model.n_elements];
        let mut plain = model.clone();
        plain.tissue.prony = Default::default();
        let plain_prev = InternalState {
            prony: vec![],
            rates: prev.rates.clone(),
        };
        let mut plain_next = plain_prev.clone();
        element_forces_with_internal(
            &plain,
            &u,
            &v,
            &act,
            plain_prev.view(&model, h),
            plain_next.view_mut(),
            &mut elastic,
        )
        .unwrap();
        let (mut worst, mut viscous_share, mut worst_q) = (0.0f64, 0.0f64, 0.0f64);
        for e in 0..model.n_elements {
            let scale = want[e]
                .iter()
                .flatten()
                .fold(0.0f64, |s, x| s.max(x.abs()))
                .max(1e-30);
            for a in 0..8 {
                for i in 0..3 {
                    worst = worst.max((got[e][a][i] - want[e][a][i]).abs() / scale);
                    viscous_share =
                        viscous_share.max((elastic[e][a][i] - want[e][a][i]).abs() / scale);
                }
            }
            let w = &want_next[e * stride..(e + 1) * stride];
            let g = &got_next[e * stride..(e + 1) * stride];
            let qscale = w.iter().fold(0.0f64, |s, x| s.max(x.abs())).max(1e-30);
            for k in 0..stride {
                worst_q = worst_q.max((g[k] - w[k]).abs() / qscale);
            }
        }
        eprintln!(
            "element_forces with Prony history, trial {trial} (h = {h:e} s): forces {worst:.2e}, \
             new internal variables {worst_q:.2e}; viscous share of the forces up to {viscous_share:.2}"
        );
        assert!(
            viscous_share > 0.05,
            "trial {trial}: the viscous stress is negligible"
        );
        assert!(worst < 1e-3, "trial {trial}: forces {worst:e}");
        assert!(
            worst_q < 1e-4,
            "trial {trial}: internal variables {worst_q:e}"
        );

        // The output pass: a trial update of the same history, nothing stored.
        let outs = gpu.element_outputs_after(h).unwrap().remove(0);
        assert_eq!(
            gpu.internal_of(0).unwrap(),
            prev,
            "the output pass wrote the internal variables"
        );
        let mut act0 = Vec::new();
        model.activations_at(0.0, &mut act0);
        let mut want_out = Vec::new();
        element_outputs(&model, &u, &v, &act0, prev.view(&model, h), &mut want_out);
        let scale = want_out
            .iter()
            .map(|o| o.von_mises_stress)
            .fold(0.0, f64::max);
        let diff = outs
            .iter()
            .zip(&want_out)
            .map(|(g, w)| (g.von_mises_stress - w.von_mises_stress).abs())
            .fold(0.0, f64::max);
        eprintln!(
            "element_outputs with Prony history: von Mises stress {:.2e} of the largest",
            diff / scale
        );
        assert!(diff < 1e-3 * scale, "von Mises stress {diff} vs {scale}");
    }
}

#[test]
fn element_outputs_pass_matches_cpu() {
    let ctx = gpu_or_skip!("element_outputs_pass_matches_cpu");
    let model = rich_model();
    let mut gpu = GpuSimulation::single(ctx, &model).unwrap();
    let mut rng = Rng(4);
    let (u, v) = random_state(&model, &mut rng);
    let v = round_v(&v);
    gpu.set_state(0, &u, &v).unwrap();
    let got = gpu.element_outputs().unwrap().remove(0);
    let mut act = Vec::new();
    model.activations_at(0.0, &mut act);
    let mut want = Vec::new();
    element_outputs(
        &model,
        &u,
        &v,
        &act,
        InternalState::rest(&model).view(&model, 0.0),
        &mut want,
    );
    let field = |o: &ElementOutput| {
        [
            o.von_mises_strain,
            o.von_mises_stress,
            o.fibre_stretch,
            o.activation,
            o.jacobian,
            o.strain_energy,
            o.current_volume,
            o.hourglass_energy,
        ]
    };
    let names = [
        "von_mises_strain",
        "von_mises_stress",
        "fibre_stretch",
        "activation",
        "jacobian",
        "strain_energy",
        "current_volume",
        "hourglass_energy",
    ];
    for k in 0..names.len() {
        let scale = want
            .iter()
            .map(|o| field(o)[k].abs())
            .fold(0.0, f64::max)
            .max(1e-30);
        let worst = got
            .iter()
            .zip(&want)
            .map(|(g, w)| (field(g)[k] - field(w)[k]).abs() / scale)
            .fold(0.0, f64::max);
        eprintln!(
            "element_outputs {}: worst difference {worst:.2e} of the largest",
            names[k]
        );
        // Eigenvalues by the trigonometric form lose ~sqrt(eps) where two are close.
        assert!(worst < 1e-3, "{}: {worst:e}", names[k]);
    }
}

fn max_norm(u: &[[f64; 3]]) -> f64 {
    u.iter()
        .map(|x| (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt())
        .fold(0.0, f64::max)
}

fn max_difference(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| {
            ((x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2) + (x[2] - y[2]).powi(2)).sqrt()
        })
        .fold(0.0, f64::max)
}

/// A CPU run of `model` to `t_end`, and its conditioning: how far it ends
/// from the same run with its velocities rounded to f32 once at 1 ms,
/// relative to its largest displacement. A GPU run (f32) can be held to
/// the CPU's only where that is small (see a_batch_of_8_equals_8_single_runs).
fn cpu_run_with_conditioning(model: &Model, t_end: f64) -> (Simulation, f64) {
    let mut cpu = Simulation::new(model.clone()).unwrap();
    let mut rounded = Simulation::new(model.clone()).unwrap();
    cpu.advance_to(0.001).unwrap();
    rounded.advance_to(0.001).unwrap();
    for v in rounded.state.v.iter_mut() {
        *v = v.map(|c| c as f32 as f64);
    }
    cpu.advance_to(t_end).unwrap();
    rounded.advance_to(t_end).unwrap();
    let self_diff = max_difference(&cpu.state.u, &rounded.state.u) / max_norm(&cpu.state.u);
    (cpu, self_diff)
}

/// A single GPU run of `model` to `t_end`, which must end without error,
/// and its displacements.
fn gpu_run(ctx: &GpuContext, model: &Model, t_end: f64) -> (GpuSimulation, Vec<[f64; 3]>) {
    let mut gpu = GpuSimulation::single(ctx, model).unwrap();
    gpu.advance_to(t_end).unwrap();
    assert!(gpu.first_error().is_none(), "{:?}", gpu.first_error());
    let u = gpu.displacements().unwrap().remove(0);
    (gpu, u)
}

#[test]
fn ggp_500ms_on_the_coarse_tongue_matches_cpu() {
    let ctx = gpu_or_skip!("ggp_500ms_on_the_coarse_tongue_matches_cpu");
    let (mesh, mut config) = coarse_config();
    config.activations = vec![(m("GGP"), constant(0.1))];
    let model = Model::new(&mesh, &config).unwrap();
    let mut cpu = Simulation::new(model.clone()).unwrap();
    cpu.advance_to(0.5).unwrap();
    let (gpu, gu) = gpu_run(ctx, &model, 0.5);
    let scale = max_norm(&cpu.state.u);
    let diff = max_difference(&gu, &cpu.state.u);
    eprintln!(
        "GGP 0.1, 500 ms, coarse: max |u| {:.4} mm, max |u_gpu - u_cpu| {:.3e} mm ({:.2e} of max); steps cpu {} gpu {}",
        scale * 1e3,
        diff * 1e3,
        diff / scale,
        cpu.state.step,
        gpu.step_count()
    );
    assert!(scale > 1e-4, "GGP should move the tongue: {scale}");
    assert!(diff <= 1e-3 * scale, "{diff} vs {scale}");
}

/// A viscoelastic tongue (three Prony terms) through a whole run, CPU
/// against GPU: the ping-pong history, h, and the instantaneous modulus in
/// the stable step (both backends take the same steps). The run must differ
/// from the elastic one for the test to mean anything.
#[test]
fn viscoelastic_ggp_on_the_coarse_tongue_matches_cpu() {
    let ctx = gpu_or_skip!("viscoelastic_ggp_on_the_coarse_tongue_matches_cpu");
    let (mesh, mut config) = coarse_config();
    config.activations = vec![(m("GGP"), constant(0.1))];
    config.tissue.prony = three_term_prony();
    let model = Model::new(&mesh, &config).unwrap();
    let t_end = 0.1;
    let mut cpu = Simulation::new(model.clone()).unwrap();
    cpu.advance_to(t_end).unwrap();
    let mut plain = model.clone();
    plain.tissue.prony = Default::default();
    let mut elastic = Simulation::new(plain).unwrap();
    elastic.advance_to(t_end).unwrap();
    let mut linear = model.clone();
    linear.tissue.prony.strain_sensitivity = 0.0;
    let mut quasi_linear = Simulation::new(linear).unwrap();
    quasi_linear.advance_to(t_end).unwrap();
    let (gpu, gu) = gpu_run(ctx, &model, t_end);
    let scale = max_norm(&cpu.state.u);
    let diff = max_difference(&gu, &cpu.state.u);
    let viscous = max_difference(&elastic.state.u, &cpu.state.u);
    let nonlinear = max_difference(&quasi_linear.state.u, &cpu.state.u);
    eprintln!(
        "viscoelastic GGP 0.1, {t_end} s, coarse: max |u| {:.4} mm, gpu - cpu {:.2e} of max, \
         elastic - viscoelastic {:.2e} of max, quasi-linear - strain-dependent {:.2e} of max; \
         steps cpu {} gpu {}, dt cpu {:.3e} gpu {:.3e}",
        scale * 1e3,
        diff / scale,
        viscous / scale,
        nonlinear / scale,
        cpu.state.step,
        gpu.step_count(),
        cpu.time_step(),
        gpu.time_step()
    );
    assert!(scale > 1e-4, "GGP should move the tongue: {scale}");
    assert!(
        viscous > 1e-2 * scale,
        "the Prony terms do not change the run"
    );
    assert!(
        nonlinear > 10.0 * diff,
        "the strain-dependent weights do not change the run beyond the f32 agreement"
    );
    assert!(diff <= 1e-3 * scale, "{diff} vs {scale}");
    let (a, b) = (cpu.time_step(), gpu.time_step());
    assert!((a - b).abs() < 1e-5 * a, "dt cpu {a} gpu {b}");
}

fn eight_patterns() -> Vec<Pattern> {
    let names = ["GGP", "GGA", "STY", "HG", "SL", "IL", "VERT", "TRANS"];
    names
        .iter()
        .enumerate()
        .map(|(k, n)| {
            let mut p = vec![(m(n), constant(0.05 + 0.01 * k as f64))];
            if k % 2 == 1 {
                p.push((
                    m("GGM"),
                    ActivationCurve::Ramp {
                        level: 0.1,
                        start_s: 0.0,
                        rise_s: 0.02,
                    },
                ));
            }
            p
        })
        .collect()
}

/// A batch of 8 patterns against 8 single GPU runs and 8 CPU runs.
///
/// The comparison with the CPU is meaningful only where the run is well
/// conditioned, and the test checks that it is: the CPU against itself
/// with its velocities rounded to f32 once at 1 ms must agree to 1e-6
/// before the GPU is held to 1e-3. Before the series elastic element
/// (`material::muscle`) the VERT and TRANS runs at the default
/// v_max = 10 /s failed that check (6e-2: the fibre's force-velocity
/// viscosity, taken explicitly, was unstable at the solver's step), and
/// this test ran at v_max = 1000 /s; it now runs at the defaults
/// (measured 8e-9 for VERT, and gpu - cpu 8e-5).
#[test]
fn a_batch_of_8_equals_8_single_runs() {
    let ctx = gpu_or_skip!("a_batch_of_8_equals_8_single_runs");
    let (mesh, mut config) = coarse_config();
    // One step size for all runs, so that the batch (which shares dt) and
    // the single runs take the same steps.
    config.time_step.fixed_dt_s = Some(1e-5);
    let model = Model::new(&mesh, &config).unwrap();
    let patterns = eight_patterns();
    let t_end = 0.03;
    // Chunks of 3, 3, 2: the chunking is exercised too.
    let mut batch =
        GpuSimulation::new(ctx, &model, &patterns, &BatchOptions { max_chunk: Some(3) }).unwrap();
    assert_eq!(batch.chunks(), 3);
    batch.advance_to(t_end).unwrap();
    let all = batch.displacements().unwrap();
    for (k, p) in patterns.iter().enumerate() {
        let mut single = GpuSimulation::new(
            ctx,
            &model,
            std::slice::from_ref(p),
            &BatchOptions::default(),
        )
        .unwrap();
        single.advance_to(t_end).unwrap();
        let su = single.displacements().unwrap().remove(0);
        let scale = max_norm(&su);
        let diff = max_difference(&all[k], &su);
        eprintln!("pattern {k}: max |u| {scale:.3e} m, batch - single {diff:.1e} m");
        assert!(scale > 0.0);
        assert!(diff <= 1e-6 * scale, "pattern {k}: {diff} vs {scale}");
        // The CPU, and the CPU with its velocities rounded to f32 at 1 ms
        // (the conditioning of the comparison: see above).
        let pm = model.with_activations(p).unwrap();
        let (cpu, self_diff) = cpu_run_with_conditioning(&pm, t_end);
        let cdiff = max_difference(&cpu.state.u, &su);
        eprintln!(
            "pattern {k}: cpu - gpu {:.1e} of max; cpu - cpu(f32 v at 1 ms) {self_diff:.1e}",
            cdiff / scale,
        );
        assert!(
            self_diff <= 1e-6,
            "pattern {k}: the CPU run is ill-conditioned ({self_diff:.1e} of max from one f32 \
             rounding): the GPU cannot be compared with it"
        );
        assert!(cdiff <= 1e-3 * scale, "pattern {k}: cpu {cdiff} vs {scale}");
    }
}

/// The default tongue's fixed sets and styloid anchors
/// ([`ModelConfig::for_tongue`], without its obstacles) with the
/// styloglossus on, CPU against GPU: the anchors' pull through a whole run.
#[test]
fn styloglossus_with_anchors_on_the_coarse_tongue_matches_cpu() {
    let ctx = gpu_or_skip!("styloglossus_with_anchors_on_the_coarse_tongue_matches_cpu");
    let t = tongue::generate(Resolution::Coarse);
    let mut config = ModelConfig::for_tongue(&t);
    config.activations = vec![(m("STY"), constant(0.1))];
    // Only a well-conditioned run can be compared (see
    // a_batch_of_8_equals_8_single_runs): with the obstacles the CPU against
    // its f32-rounded self differs by 2e-3 to 5e-3 at 100 ms (contact
    // switching on and off), so they are left out here (the node pass's
    // contact term is compared alone in node_update_pass_matches_cpu).
    config.obstacles.clear();
    let model = Model::new(&t.mesh, &config).unwrap();
    assert!(!model.anchors.is_empty());
    let t_end = 0.1;
    let (cpu, self_diff) = cpu_run_with_conditioning(&model, t_end);
    eprintln!("cpu - cpu(f32 v at 1 ms): {self_diff:.1e} of max");
    assert!(
        self_diff < 1e-5,
        "the CPU run is ill-conditioned: {self_diff:.1e}"
    );
    let (gpu, gu) = gpu_run(ctx, &model, t_end);
    let scale = max_norm(&cpu.state.u);
    let diff = max_difference(&gu, &cpu.state.u);
    eprintln!(
        "STY 0.1 with anchors, {t_end} s, coarse: max |u| {:.4} mm, gpu - cpu {:.2e} of max; steps cpu {} gpu {}",
        scale * 1e3,
        diff / scale,
        cpu.state.step,
        gpu.step_count()
    );
    assert!(scale > 1e-4, "STY should move the tongue: {scale}");
    assert!(diff <= 1e-3 * scale, "{diff} vs {scale}");
}

#[test]
fn inversion_is_reported_as_the_cpu_reports_it() {
    let ctx = gpu_or_skip!("inversion_is_reported_as_the_cpu_reports_it");
    let (mesh, config) = coarse_config();
    let model = Model::new(&mesh, &config).unwrap();
    // Push one node of element 100 through its opposite face.
    let e = 100;
    let conn = model.elements[e];
    let x = |a: usize| model.reference_positions[conn[a] as usize];
    let mut u = vec![[0.0; 3]; model.n_nodes];
    let (p0, p6) = (x(0), x(6));
    u[conn[0] as usize] = [0, 1, 2].map(|i| 1.5 * (p6[i] - p0[i]));
    let v = vec![[0.0; 3]; model.n_nodes];
    let mut cpu = Simulation::new(model.clone()).unwrap();
    cpu.state.u = u.clone();
    let want = cpu.step().unwrap_err();
    let mut gpu = GpuSimulation::single(ctx, &model).unwrap();
    gpu.set_state(0, &u, &v).unwrap();
    gpu.advance_to(3.0 * gpu.time_step()).unwrap();
    let got = gpu.pattern_error(0).expect("the GPU reports the inversion");
    match (got, &want) {
        (
            SolverError::ElementInverted {
                element: a,
                step: sa,
                jacobian: ja,
                ..
            },
            SolverError::ElementInverted {
                element: b,
                step: sb,
                jacobian: jb,
                ..
            },
        ) => {
            assert_eq!(a, b);
            assert_eq!(sa, sb);
            assert!((ja - jb).abs() < 1e-4 * jb.abs().max(1.0), "{ja} vs {jb}");
        }
        other => panic!("expected two inversions, got {other:?}"),
    }
    eprintln!("GPU: {got}\nCPU: {want}");
}

/// `glossa simulate --backend gpu` with software adapters allowed: the
/// coarse tongue (with its styloid anchors) runs on the GPU and the
/// summary and log say which adapter ran.
#[test]
fn simulate_with_backend_gpu_says_gpu_in_its_summary() {
    let ctx = gpu_or_skip!("simulate_with_backend_gpu_says_gpu_in_its_summary");
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("run");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_glossa"))
        .env("GLOSSA_ALLOW_SOFTWARE_GPU", "1")
        .args([
            "simulate",
            "--mesh",
            "coarse",
            "--muscle",
            "STY",
            "--activation",
            "0.1",
            "--duration",
            "0.005",
            "--frame-interval",
            "0.0025",
            "--backend",
            "gpu",
            "--quiet",
            "--out",
        ])
        .arg(&out_dir)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap())
            .unwrap();
    let backend = json["backend"].as_str().unwrap();
    eprintln!("summary backend: {backend}");
    assert!(backend.starts_with("gpu: "), "{backend}");
    assert!(backend.contains(ctx.adapter_name()), "{backend}");
    assert!(stderr.contains("backend gpu: "), "{stderr}");
    assert_eq!(json["status"], "completed");
    assert!((json["simulated_s"].as_f64().unwrap() - 0.005).abs() < 1e-9);
    assert!(json["max_displacement_m"].as_f64().unwrap() > 0.0);
    // The GPU's maxima are read back between blocks of steps: at every
    // progress report, 1/200 of the duration.
    assert_eq!(json["max_displacement_checked"], "every 0.000025 s");
    assert_eq!(json["max_von_mises_checked"], "every 0.000025 s");
    assert_eq!(json["frames"].as_array().unwrap().len(), 3);
    // Each muscle's maxima are no smaller than those of its elements in any
    // frame (the frames are among the states read back), and STY's are set.
    let mesh = tongue::generate(Resolution::Coarse).mesh;
    let mut largest = vec![[0.0f64; 2]; mesh.muscles.len()];
    for f in json["frames"].as_array().unwrap() {
        let frame = glossa::mesh::vtu::read_frame(&out_dir.join(f.as_str().unwrap())).unwrap();
        let strain = &frame.cell_data["von_mises_strain"].1;
        let stress = &frame.cell_data["von_mises_stress"].1;
        for (m, set) in mesh.muscles.iter().enumerate() {
            for &e in &set.elements {
                largest[m][0] = largest[m][0].max(strain[e as usize]);
                largest[m][1] = largest[m][1].max(stress[e as usize]);
            }
        }
    }
    for (set, [strain, stress]) in mesh.muscles.iter().zip(largest) {
        let summary = &json["muscles"][set.name.to_string()];
        let (s, p) = (
            summary["max_von_mises_strain"].as_f64().unwrap(),
            summary["max_von_mises_stress_pa"].as_f64().unwrap(),
        );
        assert!(s >= strain && p >= stress, "{}: {s} {p}", set.name);
    }
    assert!(
        json["muscles"]["STY"]["max_von_mises_strain"]
            .as_f64()
            .unwrap()
            > 0.0
    );
    assert!(
        json["muscles"]["STY"]["max_von_mises_stress_pa"]
            .as_f64()
            .unwrap()
            > 0.0
    );
}

/// Nothing is refused any more: a model with contact friction and a
/// viscoelastic tissue (the default tongue with its obstacles and styloid
/// anchors, supine gravity, SL on: the tip and blade reach the palate and
/// the teeth within 15 ms) runs on both backends, and they agree.
///
/// Contact makes the run less well conditioned than the contact-free ones
/// (nodes enter and leave contact, and stick or slide, on thresholds that
/// a rounding can move): the CPU against itself with its velocities
/// rounded to f32 once at 1 ms is the measure of what an f32 backend can
/// match, and the GPU is held to 1e-3 of the largest displacement or to 3
/// times that measure, whichever is larger (both printed; measured 9e-3
/// and 1e-2 at 100 ms: the tip strikes the palate at ~1 m/s). The block of
/// `friction_on_a_tilted_floor_matches_cpu` is the well-conditioned check.
#[test]
fn friction_and_viscoelasticity_run_on_both_backends() {
    let ctx = gpu_or_skip!("friction_and_viscoelasticity_run_on_both_backends");
    let t = tongue::generate(Resolution::Coarse);
    let mut config = ModelConfig::for_tongue(&t);
    config.activations = vec![(m("SL"), constant(0.2))];
    config.solver.gravity_m_s2 = [-9.81, 0.0, 0.0];
    config.contact.friction_coefficient = 0.3;
    config.tissue.prony.g[0] = 0.5;
    config.tissue.prony.tau_s[0] = 0.01;
    let model = Model::new(&t.mesh, &config).unwrap();
    assert!(model.has_friction() && model.history_stride() > 0);
    let t_end = 0.1;
    let (cpu, self_diff) = cpu_run_with_conditioning(&model, t_end);
    let in_contact = cpu
        .stick_anchors()
        .iter()
        .filter(|a| !a[0].is_nan())
        .count();
    let (mut gpu, gu) = gpu_run(ctx, &model, t_end);
    let gpu_contact = gpu
        .stick_anchors_of(0)
        .unwrap()
        .iter()
        .filter(|a| !a[0].is_nan())
        .count();
    let scale = max_norm(&cpu.state.u);
    let diff = max_difference(&gu, &cpu.state.u) / scale;
    eprintln!(
        "SL 0.2, friction 0.3, Prony, gravity, {t_end} s, coarse: max |u| {:.4} mm, \
         gpu - cpu {diff:.2e} of max, cpu - cpu(f32 v at 1 ms) {self_diff:.2e}; \
         nodes in contact cpu {in_contact} gpu {gpu_contact}; steps cpu {} gpu {}",
        scale * 1e3,
        cpu.state.step,
        gpu.step_count()
    );
    assert!(
        in_contact > 0,
        "no node touches an obstacle: friction is not exercised"
    );
    assert!(scale > 1e-4, "the tongue should move: {scale}");
    assert!(
        diff <= (1e-3f64).max(3.0 * self_diff),
        "gpu - cpu {diff:e} (cpu against its f32-rounded self {self_diff:e})"
    );
}

/// A viscoelastic block on a rigid floor under gravity tilted by theta
/// (the inclined plane of tests/friction.rs, with mass damping so that the
/// normal load settles), on both backends: it sticks for tan theta = 0.3 <
/// mu_f = 0.5 and slides for tan theta = 0.45 > mu_f = 0.25. Every bottom
/// node is in contact throughout, so the run is well conditioned (the
/// CPU against its f32-rounded self is checked) and the GPU is held to
/// 1e-3 of the largest displacement.
#[test]
fn friction_on_a_tilted_floor_matches_cpu() {
    let ctx = gpu_or_skip!("friction_on_a_tilted_floor_matches_cpu");
    let floor = common::floor();
    let mesh = glossa::mesh::block([2, 2, 1], [0.01, 0.01, 0.005]);
    for (mu, tan_theta) in [(0.5, 0.3), (0.25, 0.45)] {
        let mut config = ModelConfig {
            solver: glossa::model::SolverParams {
                damping_alpha_per_s: 50.0,
                gravity_m_s2: [tan_theta * 9.81, 0.0, -9.81],
                ..Default::default()
            },
            obstacles: vec![floor.clone()],
            ..Default::default()
        };
        config.tissue.yeoh.c10_pa = 2e4;
        config.tissue.yeoh.c20_pa = 0.0;
        config.tissue.prony.g[0] = 0.5;
        config.tissue.prony.tau_s[0] = 0.01;
        config.contact.friction_coefficient = mu;
        let model = Model::new(&mesh, &config).unwrap();
        let t_end = 0.1;
        let (cpu, self_diff) = cpu_run_with_conditioning(&model, t_end);
        let (mut gpu, gu) = gpu_run(ctx, &model, t_end);
        let mean_x = |u: &[[f64; 3]]| common::mean_x_displacement(&model, u);
        let in_contact = cpu
            .stick_anchors()
            .iter()
            .filter(|a| !a[0].is_nan())
            .count();
        let gpu_contact = gpu
            .stick_anchors_of(0)
            .unwrap()
            .iter()
            .filter(|a| !a[0].is_nan())
            .count();
        let scale = max_norm(&cpu.state.u);
        let diff = max_difference(&gu, &cpu.state.u) / scale;
        eprintln!(
            "block, mu {mu}, tan theta {tan_theta}, {t_end} s: mean x cpu {:.4e} m gpu {:.4e} m \
             (frictionless {:.4e} m); gpu - cpu {diff:.2e} of max |u|, cpu - cpu(f32 v) \
             {self_diff:.2e}; nodes in contact cpu {in_contact} gpu {gpu_contact}",
            mean_x(&cpu.state.u),
            mean_x(&gu),
            0.5 * tan_theta * 9.81 * t_end * t_end
        );
        assert!(in_contact >= 9, "the bottom nodes must be in contact");
        assert_eq!(in_contact, gpu_contact);
        assert!(self_diff < 1e-5, "ill-conditioned: {self_diff:e}");
        let free = 0.5 * tan_theta * 9.81 * t_end * t_end;
        let (xc, xg) = (mean_x(&cpu.state.u), mean_x(&gu));
        if tan_theta < mu {
            // Both stick. The displacement is then the elastic shear and the
            // penetration of the penalty springs, ~1e-7 m: below what f32
            // positions resolve to 1e-3 (the trilinear distance at x ~ 1 cm
            // is good to ~1e-8 m), so the mean creep is compared to 2%.
            assert!(xc.abs() < 1e-3 * free && xg.abs() < 1e-3 * free);
            assert!(
                (xg - xc).abs() < 2e-2 * xc.abs(),
                "creep gpu {xg:e} cpu {xc:e}"
            );
        } else {
            assert!(xc > 0.1 * free, "the block should slide: {xc:e}");
            assert!(diff < 1e-3, "gpu - cpu {diff:e} of max |u|");
        }
    }
}

/// The GPU's first step is the CPU's, `initial_dt_s` included.
#[test]
fn the_initial_step_is_the_cpus_on_the_gpu() {
    let ctx = gpu_or_skip!("the_initial_step_is_the_cpus_on_the_gpu");
    let (mesh, mut config) = coarse_config();
    let automatic = Model::new(&mesh, &config).unwrap();
    let dt = Simulation::new(automatic.clone()).unwrap().time_step();
    let gpu = GpuSimulation::single(ctx, &automatic).unwrap();
    assert!(
        (gpu.time_step() - dt).abs() < 1e-6 * dt,
        "{} vs {dt}",
        gpu.time_step()
    );
    config.time_step.initial_dt_s = Some(0.5 * dt);
    let model = Model::new(&mesh, &config).unwrap();
    assert_eq!(
        Simulation::new(model.clone()).unwrap().time_step(),
        0.5 * dt
    );
    let gpu = GpuSimulation::single(ctx, &model).unwrap();
    assert!(
        (gpu.time_step() - 0.5 * dt).abs() < 1e-6 * dt,
        "{} vs {}",
        gpu.time_step(),
        0.5 * dt
    );
    config.time_step.initial_dt_s = Some(2.0 * dt / config.time_step.safety);
    let model = Model::new(&mesh, &config).unwrap();
    assert!(matches!(
        GpuSimulation::single(ctx, &model),
        Err(glossa::backend::gpu::GpuError::Solver(
            SolverError::UnstableInitialStep { .. }
        ))
    ));
}

/// The tissue's fibre reinforcement (terms/anisotropy) in the element,
/// stable-step and output passes against the CPU's: the rich model with a
/// reinforcement along one direction in every element and along the
/// muscles' fibres. Its share of the forces must be material for the
/// comparison to mean anything: the CPU forces with and without it differ
/// by more than 1% of the largest.
#[test]
fn anisotropic_tissue_passes_match_cpu() {
    let ctx = gpu_or_skip!("anisotropic_tissue_passes_match_cpu");
    let (mesh, base) = rich_config();
    let isotropic = Model::new(&mesh, &base).unwrap();
    let mut fields = ENERGY_AND_STRESS.to_vec();
    fields.push(("fibre_stretch", |o| o.fibre_stretch));
    for direction in [
        glossa::model::FibreDirection::Uniform([0.0, 0.6, 0.8]),
        glossa::model::FibreDirection::Muscles,
    ] {
        let mut config = base.clone();
        config.tissue.anisotropy.fibre_stiffness_pa = 2.0e4;
        config.tissue.anisotropy.fibre_exponent = 5.0;
        config.tissue_fibre = direction;
        let model = Model::new(&mesh, &config).unwrap();
        let label = format!("anisotropic {direction:?}");
        assert_term_passes_match(ctx, &label, &model, &isotropic, 21, &fields);
    }
}

/// A tissue term's passes on both backends at a random state of `model`:
/// the element forces (which the term must move by more than 1% of the
/// largest against `reference`, the model without it, for the comparison
/// to mean anything), the stable step and the output `fields`.
fn assert_term_passes_match(
    ctx: &GpuContext,
    label: &str,
    model: &Model,
    reference: &Model,
    seed: u64,
    fields: &[(&str, fn(&ElementOutput) -> f64)],
) {
    let mut gpu = GpuSimulation::single(ctx, model).unwrap();
    let mut rng = Rng(seed);
    let mut act = Vec::new();
    let (u, v) = random_state(model, &mut rng);
    let v = round_v(&v);
    let time = 0.03;
    let h = 2e-5;
    let prev = InternalState {
        prony: vec![],
        rates: vec![0.0; model.fibres.len()],
    };
    gpu.set_state(0, &u, &v).unwrap();
    gpu.set_internal(0, &prev).unwrap();
    gpu.run_element_forces_after(time, h).unwrap();
    let got: Vec<f64> = gpu
        .forces_of(0)
        .unwrap()
        .into_iter()
        .flatten()
        .flatten()
        .collect();
    model.activations_at(time, &mut act);
    let forces = |m: &Model| {
        let mut out = vec![[[0.0; 3]; 8]; m.n_elements];
        let prev = InternalState {
            prony: vec![],
            rates: vec![0.0; m.fibres.len()],
        };
        let mut next = prev.clone();
        element_forces_with_internal(m, &u, &v, &act, prev.view(m, h), next.view_mut(), &mut out)
            .unwrap();
        out.into_iter().flatten().flatten().collect::<Vec<f64>>()
    };
    let want = forces(model);
    let share = relative_difference(&forces(reference), &want);
    let diff = relative_difference(&got, &want);
    eprintln!("{label}: the term moves the forces by {share:.2e}, GPU vs CPU {diff:.2e}");
    assert!(
        share > 1e-2,
        "{label}: the term is too weak to test: {share:e}"
    );
    assert!(diff < 1e-3, "{label}: element forces {diff:e}");

    let dt_gpu = gpu.run_stable_time_step(time).unwrap();
    let (dt_cpu, _) = stable_time_step(model, &u, &act);
    let (dt_reference, _) = stable_time_step(reference, &u, &act);
    eprintln!(
        "{label} stable step: {dt_gpu:.6e} vs {dt_cpu:.6e} (without the term {dt_reference:.6e})"
    );
    assert!(
        (dt_gpu - dt_cpu).abs() / dt_cpu < 1e-5,
        "{label}: stable step"
    );

    // The outputs from rest's internal variables, as the CPU's below (a
    // fresh simulation: the element pass above moved the rates).
    let mut fresh = GpuSimulation::single(ctx, model).unwrap();
    fresh.set_state(0, &u, &v).unwrap();
    let outputs = fresh.element_outputs().unwrap().remove(0);
    model.activations_at(0.0, &mut act);
    let mut want_out = Vec::new();
    element_outputs(
        model,
        &u,
        &v,
        &act,
        InternalState::rest(model).view(model, 0.0),
        &mut want_out,
    );
    for (name, field) in fields {
        let g: Vec<f64> = outputs.iter().map(field).collect();
        let w: Vec<f64> = want_out.iter().map(field).collect();
        let d = relative_difference(&g, &w);
        eprintln!("{label} outputs {name}: {d:.2e}");
        assert!(d < 1e-3, "{label}: {name}: {d:e}");
    }
}

const ENERGY_AND_STRESS: [(&str, fn(&ElementOutput) -> f64); 2] = [
    ("strain_energy", |o| o.strain_energy),
    ("von_mises_stress", |o| o.von_mises_stress),
];

/// The stiffening of active muscle (`[muscle] active_stiffness_ratio`) on
/// both backends, with Yeoh and with Ogden tissue: the coarse tongue's rich
/// model (constant, ramped and dynamic activations) at a random state. The
/// element forces (isochoric stress and hourglass springs scaled per
/// element), the stable step (whose isochoric and hourglass shares it
/// raises) and the outputs (energy, von Mises stress) agree.
#[test]
fn active_stiffening_passes_match_cpu() {
    let ctx = gpu_or_skip!("active_stiffening_passes_match_cpu");
    let (mesh, base) = rich_config();
    let passive = Model::new(&mesh, &base).unwrap();
    for ogden in [false, true] {
        let mut config = base.clone();
        config.fibre.active_stiffness_ratio = 200.0;
        if ogden {
            config.tissue.ogden = glossa::terms::ogden::OgdenParams {
                mu1_pa: 2.0e3,
                alpha1: -6.0,
                ..Default::default()
            };
        }
        let model = Model::new(&mesh, &config).unwrap();
        let reference = if ogden {
            let mut c = config.clone();
            c.fibre.active_stiffness_ratio = 1.0;
            Model::new(&mesh, &c).unwrap()
        } else {
            passive.clone()
        };
        let label = format!("active stiffening (ogden {ogden})");
        assert_term_passes_match(ctx, &label, &model, &reference, 29, &ENERGY_AND_STRESS);
    }
}

/// The Ogden terms (`[material.ogden]`) on both backends, in place of the
/// Yeoh law (C10 at its floor, C20 = 0) and beside it: the coarse tongue's
/// rich model at a random state. Element forces, the stable step (whose
/// bound the Ogden terms' stiffening raises) and the outputs agree, and
/// the Ogden terms move the forces materially.
#[test]
fn ogden_tissue_passes_match_cpu() {
    let ctx = gpu_or_skip!("ogden_tissue_passes_match_cpu");
    let (mesh, base) = rich_config();
    let yeoh_only = Model::new(&mesh, &base).unwrap();
    for (alone, ogden) in [
        (
            true,
            glossa::terms::ogden::OgdenParams {
                mu1_pa: 2.0e4,
                alpha1: -8.0,
                mu2_pa: 5.0e3,
                alpha2: 4.0,
            },
        ),
        (
            false,
            glossa::terms::ogden::OgdenParams {
                mu1_pa: 1.0e4,
                alpha1: 6.0,
                ..Default::default()
            },
        ),
    ] {
        let mut config = base.clone();
        config.tissue.ogden = ogden;
        if alone {
            config.tissue.yeoh.c10_pa = 1e-3;
            config.tissue.yeoh.c20_pa = 0.0;
        }
        let model = Model::new(&mesh, &config).unwrap();
        let label = format!("ogden (alone {alone})");
        assert_term_passes_match(ctx, &label, &model, &yeoh_only, 23, &ENERGY_AND_STRESS);
    }
}

/// The counts a roofline estimate is built on (BENCHMARKS.md): two
/// dispatches per step and chunk, one more per chunk at each
/// critical-step check; and what each pass touches per pattern: the
/// element pass writes its own force slots (24 floats per element) and
/// the contractile rates, the node pass reads those forces.
#[test]
fn a_batch_counts_its_dispatches_and_the_bytes_each_pass_touches() {
    let ctx = gpu_or_skip!("a_batch_counts_its_dispatches_and_the_bytes_each_pass_touches");
    let (mesh, mut config) = coarse_config();
    config.activations = vec![(m("GGP"), constant(0.1))];
    let model = Model::new(&mesh, &config).unwrap();
    let patterns: Vec<Pattern> = (0..3)
        .map(|k| vec![(m("GGP"), constant(0.05 * (k + 1) as f64))])
        .collect();
    let mut sim =
        GpuSimulation::new(ctx, &model, &patterns, &BatchOptions { max_chunk: Some(2) }).unwrap();
    assert_eq!(sim.chunks(), 2);
    assert_eq!(sim.dispatch_count(), 0);
    let dt = sim.time_step();
    sim.advance_to(60.0 * dt).unwrap();
    let steps = sim.step_count();
    let interval = model.time_step.check_interval as u64;
    // A check ends a block every `interval` steps; the last block ends at
    // the requested time, checked only if it fills its interval.
    let checks = steps / interval;
    assert!(steps >= 60 / 2 && checks >= 1, "{steps} steps");
    assert_eq!(sim.dispatch_count(), 2 * (2 * steps + checks));

    let traffic = sim.pass_traffic();
    let of = |pass: &str| traffic.iter().find(|t| t.pass == pass).unwrap();
    let bytes = |pass: &str, buffer: &str| {
        of(pass)
            .buffers
            .iter()
            .find(|b| b.0 == buffer)
            .map(|b| (b.1, b.2, b.3))
    };
    let e = model.n_elements as u64;
    let forces = (e * 24 * 4).max(64);
    assert_eq!(
        bytes("element_forces", "forces"),
        Some((forces, false, true))
    );
    assert_eq!(bytes("node_update", "forces"), Some((forces, true, false)));
    assert_eq!(bytes("element_forces", "nodes"), None);
    let rates = (2 * model.fibres.len() as u64 * 4).max(64);
    assert_eq!(
        bytes("element_forces", "fibre_rate"),
        Some((rates, true, true))
    );
    let written: u64 = of("element_forces")
        .buffers
        .iter()
        .filter(|b| b.3)
        .map(|b| b.1)
        .sum();
    assert_eq!(of("element_forces").per_pattern_written, written);
    assert!(
        of("element_forces").shared_read >= e * 4 * 8,
        "the element table"
    );
}
