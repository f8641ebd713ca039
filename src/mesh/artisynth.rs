//! The ArtiSynth hexahedral tongue (Buchaillard et al. 2009) from the
//! ANSYS-style files of the ArtiSynth Models package
//! (`artisynth_models/src/artisynth/models/tongue3d/geometry`).
//!
//! Files read from the folder (all required):
//!
//! - `tongue.node`: `id x y z` per line, metres.
//! - `tongue.elem`: ANSYS EWRITE layout, per line 8 node ids `I J K L M N O P`,
//!   5 attributes (material, type, real, section, coordinate system) and the
//!   element id in column 14. The ANSYS node order is the VTK/Abaqus
//!   hexahedron order; if every element came out inverted, the order would be
//!   mirrored for all of them (top and bottom faces swapped) — for the
//!   published data it is not needed.
//! - `CreateMuscles.mac`: an APDL macro; `muscleName(k) = 'NAME'` names the
//!   muscles, `ESEL,S,ELEM,,a[,b[,step]]` starts a selection,
//!   `ESEL,A,...` adds to it, `ESEL,U,...` removes from it, `ESEL,NONE`
//!   clears it, `CM,NAME,ELEM` stores it as component NAME. Components named
//!   like muscles (`GGP_L`, ..., `SL`) become muscle sets; other components
//!   (`NEW_TISSUE`) and `CMGRP` groups are ignored. Other commands are
//!   skipped.
//! - `Fibers.mac`: `FIBER(i,j,k)=node` (node i of fibre j of muscle k, k
//!   indexing `muscleName`), `NB_NODES_FIBER(j,k)=n`, `NB_FIBERS(k)=n`.
//!   Styloglossus fibres end at styloid anchors that are not in
//!   `tongue.node`: ANSYS ids 4037 and 4042 (ArtiSynth's 948 and 947), which
//!   ArtiSynth places at (0.14984029, ±0.035891287, 0.125). Which sign goes
//!   with which id is taken from the data: the anchor gets the side of the
//!   tongue nodes of the fibres that end at it (4037 ends STY_L fibres, on the
//!   data's y < 0 side). Anchors are used for fibre directions only and are
//!   not mesh nodes.
//! - `jawAttachments.txt`, `hyoidAttachments.txt`: node sets `mandible` and
//!   `hyoid`. These lists are ArtiSynth's 0-based node indices
//!   (`fem.getNode(idx)` after `AnsysReader` numbered the nodes from 0), so
//!   node id = index + 1: with it the first GGP fibres start on mandible
//!   nodes (398, 400, 402, 404) and the hyoid nodes lie in a thin band.
//!
//! The data frame is the head frame turned 180 degrees about z (x backward,
//! the `_L` sets at y < 0), so every point is mapped (x, y, z) -> (-x, -y, z):
//! afterwards x points forward, y to the subject's left, z up, and the `_L`
//! sets lie at y > 0.
//!
//! Fibre directions: for each element of a muscle set, the direction of the
//! nearest segment (to the element centroid) of that muscle's fibres, zero
//! length segments skipped, oriented to agree with the muscle's mean fibre
//! direction.

use super::{Mesh, MeshError, MuscleSet};
use crate::muscle_names::MuscleName;
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::Path;

/// ArtiSynth's styloid anchor position (data frame, the y sign chosen from
/// the data).
const STYLOID: [f64; 3] = [0.14984029, 0.035891287, 0.125];
/// Fibre node ids of the styloid anchors: in Fibers.mac (4037, 4042) and in
/// ArtiSynth's 1-based numbering (948, 947).
const ANCHOR_IDS: [(u64, u64); 2] = [(4037, 948), (4042, 947)];

struct Text {
    file: String,
    text: String,
}

fn read(dir: &Path, name: &str) -> Result<Text, MeshError> {
    let path = dir.join(name);
    let file = path.display().to_string();
    let bytes = std::fs::read(&path).map_err(|source| MeshError::Io {
        file: file.clone(),
        source,
    })?;
    // The .mac files are ISO-8859-1 (French comments).
    let text = match String::from_utf8(bytes) {
        Ok(s) => s,
        Err(e) => e.into_bytes().iter().map(|&b| b as char).collect(),
    };
    Ok(Text { file, text })
}

