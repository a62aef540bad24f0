//! The impact scene: one sphere against a rigid wall, or two identical spheres against each other
//! (Chung & Ooi 2011, Granular Matter 13:643, tests 1–8). Gravity is off.
//!
//! Geometry: the wall is the plane y = 0 with normal +ŷ; the sphere starts touching it (δ = 0) at
//! y = R moving with speed v at `angle_deg` θ from the normal: v = (v sinθ, −v cosθ, 0), spinning
//! ω = `spin` ẑ. With `target = sphere` a second sphere starts at y = −R with the opposite velocity
//! and the opposite spin. The incoming tangential direction is +x̂; the contact point of the upper
//! sphere is at −R ŷ, so its tangential velocity is v_x + ω_z R.

use super::params::{HasMaterial, KeySpec, Kind, SceneParams, Slider, Value, bool_key, choice_key, material_keys, opt_real_key, real_key};
use crate::error::Result;
use crate::math::{Real, Vec3, cos, sin};
mod recorder;
mod run;

pub use crate::sim::contact::HertzImpact;
use crate::sim::{
    ContactModel, Damping, HistoryRotation, Material, PairParams, Particles, TangentialHistory, TangentialStiffness, Wall, World,
    WorldConfig,
};
pub use recorder::{Contact, ImpactRecorder, Struck};
pub use run::Impact;

/// What the sphere hits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(usize)]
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
                rolling_friction: 0.0,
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

/// The impact's keys, in the order `grainlab keys impact` lists them.
fn keys() -> Vec<KeySpec<ImpactParams>> {
    let mut keys: Vec<KeySpec<ImpactParams>> = vec![
        choice_key!("target", "what the sphere hits: a rigid wall, or an identical sphere", target, [
            "wall" => Target::Wall,
            "sphere" => Target::Sphere,
        ]),
        real_key!("radius", "m", Kind::positive(), "sphere radius R", radius),
    ];
    keys.extend(material_keys(Slider { min: 1e5, max: 1e11, log: true }));
    let rest: Vec<KeySpec<ImpactParams>> = vec![
        real_key!("speed", "m/s", Kind::positive(), "speed towards the target (of each sphere)", speed,
            slider: Slider { min: 0.1, max: 10.0, log: true }),
        real_key!("angle_deg", "deg", Kind::Real { min: 0.0, max: 90.0, min_open: false, max_open: true },
            "incidence from the normal θ", angle_deg, slider: Slider { min: 0.0, max: 80.0, log: false }),
        real_key!(
            "spin",
            "rad/s",
            Kind::Real { min: Real::NEG_INFINITY, max: Real::INFINITY, min_open: true, max_open: true },
            "initial spin about z",
            spin
        ),
        KeySpec {
            name: "damping",
            unit: "text",
            doc: "restitution (e at every speed) or constant (the course's γ_n, calibrated at damping_reference_speed)",
            kind: Kind::Choice(&["restitution", "constant"]),
            slider: None,
            get: |p| Some(Value::Choice(matches!(p.model.damping, Damping::Constant { .. }) as usize)),
            set: |p, v| {
                p.model.damping =
                    if v.choice() == 0 { Damping::Restitution } else { Damping::Constant { gamma_n: f64::NAN, gamma_t: f64::NAN } }
            },
        },
        real_key!("damping_reference_speed", "m/s", Kind::positive(), "speed at which constant damping gives e", damping_reference_speed),
        bool_key!("tangential_damping", "whether the tangential dashpot acts", model.tangential_damping),
        KeySpec {
            name: "tangential_stiffness",
            unit: "N/m",
            doc: "k_t: Mindlin's 8 G* a, or a constant",
            kind: Kind::RealOrWord { word: "mindlin", min: 0.0 },
            slider: None,
            get: |p| {
                Some(match p.model.tangential_stiffness {
                    TangentialStiffness::Mindlin => Value::Word,
                    TangentialStiffness::Constant(k) => Value::Real(k),
                })
            },
            set: |p, v| {
                p.model.tangential_stiffness = match v {
                    Value::Real(k) => TangentialStiffness::Constant(k),
                    _ => TangentialStiffness::Mindlin,
                }
            },
        },
        choice_key!("history", "the history turned onto the new tangent plane: projected, or projected and rescaled", model.history_rotation, [
            "project" => HistoryRotation::Project,
            "rescale" => HistoryRotation::ProjectRescale,
        ]),
        choice_key!("tangential_history", "what the tangential history stores: the displacement δ_t, or the spring force", model.tangential_history, [
            "displacement" => TangentialHistory::Displacement,
            "force" => TangentialHistory::Force,
        ]),
        choice_key!("rolling_model", "the rolling resistance where μ_r > 0 (the wall's μ_r is the grain's): elastic–plastic spring–dashpot, or constant directional torque", model.rolling, [
            "epsd" => crate::sim::RollingModel::Epsd,
            "cdt" => crate::sim::RollingModel::Cdt,
        ]),
        bool_key!(
            "attraction",
            "whether the normal force may turn attractive at the end of a contact (e is then exact)",
            model.allow_attraction
        ),
        opt_real_key!("dt", "s", Kind::positive(), "time step (default t_c/2000 of the Hertz contact at this speed)", dt),
        real_key!("max_dt_fraction", "", Kind::left_open(0.0, 1.0), "largest dt as a fraction of the critical step", max_dt_fraction),
    ];
    keys.extend(rest);
    keys
}

