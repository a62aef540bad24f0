//! The world: grains, walls, their contacts, and `World::step`.
//!
//! One step (velocity Verlet for translation and rotation; Allen & Tildesley 1987, §3.2):
//! 1. half-kick and drift: v += ½Δt (F/m + g), ω += ½Δt τ/I, x += Δt v; walls move;
//! 2. neighbours: rebuild the cell grid and Verlet list if anything moved more than half the skin;
//! 3. contacts: grain–grain, then grain–wall forces and torques, in a fixed order;
//! 4. guard: overlap/radius and finiteness checks;
//! 5. second half-kick.
//!
//! Inside [`World::run`], between two of its steps, 3–5 and the next step's 1 run as one pass
//! over chunks of grains: each chunk is kicked, kicked and drifted as soon as its forces are
//! complete, while it is still in cache ([`Fuse`]). The same operations on each grain, so the
//! same bits as stepping one step at a time.
//!
//! A failed guard rolls the world back to the state after the last good step (from a checkpoint
//! and a deterministic replay) and returns [`Error::Unstable`].

use super::contact::{
    ContactForce, ContactTrace, LawParams, NoObserver, Observer, contact_arms, contact_force_observed, contact_law, hertz_energy,
};
#[cfg(target_arch = "x86_64")]
use super::lanes::{A4, HwGathers};
use super::lanes::{F4, Gather, Lane, LaneVec, Loads, Wide};
use super::material::TangentialHistory;
use super::material::{ContactModel, Material, PairParams};
use super::neighbor::{Grid, PairList, build_wall_pairs};
use super::particles::Particles;
use super::simd::{Kernel, Simd, SimdPath};
use super::timers::{StageTimes, Stopwatch};
use super::walls::Wall;
use crate::error::{Error, Result, check, check_positive};
use crate::math::{Real, Vec3, Vec3A, pow};
use std::mem::MaybeUninit;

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
    /// this processor, once per process (see [`super::lanes::Gather`]). The results are the same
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
    /// Contacts at the Coulomb cap in the last step.
    pub sliding: usize,
    /// Largest overlap/radius in the last step.
    pub max_overlap_ratio: Real,
    /// Largest displacement of any grain in one step so far, as a fraction of the skin.
    pub max_step_travel_per_skin: Real,
}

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
        best
    }
}

/// Everything that changes during a run (what a checkpoint holds).
#[derive(Debug, PartialEq)]
struct State {
    particles: Particles,
    walls: Vec<Wall>,
    pairs: PairList,
    wall_pairs: PairList,
    /// Positions at the last neighbour rebuild, in f32 (only the skin test reads them; the
    /// rounding, at most `x_ref_err`, is added to the displacement).
    x_ref: Vec<glam::Vec3>,
    x_ref_err: Real,
    wall_ref: Vec<Vec3>,
    needs_rebuild: bool,
    time: Real,
    step: u64,
    stats: StepStats,
    ledger: Option<Box<EnergyLedger>>,
}

/// The energy ledger of a world (J), kept from the moment it is switched on
/// ([`World::set_energy_ledger`]): what came in (the mechanical energy then, and that of grains
/// added since), the work of moving walls, and what each dissipative part of the contact law took
/// out. [`World::energy_balance`] closes the books. Each term is integrated over the step with the
/// velocities the contact law saw (v at the half step).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EnergyLedger {
    /// Kinetic energy (translation + rotation) at switch-on plus that of grains added since (J).
    pub kinetic_in: Real,
    /// Gravitational potential energy at switch-on plus that of grains added since (J).
    pub potential_in: Real,
    /// Elastic energy (normal and tangential springs) at switch-on (J).
    pub elastic_in: Real,
    /// Work done on the grains by moving walls, Σ f·v_wall Δt (J).
    pub wall_work: Real,
    /// Dissipated by the normal dashpot, Σ (f_el − f_n) u_n Δt = Σ γ_n u_n² Δt (J).
    pub normal_damping: Real,
    /// Dissipated in sticking tangential contacts: the work −f_t·u_t Δt the grains put in, less
    /// the change of spring energy ½ k_t |δ_t|² (J): the dashpot's γ_t |u_t|² Δt, plus the
    /// explicit spring update's ½ k_t |u_t Δt|² (positive, O(Δt²)).
    pub tangential_damping: Real,
    /// Dissipated in sliding contacts (Coulomb or Orowan cap active), booked the same way: the
    /// friction work μ f_n |u_slip| Δt with the dashpot's share (J).
    pub slip: Real,
    /// Spring energy removed when the history is turned onto the new tangent plane,
    /// Σ ½ k_t (|δ_old|² − |δ_projected|²) (J; zero with `history = rescale`).
    pub rotation: Real,
    /// Energy stored in the tangential springs now, Σ ½ k_t |δ_t|² (J).
    pub tangential_elastic: Real,
    /// Energy the tangential springs gained without work (J): with Mindlin's k_t = 8 G* a the
    /// spring energy ½ k_t |δ_t|² changes as the overlap (so k_t) changes at fixed δ_t, and is lost
    /// when a contact opens with δ_t ≠ 0. k_t(δ_n) is not a potential, so this is the model's own
    /// source term (zero with a constant k_t); it closes the books and is reported apart.
    pub stiffness_work: Real,
    pair_hist: Vec<Vec3>,
    wall_hist: Vec<Vec3>,
    pending: Vec<PendingWork>,
}

/// The books closed: work in against energy now plus dissipated (J). With a constant k_t the
/// residual is time-discretisation error only; with Mindlin's k_t(δ_n) the springs also do work as
/// their stiffness changes, which is not a dissipation and lands in the residual.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EnergyBalance {
    /// Work done by gravity since switch-on, potential_in − potential now (J).
    pub gravity_work: Real,
    /// Work done by moving walls (J).
    pub wall_work: Real,
    /// Energy the tangential springs gained without work, [`EnergyLedger::stiffness_work`] (J).
    pub stiffness_work: Real,
    /// Kinetic energy now minus kinetic_in (J).
    pub kinetic_change: Real,
    /// Elastic energy now minus elastic_in (J).
    pub elastic_change: Real,
    /// All dissipation: normal + tangential dashpots + slip + history rotation (J).
    pub dissipated: Real,
    /// gravity_work + wall_work + stiffness_work − kinetic_change − elastic_change − dissipated (J).
    pub residual: Real,
}

impl EnergyBalance {
    /// |residual| / (|gravity work| + |wall work|).
    pub fn relative_residual(&self) -> Real {
        self.residual.abs() / (self.gravity_work.abs() + self.wall_work.abs()).max(Real::MIN_POSITIVE)
    }
}

/// A contact force of step n+1, booked against the velocities over the two half-kicks that apply
/// it (v_{n+1/2} → v_{n+1}, then v_{n+1} → v_{n+3/2}). The work of an impulse J on a velocity that
/// goes from v to v' is J·(v + v')/2, so these books follow the integrator exactly.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct PendingWork {
    /// Grain i, and grain j (`wall` false) or the wall's index.
    i: u32,
    j: u32,
    wall: bool,
    sliding: bool,
    /// Contact geometry at x_{n+1}: normal, arms d_i and d_j (for a wall d_j = 0), wall velocity.
    n: Vec3,
    di: Real,
    dj: Real,
    v_wall: Vec3,
    /// Dashpot part of the normal force, f_n − f_el (N, along n).
    f_d: Real,
    /// Tangential force on i (N).
    f_t: Vec3,
    /// Total force on i (N).
    force: Vec3,
    /// Relative contact velocity at the start of the next half-kick (m/s).
    u: Vec3,
}

impl PendingWork {
    /// Relative velocity of i's surface against j's at the contact, with the stored geometry.
    fn velocity(&self, p: &Particles) -> Vec3 {
        let i = self.i as usize;
        if self.wall {
            p.v[i] - self.v_wall - self.di * p.omega[i].cross(self.n)
        } else {
            let j = self.j as usize;
            pair_contact_velocity(p.v[i], p.omega[i], self.di, p.v[j], p.omega[j], self.dj, self.n)
        }
    }

    /// Books the half-kick that took the contact velocity from `self.u` to `u`.
    fn book(&mut self, l: &mut EnergyLedger, u: Vec3, half_dt: Real) {
        let avg = 0.5 * (self.u + u);
        let u_n = avg.dot(self.n);
        l.normal_damping -= self.f_d * u_n * half_dt;
        let into_tangential = -self.f_t.dot(avg - u_n * self.n) * half_dt;
        if self.sliding {
            l.slip += into_tangential;
        } else {
            l.tangential_damping += into_tangential;
        }
        l.wall_work += self.force.dot(self.v_wall) * half_dt;
        self.u = u;
    }
}

super::clone_by_field!(State { particles, walls, pairs, wall_pairs, x_ref, x_ref_err, wall_ref, needs_rebuild, time, step, stats, ledger });

/// Collects one step's contact traces: books the springs now, keeps the forces for
/// [`World::audit_finish`].
struct Audit<'a> {
    ledger: &'a mut EnergyLedger,
    incremental: bool,
    last: Option<(Real, Vec3, bool)>,
    /// Σ (e(end) − e(old)) of this step, every spring energy at this step's k_t.
    spring_change: Real,
}

impl Observer for Audit<'_> {
    const ACTIVE: bool = true;
    fn observe(&mut self, t: &ContactTrace, tangential: bool) {
        self.last = Some((t.f_n - t.f_el, t.f_t, t.sliding));
        if !tangential {
            return;
        }
        let l = &mut *self.ledger;
        // Spring energy of a history h: ½ k_t |δ|² (displacement) or |f|²/(2 k_t) (force).
        let e = |h: Vec3| {
            if self.incremental { 0.5 * h.length_squared() / t.k_t.max(Real::MIN_POSITIVE) } else { 0.5 * t.k_t * h.length_squared() }
        };
        // What the grains put into the tangential contact (−f_t·u Δt, booked by audit_finish),
        // less what its spring kept (after the turn onto the new plane, booked apart), is
        // dissipated: by the dashpot while the contact sticks, by Coulomb slip while it slides.
        let kept = e(t.end) - e(t.rotated);
        if t.sliding {
            l.slip -= kept;
        } else {
            l.tangential_damping -= kept;
        }
        l.rotation += e(t.old) - e(t.rotated);
        l.tangential_elastic += e(t.end);
        self.spring_change += e(t.end) - e(t.old);
    }
}

/// A DEM world of frictional spheres and plane walls.
#[derive(Clone, Debug)]
pub struct World {
    config: WorldConfig,
    materials: Vec<Material>,
    pair_params: Vec<PairParams>,
    wall_params: Vec<PairParams>,
    skin: Real,
    tangential: bool,
    /// The radius (m) and 1/mass (1/kg) of every grain, when all have the same (and the skip is
    /// on); found at each neighbour rebuild, which follows every change of the grains.
    uniform: Option<(Real, Real)>,
    grid: Grid,
    s: State,
    checkpoint: Option<Box<State>>,
    /// What the last force pass's fused drift found, when it ran the next step's first half-kick
    /// and drift (inside [`World::run`] only; see `advance`).
    pending: Option<(Real, Real, Real)>,
    timers: StageTimes,
    par: Parallel,
    /// Per (wall, block of grains), this step's sums of the wall's contacts (see [`WallSum`]).
    wall_sums: Vec<WallSum>,
    /// The compilation of the passes, chosen once from the configuration and the processor.
    kernel: Kernel,
}

/// Builds a world; every parameter is checked in [`WorldBuilder::build`].
#[derive(Clone, Debug, Default)]
pub struct WorldBuilder {
    /// Settings.
    pub config: WorldConfig,
    /// Material table; grains refer to it by index.
    pub materials: Vec<Material>,
    /// The grains.
    pub particles: Particles,
    /// The walls.
    pub walls: Vec<Wall>,
}

impl WorldBuilder {
    /// An empty builder with the given settings.
    pub fn new(config: WorldConfig) -> WorldBuilder {
        WorldBuilder { config, ..Default::default() }
    }

    /// Adds a material and returns its index.
    pub fn material(&mut self, m: Material) -> u32 {
        self.materials.push(m);
        (self.materials.len() - 1) as u32
    }

    /// Adds a grain of radius `radius` (m) of material `material` at rest.
    pub fn grain(&mut self, x: Vec3, radius: Real, material: u32) -> usize {
        self.grain_moving(x, Vec3::ZERO, Vec3::ZERO, radius, material)
    }

    /// Adds a grain with velocity `v` (m/s) and angular velocity `omega` (rad/s).
    pub fn grain_moving(&mut self, x: Vec3, v: Vec3, omega: Vec3, radius: Real, material: u32) -> usize {
        let density = self.materials.get(material as usize).map_or(f64::NAN, |m| m.density);
        self.particles.push(x, v, omega, radius, density, material);
        self.particles.len() - 1
    }

    /// Adds a wall and returns its index.
    pub fn wall(&mut self, w: Wall) -> usize {
        self.walls.push(w);
        self.walls.len() - 1
    }

    /// Checks every parameter and builds the world (with the forces of the initial state).
    pub fn build(self) -> Result<World> {
        World::new(self.config, self.materials, self.particles, self.walls)
    }
}

/// The most grains a world holds: the pair passes gather grain data by 32-bit signed element
/// offsets, 3 per `Vec3` (see [`super::lanes::Gather::gather`]).
pub const MAX_GRAINS: usize = i32::MAX as usize / 3;

/// An error unless `n` ≤ [`MAX_GRAINS`].
fn check_grain_count(n: usize) -> Result<()> {
    if n > MAX_GRAINS {
        return Err(Error::InvalidParameter { name: "grains".into(), value: n.to_string(), valid: format!("at most {MAX_GRAINS}") });
    }
    Ok(())
}

impl World {
    /// Builds a world, checking every parameter, the time step, the container and initial overlaps.
    pub fn new(config: WorldConfig, materials: Vec<Material>, mut particles: Particles, walls: Vec<Wall>) -> Result<World> {
        check_positive("dt", config.dt, "s")?;
        particles.shrink_to_fit();
        check("gravity", config.gravity.length(), config.gravity.is_finite(), "finite (m/s²)")?;
        check_positive("expected_max_speed", config.expected_max_speed, "m/s")?;
        check(
            "guard.max_overlap_ratio",
            config.guard.max_overlap_ratio,
            config.guard.max_overlap_ratio > 0.0 && config.guard.max_overlap_ratio < 1.0,
            "0 < ratio < 1",
        )?;
        check(
            "guard.max_dt_fraction",
            config.guard.max_dt_fraction,
            config.guard.max_dt_fraction > 0.0 && config.guard.max_dt_fraction <= 1.0,
            "0 < fraction ≤ 1",
        )?;
        check(
            "guard.max_initial_overlap",
            config.guard.max_initial_overlap,
            config.guard.max_initial_overlap >= 0.0 && config.guard.max_initial_overlap < 1.0,
            "0 ≤ ratio < 1",
        )?;
        check_grain_count(particles.len())?;
        if materials.is_empty() && !particles.is_empty() {
            return Err(Error::InvalidParameter { name: "materials".into(), value: "none".into(), valid: "at least one material".into() });
        }
        for (k, m) in materials.iter().enumerate() {
            m.validate("").map_err(|e| rename(e, materials.len(), k))?;
        }
        for (w, wall) in walls.iter().enumerate() {
            wall.validate(w, materials.len())?;
        }
        for i in 0..particles.len() {
            check_positive(&format!("grain[{i}].radius"), particles.radius[i], "m")?;
            check(
                &format!("grain[{i}].material"),
                particles.material[i] as f64,
                (particles.material[i] as usize) < materials.len(),
                &format!("0 ≤ index < {}", materials.len()),
            )?;
            let ok = particles.x[i].is_finite() && particles.v[i].is_finite() && particles.omega[i].is_finite();
            if !ok {
                return Err(Error::InvalidParameter {
                    name: format!("grain[{i}].state"),
                    value: format!("x = {}, v = {}, ω = {}", particles.x[i], particles.v[i], particles.omega[i]),
                    valid: "finite position and velocities".into(),
                });
            }
        }
        let mean_d = if particles.is_empty() { 0.0 } else { 2.0 * particles.radius.iter().sum::<Real>() / particles.len() as Real };
        let skin = config.skin.unwrap_or(0.1 * mean_d);
        if config.skin.is_some() || !particles.is_empty() {
            check_positive("skin", skin, "m")?;
        }
        let n_walls = walls.len();
        let mut particles = particles;
        for v in [&mut particles.x, &mut particles.v, &mut particles.omega] {
            v.shrink_to_fit();
        }
        for v in [&mut particles.force, &mut particles.torque] {
            v.shrink_to_fit();
        }
        for v in [&mut particles.radius, &mut particles.inv_mass, &mut particles.inv_inertia] {
            v.shrink_to_fit();
        }
        particles.material.shrink_to_fit();
        let mut world = World {
            tangential: false,
            uniform: None,
            pair_params: Vec::new(),
            wall_params: Vec::new(),
            wall_sums: Vec::new(),
            grid: Grid::default(),
            skin: if skin > 0.0 { skin } else { 1e-3 },
            s: State {
                x_ref: particles.x.iter().map(|x| x.as_vec3()).collect(),
                x_ref_err: 0.0,
                wall_ref: walls.iter().map(|w| w.point).collect(),
                particles,
                walls,
                pairs: PairList::default(),
                wall_pairs: PairList::default(),
                needs_rebuild: true,
                time: 0.0,
                step: 0,
                stats: StepStats::default(),
                ledger: None,
            },
            checkpoint: None,
            pending: None,
            kernel: Kernel::resolve(config.simd, config.hardware_gathers)?,
            timers: StageTimes::default(),
            par: Parallel::new(config.threads).map_err(|valid| Error::InvalidParameter {
                name: "threads".into(),
                value: config.threads.to_string(),
                valid,
            })?,
            materials,
            config,
        };
        debug_assert_eq!(world.s.wall_ref.len(), n_walls);
        world.remix();
        world.check_time_step(world.config.dt, None)?;
        world.check_container()?;
        world.rebuild();
        world.check_initial_overlaps()?;
        world.compute_forces()?;
        world.take_checkpoint();
        Ok(world)
    }

    // ----- accessors -----

