//! The Janssen silo: grains rained into an open-top L × W box, settled, optionally loaded by a
//! frictionless piston lid, the wall friction mobilised (by default the four side walls slide up
//! by one grain diameter at a quasi-static speed, so that every grain–wall contact slides and the
//! friction on the grains points up along the whole height: Janssen's premise of walls at
//! incipient failure), and the stress measured against depth.
//!
//! Preparation decides the stress state: a collapsed tall lattice jams with σ_yy peaking at
//! mid-depth, and after any pour the side-wall friction is barely mobilised. So the fill rains
//! grains in from above the current free surface at a controlled rate (seeded), and the wall
//! friction is mobilised before measuring, as experiments do. The README's silo section gives the
//! measurements behind the defaults (lowering the floor, or sliding the walls by only 0.1 d,
//! leaves the top unmobilised and a mid-depth peak).

mod outputs;
mod params;
mod persist;

use super::params::SceneParams;

pub use outputs::{Measured, outputs};
pub use params::{Mobilize, SiloParams};
pub use persist::STATE_KIND;

use crate::error::{Error, Result};
use crate::math::{Real, Vec3};
use crate::rng::Rng;
use crate::sim::world::STANDARD_GRAVITY;
use crate::sim::{BoxWalls, Wall, World};

/// The scene's name of the silo.
pub const PLAIN: &str = "silo";
/// The scene's name of the silo with a piston lid carrying Q0 (default 2 σ0).
pub const LOADED: &str = "silo-loaded";

/// The phases of a silo run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Raining grains in.
    Pouring,
    /// Waiting for the kinetic energy to fall below the threshold.
    Settling,
    /// Lowering the piston lid onto the packing until it carries Q0.
    Loading,
    /// Moving the side walls up (or the floor down) by `mobilize`.
    Mobilizing,
    /// Settling after the mobilising motion stopped.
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
#[derive(Clone)]
pub struct Silo {
    /// The scene's name: [`PLAIN`], or [`LOADED`] when run as the loaded silo (its state files
    /// and summary say which).
    pub scene: &'static str,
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
    /// Wall mobilisation after the pour settled (before the mobilising motion).
    pub mobilization_before: Option<crate::analysis::profile::WallMobilization>,
    /// The box's walls in the world (the lid once it is added).
    walls: BoxWalls,
    samples_taken: u64,
    next_sample: u64,
    /// Accumulated profile samples.
    pub accumulator: crate::analysis::profile::ProfileAccumulator,
    /// Accumulated stress-field samples (cells as tall as the slabs, rows on them).
    pub field: crate::analysis::field::FieldAccumulator,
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

    /// A silo that goes on from `world`, a settled pour of this scene (its grains, their contact
    /// histories, the box): its walls are stopped, the settling phase runs again with `params`'
    /// frictions, then the rest of the run. A pour can so be shared by runs that differ after it
    /// (wall friction, lid).
    pub fn from_settled(params: SiloParams, mut world: World) -> Result<Silo> {
        params.check()?;
        world.set_grain_friction(params.material.friction)?;
        world.set_wall_friction(params.wall_friction)?;
        world.set_rolling_friction(params.material.rolling_friction)?;
        world.set_wall_rolling_friction(params.wall_rolling_friction)?;
        for w in 0..world.walls().len() {
            world.set_wall_velocity(w, Vec3::ZERO)?;
        }
        Ok(Silo::with_world(params, world, Phase::Settling))
    }

    /// A finished silo holding `world` as it is (another code's snapshot, with its recorded
    /// contact forces): to be measured and shown, not stepped.
    pub fn of_snapshot(params: SiloParams, world: World) -> Silo {
        Silo::with_world(params, world, Phase::Done)
    }

    fn with_world(params: SiloParams, world: World, phase: Phase) -> Silo {
        let rng = Rng::new(params.seed);
        let accumulator = crate::analysis::profile::ProfileAccumulator::new(params.slab);
        let field = crate::analysis::field::FieldAccumulator::new(params.slab);
        Silo {
            scene: PLAIN,
            params,
            phase_start: world.time(),
            world,
            phase,
            rng,
            next_batch: 0.0,
            settled: Vec::new(),
            mobilization_before: None,
            walls: BoxWalls::OPEN_BOX,
            samples_taken: 0,
            next_sample: 0,
            accumulator,
            field,
            balance: ForceBalance::default(),
        }
    }

