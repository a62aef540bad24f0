//! The energy ledger: the work of gravity and moving walls against the energy stored and what each
//! dissipative part of the contact law took out, booked against the integrator's velocities.

use super::World;
use crate::math::{Real, Vec3};
use crate::sim::contact::rolling::{RollingContact, rolling_law};
use crate::sim::contact::{ContactTrace, Observer, contact_arms, hertz_energy};
use crate::sim::material::{ContactModel, TangentialHistory};
use crate::sim::particles::Particles;
use crate::sim::pass::body_pass::eval_body;
use crate::sim::pass::pair_law::{eval_pair_observed, pair_contact_velocity};
use crate::sim::pass::rolling_pass::{body_rolling, pair_rolling, wall_rolling};
use crate::sim::pass::wall_pass::eval_wall;
use crate::sim::pass::{PREFETCH_MIN_GRAINS, PassConstants, PassGrains};

/// The energy ledger of a world (J), kept from the moment it is switched on
/// ([`World::set_energy_ledger`]): what came in (the mechanical energy then, and that of grains
/// added since), the work of moving walls, and what each dissipative part of the contact law took
/// out. [`World::energy_balance`] closes the books. Each term is integrated over the step with the
/// velocities the contact law saw (v at the half step).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EnergyLedger {
    /// Kinetic energy (translation + rotation) at switch-on plus that of grains added since (J).
    pub kinetic_in: Real,
    /// Gravitational potential energy at switch-on plus that of grains added since (J).
    pub potential_in: Real,
    /// Elastic energy (normal, tangential and rolling springs) at switch-on (J).
    pub elastic_in: Real,
    /// Work done on the grains by moving walls, Σ f·v_wall Δt (J).
    pub wall_work: Real,
    /// Dissipated by the normal dashpot, Σ (f_el − f_n) u_n Δt = Σ γ_n u_n² Δt (J).
    pub normal_damping: Real,
    /// Dissipated in sticking tangential contacts: the work −f_t·u_t Δt the grains put in, less
    /// the change of spring energy ½ k_t |δ_t|² (J): the dashpot's γ_t |u_t|² Δt, plus the
    /// explicit spring update's ½ k_t |u_t Δt|² (positive, O(Δt²)).
    pub tangential_damping: Real,
    /// Dissipated in sliding contacts (Coulomb or Orowan cap active), booked the same way: the
    /// friction work μ f_n |u_slip| Δt with the dashpot's share (J).
    pub slip: Real,
    /// Spring energy removed when the histories (tangential and rolling) are turned onto the new
    /// tangent plane, Σ ½ k (|δ_old|² − |δ_projected|²) (J; zero with `history = rescale`).
    pub rotation: Real,
    /// Energy stored in the tangential springs now, Σ ½ k_t |δ_t|² (J).
    pub tangential_elastic: Real,
    /// Energy the tangential springs gained without work (J): with Mindlin's k_t = 8 G* a the
    /// spring energy ½ k_t |δ_t|² changes as the overlap (so k_t) changes at fixed δ_t, and is lost
    /// when a contact opens with δ_t ≠ 0. k_t(δ_n) is not a potential, so this is the model's own
    /// source term (zero with a constant k_t); it closes the books and is reported apart.
    pub stiffness_work: Real,
    /// Work done on the grains by moving bodies (intruders), Σ f·v_body Δt (J).
    pub body_work: Real,
    /// Dissipated in rolling contacts below the cap (J): the work −f_r·v_r Δt the grains put into
    /// the rolling stage, less the change of its spring energy ½ k_r |ψ|² (the rolling dashpot,
    /// plus the explicit update's O(Δt²)); booked as `tangential_damping` is.
    pub rolling_damping: Real,
    /// Dissipated in rolling contacts at the cap μ_r f_n (J; all of CDT's work).
    pub rolling_slip: Real,
    /// Energy stored in the rolling springs now, Σ ½ k_r |ψ|² (J). Their turn onto the new tangent
    /// plane is booked in `rotation`, their stiffness's change with the overlap in `stiffness_work`.
    pub rolling_elastic: Real,
    pub(crate) pair_hist: Vec<Vec3>,
    pub(crate) wall_hist: Vec<Vec3>,
    pub(crate) body_hist: Vec<Vec3>,
    pub(crate) pair_roll: Vec<Vec3>,
    pub(crate) wall_roll: Vec<Vec3>,
    pub(crate) body_roll: Vec<Vec3>,
    pub(crate) pending: Vec<PendingWork>,
}

