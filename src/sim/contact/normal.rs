//! The normal part of the contact law (steps 1–2 of [`super`]): the Hertz spring and the normal
//! dashpot, the elastic energy of a Hertz contact, and Hertz's closed-form impact.

use super::LawParams;
use crate::math::{Real, pow};
use crate::sim::lanes::Lane;
use crate::sim::material::{ContactModel, Damping, PairParams};

/// The contact radius a = √(R* δ) (m) and the Hertz force f_el = k_n δ^{3/2} = (4/3) E* a δ (N)
/// (Hertz 1882; Johnson 1985 eq. 4.22), written with a square root only (exact in IEEE 754).
#[inline(always)]
pub fn hertz<S: Lane>(p: &LawParams<S>, r_star: S, delta: S) -> (S, S) {
    let a = (r_star * delta).sqrt();
    (a, p.kn_factor * a * delta)
}

/// The normal and tangential dashpots (γ_n, γ_t) (N·s/m) at contact radius `a` and effective
/// mass `m_star`: with restitution damping γ_n = 2√(5/6)|β|√(S_n m*), S_n = 2E* a (Tsuji, Tanaka
/// & Ishida 1992, the LIGGGHTS coefficient, folded into `gn_factor`), and γ_t = γ_n · `gt_factor`;
/// with constant damping the two constants.
#[inline(always)]
pub fn dashpots<S: Lane>(p: &LawParams<S>, model: &ContactModel, a: S, m_star: S) -> (S, S) {
    match model.damping {
        Damping::Restitution => {
            let g = p.gn_factor * (a * m_star).sqrt();
            (g, g * p.gt_factor)
        }
        Damping::Constant { .. } => (p.gn_factor, p.gt_factor),
    }
}

/// The normal force f_n = f_el − γ_n u_n (N, compressive positive), clamped at zero unless the
/// model allows attraction at the end of a contact.
#[inline(always)]
pub fn normal_force<S: Lane>(model: &ContactModel, f_el: S, gamma_n: S, u_n: S) -> S {
    let f_n = f_el - gamma_n * u_n;
    if model.allow_attraction {
        f_n
    } else {
        let zero = S::splat(0.0);
        S::select(f_n.lt(zero), zero, f_n)
    }
}

/// Elastic energy stored in a Hertz contact, (2/5) k_n δ^{5/2} = (2/5) f_el δ (J).
#[inline]
pub fn hertz_energy(p: &PairParams, r_star: Real, delta: Real) -> Real {
    let a = (r_star * delta).sqrt();
    0.4 * p.kn_factor * a * delta * delta
}

/// Closed-form elastic Hertz impact (Johnson 1985, §11.4): δ_max = (15 m* v²/(16 E* √R*))^{2/5},
/// F_max = (4/3) E* √R* δ_max^{3/2}, t_c = 2.868 (m*²/(R* E*² v))^{1/5}.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HertzImpact {
    /// Peak overlap (m).
    pub max_overlap: Real,
    /// Peak force (N).
    pub max_force: Real,
    /// Contact duration (s).
    pub duration: Real,
    /// Effective modulus E* (Pa), kept for [`HertzImpact::force`].
    pub e_star: Real,
    /// Effective radius R* (m).
    pub r_star: Real,
}

impl HertzImpact {
    /// For effective modulus `e_star` (Pa), radius `r_star` (m), mass `m_star` (kg) and relative
    /// normal speed `v` (m/s).
    pub fn new(e_star: Real, r_star: Real, m_star: Real, v: Real) -> HertzImpact {
        let max_overlap = pow(15.0 * m_star * v * v / (16.0 * e_star * r_star.sqrt()), 0.4);
        HertzImpact {
            max_overlap,
            max_force: HertzImpact::force_of(e_star, r_star, max_overlap),
            duration: 2.868 * pow(m_star * m_star / (r_star * e_star * e_star * v), 0.2),
            e_star,
            r_star,
        }
    }

    /// The elastic force F(δ) = (4/3) E* √R* δ^{3/2} (N) at overlap `delta` (m, ≥ 0).
    pub fn force(&self, delta: Real) -> Real {
        HertzImpact::force_of(self.e_star, self.r_star, delta.max(0.0))
    }

    fn force_of(e_star: Real, r_star: Real, delta: Real) -> Real {
        4.0 / 3.0 * e_star * r_star.sqrt() * delta * delta.sqrt()
    }
}
