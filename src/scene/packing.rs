//! Packing files: one grain a line, `x y z r` in metres, y vertical; `#` starts a comment.

use crate::error::{Error, Result};
use crate::math::{Real, Vec3};

/// Parses a packing file's text into (centre, radius) pairs.
pub fn parse_packing(text: &str) -> Result<Vec<(Vec3, Real)>> {
    let mut out = Vec::new();
    for row in number_rows(text, "packing") {
        let (k, line, v) = row?;
        if v.len() != 4 || v.iter().any(|x| !x.is_finite()) || v[3] <= 0.0 {
            return Err(Error::Scene(format!("packing, line {k}: expected `x y z r` (finite, r > 0), got `{line}`")));
        }
        out.push((Vec3::new(v[0], v[1], v[2]), v[3]));
    }
    Ok(out)
}

/// The rows of a text table of numbers (a packing, LAMMPS's `fix ave/time` file): each line that
/// is not empty once a `#` comment is cut, as (its line number from 1, its text, its
/// whitespace-separated numbers). A field that is not a number is an error naming `name`, the
/// line and its text.
pub fn number_rows<'a>(text: &'a str, name: &'a str) -> impl Iterator<Item = Result<(usize, &'a str, Vec<Real>)>> + 'a {
    text.lines().enumerate().filter_map(move |(k, line)| {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            return None;
        }
        let v = line.split_whitespace().map(|s| s.parse::<Real>()).collect::<std::result::Result<Vec<_>, _>>();
        Some(v.map(|v| (k + 1, line, v)).map_err(|e| Error::Scene(format!("{name}, line {}: {e}: `{line}`", k + 1))))
    })
}

/// The packing of a `length` × `width` box tiled `nx` × `nz` times side by side along x and z
/// (the box then is nx L × nz W), each tile a copy shifted by whole boxes.
pub fn tile(grains: &[(Vec3, Real)], (nx, nz): (usize, usize), length: Real, width: Real) -> Vec<(Vec3, Real)> {
    let mut out = Vec::with_capacity(grains.len() * nx * nz);
    for tx in 0..nx {
        for tz in 0..nz {
            let shift = Vec3::new(tx as Real * length, 0.0, tz as Real * width);
            out.extend(grains.iter().map(|(x, r)| (*x + shift, *r)));
        }
    }
    out
}

/// Formats grains as a packing file, with `header` lines as comments.
pub fn format_packing(grains: impl IntoIterator<Item = (Vec3, Real)>, header: &str) -> String {
    let mut s = String::new();
    for h in header.lines() {
        s.push_str("# ");
        s.push_str(h);
        s.push('\n');
    }
    s.push_str("# columns: x y z r (metres, y vertical)\n");
    for (x, r) in grains {
        s.push_str(&format!("{:.12e} {:.12e} {:.12e} {:.12e}\n", x.x, x.y, x.z, r));
    }
    s
}

/// Puts grains in spatial order: by their cell on a grid of one largest diameter over the
/// bounding box, the cells in layers (y, vertical, slowest), each layer in rows along x (z, then
/// x fastest), so that grains close in space are close in memory. The pair pass then reads each
/// grain's later neighbours as a few forward streams (its row, the next row, the next layer),
/// which the processor's prefetchers follow. LAMMPS and LIGGGHTS bin atoms the same way
/// (`atom_modify sort`, z vertical there). The order of grains within a cell is kept.
/// (docs/performance.md says why this order rather than a Morton code.)
pub fn spatial_order(grains: &mut [(Vec3, Real)]) {
    if grains.len() < 2 {
        return;
    }
    let d = 2.0 * grains.iter().map(|g| g.1).fold(0.0, Real::max);
    let lo = grains.iter().fold(grains[0].0, |m, g| m.min(g.0));
    let hi = grains.iter().fold(grains[0].0, |m, g| m.max(g.0));
    let cells = |x: Vec3| {
        let c = ((x - lo) / d).max(Vec3::ZERO);
        (c.x as u64, c.y as u64, c.z as u64)
    };
    let (nx, _, nz) = cells(hi);
    let (nx, nz) = (nx + 1, nz + 1);
    let key = |x: Vec3| {
        let (cx, cy, cz) = cells(x);
        (cy * nz + cz) * nx + cx
    };
    grains.sort_by_cached_key(|g| key(g.0));
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The order against a walk over the cells, layer by layer (y), row by row (z), cell by cell
    /// (x), taking each cell's grains in their first order: the same permutation.
    #[test]
    fn spatial_order_walks_layers_then_rows_then_cells() {
        let d = 2e-3;
        // A pseudo-random cloud over 7 × 5 × 3 cells (grains of radius 1 mm, diameter d).
        let mut seed = 12345u64;
        let mut next = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as Real / (1u64 << 53) as Real
        };
        let mut grains: Vec<(Vec3, Real)> = (0..400).map(|_| (Vec3::new(7.0 * next(), 5.0 * next(), 3.0 * next()) * d, 1e-3)).collect();
        // Pin the bounding box to the grid's corners, so the cells are those of the walk below.
        grains.push((Vec3::ZERO, 1e-3));
        grains.push((Vec3::new(6.5, 4.5, 2.5) * d, 1e-3));
        let cell = |x: Vec3| ((x.x / d) as usize, (x.y / d) as usize, (x.z / d) as usize);
        let mut expect = Vec::new();
        for cy in 0..5 {
            for cz in 0..3 {
                for cx in 0..7 {
                    expect.extend(grains.iter().filter(|g| cell(g.0) == (cx, cy, cz)).copied());
                }
            }
        }
        assert_eq!(expect.len(), grains.len());
        spatial_order(&mut grains);
        assert_eq!(grains, expect);
    }
}
