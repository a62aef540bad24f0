//! The command line: `run`, `validate` (and, as they land, `bench`, `tradeoff`).

use crate::error::{Error, Result};
use crate::scene::SceneParams;
use crate::scene::drag::{Drag, DragParams};
use crate::scene::impact::ImpactParams;
use crate::scene::silo::SiloParams;

pub mod bench;
mod drag;
mod drive;
pub mod lammps;
pub mod plot;
mod silo;
mod sweep;
mod tradeoff;
pub mod vtk;
use crate::scene::params::split_assignment;
use crate::validate::{self, Check, ErrorKind};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;
use std::path::{Path, PathBuf};

/// grainlab: discrete-element simulation of frictional spheres.
#[derive(Parser, Debug)]
#[command(name = "grainlab", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run a scene: a preset name (`impact`) or a TOML scene file.
    Run {
        /// Preset name or TOML file.
        scene: String,
        /// Parameter overrides, `key=value` (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Output folder for summary.json (and profiles).
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Write the settled packing (`x y z r`) to this file.
        #[arg(long)]
        save_packing: Option<PathBuf>,
        /// Start from this settled packing (`x y z r` per line) instead of pouring (silo, drag).
        #[arg(long)]
        packing: Option<PathBuf>,
        /// The vertical axis of the packing file: y (grainlab's) or z (LAMMPS's and LIGGGHTS's).
        #[arg(long, default_value = "y", value_parser = ["y", "z"])]
        packing_up: String,
        /// Keep the run's whole state in this file (silo, drag): written every 5 minutes, at
        /// `--stop-after` and at the end, so that `--load-state` continues it with the same bits.
        #[arg(long, value_name = "FILE")]
        save_state: Option<PathBuf>,
        /// Continue the run saved in this state file (its scene and parameters; `--set` may give
        /// only `threads`).
        #[arg(long, value_name = "FILE")]
        load_state: Option<PathBuf>,
        /// Stop when the run has taken this many steps in all, write `--save-state` and no results
        /// (a run split into jobs that fit a queue's time limit).
        #[arg(long, value_name = "STEPS", requires = "save_state")]
        stop_after: Option<u64>,
        /// Write a ParaView time series here (silo, drag): grains, contacts, walls and the intruder,
        /// a `.pvd` each.
        #[arg(long, value_name = "DIR")]
        vtk: Option<PathBuf>,
        /// Steps between two frames of `--vtk` (default 5000: 0.02 s at the default dt).
        #[arg(long, value_name = "STEPS", default_value_t = 5000, requires = "vtk")]
        vtk_every: u64,
    },
    /// Write a scene for another code: `export lammps silo --packing FILE --out DIR` writes a
    /// LAMMPS deck (DIR/in.grainlab) and data file (DIR/grains.data) with the same contact law.
    Export {
        /// The code: lammps.
        #[arg(value_parser = ["lammps"])]
        code: String,
        /// The scene: silo or drag (a TOML file of either works too).
        scene: String,
        /// The settled packing to start from (`x y z r` per line): the silo's grains as they
        /// are; the drag's bed, which grainlab then prepares as `run drag --packing` does (without
        /// it, grainlab pours the bed).
        #[arg(long)]
        packing: Option<PathBuf>,
        /// The vertical axis of the packing file: y (grainlab's) or z (LAMMPS's and LIGGGHTS's).
        #[arg(long, default_value = "y", value_parser = ["y", "z"])]
        packing_up: String,
        /// Parameter overrides, `key=value` (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Steps the deck runs (LAMMPS: `-var steps N`; default: 2000 for the silo, the whole
        /// drag_distance for the drag).
        #[arg(long)]
        steps: Option<u64>,
        /// Steps between its dumps of the grains (LAMMPS: `-var dump_every N`; default 250 for the
        /// silo, 5000 for the drag).
        #[arg(long)]
        dump_every: Option<u64>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
    /// Read another code's output: `import lammps DUMP... --out DIR` reads the exported deck's
    /// grain dumps (and the contact dumps beside them) and writes what `run silo` writes;
    /// `import lammps DIR/rod-force.txt --out DIR` writes what `run drag` writes.
    Import {
        /// The code: lammps.
        #[arg(value_parser = ["lammps"])]
        code: String,
        /// The grain dumps (`dump/grains.STEP.txt`), each a sample of the profile; or an exported
        /// drag's `rod-force.txt`, measured with the `drag.state` beside it.
        #[arg(required = true)]
        dumps: Vec<PathBuf>,
        /// The silo's keys for the analysis (`slab`, `wall_friction`, …; the box comes from the dumps).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
    /// Step a settled packing with the silo's walls and parameters; prints one JSON line.
    Bench(bench::BenchArgs),
    /// Sweep a scene over frictions, one run per point, and fit the course's law of F*.
    Sweep(sweep::SweepArgs),
    /// Run time against error: sweep dt (fraction of the critical step) and E; CSV, PNG, Pareto front.
    Tradeoff {
        /// Output folder.
        #[arg(long, default_value = "out/tradeoff")]
        out: PathBuf,
        /// Two points per knob (for the test suite).
        #[arg(long)]
        quick: bool,
        /// Grains of the small silo of each point.
        #[arg(long, default_value_t = 500)]
        silo_count: u64,
    },
    /// Open the interactive app (the same as no arguments); optionally screenshot it and close.
    #[cfg(feature = "app")]
    App {
        /// Scene to start with: silo, silo-loaded, impact or drag (the names of `run`).
        #[arg(long, default_value = "silo")]
        scene: String,
        /// Save a PNG of the window here after `--seconds`, print the frame rate (JSON), and exit.
        #[arg(long)]
        screenshot: Option<PathBuf>,
        /// Seconds to run before the screenshot.
        #[arg(long, default_value_t = 10.0)]
        seconds: f64,
        /// Colour grains by: speed, force, stress (their σ_yy) or height.
        #[arg(long, default_value = "speed")]
        color_by: String,
        /// Start from a link's state, as the web app's URL: "mu_g=0.3&mu_w=0.8&count=2000" (its
        /// `scene` replaces --scene).
        #[arg(long)]
        link: Option<String>,
        /// The look: standard (dark) or projector (light, high contrast, larger text).
        #[arg(long, default_value = "standard")]
        theme: String,
        /// Show LAMMPS's dumps of an exported silo deck instead (`dump/grains.STEP.txt`, each with
        /// the `pairs.STEP.txt` beside it): the last drawn, the profile over all.
        #[arg(long, value_name = "DUMP", num_args = 1..)]
        open: Vec<PathBuf>,
    },
    /// List a scene's keys: name, unit, default, valid range and what each sets (Markdown).
    Keys {
        /// The scene: silo, silo-loaded or impact.
        scene: String,
    },
    /// Print this machine's processor and the SIMD paths it runs (JSON).
    Cpu,
    /// Run the analytic validation cases; exits non-zero if any is out of tolerance.
    Validate {
        /// Print one JSON object instead of a table.
        #[arg(long)]
        json: bool,
        /// Run only the groups whose name is given (t1 … t8, damping, incline).
        #[arg(long)]
        only: Vec<String>,
    },
}

#[cfg(feature = "app")]
fn app_cmd(
    scene: &str,
    screenshot: Option<PathBuf>,
    seconds: f64,
    color_by: &str,
    link: Option<&str>,
    theme: &str,
    open: &[PathBuf],
) -> i32 {
    use crate::app::{ColorBy, NativeRun};
    let color_by = match color_by {
        "speed" => ColorBy::Speed,
        "force" => ColorBy::Force,
        "stress" => ColorBy::Stress,
        "height" => ColorBy::Height,
        other => {
            eprintln!("error: --color-by = \"{other}\" is not a colouring (valid: speed, force, stress, height)");
            return 2;
        }
    };
    if crate::app::link::scene_kind(scene).is_none() {
        eprintln!("error: --scene = \"{scene}\" is not a scene of the app (valid: silo, silo-loaded, impact, drag)");
        return 2;
    }
    if !(seconds.is_finite() && seconds >= 0.0) {
        eprintln!("error: --seconds = {seconds} is out of range (valid: a finite number ≥ 0)");
        return 2;
    }
    if !["standard", "projector"].contains(&theme) {
        eprintln!("error: --theme = \"{theme}\" is not a theme (valid: standard, projector)");
        return 2;
    }
    // The scene and theme go into the link; the link's own keys come after, so its scene wins.
    let mut query = format!("scene={scene}&theme={theme}");
    if let Some(l) = link {
        query.push('&');
        query.push_str(l.trim_start_matches('?'));
    }
    let open = if open.is_empty() {
        None
    } else {
        match lammps::read_snapshots(open) {
            Ok(s) => {
                let label = match open {
                    [one] => one.display().to_string(),
                    _ => format!("{} dumps", open.len()),
                };
                Some((s, label))
            }
            Err(e) => {
                eprintln!("error: --open: {e}");
                return 2;
            }
        }
    };
    match crate::app::run_native_with(NativeRun { link: Some(query), screenshot, seconds, color_by: Some(color_by), open, scene: None }) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: the app could not start: {e} (it needs a display: DISPLAY or WAYLAND_DISPLAY)");
            2
        }
    }
}

