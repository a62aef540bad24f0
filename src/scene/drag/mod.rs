//! The drag on a rigid intruder moved through the grains (the course's last result): a bed is
//! poured and prepared as the silo is (rain fill, settling, the side walls slid up to mobilise
//! their friction) in a box long along x, its Janssen profile measured (σ0, y0, K); then a
//! horizontal cylinder spanning the width W (or a sphere) is placed with its centre at a depth
//! below the free surface, the grains it overlaps removed from the bed's world (the others keep
//! their contacts' springs, the walls' mobilised friction with them), the bed settled around it, and the
//! intruder dragged along x at a constant speed while the force on it is recorded.
//!
//! Why the intruder is placed after the pour rather than poured around: the bed's Janssen profile,
//! by which the drag is normalised (F* = F/(σ0 D W)), is then measured without the intruder, and
//! the loosened ring its insertion leaves is swept away in the first diameter of travel, which
//! the steady window leaves out.

mod outputs;
mod params;
mod persist;

pub use params::{DragParams, IntruderShape};

use super::silo::Silo;
use crate::analysis::drag::{DragMeasurement, ForceSample, WallForces, measure};
use crate::analysis::field::{FieldAccumulator, FieldGrid};
use crate::analysis::janssen::{self, Analysis, Janssen};
use crate::analysis::profile::{Profile, ProfileAccumulator};
use crate::error::{Error, Result, check};
use crate::math::{Real, Vec3};
use crate::sim::World;
use crate::sim::body::{Body, Motion};

/// The bed with the intruder in, settled, before it moves: what σ0 and the budget at rest are
/// when measured in the state the drag starts from rather than in the bed before insertion.
#[derive(Clone, Debug, Default)]
pub struct AtRest {
    /// The profile of the settled bed with the intruder (one sample: the bed is at rest).
    pub accumulator: ProfileAccumulator,
    /// The vertical forces on the grains (N): the floor's push, the walls' friction, the
    /// intruder's support (upward positive), and the grains' weight.
    pub floor: Real,
    pub wall_friction: Real,
    pub intruder: Real,
    pub weight: Real,
}

impl AtRest {
    /// The floor's share of the vertical load the container carries: floor / (floor + the
    /// walls' friction), as [`crate::scene::silo::ForceBalance::floor_share`].
    pub fn floor_share(&self) -> Real {
        self.floor / (self.floor + self.wall_friction)
    }

    /// The profile and its Janssen analysis.
    pub fn analysis(&self) -> Option<(Profile, Analysis)> {
        let profile = self.accumulator.profile()?;
        let analysis = janssen::analyse(&profile);
        Some((profile, analysis))
    }
}

/// The time-averaged stress around the intruder at its centre's depth ([`Drag::stress_around`]):
/// each a mean over the cells of the row centred on it whose centres lie within one diameter
/// ahead of its surface (R < x' ≤ R + D) or behind it; `None` where the grid ends before.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StressAround {
    /// The cells' side (m).
    pub cell: Real,
    /// σ_xx ahead (Pa).
    pub sigma_xx_ahead: Option<Real>,
    /// σ_xx behind (Pa).
    pub sigma_xx_behind: Option<Real>,
    /// σ_yy ahead (Pa).
    pub sigma_yy_ahead: Option<Real>,
    /// σ_yy behind (Pa).
    pub sigma_yy_behind: Option<Real>,
}

/// The phases of a drag run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DragPhase {
    /// Preparing the bed and measuring its profile (the silo's phases).
    Bed,
    /// Settling the bed around the inserted intruder: at least [`Drag::settle_min_time`], so
    /// that the grains over the hole its insertion left have fallen onto it, then until the bed
    /// is calm (the bed's settling test) or its longest settling time.
    Settling,
    /// Dragging.
    Dragging,
    /// Finished.
    Done,
}

impl DragPhase {
    /// A short name.
    pub fn name(self) -> &'static str {
        match self {
            DragPhase::Bed => "bed",
            DragPhase::Settling => "settling",
            DragPhase::Dragging => "dragging",
            DragPhase::Done => "done",
        }
    }
}

