//! The LAMMPS bridge against LAMMPS itself (Debian's `lammps` package, which the test command
//! installs): `grainlab export lammps` writes the silo from the repository's settled 2,000-grain
//! packing, LAMMPS steps it, and its per-grain forces after the first step must be grainlab's to
//! 1e-6 (the same model gives the same forces; what differs is rounding, and the data file's
//! 17-digit reals).
#![cfg(all(feature = "cli", not(target_arch = "wasm32")))]

mod common;
use common::scratch;

use grainlab::lammps::read_dump;
use grainlab::math::Vec3;
use grainlab::scene::SceneParams;
use grainlab::scene::packing::parse_packing;
use grainlab::scene::silo::SiloParams;
use std::process::Command;

/// The repository's settled 2,000-grain silo packing (y up).
const PACKING: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data/packings/silo-2000.txt");

/// Exports the packing's silo to a scratch folder `name`, runs LAMMPS on it for `steps` steps,
/// dumping every `dump_every`, and returns the folder.
fn export_and_run(name: &str, steps: u64, dump_every: u64) -> std::path::PathBuf {
    let dir = scratch(name);
    let (steps, dump_every) = (steps.to_string(), dump_every.to_string());
    let out = Command::new(env!("CARGO_BIN_EXE_grainlab"))
        .args([
            "export",
            "lammps",
            "silo",
            "--packing",
            PACKING,
            "--set",
            "dt=4e-6",
            "--steps",
            &steps,
            "--dump-every",
            &dump_every,
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let lmp = Command::new("lmp").args(["-in", "in.grainlab", "-log", "log.lammps", "-screen", "none"]).current_dir(&dir).output();
    let lmp = lmp.expect("LAMMPS runs (`lmp`, Debian's lammps package: the test command installs it)");
    assert!(lmp.status.success(), "LAMMPS failed: {}", std::fs::read_to_string(dir.join("log.lammps")).unwrap_or_default());
    dir
}

/// grainlab's world of the same packing, as `run silo --packing --set dt=4e-6` sets it up (the
/// step of the anchors' decks and of docs/lammps.md's figures).
fn grainlab_world() -> grainlab::sim::World {
    let grains = parse_packing(&std::fs::read_to_string(PACKING).unwrap()).unwrap();
    let p = SiloParams { count: grains.len() as u64, dt: Some(4e-6), ..SiloParams::default() };
    p.world_from_packing(&grains).unwrap()
}

/// The torque on each grain (by id − 1) in LAMMPS's dump of step `step` in `dir`.
fn lammps_torques(dir: &std::path::Path, step: u64) -> Vec<Vec3> {
    let name = format!("grains.{step}.txt");
    let dump = read_dump(&std::fs::read_to_string(dir.join("dump").join(&name)).unwrap(), &name).unwrap();
    let d = &dump[0];
    let (id, t) = (d.column("id").unwrap(), [d.column("tqx").unwrap(), d.column("tqy").unwrap(), d.column("tqz").unwrap()]);
    let mut out = vec![Vec3::ZERO; d.rows.len()];
    for row in &d.rows {
        out[row[id] as usize - 1] = Vec3::new(row[t[0]], row[t[1]], row[t[2]]);
    }
    out
}

/// The rolling resistance exported as LAMMPS's `rolling sds` (constant k_roll and gamma_roll,
/// grainlab's `rolling_stiffness` and `rolling_damping`): the settled packing, frictionless (so
/// that the rolling stage makes every torque) and set spinning (up to 0.1 rad/s about each axis,
/// per grain at random), stepped by both codes at dt = 4e-6 s: the torques of the first two steps agree to 1e-6,
/// and so the rolling velocity, spring, dashpot, cap and their torque R* n × f_r.
///
/// Two differences of the models show outside those steps, and are left out of the comparison:
/// at the set-up (zero histories) LAMMPS drops a capped f_r whose history is zero where grainlab
/// caps it (3e-4 of the largest torque, two grains here); and once a contact opens under its
/// dashpot (f_n < 0, from the third step here, as the frictionless packing falls), LAMMPS caps
/// f_r at μ_r |f_n| where grainlab, as for its Coulomb cap, allows none. With friction, the
/// tangential torques of the codes differ by O(δ/R) (the arms: see src/lammps/deck.rs), which would
/// mask the rolling stage's agreement.
#[test]
fn lammps_gives_grainlabs_rolling_torques() {
    use grainlab::lammps::{ExportRun, SiloRun, export_silo};
    let sets = [
        "dt=4e-6",
        "friction=0",
        "wall_friction=0",
        "rolling_friction=0.2",
        "wall_rolling_friction=0.2",
        "rolling_stiffness=200",
        "rolling_damping=1e-3",
    ];
    let grains = parse_packing(&std::fs::read_to_string(PACKING).unwrap()).unwrap();
    let mut p = SiloParams { count: grains.len() as u64, ..SiloParams::default() };
    p.set_all(sets.iter().map(|kv| kv.split_once('=').unwrap())).unwrap();
    let mut world = p.world_from_packing(&grains).unwrap();
    let mut rng = grainlab::rng::Rng::new(7);
    let n = world.particles().len();
    let spins: Vec<Vec3> = (0..n).map(|_| 0.2 * Vec3::new(rng.uniform() - 0.5, rng.uniform() - 0.5, rng.uniform() - 0.5)).collect();
    world.set_grain_motion(&vec![Vec3::ZERO; n], &spins).unwrap();
    assert!(world.rolling_active() && !world.tangential_active());
    // The default rolling spring and dashpot (the contact's tangential ones) have no counterpart
    // in rolling sds: refused, naming the key.
    let mut q = p.clone();
    q.set("rolling_stiffness", "tangential").unwrap();
    let refused = export_silo(&q, &q.world_from_packing(&grains).unwrap(), &SiloRun::Steps(ExportRun { steps: 2, dump_every: 1 }));
    let e = refused.err().expect("refused").to_string();
    assert!(e.contains("rolling_stiffness") && e.contains("tangential") && e.contains("k_roll"), "{e}");
    let dir = scratch("rolling");
    std::fs::create_dir_all(dir.join("dump")).unwrap();
    let deck = export_silo(&p, &world, &SiloRun::Steps(ExportRun { steps: 2, dump_every: 1 })).unwrap();
    assert!(deck.deck.contains("rolling sds"), "the deck exports the rolling resistance");
    std::fs::write(dir.join("in.grainlab"), &deck.deck).unwrap();
    std::fs::write(dir.join("grains.data"), &deck.data).unwrap();
    let lmp = Command::new("lmp").args(["-in", "in.grainlab", "-log", "log.lammps", "-screen", "none"]).current_dir(&dir).output();
    let lmp = lmp.expect("LAMMPS runs (`lmp`, Debian's lammps package: the test command installs it)");
    assert!(lmp.status.success(), "LAMMPS failed: {}", std::fs::read_to_string(dir.join("log.lammps")).unwrap_or_default());
    for step in 1..=2 {
        world.step().unwrap();
        let l = lammps_torques(&dir, step);
        let g: Vec<Vec3> = world.particles().torque.iter().map(|t| t.get()).collect();
        let typical = g.iter().map(|t| t.length()).fold(0.0, f64::max);
        let (mut worst, mut turned) = (0.0f64, 0);
        for i in 0..n {
            worst = worst.max((g[i] - l[i]).length() / g[i].length().max(1e-3 * typical));
            turned += (g[i].length() > 1e-3 * typical) as usize;
        }
        println!(
            "rolling torques of step {step}, LAMMPS against grainlab: {worst:.2e} relative, {turned} grains (largest {typical:.3e} N m)"
        );
        assert!(turned > 1900, "step {step}: the rolling stage turns nearly every grain: {turned}");
        assert!(worst < 1e-6, "step {step}: rolling torques differ by {worst:.3e} relative");
    }
}

#[test]
fn lammps_gives_grainlabs_forces_after_the_first_step() {
    let dir = export_and_run("first-step", 1, 1);
    let dump = read_dump(&std::fs::read_to_string(dir.join("dump/grains.1.txt")).unwrap(), "grains.1.txt").unwrap();
    let d = &dump[0];
    assert_eq!(d.step, 1);

    // grainlab: the same packing, one step.
    let mut world = grainlab_world();
    world.step().unwrap();
    let g = &world.particles();
    assert_eq!(d.rows.len(), g.len());

    let col = |n: &str| d.column(n).unwrap();
    let (id, mass) = (col("id"), col("mass"));
    let (x, v, w, f) = (
        [col("x"), col("y"), col("z")],
        [col("vx"), col("vy"), col("vz")],
        [col("omegax"), col("omegay"), col("omegaz")],
        [col("fx"), col("fy"), col("fz")],
    );
    let gravity = grainlab::sim::STANDARD_GRAVITY;
    let (mut worst_f, mut worst_x, mut worst_v) = (0.0f64, 0.0f64, 0.0f64);
    let mut spinning = 0;
    for row in &d.rows {
        let i = row[id] as usize - 1;
        let at = |c: [usize; 3]| Vec3::new(row[c[0]], row[c[1]], row[c[2]]);
        // LAMMPS's f includes gravity; grainlab's force is the contacts' alone.
        let contact = at(f) + Vec3::new(0.0, row[mass] * gravity, 0.0);
        let weight = row[mass] * gravity;
        let scale = g.force[i].get().length().max(1e-3 * weight);
        worst_f = worst_f.max((contact - g.force[i].get()).length() / scale);
        worst_x = worst_x.max((at(x) - g.x[i]).length() / g.radius[i]);
        worst_v = worst_v.max((at(v) - g.v[i]).length() / g.v[i].length().max(1e-12));
        if at(w).length() > 0.0 {
            spinning += 1;
        }
    }
    println!(
        "LAMMPS against grainlab after one step: force {worst_f:.2e}, position/R {worst_x:.2e}, velocity {worst_v:.2e}, spinning grains {spinning}"
    );
    assert!(worst_f < 1e-6, "per-grain contact force differs by {worst_f:.3e} relative");
    assert!(worst_x < 1e-12, "positions differ by {worst_x:.3e} R");
    assert!(worst_v < 1e-6, "velocities differ by {worst_v:.3e} relative");
    assert!(spinning > 1000, "the tangential forces of the first step spin the grains in both codes");
}

/// The profile as `run silo` measures it, from the world after each of `samples` runs of `every` steps.
fn grainlab_profile(world: &mut grainlab::sim::World, samples: usize, every: u64, slab: f64) -> grainlab::analysis::profile::Profile {
    use grainlab::analysis::profile::ProfileAccumulator;
    use grainlab::sim::BoxWalls;
    world.set_record_forces(true);
    let mut acc = ProfileAccumulator::new(slab);
    for _ in 0..samples {
        world.run(every).unwrap();
        acc.add(world, &BoxWalls::OPEN_BOX);
    }
    acc.profile().unwrap()
}

/// The largest difference of σ_yy between LAMMPS's profile `a` and grainlab's `b`, slab by slab
/// under the free surface, as a fraction of grainlab's deepest slab's (each slab printed, with
/// σ_xx, σ_zz and the walls' σ_rr beside it).
fn sigma_yy_difference(a: &grainlab::analysis::profile::Profile, b: &grainlab::analysis::profile::Profile) -> f64 {
    let under = |pr: &grainlab::analysis::profile::Profile| pr.slabs.iter().filter(|s| s.y_hi <= pr.surface).cloned().collect::<Vec<_>>();
    let (a, b) = (under(a), under(b));
    assert_eq!(a.len(), b.len(), "the same slabs under the free surface");
    let scale = b.iter().map(|s| s.sigma_yy()).fold(0.0, f64::max);
    let mut worst = 0.0f64;
    for (sa, sb) in a.iter().zip(&b) {
        let d = (sa.sigma_yy() - sb.sigma_yy()).abs() / scale;
        println!(
            "depth {:5.1} mm: σ_yy LAMMPS {:8.3} Pa, grainlab {:8.3} Pa ({:+.2e} of the deepest); σ_xx {:7.2} / {:7.2}, σ_zz {:7.2} / {:7.2}, wall σ_rr {:7.2} / {:7.2} Pa",
            sb.depth * 1e3,
            sa.sigma_yy(),
            sb.sigma_yy(),
            d,
            sa.sigma.x_axis.x,
            sb.sigma.x_axis.x,
            sa.sigma.z_axis.z,
            sb.sigma.z_axis.z,
            sa.wall_sigma_rr,
            sb.wall_sigma_rr
        );
        worst = worst.max(d);
    }
    worst
}

/// 2,000 steps from the same packing in both codes, the stress profile sampled every 250 steps:
/// grainlab's analysis of LAMMPS's dumped contact forces (`import lammps`) against grainlab's own
/// run, slab by slab within 2 % of the deepest slab's σ_yy, and K within 2 %. The dumps also close
/// per grain: LAMMPS's pair and wall contact forces read back, plus gravity, are its total force
/// (to the dashpots' re-evaluation, see below).
#[test]
fn lammps_and_grainlab_give_the_same_stress_profile_after_2000_steps() {
    let dir = export_and_run("2000-steps", 2000, 250);
    let dumps: Vec<_> = (1..=8).map(|k| dir.join(format!("dump/grains.{}.txt", 250 * k))).collect();
    let snapshots = grainlab::cli::lammps::read_snapshots(&dumps).unwrap();

    // The dumps close: Σ contact forces + m g = LAMMPS's total force on each grain.
    let mut params = SiloParams::default();
    let last = snapshots.last().unwrap();
    let world = grainlab::lammps::snapshot_world(&mut params, last).unwrap();
    let mut sum = vec![Vec3::ZERO; world.particles().len()];
    grainlab::analysis::stress::for_each_contact(&world, |b| {
        sum[b.grain] += b.force;
        if let Some(j) = b.other {
            sum[j] -= b.force;
        }
    });
    let g = &last.grains;
    let (id, mass, f) =
        (g.column("id").unwrap(), g.column("mass").unwrap(), [g.column("fx").unwrap(), g.column("fy").unwrap(), g.column("fz").unwrap()]);
    let mut worst = 0.0f64;
    for row in &g.rows {
        let i = row[id] as usize - 1;
        let weight = row[mass] * grainlab::sim::STANDARD_GRAVITY;
        let total = Vec3::new(row[f[0]], row[f[1]] + weight, row[f[2]]);
        worst = worst.max((total - sum[i]).length() / weight);
    }
    println!("dumped contact forces against LAMMPS's total force: {worst:.2e} of the weight");
    // Not to rounding: LAMMPS's `compute pair/local` re-evaluates each contact with the
    // end-of-step velocities, while the step's force used the half-step ones (velocity Verlet),
    // so the dashpots differ by γ ½Δt a. Measured 1.1e-3 of the weight on this packing.
    assert!(worst < 5e-3, "the dumped contacts do not add up to LAMMPS's force: {worst:.3e} of a grain's weight");

    let mut params = SiloParams::default();
    let lammps = grainlab::lammps::measure_snapshots(&mut params, &snapshots).unwrap().0.profile;
    let ours = grainlab_profile(&mut grainlab_world(), 8, 250, params.slab);

    let worst = sigma_yy_difference(&lammps, &ours);
    assert!(worst < 0.02, "σ_yy differs by {worst:.3e} of the deepest slab's");
    let (ja, jb) = (grainlab::analysis::janssen::analyse(&lammps), grainlab::analysis::janssen::analyse(&ours));
    println!("K: LAMMPS {:.4}, grainlab {:.4}", ja.k, jb.k);
    assert!((ja.k / jb.k - 1.0).abs() < 0.02, "K differs: LAMMPS {}, grainlab {}", ja.k, jb.k);
    // This unmobilised bed (its walls never slid) has not saturated: its y0 is longer than the
    // column, so neither code's profile determines the fit, and both say so. The least-squares
    // curves behind that verdict are the same: the same points give the same fit.
    for (code, j) in [("LAMMPS", &ja), ("grainlab", &jb)] {
        let why = j.fit.as_ref().expect_err("an unmobilised 38 mm column does not determine y0");
        assert!(why.contains("has not saturated"), "{code}: {why}");
    }
    use grainlab::analysis::janssen::{fit, profile_points};
    let (fa, fb) = (fit(&profile_points(&lammps), 0.0).unwrap(), fit(&profile_points(&ours), 0.0).unwrap());
    println!(
        "least-squares curve (not determined): LAMMPS y0 = {:.2} mm, σ0 = {:.1} Pa; grainlab y0 = {:.2} mm, σ0 = {:.1} Pa",
        fa.y0 * 1e3,
        fa.sigma0,
        fb.y0 * 1e3,
        fb.sigma0
    );
    assert!((fa.y0 / fb.y0 - 1.0).abs() < 0.02 && (fa.sigma0 / fb.sigma0 - 1.0).abs() < 0.02, "the Janssen fits differ by more than 2 %");
}

/// A small drag bed (400 grains in a 30 × 10 mm box) with a 4 mm intruder 5 mm deep, moving at
/// 0.05 m/s, as the restart tests use.
fn drag_params(shape: &str, sample_every: u64) -> grainlab::scene::drag::DragParams {
    let mut p = grainlab::scene::drag::DragParams::default();
    let every = sample_every.to_string();
    p.set_all(common::SMALL_DRAG.into_iter().chain([("intruder_shape", shape), ("drag_distance", "0.004"), ("sample_every", &every)]))
        .unwrap();
    p
}

/// Runs LAMMPS on the deck in `dir`.
fn lammps_in(dir: &std::path::Path) {
    let lmp = Command::new("lmp").args(["-in", "in.grainlab", "-log", "log.lammps", "-screen", "none"]).current_dir(dir).output();
    let lmp = lmp.expect("LAMMPS runs (`lmp`, Debian's lammps package: the test command installs it)");
    assert!(lmp.status.success(), "LAMMPS failed: {}", std::fs::read_to_string(dir.join("log.lammps")).unwrap_or_default());
}

/// The exported drag in LAMMPS against grainlab from the same state (the bed settled around the
/// intruder, springs cleared, as the data file carries them): after the first step each grain's
/// contact force and the force on the intruder agree to 1e-6 for the sphere, whose Hertz radius
/// is the same in both codes; for the cylinder, the grains away from it agree to 1e-6 and those
/// touching it differ by LAMMPS's Hertz radius, r 2R/(r + 2R) against grainlab's √(r · rR/(r+R))
/// (the deck says so). Over the next 2,000 steps the force on the intruder stays within 2 % of
/// the largest the grainlab run sees.
#[test]
fn lammps_drags_the_exported_intruder_with_grainlabs_forces() {
    use grainlab::cli::lammps::write_deck;
    use grainlab::lammps::{ExportRun, export_drag, read_rod_force};
    use grainlab::scene::drag::Drag;
    use grainlab::scene::silo::{Phase, Silo};
    let mut bed = Silo::new(drag_params("sphere", 1).bed).unwrap();
    while bed.phase() != Phase::Done {
        bed.advance(1000).unwrap();
    }
    for shape in ["sphere", "cylinder"] {
        // The springs cleared as the rod goes in too, so that the grains settle onto it (with
        // their springs kept, the bed can arch over the small sphere's hole) and the first
        // steps compare many contacts with the intruder.
        let prepared = |every: u64| {
            let mut d = Drag::from_bed(drag_params(shape, every), bed.clone()).unwrap();
            d.clear_contact_history().unwrap();
            d.prepare().unwrap();
            d.clear_contact_history().unwrap();
            d
        };
        // The bed brought to rest, everything dumped at the set-up and after one step: from rest,
        // LAMMPS's arms of ω × r (the radii) and grainlab's (the distances to the contact plane)
        // give the same slip.
        let mut d = prepared(1);
        d.quench().unwrap();
        let dir = scratch(&format!("drag-{shape}-1"));
        write_deck(&dir, &export_drag(&d.params, d.current_world(), &ExportRun { steps: 1, dump_every: 1 }).unwrap()).unwrap();
        lammps_in(&dir);
        let mut world = d.current_world().clone();
        world.set_record_forces(true);
        let r_body = world.bodies()[0].shape.radius();
        for step in [0, 1] {
            if step == 1 {
                world.step().unwrap();
            }
            let name = format!("grains.{step}.txt");
            let dump = read_dump(&std::fs::read_to_string(dir.join("dump").join(&name)).unwrap(), &name).unwrap();
            let g = &dump[0];
            let col = |n: &str| g.column(n).unwrap();
            let (id, mass, f) = (col("id"), col("mass"), [col("fx"), col("fy"), col("fz")]);
            let rod = [col("f_rod[2]"), col("f_rod[3]"), col("f_rod[4]")];
            let p = world.particles();
            let mut on_body = vec![None; p.len()];
            grainlab::analysis::stress::for_each_contact(&world, |b| {
                if b.body.is_some() {
                    on_body[b.grain] = Some(b.force);
                }
            });
            let (mut worst_free, mut worst_rod, mut touching) = (0.0f64, 0.0f64, 0);
            for row in &g.rows {
                let i = row[id] as usize - 1;
                let weight = row[mass] * grainlab::sim::STANDARD_GRAVITY;
                let contact = Vec3::new(row[f[0]], row[f[1]] + weight, row[f[2]]);
                let theirs = Vec3::new(row[rod[0]], row[rod[1]], row[rod[2]]);
                if theirs == Vec3::ZERO {
                    assert!(on_body[i].is_none(), "{shape}, step {step}: grain {i} touches the intruder in grainlab only");
                    worst_free = worst_free.max((contact - p.force[i].get()).length() / p.force[i].get().length().max(1e-3 * weight));
                    continue;
                }
                touching += 1;
                let ours = on_body[i].unwrap_or_else(|| panic!("{shape}, step {step}: grain {i} touches the intruder in LAMMPS only"));
                // The cylinder's Hertz radius differs (see the deck): at rest, at one overlap, the
                // elastic forces differ by the square root of the radii's ratio.
                let scale = if shape == "cylinder" {
                    let r = p.radius[i];
                    ((r * r * r_body / (r + r_body)).sqrt() / (r * 2.0 * r_body / (r + 2.0 * r_body))).sqrt()
                } else {
                    1.0
                };
                worst_rod = worst_rod.max((theirs * scale - ours).length() / ours.length());
            }
            println!(
                "{shape}, step {step}: grains off the intruder {worst_free:.2e}, the contacts of the {touching} on it (LAMMPS's scaled by the Hertz radii for the cylinder) {worst_rod:.2e}"
            );
            assert!(touching >= 5, "{shape}: only {touching} grains touch the intruder");
            // After a step, the grains next to the cylinder have moved differently in the two codes.
            if step == 0 || shape == "sphere" {
                assert!(worst_free < 1e-6, "{shape}, step {step}: forces on grains off the intruder differ by {worst_free:.3e}");
            }
            if step == 0 || shape == "sphere" {
                assert!(worst_rod < 1e-6, "{shape}, step {step}: the intruder's contact forces differ by {worst_rod:.3e}");
            }
        }
        let samples = read_rod_force(&std::fs::read_to_string(dir.join("rod-force.txt")).unwrap(), "rod-force.txt", 0.0, 0.0).unwrap();
        let body = &world.bodies()[0];
        let rod_diff = (samples[0].force - body.force).length() / body.force.length();
        println!(
            "{shape}: the force on it after one step differs by {rod_diff:.2e} (LAMMPS {:?}, grainlab {:?})",
            samples[0].force, body.force
        );
        if shape == "sphere" {
            assert!(rod_diff < 1e-6, "sphere: the force on it differs by {rod_diff:.3e}");
        }

        // 2,000 steps, the force sampled every 10.
        let d = prepared(10);
        let dir = scratch(&format!("drag-{shape}-2000"));
        write_deck(&dir, &export_drag(&d.params, d.current_world(), &ExportRun { steps: 2000, dump_every: 2000 }).unwrap()).unwrap();
        lammps_in(&dir);
        let theirs = read_rod_force(&std::fs::read_to_string(dir.join("rod-force.txt")).unwrap(), "rod-force.txt", 0.0, 0.0).unwrap();
        let mut world = d.current_world().clone();
        let mut ours = Vec::new();
        for _ in 0..200 {
            world.run(10).unwrap();
            ours.push(world.bodies()[0].force);
        }
        assert_eq!(theirs.len(), ours.len());
        let scale = ours.iter().map(|f| f.length()).fold(0.0, f64::max);
        let worst = ours.iter().zip(&theirs).map(|(a, b)| (*a - b.force).length() / scale).fold(0.0, f64::max);
        let mean = |v: &mut dyn Iterator<Item = f64>| v.sum::<f64>() / 200.0;
        println!(
            "{shape}, 2,000 steps: the force on it within {worst:.2e} of its largest ({scale:.3e} N); mean drag LAMMPS {:.4e} N, grainlab {:.4e} N",
            -mean(&mut theirs.iter().map(|s| s.force.x)),
            -mean(&mut ours.iter().map(|f| f.x))
        );
        assert!(worst < 0.02, "{shape}: the force on the intruder differs by {worst:.3e} of its largest");
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// The app opens LAMMPS's dumps as they are dropped on its window: the last snapshot's grains as
/// dumped, the profile over all the snapshots as `import lammps` measures it (the same numbers),
/// and a snapshot does not run. A grain dump without its contact dump is refused by name.
#[cfg(feature = "app")]
#[test]
fn the_app_shows_dropped_lammps_dumps() {
    use grainlab::app::GrainApp;
    let dir = export_and_run("app-open", 2000, 1000);
    let file = |name: &str| {
        let p = dir.join("dump").join(name);
        let bytes = std::fs::read(&p).unwrap();
        (p, bytes)
    };
    let mut app = GrainApp::headless();
    app.open_files(vec![file("grains.2000.txt")].into_iter().map(|(p, b)| (std::path::PathBuf::from(p.file_name().unwrap()), b)).collect());
    let e = app.error().expect("a grain dump alone, with no path beside it, is refused").to_string();
    assert!(e.contains("pairs.2000.txt"), "{e}");
    assert!(app.opened().is_none());

    app.open_files(vec![file("grains.1000.txt"), file("pairs.2000.txt"), file("grains.2000.txt"), file("pairs.1000.txt")]);
    assert!(app.error().is_none(), "{:?}", app.error());
    let opened = app.opened().expect("the dumps are open");
    assert_eq!(opened.steps, [1000, 2000]);

    // The grains drawn are the last snapshot's, as LAMMPS dumped them.
    let snapshots = grainlab::cli::lammps::read_snapshots(&[dir.join("dump/grains.1000.txt"), dir.join("dump/grains.2000.txt")]).unwrap();
    let g = &snapshots[1].grains;
    let (id, x, y, z) = (g.column("id").unwrap(), g.column("x").unwrap(), g.column("y").unwrap(), g.column("z").unwrap());
    let w = app.world().unwrap();
    assert_eq!(w.particles().len(), g.rows.len());
    let (vx, vy, vz) = (g.column("vx").unwrap(), g.column("vy").unwrap(), g.column("vz").unwrap());
    let (fx, fy, fz, mass) = (g.column("fx").unwrap(), g.column("fy").unwrap(), g.column("fz").unwrap(), g.column("mass").unwrap());
    let mut worst = 0.0f64;
    for row in &g.rows {
        let i = row[id] as usize - 1;
        assert_eq!(w.particles().x[i], Vec3::new(row[x], row[y], row[z]));
        assert_eq!(w.particles().v[i], Vec3::new(row[vx], row[vy], row[vz]), "the speed colouring is LAMMPS's");
        // The force colouring is LAMMPS's too: its contacts' sum, its total force but gravity
        // (to the dashpots' re-evaluation in `compute pair/local`, as above, at the same step).
        let weight = row[mass] * grainlab::sim::STANDARD_GRAVITY;
        worst = worst.max((w.particles().force[i].get() - Vec3::new(row[fx], row[fy] + weight, row[fz])).length() / weight);
    }
    assert!(worst < 5e-3, "the grains' forces are not LAMMPS's: {worst:.3e} of a weight");
    // The profile is the import's.
    let mut params = SiloParams::default();
    let imported = grainlab::lammps::measure_snapshots(&mut params, &snapshots).unwrap().0.profile;
    let shown = app.profile().unwrap();
    assert_eq!(shown.slabs.len(), imported.slabs.len());
    for (a, b) in shown.slabs.iter().zip(&imported.slabs) {
        assert_eq!(a.sigma_yy().to_bits(), b.sigma_yy().to_bits());
    }
    // It does not run: frames with play on leave the grains and the profile as they are.
    let before = app.world().unwrap().particles().x.clone();
    let mut h =
        egui_kittest::Harness::builder().with_size(egui::vec2(1280.0, 800.0)).build_ui_state(|ui, app: &mut GrainApp| app.frame(ui), app);
    h.step();
    use egui_kittest::kittest::Queryable;
    h.get_by_label("LAMMPS snapshot");
    h.get_by_label("play").click();
    for _ in 0..5 {
        h.step();
    }
    let app = h.state();
    assert!(app.status().contains("phase snapshot, ") && app.status().contains("running"), "{}", app.status());
    assert!(app.world().unwrap().particles().x == before, "a snapshot does not move");
    assert_eq!(app.profile().unwrap().slabs[0].sigma_yy().to_bits(), imported.slabs[0].sigma_yy().to_bits());
    let _ = std::fs::remove_dir_all(&dir);
}

/// The drag end to end through the command line: `export lammps drag` prepares a small bed with
/// the rod in it, LAMMPS drags the rod 12 mm, `import lammps rod-force.txt` measures LAMMPS's
/// force as `run drag` measures its own, and grainlab drags from the same exported state
/// (`run drag --load-state DIR/drag.state`). The two are one realisation each of a stick–slip
/// signal that parts after a few thousand steps: their drags must agree within three standard
/// errors of their difference, over the same window.
#[test]
fn a_drag_exported_to_lammps_and_imported_measures_as_grainlabs() {
    let dir = scratch("drag-cli");
    let bin = env!("CARGO_BIN_EXE_grainlab");
    let sets = common::small_drag_args(&[("drag_distance", "0.012"), ("sample_every", "10")]);
    let out = Command::new(bin).args(["export", "lammps", "drag"]).args(&sets).arg("--out").arg(&dir).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    lammps_in(&dir);
    let run = |args: &[&str]| {
        let o = Command::new(bin).args(args).output().unwrap();
        assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    };
    let (theirs, ours) = (dir.join("analysis"), dir.join("grainlab"));
    run(&["import", "lammps", dir.join("rod-force.txt").to_str().unwrap(), "--out", theirs.to_str().unwrap()]);
    run(&["run", "drag", "--load-state", dir.join("drag.state").to_str().unwrap(), "--out", ours.to_str().unwrap()]);
    let summary = |d: &std::path::Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap()
    };
    let (a, b) = (summary(&theirs), summary(&ours));
    assert_eq!(a["source"], "lammps");
    for k in ["from_travel", "to_travel"] {
        assert_eq!(a["window"][k], b["window"][k], "the same window");
    }
    let (fa, fb) = (a["drag_force"].as_f64().unwrap(), b["drag_force"].as_f64().unwrap());
    let (ea, eb) = (a["drag_force_stderr"].as_f64().unwrap(), b["drag_force_stderr"].as_f64().unwrap());
    let (sa, sb) = (a["window"]["samples"].as_u64().unwrap(), b["window"]["samples"].as_u64().unwrap());
    println!("drag over {sa} and {sb} samples: LAMMPS {fa:.4e} ± {ea:.1e} N, grainlab {fb:.4e} ± {eb:.1e} N");
    assert!(sa.abs_diff(sb) <= 1, "the windows hold {sa} and {sb} samples");
    assert!(fa > 0.0 && fb > 0.0, "the grains resist the rod in both");
    assert!((fa - fb).abs() < 3.0 * (ea * ea + eb * eb).sqrt(), "the drags differ by more than three standard errors");
    // The imported run's clock goes on from the exported state as grainlab's does.
    let (ta, tb) = (a["sim_time"].as_f64().unwrap(), b["sim_time"].as_f64().unwrap());
    assert!((ta - tb).abs() <= 10.0 * 4e-6 + 1e-12, "LAMMPS's run ends at {ta} s, grainlab's at {tb} s");
    for f in ["force.csv", "force.png", "profile.csv"] {
        assert!(theirs.join(f).exists(), "import writes {f}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

mod full {
    use super::*;

    /// The keys of the protocol's cross-validation: the repository's 2,000-grain packing, its side
    /// walls slid up 0.4 mm at 0.01 m/s (10,000 steps: the default 2 mm at 5 mm/s is 100,000),
    /// four samples 250 steps apart.
    const SETS: [&str; 4] = ["mobilize=4e-4", "mobilize_speed=0.01", "samples=4", "dt=4e-6"];

    /// `export lammps silo` without `--steps` writes grainlab's protocol of `run silo`; LAMMPS runs
    /// it and `import lammps` measures its dumps. Against grainlab's own run of the same packing
    /// with the same keys: each phase starts at the same step (settling and relaxing end on the
    /// same 50-step check, the mobilising motion lasts the same steps), and the measurement
    /// agrees: σ_yy slab by slab within 3 % of the deepest slab's, K (over the same slabs) within
    /// 5 %, the Janssen fits' σ0 and y0 within three of their combined standard errors, and the
    /// side walls' mobilised friction within 0.05 of μ_w (a deck of still walls leaves it near 0,
    /// and its column does not saturate). Not step for step as over the first 2,000 steps (2 %):
    /// relaxing ends when the kinetic energy crosses a threshold, a slow decay whose crossing
    /// moves with the codes' small differences (LAMMPS's set-up between phases recomputes the
    /// forces with end-of-step velocities; its history is rescaled, grainlab's projected), so
    /// the two measure two relaxations of one bed.
    #[test]
    fn the_exported_silo_protocol_measures_as_run_silo() {
        let dir = scratch("protocol");
        let lammps = dir.join("lammps");
        let mut export = Command::new(env!("CARGO_BIN_EXE_grainlab"));
        export.args(["export", "lammps", "silo", "--packing", PACKING]);
        for s in SETS {
            export.args(["--set", s]);
        }
        let out = export.arg("--out").arg(&lammps).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let t = std::time::Instant::now();
        lammps_in(&lammps);
        println!("LAMMPS ran the protocol in {:.0} s", t.elapsed().as_secs_f64());

        // LAMMPS's phases: `settling 0`, `settled S calm 1`, `mobilizing S`, `relaxing R`, …
        let log = std::fs::read_to_string(lammps.join("protocol.txt")).unwrap();
        println!("LAMMPS's protocol.txt:\n{log}");
        let first_step = |phase: &str| -> u64 {
            let line = log.lines().find(|l| l.starts_with(&format!("{phase} "))).unwrap_or_else(|| panic!("no `{phase}` in {log}"));
            line.split_whitespace().nth(1).unwrap().parse::<f64>().unwrap() as u64
        };
        for phase in ["settled", "relaxed"] {
            let line = log.lines().find(|l| l.starts_with(phase)).unwrap();
            assert!(line.ends_with("calm 1"), "LAMMPS's {phase} phase timed out: {line}");
        }

        // grainlab: the same packing and keys, a step at a time to see each phase begin.
        let grains = parse_packing(&std::fs::read_to_string(PACKING).unwrap()).unwrap();
        let mut p = SiloParams { count: grains.len() as u64, ..SiloParams::default() };
        p.set_all(SETS.iter().map(|s| s.split_once('=').unwrap())).unwrap();
        let mut silo = grainlab::scene::silo::Silo::from_packing(p.clone(), &grains).unwrap();
        let mut starts = vec![];
        let mut phase = silo.phase();
        while phase != grainlab::scene::silo::Phase::Done {
            let next = silo.advance(1).unwrap();
            if next != phase {
                starts.push((next.name(), grainlab::scene::Scene::steps(&silo)));
                phase = next;
            }
        }
        println!("grainlab's phases: {starts:?}");
        let ours = |name: &str| starts.iter().find(|s| s.0 == name).unwrap_or_else(|| panic!("no {name} in {starts:?}")).1;
        for name in ["mobilizing", "relaxing"] {
            assert_eq!(first_step(name), ours(name), "the {name} phase starts at another step in LAMMPS");
        }
        // Relaxing ends when the bed's kinetic energy crosses the threshold, a slow decay whose
        // crossing moves with the small differences of the two codes: both must end it calm.
        assert!(silo.settled.iter().all(|&calm| calm), "grainlab's phases timed out: {:?}", silo.settled);
        println!(
            "relaxing lasted {} steps in LAMMPS, {} in grainlab",
            first_step("measuring") - first_step("relaxing"),
            ours("measuring") - ours("relaxing")
        );
        for (code, m, d) in [("LAMMPS", first_step("measuring"), first_step("done")), ("grainlab", ours("measuring"), ours("done"))] {
            assert_eq!(d - m, 3 * 250, "{code} measured from step {m} to {d}");
        }

        let dumps: Vec<_> = (0..4).map(|k| lammps.join(format!("dump/grains.{}.txt", first_step("measuring") + 250 * k))).collect();
        let snapshots = grainlab::cli::lammps::read_snapshots(&dumps).unwrap();
        let mut pl = p.clone();
        let (theirs, _) = grainlab::lammps::measure_snapshots(&mut pl, &snapshots).unwrap();
        let mine = silo.profile().unwrap();
        let worst = sigma_yy_difference(&theirs.profile, &mine);
        use grainlab::analysis::janssen::{analyse, k_saturated};
        let (ja, jb) = (analyse(&theirs.profile), analyse(&mine));
        println!("Janssen fit: LAMMPS {:?}\n             grainlab {:?}", ja.fit, jb.fit);
        // K over the same slabs in both: every slab under the surface but the floor's two (each
        // code's own fit would choose its slabs by its own y0).
        let (ka, kb) = (k_saturated(&theirs.profile, 0.0), k_saturated(&mine, 0.0));
        let after = grainlab::analysis::profile::wall_mobilization(grainlab::scene::Scene::world(&silo), &silo.box_walls().sides());
        println!(
            "K over {} slabs: LAMMPS {:.4} (walls {:.4}), grainlab {:.4} (walls {:.4}); wall friction mobilised (of μ_w): LAMMPS {:.3} (vertical {:.3}), grainlab {:.3} (vertical {:.3})",
            kb.2, ka.0, ka.1, kb.0, kb.1, theirs.after.magnitude, theirs.after.vertical, after.magnitude, after.vertical
        );
        assert!(worst < 0.03, "σ_yy differs by {worst:.3e} of the deepest slab's");
        assert!((ka.0 / kb.0 - 1.0).abs() < 0.05, "K differs: LAMMPS {}, grainlab {}", ka.0, kb.0);
        let (fa, fb) = (ja.fit.as_ref().expect("LAMMPS's column saturates"), jb.fit.as_ref().expect("grainlab's column saturates"));
        for (what, a, ea, b, eb) in [("σ0", fa.sigma0, fa.sigma0_err, fb.sigma0, fb.sigma0_err), ("y0", fa.y0, fa.y0_err, fb.y0, fb.y0_err)]
        {
            assert!((a - b).abs() < 3.0 * ea.hypot(eb), "{what}: LAMMPS {a:.4e} ± {ea:.1e}, grainlab {b:.4e} ± {eb:.1e}");
        }
        assert!(after.vertical > 0.3, "grainlab's walls were mobilised: {after:?}");
        assert!(
            (theirs.after.magnitude - after.magnitude).abs() < 0.05 && (theirs.after.vertical - after.vertical).abs() < 0.05,
            "mobilised wall friction: LAMMPS {:?}, grainlab {after:?}",
            theirs.after
        );
    }
}
