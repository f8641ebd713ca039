//! The chapter's directions of motion (section 3.4) on the coarse default
//! tongue, and the volume change of a single-muscle activation.
//!
//! Each muscle runs once at a = 0.1 (the chapter's level) with the default
//! model settings and the default tongue's boundary conditions: the node
//! sets of [`tongue::FIXED_SETS`] held fixed (hyoid seat, mental spine,
//! mylohyoid lines), its obstacles in contact, its styloid anchors. The runs
//! last 0.2 s rather than the chapter's 0.5 s: with the chapter's damping
//! (alpha = 20 /s) the coarse tongue has nearly settled by then: every
//! landmark is within 0.4 mm of where it is at 0.5 s except the tips of SL
//! (1.0 mm) and HG (0.5 mm), the outline within 0.6 mm (SL's front), and no
//! displacement larger than 0.1 mm changes sign (`glossa sweep
//! examples/directions.toml`, with `duration_s` 0.2 and 0.5; measured
//! 2026-12-14 with the sublingual set), while a run costs 2.5 times fewer
//! steps. The eleven runs share one pass over the muscles (rayon: the CPU
//! passes of a 780-element mesh run on one thread, so two runs fill two
//! cores).

use glossa::backend::cpu::passes::element_outputs::ElementOutput;
use glossa::backend::cpu::Simulation;
use glossa::mesh::outline::SagittalOutline;
use glossa::mesh::tongue::{self, Landmarks, Resolution, TongueModel};
use glossa::model::{Model, ModelConfig};
use glossa::muscle_names::MuscleName;
use glossa::terms::activation::ActivationCurve;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::sync::OnceLock;

/// Duration of each run, s.
const DURATION_S: f64 = 0.2;
/// Activation level (the chapter's).
const LEVEL: f64 = 0.1;
/// Smallest displacement that counts as a motion, m.
const CLEAR_M: f64 = 0.5e-3;

/// The nine muscles whose directions section 3.4 gives, and the two of the
/// mouth floor, which it does not describe but which must run as well.
const MUSCLES: [&str; 11] = [
    "GGP", "GGM", "GGA", "SL", "IL", "STY", "HG", "TRANS", "VERT", "GH", "MH",
];

/// What one run leaves: landmark displacements (m), the change of the
/// width (left minus right side, m) and the largest relative volume change
/// seen during the run.
#[derive(Clone, Debug)]
struct Run {
    tip: [f64; 3],
    blade: [f64; 3],
    dorsum: [f64; 3],
    root: [f64; 3],
    width: f64,
    max_volume_change: f64,
    /// Correlation of the final von Mises stress's element-to-neighbours
    /// deviation with the checkerboard parity (see [`checkerboard`]).
    checkerboard: f64,
    /// The same for the Jacobian J (the pressure kappa ln J / J).
    pressure_checkerboard: f64,
    /// The hourglass springs' share of the strain energy at the end.
    hourglass_share: f64,
    /// Change of the mid-sagittal upper outline's height over each station
    /// of `glossa::output::outline_stations` (dorsum, palatal, blade,
    /// front) that the section still reaches, m.
    outline: BTreeMap<String, f64>,
}

fn tongue() -> &'static (TongueModel, Landmarks) {
    static T: OnceLock<(TongueModel, Landmarks)> = OnceLock::new();
    T.get_or_init(|| {
        let t = tongue::generate(Resolution::Coarse);
        let l = tongue::landmarks(&t.mesh);
        (t, l)
    })
}

/// The default tongue's boundary conditions and the default settings.
fn simulation(muscle: &str) -> Simulation {
    let (t, _) = tongue();
    let config = ModelConfig {
        fixed_sets: tongue::FIXED_SETS
            .iter()
            .map(|s| (s.to_string(), 7))
            .collect(),
        obstacles: t.obstacles.clone(),
        activations: vec![(
            MuscleName::parse(muscle).unwrap(),
            ActivationCurve::Constant {
                level: LEVEL,
                start_s: 0.0,
            },
        )],
        ..Default::default()
    };
    let mut model = Model::new(&t.mesh, &config).unwrap();
    model.set_anchors(&t.mesh, &t.anchors).unwrap();
    Simulation::new(model).unwrap()
}

