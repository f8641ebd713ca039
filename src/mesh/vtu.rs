//! VTK XML unstructured grids (`.vtu`) and collections (`.pvd`), as ParaView
//! and Python's meshio open them.
//!
//! # The glossa mesh schema ([`write_mesh`], [`read_mesh`])
//!
//! One `<Piece>` of VTK_HEXAHEDRON (type 12) cells in VTK node order, ASCII,
//! `Float64` points in metres, and:
//!
//! - PointData `node_id` (`Int64`): the node ids of [`Mesh::node_ids`];
//! - PointData `set_<name>` (`UInt8`, 0 or 1): membership of each node set;
//! - CellData `element_id` (`Int64`): the element ids;
//! - CellData `muscle_<NAME>` (`UInt8`, 0 or 1) for each muscle set, NAME as
//!   [`MuscleName`] displays it (`muscle_GGP`, `muscle_STY_L`);
//! - CellData `fibre_<NAME>` (`Float64`, 3 components): the unit reference
//!   fibre direction of that muscle in each member element, zero elsewhere.
//!
//! Reading back gives node and muscle sets in ascending index order (a set's
//! order is not stored). Without `node_id` / `element_id` the ids are
//! numbered from 1. Other arrays are ignored.
//!
//! # Result frames ([`write_frame`], [`read_frame`], [`write_pvd`], [`read_pvd`])
//!
//! A frame is the same grid with the deformed positions as its points,
//! `node_id`, `element_id`, the `set_*` and `muscle_*` arrays (so that a frame
//! can be rendered with its muscles) and the caller's fields as `Float32`.
//! Frames are written as inline base64 binary (`format="binary"`, uncompressed,
//! `header_type="UInt64"`, little endian; the header and the data are encoded
//! separately as VTK does). [`read_frame`] reads any single-piece hexahedral
//! `.vtu` with ASCII or inline base64 arrays of any VTK scalar type, with a
//! UInt32 or UInt64 header; compressed and appended data are refused with a
//! message that says so.
//!
//! All writers write a temporary sibling file and rename it over the target,
//! so an interrupted write never leaves a broken file.

use super::{Mesh, MeshError, MuscleSet};
use crate::muscle_names::MuscleName;
use quick_xml::events::{BytesStart, Event};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::{self, Write as _};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Formats an f64 so that it reads back to the same value (Rust's shortest
/// round-trip representation; exponent form for very small or large values).
pub(crate) fn fmt_f64(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || (1e-5..1e15).contains(&a) || !v.is_finite() {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Writes `data` to a temporary sibling of `path`, syncs it and renames it
/// over `path`. The temporary file is removed on failure.
pub(crate) fn write_atomic(path: &Path, data: &[u8]) -> io::Result<()> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path.file_name().ok_or_else(|| {
        io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("{}: not a file path", path.display()),
        )
    })?;
    let tmp = path.with_file_name(format!(
        ".{}.{}-{}.tmp",
        name.to_string_lossy(),
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(data)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c if (c as u32) < 0x20 => {
                let _ = write!(out, "&#{};", c as u32);
            }
            c => out.push(c),
        }
    }
    out
}

const B64: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

fn base64_encode(out: &mut String, data: &[u8]) {
    for chunk in data.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        out.push(B64[(n >> 18) as usize & 63] as char);
        out.push(B64[(n >> 12) as usize & 63] as char);
        out.push(if chunk.len() > 1 {
            B64[(n >> 6) as usize & 63] as char
        } else {
            '='
        });
        out.push(if chunk.len() > 2 {
            B64[n as usize & 63] as char
        } else {
            '='
        });
    }
}

/// Decodes base64 quartet by quartet, so that several padded streams written
/// one after the other (VTK's separately encoded header and data) decode as
/// their concatenation. Whitespace is ignored.
fn base64_decode(text: &str) -> Result<Vec<u8>, String> {
    let mut out = Vec::with_capacity(text.len() / 4 * 3);
    let mut quad = [0u8; 4];
    let mut k = 0;
    for c in text.bytes() {
        if c.is_ascii_whitespace() {
            continue;
        }
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            b'=' => 64,
            _ => return Err(format!("invalid base64 character '{}'", c as char)),
        };
        quad[k] = v;
        k += 1;
        if k == 4 {
            k = 0;
            if quad[0] == 64 || quad[1] == 64 || (quad[2] == 64 && quad[3] != 64) {
                return Err("misplaced base64 padding".into());
            }
            let n = (u32::from(quad[0]) << 18)
                | (u32::from(quad[1]) << 12)
                | (u32::from(quad[2] & 63) << 6)
                | u32::from(quad[3] & 63);
            out.push((n >> 16) as u8);
            if quad[2] != 64 {
                out.push((n >> 8) as u8);
            }
            if quad[3] != 64 {
                out.push(n as u8);
            }
        }
    }
    if k != 0 {
        return Err("base64 data length is not a multiple of 4".into());
    }
    Ok(out)
}

fn io_err(file: &Path, source: io::Error) -> MeshError {
    MeshError::Io {
        file: file.display().to_string(),
        source,
    }
}

fn ascii_array<T: std::fmt::Display>(
    s: &mut String,
    ty: &str,
    name: Option<&str>,
    comps: usize,
    values: impl Iterator<Item = T>,
    per_line: usize,
) {
    let _ = write!(s, "        <DataArray type=\"{ty}\"");
    if let Some(n) = name {
        let _ = write!(s, " Name=\"{}\"", xml_escape(n));
    }
    if comps != 1 {
        let _ = write!(s, " NumberOfComponents=\"{comps}\"");
    }
    s.push_str(" format=\"ascii\">\n");
    let mut k = 0;
    for v in values {
        if k % per_line == 0 {
            s.push_str("          ");
        } else {
            s.push(' ');
        }
        let _ = write!(s, "{v}");
        k += 1;
        if k % per_line == 0 {
            s.push('\n');
        }
    }
    if k % per_line != 0 {
        s.push('\n');
    }
    s.push_str("        </DataArray>\n");
}

struct F(f64);
impl std::fmt::Display for F {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&fmt_f64(self.0))
    }
}

