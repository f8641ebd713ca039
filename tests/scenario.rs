//! Scenario files and the run driver: errors that name the key and line,
//! and a short run whose outputs are complete and readable.

use glossa::scenario::Scenario;
use std::path::Path;

fn parse(text: &str) -> Result<Scenario, glossa::Error> {
    Scenario::from_str(text, "test.toml", Path::new("."), "test")
}

#[test]
fn unknown_key_names_its_line() {
    let text = "[mesh]\nbuiltin = \"coarse\"\n\n[solver]\nduration_s = 0.1\ndamping = 3.0\n";
    let e = parse(text).unwrap_err().to_string();
    assert!(e.contains("test.toml:6"), "{e}");
    assert!(e.contains("damping"), "{e}");
}

#[test]
fn value_out_of_range_names_key_and_line() {
    let text = "[mesh]\nbuiltin = \"coarse\"\n\n[material]\nc10_pa = -5.0\n";
    let e = parse(text).unwrap_err().to_string();
    assert!(e.contains("test.toml:5"), "{e}");
    assert!(e.contains("material.c10_pa"), "{e}");

    let text = "[mesh]\nbuiltin = \"coarse\"\n[solver]\nduration_s = 0.1\n[solver.time_step]\nsafety = 1.5\n";
    let e = parse(text).unwrap_err().to_string();
    assert!(
        e.contains("test.toml:6") && e.contains("solver.time_step.safety"),
        "{e}"
    );
}

/// `initial_dt_s` beside `fixed_dt_s` is refused as the file is read,
/// naming the file, the key and its line, not only when a run starts.
#[test]
fn an_initial_step_beside_a_fixed_one_is_refused_at_its_key() {
    let text = "[mesh]\nbuiltin = \"coarse\"\n\n[solver.time_step]\nfixed_dt_s = 1e-5\ninitial_dt_s = 2e-5\n";
    let e = parse(text).unwrap_err().to_string();
    assert!(
        e.contains("test.toml:6") && e.contains("solver.time_step.initial_dt_s"),
        "{e}"
    );
    assert!(e.contains("fixed_dt_s") && e.contains("line 5"), "{e}");
    // Either alone is read.
    for one in ["fixed_dt_s = 1e-5", "initial_dt_s = 2e-5"] {
        let text = format!("[mesh]\nbuiltin = \"coarse\"\n[solver.time_step]\n{one}\n");
        assert!(parse(&text).is_ok(), "{one}");
    }
}

#[test]
fn bad_activation_entries_are_refused() {
    let text = "[mesh]\nbuiltin = \"coarse\"\n\n[[activation]]\nmuscle = \"GGX\"\nkind = \"constant\"\nlevel = 0.1\n";
    let e = parse(text).unwrap_err().to_string();
    assert!(e.contains("GGX") && e.contains("test.toml:5"), "{e}");
    let text = "[mesh]\nbuiltin = \"coarse\"\n\n[[activation]]\nmuscle = \"GGP\"\nkind = \"constant\"\nlevel = 1.5\n";
    let e = parse(text).unwrap_err().to_string();
    assert!(
        e.contains("level 1.5") && e.contains("activation[1]"),
        "{e}"
    );
    let text = "[mesh]\nbuiltin = \"coarse\"\n\n[[activation]]\nmuscle = \"GGP\"\nkind = \"sine\"\nlevel = 0.1\n";
    assert!(parse(text).is_err());
}

#[test]
fn out_of_range_prescribed_motions_are_refused() {
    let motion = |extra: &str| {
        format!(
            "[mesh]\nbuiltin = \"coarse\"\n\n[[boundary.prescribed]]\nset = \"mandible\"\nduration_s = 0.01\n{extra}\n"
        )
    };
    assert!(parse(&motion("translation_m = [0.0, 0.0, -0.01]")).is_ok());
    for (extra, says) in [
        (
            "translation_m = [0.0, 0.0, -1e300]",
            "translation_m must be at most 1 m",
        ),
        ("angle_deg = 1e6", "angle_deg must be within [-360, 360]"),
    ] {
        let e = parse(&motion(extra)).unwrap_err().to_string();
        assert!(
            e.contains("test.toml:5") && e.contains("boundary.prescribed[1]") && e.contains(says),
            "{extra}: {e}"
        );
    }
}

