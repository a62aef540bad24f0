//! The grain–grain pair pass in vector lanes: rounds of [`CHUNK`] pairs, the touching ones found
//! without a branch, the law four pairs at a time, the forces and torques added to the grains in
//! pair order. Compiled for each SIMD path; every one gives the bits of one pair at a time.

use super::pair_law::{Geometry, pair_forces, pair_geometry};
use super::{CrossCut, PassConstants, PassGrains, PassStats, RangeOut, Touching, WorstOverlap};
use crate::math::{Real, Vec3, Vec3A};
use crate::sim::contact::{LawParams, NoObserver};
#[cfg(target_arch = "x86_64")]
use crate::sim::lanes::{A4, HwGathers};
use crate::sim::lanes::{F4, Gather, Loads, Wide};
use crate::sim::material::{ContactModel, PairParams};
use crate::sim::simd::SimdKernel;
use std::mem::MaybeUninit;

/// Grain count from which the pair pass prefetches the next round's second grains (position,
/// velocity, spin, force and torque), one round ahead. A pair's second grain j > i is often met
/// before the pass's sweep reaches it; once the state outgrows the caches (a few hundred bytes
/// per grain) each such first meeting can be a wait on memory. Below the threshold the state is
/// in cache and the prefetches only cost instructions. In the spatial order of
/// `scene::packing::spatial_order` the hardware's own prefetch mostly follows; this one is a
/// hint for less regular orders (docs/performance.md).
pub(crate) const PREFETCH_MIN_GRAINS: usize = 20_000;

/// Asks the cache for the line at `p` (a hint: never faults, whatever the address).
#[inline(always)]
pub(crate) fn prefetch<T>(p: *const T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch reads nothing and cannot fault; SSE is part of x86_64.
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(p as *const i8)
    };
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

/// Pairs handled per round of a block pass (the touching ones are evaluated four at a time).
pub(crate) const CHUNK: usize = 64;

/// The pair pass over the grains [lo, hi) and their pairs [ks, ke) (the list is sorted by i, and
/// every pair's i lies in [lo, hi)). Pairs whose j lies at or beyond `hi` were evaluated ahead,
/// in pair order, into `ahead`; their result is added here, at their place in the order.
/// `out` holds the range's slices (offset by lo and ks). `first_outside`: the first pair whose j
/// lies at or beyond `hi` (`ke` if none).
///
/// Runs [`block_pass_lanes`] compiled for the processor's widest registers (see [`SimdKernel`]): the
/// same operations on every path, so the same bits.
pub(crate) fn block_pass(
    kin: &PassGrains,
    law: &PassConstants,
    (a, b): (&[u32], &[u32]),
    (lo, hi, ks, ke): (usize, usize, usize, usize),
    out: RangeOut,
    ahead: &[CrossCut],
    first_outside: usize,
) -> PassStats {
    // The pairs before the first whose second grain lies beyond hi (all of them on one thread;
    // on more, all but a few at the range's end, near the cut) take the compilation for pairs
    // inside; the rest the general one. The same pairs in the same order either way: the same
    // bits.
    let split = first_outside.clamp(ks, ke);
    if split == ke {
        return block_pass_as(kin, law, (a, b), (lo, hi, ks, ke), out, ahead, true);
    }
    let RangeOut { force, torque, hist, rec_force, rec_normal } = out;
    let record = !rec_force.is_empty();
    let (h0, h1) = hist.split_at_mut(split - ks);
    let (rf0, rf1) = if record { rec_force.split_at_mut(split - ks) } else { (&mut [][..], &mut [][..]) };
    let (rn0, rn1) = if record { rec_normal.split_at_mut(split - ks) } else { (&mut [][..], &mut [][..]) };
    let head = RangeOut { force: &mut *force, torque: &mut *torque, hist: h0, rec_force: rf0, rec_normal: rn0 };
    let first = block_pass_as(kin, law, (a, b), (lo, hi, ks, split), head, &[], true);
    let tail = RangeOut { force, torque, hist: h1, rec_force: rf1, rec_normal: rn1 };
    first.then(block_pass_as(kin, law, (a, b), (lo, hi, split, ke), tail, ahead, false))
}

