//! The impact as a run of the command line: stepped until the contact ends, then measured
//! ([`ImpactParams::run`] in one call). Its summary: the contact's duration, peak overlap and
//! force with Hertz's elastic values beside them, the restitutions, the rebound's spin and angle.

use super::{Contact, ImpactParams, ImpactRecorder, ImpactResult};
use crate::error::{Error, Result};
use crate::math::Real;
use crate::scene::outputs::{Outputs, Summary};
use crate::sim::World;

/// An impact being run.
pub struct Impact {
    /// The parameters.
    pub params: ImpactParams,
    /// The world (gravity off).
    pub world: World,
    recorder: ImpactRecorder,
    max_steps: u64,
    result: Option<ImpactResult>,
}

impl Impact {
    /// The impact with the sphere touching its target.
    pub fn new(params: ImpactParams) -> Result<Impact> {
        let world = params.build()?;
        let recorder = ImpactRecorder::new(&world, params.radius, params.struck());
        let max_steps = (40.0 * params.hertz().duration / world.config().dt) as u64 + 1000;
        Ok(Impact { params, world, recorder, max_steps, result: None })
    }

    /// Steps up to `n` times, until the contact ends.
    pub fn advance(&mut self, n: u64) -> Result<()> {
        for _ in 0..n {
            if self.result.is_some() {
                break;
            }
            if self.world.steps() >= self.max_steps {
                return Err(Error::Scene(format!("impact did not end within {} steps", self.max_steps)));
            }
            self.world.step()?;
            if self.recorder.record(&self.world) == Contact::Ended {
                let mut r = self.recorder.result.clone();
                r.hertz = self.params.hertz();
                r.spin_in = self.params.spin;
                self.result = Some(r);
            }
        }
        Ok(())
    }

    /// What the finished contact measured.
    pub fn result(&self) -> Option<&ImpactResult> {
        self.result.as_ref()
    }

    /// The finished impact's outputs (its summary).
    pub fn outputs(&self) -> Result<Outputs> {
        let r = self.result.as_ref().ok_or_else(|| Error::Scene("the impact has not ended yet".into()))?;
        let hertz = Summary::new()
            .with("max_overlap", r.hertz.max_overlap)
            .with("max_normal_force", r.hertz.max_force)
            .with("contact_duration", r.hertz.duration);
        let summary = Summary::new()
            .with("scene", "impact")
            .with("contact_duration", r.contact_duration)
            .with("max_overlap", r.max_overlap)
            .with("max_normal_force", r.max_normal_force)
            .with("restitution", r.restitution)
            .with("tangential_restitution", r.tangential_restitution)
            .with("rebound_spin", r.rebound_spin)
            .with("rebound_angle_deg", r.rebound_angle_deg)
            .with("steps", r.steps)
            .with("sim_time", self.world.time())
            .with("dt", r.dt)
            .with("hertz", hertz);
        Ok(Outputs { summary, ..Outputs::default() })
    }
}

impl ImpactParams {
    /// Runs the impact to separation and measures it.
    pub fn run(&self) -> Result<ImpactResult> {
        let mut impact = Impact::new(self.clone())?;
        while impact.result.is_none() {
            impact.advance(10_000)?;
        }
        Ok(impact.result.expect("ended"))
    }
}

impl crate::scene::Scene for Impact {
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
        if self.result.is_some() { "done" } else { "contact" }
    }
    fn done(&self) -> bool {
        self.result.is_some()
    }
    fn advance(&mut self, max_steps: u64) -> Result<()> {
        Impact::advance(self, max_steps)
    }
    /// Against the elastic contact's duration.
    fn progress(&self) -> Real {
        if self.result.is_some() { 1.0 } else { (self.world.time() / self.params.hertz().duration).min(0.99) }
    }
    fn status(&self) -> String {
        format!("impact {} steps", self.world.steps())
    }
    fn save_state(&self) -> Result<Vec<u8>> {
        Err(Error::Scene("the impact keeps no state file (it runs in seconds)".into()))
    }
    fn set_record_forces(&mut self, on: bool) {
        self.world.set_record_forces(on);
    }
    fn parameters(&self) -> Vec<(&'static str, String)> {
        crate::scene::SceneParams::key_values(&self.params)
    }
    fn outputs(&self) -> Result<Outputs> {
        Impact::outputs(self)
    }
}
