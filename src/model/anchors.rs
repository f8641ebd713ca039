//! Resolving external muscle origins ([`AnchorSpec`]) against a model: the
//! channel each anchor takes, and the per-node strand table that the term
//! [`crate::terms::anchors::anchor_force`] reads.

use super::{Model, SolverError};
use crate::mesh::{AnchorSpec, Mesh};
use crate::muscle_names::Side;
use crate::terms::anchors::{Anchor, AnchorEntry, AnchorTable};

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
