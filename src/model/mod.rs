//! The static model: everything precomputed once from a mesh and a
//! configuration, as flat arrays that the CPU passes (and their WGSL twins)
//! read every step.
//!
//! - [`ModelConfig`]: what a run is made of besides the mesh (the terms'
//!   parameters, boundary conditions, obstacles, activations, anchors);
//!   [`ModelConfig::sections`] names the parameter sets of each scenario
//!   section (the registry, [`crate::params`]).
//! - [`Model`]: the precomputed arrays ([`Model::new`] checks every
//!   parameter and name).
//! - [`tissue`]: the passive tissue, the sum of its terms;
//!   [`boundary`]: prescribed rigid motions; [`state`]: what a run reports
//!   (energies, time-step statistics); [`error`]: why a model could not be
//!   built or a run stopped.

mod anchors;
pub mod boundary;
pub mod critical_step;
pub mod element_groups;
pub mod error;
pub mod mass_scaling;
pub mod state;
pub mod tissue;

pub use error::SolverError;
pub use state::{DisplacementPeak, Energies, StepClock, TimeStepStats};
pub use tissue::{FibreDirection, MassParams, TissueParams};

use crate::element::hex8;
use crate::mesh::{AnchorSpec, Mesh, Obstacle};
use crate::muscle_names::{MuscleName, Side};
use crate::params::{ParamError, ParamSet, Range};
use crate::terms::activation::ActivationCurve;
use crate::terms::anchors::AnchorTable;
use crate::terms::anisotropy;
use crate::terms::contact::{ContactParams, DistanceGrid};
use crate::terms::fibre::{self, FibreParams};
use crate::terms::hourglass::{self, HourglassParams};
use boundary::{Motion, ProgressHistory, RigidMotion, RigidPose, RigidTrajectory};

crate::params::parameters! {
    /// The model's loads and damping (scenario section `[solver]`).
    pub struct SolverParams {
        /// Rayleigh mass-proportional damping alpha, 1/s (C = alpha M).
        damping_alpha_per_s: f64 = 20.0, unit "1/s", range Range::closed(0.0, 1e5),
            source "the chapter, section 3.3";
        /// Gravity in the head frame, m/s^2 (supine: [-9.81, 0, 0]).
        gravity_m_s2: [f64; 3] = [0.0; 3], unit "m/s^2", range Range::closed(-1e3, 1e3),
            source "none: the chapter's activation runs are without gravity";
    }
}

crate::params::parameters! {
    /// Time-step control (scenario section `[solver.time_step]`).
    pub struct TimeStepParams {
        /// dt = safety * (critical step): the critical step is the
        /// element-wise upper frequency bound, itself conservative.
        safety: f64 = 0.9, unit "-", range Range::open_closed(0.0, 1.0),
            source "glossa's choice: a tenth below the element bound";
        /// Steps between re-evaluations of the critical step on the current
        /// geometry and activation.
        check_interval: u32 = 25, unit "steps", range Range::closed(1.0, 1e6),
            source "glossa's choice: the stretch cannot grow 10% in 25 steps";
        /// A fixed step, s, instead of the automatic one (refused if above
        /// the critical step).
        fixed_dt_s: Option<f64> = None, unit "s", range Range::open(0.0, 1.0),
            source "none: the automatic step";
        /// The first step, s, until the first re-evaluation of the critical
        /// step, instead of `safety` times the critical step of the
        /// undeformed mesh at the run's largest activation (refused above
        /// the critical step at the activations of t = 0, and beside
        /// `fixed_dt_s`). A tracking's replay starts with the tracking's
        /// step, so it takes the same steps.
        initial_dt_s: Option<f64> = None, unit "s", range Range::open(0.0, 1.0),
            source "none: the automatic step";
        /// Selective mass scaling to this step, s: the elements whose step
        /// (safety times their critical step, at rest, every muscle at the
        /// run's largest activation: the first step's conditions) is below
        /// it get mass on their nodes until theirs reaches it
        /// (`glossa::model::mass_scaling`).
        mass_scaling_dt_s: Option<f64> = None, unit "s", range Range::open(0.0, 1.0),
            source "none: no mass added (LS-DYNA's DT2MS < 0 when set)";
        /// The most mass that mass scaling may add, as a fraction of the
        /// model's mass; more is refused unless `mass_scaling_above_cap`.
        mass_scaling_cap: f64 = 0.01, unit "-", range Range::closed(0.0, 1e3),
            source "glossa's choice: 1% of the mass, a small part of the inertia";
        /// Accept added mass above `mass_scaling_cap` (it is reported as below it).
        mass_scaling_above_cap: bool = false, unit "-", range Range::FINITE,
            source "none: refused above the cap";
    }
}

