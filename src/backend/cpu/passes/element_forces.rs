//! Pass `element_forces` (twin of `shaders/passes/element_forces.wgsl`).
//!
//! For element e with reference gradients B_a, volume V0, fibres (a0, c):
//!
//! F = I + sum_a u_a (x) B_a,  J = det F (refused if J <= 0),
//! P = s_e P_iso(F) + P_vol(J) + P_v + sum_fibres (s / lambda) (F a0) (x) a0,
//! s_e = 1 + (r - 1) max_c a_c the stiffening of the element's tissue by
//! its active muscles ([`fibre::active_stiffening`]; 1 by default),
//! s = sigma_max (a_c fL(lambda) fV(r) + fP(lambda)) for a muscle's fibre,
//! s = k_f fP(lambda) for the tissue's reinforcement
//! ([`crate::terms::anisotropy`], channel `TISSUE_FIBRE`),
//! f_a = -V0 P B_a - sum_k gamma_ka s_e K_hg q_k,  q_k = sum_b gamma_kb u_b
//! (evaluated through the hourglass moments, see [`element_force`]),
//!
//! f_a being the force the element exerts on its node a.
//!
//! Viscoelastic tissue (a Prony series, [`crate::terms::prony`])
//! adds P_v = F sum_i Q_i, the Q_i being per-element internal variables:
//! the pass reads those of the previous pass ([`Internal::prony`], the
//! flat array of `Model::history_stride()` floats per element, written
//! h = t(n) - t(n-1) before) and writes the new ones
//! ([`InternalMut::prony`]), with S_iso = F^-1 P_iso(F). Each element
//! writes only its own slots; the two arrays are swapped after the pass
//! (ping-pong), so that the pass can be repeated on the same inputs.
//! The output pass and the energy synchronisation make the same update
//! as a trial (nothing stored).
//!
//! The fibres' contractile rates r (one per fibre, [`Internal::rates`])
//! are internal variables of the same kind: the Hill-type stress is
//! s = sigma_max (a_c fL(lambda) fV(r(n)) + fP(lambda)) with
//! r(n) = lambda_dot + (r(n-1) - lambda_dot) exp(-h / tau), the series
//! elastic element of [`crate::terms::fibre`]; the decay exp(-h / tau)
//! is the same for every fibre and is evaluated once per pass
//! ([`Internal::decay`]).
//!
//! A run's pass also keeps each muscle's largest von Mises strain and
//! stress up to date from the F, J and P it has made
//! ([`MusclePeaks::observe_element`]: the stress squared, the strain only
//! where a bound from tr C says it can be a new largest). The WGSL pass
//! does not: the GPU's maxima are read off its output pass between blocks
//! of steps.

pub mod simd;

use crate::element::{deformation_gradient, hex8, inverse_transpose_and_det};
use crate::model::state::MusclePeaks;
use crate::model::Model;
use crate::simd::Isa;
use crate::terms::{anisotropy, fibre, hourglass, ogden, prony, volumetric, yeoh};
use glam::{DMat3, DVec3};
use rayon::prelude::*;

/// The internal variables as the previous element pass left them, flat
/// over every element, and the time h = t(n) - t(n-1) since it ran.
#[derive(Clone, Copy, Debug)]
pub struct Internal<'a> {
    /// h, s (0 at the first step).
    pub h: f64,
    /// exp(-h / tau), tau the contractile element's time constant
    /// ([`fibre::contractile_time_constant`]): how much of its previous
    /// departure from the stretch rate a contractile rate keeps over h.
    pub decay: f64,
    /// Prony internal variables, `Model::history_stride()` floats per
    /// element (empty when the tissue is elastic).
    pub prony: &'a [f64],
    /// The contractile rate r of every fibre (one per entry of
    /// `Model::fibres`), 1/s: see [`crate::terms::fibre`].
    pub rates: &'a [f64],
}

