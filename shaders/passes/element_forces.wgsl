// Pass element_forces (twin of src/backend/cpu/passes/element_forces.rs), for every
// element e and pattern b of a chunk:
//
// F = I + sum_a u_a (x) B_a,  J = det F (refused if J <= 0),
// P = s_e P_iso(F) + P_vol + P_v + sum_fibres (s / lambda) (F a0) (x) a0,
// s_e the stiffening of the element's tissue by its active muscles
// (element_stiffening, which scales K_hg too),
// s = sigma_max (a_c fL(lambda) fV(r) + fP(lambda)), r the fibre's
//     contractile rate advanced toward lambda_dot (contractile_rate),
// f_a = -V0 P B_a - sum_k gamma_ka K_hg q_k,  q_k = sum_b gamma_kb u_b
//     (through the hourglass moments d_k, as the CPU twin: hourglass_modes),
//
// P_v = F sum_i Q_i the viscous stress of a Prony series (viscous_stress in
// terms/prony.wgsl: reads the internal variables of half step.parity, writes the
// new ones to the other half), the forces written to the element's own
// eight slots (no scatter). An inverted element
// marks its pattern failed at this step (atomicMin of step and element).

@compute @workgroup_size(64)
fn element_forces(@builtin(global_invocation_id) gid: vec3<u32>) {
    let e = gid.x;
    let b = gid.y;
    if (e >= model.n_elements || b >= model.batch) {
        return;
    }
    if (pattern_failed(b)) {
        return;
    }
    // The element's nodal displacements and gradients, loaded once for F,
    // its rate, the nodal forces and the hourglass modes (each a gather
    // from global memory); the sums are kinematics()'s, in its order.
    var ua: array<vec3<f32>, 8>;
    var ba: array<vec3<f32>, 8>;
    var h = mat3x3<f32>(vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0));
    var hd = mat3x3<f32>(vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0));
    for (var a = 0u; a < 8u; a++) {
        let n = elements[e].nodes[a];
        ua[a] = node_u(b, n);
        ba[a] = grad_b(e, a);
        h[0] += ua[a] * ba[a].x;
        h[1] += ua[a] * ba[a].y;
        h[2] += ua[a] * ba[a].z;
        let va = node_v(b, n);
        hd[0] += va * ba[a].x;
        hd[1] += va * ba[a].y;
        hd[2] += va * ba[a].z;
    }
    let k = Kinematics(h, hd);
    let f = identity3() + k.h;
    let inv = invariants(k.h);
    let j = 1.0 + inv.jm1;
    if (!(j > 0.0) || !is_finite(j)) {
        atomicMin(&status[b].inverted_step, step.step);
        atomicMin(&status[b].inverted_element, e);
        return;
    }
    let stress = element_stress(e, b, f, k.h_dot, inv, step.time, true);
    let p = stress.p + viscous_stress(e, b, f, inv, true);
    let v0 = elements[e].volume;
    var out: array<vec3<f32>, 8>;
    // With gamma_ka = h_ka / 8 - B_a . d_k: f_a = (M - V0 P) B_a
    // - sum_k h_ka w_k / 8, w_k = K q_k, M = sum_k w_k (x) d_k.
    let q = hourglass_modes(e, ua, k.h);
    let hg = accumulate_hourglass_forces(e, q, p * (-v0), stress.stiffening);
    for (var a = 0u; a < 8u; a++) {
        let s = hourglass_signs(a);
        out[a] = hg.m * ba[a] - (hg.w[0] * s.x + hg.w[1] * s.y + hg.w[2] * s.z + hg.w[3] * s.w);
    }
    let base = (b * model.n_elements + e) * 24u;
    for (var a = 0u; a < 8u; a++) {
        forces[base + 3u * a] = out[a].x;
        forces[base + 3u * a + 1u] = out[a].y;
        forces[base + 3u * a + 2u] = out[a].z;
    }
}
