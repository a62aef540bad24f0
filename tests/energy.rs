//! Energy bookkeeping: the work done on the grains by gravity and the moving walls equals
//! the change of their kinetic and elastic energy plus what the contact law dissipated (normal and
//! tangential dashpots, Coulomb slip, history rotation, rolling resistance), each booked by the
//! world's energy ledger.
//!
//! The ledger books every contact force against the velocities of the two half-kicks that apply
//! it, so what it cannot explain is the integrator's own error on the conservative Hertz spring.
//! Mindlin's k_t = 8 G* a is not a potential: its springs gain energy as the overlap grows at fixed
//! δ_t. The ledger reports that source term apart (`stiffness_work`); it is zero without friction.

use grainlab::Vec3;
use grainlab::scene::SceneParams;
use grainlab::scene::silo::{Silo, SiloParams};
use grainlab::sim::{HistoryRotation, Material, Particles, TangentialStiffness, Wall, World, WorldConfig};

fn silo_books(count: &str, friction: &str) -> (grainlab::sim::EnergyBalance, grainlab::sim::EnergyLedger) {
    silo_books_with(count, friction, &[])
}

fn silo_books_with(count: &str, friction: &str, extra: &[(&str, &str)]) -> (grainlab::sim::EnergyBalance, grainlab::sim::EnergyLedger) {
    let mut p = SiloParams::default();
    // The walls slide 4 × faster than the default: the books must close at any speed.
    // At the step the tolerance was set for: the books' residual is the integrator's error on the
    // Hertz spring, which grows as dt² (at the silo's default step, 0.25 of the critical one, its
    // worst moment in the frictionless run is 2.3e-2 of the work in).
    p.set_all([("count", count), ("samples", "4"), ("friction", friction), ("wall_friction", friction), ("mobilize_speed", "0.02")])
        .unwrap();
    p.set_all([("dt", "4e-6")].into_iter().chain(extra.iter().copied())).unwrap();
    let mut s = Silo::new(p).unwrap();
    s.world.set_energy_ledger(true);
    let mut worst: f64 = 0.0;
    s.run(2000, &mut |s: &Silo| {
        // The books must close at every moment, not only at the end.
        worst = worst.max(s.world.energy_balance().unwrap().relative_residual());
    })
    .unwrap();
    let b = s.world.energy_balance().unwrap();
    let l = s.world.energy_ledger().unwrap().clone();
    eprintln!("{count} grains, μ = {friction}: {b:?}\n  worst relative residual during the run {worst:.2e}");
    eprintln!(
        "  normal dashpot {:.3e} J, tangential dashpot {:.3e} J, slip {:.3e} J, rotation {:.3e} J, stiffness work {:.3e} J, \
         rolling dashpot {:.3e} J, rolling at the cap {:.3e} J",
        l.normal_damping, l.tangential_damping, l.slip, l.rotation, l.stiffness_work, l.rolling_damping, l.rolling_slip
    );
    assert!(worst < 1e-3, "worst relative residual {worst:.2e} during the run");
    (b, l)
}

/// Pour, settle, slide the walls up by 1 d (the walls do work), measure: the default silo protocol.
#[test]
fn silo_energy_books_close_within_1e_3() {
    let (b, l) = silo_books("500", "0.5");
    assert!(b.relative_residual() < 1e-3, "residual {:.2e} of the work of gravity and walls", b.relative_residual());
    assert!(b.wall_work > 0.0, "the sliding walls drag the grains up: {:.3e} J", b.wall_work);
    assert!(l.normal_damping > 0.0 && l.tangential_damping > 0.0 && l.slip > 0.0, "{l:?}");
    // The pour's energy (gravity + the grains' entry speed) is all but gone at the end.
    assert!(b.dissipated > 0.95 * (b.gravity_work + l.kinetic_in + b.wall_work + b.stiffness_work), "{b:?}");
}

#[test]
fn frictionless_silo_books_close_without_spring_terms() {
    let (b, l) = silo_books("300", "0");
    assert!(b.relative_residual() < 1e-3);
    assert_eq!((l.tangential_damping, l.slip, l.rotation, l.stiffness_work, l.tangential_elastic), (0.0, 0.0, 0.0, 0.0, 0.0));
}

