//! What a run reports, whichever backend ran it: the energies of a state,
//! the statistics of the time step, the largest displacement reached and
//! each muscle's largest von Mises strain and stress.

use crate::backend::cpu::passes::element_outputs::ElementOutput;
use crate::simd::{LaneMat3, Wide};
use crate::terms::measures;
use glam::DMat3;
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};

/// Energies at t(n), J, with velocities synchronised to t(n).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Energies {
    pub kinetic_j: f64,
    /// Stored energy of the tissue and the passive fibres, hourglass
    /// springs included.
    pub strain_j: f64,
    /// The hourglass springs' part of `strain_j`. One-point elements are
    /// usually trusted while it stays under about a tenth of the strain
    /// energy; a larger share means the stabilisation, not the material,
    /// is holding the shape (refine the mesh).
    pub hourglass_j: f64,
    pub contact_j: f64,
    /// -sum m g . u.
    pub gravity_potential_j: f64,
    /// Work dissipated by mass damping so far.
    pub damping_work_j: f64,
}

/// Statistics of the time step.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct TimeStepStats {
    pub initial_s: f64,
    pub min_s: f64,
    pub max_s: f64,
    /// Element (file id) that set the initial critical step.
    pub critical_element: u64,
    /// Element (file id) whose critical step set the smallest step, `min_s`
    /// (the initial one's while the step has not gone below it). None
    /// once the GPU has taken a smaller step: its reduction returns the
    /// step only.
    pub min_element: Option<u64>,
}

/// Where a run stands in time: enough for another backend to continue
/// from the same state with the same steps (a GPU batch branching from a
/// CPU simulation's state, as the tracking's perturbed runs do).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepClock {
    /// t(n), s.
    pub time_s: f64,
    /// n.
    pub step: u64,
    /// dt(n - 1/2), s (0 before the first step).
    pub dt_previous_s: f64,
    /// The step the next step will take, s.
    pub dt_s: f64,
    /// Steps since the last critical-step check.
    pub steps_since_check: u32,
    /// The run's first step, s: the contact stiffness is sized by it.
    pub initial_dt_s: f64,
}

/// The largest nodal displacement |u| a run has reached, and where and
/// when: kept up to date as the run goes (after every step on the CPU, by
/// the node pass that makes the new displacements: see
/// [`LargestDisplacement`]), not read off the frames, so that it does not
/// depend on how often frames are written, and a run that fails reports
/// what it reached before.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DisplacementPeak {
    /// max over nodes and observed states of |u|, m.
    pub magnitude_m: f64,
    /// The node's index (not its file id).
    pub node: usize,
    /// When, s.
    pub time_s: f64,
}

impl DisplacementPeak {
    /// Takes the displacements `u` at `time` into account. A non-finite
    /// displacement is never a peak (a diverged state is not kept).
    pub fn observe(&mut self, u: &[[f64; 3]], time: f64) {
        let mut largest = LargestDisplacement::default();
        for (n, d) in u.iter().enumerate() {
            largest.consider(n, d);
        }
        self.observe_largest(largest, time);
    }

    /// Takes the largest displacement of the state at `time` into account,
    /// as found by the pass that made it: a new peak when it exceeds this
    /// one (the lowest node among equals, as [`DisplacementPeak::observe`]).
    #[inline]
    pub fn observe_largest(&mut self, largest: LargestDisplacement, time: f64) {
        if largest.squared_m2 > self.magnitude_m * self.magnitude_m {
            *self = DisplacementPeak {
                magnitude_m: largest.squared_m2.sqrt(),
                node: largest.node,
                time_s: time,
            };
        }
    }
}

/// The largest |u|^2 over some nodes of one state, and the lowest node
/// that has it: what each work item of the node pass finds as it writes
/// the new displacements, merged over the items ([`LargestDisplacement::merge`])
/// in any order to the same answer. Non-finite values are left out; none
/// found is 0 at node 0, never a peak.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LargestDisplacement {
    /// |u|^2, m^2.
    pub squared_m2: f64,
    /// The node's index.
    pub node: usize,
}

impl LargestDisplacement {
    /// Takes node `n`'s displacement `u` into account (nodes in ascending
    /// order: a later node must be strictly larger).
    #[inline(always)]
    pub fn consider(&mut self, n: usize, u: &[f64; 3]) {
        let squared = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
        if squared > self.squared_m2 && squared.is_finite() {
            *self = LargestDisplacement {
                squared_m2: squared,
                node: n,
            };
        }
    }

