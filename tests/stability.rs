//! Stability under stress: time steps past the critical step, violent impacts, dense compression,
//! tunnelling, and randomised scenes. Each has a stated expected outcome; none may produce a NaN
//! or a panic.
#![cfg(not(target_arch = "wasm32"))]

mod common;
use common::gas_box;
use grainlab::error::Error;
use grainlab::scene::impact::{ImpactParams, Target};
use grainlab::scene::packing::parse_packing;
use grainlab::scene::silo::SiloParams;
use grainlab::sim::{Material, World, WorldConfig};
use grainlab::{Real, Vec3};
use proptest::prelude::*;

fn finite(w: &World) -> bool {
    let p = w.particles();
    p.x.iter().chain(&p.v).chain(&p.omega).all(|v| v.is_finite()) && p.force.iter().chain(&p.torque).all(|v| v.is_finite())
}

/// The 500-grain packing in the silo's box with dt = `dt_factor` × the critical step; the check
/// (`check`) allows up to the critical step itself (this file studies the integrator there).
fn packing_world(dt_factor: Real, check: bool) -> grainlab::Result<World> {
    let grains = parse_packing(include_str!("data/packing-500.txt")).unwrap();
    let params = SiloParams::default();
    let probe = params.world_from_packing(&grains)?;
    let (critical, _) = probe.critical_step().limit();
    let mut config = params.config();
    config.dt = dt_factor * critical;
    config.guard.check_time_step = check;
    config.guard.max_dt_fraction = 1.0;
    params.world_from_packing_with(&grains, config)
}

fn mechanical_energy(w: &World) -> Real {
    w.particles().kinetic_energy() + w.elastic_energy() + w.potential_energy()
}

/// Below the critical step the (dissipative) packing never gains energy; above it the set-up is
/// refused with the criterion and the excess; forced past it, the run completes finite or the
/// guard stops it — never a NaN — and from 5× on the guard always fires.
#[test]
fn time_step_sweep_from_half_to_ten_times_critical() {
    for f in [0.5, 0.9] {
        let mut w = packing_world(f, true).unwrap();
        let e0 = mechanical_energy(&w);
        let scale = 500.0 * w.particles().mass(0) * grainlab::sim::STANDARD_GRAVITY * 2e-3;
        let mut worst: Real = 0.0;
        for _ in 0..20 {
            w.run(100).unwrap();
            worst = worst.max(mechanical_energy(&w) - e0);
        }
        eprintln!("dt = {f} × critical: largest energy gain {:.3e} of N m g d", worst / scale);
        assert!(worst < 1e-3 * scale, "energy grew by {worst:.3e} J at dt = {f} × critical");
    }
    for f in [1.5, 2.0, 5.0, 10.0] {
        let err = packing_world(f, true).unwrap_err();
        let Error::TimeStepTooLarge { dt, critical, fraction, .. } = err else { panic!("{err}") };
        assert!((dt / critical - f).abs() < 1e-9 && fraction == 1.0);
        let mut w = packing_world(f, false).unwrap();
        let r = w.run(5000);
        eprintln!("dt = {f} × critical, forced: {:?} after {} steps", r.as_ref().err().map(|e| e.to_string()), w.steps());
        assert!(finite(&w), "non-finite state at dt = {f} × critical");
        match r {
            Ok(()) => assert!(f < 5.0, "dt = {f} × critical ran 5000 steps without the guard"),
            Err(Error::Unstable { .. }) => {}
            Err(e) => panic!("unexpected {e}"),
        }
    }
}

/// Impacts up to 50 m/s: soft grains (E = 1e7 Pa) overlap by more than the guard allows and are
/// stopped; stiff alumina rebounds with its restitution.
#[test]
fn violent_impacts_stop_at_the_guard_or_stay_finite() {
    for v in [1.0, 10.0, 20.0, 50.0] {
        let soft = ImpactParams {
            radius: 1e-3,
            material: Material {
                youngs_modulus: 1e7,
                poisson_ratio: 0.3,
                density: 2500.0,
                restitution: 0.5,
                friction: 0.5,
                shear_strength: None,
                rolling_friction: 0.0,
            },
            speed: v,
            angle_deg: 30.0,
            ..Default::default()
        };
        let hertz = soft.hertz();
        match soft.run() {
            Ok(r) => {
                assert!(hertz.max_overlap < 0.25 * 1e-3 * 1.1, "{v} m/s ran with a Hertz overlap of {:.3} R", hertz.max_overlap / 1e-3);
                assert!(r.restitution.is_finite() && (r.restitution - 0.5).abs() < 0.02);
            }
            Err(Error::Unstable { reason, .. }) => {
                eprintln!("soft grain at {v} m/s: {reason}");
                assert!(hertz.max_overlap > 0.2 * 1e-3, "guard fired at {v} m/s although δ_max/R = {:.3}", hertz.max_overlap / 1e-3);
            }
            Err(e) => panic!("{e}"),
        }
        let stiff = ImpactParams { speed: v, angle_deg: 30.0, ..Default::default() };
        let r = stiff.run().unwrap();
        assert!((r.restitution / 0.98 - 1.0).abs() < 0.01, "alumina at {v} m/s: e = {}", r.restitution);
    }
    let two = ImpactParams { target: Target::Sphere, speed: 50.0, ..Default::default() };
    assert!(two.run().unwrap().restitution.is_finite());
}