/// A drag run, advanced in chunks (for progress bars and the app's frame budget).
pub struct Drag {
    /// The parameters.
    pub params: DragParams,
    /// The bed while it is prepared (its silo run).
    pub bed: Silo,
    /// The world of the drag (the bed with the intruder), once the intruder is in.
    pub world: Option<World>,
    /// The bed's profile and its Janssen analysis, once measured.
    pub profile: Option<(Profile, Analysis)>,
    /// The force samples of the drag.
    pub samples: Vec<ForceSample>,
    /// Grains the intruder displaced at its insertion.
    pub removed: usize,
    /// The bed with the intruder in place and settled, as the drag is about to start: its
    /// profile (one snapshot) and the floor's share of the vertical load.
    pub at_rest: Option<AtRest>,
    /// The stress field around the intruder in its frame ([`Drag::rod_frame`]), summed over the
    /// steady window every `field_every` steps (no grid and no samples when that is 0).
    pub field: FieldAccumulator,
    record_forces: bool,
    phase: DragPhase,
    phase_start: Real,
}

impl Drag {
    /// A drag run that first pours its bed.
    pub fn new(params: DragParams) -> Result<Drag> {
        params.check()?;
        let bed = Silo::new(params.bed.clone())?;
        Ok(Drag::with_bed(params, bed))
    }

    /// A drag run whose bed starts from a settled packing (another code's, or a saved one): the
    /// bed settles, its walls slide up and its profile is measured as after a pour.
    pub fn from_packing(params: DragParams, grains: &[(Vec3, Real)]) -> Result<Drag> {
        params.check()?;
        let mut bed_params = params.bed.clone();
        bed_params.count = grains.len() as u64;
        let bed = Silo::from_packing(bed_params, grains)?;
        Ok(Drag::with_bed(params, bed))
    }

    /// A drag run through `bed`, a finished silo run of this scene's bed (its profile measured):
    /// several drags (depths, directions, speeds) can share one bed.
    pub fn from_bed(params: DragParams, bed: Silo) -> Result<Drag> {
        params.check()?;
        if bed.phase() != super::silo::Phase::Done {
            return Err(Error::Scene(format!("the bed is still {}: a drag starts from a finished bed", bed.phase().name())));
        }
        let mut drag = Drag::with_bed(params, bed);
        drag.insert()?;
        Ok(drag)
    }

    fn with_bed(params: DragParams, bed: Silo) -> Drag {
        Drag {
            field: FieldAccumulator::new(2.0 * params.bed.radius),
            params,
            bed,
            world: None,
            profile: None,
            samples: Vec::new(),
            removed: 0,
            at_rest: None,
            record_forces: false,
            phase: DragPhase::Bed,
            phase_start: 0.0,
        }
    }

    /// The current phase.
    pub fn phase(&self) -> DragPhase {
        self.phase
    }

    /// The world now: the bed's, then the drag's.
    pub fn current_world(&self) -> &World {
        self.world.as_ref().unwrap_or(&self.bed.world)
    }

    /// Steps since the run began: the intruder's world goes on from the bed's, with its count.
    pub fn steps(&self) -> u64 {
        self.current_world().steps()
    }

    /// Simulated time since the run began (s), likewise.
    pub fn time(&self) -> Real {
        self.current_world().time()
    }

    /// Fraction of the run done, roughly (for progress bars): the bed is half.
    pub fn progress(&self) -> Real {
        match self.phase {
            DragPhase::Bed => 0.5 * self.bed.progress(),
            DragPhase::Settling => 0.5,
            DragPhase::Dragging => 0.55 + 0.45 * (self.travel() / self.params.drag_distance).clamp(0.0, 1.0),
            DragPhase::Done => 1.0,
        }
    }

    /// The shortest settling around the intruder (s): twice the time a grain takes to fall its
    /// own diameter from rest, 2 √(2 d/g). The grains removed leave a gap of up to a grain
    /// around the intruder; the bed above it is still at rest when the intruder goes in, and so
    /// passes the settling test (mean kinetic energy per grain) before it has fallen onto it.
    pub fn settle_min_time(&self) -> Real {
        let g = self.current_world().config().gravity.length().max(1e-12);
        2.0 * (2.0 * 2.0 * self.params.bed.radius / g).sqrt()
    }

    /// How far the intruder has travelled (m).
    pub fn travel(&self) -> Real {
        self.world.as_ref().map_or(0.0, |w| (w.bodies()[0].position.x - self.params.start).abs())
    }

