//! The exponential and the natural logarithm on registers of lanes.
//!
//! The element pass takes ln J, J^(-2/3) = exp(-2/3 ln J) and the fibres'
//! exp(P2 (lambda - 1)) for every element at every step. The C library's
//! functions take one value at a time, so the lane pass once called them
//! lane by lane (about a twelfth of a step's time). These are written once,
//! generic over [`Wide`], from its IEEE-exact operations and bit patterns
//! only: on one lane (`f64`) they are the scalar pass's functions, on eight
//! the lane pass's, and every lane computes what `f64` computes, to the bit.
//!
//! The method is the classic one of Sun's fdlibm (1993), whose Remez
//! coefficients are used:
//!
//! ```text
//! exp x: k = round(x / ln 2), r = x - k ln 2 (ln 2 in two parts, so that
//!        k ln2_hi is exact), |r| <= ln 2 / 2;
//!        c = r - r^2 (P1 + r^2 (P2 + ... + r^2 P5)),
//!        exp r = 1 + r + r c / (2 - c),   exp x = 2^k exp r.
//! ln x:  x = 2^k (1 + f), sqrt(2)/2 <= 1 + f < sqrt(2); s = f / (2 + f),
//!        ln(1 + f) = 2 atanh s = f - f^2/2 + s (f^2/2 + R(s^2)),
//!        R(z) = Lg1 z + Lg2 z^2 + ... + Lg7 z^7,
//!        ln x = k ln2_hi - ((f^2/2 - (s (f^2/2 + R) + k ln2_lo)) - f).
//! ```
//!
//! Each is within one unit in the last place of the exact value (fdlibm's
//! bound), so they agree with the C library's to about one unit (the tests
//! measure it). round(y) is (y + 1.5 2^52) - 1.5 2^52, whose sum also
//! holds k in its low bits, from which 2^(k-1) is built; the exponent and
//! significand of x are its bit fields.
//!
//! Their domains: exp on [-708, 709.78] (where 2^(k-1) and 2 exp r are
//! normal numbers), ln on the positive normal numbers. A lane outside
//! (underflow, overflow, zero, negative, subnormal, infinite, NaN) takes the
//! C library's value, on one lane as on eight, so the edges behave as
//! `f64::exp` and `f64::ln` do.

use super::{lanes_map, Wide};

/// ln 2 in two parts: the first has 32 trailing zero bits, so k ln2_hi is
/// exact for |k| < 2^20.
const LN2_HI: f64 = 0.693_147_180_369_123_8;
const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;

/// 1.5 2^52: y + ROUND rounds y to the nearest integer (for |y| < 2^51)
/// and holds it in the low bits of the sum's pattern.
const ROUND: f64 = 6_755_399_441_055_744.0;
/// 2^52: OR-ed into a small integer's pattern, the float 2^52 + n.
const TWO52: f64 = 4_503_599_627_370_496.0;
/// The significand's 52 bits.
const SIGNIFICAND_BITS: u64 = 0x000f_ffff_ffff_ffff;

/// exp's domain: 2^(k-1) >= 2^-1022 and 2 exp r 2^(k-1) <= f64::MAX.
pub const EXP_LOWEST: f64 = -708.0;
pub const EXP_HIGHEST: f64 = 709.78;

const P1: f64 = 0.166_666_666_666_666_02;
const P2: f64 = -0.002_777_777_777_701_559_3;
const P3: f64 = 6.613_756_321_437_934e-5;
const P4: f64 = -1.653_390_220_546_525_2e-6;
const P5: f64 = 4.138_136_797_057_238_5e-8;

const LG1: f64 = 0.666_666_666_666_673_5;
const LG2: f64 = 0.399_999_999_994_094_2;
const LG3: f64 = 0.285_714_287_436_623_9;
const LG4: f64 = 0.222_221_984_321_497_84;
const LG5: f64 = 0.181_835_721_616_180_5;
const LG6: f64 = 0.153_138_376_992_093_73;
const LG7: f64 = 0.147_981_986_051_165_86;

/// e^x, lane by lane (the module doc).
#[inline(always)]
pub fn exp<W: Wide>(x: W) -> W {
    let inside = W::and(W::splat(EXP_LOWEST).le(x), x.le(W::splat(EXP_HIGHEST)));
    let y = exp_in_domain(x);
    if W::all(inside) {
        y
    } else {
        W::blend(inside, y, lanes_map(x, f64::exp))
    }
}

