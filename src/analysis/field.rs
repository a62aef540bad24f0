//! The stress field in the vertical x–y plane: the Love–Weber tensor (see [`super::stress`])
//! coarse-grained on a grid of cells, each a column through the box's whole width along z, a
//! contact shared between cells in proportion to the length of its branch segment inside each
//! (as the slabs of [`super::profile`] share it along y). With cells as tall as the slabs and the
//! grid's rows on the slabs, a row of cells sums to its slab.
//!
//! Each cell gives the in-plane principal stresses (the eigenvalues of the x–y block of σ) and the
//! angle of the major direction from the vertical. Near the side walls the wall friction turns the
//! major direction away from the vertical, the arching that makes Janssen's K.

use super::stress::{for_each_contact, outer, segment_fraction_in_box};
use crate::math::{Real, Vec3};
use crate::sim::World;
use glam::DMat3;

/// The grid: `nx` × `ny` cells of `cell_x` × `cell_y` from (`x0`, `y0`), each spanning
/// `z0`..`z1` (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FieldGrid {
    /// Left edge of the grid (m).
    pub x0: Real,
    /// Bottom edge of the grid (m).
    pub y0: Real,
    /// Cell size along x (m).
    pub cell_x: Real,
    /// Cell size along y (m).
    pub cell_y: Real,
    /// Cells along x.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
    /// Front of every cell along z (m).
    pub z0: Real,
    /// Back of every cell along z (m).
    pub z1: Real,
}

impl FieldGrid {
    /// A grid over the box [lo, hi] with cells `cell` tall and about `cell` wide: the x range is
    /// split into a whole number of equal cells (at least one), rows of `cell` start at lo.y.
    pub fn over(lo: Vec3, hi: Vec3, cell: Real) -> FieldGrid {
        let nx = ((hi.x - lo.x) / cell).round().max(1.0) as usize;
        let ny = ((hi.y - lo.y) / cell).ceil().max(1.0) as usize;
        FieldGrid { x0: lo.x, y0: lo.y, cell_x: (hi.x - lo.x) / nx as Real, cell_y: cell, nx, ny, z0: lo.z, z1: hi.z }
    }

    /// Corners of cell (ix, iy).
    pub fn bounds(&self, ix: usize, iy: usize) -> (Vec3, Vec3) {
        let lo = Vec3::new(self.x0 + ix as Real * self.cell_x, self.y0 + iy as Real * self.cell_y, self.z0);
        (lo, Vec3::new(lo.x + self.cell_x, lo.y + self.cell_y, self.z1))
    }

    /// Volume of one cell (m³).
    pub fn cell_volume(&self) -> Real {
        self.cell_x * self.cell_y * (self.z1 - self.z0)
    }

    /// The cell range (inclusive) along one axis that [a, b] touches, or `None` if outside.
    fn span(lo: Real, size: Real, n: usize, a: Real, b: Real) -> Option<(usize, usize)> {
        let (a, b) = if a < b { (a, b) } else { (b, a) };
        let i0 = ((a - lo) / size).floor();
        let i1 = ((b - lo) / size).floor();
        if i1 < 0.0 || i0 >= n as Real {
            return None;
        }
        Some((i0.max(0.0) as usize, (i1 as usize).min(n - 1)))
    }
}

/// One cell of a field: its centre, tensor and in-plane principal stresses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FieldCell {
    /// Centre (m).
    pub x: Real,
    /// Centre (m).
    pub y: Real,
    /// Mean stress tensor (Pa; compression positive).
    pub sigma: DMat3,
    /// Major in-plane principal stress (Pa).
    pub major: Real,
    /// Minor in-plane principal stress (Pa).
    pub minor: Real,
    /// Angle of the major direction from the vertical, in (−90°, 90°], positive when it leans
    /// towards +x going up (degrees).
    pub angle_deg: Real,
}