impl<'a> Internal<'a> {
    /// The whole-model buffers `prony` and `rates` (as [`InternalState`]
    /// holds them), read by an element pass of `model` `h` s after they
    /// were written.
    pub fn new(model: &Model, h: f64, prony: &'a [f64], rates: &'a [f64]) -> Internal<'a> {
        Internal {
            h,
            decay: fibre::contractile_decay(&model.fibre, h),
            prony,
            rates,
        }
    }

    /// Element `e`'s slices.
    #[inline]
    pub fn of(&self, model: &Model, e: usize) -> Internal<'a> {
        let s = model.history_stride();
        let lo = model.fibre_offsets[e] as usize;
        let hi = model.fibre_offsets[e + 1] as usize;
        Internal {
            h: self.h,
            decay: self.decay,
            prony: if s == 0 {
                &[]
            } else {
                &self.prony[e * s..(e + 1) * s]
            },
            rates: &self.rates[lo..hi],
        }
    }
}

/// Where an element pass writes the new internal variables (as [`Internal`]).
#[derive(Debug)]
pub struct InternalMut<'a> {
    pub prony: &'a mut [f64],
    pub rates: &'a mut [f64],
}

impl<'a> InternalMut<'a> {
    /// Splits off the slots of the next `n` elements, the first being `e`
    /// (whose slots must lead `self`); `self` keeps the rest.
    pub(crate) fn take_elements(&mut self, model: &Model, e: usize, n: usize) -> InternalMut<'a> {
        let np = n * model.history_stride();
        let nf = (model.fibre_offsets[e + n] - model.fibre_offsets[e]) as usize;
        let (p, prony) = std::mem::take(&mut self.prony).split_at_mut(np);
        let (r, rates) = std::mem::take(&mut self.rates).split_at_mut(nf);
        self.prony = prony;
        self.rates = rates;
        InternalMut { prony: p, rates: r }
    }
}

/// Elements per work item of the parallel element pass.
const CHUNK: usize = 256;

/// The internal variables of a run, owned: what one element pass leaves
/// for the next (see [`Internal`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct InternalState {
    pub prony: Vec<f64>,
    pub rates: Vec<f64>,
}

impl InternalState {
    /// At rest: zero Prony history, zero contractile rates.
    pub fn rest(model: &Model) -> InternalState {
        InternalState {
            prony: vec![0.0; model.history_stride() * model.n_elements],
            rates: vec![0.0; model.fibres.len()],
        }
    }

    /// As read by an element pass of `model` `h` s after they were written.
    pub fn view(&self, model: &Model, h: f64) -> Internal<'_> {
        Internal::new(model, h, &self.prony, &self.rates)
    }

    /// As written by an element pass.
    pub fn view_mut(&mut self) -> InternalMut<'_> {
        InternalMut {
            prony: &mut self.prony,
            rates: &mut self.rates,
        }
    }
}

/// The stress of an element, as [`element_stress`] makes it.
#[derive(Clone, Copy, Debug)]
pub struct ElementStress {
    /// The total first Piola-Kirchhoff stress P, Pa.
    pub first_piola: DMat3,
    /// The largest stretch of the element's fibres (0 without fibres).
    pub max_fibre_stretch: f64,
    /// The isochoric invariant I1bar = J^(-2/3) tr(F^T F) of the tissue's
    /// law.
    pub i1bar: f64,
    /// The stiffening s of the element's tissue by its active muscles
    /// ([`Model::element_stiffening`]; 1 without), which its hourglass
    /// stiffness takes too.
    pub stiffening: f64,
}

