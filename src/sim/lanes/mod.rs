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
/// measured once per process (a short timing of both). `false` without AVX2.
#[cfg(target_arch = "x86_64")]
pub fn gathers_pay() -> bool {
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

mod portable;
pub use portable::F4;
#[cfg(test)]
use portable::V4;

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
mod avx;
#[cfg(target_arch = "x86_64")]
pub use avx::{A4, HwGathers, hw_gathers_faster};
