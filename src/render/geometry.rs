//! What the renderer draws, built on the CPU from a hexahedral frame:
//! boundary faces (faces used by exactly one element of a set), the polygons
//! where a clipping plane cuts the elements, their smooth normals and the
//! scalar each vertex carries, as triangle soups ready for the GPU.

pub use crate::mesh::boundary_faces;
use bytemuck::{Pod, Zeroable};

/// Six tetrahedra around the 0-6 diagonal that fill a hexahedron; used to
/// slice an element with a plane into exact (piecewise linear) polygons.
const HEX_TETS: [[usize; 4]; 6] = [
    [0, 1, 2, 6],
    [0, 2, 3, 6],
    [0, 3, 7, 6],
    [0, 7, 4, 6],
    [0, 4, 5, 6],
    [0, 5, 1, 6],
];

/// Vertex flag: colour from the colour map at `value` (else `color`).
pub const FLAG_FIELD: u32 = 1;
/// Vertex flag: no lighting (colour as given).
pub const FLAG_UNLIT: u32 = 2;

/// One vertex as the GPU reads it. Keep in sync with `VertexIn` in
/// `shaders/render/mesh.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct Vertex {
    pub position: [f32; 3],
    /// The field value, in display units (mm, %, kPa).
    pub value: f32,
    pub normal: [f32; 3],
    pub flags: u32,
    /// RGBA in [0, 1]; alpha is used for every vertex, RGB only without
    /// [`FLAG_FIELD`].
    pub color: [f32; 4],
}

/// A triangle soup split by how it is drawn.
#[derive(Clone, Debug, Default)]
pub struct DrawList {
    /// Drawn first, depth-tested and depth-writing.
    pub opaque: Vec<[Vertex; 3]>,
    /// Drawn after, back to front (sorted per view), depth-tested only.
    pub translucent: Vec<[Vertex; 3]>,
}

impl DrawList {
    pub fn append(&mut self, other: DrawList) {
        self.opaque.extend(other.opaque);
        self.translucent.extend(other.translucent);
    }

    /// Every vertex position, for framing.
    pub fn positions(&self) -> impl Iterator<Item = [f32; 3]> + '_ {
        self.opaque
            .iter()
            .chain(&self.translucent)
            .flat_map(|t| t.iter().map(|v| v.position))
    }
}

/// A half-space `dot(normal, x) >= offset` that is kept; the rest is cut
/// away (on the GPU by discarding fragments, on the CPU by slicing elements).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClipPlane {
    pub normal: [f64; 3],
    pub offset: f64,
}

impl ClipPlane {
    /// Keeps the subject's left half, y >= 0. The plane sits a tenth of a
    /// micrometre to the left of y = 0 so that mid-sagittal nodes (y = 0 up
    /// to round-off) are all cut away: the cut runs through the kept
    /// elements next to the plane, and cut faces carry their cell values.
    pub fn mid_sagittal() -> ClipPlane {
        ClipPlane {
            normal: [0.0, 1.0, 0.0],
            offset: 1e-7,
        }
    }

    pub fn distance(&self, p: [f64; 3]) -> f64 {
        dot(self.normal, p) - self.offset
    }
}

/// A scalar field in display units, on nodes or on elements.
#[derive(Clone, Debug, PartialEq)]
pub enum Scalar {
    Point(Vec<f64>),
    Cell(Vec<f64>),
}

impl Scalar {
    /// The smallest and largest finite value, if any.
    pub fn range(&self) -> Option<(f64, f64)> {
        let v = match self {
            Scalar::Point(v) | Scalar::Cell(v) => v,
        };
        let mut r: Option<(f64, f64)> = None;
        for &x in v.iter().filter(|x| x.is_finite()) {
            r = Some(match r {
                None => (x, x),
                Some((a, b)) => (a.min(x), b.max(x)),
            });
        }
        r
    }

    /// The range over the elements flagged in `subset` (and their nodes).
    pub fn range_over(&self, cells: &[[u32; 8]], subset: &[bool]) -> Option<(f64, f64)> {
        let mut r: Option<(f64, f64)> = None;
        let mut add = |x: f64| {
            if x.is_finite() {
                r = Some(match r {
                    None => (x, x),
                    Some((a, b)) => (a.min(x), b.max(x)),
                });
            }
        };
        for (e, c) in cells.iter().enumerate() {
            if !subset.get(e).copied().unwrap_or(false) {
                continue;
            }
            match self {
                Scalar::Cell(v) => add(v[e]),
                Scalar::Point(v) => c.iter().for_each(|&n| add(v[n as usize])),
            }
        }
        r
    }
}

