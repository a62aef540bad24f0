//! The rolling resistance, a stage of its own after the normal and tangential parts (see
//! [`RollingModel`]): from the contact's normal n, effective radius R*, normal force f_n and the
//! grains' relative spin ω_i − ω_j, the rolling "force" f_r and the torque R* n × f_r on grain i
//! (grain j receives its negative).
//!
//! - Rolling velocity v_r = R* (ω_i − ω_j) × n (Wang, Yu, Zhou & Marshall, Particuology 23:49,
//!   2015, eq. 31; LAMMPS `pair granular`): for a grain rolling on a plane without slip it is the
//!   centre's velocity, and the torque R* n × f_r then opposes the spin.
//! - EPSD (Ai, Chen, Rotter & Ooi, Powder Technology 206:269, 2011, model C, written as LAMMPS's
//!   `rolling sds`): ψ, turned onto the new tangent plane as the tangential history is, then
//!   ψ += v_r Δt; f_r = −k_r ψ − γ_r v_r; where |f_r| > μ_r f_n, f_r is scaled onto the cap and
//!   the spring reset to ψ = −(f_r + γ_r v_r)/k_r. The torque is thus at most μ_r R* f_n; held
//!   static, a contact turns by M/(k_r R*²) under a torque M.
//! - CDT (Zhou et al., Physica A 269:536, 1999): f_r = −μ_r f_n v_r/|v_r|, zero when v_r = 0.
//!
//! Choices the papers leave open, made here: k_r is the contact's tangential stiffness k_t by
//! default (LIGGGHTS `epsd2`), or a constant; the dashpot γ_r is the contact's tangential γ_t by
//! default, or a constant (Ai et al. give a critical-damping fraction of the rolling inertia;
//! LAMMPS takes constant `k_roll` and `gamma_roll`); the cap binds the spring and the dashpot together, as the Coulomb cap
//! does (Ai et al. switch the dashpot off at full mobilisation); f_n is the normal force after
//! its dashpot, counted only while compressive.

use super::tangential::rotate_history;
use crate::sim::lanes::{Lane, LaneVec};
use crate::sim::material::{ContactModel, RollingDamping, RollingModel, RollingStiffness};

/// What the rolling stage reads of one contact (over lanes).
#[derive(Clone, Copy, Default)]
pub struct RollingContact<S: Lane> {
    /// Unit normal from j to i.
    pub n: S::V,
    /// Effective radius R* (m); the grain's radius against a plane.
    pub r_star: S,
    /// Normal force f_n (N, compressive positive).
    pub f_n: S,
    /// ω_i − ω_j (rad/s); ω_i against a wall or body, which do not spin.
    pub spin: S::V,
    /// The contact's tangential stiffness k_t (N/m) and dashpot γ_t (N·s/m).
    pub k_t: S,
    /// See `k_t`.
    pub gamma_t: S,
}

/// The rolling stage's result (over lanes).
#[derive(Clone, Copy, Default)]
pub struct Rolling<S: Lane> {
    /// The torque on grain i (N·m), R* n × f_r; grain j receives its negative.
    pub torque: S::V,
    /// The rolling "force" f_r (N).
    pub force: S::V,
    /// The rolling velocity v_r (m/s).
    pub velocity: S::V,
    /// The rolling stiffness k_r (N/m) (EPSD; zero for CDT).
    pub k_r: S,
    /// The history before this step, after its turn onto the tangent plane, and at the end.
    pub old: S::V,
    /// See `old`.
    pub rotated: S::V,
    /// See `old`.
    pub end: S::V,
    /// Whether the cap μ_r f_n binds (CDT: whenever the grains roll).
    pub full: S::Mask,
}