    /// The larger of two, the lower node among equals.
    #[inline]
    pub fn merge(self, other: LargestDisplacement) -> LargestDisplacement {
        let other_first = other.squared_m2 > self.squared_m2
            || (other.squared_m2 == self.squared_m2 && other.node < self.node);
        if other_first {
            other
        } else {
            self
        }
    }
}

/// Each muscle's largest von Mises strain and Cauchy von Mises stress
/// over the states a run went through, kept up to date by every step's
/// element pass on the CPU ([`MusclePeaks::observe_element`], the state at
/// the start of the step), and by the element outputs read at the frames
/// and, on the GPU, between blocks of steps ([`MusclePeaks::observe_outputs`]).
///
/// The element pass already holds F, J and the first Piola stress P of
/// each element. The measures themselves are dear beside it (the strain
/// needs the eigenvalues of C = F^T F and three logarithms; the stress
/// sigma = P F^T / J a product, a division and a square root), so each
/// element of a muscle is first compared by two cheap quantities, and the
/// measures are evaluated only where one says the element can exceed its
/// muscle's largest (rarely: a few elements near the largest, per step):
///
/// - the stress by the Kirchhoff stress tau = P F^T = J sigma: its
///   squared von Mises measure from its upper triangle (tau is symmetric)
///   against (J sigma_max)^2 ([`measures::kirchhoff_von_mises_squared`]);
/// - the strain by the isochoric invariant I1bar = J^(-2/3) tr C =
///   sum_i exp(2 e'_i) (e' the deviatoric logarithmic strains), which the
///   tissue's law has made already, and which is least, among the
///   deformations of a given von Mises strain e_eq, at equibiaxial stretch
///   (e' = (e_eq/2, e_eq/2, -e_eq)): I1bar >= T(e_eq) = 2 exp(e_eq) +
///   exp(-2 e_eq), T increasing. So where I1bar <= T(e_max), e_eq <= e_max
///   and the element is passed over.
///
/// Elements of the same set of muscles form a group, whose floors (the
/// least of its muscles' bounds) are what each of its elements is
/// compared with: one load each, whatever the number of muscles.
///
/// Both bounds are lowered by a margin ([`STRAIN_BOUND_MARGIN`],
/// [`STRESS_BOUND_MARGIN`]) far above the rounding of the quantities
/// compared, so an element passed over is below the largest by more than
/// any rounding, and the maxima are those of the measures of every element
/// at every step, as the frames' outputs compute them.
///
/// Non-negative floats order as their bits, so each maximum is an atomic
/// u64 updated with `fetch_max`: the threads of a pass share them, and
/// the result is the same whatever the threads and their order (a maximum
/// of the same values), so the stepping team agrees with the step loop to
/// the bit.
#[derive(Clone, Debug)]
pub struct MusclePeaks {
    /// Element e's group (the elements of the same muscles share one):
    /// an index into `groups`, or [`NO_MUSCLE`].
    group_of: Vec<u32>,
    groups: Vec<MuscleGroup>,
    /// Per muscle (in the order of `Model::muscle_sets`).
    muscles: Vec<MuscleMaximum>,
    /// Per muscle, the groups it is in.
    groups_of_muscle: Vec<Vec<u32>>,
}

/// The group of an element in no muscle.
const NO_MUSCLE: u32 = u32::MAX;

/// The elements of one set of muscles, and the least of those muscles'
/// bounds: what an element of the group is compared with first, one load
/// each whatever the number of its muscles.
#[derive(Debug)]
struct MuscleGroup {
    /// Indices into `MusclePeaks::muscles`.
    muscles: Vec<u32>,
    /// The least strain bound of the muscles, or less (bounds only rise:
    /// a floor read before a muscle's bound rose stays below it).
    strain_floor: AtomicU64,
    /// The least stress bound of the muscles, or less.
    stress_floor: AtomicU64,
}

/// One muscle's maxima and the bounds an element must exceed to be
/// evaluated, each an f64 as its bits.
#[derive(Debug)]
struct MuscleMaximum {
    /// The largest e_eq (dimensionless).
    strain: AtomicU64,
    /// (1 - [`STRAIN_BOUND_MARGIN`]) T(e_max): I1bar at most this, an
    /// element is passed over.
    strain_bound: AtomicU64,
    /// The largest von Mises Cauchy stress, Pa.
    stress: AtomicU64,
    /// (1 - [`STRESS_BOUND_MARGIN`]) sigma_max^2, Pa^2: the Kirchhoff
    /// measure over J^2 at most this, an element is passed over.
    stress_bound: AtomicU64,
}