/// Runs the command line; returns the process exit code.
pub fn main_with(cli: Cli) -> i32 {
    let r = match cli.command {
        Command::Run { scene, set, out, save_packing, packing, packing_up, save_state, load_state, stop_after, vtk, vtk_every } => {
            let state = RunFiles { save: save_state.as_deref(), load: load_state.as_deref(), stop_after, vtk: vtk.as_deref(), vtk_every };
            run(&scene, &set, &out, save_packing.as_deref(), packing.as_deref(), &packing_up, state)
        }
        Command::Export { code: _, scene, packing, packing_up, set, steps, dump_every, out } => {
            export_lammps(&scene, &set, packing.as_deref(), &packing_up, (steps, dump_every), &out)
        }
        Command::Import { code: _, dumps, set, out } => import_lammps(&dumps, &set, &out),
        Command::Tradeoff { out, quick, silo_count } => tradeoff::tradeoff(&out, quick, silo_count),
        Command::Bench(args) => bench::bench(&args),
        Command::Sweep(args) => sweep::sweep(&args),
        Command::Validate { json, only } => return validate_cmd(json, &only),
        Command::Keys { scene } => keys_cmd(&scene),
        Command::Cpu => {
            let paths: Vec<String> = crate::sim::simd::available().iter().map(|p| p.to_string()).collect();
            let auto = crate::sim::WorldBuilder::new(Default::default()).build().map(|w| w.simd_path().to_string());
            auto.map(|auto| println!("{}", json!({ "cpu": crate::sim::simd::cpu_model(), "simd_available": paths, "simd_auto": auto })))
        }
        #[cfg(feature = "app")]
        Command::App { scene, screenshot, seconds, color_by, link, theme, open } => {
            return app_cmd(&scene, screenshot, seconds, &color_by, link.as_deref(), &theme, &open);
        }
    };
    match r {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {e}");
            2
        }
    }
}