/// A frame interval that would write millions of frames is refused with
/// its key and line, before the run starts filling the disk.
#[test]
fn a_frame_interval_that_would_fill_the_disk_is_refused() {
    let text = |interval: &str| {
        format!("[mesh]\nbuiltin = \"coarse\"\n[solver]\nduration_s = 1.0\n[output]\nframe_interval_s = {interval}\n")
    };
    assert!(parse(&text("0.001")).is_ok());
    let e = parse(&text("1e-6")).unwrap_err().to_string();
    assert!(
        e.contains("test.toml:6")
            && e.contains("output.frame_interval_s")
            && e.contains("at most 100000"),
        "{e}"
    );
    // Without frames the run still stops at every interval (the summary's
    // checkpoints): a million of them is refused all the same.
    let e = parse(&(text("1e-6") + "frames = false\n"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("test.toml:6") && e.contains("with or without frames = false"),
        "{e}"
    );
}

#[test]
fn bad_mesh_and_sets_are_refused() {
    let e = parse("[mesh]\nbuiltin = \"medium\"\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("medium"), "{e}");
    let e = parse("[mesh]\npath = \"does/not/exist.vtu\"\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("does/not/exist.vtu"), "{e}");
    // A fixed set the mesh does not have is refused when the model is built.
    let s = parse("[mesh]\nbuiltin = \"coarse\"\n[[boundary.fixed]]\nset = \"jaw\"\n").unwrap();
    let e = glossa::model::Model::new(&s.mesh, &s.config)
        .unwrap_err()
        .to_string();
    assert!(e.contains("'jaw'") && e.contains("hyoid"), "{e}");
}

/// The largest displacement and the muscles' largest strain and stress are
/// tracked every step, so one frame at the end reports the peaks that
/// frames every millisecond see (HG pulls the tongue back and it springs
/// forward again), the displacement's at the same time.
#[test]
fn the_maxima_do_not_depend_on_the_frames() {
    let dir = tempfile::tempdir().unwrap();
    let run = |frame_interval_s: f64| {
        let mut s = Scenario::single_muscle("coarse", "HG", 0.2, 0.02).unwrap();
        s.output.dir = dir.path().join(format!("run_{frame_interval_s}"));
        s.output.frame_interval_s = frame_interval_s;
        glossa::run::simulate::run_scenario(&s, &glossa::run::Backend::Cpu, &mut |_| {}).unwrap()
    };
    let (one, many) = (run(0.02), run(0.001));
    assert_eq!((one.frames.len(), many.frames.len()), (2, 21));
    eprintln!(
        "one frame: {} m at {} s; every 1 ms: {} m at {} s",
        one.max_displacement_m,
        one.max_displacement_time_s,
        many.max_displacement_m,
        many.max_displacement_time_s
    );
    // The frames' times shorten a step here and there: the peaks agree to
    // the change that makes, not to the bit.
    let relative =
        (one.max_displacement_m - many.max_displacement_m).abs() / many.max_displacement_m;
    assert!(relative < 1e-3, "{relative}");
    assert!((one.max_displacement_time_s - many.max_displacement_time_s).abs() < 2e-4);
    assert!(
        one.max_displacement_time_s < 0.019,
        "the peak is inside the run"
    );
    // The muscles' maxima are tracked every step too: the run with one
    // frame at the end finds those of the run with a frame every 1 ms, to
    // the rounding by which the frames' times move its steps (1e-14
    // measured; taken at the frames only, they differed by 3 %).
    assert_eq!(one.max_von_mises_checked, "every step");
    for (name, m) in &many.muscles {
        let o = &one.muscles[name];
        eprintln!(
            "{name}: strain {} vs {}, stress {} vs {} Pa",
            o.max_von_mises_strain,
            m.max_von_mises_strain,
            o.max_von_mises_stress_pa,
            m.max_von_mises_stress_pa
        );
        for (a, b, what) in [
            (o.max_von_mises_strain, m.max_von_mises_strain, "strain"),
            (
                o.max_von_mises_stress_pa,
                m.max_von_mises_stress_pa,
                "stress",
            ),
        ] {
            assert!(
                (a - b).abs() <= 1e-9 * b,
                "{name} {what}: {a} with one frame, {b} with a frame every 1 ms"
            );
        }
    }
    assert!(many.muscles["HG"].max_von_mises_strain > 0.0);
}

#[test]
fn a_short_run_writes_frames_pvd_and_summary() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = Scenario::single_muscle("coarse", "GGP", 0.1, 0.02).unwrap();
    s.output.dir = dir.path().join("run");
    s.output.frame_interval_s = 0.01;
    let summary =
        glossa::run::simulate::run_scenario(&s, &glossa::run::Backend::Cpu, &mut |_| {}).unwrap();
    assert_eq!(summary.status, "completed");
    assert!(summary.steps > 10);
    assert!(summary.max_displacement_m > 0.0);
    assert_eq!(summary.frames.len(), 3);
    let pvd = glossa::mesh::vtu::read_pvd(&s.output.dir.join("result.pvd")).unwrap();
    assert_eq!(pvd.len(), 3);
    assert!((pvd[2].0 - 0.02).abs() < 1e-9);
    let frame = glossa::mesh::vtu::read_frame(&pvd[2].1).unwrap();
    assert_eq!(frame.points.len(), s.mesh.nodes.len());
    for name in [
        "von_mises_strain",
        "von_mises_stress",
        "fibre_stretch",
        "activation",
        "hourglass_share",
    ] {
        assert!(frame.cell_data.contains_key(name), "{name} missing");
    }
    let (_, share) = &frame.cell_data["hourglass_share"];
    assert!(share.iter().all(|s| (0.0..=1.0).contains(s)), "{share:?}");
    assert!(share.iter().any(|&s| s > 0.0));
    let (c, _) = &frame.point_data["displacement"];
    assert_eq!(*c, 3);
    // The summary's largest displacement is the largest over the observed
    // states; a step activation can overshoot, so it need not be the
    // last frame's, but it can be no smaller than any frame's.
    let frame_max = |f: &glossa::mesh::vtu::Frame| {
        f.point_data["displacement"]
            .1
            .chunks(3)
            .map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt())
            .fold(0.0, f64::max)
    };
    for (t, path) in &pvd {
        let m = frame_max(&glossa::mesh::vtu::read_frame(path).unwrap());
        assert!(
            m <= summary.max_displacement_m * (1.0 + 1e-6) + 1e-9,
            "frame at {t} s: {m} > {}",
            summary.max_displacement_m
        );
    }
    assert!(summary.max_displacement_time_s <= 0.02 + 1e-9);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(s.output.dir.join("summary.json")).unwrap())
            .unwrap();
    for key in [
        "max_displacement_m",
        "muscles",
        "volume",
        "energies",
        "time_step",
        "steps",
        "wall_time_s",
        "landmarks",
        "outline",
    ] {
        assert!(json.get(key).is_some(), "summary.json lacks {key}");
    }
    // The outline's four stations, from the back of the dorsum to the front.
    let x = |k: &str| json["outline"][k]["x_m"].as_f64().unwrap();
    assert!(x("dorsum") < x("palatal") && x("palatal") < x("blade") && x("blade") < x("front"));
    for (name, st) in &summary.outline {
        let (z, c) = (st.z_m.unwrap(), st.change_m.unwrap());
        assert!((c - (z - st.rest_z_m)).abs() < 1e-15, "{name}");
        let written = json["outline"][name]["change_m"].as_f64().unwrap();
        assert!(
            (written - c).abs() <= 1e-15 * c.abs(),
            "{name}: {written} vs {c}"
        );
    }
    assert!(
        json["muscles"]["GGP"]["max_von_mises_strain"]
            .as_f64()
            .unwrap()
            > 0.0
    );
    for k in ["kinetic_j", "strain_j", "damping_work_j"] {
        assert!(json["energies"][k].is_number());
    }
}

