//! Forward models: the predicted measurement of a dataset for a parameter set.
//!
//! - `uniaxial`, `equibiaxial`, `pure_shear`, `shear`: the homogeneous
//!   deformation of the same 3D material law the element uses
//!   ([`TissueParams::first_piola`] plus the Prony recursion of
//!   [`prony::update`]), integrated along the data's piecewise-linear time
//!   history with sub-steps. In the stretch tests ([`StretchTest`]: uniaxial
//!   F = diag(l, x, x), equibiaxial diag(l, l, x), pure shear diag(l, 1, x))
//!   the free stretch x is solved at every sub-step so that the total stress
//!   of its axis (viscous part included) vanishes: it is one hexahedron of
//!   the solver without inertia. `tests/calibrate.rs` checks the uniaxial
//!   one against the solver (a frictionless block compressed and held) to
//!   0.5%. Without a declared bulk modulus they are exactly incompressible
//!   instead: x = l^-1/2, l^-2, 1/l, the pressure from the vanishing stress
//!   of the free axis ([`stretch_test_incompressible`],
//!   [`shear_incompressible`]).
//! - `compression`, `indentation`: glossa's explicit solver on a quarter
//!   mesh of the specimen (symmetry planes x = 0, y = 0), the plate or punch
//!   driven by the measured displacement through a
//!   [`ProgressHistory`]. The response is quasi-static: the data's time is
//!   mapped to solver time by one factor s (chosen so that the fastest
//!   strain rate takes well over the specimen's lowest period per percent of
//!   strain: 600 periods per unit strain) and the relaxation times are scaled by the same s, which
//!   leaves the inertia-free response unchanged. Damping is twice the lowest
//!   angular frequency (critical for that mode).
//!
//! A history that does not start undeformed is preceded by a linear ramp
//! from the undeformed state at the first interval's rate.

use super::experiment::{Dataset, Kind, Measured, Plates, Specimen};
use crate::backend::cpu::Simulation;
use crate::model::boundary::{ProgressHistory, RigidMotion};
use crate::model::{FibreDirection, Model, ModelConfig, SolverParams, TissueParams};
use crate::terms::prony::{self, HISTORY_STRIDE};
use glam::{DMat3, DVec3};
use std::collections::BTreeMap;

/// The material and boundary parameters of one forward evaluation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Physical {
    pub tissue: TissueParams,
    /// Coulomb friction coefficient of plates and indenters.
    pub friction: f64,
    /// Whether the tissue is exactly incompressible in the homogeneous
    /// kinds (J = 1, the pressure a Lagrange multiplier), its bulk modulus
    /// then serving the solver kinds only. False: the homogeneous kinds
    /// take the tissue's bulk modulus as it is.
    pub incompressible: bool,
}

/// The least ratio of the bulk modulus to the small-strain shear modulus
/// of a nearly incompressible tissue: kappa >= 1000 mu (Poisson's ratio
/// >= 0.4995). A fixed kappa is nearly incompressible only for a tissue
/// soft enough; this ratio holds for any stiffness.
pub const INCOMPRESSIBLE_BULK_RATIO: f64 = 1000.0;

/// Builds the physical parameters from named values: registry names
/// ([`crate::params`]; missing names take their defaults: no Prony terms,
/// no friction). A value outside its parameter's range is refused.
///
/// Without a `bulk_modulus` the tissue is incompressible: exactly in the
/// homogeneous kinds, and in the solver kinds with the bulk modulus tied to
/// the shear modulus, the registry's default or
/// [`INCOMPRESSIBLE_BULK_RATIO`] mu, whichever is stiffer.
pub fn physical(values: &BTreeMap<String, f64>) -> Result<Physical, String> {
    let mut config = ModelConfig::default();
    for (k, &v) in values {
        config.set_param(k, v).map_err(|e| e.to_string())?;
    }
    let incompressible = !values.contains_key("bulk_modulus")
        && !values.contains_key("bulk_modulus_pa")
        && !values.contains_key("material.bulk_modulus_pa");
    let mut tissue = config.tissue;
    if incompressible {
        let tied = INCOMPRESSIBLE_BULK_RATIO * tissue.shear_modulus_pa();
        tissue.volumetric.bulk_modulus_pa = tissue.volumetric.bulk_modulus_pa.max(tied);
    }
    Ok(Physical {
        tissue,
        friction: config.contact.friction_coefficient,
        incompressible,
    })
}

