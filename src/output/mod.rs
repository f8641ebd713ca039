//! What a run writes: .vtu frames with a .pvd time series, and a summary
//! JSON ([`Summary`]); the run itself is [`crate::run::simulate`].
//!
//! Frames hold the point field `displacement` (m) and the cell fields
//! `von_mises_strain` (logarithmic, dimensionless), `von_mises_stress`
//! (Cauchy, Pa), `fibre_stretch` and `activation`, with the mesh's muscle
//! membership arrays. Every file is written atomically, and the .pvd and
//! summary are rewritten at every frame, so a run that stops (by an error,
//! an interrupt or a kill) leaves valid files describing what it did; see
//! [`crate::run::simulate`] for the order a run writes its folder in.

use crate::backend::cpu::passes::element_outputs::{ElementOutput, FRAME_FIELDS};
use crate::mesh::vtu::{self, Field};
use crate::model::{Energies, TimeStepStats};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Per-muscle extremes over the states the run went through, checked as
/// [`Summary::max_von_mises_checked`] says (see
/// [`crate::model::state::MusclePeaks`]), up to the last good state of a
/// run that failed.
#[derive(Clone, Debug, Default, Serialize)]
pub struct MuscleSummary {
    pub elements: usize,
    /// The largest von Mises logarithmic strain of the muscle's elements.
    pub max_von_mises_strain: f64,
    /// The largest von Mises Cauchy stress of the muscle's elements, Pa.
    pub max_von_mises_stress_pa: f64,
}

/// Volume of the tongue.
#[derive(Clone, Debug, Default, Serialize)]
pub struct VolumeSummary {
    pub reference_m3: f64,
    pub final_m3: f64,
    /// (final - reference) / reference.
    pub final_change: f64,
    /// Largest |V(t) - V0| / V0 over the frames.
    pub max_abs_change: f64,
}

/// How much of the strain energy the hourglass control held, over the
/// frames: the share sum_e E_hg / sum_e E_strain at each frame, and its
/// largest value. One-point hexahedra are usually trusted while it stays
/// under [`HOURGLASS_SHARE_RULE`].
#[derive(Clone, Debug, Default, Serialize)]
pub struct HourglassSummary {
    pub max_share: f64,
    pub max_share_time_s: f64,
    pub final_share: f64,
}

/// The height of the tongue's mid-sagittal upper outline over one point
/// of the head (a station), at rest and now: see
/// [`crate::mesh::outline`]. Unlike a landmark's displacement, which
/// follows one material point, this says how much higher the surface
/// stands over a fixed place, as a picture or an MRI contour shows it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct OutlineStation {
    /// The station's x in the head frame (fixed in space), m.
    pub x_m: f64,
    /// Height of the upper outline over it at rest, m.
    pub rest_z_m: f64,
    /// Height now (at the end of the run), m; null where the section no
    /// longer reaches the station.
    pub z_m: Option<f64>,
    /// z_m - rest_z_m, m (positive: the surface stands higher).
    pub change_m: Option<f64>,
}

/// The usual limit of the hourglass energy's share of the strain energy
/// for one-point elements (a tenth).
pub const HOURGLASS_SHARE_RULE: f64 = 0.1;