/// Everything about a run that is not the mesh or the state.
#[derive(Clone, Debug, Default)]
pub struct ModelConfig {
    /// The passive tissue (`[material]`).
    pub tissue: TissueParams,
    /// Where the tissue's fibre reinforcement runs
    /// (`[material.anisotropy] direction`; used when it is active).
    pub tissue_fibre: FibreDirection,
    /// The Hill-type fibres (`[muscle]`).
    pub fibre: FibreParams,
    /// Damping and gravity (`[solver]`).
    pub solver: SolverParams,
    /// The hourglass control (`[solver]`).
    pub hourglass: HourglassParams,
    /// Time-step control (`[solver.time_step]`).
    pub time_step: TimeStepParams,
    /// Contact settings (`[contact]`).
    pub contact: ContactParams,
    /// Node sets held fixed, with the components held (bit mask, see
    /// [`component_mask`]).
    pub fixed_sets: Vec<(String, u8)>,
    /// Node sets moved rigidly, with the components that follow the motion.
    pub prescribed: Vec<(String, u8, RigidMotion)>,
    /// Node sets moved along a path of poses (a measured jaw), with the
    /// components that follow it; their motions are numbered after those of
    /// `prescribed`.
    pub trajectories: Vec<(String, u8, RigidTrajectory)>,
    /// Obstacles that move with a motion: (obstacle name, the motion's
    /// index in the order `prescribed` then `trajectories`), e.g. the
    /// mandible's wall and floor with the jaw.
    pub moving_obstacles: Vec<(String, usize)>,
    /// Rigid obstacles for contact.
    pub obstacles: Vec<Obstacle>,
    /// Activation histories, by muscle name (`GGP`, `STY_L`, ...).
    pub activations: Vec<(MuscleName, ActivationCurve)>,
    /// External muscle origins (point-to-point Hill actuators to node sets),
    /// e.g. the styloid processes of the default tongue.
    pub anchors: Vec<AnchorSpec>,
}

/// The scenario sections whose keys are parameters, with the sets that
/// hold them: [`ModelConfig::sections`].
pub type Sections<'a> = Vec<(&'static str, Vec<&'a mut dyn ParamSet>)>;

impl ModelConfig {
    /// The default tongue's boundary conditions: its fixed sets
    /// ([`crate::mesh::tongue::FIXED_SETS`]), its obstacles and its anchors,
    /// with every other setting at its default.
    pub fn for_tongue(tongue: &crate::mesh::tongue::TongueModel) -> ModelConfig {
        ModelConfig {
            fixed_sets: crate::mesh::tongue::FIXED_SETS
                .iter()
                .map(|s| (s.to_string(), 7))
                .collect(),
            obstacles: tongue.obstacles.clone(),
            anchors: tongue.anchors.clone(),
            ..Default::default()
        }
    }

    /// The parameter sets of each scenario section, by the section's name
    /// (`material`, `material.prony`, `muscle`, `solver`,
    /// `solver.time_step`, `contact`): the registry a scenario file is read
    /// through.
    pub fn sections(&mut self) -> Sections<'_> {
        let t = &mut self.tissue;
        vec![
            (
                "material",
                vec![
                    &mut t.yeoh as &mut dyn ParamSet,
                    &mut t.volumetric,
                    &mut t.mass,
                ],
            ),
            ("material.prony", vec![&mut t.prony as &mut dyn ParamSet]),
            ("material.ogden", vec![&mut t.ogden as &mut dyn ParamSet]),
            (
                "material.anisotropy",
                vec![&mut t.anisotropy as &mut dyn ParamSet],
            ),
            ("muscle", vec![&mut self.fibre as &mut dyn ParamSet]),
            (
                "solver",
                vec![&mut self.solver as &mut dyn ParamSet, &mut self.hourglass],
            ),
            (
                "solver.time_step",
                vec![&mut self.time_step as &mut dyn ParamSet],
            ),
            ("contact", vec![&mut self.contact as &mut dyn ParamSet]),
        ]
    }

    /// Checks every parameter against its range (and the tissue's
    /// consistency); the error names the section and the key.
    pub fn validate(&self) -> Result<(), ParamError> {
        let mut copy = self.clone();
        for (section, sets) in copy.sections() {
            for set in sets {
                set.validate().map_err(|e| e.in_section(section))?;
            }
        }
        self.tissue.check_consistency()
    }

    /// The value of a parameter by its dotted key (`material.c10_pa`) or by
    /// its short name (`c10`, `g1` for the first component of
    /// `material.prony.g`): the parameter's spec and its value.
    pub fn param(&self, name: &str) -> Option<(&'static crate::params::ParamSpec, f64)> {
        let mut copy = self.clone();
        let (set_key, index) = copy.resolve(name)?;
        let (section, key) = set_key;
        copy.sections()
            .into_iter()
            .find(|(s, _)| *s == section)
            .and_then(|(_, sets)| {
                sets.into_iter().find_map(|set| {
                    let spec = set.spec(key)?;
                    Some((spec, *set.get(key)?.get(index)?))
                })
            })
    }

    /// Sets a parameter by its dotted key or short name (see
    /// [`ModelConfig::param`]), checking its range.
    pub fn set_param(&mut self, name: &str, value: f64) -> Result<(), ParamError> {
        let unknown = || ParamError::Unknown {
            key: name.into(),
            known: ModelConfig::default().param_names().join(", "),
        };
        let ((section, key), index) = self.resolve(name).ok_or_else(unknown)?;
        for (s, sets) in self.sections() {
            if s != section {
                continue;
            }
            for set in sets {
                if let Some(mut x) = set.get(key) {
                    if index >= x.len() {
                        return Err(unknown());
                    }
                    x[index] = value;
                    return set.set(key, &x);
                }
            }
        }
        Err(unknown())
    }

    /// The dotted key (`material.c10_pa`) of a dotted key or short name.
    pub fn param_key(&mut self, name: &str) -> Option<String> {
        self.resolve(name)
            .map(|((section, key), _)| format!("{section}.{key}"))
    }

    /// Every parameter's dotted key, and each short name.
    pub fn param_names(&self) -> Vec<String> {
        let mut copy = self.clone();
        let mut out = Vec::new();
        for (section, sets) in copy.sections() {
            for set in sets {
                for spec in set.specs() {
                    out.push(format!("{section}.{}", spec.key));
                    if let Some(short) = spec.short {
                        match spec.kind {
                            crate::params::Kind::Vector(n) => {
                                out.extend((1..=n).map(|i| format!("{short}{i}")))
                            }
                            _ => out.push(short.to_string()),
                        }
                    }
                }
            }
        }
        out
    }

    /// The (section, key) and component index of a dotted key or short name.
    fn resolve(&mut self, name: &str) -> Option<((&'static str, &'static str), usize)> {
        for (section, sets) in self.sections() {
            for set in sets {
                for spec in set.specs() {
                    if name == format!("{section}.{}", spec.key) {
                        return Some(((section, spec.key), 0));
                    }
                    let Some(short) = spec.short else { continue };
                    match spec.kind {
                        crate::params::Kind::Vector(n) => {
                            if let Some(i) = name
                                .strip_prefix(short)
                                .and_then(|d| d.parse::<usize>().ok())
                                .filter(|i| (1..=n).contains(i))
                            {
                                return Some(((section, spec.key), i - 1));
                            }
                        }
                        _ if name == short => return Some(((section, spec.key), 0)),
                        _ => {}
                    }
                }
            }
        }
        None
    }
}