fn header(s: &mut String, mesh: &Mesh, binary: bool) {
    s.push_str("<?xml version=\"1.0\"?>\n");
    let _ = writeln!(
        s,
        "<!-- glossa mesh, source: {} -->",
        xml_escape(&mesh.source).replace("--", "- -")
    );
    let _ = writeln!(
        s,
        "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\"{}>",
        if binary {
            " header_type=\"UInt64\""
        } else {
            ""
        }
    );
    s.push_str("  <UnstructuredGrid>\n");
    let _ = writeln!(
        s,
        "    <Piece NumberOfPoints=\"{}\" NumberOfCells=\"{}\">",
        mesh.nodes.len(),
        mesh.elements.len()
    );
}

fn footer(s: &mut String) {
    s.push_str("    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n");
}

fn node_set_flags(mesh: &Mesh, nodes: &[u32]) -> Vec<u8> {
    let mut flags = vec![0u8; mesh.nodes.len()];
    for &n in nodes {
        if let Some(f) = flags.get_mut(n as usize) {
            *f = 1;
        }
    }
    flags
}

fn muscle_flags(mesh: &Mesh, m: &MuscleSet) -> (Vec<u8>, Vec<f64>) {
    let mut flags = vec![0u8; mesh.elements.len()];
    let mut fib = vec![0.0; 3 * mesh.elements.len()];
    for (k, &e) in m.elements.iter().enumerate() {
        let e = e as usize;
        if e < flags.len() {
            flags[e] = 1;
            if let Some(a) = m.fibres.get(k) {
                fib[3 * e..3 * e + 3].copy_from_slice(a);
            }
        }
    }
    (flags, fib)
}

/// Writes a mesh in the glossa schema (ASCII `.vtu`), atomically.
pub fn write_mesh(mesh: &Mesh, path: &Path) -> Result<(), MeshError> {
    let mut s = String::new();
    header(&mut s, mesh, false);
    s.push_str("      <PointData>\n");
    ascii_array(
        &mut s,
        "Int64",
        Some("node_id"),
        1,
        mesh.node_ids.iter(),
        16,
    );
    for (name, nodes) in &mesh.node_sets {
        let flags = node_set_flags(mesh, nodes);
        ascii_array(
            &mut s,
            "UInt8",
            Some(&format!("set_{name}")),
            1,
            flags.iter(),
            32,
        );
    }
    s.push_str("      </PointData>\n      <CellData>\n");
    ascii_array(
        &mut s,
        "Int64",
        Some("element_id"),
        1,
        mesh.element_ids.iter(),
        16,
    );
    for m in &mesh.muscles {
        let (flags, fib) = muscle_flags(mesh, m);
        ascii_array(
            &mut s,
            "UInt8",
            Some(&format!("muscle_{}", m.name)),
            1,
            flags.iter(),
            32,
        );
        ascii_array(
            &mut s,
            "Float64",
            Some(&format!("fibre_{}", m.name)),
            3,
            fib.iter().map(|&v| F(v)),
            3,
        );
    }
    s.push_str("      </CellData>\n      <Points>\n");
    ascii_array(
        &mut s,
        "Float64",
        None,
        3,
        mesh.nodes.iter().flatten().map(|&v| F(v)),
        3,
    );
    s.push_str("      </Points>\n      <Cells>\n");
    ascii_array(
        &mut s,
        "Int64",
        Some("connectivity"),
        1,
        mesh.elements.iter().flatten(),
        8,
    );
    ascii_array(
        &mut s,
        "Int64",
        Some("offsets"),
        1,
        (1..=mesh.elements.len()).map(|i| 8 * i),
        16,
    );
    ascii_array(
        &mut s,
        "UInt8",
        Some("types"),
        1,
        mesh.elements.iter().map(|_| 12u8),
        32,
    );
    s.push_str("      </Cells>\n");
    footer(&mut s);
    write_atomic(path, s.as_bytes()).map_err(|e| io_err(path, e))
}

/// A named result field: `values` is flat, `count * components` long (count =
/// nodes for point fields, elements for cell fields).
#[derive(Clone, Copy, Debug)]
pub struct Field<'a> {
    pub name: &'a str,
    pub components: usize,
    pub values: &'a [f64],
}

fn binary_array(s: &mut String, ty: &str, name: Option<&str>, comps: usize, bytes: &[u8]) {
    let _ = write!(s, "        <DataArray type=\"{ty}\"");
    if let Some(n) = name {
        let _ = write!(s, " Name=\"{}\"", xml_escape(n));
    }
    if comps != 1 {
        let _ = write!(s, " NumberOfComponents=\"{comps}\"");
    }
    s.push_str(" format=\"binary\">\n          ");
    base64_encode(s, &(bytes.len() as u64).to_le_bytes());
    base64_encode(s, bytes);
    s.push_str("\n        </DataArray>\n");
}

fn le_bytes<T: Copy, const N: usize>(
    v: impl Iterator<Item = T>,
    f: impl Fn(T) -> [u8; N],
) -> Vec<u8> {
    let mut out = Vec::new();
    for x in v {
        out.extend_from_slice(&f(x));
    }
    out
}

fn invalid(msg: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, msg)
}

fn check_fields(
    path: &Path,
    fields: &[Field],
    count: usize,
    kind: &str,
    reserved: &[&str],
) -> io::Result<()> {
    let mut names = std::collections::HashSet::new();
    for f in fields {
        if f.name.is_empty() || f.name.chars().any(|c| c.is_control()) {
            return Err(invalid(format!(
                "{}: {kind} field name {:?} is empty or has control characters",
                path.display(),
                f.name
            )));
        }
        if reserved.contains(&f.name) || f.name.starts_with("set_") || f.name.starts_with("muscle_")
        {
            return Err(invalid(format!(
                "{}: {kind} field name '{}' is reserved for the mesh schema",
                path.display(),
                f.name
            )));
        }
        if !names.insert(f.name) {
            return Err(invalid(format!(
                "{}: {kind} field '{}' is given twice",
                path.display(),
                f.name
            )));
        }
        if f.components == 0 || f.values.len() != count * f.components {
            return Err(invalid(format!(
                "{}: {kind} field '{}' has {} values, expected {} x {} components",
                path.display(),
                f.name,
                f.values.len(),
                count,
                f.components
            )));
        }
    }
    Ok(())
}

