//! The Janssen silo: grains rained into an open-top L × W box, settled, optionally loaded by a
//! frictionless piston lid, the wall friction mobilised by slowly lowering the floor, and the
//! stress measured against depth.
//!
//! Preparation decides the stress state (see the anchors' LIGGGHTS/LAMMPS runs): a collapsed tall
//! lattice jams with σ_yy peaking at mid-depth, and after any pour the side-wall friction is barely
//! mobilised. So the fill rains grains in from above the current free surface at a controlled
//! rate (seeded), and before measuring the wall friction is mobilised, as experiments do: by
//! default the four side walls slide up by `mobilize` = one grain diameter at a quasi-static
//! speed, so that every grain–wall contact slides and the friction on the grains points up along
//! the whole height — Janssen's premise of walls at incipient failure.
//!
//! Measured on the 10,000-grain default column (≈ 9 y0 tall), which is why the defaults are so:
//! - lowering the floor by 0.1 d (`mobilize_by = floor`, the piston of Vanel & Clément 1999 and
//!   Ovarlez et al. 2003) only reaches the grains within about y0 of the floor; the walls hold the
//!   column above, the top 20 mm kept a mobilisation of −0.02 … −0.11 and σ_yy peaked at mid-depth
//!   (420 Pa at 55 mm against 250–270 Pa below);
//! - sliding the walls up by only 0.1 d lifts the light top grains with the walls, which fall back
//!   when they stop: the same unmobilised top and mid-depth peak (412 Pa at 54 mm);
//! - sliding them by 1 d mobilises the whole height (≈ 0.5 in every slab) and σ_yy rises
//!   monotonically to saturation.

use super::params::{KeySpec, SceneParams, parse_count, parse_real};
use crate::error::{Error, Result, check, check_positive};
use crate::math::{Real, Vec3};
use crate::rng::Rng;
use crate::sim::{Material, Wall, World, WorldConfig, open_box};

/// Parameters of the silo scene (defaults: the course's silo, the anchors' scene).
#[derive(Clone, Debug, PartialEq)]
pub struct SiloParams {
    /// Number of grains. Default: `10000`.
    pub count: u64,
    /// Grain radius r (m). Default: `1e-3`.
    pub radius: Real,
    /// Grain material: E = 1e7 Pa, ν = 0.3, ρ = 2500 kg/m³, e = 0.5, μ_g = 0.5 by default.
    pub material: Material,
    /// Side-wall and floor friction μ_w. Default: `0.5`.
    pub wall_friction: Real,
    /// Box length L along x (m). Default: `0.02`.
    pub length: Real,
    /// Box width W along z (m). Default: `0.02`.
    pub width: Real,
    /// Top load Q0 applied by a frictionless piston lid (Pa). Default: `0` (no lid).
    pub top_pressure: Real,
    /// Seed of the pour. Default: `1`.
    pub seed: u64,
    /// Time step (s). Default: `4e-6` (≈ t_c/56 at 1 m/s).
    pub dt: Real,
    /// Verlet skin (m). Default: 0.1 d = `2e-4`.
    pub skin: Real,
    /// Motion (side walls up, or floor down) that mobilises the wall friction (m). Default: 1 d = `2e-3`.
    pub mobilize: Real,
    /// Speed of the mobilising motion (m/s); quasi-static (inertial number ~ 3e-3). Default: `0.005`.
    pub mobilize_speed: Real,
    /// What moves to mobilise the wall friction. Default: [`Mobilize::Walls`].
    pub mobilize_by: Mobilize,
    /// Speed at which grains are rained in (m/s, downwards). Default: `0.5`.
    pub pour_speed: Real,
    /// Height above the estimated free surface where grains are released (m). Default: 5 d = `0.01`.
    pub drop_height: Real,
    /// Fraction of a close-packed layer released per batch. Default: `0.3`.
    pub batch_fraction: Real,
    /// Settled when the mean kinetic energy per grain is below this (J). Default: 1e-4 m g d.
    pub settle_energy: Option<Real>,
    /// Longest settling phase (s) before measuring anyway (reported). Default: `1.0`.
    pub max_settle_time: Real,
    /// Slab thickness of the stress profile (m). Default: 2 d = `4e-3`.
    pub slab: Real,
    /// Stress samples averaged in the measurement, and steps between them. Default: `10`, `250`.
    pub samples: u64,
    /// Steps between measurement samples. Default: `250`.
    pub sample_interval: u64,
    /// Worker threads of the step (needs the `parallel` feature; same results). Default: `1`.
    pub threads: usize,
    /// Largest dt allowed, as a fraction of the critical step (0 < f ≤ 1). Default: `0.3`
    /// ([`crate::sim::Guard::DEFAULT_DT_FRACTION`]).
    pub max_dt_fraction: Real,
}