/// e^x for x in [EXP_LOWEST, EXP_HIGHEST] (elsewhere not e^x).
#[inline(always)]
fn exp_in_domain<W: Wide>(x: W) -> W {
    let c = W::splat;
    let rounded = x * c(std::f64::consts::LOG2_E) + c(ROUND);
    let k = rounded - c(ROUND);
    let hi = x - k * c(LN2_HI);
    let lo = k * c(LN2_LO);
    let r = hi - lo;
    let rr = r * r;
    let poly = rr * (c(P1) + rr * (c(P2) + rr * (c(P3) + rr * (c(P4) + rr * c(P5)))));
    let cr = r - poly;
    let exp_r = c(1.0) - ((lo - (r * cr) / (c(2.0) - cr)) - hi);
    // 2^(k-1): the biased exponent k - 1 + 1023 in the exponent field.
    let half_scale = rounded.bits_add(1022).bits_shl52();
    (exp_r * c(2.0)) * half_scale
}

/// ln x, lane by lane (the module doc).
#[inline(always)]
pub fn ln<W: Wide>(x: W) -> W {
    let inside = W::and(W::splat(f64::MIN_POSITIVE).le(x), x.le(W::splat(f64::MAX)));
    let y = ln_in_domain(x);
    if W::all(inside) {
        y
    } else {
        W::blend(inside, y, lanes_map(x, f64::ln))
    }
}