/// The share by which the strain bound is lowered below T(e_max), so that
/// the rounding of e_eq (far smaller) can never make an element passed
/// over hold a larger e_eq than the muscle's: elements within about this
/// share of the bound are evaluated all the same.
pub const STRAIN_BOUND_MARGIN: f64 = 1e-9;

/// The share by which the stress bound is lowered below sigma_max^2: the
/// Kirchhoff measure from tau's upper triangle and J^2 times the frames'
/// measure of sigma differ by rounding only (tau is symmetric), some
/// 1e-10 of it even under a pressure a million times the deviatoric stress.
pub const STRESS_BOUND_MARGIN: f64 = 1e-6;

/// One muscle's maxima, as [`MusclePeaks::maxima`] reads them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MuscleMaxima {
    /// Largest von Mises logarithmic strain, dimensionless.
    pub von_mises_strain: f64,
    /// Largest von Mises Cauchy stress, Pa.
    pub von_mises_stress_pa: f64,
}

/// T(e) (1 - margin), T(e) = 2 exp(e) + exp(-2 e): the bound on I1bar of
/// [`MusclePeaks`] for a muscle whose largest strain is e.
fn strain_bound(e: f64) -> f64 {
    least_isochoric_i1(e) * (1.0 - STRAIN_BOUND_MARGIN)
}

/// sigma^2 (1 - margin): the bound on the Kirchhoff measure over J^2 for a
/// muscle whose largest stress is sigma, Pa^2.
fn stress_bound(sigma: f64) -> f64 {
    sigma * sigma * (1.0 - STRESS_BOUND_MARGIN)
}

/// The least isochoric invariant I1bar = J^(-2/3) tr(F^T F) of a
/// deformation whose von Mises logarithmic strain is `e_eq`
/// ([`measures::von_mises_strain`]): 2 exp(e_eq) + exp(-2 e_eq), that of
/// equibiaxial stretch.
pub fn least_isochoric_i1(e_eq: f64) -> f64 {
    2.0 * e_eq.exp() + (-2.0 * e_eq).exp()
}

impl MuscleMaximum {
    fn at_rest() -> MuscleMaximum {
        let bits = |x: f64| AtomicU64::new(x.to_bits());
        MuscleMaximum {
            strain: bits(0.0),
            strain_bound: bits(strain_bound(0.0)),
            stress: bits(0.0),
            stress_bound: bits(0.0),
        }
    }

    /// Takes a von Mises strain `e_eq` into account; whether it is a new
    /// largest.
    fn raise_strain(&self, e_eq: f64) -> bool {
        let raised = raise(&self.strain, e_eq);
        if raised {
            self.strain_bound
                .fetch_max(strain_bound(e_eq).to_bits(), Relaxed);
        }
        raised
    }

    /// Takes a von Mises stress `sigma` (Pa) into account; whether it is a
    /// new largest.
    fn raise_stress(&self, sigma: f64) -> bool {
        let raised = raise(&self.stress, sigma);
        if raised {
            self.stress_bound
                .fetch_max(stress_bound(sigma).to_bits(), Relaxed);
        }
        raised
    }
}

impl Clone for MuscleMaximum {
    fn clone(&self) -> MuscleMaximum {
        let copy = |a: &AtomicU64| AtomicU64::new(a.load(Relaxed));
        MuscleMaximum {
            strain: copy(&self.strain),
            strain_bound: copy(&self.strain_bound),
            stress: copy(&self.stress),
            stress_bound: copy(&self.stress_bound),
        }
    }
}

impl Clone for MuscleGroup {
    fn clone(&self) -> MuscleGroup {
        MuscleGroup {
            muscles: self.muscles.clone(),
            strain_floor: AtomicU64::new(self.strain_floor.load(Relaxed)),
            stress_floor: AtomicU64::new(self.stress_floor.load(Relaxed)),
        }
    }
}

