//! Hexahedral meshes with node sets, muscle element sets and fibre directions.
//!
//! A [`Mesh`] holds reference node positions (m), 8-node hexahedra (indices
//! into the node array, VTK/Abaqus order), named node sets (`hyoid`,
//! `mandible`, ...) and muscle sets: each a [`MuscleName`], its elements and
//! one unit reference fibre direction per element. Sets may overlap, as in
//! the chapter's model (a region can belong to several muscles), and each
//! muscle keeps its own fibre direction in an element it shares.
//!
//! Every reader ends with [`Mesh::validate`]: a mesh is either whole and valid
//! or not returned at all.

pub mod abaqus;
pub mod artisynth;
pub mod obstacle;
pub mod origin;
pub mod outline;
pub mod tongue;
pub mod vtu;

pub use obstacle::Obstacle;
pub use origin::AnchorSpec;

use crate::element::hex8;
use crate::muscle_names::MuscleName;
use std::collections::BTreeMap;

/// A muscle element set with its fibre directions.
#[derive(Clone, Debug, PartialEq)]
pub struct MuscleSet {
    pub name: MuscleName,
    /// Element indices (into [`Mesh::elements`]), without repeats.
    pub elements: Vec<u32>,
    /// Unit reference fibre direction a0 for each entry of `elements`.
    pub fibres: Vec<[f64; 3]>,
}

/// A hexahedral mesh in the reference configuration.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Where the mesh came from (a path, or `generated:NAME`), for messages.
    pub source: String,
    /// Reference node positions, m.
    pub nodes: Vec<[f64; 3]>,
    /// The id of each node in its source file (for messages and round trips).
    pub node_ids: Vec<u64>,
    /// Hexahedra as node indices.
    pub elements: Vec<[u32; 8]>,
    /// The id of each element in its source file.
    pub element_ids: Vec<u64>,
    /// Named node sets, as node indices.
    pub node_sets: BTreeMap<String, Vec<u32>>,
    /// Muscle sets.
    pub muscles: Vec<MuscleSet>,
}

/// Why a mesh was refused. Each names where the problem is.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    #[error("{file}:{line}: {message}")]
    Parse {
        file: String,
        line: usize,
        message: String,
    },
    #[error("{file}: cannot read: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}:{line}: node id {id} is defined twice (first on line {first_line})")]
    DuplicateNodeId {
        file: String,
        line: usize,
        first_line: usize,
        id: u64,
    },
    #[error("{file}:{line}: element id {id} is defined twice (first on line {first_line})")]
    DuplicateElementId {
        file: String,
        line: usize,
        first_line: usize,
        id: u64,
    },
    #[error("{file}:{line}: element {element} refers to node {node}, which is not defined")]
    MissingNode {
        file: String,
        line: usize,
        element: u64,
        node: u64,
    },
    #[error("{file}:{line}: set refers to element {element}, which is not defined")]
    MissingElement {
        file: String,
        line: usize,
        element: u64,
    },
    #[error("{file}:{line}: unknown muscle name '{name}' (expected one of GGA GGM GGP STY HG VERT TRANS SL IL GH MH, optionally with _L or _R)")]
    UnknownMuscle {
        file: String,
        line: usize,
        name: String,
    },
    #[error("{file}: element {element} is {kind}: Jacobian determinant {jacobian:.3e} at quadrature point {point} (relative {relative:.3e})")]
    BadJacobian {
        file: String,
        element: u64,
        point: usize,
        jacobian: f64,
        relative: f64,
        kind: &'static str,
    },
    #[error("{file}: node {node} is not used by any element")]
    UnreferencedNode { file: String, node: u64 },
    /// An element that lists one node at two of its corners: a collapsed
    /// hexahedron, whose Jacobian vanishes at that corner (`at` is the file,
    /// with the line where the reader knows it).
    #[error("{at}: element {element} lists node {node} twice (corners {first} and {second}): a degenerate hexahedron")]
    RepeatedNode {
        at: String,
        element: u64,
        node: u64,
        first: usize,
        second: usize,
    },
    /// A coordinate beyond [`MAX_COORDINATE_M`] (`at` as for `RepeatedNode`).
    #[error("{at}: node {node} has coordinate {value:e} m, beyond the {MAX_COORDINATE_M:e} m a mesh may reach (coordinates are in metres)")]
    AbsurdCoordinate { at: String, node: u64, value: f64 },
    #[error("{file}: muscle {muscle}: element {element} has a zero-length fibre direction")]
    ZeroFibre {
        file: String,
        muscle: String,
        element: u64,
    },
    #[error("{file}: muscle {muscle}: {message}")]
    BadMuscleSet {
        file: String,
        muscle: String,
        message: String,
    },
    #[error("{file}: node set '{set}': {message}")]
    BadNodeSet {
        file: String,
        set: String,
        message: String,
    },
    #[error("{file}: {message}")]
    Invalid { file: String, message: String },
}