impl Default for SiloParams {
    fn default() -> Self {
        SiloParams {
            count: 10_000,
            radius: 1e-3,
            material: Material::default(),
            wall_friction: 0.5,
            length: 0.02,
            width: 0.02,
            top_pressure: 0.0,
            seed: 1,
            dt: 4e-6,
            skin: 2e-4,
            mobilize: 2e-3,
            mobilize_speed: 0.005,
            mobilize_by: Mobilize::Walls,
            pour_speed: 0.5,
            drop_height: 0.01,
            batch_fraction: 0.3,
            settle_energy: None,
            max_settle_time: 1.0,
            slab: 4e-3,
            samples: 10,
            sample_interval: 250,
            threads: 1,
            max_dt_fraction: crate::sim::Guard::DEFAULT_DT_FRACTION,
        }
    }
}

const KEYS: &[KeySpec] = &[
    KeySpec { name: "count", unit: "", doc: "number of grains (default 10000)" },
    KeySpec { name: "radius", unit: "m", doc: "grain radius (default 1e-3)" },
    KeySpec { name: "density", unit: "kg/m³", doc: "grain density (default 2500)" },
    KeySpec { name: "youngs_modulus", unit: "Pa", doc: "Young's modulus (default 1e7)" },
    KeySpec { name: "poisson_ratio", unit: "", doc: "Poisson's ratio (default 0.3)" },
    KeySpec { name: "restitution", unit: "", doc: "coefficient of restitution (default 0.5)" },
    KeySpec { name: "friction", unit: "", doc: "grain friction μ_g (default 0.5)" },
    KeySpec { name: "wall_friction", unit: "", doc: "wall friction μ_w (default 0.5)" },
    KeySpec { name: "length", unit: "m", doc: "box length L along x (default 0.02)" },
    KeySpec { name: "width", unit: "m", doc: "box width W along z (default 0.02)" },
    KeySpec { name: "top_pressure", unit: "Pa", doc: "top load Q0 by a frictionless piston (default 0)" },
    KeySpec { name: "seed", unit: "", doc: "seed of the pour (default 1)" },
    KeySpec { name: "dt", unit: "s", doc: "time step (default 4e-6)" },
    KeySpec { name: "skin", unit: "m", doc: "Verlet skin (default 2e-4)" },
    KeySpec { name: "mobilize", unit: "m", doc: "motion that mobilises the wall friction (default 2e-3)" },
    KeySpec { name: "mobilize_speed", unit: "m/s", doc: "speed of the mobilising motion (default 0.005)" },
    KeySpec { name: "mobilize_by", unit: "text", doc: "walls (slide up, default) or floor (lower)" },
    KeySpec { name: "pour_speed", unit: "m/s", doc: "release speed of the rain (default 0.5)" },
    KeySpec { name: "drop_height", unit: "m", doc: "release height above the free surface (default 0.01)" },
    KeySpec { name: "batch_fraction", unit: "", doc: "fraction of a layer per batch (default 0.3)" },
    KeySpec { name: "settle_energy", unit: "J", doc: "settled below this KE per grain (default 1e-4 m g d)" },
    KeySpec { name: "max_settle_time", unit: "s", doc: "longest settling phase (default 1)" },
    KeySpec { name: "slab", unit: "m", doc: "slab thickness of the profile (default 4e-3)" },
    KeySpec { name: "samples", unit: "", doc: "stress samples averaged (default 10)" },
    KeySpec { name: "sample_interval", unit: "", doc: "steps between samples (default 250)" },
    KeySpec { name: "threads", unit: "", doc: "worker threads, same results (default 1)" },
    KeySpec { name: "max_dt_fraction", unit: "", doc: "largest dt as a fraction of the critical step (default 0.3)" },
];