/// The principal stresses of the x–y block of `s` (symmetric part) and the major direction's
/// angle from the vertical (degrees, (−90, 90], positive leaning towards +x).
pub fn in_plane_principal(s: &DMat3) -> (Real, Real, Real) {
    let (sxx, syy) = (s.col(0).x, s.col(1).y);
    let sxy = 0.5 * (s.col(1).x + s.col(0).y);
    let mean = 0.5 * (sxx + syy);
    let radius = (0.25 * (sxx - syy).powi(2) + sxy * sxy).sqrt();
    // Major axis at φ from +x: tan 2φ = 2 σ_xy / (σ_xx − σ_yy).
    let phi = 0.5 * sxy.atan2(0.5 * (sxx - syy));
    let (dx, dy) = (phi.cos(), phi.sin());
    let (dx, dy) = if dy < 0.0 || (dy == 0.0 && dx < 0.0) { (-dx, -dy) } else { (dx, dy) };
    let mut angle = dx.atan2(dy).to_degrees();
    if angle <= -90.0 {
        angle += 180.0;
    }
    (mean + radius, mean - radius, angle)
}

/// A stress field averaged over samples.
#[derive(Clone, Debug, PartialEq)]
pub struct StressField {
    /// The grid.
    pub grid: FieldGrid,
    /// Mean tensor of each cell, row by row from the bottom (index iy·nx + ix) (Pa).
    pub sigma: Vec<DMat3>,
}

impl StressField {
    /// Cell (ix, iy).
    pub fn cell(&self, ix: usize, iy: usize) -> FieldCell {
        let g = &self.grid;
        let s = self.sigma[iy * g.nx + ix];
        let (major, minor, angle_deg) = in_plane_principal(&s);
        FieldCell { x: g.x0 + (ix as Real + 0.5) * g.cell_x, y: g.y0 + (iy as Real + 0.5) * g.cell_y, sigma: s, major, minor, angle_deg }
    }

    /// Every cell, row by row from the bottom.
    pub fn cells(&self) -> impl Iterator<Item = FieldCell> + '_ {
        (0..self.grid.ny).flat_map(move |iy| (0..self.grid.nx).map(move |ix| self.cell(ix, iy)))
    }
}

/// Sums stress-field samples on a grid fixed by the first sample.
#[derive(Clone, Debug)]
pub struct FieldAccumulator {
    cell: Real,
    grid: Option<FieldGrid>,
    sum: Vec<DMat3>,
    samples: usize,
}

impl FieldAccumulator {
    /// An empty accumulator for cells about `cell` (m) on a side.
    pub fn new(cell: Real) -> FieldAccumulator {
        FieldAccumulator { cell, grid: None, sum: Vec::new(), samples: 0 }
    }

    /// Number of samples.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// Adds one sample of the world's contacts (requires recorded forces) in the box [lo, hi]:
    /// the first sample lays the grid from lo up to the highest grain top; later samples keep it,
    /// and a branch above it is left out.
    pub fn add(&mut self, world: &World, lo: Vec3, hi: Vec3) {
        if self.grid.is_none() {
            let p = world.particles();
            let top = (0..p.len()).map(|i| p.x[i].y + p.radius[i]).fold(lo.y + self.cell, Real::max);
            self.set_grid(FieldGrid::over(lo, Vec3::new(hi.x, top.min(hi.y), hi.z), self.cell));
        }
        let mut sample = std::mem::take(&mut self.sum);
        let grid = self.grid.expect("laid above");
        for_each_contact(world, |b| add_branch(&grid, &mut sample, b.force, b.start, b.end));
        self.sum = sample;
        self.samples += 1;
    }

    /// Lays the grid (before the first sample).
    pub fn set_grid(&mut self, grid: FieldGrid) {
        self.sum = vec![DMat3::ZERO; grid.nx * grid.ny];
        self.grid = Some(grid);
    }

    /// Adds one sample given as branches (force on the grain at `end`, segment `start`→`end`).
    pub fn add_branches(&mut self, branches: impl IntoIterator<Item = (Vec3, Vec3, Vec3)>) {
        let grid = self.grid.expect("FieldAccumulator::set_grid before add_branches");
        for (f, a, b) in branches {
            add_branch(&grid, &mut self.sum, f, a, b);
        }
        self.samples += 1;
    }

