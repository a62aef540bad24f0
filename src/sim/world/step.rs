//! The step as its list of stages (see the module doc of [`super`]): kick and drift, walls move,
//! neighbours when the skin is used up, the force pass with its guard, the second kick.

use super::World;
use crate::error::{Error, Result};
use crate::math::{Real, Vec3, Vec3A};
use crate::sim::integrate::{KickStep, Travel, kick, kick_drift};
use crate::sim::neighbour::{Lists, rebuild_lists};
use crate::sim::pass::body_pass::body_pass;
use crate::sim::pass::wall_pass::{WALL_BLOCK, WallJob, WallOut, WallStats, WallSum, wall_totals};
use crate::sim::pass::{
    DriftMaxima, FusedIntegration, GrainField, PREFETCH_MIN_GRAINS, PassConstants, PassGrains, PassJob, RangeJob, RangeOut, range_pass,
};
use crate::sim::timers::Stopwatch;

impl World {
    /// Advances one time step. On a guard failure the world is rolled back to the state after the
    /// last good step and [`Error::Unstable`] is returned.
    pub fn step(&mut self) -> Result<()> {
        self.step_as(false)
    }

    /// Advances `n` steps, stopping at the first error (the world is then rolled back as by
    /// [`World::step`]). The same results, bit for bit, as `n` calls of `step`: but between two
    /// steps of the run, where no checkpoint falls, each chunk of grains is integrated within the
    /// force pass, as soon as its forces are complete and while it is still in cache (see
    /// [`FusedIntegration`]).
    pub fn run(&mut self, n: u64) -> Result<()> {
        for k in 0..n {
            let fuse = k + 1 < n && self.fusable() && !self.checkpoint_due(self.state.step + 1);
            self.step_as(fuse)?;
        }
        Ok(())
    }

    /// [`World::step`], with `fuse_next` as in [`World::advance`].
    pub(in crate::sim) fn step_as(&mut self, fuse_next: bool) -> Result<()> {
        if self.checkpoint_due(self.state.step) {
            debug_assert!(self.pending.is_none(), "a checkpoint between a fused pass and its step");
            self.take_checkpoint();
        }
        let failing = self.state.step + 1;
        match self.advance(fuse_next) {
            Ok(()) => Ok(()),
            Err(reason) => {
                self.rollback_to(failing - 1);
                Err(Error::Unstable { step: failing, reason })
            }
        }
    }

    /// One velocity-Verlet step without rollback, as its stages. Err carries the guard's reason.
    ///
    /// `fuse_next`: the force pass also runs this step's second half-kick and the next step's
    /// first half-kick and drift, chunk by chunk (see [`FusedIntegration`]); the next `advance`
    /// then starts from what that drift found (`pending`). Only [`World::run`] asks for it, never
    /// for its last step, so between calls the world is always at the end of a whole step.
    pub(in crate::sim) fn advance(&mut self, fuse_next: bool) -> std::result::Result<(), String> {
        let mut sw = Stopwatch::start(self.config.timing);
        // 1. Half-kick and drift (done already, chunk by chunk, when the last pass fused them),
        // the tunnelling guard, and the walls move.
        let fused = self.pending.take();
        let travel = match fused {
            Some(travel) => travel,
            None => self.kick_and_drift(),
        };
        self.travel_guard(travel)?;
        self.move_walls();
        self.timers.integration += sw.lap();

        // 2. Neighbours, only when the skin is used up (by the grains, a wall or a body).
        let skin = &self.state.skin;
        let wall_travel = skin.wall_travel(&self.state.walls).max(skin.body_travel(&self.state.bodies));
        if self.state.skin.rebuild_due(travel.since_rebuild2, wall_travel, self.skin) || !self.config.skips.rebuild_on_skin {
            self.rebuild();
            self.timers.neighbours += sw.lap();
        }

        // 3–4. Forces, then the overlap guard (and, when the ledger is on, its audit of the same
        // step). With `fuse_next`, 5 and the next step's 1 run in the pass.
        if let Some(l) = &mut self.state.ledger {
            l.pair_hist.clone_from(&self.state.pairs.hist);
            l.wall_hist.clone_from(&self.state.wall_pairs.hist);
            l.body_hist.clone_from(&self.state.body_pairs.hist);
            l.pair_roll.clone_from(&self.state.pairs.roll);
            l.wall_roll.clone_from(&self.state.wall_pairs.roll);
            l.body_roll.clone_from(&self.state.body_pairs.roll);
        }
        let drifted = self.forces_pass(self.config.dt, fuse_next, fused.is_some())?;
        if self.state.ledger.is_some() {
            self.audit(self.config.dt);
        }
        let finite = match drifted {
            Some(d) => {
                self.pending = Some(d.travel);
                d.finite
            }
            // 5. Second half-kick.
            None => self.second_kick(),
        };
        self.state.time += self.config.dt;
        self.state.step += 1;
        if !finite {
            let p = &self.state.particles;
            let i = (0..p.x.len()).find(|&i| !p.v[i].is_finite() || !p.omega[i].is_finite()).unwrap_or(0);
            return Err(format!("grain {i} reached a non-finite velocity"));
        }
        if drifted.is_none() && self.state.ledger.is_some() {
            self.audit_finish(self.config.dt);
        }
        Ok(())
    }

