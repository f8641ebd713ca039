//! SIMD lanes: the CPU passes' arithmetic on several elements at once.
//!
//! A [`Wide`] register holds one f64 per element of a group of elements
//! (structure of arrays): [`F64x8`] (AVX-512), [`F64x4`] (AVX2), [`F64x2`]
//! (SSE2) or a plain `f64`. [`LaneVec3`] and [`LaneMat3`] are glam's
//! `DVec3` and `DMat3` made of them. Their operations are glam's, term for term
//! and in the same order (a dot product is `(x x' + y y') + z z'`, a
//! matrix times a vector `(X v.x + Y v.y) + Z v.z`), and Rust never fuses
//! a multiply and an add on its own, so each lane computes, to the bit, what
//! the scalar code computes for its element. Laws with branches (the
//! fibre curves of [`crate::terms::fibre`]) are written once, generic
//! over the register, their branches blends of the branches' values
//! ([`Wide::blend`]); the logarithm, the exponential and the Yeoh
//! polynomial are applied lane by lane with [`lanes_map`]: the same
//! function, not a copy of it.
//!
//! The registers' arithmetic, compares and blends are the processor's own
//! (`std::arch`), in `#[inline(always)]` functions that are only ever
//! inlined into a pass compiled for that processor (`#[target_feature]`);
//! their loads and stores are plain memory operations, which inline
//! anywhere. (An intrinsic inside a closure stays a call: the helpers
//! below use loops, not closures, around them.) The pass that
//! uses them is compiled three times, for AVX-512 (8 lanes), AVX2 (4
//! lanes) and the portable baseline (SSE2 on x86-64, 2 lanes; one lane
//! elsewhere), and
//! [`Isa::detect`] picks one at run time. None of them fuses a multiply
//! and an add (no FMA): that would change the last bit.

use glam::{DMat3, DVec3};
use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

/// The instruction sets a lane pass is compiled for, widest first.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    /// AVX-512 (F, DQ, VL), 8 f64 lanes.
    Avx512,
    /// AVX2, 4 lanes.
    Avx2,
    /// The baseline of the build: SSE2 on x86-64 (2 lanes), one lane elsewhere.
    Portable,
    /// No lanes: the passes element by element (the reference the lanes
    /// are tested against).
    Scalar,
}

impl Isa {
    /// The widest set this processor runs (checked once; `GLOSSA_CPU_ISA`
    /// = `avx2`, `portable` or `scalar` asks for a narrower one, for
    /// comparisons; a wider one than the processor has is not taken).
    pub fn detect() -> Isa {
        static ISA: std::sync::OnceLock<Isa> = std::sync::OnceLock::new();
        *ISA.get_or_init(|| {
            let best = Isa::best_available();
            match std::env::var("GLOSSA_CPU_ISA").ok().as_deref() {
                Some("scalar") => Isa::Scalar,
                Some("portable") => Isa::Portable,
                Some("avx2") if best != Isa::Portable => Isa::Avx2,
                _ => best,
            }
        })
    }

    /// The widest set this processor runs.
    pub fn best_available() -> Isa {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512dq")
                && std::arch::is_x86_feature_detected!("avx512vl")
            {
                return Isa::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                return Isa::Avx2;
            }
        }
        Isa::Portable
    }

    /// Whether this processor runs `self`.
    pub fn available(self) -> bool {
        match self {
            Isa::Portable | Isa::Scalar => true,
            Isa::Avx2 => Isa::best_available() != Isa::Portable,
            Isa::Avx512 => Isa::best_available() == Isa::Avx512,
        }
    }

    /// The name `GLOSSA_CPU_ISA` takes and summaries print.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Avx512 => "avx512",
            Isa::Avx2 => "avx2",
            Isa::Portable => "portable",
            Isa::Scalar => "scalar",
        }
    }

    /// Elements per group.
    pub fn lanes(self) -> usize {
        match self {
            Isa::Avx512 => 8,
            Isa::Avx2 => 4,
            Isa::Portable if cfg!(target_arch = "x86_64") => 2,
            Isa::Portable => 1,
            Isa::Scalar => 1,
        }
    }
}

