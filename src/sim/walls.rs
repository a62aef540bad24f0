//! Planar walls and the open-top box container.
//!
//! A wall is the half-space boundary {x : (x − p)·n = 0}; grains live on the side the unit normal
//! `n` points to. A grain of radius R touches it when its centre is closer than R; the overlap is
//! δ = R − (x − p)·n and the contact normal (from wall to grain) is n. The contact point lies on the
//! plane, R − δ from the centre. Walls are rigid unless given a material, move with a prescribed
//! velocity (resize, pistons) and record the force the grains exert on them.

use crate::math::{Real, Vec3};

/// Force control of a wall (a piston): each step the wall moves along its normal at
/// v = v_max · clamp((F_target − F)/F_target, −1, 1), where F is the force the grains pressed on it
/// in the last step, so it approaches at v_max and settles where the grains carry F_target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Servo {
    /// Target force (N) the grains exert on the wall, along −normal.
    pub target_force: Real,
    /// Largest speed of the wall (m/s).
    pub max_speed: Real,
}

impl Servo {
    /// The wall's velocity when the grains press `push` (N) on it: along its `normal`, at
    /// v_max · clamp((F_target − F)/F_target, −1, 1).
    pub fn velocity(&self, push: Real, normal: Vec3) -> Vec3 {
        let err = ((self.target_force - push) / self.target_force).clamp(-1.0, 1.0);
        self.max_speed * err * normal
    }
}

/// One plane wall.
#[derive(Clone, Debug, PartialEq)]
pub struct Wall {
    /// A point on the plane (m).
    pub point: Vec3,
    /// Unit normal pointing into the region the grains occupy.
    pub normal: Vec3,
    /// Velocity of the wall (m/s); the point moves by `velocity·dt` each step. Default: zero.
    pub velocity: Vec3,
    /// Wall friction μ_w of grain–wall contacts (μ_w ≥ 0). Default: `0.5`.
    pub friction: Real,
    /// Rolling friction μ_r of grain–wall contacts (μ_r ≥ 0; see [`crate::sim::RollingModel`]).
    /// Default: `0`.
    pub rolling_friction: Real,
    /// Index of the wall's material; `None` (default) is a rigid wall.
    pub material: Option<u32>,
    /// Force control (a piston); `None` (default) keeps the prescribed `velocity`.
    pub servo: Option<Servo>,
    /// A short name for reports ("floor", "x0", …).
    pub name: &'static str,
    /// Force exerted by the grains on the wall during the last step (N).
    pub force: Vec3,
    /// Σ of the normal-force magnitudes on the wall during the last step (N).
    pub normal_force_sum: Real,
    /// Σ of the tangential-force magnitudes on the wall during the last step (N).
    pub tangential_force_sum: Real,
}

impl Wall {
    /// A rigid, fixed wall through `point` with inward normal `normal` (normalised here).
    pub fn new(name: &'static str, point: Vec3, normal: Vec3, friction: Real) -> Wall {
        Wall {
            point,
            normal: normal.normalize(),
            velocity: Vec3::ZERO,
            friction,
            rolling_friction: 0.0,
            material: None,
            servo: None,
            name,
            force: Vec3::ZERO,
            normal_force_sum: 0.0,
            tangential_force_sum: 0.0,
        }
    }

    /// Checks the wall's parameters (it is wall number `w` of a world with `materials` materials).
    pub fn validate(&self, w: usize, materials: usize) -> crate::error::Result<()> {
        use crate::error::{check, check_positive};
        check(&format!("wall[{w}].friction"), self.friction, self.friction >= 0.0, "μ_w ≥ 0")?;
        check(&format!("wall[{w}].rolling_friction"), self.rolling_friction, self.rolling_friction >= 0.0, "μ_r ≥ 0")?;
        check(&format!("wall[{w}].normal"), self.normal.length(), (self.normal.length() - 1.0).abs() < 1e-9, "a unit vector")?;
        if let Some(m) = self.material {
            check(&format!("wall[{w}].material"), m as f64, (m as usize) < materials, &format!("0 ≤ index < {materials}"))?;
        }
        if let Some(s) = self.servo {
            check_positive(&format!("wall[{w}].servo.target_force"), s.target_force, "N")?;
            check_positive(&format!("wall[{w}].servo.max_speed"), s.max_speed, "m/s")?;
        }
        Ok(())
    }

    /// The force the grains press on the wall along −normal (N).
    pub fn push(&self) -> Real {
        -self.force.dot(self.normal)
    }

