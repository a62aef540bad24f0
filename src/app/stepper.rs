//! The simulation's half of the browser app's Web Worker: it takes a scene's state file, steps it
//! in time slices and hands back its state file after each, so that the page's thread only draws
//! and answers the panel, at its own frame rate however heavy the scene. The page sends a new
//! state whenever the user changes something (a slider, a reset, play after pause) and keeps
//! drawing the latest state the worker handed back; `web` carries the messages, `web/worker.js`
//! runs this in the worker.
//!
//! Stepping goes through [`Live::step_within`], as the page's own stepping does, and a state file
//! continues with the same bits ([`crate::persist`]), so a run through the worker is the run the
//! page would have made.

use super::{Live, SceneKind};
use crate::Real;
use crate::error::{Error, Result};
use web_time::Instant;

/// A scene stepped on behalf of the page.
#[derive(Default)]
pub struct Stepper {
    live: Option<Live>,
    /// The silo's box the side walls move towards, (L, W) in m.
    target: (Real, Real),
}

impl Stepper {
    /// A stepper with nothing to step.
    pub fn new() -> Stepper {
        Stepper::default()
    }

    /// Takes the scene `kind` from its state file, with the silo's side walls moving towards
    /// `target` = (L, W) (m). On an error the stepper keeps nothing to step.
    pub fn load(&mut self, kind: SceneKind, state: &[u8], target: (Real, Real)) -> Result<()> {
        self.live = None;
        self.live = Some(Live::from_state(kind, state)?);
        self.target = target;
        Ok(())
    }

    /// Steps for `budget_ms` of wall time (or until the run ends); returns the steps taken. A run
    /// that fails keeps its last good state (the core's guards) and reports why.
    pub fn run(&mut self, budget_ms: f64) -> Result<u64> {
        let live = self.live.as_mut().ok_or_else(|| Error::Scene("the worker has no scene to step".into()))?;
        live.step_within(&Instant::now(), budget_ms, self.target)
    }

    /// Whether the scene's run is over (nothing more to step until the page sends a change).
    pub fn done(&self) -> bool {
        self.live.as_ref().is_none_or(|l| l.scene().done())
    }

    /// The scene's state file now.
    pub fn state(&self) -> Result<Vec<u8>> {
        self.live.as_ref().ok_or_else(|| Error::Scene("the worker has no scene".into()))?.state()
    }

    /// The scene stepped (for tests).
    pub fn live(&self) -> Option<&Live> {
        self.live.as_ref()
    }
}
