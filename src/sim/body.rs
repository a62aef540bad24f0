//! Rigid bodies moved through the grains (an intruder): a shape, a prescribed motion, its own
//! material and friction, and the sum of the contact forces the grains exert on it.
//!
//! A body is driven, not integrated: it moves at its prescribed velocity whatever the grains do,
//! so it has no mass, and a contact with it has the grain's mass as its effective mass (as a
//! wall's). The contact law is the grains' own (Hertz, damping, the tangential history with the
//! Coulomb cap), with the body's velocity at the contact point.
//!
//! Effective radius. A sphere of radius r on a sphere of radius R: R* = rR/(r + R). A sphere on a
//! cylinder of radius R meets two principal curvatures, 1/r + 1/R across the axis and 1/r along
//! it: the contact is an ellipse, and Hertz's equivalent radius is R_e = √(R′R″), R′ = rR/(r + R),
//! R″ = r (Johnson 1985, §4.2, eq. 4.26). The ellipse's correction factors (Johnson's F₁) differ
//! from 1 by less than 1 % while R″/R′ = 1 + r/R is below 1.5 (the cylinder at least twice the
//! grain), and are left out: the law stays the sphere's, evaluated at R_e.

use crate::error::{Result, check, check_positive};
use crate::math::{Real, Vec3};

/// The shape of a body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// A cylinder of radius `radius` (m) whose axis runs along z through the body's position,
    /// across the whole container (the course's rod spanning the width W).
    Cylinder {
        /// Radius (m).
        radius: Real,
    },
    /// A sphere of radius `radius` (m) centred on the body's position.
    Sphere {
        /// Radius (m).
        radius: Real,
    },
}

impl Shape {
    /// The radius (m).
    pub fn radius(&self) -> Real {
        match *self {
            Shape::Cylinder { radius } | Shape::Sphere { radius } => radius,
        }
    }
}

/// How a body moves: at velocity `velocity` (m/s), reached linearly from rest over `ramp` seconds
/// from the time it starts (0: at once), then kept.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Motion {
    /// The final velocity (m/s).
    pub velocity: Vec3,
    /// Ramp time (s). Default: `0`.
    pub ramp: Real,
    /// Simulated time the motion starts (s); the body rests before. Default: `0`.
    pub start: Real,
}

impl Motion {
    /// The velocity at simulated time `t` (m/s).
    pub fn velocity_at(&self, t: Real) -> Vec3 {
        let s = t - self.start;
        if s <= 0.0 {
            Vec3::ZERO
        } else if s < self.ramp {
            self.velocity * (s / self.ramp)
        } else {
            self.velocity
        }
    }
}

/// One rigid body.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    /// Its shape.
    pub shape: Shape,
    /// Its position (m): a sphere's centre, a point of a cylinder's axis.
    pub position: Vec3,
    /// Its prescribed motion.
    pub motion: Motion,
    /// Its velocity in the current step (m/s), from `motion`.
    pub velocity: Vec3,
    /// Friction μ_i of grain–body contacts (≥ 0).
    pub friction: Real,
    /// Rolling friction μ_r of grain–body contacts (≥ 0; see [`crate::sim::RollingModel`]).
    /// Default: `0`.
    pub rolling_friction: Real,
    /// Index of its material; `None` is rigid (contributes nothing to E*, as a rigid wall).
    pub material: Option<u32>,
    /// The force the grains exerted on it in the last step (N): minus the sum of its contact
    /// forces on the grains, added in list order.
    pub force: Vec3,
    /// The torque of those forces about its position (N·m).
    pub torque: Vec3,
    /// Σ of the normal-force magnitudes on it in the last step (N).
    pub normal_force_sum: Real,
    /// Σ of the tangential-force magnitudes on it in the last step (N).
    pub tangential_force_sum: Real,
}

/// Where a grain touches a body: the normal from the body to the grain, the centre's distance to
/// the body's surface along it, and the effective radius of the contact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyTouch {
    /// Unit normal from the body to the grain.
    pub normal: Vec3,
    /// Distance from the body's axis (cylinder) or centre (sphere) to the grain's centre (m).
    pub distance: Real,
    /// Overlap δ = R + r − distance (m; > 0 touching).
    pub overlap: Real,
    /// Effective radius of the Hertz contact (m).
    pub r_star: Real,
}

