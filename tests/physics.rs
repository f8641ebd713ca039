//! Physics verification of the element and the explicit solver: patch test,
//! objectivity, mass, no volumetric locking (compression and bending
//! against analytic answers), energy balance with and without damping.

use glam::{DMat3, DVec3};
use glossa::backend::cpu::passes::element_forces::{element_forces, InternalState};
use glossa::backend::cpu::passes::element_outputs::element_outputs;
use glossa::backend::cpu::passes::node_update::gather_force;
use glossa::backend::cpu::Simulation;
use glossa::element::hex8;
use glossa::mesh::{block, Mesh};
use glossa::model::boundary::RigidMotion;
use glossa::model::TissueParams;
use glossa::model::{Model, ModelConfig, SolverError};
use glossa::terms::activation::ActivationCurve;
use glossa::terms::hourglass::tensor as hourglass_tensor;
use glossa::terms::yeoh;

/// A block with its interior nodes moved pseudo-randomly (deterministic),
/// so that elements are general hexahedra.
fn distorted_block() -> Mesh {
    let mut m = block([4, 3, 3], [0.04, 0.03, 0.03]);
    let h = 0.01;
    for (i, p) in m.nodes.iter_mut().enumerate() {
        let interior = (0..3).all(|a| p[a] > 1e-9 && p[a] < [0.04, 0.03, 0.03][a] - 1e-9);
        if interior {
            let s = (i as f64 * 12.9898).sin() * 43758.5453;
            let r = |k: f64| ((s * k).fract() - 0.5) * 0.3 * h;
            p[0] += r(1.0);
            p[1] += r(2.0);
            p[2] += r(3.0);
        }
    }
    m.validate().unwrap();
    m
}

fn apply(f: [[f64; 3]; 3], x: [f64; 3]) -> [f64; 3] {
    let mut y = [0.0; 3];
    for i in 0..3 {
        y[i] = f[i][0] * x[0] + f[i][1] * x[1] + f[i][2] * x[2];
    }
    y
}

/// The displacement u = (F - I) X of the homogeneous deformation F.
fn affine_displacement(model: &Model, f: [[f64; 3]; 3]) -> Vec<[f64; 3]> {
    model
        .reference_positions
        .iter()
        .map(|&x| {
            let y = apply(f, x);
            [y[0] - x[0], y[1] - x[1], y[2] - x[2]]
        })
        .collect()
}

fn forces_for(model: &Model, f: [[f64; 3]; 3]) -> Vec<[f64; 3]> {
    let u = affine_displacement(model, f);
    let v = vec![[0.0; 3]; model.n_nodes];
    let mut fe = vec![[[0.0; 3]; 8]; model.n_elements];
    element_forces(model, &u, &v, &[], &mut fe).unwrap();
    (0..model.n_nodes)
        .map(|n| gather_force(model, &fe, n))
        .collect()
}

/// The distorted block with a strong hourglass control, so that the
/// hourglass terms weigh in the checks below.
fn hourglass_model(mesh: &Mesh) -> Model {
    let config = ModelConfig {
        hourglass: glossa::terms::hourglass::HourglassParams {
            hourglass_coefficient: 5.0,
        },
        ..ModelConfig::default()
    };
    Model::new(mesh, &config).unwrap()
}

/// A deterministic pseudo-random displacement of up to 0.3 mm per
/// component: rough from node to node, so it has large hourglass parts.
fn rough_displacement(n_nodes: usize) -> Vec<[f64; 3]> {
    (0..n_nodes)
        .map(|n| {
            let s = (n as f64 * 78.233).sin() * 12345.678;
            let r = |k: f64| ((s * k).fract() - 0.5) * 6e-4;
            [r(1.0), r(2.0), r(3.0)]
        })
        .collect()
}

