//! Abaqus input files (`.inp`): the subset that describes a glossa mesh.
//!
//! Schema (keywords and parameter names are case-insensitive; `**` starts a
//! comment line; a data line that ends with a comma continues on the next):
//!
//! - `*NODE` (optionally `NSET=name`): data lines `id, x, y, z` in metres.
//!   Nodes are numbered in order of appearance; the ids are kept in
//!   [`Mesh::node_ids`].
//! - `*ELEMENT, TYPE=C3D8` (also `C3D8R`, `C3D8H`; any other type is refused
//!   naming the line), optionally `ELSET=<muscle>`: data lines
//!   `id, n1, ..., n8` in Abaqus (= VTK) hexahedron order.
//! - `*NSET, NSET=name` (optionally `GENERATE`): node ids, or with
//!   `GENERATE` lines `first, last[, step]`. Repeated definitions append.
//! - `*ELSET, ELSET=<muscle>` (optionally `GENERATE`): element ids of a
//!   muscle set. The name must be a muscle name (`GGP`, `STY_L`, ...: see
//!   [`MuscleName`]); the glossa format has no other element sets, so any
//!   other name is an [`MeshError::UnknownMuscle`] naming the line.
//! - `*DISTRIBUTION, NAME=<muscle>_FIBRE, LOCATION=ELEMENT`: data lines
//!   `element_id, ax, ay, az`, the reference fibre direction of the muscle
//!   in that element. A first data line that starts with a comma is Abaqus's
//!   default line and is skipped. Every element of a muscle set needs
//!   exactly one fibre; a fibre for an element outside the set is refused.
//! - Any other keyword (`*HEADING`, `*MATERIAL`, `*STEP`, ...) is skipped with
//!   its data lines.
//!
//! Every error names the file and the line; the mesh is validated with
//! [`Mesh::validate`] before it is returned.

use super::{Mesh, MeshError, MuscleSet};
use crate::muscle_names::MuscleName;
use std::collections::{BTreeMap, HashMap, HashSet};
use std::fmt::Write as _;
use std::path::Path;

/// Reads an Abaqus `.inp` mesh file.
pub fn read_inp(path: &Path) -> Result<Mesh, MeshError> {
    let file = path.display().to_string();
    let text = std::fs::read(path).map_err(|source| MeshError::Io {
        file: file.clone(),
        source,
    })?;
    // Abaqus files are ASCII; tolerate Latin-1 comments.
    let text = match String::from_utf8(text) {
        Ok(s) => s,
        Err(e) => e.into_bytes().iter().map(|&b| b as char).collect(),
    };
    parse_inp(&text, &file)
}

/// What the data lines that follow a keyword line mean.
enum Block {
    Skip,
    Node { nset: Option<String> },
    Element { elset: Option<(MuscleName, usize)> },
    Nset { name: String, generate: bool },
    Elset { muscle: MuscleName, generate: bool },
    Distribution { muscle: MuscleName, first: bool },
}

/// A fibre data line: element id, direction, line number.
type FibreLine = (u64, [f64; 3], usize);

struct PendingElement {
    id: u64,
    nodes: [u64; 8],
    line: usize,
}

