//! The grain–wall pass: which grains touch each wall, the contact law four contacts at a time,
//! and each wall's force sums by blocks of grains (so that its totals are the same bits on any
//! thread count).

use super::pair_pass::CHUNK;
use super::{PassConstants, PassGrains, Touching, WorstOverlap};
use crate::math::{Real, Vec3, Vec3A};
use crate::sim::contact::{Contact, ContactForce, LawParams, NoObserver, Observer, contact_force_observed, contact_law};
use crate::sim::lanes::{F4, LaneVec, Wide};
use crate::sim::material::PairParams;
use crate::sim::simd::SimdKernel;
use crate::sim::simd::wide;
use crate::sim::walls::Wall;
use std::mem::MaybeUninit;

/// Evaluates the contact of grain i with `wall`, advancing its history; `None` (and the history
/// dropped) when they do not touch. Returns the force on the grain, the torque arm R − δ and δ/R.
#[inline(always)]
pub(crate) fn eval_wall<O: Observer>(
    wall: &Wall,
    i: usize,
    p: &PassGrains,
    pp: &PairParams,
    law: &PassConstants,
    hist: &mut Vec3,
    obs: &mut O,
) -> Option<(ContactForce, Real, Real)> {
    let Some(t) = wall_touch(wall, i, p, None) else {
        *hist = Vec3::ZERO;
        return None;
    };
    let contact = Contact { n: wall.normal, delta: t.delta, r_star: t.r, m_star: t.m, u: t.u };
    let c = contact_force_observed(pp, law.model, &contact, law.dt, hist, law.tangent_for(pp), obs);
    Some((c, t.dist, t.delta / t.r))
}

/// What the contact law reads of grain i touching a wall.
#[derive(Clone, Copy, Default)]
pub(crate) struct WallTouch {
    /// Distance from the centre to the wall's plane, the torque arm (m).
    pub(crate) dist: Real,
    /// Overlap δ = R − dist (m).
    pub(crate) delta: Real,
    /// Radius R, the effective radius against a plane (m).
    pub(crate) r: Real,
    /// Mass, the effective mass against a wall (kg).
    pub(crate) m: Real,
    /// Contact velocity of the grain relative to the wall (m/s).
    pub(crate) u: Vec3,
}

/// Grain i against `wall`: `None` when they do not touch. `uniform`: every grain's radius and
/// mass, if they share them (see [`Skips::uniform_grains`]), which saves loading them and a
/// division per contact: the same values.
#[inline(always)]
pub(crate) fn wall_touch(wall: &Wall, i: usize, p: &PassGrains, uniform: Option<(Real, Real)>) -> Option<WallTouch> {
    let ri = uniform.map_or_else(|| p.radius[i], |u| u.0);
    let dist = wall.distance(p.x[i]);
    let delta = ri - dist;
    if delta <= 0.0 {
        return None;
    }
    let u = p.v[i] - wall.velocity - dist * p.omega[i].cross(wall.normal);
    let m = uniform.map_or_else(|| 1.0 / p.inv_mass[i], |u| u.1);
    Some(WallTouch { dist, delta, r: ri, m, u })
}

/// Grains per block of the wall sums (see [`WallSum`]); the threads' ranges are cut at multiples
/// of it.
pub(crate) const WALL_BLOCK: usize = 128;

/// The sums of one wall's contacts with one block of [`WALL_BLOCK`] grains, in list order. A
/// wall's totals are the sum of its blocks' in block order, the same grouping whatever the
/// thread count (each block lies within one thread's range), so the totals are the same bits.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct WallSum {
    pub(crate) force: Vec3,
    pub(crate) normal: Real,
    pub(crate) tangential: Real,
}

/// Counters of a wall pass.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct WallStats {
    pub(crate) contacts: usize,
    pub(crate) sliding: usize,
    pub(crate) worst: WorstOverlap,
}

