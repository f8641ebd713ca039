//! `glossa track`: tracking recordings made by glossa itself (an
//! undeclared jaw found and added, the replay scenario's round trip; the
//! same recording without jaw motion adding nothing), and bad input
//! refused clearly.

use glossa::mesh::tongue::Resolution;
use glossa::track::file::Tracking;
use glossa::track::{prepare, report, select, synthetic, TrackError};
use std::path::Path;

/// The tracking file of a synthetic recording `rec.csv` beside it:
/// declared without jaw motion, on the coarse tongue, the three dorsal
/// targets and the two jaw sensors.
fn tracking_text(extra: &str) -> String {
    format!(
        r#"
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
reference_s = 0.04

{extra}
"#
    )
}

fn write_case(dir: &Path, csv: &str, extra: &str) -> Tracking {
    std::fs::write(dir.join("rec.csv"), csv).unwrap();
    let file = dir.join("track.toml");
    std::fs::write(&file, tracking_text(extra)).unwrap();
    Tracking::from_file(&file).unwrap()
}

/// The inverse of the selection tests: the three muscles that made the
/// recording and two that it must learn to leave at rest (GGA, HG). Fewer
/// free muscles than the eleven keep the leave-one-out folds (two sensors,
/// six coordinates) well posed and the test within CI's time.
const INVERSE: &str = "[tracking]\nmuscles = [\"GGP\", \"STY\", \"VERT\", \"GGA\", \"HG\"]\n";

