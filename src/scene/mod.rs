//! Scenes: the set-ups shared by the command line, the app and the tests. Each scene has a
//! parameter struct whose keys (`--set key=value`, or a TOML scene file) are listed with their unit
//! and default; an unknown key or a bad value is an error that names the valid keys or range.

pub mod drag;
pub mod impact;
pub mod packing;
pub mod params;
pub mod silo;

pub use params::{KeySpec, SceneParams};