/// The predicted measured quantity at every sample of `ds`.
///
/// The homogeneous kinds bound the strain to the data's: their law need
/// not be stable beyond it (the calibration checks it over the data's
/// range, [`super::stability`]); the solver kinds need a law stable at
/// every strain.
pub fn predict(p: &Physical, ds: &Dataset) -> Result<Vec<f64>, String> {
    if ds.kind.homogeneous() {
        p.tissue
            .validate_at_bounded_strain()
            .map_err(|e| e.to_string())?;
    } else {
        p.tissue.validate().map_err(|e| e.to_string())?;
    }
    let fibre = reinforcement_direction(p, ds)?;
    let stretched = |test: StretchTest| -> Result<Vec<f64>, String> {
        Ok(if p.incompressible {
            stretch_test_incompressible_along(
                test,
                &p.tissue,
                fibre,
                &ds.time_s,
                &ds.drive,
                ds.measured,
            )
        } else {
            stretch_test_along(test, &p.tissue, fibre, &ds.time_s, &ds.drive, ds.measured)
        })
    };
    match ds.kind {
        Kind::Uniaxial => stretched(StretchTest::Uniaxial),
        Kind::Equibiaxial => stretched(StretchTest::Equibiaxial),
        Kind::PureShear => stretched(StretchTest::PureShear),
        Kind::Shear => Ok(shear_along(
            &p.tissue,
            fibre,
            p.incompressible,
            &ds.time_s,
            &ds.drive,
        )),
        Kind::Compression | Kind::Indentation => solver(p, ds),
    }
}

/// The fibre direction of the tissue's reinforcement in dataset `ds` (in
/// the frame of its kind, [`Dataset::fibre`]): None for an isotropic
/// tissue; an anisotropic one needs every dataset to declare it.
fn reinforcement_direction(p: &Physical, ds: &Dataset) -> Result<Option<DVec3>, String> {
    if !p.tissue.anisotropy.is_active() {
        return Ok(None);
    }
    match ds.fibre {
        Some(a) => Ok(Some(DVec3::from_array(a))),
        None => Err(format!(
            "dataset {} declares no fibre direction (fibre = \"along\" | \"across\" | [x, y, z]), but the tissue is anisotropic (fibre_stiffness > 0)",
            ds.name
        )),
    }
}

/// The history with a ramp from the undeformed state prepended when needed.
fn with_start(t: &[f64], d: &[f64], rest: f64) -> (Vec<f64>, Vec<f64>, usize) {
    let (mut tt, mut dd) = (t.to_vec(), d.to_vec());
    if (d[0] - rest).abs() > 1e-12 {
        let rate = (d[1] - d[0]) / (t[1] - t[0]);
        let lead = if rate.abs() > 0.0 && (d[0] - rest) / rate > 0.0 {
            (d[0] - rest) / rate
        } else {
            t[1] - t[0]
        };
        tt.insert(0, t[0] - lead);
        dd.insert(0, rest);
        return (tt, dd, 1);
    }
    (tt, dd, 0)
}

/// Sub-steps of an interval of length `dt` for a series with shortest time `tau`.
fn substeps(tissue: &TissueParams, dt: f64) -> usize {
    if !tissue.prony.is_active() {
        return 1;
    }
    let tau = tissue
        .prony
        .g
        .iter()
        .zip(&tissue.prony.tau_s)
        .filter(|(g, _)| **g > 0.0)
        .map(|(_, t)| *t)
        .fold(f64::INFINITY, f64::min);
    ((dt / (0.1 * tau)).ceil() as usize).clamp(4, 400)
}

/// Total first Piola-Kirchhoff stress at F with the viscous update and
/// the reinforcement along `fibre`.
fn total_stress(
    tissue: &TissueParams,
    fibre: Option<DVec3>,
    f: DMat3,
    h: f64,
    prev: &[f64],
    next: &mut [f64],
) -> DMat3 {
    let mut p = tissue.first_piola_along(f, fibre);
    if tissue.prony.is_active() {
        let p_iso = tissue.isochoric_first_piola(f);
        p += prony::viscous_stress(&tissue.prony, p_iso, f, h, prev, next);
    }
    p
}

/// The isochoric first Piola-Kirchhoff stress at F (J = 1) with the
/// viscous update and the reinforcement along `fibre`: the total stress of
/// an incompressible tissue but for its pressure.
fn isochoric_stress(
    tissue: &TissueParams,
    fibre: Option<DVec3>,
    f: DMat3,
    h: f64,
    prev: &[f64],
    next: &mut [f64],
) -> DMat3 {
    let p_iso = tissue.isochoric_first_piola(f);
    let mut p = p_iso + tissue.reinforcement(f, fibre);
    if tissue.prony.is_active() {
        p += prony::viscous_stress(&tissue.prony, p_iso, f, h, prev, next);
    }
    p
}

