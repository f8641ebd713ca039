//! `glossa sweep merge`: the shards' parts of one sweep joined into one
//! set of rows.

use super::fingerprint::read_fingerprint;
use super::{io, read_rows, write_rows, Fingerprint, Row, SweepError};
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// What [`merge`] found.
#[derive(Clone, Debug, Serialize)]
pub struct MergeReport {
    pub parts: usize,
    pub rows: usize,
    pub total_patterns: Option<usize>,
    pub missing: Vec<usize>,
    pub rows_jsonl: PathBuf,
    pub rows_csv: PathBuf,
}

/// Joins the parts of `dir` (deduplicated by pattern, sorted) into
/// `out/rows.jsonl` and `out/rows.csv`, and lists the patterns missing
/// against the sweep's total.
///
/// The parts are the shards' `rows.part-K-of-N.jsonl` and an unsharded
/// run's `rows.jsonl` (the one beside a `manifest.json`), each with its
/// manifest; a `rows.jsonl` without one is an earlier merge, and is not
/// read. Parts of different sweeps (their [`Fingerprint`]s differ), or
/// without a fingerprint, are refused by name.
pub fn merge(dir: &Path, out: &Path) -> Result<MergeReport, SweepError> {
    let mut rows: BTreeMap<usize, Row> = BTreeMap::new();
    let mut parts = 0;
    let mut first: Option<(PathBuf, Fingerprint)> = None;
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(io(dir))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    entries.sort();
    for p in &entries {
        let name = p
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned();
        let Some(suffix) = name
            .strip_prefix("rows")
            .and_then(|n| n.strip_suffix(".jsonl"))
        else {
            continue;
        };
        if !(suffix.is_empty() || suffix.starts_with(".part-")) {
            continue;
        }
        let manifest = dir.join(format!("manifest{suffix}.json"));
        if suffix.is_empty() && !manifest.exists() {
            continue;
        }
        let fingerprint = read_fingerprint(&manifest)?.ok_or_else(|| {
            SweepError::Invalid(format!(
                "{}: no fingerprint in {} tells which sweep it is a part of; merge only parts of one sweep",
                p.display(),
                manifest.display()
            ))
        })?;
        if let Some((first_part, f)) = &first {
            let differences = f.differences(
                &fingerprint,
                &first_part.display().to_string(),
                &p.display().to_string(),
            );
            if !differences.is_empty() {
                return Err(SweepError::Invalid(format!(
                    "{} and {} are parts of different sweeps ({}): they are not merged",
                    first_part.display(),
                    p.display(),
                    differences.join("; ")
                )));
            }
        } else {
            first = Some((p.clone(), fingerprint));
        }
        parts += 1;
        for r in read_rows(p)? {
            rows.entry(r.pattern).or_insert(r);
        }
    }
    let total = first.as_ref().map(|(_, f)| f.total_patterns);
    std::fs::create_dir_all(out).map_err(io(out))?;
    let list: Vec<Row> = rows.into_values().collect();
    write_rows(out, "rows", &list)?;
    let have: BTreeSet<usize> = list.iter().map(|r| r.pattern).collect();
    let missing = match total {
        Some(t) => (0..t).filter(|i| !have.contains(i)).collect(),
        None => vec![],
    };
    Ok(MergeReport {
        parts,
        rows: list.len(),
        total_patterns: total,
        missing,
        rows_jsonl: out.join("rows.jsonl"),
        rows_csv: out.join("rows.csv"),
    })
}