fn perr(file: &str, line: usize, message: String) -> MeshError {
    MeshError::Parse {
        file: file.to_string(),
        line,
        message,
    }
}

/// Ids of a file with, for each, its index and the line it is defined on.
type IdIndex = HashMap<u64, (usize, usize)>;

/// Nodes or elements in file order, with their ids and an [`IdIndex`].
struct Numbered<T> {
    items: Vec<T>,
    ids: Vec<u64>,
    index: IdIndex,
}

/// Reads the ArtiSynth tongue from its folder (or from the folder of a
/// `tongue.node` path) into glossa's head frame, and validates it.
pub fn read_artisynth(dir: &Path) -> Result<Mesh, MeshError> {
    let dir = if dir.is_file() {
        dir.parent().unwrap_or(Path::new("."))
    } else {
        dir
    };
    let node_t = read(dir, "tongue.node")?;
    let elem_t = read(dir, "tongue.elem")?;
    let musc_t = read(dir, "CreateMuscles.mac")?;
    let fib_t = read(dir, "Fibers.mac")?;
    let jaw_t = read(dir, "jawAttachments.txt")?;
    let hyoid_t = read(dir, "hyoidAttachments.txt")?;

    let nodes = parse_nodes(&node_t)?;
    let elements = parse_elements(&elem_t, &nodes.index)?;
    let mut mesh = Mesh {
        source: dir.display().to_string(),
        nodes: nodes.items,
        node_ids: nodes.ids,
        elements: elements.items,
        element_ids: elements.ids,
        node_sets: BTreeMap::new(),
        muscles: Vec::new(),
    };
    mirror_if_all_inverted(&mut mesh);
    for (name, t) in [("mandible", &jaw_t), ("hyoid", &hyoid_t)] {
        let set = parse_attachments(t, &nodes.index)?;
        mesh.node_sets.insert(name.to_string(), set);
    }

    // Muscle element sets.
    let (names, components) = parse_muscles(&musc_t, &elements.index)?;

    // Fibres, as node id lists per muscle index (1-based k).
    let fibres = parse_fibres(&fib_t)?;
    let points = FibrePoints {
        file: &fib_t.file,
        nodes: &mesh.nodes,
        node_index: &nodes.index,
        anchors: styloid_anchors(&fibres, &nodes.index, &mesh.nodes),
    };

    let mut muscles = Vec::new();
    for (cname, elems) in &components {
        let Some(muscle) = MuscleName::parse(cname) else {
            continue;
        };
        if elems.is_empty() {
            continue;
        }
        let k = names
            .iter()
            .position(|n| n.eq_ignore_ascii_case(cname))
            .map(|i| i + 1)
            .ok_or_else(|| {
                perr(
                    &musc_t.file,
                    1,
                    format!("component {cname} has no muscleName(k) entry to find its fibres"),
                )
            })?;
        let list = fibres.get(&k).ok_or_else(|| MeshError::BadMuscleSet {
            file: fib_t.file.clone(),
            muscle: muscle.to_string(),
            message: format!("no fibres for muscle {k} ({cname}) in Fibers.mac"),
        })?;
        let fibre = MuscleFibres::new(list, &points)?;
        if fibre.segments.is_empty() {
            return Err(MeshError::BadMuscleSet {
                file: fib_t.file.clone(),
                muscle: muscle.to_string(),
                message: "all its fibre segments have zero length".into(),
            });
        }
        muscles.push(fibre.muscle_set(&mesh, muscle, elems));
    }
    mesh.muscles = muscles;

    mesh.validate()?;
    Ok(mesh)
}