fn run(muscle: &str) -> Run {
    let (t, l) = tongue();
    let mut sim = simulation(muscle);
    let v0: f64 = sim.model.volumes.iter().sum();
    let mut out: Vec<ElementOutput> = Vec::new();
    let mut max_dv: f64 = 0.0;
    for k in 1..=4 {
        sim.advance_to(DURATION_S * k as f64 / 4.0).unwrap();
        sim.element_outputs(&mut out);
        let v: f64 = out.iter().map(|o| o.current_volume).sum();
        max_dv = max_dv.max((v / v0 - 1.0).abs());
    }
    let checkerboard_of =
        |f: fn(&ElementOutput) -> f64| checkerboard(&out.iter().map(f).collect::<Vec<_>>());
    let (checkerboard, pressure_checkerboard) = (
        checkerboard_of(|o| o.von_mises_stress),
        checkerboard_of(|o| o.jacobian),
    );
    let hourglass_share = glossa::output::total_hourglass_share(&out).unwrap();
    let x = sim.positions();
    let now = SagittalOutline::of_mesh(&t.mesh, &x, 0.0);
    let outline = glossa::output::outline_stations(&t.mesh)
        .into_iter()
        .filter_map(|(name, at, rest)| Some((name, now.upper(at)? - rest)))
        .collect();
    let d = |i: usize| [0, 1, 2].map(|k| x[i][k] - t.mesh.nodes[i][k]);
    let w0 = t.mesh.nodes[l.left_side][1] - t.mesh.nodes[l.right_side][1];
    let w1 = x[l.left_side][1] - x[l.right_side][1];
    Run {
        tip: d(l.tip),
        blade: d(l.blade),
        dorsum: d(l.dorsum),
        root: d(l.root),
        width: w1 - w0,
        max_volume_change: max_dv,
        checkerboard,
        pressure_checkerboard,
        hourglass_share,
        outline,
    }
}

/// How much an element field on the structured coarse grid (13 x 10 x 6,
/// element (i, j, k) at i + 13 (j + 10 k)) looks like a checkerboard: the
/// correlation of each interior element's deviation from the mean of its
/// six neighbours with the parity (-1)^(i + j + k), over the right half
/// (j < 5: the field is mirror-symmetric and the parity is not, so the
/// whole grid would cancel). 1 for a pure checkerboard; the one-point
/// element's spurious modes would show as a clear non-zero value.
fn checkerboard(field: &[f64]) -> f64 {
    let [ni, nj, nk] = Resolution::Coarse.grid();
    let at = |i: usize, j: usize, k: usize| field[i + ni * (j + nj * k)];
    let (mut dp, mut dd, mut pp) = (0.0, 0.0, 0.0);
    for k in 1..nk - 1 {
        for j in 1..nj / 2 {
            for i in 1..ni - 1 {
                let mean = (at(i - 1, j, k)
                    + at(i + 1, j, k)
                    + at(i, j - 1, k)
                    + at(i, j + 1, k)
                    + at(i, j, k - 1)
                    + at(i, j, k + 1))
                    / 6.0;
                let dev = at(i, j, k) - mean;
                let parity = if (i + j + k) % 2 == 0 { 1.0 } else { -1.0 };
                dp += dev * parity;
                dd += dev * dev;
                pp += 1.0;
            }
        }
    }
    dp / (dd * pp).sqrt()
}

fn runs() -> &'static BTreeMap<&'static str, Run> {
    static R: OnceLock<BTreeMap<&'static str, Run>> = OnceLock::new();
    R.get_or_init(|| {
        let t0 = std::time::Instant::now();
        let r: BTreeMap<_, _> = MUSCLES.par_iter().map(|&m| (m, run(m))).collect();
        let mm = |v: [f64; 3]| v.map(|c| (c * 1e4).round() / 10.0);
        for (m, r) in &r {
            println!(
                "{m:6} tip {:?} blade {:?} dorsum {:?} root {:?} width {:+.1} mm, |dV| <= {:.3} %, checkerboard {:+.3} (J {:+.3}), hourglass {:.1} %",
                mm(r.tip),
                mm(r.blade),
                mm(r.dorsum),
                mm(r.root),
                r.width * 1e3,
                r.max_volume_change * 100.0,
                r.checkerboard,
                r.pressure_checkerboard,
                r.hourglass_share * 100.0
            );
            let o: Vec<String> = r
                .outline
                .iter()
                .map(|(k, v)| format!("{k} {:+.1}", v * 1e3))
                .collect();
            println!("{m:6} outline (mm): {}", o.join(", "));
        }
        println!(
            "{} runs of {DURATION_S} s in {:.1} s",
            r.len(),
            t0.elapsed().as_secs_f64()
        );
        r
    })
}

fn get(m: &str) -> &'static Run {
    &runs()[m]
}

/// The outline's change over a station, m (NaN, which no comparison
/// passes, where the section no longer reaches it).
fn station(r: &Run, name: &str) -> f64 {
    r.outline.get(name).copied().unwrap_or(f64::NAN)
}

