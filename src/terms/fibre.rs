//! Hill-type transversely isotropic muscle fibres (Blemker, Pinsky & Delp
//! 2005; Nazari et al. 2013, the model of the chapter's section 3.2). The
//! WGSL twin is `shaders/terms/fibre.wgsl`.
//!
//! Along the unit reference fibre direction a0 the fibre stretch is
//! lambda = |F a0| and the fibre carries a nominal stress (force per
//! reference area)
//!
//! s(lambda, lambda_dot, a) = sigma_max (a fL(lambda) fV(lambda_dot) + fP(lambda)),
//!
//! which enters the first Piola-Kirchhoff stress as
//!
//! P_f = (s / lambda) (F a0) (x) a0.
//!
//! The passive part derives from the energy W_f = sigma_max * integral_1^lambda fP;
//! the active part is not conservative: it is work done by the muscle.
//! The fibre stress adds to the isotropic Yeoh matrix stress of the element.
//!
//! Curves (lambda_n = lambda / optimal_stretch):
//! - fL, active force-length (Blemker 2005): 9 (l - 0.4)^2 on [0.4, 0.6],
//!   1 - 4 (1 - l)^2 on [0.6, 1.4], 9 (l - 1.6)^2 on [1.4, 1.6], 0 outside.
//! - fP, passive fibre (Blemker 2005): 0 for l <= 1,
//!   P1 (exp(P2 (l - 1)) - 1) up to l*, then its tangent line.
//! - fV, force-velocity with u = lambda_dot / v_max (lambda_dot < 0 when
//!   shortening): in shortening Hill's hyperbola (1 + u) / (1 - u / k)
//!   (Hill 1938), 0 below u = -1; in lengthening
//!   1 + (f_ecc - 1) u / (u + k_e) with k_e = (f_ecc - 1) k / (1 + k), which
//!   makes fV continuous with a continuous slope at u = 0 and rise to the
//!   eccentric plateau f_ecc (Katz 1939).
//!
//! # The series elastic element
//!
//! fV is not evaluated at the fibre stretch rate lambda_dot itself but at
//! the rate r of the contractile element, a per-fibre state variable. To
//! first order the force-velocity factor is a viscosity along the fibre,
//! eta = sigma_max a fL fV'(0) / (v_max l_opt) (fV'(0) = 1 + 1/k, the slope
//! of both branches at u = 0), 5 kPa s at a = 0.1 with the defaults; taken
//! explicitly from the half-step velocity it limits central differences to
//! dt < ~2 rho h^2 / eta, 1e-7..1e-6 s on the tongue's elements, and a run
//! at the stable step of the tissue chatters. Physically the contractile
//! element is in series with the compliance of the tendon and cross-bridges,
//! which takes a strain eps_se at the maximal isometric force (a few % of
//! optimal length, Zajac 1989): a stiffness k_se = sigma_max a fL / eps_se.
//! A viscosity eta in series with a stiffness k_se is a Maxwell branch: its
//! rate r relaxes toward the imposed rate with the time constant
//!
//! tau = eta / k_se = eps_se fV'(0) / (v_max l_opt)
//!
//! (independent of the activation: 20 ms with the defaults),
//!
//! dr/dt = (lambda_dot - r) / tau,  integrated exactly over a step of h with
//! lambda_dot held: r(n) = lambda_dot + (r(n-1) - lambda_dot) exp(-h / tau),
//!
//! and the active stress is sigma_max a fL(lambda) fV(r(n)). Slower than
//! tau the fibre is Hill's (r = lambda_dot, fV(lambda_dot) recovered after
//! a few tau at a constant rate); faster, the branch is the series spring
//! k_se, which the stable step takes into the fibre's wave speed
//! ([`fibre_stiffness_bound`]). The series strain is not otherwise added
//! to the fibre's stretch (the element is rigid in the static response).

