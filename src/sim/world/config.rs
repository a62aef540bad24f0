//! The settings of a world: time step, gravity, skin, contact model, guards, skips, threads and
//! SIMD path, with their units and defaults; and the counters a step reports.

use crate::error::{Error, Result};
use crate::math::{Real, Vec3};
use crate::sim::material::ContactModel;
use crate::sim::simd::Simd;

/// Standard gravity (m/s²).
pub const STANDARD_GRAVITY: Real = 9.81;

/// Stability guards.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Guard {
    /// A run stops when an overlap exceeds this fraction of the smaller radius. Default: `0.25`.
    pub max_overlap_ratio: Real,
    /// Largest initial overlap allowed at set-up, as a fraction of the smaller radius. Default: `0.05`.
    pub max_initial_overlap: Real,
    /// Whether `dt` is checked against the critical step (at set-up and whenever grains,
    /// materials, walls or `dt` change). Default: `true`. Switched off only by stability tests
    /// that drive the integrator past its limit on purpose.
    pub check_time_step: bool,
    /// The largest `dt` allowed, as a fraction of the critical step ([`CriticalStep::limit`]).
    /// Default: [`Guard::DEFAULT_DT_FRACTION`]. 1 allows any step below the limit itself (for
    /// studies of the integrator's error, such as `grainlab tradeoff`).
    pub max_dt_fraction: Real,
    /// A run stops when a grain travels more than this fraction of its radius in one step, since
    /// it could then pass through a contact unseen (tunnelling). Default: `0.5`.
    pub max_travel_ratio: Real,
}

impl Guard {
    /// The default [`Guard::max_dt_fraction`]: 0.3 of the critical step, the largest fraction at
    /// which `grainlab tradeoff`'s impact error (contact time, peak overlap, restitution) stays at
    /// the level of the finest steps; past it the error grows steeply (the README's trade-off
    /// section gives the figures). Common DEM practice is 0.1–0.3 × the Rayleigh step, which the
    /// critical step never exceeds.
    pub const DEFAULT_DT_FRACTION: Real = 0.3;
}

impl Default for Guard {
    fn default() -> Self {
        Guard {
            max_overlap_ratio: 0.25,
            max_initial_overlap: 0.05,
            check_time_step: true,
            max_dt_fraction: Guard::DEFAULT_DT_FRACTION,
            max_travel_ratio: 0.5,
        }
    }
}

/// Settings of a world.
#[derive(Clone, Debug, PartialEq)]
pub struct WorldConfig {
    /// Time step Δt (s). Must be below the critical step. Default: `4e-6` s.
    pub dt: Real,
    /// Gravitational acceleration (m/s²). Default: (0, −9.81, 0).
    pub gravity: Vec3,
    /// Verlet-list skin (m); `None` (default) takes 0.1 × the mean grain diameter.
    pub skin: Option<Real>,
    /// The contact law's sub-models.
    pub model: ContactModel,
    /// Stability guards.
    pub guard: Guard,
    /// Largest relative impact speed expected (m/s), for the Hertz critical step; the initial
    /// velocities raise it. Default: `1.0` m/s.
    pub expected_max_speed: Real,
    /// Steps between rollback checkpoints; 0 disables rollback. Default: `256`.
    pub checkpoint_interval: u64,
    /// Whether per-contact forces are recorded for analysis (stress, force chains). Default: `false`.
    pub record_forces: bool,
    /// Whether stage timers run (native only). Default: `false`.
    pub timing: bool,
    /// What a scene does not need, decided once (each switch can be turned off to show that the
    /// results do not change).
    pub skips: Skips,
    /// Worker threads of the pair pass (> 1 needs the `parallel` feature; results are the same
    /// bits for every count). Default: `1`.
    pub threads: usize,
    /// The vector lanes of the passes (see [`super::simd`]): `Auto` takes `GRAINLAB_SIMD` if set,
    /// else the widest the processor has; the others force a path, and a path the processor
    /// lacks is refused. The results are the same bits on every path; forcing one is for testing
    /// and for measuring what the wide ones buy. Default: `Auto`.
    pub simd: Simd,
    /// Whether the wide pair pass loads grain data by hardware gathers (`vgatherdpd`) or by one
    /// load per lane; `None` takes `GRAINLAB_GATHERS` if set, else measures which is faster on
    /// this processor, once per process (see [`crate::sim::lanes::Gather`]). The results are the same
    /// bits either way. Default: `None`.
    pub hardware_gathers: Option<bool>,
}

