//! Materials and the contact parameters of each pair type, mixed once at set-up.
//!
//! Mixing rules (Johnson, *Contact Mechanics*, 1985, §4.2 and §7.2; the same as LIGGGHTS `model
//! hertz` and LAMMPS `hertz/material` + `mindlin`):
//! - effective modulus 1/E* = (1−ν_i²)/E_i + (1−ν_j²)/E_j;
//! - effective shear modulus 1/G* = 2(2−ν_i)(1+ν_i)/E_i + 2(2−ν_j)(1+ν_j)/E_j;
//! - a rigid wall contributes nothing to either sum;
//! - grain–grain friction μ = min(μ_i, μ_j) (the weaker surface slips first); grain–wall friction is
//!   the wall's own μ_w;
//! - restitution e = min(e_i, e_j) (the more dissipative body dominates); a rigid wall takes the
//!   grain's e.

use crate::error::{Result, check, check_positive};
use crate::math::{Real, ln};

/// A grain (or wall) material. All fields SI.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// Young's modulus E (Pa). Default: `1e7` Pa (soft grains of the silo scene).
    pub youngs_modulus: Real,
    /// Poisson's ratio ν (dimensionless, −1 < ν < 0.5). Default: `0.3`.
    pub poisson_ratio: Real,
    /// Density ρ (kg/m³). Default: `2500` kg/m³ (glass).
    pub density: Real,
    /// Normal coefficient of restitution e (0 < e ≤ 1). Default: `0.5`.
    pub restitution: Real,
    /// Coulomb friction coefficient μ of grain–grain contacts (μ ≥ 0). Default: `0.5`.
    pub friction: Real,
    /// Coulomb–Orowan shear strength τ_y (Pa): caps |f_t| ≤ τ_y π a². `None` (default) turns it off.
    pub shear_strength: Option<Real>,
    /// Rolling friction coefficient μ_r of grain–grain contacts (dimensionless, μ_r ≥ 0): the
    /// rolling torque is capped at μ_r R* f_n (see [`RollingModel`]). Default: `0` (no rolling
    /// resistance; the rolling stage does not run).
    pub rolling_friction: Real,
}

impl Default for Material {
    fn default() -> Self {
        Material {
            youngs_modulus: 1e7,
            poisson_ratio: 0.3,
            density: 2500.0,
            restitution: 0.5,
            friction: 0.5,
            shear_strength: None,
            rolling_friction: 0.0,
        }
    }
}

impl Material {
    /// Checks every field against its valid range; `prefix` names the material in messages.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        check_positive(&format!("{prefix}youngs_modulus"), self.youngs_modulus, "Pa")?;
        check(
            &format!("{prefix}poisson_ratio"),
            self.poisson_ratio,
            self.poisson_ratio > -1.0 && self.poisson_ratio < 0.5,
            "-1 < ν < 0.5",
        )?;
        check_positive(&format!("{prefix}density"), self.density, "kg/m³")?;
        check(&format!("{prefix}restitution"), self.restitution, self.restitution > 0.0 && self.restitution <= 1.0, "0 < e ≤ 1")?;
        check(&format!("{prefix}friction"), self.friction, self.friction >= 0.0, "μ ≥ 0")?;
        check(&format!("{prefix}rolling_friction"), self.rolling_friction, self.rolling_friction >= 0.0, "μ_r ≥ 0")?;
        if let Some(t) = self.shear_strength {
            check_positive(&format!("{prefix}shear_strength"), t, "Pa")?;
        }
        Ok(())
    }

    /// Shear modulus G = E / (2(1+ν)) (Pa).
    pub fn shear_modulus(&self) -> Real {
        self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))
    }

    /// Compliance term (1−ν²)/E of 1/E* (1/Pa).
    fn normal_compliance(&self) -> Real {
        (1.0 - self.poisson_ratio * self.poisson_ratio) / self.youngs_modulus
    }

    /// Compliance term 2(2−ν)(1+ν)/E of 1/G* (1/Pa).
    fn shear_compliance(&self) -> Real {
        2.0 * (2.0 - self.poisson_ratio) * (1.0 + self.poisson_ratio) / self.youngs_modulus
    }

    /// Rayleigh-wave time step dt_R = π R √(ρ/G) / (0.1631 ν + 0.8766) (s) for a grain of radius R
    /// (LIGGGHTS `fix check/timestep/gran`; Li et al. 2005).
    pub fn rayleigh_time_step(&self, radius: Real) -> Real {
        std::f64::consts::PI * radius * (self.density / self.shear_modulus()).sqrt() / (0.1631 * self.poisson_ratio + 0.8766)
    }
}