impl HasMaterial for ImpactParams {
    fn material(&self) -> &Material {
        &self.material
    }
    fn material_mut(&mut self) -> &mut Material {
        &mut self.material
    }
}

impl SceneParams for ImpactParams {
    const SCENE: &'static str = "impact";
    fn keys() -> &'static [KeySpec<ImpactParams>] {
        static KEYS: std::sync::LazyLock<Vec<KeySpec<ImpactParams>>> = std::sync::LazyLock::new(keys);
        &KEYS
    }
    fn defaults() -> ImpactParams {
        ImpactParams::default()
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
    /// Checks every parameter against its range.
    pub fn check(&self) -> Result<()> {
        self.check_keys()?;
        self.material.validate("")
    }

    /// Effective (E*, R*, m*) of the impact.
    pub fn effective(&self) -> (Real, Real, Real) {
        let m = crate::math::sphere_mass(self.material.density, self.radius);
        let (other, r_star, m_star) = match self.target {
            Target::Wall => (None, self.radius, m),
            Target::Sphere => (Some(&self.material), 0.5 * self.radius, 0.5 * m),
        };
        (PairParams::mix(&self.material, other, self.material.friction, &self.model).e_star, r_star, m_star)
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
            Target::Wall => {
                let mut wall = Wall::new("wall", Vec3::ZERO, Vec3::Y, self.material.friction);
                wall.rolling_friction = self.material.rolling_friction;
                walls.push(wall);
            }
            Target::Sphere => particles.push(Vec3::new(0.0, -self.radius, 0.0), -v, -w, self.radius, self.material.density, 0),
        }
        World::new(config, vec![self.material.clone()], particles, walls)
    }

    /// The world of this impact with each sphere backed off along its own velocity so that they
    /// reach contact, exactly at δ = 0, after closing a gap of `gap` radii (the app's replay shows
    /// the approach).
    pub fn build_apart(&self, gap: Real) -> Result<World> {
        let touching = self.build()?;
        let mut particles = touching.particles().clone();
        let n = particles.len();
        let approach = self.normal_speed() / n as Real;
        for i in 0..n {
            let v = particles.v[i];
            particles.x[i] -= v * (gap * self.radius / n as Real / approach);
        }
        World::new(touching.config().clone(), touching.materials().to_vec(), particles, touching.walls().to_vec())
    }

    /// What the upper sphere hits, for the [`ImpactRecorder`].
    pub fn struck(&self) -> Struck {
        match self.target {
            Target::Wall => Struck::Wall,
            Target::Sphere => Struck::Sphere { radius: self.radius },
        }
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
