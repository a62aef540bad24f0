//! The rolling stage of a step: after the force passes, each touching contact with μ_r > 0 adds
//! its rolling torque to its grains (and its reaction to a body), advancing its rolling history
//! ([`crate::sim::contact::rolling`], [`crate::sim::pass::rolling_pass`]).

use super::World;
use crate::math::{Real, Vec3};
use crate::sim::contact::rolling::rolling_law;
use crate::sim::pass::rolling_pass::{body_rolling, pair_rolling, wall_rolling};
use crate::sim::pass::{GrainField, PassGrains};

impl World {
    /// Adds every contact's rolling torque of this step to the grains' torques, advancing the
    /// rolling histories by `dt` (s); a contact that does not touch, or whose pair type has no
    /// rolling friction, has its history dropped.
    pub(in crate::sim) fn rolling_pass(&mut self, dt: Real) {
        let model = self.config.model;
        let n_materials = self.materials.len();
        let s = &mut self.state;
        let p = &mut s.particles;
        let kin = PassGrains {
            x: GrainField::read(&p.x),
            v: GrainField::read(&p.v),
            omega: GrainField::read(&p.omega),
            radius: &p.radius,
            inv_mass: &p.inv_mass,
            material: &p.material,
        };
        let torque = &mut p.torque;
        let pairs = &mut s.pairs;
        for k in 0..pairs.first.len() {
            let (i, j) = (pairs.first[k] as usize, pairs.second[k] as usize);
            let pp = &self.pair_params[kin.material[i] as usize * n_materials + kin.material[j] as usize];
            let c = if pp.rolling > 0.0 { pair_rolling(&kin, &model, pp, i, j) } else { None };
            let Some(c) = c else {
                pairs.roll[k] = Vec3::ZERO;
                continue;
            };
            let r = rolling_law(&model, pp.rolling, &c, dt, &mut pairs.roll[k]);
            torque[i] += r.torque;
            torque[j] -= r.torque;
        }
        let wp = &mut s.wall_pairs;
        for k in 0..wp.first.len() {
            let (w, i) = (wp.first[k] as usize, wp.second[k] as usize);
            let pp = &self.wall_params[w * n_materials + kin.material[i] as usize];
            let c = if pp.rolling > 0.0 { wall_rolling(&kin, &model, pp, &s.walls[w], i) } else { None };
            let Some(c) = c else {
                wp.roll[k] = Vec3::ZERO;
                continue;
            };
            torque[i] += rolling_law(&model, pp.rolling, &c, dt, &mut wp.roll[k]).torque;
        }
        let bp = &mut s.body_pairs;
        for k in 0..bp.first.len() {
            let (b, i) = (bp.first[k] as usize, bp.second[k] as usize);
            let pp = &self.body_params[b * n_materials + kin.material[i] as usize];
            let c = if pp.rolling > 0.0 { body_rolling(&kin, &model, pp, &s.bodies[b], i) } else { None };
            let Some(c) = c else {
                bp.roll[k] = Vec3::ZERO;
                continue;
            };
            let t = rolling_law(&model, pp.rolling, &c, dt, &mut bp.roll[k]).torque;
            torque[i] += t;
            s.bodies[b].torque -= t;
        }
    }
}