/// The run's summary, written to summary.json.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub scenario: String,
    /// The activation dynamics the curves went through (null: applied as
    /// written).
    pub activation_dynamics: Option<crate::terms::activation::dynamics::ActivationDynamics>,
    /// "running" (rewritten at every frame while the run goes; a run
    /// killed outright, by SIGKILL or a power cut, leaves its last one),
    /// "completed", "failed" (`error` says why) or "interrupted" (stopped
    /// by SIGINT or SIGTERM; `error` says which, and when).
    pub status: String,
    pub error: Option<String>,
    pub mesh: String,
    pub nodes: usize,
    pub elements: usize,
    pub backend: String,
    pub threads: usize,
    pub duration_s: f64,
    pub simulated_s: f64,
    pub steps: u64,
    pub time_step: TimeStepStats,
    /// The mass that selective mass scaling added, in all and per muscle
    /// (null without it: `[solver.time_step] mass_scaling_dt_s`).
    pub mass_scaling: Option<crate::model::mass_scaling::MassScaling>,
    pub wall_time_s: f64,
    pub steps_per_s: f64,
    pub element_updates_per_s: f64,
    /// The largest displacement any node reached, m: checked as the run
    /// goes (see `max_displacement_checked`), not only at the frames, and
    /// up to the last good state of a run that failed.
    pub max_displacement_m: f64,
    /// Node (file id) with the largest displacement, and when.
    pub max_displacement_node: u64,
    pub max_displacement_time_s: f64,
    /// How often the largest displacement was checked: "every step" (the
    /// CPU), or "every T s" of simulated time (the GPU, whose
    /// displacements are read back between blocks of steps).
    pub max_displacement_checked: String,
    /// Each muscle's largest von Mises strain and stress.
    pub muscles: BTreeMap<String, MuscleSummary>,
    /// How often the muscles' maxima were checked: "every step" (the CPU:
    /// every step's element pass, and the frames), or "every T s" of
    /// simulated time (the GPU: its element outputs read back between
    /// blocks of steps, and the frames).
    pub max_von_mises_checked: String,
    pub volume: VolumeSummary,
    /// The hourglass springs' share of the strain energy over the frames.
    pub hourglass: HourglassSummary,
    /// Energies at the end: kinetic, strain (with its hourglass part),
    /// contact, gravity potential, damping work.
    pub energies: Energies,
    /// Final displacement of the tongue's landmarks (tip, blade, dorsum, root), m.
    pub landmarks: BTreeMap<String, [f64; 3]>,
    /// The mid-sagittal upper outline at fixed stations under the palate
    /// (see [`outline_stations`]): the dorsum, palatal, blade and front
    /// stations. Empty when the plane y = 0 does not cut the mesh.
    pub outline: BTreeMap<String, OutlineStation>,
    pub frames: Vec<String>,
}

/// Writes summary.json atomically (a reader sees the old summary or the
/// new one, whole, even after a kill or a power cut).
pub fn write_summary(path: &Path, summary: &Summary) -> Result<(), crate::Error> {
    let text = serde_json::to_string_pretty(summary).expect("a summary always serialises");
    vtu::write_atomic(path, text.as_bytes()).map_err(crate::error::io_error(path))
}

/// Removes the temporary files that an atomic write in `dir` left when its
/// process was killed before the rename (`.NAME.PID-N.tmp`, and the
/// `summary.json.tmp` of earlier versions). Returns how many were removed.
pub fn remove_leftover_temporaries(dir: &Path) -> std::io::Result<usize> {
    let entries = match std::fs::read_dir(dir) {
        Ok(entries) => entries,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(0),
        Err(e) => return Err(e),
    };
    let mut removed = 0;
    for entry in entries {
        let entry = entry?;
        let name = entry.file_name();
        let Some(name) = name.to_str() else { continue };
        let temporary =
            (name.starts_with('.') && name.ends_with(".tmp")) || name == "summary.json.tmp";
        if temporary && entry.file_type()?.is_file() {
            std::fs::remove_file(entry.path())?;
            removed += 1;
        }
    }
    Ok(removed)
}

fn landmark_nodes(mesh: &crate::mesh::Mesh) -> Vec<(String, usize)> {
    let l = crate::mesh::tongue::landmarks(mesh);
    vec![
        ("tip".into(), l.tip),
        ("blade".into(), l.blade),
        ("dorsum".into(), l.dorsum),
        ("root".into(), l.root),
    ]
}

