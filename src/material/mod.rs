//! Constitutive laws, in f64, as pure functions of the deformation.
//!
//! - [`yeoh`]: the uncoupled Yeoh law of the passive tissue with its
//!   volumetric penalty (Gerard et al. 2005; the chapter, section 2).
//! - [`muscle`]: the Hill-type transversely isotropic fibre stress
//!   (Blemker, Pinsky & Delp 2005; Nazari et al. 2013).
//! - [`viscoelastic`]: a finite-strain Prony series on the isochoric stress
//!   (Simo 1987, Holzapfel 2000), optional, with per-element internal variables.
//! - [`measures`]: Cauchy stress, von Mises stress and strain for output.
//!
//! Parameters are plain structs with units in their names; every one has a
//! documented default with its source and a valid range checked by
//! `validate`, which names the parameter.

pub mod measures;
pub mod muscle;
pub mod viscoelastic;
pub mod yeoh;

pub use muscle::MuscleParams;
pub use viscoelastic::PronySeries;
pub use yeoh::TissueParams;

/// A parameter outside its valid range.
#[derive(Debug, thiserror::Error)]
pub enum MaterialError {
    #[error("material parameter '{name}' = {value} is out of range: {rule}")]
    OutOfRange {
        name: &'static str,
        value: f64,
        rule: &'static str,
    },
}

/// Checks `lo <= value <= hi` (and finiteness), naming the parameter.
pub(crate) fn check_range(
    name: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
    rule: &'static str,
) -> Result<(), MaterialError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(MaterialError::OutOfRange { name, value, rule })
    }
}