/// Writes one result frame: the mesh at `positions` (one per node) with
/// point and cell fields (as Float32) and the mesh's id, node set and muscle
/// membership arrays, as inline base64 binary `.vtu`, atomically.
pub fn write_frame(
    path: &Path,
    mesh: &Mesh,
    positions: &[[f64; 3]],
    point_fields: &[Field],
    cell_fields: &[Field],
) -> io::Result<()> {
    check_frame(path, mesh, positions, point_fields, cell_fields)?;

    let mut s = String::new();
    header(&mut s, mesh, true);
    s.push_str("      <PointData>\n");
    binary_point_data(&mut s, mesh, point_fields);
    s.push_str("      </PointData>\n      <CellData>\n");
    binary_cell_data(&mut s, mesh, cell_fields);
    s.push_str("      </CellData>\n      <Points>\n");
    binary_array(
        &mut s,
        "Float64",
        None,
        3,
        &le_bytes(positions.iter().flatten(), |&v| v.to_le_bytes()),
    );
    s.push_str("      </Points>\n      <Cells>\n");
    binary_cells(&mut s, mesh);
    s.push_str("      </Cells>\n");
    footer(&mut s);
    write_atomic(path, s.as_bytes())
}

/// Checks a frame before it is written: one position per node, a valid
/// mesh and well-formed point and cell fields.
fn check_frame(
    path: &Path,
    mesh: &Mesh,
    positions: &[[f64; 3]],
    point_fields: &[Field],
    cell_fields: &[Field],
) -> io::Result<()> {
    if positions.len() != mesh.nodes.len() {
        return Err(invalid(format!(
            "{}: {} positions for a mesh of {} nodes",
            path.display(),
            positions.len(),
            mesh.nodes.len()
        )));
    }
    if mesh.node_ids.len() != mesh.nodes.len()
        || mesh.element_ids.len() != mesh.elements.len()
        || mesh
            .elements
            .iter()
            .flatten()
            .any(|&n| n as usize >= mesh.nodes.len())
    {
        return Err(invalid(format!(
            "{}: the mesh is not valid (run Mesh::validate)",
            path.display()
        )));
    }
    check_fields(path, point_fields, mesh.nodes.len(), "point", &["node_id"])?;
    check_fields(
        path,
        cell_fields,
        mesh.elements.len(),
        "cell",
        &["element_id"],
    )
}

/// A frame's point data arrays: node ids, node set flags and the point
/// fields (Float32).
fn binary_point_data(s: &mut String, mesh: &Mesh, point_fields: &[Field]) {
    binary_array(
        s,
        "Int64",
        Some("node_id"),
        1,
        &le_bytes(mesh.node_ids.iter(), |&v| (v as i64).to_le_bytes()),
    );
    for (name, nodes) in &mesh.node_sets {
        binary_array(
            s,
            "UInt8",
            Some(&format!("set_{name}")),
            1,
            &node_set_flags(mesh, nodes),
        );
    }
    for f in point_fields {
        binary_array(
            s,
            "Float32",
            Some(f.name),
            f.components,
            &le_bytes(f.values.iter(), |&v| (v as f32).to_le_bytes()),
        );
    }
}

/// A frame's cell data arrays: element ids, muscle membership flags and
/// the cell fields (Float32).
fn binary_cell_data(s: &mut String, mesh: &Mesh, cell_fields: &[Field]) {
    binary_array(
        s,
        "Int64",
        Some("element_id"),
        1,
        &le_bytes(mesh.element_ids.iter(), |&v| (v as i64).to_le_bytes()),
    );
    for m in &mesh.muscles {
        let (flags, _) = muscle_flags(mesh, m);
        binary_array(s, "UInt8", Some(&format!("muscle_{}", m.name)), 1, &flags);
    }
    for f in cell_fields {
        binary_array(
            s,
            "Float32",
            Some(f.name),
            f.components,
            &le_bytes(f.values.iter(), |&v| (v as f32).to_le_bytes()),
        );
    }
}

/// A frame's cell arrays: connectivity, offsets and types (12, the
/// hexahedron).
fn binary_cells(s: &mut String, mesh: &Mesh) {
    binary_array(
        s,
        "Int64",
        Some("connectivity"),
        1,
        &le_bytes(mesh.elements.iter().flatten(), |&v| {
            i64::from(v).to_le_bytes()
        }),
    );
    binary_array(
        s,
        "Int64",
        Some("offsets"),
        1,
        &le_bytes(1..=mesh.elements.len(), |i| (8 * i as i64).to_le_bytes()),
    );
    binary_array(
        s,
        "UInt8",
        Some("types"),
        1,
        &vec![12u8; mesh.elements.len()],
    );
}

/// Writes a ParaView collection: `(time in s, file name relative to the
/// .pvd)` for each frame, atomically.
pub fn write_pvd(path: &Path, entries: &[(f64, String)]) -> io::Result<()> {
    let mut s = String::new();
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str("<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n");
    s.push_str("  <Collection>\n");
    for (t, file) in entries {
        if !t.is_finite() {
            return Err(invalid(format!(
                "{}: time {t} of '{file}' is not finite",
                path.display()
            )));
        }
        let _ = writeln!(
            s,
            "    <DataSet timestep=\"{}\" group=\"\" part=\"0\" file=\"{}\"/>",
            fmt_f64(*t),
            xml_escape(file)
        );
    }
    s.push_str("  </Collection>\n</VTKFile>\n");
    write_atomic(path, s.as_bytes())
}

/// A hexahedral grid read back from a `.vtu` file. Field values are flat,
/// `count * components` long; the `usize` is the number of components.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Frame {
    pub points: Vec<[f64; 3]>,
    pub cells: Vec<[u32; 8]>,
    pub point_data: BTreeMap<String, (usize, Vec<f64>)>,
    pub cell_data: BTreeMap<String, (usize, Vec<f64>)>,
}

impl Frame {
    /// Each point or cell field holding NaN or infinite values: its name,
    /// how many, and the first point or cell (0-based), for a warning (a
    /// frame of a run that diverged draws as if it were whole).
    pub fn non_finite_fields(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (kind, fields) in [("point", &self.point_data), ("cell", &self.cell_data)] {
            for (name, (comps, values)) in fields {
                let bad: Vec<usize> = (0..values.len())
                    .filter(|&i| !values[i].is_finite())
                    .collect();
                if let Some(&first) = bad.first() {
                    out.push(format!(
                        "{kind} field {name}: {} non-finite value(s), the first at {kind} {}",
                        bad.len(),
                        first / (*comps).max(1)
                    ));
                }
            }
        }
        out
    }
}

