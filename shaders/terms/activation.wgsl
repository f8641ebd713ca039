// Term activation (twin of src/terms/activation/mod.rs): each channel's
// activation curves, for a batch of patterns.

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

// The curves of channel ch of pattern b:
// curves[curve_ranges[b * n_channels + ch] .. curve_ranges[b * n_channels + ch + 1]].
@group(0) @binding(4) var<storage, read> curve_ranges: array<u32>;
@group(0) @binding(5) var<storage, read> curves: array<Curve>;
@group(0) @binding(6) var<storage, read> curve_points: array<vec2<f32>>;

// a(t) of one curve, clamped to [0, 1] (ActivationCurve::at).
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
