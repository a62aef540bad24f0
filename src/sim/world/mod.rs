//! The world: grains, walls, their contacts, and `World::step`.
//!
//! One step (velocity Verlet for translation and rotation; Allen & Tildesley 1987, §3.2), as
//! [`World::step`] runs it ([`step`]):
//! 1. half-kick and drift: v += ½Δt (F/m + g), ω += ½Δt τ/I, x += Δt v ([`crate::sim::integrate`]),
//!    guarded against tunnelling; walls move;
//! 2. neighbours: rebuild the cell grid and Verlet list if anything moved more than half the skin
//!    ([`crate::sim::neighbour`]);
//! 3. contacts: grain–grain, then grain–wall forces and torques, in a fixed order
//!    ([`crate::sim::pass`], on the threads of [`crate::sim::parallel`]);
//! 4. bodies: grain–body forces and torques, after every grain's pairs and walls, and the
//!    bodies' prescribed motion ([`crate::sim::body`]);
//! 5. guard: overlap/radius and finiteness checks;
//! 6. second half-kick.
//!
//! Inside [`World::run`], between two of its steps, 3–5 and the next step's 1 run as one pass
//! over chunks of grains: each chunk is kicked, kicked and drifted as soon as its forces are
//! complete, while it is still in cache (see `pass::FusedIntegration`). The same operations on
//! each grain, so the same bits as stepping one step at a time.
//!
//! A failed guard rolls the world back to the state after the last good step (from a checkpoint
//! and a deterministic replay, [`checkpoint`]) and returns [`crate::Error::Unstable`].
//!
//! The rest of the world's concerns have a file each: its settings ([`config`]), construction
//! ([`build`]), live changes ([`edit`]), the critical step ([`critical_step`]), the energy
//! ledger ([`energy`]) and its part of a state file ([`persist`]).

mod build;
mod checkpoint;
mod config;
mod critical_step;
mod edit;
mod energy;
mod persist;
mod rolling;
mod step;

pub use build::WorldBuilder;
pub(in crate::sim) use checkpoint::State;
pub use config::{Guard, MAX_GRAINS, STANDARD_GRAVITY, Skips, StepStats, WorldConfig};
pub use critical_step::CriticalStep;
pub use edit::RecordedContact;
pub use energy::{EnergyBalance, EnergyLedger};

use super::parallel::Parallel;
use super::pass::wall_pass::WallSum;
use crate::math::Real;
use crate::sim::body::Body;
use crate::sim::integrate::Travel;
use crate::sim::material::{Material, PairParams};
use crate::sim::neighbour::{Grid, PairList};
use crate::sim::particles::Particles;
use crate::sim::simd::{SimdKernel, SimdPath};
use crate::sim::timers::StageTimes;
use crate::sim::walls::Wall;

/// A DEM world of frictional spheres and plane walls.
#[derive(Clone, Debug)]
pub struct World {
    /// Settings (dt may change live; see [`World::set_dt`]).
    pub(in crate::sim) config: WorldConfig,
    /// The material table; grains and walls refer to it by index.
    pub(in crate::sim) materials: Vec<Material>,
    /// Mixed parameters of every (material, material) pair, row-major.
    pub(in crate::sim) pair_params: Vec<PairParams>,
    /// Mixed parameters of every (wall, grain material) pair, row-major.
    pub(in crate::sim) wall_params: Vec<PairParams>,
    /// Mixed parameters of every (body, grain material) pair, row-major.
    pub(in crate::sim) body_params: Vec<PairParams>,
    /// The Verlet skin (m).
    pub(in crate::sim) skin: Real,
    /// Whether the tangential stage (history, torques, rotation) runs: some friction is non-zero.
    pub(in crate::sim) tangential: bool,
    /// Whether the rolling stage runs: some μ_r is non-zero (see [`crate::sim::RollingModel`]).
    pub(in crate::sim) rolling: bool,
    /// The radius (m) and 1/mass (1/kg) of every grain, when all have the same (and the skip is
    /// on); found at each neighbour rebuild, which follows every change of the grains.
    pub(in crate::sim) uniform: Option<(Real, Real)>,
    /// The cell grid of the neighbour search.
    pub(in crate::sim) grid: Grid,
    /// Everything a step changes (what a checkpoint holds).
    pub(in crate::sim) state: State,
    /// The rollback checkpoint: the state after a recent good step.
    pub(in crate::sim) checkpoint: Option<Box<State>>,
    /// What the last force pass's fused drift found, when it ran the next step's first half-kick
    /// and drift (inside [`World::run`] only; see `step.rs`).
    pub(in crate::sim) pending: Option<Travel>,
    /// Stage times (s), when timing is on.
    pub(in crate::sim) timers: StageTimes,
    /// The threads of the step and their ranges of grains.
    pub(in crate::sim) threads: Parallel,
    /// Per (wall, block of grains), this step's sums of the wall's contacts (see [`WallSum`]).
    pub(in crate::sim) wall_sums: Vec<WallSum>,
    /// The compilation of the passes, chosen once from the configuration and the processor.
    pub(in crate::sim) kernel: SimdKernel,
}