/// [`block_pass`], compiled for ranges whose pairs' second grains all lie inside if
/// `all_inside` (which the caller checks), else for any range.
pub(crate) fn block_pass_as(
    kin: &PassGrains,
    law: &PassConstants,
    pairs: (&[u32], &[u32]),
    range: (usize, usize, usize, usize),
    out: RangeOut,
    ahead: &[CrossCut],
    all_inside: bool,
) -> PassStats {
    let default_model = law.model.without_rolling() == ContactModel::DEFAULT;
    macro_rules! pass {
        ($f:ident::<$($g:ty),*>) => {
            match (all_inside, law.uniform.is_some(), default_model) {
                (true, true, true) => $f::<$($g,)* true, true, true>(kin, law, pairs, range, out, ahead),
                (true, true, false) => $f::<$($g,)* true, true, false>(kin, law, pairs, range, out, ahead),
                (true, false, true) => $f::<$($g,)* true, false, true>(kin, law, pairs, range, out, ahead),
                (true, false, false) => $f::<$($g,)* true, false, false>(kin, law, pairs, range, out, ahead),
                (false, true, true) => $f::<$($g,)* false, true, true>(kin, law, pairs, range, out, ahead),
                (false, true, false) => $f::<$($g,)* false, true, false>(kin, law, pairs, range, out, ahead),
                (false, false, true) => $f::<$($g,)* false, false, true>(kin, law, pairs, range, out, ahead),
                (false, false, false) => $f::<$($g,)* false, false, false>(kin, law, pairs, range, out, ahead),
            }
        };
    }
    match law.kernel {
        // SAFETY: `for_cpu` found the features these compilations need.
        #[cfg(target_arch = "x86_64")]
        SimdKernel::Avx512vl { gathers: false } => unsafe { pass!(block_pass_avx512vl::<Loads>) },
        #[cfg(target_arch = "x86_64")]
        SimdKernel::Avx512vl { gathers: true } => unsafe { pass!(block_pass_avx512vl::<HwGathers>) },
        #[cfg(target_arch = "x86_64")]
        SimdKernel::Avx2 { gathers: false } => unsafe { pass!(block_pass_avx2::<Loads>) },
        #[cfg(target_arch = "x86_64")]
        SimdKernel::Avx2 { gathers: true } => unsafe { pass!(block_pass_avx2::<HwGathers>) },
        SimdKernel::Baseline => pass!(block_pass_lanes::<F4, Loads>),
    }
}

/// The wide compilations of the pair pass: [`block_pass_lanes`] over [`A4`] with the target
/// features of each path (the caller checks them at run time through [`SimdKernel`]).
macro_rules! wide_block_pass {
    ($($features:literal: $block:ident;)*) => {$(
        /// [`block_pass_lanes`] over [`A4`], loading by `G`.
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $features)]
        unsafe fn $block<G: Gather<A4>, const ALL_INSIDE: bool, const UNIFORM: bool, const DEFAULT_MODEL: bool>(
            kin: &PassGrains, law: &PassConstants, pairs: (&[u32], &[u32]), range: (usize, usize, usize, usize), out: RangeOut, ahead: &[CrossCut]
        ) -> PassStats {
            block_pass_lanes::<A4, G, ALL_INSIDE, UNIFORM, DEFAULT_MODEL>(kin, law, pairs, range, out, ahead)
        }
    )*};
}
wide_block_pass! {
    "avx2,avx512f,avx512vl,avx512dq": block_pass_avx512vl;
    "avx2": block_pass_avx2;
}

/// One round's values of a real, by rank; written before read, so left uninitialised (no fill
/// per pass).
pub(crate) type Ranks = [MaybeUninit<Real>; CHUNK + 4];

