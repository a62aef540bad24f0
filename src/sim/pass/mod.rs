//! The force passes: one range of grains at a time, its grain–grain pairs ([`pair_pass`]), then
//! its wall contacts ([`wall_pass`]), then (inside `World::run`) its integration, chunk by chunk
//! while the grains are in cache. Every pass gives the bits of one contact at a time in list
//! order ([`tests`]).

pub(crate) mod body_pass;
pub(crate) mod pair_law;
pub(crate) mod pair_pass;
pub(crate) mod rolling_pass;
#[cfg(test)]
mod tests;
pub(crate) mod wall_pass;

use super::integrate::{KickStep, Travel, kick_kick_drift};
use super::lanes::{Gather, Wide};
use crate::math::{Real, Vec3, Vec3A};
use crate::sim::material::{ContactModel, PairParams};
use crate::sim::particles::Particles;
use crate::sim::simd::SimdKernel;
use crate::sim::timers::Stopwatch;
use pair_law::PairInput;
pub(crate) use pair_pass::{PREFETCH_MIN_GRAINS, block_pass};
use wall_pass::{WallJob, WallStats, wall_pass};

/// A grain field that every thread of a pass reads and that the thread owning a range of grains
/// writes, in the fused integration, once no other thread reads that range any more (see
/// [`FusedIntegration`]). A raw view: a shared slice would promise that nothing writes the field while the
/// pass lives.
#[derive(Clone, Copy)]
pub(crate) struct GrainField<'a, T> {
    pub(crate) ptr: *mut T,
    pub(crate) len: usize,
    pub(crate) _life: std::marker::PhantomData<&'a mut [T]>,
}

// SAFETY: a field is read by many threads and written only through `range_mut`, whose callers
// own the range written and order their writes after every other thread's reads of it.
unsafe impl<T: Send + Sync> Send for GrainField<'_, T> {}

unsafe impl<T: Send + Sync> Sync for GrainField<'_, T> {}

impl<'a, T> GrainField<'a, T> {
    /// A field the pass may write (through [`GrainField::range_mut`]).
    pub(crate) fn new(s: &'a mut [T]) -> Self {
        GrainField { ptr: s.as_mut_ptr(), len: s.len(), _life: std::marker::PhantomData }
    }
    /// A field the pass only reads: `range_mut` must never be called on it.
    pub(crate) fn read(s: &'a [T]) -> Self {
        GrainField { ptr: s.as_ptr() as *mut T, len: s.len(), _life: std::marker::PhantomData }
    }
    #[inline(always)]
    pub(crate) fn len(&self) -> usize {
        self.len
    }
    #[inline(always)]
    pub(crate) fn as_ptr(&self) -> *const T {
        self.ptr
    }
    /// # Safety
    /// `i` is below the length, and no thread writes element i meanwhile.
    #[inline(always)]
    pub(crate) unsafe fn get_unchecked(&self, i: usize) -> &T {
        // SAFETY: the caller's.
        unsafe { &*self.ptr.add(i) }
    }
    /// Elements [lo, hi) to write.
    ///
    /// # Safety
    /// The field was made by [`GrainField::new`], lo ≤ hi ≤ len, and while the slice lives no
    /// other reference to these elements is used, by this thread or another.
    #[inline(always)]
    pub(crate) unsafe fn range_mut(&self, lo: usize, hi: usize) -> &'a mut [T] {
        debug_assert!(lo <= hi && hi <= self.len);
        // SAFETY: the caller's.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(lo), hi - lo) }
    }
}

impl<T> std::ops::Index<usize> for GrainField<'_, T> {
    type Output = T;
    #[inline(always)]
    fn index(&self, i: usize) -> &T {
        assert!(i < self.len, "grain {i} of {}", self.len);
        // SAFETY: in bounds; writes to a field happen only through `range_mut`, on a range no
        // other thread reads meanwhile.
        unsafe { &*self.ptr.add(i) }
    }
}

/// Grain data of a force pass: positions, velocities and spins as [`GrainField`]s (written only
/// by the fused integration), the rest read-only.
pub(crate) struct PassGrains<'a> {
    pub(crate) x: GrainField<'a, Vec3>,
    pub(crate) v: GrainField<'a, Vec3>,
    pub(crate) omega: GrainField<'a, Vec3>,
    pub(crate) radius: &'a [Real],
    pub(crate) inv_mass: &'a [Real],
    pub(crate) material: &'a [u32],
}

