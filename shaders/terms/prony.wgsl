// Term prony (twin of src/terms/prony.rs): a Prony series on the
// isochoric stress, its weights g_i w(I1bar), w = max(0, 1 + beta (I1bar - 3)),
// with its internal variables S_iso(n), Q_i(n) and I1bar(n) - 3 per
// element in ping-pong halves.

struct PronyParams {
    // g_i (the fourth unused).
    g: vec4<f32>,
    // tau_i, s.
    tau_s: vec4<f32>,
    // beta, the strain sensitivity of the weights.
    strain_sensitivity: f32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

// Where I1bar(n) - 3 sits among an element's internal variables
// (prony::STRAIN_SLOT).
const PRONY_STRAIN_SLOT: u32 = 24u;

@group(1) @binding(3) var<uniform> prony: PronyParams;
// Prony internal variables, ping-pong: half h of pattern b, element e owns
// history[((h * batch + b) * n_elements + e) * history_stride ..][.. history_stride].
@group(0) @binding(20) var<storage, read_write> history: array<f32>;

// The weights' strain factor w = max(0, 1 + beta (I1bar - 3)).
fn prony_strain_weight(i1m3: f32) -> f32 {
    return max(1.0 + prony.strain_sensitivity * i1m3, 0.0);
}

// 1 + sum g_i w(I1bar): the instantaneous over the equilibrium modulus at
// I1bar - 3 = i1m3.
fn prony_instantaneous_factor(i1m3: f32) -> f32 {
    let g = max(prony.g.x, 0.0) + max(prony.g.y, 0.0) + max(prony.g.z, 0.0);
    return 1.0 + g * prony_strain_weight(i1m3);
}

// First index of the internal variables of element e, pattern b, in half h.
fn history_index(h: u32, b: u32, e: u32) -> u32 {
    return ((h * model.batch + b) * model.n_elements + e) * model.history_stride;
}

// A symmetric tensor stored as [xx, yy, zz, xy, yz, zx] at history[i ..]
// (prony::sym_from_slice / sym_to_array).
fn sym_load(i: u32) -> mat3x3<f32> {
    return mat3x3<f32>(
        vec3<f32>(history[i], history[i + 3u], history[i + 5u]),
        vec3<f32>(history[i + 3u], history[i + 1u], history[i + 4u]),
        vec3<f32>(history[i + 5u], history[i + 4u], history[i + 2u]),
    );
}

fn sym_store(i: u32, m: mat3x3<f32>) {
    history[i] = m[0].x;
    history[i + 1u] = m[1].y;
    history[i + 2u] = m[2].z;
    history[i + 3u] = 0.5 * (m[1].x + m[0].y);
    history[i + 4u] = 0.5 * (m[2].y + m[1].z);
    history[i + 5u] = 0.5 * (m[0].z + m[2].x);
}

// The viscous first Piola-Kirchhoff stress F sum_i Q_i(n) of element e,
// pattern b (prony::viscous_stress and prony::update), with
// S_iso = F^-1 P_iso, h = step.dt_previous and w_n = (w(n-1) + w(n)) / 2:
//
// Q_i(n) = exp(-h/tau_i) Q_i(n-1) + g_i w_n (tau_i/h) (1 - exp(-h/tau_i)) (S_iso(n) - S_iso(n-1)),
//
// from the internal variables of half step.parity; S_iso(n), the Q_i(n)
// and I1bar(n) - 3 are written to half 1 - step.parity when `store` (the
// element pass), not otherwise (the output pass's trial update). Zero for
// an elastic tissue.
// (1 - e^-x) / x is formed as -expm1(-x) / x, without cancellation in f32.
fn viscous_stress(e: u32, b: u32, f: mat3x3<f32>, inv: Invariants, store: bool) -> mat3x3<f32> {
    let zero = mat3x3<f32>(vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0));
    if (model.history_stride == 0u) {
        return zero;
    }
    let j = 1.0 + inv.jm1;
    let f_inv = transpose(cofactor(f)) * (1.0 / j);
    let s_iso = f_inv * (yeoh_first_piola(f, transpose(f_inv), inv) + ogden_first_piola(f, inv));
    let prev = history_index(step.parity, b, e);
    let next = history_index(1u - step.parity, b, e);
    let ds = s_iso - sym_load(prev);
    let w = 0.5 * (prony_strain_weight(history[prev + PRONY_STRAIN_SLOT]) + prony_strain_weight(inv.i1m3));
    if (store) {
        sym_store(next, s_iso);
        history[next + PRONY_STRAIN_SLOT] = inv.i1m3;
    }
    var total = zero;
    for (var i = 0u; i < 3u; i++) {
        let g = prony.g[i];
        var q = zero;
        if (g > 0.0) {
            let x = step.dt_previous / prony.tau_s[i];
            let decay = exp_f(-x);
            var factor = 1.0 - 0.5 * x;
            if (x >= 1e-6) {
                factor = -expm1_f(-x) / x;
            }
            q = sym_load(prev + 6u * (i + 1u)) * decay + ds * (g * factor * w);
        }
        if (store) {
            sym_store(next + 6u * (i + 1u), q);
        }
        total += q;
    }
    return f * total;
}
