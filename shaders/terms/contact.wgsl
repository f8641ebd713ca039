// Term contact (twin of src/terms/contact.rs): penalty contact of surface
// nodes with rigid obstacles through signed-distance grids, and Coulomb
// friction with a stick anchor per node and obstacle.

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
    // The prescribed motion the obstacle moves with (NONE: it stands still).
    motion: u32,
    _pad2: u32,
}

@group(0) @binding(9) var<storage, read> obstacles: array<Obstacle>;
@group(0) @binding(10) var<storage, read> distances: array<f32>;
// Coulomb stick anchors, max(1, n_obstacles) per node: pattern b, node n,
// obstacle o at stick[(b * n_nodes + n) * max(1, n_obstacles) + o], the
// anchor displacement in xyz, w = 1 in contact, 0 not (the CPU's NaN).
// Written only by the node's own update.
@group(0) @binding(22) var<storage, read_write> stick: array<vec4<f32>>;

// Trilinear signed distance d and its gradient g at x, or inside = false
// outside the grid (as DistanceGrid::sample).
struct Sample {
    inside: bool,
    d: f32,
    g: vec3<f32>,
}

fn sample_distance(o: Obstacle, x: vec3<f32>) -> Sample {
    let origin = vec3<f32>(o.origin_x, o.origin_y, o.origin_z);
    let dims = vec3<u32>(o.dims_x, o.dims_y, o.dims_z);
    let s = (x - origin) / o.spacing;
    var cell = vec3<u32>(0u);
    var w = vec3<f32>(0.0);
    for (var a = 0u; a < 3u; a++) {
        if (!(s[a] >= 0.0) || s[a] >= f32(dims[a] - 1u)) {
            return Sample(false, 0.0, vec3<f32>(0.0));
        }
        let c = min(u32(floor(s[a])), dims[a] - 2u);
        cell[a] = c;
        w[a] = s[a] - f32(c);
    }
    let sy = dims.x;
    let sz = dims.x * dims.y;
    let i0 = o.offset + cell.x + dims.x * (cell.y + dims.y * cell.z);
    let c000 = distances[i0];
    let c100 = distances[i0 + 1u];
    let c010 = distances[i0 + sy];
    let c110 = distances[i0 + 1u + sy];
    let c001 = distances[i0 + sz];
    let c101 = distances[i0 + 1u + sz];
    let c011 = distances[i0 + sy + sz];
    let c111 = distances[i0 + 1u + sy + sz];
    let c00 = mix(c000, c100, w.x);
    let c10 = mix(c010, c110, w.x);
    let c01 = mix(c001, c101, w.x);
    let c11 = mix(c011, c111, w.x);
    let c0 = mix(c00, c10, w.y);
    let c1 = mix(c01, c11, w.y);
    let d = mix(c0, c1, w.z);
    let gx = mix(mix(c100 - c000, c110 - c010, w.y), mix(c101 - c001, c111 - c011, w.y), w.z);
    let gy = mix(c10 - c00, c11 - c01, w.z);
    let gz = c1 - c0;
    return Sample(true, d, vec3<f32>(gx, gy, gz) / o.spacing);
}

// The penalty force k (-d) g / |g| on a node at x, zero when not penetrating.
fn penalty_force(o: Obstacle, x: vec3<f32>, k: f32) -> vec3<f32> {
    let smp = sample_distance(o, x);
    if (smp.inside && smp.d < 0.0 && smp.d > -o.thickness) {
        let len = length(smp.g);
        if (len == 0.0) {
            return vec3<f32>(0.0);
        }
        return smp.g * (-smp.d * k / len);
    }
    return vec3<f32>(0.0);
}

// The Coulomb friction force on a node at x with displacement un (the
// compensated u(n)) and contact stiffness k (normal and tangential),
// updating its stick anchor (DistanceGrid::friction_force in
// src/terms/contact.rs): with n the unit normal and f_n = k (-d),
// s = (I - n n)(u - a); stick if k |s| <= mu_f f_n (f_t = -k s), else
// slide (f_t = -mu_f f_n s / |s|, a <- u - (mu_f f_n / k) s / |s|). Out
// of contact the anchor is forgotten (w = 0).
fn friction_force(o: Obstacle, x: vec3<f32>, un: vec3<f32>, k: f32, anchor: ptr<function, vec4<f32>>) -> vec3<f32> {
    let smp = sample_distance(o, x);
    var len = 0.0;
    if (o.friction > 0.0 && smp.inside && smp.d < 0.0 && smp.d > -o.thickness) {
        len = length(smp.g);
    }
    if (!(len > 0.0)) {
        *anchor = vec4<f32>(0.0);
        return vec3<f32>(0.0);
    }
    let n = smp.g / len;
    let f_n = -smp.d * k;
    if ((*anchor).w == 0.0) {
        *anchor = vec4<f32>(un, 1.0);
    }
    let r = un - (*anchor).xyz;
    let s = r - n * dot(r, n);
    let slip = length(s);
    let cap = o.friction * f_n;
    if (k * slip <= cap) {
        return s * (-k);
    }
    let t = s / slip;
    *anchor = vec4<f32>(un - t * (cap / k), 1.0);
    return t * (-cap);
}

// Where a moving obstacle stands during the step: its motion at t(n+1),
// the slot of `motions` the prescribed nodes read (as the CPU's
// NodeFactors::poses). A point at rest X is at x = c + R (X - c) + d.
struct Pose {
    moving: bool,
    // R, by columns.
    r: mat3x3<f32>,
    c: vec3<f32>,
    d: vec3<f32>,
}

fn obstacle_pose(o: Obstacle) -> Pose {
    if (o.motion == NONE) {
        return Pose(false, identity3(), vec3<f32>(0.0), vec3<f32>(0.0));
    }
    let mo = motions[step.motion_base + o.motion];
    // The rows of R - I are r0, r1, r2 (xyz), the translation in w.
    let rows = transpose(mat3x3<f32>(mo.r0.xyz, mo.r1.xyz, mo.r2.xyz)) + identity3();
    return Pose(true, rows, mo.centre.xyz, vec3<f32>(mo.r0.w, mo.r1.w, mo.r2.w));
}

// The rest-frame position of x: X = c + R^T (x - c - d).
fn pose_to_rest(p: Pose, x: vec3<f32>) -> vec3<f32> {
    return p.c + transpose(p.r) * (x - p.c - p.d);
}

// penalty_force with the obstacle at its pose (DistanceGrid::penalty_force_at).
fn penalty_force_at(o: Obstacle, p: Pose, x: vec3<f32>, k: f32) -> vec3<f32> {
    if (!p.moving) {
        return penalty_force(o, x, k);
    }
    return p.r * penalty_force(o, pose_to_rest(p, x), k);
}

// friction_force with the obstacle at its pose, for a node at x with
// reference position x0 and displacement un (DistanceGrid::friction_force_at):
// the displacement is taken in the obstacle's frame, u_o = X_o - x0.
fn friction_force_at(o: Obstacle, p: Pose, x: vec3<f32>, x0: vec3<f32>, un: vec3<f32>, k: f32, anchor: ptr<function, vec4<f32>>) -> vec3<f32> {
    if (!p.moving) {
        return friction_force(o, x, un, k, anchor);
    }
    let rest = pose_to_rest(p, x);
    return p.r * friction_force(o, rest, rest - x0, k, anchor);
}
