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
use crate::sim::neighbour::PairList;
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
    /// Start of the branch segment (the other grain's centre, or the contact point on the wall or
    /// the body) (m).
    pub start: Vec3,
    /// End of the branch segment (the grain's centre) (m).
    pub end: Vec3,
    /// Index of the wall for grain–wall contacts.
    pub wall: Option<usize>,
    /// Index of the body for grain–body contacts.
    pub body: Option<usize>,
    /// The grain at `end`.
    pub grain: usize,
    /// The grain at `start`, for grain–grain contacts.
    pub other: Option<usize>,
    /// Signed normal force (N).
    pub normal: Real,
}

/// The recorded contacts of `list` that touched in the last step: (a, b, force, normal), in
/// list order (none without recorded forces).
fn touching(list: &PairList) -> impl Iterator<Item = (usize, usize, Vec3, Real)> + '_ {
    let recorded = if list.force.len() == list.len() { list.len() } else { 0 };
    (0..recorded)
        .filter(|&k| !(list.force[k] == Vec3::ZERO && list.normal[k] == 0.0))
        .map(|k| (list.first[k] as usize, list.second[k] as usize, list.force[k], list.normal[k]))
}

/// Visits every touching contact of the last step, grain–grain, grain–wall and grain–body
/// (requires recorded forces).
pub fn for_each_contact(world: &World, mut f: impl FnMut(Branch)) {
    let p = world.particles();
    let none = Branch { force: Vec3::ZERO, start: Vec3::ZERO, end: Vec3::ZERO, wall: None, body: None, grain: 0, other: None, normal: 0.0 };
    for (i, j, force, normal) in touching(world.pairs()) {
        f(Branch { force, start: p.x[j], end: p.x[i], grain: i, other: Some(j), normal, ..none });
    }
    for (w, i, force, normal) in touching(world.wall_pairs()) {
        let wall = &world.walls()[w];
        let start = p.x[i] - wall.distance(p.x[i]) * wall.normal;
        f(Branch { force, start, end: p.x[i], wall: Some(w), grain: i, normal, ..none });
    }
    // A body's contact point is on its surface where the normal through the grain's centre
    // crosses it, as a wall's is on its plane.
    for (b, i, force, normal) in touching(world.body_pairs()) {
        let start = world.bodies()[b].surface_point(p.x[i]);
        f(Branch { force, start, end: p.x[i], body: Some(b), grain: i, normal, ..none });
    }
}

/// One contact of a grain, as the app lists it: the other grain, f_n, |f_t| and the friction
/// mobilised |f_t|/(μ f_n).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactReadout {
    /// The other grain.
    pub other: usize,
    /// Normal force f_n (N).
    pub normal: Real,
    /// Tangential force |f_t| (N).
    pub tangential: Real,
    /// |f_t| / (μ f_n): 1 at the Coulomb cap.
    pub mobilized: Real,
}

/// The grain–grain contacts of grain `i` in the last step (requires recorded forces).
pub fn grain_contacts(world: &World, i: usize) -> Vec<ContactReadout> {
    let mut out = Vec::new();
    let p = world.particles();
    for_each_contact(world, |b| {
        let Some(j) = b.other else { return };
        if b.grain != i && j != i {
            return;
        }
        let n = (b.end - b.start).normalize();
        let tangential = (b.force - b.force.dot(n) * n).length();
        let mu = world.pair_params(p.material[b.grain], p.material[j]).friction;
        out.push(ContactReadout {
            other: if b.grain == i { j } else { b.grain },
            normal: b.normal,
            tangential,
            mobilized: tangential / (mu * b.normal).max(Real::MIN_POSITIVE),
        });
    });
    out
}

/// Each grain's stress tensor σ = (1/V) Σ_c f ⊗ l (Pa), from the recorded contact forces, with l
/// the branch from the contact point to the centre and V = (4/3)πR³/φ the grain's share of the
/// packing (φ = 1: the mean stress inside the solid grain). This is the grain-level form of the
/// tensor the profile uses (Christoffersen et al. 1981): Σ_i V_i σ_i over all grains is
/// Σ_c f ⊗ (x_i − x_j) plus the walls' terms. Needs recorded forces (zero without them).
pub fn grain_stress(world: &World, phi: Real) -> Vec<DMat3> {
    let p = world.particles();
    let mut s = vec![DMat3::ZERO; p.len()];
    for_each_contact(world, |b| {
        let (i, l) = (b.grain, b.end - b.start);
        match b.other {
            // Split the centre-to-centre branch at the contact plane: force f on i at arm d_i n,
            // −f on j at arm −d_j n.
            Some(j) => {
                let dist = l.length();
                let (di, dj) = crate::sim::contact::contact_arms(dist, 1.0 / dist, p.radius[i], p.radius[j]);
                let n = l / dist;
                s[i] += outer(b.force, di * n);
                s[j] += outer(b.force, dj * n);
            }
            // The branch already runs from the wall contact point to the centre.
            None => s[i] += outer(b.force, l),
        }
    });
    for (i, m) in s.iter_mut().enumerate() {
        *m *= phi / crate::math::sphere_volume(p.radius[i]);
    }
    s
}

/// Each grain's vertical stress σ_yy (Pa): the yy entry of [`grain_stress`].
pub fn grain_stress_yy(world: &World, phi: Real) -> Vec<Real> {
    grain_stress(world, phi).iter().map(|m| at(m, 1, 1)).collect()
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
