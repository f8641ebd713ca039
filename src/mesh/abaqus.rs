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

impl Block {
    /// The number of values a data record of this block has, where it is
    /// fixed: a line that ends with a comma continues the record until then.
    fn record_len(&self) -> Option<usize> {
        match self {
            Block::Node { .. } => Some(4),
            Block::Element { .. } => Some(9),
            Block::Distribution { .. } => Some(4),
            _ => None,
        }
    }
}

/// A fibre data line: element id, direction, line number.
type FibreLine = (u64, [f64; 3], usize);

/// Ids with the line each was given on, in order.
type IdLines = Vec<(u64, usize)>;

struct PendingElement {
    id: u64,
    nodes: [u64; 8],
    line: usize,
}

/// A [`MeshError::Parse`] at `line` of `file`.
fn parse_error(file: &str, line: usize, message: String) -> MeshError {
    MeshError::Parse {
        file: file.to_string(),
        line,
        message,
    }
}

/// Reads a token as an id (`what` names it in the message).
fn parse_id(file: &str, tok: &str, line: usize, what: &str) -> Result<u64, MeshError> {
    let t = tok.trim();
    t.parse::<u64>()
        .map_err(|_| parse_error(file, line, format!("cannot read '{t}' as {what}")))
}

/// Reads a token as a finite number (`what` names it in the message).
fn parse_finite(file: &str, tok: &str, line: usize, what: &str) -> Result<f64, MeshError> {
    let t = tok.trim();
    match t.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(parse_error(
            file,
            line,
            format!("cannot read '{t}' as {what}"),
        )),
    }
}

/// Reads three tokens as a finite vector (`what` names a component).
fn parse_vector(
    file: &str,
    toks: &[String],
    line: usize,
    what: &str,
) -> Result<[f64; 3], MeshError> {
    Ok([
        parse_finite(file, &toks[0], line, what)?,
        parse_finite(file, &toks[1], line, what)?,
        parse_finite(file, &toks[2], line, what)?,
    ])
}

/// A keyword line: the keyword (upper case, single spaces) and its
/// parameters (names upper case, values unquoted).
struct KeywordLine {
    keyword: String,
    params: Vec<(String, Option<String>)>,
}

impl KeywordLine {
    /// Splits the text after the `*` of a keyword line.
    fn parse(kw: &str) -> Self {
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
        KeywordLine { keyword, params }
    }

    /// The value of parameter `name` (upper case), if given with one.
    fn param(&self, name: &str) -> Option<&str> {
        self.params
            .iter()
            .find(|(k, _)| k == name)
            .and_then(|(_, v)| v.as_deref())
    }

    /// Whether parameter `name` (upper case) is given, with or without a value.
    fn flag(&self, name: &str) -> bool {
        self.params.iter().any(|(k, _)| k == name)
    }
}

/// A data record being assembled from a line that ends with a comma and the
/// lines that continue it.
#[derive(Default)]
struct PendingRecord {
    tokens: Vec<String>,
    /// The line the record starts on.
    first_line: usize,
}

impl PendingRecord {
    /// Whether a record has been started and not finished.
    fn is_open(&self) -> bool {
        !self.tokens.is_empty()
    }

    /// Adds the values of a data line; returns the record and its first line
    /// once it is complete (the line does not end with a comma, or the record
    /// has its `record_len` values).
    fn add_line(
        &mut self,
        line: &str,
        line_no: usize,
        record_len: Option<usize>,
    ) -> Option<(Vec<String>, usize)> {
        if self.tokens.is_empty() {
            self.first_line = line_no;
        }
        let continues = line.ends_with(',');
        self.tokens.extend(
            line.split(',')
                .map(str::trim)
                .filter(|t| !t.is_empty())
                .map(str::to_string),
        );
        if continues && record_len.is_some_and(|n| self.tokens.len() < n) {
            return None;
        }
        Some((std::mem::take(&mut self.tokens), self.first_line))
    }
}

/// What has been read so far: nodes and elements by id, sets and fibres by
/// name, each with the line it came from, so that the checks at the end can
/// name it.
struct InpContents<'f> {
    file: &'f str,
    /// Nodes: id -> (index, line).
    node_index: HashMap<u64, (usize, usize)>,
    nodes: Vec<[f64; 3]>,
    node_ids: Vec<u64>,
    /// Elements: id -> (index, line).
    elem_index: HashMap<u64, (usize, usize)>,
    elements: Vec<PendingElement>,
    /// Node sets: name -> (node id, line), in order.
    nsets: Vec<(String, IdLines)>,
    /// Muscle sets: name -> (element id, line), in order of first appearance.
    elsets: Vec<(MuscleName, IdLines)>,
    /// Fibres: muscle -> (element id, direction, line).
    fibres: Vec<(MuscleName, Vec<FibreLine>)>,
}