    /// Settings.
    pub fn config(&self) -> &WorldConfig {
        &self.config
    }
    /// Materials.
    pub fn materials(&self) -> &[Material] {
        &self.materials
    }
    /// The grains.
    pub fn particles(&self) -> &Particles {
        &self.s.particles
    }
    /// The walls.
    pub fn walls(&self) -> &[Wall] {
        &self.s.walls
    }
    /// Grain–grain contact candidates with their history (and recorded forces).
    pub fn pairs(&self) -> &PairList {
        &self.s.pairs
    }
    /// Grain–wall contact candidates.
    pub fn wall_pairs(&self) -> &PairList {
        &self.s.wall_pairs
    }
    /// Simulated time (s).
    pub fn time(&self) -> Real {
        self.s.time
    }
    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.s.step
    }
    /// Counters of the last step.
    pub fn stats(&self) -> &StepStats {
        &self.s.stats
    }
    /// Accumulated stage times (s).
    pub fn timers(&self) -> &StageTimes {
        &self.timers
    }
    /// Mutable stage times, for callers that time analysis inside their step loop.
    pub fn timers_mut(&mut self) -> &mut StageTimes {
        &mut self.timers
    }
    /// The Verlet skin (m).
    pub fn skin(&self) -> Real {
        self.skin
    }
    /// The vector lanes of the passes: "avx512vl" or "avx2" (four f64 lanes in 32 or 16
    /// registers), or "baseline" (the target's own, e.g. SSE2, NEON or wasm simd128).
    pub fn pair_lanes(&self) -> &'static str {
        self.kernel.path().lanes.name()
    }
    /// Whether the pair pass loads by hardware gathers (see [`WorldConfig::hardware_gathers`]).
    pub fn hardware_gathers(&self) -> bool {
        self.kernel.path().gathers
    }
    /// The SIMD path the passes run (see [`super::simd`]).
    pub fn simd_path(&self) -> SimdPath {
        self.kernel.path()
    }

    /// Whether the tangential stage (history, torques, rotation) runs: some friction is non-zero.
    pub fn tangential_active(&self) -> bool {
        self.tangential
    }
    /// The radius (m) and 1/mass (1/kg) every grain shares, which the pair pass then takes as
    /// constants (see [`Skips::uniform_grains`]); `None` when they differ or the skip is off.
    /// Found at each neighbour rebuild, and dropped at once when a grain unlike them is added.
    pub fn uniform_grains(&self) -> Option<(Real, Real)> {
        self.uniform
    }
    /// Mixed parameters of a grain–grain pair of materials `a`, `b`.
    pub fn pair_params(&self, a: u32, b: u32) -> &PairParams {
        &self.pair_params[a as usize * self.materials.len() + b as usize]
    }
    /// Mixed parameters of wall `w` with grain material `m`.
    pub fn wall_params(&self, w: usize, m: u32) -> &PairParams {
        &self.wall_params[w * self.materials.len() + m as usize]
    }
    /// Heap bytes of the world's live state (grains, lists, grid; not the rollback checkpoint).
    pub fn heap_bytes(&self) -> usize {
        self.s.particles.heap_bytes()
            + self.s.pairs.heap_bytes()
            + self.s.wall_pairs.heap_bytes()
            + self.grid.heap_bytes()
            + self.s.x_ref.capacity() * std::mem::size_of::<glam::Vec3>()
            + self.par.heap_bytes()
            + self.wall_sums.capacity() * std::mem::size_of::<WallSum>()
    }
    /// Heap bytes of the rollback checkpoint.
    pub fn checkpoint_bytes(&self) -> usize {
        self.checkpoint.as_ref().map_or(0, |c| {
            c.particles.heap_bytes()
                + c.pairs.heap_bytes()
                + c.wall_pairs.heap_bytes()
                + c.x_ref.capacity() * std::mem::size_of::<glam::Vec3>()
        })
    }

    /// The critical time step of this world (see [`CriticalStep`]); infinite limits when it has
    /// no grains.
    pub fn critical_step(&self) -> CriticalStep {
        self.critical_step_with(None)
    }

    /// The critical step with one more grain (material, radius, surface speed |v| + |ω| R), as
    /// [`World::add_grain`] would make it.
    fn critical_step_with(&self, extra: Option<(usize, Real, Real)>) -> CriticalStep {
        let p = &self.s.particles;
        let nm = self.materials.len();
        // Smallest grain of each material, and the fastest relative speed expected.
        let mut r_min = vec![f64::INFINITY; nm];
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
        let model = self.config.model;
        let friction = self.tangential;
        let mut consider = |pp: &PairParams, r_star: Real, m_star: Real| {
            // Peak overlap of a head-on impact at speed v, the stiffnesses and dashpots there, and
            // the stability limit 2(√(1+ζ²) − ζ)/ω of velocity Verlet for a damped oscillator.
            let d = pow(15.0 * m_star * v * v / (16.0 * pp.e_star * r_star.sqrt()), 0.4);
            let a = (r_star * d).sqrt();
            let s_n = 2.0 * pp.e_star * a;
            let (g_n, g_t) = match model.damping {
                super::material::Damping::Restitution => {
                    let g = pp.gn_factor * (a * m_star).sqrt();
                    (g, g * pp.gt_factor)
                }
                super::material::Damping::Constant { .. } => (pp.gn_factor, pp.gt_factor),
            };
            let limit = |k: Real, m: Real, g: Real| {
                let w = (k / m).sqrt();
                let z = g / (2.0 * (k * m).sqrt());
                2.0 * ((1.0 + z * z).sqrt() - z) / w
            };
            let lim = limit(s_n, m_star, g_n);
            if lim < hertz {
                hertz = lim;
                contact_time = 2.868 * pow(m_star * m_star / (r_star * pp.e_star * pp.e_star * v), 0.2);
            }
            if friction && pp.friction > 0.0 {
                let k_t = match model.tangential_stiffness {
                    super::material::TangentialStiffness::Mindlin => 8.0 * pp.g_star * a,
                    super::material::TangentialStiffness::Constant(k) => k,
                };
                tangential = tangential.min(limit(k_t, m_star / 3.5, g_t));
            }
        };
        for a in 0..nm {
            if !r_min[a].is_finite() {
                continue;
            }
            let ma = &self.materials[a];
            rayleigh = rayleigh.min(ma.rayleigh_time_step(r_min[a]));
            let mass_a = ma.density * 4.0 / 3.0 * std::f64::consts::PI * (r_min[a] * r_min[a] * r_min[a]);
            for b in 0..nm {
                if !r_min[b].is_finite() {
                    continue;
                }
                let mass_b = self.materials[b].density * 4.0 / 3.0 * std::f64::consts::PI * (r_min[b] * r_min[b] * r_min[b]);
                let r_star = r_min[a] * r_min[b] / (r_min[a] + r_min[b]);
                consider(&self.pair_params[a * nm + b], r_star, mass_a * mass_b / (mass_a + mass_b));
            }
            for w in 0..self.s.walls.len() {
                consider(&self.wall_params[w * nm + a], r_min[a], mass_a);
            }
        }
        CriticalStep { rayleigh, hertz, tangential, contact_time }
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
    fn check_time_step(&self, dt: Real, extra: Option<(usize, Real, Real)>) -> Result<()> {
        if !self.config.guard.check_time_step || (self.s.particles.is_empty() && extra.is_none()) {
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

    // ----- live changes (the app's panel, scene controllers) -----

    /// Replaces material `k` (all its grains change at the next step). Refused, and nothing
    /// changed, when the time step exceeds the allowed fraction of the new critical step.
    pub fn set_material(&mut self, k: usize, m: Material) -> Result<()> {
        check("material", k as f64, k < self.materials.len(), &format!("0 ≤ index < {}", self.materials.len()))?;
        m.validate("")?;
        let old = std::mem::replace(&mut self.materials[k], m);
        self.remix();
        if let Err(e) = self.check_time_step(self.config.dt, None) {
            self.materials[k] = old;
            self.remix();
            return Err(e);
        }
        // The grains keep their masses: a new density takes effect for grains added later.
        self.frictionless_springs_relaxed();
        self.take_checkpoint();
        Ok(())
    }

    /// Sets the grain–grain friction μ_g of every material (refused as [`World::set_material`]).
    pub fn set_grain_friction(&mut self, mu: Real) -> Result<()> {
        check("friction", mu, mu >= 0.0, "μ ≥ 0")?;
        let old: Vec<Real> = self.materials.iter().map(|m| m.friction).collect();
        for m in &mut self.materials {
            m.friction = mu;
        }
        self.remix();
        if let Err(e) = self.check_time_step(self.config.dt, None) {
            for (m, f) in self.materials.iter_mut().zip(old) {
                m.friction = f;
            }
            self.remix();
            return Err(e);
        }
        self.frictionless_springs_relaxed();
        self.take_checkpoint();
        Ok(())
    }

    /// Sets the friction μ_w of every wall (refused as [`World::set_material`]).
    pub fn set_wall_friction(&mut self, mu: Real) -> Result<()> {
        check("wall_friction", mu, mu >= 0.0, "μ_w ≥ 0")?;
        let old: Vec<Real> = self.s.walls.iter().map(|w| w.friction).collect();
        for w in &mut self.s.walls {
            w.friction = mu;
        }
        self.remix();
        if let Err(e) = self.check_time_step(self.config.dt, None) {
            for (w, f) in self.s.walls.iter_mut().zip(old) {
                w.friction = f;
            }
            self.remix();
            return Err(e);
        }
        self.frictionless_springs_relaxed();
        self.take_checkpoint();
        Ok(())
    }

    /// Drops the tangential springs of every contact whose pair type now has no friction. The
    /// pass skips the tangential part of such contacts and leaves their history as it was, so a
    /// spring loaded before μ was set to zero would otherwise act, up to μ f_n, in the first step
    /// after μ is raised again. With μ = 0 the Coulomb cap holds the spring at zero anyway.
    fn frictionless_springs_relaxed(&mut self) {
        let nm = self.materials.len();
        let material = &self.s.particles.material;
        let pairs = &mut self.s.pairs;
        for k in 0..pairs.len() {
            let (i, j) = (pairs.a[k] as usize, pairs.b[k] as usize);
            if self.pair_params[material[i] as usize * nm + material[j] as usize].friction == 0.0 {
                pairs.hist[k] = Vec3::ZERO;
            }
        }
        let wp = &mut self.s.wall_pairs;
        for k in 0..wp.len() {
            let (w, i) = (wp.a[k] as usize, wp.b[k] as usize);
            if self.wall_params[w * nm + material[i] as usize].friction == 0.0 {
                wp.hist[k] = Vec3::ZERO;
            }
        }
    }

    fn check_wall(&self, w: usize) -> Result<()> {
        check("wall", w as f64, w < self.s.walls.len(), &format!("0 ≤ index < {}", self.s.walls.len()))
    }

    /// Sets the velocity of wall `w` (m/s); it moves from the next step on.
    pub fn set_wall_velocity(&mut self, w: usize, v: Vec3) -> Result<()> {
        self.check_wall(w)?;
        check("wall velocity", v.length(), v.is_finite(), "finite (m/s)")?;
        self.s.walls[w].velocity = v;
        self.take_checkpoint();
        Ok(())
    }

    /// Moves wall `w` to pass through `point` (m) at once.
    pub fn set_wall_point(&mut self, w: usize, point: Vec3) -> Result<()> {
        self.check_wall(w)?;
        check("wall point", point.length(), point.is_finite(), "finite (m)")?;
        self.s.walls[w].point = point;
        self.s.needs_rebuild = true;
        self.compute_forces()?;
        self.take_checkpoint();
        Ok(())
    }

    /// Adds a wall (a lid, an intruder's face) and returns its index. Grains must lie on its side.
    pub fn add_wall(&mut self, wall: Wall) -> Result<usize> {
        let w = self.s.walls.len();
        wall.validate(w, self.materials.len())?;
        for i in 0..self.s.particles.len() {
            let d = wall.distance(self.s.particles.x[i]);
            if d < 0.0 {
                return Err(Error::OutsideContainer { grain: i, wall: w, distance: d });
            }
        }
        self.s.wall_ref.push(wall.point);
        self.s.walls.push(wall);
        self.remix();
        if let Err(e) = self.check_time_step(self.config.dt, None) {
            self.s.walls.pop();
            self.s.wall_ref.pop();
            self.remix();
            return Err(e);
        }
        self.s.needs_rebuild = true;
        self.compute_forces()?;
        self.take_checkpoint();
        Ok(w)
    }

    /// Sets the time step (s), checked against the critical step.
    pub fn set_dt(&mut self, dt: Real) -> Result<()> {
        check_positive("dt", dt, "s")?;
        self.check_time_step(dt, None)?;
        self.config.dt = dt;
        self.take_checkpoint();
        Ok(())
    }

    /// Sets gravity (m/s²).
    pub fn set_gravity(&mut self, g: Vec3) {
        self.config.gravity = g;
        self.take_checkpoint();
    }

    /// Switches per-contact force recording on or off (takes effect now).
    pub fn set_record_forces(&mut self, on: bool) {
        self.config.record_forces = on;
        self.s.pairs.ensure_recording(on);
        self.s.wall_pairs.ensure_recording(on);
        if on {
            // Fill the records for the current state without advancing any history.
            let saved = (
                self.s.pairs.hist.clone(),
                self.s.wall_pairs.hist.clone(),
                self.s.particles.force.clone(),
                self.s.particles.torque.clone(),
                self.s.stats,
            );
            let _ = self.forces_pass(0.0, false, false);
            self.s.pairs.hist = saved.0;
            self.s.wall_pairs.hist = saved.1;
            self.s.particles.force = saved.2;
            self.s.particles.torque = saved.3;
            self.s.stats = saved.4;
        }
    }

    /// Switches stage timing on or off.
    pub fn set_timing(&mut self, on: bool) {
        self.config.timing = on;
    }

    /// Adds a grain (pouring). Checked like the grains at set-up: no overlap beyond the allowed
    /// fraction, inside every wall.
    pub fn add_grain(&mut self, x: Vec3, v: Vec3, omega: Vec3, radius: Real, material: u32) -> Result<usize> {
        let n = self.s.particles.len();
        check_grain_count(n + 1)?;
        check_positive(&format!("grain[{n}].radius"), radius, "m")?;
        check(
            &format!("grain[{n}].material"),
            material as f64,
            (material as usize) < self.materials.len(),
            &format!("0 ≤ index < {}", self.materials.len()),
        )?;
        for (w, wall) in self.s.walls.iter().enumerate() {
            let d = wall.distance(x);
            if d < (1.0 - self.config.guard.max_initial_overlap) * radius {
                return Err(Error::OutsideContainer { grain: n, wall: w, distance: d });
            }
        }
        let p = &self.s.particles;
        for j in 0..n {
            let cut = radius + p.radius[j];
            let d2 = (p.x[j] - x).length_squared();
            if d2 < cut * cut {
                let ratio = (cut - d2.sqrt()) / radius.min(p.radius[j]);
                if ratio > self.config.guard.max_initial_overlap {
                    return Err(Error::InitialOverlap {
                        what: format!("grains {j} and {n}"),
                        ratio,
                        limit: self.config.guard.max_initial_overlap,
                    });
                }
            }
        }
        check(&format!("grain[{n}].state"), x.length() + v.length() + omega.length(), true, "finite position and velocities")?;
        self.check_time_step(self.config.dt, Some((material as usize, radius, v.length() + omega.length() * radius)))?;
        let density = self.materials[material as usize].density;
        self.s.particles.push(x, v, omega, radius, density, material);
        // A grain unlike the others ends the uniform-grain skip at once, so that no stage takes
        // the old constants for it before the next rebuild (which derives them from all grains).
        let im = self.s.particles.inv_mass[n];
        if self.uniform.is_some_and(|(r, m)| r.to_bits() != radius.to_bits() || m.to_bits() != im.to_bits()) {
            self.uniform = None;
        }
        if let Some(l) = &mut self.s.ledger {
            // The new grain brings its kinetic and potential energy into the books.
            let p = &self.s.particles;
            let (m, inertia) = (1.0 / p.inv_mass[n], 1.0 / p.inv_inertia[n]);
            l.kinetic_in += 0.5 * m * v.length_squared() + 0.5 * inertia * omega.length_squared();
            l.potential_in += -m * self.config.gravity.dot(x);
        }
        super::push_slack(&mut self.s.x_ref, x.as_vec3());
        self.s.needs_rebuild = true;
        self.remix();
        self.take_checkpoint();
        Ok(n)
    }

    // ----- stepping -----

    /// Advances one time step. On a guard failure the world is rolled back to the state after the
    /// last good step and [`Error::Unstable`] is returned.
    pub fn step(&mut self) -> Result<()> {
        self.step_as(false)
    }

    /// Advances `n` steps, stopping at the first error (the world is then rolled back as by
    /// [`World::step`]). The same results, bit for bit, as `n` calls of `step`: but between two
    /// steps of the run, where no checkpoint falls, each chunk of grains is integrated within the
    /// force pass, as soon as its forces are complete and while it is still in cache (see
    /// [`Fuse`]).
    pub fn run(&mut self, n: u64) -> Result<()> {
        for k in 0..n {
            let fuse = k + 1 < n && self.fusable() && !self.checkpoint_due(self.s.step + 1);
            self.step_as(fuse)?;
        }
        Ok(())
    }

    /// Whether a step may run the next one's first half-kick and drift inside its force pass:
    /// with checkpoints on (a failed guard then rolls back and replays), and without the energy
    /// ledger (its audit reads the state between the pass and the kick).
    fn fusable(&self) -> bool {
        self.config.checkpoint_interval > 0 && self.s.ledger.is_none()
    }

    /// Whether a checkpoint is taken at the start of step `step` + 1.
    fn checkpoint_due(&self, step: u64) -> bool {
        self.config.checkpoint_interval > 0
            && match &self.checkpoint {
                Some(c) => step - c.step >= self.config.checkpoint_interval,
                None => true,
            }
    }

    /// [`World::step`], with `fuse_next` as in [`World::advance`].
    fn step_as(&mut self, fuse_next: bool) -> Result<()> {
        if self.checkpoint_due(self.s.step) {
            debug_assert!(self.pending.is_none(), "a checkpoint between a fused pass and its step");
            self.take_checkpoint();
        }
        let failing = self.s.step + 1;
        match self.advance(fuse_next) {
            Ok(()) => Ok(()),
            Err(reason) => {
                self.rollback_to(failing - 1);
                Err(Error::Unstable { step: failing, reason })
            }
        }
    }

    fn take_checkpoint(&mut self) {
        if self.config.checkpoint_interval > 0 {
            match &mut self.checkpoint {
                Some(c) => (**c).clone_from(&self.s),
                None => self.checkpoint = Some(Box::new(self.s.clone())),
            }
        }
    }

    /// Restores the checkpoint and replays (deterministically) up to `target` steps.
    fn rollback_to(&mut self, target: u64) {
        if let Some(c) = &self.checkpoint {
            self.s.clone_from(c);
            self.pending = None;
            self.par.rebuild(self.s.particles.len(), &self.s.pairs, &self.s.wall_pairs);
            while self.s.step < target {
                if self.advance(false).is_err() {
                    break; // cannot happen: these steps succeeded before
                }
            }
        }
    }

    /// One velocity-Verlet step without rollback. Err carries the guard's reason.
    ///
    /// `fuse_next`: the force pass also runs this step's second half-kick and the next step's
    /// first half-kick and drift, chunk by chunk (see [`Fuse`]); the next `advance` then starts
    /// from what that drift found (`pending`). Only [`World::run`] asks for it, never for its last
    /// step, so between calls the world is always at the end of a whole step.
    fn advance(&mut self, fuse_next: bool) -> std::result::Result<(), String> {
        let dt = self.config.dt;
        let g = self.config.gravity;
        let mut sw = Stopwatch::start(self.config.timing);

        // 1. Half-kick and drift, tracking the largest displacement since the last rebuild
        // (done already, chunk by chunk, when the last pass fused them).
        let p = &mut self.s.particles;
        let half = 0.5 * dt;
        let tangential = self.tangential;
        let kernel = self.kernel;
        let step = KickStep { half, dt, g, tangential, uniform: self.uniform };
        let pending = self.pending.take();
        let zeroed = pending.is_some();
        let (max_disp2, max_step2, max_travel2) = match pending {
            Some(max) => max,
            None => self.par.map_grains(
                p.x.len(),
                (&mut p.x[..], &mut p.v[..], &mut p.omega[..]),
                (&p.force[..], &p.torque[..], &p.inv_mass[..], &p.inv_inertia[..], &p.radius[..], &self.s.x_ref[..]),
                &|m, r| kick_drift((m, r), step, kernel),
                (0.0, 0.0, 0.0),
                &|a: (Real, Real, Real), b: (Real, Real, Real)| (a.0.max(b.0), a.1.max(b.1), a.2.max(b.2)),
            ),
        };
        let travel_limit = self.config.guard.max_travel_ratio;
        if max_travel2 > travel_limit * travel_limit || !max_travel2.is_finite() {
            let i = (0..p.x.len())
                .max_by(|&a, &b| {
                    let ra = (dt * p.v[a]).length() / p.radius[a];
                    let rb = (dt * p.v[b]).length() / p.radius[b];
                    ra.total_cmp(&rb)
                })
                .unwrap_or(0);
            return Err(format!(
                "grain {i} travelled {:.3} of its radius in one step (guard limit {travel_limit}): \
                                contacts could be missed",
                (dt * p.v[i]).length() / p.radius[i]
            ));
        }
        let mut wall_disp: Real = 0.0;
        for (w, wall) in self.s.walls.iter_mut().enumerate() {
            if let Some(servo) = wall.servo {
                let err = ((servo.target_force - wall.push()) / servo.target_force).clamp(-1.0, 1.0);
                wall.velocity = servo.max_speed * err * wall.normal;
            }
            if wall.velocity != Vec3::ZERO {
                wall.point += dt * wall.velocity;
            }
            wall_disp = wall_disp.max((wall.point - self.s.wall_ref[w]).dot(wall.normal).abs());
        }
        let step_travel = max_step2.sqrt() / self.skin;
        if step_travel > self.s.stats.max_step_travel_per_skin {
            self.s.stats.max_step_travel_per_skin = step_travel;
        }
        self.timers.integration += sw.lap();

        // 2. Neighbours, only when the skin is used up.
        if self.s.needs_rebuild || max_disp2.sqrt() + self.s.x_ref_err + wall_disp > 0.5 * self.skin || !self.config.skips.rebuild_on_skin {
            self.rebuild();
            self.timers.neighbours += sw.lap();
        }

        // 3–4. Forces, then the guard (and, when the ledger is on, its audit of the same step).
        if let Some(l) = &mut self.s.ledger {
            l.pair_hist.clone_from(&self.s.pairs.hist);
            l.wall_hist.clone_from(&self.s.wall_pairs.hist);
        }
        let drifted = self.forces_pass(dt, fuse_next, zeroed)?;
        if self.s.ledger.is_some() {
            self.audit(dt);
        }
        if let Some(d) = drifted {
            // 5. and the next step's 1. ran in the pass.
            self.s.time += dt;
            self.s.step += 1;
            if !d.finite {
                let p = &self.s.particles;
                let i = (0..p.x.len()).find(|&i| !p.v[i].is_finite() || !p.omega[i].is_finite()).unwrap_or(0);
                return Err(format!("grain {i} reached a non-finite velocity"));
            }
            self.pending = Some(d.max);
            return Ok(());
        }

        // 5. Second half-kick.
        let mut sw = Stopwatch::start(self.config.timing);
        let p = &mut self.s.particles;
        let tangential = self.tangential;
        let kernel = self.kernel;
        let step = KickStep { half, dt, g, tangential, uniform: self.uniform };
        let finite = self.par.map_grains(
            p.x.len(),
            (&mut p.v[..], &mut p.omega[..]),
            (&p.force[..], &p.torque[..], &p.inv_mass[..], &p.inv_inertia[..]),
            &|m, r| kick((m, r), step, kernel),
            true,
            &|a: bool, b: bool| a & b,
        );
        self.s.time += dt;
        self.s.step += 1;
        self.timers.integration += sw.lap();
        if !finite {
            let i = (0..p.x.len()).find(|&i| !p.v[i].is_finite() || !p.omega[i].is_finite()).unwrap_or(0);
            return Err(format!("grain {i} reached a non-finite velocity"));
        }
        if self.s.ledger.is_some() {
            self.audit_finish(dt);
        }
        Ok(())
    }

    /// Evaluates every contact (advancing histories by `dt`) and applies the overlap guard. With
    /// `fuse`, each chunk of grains is also integrated once its forces are complete (see [`Fuse`]),
    /// and what the drift found is returned. `zeroed`: the forces and torques are zero already
    /// (the last pass fused).
    fn forces_pass(&mut self, dt: Real, fuse: bool, zeroed: bool) -> std::result::Result<Option<Drifted>, String> {
        let timing = self.config.timing;
        let mut sw = Stopwatch::start(timing);
        let model = self.config.model;
        let record = self.config.record_forces;
        let tangential = self.tangential;
        let nm = self.materials.len();
        let s = &mut self.s;
        let p = &mut s.particles;
        if self.par.stale(p.len(), &s.pairs, &s.wall_pairs) {
            self.par.rebuild(p.len(), &s.pairs, &s.wall_pairs);
        }
        if !self.par.active() && !zeroed {
            for f in p.force.iter_mut() {
                *f = Vec3A::ZERO;
            }
            for t in p.torque.iter_mut() {
                *t = Vec3A::ZERO;
            }
        }
        let mut worst = (0.0, 0usize, 0usize, false);

        let pairs = &mut s.pairs;
        let n = p.x.len();
        let fuse = fuse.then_some(Fuse {
            step: KickStep { half: 0.5 * dt, dt, g: self.config.gravity, tangential, uniform: self.uniform },
            kernel: self.kernel,
            inv_mass: &p.inv_mass,
            inv_inertia: &p.inv_inertia,
            radius: &p.radius,
            x_ref: &s.x_ref,
        });
        let kin = Kin {
            x: GrainField::new(&mut p.x),
            v: GrainField::new(&mut p.v),
            omega: GrainField::new(&mut p.omega),
            radius: &p.radius,
            inv_mass: &p.inv_mass,
            material: &p.material,
        };
        let law = Law {
            params: &self.pair_params,
            nm,
            model: &model,
            dt,
            tangential,
            skip_frictionless: self.config.skips.frictionless_tangential,
            uniform: self.uniform,
            prefetch: n >= PREFETCH_MIN_GRAINS,
            kernel: self.kernel,
        };
        let wp = &mut s.wall_pairs;
        let blocks = kin.x.len().div_ceil(WALL_BLOCK);
        super::clear_for(&mut self.wall_sums, s.walls.len() * blocks);
        self.wall_sums.resize(s.walls.len() * blocks, WallSum::default());
        let wall_out = WallOut {
            hist: wp.hist.as_mut_ptr(),
            rec_force: wp.force.as_mut_ptr(),
            rec_normal: wp.normal.as_mut_ptr(),
            record: record && wp.force.len() == wp.a.len(),
            sums: self.wall_sums.as_mut_ptr(),
            blocks,
        };
        let walls = WallJob { walls: &s.walls, params: &self.wall_params, list: (&wp.a, &wp.b), out: wall_out };
        let (stats, wall_stats, drifted, part0) = if self.par.active() {
            self.par.pair_pass(&kin, &law, pairs, &mut p.force, &mut p.torque, record, walls, fuse.as_ref(), zeroed, timing)
        } else {
            let np = pairs.a.len();
            let out = RangeOut {
                force: &mut p.force,
                torque: &mut p.torque,
                hist: &mut pairs.hist,
                rec_force: if record { &mut pairs.force[..] } else { &mut [] },
                rec_normal: if record { &mut pairs.normal[..] } else { &mut [] },
            };
            let nw = walls.list.0.len() as u32;
            // SAFETY: one pass over the whole list and every block; `wall_out` points into the
            // wall list's history and records and into `wall_sums`, all alive and sized; one
            // thread, and `kin` was made with `GrainField::new`.
            let (st, ws, dr, tm) = unsafe {
                range_pass(&kin, &law, (&pairs.a, &pairs.b), (0, n, 0, np), out, &[], np, walls, &[(0, nw)], fuse.as_ref(), timing)
            };
            self.timers.contacts += tm.contacts;
            self.timers.walls += tm.walls;
            self.timers.integration += tm.integration;
            sw.lap();
            (st, ws, dr, PassTimes::default())
        };
        let contacts = stats.contacts;
        let mut sliding = stats.sliding;
        if stats.worst.0 > worst.0 {
            worst = (stats.worst.0, stats.worst.1, stats.worst.2, false);
        }
        if self.par.active() {
            // One job ran the pairs, the walls and the integration: their shares are part 0's.
            let lap = sw.lap();
            self.timers.contacts += (lap - part0.walls - part0.integration).max(0.0);
            self.timers.walls += part0.walls;
            self.timers.integration += part0.integration;
        }

        // The walls' totals: their blocks' sums, in block order.
        for (w, wall) in s.walls.iter_mut().enumerate() {
            let (mut f, mut fnn, mut ft) = (Vec3::ZERO, 0.0, 0.0);
            for b in &self.wall_sums[w * blocks..(w + 1) * blocks] {
                f += b.force;
                fnn += b.normal;
                ft += b.tangential;
            }
            wall.force = f;
            wall.normal_force_sum = fnn;
            wall.tangential_force_sum = ft;
        }
        let wall_contacts = wall_stats.contacts;
        sliding += wall_stats.sliding;
        if wall_stats.worst.0 > worst.0 {
            worst = (wall_stats.worst.0, wall_stats.worst.2, wall_stats.worst.3, true);
        }
        s.stats.contacts = contacts;
        s.stats.wall_contacts = wall_contacts;
        s.stats.sliding = sliding;
        s.stats.max_overlap_ratio = worst.0;
        self.timers.walls += sw.lap();

        if worst.0 > self.config.guard.max_overlap_ratio {
            let what = if worst.3 {
                format!("grain {} overlaps wall {} by {:.4} of its radius", worst.1, worst.2, worst.0)
            } else {
                format!("grains {} and {} overlap by {:.4} of the smaller radius", worst.1, worst.2, worst.0)
            };
            return Err(format!("{what} (guard limit {})", self.config.guard.max_overlap_ratio));
        }
        Ok(fuse.is_some().then_some(drifted))
    }

    /// Computes the forces of the current state without advancing histories (used at set-up and
    /// after an instantaneous change); errors if the state trips the overlap guard.
    fn compute_forces(&mut self) -> Result<()> {
        if self.s.needs_rebuild {
            self.rebuild();
        }
        let step = self.s.step;
        self.forces_pass(0.0, false, false).map(|_| ()).map_err(|reason| Error::Unstable { step, reason })
    }

    fn rebuild(&mut self) {
        let record = self.config.record_forces;
        let s = &mut self.s;
        self.grid.build_pairs(&s.particles.x, &s.particles.radius, self.skin, &mut s.pairs, record);
        build_wall_pairs(&s.particles.x, &s.particles.radius, &s.walls, self.skin, &mut s.wall_pairs, record);
        super::clear_for(&mut s.x_ref, s.particles.len());
        s.x_ref.extend(s.particles.x.iter().map(|x| x.as_vec3()));
        // f32 rounds a coordinate by at most half an ulp: |x| · ε/2 per axis.
        let reach = s.particles.x.iter().fold(0.0, |m: Real, x| m.max(x.abs().max_element()));
        s.x_ref_err = reach * f32::EPSILON as Real;
        s.wall_ref.clear();
        s.wall_ref.extend(s.walls.iter().map(|w| w.point));
        s.needs_rebuild = false;
        s.stats.rebuilds += 1;
        let p = &s.particles;
        let same = |r: Real, im: Real| {
            p.radius.iter().all(|&x| x.to_bits() == r.to_bits()) && p.inv_mass.iter().all(|&x| x.to_bits() == im.to_bits())
        };
        self.uniform = match (p.radius.first(), p.inv_mass.first()) {
            (Some(&r), Some(&im)) if self.config.skips.uniform_grains && same(r, im) => Some((r, im)),
            _ => None,
        };
        self.par.rebuild(s.particles.len(), &s.pairs, &s.wall_pairs);
    }

    /// Re-mixes the pair tables after a material or friction change.
    fn remix(&mut self) {
        let nm = self.materials.len();
        let model = self.config.model;
        self.pair_params.clear();
        for a in 0..nm {
            for b in 0..nm {
                let (ma, mb) = (&self.materials[a], &self.materials[b]);
                self.pair_params.push(PairParams::mix(ma, Some(mb), ma.friction.min(mb.friction), &model));
            }
        }
        self.wall_params.clear();
        for wall in &self.s.walls {
            for a in 0..nm {
                let wm = wall.material.map(|k| &self.materials[k as usize]);
                self.wall_params.push(PairParams::mix(&self.materials[a], wm, wall.friction, &model));
            }
        }
        let used: Vec<bool> = (0..nm).map(|m| self.s.particles.material.contains(&(m as u32))).collect();
        self.tangential = (0..nm).any(|m| used[m] && self.materials[m].friction > 0.0)
            || self.s.walls.iter().any(|w| w.friction > 0.0)
            || !self.config.skips.frictionless_tangential;
    }

    fn check_container(&self) -> Result<()> {
        let p = &self.s.particles;
        for (w, wall) in self.s.walls.iter().enumerate() {
            for i in 0..p.len() {
                let d = wall.distance(p.x[i]);
                if d < 0.0 {
                    return Err(Error::OutsideContainer { grain: i, wall: w, distance: d });
                }
            }
        }
        Ok(())
    }

    fn check_initial_overlaps(&self) -> Result<()> {
        let p = &self.s.particles;
        let limit = self.config.guard.max_initial_overlap;
        for k in 0..self.s.pairs.len() {
            let (i, j) = (self.s.pairs.a[k] as usize, self.s.pairs.b[k] as usize);
            let delta = p.radius[i] + p.radius[j] - (p.x[i] - p.x[j]).length();
            let ratio = delta / p.radius[i].min(p.radius[j]);
            if ratio > limit {
                return Err(Error::InitialOverlap { what: format!("grains {i} and {j}"), ratio, limit });
            }
        }
        for k in 0..self.s.wall_pairs.len() {
            let (w, i) = (self.s.wall_pairs.a[k] as usize, self.s.wall_pairs.b[k] as usize);
            let ratio = (p.radius[i] - self.s.walls[w].distance(p.x[i])) / p.radius[i];
            if ratio > limit {
                return Err(Error::InitialOverlap { what: format!("grain {i} and wall {w}"), ratio, limit });
            }
        }
        Ok(())
    }

    /// Switches the energy ledger on (from the current state) or off. Off by default: it re-runs
    /// the contact law once more per contact and step.
    pub fn set_energy_ledger(&mut self, on: bool) {
        self.s.ledger = None;
        if !on {
            return;
        }
        let mut l = EnergyLedger::default();
        l.pair_hist.clone_from(&self.s.pairs.hist);
        l.wall_hist.clone_from(&self.s.wall_pairs.hist);
        self.s.ledger = Some(Box::new(l));
        // The tangential spring energy now: the law evaluated with Δt = 0 on copies of the histories.
        self.audit(0.0);
        let tangential = self.s.ledger.as_ref().map_or(0.0, |l| l.tangential_elastic);
        let (kinetic_in, potential_in, hertz) = (self.s.particles.kinetic_energy(), self.potential_energy(), self.elastic_energy());
        self.s.ledger = Some(Box::new(EnergyLedger {
            kinetic_in,
            potential_in,
            elastic_in: hertz + tangential,
            tangential_elastic: tangential,
            ..Default::default()
        }));
    }

    /// The energy ledger, when on.
    pub fn energy_ledger(&self) -> Option<&EnergyLedger> {
        self.s.ledger.as_deref()
    }

    /// Closes the books of the ledger (None when it is off).
    pub fn energy_balance(&self) -> Option<EnergyBalance> {
        let l = self.s.ledger.as_deref()?;
        let gravity_work = l.potential_in - self.potential_energy();
        let kinetic_change = self.s.particles.kinetic_energy() - l.kinetic_in;
        let elastic_change = self.elastic_energy() + l.tangential_elastic - l.elastic_in;
        let dissipated = l.normal_damping + l.tangential_damping + l.slip + l.rotation;
        Some(EnergyBalance {
            gravity_work,
            wall_work: l.wall_work,
            stiffness_work: l.stiffness_work,
            kinetic_change,
            elastic_change,
            dissipated,
            residual: gravity_work + l.wall_work + l.stiffness_work - kinetic_change - elastic_change - dissipated,
        })
    }

    /// Re-evaluates this step's contacts from the histories saved before the force pass and books
    /// their dissipation, the walls' work and the tangential spring energy.
    fn audit(&mut self, dt: Real) {
        let Some(mut ledger) = self.s.ledger.take() else { return };
        let model = self.config.model;
        let nm = self.materials.len();
        let tangential = self.tangential;
        let p = &self.s.particles;
        let kin = Kin::read(p);
        let law = Law {
            params: &self.pair_params,
            nm,
            model: &model,
            dt,
            tangential,
            skip_frictionless: self.config.skips.frictionless_tangential,
            uniform: self.uniform,
            prefetch: p.len() >= PREFETCH_MIN_GRAINS,
            kernel: self.kernel,
        };
        // The forces of the previous step got their second half-kick in this step's kick-drift.
        let mut pending = std::mem::take(&mut ledger.pending);
        for w in &mut pending {
            let u = w.velocity(p);
            w.book(&mut ledger, u, 0.5 * dt);
        }
        pending.clear();
        let tangential_before = ledger.tangential_elastic;
        ledger.tangential_elastic = 0.0;
        let mut pair_hist = std::mem::take(&mut ledger.pair_hist);
        let mut wall_hist = std::mem::take(&mut ledger.wall_hist);
        let incremental = model.tangential_history == TangentialHistory::Force;
        {
            let mut audit = Audit { ledger: &mut ledger, incremental, last: None, spring_change: 0.0 };
            let pairs = &self.s.pairs;
            for k in 0..pairs.a.len() {
                let (i, j) = (pairs.a[k], pairs.b[k]);
                let gi = kin.grain(i as usize);
                if let Some(o) = eval_pair_observed(&kin, &law, &gi, j as usize, &mut pair_hist[k], &mut audit) {
                    let (f_d, f_t, sliding) = audit.last.take().unwrap_or_default();
                    let (xi, xj) = (p.x[i as usize], p.x[j as usize]);
                    let (ri, rj) = (p.radius[i as usize], p.radius[j as usize]);
                    let dist = (xi - xj).length();
                    let (di, dj) = contact_arms(dist, 1.0 / dist, ri, rj);
                    let mut w = PendingWork {
                        i,
                        j,
                        wall: false,
                        sliding,
                        n: (xi - xj) / dist,
                        di,
                        dj,
                        f_d,
                        f_t,
                        force: o.force,
                        ..Default::default()
                    };
                    w.u = w.velocity(p);
                    pending.push(w);
                }
            }
            let wp = &self.s.wall_pairs;
            for k in 0..wp.a.len() {
                let (w, i) = (wp.a[k] as usize, wp.b[k] as usize);
                let wall = &self.s.walls[w];
                let pp = &self.wall_params[w * nm + p.material[i] as usize];
                if let Some((c, dist, _)) = eval_wall(wall, i, &kin, pp, &model, dt, &mut wall_hist[k], law.tangent_for(pp), &mut audit) {
                    let (f_d, f_t, sliding) = audit.last.take().unwrap_or_default();
                    let mut w = PendingWork {
                        i: i as u32,
                        j: w as u32,
                        wall: true,
                        sliding,
                        n: wall.normal,
                        di: dist,
                        v_wall: wall.velocity,
                        f_d,
                        f_t,
                        force: c.force,
                        ..Default::default()
                    };
                    w.u = w.velocity(p);
                    pending.push(w);
                }
            }
            // Spring energy that appeared without work: the springs' energy now against last
            // step's, less what this step's slip, dashpot and rotation changed at today's k_t.
            let spring_change = audit.spring_change;
            if dt > 0.0 {
                audit.ledger.stiffness_work += audit.ledger.tangential_elastic - tangential_before - spring_change;
            }
        }
        ledger.pending = pending;
        debug_assert!(
            dt == 0.0 || (pair_hist == self.s.pairs.hist && wall_hist == self.s.wall_pairs.hist),
            "the audit re-ran the same law"
        );
        ledger.pair_hist = pair_hist;
        ledger.wall_hist = wall_hist;
        self.s.ledger = Some(ledger);
    }

    /// Books the first half-kick of this step's contact forces (v_{n+1/2} → v_{n+1}).
    fn audit_finish(&mut self, dt: Real) {
        let Some(ledger) = self.s.ledger.as_deref_mut() else { return };
        let mut pending = std::mem::take(&mut ledger.pending);
        for w in &mut pending {
            let u = w.velocity(&self.s.particles);
            w.book(ledger, u, 0.5 * dt);
        }
        ledger.pending = pending;
    }

    /// Elastic energy stored in all Hertz contacts, Σ (2/5) k_n δ^{5/2} (J).
    pub fn elastic_energy(&self) -> Real {
        let p = &self.s.particles;
        let mut e = 0.0;
        for k in 0..self.s.pairs.len() {
            let (i, j) = (self.s.pairs.a[k] as usize, self.s.pairs.b[k] as usize);
            let rs = p.radius[i] + p.radius[j];
            let delta = rs - (p.x[i] - p.x[j]).length();
            if delta > 0.0 {
                e += hertz_energy(self.pair_params(p.material[i], p.material[j]), p.radius[i] * p.radius[j] / rs, delta);
            }
        }
        for k in 0..self.s.wall_pairs.len() {
            let (w, i) = (self.s.wall_pairs.a[k] as usize, self.s.wall_pairs.b[k] as usize);
            let delta = p.radius[i] - self.s.walls[w].distance(p.x[i]);
            if delta > 0.0 {
                e += hertz_energy(self.wall_params(w, p.material[i]), p.radius[i], delta);
            }
        }
        e
    }

    /// Gravitational potential energy Σ −m g·x (J).
    pub fn potential_energy(&self) -> Real {
        let p = &self.s.particles;
        (0..p.len()).map(|i| -self.config.gravity.dot(p.x[i]) / p.inv_mass[i]).sum()
    }

    /// A hash of positions, velocities and spins (bit patterns), for golden-hash tests.
    pub fn state_hash(&self) -> u64 {
        let p = &self.s.particles;
        crate::math::hash_reals(p.x.iter().chain(&p.v).chain(&p.omega).flat_map(|v| [v.x, v.y, v.z]))
    }
}

/// The larger of `acc` and `x`, ignoring a NaN `x`: `f64::max(acc, x)` for an `acc` that is
/// never NaN (the integration's running maxima start at 0), in one compare.
#[inline(always)]
fn max_of(acc: Real, x: Real) -> Real {
    if x > acc { x } else { acc }
}

/// A slice of grains as the first half-kick and drift see it: x, v, ω (changed), then f, τ, 1/m,
/// 1/I, R and the positions at the last rebuild (read).
type DriftGrains<'a> =
    ((&'a mut [Vec3], &'a mut [Vec3], &'a mut [Vec3]), (&'a [Vec3A], &'a [Vec3A], &'a [Real], &'a [Real], &'a [Real], &'a [glam::Vec3]));

/// A slice of grains as the second half-kick sees it: v, ω (changed), then f, τ, 1/m, 1/I (read).
type KickGrains<'a> = ((&'a mut [Vec3], &'a mut [Vec3]), (&'a [Vec3A], &'a [Vec3A], &'a [Real], &'a [Real]));

/// The constants of the kicks and the drift.
#[derive(Clone, Copy)]
struct KickStep {
    /// ½Δt (s).
    half: Real,
    /// Δt (s).
    dt: Real,
    /// Gravity (m/s²).
    g: Vec3,
    /// Whether spins are integrated (any friction).
    tangential: bool,
    /// The grains' common radius and 1/mass, if they have one (see [`Skips::uniform_grains`] and
    /// [`World::uniform_grains`]): the loops then take them
    /// as constants, and the largest step over radius² is the largest step over R², one
    /// division instead of one per grain (dividing by a positive constant keeps the order, so
    /// the maximum of the quotients is the quotient of the maximum: the same bits).
    uniform: Option<(Real, Real)>,
}

/// First half-kick and drift of a slice of grains; returns the largest squared displacement since
/// the last rebuild, squared step, and squared step over radius².
///
/// Runs [`kick_drift_grains`] compiled for AVX2 where the processor has it (see [`Kernel`]): the
/// same scalar operations either way (no fused multiply–add), so the same bits.
#[inline]
fn kick_drift(grains: DriftGrains, step: KickStep, kernel: Kernel) -> (Real, Real, Real) {
    match kernel {
        // SAFETY: `for_cpu` found AVX2 (AVX-512 implies it).
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512vl { .. } | Kernel::Avx2 { .. } => unsafe { kick_drift_avx2(grains, step) },
        Kernel::Baseline => kick_drift_grains(grains, step),
    }
}

/// Second half-kick of a slice of grains; returns whether every velocity stayed finite. Compiled
/// for AVX2 where the processor has it, as [`kick_drift`].
#[inline]
fn kick(grains: KickGrains, step: KickStep, kernel: Kernel) -> bool {
    match kernel {
        // SAFETY: `for_cpu` found AVX2 (AVX-512 implies it).
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512vl { .. } | Kernel::Avx2 { .. } => unsafe { kick_avx2(grains, step) },
        Kernel::Baseline => kick_grains(grains, step),
    }
}

/// The fused integration of a slice of grains ([`Fuse`]): [`kick`], then [`kick_drift`], in one
/// sweep. Returns whether the kick's velocities stayed finite, and the drift's maxima. Compiled
/// for AVX2 where the processor has it, as [`kick_drift`].
#[inline]
fn kick_kick_drift(grains: DriftGrains, step: KickStep, kernel: Kernel) -> (bool, (Real, Real, Real)) {
    match kernel {
        // SAFETY: `for_cpu` found AVX2 (AVX-512 implies it).
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512vl { .. } | Kernel::Avx2 { .. } => unsafe { kick_kick_drift_avx2(grains, step) },
        Kernel::Baseline => kick_kick_drift_grains(grains, step),
    }
}

/// Compiles the function `$body` for AVX2 as `$name` (the caller checks for AVX2 at run time, see
/// [`Kernel`]): the same operations, no FMA, so the same bits.
macro_rules! avx2 {
    ($name:ident, $body:ident($($arg:ident: $ty:ty),*) -> $ret:ty) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        unsafe fn $name($($arg: $ty),*) -> $ret {
            $body($($arg),*)
        }
    };
}
avx2!(kick_drift_avx2, kick_drift_grains(grains: DriftGrains, step: KickStep) -> (Real, Real, Real));
avx2!(kick_avx2, kick_grains(grains: KickGrains, step: KickStep) -> bool);
avx2!(kick_kick_drift_avx2, kick_kick_drift_grains(grains: DriftGrains, step: KickStep) -> (bool, (Real, Real, Real)));

/// The loop of [`kick_drift`]: v += ½Δt (f/m + g), x += Δt v, ω += ½Δt τ/I (velocity Verlet).
#[inline(always)]
fn kick_drift_grains(grains: DriftGrains, step: KickStep) -> (Real, Real, Real) {
    match step.uniform {
        Some(u) => kick_drift_loop::<false, true>(grains, step, u).1,
        None => kick_drift_loop::<false, false>(grains, step, (0.0, 0.0)).1,
    }
}

/// The loops of [`kick_drift_grains`] and, with `TWICE`, of [`kick_kick_drift`]: each grain's
/// [`kick_grains`] first, then its [`kick_drift_grains`]. Both kicks add the same increment
/// ½Δt (f/m + g) (and ½Δt τ/I), so it is computed once and added twice: the same operations on the
/// same values, so the same bits as the two loops. Returns whether the first kick's velocities
/// stayed finite (`true` without `TWICE`) and the drift's maxima.
#[inline(always)]
fn kick_drift_loop<const TWICE: bool, const UNIFORM: bool>(
    ((x, v, w), (f, t, im, ii, r, x_ref)): DriftGrains,
    KickStep { half, dt, g, tangential, .. }: KickStep,
    (r_u, im_u): (Real, Real),
) -> (bool, (Real, Real, Real)) {
    let mut finite = true;
    let (mut disp2, mut step2, mut travel2): (Real, Real, Real) = (0.0, 0.0, 0.0);
    let n = x.len();
    let (v, f, im, r, x_ref) = (&mut v[..n], &f[..n], &im[..n], &r[..n], &x_ref[..n]);
    for (((((x, v), f), im), r), xr) in x.iter_mut().zip(v.iter_mut()).zip(f).zip(im).zip(r).zip(x_ref) {
        let dv = half * (f.get() * if UNIFORM { im_u } else { *im } + g);
        let mut vi = *v + dv;
        if TWICE {
            finite &= vi.is_finite();
            vi += dv;
        }
        *v = vi;
        let dx = dt * vi;
        let l2 = dx.length_squared();
        step2 = max_of(step2, l2);
        if !UNIFORM {
            travel2 = max_of(travel2, l2 / (r * r));
        }
        let xi = *x + dx;
        *x = xi;
        disp2 = max_of(disp2, (xi - xr.as_dvec3()).length_squared());
    }
    if UNIFORM && n > 0 {
        travel2 = max_of(travel2, step2 / (r_u * r_u));
    }
    if tangential {
        let (t, ii) = (&t[..w.len()], &ii[..w.len()]);
        for ((w, t), ii) in w.iter_mut().zip(t).zip(ii) {
            let dw = half * t.get() * *ii;
            let mut wi = *w + dw;
            if TWICE {
                finite &= wi.is_finite();
                wi += dw;
            }
            *w = wi;
        }
    }
    (finite, (disp2, step2, travel2))
}

/// [`kick_drift_loop`] with both kicks.
#[inline(always)]
fn kick_kick_drift_grains(grains: DriftGrains, step: KickStep) -> (bool, (Real, Real, Real)) {
    match step.uniform {
        Some(u) => kick_drift_loop::<true, true>(grains, step, u),
        None => kick_drift_loop::<true, false>(grains, step, (0.0, 0.0)),
    }
}

/// The loop of [`kick`]: v += ½Δt (f/m + g), ω += ½Δt τ/I.
#[inline(always)]
fn kick_grains(((v, w), (f, t, im, ii)): KickGrains, KickStep { half, g, tangential, .. }: KickStep) -> bool {
    let mut finite = true;
    let (f, im) = (&f[..v.len()], &im[..v.len()]);
    for ((v, f), im) in v.iter_mut().zip(f).zip(im) {
        let vi = *v + half * (f.get() * *im + g);
        finite &= vi.is_finite();
        *v = vi;
    }
    if tangential {
        let (t, ii) = (&t[..w.len()], &ii[..w.len()]);
        for ((w, t), ii) in w.iter_mut().zip(t).zip(ii) {
            let wi = *w + half * t.get() * *ii;
            finite &= wi.is_finite();
            *w = wi;
        }
    }
    finite
}

/// Slices that can be cut into chunks at the same positions.
pub(crate) trait Chunks: Sized {
    /// Splits at `mid`.
    #[cfg_attr(not(all(feature = "parallel", not(target_arch = "wasm32"))), allow(dead_code))]
    fn split(self, mid: usize) -> (Self, Self);
}

impl<T> Chunks for &mut [T] {
    fn split(self, mid: usize) -> (Self, Self) {
        self.split_at_mut(mid)
    }
}

impl<T> Chunks for &[T] {
    fn split(self, mid: usize) -> (Self, Self) {
        self.split_at(mid)
    }
}

macro_rules! tuple_chunks {
    ($($t:ident $i:tt),+) => {
        impl<$($t: Chunks),+> Chunks for ($($t,)+) {
            fn split(self, mid: usize) -> (Self, Self) {
                let parts = ($(self.$i.split(mid),)+);
                (($(parts.$i.0,)+), ($(parts.$i.1,)+))
            }
        }
    };
}
tuple_chunks!(A 0, B 1);
tuple_chunks!(A 0, B 1, C 2);
tuple_chunks!(A 0, B 1, C 2, D 3);
tuple_chunks!(A 0, B 1, C 2, D 3, E 4, F 5);

/// A grain field that every thread of a pass reads and that the thread owning a range of grains
/// writes, in the fused integration, once no other thread reads that range any more (see
/// [`Fuse`]). A raw view: a shared slice would promise that nothing writes the field while the
/// pass lives.
#[derive(Clone, Copy)]
pub(crate) struct GrainField<'a, T> {
    ptr: *mut T,
    len: usize,
    _life: std::marker::PhantomData<&'a mut [T]>,
}

// SAFETY: a field is read by many threads and written only through `range_mut`, whose callers
// own the range written and order their writes after every other thread's reads of it.
unsafe impl<T: Send + Sync> Send for GrainField<'_, T> {}
unsafe impl<T: Send + Sync> Sync for GrainField<'_, T> {}

impl<'a, T> GrainField<'a, T> {
    /// A field the pass may write (through [`GrainField::range_mut`]).
    fn new(s: &'a mut [T]) -> Self {
        GrainField { ptr: s.as_mut_ptr(), len: s.len(), _life: std::marker::PhantomData }
    }
    /// A field the pass only reads: `range_mut` must never be called on it.
    fn read(s: &'a [T]) -> Self {
        GrainField { ptr: s.as_ptr() as *mut T, len: s.len(), _life: std::marker::PhantomData }
    }
    #[inline(always)]
    fn len(&self) -> usize {
        self.len
    }
    #[inline(always)]
    fn as_ptr(&self) -> *const T {
        self.ptr
    }
    /// # Safety
    /// `i` is below the length, and no thread writes element i meanwhile.
    #[inline(always)]
    unsafe fn get_unchecked(&self, i: usize) -> &T {
        // SAFETY: the caller's.
        unsafe { &*self.ptr.add(i) }
    }
    /// Elements [lo, hi) to write.
    ///
    /// # Safety
    /// The field was made by [`GrainField::new`], lo ≤ hi ≤ len, and while the slice lives no
    /// other reference to these elements is used, by this thread or another.
    #[inline(always)]
    unsafe fn range_mut(&self, lo: usize, hi: usize) -> &'a mut [T] {
        debug_assert!(lo <= hi && hi <= self.len);
        // SAFETY: the caller's.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(lo), hi - lo) }
    }
}

impl<T> std::ops::Index<usize> for GrainField<'_, T> {
    type Output = T;
    #[inline(always)]
    fn index(&self, i: usize) -> &T {
        assert!(i < self.len, "grain {i} of {}", self.len);
        // SAFETY: in bounds; writes to a field happen only through `range_mut`, on a range no
        // other thread reads meanwhile.
        unsafe { &*self.ptr.add(i) }
    }
}