/// `tongue.node`: nodes `id x y z`, turned into the head frame.
fn parse_nodes(t: &Text) -> Result<Numbered<[f64; 3]>, MeshError> {
    let mut nodes = Numbered {
        items: Vec::new(),
        ids: Vec::new(),
        index: HashMap::new(),
    };
    for (k, line) in t.text.lines().enumerate() {
        let ln = k + 1;
        let toks: Vec<&str> = line.split_whitespace().collect();
        if toks.is_empty() {
            continue;
        }
        if toks.len() != 4 {
            return Err(perr(
                &t.file,
                ln,
                format!("expected 'id x y z', found {} values", toks.len()),
            ));
        }
        let id: u64 = toks[0].parse().map_err(|_| {
            perr(
                &t.file,
                ln,
                format!("cannot read '{}' as a node id", toks[0]),
            )
        })?;
        let mut x = [0.0; 3];
        for i in 0..3 {
            x[i] = toks[i + 1]
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    perr(
                        &t.file,
                        ln,
                        format!("cannot read '{}' as a coordinate", toks[i + 1]),
                    )
                })?;
        }
        if let Some(value) = super::absurd_coordinate(&x) {
            return Err(MeshError::AbsurdCoordinate {
                at: format!("{}:{ln}", t.file),
                node: id,
                value,
            });
        }
        if let Some(&(_, first_line)) = nodes.index.get(&id) {
            return Err(MeshError::DuplicateNodeId {
                file: t.file.clone(),
                line: ln,
                first_line,
                id,
            });
        }
        nodes.index.insert(id, (nodes.items.len(), ln));
        nodes.items.push(to_head(x));
        nodes.ids.push(id);
    }
    Ok(nodes)
}

/// `tongue.elem`: hexahedra in the ANSYS EWRITE layout, as node indices.
fn parse_elements(t: &Text, node_index: &IdIndex) -> Result<Numbered<[u32; 8]>, MeshError> {
    let mut elements = Numbered {
        items: Vec::new(),
        ids: Vec::new(),
        index: HashMap::new(),
    };
    for (k, line) in t.text.lines().enumerate() {
        let ln = k + 1;
        let toks: Vec<&str> = line.split_whitespace().collect();
        if toks.is_empty() {
            continue;
        }
        if toks.len() != 14 {
            return Err(perr(
                &t.file,
                ln,
                format!(
                    "expected 8 node ids, 5 attributes and the element id (14 columns), found {}",
                    toks.len()
                ),
            ));
        }
        let num = |tok: &str| -> Result<u64, MeshError> {
            tok.parse::<u64>()
                .map_err(|_| perr(&t.file, ln, format!("cannot read '{tok}' as an integer")))
        };
        let id = num(toks[13])?;
        let mut conn = [0u32; 8];
        for a in 0..8 {
            let n = num(toks[a])?;
            conn[a] = match node_index.get(&n) {
                Some(&(i, _)) => i as u32,
                None => {
                    return Err(MeshError::MissingNode {
                        file: t.file.clone(),
                        line: ln,
                        element: id,
                        node: n,
                    })
                }
            };
        }
        if let Some((first, second)) = super::repeated_corner(&conn) {
            return Err(MeshError::RepeatedNode {
                at: format!("{}:{ln}", t.file),
                element: id,
                node: num(toks[first])?,
                first,
                second,
            });
        }
        if let Some(&(_, first_line)) = elements.index.get(&id) {
            return Err(MeshError::DuplicateElementId {
                file: t.file.clone(),
                line: ln,
                first_line,
                id,
            });
        }
        elements.index.insert(id, (elements.items.len(), ln));
        elements.items.push(conn);
        elements.ids.push(id);
    }
    Ok(elements)
}

/// ANSYS order: mirrors all elements (top and bottom faces swapped) if, and
/// only if, every one is inverted.
fn mirror_if_all_inverted(mesh: &mut Mesh) {
    let n_inverted = (0..mesh.elements.len())
        .filter(|&e| crate::element::hex8::volume(&mesh.element_nodes(e)) < 0.0)
        .count();
    if n_inverted > 0 && n_inverted == mesh.elements.len() {
        for c in &mut mesh.elements {
            *c = [c[4], c[5], c[6], c[7], c[0], c[1], c[2], c[3]];
        }
    }
}

