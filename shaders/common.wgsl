// glossa: code shared by every compute pass. It is concatenated in front of
// each pass (element_forces.wgsl, node_update.wgsl, stable_time_step.wgsl,
// element_outputs.wgsl) when the pipelines are built, and by build.rs, which
// validates every concatenation with naga.
//
// f32 throughout. The state is the displacement u (not the position x = X + u),
// so that f32 keeps its precision on small motions; J - 1, ln J and
// J^(-2/3) - 1 are formed from H = du/dX directly, without the cancellation of
// 1 + (small) - 1.
//
// KEEP IN SYNC: every struct below has a #[repr(C)] bytemuck twin of the same
// name in src/backend/gpu/layout.rs; tests/gpu.rs checks their member offsets
// and sizes with naga's reflection against std::mem::offset_of!.
//
// Batch layout: pattern b of a chunk owns u[(b * n_nodes + n) * 3 + i],
// forces[((b * n_elements + e) * 8 + a) * 3 + i], status[b], and, in each
// half h of the ping-pong internal variables,
// history[((h * batch + b) * n_elements + e) * history_stride + i]. Invocation
// global_invocation_id.x is the element (or node), .y the pattern.

struct ModelParams {
    n_nodes: u32,
    n_elements: u32,
    n_channels: u32,
    batch: u32,
    n_obstacles: u32,
    n_motions: u32,
    // Floats of Prony internal variables per element (0: elastic tissue).
    history_stride: u32,
    // Entries of `fibres` (one contractile rate each in `fibre_rate`).
    n_fibres: u32,
    c10: f32,
    c20: f32,
    c30: f32,
    kappa: f32,
    density: f32,
    hourglass_mu: f32,
    alpha: f32,
    safety: f32,
    sigma_max: f32,
    optimal_stretch: f32,
    p1: f32,
    p2: f32,
    linear_stretch: f32,
    p3: f32,
    p4: f32,
    vmax: f32,
    hill_k: f32,
    f_ecc: f32,
    k_e: f32,
    // Mooney-Rivlin C01, Pa.
    c01: f32,
    gravity_x: f32,
    gravity_y: f32,
    gravity_z: f32,
    // 1 + sum g_i: the instantaneous over the equilibrium shear modulus.
    prony_factor: f32,
    // The Prony series (g_i, tau_i s; g_i = 0: inactive term).
    prony_g0: f32,
    prony_g1: f32,
    prony_g2: f32,
    prony_tau0: f32,
    prony_tau1: f32,
    prony_tau2: f32,
    // The contractile element's time constant tau = eps_se fV'(0) / (v_max l_opt), s.
    ce_tau: f32,
    // sigma_max / eps_se, Pa: the series elastic element's stiffness per unit activation.
    se_modulus: f32,
    // 1 if any obstacle has friction (Model::has_friction): the node pass
    // then runs the friction law on every obstacle, as the CPU.
    has_friction: u32,
    _pad6: f32,
    _pad7: f32,
}

// One step's uniforms, at a dynamic offset (one 256-byte slot per step of a
// submitted block).
struct StepParams {
    // t(n), s: activation of element_forces.
    time: f32,
    // t(n+1), s: prescribed motion; activation of stable_time_step and element_outputs.
    time_next: f32,
    dt: f32,
    // D = (dt(n-1/2) + dt) / 2 (dt / 2 at the first step).
    dt_velocity: f32,
    // n, for the status buffer.
    step: u32,
    // Index of this step's first entry in `motions`.
    motion_base: u32,
    // h = t(n) - t(n-1), s: the time since the internal variables of half
    // `parity` were written (0 at the first step).
    dt_previous: f32,
    // The half of the ping-pong internal-variable arrays (history) that the
    // previous element pass wrote: this element pass reads it and writes
    // half 1 - parity; the output pass reads it.
    parity: u32,
}