/// With rolling resistance between the grains and against the walls the books still close: the
/// rolling dashpot and the rolling cap only take energy out (EPSD), and CDT's torque, always at the
/// cap, stores none.
#[test]
fn silo_books_close_with_rolling_resistance() {
    let rolling = [("rolling_friction", "0.2"), ("wall_rolling_friction", "0.1")];
    let (b, l) = silo_books_with("500", "0.5", &rolling);
    assert!(b.relative_residual() < 1e-3, "EPSD: residual {:.2e}", b.relative_residual());
    assert!(l.rolling_damping > 0.0 && l.rolling_slip > 0.0, "EPSD: {l:?}");
    let cdt = [rolling[0], rolling[1], ("rolling_model", "cdt")];
    let (b, l) = silo_books_with("500", "0.5", &cdt);
    assert!(b.relative_residual() < 1e-3, "CDT: residual {:.2e}", b.relative_residual());
    assert!(l.rolling_slip > 0.0 && l.rolling_damping == 0.0 && l.rolling_elastic == 0.0, "CDT: {l:?}");
}

fn bounce(friction: f64, constant_kt: Option<f64>) -> World {
    let m = Material {
        youngs_modulus: 1e7,
        poisson_ratio: 0.3,
        density: 2500.0,
        restitution: 0.5,
        friction,
        shear_strength: None,
        rolling_friction: 0.0,
    };
    let mut p = Particles::default();
    // Oblique, spinning, 1 µm above the floor.
    p.push(Vec3::new(0.0, 1.001e-3, 0.0), Vec3::new(0.5, -1.0, 0.0), Vec3::new(0.0, 0.0, 300.0), 1e-3, 2500.0, 0);
    let mut cfg = WorldConfig { dt: 4e-6, skin: Some(2e-4), ..Default::default() };
    if let Some(k) = constant_kt {
        cfg.model.tangential_stiffness = TangentialStiffness::Constant(k);
        cfg.model.history_rotation = HistoryRotation::ProjectRescale;
    }
    let mut w = World::new(cfg, vec![m], p, vec![Wall::new("floor", Vec3::ZERO, Vec3::Y, friction)]).unwrap();
    w.set_energy_ledger(true);
    w.run(200).unwrap();
    assert!(w.particles().v[0].y > 0.0 && w.particles().x[0].y > 1.01e-3, "rebounded and clear of the floor");
    w
}

#[test]
fn one_bounce_books_close_and_the_normal_dashpot_takes_the_lost_normal_energy() {
    // Frictionless: the dashpot takes what the rebound lost, ½ m (v_in² − v_out²) plus gravity's work.
    let w = bounce(0.0, None);
    let b = w.energy_balance().unwrap();
    let l = w.energy_ledger().unwrap();
    let lost = -b.kinetic_change + b.gravity_work;
    assert!((l.normal_damping / lost - 1.0).abs() < 1e-3, "dashpot {:.6e} J against {:.6e} J", l.normal_damping, lost);
    for (name, w) in [("Mindlin", bounce(0.5, None)), ("constant k_t", bounce(0.5, Some(2000.0)))] {
        let b = w.energy_balance().unwrap();
        let l = w.energy_ledger().unwrap();
        let scale = -b.kinetic_change;
        eprintln!("{name}: {b:?}\n  stiffness work {:.2e} of the energy lost", l.stiffness_work / scale);
        assert!(b.residual.abs() < 1e-3 * scale, "{name}: residual {:.2e} of the kinetic energy lost", b.residual / scale);
        assert!(l.slip > 0.0 && l.tangential_damping > 0.0, "{name}: {l:?}");
    }
    // With a constant k_t only the spring dropped as the contact opens counts, and it is a loss.
    let l = bounce(0.5, Some(2000.0)).energy_ledger().unwrap().clone();
    assert!(l.stiffness_work <= 0.0, "{l:?}");
}