/// Parses the text of an Abaqus `.inp` file; `file` names it in messages.
pub fn parse_inp(text: &str, file: &str) -> Result<Mesh, MeshError> {
    let perr = |line: usize, message: String| MeshError::Parse {
        file: file.to_string(),
        line,
        message,
    };

    // Nodes: id -> (index, line).
    let mut node_index: HashMap<u64, (usize, usize)> = HashMap::new();
    let mut nodes: Vec<[f64; 3]> = Vec::new();
    let mut node_ids: Vec<u64> = Vec::new();
    // Elements: id -> (index, line).
    let mut elem_index: HashMap<u64, (usize, usize)> = HashMap::new();
    let mut elements: Vec<PendingElement> = Vec::new();
    // Node sets: name -> (node id, line), in order.
    let mut nsets: Vec<(String, Vec<(u64, usize)>)> = Vec::new();
    // Muscle sets: name -> (element id, line), in order of first appearance.
    let mut elsets: Vec<(MuscleName, Vec<(u64, usize)>)> = Vec::new();
    // Fibres: muscle -> (element id, direction, line).
    let mut fibres: Vec<(MuscleName, Vec<FibreLine>)> = Vec::new();

    fn nset_slot<'a>(
        v: &'a mut Vec<(String, Vec<(u64, usize)>)>,
        name: &str,
    ) -> &'a mut Vec<(u64, usize)> {
        let i = match v.iter().position(|(n, _)| n == name) {
            Some(i) => i,
            None => {
                v.push((name.to_string(), Vec::new()));
                v.len() - 1
            }
        };
        &mut v[i].1
    }
    fn elset_slot(v: &mut Vec<(MuscleName, Vec<(u64, usize)>)>, name: MuscleName) -> usize {
        match v.iter().position(|(n, _)| *n == name) {
            Some(i) => i,
            None => {
                v.push((name, Vec::new()));
                v.len() - 1
            }
        }
    }

    let parse_u64 = |tok: &str, line: usize, what: &str| -> Result<u64, MeshError> {
        let t = tok.trim();
        t.parse::<u64>()
            .map_err(|_| perr(line, format!("cannot read '{t}' as {what}")))
    };
    let parse_f64 = |tok: &str, line: usize, what: &str| -> Result<f64, MeshError> {
        let t = tok.trim();
        match t.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(perr(line, format!("cannot read '{t}' as {what}"))),
        }
    };

    let mut block = Block::Skip;
    // Continuation of a data record over several lines: tokens and first line.
    let mut pending: Vec<String> = Vec::new();
    let mut pending_line = 0usize;

    for (k, raw) in text.lines().enumerate() {
        let line_no = k + 1;
        let line = raw.trim_end_matches('\r').trim();
        if line.starts_with("**") {
            continue;
        }
        if line.is_empty() {
            continue;
        }
        if let Some(kw) = line.strip_prefix('*') {
            if !pending.is_empty() {
                return Err(perr(
                    pending_line,
                    "data line ends with a comma but no continuation follows".into(),
                ));
            }
            let mut parts = kw.split(',');
            let keyword = parts
                .next()
                .unwrap_or("")
                .trim()
                .to_ascii_uppercase()
                .split_whitespace()
                .collect::<Vec<_>>()
                .join(" ");
            let mut params: Vec<(String, Option<String>)> = Vec::new();
            for p in parts {
                let p = p.trim();
                if p.is_empty() {
                    continue;
                }
                match p.split_once('=') {
                    Some((a, b)) => params.push((
                        a.trim().to_ascii_uppercase(),
                        Some(b.trim().trim_matches('"').to_string()),
                    )),
                    None => params.push((p.to_ascii_uppercase(), None)),
                }
            }
            let param = |name: &str| -> Option<&str> {
                params
                    .iter()
                    .find(|(k, _)| k == name)
                    .and_then(|(_, v)| v.as_deref())
            };
            let flag = |name: &str| params.iter().any(|(k, _)| k == name);
            block = match keyword.as_str() {
                "NODE" => Block::Node {
                    nset: param("NSET").map(str::to_string),
                },
                "ELEMENT" => {
                    let ty = param("TYPE").ok_or_else(|| {
                        perr(
                            line_no,
                            "*ELEMENT without TYPE= (expected TYPE=C3D8)".into(),
                        )
                    })?;
                    let ty_up = ty.to_ascii_uppercase();
                    if !matches!(ty_up.as_str(), "C3D8" | "C3D8R" | "C3D8H") {
                        return Err(perr(
                            line_no,
                            format!(
                                "element type {ty} is not supported: glossa reads 8-node \
                                 hexahedra only (C3D8, C3D8R, C3D8H)"
                            ),
                        ));
                    }
                    let elset = match param("ELSET") {
                        None => None,
                        Some(name) => match MuscleName::parse(name) {
                            Some(m) => Some((m, elset_slot(&mut elsets, m))),
                            None => {
                                return Err(MeshError::UnknownMuscle {
                                    file: file.to_string(),
                                    line: line_no,
                                    name: name.to_string(),
                                })
                            }
                        },
                    };
                    Block::Element { elset }
                }
                "NSET" => {
                    let name = param("NSET")
                        .ok_or_else(|| perr(line_no, "*NSET without NSET=<name>".into()))?;
                    if name.is_empty() {
                        return Err(perr(line_no, "*NSET with an empty name".into()));
                    }
                    if param("ELSET").is_some() {
                        return Err(perr(
                            line_no,
                            "*NSET with ELSET= is not supported; list the node ids".into(),
                        ));
                    }
                    nset_slot(&mut nsets, name);
                    Block::Nset {
                        name: name.to_string(),
                        generate: flag("GENERATE"),
                    }
                }
                "ELSET" => {
                    let name = param("ELSET")
                        .ok_or_else(|| perr(line_no, "*ELSET without ELSET=<name>".into()))?;
                    let muscle =
                        MuscleName::parse(name).ok_or_else(|| MeshError::UnknownMuscle {
                            file: file.to_string(),
                            line: line_no,
                            name: name.to_string(),
                        })?;
                    elset_slot(&mut elsets, muscle);
                    Block::Elset {
                        muscle,
                        generate: flag("GENERATE"),
                    }
                }
                "DISTRIBUTION" => {
                    let name = param("NAME").ok_or_else(|| {
                        perr(line_no, "*DISTRIBUTION without NAME=<muscle>_FIBRE".into())
                    })?;
                    if let Some(loc) = param("LOCATION") {
                        if !loc.eq_ignore_ascii_case("ELEMENT") {
                            return Err(perr(
                                line_no,
                                format!("*DISTRIBUTION LOCATION={loc}: expected LOCATION=ELEMENT"),
                            ));
                        }
                    }
                    let up = name.to_ascii_uppercase();
                    let base = up
                        .strip_suffix("_FIBRE")
                        .or_else(|| up.strip_suffix("_FIBER"))
                        .ok_or_else(|| {
                            perr(
                                line_no,
                                format!(
                                    "*DISTRIBUTION NAME={name}: expected <muscle>_FIBRE, \
                                     e.g. GGP_FIBRE"
                                ),
                            )
                        })?;
                    let muscle =
                        MuscleName::parse(base).ok_or_else(|| MeshError::UnknownMuscle {
                            file: file.to_string(),
                            line: line_no,
                            name: base.to_string(),
                        })?;
                    if !fibres.iter().any(|(m, _)| *m == muscle) {
                        fibres.push((muscle, Vec::new()));
                    }
                    Block::Distribution {
                        muscle,
                        first: true,
                    }
                }
                _ => Block::Skip,
            };
            continue;
        }

        // A data line.
        if matches!(block, Block::Skip) {
            continue;
        }
        if let Block::Distribution { first, .. } = &mut block {
            let was_first = *first;
            *first = false;
            if was_first && line.starts_with(',') {
                continue; // Abaqus's default line
            }
        }
        if pending.is_empty() {
            pending_line = line_no;
        }
        let continues = line.ends_with(',');
        pending.extend(
            line.split(',')
                .map(str::trim)
                .filter(|t| !t.is_empty())
                .map(str::to_string),
        );
        let needed = match block {
            Block::Node { .. } => Some(4),
            Block::Element { .. } => Some(9),
            Block::Distribution { .. } => Some(4),
            _ => None,
        };
        if continues && needed.is_some_and(|n| pending.len() < n) {
            continue;
        }
        let toks = std::mem::take(&mut pending);
        let ln = pending_line;
        match &block {
            Block::Skip => {}
            Block::Node { nset } => {
                if toks.len() != 4 {
                    return Err(perr(
                        ln,
                        format!(
                            "a node line needs 'id, x, y, z', found {} values",
                            toks.len()
                        ),
                    ));
                }
                let id = parse_u64(&toks[0], ln, "a node id")?;
                let x = [
                    parse_f64(&toks[1], ln, "a coordinate")?,
                    parse_f64(&toks[2], ln, "a coordinate")?,
                    parse_f64(&toks[3], ln, "a coordinate")?,
                ];
                if let Some(&(_, first_line)) = node_index.get(&id) {
                    return Err(MeshError::DuplicateNodeId {
                        file: file.to_string(),
                        line: ln,
                        first_line,
                        id,
                    });
                }
                node_index.insert(id, (nodes.len(), ln));
                nodes.push(x);
                node_ids.push(id);
                if let Some(name) = nset {
                    nset_slot(&mut nsets, name).push((id, ln));
                }
            }
            Block::Element { elset } => {
                if toks.len() != 9 {
                    return Err(perr(
                        ln,
                        format!(
                            "a C3D8 element needs 'id, n1, ..., n8', found {} values",
                            toks.len()
                        ),
                    ));
                }
                let id = parse_u64(&toks[0], ln, "an element id")?;
                let mut conn = [0u64; 8];
                for (a, t) in toks[1..].iter().enumerate() {
                    conn[a] = parse_u64(t, ln, "a node id")?;
                }
                if let Some(&(_, first_line)) = elem_index.get(&id) {
                    return Err(MeshError::DuplicateElementId {
                        file: file.to_string(),
                        line: ln,
                        first_line,
                        id,
                    });
                }
                elem_index.insert(id, (elements.len(), ln));
                elements.push(PendingElement {
                    id,
                    nodes: conn,
                    line: ln,
                });
                if let Some((_, slot)) = elset {
                    elsets[*slot].1.push((id, ln));
                }
            }
            Block::Nset { name, generate } => {
                let ids = id_list(&toks, *generate, ln, "a node id", &perr)?;
                let slot = nset_slot(&mut nsets, name);
                slot.extend(ids.into_iter().map(|i| (i, ln)));
            }
            Block::Elset { muscle, generate } => {
                let ids = id_list(&toks, *generate, ln, "an element id", &perr)?;
                let slot = elset_slot(&mut elsets, *muscle);
                elsets[slot].1.extend(ids.into_iter().map(|i| (i, ln)));
            }
            Block::Distribution { muscle, .. } => {
                if toks.len() != 4 {
                    return Err(perr(
                        ln,
                        format!(
                            "a fibre line needs 'element_id, ax, ay, az', found {} values",
                            toks.len()
                        ),
                    ));
                }
                let id = parse_u64(&toks[0], ln, "an element id")?;
                let a = [
                    parse_f64(&toks[1], ln, "a fibre component")?,
                    parse_f64(&toks[2], ln, "a fibre component")?,
                    parse_f64(&toks[3], ln, "a fibre component")?,
                ];
                if let Some((_, v)) = fibres.iter_mut().find(|(m, _)| m == muscle) {
                    v.push((id, a, ln));
                }
            }
        }
    }
    if !pending.is_empty() {
        return Err(perr(
            pending_line,
            "the file ends inside a data record (a line ends with a comma)".into(),
        ));
    }

    // Resolve element connectivity.
    let mut conn_idx: Vec<[u32; 8]> = Vec::with_capacity(elements.len());
    for e in &elements {
        let mut c = [0u32; 8];
        for (slot, &node) in c.iter_mut().zip(&e.nodes) {
            match node_index.get(&node) {
                Some(&(i, _)) => *slot = i as u32,
                None => {
                    return Err(MeshError::MissingNode {
                        file: file.to_string(),
                        line: e.line,
                        element: e.id,
                        node,
                    })
                }
            }
        }
        conn_idx.push(c);
    }

    // Node sets.
    let mut node_sets = BTreeMap::new();
    for (name, list) in nsets {
        let mut seen = HashSet::new();
        let mut idx = Vec::with_capacity(list.len());
        for (id, ln) in list {
            match node_index.get(&id) {
                Some(&(i, _)) => {
                    if seen.insert(i) {
                        idx.push(i as u32);
                    }
                }
                None => {
                    return Err(perr(
                        ln,
                        format!("node set '{name}' refers to node {id}, which is not defined"),
                    ))
                }
            }
        }
        node_sets.insert(name, idx);
    }

    // Muscle sets with their fibres.
    let mut muscles = Vec::new();
    for (name, list) in &elsets {
        let mut seen = HashSet::new();
        let mut elems = Vec::with_capacity(list.len());
        for &(id, ln) in list {
            match elem_index.get(&id) {
                Some(&(i, _)) => {
                    if seen.insert(i) {
                        elems.push((i as u32, id));
                    }
                }
                None => {
                    return Err(MeshError::MissingElement {
                        file: file.to_string(),
                        line: ln,
                        element: id,
                    })
                }
            }
        }
        let member_ids: HashSet<u64> = elems.iter().map(|&(_, id)| id).collect();
        let given: &[FibreLine] = fibres
            .iter()
            .find(|(m, _)| m == name)
            .map(|(_, v)| v.as_slice())
            .unwrap_or(&[]);
        let mut by_elem: HashMap<u64, ([f64; 3], usize)> = HashMap::new();
        for &(id, a, ln) in given {
            if !elem_index.contains_key(&id) {
                return Err(MeshError::MissingElement {
                    file: file.to_string(),
                    line: ln,
                    element: id,
                });
            }
            if !member_ids.contains(&id) {
                return Err(perr(
                    ln,
                    format!("fibre of {name} for element {id}, which is not in the set {name}"),
                ));
            }
            if let Some((_, first)) = by_elem.insert(id, (a, ln)) {
                return Err(perr(
                    ln,
                    format!("second fibre of {name} for element {id} (first on line {first})"),
                ));
            }
        }
        let mut dirs = Vec::with_capacity(elems.len());
        for &(_, id) in &elems {
            match by_elem.get(&id) {
                Some(&(a, _)) => dirs.push(a),
                None => {
                    return Err(MeshError::BadMuscleSet {
                        file: file.to_string(),
                        muscle: name.to_string(),
                        message: format!(
                            "element {id} has no fibre direction (expected a line \
                             '{id}, ax, ay, az' under *DISTRIBUTION, NAME={name}_FIBRE)"
                        ),
                    })
                }
            }
        }
        muscles.push(MuscleSet {
            name: *name,
            elements: elems.into_iter().map(|(i, _)| i).collect(),
            fibres: dirs,
        });
    }
    for (name, list) in &fibres {
        if !elsets.iter().any(|(m, _)| m == name) {
            let ln = list.first().map(|f| f.2).unwrap_or(0);
            return Err(perr(
                ln,
                format!("fibres given for {name}, which has no *ELSET, ELSET={name}"),
            ));
        }
    }

    let mut mesh = Mesh {
        source: file.to_string(),
        nodes,
        node_ids,
        elements: conn_idx,
        element_ids: elements.iter().map(|e| e.id).collect(),
        node_sets,
        muscles,
    };
    mesh.validate()?;
    Ok(mesh)
}

