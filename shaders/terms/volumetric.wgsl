// Term volumetric (twin of src/terms/volumetric.rs): the penalty
// U = kappa/2 (ln J)^2, P_vol = kappa ln J F^-T.

struct VolumetricParams {
    bulk_modulus_pa: f32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

@group(1) @binding(1) var<uniform> volumetric: VolumetricParams;

fn volumetric_first_piola(f_inv_t: mat3x3<f32>, inv: Invariants) -> mat3x3<f32> {
    return f_inv_t * (volumetric.bulk_modulus_pa * inv.ln_j);
}

fn volumetric_energy(inv: Invariants) -> f32 {
    return 0.5 * volumetric.bulk_modulus_pa * inv.ln_j * inv.ln_j;
}

// The dilatational wave's modulus kappa, Pa.
fn volumetric_wave_modulus() -> f32 {
    return volumetric.bulk_modulus_pa;
}
