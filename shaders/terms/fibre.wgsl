// Term fibre (twin of src/terms/fibre.rs): the Hill-type fibre,
// s(lambda, r, a) = sigma_max (a fL(lambda) fV(r) + fP(lambda)),
// P_f = (s / lambda) (F a0) (x) a0, with the contractile rate r of the
// series elastic element. An entry of the channel TISSUE_FIBRE is the
// tissue's reinforcement instead (terms/anisotropy, assembled before).

struct FibreParams {
    sigma_max_pa: f32,
    optimal_stretch: f32,
    passive_p1: f32,
    passive_p2: f32,
    passive_linear_stretch: f32,
    vmax_per_s: f32,
    hill_k: f32,
    eccentric_plateau: f32,
    series_elastic_strain: f32,
    active_stiffness_ratio: f32,
    _pad0: u32,
    _pad1: u32,
}

// One fibre of an element: its unit reference direction and its channel.
struct Fibre {
    dir_x: f32,
    dir_y: f32,
    dir_z: f32,
    channel: u32,
}

@group(1) @binding(2) var<uniform> fibre: FibreParams;
@group(0) @binding(3) var<storage, read> fibres: array<Fibre>;
// The fibres' contractile rates r (1/s), ping-pong: half h of pattern b,
// fibre k at fibre_rate[(h * batch + b) * n_fibres + k].
@group(0) @binding(21) var<storage, read_write> fibre_rate: array<f32>;

fn fibre_dir(k: u32) -> vec3<f32> {
    return vec3<f32>(fibres[k].dir_x, fibres[k].dir_y, fibres[k].dir_z);
}

fn force_length(stretch: f32) -> f32 {
    let l = stretch / fibre.optimal_stretch;
    if (l >= 0.4 && l < 0.6) {
        return 9.0 * (l - 0.4) * (l - 0.4);
    } else if (l >= 0.6 && l <= 1.4) {
        return 1.0 - 4.0 * (1.0 - l) * (1.0 - l);
    } else if (l > 1.4 && l <= 1.6) {
        return 9.0 * (l - 1.6) * (l - 1.6);
    }
    return 0.0;
}

// Slope p3 and intercept p4 of the passive curve's linear part beyond l*
// (fibre::passive_linear_coefficients).
fn passive_linear_coefficients() -> vec2<f32> {
    let ls = fibre.passive_linear_stretch;
    let e = exp_f(fibre.passive_p2 * (ls - 1.0));
    let p3 = fibre.passive_p1 * fibre.passive_p2 * e;
    return vec2<f32>(p3, fibre.passive_p1 * (e - 1.0) - p3 * ls);
}

fn passive(stretch: f32) -> f32 {
    if (stretch <= 1.0) {
        return 0.0;
    } else if (stretch < fibre.passive_linear_stretch) {
        return fibre.passive_p1 * expm1_f(fibre.passive_p2 * (stretch - 1.0));
    }
    let c = passive_linear_coefficients();
    return c.x * stretch + c.y;
}

fn passive_energy(stretch: f32) -> f32 {
    var w = 0.0;
    if (stretch > 1.0) {
        let ls = fibre.passive_linear_stretch;
        let l = min(stretch, ls);
        w = fibre.passive_p1 * (expm1_f(fibre.passive_p2 * (l - 1.0)) / fibre.passive_p2 - (l - 1.0));
        if (stretch >= ls) {
            let c = passive_linear_coefficients();
            w += 0.5 * c.x * (stretch * stretch - ls * ls) + c.y * (stretch - ls);
        }
    }
    return fibre.sigma_max_pa * w;
}

fn force_velocity(stretch_rate: f32) -> f32 {
    let x = stretch_rate / (fibre.vmax_per_s * fibre.optimal_stretch);
    let k = fibre.hill_k;
    if (x <= -1.0) {
        return 0.0;
    } else if (x < 0.0) {
        return (1.0 + x) / (1.0 - x / k);
    }
    let k_e = (fibre.eccentric_plateau - 1.0) * k / (1.0 + k);
    if (k_e <= 0.0) {
        return 1.0;
    }
    return 1.0 + (fibre.eccentric_plateau - 1.0) * x / (x + k_e);
}

