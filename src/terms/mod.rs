//! The physics terms: each law of the model in one module, with its
//! parameters (`params::parameters!`: unit, range, default and source) and
//! its f64 law, beside its f32 WGSL twin `shaders/terms/<term>.wgsl`.
//!
//! - [`yeoh`]: the isochoric passive tissue, Yeoh with a Mooney C01 term
//!   (Gerard et al. 2005; the chapter, section 2);
//! - [`ogden`]: an Ogden law of the principal stretches, beside or in
//!   place of Yeoh's (tension-compression asymmetry; Budday et al. 2017);
//! - [`volumetric`]: the volumetric penalty kappa/2 (ln J)^2;
//! - [`anisotropy`]: the tissue's passive fibre reinforcement, the
//!   muscle's passive fibre law along a declared direction;
//! - [`fibre`]: the Hill-type fibre with its series elastic element
//!   (Blemker, Pinsky & Delp 2005; Nazari et al. 2013);
//! - [`prony`]: finite-strain viscoelasticity, a Prony series on the
//!   isochoric stress (Simo 1987, Holzapfel 2000);
//! - [`hourglass`]: the hourglass control of the one-point hexahedron;
//! - [`contact`]: penalty contact and Coulomb friction with rigid obstacles;
//! - [`anchors`]: the external origins of the extrinsic muscles (styloid);
//! - [`activation`]: activation curves and the excitation-activation
//!   dynamics;
//! - [`measures`]: the stress and strain measures of the outputs.
//!
//! The passes (`src/backend/cpu/passes/` and `shaders/passes/`) call
//! these laws; a term has no knowledge of the model or of a backend.

pub mod activation;
pub mod anchors;
pub mod anisotropy;
pub mod contact;
pub mod fibre;
pub mod hourglass;
pub mod measures;
pub mod ogden;
pub mod prony;
pub mod volumetric;
pub mod yeoh;

/// Every term, by module name: each has `src/terms/<name>.rs` (or
/// `<name>/mod.rs`) and `shaders/terms/<name>.wgsl` (checked by a test).
pub const TERMS: [&str; 11] = [
    "activation",
    "anchors",
    "anisotropy",
    "contact",
    "fibre",
    "hourglass",
    "measures",
    "ogden",
    "prony",
    "volumetric",
    "yeoh",
];
