// glossa: the total first Piola-Kirchhoff stress of an element, the terms
// added in the order of the CPU's element_stress
// (src/backend/cpu/passes/element_forces.rs), which the element and the
// output passes share.

// P = s P_iso (yeoh, ogden) + P_vol (volumetric) + sum of the fibres'
// stresses (fibre), at activation time t, the largest fibre stretch and the
// stiffening s of the element's tissue by its active muscles
// (element_stiffening, 1 by default). The fibres' contractile rates are
// stored when `store` (the element pass). The viscous stress of a Prony
// series (of the passive stress) is added by the caller (viscous_stress).
struct ElementStress {
    p: mat3x3<f32>,
    max_stretch: f32,
    stiffening: f32,
}

fn element_stress(e: u32, b: u32, f: mat3x3<f32>, f_dot: mat3x3<f32>, inv: Invariants, t: f32, store: bool) -> ElementStress {
    let f_inv_t = inverse_transpose(f, inv);
    let s = element_stiffening(e, b, t);
    let p = (yeoh_first_piola(f, f_inv_t, inv) + ogden_first_piola(f, inv)) * s
        + volumetric_first_piola(f_inv_t, inv);
    let fs = add_fibre_stress(p, e, b, f, f_dot, t, store);
    return ElementStress(fs.p, fs.max_stretch, s);
}
