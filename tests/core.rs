//! The core's contracts: determinism, neighbour-list independence, the history store, guards and
//! parameter checks.

mod common;
use common::gas_box;
use grainlab::error::Error;
use grainlab::scene::SceneParams;
use grainlab::scene::impact::ImpactParams;
use grainlab::sim::{Guard, Material, Wall, World, WorldBuilder, WorldConfig};
use grainlab::{Vec3, Vec3A};

fn frictional() -> Material {
    Material { restitution: 0.5, friction: 0.5, ..Default::default() }
}

fn settle_box(skin: Option<f64>, seed: u64) -> World {
    let config = WorldConfig { dt: 4e-6, skin, ..Default::default() };
    gas_box(8, 1e-3, 2.1e-3, 0.3, 50.0, frictional(), config, seed).build().unwrap()
}

#[test]
fn same_scene_and_seed_give_bit_identical_trajectories() {
    let mut a = settle_box(None, 3);
    let mut b = settle_box(None, 3);
    a.run(3000).unwrap();
    b.run(3000).unwrap();
    assert_eq!(a.state_hash(), b.state_hash());
    let mut c = settle_box(None, 4);
    c.run(3000).unwrap();
    assert_ne!(a.state_hash(), c.state_hash(), "a different seed gives a different trajectory");
}

/// Only touching pairs add forces and the lists are sorted, so the trajectory does not depend on
/// how often the Verlet list is rebuilt: skins of 0.02 d and 0.4 d give the same bits.
#[test]
fn trajectory_is_independent_of_the_verlet_skin() {
    let mut thin = settle_box(Some(4e-5), 5);
    let mut thick = settle_box(Some(8e-4), 5);
    thin.run(4000).unwrap();
    thick.run(4000).unwrap();
    assert!(thin.stats().rebuilds > 3 * thick.stats().rebuilds, "{} vs {} rebuilds", thin.stats().rebuilds, thick.stats().rebuilds);
    assert!(thin.stats().contacts > 100);
    assert_eq!(thin.state_hash(), thick.state_hash());
}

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
fn time_step_above_the_critical_step_is_refused_with_the_criterion() {
    let config = WorldConfig { dt: 1e-3, ..Default::default() };
    // With friction the faster tangential mode binds, below the Rayleigh step.
    let err = gas_box(3, 1e-3, 2.1e-3, 0.1, 0.0, frictional(), config.clone(), 1).build().unwrap_err();
    assert!(err.to_string().contains("tangential"), "{err}");
    // Without friction and with slow impacts expected, the Rayleigh step binds.
    let frictionless = Material { friction: 0.0, ..frictional() };
    let slow = WorldConfig { expected_max_speed: 0.01, ..config };
    let err = gas_box(3, 1e-3, 2.1e-3, 0.001, 0.0, frictionless.clone(), slow.clone(), 1).build().unwrap_err();
    // Rayleigh step of r = 1 mm, E = 1e7 Pa, ν = 0.3, ρ = 2500 kg/m³.
    let g: f64 = 1e7 / 2.6;
    let rayleigh = std::f64::consts::PI * 1e-3 * (2500.0 / g).sqrt() / (0.1631 * 0.3 + 0.8766);
    match &err {
        Error::TimeStepTooLarge { dt, critical, criterion, fraction } => {
            assert_eq!(*dt, 1e-3);
            assert!((critical / rayleigh - 1.0).abs() < 1e-12, "{critical} vs {rayleigh}");
            assert_eq!(*criterion, "Rayleigh");
            assert_eq!(*fraction, Guard::DEFAULT_DT_FRACTION);
        }
        e => panic!("unexpected {e}"),
    }
    let msg = err.to_string();
    assert!(msg.contains("`dt`") && msg.contains("Rayleigh") && msg.contains(&format!("{:.4e}", rayleigh)), "{msg}");
    // The allowed fraction, not the critical step itself, is the bound: just above it is
    // refused, just below accepted.
    let f = Guard::DEFAULT_DT_FRACTION;
    for (factor, ok) in [(1.001 * f, false), (0.999 * f, true)] {
        let c = WorldConfig { dt: factor * rayleigh, ..slow.clone() };
        let r = gas_box(3, 1e-3, 2.1e-3, 0.001, 0.0, frictionless.clone(), c, 1).build();
        assert_eq!(r.is_ok(), ok, "dt = {factor} × critical: {:?}", r.err().map(|e| e.to_string()));
    }
}

