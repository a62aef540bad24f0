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

#[test]
fn lammps_gives_grainlabs_forces_after_the_first_step() {
    let packing = concat!(env!("CARGO_MANIFEST_DIR"), "/data/packings/silo-2000.txt");
    let dir = scratch("first-step");
    let out = Command::new(env!("CARGO_BIN_EXE_grainlab"))
        .args(["export", "lammps", "silo", "--packing", packing, "--steps", "1", "--dump-every", "1", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let lmp = Command::new("lmp").args(["-in", "in.grainlab", "-log", "log.lammps", "-screen", "none"]).current_dir(&dir).output();
    let lmp = lmp.expect("LAMMPS runs (`lmp`, Debian's lammps package: the test command installs it)");
    assert!(lmp.status.success(), "LAMMPS failed: {}", std::fs::read_to_string(dir.join("log.lammps")).unwrap_or_default());
    let dump = read_dump(&std::fs::read_to_string(dir.join("dump/grains.1.txt")).unwrap(), "grains.1.txt").unwrap();
    let d = &dump[0];
    assert_eq!(d.step, 1);

    // grainlab: the same packing, one step.
    let grains = parse_packing(&std::fs::read_to_string(packing).unwrap()).unwrap();
    let p = SiloParams { count: grains.len() as u64, ..SiloParams::default() };
    let mut world = p.world_from_packing(&grains).unwrap();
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
