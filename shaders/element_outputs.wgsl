// Pass element_outputs (twin of src/backend/cpu/element_outputs.rs): the
// fields written at output times, per element and pattern, at the
// activation of t = step.time_next, with the internal variables of half
// step.parity (read, never written).

const PI: f32 = 3.14159265358979;

// Eigenvalues of a symmetric 3x3 matrix, ascending (Smith 1961), as
// material::measures::symmetric_eigenvalues.
fn symmetric_eigenvalues(m0: mat3x3<f32>) -> vec3<f32> {
    let m = (m0 + transpose(m0)) * 0.5;
    let a11 = m[0].x;
    let a22 = m[1].y;
    let a33 = m[2].z;
    let a12 = m[1].x;
    let a23 = m[2].y;
    let a13 = m[2].x;
    let p1 = a12 * a12 + a13 * a13 + a23 * a23;
    let q = (a11 + a22 + a33) / 3.0;
    let p2 = (a11 - q) * (a11 - q) + (a22 - q) * (a22 - q) + (a33 - q) * (a33 - q) + 2.0 * p1;
    if (p2 <= 1e-30) {
        let lo = min(a11, min(a22, a33));
        let hi = max(a11, max(a22, a33));
        return vec3<f32>(lo, a11 + a22 + a33 - lo - hi, hi);
    }
    let p = sqrt(p2 / 6.0);
    let bm = (m - identity3() * q) * (1.0 / p);
    let r = clamp(determinant(bm) / 2.0, -1.0, 1.0);
    let phi = acos(r) / 3.0;
    let e1 = q + 2.0 * p * cos(phi);
    let e3 = q + 2.0 * p * cos(phi + 2.0 * PI / 3.0);
    let e2 = 3.0 * q - e1 - e3;
    return vec3<f32>(e3, e2, e1);
}

// Von Mises equivalent of the principal logarithmic strains, from the
// eigenvalues of C - I = H + H^T + H^T H (no cancellation near I).
fn von_mises_strain(h: mat3x3<f32>) -> f32 {
    let cm1 = h + transpose(h) + transpose(h) * h;
    let ev = symmetric_eigenvalues(cm1);
    let e = vec3<f32>(
        0.5 * log1p_f(max(ev.x, -1.0 + 1e-30)),
        0.5 * log1p_f(max(ev.y, -1.0 + 1e-30)),
        0.5 * log1p_f(max(ev.z, -1.0 + 1e-30)),
    );
    let s = (e.x - e.y) * (e.x - e.y) + (e.y - e.z) * (e.y - e.z) + (e.z - e.x) * (e.z - e.x);
    return 2.0 / 3.0 * sqrt(0.5 * s);
}

fn von_mises_stress(sigma0: mat3x3<f32>) -> f32 {
    let s = (sigma0 + transpose(sigma0)) * 0.5;
    let xx = s[0].x;
    let yy = s[1].y;
    let zz = s[2].z;
    let xy = s[1].x;
    let yz = s[2].y;
    let zx = s[0].z;
    let w = 0.5 * ((xx - yy) * (xx - yy) + (yy - zz) * (yy - zz) + (zz - xx) * (zz - xx))
        + 3.0 * (xy * xy + yz * yz + zx * zx);
    return sqrt(max(w, 0.0));
}

// Natural coordinates of hex8 node a (VTK order).
fn node_natural(a: u32) -> vec3<f32> {
    let xi = select(-1.0, 1.0, a == 1u || a == 2u || a == 5u || a == 6u);
    let eta = select(-1.0, 1.0, a == 2u || a == 3u || a == 6u || a == 7u);
    let zeta = select(-1.0, 1.0, a >= 4u);
    return vec3<f32>(xi, eta, zeta);
}

// Exact volume of the trilinear hexahedron at positions x (2x2x2 Gauss),
// from positions relative to node 0.
fn hex_volume(x: array<vec3<f32>, 8>) -> f32 {
    let g = 0.577350269189626;
    var vol = 0.0;
    for (var p = 0u; p < 8u; p++) {
        let gp = node_natural(p) * g;
        var jm = mat3x3<f32>(vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0));
        for (var a = 0u; a < 8u; a++) {
            let na = node_natural(a);
            let f = vec3<f32>(1.0) + gp * na;
            let d = vec3<f32>(na.x * f.y * f.z, f.x * na.y * f.z, f.x * f.y * na.z) * 0.125;
            // Column c of J is sum_a x_a dN_a/dxi_c.
            jm[0] += x[a] * d.x;
            jm[1] += x[a] * d.y;
            jm[2] += x[a] * d.z;
        }
        vol += determinant(jm);
    }
    return vol;
}

@compute @workgroup_size(64)
fn element_outputs(@builtin(global_invocation_id) gid: vec3<u32>) {
    let e = gid.x;
    let b = gid.y;
    if (e >= model.n_elements || b >= model.batch) {
        return;
    }
    let t = step.time_next;
    let k = kinematics(e, b, true);
    let f = identity3() + k.h;
    let inv = invariants(k.h);
    let j = 1.0 + inv.jm1;
    let stress = element_stress(e, b, f, k.h_dot, inv, t, false);
    let lo = elements[e].fibre_start;
    let hi = lo + elements[e].fibre_count;
    var energy = yeoh_energy(f, inv);
    var act = 0.0;
    for (var q = lo; q < hi; q++) {
        let stretch = length(f * fibre_dir(q));
        energy += passive_energy(stretch);
        act = max(act, activation(b, fibres[q].channel, t));
    }
    let kh = hourglass_tensor(e);
    var ua: array<vec3<f32>, 8>;
    for (var a = 0u; a < 8u; a++) {
        ua[a] = node_u(b, elements[e].nodes[a]);
    }
    let modes = hourglass_modes(e, ua, k.h);
    var hg = 0.0;
    for (var m = 0u; m < 4u; m++) {
        hg += dot(modes[m], kh * modes[m]);
    }
    var x: array<vec3<f32>, 8>;
    let n0 = elements[e].nodes[0];
    let x0 = vec3<f32>(nodes[n0].ref_x, nodes[n0].ref_y, nodes[n0].ref_z);
    let u0 = node_u(b, n0);
    for (var a = 0u; a < 8u; a++) {
        let n = elements[e].nodes[a];
        x[a] = (vec3<f32>(nodes[n].ref_x, nodes[n].ref_y, nodes[n].ref_z) - x0) + (node_u(b, n) - u0);
    }
    var vm_stress = bitcast<f32>(0x7fc00000u);
    if (j > 0.0) {
        // With the viscous stress of a trial update of the internal
        // variables (nothing stored), as the CPU's element_output.
        let p = stress.p + viscous_stress(e, b, f, inv, false);
        let sigma = p * transpose(f) * (1.0 / j);
        vm_stress = von_mises_stress(sigma);
    }
    var out: ElementOutput;
    out.von_mises_strain = von_mises_strain(k.h);
    out.von_mises_stress = vm_stress;
    out.fibre_stretch = select(1.0, stress.max_stretch, hi > lo);
    out.activation = act;
    out.jacobian = j;
    out.strain_energy = elements[e].volume * energy + 0.5 * hg;
    out.current_volume = hex_volume(x);
    out.hourglass_energy = 0.5 * hg;
    outputs[b * model.n_elements + e] = out;
}
