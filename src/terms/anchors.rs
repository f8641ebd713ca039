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
//! and force-velocity curves of [`crate::terms::fibre`] with the run's
//! [`FibreParams`](crate::terms::fibre::FibreParams) (the rest posture at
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
//! anchor is, which node set it pulls, F_max; [`crate::mesh::AnchorSpec`]);
//! `model::Model::set_anchors`
//! resolves a list of them into an [`AnchorTable`]: the anchors, and a flat
//! per-node table of (anchor index, force share, rest length) entries that
//! the node pass reads (`node_update`, the term `anchor_force`).

//!
//! The WGSL twin is `shaders/terms/anchors.wgsl`.

use super::fibre::{self, FibreParams};
pub use crate::mesh::AnchorSpec;
use crate::muscle_names::MuscleName;

/// One resolved anchor.
#[derive(Clone, Debug, PartialEq)]
pub struct Anchor {
    pub muscle: MuscleName,
    pub position_m: [f64; 3],
    /// The activation channel (index into the model's channels).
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

/// The force of the anchors of `table` on node `n` (reference positions
/// `reference`) at displacement `u_n` and half-step velocity `v_n`, N, with the
/// activation of each channel given by `activation` (at the time of the
/// element pass, t(n)).
/// Term `anchor_force` of the pass `node_update`.
#[inline(always)]
pub fn anchor_force(
    table: &AnchorTable,
    fibre: &FibreParams,
    reference: &[[f64; 3]],
    n: usize,
    u_n: [f64; 3],
    v_n: [f64; 3],
    activation: impl Fn(u32) -> f64,
) -> [f64; 3] {
    let mut f = [0.0; 3];
    let entries = table.node_entries(n);
    if entries.is_empty() {
        return f;
    }
    let x0 = reference[n];
    let x = [x0[0] + u_n[0], x0[1] + u_n[1], x0[2] + u_n[2]];
    for e in entries {
        let anchor = &table.anchors[e.anchor as usize];
        let a = activation(anchor.channel);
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
            * fibre::force_length(fibre, l / e.rest_length_m)
            * fibre::force_velocity(fibre, rate / e.rest_length_m);
        let s = tension / l;
        f[0] += s * d[0];
        f[1] += s * d[1];
        f[2] += s * d[2];
    }
    f
}
