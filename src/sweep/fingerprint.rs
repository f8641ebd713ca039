//! A sweep's fingerprint: what defines its rows (the code, the sweep
//! file's tables, the mesh and obstacles, the duration, the patterns),
//! kept in each manifest, so that `--resume` and `merge` refuse rows of
//! another sweep by name.

use super::{io, SweepError};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What defines a sweep's rows, kept in each `manifest*.json`: rows
/// written under another fingerprint are another sweep's, and are neither
/// resumed nor merged with this one's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fingerprint {
    /// glossa's version: the code that computed the rows.
    pub code: String,
    /// A hash of the sweep file's tables but the output folders (`[sweep]
    /// dir`, `[output] dir`): the model, the solver, the patterns'
    /// definition and how a level becomes a curve.
    pub definition: String,
    /// A hash of the mesh (nodes, hexahedra, node sets, muscles and their
    /// fibres) and the obstacles the rows were computed on.
    pub mesh: String,
    /// The simulated time of each pattern, s.
    pub duration_s: f64,
    /// The patterns the file expands to.
    pub total_patterns: usize,
}

impl Fingerprint {
    /// What differs between `self` (of `this`) and `other` (of `that`), in
    /// words; empty when they are the same sweep.
    pub fn differences(&self, other: &Fingerprint, this: &str, that: &str) -> Vec<String> {
        let mut d = Vec::new();
        if self.code != other.code {
            d.push(format!(
                "glossa {} for {this}, {} for {that}",
                self.code, other.code
            ));
        }
        if self.definition != other.definition {
            d.push("the sweep files' tables differ".into());
        }
        if self.mesh != other.mesh {
            d.push("the meshes or obstacles differ".into());
        }
        if self.duration_s.to_bits() != other.duration_s.to_bits() {
            d.push(format!(
                "duration_s {} s for {this}, {} s for {that}",
                crate::params::short_number(self.duration_s),
                crate::params::short_number(other.duration_s)
            ));
        }
        if self.total_patterns != other.total_patterns {
            d.push(format!(
                "{} patterns for {this}, {} for {that}",
                self.total_patterns, other.total_patterns
            ));
        }
        d
    }
}

/// FNV-1a of 64 bits: the same hash on every machine and build.
struct Fnv(u64);

impl Fnv {
    fn new() -> Fnv {
        Fnv(0xcbf2_9ce4_8422_2325)
    }

    fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 ^= x as u64;
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }

    fn u64(&mut self, v: u64) {
        self.bytes(&v.to_le_bytes());
    }

    fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }

    fn hex(&self) -> String {
        format!("{:016x}", self.0)
    }
}

/// The hash of a sweep file's tables, without its output folders.
pub(super) fn definition_hash(text: &str) -> String {
    let mut table: toml::Table = toml::from_str(text).unwrap_or_default();
    for section in ["sweep", "output"] {
        if let Some(toml::Value::Table(t)) = table.get_mut(section) {
            t.remove("dir");
        }
    }
    // toml's tables are ordered by key: the text is canonical.
    let canonical = serde_json::to_string(&table).expect("TOML values serialise");
    let mut h = Fnv::new();
    h.bytes(canonical.as_bytes());
    h.hex()
}

/// The hash of a mesh and its obstacles.
pub(super) fn mesh_hash(mesh: &crate::mesh::Mesh, obstacles: &[crate::mesh::Obstacle]) -> String {
    let mut h = Fnv::new();
    for p in &mesh.nodes {
        p.iter().for_each(|&x| h.f64(x));
    }
    for e in &mesh.elements {
        e.iter().for_each(|&n| h.u64(n as u64));
    }
    for (name, nodes) in &mesh.node_sets {
        h.bytes(name.as_bytes());
        nodes.iter().for_each(|&n| h.u64(n as u64));
    }
    for m in &mesh.muscles {
        h.bytes(m.name.to_string().as_bytes());
        m.elements.iter().for_each(|&e| h.u64(e as u64));
        m.fibres.iter().flatten().for_each(|&x| h.f64(x));
    }
    for o in obstacles {
        h.bytes(o.name.as_bytes());
        o.vertices.iter().flatten().for_each(|&x| h.f64(x));
        o.triangles.iter().flatten().for_each(|&v| h.u64(v as u64));
        h.f64(o.thickness);
    }
    h.hex()
}

/// The fingerprint kept in the manifest at `path`: None where there is no
/// manifest, or it has none (written before manifests kept one).
pub(super) fn read_fingerprint(path: &Path) -> Result<Option<Fingerprint>, SweepError> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(io(path)(e)),
    };
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| {
        SweepError::Invalid(format!("{}: not a sweep manifest: {e}", path.display()))
    })?;
    match v.get("fingerprint") {
        None => Ok(None),
        Some(f) => serde_json::from_value(f.clone()).map(Some).map_err(|e| {
            SweepError::Invalid(format!(
                "{}: its fingerprint cannot be read: {e}",
                path.display()
            ))
        }),
    }
}
