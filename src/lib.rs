//! # grainlab
//!
//! A discrete-element (DEM) simulator of frictional spheres, for seeing and measuring friction in
//! granular matter.
//!
//! ## The model
//! Units are SI throughout; y is vertical and gravity acts along −y; x is a container's length L
//! and z its width W. Physics is `f64`.
//!
//! Each grain i has position x_i, velocity v_i, angular velocity ω_i, radius R_i, mass
//! m_i = ρ (4/3)π R_i³ and moment of inertia I_i = (2/5) m_i R_i². A contact between i and j
//! (a grain or a wall) with unit normal n from j to i and overlap δ > 0 exerts on i
//!
//! - f_n = (k_n δ^{3/2} − γ_n u_n) n, with k_n = (4/3) E* √R* (Hertz);
//! - f_t = −k_t δ_t − γ_t u_t t, with δ_t remembered over the contact's life and turned onto the
//!   current tangent plane each step, capped by |f_t| ≤ μ f_n (Coulomb) with the spring reset, and
//!   optionally by |f_t| ≤ τ_y π a² (Coulomb–Orowan);
//!
//! where u = v_i − v_j + ω_i × r_i − ω_j × r_j is the relative velocity of the contact point,
//! u_n = u·n, and r_i, r_j run from the centres to the contact point. Torques r × f spin the
//! grains; m dv/dt = Σf − m g ŷ and I dω/dt = Σ r × f are integrated by velocity Verlet.
//! See [`sim::contact`] for the law in full with its references, and [`sim::world`] for the step.
//!
//! ## Modules
//! - [`sim`]: the core (grains, walls, bodies, contact law, neighbour lists, integrator, threads,
//!   SIMD paths, guards, the energy ledger).
//! - [`analysis`]: the stress tensor, the profile against depth, the stress field, Janssen's
//!   theory and fit, the drag's measurement and the F* law's fit, the tables (CSV).
//! - [`scene`]: the scenes (silo, impact, drag) behind one [`scene::Scene`] trait and their
//!   [`scene::registry`], shared by the command line, the app and the tests; their parameters'
//!   key tables and outputs.
//! - [`persist`]: the state files (a run saved and continued with the same bits).
//! - [`lammps`]: the bridge to LAMMPS (the exported deck, its dumps and force file read back).
//! - [`validate`]: the analytic validation cases (Chung & Ooi 2011 and others).
//! - [`math`], [`error`], [`rng`]: scalar types, errors, a seeded generator.
//! - `cli` (feature `cli`): the command line; `app` (feature `app`): the interactive app.

pub mod analysis;
pub mod error;
pub mod lammps;
pub mod math;
pub mod persist;
pub mod rng;
pub mod scene;
pub mod sim;
pub mod validate;

#[cfg(feature = "app")]
pub mod app;
#[cfg(feature = "cli")]
pub mod cli;

pub use error::{Error, Result};
pub use math::{Real, Vec3, Vec3A};
