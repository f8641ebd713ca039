//! What a run reports, whichever backend ran it: the energies of a state,
//! the statistics of the time step, the largest displacement reached and
//! each muscle's largest von Mises strain and stress.

use crate::backend::cpu::passes::element_outputs::ElementOutput;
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

/// The largest nodal displacement |u| a run has reached, and where and
/// when: kept up to date as the run goes (after every step on the CPU),
/// not read off the frames, so that it does not depend on how often frames
/// are written, and a run that fails reports what it reached before.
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
        let mut largest = self.magnitude_m * self.magnitude_m;
        let mut at = None;
        for (n, d) in u.iter().enumerate() {
            let squared = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            if squared > largest && squared.is_finite() {
                largest = squared;
                at = Some(n);
            }
        }
        if let Some(n) = at {
            *self = DisplacementPeak {
                magnitude_m: largest.sqrt(),
                node: n,
                time_s: time,
            };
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
/// each element; what the maxima add to it per element of a muscle is:
///
/// - the stress: sigma = P F^T / J and its squared von Mises measure
///   (3/2 s:s), compared with the square of the muscle's largest (the
///   root is taken only for a new largest);
/// - the strain: the von Mises logarithmic strain e_eq needs the
///   eigenvalues of C = F^T F and three logarithms, too dear for every
///   element at every step. It is evaluated only where it can exceed the
///   muscle's largest e_max: the isochoric invariant
///   I1bar = J^(-2/3) tr C = sum_i exp(2 e'_i) (e' the deviatoric
///   logarithmic strains) is least, among the deformations of a given
///   e_eq, at equibiaxial stretch (e' = (e_eq/2, e_eq/2, -e_eq)):
///   I1bar >= T(e_eq) = 2 exp(e_eq) + exp(-2 e_eq), T increasing. So where
///   I1bar <= T(e_max), that is (tr C)^3 <= T(e_max)^3 J^2 (no root, no
///   logarithm), e_eq <= e_max and the element is passed over.
///
/// Non-negative floats order as their bits, so each maximum is an atomic
/// u64 updated with `fetch_max`: the threads of a pass share them, and
/// the result is the same whatever the threads and their order (a maximum
/// of the same values), so the stepping team agrees with the step loop to
/// the bit.
#[derive(Debug)]
pub struct MusclePeaks {
    /// Element e's muscles (indices into `Model::muscle_sets`):
    /// `members[offsets[e]..offsets[e + 1]]`.
    offsets: Vec<u32>,
    members: Vec<u32>,
    /// Per muscle, as f64 bits: the largest e_eq (dimensionless).
    strain: Vec<AtomicU64>,
    /// Per muscle, as f64 bits: (1 - [`STRAIN_BOUND_MARGIN`]) T(e_max)^3,
    /// the bound on (tr C)^3 / J^2 under which an element is passed over.
    strain_bound: Vec<AtomicU64>,
    /// Per muscle, as f64 bits: the largest von Mises stress, Pa.
    stress: Vec<AtomicU64>,
}

/// The share by which the strain bound is lowered below T(e_max)^3, so that
/// the rounding of e_eq (far smaller) can never make an element passed
/// over hold a larger e_eq than the muscle's: elements within about this
/// share of the bound are evaluated all the same.
pub const STRAIN_BOUND_MARGIN: f64 = 1e-9;

/// One muscle's maxima, as [`MusclePeaks::maxima`] reads them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MuscleMaxima {
    /// Largest von Mises logarithmic strain, dimensionless.
    pub von_mises_strain: f64,
    /// Largest von Mises Cauchy stress, Pa.
    pub von_mises_stress_pa: f64,
}

/// T(e)^3 (1 - margin), T(e) = 2 exp(e) + exp(-2 e): the bound on
/// (tr C)^3 / J^2 of [`MusclePeaks`] for a muscle whose largest strain is e.
fn strain_bound(e: f64) -> f64 {
    let t = least_isochoric_i1(e);
    t * t * t * (1.0 - STRAIN_BOUND_MARGIN)
}

