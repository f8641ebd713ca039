//! From the recording's frame to the model's, and where each sensor sits
//! on the model.
//!
//! An articulography recording is given relative to the speaker's upper
//! incisor, aligned with the occlusal plane: x forward, y to the left, z up
//! (the README of `../shared/data/ema-haskins`). glossa's head frame has
//! the same axes, and its default tongue's occlusal plane is horizontal (the
//! mandible's and the upper teeth's edges at z = 2.3 and 2.4 cm), so the
//! rigid transform is fixed by the model's upper incisor alone:
//!
//! x_model = I + s R p / 1000,   R = I (the two occlusal planes aligned),
//!
//! with I the model's upper incisor (the front of its upper-teeth obstacle
//! at the mid-line, [`upper_incisor`], or given), p in mm, and s an
//! optional uniform scale from the speaker to the model.
//!
//! Each target sensor is attached, at the first sample, to the nearest
//! point of the model's upper surface (the boundary faces that face up),
//! a material point that moves with that face's nodes ([`Attachment`]); the
//! distance from the registered sensor to that point is reported.

use crate::mesh::{Mesh, Obstacle};

/// The transform from the recording's frame to the model's.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Registration {
    /// The model's upper incisor, m: where the recording's origin lands.
    pub incisor_m: [f64; 3],
    /// The uniform scale from the speaker to the model.
    pub scale: f64,
}

impl Registration {
    /// A position of the recording (mm) in the model's frame (m).
    pub fn to_model(&self, p_mm: [f64; 3]) -> [f64; 3] {
        let s = self.scale * 1e-3;
        [
            self.incisor_m[0] + s * p_mm[0],
            self.incisor_m[1] + s * p_mm[1],
            self.incisor_m[2] + s * p_mm[2],
        ]
    }

    /// A displacement of the recording (mm) in the model's frame (m).
    pub fn displacement_to_model(&self, d_mm: [f64; 3]) -> [f64; 3] {
        let s = self.scale * 1e-3;
        [s * d_mm[0], s * d_mm[1], s * d_mm[2]]
    }

    /// A position of the model (m) in the recording's frame (mm).
    pub fn to_recording(&self, x_m: [f64; 3]) -> [f64; 3] {
        let s = 1e3 / self.scale;
        [
            s * (x_m[0] - self.incisor_m[0]),
            s * (x_m[1] - self.incisor_m[1]),
            s * (x_m[2] - self.incisor_m[2]),
        ]
    }
}

/// The model's upper incisor: the front of the obstacle `upper_teeth` at
/// the mid-line, at the height of its lowest edge (the incisal edge); None
/// when there is no such obstacle.
pub fn upper_incisor(obstacles: &[Obstacle]) -> Option<[f64; 3]> {
    let teeth = obstacles.iter().find(|o| o.name == "upper_teeth")?;
    let z_min = teeth
        .vertices
        .iter()
        .map(|v| v[2])
        .fold(f64::INFINITY, f64::min);
    let edge: Vec<&[f64; 3]> = teeth
        .vertices
        .iter()
        .filter(|v| (v[2] - z_min).abs() < 1e-9)
        .collect();
    let front = edge.iter().map(|v| v[0]).fold(f64::NEG_INFINITY, f64::max);
    front.is_finite().then_some([front, 0.0, z_min])
}

/// The model's lower incisor: the front of the obstacle `mandible` at the
/// mid-line, at the height of its top edge; None without that obstacle.
pub fn lower_incisor(obstacles: &[Obstacle]) -> Option<[f64; 3]> {
    let jaw = obstacles.iter().find(|o| o.name == "mandible")?;
    let z_max = jaw
        .vertices
        .iter()
        .map(|v| v[2])
        .fold(f64::NEG_INFINITY, f64::max);
    let front = jaw
        .vertices
        .iter()
        .filter(|v| (v[2] - z_max).abs() < 1e-9)
        .map(|v| v[0])
        .fold(f64::NEG_INFINITY, f64::max);
    front.is_finite().then_some([front, 0.0, z_max])
}

/// A material point of the model's surface: a point of a boundary
/// triangle, moving with its three nodes.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Attachment {
    pub nodes: [u32; 3],
    /// Barycentric weights (sum 1).
    pub weights: [f64; 3],
    /// Its rest position, m.
    pub point_m: [f64; 3],
    /// The distance from the sensor it was found for, m.
    pub distance_m: f64,
}

impl Attachment {
    /// Its displacement for the nodal displacements `u`, m.
    pub fn displacement(&self, u: &[[f64; 3]]) -> [f64; 3] {
        let mut d = [0.0; 3];
        for (n, w) in self.nodes.iter().zip(self.weights) {
            for i in 0..3 {
                d[i] += w * u[*n as usize][i];
            }
        }
        d
    }

    /// The attachment at a node itself (weight 1).
    pub fn at_node(mesh: &Mesh, node: u32) -> Attachment {
        Attachment {
            nodes: [node; 3],
            weights: [1.0, 0.0, 0.0],
            point_m: mesh.nodes[node as usize],
            distance_m: 0.0,
        }
    }
}