impl WallStats {
    /// Combines two passes as one pass over both lists in list order would have counted.
    pub(crate) fn merge(self, o: WallStats) -> WallStats {
        let (a, b) = (&self.worst, &o.worst);
        let worst = if b.ratio > a.ratio || (b.ratio == a.ratio && b.ratio > 0.0 && b.index < a.index) { o.worst } else { self.worst };
        WallStats { contacts: self.contacts + o.contacts, sliding: self.sliding + o.sliding, worst }
    }
}

/// Where a wall pass writes by list index k and by (wall, block): shared by the threads, each of
/// which writes only its own indices (see [`wall_pass`]).
#[derive(Clone, Copy)]
pub(crate) struct WallOut {
    pub(crate) hist: *mut Vec3,
    pub(crate) rec_force: *mut Vec3,
    pub(crate) rec_normal: *mut Real,
    pub(crate) record: bool,
    pub(crate) sums: *mut WallSum,
    pub(crate) blocks: usize,
}

// SAFETY: the pointers are only written through by `wall_pass`, whose callers give each thread
// disjoint list indices and blocks; the slices they point into outlive the pass.
unsafe impl Send for WallOut {}

unsafe impl Sync for WallOut {}

/// What a wall pass reads and where it writes, shared by the threads: the walls, the pair types
/// by (wall, material), the grain–wall list (wall, grain), sorted by wall then grain.
#[derive(Clone, Copy)]
pub(crate) struct WallJob<'a> {
    pub(crate) walls: &'a [Wall],
    pub(crate) params: &'a [PairParams],
    pub(crate) list: (&'a [u32], &'a [u32]),
    pub(crate) out: WallOut,
}

wide!(wall_pass_avx512vl, "avx2,avx512f,avx512vl,avx512dq", wall_pass_lanes(
    kin: &PassGrains, law: &PassConstants, job: WallJob, spans: &[(u32, u32)], lo: usize, force: &mut [Vec3A], torque: &mut [Vec3A]
) -> WallStats);
wide!(wall_pass_avx2, "avx2", wall_pass_lanes(
    kin: &PassGrains, law: &PassConstants, job: WallJob, spans: &[(u32, u32)], lo: usize, force: &mut [Vec3A], torque: &mut [Vec3A]
) -> WallStats);

/// The wall contacts of grains [lo, hi): the list entries in `spans` (ranges of the list, each
/// holding only grains of [lo, hi)). Adds each contact's force and torque to the grain (`force`,
/// `torque` start at grain lo), after the grain's pair forces, in list order, as the serial pass
/// does, and to the sums of its (wall, block).
///
/// Runs [`wall_pass_lanes`] compiled for the processor's widest registers (see [`SimdKernel`]).
///
/// # Safety
/// The list indices in `spans` and the blocks of the grains [lo, hi) are written by this call
/// alone while it runs, and `job.out` points into live slices of the list's and the sums' lengths.
pub(crate) unsafe fn wall_pass(
    kin: &PassGrains,
    law: &PassConstants,
    job: WallJob,
    spans: &[(u32, u32)],
    lo: usize,
    force: &mut [Vec3A],
    torque: &mut [Vec3A],
) -> WallStats {
    // SAFETY: `for_cpu` found the features the wide compilations need; the rest is the caller's.
    unsafe {
        match law.kernel {
            #[cfg(target_arch = "x86_64")]
            SimdKernel::Avx512vl { .. } => wall_pass_avx512vl(kin, law, job, spans, lo, force, torque),
            #[cfg(target_arch = "x86_64")]
            SimdKernel::Avx2 { .. } => wall_pass_avx2(kin, law, job, spans, lo, force, torque),
            SimdKernel::Baseline => wall_pass_lanes::<F4>(kin, law, job, spans, lo, force, torque),
        }
    }
}