    /// Adds one sample whose branches `visit` hands, one call each (force on the grain at the
    /// end, start, end), to the closure it is given: no list of them is built.
    pub fn add_sample_with(&mut self, visit: impl FnOnce(&mut dyn FnMut(Vec3, Vec3, Vec3))) {
        let grid = self.grid.expect("FieldAccumulator::set_grid before add_sample_with");
        let sum = &mut self.sum;
        visit(&mut |f, a, b| add_branch(&grid, sum, f, a, b));
        self.samples += 1;
    }

    /// The mean field, or `None` before the first sample.
    pub fn field(&self) -> Option<StressField> {
        let grid = self.grid?;
        if self.samples == 0 {
            return None;
        }
        let s = 1.0 / (self.samples as Real * grid.cell_volume());
        Some(StressField { grid, sigma: self.sum.iter().map(|t| *t * s).collect() })
    }
}

/// Adds f ⊗ (end − start), shared among the cells by the segment's length inside each.
fn add_branch(g: &FieldGrid, sum: &mut [DMat3], force: Vec3, start: Vec3, end: Vec3) {
    let c = outer(force, end - start);
    let (Some((i0, i1)), Some((j0, j1))) =
        (FieldGrid::span(g.x0, g.cell_x, g.nx, start.x, end.x), FieldGrid::span(g.y0, g.cell_y, g.ny, start.y, end.y))
    else {
        return;
    };
    // Wholly inside one cell: add it whole (the spans are clamped to the grid, so check the box).
    let (lo, hi) = g.bounds(i0, j0);
    if i0 == i1 && j0 == j1 && start.cmpge(lo).all() && end.cmpge(lo).all() && start.cmplt(hi).all() && end.cmplt(hi).all() {
        sum[j0 * g.nx + i0] += c;
        return;
    }
    for iy in j0..=j1 {
        for ix in i0..=i1 {
            let (lo, hi) = g.bounds(ix, iy);
            let frac = segment_fraction_in_box(start, end, lo, hi);
            if frac > 0.0 {
                sum[iy * g.nx + ix] += c * frac;
            }
        }
    }
}

crate::persist::persist_fields!(FieldGrid { x0, y0, cell_x, cell_y, nx, ny, z0, z1 });
crate::persist::persist_fields!(FieldAccumulator { cell, grid, sum, samples });

#[cfg(test)]
mod tests {
    use super::*;

    /// A cubic lattice of bonds (spacing a, along x, y and z, extending past the grid) with the
    /// force a S l on a bond l: Σ f ⊗ l over a volume V is a S Σ l ⊗ l = S V, so every cell whose
    /// sides are multiples of a must give exactly S.
    fn lattice_field(s: DMat3) -> StressField {
        let a = 1e-3;
        let grid = FieldGrid { x0: 0.0, y0: 0.0, cell_x: 4e-3, cell_y: 4e-3, nx: 5, ny: 10, z0: 0.0, z1: 10e-3 };
        let mut acc = FieldAccumulator::new(4e-3);
        acc.set_grid(grid);
        let mut bonds = Vec::new();
        for i in -2..23 {
            for j in -2..43 {
                for k in -2..13 {
                    let node = Vec3::new((i as Real + 0.5) * a, (j as Real + 0.5) * a, (k as Real + 0.5) * a);
                    for e in [Vec3::X, Vec3::Y, Vec3::Z] {
                        let l = e * a;
                        bonds.push((s * l * a, node, node + l));
                    }
                }
            }
        }
        acc.add_branches(bonds);
        acc.field().unwrap()
    }

    fn assert_close(m: &DMat3, e: &DMat3, scale: Real, what: &str) {
        for c in 0..3 {
            let d = (m.col(c) - e.col(c)).abs().max_element();
            assert!(d < 1e-9 * scale, "{what}: {m} vs {e}");
        }
    }

    #[test]
    fn uniform_tensor_is_recovered_in_every_cell() {
        let s = DMat3::from_diagonal(Vec3::new(40.0, 100.0, 55.0));
        let f = lattice_field(s);
        for c in f.cells() {
            assert_close(&c.sigma, &s, 100.0, "uniform");
            assert!((c.major - 100.0).abs() < 1e-7 && (c.minor - 40.0).abs() < 1e-7, "{c:?}");
            assert!(c.angle_deg.abs() < 1e-7, "major direction vertical: {}", c.angle_deg);
        }
    }

