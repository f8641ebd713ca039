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
//! The offset is found by tracking: the in-sample error of a tracking with
//! the sensors at an offset, over a compass search of the grid's offsets
//! (steps of `attachment_step_mm` up to `attachment_reach_mm` forward and
//! back; [`compass_search`]): from the registration's points (the current
//! model's tracking), the offsets a stride forward and back, going on in
//! the direction that fits better, the stride halved when neither does,
//! down to one step. About six trackings without folds on the tests'
//! recording. (A first version took the offset whose points, recorded
//! beside the sensors during the current model's tracking, moved most as
//! measured. That fit leans toward the sensors' old points, which the
//! inverse had made move as measured, and a change of round-off in the
//! solver moved its choice on the tests' recording from +2 mm to -4 mm for
//! sensors registered 8 mm back: it was not measuring the placement.)
//!
//! Held out: the fold without sensor k predicts k at the searched offset
//! whose tracking fitted the other sensors best (their in-sample error, k
//! left out of it). The searched trackings tracked k too, so k lends its
//! pull on the activations to that choice, and the fold's tracked sensors
//! sit at the offset found with every sensor, k's among them; one offset
//! for three sensors and hundreds of samples, so what k lends to its own
//! prediction through it is small, but not nothing. The report lists the
//! offsets searched, their errors and each fold's offset.

use super::inverse::Target;
use super::registration::{self, Attachment};
use crate::mesh::Mesh;

/// The offsets tried and the points they attach the targets to.
#[derive(Clone, Debug)]
pub struct Grid {
    /// The offsets, mm (x, y, z; y and z are 0), the smallest first.
    pub offsets_mm: Vec<[f64; 3]>,
    /// The distinct points the offsets attach the targets to.
    pub points: Vec<Attachment>,
    /// For each offset, each target's point: an index into `points`.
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
        let mut points: Vec<Attachment> = Vec::new();
        let mut index = Vec::with_capacity(offsets_mm.len());
        for o in &offsets_mm {
            let mut row = Vec::with_capacity(base_m.len());
            for b in base_m {
                let p = [b[0] + o[0] * 1e-3, b[1], b[2] + o[2] * 1e-3];
                let a = registration::attach(mesh, &surface, p)?;
                let same = |x: &Attachment| x.nodes == a.nodes && x.weights == a.weights;
                let at = match points.iter().position(same) {
                    Some(i) => i,
                    None => {
                        points.push(a);
                        points.len() - 1
                    }
                };
                row.push(at);
            }
            index.push(row);
        }
        Some(Grid {
            offsets_mm,
            points,
            index,
        })
    }
}

/// One offset's tracking in the search.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Searched {
    /// The offset, mm forward.
    pub offset_mm: f64,
    /// Its tracking's in-sample RMS error, mm (over the samples reached).
    pub rmse_mm: f64,
    /// Whether its tracking reached the recording's end.
    pub reached_end: bool,
}

/// The fitted placement.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Fit {
    /// The offset every target sensor's point moved by, mm.
    pub offset_mm: [f64; 3],
    /// Each target's point at it.
    pub attachments: Vec<Attachment>,
    /// The in-sample RMS error of the tracking with the sensors at the
    /// registration's points, and at the offset found, mm.
    pub before_mm: f64,
    pub after_mm: f64,
    /// Each target's fold: the offset whose tracking fitted the other
    /// targets best, and the point it predicts the target at.
    pub held_out_offsets_mm: Vec<[f64; 3]>,
    pub held_out_attachments: Vec<Attachment>,
    /// The offsets tracked, in the order of the search.
    pub searched: Vec<Searched>,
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

/// How a tracking at an offset ranks in the search: one that reached the
/// recording's end before one that stopped, then by its in-sample error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rank {
    pub stopped: bool,
    pub rmse_mm: f64,
}

impl Rank {
    /// Whether `self` ranks strictly before `other` (a NaN error never does).
    pub fn better_than(&self, other: &Rank) -> bool {
        (!self.stopped && other.stopped)
            || (self.stopped == other.stopped && self.rmse_mm < other.rmse_mm)
    }
}

