// glossa: the bindings every compute pass shares, and their accessors. A
// term declares its own bindings in its file (shaders/terms/); the GPU
// backend reads every pass's bindings from its assembled module (naga
// reflection) and binds its buffers by these names.

@group(0) @binding(0) var<uniform> model: ModelParams;
@group(0) @binding(1) var<uniform> step: StepParams;
@group(0) @binding(2) var<storage, read> elements: array<ElementData>;
@group(0) @binding(7) var<storage, read> nodes: array<NodeData>;
@group(0) @binding(8) var<storage, read> node_entries: array<u32>;
@group(0) @binding(11) var<storage, read> motions: array<Motion>;
@group(0) @binding(12) var<storage, read_write> u: array<f32>;
// Kahan compensation of u (what the last additions lost).
@group(0) @binding(13) var<storage, read_write> u_err: array<f32>;
@group(0) @binding(14) var<storage, read_write> v: array<f32>;
@group(0) @binding(15) var<storage, read_write> forces: array<f32>;
@group(0) @binding(16) var<storage, read_write> status: array<Status>;
@group(0) @binding(17) var<storage, read_write> dt_min: array<atomic<u32>>;

const NONE: u32 = 0xffffffffu;
const WG: u32 = 64u;

fn pattern_failed(b: u32) -> bool {
    return atomicLoad(&status[b].inverted_step) != NONE
        || atomicLoad(&status[b].diverged_step) != NONE;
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