/// A vector register of f64 lanes: the operations the lane passes need,
/// each IEEE-exact lane by lane (add, subtract, multiply, divide, square
/// root, negate), so that a lane computes what `f64` computes.
pub trait Wide:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// Lanes per register (at most [`MAX_LANES`]).
    const N: usize;
    fn splat(x: f64) -> Self;
    /// The first `N` values of `x`.
    fn load(x: &[f64; MAX_LANES]) -> Self;
    fn store(self) -> [f64; MAX_LANES];
    fn sqrt(self) -> Self;

    /// One truth value per lane.
    type Mask: Copy;
    /// `self < o` lane by lane (false where either is NaN, as `<`).
    fn lt(self, o: Self) -> Self::Mask;
    /// `self <= o` lane by lane (false where either is NaN, as `<=`).
    fn le(self, o: Self) -> Self::Mask;
    /// Both masks.
    fn and(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// Lane i is `t` where `m`, `f` elsewhere.
    fn blend(m: Self::Mask, t: Self, f: Self) -> Self;
    /// Whether any lane of `m` (of the first `N`) is set.
    fn any(m: Self::Mask) -> bool;
    /// The mask of the first `N` values of `keep`.
    fn mask_from(keep: &[bool; MAX_LANES]) -> Self::Mask;
}

/// The widest register's lanes.
pub const MAX_LANES: usize = 8;

impl Wide for f64 {
    const N: usize = 1;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn load(x: &[f64; MAX_LANES]) -> Self {
        x[0]
    }
    #[inline(always)]
    fn store(self) -> [f64; MAX_LANES] {
        let mut out = [0.0; MAX_LANES];
        out[0] = self;
        out
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    type Mask = bool;
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self < o
    }
    #[inline(always)]
    fn le(self, o: Self) -> bool {
        self <= o
    }
    #[inline(always)]
    fn and(a: bool, b: bool) -> bool {
        a && b
    }
    #[inline(always)]
    fn blend(m: bool, t: Self, f: Self) -> Self {
        if m {
            t
        } else {
            f
        }
    }
    #[inline(always)]
    fn any(m: bool) -> bool {
        m
    }
    #[inline(always)]
    fn mask_from(keep: &[bool; MAX_LANES]) -> bool {
        keep[0]
    }
}

/// Lane i is `f(i)`.
#[inline(always)]
pub fn lanes_from_fn<W: Wide>(mut f: impl FnMut(usize) -> f64) -> W {
    let mut x = [0.0; MAX_LANES];
    for (i, xi) in x.iter_mut().enumerate().take(W::N) {
        *xi = f(i);
    }
    W::load(&x)
}

/// `f` of each lane.
#[inline(always)]
pub fn lanes_map<W: Wide>(w: W, mut f: impl FnMut(f64) -> f64) -> W {
    let mut x = w.store();
    for xi in x.iter_mut().take(W::N) {
        *xi = f(*xi);
    }
    W::load(&x)
}

/// Lane `i` of `w`.
#[inline(always)]
pub fn lane<W: Wide>(w: W, i: usize) -> f64 {
    w.store()[i]
}

