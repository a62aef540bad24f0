//! The contact law, as a stateless function of explicit inputs.
//!
//! Conventions (one contact between body i and body j, j possibly a wall):
//! - `n` is the unit normal pointing from j to i; δ = R_i + R_j − |x_i − x_j| > 0 is the overlap.
//! - `u` is the velocity of i's surface relative to j's at the contact point,
//!   u = v_i − v_j + ω_i × r_i − ω_j × r_j, with r_i = −d_i n and r_j = +d_j n the vectors from the
//!   centres to the contact point. Two equal spheres spinning equally and oppositely about a common
//!   axis therefore touch with u = 0 (Chung & Ooi 2011, test 7).
//! - u_n = u·n (< 0 while approaching), u_t = u − u_n n.
//! - The returned force acts on i; j receives its negative. Compressive normal force is positive.
//!
//! The law, evaluated in this order:
//! 1. Hertz: f_el = k_n δ^{3/2}, k_n = (4/3) E* √R* (Hertz 1882; Johnson 1985 eq. 4.22), written
//!    f_el = (4/3) E* a δ with the contact radius a = √(R*δ).
//! 2. Normal dashpot: f_n = f_el − γ_n u_n (restitution damping: Tsuji, Tanaka & Ishida 1992,
//!    with the LIGGGHTS coefficient γ_n = 2√(5/6)|β|√(S_n m*)); clamped at 0 unless attraction is
//!    allowed.
//! 3. Tangential history: δ_t ← δ_t − n(δ_t·n) (optionally rescaled to keep |δ_t|), then
//!    δ_t ← δ_t + u_t Δt (the course's update; LAMMPS `pair granular` for the rescale).
//! 4. Tangential force f_t = −k_t δ_t − γ_t u_t, k_t = 8G*a (Mindlin 1949) or constant.
//! 5. Coulomb cap |f_t| ≤ μ f_n, optional Coulomb–Orowan cap |f_t| ≤ τ_y π a² (Orowan 1943);
//!    when capped, f_t is rescaled and the spring reset δ_t = −(f_t + γ_t u_t)/k_t, so that the
//!    spring holds exactly the force the cap allows (Luding 2008, Granular Matter 10:235, eq. 21).
//!
//! Steps 1–2 are [`normal`], steps 3–5 [`tangential`]; [`contact_law`] runs them in this order.
//! The rolling resistance ([`rolling`]) is a stage of its own, run after the force passes where
//! some μ_r > 0.

pub mod normal;
pub mod rolling;
pub mod tangential;

pub use normal::{HertzImpact, hertz_energy};

use super::lanes::{Lane, LaneVec, Wide};
use super::material::{ContactModel, PairParams};
use crate::math::{Real, Vec3};

/// The result of one contact evaluation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactForce {
    /// Total force on body i (N): f_n n + f_t.
    pub force: Vec3,
    /// Tangential part of the force on i (N).
    pub tangential: Vec3,
    /// Signed normal force f_n (N), compressive positive.
    pub normal: Real,
    /// Whether the Coulomb (or Coulomb–Orowan) cap was active.
    pub sliding: bool,
}

/// The inner quantities of one contact evaluation, for an energy audit (see [`Observer`]).
#[derive(Clone, Copy, Default)]
pub struct ContactTrace<S: Lane = Real> {
    /// Elastic normal force f_el = k_n δ^{3/2} (N).
    pub f_el: S,
    /// Normal force after damping and the clamp (N).
    pub f_n: S,
    /// Normal relative velocity u_n (m/s).
    pub u_n: S,
    /// Tangential relative velocity u_t (m/s).
    pub u_t: S::V,
    /// Tangential dashpot γ_t (N·s/m).
    pub gamma_t: S,
    /// Tangential stiffness k_t (N/m).
    pub k_t: S,
    /// The history before this step, after turning it onto the tangent plane, after adding this
    /// step's slip (the trial), and at the end (after a Coulomb reset).
    pub old: S::V,
    /// See `old`.
    pub rotated: S::V,
    /// See `old`.
    pub trial: S::V,
    /// See `old`.
    pub end: S::V,
    /// The tangential force f_t on body i (N).
    pub f_t: S::V,
    /// Whether the cap was active.
    pub sliding: S::Mask,
}