// ---------------------------------------------------------------------------
// Reading.

#[derive(Clone, Copy, Debug, PartialEq)]
enum Dt {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F32,
    F64,
}

impl Dt {
    fn parse(s: &str) -> Option<Dt> {
        Some(match s {
            "Int8" | "Char" => Dt::I8,
            "UInt8" | "UChar" => Dt::U8,
            "Int16" | "Short" => Dt::I16,
            "UInt16" | "UShort" => Dt::U16,
            "Int32" | "Int" => Dt::I32,
            "UInt32" | "UInt" => Dt::U32,
            "Int64" | "Long" => Dt::I64,
            "UInt64" | "ULong" => Dt::U64,
            "Float32" | "Float" => Dt::F32,
            "Float64" | "Double" => Dt::F64,
            _ => return None,
        })
    }
    fn size(self) -> usize {
        match self {
            Dt::I8 | Dt::U8 => 1,
            Dt::I16 | Dt::U16 => 2,
            Dt::I32 | Dt::U32 | Dt::F32 => 4,
            Dt::I64 | Dt::U64 | Dt::F64 => 8,
        }
    }
    fn is_float(self) -> bool {
        matches!(self, Dt::F32 | Dt::F64)
    }
}

/// Values of one array: integers kept exact, floats as f64.
#[derive(Clone, Debug)]
enum Values {
    Int(Vec<i64>),
    Float(Vec<f64>),
}

impl Values {
    fn len(&self) -> usize {
        match self {
            Values::Int(v) => v.len(),
            Values::Float(v) => v.len(),
        }
    }
    fn to_f64(&self) -> Vec<f64> {
        match self {
            Values::Int(v) => v.iter().map(|&x| x as f64).collect(),
            Values::Float(v) => v.clone(),
        }
    }
}

#[derive(Clone, Debug)]
struct RawArray {
    name: String,
    components: usize,
    values: Values,
    line: usize,
}

#[derive(Default)]
struct Grid {
    points: Vec<[f64; 3]>,
    cells: Vec<[u32; 8]>,
    point_arrays: Vec<RawArray>,
    cell_arrays: Vec<RawArray>,
}

struct Lines {
    starts: Vec<usize>,
}

impl Lines {
    fn new(text: &str) -> Lines {
        let mut starts = vec![0];
        starts.extend(
            text.bytes()
                .enumerate()
                .filter(|(_, b)| *b == b'\n')
                .map(|(i, _)| i + 1),
        );
        Lines { starts }
    }
    fn line(&self, pos: usize) -> usize {
        match self.starts.binary_search(&pos) {
            Ok(i) => i + 1,
            Err(i) => i,
        }
    }
}

fn read_text(path: &Path) -> Result<String, MeshError> {
    let bytes = std::fs::read(path).map_err(|e| io_err(path, e))?;
    String::from_utf8(bytes).map_err(|e| MeshError::Parse {
        file: path.display().to_string(),
        line: 1,
        message: format!("not UTF-8 text: {e}"),
    })
}

fn attrs(e: &BytesStart, file: &str, line: usize) -> Result<Vec<(String, String)>, MeshError> {
    let mut out = Vec::new();
    for a in e.attributes() {
        let a = a.map_err(|err| MeshError::Parse {
            file: file.to_string(),
            line,
            message: format!("bad XML attribute: {err}"),
        })?;
        let key = String::from_utf8_lossy(a.key.as_ref()).into_owned();
        let value = a
            .unescape_value()
            .map_err(|err| MeshError::Parse {
                file: file.to_string(),
                line,
                message: format!("bad XML attribute value: {err}"),
            })?
            .into_owned();
        out.push((key, value));
    }
    Ok(out)
}

fn get<'a>(a: &'a [(String, String)], key: &str) -> Option<&'a str> {
    a.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
}

struct PendingArray {
    parent: String,
    attrs: Vec<(String, String)>,
    line: usize,
    text: String,
}

fn decode_array(p: &PendingArray, header64: bool, file: &str) -> Result<RawArray, MeshError> {
    let perr = |message: String| MeshError::Parse {
        file: file.to_string(),
        line: p.line,
        message,
    };
    let name = get(&p.attrs, "Name").unwrap_or("").to_string();
    let label = if name.is_empty() {
        format!("the {} array", p.parent)
    } else {
        format!("array '{name}'")
    };
    let ty = get(&p.attrs, "type").ok_or_else(|| perr(format!("{label} has no type")))?;
    let dt = Dt::parse(ty).ok_or_else(|| perr(format!("{label} has unknown type '{ty}'")))?;
    let components = match get(&p.attrs, "NumberOfComponents") {
        None => 1,
        Some(c) => c
            .trim()
            .parse::<usize>()
            .ok()
            .filter(|&c| c > 0)
            .ok_or_else(|| perr(format!("{label}: bad NumberOfComponents '{c}'")))?,
    };
    let format = get(&p.attrs, "format").unwrap_or("ascii");
    let values = match format {
        "ascii" => ascii_values(p, dt, ty, &label, file)?,
        "binary" => binary_values(p, header64, dt, ty, &label, file)?,
        "appended" => {
            return Err(perr(format!(
                "{label} uses appended data, which glossa does not read (write inline ascii \
                 or binary)"
            )))
        }
        other => return Err(perr(format!("{label} has unknown format '{other}'"))),
    };
    if values.len() % components != 0 {
        return Err(perr(format!(
            "{label}: {} values is not a multiple of {components} components",
            values.len()
        )));
    }
    Ok(RawArray {
        name,
        components,
        values,
        line: p.line,
    })
}

/// The values of an ascii array `p` of type `dt` (named `ty` in the file),
/// whitespace-separated; `label` names the array in messages.
fn ascii_values(
    p: &PendingArray,
    dt: Dt,
    ty: &str,
    label: &str,
    file: &str,
) -> Result<Values, MeshError> {
    let perr = |message: String| parse_err(file, p.line, message);
    if dt.is_float() {
        let mut v = Vec::new();
        for t in p.text.split_ascii_whitespace() {
            v.push(
                t.parse::<f64>()
                    .map_err(|_| perr(format!("{label}: cannot read '{t}' as a number")))?,
            );
        }
        Ok(Values::Float(v))
    } else {
        let mut v = Vec::new();
        for t in p.text.split_ascii_whitespace() {
            v.push(t.parse::<i64>().map_err(|_| {
                perr(format!(
                    "{label}: cannot read '{t}' as an integer of type {ty}"
                ))
            })?);
        }
        Ok(Values::Int(v))
    }
}