// Static data of one element.
struct ElementData {
    nodes: array<u32, 8>,
    // B_a, a-major: b[3 a + i].
    b: array<f32, 24>,
    // Hourglass moments d_k = (h_k . X) / 8, k-major: hg_moments[3 k + i].
    hg_moments: array<f32, 12>,
    // K_hg as [xx, yy, zz, xy, yz, zx], N/m.
    k_hg: array<f32, 6>,
    volume: f32,
    fibre_start: u32,
    fibre_count: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

struct Fibre {
    dir_x: f32,
    dir_y: f32,
    dir_z: f32,
    channel: u32,
}

// Static data of one node.
struct NodeData {
    ref_x: f32,
    ref_y: f32,
    ref_z: f32,
    mass: f32,
    contact_k: f32,
    // fixed_mask | 0x80 if on the surface (contact) | motion_mask << 8 | motion << 16.
    constraint: u32,
    gather_start: u32,
    gather_count: u32,
    // The node's anchor strands: anchor_strands[anchor_start ..][.. anchor_count].
    anchor_start: u32,
    anchor_count: u32,
    _pad0: u32,
    _pad1: u32,
}

// One strand of an external muscle anchor on one node (AnchorEntry of
// src/solver/anchors.rs with its anchor's point and channel copied in).
struct AnchorStrand {
    // The anchor point A, m.
    pos_x: f32,
    pos_y: f32,
    pos_z: f32,
    channel: u32,
    // w_i F_max, N.
    max_force: f32,
    // L_i = |A - X_i|, m.
    rest_length: f32,
    _pad0: u32,
    _pad1: u32,
}

// An activation curve: kind 0 constant, 1 ramp, 2 piecewise linear
// (points[first_point .. first_point + n_points] as (time, level)).
struct Curve {
    kind: u32,
    level: f32,
    start: f32,
    rise: f32,
    first_point: u32,
    n_points: u32,
    _pad0: u32,
    _pad1: u32,
}

// A prescribed rigid motion at one step: rows of R - I with the translation
// d in w, and the centre c; displacement = (R - I)(X - c) + d.
struct Motion {
    r0: vec4<f32>,
    r1: vec4<f32>,
    r2: vec4<f32>,
    centre: vec4<f32>,
}

// A signed-distance grid (distances[offset ..], x fastest).
struct Obstacle {
    origin_x: f32,
    origin_y: f32,
    origin_z: f32,
    spacing: f32,
    dims_x: u32,
    dims_y: u32,
    dims_z: u32,
    offset: u32,
    thickness: f32,
    // Coulomb friction coefficient mu_f (0: frictionless).
    friction: f32,
    _pad1: u32,
    _pad2: u32,
}

// The first failure of a pattern: step and lowest element of an inversion,
// step and lowest node of a divergence (0xffffffff: none). A failed pattern
// is frozen: later passes skip it.
struct Status {
    inverted_step: atomic<u32>,
    inverted_element: atomic<u32>,
    diverged_step: atomic<u32>,
    diverged_node: atomic<u32>,
}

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

@group(0) @binding(0) var<uniform> model: ModelParams;
@group(0) @binding(1) var<uniform> step: StepParams;
@group(0) @binding(2) var<storage, read> elements: array<ElementData>;
@group(0) @binding(3) var<storage, read> fibres: array<Fibre>;
@group(0) @binding(4) var<storage, read> curve_ranges: array<u32>;
@group(0) @binding(5) var<storage, read> curves: array<Curve>;
@group(0) @binding(6) var<storage, read> curve_points: array<vec2<f32>>;
@group(0) @binding(7) var<storage, read> nodes: array<NodeData>;
@group(0) @binding(8) var<storage, read> node_entries: array<u32>;
@group(0) @binding(9) var<storage, read> obstacles: array<Obstacle>;
@group(0) @binding(10) var<storage, read> distances: array<f32>;
@group(0) @binding(11) var<storage, read> motions: array<Motion>;
@group(0) @binding(12) var<storage, read_write> u: array<f32>;
// Kahan compensation of u (what the last additions lost).
@group(0) @binding(13) var<storage, read_write> u_err: array<f32>;
@group(0) @binding(14) var<storage, read_write> v: array<f32>;
@group(0) @binding(15) var<storage, read_write> forces: array<f32>;
@group(0) @binding(16) var<storage, read_write> status: array<Status>;
@group(0) @binding(17) var<storage, read_write> dt_min: array<atomic<u32>>;
@group(0) @binding(18) var<storage, read_write> outputs: array<ElementOutput>;
@group(0) @binding(19) var<storage, read> anchor_strands: array<AnchorStrand>;
// Prony internal variables, ping-pong: half h of pattern b, element e owns
// history[((h * batch + b) * n_elements + e) * history_stride ..][.. history_stride].
@group(0) @binding(20) var<storage, read_write> history: array<f32>;
// The fibres' contractile rates r (1/s), ping-pong as history: half h of
// pattern b, fibre k at fibre_rate[(h * batch + b) * n_fibres + k].
@group(0) @binding(21) var<storage, read_write> fibre_rate: array<f32>;
// Coulomb stick anchors (solver::contact), max(1, n_obstacles) per node:
// pattern b, node n, obstacle o at stick[(b * n_nodes + n) * max(1, n_obstacles) + o],
// the anchor displacement in xyz, w = 1 in contact, 0 not (the CPU's NaN).
// Written only by the node's own update.
@group(0) @binding(22) var<storage, read_write> stick: array<vec4<f32>>;

const NONE: u32 = 0xffffffffu;
const WG: u32 = 64u;

// ------------------------------------------------------------ helpers

// Not NaN and not +-inf (WGSL lets compilers assume finite floats, so the
// test looks at the bits).
fn is_finite(x: f32) -> bool {
    return (bitcast<u32>(x) & 0x7f800000u) != 0x7f800000u;
}

fn pattern_failed(b: u32) -> bool {
    return atomicLoad(&status[b].inverted_step) != NONE
        || atomicLoad(&status[b].diverged_step) != NONE;
}

// ln(1 + x) = 2 atanh(s), s = x / (2 + x), by its odd series where
// |x| < 0.5 (|s| < 0.2: the first neglected term is below 0.2^17 / 17):
// accurate for small x, and independent of the accuracy of the
// adapter's log (software rasterisers approximate it).
fn log1p_f(x: f32) -> f32 {
    if (abs(x) < 0.5) {
        let s = x / (2.0 + x);
        let s2 = s * s;
        return 2.0 * s * (1.0 + s2 * (1.0 / 3.0 + s2 * (0.2 + s2 * (1.0 / 7.0 + s2 * (1.0 / 9.0 + s2 * (1.0 / 11.0 + s2 * (1.0 / 13.0 + s2 * (1.0 / 15.0))))))));
    }
    return log(1.0 + x);
}

// exp(x) by range reduction x = k ln 2 + r, |r| <= ln 2 / 2, a degree-9
// Taylor polynomial of exp(r) (relative error below 1e-9) and an exact
// power of two: the built-in exp of software rasterisers is a coarser
// approximation (llvmpipe's is off by ~1e-4 relative at x ~ 1).
fn exp_f(x: f32) -> f32 {
    let xc = clamp(x, -87.0, 88.0);
    let k = round(xc * 1.4426950408889634);
    let r = (xc - k * 0.693145751953125) - k * 1.428606765330187e-6;
    let p = 1.0 + r * (1.0 + r * (0.5 + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0 + r * (1.0 / 5040.0 + r * (1.0 / 40320.0 + r * (1.0 / 362880.0)))))))));
    // 2^k from its bits (k in [-126, 127] here): exact, unlike an
    // approximated exp2 inside ldexp.
    let ki = clamp(i32(k), -126, 127);
    return p * bitcast<f32>(u32(ki + 127) << 23u);
}

