//! Lanes: the contact law written once, run on one pair (`f64`, `Vec3`) or on four at a time
//! ([`F4`], [`V4`]).
//!
//! Every lane operation is the IEEE 754 operation of `f64` applied lane by lane (add, subtract,
//! multiply, divide and square root are correctly rounded; `min`/`max` are `f64::min`/`f64::max`),
//! and the generic code fixes the order of every sum and product. So a pair evaluated in lane 2 of
//! an [`F4`] gets the same bits as the same pair evaluated alone: the step stays bit-identical
//! whichever path, thread count or target runs it. Branches become [`Lane::select`]s, and a branch
//! that is rarely taken is guarded by [`Lane::any`] so that no lane pays for it when none needs it.
//!
//! [`F4`] is a plain `[f64; 4]` whose operations LLVM turns into 256-bit vector instructions inside
//! a function compiled with AVX2 (see `world::block_pass`), and into two 128-bit ones on SSE2 or
//! wasm's simd128.

use crate::math::{Real, Vec3, Vec3A};
use std::ops::{Add, BitAnd, Div, Mul, Neg, Not, Sub};

// The gathers read a `Vec3` as three consecutive `f64`s.
const _: () = assert!(std::mem::size_of::<Vec3>() == 3 * std::mem::size_of::<Real>());

/// The 3-vector over a lane type `$s` (mask `$m`), stored by component `x`, `y`, `z`: the
/// operators and [`LaneVec`] in glam's operand orders.
macro_rules! lane_vec {
    ($v:ident, $s:ident, $m:ident) => {
        impl Add for $v {
            type Output = $v;
            #[inline(always)]
            fn add(self, o: $v) -> $v {
                $v { x: self.x + o.x, y: self.y + o.y, z: self.z + o.z }
            }
        }
        impl Sub for $v {
            type Output = $v;
            #[inline(always)]
            fn sub(self, o: $v) -> $v {
                $v { x: self.x - o.x, y: self.y - o.y, z: self.z - o.z }
            }
        }
        impl Neg for $v {
            type Output = $v;
            #[inline(always)]
            fn neg(self) -> $v {
                $v { x: -self.x, y: -self.y, z: -self.z }
            }
        }
        impl LaneVec<$s> for $v {
            #[inline(always)]
            fn zero() -> Self {
                $v::default()
            }
            #[inline(always)]
            fn scale(self, s: $s) -> Self {
                $v { x: self.x * s, y: self.y * s, z: self.z * s }
            }
            #[inline(always)]
            fn div_by(self, s: $s) -> Self {
                $v { x: self.x / s, y: self.y / s, z: self.z / s }
            }
            #[inline(always)]
            fn dot(self, o: Self) -> $s {
                (self.x * o.x) + (self.y * o.y) + (self.z * o.z)
            }
            #[inline(always)]
            fn cross(self, o: Self) -> Self {
                $v { x: self.y * o.z - o.y * self.z, y: self.z * o.x - o.z * self.x, z: self.x * o.y - o.x * self.y }
            }
            #[inline(always)]
            fn select(m: $m, a: Self, b: Self) -> Self {
                $v { x: $s::select(m, a.x, b.x), y: $s::select(m, a.y, b.y), z: $s::select(m, a.z, b.z) }
            }
        }
    };
}

/// A number type of the contact law: `f64` (one pair) or [`F4`] (four pairs).
pub trait Lane:
    Copy + Default + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> + Neg<Output = Self>
{
    /// Per-lane truth values.
    type Mask: Copy + Default + BitAnd<Output = Self::Mask> + Not<Output = Self::Mask>;
    /// The 3-vector over these lanes.
    type V: LaneVec<Self>;
    /// Every lane `x`.
    fn splat(x: Real) -> Self;
    /// Square root, lane by lane.
    fn sqrt(self) -> Self;
    /// `self < o`, lane by lane.
    fn lt(self, o: Self) -> Self::Mask;
    /// `self > o`, lane by lane.
    fn gt(self, o: Self) -> Self::Mask;
    /// `o` where `o < self`, else `self`, lane by lane (so a NaN `o` is never taken; spelled out,
    /// not `f64::min`, whose choice between −0 and +0 is unspecified).
    fn min(self, o: Self) -> Self;
    /// `o` where `o > self`, else `self`, lane by lane.
    fn max(self, o: Self) -> Self;
    /// `a` where `m`, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// Whether any lane of `m` is true.
    fn any(m: Self::Mask) -> bool;
    /// Whether every lane of `m` is true.
    fn all(m: Self::Mask) -> bool;
    /// Every lane `b`.
    fn mask(b: bool) -> Self::Mask;
}