    /// Whether the grains' spins are integrated: some contact makes torques (friction or rolling
    /// resistance).
    fn spins(&self) -> bool {
        self.tangential || self.rolling
    }

    /// The kicks' constants of this step.
    fn kick_step(&self) -> KickStep {
        let dt = self.config.dt;
        KickStep { half: 0.5 * dt, dt, g: self.config.gravity, tangential: self.spins(), uniform: self.uniform }
    }

    /// Stage 1: the first half-kick and the drift; returns how far the grains went.
    fn kick_and_drift(&mut self) -> Travel {
        let (step, kernel) = (self.kick_step(), self.kernel);
        let p = &mut self.state.particles;
        self.threads.map_grains(
            p.x.len(),
            (&mut p.x[..], &mut p.v[..], &mut p.omega[..]),
            (&p.force[..], &p.torque[..], &p.inv_mass[..], &p.inv_inertia[..], &p.radius[..], &self.state.skin.x[..]),
            &|m, r| kick_drift((m, r), step, kernel),
            Travel::default(),
            &|a: Travel, b: Travel| a.max(b),
        )
    }

    /// Stage 1's guard: no grain may travel more than [`Guard::max_travel_ratio`] of its radius in
    /// one step, since it could then pass through a contact unseen (tunnelling).
    ///
    /// [`Guard::max_travel_ratio`]: super::Guard::max_travel_ratio
    fn travel_guard(&mut self, travel: Travel) -> std::result::Result<(), String> {
        let step_travel = travel.step2.sqrt() / self.skin;
        if step_travel > self.state.stats.max_step_travel_per_skin {
            self.state.stats.max_step_travel_per_skin = step_travel;
        }
        let limit = self.config.guard.max_travel_ratio;
        if travel.step_per_radius2 <= limit * limit && travel.step_per_radius2.is_finite() {
            return Ok(());
        }
        let (p, dt) = (&self.state.particles, self.config.dt);
        let ratio = |i: usize| (dt * p.v[i]).length() / p.radius[i];
        let i = (0..p.x.len()).max_by(|&a, &b| ratio(a).total_cmp(&ratio(b))).unwrap_or(0);
        Err(format!("grain {i} travelled {:.3} of its radius in one step (guard limit {limit}): contacts could be missed", ratio(i)))
    }

    /// Stage 1's walls and bodies: each wall moves with its velocity, a piston's set by its servo;
    /// each body with its prescribed motion at the middle of the step.
    fn move_walls(&mut self) {
        let dt = self.config.dt;
        let mid = self.state.time + 0.5 * dt;
        for body in &mut self.state.bodies {
            body.velocity = body.motion.velocity_at(mid);
            body.position += dt * body.velocity;
        }
        for wall in &mut self.state.walls {
            if let Some(servo) = wall.servo {
                wall.velocity = servo.velocity(wall.push(), wall.normal);
            }
            if wall.velocity != Vec3::ZERO {
                wall.point += dt * wall.velocity;
            }
        }
    }

    /// Stage 5: the second half-kick; returns whether every velocity stayed finite.
    fn second_kick(&mut self) -> bool {
        let mut sw = Stopwatch::start(self.config.timing);
        let (step, kernel) = (self.kick_step(), self.kernel);
        let p = &mut self.state.particles;
        let finite = self.threads.map_grains(
            p.x.len(),
            (&mut p.v[..], &mut p.omega[..]),
            (&p.force[..], &p.torque[..], &p.inv_mass[..], &p.inv_inertia[..]),
            &|m, r| kick((m, r), step, kernel),
            true,
            &|a: bool, b: bool| a & b,
        );
        self.timers.integration += sw.lap();
        finite
    }

