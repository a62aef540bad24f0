//! The 3D view: the orbit camera, the grains coloured by a quantity (drawn by [`super::render`]),
//! the translucent walls, force chains, the colour bar, and picking a grain.

use super::{GrainApp, render};
use crate::analysis::stress::grain_stress_yy;
use crate::scene::impact::Target;
use crate::sim::body::Shape;
use crate::{Real, Vec3};
use eframe::egui;
use std::sync::Arc;

/// How grains are coloured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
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

impl GrainApp {
    /// The intruder, drawn over the grains (as if the bed were transparent, so that it is seen
    /// inside): the cylinder as its two end discs at z = 0 and z = W joined along its length, the
    /// sphere as its outline.
    fn draw_intruder(&self, world: &crate::sim::World, painter: &egui::Painter, to_screen: &dyn Fn(Vec3) -> Option<egui::Pos2>) {
        let Some(b) = world.bodies().first() else { return };
        let fill = egui::Color32::from_rgba_unmultiplied(90, 90, 100, 150);
        let edge = egui::Stroke::new(1.5, egui::Color32::from_rgb(40, 40, 48));
        let ring = |z: Real, r: Real| -> Option<Vec<egui::Pos2>> {
            (0..40)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as Real / 40.0;
                    to_screen(Vec3::new(b.position.x + r * a.cos(), b.position.y + r * a.sin(), z))
                })
                .collect()
        };
        match b.shape {
            Shape::Cylinder { radius } => {
                let w = self.bed().map_or(0.0, |s| s.box_size().1);
                let (Some(front), Some(back)) = (ring(0.0, radius), ring(w, radius)) else { return };
                // The hull of both rims is the cylinder's outline from any view.
                let mut pts: Vec<egui::Pos2> = front.iter().chain(&back).copied().collect();
                painter.add(egui::Shape::convex_polygon(convex_hull(&mut pts), fill, edge));
                painter.add(egui::Shape::closed_line(front, edge));
            }
            Shape::Sphere { radius } => {
                let (Some(c), Some(top)) = (to_screen(b.position), to_screen(b.position + Vec3::new(0.0, radius, 0.0))) else { return };
                painter.circle(c, c.distance(top), fill, edge);
            }
        }
    }

    /// The translucent walls to draw: the silo's box (floor and four sides, 10 % above the top
    /// grain), or the impact's wall as a square of 8 radii.
    /// The stress field's principal directions as crosses in the box's mid-plane (z = W/2): in
    /// each cell below the free surface, arms along σ_major and σ_minor, each as long as its stress
    /// over the largest σ_major (at most 0.45 of a cell), magenta for compression.
    fn draw_crosses(&self, painter: &egui::Painter, to_screen: &dyn Fn(Vec3) -> Option<egui::Pos2>) {
        let (Some(f), Some(p)) = (&self.field, &self.profile) else { return };
        let g = &f.grid;
        let z = 0.5 * (g.z0 + g.z1);
        let cells: Vec<_> = f.cells().filter(|c| c.y + 0.5 * g.cell_y <= p.surface).collect();
        let s_max = cells.iter().map(|c| c.major.abs()).fold(1e-300, Real::max);
        let half = 0.45 * g.cell_x.min(g.cell_y);
        let ink = egui::Color32::from_rgb(230, 40, 200);
        for c in cells {
            let a = c.angle_deg.to_radians();
            let major = Vec3::new(a.sin(), a.cos(), 0.0);
            let minor = Vec3::new(a.cos(), -a.sin(), 0.0);
            let centre = Vec3::new(c.x, c.y, z);
            for (dir, s) in [(major, c.major), (minor, c.minor)] {
                let len = half * (s / s_max).clamp(0.0, 1.0);
                if let (Some(a), Some(b)) = (to_screen(centre - dir * len), to_screen(centre + dir * len)) {
                    painter.line_segment([a, b], egui::Stroke::new(2.5, ink));
                }
            }
        }
    }

    fn wall_quads(&self) -> Vec<[Vec3; 4]> {
        if let Some(d) = self.impact() {
            if d.params.target != Target::Wall {
                return Vec::new();
            }
            let a = 4.0 * d.params.radius;
            return vec![[Vec3::new(-a, 0.0, -a), Vec3::new(a, 0.0, -a), Vec3::new(a, 0.0, a), Vec3::new(-a, 0.0, a)]];
        }
        let Some(s) = self.bed() else { return Vec::new() };
        let (l, w) = s.box_size();
        let floor = s.world.walls()[s.box_walls().floor].point.y;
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

    pub(super) fn view3d(&mut self, ui: &mut egui::Ui) {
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
        let stress = if self.color_by == ColorBy::Stress { grain_stress_yy(world, phi) } else { Vec::new() };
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
        self.draw_intruder(world, &painter, &to_screen);
        if self.chains {
            let pairs = world.pairs();
            let fmax = pairs.normal.iter().copied().fold(1e-30, Real::max);
            for k in 0..pairs.normal.len() {
                if pairs.normal[k] > 0.05 * fmax {
                    let (a, b) = (pairs.first[k] as usize, pairs.second[k] as usize);
                    if let (Some(pa), Some(pb)) = (to_screen(p.x[a]), to_screen(p.x[b])) {
                        let width = (4.0 * pairs.normal[k] / fmax) as f32;
                        painter.line_segment([pa, pb], egui::Stroke::new(width, egui::Color32::from_rgb(255, 230, 80)));
                    }
                }
            }
        }
        if self.crosses {
            self.draw_crosses(&painter, &to_screen);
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
        let (quantity, unit) = match self.color_by {
            ColorBy::Speed => ("speed |v|", "m/s"),
            ColorBy::Force => ("contact force |f|", "N"),
            ColorBy::Stress => ("grain σ_yy", "Pa"),
            ColorBy::Height => ("height", "m"),
        };
        // Large enough to read from the back of a lecture room, in the theme's strongest ink.
        let (ink, font) = (ui.visuals().strong_text_color(), egui::FontId::proportional(16.0));
        painter.text(bar.left_top() - egui::vec2(4.0, 24.0), egui::Align2::RIGHT_BOTTOM, quantity, font.clone(), ink);
        painter.text(
            bar.left_top() - egui::vec2(4.0, 4.0),
            egui::Align2::RIGHT_BOTTOM,
            format!("{}{} {unit}", if robust { "≥ " } else { "" }, short_number(vmax)),
            font.clone(),
            ink,
        );
        painter.text(bar.left_bottom() + egui::vec2(-4.0, 4.0), egui::Align2::RIGHT_TOP, format!("0 {unit}"), font, ink);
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

/// A number as a reader takes it in at a glance: three significant figures, plain between 0.01
/// and 10,000 (`1.00`, `0.0312`, `245`), else in powers of ten (`2.45e-5`).
fn short_number(x: f32) -> String {
    let a = x.abs();
    if a == 0.0 {
        "0".into()
    } else if (0.01..10_000.0).contains(&a) {
        let decimals = (2 - a.log10().floor() as i32).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{x:.2e}")
    }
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

/// The convex hull of `pts` (Andrew's monotone chain), counter-clockwise on screen.
fn convex_hull(pts: &mut [egui::Pos2]) -> Vec<egui::Pos2> {
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    let cross = |o: egui::Pos2, a: egui::Pos2, b: egui::Pos2| (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
    let mut hull: Vec<egui::Pos2> = Vec::with_capacity(pts.len() + 1);
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &egui::Pos2>> = if pass == 0 { Box::new(pts.iter()) } else { Box::new(pts.iter().rev()) };
        for &p in iter {
            while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}