    /// Advances up to `max_steps` steps, stopping where the phase (the bed's included) changes;
    /// returns the phase reached.
    pub fn advance(&mut self, max_steps: u64) -> Result<DragPhase> {
        let mut done = 0;
        // So that a caller counts each phase's steps exactly.
        let start = crate::scene::Scene::phase(self);
        while done < max_steps && self.phase != DragPhase::Done && crate::scene::Scene::phase(self) == start {
            match self.phase {
                DragPhase::Bed => {
                    let before = self.bed.world.steps();
                    self.bed.advance(max_steps - done)?;
                    done += self.bed.world.steps() - before;
                    if self.bed.phase() == super::silo::Phase::Done {
                        self.insert()?;
                    }
                }
                DragPhase::Settling => {
                    let w = self.world.as_mut().expect("the intruder is in");
                    let n = (50 - w.steps() % 50).min(max_steps - done);
                    w.run(n)?;
                    done += n;
                    if w.steps() % 50 == 0 {
                        let calm =
                            w.particles().kinetic_energy() / (w.particles().len().max(1) as Real) < self.params.bed.settle_threshold();
                        let settled = w.time() - self.phase_start;
                        let timeout = settled > self.params.bed.max_settle_time;
                        if (calm && settled >= self.settle_min_time()) || timeout {
                            self.start_drag()?;
                        }
                    }
                }
                DragPhase::Dragging => {
                    let (every, field_every) = (self.params.force_sample_every, self.params.field_every);
                    let w = self.world.as_mut().expect("the intruder is in");
                    let mut n = (every - w.steps() % every).min(max_steps - done);
                    if field_every > 0 {
                        n = n.min(field_every - w.steps() % field_every);
                    }
                    w.run(n)?;
                    done += n;
                    if field_every > 0 && w.steps() % field_every == 0 && self.travel() >= self.params.diameter {
                        self.sample_field();
                    }
                    let w = self.world.as_ref().expect("the intruder is in");
                    if w.steps() % every == 0 {
                        let b = &w.bodies()[0];
                        let (walls, bw) = (w.walls(), self.bed.box_walls());
                        let pair = |[i, j]: [usize; 2]| walls[i].force + walls[j].force;
                        let on_walls = WallForces { ends: pair(bw.x), sides: pair(bw.z), floor: walls[bw.floor].force };
                        self.samples.push(ForceSample {
                            time: w.time(),
                            x: b.position.x,
                            force: b.force,
                            torque: b.torque.z,
                            walls: Some(on_walls),
                        });
                        if self.travel() >= self.params.drag_distance {
                            self.phase = DragPhase::Done;
                        }
                    }
                }
                DragPhase::Done => break,
            }
        }
        Ok(self.phase)
    }

    /// Prepares the bed and settles it around the intruder: returns as the intruder is about to
    /// move (the phase is `Dragging`, no step of it taken).
    pub fn prepare(&mut self) -> Result<()> {
        while self.phase == DragPhase::Bed {
            self.bed.advance(500)?;
            if self.bed.phase() == super::silo::Phase::Done {
                self.insert()?;
            }
        }
        while self.phase == DragPhase::Settling {
            // To the next settling check, where the drag may start.
            let steps = self.world.as_ref().map_or(50, |w| 50 - w.steps() % 50);
            self.advance(steps)?;
        }
        Ok(())
    }

    /// Sets the tangential springs of the contacts around the intruder to zero (see
    /// [`World::clear_contact_history`]): the drag as another code starts it from a data file.
    pub fn clear_contact_history(&mut self) -> Result<()> {
        self.world_mut().clear_contact_history()
    }

    /// Stops the grains around the intruder where they lie (see [`World::quench`]).
    pub fn quench(&mut self) -> Result<()> {
        self.world_mut().quench()
    }

    /// Runs to the end, calling `progress` every `chunk` steps.
    pub fn run(&mut self, chunk: u64, progress: &mut dyn FnMut(&Drag)) -> Result<()> {
        while self.phase != DragPhase::Done {
            self.advance(chunk)?;
            progress(self);
        }
        Ok(())
    }

    /// The world the run steps now (the bed's, then the drag's), for live changes.
    fn world_mut(&mut self) -> &mut World {
        self.world.as_mut().unwrap_or(&mut self.bed.world)
    }

    /// Keeps each contact's force for the analysis and the app's views (force chains, the bed's
    /// live profile), in the bed and, once it is in, around the intruder. Default: off.
    pub fn set_record_forces(&mut self, on: bool) {
        self.record_forces = on;
        self.world_mut().set_record_forces(on);
    }