/// Reads the `key=value` pairs of a scene: a TOML file's table (its `scene` key names the preset)
/// followed by the `--set` overrides.
fn scene_pairs(scene: &str, set: &[String]) -> Result<(String, Vec<(String, String)>)> {
    let mut pairs = Vec::new();
    let mut name = scene.to_string();
    if scene.ends_with(".toml") || Path::new(scene).is_file() {
        let text = std::fs::read_to_string(scene).map_err(|e| Error::Scene(format!("cannot read scene file {scene}: {e}")))?;
        let table: toml::Table = toml::from_str(&text).map_err(|e| scene_file_error(scene, &text, &e))?;
        name = String::from("impact");
        for (k, v) in table {
            let value = match v {
                toml::Value::String(s) => s,
                other => other.to_string(),
            };
            if k == "scene" {
                name = value;
            } else {
                pairs.push((k, value));
            }
        }
    }
    for s in set {
        let (k, v) = split_assignment(s)?;
        pairs.push((k.to_string(), v.to_string()));
    }
    Ok((name, pairs))
}

/// A scene file's syntax error, with the line and column where it is.
fn scene_file_error(scene: &str, text: &str, e: &toml::de::Error) -> Error {
    let message = e.message().trim();
    match e.span() {
        Some(span) => {
            let before = &text[..span.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
            // The text the error points at, when it is a short one-line token (a key, a value).
            let at = text.get(span.clone()).filter(|t| !t.is_empty() && t.len() <= 40 && !t.contains('\n'));
            let at = at.map_or(String::new(), |t| format!(" (`{t}`)"));
            Error::Scene(format!("scene file {scene}, line {line}, column {column}{at}: {message}"))
        }
        None => Error::Scene(format!("scene file {scene}: {message}")),
    }
}

/// Reads a packing file whose vertical axis is `up` (y or z) into grainlab's frame (y up).
pub fn read_packing(path: &Path, up: &str) -> Result<Vec<(crate::Vec3, crate::Real)>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::Scene(format!("cannot read the packing {}: {e}", path.display())))?;
    let mut grains = crate::scene::packing::parse_packing(&text)?;
    if up == "z" {
        for (x, _) in &mut grains {
            *x = crate::Vec3::new(x.x, x.z, x.y);
        }
    }
    Ok(grains)
}