/// The history at the samples of the data and its sub-steps: the value
/// `at(x, h)` of each sub-step x of the piecewise-linear history from
/// `rest`, h the sub-step, the sample's value recorded.
fn along_history(
    tissue: &TissueParams,
    time: &[f64],
    drive: &[f64],
    rest: f64,
    mut at: impl FnMut(f64, f64) -> f64,
) -> Vec<f64> {
    let (t, d, skip) = with_start(time, drive, rest);
    let mut out = Vec::with_capacity(time.len());
    let s0 = at(d[0], 0.0);
    if skip == 0 {
        out.push(s0);
    }
    for k in 1..t.len() {
        let n = substeps(tissue, t[k] - t[k - 1]);
        let h = (t[k] - t[k - 1]) / n as f64;
        let mut s = 0.0;
        for j in 1..=n {
            s = at(d[k - 1] + (d[k] - d[k - 1]) * j as f64 / n as f64, h);
        }
        out.push(s);
    }
    out
}

/// The homogeneous stretch tests: the stretch l imposed along x, the
/// stretch along y set by the test, and the stretch x along z free, its
/// stress vanishing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StretchTest {
    /// Uniaxial stress: F = diag(l, x, x), both lateral faces free
    /// (P22 = P33 = 0).
    Uniaxial,
    /// Equibiaxial stress: F = diag(l, l, x), the same stretch in two
    /// directions and the thickness free (P33 = 0).
    Equibiaxial,
    /// Pure shear (planar tension): F = diag(l, 1, x), the width held at
    /// its length and the thickness free (P33 = 0).
    PureShear,
}

impl StretchTest {
    /// The deformation gradient at stretch `l` and free stretch `x`.
    fn deformation(self, l: f64, x: f64) -> DMat3 {
        DMat3::from_diagonal(match self {
            StretchTest::Uniaxial => DVec3::new(l, x, x),
            StretchTest::Equibiaxial => DVec3::new(l, l, x),
            StretchTest::PureShear => DVec3::new(l, 1.0, x),
        })
    }

    /// The free stretch of the incompressible tissue (J = 1): l^-1/2,
    /// l^-2, 1/l.
    fn incompressible_free_stretch(self, l: f64) -> f64 {
        match self {
            StretchTest::Uniaxial => 1.0 / l.sqrt(),
            StretchTest::Equibiaxial => 1.0 / (l * l),
            StretchTest::PureShear => 1.0 / l,
        }
    }

    /// The free stretch `x` found at `l_prev`, carried to `l` as an
    /// incompressible tissue would move it: the start of the next Newton
    /// solve.
    fn carry_free_stretch(self, x: f64, l_prev: f64, l: f64) -> f64 {
        let r = l_prev / l;
        match self {
            StretchTest::Uniaxial => x * r.sqrt(),
            StretchTest::Equibiaxial => x * r * r,
            StretchTest::PureShear => x * r,
        }
    }
}

/// The measured quantity from the nominal stress P11 at F = diag(l, .., ..)
/// of determinant `j`: P11 itself, or the Cauchy stress sigma11 = l P11 / J.
fn measured_stress(measured: Measured, p11: f64, l: f64, j: f64) -> f64 {
    match measured {
        Measured::CauchyStressPa => l * p11 / j,
        _ => p11,
    }
}

/// A homogeneous stretch test (`test`) of the exactly incompressible
/// tissue, stretch `l` along x: the pressure p taken from the vanishing
/// stress of the free axis z, P33 = P33_iso - p / F33 = 0, so that
/// P11 = P11_iso - p / l; the Cauchy stress is l P11 (J = 1).
pub fn stretch_test_incompressible(
    test: StretchTest,
    tissue: &TissueParams,
    time: &[f64],
    stretch: &[f64],
    measured: Measured,
) -> Vec<f64> {
    stretch_test_incompressible_along(test, tissue, None, time, stretch, measured)
}

/// Whether a uniaxial test with a reinforcement along `fibre` loses its
/// symmetry about x: a fibre across the stretch makes the two lateral
/// stretches differ.
fn lateral_asymmetry(test: StretchTest, fibre: Option<DVec3>) -> bool {
    test == StretchTest::Uniaxial && fibre.is_some_and(|a| a.x.abs() < 1.0 - 1e-12)
}

