//! The interactive visualiser (feature `app`): one eframe app for the desktop window and the
//! browser canvas. A side panel changes μ_g, μ_w, Janssen's K, the container and the grains live;
//! the central view draws the grains in 3D (wgpu sphere impostors) with the walls and optional
//! force chains; a plot shows σ_yy against depth over the Janssen curve. The simulation runs as
//! many steps as a frame budget allows, so the UI stays responsive.

pub mod impact_demo;
pub mod render;
#[cfg(target_arch = "wasm32")]
pub mod web;

use crate::analysis::janssen::{self, Janssen};
use crate::analysis::stress::{Profile, ProfileAccumulator, wall_mobilization};
use crate::scene::SceneParams;
use crate::scene::impact::{ImpactParams, Target};
use crate::scene::silo::{SIDE_WALLS, Silo, SiloParams};
use crate::sim::World;
use crate::{Real, Vec3};
use eframe::egui;
use egui_plot::{Legend, Line, Plot, PlotPoints, Points};
use impact_demo::{ImpactDemo, demo_impact_params};
use std::sync::Arc;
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
}

/// How grains are coloured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColorBy {
    /// Speed |v| (m/s).
    Speed,
    /// Contact-force magnitude |Σf| (N).
    Force,
    /// The grain's vertical stress σ_yy = (1/V) Σ_c f_y l_y over its contacts, V = (4/3)πR³/φ (Pa).
    Stress,
    /// Height y (m), a neutral reference.
    Height,
}

/// Orbit camera around the box centre.
#[derive(Clone, Copy, Debug)]
pub struct Camera {
    /// Azimuth (rad).
    pub yaw: f32,
    /// Elevation (rad).
    pub pitch: f32,
    /// Distance from the target (m).
    pub distance: f32,
    /// Point looked at (m).
    pub target: glam::Vec3,
}

impl Camera {
    fn eye(&self) -> glam::Vec3 {
        self.target
            + self.distance * glam::Vec3::new(self.pitch.cos() * self.yaw.sin(), self.pitch.sin(), self.pitch.cos() * self.yaw.cos())
    }
    fn view(&self) -> glam::Mat4 {
        glam::camera::rh::view::look_at_mat4(self.eye(), self.target, glam::Vec3::Y)
    }
    fn proj(&self, aspect: f32) -> glam::Mat4 {
        // wgpu clip space: z in [0, 1], y up (glam's "directx" convention).
        glam::camera::rh::proj::directx::perspective(0.8, aspect.max(0.1), 0.01 * self.distance, 20.0 * self.distance)
    }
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
    frames: FrameClock,
    view_rect: Option<egui::Rect>,
    #[cfg(not(target_arch = "wasm32"))]
    capture: Option<capture::Capture>,
}

/// Frame rate and the simulation's share of each frame. The step budget shrinks when drawing is
/// slow so that the UI keeps `TARGET_FPS`; it never exceeds `MAX_BUDGET_MS` (which leaves a
/// 60 Hz frame room to draw). When drawing alone is too slow for `TARGET_FPS` (software
/// rendering), the simulation still gets a quarter of the drawing time (up to `SLOW_BUDGET_MS`):
/// the frame rate then drops by at most 20 % below what drawing allows, and the grains keep moving.
#[derive(Clone, Copy, Debug)]
pub struct FrameClock {
    last: Option<Instant>,
    /// Frames per second (moving average).
    pub fps: f64,
    /// Milliseconds per frame spent outside the simulation (moving average).
    pub other_ms: f64,
    /// Milliseconds of simulation allowed in the next frame.
    pub budget_ms: f64,
    /// Frames drawn.
    pub frames: u64,
}

/// Frame rate the step budget protects (frames/s).
pub const TARGET_FPS: f64 = 40.0;
/// Largest step budget when drawing is fast (ms per frame).
pub const MAX_BUDGET_MS: f64 = 14.0;
/// Largest step budget when drawing alone is slower than `TARGET_FPS` (ms per frame).
pub const SLOW_BUDGET_MS: f64 = 50.0;

impl FrameClock {
    fn new() -> FrameClock {
        FrameClock { last: None, fps: 0.0, other_ms: 0.0, budget_ms: MAX_BUDGET_MS, frames: 0 }
    }