/// The stations of [`Summary::outline`], from the tongue's landmarks at
/// rest: `dorsum` (over the top of the dorsum), `palatal` (half way from
/// there to the blade: the middle of the palatal region), `blade` and
/// `front` (half way from the blade to the tip). Each with its x and the
/// upper outline's height there at rest, m.
pub fn outline_stations(mesh: &crate::mesh::Mesh) -> Vec<(String, f64, f64)> {
    let l = crate::mesh::tongue::landmarks(mesh);
    let x = |n: usize| mesh.nodes[n][0];
    let rest = crate::mesh::outline::SagittalOutline::of_mesh(mesh, &mesh.nodes, 0.0);
    let at = [
        x(l.dorsum),
        0.5 * (x(l.dorsum) + x(l.blade)),
        x(l.blade),
        0.5 * (x(l.blade) + x(l.tip)),
    ];
    OUTLINE_STATIONS
        .into_iter()
        .zip(at)
        .filter_map(|(name, x)| rest.upper(x).map(|z| (name.to_string(), x, z)))
        .collect()
}

/// The names of the outline stations, from the back: the order of
/// [`outline_stations`], of the run's printed line and of the sweep CSV.
pub const OUTLINE_STATIONS: [&str; 4] = ["dorsum", "palatal", "blade", "front"];

/// What it takes to read the outline at the stations of
/// [`outline_stations`] from a displacement field: the mesh's boundary
/// quadrilaterals and the stations.
#[derive(Clone, Debug)]
pub struct OutlineProbe {
    surface: Vec<[u32; 4]>,
    /// (name, x, rest height), m.
    pub stations: Vec<(String, f64, f64)>,
}

impl OutlineProbe {
    pub fn new(mesh: &crate::mesh::Mesh) -> OutlineProbe {
        OutlineProbe {
            surface: crate::mesh::boundary_faces(&mesh.elements, None)
                .into_iter()
                .map(|(_, f)| f)
                .collect(),
            stations: outline_stations(mesh),
        }
    }

    /// The upper outline's height (m) over each station for the shape
    /// `reference` + `u`, in the order of [`OutlineProbe::stations`]; None
    /// where the section no longer reaches a station.
    pub fn heights(&self, reference: &[[f64; 3]], u: &[[f64; 3]]) -> Vec<Option<f64>> {
        if self.stations.is_empty() {
            return Vec::new();
        }
        let x: Vec<[f64; 3]> = reference
            .iter()
            .zip(u)
            .map(|(p, d)| [p[0] + d[0], p[1] + d[1], p[2] + d[2]])
            .collect();
        let now = crate::mesh::outline::SagittalOutline::new(&self.surface, &x, 0.0);
        self.stations.iter().map(|s| now.upper(s.1)).collect()
    }
}

/// A run's [`Summary`] as the run goes: the extremes over its checkpoints
/// (volume change, hourglass share), the largest displacement and the
/// muscles' maxima as the run tracked them ([`SummaryTracker::peak`],
/// [`SummaryTracker::muscle_peaks`]), the landmarks and the outline of the
/// last checkpoint.
pub struct SummaryTracker {
    pub summary: Summary,
    reference_volume: f64,
    landmarks: Vec<(String, usize)>,
    outline: OutlineProbe,
    node_ids: Vec<u64>,
    muscle_sets: Vec<(crate::muscle_names::MuscleName, Vec<u32>)>,
    reference: Vec<[f64; 3]>,
}

