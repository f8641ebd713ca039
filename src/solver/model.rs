//! The static model: everything precomputed once from a mesh and a
//! configuration, as flat arrays that the CPU passes (and their WGSL twins)
//! read every step.

use super::boundary::{ProgressHistory, RigidMotion};
use super::contact::DistanceGrid;
use super::control::ActivationCurve;
use super::SolverError;
use crate::element::hex8;
use crate::material::{MuscleParams, TissueParams};
use crate::mesh::{Mesh, Obstacle};
use crate::muscle_names::{MuscleName, Side};

/// Everything about a run that is not the mesh or the state.
#[derive(Clone, Debug)]
pub struct ModelConfig {
    pub tissue: TissueParams,
    pub muscle: MuscleParams,
    /// Rayleigh mass-proportional damping alpha, 1/s (C = alpha M). Default
    /// 20 /s (the chapter, section 3.3).
    pub damping_alpha_per_s: f64,
    /// Hourglass stiffness as a fraction c_hg of the value that makes a
    /// rectangular element exact in pure bending of an incompressible beam:
    /// K_hg = c_hg (32/5) mu V sum_a B_a (x) B_a (see [`crate::element`]).
    /// Default 1.
    pub hourglass_coefficient: f64,
    /// Gravity, m/s^2, in the head frame (supine: [-9.81, 0, 0]).
    pub gravity_m_s2: [f64; 3],
    /// Node sets held fixed, with the components held (bit mask, see
    /// [`component_mask`]).
    pub fixed_sets: Vec<(String, u8)>,
    /// Node sets moved rigidly, with the components that follow the motion.
    pub prescribed: Vec<(String, u8, RigidMotion)>,
    /// Rigid obstacles for contact.
    pub obstacles: Vec<Obstacle>,
    pub contact: ContactParams,
    pub time_step: TimeStepParams,
    /// Activation histories, by muscle name (`GGP`, `STY_L`, ...).
    pub activations: Vec<(MuscleName, ActivationCurve)>,
    /// External muscle origins (point-to-point Hill actuators to node sets),
    /// e.g. the styloid processes of the default tongue.
    pub anchors: Vec<super::anchors::AnchorSpec>,
}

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
}

/// Contact settings.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ContactParams {
    /// k_c = stiffness_factor * m / dt^2, dimensionless, in (0, 1]. Default 0.2.
    pub stiffness_factor: f64,
    /// Spacing of the distance grids, m. Default 2 mm (trilinear
    /// interpolation is exact for flat walls; the error on a wall of
    /// curvature radius R is about h^2 / (8 R), 0.05 mm for R = 1 cm).
    pub grid_spacing_m: f64,
    /// Coulomb friction coefficient mu_f of every obstacle, in [0, 10]
    /// (per obstacle: [`Model::set_obstacle_friction`]). Default 0
    /// (frictionless). The law: [`crate::solver::contact`].
    pub friction_coefficient: f64,
}

impl Default for ContactParams {
    fn default() -> Self {
        ContactParams {
            stiffness_factor: 0.2,
            grid_spacing_m: 2e-3,
            friction_coefficient: 0.0,
        }
    }
}

/// Time-step control.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TimeStepParams {
    /// dt = safety * (critical step). Default 0.9: the critical step is the
    /// element-wise upper frequency bound, itself conservative.
    pub safety: f64,
    /// Steps between re-evaluations of the critical step on the current
    /// geometry and activation. Default 25.
    pub check_interval: u32,
    /// A fixed step, s, instead of the automatic one (refused if above the
    /// critical step).
    pub fixed_dt_s: Option<f64>,
}

impl Default for TimeStepParams {
    fn default() -> Self {
        TimeStepParams {
            safety: 0.9,
            check_interval: 25,
            fixed_dt_s: None,
        }
    }
}

