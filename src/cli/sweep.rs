//! `grainlab sweep drag`: one drag run per point of a μ_w × μ_g (× μ_i) grid and per seed of its
//! bed, N at once, each a `grainlab run drag` of its own (deterministic: the same numbers whatever
//! N), resumable (a point whose summary exists is never run again), and the fit of the course's
//! law of F* to the grid (to the mean over the seeds at each point, with the scatter between beds
//! in its error).

use crate::analysis::drag::{LawFit, SweepPoint, fit_law, gaussian_f_statistic, law};
use crate::analysis::tables::{csv_field, with_unit};
use crate::error::{Error, Result};
use crate::math::Real;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};

/// The options of `grainlab sweep drag`.
#[derive(clap::Args, Debug)]
pub struct SweepArgs {
    /// The scene swept (drag, or a TOML file of it), the keys of every point (`--set`) and the
    /// packing every point's bed starts from, if any.
    #[command(flatten)]
    pub scene: super::args::SceneArgs,
    /// Wall frictions μ_w, comma-separated.
    #[arg(long, value_delimiter = ',', num_args = 1..)]
    pub mu_w: Vec<Real>,
    /// Grain frictions μ_g, comma-separated.
    #[arg(long, value_delimiter = ',', num_args = 1..)]
    pub mu_g: Vec<Real>,
    /// Intruder frictions μ_i, comma-separated (default: each point's μ_w).
    #[arg(long, value_delimiter = ',', num_args = 1..)]
    pub mu_i: Vec<Real>,
    /// Seeds of the bed's pour, comma-separated: each point is run once per seed, on a bed poured
    /// anew (default: the scene's seed, one bed per point).
    #[arg(long, value_delimiter = ',', num_args = 1..)]
    pub seeds: Vec<u64>,
    /// Points run at once (default: the machine's cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Print one `grainlab run drag` line per point (for GNU parallel or a job array) and stop.
    #[arg(long)]
    pub emit_commands: bool,
    /// Merge these output folders (points run elsewhere) instead of running: each point's folder
    /// must hold its summary, no point may come twice, and every point must have been run with
    /// the same parameters but the swept frictions.
    #[arg(long, num_args = 1..)]
    pub collect: Vec<PathBuf>,
    /// Wall-clock seconds between two writes of each point's state file, from which an
    /// interrupted point goes on (`run --state-every`).
    #[arg(long, value_name = "SECONDS", default_value_t = 300)]
    pub state_every: u64,
    /// Run again the finished points whose parameters differ from the ones asked for (otherwise
    /// the sweep refuses them, naming what differs).
    #[arg(long)]
    pub rerun_changed: bool,
    /// Output folder: points/, sweep.csv (one row per run), means.csv (one per point, over its
    /// seeds), fit.json, fit.csv, sweep.png.
    #[arg(long)]
    pub out: PathBuf,
}

/// One point of the grid.
#[derive(Clone, Debug, PartialEq)]
struct Point {
    mu_w: Real,
    mu_g: Real,
    mu_i: Option<Real>,
    /// The bed's seed, when the sweep names seeds.
    seed: Option<u64>,
}

impl Point {
    fn name(&self) -> String {
        let mut s = format!("mu_w={}_mu_g={}", self.mu_w, self.mu_g);
        if let Some(i) = self.mu_i {
            s.push_str(&format!("_mu_i={i}"));
        }
        if let Some(seed) = self.seed {
            s.push_str(&format!("_seed={seed}"));
        }
        s
    }
    fn sets(&self) -> Vec<String> {
        let mut v = vec![format!("wall_friction={}", self.mu_w), format!("friction={}", self.mu_g)];
        if let Some(i) = self.mu_i {
            v.push(format!("intruder_friction={i}"));
        }
        if let Some(seed) = self.seed {
            v.push(format!("seed={seed}"));
        }
        v
    }
}

