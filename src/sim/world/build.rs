//! Building a world: the builder, and `World::new`, which checks every parameter, the time step,
//! the container and the initial overlaps before the first forces.

use super::config::check_grain_count;
use super::{State, StepStats, World, WorldConfig};
use crate::error::{Error, Result, check, check_positive};
use crate::math::{Real, Vec3};
use crate::sim::body::Body;
use crate::sim::material::Material;
use crate::sim::neighbour::{Grid, PairList, SkinReference};
use crate::sim::parallel::Parallel;
use crate::sim::particles::Particles;
use crate::sim::simd::SimdKernel;
use crate::sim::timers::StageTimes;
use crate::sim::walls::Wall;

/// Builds a world; every parameter is checked in [`WorldBuilder::build`].
#[derive(Clone, Debug, Default)]
pub struct WorldBuilder {
    /// Settings.
    pub config: WorldConfig,
    /// Material table; grains refer to it by index.
    pub materials: Vec<Material>,
    /// The grains.
    pub particles: Particles,
    /// The walls.
    pub walls: Vec<Wall>,
    /// The rigid bodies (intruders).
    pub bodies: Vec<Body>,
}

impl WorldBuilder {
    /// An empty builder with the given settings.
    pub fn new(config: WorldConfig) -> WorldBuilder {
        WorldBuilder { config, ..Default::default() }
    }

    /// Adds a material and returns its index.
    pub fn material(&mut self, m: Material) -> u32 {
        self.materials.push(m);
        (self.materials.len() - 1) as u32
    }

    /// Adds a grain of radius `radius` (m) of material `material` at rest.
    pub fn grain(&mut self, x: Vec3, radius: Real, material: u32) -> usize {
        self.grain_moving(x, Vec3::ZERO, Vec3::ZERO, radius, material)
    }

    /// Adds a grain with velocity `v` (m/s) and angular velocity `omega` (rad/s).
    pub fn grain_moving(&mut self, x: Vec3, v: Vec3, omega: Vec3, radius: Real, material: u32) -> usize {
        let density = self.materials.get(material as usize).map_or(f64::NAN, |m| m.density);
        self.particles.push(x, v, omega, radius, density, material);
        self.particles.len() - 1
    }

    /// Adds a wall and returns its index.
    pub fn wall(&mut self, w: Wall) -> usize {
        self.walls.push(w);
        self.walls.len() - 1
    }

    /// Checks every parameter and builds the world (with the forces of the initial state).
    pub fn build(self) -> Result<World> {
        let mut world = World::new(self.config, self.materials, self.particles, self.walls)?;
        for b in self.bodies {
            world.add_body(b)?;
        }
        Ok(world)
    }
}

