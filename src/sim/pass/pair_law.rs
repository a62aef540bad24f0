//! The grain–grain pair law over lanes: geometry (normal, overlap, arms to the contact plane,
//! effective radius and mass), the contact velocity with the spins (ω × r), then the contact law
//! of [`crate::sim::contact`] and the torques −d n × f_t.

use super::{Grain, PairOut, PassConstants, PassGrains};
use crate::math::{Real, Vec3};
use crate::sim::contact::{Contact, LawParams, NoObserver, Observer, contact_arms, contact_law};
use crate::sim::lanes::{Lane, LaneVec};

/// Evaluates grain pair (i, j), advancing its history; `None` (and the history dropped) when the
/// grains do not touch.
#[inline(always)]
pub(crate) fn eval_pair(k: &PassGrains, law: &PassConstants, gi: &Grain, j: usize, hist: &mut Vec3) -> Option<PairOut> {
    eval_pair_observed(k, law, gi, j, hist, &mut NoObserver)
}

/// [`eval_pair`], showing the contact's inner quantities to `obs`.
#[inline(always)]
pub(crate) fn eval_pair_observed<O: Observer>(
    k: &PassGrains,
    law: &PassConstants,
    gi: &Grain,
    j: usize,
    hist: &mut Vec3,
    obs: &mut O,
) -> Option<PairOut> {
    debug_assert!(j < k.x.len());
    // SAFETY: pair lists hold grain ids below the grain count (built from 0..n by the grid, and
    // rebuilt whenever grains are added), and every field slice has that length.
    let (xj, rj) = unsafe { (*k.x.get_unchecked(j), *k.radius.get_unchecked(j)) };
    let rs = gi.r + rj;
    if (gi.x - xj).length_squared() >= rs * rs {
        *hist = Vec3::ZERO;
        return None;
    }
    let (vj, wj, imj, mj) =
        unsafe { (*k.v.get_unchecked(j), *k.omega.get_unchecked(j), *k.inv_mass.get_unchecked(j), *k.material.get_unchecked(j) as usize) };
    let pp = if law.n_materials == 1 { &law.params[0] } else { &law.params[gi.material * law.n_materials + mj] };
    let input = PairInput { d: gi.x - xj, dv: gi.v - vj, wi: gi.omega, wj, ri: gi.r, rj, imi: gi.inv_mass, imj };
    let o = pair_law(law, &input, &LawParams::of(pp), law.tangent_for(pp), hist, obs);
    Some(PairOut { force: o.force, ti: o.ti, tj: o.tj, normal: o.normal, ratio: o.ratio, sliding: o.sliding })
}

/// What the pair law reads of grains i and j, over lanes: x_i − x_j, v_i − v_j, both spins,
/// radii and inverse masses.
pub(crate) struct PairInput<S: Lane> {
    pub(crate) d: S::V,
    pub(crate) dv: S::V,
    pub(crate) wi: S::V,
    pub(crate) wj: S::V,
    pub(crate) ri: S,
    pub(crate) rj: S,
    pub(crate) imi: S,
    pub(crate) imj: S,
}

/// [`PairOut`] over lanes.
#[derive(Clone, Copy, Default)]
pub(crate) struct PairLanes<S: Lane> {
    pub(crate) force: S::V,
    pub(crate) ti: S::V,
    pub(crate) tj: S::V,
    pub(crate) normal: S,
    pub(crate) ratio: S,
    pub(crate) sliding: S::Mask,
}

/// The pair law of touching grains i and j over lanes: geometry, contact velocity, contact force
/// and torques, in one fixed order of operations (see [`crate::sim::lanes`]).
#[inline(always)]
pub(crate) fn pair_law<S: Lane, O: Observer<S>>(
    law: &PassConstants,
    g: &PairInput<S>,
    pp: &LawParams<S>,
    tangential: S::Mask,
    hist: &mut S::V,
    obs: &mut O,
) -> PairLanes<S> {
    pair_forces(law, &pair_geometry::<S, false>(g), pp, tangential, hist, obs)
}