fn grid(a: &SweepArgs) -> Result<Vec<Point>> {
    let check = |name: &str, v: &[Real]| -> Result<()> {
        if v.is_empty() && name != "mu_i" {
            return Err(Error::InvalidParameter {
                name: name.into(),
                value: "none".into(),
                valid: "a comma-separated list of frictions ≥ 0".into(),
            });
        }
        if let Some(x) = v.iter().find(|x| !(x.is_finite() && **x >= 0.0)) {
            return Err(Error::InvalidParameter { name: name.into(), value: x.to_string(), valid: "frictions ≥ 0".into() });
        }
        Ok(())
    };
    check("mu_w", &a.mu_w)?;
    check("mu_g", &a.mu_g)?;
    check("mu_i", &a.mu_i)?;
    if let Some(k) = (1..a.seeds.len()).find(|&k| a.seeds[..k].contains(&a.seeds[k])) {
        return Err(Error::InvalidParameter {
            name: "seeds".into(),
            value: a.seeds[k].to_string(),
            valid: "distinct seeds (this one comes twice)".into(),
        });
    }
    let mu_i: Vec<Option<Real>> = if a.mu_i.is_empty() { vec![None] } else { a.mu_i.iter().map(|x| Some(*x)).collect() };
    let seeds: Vec<Option<u64>> = if a.seeds.is_empty() { vec![None] } else { a.seeds.iter().map(|s| Some(*s)).collect() };
    let mut points = Vec::new();
    for &mu_w in &a.mu_w {
        for &mu_g in &a.mu_g {
            for &mu_i in &mu_i {
                for &seed in &seeds {
                    points.push(Point { mu_w, mu_g, mu_i, seed });
                }
            }
        }
    }
    Ok(points)
}

/// Runs the sweep (or prints its commands, or collects finished points) and writes its outputs.
pub fn sweep(a: &SweepArgs) -> Result<()> {
    let (entry, file_pairs) = super::scene_file::resolve(&a.scene.scene, &[])?;
    if entry.name != "drag" {
        return Err(Error::Scene(format!("sweep: the scene `{}` is not swept; valid sweeps are: drag", entry.name)));
    }
    if !a.collect.is_empty() {
        let mut summaries = Vec::new();
        for dir in &a.collect {
            summaries.extend(read_summaries(dir)?);
        }
        check_collected(&summaries)?;
        super::io::create_dir(&a.out)?;
        let summaries: Vec<Value> = summaries.into_iter().map(|(_, v)| v).collect();
        return write_outputs(&a.out, &summaries, &[]);
    }
    let points = grid(a)?;
    let dir = a.out.join("points");
    if a.emit_commands {
        for p in &points {
            let line = super::points::command_line("grainlab", &a.scene, &p.sets(), &dir.join(p.name()));
            println!("{}", line.iter().map(|s| super::points::shell_quote(s)).collect::<Vec<_>>().join(" "));
        }
        return Ok(());
    }
    let jobs: Vec<super::points::Job> = points.iter().map(|p| super::points::Job { name: p.name(), sets: p.sets() }).collect();
    let batch = super::points::Batch {
        entry,
        file_pairs: &file_pairs,
        scene: &a.scene,
        dir: &dir,
        jobs: a.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
        state_every: a.state_every,
        rerun_changed: a.rerun_changed,
        label: "sweep",
    };
    let failures = super::points::run(&batch, &jobs)?;
    // The outputs of the points that finished, with the failed ones named in fit.json; the sweep
    // then fails, naming them (running it again retries them).
    let finished: Vec<&Point> = points.iter().filter(|p| dir.join(p.name()).join("summary.json").is_file()).collect();
    let summaries = finished.iter().map(|p| super::points::read_summary(&dir.join(p.name()))).collect::<Result<Vec<_>>>()?;
    if !summaries.is_empty() {
        write_outputs(&a.out, &summaries, &failures)?;
    }
    if !failures.is_empty() {
        return Err(Error::Scene(format!(
            "{} of {} points failed (the outputs hold the others; fit.json names these):\n{}",
            failures.len(),
            points.len(),
            failures.join("\n")
        )));
    }
    Ok(())
}