/// One round's vectors by rank, as padded rows (x, y, z, +0) that one 256-bit register adds to a
/// grain's sum whole; written before read, so left uninitialised.
pub(crate) type Rows = [MaybeUninit<Vec3A>; CHUNK + 4];

/// The results of one round's touching pairs, by their rank among them, lane vectors stored
/// whole (four at a time) and read back one pair at a time. `CHUNK + 4` leaves room for the last
/// group's padding lanes. A round reads only the ranks it wrote.
pub(crate) struct RoundOut {
    /// The force on i and the torques on i and j, as rows for phase 3's adds.
    pub(crate) force: Rows,
    pub(crate) ti: Rows,
    pub(crate) tj: Rows,
    pub(crate) hist: [Ranks; 3],
    /// Normal force magnitudes, kept only when forces are recorded.
    pub(crate) normal: Ranks,
}

impl RoundOut {
    pub(crate) fn new() -> RoundOut {
        let u = [MaybeUninit::uninit(); CHUNK + 4];
        let rows = [MaybeUninit::uninit(); CHUNK + 4];
        RoundOut { force: rows, ti: rows, tj: rows, hist: [u; 3], normal: u }
    }
    /// Stores group `q`'s lanes of `v` as rows 4q..4q+4.
    #[inline(always)]
    pub(crate) fn put_rows<L: Wide>(dst: &mut Rows, q: usize, v: L::V) {
        let d = &mut dst[4 * q..4 * q + 4];
        // SAFETY: `d` holds four rows (aligned, as every `Vec3A`).
        unsafe { L::store_rows(d.as_mut_ptr() as *mut Vec3A, v) };
    }
    /// Rank `r`'s row of `src`.
    ///
    /// # Safety
    /// Rank r of `src` was written this round (r < CHUNK + 4).
    #[inline(always)]
    pub(crate) unsafe fn row(src: &Rows, r: usize) -> *const Vec3A {
        debug_assert!(r < CHUNK);
        // SAFETY: the caller's.
        unsafe { src.get_unchecked(r).as_ptr() }
    }
    /// Stores `v`'s lanes at ranks 4q..4q+4.
    #[inline(always)]
    pub(crate) fn put_lanes<L: Wide>(dst: &mut Ranks, q: usize, v: L) {
        for (d, x) in dst[4 * q..4 * q + 4].iter_mut().zip(v.to_array()) {
            *d = MaybeUninit::new(x);
        }
    }
    /// Stores group `q`'s lanes of `v` at ranks 4q..4q+4.
    #[inline(always)]
    pub(crate) fn put<L: Wide>(dst: &mut [Ranks; 3], q: usize, v: L::V) {
        let [x, y, z] = L::vec_components(v);
        Self::put_lanes(&mut dst[0], q, x);
        Self::put_lanes(&mut dst[1], q, y);
        Self::put_lanes(&mut dst[2], q, z);
    }
    /// Rank `r`'s vector of `src`.
    ///
    /// # Safety
    /// Rank r of `src` was written this round (r < CHUNK + 4).
    #[inline(always)]
    pub(crate) unsafe fn get(src: &[Ranks; 3], r: usize) -> Vec3 {
        debug_assert!(r < CHUNK);
        // SAFETY: the caller's.
        unsafe {
            Vec3::new(src[0].get_unchecked(r).assume_init(), src[1].get_unchecked(r).assume_init(), src[2].get_unchecked(r).assume_init())
        }
    }
}