/// An attachment list (`jawAttachments.txt`, `hyoidAttachments.txt`) of
/// 0-based ArtiSynth node indices, as a node set (node id = index + 1).
fn parse_attachments(t: &Text, node_index: &IdIndex) -> Result<Vec<u32>, MeshError> {
    let mut set = Vec::new();
    let mut seen = BTreeSet::new();
    for (k, line) in t.text.lines().enumerate() {
        for tok in line.split_whitespace() {
            let idx: u64 = tok.parse().map_err(|_| {
                perr(
                    &t.file,
                    k + 1,
                    format!("cannot read '{tok}' as a node index"),
                )
            })?;
            let id = idx + 1; // 0-based ArtiSynth index -> ANSYS id
            match node_index.get(&id) {
                Some(&(i, _)) => {
                    if seen.insert(i) {
                        set.push(i as u32);
                    }
                }
                None => {
                    return Err(perr(
                        &t.file,
                        k + 1,
                        format!("node index {idx} (node id {id}) is not in tongue.node"),
                    ))
                }
            }
        }
    }
    Ok(set)
}

/// Styloid anchor positions (head frame) by fibre node id, both ids of each
/// anchor: the side of each is that of the tongue nodes of the fibres ending
/// at it. An anchor no fibre ends at is left out.
fn styloid_anchors(
    fibres: &BTreeMap<usize, Vec<Fibre>>,
    node_index: &IdIndex,
    nodes: &[[f64; 3]],
) -> HashMap<u64, [f64; 3]> {
    let mut anchors: HashMap<u64, [f64; 3]> = HashMap::new();
    for &(ansys, artisynth) in &ANCHOR_IDS {
        let mut ysum = 0.0;
        let mut count = 0;
        for list in fibres.values() {
            for f in list {
                if f.nodes.iter().any(|&(n, _)| n == ansys || n == artisynth) {
                    for &(n, _) in &f.nodes {
                        if let Some(&(i, _)) = node_index.get(&n) {
                            ysum += nodes[i][1];
                            count += 1;
                        }
                    }
                }
            }
        }
        if count > 0 {
            // In the head frame: mirror of the data frame's (x, ±y, z).
            let y = STYLOID[1].copysign(ysum);
            let p = to_head([STYLOID[0], -y, STYLOID[2]]);
            anchors.insert(ansys, p);
            anchors.insert(artisynth, p);
        }
    }
    anchors
}

/// Where the fibre nodes are: tongue nodes or styloid anchors (head frame).
struct FibrePoints<'a> {
    /// `Fibers.mac`, for messages.
    file: &'a str,
    nodes: &'a [[f64; 3]],
    node_index: &'a IdIndex,
    anchors: HashMap<u64, [f64; 3]>,
}

impl FibrePoints<'_> {
    /// The position of fibre node `n`, defined on `line` of `Fibers.mac`.
    fn position(&self, n: u64, line: usize) -> Result<[f64; 3], MeshError> {
        if let Some(&(i, _)) = self.node_index.get(&n) {
            return Ok(self.nodes[i]);
        }
        self.anchors.get(&n).copied().ok_or_else(|| {
            perr(
                self.file,
                line,
                format!("fibre node {n} is neither in tongue.node nor a styloid anchor"),
            )
        })
    }
}

/// A muscle's fibres as segments (head frame), with their mean direction.
struct MuscleFibres {
    /// Segments between consecutive fibre nodes, zero-length ones skipped.
    segments: Vec<([f64; 3], [f64; 3])>,
    /// Sum of the fibres' end-to-end vectors, each turned to agree with the
    /// sum before it.
    mean: [f64; 3],
}

impl MuscleFibres {
    fn new(list: &[Fibre], points: &FibrePoints) -> Result<Self, MeshError> {
        let mut segs: Vec<([f64; 3], [f64; 3])> = Vec::new();
        let mut mean = [0.0; 3];
        for f in list {
            let mut pts = Vec::with_capacity(f.nodes.len());
            for &(n, line) in &f.nodes {
                pts.push(points.position(n, line)?);
            }
            for w in pts.windows(2) {
                if dist(w[0], w[1]) > 1e-12 {
                    segs.push((w[0], w[1]));
                }
            }
            if let (Some(a), Some(b)) = (pts.first(), pts.last()) {
                let mut d = sub(*b, *a);
                if dot(d, mean) < 0.0 {
                    d = [-d[0], -d[1], -d[2]];
                }
                mean = [mean[0] + d[0], mean[1] + d[1], mean[2] + d[2]];
            }
        }
        Ok(MuscleFibres {
            segments: segs,
            mean,
        })
    }