macro_rules! x86_wide {
    ($name:ident, $reg:ty, $n:expr, $feature:literal, $add:ident, $sub:ident, $mul:ident,
     $div:ident, $sqrt:ident, $xor:ident, { $($mask:item)* }) => {
        /// A register of f64 lanes; its operations may run only where the
        /// processor has
        #[doc = concat!("`", $feature, "`")]
        /// (the lane passes build it only inside functions compiled for it).
        #[cfg(target_arch = "x86_64")]
        #[derive(Clone, Copy)]
        pub struct $name(pub $reg);

        #[cfg(target_arch = "x86_64")]
        impl Wide for $name {
            const N: usize = $n;
            // Splat, load and store are plain memory operations (no
            // intrinsic): they need no processor feature, so the compiler
            // may inline them anywhere, closures included.
            #[inline(always)]
            fn splat(x: f64) -> Self {
                Self::load(&[x; MAX_LANES])
            }
            #[inline(always)]
            fn load(x: &[f64; MAX_LANES]) -> Self {
                // SAFETY: the register is `N` <= MAX_LANES f64s, read
                // unaligned from the array's first `N`.
                unsafe { $name(std::ptr::read_unaligned(x.as_ptr() as *const $reg)) }
            }
            #[inline(always)]
            fn store(self) -> [f64; MAX_LANES] {
                let mut out = [0.0; MAX_LANES];
                // SAFETY: as in `load`.
                unsafe { std::ptr::write_unaligned(out.as_mut_ptr() as *mut $reg, self.0) };
                out
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                // SAFETY (here and in the operators below): only called
                // from functions compiled for, and run on, a processor
                // with the feature.
                unsafe { $name(std::arch::x86_64::$sqrt(self.0)) }
            }
            $($mask)*
        }

        #[cfg(target_arch = "x86_64")]
        impl Add for $name {
            type Output = Self;
            #[inline(always)]
            fn add(self, o: Self) -> Self {
                unsafe { $name(std::arch::x86_64::$add(self.0, o.0)) }
            }
        }

        #[cfg(target_arch = "x86_64")]
        impl Sub for $name {
            type Output = Self;
            #[inline(always)]
            fn sub(self, o: Self) -> Self {
                unsafe { $name(std::arch::x86_64::$sub(self.0, o.0)) }
            }
        }

        #[cfg(target_arch = "x86_64")]
        impl Mul for $name {
            type Output = Self;
            #[inline(always)]
            fn mul(self, o: Self) -> Self {
                unsafe { $name(std::arch::x86_64::$mul(self.0, o.0)) }
            }
        }

        #[cfg(target_arch = "x86_64")]
        impl Div for $name {
            type Output = Self;
            #[inline(always)]
            fn div(self, o: Self) -> Self {
                unsafe { $name(std::arch::x86_64::$div(self.0, o.0)) }
            }
        }

        #[cfg(target_arch = "x86_64")]
        impl Neg for $name {
            type Output = Self;
            /// The sign bit flipped, as `-x` (also for zeros and NaNs).
            #[inline(always)]
            fn neg(self) -> Self {
                unsafe { $name(std::arch::x86_64::$xor(self.0, Self::splat(-0.0).0)) }
            }
        }
    };
}

