//! The DEM core: no UI, no files, no threads required; builds for `wasm32-unknown-unknown`.

pub mod contact;
pub mod material;
pub mod neighbor;
pub mod particles;
pub mod timers;
pub mod walls;
pub mod world;

pub use contact::{ContactForce, contact_force};
pub use material::{ContactModel, Damping, HistoryRotation, Material, PairParams, TangentialHistory, TangentialStiffness};
pub use particles::Particles;
pub use timers::StageTimes;
pub use walls::{Wall, open_box};
pub use world::{CriticalStep, EnergyBalance, EnergyLedger, Guard, Skips, StepStats, World, WorldBuilder, WorldConfig};

#[doc(hidden)]
pub use material::damping_beta as damping_beta_for_tests;