/// One fibre in one element: its unit reference direction and the
/// activation channel of the muscle that drives it, or
/// [`anisotropy::TISSUE_FIBRE`] for the tissue's passive reinforcement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FibreEntry {
    pub direction: [f64; 3],
    pub channel: u32,
}

/// How a node's components move: bit i (x = 1, y = 2, z = 4) of
/// `fixed_mask` holds component i at zero displacement; bit i of
/// `motion_mask` makes it follow prescribed motion `motion`. Motion wins
/// where both are set. The rest is free.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct NodeConstraint {
    pub fixed_mask: u8,
    pub motion_mask: u8,
    pub motion: u32,
}

impl NodeConstraint {
    /// Whether no component is constrained.
    pub fn is_free(&self) -> bool {
        (self.fixed_mask | self.motion_mask) == 0
    }
}

/// Components of a constraint, as written in scenarios: any of "x", "y",
/// "z" (e.g. "xyz", "z"). Returns the bit mask, or None for bad text.
pub fn component_mask(text: &str) -> Option<u8> {
    let mut m = 0u8;
    for c in text.chars() {
        m |= match c.to_ascii_lowercase() {
            'x' => 1,
            'y' => 2,
            'z' => 4,
            _ => return None,
        };
    }
    if m == 0 {
        None
    } else {
        Some(m)
    }
}

/// An activation channel: one side of one muscle set of the mesh.
#[derive(Clone, Debug)]
pub struct Channel {
    /// The muscle set's name as in the mesh.
    pub set: MuscleName,
    /// The side of a paired set this channel covers (None: a sided set, or SL).
    pub side: Option<Side>,
    /// The curves that add up to its activation (clamped to 1).
    pub curves: Vec<ActivationCurve>,
}

/// Why an activation entry could not be given to a channel.
#[derive(Clone, Debug, PartialEq)]
pub enum ActivationFault {
    /// The curve is malformed (the message names the fault).
    Curve(String),
    /// No channel's muscle set is addressed by the name.
    NoSuchSet,
}

/// Gives each activation entry to every channel it addresses (a paired
/// side-less set is split into a left and a right channel; `GGP` drives
/// both, `GGP_L` the left one), appending the curve to the channel's list.
/// This is the resolution [`Model::new`] applies to
/// [`ModelConfig::activations`]; [`Model::channel_curves`] applies it to
/// other activation patterns over the same channels (batched sweeps).
pub fn assign_activations(
    channels: &mut [Channel],
    activations: &[(MuscleName, ActivationCurve)],
) -> Result<(), (MuscleName, ActivationFault)> {
    for (name, curve) in activations {
        curve
            .validate()
            .map_err(|m| (*name, ActivationFault::Curve(m)))?;
        let mut hit = false;
        for ch in channels.iter_mut() {
            let side_ok = match (name.side, ch.side) {
                (Some(a), Some(b)) => a == b,
                _ => true,
            };
            if name.addresses(&ch.set) && side_ok {
                ch.curves.push(curve.clone());
                hit = true;
            }
        }
        if !hit {
            return Err((*name, ActivationFault::NoSuchSet));
        }
    }
    Ok(())
}