/// The books closed: work in against energy now plus dissipated (J). With a constant k_t the
/// residual is time-discretisation error only; with Mindlin's k_t(δ_n) the springs also do work as
/// their stiffness changes, which is not a dissipation and lands in the residual.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EnergyBalance {
    /// Work done by gravity since switch-on, potential_in − potential now (J).
    pub gravity_work: Real,
    /// Work done by moving walls (J).
    pub wall_work: Real,
    /// Work done by moving bodies (J).
    pub body_work: Real,
    /// Energy the tangential springs gained without work, [`EnergyLedger::stiffness_work`] (J).
    pub stiffness_work: Real,
    /// Kinetic energy now minus kinetic_in (J).
    pub kinetic_change: Real,
    /// Elastic energy now minus elastic_in (J).
    pub elastic_change: Real,
    /// All dissipation: normal + tangential dashpots + slip + history rotation + rolling (J).
    pub dissipated: Real,
    /// gravity_work + wall_work + body_work + stiffness_work − kinetic_change − elastic_change −
    /// dissipated (J).
    pub residual: Real,
}

impl EnergyBalance {
    /// |residual| / (|gravity work| + |wall work|).
    pub fn relative_residual(&self) -> Real {
        self.residual.abs() / (self.gravity_work.abs() + self.wall_work.abs() + self.body_work.abs()).max(Real::MIN_POSITIVE)
    }
}

/// A contact force of step n+1, booked against the velocities over the two half-kicks that apply
/// it (v_{n+1/2} → v_{n+1}, then v_{n+1} → v_{n+3/2}). The work of an impulse J on a velocity that
/// goes from v to v' is J·(v + v')/2, so these books follow the integrator exactly.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct PendingWork {
    /// Grain i, and grain j (`wall` false) or the wall's index.
    pub(crate) i: u32,
    pub(crate) j: u32,
    pub(crate) wall: bool,
    /// Whether the wall is a body (its work is the body's).
    pub(crate) body: bool,
    pub(crate) sliding: bool,
    /// Contact geometry at x_{n+1}: normal, arms d_i and d_j (for a wall d_j = 0), wall velocity.
    pub(crate) n: Vec3,
    pub(crate) di: Real,
    pub(crate) dj: Real,
    pub(crate) v_wall: Vec3,
    /// Dashpot part of the normal force, f_n − f_el (N, along n).
    pub(crate) f_d: Real,
    /// Tangential force on i (N).
    pub(crate) f_t: Vec3,
    /// Total force on i (N).
    pub(crate) force: Vec3,
    /// Relative contact velocity at the start of the next half-kick (m/s).
    pub(crate) u: Vec3,
    /// The rolling "force" f_r (N; zero without rolling friction), the contact's R* (m), whether
    /// it is at the cap, and the rolling velocity at the start of the next half-kick (m/s).
    pub(crate) f_r: Vec3,
    pub(crate) r_star: Real,
    pub(crate) rolling_full: bool,
    pub(crate) v_r: Vec3,
}

impl PendingWork {
    /// Relative velocity of i's surface against j's at the contact, with the stored geometry.
    pub(in crate::sim) fn velocity(&self, p: &Particles) -> Vec3 {
        let i = self.i as usize;
        if self.wall {
            p.v[i] - self.v_wall - self.di * p.omega[i].cross(self.n)
        } else {
            let j = self.j as usize;
            pair_contact_velocity(p.v[i], p.omega[i], self.di, p.v[j], p.omega[j], self.dj, self.n)
        }
    }

