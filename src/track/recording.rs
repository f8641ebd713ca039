//! An articulography recording: a CSV file of sensor positions over time,
//! read strictly. Every sensor's three position columns are read as
//! millimetres (or the unit the tracking file gives); a sample that is
//! empty, `NaN` or not finite is a gap. A gap no longer than the tracking
//! file's `max_gap_s` is filled by linear interpolation between the
//! samples around it (and said so); a longer gap, or one at either end of
//! the window, is refused with the sensor, the column and the lines.

use super::TrackError;
use crate::csv_table::{increasing_time, Row, ShapeFault, Table};
use std::collections::BTreeMap;
use std::path::Path;

/// A gap that was filled.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FilledGap {
    pub sensor: String,
    /// The first and last missing sample's times, s.
    pub from_s: f64,
    pub to_s: f64,
    pub samples: usize,
}

/// The samples of a recording in its time window.
#[derive(Clone, Debug)]
pub struct Recording {
    /// Sample times, s, strictly increasing.
    pub times_s: Vec<f64>,
    /// Each sensor's positions at the samples, in the recording's frame,
    /// mm (after the unit conversion).
    pub positions_mm: BTreeMap<String, Vec<[f64; 3]>>,
    /// The gaps that were filled by interpolation.
    pub filled: Vec<FilledGap>,
}

/// What to read.
#[derive(Clone, Debug)]
pub struct ReadSpec<'a> {
    /// The time column.
    pub time_column: &'a str,
    /// Each sensor's name and its three position columns.
    pub sensors: Vec<(String, [String; 3])>,
    /// Millimetres per unit of the position columns.
    pub mm_per_unit: f64,
    /// The longest gap filled by interpolation, s.
    pub max_gap_s: f64,
    /// The time window [start, end], s (None: the whole recording).
    pub window_s: Option<(f64, f64)>,
}

/// Reads `path` by `spec`.
pub fn read(path: &Path, spec: &ReadSpec) -> Result<Recording, TrackError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| TrackError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    parse(&text, &file, spec)
}

/// The error at `line` (1-based) of the recording `file`.
fn recording_err(file: &str, line: usize, message: String) -> TrackError {
    TrackError::Recording {
        file: file.into(),
        line,
        message,
    }
}

/// Where a recording's columns are in its header.
struct ColumnsAt {
    /// The time column.
    time: usize,
    /// Each sensor's name and its three position columns.
    sensors: Vec<(String, [usize; 3])>,
}

/// Parses recording text (`file` names it in messages).
pub fn parse(text: &str, file: &str, spec: &ReadSpec) -> Result<Recording, TrackError> {
    let shape = |f: ShapeFault| recording_err(file, f.line, f.message);
    let table = Table::read(text).map_err(shape)?;
    let hl = table.header_line - 1;
    let cols = table.columns.clone();
    let at = locate_columns(&cols, hl, spec, file)?;
    let (mut times, mut rows): (Vec<f64>, Vec<Vec<Option<[f64; 3]>>>) = (vec![], vec![]);
    let mut lines_of = Vec::new();
    for row in table {
        let row = row.map_err(shape)?;
        let (t, sample) = sample_row(&row, &cols, &at, spec, times.last().copied(), file)?;
        times.push(t);
        rows.push(sample);
        lines_of.push(row.line);
    }
    let (lo, hi) = window_samples(&times, spec, hl, file)?;
    let times = times[lo..hi].to_vec();
    let rows = &rows[lo..hi];
    let lines_of = &lines_of[lo..hi];
    let (positions, filled) = sensor_tracks(&times, rows, lines_of, &at.sensors, spec, file)?;
    Ok(Recording {
        times_s: times,
        positions_mm: positions,
        filled,
    })
}

/// The time column and each sensor's position columns in the header
/// `cols` (on line `hl`, 0-based), in the order of `spec`; a missing
/// column's error lists the header.
fn locate_columns(
    cols: &[&str],
    hl: usize,
    spec: &ReadSpec,
    file: &str,
) -> Result<ColumnsAt, TrackError> {
    let err = |line: usize, message: String| recording_err(file, line, message);
    let find = |name: &str| -> Result<usize, TrackError> {
        cols.iter().position(|c| *c == name).ok_or_else(|| {
            err(
                hl + 1,
                format!("no column '{name}' (the header has: {})", cols.join(", ")),
            )
        })
    };
    let t_col = find(spec.time_column)?;
    let mut sensor_cols = Vec::new();
    for (name, c) in &spec.sensors {
        let idx = [find(&c[0])?, find(&c[1])?, find(&c[2])?];
        sensor_cols.push((name.clone(), idx));
    }
    Ok(ColumnsAt {
        time: t_col,
        sensors: sensor_cols,
    })
}

