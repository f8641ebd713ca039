//! Sweeps: pattern expansion, shards, rows kept across a stop, --resume,
//! merge; the CPU backend always, the GPU backend where an adapter exists.

mod common;

use glossa::backend::gpu::{GpuContext, GpuOptions};
use glossa::run::Backend;
use glossa::sweep::{merge, read_rows, PatternSpec, RunOptions, Shard, Sweep};
use std::path::Path;

fn sweep_text(dir: &Path, patterns: &str) -> String {
    format!(
        r#"
[mesh]
builtin = "coarse"

[solver]
duration_s = 0.004

[patterns]
{patterns}

[sweep]
dir = "{}"
batch_size = 4
"#,
        dir.display()
    )
}

const GRID: &str = r#"kind = "grid"
muscles = ["GGP", "STY"]
levels = [0.0, 0.1, 0.2]"#;

fn cpu(shard: Option<Shard>, resume: bool) -> RunOptions {
    RunOptions {
        backend: Backend::Cpu,
        shard,
        resume,
        out_dir: None,
        progress: false,
        limits: Default::default(),
    }
}

#[test]
fn grid_list_and_latin_hypercube_expand_deterministically() {
    let grid: PatternSpec = toml::from_str(GRID).unwrap();
    let p = grid.expand().unwrap();
    assert_eq!(p.len(), 9);
    assert_eq!(p[5].levels, vec![("GGP".into(), 0.1), ("STY".into(), 0.2)]);
    let lhs: PatternSpec = toml::from_str(
        "kind = \"latin_hypercube\"\nmuscles = [\"GGP\", \"HG\"]\nsamples = 10\nseed = 7\nmax = 0.5",
    )
    .unwrap();
    let a = lhs.expand().unwrap();
    assert_eq!(a, lhs.expand().unwrap(), "seeded: the same every time");
    // One sample in each tenth of [0, 0.5] along each muscle.
    for m in 0..2 {
        let mut strata: Vec<usize> = a.iter().map(|p| (p.levels[m].1 / 0.05) as usize).collect();
        strata.sort();
        assert_eq!(strata, (0..10).collect::<Vec<_>>());
    }
    let list: PatternSpec =
        toml::from_str("kind = \"list\"\npatterns = [{ GGP = 0.1 }, { STY = 0.05, HG = 0.1 }]")
            .unwrap();
    assert_eq!(list.expand().unwrap().len(), 2);
    let bad: PatternSpec = toml::from_str("kind = \"list\"\npatterns = [{ XYZ = 0.1 }]").unwrap();
    assert!(bad.expand().unwrap_err().to_string().contains("XYZ"));
}

#[test]
fn bad_patterns_are_refused_before_anything_is_allocated_or_run() {
    for (spec, says) in [
        ("kind = \"list\"\npatterns = []", "the list has no pattern"),
        (
            "kind = \"grid\"\nmuscles = [\"GGP\", \"ggp\"]\nlevels = [0.1]",
            "muscle 'ggp' is named twice",
        ),
        (
            "kind = \"list\"\npatterns = [{ GGP = 0.1, ggp = 0.2 }]",
            "muscle 'ggp' is named twice",
        ),
        (
            "kind = \"latin_hypercube\"\nmuscles = []\nsamples = 3",
            "the patterns name no muscle",
        ),
        // Would need 800 GB: refused, not an allocation failure.
        (
            "kind = \"latin_hypercube\"\nmuscles = [\"GGP\"]\nsamples = 100000000000",
            "1 <= samples <= 10000000",
        ),
        (
            "kind = \"grid\"\nmuscles = [\"GGP\", \"GGM\", \"GGA\", \"SL\", \"IL\", \"HG\", \"STY\", \"TRANS\", \"VERT\"]\nlevels = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6]",
            "more than 10000000 patterns",
        ),
    ] {
        let p: PatternSpec = toml::from_str(spec).unwrap();
        let e = p.expand().unwrap_err().to_string();
        assert!(e.contains(says), "{spec}: {e}");
    }
    // An empty pattern in a list is the tongue at rest.
    let rest: PatternSpec =
        toml::from_str("kind = \"list\"\npatterns = [{}, { GGP = 0.1 }]").unwrap();
    assert_eq!(rest.expand().unwrap().len(), 2);
}