    /// The rolling velocity v_r = R* (ω_i − ω_j) × n with the stored geometry (a wall or body
    /// does not spin).
    pub(in crate::sim) fn rolling_velocity(&self, p: &Particles) -> Vec3 {
        let wi = p.omega[self.i as usize];
        let wj = if self.wall { Vec3::ZERO } else { p.omega[self.j as usize] };
        self.r_star * (wi - wj).cross(self.n)
    }

    /// The contact and rolling velocities now.
    pub(in crate::sim) fn velocities(&self, p: &Particles) -> (Vec3, Vec3) {
        (self.velocity(p), self.rolling_velocity(p))
    }

    /// Books the half-kick that took the contact velocity from `self.u` to `u` and the rolling
    /// velocity from `self.v_r` to `v_r`. The rolling torques R* n × f_r on i and its negative on
    /// j do work f_r·v_r on the grains.
    pub(in crate::sim) fn book(&mut self, l: &mut EnergyLedger, (u, v_r): (Vec3, Vec3), half_dt: Real) {
        let into_rolling = -self.f_r.dot(0.5 * (self.v_r + v_r)) * half_dt;
        if self.rolling_full {
            l.rolling_slip += into_rolling;
        } else {
            l.rolling_damping += into_rolling;
        }
        self.v_r = v_r;
        let avg = 0.5 * (self.u + u);
        let u_n = avg.dot(self.n);
        l.normal_damping -= self.f_d * u_n * half_dt;
        let into_tangential = -self.f_t.dot(avg - u_n * self.n) * half_dt;
        if self.sliding {
            l.slip += into_tangential;
        } else {
            l.tangential_damping += into_tangential;
        }
        let work = self.force.dot(self.v_wall) * half_dt;
        if self.body {
            l.body_work += work;
        } else {
            l.wall_work += work;
        }
        self.u = u;
    }
}

/// Collects one step's contact traces: books the springs now, keeps the forces for
/// [`World::audit_finish`].
pub(crate) struct Audit<'a> {
    pub(crate) ledger: &'a mut EnergyLedger,
    pub(crate) incremental: bool,
    pub(crate) last: Option<(Real, Vec3, bool)>,
    /// Σ (e(end) − e(old)) of this step, every spring energy at this step's k_t.
    pub(crate) spring_change: Real,
}

impl Observer for Audit<'_> {
    const ACTIVE: bool = true;
    fn observe(&mut self, t: &ContactTrace, tangential: bool) {
        self.last = Some((t.f_n - t.f_el, t.f_t, t.sliding));
        if !tangential {
            return;
        }
        let l = &mut *self.ledger;
        // Spring energy of a history h: ½ k_t |δ|² (displacement) or |f|²/(2 k_t) (force).
        let e = |h: Vec3| {
            if self.incremental { 0.5 * h.length_squared() / t.k_t.max(Real::MIN_POSITIVE) } else { 0.5 * t.k_t * h.length_squared() }
        };
        // What the grains put into the tangential contact (−f_t·u Δt, booked by audit_finish),
        // less what its spring kept (after the turn onto the new plane, booked apart), is
        // dissipated: by the dashpot while the contact sticks, by Coulomb slip while it slides.
        let kept = e(t.end) - e(t.rotated);
        if t.sliding {
            l.slip -= kept;
        } else {
            l.tangential_damping -= kept;
        }
        l.rotation += e(t.old) - e(t.rotated);
        l.tangential_elastic += e(t.end);
        self.spring_change += e(t.end) - e(t.old);
    }
}

impl Audit<'_> {
    /// The rolling stage of a contact that touches (`c`), on a copy of its history: books the
    /// rolling spring's energy as [`Observer::observe`] books the tangential one, and keeps f_r for
    /// the work of the half-kicks in `w`.
    fn roll(&mut self, model: &ContactModel, mu_r: Real, c: Option<RollingContact<Real>>, dt: Real, hist: &mut Vec3, w: &mut PendingWork) {
        let Some(c) = c else {
            *hist = Vec3::ZERO;
            return;
        };
        let r = rolling_law(model, mu_r, &c, dt, hist);
        let e = |h: Vec3| 0.5 * r.k_r * h.length_squared();
        let l = &mut *self.ledger;
        let kept = e(r.end) - e(r.rotated);
        if r.full {
            l.rolling_slip -= kept;
        } else {
            l.rolling_damping -= kept;
        }
        l.rotation += e(r.old) - e(r.rotated);
        l.rolling_elastic += e(r.end);
        self.spring_change += e(r.end) - e(r.old);
        (w.f_r, w.r_star, w.rolling_full) = (r.force, c.r_star, r.full);
    }
}

