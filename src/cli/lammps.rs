//! `grainlab export lammps`: the silo's scene as a LAMMPS input deck and data file, with the same
//! contact law, so that a packing too large for one machine runs on LAMMPS under MPI (and KOKKOS).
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
use crate::scene::silo::SiloParams;
use crate::sim::World;
use crate::sim::material::damping_beta;
use std::fmt::Write as _;
use std::path::Path;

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

/// Writes DIR/in.grainlab and DIR/grains.data for the silo `params` holding the grains of `world`
/// (a silo world: floor, x0, x1, z0, z1; no lid).
pub fn export_silo(params: &SiloParams, world: &World, run: &ExportRun, out: &Path) -> Result<()> {
    if params.top_pressure > 0.0 || world.walls().len() != 5 {
        return Err(Error::Scene("export lammps: the piston lid (top_pressure > 0) has no counterpart in the exported deck".into()));
    }
    let io = |e: std::io::Error| Error::Scene(format!("cannot write to {}: {e}", out.display()));
    std::fs::create_dir_all(out.join("dump")).map_err(io)?;
    let m = &world.materials()[0];
    let pp = world.pair_params(0, 0);
    let wp = world.wall_params(0, 0);
    let e_tsuji = tsuji_restitution(m.restitution)?;
    let (e, nu) = (m.youngs_modulus, m.poisson_ratio);
    let r = |x: Real| format!("{x:.17e}");
    let mut deck = String::new();
    let _ = write!(
        deck,
        "# grainlab {version}: the silo scene of {grains} grains for LAMMPS (pair_style granular), written by
#   grainlab export lammps silo --packing FILE ... (grains.data holds the packing)
# Checked against LAMMPS 29 Sep 2021 (Update 2), Debian package 20220106.git7586adbb6a+ds1-2+b2.
# y is vertical (gravity -y), as in grainlab. SI units. The mappings (see grainlab's src/cli/lammps.rs):
#   hertz/material E e' nu, damping tsuji: e' = {e_tsuji_s} gives alpha(e') = sqrt(5)|beta(e = {rest})|,
#     grainlab's (LIGGGHTS's) dashpot 2 sqrt(5/6)|beta| sqrt(2 E* a m*)
#   mindlin k_t = 8 G* = {kt}, x_gammat = sqrt(4 G*/E*) = {xgt}, mu_g = {mug}, mu_w = {muw}
#   walls: E/(1+nu) = {ewall} (this LAMMPS mixes a wall's modulus as E/(2(1-nu)))
# Run: lmp -in in.grainlab [-var steps N] [-var dump_every N]; in parallel: mpirun -np P lmp -in in.grainlab
# Dumps: dump/grains.STEP.txt (per grain: state, total force, and its wall contacts: flag, force on the
#   grain, the x or z of the contact point), dump/pairs.STEP.txt (per grain-grain contact: the grains, the
#   normal and the tangential force on the first). Read them back: grainlab import lammps dump/grains.*.txt --out DIR

variable steps      index {steps}
variable dump_every index {dump_every}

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
pair_coeff   * * hertz/material {e_s} {e_tsuji_s} {nu_s} tangential mindlin {kt} {xgt} {mug} damping tsuji
timestep     {dt}

fix grav all gravity {g} vector 0.0 -1.0 0.0
fix xw all wall/gran granular hertz/material {ewall} {e_tsuji_s} {nu_s} tangential mindlin {kt_w} {xgt_w} {muw} damping tsuji xplane 0.0 {length} contacts
fix zw all wall/gran granular hertz/material {ewall} {e_tsuji_s} {nu_s} tangential mindlin {kt_w} {xgt_w} {muw} damping tsuji zplane 0.0 {width} contacts
fix fl all wall/gran granular hertz/material {ewall} {e_tsuji_s} {nu_s} tangential mindlin {kt_w} {xgt_w} {muw} damping tsuji yplane 0.0 NULL contacts

fix integr all nve/sphere

compute pid all property/local patom1 patom2
compute pf  all pair/local fx fy fz p1 p2 p3
dump grains all custom ${{dump_every}} dump/grains.*.txt id radius mass x y z vx vy vz omegax omegay omegaz fx fy fz &
  f_fl[1] f_fl[2] f_fl[3] f_fl[4] f_xw[1] f_xw[2] f_xw[3] f_xw[4] f_xw[5] f_zw[1] f_zw[2] f_zw[3] f_zw[4] f_zw[7]
dump_modify grains sort id format float %.17g
dump pairs all local ${{dump_every}} dump/pairs.*.txt c_pid[1] c_pid[2] c_pf[1] c_pf[2] c_pf[3] c_pf[4] c_pf[5] c_pf[6]
dump_modify pairs format float %.17g

compute rke all erotate/sphere
thermo_style custom step atoms ke c_rke cpu
thermo       ${{dump_every}}
thermo_modify lost error norm no
run          ${{steps}}
",
        version = env!("CARGO_PKG_VERSION"),
        grains = world.particles().len(),
        rest = m.restitution,
        steps = run.steps,
        dump_every = run.dump_every,
        skin = r(params.skin),
        e_s = r(e),
        nu_s = r(nu),
        e_tsuji_s = r(e_tsuji),
        kt = r(8.0 * pp.g_star),
        xgt = r(pp.gt_factor),
        mug = r(pp.friction),
        kt_w = r(8.0 * wp.g_star),
        xgt_w = r(wp.gt_factor),
        muw = r(wp.friction),
        ewall = r(e / (1.0 + nu)),
        dt = r(world.config().dt),
        g = r(-world.config().gravity.y),
        length = r(params.length),
        width = r(params.width),
    );
    std::fs::write(out.join("in.grainlab"), deck).map_err(io)?;
    std::fs::write(out.join("grains.data"), data_file(params, world)).map_err(io)?;
    Ok(())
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

/// One snapshot of a LAMMPS text dump (`dump custom` or `dump local`): its step, its columns'
/// names and its rows.
#[derive(Clone, Debug, PartialEq)]
pub struct Dump {
    /// The step (`ITEM: TIMESTEP`).
    pub step: u64,
    /// The box (`ITEM: BOX BOUNDS`): lower and upper bound along x, y, z (m).
    pub bounds: Option<[[Real; 2]; 3]>,
    /// The column names (`ITEM: ATOMS …` or `ITEM: ENTRIES …`).
    pub columns: Vec<String>,
    /// The rows, as reals.
    pub rows: Vec<Vec<Real>>,
}

impl Dump {
    /// The index of column `name`, or an error naming the dump's columns.
    pub fn column(&self, name: &str) -> Result<usize> {
        self.columns
            .iter()
            .position(|c| c == name)
            .ok_or_else(|| Error::Scene(format!("the dump has no column `{name}` (it has: {})", self.columns.join(" "))))
    }
}

/// Reads the snapshots of a LAMMPS text dump; `name` (its path) is named in errors.
pub fn read_dump(text: &str, name: &str) -> Result<Vec<Dump>> {
    let err = |line: usize, what: &str| Error::Scene(format!("{name}, line {}: {what}", line + 1));
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    let mut k = 0;
    while k < lines.len() {
        if lines[k].trim().is_empty() {
            k += 1;
            continue;
        }
        if lines[k].trim() != "ITEM: TIMESTEP" {
            return Err(err(k, "expected `ITEM: TIMESTEP`"));
        }
        let step = lines.get(k + 1).and_then(|l| l.trim().parse().ok()).ok_or_else(|| err(k + 1, "expected the step"))?;
        let count_item = lines.get(k + 2).map(|l| l.trim()).unwrap_or("");
        if !count_item.starts_with("ITEM: NUMBER OF") {
            return Err(err(k + 2, "expected `ITEM: NUMBER OF ATOMS` or `ENTRIES`"));
        }
        let n: usize = lines.get(k + 3).and_then(|l| l.trim().parse().ok()).ok_or_else(|| err(k + 3, "expected the count"))?;
        k += 4;
        let mut bounds = None;
        if lines.get(k).is_some_and(|l| l.starts_with("ITEM: BOX BOUNDS")) {
            let mut b = [[0.0; 2]; 3];
            for (a, row) in b.iter_mut().enumerate() {
                let l = lines.get(k + 1 + a).copied().unwrap_or("");
                let v: Vec<Real> = l.split_whitespace().filter_map(|x| x.parse().ok()).collect();
                if v.len() < 2 {
                    return Err(err(k + 1 + a, "expected the box's bounds"));
                }
                *row = [v[0], v[1]];
            }
            bounds = Some(b);
            k += 4;
        }
        let header = lines.get(k).copied().unwrap_or("");
        let columns: Vec<String> = match header.strip_prefix("ITEM: ATOMS").or_else(|| header.strip_prefix("ITEM: ENTRIES")) {
            Some(c) => c.split_whitespace().map(String::from).collect(),
            None => return Err(err(k, "expected `ITEM: ATOMS …` or `ITEM: ENTRIES …`")),
        };
        k += 1;
        let mut rows = Vec::with_capacity(n);
        for j in 0..n {
            let l = lines.get(k + j).ok_or_else(|| err(k + j, &format!("the snapshot of step {step} ends after {j} of its {n} rows")))?;
            let row: Vec<Real> = l
                .split_whitespace()
                .map(|x| x.parse::<Real>())
                .collect::<std::result::Result<_, _>>()
                .map_err(|e| err(k + j, &e.to_string()))?;
            if row.len() != columns.len() {
                return Err(err(k + j, &format!("{} values for {} columns", row.len(), columns.len())));
            }
            rows.push(row);
        }
        k += n;
        out.push(Dump { step, bounds, columns, rows });
    }
    Ok(out)
}

/// One snapshot of an exported deck's run: the grains' dump and its grain–grain contacts.
pub struct Snapshot {
    /// The grains (`dump/grains.STEP.txt`).
    pub grains: Dump,
    /// Their contacts (`dump/pairs.STEP.txt`).
    pub pairs: Dump,
}

/// Reads the snapshots of the grain dumps `files` (`dump/grains.STEP.txt`, each with its
/// `pairs.STEP.txt` beside it), in the order given.
pub fn read_snapshots(files: &[std::path::PathBuf]) -> Result<Vec<Snapshot>> {
    let read = |p: &Path| std::fs::read_to_string(p).map_err(|e| Error::Scene(format!("cannot read {}: {e}", p.display())));
    let mut out = Vec::new();
    for f in files {
        for grains in read_dump(&read(f)?, &f.display().to_string())? {
            let pairs_file = f.with_file_name(format!("pairs.{}.txt", grains.step));
            let mut pairs = read_dump(&read(&pairs_file)?, &pairs_file.display().to_string())?;
            let k = pairs
                .iter()
                .position(|d| d.step == grains.step)
                .ok_or_else(|| Error::Scene(format!("{} has no snapshot of step {}", pairs_file.display(), grains.step)))?;
            out.push(Snapshot { grains, pairs: pairs.swap_remove(k) });
        }
    }
    if out.is_empty() {
        return Err(Error::Scene("import lammps: no snapshots in the dumps given".into()));
    }
    Ok(out)
}

/// The world of one snapshot, with the contact forces LAMMPS computed recorded in it: the silo
/// `params` (its box from the dump's bounds), the grains as dumped (ids 1…N in order), and the
/// grain–grain and grain–wall forces of the dumps.
pub fn snapshot_world(params: &mut SiloParams, s: &Snapshot) -> Result<World> {
    use crate::math::Vec3;
    use crate::sim::RecordedContact;
    let g = &s.grains;
    let b = g.bounds.ok_or_else(|| Error::Scene(format!("the dump of step {} has no box bounds", g.step)))?;
    (params.length, params.width) = (b[0][1] - b[0][0], b[2][1] - b[2][0]);
    if b[0][0] != 0.0 || b[2][0] != 0.0 {
        return Err(Error::Scene(format!("the dump's box starts at x = {}, z = {}: an exported silo's starts at 0", b[0][0], b[2][0])));
    }
    let c = |n: &str| g.column(n);
    let (id, r, x, y, z) = (c("id")?, c("radius")?, c("x")?, c("y")?, c("z")?);
    let n = g.rows.len();
    let mut grains = vec![(Vec3::ZERO, 0.0); n];
    for row in &g.rows {
        let i = row[id] as usize;
        if i == 0 || i > n || grains[i - 1].1 != 0.0 {
            return Err(Error::Scene(format!("the dump of step {}: atom ids must be 1…{n}, each once (found {i})", g.step)));
        }
        grains[i - 1] = (Vec3::new(row[x], row[y], row[z]), row[r]);
    }
    params.count = n as u64;
    let mut world = params.world_from_packing(&grains)?;
    let pos = |i: usize| grains[i].0;
    // Grain–grain: the force on patom1 is the normal part (fx, fy, fz) plus the tangential (p1…p3).
    let d = &s.pairs;
    let mut pairs = std::collections::BTreeMap::new();
    for row in &d.rows {
        let (i, j) = (row[0] as usize - 1, row[1] as usize - 1);
        let normal = Vec3::new(row[2], row[3], row[4]);
        let f = normal + Vec3::new(row[5], row[6], row[7]);
        let fn_ = normal.dot((pos(i) - pos(j)).normalize());
        // On the first of the pair in grainlab's order (i < j); one entry per pair (an MPI run
        // with `newton off` lists a pair across two processes twice).
        let (a, b, f) = if i < j { (i, j, f) } else { (j, i, -f) };
        pairs.entry((a as u32, b as u32)).or_insert(RecordedContact { a: a as u32, b: b as u32, force: f, normal: fn_ });
    }
    // Grain–wall: the walls of `open_box` are floor, x0, x1, z0, z1.
    let mut walls = Vec::new();
    let (fl, xw, zw) = (c("f_fl[1]")?, c("f_xw[1]")?, c("f_zw[1]")?);
    let (xc, zc) = (c("f_xw[5]")?, c("f_zw[7]")?);
    for row in &g.rows {
        let i = row[id] as u32 - 1;
        let f = |k: usize| Vec3::new(row[k + 1], row[k + 2], row[k + 3]);
        if row[fl] != 0.0 {
            walls.push(RecordedContact { a: 0, b: i, force: f(fl), normal: f(fl).y });
        }
        if row[xw] != 0.0 {
            let (w, sign) = if row[xc] < 0.5 * params.length { (1, 1.0) } else { (2, -1.0) };
            walls.push(RecordedContact { a: w, b: i, force: f(xw), normal: sign * f(xw).x });
        }
        if row[zw] != 0.0 {
            let (w, sign) = if row[zc] < 0.5 * params.width { (3, 1.0) } else { (4, -1.0) };
            walls.push(RecordedContact { a: w, b: i, force: f(zw), normal: sign * f(zw).z });
        }
    }
    walls.sort_by_key(|c| (c.a, c.b));
    let pairs: Vec<_> = pairs.into_values().collect();
    world.set_recorded_contacts(&pairs, &walls).map_err(|e| Error::Scene(format!("the dump of step {}: {e}", g.step)))?;
    Ok(world)
}

/// The silo measurement of the snapshots, as `run silo` measures its own samples.
pub fn measure_snapshots(params: &mut SiloParams, snapshots: &[Snapshot]) -> Result<super::silo::Measured> {
    use crate::analysis::{field::FieldAccumulator, profile::ProfileAccumulator};
    use crate::sim::BoxWalls;
    let (mut acc, mut field) = (ProfileAccumulator::new(params.slab), FieldAccumulator::new(params.slab));
    let mut after = Default::default();
    let mut particles = 0;
    for s in snapshots {
        let world = snapshot_world(params, s)?;
        acc.add(&world, &BoxWalls::OPEN_BOX);
        let (lo, hi) = BoxWalls::OPEN_BOX.bounds(world.walls());
        field.add(&world, lo, hi);
        after = crate::analysis::profile::wall_mobilization(&world, &BoxWalls::OPEN_BOX.sides());
        particles = world.particles().len();
    }
    let none = || Error::Scene("no snapshots".into());
    Ok(super::silo::Measured { profile: acc.profile().ok_or_else(none)?, field: field.field().ok_or_else(none)?, after, particles })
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
