//! The silo's and the drag's scenes as a LAMMPS input deck and data file, with the same contact
//! law (`grainlab export lammps`), so that a packing too large for one machine runs on LAMMPS under
//! MPI (and KOKKOS), and the two codes can be compared on one bed.
//!
//! The mappings, checked against LAMMPS 29 Sep 2021 (Update 2), Debian's `lammps` package
//! 20220106.git7586adbb6a+ds1-2+b2, `pair_style granular` (`tests/lammps.rs` runs it):
//! - normal: `hertz/material E e' ν`: f_el = (4/3) E* a δ, a = √(R*δ), E* mixed as grainlab does,
//!   1/E* = Σ (1−ν²)/E;
//! - damping: grainlab's γ_n = 2√(5/6)|β(e)|√(2E* a m*) (LIGGGHTS `hertz`); LAMMPS `tsuji` is
//!   η_n = α(e')√(m* (4/3)E* a) with α Tsuji's polynomial in e'. They agree when
//!   α(e') = √5 |β(e)|: e' is solved for to full precision ([`tsuji_restitution`]), not e itself
//!   (e = 0.5 passed as such would give a restitution of 0.616);
//! - tangential: `mindlin k_t x_γt μ`: k_t a with k_t = 8G*, the dashpot x_γt η_n with
//!   x_γt = √(4G*/E*), the Coulomb cap μ|f_n| with the spring reset to the capped force (grainlab's
//!   law; LAMMPS rescales the history when it turns it onto the new tangent plane, grainlab only
//!   projects it, which differs once the contact plane turns);
//! - rolling (where μ_r > 0): `rolling sds k_roll gamma_roll μ_r`, grainlab's EPSD with a constant
//!   `rolling_stiffness` and `rolling_damping` (the default, the contact's tangential k_t and γ_t,
//!   and CDT are refused: rolling sds has neither); the same v_r, spring, dashpot, cap and torque
//!   R* n × f_r, except where f_n < 0 (LAMMPS caps at μ_r|f_n|, grainlab at 0) and a capped f_r
//!   of zero history (LAMMPS drops it; only at the set-up), and LAMMPS rescales the history as it
//!   turns it, as for the tangential one;
//! - walls: `fix wall/gran granular` with the same sub-models; this LAMMPS mixes a wall's modulus
//!   as E/(2(1−ν)), so E/(1+ν) is passed to give grainlab's E* = E/(2(1−ν²)) of a wall of the
//!   grains' material; and k_t is given as a number (`mindlin NULL` gives a wall the wrong k_t);
//! - gravity, Δt, skin, y up as in grainlab (LAMMPS takes any axis), velocity Verlet
//!   (`nve/sphere`).
//!
//! What differs: LAMMPS's relative velocity at a contact uses the radii R_i, R_j as the arms of
//! ω × r, grainlab the distances to the contact plane (R − δ/2 for equal grains); a difference of
//! order δ/R in the rolling part of the slip, which first shows after the first step (the step
//! from rest has no spin).

use crate::error::{Error, Result};
use crate::math::Real;
use crate::scene::drag::DragParams;
use crate::scene::silo::SiloParams;
use crate::sim::World;
use crate::sim::body::Shape;
use crate::sim::material::damping_beta;
use std::fmt::Write as _;

/// What an export writes: the input deck (`in.grainlab`) and the data file (`grains.data`); the
/// deck's dumps go to a folder `dump/` beside them, which must exist when LAMMPS runs.
pub struct Deck {
    /// `in.grainlab`.
    pub deck: String,
    /// `grains.data`.
    pub data: String,
}

/// Tsuji's damping coefficient α(e) as LAMMPS's `damping tsuji` computes it from e (the
/// polynomial fit of Tsuji, Tanaka & Ishida 1992, in LAMMPS's pair_granular.cpp).
pub fn tsuji_alpha(e: Real) -> Real {
    let c = [1.2728, -4.2783, 11.087, -22.348, 27.467, -18.022, 4.8218];
    c.iter().rev().fold(0.0, |acc, &k| acc * e + k)
}