impl SummaryTracker {
    /// A summary at rest of a run named `scenario` on `mesh` (the mesh the
    /// model was built from) that lasts `duration_s`, on `backend`.
    pub fn new(
        scenario: &str,
        mesh: &crate::mesh::Mesh,
        model: &crate::model::Model,
        duration_s: f64,
        backend: &str,
        activation_dynamics: Option<crate::terms::activation::dynamics::ActivationDynamics>,
        time_step: TimeStepStats,
    ) -> SummaryTracker {
        let reference_volume = mesh.volume();
        let outline = OutlineProbe::new(mesh);
        let summary = Summary {
            scenario: scenario.into(),
            activation_dynamics,
            status: "running".into(),
            error: None,
            mesh: mesh.source.clone(),
            nodes: mesh.nodes.len(),
            elements: mesh.elements.len(),
            backend: backend.into(),
            threads: rayon::current_num_threads(),
            duration_s,
            simulated_s: 0.0,
            steps: 0,
            time_step,
            mass_scaling: model.mass_scaling.clone(),
            wall_time_s: 0.0,
            steps_per_s: 0.0,
            element_updates_per_s: 0.0,
            max_displacement_m: 0.0,
            max_displacement_node: 0,
            max_displacement_time_s: 0.0,
            max_displacement_checked: "every step".into(),
            max_von_mises_checked: "every step".into(),
            muscles: mesh
                .muscles
                .iter()
                .map(|m| {
                    (
                        m.name.to_string(),
                        MuscleSummary {
                            elements: m.elements.len(),
                            ..Default::default()
                        },
                    )
                })
                .collect(),
            volume: VolumeSummary {
                reference_m3: reference_volume,
                final_m3: reference_volume,
                ..Default::default()
            },
            hourglass: HourglassSummary::default(),
            energies: Energies::default(),
            landmarks: BTreeMap::new(),
            outline: outline
                .stations
                .iter()
                .map(|(name, x, z)| {
                    let station = OutlineStation {
                        x_m: *x,
                        rest_z_m: *z,
                        z_m: Some(*z),
                        change_m: Some(0.0),
                    };
                    (name.clone(), station)
                })
                .collect(),
            frames: vec![],
        };
        SummaryTracker {
            summary,
            reference_volume,
            landmarks: landmark_nodes(mesh),
            outline,
            node_ids: model.node_ids.clone(),
            muscle_sets: model.muscle_sets.clone(),
            reference: model.reference_positions.clone(),
        }
    }

    /// The largest displacement the run has reached, as it tracked it
    /// (see [`crate::run::Run::displacement_peak`]), checked `checked`
    /// ("every step", say).
    pub fn peak(&mut self, peak: crate::model::DisplacementPeak, checked: &str) {
        let summary = &mut self.summary;
        summary.max_displacement_m = peak.magnitude_m;
        summary.max_displacement_node = self.node_ids.get(peak.node).copied().unwrap_or(0);
        summary.max_displacement_time_s = peak.time_s;
        summary.max_displacement_checked = checked.into();
    }

    /// Each muscle's maxima as the run tracked them (see
    /// [`crate::run::Run::muscle_peaks`], in the order of the model's
    /// muscle sets), checked `checked` ("every step", say).
    pub fn muscle_peaks(&mut self, maxima: &[crate::model::state::MuscleMaxima], checked: &str) {
        let summary = &mut self.summary;
        for ((name, _), m) in self.muscle_sets.iter().zip(maxima) {
            let entry = summary.muscles.entry(name.to_string()).or_default();
            entry.max_von_mises_strain = m.von_mises_strain;
            entry.max_von_mises_stress_pa = m.von_mises_stress_pa;
        }
        summary.max_von_mises_checked = checked.into();
    }

    /// Updates the extremes over the checkpoints, the landmarks and the
    /// outline from the state at `time` (displacements `u`, element
    /// outputs `outputs`).
    pub fn observe(&mut self, u: &[[f64; 3]], time: f64, outputs: &[ElementOutput]) {
        let summary = &mut self.summary;
        let volume: f64 = outputs.iter().map(|o| o.current_volume).sum();
        let change = (volume - self.reference_volume) / self.reference_volume;
        summary.volume.final_m3 = volume;
        summary.volume.final_change = change;
        summary.volume.max_abs_change = summary.volume.max_abs_change.max(change.abs());
        if let Some(share) = total_hourglass_share(outputs) {
            summary.hourglass.final_share = share;
            if share > summary.hourglass.max_share {
                summary.hourglass.max_share = share;
                summary.hourglass.max_share_time_s = time;
            }
        }
        for (name, n) in &self.landmarks {
            summary.landmarks.insert(name.clone(), u[*n]);
        }
        let heights = self.outline.heights(&self.reference, u);
        for ((name, _, rest), z) in self.outline.stations.iter().zip(heights) {
            if let Some(s) = summary.outline.get_mut(name) {
                s.z_m = z;
                s.change_m = z.map(|z| z - rest);
            }
        }
    }
}

