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
//! Time integration over a step of length h, exact when S_iso varies
//! linearly in time over the step (an exponential integrator):
//!
//! Q_i(n+1) = exp(-h/tau_i) Q_i(n) + g_i (tau_i/h) (1 - exp(-h/tau_i)) (S_iso(n+1) - S_iso(n)),
//!
//! with the factor (tau/h)(1 - exp(-h/tau)) -> 1 as h -> 0. The internal
//! variables of one material point are S_iso(n) and the Q_i(n), symmetric
//! tensors stored as [xx, yy, zz, xy, yz, zx]: [`HISTORY_STRIDE`] floats.
//! The WGSL twin is `shaders/terms/prony.wgsl`.

use crate::params::Range;
use glam::{DMat3, DVec3};

/// The most Prony terms a material may have.
pub const MAX_PRONY_TERMS: usize = 3;

/// Floats of internal variables per material point: S_iso and each Q_i.
pub const HISTORY_STRIDE: usize = 6 * (1 + MAX_PRONY_TERMS);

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
    }
}

/// The f32 twin of [`PronySeries`] in `shaders/terms/prony.wgsl` (each
/// series a vec4, the fourth component unused).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct PronyGpu {
    pub g: [f32; 4],
    pub tau_s: [f32; 4],
}

impl PronyGpu {
    /// Each member's name and byte offset, for the layout test.
    pub fn members() -> Vec<(&'static str, usize)> {
        vec![
            ("g", std::mem::offset_of!(PronyGpu, g)),
            ("tau_s", std::mem::offset_of!(PronyGpu, tau_s)),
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
        out
    }
}

impl PronySeries {
    /// Whether any term is active.
    pub fn is_active(&self) -> bool {
        self.g.iter().any(|&g| g > 0.0)
    }

    /// 1 + sum g_i: the ratio of the instantaneous to the equilibrium modulus.
    pub fn instantaneous_factor(&self) -> f64 {
        1.0 + self.g.iter().map(|g| g.max(0.0)).sum::<f64>()
    }

    /// The relaxation function 1 + sum g_i exp(-t / tau_i) of a strain step.
    pub fn relaxation(&self, t: f64) -> f64 {
        1.0 + self
            .g
            .iter()
            .zip(&self.tau_s)
            .map(|(g, tau)| g * (-t / tau).exp())
            .sum::<f64>()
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
/// and the step `h` (s), writes the new internal variables into `next` and
/// returns sum_i Q_i(n+1), the non-equilibrium second Piola-Kirchhoff stress.
#[inline]
pub fn update(prony: &PronySeries, s_iso: DMat3, h: f64, prev: &[f64], next: &mut [f64]) -> DMat3 {
    let s_old = sym_from_slice(&prev[0..6]);
    let ds = s_iso - s_old;
    let mut total = DMat3::ZERO;
    next[0..6].copy_from_slice(&sym_to_array(s_iso));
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
        let q = sym_from_slice(&prev[lo..lo + 6]) * decay + ds * (g * factor);
        next[lo..lo + 6].copy_from_slice(&sym_to_array(q));
        total += q;
    }
    total
}

/// The viscous first Piola-Kirchhoff stress F sum_i Q_i(n) at deformation
/// `f`, from the internal variables `prev` of the previous step, `h`
/// seconds before; writes the new internal variables to `next`. The Q_i
/// are driven by the isochoric stress of the Yeoh law `yeoh`,
/// S_iso = F^-1 P_iso(F). Zero (and `next` untouched) when the series has
/// no active term.
#[inline]
pub fn viscous_stress(
    prony: &PronySeries,
    yeoh: &super::yeoh::YeohParams,
    f: DMat3,
    h: f64,
    prev: &[f64],
    next: &mut [f64],
) -> DMat3 {
    if !prony.is_active() {
        return DMat3::ZERO;
    }
    let s_iso = f.inverse() * super::yeoh::first_piola(yeoh, f);
    f * update(prony, s_iso, h, prev, next)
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
        };
        let s1 = DMat3::from_diagonal(DVec3::new(2.0, -1.0, -1.0));
        let mut prev = [0.0; HISTORY_STRIDE];
        let mut next = [0.0; HISTORY_STRIDE];
        let q0 = update(&p, s1, 0.0, &prev, &mut next);
        prev = next;
        assert!(((s1 + q0).x_axis.x / 2.0 - p.instantaneous_factor()).abs() < 1e-12);
        let mut t = 0.0;
        for h in [0.01, 0.2, 1.0, 3.0] {
            let q = update(&p, s1, h, &prev, &mut next);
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
        };
        // S_iso = t: Q(t) = g tau (1 - exp(-t/tau)).
        let run = |n: usize| {
            let mut prev = [0.0; HISTORY_STRIDE];
            let mut next = [0.0; HISTORY_STRIDE];
            let mut q = DMat3::ZERO;
            for k in 1..=n {
                let t = 2.0 * k as f64 / n as f64;
                q = update(&p, DMat3::IDENTITY * t, 2.0 / n as f64, &prev, &mut next);
                prev = next;
            }
            q.x_axis.x
        };
        let exact = 0.5 * (1.0 - (-4.0f64).exp());
        assert!((run(3) - exact).abs() < 1e-12);
        assert!((run(100) - exact).abs() < 1e-12);
    }
}