use crate::params::Range;
use crate::simd::{lanes_map, Wide};
use glam::{DMat3, DVec3};

crate::params::parameters! {
    /// Parameters of the Hill-type fibre (scenario section `[muscle]`).
    pub struct FibreParams {
        /// Maximal isometric stress sigma_max, Pa: the maximum active
        /// stress the chapter takes as reference, and the order of
        /// ArtiSynth's maximal muscle forces divided by the muscles'
        /// cross-sections (e.g. GGP 37 N over about 4 cm^2).
        sigma_max_pa: f64 = 1.0e5, unit "Pa", range Range::closed(0.0, 1e8),
            source "Titze (1994), as the chapter cites it";
        /// Fibre stretch at which active force peaks: the rest posture is
        /// taken at optimal length.
        optimal_stretch: f64 = 1.0, unit "-", range Range::closed(0.5, 2.0),
            source "glossa's choice: the rest posture at optimal length";
        /// P1 of the passive curve, in units of sigma_max.
        passive_p1: f64 = 0.05, unit "-", range Range::closed(0.0, 10.0),
            source "Blemker, Pinsky & Delp (2005)";
        /// P2 of the passive curve.
        passive_p2: f64 = 6.6, unit "-", range Range::closed(0.01, 100.0),
            source "Blemker, Pinsky & Delp (2005)";
        /// Stretch l* beyond which the passive curve is linear.
        passive_linear_stretch: f64 = 1.4, unit "-", range Range::closed(1.01, 5.0),
            source "Blemker, Pinsky & Delp (2005)";
        /// Maximal shortening rate v_max, optimal lengths per second.
        vmax_per_s: f64 = 10.0, unit "1/s", range Range::closed(0.1, 1e3),
            source "Zajac (1989)";
        /// Hill's curvature k = a / F0.
        hill_k: f64 = 0.25, unit "-", range Range::closed(0.05, 2.0),
            source "Hill (1938)";
        /// Eccentric force plateau f_ecc, in units of the isometric force.
        eccentric_plateau: f64 = 1.8, unit "-", range Range::closed(1.0, 3.0),
            source "Katz (1939)";
        /// Strain eps_se of the series elastic element (tendon and
        /// cross-bridge compliance) at the maximal isometric force. Sets
        /// the contractile element's time constant
        /// tau = eps_se fV'(0) / (v_max l_opt) (see the module doc).
        series_elastic_strain: f64 = 0.04, unit "-", range Range::closed(0.005, 0.2),
            source "Zajac (1989): tendon strain 3.3% at the maximal isometric force";
        /// r: the tissue's isochoric stiffness where its muscles are fully
        /// active over that at rest ([`active_stiffening`]); 1: active
        /// muscle is as soft across its fibres as relaxed muscle.
        active_stiffness_ratio: f64 = 1.0, unit "-", range Range::closed(1.0, 1e4),
            source "1: the chapter's tissue is passive; Duck (1990) measured 6.2 kPa relaxed and 110 kPa contracted muscle (17.7), the law of Buchaillard et al. (2009)", short "active_stiffening";
    }
    gpu FibreGpu;
}

/// Active force-length factor fL, dimensionless, in [0, 1].
///
/// The curves of this module are written once for any [`Wide`] register:
/// `f64` for one fibre, a register of lanes for the fibres of several
/// elements at once (the CPU's lane pass). The branches become blends of
/// the branches' values, each value the same expression as on one lane,
/// so that every lane computes what `f64` computes, to the bit.
#[inline(always)]
pub fn force_length<W: Wide>(p: &FibreParams, stretch: W) -> W {
    let l = stretch / W::splat(p.optimal_stretch);
    let (c04, c06, c14, c16) = (W::splat(0.4), W::splat(0.6), W::splat(1.4), W::splat(1.6));
    let (one, four, nine) = (W::splat(1.0), W::splat(4.0), W::splat(9.0));
    // 9 (l - 0.4)^2 on [0.4, 0.6), 1 - 4 (1 - l)^2 on [0.6, 1.4],
    // 9 (l - 1.6)^2 on (1.4, 1.6], 0 elsewhere (and for NaN).
    let rising = W::and(c04.le(l), l.lt(c06));
    let plateau = W::and(c06.le(l), l.le(c14));
    let falling = W::and(c14.lt(l), l.le(c16));
    let mut f = W::splat(0.0);
    f = W::blend(falling, nine * (l - c16) * (l - c16), f);
    f = W::blend(plateau, one - four * (one - l) * (one - l), f);
    W::blend(rising, nine * (l - c04) * (l - c04), f)
}

