//! The tangential history: integrated once per pair and step, dropped when a contact opens, and
//! no torque or spring left behind when friction is switched off and on.

mod common;
use common::frictional;
use common::gas_box;
use grainlab::sim::{Material, STANDARD_GRAVITY, Wall, World, WorldBuilder, WorldConfig};
use grainlab::{Vec3, Vec3A};

/// Each pair's spring is integrated once per step: two grains sliding past each other at a
/// constant relative tangential velocity u (below the Coulomb cap) store δ_t = u·t, not 2u·t.
#[test]
fn tangential_spring_is_integrated_once_per_pair() {
    let m = Material { friction: 10.0, restitution: 1.0, ..Default::default() };
    let config = WorldConfig { dt: 1e-7, gravity: Vec3::ZERO, checkpoint_interval: 0, ..Default::default() };
    let mut b = WorldBuilder::new(config);
    let k = b.material(m);
    let u = 1e-3;
    b.grain_moving(Vec3::new(0.0, 0.0, 0.0), Vec3::new(-0.5 * u, 0.0, 0.0), Vec3::ZERO, 1e-3, k);
    b.grain_moving(Vec3::new(0.0, 1.99e-3, 0.0), Vec3::new(0.5 * u, 0.0, 0.0), Vec3::ZERO, 1e-3, k);
    let mut w = b.build().unwrap();
    let steps = 10;
    w.run(steps).unwrap();
    let h = w.pairs().hist[0];
    // Pair (0, 1): u_t of grain 0 relative to grain 1 is −u along x.
    let expect = -u * steps as f64 * 1e-7;
    assert!(((h.x - expect) / expect).abs() < 1e-3, "δ_t = {:.6e}, expected {expect:.6e}", h.x);
}

#[test]
fn contact_history_is_dropped_when_a_contact_opens() {
    let m = Material { friction: 0.5, restitution: 0.9, ..Default::default() };
    let config = WorldConfig { dt: 1e-6, gravity: Vec3::ZERO, skin: Some(1e-3), checkpoint_interval: 0, ..Default::default() };
    let mut b = WorldBuilder::new(config);
    let k = b.material(m);
    b.grain_moving(Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.05, 0.1, 0.0), Vec3::ZERO, 1e-3, k);
    b.grain_moving(Vec3::new(0.0, 2.0e-3, 0.0), Vec3::new(-0.05, -0.1, 0.0), Vec3::ZERO, 1e-3, k);
    let mut w = b.build().unwrap();
    let mut touched = false;
    for _ in 0..20_000 {
        w.step().unwrap();
        touched |= w.pairs().hist.first().is_some_and(|h| h.length() > 0.0);
    }
    assert!(touched, "the collision loaded the spring");
    let d = (w.particles().x[0] - w.particles().x[1]).length();
    assert!(d > 2e-3, "the grains separated");
    assert!(w.pairs().hist.iter().all(|h| *h == Vec3::ZERO), "history kept after the contact opened");
}

#[test]
fn frictionless_world_skips_rotation() {
    let m = Material { friction: 0.0, ..Default::default() };
    let config = WorldConfig { dt: 4e-6, ..Default::default() };
    let mut b = gas_box(4, 1e-3, 2.1e-3, 0.2, 30.0, m, config, 2);
    for w in &mut b.walls {
        w.friction = 0.0;
    }
    let mut w = b.build().unwrap();
    assert!(!w.tangential_active());
    let spins: Vec<Vec3> = w.particles().omega.clone();
    w.run(2000).unwrap();
    assert_eq!(w.particles().omega, spins, "no torque without friction");
}

/// Friction turned off mid-run leaves no torque behind: every forces pass starts the torques at +0
/// and, without friction, none writes them, so the last frictional step's torques are gone after
/// one step and cannot reach the spins when friction is turned back on.
#[test]
fn friction_turned_off_live_leaves_no_torque() {
    let config = WorldConfig { dt: 4e-6, ..Default::default() };
    let mut w = gas_box(6, 1e-3, 2.1e-3, 0.3, 50.0, frictional(), config, 5).build().unwrap();
    w.run(400).unwrap();
    assert!(w.particles().torque.iter().any(|t| t.get() != Vec3::ZERO), "the frictional run builds torques");
    w.set_grain_friction(0.0).unwrap();
    w.set_wall_friction(0.0).unwrap();
    assert!(!w.tangential_active());
    w.run(1).unwrap();
    let zero = |t: &Vec3A| [t.x, t.y, t.z].iter().all(|c| c.to_bits() == 0);
    assert!(w.particles().torque.iter().all(zero), "a frictionless step leaves every torque +0");
    let spins = w.particles().omega.clone();
    w.run(50).unwrap();
    assert_eq!(w.particles().omega, spins, "no spin change without friction");
    assert!(w.particles().force.iter().any(|f| f.get() != Vec3::ZERO), "the forces are still there");
}

