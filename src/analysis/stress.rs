//! The granular stress tensor from contact forces (Love 1927; Weber 1966; Christoffersen, Mehrabadi
//! & Nemat-Nasser 1981):
//!
//! σ_ij = (1/V) Σ_c f_i^c l_j^c  (+ optionally the kinetic term (1/V) Σ_p m v_i v_j),
//!
//! where f^c is the force on grain i of contact c and l^c its branch vector: x_i − x_j for two
//! grains, and from the contact point to the centre, (R − δ) n, for a grain on a wall. With this
//! sign compressive stress is positive. A contact whose branch vector crosses a region's boundary
//! is shared in proportion to the length of the branch segment inside each region (along y for
//! slabs; Yade's `getStressProfile` does the same). Needs per-contact force recording
//! (`World::set_record_forces(true)`).

use crate::math::{Real, Vec3};
use crate::sim::World;
use glam::DMat3;

/// f ⊗ l: the matrix with entries f_i l_j.
#[inline]
pub fn outer(f: Vec3, l: Vec3) -> DMat3 {
    DMat3::from_cols(f * l.x, f * l.y, f * l.z)
}

/// Entry (i, j) of a matrix (row i, column j).
#[inline]
pub fn at(m: &DMat3, i: usize, j: usize) -> Real {
    m.col(j)[i]
}

/// Principal stresses (descending) and their unit directions (columns), of the symmetric part
/// of `m`, by cyclic Jacobi rotations (Golub & Van Loan, §8.5).
pub fn principal(m: &DMat3) -> ([Real; 3], [Vec3; 3]) {
    let mut a = [[0.0; 3]; 3];
    for (i, row) in a.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = 0.5 * (at(m, i, j) + at(m, j, i));
        }
    }
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _sweep in 0..50 {
        let off = a[0][1].powi(2) + a[0][2].powi(2) + a[1][2].powi(2);
        let scale = a[0][0].powi(2) + a[1][1].powi(2) + a[2][2].powi(2);
        if off <= 1e-30 * scale.max(1e-300) {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q].abs() < 1e-300 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            for k in 0..3 {
                let (akp, akq) = (a[k][p], a[k][q]);
                a[k][p] = c * akp - s * akq;
                a[k][q] = s * akp + c * akq;
            }
            for k in 0..3 {
                let (apk, aqk) = (a[p][k], a[q][k]);
                a[p][k] = c * apk - s * aqk;
                a[q][k] = s * apk + c * aqk;
            }
            for row in v.iter_mut() {
                let (vp, vq) = (row[p], row[q]);
                row[p] = c * vp - s * vq;
                row[q] = s * vp + c * vq;
            }
        }
    }
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&x, &y| a[y][y].total_cmp(&a[x][x]));
    let vals = [a[idx[0]][idx[0]], a[idx[1]][idx[1]], a[idx[2]][idx[2]]];
    let dirs = [0, 1, 2].map(|k| Vec3::new(v[0][idx[k]], v[1][idx[k]], v[2][idx[k]]));
    (vals, dirs)
}

/// One contact's contribution: the force on the grain, and the segment of its branch vector
/// (from `start` to `end` = the grain's centre).
#[derive(Clone, Copy, Debug)]
pub struct Branch {
    /// Force on the grain at `end` (N).
    pub force: Vec3,
    /// Start of the branch segment (the other grain's centre, or the wall contact point) (m).
    pub start: Vec3,
    /// End of the branch segment (the grain's centre) (m).
    pub end: Vec3,
    /// Index of the wall for grain–wall contacts.
    pub wall: Option<usize>,
    /// The grain at `end`.
    pub grain: usize,
    /// The grain at `start`, for grain–grain contacts.
    pub other: Option<usize>,
    /// Signed normal force (N).
    pub normal: Real,
}

/// Visits every touching contact of the last step (requires recorded forces).
pub fn for_each_contact(world: &World, mut f: impl FnMut(Branch)) {
    let p = world.particles();
    let pairs = world.pairs();
    if pairs.force.len() == pairs.len() {
        for k in 0..pairs.len() {
            let fk = pairs.force[k];
            if fk == Vec3::ZERO && pairs.normal[k] == 0.0 {
                continue;
            }
            let (i, j) = (pairs.a[k] as usize, pairs.b[k] as usize);
            f(Branch { force: fk, start: p.x[j], end: p.x[i], wall: None, grain: i, other: Some(j), normal: pairs.normal[k] });
        }
    }
    let wp = world.wall_pairs();
    if wp.force.len() == wp.len() {
        for k in 0..wp.len() {
            let fk = wp.force[k];
            if fk == Vec3::ZERO && wp.normal[k] == 0.0 {
                continue;
            }
            let (w, i) = (wp.a[k] as usize, wp.b[k] as usize);
            let wall = &world.walls()[w];
            let dist = wall.distance(p.x[i]);
            f(Branch {
                force: fk,
                start: p.x[i] - dist * wall.normal,
                end: p.x[i],
                wall: Some(w),
                grain: i,
                other: None,
                normal: wp.normal[k],
            });
        }
    }
}