// exp(x) - 1 by its Taylor series where |x| < 0.5 (first neglected term
// below 0.5^12 / 12!), else exp(x) - 1.
fn expm1_f(x: f32) -> f32 {
    if (abs(x) < 0.5) {
        return x * (1.0 + x * (0.5 + x * (1.0 / 6.0 + x * (1.0 / 24.0 + x * (1.0 / 120.0 + x * (1.0 / 720.0 + x * (1.0 / 5040.0 + x * (1.0 / 40320.0 + x * (1.0 / 362880.0 + x * (1.0 / 3628800.0 + x * (1.0 / 39916800.0)))))))))));
    }
    return exp_f(x) - 1.0;
}

fn node_u(b: u32, n: u32) -> vec3<f32> {
    let i = (b * model.n_nodes + n) * 3u;
    return vec3<f32>(u[i], u[i + 1u], u[i + 2u]);
}

fn node_v(b: u32, n: u32) -> vec3<f32> {
    let i = (b * model.n_nodes + n) * 3u;
    return vec3<f32>(v[i], v[i + 1u], v[i + 2u]);
}

fn grad_b(e: u32, a: u32) -> vec3<f32> {
    return vec3<f32>(elements[e].b[3u * a], elements[e].b[3u * a + 1u], elements[e].b[3u * a + 2u]);
}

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