    /// Call once per frame with the milliseconds the simulation took in the previous frame.
    fn tick(&mut self, sim_ms: f64) {
        let now = Instant::now();
        if let Some(last) = self.last {
            let frame_ms = (now - last).as_secs_f64() * 1e3;
            let a = if self.frames < 3 { 1.0 } else { 0.1 };
            self.fps = (1.0 - a) * self.fps + a * 1e3 / frame_ms.max(1e-3);
            self.other_ms = (1.0 - a) * self.other_ms + a * (frame_ms - sim_ms).max(0.0);
            let fast = (1e3 / TARGET_FPS - self.other_ms).min(MAX_BUDGET_MS);
            self.budget_ms = fast.max(0.25 * self.other_ms).clamp(1.0, SLOW_BUDGET_MS);
        }
        self.frames += 1;
        self.last = Some(now);
    }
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
        let params = demo_params();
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
            _ => self.silo.as_ref().map(|s| &s.world),
        }
    }

    /// The running scene.
    pub fn kind(&self) -> SceneKind {
        self.kind
    }

    /// Switches scene and starts it.
    pub fn set_kind(&mut self, kind: SceneKind) {
        if kind != self.kind {
            self.kind = kind;
            self.params.top_pressure = 0.0;
            self.reset();
        }
    }

    /// The frame clock (fps, step budget).
    pub fn frame_clock(&self) -> &FrameClock {
        &self.frames
    }

    /// Restarts the scene with the current parameters (a re-pour for the silos).
    pub fn reset(&mut self) {
        self.profile = None;
        self.selected = None;
        self.error = None;
        if self.kind == SceneKind::Impact {
            self.silo = None;
            match ImpactDemo::new(self.impact_params.clone()) {
                Ok(d) => self.impact = Some(d),
                Err(e) => self.error = Some(e.to_string()),
            }
            let r = self.impact_params.radius as f32;
            self.camera.target = glam::Vec3::new(0.0, if self.impact_params.target == Target::Wall { r } else { 0.0 }, 0.0);
            self.camera.distance = 14.0 * r;
            return;
        }
        self.impact = None;
        let mut p = self.params.clone();
        if self.kind == SceneKind::LoadedSilo && p.top_pressure <= 0.0 {
            p.top_pressure = Janssen::theory_box(0.6, p.material.density, p.wall_friction, 0.8, p.length, p.width).sigma0;
            self.params.top_pressure = p.top_pressure;
        }
        if self.kind == SceneKind::Silo {
            p.top_pressure = 0.0;
        }
        // Stiffer grains need a shorter step: at most the demo's 0.2 × the critical step.
        if let Ok((critical, _)) = p.critical_step() {
            p.dt = p.dt.min(0.2 * critical);
        }
        match Silo::new(p) {
            Ok(mut s) => {
                s.world.set_record_forces(true);
                self.silo = Some(s);
            }
            Err(e) => self.error = Some(e.to_string()),
        }
        self.target_length = self.params.length;
        self.target_width = self.params.width;
        self.camera.target = glam::Vec3::new(0.5 * self.params.length as f32, 0.02, 0.5 * self.params.width as f32);
        self.camera.distance = 0.12;
    }

    /// Sets the wall friction μ_w live (next step).
    pub fn set_wall_friction(&mut self, mu: Real) {
        self.params.wall_friction = mu;
        if let Some(s) = &mut self.silo {
            if let Err(e) = s.world.set_wall_friction(mu) {
                self.error = Some(e.to_string());
            }
            s.params.wall_friction = mu;
        }
    }

    /// Sets the grain friction μ_g live (next step).
    pub fn set_grain_friction(&mut self, mu: Real) {
        self.params.material.friction = mu;
        if let Some(s) = &mut self.silo {
            if let Err(e) = s.world.set_grain_friction(mu) {
                self.error = Some(e.to_string());
            }
            s.params.material.friction = mu;
        }
    }

    /// Asks the side walls to move to a new length L and width W (m); they move smoothly.
    pub fn resize(&mut self, length: Real, width: Real) {
        self.target_length = length;
        self.target_width = width;
    }

    /// Runs the simulation for up to `budget_ms` of this frame (the impact: `frame_dt` seconds of
    /// slow motion); returns the steps taken.
    pub fn step_for(&mut self, frame_dt: Real, budget_ms: f64) -> u64 {
        let start = Instant::now();
        let mut steps = 0;
        let mut failed = None;
        if let Some(d) = &mut self.impact {
            match d.advance(frame_dt) {
                Ok(n) => steps = n,
                Err(e) => failed = Some(e),
            }
        } else if let Some(s) = &mut self.silo {
            let chunk = 20;
            while start.elapsed().as_secs_f64() * 1e3 < budget_ms {
                if let Err(e) = move_walls(s, self.target_length, self.target_width, chunk as Real * s.world.config().dt) {
                    failed = Some(e);
                    break;
                }
                match s.advance(chunk) {
                    Ok(_) => steps += chunk,
                    Err(e) => {
                        failed = Some(e);
                        break;
                    }
                }
            }
        }
        if let Some(e) = failed {
            // The core keeps its last good state; the panel shows why it stopped.
            self.error = Some(e.to_string());
            self.running = false;
        }
        let secs = start.elapsed().as_secs_f64();
        if secs > 0.0 && steps > 0 {
            self.steps_per_second = 0.8 * self.steps_per_second + 0.2 * steps as f64 / secs;
        }
        steps
    }

    fn update_profile(&mut self) {
        let Some(s) = &self.silo else { return };
        if s.world.particles().len() < 20 {
            return;
        }
        let mut acc = ProfileAccumulator::new(s.params.slab);
        acc.add(&s.world, s.world.walls()[2].point.x, s.world.walls()[4].point.z);
        self.profile = acc.profile();
    }

    fn panel(&mut self, ui: &mut egui::Ui) {
        ui.heading("grainlab");
        ui.horizontal(|ui| {
            let mut kind = self.kind;
            ui.selectable_value(&mut kind, SceneKind::Silo, "silo");
            ui.selectable_value(&mut kind, SceneKind::LoadedSilo, "loaded silo");
            ui.selectable_value(&mut kind, SceneKind::Impact, "impact");
            self.set_kind(kind);
        });
        ui.horizontal(|ui| {
            if ui.button(if self.running { "pause" } else { "play" }).clicked() {
                self.running = !self.running;
            }
            if ui.button("step").clicked() {
                let r = match (&mut self.impact, &mut self.silo) {
                    (Some(d), _) => d.world.step(),
                    (None, Some(s)) => s.advance(1).map(|_| ()),
                    _ => Ok(()),
                };
                if let Err(e) = r {
                    self.error = Some(e.to_string());
                }
            }
            if ui.button("reset").clicked() {
                self.reset();
            }
        });
        if self.kind == SceneKind::Impact {
            self.impact_panel(ui);
        } else {
            self.silo_panel(ui);
        }
        ui.separator();
        ui.horizontal(|ui| {
            ui.label("colour by");
            ui.selectable_value(&mut self.color_by, ColorBy::Speed, "speed");
            ui.selectable_value(&mut self.color_by, ColorBy::Force, "force");
            ui.selectable_value(&mut self.color_by, ColorBy::Stress, "σ_yy");
            ui.selectable_value(&mut self.color_by, ColorBy::Height, "height");
        });
        ui.checkbox(&mut self.chains, "force chains");
        ui.separator();
        if let Some(w) = self.world() {
            let n = w.particles().len();
            ui.label(format!("simulated time: {:.4} s", w.time()));
            ui.label(format!("steps/s: {:.0}   particle-steps/s: {:.2e}", self.steps_per_second, self.steps_per_second * n as f64));
            ui.label(format!("frame rate: {:.0} fps   step budget: {:.1} ms", self.frames.fps, self.frames.budget_ms));
        }
        if let Some(e) = &self.error {
            ui.colored_label(egui::Color32::RED, e);
        }
        self.selected_panel(ui);
    }

    fn impact_panel(&mut self, ui: &mut egui::Ui) {
        ui.separator();
        ui.label("Impact (restarts)");
        let p = &mut self.impact_params;
        let mut changed = false;
        ui.horizontal(|ui| {
            ui.label("target");
            changed |= ui.selectable_value(&mut p.target, Target::Wall, "wall").changed();
            changed |= ui.selectable_value(&mut p.target, Target::Sphere, "sphere").changed();
        });
        let mut e_log = p.material.youngs_modulus.log10();
        changed |= ui.add(egui::Slider::new(&mut p.speed, 0.1..=10.0).logarithmic(true).text("speed (m/s)")).changed();
        changed |= ui.add(egui::Slider::new(&mut p.angle_deg, 0.0..=80.0).text("angle from normal (°)")).changed();
        changed |= ui.add(egui::Slider::new(&mut e_log, 5.0..=11.0).text("log10 E (Pa)")).changed();
        changed |= ui.add(egui::Slider::new(&mut p.material.restitution, 0.1..=1.0).text("restitution e")).changed();
        changed |= ui.add(egui::Slider::new(&mut p.material.friction, 0.0..=1.0).text("μ friction")).changed();
        p.material.youngs_modulus = 10f64.powf(e_log);
        if changed {
            self.reset();
        }
        if let Some(d) = &self.impact {
            let h = d.hertz;
            ui.label(format!("slow motion: 1 s on screen = {:.2e} s", d.time_scale()));
            ui.label(format!("Hertz (elastic): t_c {:.3e} s, δ_max {:.3e} m, F_max {:.3e} N", h.duration, h.max_overlap, h.max_force));
            if let Some(r) = d.last {
                ui.label(format!("measured: t_c {:.3e} s, δ_max {:.3e} m, F_max {:.3e} N", r.duration, r.max_overlap, r.max_force));
                ui.label(format!(
                    "restitution {:.3} (set {:.3}), spin after {:.1} rad/s",
                    r.restitution, d.params.material.restitution, r.spin_out
                ));
            }
        }
    }

    fn silo_panel(&mut self, ui: &mut egui::Ui) {
        ui.separator();
        ui.label("Friction (live)");
        let mut mu_g = self.params.material.friction;
        if ui.add(egui::Slider::new(&mut mu_g, 0.0..=1.0).text("μ_g grains")).changed() {
            self.set_grain_friction(mu_g);
        }
        let mut mu_w = self.params.wall_friction;
        if ui.add(egui::Slider::new(&mut mu_w, 0.0..=1.0).text("μ_w walls")).changed() {
            self.set_wall_friction(mu_w);
        }
        ui.add(egui::Slider::new(&mut self.k_theory, 0.2..=1.5).text("K (theory curve)"));
        ui.separator();
        ui.label("Container (walls move)");
        let (mut l, mut w) = (self.target_length * 1e3, self.target_width * 1e3);
        let d = 2e3 * self.params.radius;
        let a = ui.add(egui::Slider::new(&mut l, 3.0 * d..=60.0).text("L (mm)")).changed();
        let b = ui.add(egui::Slider::new(&mut w, 3.0 * d..=60.0).text("W (mm)")).changed();
        if a || b {
            self.resize(l * 1e-3, w * 1e-3);
        }
        ui.separator();
        ui.label("Grains (re-pour)");
        let mut count = self.params.count as u32;
        let mut e_log = self.params.material.youngs_modulus.log10();
        let mut rest = self.params.material.restitution;
        let mut q0 = self.params.top_pressure;
        let mut repour = false;
        repour |= ui.add(egui::Slider::new(&mut count, 50..=5000).text("count")).drag_stopped();
        repour |= ui.add(egui::Slider::new(&mut e_log, 5.0..=7.0).text("log10 E (Pa)")).drag_stopped();
        repour |= ui.add(egui::Slider::new(&mut rest, 0.1..=0.95).text("restitution")).drag_stopped();
        if self.kind == SceneKind::LoadedSilo {
            repour |= ui.add(egui::Slider::new(&mut q0, 0.0..=600.0).text("Q0 (Pa)")).drag_stopped();
        }
        self.params.count = count as u64;
        self.params.material.youngs_modulus = 10f64.powf(e_log);
        self.params.material.restitution = rest;
        self.params.top_pressure = q0;
        if repour {
            self.reset();
        }
        if let Some(s) = &self.silo {
            ui.separator();
            ui.label(format!("phase: {}   grains: {}", s.phase().name(), s.world.particles().len()));
            let m = wall_mobilization(&s.world, &SIDE_WALLS);
            ui.label(format!("wall friction mobilised: {:.2}", m.vertical));
        }
    }

    fn selected_panel(&mut self, ui: &mut egui::Ui) {
        if let (Some(i), Some(w)) = (self.selected, self.world()) {
            ui.separator();
            ui.label(format!("grain {i}: contacts (f_n, |f_t|, |f_t|/(μ f_n))"));
            let pairs = w.pairs();
            for k in 0..pairs.len().min(pairs.force.len()) {
                let (a, b) = (pairs.a[k] as usize, pairs.b[k] as usize);
                if (a == i || b == i) && pairs.normal[k] != 0.0 {
                    let f = pairs.force[k];
                    let n = (w.particles().x[a] - w.particles().x[b]).normalize();
                    let ft = (f - f.dot(n) * n).length();
                    let fnn = pairs.normal[k];
                    let mu = w.pair_params(w.particles().material[a], w.particles().material[b]).friction;
                    ui.label(format!("  {} : {:.2e} N, {:.2e} N, {:.2}", if a == i { b } else { a }, fnn, ft, ft / (mu * fnn).max(1e-30)));
                }
            }
        }
    }

    /// The Janssen curve drawn over the profile: the panel's K, the live μ_w and box size, and the
    /// measured packing fraction.
    pub fn theory(&self) -> Option<Janssen> {
        let (p, s) = (self.profile.as_ref()?, self.silo.as_ref()?);
        let sp = &s.params;
        let (l, w) = (s.world.walls()[2].point.x, s.world.walls()[4].point.z);
        Some(Janssen::theory_box(p.packing_fraction.max(0.1), sp.material.density, sp.wall_friction.max(1e-3), self.k_theory, l, w))
    }

    /// The latest measured profile.
    pub fn profile(&self) -> Option<&Profile> {
        self.profile.as_ref()
    }

    /// One frame of the app without drawing: walls move, the simulation steps for `budget_ms`, the
    /// profile refreshes. (The UI calls the same pieces.)
    pub fn tick(&mut self, frame_dt: Real, budget_ms: f64) {
        if self.running {
            self.step_for(frame_dt, budget_ms);
        }
        self.update_profile();
    }

    fn plot(&mut self, ui: &mut egui::Ui) {
        if let Some(d) = &self.impact {
            Self::impact_plot(d, ui);
            return;
        }
        let Some(theory) = self.theory() else {
            ui.label("stress profile: waiting for grains");
            return;
        };
        let Some(p) = &self.profile else { return };
        let pts = janssen::profile_points(p);
        let depth_max = (p.surface - p.floor).max(1e-3);
        // The fit only once the column constrains it: y0 between 5 % and 5 × the column's depth
        // (with a top load close to σ0 the curve is flat and y0 is not determined).
        let fit = janssen::fit(&pts, p.top_pressure)
            .filter(|f| f.y0.is_finite() && f.sigma0.is_finite() && f.y0 > 0.05 * depth_max && f.y0 < 5.0 * depth_max);
        let (k_measured, _, k_slabs) = janssen::k_saturated(p, fit.map_or(theory.y0, |f| f.y0));
        let rr_name = if k_slabs > 0 && k_measured.is_finite() {
            format!("σ_rr measured; K = σ_rr/σ_yy = {k_measured:.2}")
        } else {
            "σ_rr measured".to_string()
        };
        let curve = |f: &dyn Fn(Real) -> Real| -> PlotPoints {
            (0..=100)
                .map(|k| {
                    let z = depth_max * k as Real / 100.0;
                    [f(z), -z * 1e3]
                })
                .collect()
        };
        Plot::new("profile")
            .legend(Legend::default())
            .include_x(0.0)
            .x_axis_label("stress (Pa)")
            .y_axis_label("−depth (mm)")
            .height(ui.available_height())
            .show(ui, |plot| {
                plot.points(Points::new("σ_yy measured", pts.iter().map(|(z, sy)| [*sy, -z * 1e3]).collect::<PlotPoints>()).radius(3.0));
                plot.points(
                    Points::new(
                        rr_name,
                        p.slabs.iter().filter(|s| s.y_hi <= p.surface).map(|s| [s.sigma_rr(), -s.depth * 1e3]).collect::<PlotPoints>(),
                    )
                    .radius(2.5),
                );
                plot.line(Line::new(format!("Janssen, K = {:.2}", self.k_theory), curve(&|z| theory.sigma_yy(z, p.top_pressure))));
                // The fit, when the column constrains it (see above).
                if let Some(f) = fit {
                    plot.line(Line::new(
                        format!("fit: y0 = {:.1} mm", f.y0 * 1e3),
                        curve(&|z| janssen::curve(f.sigma0, f.y0, p.top_pressure, z)),
                    ));
                }
            });
    }

    /// The translucent walls to draw: the silo's box (floor and four sides, 10 % above the top
    /// grain), or the impact's wall as a square of 8 radii.
    fn wall_quads(&self) -> Vec<[Vec3; 4]> {
        if let Some(d) = &self.impact {
            if d.params.target != Target::Wall {
                return Vec::new();
            }
            let a = 4.0 * d.params.radius;
            return vec![[Vec3::new(-a, 0.0, -a), Vec3::new(a, 0.0, -a), Vec3::new(a, 0.0, a), Vec3::new(-a, 0.0, a)]];
        }
        let Some(s) = &self.silo else { return Vec::new() };
        let (l, w) = (s.world.walls()[2].point.x, s.world.walls()[4].point.z);
        let floor = s.world.walls()[0].point.y;
        let h = (s.top() - floor).max(0.01) * 1.1;
        let c = |x: Real, y: Real, z: Real| Vec3::new(x, floor + y, z);
        let mut quads = Vec::with_capacity(6);
        if let Some(lid) = s.lid() {
            // The piston lid carrying Q0, where it is now.
            let y = s.world.walls()[lid].point.y - floor;
            quads.push([c(0.0, y, 0.0), c(l, y, 0.0), c(l, y, w), c(0.0, y, w)]);
        }
        quads.extend([
            [c(0.0, 0.0, 0.0), c(0.0, h, 0.0), c(0.0, h, w), c(0.0, 0.0, w)],
            [c(l, 0.0, 0.0), c(l, h, 0.0), c(l, h, w), c(l, 0.0, w)],
            [c(0.0, 0.0, 0.0), c(l, 0.0, 0.0), c(l, h, 0.0), c(0.0, h, 0.0)],
            [c(0.0, 0.0, w), c(l, 0.0, w), c(l, h, w), c(0.0, h, w)],
            [c(0.0, 0.0, 0.0), c(l, 0.0, 0.0), c(l, 0.0, w), c(0.0, 0.0, w)],
        ]);
        quads
    }

    /// Force against overlap of the current (or last) contact over Hertz's elastic curve.
    fn impact_plot(d: &ImpactDemo, ui: &mut egui::Ui) {
        let trace = d.shown_trace();
        let d_max = trace.iter().map(|p| p[0]).fold(d.hertz.max_overlap, Real::max) * 1.05;
        let hertz: PlotPoints = (0..=100)
            .map(|k| {
                let x = d_max * k as Real / 100.0;
                [x * 1e6, d.hertz_force(x)]
            })
            .collect();
        Plot::new("force-overlap")
            .legend(Legend::default())
            .x_axis_label("overlap δ (µm)")
            .y_axis_label("normal force f_n (N)")
            .height(ui.available_height())
            .show(ui, |plot| {
                plot.line(Line::new("Hertz, elastic: (4/3) E* √R* δ^3/2", hertz));
                plot.line(Line::new(
                    "simulated f_n (loading and unloading)",
                    trace.iter().map(|p| [p[0] * 1e6, p[1]]).collect::<PlotPoints>(),
                ));
            });
    }

    fn view3d(&mut self, ui: &mut egui::Ui) {
        let (rect, response) = ui.allocate_exact_size(ui.available_size(), egui::Sense::click_and_drag());
        if response.dragged_by(egui::PointerButton::Primary) {
            let d = response.drag_delta();
            self.camera.yaw -= d.x * 0.01;
            self.camera.pitch = (self.camera.pitch + d.y * 0.01).clamp(-1.4, 1.4);
        }
        if response.dragged_by(egui::PointerButton::Secondary) {
            let d = response.drag_delta();
            let right = glam::Vec3::new(self.camera.yaw.cos(), 0.0, -self.camera.yaw.sin());
            self.camera.target += (-d.x * right + d.y * glam::Vec3::Y) * 0.001 * self.camera.distance;
        }
        if let Some(touch) = ui.input(|i| i.multi_touch()) {
            // Two fingers: pan with their mean motion (pinch zoom comes through zoom_delta).
            let d = touch.translation_delta;
            let right = glam::Vec3::new(self.camera.yaw.cos(), 0.0, -self.camera.yaw.sin());
            self.camera.target += (-d.x * right + d.y * glam::Vec3::Y) * 0.001 * self.camera.distance;
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y + (i.zoom_delta() - 1.0) * 100.0);
            self.camera.distance = (self.camera.distance * (1.0 - scroll * 0.002)).clamp(0.01, 2.0);
        }
        self.view_rect = Some(rect);
        let Some(world) = self.world() else { return };
        let p = world.particles();
        let n = p.len();
        let phi = self.profile.as_ref().map_or(0.6, |pr| pr.packing_fraction.clamp(0.3, 0.74));
        let stress = if self.color_by == ColorBy::Stress { crate::analysis::stress::grain_stress_yy(world, phi) } else { Vec::new() };
        let values: Vec<f32> = (0..n)
            .map(|i| match self.color_by {
                ColorBy::Speed => p.v[i].length() as f32,
                ColorBy::Force => p.force[i].length() as f32,
                ColorBy::Stress => stress[i].max(0.0) as f32,
                ColorBy::Height => p.x[i].y as f32,
            })
            .collect();
        // Forces and stresses are broad-tailed (force chains): scale them to the 95th percentile so
        // the bulk is not one colour; the bar's top then reads "≥".
        let robust = matches!(self.color_by, ColorBy::Force | ColorBy::Stress) && n > 20;
        let vmax = if robust {
            let mut sorted = values.clone();
            sorted.sort_unstable_by(f32::total_cmp);
            sorted[(0.95 * (n - 1) as f32) as usize].max(1e-12)
        } else {
            values.iter().copied().fold(1e-12, f32::max)
        };
        let instances: Vec<render::Instance> = (0..n)
            .map(|i| render::Instance {
                center: [p.x[i].x as f32, p.x[i].y as f32, p.x[i].z as f32],
                radius: p.radius[i] as f32,
                color: colormap(values[i] / vmax),
            })
            .collect();
        let aspect = rect.width() / rect.height().max(1.0);
        let (view, proj) = (self.camera.view(), self.camera.proj(aspect));
        if self.gpu {
            ui.painter().add(eframe::egui_wgpu::Callback::new_paint_callback(
                rect,
                render::SpheresCallback { view, proj, instances: Arc::new(instances) },
            ));
        }
        // Walls (translucent) and force chains, projected.
        let vp = proj * view;
        let to_screen = |x: Vec3| -> Option<egui::Pos2> {
            let c = vp * glam::Vec4::new(x.x as f32, x.y as f32, x.z as f32, 1.0);
            if c.w <= 0.0 {
                return None;
            }
            let ndc = c.truncate() / c.w;
            Some(egui::pos2(rect.left() + (ndc.x + 1.0) * 0.5 * rect.width(), rect.top() + (1.0 - ndc.y) * 0.5 * rect.height()))
        };
        let painter = ui.painter_at(rect);
        let fill = egui::Color32::from_rgba_unmultiplied(120, 160, 220, 28);
        let edge = egui::Stroke::new(1.0, egui::Color32::from_rgba_unmultiplied(150, 190, 255, 140));
        for quad in self.wall_quads() {
            let pts: Option<Vec<egui::Pos2>> = quad.iter().map(|&x| to_screen(x)).collect();
            if let Some(pts) = pts {
                painter.add(egui::Shape::convex_polygon(pts, fill, edge));
            }
        }
        if self.chains {
            let pairs = world.pairs();
            let fmax = pairs.normal.iter().copied().fold(1e-30, Real::max);
            for k in 0..pairs.normal.len() {
                if pairs.normal[k] > 0.05 * fmax {
                    let (a, b) = (pairs.a[k] as usize, pairs.b[k] as usize);
                    if let (Some(pa), Some(pb)) = (to_screen(p.x[a]), to_screen(p.x[b])) {
                        let width = (4.0 * pairs.normal[k] / fmax) as f32;
                        painter.line_segment([pa, pb], egui::Stroke::new(width, egui::Color32::from_rgb(255, 230, 80)));
                    }
                }
            }
        }
        // Colour bar with units.
        let bar = egui::Rect::from_min_size(rect.right_top() + egui::vec2(-40.0, 20.0), egui::vec2(14.0, 160.0));
        for k in 0..32 {
            let t = k as f32 / 31.0;
            let c = colormap(t);
            let y0 = bar.bottom() - (k as f32 + 1.0) * bar.height() / 32.0;
            painter.rect_filled(
                egui::Rect::from_min_size(egui::pos2(bar.left(), y0), egui::vec2(bar.width(), bar.height() / 32.0 + 0.5)),
                0.0,
                egui::Color32::from_rgb((c[0] * 255.0) as u8, (c[1] * 255.0) as u8, (c[2] * 255.0) as u8),
            );
        }
        let unit = match self.color_by {
            ColorBy::Speed => "m/s",
            ColorBy::Force => "N",
            ColorBy::Stress => "Pa",
            ColorBy::Height => "m",
        };
        let ink = ui.visuals().text_color();
        painter.text(
            bar.left_top() - egui::vec2(4.0, 4.0),
            egui::Align2::RIGHT_BOTTOM,
            format!("{}{vmax:.2e} {unit}", if robust { "≥ " } else { "" }),
            egui::FontId::proportional(12.0),
            ink,
        );
        painter.text(
            bar.left_bottom() + egui::vec2(-4.0, 4.0),
            egui::Align2::RIGHT_TOP,
            format!("0 {unit}"),
            egui::FontId::proportional(12.0),
            ink,
        );
        // Click a grain: the nearest projected centre within its radius.
        if response.clicked() {
            if let Some(pos) = response.interact_pointer_pos() {
                let mut best = (f32::MAX, None);
                for i in 0..n {
                    if let Some(q) = to_screen(p.x[i]) {
                        let d = q.distance(pos);
                        if d < best.0 && d < 12.0 {
                            best = (d, Some(i));
                        }
                    }
                }
                self.selected = best.1;
            }
        }
    }
}