/// The least isochoric invariant I1bar = J^(-2/3) tr(F^T F) of a
/// deformation whose von Mises logarithmic strain is `e_eq`
/// ([`measures::von_mises_strain`]): 2 exp(e_eq) + exp(-2 e_eq), that of
/// equibiaxial stretch.
pub fn least_isochoric_i1(e_eq: f64) -> f64 {
    2.0 * e_eq.exp() + (-2.0 * e_eq).exp()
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
        let mut offsets = Vec::with_capacity(n_elements + 1);
        offsets.push(0);
        let mut members = Vec::new();
        for list in of_element {
            members.extend(list);
            offsets.push(members.len() as u32);
        }
        let n = muscle_sets.len();
        let atomics = |x: f64| (0..n).map(|_| AtomicU64::new(x.to_bits())).collect();
        MusclePeaks {
            offsets,
            members,
            strain: atomics(0.0),
            strain_bound: atomics(strain_bound(0.0)),
            stress: atomics(0.0),
        }
    }

    /// The muscles of element `e`.
    #[inline(always)]
    fn muscles_of(&self, e: usize) -> &[u32] {
        &self.members[self.offsets[e] as usize..self.offsets[e + 1] as usize]
    }

    /// Takes element `e` at the deformation gradient `f` (J = `j` =
    /// det F > 0) under the first Piola stress `p` into account: the
    /// element pass's share of the tracking (see [`MusclePeaks`]).
    #[inline(always)]
    pub fn observe_element(&self, e: usize, f: DMat3, j: f64, p: DMat3) {
        let muscles = self.muscles_of(e);
        if muscles.is_empty() {
            return;
        }
        let sigma = measures::cauchy_with_det(p, f, j);
        let stress_squared = measures::von_mises_stress_squared(sigma);
        let tr_c = crate::element::trace_ftf(f);
        let (tr_c3, j2) = (tr_c * tr_c * tr_c, j * j);
        let mut strain = None;
        for &m in muscles {
            let m = m as usize;
            let largest = f64::from_bits(self.stress[m].load(Relaxed));
            if stress_squared > largest * largest {
                raise(&self.stress[m], stress_squared.max(0.0).sqrt());
            }
            if tr_c3 > f64::from_bits(self.strain_bound[m].load(Relaxed)) * j2 {
                let e_eq = *strain.get_or_insert_with(|| measures::von_mises_strain(f));
                if raise(&self.strain[m], e_eq) {
                    self.strain_bound[m].fetch_max(strain_bound(e_eq).to_bits(), Relaxed);
                }
            }
        }
    }

    /// Takes the element outputs `outputs` of one state into account (the
    /// frames' on the CPU; on the GPU, the state between two blocks of
    /// steps). An inverted element's (NaN) stress is no maximum.
    pub fn observe_outputs(&self, outputs: &[ElementOutput]) {
        for (e, o) in outputs.iter().enumerate().take(self.offsets.len() - 1) {
            for &m in self.muscles_of(e) {
                let m = m as usize;
                raise(&self.stress[m], o.von_mises_stress);
                if raise(&self.strain[m], o.von_mises_strain) {
                    self.strain_bound[m]
                        .fetch_max(strain_bound(o.von_mises_strain).to_bits(), Relaxed);
                }
            }
        }
    }

    /// Each muscle's maxima so far, in the order of the muscle sets given
    /// to [`MusclePeaks::new`].
    pub fn maxima(&self) -> Vec<MuscleMaxima> {
        self.strain
            .iter()
            .zip(&self.stress)
            .map(|(strain, stress)| MuscleMaxima {
                von_mises_strain: f64::from_bits(strain.load(Relaxed)),
                von_mises_stress_pa: f64::from_bits(stress.load(Relaxed)),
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

impl Clone for MusclePeaks {
    fn clone(&self) -> MusclePeaks {
        let copy = |v: &[AtomicU64]| v.iter().map(|a| AtomicU64::new(a.load(Relaxed))).collect();
        MusclePeaks {
            offsets: self.offsets.clone(),
            members: self.members.clone(),
            strain: copy(&self.strain),
            strain_bound: copy(&self.strain_bound),
            stress: copy(&self.stress),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{least_isochoric_i1, DisplacementPeak, MusclePeaks};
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
                // A stress of the element's own, not symmetric.
                let p = (f - DMat3::IDENTITY) * 3.0e3 + gradient(&mut state, 0.1) * 10.0;
                peaks.observe_element(e, f, j, p);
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