impl MusclePeaks {
    /// At rest (every maximum 0), for `n_elements` elements and the
    /// muscles `muscle_sets` (each its element indices, as
    /// `Model::muscle_sets`).
    pub fn new<N>(n_elements: usize, muscle_sets: &[(N, Vec<u32>)]) -> MusclePeaks {
        let mut of_element: Vec<Vec<u32>> = vec![Vec::new(); n_elements];
        for (m, (_, elements)) in muscle_sets.iter().enumerate() {
            for &e in elements {
                if let Some(list) = of_element.get_mut(e as usize) {
                    if !list.contains(&(m as u32)) {
                        list.push(m as u32);
                    }
                }
            }
        }
        let rest = MuscleMaximum::at_rest();
        let mut index: std::collections::BTreeMap<Vec<u32>, u32> = Default::default();
        let mut groups: Vec<MuscleGroup> = Vec::new();
        let mut groups_of_muscle = vec![Vec::new(); muscle_sets.len()];
        let group_of = of_element
            .into_iter()
            .map(|muscles| {
                if muscles.is_empty() {
                    return NO_MUSCLE;
                }
                *index.entry(muscles.clone()).or_insert_with(|| {
                    let g = groups.len() as u32;
                    for &m in &muscles {
                        groups_of_muscle[m as usize].push(g);
                    }
                    groups.push(MuscleGroup {
                        muscles,
                        strain_floor: AtomicU64::new(rest.strain_bound.load(Relaxed)),
                        stress_floor: AtomicU64::new(rest.stress_bound.load(Relaxed)),
                    });
                    g
                })
            })
            .collect();
        MusclePeaks {
            group_of,
            groups,
            muscles: muscle_sets
                .iter()
                .map(|_| MuscleMaximum::at_rest())
                .collect(),
            groups_of_muscle,
        }
    }

    /// Takes element `e` at the deformation gradient `f` (J = `j` =
    /// det F > 0, I1bar = `i1bar`) under the first Piola stress `p` into
    /// account: the element pass's share of the tracking (see
    /// [`MusclePeaks`]). The common case, an element below its group's
    /// floors, costs the Kirchhoff measure and two comparisons.
    #[inline(never)]
    pub fn observe_element(&self, e: usize, f: &DMat3, j: f64, p: &DMat3, i1bar: f64) {
        self.observe_lanes::<f64>(e, &LaneMat3::from(*f), j, &LaneMat3::from(*p), i1bar);
    }

    /// [`MusclePeaks::observe_element`] of the elements `e0 .. e0 + W::N`
    /// of a register (lane i: element e0 + i): the Kirchhoff measure on all
    /// lanes at once, the comparisons lane by lane, each lane's decision
    /// and measures the one-element call's to the bit.
    #[inline(always)]
    pub fn observe_lanes<W: Wide>(
        &self,
        e0: usize,
        f: &LaneMat3<W>,
        j: W,
        p: &LaneMat3<W>,
        i1bar: W,
    ) {
        let tau2 = measures::kirchhoff_von_mises_squared_lanes(p, f).store();
        let (j, i1bar) = (j.store(), i1bar.store());
        for i in 0..W::N {
            let g = self.group_of[e0 + i];
            if g == NO_MUSCLE {
                continue;
            }
            let group = &self.groups[g as usize];
            let strain_floor = f64::from_bits(group.strain_floor.load(Relaxed));
            let stress_floor = f64::from_bits(group.stress_floor.load(Relaxed));
            if i1bar[i] > strain_floor || tau2[i] > stress_floor * (j[i] * j[i]) {
                let (fl, pl) = (f.lanes(), p.lanes());
                self.evaluate_element(group, &fl[i], j[i], &pl[i], i1bar[i], tau2[i]);
            }
        }
    }

    /// The measures of an element of `group` that may exceed one of its
    /// muscles' largest, taken into those it exceeds.
    #[cold]
    #[inline(never)]
    fn evaluate_element(
        &self,
        group: &MuscleGroup,
        f: &DMat3,
        j: f64,
        p: &DMat3,
        i1bar: f64,
        tau2: f64,
    ) {
        let j2 = j * j;
        let (mut strain, mut stress) = (None, None);
        for &m in &group.muscles {
            let k = &self.muscles[m as usize];
            let mut raised = false;
            if i1bar > f64::from_bits(k.strain_bound.load(Relaxed)) {
                let e_eq = *strain.get_or_insert_with(|| measures::von_mises_strain(*f));
                raised |= k.raise_strain(e_eq);
            }
            if tau2 > f64::from_bits(k.stress_bound.load(Relaxed)) * j2 {
                let sigma = || measures::von_mises_stress(measures::cauchy_with_det(*p, *f, j));
                raised |= k.raise_stress(*stress.get_or_insert_with(sigma));
            }
            if raised {
                self.raise_floors(m);
            }
        }
    }

