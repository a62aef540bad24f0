//! The bridge to LAMMPS, in one place: the decks `grainlab export lammps` writes ([`deck`]), the
//! dumps and the intruder's force file those decks make, read back ([`dump`], [`read_rod_force`]),
//! and their measurement as grainlab measures its own runs ([`measure_snapshots`]). Core code (no
//! files): the command line reads and writes the files, and the browser app reads dropped dumps
//! with it.

pub mod deck;
mod dump;

pub use deck::{Deck, ExportRun, SiloRun, export_drag, export_silo, tsuji_alpha, tsuji_restitution};
pub use dump::{Dump, Snapshot, read_dump, snapshot_world};

use crate::analysis::drag::ForceSample;
use crate::analysis::field::FieldAccumulator;
use crate::analysis::profile::{ProfileAccumulator, wall_mobilization};
use crate::error::{Error, Result};
use crate::math::{Real, Vec3};
use crate::scene::silo::{Measured, SiloParams};
use crate::sim::{BoxWalls, World};

/// The force samples of an exported drag's `rod-force.txt` (`fix ave/time`: step, time since the
/// drag began, displacement, force and torque of the grains on the intruder), as samples of the
/// drag whose world `start_time` and intruder's `start_x` the deck began from. The step-0 line
/// (the settled bed before the intruder moves) is left out, as grainlab samples only the drag.
pub fn read_rod_force(text: &str, name: &str, start_time: Real, start_x: Real) -> Result<Vec<ForceSample>> {
    let mut out = Vec::new();
    for row in crate::scene::packing::number_rows(text, name) {
        let (k, _, v) = row?;
        let [step, t, dx, fx, fy, fz, tz] = v[..] else {
            return Err(Error::Scene(format!(
                "{name}, line {k}: {} values, not the 7 of an exported drag's rod-force.txt (step t dx fx fy fz tz)",
                v.len()
            )));
        };
        if step > 0.0 {
            out.push(ForceSample { time: start_time + t, x: start_x + dx, force: Vec3::new(fx, fy, fz), torque: tz, walls: None });
        }
    }
    if out.is_empty() {
        return Err(Error::Scene(format!("{name}: no force samples after step 0")));
    }
    Ok(out)
}

/// The silo measurement of the snapshots, as `run silo` measures its own samples (profile and
/// stress field averaged over them, the wall friction mobilised in the last), with the last
/// snapshot's world (the app draws it). `params` takes the box of the dumps.
pub fn measure_snapshots(params: &mut SiloParams, snapshots: &[Snapshot]) -> Result<(Measured, World)> {
    let (mut acc, mut field) = (ProfileAccumulator::new(params.slab), FieldAccumulator::new(params.slab));
    let mut last = None;
    for s in snapshots {
        let world = snapshot_world(params, s)?;
        acc.add(&world, &BoxWalls::OPEN_BOX);
        let (lo, hi) = BoxWalls::OPEN_BOX.bounds(world.walls());
        field.add(&world, lo, hi);
        last = Some(world);
    }
    let none = || Error::Scene("the dumps hold no snapshot".into());
    let world = last.ok_or_else(none)?;
    let measured = Measured {
        profile: acc.profile().ok_or_else(none)?,
        field: field.field().ok_or_else(none)?,
        after: wall_mobilization(&world, &BoxWalls::OPEN_BOX.sides()),
        particles: world.particles().len(),
    };
    Ok((measured, world))
}