fn identity3() -> mat3x3<f32> {
    return mat3x3<f32>(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(0.0, 0.0, 1.0));
}

// det(I + H) - 1 = tr H + (sum of principal 2x2 minors of H) + det H.
fn det_minus_one(h: mat3x3<f32>) -> f32 {
    let tr = h[0].x + h[1].y + h[2].z;
    let m2 = (h[0].x * h[1].y - h[1].x * h[0].y)
        + (h[1].y * h[2].z - h[2].y * h[1].z)
        + (h[0].x * h[2].z - h[2].x * h[0].z);
    return tr + m2 + determinant(h);
}

// The cofactor matrix of F: F^-T = cof(F) / J.
fn cofactor(f: mat3x3<f32>) -> mat3x3<f32> {
    return mat3x3<f32>(cross(f[1], f[2]), cross(f[2], f[0]), cross(f[0], f[1]));
}

fn outer(a: vec3<f32>, b: vec3<f32>) -> mat3x3<f32> {
    return mat3x3<f32>(a * b.x, a * b.y, a * b.z);
}

// The signs h_ka of node a in the four hourglass base vectors h_k, the
// nodal patterns xi eta, eta zeta, zeta xi and xi eta zeta.
fn hourglass_signs(a: u32) -> vec4<f32> {
    let xi = select(-1.0, 1.0, a == 1u || a == 2u || a == 5u || a == 6u);
    let eta = select(-1.0, 1.0, a == 2u || a == 3u || a == 6u || a == 7u);
    let zeta = select(-1.0, 1.0, a >= 4u);
    return vec4<f32>(xi * eta, eta * zeta, zeta * xi, xi * eta * zeta);
}

fn hg_moment(e: u32, k: u32) -> vec3<f32> {
    return vec3<f32>(elements[e].hg_moments[3u * k], elements[e].hg_moments[3u * k + 1u], elements[e].hg_moments[3u * k + 2u]);
}

// The hourglass modes q_k = sum_a gamma_ka u_a = (h_k . u) / 8 - H d_k of
// element e (H = F - I), without the shape vectors gamma_k themselves.
fn hourglass_modes(e: u32, ua: array<vec3<f32>, 8>, h: mat3x3<f32>) -> array<vec3<f32>, 4> {
    var hu = array<vec3<f32>, 4>(vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0));
    for (var a = 0u; a < 8u; a++) {
        let s = hourglass_signs(a);
        hu[0] += ua[a] * s.x;
        hu[1] += ua[a] * s.y;
        hu[2] += ua[a] * s.z;
        hu[3] += ua[a] * s.w;
    }
    var q: array<vec3<f32>, 4>;
    for (var k = 0u; k < 4u; k++) {
        q[k] = hu[k] * 0.125 - h * hg_moment(e, k);
    }
    return q;
}

