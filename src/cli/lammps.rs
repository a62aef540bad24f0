//! `grainlab export lammps` and `grainlab import lammps`: the files of the LAMMPS bridge (the deck
//! and data file written, the dumps and the intruder's force file read). What they hold and how
//! they are measured is [`crate::lammps`]'s.

use super::args::{SceneArgs, SetArgs};
use super::io;
use crate::error::{Error, Result};
use crate::lammps::{Deck, ExportRun, SiloRun, Snapshot, read_dump};
use crate::scene::SceneParams;
use crate::scene::drag::{Drag, DragParams};
use crate::scene::params::split_assignment;
use crate::scene::silo::SiloParams;
use crate::scene::{Scene, Summary};
use serde_json::json;
use std::path::{Path, PathBuf};

/// `export CODE`: the codes a scene is exported to.
#[derive(clap::Subcommand, Debug)]
pub enum Export {
    /// A LAMMPS input deck (DIR/in.grainlab) and data file (DIR/grains.data) with the same contact
    /// law: `export lammps silo --packing FILE --out DIR`, or `export lammps drag --out DIR`.
    Lammps(ExportArgs),
}

/// The options of `export lammps`.
#[derive(clap::Args, Debug)]
pub struct ExportArgs {
    /// The scene (silo or drag, or a TOML file of either); for the silo `--packing` is the settled
    /// packing to export as it is, for the drag the bed that grainlab then prepares as `run drag
    /// --packing` does (without it, grainlab pours the bed).
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Steps the deck runs (LAMMPS: `-var steps N`; default: for the silo, grainlab's protocol of
    /// `run silo` phase by phase; with --steps, that many steps with the walls still; for the drag,
    /// the whole drag_distance).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub steps: Option<u64>,
    /// Steps between its dumps of the grains (LAMMPS: `-var dump_every N`; default 250 for the
    /// silo's --steps, 5000 for the drag; the silo's protocol dumps at its samples).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub dump_every: Option<u64>,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
}

/// `import CODE`: the codes whose output is read.
#[derive(clap::Subcommand, Debug)]
pub enum Import {
    /// LAMMPS's output of an exported deck: `import lammps DUMP... --out DIR` reads the grain dumps
    /// (and the contact dumps beside them) and writes what `run silo` writes; `import lammps
    /// DIR/rod-force.txt --out DIR` writes what `run drag` writes.
    Lammps(ImportArgs),
}

/// The options of `import lammps`.
#[derive(clap::Args, Debug)]
pub struct ImportArgs {
    /// The grain dumps (`dump/grains.STEP.txt`), each a sample of the profile; or an exported
    /// drag's `rod-force.txt`, measured with the `drag.state` beside it.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// The silo's keys for the analysis (`slab`, `wall_friction`, …; the box comes from the dumps).
    #[command(flatten)]
    pub set: SetArgs,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
}

/// Writes an exported deck to `dir`: in.grainlab, grains.data, and the folder dump/ its dumps go to.
pub fn write_deck(dir: &Path, deck: &Deck) -> Result<()> {
    io::create_dir(&dir.join("dump"))?;
    io::write(&dir.join("in.grainlab"), &deck.deck)?;
    io::write(&dir.join("grains.data"), &deck.data)
}

/// Runs `export lammps`.
pub fn export(a: &ExportArgs) -> Result<()> {
    let (entry, pairs) = super::scene_file::resolve(&a.scene.scene, &a.scene.set.set)?;
    let pairs = pairs.iter().map(|(k, v)| (k.as_str(), v.as_str()));
    let out = &a.out;
    let grains = match entry.name {
        "silo" => {
            let grains = a
                .scene
                .packing
                .read()?
                .ok_or_else(|| Error::Scene("export lammps silo: give the settled packing to export, --packing FILE".into()))?;
            let run = match (a.steps, a.dump_every) {
                (Some(steps), every) => SiloRun::Steps(ExportRun { steps, dump_every: every.unwrap_or(250) }),
                (None, None) => SiloRun::Protocol,
                (None, Some(_)) => {
                    return Err(Error::Scene(
                        "export lammps silo: --dump-every goes with --steps (the protocol's deck dumps at its samples, every stress_sample_every steps)".into(),
                    ));
                }
            };
            let mut p = SiloParams::default();
            p.set_all(pairs)?;
            p.count = grains.len() as u64;
            let world = p.world_from_packing(&grains)?;
            write_deck(out, &crate::lammps::export_silo(&p, &world, &run)?)?;
            grains.len()
        }
        "drag" => {
            let mut p = DragParams::default();
            p.set_all(pairs)?;
            let mut drag = match a.scene.packing.read()? {
                Some(grains) => Drag::from_packing(p.clone(), &grains)?,
                None => Drag::new(p.clone())?,
            };
            eprintln!("export lammps drag: grainlab prepares the bed and settles it around the intruder …");
            drag.prepare()?;
            drag.clear_contact_history()?;
            let world = drag.current_world();
            // The whole drag_distance: the ramp costs half its time.
            let ramp = world.bodies()[0].motion.ramp;
            let whole = ((p.drag_distance / p.speed.abs() + 0.5 * ramp) / world.config().dt).ceil() as u64;
            let run = ExportRun { steps: a.steps.unwrap_or(whole), dump_every: a.dump_every.unwrap_or(5000) };
            write_deck(out, &crate::lammps::export_drag(&p, world, &run)?)?;
            // grainlab's own state of the drag as exported, from which `import lammps
            // rod-force.txt` measures LAMMPS's drag as `run drag` measures its own.
            io::write_atomic(&out.join("drag.state"), &drag.save_state()?)?;
            world.particles().len()
        }
        other => return Err(Error::Scene(format!("export lammps: the scene `{other}` is not exported (valid: silo, drag)"))),
    };
    println!(
        "{}",
        json!({ "code": "lammps", "scene": entry.name, "grains": grains, "deck": out.join("in.grainlab"), "data": out.join("grains.data") })
    );
    Ok(())
}

/// Runs `import lammps`.
pub fn import(a: &ImportArgs) -> Result<()> {
    if let [file] = a.files.as_slice()
        && file.file_name().is_some_and(|n| n == "rod-force.txt")
    {
        return import_drag(file, &a.set.set, &a.out);
    }
    let mut p = SiloParams::default();
    for s in &a.set.set {
        let (k, v) = split_assignment(s)?;
        p.set(k, v)?;
    }
    let snapshots = read_snapshots(&a.files)?;
    let (measured, _) = crate::lammps::measure_snapshots(&mut p, &snapshots)?;
    io::create_dir(&a.out)?;
    let steps: Vec<u64> = snapshots.iter().map(|s| s.grains.step).collect();
    let dumps: Vec<String> = a.files.iter().map(|f| f.display().to_string()).collect();
    let run = Summary::new().with("source", "lammps").with("dumps", dumps).with("steps", steps).with("samples", snapshots.len());
    super::run::write_outputs(&a.out, crate::scene::silo::outputs("lammps-import", &p, &measured, &[], run), Summary::new())
}

/// `import lammps DIR/rod-force.txt`: LAMMPS's force on the intruder, measured as `run drag`
/// measures its own, with the bed of the drag as exported (DIR/drag.state).
fn import_drag(file: &Path, set: &[String], out: &Path) -> Result<()> {
    if let Some(s) = set.first() {
        return Err(Error::Scene(format!("import lammps rod-force.txt: --set {s}: the drag's parameters are those it was exported with")));
    }
    let state = file.with_file_name("drag.state");
    let mut d = Drag::load_state(
        &io::read(&state, "the exported drag's state (written by export lammps drag beside the deck)")?,
        &state.display().to_string(),
        None,
    )?;
    let (t0, x0) = (d.current_world().time(), d.current_world().bodies().first().map_or(0.0, |b| b.position.x));
    let text = String::from_utf8_lossy(&io::read(file, "LAMMPS's force on the intruder")?).into_owned();
    d.samples = crate::lammps::read_rod_force(&text, &file.display().to_string(), t0, x0)?;
    io::create_dir(out)?;
    // The run's clock at LAMMPS's last sample: the exported drag's, and LAMMPS's steps on from it.
    let ran = d.samples.last().map_or(0.0, |s| s.time) - t0;
    let steps = d.steps() + (ran / d.current_world().config().dt).round() as u64;
    let extra = Summary::new()
        .with("source", "lammps")
        .with("rod_force", file.display().to_string())
        .with("steps", steps)
        .with("sim_time", Scene::time(&d) + ran);
    super::run::write_outputs(out, d.outputs()?, extra)
}

/// Reads the snapshots of the grain dumps `files` (`dump/grains.STEP.txt`, each with its
/// `pairs.STEP.txt` beside it), in the order given.
pub fn read_snapshots(files: &[PathBuf]) -> Result<Vec<Snapshot>> {
    let mut out = Vec::new();
    for f in files {
        for grains in read_dump(&io::read_text(f, "the dump")?, &f.display().to_string())? {
            let pairs_file = f.with_file_name(format!("pairs.{}.txt", grains.step));
            let mut pairs = read_dump(&io::read_text(&pairs_file, "the contact dump")?, &pairs_file.display().to_string())?;
            let k = pairs
                .iter()
                .position(|d| d.step == grains.step)
                .ok_or_else(|| Error::Scene(format!("{} has no snapshot of step {}", pairs_file.display(), grains.step)))?;
            out.push(Snapshot { grains, pairs: pairs.swap_remove(k) });
        }
    }
    if out.is_empty() {
        return Err(Error::Scene("import lammps: no snapshots in the dumps given".into()));
    }
    Ok(out)
}