/// [`stretch_test_incompressible`] with the reinforcement along `fibre`
/// (an axis of the test). A uniaxial test with the fibre across the
/// stretch, F = diag(l, y, 1/(l y)): y is solved at every sub-step (by
/// Newton on a finite-difference slope) so that both lateral stresses
/// vanish, sigma22 = sigma33 (= p), the viscous part included.
pub fn stretch_test_incompressible_along(
    test: StretchTest,
    tissue: &TissueParams,
    fibre: Option<DVec3>,
    time: &[f64],
    stretch: &[f64],
    measured: Measured,
) -> Vec<f64> {
    let mut prev = [0.0; HISTORY_STRIDE];
    let mut next = [0.0; HISTORY_STRIDE];
    let asymmetric = lateral_asymmetry(test, fibre);
    let mut last: Option<(f64, f64)> = None;
    along_history(tissue, time, stretch, 1.0, |l, h| {
        let f = if asymmetric {
            let mut y = match last {
                None => 1.0 / l.sqrt(),
                Some((y, l_prev)) => y * (l_prev / l).sqrt(),
            };
            let of = |y: f64| DMat3::from_diagonal(DVec3::new(l, y, 1.0 / (l * y)));
            let mut scratch = [0.0; HISTORY_STRIDE];
            let mut gap = |y: f64| {
                let p = isochoric_stress(tissue, fibre, of(y), h, &prev, &mut scratch);
                p.y_axis.y * y - p.z_axis.z / (l * y)
            };
            for _ in 0..40 {
                let r = gap(y);
                let dy = 1e-7 * y;
                let slope = (gap(y + dy) - r) / dy;
                if slope == 0.0 || !slope.is_finite() {
                    break;
                }
                let step = -r / slope;
                y = (y + step).clamp(0.5 * y, 2.0 * y);
                if step.abs() < 1e-13 * y {
                    break;
                }
            }
            last = Some((y, l));
            of(y)
        } else {
            test.deformation(l, test.incompressible_free_stretch(l))
        };
        let p_iso = isochoric_stress(tissue, fibre, f, h, &prev, &mut next);
        prev = next;
        let pressure = p_iso.z_axis.z * f.z_axis.z;
        measured_stress(measured, p_iso.x_axis.x - pressure / l, l, 1.0)
    })
}

/// Homogeneous uniaxial stress along x of the exactly incompressible
/// tissue: F = diag(l, l^-1/2, l^-1/2) ([`stretch_test_incompressible`]).
pub fn uniaxial_incompressible(
    tissue: &TissueParams,
    time: &[f64],
    stretch: &[f64],
    measured: Measured,
) -> Vec<f64> {
    stretch_test_incompressible(StretchTest::Uniaxial, tissue, time, stretch, measured)
}

/// Homogeneous simple shear of the exactly incompressible tissue (simple
/// shear keeps J = 1; the pressure does not enter P_xy): nominal shear
/// stress P_xy.
pub fn shear_incompressible(tissue: &TissueParams, time: &[f64], gamma: &[f64]) -> Vec<f64> {
    shear_along(tissue, None, true, time, gamma)
}

/// Homogeneous simple shear F = I + gamma e_x (x) e_y with the
/// reinforcement along `fibre`, exactly incompressible ([`shear_incompressible`])
/// or not ([`shear`]): nominal shear stress P_xy at each sample.
pub fn shear_along(
    tissue: &TissueParams,
    fibre: Option<DVec3>,
    incompressible: bool,
    time: &[f64],
    gamma: &[f64],
) -> Vec<f64> {
    let mut prev = [0.0; HISTORY_STRIDE];
    let mut next = [0.0; HISTORY_STRIDE];
    along_history(tissue, time, gamma, 0.0, |g, h| {
        let f = DMat3::from_cols(DVec3::X, DVec3::new(g, 1.0, 0.0), DVec3::Z);
        let p = if incompressible {
            isochoric_stress(tissue, fibre, f, h, &prev, &mut next)
        } else {
            total_stress(tissue, fibre, f, h, &prev, &mut next)
        };
        prev = next;
        p.y_axis.x
    })
}

/// A homogeneous stretch test (`test`) of the compressible tissue, stretch
/// `l` along x: the free stretch x solved at every sub-step by Newton so
/// that the total stress of the free axis (viscous part included)
/// vanishes, P33 = 0; nominal or Cauchy axial stress at each sample.
pub fn stretch_test(
    test: StretchTest,
    tissue: &TissueParams,
    time: &[f64],
    stretch: &[f64],
    measured: Measured,
) -> Vec<f64> {
    stretch_test_along(test, tissue, None, time, stretch, measured)
}