/// The compass search over the offsets `-steps..=steps` (in grid steps),
/// from 0 (ranked `at_zero`), first stride the largest power of two not
/// over `steps / 2` (at least 1): poll the offsets a stride forward and
/// back of the best so far (forward first); on a better one, go on by the
/// stride in that direction while it improves, then poll again; when
/// neither improves, halve the stride; stop below one step. `evaluate`
/// tracks at an offset (each at most once); ties keep the best so far.
/// Returns the best offset and every offset evaluated, in order, with
/// its rank.
pub fn compass_search<E>(
    steps: i64,
    at_zero: Rank,
    mut evaluate: impl FnMut(i64) -> Result<Rank, E>,
) -> Result<(i64, Vec<(i64, Rank)>), E> {
    let mut seen: Vec<(i64, Rank)> = vec![(0, at_zero)];
    let mut best = (0i64, at_zero);
    let mut stride = 1i64;
    while stride * 2 <= steps / 2 {
        stride *= 2;
    }
    let rank_of = |seen: &mut Vec<(i64, Rank)>,
                   evaluate: &mut dyn FnMut(i64) -> Result<Rank, E>,
                   o: i64|
     -> Result<Option<Rank>, E> {
        if o.abs() > steps {
            return Ok(None);
        }
        if let Some(&(_, r)) = seen.iter().find(|(x, _)| *x == o) {
            return Ok(Some(r));
        }
        let r = evaluate(o)?;
        seen.push((o, r));
        Ok(Some(r))
    };
    while stride >= 1 && steps >= 1 {
        let mut moved = false;
        for dir in [1i64, -1] {
            let o = best.0 + dir * stride;
            match rank_of(&mut seen, &mut evaluate, o)? {
                Some(r) if r.better_than(&best.1) => {
                    best = (o, r);
                    moved = true;
                    loop {
                        let next = best.0 + dir * stride;
                        match rank_of(&mut seen, &mut evaluate, next)? {
                            Some(r) if r.better_than(&best.1) => best = (next, r),
                            _ => break,
                        }
                    }
                    break;
                }
                _ => {}
            }
        }
        if !moved {
            stride /= 2;
        }
    }
    Ok((best.0, seen))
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

    /// The search on a made-up error curve: the offsets it tracks at and
    /// the one it returns.
    fn search(steps: i64, error: impl Fn(i64) -> Rank) -> (i64, Vec<i64>) {
        let (best, seen) = compass_search::<()>(steps, error(0), |o| Ok(error(o))).unwrap();
        (best, seen.iter().map(|(o, _)| *o).collect())
    }

    fn bowl(min: f64) -> impl Fn(i64) -> Rank {
        move |o| Rank {
            stopped: false,
            rmse_mm: 0.5 + 0.01 * (o as f64 - min).powi(2),
        }
    }

    /// Sensors 8 mm (4 steps) off: the first stride (4 steps) lands on
    /// it, goes on to 8 steps and back, and the finer strides around it
    /// find nothing better: six trackings besides the one at 0.
    #[test]
    fn the_search_finds_the_offset_of_a_bowl() {
        let (best, seen) = search(8, bowl(4.0));
        assert_eq!(best, 4);
        assert_eq!(seen, [0, 4, 8, 6, 2, 5, 3]);
        // Backward, off the grid's steps, at the reach, at 0.
        assert_eq!(search(8, bowl(-2.6)).0, -3);
        assert_eq!(search(8, bowl(11.0)).0, 8);
        assert_eq!(search(8, bowl(0.2)).0, 0);
        // Every offset once at most, within the reach.
        for m in [-9.0, -5.5, -1.0, 0.0, 3.3, 7.9, 12.0] {
            let (_, seen) = search(8, bowl(m));
            for (i, o) in seen.iter().enumerate() {
                assert!(o.abs() <= 8 && !seen[..i].contains(o), "{m}: {seen:?}");
            }
            assert!(seen.len() <= 9, "{m}: {seen:?}");
        }
    }

    /// A tracking that stops ranks after every one that reaches the end,
    /// whatever its error (forward fits better here, but stops); among
    /// those that stop, the error decides. One step of reach: the stride
    /// is one step.
    #[test]
    fn a_tracking_that_stops_ranks_last() {
        let stops_forward = |o: i64| Rank {
            stopped: o > 0,
            rmse_mm: 1.0 - 0.1 * o as f64,
        };
        assert_eq!(search(8, stops_forward).0, 0);
        let all_stop = |o: i64| Rank {
            stopped: true,
            rmse_mm: (o as f64 - 1.0).abs(),
        };
        assert_eq!(search(1, all_stop), (1, vec![0, 1]));
        let nan = |o: i64| Rank {
            stopped: false,
            rmse_mm: if o == 0 { 1.0 } else { f64::NAN },
        };
        assert_eq!(search(4, nan).0, 0);
        assert_eq!(search(0, bowl(3.0)), (0, vec![0]));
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
            assert_eq!(g.points[g.index[0][i]], a);
        }
        for (i, a) in g.points.iter().enumerate() {
            for b in &g.points[..i] {
                assert!(a.nodes != b.nodes || a.weights != b.weights);
            }
        }
        // Moving the points 4 mm back moves them along the surface.
        let back = g
            .offsets_mm
            .iter()
            .position(|o| *o == [-4.0, 0.0, 0.0])
            .unwrap();
        let p = g.points[g.index[back][0]].point_m;
        let p0 = g.points[g.index[0][0]].point_m;
        assert!(p[0] < p0[0] - 0.002, "{p:?} against {p0:?}");
    }
}