/// The summaries under `dir`, each with its folder: its own, or its points' (a sweep's folder or
/// a folder of points). A point's folder without a summary (an unfinished or failed point) is an
/// error that names it.
fn read_summaries(dir: &Path) -> Result<Vec<(PathBuf, Value)>> {
    if dir.join("summary.json").is_file() {
        return Ok(vec![(dir.to_path_buf(), super::points::read_summary(dir)?)]);
    }
    let base = if dir.join("points").is_dir() { dir.join("points") } else { dir.to_path_buf() };
    let mut names: Vec<PathBuf> = std::fs::read_dir(&base)
        .map_err(|e| super::io::error("read", &base, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    names.sort();
    if let Some(p) = names.iter().find(|p| !p.join("summary.json").is_file()) {
        return Err(Error::Scene(format!("sweep --collect: {} has no summary.json (an unfinished or failed point)", p.display())));
    }
    if names.is_empty() {
        return Err(Error::Scene(format!("sweep --collect: {} holds no points", dir.display())));
    }
    names.into_iter().map(|p| super::points::read_summary(&p).map(|v| (p, v))).collect()
}

/// The swept keys: what may differ between the points of one sweep.
const SWEPT: [&str; 4] = ["wall_friction", "friction", "intruder_friction", "seed"];

/// The seed of a point's bed, from its summary's parameters.
fn seed_of(v: &Value) -> String {
    v["parameters"]["seed"].as_str().unwrap_or("").to_string()
}

/// Refuses a collection whose points come twice or were run with different parameters apart from
/// the swept frictions (and the thread count), naming them.
fn check_collected(points: &[(PathBuf, Value)]) -> Result<()> {
    let key = |v: &Value| (num(v, "mu_w").to_bits(), num(v, "mu_g").to_bits(), num(v, "mu_i").to_bits(), seed_of(v));
    for (k, (a, va)) in points.iter().enumerate() {
        if let Some((b, _)) = points[..k].iter().find(|(_, vb)| key(vb) == key(va)) {
            return Err(Error::Scene(format!(
                "sweep --collect: {} and {} are the same point (mu_w = {}, mu_g = {}, mu_i = {}, seed {})",
                b.display(),
                a.display(),
                num(va, "mu_w"),
                num(va, "mu_g"),
                num(va, "mu_i"),
                seed_of(va)
            )));
        }
    }
    let Some((first, v0)) = points.first() else { return Ok(()) };
    let fixed = |v: &Value| -> Vec<(String, String)> {
        v["parameters"]
            .as_object()
            .map(|m| {
                m.iter()
                    .filter(|(k, _)| !SWEPT.contains(&k.as_str()) && k.as_str() != "threads")
                    .map(|(k, x)| (k.clone(), x.as_str().unwrap_or("").to_string()))
                    .collect()
            })
            .unwrap_or_default()
    };
    let (scene0, p0) = (&v0["scene"], fixed(v0));
    if p0.is_empty() {
        return Err(Error::Scene(format!("sweep --collect: {} records no parameters (run by an older grainlab)", first.display())));
    }
    for (dir, v) in &points[1..] {
        let p = fixed(v);
        let differ: Vec<String> = p0
            .iter()
            .filter_map(|(k, x)| {
                let y = p.iter().find(|(q, _)| q == k).map_or("missing", |(_, y)| y.as_str());
                (x != y).then(|| format!("{k} = {x} / {y}"))
            })
            .collect();
        if &v["scene"] != scene0 || !differ.is_empty() {
            return Err(Error::Scene(format!(
                "sweep --collect: {} and {} are points of different sweeps ({}): one sweep varies only μ_w, μ_g, μ_i and the seed",
                first.display(),
                dir.display(),
                if differ.is_empty() { format!("scene {scene0} / {}", v["scene"]) } else { differ.join(", ") }
            )));
        }
    }
    Ok(())
}

/// The summary's scalars as columns (nested objects flattened with a dot), in a fixed order.
fn flatten(v: &Value, prefix: &str, out: &mut Vec<(String, String)>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                flatten(x, &if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") }, out);
            }
        }
        Value::String(s) => out.push((prefix.into(), s.clone())),
        Value::Null => out.push((prefix.into(), String::new())),
        // A list of sentences (the notes) as one field.
        Value::Array(a) if a.iter().all(Value::is_string) => {
            out.push((prefix.into(), a.iter().filter_map(Value::as_str).collect::<Vec<_>>().join(" | ")))
        }
        x => out.push((prefix.into(), x.to_string())),
    }
}