/// A 3-vector over lanes `S`, with the operations (and operand orders) of `glam::DVec3`.
pub trait LaneVec<S: Lane>: Copy + Default + Add<Output = Self> + Sub<Output = Self> + Neg<Output = Self> {
    /// The zero vector.
    fn zero() -> Self;
    /// Each component times `s`.
    fn scale(self, s: S) -> Self;
    /// Each component divided by `s`.
    fn div_by(self, s: S) -> Self;
    /// (x·x') + (y·y') + (z·z'), summed in that order.
    fn dot(self, o: Self) -> S;
    /// The cross product, glam's formula.
    fn cross(self, o: Self) -> Self;
    /// `a` where `m`, else `b`.
    fn select(m: S::Mask, a: Self, b: Self) -> Self;
}

impl Lane for Real {
    type Mask = bool;
    type V = Vec3;
    #[inline(always)]
    fn splat(x: Real) -> Self {
        x
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Real::sqrt(self)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self < o
    }
    #[inline(always)]
    fn gt(self, o: Self) -> bool {
        self > o
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        if o < self { o } else { self }
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        if o > self { o } else { self }
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m { a } else { b }
    }
    #[inline(always)]
    fn any(m: bool) -> bool {
        m
    }
    #[inline(always)]
    fn all(m: bool) -> bool {
        m
    }
    #[inline(always)]
    fn mask(b: bool) -> bool {
        b
    }
}

impl LaneVec<Real> for Vec3 {
    #[inline(always)]
    fn zero() -> Self {
        Vec3::ZERO
    }
    #[inline(always)]
    fn scale(self, s: Real) -> Self {
        self * s
    }
    #[inline(always)]
    fn div_by(self, s: Real) -> Self {
        self / s
    }
    #[inline(always)]
    fn dot(self, o: Self) -> Real {
        Vec3::dot(self, o)
    }
    #[inline(always)]
    fn cross(self, o: Self) -> Self {
        Vec3::cross(self, o)
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m { a } else { b }
    }
}

/// A four-lane [`Lane`] that loads from and stores to plain `f64`s and `Vec3`s.
pub trait Wide: Lane {
    /// Lane l is `a[l]`.
    fn from_array(a: [Real; 4]) -> Self;
    /// Lane l to `a[l]`.
    fn to_array(self) -> [Real; 4];
    /// Lane l is `v[l]`.
    fn vec_from(v: [Vec3; 4]) -> Self::V;
    /// Lane l to element l.
    fn vec_to(v: Self::V) -> [Vec3; 4];
    /// The x, y and z components.
    fn vec_components(v: Self::V) -> [Self; 3];
    /// The vector of components x, y and z.
    fn vec_of(x: Self, y: Self, z: Self) -> Self::V;
    /// Bit l set where lane l of `m` is true.
    fn bits(m: Self::Mask) -> u32;
    /// Lane l is `m[l]`.
    fn mask_from(m: [bool; 4]) -> Self::Mask;
    /// Lane l is `base[idx[l]]`: [`Wide::vec_from`] of the four elements, loaded as the lanes
    /// load best.
    ///
    /// # Safety
    /// Every `base + idx[l]` is readable.
    #[inline(always)]
    unsafe fn load_vecs(base: *const Vec3, idx: [u32; 4]) -> Self::V {
        // SAFETY: the caller's.
        Self::vec_from(std::array::from_fn(|l| unsafe { *base.add(idx[l] as usize) }))
    }
    /// Lane l is `base[i[l]] − base[j[l]]`, component by component: the same IEEE
    /// subtractions as [`Wide::load_vecs`] of each and a lane-wise difference, so the same bits,
    /// done as the lanes do them best.
    ///
    /// # Safety
    /// Every `base + i[l]` and `base + j[l]` is readable.
    #[inline(always)]
    unsafe fn load_diff(base: *const Vec3, i: [u32; 4], j: [u32; 4]) -> Self::V {
        // SAFETY: the caller's.
        unsafe { Self::load_vecs(base, i) - Self::load_vecs(base, j) }
    }
    /// Lane l is `p[l]` (a byte) as a real.
    ///
    /// # Safety
    /// `p..p + 4` is readable.
    #[inline(always)]
    unsafe fn offsets(p: *const u8) -> Self {
        // SAFETY: the caller's.
        Self::from_array(std::array::from_fn(|l| unsafe { *p.add(l) } as Real))
    }
    /// Stores lane l of `v` to `base[idx[l]]`, for l = 0 to 3 in turn, each element's three
    /// components and nothing else.
    ///
    /// # Safety
    /// Every `base + idx[l]` is writable, and no reference to those elements is alive.
    #[inline(always)]
    unsafe fn store_vecs(base: *mut Vec3, idx: [u32; 4], v: Self::V) {
        for (l, e) in Self::vec_to(v).into_iter().enumerate() {
            // SAFETY: the caller's.
            unsafe { *base.add(idx[l] as usize) = e };
        }
    }
    /// Stores lane l of `v` as row `dst[l]`, for l = 0 to 3 (x, y, z and the +0 padding).
    ///
    /// # Safety
    /// `dst..dst + 4` is writable.
    #[inline(always)]
    unsafe fn store_rows(dst: *mut Vec3A, v: Self::V) {
        for (l, e) in Self::vec_to(v).into_iter().enumerate() {
            // SAFETY: the caller's.
            unsafe { dst.add(l).write(Vec3A::new(e)) };
        }
    }
    /// `*dst += *src`, component by component (the padding stays +0).
    ///
    /// # Safety
    /// Both point to live, aligned `Vec3A`s; no reference to `*dst` is alive.
    #[inline(always)]
    unsafe fn row_add(dst: *mut Vec3A, src: *const Vec3A) {
        // SAFETY: the caller's.
        unsafe { *dst += (*src).get() };
    }
    /// `*dst -= *src`, component by component (the padding stays +0).
    ///
    /// # Safety
    /// As for [`Wide::row_add`].
    #[inline(always)]
    unsafe fn row_sub(dst: *mut Vec3A, src: *const Vec3A) {
        // SAFETY: the caller's.
        unsafe { *dst -= (*src).get() };
    }
}