/// Young's modulus of contracted over relaxed muscle, 110 kPa over 6.2 kPa
/// (Duck 1990, as Buchaillard et al. 2009 take it): the
/// `active_stiffness_ratio` of the tracking's `active_stiffening` effect
/// where the file gives none.
pub const CONTRACTED_OVER_RELAXED: f64 = 110.0 / 6.2;

impl FibreParams {
    /// Whether active muscle stiffens the tissue (r != 1).
    #[inline]
    pub fn stiffens(&self) -> bool {
        self.active_stiffness_ratio != 1.0
    }
}

/// The stiffening of an element's tissue by its active muscles: the factor
///
/// s(a) = 1 + (r - 1) a,  a in [0, 1] the largest activation of the
/// element's muscle fibres,
///
/// on its isochoric elastic stress (Yeoh and Ogden), its hourglass
/// stiffness and their shares of the stable step's wave modulus (r =
/// `active_stiffness_ratio`). Contracted muscle is stiffer across its
/// fibres than relaxed muscle (Duck 1990: Young's moduli of 6.2 and 110
/// kPa); Buchaillard et al. (2009) make each element's modulus grow
/// linearly with its activation between the two, and the chapter's
/// section 2 reads the in vivo stiffening of Schiavone et al. (2008) the
/// same way. It is elastic: the Prony series, where there is one, acts on
/// the passive stress; the volumetric penalty and the fibres' own stress
/// are unchanged.
#[inline(always)]
pub fn active_stiffening(p: &FibreParams, activation: f64) -> f64 {
    1.0 + (p.active_stiffness_ratio - 1.0) * activation.clamp(0.0, 1.0)
}

/// Passive fibre factor fP, in units of sigma_max: 0 up to lambda = 1,
/// P1 (exp(P2 (lambda - 1)) - 1) up to l*, linear beyond (NaN for NaN).
/// The exponential and the linear part are evaluated only where a lane
/// needs them.
#[inline(always)]
pub fn passive<W: Wide>(p: &FibreParams, stretch: W) -> W {
    let one = W::splat(1.0);
    let ls = W::splat(p.passive_linear_stretch);
    // NaN where the stretch is NaN, 0 elsewhere.
    let mut f = W::splat(0.0) * stretch;
    let linear = ls.le(stretch);
    if W::any(linear) {
        let (p3, p4) = passive_linear_coefficients(p);
        f = W::blend(linear, W::splat(p3) * stretch + W::splat(p4), f);
    }
    let toe = W::and(one.lt(stretch), stretch.lt(ls));
    if W::any(toe) {
        let e = lanes_map(W::splat(p.passive_p2) * (stretch - one), f64::exp);
        f = W::blend(toe, W::splat(p.passive_p1) * (e - one), f);
    }
    f
}

/// Slope p3 and intercept p4 of the linear continuation of fP beyond l*.
pub fn passive_linear_coefficients(p: &FibreParams) -> (f64, f64) {
    let ls = p.passive_linear_stretch;
    let e = (p.passive_p2 * (ls - 1.0)).exp();
    let p3 = p.passive_p1 * p.passive_p2 * e;
    let p4 = p.passive_p1 * (e - 1.0) - p3 * ls;
    (p3, p4)
}

