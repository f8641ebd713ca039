//! Finite-strain viscoelasticity: a Prony series on the isochoric stress
//! (Simo 1987; in the form of Holzapfel, "Nonlinear Solid Mechanics", 2000,
//! section 6.10).
//!
//! The hyperelastic law (Yeoh, with the optional Mooney-Rivlin C01 term) is
//! the *equilibrium* (long-term) response. Each Prony term i adds a
//! non-equilibrium second Piola-Kirchhoff stress Q_i, driven by the
//! isochoric elastic stress S_iso = F^-1 P_iso:
//!
//! dQ_i/dt + Q_i / tau_i = g_i dS_iso/dt,     Q_i(0) = 0,
//! S = S_vol + S_iso + sum_i Q_i,             P = F S.
//!
//! The instantaneous modulus is (1 + sum g_i) times the equilibrium one; a
//! step in strain relaxes as 1 + sum g_i exp(-t / tau_i). The volumetric
//! penalty and the muscle fibres are not viscous.
//!
//! Strain-dependent relaxation (nonlinear viscoelasticity): the weights
//! may depend on the isochoric strain through I1bar = J^-2/3 tr C,
//!
//! dQ_i/dt + Q_i / tau_i = g_i w(I1bar) dS_iso/dt,   w = max(0, 1 + beta (I1bar - 3)),
//!
//! so that a strain step to I1bar relaxes by the fraction
//! sum g_i w / (1 + sum g_i w): more the further the tissue was deformed
//! when beta > 0, less when beta < 0. beta = 0 (the default) is the
//! quasi-linear series above. The weight of a step is the mean of its
//! values at both ends (the trapezoidal rule; exact for w = 1).
//!
//! Time integration over a step of length h, exact when S_iso varies
//! linearly in time over the step (an exponential integrator):
//!
//! Q_i(n+1) = exp(-h/tau_i) Q_i(n) + g_i (tau_i/h) (1 - exp(-h/tau_i)) (S_iso(n+1) - S_iso(n)),
//!
//! with the factor (tau/h)(1 - exp(-h/tau)) -> 1 as h -> 0, and g_i times
//! (w(n) + w(n+1)) / 2 when the relaxation depends on the strain. The
//! internal variables of one material point are S_iso(n) and the Q_i(n),
//! symmetric tensors stored as [xx, yy, zz, xy, yz, zx], then I1bar(n) - 3:
//! [`HISTORY_STRIDE`] floats (all zero at rest). The WGSL twin is
//! `shaders/terms/prony.wgsl`.

use crate::params::Range;
use glam::{DMat3, DVec3};

/// The most Prony terms a material may have.
pub const MAX_PRONY_TERMS: usize = 3;

/// Floats of internal variables per material point: S_iso, each Q_i and
/// I1bar - 3.
pub const HISTORY_STRIDE: usize = STRAIN_SLOT + 1;

/// Where I1bar(n) - 3 sits among a material point's internal variables.
pub const STRAIN_SLOT: usize = 6 * (1 + MAX_PRONY_TERMS);

crate::params::parameters! {
    /// A Prony series (scenario section `[material.prony]`): relative
    /// moduli g_i and relaxation times tau_i. Terms with g_i = 0 are
    /// inactive; by default there are none (purely elastic tissue).
    pub struct PronySeries {
        /// The relative moduli g_i of the terms, dimensionless.
        g: [f64; MAX_PRONY_TERMS] = [0.0; MAX_PRONY_TERMS], unit "-", range Range::closed(0.0, 100.0),
            source "0: the chapter's tissue is elastic", short "g";
        /// The relaxation times tau_i, s.
        tau_s: [f64; MAX_PRONY_TERMS] = [1.0; MAX_PRONY_TERMS], unit "s", range Range::closed(1e-6, 1e7),
            source "1 s (unused while g_i = 0)", short "tau";
        /// beta: the strain sensitivity of the relaxation, dimensionless;
        /// each weight is g_i max(0, 1 + beta (I1bar - 3)) (the module doc).
        strain_sensitivity: f64 = 0.0, unit "-", range Range::closed(-100.0, 100.0),
            source "0: quasi-linear viscoelasticity (Fung), relaxation independent of the strain", short "strain_sensitivity";
    }
}

