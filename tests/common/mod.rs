//! Shared set-ups of the integration tests.
#![allow(dead_code)]

use grainlab::rng::Rng;
use grainlab::sim::{Material, Wall, WorldBuilder, WorldConfig};
use grainlab::{Real, Vec3};

/// A closed box [0, l]³ (six walls) holding a jittered cubic lattice of `n_side`³ grains of
/// radius `r`, lattice spacing `spacing`, with random velocities of scale `v` and spins `w`.
pub fn gas_box(
    n_side: usize,
    r: Real,
    spacing: Real,
    v: Real,
    w: Real,
    material: Material,
    config: WorldConfig,
    seed: u64,
) -> WorldBuilder {
    let l = spacing * n_side as Real;
    let mut b = WorldBuilder::new(config);
    let m = b.material(material.clone());
    let mut rng = Rng::new(seed);
    for iz in 0..n_side {
        for iy in 0..n_side {
            for ix in 0..n_side {
                let x = Vec3::new(ix as Real + 0.5, iy as Real + 0.5, iz as Real + 0.5) * spacing;
                let vel = Vec3::new(rng.range(-v, v), rng.range(-v, v), rng.range(-v, v));
                let om = Vec3::new(rng.range(-w, w), rng.range(-w, w), rng.range(-w, w));
                b.grain_moving(x, vel, om, r, m);
            }
        }
    }
    let mu = material.friction;
    b.wall(Wall::new("floor", Vec3::ZERO, Vec3::Y, mu));
    b.wall(Wall::new("top", Vec3::new(0.0, l, 0.0), -Vec3::Y, mu));
    b.wall(Wall::new("x0", Vec3::ZERO, Vec3::X, mu));
    b.wall(Wall::new("x1", Vec3::new(l, 0.0, 0.0), -Vec3::X, mu));
    b.wall(Wall::new("z0", Vec3::ZERO, Vec3::Z, mu));
    b.wall(Wall::new("z1", Vec3::new(0.0, 0.0, l), -Vec3::Z, mu));
    b
}

/// A frictional, damped grain material: e = 0.5, μ = 0.5, the defaults otherwise.
pub fn frictional() -> Material {
    Material { restitution: 0.5, friction: 0.5, ..Default::default() }
}

/// An empty scratch folder `name` of this test process under the system's temporary folder
/// (whatever was there is removed; the folder itself is created by its user).
pub fn scratch(name: &str) -> std::path::PathBuf {
    let exe = std::env::current_exe().ok();
    let test = exe.as_ref().and_then(|e| e.file_stem()).map_or("test".into(), |s| s.to_string_lossy().into_owned());
    let d = std::env::temp_dir().join(format!("grainlab-{test}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Total mechanical energy: kinetic + Hertz elastic + gravitational (J).
pub fn total_energy(w: &grainlab::sim::World) -> Real {
    w.particles().kinetic_energy() + w.elastic_energy() + w.potential_energy()
}

/// The small drag of the drag tests: a 400-grain bed in a 30 × 10 mm box, a 4 mm intruder 5 mm
/// deep starting at x = 9 mm, moving at 0.05 m/s (the distance and the sampling are each test's).
pub const SMALL_DRAG: [(&str, &str); 6] = [
    ("count", "400"),
    ("length", "0.03"),
    ("intruder_diameter", "4e-3"),
    ("intruder_depth", "5e-3"),
    ("intruder_start", "9e-3"),
    ("intruder_speed", "0.05"),
];

/// [`SMALL_DRAG`] and `more` as the command line's `--set key=value` arguments.
pub fn small_drag_args(more: &[(&str, &str)]) -> Vec<String> {
    set_args(SMALL_DRAG.iter().chain(more))
}

/// The small drag of the command-line drag tests, whose bed is deep enough for its Janssen fit so
/// that F* is determined (the sweep fits it): a 400-grain bed in a 20 × 10 mm box (about 20 mm
/// deep, where [`SMALL_DRAG`]'s 30 mm box holds about 13 mm), a 3 mm rod 5 mm deep from x = 5 mm,
/// dragged 8 mm at 0.05 m/s and sampled every 5 steps.
pub const FITTED_DRAG: [(&str, &str); 8] = [
    ("count", "400"),
    ("length", "0.02"),
    ("intruder_diameter", "3e-3"),
    ("intruder_depth", "5e-3"),
    ("intruder_start", "5e-3"),
    ("drag_distance", "8e-3"),
    ("intruder_speed", "0.05"),
    ("force_sample_every", "5"),
];

/// `pairs` as the command line's `--set key=value` arguments.
pub fn set_args<'a>(pairs: impl IntoIterator<Item = &'a (&'a str, &'a str)>) -> Vec<String> {
    pairs.into_iter().flat_map(|(k, v)| ["--set".to_string(), format!("{k}={v}")]).collect()
}