/// How the normal dashpot γ_n is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Damping {
    /// γ_n = 2√(5/6)|β|√(S_n m*), β = ln e/√(ln²e+π²), S_n = 2E*√(R*δ): the coefficient of
    /// restitution is e at every impact speed (Tsuji et al. 1992; LIGGGHTS `model hertz`; exact for
    /// Hertz when the normal force may turn attractive). γ_t = 2√(5/6)|β|√(S_t m*), S_t = 8G*√(R*δ).
    /// The default.
    Restitution,
    /// A constant γ_n (N·s/m) and γ_t (N·s/m), the course's form: with Hertz its restitution grows
    /// with impact speed, (1−e) ∝ v^{−1/5}. A teaching point, kept on purpose.
    Constant {
        /// Normal dashpot γ_n (N·s/m).
        gamma_n: Real,
        /// Tangential dashpot γ_t (N·s/m).
        gamma_t: Real,
    },
}

/// How the tangential spring stiffness k_t is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TangentialStiffness {
    /// Mindlin (1949): k_t = 8 G* √(R*δ) (N/m). The default.
    Mindlin,
    /// A constant k_t (N/m).
    Constant(Real),
}

/// What happens to the remembered tangential displacement δ_t when the contact plane turns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HistoryRotation {
    /// The course's update δ_t' = δ_t − n'(δ_t·n') + u_t Δt: projected onto the new tangent plane,
    /// losing the part along n'. The default.
    Project,
    /// Projected and rescaled to keep |δ_t| (LAMMPS `pair granular`, tangential history doc).
    ProjectRescale,
}

/// What the tangential history stores.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TangentialHistory {
    /// The displacement δ_t (m), with f_t = −k_t δ_t − γ_t u_t evaluated with the current k_t
    /// (the course's law; LIGGGHTS `tangential history`). The default.
    Displacement,
    /// The elastic tangential force F_s (N), advanced incrementally F_s ← F_s − k_t u_t Δt, so that a
    /// change of k_t with the overlap does not release stored force (LAMMPS `mindlin/force`,
    /// lammps PR #2196; Thornton & Yin 1991's incremental Mindlin–Deresiewicz).
    Force,
}

/// The rolling resistance: a torque on each grain of a contact that opposes their relative rolling,
/// R* n × f_r, with the rolling "force" f_r capped at |f_r| ≤ μ_r f_n (so the torque at
/// μ_r R* f_n). The rolling velocity is v_r = R* (ω_i − ω_j) × n (Wang et al., Particuology 23:49,
/// 2015, eq. 31; LAMMPS `pair granular … rolling sds`). It runs only where μ_r > 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RollingModel {
    /// Elastic–plastic spring–dashpot (EPSD; Ai, Chen, Rotter & Ooi, Powder Technology 206:269,
    /// 2011, model C; the family of LAMMPS `rolling sds` and LIGGGHTS `epsd2`): a rolling
    /// displacement ψ (m) kept over the contact's life and turned onto the new tangent plane as
    /// the tangential history is, ψ += v_r Δt, f_r = −k_r ψ − γ_r v_r, capped at μ_r f_n with the
    /// spring reset to hold what the cap allows (as the tangential spring's). The default.
    Epsd,
    /// Constant directional torque (CDT; Zhou, Wright, Yang, Xu & Yu, Physica A 269:536, 1999,
    /// LIGGGHTS `cdt`): f_r = −μ_r f_n v_r/|v_r| whenever the grains roll; no history. It has no
    /// static state: a grain at rest under a small torque chatters about it.
    Cdt,
}