impl SceneParams for SiloParams {
    fn keys() -> &'static [KeySpec] {
        KEYS
    }
    fn set(&mut self, key: &str, value: &str) -> Result<()> {
        if let Some(r) = super::params::set_material_key(&mut self.material, key, value) {
            return r;
        }
        match key {
            "count" => self.count = parse_count(key, value)?,
            "radius" => self.radius = parse_real(key, value)?,
            "wall_friction" => self.wall_friction = parse_real(key, value)?,
            "length" => self.length = parse_real(key, value)?,
            "width" => self.width = parse_real(key, value)?,
            "top_pressure" => self.top_pressure = parse_real(key, value)?,
            "seed" => self.seed = parse_count(key, value)?,
            "dt" => self.dt = parse_real(key, value)?,
            "skin" => self.skin = parse_real(key, value)?,
            "mobilize" => self.mobilize = parse_real(key, value)?,
            "mobilize_speed" => self.mobilize_speed = parse_real(key, value)?,
            "mobilize_by" => {
                self.mobilize_by = match super::params::parse_choice(key, value, &["walls", "floor"])? {
                    "walls" => Mobilize::Walls,
                    _ => Mobilize::Floor,
                }
            }
            "pour_speed" => self.pour_speed = parse_real(key, value)?,
            "drop_height" => self.drop_height = parse_real(key, value)?,
            "batch_fraction" => self.batch_fraction = parse_real(key, value)?,
            "settle_energy" => self.settle_energy = Some(parse_real(key, value)?),
            "max_settle_time" => self.max_settle_time = parse_real(key, value)?,
            "slab" => self.slab = parse_real(key, value)?,
            "samples" => self.samples = parse_count(key, value)?,
            "sample_interval" => self.sample_interval = parse_count(key, value)?,
            "threads" => self.threads = parse_count(key, value)? as usize,
            "max_dt_fraction" => self.max_dt_fraction = parse_real(key, value)?,
            _ => return Err(Self::unknown(key)),
        }
        Ok(())
    }
}

/// How the wall friction is mobilised before measuring.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mobilize {
    /// The four side walls slide up by `mobilize` (every wall contact slides at once).
    Walls,
    /// The floor is lowered by `mobilize` (reaches about y0 above the floor).
    Floor,
}

/// Index of the floor among the box walls.
pub const FLOOR: usize = 0;
/// Indices of the four side walls.
pub const SIDE_WALLS: [usize; 4] = [1, 2, 3, 4];

impl SiloParams {
    /// The loaded silo: Q0 = σ0 of Janssen's theory with K = 0.5 unless `top_pressure` is set
    /// afterwards (σ0 = φ ρ g y0, φ = 0.6 assumed before the packing exists).
    pub fn loaded() -> SiloParams {
        let mut p = SiloParams::default();
        p.top_pressure =
            crate::analysis::janssen::Janssen::theory(0.6, p.material.density, p.wall_friction, 0.5, p.length, p.width, p.radius).sigma0;
        p
    }

    /// Checks every parameter against its range.
    pub fn check(&self) -> Result<()> {
        self.material.validate("")?;
        check_positive("radius", self.radius, "m")?;
        check("wall_friction", self.wall_friction, self.wall_friction >= 0.0, "μ_w ≥ 0")?;
        let d = 2.0 * self.radius;
        check("length", self.length, self.length > 2.0 * d, &format!("> 2 grain diameters = {:.3e} m", 2.0 * d))?;
        check("width", self.width, self.width > 2.0 * d, &format!("> 2 grain diameters = {:.3e} m", 2.0 * d))?;
        check("top_pressure", self.top_pressure, self.top_pressure >= 0.0, "Q0 ≥ 0 Pa")?;
        check_positive("dt", self.dt, "s")?;
        check("max_dt_fraction", self.max_dt_fraction, self.max_dt_fraction > 0.0 && self.max_dt_fraction <= 1.0, "0 < fraction ≤ 1")?;
        check_positive("skin", self.skin, "m")?;
        check("mobilize", self.mobilize, self.mobilize >= 0.0, "≥ 0 m")?;
        check_positive("mobilize_speed", self.mobilize_speed, "m/s")?;
        check("pour_speed", self.pour_speed, self.pour_speed >= 0.0, "≥ 0 m/s")?;
        check_positive("drop_height", self.drop_height, "m")?;
        check("batch_fraction", self.batch_fraction, self.batch_fraction > 0.0 && self.batch_fraction <= 0.5, "0 < fraction ≤ 0.5")?;
        if let Some(e) = self.settle_energy {
            check_positive("settle_energy", e, "J")?;
        }
        check_positive("max_settle_time", self.max_settle_time, "s")?;
        check("slab", self.slab, self.slab >= self.radius, &format!("≥ the grain radius {:.3e} m", self.radius))?;
        check("count", self.count as f64, self.count >= 1 && self.count <= 5_000_000, "1 ≤ count ≤ 5,000,000")?;
        Ok(())
    }