/// Passive fibre energy per reference volume, sigma_max * integral_1^l fP, J/m^3.
pub fn passive_energy(p: &FibreParams, stretch: f64) -> f64 {
    let (p1, p2, ls) = (p.passive_p1, p.passive_p2, p.passive_linear_stretch);
    let exp_part = |l: f64| p1 * (((p2 * (l - 1.0)).exp() - 1.0) / p2 - (l - 1.0));
    let w = if stretch <= 1.0 {
        0.0
    } else if stretch < ls {
        exp_part(stretch)
    } else {
        let (p3, p4) = passive_linear_coefficients(p);
        exp_part(ls) + 0.5 * p3 * (stretch * stretch - ls * ls) + p4 * (stretch - ls)
    };
    p.sigma_max_pa * w
}

/// Force-velocity factor fV for a fibre stretch rate `stretch_rate` (1/s),
/// <= 1 in shortening: 0 for u <= -1 (u = lambda_dot / (v_max l_opt)),
/// Hill's hyperbola (1 + u) / (1 - u / k) for -1 < u < 0, the eccentric
/// branch 1 + (f_ecc - 1) u / (u + k_e) from u = 0 (1 where k_e <= 0).
#[inline(always)]
pub fn force_velocity<W: Wide>(p: &FibreParams, stretch_rate: W) -> W {
    let u = stretch_rate / W::splat(p.vmax_per_s * p.optimal_stretch);
    let (zero, one) = (W::splat(0.0), W::splat(1.0));
    let k_e = (p.eccentric_plateau - 1.0) * p.hill_k / (1.0 + p.hill_k);
    let mut f = if k_e <= 0.0 {
        one
    } else {
        one + W::splat(p.eccentric_plateau - 1.0) * u / (u + W::splat(k_e))
    };
    let shortening = u.lt(zero);
    if W::any(shortening) {
        f = W::blend(shortening, (one + u) / (one - u / W::splat(p.hill_k)), f);
    }
    W::blend(u.le(W::splat(-1.0)), zero, f)
}

/// dfV/du at u = 0 (u = lambda_dot / (v_max l_opt)): 1 + 1/k, the slope of
/// Hill's hyperbola and, by the choice of k_e, of the eccentric branch.
pub fn force_velocity_slope(p: &FibreParams) -> f64 {
    1.0 + 1.0 / p.hill_k
}

/// The contractile element's time constant tau = eps_se fV'(0) / (v_max l_opt), s:
/// the ratio of the fibre's viscosity eta = sigma_max a fL fV'(0) / (v_max l_opt)
/// to the series element's stiffness sigma_max a fL / eps_se.
pub fn contractile_time_constant(p: &FibreParams) -> f64 {
    p.series_elastic_strain * force_velocity_slope(p) / (p.vmax_per_s * p.optimal_stretch)
}

/// The contractile rate after a step of `h` s from `previous`, the fibre
/// stretch rate `stretch_rate` held over the step (exact):
/// r = lambda_dot + (r_old - lambda_dot) exp(-h / tau), 1/s.
#[inline]
pub fn contractile_rate(p: &FibreParams, previous: f64, stretch_rate: f64, h: f64) -> f64 {
    relax_toward(previous, stretch_rate, contractile_decay(p, h))
}

/// exp(-h / tau): the share of its departure from the stretch rate that a
/// contractile rate keeps over a step of `h` s.
#[inline]
pub fn contractile_decay(p: &FibreParams, h: f64) -> f64 {
    (-h / contractile_time_constant(p)).exp()
}

/// [`contractile_rate`] with the decay exp(-h / tau) given
/// ([`contractile_decay`]): r = lambda_dot + (r_old - lambda_dot) decay.
#[inline(always)]
pub fn relax_toward<W: Wide>(previous: W, stretch_rate: W, decay: W) -> W {
    stretch_rate + (previous - stretch_rate) * decay
}

