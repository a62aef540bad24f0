//! The drag on the command line at small size: `run drag` writes what it measured, consistently
//! with its own force record, and `sweep drag` interrupted and resumed gives the same sweep as an
//! unbroken one, never running a finished point again.
#![cfg(all(feature = "cli", unix))]

mod common;
use common::scratch;

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::Command;

/// `args` with the keys of [`common::FITTED_DRAG`].
fn with_small(mut args: Vec<String>) -> Vec<String> {
    args.extend(common::set_args(&common::FITTED_DRAG));
    args
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// The summary's drag is the mean of −Fx over force.csv's rows after one diameter of travel
/// (recomputed here from the samples, printed to their last bit), and its F* are that drag over
/// σ D W with the σ it names; every output is written and the drag resists the motion.
#[test]
fn run_drag_writes_a_drag_consistent_with_its_force_record() {
    let out = scratch("run");
    let args = with_small(vec!["run".into(), "drag".into(), "--out".into(), out.display().to_string()]);
    let o = Command::new(env!("CARGO_BIN_EXE_grainlab")).args(&args).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["summary.json", "force.csv", "force.png", "profile.csv"] {
        assert!(out.join(f).is_file(), "{f} written");
    }
    let s = summary(&out);
    let csv = std::fs::read_to_string(out.join("force.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some(
            "time_s,x_m,travel_m,Fx_N,Fy_N,Fz_N,torque_z_N_m,end_walls_Fx_N,end_walls_Fy_N,side_walls_Fx_N,side_walls_Fy_N,floor_Fx_N,floor_Fy_N"
        )
    );
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    let window: Vec<&Vec<f64>> = rows.iter().filter(|r| r[2] >= 3e-3).collect();
    let mean = window.iter().map(|r| -r[3]).sum::<f64>() / window.len() as f64;
    let drag = s["drag_force"].as_f64().unwrap();
    eprintln!("drag {drag:.4e} N over {} samples, recomputed {mean:.4e}", window.len());
    assert_eq!(s["window"]["samples"].as_u64().unwrap() as usize, window.len());
    assert!((mean - drag).abs() <= 1e-12 * drag.abs(), "{mean} vs {drag}");
    assert!(drag > 3.0 * s["drag_force_stderr"].as_f64().unwrap(), "the drag resists the motion, beyond its error");
    // The budget is the mean of the walls' columns over the same rows, along the motion.
    let dir = (rows.last().unwrap()[1] - rows[0][1]).signum();
    let col_mean = |c: usize| window.iter().map(|r| r[c]).sum::<f64>() / window.len() as f64;
    let b = &s["drag_budget"];
    for (key, c) in [("end_walls", 7), ("side_walls", 9), ("floor", 11)] {
        let (got, want) = (b[key].as_f64().unwrap(), dir * col_mean(c));
        assert!((got - want).abs() <= 1e-12 * drag, "drag_budget.{key} {got} vs force.csv's {want}");
    }
    let (fe, fs, ff) = (col_mean(8), col_mean(10), col_mean(12));
    let share = b["floor_load_share"].as_f64().unwrap();
    assert!((share - ff / (fe + fs + ff)).abs() < 1e-12, "floor_load_share {share}");
    let area = 3e-3 * 0.01;
    for (f_star, sigma) in [("F_star", "sigma0_fit"), ("F_star_formula", "sigma0_theory"), ("F_star_local", "sigma_yy_at_depth")] {
        let (f, sig) = (s[f_star].as_f64().unwrap(), s[sigma].as_f64().unwrap());
        assert!((f * sig * area - drag).abs() < 1e-9 * drag, "{f_star} = F/({sigma} D W)");
    }
    let _ = std::fs::remove_dir_all(&out);
}

fn sweep_args(out: &Path) -> Vec<String> {
    let args = vec!["sweep", "drag", "--mu-w", "0.2,0.6", "--mu-g", "0.2,0.6", "--jobs", "2", "--out"];
    with_small(args.into_iter().map(String::from).chain([out.display().to_string()]).collect())
}

/// The points the sweep has finished (renamed from NAME.running once their run exited).
fn finished_points(out: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(out.join("points"))
        .map(|d| {
            d.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.join("summary.json").is_file() && p.extension().is_none_or(|e| e != "running"))
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// A 2 × 2 sweep stopped (its process group killed with SIGKILL, as a queue's time limit or a
/// crash does; not SIGINT, which a test run started in the background by a non-interactive shell
/// inherits as ignored) once a point has finished,
/// then run again, gives the same sweep.csv as an unbroken sweep, and the points finished before
/// the stop are not run again (their summaries untouched). fit.json is written with the A…E names.
#[test]
fn sweep_interrupted_and_resumed_equals_an_unbroken_sweep() {
    let exe = env!("CARGO_BIN_EXE_grainlab");
    let whole = scratch("whole");
    let o = Command::new(exe).args(sweep_args(&whole)).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    let broken = scratch("broken");
    let mut child = Command::new(exe).args(sweep_args(&broken)).process_group(0).spawn().unwrap();
    let t0 = std::time::Instant::now();
    while finished_points(&broken).is_empty() {
        assert!(t0.elapsed().as_secs() < 900, "no point finished in 900 s");
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    let group = format!("-{}", child.id());
    assert!(Command::new("kill").args(["-KILL", "--", &group]).status().unwrap().success(), "kill {group}");
    child.wait().unwrap();
    let before = finished_points(&broken);
    assert!(before.len() < 4, "stopped before the end");
    let stamps: Vec<_> = before.iter().map(|p| std::fs::metadata(p.join("summary.json")).unwrap().modified().unwrap()).collect();
    let o = Command::new(exe).args(sweep_args(&broken)).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for (p, t) in before.iter().zip(&stamps) {
        assert_eq!(std::fs::metadata(p.join("summary.json")).unwrap().modified().unwrap(), *t, "{} ran again", p.display());
    }
    let csv = |d: &Path| std::fs::read_to_string(d.join("sweep.csv")).unwrap();
    assert_eq!(csv(&whole), csv(&broken), "resumed sweep.csv equals the unbroken one");
    assert_eq!(csv(&whole).lines().count(), 5, "a header and four points");
    assert!(whole.join("sweep.png").is_file());
    // --collect merges points run elsewhere: the two halves of the grid, from their folders,
    // give the same sweep.csv.
    let merged = scratch("merged");
    let names = finished_points(&whole);
    let (a, b) = (scratch("half-a"), scratch("half-b"));
    for (half, points) in [(&a, &names[..2]), (&b, &names[2..])] {
        std::fs::create_dir_all(half).unwrap();
        for p in points {
            let to = half.join(p.file_name().unwrap());
            std::fs::create_dir_all(&to).unwrap();
            std::fs::copy(p.join("summary.json"), to.join("summary.json")).unwrap();
        }
    }
    let o = Command::new(exe).args(["sweep", "drag", "--out"]).arg(&merged).arg("--collect").arg(&a).arg(&b).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(csv(&merged), csv(&whole), "collected sweep.csv equals the sweep's own");
    let _ = (std::fs::remove_dir_all(&a), std::fs::remove_dir_all(&b), std::fs::remove_dir_all(&merged));
    let fit: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(whole.join("fit.json")).unwrap()).unwrap();
    let _ = std::fs::remove_dir_all(&broken);
    eprintln!("{} points finished before the stop; fit.json: {fit}", before.len());
    // Four points fit A and B (the Gaussian's five parameters need six), unless F* does not fall
    // with μ_g at this small size, when the fit must say that A and B are not determined. When
    // fitted, its rms is the rms of F* − A μ_w/(B + μ_g) over the rows of sweep.csv.
    assert_eq!(fit["with_gaussian"]["fitted"], false);
    let without = &fit["without_gaussian"];
    // What the app reads of a shipped sweep: the four points, and the law fit.json gives.
    let points = grainlab::analysis::drag::read_sweep_points(&csv(&whole));
    assert_eq!(points.len(), 4);
    let law = grainlab::analysis::drag::read_law_csv(&std::fs::read_to_string(whole.join("fit.csv")).unwrap());
    assert_eq!(law.is_some(), without["fitted"] != false, "fit.csv has a law exactly when fit.json does");
    if let Some((p, gaussian)) = law {
        assert!(!gaussian);
        assert_eq!(p[0], without["params"]["A"]["value"].as_f64().unwrap());
        assert_eq!(p[1], without["params"]["B"]["value"].as_f64().unwrap());
    }
    // The other laws on the same points: F* = a μ_w, the simplest, is fitted, and residuals.csv
    // gives (F* − a μ_w)/err at each point, recomputed here from its own columns.
    let laws = fit["alternatives"]["laws"].as_array().unwrap();
    assert_eq!(laws.len(), grainlab::analysis::fit::ALTERNATIVES.len());
    let a1 = laws[0]["params"]["a"]["value"].as_f64().unwrap_or_else(|| panic!("{}", laws[0]));
    let res = std::fs::read_to_string(whole.join("residuals.csv")).unwrap();
    let split = grainlab::analysis::tables::split_csv_line;
    let h = split(res.lines().next().unwrap());
    assert_eq!(h[..5], ["mu_w", "mu_g", "F_star", "F_star_err", "course_law_without_gaussian"]);
    assert_eq!(h[5], "F* = a mu_w");
    assert_eq!(res.lines().count(), 5, "a header and four points: {res}");
    for l in res.lines().skip(1) {
        let c: Vec<f64> = split(l).iter().map(|x| x.parse().unwrap_or(f64::NAN)).collect();
        let expect = (c[2] - a1 * c[0]) / c[3];
        assert!((c[5] - expect).abs() < 1e-3 * expect.abs().max(1.0), "{l}: {expect}");
    }
    if without["fitted"] == false {
        assert!(without["why"].as_str().unwrap().contains("does not determine"), "{without}");
        return;
    }
    let ab = &without["params"];
    let (a, b) = (ab["A"]["value"].as_f64().unwrap(), ab["B"]["value"].as_f64().unwrap());
    assert!(ab["A"]["stderr"].as_f64().unwrap().is_finite() && ab["B"]["stderr"].as_f64().unwrap().is_finite(), "{ab}");
    let text = csv(&whole);
    let header = grainlab::analysis::tables::split_csv_line(text.lines().next().unwrap());
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("sweep.csv has {name}"));
    let (w, g, f) = (col("mu_w"), col("mu_g"), col("F_star"));
    let residuals: Vec<f64> = text
        .lines()
        .skip(1)
        .map(|l| {
            let c: Vec<f64> = grainlab::analysis::tables::split_csv_line(l).iter().map(|x| x.parse().unwrap_or(f64::NAN)).collect();
            c[f] - a * c[w] / (b + c[g])
        })
        .collect();
    let rms = (residuals.iter().map(|r| r * r).sum::<f64>() / 4.0).sqrt();
    let fitted = without["rms"].as_f64().unwrap();
    assert!((rms - fitted).abs() <= 1e-6 * fitted.max(1e-12), "rms {rms} vs fit.json {fitted}");
}

/// `--emit-commands` prints one `grainlab run drag` line per point, with the shared keys, the
/// point's frictions and its folder, and runs nothing.
#[test]
fn sweep_emits_one_command_per_point() {
    let out = scratch("emit");
    let mut args = sweep_args(&out);
    args.push("--emit-commands".into());
    let o = Command::new(env!("CARGO_BIN_EXE_grainlab")).args(&args).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8(o.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 4, "{text}");
    for (line, (w, g)) in lines.iter().zip([("0.2", "0.2"), ("0.2", "0.6"), ("0.6", "0.2"), ("0.6", "0.6")]) {
        assert!(line.starts_with("grainlab run drag "), "{line}");
        assert!(line.contains("--set count=400") && line.contains("--set intruder_speed=0.05"), "{line}");
        assert!(line.contains(&format!("--set wall_friction={w} --set friction={g}")), "{line}");
        assert!(line.contains(&format!("points/mu_w={w}_mu_g={g}")), "{line}");
    }
    assert!(!out.join("points").exists(), "nothing ran");
}

/// A finished point is reused only if it was run with the parameters asked for: the same sweep
/// asked again with another intruder speed is refused, naming the key and both values, and with
/// `--rerun-changed` it runs the point again, whose summary and sweep.csv then say the new speed.
#[test]
fn a_sweep_asked_with_other_parameters_does_not_reuse_its_points() {
    let exe = env!("CARGO_BIN_EXE_grainlab");
    let out = scratch("changed");
    let sweep = |more: &[&str]| {
        let mut args = with_small(["sweep", "drag", "--mu-w", "0.5", "--mu-g", "0.5", "--jobs", "1"].map(String::from).to_vec());
        args.extend(more.iter().map(|s| s.to_string()));
        args.extend(["--out".to_string(), out.display().to_string()]);
        Command::new(exe).args(args).output().unwrap()
    };
    let o = sweep(&[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = sweep(&["--set", "intruder_speed=0.04"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("intruder_speed: ran 0.05, asked 0.04") && err.contains("--rerun-changed"), "{err}");
    let o = sweep(&["--set", "intruder_speed=0.04", "--rerun-changed"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = summary(&out.join("points/mu_w=0.5_mu_g=0.5"));
    assert_eq!(s["intruder_speed"].as_f64(), Some(0.04));
    assert_eq!(s["parameters"]["intruder_speed"], "0.04");
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let split = grainlab::analysis::tables::split_csv_line;
    let header = split(csv.lines().next().unwrap());
    assert_eq!(header[..3], ["mu_w", "mu_g", "mu_i"], "the swept keys come first");
    // Every dimensional column names its unit (docs/outputs.md).
    for (name, unit) in [("intruder_speed", "m_per_s"), ("drag_force", "N"), ("sigma0_fit", "Pa"), ("parameters.dt", "s")] {
        assert!(header.iter().any(|h| *h == format!("{name}_{unit}")), "sweep.csv has {name}_{unit}: {header:?}");
    }
    let speed = header.iter().position(|h| *h == "intruder_speed_m_per_s").unwrap();
    assert_eq!(split(csv.lines().nth(1).unwrap())[speed], "0.04");
    let _ = std::fs::remove_dir_all(&out);
}

/// `sweep --collect` refuses what would give a wrong sweep, naming it: a point's folder without
/// its summary, the same point twice, and points run with different parameters (here the box
/// length) apart from the swept frictions. The summaries are the run's own, copied and changed.
#[test]
fn collecting_mixed_duplicate_or_missing_points_is_refused() {
    let exe = env!("CARGO_BIN_EXE_grainlab");
    let base = scratch("collect");
    let one = base.join("one");
    let mut args = vec!["run".to_string(), "drag".into()];
    args.extend(common::set_args(&common::FITTED_DRAG));
    args.extend(["--set".into(), "drag_distance=4e-3".into(), "--out".into(), one.display().to_string()]);
    let o = Command::new(exe).args(&args).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(one.join("summary.json")).unwrap();
    let point = |name: &str, edit: &dyn Fn(&mut serde_json::Value)| {
        let dir = base.join("points").join(name);
        std::fs::create_dir_all(&dir).unwrap();
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        edit(&mut v);
        std::fs::write(dir.join("summary.json"), v.to_string()).unwrap();
    };
    let collect = || {
        let o = Command::new(exe)
            .args(["sweep", "drag", "--collect"])
            .arg(base.join("points"))
            .arg("--out")
            .arg(base.join("out"))
            .output()
            .unwrap();
        (o.status.success(), String::from_utf8_lossy(&o.stderr).into_owned())
    };
    point("a", &|v| v["mu_w"] = 0.2.into());
    point("b", &|v| v["mu_w"] = 0.8.into());
    let (ok, err) = collect();
    assert!(ok, "{err}");
    point("c", &|v| v["mu_w"] = 0.8.into());
    let (ok, err) = collect();
    assert!(!ok && err.contains("are the same point"), "{err}");
    std::fs::remove_dir_all(base.join("points/c")).unwrap();
    point("c", &|v| {
        v["mu_w"] = 0.5.into();
        v["parameters"]["length"] = "0.03".into();
    });
    let (ok, err) = collect();
    assert!(!ok && err.contains("different sweeps") && err.contains("length = 0.02 / 0.03"), "{err}");
    std::fs::remove_dir_all(base.join("points/c")).unwrap();
    std::fs::create_dir_all(base.join("points/d")).unwrap();
    let (ok, err) = collect();
    assert!(!ok && err.contains("has no summary.json"), "{err}");
    let _ = std::fs::remove_dir_all(&base);
}

/// An interrupted point goes on from its own state file when the sweep is run again, and ends
/// as the unbroken point does: the same summary but its wall-clock times.
#[test]
fn an_interrupted_point_goes_on_from_its_state_file() {
    let exe = env!("CARGO_BIN_EXE_grainlab");
    let args = |out: &Path| {
        let mut a =
            with_small(["sweep", "drag", "--mu-w", "0.3", "--mu-g", "0.4", "--jobs", "1", "--state-every", "0"].map(String::from).to_vec());
        a.extend(["--out".to_string(), out.display().to_string()]);
        a
    };
    let whole = scratch("resume-whole");
    let o = Command::new(exe).args(args(&whole)).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let broken = scratch("resume-broken");
    let running = broken.join("points/mu_w=0.3_mu_g=0.4.running");
    let mut child = Command::new(exe).args(args(&broken)).process_group(0).spawn().unwrap();
    let t0 = std::time::Instant::now();
    // Stopped once the point has saved a state beyond its bed's pour.
    while std::fs::metadata(running.join("point.state")).map_or(true, |m| m.len() < 100_000) {
        assert!(t0.elapsed().as_secs() < 600, "no state file in 600 s");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    std::thread::sleep(std::time::Duration::from_millis(500));
    assert!(Command::new("kill").args(["-KILL", "--", &format!("-{}", child.id())]).status().unwrap().success());
    child.wait().unwrap();
    assert!(running.join("point.state").is_file() && !broken.join("points/mu_w=0.3_mu_g=0.4").exists(), "stopped while running");
    let o = Command::new(exe).args(args(&broken)).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let done = broken.join("points/mu_w=0.3_mu_g=0.4");
    let log = std::fs::read_to_string(done.join("log.txt")).unwrap();
    assert!(log.contains("goes on from its state file"), "{log}");
    assert!(!done.join("point.state").exists(), "a finished point keeps no state file");
    let strip = |mut v: serde_json::Value| {
        for k in ["wall_seconds", "phases", "resumed_at_step"] {
            v.as_object_mut().unwrap().remove(k);
        }
        v
    };
    assert_eq!(strip(summary(&done)), strip(summary(&whole.join("points/mu_w=0.3_mu_g=0.4"))));
    let _ = (std::fs::remove_dir_all(&whole), std::fs::remove_dir_all(&broken));
}

/// `--seeds` runs each point once per seed, each on a bed poured anew: the beds differ, and
/// means.csv gives the point's mean F* (and F) over them with the standard deviation between the
/// beds and the larger of s/√n and the runs' own errors combined, recomputed here from the points'
/// summaries; a seed given twice is refused, naming it.
#[test]
fn a_sweep_over_seeds_averages_each_point_over_its_beds() {
    let exe = env!("CARGO_BIN_EXE_grainlab");
    let out = scratch("seeds");
    let args = |seeds: &str| {
        let mut a =
            with_small(["sweep", "drag", "--mu-w", "0.5", "--mu-g", "0.5", "--jobs", "2", "--seeds", seeds].map(String::from).to_vec());
        a.extend(["--out".to_string(), out.display().to_string()]);
        a
    };
    let o = Command::new(exe).args(args("3,3")).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("seeds") && err.contains('3') && err.contains("distinct"), "{err}");
    let o = Command::new(exe).args(args("1,2")).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    // A line per finished point, with the sweep's expected wall time (stderr is not a terminal).
    let progress: Vec<&str> = err.lines().filter(|l| l.contains("finished (") && l.contains("expected in all about")).collect();
    assert_eq!(progress.len(), 2, "{err}");
    assert!(progress[1].contains("2 of 2 run") && progress[1].ends_with(" 0 s more)"), "{err}");
    let runs: Vec<serde_json::Value> =
        ["1", "2"].iter().map(|s| summary(&out.join(format!("points/mu_w=0.5_mu_g=0.5_seed={s}")))).collect();
    let f: Vec<f64> = runs.iter().map(|s| s["F_star"].as_f64().unwrap()).collect();
    let e: Vec<f64> = runs.iter().map(|s| s["F_star_err"].as_f64().unwrap()).collect();
    assert_eq!(runs[1]["parameters"]["seed"], "2");
    assert_ne!(f[0], f[1], "two seeds pour two beds");
    let mean = 0.5 * (f[0] + f[1]);
    let sd = (f[0] - f[1]).abs() / 2f64.sqrt();
    let err = (sd / 2f64.sqrt()).max((e[0] * e[0] + e[1] * e[1]).sqrt() / 2.0);
    let means = std::fs::read_to_string(out.join("means.csv")).unwrap();
    let mut lines = means.lines();
    assert_eq!(
        lines.next(),
        Some(
            "mu_w,mu_g,mu_i,beds,F_star,F_star_err,F_star_sd_between_beds,F_star_beds,drag_force_N,drag_force_err_N,drag_force_sd_between_beds_N,F_star_local,F_star_local_err,F_star_local_sd_between_beds"
        )
    );
    let row: Vec<f64> = lines.next().unwrap().split(',').map(|x| x.parse().unwrap()).collect();
    assert_eq!(lines.next(), None, "one point");
    assert_eq!(row[3], 2.0);
    for (got, want, what) in [(row[4], mean, "mean"), (row[5], err, "error"), (row[6], sd, "sd")] {
        assert!((got - want).abs() <= 1e-12 * want.abs(), "{what}: {got} vs {want}");
    }
    assert_eq!(row[7], 2.0, "both beds have F*");
    // F's mean over the beds likewise.
    let drag: Vec<f64> = runs.iter().map(|s| s["drag_force"].as_f64().unwrap()).collect();
    assert!((row[8] - 0.5 * (drag[0] + drag[1])).abs() <= 1e-12 * row[8], "F's mean {} vs {drag:?}", row[8]);
    // What the app reads of a shipped sweep's means.
    let points = grainlab::analysis::drag::read_sweep_points(&means);
    assert_eq!(points.len(), 1);
    assert_eq!((points[0].f_star, points[0].f_star_err), (row[4], row[5]));
    let _ = std::fs::remove_dir_all(&out);
}

/// A sweep fills the cores it is given: one point on two cores runs on two threads (results do
/// not depend on the count), and the sweep says how busy the cores were.
#[test]
fn a_sweep_of_fewer_points_than_cores_runs_them_on_several_threads() {
    let out = scratch("threads");
    let mut args = with_small(["sweep", "drag", "--mu-w", "0.5", "--mu-g", "0.5", "--jobs", "2"].map(String::from).to_vec());
    args.extend(["--out".to_string(), out.display().to_string()]);
    let o = Command::new(env!("CARGO_BIN_EXE_grainlab")).args(&args).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert_eq!(summary(&out.join("points/mu_w=0.5_mu_g=0.5"))["parameters"]["threads"], "2");
    assert!(err.contains("1 points run in") && err.contains("on 2 cores"), "{err}");
    let _ = std::fs::remove_dir_all(&out);
}

/// `--vary` adds grid dimensions of other keys (here the box's width with the grain count, so the
/// bed keeps its depth): each point runs with its values (its summary's box and grain count say
/// so), the folders and means.csv name them, a point's seeds are averaged apart from the other
/// widths', and the law of F*(μ_w, μ_g) is not fitted across boxes. A bad `--vary` is refused
/// before anything runs, naming what is wrong.
#[test]
fn a_sweep_varies_other_keys_as_grid_dimensions() {
    let exe = env!("CARGO_BIN_EXE_grainlab");
    let out = scratch("vary");
    let mut args: Vec<String> =
        ["sweep", "drag", "--mu-w", "0.5", "--mu-g", "0.5", "--vary", "width:count=0.01:400,0.015:600", "--seeds", "1,2"]
            .iter()
            .map(|s| s.to_string())
            .collect();
    // The fitted small drag's keys (its bed deep enough for σ0) but its count, which --vary sets.
    args.extend(common::set_args(common::FITTED_DRAG.iter().filter(|(k, _)| *k != "count")));
    let o = Command::new(exe).args(&args).arg("--out").arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let names: Vec<String> = finished_points(&out).iter().map(|p| p.file_name().unwrap().to_string_lossy().into_owned()).collect();
    assert_eq!(
        names,
        [
            "mu_w=0.5_mu_g=0.5_width=0.015_count=600_seed=1",
            "mu_w=0.5_mu_g=0.5_width=0.015_count=600_seed=2",
            "mu_w=0.5_mu_g=0.5_width=0.01_count=400_seed=1",
            "mu_w=0.5_mu_g=0.5_width=0.01_count=400_seed=2"
        ]
    );
    for p in finished_points(&out) {
        let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p.join("summary.json")).unwrap()).unwrap();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        let (w, n) = if name.contains("width=0.01_") { (0.01, 400) } else { (0.015, 600) };
        assert_eq!(s["box"]["width"].as_f64(), Some(w), "{name}");
        assert_eq!(s["grains"].as_u64().unwrap() + s["grains_removed"].as_u64().unwrap(), n, "{name}");
    }
    let means = std::fs::read_to_string(out.join("means.csv")).unwrap();
    let lines: Vec<&str> = means.lines().collect();
    assert_eq!(
        lines[0],
        "mu_w,mu_g,mu_i,parameters.width_m,parameters.count,beds,F_star,F_star_err,F_star_sd_between_beds,F_star_beds,drag_force_N,drag_force_err_N,drag_force_sd_between_beds_N,F_star_local,F_star_local_err,F_star_local_sd_between_beds",
        "{means}"
    );
    assert_eq!(lines.len(), 3, "{means}");
    assert!(lines[1].starts_with("0.5,0.5,0.5,0.01,400,2,") && lines[2].starts_with("0.5,0.5,0.5,0.015,600,2,"), "{means}");
    let fit: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("fit.json")).unwrap()).unwrap();
    assert!(fit["without_gaussian"]["why"].as_str().unwrap().contains("varies width, count"), "{fit}");
    assert!(out.join("sweep.png").is_file());
    let _ = std::fs::remove_dir_all(&out);
    for (vary, names) in [
        ("wall_friction=0.1,0.2", "--mu-w"),
        ("width=-1", "width"),
        ("width:count=0.01", "2 values"),
        ("nonsense=1", "a key of the drag scene"),
    ] {
        let o = Command::new(exe)
            .args(["sweep", "drag", "--mu-w", "0.5", "--mu-g", "0.5", "--vary", vary, "--out"])
            .arg(scratch("vary-bad"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(names), "--vary {vary}: {err}");
    }
}

/// `--emit-slurm FILE` writes a job array with one task per point; each task, run as Slurm would
/// (SLURM_ARRAY_TASK_ID set), runs its point into the sweep's folder, a finished point is not run
/// again, and `--collect` then writes the sweep's outputs from the tasks' points.
#[test]
fn sweep_writes_a_slurm_job_array() {
    let exe = env!("CARGO_BIN_EXE_grainlab");
    let out = scratch("slurm");
    let script = out.join("array.sh");
    let mut args = with_small(["sweep", "drag", "--mu-w", "0.5", "--mu-g", "0.2,0.6"].map(String::from).to_vec());
    args.extend(["--out".to_string(), out.display().to_string()]);
    let mut emit = args.clone();
    emit.extend(["--emit-slurm".to_string(), script.display().to_string()]);
    let o = Command::new(exe).args(&emit).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&script).unwrap();
    assert!(text.contains("#SBATCH --array=0-1\n") && !text.contains("--emit-slurm"), "{text}");
    assert!(!out.join("points").exists(), "nothing ran");
    let task = |k: &str| Command::new("bash").arg(&script).env("SLURM_ARRAY_TASK_ID", k).env("GRAINLAB", exe).output().unwrap();
    for k in ["0", "1"] {
        let o = task(k);
        assert!(o.status.success(), "task {k}: {}", String::from_utf8_lossy(&o.stderr));
    }
    let first = out.join("points/mu_w=0.5_mu_g=0.2/summary.json");
    let written = std::fs::metadata(&first).unwrap().modified().unwrap();
    assert!(task("0").status.success());
    assert_eq!(std::fs::metadata(&first).unwrap().modified().unwrap(), written, "a finished point is not run again");
    let o = task("2");
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("tasks 0 to 1"));
    let mut collect = args.clone();
    collect.extend(["--collect".to_string(), out.display().to_string()]);
    let o = Command::new(exe).args(&collect).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let means = std::fs::read_to_string(out.join("means.csv")).unwrap();
    assert_eq!(means.lines().count(), 3, "two points: {means}");
    // The task ran the point as the sweep's own runner would: the same drag, bit for bit.
    let direct = scratch("slurm-direct");
    let mut run = with_small(["run", "drag", "--set", "wall_friction=0.5", "--set", "friction=0.6"].map(String::from).to_vec());
    run.extend(["--out".to_string(), direct.display().to_string()]);
    let o = Command::new(exe).args(&run).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(summary(&direct)["drag_force"], summary(&out.join("points/mu_w=0.5_mu_g=0.6"))["drag_force"]);
}
