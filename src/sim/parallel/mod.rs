//! Threads of the step: the grains cut into contiguous ranges with equal numbers of pairs, one per
//! thread, run by a team of spinning helpers ([`team`]; with the `parallel` feature, natively),
//! or by its serial stand-in (one part, this thread) otherwise. The only place that knows which.

#[cfg(all(feature = "parallel", not(target_arch = "wasm32")))]
pub(crate) mod team;
#[cfg(not(all(feature = "parallel", not(target_arch = "wasm32"))))]
#[path = "serial.rs"]
pub(crate) mod team;

use super::pass::pair_law::eval_pair;
use super::pass::wall_pass::WALL_BLOCK;
use super::pass::{CrossCut, GrainField, PassJob, RangeJob, RangeOut, RangeResult, range_pass};
use crate::math::{Real, Vec3, Vec3A};
use crate::sim::neighbour::PairList;

/// The most threads a world runs (its per-step hand-over slots live on the stack).
pub const MAX_THREADS: usize = 64;

/// Grain count from which the kick and drift also run on the team (below it a hand-over costs
/// more than it saves).
pub(crate) const PARALLEL_INTEGRATION_MIN: usize = 4096;

/// Threads of the step (feature `parallel`, native only), run by a [`team::Team`] whose
/// helpers spin between the step's hand-overs. The grains are cut into contiguous ranges, one per
/// thread, holding about equal numbers of pairs. In one job, the parts first share out the pairs
/// whose second grain lies in a later range than their first (few: the pairs across a cut),
/// evaluate them, and wait for each other. Then each range zeroes its grains (unless the last
/// pass's fused integration left them zero), adds the contributions of such pairs from earlier
/// ranges (all earlier in pair order), and runs the serial block pass, which takes its own such
/// pairs' results at their place in the order. Every grain therefore sums its pairs in exactly the
/// serial order: the results are bit-identical whatever the thread count.
#[derive(Default)]
pub(crate) struct Parallel {
    pub(crate) threads: usize,
    pub(crate) team: Option<std::sync::Arc<team::Team>>,
    /// (lo, hi, ks, ke) of each range.
    pub(crate) ranges: Vec<(usize, usize, usize, usize)>,
    /// The pairs across a cut (whose second grain lies in a later range than the first), range by
    /// range, each range's in pair order; range r's are `ahead_pairs[ahead_start[r]..ahead_start[r + 1]]`.
    pub(crate) ahead_pairs: Vec<u32>,
    pub(crate) ahead_start: Vec<u32>,
    /// Their results, evaluated ahead of the block passes, part p taking the p-th of t equal
    /// shares of the list whatever the ranges (see [`Parallel::pair_pass`]).
    pub(crate) ahead: Vec<CrossCut>,
    /// The parts that have evaluated their share of `ahead` this pass (reset every pass).
    pub(crate) arrived: std::sync::atomic::AtomicUsize,
    /// Per range, the counters of its pass (pairs, walls) and what its fused drift found.
    pub(crate) stats: Vec<std::sync::Mutex<RangeResult>>,
    /// Per range, the spans of the wall list holding its grains (one per wall that has any).
    pub(crate) wall_spans: Vec<Vec<(u32, u32)>>,
    pub(crate) nwp: usize,
    /// Per range, the pairs across a cut into its grains: (grain, index in `ahead`), sorted by
    /// grain, then pair (`ahead` lists them in pair order).
    pub(crate) incoming: Vec<Vec<(u32, u32)>>,
    pub(crate) n: usize,
    pub(crate) np: usize,
}

impl Clone for Parallel {
    fn clone(&self) -> Parallel {
        Parallel {
            threads: self.threads,
            team: self.team.clone(),
            ranges: self.ranges.clone(),
            ahead_pairs: self.ahead_pairs.clone(),
            ahead_start: self.ahead_start.clone(),
            ahead: self.ahead.clone(),
            arrived: Default::default(),
            incoming: self.incoming.clone(),
            stats: self.stats.iter().map(|_| Default::default()).collect(),
            wall_spans: self.wall_spans.clone(),
            nwp: self.nwp,
            n: self.n,
            np: self.np,
        }
    }
}