    #[test]
    fn rotated_tensor_gives_its_angle_in_every_cell() {
        for theta in [30.0f64, -60.0, 89.0] {
            // Major stress 100 Pa along (sin θ, cos θ), minor 40 Pa across it.
            let (s, c) = theta.to_radians().sin_cos();
            let major = Vec3::new(s, c, 0.0);
            let minor = Vec3::new(c, -s, 0.0);
            let t = DMat3::from_cols(
                major * 100.0 * major.x + minor * 40.0 * minor.x,
                major * 100.0 * major.y + minor * 40.0 * minor.y,
                Vec3::new(0.0, 0.0, 55.0),
            );
            let f = lattice_field(t);
            for cell in f.cells() {
                assert_close(&cell.sigma, &t, 100.0, "rotated");
                assert!((cell.major - 100.0).abs() < 1e-7 && (cell.minor - 40.0).abs() < 1e-7, "{cell:?}");
                assert!((cell.angle_deg - theta).abs() < 1e-7, "angle {} vs {theta}", cell.angle_deg);
            }
        }
    }

    #[test]
    fn a_branch_across_cells_is_shared_by_length() {
        let grid = FieldGrid { x0: 0.0, y0: 0.0, cell_x: 1.0, cell_y: 1.0, nx: 2, ny: 2, z0: 0.0, z1: 1.0 };
        let mut acc = FieldAccumulator::new(1.0);
        acc.set_grid(grid);
        // From (0.5, 0.5) to (1.5, 0.5): half in cell (0, 0), half in cell (1, 0).
        acc.add_branches([(Vec3::Y, Vec3::new(0.5, 0.5, 0.5), Vec3::new(1.5, 0.5, 0.5))]);
        let f = acc.field().unwrap();
        let total = outer(Vec3::Y, Vec3::X);
        assert_close(&f.sigma[0], &(total * 0.5), 1.0, "cell (0,0)");
        assert_close(&f.sigma[1], &(total * 0.5), 1.0, "cell (1,0)");
        assert_eq!(f.sigma[2], DMat3::ZERO);
        assert_eq!(f.sigma[3], DMat3::ZERO);
    }
}

/// A stress field averaged over beds (replicate runs of one set-up, other seeds): each cell's
/// mean tensor, and the error of its major direction from the scatter of the beds' own.
#[derive(Clone, Debug, PartialEq)]
pub struct FieldOverBeds {
    /// The mean field (the tensor of each cell averaged over the beds).
    pub field: StressField,
    /// Standard error of each cell's major direction (degrees): the beds' directions about the
    /// mean's, wrapped to (−90°, 90°] (a direction, not a vector), s/√n. Large where the mean
    /// stress is nearly isotropic in the plane, so that the direction is ill-defined.
    pub angle_error_deg: Vec<Real>,
    /// Beds averaged.
    pub beds: usize,
}

/// Wraps an angle between two directions (degrees) to (−90°, 90°].
pub fn wrap_direction(d: Real) -> Real {
    let d = d.rem_euclid(180.0);
    if d > 90.0 { d - 180.0 } else { d }
}