/// The largest coordinate a mesh node may have, m: a tongue is a tenth of
/// a metre, and a kilometre is beyond any unit slip (mm read as m is 10^2 m).
pub const MAX_COORDINATE_M: f64 = 1e3;

/// The first coordinate of `x` beyond [`MAX_COORDINATE_M`], if any.
pub fn absurd_coordinate(x: &[f64; 3]) -> Option<f64> {
    x.iter().copied().find(|v| !(v.abs() <= MAX_COORDINATE_M))
}

/// The first node an element lists twice, as (corner, corner), if any.
pub fn repeated_corner<T: PartialEq>(conn: &[T; 8]) -> Option<(usize, usize)> {
    (0..8).find_map(|a| ((a + 1)..8).find(|&b| conn[a] == conn[b]).map(|b| (a, b)))
}

/// Relative Jacobian below which an element counts as degenerate: det J at a
/// quadrature point divided by (mean edge length / 2)^3, which is 1 for a cube.
pub const DEGENERATE_RELATIVE_JACOBIAN: f64 = 1e-6;

/// The twelve edges of a hexahedron, as pairs of its nodes (VTK order).
pub const HEX_EDGES: [[usize; 2]; 12] = [
    [0, 1],
    [1, 2],
    [2, 3],
    [3, 0],
    [4, 5],
    [5, 6],
    [6, 7],
    [7, 4],
    [0, 4],
    [1, 5],
    [2, 6],
    [3, 7],
];

/// How a per-element quantity spreads over a mesh's elements: its smallest
/// and largest values and its percentiles (the value at rank (n - 1) p of
/// the n sorted values, rounded down).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Spread {
    pub min: f64,
    pub p1: f64,
    pub p5: f64,
    pub median: f64,
    pub p95: f64,
    pub p99: f64,
    pub max: f64,
}

impl Spread {
    /// The spread of `values` (NaN everywhere when there are none; a NaN
    /// value sorts last).
    pub fn of(values: &[f64]) -> Spread {
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let at = |p: f64| {
            if v.is_empty() {
                f64::NAN
            } else {
                v[((v.len() - 1) as f64 * p) as usize]
            }
        };
        Spread {
            min: at(0.0),
            p1: at(0.01),
            p5: at(0.05),
            median: at(0.5),
            p95: at(0.95),
            p99: at(0.99),
            max: at(1.0),
        }
    }
}

/// The size and shape of a mesh's elements.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MeshQuality {
    /// Shortest edge of each element, m.
    pub shortest_edge_m: Spread,
    /// Longest over shortest edge of each element.
    pub edge_ratio: Spread,
    /// Smallest scaled Jacobian of each element (1 for a cube).
    pub scaled_jacobian: Spread,
    /// Share of the elements that are uniform in the sense of
    /// [`UNIFORM_SHORTEST_EDGE`] and [`UNIFORM_EDGE_RATIO`].
    pub uniform_share: f64,
}

/// An element counts as uniform when its shortest edge is at least this
/// fraction of the mesh's median shortest edge ...
pub const UNIFORM_SHORTEST_EDGE: f64 = 0.6;
/// ... and its longest edge at most this many times its shortest.
pub const UNIFORM_EDGE_RATIO: f64 = 3.0;

/// Summary numbers of a mesh, as `glossa mesh info` prints them.
#[derive(Clone, Debug, serde::Serialize)]
pub struct MeshInfo {
    pub nodes: usize,
    pub elements: usize,
    pub volume_m3: f64,
    pub bbox_min_m: [f64; 3],
    pub bbox_max_m: [f64; 3],
    pub muscles: Vec<(String, usize)>,
    pub node_sets: Vec<(String, usize)>,
    /// Smallest scaled Jacobian over all elements (1 = cube).
    pub worst_quality: f64,
    /// Element id with the smallest scaled Jacobian.
    pub worst_element: u64,
    /// Element sizes and shapes.
    pub quality: MeshQuality,
}

