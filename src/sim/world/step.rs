//! The step as its list of stages (see the module doc of [`super`]): kick and drift, walls move,
//! neighbours when the skin is used up, the force pass with its guard, the second kick.

use super::World;
use crate::error::{Error, Result};
use crate::math::{Real, Vec3, Vec3A};
use crate::sim::integrate::{KickStep, kick, kick_drift};
use crate::sim::neighbor::build_wall_pairs;
use crate::sim::pass::wall_pass::{WALL_BLOCK, WallJob, WallOut, WallSum, wall_totals};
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

    /// One velocity-Verlet step without rollback. Err carries the guard's reason.
    ///
    /// `fuse_next`: the force pass also runs this step's second half-kick and the next step's
    /// first half-kick and drift, chunk by chunk (see [`FusedIntegration`]); the next `advance` then starts
    /// from what that drift found (`pending`). Only [`World::run`] asks for it, never for its last
    /// step, so between calls the world is always at the end of a whole step.
    pub(in crate::sim) fn advance(&mut self, fuse_next: bool) -> std::result::Result<(), String> {
        let dt = self.config.dt;
        let g = self.config.gravity;
        let mut sw = Stopwatch::start(self.config.timing);

        // 1. Half-kick and drift, tracking the largest displacement since the last rebuild
        // (done already, chunk by chunk, when the last pass fused them).
        let p = &mut self.state.particles;
        let half = 0.5 * dt;
        let tangential = self.tangential;
        let kernel = self.kernel;
        let step = KickStep { half, dt, g, tangential, uniform: self.uniform };
        let pending = self.pending.take();
        let zeroed = pending.is_some();
        let (max_disp2, max_step2, max_travel2) = match pending {
            Some(max) => max,
            None => self.threads.map_grains(
                p.x.len(),
                (&mut p.x[..], &mut p.v[..], &mut p.omega[..]),
                (&p.force[..], &p.torque[..], &p.inv_mass[..], &p.inv_inertia[..], &p.radius[..], &self.state.x_ref[..]),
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
        for (w, wall) in self.state.walls.iter_mut().enumerate() {
            if let Some(servo) = wall.servo {
                let err = ((servo.target_force - wall.push()) / servo.target_force).clamp(-1.0, 1.0);
                wall.velocity = servo.max_speed * err * wall.normal;
            }
            if wall.velocity != Vec3::ZERO {
                wall.point += dt * wall.velocity;
            }
            wall_disp = wall_disp.max((wall.point - self.state.wall_ref[w]).dot(wall.normal).abs());
        }
        let step_travel = max_step2.sqrt() / self.skin;
        if step_travel > self.state.stats.max_step_travel_per_skin {
            self.state.stats.max_step_travel_per_skin = step_travel;
        }
        self.timers.integration += sw.lap();

        // 2. Neighbours, only when the skin is used up.
        if self.state.needs_rebuild
            || max_disp2.sqrt() + self.state.x_ref_err + wall_disp > 0.5 * self.skin
            || !self.config.skips.rebuild_on_skin
        {
            self.rebuild();
            self.timers.neighbours += sw.lap();
        }

        // 3–4. Forces, then the guard (and, when the ledger is on, its audit of the same step).
        if let Some(l) = &mut self.state.ledger {
            l.pair_hist.clone_from(&self.state.pairs.hist);
            l.wall_hist.clone_from(&self.state.wall_pairs.hist);
        }
        let drifted = self.forces_pass(dt, fuse_next, zeroed)?;
        if self.state.ledger.is_some() {
            self.audit(dt);
        }
        if let Some(d) = drifted {
            // 5. and the next step's 1. ran in the pass.
            self.state.time += dt;
            self.state.step += 1;
            if !d.finite {
                let p = &self.state.particles;
                let i = (0..p.x.len()).find(|&i| !p.v[i].is_finite() || !p.omega[i].is_finite()).unwrap_or(0);
                return Err(format!("grain {i} reached a non-finite velocity"));
            }
            self.pending = Some(d.max);
            return Ok(());
        }

        // 5. Second half-kick.
        let mut sw = Stopwatch::start(self.config.timing);
        let p = &mut self.state.particles;
        let tangential = self.tangential;
        let kernel = self.kernel;
        let step = KickStep { half, dt, g, tangential, uniform: self.uniform };
        let finite = self.threads.map_grains(
            p.x.len(),
            (&mut p.v[..], &mut p.omega[..]),
            (&p.force[..], &p.torque[..], &p.inv_mass[..], &p.inv_inertia[..]),
            &|m, r| kick((m, r), step, kernel),
            true,
            &|a: bool, b: bool| a & b,
        );
        self.state.time += dt;
        self.state.step += 1;
        self.timers.integration += sw.lap();
        if !finite {
            let i = (0..p.x.len()).find(|&i| !p.v[i].is_finite() || !p.omega[i].is_finite()).unwrap_or(0);
            return Err(format!("grain {i} reached a non-finite velocity"));
        }
        if self.state.ledger.is_some() {
            self.audit_finish(dt);
        }
        Ok(())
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
            step: KickStep { half: 0.5 * dt, dt, g: self.config.gravity, tangential, uniform: self.uniform },
            kernel: self.kernel,
            inv_mass: &p.inv_mass,
            inv_inertia: &p.inv_inertia,
            radius: &p.radius,
            x_ref: &s.x_ref,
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
            record: record && wp.force.len() == wp.a.len(),
            sums: self.wall_sums.as_mut_ptr(),
            blocks,
        };
        let walls = WallJob { walls: &s.walls, params: &self.wall_params, list: (&wp.a, &wp.b), out: wall_out };
        let job = PassJob { grains: &kin, constants: &law, pairs: (&pairs.a, &pairs.b), walls, fuse: fuse.as_ref(), timing };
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
            let np = pairs.a.len();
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
        let (pair_stats, wall_stats) = (result.pairs, result.walls);
        let worst = if wall_stats.worst.ratio > pair_stats.worst.ratio { wall_stats.worst } else { pair_stats.worst };
        s.stats.contacts = pair_stats.contacts;
        s.stats.wall_contacts = wall_stats.contacts;
        s.stats.sliding = pair_stats.sliding + wall_stats.sliding;
        s.stats.max_overlap_ratio = worst.ratio;
        self.timers.walls += sw.lap();

        if worst.ratio > self.config.guard.max_overlap_ratio {
            return Err(format!("{} (guard limit {})", worst.describe(), self.config.guard.max_overlap_ratio));
        }
        Ok(fuse.is_some().then_some(result.drift))
    }

    /// Computes the forces of the current state without advancing histories (used at set-up and
    /// after an instantaneous change); errors if the state trips the overlap guard.
    pub(in crate::sim) fn compute_forces(&mut self) -> Result<()> {
        if self.state.needs_rebuild {
            self.rebuild();
        }
        let step = self.state.step;
        self.forces_pass(0.0, false, false).map(|_| ()).map_err(|reason| Error::Unstable { step, reason })
    }

    pub(in crate::sim) fn rebuild(&mut self) {
        let record = self.config.record_forces;
        let s = &mut self.state;
        self.grid.build_pairs(&s.particles.x, &s.particles.radius, self.skin, &mut s.pairs, record);
        build_wall_pairs(&s.particles.x, &s.particles.radius, &s.walls, self.skin, &mut s.wall_pairs, record);
        crate::sim::clear_for(&mut s.x_ref, s.particles.len());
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
        self.threads.rebuild(s.particles.len(), &s.pairs, &s.wall_pairs);
    }
}
