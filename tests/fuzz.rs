//! The parsers under mutated input (property tests, bounded in cases and
//! time): valid files of every kind glossa reads (scenario, tracking and
//! experiment TOML, calibration CSV, Abaqus .inp, .vtu frames, .pvd
//! collections, Wavefront .obj) are cut, spliced with stray bytes, have
//! lines dropped or repeated and numbers replaced by extreme ones. Every
//! parser must answer each with a value or an error, never a panic, and
//! within [`CASE_BOUND`] per case (a parser that loops or crawls on some
//! input fails the case, it does not hang the suite); an error names the
//! file it read.

use glossa::calibrate::experiment::{parse_csv, Experiment, Kind};
use glossa::mesh::abaqus::{parse_inp, write_inp};
use glossa::mesh::obstacle::Obstacle;
use glossa::mesh::{block, vtu};
use glossa::scenario::Scenario;
use glossa::track::file::Tracking;
use proptest::prelude::*;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;
use std::time::{Duration, Instant};

/// The most one case may take, every parse of it together. Of the 3,584
/// cases the slowest took 0.15 s (a scenario, whose coarse tongue is
/// generated), the median 0.2 ms, in a test build on a 2-core machine
/// shared with other builds (2026-12-17); the bound leaves room for a
/// slower or busier machine and fails only a parser that runs away.
const CASE_BOUND: Duration = Duration::from_secs(10);

/// One edit of a text.
#[derive(Clone, Debug)]
enum Mutation {
    /// Keep the first share (per mille) of the text.
    Truncate(u16),
    /// Insert a stray string at a position (per mille).
    Insert(u16, String),
    /// Remove the line at a position (per mille of the lines).
    DropLine(u16),
    /// Repeat the line at a position.
    RepeatLine(u16),
    /// Replace the n-th number-like token with an extreme value.
    Number(u16, &'static str),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let stray = prop_oneof![
        Just("\0".to_string()),
        Just("\"".to_string()),
        Just("[[".to_string()),
        Just("<".to_string()),
        Just("</VTKFile>".to_string()),
        Just(",".to_string()),
        Just("\n".to_string()),
        Just("=".to_string()),
        Just("é".to_string()),
        "[ -~]{1,12}",
    ];
    let extreme = prop_oneof![
        Just("nan"),
        Just("inf"),
        Just("-inf"),
        Just("1e308"),
        Just("-1e308"),
        Just("1e-320"),
        Just("0"),
        Just("-0"),
        Just("99999999999999999999"),
        Just("-1"),
    ];
    prop_oneof![
        (0u16..1000).prop_map(Mutation::Truncate),
        (0u16..1000, stray).prop_map(|(p, s)| Mutation::Insert(p, s)),
        (0u16..1000).prop_map(Mutation::DropLine),
        (0u16..1000).prop_map(Mutation::RepeatLine),
        (0u16..1000, extreme).prop_map(|(k, v)| Mutation::Number(k, v)),
    ]
}

