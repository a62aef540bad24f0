//! Four lanes in one 256-bit AVX register. Every operation is an `#[inline(always)]` wrapper of an
//! AVX intrinsic, so it must only run inside a function compiled with AVX enabled
//! (`#[target_feature(enable = "avx2")]`, entered after `is_x86_feature_detected!`): there the
//! wrappers and the intrinsics inline into straight vector code held in registers.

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
