//! The `attachment` candidate: the sensors sit elsewhere on the tongue
//! than the registration put them.
//!
//! The registration attaches each target sensor to the point of the
//! model's upper surface nearest its first registered position. Where the
//! speaker's tongue and the model's differ in size or posture, every
//! sensor lands off its true place by about the same amount (on the
//! shared sentence, about 1 cm forward: docs/tracking/real_data.md). The
//! candidate frees one offset common to all target sensors, forward or
//! back: each sensor's point (its registered position, or its `attach_m`)
//! moved by (dx, 0, 0) and attached again to the nearest point of the
//! upper surface, so that it slides along the surface. (A first version
//! moved the points up and down as well: on the tests' recording the
//! folds, each fitting two sensors, then chose offsets 16 mm up or down
//! and predicted their third sensor far worse.)
//!
//! The sensors only observe the model, so the fit needs no further run:
//! the tracking without the candidate records, at every sample, the
//! positions of every point the offsets of a grid (steps of
//! `attachment_step_mm` up to `attachment_reach_mm` forward and back) would
//! attach the sensors to ([`Grid::observers`]), in the main tracking and
//! in each fold. The offset is the grid's with the lowest RMS error of the
//! tracked sensors' paths against their targets, over the samples reached
//! (with displacement targets, the point's displacement from its first
//! sample against the measured one). The candidate's trial then tracks
//! again with the sensors there, so that the inverse fits them where they
//! sit.
//!
//! Held out: the fold without sensor k predicts k at the offset fitted
//! without k, on that fold's own record of the other sensors (on the main
//! tracking's record of them where the fold stopped). The fold's tracked
//! sensors sit where the main tracking puts them, since its sensitivities
//! are the main tracking's rows: the offset they sit at was fitted with
//! every sensor, k's among them. One offset for three sensors and hundreds
//! of samples, so what k lends to its own prediction through it is small,
//! but not nothing; the report says which offsets the folds used.

use super::inverse::{Target, Tracked};
use super::registration::{self, Attachment};
use crate::mesh::Mesh;

/// The offsets tried and the points they attach the targets to.
#[derive(Clone, Debug)]
pub struct Grid {
    /// The offsets, mm (x, y, z; y and z are 0), the smallest first.
    pub offsets_mm: Vec<[f64; 3]>,
    /// The distinct points the offsets attach the targets to.
    pub observers: Vec<Attachment>,
    /// For each offset, each target's point: an index into `observers`.
    pub index: Vec<Vec<usize>>,
}

impl Grid {
    /// The grid of offsets up to `reach_mm` in steps of `step_mm`, forward
    /// and back, each target's point `base_m` (m) moved by it and attached to
    /// the nearest point of `mesh`'s upper surface. None when the mesh has
    /// no upper surface.
    pub fn of(mesh: &Mesh, base_m: &[[f64; 3]], reach_mm: f64, step_mm: f64) -> Option<Grid> {
        let surface = registration::upper_surface(mesh, 0.0);
        let steps = (reach_mm / step_mm).floor() as i64;
        let mut offsets_mm: Vec<[f64; 3]> = Vec::new();
        for i in -steps..=steps {
            offsets_mm.push([i as f64 * step_mm, 0.0, 0.0]);
        }
        // The smallest offset first: ties go to it.
        offsets_mm.sort_by(|a, b| a[0].abs().total_cmp(&b[0].abs()));
        let mut observers: Vec<Attachment> = Vec::new();
        let mut index = Vec::with_capacity(offsets_mm.len());
        for o in &offsets_mm {
            let mut row = Vec::with_capacity(base_m.len());
            for b in base_m {
                let p = [b[0] + o[0] * 1e-3, b[1], b[2] + o[2] * 1e-3];
                let a = registration::attach(mesh, &surface, p)?;
                let same = |x: &Attachment| x.nodes == a.nodes && x.weights == a.weights;
                let at = match observers.iter().position(same) {
                    Some(i) => i,
                    None => {
                        observers.push(a);
                        observers.len() - 1
                    }
                };
                row.push(at);
            }
            index.push(row);
        }
        Some(Grid {
            offsets_mm,
            observers,
            index,
        })
    }
}