/// The files `run` keeps besides its outputs: the state file and the ParaView series (see
/// [`Command::Run`]).
#[derive(Clone, Copy, Default)]
pub struct RunFiles<'a> {
    /// Where the run's state is kept.
    pub save: Option<&'a Path>,
    /// The state to continue from.
    pub load: Option<&'a Path>,
    /// The step count at which the run stops and saves.
    pub stop_after: Option<u64>,
    /// Where the ParaView series goes.
    pub vtk: Option<&'a Path>,
    /// Steps between two of its frames.
    pub vtk_every: u64,
}

#[allow(clippy::too_many_arguments)]
fn run(
    scene: &str,
    set: &[String],
    out: &Path,
    save_packing: Option<&Path>,
    packing: Option<&Path>,
    up: &str,
    state: RunFiles,
) -> Result<()> {
    let (name, pairs) = scene_pairs(scene, set)?;
    let uses_state = state.save.is_some() || state.load.is_some();
    if uses_state && !matches!(name.as_str(), "silo" | "silo-loaded" | "drag") {
        return Err(Error::Scene(format!("--save-state and --load-state are for silo, silo-loaded and drag, not `{name}`")));
    }
    if state.vtk.is_some() && !matches!(name.as_str(), "silo" | "silo-loaded" | "drag") {
        return Err(Error::Scene(format!("--vtk is for silo, silo-loaded and drag, not `{name}`")));
    }
    if state.load.is_some() {
        if packing.is_some() {
            return Err(Error::Scene("--load-state continues a run: it cannot also start from --packing".into()));
        }
        if let Some((k, _)) = pairs.iter().find(|(k, _)| k != "threads") {
            return Err(Error::Scene(format!(
                "--set {k}: a run continued from a state file keeps its saved parameters (only `threads` may change)"
            )));
        }
    }
    let packing = packing.map(|p| read_packing(p, up)).transpose()?;
    let io = |e: std::io::Error| Error::Scene(format!("cannot write to {}: {e}", out.display()));
    std::fs::create_dir_all(out).map_err(io)?;
    match name.as_str() {
        "impact" => {
            if save_packing.is_some() || packing.is_some() {
                return Err(Error::Scene("--packing and --save-packing are for the silo and the drag, not the impact".into()));
            }
            let mut p = ImpactParams::default();
            p.set_all(pairs.iter().map(|(k, v)| (k.as_str(), v.as_str())))?;
            let start = std::time::Instant::now();
            let r = p.run()?;
            let summary = json!({
                "scene": "impact",
                "contact_duration": r.contact_duration,
                "max_overlap": r.max_overlap,
                "max_normal_force": r.max_normal_force,
                "restitution": r.restitution,
                "tangential_restitution": if r.tangential_restitution.is_finite() { json!(r.tangential_restitution) } else { json!(null) },
                "rebound_spin": r.rebound_spin,
                "rebound_angle_deg": r.rebound_angle_deg,
                "steps": r.steps,
                "dt": r.dt,
                "wall_seconds": start.elapsed().as_secs_f64(),
                "hertz": { "max_overlap": r.hertz.max_overlap, "max_normal_force": r.hertz.max_force, "contact_duration": r.hertz.duration },
            });
            let path = out.join("summary.json");
            std::fs::write(&path, serde_json::to_string_pretty(&summary).unwrap()).map_err(io)?;
            println!("{}", serde_json::to_string(&summary).unwrap());
            Ok(())
        }
        "silo" | "silo-loaded" => {
            let mut p = if name == "silo" { SiloParams::default() } else { SiloParams::loaded() };
            p.set_all(pairs.iter().map(|(k, v)| (k.as_str(), v.as_str())))?;
            silo::run_silo(&name, p, out, save_packing, packing.as_deref(), state)
        }
        "drag" => {
            let mut p = DragParams::default();
            p.set_all(pairs.iter().map(|(k, v)| (k.as_str(), v.as_str())))?;
            drag::run_drag(p, out, save_packing, packing.as_deref(), state)
        }
        other => Err(Error::Scene(format!("unknown scene `{other}`; valid scenes are: drag, impact, silo, silo-loaded"))),
    }
}

