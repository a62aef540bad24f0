//! `grainlab bench`: throughput of the step on a settled packing.

use super::args::{SetArgs, Up, read_packing};
use crate::error::{Error, Result};
use crate::scene::SceneParams;
use crate::scene::params::split_assignment;
use crate::scene::silo::SiloParams;
use crate::sim::Simd;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;
use std::path::PathBuf;

/// How the wide pair pass loads grain data.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Gathers {
    /// Whichever measures faster on this processor.
    Auto,
    /// By hardware gathers.
    On,
    /// One load per lane.
    Off,
}

/// The options of `grainlab bench`.
#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    /// Packing file (`x y z r` per line).
    #[arg(long)]
    pub packing: PathBuf,
    /// The vertical axis of the packing file.
    #[arg(long, value_enum, default_value_t = Up::Y)]
    pub packing_up: Up,
    /// Steps to time.
    #[arg(long, default_value_t = 1000, value_parser = clap::value_parser!(u64).range(1..))]
    pub steps: u64,
    /// Worker threads (1 without the `parallel` feature).
    #[arg(long, default_value_t = 1, value_parser = threads)]
    pub threads: usize,
    /// Record per-contact forces every step (what a stress profile needs).
    #[arg(long)]
    pub record_forces: bool,
    /// Turn off the skips (tangential stage without friction, rebuilds only on the skin).
    #[arg(long)]
    pub no_skips: bool,
    /// The vector lanes of the passes: `auto` is the widest the processor has, or
    /// `GRAINLAB_SIMD`. The same results on every path; forcing one measures what the wide ones
    /// buy. A path the processor lacks is an error.
    #[arg(long, value_enum, default_value_t = Simd::Auto)]
    pub simd: Simd,
    /// How the wide pair pass loads grain data (the same results).
    #[arg(long, value_enum, default_value_t = Gathers::Auto)]
    pub gathers: Gathers,
    /// Tile the packing NX×NZ times side by side (the box grows to NX·L × NZ·W), e.g. `4x4`.
    #[arg(long, default_value = "1x1")]
    pub replicate: String,
    /// Put a rigid intruder in, as the drag scene does: a horizontal cylinder of this diameter (m)
    /// across the width, its centre at half the grains' height and at x = L/4, dragged along +x
    /// at 0.02 m/s with the wall friction (the grains it overlaps are left out). Its stage is
    /// timed as `bodies`.
    #[arg(long)]
    pub intruder: Option<f64>,
    /// Silo parameter overrides.
    #[command(flatten)]
    pub set: SetArgs,
}

fn threads(s: &str) -> std::result::Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if (1..=crate::sim::MAX_THREADS).contains(&n) => Ok(n),
        _ => Err(format!("{s} is not a thread count (valid: 1 to {})", crate::sim::MAX_THREADS)),
    }
}