/// The boundary triangles (each face split as the renderer and the outline
/// split it) whose outward normal has an upward component above
/// `min_up` (its z over its length): the model's upper surface.
pub fn upper_surface(mesh: &Mesh, min_up: f64) -> Vec<[u32; 3]> {
    let mut out = Vec::new();
    for (_, q) in crate::mesh::boundary_faces(&mesh.elements, None) {
        for tri in [[q[0], q[1], q[2]], [q[0], q[2], q[3]]] {
            let [a, b, c] = tri.map(|n| mesh.nodes[n as usize]);
            let n = cross(sub(b, a), sub(c, a));
            let len = dot(n, n).sqrt();
            if len > 0.0 && n[2] / len > min_up {
                out.push(tri);
            }
        }
    }
    out
}

/// The nearest point to `p` on the triangles `surface` of `mesh`.
pub fn attach(mesh: &Mesh, surface: &[[u32; 3]], p: [f64; 3]) -> Option<Attachment> {
    let mut best: Option<Attachment> = None;
    for tri in surface {
        let [a, b, c] = tri.map(|n| mesh.nodes[n as usize]);
        let (q, w) = closest_on_triangle(p, a, b, c);
        let d = dot(sub(p, q), sub(p, q)).sqrt();
        if best.as_ref().is_none_or(|x| d < x.distance_m) {
            best = Some(Attachment {
                nodes: *tri,
                weights: w,
                point_m: q,
                distance_m: d,
            });
        }
    }
    best
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// The closest point of triangle abc to p and its barycentric weights
/// (Ericson, Real-Time Collision Detection, 5.1.5).
fn closest_on_triangle(p: [f64; 3], a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let ab = sub(b, a);
    let ac = sub(c, a);
    let ap = sub(p, a);
    let d1 = dot(ab, ap);
    let d2 = dot(ac, ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, [1.0, 0.0, 0.0]);
    }
    let bp = sub(p, b);
    let d3 = dot(ab, bp);
    let d4 = dot(ac, bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (b, [0.0, 1.0, 0.0]);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (
            [a[0] + v * ab[0], a[1] + v * ab[1], a[2] + v * ab[2]],
            [1.0 - v, v, 0.0],
        );
    }
    let cp = sub(p, c);
    let d5 = dot(ab, cp);
    let d6 = dot(ac, cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (c, [0.0, 0.0, 1.0]);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (
            [a[0] + w * ac[0], a[1] + w * ac[1], a[2] + w * ac[2]],
            [1.0 - w, 0.0, w],
        );
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (
            [
                b[0] + w * (c[0] - b[0]),
                b[1] + w * (c[1] - b[1]),
                b[2] + w * (c[2] - b[2]),
            ],
            [0.0, 1.0 - w, w],
        );
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    (
        [
            a[0] + ab[0] * v + ac[0] * w,
            a[1] + ab[1] * v + ac[1] * w,
            a[2] + ab[2] * v + ac[2] * w,
        ],
        [1.0 - v - w, v, w],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_on_and_above_a_block_attach_to_its_top() {
        let mesh = crate::mesh::block([2, 2, 1], [0.02, 0.02, 0.01]);
        let top = upper_surface(&mesh, 0.5);
        // Two triangles per top face.
        assert_eq!(top.len(), 8);
        let a = attach(&mesh, &top, [0.007, 0.013, 0.013]).unwrap();
        assert!((a.distance_m - 0.003).abs() < 1e-12);
        assert!((a.point_m[2] - 0.01).abs() < 1e-15);
        assert!((a.weights.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        // The point's displacement interpolates its nodes'.
        let u: Vec<[f64; 3]> = mesh.nodes.iter().map(|x| [0.0, 0.0, 2.0 * x[0]]).collect();
        let d = a.displacement(&u);
        assert!((d[2] - 2.0 * 0.007).abs() < 1e-12, "{d:?}");
    }

    #[test]
    fn registration_round_trips() {
        let r = Registration {
            incisor_m: [0.055, 0.0, 0.024],
            scale: 1.1,
        };
        let p = [-11.0, 0.5, -10.0];
        let x = r.to_model(p);
        let back = r.to_recording(x);
        for i in 0..3 {
            assert!((back[i] - p[i]).abs() < 1e-12);
        }
    }

    #[test]
    fn the_default_tongue_has_its_incisors() {
        let t = crate::mesh::tongue::generate(crate::mesh::tongue::Resolution::Coarse);
        let upper = upper_incisor(&t.obstacles).unwrap();
        let lower = lower_incisor(&t.obstacles).unwrap();
        // In front of the tongue's tip, by less than 2 cm, the lower
        // incisors behind the upper ones, both at the occlusal plane.
        let tip = t
            .mesh
            .nodes
            .iter()
            .map(|n| n[0])
            .fold(f64::NEG_INFINITY, f64::max);
        assert!(
            upper[0] > tip && upper[0] < tip + 0.02,
            "{upper:?}, tip {tip}"
        );
        assert!((upper[2] - 0.024).abs() < 1e-9 && (lower[2] - 0.023).abs() < 1e-9);
        assert!(lower[0] > tip && lower[0] < upper[0] + 1e-9, "{lower:?}");
    }
}