/// Each grain's vertical stress σ_yy = (1/V) Σ_c f_y l_y (Pa), from the recorded contact forces,
/// with l the branch from the contact point to the centre and V = (4/3)πR³/φ the grain's share of
/// the packing (Christoffersen et al. 1981; the grain-level form of the tensor the profile uses).
/// Needs recorded forces (zero without them).
pub fn grain_stress_yy(world: &World, phi: Real) -> Vec<Real> {
    let p = world.particles();
    let mut s = vec![0.0; p.len()];
    for_each_contact(world, |b| {
        let (i, l) = (b.grain, b.end - b.start);
        match b.other {
            // Split the centre-to-centre branch at the contact plane: force f on i at arm d_i n,
            // −f on j at arm −d_j n.
            Some(j) => {
                let dist = l.length();
                let (di, dj) = crate::sim::contact::contact_arms(dist, 1.0 / dist, p.radius[i], p.radius[j]);
                let n_y = l.y / dist;
                s[i] += b.force.y * di * n_y;
                s[j] += b.force.y * dj * n_y;
            }
            // The branch already runs from the wall contact point to the centre.
            None => s[i] += b.force.y * l.y,
        }
    });
    for (i, v) in s.iter_mut().enumerate() {
        let r = p.radius[i];
        *v *= phi / (4.0 / 3.0 * std::f64::consts::PI * r * r * r);
    }
    s
}

/// Stress tensor of the whole packing over volume `volume` (m³) (Pa), contacts only.
pub fn packing_stress(world: &World, volume: Real) -> DMat3 {
    let mut s = DMat3::ZERO;
    for_each_contact(world, |b| s += outer(b.force, b.end - b.start));
    s * (1.0 / volume)
}

/// Stress tensor of an axis-aligned box [lo, hi] (Pa): each contact weighted by the fraction of its
/// branch segment inside the box; `kinetic` adds Σ m v⊗v / V for grains whose centre is inside.
pub fn box_stress(world: &World, lo: Vec3, hi: Vec3, kinetic: bool) -> DMat3 {
    let vol = (hi - lo).x * (hi - lo).y * (hi - lo).z;
    let mut s = DMat3::ZERO;
    for_each_contact(world, |b| {
        let frac = segment_fraction_in_box(b.start, b.end, lo, hi);
        if frac > 0.0 {
            s += outer(b.force, b.end - b.start) * frac;
        }
    });
    if kinetic {
        let p = world.particles();
        for i in 0..p.len() {
            let x = p.x[i];
            if x.cmpge(lo).all() && x.cmplt(hi).all() {
                s += outer(p.v[i], p.v[i]) * p.mass(i);
            }
        }
    }
    s * (1.0 / vol)
}

/// Fraction of the segment a→b inside the box [lo, hi] (Liang–Barsky clipping).
pub fn segment_fraction_in_box(a: Vec3, b: Vec3, lo: Vec3, hi: Vec3) -> Real {
    let d = b - a;
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for k in 0..3 {
        let (ak, dk, lk, hk) = (a[k], d[k], lo[k], hi[k]);
        if dk.abs() < 1e-300 {
            if ak < lk || ak >= hk {
                return 0.0;
            }
        } else {
            let (mut ta, mut tb) = ((lk - ak) / dk, (hk - ak) / dk);
            if ta > tb {
                std::mem::swap(&mut ta, &mut tb);
            }
            t0 = t0.max(ta);
            t1 = t1.min(tb);
            if t0 >= t1 {
                return 0.0;
            }
        }
    }
    t1 - t0
}