/// Reads a list of ids, or with `generate` a `first, last[, step]` range.
fn id_list(
    toks: &[String],
    generate: bool,
    line: usize,
    what: &str,
    perr: &dyn Fn(usize, String) -> MeshError,
) -> Result<Vec<u64>, MeshError> {
    let parse = |t: &str| {
        t.trim()
            .parse::<u64>()
            .map_err(|_| perr(line, format!("cannot read '{}' as {what}", t.trim())))
    };
    if !generate {
        return toks.iter().map(|t| parse(t)).collect();
    }
    if toks.len() < 2 || toks.len() > 3 {
        return Err(perr(
            line,
            format!(
                "a GENERATE line needs 'first, last[, step]', found {} values",
                toks.len()
            ),
        ));
    }
    let a = parse(&toks[0])?;
    let b = parse(&toks[1])?;
    let s = if toks.len() == 3 { parse(&toks[2])? } else { 1 };
    if s == 0 || b < a {
        return Err(perr(
            line,
            format!("GENERATE range {a}, {b}, {s} is empty or has a zero step"),
        ));
    }
    if (b - a) / s > 10_000_000 {
        return Err(perr(
            line,
            format!("GENERATE range {a}, {b}, {s} is too long"),
        ));
    }
    Ok((a..=b).step_by(s as usize).collect())
}