    /// Measures again from the present state, as a run does after its settling: the side walls
    /// slide up by `mobilize` once more, the bed relaxes, and the samples start anew. A friction
    /// changed after a run ends is so mobilised under its new value (the app's live sliders). The
    /// side walls' planes do not change as they slide along them, so their height is set back to
    /// 0 first (the mobilising phase measures the slide from there). A silo mobilised by its
    /// floor, or one without grains, is refused.
    pub fn remeasure(&mut self) -> Result<()> {
        if self.params.mobilize_by == Mobilize::Floor {
            return Err(Error::InvalidParameter {
                name: "mobilize_by".into(),
                value: "floor".into(),
                valid: "walls to measure again (a floor lowered again would leave the box)".into(),
            });
        }
        if matches!(self.phase, Phase::Pouring) || self.world.particles().is_empty() {
            return Err(Error::Scene("the silo is still pouring: it measures once it has settled".into()));
        }
        for w in self.walls.sides() {
            let point = self.world.walls()[w].point;
            self.world.set_wall_point(w, Vec3::new(point.x, 0.0, point.z))?;
            self.world.set_wall_velocity(w, Vec3::ZERO)?;
        }
        self.accumulator = crate::analysis::profile::ProfileAccumulator::new(self.params.slab);
        self.field = crate::analysis::field::FieldAccumulator::new(self.params.slab);
        self.balance = ForceBalance::default();
        self.samples_taken = 0;
        self.mobilization_before = Some(crate::analysis::profile::wall_mobilization(&self.world, &self.walls.sides()));
        self.start_mobilizing()
    }

    /// The current phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Index of the piston lid, if any.
    pub fn lid(&self) -> Option<usize> {
        self.walls.lid
    }

    /// The walls of the box (floor, sides, lid).
    pub fn box_walls(&self) -> &BoxWalls {
        &self.walls
    }

    /// The box's length L and width W now (m): the side walls may have moved.
    pub fn box_size(&self) -> (Real, Real) {
        self.walls.size(self.world.walls())
    }

