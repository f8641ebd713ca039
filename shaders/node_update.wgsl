// Pass node_update (twin of src/backend/cpu/node_update.rs), for every node n
// and pattern b of a chunk, at step n -> n + 1:
//
// f = sum over (e, a) of n of f_e,a (in the fixed order of the gather table)
//     + m g + sum_obstacles k_c (-d) grad d / |grad d|
//     + sum over the anchor strands of n of F_i (A - x) / |A - x|
//       (anchor_force, twin of src/solver/anchors.rs; activation at t(n))
//     + sum_obstacles f_t (Coulomb friction, friction_force, twin of
//       DistanceGrid::friction_force; updates the node's stick anchors),
// v(n+1/2) = [(1 - alpha D/2) v(n-1/2) + D f / m] / (1 + alpha D/2)
//          = keep v(n-1/2) + gain f / m,
// u(n+1)   = u(n) + dt v(n+1/2)   (Kahan-compensated in f32),
//
// fixed components keep u = 0, v = 0; prescribed components take their
// motion's displacement at t(n+1), v = (u(n+1) - u(n)) / dt. A non-finite
// result marks the pattern diverged at this step.

// Trilinear signed distance d and its gradient g at x, or inside = false
// outside the grid (as DistanceGrid::sample).
struct Sample {
    inside: bool,
    d: f32,
    g: vec3<f32>,
}

fn sample_distance(o: Obstacle, x: vec3<f32>) -> Sample {
    let origin = vec3<f32>(o.origin_x, o.origin_y, o.origin_z);
    let dims = vec3<u32>(o.dims_x, o.dims_y, o.dims_z);
    let s = (x - origin) / o.spacing;
    var cell = vec3<u32>(0u);
    var w = vec3<f32>(0.0);
    for (var a = 0u; a < 3u; a++) {
        if (!(s[a] >= 0.0) || s[a] >= f32(dims[a] - 1u)) {
            return Sample(false, 0.0, vec3<f32>(0.0));
        }
        let c = min(u32(floor(s[a])), dims[a] - 2u);
        cell[a] = c;
        w[a] = s[a] - f32(c);
    }
    let sy = dims.x;
    let sz = dims.x * dims.y;
    let i0 = o.offset + cell.x + dims.x * (cell.y + dims.y * cell.z);
    let c000 = distances[i0];
    let c100 = distances[i0 + 1u];
    let c010 = distances[i0 + sy];
    let c110 = distances[i0 + 1u + sy];
    let c001 = distances[i0 + sz];
    let c101 = distances[i0 + 1u + sz];
    let c011 = distances[i0 + sy + sz];
    let c111 = distances[i0 + 1u + sy + sz];
    let c00 = mix(c000, c100, w.x);
    let c10 = mix(c010, c110, w.x);
    let c01 = mix(c001, c101, w.x);
    let c11 = mix(c011, c111, w.x);
    let c0 = mix(c00, c10, w.y);
    let c1 = mix(c01, c11, w.y);
    let d = mix(c0, c1, w.z);
    let gx = mix(mix(c100 - c000, c110 - c010, w.y), mix(c101 - c001, c111 - c011, w.y), w.z);
    let gy = mix(c10 - c00, c11 - c01, w.z);
    let gz = c1 - c0;
    return Sample(true, d, vec3<f32>(gx, gy, gz) / o.spacing);
}

// The penalty force k (-d) g / |g| on a node at x, zero when not penetrating.
fn penalty_force(o: Obstacle, x: vec3<f32>, k: f32) -> vec3<f32> {
    let smp = sample_distance(o, x);
    if (smp.inside && smp.d < 0.0 && smp.d > -o.thickness) {
        let len = length(smp.g);
        if (len == 0.0) {
            return vec3<f32>(0.0);
        }
        return smp.g * (-smp.d * k / len);
    }
    return vec3<f32>(0.0);
}

// The Coulomb friction force on a node at x with displacement un (the
// compensated u(n)) and contact stiffness k (normal and tangential),
// updating its stick anchor (DistanceGrid::friction_force in
// src/solver/contact.rs): with n the unit normal and f_n = k (-d),
// s = (I - n n)(u - a); stick if k |s| <= mu_f f_n (f_t = -k s), else
// slide (f_t = -mu_f f_n s / |s|, a <- u - (mu_f f_n / k) s / |s|). Out
// of contact the anchor is forgotten (w = 0).
fn friction_force(o: Obstacle, x: vec3<f32>, un: vec3<f32>, k: f32, anchor: ptr<function, vec4<f32>>) -> vec3<f32> {
    let smp = sample_distance(o, x);
    var len = 0.0;
    if (o.friction > 0.0 && smp.inside && smp.d < 0.0 && smp.d > -o.thickness) {
        len = length(smp.g);
    }
    if (!(len > 0.0)) {
        *anchor = vec4<f32>(0.0);
        return vec3<f32>(0.0);
    }
    let n = smp.g / len;
    let f_n = -smp.d * k;
    if ((*anchor).w == 0.0) {
        *anchor = vec4<f32>(un, 1.0);
    }
    let r = un - (*anchor).xyz;
    let s = r - n * dot(r, n);
    let slip = length(s);
    let cap = o.friction * f_n;
    if (k * slip <= cap) {
        return s * (-k);
    }
    let t = s / slip;
    *anchor = vec4<f32>(un - t * (cap / k), 1.0);
    return t * (-cap);
}

// The pull of the external muscle anchors on a node at x = X + u(n) with
// half-step velocity v(n - 1/2), activation at t (= t(n), the element
// pass's time), as anchor_force of src/solver/anchors.rs:
// f_i = w_i F_max a(t) fL(l / L) fV(ldot / L) (A - x) / l,
// l = |A - x|, ldot = -(A - x) . v / l, summed in the order of the table.
fn anchor_force(b: u32, nd: NodeData, x: vec3<f32>, vn: vec3<f32>, t: f32) -> vec3<f32> {
    var f = vec3<f32>(0.0);
    for (var k = nd.anchor_start; k < nd.anchor_start + nd.anchor_count; k++) {
        let s = anchor_strands[k];
        let a = activation(b, s.channel, t);
        if (a <= 0.0) {
            continue;
        }
        let d = vec3<f32>(s.pos_x, s.pos_y, s.pos_z) - x;
        let l = length(d);
        if (!(l > 0.0)) {
            continue;
        }
        let rate = -dot(d, vn) / l;
        let tension = s.max_force * a * force_length(l / s.rest_length) * force_velocity(rate / s.rest_length);
        f += d * (tension / l);
    }
    return f;
}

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
            fe += penalty_force(obstacles[o], x, nd.contact_k);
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
            fe += friction_force(obstacles[o], x, uc, nd.contact_k, &a);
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
    let alpha = model.alpha;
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