/// A sweep.csv column's name: the summary key with its unit's suffix (docs/outputs.md; a
/// `parameters.KEY` column takes KEY's unit from docs/keys.md).
fn column_name(key: &str) -> String {
    use crate::scene::SceneParams;
    let unit = match key.strip_prefix("parameters.") {
        Some(k) => crate::scene::drag::DragParams::key(k).map_or("", |s| s.unit),
        None => crate::scene::dictionary::find(crate::scene::dictionary::DRAG, key)
            .or_else(|| crate::scene::dictionary::find(crate::scene::dictionary::RUN, key))
            .map_or("", |k| k.unit),
    };
    with_unit(key, unit)
}

fn num(v: &Value, key: &str) -> Real {
    v[key].as_f64().unwrap_or(Real::NAN)
}

/// sweep.csv, means.csv, fit.json, fit.csv and sweep.png of the finished points' `summaries`;
/// `failed` names the points that did not finish, with their errors (in fit.json).
fn write_outputs(out: &Path, summaries: &[Value], failed: &[String]) -> Result<()> {
    // Rows in grid order (μ_w, μ_g, μ_i, seed), whatever order the points finished in.
    let mut rows: Vec<&Value> = summaries.iter().collect();
    rows.sort_by(|a, b| {
        let key = |v: &Value| (num(v, "mu_w"), num(v, "mu_g"), num(v, "mu_i"), seed_of(v).parse::<Real>().unwrap_or(Real::NAN));
        key(a).partial_cmp(&key(b)).unwrap_or(std::cmp::Ordering::Equal)
    });
    let mut csv = String::new();
    let mut header: Vec<String> = Vec::new();
    for (k, v) in rows.iter().enumerate() {
        let mut cols = Vec::new();
        flatten(v, "", &mut cols);
        // The wall-clock times differ from run to run, as do where a point resumed and the
        // threads it ran on (the sweep's choice, which changes no result); the sweep keeps what
        // the runs measured.
        cols.retain(|(name, _)| !["wall_seconds", "phases", "resumed_at_step", "parameters.threads"].contains(&name.as_str()));
        // The swept frictions first.
        cols.sort_by_key(|(name, _)| ["mu_w", "mu_g", "mu_i"].iter().position(|s| s == name).unwrap_or(3));
        if k == 0 {
            header = cols.iter().map(|c| c.0.clone()).collect();
            let named: Vec<String> = header.iter().map(|h| column_name(h)).collect();
            csv.push_str(&named.join(","));
            csv.push('\n');
        }
        let line: Vec<String> =
            header.iter().map(|h| cols.iter().find(|c| &c.0 == h).map_or(String::new(), |c| csv_field(&c.1).into_owned())).collect();
        csv.push_str(&line.join(","));
        csv.push('\n');
    }
    super::io::write(&out.join("sweep.csv"), csv)?;
    let means = bed_means(&rows);
    super::io::write(&out.join("means.csv"), means_csv(&means))?;
    let points: Vec<SweepPoint> = means.iter().map(|m| m.point).collect();
    let mu_i: Vec<Real> = rows.iter().map(|v| num(v, "mu_i") - num(v, "mu_w")).collect();
    let intruder_as_walls = mu_i.iter().all(|d| d.abs() < 1e-12);
    let (with, without) = if intruder_as_walls { fit_both(&points) } else { (Err(MU_I_WHY.into()), Err(MU_I_WHY.into())) };
    let beds = means.iter().map(|m| m.beds).min().unwrap_or(0);
    let mut fit_json = fit_json(&with, &without, points.len(), beds);
    fit_json["failed_points"] = json!(failed);
    super::io::write(&out.join("fit.json"), serde_json::to_string_pretty(&fit_json).unwrap())?;
    super::io::write(&out.join("fit.csv"), fit_csv(&with, &without))?;
    // The surface drawn: the full law if fitted, else the law without its Gaussian term.
    let fit = with.as_ref().ok().or(without.as_ref().ok());
    super::plot::sweep_png(&out.join("sweep.png"), &rows, fit)?;
    println!("{}", serde_json::to_string(&fit_json).unwrap());
    Ok(())
}