#[test]
fn shards_partition_the_patterns_and_merge_joins_them() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = Sweep::from_str(&sweep_text(tmp.path(), GRID), "test.toml", tmp.path()).unwrap();
    let mut total = 0;
    for k in 1..=3 {
        let r = sweep.run(&cpu(Some(Shard { k, n: 3 }), false)).unwrap();
        assert_eq!(r.failed, 0);
        total += r.ran;
    }
    assert_eq!(total, 9);
    let m = merge(tmp.path(), tmp.path()).unwrap();
    assert_eq!((m.parts, m.rows, m.total_patterns), (3, 9, Some(9)));
    assert!(m.missing.is_empty());
    let rows = read_rows(&tmp.path().join("rows.jsonl")).unwrap();
    assert_eq!(
        rows.iter().map(|r| r.pattern).collect::<Vec<_>>(),
        (0..9).collect::<Vec<_>>()
    );
    // Pattern 0 activates nothing: nothing moves. The others move the tongue.
    assert!(rows[0].max_displacement_mm < 1e-9);
    assert!(rows[4].max_displacement_mm > 0.0);
    assert!(rows[4].muscles["GGP"].max_von_mises_stress_pa > 0.0);
    // The hourglass share: none where nothing is strained, a fraction where
    // the tongue moved.
    assert_eq!(rows[0].hourglass_share, None);
    let share = rows[4].hourglass_share.unwrap();
    assert!(share > 0.0 && share < 1.0, "{share}");
    // A row written before the share was recorded still reads, without it.
    let mut old: serde_json::Value = serde_json::to_value(&rows[4]).unwrap();
    old.as_object_mut().unwrap().remove("hourglass_share");
    let old: glossa::sweep::Row = serde_json::from_value(old).unwrap();
    assert_eq!((old.pattern, old.hourglass_share), (4, None));
    let csv = std::fs::read_to_string(tmp.path().join("rows.csv")).unwrap();
    assert_eq!(csv.lines().count(), 10);
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let column = header.iter().position(|&h| h == "hourglass_share").unwrap();
    let fifth: Vec<&str> = csv.lines().nth(5).unwrap().split(',').collect();
    // Written with seven significant digits.
    let written: f64 = fifth[column].parse().unwrap();
    assert!(
        (written - share).abs() <= 1e-6 * share,
        "{written} against {share}"
    );
    assert!(csv
        .lines()
        .next()
        .unwrap()
        .starts_with("pattern,status,a_GGP,a_STY,tip_dx_mm"));
    // The outline: unchanged where nothing moved, changed where the tongue
    // moved, its four columns as in the JSON.
    assert_eq!(rows[0].outline_mm.len(), 4);
    assert!(rows[0].outline_mm.values().all(|c| c.abs() < 1e-9));
    assert!(rows[4].outline_mm.values().any(|c| c.abs() > 1e-6));
    for station in ["dorsum", "palatal", "blade", "front"] {
        let column = header
            .iter()
            .position(|&h| h == format!("outline_{station}_mm"))
            .unwrap();
        let written: f64 = fifth[column].parse().unwrap();
        let c = rows[4].outline_mm[station];
        assert!(
            (written - c).abs() <= 1e-6 * c.abs(),
            "{station}: {written} against {c}"
        );
    }
    let mut old: serde_json::Value = serde_json::to_value(&rows[4]).unwrap();
    old.as_object_mut().unwrap().remove("outline_mm");
    let old: glossa::sweep::Row = serde_json::from_value(old).unwrap();
    assert!(old.outline_mm.is_empty());
    assert!("0/3".parse::<Shard>().is_err() && "4/3".parse::<Shard>().is_err());
}