/// Sees the inside of a contact evaluation. The hot path uses [`NoObserver`], which compiles away.
pub trait Observer<S: Lane = Real> {
    /// Whether `observe` is called (a constant, so the trace is not even built when false).
    const ACTIVE: bool;
    /// Called once per evaluation with the tangential part present (`tangential` = true) or not.
    fn observe(&mut self, trace: &ContactTrace<S>, tangential: bool);
}

/// The observer of the hot path: sees nothing.
pub struct NoObserver;

impl<S: Lane> Observer<S> for NoObserver {
    const ACTIVE: bool = false;
    #[inline(always)]
    fn observe(&mut self, _: &ContactTrace<S>, _: bool) {}
}

/// The constants of one pair type that the law reads, over lanes (from [`PairParams`]).
#[derive(Clone, Copy, Debug, Default)]
pub struct LawParams<S> {
    /// See [`PairParams::kn_factor`].
    pub kn_factor: S,
    /// See [`PairParams::gn_factor`].
    pub gn_factor: S,
    /// See [`PairParams::gt_factor`].
    pub gt_factor: S,
    /// See [`PairParams::g_star`].
    pub g_star: S,
    /// See [`PairParams::friction`].
    pub friction: S,
    /// See [`PairParams::orowan`].
    pub orowan: S,
}

impl LawParams<Real> {
    /// The constants of `p`.
    #[inline(always)]
    pub fn of(p: &PairParams) -> Self {
        LawParams {
            kn_factor: p.kn_factor,
            gn_factor: p.gn_factor,
            gt_factor: p.gt_factor,
            g_star: p.g_star,
            friction: p.friction,
            orowan: p.orowan,
        }
    }
}

impl<S: Wide> LawParams<S> {
    /// Lane l holds the constants of `p[l]`.
    #[inline(always)]
    pub fn gather(p: [&PairParams; 4]) -> Self {
        let f = |g: fn(&PairParams) -> Real| S::from_array([g(p[0]), g(p[1]), g(p[2]), g(p[3])]);
        LawParams {
            kn_factor: f(|p| p.kn_factor),
            gn_factor: f(|p| p.gn_factor),
            gt_factor: f(|p| p.gt_factor),
            g_star: f(|p| p.g_star),
            friction: f(|p| p.friction),
            orowan: f(|p| p.orowan),
        }
    }
    /// Every lane holds the constants of `p`.
    #[inline(always)]
    pub fn splat(p: &PairParams) -> Self {
        LawParams {
            kn_factor: S::splat(p.kn_factor),
            gn_factor: S::splat(p.gn_factor),
            gt_factor: S::splat(p.gt_factor),
            g_star: S::splat(p.g_star),
            friction: S::splat(p.friction),
            orowan: S::splat(p.orowan),
        }
    }
}

/// The geometry and kinematics of one contact, over lanes (one contact: `S` = `f64`).
#[derive(Clone, Copy, Default)]
pub struct Contact<S: Lane = Real> {
    /// Unit normal from body j to body i.
    pub n: S::V,
    /// Overlap δ > 0 (m).
    pub delta: S,
    /// Effective radius R* (m).
    pub r_star: S,
    /// Effective mass m* (kg).
    pub m_star: S,
    /// Velocity of i's surface relative to j's at the contact point (m/s).
    pub u: S::V,
}

/// [`ContactForce`] over lanes.
#[derive(Clone, Copy, Default)]
pub struct LaneForce<S: Lane> {
    /// Total force on body i (N).
    pub force: S::V,
    /// Tangential part (N).
    pub tangential: S::V,
    /// Signed normal force (N).
    pub normal: S,
    /// Whether the cap was active.
    pub sliding: S::Mask,
}