impl Model {
    /// The curves of each channel (in the order of [`Model::channels`]) for
    /// another activation pattern on this model, resolved as [`Model::new`]
    /// resolves [`ModelConfig::activations`].
    pub fn channel_curves(
        &self,
        activations: &[(MuscleName, ActivationCurve)],
    ) -> Result<Vec<Vec<ActivationCurve>>, SolverError> {
        let mut channels: Vec<Channel> = self
            .channels
            .iter()
            .map(|c| Channel {
                set: c.set,
                side: c.side,
                curves: vec![],
            })
            .collect();
        assign_activations(&mut channels, activations).map_err(|(name, fault)| {
            SolverError::Config(match fault {
                ActivationFault::Curve(m) => format!("activation of {name}: {m}"),
                ActivationFault::NoSuchSet => format!(
                    "activation of {name}: the model has no such muscle set (it has: {})",
                    self.muscle_sets
                        .iter()
                        .map(|(n, _)| n.to_string())
                        .collect::<Vec<_>>()
                        .join(" ")
                ),
            })
        })?;
        Ok(channels.into_iter().map(|c| c.curves).collect())
    }

    /// This model driven by another activation pattern instead of its own
    /// (a copy; the CPU backend of a sweep runs one per pattern).
    pub fn with_activations(
        &self,
        activations: &[(MuscleName, ActivationCurve)],
    ) -> Result<Model, SolverError> {
        let curves = self.channel_curves(activations)?;
        let mut m = self.clone();
        for (c, k) in m.channels.iter_mut().zip(curves) {
            c.curves = k;
        }
        Ok(m)
    }
}

/// The precomputed model.
#[derive(Clone, Debug)]
pub struct Model {
    pub n_nodes: usize,
    pub n_elements: usize,
    pub reference_positions: Vec<[f64; 3]>,
    /// Lumped nodal mass, kg (rho_e V_e / 8 from each element, rho_e the
    /// tissue's density times the element's [`Model::mass_scale`]).
    pub mass: Vec<f64>,
    /// Each element's density over the tissue's: 1, or more where mass
    /// scaling added mass to its nodes ([`mass_scaling`]); its critical
    /// step is computed with that density.
    pub mass_scale: Vec<f64>,
    /// What mass scaling added (None without it).
    pub mass_scaling: Option<mass_scaling::MassScaling>,
    pub elements: Vec<[u32; 8]>,
    /// Uniform-strain gradients B_a per element.
    pub gradients: Vec<[[f64; 3]; 8]>,
    /// Hourglass moments d_k = (h_k . X) / 8 of the reference positions
    /// per element ([`hex8::hourglass_moments`]): they give the
    /// Flanagan-Belytschko shape vectors gamma_ka = h_ka / 8 - B_a . d_k,
    /// which the passes use without forming them.
    pub hourglass_moments: Vec<[[f64; 3]; 4]>,
    /// Reference volumes, m^3.
    pub volumes: Vec<f64>,
    /// Hourglass stiffness tensor K_hg per element (N/m), symmetric, stored
    /// as [xx, yy, zz, xy, yz, zx] ([`hourglass::element_stiffness`]).
    pub hourglass_stiffness: Vec<[f64; 6]>,
    /// Fibres of element e: `fibres[fibre_offsets[e]..fibre_offsets[e + 1]]`.
    pub fibre_offsets: Vec<u32>,
    pub fibres: Vec<FibreEntry>,
    /// Element-local forces gathered by node n:
    /// `node_entries[node_offsets[n]..node_offsets[n + 1]]`, each e * 8 + a.
    pub node_offsets: Vec<u32>,
    pub node_entries: Vec<u32>,
    pub node_constraint: Vec<NodeConstraint>,
    /// The motions of the moved node sets and obstacles, in the order of
    /// `ModelConfig::prescribed` then `ModelConfig::trajectories`.
    pub prescribed: Vec<Motion>,
    pub channels: Vec<Channel>,
    /// External muscle anchors (empty unless set with [`Model::set_anchors`]).
    pub anchors: AnchorTable,
    /// For each mesh muscle set, its element indices (for summaries).
    pub muscle_sets: Vec<(MuscleName, Vec<u32>)>,
    pub obstacles: Vec<DistanceGrid>,
    /// Whether each node lies on the mesh's boundary (on a face used by one
    /// element): only those are tested for contact.
    pub on_surface: Vec<bool>,
    pub tissue: TissueParams,
    pub fibre: FibreParams,
    pub solver: SolverParams,
    pub hourglass: HourglassParams,
    pub contact: ContactParams,
    pub time_step: TimeStepParams,
    /// Ids of nodes and elements in the mesh file, for messages.
    pub node_ids: Vec<u64>,
    pub element_ids: Vec<u64>,
    /// `gradients`, `hourglass_moments`, `hourglass_stiffness` and
    /// `volumes` in groups of eight elements, as the CPU's lane passes
    /// read them (built by [`Model::new`]).
    pub element_groups: element_groups::ElementGroups,
}