/// One triangle of a cut polygon: the element it lies in, its corners, and
/// for each corner the two nodes and the weight of the second
/// (x = (1 - w) x_a + w x_b), so that point fields can be interpolated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CutTriangle {
    pub element: usize,
    pub corners: [[f64; 3]; 3],
    pub edges: [(u32, u32, f64); 3],
}

/// Slices each element flagged in `subset` (all when `None`) with the plane,
/// through six tetrahedra per hexahedron: the triangles lie on the plane and
/// cover the section of the mesh.
pub fn cut_triangles(
    points: &[[f64; 3]],
    cells: &[[u32; 8]],
    subset: Option<&[bool]>,
    plane: ClipPlane,
) -> Vec<CutTriangle> {
    let mut out = Vec::new();
    for (e, c) in cells.iter().enumerate() {
        if !subset.is_none_or(|s| s.get(e).copied().unwrap_or(false)) {
            continue;
        }
        let d: Vec<f64> = c
            .iter()
            .map(|&n| plane.distance(points[n as usize]))
            .collect();
        if d.iter().all(|&x| x >= 0.0) || d.iter().all(|&x| x < 0.0) {
            continue;
        }
        for t in HEX_TETS {
            let ins: Vec<usize> = t.iter().copied().filter(|&k| d[k] >= 0.0).collect();
            let outs: Vec<usize> = t.iter().copied().filter(|&k| d[k] < 0.0).collect();
            if ins.is_empty() || outs.is_empty() {
                continue;
            }
            let cross = |a: usize, b: usize| -> ([f64; 3], (u32, u32, f64)) {
                let w = d[a] / (d[a] - d[b]);
                let pa = points[c[a] as usize];
                let pb = points[c[b] as usize];
                (lerp3(pa, pb, w), (c[a], c[b], w))
            };
            let mut poly = Vec::with_capacity(4);
            match (ins.len(), outs.len()) {
                (1, 3) => {
                    for &o in &outs {
                        poly.push(cross(ins[0], o));
                    }
                }
                (3, 1) => {
                    for &i in &ins {
                        poly.push(cross(i, outs[0]));
                    }
                }
                _ => {
                    // Two in, two out: a quad, in cyclic order.
                    let (i0, i1, o0, o1) = (ins[0], ins[1], outs[0], outs[1]);
                    poly.push(cross(i0, o0));
                    poly.push(cross(i0, o1));
                    poly.push(cross(i1, o1));
                    poly.push(cross(i1, o0));
                }
            }
            for k in 1..poly.len() - 1 {
                let tri = [poly[0], poly[k], poly[k + 1]];
                let area = norm(cross3(sub3(tri[1].0, tri[0].0), sub3(tri[2].0, tri[0].0)));
                if area <= 0.0 {
                    continue;
                }
                out.push(CutTriangle {
                    element: e,
                    corners: [tri[0].0, tri[1].0, tri[2].0],
                    edges: [tri[0].1, tri[1].1, tri[2].1],
                });
            }
        }
    }
    out
}

/// Area-weighted node normals of a set of quads (zero for nodes not on them).
pub fn node_normals(points: &[[f64; 3]], faces: &[(usize, [u32; 4])]) -> Vec<[f64; 3]> {
    let mut n = vec![[0.0; 3]; points.len()];
    for (_, q) in faces {
        let p: Vec<[f64; 3]> = q.iter().map(|&i| points[i as usize]).collect();
        // The quad's vector area (half the cross product of its diagonals).
        let a = cross3(sub3(p[2], p[0]), sub3(p[3], p[1]));
        for &i in q {
            for k in 0..3 {
                n[i as usize][k] += a[k];
            }
        }
    }
    for v in &mut n {
        let l = norm(*v);
        if l > 0.0 {
            *v = [v[0] / l, v[1] / l, v[2] / l];
        }
    }
    n
}

/// How one surface group is painted.
#[derive(Clone, Copy, Debug)]
pub struct Paint {
    /// RGBA; RGB ignored when `field` is set.
    pub color: [f32; 4],
    pub field: bool,
    pub lit: bool,
}

impl Paint {
    fn flags(&self) -> u32 {
        (if self.field { FLAG_FIELD } else { 0 }) | (if self.lit { 0 } else { FLAG_UNLIT })
    }
}