/// How a pass loads the elements at four indices into lanes: by hardware gathers
/// ([`HwGathers`], `vgatherdpd`) or by one load per lane ([`Loads`]). Both give the same values,
/// so the same bits; which is faster depends on the processor (the gathers are several times
/// slower than loads where the Gather Data Sampling microcode mitigation is on, as on many
/// Skylake to Ice Lake servers), so the pass is compiled for both and the faster is chosen at run
/// time (see [`gathers_pay`]).
pub trait Gather<L: Wide> {
    /// Four 32-bit indices.
    type I: Copy;
    /// Indices `p[0..4]` (bytes, zero-extended).
    ///
    /// # Safety
    /// `p..p + 4` is readable.
    unsafe fn idx_bytes(p: *const u8) -> Self::I;
    /// Lane l is `base[idx[l]]`.
    ///
    /// # Safety
    /// Every `base + idx[l]` is readable.
    unsafe fn idx_gather(base: *const u32, idx: Self::I) -> Self::I;
    /// The indices as an array.
    fn idx_array(idx: Self::I) -> [u32; 4];
    /// Lane l is `base[idx[l]]`.
    ///
    /// # Safety
    /// Every `base + idx[l]` is readable, and every index is below 2³¹ / 3.
    unsafe fn gather(base: *const Real, idx: Self::I) -> L;
    /// Lane l is `base[idx[l]]` for `Vec3`s.
    ///
    /// # Safety
    /// As for [`Gather::gather`].
    unsafe fn gather_vec(base: *const Vec3, idx: Self::I) -> L::V;
    /// Lane l is `base[i[l]] − base[j[l]]` for `Vec3`s: the same bits as the difference of two
    /// [`Gather::gather_vec`]s.
    ///
    /// # Safety
    /// As for [`Gather::gather`], for both index sets.
    #[inline(always)]
    unsafe fn gather_diff(base: *const Vec3, i: Self::I, j: Self::I) -> L::V {
        // SAFETY: the caller's.
        unsafe { Self::gather_vec(base, i) - Self::gather_vec(base, j) }
    }
}

/// Whether the wide pair passes load by hardware gathers on this processor: [`hw_gathers_faster`],
/// measured once per process (about a millisecond). `false` without AVX2.
pub fn gathers_pay() -> bool {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        static PAY: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
        // SAFETY: the processor has AVX2.
        return *PAY.get_or_init(|| unsafe { hw_gathers_faster() });
    }
    false
}

/// One load per lane, for any [`Wide`].
pub struct Loads;

impl<L: Wide> Gather<L> for Loads {
    type I = [u32; 4];
    #[inline(always)]
    unsafe fn idx_bytes(p: *const u8) -> [u32; 4] {
        // SAFETY: the caller's.
        std::array::from_fn(|l| unsafe { *p.add(l) } as u32)
    }
    #[inline(always)]
    unsafe fn idx_gather(base: *const u32, idx: [u32; 4]) -> [u32; 4] {
        // SAFETY: the caller's.
        std::array::from_fn(|l| unsafe { *base.add(idx[l] as usize) })
    }
    #[inline(always)]
    fn idx_array(idx: [u32; 4]) -> [u32; 4] {
        idx
    }
    #[inline(always)]
    unsafe fn gather(base: *const Real, idx: [u32; 4]) -> L {
        // SAFETY: the caller's.
        L::from_array(std::array::from_fn(|l| unsafe { *base.add(idx[l] as usize) }))
    }
    #[inline(always)]
    unsafe fn gather_vec(base: *const Vec3, idx: [u32; 4]) -> L::V {
        // SAFETY: the caller's.
        unsafe { L::load_vecs(base, idx) }
    }
    #[inline(always)]
    unsafe fn gather_diff(base: *const Vec3, i: [u32; 4], j: [u32; 4]) -> L::V {
        // SAFETY: the caller's.
        unsafe { L::load_diff(base, i, j) }
    }
}

