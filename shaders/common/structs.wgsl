// glossa: the structs that every compute pass shares (the terms' own
// structs are in shaders/terms/).
//
// f32 throughout. The state is the displacement u (not the position x = X + u),
// so that f32 keeps its precision on small motions; J - 1, ln J and
// J^(-2/3) - 1 are formed from H = du/dX directly, without the cancellation of
// 1 + (small) - 1.
//
// KEEP IN SYNC: every struct has a #[repr(C)] bytemuck twin of the same
// name (src/backend/gpu/layout.rs, or the term's src/terms/<term>.rs for
// its parameters); tests/gpu.rs checks their member offsets and sizes with
// naga's reflection against std::mem::offset_of!.
//
// Batch layout: pattern b of a chunk owns u[(b * n_nodes + n) * 3 + i],
// forces[((b * n_elements + e) * 8 + a) * 3 + i] and status[b]; the
// terms' per-pattern arrays say their own layout. Invocation
// global_invocation_id.x is the element (or node), .y the pattern.

// The counts of the model and the chunk, and the loads.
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
    // 1 if any obstacle has friction (Model::has_friction): the node pass
    // then runs the friction law on every obstacle, as the CPU.
    has_friction: u32,
    density_kg_m3: f32,
    damping_alpha_per_s: f32,
    _pad0: u32,
    gravity_x: f32,
    gravity_y: f32,
    gravity_z: f32,
    _pad1: u32,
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
    // The half of the ping-pong internal-variable arrays (history,
    // fibre_rate) that the previous element pass wrote: this element pass
    // reads it and writes half 1 - parity; the output pass reads it.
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
    // The element's density over the tissue's (mass scaling), for its
    // critical step.
    mass_scale: f32,
    _pad1: u32,
    _pad2: u32,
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

// A prescribed rigid motion at one step: rows of R - I with the translation
// d in w, and the centre c; displacement = (R - I)(X - c) + d.
struct Motion {
    r0: vec4<f32>,
    r1: vec4<f32>,
    r2: vec4<f32>,
    centre: vec4<f32>,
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