    /// Mass of one grain (kg).
    pub fn grain_mass(&self) -> Real {
        self.material.density * 4.0 / 3.0 * std::f64::consts::PI * self.radius * self.radius * self.radius
    }

    /// The settling threshold on the mean kinetic energy per grain (J).
    pub fn settle_threshold(&self) -> Real {
        self.settle_energy.unwrap_or(1e-4 * self.grain_mass() * crate::sim::world::STANDARD_GRAVITY * 2.0 * self.radius)
    }

    /// Settings of the silo's world.
    pub fn config(&self) -> WorldConfig {
        WorldConfig {
            dt: self.dt,
            skin: Some(self.skin),
            expected_max_speed: (self.pour_speed * self.pour_speed + 2.0 * 9.81 * self.drop_height).sqrt().max(1.0),
            threads: self.threads,
            guard: crate::sim::Guard { max_dt_fraction: self.max_dt_fraction, ..Default::default() },
            ..Default::default()
        }
    }

    /// An empty box: floor and four side walls, all of the grains' material with friction μ_w
    /// (as the anchors' decks set them up: walls get the grains' E and ν). Refused when `dt`
    /// exceeds the allowed fraction of the critical step of the grains to be poured (at the pour's
    /// impact speed), so that a run that cannot work stops before its first step.
    pub fn empty_world(&self) -> Result<World> {
        self.check()?;
        let mut walls = open_box(self.length, self.width, self.wall_friction);
        for w in &mut walls {
            w.material = Some(0);
        }
        let world = World::new(self.config(), vec![self.material.clone()], Default::default(), walls)?;
        world.check_grain_time_step(self.radius, 0, self.pour_speed)?;
        Ok(world)
    }

    /// The critical step of this scene's grains in its box (s) and the criterion that binds, at
    /// the pour's impact speed.
    pub fn critical_step(&self) -> Result<(Real, &'static str)> {
        let mut p = self.clone();
        p.max_dt_fraction = 1.0;
        p.dt = Real::MIN_POSITIVE;
        let world = p.empty_world()?;
        Ok(world.critical_step_for_grain(self.radius, 0, self.pour_speed).limit())
    }

    /// A world holding the grains of a packing (all of this scene's material; radii from the file).
    pub fn world_from_packing(&self, grains: &[(Vec3, Real)]) -> Result<World> {
        self.world_from_packing_with(grains, self.config())
    }

    /// [`SiloParams::world_from_packing`] with other settings of the world.
    pub fn world_from_packing_with(&self, grains: &[(Vec3, Real)], config: WorldConfig) -> Result<World> {
        self.check()?;
        let mut walls = open_box(self.length, self.width, self.wall_friction);
        for w in &mut walls {
            w.material = Some(0);
        }
        let mut particles = crate::sim::Particles::default();
        for (x, r) in grains {
            particles.push(*x, Vec3::ZERO, Vec3::ZERO, *r, self.material.density, 0);
        }
        World::new(config, vec![self.material.clone()], particles, walls)
    }
}

/// The phases of a silo run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Raining grains in.
    Pouring,
    /// Waiting for the kinetic energy to fall below the threshold.
    Settling,
    /// Lowering the piston lid onto the packing until it carries Q0.
    Loading,
    /// Lowering the floor by `mobilize`.
    Mobilizing,
    /// Settling after the floor stopped.
    Relaxing,
    /// Averaging stress samples.
    Measuring,
    /// Finished.
    Done,
}

impl Phase {
    /// A short name.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Pouring => "pouring",
            Phase::Settling => "settling",
            Phase::Loading => "loading",
            Phase::Mobilizing => "mobilizing",
            Phase::Relaxing => "relaxing",
            Phase::Measuring => "measuring",
            Phase::Done => "done",
        }
    }
}