/// The contact law's inputs shared by all pairs of a pass.
#[derive(Clone, Copy)]
pub(crate) struct PassConstants<'a> {
    pub(crate) params: &'a [PairParams],
    pub(crate) n_materials: usize,
    pub(crate) model: &'a ContactModel,
    pub(crate) dt: Real,
    pub(crate) tangential: bool,
    pub(crate) skip_frictionless: bool,
    /// The grains' common radius and 1/mass, if they have one (see [`Skips::uniform_grains`]).
    pub(crate) uniform: Option<(Real, Real)>,
    /// Whether the pair pass prefetches its second grains (see [`PREFETCH_MIN_GRAINS`]).
    pub(crate) prefetch: bool,
    /// The compilation of the passes that runs; same results whichever.
    pub(crate) kernel: SimdKernel,
}

impl PassConstants<'_> {
    /// Whether a pair of type `pp` has a tangential part.
    #[inline(always)]
    pub(crate) fn tangent_for(&self, pp: &PairParams) -> bool {
        self.tangential && (pp.friction > 0.0 || !self.skip_frictionless)
    }
}

/// One grain pair's contribution: force on i (j gets −force) and the torques −d n × f_t.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct PairOut {
    pub(crate) force: Vec3,
    pub(crate) ti: Vec3,
    /// Read only for pairs evaluated ahead of their j's range (threads).
    pub(crate) tj: Vec3,
    pub(crate) normal: Real,
    pub(crate) ratio: Real,
    pub(crate) sliding: bool,
}

/// The first grain of a pair, loaded once for all its pairs (the list is sorted by i).
#[derive(Clone, Copy)]
pub(crate) struct Grain {
    pub(crate) x: Vec3,
    pub(crate) v: Vec3,
    pub(crate) omega: Vec3,
    pub(crate) r: Real,
    pub(crate) inv_mass: Real,
    pub(crate) material: usize,
}

impl<'a> PassGrains<'a> {
    /// A pass that only reads the grains.
    pub(crate) fn read(p: &'a Particles) -> PassGrains<'a> {
        PassGrains {
            x: GrainField::read(&p.x),
            v: GrainField::read(&p.v),
            omega: GrainField::read(&p.omega),
            radius: &p.radius,
            inv_mass: &p.inv_mass,
            material: &p.material,
        }
    }

    /// Pairs (vi[l], vj[l]) as lanes, loaded by `G`.
    ///
    /// With `UNIFORM`, every grain's radius and 1/mass are `uniform` (not loaded).
    ///
    /// # Safety
    /// Every index is a grain id (below the grain count, which is below 2³¹ / 3).
    #[inline(always)]
    pub(crate) unsafe fn lanes_at<L: Wide, G: Gather<L>, const UNIFORM: bool>(
        &self,
        vi: G::I,
        vj: G::I,
        uniform: (Real, Real),
    ) -> PairInput<L> {
        let (x, v, w) = (self.x.as_ptr(), self.v.as_ptr(), self.omega.as_ptr());
        // SAFETY: the caller's; every field slice has the grain count's length.
        unsafe {
            let (ri, rj, imi, imj) = if UNIFORM {
                let (r, im) = (L::splat(uniform.0), L::splat(uniform.1));
                (r, r, im, im)
            } else {
                let (r, im) = (self.radius.as_ptr(), self.inv_mass.as_ptr());
                (G::gather(r, vi), G::gather(r, vj), G::gather(im, vi), G::gather(im, vj))
            };
            PairInput {
                d: G::gather_diff(x, vi, vj),
                dv: G::gather_diff(v, vi, vj),
                wi: G::gather_vec(w, vi),
                wj: G::gather_vec(w, vj),
                ri,
                rj,
                imi,
                imj,
            }
        }
    }
    #[inline(always)]
    pub(crate) fn grain(&self, i: usize) -> Grain {
        Grain {
            x: self.x[i],
            v: self.v[i],
            omega: self.omega[i],
            r: self.radius[i],
            inv_mass: self.inv_mass[i],
            material: self.material[i] as usize,
        }
    }
}

/// The deepest overlap a pass saw and its contact: the first of equals in list order.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct WorstOverlap {
    /// δ / min(R_i, R_j), or δ / R against a wall (0: nothing overlapped).
    pub(crate) ratio: Real,
    /// The contact's index in its list (the first of equal ratios is kept).
    pub(crate) index: usize,
    /// Grain i.
    pub(crate) i: usize,
    /// Grain j, or the wall's or body's index.
    pub(crate) j: usize,
    /// What grain i touches.
    pub(crate) with: Touching,
}