/// [`stretch_test`] with the reinforcement along `fibre` (an axis of the
/// test). A uniaxial test with the fibre across the stretch has two free
/// stretches, F = diag(l, y, z), solved together (Newton on a
/// finite-difference Jacobian) so that P22 = P33 = 0.
pub fn stretch_test_along(
    test: StretchTest,
    tissue: &TissueParams,
    fibre: Option<DVec3>,
    time: &[f64],
    stretch: &[f64],
    measured: Measured,
) -> Vec<f64> {
    let mut prev = [0.0; HISTORY_STRIDE];
    let mut next = [0.0; HISTORY_STRIDE];
    let asymmetric = lateral_asymmetry(test, fibre);
    // Newton on the free stretches (y, z): y = z but in the asymmetric test.
    let mut solve =
        |lam: f64, h: f64, free: &mut [f64; 2], prev: &mut [f64; HISTORY_STRIDE]| -> f64 {
            let of = |x: [f64; 2]| {
                if asymmetric {
                    DMat3::from_diagonal(DVec3::new(lam, x[0], x[1]))
                } else {
                    test.deformation(lam, x[1])
                }
            };
            let mut x = *free;
            let stress = |x: [f64; 2], next: &mut [f64; HISTORY_STRIDE]| {
                let p = total_stress(tissue, fibre, of(x), h, prev, next);
                [p.y_axis.y, p.z_axis.z]
            };
            for _ in 0..30 {
                if asymmetric {
                    let r = stress(x, &mut next);
                    let mut jac = [[0.0; 2]; 2];
                    for (k, col) in [0, 1].iter().enumerate() {
                        let mut xp = x;
                        let dx = 1e-7 * x[*col];
                        xp[*col] += dx;
                        let rp = stress(xp, &mut next);
                        jac[0][k] = (rp[0] - r[0]) / dx;
                        jac[1][k] = (rp[1] - r[1]) / dx;
                    }
                    let det = jac[0][0] * jac[1][1] - jac[0][1] * jac[1][0];
                    if det == 0.0 || !det.is_finite() {
                        break;
                    }
                    let step = [
                        -(jac[1][1] * r[0] - jac[0][1] * r[1]) / det,
                        -(-jac[1][0] * r[0] + jac[0][0] * r[1]) / det,
                    ];
                    for i in 0..2 {
                        x[i] = (x[i] + step[i]).clamp(0.5 * x[i], 2.0 * x[i]);
                    }
                    if step[0].abs().max(step[1].abs()) < 1e-13 * x[0].min(x[1]) {
                        break;
                    }
                } else {
                    let r = stress(x, &mut next)[1];
                    let dx = 1e-7 * x[1];
                    let r2 = stress([x[0], x[1] + dx], &mut next)[1];
                    let slope = (r2 - r) / dx;
                    if slope == 0.0 || !slope.is_finite() {
                        break;
                    }
                    let step = -r / slope;
                    x[1] = (x[1] + step).clamp(0.5 * x[1], 2.0 * x[1]);
                    if step.abs() < 1e-13 * x[1] {
                        break;
                    }
                }
            }
            *free = x;
            let f = of(x);
            let p = total_stress(tissue, fibre, f, h, prev, &mut next);
            *prev = next;
            measured_stress(measured, p.x_axis.x, lam, f.determinant())
        };
    // Newton on each sub-step starts from the incompressible update of the
    // last solution (at the first point, the incompressible free stretch).
    let mut last: Option<([f64; 2], f64)> = None;
    along_history(tissue, time, stretch, 1.0, |lam, h| {
        let mut free = match last {
            None => [test.incompressible_free_stretch(lam); 2],
            Some((free, lam_prev)) => free.map(|x| test.carry_free_stretch(x, lam_prev, lam)),
        };
        let s = solve(lam, h, &mut free, &mut prev);
        last = Some((free, lam));
        s
    })
}

/// Homogeneous uniaxial stress along x of the compressible tissue,
/// F = diag(l, x, x) ([`stretch_test`]).
pub fn uniaxial(
    tissue: &TissueParams,
    time: &[f64],
    stretch: &[f64],
    measured: Measured,
) -> Vec<f64> {
    stretch_test(StretchTest::Uniaxial, tissue, time, stretch, measured)
}

/// Homogeneous simple shear F = I + gamma e_x (x) e_y: nominal shear stress P_xy.
pub fn shear(tissue: &TissueParams, time: &[f64], gamma: &[f64]) -> Vec<f64> {
    shear_along(tissue, None, false, time, gamma)
}