/// Grain data of a force pass: positions, velocities and spins as [`GrainField`]s (written only
/// by the fused integration), the rest read-only.
pub(crate) struct Kin<'a> {
    x: GrainField<'a, Vec3>,
    v: GrainField<'a, Vec3>,
    omega: GrainField<'a, Vec3>,
    radius: &'a [Real],
    inv_mass: &'a [Real],
    material: &'a [u32],
}

/// The contact law's inputs shared by all pairs of a pass.
#[derive(Clone, Copy)]
pub(crate) struct Law<'a> {
    params: &'a [PairParams],
    nm: usize,
    model: &'a ContactModel,
    dt: Real,
    tangential: bool,
    skip_frictionless: bool,
    /// The grains' common radius and 1/mass, if they have one (see [`Skips::uniform_grains`]).
    uniform: Option<(Real, Real)>,
    /// Whether the pair pass prefetches its second grains (see [`PREFETCH_MIN_GRAINS`]).
    prefetch: bool,
    /// The compilation of the passes that runs; same results whichever.
    kernel: Kernel,
}

impl Law<'_> {
    /// Whether a pair of type `pp` has a tangential part.
    #[inline(always)]
    fn tangent_for(&self, pp: &PairParams) -> bool {
        self.tangential && (pp.friction > 0.0 || !self.skip_frictionless)
    }
}

