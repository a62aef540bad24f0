//! The core's contracts: determinism (seeds, skins, threads, SIMD paths, fused runs), the skips,
//! memory, and a statics check of the grain stress.

mod common;
use common::frictional;
use common::gas_box;
use grainlab::Vec3;
use grainlab::sim::{Material, World, WorldConfig};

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

#[test]
fn golden_scene_hash_is_stable() {
    let h = grainlab::scene::silo::golden_hash(3000).unwrap();
    assert_eq!(h, grainlab::scene::silo::GOLDEN_3000, "golden hash changed: {h:#018x}");
}

/// The bench's workload on the 2,000-grain packing ends in the state the browser suite checks
/// (web-tests): the browser's timing runs the native bench's steps.
#[test]
fn bench_workload_hash_is_stable() {
    use grainlab::scene::silo::{BENCH_2000_HASH, BENCH_STEPS, bench_world};
    let mut w = bench_world(include_str!("../data/packings/silo-2000.txt")).unwrap();
    w.run(BENCH_STEPS).unwrap();
    let h = w.state_hash();
    assert_eq!(h, BENCH_2000_HASH, "bench workload hash changed: {h:#018x}");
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

/// The memory target: at most 400 bytes per grain, contact lists and rebuild scratch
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
    let m = Material {
        youngs_modulus: 1e7,
        poisson_ratio: 0.3,
        density: rho,
        restitution: 0.3,
        friction: 0.5,
        shear_strength: None,
        rolling_friction: 0.0,
    };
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
    let g = grainlab::sim::STANDARD_GRAVITY;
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