/// The block pass, round by round of [`CHUNK`] pairs:
/// 1. find the touching pairs, and drop the history of the others;
/// 2. evaluate the touching pairs four at a time with [`pair_geometry`] and [`pair_forces`] over
///    the lanes `L` ([`A4`] or [`F4`]), loading them by `G` ([`Gather`]);
/// 3. add each touching pair's force and torques to its grains in pair order, as one pair at a
///    time would. A pair that does not touch is skipped: its contribution is +0, and adding +0 to
///    a sum that started at +0 leaves every bit as it was (such a sum never becomes −0).
///
/// `ALL_INSIDE`: the caller promises every pair's j lies below `hi` (no pair evaluated ahead),
/// which drops the outside test and the second list.
#[inline(always)]
pub(crate) fn block_pass_lanes<L: Wide, G: Gather<L>, const ALL_INSIDE: bool, const UNIFORM: bool, const DEFAULT_MODEL: bool>(
    kin: &PassGrains,
    law: &PassConstants,
    (a, b): (&[u32], &[u32]),
    (lo, hi, ks, ke): (usize, usize, usize, usize),
    out: RangeOut,
    ahead: &[CrossCut],
) -> PassStats {
    // With `DEFAULT_MODEL` (the caller checks that the world's model is the default), the law
    // reads the model from a constant: its choices are then known where it is compiled, and their
    // branches, and the values kept across them, go. The same operations: the same bits.
    let with_default;
    let law = if DEFAULT_MODEL {
        debug_assert!(law.model.without_rolling() == ContactModel::DEFAULT);
        with_default = PassConstants { model: &ContactModel::DEFAULT, ..*law };
        &with_default
    } else {
        law
    };
    let RangeOut { force, torque, hist, rec_force, rec_normal } = out;
    let record = !rec_force.is_empty();
    let tangential = law.tangential;
    let mut st = PassStats::default();
    // The largest δ/min(R) so far and its pair's index (usize::MAX: none above 0) among the
    // pairs evaluated ahead, and the counters, in locals (`st` is the return slot, which would be
    // written every pair).
    let (mut worst, mut worst_k): (Real, usize) = (0.0, usize::MAX);
    // Among the touching pairs evaluated here, lane by lane: each lane's largest δ/min(R) and
    // the index of its first pair with it (as a real: exact below 2⁵³).
    let mut best = (L::splat(0.0), L::splat(0.0));
    let (mut contacts, mut sliding) = (0, 0);
    let mut next_ahead = 0;
    assert!(ke <= a.len() && ke <= b.len() && ke - ks <= hist.len() && hi - lo <= force.len() && hi - lo <= torque.len());
    assert!(!record || (ke - ks <= rec_force.len() && ke - ks <= rec_normal.len()));
    let n = kin.x.len();
    // Raw pointers for the per-pair loops: every index below is checked once by the asserts above
    // or by the pair list's invariant (grain ids below the grain count, see `eval_pair_observed`),
    // which the debug asserts recheck.
    let (pa, pb, ph) = (a.as_ptr(), b.as_ptr(), hist.as_mut_ptr());
    let (pf, pt) = (force.as_mut_ptr(), torque.as_mut_ptr());
    // The touching pairs of the round (offsets from k0), and the pairs phase 3 adds: the touching
    // ones and those evaluated ahead, in pair order.
    let mut list = [0u8; CHUNK + 4];
    let mut apply = [0u8; CHUNK];
    let mut sink = Vec3::ZERO;
    // The grains' common radius and 1/mass (with `UNIFORM`; see [`Skips::uniform_grains`]).
    let one_grain = law.uniform.unwrap_or_default();
    let uniform =
        if law.n_materials == 1 { Some((LawParams::<L>::splat(&law.params[0]), L::mask(law.tangent_for(&law.params[0])))) } else { None };
    // Per group of the round, written by the geometry sweep and read by the law sweep after it
    // (`params` only without `uniform`): no fill per pass.
    let mut geo = [const { MaybeUninit::<Geometry<L>>::uninit() }; CHUNK / 4];
    let mut hs = [const { MaybeUninit::<L::V>::uninit() }; CHUNK / 4];
    let mut params = [const { MaybeUninit::<(LawParams<L>, L::Mask)>::uninit() }; CHUNK / 4];
    let mut res = RoundOut::new();
    let far = law.prefetch;
    // The grains' sums from grain 0 (wrapping: only ever offset back into the range, or handed
    // to a prefetch, which reads nothing).
    let (pf0, pt0) = (pf.wrapping_sub(lo), pt.wrapping_sub(lo));
    let mut k0 = ks;
    while k0 < ke {
        let k1 = (k0 + CHUNK).min(ke);
        // 1. Which pairs touch, without a branch on the answer (it is unpredictable). The history
        // of a pair that does not touch is dropped here (a pair evaluated ahead keeps its own,
        // and a touching pair's is rewritten in phase 3): the store goes to `sink` otherwise. With
        // every pair inside and the touching pairs' histories rewritten in phase 3 (friction),
        // the round's histories are cleared whole instead, once phase 2 has read them.
        let (mut m, mut na) = (0, 0);
        let clear_round = ALL_INSIDE && tangential;
        // The loop compiled twice, with and without the per-pair clearing.
        macro_rules! touch_test {
            ($clear:expr) => {
                for k in k0..k1 {
                    // The next round's second grains, ahead of the hardware's prefetch (see
                    // `PREFETCH_MIN_GRAINS`).
                    if far && k + CHUNK < ke {
                        // SAFETY: k + CHUNK < ke ≤ b.len() (asserted).
                        let jp = unsafe { *pb.add(k + CHUNK) as usize };
                        prefetch(kin.x.as_ptr().wrapping_add(jp));
                        prefetch(kin.v.as_ptr().wrapping_add(jp));
                        prefetch(kin.omega.as_ptr().wrapping_add(jp));
                        prefetch(pf0.wrapping_add(jp));
                        prefetch(pt0.wrapping_add(jp));
                    }
                    // SAFETY: k < ke ≤ a.len(), b.len() (asserted).
                    let (i, j) = unsafe { (*pa.add(k) as usize, *pb.add(k) as usize) };
                    debug_assert!(i < n && j < n && i >= lo && i < hi);
                    let inside = ALL_INSIDE || j < hi;
                    // A pair across the cut reads grain i twice instead of j: the range that owns
                    // j may be integrating it by now (see `range_pass`), and such a pair's
                    // result comes from `ahead` whatever its distance.
                    let j = if inside { j } else { i };
                    // SAFETY: grain ids are below the grain count.
                    let (xi, xj) = unsafe { (*kin.x.get_unchecked(i), *kin.x.get_unchecked(j)) };
                    // SAFETY: as above.
                    let rs = if UNIFORM {
                        one_grain.0 + one_grain.0
                    } else {
                        unsafe { *kin.radius.get_unchecked(i) + *kin.radius.get_unchecked(j) }
                    };
                    // Spelled as in `eval_pair_observed` (a NaN distance counts as touching there too).
                    #[allow(clippy::neg_cmp_op_on_partial_ord)]
                    let touch = !((xi - xj).length_squared() >= rs * rs);
                    let kk = (k - k0) as u8;
                    // SAFETY: m ≤ na ≤ k − k0 < CHUNK.
                    unsafe {
                        *list.get_unchecked_mut(m) = kk;
                        if !ALL_INSIDE {
                            *apply.get_unchecked_mut(na) = kk;
                        }
                    }
                    m += (inside & touch) as usize;
                    if !ALL_INSIDE {
                        na += (touch | !inside) as usize;
                    }
                    if !$clear {
                        // SAFETY: k − ks < hist.len() (asserted); `sink` is a local.
                        let dst = if inside & !touch { unsafe { ph.add(k - ks) } } else { &mut sink as *mut Vec3 };
                        unsafe { *dst = Vec3::ZERO };
                    }
                }
            };
        }
        if clear_round {
            touch_test!(true)
        } else {
            touch_test!(false)
        }
        contacts += m;
        // 2. The touching pairs, four at a time (the last group repeats its last pair), in two
        // sweeps over the groups that each keep few vectors live: inputs and geometry, then the
        // law and its results out.
        let groups = m.div_ceil(4);
        let round_base = L::splat(k0 as Real);
        // The last group's lanes past the last pair repeat it.
        if m > 0 {
            let last = list[m - 1];
            list[m..m + 4].fill(last);
        }
        for q in 0..groups {
            // SAFETY: list[4q..4q + 4] lies within list (4q < m ≤ CHUNK, and list has CHUNK + 4
            // entries); its entries are offsets c < k1 − k0 of touching pairs, so k0 + c < ke
            // (asserted against the slices' lengths), and their grain ids are below the grain
            // count, which is below 2³¹ / 3 (checked when the world is built).
            let (vi, vj, h) = unsafe {
                let c = G::idx_bytes(list.as_ptr().add(4 * q));
                (G::idx_gather(pa.add(k0), c), G::idx_gather(pb.add(k0), c), G::gather_vec(ph.add(k0 - ks), c))
            };
            geo[q].write(pair_geometry::<L, UNIFORM>(&unsafe { kin.lanes_at::<L, G, UNIFORM>(vi, vj, one_grain) }));
            hs[q].write(h);
            if uniform.is_none() {
                let (ii, jj) = (G::idx_array(vi), G::idx_array(vj));
                let p: [&PairParams; 4] = std::array::from_fn(|l| {
                    &law.params[kin.material[ii[l] as usize] as usize * law.n_materials + kin.material[jj[l] as usize] as usize]
                });
                params[q].write((LawParams::<L>::gather(p), L::mask_from(std::array::from_fn(|l| law.tangent_for(p[l])))));
            }
        }
        if clear_round {
            // SAFETY: [k0 − ks, k1 − ks) lies within hist (asserted); all-zero bits are +0.0.
            unsafe { std::ptr::write_bytes(ph.add(k0 - ks), 0, k1 - k0) };
        }
        for q in 0..groups {
            let (pp, tang) = match &uniform {
                Some(u) => u,
                // SAFETY: written above for every group of this round (no `uniform`).
                None => unsafe { params[q].assume_init_ref() },
            };
            // SAFETY: the geometry sweep wrote every group of this round.
            let (g, hq) = unsafe { (geo[q].assume_init_ref(), hs[q].assume_init_mut()) };
            let o = pair_forces(law, g, pp, *tang, hq, &mut NoObserver);
            RoundOut::put_rows::<L>(&mut res.force, q, o.force);
            // Without friction there are no torques, and phase 3 leaves the histories alone.
            if tangential {
                RoundOut::put_rows::<L>(&mut res.ti, q, o.ti);
                // Equal grains: the torques on i and j are one value (see `pair_geometry`).
                if !UNIFORM {
                    RoundOut::put_rows::<L>(&mut res.tj, q, o.tj);
                }
                if clear_round {
                    // Every pair inside: the new histories go straight to their pairs (the
                    // round's were cleared above; the padding lanes repeat the last pair, and
                    // store the same value again).
                    let c = std::array::from_fn(|l| list[4 * q + l] as u32);
                    // SAFETY: each offset c < k1 − k0, so k0 + c < ke, within hist (asserted).
                    unsafe { L::store_vecs(ph.add(k0 - ks), c, *hq) };
                } else {
                    RoundOut::put::<L>(&mut res.hist, q, *hq);
                }
            }
            // The worst overlap, lane by lane (see `best`).
            // SAFETY: list[4q..4q + 4] lies within list (see above).
            let kv = unsafe { L::offsets(list.as_ptr().add(4 * q)) } + round_base;
            let gt = o.ratio.gt(best.0);
            best = (L::select(gt, o.ratio, best.0), L::select(gt, kv, best.1));
            if record {
                RoundOut::put_lanes(&mut res.normal, q, o.normal);
            }
            // The lanes past the last pair repeat it: not counted.
            let valid = (1u32 << (m - 4 * q).min(4)) - 1;
            sliding += (L::bits(o.sliding) & valid).count_ones() as usize;
        }
        // 3. Forces and torques to the grains, in pair order.
        if record {
            for k in k0..k1 {
                rec_force[k - ks] = Vec3::ZERO;
                rec_normal[k - ks] = 0.0;
            }
        }
        let mut r = 0;
        // With every pair inside, the pairs to add are the touching ones.
        let apply = if ALL_INSIDE { &list[..m] } else { &apply[..na] };
        // The loop compiled for each of the pass's settings, which hold for the whole pass.
        macro_rules! scatter {
            ($tangential:expr, $record:expr) => {{
                let (tangential, record): (bool, bool) = ($tangential, $record);
                // Rederived from the constant, so that it is one in this copy too.
                let clear_round = ALL_INSIDE && tangential;
                for &kk in apply {
                    let k = k0 + kk as usize;
                    // SAFETY: k < ke (as in phase 1).
                    let (i, j) = unsafe { (*pa.add(k) as usize, *pb.add(k) as usize) };
                    if !ALL_INSIDE && j >= hi {
                        // Evaluated ahead (rare): its own history, no force on j here.
                        let o = ahead[next_ahead].as_ref();
                        next_ahead += 1;
                        if let Some(o) = o {
                            contacts += 1;
                            if o.ratio > worst {
                                (worst, worst_k) = (o.ratio, k);
                            }
                            force[i - lo] += o.force;
                            if tangential {
                                torque[i - lo] -= o.ti;
                            }
                            sliding += o.sliding as usize;
                            if record {
                                rec_force[k - ks] = o.force;
                                rec_normal[k - ks] = o.normal;
                            }
                        }
                        continue;
                    }
                    debug_assert!(r < m);
                    // SAFETY: r < m ≤ CHUNK.
                    // SAFETY (the gets below too): r < m, and phase 2 wrote ranks 0..m of this round.
                    let f = unsafe { RoundOut::row(&res.force, r) };
                    // SAFETY: lo ≤ i, j < hi (the range's grains) and hi − lo ≤ force.len(), torque.len()
                    // (asserted); the rows were written this round.
                    unsafe {
                        L::row_add(pf0.wrapping_add(i), f);
                        L::row_sub(pf0.wrapping_add(j), f);
                        if tangential {
                            L::row_sub(pt0.wrapping_add(i), RoundOut::row(&res.ti, r));
                            L::row_sub(pt0.wrapping_add(j), RoundOut::row(if UNIFORM { &res.ti } else { &res.tj }, r));
                            if !clear_round {
                                *ph.add(k - ks) = RoundOut::get(&res.hist, r);
                            }
                        }
                    }
                    if record {
                        // SAFETY: written this round (see above).
                        rec_force[k - ks] = unsafe { (*f).get() };
                        // SAFETY: written with the record on (see above).
                        rec_normal[k - ks] = unsafe { res.normal[r].assume_init() };
                    }
                    r += 1;
                }
            }};
        }
        match (tangential, record) {
            (true, false) => scatter!(true, false),
            (false, false) => scatter!(false, false),
            (t, true) => scatter!(t, true),
        }
        k0 = k1;
    }
    (st.contacts, st.sliding) = (contacts, sliding);
    // The worst pair of all, the first of equals: each lane kept the first of its equals, and
    // every pair ran in some lane (a padding lane repeats a pair of its group).
    for (r, k) in best.0.to_array().into_iter().zip(best.1.to_array()) {
        if r > worst || (r == worst && r > 0.0 && (k as usize) < worst_k) {
            (worst, worst_k) = (r, k as usize);
        }
    }
    if worst_k != usize::MAX {
        st.worst = WorstOverlap { ratio: worst, index: worst_k, i: a[worst_k] as usize, j: b[worst_k] as usize, with: Touching::Grain };
    }
    st
}
