//! No panic on user input: every reader of user files (Abaqus, VTK XML and
//! its collections, OBJ obstacles, the ArtiSynth/ANSYS folder, scenario,
//! sweep and experiment files, the datasets' CSV) is fed seeded mutations of a valid file (lines
//! deleted, repeated, cut short or swapped; numbers replaced by 0, -1,
//! +-1e300, NaN, +-inf, a huge integer, nothing or a string) and must answer
//! each with a value or an error, never a panic. Mutated scenarios that
//! still parse are also run, briefly, on the coarse tongue. The seeds are
//! fixed, so a failure is reproducible; its message holds the mutated text.

mod common;

use glossa::calibrate::experiment::{parse_csv, Experiment, Kind};
use glossa::mesh::{abaqus, vtu, Obstacle};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

/// Mutations per reader (scenario files build the coarse tongue each time).
const MUTATIONS: usize = 150;

/// xorshift64: a small deterministic generator.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    /// Uniform in 0..n (0 when n is 0).
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// What a number in the file is replaced by.
const REPLACEMENTS: [&str; 14] = [
    "0",
    "-1",
    "1e300",
    "-1e300",
    "nan",
    "inf",
    "-inf",
    "99999999999999999999",
    "",
    "1.5",
    "-0",
    "0.0000001",
    "\"x\"",
    "4294967296",
];

/// Byte ranges of the number-like tokens of a line.
fn numbers(line: &str) -> Vec<(usize, usize)> {
    let b = line.as_bytes();
    let starts = |c: u8| c.is_ascii_digit() || c == b'-' || c == b'.';
    let within = |c: u8| c.is_ascii_alphanumeric() || c == b'-' || c == b'.' || c == b'+';
    let mut tokens = Vec::new();
    let mut j = 0;
    while j < b.len() {
        if starts(b[j]) {
            let s = j;
            while j < b.len() && within(b[j]) {
                j += 1;
            }
            tokens.push((s, j));
        } else {
            j += 1;
        }
    }
    tokens
}

/// One to three edits of `text`.
fn mutate(text: &str, rng: &mut Rng) -> String {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    if lines.is_empty() {
        lines.push(String::new());
    }
    for _ in 0..1 + rng.below(3) {
        let i = rng.below(lines.len());
        match rng.below(6) {
            0 => {
                lines.remove(i);
                if lines.is_empty() {
                    lines.push(String::new());
                }
            }
            1 => {
                let line = lines[i].clone();
                lines.insert(i, line);
            }
            2 | 3 => {
                let tokens = numbers(&lines[i]);
                if !tokens.is_empty() {
                    let (s, e) = tokens[rng.below(tokens.len())];
                    let with = REPLACEMENTS[rng.below(REPLACEMENTS.len())];
                    lines[i] = format!("{}{with}{}", &lines[i][..s], &lines[i][e..]);
                }
            }
            4 => {
                let line = &lines[i];
                let mut cut = rng.below(line.len() + 1);
                while !line.is_char_boundary(cut) {
                    cut -= 1;
                }
                lines[i] = line[..cut].to_string();
            }
            _ => {
                let j = rng.below(lines.len());
                lines.swap(i, j);
            }
        }
    }
    lines.join("\n") + "\n"
}