/// A pattern the solver stops (IL at full activation inverts an element of
/// the coarse tongue at 14 ms) leaves a row that says why and reads back
/// like the others, beside the pattern that ran to the end.
#[test]
fn a_failed_pattern_leaves_a_row_that_reads_back() {
    let tmp = tempfile::tempdir().unwrap();
    let list = r#"kind = "list"
patterns = [{ IL = 1.0 }, { GGP = 0.1 }]"#;
    let text = sweep_text(tmp.path(), list).replace("duration_s = 0.004", "duration_s = 0.03");
    let sweep = Sweep::from_str(&text, "test.toml", tmp.path()).unwrap();
    let r = sweep.run(&cpu(None, false)).unwrap();
    assert_eq!((r.ran, r.failed), (2, 1));
    let mut rows = read_rows(&tmp.path().join("rows.jsonl")).unwrap();
    rows.sort_by_key(|r| r.pattern);
    assert!(rows[0].status.contains("inverted"), "{}", rows[0].status);
    assert_eq!(rows[1].status, "ok");
    for row in &rows {
        assert!(row.tip_mm.iter().all(|c| c.is_finite()));
        assert!(row.outline_mm.values().all(|c| c.is_finite()));
        assert!(!row.outline_mm.is_empty(), "pattern {}", row.pattern);
    }
    let csv = std::fs::read_to_string(tmp.path().join("rows.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3);
}

#[test]
fn a_stopped_sweep_keeps_its_rows_and_resume_redoes_none() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = Sweep::from_str(&sweep_text(tmp.path(), GRID), "test.toml", tmp.path()).unwrap();
    let first = sweep.run(&cpu(None, false)).unwrap();
    assert_eq!(first.ran, 9);
    let path = tmp.path().join("rows.jsonl");
    let rows = read_rows(&path).unwrap();
    // Simulate a stop after 4 rows, the fifth half written.
    let text = std::fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let kept = format!(
        "{}\n{}",
        lines[..4].join("\n"),
        &lines[4][..lines[4].len() / 2]
    );
    std::fs::write(&path, kept).unwrap();
    assert!(
        sweep.run(&cpu(None, false)).is_err(),
        "refuses to overwrite without --resume"
    );
    let again = sweep.run(&cpu(None, true)).unwrap();
    assert_eq!((again.already_done, again.ran), (4, 5));
    let mut after = read_rows(&path).unwrap();
    after.sort_by_key(|r| r.pattern);
    assert_eq!(after.len(), 9);
    let mut before = rows.clone();
    before.sort_by_key(|r| r.pattern);
    for (a, b) in after.iter().zip(&before) {
        assert_eq!(a.pattern, b.pattern);
        assert!(
            (a.max_displacement_mm - b.max_displacement_mm).abs()
                <= 1e-12 * b.max_displacement_mm.max(1.0)
        );
    }
    let nothing = sweep.run(&cpu(None, true)).unwrap();
    assert_eq!(nothing.ran, 0);
}

#[test]
fn the_gpu_backend_gives_the_cpu_rows() {
    let ctx = match GpuContext::new(&GpuOptions {
        allow_software: true,
        ..Default::default()
    }) {
        Ok(c) => c,
        Err(e) => {
            common::skip_without_adapter("the_gpu_backend_gives_the_cpu_rows", &e.to_string());
            return;
        }
    };
    let tmp = tempfile::tempdir().unwrap();
    let list = r#"kind = "list"
patterns = [{ GGP = 0.1 }, { STY = 0.1, HG = 0.05 }, { SL = 0.2 }, { GGA = 0.1, IL = 0.1 }, { TRANS = 0.05 }]"#;
    let sweep = Sweep::from_str(&sweep_text(tmp.path(), list), "test.toml", tmp.path()).unwrap();
    let cpu_dir = tmp.path().join("cpu");
    let gpu_dir = tmp.path().join("gpu");
    sweep
        .run(&RunOptions {
            out_dir: Some(cpu_dir.clone()),
            ..cpu(None, false)
        })
        .unwrap();
    let r = sweep
        .run(&RunOptions {
            backend: Backend::Gpu(Box::new(ctx)),
            out_dir: Some(gpu_dir.clone()),
            ..cpu(None, false)
        })
        .unwrap();
    assert_eq!((r.ran, r.failed), (5, 0));
    let mut a = read_rows(&cpu_dir.join("rows.jsonl")).unwrap();
    let mut b = read_rows(&gpu_dir.join("rows.jsonl")).unwrap();
    a.sort_by_key(|r| r.pattern);
    b.sort_by_key(|r| r.pattern);
    // The batch shares one step (the smallest of its patterns') while each
    // CPU run takes its own; 4 ms is deep in the transient, where the
    // explicit scheme's dispersion of the fastest (dilatational) waves
    // depends on dt / dt_crit: measured up to 1.2e-2 (TRANS), not f32 agreement.
    // tests/gpu.rs compares with one step size for all, to 1e-3. TRANS is
    // at 0.05: at 0.1 its run on the coarse tongue is ill-conditioned (the
    // force-velocity term's unresolved fibre viscosity, see
    // a_batch_of_8_equals_8_single_runs in tests/gpu.rs) and the rows
    // differed by 4.2e-2 on the current mesh.
    for (x, y) in a.iter().zip(&b) {
        let scale = x.max_displacement_mm;
        assert!(scale > 0.0);
        assert!(
            (x.max_displacement_mm - y.max_displacement_mm).abs() <= 3e-2 * scale,
            "{x:?}\n{y:?}"
        );
        for k in 0..3 {
            assert!((x.tip_mm[k] - y.tip_mm[k]).abs() <= 3e-2 * scale);
        }
        assert_eq!(x.outline_mm.len(), y.outline_mm.len());
        for (station, c) in &x.outline_mm {
            assert!(
                (c - y.outline_mm[station]).abs() <= 3e-2 * scale,
                "{station}"
            );
        }
    }
}

/// A sweep file is a scenario: a sweep of the built-in tongue takes its
/// boundary conditions as `glossa simulate` does (hyoid, mandible and
/// mylohyoid lines fixed, the rigid walls, the styloid anchors), each
/// changed with the scenario's own keys; a mesh file has no walls and no
/// anchors unless the file gives them.
#[test]
fn sweeps_take_the_default_tongues_boundary_conditions() {
    let dir = tempfile::tempdir().unwrap();
    let text = sweep_text(dir.path(), GRID);
    let sweep = Sweep::from_str(&text, "s.toml", dir.path()).unwrap();
    let t = glossa::mesh::tongue::generate(glossa::mesh::tongue::Resolution::Coarse);
    let reference =
        glossa::model::Model::new(&t.mesh, &glossa::model::ModelConfig::for_tongue(&t)).unwrap();
    assert_eq!(sweep.model.node_constraint, reference.node_constraint);
    assert_eq!(sweep.model.obstacles.len(), t.obstacles.len());
    assert_eq!(sweep.model.anchors, reference.anchors);
    assert!(!sweep.model.anchors.anchors.is_empty());

    let off = format!(
        "anchor = []\n{}\n[[boundary.fixed]]\nset = \"hyoid\"\n",
        text.replace(
            "builtin = \"coarse\"",
            "builtin = \"coarse\"\nobstacles = \"none\""
        )
    );
    let sweep = Sweep::from_str(&off, "s.toml", dir.path()).unwrap();
    assert!(sweep.model.obstacles.is_empty());
    assert!(sweep.model.anchors.anchors.is_empty());
    let hyoid = &t.mesh.node_sets["hyoid"];
    let fixed = sweep
        .model
        .node_constraint
        .iter()
        .filter(|c| c.fixed_mask == 7)
        .count();
    assert_eq!(fixed, hyoid.len());

    // Every scenario key works in a sweep: here a material key, out of
    // range, is refused with its line, as in a scenario.
    let bad = text.replace("[solver]", "[material]\nc10_pa = -1.0\n\n[solver]");
    let err = Sweep::from_str(&bad, "s.toml", dir.path())
        .err()
        .expect("C10 < 0")
        .to_string();
    assert!(
        err.contains("s.toml:") && err.contains("material.c10_pa"),
        "{err}"
    );

    // A mesh file has no walls and no anchors of its own.
    let mesh_path = dir.path().join("block.vtu");
    glossa::mesh::vtu::write_mesh(&glossa::mesh::block([2, 2, 2], [0.01; 3]), &mesh_path).unwrap();
    let file = text
        .replace("builtin = \"coarse\"", "path = \"block.vtu\"")
        .replace(
            "kind = \"grid\"\nmuscles = [\"GGP\", \"STY\"]\nlevels = [0.0, 0.1, 0.2]",
            "kind = \"list\"\npatterns = [{}]",
        );
    let sweep = Sweep::from_str(&file, "s.toml", dir.path()).unwrap();
    assert!(sweep.model.obstacles.is_empty() && sweep.model.anchors.anchors.is_empty());
}

/// A scenario refuses a sweep's tables, and a sweep needs its patterns.
#[test]
fn scenarios_and_sweeps_keep_their_own_tables() {
    let dir = tempfile::tempdir().unwrap();
    let text = sweep_text(dir.path(), GRID);
    let err = glossa::scenario::Scenario::from_str(&text, "s.toml", dir.path(), "s")
        .err()
        .expect("a scenario with [patterns]")
        .to_string();
    assert!(
        err.contains("glossa sweep") && err.contains("patterns"),
        "{err}"
    );
    let no_patterns = "[mesh]\nbuiltin = \"coarse\"\n";
    let err = Sweep::from_str(no_patterns, "n.toml", dir.path())
        .err()
        .expect("a sweep without [patterns]")
        .to_string();
    assert!(
        err.contains("n.toml") && err.contains("[patterns]"),
        "{err}"
    );
}

/// The example sweep (the chapter's directions of motion) parses: one
/// pattern per muscle.
#[test]
fn the_example_sweep_parses() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/directions.toml");
    let sweep = Sweep::from_file(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    assert_eq!(sweep.patterns.len(), 11);
}

#[test]
fn activation_dynamics_turn_a_sweeps_levels_into_excitations() {
    let dir = tempfile::tempdir().unwrap();
    let text = sweep_text(dir.path(), GRID)
        + "\n[activation_dynamics]\nactivation_time_constant_s = 0.01\n";
    let sweep = Sweep::from_str(&text, "dyn.toml", dir.path()).unwrap();
    let pattern = sweep.pattern(&sweep.patterns[5]);
    assert_eq!(pattern.len(), 2);
    let (_, ggp) = &pattern[0];
    // GGP at 0.1 from t = 0, tau_act = 10 ms: a(t) = 0.1 (1 - exp(-t / 10 ms))
    // over the sweep's 4 ms, held after.
    assert_eq!(ggp.at(0.0), 0.0);
    for t in [0.001, 0.004] {
        let want = 0.1 * (1.0 - (-t / 0.01f64).exp());
        assert!(
            (ggp.at(t) - want).abs() < 1e-6,
            "t = {t}: {} vs {want}",
            ggp.at(t)
        );
    }
    assert_eq!(ggp.at(1.0), ggp.at(0.004));
    let bad = sweep_text(dir.path(), GRID)
        + "\n[activation_dynamics]\nactivation_time_constant_s = 5.0\n";
    let e = match Sweep::from_str(&bad, "bad.toml", dir.path()) {
        Ok(_) => panic!("a 5 s time constant was taken"),
        Err(e) => e.to_string(),
    };
    assert!(
        e.contains("bad.toml") && e.contains("activation_dynamics.activation_time_constant_s"),
        "{e}"
    );
}

/// `vtu = true` leaves each pattern's final frame, with the fields of a
/// simulation's frames, and the frame agrees with the pattern's row.
#[test]
fn a_sweep_writes_each_patterns_final_frame() {
    let tmp = tempfile::tempdir().unwrap();
    let text = sweep_text(
        tmp.path(),
        "kind = \"list\"\npatterns = [{ GGP = 0.0 }, { GGP = 0.1 }]",
    )
    .replace("batch_size = 4", "batch_size = 4\nvtu = true");
    let sweep = Sweep::from_str(&text, "test.toml", tmp.path()).unwrap();
    assert_eq!(sweep.run(&cpu(None, false)).unwrap().ran, 2);
    let mut rows = read_rows(&tmp.path().join("rows.jsonl")).unwrap();
    rows.sort_by_key(|r| r.pattern);
    for (id, level) in [(0usize, 0.0), (1, 0.1)] {
        let path = tmp.path().join(format!("frames/pattern_{id:06}.vtu"));
        let frame = glossa::mesh::vtu::read_frame(&path)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_eq!(frame.cells.len(), 780);
        let (nc, u) = &frame.point_data["displacement"];
        assert_eq!((*nc, u.len()), (3, 3 * frame.points.len()));
        for name in [
            "von_mises_strain",
            "von_mises_stress",
            "fibre_stretch",
            "activation",
            "hourglass_share",
        ] {
            let (nc, values) = &frame.cell_data[name];
            assert_eq!((*nc, values.len()), (1, 780), "{name}");
        }
        let max_u_mm = u
            .chunks(3)
            .map(|d| (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt())
            .fold(0.0, f64::max)
            * 1e3;
        let row = &rows[id];
        assert_eq!(row.pattern, id);
        assert!(
            (max_u_mm - row.max_displacement_mm).abs() <= 1e-6 * row.max_displacement_mm.max(1e-3),
            "pattern {id}: frame {max_u_mm} mm, row {} mm",
            row.max_displacement_mm
        );
        let max_of = |name: &str| {
            frame.cell_data[name]
                .1
                .iter()
                .copied()
                .fold(f64::MIN, f64::max)
        };
        // Fields are written as Float32.
        assert_eq!(max_of("activation"), level as f32 as f64, "pattern {id}");
        let stretch = &frame.cell_data["fibre_stretch"].1;
        let moved = stretch.iter().any(|&l| (l - 1.0).abs() > 1e-6);
        assert_eq!(
            moved,
            level > 0.0,
            "pattern {id}: fibres stretched only when active"
        );
    }
}

/// A sweep whose patterns would take too many steps, one by one (a
/// nanosecond fixed step) or all together (a hundred thousand patterns of
/// 0.5 s), is refused before anything is written; `--allow-long` (the
/// limits' `allow_long`) lets it run.
#[test]
fn a_sweep_beyond_the_step_limits_is_refused_before_it_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let rows = tmp.path().join("rows");
    let fine = sweep_text(&rows, GRID).replace(
        "duration_s = 0.004",
        "duration_s = 0.5\n[solver.time_step]\nfixed_dt_s = 1e-9",
    );
    let sweep = Sweep::from_str(&fine, "fine.toml", tmp.path()).unwrap();
    let e = sweep.run(&cpu(None, false)).err().expect("ran").to_string();
    assert!(
        e.contains("fine.toml: about 5.00e8 steps (0.5 s at the fixed step 1.000e-9 s), above the limit of 1e7"),
        "{e}"
    );
    assert!(!rows.exists(), "the refused sweep made its folder");
    let allowed = RunOptions {
        limits: glossa::run::budget::Limits { allow_long: true },
        ..cpu(None, false)
    };
    sweep.check_budget(&allowed).unwrap();

    let many = sweep_text(
        &rows,
        "kind = \"latin_hypercube\"\nmuscles = [\"GGP\", \"STY\"]\nsamples = 100000\nseed = 1\nmin = 0.0\nmax = 0.2",
    )
    .replace("duration_s = 0.004", "duration_s = 0.5");
    let sweep = Sweep::from_str(&many, "many.toml", tmp.path()).unwrap();
    let e = sweep.run(&cpu(None, false)).err().expect("ran").to_string();
    assert!(
        e.contains("many.toml: 100000 patterns of about") && e.contains("above the limit of 1e9"),
        "{e}"
    );
    assert!(!rows.exists(), "the refused sweep made its folder");
    // One shard of a hundred is within.
    sweep
        .check_budget(&RunOptions {
            shard: Some("1/100".parse().unwrap()),
            ..cpu(None, false)
        })
        .unwrap();
}

/// `--resume` with nothing left to run rewrites the rows it keeps (in
/// pattern order): each of their numbers must come back bit for bit,
/// however often (read back inexactly, numbers changed in their last digit,
/// more with each resume).
#[test]
fn resumes_with_nothing_to_run_keep_every_number_exactly() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = Sweep::from_str(&sweep_text(tmp.path(), GRID), "test.toml", tmp.path()).unwrap();
    sweep.run(&cpu(None, false)).unwrap();
    // The rows' lines, sorted (the first run appends them as they finish).
    let lines = |name: &str| {
        let text = std::fs::read_to_string(tmp.path().join(name)).unwrap();
        let mut lines: Vec<String> = text.lines().map(String::from).collect();
        lines.sort();
        lines
    };
    let first = (lines("rows.jsonl"), lines("rows.csv"));
    assert_eq!(first.0.len(), 9);
    for k in 1..=3 {
        assert_eq!(sweep.run(&cpu(None, true)).unwrap().ran, 0);
        let again = (lines("rows.jsonl"), lines("rows.csv"));
        for (a, b) in again.0.iter().zip(&first.0) {
            assert!(a == b, "resume {k} changed a row:\n{b}\n{a}");
        }
        assert!(again.1 == first.1, "resume {k} changed the CSV");
    }
}