impl std::fmt::Debug for Parallel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Parallel {{ threads: {} }}", self.threads)
    }
}

impl Parallel {
    /// The threads of a world of `threads` (1 ≤ threads ≤ [`MAX_THREADS`]; more than one needs
    /// the `parallel` feature, natively): the error names the valid range.
    pub(crate) fn new(threads: usize) -> std::result::Result<Parallel, String> {
        if threads == 0 || threads > MAX_THREADS {
            return Err(format!("1 ≤ threads ≤ {MAX_THREADS}"));
        }
        if threads == 1 {
            return Ok(Parallel { threads: 1, ..Default::default() });
        }
        let team = team::Team::new(threads).map_err(|e| e.to_string())?;
        Ok(Parallel { threads, team: Some(std::sync::Arc::new(team)), ..Default::default() })
    }

    #[inline]
    pub(crate) fn active(&self) -> bool {
        self.threads > 1
    }

    pub(crate) fn stale(&self, n: usize, pairs: &PairList, wall_pairs: &PairList) -> bool {
        self.active() && (self.n != n || self.np != pairs.len() || self.nwp != wall_pairs.len())
    }

    /// Cuts the grains into ranges and lists the pairs across the cuts (after each rebuild).
    pub(crate) fn rebuild(&mut self, n: usize, pairs: &PairList, wall_pairs: &PairList) {
        if !self.active() {
            return;
        }
        let np = pairs.len();
        // One range per part of the team (the partition is fixed: no stealing).
        let t = self.threads;
        self.ranges.clear();
        let (mut lo, mut ks) = (0usize, 0usize);
        for r in 0..t {
            // Cut where the pair count reaches (r+1)/t of all, at a change of i.
            // Cut where the pair count reaches (r+1)/t of all, at the nearest multiple of
            // WALL_BLOCK grains (a block of the wall sums lies within one range).
            let (mut hi, mut ke) = if r + 1 == t {
                (n, np)
            } else {
                let target = ((r + 1) * np / t).max(ks);
                let g = if target < np { pairs.first[target] as usize } else { n };
                let hi = ((g + WALL_BLOCK / 2) / WALL_BLOCK * WALL_BLOCK).clamp(lo, n);
                (hi, pairs.first.partition_point(|&i| (i as usize) < hi))
            };
            if hi < lo {
                hi = lo;
            }
            if ke < ks {
                ke = ks;
            }
            self.ranges.push((lo, hi, ks, ke));
            lo = hi;
            ks = ke;
        }
        self.stats.resize_with(t, Default::default);
        self.incoming.resize(t, Vec::new());
        for inc in &mut self.incoming {
            inc.clear();
        }
        self.ahead_pairs.clear();
        crate::sim::clear_for(&mut self.ahead_start, t + 1);
        self.ahead_start.push(0);
        for &(_, hi, ks, ke) in &self.ranges {
            for k in ks..ke {
                if pairs.second[k] as usize >= hi {
                    crate::sim::push_slack(&mut self.ahead_pairs, k as u32);
                }
            }
            self.ahead_start.push(self.ahead_pairs.len() as u32);
        }
        for (c, &k) in self.ahead_pairs.iter().enumerate() {
            let q = pairs.second[k as usize] as usize;
            let dest = self.ranges.iter().position(|&(lo, hi, _, _)| q >= lo && q < hi).unwrap_or(t - 1);
            crate::sim::push_slack(&mut self.incoming[dest], (q as u32, c as u32));
        }
        // By grain; for one grain, by pair (`ahead` lists the pairs range by range, each range's
        // in pair order, and ranges hold ascending first grains). The keys are distinct, so the
        // unstable sort (which allocates nothing) gives the one order.
        for inc in &mut self.incoming {
            inc.sort_unstable();
        }
        let m = self.ahead_pairs.len();
        crate::sim::clear_for(&mut self.ahead, m);
        self.ahead.resize(m, None);
        // Each range's spans of the wall list (sorted by wall, then grain).
        self.wall_spans.resize(t, Vec::new());
        for spans in &mut self.wall_spans {
            spans.clear();
        }
        let (wa, wb) = (&wall_pairs.first, &wall_pairs.second);
        let mut s0 = 0;
        while s0 < wa.len() {
            let mut e0 = s0;
            while e0 < wa.len() && wa[e0] == wa[s0] {
                e0 += 1;
            }
            let block = &wb[s0..e0];
            for (r, &(lo, hi, _, _)) in self.ranges.iter().enumerate() {
                let s = s0 + block.partition_point(|&i| (i as usize) < lo);
                let e = s0 + block.partition_point(|&i| (i as usize) < hi);
                if e > s {
                    self.wall_spans[r].push((s as u32, e as u32));
                }
            }
            s0 = e0;
        }
        self.n = n;
        self.np = np;
        self.nwp = wall_pairs.len();
    }