/// Four `f64` lanes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(32))]
pub struct F4(pub [Real; 4]);

/// Four truth values.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct M4(pub [bool; 4]);

macro_rules! lanewise {
    ($a:expr, $b:expr, |$x:ident, $y:ident| $e:expr) => {{
        let (a, b) = ($a.0, $b.0);
        let f = |$x: Real, $y: Real| $e;
        [f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2]), f(a[3], b[3])]
    }};
}

macro_rules! f4_op {
    ($tr:ident, $m:ident, $op:tt) => {
        impl $tr for F4 {
            type Output = F4;
            #[inline(always)]
            fn $m(self, o: F4) -> F4 {
                F4(lanewise!(self, o, |x, y| x $op y))
            }
        }
    };
}
f4_op!(Add, add, +);
f4_op!(Sub, sub, -);
f4_op!(Mul, mul, *);
f4_op!(Div, div, /);

impl Neg for F4 {
    type Output = F4;
    #[inline(always)]
    fn neg(self) -> F4 {
        let a = self.0;
        F4([-a[0], -a[1], -a[2], -a[3]])
    }
}

impl BitAnd for M4 {
    type Output = M4;
    #[inline(always)]
    fn bitand(self, o: M4) -> M4 {
        let (a, b) = (self.0, o.0);
        M4([a[0] & b[0], a[1] & b[1], a[2] & b[2], a[3] & b[3]])
    }
}

impl Not for M4 {
    type Output = M4;
    #[inline(always)]
    fn not(self) -> M4 {
        let a = self.0;
        M4([!a[0], !a[1], !a[2], !a[3]])
    }
}

impl Lane for F4 {
    type Mask = M4;
    type V = V4;
    #[inline(always)]
    fn splat(x: Real) -> Self {
        F4([x; 4])
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        let a = self.0;
        F4([a[0].sqrt(), a[1].sqrt(), a[2].sqrt(), a[3].sqrt()])
    }
    #[inline(always)]
    fn lt(self, o: Self) -> M4 {
        let (a, b) = (self.0, o.0);
        M4([a[0] < b[0], a[1] < b[1], a[2] < b[2], a[3] < b[3]])
    }
    #[inline(always)]
    fn gt(self, o: Self) -> M4 {
        o.lt(self)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        F4(lanewise!(self, o, |x, y| if y < x { y } else { x }))
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        F4(lanewise!(self, o, |x, y| if y > x { y } else { x }))
    }
    #[inline(always)]
    fn select(m: M4, a: Self, b: Self) -> Self {
        let (m, a, b) = (m.0, a.0, b.0);
        F4([if m[0] { a[0] } else { b[0] }, if m[1] { a[1] } else { b[1] }, if m[2] { a[2] } else { b[2] }, if m[3] { a[3] } else { b[3] }])
    }
    #[inline(always)]
    fn any(m: M4) -> bool {
        let m = m.0;
        (m[0] | m[1]) | (m[2] | m[3])
    }
    #[inline(always)]
    fn all(m: M4) -> bool {
        let m = m.0;
        (m[0] & m[1]) & (m[2] & m[3])
    }
    #[inline(always)]
    fn mask(b: bool) -> M4 {
        M4([b; 4])
    }
}

impl Wide for F4 {
    #[inline(always)]
    fn from_array(a: [Real; 4]) -> Self {
        F4(a)
    }
    #[inline(always)]
    fn to_array(self) -> [Real; 4] {
        self.0
    }
    #[inline(always)]
    fn vec_from(v: [Vec3; 4]) -> V4 {
        V4 { x: F4([v[0].x, v[1].x, v[2].x, v[3].x]), y: F4([v[0].y, v[1].y, v[2].y, v[3].y]), z: F4([v[0].z, v[1].z, v[2].z, v[3].z]) }
    }
    #[inline(always)]
    fn vec_components(v: V4) -> [F4; 3] {
        [v.x, v.y, v.z]
    }
    #[inline(always)]
    fn vec_of(x: F4, y: F4, z: F4) -> V4 {
        V4 { x, y, z }
    }
    #[inline(always)]
    fn vec_to(v: V4) -> [Vec3; 4] {
        std::array::from_fn(|l| v.get(l))
    }
    #[inline(always)]
    fn bits(m: M4) -> u32 {
        let m = m.0;
        (m[0] as u32) | (m[1] as u32) << 1 | (m[2] as u32) << 2 | (m[3] as u32) << 3
    }
    #[inline(always)]
    fn mask_from(m: [bool; 4]) -> M4 {
        M4(m)
    }
}

/// Four 3-vectors, one per lane, stored by component.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct V4 {
    /// x components (lane l is vector l's).
    pub x: F4,
    /// y components.
    pub y: F4,
    /// z components.
    pub z: F4,
}