/// Steps the packing `steps` times and prints one JSON line.
pub fn bench(args: &BenchArgs) -> Result<()> {
    let BenchArgs { packing, packing_up, steps, threads, replicate, set, record_forces: record, no_skips, simd, gathers, intruder } = args;
    let (steps, threads, record, no_skips) = (*steps, *threads, *record, *no_skips);
    let gathers = match gathers {
        Gathers::On => Some(true),
        Gathers::Off => Some(false),
        Gathers::Auto => None,
    };
    let tiles = replicate
        .split_once('x')
        .and_then(|(a, b)| Some((a.parse::<usize>().ok()?, b.parse::<usize>().ok()?)))
        .filter(|(a, b)| *a >= 1 && *b >= 1)
        .ok_or_else(|| Error::InvalidParameter {
            name: "replicate".into(),
            value: replicate.into(),
            valid: "NXxNZ with NX, NZ ≥ 1, e.g. 4x4".into(),
        })?;
    let mut p = SiloParams { threads, ..Default::default() };
    for s in &set.set {
        let (k, v) = split_assignment(s)?;
        p.set(k, v)?;
    }
    let base = read_packing(packing, *packing_up)?;
    let mut grains = crate::scene::packing::tile(&base, tiles, p.length, p.width);
    p.length *= tiles.0 as f64;
    p.width *= tiles.1 as f64;
    // As LIGGGHTS sorts its atoms: grains near in space, near in memory (tiles would otherwise
    // lie one after the other, each tile's grains far in memory from their neighbours across a seam).
    crate::scene::packing::spatial_order(&mut grains);
    let mut config = p.config();
    config.record_forces = record;
    config.simd = *simd;
    config.hardware_gathers = gathers;
    if no_skips {
        config.skips = crate::sim::Skips { frictionless_tangential: false, rebuild_on_skin: false, uniform_grains: false };
    }
    let body = intruder.map(|d| intruder_body(d, &grains, &p)).transpose()?;
    if let Some(b) = &body {
        grains.retain(|&(x, r)| b.gap(x, r) >= 0.0);
    }
    let mut world = p.world_from_packing_with(&grains, config)?;
    if let Some(b) = body {
        world.add_body(b)?;
    }
    world.set_timing(true);
    let bar = ProgressBar::new(steps);
    bar.set_style(ProgressStyle::with_template("bench {bar:30} {pos}/{len} steps {per_sec}").unwrap());
    let start = std::time::Instant::now();
    let chunk = 100.max(steps / 100);
    let mut done = 0;
    while done < steps {
        let n = chunk.min(steps - done);
        world.run(n)?;
        done += n;
        bar.set_position(done);
    }
    let seconds = start.elapsed().as_secs_f64();
    bar.finish_and_clear();
    let n = world.particles().len();
    let st = world.stats();
    let t = world.timers();
    let line = json!({
        "particles": n,
        "replicate": replicate,
        "record_forces": record,
        "skips": !no_skips,
        "steps": steps,
        "threads": threads,
        "lanes": world.pair_lanes(),
        "gathers": world.hardware_gathers(),
        "simd": world.simd_path().to_string(),
        "simd_available": crate::sim::simd::available().iter().map(|p| p.to_string()).collect::<Vec<_>>(),
        "cpu": crate::sim::simd::cpu_model(),
        "seconds": seconds,
        "particle_steps_per_s": n as f64 * steps as f64 / seconds,
        "contacts_per_particle": (2 * st.contacts + st.wall_contacts) as f64 / n as f64,
        "candidate_pairs_per_particle": world.pairs().len() as f64 / n as f64,
        "bytes_per_particle": world.heap_bytes() as f64 / n as f64,
        "checkpoint_bytes_per_particle": world.checkpoint_bytes() as f64 / n as f64,
        "rebuilds": st.rebuilds,
        "stages": { "neighbours": t.neighbours, "contacts": t.contacts, "walls": t.walls, "bodies": t.bodies, "integration": t.integration, "analysis": t.analysis },
    });
    println!("{line}");
    Ok(())
}

/// The drag scene's intruder for `bench --intruder D`.
fn intruder_body(diameter: f64, grains: &[(crate::Vec3, f64)], p: &SiloParams) -> Result<crate::sim::body::Body> {
    use crate::sim::body::{Body, Motion, Shape};
    crate::error::check(
        "intruder",
        diameter,
        diameter.is_finite() && diameter > 0.0 && diameter < p.length / 2.0,
        &format!("0 < D < L/2 = {:.3e} m", p.length / 2.0),
    )?;
    let top = grains.iter().map(|(x, r)| x.y + r).fold(0.0, f64::max);
    let centre = crate::Vec3::new(0.25 * p.length, 0.5 * top, 0.5 * p.width);
    let motion = Motion { velocity: crate::Vec3::new(0.02, 0.0, 0.0), ramp: 0.0, start: 0.0 };
    let mut body = Body::new(Shape::Cylinder { radius: 0.5 * diameter }, centre, motion, p.wall_friction);
    body.material = Some(0);
    Ok(body)
}