    /// The force pass of `job` on the team: each part runs its range (see the type's doc).
    /// `hist` and `records` (forces, normal forces; empty unless `record`) are the pair list's;
    /// `force`, `torque` the grains'. `zeroed`: they are zero already (the last pass fused).
    pub(crate) fn pair_pass(
        &mut self,
        job: &PassJob,
        hist: &mut [Vec3],
        records: (&mut [Vec3], &mut [Real]),
        force: &mut [Vec3A],
        torque: &mut [Vec3A],
        record: bool,
        zeroed: bool,
    ) -> RangeResult {
        {
            use std::sync::Mutex;
            use std::sync::atomic::Ordering;
            let team = self.team.clone().expect("a team for more than one thread");
            let (kin, law) = (job.grains, job.constants);
            let (a, b) = job.pairs;
            let ranges = &self.ranges;
            debug_assert_eq!(ranges.len(), team.parts());
            // Each part's slices: its grains' force and torque, its pairs' records (the histories
            // come after the pairs across the cuts, see below).
            // On the stack (no allocation in the step): one slot per part, at most MAX_THREADS.
            let outs: [Mutex<Option<RangeOut>>; MAX_THREADS] = std::array::from_fn(|_| Mutex::new(None));
            let (mut f_rest, mut t_rest) = (force, torque);
            // The histories, and the results of the pairs across the cuts, as raw views: a pair
            // across a cut may be evaluated by another part than its range's, before any part
            // takes its range's slice of them.
            let hist = GrainField::new(hist);
            let ahead = GrainField::new(&mut self.ahead[..]);
            let (mut rf_rest, mut rn_rest): (&mut [Vec3], &mut [Real]) = if record { records } else { (&mut [], &mut []) };
            for (slot, &(lo, hi, ks, ke)) in outs.iter().zip(ranges.iter()) {
                let (f, fr) = std::mem::take(&mut f_rest).split_at_mut(hi - lo);
                let (t, tr) = std::mem::take(&mut t_rest).split_at_mut(hi - lo);
                f_rest = fr;
                t_rest = tr;
                let (rf, rn) = if record {
                    let (rf, rfr) = std::mem::take(&mut rf_rest).split_at_mut(ke - ks);
                    let (rn, rnr) = std::mem::take(&mut rn_rest).split_at_mut(ke - ks);
                    rf_rest = rfr;
                    rn_rest = rnr;
                    (rf, rn)
                } else {
                    (&mut [][..], &mut [][..])
                };
                *slot.lock().unwrap_or_else(|e| e.into_inner()) =
                    Some(RangeOut { force: f, torque: t, hist: &mut [], rec_force: rf, rec_normal: rn });
            }
            let (arrived, stats) = (&self.arrived, &self.stats);
            arrived.store(0, Ordering::Relaxed);
            let (ahead_pairs, ahead_start, incoming, wall_spans) = (&self.ahead_pairs, &self.ahead_start, &self.incoming, &self.wall_spans);
            let (parts, m) = (team.parts(), ahead_pairs.len());
            let tangential = law.tangential;
            // One job. Part r evaluates the r-th share of the pairs across the cuts (whichever
            // ranges they belong to) and waits for every part to have done the same. Then it
            // starts its range's grains with the contributions of the earlier ranges' pairs and
            // runs the serial block pass.
            team.run(&|r| {
                let mut out = outs[r].lock().unwrap_or_else(|e| e.into_inner()).take().expect("one part per range");
                let (lo, _, ks, ke) = ranges[r];
                let share = r * m / parts..(r + 1) * m / parts;
                for (c, &k) in share.clone().zip(&ahead_pairs[share]) {
                    let k = k as usize;
                    // SAFETY: the shares are disjoint, so pair k's history and result are this
                    // part's alone here; no range's slice of the histories exists before every
                    // part has passed the wait below, and `ahead` is read only after it.
                    let (h, o) = unsafe { (&mut hist.range_mut(k, k + 1)[0], &mut ahead.range_mut(c, c + 1)[0]) };
                    *o = eval_pair(kin, law, &kin.grain(a[k] as usize), b[k] as usize, h);
                }
                arrived.fetch_add(1, Ordering::AcqRel);
                team::wait_until(team.yields(), || arrived.load(Ordering::Acquire) == parts);
                // SAFETY: every part has passed the wait: no one writes `ahead` or the histories
                // of other ranges' pairs any more, and range r's pairs [ks, ke) are its own.
                let (all, h) = unsafe { (std::slice::from_raw_parts(ahead.as_ptr(), m), hist.range_mut(ks, ke)) };
                out.hist = h;
                if !zeroed {
                    out.force.iter_mut().for_each(|f| *f = Vec3A::ZERO);
                    out.torque.iter_mut().for_each(|t| *t = Vec3A::ZERO);
                }
                for &(q, c) in &incoming[r] {
                    if let Some(o) = all[c as usize] {
                        out.force[q as usize - lo] -= o.force;
                        if tangential {
                            out.torque[q as usize - lo] -= o.tj;
                        }
                    }
                }
                let own = ahead_start[r] as usize..ahead_start[r + 1] as usize;
                let mine = &all[own.clone()];
                let reborrow = RangeOut {
                    force: &mut *out.force,
                    torque: &mut *out.torque,
                    hist: &mut *out.hist,
                    rec_force: &mut *out.rec_force,
                    rec_normal: &mut *out.rec_normal,
                };
                let first_outside = ahead_pairs[own].first().map_or(ke, |&k| k as usize);
                // SAFETY: range r's wall spans and its grains' blocks are its own (ranges are cut
                // at multiples of WALL_BLOCK; spans hold only the range's grains). With `fuse`:
                // every pair across a cut has been evaluated (waited for above), later ranges
                // read none of its grains, and `kin` was made with `GrainField::new`.
                let range = RangeJob { range: ranges[r], out: reborrow, cross_cut: mine, first_outside, wall_spans: &wall_spans[r] };
                // Only part 0 times its stages (the step's timers report part 0's share).
                let own_job = PassJob { timing: job.timing && r == 0, ..*job };
                let result = unsafe { range_pass(&own_job, range) };
                *stats[r].lock().unwrap_or_else(|e| e.into_inner()) = result;
            });
            // In range order; the times are part 0's.
            let mut total = *stats[0].lock().unwrap_or_else(|e| e.into_inner());
            for st in &stats[1..] {
                total = total.then(*st.lock().unwrap_or_else(|e| e.into_inner()));
            }
            total
        }
    }