/// One grain pair's contribution: force on i (j gets −force) and the torques −d n × f_t.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct PairOut {
    force: Vec3,
    ti: Vec3,
    /// Read only for pairs evaluated ahead of their j's range (threads).
    #[cfg_attr(not(all(feature = "parallel", not(target_arch = "wasm32"))), allow(dead_code))]
    tj: Vec3,
    normal: Real,
    ratio: Real,
    sliding: bool,
}

/// The first grain of a pair, loaded once for all its pairs (the list is sorted by i).
#[derive(Clone, Copy)]
pub(crate) struct Grain {
    x: Vec3,
    v: Vec3,
    omega: Vec3,
    r: Real,
    inv_mass: Real,
    material: usize,
}

impl<'a> Kin<'a> {
    /// A pass that only reads the grains.
    fn read(p: &'a Particles) -> Kin<'a> {
        Kin {
            x: GrainField::read(&p.x),
            v: GrainField::read(&p.v),
            omega: GrainField::read(&p.omega),
            radius: &p.radius,
            inv_mass: &p.inv_mass,
            material: &p.material,
        }
    }

    /// Pairs (vi[l], vj[l]) as lanes, loaded by `G`.
    ///
    /// With `UNIFORM`, every grain's radius and 1/mass are `uniform` (not loaded).
    ///
    /// # Safety
    /// Every index is a grain id (below the grain count, which is below 2³¹ / 3).
    #[inline(always)]
    unsafe fn lanes_at<L: Wide, G: Gather<L>, const UNIFORM: bool>(&self, vi: G::I, vj: G::I, uniform: (Real, Real)) -> PairInput<L> {
        let (x, v, w) = (self.x.as_ptr(), self.v.as_ptr(), self.omega.as_ptr());
        // SAFETY: the caller's; every field slice has the grain count's length.
        unsafe {
            let (ri, rj, imi, imj) = if UNIFORM {
                let (r, im) = (L::splat(uniform.0), L::splat(uniform.1));
                (r, r, im, im)
            } else {
                let (r, im) = (self.radius.as_ptr(), self.inv_mass.as_ptr());
                (G::gather(r, vi), G::gather(r, vj), G::gather(im, vi), G::gather(im, vj))
            };
            PairInput {
                d: G::gather_diff(x, vi, vj),
                dv: G::gather_diff(v, vi, vj),
                wi: G::gather_vec(w, vi),
                wj: G::gather_vec(w, vj),
                ri,
                rj,
                imi,
                imj,
            }
        }
    }
    #[inline(always)]
    fn grain(&self, i: usize) -> Grain {
        Grain {
            x: self.x[i],
            v: self.v[i],
            omega: self.omega[i],
            r: self.radius[i],
            inv_mass: self.inv_mass[i],
            material: self.material[i] as usize,
        }
    }
}

/// Evaluates grain pair (i, j), advancing its history; `None` (and the history dropped) when the
/// grains do not touch.
#[cfg(all(feature = "parallel", not(target_arch = "wasm32")))]
#[inline(always)]
fn eval_pair(k: &Kin, law: &Law, gi: &Grain, j: usize, hist: &mut Vec3) -> Option<PairOut> {
    eval_pair_observed(k, law, gi, j, hist, &mut NoObserver)
}

/// [`eval_pair`], showing the contact's inner quantities to `obs`.
#[inline(always)]
fn eval_pair_observed<O: Observer>(k: &Kin, law: &Law, gi: &Grain, j: usize, hist: &mut Vec3, obs: &mut O) -> Option<PairOut> {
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
    let pp = if law.nm == 1 { &law.params[0] } else { &law.params[gi.material * law.nm + mj] };
    let input = PairInput { d: gi.x - xj, dv: gi.v - vj, wi: gi.omega, wj, ri: gi.r, rj, imi: gi.inv_mass, imj };
    let o = pair_law(law, &input, &LawParams::of(pp), law.tangent_for(pp), hist, obs);
    Some(PairOut { force: o.force, ti: o.ti, tj: o.tj, normal: o.normal, ratio: o.ratio, sliding: o.sliding })
}

/// What the pair law reads of grains i and j, over lanes: x_i − x_j, v_i − v_j, both spins,
/// radii and inverse masses.
struct PairInput<S: Lane> {
    d: S::V,
    dv: S::V,
    wi: S::V,
    wj: S::V,
    ri: S,
    rj: S,
    imi: S,
    imj: S,
}

/// [`PairOut`] over lanes.
#[derive(Clone, Copy, Default)]
struct PairLanes<S: Lane> {
    force: S::V,
    ti: S::V,
    tj: S::V,
    normal: S,
    ratio: S,
    sliding: S::Mask,
}

/// The pair law of touching grains i and j over lanes: geometry, contact velocity, contact force
/// and torques, in one fixed order of operations (see [`super::lanes`]).
#[inline(always)]
fn pair_law<S: Lane, O: Observer<S>>(
    law: &Law,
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
struct Geometry<S: Lane> {
    /// Unit normal from j to i.
    n: S::V,
    /// Contact velocity of i relative to j.
    u: S::V,
    delta: S,
    di: S,
    dj: S,
    r_star: S,
    m_star: S,
    /// δ / min(R_i, R_j), for the overlap guard.
    ratio: S,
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
fn pair_geometry<S: Lane, const EQUAL: bool>(g: &PairInput<S>) -> Geometry<S> {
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
fn pair_forces<S: Lane, O: Observer<S>>(
    law: &Law,
    g: &Geometry<S>,
    pp: &LawParams<S>,
    tangential: S::Mask,
    hist: &mut S::V,
    obs: &mut O,
) -> PairLanes<S> {
    let c = contact_law(pp, law.model, g.n, g.delta, g.r_star, g.m_star, g.u, S::splat(law.dt), hist, tangential, obs);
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
fn pair_contact_velocity(vi: Vec3, wi: Vec3, di: Real, vj: Vec3, wj: Vec3, dj: Real, n: Vec3) -> Vec3 {
    relative_contact_velocity(vi - vj, wi, di, wj, dj, n)
}

/// [`pair_contact_velocity`] over lanes, from `dv` = v_i − v_j.
#[inline(always)]
fn relative_contact_velocity<S: Lane>(dv: S::V, wi: S::V, di: S, wj: S::V, dj: S, n: S::V) -> S::V {
    dv - wi.cross(n).scale(di) - wj.cross(n).scale(dj)
}

/// Evaluates the contact of grain i with `wall`, advancing its history; `None` (and the history
/// dropped) when they do not touch. Returns the force on the grain, the torque arm R − δ and δ/R.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn eval_wall<O: Observer>(
    wall: &Wall,
    i: usize,
    p: &Kin,
    pp: &PairParams,
    model: &ContactModel,
    dt: Real,
    hist: &mut Vec3,
    tangential: bool,
    obs: &mut O,
) -> Option<(ContactForce, Real, Real)> {
    let Some(t) = wall_touch(wall, i, p, None) else {
        *hist = Vec3::ZERO;
        return None;
    };
    let c = contact_force_observed(pp, model, wall.normal, t.delta, t.r, t.m, t.u, dt, hist, tangential, obs);
    Some((c, t.dist, t.delta / t.r))
}

/// What the contact law reads of grain i touching a wall.
#[derive(Clone, Copy, Default)]
struct WallTouch {
    /// Distance from the centre to the wall's plane, the torque arm (m).
    dist: Real,
    /// Overlap δ = R − dist (m).
    delta: Real,
    /// Radius R, the effective radius against a plane (m).
    r: Real,
    /// Mass, the effective mass against a wall (kg).
    m: Real,
    /// Contact velocity of the grain relative to the wall (m/s).
    u: Vec3,
}

/// Grain i against `wall`: `None` when they do not touch. `uniform`: every grain's radius and
/// mass, if they share them (see [`Skips::uniform_grains`]), which saves loading them and a
/// division per contact: the same values.
#[inline(always)]
fn wall_touch(wall: &Wall, i: usize, p: &Kin, uniform: Option<(Real, Real)>) -> Option<WallTouch> {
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
const WALL_BLOCK: usize = 128;

/// The sums of one wall's contacts with one block of [`WALL_BLOCK`] grains, in list order. A
/// wall's totals are the sum of its blocks' in block order, the same grouping whatever the
/// thread count (each block lies within one thread's range), so the totals are the same bits.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct WallSum {
    force: Vec3,
    normal: Real,
    tangential: Real,
}

/// Counters of a wall pass; `worst` is (δ/R, list index, grain, wall).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct WallStats {
    contacts: usize,
    sliding: usize,
    worst: (Real, usize, usize, usize),
}

impl WallStats {
    /// Combines two passes as one pass over both lists in list order would have counted.
    #[cfg_attr(not(all(feature = "parallel", not(target_arch = "wasm32"))), allow(dead_code))]
    fn merge(self, o: WallStats) -> WallStats {
        let worst = if o.worst.0 > self.worst.0 || (o.worst.0 == self.worst.0 && o.worst.0 > 0.0 && o.worst.1 < self.worst.1) {
            o.worst
        } else {
            self.worst
        };
        WallStats { contacts: self.contacts + o.contacts, sliding: self.sliding + o.sliding, worst }
    }
}

/// Where a wall pass writes by list index k and by (wall, block): shared by the threads, each of
/// which writes only its own indices (see [`wall_pass`]).
#[derive(Clone, Copy)]
pub(crate) struct WallOut {
    hist: *mut Vec3,
    rec_force: *mut Vec3,
    rec_normal: *mut Real,
    record: bool,
    sums: *mut WallSum,
    blocks: usize,
}

// SAFETY: the pointers are only written through by `wall_pass`, whose callers give each thread
// disjoint list indices and blocks; the slices they point into outlive the pass.
unsafe impl Send for WallOut {}
unsafe impl Sync for WallOut {}

/// What a wall pass reads and where it writes, shared by the threads: the walls, the pair types
/// by (wall, material), the grain–wall list (wall, grain), sorted by wall then grain.
#[derive(Clone, Copy)]
pub(crate) struct WallJob<'a> {
    walls: &'a [Wall],
    params: &'a [PairParams],
    list: (&'a [u32], &'a [u32]),
    out: WallOut,
}

/// The wall contacts of grains [lo, hi): the list entries in `spans` (ranges of the list, each
/// holding only grains of [lo, hi)). Adds each contact's force and torque to the grain (`force`,
/// `torque` start at grain lo), after the grain's pair forces, in list order, as the serial pass
/// does, and to the sums of its (wall, block).
///
/// Runs [`wall_pass_lanes`] compiled for the processor's widest registers (see [`Kernel`]).
///
/// # Safety
/// The list indices in `spans` and the blocks of the grains [lo, hi) are written by this call
/// alone while it runs, and `job.out` points into live slices of the list's and the sums' lengths.
unsafe fn wall_pass(
    kin: &Kin,
    law: &Law,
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
            Kernel::Avx512vl { .. } => wall_pass_avx512vl(kin, law, job, spans, lo, force, torque),
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 { .. } => wall_pass_avx2(kin, law, job, spans, lo, force, torque),
            Kernel::Baseline => wall_pass_lanes::<F4>(kin, law, job, spans, lo, force, torque),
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
unsafe fn wall_pass_lanes<L: Wide>(
    kin: &Kin,
    law: &Law,
    job: WallJob,
    spans: &[(u32, u32)],
    lo: usize,
    force: &mut [Vec3A],
    torque: &mut [Vec3A],
) -> WallStats {
    let WallJob { walls, params: wall_params, list: wp, out } = job;
    let mut st = WallStats::default();
    let nm = law.nm;
    let params = |w: usize, i: usize| &wall_params[w * nm + kin.material[i] as usize];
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
        let uniform = (nm == 1).then(|| (LawParams::<L>::splat(&wall_params[w]), L::mask(law.tangent_for(&wall_params[w]))));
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
                let f =
                    contact_law(&pp, law.model, n, delta, r, mass, L::vec_of(ux, uy, uz), L::splat(law.dt), &mut h, tang, &mut NoObserver);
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
                    if ratio[l] > st.worst.0 {
                        st.worst = (ratio[l], k, i, w);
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

/// Counters of a pair pass.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct PassStats {
    contacts: usize,
    sliding: usize,
    worst: (Real, usize, usize),
}

impl PassStats {
    /// These counters followed by a later pass's, as one pass over both would count (the worst
    /// pair is the first of equals).
    fn then(self, later: PassStats) -> PassStats {
        let worst = if later.worst.0 > self.worst.0 { later.worst } else { self.worst };
        PassStats { contacts: self.contacts + later.contacts, sliding: self.sliding + later.sliding, worst }
    }
}

/// The slices a range of grains and its pairs write.
pub(crate) struct RangeOut<'a> {
    force: &'a mut [Vec3A],
    torque: &'a mut [Vec3A],
    hist: &'a mut [Vec3],
    rec_force: &'a mut [Vec3],
    rec_normal: &'a mut [Real],
}

/// A pair evaluated ahead (its second grain belongs to a later range): `None` when not touching.
pub(crate) type Ahead = Option<PairOut>;

/// Grain count from which the pair pass prefetches the next round's second grains (position,
/// velocity, spin, force and torque), one round ahead. A pair's second grain j > i is often met
/// before the pass's sweep reaches it (the grains are in space-filling order, whose jumps put
/// some neighbours far ahead in memory); once the state outgrows the caches (about 300 bytes
/// per grain) each such first meeting is a wait on memory. Measured on silo packings, 1 thread,
/// 4 interleaved runs each: at 160,000 grains the contacts stage 209–268 → 167–200 ns per
/// particle-step; at 2,000 and 10,000 grains, where the state is in cache, no gain and about
/// 3 % more instructions, hence the threshold. That was with the bench's packings in Morton
/// order; in the row order that replaced it (see `scene::packing::spatial_order`) the later
/// neighbours come as forward streams the hardware follows, and the prefetch measured neutral
/// (160,000 grains, 5 interleaved runs pinned to one core: contacts stage 188.3/195.7 with it,
/// 189.5/193.8 ns without, fastest/median). It stays, as a hint for less regular orders.
const PREFETCH_MIN_GRAINS: usize = 20_000;

/// Asks the cache for the line at `p` (a hint: never faults, whatever the address).
#[inline(always)]
fn prefetch<T>(p: *const T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch reads nothing and cannot fault; SSE is part of x86_64.
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(p as *const i8)
    };
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

/// Pairs handled per round of a block pass (the touching ones are evaluated four at a time).
const CHUNK: usize = 64;

/// Grains per chunk of a [`range_pass`] (a multiple of [`WALL_BLOCK`]): few enough that a chunk's
/// grains are still in cache when its wall contacts and its integration run.
const PASS_CHUNK: usize = 512;

/// The integration a pass runs on each chunk of grains as soon as the chunk's forces are complete
/// (inside [`World::run`], see `World::advance`): this step's second half-kick ([`kick`]), then
/// the next step's first half-kick and drift ([`kick_drift`]), in one sweep ([`kick_kick_drift`]).
/// The same operations on each grain as the separate passes over all grains: the same bits.
#[derive(Clone, Copy)]
pub(crate) struct Fuse<'a> {
    step: KickStep,
    kernel: Kernel,
    inv_mass: &'a [Real],
    inv_inertia: &'a [Real],
    radius: &'a [Real],
    x_ref: &'a [glam::Vec3],
}

/// What a fused integration found: the drift's maxima, as [`kick_drift`] returns them, and
/// whether the kick's velocities all stayed finite, as [`kick`] returns it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Drifted {
    max: (Real, Real, Real),
    finite: bool,
}

impl Default for Drifted {
    fn default() -> Self {
        Drifted { max: (0.0, 0.0, 0.0), finite: true }
    }
}

impl Drifted {
    /// Both chunks' (the maxima and the and do not depend on the order).
    fn merge(self, o: Drifted) -> Drifted {
        let (a, b) = (self.max, o.max);
        Drifted { max: (max_of(a.0, b.0), max_of(a.1, b.1), max_of(a.2, b.2)), finite: self.finite & o.finite }
    }
}

/// Seconds a [`range_pass`] spent in each stage (zero unless timed).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct PassTimes {
    contacts: Real,
    walls: Real,
    integration: Real,
}