/// A spring loaded before friction is switched off does not act when it is switched on again.
/// The pass skips the tangential part of frictionless contacts and leaves their history alone, so
/// the world drops the springs of every pair type whose μ becomes zero; the first frictional step
/// after that loads one step of slip, δ_t = u_t Δt, as a new contact does.
/// - Two grains sliding past each other at a constant relative velocity u (gravity off, μ = 10):
///   100 steps load δ_t = −100 u Δt; after μ off for 10 steps and on for one, δ_t = −u Δt.
/// - A grain rolling down a floor tilted by gravity at 10°: rolling without slip needs a
///   friction force (2/7) m g sin θ, which the spring holds; after μ off for 20 steps (the grain
///   slides) and on for one, the spring holds at most one step of its slip.
#[test]
fn friction_switched_off_and_on_leaves_no_stale_spring() {
    let m = Material { friction: 10.0, restitution: 1.0, ..Default::default() };
    let (dt, u) = (1e-7, 1e-3);
    let config = WorldConfig { dt, gravity: Vec3::ZERO, checkpoint_interval: 0, ..Default::default() };
    let mut b = WorldBuilder::new(config);
    let k = b.material(m.clone());
    b.grain_moving(Vec3::new(0.0, 0.0, 0.0), Vec3::new(-0.5 * u, 0.0, 0.0), Vec3::ZERO, 1e-3, k);
    b.grain_moving(Vec3::new(0.0, 1.99e-3, 0.0), Vec3::new(0.5 * u, 0.0, 0.0), Vec3::ZERO, 1e-3, k);
    let mut w = b.build().unwrap();
    w.run(100).unwrap();
    let loaded = w.pairs().hist[0].x;
    assert!((loaded / (-100.0 * u * dt) - 1.0).abs() < 1e-2, "δ_t = {loaded:.4e} m after 100 steps");
    w.set_grain_friction(0.0).unwrap();
    assert_eq!(w.pairs().hist[0], Vec3::ZERO, "μ = 0 drops the spring");
    w.run(10).unwrap();
    w.set_grain_friction(10.0).unwrap();
    w.step().unwrap();
    // One step of the tangential slip of grain 0 against grain 1 at their contact point, with the
    // spins (arms d/2 for equal radii), along x (the normal is nearly y).
    let p = w.particles();
    let (d, n) = ((p.x[0] - p.x[1]).length(), (p.x[0] - p.x[1]).normalize());
    let u = p.v[0] - p.v[1] - 0.5 * d * (p.omega[0] + p.omega[1]).cross(n);
    let expect = (u - u.dot(n) * n).x * dt;
    let h = w.pairs().hist[0].x;
    assert!((h / expect - 1.0).abs() < 1e-3, "δ_t = {h:.4e} m one step after μ came back, expected {expect:.4e} (stale: {loaded:.4e})");

    // The wall contact.
    let theta: f64 = 10f64.to_radians();
    let g = STANDARD_GRAVITY * Vec3::new(theta.sin(), -theta.cos(), 0.0);
    let config = WorldConfig { dt: 4e-6, gravity: g, checkpoint_interval: 0, ..Default::default() };
    let mut b = WorldBuilder::new(config);
    let k = b.material(Material { friction: 0.5, ..Default::default() });
    b.grain(Vec3::new(0.0, 0.9999e-3, 0.0), 1e-3, k);
    b.wall(Wall::new("floor", Vec3::ZERO, Vec3::Y, 0.5));
    let mut w = b.build().unwrap();
    w.run(5000).unwrap();
    let one_step_slip = |w: &World| {
        let p = w.particles();
        let d = w.walls()[0].distance(p.x[0]);
        let u = p.v[0] - d * p.omega[0].cross(Vec3::Y);
        (u - u.dot(Vec3::Y) * Vec3::Y).length() * w.config().dt
    };
    let stale = w.wall_pairs().hist[0].length();
    assert!(stale > 10.0 * one_step_slip(&w), "rolling: spring {stale:.3e} m, one step of slip {:.3e} m", one_step_slip(&w));
    w.set_wall_friction(0.0).unwrap();
    w.run(20).unwrap();
    w.set_wall_friction(0.5).unwrap();
    w.step().unwrap();
    let h = w.wall_pairs().hist[0].length();
    let slip = one_step_slip(&w);
    assert!(
        h > 0.0 && h <= 1.01 * slip,
        "spring {h:.3e} m one step after μ_w came back, one step of slip {slip:.3e} m, stale {stale:.3e} m"
    );
}