/// One sample's row: its time (s), finite and after the previous
/// sample's `prev`, and each sensor's position (mm, `None` where a
/// component is empty, `NaN` or not finite).
fn sample_row(
    row: &Row,
    cols: &[&str],
    at: &ColumnsAt,
    spec: &ReadSpec,
    prev: Option<f64>,
    file: &str,
) -> Result<(f64, Vec<Option<[f64; 3]>>), TrackError> {
    let err = |message: String| recording_err(file, row.line, message);
    let (t_col, sensor_cols) = (at.time, &at.sensors);
    let t: f64 = row.field(t_col).parse().map_err(|_| {
        err(format!(
            "time '{}' in column {} is not a number",
            row.field(t_col),
            spec.time_column
        ))
    })?;
    if !t.is_finite() {
        return Err(err(format!("time {t} is not finite")));
    }
    increasing_time(t, prev).map_err(err)?;
    let mut positions = Vec::with_capacity(sensor_cols.len());
    for (name, idx) in sensor_cols {
        let mut p = [0.0; 3];
        let mut missing = false;
        for (k, &i) in idx.iter().enumerate() {
            let s = row.field(i);
            match s.parse::<f64>() {
                Ok(v) if v.is_finite() => p[k] = v * spec.mm_per_unit,
                Ok(_) => missing = true,
                Err(_) if s.is_empty() || s.eq_ignore_ascii_case("nan") => missing = true,
                Err(_) => {
                    return Err(err(format!(
                        "sensor {name}, column {}: '{s}' is not a number",
                        cols[i]
                    )))
                }
            }
        }
        positions.push((!missing).then_some(p));
    }
    Ok((t, positions))
}

/// The samples `lo..hi` in the time window of `spec` (all without one),
/// at least 2; the error is at the header's line `hl` (0-based).
fn window_samples(
    times: &[f64],
    spec: &ReadSpec,
    hl: usize,
    file: &str,
) -> Result<(usize, usize), TrackError> {
    let (lo, hi) = match spec.window_s {
        Some((a, b)) => {
            let first = times.partition_point(|&t| t < a - 1e-9);
            let last = times.partition_point(|&t| t <= b + 1e-9);
            (first, last)
        }
        None => (0, times.len()),
    };
    if hi < lo + 2 {
        return Err(recording_err(
            file,
            hl + 1,
            format!(
                "{} samples in the time window{}: at least 2 are needed",
                hi.saturating_sub(lo),
                spec.window_s
                    .map(|(a, b)| format!(" [{a}, {b}] s"))
                    .unwrap_or_default()
            ),
        ));
    }
    Ok((lo, hi))
}

/// Each sensor's track (mm) over the window's samples, its short gaps
/// filled, and the gaps filled; a gap too long or at an end of the window
/// is refused at its first line.
#[allow(clippy::type_complexity)]
fn sensor_tracks(
    times: &[f64],
    rows: &[Vec<Option<[f64; 3]>>],
    lines_of: &[usize],
    sensor_cols: &[(String, [usize; 3])],
    spec: &ReadSpec,
    file: &str,
) -> Result<(BTreeMap<String, Vec<[f64; 3]>>, Vec<FilledGap>), TrackError> {
    let mut positions = BTreeMap::new();
    let mut filled = Vec::new();
    for (s, (name, _)) in sensor_cols.iter().enumerate() {
        let samples: Vec<Option<[f64; 3]>> = rows.iter().map(|r| r[s]).collect();
        let (track, gaps) = fill_gaps(times, &samples, spec.max_gap_s).map_err(|(a, b)| {
            recording_err(
                file,
                lines_of[a],
                format!(
                    "sensor {name}: no position from line {} to line {} ({} samples, {:.3} s){}; \
                     gaps up to max_gap_s = {} s are interpolated",
                    lines_of[a],
                    lines_of[b],
                    b - a + 1,
                    times[b] - times[a],
                    if a == 0 || b + 1 == samples.len() {
                        ", at an end of the window"
                    } else {
                        ""
                    },
                    spec.max_gap_s
                ),
            )
        })?;
        for (a, b) in gaps {
            filled.push(FilledGap {
                sensor: name.clone(),
                from_s: times[a],
                to_s: times[b],
                samples: b - a + 1,
            });
        }
        positions.insert(name.clone(), track);
    }
    Ok((positions, filled))
}