/// The f32 twin of [`PronySeries`] in `shaders/terms/prony.wgsl` (each
/// series a vec4, the fourth component unused).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct PronyGpu {
    pub g: [f32; 4],
    pub tau_s: [f32; 4],
    pub strain_sensitivity: f32,
    pub _pad: [u32; 3],
}

impl PronyGpu {
    /// Each member's name and byte offset, for the layout test.
    pub fn members() -> Vec<(&'static str, usize)> {
        vec![
            ("g", std::mem::offset_of!(PronyGpu, g)),
            ("tau_s", std::mem::offset_of!(PronyGpu, tau_s)),
            (
                "strain_sensitivity",
                std::mem::offset_of!(PronyGpu, strain_sensitivity),
            ),
        ]
    }
}

impl PronySeries {
    /// The f32 twin the GPU reads.
    pub fn gpu(&self) -> PronyGpu {
        let mut out = PronyGpu::default();
        for i in 0..MAX_PRONY_TERMS {
            out.g[i] = self.g[i] as f32;
            out.tau_s[i] = self.tau_s[i] as f32;
        }
        out.strain_sensitivity = self.strain_sensitivity as f32;
        out
    }
}

impl PronySeries {
    /// Whether any term is active.
    pub fn is_active(&self) -> bool {
        self.g.iter().any(|&g| g > 0.0)
    }

    /// 1 + sum g_i: the ratio of the instantaneous to the equilibrium
    /// modulus near the reference state.
    pub fn instantaneous_factor(&self) -> f64 {
        self.instantaneous_factor_at(0.0)
    }

    /// 1 + sum g_i w(I1bar): the ratio of the instantaneous to the
    /// equilibrium modulus at I1bar - 3 = `i1m3`.
    pub fn instantaneous_factor_at(&self, i1m3: f64) -> f64 {
        1.0 + self.g.iter().map(|g| g.max(0.0)).sum::<f64>() * self.strain_weight(i1m3)
    }

    /// The weights' strain factor w = max(0, 1 + beta (I1bar - 3)) at
    /// I1bar - 3 = `i1m3` (1 for every strain when beta = 0).
    #[inline]
    pub fn strain_weight(&self, i1m3: f64) -> f64 {
        (1.0 + self.strain_sensitivity * i1m3).max(0.0)
    }

    /// The relaxation function 1 + sum g_i w exp(-t / tau_i) of a strain
    /// step to I1bar - 3 = `i1m3`.
    pub fn relaxation_at(&self, i1m3: f64, t: f64) -> f64 {
        let w = self.strain_weight(i1m3);
        1.0 + self
            .g
            .iter()
            .zip(&self.tau_s)
            .map(|(g, tau)| g * w * (-t / tau).exp())
            .sum::<f64>()
    }

    /// The relaxation function 1 + sum g_i exp(-t / tau_i) of a small
    /// strain step.
    pub fn relaxation(&self, t: f64) -> f64 {
        self.relaxation_at(0.0, t)
    }
}

/// A symmetric matrix as [xx, yy, zz, xy, yz, zx].
#[inline]
pub fn sym_to_array(m: DMat3) -> [f64; 6] {
    [
        m.x_axis.x,
        m.y_axis.y,
        m.z_axis.z,
        0.5 * (m.y_axis.x + m.x_axis.y),
        0.5 * (m.z_axis.y + m.y_axis.z),
        0.5 * (m.x_axis.z + m.z_axis.x),
    ]
}

/// [xx, yy, zz, xy, yz, zx] as a symmetric matrix.
#[inline]
pub fn sym_from_slice(s: &[f64]) -> DMat3 {
    DMat3::from_cols(
        DVec3::new(s[0], s[3], s[5]),
        DVec3::new(s[3], s[1], s[4]),
        DVec3::new(s[5], s[4], s[2]),
    )
}