/// The total first Piola-Kirchhoff stress of element `e` at F, Fdot, with
/// its internal variables `prev` (the element's slices, see [`Internal::of`]),
/// the largest fibre stretch and I1bar; writes the new internal variables
/// to `next` (None: a trial, nothing is stored). Shared with the output
/// pass.
///
/// Each fibre's contractile rate advances from its previous value toward
/// the fibre stretch rate lambda_dot (from v(n - 1/2)) over h
/// ([`fibre::contractile_rate`]) and the active stress takes fV of the
/// new rate.
#[inline(always)]
pub fn element_stress(
    model: &Model,
    e: usize,
    f: DMat3,
    f_dot: DMat3,
    activation: &[f64],
    prev: Internal,
    next: Option<InternalMut>,
) -> ElementStress {
    let t = &model.tissue;
    let (f_inv_t, j) = inverse_transpose_and_det(f);
    let ln_j = j.ln();
    let (mut p_iso, i1bar) = yeoh::first_piola_and_i1bar(&t.yeoh, f, f_inv_t, ln_j);
    if t.ogden.is_active() {
        p_iso += ogden::first_piola(&t.ogden, f);
    }
    // The active muscles' stiffening scales the elastic isochoric stress;
    // the Prony series below relaxes the passive one.
    let stiffening = model.element_stiffening(e, activation);
    let mut p = p_iso * stiffening + volumetric::first_piola(&t.volumetric, f_inv_t, ln_j);
    let mut max_stretch: f64 = 0.0;
    let lo = model.fibre_offsets[e] as usize;
    let hi = model.fibre_offsets[e + 1] as usize;
    let (next_prony, mut next_rates) = match next {
        Some(n) => (Some(n.prony), Some(n.rates)),
        None => (None, None),
    };
    for (k, entry) in model.fibres[lo..hi].iter().enumerate() {
        let a0 = DVec3::from_array(entry.direction);
        let (stretch, rate) = fibre::fibre_stretch(f, f_dot, a0);
        let r = fibre::relax_toward(prev.rates[k], rate, prev.decay);
        if let Some(out) = next_rates.as_deref_mut() {
            out[k] = r;
        }
        if entry.channel == anisotropy::TISSUE_FIBRE {
            // The tissue's passive reinforcement: not a muscle's fibre.
            let s = anisotropy::nominal_stress(&t.anisotropy, stretch);
            p += fibre::fibre_first_piola(f, a0, s, stretch);
            continue;
        }
        let s = fibre::fibre_nominal_stress(
            &model.fibre,
            stretch,
            r,
            activation[entry.channel as usize],
        );
        p += fibre::fibre_first_piola(f, a0, s, stretch);
        max_stretch = max_stretch.max(stretch);
    }
    if !prev.prony.is_empty() {
        let mut scratch = [0.0; prony::HISTORY_STRIDE];
        let out = match next_prony {
            Some(n) => n,
            None => &mut scratch[..prev.prony.len()],
        };
        p += prony::viscous_stress(&t.prony, p_iso, f, prev.h, prev.prony, out);
    }
    ElementStress {
        first_piola: p,
        max_fibre_stretch: max_stretch,
        i1bar,
        stiffening,
    }
}

