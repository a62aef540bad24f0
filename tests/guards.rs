//! The guards and checks: a time step past the allowed fraction of the critical step, bad
//! parameters, grains outside the box or overlapping, and a run that goes unstable (it stops with
//! an error and keeps, or rolls back to, its last good state).

mod common;
use common::frictional;
use common::gas_box;
use grainlab::Vec3;
use grainlab::error::Error;
use grainlab::scene::SceneParams;
use grainlab::scene::impact::ImpactParams;
use grainlab::sim::{Guard, Material, Wall, WorldBuilder, WorldConfig};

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