/// `--resume` after the sweep file was edited (other levels, another
/// duration) would keep the old rows beside the new: it is refused, naming
/// what differs; the unedited file resumes.
#[test]
fn resume_refuses_the_rows_of_an_edited_sweep_file() {
    let tmp = tempfile::tempdir().unwrap();
    let text = sweep_text(tmp.path(), GRID);
    let sweep = Sweep::from_str(&text, "test.toml", tmp.path()).unwrap();
    sweep.run(&cpu(None, false)).unwrap();
    let rows = std::fs::read_to_string(tmp.path().join("rows.jsonl")).unwrap();
    let levels = Sweep::from_str(
        &text.replace("levels = [0.0, 0.1, 0.2]", "levels = [0.0, 0.15, 0.3]"),
        "test.toml",
        tmp.path(),
    )
    .unwrap();
    let e = levels
        .run(&cpu(None, true))
        .err()
        .expect("resumed")
        .to_string();
    assert!(
        e.contains("its rows are of another sweep (the sweep files' tables differ)")
            && e.contains("--resume would mix the two"),
        "{e}"
    );
    let longer = Sweep::from_str(
        &text.replace("duration_s = 0.004", "duration_s = 0.006"),
        "test.toml",
        tmp.path(),
    )
    .unwrap();
    let e = longer
        .run(&cpu(None, true))
        .err()
        .expect("resumed")
        .to_string();
    assert!(
        e.contains("duration_s 0.006 s for test.toml, 0.004 s for"),
        "{e}"
    );
    // Nothing was touched, and the sweep itself still resumes.
    assert_eq!(
        std::fs::read_to_string(tmp.path().join("rows.jsonl")).unwrap(),
        rows
    );
    assert_eq!(sweep.run(&cpu(None, true)).unwrap().ran, 0);
}