/// The values of a binary array `p` of type `dt` (named `ty` in the
/// file): base64 of a byte count (64-bit with `header64`, else 32-bit)
/// and that many little-endian bytes of whole values.
fn binary_values(
    p: &PendingArray,
    header64: bool,
    dt: Dt,
    ty: &str,
    label: &str,
    file: &str,
) -> Result<Values, MeshError> {
    let perr = |message: String| parse_err(file, p.line, message);
    let bytes = base64_decode(&p.text).map_err(|m| perr(format!("{label}: {m}")))?;
    let h = if header64 { 8 } else { 4 };
    if bytes.len() < h {
        return Err(perr(format!(
            "{label}: binary data shorter than its header"
        )));
    }
    let n = if header64 {
        let mut b = [0u8; 8];
        b.copy_from_slice(&bytes[..8]);
        u64::from_le_bytes(b)
    } else {
        let mut b = [0u8; 4];
        b.copy_from_slice(&bytes[..4]);
        u64::from(u32::from_le_bytes(b))
    };
    let data = &bytes[h..];
    let n = usize::try_from(n).unwrap_or(usize::MAX);
    if n > data.len() {
        return Err(perr(format!(
            "{label}: header says {n} bytes but {} follow",
            data.len()
        )));
    }
    if n % dt.size() != 0 {
        return Err(perr(format!(
            "{label}: {n} bytes is not a whole number of {ty} values"
        )));
    }
    le_values(&data[..n], dt, label, file, p.line)
}

/// The little-endian values of type `dt` in `data` (a whole number of
/// them): integers exact, a UInt64 above the largest Int64 refused.
fn le_values(
    data: &[u8],
    dt: Dt,
    label: &str,
    file: &str,
    line: usize,
) -> Result<Values, MeshError> {
    let perr = |message: String| parse_err(file, line, message);
    let sz = dt.size();
    let mut ints = Vec::new();
    let mut floats = Vec::new();
    for c in data.chunks_exact(sz) {
        let mut b = [0u8; 8];
        b[..sz].copy_from_slice(c);
        match dt {
            Dt::I8 => ints.push(i64::from(c[0] as i8)),
            Dt::U8 => ints.push(i64::from(c[0])),
            Dt::I16 => ints.push(i64::from(i16::from_le_bytes([b[0], b[1]]))),
            Dt::U16 => ints.push(i64::from(u16::from_le_bytes([b[0], b[1]]))),
            Dt::I32 => ints.push(i64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]]))),
            Dt::U32 => ints.push(i64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))),
            Dt::I64 => ints.push(i64::from_le_bytes(b)),
            Dt::U64 => {
                let v = u64::from_le_bytes(b);
                ints.push(
                    i64::try_from(v)
                        .map_err(|_| perr(format!("{label}: value {v} is too large")))?,
                )
            }
            Dt::F32 => floats.push(f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]]))),
            Dt::F64 => floats.push(f64::from_le_bytes(b)),
        }
    }
    if dt.is_float() {
        Ok(Values::Float(floats))
    } else {
        Ok(Values::Int(ints))
    }
}

/// A VTU file's XML, read: its one Piece's counts and line, and each
/// data array under the element that holds it (`Points`, `Cells`,
/// `PointData`, `CellData`).
struct Document {
    n_points: usize,
    n_cells: usize,
    piece_line: usize,
    arrays: Vec<(String, RawArray)>,
}

/// The error at `line` of `file`.
fn parse_err(file: &str, line: usize, message: String) -> MeshError {
    MeshError::Parse {
        file: file.to_string(),
        line,
        message,
    }
}

/// The `VTKFile` element's attributes, checked: an uncompressed
/// little-endian UnstructuredGrid. Whether its binary blocks have 64-bit
/// headers.
fn vtkfile_header64(a: &[(String, String)], file: &str, line: usize) -> Result<bool, MeshError> {
    let perr = |line: usize, message: String| parse_err(file, line, message);
    let ty = get(a, "type").unwrap_or("");
    if ty != "UnstructuredGrid" {
        return Err(perr(
            line,
            format!("VTKFile type is '{ty}', expected UnstructuredGrid"),
        ));
    }
    if let Some(c) = get(a, "compressor") {
        if !c.is_empty() {
            return Err(perr(
                line,
                format!("compressed data ({c}) is not supported; write uncompressed"),
            ));
        }
    }
    if get(a, "byte_order").is_some_and(|b| b != "LittleEndian") {
        return Err(perr(line, "only LittleEndian data is supported".into()));
    }
    match get(a, "header_type").unwrap_or("UInt32") {
        "UInt32" => Ok(false),
        "UInt64" => Ok(true),
        other => Err(perr(line, format!("unknown header_type '{other}'"))),
    }
}

/// The `Piece` element's counts: (points, cells).
fn piece_counts(
    a: &[(String, String)],
    file: &str,
    line: usize,
) -> Result<(usize, usize), MeshError> {
    let perr = |line: usize, message: String| parse_err(file, line, message);
    let num = |k: &str| -> Result<usize, MeshError> {
        let v = get(a, k).ok_or_else(|| perr(line, format!("Piece has no {k}")))?;
        v.trim()
            .parse::<usize>()
            .map_err(|_| perr(line, format!("Piece {k}='{v}' is not a count")))
    };
    Ok((num("NumberOfPoints")?, num("NumberOfCells")?))
}

