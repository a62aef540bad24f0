//! The desktop window: how it starts (scene, colouring, a self-screenshot for tests) and the
//! screenshot itself.

use super::{ColorBy, GrainApp, SceneKind};
use eframe::egui;

/// How the desktop app starts.
#[derive(Clone, Debug, Default)]
pub struct NativeRun {
    /// The scene to start with.
    pub scene: Option<SceneKind>,
    /// Save a screenshot (PNG) here after `seconds`, print the frame rate, and close.
    pub screenshot: Option<std::path::PathBuf>,
    /// Seconds of running before the screenshot.
    pub seconds: f64,
    /// How grains are coloured at start.
    pub color_by: Option<ColorBy>,
    /// A link's query to start from (as the web app's URL; see [`super::link`]); its messages
    /// go to stderr.
    pub link: Option<String>,
    /// Snapshots of another code to show instead (see [`GrainApp::open_snapshots`]), with their
    /// label.
    pub open: Option<(Vec<crate::lammps::Snapshot>, String)>,
}

/// Runs the desktop window.
#[cfg(not(target_arch = "wasm32"))]
pub fn run_native() -> eframe::Result<()> {
    run_native_with(NativeRun::default())
}

/// Runs the desktop window with a start scene and, optionally, a self-screenshot.
#[cfg(not(target_arch = "wasm32"))]
pub fn run_native_with(run: NativeRun) -> eframe::Result<()> {
    let viewport = egui::ViewportBuilder::default().with_inner_size([1280.0, 800.0]).with_title("grainlab");
    let options = eframe::NativeOptions { depth_buffer: 24, renderer: eframe::Renderer::Wgpu, viewport, ..Default::default() };
    eframe::run_native(
        "grainlab",
        options,
        Box::new(move |cc| {
            let mut app = GrainApp::new(cc);
            if let Some(kind) = run.scene {
                app.set_kind(kind);
            }
            if let Some(q) = &run.link {
                for m in app.apply_link(q) {
                    eprintln!("warning: link: {m} (default kept)");
                }
            }
            if let Some(c) = run.color_by {
                app.color_by = c;
            }
            if let Some((snapshots, label)) = &run.open
                && let Err(e) = app.open_snapshots(snapshots, label, crate::scene::silo::SiloParams::default())
            {
                eprintln!("error: {e}");
            }
            if let Some(path) = run.screenshot {
                app.capture = Some(capture::Capture::new(path, run.seconds));
            }
            Ok(Box::new(app))
        }),
    )
}

#[cfg(not(target_arch = "wasm32"))]
pub(crate) mod capture {
    //! Self-screenshot of the desktop window (for the Xvfb test): after the given seconds, ask
    //! eframe for the frame, write it as PNG (and the 3D view alone, as "save view PNG" does), print
    //! one JSON line of what was measured, close.
    use super::{GrainApp, egui};
    use std::path::PathBuf;
    use std::sync::{Arc, Mutex};
    use web_time::Instant;

    type Slot = Arc<Mutex<Option<Arc<egui::ColorImage>>>>;

    pub struct Capture {
        path: PathBuf,
        seconds: f64,
        start: Instant,
        first_frame: Option<u64>,
        slot: Slot,
        requested: bool,
    }

    impl Capture {
        pub fn new(path: PathBuf, seconds: f64) -> Capture {
            Capture { path, seconds, start: Instant::now(), first_frame: None, slot: Arc::default(), requested: false }
        }
    }

    impl GrainApp {
        pub(in crate::app) fn capture_frame(&mut self, ctx: &egui::Context) {
            let frames = self.frames.frames;
            let summary = self.status();
            let Some(c) = &mut self.capture else { return };
            let first = *c.first_frame.get_or_insert(frames);
            if !c.requested && c.start.elapsed().as_secs_f64() >= c.seconds {
                let slot = c.slot.clone();
                ctx.request_screenshot(move |img| *slot.lock().expect("screenshot slot") = Some(img));
                c.requested = true;
            }
            let Some(img) = c.slot.lock().expect("screenshot slot").take() else { return };
            let secs = c.start.elapsed().as_secs_f64();
            let path = c.path.clone();
            // The view alone too, as "save view PNG" writes it (beside the screenshot).
            self.export_dir = path.parent().map_or_else(|| ".".into(), |d| d.to_path_buf());
            self.save_view_png(&img, ctx.pixels_per_point());
            let view = self.exported.clone().unwrap_or_default();
            let c = self.capture.as_mut().expect("capturing");
            let rgba: Vec<u8> = img.pixels.iter().flat_map(|p| p.to_array()).collect();
            let saved = image::RgbaImage::from_raw(img.size[0] as u32, img.size[1] as u32, rgba)
                .ok_or_else(|| "screenshot buffer has the wrong size".to_string())
                .and_then(|im| im.save(&c.path).map_err(|e| e.to_string()));
            match saved {
                Ok(()) => println!(
                    "{{\"screenshot\": \"{}\", \"size\": [{}, {}], \"seconds\": {:.1}, \"frames\": {}, \"fps_mean\": {:.1}, \"fps_recent\": {:.1}, \"status\": \"{}\", \"view\": \"{}\"}}",
                    c.path.display(),
                    img.size[0],
                    img.size[1],
                    secs,
                    frames - first,
                    (frames - first) as f64 / secs,
                    self.frames.fps,
                    summary,
                    view
                ),
                Err(e) => {
                    eprintln!("error: could not write the screenshot {}: {e}", c.path.display());
                    std::process::exit(1);
                }
            }
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }
}