/// A world that starts empty (the silo's pour) checks the step when grains arrive, when a
/// material is made stiffer and when a stiff wall is added; each refusal changes nothing.
#[test]
fn time_step_is_checked_when_grains_materials_and_walls_change() {
    let config = WorldConfig { dt: 4e-6, ..Default::default() };
    let mut w = WorldBuilder::new(config.clone());
    let m = w.material(frictional());
    w.walls = grainlab::sim::open_box(0.02, 0.02, 0.5);
    let mut w = w.build().unwrap();
    // A grain of E = 1e7 Pa is fine at 4e-6 s (about 0.1 × its critical step).
    w.add_grain(Vec3::new(0.01, 0.01, 0.01), Vec3::ZERO, Vec3::ZERO, 1e-3, m).unwrap();
    let (limit, _) = w.critical_step().limit();
    assert!(4e-6 < Guard::DEFAULT_DT_FRACTION * limit);
    // E = 1e12 Pa shortens the critical step by about 1e5^(2/5) = 100: refused, naming dt.
    let stiff = Material { youngs_modulus: 1e12, ..frictional() };
    let e = w.set_material(0, stiff.clone()).unwrap_err();
    assert!(matches!(e, Error::TimeStepTooLarge { dt, .. } if dt == 4e-6), "{e}");
    assert_eq!(w.materials()[0], frictional(), "a refused change leaves the material");
    // A grain falling at 1e3 m/s raises the impact speed the step must resolve.
    let e = w.add_grain(Vec3::new(0.005, 0.01, 0.005), Vec3::new(0.0, -1e3, 0.0), Vec3::ZERO, 1e-3, m).unwrap_err();
    assert!(e.to_string().contains("`dt`"), "{e}");
    assert_eq!(w.particles().len(), 1, "a refused grain is not added");
    // A rigid wall is a stiffer contact than two grains (E*, R* and m* double; the Hertz limit
    // falls by about 0.87): a step allowed for the grains alone is refused with the wall.
    let grains_only = |dt: f64| {
        let mut b = WorldBuilder::new(WorldConfig { dt, ..Default::default() });
        let k = b.material(frictional());
        b.grain(Vec3::new(0.0, 0.01, 0.0), 1e-3, k);
        b.build().unwrap()
    };
    let (limit, criterion) = grains_only(1e-9).critical_step().limit();
    assert!(criterion.contains("Hertz"), "{criterion}");
    let mut w = grains_only(0.95 * Guard::DEFAULT_DT_FRACTION * limit);
    let e = w.add_wall(Wall::new("floor", Vec3::ZERO, Vec3::Y, 0.5)).unwrap_err();
    assert!(e.to_string().contains("`dt`"), "{e}");
    assert!(w.walls().is_empty(), "a refused wall is not added");
    assert!(grains_only(0.8 * Guard::DEFAULT_DT_FRACTION * limit).add_wall(Wall::new("floor", Vec3::ZERO, Vec3::Y, 0.5)).is_ok());
    // An empty world accepts any positive step: there is nothing to resolve yet.
    let empty = WorldBuilder::new(WorldConfig { dt: 1.0, ..Default::default() }).build();
    assert!(empty.is_ok());
}