/// Reads the XML of a VTU file: the header, the one Piece, and each
/// inline DataArray decoded.
fn read_document(text: &str, file: &str) -> Result<Document, MeshError> {
    let lines = Lines::new(text);
    let perr = |line: usize, message: String| parse_err(file, line, message);
    let mut reader = quick_xml::Reader::from_str(text);
    // The open elements, with the line each opened on.
    let mut stack: Vec<(String, usize)> = Vec::new();
    let mut header64 = false;
    let mut seen_vtkfile = false;
    let mut pieces = 0usize;
    let mut piece_line = 1;
    let mut n_points: Option<usize> = None;
    let mut n_cells: Option<usize> = None;
    let mut pending: Option<PendingArray> = None;
    let mut arrays: Vec<(String, RawArray)> = Vec::new();

    loop {
        let pos = reader.buffer_position() as usize;
        let ev = reader
            .read_event()
            .map_err(|e| xml_error(&reader, &lines, text, file, e))?;
        let line = lines.line(pos.min(text.len()));
        let (start, empty) = match &ev {
            Event::Start(e) => (Some(e.clone()), false),
            Event::Empty(e) => (Some(e.clone()), true),
            _ => (None, false),
        };
        if let Some(e) = start {
            let name = String::from_utf8_lossy(e.local_name().as_ref()).into_owned();
            let a = attrs(&e, file, line)?;
            match name.as_str() {
                "VTKFile" => {
                    seen_vtkfile = true;
                    header64 = vtkfile_header64(&a, file, line)?;
                }
                "Piece" => {
                    pieces += 1;
                    piece_line = line;
                    if pieces > 1 {
                        return Err(perr(line, "more than one Piece: not supported".into()));
                    }
                    let (points, cells) = piece_counts(&a, file, line)?;
                    n_points = Some(points);
                    n_cells = Some(cells);
                }
                "AppendedData" => {
                    return Err(perr(
                        line,
                        "appended data is not supported; write inline ascii or binary".into(),
                    ))
                }
                "DataArray" => {
                    let parent = stack.last().map(|(n, _)| n.clone()).unwrap_or_default();
                    let p = PendingArray {
                        parent,
                        attrs: a,
                        line,
                        text: String::new(),
                    };
                    if empty {
                        let arr = decode_array(&p, header64, file)?;
                        arrays.push((p.parent.clone(), arr));
                    } else {
                        pending = Some(p);
                    }
                }
                _ => {}
            }
            if !empty {
                stack.push((name, line));
            }
            continue;
        }
        match ev {
            Event::Text(t) => {
                if let Some(p) = pending.as_mut() {
                    let s = t
                        .unescape()
                        .map_err(|e| perr(line, format!("bad XML text: {e}")))?;
                    p.text.push_str(&s);
                }
            }
            Event::CData(t) => {
                if let Some(p) = pending.as_mut() {
                    p.text.push_str(&String::from_utf8_lossy(&t));
                }
            }
            Event::End(e) => {
                stack.pop();
                if e.local_name().as_ref() == b"DataArray" {
                    if let Some(p) = pending.take() {
                        let arr = decode_array(&p, header64, file)?;
                        arrays.push((p.parent, arr));
                    }
                }
            }
            Event::Eof => {
                check_closed(&stack, &lines, text, file)?;
                break;
            }
            _ => {}
        }
    }
    if !seen_vtkfile {
        return Err(perr(1, "not a VTK XML file (no VTKFile element)".into()));
    }
    match (n_points, n_cells) {
        (Some(n_points), Some(n_cells)) => Ok(Document {
            n_points,
            n_cells,
            piece_line,
            arrays,
        }),
        _ => Err(perr(1, "no Piece element".into())),
    }
}

/// The `Cells` element's arrays, as found.
#[derive(Default)]
struct CellArrays {
    connectivity: Option<RawArray>,
    offsets: Option<RawArray>,
    types: Option<RawArray>,
}

/// Parses a single-piece hexahedral `.vtu`: its points, hexahedra and
/// data arrays.
fn parse_grid(text: &str, file: &str) -> Result<Grid, MeshError> {
    let doc = read_document(text, file)?;
    let (mut grid, cells) = sort_arrays(doc.arrays, doc.n_points, doc.n_cells, file)?;
    if grid.points.len() != doc.n_points {
        return Err(parse_err(
            file,
            doc.piece_line,
            format!("no Points array for the {} points", doc.n_points),
        ));
    }
    grid.cells = hexahedra(&cells, doc.n_points, doc.n_cells, doc.piece_line, file)?;
    Ok(grid)
}

/// Sorts a document's arrays: the points (3 components each), the point
/// and cell data (one tuple per point or cell, each name once), and the
/// cells' arrays by name.
fn sort_arrays(
    arrays: Vec<(String, RawArray)>,
    np: usize,
    nc: usize,
    file: &str,
) -> Result<(Grid, CellArrays), MeshError> {
    let perr = |line: usize, message: String| parse_err(file, line, message);
    let mut grid = Grid::default();
    let mut cells = CellArrays::default();
    for (parent, arr) in arrays {
        match parent.as_str() {
            "Points" => {
                if arr.components != 3 || arr.values.len() != 3 * np {
                    return Err(perr(
                        arr.line,
                        format!(
                            "Points has {} values in {} components, expected {} points x 3",
                            arr.values.len(),
                            arr.components,
                            np
                        ),
                    ));
                }
                let v = arr.values.to_f64();
                grid.points = v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
            }
            "Cells" => match arr.name.as_str() {
                "connectivity" => cells.connectivity = Some(arr),
                "offsets" => cells.offsets = Some(arr),
                "types" => cells.types = Some(arr),
                _ => {}
            },
            "PointData" | "CellData" => {
                let count = if parent == "PointData" { np } else { nc };
                if arr.values.len() != count * arr.components {
                    return Err(perr(
                        arr.line,
                        format!(
                            "{parent} array '{}' has {} values, expected {} x {} components",
                            arr.name,
                            arr.values.len(),
                            count,
                            arr.components
                        ),
                    ));
                }
                let list = if parent == "PointData" {
                    &mut grid.point_arrays
                } else {
                    &mut grid.cell_arrays
                };
                if list.iter().any(|a| a.name == arr.name) {
                    return Err(perr(
                        arr.line,
                        format!("{parent} array '{}' is defined twice", arr.name),
                    ));
                }
                list.push(arr);
            }
            _ => {}
        }
    }
    Ok((grid, cells))
}