impl GrainApp {
    /// A one-line status for pages and end-to-end tests: grains, slabs with data, particle-steps/s.
    pub fn status(&self) -> String {
        let n = self.world().map_or(0, |w| w.particles().len());
        let slabs = self.profile.as_ref().map_or(0, |p| p.slabs.iter().filter(|s| s.y_hi <= p.surface && s.sigma_yy() > 0.0).count());
        let phase = match self.kind {
            SceneKind::Impact => "impact",
            _ => self.silo.as_ref().map_or("none", |s| s.phase().name()),
        };
        format!(
            "grainlab: {n} grains, {slabs} profile slabs, {:.3e} particle-steps/s, {:.0} fps, phase {phase}, {:.3} s simulated",
            self.steps_per_second * n as f64,
            self.frames.fps,
            self.world().map_or(0.0, |w| w.time()),
        )
    }

    #[cfg(target_arch = "wasm32")]
    fn publish_status(&self) {
        if let Some(doc) = web_sys::window().and_then(|w| w.document()) {
            doc.set_title(&self.status());
        }
    }
}

/// Drives the side walls (x = L: wall 2, z = W: wall 4) towards the target size at ≤ 2 cm/s of
/// simulated time, so that they arrive exactly within the next `span` seconds of simulation.
fn move_walls(s: &mut Silo, length: Real, width: Real, span: Real) -> crate::Result<()> {
    let speed: Real = 0.02;
    for (wall, target) in [(2usize, length), (4usize, width)] {
        let w = &s.world.walls()[wall];
        let now = if wall == 2 { w.point.x } else { w.point.z };
        let gap = target - now;
        let v = if gap == 0.0 { 0.0 } else { gap.signum() * speed.min(gap.abs() / span) };
        // Only the normal component: a mobilising slide (y) keeps going.
        let vel = if wall == 2 { Vec3::new(v, w.velocity.y, w.velocity.z) } else { Vec3::new(w.velocity.x, w.velocity.y, v) };
        if w.velocity != vel {
            s.world.set_wall_velocity(wall, vel)?;
        }
    }
    s.params.length = s.world.walls()[2].point.x;
    s.params.width = s.world.walls()[4].point.z;
    Ok(())
}