/// The byte offset `per_mille` of the way through `text`, on a char boundary.
fn at(text: &str, per_mille: u16) -> usize {
    let mut i = text.len() * per_mille as usize / 1000;
    while !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

fn apply(text: &str, m: &Mutation) -> String {
    match m {
        Mutation::Truncate(p) => text[..at(text, *p)].to_string(),
        Mutation::Insert(p, s) => {
            let i = at(text, *p);
            format!("{}{s}{}", &text[..i], &text[i..])
        }
        Mutation::DropLine(p) | Mutation::RepeatLine(p) => {
            let mut lines: Vec<&str> = text.lines().collect();
            if lines.is_empty() {
                return text.to_string();
            }
            let k = (lines.len() - 1) * *p as usize / 1000;
            if matches!(m, Mutation::DropLine(_)) {
                lines.remove(k);
            } else {
                lines.insert(k, lines[k]);
            }
            lines.join("\n")
        }
        Mutation::Number(n, v) => {
            let bytes = text.as_bytes();
            let starts: Vec<usize> = (0..bytes.len())
                .filter(|&i| {
                    bytes[i].is_ascii_digit() && (i == 0 || !bytes[i - 1].is_ascii_alphanumeric())
                })
                .collect();
            if starts.is_empty() {
                return text.to_string();
            }
            let s = starts[(starts.len() - 1) * *n as usize / 1000];
            let mut e = s;
            while e < bytes.len() && (bytes[e].is_ascii_digit() || b".eE-+".contains(&bytes[e])) {
                e += 1;
            }
            format!("{}{v}{}", &text[..s], &text[e..])
        }
    }
}

/// One case's clock: its parses must all answer before `deadline`.
struct Case {
    deadline: Instant,
    bound: Duration,
}

impl Case {
    /// A case starting now that may take `bound`.
    fn within(bound: Duration) -> Case {
        Case {
            deadline: Instant::now() + bound,
            bound,
        }
    }

    /// A case of the property tests: [`CASE_BOUND`].
    fn start() -> Case {
        Case::within(CASE_BOUND)
    }

    /// Runs `parse` on the mutated text, on a thread of its own: a panic
    /// fails the property, so does no answer by the case's deadline (the
    /// thread is left behind: a runaway parser cannot be stopped, only
    /// reported); an error must name `file`.
    fn holds<T, E: std::fmt::Display>(
        &self,
        file: &str,
        parse: impl FnOnce() -> Result<T, E> + Send + 'static,
    ) -> Result<(), TestCaseError> {
        let (answer, answered) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let outcome = catch_unwind(AssertUnwindSafe(parse))
                .map(|result| result.map(|_| ()).map_err(|e| e.to_string()));
            // The receiver is gone only when the case gave up waiting.
            let _ = answer.send(outcome);
        });
        let left = self.deadline.saturating_duration_since(Instant::now());
        match answered.recv_timeout(left) {
            Err(_) => Err(TestCaseError::fail(format!(
                "{file}: the case took more than {:?}",
                self.bound
            ))),
            Ok(Err(_)) => Err(TestCaseError::fail(format!("{file}: the parser panicked"))),
            Ok(Ok(Ok(()))) => Ok(()),
            Ok(Ok(Err(message))) => {
                prop_assert!(
                    message.contains(file),
                    "the error does not name {file}: {message}"
                );
                Ok(())
            }
        }
    }
}

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: 512,
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

const SCENARIO: &str = r#"
[mesh]
builtin = "coarse"

[[activation]]
muscle = "GGP"
kind = "ramp"
level = 0.1
rise_s = 0.05

[solver]
duration_s = 0.05
gravity_m_s2 = [-9.81, 0.0, 0.0]

[solver.time_step]
safety = 0.9

[contact]
friction_coefficient = 0.2

[output]
dir = "out/fuzz"
frame_interval_s = 0.01
"#;

const TRACKING: &str = r#"
[mesh]
builtin = "coarse"

[recording]
file = "rec.csv"
noise_mm = 0.3

[[sensor]]
name = "TT"
[[sensor]]
name = "JAW"
role = "jaw"

[tracking]
window_s = 0.02
muscles = ["GGP", "STY"]

[effects]
candidates = ["jaw"]
"#;

const EXPERIMENT: &str = r#"
name = "fuzz"

[[dataset]]
name = "a"
kind = "uniaxial"
file = "a.csv"

[model]
material = "yeoh"
fit = ["c10", "c20"]

[model.start]
c10 = 300.0
c20 = 100.0

[model.bounds]
c10 = [1.0, 1.0e5]
c20 = [0.0, 1.0e5]
"#;

const CSV: &str = "time_s,stretch,cauchy_stress_pa\n0.0,1.0,0.0\n1.0,0.95,-80.5\n2.0,0.9,-190.25\n3.0,0.85,-340.0\n";