/// [`wall_pass`] over the lanes `L`, round by round of [`CHUNK`] list entries: find the touching
/// contacts (dropping the history of the others) and write what the law reads of them into
/// columns, one per quantity; then evaluate them four at a time with [`contact_law`], loading
/// each quantity of four contacts at once, and add each group's contacts to their grains and
/// walls in list order, as one contact at a time would.
///
/// A wall's sum over one block of grains is held in registers while the run goes through the
/// block, and stored when it leaves it: the same additions in the same order.
///
/// # Safety
/// As for [`wall_pass`].
#[inline(always)]
pub(crate) unsafe fn wall_pass_lanes<L: Wide>(
    kin: &PassGrains,
    law: &PassConstants,
    job: WallJob,
    spans: &[(u32, u32)],
    lo: usize,
    force: &mut [Vec3A],
    torque: &mut [Vec3A],
) -> WallStats {
    let WallJob { walls, params: wall_params, list: wp, out } = job;
    let mut st = WallStats::default();
    let n_materials = law.n_materials;
    let params = |w: usize, i: usize| &wall_params[w * n_materials + kin.material[i] as usize];
    // The round's touching contacts by column (the distance to the wall, the overlap, R, the
    // mass, the contact velocity), padded to whole groups of four, and their list indices.
    // (Each entry written before it is read, in the round: no fill per call.)
    let mut col = [[MaybeUninit::<Real>::uninit(); CHUNK + 4]; 7];
    let mut at = [MaybeUninit::<usize>::uninit(); CHUNK + 4];
    let uniform_grains = law.uniform.map(|(r, im)| (r, 1.0 / im));
    // Each span cut into runs of one wall (the list is sorted by wall).
    let runs = spans.iter().flat_map(|&(s, e)| {
        let mut s = s as usize;
        std::iter::from_fn(move || {
            (s < e as usize).then(|| {
                let w = wp.0[s];
                let run = (s, s + wp.0[s..e as usize].partition_point(|&x| x <= w));
                s = run.1;
                run
            })
        })
    });
    for (s, e) in runs {
        let w = wp.0[s] as usize;
        let wall = &walls[w];
        let n = L::vec_from([wall.normal; 4]);
        let uniform = (n_materials == 1).then(|| (LawParams::<L>::splat(&wall_params[w]), L::mask(law.tangent_for(&wall_params[w]))));
        // The (block, sum) the run is in, held here until it moves to the next block.
        let mut held: Option<(usize, WallSum)> = None;
        let mut k0 = s;
        while k0 < e {
            let k1 = (k0 + CHUNK).min(e);
            let mut m = 0;
            for k in k0..k1 {
                if let Some(t) = wall_touch(wall, wp.1[k] as usize, kin, uniform_grains) {
                    for (c, v) in col.iter_mut().zip([t.dist, t.delta, t.r, t.m, t.u.x, t.u.y, t.u.z]) {
                        c[m].write(v);
                    }
                    at[m].write(k);
                    m += 1;
                } else {
                    // SAFETY: k is this call's alone (the caller's contract), and below the list length.
                    unsafe {
                        *out.hist.add(k) = Vec3::ZERO;
                        if out.record {
                            *out.rec_force.add(k) = Vec3::ZERO;
                            *out.rec_normal.add(k) = 0.0;
                        }
                    }
                }
            }
            if m == 0 {
                k0 = k1;
                continue;
            }
            // The last group repeats its last contact (its result is not kept).
            for l in m..m.next_multiple_of(4) {
                for c in col.iter_mut() {
                    c[l] = c[m - 1];
                }
                at[l] = at[m - 1];
            }
            // SAFETY: entries 0..m were written in the touch loop, the rest of the last group
            // just above.
            let n4 = m.next_multiple_of(4);
            let part = |c: usize| unsafe { col[c][..n4].assume_init_ref() };
            let (cd, cx, cr, cm, cu) = (part(0), part(1), part(2), part(3), [part(4), part(5), part(6)]);
            let at = unsafe { at[..n4].assume_init_ref() };
            for q in 0..m.div_ceil(4) {
                let g = 4 * q;
                let ld = |c: &[Real]| L::from_array([c[g], c[g + 1], c[g + 2], c[g + 3]]);
                let (dist, delta, r, mass) = (ld(cd), ld(cx), ld(cr), ld(cm));
                let (ux, uy, uz) = (ld(cu[0]), ld(cu[1]), ld(cu[2]));
                let (pp, tang) = match &uniform {
                    Some(u) => *u,
                    None => {
                        let p: [&PairParams; 4] = std::array::from_fn(|l| params(w, wp.1[at[g + l]] as usize));
                        (LawParams::<L>::gather(p), L::mask_from(std::array::from_fn(|l| law.tangent_for(p[l]))))
                    }
                };
                // SAFETY: as above.
                let mut h = L::vec_from(std::array::from_fn(|l| unsafe { *out.hist.add(at[g + l]) }));
                let contact = Contact { n, delta, r_star: r, m_star: mass, u: L::vec_of(ux, uy, uz) };
                let f = contact_law(&pp, law.model, &contact, L::splat(law.dt), &mut h, tang, &mut NoObserver);
                // The force and (with friction) the torque −d n × f_t as rows, for one 256-bit add
                // each to the grain's sums.
                let mut rows = [MaybeUninit::<Vec3A>::uninit(); 8];
                let (fr, tr) = (rows.as_mut_ptr() as *mut Vec3A, rows[4..].as_mut_ptr() as *mut Vec3A);
                // SAFETY: `rows` holds eight aligned rows.
                unsafe {
                    L::store_rows(fr, f.force);
                    if law.tangential {
                        L::store_rows(tr, n.cross(f.tangential).scale(dist));
                    }
                }
                let (h, normal, sliding) = (L::vec_to(h), f.normal.to_array(), L::bits(f.sliding));
                let (ratio, ft_len) = ((delta / r).to_array(), f.tangential.dot(f.tangential).sqrt().to_array());
                for l in 0..(m - g).min(4) {
                    let k = at[g + l];
                    let i = wp.1[k] as usize;
                    if ratio[l] > st.worst.ratio {
                        st.worst = WorstOverlap { ratio: ratio[l], index: k, i, j: w, with: Touching::Wall };
                    }
                    // SAFETY: rows l (and 4 + l with friction) were stored above.
                    let fo = unsafe { (*fr.add(l)).get() };
                    // SAFETY: the rows as above; the sums' elements are checked indices.
                    unsafe {
                        L::row_add(&mut force[i - lo], fr.add(l));
                        if law.tangential {
                            L::row_sub(&mut torque[i - lo], tr.add(l));
                        }
                    }
                    let b = i / WALL_BLOCK;
                    let sum = match &mut held {
                        Some((hb, sum)) if *hb == b => sum,
                        _ => {
                            if let Some((hb, sum)) = held {
                                // SAFETY: block hb of grains in [lo, hi) is this call's alone.
                                unsafe { *out.sums.add(w * out.blocks + hb) = sum };
                            }
                            // SAFETY: as above, for block b.
                            &mut held.insert((b, unsafe { *out.sums.add(w * out.blocks + b) })).1
                        }
                    };
                    sum.force -= fo;
                    sum.normal += normal[l];
                    sum.tangential += ft_len[l];
                    st.contacts += 1;
                    st.sliding += (sliding >> l & 1) as usize;
                    // SAFETY: as for the history.
                    unsafe {
                        *out.hist.add(k) = h[l];
                        if out.record {
                            *out.rec_force.add(k) = fo;
                            *out.rec_normal.add(k) = normal[l];
                        }
                    }
                }
            }
            k0 = k1;
        }
        if let Some((hb, sum)) = held {
            // SAFETY: as above.
            unsafe { *out.sums.add(w * out.blocks + hb) = sum };
        }
    }
    st
}

/// Each wall's totals of this step: the sums of its blocks of grains, in block order (the same
/// grouping whatever the thread count, so the same bits).
pub(crate) fn wall_totals(walls: &mut [Wall], sums: &[WallSum], blocks: usize) {
    for (w, wall) in walls.iter_mut().enumerate() {
        let (mut f, mut fnn, mut ft) = (Vec3::ZERO, 0.0, 0.0);
        for b in &sums[w * blocks..(w + 1) * blocks] {
            f += b.force;
            fnn += b.normal;
            ft += b.tangential;
        }
        wall.force = f;
        wall.normal_force_sum = fnn;
        wall.tangential_force_sum = ft;
    }
}