    /// Sets the wall friction μ_w live (next step); the intruder's too while μ_i follows μ_w.
    pub fn set_wall_friction(&mut self, mu: Real) -> Result<()> {
        self.world_mut().set_wall_friction(mu)?;
        (self.params.bed.wall_friction, self.bed.params.wall_friction) = (mu, mu);
        if self.params.intruder_friction.is_none() && self.world.is_some() {
            self.world_mut().set_body_friction(0, mu)?;
        }
        Ok(())
    }

    /// Sets the rolling friction μ_r of the grains, the walls and the rod live (next step).
    pub fn set_rolling_friction(&mut self, mu_r: Real) -> Result<()> {
        let w = self.world_mut();
        w.set_rolling_friction(mu_r)?;
        w.set_wall_rolling_friction(mu_r)?;
        if !w.bodies().is_empty() {
            w.set_body_rolling_friction(0, mu_r)?;
        }
        for p in [&mut self.params.bed, &mut self.bed.params] {
            (p.material.rolling_friction, p.wall_rolling_friction) = (mu_r, mu_r);
        }
        Ok(())
    }

    /// Sets the grain friction μ_g live (next step).
    pub fn set_grain_friction(&mut self, mu: Real) -> Result<()> {
        self.world_mut().set_grain_friction(mu)?;
        (self.params.bed.material.friction, self.bed.params.material.friction) = (mu, mu);
        Ok(())
    }

    /// Sets the intruder's friction μ_i live (it no longer follows μ_w).
    pub fn set_intruder_friction(&mut self, mu: Real) -> Result<()> {
        check("intruder_friction", mu, mu.is_finite() && mu >= 0.0, "≥ 0")?;
        self.params.intruder_friction = Some(mu);
        if let Some(w) = &mut self.world {
            w.set_body_friction(0, mu)?;
        }
        Ok(())
    }

    /// Sets the intruder's speed live (m/s along the drag's direction, > 0): while dragging it
    /// changes at once (the measurement then mixes speeds; the app shows it live).
    pub fn set_speed(&mut self, speed: Real) -> Result<()> {
        check("intruder_speed", speed, speed.is_finite() && speed > 0.0, "> 0 m/s")?;
        self.params.speed = speed * self.params.speed.signum();
        if self.phase == DragPhase::Dragging {
            let v = self.params.speed;
            let w = self.world.as_mut().expect("the intruder is in");
            w.set_body_motion(0, Motion { velocity: Vec3::new(v, 0.0, 0.0), ramp: 0.0, start: w.time() })?;
        }
        Ok(())
    }

    /// The drag measured so far (the window from one diameter of travel to now), once it has
    /// enough samples.
    pub fn measurement_so_far(&self) -> Option<DragMeasurement> {
        measure(&self.samples, self.params.start, self.params.diameter, self.travel().max(self.params.diameter)).ok()
    }

    /// The floor's share of the container's vertical load in the bed at rest (its profile's force
    /// balance): beside a measurement's [`crate::analysis::drag::DragBudget::floor_share`], it
    /// tells how much of the wall friction that held the weight up the drag took.
    pub fn floor_load_share_at_rest(&self) -> Real {
        self.bed.force_balance().floor_share()
    }

    /// F* = F/(σ0 A) of a measurement, with σ0 of the bed's fitted profile (when it determines it).
    pub fn f_star_of(&self, m: &DragMeasurement) -> Option<Real> {
        let sigma0 = self.profile.as_ref()?.1.fit.as_ref().ok()?.sigma0;
        Some(m.drag / (sigma0 * self.params.frontal_area()))
    }

    /// Measures the bed's profile, then puts the intruder in the bed's own world: the grains it
    /// overlaps are removed ([`World::remove_grains`]); every other grain keeps its state and
    /// every contact among them and with the walls keeps its tangential spring, so the wall
    /// friction the walls mobilised stays mobilised. The walls stop, and the bed settles around
    /// the rod.
    fn insert(&mut self) -> Result<()> {
        let profile = self.bed.profile()?;
        let analysis = janssen::analyse(&profile);
        let p = &self.params;
        let centre = Vec3::new(p.start, profile.surface - p.depth, 0.5 * p.bed.width);
        let mut body = Body::new(p.body_shape(), centre, Motion { velocity: Vec3::ZERO, ramp: 0.0, start: 0.0 }, p.mu_i());
        body.material = Some(0);
        // The rod's surface rolls as the walls' do.
        body.rolling_friction = p.bed.wall_rolling_friction;
        let mut world = self.bed.world.clone();
        for w in 0..world.walls().len() {
            world.set_wall_velocity(w, Vec3::ZERO)?;
        }
        // The contacts' forces are kept while the bed settles around the rod, for the profile
        // at rest taken as the drag starts (they change no number of the run).
        world.set_record_forces(true);
        let q = world.particles();
        let inside: Vec<bool> = (0..q.len()).map(|i| body.gap(q.x[i], q.radius[i]) < 0.0).collect();
        self.removed = world.remove_grains(|i| inside[i])?;
        world.add_body(body)?;
        self.world = Some(world);
        self.profile = Some((profile, analysis));
        self.phase = DragPhase::Settling;
        self.phase_start = self.world.as_ref().map_or(0.0, |w| w.time());
        Ok(())
    }

