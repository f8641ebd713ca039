// Pass stable_time_step (twin of src/backend/cpu/passes/stable_time_step.rs): the
// smallest critical step over every element and every live pattern of a
// chunk, into dt_min[0] (a positive f32 whose bit pattern orders as a u32, so
// an integer atomicMin is a float min). Per element:
//
// omega_max^2 <= 8 c^2 sum_a |F^-T B_a|^2,  dt_crit = 2 / omega_max,
// rho_e c^2 = kappa + s (4/3 mu_t + alpha_hg mu) + sum_fibres E_fibre,
// s the stiffening of the element's active muscles (element_stiffening),
// rho_e the tissue's density times the element's mass scale (the law:
// src/model/critical_step.rs),
// E_fibre with the series elastic element's sigma_max a / eps_se
// (fibre_stiffness_bound),
//
// at the displacement u(n+1) and the activation at t(n+1) (step.time_next).

var<workgroup> group_min: atomic<u32>;

fn element_critical_step(e: u32, b: u32) -> f32 {
    let k = kinematics(e, b, false);
    let f = identity3() + k.h;
    let inv = invariants(k.h);
    let j = 1.0 + inv.jm1;
    if (!(j > 0.0)) {
        return 0.0;
    }
    let f_inv_t = inverse_transpose(f, inv);
    var bb = 0.0;
    for (var a = 0u; a < 8u; a++) {
        let g = f_inv_t * grad_b(e, a);
        bb += dot(g, g);
    }
    let i1m3 = max(inv.i1m3, 0.0);
    // Tangent shear modulus with the C01 term and the Ogden terms, times 1 + sum g_i w(I1bar)
    // for the instantaneous response of a viscoelastic tissue (1 when
    // elastic).
    // The isochoric and hourglass shares times the stiffening of the
    // element's active muscles.
    let s = element_stiffening(e, b, step.time_next);
    let mu_t = (yeoh_tangent_shear_modulus(i1m3) + ogden_tangent_shear_modulus(f, inv))
        * prony_instantaneous_factor(i1m3) * s;
    var modulus = volumetric_wave_modulus() + 4.0 / 3.0 * mu_t + hourglass_wave_modulus() * s;
    let lo = elements[e].fibre_start;
    let hi = lo + elements[e].fibre_count;
    for (var q = lo; q < hi; q++) {
        let stretch = length(f * fibre_dir(q));
        // 10% of headroom, as the CPU: the stretch cannot grow more than
        // that before the next check.
        if (fibres[q].channel == TISSUE_FIBRE) {
            modulus += reinforcement_stiffness_bound(1.1 * stretch);
        } else {
            modulus += fibre_stiffness_bound(activation(b, fibres[q].channel, step.time_next), 1.1 * stretch);
        }
    }
    // The element's density: the tissue's times its mass scale.
    let c2 = modulus / (model.density_kg_m3 * elements[e].mass_scale);
    return 2.0 / sqrt(8.0 * c2 * bb);
}

@compute @workgroup_size(64)
fn stable_time_step(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    if (lid == 0u) {
        atomicStore(&group_min, 0x7f800000u);
    }
    workgroupBarrier();
    let e = gid.x;
    let b = gid.y;
    // +inf: out of range or a failed pattern.
    var bits = 0x7f800000u;
    if (e < model.n_elements && b < model.batch) {
        if (!pattern_failed(b)) {
            bits = bitcast<u32>(element_critical_step(e, b));
        }
    }
    // NaN (bits above +inf) never wins, as on the CPU.
    atomicMin(&group_min, bits);
    workgroupBarrier();
    if (lid == 0u) {
        atomicMin(&dt_min[0], atomicLoad(&group_min));
    }
}