// tau = eps_se fV'(0) / (v_max l_opt), fV'(0) = 1 + 1/k (fibre::contractile_time_constant).
fn contractile_time_constant() -> f32 {
    return fibre.series_elastic_strain * (1.0 + 1.0 / fibre.hill_k) / (fibre.vmax_per_s * fibre.optimal_stretch);
}

// The contractile rate after a step of h from `previous`, the stretch rate
// held (fibre::contractile_rate): r = rate + (previous - rate) exp(-h / tau).
fn contractile_rate(previous: f32, rate: f32, h: f32) -> f32 {
    return rate + (previous - rate) * exp_f(-h / contractile_time_constant());
}

// s(lambda, r, a) at the contractile rate r.
fn fibre_nominal_stress(stretch: f32, rate: f32, a: f32) -> f32 {
    return fibre.sigma_max_pa * (a * force_length(stretch) * force_velocity(rate) + passive(stretch));
}

// The stiffening of element e's tissue by its active muscles at activation
// time t, pattern b (Model::element_stiffening): 1 + (r - 1) a, a the
// largest activation of its muscle fibres (fibre::active_stiffening).
fn element_stiffening(e: u32, b: u32, t: f32) -> f32 {
    if (fibre.active_stiffness_ratio == 1.0) {
        return 1.0;
    }
    var a = 0.0;
    let lo = elements[e].fibre_start;
    let hi = lo + elements[e].fibre_count;
    for (var k = lo; k < hi; k++) {
        if (fibres[k].channel != TISSUE_FIBRE) {
            a = max(a, activation(b, fibres[k].channel, t));
        }
    }
    return 1.0 + (fibre.active_stiffness_ratio - 1.0) * clamp(a, 0.0, 1.0);
}

// Upper bound of the fibre's tangent stiffness (Pa), as the CPU's
// fibre::fibre_stiffness_bound.
fn fibre_stiffness_bound(a: f32, stretch: f32) -> f32 {
    let l = max(stretch, 1.0);
    var dfp = passive_linear_coefficients().x;
    if (l < fibre.passive_linear_stretch) {
        dfp = fibre.passive_p1 * fibre.passive_p2 * exp_f(fibre.passive_p2 * (l - 1.0));
    }
    let f_ecc = fibre.eccentric_plateau;
    let active_part = a * 3.6 / fibre.optimal_stretch * f_ecc;
    let secant = (a * f_ecc + passive(l)) / (0.4 * fibre.optimal_stretch);
    // The series elastic element, sigma_max a fL / eps_se with fL <= 1.
    let series = a / fibre.series_elastic_strain;
    return fibre.sigma_max_pa * (active_part + dfp + secant + series);
}

// The first Piola-Kirchhoff stress `p0` of element e, pattern b, with the
// fibres' stresses added in their order (as the CPU's element_stress), at
// activation time t, and the largest fibre stretch. Each fibre's
// contractile rate advances from half step.parity of fibre_rate over
// h = step.dt_previous; the new rate is written to the other half when
// `store` (the element pass), not otherwise (the output pass).
struct FibreStress {
    p: mat3x3<f32>,
    max_stretch: f32,
}

fn add_fibre_stress(p0: mat3x3<f32>, e: u32, b: u32, f: mat3x3<f32>, f_dot: mat3x3<f32>, t: f32, store: bool) -> FibreStress {
    var p = p0;
    var max_stretch = 0.0;
    let lo = elements[e].fibre_start;
    let hi = lo + elements[e].fibre_count;
    for (var k = lo; k < hi; k++) {
        let a0 = fibre_dir(k);
        let fa = f * a0;
        let stretch = length(fa);
        let rate = dot(fa, f_dot * a0) / stretch;
        let r = contractile_rate(fibre_rate[(step.parity * model.batch + b) * model.n_fibres + k], rate, step.dt_previous);
        if (store) {
            fibre_rate[((1u - step.parity) * model.batch + b) * model.n_fibres + k] = r;
        }
        // The fibre's nominal stress s: the tissue's passive reinforcement
        // or a muscle fibre's Hill-type stress.
        var s = 0.0;
        if (fibres[k].channel == TISSUE_FIBRE) {
            // terms/anisotropy
            s = reinforcement_nominal_stress(stretch);
        } else {
            s = fibre_nominal_stress(stretch, r, activation(b, fibres[k].channel, t));
            max_stretch = max(max_stretch, stretch);
        }
        p += outer(fa * (s / stretch), a0);
    }
    return FibreStress(p, max_stretch);
}