/// The element pass forms the Flanagan-Belytschko hourglass forces
/// through the elements' hourglass moments; they must equal the textbook
/// form f_a = -V0 P B_a - sum_k gamma_ka K q_k, q_k = sum_b gamma_kb u_b,
/// with the shape vectors gamma_k built directly, under a displacement
/// with large hourglass parts on general hexahedra.
#[test]
fn hourglass_forces_equal_the_shape_vector_form() {
    let mesh = distorted_block();
    let model = hourglass_model(&mesh);
    let u = rough_displacement(model.n_nodes);
    let v = vec![[0.0; 3]; model.n_nodes];
    let mut fe = vec![[[0.0; 3]; 8]; model.n_elements];
    element_forces(&model, &u, &v, &[], &mut fe).unwrap();
    let mut hourglass_share: f64 = 0.0;
    for (e, conn) in mesh.elements.iter().enumerate() {
        let x = mesh.element_nodes(e);
        let (b, v0) = hex8::uniform_gradient(&x);
        let gamma = hex8::hourglass_vectors(&x, &b);
        let mut f = DMat3::IDENTITY;
        for a in 0..8 {
            let ua = DVec3::from_array(u[conn[a] as usize]);
            f += DMat3::from_cols(ua * b[a][0], ua * b[a][1], ua * b[a][2]);
        }
        let p = model.tissue.first_piola(f);
        let k = hourglass_tensor(&model.hourglass_stiffness[e]);
        let mut want = [DVec3::ZERO; 8];
        for a in 0..8 {
            want[a] = p * DVec3::from_array(b[a]) * -v0;
        }
        let mut hourglass = [DVec3::ZERO; 8];
        for g in &gamma {
            let q: DVec3 = (0..8)
                .map(|a| DVec3::from_array(u[conn[a] as usize]) * g[a])
                .sum();
            for a in 0..8 {
                hourglass[a] -= k * q * g[a];
            }
        }
        let scale = (0..8)
            .map(|a| (want[a] + hourglass[a]).length())
            .fold(0.0, f64::max);
        for a in 0..8 {
            let got = DVec3::from_array(fe[e][a]);
            let err = (got - (want[a] + hourglass[a])).length();
            assert!(
                err < 1e-10 * scale,
                "element {e} node {a}: {got} vs {}",
                want[a] + hourglass[a]
            );
            hourglass_share = hourglass_share.max(hourglass[a].length() / scale);
        }
    }
    // The displacement has hourglass parts that matter.
    assert!(hourglass_share > 0.1, "hourglass share {hourglass_share}");
}

/// The hourglass energy each element reports is the potential of its
/// hourglass forces, 1/2 sum_k q_k . K q_k with q_k = sum_a gamma_ka u_a
/// (shape vectors built directly), and it is zero under any affine
/// displacement, which has no hourglass part on any hexahedron.
#[test]
fn hourglass_energy_is_the_potential_of_the_hourglass_forces() {
    let mesh = distorted_block();
    let model = hourglass_model(&mesh);
    let rest = InternalState::rest(&model);
    let v = vec![[0.0; 3]; model.n_nodes];
    let random = rough_displacement(model.n_nodes);
    let mut out = Vec::new();
    element_outputs(&model, &random, &v, &[], rest.view(&model, 0.0), &mut out);
    let mut share: f64 = 0.0;
    for (e, conn) in mesh.elements.iter().enumerate() {
        let x = mesh.element_nodes(e);
        let (b, _) = hex8::uniform_gradient(&x);
        let k = hourglass_tensor(&model.hourglass_stiffness[e]);
        let want: f64 = hex8::hourglass_vectors(&x, &b)
            .iter()
            .map(|g| {
                let q: DVec3 = (0..8)
                    .map(|a| DVec3::from_array(random[conn[a] as usize]) * g[a])
                    .sum();
                0.5 * q.dot(k * q)
            })
            .sum();
        let got = out[e].hourglass_energy;
        assert!(
            (got - want).abs() <= 1e-10 * want,
            "element {e}: hourglass energy {got:e} J, want {want:e} J"
        );
        assert!(
            got <= out[e].strain_energy,
            "element {e}: part above the whole"
        );
        share = share.max(got / out[e].strain_energy);
    }
    // The displacement has hourglass parts that matter.
    assert!(share > 0.1, "largest hourglass share {share}");

    let f = [[1.1, 0.05, -0.02], [0.03, 0.95, 0.04], [-0.01, 0.02, 1.0]];
    let affine = affine_displacement(&model, f);
    element_outputs(&model, &affine, &v, &[], rest.view(&model, 0.0), &mut out);
    for (e, o) in out.iter().enumerate() {
        assert!(
            o.hourglass_energy <= 1e-12 * o.strain_energy,
            "element {e}: {:e} J of hourglass energy under an affine displacement ({:e} J in all)",
            o.hourglass_energy,
            o.strain_energy
        );
    }
}

