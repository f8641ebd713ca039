//! What a run reports, whichever backend ran it: the energies of a state,
//! the statistics of the time step and the largest displacement reached.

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

#[cfg(test)]
mod tests {
    use super::DisplacementPeak;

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