impl Default for ModelConfig {
    fn default() -> Self {
        ModelConfig {
            tissue: TissueParams::default(),
            muscle: MuscleParams::default(),
            damping_alpha_per_s: 20.0,
            hourglass_coefficient: 1.0,
            gravity_m_s2: [0.0; 3],
            fixed_sets: vec![],
            prescribed: vec![],
            obstacles: vec![],
            contact: ContactParams::default(),
            time_step: TimeStepParams::default(),
            activations: vec![],
            anchors: vec![],
        }
    }
}

/// K_hg = (32/5) mu V sum_a B_a (x) B_a makes a rectangular hexahedron of
/// sides (a, b, c) exact in pure bending of an incompressible beam with free
/// lateral faces: for a box, sum_a B_a (x) B_a = diag(1/a^2, 1/b^2, 1/c^2) / 2,
/// so the stiffness of every hourglass mode in displacement component i is
/// (16/5) mu V / l_i^2, which is what the bending energy
/// 1/2 (3 mu) kappa^2 I of the element demands once the anticlastic
/// (Poisson) companion mode, of relative amplitude nu = 1/2, is counted:
/// 4 mu V / l_i^2 / (1 + nu^2).
pub const HOURGLASS_BENDING_FACTOR: f64 = 32.0 / 5.0;

/// One muscle fibre in one element: its unit reference direction and the
/// activation channel that drives it.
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
    /// Lumped nodal mass, kg (rho V_e / 8 from each element).
    pub mass: Vec<f64>,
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
    /// as [xx, yy, zz, xy, yz, zx].
    pub hourglass_stiffness: Vec<[f64; 6]>,
    /// Fibres of element e: `fibres[fibre_offsets[e]..fibre_offsets[e + 1]]`.
    pub fibre_offsets: Vec<u32>,
    pub fibres: Vec<FibreEntry>,
    /// Element-local forces gathered by node n:
    /// `node_entries[node_offsets[n]..node_offsets[n + 1]]`, each e * 8 + a.
    pub node_offsets: Vec<u32>,
    pub node_entries: Vec<u32>,
    pub node_constraint: Vec<NodeConstraint>,
    pub prescribed: Vec<RigidMotion>,
    /// Optional piecewise-linear progress of each prescribed motion, in
    /// place of its linear ramp (None: the ramp). Set with
    /// [`Model::set_progress_history`].
    pub prescribed_progress: Vec<Option<ProgressHistory>>,
    pub channels: Vec<Channel>,
    /// External muscle anchors (empty unless set with [`Model::set_anchors`]).
    pub anchors: super::anchors::AnchorTable,
    /// For each mesh muscle set, its element indices (for summaries).
    pub muscle_sets: Vec<(MuscleName, Vec<u32>)>,
    pub obstacles: Vec<DistanceGrid>,
    /// Whether each node lies on the mesh's boundary (on a face used by one
    /// element): only those are tested for contact.
    pub on_surface: Vec<bool>,
    pub tissue: TissueParams,
    pub muscle: MuscleParams,
    pub damping_alpha_per_s: f64,
    pub hourglass_coefficient: f64,
    pub gravity_m_s2: [f64; 3],
    pub contact: ContactParams,
    pub time_step: TimeStepParams,
    /// Ids of nodes and elements in the mesh file, for messages.
    pub node_ids: Vec<u64>,
    pub element_ids: Vec<u64>,
}

impl Model {
    /// An upper bound of the hourglass modes' share of an element's wave
    /// modulus, Pa: their frequencies are omega^2 = lambda(K_hg) |gamma|^2 / m
    /// <= c_hg (32/5) mu sum |B|^2 / (8 rho), below this modulus in the
    /// volumetric bound 8 c^2 sum |B|^2.
    pub fn hourglass_coefficient_mu(&self) -> f64 {
        self.hourglass_coefficient * HOURGLASS_BENDING_FACTOR * self.tissue.shear_modulus_pa() / 8.0
    }

