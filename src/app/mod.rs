//! The interactive visualiser (feature `app`): one eframe app for the desktop window and the
//! browser canvas. A side panel changes μ_g, μ_w, Janssen's K, the container and the grains live;
//! the central view draws the grains in 3D (wgpu sphere impostors) with the walls and optional
//! force chains; a plot shows σ_yy against depth over the Janssen curve. The simulation runs as
//! many steps as a frame budget allows, so the UI stays responsive.

pub mod render;
#[cfg(target_arch = "wasm32")]
pub mod web;

use crate::analysis::janssen::{self, Janssen};
use crate::analysis::stress::{Profile, ProfileAccumulator, wall_mobilization};
use crate::scene::SceneParams;
use crate::scene::silo::{SIDE_WALLS, Silo, SiloParams};
use crate::{Real, Vec3};
use eframe::egui;
use egui_plot::{Legend, Line, Plot, PlotPoints, Points};
use std::sync::Arc;
use web_time::Instant;

/// Which scene runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SceneKind {
    /// The Janssen silo.
    Silo,
    /// The silo with a piston lid carrying Q0.
    LoadedSilo,
}

/// How grains are coloured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColorBy {
    /// Speed |v| (m/s).
    Speed,
    /// Contact-force magnitude |Σf| (N).
    Force,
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
    budget_ms: f64,
    target_length: Real,
    target_width: Real,
    gpu: bool,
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
            budget_ms: 14.0,
            gpu: false,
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

    /// Re-pours the scene with the current parameters.
    pub fn reset(&mut self) {
        let mut p = self.params.clone();
        if self.kind == SceneKind::LoadedSilo && p.top_pressure <= 0.0 {
            p.top_pressure = Janssen::theory_box(0.6, p.material.density, p.wall_friction, 0.8, p.length, p.width).sigma0;
            self.params.top_pressure = p.top_pressure;
        }
        if self.kind == SceneKind::Silo {
            p.top_pressure = 0.0;
        }
        match Silo::new(p) {
            Ok(mut s) => {
                s.world.set_record_forces(true);
                self.silo = Some(s);
                self.error = None;
            }
            Err(e) => self.error = Some(e.to_string()),
        }
        self.target_length = self.params.length;
        self.target_width = self.params.width;
        self.profile = None;
        self.selected = None;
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

    /// Moves the walls towards the target size at ≤ 2 cm/s (called every frame).
    fn move_walls(&mut self, frame_dt: Real) {
        let Some(s) = &mut self.silo else { return };
        let speed: Real = 0.02;
        for (wall, target) in [(2usize, self.target_length), (4usize, self.target_width)] {
            let w = &s.world.walls()[wall];
            let now = if wall == 2 { w.point.x } else { w.point.z };
            let gap = target - now;
            let v = if gap.abs() < 1e-6 { 0.0 } else { gap.signum() * speed.min(gap.abs() / frame_dt.max(1e-3)) };
            let vel = if wall == 2 { Vec3::new(v, 0.0, 0.0) } else { Vec3::new(0.0, 0.0, v) };
            if w.velocity != vel {
                if let Err(e) = s.world.set_wall_velocity(wall, vel) {
                    self.error = Some(e.to_string());
                }
            }
        }
        if self.params.length != self.target_length || self.params.width != self.target_width {
            let (l, w) = (s.world.walls()[2].point.x, s.world.walls()[4].point.z);
            s.params.length = l;
            s.params.width = w;
        }
    }

    /// Runs the simulation for up to the frame budget; returns the steps taken.
    pub fn step_for(&mut self, budget_ms: f64) -> u64 {
        let Some(s) = &mut self.silo else { return 0 };
        let start = Instant::now();
        let mut steps = 0;
        while start.elapsed().as_secs_f64() * 1e3 < budget_ms {
            match s.advance(20) {
                Ok(_) => steps += 20,
                Err(e) => {
                    self.error = Some(e.to_string());
                    self.running = false;
                    break;
                }
            }
        }
        let secs = start.elapsed().as_secs_f64();
        if secs > 0.0 {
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
            let before = self.kind;
            ui.selectable_value(&mut self.kind, SceneKind::Silo, "silo");
            ui.selectable_value(&mut self.kind, SceneKind::LoadedSilo, "loaded silo");
            if self.kind != before {
                self.params.top_pressure = 0.0;
                self.reset();
            }
        });
        ui.horizontal(|ui| {
            if ui.button(if self.running { "pause" } else { "play" }).clicked() {
                self.running = !self.running;
            }
            if ui.button("step").clicked() {
                if let Some(s) = &mut self.silo {
                    if let Err(e) = s.advance(1) {
                        self.error = Some(e.to_string());
                    }
                }
            }
            if ui.button("reset").clicked() {
                self.reset();
            }
        });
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
        ui.separator();
        ui.horizontal(|ui| {
            ui.label("colour by");
            ui.selectable_value(&mut self.color_by, ColorBy::Speed, "speed");
            ui.selectable_value(&mut self.color_by, ColorBy::Force, "force");
            ui.selectable_value(&mut self.color_by, ColorBy::Height, "height");
        });
        ui.checkbox(&mut self.chains, "force chains");
        ui.separator();
        if let Some(s) = &self.silo {
            let n = s.world.particles().len();
            ui.label(format!("phase: {}   grains: {n}", s.phase().name()));
            ui.label(format!("simulated time: {:.3} s", s.world.time()));
            ui.label(format!("steps/s: {:.0}   particle-steps/s: {:.2e}", self.steps_per_second, self.steps_per_second * n as f64));
            let m = wall_mobilization(&s.world, &SIDE_WALLS);
            ui.label(format!("wall friction mobilised: {:.2}", m.vertical));
        }
        if let Some(e) = &self.error {
            ui.colored_label(egui::Color32::RED, e);
        }
        if let (Some(i), Some(s)) = (self.selected, &self.silo) {
            ui.separator();
            ui.label(format!("grain {i}: contacts (f_n, |f_t|, |f_t|/(μ f_n))"));
            let w = &s.world;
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
        self.move_walls(frame_dt);
        if self.running {
            self.step_for(budget_ms);
        }
        self.update_profile();
    }

    fn plot(&mut self, ui: &mut egui::Ui) {
        let Some(theory) = self.theory() else {
            ui.label("stress profile: waiting for grains");
            return;
        };
        let Some(p) = &self.profile else { return };
        let pts = janssen::profile_points(p);
        let fit = janssen::fit(&pts, p.top_pressure);
        let depth_max = (p.surface - p.floor).max(1e-3);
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
            .x_axis_label("stress (Pa)")
            .y_axis_label("−depth (mm)")
            .height(ui.available_height())
            .show(ui, |plot| {
                plot.points(Points::new("σ_yy measured", pts.iter().map(|(z, sy)| [*sy, -z * 1e3]).collect::<PlotPoints>()).radius(3.0));
                plot.points(
                    Points::new(
                        "σ_rr measured",
                        p.slabs.iter().filter(|s| s.y_hi <= p.surface).map(|s| [s.sigma_rr(), -s.depth * 1e3]).collect::<PlotPoints>(),
                    )
                    .radius(2.5),
                );
                plot.line(Line::new(format!("Janssen, K = {:.2}", self.k_theory), curve(&|z| theory.sigma_yy(z, p.top_pressure))));
                // The fit only once the column is deep enough to constrain it.
                if let Some(f) = fit.filter(|f| f.y0 < 5.0 * depth_max) {
                    plot.line(Line::new(
                        format!("fit: y0 = {:.1} mm", f.y0 * 1e3),
                        curve(&|z| janssen::curve(f.sigma0, f.y0, p.top_pressure, z)),
                    ));
                }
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
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y + (i.zoom_delta() - 1.0) * 100.0);
            self.camera.distance = (self.camera.distance * (1.0 - scroll * 0.002)).clamp(0.01, 2.0);
        }
        let Some(s) = &self.silo else { return };
        let p = s.world.particles();
        let n = p.len();
        let values: Vec<f32> = (0..n)
            .map(|i| match self.color_by {
                ColorBy::Speed => p.v[i].length() as f32,
                ColorBy::Force => p.force[i].length() as f32,
                ColorBy::Height => p.x[i].y as f32,
            })
            .collect();
        let vmax = values.iter().copied().fold(1e-12, f32::max);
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
        let (l, w) = (s.world.walls()[2].point.x, s.world.walls()[4].point.z);
        let floor = s.world.walls()[0].point.y;
        let h = (s.top() - floor).max(0.01) * 1.1;
        let corner = |x: f64, y: f64, z: f64| to_screen(Vec3::new(x, floor + y, z));
        let fill = egui::Color32::from_rgba_unmultiplied(120, 160, 220, 28);
        let edge = egui::Stroke::new(1.0, egui::Color32::from_rgba_unmultiplied(150, 190, 255, 140));
        for quad in [
            [(0.0, 0.0, 0.0), (0.0, h, 0.0), (0.0, h, w), (0.0, 0.0, w)],
            [(l, 0.0, 0.0), (l, h, 0.0), (l, h, w), (l, 0.0, w)],
            [(0.0, 0.0, 0.0), (l, 0.0, 0.0), (l, h, 0.0), (0.0, h, 0.0)],
            [(0.0, 0.0, w), (l, 0.0, w), (l, h, w), (0.0, h, w)],
            [(0.0, 0.0, 0.0), (l, 0.0, 0.0), (l, 0.0, w), (0.0, 0.0, w)],
        ] {
            let pts: Option<Vec<egui::Pos2>> = quad.iter().map(|&(x, y, z)| corner(x, y, z)).collect();
            if let Some(pts) = pts {
                painter.add(egui::Shape::convex_polygon(pts, fill, edge));
            }
        }
        if self.chains {
            let pairs = s.world.pairs();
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
            ColorBy::Height => "m",
        };
        let ink = ui.visuals().text_color();
        painter.text(
            bar.left_top() - egui::vec2(4.0, 4.0),
            egui::Align2::RIGHT_BOTTOM,
            format!("{vmax:.2e} {unit}"),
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
        let n = self.silo.as_ref().map_or(0, |s| s.world.particles().len());
        let slabs = self.profile.as_ref().map_or(0, |p| p.slabs.iter().filter(|s| s.y_hi <= p.surface && s.sigma_yy() > 0.0).count());
        format!("grainlab: {n} grains, {slabs} profile slabs, {:.3e} particle-steps/s", self.steps_per_second * n as f64)
    }

    #[cfg(target_arch = "wasm32")]
    fn publish_status(&self) {
        if let Some(doc) = web_sys::window().and_then(|w| w.document()) {
            doc.set_title(&self.status());
        }
    }
}

/// The interactive defaults, chosen from `grainlab tradeoff`: 1,500 soft grains (E = 1e6 Pa) with
/// dt = 2e-5 s ≈ 0.2 × the critical step (impact error 1.2e-3; σ0 26 % below the stiff reference,
/// against a 15 % pour-to-pour scatter), 5× fewer steps per simulated second than research runs.
pub fn demo_params() -> SiloParams {
    let mut p = SiloParams::default();
    p.set_all([("count", "1500"), ("youngs_modulus", "1e6"), ("dt", "2e-5"), ("mobilize", "0")]).expect("valid demo keys");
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

impl eframe::App for GrainApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let frame_dt = ui.input(|i| i.stable_dt as Real);
        self.move_walls(frame_dt);
        if self.running {
            self.step_for(self.budget_ms);
        }
        if self.last_profile.elapsed().as_secs_f64() > 0.5 {
            self.update_profile();
            self.last_profile = Instant::now();
        }
        egui::Panel::left("panel").resizable(true).default_size(300.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| self.panel(ui));
        });
        egui::Panel::right("plot").resizable(true).default_size(340.0).show(ui, |ui| self.plot(ui));
        egui::CentralPanel::default().show(ui, |ui| self.view3d(ui));
        #[cfg(target_arch = "wasm32")]
        self.publish_status();
        ui.ctx().request_repaint();
    }
}

/// Runs the desktop window.
#[cfg(not(target_arch = "wasm32"))]
pub fn run_native() -> eframe::Result<()> {
    let options = eframe::NativeOptions { depth_buffer: 24, renderer: eframe::Renderer::Wgpu, ..Default::default() };
    eframe::run_native("grainlab", options, Box::new(|cc| Ok(Box::new(GrainApp::new(cc)))))
}
