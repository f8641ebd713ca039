// Term hourglass (twin of src/terms/hourglass.rs): the stiffness of the
// four hourglass modes of the one-point hexahedron, K = c_hg (32/5) mu V
// sum_a B_a (x) B_a (precomputed per element in ElementData.k_hg), through
// the hourglass moments d_k = (h_k . X) / 8.

struct HourglassParams {
    hourglass_coefficient: f32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

@group(1) @binding(4) var<uniform> hourglass: HourglassParams;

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

// The modes q_k = sum_a gamma_ka u_a = (h_k . u) / 8 - H d_k of element e
// (H = F - I), without the shape vectors gamma_k themselves (hourglass::modes).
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

// The energy 1/2 sum_k q_k . K q_k of the springs, K scaled by the
// element's stiffening s.
fn hourglass_energy(e: u32, q: array<vec3<f32>, 4>, s: f32) -> f32 {
    let kh = hourglass_tensor(e) * s;
    var hg = 0.0;
    for (var m = 0u; m < 4u; m++) {
        hg += dot(q[m], kh * q[m]);
    }
    return 0.5 * hg;
}

// The hourglass modes' share of the wave modulus, c_hg (32/5) mu / 8, Pa
// (hourglass::wave_modulus_pa).
fn hourglass_wave_modulus() -> f32 {
    return hourglass.hourglass_coefficient * (32.0 / 5.0) * (yeoh_shear_modulus() + ogden_shear_modulus()) / 8.0;
}

// The hourglass part of element e's nodal forces, as the element pass
// assembles them (hourglass::accumulate_forces): with w_k = K q_k, the
// gradient term m0 + sum_k w_k (x) d_k, and the w_k / 8, so that
// f_a = M B_a - sum_k h_ka w_k / 8.
struct HourglassForces {
    m: mat3x3<f32>,
    w: array<vec3<f32>, 4>,
}

// K is scaled by the element's stiffening s.
fn accumulate_hourglass_forces(e: u32, q: array<vec3<f32>, 4>, m0: mat3x3<f32>, s: f32) -> HourglassForces {
    let kh = hourglass_tensor(e) * s;
    var m = m0;
    var w: array<vec3<f32>, 4>;
    for (var mode = 0u; mode < 4u; mode++) {
        let d = hg_moment(e, mode);
        let wk = kh * q[mode];
        m += mat3x3<f32>(wk * d.x, wk * d.y, wk * d.z);
        w[mode] = wk * 0.125;
    }
    return HourglassForces(m, w);
}