/// Evaluates the contact law for `contact` and advances the tangential history `hist` (m) by one
/// step `dt` (s). With `tangential` false the tangential part is skipped entirely (all friction
/// zero).
#[inline(always)]
pub fn contact_force(p: &PairParams, model: &ContactModel, contact: &Contact, dt: Real, hist: &mut Vec3, tangential: bool) -> ContactForce {
    contact_force_observed(p, model, contact, dt, hist, tangential, &mut NoObserver)
}

/// [`contact_force`], showing its inner quantities to `obs`.
#[inline(always)]
pub fn contact_force_observed<O: Observer>(
    p: &PairParams,
    model: &ContactModel,
    contact: &Contact,
    dt: Real,
    hist: &mut Vec3,
    tangential: bool,
    obs: &mut O,
) -> ContactForce {
    let c = contact_law(&LawParams::of(p), model, contact, dt, hist, tangential, obs);
    ContactForce { force: c.force, tangential: c.tangential, normal: c.normal, sliding: c.sliding }
}

/// The contact law over lanes: [`contact_force_observed`] for one pair (`S` = `f64`) or four
/// (`S` = [`F4`](super::lanes::F4) or [`A4`](super::lanes::A4)), with the same operations in the
/// same order (see [`super::lanes`]). `tangential` may differ between lanes. The stages: the Hertz
/// spring and the dashpots ([`normal`]), then the history turned onto the tangent plane, the
/// spring, the dashpot and the Coulomb cap ([`tangential`]).
#[inline(always)]
pub fn contact_law<S: Lane, O: Observer<S>>(
    p: &LawParams<S>,
    model: &ContactModel,
    c: &Contact<S>,
    dt: S,
    hist: &mut S::V,
    tangential: S::Mask,
    obs: &mut O,
) -> LaneForce<S> {
    let (n, u) = (c.n, c.u);
    // 1–2. Hertz and the normal dashpot.
    let (a, f_el) = normal::hertz(p, c.r_star, c.delta);
    let u_n = u.dot(n);
    let (gamma_n, gamma_t) = normal::dashpots(p, model, a, c.m_star);
    let f_n = normal::normal_force(model, f_el, gamma_n, u_n);
    if !S::any(tangential) {
        if O::ACTIVE {
            obs.observe(&ContactTrace { f_el, f_n, u_n, ..Default::default() }, false);
        }
        return LaneForce { force: n.scale(f_n), tangential: S::V::zero(), normal: f_n, sliding: S::mask(false) };
    }

    // 3–5. The tangential spring, its dashpot and the Coulomb (and Orowan) cap.
    let u_t = u - n.scale(u_n);
    let old = *hist;
    let rotated = tangential::rotate_history::<S>(model, old, n);
    let k_t = tangential::stiffness(p, model, a);
    let (trial, spring) = tangential::slip(model, rotated, u_t, k_t, dt);
    let f_t = spring - u_t.scale(gamma_t);
    let cap = tangential::cap(p, f_n, a);
    let (f_t, h, sliding) = tangential::coulomb_cap(model, f_t, trial, u_t, gamma_t, k_t, cap);
    if O::ACTIVE {
        obs.observe(&ContactTrace { f_el, f_n, u_n, u_t, gamma_t, k_t, old, rotated, trial, end: h, f_t, sliding }, true);
    }
    let f_nn = n.scale(f_n);
    if S::all(tangential) {
        *hist = h;
        LaneForce { force: f_nn + f_t, tangential: f_t, normal: f_n, sliding }
    } else {
        *hist = S::V::select(tangential, h, old);
        LaneForce {
            force: S::V::select(tangential, f_nn + f_t, f_nn),
            tangential: S::V::select(tangential, f_t, S::V::zero()),
            normal: f_n,
            sliding: sliding & tangential,
        }
    }
}

