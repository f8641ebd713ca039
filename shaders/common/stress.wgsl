// glossa: the total first Piola-Kirchhoff stress of an element, the terms
// added in the order of the CPU's element_stress
// (src/backend/cpu/passes/element_forces.rs), which the element and the
// output passes share.

// P = P_iso (yeoh, ogden) + P_vol (volumetric) + sum of the fibres' stresses
// (fibre), at activation time t, and the largest fibre stretch. The fibres'
// contractile rates are stored when `store` (the element pass). The viscous
// stress of a Prony series is added by the caller (viscous_stress).
fn element_stress(e: u32, b: u32, f: mat3x3<f32>, f_dot: mat3x3<f32>, inv: Invariants, t: f32, store: bool) -> FibreStress {
    let f_inv_t = inverse_transpose(f, inv);
    let p = yeoh_first_piola(f, f_inv_t, inv) + ogden_first_piola(f, inv)
        + volumetric_first_piola(f_inv_t, inv);
    return add_fibre_stress(p, e, b, f, f_dot, t, store);
}
