//! Another code's snapshot in the app: LAMMPS's dumps of a deck that `grainlab export lammps`
//! wrote, opened from the command line (`grainlab app --open DUMP…`) or dropped on the window (in
//! the browser too: the grain dump and its contact dump together). The last snapshot is drawn, with
//! its contact forces (LAMMPS's) in the force chains, the colours and the crosses; the plot shows
//! the profile over all the snapshots opened, as `import lammps` measures it. A snapshot does not
//! run: play and step leave it as it is, reset pours a silo again.

use super::{GrainApp, Live, SceneKind};
use crate::error::{Error, Result};
use crate::lammps::{Snapshot, measure_snapshots};
use crate::scene::silo::{Silo, SiloParams};
use eframe::egui;

/// A dropped file as read: its path (its name in the browser) and its bytes, or why not.
type Arrived = (std::path::PathBuf, std::result::Result<Vec<u8>, String>);

/// Dropped files on their way in (the browser reads them asynchronously).
#[derive(Default)]
pub struct Drops {
    /// The files read so far.
    arrived: std::sync::Arc<std::sync::Mutex<Vec<Arrived>>>,
    /// How many the last drop held (0: none waiting).
    expected: usize,
}

/// What the app shows of an opened snapshot.
#[derive(Clone, Debug)]
pub struct Opened {
    /// Where it came from (the files' names).
    pub label: String,
    /// The steps of the snapshots averaged in the profile.
    pub steps: Vec<u64>,
}

impl GrainApp {
    /// Shows `snapshots` (the last drawn, the profile over all), named `label`; the silo's keys of
    /// `params` are the analysis's (the box comes from the dumps).
    pub fn open_snapshots(&mut self, snapshots: &[Snapshot], label: &str, params: SiloParams) -> Result<()> {
        let mut params = params;
        let (measured, world) = measure_snapshots(&mut params, snapshots).map_err(|e| Error::Scene(format!("{label}: {e}")))?;
        let profile = measured.profile;
        self.kind = SceneKind::Silo;
        (self.selected, self.error, self.field) = (None, None, None);
        self.params = params.clone();
        (self.target_length, self.target_width) = (params.length, params.width);
        self.camera.target = glam::Vec3::new(0.5 * params.length as f32, 0.02, 0.5 * params.width as f32);
        self.live = Some(Live::Silo(Silo::of_snapshot(params, world)));
        self.profile = Some(profile);
        (self.running, self.steps_per_second) = (false, 0.0);
        self.opened = Some(Opened { label: label.to_string(), steps: snapshots.iter().map(|s| s.grains.step).collect() });
        Ok(())
    }

    /// The snapshot shown, if one is.
    pub fn opened(&self) -> Option<&Opened> {
        self.opened.as_ref()
    }

    /// Takes the files dropped on the window: read at once on the desktop, as the browser
    /// delivers them in the browser; opened with [`GrainApp::open_files`] once all have arrived.
    pub(super) fn take_dropped(&mut self, ctx: &egui::Context) {
        let dropped = ctx.input(|i| i.raw.dropped_files.clone());
        if !dropped.is_empty() {
            self.drops.expected = dropped.len();
            let arrived = self.drops.arrived.clone();
            arrived.lock().unwrap().clear();
            for f in dropped {
                let path = f.path().to_path_buf();
                #[cfg(not(target_arch = "wasm32"))]
                arrived.lock().unwrap().push((path, f.bytes()));
                #[cfg(target_arch = "wasm32")]
                {
                    let arrived = arrived.clone();
                    wasm_bindgen_futures::spawn_local(async move {
                        let bytes = f.bytes_async().await;
                        arrived.lock().unwrap().push((path, bytes));
                    });
                }
            }
        }
        if self.drops.expected > 0 && self.drops.arrived.lock().unwrap().len() == self.drops.expected {
            self.drops.expected = 0;
            let files = std::mem::take(&mut *self.drops.arrived.lock().unwrap());
            let mut read = Vec::new();
            for (path, bytes) in files {
                match bytes {
                    Ok(b) => read.push((path, b)),
                    Err(e) => {
                        self.error = Some(format!("cannot read {}: {e}", path.display()));
                        return;
                    }
                }
            }
            self.open_files(read);
        }
    }

    /// Opens dropped files: each grain dump (`grains.STEP.txt`) with its contact dump
    /// (`pairs.STEP.txt`) among them or, on the desktop, beside it. What cannot be opened is
    /// said in the panel.
    pub fn open_files(&mut self, files: Vec<(std::path::PathBuf, Vec<u8>)>) {
        let name = |p: &std::path::Path| p.file_name().map_or(String::new(), |n| n.to_string_lossy().into_owned());
        let mut snapshots = Vec::new();
        let mut names = Vec::new();
        for (path, bytes) in &files {
            let n = name(path);
            let Some(step) = n.strip_prefix("grains.").and_then(|s| s.strip_suffix(".txt")) else { continue };
            let pairs_name = format!("pairs.{step}.txt");
            let pairs = files
                .iter()
                .find(|(p, _)| name(p) == pairs_name)
                .map(|(_, b)| String::from_utf8_lossy(b).into_owned())
                .or_else(|| std::fs::read_to_string(path.with_file_name(&pairs_name)).ok());
            let Some(pairs) = pairs else {
                self.error = Some(format!("{n}: drop its contact dump {pairs_name} with it"));
                return;
            };
            match Snapshot::parse(&String::from_utf8_lossy(bytes), &n, &pairs, &pairs_name, None) {
                Ok(s) => {
                    snapshots.push(s);
                    names.push(n);
                }
                Err(e) => {
                    self.error = Some(e.to_string());
                    return;
                }
            }
        }
        if snapshots.is_empty() {
            self.error = Some("drop a LAMMPS grain dump (grains.STEP.txt) of an exported deck, with its pairs.STEP.txt".into());
            return;
        }
        snapshots.sort_by_key(|s| s.grains.step);
        let label = if names.len() == 1 { names[0].clone() } else { format!("{} dumps", names.len()) };
        if let Err(e) = self.open_snapshots(&snapshots, &label, SiloParams::default()) {
            self.error = Some(e.to_string());
        }
    }

    /// The panel's section for a snapshot: where it came from, and the theory curve's K.
    pub(super) fn snapshot_panel(&mut self, ui: &mut egui::Ui) {
        let Some(o) = &self.opened else { return };
        ui.separator();
        ui.strong("LAMMPS snapshot");
        ui.label(&o.label);
        let n = self.silo().map_or(0, |s| s.world.particles().len());
        let steps = match o.steps.as_slice() {
            [s] => format!("step {s}"),
            [a, .., b] => format!("{} snapshots, steps {a}–{b}", o.steps.len()),
            [] => String::new(),
        };
        ui.label(format!("{n} grains, {steps}; the plot averages them"));
        ui.label("It does not run: reset pours a silo.");
        ui.add(egui::Slider::new(&mut self.k_theory, 0.2..=1.5).text("K (theory curve)"));
    }
}