/// The pass over one range of grains [lo, hi) and their pairs [ks, ke), chunk by chunk of
/// [`PASS_CHUNK`] grains: the chunk's pairs ([`block_pass`]), then its wall contacts
/// ([`wall_pass`], `spans` holding the range's part of the wall list), then, with `fuse`, its
/// integration. A chunk's forces are complete once its pairs and walls are done: the list is
/// sorted by i with i < j, so no later pair adds to the chunk's grains or reads them. Every grain
/// receives its contributions in the order of one pass over all pairs, then all walls: the same
/// bits as that, and whatever the chunking. The chunk holding the range's first pair across the
/// cut (`first_outside`, see [`block_pass`]) runs to the end of the range.
///
/// # Safety
/// As for [`wall_pass`] (the list entries in `spans` and the blocks of [lo, hi) are this call's
/// alone). With `fuse`: `kin`'s x, v and ω were made by [`GrainField::new`], and no other thread
/// reads grains [lo, hi) of them from the start of this call to the end of the pass (the pairs
/// across the cuts, which read two ranges' grains, were all evaluated before any range's call,
/// and the pair pass then reads no grain of a later range: see [`block_pass_lanes`]).
#[allow(clippy::too_many_arguments)]
unsafe fn range_pass(
    kin: &Kin,
    law: &Law,
    (a, b): (&[u32], &[u32]),
    (lo, hi, ks, ke): (usize, usize, usize, usize),
    out: RangeOut,
    ahead: &[Ahead],
    first_outside: usize,
    walls: WallJob,
    spans: &[(u32, u32)],
    fuse: Option<&Fuse>,
    timing: bool,
) -> (PassStats, WallStats, Drifted, PassTimes) {
    let RangeOut { force, torque, hist, rec_force, rec_normal } = out;
    let record = !rec_force.is_empty();
    let (wa, wb) = walls.list;
    let mut sw = Stopwatch::start(timing);
    let (mut st, mut ws, mut dr, mut tm) = (PassStats::default(), WallStats::default(), Drifted::default(), PassTimes::default());
    let (mut c0, mut k0) = (lo, ks);
    while c0 < hi {
        let mut c1 = (c0 + PASS_CHUNK).min(hi);
        let mut k1 = first_from(a, k0, ke, c1);
        if k1 > first_outside {
            (c1, k1) = (hi, ke);
        }
        let (h, r) = (k0 - ks, k1 - ks);
        let o = RangeOut {
            force: &mut force[c0 - lo..],
            torque: &mut torque[c0 - lo..],
            hist: &mut hist[h..r],
            rec_force: if record { &mut rec_force[h..r] } else { &mut [] },
            rec_normal: if record { &mut rec_normal[h..r] } else { &mut [] },
        };
        let ahead = if k1 > first_outside { ahead } else { &[] };
        st = st.then(block_pass(kin, law, a, b, (c0, hi, k0, k1), o, ahead, first_outside.clamp(k0, k1)));
        tm.contacts += sw.lap();

        // The chunk's part of each wall's run, a few walls per call.
        let mut buf = [(0u32, 0u32); 8];
        let mut nb = 0;
        let (fc, tc) = (&mut force[c0 - lo..c1 - lo], &mut torque[c0 - lo..c1 - lo]);
        for &(s0, e0) in spans {
            let (mut s, e0) = (s0 as usize, e0 as usize);
            while s < e0 {
                let w = wa[s];
                let e = s + wa[s..e0].partition_point(|&x| x <= w);
                let run = &wb[s..e];
                let cs = s + run.partition_point(|&g| (g as usize) < c0);
                let ce = s + run.partition_point(|&g| (g as usize) < c1);
                if ce > cs {
                    buf[nb] = (cs as u32, ce as u32);
                    nb += 1;
                }
                if nb == buf.len() {
                    // SAFETY: the caller's; the entries lie in `spans` and hold grains of the chunk.
                    ws = ws.merge(unsafe { wall_pass(kin, law, walls, &buf[..nb], c0, fc, tc) });
                    nb = 0;
                }
                s = e;
            }
        }
        if nb > 0 {
            // SAFETY: as above.
            ws = ws.merge(unsafe { wall_pass(kin, law, walls, &buf[..nb], c0, fc, tc) });
        }
        tm.walls += sw.lap();

        if let Some(f) = fuse {
            // SAFETY: the caller's: the chunk's grains are read by no one else now, and no later
            // pair of this pass reads them.
            dr = dr.merge(unsafe { integrate_chunk(kin, f, c0, c1, fc, tc) });
            tm.integration += sw.lap();
        }
        (c0, k0) = (c1, k1);
    }
    (st, ws, dr, tm)
}