/// The fitted placement.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Fit {
    /// The offset every target sensor's point moved by, mm.
    pub offset_mm: [f64; 3],
    /// Each target's point at it.
    pub attachments: Vec<Attachment>,
    /// The RMS error of the tracking it was fitted on, at the sensors' old
    /// points and at the new ones, mm (over the samples it reached).
    pub before_mm: f64,
    pub after_mm: f64,
    /// Each target's fold: the offset fitted without it, and the point it
    /// predicts the target at.
    pub held_out_offsets_mm: Vec<[f64; 3]>,
    pub held_out_attachments: Vec<Attachment>,
    /// Whether each fold's offset came from the main tracking's record
    /// (the fold stopped before the end), not the fold's own.
    pub held_out_from_main: Vec<bool>,
}

impl Fit {
    /// How far each target's point moved from where the registration put
    /// it (`targets`, in the fit's order), m.
    pub fn moved_m(&self, targets: &[Target]) -> Vec<f64> {
        targets
            .iter()
            .zip(&self.attachments)
            .map(|(t, a)| {
                (0..3)
                    .map(|c| (a.point_m[c] - t.attachment.point_m[c]).powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .collect()
    }
}

/// What a fit reads of a tracking.
#[derive(Clone, Copy, Debug)]
pub struct Record<'a> {
    /// Each target's model position at the samples, mm.
    pub model_mm: &'a [Vec<[f64; 3]>],
    /// Each target's tracked position at the samples, mm.
    pub target_mm: &'a [Vec<[f64; 3]>],
    /// Each observer's position at the samples, mm: the main tracking's
    /// and each fold's.
    pub observer_mm: &'a [Vec<[f64; 3]>],
    pub fold_observer_mm: &'a [Vec<Vec<[f64; 3]>>],
}

impl<'a> Record<'a> {
    pub fn of(t: &'a Tracked) -> Record<'a> {
        Record {
            model_mm: &t.model_mm,
            target_mm: &t.target_mm,
            observer_mm: &t.observer_mm,
            fold_observer_mm: &t.fold_observer_mm,
        }
    }
}

/// Which samples an error counts: from the second with displacement
/// targets (the first is zero by construction), else from the first.
fn first_counted(displacement: bool) -> usize {
    usize::from(displacement)
}

/// The RMS error (mm, of the 3-D distance, as [`super::analysis::errors`]) of the targets `sensors` at offset `o` of `grid`,
/// on the record `observer_mm` (the observers' paths) of a tracking whose
/// targets were `tracked` (`target_mm`, each target's own first model
/// position `first_mm`). With displacement targets a point's target is
/// its first position plus the measured displacement; with position
/// targets, the measured position.
fn error_at(
    grid: &Grid,
    o: usize,
    observer_mm: &[Vec<[f64; 3]>],
    tracked: &Record,
    sensors: &[usize],
    displacement: bool,
) -> f64 {
    let (mut sum, mut count) = (0.0, 0usize);
    for &i in sensors {
        let path = &observer_mm[grid.index[o][i]];
        let target = &tracked.target_mm[i];
        let first = tracked.model_mm[i][0];
        for k in first_counted(displacement)..path.len().min(target.len()) {
            for a in 0..3 {
                let want = if displacement {
                    path[0][a] + target[k][a] - first[a]
                } else {
                    target[k][a]
                };
                sum += (path[k][a] - want).powi(2);
            }
            count += 1;
        }
    }
    if count == 0 {
        f64::INFINITY
    } else {
        (sum / count as f64).sqrt()
    }
}

/// The offset of `grid` with the lowest error of `sensors` on the record
/// `observer_mm`, and that error.
fn best(
    grid: &Grid,
    observer_mm: &[Vec<[f64; 3]>],
    tracked: &Record,
    sensors: &[usize],
    displacement: bool,
) -> (usize, f64) {
    let mut best = (0, f64::INFINITY);
    for o in 0..grid.offsets_mm.len() {
        let e = error_at(grid, o, observer_mm, tracked, sensors, displacement);
        if e < best.1 {
            best = (o, e);
        }
    }
    best
}

/// The placement fitted on `tracked` (a tracking that recorded `grid`'s
/// observers), with displacement targets when `displacement`; None when it
/// recorded none.
pub fn fit(grid: &Grid, tracked: &Record, displacement: bool) -> Option<Fit> {
    if tracked.observer_mm.len() != grid.observers.len() || grid.offsets_mm.is_empty() {
        return None;
    }
    let n = tracked.model_mm.len();
    let all: Vec<usize> = (0..n).collect();
    let (o, after_mm) = best(grid, tracked.observer_mm, tracked, &all, displacement);
    // The error at the sensors' own points: the tracking's, on the same
    // samples.
    let before_mm = super::analysis::errors(
        &vec![String::new(); n],
        tracked.model_mm,
        tracked.target_mm,
        first_counted(displacement),
    )
    .rmse_mm;
    let mut held_out_offsets_mm = Vec::with_capacity(n);
    let mut held_out_attachments = Vec::with_capacity(n);
    let mut held_out_from_main = Vec::with_capacity(n);
    let reached = tracked.model_mm[0].len();
    for k in 0..n {
        let others: Vec<usize> = all.iter().copied().filter(|&i| i != k).collect();
        let own = tracked
            .fold_observer_mm
            .get(k)
            .filter(|r| r.first().is_some_and(|p| p.len() >= reached));
        let (ok, _) = match own {
            Some(record) => best(grid, record, tracked, &others, displacement),
            None => best(grid, tracked.observer_mm, tracked, &others, displacement),
        };
        held_out_offsets_mm.push(grid.offsets_mm[ok]);
        held_out_attachments.push(grid.observers[grid.index[ok][k]]);
        held_out_from_main.push(own.is_none());
    }
    Some(Fit {
        offset_mm: grid.offsets_mm[o],
        attachments: grid.index[o].iter().map(|&i| grid.observers[i]).collect(),
        before_mm,
        after_mm,
        held_out_offsets_mm,
        held_out_attachments,
        held_out_from_main,
    })
}

/// `targets` attached where `fit` puts them.
pub fn moved(targets: &[Target], fit: &Fit) -> Vec<Target> {
    targets
        .iter()
        .zip(&fit.attachments)
        .map(|(t, a)| Target {
            attachment: *a,
            ..t.clone()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::tongue::{self, Resolution};

    /// A grid of `offsets` offsets, each target's point its own observer.
    fn grid(offsets: usize, targets: usize) -> Grid {
        let a = Attachment {
            nodes: [0; 3],
            weights: [1.0, 0.0, 0.0],
            point_m: [0.0; 3],
            distance_m: 0.0,
        };
        Grid {
            offsets_mm: (0..offsets).map(|o| [2.0 * o as f64, 0.0, 0.0]).collect(),
            observers: vec![a; offsets * targets],
            index: (0..offsets)
                .map(|o| (0..targets).map(|i| o * targets + i).collect())
                .collect(),
        }
    }

    /// A path from `p0` moving by `step` per sample, `n` samples.
    fn path(p0: [f64; 3], step: [f64; 3], n: usize) -> Vec<[f64; 3]> {
        (0..n)
            .map(|k| [0, 1, 2].map(|a| p0[a] + k as f64 * step[a]))
            .collect()
    }

    /// Three targets measured moving up by 1 mm a sample; the tracking's
    /// own points moved by half that; the observers of offset 1 move as
    /// measured (from other first positions: displacements count), those
    /// of offset 2 too but only for the first target. The fit takes offset
    /// 1, its error zero; the folds, fitted without their own target, on
    /// their own records.
    #[test]
    fn the_fit_takes_the_offset_whose_points_moved_as_measured() {
        let n = 6;
        let g = grid(3, 3);
        let firsts = [[10.0, 0.0, 5.0], [0.0, 0.0, 8.0], [-10.0, 0.0, 9.0]];
        let target_mm: Vec<Vec<[f64; 3]>> = firsts
            .iter()
            .map(|&p| path(p, [0.0, 0.0, 1.0], n))
            .collect();
        let model_mm: Vec<Vec<[f64; 3]>> = firsts
            .iter()
            .map(|&p| path(p, [0.0, 0.0, 0.5], n))
            .collect();
        let mut observer_mm = Vec::new();
        for o in 0..3 {
            for (i, p) in firsts.iter().enumerate() {
                let moved = [p[0] - 2.0 * o as f64, p[1], p[2] + 1.0];
                let rate = match (o, i) {
                    (0, _) => 0.5,
                    (1, _) => 1.0,
                    (2, 0) => 1.0,
                    _ => 0.2,
                };
                observer_mm.push(path(moved, [0.0, 0.0, rate], n));
            }
        }
        // Fold 1's own record: offset 2 fits its other targets (0 and 2),
        // offset 1 does not.
        let mut fold1 = observer_mm.clone();
        fold1[2 * 3 + 2] = path([0.0; 3], [0.0, 0.0, 1.0], n);
        fold1[3] = path([0.0; 3], [0.0, 0.0, 0.2], n);
        let folds = vec![observer_mm.clone(), fold1, observer_mm.clone()];
        let record = Record {
            model_mm: &model_mm,
            target_mm: &target_mm,
            observer_mm: &observer_mm,
            fold_observer_mm: &folds,
        };
        let f = fit(&g, &record, true).unwrap();
        assert_eq!(f.offset_mm, [2.0, 0.0, 0.0]);
        assert!(f.after_mm < 1e-12, "{}", f.after_mm);
        // Each sample k from the second: 0.5 k mm short.
        let expected = ((1..n).map(|k| (0.5 * k as f64).powi(2)).sum::<f64>() / 5.0).sqrt();
        assert!((f.before_mm - expected).abs() < 1e-12, "{}", f.before_mm);
        assert_eq!(
            f.held_out_offsets_mm,
            [[2.0, 0.0, 0.0], [4.0, 0.0, 0.0], [2.0, 0.0, 0.0]]
        );
        assert_eq!(f.held_out_from_main, [false; 3]);
        // Position targets: the first positions count too, and no point
        // starts where its target does, so offset 1 is no longer exact.
        let f = fit(&g, &record, false).unwrap();
        assert!(f.after_mm > 0.5, "{}", f.after_mm);
        // A fold that stopped short: its offset from the main record.
        let short = vec![
            observer_mm.clone(),
            observer_mm.iter().map(|p| p[..3].to_vec()).collect(),
            observer_mm.clone(),
        ];
        let f = fit(
            &g,
            &Record {
                fold_observer_mm: &short,
                ..record
            },
            true,
        )
        .unwrap();
        assert_eq!(f.held_out_from_main, [false, true, false]);
        assert_eq!(f.held_out_offsets_mm[1], [2.0, 0.0, 0.0]);
        // A tracking that recorded no observers has no fit.
        let none = Record {
            observer_mm: &[],
            ..record
        };
        assert!(fit(&g, &none, true).is_none());
    }

    /// On the coarse tongue: the zero offset attaches each point where
    /// the registration does, the offsets go smallest first, and the
    /// points they reach are distinct.
    #[test]
    fn the_grid_starts_at_the_registrations_points() {
        let t = tongue::generate(Resolution::Coarse);
        let surface = registration::upper_surface(&t.mesh, 0.0);
        let x_tip = t.mesh.nodes.iter().map(|p| p[0]).fold(f64::MIN, f64::max);
        let top = t.mesh.nodes.iter().map(|p| p[2]).fold(f64::MIN, f64::max);
        let base = [[x_tip - 0.01, 0.0, top], [x_tip - 0.03, 0.0, top + 0.002]];
        let g = Grid::of(&t.mesh, &base, 4.0, 2.0).unwrap();
        assert_eq!(g.offsets_mm.len(), 5);
        assert_eq!(g.offsets_mm[0], [0.0; 3]);
        assert_eq!(g.offsets_mm.last().unwrap()[0].abs(), 4.0);
        for (i, b) in base.iter().enumerate() {
            let a = registration::attach(&t.mesh, &surface, *b).unwrap();
            assert_eq!(g.observers[g.index[0][i]], a);
        }
        for (i, a) in g.observers.iter().enumerate() {
            for b in &g.observers[..i] {
                assert!(a.nodes != b.nodes || a.weights != b.weights);
            }
        }
        // Moving the points 4 mm back moves them along the surface.
        let back = g
            .offsets_mm
            .iter()
            .position(|o| *o == [-4.0, 0.0, 0.0])
            .unwrap();
        let p = g.observers[g.index[back][0]].point_m;
        let p0 = g.observers[g.index[0][0]].point_m;
        assert!(p[0] < p0[0] - 0.002, "{p:?} against {p0:?}");
    }
}
