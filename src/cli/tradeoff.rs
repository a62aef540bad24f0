//! `grainlab tradeoff`: run time against error, sweeping the time step (as a fraction of the
//! critical step) and the grain stiffness E.
//!
//! (a) Impact of a silo grain (r = 1 mm, ρ = 2500 kg/m³, ν = 0.3) on a wall at 0.3 m/s (the pour's
//!     impact speed below; at 1 m/s grains of 1e5 Pa overlap by 0.38 R, past the guard): relative
//!     errors of the contact time and peak overlap (e = 1) against Hertz, and of the restitution
//!     (e = 0.5) against its target; the largest of the three is the point's error.
//! (b) A small silo (`--silo-count` grains in a box of 5 × 5 diameters, rained at 0.2 m/s from 2 d,
//!     walls slid 1 d at 0.02 m/s): σ0 (fitted) and K against the stiffest, finest run of the sweep;
//!     the larger relative error is the point's error.

use crate::analysis::janssen;
use crate::error::{Error, Result};
use crate::math::Real;
use crate::scene::SceneParams;
use crate::scene::impact::ImpactParams;
use crate::scene::silo::{Silo, SiloParams};
use crate::sim::Material;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

/// One point of the sweep.
#[derive(Clone, Debug)]
pub struct Point {
    /// "dt" or "E".
    pub knob: &'static str,
    /// Young's modulus (Pa).
    pub youngs_modulus: Real,
    /// dt / critical step.
    pub dt_fraction: Real,
    /// Time step (s).
    pub dt: Real,
    /// Impact: largest relative error, and its wall time (s).
    pub impact_error: Real,
    /// Impact wall time (s).
    pub impact_seconds: Real,
    /// Silo: σ0 fit (Pa), K, wall time (s); errors filled against the reference.
    pub sigma0: Real,
    /// Measured K.
    pub k: Real,
    /// Silo wall time (s).
    pub silo_seconds: Real,
    /// Silo: largest relative error of σ0 and K against the reference.
    pub silo_error: Real,
}

fn grain(e: Real, restitution: Real) -> Material {
    Material { youngs_modulus: e, poisson_ratio: 0.3, density: 2500.0, restitution, friction: 0.5, shear_strength: None }
}

fn impact_point(e: Real, f: Real) -> Result<(Real, Real, Real)> {
    // The sweep studies the integrator up to its limit, past the fraction a run is allowed.
    let base = |rest: Real| ImpactParams { radius: 1e-3, material: grain(e, rest), speed: 0.3, max_dt_fraction: 1.0, ..Default::default() };
    // The damped variant has the smaller critical step (the dashpot shortens it).
    let (critical, _) = base(0.5).build()?.critical_step().limit();
    let dt = f * critical;
    let start = Instant::now();
    let mut elastic = base(1.0);
    elastic.dt = Some(dt);
    let r = elastic.run()?;
    let mut damped = base(0.5);
    damped.dt = Some(dt);
    let d = damped.run()?;
    let seconds = start.elapsed().as_secs_f64();
    let err = crate::math::rel_err(r.contact_duration, r.hertz.duration)
        .max(crate::math::rel_err(r.max_overlap, r.hertz.max_overlap))
        .max(crate::math::rel_err(d.restitution, 0.5));
    Ok((err, seconds, dt))
}

fn silo_point(e: Real, f: Real, count: u64) -> Result<(Real, Real, Real)> {
    silo_point_seed(e, f, count, 3)
}

fn silo_point_seed(e: Real, f: Real, count: u64, seed: u64) -> Result<(Real, Real, Real)> {
    let mut p = SiloParams::default();
    p.set_all([
        ("count", count.to_string().as_str()),
        ("length", "0.01"),
        ("width", "0.01"),
        ("seed", seed.to_string().as_str()),
        ("pour_speed", "0.2"),
        ("drop_height", "4e-3"),
        ("batch_fraction", "0.5"),
        ("mobilize_speed", "0.02"),
    ])?;
    p.material.youngs_modulus = e;
    p.max_dt_fraction = 1.0;
    let (critical, _) = p.critical_step()?;
    p.dt = f * critical;
    let start = Instant::now();
    let mut silo = Silo::new(p)?;
    silo.run(2000, &mut |_| {})?;
    let seconds = start.elapsed().as_secs_f64();
    let profile = silo.profile()?;
    let analysis = janssen::analyse(&profile);
    let fit = analysis.fit.map_err(|why| Error::Scene(format!("tradeoff: the silo's Janssen fit: {why}")))?;
    let k = analysis.k;
    Ok((fit.sigma0, k, seconds))
}

/// The options of `grainlab tradeoff`.
#[derive(clap::Args, Debug)]
pub struct TradeoffArgs {
    /// Output folder.
    #[arg(long, default_value = "out/tradeoff")]
    pub out: PathBuf,
    /// Two points per knob (for the test suite).
    #[arg(long)]
    pub quick: bool,
    /// Grains of the small silo of each point.
    #[arg(long, default_value_t = 500, value_parser = clap::value_parser!(u64).range(1..))]
    pub silo_count: u64,
}