    fn start_drag(&mut self) -> Result<()> {
        let p = &self.params;
        let w = self.world.as_mut().expect("the intruder is in");
        let walls = self.bed.box_walls();
        let mut accumulator = ProfileAccumulator::new(p.bed.slab);
        accumulator.add(w, &walls);
        let floor = w.walls()[walls.floor].push();
        let wall_friction: Real = walls.sides().iter().map(|&k| -w.walls()[k].force.y).sum();
        let intruder = -w.bodies()[0].force.y;
        let q = w.particles();
        let weight = (0..q.len()).map(|i| q.mass(i)).sum::<Real>() * -w.config().gravity.y;
        self.at_rest = Some(AtRest { accumulator, floor, wall_friction, intruder, weight });
        w.set_record_forces(self.record_forces || p.field_every > 0);
        if p.field_every > 0 {
            let grid = self.rod_frame_grid();
            self.field.set_grid(grid);
        }
        let (p, w) = (&self.params, self.world.as_mut().expect("the intruder is in"));
        // A short ramp (the time to travel a tenth of a grain diameter) spares the bed a shock.
        let ramp = 0.2 * p.bed.radius / p.speed.abs();
        w.set_body_motion(0, Motion { velocity: Vec3::new(p.speed, 0.0, 0.0), ramp, start: w.time() })?;
        self.phase = DragPhase::Dragging;
        self.phase_start = w.time();
        Ok(())
    }

    /// The intruder's frame: x' = s (x − x_c) along the drag's direction s = ±1 from the
    /// intruder's centre x_c (so that x' > 0 is ahead of it), y and z as in the box. A tensor
    /// turns with it: σ_xy changes sign when s = −1.
    pub fn rod_frame(&self) -> (Real, Real) {
        let x_c = self.world.as_ref().map_or(self.params.start, |w| w.bodies()[0].position.x);
        (self.params.speed.signum(), x_c)
    }

    /// The grid of the field in the intruder's frame: cells a grain diameter c on a side through
    /// the width, one centred on the intruder's centre; from the floor to the free surface, and
    /// along x' as far as the walls allow over the whole steady window (at most 4 D either way),
    /// so that every cell lies in the box at every sample.
    pub fn rod_frame_grid(&self) -> FieldGrid {
        let p = &self.params;
        let c = 2.0 * p.bed.radius;
        let (s, l) = (p.speed.signum(), p.bed.length);
        let first = p.start + s * p.diameter;
        let (behind, ahead) = if s > 0.0 { (first, l - p.end()) } else { (l - first, p.end()) };
        let cells = |room: Real| ((room.min(4.0 * p.diameter) - 0.5 * c) / c).floor().max(0.0) as usize;
        let (nb, na) = (cells(behind), cells(ahead));
        let surface = self.profile.as_ref().map_or(p.bed.length, |(prof, _)| prof.surface);
        let y_c = surface - p.depth;
        let below = ((y_c - 0.5 * c) / c).floor().max(0.0) as usize;
        let y0 = y_c - (below as Real + 0.5) * c;
        let ny = ((surface - y0) / c).floor().max(1.0) as usize;
        FieldGrid { x0: -(nb as Real + 0.5) * c, y0, cell_x: c, cell_y: c, nx: nb + na + 1, ny, z0: 0.0, z1: p.bed.width }
    }