fn export_lammps(scene: &str, set: &[String], packing: Option<&Path>, up: &str, run: (Option<u64>, Option<u64>), out: &Path) -> Result<()> {
    let (name, pairs) = scene_pairs(scene, set)?;
    let check_steps = |flag: &str, n: u64| {
        if n == 0 {
            return Err(Error::InvalidParameter { name: flag.into(), value: "0".into(), valid: "a whole number of steps ≥ 1".into() });
        }
        Ok(n)
    };
    let pairs = pairs.iter().map(|(k, v)| (k.as_str(), v.as_str()));
    let grains = match name.as_str() {
        "silo" => {
            let packing =
                packing.ok_or_else(|| Error::Scene("export lammps silo: give the settled packing to export, --packing FILE".into()))?;
            let run = lammps::ExportRun {
                steps: check_steps("--steps", run.0.unwrap_or(2000))?,
                dump_every: check_steps("--dump-every", run.1.unwrap_or(250))?,
            };
            let mut p = SiloParams::default();
            p.set_all(pairs)?;
            let grains = read_packing(packing, up)?;
            p.count = grains.len() as u64;
            let world = p.world_from_packing(&grains)?;
            lammps::export_silo(&p, &world, &run, out)?;
            grains.len()
        }
        "drag" => {
            let mut p = DragParams::default();
            p.set_all(pairs)?;
            let dump_every = check_steps("--dump-every", run.1.unwrap_or(5000))?;
            let run_steps = run.0.map(|n| check_steps("--steps", n)).transpose()?;
            let mut drag = match packing {
                Some(f) => Drag::from_packing(p.clone(), &read_packing(f, up)?)?,
                None => Drag::new(p.clone())?,
            };
            eprintln!("export lammps drag: grainlab prepares the bed and settles it around the intruder …");
            drag.prepare()?;
            drag.clear_contact_history()?;
            let world = drag.current_world();
            // The whole drag_distance: the ramp costs half its time.
            let ramp = world.bodies()[0].motion.ramp;
            let whole = ((p.distance / p.speed.abs() + 0.5 * ramp) / world.config().dt).ceil() as u64;
            let run = lammps::ExportRun { steps: run_steps.unwrap_or(whole), dump_every };
            lammps::export_drag(&p, world, &run, out)?;
            // grainlab's own state of the drag as exported, from which `import lammps
            // rod-force.txt` measures LAMMPS's drag as `run drag` measures its own.
            silo::write_state(&out.join("drag.state"), &drag.save_state()?)?;
            world.particles().len()
        }
        _ => return Err(Error::Scene(format!("export lammps: the scene `{name}` is not exported (valid: silo, drag)"))),
    };
    println!(
        "{}",
        json!({ "code": "lammps", "scene": name, "grains": grains, "deck": out.join("in.grainlab"), "data": out.join("grains.data") })
    );
    Ok(())
}

fn import_lammps(dumps: &[PathBuf], set: &[String], out: &Path) -> Result<()> {
    if let [file] = dumps
        && file.file_name().is_some_and(|n| n == "rod-force.txt")
    {
        return import_lammps_drag(file, set, out);
    }
    let mut p = SiloParams::default();
    for s in set {
        let (k, v) = split_assignment(s)?;
        p.set(k, v)?;
    }
    let snapshots = lammps::read_snapshots(dumps)?;
    let measured = lammps::measure_snapshots(&mut p, &snapshots)?;
    std::fs::create_dir_all(out).map_err(|e| Error::Scene(format!("cannot write to {}: {e}", out.display())))?;
    let steps: Vec<u64> = snapshots.iter().map(|s| s.grains.step).collect();
    let run = json!({ "source": "lammps", "dumps": dumps, "steps": steps, "samples": snapshots.len() });
    silo::write_outputs("lammps-import", &p, &measured, run, out)
}

/// `import lammps DIR/rod-force.txt`: LAMMPS's force on the intruder, measured as `run drag`
/// measures its own, with the bed of the drag as exported (DIR/drag.state).
fn import_lammps_drag(file: &Path, set: &[String], out: &Path) -> Result<()> {
    if let Some(s) = set.first() {
        return Err(Error::Scene(format!("import lammps rod-force.txt: --set {s}: the drag's parameters are those it was exported with")));
    }
    let state = file.with_file_name("drag.state");
    let read = |p: &Path| {
        std::fs::read(p)
            .map_err(|e| Error::Scene(format!("cannot read {} (written by export lammps drag beside the deck): {e}", p.display())))
    };
    let mut d = Drag::load_state(&read(&state)?, &state.display().to_string(), None)?;
    let (t0, x0) = (d.current_world().time(), d.current_world().bodies().first().map_or(0.0, |b| b.position.x));
    let text = String::from_utf8_lossy(&read(file)?).into_owned();
    d.samples = lammps::read_rod_force(&text, &file.display().to_string(), t0, x0)?;
    std::fs::create_dir_all(out).map_err(|e| Error::Scene(format!("cannot write to {}: {e}", out.display())))?;
    // The run's clock at LAMMPS's last sample: the exported drag's, and LAMMPS's steps on from it.
    let ran = d.samples.last().map_or(0.0, |s| s.time) - t0;
    let steps = d.steps() + (ran / d.current_world().config().dt).round() as u64;
    let extra = json!({ "source": "lammps", "rod_force": file, "steps": steps, "sim_time": d.time() + ran });
    drag::write_outputs(&d, out, 0.0, extra)
}

