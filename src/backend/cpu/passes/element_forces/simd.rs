//! The element pass on groups of elements at once: each f64 of
//! [`super::element_force`] becomes a [`Wide`] register of one value per
//! element of the group (structure of arrays); the nodal displacements
//! are gathered lane by lane, the element constants loaded whole from
//! [`crate::model::element_groups`].
//!
//! The lanes compute what the scalar pass computes, to the bit: the
//! matrix and vector operations are glam's term for term
//! ([`crate::simd`]), the fibre laws and the contractile rate are the
//! same generic functions as the scalar pass's ([`crate::terms::fibre`]),
//! ln J, J^(-2/3), the Yeoh polynomial and the stiffening are the scalar
//! functions applied lane by lane, and a term is summed in the same
//! order. The tests hold it to that over every
//! element of the full tongue and random states.
//!
//! Where the lane pass does not apply it leaves the work to the scalar
//! pass:
//! - tissue with a Prony series or an Ogden term ([`applies`]);
//! - a group with an element whose Jacobian is not positive (nothing of
//!   the group is written; the scalar pass then reports the element);
//! - the last elements of a range, fewer than a group.
//!
//! A group's elements have between none and several fibres each; the
//! fibre loop runs to the group's largest count, and a lane past its own
//! count keeps its stress as it was (a blend, not an added zero).

use super::{element_forces_range_scalar, Internal, InternalMut, InvertedElement};
use crate::element::hex8;
use crate::model::element_groups::{GroupConstants, GROUP};
use crate::model::state::MusclePeaks;
use crate::model::Model;
use crate::simd::{lanes_from_fn, lanes_map, Isa, LaneMat3, LaneVec3, Wide, MAX_LANES};
use crate::terms::{anisotropy, fibre, yeoh};

/// Whether the lane pass computes `model`'s elements: elastic tissue
/// without the Ogden term (the others run the scalar pass).
pub fn applies(model: &Model) -> bool {
    model.history_stride() == 0
        && !model.tissue.ogden.is_active()
        && model.element_groups.covers(model.n_elements)
}

#[inline(always)]
fn lanes_at<W: Wide>(x: &[f64; GROUP], off: usize) -> W {
    let mut out = [0.0; MAX_LANES];
    out[..W::N].copy_from_slice(&x[off..off + W::N]);
    W::load(&out)
}

#[inline(always)]
fn vec_at<W: Wide>(x: &[[f64; GROUP]; 3], off: usize) -> LaneVec3<W> {
    LaneVec3 {
        x: lanes_at(&x[0], off),
        y: lanes_at(&x[1], off),
        z: lanes_at(&x[2], off),
    }
}