/// A box whose six walls close in on the grains: the overlap guard stops the run, with the grains
/// and the overlap named, and the state is finite.
#[test]
fn dense_compression_ends_at_the_overlap_guard() {
    let m = Material { restitution: 0.5, friction: 0.5, ..Default::default() };
    let config = WorldConfig { dt: 4e-6, gravity: Vec3::ZERO, ..Default::default() };
    let mut w = gas_box(6, 1e-3, 2.05e-3, 0.0, 0.0, m, config, 3).build().unwrap();
    for k in 0..6 {
        let n = w.walls()[k].normal;
        w.set_wall_velocity(k, 0.2 * n).unwrap();
    }
    let mut err = None;
    for _ in 0..200_000 {
        if let Err(e) = w.step() {
            err = Some(e);
            break;
        }
    }
    let e = err.expect("the guard fired");
    eprintln!("dense compression: {e}");
    assert!(matches!(&e, Error::Unstable { reason, .. } if reason.contains("overlap")), "{e}");
    assert!(finite(&w));
    assert!(w.stats().max_overlap_ratio <= w.config().guard.max_overlap_ratio);
}

/// A grain fast enough to cross half its radius in one step is stopped before it can tunnel
/// through a contact; the largest travel per step is recorded for reports.
#[test]
fn tunnelling_is_caught_by_the_travel_guard() {
    let config = WorldConfig {
        dt: 1e-6,
        gravity: Vec3::ZERO,
        guard: grainlab::sim::Guard { check_time_step: false, ..Default::default() },
        ..Default::default()
    };
    let mut b = grainlab::sim::WorldBuilder::new(config.clone());
    let m = b.material(Material::default());
    b.grain_moving(Vec3::ZERO, Vec3::new(600.0, 0.0, 0.0), Vec3::ZERO, 1e-3, m);
    b.grain(Vec3::new(5e-3, 0.0, 0.0), 1e-3, m);
    let mut w = b.build().unwrap();
    let e = w.step().unwrap_err();
    assert!(e.to_string().contains("travelled") && e.to_string().contains("missed"), "{e}");
    assert_eq!(w.steps(), 0);
    // The same guard mid-run (inside the fused integration of `run`), with the grains' common
    // radius taken as a constant and loaded per grain: the same step, the same words. A strong
    // pull along x brings the pair past half a radius per step within a few steps.
    let pulled = |uniform_grains: bool| {
        let skips = grainlab::sim::Skips { uniform_grains, ..Default::default() };
        let mut b = grainlab::sim::WorldBuilder::new(WorldConfig { gravity: Vec3::new(1e8, 0.0, 0.0), skips, ..config.clone() });
        let m = b.material(Material::default());
        b.grain(Vec3::ZERO, 1e-3, m);
        b.grain(Vec3::new(5e-3, 0.0, 0.0), 1e-3, m);
        let mut w = b.build().unwrap();
        assert_eq!(w.uniform_grains().is_some(), uniform_grains);
        let e = w.run(20).unwrap_err();
        (e.to_string(), w.steps())
    };
    let (e, steps) = pulled(true);
    assert!(e.contains("travelled") && steps > 2, "{e} after {steps} steps");
    assert_eq!((e, steps), pulled(false));
    // A safe run reports its travel: the settled packing moves a tiny fraction of the skin per step.
    let mut s = packing_world(0.2, true).unwrap();
    s.run(500).unwrap();
    let t = s.stats().max_step_travel_per_skin;
    eprintln!("settled packing: largest travel per step {t:.3e} of the skin");
    assert!(t < 0.1);
}

fn material() -> impl Strategy<Value = Material> {
    (5.0f64..11.0, -0.9f64..0.49, 100.0f64..20000.0, 0.05f64..1.0, 0.0f64..2.0).prop_map(|(le, nu, rho, e, mu)| Material {
        youngs_modulus: 10f64.powf(le),
        poisson_ratio: nu,
        density: rho,
        restitution: e,
        friction: mu,
        shear_strength: None,
        rolling_friction: 0.0,
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]
    /// Random radii, materials, velocities and container sizes within the valid ranges: a run
    /// either completes with a finite state or stops with a guard error; never a panic.
    #[test]
    fn random_scenes_complete_finite_or_stop_at_a_guard(
        mat in material(), r in 1e-4f64..1e-2, n_side in 2usize..5, gap in 0.01f64..1.0,
        v in 0.0f64..50.0, spin in 0.0f64..500.0, dt_frac in 0.05f64..0.95, seed in 0u64..1000,
    ) {
        let spacing = 2.0 * r * (1.0 + gap);
        let mut probe = gas_box(n_side, r, spacing, v, spin, mat.clone(), WorldConfig::default(), seed);
        probe.config.guard.check_time_step = false;
        // Every scene drawn is valid (ranges within the checks, lattice gaps > 0): it builds.
        let world = probe.clone().build().expect("a valid scene builds");
        let (critical, _) = world.critical_step().limit();
        probe.config.dt = dt_frac * critical;
        // Up to 0.95 × the critical step: the integrator's own limit, past a run's default fraction.
        probe.config.guard.check_time_step = true;
        probe.config.guard.max_dt_fraction = 1.0;
        let mut w = probe.build().expect("a valid scene builds");
        match w.run(300) {
            Ok(()) => prop_assert!(finite(&w)),
            Err(Error::Unstable { .. }) => prop_assert!(finite(&w)),
            Err(e) => prop_assert!(false, "unexpected error {}", e),
        }
    }
}