/// The `nc` cells of the `Cells` arrays, each a hexahedron (VTK type 12)
/// of 8 of the `np` points.
fn hexahedra(
    cells: &CellArrays,
    np: usize,
    nc: usize,
    piece_line: usize,
    file: &str,
) -> Result<Vec<[u32; 8]>, MeshError> {
    let perr = |line: usize, message: String| parse_err(file, line, message);
    let CellArrays {
        connectivity,
        offsets,
        types,
    } = cells;
    let ints = |a: &Option<RawArray>, what: &str| -> Result<Vec<i64>, MeshError> {
        match a {
            None => Err(perr(piece_line, format!("Cells has no '{what}' array"))),
            Some(RawArray {
                values: Values::Int(v),
                ..
            }) => Ok(v.clone()),
            Some(a) => Err(perr(
                a.line,
                format!("Cells '{what}' is not an integer array"),
            )),
        }
    };
    let types_v = ints(types, "types")?;
    let offsets_v = ints(offsets, "offsets")?;
    let conn_v = ints(connectivity, "connectivity")?;
    let tline = types.as_ref().map(|a| a.line).unwrap_or(piece_line);
    if types_v.len() != nc || offsets_v.len() != nc {
        return Err(perr(
            tline,
            format!(
                "{} cell types and {} offsets for {nc} cells",
                types_v.len(),
                offsets_v.len()
            ),
        ));
    }
    let mut out = Vec::new();
    let mut prev = 0i64;
    for c in 0..nc {
        if types_v[c] != 12 {
            return Err(perr(
                tline,
                format!(
                    "cell {c} has VTK type {}: glossa reads hexahedra (type 12) only",
                    types_v[c]
                ),
            ));
        }
        let end = offsets_v[c];
        if end < prev || end - prev != 8 || end as usize > conn_v.len() {
            return Err(perr(
                offsets.as_ref().map(|a| a.line).unwrap_or(piece_line),
                format!("cell {c}: offset {end} after {prev}: expected 8 nodes per cell"),
            ));
        }
        let mut cell = [0u32; 8];
        for a in 0..8 {
            let n = conn_v[prev as usize + a];
            if n < 0 || n as usize >= np {
                return Err(perr(
                    connectivity.as_ref().map(|a| a.line).unwrap_or(piece_line),
                    format!("cell {c} refers to point {n}, beyond the {np} points"),
                ));
            }
            cell[a] = n as u32;
        }
        if let Some((first, second)) = super::repeated_corner(&cell) {
            return Err(perr(
                connectivity.as_ref().map(|a| a.line).unwrap_or(piece_line),
                format!(
                    "cell {c} lists point {} twice (corners {first} and {second}): a degenerate hexahedron",
                    cell[first]
                ),
            ));
        }
        out.push(cell);
        prev = end;
    }
    Ok(out)
}

/// Reads any single-piece hexahedral `.vtu` (ASCII or inline base64 binary)
/// with all its point and cell arrays as f64.
pub fn read_frame(path: &Path) -> Result<Frame, MeshError> {
    let text = read_text(path)?;
    let grid = parse_grid(&text, &path.display().to_string())?;
    let conv = |v: Vec<RawArray>| {
        v.into_iter()
            .map(|a| (a.name.clone(), (a.components, a.values.to_f64())))
            .collect()
    };
    Ok(Frame {
        points: grid.points,
        cells: grid.cells,
        point_data: conv(grid.point_arrays),
        cell_data: conv(grid.cell_arrays),
    })
}

/// Reads a mesh written in the glossa schema (see the module docs) and
/// validates it.
pub fn read_mesh(path: &Path) -> Result<Mesh, MeshError> {
    let file = path.display().to_string();
    let text = read_text(path)?;
    let grid = parse_grid(&text, &file)?;
    let node_ids = array_ids(&grid.point_arrays, "node_id", grid.points.len(), &file)?;
    let element_ids = array_ids(&grid.cell_arrays, "element_id", grid.cells.len(), &file)?;
    let node_sets = node_sets_of(&grid.point_arrays, &file)?;
    let muscles = muscles_of(&grid.cell_arrays, &file)?;
    check_fibre_arrays(&grid.cell_arrays, &file)?;
    let mut mesh = Mesh {
        source: file,
        nodes: grid.points,
        node_ids,
        elements: grid.cells,
        element_ids,
        node_sets,
        muscles,
    };
    mesh.validate()?;
    Ok(mesh)
}

/// The ids in the array `name` (integers >= 0, one component), or 1 to
/// `count` where there is none.
fn array_ids(
    arrays: &[RawArray],
    name: &str,
    count: usize,
    file: &str,
) -> Result<Vec<u64>, MeshError> {
    match arrays.iter().find(|a| a.name == name) {
        None => Ok((1..=count as u64).collect()),
        Some(a) => match &a.values {
            Values::Int(v) if a.components == 1 => v
                .iter()
                .map(|&x| {
                    u64::try_from(x).map_err(|_| {
                        parse_err(file, a.line, format!("'{name}' has a negative id {x}"))
                    })
                })
                .collect(),
            _ => Err(parse_err(
                file,
                a.line,
                format!("'{name}' must be an integer array of one component"),
            )),
        },
    }
}

/// The node sets of the `set_` point arrays: each set's nodes, those
/// with a non-zero flag.
fn node_sets_of(
    point_arrays: &[RawArray],
    file: &str,
) -> Result<BTreeMap<String, Vec<u32>>, MeshError> {
    let mut node_sets = BTreeMap::new();
    for a in point_arrays {
        if let Some(name) = a.name.strip_prefix("set_") {
            if a.components != 1 {
                return Err(parse_err(
                    file,
                    a.line,
                    format!("'{}' must have one component", a.name),
                ));
            }
            let v = a.values.to_f64();
            let members = (0..v.len() as u32)
                .filter(|&i| v[i as usize] != 0.0)
                .collect();
            node_sets.insert(name.to_string(), members);
        }
    }
    Ok(node_sets)
}