/// Writes one .vtu frame of displacements `u` from the reference positions
/// `reference` (positions X + u).
pub fn write_frame_of(
    path: &Path,
    mesh: &crate::mesh::Mesh,
    reference: &[[f64; 3]],
    u: &[[f64; 3]],
    outputs: &[ElementOutput],
) -> std::io::Result<()> {
    let positions: Vec<[f64; 3]> = reference
        .iter()
        .zip(u)
        .map(|(x, u)| [x[0] + u[0], x[1] + u[1], x[2] + u[2]])
        .collect();
    let displacement: Vec<f64> = u.iter().flatten().copied().collect();
    let cells: Vec<(&str, Vec<f64>)> = FRAME_FIELDS
        .iter()
        .map(|(name, read)| (*name, outputs.iter().map(read).collect()))
        .collect();
    let cell_fields: Vec<Field> = cells
        .iter()
        .map(|(name, values)| Field {
            name,
            components: 1,
            values,
        })
        .collect();
    vtu::write_frame(
        path,
        mesh,
        &positions,
        &[Field {
            name: "displacement",
            components: 3,
            values: &displacement,
        }],
        &cell_fields,
    )
}

/// The share of the strain energy of all `outputs` held by their hourglass
/// springs, sum_e E_hg / sum_e E_strain; None when they store no energy.
pub fn total_hourglass_share(outputs: &[ElementOutput]) -> Option<f64> {
    let strain: f64 = outputs.iter().map(|o| o.strain_energy).sum();
    (strain > 0.0).then(|| outputs.iter().map(|o| o.hourglass_energy).sum::<f64>() / strain)
}

/// Removes the files `frame_NNNN.EXT` (four or more digits) of `dir` whose
/// index is `from` or more: the frames an earlier, longer run left in the
/// same folder, which would otherwise sit among the new ones. Other files
/// are left alone. Returns how many were removed.
pub fn remove_stale_frames(dir: &Path, ext: &str, from: usize) -> std::io::Result<usize> {
    let entries = match std::fs::read_dir(dir) {
        Ok(entries) => entries,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(0),
        Err(e) => return Err(e),
    };
    let suffix = format!(".{ext}");
    let mut removed = 0;
    for entry in entries {
        let entry = entry?;
        let name = entry.file_name();
        let Some(index) = name
            .to_str()
            .and_then(|n| n.strip_prefix("frame_"))
            .and_then(|n| n.strip_suffix(suffix.as_str()))
            .filter(|d| d.len() >= 4 && d.bytes().all(|b| b.is_ascii_digit()))
            .and_then(|d| d.parse::<usize>().ok())
        else {
            continue;
        };
        if index >= from && entry.file_type()?.is_file() {
            std::fs::remove_file(entry.path())?;
            removed += 1;
        }
    }
    Ok(removed)
}

/// Removes the temporary files that atomic writes of the files `names` in
/// `dir` left when their process was killed (`.NAME.PID-N.tmp`), and only
/// those: other writers may share the folder (a sweep's shards). Returns
/// how many were removed.
pub fn remove_temporaries_of(dir: &Path, names: &[String]) -> std::io::Result<usize> {
    let mut removed = 0;
    for entry in std::fs::read_dir(dir)? {
        let entry = entry?;
        let file = entry.file_name();
        let Some(file) = file.to_str() else { continue };
        let of_ours = names
            .iter()
            .any(|n| file.starts_with(&format!(".{n}.")) && file.ends_with(".tmp"));
        if of_ours && entry.file_type()?.is_file() {
            std::fs::remove_file(entry.path())?;
            removed += 1;
        }
    }
    Ok(removed)
}

/// The default output folder for a quick run: `out/<name>`.
pub fn default_dir(name: &str) -> PathBuf {
    PathBuf::from("out").join(name)
}