/// The e' to pass to LAMMPS's `damping tsuji` so that its normal dashpot is grainlab's for the
/// restitution `e`: α(e') = √5 |β(e)|, solved by bisection to the last bit (α falls with e' on
/// (0, 1]). An error if no e' in (0, 1] gives it.
pub fn tsuji_restitution(e: Real) -> Result<Real> {
    let target = 5f64.sqrt() * damping_beta(e).abs();
    let (mut lo, mut hi) = (1e-9, 1.0);
    if !(tsuji_alpha(hi) <= target && target <= tsuji_alpha(lo)) {
        return Err(Error::InvalidParameter {
            name: "restitution".into(),
            value: e.to_string(),
            valid: format!(
                "a restitution whose dashpot LAMMPS's `damping tsuji` can give (e ≳ 0.114; this e needs α = {target:.6}, beyond its α(0) = {:.4})",
                tsuji_alpha(0.0)
            ),
        });
    }
    // Until lo and hi are neighbouring doubles.
    loop {
        let mid = lo + 0.5 * (hi - lo);
        if mid <= lo || mid >= hi {
            break;
        }
        if tsuji_alpha(mid) > target { lo = mid } else { hi = mid }
    }
    // The polynomial's rounding is not monotone from one double to the next: take the best of
    // the few doubles around the bracket.
    let miss = |x: Real| (tsuji_alpha(x) - target).abs();
    let best =
        (-4i64..=5).map(|k| Real::from_bits((lo.to_bits() as i64 + k) as u64)).fold(lo, |b, x| if miss(x) < miss(b) { x } else { b });
    Ok(best)
}

/// What the deck does after reading the data: steps, and how often it dumps.
pub struct ExportRun {
    /// Steps to run (`-var steps N` overrides it).
    pub steps: u64,
    /// Steps between dumps (`-var dump_every N`).
    pub dump_every: u64,
}

/// What an exported silo's deck runs.
pub enum SiloRun {
    /// grainlab's protocol of `run silo --packing` (src/scene/silo/mod.rs), phase by phase:
    /// settling until calm, the side walls slid up by `mobilize`, relaxing
    /// until calm, then `samples` dumps `stress_sample_every` steps apart. The side walls are
    /// LAMMPS regions that move as grainlab's do and then stop (`fix wall/gran/region`), their
    /// contacts' tangential springs kept throughout: the motion mobilises the wall friction.
    Protocol,
    /// `steps` steps with the walls still, dumped every `dump_every` steps: a step-by-step
    /// comparison of the two codes, not the silo's measurement.
    Steps(ExportRun),
}

/// The deck for the silo `params` holding the grains of `world` (a silo world: floor, x0, x1,
/// z0, z1; no lid).
pub fn export_silo(params: &SiloParams, world: &World, run: &SiloRun) -> Result<Deck> {
    if params.top_pressure > 0.0 || world.walls().len() != 5 {
        return Err(Error::InvalidParameter {
            name: "top_pressure".into(),
            value: params.top_pressure.to_string(),
            valid: "0 for export lammps: the piston lid, held at its pressure by grainlab, has no counterpart in the exported deck".into(),
        });
    }
    let tail = match run {
        SiloRun::Steps(run) => Tail::Steps(run),
        SiloRun::Protocol => Tail::Protocol(protocol(params, world)?),
    };
    write_deck(params, world, &tail, None)
}

/// The deck for the drag `params` from `world`, the drag's world
/// as the intruder starts to move (its bed's box, the grains and the body, whose motion starts at
/// the world's time). LAMMPS moves the intruder as a `region … move v_dx NULL NULL` with the same
/// ramp, its contacts through `fix wall/gran/region`, and writes the force of the grains on it
/// every `force_sample_every` steps to DIR/rod-force.txt. A data file holds no contact history: the
/// tangential springs start at zero in LAMMPS (clear the world's with
/// [`World::clear_contact_history`] to compare).
pub fn export_drag(params: &DragParams, world: &World, run: &ExportRun) -> Result<Deck> {
    if params.bed.top_pressure > 0.0 || world.walls().len() != 5 || world.bodies().len() != 1 {
        return Err(Error::Scene("export lammps: a drag's world has the five walls of its open box and one intruder".into()));
    }
    let body = &world.bodies()[0];
    let m = &body.motion;
    if m.velocity.y != 0.0 || m.velocity.z != 0.0 || m.start != world.time() {
        return Err(Error::Scene("export lammps: the intruder must start moving along x at the world's time".into()));
    }
    let rod = Rod {
        shape: body.shape,
        centre: body.position,
        width: params.bed.width,
        speed: m.velocity.x,
        ramp: m.ramp,
        force_sample_every: params.force_sample_every,
    };
    write_deck(&params.bed, world, &Tail::Steps(run), Some(&rod))
}

