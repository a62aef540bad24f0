//! The grain–body pass: each body's contacts with the grains near it, evaluated one contact at a
//! time (a body touches few grains, so the pass is scalar), added to the grains after their pair
//! and wall contacts, and summed on the body in list order: a body's force is exactly minus the
//! sum of its contacts' forces on the grains, in that order.

use super::wall_pass::WallStats;
use super::{PassConstants, PassGrains, Touching, WorstOverlap};
use crate::math::{Real, Vec3, Vec3A};
use crate::sim::body::Body;
use crate::sim::contact::{Contact, ContactForce, NoObserver, Observer, contact_arms, contact_force_observed};
use crate::sim::material::PairParams;
use crate::sim::neighbour::PairList;

/// One grain–body contact: where it is and how it moves.
#[derive(Clone, Copy, Debug)]
pub(crate) struct BodyContact {
    /// Unit normal from the body to the grain.
    pub(crate) normal: Vec3,
    /// The grain centre's distance to the plane of the contact, its torque arm (m).
    pub(crate) arm: Real,
    /// δ / r of the grain.
    pub(crate) ratio: Real,
    /// The contact point (m).
    pub(crate) point: Vec3,
}

/// Evaluates grain i's contact with `body`, advancing its history; `None` (and the history
/// dropped) when they do not touch. The contact velocity is the grain's surface against the
/// body's: u = v_i − v_body − d_i ω_i × n.
#[inline]
pub(crate) fn eval_body<O: Observer>(
    body: &Body,
    i: usize,
    grains: &PassGrains,
    pp: &PairParams,
    law: &PassConstants,
    hist: &mut Vec3,
    obs: &mut O,
) -> Option<(ContactForce, BodyContact)> {
    let (x, r) = (grains.x[i], grains.radius[i]);
    let Some(t) = body.touch(x, r) else {
        *hist = Vec3::ZERO;
        return None;
    };
    let n = t.normal;
    let (arm, _) = contact_arms(t.distance, 1.0 / t.distance, r, body.shape.radius());
    let u = grains.v[i] - body.velocity - arm * grains.omega[i].cross(n);
    let contact = Contact { n, delta: t.overlap, r_star: t.r_star, m_star: 1.0 / grains.inv_mass[i], u };
    let c = contact_force_observed(pp, law.model, &contact, law.dt, hist, law.tangent_for(pp), obs);
    Some((c, BodyContact { normal: n, arm, ratio: t.overlap / r, point: x - arm * n }))
}

/// Evaluates every grain–body contact of `list` ((body, grain), sorted by body then grain),
/// adds each contact's force and torque −d n × f_t to its grain, and sums each body's force,
/// torque and force magnitudes in list order. `params` holds the pair types by (body, material).
/// With `record`, each contact's force on the grain and normal force go to the list's records.
#[allow(clippy::too_many_arguments)]
pub(crate) fn body_pass(
    grains: &PassGrains,
    law: &PassConstants,
    bodies: &mut [Body],
    params: &[PairParams],
    list: &mut PairList,
    force: &mut [Vec3A],
    torque: &mut [Vec3A],
    record: bool,
) -> WallStats {
    let mut st = WallStats::default();
    for b in bodies.iter_mut() {
        (b.force, b.torque, b.normal_force_sum, b.tangential_force_sum) = (Vec3::ZERO, Vec3::ZERO, 0.0, 0.0);
    }
    let record = record && list.force.len() == list.first.len();
    for k in 0..list.first.len() {
        let (bi, i) = (list.first[k] as usize, list.second[k] as usize);
        let body = &bodies[bi];
        let pp = &params[bi * law.n_materials + grains.material[i] as usize];
        let Some((c, at)) = eval_body(body, i, grains, pp, law, &mut list.hist[k], &mut NoObserver) else {
            if record {
                (list.force[k], list.normal[k]) = (Vec3::ZERO, 0.0);
            }
            continue;
        };
        force[i] += c.force;
        if law.tangential {
            torque[i] -= at.arm * at.normal.cross(c.tangential);
        }
        let lever = at.point - body.position;
        let body = &mut bodies[bi];
        body.force -= c.force;
        body.torque -= lever.cross(c.force);
        body.normal_force_sum += c.normal;
        body.tangential_force_sum += c.tangential.length();
        st.contacts += 1;
        st.sliding += c.sliding as usize;
        if at.ratio > st.worst.ratio {
            st.worst = WorstOverlap { ratio: at.ratio, index: k, i, j: bi, with: Touching::Body };
        }
        if record {
            (list.force[k], list.normal[k]) = (c.force, c.normal);
        }
    }
    st
}