fn more(v: f64, than: f64, what: &str) {
    assert!(
        v > than,
        "{what}: {:.2} mm (want > {:.2} mm)",
        v * 1e3,
        than * 1e3
    );
}

#[test]
fn ggp_moves_the_body_forward_and_raises_its_anterior_part() {
    let r = get("GGP");
    // The root toward the mental spine, the body forward.
    more(r.root[0], 5.0 * CLEAR_M, "GGP root forward");
    more(r.dorsum[0], 5.0 * CLEAR_M, "GGP dorsum forward");
    // The top of the dorsum (x = -2.2 cm) rises.
    more(r.dorsum[2], CLEAR_M, "GGP dorsum up");
    // "An elevation in its anterior part", as the chapter's pictures show
    // it: the outline stands higher over the palatal region and over the
    // blade. The material points of the blade and the tip go down, and so
    // does the outline over the front station (half way from the blade to
    // the tip); neither is asserted: see the known limits in
    // src/mesh/tongue.rs and the README.
    more(
        station(r, "palatal"),
        CLEAR_M,
        "GGP outline up over the palatal region",
    );
    more(
        station(r, "blade"),
        CLEAR_M,
        "GGP outline up over the blade",
    );
}

/// GH and MH, which section 3.4 does not describe, run their 0.2 s without
/// an inverted element (MH used to invert one at 0.164 s, pushed by a
/// spurious contact past the open back edge of the anterior floor; see
/// `glossa::mesh::obstacle`) and move the tongue.
#[test]
fn the_mouth_floor_muscles_run_and_move_the_tongue() {
    for m in ["GH", "MH"] {
        let r = get(m);
        let moved = [r.tip, r.blade, r.dorsum, r.root]
            .iter()
            .flat_map(|v| v.iter())
            .fold(0.0f64, |a, c| a.max(c.abs()));
        more(moved, CLEAR_M, &format!("{m} moves a landmark"));
    }
}

#[test]
fn ggm_lowers_the_mid_dorsum() {
    let r = get("GGM");
    more(-r.dorsum[2], CLEAR_M, "GGM dorsum down");
}

#[test]
fn gga_lowers_the_blade() {
    let r = get("GGA");
    more(-r.blade[2], CLEAR_M, "GGA blade down");
    more(
        -station(r, "blade"),
        CLEAR_M,
        "GGA outline down over the blade",
    );
}

#[test]
fn sl_raises_the_tip() {
    let r = get("SL");
    more(r.tip[2], CLEAR_M, "SL tip up");
}

#[test]
fn il_lowers_and_retracts_the_tip() {
    let r = get("IL");
    more(-r.tip[2], CLEAR_M, "IL tip down");
    more(-r.tip[0], CLEAR_M, "IL tip back");
}

#[test]
fn sty_raises_the_dorsum_and_pulls_it_back() {
    let r = get("STY");
    more(r.dorsum[2], CLEAR_M, "STY dorsum up");
    more(
        station(r, "dorsum"),
        CLEAR_M,
        "STY outline up over the dorsum",
    );
    more(-r.dorsum[0], CLEAR_M, "STY dorsum back");
}

#[test]
fn hg_pulls_back_and_down() {
    let r = get("HG");
    more(-r.dorsum[0], CLEAR_M, "HG dorsum back");
    more(-r.dorsum[2], CLEAR_M, "HG dorsum down");
    more(-r.root[2], CLEAR_M, "HG root down");
}

#[test]
fn trans_narrows() {
    let r = get("TRANS");
    more(-r.width, 2.0 * CLEAR_M, "TRANS narrower");
}

#[test]
fn vert_lowers_the_front() {
    let r = get("VERT");
    more(-r.blade[2], CLEAR_M, "VERT blade down");
}

#[test]
fn single_muscle_volume_change_is_under_one_percent() {
    for (m, r) in runs() {
        assert!(
            r.max_volume_change < 0.01,
            "{m}: volume changed by {:.3} %",
            r.max_volume_change * 100.0
        );
    }
}