    /// The muscle set of elements `elems`: each element's fibre is the unit
    /// direction of the segment nearest its centroid, oriented to agree with
    /// the mean direction. Needs at least one segment.
    fn muscle_set(&self, mesh: &Mesh, muscle: MuscleName, elems: &[u32]) -> MuscleSet {
        let mut set = MuscleSet {
            name: muscle,
            elements: Vec::with_capacity(elems.len()),
            fibres: Vec::with_capacity(elems.len()),
        };
        for &e in elems {
            let c = mesh.element_centroid(e as usize);
            let mut best = (f64::INFINITY, [0.0; 3]);
            for &(a, b) in &self.segments {
                let d = point_segment_distance(c, a, b);
                if d < best.0 {
                    best = (d, sub(b, a));
                }
            }
            let mut dir = best.1;
            if dot(dir, self.mean) < 0.0 {
                dir = [-dir[0], -dir[1], -dir[2]];
            }
            let len = dot(dir, dir).sqrt();
            set.elements.push(e);
            set.fibres.push([dir[0] / len, dir[1] / len, dir[2] / len]);
        }
        set
    }
}

/// The data frame turned 180 degrees about z.
fn to_head(p: [f64; 3]) -> [f64; 3] {
    [-p[0], -p[1], p[2]]
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = sub(a, b);
    dot(d, d).sqrt()
}
fn point_segment_distance(p: [f64; 3], a: [f64; 3], b: [f64; 3]) -> f64 {
    let ab = sub(b, a);
    let t = (dot(sub(p, a), ab) / dot(ab, ab)).clamp(0.0, 1.0);
    dist(p, [a[0] + t * ab[0], a[1] + t * ab[1], a[2] + t * ab[2]])
}

/// Splits an APDL line into its command fields, without the `!` comment.
fn fields(line: &str) -> Vec<String> {
    let code = line.split('!').next().unwrap_or("");
    code.split(',').map(|s| s.trim().to_string()).collect()
}

type Components = Vec<(String, Vec<u32>)>;

/// The muscle names (`muscleName(k)`) and the components in order.
fn parse_muscles(t: &Text, elem_index: &IdIndex) -> Result<(Vec<String>, Components), MeshError> {
    let mut mac = MuscleMacro {
        file: &t.file,
        elem_index,
        names: Vec::new(),
        selection: BTreeSet::new(),
        components: Vec::new(),
    };
    for (k, line) in t.text.lines().enumerate() {
        let ln = k + 1;
        let code = line.split('!').next().unwrap_or("").trim();
        if code.is_empty() {
            continue;
        }
        // muscleName(k) = 'NAME'
        let lower = code.to_ascii_lowercase();
        if let Some(rest) = lower.strip_prefix("musclename(") {
            mac.muscle_name(code, rest, ln)?;
            continue;
        }
        let f = fields(code);
        let cmd = f[0].to_ascii_uppercase();
        match cmd.as_str() {
            "ESEL" => mac.esel(&f, code, ln)?,
            "CM" => mac.cm(&f, ln)?,
            _ => {}
        }
    }
    mac.finish()
}

/// The state of `CreateMuscles.mac` as its commands are read.
struct MuscleMacro<'a> {
    /// `CreateMuscles.mac`, for messages.
    file: &'a str,
    elem_index: &'a IdIndex,
    /// `muscleName(k) = 'NAME'` as (k, NAME), in the order given.
    names: Vec<(usize, String)>,
    /// The current element selection, as element indices.
    selection: BTreeSet<u32>,
    components: Components,
}