impl Mesh {
    /// Positions of the eight nodes of element `e`.
    pub fn element_nodes(&self, e: usize) -> [[f64; 3]; 8] {
        let conn = self.elements[e];
        let mut x = [[0.0; 3]; 8];
        for a in 0..8 {
            x[a] = self.nodes[conn[a] as usize];
        }
        x
    }

    /// Reference centroid of element `e`.
    pub fn element_centroid(&self, e: usize) -> [f64; 3] {
        let x = self.element_nodes(e);
        let mut c = [0.0; 3];
        for p in x {
            for i in 0..3 {
                c[i] += 0.125 * p[i];
            }
        }
        c
    }

    /// Total reference volume, m^3.
    pub fn volume(&self) -> f64 {
        (0..self.elements.len())
            .map(|e| hex8::volume(&self.element_nodes(e)))
            .sum()
    }

    /// Axis-aligned bounding box (min, max), m.
    pub fn bounding_box(&self) -> ([f64; 3], [f64; 3]) {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in &self.nodes {
            for i in 0..3 {
                lo[i] = lo[i].min(p[i]);
                hi[i] = hi[i].max(p[i]);
            }
        }
        (lo, hi)
    }

    /// The muscle set of a given name, if the mesh has one.
    pub fn muscle(&self, name: &str) -> Option<&MuscleSet> {
        let n = MuscleName::parse(name)?;
        self.muscles.iter().find(|m| m.name == n)
    }