    /// Runs `f` on the grains' slices, in chunks on the team when active and the grains are
    /// [`PARALLEL_INTEGRATION_MIN`] or more, and combines the chunks' results with `combine`
    /// (which must not depend on the order: max, and).
    pub(crate) fn map_grains<M: Chunks + Send, R: Chunks + Send, T: Send + Sync + Copy>(
        &self,
        n: usize,
        m: M,
        r: R,
        f: &(dyn Fn(M, R) -> T + Sync),
        init: T,
        combine: &(dyn Fn(T, T) -> T + Sync),
    ) -> T {
        if self.active() && n >= PARALLEL_INTEGRATION_MIN {
            use std::sync::Mutex;
            let team = self.team.as_ref().expect("team");
            let parts = team.parts();
            // On the stack (no allocation in the step): one slot per part, at most MAX_THREADS.
            let chunks: [Mutex<Option<(M, R)>>; MAX_THREADS] = std::array::from_fn(|_| Mutex::new(None));
            let (mut m, mut r) = (m, r);
            let mut left = n;
            // The pair pass's ranges when they cover these grains (each thread then integrates the
            // grains whose forces it summed, still in its cache), else equal chunks.
            let aligned = self.n == n && self.ranges.len() == parts;
            for (c, slot) in chunks.iter().enumerate().take(parts) {
                let len = if c + 1 == parts {
                    left
                } else if aligned {
                    self.ranges[c].1 - self.ranges[c].0
                } else {
                    n / parts
                };
                let (mh, mt) = m.split(len);
                let (rh, rt) = r.split(len);
                *slot.lock().unwrap_or_else(|e| e.into_inner()) = Some((mh, rh));
                m = mt;
                r = rt;
                left -= len;
            }
            let results: [Mutex<Option<T>>; MAX_THREADS] = std::array::from_fn(|_| Mutex::new(None));
            team.run(&|c| {
                let (m, r) = chunks[c].lock().unwrap_or_else(|e| e.into_inner()).take().expect("one part per chunk");
                *results[c].lock().unwrap_or_else(|e| e.into_inner()) = Some(f(m, r));
            });
            // In part order (the reductions used, max and and, do not depend on it anyway).
            return results
                .into_iter()
                .take(parts)
                .fold(init, |acc, r| combine(acc, r.into_inner().unwrap_or_else(|e| e.into_inner()).expect("every part ran")));
        }
        combine(init, f(m, r))
    }