    /// Raises the floors of the groups of muscle `m` to the least bounds
    /// of their muscles, as they stand.
    #[cold]
    fn raise_floors(&self, m: u32) {
        for &g in &self.groups_of_muscle[m as usize] {
            let group = &self.groups[g as usize];
            let (mut strain, mut stress) = (f64::INFINITY, f64::INFINITY);
            for &n in &group.muscles {
                let k = &self.muscles[n as usize];
                strain = strain.min(f64::from_bits(k.strain_bound.load(Relaxed)));
                stress = stress.min(f64::from_bits(k.stress_bound.load(Relaxed)));
            }
            group.strain_floor.fetch_max(strain.to_bits(), Relaxed);
            group.stress_floor.fetch_max(stress.to_bits(), Relaxed);
        }
    }

    /// Takes the element outputs `outputs` of one state into account (the
    /// frames' on the CPU; on the GPU, the state between two blocks of
    /// steps). An inverted element's (NaN) stress is no maximum.
    pub fn observe_outputs(&self, outputs: &[ElementOutput]) {
        for (o, &g) in outputs.iter().zip(&self.group_of) {
            if g == NO_MUSCLE {
                continue;
            }
            for &m in &self.groups[g as usize].muscles {
                let k = &self.muscles[m as usize];
                let raised = k.raise_strain(o.von_mises_strain);
                if k.raise_stress(o.von_mises_stress) || raised {
                    self.raise_floors(m);
                }
            }
        }
    }

    /// Each muscle's maxima so far, in the order of the muscle sets given
    /// to [`MusclePeaks::new`].
    pub fn maxima(&self) -> Vec<MuscleMaxima> {
        self.muscles
            .iter()
            .map(|k| MuscleMaxima {
                von_mises_strain: f64::from_bits(k.strain.load(Relaxed)),
                von_mises_stress_pa: f64::from_bits(k.stress.load(Relaxed)),
            })
            .collect()
    }
}