/// What a grain touches in a contact.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) enum Touching {
    /// Another grain.
    #[default]
    Grain,
    /// A wall.
    Wall,
    /// A rigid body.
    Body,
}

impl WorstOverlap {
    /// The overlap guard's words for it.
    pub(crate) fn describe(&self) -> String {
        match self.with {
            Touching::Grain => format!("grains {} and {} overlap by {:.4} of the smaller radius", self.i, self.j, self.ratio),
            Touching::Wall => format!("grain {} overlaps wall {} by {:.4} of its radius", self.i, self.j, self.ratio),
            Touching::Body => format!("grain {} overlaps body {} by {:.4} of its radius", self.i, self.j, self.ratio),
        }
    }
}

/// Counters of a pair pass.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct PassStats {
    pub(crate) contacts: usize,
    pub(crate) sliding: usize,
    pub(crate) worst: WorstOverlap,
}

impl PassStats {
    /// These counters followed by a later pass's, as one pass over both would count (the worst
    /// pair is the first of equals).
    pub(crate) fn then(self, later: PassStats) -> PassStats {
        let worst = if later.worst.ratio > self.worst.ratio { later.worst } else { self.worst };
        PassStats { contacts: self.contacts + later.contacts, sliding: self.sliding + later.sliding, worst }
    }
}

/// The slices a range of grains and its pairs write.
pub(crate) struct RangeOut<'a> {
    pub(crate) force: &'a mut [Vec3A],
    pub(crate) torque: &'a mut [Vec3A],
    pub(crate) hist: &'a mut [Vec3],
    pub(crate) rec_force: &'a mut [Vec3],
    pub(crate) rec_normal: &'a mut [Real],
}

/// A pair evaluated ahead (its second grain belongs to a later range): `None` when not touching.
pub(crate) type CrossCut = Option<PairOut>;

/// Grains per chunk of a [`range_pass`] (a multiple of [`WALL_BLOCK`]): few enough that a chunk's
/// grains are still in cache when its wall contacts and its integration run.
pub(crate) const PASS_CHUNK: usize = 512;

/// The integration a pass runs on each chunk of grains as soon as the chunk's forces are complete
/// (inside [`World::run`], see `World::advance`): this step's second half-kick ([`kick`]), then
/// the next step's first half-kick and drift ([`kick_drift`]), in one sweep ([`kick_kick_drift`]).
/// The same operations on each grain as the separate passes over all grains: the same bits.
#[derive(Clone, Copy)]
pub(crate) struct FusedIntegration<'a> {
    pub(crate) step: KickStep,
    pub(crate) kernel: SimdKernel,
    pub(crate) inv_mass: &'a [Real],
    pub(crate) inv_inertia: &'a [Real],
    pub(crate) radius: &'a [Real],
    pub(crate) x_ref: &'a [glam::Vec3],
}

/// What a fused integration found: the drift's maxima, as [`kick_drift`] returns them, and
/// whether the kick's velocities all stayed finite, as [`kick`] returns it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct DriftMaxima {
    pub(crate) travel: Travel,
    pub(crate) finite: bool,
}

impl Default for DriftMaxima {
    fn default() -> Self {
        DriftMaxima { travel: Travel::default(), finite: true }
    }
}

impl DriftMaxima {
    /// Both chunks' (the maxima and the and do not depend on the order).
    pub(crate) fn merge(self, o: DriftMaxima) -> DriftMaxima {
        DriftMaxima { travel: self.travel.max(o.travel), finite: self.finite & o.finite }
    }
}

/// Seconds a [`range_pass`] spent in each stage (zero unless timed).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct PassTimes {
    pub(crate) contacts: Real,
    pub(crate) walls: Real,
    pub(crate) integration: Real,
}