/// Nominal fibre stress s(lambda, r, a), Pa, at the fibre stretch lambda
/// and the contractile rate r (the stretch rate itself in a steady motion).
#[inline(always)]
pub fn fibre_nominal_stress<W: Wide>(
    p: &FibreParams,
    stretch: W,
    stretch_rate: W,
    activation: W,
) -> W {
    W::splat(p.sigma_max_pa)
        * (activation * force_length(p, stretch) * force_velocity(p, stretch_rate)
            + passive(p, stretch))
}

/// Fibre stretch lambda = |F a0| and its rate lambda_dot = (F a0) . (Fdot a0) / lambda.
#[inline(always)]
pub fn fibre_stretch(f: DMat3, f_dot: DMat3, a0: DVec3) -> (f64, f64) {
    let fa = f * a0;
    let stretch = fa.length();
    let rate = fa.dot(f_dot * a0) / stretch;
    (stretch, rate)
}

/// The fibre's first Piola-Kirchhoff stress P_f = (s / lambda) (F a0) (x) a0.
#[inline(always)]
pub fn fibre_first_piola(f: DMat3, a0: DVec3, nominal_stress: f64, stretch: f64) -> DMat3 {
    let fa = f * a0 * (nominal_stress / stretch);
    // outer(fa, a0): column j is fa * a0[j].
    DMat3::from_cols(fa * a0.x, fa * a0.y, fa * a0.z)
}