    /// Builds the model, checking every parameter and name.
    pub fn new(mesh: &Mesh, config: &ModelConfig) -> Result<Model, crate::Error> {
        config.tissue.validate()?;
        config.muscle.validate()?;
        let invalid = |m: String| SolverError::Config(m);
        if !(config.damping_alpha_per_s >= 0.0 && config.damping_alpha_per_s.is_finite()) {
            return Err(invalid(format!(
                "damping alpha {} must be >= 0",
                config.damping_alpha_per_s
            ))
            .into());
        }
        if !(config.hourglass_coefficient >= 0.0 && config.hourglass_coefficient <= 10.0) {
            return Err(invalid(format!(
                "hourglass coefficient {} must be in [0, 10]",
                config.hourglass_coefficient
            ))
            .into());
        }
        if config.gravity_m_s2.iter().any(|g| !g.is_finite()) {
            return Err(invalid("gravity must be finite".into()).into());
        }
        let ts = config.time_step;
        if !(ts.safety > 0.0 && ts.safety <= 1.0) {
            return Err(
                invalid(format!("time step safety {} must be in (0, 1]", ts.safety)).into(),
            );
        }
        if ts.check_interval == 0 {
            return Err(invalid("time step check_interval must be >= 1".into()).into());
        }
        if let Some(dt) = ts.fixed_dt_s {
            if !(dt > 0.0 && dt.is_finite()) {
                return Err(invalid(format!("fixed_dt_s {dt} must be > 0")).into());
            }
        }
        let c = config.contact;
        if !(c.stiffness_factor > 0.0 && c.stiffness_factor <= 1.0) {
            return Err(invalid(format!(
                "contact stiffness_factor {} must be in (0, 1]",
                c.stiffness_factor
            ))
            .into());
        }
        if !(c.grid_spacing_m > 1e-5 && c.grid_spacing_m < 0.05) {
            return Err(invalid(format!(
                "contact grid_spacing_m {} must be in (1e-5, 0.05)",
                c.grid_spacing_m
            ))
            .into());
        }

        if !(c.friction_coefficient >= 0.0 && c.friction_coefficient <= 10.0) {
            return Err(invalid(format!(
                "contact friction_coefficient {} must be in [0, 10]",
                c.friction_coefficient
            ))
            .into());
        }

        let n_nodes = mesh.nodes.len();
        let n_elements = mesh.elements.len();
        let rho = config.tissue.density_kg_m3;
        let mu = config.tissue.shear_modulus_pa();
        let mut mass = vec![0.0; n_nodes];
        let mut gradients = Vec::with_capacity(n_elements);
        let mut hourglass_moments = Vec::with_capacity(n_elements);
        let mut volumes = Vec::with_capacity(n_elements);
        let mut hourglass_stiffness = Vec::with_capacity(n_elements);
        for e in 0..n_elements {
            let x = mesh.element_nodes(e);
            let (b, v) = hex8::uniform_gradient(&x);
            for &n in &mesh.elements[e] {
                mass[n as usize] += rho * v / 8.0;
            }
            gradients.push(b);
            hourglass_moments.push(hex8::hourglass_moments(&x));
            volumes.push(v);
            let mut k = [0.0; 6];
            for ba in &b {
                k[0] += ba[0] * ba[0];
                k[1] += ba[1] * ba[1];
                k[2] += ba[2] * ba[2];
                k[3] += ba[0] * ba[1];
                k[4] += ba[1] * ba[2];
                k[5] += ba[2] * ba[0];
            }
            let scale = config.hourglass_coefficient * HOURGLASS_BENDING_FACTOR * mu * v;
            hourglass_stiffness.push(k.map(|x| x * scale));
        }

        // Activation channels: each muscle set, split by side when paired
        // and side-less. Every scenario entry must address some set.
        let mut channels: Vec<Channel> = Vec::new();
        let mut set_channels: Vec<[u32; 2]> = Vec::new();
        for m in &mesh.muscles {
            if m.name.side.is_some() || m.name.muscle == crate::muscle_names::Muscle::SL {
                let k = channels.len() as u32;
                channels.push(Channel {
                    set: m.name,
                    side: None,
                    curves: vec![],
                });
                set_channels.push([k, k]);
            } else {
                let k = channels.len() as u32;
                channels.push(Channel {
                    set: m.name,
                    side: Some(Side::Left),
                    curves: vec![],
                });
                channels.push(Channel {
                    set: m.name,
                    side: Some(Side::Right),
                    curves: vec![],
                });
                set_channels.push([k, k + 1]);
            }
        }
        if let Err((name, message)) = assign_activations(&mut channels, &config.activations) {
            let message = match message {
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
            return Err(invalid(format!("activation of {name}: {message}")).into());
        }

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
        let mut fibre_offsets = Vec::with_capacity(n_elements + 1);
        let mut fibres = Vec::new();
        fibre_offsets.push(0);
        for list in per_element {
            fibres.extend(list);
            fibre_offsets.push(fibres.len() as u32);
        }

        // Node gather table, in element order so every backend adds in the same order.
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
        let mut node_entries = vec![0u32; 8 * n_elements];
        for (e, conn) in mesh.elements.iter().enumerate() {
            for (a, &n) in conn.iter().enumerate() {
                node_entries[fill[n as usize] as usize] = (e * 8 + a) as u32;
                fill[n as usize] += 1;
            }
        }

        let mut node_constraint = vec![NodeConstraint::default(); n_nodes];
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
        for (k, (name, mask, motion)) in config.prescribed.iter().enumerate() {
            motion
                .validate()
                .map_err(|m| invalid(format!("motion of node set '{name}': {m}")))?;
            for &n in set(name)? {
                let c = &mut node_constraint[n as usize];
                if c.motion_mask != 0 && c.motion != k as u32 {
                    return Err(invalid(format!(
                        "node {} is moved by two prescribed motions (node set '{name}' and an earlier one)",
                        mesh.node_ids[n as usize]
                    ))
                    .into());
                }
                c.motion_mask |= mask & 7;
                c.motion = k as u32;
            }
            prescribed.push(motion.clone());
        }

        let on_surface = surface_nodes(mesh);
        let obstacles = config
            .obstacles
            .iter()
            .map(|o| {
                o.validate(&o.name)?;
                let mut grid = DistanceGrid::build(o, c.grid_spacing_m, 2.0 * c.grid_spacing_m)?;
                grid.friction_coefficient = c.friction_coefficient;
                Ok(grid)
            })
            .collect::<Result<Vec<_>, crate::mesh::MeshError>>()?;

        let prescribed_progress = vec![None; prescribed.len()];
        let mut model = Model {
            prescribed_progress,
            anchors: Default::default(),
            n_nodes,
            n_elements,
            reference_positions: mesh.nodes.clone(),
            mass,
            elements: mesh.elements.clone(),
            gradients,
            hourglass_moments,
            volumes,
            hourglass_stiffness,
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
            on_surface,
            tissue: config.tissue,
            muscle: config.muscle,
            damping_alpha_per_s: config.damping_alpha_per_s,
            hourglass_coefficient: config.hourglass_coefficient,
            node_ids: mesh.node_ids.clone(),
            element_ids: mesh.element_ids.clone(),
            gravity_m_s2: config.gravity_m_s2,
            contact: c,
            time_step: ts,
        };
        if !config.anchors.is_empty() {
            model.set_anchors(mesh, &config.anchors)?;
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
        if k >= self.prescribed.len() {
            return Err(SolverError::Config(format!(
                "prescribed motion {k} does not exist (the model has {})",
                self.prescribed.len()
            )));
        }
        history
            .validate()
            .map_err(|m| SolverError::Config(format!("progress history of motion {k}: {m}")))?;
        self.prescribed_progress[k] = Some(history);
        Ok(())
    }

    /// Sets the Coulomb friction coefficient of the obstacle named `name`
    /// (see [`crate::solver::contact`]).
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
        match &self.prescribed_progress[k] {
            Some(h) => self.prescribed[k].displacement_at_progress(x, h.at(t)),
            None => self.prescribed[k].displacement(x, t),
        }
    }

    /// Floats of viscoelastic internal variables per element (0 when the
    /// tissue has no Prony terms).
    pub fn history_stride(&self) -> usize {
        if self.tissue.prony.is_active() {
            crate::material::viscoelastic::HISTORY_STRIDE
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
