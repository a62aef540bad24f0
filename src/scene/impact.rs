//! The impact scene: one sphere against a rigid wall, or two identical spheres against each other
//! (Chung & Ooi 2011, Granular Matter 13:643, tests 1–8). Gravity is off.
//!
//! Geometry: the wall is the plane y = 0 with normal +ŷ; the sphere starts touching it (δ = 0) at
//! y = R moving with speed v at `angle_deg` θ from the normal: v = (v sinθ, −v cosθ, 0), spinning
//! ω = `spin` ẑ. With `target = sphere` a second sphere starts at y = −R with the opposite velocity
//! and the opposite spin. The incoming tangential direction is +x̂; the contact point of the upper
//! sphere is at −R ŷ, so its tangential velocity is v_x + ω_z R.

use super::params::{KeySpec, SceneParams, parse_bool, parse_choice, parse_real};
use crate::error::{Error, Result};
use crate::math::{Real, Vec3, atan2, cos, sin};
pub use crate::sim::contact::HertzImpact;
use crate::sim::{
    ContactModel, Damping, HistoryRotation, Material, Particles, TangentialHistory, TangentialStiffness, Wall, World, WorldConfig,
};

/// What the sphere hits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// A rigid plane.
    Wall,
    /// An identical sphere with the opposite velocity and spin.
    Sphere,
}

/// Parameters of the impact scene. Defaults: Chung & Ooi test 4's alumina sphere on a rigid wall
/// at 3.9 m/s, normal incidence.
#[derive(Clone, Debug, PartialEq)]
pub struct ImpactParams {
    /// `wall` or `sphere`. Default: wall.
    pub target: Target,
    /// Sphere radius R (m). Default: `2.5e-3`.
    pub radius: Real,
    /// Grain material (E Pa, ν, ρ kg/m³, e, μ). Default: alumina, E = 3.8e11 Pa, ν = 0.23,
    /// ρ = 4000 kg/m³, e = 0.98, μ = 0.092.
    pub material: Material,
    /// Speed towards the target (m/s); for two spheres, each sphere's. Default: `3.9`.
    pub speed: Real,
    /// Incidence angle from the normal (degrees, 0 ≤ θ < 90). Default: `0`.
    pub angle_deg: Real,
    /// Initial spin ω_z (rad/s); two spheres spin equally and oppositely. Default: `0`.
    pub spin: Real,
    /// Contact sub-models. `damping = restitution | constant`; with `constant`, γ_n is calibrated
    /// so that a head-on impact at `damping_reference_speed` has restitution e, and γ_t = γ_n.
    pub model: ContactModel,
    /// Speed (m/s) at which constant damping reproduces e. Default: `1.0`.
    pub damping_reference_speed: Real,
    /// Time step (s); `None` (default) takes t_c/2000 of the Hertz contact at `speed`.
    pub dt: Option<Real>,
    /// Largest dt allowed, as a fraction of the critical step (0 < f ≤ 1). Default: `0.3`
    /// ([`crate::sim::Guard::DEFAULT_DT_FRACTION`]).
    pub max_dt_fraction: Real,
}

impl Default for ImpactParams {
    fn default() -> Self {
        ImpactParams {
            target: Target::Wall,
            radius: 2.5e-3,
            material: Material {
                youngs_modulus: 3.8e11,
                poisson_ratio: 0.23,
                density: 4000.0,
                restitution: 0.98,
                friction: 0.092,
                shear_strength: None,
            },
            speed: 3.9,
            angle_deg: 0.0,
            spin: 0.0,
            model: ContactModel::default(),
            damping_reference_speed: 1.0,
            dt: None,
            max_dt_fraction: crate::sim::Guard::DEFAULT_DT_FRACTION,
        }
    }
}

