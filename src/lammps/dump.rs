//! LAMMPS's text dumps read into grainlab's worlds: the snapshots of a deck that
//! `grainlab export lammps` wrote (its grains with their wall contacts, and its grain–grain
//! contacts), as worlds whose recorded contact forces are LAMMPS's, which grainlab's analysis
//! (the profile, the stress field, the principal stresses) and the app then take as their own.

use crate::error::{Error, Result};
use crate::math::Real;
use crate::scene::silo::SiloParams;
use crate::sim::World;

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
#[derive(Clone, Debug)]
pub struct Snapshot {
    /// The grains (`dump/grains.STEP.txt`).
    pub grains: Dump,
    /// Their contacts (`dump/pairs.STEP.txt`).
    pub pairs: Dump,
}

impl Snapshot {
    /// The snapshot of step `step` from a grain dump's text and its contact dump's (`name` and
    /// `pairs_name` are named in errors).
    pub fn parse(grains: &str, name: &str, pairs: &str, pairs_name: &str, step: Option<u64>) -> Result<Snapshot> {
        let mut g = read_dump(grains, name)?;
        let k = match step {
            Some(s) => g.iter().position(|d| d.step == s).ok_or_else(|| Error::Scene(format!("{name} has no snapshot of step {s}")))?,
            None => g.len().checked_sub(1).ok_or_else(|| Error::Scene(format!("{name} holds no snapshot")))?,
        };
        let grains = g.swap_remove(k);
        let mut p = read_dump(pairs, pairs_name)?;
        let k = p
            .iter()
            .position(|d| d.step == grains.step)
            .ok_or_else(|| Error::Scene(format!("{pairs_name} has no snapshot of step {}", grains.step)))?;
        Ok(Snapshot { grains, pairs: p.swap_remove(k) })
    }
}

/// The world of one snapshot, with the contact forces LAMMPS computed recorded in it: the silo
/// `params` (its box from the dump's bounds), the grains as dumped (ids 1…N in order), and the
/// grain–grain and grain–wall forces of the dumps.
pub fn snapshot_world(params: &mut SiloParams, s: &Snapshot) -> Result<World> {
    use crate::math::Vec3;
    use crate::sim::RecordedContact;
    let g = &s.grains;
    if g.column("f_rod[1]").is_ok() {
        return Err(Error::Scene(format!(
            "the dump of step {} is of an exported drag: its silo profile would miss the intruder's contacts; import the drag's rod-force.txt",
            g.step
        )));
    }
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
    // The grains' motion, where the dump has it (the exported deck's does).
    let motion: Option<Vec<usize>> = ["vx", "vy", "vz", "omegax", "omegay", "omegaz"].iter().map(|n| g.column(n).ok()).collect();
    if let Some(m) = motion {
        let (mut v, mut w) = (vec![Vec3::ZERO; n], vec![Vec3::ZERO; n]);
        for row in &g.rows {
            let i = row[id] as usize - 1;
            v[i] = Vec3::new(row[m[0]], row[m[1]], row[m[2]]);
            w[i] = Vec3::new(row[m[3]], row[m[4]], row[m[5]]);
        }
        world.set_grain_motion(&v, &w).map_err(|e| Error::Scene(format!("the dump of step {}: {e}", g.step)))?;
    }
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
