//! External muscle anchors: the extrinsic part of a muscle whose origin is a
//! fixed point outside the mesh (the styloid process for the styloglossus),
//! modelled as a Hill-type point-to-point actuator from that point to a set
//! of insertion nodes, as ArtiSynth models the extrinsic tongue muscles
//! (Buchaillard et al. 2009: each styloglossus fibre ends on a styloid
//! anchor point that is not a tongue node).
//!
//! Fibre stress inside the elements of a muscle set pulls tissue toward
//! other tissue; it cannot pull the tongue toward a bone that is not part of
//! the mesh. An anchor adds that pull as an external nodal force.
//!
//! # The force
//!
//! Anchor A (fixed point, m) of maximal force F_max (N) is spread over its
//! insertion nodes i with shares w_i proportional to their lumped masses
//! (sum w_i = 1, so the distribution does not depend on how finely the
//! insertion is meshed). Each insertion node is pulled by its own strand,
//! of current length l_i = |A - x_i| and rest length L_i = |A - X_i|, along
//! the unit vector toward the anchor:
//!
//! f_i = w_i F_max a(t) fL(l_i / L_i) fV(ldot_i / L_i) (A - x_i) / l_i,
//!
//! with a(t) the activation of the muscle's channel (the same channel that
//! drives its fibres in the elements), fL and fV the active force-length
//! and force-velocity curves of [`crate::material::muscle`] with the run's
//! [`MuscleParams`](crate::material::MuscleParams) (the rest posture at
//! optimal length, as for the fibres), and ldot_i = (x_i - A) . v_i / l_i
//! the strand's lengthening rate from the node's half-step velocity
//! v(n - 1/2). The strand's passive elasticity is not modelled (the force
//! is zero at zero activation). The power of the actuator is
//! sum_i f_i . v_i = -sum_i F_i ldot_i: the work the muscle does equals its
//! tension times its shortening.
//!
//! # Data
//!
//! [`AnchorSpec`] is the mesh-level description (which muscle, where the
//! anchor is, which node set it pulls, F_max); [`Model::set_anchors`]
//! resolves a list of them into an [`AnchorTable`]: the anchors, and a flat
//! per-node table of (anchor index, force share, rest length) entries that
//! the node pass reads (`node_update`, the term `anchor_force`).

use super::{Model, SolverError};
use crate::material::muscle;
use crate::mesh::Mesh;
use crate::muscle_names::{MuscleName, Side};

/// An external origin of a muscle, as a mesh or scenario describes it.
#[derive(Clone, Debug, PartialEq)]
pub struct AnchorSpec {
    /// The muscle whose activation drives the anchor: a set of the mesh,
    /// with a side for a paired set (`STY_L`). A side-less name of a paired
    /// set takes the channel of the anchor's side (y >= 0: left), as the
    /// fibres of an element take the side of its centroid.
    pub muscle: MuscleName,
    /// The fixed anchor point, m, in the mesh's frame.
    pub position_m: [f64; 3],
    /// The node set of the mesh that holds the insertion nodes.
    pub node_set: String,
    /// Maximal (tetanic, optimal-length) force of this anchor, N.
    pub max_force_n: f64,
}

/// One resolved anchor.
#[derive(Clone, Debug, PartialEq)]
pub struct Anchor {
    pub muscle: MuscleName,
    pub position_m: [f64; 3],
    /// The activation channel (index into [`Model::channels`]).
    pub channel: u32,
    pub max_force_n: f64,
}

/// One strand of an anchor on one node.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnchorEntry {
    /// Index into [`AnchorTable::anchors`].
    pub anchor: u32,
    /// w_i F_max, N.
    pub max_force_n: f64,
    /// L_i = |A - X_i|, m.
    pub rest_length_m: f64,
}

/// The anchors of a model with their per-node gather table.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AnchorTable {
    pub anchors: Vec<Anchor>,
    /// Entries of node n: `entries[node_offsets[n]..node_offsets[n + 1]]`;
    /// empty when the model has no anchors.
    pub node_offsets: Vec<u32>,
    pub entries: Vec<AnchorEntry>,
}