impl World {
    /// Switches the energy ledger on (from the current state) or off. Off by default: it re-runs
    /// the contact law once more per contact and step.
    pub fn set_energy_ledger(&mut self, on: bool) {
        self.state.ledger = None;
        if !on {
            return;
        }
        let mut l = EnergyLedger::default();
        l.pair_hist.clone_from(&self.state.pairs.hist);
        l.wall_hist.clone_from(&self.state.wall_pairs.hist);
        l.body_hist.clone_from(&self.state.body_pairs.hist);
        l.pair_roll.clone_from(&self.state.pairs.roll);
        l.wall_roll.clone_from(&self.state.wall_pairs.roll);
        l.body_roll.clone_from(&self.state.body_pairs.roll);
        self.state.ledger = Some(Box::new(l));
        // The tangential and rolling spring energy now: the law evaluated with Δt = 0 on copies of
        // the histories.
        self.audit(0.0);
        let (tangential, rolling) = self.state.ledger.as_ref().map_or((0.0, 0.0), |l| (l.tangential_elastic, l.rolling_elastic));
        let (kinetic_in, potential_in, hertz) = (self.state.particles.kinetic_energy(), self.potential_energy(), self.elastic_energy());
        self.state.ledger = Some(Box::new(EnergyLedger {
            kinetic_in,
            potential_in,
            elastic_in: hertz + tangential + rolling,
            tangential_elastic: tangential,
            rolling_elastic: rolling,
            ..Default::default()
        }));
    }

    /// The energy ledger, when on.
    pub fn energy_ledger(&self) -> Option<&EnergyLedger> {
        self.state.ledger.as_deref()
    }

    /// Closes the books of the ledger (None when it is off).
    pub fn energy_balance(&self) -> Option<EnergyBalance> {
        let l = self.state.ledger.as_deref()?;
        let gravity_work = l.potential_in - self.potential_energy();
        let kinetic_change = self.state.particles.kinetic_energy() - l.kinetic_in;
        let elastic_change = self.elastic_energy() + l.tangential_elastic + l.rolling_elastic - l.elastic_in;
        let dissipated = l.normal_damping + l.tangential_damping + l.slip + l.rotation + l.rolling_damping + l.rolling_slip;
        Some(EnergyBalance {
            gravity_work,
            wall_work: l.wall_work,
            body_work: l.body_work,
            stiffness_work: l.stiffness_work,
            kinetic_change,
            elastic_change,
            dissipated,
            residual: gravity_work + l.wall_work + l.body_work + l.stiffness_work - kinetic_change - elastic_change - dissipated,
        })
    }