/// The first index k in [k0, ke] with `a[k]` ≥ `c` (`a[k0..ke]` sorted): the same as a binary
/// search of `a[k0..ke]`, but probing forward from k0 by doubling steps, so its reads lie near k0
/// (where the pass reads next) instead of across the list.
#[inline]
fn first_from(a: &[u32], k0: usize, ke: usize, c: usize) -> usize {
    let (mut lo, mut step) = (k0, 1);
    let hi = loop {
        let hi = (lo + step).min(ke);
        if hi == ke || a[hi] as usize >= c {
            break hi;
        }
        lo = hi;
        step *= 2;
    };
    lo + a[lo..hi].partition_point(|&i| (i as usize) < c)
}

/// The fused integration of grains [c0, c1) (see [`Fuse`]); `force`, `torque` are theirs.
///
/// # Safety
/// `kin`'s x, v and ω were made by [`GrainField::new`], and no other reference to their elements
/// [c0, c1) is used during the call.
unsafe fn integrate_chunk(kin: &Kin, f: &Fuse, c0: usize, c1: usize, force: &mut [Vec3A], torque: &mut [Vec3A]) -> Drifted {
    // SAFETY: the caller's.
    let (x, v, w) = unsafe { (kin.x.range_mut(c0, c1), kin.v.range_mut(c0, c1), kin.omega.range_mut(c0, c1)) };
    let (im, ii) = (&f.inv_mass[c0..c1], &f.inv_inertia[c0..c1]);
    let (finite, max) = kick_kick_drift(((x, v, w), (&*force, &*torque, im, ii, &f.radius[c0..c1], &f.x_ref[c0..c1])), f.step, f.kernel);
    // Zeroed while in cache: the next pass adds into them without a sweep of its own.
    force.fill(Vec3A::ZERO);
    torque.fill(Vec3A::ZERO);
    Drifted { max, finite }
}

/// The pair pass over the grains [lo, hi) and their pairs [ks, ke) (the list is sorted by i, and
/// every pair's i lies in [lo, hi)). Pairs whose j lies at or beyond `hi` were evaluated ahead,
/// in pair order, into `ahead`; their result is added here, at their place in the order.
/// `out` holds the range's slices (offset by lo and ks). `first_outside`: the first pair whose j
/// lies at or beyond `hi` (`ke` if none).
///
/// Runs [`block_pass_lanes`] compiled for the processor's widest registers (see [`Kernel`]): the
/// same operations on every path, so the same bits.
#[allow(clippy::too_many_arguments)]
fn block_pass(
    kin: &Kin,
    law: &Law,
    a: &[u32],
    b: &[u32],
    (lo, hi, ks, ke): (usize, usize, usize, usize),
    out: RangeOut,
    ahead: &[Ahead],
    first_outside: usize,
) -> PassStats {
    // The pairs before the first whose second grain lies beyond hi (all of them on one thread;
    // on more, all but a few at the range's end, near the cut) take the compilation for pairs
    // inside; the rest the general one. The same pairs in the same order either way: the same
    // bits.
    let split = first_outside.clamp(ks, ke);
    if split == ke {
        return block_pass_as(kin, law, a, b, (lo, hi, ks, ke), out, ahead, true);
    }
    let RangeOut { force, torque, hist, rec_force, rec_normal } = out;
    let record = !rec_force.is_empty();
    let (h0, h1) = hist.split_at_mut(split - ks);
    let (rf0, rf1) = if record { rec_force.split_at_mut(split - ks) } else { (&mut [][..], &mut [][..]) };
    let (rn0, rn1) = if record { rec_normal.split_at_mut(split - ks) } else { (&mut [][..], &mut [][..]) };
    let head = RangeOut { force: &mut *force, torque: &mut *torque, hist: h0, rec_force: rf0, rec_normal: rn0 };
    let first = block_pass_as(kin, law, a, b, (lo, hi, ks, split), head, &[], true);
    let tail = RangeOut { force, torque, hist: h1, rec_force: rf1, rec_normal: rn1 };
    first.then(block_pass_as(kin, law, a, b, (lo, hi, split, ke), tail, ahead, false))
}

/// [`block_pass`], compiled for ranges whose pairs' second grains all lie inside if
/// `all_inside` (which the caller checks), else for any range.
#[allow(clippy::too_many_arguments)]
fn block_pass_as(
    kin: &Kin,
    law: &Law,
    a: &[u32],
    b: &[u32],
    range: (usize, usize, usize, usize),
    out: RangeOut,
    ahead: &[Ahead],
    all_inside: bool,
) -> PassStats {
    let default_model = *law.model == ContactModel::DEFAULT;
    macro_rules! pass {
        ($f:ident::<$($g:ty),*>) => {
            match (all_inside, law.uniform.is_some(), default_model) {
                (true, true, true) => $f::<$($g,)* true, true, true>(kin, law, a, b, range, out, ahead),
                (true, true, false) => $f::<$($g,)* true, true, false>(kin, law, a, b, range, out, ahead),
                (true, false, true) => $f::<$($g,)* true, false, true>(kin, law, a, b, range, out, ahead),
                (true, false, false) => $f::<$($g,)* true, false, false>(kin, law, a, b, range, out, ahead),
                (false, true, true) => $f::<$($g,)* false, true, true>(kin, law, a, b, range, out, ahead),
                (false, true, false) => $f::<$($g,)* false, true, false>(kin, law, a, b, range, out, ahead),
                (false, false, true) => $f::<$($g,)* false, false, true>(kin, law, a, b, range, out, ahead),
                (false, false, false) => $f::<$($g,)* false, false, false>(kin, law, a, b, range, out, ahead),
            }
        };
    }
    match law.kernel {
        // SAFETY: `for_cpu` found the features these compilations need.
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512vl { gathers: false } => unsafe { pass!(block_pass_avx512vl::<Loads>) },
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512vl { gathers: true } => unsafe { pass!(block_pass_avx512vl::<HwGathers>) },
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2 { gathers: false } => unsafe { pass!(block_pass_avx2::<Loads>) },
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2 { gathers: true } => unsafe { pass!(block_pass_avx2::<HwGathers>) },
        Kernel::Baseline => pass!(block_pass_lanes::<F4, Loads>),
    }
}

/// Compiles the lane function `$lanes` over [`A4`] as `$name`, with the target features
/// `$features` (the caller checks them at run time, see [`Kernel`]).
macro_rules! wide {
    ($name:ident, $features:literal, $lanes:ident($($arg:ident: $ty:ty),*) -> $ret:ty) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $features)]
        #[allow(clippy::too_many_arguments, unused_unsafe)]
        unsafe fn $name($($arg: $ty),*) -> $ret {
            // SAFETY: the caller's contract is that of `$lanes`.
            unsafe { $lanes::<A4>($($arg),*) }
        }
    };
}
/// The wide compilations of the pair pass and the wall pass.
macro_rules! wide_passes {
    ($($features:literal: $block:ident, $wall:ident;)*) => {$(
        /// [`block_pass_lanes`] over [`A4`], loading by `G`.
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $features)]
        #[allow(clippy::too_many_arguments)]
        unsafe fn $block<G: Gather<A4>, const ALL_INSIDE: bool, const UNIFORM: bool, const DEFAULT_MODEL: bool>(
            kin: &Kin, law: &Law, a: &[u32], b: &[u32], range: (usize, usize, usize, usize), out: RangeOut, ahead: &[Ahead]
        ) -> PassStats {
            block_pass_lanes::<A4, G, ALL_INSIDE, UNIFORM, DEFAULT_MODEL>(kin, law, a, b, range, out, ahead)
        }
        wide!($wall, $features, wall_pass_lanes(
            kin: &Kin, law: &Law, job: WallJob, spans: &[(u32, u32)], lo: usize, force: &mut [Vec3A], torque: &mut [Vec3A]
        ) -> WallStats);
    )*};
}
wide_passes! {
    "avx2,avx512f,avx512vl,avx512dq": block_pass_avx512vl, wall_pass_avx512vl;
    "avx2": block_pass_avx2, wall_pass_avx2;
}

/// One round's values of a real, by rank; written before read, so left uninitialised (no fill
/// per pass).
type Ranks = [MaybeUninit<Real>; CHUNK + 4];

/// One round's vectors by rank, as padded rows (x, y, z, +0) that one 256-bit register adds to a
/// grain's sum whole; written before read, so left uninitialised.
type Rows = [MaybeUninit<Vec3A>; CHUNK + 4];

/// The results of one round's touching pairs, by their rank among them, lane vectors stored
/// whole (four at a time) and read back one pair at a time. `CHUNK + 4` leaves room for the last
/// group's padding lanes. A round reads only the ranks it wrote.
struct RoundOut {
    /// The force on i and the torques on i and j, as rows for phase 3's adds.
    force: Rows,
    ti: Rows,
    tj: Rows,
    hist: [Ranks; 3],
    /// Normal force magnitudes, kept only when forces are recorded.
    normal: Ranks,
}

impl RoundOut {
    fn new() -> RoundOut {
        let u = [MaybeUninit::uninit(); CHUNK + 4];
        let rows = [MaybeUninit::uninit(); CHUNK + 4];
        RoundOut { force: rows, ti: rows, tj: rows, hist: [u; 3], normal: u }
    }
    /// Stores group `q`'s lanes of `v` as rows 4q..4q+4.
    #[inline(always)]
    fn put_rows<L: Wide>(dst: &mut Rows, q: usize, v: L::V) {
        let d = &mut dst[4 * q..4 * q + 4];
        // SAFETY: `d` holds four rows (aligned, as every `Vec3A`).
        unsafe { L::store_rows(d.as_mut_ptr() as *mut Vec3A, v) };
    }
    /// Rank `r`'s row of `src`.
    ///
    /// # Safety
    /// Rank r of `src` was written this round (r < CHUNK + 4).
    #[inline(always)]
    unsafe fn row(src: &Rows, r: usize) -> *const Vec3A {
        debug_assert!(r < CHUNK);
        // SAFETY: the caller's.
        unsafe { src.get_unchecked(r).as_ptr() }
    }
    /// Stores `v`'s lanes at ranks 4q..4q+4.
    #[inline(always)]
    fn put_lanes<L: Wide>(dst: &mut Ranks, q: usize, v: L) {
        for (d, x) in dst[4 * q..4 * q + 4].iter_mut().zip(v.to_array()) {
            *d = MaybeUninit::new(x);
        }
    }
    /// Stores group `q`'s lanes of `v` at ranks 4q..4q+4.
    #[inline(always)]
    fn put<L: Wide>(dst: &mut [Ranks; 3], q: usize, v: L::V) {
        let [x, y, z] = L::vec_components(v);
        Self::put_lanes(&mut dst[0], q, x);
        Self::put_lanes(&mut dst[1], q, y);
        Self::put_lanes(&mut dst[2], q, z);
    }
    /// Rank `r`'s vector of `src`.
    ///
    /// # Safety
    /// Rank r of `src` was written this round (r < CHUNK + 4).
    #[inline(always)]
    unsafe fn get(src: &[Ranks; 3], r: usize) -> Vec3 {
        debug_assert!(r < CHUNK);
        // SAFETY: the caller's.
        unsafe {
            Vec3::new(src[0].get_unchecked(r).assume_init(), src[1].get_unchecked(r).assume_init(), src[2].get_unchecked(r).assume_init())
        }
    }
}