    /// The time-averaged stress around the intruder at its depth (see [`StressAround`]), once
    /// the field has samples (`field_every` > 0, past the first diameter of travel).
    pub fn stress_around(&self) -> Option<StressAround> {
        let field = self.field.field()?;
        let p = &self.params;
        let (r, d) = (0.5 * p.diameter, p.diameter);
        let g = field.grid;
        let y_c = self.profile.as_ref()?.0.surface - p.depth;
        let row = ((y_c - g.y0) / g.cell_y).floor();
        if row < 0.0 || row >= g.ny as Real {
            return None;
        }
        let mean = |inside: &dyn Fn(Real) -> bool, i: usize| -> Option<Real> {
            let (sum, n) = (0..g.nx)
                .map(|ix| field.cell(ix, row as usize))
                .filter(|c| inside(c.x))
                .fold((0.0, 0usize), |(s, n), c| (s + c.sigma.col(i)[i], n + 1));
            (n > 0).then(|| sum / n as Real)
        };
        let ahead = |x: Real| x > r && x <= r + d;
        let behind = |x: Real| x < -r && x >= -r - d;
        Some(StressAround {
            cell: g.cell_x,
            sigma_xx_ahead: mean(&ahead, 0),
            sigma_xx_behind: mean(&behind, 0),
            sigma_yy_ahead: mean(&ahead, 1),
            sigma_yy_behind: mean(&behind, 1),
        })
    }

    /// The time-averaged field around the intruder placed where the intruder is now, in the
    /// box's coordinates (for drawing it over the bed): x = x_c + s x', σ_xy turned with it.
    pub fn field_in_box(&self) -> Option<crate::analysis::field::StressField> {
        let mut f = self.field.field()?;
        let (s, x_c) = self.rod_frame();
        let g = &mut f.grid;
        if s > 0.0 {
            g.x0 += x_c;
        } else {
            // Mirrored: the columns in reverse order, σ_xy (and σ_xz) of the opposite sign.
            g.x0 = x_c - (g.x0 + g.nx as Real * g.cell_x);
            let (nx, ny) = (g.nx, g.ny);
            let old = f.sigma.clone();
            for iy in 0..ny {
                for ix in 0..nx {
                    let t = old[iy * nx + (nx - 1 - ix)];
                    let flip = glam::DMat3::from_diagonal(Vec3::new(-1.0, 1.0, 1.0));
                    f.sigma[iy * nx + ix] = flip * t * flip;
                }
            }
        }
        Some(f)
    }

    /// Adds the world's contacts, in the intruder's frame, to the field.
    fn sample_field(&mut self) {
        let (s, x_c) = self.rod_frame();
        let w = self.world.as_ref().expect("the intruder is in");
        let to_frame = |v: Vec3| Vec3::new(s * (v.x - x_c), v.y, v.z);
        self.field.add_sample_with(|add| {
            crate::analysis::stress::for_each_contact(w, |b| {
                add(Vec3::new(s * b.force.x, b.force.y, b.force.z), to_frame(b.start), to_frame(b.end))
            })
        });
    }

    /// What the run measured: the drag over the steady window with its error, and F* three
    /// ways (see [`DragResult`]). Needs a finished (or at least started) drag.
    pub fn result(&self) -> Result<DragResult> {
        let (profile, analysis) = self.profile.as_ref().ok_or_else(|| Error::Scene("the bed's profile is not measured yet".into()))?;
        let p = &self.params;
        let m = measure(&self.samples, p.start, p.diameter, p.drag_distance)?;
        let sigma0_fit = analysis.fit.as_ref().map(|f| f.sigma0).ok();
        let sigma0_fit_err = analysis.fit.as_ref().map(|f| f.sigma0_err).ok();
        let rho = p.bed.material.density;
        let theory = Janssen::theory_box(profile.packing_fraction, rho, p.bed.wall_friction, analysis.k, p.bed.length, p.bed.width);
        let sigma_yy_at_depth = profile_sigma_yy_at(profile, p.depth);
        let area = p.frontal_area();
        let d_grain = 2.0 * p.bed.radius;
        let inertial_number = (p.speed.abs() / p.diameter) * d_grain / (sigma_yy_at_depth / rho).sqrt();
        Ok(DragResult {
            measurement: m,
            sigma0_fit,
            sigma0_theory: theory.sigma0,
            y0_fit: analysis.fit.as_ref().map(|f| f.y0).ok(),
            k: analysis.k,
            sigma_yy_at_depth,
            f_star: sigma0_fit.map(|s| m.drag / (s * area)),
            sigma0_fit_err,
            // F* = F/(σ0 A): the relative errors of F and σ0 added in quadrature (independent:
            // σ0 is the bed's before the rod moves, F the drag's).
            f_star_err: sigma0_fit.zip(sigma0_fit_err).map(|(s, e)| m.drag / (s * area) * (m.drag_stderr / m.drag).hypot(e / s)),
            f_star_formula: m.drag / (theory.sigma0 * area),
            f_star_local: m.drag / (sigma_yy_at_depth * area),
            inertial_number,
            frontal_area: area,
            removed: self.removed,
        })
    }
}

