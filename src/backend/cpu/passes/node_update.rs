//! Pass `node_update` (twin of `shaders/passes/node_update.wgsl`).
//!
//! For node n with lumped mass m, at step n -> n + 1:
//!
//! f = sum over (e, a) of n of f_e,a  +  m g  +  sum_obstacles k_c (-d) grad d / |grad d|
//!     +  sum over the anchor strands of n of F_i (A - x) / |A - x|
//!        (`anchor_force`, see [`crate::terms::anchors`]; activation at t(n))
//!     +  sum_obstacles f_t  (Coulomb friction, `friction_force`, see
//!        [`crate::terms::contact`]; updates the node's stick anchors)
//! v(n+1/2) = [(1 - alpha D/2) v(n-1/2) + D f / m] / (1 + alpha D/2)
//!          = keep v(n-1/2) + gain f / m,
//! u(n+1)   = u(n) + dt v(n+1/2),
//!
//! with dt = t(n+1) - t(n) and D = (dt(n-1/2) + dt) / 2 the step between
//! the half-step velocities (D = dt / 2 at the first step, from rest).
//! Fixed components keep u = 0, v = 0; prescribed components take their
//! motion's displacement at t(n+1), v = (u(n+1) - u(n)) / dt. The damping work alpha m |v(n)|^2 D, with v(n)
//! the mean of the half-step velocities, is added to the node's tally.
//!
//! The pass also finds the largest |u(n+1)| (and its node) as it writes
//! the new displacements ([`LargestDisplacement`]), the run's peak without
//! a pass of its own. The WGSL pass does not: the GPU's peak is taken from
//! the displacements read back between blocks of steps.

use crate::geometry::RigidPose;
use crate::model::state::LargestDisplacement;
use crate::model::Model;
use crate::terms::anchors::anchor_force;
use rayon::prelude::*;

/// Uniform inputs of one node update.
#[derive(Clone, Copy, Debug)]
pub struct NodeStep {
    /// t(n), s: the activation of the anchors' strands. Given, not
    /// recomputed as t(n+1) - dt, which can round below t(n), into the
    /// segment of a piecewise activation before a knot at t(n).
    pub time: f64,
    /// t(n+1), s.
    pub time_next: f64,
    /// dt = t(n+1) - t(n), s.
    pub dt: f64,
    /// D, s.
    pub dt_velocity: f64,
}

/// A node whose velocity or displacement stopped being finite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DivergedNode {
    pub node: usize,
}

/// Gathered element force on node `n`.
#[inline(always)]
pub fn gather_force(model: &Model, forces: &[[[f64; 3]; 8]], n: usize) -> [f64; 3] {
    let mut f = [0.0; 3];
    let lo = model.node_offsets[n] as usize;
    let hi = model.node_offsets[n + 1] as usize;
    // Entry e * 8 + a is corner a of element e: its place in the forces
    // read as one run of corners.
    let corners = forces.as_flattened();
    for &entry in &model.node_entries[lo..hi] {
        let fe = corners[entry as usize];
        f[0] += fe[0];
        f[1] += fe[1];
        f[2] += fe[2];
    }
    f
}

/// The pull of the model's external muscle anchors on node `n` at
/// displacement `u_n` and half-step velocity `v_n`, activation at `t`
/// ([`anchor_force`]).
#[inline(always)]
pub fn model_anchor_force(
    model: &Model,
    n: usize,
    u_n: [f64; 3],
    v_n: [f64; 3],
    t: f64,
) -> [f64; 3] {
    anchor_force(
        &model.anchors,
        &model.fibre,
        &model.reference_positions,
        n,
        u_n,
        v_n,
        |c| model.channel_activation(c as usize, t),
    )
}

/// External (gravity and contact) force on node `n` at displacement `u_n`,
/// and its contact penalty energy, the obstacles at `poses` (one per
/// obstacle, None where it stands still; empty: none moves). Only surface
/// nodes are tested for contact.
#[inline(always)]
pub fn external_force(
    model: &Model,
    contact_stiffness: &[f64],
    poses: &[Option<RigidPose>],
    n: usize,
    u_n: [f64; 3],
) -> ([f64; 3], f64) {
    let m = model.mass[n];
    let g = model.solver.gravity_m_s2;
    let mut f = [m * g[0], m * g[1], m * g[2]];
    let mut energy = 0.0;
    if model.on_surface[n] && !model.obstacles.is_empty() {
        let x0 = model.reference_positions[n];
        let x = [x0[0] + u_n[0], x0[1] + u_n[1], x0[2] + u_n[2]];
        for (o, grid) in model.obstacles.iter().enumerate() {
            let pose = poses.get(o).and_then(|p| p.as_ref());
            let (fc, ec) = grid.penalty_force_at(pose, x, contact_stiffness[n]);
            f[0] += fc[0];
            f[1] += fc[1];
            f[2] += fc[2];
            energy += ec;
        }
    }
    (f, energy)
}

