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
use serde_json::{Value, json};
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
    Material {
        youngs_modulus: e,
        poisson_ratio: 0.3,
        density: 2500.0,
        restitution,
        friction: 0.5,
        shear_strength: None,
        rolling_friction: 0.0,
    }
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
    p.dt = Some(f * critical);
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
    /// Measure an experiment instead: silo or drag (or a TOML file of one), with the keys of
    /// `--set`, at every E of `--youngs` and dt fraction of `--dt-fractions`, on every bed of
    /// `--seeds`: its reported figures against the stiffest, finest setting, over the scatter
    /// between its beds.
    #[arg(long, value_name = "SCENE")]
    pub experiment: Option<String>,
    #[command(flatten)]
    pub set: super::args::SetArgs,
    /// The experiment's Young's moduli E (Pa), comma-separated.
    #[arg(long, value_delimiter = ',', num_args = 1.., default_value = "1e6,1e7,1e8")]
    pub youngs: Vec<Real>,
    /// The experiment's time steps as fractions of its grains' critical step, comma-separated.
    #[arg(long, value_delimiter = ',', num_args = 1.., default_value = "0.05,0.1,0.2,0.3,0.4")]
    pub dt_fractions: Vec<Real>,
    /// The experiment's beds (seeds of the pour), comma-separated: every setting runs on each.
    #[arg(long, value_delimiter = ',', num_args = 1.., default_value = "1,2,3")]
    pub seeds: Vec<u64>,
    /// The experiment's runs at once (default: the machine's cores).
    #[arg(long)]
    pub jobs: Option<usize>,
}

/// Runs the sweep, writes DIR/tradeoff.csv and DIR/tradeoff.png, prints the Pareto fronts (or,
/// with `--experiment`, the experiment's study).
pub fn tradeoff(a: &TradeoffArgs) -> Result<()> {
    if let Some(scene) = &a.experiment {
        return experiment(a, scene);
    }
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

/// The figures an experiment reports, by their summary.json paths, with a short name.
fn reported(scene: &str) -> &'static [(&'static str, &'static str)] {
    match scene {
        "drag" => &[("F", "/drag_force"), ("F*", "/F_star")],
        _ => &[("σ0", "/janssen/sigma0_fit"), ("y0", "/janssen/y0_fit"), ("K", "/janssen/K_measured")],
    }
}

/// One setting of the study over its beds.
struct Setting {
    youngs_modulus: Real,
    fraction: Real,
    dt: Real,
    /// Per reported figure: the mean over the beds, their standard deviation, how many.
    stats: Vec<(Real, Real, usize)>,
    /// Mean wall time of a run (s) and its steps.
    seconds: Real,
    steps: Real,
}