const KEYS: &[KeySpec] = &[
    KeySpec { name: "target", unit: "text", doc: "wall or sphere (default wall)" },
    KeySpec { name: "radius", unit: "m", doc: "sphere radius (default 2.5e-3)" },
    KeySpec { name: "density", unit: "kg/m³", doc: "density (default 4000)" },
    KeySpec { name: "youngs_modulus", unit: "Pa", doc: "Young's modulus (default 3.8e11)" },
    KeySpec { name: "poisson_ratio", unit: "", doc: "Poisson's ratio (default 0.23)" },
    KeySpec { name: "restitution", unit: "", doc: "coefficient of restitution e (default 0.98)" },
    KeySpec { name: "friction", unit: "", doc: "friction μ (default 0.092)" },
    KeySpec { name: "shear_strength", unit: "Pa", doc: "Coulomb–Orowan τ_y (default off)" },
    KeySpec { name: "speed", unit: "m/s", doc: "speed towards the target (default 3.9)" },
    KeySpec { name: "angle_deg", unit: "deg", doc: "incidence from the normal (default 0)" },
    KeySpec { name: "spin", unit: "rad/s", doc: "initial spin about z (default 0)" },
    KeySpec { name: "damping", unit: "text", doc: "restitution or constant (default restitution)" },
    KeySpec { name: "damping_reference_speed", unit: "m/s", doc: "speed where constant damping gives e (default 1)" },
    KeySpec { name: "tangential_damping", unit: "bool", doc: "tangential dashpot on (default true)" },
    KeySpec { name: "tangential_stiffness", unit: "N/m", doc: "constant k_t, or mindlin (default mindlin)" },
    KeySpec { name: "history", unit: "text", doc: "project or rescale (default project)" },
    KeySpec { name: "tangential_history", unit: "text", doc: "displacement or force (default displacement)" },
    KeySpec { name: "attraction", unit: "bool", doc: "normal force may turn attractive (default true)" },
    KeySpec { name: "dt", unit: "s", doc: "time step (default t_c/2000)" },
    KeySpec { name: "max_dt_fraction", unit: "", doc: "largest dt as a fraction of the critical step (default 0.3)" },
];

impl SceneParams for ImpactParams {
    fn keys() -> &'static [KeySpec] {
        KEYS
    }

    fn set(&mut self, key: &str, value: &str) -> Result<()> {
        if let Some(r) = super::params::set_material_key(&mut self.material, key, value) {
            return r;
        }
        match key {
            "target" => {
                self.target = match parse_choice(key, value, &["wall", "sphere"])? {
                    "wall" => Target::Wall,
                    _ => Target::Sphere,
                }
            }
            "radius" => self.radius = parse_real(key, value)?,
            "speed" => self.speed = parse_real(key, value)?,
            "angle_deg" => self.angle_deg = parse_real(key, value)?,
            "spin" => self.spin = parse_real(key, value)?,
            "damping" => {
                self.model.damping = match parse_choice(key, value, &["restitution", "constant"])? {
                    "restitution" => Damping::Restitution,
                    _ => Damping::Constant { gamma_n: f64::NAN, gamma_t: f64::NAN },
                }
            }
            "damping_reference_speed" => self.damping_reference_speed = parse_real(key, value)?,
            "tangential_damping" => self.model.tangential_damping = parse_bool(key, value)?,
            "tangential_stiffness" => {
                self.model.tangential_stiffness = if value.trim() == "mindlin" {
                    TangentialStiffness::Mindlin
                } else {
                    TangentialStiffness::Constant(parse_real(key, value)?)
                }
            }
            "history" => {
                self.model.history_rotation = match parse_choice(key, value, &["project", "rescale"])? {
                    "project" => HistoryRotation::Project,
                    _ => HistoryRotation::ProjectRescale,
                }
            }
            "attraction" => self.model.allow_attraction = parse_bool(key, value)?,
            "tangential_history" => {
                self.model.tangential_history = match parse_choice(key, value, &["displacement", "force"])? {
                    "displacement" => TangentialHistory::Displacement,
                    _ => TangentialHistory::Force,
                }
            }
            "dt" => self.dt = Some(parse_real(key, value)?),
            "max_dt_fraction" => self.max_dt_fraction = parse_real(key, value)?,
            _ => return Err(Self::unknown(key)),
        }
        Ok(())
    }
}

/// What an impact measured.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ImpactResult {
    /// Contact duration (s), with the end interpolated between steps.
    pub contact_duration: Real,
    /// Peak overlap (m).
    pub max_overlap: Real,
    /// Peak normal force (N).
    pub max_normal_force: Real,
    /// Normal restitution −u_n'/u_n of the centres.
    pub restitution: Real,
    /// Tangential restitution v_t'/v_t of the centre (NaN at normal incidence).
    pub tangential_restitution: Real,
    /// Spin after rebound ω_z' (rad/s).
    pub rebound_spin: Real,
    /// Angle from the normal of the contact point's velocity after rebound (degrees), positive in
    /// the direction of the incoming tangential velocity.
    pub rebound_angle_deg: Real,
    /// Tangential velocity of the contact point before the impact (m/s).
    pub contact_tangential_in: Real,
    /// Tangential velocity of the contact point after the impact (m/s).
    pub contact_tangential_out: Real,
    /// Normal relative speed before impact (m/s, > 0).
    pub normal_speed_in: Real,
    /// Spin of the sphere before the impact (rad/s).
    pub spin_in: Real,
    /// Largest |tangential force| seen (N).
    pub max_tangential_force: Real,
    /// Steps taken, and the time step (s).
    pub steps: u64,
    /// Time step used (s).
    pub dt: Real,
    /// Analytic Hertz values for this impact (elastic): peak overlap (m), force (N), duration (s).
    pub hertz: HertzImpact,
    /// (overlap m, normal force N) at every step of the contact.
    pub trace: Vec<(Real, Real)>,
}

