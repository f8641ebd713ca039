// Pass element_outputs (twin of src/backend/cpu/passes/element_outputs.rs): the
// fields written at output times, per element and pattern, at the
// activation of t = step.time_next, with the internal variables of half
// step.parity (read, never written).

// The output fields of one element (the twin of ElementOutputGpu in
// src/backend/cpu/passes/element_outputs.rs: the same names in the same
// order).
struct ElementOutput {
    von_mises_strain: f32,
    von_mises_stress: f32,
    fibre_stretch: f32,
    activation: f32,
    jacobian: f32,
    strain_energy: f32,
    current_volume: f32,
    hourglass_energy: f32,
}

// Pattern b, element e at outputs[b * n_elements + e].
@group(0) @binding(18) var<storage, read_write> outputs: array<ElementOutput>;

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
    // The elastic energy at the element's present stiffening.
    var energy = (yeoh_energy(f, inv) + ogden_energy(f, inv)) * stress.stiffening + volumetric_energy(inv);
    var act = 0.0;
    for (var q = lo; q < hi; q++) {
        let stretch = length(f * fibre_dir(q));
        if (fibres[q].channel == TISSUE_FIBRE) {
            energy += reinforcement_energy(stretch);
            continue;
        }
        energy += passive_energy(stretch);
        act = max(act, activation(b, fibres[q].channel, t));
    }
    var ua: array<vec3<f32>, 8>;
    for (var a = 0u; a < 8u; a++) {
        ua[a] = node_u(b, elements[e].nodes[a]);
    }
    let hg = hourglass_energy(e, hourglass_modes(e, ua, k.h), stress.stiffening);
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
    out.fibre_stretch = select(1.0, stress.max_stretch, stress.max_stretch > 0.0);
    out.activation = act;
    out.jacobian = j;
    out.strain_energy = elements[e].volume * energy + hg;
    out.current_volume = hex_volume(x);
    out.hourglass_energy = hg;
    outputs[b * model.n_elements + e] = out;
}
