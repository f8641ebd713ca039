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

    // Nodes, already turned into the head frame.
    let mut nodes = Vec::new();
    let mut node_ids = Vec::new();
    let mut node_index: HashMap<u64, (usize, usize)> = HashMap::new();
    for (k, line) in node_t.text.lines().enumerate() {
        let ln = k + 1;
        let toks: Vec<&str> = line.split_whitespace().collect();
        if toks.is_empty() {
            continue;
        }
        if toks.len() != 4 {
            return Err(perr(
                &node_t.file,
                ln,
                format!("expected 'id x y z', found {} values", toks.len()),
            ));
        }
        let id: u64 = toks[0].parse().map_err(|_| {
            perr(
                &node_t.file,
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
                        &node_t.file,
                        ln,
                        format!("cannot read '{}' as a coordinate", toks[i + 1]),
                    )
                })?;
        }
        if let Some(&(_, first_line)) = node_index.get(&id) {
            return Err(MeshError::DuplicateNodeId {
                file: node_t.file.clone(),
                line: ln,
                first_line,
                id,
            });
        }
        node_index.insert(id, (nodes.len(), ln));
        nodes.push(to_head(x));
        node_ids.push(id);
    }

    // Elements.
    let mut elements = Vec::new();
    let mut element_ids = Vec::new();
    let mut elem_index: HashMap<u64, (usize, usize)> = HashMap::new();
    for (k, line) in elem_t.text.lines().enumerate() {
        let ln = k + 1;
        let toks: Vec<&str> = line.split_whitespace().collect();
        if toks.is_empty() {
            continue;
        }
        if toks.len() != 14 {
            return Err(perr(
                &elem_t.file,
                ln,
                format!(
                    "expected 8 node ids, 5 attributes and the element id (14 columns), found {}",
                    toks.len()
                ),
            ));
        }
        let num = |t: &str| -> Result<u64, MeshError> {
            t.parse::<u64>()
                .map_err(|_| perr(&elem_t.file, ln, format!("cannot read '{t}' as an integer")))
        };
        let id = num(toks[13])?;
        let mut conn = [0u32; 8];
        for a in 0..8 {
            let n = num(toks[a])?;
            conn[a] = match node_index.get(&n) {
                Some(&(i, _)) => i as u32,
                None => {
                    return Err(MeshError::MissingNode {
                        file: elem_t.file.clone(),
                        line: ln,
                        element: id,
                        node: n,
                    })
                }
            };
        }
        if let Some(&(_, first_line)) = elem_index.get(&id) {
            return Err(MeshError::DuplicateElementId {
                file: elem_t.file.clone(),
                line: ln,
                first_line,
                id,
            });
        }
        elem_index.insert(id, (elements.len(), ln));
        elements.push(conn);
        element_ids.push(id);
    }

    let mut mesh = Mesh {
        source: dir.display().to_string(),
        nodes,
        node_ids,
        elements,
        element_ids,
        node_sets: BTreeMap::new(),
        muscles: Vec::new(),
    };

    // ANSYS order: mirror all elements if (and only if) every one is inverted.
    let n_inverted = (0..mesh.elements.len())
        .filter(|&e| crate::element::hex8::volume(&mesh.element_nodes(e)) < 0.0)
        .count();
    if n_inverted > 0 && n_inverted == mesh.elements.len() {
        for c in &mut mesh.elements {
            *c = [c[4], c[5], c[6], c[7], c[0], c[1], c[2], c[3]];
        }
    }

    // Node sets.
    for (name, t) in [("mandible", &jaw_t), ("hyoid", &hyoid_t)] {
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
        mesh.node_sets.insert(name.to_string(), set);
    }

    // Muscle element sets.
    let (names, components) = parse_muscles(&musc_t, &elem_index)?;

    // Fibres, as node id lists per muscle index (1-based k).
    let fibres = parse_fibres(&fib_t)?;

    // Styloid anchors: the side of each is that of the fibres ending at it.
    let mut anchors: HashMap<u64, [f64; 3]> = HashMap::new();
    for &(ansys, artisynth) in &ANCHOR_IDS {
        let mut ysum = 0.0;
        let mut count = 0;
        for list in fibres.values() {
            for f in list {
                if f.nodes.iter().any(|&(n, _)| n == ansys || n == artisynth) {
                    for &(n, _) in &f.nodes {
                        if let Some(&(i, _)) = node_index.get(&n) {
                            ysum += mesh.nodes[i][1];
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
    let position = |n: u64, line: usize| -> Result<[f64; 3], MeshError> {
        if let Some(&(i, _)) = node_index.get(&n) {
            return Ok(mesh.nodes[i]);
        }
        anchors.get(&n).copied().ok_or_else(|| {
            perr(
                &fib_t.file,
                line,
                format!("fibre node {n} is neither in tongue.node nor a styloid anchor"),
            )
        })
    };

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
        // Segments of the muscle's fibres, head frame.
        let mut segs: Vec<([f64; 3], [f64; 3])> = Vec::new();
        let mut mean = [0.0; 3];
        for f in list {
            let mut pts = Vec::with_capacity(f.nodes.len());
            for &(n, line) in &f.nodes {
                pts.push(position(n, line)?);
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
        if segs.is_empty() {
            return Err(MeshError::BadMuscleSet {
                file: fib_t.file.clone(),
                muscle: muscle.to_string(),
                message: "all its fibre segments have zero length".into(),
            });
        }
        let mut set = MuscleSet {
            name: muscle,
            elements: Vec::with_capacity(elems.len()),
            fibres: Vec::with_capacity(elems.len()),
        };
        for &e in elems {
            let c = mesh.element_centroid(e as usize);
            let mut best = (f64::INFINITY, [0.0; 3]);
            for &(a, b) in &segs {
                let d = point_segment_distance(c, a, b);
                if d < best.0 {
                    best = (d, sub(b, a));
                }
            }
            let mut dir = best.1;
            if dot(dir, mean) < 0.0 {
                dir = [-dir[0], -dir[1], -dir[2]];
            }
            let len = dot(dir, dir).sqrt();
            set.elements.push(e);
            set.fibres.push([dir[0] / len, dir[1] / len, dir[2] / len]);
        }
        mesh.muscles.push(set);
    }

    mesh.validate()?;
    Ok(mesh)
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
fn parse_muscles(
    t: &Text,
    elem_index: &HashMap<u64, (usize, usize)>,
) -> Result<(Vec<String>, Components), MeshError> {
    let mut names: Vec<(usize, String)> = Vec::new();
    let mut selection: BTreeSet<u32> = BTreeSet::new();
    let mut components: Components = Vec::new();
    for (k, line) in t.text.lines().enumerate() {
        let ln = k + 1;
        let code = line.split('!').next().unwrap_or("").trim();
        if code.is_empty() {
            continue;
        }
        // muscleName(k) = 'NAME'
        let lower = code.to_ascii_lowercase();
        if let Some(rest) = lower.strip_prefix("musclename(") {
            let close = rest
                .find(')')
                .ok_or_else(|| perr(&t.file, ln, "muscleName( without ')'".into()))?;
            let idx: usize = rest[..close]
                .trim()
                .parse()
                .map_err(|_| perr(&t.file, ln, format!("bad muscleName index in '{code}'")))?;
            let q1 = code.find('\'');
            let q2 = code.rfind('\'');
            match (q1, q2) {
                (Some(a), Some(b)) if b > a => names.push((idx, code[a + 1..b].trim().to_string())),
                _ => {
                    return Err(perr(
                        &t.file,
                        ln,
                        format!("muscle name not quoted in '{code}'"),
                    ))
                }
            }
            continue;
        }
        let f = fields(code);
        let cmd = f[0].to_ascii_uppercase();
        match cmd.as_str() {
            "ESEL" => {
                let ty = f.get(1).map(|s| s.to_ascii_uppercase()).unwrap_or_default();
                if ty == "NONE" {
                    selection.clear();
                    continue;
                }
                if ty == "ALL" {
                    selection = elem_index.values().map(|&(i, _)| i as u32).collect();
                    continue;
                }
                if f.get(2).map(|s| s.to_ascii_uppercase()) != Some("ELEM".into()) {
                    return Err(perr(
                        &t.file,
                        ln,
                        format!("unsupported ESEL form '{code}' (expected ESEL,S|A|U,ELEM,,a[,b[,step]])"),
                    ));
                }
                let num = |i: usize| -> Result<Option<u64>, MeshError> {
                    match f.get(i).map(|s| s.as_str()) {
                        None | Some("") => Ok(None),
                        Some(s) => s.parse::<u64>().map(Some).map_err(|_| {
                            perr(&t.file, ln, format!("cannot read '{s}' as an element id"))
                        }),
                    }
                };
                let a = num(4)?
                    .ok_or_else(|| perr(&t.file, ln, "ESEL without an element id".into()))?;
                let b = num(5)?.unwrap_or(a);
                let step = num(6)?.unwrap_or(1);
                if step == 0 || b < a {
                    return Err(perr(
                        &t.file,
                        ln,
                        format!("empty ESEL range {a},{b},{step}"),
                    ));
                }
                let mut ids = Vec::new();
                let mut id = a;
                while id <= b {
                    match elem_index.get(&id) {
                        Some(&(i, _)) => ids.push(i as u32),
                        None => {
                            return Err(MeshError::MissingElement {
                                file: t.file.clone(),
                                line: ln,
                                element: id,
                            })
                        }
                    }
                    id += step;
                }
                match ty.as_str() {
                    "S" => selection = ids.into_iter().collect(),
                    "A" => selection.extend(ids),
                    "U" => {
                        for i in ids {
                            selection.remove(&i);
                        }
                    }
                    other => {
                        return Err(perr(
                            &t.file,
                            ln,
                            format!("unsupported ESEL type '{other}' (S, A, U, NONE, ALL)"),
                        ))
                    }
                }
            }
            "CM" => {
                let name = f
                    .get(1)
                    .filter(|s| !s.is_empty())
                    .ok_or_else(|| perr(&t.file, ln, "CM without a name".into()))?;
                let upper = name.to_ascii_uppercase();
                if MuscleName::parse(&upper).is_some()
                    && components
                        .iter()
                        .any(|(n, _)| n.eq_ignore_ascii_case(&upper))
                {
                    return Err(perr(
                        &t.file,
                        ln,
                        format!("component {name} is defined twice"),
                    ));
                }
                components.push((upper, selection.iter().copied().collect()));
            }
            _ => {}
        }
    }
    names.sort_by_key(|(k, _)| *k);
    let mut out = Vec::new();
    for (i, (k, n)) in names.into_iter().enumerate() {
        if k != i + 1 {
            return Err(perr(
                &t.file,
                1,
                format!("muscleName({}) is missing", i + 1),
            ));
        }
        out.push(n);
    }
    Ok((out, components))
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