/// Moves the node columns of a quarter block (`half` = its x and y
/// lengths, `n` cells) so that a column lies at x = a and one at y = a,
/// a being the punch radius: uniform spacing inside the punch and outside
/// it, the cell count inside in proportion to a (at least one). On a
/// uniform grid the punch's edge falls anywhere within a cell, so its
/// effective radius (and a flat punch's force, proportional to it) is off
/// by up to half a cell: 15 to 30% on the default 6 x 6 x 3 quarter mesh.
fn punch_graded(mesh: &mut crate::mesh::Mesh, n: [usize; 3], half: [f64; 2], a: f64) {
    for axis in 0..2 {
        let (cells, len) = (n[axis], half[axis]);
        if a >= len || cells < 2 {
            continue;
        }
        let inside = ((cells as f64 * a / len).round() as usize).clamp(1, cells - 1);
        let h = len / cells as f64;
        for x in mesh.nodes.iter_mut() {
            let k = (x[axis] / h).round();
            x[axis] = if k <= inside as f64 {
                a * k / inside as f64
            } else {
                a + (len - a) * (k - inside as f64) / (cells - inside) as f64
            };
        }
    }
}

/// The solver kinds: compression between plates, flat-punch indentation.
/// With a friction coefficient > 0 the plate or punch is a rigid contact
/// obstacle with Coulomb friction ([`solver_with_friction`]); at 0 it is
/// the frictionless (or bonded) prescribed face below.
fn solver(p: &Physical, ds: &Dataset) -> Result<Vec<f64>, String> {
    let bonded = matches!(
        ds.specimen,
        Specimen::Block {
            plates: Plates::Bonded,
            ..
        }
    );
    if p.friction > 0.0 && !bonded {
        return solver_with_friction(p, ds);
    }
    let (size, top, bottom_mask, top_mask, radius) = match ds.specimen {
        Specimen::Block { size_m, plates } => {
            let m = if plates == Plates::Bonded { 7 } else { 4 };
            (size_m, "z1", m, m, None)
        }
        Specimen::Indented { size_m, radius_m } => (size_m, "punch", 7, 4, Some(radius_m)),
        Specimen::Homogeneous => return Err("not a solver kind".into()),
    };
    let mut mesh = crate::mesh::block(ds.mesh, [0.5 * size[0], 0.5 * size[1], size[2]]);
    if let Some(r) = radius {
        punch_graded(&mut mesh, ds.mesh, [0.5 * size[0], 0.5 * size[1]], r);
        let h = size[2];
        let set: Vec<u32> = (0..mesh.nodes.len() as u32)
            .filter(|&i| {
                let x = mesh.nodes[i as usize];
                (x[2] - h).abs() < 1e-9 * h
                    && (x[0] * x[0] + x[1] * x[1]).sqrt() <= r * (1.0 + 1e-9)
            })
            .collect();
        if set.is_empty() {
            return Err("the indenter covers no node of the mesh: refine the mesh".into());
        }
        mesh.node_sets.insert("punch".into(), set);
    }
    let height = size[2];
    let (t, d, skip) = with_start(&ds.time_s, &ds.drive, 0.0);
    let dmax = d.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    if dmax <= 0.0 {
        return Err("the displacement history is zero throughout".into());
    }
    let (s, t1, tissue) = quasi_static(p, &t, &d, height);
    let t0 = t[0];
    let sim_t: Vec<f64> = t.iter().map(|x| (x - t0) * s).collect();
    let config = ModelConfig {
        tissue,
        tissue_fibre: solver_fibre(p, ds)?,
        solver: SolverParams {
            damping_alpha_per_s: 2.0 * 2.0 * std::f64::consts::PI / t1,
            ..Default::default()
        },
        fixed_sets: vec![
            ("x0".into(), 1),
            ("y0".into(), 2),
            ("z0".into(), bottom_mask),
        ],
        prescribed: vec![(
            top.into(),
            top_mask,
            RigidMotion {
                centre_m: [0.0; 3],
                axis: [0.0, 1.0, 0.0],
                angle_deg: 0.0,
                translation_m: [0.0, 0.0, -dmax],
                start_s: 0.0,
                duration_s: 1.0,
            },
        )],
        ..Default::default()
    };
    let model = Model::new(&mesh, &config).map_err(|e| e.to_string())?;
    // Quarter model: four times the force the tissue exerts on the plate.
    record_force(model, &sim_t, &d, dmax, &mesh.node_sets[top], skip, 4.0)
}