/// Averages the fields of several beds of one set-up cell by cell. Their grids must agree in x
/// and in the cells' size and bottom row; each bed fills to its own height, so the rows kept are
/// those every bed has. Needs two beds or more (for the error); else says why.
pub fn over_beds(fields: &[StressField]) -> std::result::Result<FieldOverBeds, String> {
    let n = fields.len();
    if n < 2 {
        return Err(format!("{n} bed: the scatter between beds needs two or more"));
    }
    let g0 = fields[0].grid;
    let close = |a: Real, b: Real| (a - b).abs() <= 1e-9 * g0.cell_x.max(g0.cell_y);
    for (k, f) in fields.iter().enumerate() {
        let g = f.grid;
        if g.nx != g0.nx || !close(g.x0, g0.x0) || !close(g.y0, g0.y0) || !close(g.cell_x, g0.cell_x) || !close(g.cell_y, g0.cell_y) {
            return Err(format!(
                "bed {k}'s grid ({} columns of {:.3e} m from x = {:.3e} m, rows of {:.3e} m from y = {:.3e} m) differs from bed 0's ({} of {:.3e} from {:.3e}, {:.3e} from {:.3e}): the beds are not of one set-up",
                g.nx, g.cell_x, g.x0, g.cell_y, g.y0, g0.nx, g0.cell_x, g0.x0, g0.cell_y, g0.y0
            ));
        }
    }
    let ny = fields.iter().map(|f| f.grid.ny).min().unwrap_or(0);
    let cells = g0.nx * ny;
    let sigma: Vec<DMat3> = (0..cells).map(|c| fields.iter().map(|f| f.sigma[c]).fold(DMat3::ZERO, |a, s| a + s) / n as Real).collect();
    let field = StressField { grid: FieldGrid { ny, ..g0 }, sigma };
    let angle_error_deg = (0..cells)
        .map(|c| {
            let mean = in_plane_principal(&field.sigma[c]).2;
            let d: Vec<Real> = fields.iter().map(|f| wrap_direction(in_plane_principal(&f.sigma[c]).2 - mean)).collect();
            let m = d.iter().sum::<Real>() / n as Real;
            let var = d.iter().map(|x| (x - m).powi(2)).sum::<Real>() / (n - 1) as Real;
            (var / n as Real).sqrt()
        })
        .collect();
    Ok(FieldOverBeds { field, angle_error_deg, beds: n })
}

/// A field read back from its CSV (`stress-field.csv` of `grainlab run silo`): the grid from the
/// cells' centres, the tensor's x–y block and σ_zz (the other components are not written), and
/// the free surface's height (y + depth of any cell). Errors name the line and what is wrong.
pub fn field_from_csv(text: &str) -> std::result::Result<(StressField, Real), String> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().ok_or("empty file")?.split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).ok_or(format!("no column `{name}`"));
    let (cx, cy, cd) = (col("x_m")?, col("y_m")?, col("depth_m")?);
    let (sxx, syy, szz, sxy) = (col("sigma_xx_Pa")?, col("sigma_yy_Pa")?, col("sigma_zz_Pa")?, col("sigma_xy_Pa")?);
    let mut rows = Vec::new();
    for (k, line) in lines.enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let v: Vec<&str> = line.split(',').collect();
        let get = |i: usize| -> std::result::Result<Real, String> {
            v.get(i).and_then(|s| s.trim().parse::<Real>().ok()).filter(|x| x.is_finite()).ok_or(format!(
                "line {}: column {} is not a number",
                k + 2,
                header[i]
            ))
        };
        rows.push([get(cx)?, get(cy)?, get(cd)?, get(sxx)?, get(syy)?, get(szz)?, get(sxy)?]);
    }
    let distinct = |i: usize| {
        let mut v: Vec<Real> = rows.iter().map(|r| r[i]).collect();
        v.sort_by(Real::total_cmp);
        v.dedup_by(|a, b| (*a - *b).abs() <= 1e-12_f64.max(1e-9 * b.abs()));
        v
    };
    let (xs, ys) = (distinct(0), distinct(1));
    if xs.is_empty() || rows.len() != xs.len() * ys.len() {
        return Err(format!("{} cells do not make a grid of {} columns × {} rows", rows.len(), xs.len(), ys.len()));
    }
    let step = |v: &[Real]| if v.len() > 1 { (v[v.len() - 1] - v[0]) / (v.len() - 1) as Real } else { Real::NAN };
    let (cell_x, cell_y) = (step(&xs), step(&ys));
    // One row or column alone: its cell square.
    let (cell_x, cell_y) = (if cell_x.is_nan() { cell_y } else { cell_x }, if cell_y.is_nan() { cell_x } else { cell_y });
    if !(cell_x > 0.0 && cell_y > 0.0) {
        return Err("a single cell: its size cannot be read from its centre".into());
    }
    let grid =
        FieldGrid { x0: xs[0] - 0.5 * cell_x, y0: ys[0] - 0.5 * cell_y, cell_x, cell_y, nx: xs.len(), ny: ys.len(), z0: 0.0, z1: 0.0 };
    let mut sigma = vec![DMat3::ZERO; rows.len()];
    for r in &rows {
        let ix = ((r[0] - grid.x0) / cell_x).floor() as usize;
        let iy = ((r[1] - grid.y0) / cell_y).floor() as usize;
        sigma[iy.min(grid.ny - 1) * grid.nx + ix.min(grid.nx - 1)] =
            DMat3::from_cols(Vec3::new(r[3], r[6], 0.0), Vec3::new(r[6], r[4], 0.0), Vec3::new(0.0, 0.0, r[5]));
    }
    Ok((StressField { grid, sigma }, rows[0][1] + rows[0][2]))
}