x86_wide!(
    F64x8,
    std::arch::x86_64::__m512d,
    8,
    "avx512f,avx512dq",
    _mm512_add_pd,
    _mm512_sub_pd,
    _mm512_mul_pd,
    _mm512_div_pd,
    _mm512_sqrt_pd,
    _mm512_xor_pd,
    {
        type Mask = u8;
        #[inline(always)]
        fn lt(self, o: Self) -> u8 {
            use std::arch::x86_64::*;
            unsafe { _mm512_cmp_pd_mask::<_CMP_LT_OQ>(self.0, o.0) }
        }
        #[inline(always)]
        fn le(self, o: Self) -> u8 {
            use std::arch::x86_64::*;
            unsafe { _mm512_cmp_pd_mask::<_CMP_LE_OQ>(self.0, o.0) }
        }
        #[inline(always)]
        fn and(a: u8, b: u8) -> u8 {
            a & b
        }
        #[inline(always)]
        fn blend(m: u8, t: Self, f: Self) -> Self {
            unsafe { F64x8(std::arch::x86_64::_mm512_mask_blend_pd(m, f.0, t.0)) }
        }
        #[inline(always)]
        fn any(m: u8) -> bool {
            m != 0
        }
        #[inline(always)]
        fn mask_from(keep: &[bool; MAX_LANES]) -> u8 {
            let mut m = 0;
            for (i, &k) in keep.iter().enumerate() {
                m |= (k as u8) << i;
            }
            m
        }
    }
);
x86_wide!(
    F64x4,
    std::arch::x86_64::__m256d,
    4,
    "avx",
    _mm256_add_pd,
    _mm256_sub_pd,
    _mm256_mul_pd,
    _mm256_div_pd,
    _mm256_sqrt_pd,
    _mm256_xor_pd,
    {
        type Mask = F64x4;
        #[inline(always)]
        fn lt(self, o: Self) -> F64x4 {
            use std::arch::x86_64::*;
            unsafe { F64x4(_mm256_cmp_pd::<_CMP_LT_OQ>(self.0, o.0)) }
        }
        #[inline(always)]
        fn le(self, o: Self) -> F64x4 {
            use std::arch::x86_64::*;
            unsafe { F64x4(_mm256_cmp_pd::<_CMP_LE_OQ>(self.0, o.0)) }
        }
        #[inline(always)]
        fn and(a: F64x4, b: F64x4) -> F64x4 {
            unsafe { F64x4(std::arch::x86_64::_mm256_and_pd(a.0, b.0)) }
        }
        #[inline(always)]
        fn blend(m: F64x4, t: Self, f: Self) -> Self {
            unsafe { F64x4(std::arch::x86_64::_mm256_blendv_pd(f.0, t.0, m.0)) }
        }
        #[inline(always)]
        fn any(m: F64x4) -> bool {
            unsafe { std::arch::x86_64::_mm256_movemask_pd(m.0) != 0 }
        }
        #[inline(always)]
        fn mask_from(keep: &[bool; MAX_LANES]) -> F64x4 {
            F64x4::load(&keep.map(|k| f64::from_bits(if k { u64::MAX } else { 0 })))
        }
    }
);
x86_wide!(
    F64x2,
    std::arch::x86_64::__m128d,
    2,
    "sse2",
    _mm_add_pd,
    _mm_sub_pd,
    _mm_mul_pd,
    _mm_div_pd,
    _mm_sqrt_pd,
    _mm_xor_pd,
    {
        type Mask = F64x2;
        #[inline(always)]
        fn lt(self, o: Self) -> F64x2 {
            unsafe { F64x2(std::arch::x86_64::_mm_cmplt_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn le(self, o: Self) -> F64x2 {
            unsafe { F64x2(std::arch::x86_64::_mm_cmple_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn and(a: F64x2, b: F64x2) -> F64x2 {
            unsafe { F64x2(std::arch::x86_64::_mm_and_pd(a.0, b.0)) }
        }
        #[inline(always)]
        fn blend(m: F64x2, t: Self, f: Self) -> Self {
            use std::arch::x86_64::*;
            unsafe { F64x2(_mm_or_pd(_mm_and_pd(m.0, t.0), _mm_andnot_pd(m.0, f.0))) }
        }
        #[inline(always)]
        fn any(m: F64x2) -> bool {
            unsafe { std::arch::x86_64::_mm_movemask_pd(m.0) != 0 }
        }
        #[inline(always)]
        fn mask_from(keep: &[bool; MAX_LANES]) -> F64x2 {
            F64x2::load(&keep.map(|k| f64::from_bits(if k { u64::MAX } else { 0 })))
        }
    }
);

/// A vector per lane, as glam's `DVec3`.
#[derive(Clone, Copy)]
pub struct LaneVec3<W> {
    pub x: W,
    pub y: W,
    pub z: W,
}

impl<W: Wide> LaneVec3<W> {
    #[inline(always)]
    pub fn zero() -> Self {
        let z = W::splat(0.0);
        LaneVec3 { x: z, y: z, z }
    }

    /// Lane i is `f(i)`.
    #[inline(always)]
    pub fn from_fn(mut f: impl FnMut(usize) -> [f64; 3]) -> Self {
        let (mut x, mut y, mut z) = ([0.0; MAX_LANES], [0.0; MAX_LANES], [0.0; MAX_LANES]);
        for i in 0..W::N {
            [x[i], y[i], z[i]] = f(i);
        }
        LaneVec3 {
            x: W::load(&x),
            y: W::load(&y),
            z: W::load(&z),
        }
    }

    /// The lanes' vectors.
    #[inline(always)]
    pub fn lanes(&self) -> [DVec3; MAX_LANES] {
        let (x, y, z) = (self.x.store(), self.y.store(), self.z.store());
        std::array::from_fn(|i| DVec3::new(x[i], y[i], z[i]))
    }

    /// `DVec3::dot`: (x x' + y y') + z z'.
    #[inline(always)]
    pub fn dot(self, o: Self) -> W {
        (self.x * o.x) + (self.y * o.y) + (self.z * o.z)
    }

    /// `DVec3::cross`.
    #[inline(always)]
    pub fn cross(self, o: Self) -> Self {
        LaneVec3 {
            x: self.y * o.z - o.y * self.z,
            y: self.z * o.x - o.z * self.x,
            z: self.x * o.y - o.x * self.y,
        }
    }

    /// `DVec3::length_squared` (the dot with itself).
    #[inline(always)]
    pub fn length_squared(self) -> W {
        self.dot(self)
    }

    /// `DVec3::length`.
    #[inline(always)]
    pub fn length(self) -> W {
        self.dot(self).sqrt()
    }

    /// Each component times the lane's scalar (`DVec3 * f64`).
    #[inline(always)]
    pub fn scale(self, s: W) -> Self {
        LaneVec3 {
            x: self.x * s,
            y: self.y * s,
            z: self.z * s,
        }
    }
}

impl<W: Wide> Add for LaneVec3<W> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        LaneVec3 {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }
}

impl<W: Wide> Sub for LaneVec3<W> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        LaneVec3 {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }
}

impl<W: Wide> Neg for LaneVec3<W> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        LaneVec3 {
            x: -self.x,
            y: -self.y,
            z: -self.z,
        }
    }
}

impl<W: Wide> AddAssign for LaneVec3<W> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}

/// A matrix per lane, by columns, as glam's `DMat3`.
#[derive(Clone, Copy)]
pub struct LaneMat3<W> {
    pub x_axis: LaneVec3<W>,
    pub y_axis: LaneVec3<W>,
    pub z_axis: LaneVec3<W>,
}

impl<W: Wide> LaneMat3<W> {
    #[inline(always)]
    pub fn zero() -> Self {
        LaneMat3::from_cols(LaneVec3::zero(), LaneVec3::zero(), LaneVec3::zero())
    }

    #[inline(always)]
    pub fn identity() -> Self {
        let (one, zero) = (W::splat(1.0), W::splat(0.0));
        LaneMat3::from_cols(
            LaneVec3 {
                x: one,
                y: zero,
                z: zero,
            },
            LaneVec3 {
                x: zero,
                y: one,
                z: zero,
            },
            LaneVec3 {
                x: zero,
                y: zero,
                z: one,
            },
        )
    }

    #[inline(always)]
    pub fn from_cols(x_axis: LaneVec3<W>, y_axis: LaneVec3<W>, z_axis: LaneVec3<W>) -> Self {
        LaneMat3 {
            x_axis,
            y_axis,
            z_axis,
        }
    }

    /// Lane i is `f(i)`.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)]
    pub fn from_fn(mut f: impl FnMut(usize) -> DMat3) -> Self {
        let mut a = [[0.0; MAX_LANES]; 9];
        for i in 0..W::N {
            for (k, x) in f(i).to_cols_array().into_iter().enumerate() {
                a[k][i] = x;
            }
        }
        let col = |k: usize| LaneVec3 {
            x: W::load(&a[k]),
            y: W::load(&a[k + 1]),
            z: W::load(&a[k + 2]),
        };
        LaneMat3::from_cols(col(0), col(3), col(6))
    }

    /// The lanes' matrices.
    #[inline(always)]
    pub fn lanes(&self) -> [DMat3; MAX_LANES] {
        let (x, y, z) = (
            self.x_axis.lanes(),
            self.y_axis.lanes(),
            self.z_axis.lanes(),
        );
        std::array::from_fn(|i| DMat3::from_cols(x[i], y[i], z[i]))
    }

    /// `DMat3::mul_vec3`: (X v.x + Y v.y) + Z v.z.
    #[inline(always)]
    pub fn mul_vec3(&self, v: LaneVec3<W>) -> LaneVec3<W> {
        let mut res = self.x_axis.scale(v.x);
        res += self.y_axis.scale(v.y);
        res += self.z_axis.scale(v.z);
        res
    }

    /// `DMat3::mul_mat3`: column by column.
    #[inline(always)]
    pub fn mul_mat3(&self, o: &Self) -> Self {
        LaneMat3::from_cols(
            self.mul_vec3(o.x_axis),
            self.mul_vec3(o.y_axis),
            self.mul_vec3(o.z_axis),
        )
    }

    /// `DMat3::transpose`.
    #[inline(always)]
    pub fn transpose(&self) -> Self {
        LaneMat3::from_cols(
            LaneVec3 {
                x: self.x_axis.x,
                y: self.y_axis.x,
                z: self.z_axis.x,
            },
            LaneVec3 {
                x: self.x_axis.y,
                y: self.y_axis.y,
                z: self.z_axis.y,
            },
            LaneVec3 {
                x: self.x_axis.z,
                y: self.y_axis.z,
                z: self.z_axis.z,
            },
        )
    }

    /// `DMat3 * f64`: each column times the lane's scalar.
    #[inline(always)]
    pub fn scale(&self, s: W) -> Self {
        LaneMat3::from_cols(
            self.x_axis.scale(s),
            self.y_axis.scale(s),
            self.z_axis.scale(s),
        )
    }

    /// Lane i is `t` where `m`, `f` elsewhere.
    #[inline(always)]
    pub fn blend(m: W::Mask, t: &Self, f: &Self) -> Self {
        // No closure: an intrinsic inside one would not be inlined.
        let mut out = *f;
        for (o, t) in [
            (&mut out.x_axis, &t.x_axis),
            (&mut out.y_axis, &t.y_axis),
            (&mut out.z_axis, &t.z_axis),
        ] {
            o.x = W::blend(m, t.x, o.x);
            o.y = W::blend(m, t.y, o.y);
            o.z = W::blend(m, t.z, o.z);
        }
        out
    }
}

/// A matrix as a register of one lane.
impl From<DMat3> for LaneMat3<f64> {
    #[inline(always)]
    fn from(m: DMat3) -> Self {
        let col = |c: DVec3| LaneVec3 {
            x: c.x,
            y: c.y,
            z: c.z,
        };
        LaneMat3::from_cols(col(m.x_axis), col(m.y_axis), col(m.z_axis))
    }
}

impl<W: Wide> Add for LaneMat3<W> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        LaneMat3::from_cols(
            self.x_axis + o.x_axis,
            self.y_axis + o.y_axis,
            self.z_axis + o.z_axis,
        )
    }
}