/// What every range of a force pass shares: the grains, the law's constants, the pair list (the
/// first and second grain of each pair, sorted by the first), the wall pass's job, the fused
/// integration if the pass runs it (see [`FusedIntegration`]), and whether stages are timed.
#[derive(Clone, Copy)]
pub(crate) struct PassJob<'a> {
    pub(crate) grains: &'a PassGrains<'a>,
    pub(crate) constants: &'a PassConstants<'a>,
    pub(crate) pairs: (&'a [u32], &'a [u32]),
    pub(crate) walls: WallJob<'a>,
    pub(crate) fuse: Option<&'a FusedIntegration<'a>>,
    pub(crate) timing: bool,
}

/// One range's part of a force pass: its grains [lo, hi) and pairs [ks, ke), the slices it
/// writes, the results of its pairs across the cut (evaluated ahead, see [`CrossCut`]) with the
/// index of the first of them (`ke` if none), and its spans of the wall list.
pub(crate) struct RangeJob<'a> {
    pub(crate) range: (usize, usize, usize, usize),
    pub(crate) out: RangeOut<'a>,
    pub(crate) cross_cut: &'a [CrossCut],
    pub(crate) first_outside: usize,
    pub(crate) wall_spans: &'a [(u32, u32)],
}

/// What a range's pass counted and found: its pairs', its wall contacts', the fused drift's
/// maxima, and the seconds of each stage.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct RangeResult {
    pub(crate) pairs: PassStats,
    pub(crate) walls: WallStats,
    pub(crate) drift: DriftMaxima,
    pub(crate) times: PassTimes,
}

impl RangeResult {
    /// Two ranges' results as one pass over both (in range order) would count them.
    pub(crate) fn then(self, later: RangeResult) -> RangeResult {
        RangeResult {
            pairs: self.pairs.then(later.pairs),
            walls: self.walls.merge(later.walls),
            drift: self.drift.merge(later.drift),
            times: self.times,
        }
    }
}

/// The pass over one range of grains [lo, hi) and their pairs [ks, ke), chunk by chunk of
/// [`PASS_CHUNK`] grains: the chunk's pairs ([`block_pass`]), then its wall contacts
/// ([`wall_pass`], `spans` holding the range's part of the wall list), then, with `fuse`, its
/// integration. A chunk's forces are complete once its pairs and walls are done: the list is
/// sorted by i with i < j, so no later pair adds to the chunk's grains or reads them. Every grain
/// receives its contributions in the order of one pass over all pairs, then all walls: the same
/// bits as that, and whatever the chunking. The chunk holding the range's first pair across the
/// cut (`first_outside`, see [`block_pass`]) runs to the end of the range.
///
/// # Safety
/// As for [`wall_pass`] (the list entries in `spans` and the blocks of [lo, hi) are this call's
/// alone). With `fuse`: `kin`'s x, v and ω were made by [`GrainField::new`], and no other thread
/// reads grains [lo, hi) of them from the start of this call to the end of the pass (the pairs
/// across the cuts, which read two ranges' grains, were all evaluated before any range's call,
/// and the pair pass then reads no grain of a later range: see [`block_pass_lanes`]).
pub(crate) unsafe fn range_pass(job: &PassJob, range: RangeJob) -> RangeResult {
    let PassJob { grains: kin, constants: law, pairs: (a, b), walls, fuse, timing } = *job;
    let RangeJob { range: (lo, hi, ks, ke), out, cross_cut: ahead, first_outside, wall_spans: spans } = range;
    let RangeOut { force, torque, hist, rec_force, rec_normal } = out;
    let record = !rec_force.is_empty();
    let (wa, wb) = walls.list;
    let mut sw = Stopwatch::start(timing);
    let (mut st, mut ws, mut dr, mut tm) = (PassStats::default(), WallStats::default(), DriftMaxima::default(), PassTimes::default());
    let (mut c0, mut k0) = (lo, ks);
    while c0 < hi {
        let mut c1 = (c0 + PASS_CHUNK).min(hi);
        let mut k1 = galloping_partition_point(a, k0, ke, c1);
        if k1 > first_outside {
            (c1, k1) = (hi, ke);
        }
        let (h, r) = (k0 - ks, k1 - ks);
        let o = RangeOut {
            force: &mut force[c0 - lo..],
            torque: &mut torque[c0 - lo..],
            hist: &mut hist[h..r],
            rec_force: if record { &mut rec_force[h..r] } else { &mut [] },
            rec_normal: if record { &mut rec_normal[h..r] } else { &mut [] },
        };
        let ahead = if k1 > first_outside { ahead } else { &[] };
        st = st.then(block_pass(kin, law, (a, b), (c0, hi, k0, k1), o, ahead, first_outside.clamp(k0, k1)));
        tm.contacts += sw.lap();

        // The chunk's part of each wall's run, a few walls per call.
        let mut buf = [(0u32, 0u32); 8];
        let mut nb = 0;
        let (fc, tc) = (&mut force[c0 - lo..c1 - lo], &mut torque[c0 - lo..c1 - lo]);
        for &(s0, e0) in spans {
            let (mut s, e0) = (s0 as usize, e0 as usize);
            while s < e0 {
                let w = wa[s];
                let e = s + wa[s..e0].partition_point(|&x| x <= w);
                let run = &wb[s..e];
                let cs = s + run.partition_point(|&g| (g as usize) < c0);
                let ce = s + run.partition_point(|&g| (g as usize) < c1);
                if ce > cs {
                    buf[nb] = (cs as u32, ce as u32);
                    nb += 1;
                }
                if nb == buf.len() {
                    // SAFETY: the caller's; the entries lie in `spans` and hold grains of the chunk.
                    ws = ws.merge(unsafe { wall_pass(kin, law, walls, &buf[..nb], c0, fc, tc) });
                    nb = 0;
                }
                s = e;
            }
        }
        if nb > 0 {
            // SAFETY: as above.
            ws = ws.merge(unsafe { wall_pass(kin, law, walls, &buf[..nb], c0, fc, tc) });
        }
        tm.walls += sw.lap();

        if let Some(f) = fuse {
            // SAFETY: the caller's: the chunk's grains are read by no one else now, and no later
            // pair of this pass reads them.
            dr = dr.merge(unsafe { integrate_chunk(kin, f, c0, c1, fc, tc) });
            tm.integration += sw.lap();
        }
        (c0, k0) = (c1, k1);
    }
    RangeResult { pairs: st, walls: ws, drift: dr, times: tm }
}