impl<'f> InpContents<'f> {
    fn new(file: &'f str) -> Self {
        InpContents {
            file,
            node_index: HashMap::new(),
            nodes: Vec::new(),
            node_ids: Vec::new(),
            elem_index: HashMap::new(),
            elements: Vec::new(),
            nsets: Vec::new(),
            elsets: Vec::new(),
            fibres: Vec::new(),
        }
    }

    fn perr(&self, line: usize, message: String) -> MeshError {
        parse_error(self.file, line, message)
    }

    fn unknown_muscle(&self, line: usize, name: &str) -> MeshError {
        MeshError::UnknownMuscle {
            file: self.file.to_string(),
            line,
            name: name.to_string(),
        }
    }

    /// The node set `name`, created empty if it is new.
    fn nset_slot(&mut self, name: &str) -> &mut IdLines {
        let i = match self.nsets.iter().position(|(n, _)| n == name) {
            Some(i) => i,
            None => {
                self.nsets.push((name.to_string(), Vec::new()));
                self.nsets.len() - 1
            }
        };
        &mut self.nsets[i].1
    }

    /// The index of muscle set `name` in `elsets`, created empty if it is new.
    fn elset_slot(&mut self, name: MuscleName) -> usize {
        match self.elsets.iter().position(|(n, _)| *n == name) {
            Some(i) => i,
            None => {
                self.elsets.push((name, Vec::new()));
                self.elsets.len() - 1
            }
        }
    }

    /// Starts the block of a keyword line.
    fn open_block(&mut self, kw: &KeywordLine, line_no: usize) -> Result<Block, MeshError> {
        Ok(match kw.keyword.as_str() {
            "NODE" => Block::Node {
                nset: kw.param("NSET").map(str::to_string),
            },
            "ELEMENT" => self.open_element(kw, line_no)?,
            "NSET" => self.open_nset(kw, line_no)?,
            "ELSET" => self.open_elset(kw, line_no)?,
            "DISTRIBUTION" => self.open_distribution(kw, line_no)?,
            _ => Block::Skip,
        })
    }

    /// `*ELEMENT, TYPE=C3D8[, ELSET=<muscle>]`.
    fn open_element(&mut self, kw: &KeywordLine, line_no: usize) -> Result<Block, MeshError> {
        let ty = kw.param("TYPE").ok_or_else(|| {
            self.perr(
                line_no,
                "*ELEMENT without TYPE= (expected TYPE=C3D8)".into(),
            )
        })?;
        let ty_up = ty.to_ascii_uppercase();
        if !matches!(ty_up.as_str(), "C3D8" | "C3D8R" | "C3D8H") {
            return Err(self.perr(
                line_no,
                format!(
                    "element type {ty} is not supported: glossa reads 8-node \
                     hexahedra only (C3D8, C3D8R, C3D8H)"
                ),
            ));
        }
        let elset = match kw.param("ELSET") {
            None => None,
            Some(name) => match MuscleName::parse(name) {
                Some(m) => Some((m, self.elset_slot(m))),
                None => return Err(self.unknown_muscle(line_no, name)),
            },
        };
        Ok(Block::Element { elset })
    }

    /// `*NSET, NSET=name[, GENERATE]`.
    fn open_nset(&mut self, kw: &KeywordLine, line_no: usize) -> Result<Block, MeshError> {
        let name = kw
            .param("NSET")
            .ok_or_else(|| self.perr(line_no, "*NSET without NSET=<name>".into()))?;
        if name.is_empty() {
            return Err(self.perr(line_no, "*NSET with an empty name".into()));
        }
        if kw.param("ELSET").is_some() {
            return Err(self.perr(
                line_no,
                "*NSET with ELSET= is not supported; list the node ids".into(),
            ));
        }
        self.nset_slot(name);
        Ok(Block::Nset {
            name: name.to_string(),
            generate: kw.flag("GENERATE"),
        })
    }