    /// Re-evaluates this step's contacts from the histories saved before the force pass and books
    /// their dissipation, the walls' work and the tangential spring energy.
    pub(in crate::sim) fn audit(&mut self, dt: Real) {
        let Some(mut ledger) = self.state.ledger.take() else { return };
        let model = self.config.model;
        let n_materials = self.materials.len();
        let tangential = self.tangential;
        let p = &self.state.particles;
        let kin = PassGrains::read(p);
        let law = PassConstants {
            params: &self.pair_params,
            n_materials,
            model: &model,
            dt,
            tangential,
            skip_frictionless: self.config.skips.frictionless_tangential,
            uniform: self.uniform,
            prefetch: p.len() >= PREFETCH_MIN_GRAINS,
            kernel: self.kernel,
        };
        // The forces of the previous step got their second half-kick in this step's kick-drift.
        let mut pending = std::mem::take(&mut ledger.pending);
        for w in &mut pending {
            let uv = w.velocities(p);
            w.book(&mut ledger, uv, 0.5 * dt);
        }
        pending.clear();
        let springs_before = ledger.tangential_elastic + ledger.rolling_elastic;
        ledger.tangential_elastic = 0.0;
        ledger.rolling_elastic = 0.0;
        let mut pair_hist = std::mem::take(&mut ledger.pair_hist);
        let mut wall_hist = std::mem::take(&mut ledger.wall_hist);
        let mut body_hist = std::mem::take(&mut ledger.body_hist);
        let mut pair_roll = std::mem::take(&mut ledger.pair_roll);
        let mut wall_roll = std::mem::take(&mut ledger.wall_roll);
        let mut body_roll = std::mem::take(&mut ledger.body_roll);
        let rolls = self.rolling;
        let incremental = model.tangential_history == TangentialHistory::Force;
        {
            let mut audit = Audit { ledger: &mut ledger, incremental, last: None, spring_change: 0.0 };
            let pairs = &self.state.pairs;
            for k in 0..pairs.first.len() {
                let (i, j) = (pairs.first[k], pairs.second[k]);
                let gi = kin.grain(i as usize);
                if let Some(o) = eval_pair_observed(&kin, &law, &gi, j as usize, &mut pair_hist[k], &mut audit) {
                    let (f_d, f_t, sliding) = audit.last.take().unwrap_or_default();
                    let (xi, xj) = (p.x[i as usize], p.x[j as usize]);
                    let (ri, rj) = (p.radius[i as usize], p.radius[j as usize]);
                    let dist = (xi - xj).length();
                    let (di, dj) = contact_arms(dist, 1.0 / dist, ri, rj);
                    let mut w = PendingWork {
                        i,
                        j,
                        wall: false,
                        sliding,
                        n: (xi - xj) / dist,
                        di,
                        dj,
                        f_d,
                        f_t,
                        force: o.force,
                        ..Default::default()
                    };
                    let pp = self.pair_params(p.material[i as usize], p.material[j as usize]);
                    if rolls && pp.rolling > 0.0 {
                        let c = pair_rolling(&kin, &model, pp, i as usize, j as usize);
                        audit.roll(&model, pp.rolling, c, dt, &mut pair_roll[k], &mut w);
                    } else if rolls {
                        pair_roll[k] = Vec3::ZERO;
                    }
                    (w.u, w.v_r) = w.velocities(p);
                    pending.push(w);
                } else if rolls {
                    pair_roll[k] = Vec3::ZERO;
                }
            }
            let wp = &self.state.wall_pairs;
            for k in 0..wp.first.len() {
                let (w, i) = (wp.first[k] as usize, wp.second[k] as usize);
                let wall = &self.state.walls[w];
                let pp = &self.wall_params[w * n_materials + p.material[i] as usize];
                if let Some((c, dist, _)) = eval_wall(wall, i, &kin, pp, &law, &mut wall_hist[k], &mut audit) {
                    let (f_d, f_t, sliding) = audit.last.take().unwrap_or_default();
                    let mut w = PendingWork {
                        i: i as u32,
                        j: w as u32,
                        wall: true,
                        sliding,
                        n: wall.normal,
                        di: dist,
                        v_wall: wall.velocity,
                        f_d,
                        f_t,
                        force: c.force,
                        ..Default::default()
                    };
                    if rolls && pp.rolling > 0.0 {
                        audit.roll(&model, pp.rolling, wall_rolling(&kin, &model, pp, wall, i), dt, &mut wall_roll[k], &mut w);
                    } else if rolls {
                        wall_roll[k] = Vec3::ZERO;
                    }
                    (w.u, w.v_r) = w.velocities(p);
                    pending.push(w);
                } else if rolls {
                    wall_roll[k] = Vec3::ZERO;
                }
            }
            let bp = &self.state.body_pairs;
            for k in 0..bp.first.len() {
                let (b, i) = (bp.first[k] as usize, bp.second[k] as usize);
                let body = &self.state.bodies[b];
                let pp = &self.body_params[b * n_materials + p.material[i] as usize];
                if let Some((c, at)) = eval_body(body, i, &kin, pp, &law, &mut body_hist[k], &mut audit) {
                    let (f_d, f_t, sliding) = audit.last.take().unwrap_or_default();
                    let mut w = PendingWork {
                        i: i as u32,
                        j: b as u32,
                        wall: true,
                        body: true,
                        sliding,
                        n: at.normal,
                        di: at.arm,
                        v_wall: body.velocity,
                        f_d,
                        f_t,
                        force: c.force,
                        ..Default::default()
                    };
                    if rolls && pp.rolling > 0.0 {
                        audit.roll(&model, pp.rolling, body_rolling(&kin, &model, pp, body, i), dt, &mut body_roll[k], &mut w);
                    } else if rolls {
                        body_roll[k] = Vec3::ZERO;
                    }
                    (w.u, w.v_r) = w.velocities(p);
                    pending.push(w);
                } else if rolls {
                    body_roll[k] = Vec3::ZERO;
                }
            }
            // Spring energy that appeared without work: the springs' energy now against last
            // step's, less what this step's slip, dashpot and rotation changed at today's k_t.
            let spring_change = audit.spring_change;
            if dt > 0.0 {
                let l = &mut *audit.ledger;
                l.stiffness_work += l.tangential_elastic + l.rolling_elastic - springs_before - spring_change;
            }
        }
        ledger.pending = pending;
        debug_assert!(
            dt == 0.0
                || (pair_hist == self.state.pairs.hist
                    && wall_hist == self.state.wall_pairs.hist
                    && body_hist == self.state.body_pairs.hist
                    && pair_roll == self.state.pairs.roll
                    && wall_roll == self.state.wall_pairs.roll
                    && body_roll == self.state.body_pairs.roll),
            "the audit re-ran the same law"
        );
        ledger.pair_hist = pair_hist;
        ledger.wall_hist = wall_hist;
        ledger.body_hist = body_hist;
        ledger.pair_roll = pair_roll;
        ledger.wall_roll = wall_roll;
        ledger.body_roll = body_roll;
        self.state.ledger = Some(ledger);
    }