/// A silo run, advanced in chunks so that the CLI shows progress and the app keeps its frame rate.
pub struct Silo {
    /// The parameters.
    pub params: SiloParams,
    /// The world.
    pub world: World,
    phase: Phase,
    rng: Rng,
    next_batch: Real,
    phase_start: Real,
    /// Whether each settling phase ended below the threshold (false: stopped at `max_settle_time`).
    pub settled: Vec<bool>,
    /// Wall mobilisation after the pour settled (before lowering the floor).
    pub mobilization_before: Option<crate::analysis::stress::WallMobilization>,
    lid: Option<usize>,
    samples_taken: u64,
    next_sample: u64,
    /// Accumulated profile samples.
    pub accumulator: crate::analysis::stress::ProfileAccumulator,
    balance: ForceBalance,
}

impl Silo {
    /// A silo that pours `params.count` grains into an empty box.
    pub fn new(params: SiloParams) -> Result<Silo> {
        let world = params.empty_world()?;
        Ok(Silo::with_world(params, world, Phase::Pouring))
    }

    /// A silo that starts from a settled packing (skips the pour).
    pub fn from_packing(params: SiloParams, grains: &[(Vec3, Real)]) -> Result<Silo> {
        let world = params.world_from_packing(grains)?;
        Ok(Silo::with_world(params, world, Phase::Settling))
    }

    fn with_world(params: SiloParams, world: World, phase: Phase) -> Silo {
        let rng = Rng::new(params.seed);
        let accumulator = crate::analysis::stress::ProfileAccumulator::new(params.slab);
        Silo {
            params,
            world,
            phase,
            rng,
            next_batch: 0.0,
            phase_start: 0.0,
            settled: Vec::new(),
            mobilization_before: None,
            lid: None,
            samples_taken: 0,
            next_sample: 0,
            accumulator,
            balance: ForceBalance::default(),
        }
    }

    /// The current phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Index of the piston lid, if any.
    pub fn lid(&self) -> Option<usize> {
        self.lid
    }

    /// Fraction of the run done, roughly (for progress bars).
    pub fn progress(&self) -> Real {
        let n = self.world.particles().len() as Real / self.params.count as Real;
        match self.phase {
            Phase::Pouring => 0.6 * n,
            Phase::Settling => 0.65,
            Phase::Loading => 0.7,
            Phase::Mobilizing => 0.75,
            Phase::Relaxing => 0.85,
            Phase::Measuring => 0.9 + 0.1 * self.samples_taken as Real / self.params.samples.max(1) as Real,
            Phase::Done => 1.0,
        }
    }

    /// Height of the grains' top (the highest grain's top) (m).
    pub fn top(&self) -> Real {
        let p = self.world.particles();
        (0..p.len()).map(|i| p.x[i].y + p.radius[i]).fold(0.0, Real::max)
    }

