//! The interactive visualiser (feature `app`): one eframe app for the desktop window and the
//! browser canvas. A side panel changes μ_g, μ_w, Janssen's K, the container and the grains live;
//! the central view draws the grains in 3D (wgpu sphere impostors) with the walls and optional
//! force chains; a plot shows σ_yy against depth over the Janssen curve. The simulation runs as
//! many steps as a frame budget allows, so the UI stays responsive.
//!
//! One file per concern, as egui's demo app: the scene session ([`session`]: what runs, its live
//! changes and its stepping), the side panel ([`panel`]), the plots ([`plots`]), the 3D view and
//! picking ([`view3d`], drawn by [`render`]), the frame clock ([`clock`]) and the desktop start-up
//! ([`native`]); [`web`] starts it in the browser. The app keeps no physics or analysis policy of
//! its own: it calls the scenes and the analysis.

pub mod clock;
pub mod impact_demo;
#[cfg(not(target_arch = "wasm32"))]
pub mod native;
mod panel;
mod plots;
pub mod render;
mod session;
pub mod view3d;
#[cfg(target_arch = "wasm32")]
pub mod web;

pub use clock::{FrameClock, MAX_BUDGET_MS, SLOW_BUDGET_MS, TARGET_FPS};
#[cfg(not(target_arch = "wasm32"))]
pub use native::{NativeRun, run_native, run_native_with};
pub use view3d::{Camera, ColorBy};

use crate::Real;
use crate::analysis::profile::Profile;
use crate::scene::drag::{Drag, DragParams};
use crate::scene::impact::ImpactParams;
use crate::scene::silo::{Silo, SiloParams};
use crate::sim::World;
use eframe::egui;
use impact_demo::{ImpactDemo, demo_impact_params};
use web_time::Instant;

/// Which scene runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SceneKind {
    /// The Janssen silo.
    Silo,
    /// The silo with a piston lid carrying Q0.
    LoadedSilo,
    /// One sphere on a wall (or two spheres), in slow motion, with F(δ) over Hertz.
    Impact,
    /// A rod dragged through a bed, with the force on it against its travel.
    Drag,
}

/// The app.
pub struct GrainApp {
    kind: SceneKind,
    params: SiloParams,
    silo: Option<Silo>,
    running: bool,
    error: Option<String>,
    /// K of the theory curve on the plot.
    pub k_theory: Real,
    color_by: ColorBy,
    chains: bool,
    camera: Camera,
    selected: Option<usize>,
    profile: Option<Profile>,
    last_profile: Instant,
    steps_per_second: f64,
    target_length: Real,
    target_width: Real,
    gpu: bool,
    impact_params: ImpactParams,
    impact: Option<ImpactDemo>,
    drag_params: DragParams,
    drag: Option<Drag>,
    frames: FrameClock,
    view_rect: Option<egui::Rect>,
    #[cfg(not(target_arch = "wasm32"))]
    capture: Option<native::capture::Capture>,
}

impl GrainApp {
    /// The app with the interactive defaults (soft grains, a small silo that fills in seconds).
    pub fn new(cc: &eframe::CreationContext<'_>) -> GrainApp {
        let gpu = match cc.wgpu_render_state.as_ref() {
            Some(rs) => {
                render::install(rs);
                true
            }
            None => false,
        };
        let mut app = GrainApp::headless();
        app.gpu = gpu;
        app
    }

    /// The app without a GPU (for UI tests).
    pub fn headless() -> GrainApp {
        let params = SiloParams::demo();
        let mut app = GrainApp {
            kind: SceneKind::Silo,
            target_length: params.length,
            target_width: params.width,
            params,
            silo: None,
            running: true,
            error: None,
            k_theory: 0.8,
            color_by: ColorBy::Speed,
            chains: false,
            camera: Camera { yaw: 0.6, pitch: 0.35, distance: 0.12, target: glam::Vec3::new(0.01, 0.02, 0.01) },
            selected: None,
            profile: None,
            last_profile: Instant::now(),
            steps_per_second: 0.0,
            gpu: false,
            impact_params: demo_impact_params(),
            impact: None,
            drag_params: DragParams::demo(),
            drag: None,
            frames: FrameClock::new(),
            view_rect: None,
            #[cfg(not(target_arch = "wasm32"))]
            capture: None,
        };
        app.reset();
        app
    }

    /// The running silo.
    pub fn silo(&self) -> Option<&Silo> {
        self.silo.as_ref()
    }

    /// The running drag (scene `Drag`).
    pub fn drag(&self) -> Option<&Drag> {
        self.drag.as_ref()
    }

    /// The silo whose box is drawn: the silo's, or the drag's bed.
    fn bed(&self) -> Option<&Silo> {
        self.silo.as_ref().or(self.drag.as_ref().map(|d| &d.bed))
    }

    /// The current parameters.
    pub fn params(&self) -> &SiloParams {
        &self.params
    }

    /// The panel's last error, if any.
    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }

    /// The running impact (scene `Impact`).
    pub fn impact(&self) -> Option<&ImpactDemo> {
        self.impact.as_ref()
    }

    /// The world of the running scene.
    pub fn world(&self) -> Option<&World> {
        match self.kind {
            SceneKind::Impact => self.impact.as_ref().map(|d| &d.world),
            SceneKind::Drag => self.drag.as_ref().map(|d| d.current_world()),
            _ => self.silo.as_ref().map(|s| &s.world),
        }
    }

    /// The running scene.
    pub fn kind(&self) -> SceneKind {
        self.kind
    }

    /// The frame clock (fps, step budget).
    pub fn frame_clock(&self) -> &FrameClock {
        &self.frames
    }

    /// The latest measured profile.
    pub fn profile(&self) -> Option<&Profile> {
        self.profile.as_ref()
    }

    /// One frame: move the walls, step within the budget, refresh the profile, draw the panel, the
    /// plot and the 3D view. The desktop window, the browser and the UI tests all call this.
    pub fn frame(&mut self, ui: &mut egui::Ui) {
        let frame_dt = ui.input(|i| i.stable_dt as Real);
        let sim_start = Instant::now();
        if self.running {
            self.step_for(frame_dt, self.frames.budget_ms);
        }
        let sim_ms = sim_start.elapsed().as_secs_f64() * 1e3;
        if self.profile.is_none() || self.last_profile.elapsed().as_secs_f64() > 0.5 {
            self.update_profile();
            self.last_profile = Instant::now();
        }
        egui::Panel::left("panel").resizable(true).default_size(300.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| self.panel(ui));
        });
        egui::Panel::right("plot").resizable(true).default_size(340.0).show(ui, |ui| self.plot(ui));
        egui::CentralPanel::default().show(ui, |ui| self.view3d(ui));
        self.frames.tick(sim_ms);
        #[cfg(target_arch = "wasm32")]
        self.publish_status();
        #[cfg(not(target_arch = "wasm32"))]
        self.capture_frame(ui.ctx());
        ui.ctx().request_repaint();
    }
}

impl eframe::App for GrainApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.frame(ui);
    }
}
