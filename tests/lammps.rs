//! The LAMMPS bridge against LAMMPS itself (Debian's `lammps` package, which the test command
//! installs): `grainlab export lammps` writes the silo from the repository's settled 2,000-grain
//! packing, LAMMPS steps it, and its per-grain forces after the first step must be grainlab's to
//! 1e-6 (the same model gives the same forces; what differs is rounding, and the data file's
//! 17-digit reals).
#![cfg(all(feature = "cli", not(target_arch = "wasm32")))]

use grainlab::cli::lammps::read_dump;
use grainlab::math::Vec3;
use grainlab::scene::packing::parse_packing;
use grainlab::scene::silo::SiloParams;
use std::process::Command;

fn scratch(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("grainlab-lammps-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The repository's settled 2,000-grain silo packing (y up).
const PACKING: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data/packings/silo-2000.txt");

/// Exports the packing's silo to a scratch folder `name`, runs LAMMPS on it for `steps` steps,
/// dumping every `dump_every`, and returns the folder.
fn export_and_run(name: &str, steps: u64, dump_every: u64) -> std::path::PathBuf {
    let dir = scratch(name);
    let (steps, dump_every) = (steps.to_string(), dump_every.to_string());
    let out = Command::new(env!("CARGO_BIN_EXE_grainlab"))
        .args(["export", "lammps", "silo", "--packing", PACKING, "--steps", &steps, "--dump-every", &dump_every, "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let lmp = Command::new("lmp").args(["-in", "in.grainlab", "-log", "log.lammps", "-screen", "none"]).current_dir(&dir).output();
    let lmp = lmp.expect("LAMMPS runs (`lmp`, Debian's lammps package: the test command installs it)");
    assert!(lmp.status.success(), "LAMMPS failed: {}", std::fs::read_to_string(dir.join("log.lammps")).unwrap_or_default());
    dir
}

/// grainlab's world of the same packing, as `run silo --packing` sets it up.
fn grainlab_world() -> grainlab::sim::World {
    let grains = parse_packing(&std::fs::read_to_string(PACKING).unwrap()).unwrap();
    let p = SiloParams { count: grains.len() as u64, ..SiloParams::default() };
    p.world_from_packing(&grains).unwrap()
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
    let world = grainlab::cli::lammps::snapshot_world(&mut params, last).unwrap();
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
    let lammps = grainlab::cli::lammps::measure_snapshots(&mut params, &snapshots).unwrap().profile;
    let ours = grainlab_profile(&mut grainlab_world(), 8, 250, params.slab);

    let under = |pr: &grainlab::analysis::profile::Profile| pr.slabs.iter().filter(|s| s.y_hi <= pr.surface).cloned().collect::<Vec<_>>();
    let (a, b) = (under(&lammps), under(&ours));
    assert_eq!(a.len(), b.len(), "the same slabs under the free surface");
    let scale = b.iter().map(|s| s.sigma_yy()).fold(0.0, f64::max);
    let mut worst = 0.0f64;
    for (sa, sb) in a.iter().zip(&b) {
        let d = (sa.sigma_yy() - sb.sigma_yy()).abs() / scale;
        println!(
            "depth {:5.1} mm: σ_yy LAMMPS {:8.3} Pa, grainlab {:8.3} Pa ({:+.2e} of the deepest)",
            sb.depth * 1e3,
            sa.sigma_yy(),
            sb.sigma_yy(),
            d
        );
        worst = worst.max(d);
    }
    assert!(worst < 0.02, "σ_yy differs by {worst:.3e} of the deepest slab's");
    let (ja, jb) = (grainlab::analysis::janssen::analyse(&lammps), grainlab::analysis::janssen::analyse(&ours));
    println!("K: LAMMPS {:.4}, grainlab {:.4}", ja.k, jb.k);
    assert!((ja.k / jb.k - 1.0).abs() < 0.02, "K differs: LAMMPS {}, grainlab {}", ja.k, jb.k);
    // The Janssen fit of this unmobilised bed (its walls never slid) is poorly determined, but the
    // same in both: the same points give the same fit.
    let (fa, fb) = (ja.fit.expect("LAMMPS's profile determines a fit"), jb.fit.expect("grainlab's profile determines a fit"));
    println!(
        "fit: LAMMPS y0 = {:.2} mm, σ0 = {:.1} Pa; grainlab y0 = {:.2} mm, σ0 = {:.1} Pa",
        fa.y0 * 1e3,
        fa.sigma0,
        fb.y0 * 1e3,
        fb.sigma0
    );
    assert!((fa.y0 / fb.y0 - 1.0).abs() < 0.02 && (fa.sigma0 / fb.sigma0 - 1.0).abs() < 0.02, "the Janssen fits differ by more than 2 %");
}