/// Volume of a sphere of radius r centred at height yc inside the slab [y0, y1] (m³).
pub fn sphere_slab_volume(yc: Real, r: Real, y0: Real, y1: Real) -> Real {
    // ∫ π (r² − (y − yc)²) dy over [max(y0, yc − r), min(y1, yc + r)].
    let a = (y0 - yc).max(-r);
    let b = (y1 - yc).min(r);
    if b <= a {
        return 0.0;
    }
    std::f64::consts::PI * (r * r * (b - a) - (b * b * b - a * a * a) / 3.0)
}

/// Force-weighted friction mobilisation of a set of walls.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WallMobilization {
    /// Σ|f_t| / (μ_w Σ f_n): how close the wall contacts are to the Coulomb cone on average.
    pub magnitude: Real,
    /// Σ f_t,y / (μ_w Σ f_n): the part of it that holds the grains up (Janssen's assumption is 1).
    pub vertical: Real,
    /// Σ f_n over those walls (N).
    pub normal_force: Real,
    /// Σ f_t,y on the grains (N), positive upwards.
    pub vertical_friction: Real,
}

/// Mobilisation of the wall friction on the walls `walls` (from the forces of the last step;
/// works without force recording).
pub fn wall_mobilization(world: &World, walls: &[usize]) -> WallMobilization {
    let mut fnorm = 0.0;
    let mut ft = 0.0;
    let mut fty = 0.0;
    let mut mu = 0.0;
    for &w in walls {
        let wall = &world.walls()[w];
        fnorm += wall.normal_force_sum;
        ft += wall.tangential_force_sum;
        // Force on the grains = −(force on the wall); its vertical part is the friction.
        fty += -wall.force.y;
        mu += wall.friction * wall.normal_force_sum;
    }
    if mu <= 0.0 {
        return WallMobilization { normal_force: fnorm, ..Default::default() };
    }
    WallMobilization { magnitude: ft / mu, vertical: fty / mu, normal_force: fnorm, vertical_friction: fty }
}

/// One slab of a profile.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Slab {
    /// Bottom and top of the slab (m).
    pub y_lo: Real,
    /// Top of the slab (m).
    pub y_hi: Real,
    /// Depth of the slab's middle below the free surface (m).
    pub depth: Real,
    /// Mean stress tensor (Pa).
    pub sigma: DMat3,
    /// Normal force per unit area on the side walls in this slab (Pa).
    pub wall_sigma_rr: Real,
    /// Σ f_t,y / (μ_w Σ f_n) of the side-wall contacts in this slab.
    pub wall_mobilized: Real,
    /// Mean packing fraction.
    pub packing_fraction: Real,
    /// Mean number of grains with their centre in the slab.
    pub grains: Real,
}

impl Slab {
    /// σ_yy (Pa).
    pub fn sigma_yy(&self) -> Real {
        at(&self.sigma, 1, 1)
    }
    /// σ_xx (Pa).
    pub fn sigma_xx(&self) -> Real {
        at(&self.sigma, 0, 0)
    }
    /// σ_zz (Pa).
    pub fn sigma_zz(&self) -> Real {
        at(&self.sigma, 2, 2)
    }
    /// Horizontal stress σ_rr = (σ_xx + σ_zz)/2 (Pa).
    pub fn sigma_rr(&self) -> Real {
        0.5 * (self.sigma_xx() + self.sigma_zz())
    }
    /// K = σ_rr/σ_yy in the bulk of the slab.
    pub fn k_local(&self) -> Real {
        self.sigma_rr() / self.sigma_yy()
    }
}

/// A stress profile against depth.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Profile {
    /// The slabs, from the floor up.
    pub slabs: Vec<Slab>,
    /// Height of the floor (m).
    pub floor: Real,
    /// Free surface H (m): floor + grain volume/(φ_bulk L W).
    pub surface: Real,
    /// Bulk packing fraction (mean of the slabs between 2 slabs above the floor and 2 below the surface).
    pub packing_fraction: Real,
    /// Pressure of the top lid (Pa), 0 without one.
    pub top_pressure: Real,
}

/// Sums stress samples slab by slab; the slabs start at the floor.
#[derive(Clone, Debug, Default)]
pub struct ProfileAccumulator {
    thickness: Real,
    sum: Vec<Slab>,
    samples: usize,
    floor: Real,
    grain_volume: Real,
    lid_pressure: Real,
    area: Real,
}

impl ProfileAccumulator {
    /// An empty accumulator for slabs `thickness` (m) thick.
    pub fn new(thickness: Real) -> ProfileAccumulator {
        ProfileAccumulator { thickness, ..Default::default() }
    }