    /// `*ELSET, ELSET=<muscle>[, GENERATE]`.
    fn open_elset(&mut self, kw: &KeywordLine, line_no: usize) -> Result<Block, MeshError> {
        let name = kw
            .param("ELSET")
            .ok_or_else(|| self.perr(line_no, "*ELSET without ELSET=<name>".into()))?;
        let muscle = MuscleName::parse(name).ok_or_else(|| self.unknown_muscle(line_no, name))?;
        self.elset_slot(muscle);
        Ok(Block::Elset {
            muscle,
            generate: kw.flag("GENERATE"),
        })
    }

    /// `*DISTRIBUTION, NAME=<muscle>_FIBRE[, LOCATION=ELEMENT]`.
    fn open_distribution(&mut self, kw: &KeywordLine, line_no: usize) -> Result<Block, MeshError> {
        let name = kw.param("NAME").ok_or_else(|| {
            self.perr(line_no, "*DISTRIBUTION without NAME=<muscle>_FIBRE".into())
        })?;
        if let Some(loc) = kw.param("LOCATION") {
            if !loc.eq_ignore_ascii_case("ELEMENT") {
                return Err(self.perr(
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
                self.perr(
                    line_no,
                    format!(
                        "*DISTRIBUTION NAME={name}: expected <muscle>_FIBRE, \
                         e.g. GGP_FIBRE"
                    ),
                )
            })?;
        let muscle = MuscleName::parse(base).ok_or_else(|| self.unknown_muscle(line_no, base))?;
        if !self.fibres.iter().any(|(m, _)| *m == muscle) {
            self.fibres.push((muscle, Vec::new()));
        }
        Ok(Block::Distribution {
            muscle,
            first: true,
        })
    }

    /// Takes one complete data record of `block`, which started on line `ln`.
    fn read_record(&mut self, block: &Block, toks: &[String], ln: usize) -> Result<(), MeshError> {
        match block {
            Block::Skip => {}
            Block::Node { nset } => self.read_node(nset.as_deref(), toks, ln)?,
            Block::Element { elset } => self.read_element(*elset, toks, ln)?,
            Block::Nset { name, generate } => {
                let ids = id_list(toks, *generate, ln, "a node id", self.file)?;
                let slot = self.nset_slot(name);
                slot.extend(ids.into_iter().map(|i| (i, ln)));
            }
            Block::Elset { muscle, generate } => {
                let ids = id_list(toks, *generate, ln, "an element id", self.file)?;
                let slot = self.elset_slot(*muscle);
                self.elsets[slot].1.extend(ids.into_iter().map(|i| (i, ln)));
            }
            Block::Distribution { muscle, .. } => self.read_fibre(*muscle, toks, ln)?,
        }
        Ok(())
    }

    /// A node record `id, x, y, z`, added to node set `nset` if given.
    fn read_node(
        &mut self,
        nset: Option<&str>,
        toks: &[String],
        ln: usize,
    ) -> Result<(), MeshError> {
        if toks.len() != 4 {
            return Err(self.perr(
                ln,
                format!(
                    "a node line needs 'id, x, y, z', found {} values",
                    toks.len()
                ),
            ));
        }
        let id = parse_id(self.file, &toks[0], ln, "a node id")?;
        let x = parse_vector(self.file, &toks[1..], ln, "a coordinate")?;
        if let Some(value) = super::absurd_coordinate(&x) {
            return Err(MeshError::AbsurdCoordinate {
                at: format!("{}:{ln}", self.file),
                node: id,
                value,
            });
        }
        if let Some(&(_, first_line)) = self.node_index.get(&id) {
            return Err(MeshError::DuplicateNodeId {
                file: self.file.to_string(),
                line: ln,
                first_line,
                id,
            });
        }
        self.node_index.insert(id, (self.nodes.len(), ln));
        self.nodes.push(x);
        self.node_ids.push(id);
        if let Some(name) = nset {
            self.nset_slot(name).push((id, ln));
        }
        Ok(())
    }

    /// An element record `id, n1, ..., n8`, added to the muscle set at index
    /// `elset` of `elsets` if given.
    fn read_element(
        &mut self,
        elset: Option<(MuscleName, usize)>,
        toks: &[String],
        ln: usize,
    ) -> Result<(), MeshError> {
        if toks.len() != 9 {
            return Err(self.perr(
                ln,
                format!(
                    "a C3D8 element needs 'id, n1, ..., n8', found {} values",
                    toks.len()
                ),
            ));
        }
        let id = parse_id(self.file, &toks[0], ln, "an element id")?;
        let mut conn = [0u64; 8];
        for (a, t) in toks[1..].iter().enumerate() {
            conn[a] = parse_id(self.file, t, ln, "a node id")?;
        }
        if let Some(&(_, first_line)) = self.elem_index.get(&id) {
            return Err(MeshError::DuplicateElementId {
                file: self.file.to_string(),
                line: ln,
                first_line,
                id,
            });
        }
        self.elem_index.insert(id, (self.elements.len(), ln));
        self.elements.push(PendingElement {
            id,
            nodes: conn,
            line: ln,
        });
        if let Some((_, slot)) = elset {
            self.elsets[slot].1.push((id, ln));
        }
        Ok(())
    }

    /// A fibre record `element_id, ax, ay, az` of `muscle`.
    fn read_fibre(
        &mut self,
        muscle: MuscleName,
        toks: &[String],
        ln: usize,
    ) -> Result<(), MeshError> {
        if toks.len() != 4 {
            return Err(self.perr(
                ln,
                format!(
                    "a fibre line needs 'element_id, ax, ay, az', found {} values",
                    toks.len()
                ),
            ));
        }
        let id = parse_id(self.file, &toks[0], ln, "an element id")?;
        let a = parse_vector(self.file, &toks[1..], ln, "a fibre component")?;
        if let Some((_, v)) = self.fibres.iter_mut().find(|(m, _)| *m == muscle) {
            v.push((id, a, ln));
        }
        Ok(())
    }

    /// Resolves ids into indices, checks the sets and fibres, and validates
    /// the mesh.
    fn into_mesh(self) -> Result<Mesh, MeshError> {
        let elements = self.element_connectivity()?;
        let node_sets = self.node_sets()?;
        let muscles = self
            .elsets
            .iter()
            .map(|(name, list)| self.muscle_set(*name, list))
            .collect::<Result<Vec<_>, _>>()?;
        self.check_fibres_have_sets()?;
        let mut mesh = Mesh {
            source: self.file.to_string(),
            nodes: self.nodes,
            node_ids: self.node_ids,
            elements,
            element_ids: self.elements.iter().map(|e| e.id).collect(),
            node_sets,
            muscles,
        };
        mesh.validate()?;
        Ok(mesh)
    }

    /// Element connectivity as node indices.
    fn element_connectivity(&self) -> Result<Vec<[u32; 8]>, MeshError> {
        let mut conn_idx: Vec<[u32; 8]> = Vec::with_capacity(self.elements.len());
        for e in &self.elements {
            let mut c = [0u32; 8];
            for (slot, &node) in c.iter_mut().zip(&e.nodes) {
                match self.node_index.get(&node) {
                    Some(&(i, _)) => *slot = i as u32,
                    None => {
                        return Err(MeshError::MissingNode {
                            file: self.file.to_string(),
                            line: e.line,
                            element: e.id,
                            node,
                        })
                    }
                }
            }
            if let Some((first, second)) = super::repeated_corner(&c) {
                return Err(MeshError::RepeatedNode {
                    at: format!("{}:{}", self.file, e.line),
                    element: e.id,
                    node: e.nodes[first],
                    first,
                    second,
                });
            }
            conn_idx.push(c);
        }
        Ok(conn_idx)
    }

    /// Node sets as node indices, without repeats.
    fn node_sets(&self) -> Result<BTreeMap<String, Vec<u32>>, MeshError> {
        let mut node_sets = BTreeMap::new();
        for (name, list) in &self.nsets {
            let mut seen = HashSet::new();
            let mut idx = Vec::with_capacity(list.len());
            for &(id, ln) in list {
                match self.node_index.get(&id) {
                    Some(&(i, _)) => {
                        if seen.insert(i) {
                            idx.push(i as u32);
                        }
                    }
                    None => {
                        return Err(self.perr(
                            ln,
                            format!("node set '{name}' refers to node {id}, which is not defined"),
                        ))
                    }
                }
            }
            node_sets.insert(name.clone(), idx);
        }
        Ok(node_sets)
    }

    /// The muscle set `name` from its element list, with one fibre for each
    /// of its elements.
    fn muscle_set(&self, name: MuscleName, list: &IdLines) -> Result<MuscleSet, MeshError> {
        let mut seen = HashSet::new();
        let mut elems = Vec::with_capacity(list.len());
        for &(id, ln) in list {
            match self.elem_index.get(&id) {
                Some(&(i, _)) => {
                    if seen.insert(i) {
                        elems.push((i as u32, id));
                    }
                }
                None => {
                    return Err(MeshError::MissingElement {
                        file: self.file.to_string(),
                        line: ln,
                        element: id,
                    })
                }
            }
        }
        let by_elem = self.fibres_by_element(name, &elems)?;
        let mut dirs = Vec::with_capacity(elems.len());
        for &(_, id) in &elems {
            match by_elem.get(&id) {
                Some(&(a, _)) => dirs.push(a),
                None => {
                    return Err(MeshError::BadMuscleSet {
                        file: self.file.to_string(),
                        muscle: name.to_string(),
                        message: format!(
                            "element {id} has no fibre direction (expected a line \
                             '{id}, ax, ay, az' under *DISTRIBUTION, NAME={name}_FIBRE)"
                        ),
                    })
                }
            }
        }
        Ok(MuscleSet {
            name,
            elements: elems.into_iter().map(|(i, _)| i).collect(),
            fibres: dirs,
        })
    }

    /// The fibres given for muscle `name`, by element id (direction, line):
    /// each for a defined element of the set `elems` (index, id), at most
    /// one per element.
    fn fibres_by_element(
        &self,
        name: MuscleName,
        elems: &[(u32, u64)],
    ) -> Result<HashMap<u64, ([f64; 3], usize)>, MeshError> {
        let member_ids: HashSet<u64> = elems.iter().map(|&(_, id)| id).collect();
        let given: &[FibreLine] = self
            .fibres
            .iter()
            .find(|(m, _)| *m == name)
            .map(|(_, v)| v.as_slice())
            .unwrap_or(&[]);
        let mut by_elem: HashMap<u64, ([f64; 3], usize)> = HashMap::new();
        for &(id, a, ln) in given {
            if !self.elem_index.contains_key(&id) {
                return Err(MeshError::MissingElement {
                    file: self.file.to_string(),
                    line: ln,
                    element: id,
                });
            }
            if !member_ids.contains(&id) {
                return Err(self.perr(
                    ln,
                    format!("fibre of {name} for element {id}, which is not in the set {name}"),
                ));
            }
            if let Some((_, first)) = by_elem.insert(id, (a, ln)) {
                return Err(self.perr(
                    ln,
                    format!("second fibre of {name} for element {id} (first on line {first})"),
                ));
            }
        }
        Ok(by_elem)
    }

    /// Refuses fibres of a muscle that has no element set.
    fn check_fibres_have_sets(&self) -> Result<(), MeshError> {
        for (name, list) in &self.fibres {
            if !self.elsets.iter().any(|(m, _)| m == name) {
                let ln = list.first().map(|f| f.2).unwrap_or(0);
                return Err(self.perr(
                    ln,
                    format!("fibres given for {name}, which has no *ELSET, ELSET={name}"),
                ));
            }
        }
        Ok(())
    }
}

/// Parses the text of an Abaqus `.inp` file; `file` names it in messages.
pub fn parse_inp(text: &str, file: &str) -> Result<Mesh, MeshError> {
    let mut contents = InpContents::new(file);
    let mut block = Block::Skip;
    let mut pending = PendingRecord::default();
    for (k, raw) in text.lines().enumerate() {
        let line_no = k + 1;
        let line = raw.trim_end_matches('\r').trim();
        if line.starts_with("**") || line.is_empty() {
            continue;
        }
        if let Some(kw) = line.strip_prefix('*') {
            if pending.is_open() {
                return Err(parse_error(
                    file,
                    pending.first_line,
                    "data line ends with a comma but no continuation follows".into(),
                ));
            }
            block = contents.open_block(&KeywordLine::parse(kw), line_no)?;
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
        if let Some((toks, ln)) = pending.add_line(line, line_no, block.record_len()) {
            contents.read_record(&block, &toks, ln)?;
        }
    }
    if pending.is_open() {
        return Err(parse_error(
            file,
            pending.first_line,
            "the file ends inside a data record (a line ends with a comma)".into(),
        ));
    }
    contents.into_mesh()
}

/// Reads a list of ids, or with `generate` a `first, last[, step]` range
/// (`file` names the file in messages).
fn id_list(
    toks: &[String],
    generate: bool,
    line: usize,
    what: &str,
    file: &str,
) -> Result<Vec<u64>, MeshError> {
    let perr = |line: usize, message: String| parse_error(file, line, message);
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