/// The intruder of an exported drag.
struct Rod {
    /// Its shape and its centre (a point of a cylinder's axis) at the start (m).
    shape: Shape,
    centre: crate::math::Vec3,
    /// The box's width W (m), which a cylinder spans.
    width: Real,
    /// Speed along x (m/s) and the ramp to it (s).
    speed: Real,
    ramp: Real,
    /// Steps between two lines of rod-force.txt.
    force_sample_every: u64,
}

/// What follows the set-up in a deck: a fixed number of steps, or the silo's protocol.
enum Tail<'a> {
    Steps(&'a ExportRun),
    Protocol(Protocol),
}

/// The silo's protocol in the numbers the deck needs.
struct Protocol {
    /// The settling criterion: mean kinetic energy per grain (J), and the longest phase (s).
    calm: Real,
    max_settle_time: Real,
    /// Steps the side walls' mobilising motion lasts (0: none), and their displacement up per
    /// step (m).
    mobilize_steps: u64,
    per_step: Real,
    /// Samples of the measurement and the steps between them.
    samples: u64,
    every: u64,
    /// A bound on the steps of one settling phase: its timeout and one check more.
    bound: u64,
}

/// The protocol of `run silo` for `params`, as the deck runs it.
fn protocol(params: &SiloParams, world: &World) -> Result<Protocol> {
    use crate::scene::silo::Mobilize;
    if params.mobilize_by == Mobilize::Floor && params.mobilize > 0.0 {
        // The dumps do not carry the floor's height, which `import lammps` would need.
        return Err(Error::InvalidParameter {
            name: "mobilize_by".into(),
            value: "floor".into(),
            valid: "walls for export lammps (the side walls slide up; a lowered floor is not exported)".into(),
        });
    }
    let dt = world.config().dt;
    let v = params.mobilize_speed;
    // grainlab moves a wall by dt·v a step and stops it after the step at which it has moved
    // `mobilize` (src/scene/silo/mod.rs, Phase::Mobilizing): the same count of steps here.
    let mut mobilize_steps = 0u64;
    if params.mobilize > 0.0 {
        let mut y: Real = 0.0;
        while y.abs() < params.mobilize {
            y += dt * v;
            mobilize_steps += 1;
        }
    }
    Ok(Protocol {
        calm: params.settle_threshold(),
        max_settle_time: params.max_settle_time,
        mobilize_steps,
        per_step: dt * v,
        samples: params.samples.max(1),
        every: params.stress_sample_every,
        bound: (params.max_settle_time / dt).ceil() as u64 + 100,
    })
}

/// LAMMPS's `rolling sds k_roll gamma_roll mu_roll` for a pair type of rolling friction `mu_r`
/// (none when it is 0), with the world's constant k_r and γ_r; a rolling model LAMMPS cannot take
/// is refused, naming the key.
fn rolling_sds(world: &World, mu_r: Real) -> Result<String> {
    use crate::sim::{RollingDamping, RollingModel, RollingStiffness};
    if mu_r == 0.0 {
        return Ok(String::new());
    }
    let m = world.config().model;
    let refuse =
        |name: &str, value: &str, valid: &str| Error::InvalidParameter { name: name.into(), value: value.into(), valid: valid.into() };
    if m.rolling != RollingModel::Epsd {
        return Err(refuse("rolling_model", "cdt", "epsd for export lammps (pair granular has no constant directional torque)"));
    }
    let RollingStiffness::Constant(k) = m.rolling_stiffness else {
        return Err(refuse("rolling_stiffness", "tangential", "a constant (N/m) for export lammps: rolling sds takes a constant k_roll"));
    };
    let RollingDamping::Constant(g) = m.rolling_damping else {
        return Err(refuse(
            "rolling_damping",
            "tangential",
            "a constant (N·s/m) for export lammps: rolling sds takes a constant gamma_roll",
        ));
    };
    Ok(format!(" rolling sds {k:.17e} {g:.17e} {mu_r:.17e}"))
}