/// `merge` joins the parts only: a second merge into the same folder does
/// not read the first one's rows.jsonl as a part, and parts of sweeps of
/// different durations, or without a manifest, are refused by name.
#[test]
fn merge_joins_the_parts_of_one_sweep_only() {
    let tmp = tempfile::tempdir().unwrap();
    let text = sweep_text(tmp.path(), GRID);
    let sweep = Sweep::from_str(&text, "test.toml", tmp.path()).unwrap();
    for k in 1..=2 {
        sweep.run(&cpu(Some(Shard { k, n: 2 }), false)).unwrap();
    }
    for _ in 0..2 {
        let m = merge(tmp.path(), tmp.path()).unwrap();
        assert_eq!((m.parts, m.rows, m.total_patterns), (2, 9, Some(9)));
    }
    // Part 2 redone by a sweep of another duration.
    for ext in ["jsonl", "csv"] {
        std::fs::remove_file(tmp.path().join(format!("rows.part-2-of-2.{ext}"))).unwrap();
    }
    let longer = Sweep::from_str(
        &text.replace("duration_s = 0.004", "duration_s = 0.006"),
        "longer.toml",
        tmp.path(),
    )
    .unwrap();
    longer.run(&cpu(Some(Shard { k: 2, n: 2 }), false)).unwrap();
    let e = merge(tmp.path(), tmp.path())
        .err()
        .expect("merged")
        .to_string();
    assert!(
        e.contains("rows.part-1-of-2.jsonl and")
            && e.contains("rows.part-2-of-2.jsonl are parts of different sweeps (")
            && e.contains("duration_s 0.004 s for"),
        "{e}"
    );
    std::fs::remove_file(tmp.path().join("manifest.part-2-of-2.json")).unwrap();
    let e = merge(tmp.path(), tmp.path())
        .err()
        .expect("merged")
        .to_string();
    assert!(
        e.contains("rows.part-2-of-2.jsonl: no fingerprint in"),
        "{e}"
    );
}