const OBJ: &str =
    "# thickness_m 0.002\no plate\nv 0 0 0\nv 0.01 0 0\nv 0.01 0.01 0\nv 0 0.01 0\nf 1 2 3 4\n";

proptest! {
    #![proptest_config(config())]

    #[test]
    fn scenario_toml(m in mutation()) {
        let case = Case::start();
        let text = apply(SCENARIO, &m);
        case.holds("fuzz.toml", move || Scenario::from_str(&text, "fuzz.toml", Path::new("."), "fuzz"))?;
    }

    #[test]
    fn tracking_toml(m in mutation()) {
        let case = Case::start();
        let text = apply(TRACKING, &m);
        case.holds("track.toml", move || Tracking::from_str(&text, "track.toml", Path::new(".")))?;
    }

    #[test]
    fn experiment_toml(m in mutation()) {
        let case = Case::start();
        let text = apply(EXPERIMENT, &m);
        case.holds("exp.toml", move || Experiment::parse(&text, Path::new("exp.toml")))?;
    }

    #[test]
    fn calibration_csv(m in mutation()) {
        let case = Case::start();
        let text = apply(CSV, &m);
        case.holds("a.csv", move || parse_csv(&text, Path::new("a.csv"), Kind::Uniaxial))?;
    }

    #[test]
    fn abaqus_inp(m in mutation()) {
        let case = Case::start();
        let text = apply(&write_inp(&block([2, 2, 2], [0.02, 0.02, 0.02])), &m);
        case.holds("fuzz.inp", move || parse_inp(&text, "fuzz.inp"))?;
    }

    #[test]
    fn wavefront_obj(m in mutation()) {
        let case = Case::start();
        let text = apply(OBJ, &m);
        case.holds("plate.obj", move || Obstacle::from_obj(&text, "plate.obj", "plate", 0.002))?;
    }

    #[test]
    fn vtu_frame_and_pvd(m in mutation()) {
        let case = Case::start();
        let dir = tempfile::tempdir().unwrap();
        let good = dir.path().join("good.vtu");
        vtu::write_mesh(&block([2, 1, 1], [0.02, 0.01, 0.01]), &good).unwrap();
        let text = apply(&std::fs::read_to_string(&good).unwrap(), &m);
        let frame = dir.path().join("frame.vtu");
        std::fs::write(&frame, &text).unwrap();
        let f = frame.clone();
        case.holds("frame.vtu", move || vtu::read_frame(&f))?;
        case.holds("frame.vtu", move || vtu::read_mesh(&frame))?;
        let pvd = dir.path().join("result.pvd");
        vtu::write_pvd(&pvd, &[(0.0, "frame.vtu".into()), (0.01, "frame.vtu".into())]).unwrap();
        let text = apply(&std::fs::read_to_string(&pvd).unwrap(), &m);
        std::fs::write(&pvd, &text).unwrap();
        case.holds("result.pvd", move || vtu::read_pvd(&pvd))?;
    }
}

/// The bound fails a case: a parse that answers after the deadline fails
/// it (without waiting for the parse), and one before passes.
#[test]
fn a_case_past_its_bound_fails() {
    let slow = Case::within(Duration::from_millis(50));
    let started = Instant::now();
    let outcome = slow.holds("slow.toml", || {
        std::thread::sleep(Duration::from_secs(2));
        Ok::<(), String>(())
    });
    let message = format!("{:?}", outcome.expect_err("past its bound"));
    assert!(
        message.contains("slow.toml") && message.contains("more than"),
        "{message}"
    );
    assert!(
        started.elapsed() < Duration::from_secs(1),
        "it waited for the parse"
    );
    let quick = Case::within(Duration::from_secs(5));
    assert!(quick.holds("quick.toml", || Ok::<(), String>(())).is_ok());
    assert!(quick
        .holds("quick.toml", || Err::<(), String>(
            "quick.toml:1: bad".into()
        ))
        .is_ok());
    assert!(quick
        .holds("quick.toml", || Err::<(), String>("bad".into()))
        .is_err());
}