/// The per-element arrays of [`Model`] that follow from the reference
/// geometry and the tissue: lumped masses, gradients, hourglass moments,
/// volumes and hourglass stiffnesses.
struct ElementArrays {
    mass: Vec<f64>,
    gradients: Vec<[[f64; 3]; 8]>,
    hourglass_moments: Vec<[[f64; 3]; 4]>,
    volumes: Vec<f64>,
    hourglass_stiffness: Vec<[f64; 6]>,
}

impl ElementArrays {
    fn new(mesh: &Mesh, config: &ModelConfig) -> ElementArrays {
        let n = mesh.elements.len();
        let rho = config.tissue.mass.density_kg_m3;
        let mu = config.tissue.shear_modulus_pa();
        let mut out = ElementArrays {
            mass: vec![0.0; mesh.nodes.len()],
            gradients: Vec::with_capacity(n),
            hourglass_moments: Vec::with_capacity(n),
            volumes: Vec::with_capacity(n),
            hourglass_stiffness: Vec::with_capacity(n),
        };
        for e in 0..n {
            let x = mesh.element_nodes(e);
            let (b, v) = hex8::uniform_gradient(&x);
            for &node in &mesh.elements[e] {
                out.mass[node as usize] += rho * v / 8.0;
            }
            out.hourglass_stiffness.push(hourglass::element_stiffness(
                &config.hourglass,
                &b,
                v,
                mu,
            ));
            out.gradients.push(b);
            out.hourglass_moments.push(hex8::hourglass_moments(&x));
            out.volumes.push(v);
        }
        out
    }
}

/// The activation channels of a mesh: each muscle set, split into a left
/// and a right channel when it is paired and side-less (SL is one muscle
/// on the mid-line). Returns the channels and, per set, its [left, right]
/// channel indices (the same twice for a one-channel set).
fn mesh_channels(mesh: &Mesh) -> (Vec<Channel>, Vec<[u32; 2]>) {
    let mut channels: Vec<Channel> = Vec::new();
    let mut set_channels: Vec<[u32; 2]> = Vec::new();
    for m in &mesh.muscles {
        let k = channels.len() as u32;
        if m.name.side.is_some() || m.name.muscle == crate::muscle_names::Muscle::SL {
            channels.push(Channel {
                set: m.name,
                side: None,
                curves: vec![],
            });
            set_channels.push([k, k]);
        } else {
            for side in [Side::Left, Side::Right] {
                channels.push(Channel {
                    set: m.name,
                    side: Some(side),
                    curves: vec![],
                });
            }
            set_channels.push([k, k + 1]);
        }
    }
    (channels, set_channels)
}

/// Each element's fibres, flat with offsets: an element of a paired set
/// takes the channel of its centroid's side (y >= 0: left). With an active
/// reinforcement of the tissue ([`crate::terms::anisotropy`]) each element
/// it covers gets one more entry, of the channel
/// [`anisotropy::TISSUE_FIBRE`], after its muscles': along the uniform
/// direction, or along the element's first muscle fibre (an element of no
/// muscle then has none; a mesh of no muscle is refused).
fn fibre_table(
    mesh: &Mesh,
    set_channels: &[[u32; 2]],
    config: &ModelConfig,
) -> Result<(Vec<u32>, Vec<FibreEntry>), SolverError> {
    let n_elements = mesh.elements.len();
    let mut per_element: Vec<Vec<FibreEntry>> = vec![vec![]; n_elements];
    for (s, m) in mesh.muscles.iter().enumerate() {
        for (k, &e) in m.elements.iter().enumerate() {
            let y = mesh.element_centroid(e as usize)[1];
            let [left, right] = set_channels[s];
            let channel = if y >= 0.0 { left } else { right };
            per_element[e as usize].push(FibreEntry {
                direction: m.fibres[k],
                channel,
            });
        }
    }
    if config.tissue.anisotropy.is_active() {
        let reinforcement = |direction| FibreEntry {
            direction,
            channel: anisotropy::TISSUE_FIBRE,
        };
        match config.tissue_fibre {
            FibreDirection::Uniform(d) => {
                let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                if !(len > 0.0) || !len.is_finite() {
                    return Err(SolverError::Config(format!(
                        "material.anisotropy.direction = {d:?}: not a direction (its length is {len})"
                    )));
                }
                let a0 = d.map(|c| c / len);
                for list in &mut per_element {
                    list.push(reinforcement(a0));
                }
            }
            FibreDirection::Muscles => {
                if mesh.muscles.is_empty() {
                    return Err(SolverError::Config(format!(
                        "material.anisotropy: fibre_stiffness_pa > 0 along the muscles' fibres (direction = \"muscles\"), but the mesh {} has no muscle: give the direction as [x, y, z]",
                        mesh.source
                    )));
                }
                for list in &mut per_element {
                    if let Some(first) = list.first() {
                        let a0 = first.direction;
                        list.push(reinforcement(a0));
                    }
                }
            }
        }
    }
    let mut fibre_offsets = Vec::with_capacity(n_elements + 1);
    let mut fibres = Vec::new();
    fibre_offsets.push(0);
    for list in per_element {
        fibres.extend(list);
        fibre_offsets.push(fibres.len() as u32);
    }
    Ok((fibre_offsets, fibres))
}