impl<W: Wide> Sub for LaneMat3<W> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        LaneMat3::from_cols(
            self.x_axis - o.x_axis,
            self.y_axis - o.y_axis,
            self.z_axis - o.z_axis,
        )
    }
}

impl<W: Wide> AddAssign for LaneMat3<W> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mat(seed: f64) -> DMat3 {
        DMat3::from_cols_array(&std::array::from_fn(|k| {
            ((seed + k as f64) * 1.618_033_988_7).sin() * 1.3 + if k % 4 == 0 { 1.0 } else { 0.0 }
        }))
    }

    /// Each lane's products, cross products and transposes are glam's to
    /// the bit: the premise of the lane passes' bit-for-bit agreement.
    #[inline(always)]
    fn each_lane_is_glam<W: Wide>() {
        let a = LaneMat3::<W>::from_fn(|i| mat(i as f64));
        let b = LaneMat3::<W>::from_fn(|i| mat(10.0 + i as f64 * 0.37));
        let v = LaneVec3::<W>::from_fn(|i| mat(20.0 + i as f64).x_axis.to_array());
        let s: W = lanes_from_fn(|i| 0.3 + i as f64);
        let keep = [true, false, true, false, false, true, true, false];
        let (la, lb, lv) = (a.lanes(), b.lanes(), v.lanes());
        let checks = [
            (
                a.mul_vec3(v).lanes().map(|x| x.to_array()).to_vec(),
                (0..W::N)
                    .map(|i| (la[i] * lv[i]).to_array())
                    .collect::<Vec<_>>(),
            ),
            (
                v.cross(a.x_axis).lanes().map(|x| x.to_array()).to_vec(),
                (0..W::N)
                    .map(|i| lv[i].cross(la[i].x_axis).to_array())
                    .collect(),
            ),
            (
                (-v).lanes().map(|x| x.to_array()).to_vec(),
                (0..W::N).map(|i| (-lv[i]).to_array()).collect(),
            ),
        ];
        for (got, want) in checks {
            for i in 0..W::N {
                assert_eq!(got[i].map(f64::to_bits), want[i].map(f64::to_bits));
            }
        }
        let (mm, tr, sum, diff, sc, sel) = (
            a.mul_mat3(&b).lanes(),
            a.transpose().lanes(),
            (a + b).lanes(),
            (a - b).lanes(),
            a.scale(s).lanes(),
            LaneMat3::blend(W::mask_from(&keep), &a, &b).lanes(),
        );
        for i in 0..W::N {
            assert_eq!(mm[i], la[i] * lb[i]);
            assert_eq!(tr[i], la[i].transpose());
            assert_eq!(sum[i], la[i] + lb[i]);
            assert_eq!(diff[i], la[i] - lb[i]);
            assert_eq!(sc[i], la[i] * lane(s, i));
            assert_eq!(sel[i], if keep[i] { la[i] } else { lb[i] });
            assert_eq!(lane(v.dot(a.y_axis), i), lv[i].dot(la[i].y_axis));
            assert_eq!(lane(v.length(), i), lv[i].length());
            assert_eq!(lane(s / v.x, i), lane(s, i) / lv[i].x);
            assert_eq!(
                lane(a.x_axis.dot(a.y_axis.cross(a.z_axis)), i),
                la[i].determinant()
            );
            assert_eq!(lane(lanes_map(s, f64::ln), i), lane(s, i).ln());
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2")]
    unsafe fn on_avx512() {
        each_lane_is_glam::<F64x8>()
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn on_avx2() {
        each_lane_is_glam::<F64x4>()
    }

    #[test]
    fn each_lane_computes_what_glam_computes_to_the_bit() {
        each_lane_is_glam::<f64>();
        #[cfg(target_arch = "x86_64")]
        {
            each_lane_is_glam::<F64x2>();
            if Isa::Avx2.available() {
                // SAFETY: the processor runs AVX2 (checked).
                unsafe { on_avx2() }
            }
            if Isa::Avx512.available() {
                // SAFETY: the processor runs AVX-512 F, DQ, VL (checked).
                unsafe { on_avx512() }
            }
        }
    }

    /// Each set's lane count is its register's, the width its groups of
    /// elements take.
    #[test]
    fn each_set_groups_as_many_elements_as_its_register_holds() {
        assert_eq!(Isa::Scalar.lanes(), <f64 as Wide>::N);
        #[cfg(target_arch = "x86_64")]
        {
            assert_eq!(Isa::Avx512.lanes(), F64x8::N);
            assert_eq!(Isa::Avx2.lanes(), F64x4::N);
            assert_eq!(Isa::Portable.lanes(), F64x2::N);
        }
        assert!(Isa::detect().available());
    }
}