impl MuscleMacro<'_> {
    /// `muscleName(k) = 'NAME'`; `rest` is the lower-case text after
    /// `muscleName(`.
    fn muscle_name(&mut self, code: &str, rest: &str, ln: usize) -> Result<(), MeshError> {
        let close = rest
            .find(')')
            .ok_or_else(|| perr(self.file, ln, "muscleName( without ')'".into()))?;
        let idx: usize = rest[..close]
            .trim()
            .parse()
            .map_err(|_| perr(self.file, ln, format!("bad muscleName index in '{code}'")))?;
        let q1 = code.find('\'');
        let q2 = code.rfind('\'');
        match (q1, q2) {
            (Some(a), Some(b)) if b > a => {
                self.names.push((idx, code[a + 1..b].trim().to_string()));
                Ok(())
            }
            _ => Err(perr(
                self.file,
                ln,
                format!("muscle name not quoted in '{code}'"),
            )),
        }
    }

    /// `ESEL,NONE`, `ESEL,ALL` or `ESEL,S|A|U,ELEM,,a[,b[,step]]` (fields `f`
    /// of the line `code`): changes the selection.
    fn esel(&mut self, f: &[String], code: &str, ln: usize) -> Result<(), MeshError> {
        let ty = f.get(1).map(|s| s.to_ascii_uppercase()).unwrap_or_default();
        if ty == "NONE" {
            self.selection.clear();
            return Ok(());
        }
        if ty == "ALL" {
            self.selection = self.elem_index.values().map(|&(i, _)| i as u32).collect();
            return Ok(());
        }
        if f.get(2).map(|s| s.to_ascii_uppercase()) != Some("ELEM".into()) {
            return Err(perr(
                self.file,
                ln,
                format!("unsupported ESEL form '{code}' (expected ESEL,S|A|U,ELEM,,a[,b[,step]])"),
            ));
        }
        let ids = self.esel_range(f, ln)?;
        match ty.as_str() {
            "S" => self.selection = ids.into_iter().collect(),
            "A" => self.selection.extend(ids),
            "U" => {
                for i in ids {
                    self.selection.remove(&i);
                }
            }
            other => {
                return Err(perr(
                    self.file,
                    ln,
                    format!("unsupported ESEL type '{other}' (S, A, U, NONE, ALL)"),
                ))
            }
        }
        Ok(())
    }

    /// The elements of the range `a[,b[,step]]` in fields 4 to 6 of an ESEL
    /// line, as element indices; every id in it must be defined.
    fn esel_range(&self, f: &[String], ln: usize) -> Result<Vec<u32>, MeshError> {
        let num = |i: usize| -> Result<Option<u64>, MeshError> {
            match f.get(i).map(|s| s.as_str()) {
                None | Some("") => Ok(None),
                Some(s) => s.parse::<u64>().map(Some).map_err(|_| {
                    perr(self.file, ln, format!("cannot read '{s}' as an element id"))
                }),
            }
        };
        let a = num(4)?.ok_or_else(|| perr(self.file, ln, "ESEL without an element id".into()))?;
        let b = num(5)?.unwrap_or(a);
        let step = num(6)?.unwrap_or(1);
        if step == 0 || b < a {
            return Err(perr(
                self.file,
                ln,
                format!("empty ESEL range {a},{b},{step}"),
            ));
        }
        let mut ids = Vec::new();
        let mut id = a;
        while id <= b {
            match self.elem_index.get(&id) {
                Some(&(i, _)) => ids.push(i as u32),
                None => {
                    return Err(MeshError::MissingElement {
                        file: self.file.to_string(),
                        line: ln,
                        element: id,
                    })
                }
            }
            id += step;
        }
        Ok(ids)
    }

    /// `CM,NAME,ELEM`: stores the selection as component NAME (upper case).
    /// A muscle component may be defined once only.
    fn cm(&mut self, f: &[String], ln: usize) -> Result<(), MeshError> {
        let name = f
            .get(1)
            .filter(|s| !s.is_empty())
            .ok_or_else(|| perr(self.file, ln, "CM without a name".into()))?;
        let upper = name.to_ascii_uppercase();
        if MuscleName::parse(&upper).is_some()
            && self
                .components
                .iter()
                .any(|(n, _)| n.eq_ignore_ascii_case(&upper))
        {
            return Err(perr(
                self.file,
                ln,
                format!("component {name} is defined twice"),
            ));
        }
        self.components
            .push((upper, self.selection.iter().copied().collect()));
        Ok(())
    }

    /// The muscle names by k = 1, 2, ... (every k up to the largest must be
    /// given) and the components.
    fn finish(self) -> Result<(Vec<String>, Components), MeshError> {
        let mut names = self.names;
        names.sort_by_key(|(k, _)| *k);
        let mut out = Vec::new();
        for (i, (k, n)) in names.into_iter().enumerate() {
            if k != i + 1 {
                return Err(perr(
                    self.file,
                    1,
                    format!("muscleName({}) is missing", i + 1),
                ));
            }
            out.push(n);
        }
        Ok((out, self.components))
    }
}

