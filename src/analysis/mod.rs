//! Read-only views of a world: the stress tensor from contacts, its principal stresses, slab
//! profiles against depth, wall stresses, and Janssen's theory and fit.

pub mod drag;
pub mod janssen;
pub mod profile;
pub mod stress;