/// The node gather table: for node n, the element-local force slots
/// e * 8 + a that it gathers, in element order, so that every backend adds
/// in the same order. Returns (offsets, entries).
fn gather_table(mesh: &Mesh) -> (Vec<u32>, Vec<u32>) {
    let n_nodes = mesh.nodes.len();
    let mut counts = vec![0u32; n_nodes + 1];
    for conn in &mesh.elements {
        for &n in conn {
            counts[n as usize + 1] += 1;
        }
    }
    for i in 0..n_nodes {
        counts[i + 1] += counts[i];
    }
    let node_offsets = counts.clone();
    let mut fill = counts;
    let mut node_entries = vec![0u32; 8 * mesh.elements.len()];
    for (e, conn) in mesh.elements.iter().enumerate() {
        for (a, &n) in conn.iter().enumerate() {
            node_entries[fill[n as usize] as usize] = (e * 8 + a) as u32;
            fill[n as usize] += 1;
        }
    }
    (node_offsets, node_entries)
}

/// The constraint of every node (fixed and prescribed components) and the
/// prescribed motions, checked: every set exists, no node is moved by two
/// motions.
fn constraints(
    mesh: &Mesh,
    config: &ModelConfig,
) -> Result<(Vec<NodeConstraint>, Vec<Motion>), SolverError> {
    let invalid = SolverError::Config;
    let mut node_constraint = vec![NodeConstraint::default(); mesh.nodes.len()];
    let set = |name: &str| {
        mesh.node_sets.get(name).ok_or_else(|| {
            invalid(format!(
                "node set '{name}' is not in the mesh {} (it has: {})",
                mesh.source,
                mesh.node_sets.keys().cloned().collect::<Vec<_>>().join(" ")
            ))
        })
    };
    for (name, mask) in &config.fixed_sets {
        for &n in set(name)? {
            node_constraint[n as usize].fixed_mask |= mask & 7;
        }
    }
    let mut prescribed = Vec::new();
    let ramps = config.prescribed.iter().map(|(name, mask, m)| {
        (
            name,
            *mask,
            m.validate().map(|()| Motion::Ramp(m.clone(), None)),
        )
    });
    let paths = config
        .trajectories
        .iter()
        .map(|(name, mask, p)| (name, *mask, p.validate().map(|()| Motion::Path(p.clone()))));
    for (k, (name, mask, motion)) in ramps.chain(paths).enumerate() {
        let motion = motion.map_err(|m| invalid(format!("motion of node set '{name}': {m}")))?;
        for &n in set(name)? {
            let c = &mut node_constraint[n as usize];
            // Sets that overlap (the mandible's and the mylohyoid lines')
            // may share a node when they move along the same motion: the
            // node follows the earlier one, the same path.
            if c.motion_mask != 0 && c.motion != k as u32 && prescribed[c.motion as usize] == motion
            {
                c.motion_mask |= mask & 7;
                continue;
            }
            if c.motion_mask != 0 && c.motion != k as u32 {
                return Err(invalid(format!(
                    "node {} is moved by two different prescribed motions (node set '{name}' and an earlier one)",
                    mesh.node_ids[n as usize]
                )));
            }
            c.motion_mask |= mask & 7;
            c.motion = k as u32;
        }
        prescribed.push(motion);
    }
    Ok((node_constraint, prescribed))
}

impl Model {
    /// An upper bound of the hourglass modes' share of an element's wave
    /// modulus, Pa ([`hourglass::wave_modulus_pa`]).
    pub fn hourglass_coefficient_mu(&self) -> f64 {
        hourglass::wave_modulus_pa(&self.hourglass, self.tissue.shear_modulus_pa())
    }

    /// The stiffening of element `e`'s tissue at `activation` (per
    /// channel): [`fibre::active_stiffening`] of the largest activation of
    /// its muscle fibres (1 when the tissue does not stiffen or the element
    /// has none). The element passes scale its isochoric stress and its
    /// hourglass stiffness by it, the stable step their wave moduli.
    #[inline]
    pub fn element_stiffening(&self, e: usize, activation: &[f64]) -> f64 {
        if !self.fibre.stiffens() {
            return 1.0;
        }
        let lo = self.fibre_offsets[e] as usize;
        let hi = self.fibre_offsets[e + 1] as usize;
        let a = self.fibres[lo..hi]
            .iter()
            .filter(|entry| entry.channel != anisotropy::TISSUE_FIBRE)
            .map(|entry| activation[entry.channel as usize])
            .fold(0.0, f64::max);
        fibre::active_stiffening(&self.fibre, a)
    }