/// Distances (d_i, d_j) from the centres of two touching spheres of radii `ri`, `rj`, `dist` apart
/// (`inv` = 1/dist), to the plane of their contact circle: the torque arms of the contact.
#[inline(always)]
pub fn contact_arms<S: Lane>(dist: S, inv: S, ri: S, rj: S) -> (S, S) {
    let di = S::splat(0.5) * (dist + (ri * ri - rj * rj) * inv);
    (di, dist - di)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::material::{HistoryRotation, Material};

    fn params(mu: Real) -> (PairParams, ContactModel) {
        let model = ContactModel { tangential_damping: false, ..Default::default() };
        let m = Material { friction: mu, ..Default::default() };
        (PairParams::mix(&m, Some(&m), mu, &model), model)
    }

    #[test]
    fn hertz_force_matches_closed_form() {
        let (p, model) = params(0.0);
        let (r_star, delta) = (5e-4, 1e-5);
        let mut h = Vec3::ZERO;
        let f = contact_force(&p, &model, &Contact { n: Vec3::Y, delta, r_star, m_star: 1e-6, u: Vec3::ZERO }, 1e-6, &mut h, true);
        let expect = 4.0 / 3.0 * p.e_star * r_star.sqrt() * delta.powf(1.5);
        assert!(((f.normal - expect) / expect).abs() < 1e-14, "{} vs {expect}", f.normal);
    }

    #[test]
    fn coulomb_cap_resets_spring_to_the_cone() {
        // Gross slip with γ_t = 0: afterwards |k_t δ_t| = μ f_n to round-off.
        let mu = 0.3;
        let (p, model) = params(mu);
        let (r_star, delta) = (5e-4, 2e-5);
        let mut h = Vec3::ZERO;
        let u = Vec3::new(0.5, 0.0, 0.2); // sliding fast in the tangent plane of n = y
        let mut last = ContactForce::default();
        for _ in 0..200 {
            last = contact_force(&p, &model, &Contact { n: Vec3::Y, delta, r_star, m_star: 1e-6, u: u }, 1e-5, &mut h, true);
        }
        assert!(last.sliding);
        let k_t = 8.0 * p.g_star * (r_star * delta).sqrt();
        let spring = (k_t * h).length();
        assert!(((spring - mu * last.normal) / (mu * last.normal)).abs() < 1e-13);
        assert!(h.dot(Vec3::Y).abs() < 1e-18, "history left the tangent plane");
    }

    #[test]
    fn tangential_spring_stays_in_plane_when_contact_turns() {
        let (p, mut model) = params(10.0);
        let (r_star, delta) = (5e-4, 2e-5);
        for rotation in [HistoryRotation::Project, HistoryRotation::ProjectRescale] {
            model.history_rotation = rotation;
            let mut h = Vec3::new(1e-6, 0.0, 0.0);
            // Turn the normal by 30° in the x–y plane with no further slip.
            let n = Vec3::new(0.5, 3f64.sqrt() / 2.0, 0.0);
            contact_force(&p, &model, &Contact { n: n, delta, r_star, m_star: 1e-6, u: Vec3::ZERO }, 1e-6, &mut h, true);
            assert!(h.dot(n).abs() < 1e-22, "history not in the new tangent plane");
            let kept = h.length() / 1e-6;
            match rotation {
                HistoryRotation::Project => assert!((kept - 3f64.sqrt() / 2.0).abs() < 1e-12),
                HistoryRotation::ProjectRescale => assert!((kept - 1.0).abs() < 1e-12),
            }
        }
    }

    #[test]
    fn orowan_cap_binds_below_coulomb() {
        let mut m = Material { friction: 1.0, ..Default::default() };
        m.shear_strength = Some(10.0); // Pa: tiny, so τ_y π a² ≪ μ f_n
        let model = ContactModel { tangential_damping: false, ..Default::default() };
        let p = PairParams::mix(&m, Some(&m), 1.0, &model);
        let (r_star, delta) = (5e-4, 2e-5);
        let mut h = Vec3::new(1e-3, 0.0, 0.0);
        let f = contact_force(&p, &model, &Contact { n: Vec3::Y, delta, r_star, m_star: 1e-6, u: Vec3::ZERO }, 1e-6, &mut h, true);
        let cap = 10.0 * std::f64::consts::PI * r_star * delta;
        assert!(f.sliding);
        assert!(((f.tangential.length() - cap) / cap).abs() < 1e-12);
    }
}