/// One step of the recursion: from the internal variables `prev` at the
/// previous time, the new isochoric stress `s_iso` (second Piola-Kirchhoff)
/// at I1bar - 3 = `i1m3` and the step `h` (s), writes the new internal
/// variables into `next` and returns sum_i Q_i(n+1), the non-equilibrium
/// second Piola-Kirchhoff stress.
#[inline]
pub fn update(
    prony: &PronySeries,
    s_iso: DMat3,
    i1m3: f64,
    h: f64,
    prev: &[f64],
    next: &mut [f64],
) -> DMat3 {
    let s_old = sym_from_slice(&prev[0..6]);
    let ds = s_iso - s_old;
    // The trapezoidal weight of the step: 1 exactly when beta = 0.
    let w = 0.5 * (prony.strain_weight(prev[STRAIN_SLOT]) + prony.strain_weight(i1m3));
    let mut total = DMat3::ZERO;
    next[0..6].copy_from_slice(&sym_to_array(s_iso));
    next[STRAIN_SLOT] = i1m3;
    for i in 0..MAX_PRONY_TERMS {
        let lo = 6 * (i + 1);
        let g = prony.g[i];
        if g <= 0.0 {
            next[lo..lo + 6].fill(0.0);
            continue;
        }
        let x = h / prony.tau_s[i];
        let decay = (-x).exp();
        // (1 - e^-x) / x, with its series near 0.
        let factor = if x < 1e-6 {
            1.0 - 0.5 * x
        } else {
            (1.0 - decay) / x
        };
        let q = sym_from_slice(&prev[lo..lo + 6]) * decay + ds * (g * factor * w);
        next[lo..lo + 6].copy_from_slice(&sym_to_array(q));
        total += q;
    }
    total
}

