//! The drag scene's parameters: its own keys (the intruder, its motion, the sampling) beside
//! the bed's (every silo key), their defaults and checks.

use super::super::params::{HasMaterial, KeySpec, Kind, SceneParams, Slider, choice_key, count_key, opt_real_key, real_key};
use super::super::silo::SiloParams;
use crate::error::{Result, check};
use crate::math::Real;
use crate::sim::body::Shape;

/// The intruder's shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IntruderShape {
    /// A horizontal cylinder of diameter D whose axis runs along z across the whole width W.
    Cylinder,
    /// A sphere of diameter D.
    Sphere,
}

/// Parameters of the drag scene. Defaults: a bed of 3,000 grains (r = 1 mm) in a 60 × 10 mm box,
/// a cylinder of D = 6 mm at 15 mm below the free surface, dragged 30 mm at 0.02 m/s.
#[derive(Clone, Debug, PartialEq)]
pub struct DragParams {
    /// The bed: the silo's parameters (grains, box, pour, mobilisation, profile). Default: the
    /// silo's, with `count` = 3000, `length` = 0.06 m, `width` = 0.01 m and `dt` = 4e-6 s (≈ 0.1
    /// × the critical step: the drag's own time-step study, on its default bed, is not done, so it
    /// keeps the step its figures were measured at).
    pub bed: SiloParams,
    /// The intruder's shape. Default: cylinder.
    pub shape: IntruderShape,
    /// Its diameter D (m). Default: `6e-3`.
    pub diameter: Real,
    /// The depth of its centre below the bed's free surface (m). Default: `0.015`.
    pub depth: Real,
    /// The x of its centre at the start (m). Default: `0.012` (2 D from the wall at x = 0).
    pub start: Real,
    /// Its speed along +x (m/s; negative drags towards x = 0). Default: `0.02`.
    pub speed: Real,
    /// Its friction μ_i; `None` (default) takes the wall friction μ_w ([`DragParams::mu_i`]).
    pub intruder_friction: Option<Real>,
    /// How far it is dragged (m). Default: `0.03` (5 D).
    pub drag_distance: Real,
    /// Steps between force samples. Default: `10`.
    pub force_sample_every: u64,
    /// Steps between samples of the stress field around the intruder, in its frame, over the
    /// steady window (`rod-field.csv`, `rod-field.png`); 0 (default) samples none, and the run
    /// records no contact forces for it.
    pub field_every: u64,
}

impl Default for DragParams {
    fn default() -> Self {
        DragParams {
            bed: SiloParams { count: 3000, length: 0.06, width: 0.01, dt: Some(4e-6), ..SiloParams::default() },
            shape: IntruderShape::Cylinder,
            diameter: 6e-3,
            depth: 0.015,
            start: 0.012,
            speed: 0.02,
            intruder_friction: None,
            drag_distance: 0.03,
            force_sample_every: 10,
            field_every: 0,
        }
    }
}

/// The drag's keys: its own (the intruder, its motion, the sampling), then every silo key of its
/// bed, with the drag's defaults.
fn keys() -> Vec<KeySpec<DragParams>> {
    let mut keys: Vec<KeySpec<DragParams>> = vec![
        choice_key!("intruder_shape", "a horizontal cylinder across the width W, or a sphere", shape, [
            "cylinder" => IntruderShape::Cylinder,
            "sphere" => IntruderShape::Sphere,
        ]),
        real_key!("intruder_diameter", "m", Kind::positive(), "the intruder's diameter D", diameter),
        real_key!("intruder_depth", "m", Kind::positive(), "depth of its centre below the bed's free surface", depth),
        real_key!("intruder_start", "m", Kind::positive(), "x of its centre at the start", start),
        real_key!(
            "intruder_speed",
            "m/s",
            Kind::Real { min: Real::NEG_INFINITY, max: Real::INFINITY, min_open: true, max_open: true },
            "its speed along x (negative: towards x = 0; not 0)",
            speed,
            slider: Slider { min: 0.005, max: 0.08, log: true }
        ),
        KeySpec {
            slider: Some(Slider { min: 0.0, max: 1.0, log: false }),
            ..opt_real_key!(
                "intruder_friction",
                "",
                Kind::non_negative(),
                "its friction μ_i (default: the wall friction μ_w)",
                intruder_friction
            )
        },
        real_key!("drag_distance", "m", Kind::positive(), "how far it is dragged", drag_distance),
        count_key!("force_sample_every", Kind::count(1, 1_000_000), "steps between force samples", force_sample_every),
        count_key!(
            "field_every",
            Kind::count(0, 1_000_000),
            "steps between samples of the stress field around the intruder, in its frame, over the steady window (0: none)",
            field_every
        ),
    ];
    keys.extend(crate::silo_keys!(DragParams, bed));
    keys
}