fn write_deck(params: &SiloParams, world: &World, tail: &Tail, rod: Option<&Rod>) -> Result<Deck> {
    let m = &world.materials()[0];
    let pp = world.pair_params(0, 0);
    let wp = world.wall_params(0, 0);
    let e_tsuji = tsuji_restitution(m.restitution)?;
    let (e, nu) = (m.youngs_modulus, m.poisson_ratio);
    let r = |x: Real| format!("{x:.17e}");
    let (pair_rolling, wall_rolling) = (rolling_sds(world, pp.rolling)?, rolling_sds(world, wp.rolling)?);
    if rod.is_some() && world.bodies().iter().any(|b| b.rolling_friction > 0.0) {
        return Err(Error::InvalidParameter {
            name: "wall_rolling_friction".into(),
            value: format!("{}", params.wall_rolling_friction),
            valid: "0 for export lammps of a drag (the rod's rolling resistance against LAMMPS's region walls is not checked)".into(),
        });
    }
    let law = format!(
        "granular hertz/material {ewall} {e_tsuji_s} {nu_s} tangential mindlin {kt_w} {xgt_w} {muw}{wall_rolling} damping tsuji",
        ewall = r(e / (1.0 + nu)),
        e_tsuji_s = r(e_tsuji),
        nu_s = r(nu),
        kt_w = r(8.0 * wp.g_star),
        xgt_w = r(wp.gt_factor),
        muw = r(wp.friction),
    );
    let (length, width) = (r(params.length), r(params.width));
    let (run_note, walls) = match tail {
        Tail::Steps(run) => (
            format!(
                "# Run: lmp -in in.grainlab [-var steps N] [-var dump_every N]; in parallel: mpirun -np P lmp -in in.grainlab
#   {steps} steps with the walls still, dumped every {dump_every} steps: a step-by-step comparison with
#   grainlab, not the silo's protocol (export without --steps for that).
",
                steps = run.steps,
                dump_every = run.dump_every
            ),
            format!(
                "variable steps      index {steps}
variable dump_every index {dump_every}

fix xw all wall/gran {law} xplane 0.0 {length} contacts
fix zw all wall/gran {law} zplane 0.0 {width} contacts
fix fl all wall/gran {law} yplane 0.0 NULL contacts
",
                steps = run.steps,
                dump_every = run.dump_every
            ),
        ),
        Tail::Protocol(pr) => (
            "# Run: lmp -in in.grainlab; in parallel: mpirun -np P lmp -in in.grainlab
#   grainlab's protocol of `run silo` (src/scene/silo/mod.rs): settling, mobilising, relaxing, measuring.
#   The phases' first steps go to protocol.txt.
"
            .to_string(),
            format!(
                "# The side walls as regions that move as grainlab's do, then stop (fix wall/gran/region); their
#   contacts keep their tangential springs, so that the motion mobilises the wall friction. v_sm is the first
#   step of the mobilising motion (none yet), v_dw the side walls' displacement up (m): {per_step:e} m
#   a step over {n} steps from v_sm (the floor stays).
variable sm equal 1.0e15
variable ks equal step-v_sm
variable dw equal \"{dw}*((v_ks>0)*(v_ks<{n})*v_ks+(v_ks>={n})*{n})\"
region xs block 0.0 {length} INF INF INF INF side in move NULL v_dw NULL units box
region zs block INF INF INF INF 0.0 {width} side in move NULL v_dw NULL units box
fix xw all wall/gran/region {law} region xs contacts
fix zw all wall/gran/region {law} region zs contacts
fix fl all wall/gran {law} yplane 0.0 NULL contacts
",
                per_step = pr.per_step,
                n = pr.mobilize_steps,
                dw = r(pr.per_step),
            ),
        ),
    };
    let dumps = |every: &str| {
        format!(
            "dump grains all custom {every} dump/grains.*.txt id radius mass x y z vx vy vz omegax omegay omegaz fx fy fz tqx tqy tqz &
  f_fl[1] f_fl[2] f_fl[3] f_fl[4] f_xw[1] f_xw[2] f_xw[3] f_xw[4] f_xw[5] f_zw[1] f_zw[2] f_zw[3] f_zw[4] f_zw[7]{rod_columns}
dump pairs all local {every} dump/pairs.*.txt c_pid[1] c_pid[2] c_pf[1] c_pf[2] c_pf[3] c_pf[4] c_pf[5] c_pf[6]
",
            rod_columns = if rod.is_some() { " &\n  f_rod[1] f_rod[2] f_rod[3] f_rod[4] f_rod[5] f_rod[6] f_rod[7]" } else { "" },
        )
    };
    let run = match tail {
        Tail::Steps(_) => format!(
            "{dumps}dump_modify grains sort id format float %.17g
dump_modify pairs format float %.17g

thermo_style custom step atoms ke c_rke cpu
thermo       ${{dump_every}}
thermo_modify lost error norm no
run          ${{steps}}
",
            dumps = dumps("${dump_every}")
        ),
        Tail::Protocol(pr) => protocol_script(pr, &dumps("1")),
    };
    let mut deck = String::new();
    let _ = write!(
        deck,
        "# grainlab {version}: the {scene} scene of {grains} grains for LAMMPS (pair_style granular), written by
#   grainlab export lammps {scene} ... (grains.data holds the grains)
# Checked against LAMMPS 29 Sep 2021 (Update 2), Debian package 20220106.git7586adbb6a+ds1-2+b2.
# y is vertical (gravity -y), as in grainlab. SI units. The mappings (see grainlab's src/lammps/deck.rs):
#   hertz/material E e' nu, damping tsuji: e' = {e_tsuji_s} gives alpha(e') = sqrt(5)|beta(e = {rest})|,
#     grainlab's (LIGGGHTS's) dashpot 2 sqrt(5/6)|beta| sqrt(2 E* a m*)
#   mindlin k_t = 8 G* = {kt}, x_gammat = sqrt(4 G*/E*) = {xgt}, mu_g = {mug}, mu_w = {muw}
#   walls: E/(1+nu) = {ewall} (this LAMMPS mixes a wall's modulus as E/(2(1-nu)))
{run_note}# Dumps: dump/grains.STEP.txt (per grain: state, total force, and its wall contacts: flag, force on the
#   grain, the x or z of the contact point), dump/pairs.STEP.txt (per grain-grain contact: the grains, the
#   normal and the tangential force on the first). Read them back: grainlab import lammps dump/grains.*.txt --out DIR
# What a data file cannot carry: the contacts' tangential springs. grains.data holds positions,
#   velocities and spins; every contact starts with no tangential displacement, as grainlab's run of
#   a packing file does.

units        si
atom_style   sphere
atom_modify  map array
boundary     f s f
newton       off
comm_modify  vel yes
processors   1 * 1

read_data    grains.data

neighbor     {skin} bin
neigh_modify delay 0

pair_style   granular
pair_coeff   * * hertz/material {e_s} {e_tsuji_s} {nu_s} tangential mindlin {kt} {xgt} {mug}{pair_rolling} damping tsuji
timestep     {dt}

fix grav all gravity {g} vector 0.0 -1.0 0.0
{walls}
{rod_fixes}fix integr all nve/sphere

compute pid all property/local patom1 patom2
compute pf  all pair/local fx fy fz p1 p2 p3
compute rke all erotate/sphere
{run}",
        version = env!("CARGO_PKG_VERSION"),
        scene = if rod.is_some() { "drag" } else { "silo" },
        grains = world.particles().len(),
        rest = m.restitution,
        skin = r(params.skin),
        e_s = r(e),
        nu_s = r(nu),
        e_tsuji_s = r(e_tsuji),
        kt = r(8.0 * pp.g_star),
        xgt = r(pp.gt_factor),
        mug = r(pp.friction),
        muw = r(wp.friction),
        ewall = r(e / (1.0 + nu)),
        dt = r(world.config().dt),
        g = r(-world.config().gravity.y),
        rod_fixes = rod.map_or(String::new(), |rod| rod_fixes(rod, world)),
    );
    Ok(Deck { deck, data: data_file(params, world) })
}

