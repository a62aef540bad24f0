//! The rolling stage's pass (see [`crate::sim::contact::rolling`]): after the force passes, every
//! touching contact whose pair type has μ_r > 0 gets its rolling torque, in list order (grain
//! pairs, then walls, then bodies). One thread: the stage runs only where some μ_r > 0.
//!
//! Each contact's geometry and normal force are derived again here, by the same functions and in
//! the same order of operations as the force pass (so f_n has the same bits), rather than kept
//! from it: a few operations per contact, against an array written and read every step.

use super::PassGrains;
use super::pair_law::{PairInput, pair_geometry};
use super::wall_pass::wall_touch;
use crate::math::{Real, Vec3};
use crate::sim::body::Body;
use crate::sim::contact::rolling::RollingContact;
use crate::sim::contact::{LawParams, contact_arms, normal, tangential};
use crate::sim::material::{ContactModel, PairParams};
use crate::sim::walls::Wall;

/// The rolling stage's inputs from a contact's normal n, overlap, effective radius and mass,
/// contact velocity u and relative spin.
#[inline]
fn from_geometry(
    model: &ContactModel,
    pp: &PairParams,
    (n, delta, r_star, m_star, u): (Vec3, Real, Real, Real, Vec3),
    spin: Vec3,
) -> RollingContact<Real> {
    let lp = LawParams::of(pp);
    let (a, f_el) = normal::hertz(&lp, r_star, delta);
    let (gamma_n, gamma_t) = normal::dashpots(&lp, model, a, m_star);
    let f_n = normal::normal_force(model, f_el, gamma_n, u.dot(n));
    RollingContact { n, r_star, f_n, spin, k_t: tangential::stiffness(&lp, model, a), gamma_t }
}

/// Grains i and j's rolling inputs, `None` when they do not touch (the force pass's test).
#[inline]
pub(crate) fn pair_rolling(k: &PassGrains, model: &ContactModel, pp: &PairParams, i: usize, j: usize) -> Option<RollingContact<Real>> {
    let (xi, xj, ri, rj) = (k.x[i], k.x[j], k.radius[i], k.radius[j]);
    let rs = ri + rj;
    if (xi - xj).length_squared() >= rs * rs {
        return None;
    }
    let (wi, wj) = (k.omega[i], k.omega[j]);
    let input = PairInput { d: xi - xj, dv: k.v[i] - k.v[j], wi, wj, ri, rj, imi: k.inv_mass[i], imj: k.inv_mass[j] };
    let g = pair_geometry::<Real, false>(&input);
    Some(from_geometry(model, pp, (g.n, g.delta, g.r_star, g.m_star, g.u), wi - wj))
}

/// Grain i's rolling inputs against `wall`, `None` when they do not touch.
#[inline]
pub(crate) fn wall_rolling(k: &PassGrains, model: &ContactModel, pp: &PairParams, wall: &Wall, i: usize) -> Option<RollingContact<Real>> {
    let t = wall_touch(wall, i, k, None)?;
    Some(from_geometry(model, pp, (wall.normal, t.delta, t.r, t.m, t.u), k.omega[i]))
}

/// Grain i's rolling inputs against `body`, `None` when they do not touch.
#[inline]
pub(crate) fn body_rolling(k: &PassGrains, model: &ContactModel, pp: &PairParams, body: &Body, i: usize) -> Option<RollingContact<Real>> {
    let (x, r) = (k.x[i], k.radius[i]);
    let t = body.touch(x, r)?;
    let (arm, _) = contact_arms(t.distance, 1.0 / t.distance, r, body.shape.radius());
    let u = k.v[i] - body.velocity - arm * k.omega[i].cross(t.normal);
    Some(from_geometry(model, pp, (t.normal, t.overlap, t.r_star, 1.0 / k.inv_mass[i], u), k.omega[i]))
}
