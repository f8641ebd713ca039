//! The sagittal outline of a tongue: where its boundary surface crosses a
//! sagittal plane y = y0, read as an upper (dorsal) and a lower envelope
//! z(x).
//!
//! Pictures of the tongue (the chapter's Figure 6, mid-sagittal MRI,
//! ultrasound contours) show the outline of the deformed shape, and the
//! height of the tongue under the palate, which shapes the vocal tract, is
//! the height of that outline above a fixed point of the head. It is not
//! the displacement of a material point: when the body slides along its own
//! sloping surface the two differ. A dome that moves forward raises the
//! outline in front of its top while each point on that slope goes down.
//! A summary reports both (landmark displacements and the outline's change
//! at fixed stations).
//!
//! The outline is exact for the surface as the renderer draws it: each
//! boundary quadrilateral split into the triangles (0, 1, 2) and (0, 2, 3),
//! each triangle cut by the plane into a segment. The upper envelope at x is
//! the highest point of the segments over x.

/// The section of a mesh's boundary surface by the plane y = y0, as
/// segments in the (x, z) plane.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SagittalOutline {
    /// Segments ((x, z), (x, z)), m.
    segments: Vec<[[f64; 2]; 2]>,
}

impl SagittalOutline {
    /// Cuts the boundary faces `faces` (four node indices each, as
    /// [`crate::mesh::boundary_faces`] gives them) at the node `positions`
    /// with the plane y = `y0`. A vertex on the plane counts as lying on
    /// its positive side, so that an edge in the plane is taken once.
    pub fn new(faces: &[[u32; 4]], positions: &[[f64; 3]], y0: f64) -> SagittalOutline {
        let mut segments = Vec::new();
        for q in faces {
            for tri in [[q[0], q[1], q[2]], [q[0], q[2], q[3]]] {
                let p = tri.map(|n| positions[n as usize]);
                let d = p.map(|v| v[1] - y0);
                let above = d.map(|v| v >= 0.0);
                let n_above = above.iter().filter(|&&a| a).count();
                if n_above == 0 || n_above == 3 {
                    continue;
                }
                // The lone vertex on its side, and the two across from it.
                let lone_side = n_above == 1;
                let Some(lone) = (0..3).find(|&k| above[k] == lone_side) else {
                    continue;
                };
                let cross = |a: usize, b: usize| -> [f64; 2] {
                    let w = d[a] / (d[a] - d[b]);
                    [
                        p[a][0] + w * (p[b][0] - p[a][0]),
                        p[a][2] + w * (p[b][2] - p[a][2]),
                    ]
                };
                let (b, c) = ((lone + 1) % 3, (lone + 2) % 3);
                segments.push([cross(lone, b), cross(lone, c)]);
            }
        }
        SagittalOutline { segments }
    }

    /// The outline of a mesh's whole boundary at `positions`.
    pub fn of_mesh(mesh: &crate::mesh::Mesh, positions: &[[f64; 3]], y0: f64) -> SagittalOutline {
        let faces: Vec<[u32; 4]> = crate::mesh::boundary_faces(&mesh.elements, None)
            .into_iter()
            .map(|(_, f)| f)
            .collect();
        SagittalOutline::new(&faces, positions, y0)
    }

    /// The heights z (m) at which the outline crosses the vertical line at
    /// `x` (a segment standing on that line gives both its ends).
    fn crossings(&self, x: f64) -> impl Iterator<Item = f64> + '_ {
        self.segments.iter().flat_map(move |[a, b]| {
            let (lo, hi) = if a[0] <= b[0] { (a, b) } else { (b, a) };
            let mut z = [None, None];
            if lo[0] <= x && x <= hi[0] {
                if hi[0] - lo[0] > 0.0 {
                    let w = (x - lo[0]) / (hi[0] - lo[0]);
                    z[0] = Some(lo[1] + w * (hi[1] - lo[1]));
                } else {
                    z = [Some(lo[1]), Some(hi[1])];
                }
            }
            z.into_iter().flatten()
        })
    }

    /// Height of the upper (dorsal) outline over `x`, m: the highest
    /// crossing. None where the section does not reach x.
    pub fn upper(&self, x: f64) -> Option<f64> {
        self.crossings(x).reduce(f64::max)
    }

    /// Height of the lower outline over `x`, m: the lowest crossing.
    pub fn lower(&self, x: f64) -> Option<f64> {
        self.crossings(x).reduce(f64::min)
    }

    /// True when the plane does not cut the surface.
    pub fn is_empty(&self) -> bool {
        self.segments.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::block;

    /// A 4 x 2 x 1 cm block centred on y = 0: its section is a rectangle,
    /// top z = 1 cm, bottom 0, from x = 0 to 4 cm.
    fn slab() -> crate::mesh::Mesh {
        let mut m = block([4, 2, 1], [0.04, 0.02, 0.01]);
        for p in &mut m.nodes {
            p[1] -= 0.01;
        }
        m
    }

    #[test]
    fn the_section_of_a_block_is_its_rectangle() {
        let m = slab();
        let o = SagittalOutline::of_mesh(&m, &m.nodes, 0.0);
        for x in [0.0, 0.005, 0.013, 0.04] {
            assert!((o.upper(x).unwrap() - 0.01).abs() < 1e-15, "upper at {x}");
            assert!(o.lower(x).unwrap().abs() < 1e-15, "lower at {x}");
        }
        assert_eq!(o.upper(0.041), None);
        assert_eq!(o.upper(-0.001), None);
        // A plane beside the block cuts nothing.
        assert!(SagittalOutline::of_mesh(&m, &m.nodes, 0.02).is_empty());
    }

    #[test]
    fn the_outline_follows_the_deformed_surface() {
        let m = slab();
        // Lift the top by a bump that rises linearly in x (and varies in y,
        // which the plane y = 0 must not see): z' = z + z x (1 + 100 y^2).
        let p: Vec<[f64; 3]> = m
            .nodes
            .iter()
            .map(|q| [q[0], q[1], q[2] + q[2] * q[0] * (1.0 + 100.0 * q[1] * q[1])])
            .collect();
        let o = SagittalOutline::of_mesh(&m, &p, 0.0);
        for x in [0.0, 0.01, 0.025, 0.04] {
            // The top's nodes on y = 0 and the triangles between them lie
            // on z = 0.01 (1 + x), linear in x.
            let want = 0.01 * (1.0 + x);
            assert!((o.upper(x).unwrap() - want).abs() < 1e-12, "upper at {x}");
            assert!(o.lower(x).unwrap().abs() < 1e-15);
        }
        // Moving the whole shape forward by 5 mm moves the outline, not its
        // heights: the height over a fixed x changes though no node moved
        // up.
        let shifted: Vec<[f64; 3]> = p.iter().map(|q| [q[0] + 0.005, q[1], q[2]]).collect();
        let s = SagittalOutline::of_mesh(&m, &shifted, 0.0);
        let x = 0.02;
        assert!((s.upper(x).unwrap() - o.upper(x - 0.005).unwrap()).abs() < 1e-12);
        assert!(s.upper(x).unwrap() < o.upper(x).unwrap());
    }
}