/// Feeds `n` mutations of `text` to `read`; fails on the first panic.
fn no_panic(what: &str, seed: u64, n: usize, text: &str, read: &dyn Fn(&str)) {
    let mut rng = Rng(seed);
    for k in 0..n {
        let mutated = mutate(text, &mut rng);
        if catch_unwind(AssertUnwindSafe(|| read(&mutated))).is_err() {
            panic!("{what}: mutation {k} (seed {seed}) panicked; the text was:\n{mutated}");
        }
    }
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn mesh_readers_never_panic() {
    let cube = "*NODE\n1, 0, 0, 0\n2, 1, 0, 0\n3, 1, 1, 0\n4, 0, 1, 0\n5, 0, 0, 1\n\
                6, 1, 0, 1\n7, 1, 1, 1\n8, 0, 1, 1\n*ELEMENT, TYPE=C3D8\n1, 1, 2, 3, 4, 5, 6, 7, 8\n\
                *NSET, NSET=hyoid\n1, 2\n*ELSET, ELSET=GGP\n1\n*DISTRIBUTION, NAME=GGP_FIBRE\n1, 1, 0, 0\n";
    no_panic("abaqus", 1, 4 * MUTATIONS, cube, &|t| {
        let _ = abaqus::parse_inp(t, "m.inp");
    });
    let obj = std::fs::read_to_string(root().join("meshes/palate.obj")).unwrap();
    no_panic("obj", 2, MUTATIONS, &obj, &|t| {
        let _ = Obstacle::from_obj(t, "o.obj", "palate", 0.01);
    });
    let dir = tempfile::tempdir().unwrap();
    let valid = dir.path().join("valid.vtu");
    vtu::write_mesh(&glossa::mesh::block([2, 2, 1], [0.01; 3]), &valid).unwrap();
    let text = std::fs::read_to_string(&valid).unwrap();
    let path = dir.path().join("m.vtu");
    no_panic("vtu", 3, 2 * MUTATIONS, &text, &|t| {
        std::fs::write(&path, t).unwrap();
        let _ = vtu::read_mesh(&path);
        let _ = vtu::read_frame(&path);
    });
    let pvd = "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n\
               <DataSet timestep=\"0\" file=\"valid.vtu\"/>\n<DataSet timestep=\"0.1\" file=\"valid.vtu\"/>\n\
               </Collection>\n</VTKFile>\n";
    let path = dir.path().join("r.pvd");
    no_panic("pvd", 4, MUTATIONS, pvd, &|t| {
        std::fs::write(&path, t).unwrap();
        let _ = vtu::read_pvd(&path);
    });
}

#[test]
fn scenario_and_sweep_files_never_panic() {
    let examples = root().join("examples");
    for (seed, name) in [
        (5, "ggp.toml"),
        (6, "ggp_excitation.toml"),
        (7, "supine.toml"),
    ] {
        // On the coarse tongue, to keep each parse short.
        let text = std::fs::read_to_string(examples.join(name))
            .unwrap()
            .replace("\"full\"", "\"coarse\"");
        no_panic(name, seed, MUTATIONS, &text, &|t| {
            let _ = glossa::scenario::Scenario::from_str(t, "s.toml", &examples, "s");
        });
    }
    let text = std::fs::read_to_string(examples.join("directions.toml"))
        .unwrap()
        .replace("\"full\"", "\"coarse\"");
    no_panic("sweep", 8, MUTATIONS, &text, &|t| {
        let _ = glossa::sweep::Sweep::from_str(t, "w.toml", &examples);
    });
}

#[test]
fn experiment_files_and_datasets_never_panic() {
    let path = root().join("experiments/muscle_compression.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    no_panic("experiment", 9, MUTATIONS, &text, &|t| {
        let _ = Experiment::parse(t, &path);
    });
    // A dataset in the layout of ../shared/data/muscle-compression.
    let csv = "time_s,stretch,cauchy_stress_pa\n0.0000,0.999652,-7.628\n8.0148,0.959578,-59.423\n\
               17.6736,0.911284,-124.205\n25.2774,0.873265,-206.326\n30.0,0.85,-250.0\n";
    for (seed, kind) in [
        (10, Kind::Uniaxial),
        (11, Kind::Shear),
        (12, Kind::Compression),
        (13, Kind::Indentation),
    ] {
        no_panic(kind.name(), seed, MUTATIONS, csv, &|t| {
            let _ = parse_csv(t, Path::new("d.csv"), kind);
        });
    }
}

