//! Rigid obstacles as triangle surfaces: hard and soft palate, mandible with
//! lower teeth, pharyngeal wall.
//!
//! An obstacle is a one-sided surface: each triangle's normal (by the
//! right-hand rule on its vertex order) points to the side where the tongue
//! may be. A point is in contact when its signed distance to the nearest
//! triangle, measured along that side, is negative and within the
//! obstacle's `thickness` (so that a point far behind an open surface is not
//! pulled through it).
//!
//! Most obstacles are open sheets (a wall, a floor). A point whose nearest
//! point on the sheet lies on its open border (an edge of one triangle
//! only) is beside the sheet, not behind it: its distance is taken as
//! positive whichever side of the nearest triangle's plane it is on.
//! Otherwise the plane's sign, extended past the border, turns the free
//! space beyond it, on the far side of that plane, into a "penetration" as
//! deep as the distance to the border (up to the thickness), and the
//! distance grid interpolates across the sign's jump there: a node 1.5 cm
//! past the anterior floor's back edge, just on the near side of the
//! plane (exact distance +15 mm), read -1 to -5 mm from the grid and was
//! kicked by the penalty until an element inverted.

use super::MeshError;

/// The folder of a run's output where the obstacles it used are kept (as
/// `NAME.obj`), so that `glossa render` draws them from any folder.
pub const RUN_OBSTACLES_DIR: &str = "obstacles";

/// Writes `obstacles` as `dir/NAME.obj` (with their thickness), after
/// removing the .obj files an earlier run left in `dir`: the folder then
/// holds this run's obstacles and no others (none when it used none).
pub fn write_obstacles(dir: &std::path::Path, obstacles: &[Obstacle]) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("obj"))
        {
            std::fs::remove_file(&path)?;
        }
    }
    let mut names = std::collections::HashSet::new();
    for (k, o) in obstacles.iter().enumerate() {
        let name = if names.insert(o.name.as_str()) {
            o.name.clone()
        } else {
            format!("{}_{k}", o.name)
        };
        super::vtu::write_atomic(&dir.join(format!("{name}.obj")), o.to_obj().as_bytes())?;
    }
    Ok(())
}

/// A rigid triangle surface.
#[derive(Clone, Debug, PartialEq)]
pub struct Obstacle {
    pub name: String,
    /// Vertex positions, m.
    pub vertices: Vec<[f64; 3]>,
    /// Triangles as vertex indices, counter-clockwise seen from the free side.
    pub triangles: Vec<[u32; 3]>,
    /// How far behind the surface a point still counts as penetrating, m.
    pub thickness: f64,
}

/// a - b.
pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
/// a . b.
pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
/// a x b.
pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Whether the point `q` of triangle (a, b, c) lies on one of the edges
/// flagged in `open`, in the order (a, b), (b, c), (c, a): its barycentric
/// coordinate opposite that edge is zero (to 1e-9).
pub fn on_open_edge(q: [f64; 3], a: [f64; 3], b: [f64; 3], c: [f64; 3], open: [bool; 3]) -> bool {
    if !(open[0] || open[1] || open[2]) {
        return false;
    }
    let ab = sub(b, a);
    let ac = sub(c, a);
    let aq = sub(q, a);
    let (d00, d01, d11) = (dot(ab, ab), dot(ab, ac), dot(ac, ac));
    let (d20, d21) = (dot(aq, ab), dot(aq, ac));
    let denom = d00 * d11 - d01 * d01;
    if !(denom > 0.0) {
        return false;
    }
    let v = (d11 * d20 - d01 * d21) / denom;
    let w = (d00 * d21 - d01 * d20) / denom;
    let u = 1.0 - v - w;
    const EPS: f64 = 1e-9;
    (open[0] && w <= EPS) || (open[1] && u <= EPS) || (open[2] && v <= EPS)
}