/// Fills the runs of missing samples no longer than `max_gap_s` (from the
/// sample before the gap to the one after it) by linear interpolation;
/// returns the track and the filled runs (first, last index), or the
/// first run that cannot be filled (too long, or at an end).
#[allow(clippy::type_complexity)]
fn fill_gaps(
    t: &[f64],
    x: &[Option<[f64; 3]>],
    max_gap_s: f64,
) -> Result<(Vec<[f64; 3]>, Vec<(usize, usize)>), (usize, usize)> {
    let mut out = Vec::with_capacity(x.len());
    let mut gaps = Vec::new();
    let mut i = 0;
    while i < x.len() {
        match x[i] {
            Some(p) => {
                out.push(p);
                i += 1;
            }
            None => {
                let a = i;
                while i < x.len() && x[i].is_none() {
                    i += 1;
                }
                let b = i - 1;
                if a == 0 || i == x.len() {
                    return Err((a, b));
                }
                let (t0, t1) = (t[a - 1], t[i]);
                if t1 - t0 > max_gap_s + 1e-9 {
                    return Err((a, b));
                }
                let (p0, p1) = (x[a - 1].unwrap(), x[i].unwrap());
                for tk in &t[a..=b] {
                    let f = (tk - t0) / (t1 - t0);
                    out.push([
                        p0[0] + f * (p1[0] - p0[0]),
                        p0[1] + f * (p1[1] - p0[1]),
                        p0[2] + f * (p1[2] - p0[2]),
                    ]);
                }
                gaps.push((a, b));
            }
        }
    }
    Ok((out, gaps))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(max_gap_s: f64) -> ReadSpec<'static> {
        ReadSpec {
            time_column: "t_s",
            sensors: vec![(
                "TT".into(),
                ["TT_c1".into(), "TT_c2".into(), "TT_c3".into()],
            )],
            mm_per_unit: 1.0,
            max_gap_s,
            window_s: None,
        }
    }

    const GOOD: &str =
        "t_s,TT_c1,TT_c2,TT_c3\n0,1,2,3\n0.01,2,2,3\n0.02,NaN,2,3\n0.03,4,2,3\n0.04,5,2,3\n";

    #[test]
    fn short_gaps_are_filled_and_reported() {
        let r = parse(GOOD, "rec.csv", &spec(0.025)).unwrap();
        assert_eq!(r.positions_mm["TT"][2], [3.0, 2.0, 3.0]);
        assert_eq!(r.filled.len(), 1);
        assert_eq!(r.filled[0].samples, 1);
    }

    #[test]
    fn long_gaps_and_bad_files_are_refused_by_line() {
        let e = parse(GOOD, "rec.csv", &spec(0.01)).unwrap_err().to_string();
        assert!(e.contains("rec.csv:4") && e.contains("sensor TT"), "{e}");
        let end = "t_s,TT_c1,TT_c2,TT_c3\n0,1,2,3\n0.01,,,\n";
        let e = parse(end, "rec.csv", &spec(1.0)).unwrap_err().to_string();
        assert!(e.contains("at an end"), "{e}");
        let back = "t_s,TT_c1,TT_c2,TT_c3\n0,1,2,3\n0.01,2,2,3\n0.005,2,2,3\n";
        let e = parse(back, "rec.csv", &spec(1.0)).unwrap_err().to_string();
        assert!(
            e.contains("rec.csv:4") && e.contains("does not increase"),
            "{e}"
        );
        let missing = "t_s,TT_c1,TT_c3\n0,1,3\n";
        let e = parse(missing, "rec.csv", &spec(1.0))
            .unwrap_err()
            .to_string();
        assert!(e.contains("rec.csv:1") && e.contains("TT_c2"), "{e}");
        let word = "t_s,TT_c1,TT_c2,TT_c3\n0,1,x,3\n0.01,1,2,3\n";
        let e = parse(word, "rec.csv", &spec(1.0)).unwrap_err().to_string();
        assert!(e.contains("rec.csv:2") && e.contains("'x'"), "{e}");
        assert!(parse("", "rec.csv", &spec(1.0)).is_err());
    }

    #[test]
    fn the_window_keeps_its_samples() {
        let mut s = spec(0.025);
        s.window_s = Some((0.01, 0.03));
        let r = parse(GOOD, "rec.csv", &s).unwrap();
        assert_eq!(r.times_s, vec![0.01, 0.02, 0.03]);
    }
}