    /// Drives the side walls at x = L and z = W towards the size `length` × `width` (m) at no more
    /// than `speed` (m/s) of simulated time, so that they arrive exactly within the next `span`
    /// seconds of simulation, and keeps the parameters' L and W on the walls. Only the normal
    /// component of each wall's velocity is set: a mobilising slide (along y) goes on.
    pub fn drive_box_towards(&mut self, length: Real, width: Real, span: Real, speed: Real) -> Result<()> {
        for (axis, wall, target) in [(0, self.walls.x[1], length), (2, self.walls.z[1], width)] {
            let w = &self.world.walls()[wall];
            let gap = target - w.point[axis];
            let v = if gap == 0.0 { 0.0 } else { gap.signum() * speed.min(gap.abs() / span) };
            let mut vel = w.velocity;
            vel[axis] = v;
            if w.velocity != vel {
                self.world.set_wall_velocity(wall, vel)?;
            }
        }
        (self.params.length, self.params.width) = self.box_size();
        Ok(())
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

    /// Advances up to `max_steps` steps, stopping where the phase changes (so that a caller
    /// counts each phase's steps exactly); returns the phase reached.
    pub fn advance(&mut self, max_steps: u64) -> Result<Phase> {
        let mut done = 0;
        let start = self.phase;
        while done < max_steps && self.phase != Phase::Done && self.phase == start {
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
                                self.mobilization_before =
                                    Some(crate::analysis::profile::wall_mobilization(&self.world, &self.walls.sides()));
                                if self.params.top_pressure > 0.0 && self.walls.lid.is_none() {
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
                        let l = self.walls.lid.expect("the loading phase has a lid");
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
                        Mobilize::Floor => -self.world.walls()[self.walls.floor].point.y,
                        Mobilize::Walls => self.world.walls()[self.walls.x[0]].point.y,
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
                        self.accumulator.add(&self.world, &self.walls);
                        let (lo, hi) = self.walls.bounds(self.world.walls());
                        self.field.add(&self.world, lo, hi);
                        let b = ForceBalance::of(self);
                        self.balance.floor += b.floor;
                        self.balance.wall_friction += b.wall_friction;
                        self.balance.lid += b.lid;
                        self.balance.weight += b.weight;
                        self.world.timers_mut().analysis += sw.lap();
                        self.samples_taken += 1;
                        self.next_sample = self.world.steps() + self.params.stress_sample_every;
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
            Mobilize::Floor => vec![self.walls.floor],
            Mobilize::Walls => self.walls.sides().to_vec(),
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
        self.walls.lid = Some(self.world.add_wall(lid)?);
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
        let grain_volume = crate::math::sphere_volume(r);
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
        let fall = if p.pour_speed > 0.0 { d / p.pour_speed } else { (2.0 * d / STANDARD_GRAVITY).sqrt() };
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

    /// The measured stress field (average of the samples taken).
    pub fn stress_field(&self) -> Result<crate::analysis::field::StressField> {
        self.field.field().ok_or_else(|| Error::Scene("no stress samples taken yet".into()))
    }

    /// The measured profile (average of the samples taken).
    pub fn profile(&self) -> Result<crate::analysis::profile::Profile> {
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
        let walls = silo.box_walls();
        let floor = w.walls()[walls.floor].push();
        let wall_friction: Real = walls.sides().iter().map(|&k| -w.walls()[k].force.y).sum();
        let lid = silo.lid().map_or(0.0, |l| w.walls()[l].push());
        ForceBalance { floor, wall_friction, lid, weight }
    }

    /// (floor + wall friction) / (weight + lid) − 1.
    pub fn residual(&self) -> Real {
        (self.floor + self.wall_friction) / (self.weight + self.lid) - 1.0
    }

    /// The floor's share of the vertical load the container carries: floor / (floor + wall
    /// friction). Janssen's screening is what keeps it below 1.
    pub fn floor_share(&self) -> Real {
        self.floor / (self.floor + self.wall_friction)
    }
}

/// [`golden_hash`]`(3000)`, the same natively, with threads, on every SIMD path and in the
/// browser: positions, velocities and spins bit for bit. A change of the physics changes it on
/// purpose; the tests that check it then fail until it is updated here.
pub const GOLDEN_3000: u64 = 0xdf93_6956_0cb3_4b8d;

/// [`bench_world`] on `data/packings/silo-2000.txt` after [`BENCH_STEPS`] steps: the same natively,
/// on every SIMD path and in the browser (tests/core.rs, web-tests), where the browser suite times
/// the steps beside the native `grainlab bench` on the same packing.
pub const BENCH_2000_HASH: u64 = 0xbe65_8af2_8983_a40e;

/// The steps of the browser's timing of [`bench_world`] (2,000 grains: 4e6 particle-steps).
pub const BENCH_STEPS: u64 = 2000;

/// The bench's workload, as `grainlab bench --packing FILE` with no other option runs it: the
/// silo's default grains and box around a settled packing (`x y z r` rows, y up), the grains in
/// spatial order.
pub fn bench_world(packing: &str) -> Result<World> {
    // The step of the anchors' decks (LIGGGHTS, LAMMPS), whatever the silo's default.
    let p = SiloParams { dt: Some(4e-6), ..SiloParams::default() };
    let mut grains = crate::scene::packing::parse_packing(packing)?;
    crate::scene::packing::spatial_order(&mut grains);
    p.world_from_packing_with(&grains, p.config())
}

/// The golden scene of the determinism tests (native and in the browser): 120 grains rained into
/// a 10 mm box with friction and damping, `steps` steps; returns the state hash.
pub fn golden_hash(steps: u64) -> Result<u64> {
    let mut p = SiloParams::default();
    p.set_all([("count", "120"), ("length", "0.01"), ("width", "0.01"), ("seed", "42"), ("dt", "4e-6")])?;
    let mut s = Silo::new(p)?;
    s.advance(steps)?;
    Ok(s.world.state_hash())
}

impl super::Scene for Silo {
    fn name(&self) -> &'static str {
        self.scene
    }
    fn world(&self) -> &World {
        &self.world
    }
    fn steps(&self) -> u64 {
        self.world.steps()
    }
    fn time(&self) -> Real {
        self.world.time()
    }
    fn phase(&self) -> &'static str {
        self.phase.name()
    }
    fn done(&self) -> bool {
        self.phase == Phase::Done
    }
    fn advance(&mut self, max_steps: u64) -> Result<()> {
        Silo::advance(self, max_steps).map(|_| ())
    }
    fn progress(&self) -> Real {
        Silo::progress(self)
    }
    fn status(&self) -> String {
        format!("{} {}", self.phase.name(), self.world.particles().len())
    }
    fn save_state(&self) -> Result<Vec<u8>> {
        Silo::save_state(self, self.scene)
    }
    fn set_record_forces(&mut self, on: bool) {
        self.world.set_record_forces(on);
    }
    fn parameters(&self) -> Vec<(&'static str, String)> {
        crate::scene::SceneParams::key_values(&self.params)
    }
    fn outputs(&self) -> Result<super::Outputs> {
        Silo::outputs(self, self.scene)
    }
    fn settled_pour(&self) -> bool {
        self.mobilization_before.is_some()
    }
}