fn hourglass_tensor(e: u32) -> mat3x3<f32> {
    let k = elements[e].k_hg;
    return mat3x3<f32>(vec3<f32>(k[0], k[3], k[5]), vec3<f32>(k[3], k[1], k[4]), vec3<f32>(k[5], k[4], k[2]));
}

// ------------------------------------------------------------ activation

fn curve_at(c: Curve, t: f32) -> f32 {
    var a = 0.0;
    if (c.kind == 0u) {
        if (t >= c.start) {
            a = c.level;
        }
    } else if (c.kind == 1u) {
        if (t < c.start) {
            a = 0.0;
        } else if (c.rise <= 0.0 || t >= c.start + c.rise) {
            a = c.level;
        } else {
            a = c.level * (t - c.start) / c.rise;
        }
    } else if (c.n_points > 0u) {
        let first = curve_points[c.first_point];
        let last = curve_points[c.first_point + c.n_points - 1u];
        if (t <= first.x) {
            a = first.y;
        } else if (t >= last.x) {
            a = last.y;
        } else {
            // The first point later than t (there is one, and it is not the
            // first): the smallest k in [1, n - 1] with x_k > t, by bisection
            // (activation curves with dynamics have a knot every 0.5 ms).
            var k = 1u;
            var hi = c.n_points - 1u;
            while (k < hi) {
                let mid = (k + hi) / 2u;
                if (curve_points[c.first_point + mid].x <= t) {
                    k = mid + 1u;
                } else {
                    hi = mid;
                }
            }
            let p0 = curve_points[c.first_point + k - 1u];
            let p1 = curve_points[c.first_point + k];
            var w = 1.0;
            if (p1.x > p0.x) {
                w = (t - p0.x) / (p1.x - p0.x);
            }
            a = p0.y + w * (p1.y - p0.y);
        }
    }
    return clamp(a, 0.0, 1.0);
}

// Activation of channel `ch` of pattern `b` at time t: the sum of its curves, at most 1.
fn activation(b: u32, ch: u32, t: f32) -> f32 {
    let k = b * model.n_channels + ch;
    var s = 0.0;
    for (var i = curve_ranges[k]; i < curve_ranges[k + 1u]; i++) {
        s += curve_at(curves[i], t);
    }
    return min(s, 1.0);
}

// ------------------------------------------------------------ Yeoh