/// The geometry and kinematics of a touching pair (the first half of [`pair_law`]).
#[derive(Clone, Copy, Default)]
pub(crate) struct Geometry<S: Lane> {
    /// Unit normal from j to i.
    pub(crate) n: S::V,
    /// Contact velocity of i relative to j.
    pub(crate) u: S::V,
    pub(crate) delta: S,
    pub(crate) di: S,
    pub(crate) dj: S,
    pub(crate) r_star: S,
    pub(crate) m_star: S,
    /// δ / min(R_i, R_j), for the overlap guard.
    pub(crate) ratio: S,
}

/// The first half of [`pair_law`]: normal, overlap, arms, contact velocity, effective radius and mass.
///
/// `EQUAL`: the caller promises r_i = r_j (the same value in every lane, as with
/// [`Skips::uniform_grains`]). Then both arms are d/2: [`contact_arms`] gives
/// d_i = (d + (r² − r²)/d)/2 = (d + 0)/2 = d/2 exactly, and d_j = d − d/2 = d/2 exactly (Sterbenz),
/// for every distance d ≥ 2⁻¹⁰²¹ m (then 1/d is finite and d/2 a normal number). Closer centres
/// overlap by nearly 2r, far beyond the overlap guard, so no step that is kept differs by a bit. The arms being
/// one value, the two torques are one too ([`pair_forces`] computes it once).
#[inline(always)]
pub(crate) fn pair_geometry<S: Lane, const EQUAL: bool>(g: &PairInput<S>) -> Geometry<S> {
    let (ri, rj, d) = (g.ri, g.rj, g.d);
    let rs = ri + rj;
    let dist = d.dot(d).sqrt();
    let inv = S::splat(1.0) / dist;
    let n = d.scale(inv);
    let delta = rs - dist;
    // Distances from the centres to the plane of the contact circle.
    let (di, dj) = if EQUAL {
        let half = S::splat(0.5) * dist;
        (half, half)
    } else {
        contact_arms(dist, inv, ri, rj)
    };
    let u = relative_contact_velocity(g.dv, g.wi, di, g.wj, dj, n);
    let m_star = S::splat(1.0) / (g.imi + g.imj);
    Geometry { n, u, delta, di, dj, r_star: ri * rj / rs, m_star, ratio: delta / ri.min(rj) }
}

/// The second half of [`pair_law`]: the contact law and the torques.
#[inline(always)]
pub(crate) fn pair_forces<S: Lane, O: Observer<S>>(
    law: &PassConstants,
    g: &Geometry<S>,
    pp: &LawParams<S>,
    tangential: S::Mask,
    hist: &mut S::V,
    obs: &mut O,
) -> PairLanes<S> {
    let contact = Contact { n: g.n, delta: g.delta, r_star: g.r_star, m_star: g.m_star, u: g.u };
    let c = contact_law(pp, law.model, &contact, S::splat(law.dt), hist, tangential, obs);
    let (ti, tj) = if law.tangential {
        let nxt = g.n.cross(c.tangential);
        (nxt.scale(g.di), nxt.scale(g.dj))
    } else {
        (S::V::zero(), S::V::zero())
    };
    PairLanes { force: c.force, ti, tj, normal: c.normal, ratio: g.ratio, sliding: c.sliding }
}

/// Velocity of i's surface relative to j's at their contact, u = v_i − v_j − d_i ω_i × n − d_j ω_j × n
/// (n from j to i, d the arms to the contact plane).
#[inline(always)]
pub(crate) fn pair_contact_velocity(vi: Vec3, wi: Vec3, di: Real, vj: Vec3, wj: Vec3, dj: Real, n: Vec3) -> Vec3 {
    relative_contact_velocity(vi - vj, wi, di, wj, dj, n)
}

/// [`pair_contact_velocity`] over lanes, from `dv` = v_i − v_j.
#[inline(always)]
pub(crate) fn relative_contact_velocity<S: Lane>(dv: S::V, wi: S::V, di: S, wj: S::V, dj: S, n: S::V) -> S::V {
    dv - wi.cross(n).scale(di) - wj.cross(n).scale(dj)
}