fn vertex(p: [f64; 3], n: [f64; 3], value: f64, paint: &Paint) -> Vertex {
    Vertex {
        position: [p[0] as f32, p[1] as f32, p[2] as f32],
        value: value as f32,
        normal: [n[0] as f32, n[1] as f32, n[2] as f32],
        flags: paint.flags(),
        color: paint.color,
    }
}

/// Triangles of the boundary quads (split along the 0-2 diagonal).
pub fn face_triangles(
    points: &[[f64; 3]],
    faces: &[(usize, [u32; 4])],
    normals: &[[f64; 3]],
    scalar: Option<&Scalar>,
    paint: &Paint,
) -> Vec<[Vertex; 3]> {
    let value = |e: usize, n: u32| -> f64 {
        match scalar {
            Some(Scalar::Point(v)) => v[n as usize],
            Some(Scalar::Cell(v)) => v[e],
            None => 0.0,
        }
    };
    let mut out = Vec::with_capacity(2 * faces.len());
    for &(e, q) in faces {
        let v = |k: usize| {
            let i = q[k];
            vertex(points[i as usize], normals[i as usize], value(e, i), paint)
        };
        out.push([v(0), v(1), v(2)]);
        out.push([v(0), v(2), v(3)]);
    }
    out
}

/// Triangles of cut polygons, with the plane's normal and the field value
/// interpolated along the cut edges (or the element's value).
pub fn cut_vertex_triangles(
    cuts: &[CutTriangle],
    plane: ClipPlane,
    scalar: Option<&Scalar>,
    paint: &Paint,
) -> Vec<[Vertex; 3]> {
    cuts.iter()
        .map(|t| {
            let v = |k: usize| {
                let (a, b, w) = t.edges[k];
                let value = match scalar {
                    Some(Scalar::Point(v)) => (1.0 - w) * v[a as usize] + w * v[b as usize],
                    Some(Scalar::Cell(v)) => v[t.element],
                    None => 0.0,
                };
                vertex(t.corners[k], plane.normal, value, paint)
            };
            [v(0), v(1), v(2)]
        })
        .collect()
}

/// Triangles of a triangle surface (an obstacle) with smooth normals.
pub fn surface_triangles(
    vertices: &[[f64; 3]],
    triangles: &[[u32; 3]],
    paint: &Paint,
) -> Vec<[Vertex; 3]> {
    let mut n = vec![[0.0; 3]; vertices.len()];
    for t in triangles {
        let p = t.map(|i| vertices[i as usize]);
        let a = cross3(sub3(p[1], p[0]), sub3(p[2], p[0]));
        for &i in t {
            for k in 0..3 {
                n[i as usize][k] += a[k];
            }
        }
    }
    triangles
        .iter()
        .map(|t| {
            t.map(|i| {
                let v = n[i as usize];
                let l = norm(v).max(1e-300);
                vertex(
                    vertices[i as usize],
                    [v[0] / l, v[1] / l, v[2] / l],
                    0.0,
                    paint,
                )
            })
        })
        .collect()
}

/// The paints of the two parts of a mesh.
pub struct MeshPaint {
    pub opaque: Paint,
    pub translucent: Paint,
}

/// The triangles of a hexahedral mesh as the renderer shows it: the
/// boundary of the whole mesh, or of the `highlight` elements opaque and the
/// rest translucent; with `clip`, the polygons on the plane (the shader
/// discards the far side of everything).
pub fn mesh_draw_list(
    points: &[[f64; 3]],
    cells: &[[u32; 8]],
    scalar: Option<&Scalar>,
    highlight: Option<&[bool]>,
    clip: Option<ClipPlane>,
    paint: &MeshPaint,
) -> DrawList {
    let mut list = DrawList::default();
    let all = boundary_faces(cells, None);
    let normals = node_normals(points, &all);
    match highlight {
        None => {
            list.opaque = face_triangles(points, &all, &normals, scalar, &paint.opaque);
            if let Some(plane) = clip {
                let cuts = cut_triangles(points, cells, None, plane);
                list.opaque
                    .extend(cut_vertex_triangles(&cuts, plane, scalar, &paint.opaque));
            }
        }
        Some(h) => {
            let inside = |e: usize| h.get(e).copied().unwrap_or(false);
            let muscle_faces = boundary_faces(cells, Some(h));
            let muscle_normals = node_normals(points, &muscle_faces);
            list.opaque = face_triangles(
                points,
                &muscle_faces,
                &muscle_normals,
                scalar,
                &paint.opaque,
            );
            let rest: Vec<(usize, [u32; 4])> =
                all.iter().copied().filter(|&(e, _)| !inside(e)).collect();
            list.translucent = face_triangles(points, &rest, &normals, scalar, &paint.translucent);
            if let Some(plane) = clip {
                let cuts = cut_triangles(points, cells, None, plane);
                let (m, r): (Vec<CutTriangle>, Vec<CutTriangle>) =
                    cuts.into_iter().partition(|t| inside(t.element));
                list.opaque
                    .extend(cut_vertex_triangles(&m, plane, scalar, &paint.opaque));
                list.translucent.extend(cut_vertex_triangles(
                    &r,
                    plane,
                    scalar,
                    &paint.translucent,
                ));
            }
        }
    }
    list
}