impl V4 {
    /// Lane `l` as a `Vec3`.
    #[inline(always)]
    pub fn get(&self, l: usize) -> Vec3 {
        Vec3::new(self.x.0[l], self.y.0[l], self.z.0[l])
    }
}

lane_vec!(V4, F4, M4);

#[cfg(test)]
mod tests {
    use super::*;

    /// Lane l of every F4 operation equals the f64 operation on lane l's inputs, bit for bit.
    #[test]
    fn lanes_are_the_scalar_operations() {
        let a = F4([1.5, -0.0, 3e-300, 1e300]);
        let b = F4([7.25, 2.0, 1e10, 0.5]);
        for l in 0..4 {
            let (x, y) = (a.0[l], b.0[l]);
            assert_eq!((a + b).0[l].to_bits(), (x + y).to_bits());
            assert_eq!((a - b).0[l].to_bits(), (x - y).to_bits());
            assert_eq!((a * b).0[l].to_bits(), (x * y).to_bits());
            assert_eq!((a / b).0[l].to_bits(), (x / y).to_bits());
            assert_eq!(b.sqrt().0[l].to_bits(), y.sqrt().to_bits());
            assert_eq!(a.min(b).0[l].to_bits(), Lane::min(x, y).to_bits());
            assert_eq!(a.max(b).0[l].to_bits(), Lane::max(x, y).to_bits());
            assert_eq!(a.lt(b).0[l], x < y);
        }
        let u = V4 { x: a, y: b, z: a * b };
        let v = V4 { x: b, y: a - b, z: b };
        for l in 0..4 {
            assert_eq!(u.cross(v).get(l), u.get(l).cross(v.get(l)));
            assert_eq!(u.dot(v).0[l].to_bits(), u.get(l).dot(v.get(l)).to_bits());
        }
    }
}

#[cfg(target_arch = "x86_64")]
pub use avx::{A4, HwGathers, hw_gathers_faster};

/// Four lanes in one 256-bit AVX register. Every operation is an `#[inline(always)]` wrapper of an
/// AVX intrinsic, so it must only run inside a function compiled with AVX enabled
/// (`#[target_feature(enable = "avx2")]`, entered after `is_x86_feature_detected!`): there the
/// wrappers and the intrinsics inline into straight vector code held in registers.
#[cfg(target_arch = "x86_64")]
mod avx {
    use super::{Gather, Lane, LaneVec, Wide};
    use crate::math::{Real, Vec3, Vec3A};
    use std::arch::x86_64::*;
    use std::ops::{Add, BitAnd, Div, Mul, Neg, Not, Sub};

    /// Four `f64` lanes (AVX). See the module's note on where it may run.
    #[derive(Clone, Copy, Debug)]
    pub struct A4(__m256d);

    /// Four masks, all-ones or all-zeros per lane (AVX).
    #[derive(Clone, Copy, Debug)]
    pub struct MA4(__m256d);

    // SAFETY (every `unsafe` block below): the AVX intrinsics need AVX, which the only callers
    // (the `#[target_feature(enable = "avx2")]` pair passes, entered after a runtime check) have.
    // Loads and stores go through arrays of four.

    impl Default for A4 {
        #[inline(always)]
        fn default() -> Self {
            A4::splat(0.0)
        }
    }
    impl Default for MA4 {
        #[inline(always)]
        fn default() -> Self {
            A4::mask(false)
        }
    }

    macro_rules! a4_op {
        ($tr:ident, $m:ident, $f:ident) => {
            impl $tr for A4 {
                type Output = A4;
                #[inline(always)]
                fn $m(self, o: A4) -> A4 {
                    A4(unsafe { $f(self.0, o.0) })
                }
            }
        };
    }
    a4_op!(Add, add, _mm256_add_pd);
    a4_op!(Sub, sub, _mm256_sub_pd);
    a4_op!(Mul, mul, _mm256_mul_pd);
    a4_op!(Div, div, _mm256_div_pd);

    impl Neg for A4 {
        type Output = A4;
        #[inline(always)]
        fn neg(self) -> A4 {
            // Flip the sign bit, as f64's negation does.
            A4(unsafe { _mm256_xor_pd(self.0, _mm256_set1_pd(-0.0)) })
        }
    }

    impl BitAnd for MA4 {
        type Output = MA4;
        #[inline(always)]
        fn bitand(self, o: MA4) -> MA4 {
            MA4(unsafe { _mm256_and_pd(self.0, o.0) })
        }
    }

    impl Not for MA4 {
        type Output = MA4;
        #[inline(always)]
        fn not(self) -> MA4 {
            MA4(unsafe { _mm256_xor_pd(self.0, _mm256_castsi256_pd(_mm256_set1_epi64x(-1))) })
        }
    }