/// Writes a mesh as Abaqus `.inp` text in the schema that [`parse_inp`] reads
/// (node coordinates and fibres printed so that they read back exactly).
pub fn write_inp(mesh: &Mesh) -> String {
    let mut s = String::new();
    let f = super::vtu::fmt_f64;
    let _ = writeln!(s, "** glossa hexahedral mesh");
    let _ = writeln!(s, "** source: {}", mesh.source.replace(['\n', '\r'], " "));
    let _ = writeln!(
        s,
        "** {} nodes, {} elements, {} node sets, {} muscle sets",
        mesh.nodes.len(),
        mesh.elements.len(),
        mesh.node_sets.len(),
        mesh.muscles.len()
    );
    let _ = writeln!(s, "*NODE");
    for (i, p) in mesh.nodes.iter().enumerate() {
        let _ = writeln!(
            s,
            "{}, {}, {}, {}",
            mesh.node_ids[i],
            f(p[0]),
            f(p[1]),
            f(p[2])
        );
    }
    let _ = writeln!(s, "*ELEMENT, TYPE=C3D8");
    for (e, c) in mesh.elements.iter().enumerate() {
        let _ = write!(s, "{}", mesh.element_ids[e]);
        for &n in c {
            let _ = write!(s, ", {}", mesh.node_ids[n as usize]);
        }
        s.push('\n');
    }
    let write_ids = |s: &mut String, ids: &mut dyn Iterator<Item = u64>| {
        let mut k = 0;
        for id in ids {
            if k > 0 {
                s.push_str(if k % 16 == 0 { ",\n" } else { ", " });
            }
            let _ = write!(s, "{id}");
            k += 1;
        }
        if k > 0 {
            s.push('\n');
        }
    };
    for (name, nodes) in &mesh.node_sets {
        let _ = writeln!(s, "*NSET, NSET={name}");
        write_ids(
            &mut s,
            &mut nodes.iter().map(|&n| mesh.node_ids[n as usize]),
        );
    }
    for m in &mesh.muscles {
        let _ = writeln!(s, "*ELSET, ELSET={}", m.name);
        write_ids(
            &mut s,
            &mut m.elements.iter().map(|&e| mesh.element_ids[e as usize]),
        );
    }
    for m in &mesh.muscles {
        let _ = writeln!(s, "*DISTRIBUTION, NAME={}_FIBRE, LOCATION=ELEMENT", m.name);
        for (k, &e) in m.elements.iter().enumerate() {
            let a = m.fibres[k];
            let _ = writeln!(
                s,
                "{}, {}, {}, {}",
                mesh.element_ids[e as usize],
                f(a[0]),
                f(a[1]),
                f(a[2])
            );
        }
    }
    s
}