    /// Evaluates every contact (advancing histories by `dt`) and applies the overlap guard. With
    /// `fuse`, each chunk of grains is also integrated once its forces are complete (see [`FusedIntegration`]),
    /// and what the drift found is returned. `zeroed`: the forces and torques are zero already
    /// (the last pass fused).
    pub(in crate::sim) fn forces_pass(&mut self, dt: Real, fuse: bool, zeroed: bool) -> std::result::Result<Option<DriftMaxima>, String> {
        let timing = self.config.timing;
        let mut sw = Stopwatch::start(timing);
        let model = self.config.model;
        let record = self.config.record_forces;
        let tangential = self.tangential;
        let spins = self.spins();
        let n_materials = self.materials.len();
        let s = &mut self.state;
        let p = &mut s.particles;
        if self.threads.stale(p.len(), &s.pairs, &s.wall_pairs) {
            self.threads.rebuild(p.len(), &s.pairs, &s.wall_pairs);
        }
        if !self.threads.active() && !zeroed {
            for f in p.force.iter_mut() {
                *f = Vec3A::ZERO;
            }
            for t in p.torque.iter_mut() {
                *t = Vec3A::ZERO;
            }
        }

        let pairs = &mut s.pairs;
        let n = p.x.len();
        let fuse = fuse.then_some(FusedIntegration {
            step: KickStep { half: 0.5 * dt, dt, g: self.config.gravity, tangential: spins, uniform: self.uniform },
            kernel: self.kernel,
            inv_mass: &p.inv_mass,
            inv_inertia: &p.inv_inertia,
            radius: &p.radius,
            x_ref: &s.skin.x,
        });
        let kin = PassGrains {
            x: GrainField::new(&mut p.x),
            v: GrainField::new(&mut p.v),
            omega: GrainField::new(&mut p.omega),
            radius: &p.radius,
            inv_mass: &p.inv_mass,
            material: &p.material,
        };
        let law = PassConstants {
            params: &self.pair_params,
            n_materials,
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
        crate::sim::clear_for(&mut self.wall_sums, s.walls.len() * blocks);
        self.wall_sums.resize(s.walls.len() * blocks, WallSum::default());
        let wall_out = WallOut {
            hist: wp.hist.as_mut_ptr(),
            rec_force: wp.force.as_mut_ptr(),
            rec_normal: wp.normal.as_mut_ptr(),
            record: record && wp.force.len() == wp.first.len(),
            sums: self.wall_sums.as_mut_ptr(),
            blocks,
        };
        let walls = WallJob { walls: &s.walls, params: &self.wall_params, list: (&wp.first, &wp.second), out: wall_out };
        let job = PassJob { grains: &kin, constants: &law, pairs: (&pairs.first, &pairs.second), walls, fuse: fuse.as_ref(), timing };
        let result = if self.threads.active() {
            self.threads.pair_pass(
                &job,
                &mut pairs.hist,
                (&mut pairs.force, &mut pairs.normal),
                &mut p.force,
                &mut p.torque,
                record,
                zeroed,
            )
        } else {
            let np = pairs.first.len();
            let out = RangeOut {
                force: &mut p.force,
                torque: &mut p.torque,
                hist: &mut pairs.hist,
                rec_force: if record { &mut pairs.force[..] } else { &mut [] },
                rec_normal: if record { &mut pairs.normal[..] } else { &mut [] },
            };
            let all_walls = [(0, walls.list.0.len() as u32)];
            let range = RangeJob { range: (0, n, 0, np), out, cross_cut: &[], first_outside: np, wall_spans: &all_walls };
            // SAFETY: one pass over the whole list and every block; `wall_out` points into the
            // wall list's history and records and into `wall_sums`, all alive and sized; one
            // thread, and `kin` was made with `GrainField::new`.
            unsafe { range_pass(&job, range) }
        };
        // One job ran the pairs, the walls and the integration: their shares are part 0's.
        let times = result.times;
        self.timers.contacts += (sw.lap() - times.walls - times.integration).max(0.0);
        self.timers.walls += times.walls;
        self.timers.integration += times.integration;

        wall_totals(&mut s.walls, &self.wall_sums, blocks);
        self.timers.walls += sw.lap();
        // The bodies' contacts, after every grain's pairs and walls (never fused: see `fusable`).
        let body_stats = if s.bodies.is_empty() {
            WallStats::default()
        } else {
            let kin = PassGrains {
                x: GrainField::read(&p.x),
                v: GrainField::read(&p.v),
                omega: GrainField::read(&p.omega),
                radius: &p.radius,
                inv_mass: &p.inv_mass,
                material: &p.material,
            };
            body_pass(&kin, &law, &mut s.bodies, &self.body_params, &mut s.body_pairs, &mut p.force, &mut p.torque, record)
        };
        self.timers.bodies += sw.lap();
        let fused = fuse.is_some();
        // The rolling resistance, after every force pass (never fused: see `fusable`).
        if self.rolling {
            self.rolling_pass(dt);
            self.timers.contacts += sw.lap();
        }
        let s = &mut self.state;
        let (pair_stats, wall_stats) = (result.pairs, result.walls);
        let mut worst = if wall_stats.worst.ratio > pair_stats.worst.ratio { wall_stats.worst } else { pair_stats.worst };
        if body_stats.worst.ratio > worst.ratio {
            worst = body_stats.worst;
        }
        s.stats.contacts = pair_stats.contacts;
        s.stats.wall_contacts = wall_stats.contacts;
        s.stats.body_contacts = body_stats.contacts;
        s.stats.sliding = pair_stats.sliding + wall_stats.sliding + body_stats.sliding;
        s.stats.max_overlap_ratio = worst.ratio;

        if worst.ratio > self.config.guard.max_overlap_ratio {
            // A body moves as prescribed, whatever force that takes: a grain pressed into it this
            // far is carrying more than grains this soft can within Hertz's law.
            let why = if worst.with == crate::sim::pass::Touching::Body {
                "; the body pushes harder than grains this soft can carry: stiffer grains (youngs_modulus), less friction or a shallower body"
            } else {
                ""
            };
            return Err(format!("{} (guard limit {}){why}", worst.describe(), self.config.guard.max_overlap_ratio));
        }
        Ok(fused.then_some(result.drift))
    }

    /// Computes the forces of the current state without advancing histories (used at set-up and
    /// after an instantaneous change); errors if the state trips the overlap guard.
    pub(in crate::sim) fn compute_forces(&mut self) -> Result<()> {
        if self.state.skin.stale {
            self.rebuild();
        }
        let step = self.state.step;
        self.forces_keeping_histories().map_err(|reason| Error::Unstable { step, reason })
    }

    /// The force pass of the current state with the tangential springs left as they are: with
    /// Δt = 0 no spring stretches, but the Coulomb cap would reset a spring whose dashpot alone
    /// exceeds μ f_n, and a set-up is no step (LAMMPS's `setup` likewise updates no history).
    pub(in crate::sim) fn forces_keeping_histories(&mut self) -> std::result::Result<(), String> {
        let s = &self.state;
        let saved = (s.pairs.hist.clone(), s.wall_pairs.hist.clone(), s.body_pairs.hist.clone());
        let rolled = (s.pairs.roll.clone(), s.wall_pairs.roll.clone(), s.body_pairs.roll.clone());
        let r = self.forces_pass(0.0, false, false).map(|_| ());
        let s = &mut self.state;
        (s.pairs.hist, s.wall_pairs.hist, s.body_pairs.hist) = saved;
        (s.pairs.roll, s.wall_pairs.roll, s.body_pairs.roll) = rolled;
        r
    }

    /// Stage 2: rebuilds the neighbour lists (see [`rebuild_lists`]), then finds whether the
    /// grains are uniform and recuts the threads' ranges.
    pub(in crate::sim) fn rebuild(&mut self) {
        let record = self.config.record_forces;
        let s = &mut self.state;
        let p = &s.particles;
        let lists = Lists { pairs: &mut s.pairs, walls: &mut s.wall_pairs, bodies: &mut s.body_pairs };
        rebuild_lists(&mut self.grid, p, &s.walls, &s.bodies, self.skin, lists, &mut s.skin, record);
        if self.rolling {
            for list in [&mut s.pairs, &mut s.wall_pairs, &mut s.body_pairs] {
                list.set_rolling(true);
            }
        }
        s.stats.rebuilds += 1;
        self.find_uniform();
        let s = &self.state;
        self.threads.rebuild(s.particles.len(), &s.pairs, &s.wall_pairs);
    }

    /// Finds whether every grain has the same radius and mass (see [`World::uniform_grains`]).
    pub(in crate::sim) fn find_uniform(&mut self) {
        let p = &self.state.particles;
        let same = |r: Real, im: Real| {
            p.radius.iter().all(|&x| x.to_bits() == r.to_bits()) && p.inv_mass.iter().all(|&x| x.to_bits() == im.to_bits())
        };
        self.uniform = match (p.radius.first(), p.inv_mass.first()) {
            (Some(&r), Some(&im)) if self.config.skips.uniform_grains && same(r, im) => Some((r, im)),
            _ => None,
        };
    }
}