    /// Advances up to `max_steps` steps through the phases; returns the phase reached.
    pub fn advance(&mut self, max_steps: u64) -> Result<Phase> {
        let mut done = 0;
        while done < max_steps && self.phase != Phase::Done {
            match self.phase {
                Phase::Pouring => {
                    if self.world.time() >= self.next_batch {
                        self.pour_batch()?;
                    }
                    self.world.step()?;
                    done += 1;
                    if self.world.particles().len() as u64 >= self.params.count {
                        self.enter(Phase::Settling);
                    }
                }
                Phase::Settling | Phase::Relaxing => {
                    done += self.run_to_multiple(50, max_steps - done)?;
                    if self.world.steps().is_multiple_of(50) {
                        let n = self.world.particles().len().max(1) as Real;
                        let calm = self.world.particles().kinetic_energy() / n < self.params.settle_threshold();
                        let timeout = self.world.time() - self.phase_start > self.params.max_settle_time;
                        if calm || timeout {
                            self.settled.push(calm);
                            if self.phase == Phase::Settling {
                                self.mobilization_before = Some(crate::analysis::stress::wall_mobilization(&self.world, &SIDE_WALLS));
                                if self.params.top_pressure > 0.0 && self.lid.is_none() {
                                    self.start_lid()?;
                                    self.enter(Phase::Loading);
                                } else {
                                    self.start_mobilizing()?;
                                }
                            } else {
                                self.world.set_record_forces(true);
                                self.next_sample = self.world.steps();
                                self.enter(Phase::Measuring);
                            }
                        }
                    }
                }
                Phase::Loading => {
                    done += self.run_to_multiple(50, max_steps - done)?;
                    if self.world.steps().is_multiple_of(50) {
                        let l = self.lid.unwrap();
                        let target = self.params.top_pressure * self.params.length * self.params.width;
                        let push = -self.world.walls()[l].force.dot(self.world.walls()[l].normal);
                        let n = self.world.particles().len().max(1) as Real;
                        let calm = self.world.particles().kinetic_energy() / n < self.params.settle_threshold();
                        let timeout = self.world.time() - self.phase_start > self.params.max_settle_time;
                        if (calm && (push - target).abs() < 0.02 * target) || timeout {
                            self.settled.push(calm);
                            self.start_mobilizing()?;
                        }
                    }
                }
                Phase::Mobilizing => {
                    self.world.step()?;
                    done += 1;
                    let moved = match self.params.mobilize_by {
                        Mobilize::Floor => -self.world.walls()[FLOOR].point.y,
                        Mobilize::Walls => self.world.walls()[SIDE_WALLS[0]].point.y,
                    };
                    if moved >= self.params.mobilize {
                        for w in self.mobilizing_walls() {
                            self.world.set_wall_velocity(w, Vec3::ZERO)?;
                        }
                        self.enter(Phase::Relaxing);
                    }
                }
                Phase::Measuring => {
                    if self.world.steps() >= self.next_sample {
                        let mut sw = crate::sim::timers::Stopwatch::start(self.world.config().timing);
                        self.accumulator.add(&self.world, self.params.length, self.params.width);
                        let b = ForceBalance::of(self);
                        self.balance.floor += b.floor;
                        self.balance.wall_friction += b.wall_friction;
                        self.balance.lid += b.lid;
                        self.balance.weight += b.weight;
                        self.world.timers_mut().analysis += sw.lap();
                        self.samples_taken += 1;
                        self.next_sample = self.world.steps() + self.params.sample_interval;
                        if self.samples_taken >= self.params.samples {
                            self.enter(Phase::Done);
                            break;
                        }
                    }
                    // On to the next sample.
                    let n = self.next_sample.saturating_sub(self.world.steps()).clamp(1, max_steps - done);
                    self.world.run(n)?;
                    done += n;
                }
                Phase::Done => break,
            }
        }
        Ok(self.phase)
    }

    /// Runs to the next step count that is a multiple of `every`, at most `left` steps (at least
    /// one); returns the steps run.
    fn run_to_multiple(&mut self, every: u64, left: u64) -> Result<u64> {
        let n = (every - self.world.steps() % every).min(left);
        self.world.run(n)?;
        Ok(n)
    }

    fn enter(&mut self, phase: Phase) {
        self.phase = phase;
        self.phase_start = self.world.time();
    }

    fn mobilizing_walls(&self) -> Vec<usize> {
        match self.params.mobilize_by {
            Mobilize::Floor => vec![FLOOR],
            Mobilize::Walls => SIDE_WALLS.to_vec(),
        }
    }

    fn start_mobilizing(&mut self) -> Result<()> {
        if self.params.mobilize > 0.0 {
            let v = match self.params.mobilize_by {
                Mobilize::Floor => -self.params.mobilize_speed,
                Mobilize::Walls => self.params.mobilize_speed,
            };
            for w in self.mobilizing_walls() {
                self.world.set_wall_velocity(w, Vec3::new(0.0, v, 0.0))?;
            }
            self.enter(Phase::Mobilizing);
        } else {
            self.enter(Phase::Relaxing);
        }
        Ok(())
    }

    fn start_lid(&mut self) -> Result<()> {
        let top = self.top();
        let mut lid = Wall::new("lid", Vec3::new(0.0, top + 0.5 * self.params.skin, 0.0), -Vec3::Y, 0.0);
        lid.material = Some(0);
        let target = self.params.top_pressure * self.params.length * self.params.width;
        lid.servo = Some(crate::sim::walls::Servo { target_force: target, max_speed: 0.02 });
        self.lid = Some(self.world.add_wall(lid)?);
        Ok(())
    }