    /// Number of samples.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// Adds one sample of the world in an L × W box whose floor is wall 0, side walls 1–4 and an
    /// optional lid wall 5 (requires recorded forces).
    pub fn add(&mut self, world: &World, length: Real, width: Real) {
        let floor = world.walls()[0].point.y;
        let p = world.particles();
        let top = (0..p.len()).map(|i| p.x[i].y + p.radius[i]).fold(floor, Real::max);
        let h = self.thickness;
        let n = (((top - floor) / h).ceil() as usize).max(1);
        if self.sum.len() < n {
            self.sum.resize(n, Slab::default());
        }
        let area = length * width;
        let mut tensors = vec![DMat3::ZERO; n];
        let mut wall_fn = vec![0.0; n];
        let mut wall_fty = vec![0.0; n];
        let mut wall_mu_fn = vec![0.0; n];
        for_each_contact(world, |b| {
            let (ya, yb) = (b.start.y, b.end.y);
            let c = outer(b.force, b.end - b.start);
            let (lo, hi) = if ya < yb { (ya, yb) } else { (yb, ya) };
            if hi - lo < 1e-12 * h {
                let k = (((lo - floor) / h).floor().max(0.0) as usize).min(n - 1);
                tensors[k] += c;
            } else {
                let k0 = (((lo - floor) / h).floor().max(0.0) as usize).min(n - 1);
                let k1 = (((hi - floor) / h).floor().max(0.0) as usize).min(n - 1);
                for (k, t) in tensors.iter_mut().enumerate().take(k1 + 1).skip(k0) {
                    let s0 = floor + k as Real * h;
                    let overlap = (hi.min(s0 + h) - lo.max(s0)).max(0.0);
                    *t += c * (overlap / (hi - lo));
                }
            }
            if let Some(w) = b.wall
                && (1..=4).contains(&w)
            {
                let k = (((b.end.y - floor) / h).floor().max(0.0) as usize).min(n - 1);
                wall_fn[k] += b.normal;
                wall_fty[k] += b.force.y;
                wall_mu_fn[k] += world.walls()[w].friction * b.normal;
            }
        });
        let mut vol = 0.0;
        for (k, slab) in self.sum.iter_mut().enumerate().take(n) {
            let (y0, y1) = (floor + k as Real * h, floor + (k + 1) as Real * h);
            let mut phi = 0.0;
            let mut grains = 0.0;
            for i in 0..p.len() {
                let (y, r) = (p.x[i].y, p.radius[i]);
                if y + r > y0 && y - r < y1 {
                    phi += sphere_slab_volume(y, r, y0, y1);
                }
                if y >= y0 && y < y1 {
                    grains += 1.0;
                }
            }
            slab.sigma += tensors[k] * (1.0 / (area * h));
            slab.wall_sigma_rr += wall_fn[k] / (2.0 * (length + width) * h);
            slab.wall_mobilized += if wall_mu_fn[k] > 0.0 { wall_fty[k] / wall_mu_fn[k] } else { 0.0 };
            slab.packing_fraction += phi / (area * h);
            slab.grains += grains;
        }
        for i in 0..p.len() {
            vol += 4.0 / 3.0 * std::f64::consts::PI * p.radius[i] * p.radius[i] * p.radius[i];
        }
        self.floor += floor;
        self.grain_volume += vol;
        self.area = area;
        self.lid_pressure += world.walls().get(5).map_or(0.0, |l| l.push() / area);
        self.samples += 1;
    }