fn dw_di1bar(i1m3: f32) -> f32 {
    return model.c10 + 2.0 * model.c20 * i1m3 + 3.0 * model.c30 * i1m3 * i1m3;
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

// P = 2 W1 J^(-2/3) (F - (tr C / 3) F^-T)
//   + 2 C01 J^(-4/3) (I1 F - F C - (2/3) I2 F^-T) + kappa ln J F^-T
// (material::yeoh::first_piola).
fn yeoh_first_piola(f: mat3x3<f32>, inv: Invariants) -> mat3x3<f32> {
    let j = 1.0 + inv.jm1;
    let f_inv_t = cofactor(f) * (1.0 / j);
    return yeoh_isochoric_piola(f, inv) + f_inv_t * (model.kappa * inv.ln_j);
}

// The isochoric part P_iso of the above (material::yeoh::first_piola_isochoric).
fn yeoh_isochoric_piola(f: mat3x3<f32>, inv: Invariants) -> mat3x3<f32> {
    let j = 1.0 + inv.jm1;
    let f_inv_t = cofactor(f) * (1.0 / j);
    let w1 = dw_di1bar(inv.i1m3);
    var p = (f - f_inv_t * (inv.tr_c / 3.0)) * (2.0 * w1 * inv.j23);
    if (model.c01 != 0.0) {
        let c = transpose(f) * f;
        let trc2 = dot(c[0], c[0]) + dot(c[1], c[1]) + dot(c[2], c[2]);
        let i2 = 0.5 * (inv.tr_c * inv.tr_c - trc2);
        p += (f * inv.tr_c - f * c - f_inv_t * (2.0 / 3.0 * i2)) * (2.0 * model.c01 * inv.j23 * inv.j23);
    }
    return p;
}

fn yeoh_energy(f: mat3x3<f32>, inv: Invariants) -> f32 {
    let x = inv.i1m3;
    var w = model.c10 * x + model.c20 * x * x + model.c30 * x * x * x + 0.5 * model.kappa * inv.ln_j * inv.ln_j;
    if (model.c01 != 0.0) {
        let c = transpose(f) * f;
        let trc2 = dot(c[0], c[0]) + dot(c[1], c[1]) + dot(c[2], c[2]);
        let i2 = 0.5 * (inv.tr_c * inv.tr_c - trc2);
        w += model.c01 * (inv.j23 * inv.j23 * i2 - 3.0);
    }
    return w;
}

// ------------------------------------------------------------ Hill-type fibre

fn force_length(stretch: f32) -> f32 {
    let l = stretch / model.optimal_stretch;
    if (l >= 0.4 && l < 0.6) {
        return 9.0 * (l - 0.4) * (l - 0.4);
    } else if (l >= 0.6 && l <= 1.4) {
        return 1.0 - 4.0 * (1.0 - l) * (1.0 - l);
    } else if (l > 1.4 && l <= 1.6) {
        return 9.0 * (l - 1.6) * (l - 1.6);
    }
    return 0.0;
}

fn passive(stretch: f32) -> f32 {
    if (stretch <= 1.0) {
        return 0.0;
    } else if (stretch < model.linear_stretch) {
        return model.p1 * expm1_f(model.p2 * (stretch - 1.0));
    }
    return model.p3 * stretch + model.p4;
}

fn passive_energy(stretch: f32) -> f32 {
    var w = 0.0;
    if (stretch > 1.0) {
        let l = min(stretch, model.linear_stretch);
        w = model.p1 * (expm1_f(model.p2 * (l - 1.0)) / model.p2 - (l - 1.0));
        if (stretch >= model.linear_stretch) {
            let ls = model.linear_stretch;
            w += 0.5 * model.p3 * (stretch * stretch - ls * ls) + model.p4 * (stretch - ls);
        }
    }
    return model.sigma_max * w;
}

fn force_velocity(stretch_rate: f32) -> f32 {
    let x = stretch_rate / (model.vmax * model.optimal_stretch);
    if (x <= -1.0) {
        return 0.0;
    } else if (x < 0.0) {
        return (1.0 + x) / (1.0 - x / model.hill_k);
    }
    if (model.k_e <= 0.0) {
        return 1.0;
    }
    return 1.0 + (model.f_ecc - 1.0) * x / (x + model.k_e);
}

// The contractile rate after a step of h from `previous`, the stretch rate
// held (material::muscle::contractile_rate): r = rate + (previous - rate) exp(-h / tau).
fn contractile_rate(previous: f32, rate: f32, h: f32) -> f32 {
    return rate + (previous - rate) * exp_f(-h / model.ce_tau);
}

// s(lambda, r, a) at the contractile rate r.
fn fibre_nominal_stress(stretch: f32, rate: f32, a: f32) -> f32 {
    return model.sigma_max * (a * force_length(stretch) * force_velocity(rate) + passive(stretch));
}

// Upper bound of the fibre's tangent stiffness (Pa), as the CPU's
// muscle::fibre_stiffness_bound.
fn fibre_stiffness_bound(a: f32, stretch: f32) -> f32 {
    let l = max(stretch, 1.0);
    var dfp = model.p3;
    if (l < model.linear_stretch) {
        dfp = model.p1 * model.p2 * exp_f(model.p2 * (l - 1.0));
    }
    let active_part = a * 3.6 / model.optimal_stretch * model.f_ecc;
    let secant = (a * model.f_ecc + passive(l)) / (0.4 * model.optimal_stretch);
    // The series elastic element, sigma_max a fL / eps_se with fL <= 1.
    return model.sigma_max * (active_part + dfp + secant) + a * model.se_modulus;
}

fn fibre_dir(k: u32) -> vec3<f32> {
    return vec3<f32>(fibres[k].dir_x, fibres[k].dir_y, fibres[k].dir_z);
}

// The total first Piola-Kirchhoff stress of element e (Yeoh + fibres) at
// activation time t, and the largest fibre stretch. Each fibre's
// contractile rate advances from half step.parity of fibre_rate over
// h = step.dt_previous; the new rate is written to the other half when
// `store` (the element pass), not otherwise (the output pass).
struct Stress {
    p: mat3x3<f32>,
    max_stretch: f32,
}

fn element_stress(e: u32, b: u32, f: mat3x3<f32>, f_dot: mat3x3<f32>, inv: Invariants, t: f32, store: bool) -> Stress {
    var p = yeoh_first_piola(f, inv);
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
        let s = fibre_nominal_stress(stretch, r, activation(b, fibres[k].channel, t));
        p += outer(fa * (s / stretch), a0);
        max_stretch = max(max_stretch, stretch);
    }
    return Stress(p, max_stretch);
}