/// ln x for positive normal x (elsewhere not ln x).
#[inline(always)]
fn ln_in_domain<W: Wide>(x: W) -> W {
    let c = W::splat;
    // x = 2^e m, m in [1, 2): the significand under 1.0's exponent, and
    // the biased exponent read as the float 2^52 + (e + 1023).
    let m = x
        .bits_and(c(f64::from_bits(SIGNIFICAND_BITS)))
        .bits_or(c(1.0));
    let e = (x.bits_shr52().bits_or(c(TWO52)) - c(TWO52)) - c(1023.0);
    let high = c(std::f64::consts::SQRT_2).lt(m);
    let m = W::blend(high, m * c(0.5), m);
    let k = W::blend(high, e + c(1.0), e);
    // 1 + f in [sqrt(2)/2, sqrt(2)]: f = m - 1 is exact.
    let f = m - c(1.0);
    let s = f / (c(2.0) + f);
    let z = s * s;
    let w = z * z;
    let t1 = w * (c(LG2) + w * (c(LG4) + w * c(LG6)));
    let t2 = z * (c(LG1) + w * (c(LG3) + w * (c(LG5) + w * c(LG7))));
    let r = t2 + t1;
    let hfsq = c(0.5) * f * f;
    k * c(LN2_HI) - ((hfsq - (s * (hfsq + r) + k * c(LN2_LO))) - f)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simd::{lane, lanes_from_fn, MAX_LANES};

    /// A small deterministic generator (splitmix64), values in [0, 1).
    struct Noise(u64);

    impl Noise {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^= z >> 31;
            (z >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// How many representable numbers lie between a and b (0: the same).
    fn ulps(a: f64, b: f64) -> u64 {
        if a == b || (a.is_nan() && b.is_nan()) {
            return 0;
        }
        let key = |x: f64| {
            let bits = x.to_bits() as i64;
            if bits < 0 {
                i64::MIN - bits
            } else {
                bits
            }
        };
        key(a).abs_diff(key(b))
    }

    /// Arguments over the whole domain and the element pass's own ranges
    /// (ln J near 1, the fibres' exponent near 0), and the edges.
    fn exp_arguments() -> Vec<f64> {
        let mut noise = Noise(7);
        let mut x: Vec<f64> = (0..200_000)
            .map(|i| match i % 4 {
                0 => EXP_LOWEST + (EXP_HIGHEST - EXP_LOWEST) * noise.next(),
                1 => 20.0 * (noise.next() - 0.5),
                2 => 1e-3 * (noise.next() - 0.5),
                _ => (noise.next() - 0.5) * 10f64.powf(-20.0 * noise.next()),
            })
            .collect();
        x.extend([
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.5 * std::f64::consts::LN_2,
            -0.5 * std::f64::consts::LN_2,
            EXP_LOWEST,
            EXP_HIGHEST,
        ]);
        x
    }

    fn ln_arguments() -> Vec<f64> {
        let mut noise = Noise(11);
        let mut x: Vec<f64> = (0..200_000)
            .map(|i| match i % 4 {
                0 => 10f64.powf(600.0 * (noise.next() - 0.5)),
                1 => 0.5 + noise.next(),
                2 => 1.0 + 1e-6 * (noise.next() - 0.5),
                _ => std::f64::consts::SQRT_2 * (1.0 + 1e-9 * (noise.next() - 0.5)),
            })
            .collect();
        x.extend([
            1.0,
            2.0,
            0.5,
            f64::MIN_POSITIVE,
            f64::MAX,
            std::f64::consts::SQRT_2,
            std::f64::consts::FRAC_1_SQRT_2,
        ]);
        x
    }

    #[test]
    fn exp_is_the_c_librarys_to_a_unit_in_the_last_place() {
        let mut worst = (0, 0.0);
        for x in exp_arguments() {
            let d = ulps(exp(x), x.exp());
            if d > worst.0 {
                worst = (d, x);
            }
        }
        assert!(worst.0 <= 1, "{} units at x = {:e}", worst.0, worst.1);
        assert_eq!(exp(0.0), 1.0);
        // e itself is one of the values a unit off (as fdlibm's).
        assert!(ulps(exp(1.0), std::f64::consts::E) <= 1);
    }

    #[test]
    fn ln_is_the_c_librarys_to_a_unit_in_the_last_place() {
        let mut worst = (0, 0.0);
        for x in ln_arguments() {
            let d = ulps(ln(x), x.ln());
            if d > worst.0 {
                worst = (d, x);
            }
        }
        assert!(worst.0 <= 1, "{} units at x = {:e}", worst.0, worst.1);
        assert_eq!(ln(1.0), 0.0);
        assert_eq!(ln(2.0), std::f64::consts::LN_2);
    }

    /// Outside the domains, the C library's values, edge cases included.
    #[test]
    fn outside_their_domains_they_are_the_c_librarys() {
        let tiny = f64::MIN_POSITIVE / 8.0;
        for x in [
            -708.5,
            -745.2,
            -800.0,
            709.9,
            710.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ] {
            assert_eq!(ulps(exp(x), x.exp()), 0, "exp {x}");
        }
        for x in [
            0.0,
            -0.0,
            -1.0,
            tiny,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ] {
            assert_eq!(ulps(ln(x), x.ln()), 0, "ln {x}");
        }
    }

    /// Each lane of every register this processor runs computes what one
    /// f64 computes, to the bit, with lanes in and out of the domain mixed.
    #[test]
    fn every_lane_is_the_scalar_function_to_the_bit() {
        fn check<W: Wide>(args: &[f64], f: fn(W) -> W, g: fn(f64) -> f64, name: &str) {
            let mut noise = Noise(3);
            for chunk in args.chunks(W::N) {
                let mut x = [0.0; MAX_LANES];
                x[..chunk.len()].copy_from_slice(chunk);
                // Now and then a lane out of the domain.
                if noise.next() < 0.1 {
                    x[(noise.next() * W::N as f64) as usize] = f64::NAN;
                }
                let y = f(lanes_from_fn(|i| x[i]));
                for (i, &xi) in x.iter().enumerate().take(W::N) {
                    assert_eq!(
                        lane(y, i).to_bits(),
                        g(xi).to_bits(),
                        "{name} lane {i} of {xi:e}"
                    );
                }
            }
        }
        fn all<W: Wide>() {
            check::<W>(&exp_arguments(), exp::<W>, exp::<f64>, "exp");
            check::<W>(&ln_arguments(), ln::<W>, ln::<f64>, "ln");
        }
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2")]
            unsafe fn avx512() {
                all::<crate::simd::F64x8>();
            }
            #[target_feature(enable = "avx2")]
            unsafe fn avx2() {
                all::<crate::simd::F64x4>();
            }
            use crate::simd::Isa;
            if Isa::Avx512.available() {
                // SAFETY: the processor runs AVX-512 F, DQ and VL (checked).
                unsafe { avx512() };
            }
            if Isa::Avx2.available() {
                // SAFETY: the processor runs AVX2 (checked).
                unsafe { avx2() };
            }
            all::<crate::simd::F64x2>();
        }
        all::<f64>();
    }
}