/// The key list of `scene`, one Markdown item a line (the README's lists are these).
pub fn scene_keys(scene: &str) -> Result<Vec<String>> {
    match scene {
        "silo" | "silo-loaded" => Ok(SiloParams::describe_keys()),
        "impact" => Ok(ImpactParams::describe_keys()),
        "drag" => Ok(DragParams::describe_keys()),
        other => Err(Error::Scene(format!("unknown scene `{other}`; valid scenes are: drag, impact, silo, silo-loaded"))),
    }
}

fn keys_cmd(scene: &str) -> Result<()> {
    for line in scene_keys(scene)? {
        println!("{line}");
    }
    Ok(())
}

fn validate_cmd(json_out: bool, only: &[String]) -> i32 {
    let groups: Vec<_> = validate::groups().into_iter().filter(|g| only.is_empty() || only.iter().any(|o| o == g.name)).collect();
    let bar = if json_out { ProgressBar::hidden() } else { ProgressBar::new(groups.len() as u64) };
    bar.set_style(ProgressStyle::with_template("{bar:30} {pos}/{len} {msg}").unwrap());
    let mut checks: Vec<Check> = Vec::new();
    let mut failures = 0;
    for g in &groups {
        bar.set_message(g.title);
        match (g.run)() {
            Ok(c) => checks.extend(c),
            Err(e) => {
                bar.suspend(|| eprintln!("{}: error: {e}", g.name));
                failures += 1;
            }
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    failures += checks.iter().filter(|c| !c.passed()).count();
    if json_out {
        let cases: Vec<_> = checks
            .iter()
            .map(|c| {
                json!({
                    "case": c.case, "quantity": c.quantity, "measured": c.measured, "reference": c.reference,
                    "error": c.error, "tolerance": c.tolerance, "kind": format!("{:?}", c.kind), "passed": c.passed(),
                })
            })
            .collect();
        println!("{}", json!({ "passed": failures == 0, "failures": failures, "checks": cases }));
    } else {
        println!("{:<22} {:<52} {:>13} {:>13} {:>10} {:>9}  ", "case", "quantity", "measured", "reference", "error", "tol");
        for c in &checks {
            let (m, r) = match c.kind {
                ErrorKind::CurveL1 => (format!("{:.4}", c.measured), "paper".to_string()),
                ErrorKind::Condition => (format!("{:.4}", c.measured), "holds".to_string()),
                ErrorKind::Report if c.reference == 0.0 => (format!("{:.4}", c.measured), "paper".to_string()),
                _ => (format!("{:.6e}", c.measured), format!("{:.6e}", c.reference)),
            };
            println!(
                "{:<22} {:<52} {:>13} {:>13} {:>10.2e} {:>9.1e}  {}",
                c.case,
                c.quantity,
                m,
                r,
                c.error,
                c.tolerance,
                match (c.kind, c.passed()) {
                    (ErrorKind::Report, _) =>
                        if c.error <= c.tolerance {
                            "report: within"
                        } else {
                            "report: UNMET"
                        },
                    (_, true) => "ok",
                    _ => "FAIL",
                }
            );
        }
        let reported = checks.iter().filter(|c| c.kind == ErrorKind::Report).count();
        let unmet = checks.iter().filter(|c| c.kind == ErrorKind::Report && !(c.error <= c.tolerance)).count();
        println!("{reported} reported, not asserted ({unmet} outside the tolerance a check would use: see the quantity's text)");
        let failed_checks = checks.iter().filter(|c| !c.passed()).count();
        println!("validate: {} passed, {} failed", checks.len() - reported - failed_checks, failures);
    }
    if failures == 0 { 0 } else { 1 }
}