    impl Lane for A4 {
        type Mask = MA4;
        type V = VA4;
        #[inline(always)]
        fn splat(x: Real) -> Self {
            A4(unsafe { _mm256_set1_pd(x) })
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            A4(unsafe { _mm256_sqrt_pd(self.0) })
        }
        #[inline(always)]
        fn lt(self, o: Self) -> MA4 {
            MA4(unsafe { _mm256_cmp_pd::<_CMP_LT_OQ>(self.0, o.0) })
        }
        #[inline(always)]
        fn gt(self, o: Self) -> MA4 {
            MA4(unsafe { _mm256_cmp_pd::<_CMP_GT_OQ>(self.0, o.0) })
        }
        #[inline(always)]
        fn min(self, o: Self) -> Self {
            A4::select(o.lt(self), o, self)
        }
        #[inline(always)]
        fn max(self, o: Self) -> Self {
            A4::select(o.gt(self), o, self)
        }
        #[inline(always)]
        fn select(m: MA4, a: Self, b: Self) -> Self {
            A4(unsafe { _mm256_blendv_pd(b.0, a.0, m.0) })
        }
        #[inline(always)]
        fn any(m: MA4) -> bool {
            unsafe { _mm256_movemask_pd(m.0) != 0 }
        }
        #[inline(always)]
        fn all(m: MA4) -> bool {
            unsafe { _mm256_movemask_pd(m.0) == 0xF }
        }
        #[inline(always)]
        fn mask(b: bool) -> MA4 {
            MA4(unsafe { _mm256_castsi256_pd(_mm256_set1_epi64x(-(b as i64))) })
        }
    }