/// The deck's phases of the silo's protocol; `dumps` defines the two dumps (every step, their
/// steps then set by v_nd).
fn protocol_script(pr: &Protocol, dumps: &str) -> String {
    let r = |x: Real| format!("{x:.17e}");
    let mut s = format!(
        "
# The phases. A settling phase ends at the first multiple of 50 steps after its start at which the mean
#   kinetic energy per grain (translation and rotation) is below {calm:e} J, or once {maxt} s have
#   passed (fix halt ... error continue: the script goes on). Each run that follows starts with
#   LAMMPS's set-up, which computes the forces again (histories untouched).
compute tke all ke
variable ekin  equal (c_tke+c_rke)/atoms
variable p0    equal 0
variable t0    equal 0.0
variable stop  equal \"(step>v_p0)&&((v_ekin<{calm_s})||(time-v_t0>{maxt_s}))\"
thermo_style custom step atoms ke c_rke v_ekin cpu
thermo       1000
thermo_modify lost error norm no

print \"settling $(step)\" file protocol.txt
fix calm all halt 50 v_stop > 0.5 error continue
run {bound}
unfix calm
print \"settled $(step) calm $(v_ekin<{calm_s})\" append protocol.txt
",
        calm = pr.calm,
        maxt = pr.max_settle_time,
        calm_s = r(pr.calm),
        maxt_s = r(pr.max_settle_time),
        bound = pr.bound,
    );
    if pr.mobilize_steps > 0 {
        let _ = write!(
            s,
            "
# Mobilising: the side walls move up for {n} steps.
variable sm equal $(step)
print \"mobilizing $(step)\" append protocol.txt
run {n}
",
            n = pr.mobilize_steps,
        );
    }
    let _ = write!(
        s,
        "
# Relaxing, ended as settling is.
variable p0 equal $(step)
variable t0 equal $(time)
print \"relaxing $(step)\" append protocol.txt
fix calm all halt 50 v_stop > 0.5 error continue
run {bound}
unfix calm
print \"relaxed $(step) calm $(v_ekin<{calm_s})\" append protocol.txt

# Measuring: {samples} samples {every} steps apart, the first as relaxing ends (v_nd: the next dump's step).
print \"measuring $(step)\" append protocol.txt
variable s0 equal $(step)
variable nd equal \"v_s0+{every}*(1+floor((step-v_s0)/{every}))\"
{dumps}dump_modify grains sort id format float %.17g every v_nd first yes
dump_modify pairs format float %.17g every v_nd first yes
run {meas}
print \"done $(step)\" append protocol.txt
",
        bound = pr.bound,
        calm_s = r(pr.calm),
        samples = pr.samples,
        every = pr.every,
        meas = (pr.samples - 1) * pr.every,
    );
    s
}