impl AnchorTable {
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The strands on node `n`.
    #[inline]
    pub fn node_entries(&self, n: usize) -> &[AnchorEntry] {
        if self.node_offsets.is_empty() {
            return &[];
        }
        &self.entries[self.node_offsets[n] as usize..self.node_offsets[n + 1] as usize]
    }
}

impl Model {
    /// Resolves `specs` against `mesh` (the mesh this model was built from)
    /// and replaces the model's anchors with them.
    pub fn set_anchors(&mut self, mesh: &Mesh, specs: &[AnchorSpec]) -> Result<(), SolverError> {
        let invalid = |m: String| SolverError::Config(m);
        if mesh.nodes.len() != self.n_nodes {
            return Err(invalid(format!(
                "anchors: the mesh {} has {} nodes, the model {}",
                mesh.source,
                mesh.nodes.len(),
                self.n_nodes
            )));
        }
        let mut anchors = Vec::with_capacity(specs.len());
        let mut per_node: Vec<Vec<AnchorEntry>> = vec![vec![]; self.n_nodes];
        for (k, spec) in specs.iter().enumerate() {
            let what = format!("anchor {k} ({} at {:?} m)", spec.muscle, spec.position_m);
            if !(spec.max_force_n >= 0.0 && spec.max_force_n <= 1e4) {
                return Err(invalid(format!(
                    "{what}: max_force_n {} must be in [0, 10000] N",
                    spec.max_force_n
                )));
            }
            if spec.position_m.iter().any(|c| !c.is_finite()) {
                return Err(invalid(format!("{what}: the position must be finite")));
            }
            let channel = anchor_channel(self, spec).ok_or_else(|| {
                invalid(format!(
                    "{what}: the model has no muscle set for {} (it has: {})",
                    spec.muscle,
                    self.muscle_sets
                        .iter()
                        .map(|(n, _)| n.to_string())
                        .collect::<Vec<_>>()
                        .join(" ")
                ))
            })?;
            let nodes = mesh.node_sets.get(&spec.node_set).ok_or_else(|| {
                invalid(format!(
                    "{what}: node set '{}' is not in the mesh {} (it has: {})",
                    spec.node_set,
                    mesh.source,
                    mesh.node_sets.keys().cloned().collect::<Vec<_>>().join(" ")
                ))
            })?;
            if nodes.is_empty() {
                return Err(invalid(format!(
                    "{what}: node set '{}' is empty",
                    spec.node_set
                )));
            }
            let total_mass: f64 = nodes.iter().map(|&n| self.mass[n as usize]).sum();
            for &n in nodes {
                let x = self.reference_positions[n as usize];
                let rest = dist(spec.position_m, x);
                if !(rest > 1e-6) {
                    return Err(invalid(format!(
                        "{what}: node {} lies on the anchor",
                        self.node_ids[n as usize]
                    )));
                }
                per_node[n as usize].push(AnchorEntry {
                    anchor: k as u32,
                    max_force_n: spec.max_force_n * self.mass[n as usize] / total_mass,
                    rest_length_m: rest,
                });
            }
            anchors.push(Anchor {
                muscle: spec.muscle,
                position_m: spec.position_m,
                channel,
                max_force_n: spec.max_force_n,
            });
        }
        let mut table = AnchorTable {
            anchors,
            node_offsets: Vec::new(),
            entries: Vec::new(),
        };
        if !specs.is_empty() {
            table.node_offsets.reserve(self.n_nodes + 1);
            table.node_offsets.push(0);
            for list in per_node {
                table.entries.extend(list);
                table.node_offsets.push(table.entries.len() as u32);
            }
        }
        self.anchors = table;
        Ok(())
    }

    /// Activation of channel `c` at time t (as [`Model::activations_at`]).
    #[inline]
    pub fn channel_activation(&self, c: usize, t: f64) -> f64 {
        self.channels[c]
            .curves
            .iter()
            .map(|k| k.at(t))
            .sum::<f64>()
            .min(1.0)
    }
}

