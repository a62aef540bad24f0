//! The ParaView series of `run --vtk`, read back by an independent reader (meshio, through
//! `scripts/vtk-read.py` and Debian's python3-meshio) and checked against the world that wrote it:
//! counts, every grain's state bit for bit, the contacts' forces and their split into f_n and
//! f_t, the walls' planes and the bodies' surfaces.
#![cfg(all(feature = "cli", not(target_arch = "wasm32")))]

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

fn scratch(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("grainlab-vtk-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn a_silos_series_reads_back_with_its_grains_contacts_and_walls() {
    let mut silo = Silo::new(SiloParams { count: 200, samples: 2, ..SiloParams::default() }).unwrap();
    while silo.phase() != Phase::Done {
        silo.advance(500).unwrap();
    }
    let dir = scratch("silo");
    let mut series = VtkSeries::new(&dir, 1000).unwrap();
    let t1 = silo.world.time();
    series.write(&silo.world).unwrap();
    silo.world.run(50).unwrap();
    series.write(&silo.world).unwrap();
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
    let (fnv, ftv, mob, fv, kind) =
        (reals(&cd["normal_force"]), reals(&cd["tangential_force"]), reals(&cd["mobilization"]), reals(&cd["force"]), reals(&cd["kind"]));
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
        VtkSeries::new(&dir, 10).unwrap().write(&silo.world).unwrap();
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