#[test]
fn bad_parameters_name_the_parameter_value_and_range() {
    let cases: [(&str, &str, &str); 7] = [
        ("radius", "-1", "radius"),
        ("poisson_ratio", "0.5", "poisson_ratio"),
        ("restitution", "0", "restitution"),
        ("friction", "-0.1", "friction"),
        ("youngs_modulus", "0", "youngs_modulus"),
        ("density", "nan", "density"),
        ("angle_deg", "95", "angle_deg"),
    ];
    for (key, value, name) in cases {
        let mut p = ImpactParams::default();
        let r = p.set(key, value).and_then(|_| p.build().map(|_| ()));
        let msg = r.expect_err(&format!("{key}={value} must be refused")).to_string();
        assert!(msg.contains(name) && msg.contains(value.trim_start_matches('-')) && msg.contains("valid"), "{key}: {msg}");
    }
    let mut p = ImpactParams::default();
    let msg = p.set("speeed", "1").unwrap_err().to_string();
    assert!(msg.contains("speeed") && msg.contains("speed") && msg.contains("angle_deg"), "{msg}");
    // Thread counts outside 1..=64 are refused, not clamped.
    for threads in [0, 65] {
        let config = WorldConfig { threads, ..Default::default() };
        let msg = gas_box(2, 1e-3, 2.1e-3, 0.0, 0.0, frictional(), config, 1).build().unwrap_err().to_string();
        assert!(msg.contains("threads") && msg.contains(&threads.to_string()) && msg.contains("≤ 64"), "{msg}");
    }
}

#[test]
fn grains_outside_the_container_or_overlapping_are_refused() {
    let mut b = WorldBuilder::new(WorldConfig::default());
    let k = b.material(frictional());
    b.grain(Vec3::new(0.005, -0.0005, 0.005), 1e-3, k);
    b.wall(Wall::new("floor", Vec3::ZERO, Vec3::Y, 0.5));
    assert!(matches!(b.build(), Err(Error::OutsideContainer { grain: 0, wall: 0, .. })));

    let mut b = WorldBuilder::new(WorldConfig::default());
    let k = b.material(frictional());
    b.grain(Vec3::new(0.0, 0.0, 0.0), 1e-3, k);
    b.grain(Vec3::new(1.8e-3, 0.0, 0.0), 1e-3, k);
    let err = b.build().unwrap_err();
    assert!(matches!(err, Error::InitialOverlap { .. }), "{err}");
    assert!(err.to_string().contains("grains 0 and 1"), "{err}");
}

