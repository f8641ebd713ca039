// Pass node_update (twin of src/backend/cpu/passes/node_update.rs), for every node n
// and pattern b of a chunk, at step n -> n + 1:
//
// f = sum over (e, a) of n of f_e,a (in the fixed order of the gather table)
//     + m g + sum_obstacles k_c (-d) grad d / |grad d|
//     + sum over the anchor strands of n of F_i (A - x) / |A - x|
//       (anchor_force, terms/anchors.wgsl; activation at t(n))
//     + sum_obstacles f_t (Coulomb friction, friction_force of
//       terms/contact.wgsl; updates the node's stick anchors),
// v(n+1/2) = [(1 - alpha D/2) v(n-1/2) + D f / m] / (1 + alpha D/2)
//          = keep v(n-1/2) + gain f / m,
// u(n+1)   = u(n) + dt v(n+1/2)   (Kahan-compensated in f32),
//
// fixed components keep u = 0, v = 0; prescribed components take their
// motion's displacement at t(n+1), v = (u(n+1) - u(n)) / dt. A non-finite
// result marks the pattern diverged at this step.

@compute @workgroup_size(64)
fn node_update(@builtin(global_invocation_id) gid: vec3<u32>) {
    let n = gid.x;
    let b = gid.y;
    if (n >= model.n_nodes || b >= model.batch) {
        return;
    }
    if (pattern_failed(b)) {
        return;
    }
    let nd = nodes[n];
    var fi = vec3<f32>(0.0);
    let fbase = b * model.n_elements * 24u;
    for (var k = nd.gather_start; k < nd.gather_start + nd.gather_count; k++) {
        let i = fbase + node_entries[k] * 3u;
        fi += vec3<f32>(forces[i], forces[i + 1u], forces[i + 2u]);
    }
    let idx = (b * model.n_nodes + n) * 3u;
    var un = vec3<f32>(u[idx], u[idx + 1u], u[idx + 2u]);
    var en = vec3<f32>(u_err[idx], u_err[idx + 1u], u_err[idx + 2u]);
    var vn = vec3<f32>(v[idx], v[idx + 1u], v[idx + 2u]);
    let m = nd.mass;
    var fe = vec3<f32>(model.gravity_x, model.gravity_y, model.gravity_z) * m;
    let x0 = vec3<f32>(nd.ref_x, nd.ref_y, nd.ref_z);
    // Only surface nodes are tested for contact (Model::on_surface).
    if (model.n_obstacles > 0u && (nd.constraint & 0x80u) != 0u) {
        let x = x0 + un;
        for (var o = 0u; o < model.n_obstacles; o++) {
            fe += penalty_force_at(obstacles[o], obstacle_pose(obstacles[o]), x, nd.contact_k);
        }
    }
    if (nd.anchor_count > 0u) {
        fe += anchor_force(b, nd, x0 + un, vn, step.time);
    }
    // Coulomb friction (surface nodes, every obstacle once any has friction:
    // a frictionless one forgets its anchors, as on the CPU).
    if (model.has_friction != 0u && (nd.constraint & 0x80u) != 0u) {
        let x = x0 + un;
        let uc = un - en;
        let sbase = (b * model.n_nodes + n) * model.n_obstacles;
        for (var o = 0u; o < model.n_obstacles; o++) {
            var a = stick[sbase + o];
            fe += friction_force_at(obstacles[o], obstacle_pose(obstacles[o]), x, x0, uc, nd.contact_k, &a);
            stick[sbase + o] = a;
        }
    }
    let fixed_mask = nd.constraint & 0x7u;
    let motion_mask = (nd.constraint >> 8u) & 0xffu;
    var prescribed = vec3<f32>(0.0);
    if (motion_mask != 0u) {
        let mo = motions[step.motion_base + (nd.constraint >> 16u)];
        let p = x0 - mo.centre.xyz;
        prescribed = vec3<f32>(dot(mo.r0.xyz, p) + mo.r0.w, dot(mo.r1.xyz, p) + mo.r1.w, dot(mo.r2.xyz, p) + mo.r2.w);
    }
    let alpha = model.damping_alpha_per_s;
    let d = step.dt_velocity;
    let inv_m = 1.0 / m;
    // keep and gain as in the CPU twin: v(n+1/2) = keep v(n-1/2) + gain f / m.
    let keep = (1.0 - 0.5 * alpha * d) / (1.0 + 0.5 * alpha * d);
    let gain = d / (1.0 + 0.5 * alpha * d);
    let f = fi + fe;
    for (var i = 0u; i < 3u; i++) {
        let bit = 1u << i;
        if ((motion_mask & bit) != 0u) {
            vn[i] = (prescribed[i] - (un[i] - en[i])) / step.dt;
            un[i] = prescribed[i];
            en[i] = 0.0;
        } else if ((fixed_mask & bit) != 0u) {
            un[i] = 0.0;
            en[i] = 0.0;
            vn[i] = 0.0;
        } else {
            let new_v = keep * vn[i] + gain * (f[i] * inv_m);
            vn[i] = new_v;
            // Kahan: the sum is u - e; e holds what the rounded additions added too much.
            let y = step.dt * new_v - en[i];
            let t = un[i] + y;
            en[i] = (t - un[i]) - y;
            un[i] = t;
        }
    }
    u[idx] = un.x;
    u[idx + 1u] = un.y;
    u[idx + 2u] = un.z;
    u_err[idx] = en.x;
    u_err[idx + 1u] = en.y;
    u_err[idx + 2u] = en.z;
    v[idx] = vn.x;
    v[idx + 1u] = vn.y;
    v[idx + 2u] = vn.z;
    if (!is_finite(un.x) || !is_finite(un.y) || !is_finite(un.z)
        || !is_finite(vn.x) || !is_finite(vn.y) || !is_finite(vn.z)) {
        atomicMin(&status[b].diverged_step, step.step);
        atomicMin(&status[b].diverged_node, n);
    }
}