/// The channel that drives an anchor: see [`AnchorSpec::muscle`].
fn anchor_channel(model: &Model, spec: &AnchorSpec) -> Option<u32> {
    let want_side = match spec.muscle.side {
        Some(s) => s,
        None if spec.position_m[1] >= 0.0 => Side::Left,
        None => Side::Right,
    };
    model
        .channels
        .iter()
        .position(|ch| {
            spec.muscle.addresses(&ch.set)
                && match ch.side {
                    Some(s) => s == want_side,
                    None => true,
                }
        })
        .map(|c| c as u32)
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
}

/// The force of the anchors on node `n` at displacement `u_n` and half-step
/// velocity `v_n`, at time `t` (the time of the element pass, t(n)), N.
/// Term `anchor_force` of the pass `node_update`.
#[inline(always)]
pub fn anchor_force(model: &Model, n: usize, u_n: [f64; 3], v_n: [f64; 3], t: f64) -> [f64; 3] {
    let mut f = [0.0; 3];
    let entries = model.anchors.node_entries(n);
    if entries.is_empty() {
        return f;
    }
    let x0 = model.reference_positions[n];
    let x = [x0[0] + u_n[0], x0[1] + u_n[1], x0[2] + u_n[2]];
    for e in entries {
        let anchor = &model.anchors.anchors[e.anchor as usize];
        let a = model.channel_activation(anchor.channel as usize, t);
        if a <= 0.0 {
            continue;
        }
        let p = anchor.position_m;
        let d = [p[0] - x[0], p[1] - x[1], p[2] - x[2]];
        let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        if !(l > 0.0) {
            continue;
        }
        // Lengthening rate of the strand: -(d / l) . v.
        let rate = -(d[0] * v_n[0] + d[1] * v_n[1] + d[2] * v_n[2]) / l;
        let tension = e.max_force_n
            * a
            * muscle::force_length(&model.muscle, l / e.rest_length_m)
            * muscle::force_velocity(&model.muscle, rate / e.rest_length_m);
        let s = tension / l;
        f[0] += s * d[0];
        f[1] += s * d[1];
        f[2] += s * d[2];
    }
    f
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::MuscleParams;
    use crate::mesh::MuscleSet;
    use crate::muscle_names::Muscle;
    use crate::solver::control::ActivationCurve;
    use crate::solver::{ModelConfig, Simulation};
    use std::collections::BTreeMap;

    /// A 1 cm cube with an STY set (a fibre along x) and a node set per corner.
    fn cube() -> Mesh {
        let h = 0.01;
        let mut nodes = Vec::new();
        for k in 0..2 {
            for j in 0..2 {
                for i in 0..2 {
                    nodes.push([i as f64 * h, j as f64 * h, k as f64 * h]);
                }
            }
        }
        let mut node_sets = BTreeMap::new();
        node_sets.insert("all".to_string(), (0..8).collect());
        node_sets.insert("corner".to_string(), vec![7]);
        Mesh {
            source: "test:cube".into(),
            nodes,
            node_ids: (1..=8).collect(),
            elements: vec![[0, 1, 3, 2, 4, 5, 7, 6]],
            element_ids: vec![1],
            node_sets,
            muscles: vec![MuscleSet {
                name: MuscleName {
                    muscle: Muscle::STY,
                    side: None,
                },
                elements: vec![0],
                fibres: vec![[1.0, 0.0, 0.0]],
            }],
        }
    }

    fn model(mesh: &Mesh, level: f64, name: &str, alpha: f64) -> Model {
        let config = ModelConfig {
            damping_alpha_per_s: alpha,
            activations: vec![(
                MuscleName::parse(name).unwrap(),
                ActivationCurve::Constant {
                    level,
                    start_s: 0.0,
                },
            )],
            ..Default::default()
        };
        Model::new(mesh, &config).unwrap()
    }

    fn spec(set: &str, position_m: [f64; 3], max_force_n: f64) -> AnchorSpec {
        AnchorSpec {
            muscle: MuscleName::parse("STY_L").unwrap(),
            position_m,
            node_set: set.into(),
            max_force_n,
        }
    }

    #[test]
    fn a_node_is_pulled_toward_the_anchor_with_the_hill_force() {
        let mesh = cube();
        let mut m = model(&mesh, 0.3, "STY_L", 20.0);
        let anchor = [-0.03, 0.05, 0.04];
        m.set_anchors(&mesh, &[spec("corner", anchor, 12.0)])
            .unwrap();
        let x0 = m.reference_positions[7];
        let rest = dist(anchor, x0);
        let p = MuscleParams::default();
        // At rest: a F_max fL(1) fV(0) = 0.3 * 12 N, toward the anchor.
        let f = anchor_force(&m, 7, [0.0; 3], [0.0; 3], 0.1);
        let mag = dist(f, [0.0; 3]);
        assert!((mag - 3.6).abs() < 1e-12, "{mag}");
        for i in 0..3 {
            assert!((f[i] / mag - (anchor[i] - x0[i]) / rest).abs() < 1e-12);
        }
        // Stretched by 20 %: fL(1.2) = 1 - 4 (0.2)^2 = 0.84; moving away
        // from the anchor (lengthening) at v: fV > 1.
        let away = [
            -(anchor[0] - x0[0]) / rest,
            -(anchor[1] - x0[1]) / rest,
            -(anchor[2] - x0[2]) / rest,
        ];
        let u = away.map(|c| c * 0.2 * rest);
        let v = away.map(|c| c * 0.05);
        let f = anchor_force(&m, 7, u, v, 0.1);
        let want = 3.6 * muscle::force_length(&p, 1.2) * muscle::force_velocity(&p, 0.05 / rest);
        assert!((dist(f, [0.0; 3]) - want).abs() < 1e-12 * want);
        assert!((muscle::force_length(&p, 1.2) - 0.84).abs() < 1e-12);
        // Other nodes feel nothing; no activation, no force.
        assert_eq!(anchor_force(&m, 0, [0.0; 3], [0.0; 3], 0.1), [0.0; 3]);
        let mut idle = model(&mesh, 0.0, "STY_L", 20.0);
        idle.set_anchors(&mesh, &[spec("corner", anchor, 12.0)])
            .unwrap();
        assert_eq!(anchor_force(&idle, 7, [0.0; 3], [0.0; 3], 0.1), [0.0; 3]);
    }

    #[test]
    fn shares_follow_the_lumped_mass_and_sum_to_the_maximal_force() {
        let mesh = cube();
        let mut m = model(&mesh, 1.0, "STY", 20.0);
        m.set_anchors(&mesh, &[spec("all", [0.0, 0.0, 2.0], 10.0)])
            .unwrap();
        let total: f64 = m.anchors.entries.iter().map(|e| e.max_force_n).sum();
        assert!((total - 10.0).abs() < 1e-12);
        assert_eq!(m.anchors.entries.len(), 8);
        assert_eq!(m.anchors.node_offsets.len(), 9);
    }

    #[test]
    fn the_anchor_takes_its_side_channel() {
        let mesh = cube();
        // STY is side-less in the mesh: channels STY left and right.
        let m = model(&mesh, 0.5, "STY_R", 20.0);
        let mut left = m.clone();
        left.set_anchors(&mesh, &[spec("corner", [0.0, 0.05, 0.0], 1.0)])
            .unwrap();
        assert_eq!(anchor_force(&left, 7, [0.0; 3], [0.0; 3], 0.0), [0.0; 3]);
        let mut right = m.clone();
        let mut s = spec("corner", [0.0, -0.05, 0.0], 1.0);
        s.muscle = MuscleName::parse("STY").unwrap();
        right.set_anchors(&mesh, &[s]).unwrap();
        let f = anchor_force(&right, 7, [0.0; 3], [0.0; 3], 0.0);
        assert!((dist(f, [0.0; 3]) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn bad_anchors_are_refused_with_their_name() {
        let mesh = cube();
        let mut m = model(&mesh, 0.5, "STY", 20.0);
        let e = m
            .set_anchors(&mesh, &[spec("nowhere", [0.0, 0.0, 1.0], 1.0)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("nowhere") && e.contains("corner"), "{e}");
        let e = m
            .set_anchors(&mesh, &[spec("corner", [0.0, 0.0, 1.0], -1.0)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("max_force_n"), "{e}");
        let mut s = spec("corner", [0.0, 0.0, 1.0], 1.0);
        s.muscle = MuscleName::parse("GGP").unwrap();
        let e = m.set_anchors(&mesh, &[s]).unwrap_err().to_string();
        assert!(e.contains("GGP") && e.contains("STY"), "{e}");
        let e = m
            .set_anchors(&mesh, &[spec("corner", [0.01, 0.01, 0.01], 1.0)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("lies on the anchor"), "{e}");
    }

    #[test]
    fn power_is_tension_times_shortening() {
        let mesh = cube();
        let mut m = model(&mesh, 0.7, "STY_L", 20.0);
        let anchor = [0.02, 0.04, 0.06];
        m.set_anchors(&mesh, &[spec("all", anchor, 5.0)]).unwrap();
        let u = [0.001, -0.0005, 0.0007];
        let v = [0.01, 0.02, -0.015];
        let mut power = 0.0;
        let mut fd = 0.0;
        for n in 0..8 {
            let f = anchor_force(&m, n, u, v, 0.0);
            power += f[0] * v[0] + f[1] * v[1] + f[2] * v[2];
            // Tension times the shortening rate, by central differences.
            let x0 = m.reference_positions[n];
            let x = |h: f64| [0, 1, 2].map(|i| x0[i] + u[i] + h * v[i]);
            let h = 1e-7;
            let ldot = (dist(anchor, x(h)) - dist(anchor, x(-h))) / (2.0 * h);
            fd -= dist(f, [0.0; 3]) * ldot;
        }
        assert!((power - fd).abs() < 1e-7 * fd.abs(), "{power} vs {fd}");
    }

    /// The node pass applies the anchors: a free cube pulled by a distant
    /// anchor on all its nodes accelerates at F / M, and with damping off
    /// its kinetic energy is the work F d the anchor did.
    #[test]
    fn the_node_pass_applies_the_anchor_force() {
        let mut mesh = cube();
        mesh.muscles[0].fibres = vec![[0.0, 0.0, 1.0]];
        // Fast fibres (v_max = 1000 /s) and an anchor 100 m above: the
        // strands stay parallel, at optimal length, and fV = 1 to 1e-4.
        let config = ModelConfig {
            damping_alpha_per_s: 0.0,
            // sigma_max = 0: the cube's own STY fibres stay slack.
            muscle: MuscleParams {
                sigma_max_pa: 0.0,
                vmax_per_s: 1e3,
                ..Default::default()
            },
            activations: vec![(
                MuscleName::parse("STY").unwrap(),
                ActivationCurve::Constant {
                    level: 0.1,
                    start_s: 0.0,
                },
            )],
            ..Default::default()
        };
        let mut m = Model::new(&mesh, &config).unwrap();
        let anchor = [0.005, 0.005, 100.0];
        m.set_anchors(&mesh, &[spec("all", anchor, 2.0)]).unwrap();
        let mass = m.total_mass();
        let mut sim = Simulation::new(m).unwrap();
        sim.advance_to(0.01).unwrap();
        let t = sim.state.time;
        let force = 0.1 * 2.0;
        let uz: f64 = (0..8)
            .map(|n| sim.state.u[n][2] * sim.model.mass[n])
            .sum::<f64>()
            / mass;
        let want = 0.5 * force / mass * t * t;
        assert!((uz - want).abs() < 2e-3 * want, "{uz} vs {want}");
        // Kinetic energy from the half-step velocities v(n - 1/2), which
        // central differences make exact for a constant force: it is the
        // work done up to t - dt/2.
        let dt = sim.state.dt_previous;
        let kinetic: f64 = (0..8)
            .map(|n| {
                let v = sim.state.v[n];
                0.5 * sim.model.mass[n] * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
            })
            .sum();
        let work = force * 0.5 * force / mass * (t - 0.5 * dt) * (t - 0.5 * dt);
        let strain = sim.energies().strain_j;
        assert!(strain < 1e-6 * work, "{strain} vs {work}");
        assert!((kinetic - work).abs() < 1e-3 * work, "{kinetic} vs {work}");
    }
}