/// One point of the grid over its beds: the mean F* and its error (the fit's point), μ_i, how many
/// beds (seeds) it was measured on, and the standard deviation of their F* (NaN for one bed).
struct BedMean {
    point: SweepPoint,
    mu_i: Real,
    beds: usize,
    sd: Real,
}

/// The points' means over their beds, from rows in grid order (a point's seeds adjacent). A
/// point's error is the larger of the standard error of its beds' scatter (s/√n, which holds the
/// runs' own noise as well as the beds') and the runs' own errors combined (√(Σ e²)/n): with two or
/// three beds s is itself uncertain, and the larger keeps the fit's weights from trusting a chance
/// agreement between beds. Runs without F* (no determined σ0) are left out.
fn bed_means(rows: &[&Value]) -> Vec<BedMean> {
    let mut out: Vec<BedMean> = Vec::new();
    let mut group: Vec<(Real, Real)> = Vec::new();
    let key = |v: &Value| (num(v, "mu_w"), num(v, "mu_g"), num(v, "mu_i"));
    let rows: Vec<&&Value> = rows.iter().filter(|v| v["F_star"].is_number()).collect();
    for (k, v) in rows.iter().enumerate() {
        group.push((num(v, "F_star"), num(v, "F_star_err")));
        if rows.get(k + 1).is_some_and(|next| key(next) == key(v)) {
            continue;
        }
        let n = group.len() as Real;
        let mean = group.iter().map(|g| g.0).sum::<Real>() / n;
        let own = group.iter().map(|g| g.1 * g.1).sum::<Real>().sqrt() / n;
        let sd = if group.len() > 1 { (group.iter().map(|g| (g.0 - mean).powi(2)).sum::<Real>() / (n - 1.0)).sqrt() } else { Real::NAN };
        let err = if sd.is_nan() { own } else { (sd / n.sqrt()).max(own) };
        let (mu_w, mu_g, mu_i) = key(v);
        out.push(BedMean { point: SweepPoint { mu_w, mu_g, f_star: mean, f_star_err: err }, mu_i, beds: group.len(), sd });
        group.clear();
    }
    out
}

/// means.csv: one row per point of the grid, the mean over its beds (what the fit and the app use).
fn means_csv(means: &[BedMean]) -> String {
    let mut csv = String::from("mu_w,mu_g,mu_i,beds,F_star,F_star_err,F_star_sd_between_beds\n");
    for m in means {
        let sd = if m.sd.is_nan() { String::new() } else { m.sd.to_string() };
        let p = &m.point;
        csv.push_str(&format!("{},{},{},{},{},{},{sd}\n", p.mu_w, p.mu_g, m.mu_i, m.beds, p.f_star, p.f_star_err));
    }
    csv
}