    /// Builds the model, checking every parameter and name.
    pub fn new(mesh: &Mesh, config: &ModelConfig) -> Result<Model, SolverError> {
        config.validate()?;
        let arrays = ElementArrays::new(mesh, config);
        let (mut channels, set_channels) = mesh_channels(mesh);
        // Every activation entry must address some set.
        if let Err((name, fault)) = assign_activations(&mut channels, &config.activations) {
            let message = match fault {
                ActivationFault::Curve(m) => m,
                ActivationFault::NoSuchSet => format!(
                    "the mesh {} has no such muscle set (it has: {})",
                    mesh.source,
                    mesh.muscles
                        .iter()
                        .map(|m| m.name.to_string())
                        .collect::<Vec<_>>()
                        .join(" ")
                ),
            };
            return Err(SolverError::Config(format!(
                "activation of {name}: {message}"
            )));
        }
        let (fibre_offsets, fibres) = fibre_table(mesh, &set_channels, config)?;
        let (node_offsets, node_entries) = gather_table(mesh);
        let (node_constraint, prescribed) = constraints(mesh, config)?;
        let c = config.contact;
        let obstacles = if c.enabled {
            config
                .obstacles
                .iter()
                .map(|o| {
                    o.validate(&o.name)?;
                    let mut grid =
                        DistanceGrid::build(o, c.grid_spacing_m, 2.0 * c.grid_spacing_m)?;
                    grid.friction_coefficient = c.friction_coefficient;
                    Ok(grid)
                })
                .collect::<Result<Vec<_>, crate::mesh::MeshError>>()?
        } else {
            vec![]
        };
        let mut model = Model {
            anchors: Default::default(),
            n_nodes: mesh.nodes.len(),
            n_elements: mesh.elements.len(),
            reference_positions: mesh.nodes.clone(),
            mass: arrays.mass,
            mass_scale: vec![1.0; mesh.elements.len()],
            mass_scaling: None,
            elements: mesh.elements.clone(),
            gradients: arrays.gradients,
            hourglass_moments: arrays.hourglass_moments,
            volumes: arrays.volumes,
            hourglass_stiffness: arrays.hourglass_stiffness,
            fibre_offsets,
            fibres,
            node_offsets,
            node_entries,
            node_constraint,
            prescribed,
            channels,
            muscle_sets: mesh
                .muscles
                .iter()
                .map(|m| (m.name, m.elements.clone()))
                .collect(),
            obstacles,
            on_surface: surface_nodes(mesh),
            tissue: config.tissue,
            fibre: config.fibre,
            solver: config.solver,
            hourglass: config.hourglass,
            node_ids: mesh.node_ids.clone(),
            element_ids: mesh.element_ids.clone(),
            contact: c,
            time_step: config.time_step,
            element_groups: Default::default(),
        };
        model.element_groups = element_groups::ElementGroups::new(&model);
        if !config.anchors.is_empty() {
            model.set_anchors(mesh, &config.anchors)?;
        }
        for (name, k) in &config.moving_obstacles {
            model.set_obstacle_motion(name, *k)?;
        }
        let ts = &config.time_step;
        if let Some(target) = ts.mass_scaling_dt_s {
            let scaling = model.scale_masses(target);
            if scaling.added_fraction > ts.mass_scaling_cap && !ts.mass_scaling_above_cap {
                return Err(mass_scaling::above_cap(&scaling, ts.mass_scaling_cap));
            }
            model.mass_scaling = Some(scaling);
        }
        Ok(model)
    }

    /// Drives prescribed motion `k` (in the order of `ModelConfig::prescribed`)
    /// by a piecewise-linear progress history instead of its linear ramp.
    pub fn set_progress_history(
        &mut self,
        k: usize,
        history: ProgressHistory,
    ) -> Result<(), SolverError> {
        history
            .validate()
            .map_err(|m| SolverError::Config(format!("progress history of motion {k}: {m}")))?;
        match self.prescribed.get_mut(k) {
            Some(Motion::Ramp(_, progress)) => {
                *progress = Some(history);
                Ok(())
            }
            Some(Motion::Path(_)) => Err(SolverError::Config(format!(
                "prescribed motion {k} follows a path: a progress history drives a ramp"
            ))),
            None => Err(SolverError::Config(format!(
                "prescribed motion {k} does not exist (the model has {})",
                self.prescribed.len()
            ))),
        }
    }