/// Closest point to `p` on triangle (a, b, c) (Ericson, Real-Time Collision
/// Detection, 5.1.5).
pub fn closest_point_on_triangle(p: [f64; 3], a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> [f64; 3] {
    let ab = sub(b, a);
    let ac = sub(c, a);
    let ap = sub(p, a);
    let d1 = dot(ab, ap);
    let d2 = dot(ac, ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = sub(p, b);
    let d3 = dot(ab, bp);
    let d4 = dot(ac, bp);
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return [a[0] + v * ab[0], a[1] + v * ab[1], a[2] + v * ab[2]];
    }
    let cp = sub(p, c);
    let d5 = dot(ab, cp);
    let d6 = dot(ac, cp);
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return [a[0] + w * ac[0], a[1] + w * ac[1], a[2] + w * ac[2]];
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return [
            b[0] + w * (c[0] - b[0]),
            b[1] + w * (c[1] - b[1]),
            b[2] + w * (c[2] - b[2]),
        ];
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    [
        a[0] + ab[0] * v + ac[0] * w,
        a[1] + ab[1] * v + ac[1] * w,
        a[2] + ab[2] * v + ac[2] * w,
    ]
}

impl Obstacle {
    /// For each triangle, which of its edges (a, b), (b, c), (c, a) are open:
    /// used by no other triangle (the border of the sheet).
    pub fn open_edges(&self) -> Vec<[bool; 3]> {
        let mut count: std::collections::HashMap<(u32, u32), u32> =
            std::collections::HashMap::new();
        let key = |a: u32, b: u32| (a.min(b), a.max(b));
        for t in &self.triangles {
            for e in 0..3 {
                *count.entry(key(t[e], t[(e + 1) % 3])).or_insert(0) += 1;
            }
        }
        self.triangles
            .iter()
            .map(|t| [0, 1, 2].map(|e| count[&key(t[e], t[(e + 1) % 3])] == 1))
            .collect()
    }

    /// Signed distance of `p` to the surface (positive on the free side, and
    /// beside an open border), and the unit direction in which a penetrating
    /// point must move to leave (the nearest triangle's normal). Brute force
    /// over all triangles: used by tests and tools, never per step.
    pub fn signed_distance(&self, p: [f64; 3]) -> (f64, [f64; 3]) {
        let open = self.open_edges();
        let mut best = (f64::INFINITY, 0.0, [0.0, 0.0, 1.0]);
        for (t, open) in self.triangles.iter().zip(open) {
            let a = self.vertices[t[0] as usize];
            let b = self.vertices[t[1] as usize];
            let c = self.vertices[t[2] as usize];
            let q = closest_point_on_triangle(p, a, b, c);
            let d = sub(p, q);
            let dist2 = dot(d, d);
            if dist2 < best.0 {
                let n = cross(sub(b, a), sub(c, a));
                let len = dot(n, n).sqrt();
                if len == 0.0 {
                    continue;
                }
                let n = [n[0] / len, n[1] / len, n[2] / len];
                let dist = dist2.sqrt();
                // Sign by the side of the nearest triangle's plane, unless
                // the nearest point is on the open border.
                let behind = dot(d, n) < 0.0 && !on_open_edge(q, a, b, c, open);
                let s = if behind { -1.0 } else { 1.0 };
                best = (dist2, s * dist, n);
            }
        }
        (best.1, best.2)
    }

    /// Checks indices and triangle areas.
    pub fn validate(&self, file: &str) -> Result<(), MeshError> {
        if self.triangles.is_empty() {
            return Err(MeshError::Invalid {
                file: file.into(),
                message: format!("obstacle '{}' has no triangles", self.name),
            });
        }
        for (i, t) in self.triangles.iter().enumerate() {
            if t.iter().any(|&v| v as usize >= self.vertices.len()) {
                return Err(MeshError::Invalid {
                    file: file.into(),
                    message: format!(
                        "obstacle '{}': triangle {} refers to a missing vertex",
                        self.name,
                        i + 1
                    ),
                });
            }
        }
        if !(self.thickness > 0.0) {
            return Err(MeshError::Invalid {
                file: file.into(),
                message: format!("obstacle '{}': thickness must be positive", self.name),
            });
        }
        Ok(())
    }

    /// Writes the surface as Wavefront OBJ text.
    pub fn to_obj(&self) -> String {
        let mut s = format!(
            "# glossa obstacle {}\n# thickness_m {}\no {}\n",
            self.name, self.thickness, self.name
        );
        for v in &self.vertices {
            s.push_str(&format!("v {:.9} {:.9} {:.9}\n", v[0], v[1], v[2]));
        }
        for t in &self.triangles {
            s.push_str(&format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1));
        }
        s
    }

    /// Reads a Wavefront OBJ surface (v and f records; polygons are fanned
    /// into triangles). `thickness` comes from a `# thickness_m` comment when
    /// present, else `default_thickness`.
    pub fn from_obj(
        text: &str,
        file: &str,
        name: &str,
        default_thickness: f64,
    ) -> Result<Obstacle, MeshError> {
        let mut vertices = Vec::new();
        let mut triangles = Vec::new();
        let mut thickness = default_thickness;
        for (lineno, line) in text.lines().enumerate() {
            let line_no = lineno + 1;
            let err = |message: String| MeshError::Parse {
                file: file.into(),
                line: line_no,
                message,
            };
            let mut it = line.split_whitespace();
            match it.next() {
                Some("v") => {
                    let mut v = [0.0; 3];
                    for c in v.iter_mut() {
                        *c = it
                            .next()
                            .ok_or_else(|| err("vertex needs three coordinates".into()))?
                            .parse()
                            .map_err(|e| err(format!("bad coordinate: {e}")))?;
                    }
                    vertices.push(v);
                }
                Some("f") => {
                    let mut idx = Vec::new();
                    for tok in it {
                        let first = tok.split('/').next().unwrap_or("");
                        let i: i64 = first
                            .parse()
                            .map_err(|e| err(format!("bad face index '{tok}': {e}")))?;
                        let i = if i < 0 {
                            vertices.len() as i64 + i
                        } else {
                            i - 1
                        };
                        if i < 0 || i as usize >= vertices.len() {
                            return Err(err(format!(
                                "face index {tok} refers to a vertex not yet defined"
                            )));
                        }
                        idx.push(i as u32);
                    }
                    if idx.len() < 3 {
                        return Err(err("a face needs at least three vertices".into()));
                    }
                    for k in 1..idx.len() - 1 {
                        triangles.push([idx[0], idx[k], idx[k + 1]]);
                    }
                }
                Some("#") => {
                    if let (Some("thickness_m"), Some(t)) = (it.next(), it.next()) {
                        thickness = t.parse().map_err(|e| err(format!("bad thickness: {e}")))?;
                    }
                }
                _ => {}
            }
        }
        let o = Obstacle {
            name: name.into(),
            vertices,
            triangles,
            thickness,
        };
        o.validate(file)?;
        Ok(o)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signed_distance_of_a_plane() {
        let o = Obstacle {
            name: "floor".into(),
            vertices: vec![
                [-1.0, -1.0, 0.0],
                [1.0, -1.0, 0.0],
                [1.0, 1.0, 0.0],
                [-1.0, 1.0, 0.0],
            ],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
            thickness: 0.1,
        };
        let (d, n) = o.signed_distance([0.2, 0.1, 0.3]);
        assert!((d - 0.3).abs() < 1e-12);
        assert!((n[2] - 1.0).abs() < 1e-12);
        let (d, _) = o.signed_distance([0.2, 0.1, -0.05]);
        assert!((d + 0.05).abs() < 1e-12);
        let back = Obstacle::from_obj(&o.to_obj(), "mem", "floor", 1.0).unwrap();
        assert_eq!(back.triangles, o.triangles);
        assert_eq!(back.thickness, 0.1);
        // The shared diagonal (0, 2) is not open; the four borders are.
        assert_eq!(
            o.open_edges(),
            vec![[true, true, false], [false, true, true]]
        );
        // Beside the open border, below the plane: outside, at the
        // distance to the border.
        let (d, _) = o.signed_distance([1.05, 0.1, -0.05]);
        assert!((d - 0.05 * 2f64.sqrt()).abs() < 1e-12, "{d}");
        let (d, _) = o.signed_distance([1.2, 1.2, -0.01]);
        assert!(d > 0.0, "beside a corner: {d}");
        // Behind the sheet just inside its border: behind.
        let (d, _) = o.signed_distance([0.99, 0.1, -0.05]);
        assert!((d + 0.05).abs() < 1e-12, "{d}");
    }
}