/// The section of a triangle surface by a plane, as flat ribbons of
/// `width` lying in the plane (moved `lift` along its normal), each segment
/// extended by half the width at both ends so that consecutive ones join.
pub fn section_ribbons(
    vertices: &[[f64; 3]],
    triangles: &[[u32; 3]],
    plane: ClipPlane,
    width: f64,
    lift: f64,
    paint: &Paint,
) -> Vec<[Vertex; 3]> {
    let mut out = Vec::new();
    let n = plane.normal;
    for t in triangles {
        let p = t.map(|i| vertices[i as usize]);
        let d = p.map(|q| plane.distance(q));
        let mut pts = Vec::with_capacity(2);
        for k in 0..3 {
            let (a, b) = (k, (k + 1) % 3);
            if (d[a] >= 0.0) != (d[b] >= 0.0) {
                pts.push(lerp3(p[a], p[b], d[a] / (d[a] - d[b])));
            }
        }
        if pts.len() != 2 {
            continue;
        }
        let (a, b) = (pts[0], pts[1]);
        let along = sub3(b, a);
        let len = norm(along);
        if len <= 0.0 {
            continue;
        }
        let e = [along[0] / len, along[1] / len, along[2] / len];
        let side = cross3(e, n);
        let h = 0.5 * width;
        let corner = |q: [f64; 3], s_along: f64, s_side: f64| {
            let mut c = [0.0; 3];
            for k in 0..3 {
                c[k] = q[k] + s_along * h * e[k] + s_side * h * side[k] + lift * n[k];
            }
            vertex(c, n, 0.0, paint)
        };
        let (a0, a1) = (corner(a, -1.0, -1.0), corner(a, -1.0, 1.0));
        let (b0, b1) = (corner(b, 1.0, -1.0), corner(b, 1.0, 1.0));
        out.push([a0, b0, b1]);
        out.push([a0, b1, a1]);
    }
    out
}

pub(crate) fn sub3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
pub(crate) fn cross3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
pub(crate) fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}
fn lerp3(a: [f64; 3], b: [f64; 3], w: f64) -> [f64; 3] {
    [
        a[0] + w * (b[0] - a[0]),
        a[1] + w * (b[1] - a[1]),
        a[2] + w * (b[2] - a[2]),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_cubes() -> (Vec<[f64; 3]>, Vec<[u32; 8]>) {
        let m = crate::mesh::block([2, 1, 1], [2.0, 1.0, 1.0]);
        (m.nodes, m.elements)
    }

    #[test]
    fn boundary_of_two_cubes_has_ten_faces() {
        let (_, c) = two_cubes();
        assert_eq!(boundary_faces(&c, None).len(), 10);
        assert_eq!(boundary_faces(&c, Some(&[true, false])).len(), 6);
    }

    #[test]
    fn cut_covers_the_section() {
        let (mut p, c) = two_cubes();
        for x in &mut p {
            x[1] -= 0.5; // y in [-0.5, 0.5]
        }
        let cuts = cut_triangles(&p, &c, None, ClipPlane::mid_sagittal());
        let area: f64 = cuts
            .iter()
            .map(|t| {
                0.5 * norm(cross3(
                    sub3(t.corners[1], t.corners[0]),
                    sub3(t.corners[2], t.corners[0]),
                ))
            })
            .sum();
        assert!((area - 2.0).abs() < 1e-9, "section area {area}");
        assert!(cuts
            .iter()
            .all(|t| t.corners.iter().all(|q| (q[1] - 1e-7).abs() < 1e-12)));
    }
}