/// The interactive defaults, chosen from `grainlab tradeoff`: 1,500 soft grains (E = 1e6 Pa) with
/// dt = 2e-5 s ≈ 0.2 × the critical step (impact error 1.2e-3; σ0 26 % below the stiff reference,
/// against a 15 % pour-to-pour scatter), 5× fewer steps per simulated second than research runs.
/// The walls then slide up 1 d (the research protocol) so the wall friction is mobilised and σ_yy
/// saturates as Janssen says; without it σ_yy stays near hydrostatic.
pub fn demo_params() -> SiloParams {
    let mut p = SiloParams::default();
    p.set_all([("count", "1500"), ("youngs_modulus", "1e6"), ("dt", "2e-5")]).expect("valid demo keys");
    p
}

/// A perceptual-ish blue → yellow colour map.
fn colormap(t: f32) -> [f32; 4] {
    let t = t.clamp(0.0, 1.0);
    let stops = [[0.18, 0.2, 0.55], [0.13, 0.55, 0.65], [0.35, 0.75, 0.4], [0.98, 0.85, 0.2]];
    let x = t * 3.0;
    let k = (x.floor() as usize).min(2);
    let f = x - k as f32;
    let (a, b) = (stops[k], stops[k + 1]);
    [a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f, a[2] + (b[2] - a[2]) * f, 1.0]
}