impl Body {
    /// A body of `shape` at `position` with friction `friction`, at rest until `motion` starts.
    pub fn new(shape: Shape, position: Vec3, motion: Motion, friction: Real) -> Body {
        Body {
            shape,
            position,
            motion,
            velocity: Vec3::ZERO,
            friction,
            rolling_friction: 0.0,
            material: None,
            force: Vec3::ZERO,
            torque: Vec3::ZERO,
            normal_force_sum: 0.0,
            tangential_force_sum: 0.0,
        }
    }

    /// Checks the body's parameters (it is body `b` of a world with `materials` materials).
    pub fn validate(&self, b: usize, materials: usize) -> Result<()> {
        check_positive(&format!("body[{b}].radius"), self.shape.radius(), "m")?;
        check(&format!("body[{b}].friction"), self.friction, self.friction >= 0.0, "μ_i ≥ 0")?;
        check(&format!("body[{b}].rolling_friction"), self.rolling_friction, self.rolling_friction >= 0.0, "μ_r ≥ 0")?;
        let p = self.position;
        check(&format!("body[{b}].position"), p.length(), p.is_finite(), "finite (m)")?;
        let m = &self.motion;
        check(&format!("body[{b}].velocity"), m.velocity.length(), m.velocity.is_finite(), "finite (m/s)")?;
        check(&format!("body[{b}].ramp"), m.ramp, m.ramp >= 0.0, "≥ 0 s")?;
        check(&format!("body[{b}].start"), m.start, true, "finite (s)")?;
        if let Some(k) = self.material {
            check(&format!("body[{b}].material"), k as f64, (k as usize) < materials, &format!("0 ≤ index < {materials}"))?;
        }
        Ok(())
    }

    /// The vector from the body to a point `x`, in the directions the body's surface depends on
    /// (a cylinder's axis runs along z, so its z component is dropped).
    #[inline]
    fn offset(&self, x: Vec3) -> Vec3 {
        let d = x - self.position;
        match self.shape {
            Shape::Cylinder { .. } => Vec3::new(d.x, d.y, 0.0),
            Shape::Sphere { .. } => d,
        }
    }

    /// The gap between the body's surface and a grain of radius `r` at `x` (m; < 0 overlapping).
    #[inline]
    pub fn gap(&self, x: Vec3, r: Real) -> Real {
        self.offset(x).length() - self.shape.radius() - r
    }

    /// The point of the body's surface nearest to `x` (on the line from the axis or centre to `x`;
    /// `x` itself when it lies on the axis or at the centre).
    #[inline]
    pub fn surface_point(&self, x: Vec3) -> Vec3 {
        let d = self.offset(x);
        let distance = d.length();
        if distance == 0.0 {
            return x;
        }
        x - (1.0 - self.shape.radius() / distance) * d
    }

    /// The effective radius of a grain of radius `r` touching the body (m; see the module doc).
    #[inline]
    pub fn effective_radius(&self, r: Real) -> Real {
        let big = self.shape.radius();
        let across = r * big / (r + big);
        match self.shape {
            Shape::Sphere { .. } => across,
            Shape::Cylinder { .. } => (across * r).sqrt(),
        }
    }

    /// The contact of a grain of radius `r` at `x` with the body, if they touch.
    #[inline]
    pub fn touch(&self, x: Vec3, r: Real) -> Option<BodyTouch> {
        let d = self.offset(x);
        let big = self.shape.radius();
        let distance = d.length();
        let overlap = big + r - distance;
        if overlap <= 0.0 || distance == 0.0 {
            return None;
        }
        Some(BodyTouch { normal: d / distance, distance, overlap, r_star: self.effective_radius(r) })
    }
}

crate::persist::persist_fields!(Motion { velocity, ramp, start });
crate::persist::persist_fields!(Body {
    shape,
    position,
    motion,
    velocity,
    friction,
    rolling_friction,
    material,
    force,
    torque,
    normal_force_sum,
    tangential_force_sum
});

impl crate::persist::Persist for Shape {
    fn put(&self, w: &mut crate::persist::Writer) {
        let (tag, radius) = match *self {
            Shape::Cylinder { radius } => (0u8, radius),
            Shape::Sphere { radius } => (1u8, radius),
        };
        w.put(&tag);
        w.put(&radius);
    }
    fn get(r: &mut crate::persist::Reader) -> crate::error::Result<Self> {
        let tag: u8 = r.get("shape")?;
        let radius: Real = r.get("shape.radius")?;
        match tag {
            0 => Ok(Shape::Cylinder { radius }),
            1 => Ok(Shape::Sphere { radius }),
            _ => Err(r.invalid("is not a shape (0 cylinder, 1 sphere)")),
        }
    }
}
