// Term anchors (twin of src/terms/anchors.rs): the external origins of
// the extrinsic muscles, point-to-point Hill actuators on node sets.

// One strand of an external muscle anchor on one node (AnchorEntry of
// src/terms/anchors.rs with its anchor's point and channel copied in).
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

@group(0) @binding(19) var<storage, read> anchor_strands: array<AnchorStrand>;

// The pull of the external muscle anchors on a node at x = X + u(n) with
// half-step velocity v(n - 1/2), activation at t (= t(n), the element
// pass.s time), as anchor_force of src/terms/anchors.rs:
// f_i = w_i F_max a(t) fL(l / L) fV(ldot / L) (A - x) / l,
// l = |A - x|, ldot = -(A - x) . v / l, summed in the order of the table.
fn anchor_force(b: u32, nd: NodeData, x: vec3<f32>, vn: vec3<f32>, t: f32) -> vec3<f32> {
    var f = vec3<f32>(0.0);
    for (var k = nd.anchor_start; k < nd.anchor_start + nd.anchor_count; k++) {
        let s = anchor_strands[k];
        let a = activation(b, s.channel, t);
        if (a <= 0.0) {
            continue;
        }
        let d = vec3<f32>(s.pos_x, s.pos_y, s.pos_z) - x;
        let l = length(d);
        if (!(l > 0.0)) {
            continue;
        }
        let rate = -dot(d, vn) / l;
        let tension = s.max_force * a * force_length(l / s.rest_length) * force_velocity(rate / s.rest_length);
        f += d * (tension / l);
    }
    return f;
}
