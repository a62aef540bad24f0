//! The critical time step of a world (the Rayleigh step and the velocity-Verlet limits of its
//! stiffest contacts) and the check of `dt` against the allowed fraction of it.

use super::World;
use crate::error::{Error, Result, check};
use crate::math::{Real, sphere_mass};
use crate::sim::contact::HertzImpact;
use crate::sim::material::{Damping, PairParams, RollingDamping, RollingModel, RollingStiffness, TangentialStiffness};

/// The critical time step and which criterion binds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CriticalStep {
    /// Rayleigh-wave step min π R √(ρ/G)/(0.1631ν + 0.8766) over the grains (s).
    pub rayleigh: Real,
    /// Velocity-Verlet stability limit of the stiffest Hertz contact's normal mode at the expected
    /// impact speed: 2(√(1+ζ²) − ζ)/ω with ω² = S_n(δ_max)/m* and the dashpot's damping ratio ζ (s).
    pub hertz: Real,
    /// The same for the tangential mode (when friction acts): ω_t² = 3.5 k_t(δ_max)/m*, since a
    /// sphere's contact point answers a tangential force with 1/m + R²/I = 3.5/m (s).
    pub tangential: Real,
    /// The same for a constant EPSD rolling spring k_r (where μ_r > 0): its torque k_r R*² per
    /// radian on the relative rotation, whose inertia is at least 0.4 m* R*², gives
    /// ω_r² = 2.5 k_r/m* (s; infinite otherwise: the default k_r = k_t is bounded by the
    /// tangential mode's 3.5 k_t/m*).
    pub rolling: Real,
    /// Hertz contact duration t_c = 2.868 (m*²/(R* E*² v))^{1/5} of that contact (s).
    pub contact_time: Real,
}

impl CriticalStep {
    /// The binding limit (s) and its name.
    pub fn limit(&self) -> (Real, &'static str) {
        let mut best = (self.rayleigh, "Rayleigh");
        if self.hertz < best.0 {
            best = (self.hertz, "Hertz normal-contact");
        }
        if self.tangential < best.0 {
            best = (self.tangential, "Hertz–Mindlin tangential-contact");
        }
        if self.rolling < best.0 {
            best = (self.rolling, "rolling-spring");
        }
        best
    }
}

impl World {
    /// The critical time step of this world (see [`CriticalStep`]); infinite limits when it has
    /// no grains.
    pub fn critical_step(&self) -> CriticalStep {
        self.critical_step_with(None)
    }