// ------------------------------------------------------------ Prony series

// First index of the internal variables of element e, pattern b, in half h.
fn history_index(h: u32, b: u32, e: u32) -> u32 {
    return ((h * model.batch + b) * model.n_elements + e) * model.history_stride;
}

// A symmetric tensor stored as [xx, yy, zz, xy, yz, zx] at history[i ..]
// (material::viscoelastic::sym_from_slice / sym_to_array).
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

fn prony_term(i: u32) -> vec2<f32> {
    if (i == 0u) {
        return vec2<f32>(model.prony_g0, model.prony_tau0);
    } else if (i == 1u) {
        return vec2<f32>(model.prony_g1, model.prony_tau1);
    }
    return vec2<f32>(model.prony_g2, model.prony_tau2);
}

// The viscous first Piola-Kirchhoff stress F sum_i Q_i(n) of element e,
// pattern b (backend::cpu::element_forces::viscous_stress and
// material::viscoelastic::update), with S_iso = F^-1 P_iso and h = step.dt_previous:
//
// Q_i(n) = exp(-h/tau_i) Q_i(n-1) + g_i (tau_i/h) (1 - exp(-h/tau_i)) (S_iso(n) - S_iso(n-1)),
//
// from the internal variables of half step.parity; S_iso(n) and the Q_i(n)
// are written to half 1 - step.parity when `store` (the element pass), not
// otherwise (the output pass's trial update). Zero for an elastic tissue.
// (1 - e^-x) / x is formed as -expm1(-x) / x, without cancellation in f32.
fn viscous_stress(e: u32, b: u32, f: mat3x3<f32>, inv: Invariants, store: bool) -> mat3x3<f32> {
    let zero = mat3x3<f32>(vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0));
    if (model.history_stride == 0u) {
        return zero;
    }
    let j = 1.0 + inv.jm1;
    let f_inv = transpose(cofactor(f)) * (1.0 / j);
    let s_iso = f_inv * yeoh_isochoric_piola(f, inv);
    let prev = history_index(step.parity, b, e);
    let next = history_index(1u - step.parity, b, e);
    let ds = s_iso - sym_load(prev);
    if (store) {
        sym_store(next, s_iso);
    }
    var total = zero;
    for (var i = 0u; i < 3u; i++) {
        let term = prony_term(i);
        var q = zero;
        if (term.x > 0.0) {
            let x = step.dt_previous / term.y;
            let decay = exp_f(-x);
            var factor = 1.0 - 0.5 * x;
            if (x >= 1e-6) {
                factor = -expm1_f(-x) / x;
            }
            q = sym_load(prev + 6u * (i + 1u)) * decay + ds * (term.x * factor);
        }
        if (store) {
            sym_store(next + 6u * (i + 1u), q);
        }
        total += q;
    }
    return f * total;
}