/// The deck's lines for the intruder: its region moving with grainlab's motion, its contacts, and
/// the force the grains exert on it.
fn rod_fixes(rod: &Rod, world: &World) -> String {
    let bp = world.body_params(0, 0);
    let m = &world.materials()[0];
    let r = |x: Real| format!("{x:.17e}");
    let e_tsuji = tsuji_restitution(m.restitution).expect("checked for the grains' walls");
    let c = rod.centre;
    let grain = world.particles().radius.iter().copied().fold(0.0, Real::max);
    let (region, radius_note) = match rod.shape {
        // Beyond the side walls at both ends, so that no grain meets its end caps.
        Shape::Cylinder { radius } => {
            let ours = (grain * grain * radius / (grain + radius)).sqrt();
            let theirs = grain * 2.0 * radius / (grain + 2.0 * radius);
            (
                format!("cylinder z {} {} {} {} {}", r(c.x), r(c.y), r(radius), r(-rod.width), r(2.0 * rod.width)),
                format!(
                    "# The cylinder's contacts: LAMMPS's region cylinder takes the Hertz radius r 2R/(r + 2R) (the contact
#   radius of its surface is 2R, found by probing this version), grainlab sqrt(r rR/(r + R)) (src/sim/body.rs).
#   For the largest grain here, r = {grain:e} m, grainlab's is {ratio:.5} times LAMMPS's: at one overlap its
#   elastic force is {pct:.2} % higher.
",
                    ratio = ours / theirs,
                    pct = 100.0 * ((ours / theirs).sqrt() - 1.0)
                ),
            )
        }
        Shape::Sphere { radius } => (
            format!("sphere {} {} {} {}", r(c.x), r(c.y), r(c.z), r(radius)),
            "# The sphere's contacts: LAMMPS's region sphere takes the Hertz radius rR/(r + R), as grainlab does.\n".to_string(),
        ),
    };
    format!(
        "
# The intruder: grainlab's prescribed motion, speed V along x reached over a linear ramp, as a
#   displacement of the region: V t^2/(2 ramp) before the ramp ends, V (t - ramp/2) after (LAMMPS takes
#   the region's velocity from the change of the displacement over a step: grainlab's velocity at the
#   middle of the step). Its material is the grains' (E/(1+nu) as for the walls), mu_i = {mui}.
{radius_note}variable V    equal {v}
variable ramp equal {ramp}
variable t    equal elaplong*dt
variable dx   equal \"(v_t<v_ramp)*v_V*v_t^2/(2*v_ramp)+(v_t>=v_ramp)*v_V*(v_t-0.5*v_ramp)\"
region rodr {region} side out move v_dx NULL NULL units box
fix rod all wall/gran/region granular hertz/material {ewall} {e_tsuji} {nu} tangential mindlin {kt} {xgt} {mui} damping tsuji region rodr contacts
# The force of the grains on the intruder (N): minus the sum of its contacts' forces on the grains
#   (f_rod[2..4]); its torque about z (N m) about its centre, from the contact points (f_rod[5..7]).
compute rodf all reduce sum f_rod[2] f_rod[3] f_rod[4]
variable cx0  equal {cx}
variable cy0  equal {cy}
variable tq   atom \"-((f_rod[5]-v_cx0-v_dx)*f_rod[3]-(f_rod[6]-v_cy0)*f_rod[2])\"
compute rodt all reduce sum v_tq
variable fx   equal -c_rodf[1]
variable fy   equal -c_rodf[2]
variable fz   equal -c_rodf[3]
variable tz   equal c_rodt
fix rodout all ave/time {every} 1 {every} v_t v_dx v_fx v_fy v_fz v_tz file rod-force.txt format \" %.17g\"
",
        mui = r(bp.friction),
        v = r(rod.speed),
        ramp = r(rod.ramp),
        ewall = r(m.youngs_modulus / (1.0 + m.poisson_ratio)),
        e_tsuji = r(e_tsuji),
        nu = r(m.poisson_ratio),
        kt = r(8.0 * bp.g_star),
        xgt = r(bp.gt_factor),
        every = rod.force_sample_every,
        cx = r(c.x),
        cy = r(c.y),
    )
}

