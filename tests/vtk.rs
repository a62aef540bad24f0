//! The ParaView series of `run --vtk`, read back by an independent reader (meshio, through
//! `scripts/vtk-read.py` and Debian's python3-meshio) and checked against the world that wrote it:
//! counts, every grain's state bit for bit, the contacts' forces and their split into f_n and
//! f_t, the walls' planes and the bodies' surfaces.
#![cfg(all(feature = "cli", not(target_arch = "wasm32")))]

mod common;
use common::scratch;

use grainlab::analysis::stress::{at, for_each_contact, grain_stress, outer};
use grainlab::cli::vtk::VtkSeries;
use grainlab::math::Vec3;
use grainlab::scene::silo::{Phase, Silo, SiloParams};
use grainlab::sim::World;
use grainlab::sim::body::{Body, Motion, Shape};
use serde_json::Value;
use std::path::Path;

/// The series in `dir` as the independent reader sees it.
fn read(dir: &Path) -> Value {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/vtk-read.py");
    let out = std::process::Command::new("/usr/bin/python3").arg(script).arg(dir).output().expect("Debian's python3 runs");
    assert!(
        out.status.success(),
        "vtk-read.py failed (the test command installs python3-meshio): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn reals(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().flat_map(|x| x.as_array().unwrap().iter().map(|y| y.as_f64().unwrap())).collect()
}

fn v3(x: &[f64]) -> Vec3 {
    Vec3::new(x[0], x[1], x[2])
}

#[test]
fn a_silos_series_reads_back_with_its_grains_contacts_and_walls() {
    let mut silo = Silo::new(SiloParams { count: 200, samples: 2, ..SiloParams::default() }).unwrap();
    while silo.phase() != Phase::Done {
        silo.advance(500).unwrap();
    }
    let dir = scratch("silo");
    let mut series = VtkSeries::new(&dir, 1000, 0.0).unwrap();
    let t1 = silo.world.time();
    series.write(&silo.world, silo.world.time()).unwrap();
    silo.world.run(50).unwrap();
    series.write(&silo.world, silo.world.time()).unwrap();
    let w: &World = &silo.world;
    let data = read(&dir);

    // Two frames in each collection, at the world's times.
    for kind in ["grains", "contacts", "walls"] {
        let times: Vec<f64> = data[kind].as_array().unwrap().iter().map(|f| f["time"].as_f64().unwrap()).collect();
        assert_eq!(times, [t1, w.time()], "{kind}");
    }
    let last = |kind: &str| data[kind].as_array().unwrap()[1].clone();

    // Grains: Float64 arrays, so the reader gets the world's own bits.
    let g = last("grains");
    let p = w.particles();
    let n = p.len();
    assert_eq!(g["cells"]["vertex"].as_array().unwrap().len(), n);
    let pts = reals(&g["points"]);
    let pd = &g["point_data"];
    let (radius, vel, spin, force, stress) =
        (reals(&pd["radius"]), reals(&pd["velocity"]), reals(&pd["spin"]), reals(&pd["force"]), reals(&pd["stress"]));
    let own = grain_stress(w, 1.0);
    for i in 0..n {
        assert_eq!(v3(&pts[3 * i..]), p.x[i]);
        assert_eq!(radius[i], p.radius[i]);
        assert_eq!(v3(&vel[3 * i..]), p.v[i]);
        assert_eq!(v3(&spin[3 * i..]), p.omega[i]);
        assert_eq!(v3(&force[3 * i..]), p.force[i].get());
        for k in 0..9 {
            assert_eq!(stress[9 * i + k], at(&own[i], k / 3, k % 3));
        }
    }
    // The grains' own stresses add up to the contacts' Σ f ⊗ l over the whole packing (the
    // branch split at each contact plane), to rounding: V_i = (4/3)π R³ with φ = 1.
    let mut total = glam::DMat3::ZERO;
    for_each_contact(w, |b| total += outer(b.force, b.end - b.start));
    let mut from_grains = glam::DMat3::ZERO;
    for i in 0..n {
        let v = 4.0 / 3.0 * std::f64::consts::PI * p.radius[i].powi(3);
        for k in 0..9 {
            let (r, c) = (k / 3, k % 3);
            from_grains.col_mut(c)[r] += v * stress[9 * i + k];
        }
    }
    let scale = (0..9).map(|k| at(&total, k / 3, k % 3).abs()).fold(0.0, f64::max);
    for k in 0..9 {
        let (r, c) = (k / 3, k % 3);
        assert!((at(&from_grains, r, c) - at(&total, r, c)).abs() < 1e-12 * scale, "σ[{r}][{c}]");
    }

    // Contacts: one line per touching contact, with f_n as the world recorded it, |f_t| its
    // complement in the force, and the friction mobilised within the Coulomb cone.
    let c = last("contacts");
    let lines = c["cells"]["line"].as_array().unwrap();
    let mut touching = Vec::new();
    for_each_contact(w, |b| touching.push(b));
    assert_eq!(lines.len(), touching.len());
    assert!(touching.iter().filter(|b| b.wall.is_none()).count() > n, "a settled packing has more contacts than grains");
    let cd = &c["cell_data"];
    let (fnv, ftv, mob, fv, kind) = (
        reals(&cd["normal_force"]),
        reals(&cd["tangential_force"]),
        reals(&cd["mobilization"]),
        reals(&cd["force_on_second_point"]),
        reals(&cd["kind"]),
    );
    let cpts = reals(&c["points"]);
    for (k, b) in touching.iter().enumerate() {
        let ends: Vec<usize> = lines[k].as_array().unwrap().iter().map(|x| x.as_u64().unwrap() as usize).collect();
        assert_eq!(v3(&cpts[3 * ends[1]..]), b.end, "line {k} ends at the grain's centre");
        assert_eq!(v3(&cpts[3 * ends[0]..]), b.start, "line {k} starts at the other centre or the wall's contact point");
        assert_eq!(fnv[k], b.normal);
        assert_eq!(v3(&fv[3 * k..]), b.force);
        assert_eq!(kind[k], if b.wall.is_some() { 1.0 } else { 0.0 });
        let f2 = b.force.length_squared();
        assert!((fnv[k] * fnv[k] + ftv[k] * ftv[k] - f2).abs() <= 1e-9 * f2, "contact {k}: f_n² + f_t² = |f|²");
        assert!((0.0..=1.0 + 1e-9).contains(&mob[k]), "contact {k}: mobilisation {}", mob[k]);
    }
    assert!(mob.iter().any(|&m| m > 0.999), "the mobilised side walls hold contacts at the Coulomb cap");

    // Walls: each a quadrilateral in its plane, with the force the grains exert on it.
    let wl = last("walls");
    let quads = wl["cells"]["quad"].as_array().unwrap();
    assert_eq!(quads.len(), w.walls().len());
    let wpts = reals(&wl["points"]);
    let wf = reals(&wl["cell_data"]["force"]);
    for (k, q) in quads.iter().enumerate() {
        let wall = &w.walls()[k];
        for x in q.as_array().unwrap() {
            let x = v3(&wpts[3 * x.as_u64().unwrap() as usize..]);
            assert!(wall.distance(x).abs() < 1e-15, "wall {k}: a corner off its plane by {}", wall.distance(x));
        }
        assert_eq!(v3(&wf[3 * k..]), wall.force);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bodies_are_drawn_as_their_surfaces() {
    for (shape, name) in [(Shape::Cylinder { radius: 2e-3 }, "cylinder"), (Shape::Sphere { radius: 2e-3 }, "sphere")] {
        let mut silo = Silo::new(SiloParams { count: 30, ..SiloParams::default() }).unwrap();
        silo.advance(200).unwrap();
        let centre = Vec3::new(0.01, 0.06, 0.01);
        silo.world.add_body(Body::new(shape, centre, Motion { velocity: Vec3::ZERO, ramp: 0.0, start: 0.0 }, 0.5)).unwrap();
        let dir = scratch(name);
        VtkSeries::new(&dir, 10, 0.0).unwrap().write(&silo.world, silo.world.time()).unwrap();
        let data = read(&dir);
        let wl = &data["walls"][0];
        let pts = reals(&wl["points"]);
        let tags = reals(&wl["cell_data"]["wall"]);
        let quads = wl["cells"]["quad"].as_array().unwrap();
        let on_body: Vec<_> = quads.iter().zip(&tags).filter(|(_, t)| **t == -1.0).collect();
        assert_eq!(on_body.len(), if name == "cylinder" { 32 } else { 32 * 16 }, "{name}");
        for (q, _) in on_body {
            for x in q.as_array().unwrap() {
                let x = v3(&pts[3 * x.as_u64().unwrap() as usize..]);
                let d = if name == "cylinder" { (x - centre).truncate().length() } else { (x - centre).length() };
                assert!((d - 2e-3).abs() < 1e-15, "{name}: a corner {d} m from the axis or centre");
            }
        }
    }
}

/// `run drag --vtk`: the bed's frames and then the intruder's, on one clock; in the last frame
/// the grain–body contacts (kind 2) start on the rod's surface and their forces on the grains
/// add up, in list order, to minus the force on the rod, bit for bit, which is the force of the
/// last sample of force.csv. A run split by a state file writes the unbroken run's series, byte
/// for byte.
#[test]
fn a_drags_series_holds_the_rod_and_its_contacts_and_survives_a_restart() {
    let bin = env!("CARGO_BIN_EXE_grainlab");
    let sets = common::small_drag_args(&[("drag_distance", "0.006"), ("sample_every", "5")]);
    let run = |out: &Path, vtk: &Path, extra: &[&str]| -> String {
        let mut args: Vec<String> = vec!["run".into(), "drag".into()];
        if !extra.contains(&"--load-state") {
            args.extend(sets.iter().cloned());
        }
        args.extend(["--out", out.to_str().unwrap(), "--vtk", vtk.to_str().unwrap(), "--vtk-every", "20000"].map(String::from));
        args.extend(extra.iter().map(|s| s.to_string()));
        let o = std::process::Command::new(bin).args(&args).output().unwrap();
        assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).into()
    };
    let (out, vtk) = (scratch("drag-out"), scratch("drag-vtk"));
    std::fs::create_dir_all(&out).unwrap();
    run(&out, &vtk, &[]);
    let summary: Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let data = read(&vtk);

    // Frames every 20,000 steps of the whole run (but step 0, before the pour's first grains)
    // and one at its end, at increasing times; the rod appears once it is in.
    let steps = summary["steps"].as_u64().unwrap();
    let frames = data["walls"].as_array().unwrap();
    assert_eq!(frames.len() as u64, steps / 20000 + u64::from(!steps.is_multiple_of(20000)));
    let times: Vec<f64> = frames.iter().map(|f| f["time"].as_f64().unwrap()).collect();
    assert!(times.windows(2).all(|t| t[0] < t[1]), "{times:?}");
    assert_eq!(*times.last().unwrap(), summary["sim_time"].as_f64().unwrap());
    let rod_quads = |f: &Value| reals(&f["cell_data"]["wall"]).iter().filter(|&&t| t == -1.0).count();
    assert_eq!(rod_quads(&frames[0]), 0, "no rod in the bed's first frame");
    assert_eq!(rod_quads(frames.last().unwrap()), 32);

    // The last frame's grain–body contacts against the rod's force.
    let wl = frames.last().unwrap();
    let tags = reals(&wl["cell_data"]["wall"]);
    // The rod's cells carry equal shares of its force (32 of them, a power of two: exactly),
    // which add up to it.
    let shares = reals(&wl["cell_data"]["force"]);
    let on_rod_cells: Vec<Vec3> = tags.iter().enumerate().filter(|(_, t)| **t == -1.0).map(|(c, _)| v3(&shares[3 * c..])).collect();
    assert!(on_rod_cells.iter().all(|&f| f == on_rod_cells[0]), "equal shares");
    let rod_force = on_rod_cells[0] * on_rod_cells.len() as f64;
    let c = data["contacts"].as_array().unwrap().last().unwrap().clone();
    let cd = &c["cell_data"];
    let (kind, fv) = (reals(&cd["kind"]), reals(&cd["force_on_second_point"]));
    let pts = reals(&c["points"]);
    let lines = c["cells"]["line"].as_array().unwrap();
    let (r, start) = (2e-3, 9e-3);
    let mut sum = Vec3::ZERO;
    let mut on_rod = 0;
    let axis = {
        // The rod's axis from its surface quads: the mean of their corners' x and y.
        let q = wl["cells"]["quad"].as_array().unwrap();
        let wp = reals(&wl["points"]);
        let corners: Vec<Vec3> = q
            .iter()
            .zip(&tags)
            .filter(|(_, t)| **t == -1.0)
            .flat_map(|(q, _)| q.as_array().unwrap().clone())
            .map(|x| v3(&wp[3 * x.as_u64().unwrap() as usize..]))
            .collect();
        corners.iter().fold(Vec3::ZERO, |a, &x| a + x) / corners.len() as f64
    };
    assert!(axis.x > start, "the rod moved along +x");
    for (m, line) in lines.iter().enumerate() {
        if kind[m] != 2.0 {
            continue;
        }
        on_rod += 1;
        sum -= v3(&fv[3 * m..]);
        let s = v3(&pts[3 * line[0].as_u64().unwrap() as usize..]);
        let d = Vec3::new(s.x - axis.x, s.y - axis.y, 0.0).length();
        assert!((d - r).abs() < 1e-9 * r, "contact {m} starts {d} m from the rod's axis, not on its surface");
    }
    assert!(on_rod >= 5, "only {on_rod} grains touch a rod dragged through the bed");
    assert_eq!(sum, rod_force, "the force on the rod is minus its contacts' forces, summed in list order");
    let csv = std::fs::read_to_string(out.join("force.csv")).unwrap();
    let last: Vec<f64> = csv.lines().last().unwrap().split(',').map(|x| x.parse().unwrap()).collect();
    assert_eq!((last[3], last[4], last[5]), (rod_force.x, rod_force.y, rod_force.z), "force.csv's last sample is the last frame");
    assert_eq!(last[0], *times.last().unwrap(), "force.csv and the series share one clock");

    // Split two thirds of the way, away from a frame, and continued into the same directory.
    let (out2, vtk2) = (scratch("drag-out2"), scratch("drag-vtk2"));
    std::fs::create_dir_all(&out2).unwrap();
    let state = out2.join("drag.state");
    let stop = (2 * steps / 3 / 20000) * 20000 + 7777;
    let printed = run(&out2, &vtk2, &["--save-state", state.to_str().unwrap(), "--stop-after", &stop.to_string()]);
    assert!(printed.contains(&format!("\"stopped_at_step\":{stop}")), "{printed}");
    run(&out2, &vtk2, &["--load-state", state.to_str().unwrap()]);
    let files = |d: &Path| {
        let mut v: Vec<_> = std::fs::read_dir(d).unwrap().map(|e| e.unwrap().path()).collect();
        v.sort();
        v
    };
    let (a, b) = (files(&vtk), files(&vtk2));
    assert_eq!(a.iter().map(|p| p.file_name()).collect::<Vec<_>>(), b.iter().map(|p| p.file_name()).collect::<Vec<_>>());
    for (x, y) in a.iter().zip(&b) {
        assert!(std::fs::read(x).unwrap() == std::fs::read(y).unwrap(), "{} differs after the restart", x.display());
    }
    for d in [out, vtk, out2, vtk2] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// A pour's series: no frame before the first grains, and the frames of grains still falling
/// (no contacts yet: one placeholder vertex of kind −1 and no force) read with meshio.
#[test]
fn a_pours_first_frames_read_back() {
    let mut silo = Silo::new(SiloParams { count: 300, ..SiloParams::default() }).unwrap();
    let dir = scratch("pour");
    let mut series = VtkSeries::new(&dir, 1, 0.0).unwrap();
    silo.world.set_record_forces(true);
    series.write(&silo.world, silo.world.time()).unwrap();
    assert_eq!(series.frames(), 0, "a world without grains writes no frame");
    for _ in 0..3 {
        silo.advance(1).unwrap();
        series.write(&silo.world, silo.world.time()).unwrap();
    }
    let data = read(&dir);
    let frames = data["contacts"].as_array().unwrap();
    assert_eq!(frames.len(), 3);
    for f in frames {
        assert_eq!(f["cells"]["vertex"].as_array().map(|v| v.len()), Some(1), "{}", f["cells"]);
        assert_eq!(reals(&f["cell_data"]["kind"]), [-1.0]);
        assert_eq!(reals(&f["cell_data"]["force_on_second_point"]), [0.0; 3]);
    }
    let grains = data["grains"].as_array().unwrap();
    assert!(grains.iter().all(|g| !g["cells"]["vertex"].as_array().unwrap().is_empty()), "every frame holds grains");
    let _ = std::fs::remove_dir_all(&dir);
}