struct Fibre {
    /// Node ids with the line each was defined on.
    nodes: Vec<(u64, usize)>,
}

/// Fibres per muscle index k (1-based), each the first NB_NODES_FIBER nodes.
fn parse_fibres(t: &Text) -> Result<BTreeMap<usize, Vec<Fibre>>, MeshError> {
    // (k, j) -> i -> (node, line)
    let mut raw: HashMap<(usize, usize), BTreeMap<usize, (u64, usize)>> = HashMap::new();
    let mut nb_nodes: HashMap<(usize, usize), (usize, usize)> = HashMap::new();
    let mut nb_fibres: BTreeMap<usize, (usize, usize)> = BTreeMap::new();
    for (k, line) in t.text.lines().enumerate() {
        let ln = k + 1;
        let code = line.split('!').next().unwrap_or("").trim();
        let upper = code.to_ascii_uppercase();
        let (kind, rest) = if let Some(r) = upper.strip_prefix("FIBER(") {
            (0, r)
        } else if let Some(r) = upper.strip_prefix("NB_NODES_FIBER(") {
            (1, r)
        } else if let Some(r) = upper.strip_prefix("NB_FIBERS(") {
            (2, r)
        } else {
            continue;
        };
        let bad = || perr(&t.file, ln, format!("cannot read '{code}'"));
        let (args, value) = rest.split_once(')').ok_or_else(bad)?;
        let value = value.trim().strip_prefix('=').ok_or_else(bad)?.trim();
        let value: u64 = value.parse().map_err(|_| bad())?;
        let args: Vec<usize> = args
            .split(',')
            .map(|s| s.trim().parse::<usize>())
            .collect::<Result<_, _>>()
            .map_err(|_| bad())?;
        match (kind, args.as_slice()) {
            (0, &[i, j, m]) => {
                if raw
                    .entry((m, j))
                    .or_default()
                    .insert(i, (value, ln))
                    .is_some()
                {
                    return Err(perr(
                        &t.file,
                        ln,
                        format!("FIBER({i},{j},{m}) is set twice"),
                    ));
                }
            }
            (1, &[j, m]) => {
                nb_nodes.insert((m, j), (value as usize, ln));
            }
            (2, &[m]) => {
                nb_fibres.insert(m, (value as usize, ln));
            }
            _ => return Err(bad()),
        }
    }
    let mut out = BTreeMap::new();
    for (&m, &(nf, ln)) in &nb_fibres {
        let mut list = Vec::new();
        for j in 1..=nf {
            let &(nn, nln) = nb_nodes.get(&(m, j)).ok_or_else(|| {
                perr(&t.file, ln, format!("NB_NODES_FIBER({j},{m}) is not given"))
            })?;
            let def = raw.get(&(m, j));
            let mut nodes = Vec::new();
            for i in 1..=nn {
                let &(n, l) = def.and_then(|d| d.get(&i)).ok_or_else(|| {
                    perr(&t.file, nln, format!("FIBER({i},{j},{m}) is not given"))
                })?;
                nodes.push((n, l));
            }
            list.push(Fibre { nodes });
        }
        out.insert(m, list);
    }
    Ok(out)
}