    impl Wide for A4 {
        #[inline(always)]
        fn from_array(a: [Real; 4]) -> Self {
            A4(unsafe { _mm256_set_pd(a[3], a[2], a[1], a[0]) })
        }
        #[inline(always)]
        fn to_array(self) -> [Real; 4] {
            let mut a = [0.0; 4];
            unsafe { _mm256_storeu_pd(a.as_mut_ptr(), self.0) };
            a
        }
        #[inline(always)]
        fn vec_from(v: [Vec3; 4]) -> VA4 {
            unsafe {
                VA4 {
                    x: A4(_mm256_set_pd(v[3].x, v[2].x, v[1].x, v[0].x)),
                    y: A4(_mm256_set_pd(v[3].y, v[2].y, v[1].y, v[0].y)),
                    z: A4(_mm256_set_pd(v[3].z, v[2].z, v[1].z, v[0].z)),
                }
            }
        }
        #[inline(always)]
        fn vec_components(v: VA4) -> [A4; 3] {
            [v.x, v.y, v.z]
        }
        #[inline(always)]
        fn vec_of(x: A4, y: A4, z: A4) -> VA4 {
            VA4 { x, y, z }
        }
        #[inline(always)]
        fn vec_to(v: VA4) -> [Vec3; 4] {
            let (x, y, z) = (v.x.to_array(), v.y.to_array(), v.z.to_array());
            std::array::from_fn(|l| Vec3::new(x[l], y[l], z[l]))
        }
        #[inline(always)]
        fn bits(m: MA4) -> u32 {
            unsafe { _mm256_movemask_pd(m.0) as u32 }
        }
        #[inline(always)]
        fn mask_from(m: [bool; 4]) -> MA4 {
            let b = |x: bool| -(x as i64);
            MA4(unsafe { _mm256_castsi256_pd(_mm256_set_epi64x(b(m[3]), b(m[2]), b(m[1]), b(m[0]))) })
        }
        /// Each element in one masked 256-bit load (x, y, z and a zero; the mask keeps the load
        /// inside the element, so the last element of a slice is safe), then a 4 × 3 transpose:
        /// four loads and seven shuffles instead of twelve loads and nine shuffles.
        #[inline(always)]
        unsafe fn load_vecs(base: *const Vec3, idx: [u32; 4]) -> VA4 {
            // SAFETY: the caller's.
            let row = |l: usize| unsafe { row3(base.add(idx[l] as usize)) };
            transpose_rows([row(0), row(1), row(2), row(3)])
        }
        /// The rows' differences before one transpose (four subtractions for seven shuffles):
        /// each lane's component is the same IEEE subtraction as after the transposes.
        #[inline(always)]
        unsafe fn load_diff(base: *const Vec3, i: [u32; 4], j: [u32; 4]) -> VA4 {
            // SAFETY: the caller's.
            let row = |l: usize| unsafe { _mm256_sub_pd(row3(base.add(i[l] as usize)), row3(base.add(j[l] as usize))) };
            transpose_rows([row(0), row(1), row(2), row(3)])
        }
        #[inline(always)]
        unsafe fn offsets(p: *const u8) -> A4 {
            // SAFETY: the caller's (four readable bytes).
            A4(unsafe { _mm256_cvtepi32_pd(_mm_cvtepu8_epi32(_mm_cvtsi32_si128((p as *const i32).read_unaligned()))) })
        }
        #[inline(always)]
        unsafe fn store_vecs(base: *mut Vec3, idx: [u32; 4], v: VA4) {
            // SAFETY: the caller's (each element's three f64s are writable; the fourth lane is
            // masked off, and a masked-off lane neither writes nor faults).
            unsafe {
                let xyz = _mm256_set_epi64x(0, -1, -1, -1);
                // [x0 y0 x2 y2], [x1 y1 x3 y3], [z1 z1 z3 z3]
                let (t0, t1) = (_mm256_unpacklo_pd(v.x.0, v.y.0), _mm256_unpackhi_pd(v.x.0, v.y.0));
                let t3 = _mm256_unpackhi_pd(v.z.0, v.z.0);
                // Row l is [x_l y_l z_l ·].
                let rows = [
                    _mm256_permute2f128_pd::<0x20>(t0, v.z.0),
                    _mm256_permute2f128_pd::<0x20>(t1, t3),
                    _mm256_permute2f128_pd::<0x31>(t0, v.z.0),
                    _mm256_permute2f128_pd::<0x31>(t1, t3),
                ];
                for (l, r) in rows.into_iter().enumerate() {
                    _mm256_maskstore_pd(base.add(idx[l] as usize) as *mut Real, xyz, r);
                }
            }
        }
        /// A 4 × 4 transpose of (x, y, z, +0): eight shuffles and four aligned stores.
        #[inline(always)]
        unsafe fn store_rows(dst: *mut Vec3A, v: VA4) {
            // SAFETY: the caller's (four writable, 32-byte aligned rows).
            unsafe {
                let zero = _mm256_setzero_pd();
                // [x0 y0 x2 y2], [x1 y1 x3 y3], [z0 0 z2 0], [z1 0 z3 0]
                let (t0, t1) = (_mm256_unpacklo_pd(v.x.0, v.y.0), _mm256_unpackhi_pd(v.x.0, v.y.0));
                let (t2, t3) = (_mm256_unpacklo_pd(v.z.0, zero), _mm256_unpackhi_pd(v.z.0, zero));
                let d = dst as *mut Real;
                _mm256_store_pd(d, _mm256_permute2f128_pd::<0x20>(t0, t2));
                _mm256_store_pd(d.add(4), _mm256_permute2f128_pd::<0x20>(t1, t3));
                _mm256_store_pd(d.add(8), _mm256_permute2f128_pd::<0x31>(t0, t2));
                _mm256_store_pd(d.add(12), _mm256_permute2f128_pd::<0x31>(t1, t3));
            }
        }
        /// One 256-bit load, add and store: the same lane-wise IEEE adds.
        #[inline(always)]
        unsafe fn row_add(dst: *mut Vec3A, src: *const Vec3A) {
            // SAFETY: the caller's (aligned rows).
            unsafe {
                let (d, s) = (dst as *mut Real, src as *const Real);
                _mm256_store_pd(d, _mm256_add_pd(_mm256_load_pd(d), _mm256_load_pd(s)));
            }
        }
        #[inline(always)]
        unsafe fn row_sub(dst: *mut Vec3A, src: *const Vec3A) {
            // SAFETY: the caller's (aligned rows).
            unsafe {
                let (d, s) = (dst as *mut Real, src as *const Real);
                _mm256_store_pd(d, _mm256_sub_pd(_mm256_load_pd(d), _mm256_load_pd(s)));
            }
        }
    }

    /// A `Vec3` as the row (x, y, z, +0), in one masked 256-bit load: the mask keeps the load
    /// inside the element (a masked-off lane neither reads nor faults).
    ///
    /// # Safety
    /// `p`'s three f64s are readable.
    #[inline(always)]
    unsafe fn row3(p: *const Vec3) -> __m256d {
        // SAFETY: the caller's.
        unsafe { _mm256_maskload_pd(p as *const Real, _mm256_set_epi64x(0, -1, -1, -1)) }
    }

    /// Four rows (x, y, z, ·) as lanes: a 4 × 3 transpose in seven shuffles.
    #[inline(always)]
    fn transpose_rows([r0, r1, r2, r3]: [__m256d; 4]) -> VA4 {
        // SAFETY: AVX, as everywhere in this module.
        unsafe {
            // [x0 x1 z0 z1], [y0 y1 ·0 ·1], [x2 x3 z2 z3], [y2 y3 ·2 ·3]
            let (t0, t1) = (_mm256_unpacklo_pd(r0, r1), _mm256_unpackhi_pd(r0, r1));
            let (t2, t3) = (_mm256_unpacklo_pd(r2, r3), _mm256_unpackhi_pd(r2, r3));
            VA4 {
                x: A4(_mm256_permute2f128_pd::<0x20>(t0, t2)),
                y: A4(_mm256_permute2f128_pd::<0x20>(t1, t3)),
                z: A4(_mm256_permute2f128_pd::<0x31>(t0, t2)),
            }
        }
    }