/// The block pass, round by round of [`CHUNK`] pairs:
/// 1. find the touching pairs, and drop the history of the others;
/// 2. evaluate the touching pairs four at a time with [`pair_geometry`] and [`pair_forces`] over
///    the lanes `L` ([`A4`] or [`F4`]), loading them by `G` ([`Gather`]);
/// 3. add each touching pair's force and torques to its grains in pair order, as one pair at a
///    time would. A pair that does not touch is skipped: its contribution is +0, and adding +0 to
///    a sum that started at +0 leaves every bit as it was (such a sum never becomes −0).
///
/// `ALL_INSIDE`: the caller promises every pair's j lies below `hi` (no pair evaluated ahead),
/// which drops the outside test and the second list.
#[inline(always)]
fn block_pass_lanes<L: Wide, G: Gather<L>, const ALL_INSIDE: bool, const UNIFORM: bool, const DEFAULT_MODEL: bool>(
    kin: &Kin,
    law: &Law,
    a: &[u32],
    b: &[u32],
    (lo, hi, ks, ke): (usize, usize, usize, usize),
    out: RangeOut,
    ahead: &[Ahead],
) -> PassStats {
    // With `DEFAULT_MODEL` (the caller checks that the world's model is the default), the law
    // reads the model from a constant: its choices are then known where it is compiled, and their
    // branches, and the values kept across them, go. The same operations: the same bits.
    let with_default;
    let law = if DEFAULT_MODEL {
        debug_assert!(*law.model == ContactModel::DEFAULT);
        with_default = Law { model: &ContactModel::DEFAULT, ..*law };
        &with_default
    } else {
        law
    };
    let RangeOut { force, torque, hist, rec_force, rec_normal } = out;
    let record = !rec_force.is_empty();
    let tangential = law.tangential;
    let mut st = PassStats::default();
    // The largest δ/min(R) so far and its pair's index (usize::MAX: none above 0) among the
    // pairs evaluated ahead, and the counters, in locals (`st` is the return slot, which would be
    // written every pair).
    let (mut worst, mut worst_k): (Real, usize) = (0.0, usize::MAX);
    // Among the touching pairs evaluated here, lane by lane: each lane's largest δ/min(R) and
    // the index of its first pair with it (as a real: exact below 2⁵³).
    let mut best = (L::splat(0.0), L::splat(0.0));
    let (mut contacts, mut sliding) = (0, 0);
    let mut next_ahead = 0;
    assert!(ke <= a.len() && ke <= b.len() && ke - ks <= hist.len() && hi - lo <= force.len() && hi - lo <= torque.len());
    assert!(!record || (ke - ks <= rec_force.len() && ke - ks <= rec_normal.len()));
    let n = kin.x.len();
    // Raw pointers for the per-pair loops: every index below is checked once by the asserts above
    // or by the pair list's invariant (grain ids below the grain count, see `eval_pair_observed`),
    // which the debug asserts recheck.
    let (pa, pb, ph) = (a.as_ptr(), b.as_ptr(), hist.as_mut_ptr());
    let (pf, pt) = (force.as_mut_ptr(), torque.as_mut_ptr());
    // The touching pairs of the round (offsets from k0), and the pairs phase 3 adds: the touching
    // ones and those evaluated ahead, in pair order.
    let mut list = [0u8; CHUNK + 4];
    let mut apply = [0u8; CHUNK];
    let mut sink = Vec3::ZERO;
    // The grains' common radius and 1/mass (with `UNIFORM`; see [`Skips::uniform_grains`]).
    let one_grain = law.uniform.unwrap_or_default();
    let uniform = if law.nm == 1 { Some((LawParams::<L>::splat(&law.params[0]), L::mask(law.tangent_for(&law.params[0])))) } else { None };
    // Per group of the round, written by the geometry sweep and read by the law sweep after it
    // (`params` only without `uniform`): no fill per pass.
    let mut geo = [const { MaybeUninit::<Geometry<L>>::uninit() }; CHUNK / 4];
    let mut hs = [const { MaybeUninit::<L::V>::uninit() }; CHUNK / 4];
    let mut params = [const { MaybeUninit::<(LawParams<L>, L::Mask)>::uninit() }; CHUNK / 4];
    let mut res = RoundOut::new();
    let far = law.prefetch;
    // The grains' sums from grain 0 (wrapping: only ever offset back into the range, or handed
    // to a prefetch, which reads nothing).
    let (pf0, pt0) = (pf.wrapping_sub(lo), pt.wrapping_sub(lo));
    let mut k0 = ks;
    while k0 < ke {
        let k1 = (k0 + CHUNK).min(ke);
        // 1. Which pairs touch, without a branch on the answer (it is unpredictable). The history
        // of a pair that does not touch is dropped here (a pair evaluated ahead keeps its own,
        // and a touching pair's is rewritten in phase 3): the store goes to `sink` otherwise. With
        // every pair inside and the touching pairs' histories rewritten in phase 3 (friction),
        // the round's histories are cleared whole instead, once phase 2 has read them.
        let (mut m, mut na) = (0, 0);
        let clear_round = ALL_INSIDE && tangential;
        // The loop compiled twice, with and without the per-pair clearing.
        macro_rules! touch_test {
            ($clear:expr) => {
                for k in k0..k1 {
                    // The next round's second grains, ahead of the hardware's prefetch (see
                    // `PREFETCH_MIN_GRAINS`).
                    if far && k + CHUNK < ke {
                        // SAFETY: k + CHUNK < ke ≤ b.len() (asserted).
                        let jp = unsafe { *pb.add(k + CHUNK) as usize };
                        prefetch(kin.x.as_ptr().wrapping_add(jp));
                        prefetch(kin.v.as_ptr().wrapping_add(jp));
                        prefetch(kin.omega.as_ptr().wrapping_add(jp));
                        prefetch(pf0.wrapping_add(jp));
                        prefetch(pt0.wrapping_add(jp));
                    }
                    // SAFETY: k < ke ≤ a.len(), b.len() (asserted).
                    let (i, j) = unsafe { (*pa.add(k) as usize, *pb.add(k) as usize) };
                    debug_assert!(i < n && j < n && i >= lo && i < hi);
                    let inside = ALL_INSIDE || j < hi;
                    // A pair across the cut reads grain i twice instead of j: the range that owns
                    // j may be integrating it by now (see `range_pass`), and such a pair's
                    // result comes from `ahead` whatever its distance.
                    let j = if inside { j } else { i };
                    // SAFETY: grain ids are below the grain count.
                    let (xi, xj) = unsafe { (*kin.x.get_unchecked(i), *kin.x.get_unchecked(j)) };
                    // SAFETY: as above.
                    let rs = if UNIFORM {
                        one_grain.0 + one_grain.0
                    } else {
                        unsafe { *kin.radius.get_unchecked(i) + *kin.radius.get_unchecked(j) }
                    };
                    // Spelled as in `eval_pair_observed` (a NaN distance counts as touching there too).
                    #[allow(clippy::neg_cmp_op_on_partial_ord)]
                    let touch = !((xi - xj).length_squared() >= rs * rs);
                    let kk = (k - k0) as u8;
                    // SAFETY: m ≤ na ≤ k − k0 < CHUNK.
                    unsafe {
                        *list.get_unchecked_mut(m) = kk;
                        if !ALL_INSIDE {
                            *apply.get_unchecked_mut(na) = kk;
                        }
                    }
                    m += (inside & touch) as usize;
                    if !ALL_INSIDE {
                        na += (touch | !inside) as usize;
                    }
                    if !$clear {
                        // SAFETY: k − ks < hist.len() (asserted); `sink` is a local.
                        let dst = if inside & !touch { unsafe { ph.add(k - ks) } } else { &mut sink as *mut Vec3 };
                        unsafe { *dst = Vec3::ZERO };
                    }
                }
            };
        }
        if clear_round {
            touch_test!(true)
        } else {
            touch_test!(false)
        }
        contacts += m;
        // 2. The touching pairs, four at a time (the last group repeats its last pair), in two
        // sweeps over the groups that each keep few vectors live: inputs and geometry, then the
        // law and its results out.
        let groups = m.div_ceil(4);
        let round_base = L::splat(k0 as Real);
        // The last group's lanes past the last pair repeat it.
        if m > 0 {
            let last = list[m - 1];
            list[m..m + 4].fill(last);
        }
        for q in 0..groups {
            // SAFETY: list[4q..4q + 4] lies within list (4q < m ≤ CHUNK, and list has CHUNK + 4
            // entries); its entries are offsets c < k1 − k0 of touching pairs, so k0 + c < ke
            // (asserted against the slices' lengths), and their grain ids are below the grain
            // count, which is below 2³¹ / 3 (checked when the world is built).
            let (vi, vj, h) = unsafe {
                let c = G::idx_bytes(list.as_ptr().add(4 * q));
                (G::idx_gather(pa.add(k0), c), G::idx_gather(pb.add(k0), c), G::gather_vec(ph.add(k0 - ks), c))
            };
            geo[q].write(pair_geometry::<L, UNIFORM>(&unsafe { kin.lanes_at::<L, G, UNIFORM>(vi, vj, one_grain) }));
            hs[q].write(h);
            if uniform.is_none() {
                let (ii, jj) = (G::idx_array(vi), G::idx_array(vj));
                let p: [&PairParams; 4] = std::array::from_fn(|l| {
                    &law.params[kin.material[ii[l] as usize] as usize * law.nm + kin.material[jj[l] as usize] as usize]
                });
                params[q].write((LawParams::<L>::gather(p), L::mask_from(std::array::from_fn(|l| law.tangent_for(p[l])))));
            }
        }
        if clear_round {
            // SAFETY: [k0 − ks, k1 − ks) lies within hist (asserted); all-zero bits are +0.0.
            unsafe { std::ptr::write_bytes(ph.add(k0 - ks), 0, k1 - k0) };
        }
        for q in 0..groups {
            let (pp, tang) = match &uniform {
                Some(u) => u,
                // SAFETY: written above for every group of this round (no `uniform`).
                None => unsafe { params[q].assume_init_ref() },
            };
            // SAFETY: the geometry sweep wrote every group of this round.
            let (g, hq) = unsafe { (geo[q].assume_init_ref(), hs[q].assume_init_mut()) };
            let o = pair_forces(law, g, pp, *tang, hq, &mut NoObserver);
            RoundOut::put_rows::<L>(&mut res.force, q, o.force);
            // Without friction there are no torques, and phase 3 leaves the histories alone.
            if tangential {
                RoundOut::put_rows::<L>(&mut res.ti, q, o.ti);
                // Equal grains: the torques on i and j are one value (see `pair_geometry`).
                if !UNIFORM {
                    RoundOut::put_rows::<L>(&mut res.tj, q, o.tj);
                }
                if clear_round {
                    // Every pair inside: the new histories go straight to their pairs (the
                    // round's were cleared above; the padding lanes repeat the last pair, and
                    // store the same value again).
                    let c = std::array::from_fn(|l| list[4 * q + l] as u32);
                    // SAFETY: each offset c < k1 − k0, so k0 + c < ke, within hist (asserted).
                    unsafe { L::store_vecs(ph.add(k0 - ks), c, *hq) };
                } else {
                    RoundOut::put::<L>(&mut res.hist, q, *hq);
                }
            }
            // The worst overlap, lane by lane (see `best`).
            // SAFETY: list[4q..4q + 4] lies within list (see above).
            let kv = unsafe { L::offsets(list.as_ptr().add(4 * q)) } + round_base;
            let gt = o.ratio.gt(best.0);
            best = (L::select(gt, o.ratio, best.0), L::select(gt, kv, best.1));
            if record {
                RoundOut::put_lanes(&mut res.normal, q, o.normal);
            }
            // The lanes past the last pair repeat it: not counted.
            let valid = (1u32 << (m - 4 * q).min(4)) - 1;
            sliding += (L::bits(o.sliding) & valid).count_ones() as usize;
        }
        // 3. Forces and torques to the grains, in pair order.
        if record {
            for k in k0..k1 {
                rec_force[k - ks] = Vec3::ZERO;
                rec_normal[k - ks] = 0.0;
            }
        }
        let mut r = 0;
        // With every pair inside, the pairs to add are the touching ones.
        let apply = if ALL_INSIDE { &list[..m] } else { &apply[..na] };
        // The loop compiled for each of the pass's settings, which hold for the whole pass.
        macro_rules! scatter {
            ($tangential:expr, $record:expr) => {{
                let (tangential, record): (bool, bool) = ($tangential, $record);
                // Rederived from the constant, so that it is one in this copy too.
                let clear_round = ALL_INSIDE && tangential;
                for &kk in apply {
                    let k = k0 + kk as usize;
                    // SAFETY: k < ke (as in phase 1).
                    let (i, j) = unsafe { (*pa.add(k) as usize, *pb.add(k) as usize) };
                    if !ALL_INSIDE && j >= hi {
                        // Evaluated ahead (rare): its own history, no force on j here.
                        let o = ahead[next_ahead].as_ref();
                        next_ahead += 1;
                        if let Some(o) = o {
                            contacts += 1;
                            if o.ratio > worst {
                                (worst, worst_k) = (o.ratio, k);
                            }
                            force[i - lo] += o.force;
                            if tangential {
                                torque[i - lo] -= o.ti;
                            }
                            sliding += o.sliding as usize;
                            if record {
                                rec_force[k - ks] = o.force;
                                rec_normal[k - ks] = o.normal;
                            }
                        }
                        continue;
                    }
                    debug_assert!(r < m);
                    // SAFETY: r < m ≤ CHUNK.
                    // SAFETY (the gets below too): r < m, and phase 2 wrote ranks 0..m of this round.
                    let f = unsafe { RoundOut::row(&res.force, r) };
                    // SAFETY: lo ≤ i, j < hi (the range's grains) and hi − lo ≤ force.len(), torque.len()
                    // (asserted); the rows were written this round.
                    unsafe {
                        L::row_add(pf0.wrapping_add(i), f);
                        L::row_sub(pf0.wrapping_add(j), f);
                        if tangential {
                            L::row_sub(pt0.wrapping_add(i), RoundOut::row(&res.ti, r));
                            L::row_sub(pt0.wrapping_add(j), RoundOut::row(if UNIFORM { &res.ti } else { &res.tj }, r));
                            if !clear_round {
                                *ph.add(k - ks) = RoundOut::get(&res.hist, r);
                            }
                        }
                    }
                    if record {
                        // SAFETY: written this round (see above).
                        rec_force[k - ks] = unsafe { (*f).get() };
                        // SAFETY: written with the record on (see above).
                        rec_normal[k - ks] = unsafe { res.normal[r].assume_init() };
                    }
                    r += 1;
                }
            }};
        }
        match (tangential, record) {
            (true, false) => scatter!(true, false),
            (false, false) => scatter!(false, false),
            (t, true) => scatter!(t, true),
        }
        k0 = k1;
    }
    (st.contacts, st.sliding) = (contacts, sliding);
    // The worst pair of all, the first of equals: each lane kept the first of its equals, and
    // every pair ran in some lane (a padding lane repeats a pair of its group).
    for (r, k) in best.0.to_array().into_iter().zip(best.1.to_array()) {
        if r > worst || (r == worst && r > 0.0 && (k as usize) < worst_k) {
            (worst, worst_k) = (r, k as usize);
        }
    }
    if worst_k != usize::MAX {
        st.worst = (worst, a[worst_k] as usize, b[worst_k] as usize);
    }
    st
}

/// The most threads a world runs (its per-step hand-over slots live on the stack).
pub const MAX_THREADS: usize = 64;

/// Grain count from which the kick and drift also run on the team (below it a hand-over costs
/// more than it saves).
#[cfg(all(feature = "parallel", not(target_arch = "wasm32")))]
const PARALLEL_INTEGRATION_MIN: usize = 4096;

/// Threads of the step (feature `parallel`, native only), run by a [`super::team::Team`] whose
/// helpers spin between the step's hand-overs. The grains are cut into contiguous ranges, one per
/// thread, holding about equal numbers of pairs. In one job, the parts first share out the pairs
/// whose second grain lies in a later range than their first (few: the pairs across a cut),
/// evaluate them, and wait for each other. Then each range zeroes its grains (unless the last
/// pass's fused integration left them zero), adds the contributions of such pairs from earlier
/// ranges (all earlier in pair order), and runs the serial block pass, which takes its own such
/// pairs' results at their place in the order. Every grain therefore sums its pairs in exactly the
/// serial order: the results are bit-identical whatever the thread count.
#[derive(Default)]
pub(crate) struct Parallel {
    threads: usize,
    #[cfg(all(feature = "parallel", not(target_arch = "wasm32")))]
    team: Option<std::sync::Arc<super::team::Team>>,
    /// (lo, hi, ks, ke) of each range.
    ranges: Vec<(usize, usize, usize, usize)>,
    /// The pairs across a cut (whose second grain lies in a later range than the first), range by
    /// range, each range's in pair order; range r's are `ahead_pairs[ahead_start[r]..ahead_start[r + 1]]`.
    ahead_pairs: Vec<u32>,
    ahead_start: Vec<u32>,
    /// Their results, evaluated ahead of the block passes, part p taking the p-th of t equal
    /// shares of the list whatever the ranges (see [`Parallel::pair_pass`]).
    ahead: Vec<Ahead>,
    /// The parts that have evaluated their share of `ahead` this pass (reset every pass). Read
    /// by the team's passes only, which builds without `parallel` (and wasm32) do not have.
    #[cfg_attr(not(all(feature = "parallel", not(target_arch = "wasm32"))), allow(dead_code))]
    arrived: std::sync::atomic::AtomicUsize,
    /// Per range, the counters of its pass (pairs, walls) and what its fused drift found.
    stats: Vec<std::sync::Mutex<(PassStats, WallStats, Drifted)>>,
    /// Per range, the spans of the wall list holding its grains (one per wall that has any).
    wall_spans: Vec<Vec<(u32, u32)>>,
    nwp: usize,
    /// Per range, the pairs across a cut into its grains: (grain, index in `ahead`), sorted by
    /// grain, then pair (`ahead` lists them in pair order).
    incoming: Vec<Vec<(u32, u32)>>,
    n: usize,
    np: usize,
}

impl Clone for Parallel {
    fn clone(&self) -> Parallel {
        Parallel {
            threads: self.threads,
            #[cfg(all(feature = "parallel", not(target_arch = "wasm32")))]
            team: self.team.clone(),
            ranges: self.ranges.clone(),
            ahead_pairs: self.ahead_pairs.clone(),
            ahead_start: self.ahead_start.clone(),
            ahead: self.ahead.clone(),
            arrived: Default::default(),
            incoming: self.incoming.clone(),
            stats: self.stats.iter().map(|_| Default::default()).collect(),
            wall_spans: self.wall_spans.clone(),
            nwp: self.nwp,
            n: self.n,
            np: self.np,
        }
    }
}

impl std::fmt::Debug for Parallel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Parallel {{ threads: {} }}", self.threads)
    }
}

impl Parallel {
    #[allow(unused_variables)]
    fn new(threads: usize) -> std::result::Result<Parallel, String> {
        if threads == 0 || threads > MAX_THREADS {
            return Err(format!("1 ≤ threads ≤ {MAX_THREADS}"));
        }
        if threads == 1 {
            return Ok(Parallel { threads: 1, ..Default::default() });
        }
        #[cfg(all(feature = "parallel", not(target_arch = "wasm32")))]
        {
            let team = super::team::Team::new(threads).map_err(|e| e.to_string())?;
            Ok(Parallel { threads, team: Some(std::sync::Arc::new(team)), ..Default::default() })
        }
        #[cfg(not(all(feature = "parallel", not(target_arch = "wasm32"))))]
        {
            Err("this build has no `parallel` feature (or targets wasm32): valid range is threads = 1".into())
        }
    }

    #[inline]
    fn active(&self) -> bool {
        self.threads > 1
    }

    fn stale(&self, n: usize, pairs: &PairList, wall_pairs: &PairList) -> bool {
        self.active() && (self.n != n || self.np != pairs.len() || self.nwp != wall_pairs.len())
    }

    /// Cuts the grains into ranges and lists the pairs across the cuts (after each rebuild).
    fn rebuild(&mut self, n: usize, pairs: &PairList, wall_pairs: &PairList) {
        if !self.active() {
            return;
        }
        let np = pairs.len();
        // One range per part of the team (the partition is fixed: no stealing).
        let t = self.threads;
        self.ranges.clear();
        let (mut lo, mut ks) = (0usize, 0usize);
        for r in 0..t {
            // Cut where the pair count reaches (r+1)/t of all, at a change of i.
            // Cut where the pair count reaches (r+1)/t of all, at the nearest multiple of
            // WALL_BLOCK grains (a block of the wall sums lies within one range).
            let (mut hi, mut ke) = if r + 1 == t {
                (n, np)
            } else {
                let target = ((r + 1) * np / t).max(ks);
                let g = if target < np { pairs.a[target] as usize } else { n };
                let hi = ((g + WALL_BLOCK / 2) / WALL_BLOCK * WALL_BLOCK).clamp(lo, n);
                (hi, pairs.a.partition_point(|&i| (i as usize) < hi))
            };
            if hi < lo {
                hi = lo;
            }
            if ke < ks {
                ke = ks;
            }
            self.ranges.push((lo, hi, ks, ke));
            lo = hi;
            ks = ke;
        }
        self.stats.resize_with(t, Default::default);
        self.incoming.resize(t, Vec::new());
        for inc in &mut self.incoming {
            inc.clear();
        }
        self.ahead_pairs.clear();
        super::clear_for(&mut self.ahead_start, t + 1);
        self.ahead_start.push(0);
        for &(_, hi, ks, ke) in &self.ranges {
            for k in ks..ke {
                if pairs.b[k] as usize >= hi {
                    super::push_slack(&mut self.ahead_pairs, k as u32);
                }
            }
            self.ahead_start.push(self.ahead_pairs.len() as u32);
        }
        for (c, &k) in self.ahead_pairs.iter().enumerate() {
            let q = pairs.b[k as usize] as usize;
            let dest = self.ranges.iter().position(|&(lo, hi, _, _)| q >= lo && q < hi).unwrap_or(t - 1);
            super::push_slack(&mut self.incoming[dest], (q as u32, c as u32));
        }
        // By grain; for one grain, by pair (`ahead` lists the pairs range by range, each range's
        // in pair order, and ranges hold ascending first grains). The keys are distinct, so the
        // unstable sort (which allocates nothing) gives the one order.
        for inc in &mut self.incoming {
            inc.sort_unstable();
        }
        let m = self.ahead_pairs.len();
        super::clear_for(&mut self.ahead, m);
        self.ahead.resize(m, None);
        // Each range's spans of the wall list (sorted by wall, then grain).
        self.wall_spans.resize(t, Vec::new());
        for spans in &mut self.wall_spans {
            spans.clear();
        }
        let (wa, wb) = (&wall_pairs.a, &wall_pairs.b);
        let mut s0 = 0;
        while s0 < wa.len() {
            let mut e0 = s0;
            while e0 < wa.len() && wa[e0] == wa[s0] {
                e0 += 1;
            }
            let block = &wb[s0..e0];
            for (r, &(lo, hi, _, _)) in self.ranges.iter().enumerate() {
                let s = s0 + block.partition_point(|&i| (i as usize) < lo);
                let e = s0 + block.partition_point(|&i| (i as usize) < hi);
                if e > s {
                    self.wall_spans[r].push((s as u32, e as u32));
                }
            }
            s0 = e0;
        }
        self.n = n;
        self.np = np;
        self.nwp = wall_pairs.len();
    }