const MU_I_WHY: &str = "μ_i differs from μ_w at some points: the law F*(μ_w, μ_g) is fitted to sweeps with μ_i = μ_w";

/// The law with its Gaussian term (all five parameters; needs six points or more) and without it
/// (A and B), each or why it could not be fitted.
fn fit_both(points: &[SweepPoint]) -> (std::result::Result<LawFit, String>, std::result::Result<LawFit, String>) {
    let without = fit_law(points, [1.0, 0.5, 0.0, 0.0, 0.0], false).map_err(|e| e.to_string());
    let (a, b) = without.as_ref().map_or((1.0, 0.5), |f| (f.params[0], f.params[1]));
    // Start the Gaussian at the residuals' peak in μ_w.
    let mut best = (Real::NEG_INFINITY, 0.5);
    for p in points {
        let r = p.f_star - law(&[a, b, 0.0, 0.0, 0.0], p.mu_w, p.mu_g, false);
        if r > best.0 {
            best = (r, p.mu_w);
        }
    }
    let with = fit_law(points, [a, b, best.0.max(0.1), 10.0, best.1], true).map_err(|e| e.to_string());
    (with, without)
}

fn fit_json(with: &std::result::Result<LawFit, String>, without: &std::result::Result<LawFit, String>, n: usize, beds: usize) -> Value {
    let names = ["A", "B", "C", "D", "E"];
    let one = |fit: &std::result::Result<LawFit, String>, k: usize| match fit {
        Ok(fit) => json!({
            "params": (0..k).map(|i| (names[i].to_string(), json!({ "value": fit.params[i], "stderr": fit.errors[i] }))).collect::<serde_json::Map<_, _>>(),
            "chi2": fit.chi2, "rms": fit.rms, "dof": fit.dof,
        }),
        Err(why) => json!({ "fitted": false, "why": why }),
    };
    let f = match (with, without) {
        (Ok(w), Ok(wo)) => Some(gaussian_f_statistic(wo, w)),
        _ => None,
    };
    json!({
        "law": "F* = A mu_w/(B + mu_g) + C exp(-D (mu_w - E)^2)",
        "points": n,
        "beds_per_point": beds,
        "errors": "each point's F* is the mean over its beds (seeds); its error the larger of the beds' scatter s/sqrt(n) and the runs' own errors combined (sqrt(sum e^2)/n); with one bed, the run's own error (by blocking its force record; no scatter between beds)",
        "with_gaussian": one(with, 5),
        "without_gaussian": one(without, 2),
        "gaussian_F_statistic": f,
        "gaussian_supported": f.map(|f| f > 4.0),
        "note": "gaussian_supported: the F statistic of the three added parameters exceeds 4 (about the 95 % point of F(3, dof) for dof of 10 or more; larger for fewer points)",
    })
}

/// The fitted parameters as CSV (`model,parameter,value,stderr,undetermined`; `model` is
/// `with_gaussian` or `without_gaussian`; a model the sweep does not determine has one row, its
/// parameter `undetermined` and the reason in the last column), for spreadsheets and for the
/// app, which draws the shipped sweep's law ([`crate::analysis::drag::read_law_csv`]). The
/// parameters are pure numbers (F* is).
fn fit_csv(with: &std::result::Result<LawFit, String>, without: &std::result::Result<LawFit, String>) -> String {
    let mut csv = String::from("model,parameter,value,stderr,undetermined\n");
    for (model, fit, k) in [("with_gaussian", with, 5), ("without_gaussian", without, 2)] {
        match fit {
            Ok(f) => {
                for (i, name) in ["A", "B", "C", "D", "E"].iter().enumerate().take(k) {
                    csv.push_str(&format!("{model},{name},{:e},{:e},\n", f.params[i], f.errors[i]));
                }
            }
            Err(why) => csv.push_str(&format!("{model},undetermined,,,{}\n", csv_field(why))),
        }
    }
    csv
}
