//! The app's impact scene: one sphere against a rigid wall (or two spheres), replayed in slow
//! motion over and over, with its force–overlap trace drawn over Hertz's elastic curve
//! F = (4/3) E* √R* δ^{3/2} (Johnson 1985, eq. 4.22; the scene is Chung & Ooi 2011's tests 1–4).
//!
//! The sphere starts a quarter radius from contact, so the approach, the loading, the rebound and
//! the spin after an oblique hit are all visible. Each impact lasts about two seconds on screen.

use crate::Real;
use crate::error::Result;
use crate::math::Vec3;
use crate::scene::SceneParams;
use crate::scene::impact::{HertzImpact, ImpactParams, Target};
use crate::sim::World;

/// Wall-clock seconds one contact takes on screen.
const CONTACT_ON_SCREEN_S: Real = 2.0;
/// Wall-clock pause between replays (s).
const PAUSE_S: Real = 1.0;

/// What the last contact measured (None until it ended).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImpactReadout {
    /// Contact duration (s).
    pub duration: Real,
    /// Peak overlap (m).
    pub max_overlap: Real,
    /// Peak normal force (N).
    pub max_force: Real,
    /// Normal restitution of the centres.
    pub restitution: Real,
    /// Spin of the (upper) sphere after the rebound (rad/s).
    pub spin_out: Real,
}

/// A running impact.
pub struct ImpactDemo {
    /// The parameters it was built from.
    pub params: ImpactParams,
    /// The world (gravity off).
    pub world: World,
    /// Elastic Hertz values at this speed.
    pub hertz: HertzImpact,
    /// (overlap m, normal force N) of the current contact, one point per step.
    pub trace: Vec<[Real; 2]>,
    /// The last finished contact.
    pub last: Option<ImpactReadout>,
    /// The trace of the last finished contact (shown until the next contact begins).
    pub last_trace: Vec<[Real; 2]>,
    gap: Real,
    contact_start: Option<Real>,
    current: ImpactReadout,
    normal_speed_in: Real,
    pause_left: Real,
    separated: bool,
}

/// The demo's defaults: a soft 10 mm ball (E = 1 MPa, ρ = 1100 kg/m³, e = 0.7, μ = 0.3) at 1 m/s,
/// 20° from the normal: δ_max/R ≈ 10 %, so the overlap is visible.
pub fn demo_impact_params() -> ImpactParams {
    let mut p = ImpactParams::default();
    p.set_all([
        ("radius", "5e-3"),
        ("youngs_modulus", "1e6"),
        ("poisson_ratio", "0.3"),
        ("density", "1100"),
        ("restitution", "0.7"),
        ("friction", "0.3"),
        ("speed", "1"),
        ("angle_deg", "20"),
    ])
    .expect("valid demo impact keys");
    p
}

impl ImpactDemo {
    /// Builds the impact with the sphere(s) a quarter radius from contact.
    pub fn new(params: ImpactParams) -> Result<ImpactDemo> {
        let touching = params.build()?;
        let gap = 0.25 * params.radius;
        let mut particles = touching.particles().clone();
        // Back each sphere away along its own velocity so it reaches contact exactly at δ = 0.
        let n = particles.len();
        let approach = params.normal_speed() / n as Real;
        for i in 0..n {
            let v = particles.v[i];
            particles.x[i] -= v * (gap / n as Real / approach);
        }
        let world = World::new(touching.config().clone(), touching.materials().to_vec(), particles, touching.walls().to_vec())?;
        Ok(ImpactDemo {
            hertz: params.hertz(),
            normal_speed_in: params.normal_speed(),
            params,
            world,
            trace: Vec::new(),
            last: None,
            last_trace: Vec::new(),
            gap,
            contact_start: None,
            current: ImpactReadout::default(),
            pause_left: 0.0,
            separated: false,
        })
    }

    /// Overlap δ (m, > 0 in contact) and the unit normal pointing to the upper sphere.
    pub fn overlap(&self) -> (Real, Vec3) {
        let p = self.world.particles();
        let r = self.params.radius;
        match self.params.target {
            Target::Wall => (r - p.x[0].y, Vec3::Y),
            Target::Sphere => {
                let d = p.x[0] - p.x[1];
                (2.0 * r - d.length(), d.normalize())
            }
        }
    }

    /// Simulated seconds per wall-clock second: the contact takes `CONTACT_ON_SCREEN_S`.
    pub fn time_scale(&self) -> Real {
        self.hertz.duration / CONTACT_ON_SCREEN_S
    }

    /// Advances by `frame_dt` wall seconds of slow motion; restarts after the rebound. Returns the
    /// steps taken.
    pub fn advance(&mut self, frame_dt: Real) -> Result<u64> {
        if self.separated {
            self.pause_left -= frame_dt;
            if self.pause_left <= 0.0 {
                let (last, trace) = (self.last, std::mem::take(&mut self.trace));
                *self = ImpactDemo::new(self.params.clone())?;
                self.last = last;
                self.last_trace = trace;
            }
            return Ok(0);
        }
        let dt = self.world.config().dt;
        let steps = ((frame_dt.min(0.1) * self.time_scale() / dt).ceil() as u64).max(1);
        for _ in 0..steps {
            self.world.step()?;
            let (d, n) = self.overlap();
            if d > 0.0 {
                let f_n = self.world.particles().force[0].dot(n);
                let start = *self.contact_start.get_or_insert(self.world.time() - dt);
                self.trace.push([d, f_n]);
                self.current.max_overlap = self.current.max_overlap.max(d);
                self.current.max_force = self.current.max_force.max(f_n);
                self.current.duration = self.world.time() - start;
            } else if self.contact_start.is_some() && !self.separated && -d > self.gap {
                // Back at the starting gap: the rebound is complete.
                let p = self.world.particles();
                let v_rel = match self.params.target {
                    Target::Wall => p.v[0],
                    Target::Sphere => p.v[0] - p.v[1],
                };
                self.current.restitution = v_rel.dot(n) / self.normal_speed_in;
                self.current.spin_out = p.omega[0].z;
                self.last = Some(self.current);
                self.separated = true;
                self.pause_left = PAUSE_S;
                break;
            }
        }
        Ok(steps)
    }

    /// The trace to draw: the current contact's, or the last one's before the next contact.
    pub fn shown_trace(&self) -> &[[Real; 2]] {
        if self.trace.is_empty() { &self.last_trace } else { &self.trace }
    }

    /// Hertz's elastic curve F(δ) (N) for δ (m).
    pub fn hertz_force(&self, overlap: Real) -> Real {
        let (e_star, r_star, _) = self.params.effective();
        4.0 / 3.0 * e_star * r_star.sqrt() * crate::math::pow(overlap.max(0.0), 1.5)
    }
}