/// A run driven past its stability limit stops with the guard's error before any value turns
/// non-finite, and keeps the state of the last good step.
#[test]
fn unstable_run_stops_and_keeps_the_last_good_state() {
    let mut config = WorldConfig {
        dt: 1.5e-4,
        guard: Guard { check_time_step: false, ..Default::default() },
        checkpoint_interval: 64,
        ..Default::default()
    };
    config.gravity = Vec3::ZERO;
    let make = || gas_box(5, 1e-3, 2.02e-3, 2.0, 0.0, frictional(), config.clone(), 9).build().unwrap();
    let mut w = make();
    let mut failed_at = None;
    for _ in 0..100_000 {
        if let Err(e) = w.step() {
            let Error::Unstable { step, reason } = &e else { panic!("{e}") };
            // Fast grains far past the critical step: the overlap guard fires before any value
            // turns non-finite, naming the pair and the overlap against the limit.
            assert!(reason.starts_with("grains ") && reason.contains("overlap by") && reason.contains("(guard limit 0.25)"), "{reason}");
            failed_at = Some(*step);
            break;
        }
    }
    let step = failed_at.expect("the guard fired");
    assert_eq!(w.steps(), step - 1);
    let p = w.particles();
    assert!(p.x.iter().chain(&p.v).chain(&p.omega).all(|v| v.is_finite()));
    let mut replay = make();
    replay.run(step - 1).unwrap();
    assert_eq!(replay.state_hash(), w.state_hash(), "kept state is the state after step {}", step - 1);
    assert!(w.step().is_err(), "the failing step fails again");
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
    let g = Vec3::new(9.81 * theta.sin(), -9.81 * theta.cos(), 0.0);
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

/// A place for one more grain of radius `r` in `w`: the first point, from the top, of a 0.5 r
/// grid in the box [lo, hi]³ that clears every grain by 2 % of the radii and lies 1.05 r inside.
fn free_spot(w: &World, r: f64, lo: f64, hi: f64) -> Vec3 {
    let p = w.particles();
    let steps = ((hi - lo) / (0.5 * r)) as usize;
    let at = |k: usize| lo + 1.05 * r + k as f64 * 0.5 * r;
    for iy in (0..steps).rev() {
        for ix in 0..steps {
            for iz in 0..steps {
                let x = Vec3::new(at(ix), at(iy), at(iz));
                let inside = [x.x, x.y, x.z].iter().all(|c| *c <= hi - 1.05 * r);
                if inside && (0..p.len()).all(|j| (p.x[j] - x).length() >= 1.02 * (r + p.radius[j])) {
                    return x;
                }
            }
        }
    }
    panic!("no free spot for a grain of radius {r}");
}

/// The parallel pair pass sums each grain's pairs in the serial order: same bits for 1, 2 and 3
/// threads, with a smaller grain dropped in mid-run (which also ends the uniform-grain skip) and
/// forces recorded.
#[test]
fn results_do_not_depend_on_the_thread_count() {
    let run = |threads: usize| {
        let config = WorldConfig { dt: 4e-6, threads, record_forces: true, ..Default::default() };
        let mut w = gas_box(8, 1e-3, 2.1e-3, 0.3, 50.0, frictional(), config, 21).build().unwrap();
        w.run(1500).unwrap();
        let x = free_spot(&w, 0.5e-3, 0.0, 8.0 * 2.1e-3);
        w.add_grain(x, Vec3::new(0.0, -0.5, 0.0), Vec3::ZERO, 0.5e-3, 0).unwrap();
        assert!(w.uniform_grains().is_none());
        w.run(1500).unwrap();
        let walls: Vec<u64> =
            w.walls().iter().flat_map(|w| [w.force.x, w.force.y, w.normal_force_sum, w.tangential_force_sum]).map(f64::to_bits).collect();
        (w.state_hash(), w.pairs().force.iter().map(|f| f.x).sum::<f64>(), walls)
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(3));
}

/// The golden hash of `scene::silo::golden_hash(3000)`, the same natively, with threads, and in
/// the browser (tests/web.rs): positions, velocities and spins bit for bit. A change of the
/// physics changes it on purpose; then update both tests.
pub const GOLDEN_3000: u64 = 0xdf93_6956_0cb3_4b8d;

#[test]
fn golden_scene_hash_is_stable() {
    let h = grainlab::scene::silo::golden_hash(3000).unwrap();
    assert_eq!(h, GOLDEN_3000, "golden hash changed: {h:#018x}");
}

/// Each skip of a stage a scene does not need leaves the results bit-identical when turned off.
#[test]
fn skipped_stages_change_no_bits() {
    let frictionless = Material { friction: 0.0, ..frictional() };
    let run = |m: Material, skips: grainlab::sim::Skips, record: bool| {
        let config = WorldConfig { dt: 4e-6, skips, record_forces: record, ..Default::default() };
        let mut b = gas_box(7, 1e-3, 2.1e-3, 0.3, 0.0, m.clone(), config, 8);
        for w in &mut b.walls {
            w.friction = m.friction;
        }
        let mut w = b.build().unwrap();
        w.run(3000).unwrap();
        (w.state_hash(), w.stats().rebuilds)
    };
    let on = grainlab::sim::Skips::default();
    // No tangential stage without friction.
    let off = grainlab::sim::Skips { frictionless_tangential: false, ..on };
    assert_eq!(run(frictionless.clone(), on, false).0, run(frictionless.clone(), off, false).0);
    // Rebuilds only when the skin is used up (against a rebuild every step).
    let every = grainlab::sim::Skips { rebuild_on_skin: false, ..on };
    let (h_skin, n_skin) = run(frictional(), on, false);
    let (h_every, n_every) = run(frictional(), every, false);
    assert_eq!(h_skin, h_every);
    assert!(n_every > 10 * n_skin, "{n_every} vs {n_skin} rebuilds");
    // No stress accumulation unless asked for.
    assert_eq!(run(frictional(), on, false).0, run(frictional(), on, true).0);
    // One radius and mass taken as constants (the box's grains are all alike) against loaded.
    let loaded = grainlab::sim::Skips { uniform_grains: false, ..on };
    assert_eq!(run(frictional(), on, false).0, run(frictional(), loaded, false).0);
    assert_eq!(run(frictional(), on, true).0, run(frictional(), loaded, true).0);
}

/// The uniform-grain skip is taken only when every grain has the same radius and mass, and is
/// dropped when a different grain is poured in.
#[test]
fn uniform_grains_are_found_and_lost() {
    let config = WorldConfig { dt: 4e-6, ..Default::default() };
    // Grains 4 mm apart: a smaller one fits between them.
    let mut w = gas_box(3, 1e-3, 4e-3, 0.3, 0.0, frictional(), config.clone(), 3).build().unwrap();
    let (r, im) = w.uniform_grains().expect("a box of equal grains");
    assert_eq!((r, im), (w.particles().radius[0], w.particles().inv_mass[0]));
    w.run(10).unwrap();
    assert!(w.uniform_grains().is_some());
    w.add_grain(Vec3::splat(4e-3), Vec3::ZERO, Vec3::ZERO, 0.8e-3, 0).unwrap();
    assert_eq!(w.uniform_grains(), None, "dropped as the grain is added, before any rebuild");
    w.run(1).unwrap();
    assert_eq!(w.uniform_grains(), None, "a smaller grain poured in");
    let off = WorldConfig { skips: grainlab::sim::Skips { uniform_grains: false, ..Default::default() }, ..config };
    assert_eq!(gas_box(3, 1e-3, 4e-3, 0.3, 0.0, frictional(), off, 3).build().unwrap().uniform_grains(), None);
}

/// Memory target of issue 4: at most 400 bytes per grain, contact lists and rebuild scratch
/// included (the rollback checkpoint is counted apart). A settled packing, 3,000 steps, several
/// neighbour rebuilds (the scratch and the lists reach their steady capacity).
#[test]
fn memory_per_grain_stays_within_400_bytes() {
    let grains = grainlab::scene::packing::parse_packing(include_str!("data/packing-500.txt")).unwrap();
    // On 1 thread, and on 2 (which add the lists of the pairs across the threads' cut).
    for threads in [1, 2] {
        let mut p = grainlab::scene::silo::SiloParams::default();
        p.threads = threads;
        let mut world = p.world_from_packing(&grains).unwrap();
        world.run(3000).unwrap();
        assert!(world.stats().rebuilds >= 3, "{} rebuilds", world.stats().rebuilds);
        let per_grain = world.heap_bytes() as f64 / grains.len() as f64;
        assert!(per_grain <= 400.0, "{threads} threads: {per_grain:.1} bytes per grain");
        // The checkpoint copies part of the state (grains, pair lists, reference positions), so
        // it holds no more than the state: its buffers grow as the lists do, not by doubling.
        let checkpoint = world.checkpoint_bytes() as f64 / grains.len() as f64;
        assert!(
            checkpoint > 0.0 && checkpoint <= per_grain,
            "{threads} threads: checkpoint {checkpoint:.1} > state {per_grain:.1} bytes per grain"
        );
    }
}

/// Grain-level vertical stress (the app's colour "σ_yy"): two equal grains stacked on a floor, at
/// rest, with φ = 1. The top grain carries its weight over the arm R − δ/2:
/// σ_top = ρ g (R − δ_gg/2); the bottom one, the top's weight over R − δ_gg/2 and the floor's 2mg
/// over R − δ_w: σ_bottom = ρ g [(R − δ_gg/2) + 2 (R − δ_w)].
#[test]
fn grain_stress_of_a_resting_stack_matches_statics() {
    use grainlab::sim::{Material, Particles, Wall, World, WorldConfig};
    let (r, rho) = (1e-3, 2500.0);
    let m = Material { youngs_modulus: 1e7, poisson_ratio: 0.3, density: rho, restitution: 0.3, friction: 0.5, shear_strength: None };
    let mut p = Particles::default();
    p.push(Vec3::new(0.0, r, 0.0), Vec3::ZERO, Vec3::ZERO, r, rho, 0);
    p.push(Vec3::new(0.0, 3.0 * r, 0.0), Vec3::ZERO, Vec3::ZERO, r, rho, 0);
    let cfg = WorldConfig { dt: 2e-6, skin: Some(2e-4), ..Default::default() };
    let mut w = World::new(cfg, vec![m], p, vec![Wall::new("floor", Vec3::ZERO, Vec3::Y, 0.5)]).unwrap();
    w.set_record_forces(true);
    w.run(200_000).unwrap();
    let x = &w.particles().x;
    assert!(w.particles().kinetic_energy() < 1e-18, "at rest");
    let (d_w, d_gg) = (r - x[0].y, 2.0 * r - (x[1] - x[0]).length());
    let s = grainlab::analysis::stress::grain_stress_yy(&w, 1.0);
    let g = 9.81;
    let top = rho * g * (r - 0.5 * d_gg);
    let bottom = rho * g * ((r - 0.5 * d_gg) + 2.0 * (r - d_w));
    assert!((s[1] / top - 1.0).abs() < 1e-6, "top {} vs {}", s[1], top);
    assert!((s[0] / bottom - 1.0).abs() < 1e-6, "bottom {} vs {}", s[0], bottom);
}

/// From 4,096 grains the kick and drift run on the thread team as well: still the same bits.
#[test]
fn parallel_integration_gives_the_same_bits() {
    let run = |threads: usize| {
        let config = WorldConfig { dt: 4e-6, threads, ..Default::default() };
        let mut w = gas_box(17, 1e-3, 2.1e-3, 0.3, 50.0, frictional(), config, 5).build().unwrap();
        assert!(w.particles().len() >= 4096);
        w.run(300).unwrap();
        w.state_hash()
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(3));
}

/// Between two steps of a `World::run`, the force pass integrates each chunk of grains as soon as
/// its forces are complete (this step's second half-kick, the next one's first half-kick and
/// drift); `World::step` never does. The two give the same bits: on 1, 2 and 3 threads, with
/// checkpoints falling mid-run (every 256 steps, and every 37), with neighbour rebuilds, and
/// after live changes between runs (friction, a moving wall).
#[test]
fn run_gives_the_bits_of_single_steps() {
    let state = |w: &World| {
        let walls: Vec<u64> = w
            .walls()
            .iter()
            .flat_map(|w| [w.force.x, w.force.y, w.force.z, w.normal_force_sum, w.tangential_force_sum])
            .map(f64::to_bits)
            .collect();
        let forces: Vec<u64> = w
            .pairs()
            .force
            .iter()
            .copied()
            .chain(w.particles().force.iter().map(|f| f.get()))
            .chain(w.particles().torque.iter().map(|f| f.get()))
            .map(|f| f.x.to_bits() ^ f.y.to_bits().rotate_left(21) ^ f.z.to_bits().rotate_left(42))
            .collect();
        (w.state_hash(), walls, forces, *w.stats(), w.steps(), w.time().to_bits())
    };
    for threads in [1, 2, 3] {
        for checkpoint_interval in [256, 37] {
            let config = WorldConfig { dt: 4e-6, threads, checkpoint_interval, record_forces: true, ..Default::default() };
            let make = || gas_box(13, 1e-3, 2.1e-3, 0.3, 50.0, frictional(), config.clone(), 3).build().unwrap();
            let (mut by_run, mut by_step) = (make(), make());
            assert!(by_run.particles().len() > 2000, "several chunks of grains");
            for n in [1, 2, 299, 300] {
                by_run.run(n).unwrap();
                for _ in 0..n {
                    by_step.step().unwrap();
                }
                assert_eq!(
                    state(&by_run),
                    state(&by_step),
                    "{threads} threads, checkpoints every {checkpoint_interval}, after {} steps",
                    by_run.steps()
                );
            }
            assert!(by_run.stats().rebuilds > 1, "the runs rebuilt the neighbour list");
            // Live changes, as the app makes them: grain friction, and the lid moving down.
            for w in [&mut by_run, &mut by_step] {
                w.set_grain_friction(0.3).unwrap();
                w.set_wall_velocity(1, Vec3::new(0.0, -0.05, 0.0)).unwrap();
            }
            by_run.run(200).unwrap();
            for _ in 0..200 {
                by_step.step().unwrap();
            }
            assert_eq!(state(&by_run), state(&by_step), "{threads} threads, after live changes");
        }
    }
}

/// A run that goes unstable stops at the same step, with the same error and the same kept state,
/// whether it ran by `run` (fused kicks) or step by step.
#[test]
fn failed_run_rolls_back_as_steps_do() {
    for threads in [1, 2] {
        let mut config = WorldConfig {
            dt: 1.5e-4,
            guard: Guard { check_time_step: false, ..Default::default() },
            checkpoint_interval: 64,
            threads,
            ..Default::default()
        };
        config.gravity = Vec3::ZERO;
        let make = || gas_box(5, 1e-3, 2.02e-3, 2.0, 0.0, frictional(), config.clone(), 9).build().unwrap();
        let mut by_step = make();
        let step_error = (0..100_000).find_map(|_| by_step.step().err()).expect("the guard fired");
        let mut by_run = make();
        let run_error = by_run.run(100_000).expect_err("the guard fired");
        assert_eq!(run_error.to_string(), step_error.to_string());
        assert_eq!(by_run.steps(), by_step.steps());
        assert_eq!(by_run.state_hash(), by_step.state_hash(), "{threads} threads: the kept state");
    }
}

/// The pair pass evaluates touching pairs four at a time in vector lanes (AVX2 or AVX-512VL where
/// the processor has them); every lane does the scalar operations in the scalar order, so every
/// SIMD path this processor runs gives the bits of the baseline path, whether it loads by
/// hardware gathers or one load per lane. Checked on three scenes: one material; two materials,
/// one of them frictionless (the per-lane parameter gather, and lanes with and without a
/// tangential part in one group); and the other branches of the law (force history, rescaled
/// rotation, no attraction, constant stiffness).
#[test]
fn every_simd_path_gives_the_same_bits() {
    use grainlab::sim::{ContactModel, HistoryRotation, Simd, TangentialHistory, TangentialStiffness, simd};
    let other = ContactModel {
        tangential_history: TangentialHistory::Force,
        history_rotation: HistoryRotation::ProjectRescale,
        allow_attraction: false,
        tangential_stiffness: TangentialStiffness::Constant(2e3),
        ..Default::default()
    };
    let run = |simd: Simd, hardware_gathers: Option<bool>, mixed: bool, model: ContactModel| {
        let config = WorldConfig { dt: 4e-6, simd, hardware_gathers, record_forces: true, model, ..Default::default() };
        let mut b = gas_box(8, 1e-3, 2.1e-3, 0.3, 50.0, frictional(), config, 13);
        if mixed {
            b.materials.push(Material { friction: 0.0, youngs_modulus: 3e7, ..frictional() });
            for (i, m) in b.particles.material.iter_mut().enumerate() {
                *m = (i % 3 == 0) as u32;
            }
        }
        let mut w = b.build().unwrap();
        assert_eq!(w.simd_path(), simd::SimdPath { lanes: simd, gathers: hardware_gathers.unwrap_or(false) });
        w.run(2500).unwrap();
        let sliding = w.stats().sliding;
        assert!(sliding > 0, "the scene slides");
        (w.state_hash(), w.pairs().force.iter().map(|f| f.x.to_bits()).fold(0u64, |h, b| h.rotate_left(5) ^ b), sliding)
    };
    let paths = simd::available();
    println!("SIMD paths checked ({}): {}", simd::cpu_model(), paths.iter().map(|p| p.to_string()).collect::<Vec<_>>().join(", "));
    for (mixed, model) in [(false, ContactModel::default()), (true, ContactModel::default()), (true, other)] {
        let baseline = run(Simd::Baseline, Some(false), mixed, model);
        for p in &paths[1..] {
            assert_eq!(run(p.lanes, Some(p.gathers), mixed, model), baseline, "{p}, mixed = {mixed}, model = {model:?}");
        }
    }
}