/// Writes the element-local nodal forces of element `e` to `out`, or
/// returns its Jacobian when J <= 0 (or not finite; `out` is then left as
/// it was), from its internal variables `prev` (its slices, see
/// [`Internal::of`]); the new ones go to `next` (None: a trial update,
/// nothing stored, as the energy synchronisation needs). Writing in place
/// spares a copy of the 192-byte array per element.
///
/// The hourglass forces are evaluated without the shape vectors gamma_k
/// themselves. With gamma_ka = h_ka / 8 - B_a . d_k, d_k = (h_k . X) / 8
/// (the element's hourglass moments, [`Model::hourglass_moments`]):
///
/// q_k = (h_k . u) / 8 - (F - I) d_k,   w_k = K q_k,
/// f_a = (M - V0 P) B_a - sum_k h_ka w_k / 8,   M = sum_k w_k (x) d_k,
///
/// the same forces as -V0 P B_a - sum_k gamma_ka w_k, but the h_ka are +-1
/// constants: adds instead of multiplies, and the gradient term joins the
/// stress's.
///
/// With `peaks`, the element's von Mises strain and stress are taken into
/// its muscles' maxima ([`MusclePeaks::observe_element`]); a trial passes
/// None.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn element_force(
    model: &Model,
    e: usize,
    u: &[[f64; 3]],
    v: &[[f64; 3]],
    activation: &[f64],
    prev: Internal,
    next: Option<InternalMut>,
    peaks: Option<&MusclePeaks>,
    out: &mut [[f64; 3]; 8],
) -> Result<(), f64> {
    let conn = &model.elements[e];
    let b = &model.gradients[e];
    let (f, f_dot) = deformation_gradient(conn, b, u, v);
    let j = f.determinant();
    if !(j > 0.0) || !j.is_finite() {
        return Err(j);
    }
    let stress = element_stress(model, e, f, f_dot, activation, prev, next);
    let p = stress.first_piola;
    if let Some(peaks) = peaks {
        peaks.observe_element(e, &f, j, &p, stress.i1bar);
    }
    let v0 = model.volumes[e];
    let k = hourglass::tensor(&model.hourglass_stiffness[e]) * stress.stiffening;
    let mut ua = [DVec3::ZERO; 8];
    for (x, &n) in ua.iter_mut().zip(conn) {
        *x = DVec3::from_array(u[n as usize]);
    }
    let moments = &model.hourglass_moments[e];
    let q = hourglass::modes(&ua, f - DMat3::IDENTITY, moments);
    let mut m = p * -v0;
    let w = hourglass::accumulate_forces(k, &q, moments, &mut m);
    for (a, fa) in out.iter_mut().enumerate() {
        let mut f_a = m * DVec3::from_array(b[a]);
        for (mode, h) in hex8::HOURGLASS_BASE.iter().enumerate() {
            f_a -= w[mode] * h[a];
        }
        *fa = f_a.to_array();
    }
    Ok(())
}

/// An element whose Jacobian became <= 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InvertedElement {
    pub element: usize,
    pub jacobian: f64,
}

/// The pass over the elements `lo .. lo + out.len()`: element `lo + i`
/// writes `out[i]`, and its new internal variables to its slots of `next`
/// (which must start at element `lo`'s slots).
/// Returns the lowest-numbered inverted element of the range, the others
/// still done; with `peaks`, each element is taken into its muscles'
/// maxima. The work item of both the thread-pool pass below and the
/// stepping team ([`super::team`]).
///
/// Runs on the processor's widest lanes ([`Isa::detect`], the [`simd`]
/// pass) where they apply, element by element
/// ([`element_forces_range_scalar`]) elsewhere: the same results to the
/// bit.
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn element_forces_range(
    model: &Model,
    lo: usize,
    u: &[[f64; 3]],
    v: &[[f64; 3]],
    activation: &[f64],
    prev: Internal,
    next: InternalMut,
    peaks: Option<&MusclePeaks>,
    out: &mut [[[f64; 3]; 8]],
) -> Option<InvertedElement> {
    element_forces_range_on(
        Isa::detect(),
        model,
        lo,
        u,
        v,
        activation,
        prev,
        next,
        peaks,
        out,
    )
}

/// [`element_forces_range`] on the instruction set `isa` (`Isa::Scalar`:
/// element by element), for comparisons of the two.
#[allow(clippy::too_many_arguments)]
pub fn element_forces_range_on(
    isa: Isa,
    model: &Model,
    lo: usize,
    u: &[[f64; 3]],
    v: &[[f64; 3]],
    activation: &[f64],
    prev: Internal,
    next: InternalMut,
    peaks: Option<&MusclePeaks>,
    out: &mut [[[f64; 3]; 8]],
) -> Option<InvertedElement> {
    if isa != Isa::Scalar && simd::applies(model) {
        simd::element_forces_range_lanes(isa, model, lo, u, v, activation, prev, next, peaks, out)
    } else {
        element_forces_range_scalar(model, lo, u, v, activation, prev, next, peaks, out)
    }
}