impl World {
    /// Builds a world, checking every parameter, the time step, the container and initial overlaps.
    pub fn new(config: WorldConfig, materials: Vec<Material>, mut particles: Particles, walls: Vec<Wall>) -> Result<World> {
        check_positive("dt", config.dt, "s")?;
        particles.shrink_to_fit();
        check("gravity", config.gravity.length(), config.gravity.is_finite(), "finite (m/s²)")?;
        check_positive("expected_max_speed", config.expected_max_speed, "m/s")?;
        check(
            "guard.max_overlap_ratio",
            config.guard.max_overlap_ratio,
            config.guard.max_overlap_ratio > 0.0 && config.guard.max_overlap_ratio < 1.0,
            "0 < ratio < 1",
        )?;
        check(
            "guard.max_dt_fraction",
            config.guard.max_dt_fraction,
            config.guard.max_dt_fraction > 0.0 && config.guard.max_dt_fraction <= 1.0,
            "0 < fraction ≤ 1",
        )?;
        check(
            "guard.max_initial_overlap",
            config.guard.max_initial_overlap,
            config.guard.max_initial_overlap >= 0.0 && config.guard.max_initial_overlap < 1.0,
            "0 ≤ ratio < 1",
        )?;
        check_grain_count(particles.len())?;
        if materials.is_empty() && !particles.is_empty() {
            return Err(Error::InvalidParameter { name: "materials".into(), value: "none".into(), valid: "at least one material".into() });
        }
        for (k, m) in materials.iter().enumerate() {
            m.validate("").map_err(|e| name_material_in_error(e, materials.len(), k))?;
        }
        for (w, wall) in walls.iter().enumerate() {
            wall.validate(w, materials.len())?;
        }
        for i in 0..particles.len() {
            check_positive(&format!("grain[{i}].radius"), particles.radius[i], "m")?;
            check(
                &format!("grain[{i}].material"),
                particles.material[i] as f64,
                (particles.material[i] as usize) < materials.len(),
                &format!("0 ≤ index < {}", materials.len()),
            )?;
            let ok = particles.x[i].is_finite() && particles.v[i].is_finite() && particles.omega[i].is_finite();
            if !ok {
                return Err(Error::InvalidParameter {
                    name: format!("grain[{i}].state"),
                    value: format!("x = {}, v = {}, ω = {}", particles.x[i], particles.v[i], particles.omega[i]),
                    valid: "finite position and velocities".into(),
                });
            }
        }
        let mean_d = if particles.is_empty() { 0.0 } else { 2.0 * particles.radius.iter().sum::<Real>() / particles.len() as Real };
        let skin = config.skin.unwrap_or(0.1 * mean_d);
        if config.skin.is_some() || !particles.is_empty() {
            check_positive("skin", skin, "m")?;
        }
        let n_walls = walls.len();
        let mut particles = particles;
        for v in [&mut particles.x, &mut particles.v, &mut particles.omega] {
            v.shrink_to_fit();
        }
        for v in [&mut particles.force, &mut particles.torque] {
            v.shrink_to_fit();
        }
        for v in [&mut particles.radius, &mut particles.inv_mass, &mut particles.inv_inertia] {
            v.shrink_to_fit();
        }
        particles.material.shrink_to_fit();
        let mut world = World {
            tangential: false,
            rolling: false,
            uniform: None,
            pair_params: Vec::new(),
            wall_params: Vec::new(),
            body_params: Vec::new(),
            wall_sums: Vec::new(),
            grid: Grid::default(),
            skin: if skin > 0.0 { skin } else { 1e-3 },
            state: State {
                skin: SkinReference::new(&particles.x, &walls),
                particles,
                walls,
                pairs: PairList::default(),
                wall_pairs: PairList::default(),
                bodies: Vec::new(),
                body_pairs: PairList::default(),
                time: 0.0,
                step: 0,
                stats: StepStats::default(),
                ledger: None,
            },
            checkpoint: None,
            pending: None,
            kernel: SimdKernel::resolve(config.simd, config.hardware_gathers)?,
            timers: StageTimes::default(),
            threads: Parallel::new(config.threads).map_err(|valid| Error::InvalidParameter {
                name: "threads".into(),
                value: config.threads.to_string(),
                valid,
            })?,
            materials,
            config,
        };
        debug_assert_eq!(world.state.skin.walls.len(), n_walls);
        world.mix_pair_tables();
        world.check_time_step(world.config.dt, None)?;
        world.check_container()?;
        world.rebuild();
        world.check_initial_overlaps()?;
        world.compute_forces()?;
        world.take_checkpoint();
        Ok(world)
    }

    pub(in crate::sim) fn check_container(&self) -> Result<()> {
        let p = &self.state.particles;
        for (w, wall) in self.state.walls.iter().enumerate() {
            for i in 0..p.len() {
                let d = wall.distance(p.x[i]);
                if d < 0.0 {
                    return Err(Error::OutsideContainer { grain: i, wall: w, distance: d });
                }
            }
        }
        Ok(())
    }

    pub(in crate::sim) fn check_initial_overlaps(&self) -> Result<()> {
        let p = &self.state.particles;
        let limit = self.config.guard.max_initial_overlap;
        for k in 0..self.state.pairs.len() {
            let (i, j) = (self.state.pairs.first[k] as usize, self.state.pairs.second[k] as usize);
            let delta = p.radius[i] + p.radius[j] - (p.x[i] - p.x[j]).length();
            let ratio = delta / p.radius[i].min(p.radius[j]);
            if ratio > limit {
                return Err(Error::InitialOverlap { what: format!("grains {i} and {j}"), ratio, limit });
            }
        }
        for k in 0..self.state.wall_pairs.len() {
            let (w, i) = (self.state.wall_pairs.first[k] as usize, self.state.wall_pairs.second[k] as usize);
            let ratio = (p.radius[i] - self.state.walls[w].distance(p.x[i])) / p.radius[i];
            if ratio > limit {
                return Err(Error::InitialOverlap { what: format!("grain {i} and wall {w}"), ratio, limit });
            }
        }
        Ok(())
    }
}

/// Names a material in an error when the world has several.
pub(crate) fn name_material_in_error(e: Error, n: usize, k: usize) -> Error {
    match e {
        Error::InvalidParameter { name, value, valid } if n > 1 => {
            Error::InvalidParameter { name: format!("material[{k}].{name}"), value, valid }
        }
        e => e,
    }
}