/// The rolling spring k_r of [`RollingModel::Epsd`], as a "force" stiffness (N/m): the torque per
/// radian of relative rolling is k_r R*².
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RollingStiffness {
    /// k_r = k_t, the contact's tangential stiffness (Mindlin's 8 G* a, or the constant of
    /// [`TangentialStiffness::Constant`]): the LIGGGHTS `epsd2` choice, a rolling stiffness
    /// k_t R*² per radian (after Iwashita & Oda, J. Eng. Mech. 124:285, 1998). The default.
    Tangential,
    /// A constant k_r (N/m), LAMMPS `rolling sds`'s `k_roll`.
    Constant(Real),
}

/// The rolling dashpot γ_r of [`RollingModel::Epsd`] (N·s/m): f_r has the part −γ_r v_r.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RollingDamping {
    /// γ_r = γ_t, the contact's tangential dashpot (zero when the tangential dashpot is off). The
    /// default.
    Tangential,
    /// A constant γ_r (N·s/m), LAMMPS `rolling sds`'s `gamma_roll`.
    Constant(Real),
}

/// The contact law's sub-models, chosen once per world and evaluated in a fixed order:
/// normal (Hertz) → damping → tangential spring → Coulomb (→ Coulomb–Orowan) cap.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactModel {
    /// Normal and tangential dashpots. Default: [`Damping::Restitution`].
    pub damping: Damping,
    /// Tangential stiffness. Default: [`TangentialStiffness::Mindlin`].
    pub tangential_stiffness: TangentialStiffness,
    /// Rotation of the tangential history onto the new tangent plane. Default: [`HistoryRotation::Project`].
    pub history_rotation: HistoryRotation,
    /// What the tangential history stores. Default: [`TangentialHistory::Displacement`].
    pub tangential_history: TangentialHistory,
    /// Whether the normal force k_n δ^{3/2} − γ_n u_n may turn attractive (negative) near the end of
    /// a contact, when the dashpot pulls. Allowed (default, `true`): the restitution of
    /// [`Damping::Restitution`] is exactly e. Clamped (`false`, LIGGGHTS `limitForce on`): the
    /// restitution is higher than the target (`grainlab validate` measures it).
    pub allow_attraction: bool,
    /// Whether the tangential dashpot γ_t acts. Default: `true`.
    pub tangential_damping: bool,
    /// The rolling resistance (where μ_r > 0). Default: [`RollingModel::Epsd`].
    pub rolling: RollingModel,
    /// The rolling spring of [`RollingModel::Epsd`]. Default: [`RollingStiffness::Tangential`].
    pub rolling_stiffness: RollingStiffness,
    /// The rolling dashpot of [`RollingModel::Epsd`]. Default: [`RollingDamping::Tangential`].
    pub rolling_damping: RollingDamping,
}

impl ContactModel {
    /// The default sub-models (see each field).
    pub const DEFAULT: ContactModel = ContactModel {
        damping: Damping::Restitution,
        tangential_stiffness: TangentialStiffness::Mindlin,
        history_rotation: HistoryRotation::Project,
        tangential_history: TangentialHistory::Displacement,
        allow_attraction: true,
        tangential_damping: true,
        rolling: RollingModel::Epsd,
        rolling_stiffness: RollingStiffness::Tangential,
        rolling_damping: RollingDamping::Tangential,
    };

    /// This model with the default rolling sub-model: what the force passes read (the rolling
    /// stage has a pass of its own).
    pub fn without_rolling(&self) -> ContactModel {
        let d = ContactModel::DEFAULT;
        ContactModel { rolling: d.rolling, rolling_stiffness: d.rolling_stiffness, rolling_damping: d.rolling_damping, ..*self }
    }
}

impl Default for ContactModel {
    fn default() -> Self {
        ContactModel::DEFAULT
    }
}

/// β = ln e / √(ln²e + π²) (≤ 0): the damping ratio of a linear oscillator with restitution e.
pub fn damping_beta(e: Real) -> Real {
    if e >= 1.0 {
        0.0
    } else {
        let l = ln(e);
        l / (l * l + std::f64::consts::PI * std::f64::consts::PI).sqrt()
    }
}