/// The muscles of the `muscle_` cell arrays: each one's elements (those
/// with a non-zero flag) and their fibre directions from its `fibre_`
/// array.
fn muscles_of(cell_arrays: &[RawArray], file: &str) -> Result<Vec<MuscleSet>, MeshError> {
    let mut muscles = Vec::new();
    for a in cell_arrays {
        let Some(name) = a.name.strip_prefix("muscle_") else {
            continue;
        };
        let muscle = MuscleName::parse(name).ok_or_else(|| MeshError::UnknownMuscle {
            file: file.to_string(),
            line: a.line,
            name: name.to_string(),
        })?;
        if a.components != 1 {
            return Err(parse_err(
                file,
                a.line,
                format!("'{}' must have one component", a.name),
            ));
        }
        let flags = a.values.to_f64();
        let elements: Vec<u32> = (0..flags.len() as u32)
            .filter(|&i| flags[i as usize] != 0.0)
            .collect();
        let fib_name = format!("fibre_{name}");
        let fibres = match cell_arrays.iter().find(|b| b.name == fib_name) {
            Some(b) if b.components == 3 => {
                let v = b.values.to_f64();
                elements
                    .iter()
                    .map(|&e| {
                        let k = 3 * e as usize;
                        [v[k], v[k + 1], v[k + 2]]
                    })
                    .collect()
            }
            Some(b) => {
                return Err(parse_err(
                    file,
                    b.line,
                    format!("'{fib_name}' must have 3 components"),
                ))
            }
            None if elements.is_empty() => Vec::new(),
            None => {
                return Err(MeshError::BadMuscleSet {
                    file: file.to_string(),
                    muscle: muscle.to_string(),
                    message: format!(
                        "{} elements but no '{fib_name}' cell array (line {})",
                        elements.len(),
                        a.line
                    ),
                })
            }
        };
        muscles.push(MuscleSet {
            name: muscle,
            elements,
            fibres,
        });
    }
    Ok(muscles)
}

/// Checks that each `fibre_` cell array has its `muscle_` array.
fn check_fibre_arrays(cell_arrays: &[RawArray], file: &str) -> Result<(), MeshError> {
    for b in cell_arrays {
        if let Some(name) = b.name.strip_prefix("fibre_") {
            if !cell_arrays
                .iter()
                .any(|a| a.name == format!("muscle_{name}"))
            {
                return Err(parse_err(
                    file,
                    b.line,
                    format!("'{}' has no matching 'muscle_{name}' array", b.name),
                ));
            }
        }
    }
    Ok(())
}

/// A malformed-XML error, said to be a truncation when the reader met it
/// at the end of the text (a tag cut off by the end of the file).
fn xml_error(
    reader: &quick_xml::Reader<&[u8]>,
    lines: &Lines,
    text: &str,
    file: &str,
    e: quick_xml::Error,
) -> MeshError {
    let at = reader.error_position() as usize;
    if reader.buffer_position() as usize >= text.len() {
        parse_err(
            file,
            lines.line(at.min(text.len())),
            format!("the file is truncated: it ends inside a tag ({e})"),
        )
    } else {
        parse_err(file, lines.line(at), format!("malformed XML: {e}"))
    }
}

/// At the end of an XML file: every element it opened is closed, else the
/// file is truncated (cut while it was written, or copied in part), and
/// the error names the innermost element left open and its line.
fn check_closed(
    open: &[(String, usize)],
    lines: &Lines,
    text: &str,
    file: &str,
) -> Result<(), MeshError> {
    match open.last() {
        None => Ok(()),
        Some((name, opened)) => Err(parse_err(
            file,
            lines.line(text.len()),
            format!(
                "the file is truncated: it ends inside <{name}> (opened at line {opened}){}",
                if open.len() > 1 {
                    format!(
                        ", with {} enclosing element(s) not closed either",
                        open.len() - 1
                    )
                } else {
                    String::new()
                }
            ),
        )),
    }
}

/// Reads a `.pvd` collection: (time, path of each data set, resolved
/// relative to the `.pvd`'s folder), in file order.
pub fn read_pvd(path: &Path) -> Result<Vec<(f64, PathBuf)>, MeshError> {
    let file = path.display().to_string();
    let text = read_text(path)?;
    let lines = Lines::new(&text);
    let dir = path.parent().unwrap_or(Path::new(""));
    let perr = |line: usize, message: String| MeshError::Parse {
        file: file.clone(),
        line,
        message,
    };
    let mut reader = quick_xml::Reader::from_str(&text);
    let mut out = Vec::new();
    let mut collection = false;
    let mut stack: Vec<(String, usize)> = Vec::new();
    loop {
        let pos = reader.buffer_position() as usize;
        let ev = reader
            .read_event()
            .map_err(|e| xml_error(&reader, &lines, &text, &file, e))?;
        let line = lines.line(pos.min(text.len()));
        if let Event::Start(e) = &ev {
            let name = String::from_utf8_lossy(e.local_name().as_ref()).into_owned();
            stack.push((name, line));
        }
        match ev {
            Event::End(_) => {
                stack.pop();
            }
            Event::Start(e) | Event::Empty(e) => {
                let a = attrs(&e, &file, line)?;
                match e.local_name().as_ref() {
                    b"VTKFile" => {
                        let ty = get(&a, "type").unwrap_or("");
                        if ty != "Collection" {
                            return Err(perr(
                                line,
                                format!("VTKFile type is '{ty}', expected Collection"),
                            ));
                        }
                        collection = true;
                    }
                    b"DataSet" => {
                        let t = match get(&a, "timestep") {
                            None => 0.0,
                            Some(t) => t.trim().parse::<f64>().map_err(|_| {
                                perr(line, format!("cannot read timestep '{t}' as a number"))
                            })?,
                        };
                        let f = get(&a, "file")
                            .ok_or_else(|| perr(line, "DataSet has no file attribute".into()))?;
                        out.push((t, dir.join(f)));
                    }
                    _ => {}
                }
            }
            Event::Eof => {
                check_closed(&stack, &lines, &text, &file)?;
                break;
            }
            _ => {}
        }
    }
    if !collection {
        return Err(perr(1, "not a VTK collection (.pvd) file".into()));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_round_trip_and_split_streams() {
        for n in 0..10 {
            let data: Vec<u8> = (0..n as u8).map(|i| i.wrapping_mul(37)).collect();
            let mut s = String::new();
            base64_encode(&mut s, &data);
            assert_eq!(base64_decode(&s).unwrap(), data);
            let mut two = String::new();
            base64_encode(&mut two, &[1, 2, 3, 4, 5, 6, 7, 8]);
            base64_encode(&mut two, &data);
            let d = base64_decode(&two).unwrap();
            assert_eq!(&d[..8], &[1, 2, 3, 4, 5, 6, 7, 8]);
            assert_eq!(&d[8..], &data[..]);
        }
        assert!(base64_decode("ab$d").is_err());
    }

    #[test]
    fn floats_print_to_round_trip() {
        for v in [0.1, -1e-20, 1e300, 0.0, 123456.789, 1.0 / 3.0, -0.035891287] {
            assert_eq!(fmt_f64(v).parse::<f64>().unwrap(), v);
        }
    }
}