    pub(crate) fn heap_bytes(&self) -> usize {
        self.ahead_pairs.capacity() * 4
            + self.ahead_start.capacity() * 4
            + self.ahead.capacity() * std::mem::size_of::<CrossCut>()
            + self.incoming.iter().map(|v| v.capacity() * 8).sum::<usize>()
            + self.wall_spans.iter().map(|v| v.capacity() * 8).sum::<usize>()
    }
}

/// Slices that can be cut into chunks at the same positions.
pub(crate) trait Chunks: Sized {
    /// Splits at `mid`.
    fn split(self, mid: usize) -> (Self, Self);
}

impl<T> Chunks for &mut [T] {
    fn split(self, mid: usize) -> (Self, Self) {
        self.split_at_mut(mid)
    }
}

impl<T> Chunks for &[T] {
    fn split(self, mid: usize) -> (Self, Self) {
        self.split_at(mid)
    }
}

macro_rules! tuple_chunks {
    ($($t:ident $i:tt),+) => {
        impl<$($t: Chunks),+> Chunks for ($($t,)+) {
            fn split(self, mid: usize) -> (Self, Self) {
                let parts = ($(self.$i.split(mid),)+);
                (($(parts.$i.0,)+), ($(parts.$i.1,)+))
            }
        }
    };
}

tuple_chunks!(A 0, B 1);

tuple_chunks!(A 0, B 1, C 2);

tuple_chunks!(A 0, B 1, C 2, D 3);

tuple_chunks!(A 0, B 1, C 2, D 3, E 4, F 5);