    /// Books the first half-kick of this step's contact forces (v_{n+1/2} → v_{n+1}).
    pub(in crate::sim) fn audit_finish(&mut self, dt: Real) {
        let Some(ledger) = self.state.ledger.as_deref_mut() else { return };
        let mut pending = std::mem::take(&mut ledger.pending);
        for w in &mut pending {
            let uv = w.velocities(&self.state.particles);
            w.book(ledger, uv, 0.5 * dt);
        }
        ledger.pending = pending;
    }

    /// Elastic energy stored in all Hertz contacts, Σ (2/5) k_n δ^{5/2} (J).
    pub fn elastic_energy(&self) -> Real {
        let p = &self.state.particles;
        let mut e = 0.0;
        for k in 0..self.state.pairs.len() {
            let (i, j) = (self.state.pairs.first[k] as usize, self.state.pairs.second[k] as usize);
            let rs = p.radius[i] + p.radius[j];
            let delta = rs - (p.x[i] - p.x[j]).length();
            if delta > 0.0 {
                e += hertz_energy(self.pair_params(p.material[i], p.material[j]), p.radius[i] * p.radius[j] / rs, delta);
            }
        }
        for k in 0..self.state.wall_pairs.len() {
            let (w, i) = (self.state.wall_pairs.first[k] as usize, self.state.wall_pairs.second[k] as usize);
            let delta = p.radius[i] - self.state.walls[w].distance(p.x[i]);
            if delta > 0.0 {
                e += hertz_energy(self.wall_params(w, p.material[i]), p.radius[i], delta);
            }
        }
        let bp = &self.state.body_pairs;
        for k in 0..bp.len() {
            let (b, i) = (bp.first[k] as usize, bp.second[k] as usize);
            if let Some(t) = self.state.bodies[b].touch(p.x[i], p.radius[i]) {
                e += hertz_energy(self.body_params(b, p.material[i]), t.r_star, t.overlap);
            }
        }
        e
    }

    /// Gravitational potential energy Σ −m g·x (J).
    pub fn potential_energy(&self) -> Real {
        let p = &self.state.particles;
        (0..p.len()).map(|i| -self.config.gravity.dot(p.x[i]) / p.inv_mass[i]).sum()
    }
}