#[test]
fn the_stress_and_pressure_fields_have_no_checkerboard() {
    // The estimator sees a checkerboard of a tenth of the field's level,
    // over a smooth gradient and noise of the same size, at about 0.9.
    let [ni, nj, nk] = Resolution::Coarse.grid();
    let mut noise = 1u64;
    let synthetic: Vec<f64> = (0..ni * nj * nk)
        .map(|e| {
            let (i, j, k) = (e % ni, (e / ni) % nj, e / (ni * nj));
            noise = noise
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let r = (noise >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            1000.0 + 50.0 * i as f64 + if (i + j + k) % 2 == 0 { 100.0 } else { -100.0 } + 200.0 * r
        })
        .collect();
    let c = checkerboard(&synthetic);
    assert!(c > 0.5, "the estimator misses a checkerboard: {c}");
    // Without parity structure the correlation over the 176 interior
    // elements of the half grid scatters as 1 / sqrt(176) = 0.075 (measured
    // on the nine runs, see below); a checkerboard sits near 0.9.
    // 0.3 is four standard deviations of that scatter.
    // Measured: von Mises stress -0.12 to +0.09, J -0.26 to +0.13.
    for (m, r) in runs() {
        assert!(
            r.checkerboard.abs() < 0.3,
            "{m}: the von Mises stress correlates with the checkerboard parity at {:.3}",
            r.checkerboard
        );
        assert!(
            r.pressure_checkerboard.abs() < 0.3,
            "{m}: J (the pressure) correlates with the checkerboard parity at {:.3}",
            r.pressure_checkerboard
        );
    }
}

/// Duration of the full-tongue run below, s.
const MAIN_JOB_S: f64 = 0.2;

/// The README's main job (GGP at 0.1 on the full tongue) for its first
/// 0.2 s, sampled every 5 ms.
fn main_job() -> &'static glossa::output::Summary {
    static S: OnceLock<glossa::output::Summary> = OnceLock::new();
    S.get_or_init(|| {
        let out = tempfile::tempdir().unwrap();
        let mut s =
            glossa::scenario::Scenario::single_muscle("full", "GGP", LEVEL, MAIN_JOB_S).unwrap();
        s.output.dir = out.path().join("GGP_0.1");
        s.output.frames = false;
        s.output.frame_interval_s = 0.005;
        let summary =
            glossa::run::simulate::run_scenario(&s, &glossa::run::Backend::Cpu, &mut |_| {})
                .unwrap();
        let o: Vec<String> = summary
            .outline
            .iter()
            .map(|(k, v)| format!("{k} {:+.2}", v.change_m.unwrap_or(f64::NAN) * 1e3))
            .collect();
        println!(
            "GGP on the full tongue at {MAIN_JOB_S} s, outline (mm): {}",
            o.join(", ")
        );
        summary
    })
}

/// On the full tongue GGP raises the outline over all four stations, the
/// front's included: "an elevation in its anterior part". (The coarse
/// tongue's front station, above, does not resolve the free tongue: its
/// elements there are 7 mm long.)
#[test]
fn ggp_raises_the_whole_anterior_outline_of_the_full_tongue() {
    let s = main_job();
    for k in ["palatal", "blade", "front"] {
        let c = s.outline[k].change_m.unwrap_or(f64::NAN);
        more(
            c,
            CLEAR_M,
            &format!("GGP outline over the {k} (full tongue)"),
        );
    }
    more(
        s.landmarks["root"][0],
        5.0 * CLEAR_M,
        "GGP root forward (full tongue)",
    );
}

/// The hourglass control holds a small part of the README's main job:
/// the summary's largest hourglass share of the strain energy, sampled
/// every 5 ms over the first 0.2 s, stays under a tenth, the usual rule
/// for one-point hexahedra (measured: 8.4 % at 15 ms, 3.3 % at 0.2 s). Not every muscle
/// meets it from the first step: HG's step activation holds 11 to 13 %
/// during its first 50 ms (8.2 % at 0.1 s), and the coarse tongue of the
/// runs above goes to 16.6 % (GGA; printed with the runs). See the README.
#[test]
fn hourglass_share_of_the_main_job_stays_under_a_tenth() {
    let summary = main_job();
    let hg = &summary.hourglass;
    println!(
        "GGP on the full tongue: hourglass share at most {:.1} % (t = {:.3} s), {:.1} % at {MAIN_JOB_S} s",
        100.0 * hg.max_share,
        hg.max_share_time_s,
        100.0 * hg.final_share
    );
    // The share was sampled after the first step, and it is the summary's
    // end value at the end.
    assert!(hg.max_share_time_s > 0.0 && hg.final_share > 0.0);
    let e = &summary.energies;
    assert!(
        (hg.final_share - e.hourglass_j / e.strain_j).abs() < 1e-9,
        "final share {} against the energies' {}",
        hg.final_share,
        e.hourglass_j / e.strain_j
    );
    assert!(
        hg.max_share < glossa::output::HOURGLASS_SHARE_RULE,
        "the hourglass energy reaches {:.1} % of the strain energy at t = {} s",
        100.0 * hg.max_share,
        hg.max_share_time_s
    );
}
