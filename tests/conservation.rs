//! Conservation laws: energy without dissipation, momentum without external forces.

mod common;
use common::{gas_box, total_energy};
use grainlab::Vec3;
use grainlab::sim::{Material, STANDARD_GRAVITY, World, WorldConfig};

fn elastic_frictionless() -> Material {
    Material { restitution: 1.0, friction: 0.0, ..Default::default() }
}

/// A dense box of 1,000 grains, no damping, μ = 0: total energy drifts < 1e-6 relative over 1e5 steps.
#[test]
fn energy_is_conserved_without_dissipation_in_a_dense_box() {
    let config = WorldConfig { dt: 1e-6, gravity: Vec3::new(0.0, -STANDARD_GRAVITY, 0.0), ..Default::default() };
    let mut w = gas_box(10, 1e-3, 2.05e-3, 0.3, 0.0, elastic_frictionless(), config, 7).build().unwrap();
    let e0 = total_energy(&w);
    let (mut worst, mut contacts): (f64, usize) = (0.0, 0);
    for k in 0..100_000 {
        w.step().unwrap();
        if k % 100 == 0 {
            worst = worst.max(((total_energy(&w) - e0) / e0).abs());
            contacts = contacts.max(w.stats().contacts);
        }
    }
    let end = ((total_energy(&w) - e0) / e0).abs();
    // The box is dense: hundreds of grains touch at once, so the Hertz springs do store energy.
    assert!(contacts > 300 && w.stats().rebuilds > 1, "{contacts} contacts, {} rebuilds", w.stats().rebuilds);
    eprintln!("energy drift {end:.3e} after 1e5 steps, largest excursion {worst:.3e}");
    assert!(end < 1e-6, "energy drift {end:.3e} after 1e5 steps (largest excursion {worst:.3e})");
}

/// Frictional, damped grains colliding with no walls or gravity: linear and angular momentum are
/// conserved to round-off.
#[test]
fn momentum_is_conserved_without_walls_or_gravity() {
    let m = Material { restitution: 0.5, friction: 0.5, ..Default::default() };
    let config = WorldConfig { dt: 2e-6, gravity: Vec3::ZERO, ..Default::default() };
    let mut b = gas_box(6, 1e-3, 2.1e-3, 0.5, 200.0, m, config, 11);
    b.walls.clear();
    let mut w: World = b.build().unwrap();
    let p0 = w.particles().momentum();
    let l0 = w.particles().angular_momentum();
    let scale_p: f64 = (0..w.particles().len()).map(|i| w.particles().v[i].length() * w.particles().mass(i)).sum();
    let scale_l: f64 = (0..w.particles().len())
        .map(|i| {
            let p = w.particles();
            p.x[i].cross(p.v[i]).length() * p.mass(i) + p.omega[i].length() / p.inv_inertia[i]
        })
        .sum();
    let mut touched = 0;
    for _ in 0..5_000 {
        w.step().unwrap();
        touched += w.stats().contacts;
    }
    assert!(touched > 1000, "the grains should collide ({touched} contact-steps)");
    let dp = (w.particles().momentum() - p0).length() / scale_p;
    let dl = (w.particles().angular_momentum() - l0).length() / scale_l;
    eprintln!("momentum change {dp:.3e}, angular momentum change {dl:.3e} (relative)");
    assert!(dp < 1e-13, "linear momentum changed by {dp:.3e} relative");
    assert!(dl < 1e-12, "angular momentum changed by {dl:.3e} relative");
}