    /// Replaces the path of prescribed motion `k` (a motion of
    /// `ModelConfig::trajectories`), e.g. as a tracking extends it window by
    /// window.
    pub fn set_trajectory(&mut self, k: usize, path: RigidTrajectory) -> Result<(), SolverError> {
        path.validate()
            .map_err(|m| SolverError::Config(format!("path of motion {k}: {m}")))?;
        match self.prescribed.get_mut(k) {
            Some(Motion::Path(p)) => {
                *p = path;
                Ok(())
            }
            Some(Motion::Ramp(..)) => Err(SolverError::Config(format!(
                "prescribed motion {k} is a ramp, not a path"
            ))),
            None => Err(SolverError::Config(format!(
                "prescribed motion {k} does not exist (the model has {})",
                self.prescribed.len()
            ))),
        }
    }

    /// Moves the obstacle named `name` with prescribed motion `k`.
    pub fn set_obstacle_motion(&mut self, name: &str, k: usize) -> Result<(), SolverError> {
        if k >= self.prescribed.len() {
            return Err(SolverError::Config(format!(
                "obstacle {name} moves with motion {k}, and the model has {} motions",
                self.prescribed.len()
            )));
        }
        match self.obstacles.iter_mut().find(|g| g.name == name) {
            Some(g) => {
                g.motion = Some(k as u32);
                Ok(())
            }
            None => Err(SolverError::Config(format!(
                "no obstacle named {name} to move (the model has: {})",
                self.obstacles
                    .iter()
                    .map(|g| g.name.as_str())
                    .collect::<Vec<_>>()
                    .join(" ")
            ))),
        }
    }

    /// The pose of prescribed motion `k` at time t.
    #[inline]
    pub fn pose(&self, k: usize, t: f64) -> RigidPose {
        self.prescribed[k].pose(t)
    }

    /// The pose of each obstacle at time t (None: it does not move).
    pub fn obstacle_poses(&self, t: f64) -> Vec<Option<RigidPose>> {
        self.obstacles
            .iter()
            .map(|g| g.motion.map(|k| self.pose(k as usize, t)))
            .collect()
    }

    /// Sets the Coulomb friction coefficient of the obstacle named `name`
    /// (see [`crate::terms::contact`]).
    pub fn set_obstacle_friction(&mut self, name: &str, mu: f64) -> Result<(), SolverError> {
        if !(0.0..=10.0).contains(&mu) {
            return Err(SolverError::Config(format!(
                "friction coefficient {mu} of obstacle {name} must be in [0, 10]"
            )));
        }
        match self.obstacles.iter_mut().find(|g| g.name == name) {
            Some(g) => {
                g.friction_coefficient = mu;
                Ok(())
            }
            None => Err(SolverError::Config(format!("no obstacle named {name}"))),
        }
    }

    /// Whether any obstacle has friction (the node pass then keeps stick anchors).
    pub fn has_friction(&self) -> bool {
        self.obstacles.iter().any(|g| g.friction_coefficient > 0.0)
    }

    /// The displacements a run starts from: zero, except the prescribed
    /// components of moved nodes, at their motion's t = 0 position.
    pub fn initial_displacements(&self) -> Vec<[f64; 3]> {
        let mut u = vec![[0.0; 3]; self.n_nodes];
        for (i, c) in self.node_constraint.iter().enumerate() {
            if c.motion_mask != 0 {
                let d = self.prescribed_displacement(
                    c.motion as usize,
                    self.reference_positions[i],
                    0.0,
                );
                for k in 0..3 {
                    if c.motion_mask & (1 << k) != 0 {
                        u[i][k] = d[k];
                    }
                }
            }
        }
        u
    }

    /// Displacement of the point with reference position `x` under
    /// prescribed motion `k` at time t.
    #[inline]
    pub fn prescribed_displacement(&self, k: usize, x: [f64; 3], t: f64) -> [f64; 3] {
        self.prescribed[k].displacement(x, t)
    }

    /// Floats of viscoelastic internal variables per element (0 when the
    /// tissue has no Prony terms).
    pub fn history_stride(&self) -> usize {
        if self.tissue.prony.is_active() {
            crate::terms::prony::HISTORY_STRIDE
        } else {
            0
        }
    }

    /// Activation of every channel at time t.
    pub fn activations_at(&self, t: f64, out: &mut Vec<f64>) {
        out.clear();
        out.extend(
            self.channels
                .iter()
                .map(|c| c.curves.iter().map(|k| k.at(t)).sum::<f64>().min(1.0)),
        );
    }

    /// The largest activation each channel reaches, for the time-step bound.
    pub fn max_activation(&self) -> f64 {
        self.channels
            .iter()
            .map(|c| c.curves.iter().map(|k| k.max_level()).sum::<f64>().min(1.0))
            .fold(0.0, f64::max)
    }

    /// Total mass, kg.
    pub fn total_mass(&self) -> f64 {
        self.mass.iter().sum()
    }
}

/// Marks the nodes of boundary faces: the quadrilateral faces that belong to
/// exactly one hexahedron.
pub fn surface_nodes(mesh: &Mesh) -> Vec<bool> {
    let mut on = vec![false; mesh.nodes.len()];
    for (_, face) in crate::mesh::boundary_faces(&mesh.elements, None) {
        for n in face {
            on[n as usize] = true;
        }
    }
    on
}