    /// Shortest and longest edge of element `e`, m.
    pub fn element_edge_range(&self, e: usize) -> (f64, f64) {
        let x = self.element_nodes(e);
        HEX_EDGES
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(lo, hi), &[a, b]| {
                let d = [x[b][0] - x[a][0], x[b][1] - x[a][1], x[b][2] - x[a][2]];
                let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                (lo.min(l), hi.max(l))
            })
    }

    /// The size and shape of the elements: [`MeshQuality`].
    pub fn quality(&self) -> MeshQuality {
        let n = self.elements.len();
        let (mut shortest, mut ratio, mut jacobian) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        for e in 0..n {
            let (lo, hi) = self.element_edge_range(e);
            shortest.push(lo);
            ratio.push(hi / lo);
            jacobian.push(hex8::scaled_jacobian(&self.element_nodes(e)));
        }
        let shortest_edge_m = Spread::of(&shortest);
        let uniform = shortest
            .iter()
            .zip(&ratio)
            .filter(|&(&l, &q)| {
                l >= UNIFORM_SHORTEST_EDGE * shortest_edge_m.median && q <= UNIFORM_EDGE_RATIO
            })
            .count();
        MeshQuality {
            shortest_edge_m,
            edge_ratio: Spread::of(&ratio),
            scaled_jacobian: Spread::of(&jacobian),
            uniform_share: if n == 0 {
                0.0
            } else {
                uniform as f64 / n as f64
            },
        }
    }

    /// Counts, volume, box, per-muscle element counts and element quality.
    pub fn info(&self) -> MeshInfo {
        let (lo, hi) = self.bounding_box();
        let mut worst = f64::INFINITY;
        let mut worst_element = 0;
        for e in 0..self.elements.len() {
            let q = hex8::scaled_jacobian(&self.element_nodes(e));
            if q < worst {
                worst = q;
                worst_element = self.element_ids[e];
            }
        }
        MeshInfo {
            nodes: self.nodes.len(),
            elements: self.elements.len(),
            volume_m3: self.volume(),
            bbox_min_m: lo,
            bbox_max_m: hi,
            muscles: self
                .muscles
                .iter()
                .map(|m| (m.name.to_string(), m.elements.len()))
                .collect(),
            node_sets: self
                .node_sets
                .iter()
                .map(|(k, v)| (k.clone(), v.len()))
                .collect(),
            worst_quality: worst,
            worst_element,
            quality: self.quality(),
        }
    }

    /// Checks everything a solver relies on. Each failure names the file and
    /// the element, node or set at fault:
    /// - array lengths agree, ids are unique;
    /// - coordinates are finite and within [`MAX_COORDINATE_M`];
    /// - every element's nodes exist, each once, and every node is used;
    /// - det J > 0 and not near 0 at every 2x2x2 quadrature point;
    /// - muscle sets refer to existing elements, once each, with non-zero
    ///   fibres (normalised here to unit length);
    /// - node sets refer to existing nodes.
    pub fn validate(&mut self) -> Result<(), MeshError> {
        self.check_counts_and_ids()?;
        self.check_nodes_and_connectivity()?;
        self.check_jacobians()?;
        let n_elems = self.elements.len();
        for m in &mut self.muscles {
            check_and_normalise_muscle(m, &self.element_ids, n_elems, &self.source)?;
        }
        self.check_set_names_and_node_sets()
    }

    /// A [`MeshError::Invalid`] of this mesh.
    fn invalid(&self, message: String) -> MeshError {
        MeshError::Invalid {
            file: self.source.clone(),
            message,
        }
    }

    /// At least one hexahedron; one id per node and per element, each unique.
    fn check_counts_and_ids(&self) -> Result<(), MeshError> {
        let n_nodes = self.nodes.len();
        let n_elems = self.elements.len();
        if n_elems == 0 {
            return Err(self.invalid("the mesh has no hexahedra".into()));
        }
        if self.node_ids.len() != n_nodes || self.element_ids.len() != n_elems {
            return Err(self.invalid(
                "node or element id arrays do not match the node or element count".into(),
            ));
        }
        let mut seen = std::collections::HashMap::with_capacity(n_nodes);
        for (i, &id) in self.node_ids.iter().enumerate() {
            if let Some(first) = seen.insert(id, i) {
                return Err(self.invalid(format!("node id {id} is used by nodes {first} and {i}")));
            }
        }
        let mut seen = std::collections::HashMap::with_capacity(n_elems);
        for (i, &id) in self.element_ids.iter().enumerate() {
            if let Some(first) = seen.insert(id, i) {
                return Err(self.invalid(format!(
                    "element id {id} is used by elements {first} and {i}"
                )));
            }
        }
        Ok(())
    }

    /// Finite coordinates; every element's nodes exist and every node is used.
    fn check_nodes_and_connectivity(&self) -> Result<(), MeshError> {
        let n_nodes = self.nodes.len();
        for (i, p) in self.nodes.iter().enumerate() {
            if p.iter().any(|v| !v.is_finite()) {
                return Err(self.invalid(format!(
                    "node {} has a non-finite coordinate",
                    self.node_ids[i]
                )));
            }
            if let Some(value) = absurd_coordinate(p) {
                return Err(MeshError::AbsurdCoordinate {
                    at: self.source.clone(),
                    node: self.node_ids[i],
                    value,
                });
            }
        }
        let mut used = vec![false; n_nodes];
        for (e, conn) in self.elements.iter().enumerate() {
            if let Some((first, second)) = repeated_corner(conn) {
                let node = conn[first] as usize;
                return Err(MeshError::RepeatedNode {
                    at: self.source.clone(),
                    element: self.element_ids[e],
                    node: self.node_ids.get(node).copied().unwrap_or(node as u64),
                    first,
                    second,
                });
            }
            for &n in conn {
                if n as usize >= n_nodes {
                    return Err(self.invalid(format!(
                        "element {} refers to node index {n}, beyond the {n_nodes} nodes",
                        self.element_ids[e]
                    )));
                }
                used[n as usize] = true;
            }
        }
        if let Some(i) = used.iter().position(|u| !u) {
            return Err(MeshError::UnreferencedNode {
                file: self.source.clone(),
                node: self.node_ids[i],
            });
        }
        Ok(())
    }

    /// At every 2x2x2 quadrature point of every element, det J relative to
    /// (mean edge length / 2)^3 exceeds [`DEGENERATE_RELATIVE_JACOBIAN`].
    fn check_jacobians(&self) -> Result<(), MeshError> {
        let gauss = hex8::gauss_points();
        for e in 0..self.elements.len() {
            let x = self.element_nodes(e);
            let scale = (0.5 * mean_edge_length(&x)).powi(3);
            for (q, &g) in gauss.iter().enumerate() {
                let j = hex8::det3(&hex8::jacobian(&x, g));
                let relative = if scale > 0.0 { j / scale } else { 0.0 };
                if !(relative > DEGENERATE_RELATIVE_JACOBIAN) {
                    return Err(MeshError::BadJacobian {
                        file: self.source.clone(),
                        element: self.element_ids[e],
                        point: q,
                        jacobian: j,
                        relative,
                        kind: if j < 0.0 { "inverted" } else { "degenerate" },
                    });
                }
            }
        }
        Ok(())
    }

    /// One muscle set per name; node sets refer to existing nodes.
    fn check_set_names_and_node_sets(&self) -> Result<(), MeshError> {
        let n_nodes = self.nodes.len();
        let mut names = std::collections::HashSet::new();
        for m in &self.muscles {
            if !names.insert(m.name) {
                return Err(MeshError::BadMuscleSet {
                    file: self.source.clone(),
                    muscle: m.name.to_string(),
                    message: "the muscle set is defined twice".into(),
                });
            }
        }
        for (set, nodes) in &self.node_sets {
            if let Some(&n) = nodes.iter().find(|&&n| n as usize >= n_nodes) {
                return Err(MeshError::BadNodeSet {
                    file: self.source.clone(),
                    set: set.clone(),
                    message: format!("node index {n} is beyond the {n_nodes} nodes"),
                });
            }
        }
        Ok(())
    }

    /// Turns the mesh rigidly: x -> R x + t (R a rotation matrix, rows).
    /// Fibres turn with it.
    pub fn transform_rigid(&mut self, r: [[f64; 3]; 3], t: [f64; 3]) {
        let apply = |p: [f64; 3]| {
            let mut q = [0.0; 3];
            for i in 0..3 {
                q[i] = r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2];
            }
            q
        };
        for p in &mut self.nodes {
            let q = apply(*p);
            *p = [q[0] + t[0], q[1] + t[1], q[2] + t[2]];
        }
        for m in &mut self.muscles {
            for a in &mut m.fibres {
                *a = apply(*a);
            }
        }
    }
}