/// The reinforcement's direction in the specimen's mesh (its frame is the
/// dataset's: z the loading axis).
fn solver_fibre(p: &Physical, ds: &Dataset) -> Result<FibreDirection, String> {
    Ok(match reinforcement_direction(p, ds)? {
        Some(a) => FibreDirection::Uniform(a.to_array()),
        None => FibreDirection::default(),
    })
}

/// Runs `model`, whose prescribed motion 0 follows the data's history
/// (`d / dmax` at the solver times `sim_t`), and returns `factor` times the
/// z force the tissue exerts on `nodes` at every sample from `skip` on.
fn record_force(
    mut model: Model,
    sim_t: &[f64],
    d: &[f64],
    dmax: f64,
    nodes: &[u32],
    skip: usize,
    factor: f64,
) -> Result<Vec<f64>, String> {
    model
        .set_progress_history(
            0,
            ProgressHistory {
                times_s: sim_t.to_vec(),
                values: d.iter().map(|x| x / dmax).collect(),
            },
        )
        .map_err(|e| e.to_string())?;
    let mut sim = Simulation::new(model).map_err(|e| e.to_string())?;
    let mut out = Vec::with_capacity(sim_t.len());
    let steps_limit = 2_000_000u64;
    for (k, &ts) in sim_t.iter().enumerate() {
        if ts > 0.0 {
            sim.advance_to(ts).map_err(|e| e.to_string())?;
        }
        if sim.state.step > steps_limit {
            return Err(format!(
                "more than {steps_limit} solver steps: the run is too long"
            ));
        }
        if k >= skip {
            out.push(factor * sim.tissue_force_on(nodes)[2]);
        }
    }
    Ok(out)
}

/// Time scale and damping of a quasi-static run of height `height`: the
/// factor s that maps data time to solver time (600 lowest periods per unit
/// strain at the fastest rate), the lowest period t1 and the tissue with its
/// relaxation times scaled by s.
fn quasi_static(p: &Physical, t: &[f64], d: &[f64], height: f64) -> (f64, f64, TissueParams) {
    let t1 = {
        let mu = p.tissue.shear_modulus_pa() * p.tissue.prony.instantaneous_factor();
        4.0 * height / (mu / p.tissue.mass.density_kg_m3).sqrt()
    };
    let rate = t
        .windows(2)
        .zip(d.windows(2))
        .map(|(tw, dw)| (dw[1] - dw[0]).abs() / height / (tw[1] - tw[0]))
        .fold(0.0, f64::max);
    let s = (600.0 * rate * t1).max(1e-12);
    let mut tissue = p.tissue;
    for tau in tissue.prony.tau_s.iter_mut() {
        *tau = (*tau * s).max(1e-6);
    }
    (s, t1, tissue)
}

/// A rigid square plate in the plane z = `z`, of half-width `half`, facing
/// -z (the specimen below it).
fn plate_below_facing_down(name: &str, z: f64, half: f64, thickness: f64) -> crate::mesh::Obstacle {
    crate::mesh::Obstacle {
        name: name.into(),
        vertices: vec![
            [-half, -half, z],
            [-half, half, z],
            [half, half, z],
            [half, -half, z],
        ],
        // Counter-clockwise seen from below (normal -z).
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        thickness,
    }
}

/// A rigid flat disc of radius `r` centred on the z axis in the plane z =
/// `z`, facing -z (a flat punch seen from the block below it).
fn punch_facing_down(z: f64, r: f64, thickness: f64) -> crate::mesh::Obstacle {
    let n = 48;
    let mut vertices = vec![[0.0, 0.0, z]];
    for i in 0..n {
        let a = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
        // The polygon circumscribes the circle (its edge midpoints at r).
        let rr = r / (std::f64::consts::PI / n as f64).cos();
        vertices.push([rr * a.cos(), rr * a.sin(), z]);
    }
    let triangles = (0..n as u32)
        .map(|i| [0, 1 + (i + 1) % n as u32, 1 + i])
        .collect();
    crate::mesh::Obstacle {
        name: "punch".into(),
        vertices,
        triangles,
        thickness,
    }
}