impl GrainApp {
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
            if let Some(c) = run.color_by {
                app.color_by = c;
            }
            if let Some(path) = run.screenshot {
                app.capture = Some(capture::Capture::new(path, run.seconds));
            }
            Ok(Box::new(app))
        }),
    )
}

#[cfg(not(target_arch = "wasm32"))]
mod capture {
    //! Self-screenshot of the desktop window (for the Xvfb test): after the given seconds, ask
    //! eframe for the frame, write it as PNG, print one JSON line of what was measured, close.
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
        pub(super) fn capture_frame(&mut self, ctx: &egui::Context) {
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
            let rgba: Vec<u8> = img.pixels.iter().flat_map(|p| p.to_array()).collect();
            let saved = image::RgbaImage::from_raw(img.size[0] as u32, img.size[1] as u32, rgba)
                .ok_or_else(|| "screenshot buffer has the wrong size".to_string())
                .and_then(|im| im.save(&c.path).map_err(|e| e.to_string()));
            match saved {
                Ok(()) => println!(
                    "{{\"screenshot\": \"{}\", \"size\": [{}, {}], \"seconds\": {:.1}, \"frames\": {}, \"fps_mean\": {:.1}, \"fps_recent\": {:.1}, \"status\": \"{}\"}}",
                    c.path.display(),
                    img.size[0],
                    img.size[1],
                    secs,
                    frames - first,
                    (frames - first) as f64 / secs,
                    self.frames.fps,
                    summary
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