/// An upper bound of the fibre's tangent stiffness d s / d lambda + s / lambda
/// (Pa) over stretches in (0, max_stretch], for the stable time step, at an
/// activation of at most `max_activation`, with the series elastic
/// element's sigma_max a / eps_se.
pub fn fibre_stiffness_bound(p: &FibreParams, max_activation: f64, max_stretch: f64) -> f64 {
    // |dfL/dl| <= 3.6 on every branch; fV <= f_ecc; fP' is increasing.
    let l = max_stretch.max(1.0);
    let dfp = if l >= p.passive_linear_stretch {
        passive_linear_coefficients(p).0
    } else {
        p.passive_p1 * p.passive_p2 * (p.passive_p2 * (l - 1.0)).exp()
    };
    let active = max_activation * 3.6 / p.optimal_stretch * p.eccentric_plateau;
    // s / lambda <= (a f_ecc + fP(l)) / 0.4 where the active part vanishes below 0.4.
    let secant = (max_activation * p.eccentric_plateau + passive(p, l)) / (0.4 * p.optimal_stretch);
    // The series elastic element's stiffness a fL / eps_se (fL <= 1): the
    // contractile element's Maxwell branch seen by motions faster than tau.
    let series = max_activation / p.series_elastic_strain;
    p.sigma_max_pa * (active + dfp + secant + series)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::ParamSet;
    use crate::simd::{lane, lanes_from_fn, Isa, MAX_LANES};

    /// The curves on a register of lanes against `f64`, to the bit, over
    /// stretches through every branch (the force-length curve's four, the
    /// passive curve's three) and stretch rates through the force-velocity
    /// curve's three, each register holding a mix of branches.
    #[inline(always)]
    fn curves_on_lanes_are_the_scalar_curves<W: Wide>() {
        let p = FibreParams::default();
        let eccentric_off = FibreParams {
            eccentric_plateau: 1.0,
            ..FibreParams::default()
        };
        let v = p.vmax_per_s * p.optimal_stretch;
        for k in 0..400 {
            // Stretches 0.2 to 2.2 and rates -2 v to +2 v, scrambled over the lanes.
            let x = |i: usize| ((k * MAX_LANES + i) * 7919 % 3200) as f64 / 3200.0;
            let stretch: W = lanes_from_fn(|i| 0.2 + 2.0 * x(i));
            let rate: W = lanes_from_fn(|i| v * (4.0 * x(i + 3) - 2.0));
            let level: W = lanes_from_fn(|i| x(i + 5));
            let r0: W = lanes_from_fn(|i| 3.0 * x(i + 1) - 1.5);
            for i in 0..W::N {
                let (l, r, a, q) = (lane(stretch, i), lane(rate, i), lane(level, i), lane(r0, i));
                let same = |got: W, want: f64| {
                    assert_eq!(
                        lane(got, i).to_bits(),
                        want.to_bits(),
                        "stretch {l}, rate {r}"
                    )
                };
                same(force_length(&p, stretch), force_length(&p, l));
                same(force_velocity(&p, rate), force_velocity(&p, r));
                same(
                    force_velocity(&eccentric_off, rate),
                    force_velocity(&eccentric_off, r),
                );
                same(passive(&p, stretch), passive(&p, l));
                same(
                    fibre_nominal_stress(&p, stretch, rate, level),
                    fibre_nominal_stress(&p, l, r, a),
                );
                same(
                    relax_toward(r0, rate, W::splat(0.3)),
                    relax_toward(q, r, 0.3),
                );
            }
        }
    }

    #[test]
    fn curves_on_every_instruction_set_are_the_scalar_curves() {
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "avx2")]
            unsafe fn on_avx2() {
                curves_on_lanes_are_the_scalar_curves::<crate::simd::F64x4>()
            }
            #[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2")]
            unsafe fn on_avx512() {
                curves_on_lanes_are_the_scalar_curves::<crate::simd::F64x8>()
            }
            curves_on_lanes_are_the_scalar_curves::<crate::simd::F64x2>();
            if Isa::Avx2.available() {
                // SAFETY: the processor runs AVX2 (checked).
                unsafe { on_avx2() }
            }
            if Isa::Avx512.available() {
                // SAFETY: the processor runs AVX-512 F, DQ, VL (checked).
                unsafe { on_avx512() }
            }
        }
        // The branches were all taken: the curves' values at the edges.
        let p = FibreParams::default();
        assert_eq!(force_length(&p, 0.3 * p.optimal_stretch), 0.0);
        assert!(force_length(&p, 0.5 * p.optimal_stretch) > 0.0);
        assert!(force_length(&p, 1.5 * p.optimal_stretch) > 0.0);
        assert!(passive(&p, 1.2) > 0.0 && passive(&p, 2.0) > passive(&p, 1.5));
    }

    #[test]
    fn curves_have_their_documented_values() {
        let p = FibreParams::default();
        assert_eq!(force_length(&p, 1.0), 1.0);
        assert!((force_length(&p, 0.6) - 0.36).abs() < 1e-12);
        assert_eq!(force_length(&p, 0.3), 0.0);
        assert_eq!(force_length(&p, 1.7), 0.0);
        assert_eq!(passive(&p, 0.9), 0.0);
        assert_eq!(force_velocity(&p, 0.0), 1.0);
        assert!(force_velocity(&p, -1.0) < 1.0);
        assert!(force_velocity(&p, 1.0) > 1.0 && force_velocity(&p, 1e6) <= 1.8);
        assert_eq!(force_velocity(&p, -20.0), 0.0);
        // Slope continuity of fV at zero.
        let h = 1e-7;
        let left = (force_velocity(&p, 0.0) - force_velocity(&p, -h)) / h;
        let right = (force_velocity(&p, h) - force_velocity(&p, 0.0)) / h;
        assert!((left - right).abs() < 1e-4 * left.abs(), "{left} {right}");
    }

    #[test]
    fn passive_stress_is_the_derivative_of_passive_energy() {
        let p = FibreParams::default();
        for l in [0.8, 1.05, 1.2, 1.39, 1.41, 1.7] {
            let h = 1e-6;
            let fd = (passive_energy(&p, l + h) - passive_energy(&p, l - h)) / (2.0 * h);
            let an = p.sigma_max_pa * passive(&p, l);
            assert!(
                (fd - an).abs() < 1e-5 * (1.0 + an.abs()),
                "l = {l}: {fd} vs {an}"
            );
        }
    }

    #[test]
    fn fibre_piola_is_the_derivative_of_passive_energy_in_f() {
        let p = FibreParams::default();
        let a0 = DVec3::new(1.0, 2.0, -0.5).normalize();
        let f = DMat3::from_cols(
            DVec3::new(1.2, 0.1, 0.05),
            DVec3::new(0.1, 1.3, 0.0),
            DVec3::new(0.0, 0.2, 1.1),
        );
        let energy = |f: DMat3| passive_energy(&p, (f * a0).length());
        let (l, _) = fibre_stretch(f, DMat3::ZERO, a0);
        let pf = fibre_first_piola(f, a0, fibre_nominal_stress(&p, l, 0.0, 0.0), l);
        let h = 1e-6;
        for c in 0..3 {
            for r in 0..3 {
                let mut fp = f;
                let mut fm = f;
                fp.col_mut(c)[r] += h;
                fm.col_mut(c)[r] -= h;
                let fd = (energy(fp) - energy(fm)) / (2.0 * h);
                let an = pf.col(c)[r];
                assert!(
                    (fd - an).abs() < 1e-4 * (1.0 + an.abs()),
                    "({r},{c}): {fd} vs {an}"
                );
            }
        }
    }

    /// A fibre stretched at a constant rate: the contractile rate relaxes
    /// toward it as 1 - exp(-t / tau) (exactly, whatever the step), so the
    /// active stress approaches Hill's fV(lambda_dot) within exp(-5) of the
    /// isometric difference after 5 tau, in shortening and lengthening.
    #[test]
    fn constant_rate_stretch_approaches_the_hill_stress_after_a_few_tau() {
        let p = FibreParams::default();
        let tau = contractile_time_constant(&p);
        assert!((tau - 0.04 * 5.0 / 10.0).abs() < 1e-15, "tau {tau}");
        let (stretch, a) = (1.05, 0.7);
        for rate in [-2.0, -0.5, 0.5, 3.0] {
            let hill = fibre_nominal_stress(&p, stretch, rate, a);
            let isometric = fibre_nominal_stress(&p, stretch, 0.0, a);
            for h in [1e-5, 7e-4, 0.013] {
                let mut r = 0.0;
                let mut t = 0.0;
                while t < 5.0 * tau {
                    r = contractile_rate(&p, r, rate, h);
                    t += h;
                }
                let want = rate * (1.0 - (-t / tau).exp());
                assert!((r - want).abs() < 1e-12 * rate.abs(), "{r} vs {want}");
                let s = fibre_nominal_stress(&p, stretch, r, a);
                let left = (s - hill).abs() / (isometric - hill).abs();
                assert!(left < 1.05 * (-5.0f64).exp(), "rate {rate}, h {h}: {left}");
            }
            // Slower than tau the fibre is Hill's.
            let mut r = 0.0;
            for _ in 0..1000 {
                r = contractile_rate(&p, r, rate, tau / 10.0);
            }
            assert!((fibre_nominal_stress(&p, stretch, r, a) - hill).abs() < 1e-9 * hill.abs());
        }
        let mut bad = p;
        bad.series_elastic_strain = 0.001;
        assert!(bad.validate().is_err());
    }

    #[test]
    fn uniaxial_fibre_stress_is_nominal() {
        // Stretch along the fibre: P_f11 = s.
        let p = FibreParams::default();
        let a0 = DVec3::X;
        let f = DMat3::from_diagonal(DVec3::new(1.2, 1.0 / 1.2f64.sqrt(), 1.0 / 1.2f64.sqrt()));
        let s = fibre_nominal_stress(&p, 1.2, 0.0, 0.3);
        let pf = fibre_first_piola(f, a0, s, 1.2);
        assert!((pf.x_axis.x - s).abs() < 1e-9 * s);
    }
}