/// The data file: `atom_style sphere` (id type diameter density x y z), and the velocities and spins.
fn data_file(params: &SiloParams, world: &World) -> String {
    let p = world.particles();
    let top = (0..p.len()).map(|i| p.x[i].y + p.radius[i]).fold(0.0, Real::max);
    let rho = world.materials()[0].density;
    let mut s = String::new();
    let _ = writeln!(s, "grainlab {}: {} grains of the silo scene\n", env!("CARGO_PKG_VERSION"), p.len());
    let _ = writeln!(s, "{} atoms\n1 atom types\n", p.len());
    let _ = writeln!(s, "0 {:.17e} xlo xhi\n0 {:.17e} ylo yhi\n0 {:.17e} zlo zhi\n", params.length, top.max(params.radius), params.width);
    s.push_str("Atoms # sphere\n\n");
    for i in 0..p.len() {
        let x = p.x[i];
        let _ = writeln!(s, "{} 1 {:.17e} {:.17e} {:.17e} {:.17e} {:.17e}", i + 1, 2.0 * p.radius[i], rho, x.x, x.y, x.z);
    }
    s.push_str("\nVelocities\n\n");
    for i in 0..p.len() {
        let (v, w) = (p.v[i], p.omega[i]);
        let _ = writeln!(s, "{} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e}", i + 1, v.x, v.y, v.z, w.x, w.y, w.z);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tsuji_restitution_gives_grainlabs_dashpot() {
        for e in [0.15, 0.3, 0.5, 0.7, 0.9, 0.98] {
            let ep = tsuji_restitution(e).unwrap();
            let want = 5f64.sqrt() * damping_beta(e).abs();
            // e' is solved to the last bit: neither neighbouring double gives α closer to the target.
            let miss = |x: f64| (tsuji_alpha(x) - want).abs();
            for n in [f64::from_bits(ep.to_bits() - 1), f64::from_bits(ep.to_bits() + 1)] {
                assert!(miss(ep) <= miss(n), "e = {e}: e' = {ep} is not the closest double ({n} is closer)");
            }
            assert!((tsuji_alpha(ep) / want - 1.0).abs() < 1e-13, "e = {e}: α(e') = {} vs {want}", tsuji_alpha(ep));
        }
        // The anchors' hand-worked value for e = 0.5 (data/anchors/lammps/common.in).
        assert!((tsuji_restitution(0.5).unwrap() - 0.366651).abs() < 5e-7);
        // Below e ≈ 0.114 grainlab's dashpot is stronger than Tsuji's polynomial reaches.
        let e = tsuji_restitution(0.1).unwrap_err().to_string();
        assert!(e.contains("restitution") && e.contains("0.1") && e.contains("damping tsuji"), "{e}");
    }
}