impl Default for WorldConfig {
    fn default() -> Self {
        WorldConfig {
            dt: 4e-6,
            gravity: Vec3::new(0.0, -STANDARD_GRAVITY, 0.0),
            skin: None,
            model: ContactModel::default(),
            guard: Guard::default(),
            expected_max_speed: 1.0,
            checkpoint_interval: 256,
            record_forces: false,
            timing: false,
            threads: 1,
            skips: Skips::default(),
            simd: Simd::Auto,
            hardware_gathers: None,
        }
    }
}

/// Stages skipped when a scene does not need them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Skips {
    /// No tangential history, torques or rotation when every friction coefficient is zero.
    /// Default: `true`.
    pub frictionless_tangential: bool,
    /// Neighbour lists rebuilt only when something moved half the skin (`false`: every step).
    /// Default: `true`.
    pub rebuild_on_skin: bool,
    /// When every grain has the same radius and mass (a monodisperse packing, one material), the
    /// pair pass takes them as constants instead of loading them for each pair: the same values,
    /// so the same bits. Default: `true`.
    pub uniform_grains: bool,
}

impl Default for Skips {
    fn default() -> Self {
        Skips { frictionless_tangential: true, rebuild_on_skin: true, uniform_grains: true }
    }
}

/// Counters of the last step and of the run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepStats {
    /// Neighbour-list rebuilds so far.
    pub rebuilds: u64,
    /// Touching grain–grain pairs in the last step.
    pub contacts: usize,
    /// Touching grain–wall pairs in the last step.
    pub wall_contacts: usize,
    /// Touching grain–body pairs in the last step.
    pub body_contacts: usize,
    /// Contacts at the Coulomb cap in the last step.
    pub sliding: usize,
    /// Largest overlap/radius in the last step.
    pub max_overlap_ratio: Real,
    /// Largest displacement of any grain in one step so far, as a fraction of the skin.
    pub max_step_travel_per_skin: Real,
}

/// The most grains a world holds: the pair passes gather grain data by 32-bit signed element
/// offsets, 3 per `Vec3` (see [`crate::sim::lanes::Gather::gather`]).
pub const MAX_GRAINS: usize = i32::MAX as usize / 3;

/// An error unless `n` ≤ [`MAX_GRAINS`].
pub(crate) fn check_grain_count(n: usize) -> Result<()> {
    if n > MAX_GRAINS {
        return Err(Error::InvalidParameter { name: "grains".into(), value: n.to_string(), valid: format!("at most {MAX_GRAINS}") });
    }
    Ok(())
}

crate::persist::persist_fields!(StepStats {
    rebuilds,
    contacts,
    wall_contacts,
    body_contacts,
    sliding,
    max_overlap_ratio,
    max_step_travel_per_skin
});

#[cfg(test)]
mod tests {
    use super::*;

    /// The gathers' 32-bit offsets bound the grain count; one more is refused, naming it.
    #[test]
    fn grain_count_is_bounded_for_the_gathers() {
        assert!(check_grain_count(MAX_GRAINS).is_ok());
        // The last component of the last grain is the largest offset a gather takes.
        assert!(3 * (MAX_GRAINS - 1) + 2 <= i32::MAX as usize);
        let e = check_grain_count(MAX_GRAINS + 1).unwrap_err().to_string();
        assert!(e.contains("grains") && e.contains(&(MAX_GRAINS + 1).to_string()), "{e}");
    }
}