/// Elements `e0 .. e0 + W::N` into `out` (W::N entries) and their contractile
/// rates into `next` (the group's slots), or false, with nothing written,
/// when one of them has J <= 0 (or not finite).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn group<W: Wide>(
    model: &Model,
    e0: usize,
    u: &[[f64; 3]],
    v: &[[f64; 3]],
    activation: &[f64],
    prev: Internal,
    next: &mut InternalMut,
    peaks: Option<&MusclePeaks>,
    out: &mut [[[f64; 3]; 8]],
    gc: &GroupConstants,
) -> bool {
    let off = e0 % GROUP;
    let l = W::N;
    let conn = |i: usize| &model.elements[e0 + i];

    // F = I + sum_a u_a (x) B_a, Fdot = sum_a v_a (x) B_a
    // (crate::element::deformation_gradient).
    let mut f = LaneMat3::<W>::identity();
    let mut f_dot = LaneMat3::<W>::zero();
    for a in 0..8 {
        let ua = LaneVec3::from_fn(|i| u[conn(i)[a] as usize]);
        let va = LaneVec3::from_fn(|i| v[conn(i)[a] as usize]);
        let ba: LaneVec3<W> = vec_at(&gc.gradients[a], off);
        f.x_axis += ua.scale(ba.x);
        f.y_axis += ua.scale(ba.y);
        f.z_axis += ua.scale(ba.z);
        f_dot.x_axis += va.scale(ba.x);
        f_dot.y_axis += va.scale(ba.y);
        f_dot.z_axis += va.scale(ba.z);
    }
    // cof F = J F^-T by columns (crate::element::inverse_transpose_and_det);
    // J = F.x . cof.x, which is also glam's determinant.
    let cof = LaneMat3::from_cols(
        f.y_axis.cross(f.z_axis),
        f.z_axis.cross(f.x_axis),
        f.x_axis.cross(f.y_axis),
    );
    let j = f.x_axis.dot(cof.x_axis);
    if j.store()[..l].iter().any(|&j| !(j > 0.0) || !j.is_finite()) {
        return false;
    }
    let f_inv_t = cof.scale(W::splat(1.0) / j);
    let ln_j = lanes_map(j, f64::ln);

    // The stress (super::element_stress).
    let t = &model.tissue;
    // Yeoh (yeoh::first_piola_and_i1bar).
    let i1 = f.x_axis.length_squared() + f.y_axis.length_squared() + f.z_axis.length_squared();
    let j23 = lanes_map(ln_j, |x| (-2.0 / 3.0 * x).exp());
    let i1bar = j23 * i1;
    let w1 = lanes_map(i1bar, |x| yeoh::dw_di1bar(&t.yeoh, x - 3.0));
    let mut p_iso = (f - f_inv_t.scale(i1 / W::splat(3.0))).scale(W::splat(2.0) * w1 * j23);
    if t.yeoh.c01_pa != 0.0 {
        let c = f.transpose().mul_mat3(&f);
        let tr_cc =
            c.x_axis.length_squared() + c.y_axis.length_squared() + c.z_axis.length_squared();
        let i2 = W::splat(0.5) * (i1 * i1 - tr_cc);
        p_iso += (f.scale(i1) - f.mul_mat3(&c) - f_inv_t.scale(W::splat(2.0 / 3.0) * i2))
            .scale(W::splat(2.0 * t.yeoh.c01_pa) * j23 * j23);
    }
    let stiffening: W = lanes_from_fn(|i| model.element_stiffening(e0 + i, activation));
    // volumetric::first_piola: kappa ln J F^-T.
    let mut p =
        p_iso.scale(stiffening) + f_inv_t.scale(W::splat(t.volumetric.bulk_modulus_pa) * ln_j);

    // The fibres, k-th of each element in turn.
    let (mut lo, mut count) = ([0usize; MAX_LANES], [0usize; MAX_LANES]);
    for i in 0..l {
        lo[i] = model.fibre_offsets[e0 + i] as usize;
        count[i] = model.fibre_offsets[e0 + i + 1] as usize - lo[i];
    }
    let slot0 = lo[0];
    let most = count[..l].iter().copied().max().unwrap_or(0);
    for k in 0..most {
        let mut has = [false; MAX_LANES];
        for i in 0..l {
            has[i] = k < count[i];
        }
        let entry = |i: usize| &model.fibres[if has[i] { lo[i] + k } else { lo[0] }];
        // A lane without a k-th fibre computes with some fibre of the
        // model (lo[0] exists: `most` > 0 needs one) and discards it.
        let a0 = LaneVec3::from_fn(|i| {
            if has[i] {
                entry(i).direction
            } else {
                [1.0, 0.0, 0.0]
            }
        });
        // fibre::fibre_stretch.
        let fa = f.mul_vec3(a0);
        let stretch = fa.length();
        let rate = fa.dot(f_dot.mul_vec3(a0)) / stretch;
        // The contractile rates (fibre::relax_toward), written back lane
        // by lane; the fibre laws on all lanes at once.
        let mut tissue = [false; MAX_LANES];
        let mut previous = [0.0; MAX_LANES];
        let mut level = [0.0; MAX_LANES];
        for i in (0..l).filter(|&i| has[i]) {
            previous[i] = prev.rates[lo[i] + k];
            let e = entry(i);
            if e.channel == anisotropy::TISSUE_FIBRE {
                tissue[i] = true;
            } else {
                level[i] = activation[e.channel as usize];
            }
        }
        let r = fibre::relax_toward(W::load(&previous), rate, W::splat(prev.decay));
        let r_lanes = r.store();
        for i in (0..l).filter(|&i| has[i]) {
            next.rates[lo[i] - slot0 + k] = r_lanes[i];
        }
        let mut s = fibre::fibre_nominal_stress(&model.fibre, stretch, r, W::load(&level));
        if tissue.iter().any(|&x| x) {
            // The tissue's passive reinforcement: not a muscle's fibre.
            let reinforcement = anisotropy::nominal_stress(&t.anisotropy, stretch);
            s = W::blend(W::mask_from(&tissue), reinforcement, s);
        }
        // fibre::fibre_first_piola: (s / lambda) (F a0) (x) a0.
        let fs = fa.scale(s / stretch);
        let p_f = LaneMat3::from_cols(fs.scale(a0.x), fs.scale(a0.y), fs.scale(a0.z));
        p = LaneMat3::blend(W::mask_from(&has), &(p + p_f), &p);
    }
    if let Some(peaks) = peaks {
        peaks.observe_lanes(e0, &f, j, &p, i1bar);
    }

    // The nodal forces (super::element_force, hourglass::modes,
    // hourglass::accumulate_forces).
    let v0: W = lanes_at(&gc.volumes, off);
    let kk = |x: usize| lanes_at::<W>(&gc.hourglass_stiffness[x], off);
    let k = LaneMat3::from_cols(
        LaneVec3 {
            x: kk(0),
            y: kk(3),
            z: kk(5),
        },
        LaneVec3 {
            x: kk(3),
            y: kk(1),
            z: kk(4),
        },
        LaneVec3 {
            x: kk(5),
            y: kk(4),
            z: kk(2),
        },
    )
    .scale(stiffening);
    let mut ua = [LaneVec3::<W>::zero(); 8];
    for (a, x) in ua.iter_mut().enumerate() {
        *x = LaneVec3::from_fn(|i| u[conn(i)[a] as usize]);
    }
    let h_dot_u = hex8::hourglass_sums(&ua);
    let displacement_gradient = f - LaneMat3::identity();
    let mut m = p.scale(-v0);
    let mut w = [LaneVec3::<W>::zero(); 4];
    for mode in 0..4 {
        let d: LaneVec3<W> = vec_at(&gc.hourglass_moments[mode], off);
        let q = h_dot_u[mode].scale(W::splat(0.125)) - displacement_gradient.mul_vec3(d);
        let wk = k.mul_vec3(q);
        m += LaneMat3::from_cols(wk.scale(d.x), wk.scale(d.y), wk.scale(d.z));
        w[mode] = wk.scale(W::splat(0.125));
    }
    for a in 0..8 {
        let mut f_a = m.mul_vec3(vec_at(&gc.gradients[a], off));
        for (mode, h) in hex8::HOURGLASS_BASE.iter().enumerate() {
            f_a = f_a - w[mode].scale(W::splat(h[a]));
        }
        let (x, y, z) = (f_a.x.store(), f_a.y.store(), f_a.z.store());
        for (i, o) in out.iter_mut().enumerate().take(l) {
            o[a] = [x[i], y[i], z[i]];
        }
    }
    true
}

