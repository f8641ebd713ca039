// Off-screen mesh rendering for glossa::render: one pipeline for opaque and
// one for translucent triangles (same shader, different blend and depth
// state). Keep `Uniforms` in sync with `Uniforms` in src/render/gpu.rs and
// `VertexIn` with `Vertex` in src/render/geometry.rs.

const LUT_SIZE: u32 = 256u;
const FLAG_FIELD: u32 = 1u;
const FLAG_UNLIT: u32 = 2u;

struct Uniforms {
    view_proj: mat4x4<f32>,
    // Unit vector toward the light (the camera: a headlight), w unused.
    light_dir: vec4<f32>,
    // Kept half-space dot(clip.xyz, x) >= clip.w; xyz = 0 and w < 0 keeps all.
    clip: vec4<f32>,
    // x: field value at the bottom of the map, y: 1 / (top - bottom),
    // z: ambient, w: diffuse weight.
    range: vec4<f32>,
    lut: array<vec4<f32>, LUT_SIZE>,
}

@group(0) @binding(0) var<uniform> u: Uniforms;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) value: f32,
    @location(2) normal: vec3<f32>,
    @location(3) flags: u32,
    @location(4) color: vec4<f32>,
}

struct VertexOut {
    @builtin(position) clip_position: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) value: f32,
    @location(2) normal: vec3<f32>,
    @location(3) @interpolate(flat) flags: u32,
    @location(4) color: vec4<f32>,
}

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip_position = u.view_proj * vec4<f32>(v.position, 1.0);
    out.world = v.position;
    out.value = v.value;
    out.normal = v.normal;
    out.flags = v.flags;
    out.color = v.color;
    return out;
}

fn colour_map(value: f32) -> vec3<f32> {
    let t = clamp((value - u.range.x) * u.range.y, 0.0, 1.0);
    let x = t * f32(LUT_SIZE - 1u);
    let i = min(u32(floor(x)), LUT_SIZE - 2u);
    let f = x - f32(i);
    return mix(u.lut[i].rgb, u.lut[i + 1u].rgb, f);
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    if (dot(u.clip.xyz, in.world) < u.clip.w) {
        discard;
    }
    var rgb = in.color.rgb;
    if ((in.flags & FLAG_FIELD) != 0u) {
        rgb = colour_map(in.value);
    }
    if ((in.flags & FLAG_UNLIT) == 0u) {
        let len = length(in.normal);
        var shade = 1.0;
        if (len > 0.0) {
            // Two-sided headlight.
            let d = abs(dot(in.normal / len, u.light_dir.xyz));
            shade = u.range.z + u.range.w * d;
        }
        rgb = rgb * shade;
    }
    return vec4<f32>(clamp(rgb, vec3<f32>(0.0), vec3<f32>(1.0)), in.color.a);
}