impl World {
    /// Settings.
    pub fn config(&self) -> &WorldConfig {
        &self.config
    }

    /// Materials.
    pub fn materials(&self) -> &[Material] {
        &self.materials
    }

    /// The grains.
    pub fn particles(&self) -> &Particles {
        &self.state.particles
    }

    /// The walls.
    pub fn walls(&self) -> &[Wall] {
        &self.state.walls
    }

    /// Grain–grain contact candidates with their history (and recorded forces).
    pub fn pairs(&self) -> &PairList {
        &self.state.pairs
    }

    /// Grain–wall contact candidates.
    pub fn wall_pairs(&self) -> &PairList {
        &self.state.wall_pairs
    }

    /// The rigid bodies (intruders), with the forces the grains exert on them.
    pub fn bodies(&self) -> &[Body] {
        &self.state.bodies
    }

    /// Grain–body contact candidates (body, grain) with their history (and recorded forces).
    pub fn body_pairs(&self) -> &PairList {
        &self.state.body_pairs
    }

    /// Mixed parameters of body `b` with grain material `m`.
    pub fn body_params(&self, b: usize, m: u32) -> &PairParams {
        &self.body_params[b * self.materials.len() + m as usize]
    }

    /// Simulated time (s).
    pub fn time(&self) -> Real {
        self.state.time
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.state.step
    }

    /// Counters of the last step.
    pub fn stats(&self) -> &StepStats {
        &self.state.stats
    }

    /// Accumulated stage times (s).
    pub fn timers(&self) -> &StageTimes {
        &self.timers
    }

    /// Mutable stage times, for callers that time analysis inside their step loop.
    pub fn timers_mut(&mut self) -> &mut StageTimes {
        &mut self.timers
    }

    /// The Verlet skin (m).
    pub fn skin(&self) -> Real {
        self.skin
    }

    /// The vector lanes of the passes: "avx512vl" or "avx2" (four f64 lanes in 32 or 16
    /// registers), or "baseline" (the target's own, e.g. SSE2, NEON or wasm simd128).
    pub fn pair_lanes(&self) -> &'static str {
        self.kernel.path().lanes.name()
    }

    /// Whether the pair pass loads by hardware gathers (see [`WorldConfig::hardware_gathers`]).
    pub fn hardware_gathers(&self) -> bool {
        self.kernel.path().gathers
    }

    /// The SIMD path the passes run (see [`super::simd`]).
    pub fn simd_path(&self) -> SimdPath {
        self.kernel.path()
    }

    /// Whether the tangential stage (history, torques, rotation) runs: some friction is non-zero.
    pub fn tangential_active(&self) -> bool {
        self.tangential
    }

    /// Whether the rolling stage runs: some rolling friction μ_r is non-zero.
    pub fn rolling_active(&self) -> bool {
        self.rolling
    }

    /// The radius (m) and 1/mass (1/kg) every grain shares, which the pair pass then takes as
    /// constants (see [`Skips::uniform_grains`]); `None` when they differ or the skip is off.
    /// Found at each neighbour rebuild, and dropped at once when a grain unlike them is added.
    pub fn uniform_grains(&self) -> Option<(Real, Real)> {
        self.uniform
    }

    /// Mixed parameters of a grain–grain pair of materials `a`, `b`.
    pub fn pair_params(&self, a: u32, b: u32) -> &PairParams {
        &self.pair_params[a as usize * self.materials.len() + b as usize]
    }

    /// Mixed parameters of wall `w` with grain material `m`.
    pub fn wall_params(&self, w: usize, m: u32) -> &PairParams {
        &self.wall_params[w * self.materials.len() + m as usize]
    }

    /// Heap bytes of the world's live state (grains, lists, grid; not the rollback checkpoint).
    pub fn heap_bytes(&self) -> usize {
        self.state.particles.heap_bytes()
            + self.state.pairs.heap_bytes()
            + self.state.wall_pairs.heap_bytes()
            + self.state.body_pairs.heap_bytes()
            + self.grid.heap_bytes()
            + self.state.skin.heap_bytes()
            + self.threads.heap_bytes()
            + self.wall_sums.capacity() * std::mem::size_of::<WallSum>()
    }

    /// A hash of positions, velocities and spins (bit patterns), for golden-hash tests.
    pub fn state_hash(&self) -> u64 {
        let p = &self.state.particles;
        crate::math::hash_reals(p.x.iter().chain(&p.v).chain(&p.omega).flat_map(|v| [v.x, v.y, v.z]))
    }
}