/// The rolling stage of one contact with rolling friction `mu_r`, advancing its history `hist`
/// (m) by `dt` (s).
#[inline(always)]
pub fn rolling_law<S: Lane>(model: &ContactModel, mu_r: S, c: &RollingContact<S>, dt: S, hist: &mut S::V) -> Rolling<S> {
    let zero = S::splat(0.0);
    let v_r = c.spin.cross(c.n).scale(c.r_star);
    let cap = mu_r * c.f_n.max(zero);
    let old = *hist;
    let (force, k_r, rotated, full) = match model.rolling {
        RollingModel::Cdt => {
            let speed2 = v_r.dot(v_r);
            let rolls = speed2.gt(zero);
            let f = S::V::select(rolls, v_r.scale(-(cap / speed2.sqrt())), S::V::zero());
            *hist = S::V::zero();
            (f, zero, S::V::zero(), rolls)
        }
        RollingModel::Epsd => {
            let k_r = match model.rolling_stiffness {
                RollingStiffness::Tangential => c.k_t,
                RollingStiffness::Constant(k) => S::splat(k),
            };
            let gamma_r = match model.rolling_damping {
                RollingDamping::Tangential => c.gamma_t,
                RollingDamping::Constant(g) => S::splat(g),
            };
            let rotated = rotate_history::<S>(model, old, c.n);
            let trial = rotated + v_r.scale(dt);
            let f = -(trial.scale(k_r)) - v_r.scale(gamma_r);
            let f2 = f.dot(f);
            let full = f2.gt(cap * cap);
            let (mut f, mut h) = (f, trial);
            if S::any(full) {
                f = S::V::select(full & f2.gt(zero), f.scale(cap / f2.sqrt()), f);
                h = S::V::select(full & k_r.gt(zero), (-(f + v_r.scale(gamma_r))).div_by(k_r), h);
            }
            *hist = h;
            (f, k_r, rotated, full)
        }
    };
    Rolling { torque: c.n.cross(force).scale(c.r_star), force, velocity: v_r, k_r, old, rotated, end: *hist, full }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{Real, Vec3};

    fn contact(spin: Vec3) -> RollingContact<Real> {
        RollingContact { n: Vec3::Y, r_star: 1e-3, f_n: 0.02, spin, k_t: 500.0, gamma_t: 0.0 }
    }

    /// A spin about z with n = y rolls along x: the spring turns by ω Δt per step and holds
    /// k_r R*² θ of torque against it until the torque reaches μ_r R* f_n, where it stays.
    #[test]
    fn the_spring_winds_up_to_the_cap_and_holds_it() {
        let model = ContactModel::DEFAULT;
        let (mu_r, dt) = (0.1, 1e-5);
        let c = contact(Vec3::new(0.0, 0.0, -2.0));
        let mut h = Vec3::ZERO;
        let r = rolling_law(&model, mu_r, &c, dt, &mut h);
        // v_r = R* ω × n = 1e-3 (−2 z) × y = +2e-3 x; torque R* n × (−k ψ) along +z, against ω.
        let theta = 2.0 * dt;
        let expect = 500.0 * 1e-3 * 1e-3 * theta;
        assert!((r.torque.z - expect).abs() < 1e-12 * expect && r.torque.x == 0.0 && r.torque.y == 0.0, "{:?}", r.torque);
        assert!(!r.full);
        for _ in 0..10_000 {
            rolling_law(&model, mu_r, &c, dt, &mut h);
        }
        let r = rolling_law(&model, mu_r, &c, dt, &mut h);
        let cap = mu_r * 1e-3 * 0.02;
        assert!(r.full && ((r.torque.length() - cap) / cap).abs() < 1e-12, "{} vs {cap}", r.torque.length());
        assert!(((500.0 * h.length() - mu_r * 0.02) / (mu_r * 0.02)).abs() < 1e-12, "the spring holds what the cap allows");
    }

    /// CDT: the full torque whenever the grains roll, along −spin's rolling part; none at rest.
    #[test]
    fn cdt_is_the_cap_along_the_rolling_direction() {
        let model = ContactModel { rolling: RollingModel::Cdt, ..ContactModel::DEFAULT };
        let mut h = Vec3::ZERO;
        let r = rolling_law(&model, 0.2, &contact(Vec3::new(3.0, 0.0, 4.0)), 1e-5, &mut h);
        let cap = 0.2 * 1e-3 * 0.02;
        assert!(((r.torque.length() - cap) / cap).abs() < 1e-12);
        assert!(r.torque.dot(Vec3::new(3.0, 0.0, 4.0)) < 0.0, "opposes the spin");
        // Spin about the normal is twisting, not rolling: no rolling torque.
        let r = rolling_law(&model, 0.2, &contact(Vec3::new(0.0, 5.0, 0.0)), 1e-5, &mut h);
        assert_eq!(r.torque, Vec3::ZERO);
    }
}
