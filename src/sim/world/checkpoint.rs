//! Checkpoint and rollback: the state a step changes, copied every `checkpoint_interval` steps,
//! and the deterministic replay that brings a world back to its last good step after a guard
//! failed.

use super::StepStats;
use super::World;
use super::energy::EnergyLedger;
use crate::math::Real;
use crate::sim::body::Body;
use crate::sim::neighbour::{PairList, SkinReference};
use crate::sim::particles::Particles;
use crate::sim::walls::Wall;

/// Everything that changes during a run (what a checkpoint holds).
#[derive(Debug, PartialEq)]
pub(crate) struct State {
    pub(crate) particles: Particles,
    pub(crate) walls: Vec<Wall>,
    pub(crate) pairs: PairList,
    pub(crate) wall_pairs: PairList,
    /// The rigid bodies (intruders) and their contact candidates (body, grain).
    pub(crate) bodies: Vec<Body>,
    pub(crate) body_pairs: PairList,
    /// The neighbour rebuild's reference positions and trigger.
    pub(crate) skin: SkinReference,
    pub(crate) time: Real,
    pub(crate) step: u64,
    pub(crate) stats: StepStats,
    pub(crate) ledger: Option<Box<EnergyLedger>>,
}

crate::sim::clone_by_field!(State { particles, walls, pairs, wall_pairs, bodies, body_pairs, skin, time, step, stats, ledger });

impl World {
    /// Heap bytes of the rollback checkpoint.
    pub fn checkpoint_bytes(&self) -> usize {
        self.checkpoint
            .as_ref()
            .map_or(0, |c| c.particles.heap_bytes() + c.pairs.heap_bytes() + c.wall_pairs.heap_bytes() + c.skin.heap_bytes())
    }

    /// Whether a step may run the next one's first half-kick and drift inside its force pass:
    /// with checkpoints on (a failed guard then rolls back and replays), and without the energy
    /// ledger (its audit reads the state between the pass and the kick), bodies or the rolling
    /// stage (they add to the grains' forces after the pass).
    pub(in crate::sim) fn fusable(&self) -> bool {
        self.config.checkpoint_interval > 0 && self.state.ledger.is_none() && self.state.bodies.is_empty() && !self.rolling
    }

    /// Whether a checkpoint is taken at the start of step `step` + 1.
    pub(in crate::sim) fn checkpoint_due(&self, step: u64) -> bool {
        self.config.checkpoint_interval > 0
            && match &self.checkpoint {
                Some(c) => step - c.step >= self.config.checkpoint_interval,
                None => true,
            }
    }

    pub(in crate::sim) fn take_checkpoint(&mut self) {
        if self.config.checkpoint_interval > 0 {
            match &mut self.checkpoint {
                Some(c) => (**c).clone_from(&self.state),
                None => self.checkpoint = Some(Box::new(self.state.clone())),
            }
        }
    }

    /// Restores the checkpoint and replays (deterministically) up to `target` steps.
    pub(in crate::sim) fn rollback_to(&mut self, target: u64) {
        if let Some(c) = &self.checkpoint {
            self.state.clone_from(c);
            self.pending = None;
            self.threads.rebuild(self.state.particles.len(), &self.state.pairs, &self.state.wall_pairs);
            while self.state.step < target {
                if self.advance(false).is_err() {
                    break; // cannot happen: these steps succeeded before
                }
            }
        }
    }
}