    /// Signed distance of `x` from the plane (m), positive on the grains' side.
    #[inline]
    pub fn distance(&self, x: Vec3) -> Real {
        (x - self.point).dot(self.normal)
    }
}

/// Which walls of a world make a box container: the floor, the four side walls, and a lid when
/// one was added. Scenes hand it to the analysis, which reads the box's size and the walls'
/// forces through it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BoxWalls {
    /// The floor (normal +y).
    pub floor: usize,
    /// The side walls at x = 0 and x = L.
    pub x: [usize; 2],
    /// The side walls at z = 0 and z = W.
    pub z: [usize; 2],
    /// The piston lid (normal −y), if any.
    pub lid: Option<usize>,
}

impl BoxWalls {
    /// The layout of [`open_box`]: floor, x0, x1, z0, z1, no lid.
    pub const OPEN_BOX: BoxWalls = BoxWalls { floor: 0, x: [1, 2], z: [3, 4], lid: None };

    /// The four side walls.
    pub fn sides(&self) -> [usize; 4] {
        [self.x[0], self.x[1], self.z[0], self.z[1]]
    }

    /// The box's inner corners now: (x0, floor, z0) and (x1, lid or +∞, z1) (m).
    pub fn bounds(&self, walls: &[Wall]) -> (Vec3, Vec3) {
        let top = self.lid.map_or(Real::INFINITY, |l| walls[l].point.y);
        (
            Vec3::new(walls[self.x[0]].point.x, walls[self.floor].point.y, walls[self.z[0]].point.z),
            Vec3::new(walls[self.x[1]].point.x, top, walls[self.z[1]].point.z),
        )
    }

    /// The box's length L along x and width W along z now (m).
    pub fn size(&self, walls: &[Wall]) -> (Real, Real) {
        (walls[self.x[1]].point.x - walls[self.x[0]].point.x, walls[self.z[1]].point.z - walls[self.z[0]].point.z)
    }
}

/// The open-top box of the silo: floor y = 0, side walls x = 0, x = `length`, z = 0, z = `width`,
/// all with friction `wall_friction` (μ_w). Order: floor, x0, x1, z0, z1 ([`BoxWalls::OPEN_BOX`]).
pub fn open_box(length: Real, width: Real, wall_friction: Real) -> Vec<Wall> {
    vec![
        Wall::new("floor", Vec3::ZERO, Vec3::Y, wall_friction),
        Wall::new("x0", Vec3::ZERO, Vec3::X, wall_friction),
        Wall::new("x1", Vec3::new(length, 0.0, 0.0), -Vec3::X, wall_friction),
        Wall::new("z0", Vec3::ZERO, Vec3::Z, wall_friction),
        Wall::new("z1", Vec3::new(0.0, 0.0, width), -Vec3::Z, wall_friction),
    ]
}

crate::persist::persist_fields!(Servo { target_force, max_speed });
crate::persist::persist_fields!(BoxWalls { floor, x, z, lid });

/// The names the scenes give walls (a state file stores a wall's name as text).
const WALL_NAMES: &[&str] = &["floor", "x0", "x1", "z0", "z1", "lid", "wall", "incline"];

impl crate::persist::Persist for Wall {
    fn put(&self, w: &mut crate::persist::Writer) {
        w.put(&self.name.to_string());
        w.put(&self.point);
        w.put(&self.normal);
        w.put(&self.velocity);
        w.put(&self.friction);
        w.put(&self.rolling_friction);
        w.put(&self.material);
        w.put(&self.servo);
        w.put(&self.force);
        w.put(&self.normal_force_sum);
        w.put(&self.tangential_force_sum);
    }
    fn get(r: &mut crate::persist::Reader) -> crate::error::Result<Self> {
        let name: String = r.get("wall.name")?;
        let name = match WALL_NAMES.iter().find(|n| **n == name) {
            Some(n) => *n,
            None => return Err(r.invalid(&format!("is `{name}`, not one of {}", WALL_NAMES.join(", ")))),
        };
        Ok(Wall {
            name,
            point: r.get("wall.point")?,
            normal: r.get("wall.normal")?,
            velocity: r.get("wall.velocity")?,
            friction: r.get("wall.friction")?,
            rolling_friction: r.get("wall.rolling_friction")?,
            material: r.get("wall.material")?,
            servo: r.get("wall.servo")?,
            force: r.get("wall.force")?,
            normal_force_sum: r.get("wall.normal_force_sum")?,
            tangential_force_sum: r.get("wall.tangential_force_sum")?,
        })
    }
}