/// Compression between plates with Coulomb friction, and flat-punch
/// indentation with a frictional punch: the plate or punch is a static
/// rigid obstacle (penalty contact with friction coefficient `p.friction`,
/// [`crate::terms::contact`]) and the specimen is driven into it from the
/// other side, which is the same relative motion (the response is
/// quasi-static and there is no gravity).
///
/// - `compression`: an octant of the block (symmetry planes x = 0, y = 0
///   and the mid-height plane z = 0, whose nodes move up by half the
///   measured displacement with x, y free); the plate at z = h/2.
/// - `indentation`: a quarter of the block (x = 0, y = 0), its bonded base
///   moved up by the depth; the punch (a disc of the indenter's radius) at
///   the top face's height.
///
/// The force is the tissue force on the driven nodes (4 times, quarter
/// sections). The contact penetration (force / k_c) is a few micrometres
/// at these loads; `tests/calibrate.rs` checks that at a vanishing
/// coefficient this model agrees with the prescribed frictionless plates.
pub fn solver_with_friction(p: &Physical, ds: &Dataset) -> Result<Vec<f64>, String> {
    let (t, d, skip) = with_start(&ds.time_s, &ds.drive, 0.0);
    let dmax = d.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    if dmax <= 0.0 {
        return Err("the displacement history is zero throughout".into());
    }
    let (mesh, obstacle, driven_fraction, base_mask, height) = match ds.specimen {
        Specimen::Block { size_m, plates } => {
            if plates == Plates::Bonded {
                return Err("bonded plates cannot slide: friction has no meaning".into());
            }
            let half_h = 0.5 * size_m[2];
            let mesh = crate::mesh::block(ds.mesh, [0.5 * size_m[0], 0.5 * size_m[1], half_h]);
            let half = 2.0 * size_m[0].max(size_m[1]);
            (
                mesh,
                plate_below_facing_down("plate", half_h, half, half_h),
                0.5,
                4u8,
                half_h,
            )
        }
        Specimen::Indented { size_m, radius_m } => {
            let h = size_m[2];
            let mut mesh = crate::mesh::block(ds.mesh, [0.5 * size_m[0], 0.5 * size_m[1], h]);
            punch_graded(
                &mut mesh,
                ds.mesh,
                [0.5 * size_m[0], 0.5 * size_m[1]],
                radius_m,
            );
            (mesh, punch_facing_down(h, radius_m, 0.5 * h), 1.0, 7u8, h)
        }
        Specimen::Homogeneous => return Err("not a solver kind".into()),
    };
    // The same time scale as the prescribed-plate model of the full height.
    let full_height = match ds.specimen {
        Specimen::Block { size_m, .. } => size_m[2],
        _ => height,
    };
    let (s, t1, tissue) = quasi_static(p, &t, &d, full_height);
    let t0 = t[0];
    let sim_t: Vec<f64> = t.iter().map(|x| (x - t0) * s).collect();
    let min_cell = {
        let size = match ds.specimen {
            Specimen::Block { size_m, .. } => [0.5 * size_m[0], 0.5 * size_m[1], 0.5 * size_m[2]],
            Specimen::Indented { size_m, .. } => [0.5 * size_m[0], 0.5 * size_m[1], size_m[2]],
            Specimen::Homogeneous => unreachable!(),
        };
        (0..3)
            .map(|i| size[i] / ds.mesh[i] as f64)
            .fold(f64::INFINITY, f64::min)
    };
    let config = ModelConfig {
        tissue,
        tissue_fibre: solver_fibre(p, ds)?,
        solver: SolverParams {
            damping_alpha_per_s: 2.0 * 2.0 * std::f64::consts::PI / t1,
            ..Default::default()
        },
        fixed_sets: vec![("x0".into(), 1), ("y0".into(), 2)],
        prescribed: vec![(
            "z0".into(),
            base_mask,
            RigidMotion {
                centre_m: [0.0; 3],
                axis: [0.0, 1.0, 0.0],
                angle_deg: 0.0,
                translation_m: [0.0, 0.0, driven_fraction * dmax],
                start_s: 0.0,
                duration_s: 1.0,
            },
        )],
        obstacles: vec![obstacle],
        contact: crate::terms::contact::ContactParams {
            friction_coefficient: p.friction,
            // A plane is exact on any grid: a spacing of about a cell.
            grid_spacing_m: min_cell.clamp(2e-5, 0.04),
            // Half the explicit limit's m / dt^2 (the node's own bound is
            // 4 m / dt^2): stable, and the penetration, force / k_c, is 2.5
            // times smaller than at the default 0.2.
            stiffness_factor: 0.5,
            enabled: true,
        },
        ..Default::default()
    };
    let model = Model::new(&mesh, &config).map_err(|e| e.to_string())?;
    // The driven nodes are pushed up; the tissue holds them back.
    record_force(model, &sim_t, &d, dmax, &mesh.node_sets["z0"], skip, -4.0)
}