/// The mean of the twelve edge lengths of a hexahedron (VTK order), m.
fn mean_edge_length(x: &[[f64; 3]; 8]) -> f64 {
    const EDGES: [[usize; 2]; 12] = [
        [0, 1],
        [1, 2],
        [2, 3],
        [3, 0],
        [4, 5],
        [5, 6],
        [6, 7],
        [7, 4],
        [0, 4],
        [1, 5],
        [2, 6],
        [3, 7],
    ];
    let mut edge = 0.0;
    for [a, b] in EDGES {
        let d = [x[b][0] - x[a][0], x[b][1] - x[a][1], x[b][2] - x[a][2]];
        edge += (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() / 12.0;
    }
    edge
}

/// Checks muscle set `m` of a mesh with `n_elems` elements (ids
/// `element_ids`, source `file`): one fibre per element, each element
/// existing and listed once, each fibre of non-zero finite length. Fibres are
/// normalised to unit length as they are checked.
fn check_and_normalise_muscle(
    m: &mut MuscleSet,
    element_ids: &[u64],
    n_elems: usize,
    file: &str,
) -> Result<(), MeshError> {
    let bad_set = |message: String| MeshError::BadMuscleSet {
        file: file.to_string(),
        muscle: m.name.to_string(),
        message,
    };
    if m.elements.len() != m.fibres.len() {
        return Err(bad_set(format!(
            "{} elements but {} fibre directions",
            m.elements.len(),
            m.fibres.len()
        )));
    }
    let mut in_set = std::collections::HashSet::with_capacity(m.elements.len());
    for (k, &e) in m.elements.iter().enumerate() {
        if e as usize >= n_elems {
            return Err(bad_set(format!(
                "element index {e} is beyond the {n_elems} elements"
            )));
        }
        if !in_set.insert(e) {
            return Err(bad_set(format!(
                "element {} is listed twice",
                element_ids[e as usize]
            )));
        }
        let a = m.fibres[k];
        let len = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        if !(len > 1e-12) || !len.is_finite() {
            return Err(MeshError::ZeroFibre {
                file: file.to_string(),
                muscle: m.name.to_string(),
                element: element_ids[e as usize],
            });
        }
        m.fibres[k] = [a[0] / len, a[1] / len, a[2] / len];
    }
    Ok(())
}

/// The faces used by exactly one element of the elements flagged in
/// `subset` (all elements when `None`): `(element, four node indices)` in
/// outward order, sorted by element then face for determinism.
pub fn boundary_faces(cells: &[[u32; 8]], subset: Option<&[bool]>) -> Vec<(usize, [u32; 4])> {
    use std::collections::HashMap;
    let inside = |e: usize| subset.is_none_or(|s| s.get(e).copied().unwrap_or(false));
    let mut count: HashMap<[u32; 4], (u32, usize, [u32; 4])> = HashMap::new();
    for (e, c) in cells.iter().enumerate() {
        if !inside(e) {
            continue;
        }
        for f in crate::element::hex8::FACES {
            let q = [c[f[0]], c[f[1]], c[f[2]], c[f[3]]];
            let mut key = q;
            key.sort_unstable();
            let entry = count.entry(key).or_insert((0, e, q));
            entry.0 += 1;
        }
    }
    let mut faces: Vec<(usize, [u32; 4])> = count
        .into_values()
        .filter(|(n, _, _)| *n == 1)
        .map(|(_, e, q)| (e, q))
        .collect();
    faces.sort_unstable();
    faces
}

/// A structured block of `n[0] x n[1] x n[2]` hexahedra spanning `[0, l]` on each
/// axis, for tests and specimens. Node sets on its six faces: `x0`, `x1`,
/// `y0`, `y1`, `z0`, `z1`. No muscles.
pub fn block(n: [usize; 3], l: [f64; 3]) -> Mesh {
    let idx = |i: usize, j: usize, k: usize| (i + (n[0] + 1) * (j + (n[1] + 1) * k)) as u32;
    let mut mesh = Mesh {
        source: format!("generated:block{}x{}x{}", n[0], n[1], n[2]),
        ..Default::default()
    };
    for k in 0..=n[2] {
        for j in 0..=n[1] {
            for i in 0..=n[0] {
                mesh.nodes.push([
                    l[0] * i as f64 / n[0] as f64,
                    l[1] * j as f64 / n[1] as f64,
                    l[2] * k as f64 / n[2] as f64,
                ]);
            }
        }
    }
    mesh.node_ids = (1..=mesh.nodes.len() as u64).collect();
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                mesh.elements
                    .push(crate::element::hex8::grid_cell(i, j, k, idx));
            }
        }
    }
    mesh.element_ids = (1..=mesh.elements.len() as u64).collect();
    for (axis, name0, name1) in [(0, "x0", "x1"), (1, "y0", "y1"), (2, "z0", "z1")] {
        let tol = 1e-9 * l[axis];
        let s0 = (0..mesh.nodes.len() as u32)
            .filter(|&i| mesh.nodes[i as usize][axis] < tol)
            .collect();
        let s1 = (0..mesh.nodes.len() as u32)
            .filter(|&i| mesh.nodes[i as usize][axis] > l[axis] - tol)
            .collect();
        mesh.node_sets.insert(name0.into(), s0);
        mesh.node_sets.insert(name1.into(), s1);
    }
    mesh
}

/// Reads a mesh by its path: `.inp` -> Abaqus ([`abaqus::read_inp`]), `.vtu`
/// -> the glossa VTU schema ([`vtu::read_mesh`]), a folder or a `tongue.node`
/// file -> the ArtiSynth tongue ([`artisynth::read_artisynth`]).
pub fn read_mesh(path: &std::path::Path) -> Result<Mesh, MeshError> {
    if path.is_dir() {
        return artisynth::read_artisynth(path);
    }
    if path.file_name().is_some_and(|n| n == "tongue.node") {
        return artisynth::read_artisynth(path.parent().unwrap_or(std::path::Path::new(".")));
    }
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    match ext.as_deref() {
        Some("inp") => abaqus::read_inp(path),
        Some("vtu") => vtu::read_mesh(path),
        _ => Err(MeshError::Invalid {
            file: path.display().to_string(),
            message: "unknown mesh format: expected an Abaqus .inp, a glossa .vtu, or an \
                      ArtiSynth folder (or its tongue.node)"
                .into(),
        }),
    }
}