#[test]
fn the_artisynth_reader_never_panics() {
    let source = glossa::scenario::artisynth_dir();
    if !source.join("tongue.node").exists() {
        common::skip_without_data("the_artisynth_reader_never_panics", &source);
        return;
    }
    // A working copy in a temporary folder, one file mutated at a time.
    let dir = tempfile::tempdir().unwrap();
    let names = [
        "tongue.node",
        "tongue.elem",
        "CreateMuscles.mac",
        "Fibers.mac",
        "jawAttachments.txt",
        "hyoidAttachments.txt",
    ];
    for entry in std::fs::read_dir(&source).unwrap() {
        let p = entry.unwrap().path();
        std::fs::copy(&p, dir.path().join(p.file_name().unwrap())).unwrap();
    }
    for (seed, name) in (20..).zip(names) {
        // (Some of these files are not UTF-8: they are mutated as read lossily.)
        let original = std::fs::read(source.join(name)).unwrap();
        let path = dir.path().join(name);
        no_panic(
            name,
            seed,
            MUTATIONS / 3,
            &String::from_utf8_lossy(&original),
            &|t| {
                std::fs::write(&path, t).unwrap();
                let _ = glossa::mesh::artisynth::read_artisynth(dir.path());
            },
        );
        std::fs::write(&path, &original).unwrap();
    }
}

/// A scenario that uses every table (on the coarse tongue, 4 ms), whose
/// mutations are run, not only parsed.
const RICH_SCENARIO: &str = r#"[mesh]
builtin = "coarse"
obstacles = "builtin"
[material]
c10_pa = 192.0
c20_pa = 90.0
[muscle]
sigma_max_pa = 1.0e5
passive_p1 = 0.05
[[activation]]
muscle = "GGP"
kind = "constant"
level = 0.1
[[activation]]
muscle = "STY_L"
kind = "ramp"
level = 0.3
start_s = 0.001
rise_s = 0.002
[[activation]]
muscle = "SL"
kind = "piecewise"
points = [[0.0, 0.0], [0.002, 0.5], [0.004, 0.1]]
[[boundary.fixed]]
set = "hyoid"
[[boundary.fixed]]
set = "mylohyoid_line"
components = "z"
[[boundary.prescribed]]
set = "mandible"
axis = [0.0, 1.0, 0.0]
angle_deg = 2.0
translation_m = [0.0, 0.0, -0.001]
duration_s = 0.003
[solver]
duration_s = 0.004
gravity_m_s2 = [0.0, 0.0, -9.81]
[solver.time_step]
safety = 0.9
check_interval = 25
[contact]
friction_coefficient = 0.2
[output]
frame_interval_s = 0.002
"#;

/// Mutated scenarios that parse are run (kept short: at most 4 ms, frames
/// at most every 2 ms, a time step safety of at least 0.3): a run may stop
/// with an error (an element inverts under a 100-degree jaw rotation), never
/// with a panic.
#[test]
fn mutated_scenarios_run_without_panics() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        "{RICH_SCENARIO}dir = \"{}\"\n",
        dir.path().join("run").display()
    );
    let base = root().join("examples");
    let run = |t: &str| {
        if let Ok(mut s) = glossa::scenario::Scenario::from_str(t, "s.toml", &base, "s") {
            s.duration_s = s.duration_s.min(0.004);
            s.output.frame_interval_s = s.output.frame_interval_s.max(0.002);
            s.config.time_step.safety = s.config.time_step.safety.max(0.3);
            s.config.time_step.fixed_dt_s = None;
            let _ =
                glossa::run::simulate::run_scenario(&s, &glossa::run::Backend::Cpu, &mut |_| {});
        }
    };
    // The unmutated scenario runs to its end.
    let s = glossa::scenario::Scenario::from_str(&text, "s.toml", &base, "s").unwrap();
    glossa::run::simulate::run_scenario(&s, &glossa::run::Backend::Cpu, &mut |_| {}).unwrap();
    no_panic("scenario run", 30, MUTATIONS / 5, &text, &run);
}
