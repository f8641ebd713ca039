// glossa: the kinematics of an element (twin of src/element/mod.rs):
// H = F - I and its rate from the nodal displacements and velocities, and
// the isochoric and volumetric measures of F = I + H without cancellation.

// H = sum_a u_a (x) B_a (column j = sum_a u_a B_a[j]) and its rate.
struct Kinematics {
    h: mat3x3<f32>,
    h_dot: mat3x3<f32>,
}

fn kinematics(e: u32, b: u32, with_rate: bool) -> Kinematics {
    var h = mat3x3<f32>(vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0));
    var hd = mat3x3<f32>(vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0));
    for (var a = 0u; a < 8u; a++) {
        let n = elements[e].nodes[a];
        let ua = node_u(b, n);
        let ba = grad_b(e, a);
        h[0] += ua * ba.x;
        h[1] += ua * ba.y;
        h[2] += ua * ba.z;
        if (with_rate) {
            let va = node_v(b, n);
            hd[0] += va * ba.x;
            hd[1] += va * ba.y;
            hd[2] += va * ba.z;
        }
    }
    return Kinematics(h, hd);
}

// Isochoric and volumetric measures of F = I + H.
struct Invariants {
    // J - 1, ln J, J^(-2/3), I1bar - 3.
    jm1: f32,
    ln_j: f32,
    j23: f32,
    i1m3: f32,
    // tr C = tr(F^T F).
    tr_c: f32,
}

fn invariants(h: mat3x3<f32>) -> Invariants {
    let jm1 = det_minus_one(h);
    let ln_j = log1p_f(jm1);
    let j23m1 = expm1_f(-2.0 / 3.0 * ln_j);
    let tr_h = h[0].x + h[1].y + h[2].z;
    let hh = dot(h[0], h[0]) + dot(h[1], h[1]) + dot(h[2], h[2]);
    // tr C - 3 = 2 tr H + |H|^2; I1bar - 3 = 3 (J^-2/3 - 1) + J^-2/3 (tr C - 3).
    let trc_m3 = 2.0 * tr_h + hh;
    let j23 = 1.0 + j23m1;
    return Invariants(jm1, ln_j, j23, 3.0 * j23m1 + j23 * trc_m3, 3.0 + trc_m3);
}

// F^-T of F = I + H with the measures `inv`.
fn inverse_transpose(f: mat3x3<f32>, inv: Invariants) -> mat3x3<f32> {
    return cofactor(f) * (1.0 / (1.0 + inv.jm1));
}