    /// Releases one batch of grains above the estimated free surface, at random (seeded)
    /// positions that do not overlap each other or grains already there.
    fn pour_batch(&mut self) -> Result<()> {
        let p = &self.params;
        let r = p.radius;
        let d = 2.0 * r;
        let n_now = self.world.particles().len();
        let remaining = p.count as usize - n_now;
        // A close-packed layer one diameter thick holds ≈ 0.6 L W d / (π d³/6) grains.
        let layer = 0.6 * p.length * p.width * d / (std::f64::consts::PI * d * d * d / 6.0);
        let batch = ((p.batch_fraction * layer).ceil() as usize).clamp(1, remaining);
        let grain_volume = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        let surface = n_now as Real * grain_volume / (0.6 * p.length * p.width);
        let y0 = surface + p.drop_height + r;
        let existing: Vec<Vec3> = {
            let q = self.world.particles();
            (0..q.len()).filter(|&i| q.x[i].y > y0 - d).map(|i| q.x[i]).collect()
        };
        let mut placed: Vec<Vec3> = Vec::with_capacity(batch);
        let margin = 1.001 * r;
        let mut attempts = 0;
        while placed.len() < batch && attempts < 50 * batch {
            attempts += 1;
            let x =
                Vec3::new(self.rng.range(margin, p.length - margin), self.rng.range(y0, y0 + d), self.rng.range(margin, p.width - margin));
            let clear = |q: &Vec3| (*q - x).length_squared() >= (1.001 * d) * (1.001 * d);
            if existing.iter().all(clear) && placed.iter().all(clear) {
                placed.push(x);
            }
        }
        for x in placed {
            self.world.add_grain(x, Vec3::new(0.0, -p.pour_speed, 0.0), Vec3::ZERO, r, 0)?;
        }
        // The next batch when this one has fallen one diameter.
        let fall = if p.pour_speed > 0.0 { d / p.pour_speed } else { (2.0 * d / 9.81).sqrt() };
        self.next_batch = self.world.time() + fall;
        Ok(())
    }

    /// Runs to the end, calling `progress` every `chunk` steps.
    pub fn run(&mut self, chunk: u64, progress: &mut dyn FnMut(&Silo)) -> Result<()> {
        while self.phase != Phase::Done {
            self.advance(chunk)?;
            progress(self);
        }
        Ok(())
    }

    /// The force balance averaged over the measurement samples (the last step's before any).
    pub fn force_balance(&self) -> ForceBalance {
        if self.samples_taken == 0 {
            return ForceBalance::of(self);
        }
        let n = self.samples_taken as Real;
        let b = self.balance;
        ForceBalance { floor: b.floor / n, wall_friction: b.wall_friction / n, lid: b.lid / n, weight: b.weight / n }
    }

    /// The measured profile (average of the samples taken).
    pub fn profile(&self) -> Result<crate::analysis::stress::Profile> {
        self.accumulator.profile().ok_or_else(|| Error::Scene("no stress samples taken yet".into()))
    }
}

/// The vertical force balance of a settled silo (N): floor + side-wall friction against the
/// grains' weight + the lid's load.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ForceBalance {
    /// Upward force of the floor on the grains.
    pub floor: Real,
    /// Upward friction of the side walls on the grains.
    pub wall_friction: Real,
    /// Downward force of the lid on the grains.
    pub lid: Real,
    /// Weight of the grains.
    pub weight: Real,
}

impl ForceBalance {
    /// Of the silo's last step (see [`Silo::force_balance`] for the average over the samples).
    pub fn of(silo: &Silo) -> ForceBalance {
        let w = &silo.world;
        let p = w.particles();
        let weight: Real = (0..p.len()).map(|i| p.mass(i)).sum::<Real>() * -w.config().gravity.y;
        let floor = w.walls()[FLOOR].push();
        let wall_friction: Real = SIDE_WALLS.iter().map(|&k| -w.walls()[k].force.y).sum();
        let lid = silo.lid().map_or(0.0, |l| w.walls()[l].push());
        ForceBalance { floor, wall_friction, lid, weight }
    }

    /// (floor + wall friction) / (weight + lid) − 1.
    pub fn residual(&self) -> Real {
        (self.floor + self.wall_friction) / (self.weight + self.lid) - 1.0
    }
}

/// The golden scene of the determinism tests (native and in the browser): 120 grains rained into
/// a 10 mm box with friction and damping, `steps` steps; returns the state hash.
pub fn golden_hash(steps: u64) -> Result<u64> {
    let mut p = SiloParams::default();
    p.set_all([("count", "120"), ("length", "0.01"), ("width", "0.01"), ("seed", "42")])?;
    let mut s = Silo::new(p)?;
    s.advance(steps)?;
    Ok(s.world.state_hash())
}
