//! The rigid body (intruder) in the core: Newton's third law to the bit, the intruder's friction
//! acting on the tangential part only, frictionless drag from normal forces alone, the same bits
//! on any thread count, the energy ledger booking the body's work, and the history of its
//! contacts carried across rebuilds.

use grainlab::scene::packing::parse_packing;
use grainlab::scene::silo::SiloParams;
use grainlab::sim::{Body, Motion, Shape, Skips, World, WorldConfig};
use grainlab::{Real, Vec3};

/// The 500-grain settled packing (20 × 20 mm box, about 9 mm deep) with a cylinder of radius 2 mm
/// across z, its axis 4.5 mm above the floor, grains inside it removed, dragged along +x at `speed` from the first step.
fn bed_with_rod(mu: Real, mu_i: Real, speed: Real, threads: usize) -> World {
    bed_with_rod_skips(mu, mu_i, speed, threads, Skips::default())
}

fn bed_with_rod_skips(mu: Real, mu_i: Real, speed: Real, threads: usize, skips: Skips) -> World {
    let grains = parse_packing(include_str!("data/packing-500.txt")).unwrap();
    // The step these tests' step counts were chosen at.
    let mut params = SiloParams { dt: Some(4e-6), ..SiloParams::default() };
    params.material.friction = mu;
    params.wall_friction = mu;
    params.threads = threads;
    let mut body = Body::new(
        Shape::Cylinder { radius: 2e-3 },
        Vec3::new(0.006, 0.0045, 0.01),
        Motion { velocity: Vec3::new(speed, 0.0, 0.0), ramp: 0.0, start: 0.0 },
        mu_i,
    );
    body.material = Some(0);
    let kept: Vec<(Vec3, Real)> = grains.into_iter().filter(|(x, r)| body.gap(*x, *r) >= 0.0).collect();
    let mut config: WorldConfig = params.config();
    config.record_forces = true;
    config.skips = skips;
    let mut w = params.world_from_packing_with(&kept, config).unwrap();
    w.add_body(body).unwrap();
    w
}

/// The force on the body is exactly minus the sum of its contacts' forces on the grains, added in
/// list order, at every step.
#[test]
fn body_force_is_minus_its_contact_forces_to_the_bit() {
    let mut w = bed_with_rod(0.5, 0.3, 0.2, 1);
    // The grains fall onto the rod and it pushes into them (1.6 mm of travel).
    w.run(2000).unwrap();
    let mut most = 0;
    for _ in 0..400 {
        w.step().unwrap();
        let bp = w.body_pairs();
        let mut sum = Vec3::ZERO;
        for k in 0..bp.len() {
            sum += bp.force[k];
        }
        let f = w.bodies()[0].force;
        assert!(f.x == -sum.x && f.y == -sum.y && f.z == -sum.z, "body {f} vs −Σ {}", -sum);
        most = most.max(w.stats().body_contacts);
    }
    assert!(most > 10, "{most} body contacts at most");
}

/// Without any friction the drag comes from normal forces alone: it resists the motion, and each
/// contact force lies along its normal.
#[test]
fn frictionless_drag_is_positive_and_normal() {
    let mut w = bed_with_rod(0.0, 0.0, 0.2, 1);
    w.run(2000).unwrap();
    let mut drag = 0.0;
    for _ in 0..400 {
        w.step().unwrap();
        drag += -w.bodies()[0].force.x;
        let b = &w.bodies()[0];
        assert_eq!(b.tangential_force_sum, 0.0);
        let p = w.particles();
        let bp = w.body_pairs();
        for k in 0..bp.len() {
            let f = bp.force[k];
            if f != Vec3::ZERO {
                let d = p.x[bp.second[k] as usize] - b.position;
                let n = Vec3::new(d.x, d.y, 0.0).normalize();
                assert!(f.cross(n).length() <= 1e-12 * f.length(), "contact {k}: force {f} off its normal {n}");
            }
        }
    }
    assert!(drag > 0.0, "mean drag {:.3e} N resists the motion", drag / 400.0);
}

/// The intruder's friction changes the tangential part of its contacts only: from one state, a
/// step with μ_i = 0.5 and one with μ_i = 0 give the same normal forces on every body contact and
/// the same grain–grain and grain–wall contact forces, and different tangential forces.
#[test]
fn intruder_friction_changes_only_the_tangential_part() {
    let mut a = bed_with_rod(0.5, 0.5, 0.2, 1);
    a.run(2000).unwrap();
    let mut b = a.clone();
    b.set_body_friction(0, 0.0).unwrap();
    a.step().unwrap();
    b.step().unwrap();
    let (pa, pb) = (a.body_pairs(), b.body_pairs());
    assert_eq!(pa.normal.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), pb.normal.iter().map(|x| x.to_bits()).collect::<Vec<_>>());
    assert_eq!(a.pairs().force, b.pairs().force, "grain–grain forces");
    assert_eq!(a.wall_pairs().force, b.wall_pairs().force, "grain–wall forces");
    let differ = (0..pa.len()).filter(|&k| pa.force[k] != pb.force[k]).count();
    assert!(differ > 5, "{differ} body contacts changed their tangential force");
    assert_eq!(b.bodies()[0].tangential_force_sum, 0.0);
    assert!(a.bodies()[0].tangential_force_sum > 0.0);
}

/// The body's contacts add after each grain's pairs and walls on one thread: the same bits on one
/// and two threads, and with the lists rebuilt every step (their histories carried across).
#[test]
fn body_results_do_not_depend_on_threads_or_rebuilds() {
    let run = |threads: usize, skips: Skips| {
        let mut w = bed_with_rod_skips(0.5, 0.5, 0.2, threads, skips);
        w.run(2500).unwrap();
        assert!(w.stats().body_contacts > 10, "{} body contacts", w.stats().body_contacts);
        let f = w.bodies()[0].force;
        (w.state_hash(), [f.x, f.y, f.z].map(f64::to_bits), w.stats().rebuilds > 100)
    };
    let one = run(1, Skips::default());
    assert_eq!(run(2, Skips::default()).0, one.0);
    assert_eq!(run(2, Skips::default()).1, one.1);
    let every = run(1, Skips { rebuild_on_skin: false, ..Skips::default() });
    assert!(every.2 && !one.2, "rebuilt every step");
    assert_eq!((every.0, every.1), (one.0, one.1), "the same trajectory with rebuilds every step");
}

/// The energy ledger books the body's work: with the rod pushing through the bed, the books close
/// within 1e-3 of the work of gravity, walls and body, and the body does positive work.
#[test]
fn energy_books_close_with_the_body_doing_work() {
    let mut w = bed_with_rod(0.5, 0.5, 0.05, 1);
    w.set_energy_ledger(true);
    w.run(1500).unwrap();
    let b = w.energy_balance().unwrap();
    assert!(b.body_work > 0.0, "{b:?}");
    assert!(b.relative_residual() < 1e-3, "residual {:.2e} of the work done: {b:?}", b.relative_residual());
}