/// Coulomb friction force on node `n` at displacement `u_n`, summed over
/// the frictional obstacles at `poses` (as [`external_force`]), updating
/// the node's stick anchors `stick` (one per obstacle). Only surface nodes
/// are tested.
#[inline]
pub fn friction_force(
    model: &Model,
    contact_stiffness: &[f64],
    poses: &[Option<RigidPose>],
    n: usize,
    u_n: [f64; 3],
    stick: &mut [[f64; 3]],
) -> [f64; 3] {
    let mut f = [0.0; 3];
    if model.on_surface[n] {
        let x0 = model.reference_positions[n];
        let x = [x0[0] + u_n[0], x0[1] + u_n[1], x0[2] + u_n[2]];
        for (o, (grid, a)) in model.obstacles.iter().zip(stick.iter_mut()).enumerate() {
            let pose = poses.get(o).and_then(|p| p.as_ref());
            let ft = grid.friction_force_at(pose, x, x0, u_n, contact_stiffness[n], a);
            f = [f[0] + ft[0], f[1] + ft[1], f[2] + ft[2]];
        }
    }
    f
}

/// Runs the pass over all nodes in parallel (frictional obstacles start
/// with no stick anchors: see [`node_update_with_friction`]).
#[allow(clippy::too_many_arguments)]
pub fn node_update(
    model: &Model,
    step: NodeStep,
    forces: &[[[f64; 3]; 8]],
    contact_stiffness: &[f64],
    u: &mut [[f64; 3]],
    v: &mut [[f64; 3]],
    damping_work: &mut [f64],
) -> Result<LargestDisplacement, DivergedNode> {
    let mut stick = vec![[f64::NAN; 3]; u.len() * model.obstacles.len().max(1)];
    node_update_with_friction(
        model,
        step,
        forces,
        contact_stiffness,
        u,
        v,
        damping_work,
        &mut stick,
    )
}

/// The update's constants over one pass: the step and the two factors
/// of v(n+1/2) = keep v(n-1/2) + gain f / m, the same for every node (one
/// division per pass, not three per node).
#[derive(Clone, Debug)]
pub struct NodeFactors {
    pub step: NodeStep,
    /// (1 - alpha D/2) / (1 + alpha D/2).
    pub keep: f64,
    /// D / (1 + alpha D/2), s.
    pub gain: f64,
    /// alpha, 1/s.
    pub alpha: f64,
    /// Whether any obstacle has friction.
    pub friction: bool,
    /// Where each moving obstacle stands during the step (at t(n+1), as the
    /// prescribed nodes); empty when none moves.
    pub poses: Vec<Option<RigidPose>>,
}

impl NodeFactors {
    pub fn new(model: &Model, step: NodeStep) -> NodeFactors {
        let alpha = model.solver.damping_alpha_per_s;
        let d = step.dt_velocity;
        NodeFactors {
            step,
            keep: (1.0 - 0.5 * alpha * d) / (1.0 + 0.5 * alpha * d),
            gain: d / (1.0 + 0.5 * alpha * d),
            alpha,
            friction: model.has_friction(),
            poses: if model.obstacles.iter().any(|g| g.motion.is_some()) {
                model.obstacle_poses(step.time_next)
            } else {
                Vec::new()
            },
        }
    }
}

/// The update of node `n`: its displacement `un`, velocity `vn`, damping
/// tally `wn` and stick anchors `an` (max(1, obstacles) of them), from the
/// element forces `forces`. Returns false when the new state is not finite.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn update_node(
    model: &Model,
    k: &NodeFactors,
    forces: &[[[f64; 3]; 8]],
    contact_stiffness: &[f64],
    n: usize,
    un: &mut [f64; 3],
    vn: &mut [f64; 3],
    wn: &mut f64,
    an: &mut [[f64; 3]],
) -> bool {
    let step = k.step;
    let c = model.node_constraint[n];
    let fi = gather_force(model, forces, n);
    let (mut fe, _) = external_force(model, contact_stiffness, &k.poses, n, *un);
    let fa = model_anchor_force(model, n, *un, *vn, step.time);
    fe = [fe[0] + fa[0], fe[1] + fa[1], fe[2] + fa[2]];
    if k.friction {
        let ff = friction_force(model, contact_stiffness, &k.poses, n, *un, an);
        fe = [fe[0] + ff[0], fe[1] + ff[1], fe[2] + ff[2]];
    }
    let prescribed = if c.motion_mask != 0 {
        model.prescribed_displacement(
            c.motion as usize,
            model.reference_positions[n],
            step.time_next,
        )
    } else {
        [0.0; 3]
    };
    let inv_m = 1.0 / model.mass[n];
    let mut v2 = 0.0;
    for i in 0..3 {
        let bit = 1u8 << i;
        if c.motion_mask & bit != 0 {
            vn[i] = (prescribed[i] - un[i]) / step.dt;
            un[i] = prescribed[i];
        } else if c.fixed_mask & bit != 0 {
            un[i] = 0.0;
            vn[i] = 0.0;
        } else {
            let old = vn[i];
            let new = k.keep * old + k.gain * ((fi[i] + fe[i]) * inv_m);
            let mean = 0.5 * (old + new);
            v2 += mean * mean;
            vn[i] = new;
            un[i] += step.dt * new;
        }
    }
    *wn += k.alpha * model.mass[n] * v2 * step.dt_velocity;
    un.iter().chain(vn.iter()).all(|x| x.is_finite())
}