#[test]
fn the_example_scenarios_parse() {
    for f in [
        "examples/ggp.toml",
        "examples/supine.toml",
        "examples/ggp_excitation.toml",
    ] {
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(f);
        Scenario::from_file(&p).unwrap_or_else(|e| panic!("{f}: {e}"));
    }
    // The GGP example spells out the default tongue's insertions: the same
    // as the quick form's.
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/ggp.toml");
    let example = Scenario::from_file(&p).unwrap();
    let quick = Scenario::single_muscle("full", "GGP", 0.1, 0.5).unwrap();
    assert_eq!(example.config.fixed_sets, quick.config.fixed_sets);
}

/// The scenario module's documented example (every table a file may hold)
/// parses, and a model builds from it.
#[test]
fn the_documented_scenario_example_parses_and_builds() {
    let source = include_str!("../src/scenario/mod.rs");
    let start = source
        .find("//! ```toml\n")
        .expect("the module doc has a TOML example");
    let body = &source[start + "//! ```toml\n".len()..];
    let end = body.find("//! ```\n").expect("the example ends");
    let text: String = body[..end]
        .lines()
        .map(|l| {
            l.strip_prefix("//! ")
                .unwrap_or(l.trim_start_matches("//!"))
        })
        .map(|l| format!("{l}\n"))
        .collect();
    let s = parse(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
    assert_eq!(s.config.prescribed.len(), 1);
    glossa::model::Model::new(&s.mesh, &s.config).unwrap();

    // Many of the example's values are the defaults, so reading them back
    // would not show that they were read. Each is changed in the text in
    // turn, and the new value must arrive in the scenario.
    type Read = fn(&Scenario) -> f64;
    let edits: [(&str, &str, f64, Read); 8] = [
        (
            "stiffness_factor = 0.2",
            "stiffness_factor = 0.35",
            0.35,
            |s| s.config.contact.stiffness_factor,
        ),
        (
            "grid_spacing_m = 0.002",
            "grid_spacing_m = 0.0015",
            0.0015,
            |s| s.config.contact.grid_spacing_m,
        ),
        (
            "friction_coefficient = 0.0",
            "friction_coefficient = 0.4",
            0.4,
            |s| s.config.contact.friction_coefficient,
        ),
        ("enabled = true", "enabled = false", 0.0, |s| {
            // The obstacles stay in the configuration; the model has none.
            glossa::model::Model::new(&s.mesh, &s.config)
                .unwrap()
                .obstacles
                .len() as f64
        }),
        ("safety = 0.9", "safety = 0.7", 0.7, |s| {
            s.config.time_step.safety
        }),
        ("check_interval = 25", "check_interval = 40", 40.0, |s| {
            s.config.time_step.check_interval as f64
        }),
        (
            "damping_alpha_per_s = 20.0",
            "damping_alpha_per_s = 35.0",
            35.0,
            |s| s.config.solver.damping_alpha_per_s,
        ),
        (
            "hourglass_coefficient = 1.0",
            "hourglass_coefficient = 2.5",
            2.5,
            |s| s.config.hourglass.hourglass_coefficient,
        ),
    ];
    for (from, to, want, read) in edits {
        assert_eq!(
            text.matches(from).count(),
            1,
            "the example has one {from:?}"
        );
        let edited = text.replace(from, to);
        let s = parse(&edited).unwrap_or_else(|e| panic!("{to}: {e}"));
        assert_eq!(read(&s), want, "{to}");
    }
}

/// A 1 cm block crushed by 2 cm in 20 ms: an element must invert. Frames
/// every `frame_interval_s` into `dir`.
fn crush(dir: &std::path::Path, frame_interval_s: f64) -> Scenario {
    use glossa::model::boundary::RigidMotion;
    use glossa::model::ModelConfig;
    let mesh = glossa::mesh::block([2, 2, 2], [0.01, 0.01, 0.01]);
    let config = ModelConfig {
        fixed_sets: vec![("z0".into(), 7)],
        prescribed: vec![(
            "z1".into(),
            7,
            RigidMotion {
                centre_m: [0.0; 3],
                axis: [0.0, 1.0, 0.0],
                angle_deg: 0.0,
                translation_m: [0.0, 0.0, -0.02],
                start_s: 0.0,
                duration_s: 0.02,
            },
        )],
        ..Default::default()
    };
    Scenario {
        name: "crush".into(),
        mesh,
        config,
        duration_s: 0.02,
        output: glossa::scenario::OutputSpec {
            dir: dir.join("crush"),
            frame_interval_s,
            frames: true,
        },
        activation_dynamics: None,
        limits: Default::default(),
    }
}

/// A run that fails before its first frame after t = 0 still reports the
/// largest displacement it reached (the crushed face's), not the rest
/// state's 0.
#[test]
fn a_failed_run_reports_the_largest_displacement_it_reached() {
    let dir = tempfile::tempdir().unwrap();
    let s = crush(dir.path(), 0.02);
    let e = glossa::run::simulate::run_scenario(&s, &glossa::run::Backend::Cpu, &mut |_| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("inverted"), "{e}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(s.output.dir.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(json["status"], "failed");
    assert_eq!(json["frames"].as_array().unwrap().len(), 1, "frame 0 only");
    let stopped = json["simulated_s"].as_f64().unwrap();
    assert!(stopped > 0.0 && stopped < 0.02, "{stopped}");
    // The face moves 2 cm in 20 ms: by a millimetre per millisecond.
    let peak = json["max_displacement_m"].as_f64().unwrap();
    assert!(peak > 0.5 * stopped, "{peak} m by t = {stopped} s");
    let at = json["max_displacement_time_s"].as_f64().unwrap();
    assert!(at > 0.0 && at <= stopped, "{at}");
    assert_eq!(json["max_displacement_checked"], "every step");
}

#[test]
fn an_inverting_run_stops_with_the_element_and_keeps_what_it_wrote() {
    let dir = tempfile::tempdir().unwrap();
    let s = crush(dir.path(), 0.002);
    let e = glossa::run::simulate::run_scenario(&s, &glossa::run::Backend::Cpu, &mut |_| {})
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("element") && e.contains("inverted") && e.contains("t = "),
        "{e}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(s.output.dir.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(json["status"], "failed");
    assert!(json["error"].as_str().unwrap().contains("inverted"));
    let frames = glossa::mesh::vtu::read_pvd(&s.output.dir.join("result.pvd")).unwrap();
    assert!(!frames.is_empty());
    for (_, f) in frames {
        glossa::mesh::vtu::read_frame(&f).unwrap();
    }
}

/// `[material.anisotropy]`: the reinforcement along the muscles' fibres
/// gives each muscle element one more fibre entry (the channel
/// `TISSUE_FIBRE`, along its first muscle fibre), a uniform direction one
/// in every element; a run with it deforms differently from one without.
/// Bad directions are refused at their key and line; "muscles" on a mesh
/// without muscles is refused by the model.
#[test]
fn the_tissue_reinforcement_is_read_and_built() {
    use glossa::model::{FibreDirection, Model};
    use glossa::terms::anisotropy::TISSUE_FIBRE;
    let text = "[mesh]\nbuiltin = \"coarse\"\n\n[material.anisotropy]\nfibre_stiffness_pa = 800.0\ndirection = \"muscles\"\n";
    let s = parse(text).unwrap();
    assert_eq!(s.config.tissue_fibre, FibreDirection::Muscles);
    assert_eq!(s.config.tissue.anisotropy.fibre_stiffness_pa, 800.0);
    let model = Model::new(&s.mesh, &s.config).unwrap();
    let reinforced = model
        .fibres
        .iter()
        .filter(|f| f.channel == TISSUE_FIBRE)
        .count();
    let muscular = (0..model.n_elements)
        .filter(|&e| model.fibre_offsets[e + 1] > model.fibre_offsets[e])
        .count();
    assert_eq!(reinforced, muscular);
    for e in 0..model.n_elements {
        let list =
            &model.fibres[model.fibre_offsets[e] as usize..model.fibre_offsets[e + 1] as usize];
        if let Some(last) = list.last() {
            assert_eq!(last.channel, TISSUE_FIBRE, "element {e}");
            assert_eq!(last.direction, list[0].direction, "element {e}");
        }
    }
    let text = "[mesh]\nbuiltin = \"coarse\"\n\n[material.anisotropy]\nfibre_stiffness_pa = 800.0\ndirection = [0.0, 0.0, 2.0]\n";
    let s = parse(text).unwrap();
    assert_eq!(
        s.config.tissue_fibre,
        FibreDirection::Uniform([0.0, 0.0, 1.0])
    );
    let model = Model::new(&s.mesh, &s.config).unwrap();
    let reinforced = model
        .fibres
        .iter()
        .filter(|f| f.channel == TISSUE_FIBRE)
        .count();
    assert_eq!(reinforced, model.n_elements);

    for (direction, want) in [
        ("[0.0, 0.0, 0.0]", "not all zero"),
        ("\"sideways\"", "expected \"muscles\" or a direction"),
        ("[1.0, 2.0]", "three numbers"),
        ("7", "found integer"),
    ] {
        let text = format!("[mesh]\nbuiltin = \"coarse\"\n\n[material.anisotropy]\nfibre_stiffness_pa = 800.0\ndirection = {direction}\n");
        let e = parse(&text).unwrap_err().to_string();
        assert!(
            e.contains("test.toml:6") && e.contains("material.anisotropy.direction"),
            "{e}"
        );
        assert!(e.contains(want), "{direction}: {e}");
    }
    let text = "[mesh]\nbuiltin = \"coarse\"\n\n[material.anisotropy]\nfibre_stiffness_pa = -1.0\n";
    let e = parse(text).unwrap_err().to_string();
    assert!(
        e.contains("test.toml:5") && e.contains("material.anisotropy.fibre_stiffness_pa"),
        "{e}"
    );

    let block = glossa::mesh::block([2, 2, 2], [0.01, 0.01, 0.01]);
    let mut config = glossa::model::ModelConfig::default();
    config.tissue.anisotropy.fibre_stiffness_pa = 100.0;
    let e = Model::new(&block, &config).unwrap_err().to_string();
    assert!(
        e.contains("has no muscle") && e.contains("[x, y, z]"),
        "{e}"
    );
    config.tissue_fibre = FibreDirection::Uniform([1.0, 0.0, 0.0]);
    assert!(Model::new(&block, &config).is_ok());
}

/// `[material.ogden]` and `[material.prony] strain_sensitivity`: read into
/// the tissue (an Ogden term stiffens the run's small-strain modulus);
/// values outside their ranges and an unknown key are refused with the
/// file, the line and the key, an active term with a zero exponent by the
/// model, naming the term.
#[test]
fn ogden_terms_and_strain_dependent_relaxation_are_read_and_checked() {
    let text = "[mesh]\nbuiltin = \"coarse\"\n\n[material]\nc10_pa = 0.001\nc20_pa = 0.0\n\n[material.ogden]\nmu1_pa = 700.0\nalpha1 = -19.0\n\n[material.prony]\ng = [0.5, 0.0, 0.0]\ntau_s = [1.0, 1.0, 1.0]\nstrain_sensitivity = 2.5\n";
    let s = parse(text).unwrap();
    let t = &s.config.tissue;
    assert_eq!((t.ogden.mu1_pa, t.ogden.alpha1), (700.0, -19.0));
    assert_eq!(t.prony.strain_sensitivity, 2.5);
    assert!((t.shear_modulus_pa() - (700.0 + 0.002)).abs() < 1e-9);
    assert!(glossa::model::Model::new(&s.mesh, &s.config).is_ok());

    for (line, want_line, key) in [
        ("mu1_pa = -5.0", 9, "material.ogden.mu1_pa"),
        ("alpha1 = 400.0", 9, "material.ogden.alpha1"),
        ("mu3_pa = 1.0", 9, "mu3_pa"),
    ] {
        let text = format!("[mesh]\nbuiltin = \"coarse\"\n\n[material]\nc10_pa = 100.0\n\n[material.ogden]\nmu2_pa = 10.0\n{line}\n");
        let e = parse(&text).err().expect("refused").to_string();
        assert!(
            e.contains(&format!("test.toml:{want_line}")) && e.contains(key),
            "{line}: {e}"
        );
    }
    let text = "[mesh]\nbuiltin = \"coarse\"\n\n[material.ogden]\nmu1_pa = 100.0\nalpha1 = 0.0\n";
    let s = parse(text).unwrap();
    let e = glossa::model::Model::new(&s.mesh, &s.config)
        .err()
        .expect("alpha1 = 0 refused")
        .to_string();
    assert!(e.contains("alpha1") && e.contains("at least 0.01"), "{e}");
    let text = "[mesh]\nbuiltin = \"coarse\"\n\n[material.prony]\nstrain_sensitivity = 1000.0\n";
    let e = parse(text).err().expect("beta refused").to_string();
    assert!(
        e.contains("test.toml:5") && e.contains("material.prony.strain_sensitivity"),
        "{e}"
    );
}

/// `[muscle] active_stiffness_ratio`: read into the model (the default 1
/// leaves the tissue passive), and refused below 1 (active muscle softer
/// than relaxed) with the file, the line and the key.
#[test]
fn the_active_stiffness_ratio_is_read_and_checked() {
    let text = "[mesh]\nbuiltin = \"coarse\"\n\n[muscle]\nactive_stiffness_ratio = 17.7\n";
    let s = parse(text).unwrap();
    assert_eq!(s.config.fibre.active_stiffness_ratio, 17.7);
    assert!(s.config.fibre.stiffens());
    assert!(!parse("[mesh]\nbuiltin = \"coarse\"\n")
        .unwrap()
        .config
        .fibre
        .stiffens());
    for value in ["0.5", "-2.0", "1e6"] {
        let text =
            format!("[mesh]\nbuiltin = \"coarse\"\n\n[muscle]\nactive_stiffness_ratio = {value}\n");
        let e = parse(&text).err().expect("refused").to_string();
        assert!(
            e.contains("test.toml:5")
                && e.contains("muscle.active_stiffness_ratio")
                && e.contains("in [1, 10000]"),
            "{value}: {e}"
        );
    }
}
