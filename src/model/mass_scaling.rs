//! Selective mass scaling: mass added to the nodes of the elements whose
//! critical step is below a target, so that theirs reaches it and the whole
//! mesh steps at the target instead of at the pace of its smallest
//! elements.
//!
//! This is the element-selective form of conventional mass scaling, as
//! LS-DYNA applies it with a negative DT2MS (`*CONTROL_TIMESTEP`: "mass is
//! added only to those elements whose time step would otherwise be less
//! than TSSFAC |DT2MS|"), on the lumped (diagonal) mass. It is not the
//! non-diagonal selective mass scaling of Olovsson, Simonsson & Unosson
//! (2005, "Selective mass scaling for explicit finite element analyses",
//! Int. J. Numer. Meth. Engng 63: 1436-1445), which adds mass to the high
//! frequencies only and leaves rigid translation untouched; that one needs
//! a mass matrix that the node pass would have to invert. Here the added
//! mass is real mass to every term: it has inertia, it is damped with the
//! rest (C = alpha M), it weighs under gravity, and it stiffens the
//! contact penalty, which scales with the node's mass.
//!
//! # The scaling
//!
//! With [`TimeStepParams::mass_scaling_dt_s`] = dt_target, element e of
//! critical step dt_e (at the reference shape with every channel at the
//! largest activation of the run, the conditions of its first step,
//! [`super::critical_step`]) and the step's safety factor S, an element
//! with S dt_e < dt_target gets the density
//!
//! rho_e = rho (dt_target / (S dt_e))^2,
//!
//! since dt_e scales as sqrt(rho_e) (dt = 2 / omega, omega^2 = 8 c^2 sum
//! |b_a|^2, c^2 = M / rho_e). Its added mass (rho_e - rho) V_e goes to its
//! eight nodes, an eighth each, as its own mass does, and the element's
//! critical step is computed with rho_e from then on, on both backends
//! ([`super::Model::mass_scale`]), which Irons' theorem needs: each
//! element's mass matrix is its share of the lumped masses.
//!
//! The run's first step is then dt_target (when any element was below it).
//! Later steps follow the elements' critical steps as the tongue deforms
//! and its muscles' activations change (each at its own level then), as
//! without scaling.
//!
//! The added mass is refused above [`TimeStepParams::mass_scaling_cap`] of
//! the model's mass unless [`TimeStepParams::mass_scaling_above_cap`] asks
//! for it: a few per cent moves the dynamics (the added inertia is where the
//! elements are smallest), and a large amount means that the target is not
//! one the mesh can step at.
//!
//! [`TimeStepParams::mass_scaling_dt_s`]: super::TimeStepParams
//! [`TimeStepParams::mass_scaling_cap`]: super::TimeStepParams
//! [`TimeStepParams::mass_scaling_above_cap`]: super::TimeStepParams

use super::critical_step::element_step_terms;
use super::{Model, SolverError};
use crate::muscle_names::MuscleName;

/// What mass scaling added to a model.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MassScaling {
    /// The target step, s.
    pub target_dt_s: f64,
    /// The smallest step S dt_e of the elements before scaling, s.
    pub smallest_step_before_s: f64,
    /// The model's mass before scaling, kg.
    pub mass_kg: f64,
    /// The mass added, kg.
    pub added_kg: f64,
    /// `added_kg / mass_kg`.
    pub added_fraction: f64,
    /// How many elements had mass added.
    pub elements: usize,
    /// The largest density factor rho_e / rho.
    pub largest_scale: f64,
    /// Per muscle set of the mesh: the mass added to its elements (an
    /// element in two sets counts in both).
    pub muscles: Vec<MuscleMassScaling>,
}

/// The mass that scaling added to one muscle set's elements.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MuscleMassScaling {
    pub muscle: String,
    /// Mass added to the set's elements, kg.
    pub added_kg: f64,
    /// `added_kg` over the set's own mass.
    pub added_fraction: f64,
    /// How many of its elements had mass added.
    pub elements: usize,
}

/// Why mass scaling was refused: the mass it would add is above the cap.
pub(crate) fn above_cap(s: &MassScaling, cap: f64) -> SolverError {
    SolverError::Config(format!(
        "[solver.time_step] mass_scaling_dt_s = {:.3e} s would add {:.3} g to {} elements, \
         {:.2}% of the model's {:.2} g (the smallest step is {:.3e} s), above mass_scaling_cap = {} \
         ({}%); set mass_scaling_above_cap = true to accept it, or aim at a smaller step",
        s.target_dt_s,
        1e3 * s.added_kg,
        s.elements,
        100.0 * s.added_fraction,
        1e3 * s.mass_kg,
        s.smallest_step_before_s,
        cap,
        100.0 * cap
    ))
}

impl Model {
    /// Adds the mass of selective mass scaling to a model whose
    /// [`Model::mass_scale`] is still 1 everywhere (see the module's
    /// documentation), and returns what it added.
    pub(crate) fn scale_masses(&mut self, target_dt_s: f64) -> MassScaling {
        let safety = self.time_step.safety;
        // The conditions of the run's first step: every channel at the
        // largest activation the run reaches.
        let activation = vec![self.max_activation(); self.channels.len()];
        let rest = vec![[0.0; 3]; self.n_nodes];
        let rho = self.tissue.mass.density_kg_m3;
        let mass_kg = self.total_mass();
        let mut added = vec![0.0; self.n_elements];
        let mut smallest = f64::INFINITY;
        let mut largest_scale = 1.0f64;
        for (e, added_e) in added.iter_mut().enumerate() {
            // An element inverted at rest cannot be: the mesh was validated.
            let Some(terms) = element_step_terms(self, e, &rest, &activation) else {
                continue;
            };
            let step = safety * terms.critical_step_s();
            smallest = smallest.min(step);
            if step < target_dt_s {
                let ratio = target_dt_s / step;
                let scale = ratio * ratio;
                self.mass_scale[e] = scale;
                largest_scale = largest_scale.max(scale);
                *added_e = (scale - 1.0) * rho * self.volumes[e];
                for &n in &self.elements[e] {
                    self.mass[n as usize] += 0.125 * *added_e;
                }
            }
        }
        let added_kg: f64 = added.iter().sum();
        let muscles = self
            .muscle_sets
            .iter()
            .map(|(name, elements): &(MuscleName, Vec<u32>)| {
                let own: f64 = elements
                    .iter()
                    .map(|&e| rho * self.volumes[e as usize])
                    .sum();
                let add: f64 = elements.iter().map(|&e| added[e as usize]).sum();
                MuscleMassScaling {
                    muscle: name.to_string(),
                    added_kg: add,
                    added_fraction: if own > 0.0 { add / own } else { 0.0 },
                    elements: elements
                        .iter()
                        .filter(|&&e| added[e as usize] > 0.0)
                        .count(),
                }
            })
            .collect();
        MassScaling {
            target_dt_s,
            smallest_step_before_s: smallest,
            mass_kg,
            added_kg,
            added_fraction: added_kg / mass_kg,
            elements: added.iter().filter(|&&a| a > 0.0).count(),
            largest_scale,
            muscles,
        }
    }
}
