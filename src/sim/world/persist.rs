//! A world's part of a state file ([`crate::persist`]): the settings a run changes live (dt,
//! gravity, force recording), the materials, and everything a step changes ([`State`]): grains,
//! walls, bodies, the three contact lists with their tangential histories, the neighbour
//! rebuild's reference, time and step. What is derived from these (the mixed pair tables, the
//! uniform-grain constants, the threads' ranges) is rebuilt on loading, as after a rollback.

use super::{State, World};
use crate::error::{Error, Result};
use crate::persist::{Reader, Writer};

impl World {
    /// Appends the world's state to a state file's payload. A world with the energy ledger on is
    /// refused (its audit is a test instrument, not kept in state files).
    pub fn save_state(&self, w: &mut Writer) -> Result<()> {
        if self.state.ledger.is_some() {
            return Err(Error::Scene("a world with the energy ledger on cannot be saved to a state file".into()));
        }
        w.put(&self.config.dt);
        w.put(&self.config.gravity);
        w.put(&self.config.record_forces);
        w.put(&self.materials);
        let s = &self.state;
        w.put(&s.particles);
        w.put(&s.walls);
        w.put(&s.pairs);
        w.put(&s.wall_pairs);
        w.put(&s.bodies);
        w.put(&s.body_pairs);
        w.put(&s.skin);
        w.put(&s.time);
        w.put(&s.step);
        w.put(&s.stats);
        Ok(())
    }

    /// Replaces this world's state by one read from a state file. `self` is a world of the same
    /// scene and parameters (its SIMD path and threads may differ: results do not depend on them).
    pub fn load_state(&mut self, r: &mut Reader) -> Result<()> {
        let dt = r.get("dt")?;
        let gravity = r.get("gravity")?;
        let record_forces = r.get("record_forces")?;
        let materials: Vec<crate::sim::Material> = r.get("materials")?;
        let state = State {
            particles: r.get("particles")?,
            walls: r.get("walls")?,
            pairs: r.get("pairs")?,
            wall_pairs: r.get("wall_pairs")?,
            bodies: r.get("bodies")?,
            body_pairs: r.get("body_pairs")?,
            skin: r.get("skin")?,
            time: r.get("time")?,
            step: r.get("step")?,
            stats: r.get("stats")?,
            ledger: None,
        };
        check_consistent(&state, materials.len()).map_err(|what| Error::Scene(format!("state file damaged: {what}")))?;
        for (k, m) in materials.iter().enumerate() {
            m.validate(&format!("material[{k}]."))?;
        }
        self.config.dt = dt;
        self.config.gravity = gravity;
        self.config.record_forces = record_forces;
        self.materials = materials;
        self.state = state;
        self.pending = None;
        self.mix_pair_tables();
        self.find_uniform();
        self.threads.rebuild(self.state.particles.len(), &self.state.pairs, &self.state.wall_pairs);
        self.checkpoint = None;
        self.take_checkpoint();
        Ok(())
    }
}

/// Whether the arrays of `s` agree in length and its lists' indices are in range.
fn check_consistent(s: &State, materials: usize) -> std::result::Result<(), String> {
    let p = &s.particles;
    let n = p.len();
    let lens =
        [p.v.len(), p.omega.len(), p.force.len(), p.torque.len(), p.radius.len(), p.inv_mass.len(), p.inv_inertia.len(), p.material.len()];
    if lens.iter().any(|&l| l != n) || s.skin.x.len() != n {
        return Err(format!("the grains' arrays differ in length from their {n} positions"));
    }
    if p.material.iter().any(|&m| m as usize >= materials) {
        return Err(format!("a grain's material is not one of the {materials} materials"));
    }
    for (name, list, firsts) in
        [("pairs", &s.pairs, n), ("wall_pairs", &s.wall_pairs, s.walls.len()), ("body_pairs", &s.body_pairs, s.bodies.len())]
    {
        let l = list.len();
        if list.second.len() != l
            || list.hist.len() != l
            || !(list.force.is_empty() || list.force.len() == l)
            || list.normal.len() != list.force.len()
        {
            return Err(format!("the arrays of `{name}` differ in length"));
        }
        if list.first.iter().any(|&a| a as usize >= firsts) || list.second.iter().any(|&b| b as usize >= n) {
            return Err(format!("`{name}` refers to a grain, wall or body that is not there"));
        }
    }
    if s.skin.walls.len() != s.walls.len() || s.skin.bodies.len() != s.bodies.len() {
        return Err("the neighbour reference differs from the walls or bodies in number".into());
    }
    Ok(())
}
