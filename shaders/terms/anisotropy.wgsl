// Term anisotropy (twin of src/terms/anisotropy.rs): the tissue's passive
// fibre reinforcement, the muscle's passive curve in its own stiffness,
// s(lambda) = k_f fP(lambda), fP = exp(b (lambda - 1)) - 1 on (1, l*),
// then its tangent line, 0 for lambda <= 1; P_f = (s / lambda) (F a0) (x) a0.
// Its fibre entries have the channel TISSUE_FIBRE.

struct AnisotropyParams {
    fibre_stiffness_pa: f32,
    fibre_exponent: f32,
    fibre_linear_stretch: f32,
    _pad0: u32,
}

@group(1) @binding(5) var<uniform> anisotropy: AnisotropyParams;

const TISSUE_FIBRE: u32 = 0xffffffffu;

// Slope and intercept of the curve's linear part beyond l* (in units of k_f).
fn reinforcement_linear_coefficients() -> vec2<f32> {
    let ls = anisotropy.fibre_linear_stretch;
    let b = anisotropy.fibre_exponent;
    let e = exp_f(b * (ls - 1.0));
    let p3 = b * e;
    return vec2<f32>(p3, (e - 1.0) - p3 * ls);
}

// fP(lambda), in units of k_f.
fn reinforcement_curve(stretch: f32) -> f32 {
    if (stretch <= 1.0) {
        return 0.0;
    } else if (stretch < anisotropy.fibre_linear_stretch) {
        return expm1_f(anisotropy.fibre_exponent * (stretch - 1.0));
    }
    let c = reinforcement_linear_coefficients();
    return c.x * stretch + c.y;
}

// s(lambda) = k_f fP(lambda), Pa.
fn reinforcement_nominal_stress(stretch: f32) -> f32 {
    return anisotropy.fibre_stiffness_pa * reinforcement_curve(stretch);
}

// W_f = k_f integral_1^lambda fP, J/m^3.
fn reinforcement_energy(stretch: f32) -> f32 {
    var w = 0.0;
    if (stretch > 1.0) {
        let ls = anisotropy.fibre_linear_stretch;
        let b = anisotropy.fibre_exponent;
        let l = min(stretch, ls);
        w = expm1_f(b * (l - 1.0)) / b - (l - 1.0);
        if (stretch >= ls) {
            let c = reinforcement_linear_coefficients();
            w += 0.5 * c.x * (stretch * stretch - ls * ls) + c.y * (stretch - ls);
        }
    }
    return anisotropy.fibre_stiffness_pa * w;
}

// Upper bound of ds/dlambda + s/lambda over (0, stretch], Pa, as the CPU's
// anisotropy::stiffness_bound (the muscle fibre's bound without activation).
fn reinforcement_stiffness_bound(stretch: f32) -> f32 {
    let l = max(stretch, 1.0);
    var dfp = reinforcement_linear_coefficients().x;
    if (l < anisotropy.fibre_linear_stretch) {
        dfp = anisotropy.fibre_exponent * exp_f(anisotropy.fibre_exponent * (l - 1.0));
    }
    return anisotropy.fibre_stiffness_pa * (dfp + reinforcement_curve(l) / 0.4);
}
