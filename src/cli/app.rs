//! `grainlab app`: the interactive app in a desktop window (the same as no arguments), optionally
//! started in a link's state, showing LAMMPS's dumps, or screenshotted and closed.

use crate::app::{ColorBy, NativeRun, SceneKind, Theme};
use std::path::PathBuf;

/// The options of `grainlab app`.
#[derive(clap::Args, Debug)]
pub struct AppArgs {
    /// Scene to start with (the names of `run`).
    #[arg(long, value_enum, default_value_t = SceneKind::Silo)]
    pub scene: SceneKind,
    /// Save a PNG of the window here after `--seconds`, print the frame rate (JSON), and exit.
    #[arg(long)]
    pub screenshot: Option<PathBuf>,
    /// Seconds to run before the screenshot (a finite number ≥ 0).
    #[arg(long, default_value_t = 10.0, value_parser = seconds)]
    pub seconds: f64,
    /// Colour grains by.
    #[arg(long, value_enum, default_value_t = ColorBy::Speed)]
    pub color_by: ColorBy,
    /// Start from a link's state, as the web app's URL: "mu_g=0.3&mu_w=0.8&count=2000" (its
    /// `scene` replaces --scene).
    #[arg(long)]
    pub link: Option<String>,
    /// The look: standard (dark) or projector (light, high contrast, larger text).
    #[arg(long, value_enum, default_value_t = Theme::Standard)]
    pub theme: Theme,
    /// Show LAMMPS's dumps of an exported silo deck instead (`dump/grains.STEP.txt`, each with
    /// the `pairs.STEP.txt` beside it): the last drawn, the profile over all.
    #[arg(long, value_name = "DUMP", num_args = 1..)]
    pub open: Vec<PathBuf>,
}

fn seconds(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() && x >= 0.0 => Ok(x),
        _ => Err(format!("{s} is out of range (valid: a finite number ≥ 0)")),
    }
}

/// Runs `grainlab app`; returns the exit code.
pub fn app(a: &AppArgs) -> i32 {
    // The scene and theme go into the link; the link's own keys come after, so its scene wins.
    let mut query = format!("scene={}&theme={}", crate::app::link::scene_name(a.scene), a.theme.name());
    if let Some(l) = &a.link {
        query.push('&');
        query.push_str(l.trim_start_matches('?'));
    }
    let open = if a.open.is_empty() {
        None
    } else {
        match super::lammps::read_snapshots(&a.open) {
            Ok(s) => {
                let label = match a.open.as_slice() {
                    [one] => one.display().to_string(),
                    _ => format!("{} dumps", a.open.len()),
                };
                Some((s, label))
            }
            Err(e) => {
                eprintln!("error: --open: {e}");
                return 2;
            }
        }
    };
    let run = NativeRun {
        link: Some(query),
        screenshot: a.screenshot.clone(),
        seconds: a.seconds,
        color_by: Some(a.color_by),
        open,
        scene: None,
    };
    match crate::app::run_native_with(run) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: the app could not start: {e} (it needs a display: DISPLAY or WAYLAND_DISPLAY)");
            2
        }
    }
}