/// The pass over the nodes `lo .. lo + u.len()` (`v`, `damping_work` the
/// same range, `stick` its anchors): their largest new displacement, or
/// the lowest node whose state stopped being finite (the others still
/// updated). The work item of the stepping team ([`super::team`]) and of
/// [`node_update_with_friction`].
#[allow(clippy::too_many_arguments)]
pub fn node_update_range(
    model: &Model,
    k: &NodeFactors,
    forces: &[[[f64; 3]; 8]],
    contact_stiffness: &[f64],
    lo: usize,
    u: &mut [[f64; 3]],
    v: &mut [[f64; 3]],
    damping_work: &mut [f64],
    stick: &mut [[f64; 3]],
) -> Result<LargestDisplacement, DivergedNode> {
    let per = model.obstacles.len().max(1);
    let mut bad = None;
    let mut largest = LargestDisplacement::default();
    for (i, (((un, vn), wn), an)) in u
        .iter_mut()
        .zip(v.iter_mut())
        .zip(damping_work.iter_mut())
        .zip(stick.chunks_mut(per))
        .enumerate()
    {
        let n = lo + i;
        if !update_node(model, k, forces, contact_stiffness, n, un, vn, wn, an) && bad.is_none() {
            bad = Some(DivergedNode { node: n });
        }
        largest.consider(n, un);
    }
    match bad {
        Some(b) => Err(b),
        None => Ok(largest),
    }
}

/// Two items' outcomes as one: the lower diverged node, else the larger
/// displacement (the same whatever the order).
pub fn merge_node_outcomes(
    a: Result<LargestDisplacement, DivergedNode>,
    b: Result<LargestDisplacement, DivergedNode>,
) -> Result<LargestDisplacement, DivergedNode> {
    match (a, b) {
        (Err(x), Err(y)) => Err(if y.node < x.node { y } else { x }),
        (Err(x), Ok(_)) | (Ok(_), Err(x)) => Err(x),
        (Ok(x), Ok(y)) => Ok(x.merge(y)),
    }
}

/// Nodes per work item of the parallel pass.
const NODE_CHUNK: usize = 512;

/// Runs the pass over all nodes in parallel; `stick` holds the stick
/// anchors, max(1, obstacles) per node (NaN: not in contact), and is
/// updated by each node's own update. Returns the largest new
/// displacement, or the lowest-numbered diverged node (deterministic
/// whatever the threads).
#[allow(clippy::too_many_arguments)]
pub fn node_update_with_friction(
    model: &Model,
    step: NodeStep,
    forces: &[[[f64; 3]; 8]],
    contact_stiffness: &[f64],
    u: &mut [[f64; 3]],
    v: &mut [[f64; 3]],
    damping_work: &mut [f64],
    stick: &mut [[f64; 3]],
) -> Result<LargestDisplacement, DivergedNode> {
    let k = NodeFactors::new(model, step);
    let per = model.obstacles.len().max(1);
    assert_eq!(
        stick.len(),
        u.len() * per,
        "stick anchors: max(1, obstacles) per node"
    );
    type Item<'a> = (
        usize,
        (
            ((&'a mut [[f64; 3]], &'a mut [[f64; 3]]), &'a mut [f64]),
            &'a mut [[f64; 3]],
        ),
    );
    let pass = |(i, (((un, vn), wn), an)): Item| {
        node_update_range(
            model,
            &k,
            forces,
            contact_stiffness,
            i * NODE_CHUNK,
            un,
            vn,
            wn,
            an,
        )
    };
    let none = Ok(LargestDisplacement::default());
    if crate::backend::cpu::parallel(u.len()) {
        u.par_chunks_mut(NODE_CHUNK)
            .zip(v.par_chunks_mut(NODE_CHUNK))
            .zip(damping_work.par_chunks_mut(NODE_CHUNK))
            .zip(stick.par_chunks_mut(NODE_CHUNK * per))
            .enumerate()
            .map(pass)
            .reduce(|| none, merge_node_outcomes)
    } else {
        u.chunks_mut(NODE_CHUNK)
            .zip(v.chunks_mut(NODE_CHUNK))
            .zip(damping_work.chunks_mut(NODE_CHUNK))
            .zip(stick.chunks_mut(NODE_CHUNK * per))
            .enumerate()
            .map(pass)
            .fold(none, merge_node_outcomes)
    }
}