    #[allow(unused_variables)]
    #[allow(clippy::too_many_arguments, clippy::type_complexity)]
    fn pair_pass(
        &mut self,
        kin: &Kin,
        law: &Law,
        pairs: &mut PairList,
        force: &mut [Vec3A],
        torque: &mut [Vec3A],
        record: bool,
        walls: WallJob,
        fuse: Option<&Fuse>,
        zeroed: bool,
        timing: bool,
    ) -> (PassStats, WallStats, Drifted, PassTimes) {
        #[cfg(all(feature = "parallel", not(target_arch = "wasm32")))]
        {
            use std::sync::Mutex;
            use std::sync::atomic::Ordering;
            let team = self.team.clone().expect("team");
            let (a, b) = (&pairs.a[..], &pairs.b[..]);
            let ranges = &self.ranges;
            debug_assert_eq!(ranges.len(), team.parts());
            // Each part's slices: its grains' force and torque, its pairs' records (the histories
            // come after the pairs across the cuts, see below).
            // On the stack (no allocation in the step): one slot per part, at most MAX_THREADS.
            let outs: [Mutex<Option<RangeOut>>; MAX_THREADS] = std::array::from_fn(|_| Mutex::new(None));
            let (mut f_rest, mut t_rest) = (force, torque);
            // The histories, and the results of the pairs across the cuts, as raw views: a pair
            // across a cut may be evaluated by another part than its range's, before any part
            // takes its range's slice of them.
            let hist = GrainField::new(&mut pairs.hist[..]);
            let ahead = GrainField::new(&mut self.ahead[..]);
            let mut rf_rest: &mut [Vec3] = if record { &mut pairs.force[..] } else { &mut [] };
            let mut rn_rest: &mut [Real] = if record { &mut pairs.normal[..] } else { &mut [] };
            for (slot, &(lo, hi, ks, ke)) in outs.iter().zip(ranges.iter()) {
                let (f, fr) = std::mem::take(&mut f_rest).split_at_mut(hi - lo);
                let (t, tr) = std::mem::take(&mut t_rest).split_at_mut(hi - lo);
                f_rest = fr;
                t_rest = tr;
                let (rf, rn) = if record {
                    let (rf, rfr) = std::mem::take(&mut rf_rest).split_at_mut(ke - ks);
                    let (rn, rnr) = std::mem::take(&mut rn_rest).split_at_mut(ke - ks);
                    rf_rest = rfr;
                    rn_rest = rnr;
                    (rf, rn)
                } else {
                    (&mut [][..], &mut [][..])
                };
                *slot.lock().unwrap_or_else(|e| e.into_inner()) =
                    Some(RangeOut { force: f, torque: t, hist: &mut [], rec_force: rf, rec_normal: rn });
            }
            let (arrived, stats) = (&self.arrived, &self.stats);
            arrived.store(0, Ordering::Relaxed);
            let (ahead_pairs, ahead_start, incoming, wall_spans) = (&self.ahead_pairs, &self.ahead_start, &self.incoming, &self.wall_spans);
            let (parts, m) = (team.parts(), ahead_pairs.len());
            let part0 = Mutex::new(PassTimes::default());
            let tangential = law.tangential;
            // One job. Part r evaluates the r-th share of the pairs across the cuts (whichever
            // ranges they belong to) and waits for every part to have done the same. Then it
            // starts its range's grains with the contributions of the earlier ranges' pairs and
            // runs the serial block pass.
            team.run(&|r| {
                let mut out = outs[r].lock().unwrap_or_else(|e| e.into_inner()).take().expect("one part per range");
                let (lo, _, ks, ke) = ranges[r];
                let share = r * m / parts..(r + 1) * m / parts;
                for (c, &k) in share.clone().zip(&ahead_pairs[share]) {
                    let k = k as usize;
                    // SAFETY: the shares are disjoint, so pair k's history and result are this
                    // part's alone here; no range's slice of the histories exists before every
                    // part has passed the wait below, and `ahead` is read only after it.
                    let (h, o) = unsafe { (&mut hist.range_mut(k, k + 1)[0], &mut ahead.range_mut(c, c + 1)[0]) };
                    *o = eval_pair(kin, law, &kin.grain(a[k] as usize), b[k] as usize, h);
                }
                arrived.fetch_add(1, Ordering::AcqRel);
                super::team::wait_until(team.yields(), || arrived.load(Ordering::Acquire) == parts);
                // SAFETY: every part has passed the wait: no one writes `ahead` or the histories
                // of other ranges' pairs any more, and range r's pairs [ks, ke) are its own.
                let (all, h) = unsafe { (std::slice::from_raw_parts(ahead.as_ptr(), m), hist.range_mut(ks, ke)) };
                out.hist = h;
                if !zeroed {
                    out.force.iter_mut().for_each(|f| *f = Vec3A::ZERO);
                    out.torque.iter_mut().for_each(|t| *t = Vec3A::ZERO);
                }
                for &(q, c) in &incoming[r] {
                    if let Some(o) = all[c as usize] {
                        out.force[q as usize - lo] -= o.force;
                        if tangential {
                            out.torque[q as usize - lo] -= o.tj;
                        }
                    }
                }
                let own = ahead_start[r] as usize..ahead_start[r + 1] as usize;
                let mine = &all[own.clone()];
                let reborrow = RangeOut {
                    force: &mut *out.force,
                    torque: &mut *out.torque,
                    hist: &mut *out.hist,
                    rec_force: &mut *out.rec_force,
                    rec_normal: &mut *out.rec_normal,
                };
                let first_outside = ahead_pairs[own].first().map_or(ke, |&k| k as usize);
                // SAFETY: range r's wall spans and its grains' blocks are its own (ranges are cut
                // at multiples of WALL_BLOCK; spans hold only the range's grains). With `fuse`:
                // every pair across a cut has been evaluated (waited for above), later ranges
                // read none of its grains, and `kin` was made with `GrainField::new`.
                let (st, ws, dr, tm) = unsafe {
                    range_pass(kin, law, (a, b), ranges[r], reborrow, mine, first_outside, walls, &wall_spans[r], fuse, timing && r == 0)
                };
                if r == 0 {
                    *part0.lock().unwrap_or_else(|e| e.into_inner()) = tm;
                }
                *stats[r].lock().unwrap_or_else(|e| e.into_inner()) = (st, ws, dr);
            });
            let mut total = PassStats::default();
            let mut wall_total = WallStats::default();
            let mut drifted = Drifted::default();
            for st in stats {
                let (st, ws, dr) = *st.lock().unwrap_or_else(|e| e.into_inner());
                total = total.then(st);
                wall_total = wall_total.merge(ws);
                drifted = drifted.merge(dr);
            }
            let part0 = *part0.lock().unwrap_or_else(|e| e.into_inner());
            (total, wall_total, drifted, part0)
        }
        #[cfg(not(all(feature = "parallel", not(target_arch = "wasm32"))))]
        {
            unreachable!("the parallel pass is only active with the `parallel` feature")
        }
    }

    /// Runs `f` on the grains' slices, in chunks on the team when active and the grains many enough
    /// to pay for the hand-over (measured: at 10,000 grains the parallel kick was slower), and combines the chunks'
    /// results with `combine` (which must not depend on the order: max, and).
    #[allow(unused_variables)]
    fn map_grains<M: Chunks + Send, R: Chunks + Send, T: Send + Sync + Copy>(
        &self,
        n: usize,
        m: M,
        r: R,
        f: &(dyn Fn(M, R) -> T + Sync),
        init: T,
        combine: &(dyn Fn(T, T) -> T + Sync),
    ) -> T {
        #[cfg(all(feature = "parallel", not(target_arch = "wasm32")))]
        if self.active() && n >= PARALLEL_INTEGRATION_MIN {
            use std::sync::Mutex;
            let team = self.team.as_ref().expect("team");
            let parts = team.parts();
            // On the stack (no allocation in the step): one slot per part, at most MAX_THREADS.
            let chunks: [Mutex<Option<(M, R)>>; MAX_THREADS] = std::array::from_fn(|_| Mutex::new(None));
            let (mut m, mut r) = (m, r);
            let mut left = n;
            // The pair pass's ranges when they cover these grains (each thread then integrates the
            // grains whose forces it summed, still in its cache), else equal chunks.
            let aligned = self.n == n && self.ranges.len() == parts;
            for (c, slot) in chunks.iter().enumerate().take(parts) {
                let len = if c + 1 == parts {
                    left
                } else if aligned {
                    self.ranges[c].1 - self.ranges[c].0
                } else {
                    n / parts
                };
                let (mh, mt) = m.split(len);
                let (rh, rt) = r.split(len);
                *slot.lock().unwrap_or_else(|e| e.into_inner()) = Some((mh, rh));
                m = mt;
                r = rt;
                left -= len;
            }
            let results: [Mutex<Option<T>>; MAX_THREADS] = std::array::from_fn(|_| Mutex::new(None));
            team.run(&|c| {
                let (m, r) = chunks[c].lock().unwrap_or_else(|e| e.into_inner()).take().expect("one part per chunk");
                *results[c].lock().unwrap_or_else(|e| e.into_inner()) = Some(f(m, r));
            });
            // In part order (the reductions used, max and and, do not depend on it anyway).
            return results
                .into_iter()
                .take(parts)
                .fold(init, |acc, r| combine(acc, r.into_inner().unwrap_or_else(|e| e.into_inner()).expect("every part ran")));
        }
        combine(init, f(m, r))
    }

    fn heap_bytes(&self) -> usize {
        self.ahead_pairs.capacity() * 4
            + self.ahead_start.capacity() * 4
            + self.ahead.capacity() * std::mem::size_of::<Ahead>()
            + self.incoming.iter().map(|v| v.capacity() * 8).sum::<usize>()
            + self.wall_spans.iter().map(|v| v.capacity() * 8).sum::<usize>()
    }
}

/// Names a material in an error when the world has several.
fn rename(e: Error, n: usize, k: usize) -> Error {
    match e {
        Error::InvalidParameter { name, value, valid } if n > 1 => {
            Error::InvalidParameter { name: format!("material[{k}].{name}"), value, valid }
        }
        e => e,
    }
}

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

    /// The forward search of a chunk's end against a binary search of the whole rest, on sorted
    /// lists with runs of equal grains, from every start and for every bound.
    #[test]
    fn first_from_is_the_binary_search() {
        let mut seed = 7u64;
        for len in [0usize, 1, 2, 3, 17, 200] {
            let mut a = Vec::with_capacity(len);
            let mut g = 0u32;
            for _ in 0..len {
                seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                g += (seed >> 62) as u32; // steps of 0 to 3: runs and gaps
                a.push(g);
            }
            for ke in [len, len / 2] {
                for k0 in 0..=ke {
                    for c in 0..=g as usize + 2 {
                        assert_eq!(first_from(&a, k0, ke, c), k0 + a[k0..ke].partition_point(|&i| (i as usize) < c), "{a:?} {k0} {ke} {c}");
                    }
                }
            }
        }
    }

    /// The lane passes against one contact at a time: on a settled packing of two materials (one
    /// frictionless, one stiffer) against five walls, with histories built up, the pair pass and
    /// the wall pass give the forces, torques, histories and wall sums of [`eval_pair_observed`]
    /// and [`eval_wall`] summed in list order, bit for bit, on every kernel this processor has
    /// (hardware gathers or loads), in both compilations of the pair pass (for ranges with every
    /// second grain inside, and for any range) and with the list split between them.
    #[test]
    fn lane_passes_equal_one_contact_at_a_time() {
        let grains = crate::scene::packing::parse_packing(include_str!("../../tests/data/packing-500.txt")).unwrap();
        let mut b = WorldBuilder::new(WorldConfig { checkpoint_interval: 0, ..Default::default() });
        let rough = b.material(Material { friction: 0.5, restitution: 0.5, ..Default::default() });
        let smooth = b.material(Material { friction: 0.0, youngs_modulus: 3e7, restitution: 0.7, ..Default::default() });
        for (k, (x, r)) in grains.iter().enumerate() {
            b.grain(*x, *r, if k % 3 == 0 { smooth } else { rough });
        }
        b.walls = super::super::walls::open_box(0.02, 0.02, 0.3);
        let mut w = b.build().unwrap();
        w.run(300).unwrap();
        assert!(w.stats().contacts > 300, "{} contacts", w.stats().contacts);
        assert!(w.s.pairs.hist.iter().filter(|h| **h != Vec3::ZERO).count() > 150);
        assert!(w.s.wall_pairs.hist.iter().filter(|h| **h != Vec3::ZERO).count() > 50);

        let p = &w.s.particles;
        let n = p.len();
        let kin = Kin::read(p);
        // One radius and one density: the pass also runs compiled for uniform grains.
        assert!(w.uniform.is_some());
        let law = |kernel, uniform: Option<(Real, Real)>, model| Law {
            params: &w.pair_params,
            nm: w.materials.len(),
            model,
            dt: w.config.dt,
            tangential: w.tangential,
            skip_frictionless: true,
            uniform,
            // With the uniform grains, also the prefetches of the large worlds.
            prefetch: uniform.is_some(),
            kernel,
        };
        let (pairs, wp) = (&w.s.pairs, &w.s.wall_pairs);
        let blocks = n.div_ceil(WALL_BLOCK);
        use crate::sim::material::{Damping, HistoryRotation, TangentialStiffness};
        // The default model (which the pair pass compiles with its choices known) and one that
        // differs in every choice.
        let other = ContactModel {
            damping: Damping::Constant { gamma_n: 1e-3, gamma_t: 5e-4 },
            tangential_stiffness: TangentialStiffness::Constant(2e4),
            history_rotation: HistoryRotation::ProjectRescale,
            tangential_history: TangentialHistory::Force,
            allow_attraction: false,
            tangential_damping: false,
        };
        assert_eq!(w.config.model, ContactModel::DEFAULT);
        for model in [&ContactModel::DEFAULT, &other] {
            // One contact at a time.
            let scalar = law(Kernel::Baseline, None, model);
            let (mut f, mut t, mut h, mut wh) = (vec![Vec3::ZERO; n], vec![Vec3::ZERO; n], pairs.hist.clone(), wp.hist.clone());
            let mut sums = vec![WallSum::default(); w.s.walls.len() * blocks];
            // The pass's counters: touching pairs, sliding ones, and the worst overlap (the first
            // pair of equals).
            let mut stats = PassStats::default();
            for (k, hk) in h.iter_mut().enumerate() {
                let (i, j) = (pairs.a[k] as usize, pairs.b[k] as usize);
                if let Some(o) = eval_pair_observed(&kin, &scalar, &kin.grain(i), j, hk, &mut NoObserver) {
                    stats.contacts += 1;
                    stats.sliding += o.sliding as usize;
                    if o.ratio > stats.worst.0 {
                        stats.worst = (o.ratio, i, j);
                    }
                    f[i] += o.force;
                    t[i] -= o.ti;
                    f[j] -= o.force;
                    t[j] -= o.tj;
                }
            }
            for (k, hk) in wh.iter_mut().enumerate() {
                let (wi, i) = (wp.a[k] as usize, wp.b[k] as usize);
                let (wall, pp) = (&w.s.walls[wi], &w.wall_params[wi * w.materials.len() + p.material[i] as usize]);
                if let Some((c, dist, _)) =
                    eval_wall(wall, i, &kin, pp, scalar.model, scalar.dt, hk, scalar.tangent_for(pp), &mut NoObserver)
                {
                    f[i] += c.force;
                    t[i] -= dist * wall.normal.cross(c.tangential);
                    let s = &mut sums[wi * blocks + i / WALL_BLOCK];
                    s.force -= c.force;
                    s.normal += c.normal;
                    s.tangential += c.tangential.length();
                }
            }
            // The passes, on each kernel.
            // The first entry whose bits differ, if any.
            let differ = |a: &[Vec3], b: &[Vec3]| {
                let bits = |v: &Vec3| [v.x, v.y, v.z].map(f64::to_bits);
                (0..a.len().max(b.len()))
                    .find(|&k| a.get(k).map(bits) != b.get(k).map(bits))
                    .map(|k| (k, a.get(k).copied(), b.get(k).copied()))
            };
            // Every kernel this processor runs (the baseline always; the others are forced in
            // turn, whatever `GRAINLAB_SIMD` says).
            let kernels = Kernel::all();
            assert_eq!(kernels[0], Kernel::Baseline);
            println!("lane passes checked on: {}", kernels.iter().map(|k| k.path().to_string()).collect::<Vec<_>>().join(", "));
            // Each kernel three ways: the compilation for pairs inside, the general one, and the
            // list split between them at its middle; each with the radii and masses loaded and taken
            // as the grains' common ones.
            let ways =
                kernels.into_iter().flat_map(|k| [(k, 0), (k, 1), (k, 2)]).flat_map(|(k, way)| [(k, way, None), (k, way, w.uniform)]);
            for (kernel, way, uniform) in ways {
                let law = law(kernel, uniform, model);
                let (mut lf, mut lt, mut lh, mut lwh) = (vec![Vec3A::ZERO; n], vec![Vec3A::ZERO; n], pairs.hist.clone(), wp.hist.clone());
                let mut lsums = vec![WallSum::default(); sums.len()];
                let out = RangeOut { force: &mut lf, torque: &mut lt, hist: &mut lh, rec_force: &mut [], rec_normal: &mut [] };
                let range = (0, n, 0, pairs.len());
                let lstats = match way {
                    0 | 1 => block_pass_as(&kin, &law, &pairs.a, &pairs.b, range, out, &[], way == 0),
                    _ => block_pass(&kin, &law, &pairs.a, &pairs.b, range, out, &[], pairs.len() / 2),
                };
                let out = WallOut {
                    hist: lwh.as_mut_ptr(),
                    rec_force: std::ptr::null_mut(),
                    rec_normal: std::ptr::null_mut(),
                    record: false,
                    sums: lsums.as_mut_ptr(),
                    blocks,
                };
                // SAFETY: one call over the whole list; the pointers are into live vectors of the
                // list's and the sums' lengths.
                let job = WallJob { walls: &w.s.walls, params: &w.wall_params, list: (&wp.a, &wp.b), out };
                unsafe { wall_pass(&kin, &law, job, &[(0, wp.len() as u32)], 0, &mut lf, &mut lt) };
                let kernel = format!("{kernel:?}, way {way}, uniform {uniform:?}, {model:?}");
                let (lf, lt): (Vec<Vec3>, Vec<Vec3>) = (lf.iter().map(|v| v.get()).collect(), lt.iter().map(|v| v.get()).collect());
                assert_eq!(differ(&lf, &f), None, "forces, {kernel}");
                assert_eq!(differ(&lt, &t), None, "torques, {kernel}");
                assert_eq!(differ(&lh, &h), None, "pair histories, {kernel}");
                assert_eq!(differ(&lwh, &wh), None, "wall histories, {kernel}");
                assert_eq!(lsums, sums, "wall sums, {kernel}");
                assert_eq!(
                    (lstats.contacts, lstats.sliding, lstats.worst.0.to_bits(), lstats.worst.1, lstats.worst.2),
                    (stats.contacts, stats.sliding, stats.worst.0.to_bits(), stats.worst.1, stats.worst.2),
                    "pass counters, {kernel}"
                );
            }
            assert!(stats.sliding > 0 && stats.worst.0 > 0.0, "the scene has sliding contacts and overlaps");
        }
    }
}