    /// Hardware gathers (AVX2 `vpgatherdd`, `vgatherdpd`). See [`Gather`](super::Gather).
    pub struct HwGathers;

    // The gathers are AVX2 instructions: the wide passes enable "avx2".
    impl Gather<A4> for HwGathers {
        type I = __m128i;
        #[inline(always)]
        unsafe fn idx_bytes(p: *const u8) -> __m128i {
            // SAFETY: the caller's (four readable bytes).
            unsafe { _mm_cvtepu8_epi32(_mm_cvtsi32_si128((p as *const i32).read_unaligned())) }
        }
        #[inline(always)]
        unsafe fn idx_gather(base: *const u32, idx: __m128i) -> __m128i {
            // SAFETY: the caller's.
            unsafe { _mm_i32gather_epi32::<4>(base as *const i32, idx) }
        }
        #[inline(always)]
        fn idx_array(idx: __m128i) -> [u32; 4] {
            let mut a = [0u32; 4];
            unsafe { _mm_storeu_si128(a.as_mut_ptr() as *mut __m128i, idx) };
            a
        }
        #[inline(always)]
        unsafe fn gather(base: *const Real, idx: __m128i) -> A4 {
            // SAFETY: the caller's (indices below 2³¹, so the signed offsets are the indices).
            A4(unsafe { _mm256_i32gather_pd::<8>(base, idx) })
        }
        #[inline(always)]
        unsafe fn gather_vec(base: *const Vec3, idx: __m128i) -> VA4 {
            // `Vec3` is three `f64`s (x, y, z) without padding: component c of element i is f64
            // number 3i + c. Indices below 2³¹ / 3 keep the offsets below 2³¹.
            let b = base as *const Real;
            let i3 = unsafe { _mm_add_epi32(_mm_add_epi32(idx, idx), idx) };
            let at = |c: i32| unsafe { _mm_add_epi32(i3, _mm_set1_epi32(c)) };
            // SAFETY: the caller's.
            unsafe { VA4 { x: Self::gather(b, at(0)), y: Self::gather(b, at(1)), z: Self::gather(b, at(2)) } }
        }
    }

    /// Whether [`HwGathers`] load faster than [`Loads`](super::Loads) on this processor. Both run
    /// the pair pass's loads (byte offsets into a list of grain ids, then the grains' `Vec3`s)
    /// over a 48 KB table in a fixed pseudo-random order; best of five interleaved rounds each.
    /// About a millisecond, once per process (see [`gathers_pay`](super::gathers_pay)).
    ///
    /// # Safety
    /// The processor has AVX2.
    #[target_feature(enable = "avx2")]
    pub unsafe fn hw_gathers_faster() -> bool {
        use super::Loads;
        use std::hint::black_box;
        const N: usize = 2048;
        let table: Vec<Vec3> = (0..N).map(|k| Vec3::splat(k as Real)).collect();
        let lcg = |k: u32, m: u32| k.wrapping_mul(1_103_515_245).wrapping_add(12_345) >> 8 & (m - 1);
        let ids: Vec<u32> = (0..256).map(|k| lcg(k, N as u32)).collect();
        let list: Vec<u8> = (0..4 * N as u32).map(|k| lcg(k ^ 0x5555, 256) as u8).collect();
        let (mut hw, mut loads) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..5 {
            // SAFETY: AVX2 (the caller's); the slices are as `time` needs.
            unsafe {
                hw = hw.min(time::<HwGathers>(&table, &ids, &list));
                loads = loads.min(time::<Loads>(&table, &ids, &list));
            }
        }
        black_box(hw < loads)
    }

    /// Seconds for [`hw_gathers_faster`]'s loads by `G`.
    ///
    /// # Safety
    /// AVX2; `list`'s entries index `ids`, whose entries index `table`, and `list.len()` is a
    /// multiple of 4.
    #[target_feature(enable = "avx2")]
    unsafe fn time<G: Gather<A4>>(table: &[Vec3], ids: &[u32], list: &[u8]) -> f64 {
        let (t, ids, groups, list) = (std::hint::black_box(table.as_ptr()), ids.as_ptr(), list.len() / 4, list.as_ptr());
        let start = std::time::Instant::now();
        let mut acc = A4::splat(0.0);
        for q in 0..groups {
            // SAFETY: the caller's.
            let v = unsafe { G::gather_vec(t, G::idx_gather(ids, G::idx_bytes(list.add(4 * q)))) };
            acc = acc + v.x + v.y + v.z;
        }
        std::hint::black_box(acc.to_array());
        start.elapsed().as_secs_f64()
    }

    /// Four 3-vectors by component (AVX).
    #[derive(Clone, Copy, Debug, Default)]
    pub struct VA4 {
        x: A4,
        y: A4,
        z: A4,
    }

    lane_vec!(VA4, A4, MA4);
}