/// Runs the sweep, writes DIR/tradeoff.csv and DIR/tradeoff.png, prints the Pareto fronts.
pub fn tradeoff(a: &TradeoffArgs) -> Result<()> {
    let (out, quick, silo_count) = (a.out.as_path(), a.quick, a.silo_count);
    super::io::create_dir(out)?;
    let (es, fs): (Vec<Real>, Vec<Real>) =
        if quick { (vec![1e5, 1e7], vec![0.1, 0.4]) } else { (vec![1e5, 1e6, 1e7, 1e8, 1e9], vec![0.05, 0.1, 0.2, 0.4, 0.8]) };
    let (e_mid, f_mid) = (1e7, 0.2);
    let mut plan: Vec<(&'static str, Real, Real)> = fs.iter().map(|f| ("dt", e_mid, *f)).collect();
    plan.extend(es.iter().map(|e| ("E", *e, f_mid)));
    // The reference: stiffest grains at the finest step of the sweep.
    let reference = (es.iter().copied().fold(0.0, Real::max), fs.iter().copied().fold(1.0, Real::min));
    let bar = ProgressBar::new(plan.len() as u64 + 1);
    bar.set_style(ProgressStyle::with_template("tradeoff {bar:30} {pos}/{len} {msg}").unwrap());
    bar.set_message(format!("reference E = {:.0e} Pa, dt = {} × critical", reference.0, reference.1));
    let (ref_s0, ref_k, ref_secs) = silo_point(reference.0, reference.1, silo_count)?;
    // The noise floor: the same reference poured with another seed.
    let (alt_s0, alt_k, _) = silo_point_seed(reference.0, reference.1, silo_count, 4)?;
    let noise = crate::math::rel_err(alt_s0, ref_s0).max(crate::math::rel_err(alt_k, ref_k));
    bar.inc(1);
    let mut points = Vec::new();
    for (knob, e, f) in plan {
        bar.set_message(format!("{knob}: E = {e:.0e} Pa, dt = {f} × critical"));
        let (impact_error, impact_seconds, dt) = impact_point(e, f)?;
        let (sigma0, k, silo_seconds) = silo_point(e, f, silo_count)?;
        let silo_error = crate::math::rel_err(sigma0, ref_s0).max(crate::math::rel_err(k, ref_k));
        points.push(Point {
            knob,
            youngs_modulus: e,
            dt_fraction: f,
            dt,
            impact_error,
            impact_seconds,
            sigma0,
            k,
            silo_seconds,
            silo_error,
        });
        bar.inc(1);
    }
    bar.finish_and_clear();
    // impact_seconds_s and silo_seconds_s are wall-clock times; the errors are relative.
    let mut csv =
        String::from("knob,youngs_modulus_Pa,dt_fraction,dt_s,impact_error,impact_seconds_s,sigma0_Pa,K,silo_seconds_s,silo_error\n");
    for p in &points {
        csv.push_str(&format!(
            "{},{:e},{},{:e},{:e},{:e},{:.3},{:.4},{:.3},{:e}\n",
            p.knob, p.youngs_modulus, p.dt_fraction, p.dt, p.impact_error, p.impact_seconds, p.sigma0, p.k, p.silo_seconds, p.silo_error
        ));
    }
    super::io::write(&out.join("tradeoff.csv"), csv)?;
    let series = |get: fn(&Point) -> (Real, Real)| -> Vec<(&'static str, Real, Real)> {
        points.iter().map(|p| (p.knob, get(p).0, get(p).1)).collect()
    };
    super::plot::tradeoff_png(
        &out.join("tradeoff.png"),
        [
            ("impact: largest error of t_c, δ_max, e", series(|p| (p.impact_seconds, p.impact_error))),
            ("silo: error of σ0 and K vs the reference", series(|p| (p.silo_seconds, p.silo_error))),
        ],
    )?;
    let front = |err: fn(&Point) -> Real, secs: fn(&Point) -> Real| -> Vec<&Point> {
        let mut f: Vec<&Point> = points
            .iter()
            .filter(|p| !points.iter().any(|q| (secs(q) < secs(p) && err(q) <= err(p)) || (secs(q) <= secs(p) && err(q) < err(p))))
            .collect();
        f.sort_by(|a, b| secs(a).total_cmp(&secs(b)));
        f
    };
    let show = |p: &Point| {
        json!({ "knob": p.knob, "youngs_modulus": p.youngs_modulus, "dt_fraction": p.dt_fraction, "dt": p.dt,
        "impact_error": p.impact_error, "silo_error": p.silo_error, "silo_seconds": p.silo_seconds, "sigma0": p.sigma0, "K": p.k })
    };
    let summary = json!({
        "reference": { "youngs_modulus": reference.0, "dt_fraction": reference.1, "sigma0": ref_s0, "K": ref_k, "silo_seconds": ref_secs },
        "silo_seed_noise": { "sigma0_other_seed": alt_s0, "K_other_seed": alt_k, "relative": noise,
            "note": "the same reference with another seed: silo errors below this are packing-to-packing variability, not discretisation" },
        "pareto_silo": front(|p| p.silo_error, |p| p.silo_seconds).into_iter().map(show).collect::<Vec<_>>(),
        "pareto_impact": front(|p| p.impact_error, |p| p.impact_seconds).into_iter().map(show).collect::<Vec<_>>(),
    });
    super::io::write(&out.join("tradeoff.json"), serde_json::to_string_pretty(&summary).unwrap())?;
    println!("{}", serde_json::to_string_pretty(&summary).unwrap());
    Ok(())
}