/// [`element_forces_range`] element by element ([`element_force`]).
#[allow(clippy::too_many_arguments)]
pub fn element_forces_range_scalar(
    model: &Model,
    lo: usize,
    u: &[[f64; 3]],
    v: &[[f64; 3]],
    activation: &[f64],
    prev: Internal,
    mut next: InternalMut,
    peaks: Option<&MusclePeaks>,
    out: &mut [[[f64; 3]; 8]],
) -> Option<InvertedElement> {
    let mut bad = None;
    for (i, o) in out.iter_mut().enumerate() {
        let e = lo + i;
        let slots = next.take_elements(model, e, 1);
        if let Err(j) = element_force(
            model,
            e,
            u,
            v,
            activation,
            prev.of(model, e),
            Some(slots),
            peaks,
            o,
        ) {
            bad = bad.or(Some(InvertedElement {
                element: e,
                jacobian: j,
            }));
        }
    }
    bad
}

/// Runs the pass over all elements in parallel: reads the internal
/// variables `prev`, writes the new ones to `next` (same sizes). On
/// inversion, reports the lowest-numbered inverted element (deterministic
/// whatever the threads).
pub fn element_forces_with_internal(
    model: &Model,
    u: &[[f64; 3]],
    v: &[[f64; 3]],
    activation: &[f64],
    prev: Internal,
    next: InternalMut,
    forces: &mut [[[f64; 3]; 8]],
) -> Result<(), InvertedElement> {
    element_forces_observed(model, u, v, activation, prev, next, None, forces)
}

/// [`element_forces_with_internal`], each element taken into its
/// muscles' maxima `peaks` (None: none kept), as a run's step does.
#[allow(clippy::too_many_arguments)]
pub fn element_forces_observed(
    model: &Model,
    u: &[[f64; 3]],
    v: &[[f64; 3]],
    activation: &[f64],
    prev: Internal,
    next: InternalMut,
    peaks: Option<&MusclePeaks>,
    forces: &mut [[[f64; 3]; 8]],
) -> Result<(), InvertedElement> {
    // Work items of CHUNK elements, each with its own slots of `next`
    // (split as it goes: nothing is allocated per element or per step
    // beyond this list of a few dozen chunks).
    let n = model.n_elements;
    let mut rest = next;
    let chunks: Vec<(usize, InternalMut)> = (0..n)
        .step_by(CHUNK)
        .map(|lo| (lo, rest.take_elements(model, lo, CHUNK.min(n - lo))))
        .collect();
    let pass = |(out, (lo, next)): (&mut [[[f64; 3]; 8]], (usize, InternalMut))| {
        element_forces_range(model, lo, u, v, activation, prev, next, peaks, out)
    };
    let bad = if crate::backend::cpu::parallel(forces.len()) {
        forces
            .par_chunks_mut(CHUNK)
            .zip(chunks.into_par_iter())
            .filter_map(pass)
            .min_by_key(|b| b.element)
    } else {
        forces
            .chunks_mut(CHUNK)
            .zip(chunks)
            .filter_map(pass)
            .min_by_key(|b| b.element)
    };
    match bad {
        Some(b) => Err(b),
        None => Ok(()),
    }
}

/// The pass from rest internal variables ([`InternalState::rest`]) with
/// h = 0, the new ones discarded: the forces of a first step (contractile
/// rates 0: fV = 1). For an elastic model without active fibres, simply
/// the element forces of (u, v).
pub fn element_forces(
    model: &Model,
    u: &[[f64; 3]],
    v: &[[f64; 3]],
    activation: &[f64],
    forces: &mut [[[f64; 3]; 8]],
) -> Result<(), InvertedElement> {
    let prev = InternalState::rest(model);
    let mut next = prev.clone();
    element_forces_with_internal(
        model,
        u,
        v,
        activation,
        prev.view(model, 0.0),
        next.view_mut(),
        forces,
    )
}