impl ImpactParams {
    fn check(&self) -> Result<()> {
        crate::error::check_positive("radius", self.radius, "m")?;
        crate::error::check_positive("speed", self.speed, "m/s")?;
        crate::error::check("angle_deg", self.angle_deg, (0.0..90.0).contains(&self.angle_deg), "0 ≤ θ < 90 degrees")?;
        crate::error::check("spin", self.spin, true, "finite (rad/s)")?;
        crate::error::check_positive("damping_reference_speed", self.damping_reference_speed, "m/s")?;
        self.material.validate("")?;
        if let TangentialStiffness::Constant(k) = self.model.tangential_stiffness {
            crate::error::check_positive("tangential_stiffness", k, "N/m")?;
        }
        if let Some(dt) = self.dt {
            crate::error::check_positive("dt", dt, "s")?;
        }
        let f = self.max_dt_fraction;
        crate::error::check("max_dt_fraction", f, f > 0.0 && f <= 1.0, "0 < fraction ≤ 1")?;
        Ok(())
    }

    /// Effective (E*, R*, m*) of the impact.
    pub fn effective(&self) -> (Real, Real, Real) {
        let m = self.material.density * 4.0 / 3.0 * std::f64::consts::PI * self.radius * self.radius * self.radius;
        let c = (1.0 - self.material.poisson_ratio * self.material.poisson_ratio) / self.material.youngs_modulus;
        match self.target {
            Target::Wall => (1.0 / c, self.radius, m),
            Target::Sphere => (0.5 / c, 0.5 * self.radius, 0.5 * m),
        }
    }

    /// Relative normal speed (m/s).
    pub fn normal_speed(&self) -> Real {
        let vn = self.speed * cos(self.angle_deg.to_radians());
        match self.target {
            Target::Wall => vn,
            Target::Sphere => 2.0 * vn,
        }
    }

    /// The elastic Hertz values of this impact.
    pub fn hertz(&self) -> HertzImpact {
        let (e, r, m) = self.effective();
        HertzImpact::new(e, r, m, self.normal_speed())
    }

    /// Builds the world of this impact.
    pub fn build(&self) -> Result<World> {
        self.check()?;
        let mut model = self.model;
        if let Damping::Constant { .. } = model.damping {
            let (e_star, r_star, m_star) = self.effective();
            let g = calibrate_constant_damping(
                self.material.restitution,
                e_star,
                r_star,
                m_star,
                self.damping_reference_speed,
                model.allow_attraction,
            );
            model.damping = Damping::Constant { gamma_n: g, gamma_t: g };
        }
        let hertz = self.hertz();
        let dt = self.dt.unwrap_or(hertz.duration / 2000.0);
        let config = WorldConfig {
            dt,
            gravity: Vec3::ZERO,
            skin: Some(0.05 * self.radius),
            model,
            expected_max_speed: self.normal_speed(),
            checkpoint_interval: 0,
            guard: crate::sim::Guard { max_dt_fraction: self.max_dt_fraction, ..Default::default() },
            ..Default::default()
        };
        let th = self.angle_deg.to_radians();
        let v = Vec3::new(self.speed * sin(th), -self.speed * cos(th), 0.0);
        let w = Vec3::new(0.0, 0.0, self.spin);
        let mut particles = Particles::default();
        particles.push(Vec3::new(0.0, self.radius, 0.0), v, w, self.radius, self.material.density, 0);
        let mut walls = Vec::new();
        match self.target {
            Target::Wall => walls.push(Wall::new("wall", Vec3::ZERO, Vec3::Y, self.material.friction)),
            Target::Sphere => particles.push(Vec3::new(0.0, -self.radius, 0.0), -v, -w, self.radius, self.material.density, 0),
        }
        World::new(config, vec![self.material.clone()], particles, walls)
    }

