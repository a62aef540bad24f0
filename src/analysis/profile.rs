//! The stress profile of a box of grains against depth: the tensor of each horizontal slab from
//! the contacts (Love–Weber, a contact shared between slabs in proportion to its branch vector in
//! each), the side walls' normal stress and friction mobilised, the packing fraction, and the free
//! surface; averaged over samples.

use super::stress::{at, for_each_contact, outer, principal, sphere_slab_volume};
use crate::math::Real;
use crate::sim::{BoxWalls, World};
use glam::DMat3;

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
#[derive(Clone, Debug, PartialEq)]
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

impl Default for Slab {
    /// An empty slab: every sum zero (glam's `DMat3::default()` is the identity, not zero).
    fn default() -> Slab {
        Slab {
            y_lo: 0.0,
            y_hi: 0.0,
            depth: 0.0,
            sigma: DMat3::ZERO,
            wall_sigma_rr: 0.0,
            wall_mobilized: 0.0,
            packing_fraction: 0.0,
            grains: 0.0,
        }
    }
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
    /// The principal stresses σ1 ≥ σ2 ≥ σ3 (Pa) and the angle of the major direction from the
    /// vertical (degrees, 0 to 90).
    pub fn principal(&self) -> ([Real; 3], Real) {
        let (values, dirs) = principal(&self.sigma);
        (values, dirs[0].y.abs().min(1.0).acos().to_degrees())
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

    /// Adds one sample of the world in the box `walls` (the floor, four side walls, the lid if
    /// any; requires recorded forces).
    pub fn add(&mut self, world: &World, walls: &BoxWalls) {
        let floor = world.walls()[walls.floor].point.y;
        let (length, width) = walls.size(world.walls());
        let sides = walls.sides();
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
                && sides.contains(&w)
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
            vol += crate::math::sphere_volume(p.radius[i]);
        }
        self.floor += floor;
        self.grain_volume += vol;
        self.area = area;
        self.lid_pressure += walls.lid.map_or(0.0, |l| world.walls()[l].push() / area);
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

crate::persist::persist_fields!(Slab { y_lo, y_hi, depth, sigma, wall_sigma_rr, wall_mobilized, packing_fraction, grains });
crate::persist::persist_fields!(ProfileAccumulator { thickness, sum, samples, floor, grain_volume, lid_pressure, area });
crate::persist::persist_fields!(WallMobilization { magnitude, vertical, normal_force, vertical_friction });