/// The viscous first Piola-Kirchhoff stress F sum_i Q_i(n) at deformation
/// `f`, from the internal variables `prev` of the previous step, `h`
/// seconds before; writes the new internal variables to `next`. The Q_i
/// are driven by the isochoric stress `p_iso` at F (the Yeoh law's and the
/// Ogden terms'), S_iso = F^-1 P_iso(F), weighted at
/// I1bar = J^-2/3 tr(F^T F). Zero (and `next` untouched) when the series
/// has no active term.
#[inline]
pub fn viscous_stress(
    prony: &PronySeries,
    p_iso: DMat3,
    f: DMat3,
    h: f64,
    prev: &[f64],
    next: &mut [f64],
) -> DMat3 {
    if !prony.is_active() {
        return DMat3::ZERO;
    }
    let s_iso = f.inverse() * p_iso;
    let i1m3 = f.determinant().powf(-2.0 / 3.0) * crate::element::trace_ftf(f) - 3.0;
    f * update(prony, s_iso, i1m3, h, prev, next)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A strain step then hold relaxes as the relaxation function, for any
    /// step size.
    #[test]
    fn step_relaxation_is_exact() {
        let p = PronySeries {
            g: [0.5, 0.2, 0.0],
            tau_s: [0.3, 5.0, 1.0],
            ..Default::default()
        };
        let s1 = DMat3::from_diagonal(DVec3::new(2.0, -1.0, -1.0));
        let mut prev = [0.0; HISTORY_STRIDE];
        let mut next = [0.0; HISTORY_STRIDE];
        let q0 = update(&p, s1, 0.0, 0.0, &prev, &mut next);
        prev = next;
        assert!(((s1 + q0).x_axis.x / 2.0 - p.instantaneous_factor()).abs() < 1e-12);
        let mut t = 0.0;
        for h in [0.01, 0.2, 1.0, 3.0] {
            let q = update(&p, s1, 0.0, h, &prev, &mut next);
            prev = next;
            t += h;
            let r = (s1 + q).x_axis.x / 2.0;
            assert!((r - p.relaxation(t)).abs() < 1e-12, "t {t}: {r}");
        }
    }

    /// A linear ramp is integrated exactly whatever the step.
    #[test]
    fn ramp_is_exact_for_any_step() {
        let p = PronySeries {
            g: [1.0, 0.0, 0.0],
            tau_s: [0.5, 1.0, 1.0],
            ..Default::default()
        };
        // S_iso = t: Q(t) = g tau (1 - exp(-t/tau)).
        let run = |n: usize| {
            let mut prev = [0.0; HISTORY_STRIDE];
            let mut next = [0.0; HISTORY_STRIDE];
            let mut q = DMat3::ZERO;
            for k in 1..=n {
                let t = 2.0 * k as f64 / n as f64;
                q = update(
                    &p,
                    DMat3::IDENTITY * t,
                    0.0,
                    2.0 / n as f64,
                    &prev,
                    &mut next,
                );
                prev = next;
            }
            q.x_axis.x
        };
        let exact = 0.5 * (1.0 - (-4.0f64).exp());
        assert!((run(3) - exact).abs() < 1e-12);
        assert!((run(100) - exact).abs() < 1e-12);
    }

    /// With strain-dependent weights the trapezoidal rule converges at
    /// second order on a ramp of S_iso and I1bar together, towards the
    /// integral g int_0^t exp(-(t - s)/tau) w(I(s)) dS(s); a hold after
    /// the ramp decays exactly.
    #[test]
    fn strain_dependent_weights_converge_at_second_order() {
        let p = PronySeries {
            g: [0.8, 0.0, 0.0],
            tau_s: [0.7, 1.0, 1.0],
            strain_sensitivity: 2.5,
        };
        // S_iso = t, I1bar - 3 = 0.4 t^2 over t in [0, 2].
        let run = |n: usize| {
            let mut prev = [0.0; HISTORY_STRIDE];
            let mut next = [0.0; HISTORY_STRIDE];
            let mut q = DMat3::ZERO;
            for k in 1..=n {
                let t = 2.0 * k as f64 / n as f64;
                q = update(
                    &p,
                    DMat3::IDENTITY * t,
                    0.4 * t * t,
                    2.0 / n as f64,
                    &prev,
                    &mut next,
                );
                prev = next;
            }
            (q.x_axis.x, prev)
        };
        // The integral by Simpson's rule on a fine grid:
        // g int_0^2 exp(-(2 - s)/tau) (1 + 2.5 * 0.4 s^2) ds.
        let m = 20_000;
        let f = |s: f64| 0.8 * (-(2.0 - s) / 0.7f64).exp() * (1.0 + 1.0 * s * s);
        let hs = 2.0 / m as f64;
        let mut exact = f(0.0) + f(2.0);
        for i in 1..m {
            exact += if i % 2 == 1 { 4.0 } else { 2.0 } * f(i as f64 * hs);
        }
        exact *= hs / 3.0;
        let e10 = (run(10).0 - exact).abs();
        let e20 = (run(20).0 - exact).abs();
        assert!(e10 > 1e-6, "the weight must change the result: {e10}");
        let order = (e10 / e20).log2();
        assert!((order - 2.0).abs() < 0.15, "order {order} ({e10}, {e20})");
        // A hold at the ramp's end decays as exp(-h / tau), for any h.
        let (q_end, prev) = run(40);
        let mut next = [0.0; HISTORY_STRIDE];
        let q = update(&p, DMat3::IDENTITY * 2.0, 1.6, 0.9, &prev, &mut next);
        assert!((q.x_axis.x - q_end * (-0.9f64 / 0.7).exp()).abs() < 1e-12);
        assert_eq!(next[STRAIN_SLOT], 1.6);
    }

    /// The weight's factor, and its clamp at 0 for a negative sensitivity.
    #[test]
    fn the_strain_weight_is_one_without_sensitivity_and_never_negative() {
        let mut p = PronySeries {
            g: [0.5, 0.0, 0.0],
            ..Default::default()
        };
        for i1m3 in [0.0, 0.3, 7.0] {
            assert_eq!(p.strain_weight(i1m3), 1.0);
        }
        p.strain_sensitivity = -2.0;
        assert!((p.strain_weight(0.25) - 0.5).abs() < 1e-15);
        assert_eq!(p.strain_weight(0.8), 0.0);
        assert!((p.instantaneous_factor_at(0.25) - 1.25).abs() < 1e-15);
        assert!((p.relaxation_at(0.25, 0.0) - 1.25).abs() < 1e-15);
    }
}