    /// Runs the impact to separation and measures it.
    pub fn run(&self) -> Result<ImpactResult> {
        let mut world = self.build()?;
        let hertz = self.hertz();
        let dt = world.config().dt;
        let r = self.radius;
        let state = |w: &World| -> (Vec3, Vec3) {
            // Relative centre velocity and relative contact-point velocity of the upper sphere.
            let p = w.particles();
            let cp = |i: usize, arm: Vec3| p.v[i] + p.omega[i].cross(arm);
            match self.target {
                Target::Wall => (p.v[0], cp(0, -r * Vec3::Y)),
                Target::Sphere => (p.v[0] - p.v[1], cp(0, -r * Vec3::Y) - cp(1, r * Vec3::Y)),
            }
        };
        let overlap = |w: &World| -> Real {
            let p = w.particles();
            match self.target {
                Target::Wall => r - p.x[0].y,
                Target::Sphere => 2.0 * r - (p.x[0] - p.x[1]).length(),
            }
        };
        let (v_in, cp_in) = state(&world);
        let mut res = ImpactResult { dt, hertz, normal_speed_in: -v_in.y, spin_in: self.spin, ..Default::default() };
        res.contact_tangential_in = cp_in.x;
        let max_steps = (40.0 * hertz.duration / dt) as u64 + 1000;
        let mut prev = 0.0;
        let mut ended = false;
        for _ in 0..max_steps {
            world.step()?;
            let d = overlap(&world);
            let p = world.particles();
            if d > 0.0 {
                let f = p.force[0];
                res.max_overlap = res.max_overlap.max(d);
                res.max_normal_force = res.max_normal_force.max(f.y);
                res.max_tangential_force = res.max_tangential_force.max(Vec3::new(f.x, 0.0, f.z).length());
                res.trace.push((d, f.y));
            } else {
                // The contact ended during this step: interpolate δ = 0 between the two states.
                res.contact_duration = world.time() - dt + dt * prev / (prev - d);
                ended = true;
                break;
            }
            prev = d;
        }
        if !ended {
            return Err(Error::Scene(format!("impact did not end within {max_steps} steps")));
        }
        res.steps = world.steps();
        let (v_out, cp_out) = state(&world);
        res.restitution = v_out.y / -v_in.y;
        res.tangential_restitution = if v_in.x != 0.0 { v_out.x / v_in.x } else { f64::NAN };
        res.rebound_spin = world.particles().omega[0].z;
        res.contact_tangential_out = cp_out.x;
        res.rebound_angle_deg = atan2(cp_out.x, v_out.y).to_degrees();
        Ok(res)
    }
}

/// The constant dashpot γ_n (N·s/m) that gives restitution `e` in a head-on Hertz impact at
/// speed `v_ref` (found by bisection on a one-degree-of-freedom integration of
/// m* δ̈ = −(4/3)E*√R* δ^{3/2} − γ δ̇; e(γ) is monotone).
pub fn calibrate_constant_damping(e: Real, e_star: Real, r_star: Real, m_star: Real, v_ref: Real, attraction: bool) -> Real {
    if e >= 1.0 {
        return 0.0;
    }
    let hz = HertzImpact::new(e_star, r_star, m_star, v_ref);
    let kn = 4.0 / 3.0 * e_star * r_star.sqrt();
    let restitution = |gamma: Real| -> Real {
        let dt = hz.duration / 4000.0;
        let (mut d, mut u) = (0.0f64, v_ref); // u = dδ/dt
        let force = |d: Real, u: Real| {
            let f = kn * d * d.sqrt() + gamma * u;
            if attraction { f } else { f.max(0.0) }
        };
        let mut f = force(d, u);
        for _ in 0..400_000 {
            let uh = u - 0.5 * dt * f / m_star;
            d += dt * uh;
            if d <= 0.0 {
                return (-uh / v_ref).max(0.0);
            }
            f = force(d, uh);
            u = uh - 0.5 * dt * f / m_star;
        }
        0.0
    };
    let (mut lo, mut hi) = (0.0, 2.0 * (2.0 * e_star * (r_star * hz.max_overlap).sqrt() * m_star).sqrt());
    while restitution(hi) > e {
        hi *= 2.0;
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if restitution(mid) > e { lo = mid } else { hi = mid }
    }
    0.5 * (lo + hi)
}