#[test]
fn patch_test_homogeneous_deformation_leaves_interior_nodes_in_equilibrium() {
    let mesh = distorted_block();
    let model = Model::new(&mesh, &ModelConfig::default()).unwrap();
    let f = [[1.1, 0.05, 0.0], [0.02, 0.95, 0.03], [-0.04, 0.0, 0.97]];
    let forces = forces_for(&model, f);
    let scale = forces
        .iter()
        .map(|f| f.iter().map(|v| v.abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    assert!(scale > 0.0);
    for (n, p) in mesh.nodes.iter().enumerate() {
        let interior = (0..3).all(|a| p[a] > 1e-9 && p[a] < [0.04, 0.03, 0.03][a] - 1e-9);
        if interior {
            let m = forces[n].iter().map(|v| v.abs()).fold(0.0, f64::max);
            assert!(
                m < 1e-9 * scale,
                "interior node {n}: {m} vs boundary scale {scale}"
            );
        }
    }
}

#[test]
fn rigid_rotation_gives_zero_force() {
    let mesh = distorted_block();
    let model = Model::new(&mesh, &ModelConfig::default()).unwrap();
    let (s, c) = (0.8f64.sin(), 0.8f64.cos());
    // Rotation about the axis (1, 1, 1)/sqrt(3) by 0.8 rad (Rodrigues).
    let n = [1.0 / 3f64.sqrt(); 3];
    let k = 1.0 - c;
    let r = [
        [
            c + n[0] * n[0] * k,
            n[0] * n[1] * k - n[2] * s,
            n[0] * n[2] * k + n[1] * s,
        ],
        [
            n[1] * n[0] * k + n[2] * s,
            c + n[1] * n[1] * k,
            n[1] * n[2] * k - n[0] * s,
        ],
        [
            n[2] * n[0] * k - n[1] * s,
            n[2] * n[1] * k + n[0] * s,
            c + n[2] * n[2] * k,
        ],
    ];
    let forces = forces_for(&model, r);
    // Compare with the force scale of a 1% stretch.
    let stretch = forces_for(&model, [[1.01, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
    let scale = stretch
        .iter()
        .map(|f| f.iter().map(|v| v.abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    for (i, f) in forces.iter().enumerate() {
        let m = f.iter().map(|v| v.abs()).fold(0.0, f64::max);
        assert!(m < 1e-9 * scale, "node {i}: {m} (scale {scale})");
    }
}

#[test]
fn mass_is_density_times_volume() {
    let mesh = distorted_block();
    let model = Model::new(&mesh, &ModelConfig::default()).unwrap();
    let expected = 1040.0 * 0.04 * 0.03 * 0.03;
    assert!((model.total_mass() - expected).abs() < 1e-12 * expected);
    assert!((mesh.volume() - 0.04 * 0.03 * 0.03).abs() < 1e-15);
}

/// Uniaxial compression between frictionless plates of a nearly
/// incompressible block (kappa / mu = 10^4), loaded slowly and held: the
/// plate force must match the closed form P(lambda) A0.
#[test]
fn no_locking_in_compression() {
    let l = 0.01;
    let mesh = block([4, 4, 4], [l, l, l]);
    let tissue = TissueParams {
        volumetric: glossa::terms::volumetric::VolumetricParams {
            bulk_modulus_pa: 1e4 * 384.0,
        },
        ..Default::default()
    };
    let stretch = 0.8;
    let config = ModelConfig {
        solver: glossa::model::SolverParams {
            damping_alpha_per_s: 300.0,
            ..Default::default()
        },
        tissue,
        fixed_sets: vec![("x0".into(), 1), ("y0".into(), 2), ("z0".into(), 4)],
        prescribed: vec![(
            "z1".into(),
            4,
            RigidMotion {
                centre_m: [0.0; 3],
                axis: [0.0, 1.0, 0.0],
                angle_deg: 0.0,
                translation_m: [0.0, 0.0, (stretch - 1.0) * l],
                start_s: 0.0,
                duration_s: 0.15,
            },
        )],
        ..Default::default()
    };
    let model = Model::new(&mesh, &config).unwrap();
    let mut sim = Simulation::new(model).unwrap();
    sim.advance_to(0.25).unwrap();
    let top = mesh.node_sets["z1"].clone();
    let f = sim.tissue_force_on(&top);
    // The tissue pushes the plate up with P * A0 (P < 0 in compression).
    let exact = -yeoh::uniaxial_nominal_stress(&tissue.yeoh, stretch) * l * l;
    let err = (f[2] - exact).abs() / exact.abs();
    assert!(
        err < 0.02,
        "plate force {} N vs closed form {} N ({:.3}%)",
        f[2],
        exact,
        100.0 * err
    );
}

/// Pure bending of a nearly incompressible block (kappa / mu = 1000): the
/// face x = 0 is a symmetry plane (u_x = 0), the face x = L turns as a plane
/// by a small angle theta (u_x only, so the faces may contract laterally
/// as they do in a beam). The bending moment on that face must be
/// M = E I theta / L with E = 3 mu. A locking element would be many times
/// stiffer; one-point integration without hourglass control would have no
/// stiffness at all with a single element through the thickness.
#[test]
fn no_locking_in_bending() {
    // Cubes, bricks long in x, bricks flat in z, and a finer mesh. (With a
    // single element through the thickness the anticlastic companion mode
    // is not excited and bending is 20% soft: bending needs two layers.)
    bending_moment([4, 2, 2], [0.04, 0.02, 0.02]);
    bending_moment([2, 2, 2], [0.04, 0.02, 0.02]);
    bending_moment([4, 2, 4], [0.04, 0.02, 0.02]);
    bending_moment([8, 4, 4], [0.04, 0.02, 0.02]);
}

fn bending_moment(cells: [usize; 3], size: [f64; 3]) {
    let [len, b, h] = size;
    let mesh = block(cells, size);
    let tissue = TissueParams {
        yeoh: glossa::terms::yeoh::YeohParams {
            c20_pa: 0.0,
            ..Default::default()
        },
        volumetric: glossa::terms::volumetric::VolumetricParams {
            bulk_modulus_pa: 1000.0 * 384.0,
        },
        ..Default::default()
    };
    let mu = tissue.shear_modulus_pa();
    // Outer-fibre strain theta h / (2 L) of 0.2%: linear response.
    let theta: f64 = 0.004 * len / h;
    let centre = [len, 0.5 * b, 0.5 * h];
    let config = ModelConfig {
        solver: glossa::model::SolverParams {
            damping_alpha_per_s: 30.0,
            ..Default::default()
        },
        tissue,
        fixed_sets: vec![("x0".into(), 1)],
        prescribed: vec![(
            "x1".into(),
            1,
            RigidMotion {
                centre_m: centre,
                axis: [0.0, 1.0, 0.0],
                angle_deg: theta.to_degrees(),
                translation_m: [0.0; 3],
                start_s: 0.0,
                duration_s: 0.05,
            },
        )],
        ..Default::default()
    };
    let model = Model::new(&mesh, &config).unwrap();
    let mut sim = Simulation::new(model).unwrap();
    sim.advance_to(0.8).unwrap();
    let face = &mesh.node_sets["x1"];
    let mut moment = 0.0;
    for &n in face {
        let f = sim.tissue_force_on(&[n]);
        moment += (mesh.nodes[n as usize][2] - centre[2]) * f[0];
    }
    // The tissue resists: its moment opposes the imposed rotation.
    let exact = 3.0 * mu * b * h.powi(3) / 12.0 * theta / len;
    let err = (moment.abs() - exact).abs() / exact;
    println!(
        "{cells:?}: bending moment {:.4e} N m vs E I theta / L = {exact:.4e} N m ({:.2}%)",
        moment.abs(),
        100.0 * err
    );
    assert!(
        err < 0.02,
        "{cells:?}: bending moment {:.4e} N m vs {exact:.4e} N m ({:.2}%)",
        moment.abs(),
        100.0 * err
    );
}

fn released_cantilever(damping: f64) -> (Simulation, f64) {
    let mesh = block([10, 2, 2], [0.05, 0.01, 0.01]);
    let tissue = TissueParams {
        volumetric: glossa::terms::volumetric::VolumetricParams {
            bulk_modulus_pa: 100.0 * 384.0,
        },
        ..Default::default()
    };
    let config = ModelConfig {
        solver: glossa::model::SolverParams {
            damping_alpha_per_s: damping,
            gravity_m_s2: [0.0, 0.0, -2.0],
            ..Default::default()
        },
        tissue,
        fixed_sets: vec![("x0".into(), 7)],
        activations: vec![],
        ..Default::default()
    };
    let _ = ActivationCurve::Constant {
        level: 0.0,
        start_s: 0.0,
    };
    let model = Model::new(&mesh, &config).unwrap();
    let sim = Simulation::new(model).unwrap();
    let m: f64 = sim.model.total_mass();
    (sim, m)
}

#[test]
fn energy_is_conserved_without_damping() {
    let (mut sim, _) = released_cantilever(0.0);
    let mut peak: f64 = 0.0;
    let mut worst: f64 = 0.0;
    for k in 0..100 {
        for _ in 0..100 {
            sim.step().unwrap();
        }
        let e = sim.energies();
        let total = e.kinetic_j + e.strain_j + e.gravity_potential_j + e.contact_j;
        peak = peak.max(e.gravity_potential_j.abs()).max(e.strain_j);
        worst = worst.max(total.abs());
        let _ = k;
    }
    assert!(sim.state.step >= 10_000);
    assert!(peak > 0.0);
    assert!(
        worst < 0.01 * peak,
        "energy drift {worst:.3e} J against an energy scale of {peak:.3e} J"
    );
}

#[test]
fn damping_work_accounts_for_the_energy_lost() {
    let (mut sim, _) = released_cantilever(20.0);
    let mut peak: f64 = 0.0;
    let mut worst: f64 = 0.0;
    for _ in 0..50 {
        for _ in 0..200 {
            sim.step().unwrap();
        }
        let e = sim.energies();
        let total =
            e.kinetic_j + e.strain_j + e.gravity_potential_j + e.contact_j + e.damping_work_j;
        peak = peak.max(e.gravity_potential_j.abs());
        worst = worst.max(total.abs());
    }
    let e = sim.energies();
    assert!(
        e.damping_work_j > 0.1 * peak,
        "damping removed too little: {:.3e} of {peak:.3e}",
        e.damping_work_j
    );
    assert!(
        worst < 0.01 * peak,
        "balance off by {worst:.3e} J against {peak:.3e} J"
    );
}

/// The active fibres' force-velocity factor no longer makes the explicit
/// scheme unstable at its default settings (v_max = 10 /s). Evaluated at
/// the fibre stretch rate of the half-step velocity, fV is a fibre
/// viscosity eta = sigma_max a fL fV'(0) / (v_max l_opt) (5 kPa s at
/// a = 0.1), which central differences resolve only for dt ~ 1e-7..1e-6 s:
/// at the tissue's stable step a step activation of VERT or TRANS on the
/// coarse tongue then amplifies any perturbation, and one rounding of the
/// velocities to f32 at 1 ms has grown to 1e-2..6e-2 of the largest
/// displacement a few ms later (measured). With the series elastic element
/// (the contractile rate relaxed toward the stretch rate with
/// tau = eps_se fV'(0) / (v_max l_opt), see `material::muscle`) the same
/// perturbation stays at the 1e-8 it starts from. The test checks both:
/// the default model, and the same model with eps_se -> 0 (tau -> 0,
/// r = lambda_dot: the law without the element), at the default model's
/// time step.
///
/// The peak nodal speed does not tell the two apart: a 10 kPa step of
/// active stress in this soft tissue (mu = 384 Pa) moves nodes at 1..3 m/s
/// either way (printed for the record).
#[test]
fn active_fibres_are_stable_at_the_default_vmax() {
    use glossa::mesh::tongue::{self, Resolution};
    use glossa::muscle_names::MuscleName;
    let t = tongue::generate(Resolution::Coarse);
    let max_norm = |u: &[[f64; 3]]| {
        u.iter()
            .map(|x| (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt())
            .fold(0.0, f64::max)
    };
    for muscle in ["VERT", "TRANS"] {
        let config = ModelConfig {
            fixed_sets: vec![("hyoid".into(), 7), ("mandible".into(), 7)],
            activations: vec![(
                MuscleName::parse(muscle).unwrap(),
                ActivationCurve::Constant {
                    level: 0.1,
                    start_s: 0.0,
                },
            )],
            ..Default::default()
        };
        let model = Model::new(&t.mesh, &config).unwrap();
        let mut growth = [0.0; 2];
        for (k, with_element) in [true, false].into_iter().enumerate() {
            let make = || {
                let mut sim = Simulation::new(model.clone()).unwrap();
                if !with_element {
                    sim.model.fibre.series_elastic_strain = 1e-12;
                    sim.model.time_step.fixed_dt_s = Some(sim.time_step());
                }
                sim
            };
            let (mut a, mut b) = (make(), make());
            a.advance_to(0.001).unwrap();
            b.advance_to(0.001).unwrap();
            for v in b.state.v.iter_mut() {
                *v = v.map(|c| c as f32 as f64);
            }
            let mut peak: f64 = 0.0;
            while a.state.time < 0.02 - 1e-12 {
                a.step().unwrap();
                peak = peak.max(max_norm(&a.state.v));
            }
            b.advance_to(a.state.time).unwrap();
            let d: Vec<[f64; 3]> = a
                .state
                .u
                .iter()
                .zip(&b.state.u)
                .map(|(x, y)| [x[0] - y[0], x[1] - y[1], x[2] - y[2]])
                .collect();
            growth[k] = max_norm(&d) / max_norm(&a.state.u);
            eprintln!(
                "{muscle} 0.1, coarse tongue, {}: one f32 rounding of v at 1 ms is {:.1e} of max |u| \
                 at 20 ms; peak nodal speed {peak:.2} m/s, dt {:.3e} s",
                if with_element {
                    "series elastic element"
                } else {
                    "without it (eps_se -> 0)"
                },
                growth[k],
                a.time_step()
            );
        }
        assert!(
            growth[0] < 1e-6,
            "{muscle}: unstable with the series elastic element ({:e})",
            growth[0]
        );
        assert!(
            growth[1] > 1e-3,
            "{muscle}: stable without the series elastic element too ({:e}): the test has no teeth",
            growth[1]
        );
    }
}

/// `initial_dt_s` takes the place of the automatic first step until the
/// first re-evaluation, after which the step is the automatic one; it is
/// refused above the critical step at the activations of t = 0, and
/// beside a fixed step.
#[test]
fn the_initial_step_starts_a_run_and_is_bounded_by_the_critical_one() {
    let mesh = distorted_block();
    let config = ModelConfig::default();
    let automatic = Simulation::new(Model::new(&mesh, &config).unwrap()).unwrap();
    let dt = automatic.time_step();
    let critical = dt / config.time_step.safety;

    let mut c = config.clone();
    c.time_step.initial_dt_s = Some(0.5 * dt);
    let mut sim = Simulation::new(Model::new(&mesh, &c).unwrap()).unwrap();
    assert_eq!(sim.time_step(), 0.5 * dt);
    assert_eq!(sim.time_step_stats().initial_s, 0.5 * dt);
    for _ in 0..c.time_step.check_interval {
        sim.step().unwrap();
    }
    // At rest the re-evaluated step is the automatic one.
    assert!(
        (sim.time_step() - dt).abs() < 1e-9 * dt,
        "{} vs {dt}",
        sim.time_step()
    );

    c.time_step.initial_dt_s = Some(1.01 * critical);
    match Simulation::new(Model::new(&mesh, &c).unwrap()) {
        Err(SolverError::UnstableInitialStep {
            initial_s,
            critical_s,
            ..
        }) => {
            assert_eq!(initial_s, 1.01 * critical);
            assert!((critical_s - critical).abs() < 1e-9 * critical);
        }
        other => panic!("an initial step above the critical one: {:?}", other.err()),
    }
    c.time_step.initial_dt_s = Some(0.5 * dt);
    c.time_step.fixed_dt_s = Some(0.5 * dt);
    let e = Simulation::new(Model::new(&mesh, &c).unwrap())
        .err()
        .unwrap();
    assert!(e.to_string().contains("initial_dt_s"), "{e}");
}

/// The coarse tongue with GGP at 0.5 and STY at 0.2 (constant), its tissue
/// stiffening by the ratio `r` where muscles are active.
fn stiffening_tongue(r: f64) -> Model {
    use glossa::mesh::tongue::{self, Resolution};
    use glossa::muscle_names::MuscleName;
    let t = tongue::generate(Resolution::Coarse);
    let level = |muscle: &str, level: f64| {
        (
            MuscleName::parse(muscle).unwrap(),
            ActivationCurve::Constant {
                level,
                start_s: 0.0,
            },
        )
    };
    let mut config = ModelConfig {
        fixed_sets: vec![("hyoid".into(), 7), ("mandible".into(), 7)],
        activations: vec![level("GGP", 0.5), level("STY", 0.2)],
        ..ModelConfig::for_tongue(&t)
    };
    config.fibre.active_stiffness_ratio = r;
    Model::new(&t.mesh, &config).unwrap()
}

/// `[muscle] active_stiffness_ratio` r: each element's tissue stiffens by
/// s = 1 + (r - 1) a, a the largest activation of its muscles (0.5 in GGP,
/// 0.2 in STY alone, none elsewhere), which scales its isochoric stress
/// and its hourglass springs, nothing else. Checked element by element at
/// a rough displacement (large hourglass parts) against the forces of the
/// same tongue without stiffening, split into the stress's share
/// -V0 P B_a and the hourglass springs' rest:
/// f_r = -V0 (P_1 + (s - 1) P_iso) B_a + s (f_1 + V0 P_1 B_a).
#[test]
fn active_stiffening_scales_the_isochoric_stress_and_the_springs_of_active_elements() {
    use glossa::backend::cpu::passes::element_forces::element_stress;
    use glossa::element::deformation_gradient;
    let (passive, stiff) = (stiffening_tongue(1.0), stiffening_tongue(11.0));
    let mut act = Vec::new();
    stiff.activations_at(0.01, &mut act);
    let in_set = |name: &str, e: usize| {
        stiff
            .muscle_sets
            .iter()
            .filter(|(m, _)| m.muscle.abbreviation() == name)
            .any(|(_, els)| els.contains(&(e as u32)))
    };
    let u: Vec<[f64; 3]> = rough_displacement(stiff.n_nodes)
        .iter()
        .map(|d| d.map(|c| c * 0.5))
        .collect();
    let v = vec![[0.0; 3]; stiff.n_nodes];
    let mut f1 = vec![[[0.0; 3]; 8]; stiff.n_elements];
    let mut fr = f1.clone();
    element_forces(&passive, &u, &v, &act, &mut f1).unwrap();
    element_forces(&stiff, &u, &v, &act, &mut fr).unwrap();
    let rest = InternalState::rest(&stiff);
    let (mut active, mut worst) = (0, 0.0f64);
    for e in 0..stiff.n_elements {
        let a: f64 = if in_set("GGP", e) {
            0.5
        } else if in_set("STY", e) {
            0.2
        } else {
            0.0
        };
        let s = stiff.element_stiffening(e, &act);
        assert_eq!(s, 1.0 + 10.0 * a, "element {e}");
        assert_eq!(passive.element_stiffening(e, &act), 1.0);
        if a == 0.0 {
            assert_eq!(fr[e], f1[e], "element {e} outside the active muscles");
            continue;
        }
        active += 1;
        let (f, f_dot) = deformation_gradient(&stiff.elements[e], &stiff.gradients[e], &u, &v);
        let p1 = element_stress(
            &passive,
            e,
            f,
            f_dot,
            &act,
            rest.view(&passive, 0.0).of(&passive, e),
            None,
        )
        .first_piola;
        let p_iso = passive.tissue.isochoric_first_piola(f);
        let v0 = stiff.volumes[e];
        let mut scale = 0.0f64;
        for a_node in 0..8 {
            let b = DVec3::from_array(stiff.gradients[e][a_node]);
            let stress_1 = (p1 * b) * -v0;
            let springs_1 = DVec3::from_array(f1[e][a_node]) - stress_1;
            let want = (p1 + p_iso * (s - 1.0)) * b * -v0 + springs_1 * s;
            let got = DVec3::from_array(fr[e][a_node]);
            scale = scale.max(want.length()).max(stress_1.length());
            worst = worst.max((got - want).length() / scale.max(1e-300));
        }
    }
    assert!(active > 100, "only {active} active elements");
    assert!(
        worst < 1e-9,
        "stiffened forces depart from the law by {worst:e}"
    );
}

/// The consequence the stiffening is for: the same activations strain a
/// stiffened tongue less. The coarse tongue (GGP 0.5, STY 0.2) after 50
/// ms: the largest von Mises strain of the GGP elements falls by more than
/// a quarter with Duck's ratio (17.7), and the stable step the stiffer
/// elements allow is no longer.
#[test]
fn stiffened_active_muscle_strains_less() {
    use glossa::terms::fibre::CONTRACTED_OVER_RELAXED;
    let mut peak = [0.0f64; 2];
    let mut steps = [0.0f64; 2];
    for (k, r) in [1.0, CONTRACTED_OVER_RELAXED].into_iter().enumerate() {
        let model = stiffening_tongue(r);
        let ggp: Vec<u32> = model
            .muscle_sets
            .iter()
            .filter(|(m, _)| m.muscle.abbreviation() == "GGP")
            .flat_map(|(_, els)| els.clone())
            .collect();
        let mut sim = Simulation::new(model).unwrap();
        steps[k] = sim.time_step();
        sim.advance_to(0.05).unwrap();
        let mut act = Vec::new();
        sim.model.activations_at(sim.state.time, &mut act);
        let mut out = Vec::new();
        element_outputs(
            &sim.model,
            &sim.state.u,
            &sim.state.v,
            &act,
            InternalState::rest(&sim.model).view(&sim.model, 0.0),
            &mut out,
        );
        peak[k] = ggp
            .iter()
            .map(|&e| out[e as usize].von_mises_strain)
            .fold(0.0, f64::max);
        eprintln!(
            "ratio {r:.1}: GGP's largest von Mises strain at 50 ms {:.4}, first step {:.3e} s",
            peak[k], steps[k]
        );
    }
    assert!(
        peak[0] > 0.02,
        "the activations barely strain the tongue: {}",
        peak[0]
    );
    assert!(
        peak[1] < 0.75 * peak[0],
        "stiffening: {:.4} against {:.4} without",
        peak[1],
        peak[0]
    );
    assert!(steps[1] <= steps[0]);
}
