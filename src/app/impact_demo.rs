//! The app's impact scene: one sphere against a rigid wall (or two spheres), replayed in slow
//! motion over and over, with its force–overlap trace drawn over Hertz's elastic curve
//! F = (4/3) E* √R* δ^{3/2} (Johnson 1985, eq. 4.22; the scene is Chung & Ooi 2011's tests 1–4).
//!
//! The sphere starts a quarter radius from contact, so the approach, the loading, the rebound and
//! the spin after an oblique hit are all visible. Each impact lasts about two seconds on screen.

use crate::Real;
use crate::error::Result;
use crate::scene::SceneParams;
use crate::scene::impact::{HertzImpact, ImpactParams, ImpactRecorder, ImpactResult};
use crate::sim::World;

/// Wall-clock seconds one contact takes on screen.
const CONTACT_ON_SCREEN_S: Real = 2.0;
/// Wall-clock pause between replays (s).
const PAUSE_S: Real = 1.0;

/// A running impact.
pub struct ImpactDemo {
    /// The parameters it was built from.
    pub params: ImpactParams,
    /// The world (gravity off).
    pub world: World,
    /// Elastic Hertz values at this speed.
    pub hertz: HertzImpact,
    /// The measurement of the current contact.
    pub recorder: ImpactRecorder,
    /// What the last finished contact measured (its trace is shown until the next one begins).
    pub last: Option<ImpactResult>,
    gap: Real,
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
        let world = params.build_apart(0.25)?;
        Ok(ImpactDemo {
            hertz: params.hertz(),
            recorder: ImpactRecorder::new(&world, params.radius, params.struck()),
            gap: 0.25 * params.radius,
            params,
            world,
            last: None,
            pause_left: 0.0,
            separated: false,
        })
    }

    /// Simulated seconds per wall-clock second: the contact takes `CONTACT_ON_SCREEN_S`.
    pub fn time_scale(&self) -> Real {
        self.hertz.duration / CONTACT_ON_SCREEN_S
    }

    /// Plays `frame_dt` wall seconds of slow motion; restarts after the rebound. Returns the
    /// steps taken.
    pub fn play(&mut self, frame_dt: Real) -> Result<u64> {
        if self.separated {
            self.pause_left -= frame_dt;
            if self.pause_left <= 0.0 {
                let last = self.last.take();
                *self = ImpactDemo::new(self.params.clone())?;
                self.last = last;
            }
            return Ok(0);
        }
        let dt = self.world.config().dt;
        let steps = ((frame_dt.min(0.1) * self.time_scale() / dt).ceil() as u64).max(1);
        for _ in 0..steps {
            self.world.step()?;
            self.recorder.record(&self.world);
            // Back at the starting gap after the contact: the rebound is complete.
            if self.recorder.ended() && -self.recorder.overlap(&self.world).0 > self.gap {
                self.last = Some(self.recorder.result.clone());
                self.separated = true;
                self.pause_left = PAUSE_S;
                break;
            }
        }
        Ok(steps)
    }

    /// The trace to draw, (overlap m, normal force N): the current contact's, or the last one's
    /// before the next contact begins.
    pub fn shown_trace(&self) -> &[(Real, Real)] {
        match &self.last {
            Some(last) if !self.recorder.started() => &last.trace,
            _ => &self.recorder.result.trace,
        }
    }
}

/// The replay as a scene of the session: stepped by [`ImpactDemo::play`] at its slow-motion
/// rate, or a step at a time (the step button); it replays for ever and keeps no state file.
impl crate::scene::Scene for ImpactDemo {
    fn name(&self) -> &'static str {
        "impact"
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
        "impact"
    }
    fn done(&self) -> bool {
        false
    }
    fn advance(&mut self, max_steps: u64) -> Result<()> {
        self.world.run(max_steps)
    }
    fn progress(&self) -> Real {
        0.0
    }
    fn status(&self) -> String {
        format!("impact {} steps", self.world.steps())
    }
    fn save_state(&self) -> Result<Vec<u8>> {
        Err(crate::error::Error::Scene("the impact replay keeps no state file".into()))
    }
    fn set_record_forces(&mut self, on: bool) {
        self.world.set_record_forces(on);
    }
    fn parameters(&self) -> Vec<(&'static str, String)> {
        crate::scene::SceneParams::key_values(&self.params)
    }
    fn outputs(&self) -> Result<crate::scene::Outputs> {
        Err(crate::error::Error::Scene("the impact replay has no outputs of its own: run the impact scene".into()))
    }
}