/// Raises the maximum `max` (f64 bits, >= 0) to `value` when that is
/// larger and finite; whether it did.
#[inline(always)]
fn raise(max: &AtomicU64, value: f64) -> bool {
    if value.is_finite() && value > f64::from_bits(max.load(Relaxed)) {
        max.fetch_max(value.to_bits(), Relaxed);
        true
    } else {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::{least_isochoric_i1, DisplacementPeak, LargestDisplacement, MusclePeaks};
    use crate::terms::measures;
    use glam::{DMat3, DVec3};

    /// A deformation gradient near I, its entries spread by `spread`,
    /// from a xorshift stream.
    fn gradient(state: &mut u64, spread: f64) -> DMat3 {
        let mut next = || {
            *state ^= *state << 13;
            *state ^= *state >> 7;
            *state ^= *state << 17;
            (*state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let mut col = || DVec3::new(next(), next(), next()) * spread;
        DMat3::IDENTITY + DMat3::from_cols(col(), col(), col())
    }

    #[test]
    fn the_isochoric_invariant_bounds_the_von_mises_strain_and_equibiaxial_stretch_meets_it() {
        let mut state = 0x2545_f491_4f6c_dd1d;
        let mut checked = 0;
        for k in 0..20_000 {
            let f = gradient(&mut state, [0.01, 0.1, 0.5][k % 3]);
            let j = f.determinant();
            if j <= 0.05 {
                continue;
            }
            let i1bar = crate::element::trace_ftf(f) * j.powf(-2.0 / 3.0);
            let e = measures::von_mises_strain(f);
            assert!(
                i1bar >= least_isochoric_i1(e) * (1.0 - 1e-12),
                "{f:?}: I1bar {i1bar} < T({e}) = {}",
                least_isochoric_i1(e)
            );
            checked += 1;
        }
        assert!(checked > 15_000, "{checked}");
        // Equibiaxial stretch (uniaxial compression) is the least.
        for l in [1.01, 1.2, 2.0] {
            let f = DMat3::from_diagonal(DVec3::new(l, l, 1.0 / (l * l)));
            let e = measures::von_mises_strain(f);
            let i1bar = crate::element::trace_ftf(f);
            assert!((i1bar - least_isochoric_i1(e)).abs() < 1e-12 * i1bar, "{l}");
        }
    }

    /// The tracked maxima equal the largest measures of every element
    /// observed, element by element, whatever the elements passed over by
    /// the strain bound; an element in two muscles counts in both, one in
    /// none in neither, and a NaN stress is no maximum.
    #[test]
    fn muscle_peaks_are_the_largest_measures_of_their_elements() {
        let sets = vec![("a", vec![0, 1, 2]), ("b", vec![2, 3])];
        let peaks = MusclePeaks::new(5, &sets);
        let mut brute = [[0.0f64; 2]; 2];
        let mut state = 0x9e37_79b9_7f4a_7c15;
        for step in 0..400 {
            let spread = 0.002 * (1.0 + (step as f64 * 0.05).sin());
            for e in 0..5 {
                let f = gradient(&mut state, spread);
                let j = f.determinant();
                // A stress of the element's own, P = F S with S symmetric
                // (as every term's: tau = P F^T is symmetric).
                let g = gradient(&mut state, 0.1);
                let p = f * ((g + g.transpose()) * 10.0 + (f.transpose() * f) * 3.0e3);
                let i1bar = crate::element::trace_ftf(f) * j.powf(-2.0 / 3.0);
                peaks.observe_element(e, &f, j, &p, i1bar);
                let strain = measures::von_mises_strain(f);
                let stress = measures::von_mises_stress(measures::cauchy(p, f));
                for (m, (_, elements)) in sets.iter().enumerate() {
                    if elements.contains(&(e as u32)) {
                        brute[m][0] = brute[m][0].max(strain);
                        brute[m][1] = brute[m][1].max(stress);
                    }
                }
            }
        }
        let maxima = peaks.maxima();
        for m in 0..2 {
            assert_eq!(maxima[m].von_mises_strain, brute[m][0], "muscle {m} strain");
            assert_eq!(
                maxima[m].von_mises_stress_pa, brute[m][1],
                "muscle {m} stress"
            );
        }
        assert!(maxima[0].von_mises_strain > 0.0 && maxima[1].von_mises_stress_pa > 0.0);
        // Outputs read at a frame: a larger value raises, a NaN does not.
        let mut outputs = vec![Default::default(); 5];
        outputs[3] = crate::backend::cpu::passes::element_outputs::ElementOutput {
            von_mises_strain: 2.0 * brute[1][0],
            von_mises_stress: f64::NAN,
            ..Default::default()
        };
        peaks.observe_outputs(&outputs);
        let after = peaks.maxima();
        assert_eq!(after[1].von_mises_strain, 2.0 * brute[1][0]);
        assert_eq!(after[1].von_mises_stress_pa, brute[1][1]);
        assert_eq!(after[0], maxima[0]);
        let copy = peaks.clone();
        assert_eq!(copy.maxima(), after);
    }

    /// The items of a pass merged in any order give what one scan of the
    /// state finds: the largest, the lowest node among equals.
    #[test]
    fn the_largest_of_a_state_merges_to_that_of_one_scan() {
        let u = [
            [1e-3, 0.0, 0.0],
            [0.0, 3e-3, 0.0],
            [f64::NAN, 0.0, 0.0],
            [0.0, -3e-3, 0.0],
            [2e-3, 0.0, 0.0],
            [f64::INFINITY, 0.0, 0.0],
        ];
        let mut scanned = DisplacementPeak::default();
        scanned.observe(&u, 0.5);
        assert_eq!((scanned.node, scanned.time_s), (1, 0.5));
        for split in 0..=u.len() {
            let item = |lo: usize, hi: usize| {
                let mut l = LargestDisplacement::default();
                for (n, d) in u.iter().enumerate().take(hi).skip(lo) {
                    l.consider(n, d);
                }
                l
            };
            let (a, b) = (item(0, split), item(split, u.len()));
            for merged in [a.merge(b), b.merge(a)] {
                let mut peak = DisplacementPeak::default();
                peak.observe_largest(merged, 0.5);
                assert_eq!(peak, scanned, "split at {split}");
            }
        }
    }

    #[test]
    fn a_peak_is_the_largest_magnitude_seen_and_keeps_its_time() {
        let mut peak = DisplacementPeak::default();
        peak.observe(&[[0.0, 0.0, 0.0], [3e-3, 4e-3, 0.0]], 0.1);
        peak.observe(&[[1e-3, 0.0, 0.0], [0.0, 0.0, 2e-3]], 0.2);
        assert_eq!(peak.node, 1);
        assert_eq!(peak.time_s, 0.1);
        assert!((peak.magnitude_m - 5e-3).abs() < 1e-15);
        peak.observe(&[[f64::NAN, 0.0, 0.0], [0.0, 6e-3, 0.0]], 0.3);
        assert_eq!((peak.node, peak.time_s), (1, 0.3));
        peak.observe(&[[f64::INFINITY, 0.0, 0.0], [0.0, 0.0, 0.0]], 0.4);
        assert_eq!(peak.time_s, 0.3);
    }
}