/// The first index k in [k0, ke] with `a[k]` ≥ `c` (`a[k0..ke]` sorted): the same as a binary
/// search of `a[k0..ke]`, but probing forward from k0 by doubling steps, so its reads lie near k0
/// (where the pass reads next) instead of across the list.
#[inline]
pub(crate) fn galloping_partition_point(a: &[u32], k0: usize, ke: usize, c: usize) -> usize {
    let (mut lo, mut step) = (k0, 1);
    let hi = loop {
        let hi = (lo + step).min(ke);
        if hi == ke || a[hi] as usize >= c {
            break hi;
        }
        lo = hi;
        step *= 2;
    };
    lo + a[lo..hi].partition_point(|&i| (i as usize) < c)
}

/// The fused integration of grains [c0, c1) (see [`FusedIntegration`]); `force`, `torque` are theirs.
///
/// # Safety
/// `kin`'s x, v and ω were made by [`GrainField::new`], and no other reference to their elements
/// [c0, c1) is used during the call.
pub(crate) unsafe fn integrate_chunk(
    kin: &PassGrains,
    f: &FusedIntegration,
    c0: usize,
    c1: usize,
    force: &mut [Vec3A],
    torque: &mut [Vec3A],
) -> DriftMaxima {
    // SAFETY: the caller's.
    let (x, v, w) = unsafe { (kin.x.range_mut(c0, c1), kin.v.range_mut(c0, c1), kin.omega.range_mut(c0, c1)) };
    let (im, ii) = (&f.inv_mass[c0..c1], &f.inv_inertia[c0..c1]);
    let (finite, travel) = kick_kick_drift(((x, v, w), (&*force, &*torque, im, ii, &f.radius[c0..c1], &f.x_ref[c0..c1])), f.step, f.kernel);
    // Zeroed while in cache: the next pass adds into them without a sweep of its own.
    force.fill(Vec3A::ZERO);
    torque.fill(Vec3A::ZERO);
    DriftMaxima { travel, finite }
}
