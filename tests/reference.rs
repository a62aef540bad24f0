//! The optimised step (cell grid, Verlet list with skin, sorted history store, skipped stages,
//! threads) against a plain reference written out here: every pair i < j tested every step, a
//! map from pair to spring, a plain velocity-Verlet loop, and the same contact law
//! (`contact_force`, whose formulas the analytic cases validate). The arithmetic of each contact is
//! written in the same order, because a settled packing amplifies a one-ulp difference from step
//! to step (textbook formulas in another order drift far past 1e-12 within the 1,000 steps); so
//! agreement to 1e-12 relative after 1,000 steps shows that the data structures change nothing.

use grainlab::scene::packing::parse_packing;
use grainlab::scene::silo::SiloParams;
use grainlab::sim::{Contact, ContactModel, PairParams, World, contact_force};
use grainlab::{Real, Vec3};
use std::collections::BTreeMap;

struct Reference {
    x: Vec<Vec3>,
    v: Vec<Vec3>,
    w: Vec<Vec3>,
    f: Vec<Vec3>,
    t: Vec<Vec3>,
    r: Vec<Real>,
    m: Vec<Real>,
    springs: BTreeMap<(usize, usize), Vec3>,
    wall_springs: BTreeMap<(usize, usize), Vec3>,
    walls: Vec<(Vec3, Vec3)>,
}

impl Reference {
    fn forces(&mut self, grain: &PairParams, wall: &PairParams, model: &ContactModel, dt: Real) {
        let n = self.x.len();
        self.f = vec![Vec3::ZERO; n];
        self.t = vec![Vec3::ZERO; n];
        for i in 0..n {
            for j in i + 1..n {
                let d = self.x[i] - self.x[j];
                let dist = d.length();
                let delta = self.r[i] + self.r[j] - dist;
                if delta <= 0.0 {
                    self.springs.remove(&(i, j));
                    continue;
                }
                let inv = 1.0 / dist;
                let nrm = d * inv;
                let (ri, rj) = (self.r[i], self.r[j]);
                let di = 0.5 * (dist + (ri * ri - rj * rj) * inv);
                let dj = dist - di;
                let u = self.v[i] - self.v[j] - di * self.w[i].cross(nrm) - dj * self.w[j].cross(nrm);
                let m_star = 1.0 / (1.0 / self.m[i] + 1.0 / self.m[j]);
                let s = self.springs.entry((i, j)).or_insert(Vec3::ZERO);
                let c = contact_force(grain, model, &Contact { n: nrm, delta, r_star: ri * rj / (ri + rj), m_star, u }, dt, s, true);
                self.f[i] += c.force;
                self.f[j] -= c.force;
                let nxt = nrm.cross(c.tangential);
                self.t[i] -= di * nxt;
                self.t[j] -= dj * nxt;
            }
        }
        for (wi, (p, nrm)) in self.walls.clone().into_iter().enumerate() {
            for i in 0..n {
                let dist = (self.x[i] - p).dot(nrm);
                let delta = self.r[i] - dist;
                if delta <= 0.0 {
                    self.wall_springs.remove(&(wi, i));
                    continue;
                }
                let u = self.v[i] - Vec3::ZERO - dist * self.w[i].cross(nrm);
                let s = self.wall_springs.entry((wi, i)).or_insert(Vec3::ZERO);
                let c = contact_force(
                    wall,
                    model,
                    &Contact { n: nrm, delta, r_star: self.r[i], m_star: 1.0 / (1.0 / self.m[i]), u },
                    dt,
                    s,
                    true,
                );
                self.f[i] += c.force;
                self.t[i] -= dist * nrm.cross(c.tangential);
            }
        }
    }

    fn step(&mut self, grain: &PairParams, wall: &PairParams, model: &ContactModel, dt: Real, g: Vec3) {
        for i in 0..self.x.len() {
            let inv_inertia = 1.0 / (0.4 * self.m[i] * self.r[i] * self.r[i]);
            self.v[i] += 0.5 * dt * (self.f[i] * (1.0 / self.m[i]) + g);
            self.w[i] += 0.5 * dt * self.t[i] * inv_inertia;
            self.x[i] += dt * self.v[i];
        }
        self.forces(grain, wall, model, dt);
        for i in 0..self.x.len() {
            let inv_inertia = 1.0 / (0.4 * self.m[i] * self.r[i] * self.r[i]);
            self.v[i] += 0.5 * dt * (self.f[i] * (1.0 / self.m[i]) + g);
            self.w[i] += 0.5 * dt * self.t[i] * inv_inertia;
        }
    }
}

#[test]
fn optimised_step_matches_the_plain_reference_after_1000_steps() {
    let grains = parse_packing(include_str!("data/packing-500.txt")).unwrap();
    let params = SiloParams::default();
    let mut world: World = params.world_from_packing(&grains).unwrap();
    let n = grains.len();
    let (grain, wall, model) = (*world.pair_params(0, 0), *world.wall_params(0, 0), world.config().model);
    let mut rf = Reference {
        x: grains.iter().map(|g| g.0).collect(),
        v: vec![Vec3::ZERO; n],
        w: vec![Vec3::ZERO; n],
        f: vec![],
        t: vec![],
        r: grains.iter().map(|g| g.1).collect(),
        m: (0..n).map(|i| world.particles().mass(i)).collect(),
        springs: BTreeMap::new(),
        wall_springs: BTreeMap::new(),
        walls: world.walls().iter().map(|w| (w.point, w.normal)).collect(),
    };
    let dt = world.config().dt;
    let g = world.config().gravity;
    rf.forces(&grain, &wall, &model, 0.0);
    let steps: usize = std::env::var("REF_STEPS").ok().and_then(|s| s.parse().ok()).unwrap_or(1000);
    for _ in 0..steps {
        world.step().unwrap();
        rf.step(&grain, &wall, &model, dt, g);
    }
    let p = world.particles();
    let scale_x = 0.02;
    let scale_v = rf.v.iter().map(|v| v.length()).fold(0.0, Real::max);
    let scale_w = rf.w.iter().map(|v| v.length()).fold(0.0, Real::max);
    assert!(scale_v > 1e-6 && scale_w > 1e-3, "the packing moves: |v| {scale_v:.3e} m/s, |ω| {scale_w:.3e} rad/s");
    let (mut ex, mut ev, mut ew): (Real, Real, Real) = (0.0, 0.0, 0.0);
    for i in 0..n {
        ex = ex.max((p.x[i] - rf.x[i]).length() / scale_x);
        ev = ev.max((p.v[i] - rf.v[i]).length() / scale_v);
        ew = ew.max((p.omega[i] - rf.w[i]).length() / scale_w);
    }
    eprintln!("after 1000 steps: max relative difference x {ex:.2e}, v {ev:.2e}, ω {ew:.2e}");
    assert!(ex < 1e-12 && ev < 1e-12 && ew < 1e-12, "x {ex:.2e}, v {ev:.2e}, ω {ew:.2e}");
}