    /// The critical step with one more grain (material, radius, surface speed |v| + |ω| R), as
    /// [`World::add_grain`] would make it.
    pub(in crate::sim) fn critical_step_with(&self, extra: Option<(usize, Real, Real)>) -> CriticalStep {
        let p = &self.state.particles;
        let n_materials = self.materials.len();
        // Smallest grain of each material, and the fastest relative speed expected.
        let mut r_min = vec![f64::INFINITY; n_materials];
        let mut v_max: Real = 0.0;
        for i in 0..p.len() {
            let m = p.material[i] as usize;
            r_min[m] = r_min[m].min(p.radius[i]);
            v_max = v_max.max(p.v[i].length() + p.omega[i].length() * p.radius[i]);
        }
        if let Some((m, r, speed)) = extra {
            r_min[m] = r_min[m].min(r);
            v_max = v_max.max(speed);
        }
        let v = self.config.expected_max_speed.max(2.0 * v_max);
        let mut rayleigh = f64::INFINITY;
        let mut hertz = f64::INFINITY;
        let mut contact_time = f64::INFINITY;
        let mut tangential = f64::INFINITY;
        let mut rolling = f64::INFINITY;
        let model = self.config.model;
        let friction = self.tangential;
        let mut consider = |pp: &PairParams, r_star: Real, m_star: Real| {
            // Peak overlap of a head-on impact at speed v, the stiffnesses and dashpots there, and
            // the stability limit 2(√(1+ζ²) − ζ)/ω of velocity Verlet for a damped oscillator.
            let impact = HertzImpact::new(pp.e_star, r_star, m_star, v);
            let d = impact.max_overlap;
            let a = (r_star * d).sqrt();
            let s_n = 2.0 * pp.e_star * a;
            let (g_n, g_t) = match model.damping {
                Damping::Restitution => {
                    let g = pp.gn_factor * (a * m_star).sqrt();
                    (g, g * pp.gt_factor)
                }
                Damping::Constant { .. } => (pp.gn_factor, pp.gt_factor),
            };
            let limit = |k: Real, m: Real, g: Real| {
                let w = (k / m).sqrt();
                let z = g / (2.0 * (k * m).sqrt());
                2.0 * ((1.0 + z * z).sqrt() - z) / w
            };
            let lim = limit(s_n, m_star, g_n);
            if lim < hertz {
                hertz = lim;
                contact_time = impact.duration;
            }
            if friction && pp.friction > 0.0 {
                let k_t = match model.tangential_stiffness {
                    TangentialStiffness::Mindlin => 8.0 * pp.g_star * a,
                    TangentialStiffness::Constant(k) => k,
                };
                tangential = tangential.min(limit(k_t, m_star / 3.5, g_t));
            }
            if let (true, RollingModel::Epsd, RollingStiffness::Constant(k)) = (pp.rolling > 0.0, model.rolling, model.rolling_stiffness) {
                let g_r = match model.rolling_damping {
                    RollingDamping::Tangential => g_t,
                    RollingDamping::Constant(g) => g,
                };
                rolling = rolling.min(limit(k, m_star / 2.5, g_r));
            }
        };
        for a in 0..n_materials {
            if !r_min[a].is_finite() {
                continue;
            }
            let ma = &self.materials[a];
            rayleigh = rayleigh.min(ma.rayleigh_time_step(r_min[a]));
            let mass_a = sphere_mass(ma.density, r_min[a]);
            for b in 0..n_materials {
                if !r_min[b].is_finite() {
                    continue;
                }
                let mass_b = sphere_mass(self.materials[b].density, r_min[b]);
                let r_star = r_min[a] * r_min[b] / (r_min[a] + r_min[b]);
                consider(&self.pair_params[a * n_materials + b], r_star, mass_a * mass_b / (mass_a + mass_b));
            }
            for w in 0..self.state.walls.len() {
                consider(&self.wall_params[w * n_materials + a], r_min[a], mass_a);
            }
            for (b, body) in self.state.bodies.iter().enumerate() {
                consider(&self.body_params[b * n_materials + a], body.effective_radius(r_min[a]), mass_a);
            }
        }
        CriticalStep { rayleigh, hertz, tangential, rolling, contact_time }
    }

    /// The critical step of this world with one more grain of radius `radius` (m) and material
    /// `material` moving at `speed` (m/s), as [`World::add_grain`] checks it.
    pub fn critical_step_for_grain(&self, radius: Real, material: u32, speed: Real) -> CriticalStep {
        self.critical_step_with(Some((material as usize, radius, speed)))
    }

    /// The check of [`World::add_grain`] without adding the grain: an error naming `dt` unless it
    /// is within the allowed fraction of [`World::critical_step_for_grain`].
    pub fn check_grain_time_step(&self, radius: Real, material: u32, speed: Real) -> Result<()> {
        check("material", material as f64, (material as usize) < self.materials.len(), &format!("0 ≤ index < {}", self.materials.len()))?;
        self.check_time_step(self.config.dt, Some((material as usize, radius, speed)))
    }

    /// An error unless `dt` is within [`Guard::max_dt_fraction`] of the critical step (of the
    /// grains now, and `extra`, as in [`World::critical_step_with`]). Passes when the check is
    /// off or there are no grains.
    pub(in crate::sim) fn check_time_step(&self, dt: Real, extra: Option<(usize, Real, Real)>) -> Result<()> {
        if !self.config.guard.check_time_step || (self.state.particles.is_empty() && extra.is_none()) {
            return Ok(());
        }
        let (critical, criterion) = self.critical_step_with(extra).limit();
        let fraction = self.config.guard.max_dt_fraction;
        // A NaN quotient (a degenerate material) is refused too.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(dt <= fraction * critical) {
            return Err(Error::TimeStepTooLarge { dt, critical, criterion, fraction });
        }
        Ok(())
    }
}
