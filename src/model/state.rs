//! What a run reports, whichever backend ran it: the energies of a state
//! and the statistics of the time step.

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