#[test]
fn an_undeclared_jaw_is_found_added_and_replayed() {
    let rec = synthetic::record(&synthetic::Spec::standard(Resolution::Full, 10.0)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let tracking = write_case(dir.path(), &rec.csv, INVERSE);
    let prepared = prepare::prepare(&tracking).unwrap();
    for p in &prepared.placements {
        assert!(
            p.distance_mm < 2.0,
            "{} attached {} mm away",
            p.name,
            p.distance_mm
        );
    }
    let outcome = select::select(&tracking, &prepared, None, &|_, _, _| {}).unwrap();
    let story = outcome.story.join("\n");
    let declared = &outcome.declared.analysis;
    assert!(!declared.consistent_with_noise, "{story}");
    let first = &declared.structure[0];
    assert!(
        first.quantity.starts_with("JAW") && first.correlation.abs() >= 0.5,
        "the declared residual should follow the jaw: {:?}\n{story}",
        declared.structure
    );
    assert_eq!(
        outcome.selected.first().map(|e| e.name()),
        Some("jaw"),
        "{story}"
    );
    // The full tongue's recording on the coarse tongue: the jaw's share of
    // the error goes; what the coarse mesh cannot follow of the full one
    // stays (docs/tracking/method.md).
    let fin = &outcome.final_trial.errors;
    assert!(
        fin.rmse_mm < 0.5 * outcome.declared.errors.rmse_mm,
        "{story}"
    );
    // ... and the final error is within 1.5 times the noise's own, the
    // RMS of a 3-D distance of three independent 0.3 mm coordinates.
    let noise_mm = 0.3 * 3f64.sqrt();
    assert!(
        fin.rmse_mm <= 1.5 * noise_mm,
        "final {:.3} mm against 1.5 x {noise_mm:.3} mm of noise\n{story}",
        fin.rmse_mm
    );

    // The report, and the replay scenario run by the scenario reader.
    let out = dir.path().join("out");
    let deviation = report::write_all(&tracking, &prepared, &outcome, &out).unwrap();
    // The replay is a run from rest with the found curves, started with
    // the tracking's first step (`initial_dt_s`): it takes the tracking's
    // steps, so it follows the tracked paths to round-off.
    assert!(deviation < 1e-9, "the replay departs by {deviation} mm");
    for f in [
        "report.md",
        "report.json",
        "sensors.csv",
        "activations.csv",
        "replay.toml",
        "jaw.csv",
    ]
    .iter()
    .chain(report::PLOTS.iter())
    {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    for key in [
        "sensors",
        "registration",
        "declared",
        "residual",
        "candidates",
        "selected",
        "final",
        "improvement",
    ] {
        assert!(json.get(key).is_some(), "report.json lacks {key}");
    }
    assert_eq!(json["selected"][0], "jaw");
    assert!(json["declared"]["sensors"][0]["rmse_mm"].is_number());
    let scenario = glossa::scenario::Scenario::from_file(&out.join("replay.toml")).unwrap();
    let model = glossa::model::Model::new(&scenario.mesh, &scenario.config).unwrap();
    let tracked = &outcome.final_trial.tracked;
    let from_file = glossa::track::replay::positions_at(model, &tracked.model_times_s).unwrap();
    // ... and the same run as the report's replay, to round-off.
    let in_memory = glossa::track::replay::positions_at(
        glossa::track::replay::model(&tracking, &prepared, tracked).unwrap(),
        &tracked.model_times_s,
    )
    .unwrap();
    let mut worst = 0.0f64;
    for (a, b) in from_file.iter().zip(&in_memory) {
        for (p, q) in a.iter().zip(b) {
            worst = worst.max((0..3).map(|c| (p[c] - q[c]).abs()).fold(0.0, f64::max));
        }
    }
    assert_eq!(from_file.len(), tracked.model_times_s.len());
    assert!(
        worst < 1e-9,
        "glossa simulate replay.toml departs from the report's replay by {worst} m"
    );
}

/// The issue's control: the same recording made without jaw motion,
/// tracked the same way. No candidate is kept: the jaw the sensors show is
/// still, the hyoid's freedom does not predict the held-out sensors, and
/// `activation_dynamics`, which smooths the inverse's activations, predicts
/// them better (by 14 %) without fitting them better (5 %), which is what
/// a restriction of the controls does; the selection asks for both.
#[test]
fn a_recording_without_jaw_motion_adds_nothing() {
    let rec = synthetic::record(&synthetic::Spec::standard(Resolution::Full, 0.0)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let tracking = write_case(dir.path(), &rec.csv, INVERSE);
    let prepared = prepare::prepare(&tracking).unwrap();
    let outcome = select::select(&tracking, &prepared, None, &|_, _, _| {}).unwrap();
    let story = outcome.story.join("\n");
    assert!(outcome.held_out, "{story}");
    assert_eq!(
        outcome.tried.iter().filter(|t| t.round == 1).count(),
        5,
        "every candidate is tried: {story}"
    );
    assert!(
        outcome.selected.is_empty(),
        "kept {:?}\n{story}",
        outcome.selected
    );
}

/// The recording's target sensors written 8 mm behind the points that
/// moved (as a registration off by 8 mm would place them), no jaw motion,
/// only the `attachment` candidate: the candidate searches the offsets by
/// tracking, takes the one whose tracking fits best, and is kept only when
/// it lowers both the held-out and the in-sample errors by their margins;
/// the report's replay follows the final model's sensors where they sat.
///
/// What the test does not ask: that the search moves the sensors forward,
/// or that the candidate is kept. On this recording the placement is not
/// identifiable: the coarse tongue's inverse makes points a few
/// millimetres apart along the dorsum follow the full tongue's sensors
/// about as well, and the trackings' errors move by about 0.1 mm with the
/// last bit of the element pass. Measured 2026-12-25: the search keeps
/// +4 mm (0.82 to 0.68 mm in-sample); with every J^(-2/3) of the element
/// pass one unit in the last place off, it keeps -4 mm (0.71 to 0.62 mm);
/// with the sensors 14 mm back it finds -8 mm and keeps nothing (0.65 to
/// 0.63 mm); docs/tracking/method.md.
#[test]
fn the_attachment_candidate_searches_the_offsets_by_tracking() {
    let mut spec = synthetic::Spec::standard(Resolution::Full, 0.0);
    spec.sensor_shift_mm = [-8.0, 0.0, 0.0];
    let rec = synthetic::record(&spec).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let extra = format!("{INVERSE}\n[effects]\ncandidates = [\"attachment\"]\n");
    let tracking = write_case(dir.path(), &rec.csv, &extra);
    let prepared = prepare::prepare(&tracking).unwrap();
    let outcome = select::select(&tracking, &prepared, None, &|_, _, _| {}).unwrap();
    let story = outcome.story.join("\n");
    assert!(outcome.held_out, "{story}");
    assert_eq!(outcome.tried.len(), 1, "{story}");
    let tried = &outcome.tried[0];
    assert_eq!(tried.candidate.name(), "attachment", "{story}");
    let fit = tried.trial.placement.as_ref().expect("a placement");
    // The search: from the registration's points, on the grid's 2 mm
    // steps within 16 mm, each offset once, the strides down to a step.
    let declared = &outcome.declared;
    assert_eq!(fit.searched[0].offset_mm, 0.0, "{story}");
    assert_eq!(fit.searched[0].rmse_mm, declared.errors.rmse_mm, "{story}");
    assert!(fit.searched.len() >= 5, "{story}");
    for (i, t) in fit.searched.iter().enumerate() {
        assert!(
            t.offset_mm.abs() <= 16.0
                && t.offset_mm % 2.0 == 0.0
                && fit.searched[..i].iter().all(|u| u.offset_mm != t.offset_mm),
            "{story}"
        );
    }
    // It takes the best of what it tracked, and the sensors sit there.
    let best = fit
        .searched
        .iter()
        .filter(|t| t.reached_end)
        .min_by(|a, b| a.rmse_mm.total_cmp(&b.rmse_mm))
        .expect("a tracking reached the end");
    assert_eq!(fit.offset_mm[0], best.offset_mm, "{story}");
    assert_eq!(fit.after_mm, best.rmse_mm, "{story}");
    assert_eq!(fit.before_mm, declared.errors.rmse_mm, "{story}");
    assert_eq!(tried.trial.tracked.attachments, fit.attachments, "{story}");
    // Kept exactly when both errors fall by their tenth.
    let held = |t: &select::Trial| t.held_out.as_ref().expect("held out").rmse_mm;
    let demanded = held(&tried.trial) < 0.9 * held(declared)
        && tried.trial.errors.rmse_mm < 0.9 * declared.errors.rmse_mm;
    assert_eq!(tried.kept, demanded, "{story}");
    assert_eq!(outcome.selected.len(), usize::from(demanded), "{story}");
    // The report says where the final model's sensors sat, and its replay
    // follows them there.
    let out = dir.path().join("out");
    let deviation = report::write_all(&tracking, &prepared, &outcome, &out).unwrap();
    assert!(deviation < 1e-9, "the replay departs by {deviation} mm");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(
        json["final"]["placement"]["offset_mm"][0].is_number(),
        demanded,
        "{}",
        json["final"]
    );
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert_eq!(
        md.contains("The `attachment` effect moved")
            && md.contains("Each fold predicted its sensor at the offset fitted without it")
            && md.contains("| TT | ["),
        demanded,
        "{md}"
    );
}

// ------------------------------------------------------------ bad input

/// A short recording of the five sensors at rest, 0.1 s at 100 Hz, with
/// `edit` applied to its lines.
fn small_recording(edit: impl Fn(usize, String) -> String) -> String {
    let mut lines = vec!["t_s,TT_c1,TT_c2,TT_c3,TB_c1,TB_c2,TB_c3,TD_c1,TD_c2,TD_c3,JAW_c1,JAW_c2,JAW_c3,JAWL_c1,JAWL_c2,JAWL_c3".to_string()];
    for k in 0..11 {
        lines.push(format!(
            "{:.2},-16.0,0.0,-10.5,-31.0,0.0,-5.5,-46.0,0.0,-6.0,-1.5,0.0,-3.0,-16.0,12.0,-4.0",
            k as f64 * 0.01
        ));
    }
    lines
        .into_iter()
        .enumerate()
        .map(|(i, l)| edit(i, l))
        .collect::<Vec<_>>()
        .join("\n")
}

fn prepare_error(csv: &str, extra: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("rec.csv"), csv).unwrap();
    let file = dir.path().join("track.toml");
    std::fs::write(&file, tracking_text(extra)).unwrap();
    let result: Result<_, TrackError> =
        Tracking::from_file(&file).and_then(|t| prepare::prepare(&t).map(|_| ()));
    result.unwrap_err().to_string()
}

#[test]
fn a_clean_small_recording_is_accepted() {
    let dir = tempfile::tempdir().unwrap();
    let tracking = write_case(dir.path(), &small_recording(|_, l| l), "");
    let p = prepare::prepare(&tracking).unwrap();
    assert_eq!(p.recording.times_s.len(), 11);
    assert_eq!(p.targets.len(), 3);
}

#[test]
fn a_missing_sensor_column_is_named() {
    let csv = small_recording(|i, l| {
        if i == 0 {
            l.replace("TB_c2", "TB_cx")
        } else {
            l
        }
    });
    let e = prepare_error(&csv, "");
    assert!(
        e.contains("rec.csv:1") && e.contains("no column 'TB_c2'"),
        "{e}"
    );
}

#[test]
fn short_gaps_are_filled_and_said_long_ones_refused() {
    // One NaN sample: filled.
    let csv = small_recording(|i, l| {
        if i == 5 {
            l.replacen("-16.0", "NaN", 1)
        } else {
            l
        }
    });
    let dir = tempfile::tempdir().unwrap();
    let tracking = write_case(dir.path(), &csv, "");
    let p = prepare::prepare(&tracking).unwrap();
    assert_eq!(p.filled.len(), 1);
    assert_eq!(p.filled[0].sensor, "TT");
    // Eight missing samples: refused, with the lines.
    let csv = small_recording(|i, l| {
        if (2..10).contains(&i) {
            l.replacen("-31.0", "", 1)
        } else {
            l
        }
    });
    let e = prepare_error(&csv, "");
    assert!(
        e.contains("rec.csv:3") && e.contains("sensor TB") && e.contains("max_gap_s"),
        "{e}"
    );
}

#[test]
fn a_time_column_that_does_not_increase_is_refused() {
    let csv = small_recording(|i, l| {
        if i == 4 {
            l.replacen("0.03", "0.01", 1)
        } else {
            l
        }
    });
    let e = prepare_error(&csv, "");
    assert!(
        e.contains("rec.csv:5") && e.contains("does not increase"),
        "{e}"
    );
}

#[test]
fn a_sensor_far_from_the_surface_is_refused() {
    // TB 4 cm above its place after registration.
    let csv = small_recording(|i, l| {
        if i > 0 {
            l.replacen("-5.5", "34.5", 1)
        } else {
            l
        }
    });
    let e = prepare_error(&csv, "");
    assert!(
        e.contains("sensor TB") && e.contains("mm from the model's upper surface"),
        "{e}"
    );
}

#[test]
fn an_unknown_muscle_is_refused_with_its_line() {
    let e = prepare_error(
        &small_recording(|_, l| l),
        "[tracking]\nmuscles = [\"GGP\", \"XYZ\"]\n",
    );
    assert!(
        e.contains("track.toml:") && e.contains("unknown muscle 'XYZ'"),
        "{e}"
    );
    let e = prepare_error(&small_recording(|_, l| l), "[tracking]\nwindow_s = -1.0\n");
    assert!(e.contains("tracking.window_s"), "{e}");
    let e = prepare_error(
        &small_recording(|_, l| l),
        "[effects]\ncandidates = [\"lips\"]\n",
    );
    assert!(e.contains("unknown effect 'lips'"), "{e}");
    // The attachment is fitted, never declared; its grid has a size.
    let e = prepare_error(
        &small_recording(|_, l| l),
        "[effects]\ndeclared = [\"attachment\"]\n",
    );
    assert!(
        e.contains("effects.declared")
            && e.contains("only be a candidate")
            && e.contains("attach_m"),
        "{e}"
    );
    let e = prepare_error(
        &small_recording(|_, l| l),
        "[effects]\nattachment_reach_mm = 50.0\nattachment_step_mm = 0.1\n",
    );
    assert!(
        e.contains("effects.attachment_step_mm") && e.contains("at most 501"),
        "{e}"
    );
}

// ------------------------------------------------------------ strain guard

/// The largest element strain of the declared model's tracking (no jaw) of
/// a recording whose jaw opens by `opening_mm`, with the guard's `extra`
/// settings.
fn largest_strain_tracking(opening_mm: f64, extra: &str) -> (f64, usize, Option<String>) {
    let rec =
        synthetic::record(&synthetic::Spec::standard(Resolution::Coarse, opening_mm)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let settings = format!("{INVERSE}{extra}\n[effects]\ncandidates = []\nheld_out = false\n");
    let tracking = write_case(dir.path(), &rec.csv, &settings);
    let prepared = prepare::prepare(&tracking).unwrap();
    let outcome = select::select(&tracking, &prepared, None, &|_, _, _| {}).unwrap();
    let t = &outcome.declared.tracked;
    (t.largest_strain, t.guarded_windows, t.stopped.clone())
}

/// A recording out of the muscles' reach: the jaw opens by 20 mm and the
/// model holds it still, so the inverse chases the jaw's share with the
/// muscles. Unguarded the tracking strains an element to more than twice
/// a limit of 0.5; guarded, every committed window keeps within the
/// limit and the step back's margin (src/track/inverse.rs), to the end.
#[test]
fn the_strain_guard_keeps_a_tracking_out_of_reach_within_its_limit() {
    let (unguarded, _, stopped) =
        largest_strain_tracking(20.0, "strain_limit = 0.5\nstrain_weight_mm = 0.0");
    assert!(stopped.is_none(), "{stopped:?}");
    assert!(
        unguarded > 1.0,
        "unguarded, the largest strain is only {unguarded}"
    );
    let (guarded, windows, stopped) = largest_strain_tracking(20.0, "strain_limit = 0.5");
    assert!(stopped.is_none(), "{stopped:?}");
    assert!(windows > 0, "the guard never entered");
    assert!(
        guarded <= 0.5 * 1.1,
        "guarded, the largest strain is {guarded} against the limit 0.5"
    );
}

// ------------------------------------------------------------ report

/// A report whose declared trial stopped early and whose final one went
/// on: each table follows each trial to its own end (the declared
/// model's columns blank past its stop), not both to the shorter.
#[test]
fn each_trial_is_reported_to_where_it_stopped() {
    let dir = tempfile::tempdir().unwrap();
    let settings = format!("{INVERSE}\n[effects]\ncandidates = []\nheld_out = false\n");
    let tracking = write_case(dir.path(), &small_recording(|_, l| l), &settings);
    let prepared = prepare::prepare(&tracking).unwrap();
    let mut outcome = select::select(&tracking, &prepared, None, &|_, _, _| {}).unwrap();
    let n = prepared.recording.times_s.len();
    assert!(outcome.final_trial.tracked.stopped.is_none());
    assert_eq!(outcome.final_trial.tracked.model_mm[0].len(), n);
    // The declared trial as one that stopped after its fourth sample.
    let stop = 4;
    let d = &mut outcome.declared.tracked;
    d.stopped = Some("an element inverted".into());
    d.model_times_s.truncate(stop);
    d.values.truncate(stop);
    d.activations.truncate(stop);
    d.model_mm.iter_mut().for_each(|t| t.truncate(stop));
    d.target_mm.iter_mut().for_each(|t| t.truncate(stop));

    let out = dir.path().join("out");
    report::write_all(&tracking, &prepared, &outcome, &out).unwrap();
    let sensors = std::fs::read_to_string(out.join("sensors.csv")).unwrap();
    let rows: Vec<Vec<&str>> = sensors
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), n, "{sensors}");
    let header: Vec<&str> = sensors.lines().next().unwrap().split(',').collect();
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (declared, fin, target) = (
        column("TT_declared_x_mm"),
        column("TT_final_x_mm"),
        column("TT_target_x_mm"),
    );
    for (k, row) in rows.iter().enumerate() {
        assert_eq!(row.len(), header.len(), "row {k}: {row:?}");
        assert_eq!(row[declared].is_empty(), k >= stop, "row {k}: {row:?}");
        assert!(
            !row[fin].is_empty() && !row[target].is_empty(),
            "row {k}: {row:?}"
        );
    }
    let activations = std::fs::read_to_string(out.join("activations.csv")).unwrap();
    assert_eq!(activations.lines().count(), n + 1, "{activations}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(json["recording"]["samples"], n);
}

/// The replay of a tracking whose windows stepped back (a recording out of
/// the muscles' reach, the elements guarded) follows the tracked sensor
/// paths to round-off, as the plain tracking's does.
#[test]
fn the_replay_follows_a_tracking_that_stepped_back() {
    let rec = synthetic::record(&synthetic::Spec::standard(Resolution::Coarse, 20.0)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let settings =
        format!("{INVERSE}strain_limit = 0.5\n[effects]\ncandidates = []\nheld_out = false\n");
    let tracking = write_case(dir.path(), &rec.csv, &settings);
    let prepared = prepare::prepare(&tracking).unwrap();
    let outcome = select::select(&tracking, &prepared, None, &|_, _, _| {}).unwrap();
    let t = &outcome.final_trial.tracked;
    assert!(t.stopped.is_none(), "{:?}", t.stopped);
    assert!(t.commit_fallbacks > 0, "no window stepped back");
    let deviation =
        report::write_all(&tracking, &prepared, &outcome, &dir.path().join("out")).unwrap();
    assert!(
        deviation < 1e-9,
        "the replay departs by {deviation} mm ({} windows stepped back)",
        t.commit_fallbacks
    );
}

/// The small recording with its jaw sensors raised by up to 4 mm, most at
/// sample 6 (the jaw closes, then opens again).
fn closing_jaw_recording() -> String {
    small_recording(|i, l| {
        if i == 0 {
            return l;
        }
        let k = i as f64 - 1.0;
        let dz = 4.0 * (1.0 - (k - 6.0).abs() / 6.0);
        l.replace(
            "-1.5,0.0,-3.0,-16.0,12.0,-4.0",
            &format!("-1.5,0.0,{:.3},-16.0,12.0,{:.3}", -3.0 + dz, -4.0 + dz),
        )
    })
}

/// `[jaw] rest = "closest"`: the model's rest mandible is the jaw's most
/// closed sample, so the poses are referred to it (the identity there, an
/// opening at the first sample) and the path opens the mandible from rest
/// to the first sample's pose during the first half of the settling. The
/// default refers them to the first sample. A bad value, and the rest
/// without a settling to open in, are refused by key and line.
#[test]
fn the_jaw_rest_at_its_most_closed_sample_opens_the_mandible_before_the_first() {
    let dir = tempfile::tempdir().unwrap();
    let csv = closing_jaw_recording();
    // A pose applied to a point (x, z) of the recording, about the default hinge.
    let apply = |p: &glossa::track::jaw::JawPose, x: [f64; 2]| {
        let (a, b) = (x[0] + 85.0, x[1] - 25.0);
        let (s, c) = p.theta_rad.sin_cos();
        [
            c * a + s * b - 85.0 + p.dx_mm,
            -s * a + c * b + 25.0 + p.dz_mm,
        ]
    };
    let incisor = [-1.5, -3.0];

    let first = write_case(dir.path(), &csv, "[effects]\ncandidates = [\"jaw\"]\n");
    let p = prepare::prepare(&first).unwrap();
    let from_first = p.jaw_poses.clone().unwrap();
    assert_eq!(from_first[0], Default::default());
    let closed = apply(&from_first[6], incisor);
    assert!(closed[1] > incisor[1] + 2.0, "{from_first:?}");
    let path = p.jaw_path.as_ref().unwrap();
    assert_eq!(path.times_s[0], 0.0);
    assert_eq!(path.rotation_rad[0], [0.0; 3]);

    let closest = write_case(
        dir.path(),
        &csv,
        "[effects]\ncandidates = [\"jaw\"]\n[jaw]\nrest = \"closest\"\n[tracking]\nsettle_s = 0.1\n",
    );
    let p = prepare::prepare(&closest).unwrap();
    let poses = p.jaw_poses.as_ref().unwrap();
    assert!(
        poses[6].theta_rad.abs() < 1e-12 && poses[6].dz_mm.abs() < 1e-12,
        "{poses:?}"
    );
    // From the rest (the closed sample's incisor), the first sample's pose
    // brings the incisor down to where it was measured, and no pose takes
    // it above rest.
    let at_first = apply(&poses[0], closed);
    assert!((at_first[1] - incisor[1]).abs() < 1e-9, "{at_first:?}");
    for q in poses {
        assert!(apply(q, closed)[1] <= closed[1] + 1e-9, "past rest: {q:?}");
    }
    let path = p.jaw_path.as_ref().unwrap();
    let at = |t: f64| path.at(t);
    assert_eq!(at(0.0).translation_m, [0.0; 3]);
    let open = at(0.05);
    let first_sample = at(0.1);
    assert_eq!(open.translation_m, first_sample.translation_m);
    assert!((first_sample.translation_m[2] - 1e-3 * poses[0].dz_mm).abs() < 1e-15);
    let halfway = at(0.025);
    assert!(
        (halfway.translation_m[2] - 0.5 * first_sample.translation_m[2]).abs()
            < 0.02 * first_sample.translation_m[2].abs(),
        "{halfway:?} {first_sample:?}"
    );

    let e = prepare_error(
        &csv,
        "[effects]\ncandidates = [\"jaw\"]\n[jaw]\nrest = \"open\"\n",
    );
    assert!(e.contains("jaw.rest") && e.contains("track.toml:"), "{e}");
    let e = prepare_error(
        &csv,
        "[effects]\ncandidates = [\"jaw\"]\n[jaw]\nrest = \"closest\"\n",
    );
    assert!(e.contains("jaw.rest") && e.contains("settle_s"), "{e}");
    // Without the jaw effect the rest needs no settling.
    let unused = write_case(
        dir.path(),
        &csv,
        "[effects]\ncandidates = [\"hyoid\"]\n[jaw]\nrest = \"closest\"\n",
    );
    let p = prepare::prepare(&unused).unwrap();
    assert_eq!(p.jaw_rest.unwrap().sample, 6);
}