/// The pass over elements `lo .. lo + out.len()` in groups of `W::N`, as
/// [`super::element_forces_range_scalar`] (same arguments, same results).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn range<W: Wide>(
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
    let constants = &model.element_groups.0;
    let l = W::N;
    // Groups start at multiples of l (their constants' slots); the
    // elements before the first and after the last go one by one.
    let head = ((l - lo % l) % l).min(out.len());
    let whole = (out.len() - head) / l * l;
    let (first, rest) = out.split_at_mut(head);
    let (groups, tail) = rest.split_at_mut(whole);
    if !first.is_empty() {
        let slots = next.take_elements(model, lo, head);
        bad = bad.or(element_forces_range_scalar(
            model, lo, u, v, activation, prev, slots, peaks, first,
        ));
    }
    for (g, chunk) in groups.chunks_exact_mut(l).enumerate() {
        let e0 = lo + head + g * l;
        let mut slots = next.take_elements(model, e0, l);
        let gc = &constants[e0 / GROUP];
        if !group::<W>(
            model, e0, u, v, activation, prev, &mut slots, peaks, chunk, gc,
        ) {
            let b =
                element_forces_range_scalar(model, e0, u, v, activation, prev, slots, peaks, chunk);
            bad = bad.or(b);
        }
    }
    if !tail.is_empty() {
        let b = element_forces_range_scalar(
            model,
            lo + head + whole,
            u,
            v,
            activation,
            prev,
            next,
            peaks,
            tail,
        );
        bad = bad.or(b);
    }
    bad
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2")]
#[allow(clippy::too_many_arguments)]
unsafe fn range_avx512(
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
    range::<crate::simd::F64x8>(model, lo, u, v, activation, prev, next, peaks, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
unsafe fn range_avx2(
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
    range::<crate::simd::F64x4>(model, lo, u, v, activation, prev, next, peaks, out)
}

/// The lane pass over a range on the instruction set `isa` (which the
/// processor must run: [`Isa::available`]; a set it does not run falls
/// back to the portable build), for a model the lane pass [`applies`] to.
#[allow(clippy::too_many_arguments)]
pub fn element_forces_range_lanes(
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
    debug_assert!(applies(model));
    #[cfg(target_arch = "x86_64")]
    {
        if isa == Isa::Avx512 && isa.available() {
            // SAFETY: the processor runs AVX-512 F, DQ and VL (checked).
            return unsafe { range_avx512(model, lo, u, v, activation, prev, next, peaks, out) };
        }
        if isa == Isa::Avx2 && isa.available() {
            // SAFETY: the processor runs AVX2 (checked).
            return unsafe { range_avx2(model, lo, u, v, activation, prev, next, peaks, out) };
        }
    }
    let _ = isa;
    #[cfg(target_arch = "x86_64")]
    return range::<crate::simd::F64x2>(model, lo, u, v, activation, prev, next, peaks, out);
    #[cfg(not(target_arch = "x86_64"))]
    range::<f64>(model, lo, u, v, activation, prev, next, peaks, out)
}

#[cfg(test)]
mod tests {
    use super::super::InternalState;
    use super::*;
    use crate::mesh::tongue::{generate, Resolution};
    use crate::model::ModelConfig;
    use crate::muscle_names::MuscleName;
    use crate::terms::activation::ActivationCurve;

    /// A small deterministic generator (splitmix64), values in [-1, 1).
    struct Noise(u64);

    impl Noise {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^= z >> 31;
            (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        }
    }

    fn model(res: Resolution, tweak: impl FnOnce(&mut ModelConfig)) -> Model {
        let tongue = generate(res);
        let mut config = ModelConfig {
            activations: [
                "GGA", "GGM", "GGP", "STY", "HG", "VERT", "TRANS", "SL", "IL", "GH", "MH",
            ]
            .iter()
            .map(|m| {
                (
                    MuscleName::parse(m).unwrap(),
                    ActivationCurve::Constant {
                        level: 0.3,
                        start_s: 0.0,
                    },
                )
            })
            .collect(),
            ..ModelConfig::for_tongue(&tongue)
        };
        tweak(&mut config);
        Model::new(&tongue.mesh, &config).unwrap()
    }

    /// Displacements, velocities, internal variables and activations.
    type State = (Vec<[f64; 3]>, Vec<[f64; 3]>, InternalState, Vec<f64>);

    /// A random state of `model`: displacements up to `size` m, velocities
    /// up to 0.05 m/s, contractile rates up to 2 /s, activations in [0, 1].
    fn state(model: &Model, seed: u64, size: f64) -> State {
        let mut noise = Noise(seed);
        let u = (0..model.n_nodes)
            .map(|_| [0; 3].map(|_| size * noise.next()))
            .collect();
        let v = (0..model.n_nodes)
            .map(|_| [0; 3].map(|_| 0.05 * noise.next()))
            .collect();
        let mut internal = InternalState::rest(model);
        for r in internal.rates.iter_mut() {
            *r = 2.0 * noise.next();
        }
        let mut activation = Vec::new();
        model.activations_at(0.0, &mut activation);
        for a in activation.iter_mut() {
            *a = 0.5 * (noise.next() + 1.0);
        }
        (u, v, internal, activation)
    }

    /// The pass over all of `model`'s elements on `isa`, in ranges of
    /// `range` elements (as the team's work items): the forces, the new
    /// rates and the first inverted element.
    fn pass(
        isa: Isa,
        model: &Model,
        (u, v, prev, activation): &State,
        range: usize,
    ) -> (Vec<[[f64; 3]; 8]>, Vec<f64>, Option<InvertedElement>) {
        let mut forces = vec![[[f64::NAN; 3]; 8]; model.n_elements];
        let mut next = InternalState::rest(model);
        let mut rest = next.view_mut();
        let view = prev.view(model, 1e-5);
        let mut bad = None;
        for (k, out) in forces.chunks_mut(range).enumerate() {
            let lo = k * range;
            let slots = rest.take_elements(model, lo, out.len());
            let b = super::super::element_forces_range_on(
                isa, model, lo, u, v, activation, view, slots, None, out,
            );
            bad = bad.or(b);
        }
        (forces, next.rates, bad)
    }

    fn bits(forces: &[[[f64; 3]; 8]]) -> Vec<u64> {
        forces
            .iter()
            .flatten()
            .flatten()
            .map(|x| x.to_bits())
            .collect()
    }

    /// Every instruction set this processor runs against the scalar pass,
    /// to the bit: forces and contractile rates.
    fn assert_lanes_match_scalar(model: &Model, seeds: &[u64], size: f64) {
        assert!(applies(model));
        for &seed in seeds {
            let s = state(model, seed, size);
            let (f0, r0, bad0) = pass(Isa::Scalar, model, &s, 64);
            assert_eq!(
                bad0, None,
                "seed {seed}: the random state inverts an element"
            );
            for isa in [Isa::Avx512, Isa::Avx2, Isa::Portable] {
                if !isa.available() {
                    continue;
                }
                // 61: ranges that do not fill their last group.
                for range in [64, 61] {
                    let (f, r, bad) = pass(isa, model, &s, range);
                    assert_eq!(bad, None);
                    let (a, b) = (bits(&f0), bits(&f));
                    if let Some(k) = (0..a.len()).find(|&k| a[k] != b[k]) {
                        panic!(
                            "{isa:?}, ranges of {range}, seed {seed}: element {} differs: {:e} against {:e}",
                            k / 24,
                            f64::from_bits(a[k]),
                            f64::from_bits(b[k])
                        );
                    }
                    assert!(
                        r0.iter().zip(&r).all(|(x, y)| x.to_bits() == y.to_bits()),
                        "{isa:?}: contractile rates differ"
                    );
                }
            }
        }
    }

    #[test]
    fn lanes_match_the_scalar_pass_to_the_bit_on_the_full_tongue() {
        let model = model(Resolution::Full, |_| {});
        assert_lanes_match_scalar(&model, &[1, 2], 2e-4);
    }

    /// With the stiffening of active muscle, the Mooney term (C01) and the
    /// tissue's fibre reinforcement, every branch of the lane pass.
    #[test]
    fn lanes_match_the_scalar_pass_with_every_elastic_term() {
        let model = model(Resolution::Coarse, |c| {
            c.fibre.active_stiffness_ratio = 17.7;
            c.tissue.yeoh.c01_pa = 40.0;
            c.tissue.anisotropy.fibre_stiffness_pa = 300.0;
        });
        assert!(model
            .fibres
            .iter()
            .any(|f| f.channel == anisotropy::TISSUE_FIBRE));
        assert_lanes_match_scalar(&model, &[3, 4, 5], 5e-4);
    }

    /// An inverted element in the middle of a group: the lanes leave the
    /// group to the scalar pass, which names the same element and writes
    /// the same forces for the others.
    #[test]
    fn an_inverted_element_is_reported_as_the_scalar_pass_reports_it() {
        let model = model(Resolution::Coarse, |_| {});
        let mut s = state(&model, 7, 1e-4);
        // Fold element 101 over itself: its first node through the opposite corner.
        let conn = model.elements[101];
        for c in 0..3 {
            s.0[conn[0] as usize][c] += 3.0 * (s.0[conn[6] as usize][c] - s.0[conn[0] as usize][c])
                + 0.02 * (c as f64 + 1.0);
        }
        let (f0, r0, bad0) = pass(Isa::Scalar, &model, &s, 64);
        let bad0 = bad0.expect("the folded element inverts");
        for isa in [Isa::Avx512, Isa::Avx2, Isa::Portable] {
            if !isa.available() {
                continue;
            }
            let (f, r, bad) = pass(isa, &model, &s, 64);
            assert_eq!(bad, Some(bad0), "{isa:?}");
            // The inverted element's slots are left as they were (NaN) by both.
            assert_eq!(bits(&f0), bits(&f), "{isa:?}");
            assert!(r0.iter().zip(&r).all(|(x, y)| x.to_bits() == y.to_bits()));
        }
    }
}