impl HasMaterial for DragParams {
    fn material(&self) -> &crate::sim::Material {
        &self.bed.material
    }
    fn material_mut(&mut self) -> &mut crate::sim::Material {
        &mut self.bed.material
    }
}

impl SceneParams for DragParams {
    const SCENE: &'static str = "drag";
    fn keys() -> &'static [KeySpec<DragParams>] {
        static KEYS: std::sync::LazyLock<Vec<KeySpec<DragParams>>> = std::sync::LazyLock::new(keys);
        &KEYS
    }
    fn defaults() -> DragParams {
        DragParams::default()
    }
}

impl DragParams {
    /// The app's drag: 1,200 grains of the command line's stiffness (E = 1e7 Pa, dt = 8e-6 s,
    /// 0.19 × the critical step), poured and mobilised as the app's silo, in a 40 × 8 mm box, a
    /// 6 mm rod 12 mm deep dragged 20 mm at 0.04 m/s (scenes/app-drag.toml). The app's silo's
    /// softer grains (1e6 Pa) cannot carry the rod's force at μ_w near 1: a grain is pressed
    /// into the rod by a quarter of its radius, and the run stops.
    pub fn demo() -> DragParams {
        let mut bed = SiloParams::demo();
        bed.material.youngs_modulus = 1e7;
        (bed.count, bed.length, bed.width, bed.samples, bed.dt) = (1200, 0.04, 0.008, 4, Some(8e-6));
        DragParams { bed, depth: 0.012, start: 0.01, speed: 0.04, drag_distance: 0.02, ..DragParams::default() }
    }

    /// The intruder's friction μ_i (the wall friction μ_w unless set).
    pub fn mu_i(&self) -> Real {
        self.intruder_friction.unwrap_or(self.bed.wall_friction)
    }

    /// The intruder's frontal area (m²): D W for the cylinder across the width, π D²/4 for the
    /// sphere.
    pub fn frontal_area(&self) -> Real {
        match self.shape {
            IntruderShape::Cylinder => self.diameter * self.bed.width,
            IntruderShape::Sphere => std::f64::consts::PI * self.diameter * self.diameter / 4.0,
        }
    }

    /// The x where the drag ends (m).
    pub fn end(&self) -> Real {
        self.start + self.drag_distance * self.speed.signum()
    }

    /// Checks every parameter against its range, and those that depend on the box.
    pub fn check(&self) -> Result<()> {
        self.bed.check()?;
        self.check_keys()?;
        let (d, l, w) = (self.diameter, self.bed.length, self.bed.width);
        let r = self.bed.radius;
        check("intruder_speed", self.speed, self.speed != 0.0, "≠ 0 m/s")?;
        check("intruder_diameter", d, d >= 2.0 * r, &format!("≥ the grain diameter {:.3e} m", 2.0 * r))?;
        if self.shape == IntruderShape::Sphere {
            check("intruder_diameter", d, d < w, &format!("< the box width W = {w:.3e} m"))?;
        }
        let margin = 0.5 * d + 2.0 * r;
        check(
            "intruder_start",
            self.start,
            self.start >= margin && self.start <= l - margin,
            &format!("{margin:.3e} ≤ x ≤ {:.3e} m (a grain diameter clear of the walls)", l - margin),
        )?;
        let end = self.end();
        check(
            "drag_distance",
            self.drag_distance,
            end >= margin && end <= l - margin,
            &format!("ending {margin:.3e} m or more from the walls (it ends at x = {end:.3e} m in a box {l:.3e} m long)"),
        )?;
        check("intruder_depth", self.depth, self.depth >= 0.5 * d + 2.0 * r, &format!("≥ D/2 + d = {:.3e} m (buried)", 0.5 * d + 2.0 * r))?;
        Ok(())
    }

    pub(super) fn body_shape(&self) -> Shape {
        let radius = 0.5 * self.diameter;
        match self.shape {
            IntruderShape::Cylinder => Shape::Cylinder { radius },
            IntruderShape::Sphere => Shape::Sphere { radius },
        }
    }
}