/// `tradeoff --experiment SCENE`: the scene at each (E, dt fraction) on each seed, run as
/// `grainlab run` processes (resumable, as the sweep's points). The reference is the stiffest E at
/// the finest fraction; a setting's shift in a figure is its mean over the beds minus the
/// reference's, over the reference's scatter between beds (their standard deviation). The budget
/// is a third of that scatter; the chosen setting is the cheapest (fewest steps) whose every shift
/// is within it.
/// With n beds a shift is itself uncertain by about the scatter × √(2/n), which the output gives
/// beside each shift: with three beds a shift cannot be shown to be below a third of the scatter.
fn experiment(a: &TradeoffArgs, scene_arg: &str) -> Result<()> {
    use super::points::{Batch, Job, read_summary};
    let (entry, file_pairs) = super::scene_file::resolve(scene_arg, &[])?;
    if !["silo", "drag"].contains(&entry.name) {
        return Err(Error::Scene(format!("tradeoff --experiment: the scene `{}` is not studied; valid: silo, drag", entry.name)));
    }
    let check_list = |name: &str, v: &[Real], ok: fn(Real) -> bool, valid: &str| -> Result<()> {
        match v.iter().find(|x| !ok(**x)) {
            Some(x) => Err(Error::InvalidParameter { name: name.into(), value: x.to_string(), valid: valid.into() }),
            None => Ok(()),
        }
    };
    check_list("youngs", &a.youngs, |e| e.is_finite() && e > 0.0, "Young's moduli > 0 Pa")?;
    check_list("dt-fractions", &a.dt_fractions, |f| f.is_finite() && f > 0.0 && f <= 1.0, "fractions of the critical step, 0 < f ≤ 1")?;
    // The bed's parameters, to find each E's critical step (the bed's grain–grain limit; a drag's
    // rod, a wall of infinite mass, may have a shorter one: max_dt_fraction = 1 lets the study go
    // past the allowed fraction, as it is there to do).
    let mut pairs = file_pairs.clone();
    for s in &a.set.set {
        let (k, v) = crate::scene::params::split_assignment(s)?;
        pairs.push((k.to_string(), v.to_string()));
    }
    let bed = |e: Real| -> Result<SiloParams> {
        let mut bed = if entry.name == "drag" {
            let mut d = crate::scene::drag::DragParams::default();
            d.set_all(pairs.iter().map(|(k, v)| (k.as_str(), v.as_str())))?;
            d.bed
        } else {
            let mut p = SiloParams::default();
            p.set_all(pairs.iter().map(|(k, v)| (k.as_str(), v.as_str())))?;
            p
        };
        bed.material.youngs_modulus = e;
        Ok(bed)
    };
    let mut jobs = Vec::new();
    let mut settings: Vec<(Real, Real, Real)> = Vec::new();
    for &e in &a.youngs {
        let (critical, _) = bed(e)?.critical_step()?;
        for &f in &a.dt_fractions {
            let dt = f * critical;
            settings.push((e, f, dt));
            for &seed in &a.seeds {
                jobs.push(Job {
                    name: format!("E={e:e}_f={f}_seed={seed}"),
                    sets: vec![format!("youngs_modulus={e:e}"), format!("dt={dt:e}"), "max_dt_fraction=1".into(), format!("seed={seed}")],
                });
            }
        }
    }
    let dir = a.out.join("runs");
    super::io::create_dir(&dir)?;
    let scene = super::args::SceneArgs { scene: scene_arg.to_string(), set: a.set.clone(), packing: Default::default() };
    let batch = Batch {
        entry,
        file_pairs: &file_pairs,
        scene: &scene,
        dir: &dir,
        jobs: a.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
        state_every: 300,
        rerun_changed: false,
        label: "tradeoff",
    };
    let started = Instant::now();
    let failures = super::points::run(&batch, &jobs)?;
    if !failures.is_empty() {
        return Err(Error::Scene(format!("{} of {} runs failed:\n{}", failures.len(), jobs.len(), failures.join("\n"))));
    }
    let figures = reported(entry.name);
    let mut runs_csv = String::from("youngs_modulus_Pa,dt_fraction,dt_s,seed,steps,wall_seconds_s");
    for (name, path) in figures {
        runs_csv.push_str(&format!(",{}", path.rsplit('/').next().unwrap_or(name)));
    }
    runs_csv.push('\n');
    let mut table = Vec::new();
    for &(e, f, dt) in &settings {
        let mut values: Vec<Vec<Real>> = vec![Vec::new(); figures.len()];
        let (mut seconds, mut steps) = (0.0, 0.0);
        for &seed in &a.seeds {
            let v = read_summary(&dir.join(format!("E={e:e}_f={f}_seed={seed}")))?;
            let (secs, n) = (v["wall_seconds"].as_f64().unwrap_or(Real::NAN), v["steps"].as_f64().unwrap_or(Real::NAN));
            seconds += secs / a.seeds.len() as Real;
            steps += n / a.seeds.len() as Real;
            runs_csv.push_str(&format!("{e:e},{f},{dt:e},{seed},{n},{secs}"));
            for (k, (_, path)) in figures.iter().enumerate() {
                let x = v.pointer(path).and_then(Value::as_f64).unwrap_or(Real::NAN);
                values[k].push(x);
                runs_csv.push_str(&format!(",{}", if x.is_finite() { x.to_string() } else { String::new() }));
            }
            runs_csv.push('\n');
        }
        let stats = values
            .iter()
            .map(|v| {
                let v: Vec<Real> = v.iter().copied().filter(|x| x.is_finite()).collect();
                let n = v.len();
                let mean = v.iter().sum::<Real>() / n.max(1) as Real;
                let sd = if n > 1 { (v.iter().map(|x| (x - mean).powi(2)).sum::<Real>() / (n - 1) as Real).sqrt() } else { Real::NAN };
                (if n > 0 { mean } else { Real::NAN }, sd, n)
            })
            .collect();
        table.push(Setting { youngs_modulus: e, fraction: f, dt, stats, seconds, steps });
    }
    super::io::write(&a.out.join("runs.csv"), runs_csv)?;
    let e_max = a.youngs.iter().copied().fold(0.0, Real::max);
    let f_min = a.dt_fractions.iter().copied().fold(1.0, Real::min);
    let reference = table.iter().position(|s| s.youngs_modulus == e_max && s.fraction == f_min).expect("the reference is a setting");
    let r = &table[reference];
    // Per setting and figure: the shift over the reference's scatter, and its own uncertainty.
    let shift = |s: &Setting, k: usize| -> (Real, Real) {
        let (m, sd, n) = s.stats[k];
        let (m0, sd0, n0) = r.stats[k];
        let err = (sd * sd / n as Real + sd0 * sd0 / n0 as Real).sqrt();
        ((m - m0) / sd0, err / sd0)
    };
    let mut settings_csv = String::from("youngs_modulus_Pa,dt_fraction,dt_s,steps,wall_seconds_s");
    for (name, path) in figures {
        let key = path.rsplit('/').next().unwrap_or(name);
        settings_csv.push_str(&format!(",{key}_mean,{key}_sd,{key}_shift_over_scatter,{key}_shift_err_over_scatter"));
    }
    settings_csv.push_str(",largest_shift_over_scatter\n");
    let mut rows = Vec::new();
    for s in &table {
        settings_csv.push_str(&format!("{:e},{},{:e},{},{}", s.youngs_modulus, s.fraction, s.dt, s.steps, s.seconds));
        let mut worst: Real = 0.0;
        let mut per = serde_json::Map::new();
        for (k, (name, _)) in figures.iter().enumerate() {
            let (z, ze) = shift(s, k);
            // A figure the setting or the reference lacks (an undetermined fit) rules it out.
            worst = if z.is_finite() { worst.max(z.abs()) } else { Real::INFINITY };
            settings_csv.push_str(&format!(",{},{},{},{}", s.stats[k].0, s.stats[k].1, z, ze));
            per.insert(name.to_string(), json!({ "mean": s.stats[k].0, "sd": s.stats[k].1, "beds": s.stats[k].2, "shift_over_scatter": z, "shift_err_over_scatter": ze }));
        }
        settings_csv.push_str(&format!(",{worst}\n"));
        rows.push((s, worst, per));
    }
    super::io::write(&a.out.join("settings.csv"), settings_csv)?;
    let within: Vec<&(&Setting, Real, serde_json::Map<String, Value>)> = rows.iter().filter(|r| r.1 < 1.0 / 3.0).collect();
    // Cheapest by steps, which the machine's load does not change (a step's cost hardly depends
    // on E or dt).
    let chosen = within.iter().min_by(|x, y| x.0.steps.total_cmp(&y.0.steps));
    let show = |s: &Setting, worst: Real, per: &serde_json::Map<String, Value>| {
        json!({ "youngs_modulus": s.youngs_modulus, "dt_fraction": s.fraction, "dt": s.dt, "steps": s.steps,
                "wall_seconds": s.seconds, "largest_shift_over_scatter": worst, "figures": per })
    };
    let scatter: serde_json::Map<String, Value> = figures
        .iter()
        .enumerate()
        .map(|(k, (name, _))| (name.to_string(), json!({ "mean": r.stats[k].0, "sd_between_beds": r.stats[k].1, "beds": r.stats[k].2 })))
        .collect();
    let summary = json!({
        "scene": entry.name,
        "set": a.set.set,
        "seeds": a.seeds,
        "reference": { "youngs_modulus": r.youngs_modulus, "dt_fraction": r.fraction, "dt": r.dt, "figures": scatter },
        "chosen": chosen.map(|c| show(c.0, c.1, &c.2)),
        "settings": rows.iter().map(|(s, w, per)| show(s, *w, per)).collect::<Vec<_>>(),
        "wall_seconds_total": started.elapsed().as_secs_f64(),
        "note": format!("shift: a setting's mean over its {} beds minus the reference's, over the reference's standard deviation between beds; its error, shift_err_over_scatter, is about sqrt(2/{}) = {:.2} of the scatter, so a shift below a third of the scatter is within the budget by its estimate, not shown to be. chosen: the cheapest setting (fewest steps; wall times are measured with the runs sharing the machine) whose every shift is below a third of the scatter; the reference itself counts", a.seeds.len(), a.seeds.len(), (2.0 / a.seeds.len() as Real).sqrt()),
    });
    super::io::write(&a.out.join("tradeoff.json"), serde_json::to_string_pretty(&summary).unwrap())?;
    let mut curves: Vec<(String, Vec<(Real, Real)>)> = Vec::new();
    for &e in &a.youngs {
        // The reference's own shift is 0 by definition, and left off the logarithmic axis.
        let line =
            rows.iter().filter(|r| r.0.youngs_modulus == e && !std::ptr::eq(r.0, &table[reference])).map(|r| (r.0.seconds, r.1)).collect();
        curves.push((format!("E = {e:.0e} Pa (dt/t_c falling to the right)"), line));
    }
    let title = format!(
        "{}: the largest shift of {} from E = {e_max:.0e} Pa, dt = {f_min} t_c",
        entry.name,
        figures.iter().map(|f| f.0).collect::<Vec<_>>().join(", ")
    );
    super::plot::experiment_tradeoff_png(&a.out.join("tradeoff.png"), &title, &curves)?;
    println!("{}", serde_json::to_string(&json!({ "chosen": summary["chosen"], "reference": summary["reference"] })).unwrap());
    Ok(())
}