/// Parameters of one pair type (grain material × grain material, or wall × grain material),
/// mixed once. The per-contact R* and m* are applied in the force law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairParams {
    /// Effective modulus E* (Pa).
    pub e_star: Real,
    /// Effective shear modulus G* (Pa).
    pub g_star: Real,
    /// (4/3) E* (Pa): Hertz k_n = (4/3) E* √R*, so f_el = (4/3) E* a δ with a = √(R*δ).
    pub kn_factor: Real,
    /// Restitution damping: γ_n = `gn_factor` √(a m*), `gn_factor` = 2√(5/6)|β|√(2E*).
    /// Constant damping: γ_n itself (N·s/m).
    pub gn_factor: Real,
    /// Restitution damping: γ_t/γ_n = √(S_t/S_n) = √(4G*/E*). Constant damping: γ_t itself (N·s/m).
    pub gt_factor: Real,
    /// Coulomb friction μ of this pair type.
    pub friction: Real,
    /// Coulomb–Orowan τ_y π (Pa); +∞ when off.
    pub orowan: Real,
    /// The pair's restitution e (for reports).
    pub restitution: Real,
    /// Rolling friction μ_r of this pair type (0: no rolling resistance).
    pub rolling: Real,
}

impl PairParams {
    /// Mixes two materials (`b` = `None` is a rigid body) with the given friction.
    pub fn mix(a: &Material, b: Option<&Material>, friction: Real, model: &ContactModel) -> PairParams {
        let (cn, cs, e) = match b {
            Some(b) => (
                a.normal_compliance() + b.normal_compliance(),
                a.shear_compliance() + b.shear_compliance(),
                a.restitution.min(b.restitution),
            ),
            None => (a.normal_compliance(), a.shear_compliance(), a.restitution),
        };
        let e_star = 1.0 / cn;
        let g_star = 1.0 / cs;
        let tau = match (a.shear_strength, b.and_then(|b| b.shear_strength)) {
            (Some(x), Some(y)) => x.min(y),
            (Some(x), None) | (None, Some(x)) => x,
            (None, None) => f64::INFINITY,
        };
        let (gn, gt) = match model.damping {
            Damping::Restitution => {
                let beta = damping_beta(e).abs();
                (2.0 * (5.0f64 / 6.0).sqrt() * beta * (2.0 * e_star).sqrt(), (4.0 * g_star / e_star).sqrt())
            }
            Damping::Constant { gamma_n, gamma_t } => (gamma_n, gamma_t),
        };
        PairParams {
            e_star,
            g_star,
            kn_factor: 4.0 / 3.0 * e_star,
            gn_factor: gn,
            gt_factor: if model.tangential_damping { gt } else { 0.0 },
            friction,
            orowan: tau * std::f64::consts::PI,
            restitution: e,
            rolling: 0.0,
        }
    }

    /// These parameters with rolling friction μ_r = `mu_r`.
    pub fn with_rolling(self, mu_r: Real) -> PairParams {
        PairParams { rolling: mu_r, ..self }
    }
}

crate::persist::persist_fields!(Material {
    youngs_modulus,
    poisson_ratio,
    density,
    restitution,
    friction,
    shear_strength,
    rolling_friction
});
crate::persist::persist_enum!(RollingModel, "rolling_model", [Epsd, Cdt]);

/// A stiffness or dashpot that is either the tangential one's or a constant, stored as the
/// constant or none.
macro_rules! persist_tangential_or_constant {
    ($t:ident, $field:literal) => {
        impl crate::persist::Persist for $t {
            fn put(&self, w: &mut crate::persist::Writer) {
                let v: Option<Real> = match *self {
                    $t::Tangential => None,
                    $t::Constant(k) => Some(k),
                };
                w.put(&v);
            }
            fn get(r: &mut crate::persist::Reader) -> crate::error::Result<Self> {
                let v: Option<Real> = r.get($field)?;
                Ok(v.map_or($t::Tangential, $t::Constant))
            }
        }
    };
}
persist_tangential_or_constant!(RollingStiffness, "rolling_stiffness");
persist_tangential_or_constant!(RollingDamping, "rolling_damping");