/// σ_yy at `depth` below the free surface (Pa): linear between the slabs' centres.
pub fn profile_sigma_yy_at(profile: &Profile, depth: Real) -> Real {
    let pts = janssen::profile_points(profile);
    let mut best = (Real::INFINITY, 0.0);
    for w in pts.windows(2) {
        let ((z0, s0), (z1, s1)) = (w[0], w[1]);
        let (lo, hi) = if z0 < z1 { ((z0, s0), (z1, s1)) } else { ((z1, s1), (z0, s0)) };
        if depth >= lo.0 && depth <= hi.0 && hi.0 > lo.0 {
            return lo.1 + (hi.1 - lo.1) * (depth - lo.0) / (hi.0 - lo.0);
        }
    }
    // Outside the slabs: the nearest slab's value.
    for &(z, s) in &pts {
        if (z - depth).abs() < best.0 {
            best = ((z - depth).abs(), s);
        }
    }
    best.1
}

/// What a drag run measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DragResult {
    /// The drag, lift and torque over the steady window, with their errors.
    pub measurement: DragMeasurement,
    /// σ0 of the bed's fitted Janssen profile (Pa), when the profile determines it.
    pub sigma0_fit: Option<Real>,
    /// σ0 of Janssen's formula with the bed's measured φ and K, μ_w and the box (Pa).
    pub sigma0_theory: Real,
    /// y0 of the fit (m), when determined.
    pub y0_fit: Option<Real>,
    /// K = σ_rr/σ_yy of the bed's saturated slabs.
    pub k: Real,
    /// The bed's σ_yy at the intruder's depth (Pa).
    pub sigma_yy_at_depth: Real,
    /// F* = F/(σ0 A) with the fitted σ0 (A the frontal area: D W for the cylinder).
    pub f_star: Option<Real>,
    /// σ0's standard error (Pa), from the fit.
    pub sigma0_fit_err: Option<Real>,
    /// F*'s standard error: F's and σ0's relative errors in quadrature.
    pub f_star_err: Option<Real>,
    /// F* with Janssen's formula's σ0.
    pub f_star_formula: Real,
    /// F* with the measured σ_yy at the intruder's depth.
    pub f_star_local: Real,
    /// The inertial number I = γ̇ d / √(σ_yy/ρ) with γ̇ = v/D (quasi-static below about 1e-3).
    pub inertial_number: Real,
    /// The frontal area A (m²).
    pub frontal_area: Real,
    /// Grains removed to place the intruder.
    pub removed: usize,
}

impl super::Scene for Drag {
    fn name(&self) -> &'static str {
        "drag"
    }
    fn world(&self) -> &World {
        self.current_world()
    }
    fn steps(&self) -> u64 {
        Drag::steps(self)
    }
    fn time(&self) -> Real {
        Drag::time(self)
    }
    /// The bed's phase while it is prepared, then the drag's.
    fn phase(&self) -> &'static str {
        if self.phase == DragPhase::Bed { self.bed.phase().name() } else { self.phase.name() }
    }
    fn done(&self) -> bool {
        self.phase == DragPhase::Done
    }
    fn advance(&mut self, max_steps: u64) -> Result<()> {
        Drag::advance(self, max_steps).map(|_| ())
    }
    fn progress(&self) -> Real {
        Drag::progress(self)
    }
    fn status(&self) -> String {
        format!("{} {:.1} mm", self.phase.name(), self.travel() * 1e3)
    }
    fn save_state(&self) -> Result<Vec<u8>> {
        Drag::save_state(self)
    }
    fn set_record_forces(&mut self, on: bool) {
        Drag::set_record_forces(self, on);
    }
    fn parameters(&self) -> Vec<(&'static str, String)> {
        crate::scene::SceneParams::key_values(&self.params)
    }
    fn outputs(&self) -> Result<super::Outputs> {
        Drag::outputs(self)
    }
    fn settled_pour(&self) -> bool {
        self.bed.mobilization_before.is_some()
    }
}