    /// The average profile, or `None` before the first sample.
    pub fn profile(&self) -> Option<Profile> {
        if self.samples == 0 {
            return None;
        }
        let s = 1.0 / self.samples as Real;
        let floor = self.floor * s;
        let h = self.thickness;
        let mut slabs: Vec<Slab> = self
            .sum
            .iter()
            .enumerate()
            .map(|(k, a)| Slab {
                y_lo: floor + k as Real * h,
                y_hi: floor + (k + 1) as Real * h,
                depth: 0.0,
                sigma: a.sigma * s,
                wall_sigma_rr: a.wall_sigma_rr * s,
                wall_mobilized: a.wall_mobilized * s,
                packing_fraction: a.packing_fraction * s,
                grains: a.grains * s,
            })
            .collect();
        // Bulk φ: slabs at least two slabs from the floor and from the top.
        let n = slabs.len();
        let inner: Vec<Real> =
            slabs.iter().enumerate().filter(|(k, _)| *k >= 2 && *k + 3 <= n).map(|(_, sl)| sl.packing_fraction).collect();
        let phi = if inner.is_empty() {
            slabs.iter().map(|sl| sl.packing_fraction).fold(0.0, Real::max)
        } else {
            inner.iter().sum::<Real>() / inner.len() as Real
        };
        let surface = floor + self.grain_volume * s / (phi * self.area);
        for sl in &mut slabs {
            sl.depth = surface - 0.5 * (sl.y_lo + sl.y_hi);
        }
        Some(Profile { slabs, floor, surface, packing_fraction: phi, top_pressure: self.lid_pressure * s })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{Material, WorldBuilder, WorldConfig};

    #[test]
    fn principal_stresses_of_a_rotated_diagonal_tensor() {
        let rot = glam::DMat3::from_quat(glam::DQuat::from_euler(glam::EulerRot::XYZ, 0.3, -1.1, 0.7));
        let d = glam::DMat3::from_diagonal(Vec3::new(2.0, 5.0, -1.0));
        let m = rot * d * rot.transpose();
        let (vals, dirs) = principal(&m);
        for (v, e) in vals.iter().zip([5.0, 2.0, -1.0]) {
            assert!((v - e).abs() < 1e-12, "{vals:?}");
        }
        for (dir, col) in dirs.iter().zip([1, 0, 2]) {
            let c = rot.col(col);
            assert!((dir.dot(c).abs() - 1.0).abs() < 1e-12, "direction {dir} vs {c}");
        }
    }

    #[test]
    fn segment_fraction_and_sphere_slab_volume() {
        let f = segment_fraction_in_box(Vec3::new(0.0, -1.0, 0.0), Vec3::new(0.0, 1.0, 0.0), Vec3::splat(-1.0), Vec3::new(1.0, 0.5, 1.0));
        assert!((f - 0.75).abs() < 1e-15);
        let r = 1e-3;
        let full = sphere_slab_volume(0.0, r, -1.0, 1.0);
        assert!((full / (4.0 / 3.0 * std::f64::consts::PI * r.powi(3)) - 1.0).abs() < 1e-12);
        let half = sphere_slab_volume(0.0, r, 0.0, 1.0);
        assert!((half / full - 0.5).abs() < 1e-12);
    }

    /// An isotropically compressed FCC packing: equal diagonal stresses within 1 % and off-diagonal
    /// terms below 1e-3 of them, and the value 2 N F l / V of the lattice sum (12 contacts of force
    /// F and branch length l per grain, ⟨n⊗n⟩ = I/3, N/V = 4/a³).
    #[test]
    fn isotropic_fcc_compression_gives_isotropic_stress() {
        let r = 1e-3;
        let delta = 1e-5;
        let l = 2.0 * r - delta;
        let a = l * 2f64.sqrt();
        let config = WorldConfig {
            gravity: Vec3::ZERO,
            record_forces: true,
            checkpoint_interval: 0,
            dt: 1e-6,
            guard: crate::sim::Guard { max_initial_overlap: 0.02, ..Default::default() },
            ..Default::default()
        };
        let mut b = WorldBuilder::new(config);
        let m = b.material(Material::default());
        let n = 8;
        let basis = [Vec3::ZERO, Vec3::new(0.5, 0.5, 0.0), Vec3::new(0.5, 0.0, 0.5), Vec3::new(0.0, 0.5, 0.5)];
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    for o in basis {
                        b.grain((Vec3::new(i as f64, j as f64, k as f64) + o) * a, r, m);
                    }
                }
            }
        }
        let w = b.build().unwrap();
        // Interior region, two cells in from every face.
        let (lo, hi) = (Vec3::splat(2.0 * a), Vec3::splat((n as f64 - 2.0) * a));
        let s = box_stress(&w, lo, hi, false);
        let p = w.pair_params(0, 0);
        let f = p.kn_factor * (0.5 * r * delta).sqrt() * delta;
        let expect = 2.0 * 4.0 / a.powi(3) * f * l;
        let diag = [at(&s, 0, 0), at(&s, 1, 1), at(&s, 2, 2)];
        for d in diag {
            assert!((d / expect - 1.0).abs() < 0.01, "diagonal {diag:?} vs {expect}");
        }
        for (i, j) in [(0, 1), (0, 2), (1, 2), (1, 0), (2, 0), (2, 1)] {
            assert!(at(&s, i, j).abs() < 1e-3 * expect, "off-diagonal ({i},{j}) = {}", at(&s, i, j));
        }
    }
}