#[cfg(test)]
mod over_beds_tests {
    use super::*;

    fn field(angles_deg: &[Real]) -> StressField {
        let grid = FieldGrid { x0: 0.0, y0: 0.0, cell_x: 1e-3, cell_y: 1e-3, nx: angles_deg.len(), ny: 1, z0: 0.0, z1: 1e-3 };
        // σ1 = 3, σ3 = 1 with the major direction at the given angle from the vertical.
        let sigma = angles_deg
            .iter()
            .map(|a| {
                let t = a.to_radians();
                let (ux, uy) = (t.sin(), t.cos());
                let s = |i: Real, j: Real| 1.0 + 2.0 * i * j;
                DMat3::from_cols(
                    Vec3::new(s(ux, ux), 2.0 * ux * uy, 0.0),
                    Vec3::new(2.0 * ux * uy, s(uy, uy), 0.0),
                    Vec3::new(0.0, 0.0, 1.0),
                )
            })
            .collect();
        StressField { grid, sigma }
    }

    /// Beds whose directions straddle ±90° (83° and 93° = −87°, 5° either side of 88°) average
    /// as directions: to 88°, not to the −2° of their angles' mean, with the standard error of
    /// the four deviations ±5°; a cell the beds agree on has none.
    #[test]
    fn directions_average_as_directions_with_their_standard_error() {
        let beds: Vec<StressField> = [83.0, 93.0, 88.0 - 5.0, 88.0 + 5.0].iter().map(|a| field(&[*a, 10.0])).collect();
        let o = over_beds(&beds).unwrap();
        let c = o.field.cell(0, 0);
        // 93° is −87°: the mean tensor's direction is 88° (equal weights, equal anisotropy).
        assert!((wrap_direction(c.angle_deg - 88.0)).abs() < 1e-9, "{}", c.angle_deg);
        let d = [-5.0_f64, 5.0, -5.0, 5.0];
        let s = (d.iter().map(|x| x * x).sum::<Real>() / 3.0).sqrt() / 2.0;
        assert!((o.angle_error_deg[0] - s).abs() < 1e-9, "{} against {s}", o.angle_error_deg[0]);
        assert!(o.angle_error_deg[1] < 1e-9 && (o.field.cell(1, 0).angle_deg - 10.0).abs() < 1e-9);
        assert!(over_beds(&beds[..1]).unwrap_err().contains("two or more"));
    }

    /// The CSV the run writes reads back to the same grid and in-plane tensor.
    #[test]
    fn a_field_reads_back_from_its_csv() {
        let mut f = field(&[30.0, -40.0, 5.0]);
        f.grid.ny = 1;
        let two = StressField { grid: FieldGrid { ny: 2, ..f.grid }, sigma: [f.sigma.clone(), f.sigma.clone()].concat() };
        let csv = crate::analysis::tables::field_csv(&two, 0.01);
        let (back, surface) = field_from_csv(&csv).unwrap();
        assert_eq!((back.grid.nx, back.grid.ny), (3, 2));
        assert!((surface - 0.01).abs() < 1e-9 && (back.grid.cell_x - 1e-3).abs() < 1e-12 && back.grid.x0.abs() < 1e-12);
        for (a, b) in back.cells().zip(two.cells()) {
            assert!((a.angle_deg - b.angle_deg).abs() < 1e-3 && (a.major - b.major).abs() < 1e-5, "{a:?} {b:?}");
        }
        assert!(field_from_csv("x_m,y_m\n1,2\n").unwrap_err().contains("depth_m"));
    }
}
