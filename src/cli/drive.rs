//! The run loop of the scenes that `run` takes through phases (silo, silo-loaded, drag): the
//! progress bar, `--stop-after`, `--save-state` every few minutes and at the end, and the frames
//! of `--vtk`.

use super::RunFiles;
use super::vtk::VtkSeries;
use crate::error::Result;
use crate::math::Real;
use crate::sim::World;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;

/// Wall-clock seconds between two writes of `--save-state` during a run.
pub(super) const STATE_SAVE_INTERVAL_S: u64 = 300;

/// A scene that advances through phases to an end.
pub(super) trait Staged {
    /// The world being stepped now.
    fn world(&self) -> &World;
    /// Steps since the run began (for the drag, its bed's and then the intruder's world's).
    fn steps(&self) -> u64;
    /// Simulated time since the run began (s), likewise.
    fn time(&self) -> Real;
    /// Whether the last phase is over.
    fn done(&self) -> bool;
    /// Advances up to `max_steps` steps.
    fn advance(&mut self, max_steps: u64) -> Result<()>;
    /// Fraction of the run done, roughly.
    fn progress(&self) -> Real;
    /// The phase's name.
    fn phase_name(&self) -> &'static str;
    /// A short status for the progress bar.
    fn status(&self) -> String;
    /// The run's state file (scene `name`).
    fn state(&self, name: &str) -> Result<Vec<u8>>;
    /// Keeps the contacts' forces (for the `--vtk` frames; the run's bits stay as they are).
    fn record_forces(&mut self);
}

/// Runs `scene` (named `name`) to its end, or to `--stop-after` where it saves and prints where it
/// stopped; `after` is called after each chunk of steps. Returns whether the run reached its end.
pub(super) fn drive<S: Staged>(scene: &mut S, name: &str, state: RunFiles, mut after: impl FnMut(&S) -> Result<()>) -> Result<bool> {
    let bar = ProgressBar::new(1000);
    bar.set_style(ProgressStyle::with_template("{spinner} {msg:>16} {bar:30} {percent}% {elapsed}").unwrap());
    let mut last_save = std::time::Instant::now();
    let mut vtk = state.vtk.map(|dir| VtkSeries::new(dir, state.vtk_every, scene.time())).transpose()?;
    if vtk.is_some() {
        scene.record_forces();
    }
    while !scene.done() {
        let mut chunk = state.stop_after.map_or(500, |n| n.saturating_sub(scene.steps()).min(500));
        if chunk == 0 {
            break;
        }
        if let Some(series) = &mut vtk {
            if series.steps_to_next(scene.steps()) == 0 {
                series.write(scene.world(), scene.time())?;
            }
            let next = match series.steps_to_next(scene.steps()) {
                0 => series.every,
                n => n,
            };
            chunk = chunk.min(next);
        }
        scene.advance(chunk)?;
        bar.set_position((1000.0 * scene.progress()) as u64);
        bar.set_message(scene.status());
        after(scene)?;
        if let Some(path) = state.save
            && last_save.elapsed().as_secs() >= STATE_SAVE_INTERVAL_S
        {
            super::silo::write_state(path, &scene.state(name)?)?;
            last_save = std::time::Instant::now();
        }
    }
    bar.finish_and_clear();
    if let Some(series) = &mut vtk {
        series.write(scene.world(), scene.time())?;
    }
    if let Some(path) = state.save {
        super::silo::write_state(path, &scene.state(name)?)?;
    }
    if !scene.done() {
        let path = state.save.expect("--stop-after requires --save-state").display();
        println!("{}", json!({ "scene": name, "stopped_at_step": scene.steps(), "phase": scene.phase_name(), "state": path.to_string() }));
        return Ok(false);
    }
    Ok(true)
}
