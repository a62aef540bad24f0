//! The measurement of one impact, fed the world after each step: where the contact starts and
//! ends (interpolated to δ = 0 between steps), its peak overlap and forces, the force–overlap
//! trace, and the velocities before and after. The scene's run, the validation cases and the
//! app's slow-motion replay all measure with it.

use super::ImpactResult;
use crate::math::{Real, Vec3, atan2};
use crate::sim::World;

/// What the upper sphere (grain 0, radius `r`) hits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Struck {
    /// The plane y = 0 (normal +y).
    Wall,
    /// Grain 1, of radius `radius` (m).
    Sphere {
        /// Its radius (m).
        radius: Real,
    },
}

/// Where a contact stands after a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Contact {
    /// Not touching yet.
    Before,
    /// Touching.
    Touching,
    /// The contact ended in this step.
    Ended,
    /// Apart again after the contact.
    After,
}

/// The recorder.
#[derive(Clone, Debug)]
pub struct ImpactRecorder {
    r: Real,
    struck: Struck,
    /// Overlap and time after the previous step.
    prev: (Real, Real),
    start: Option<Real>,
    end: Option<Real>,
    /// Relative centre velocity and contact-point velocity before the impact.
    v_in: Vec3,
    cp_in: Vec3,
    /// What has been measured so far (velocities after the contact once it ended).
    pub result: ImpactResult,
}

impl ImpactRecorder {
    /// Starts recording `world` as it is now: grain 0 of radius `r` against `struck`.
    pub fn new(world: &World, r: Real, struck: Struck) -> ImpactRecorder {
        let mut rec = ImpactRecorder {
            r,
            struck,
            prev: (0.0, world.time()),
            start: None,
            end: None,
            v_in: Vec3::ZERO,
            cp_in: Vec3::ZERO,
            result: ImpactResult { dt: world.config().dt, ..Default::default() },
        };
        rec.prev.0 = rec.overlap(world).0;
        let (v, cp) = rec.relative_velocities(world);
        (rec.v_in, rec.cp_in) = (v, cp);
        rec.result.normal_speed_in = -v.y;
        rec.result.contact_tangential_in = cp.x;
        rec.result.spin_in = world.particles().omega[0].z;
        rec
    }

    /// Overlap δ (m, > 0 in contact) and the unit normal pointing to the upper sphere.
    pub fn overlap(&self, world: &World) -> (Real, Vec3) {
        let p = world.particles();
        match self.struck {
            Struck::Wall => (self.r - p.x[0].y, Vec3::Y),
            Struck::Sphere { radius } => {
                let d = p.x[0] - p.x[1];
                (self.r + radius - d.length(), d.normalize())
            }
        }
    }

    /// The upper sphere's velocity relative to the target's, of the centres and of the contact
    /// points (at −r ŷ on the upper sphere, +R ŷ on a lower one).
    fn relative_velocities(&self, world: &World) -> (Vec3, Vec3) {
        let p = world.particles();
        let cp = |i: usize, arm: Vec3| p.v[i] + p.omega[i].cross(arm);
        match self.struck {
            Struck::Wall => (p.v[0], cp(0, -self.r * Vec3::Y)),
            Struck::Sphere { radius } => (p.v[0] - p.v[1], cp(0, -self.r * Vec3::Y) - cp(1, radius * Vec3::Y)),
        }
    }

    /// Records the step the world has just taken.
    pub fn record(&mut self, world: &World) -> Contact {
        let (d, n) = self.overlap(world);
        let (t, dt) = (world.time(), self.result.dt);
        let (d0, t0) = self.prev;
        self.prev = (d, t);
        if self.end.is_some() {
            return Contact::After;
        }
        if d > 0.0 {
            if self.start.is_none() {
                // Interpolated to δ = 0 between the two states (exactly t0 if it touched then).
                self.start = Some(if d0 >= 0.0 { t0 } else { t - dt + dt * -d0 / (d - d0) });
            }
            let f = world.particles().force[0].get();
            let f_n = f.dot(n);
            let r = &mut self.result;
            r.max_overlap = r.max_overlap.max(d);
            r.max_normal_force = r.max_normal_force.max(f_n);
            r.max_tangential_force = r.max_tangential_force.max((f - f_n * n).length());
            r.trace.push((d, f_n));
            return Contact::Touching;
        }
        let Some(start) = self.start else { return Contact::Before };
        // The contact ended during this step: interpolate δ = 0 between the two states.
        let end = t - dt + dt * d0 / (d0 - d);
        self.end = Some(end);
        let (v_out, cp_out) = self.relative_velocities(world);
        let r = &mut self.result;
        r.contact_duration = end - start;
        r.steps = world.steps();
        r.restitution = v_out.y / -self.v_in.y;
        r.tangential_restitution = if self.v_in.x != 0.0 { v_out.x / self.v_in.x } else { Real::NAN };
        r.rebound_spin = world.particles().omega[0].z;
        r.contact_tangential_out = cp_out.x;
        r.rebound_angle_deg = atan2(cp_out.x, v_out.y).to_degrees();
        Contact::Ended
    }

    /// Whether the contact has ended.
    pub fn ended(&self) -> bool {
        self.end.is_some()
    }

    /// Whether the contact has begun.
    pub fn started(&self) -> bool {
        self.start.is_some()
    }

    /// Time since the contact began (s), while it lasts; its duration after.
    pub fn contact_time(&self, world: &World) -> Real {
        match (self.start, self.end) {
            (Some(s), Some(e)) => e - s,
            (Some(s), None) => world.time() - s,
            _ => 0.0,
        }
    }
}
