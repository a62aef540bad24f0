//! Packing files: one grain a line, `x y z r` in metres, y vertical; `#` starts a comment.

use crate::error::{Error, Result};
use crate::math::{Real, Vec3};

/// Parses a packing file's text into (centre, radius) pairs.
pub fn parse_packing(text: &str) -> Result<Vec<(Vec3, Real)>> {
    let mut out = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let v: Vec<Real> = line
            .split_whitespace()
            .map(|s| s.parse::<Real>())
            .collect::<std::result::Result<_, _>>()
            .map_err(|e| Error::Scene(format!("packing line {}: {e}: `{line}`", k + 1)))?;
        if v.len() != 4 || v.iter().any(|x| !x.is_finite()) || v[3] <= 0.0 {
            return Err(Error::Scene(format!("packing line {}: expected `x y z r` (finite, r > 0), got `{line}`", k + 1)));
        }
        out.push((Vec3::new(v[0], v[1], v[2]), v[3]));
    }
    Ok(out)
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

/// Puts grains in spatial order: by the Morton (Z-order) code of their cell on a grid of one
/// largest diameter over the bounding box, so that grains close in space are close in memory
/// (the pair pass then finds its neighbours in cache). LAMMPS and LIGGGHTS sort atoms the same
/// way by default (`atom_modify sort`). The order of grains within a cell is kept.
pub fn spatial_order(grains: &mut [(Vec3, Real)]) {
    if grains.len() < 2 {
        return;
    }
    let d = 2.0 * grains.iter().map(|g| g.1).fold(0.0, Real::max);
    let lo = grains.iter().fold(grains[0].0, |m, g| m.min(g.0));
    // Spread the low 21 bits of v so that two zero bits separate each.
    fn spread(v: u64) -> u64 {
        let mut x = v & 0x1f_ffff;
        x = (x | x << 32) & 0x1f00000000ffff;
        x = (x | x << 16) & 0x1f0000ff0000ff;
        x = (x | x << 8) & 0x100f00f00f00f00f;
        x = (x | x << 4) & 0x10c30c30c30c30c3;
        (x | x << 2) & 0x1249249249249249
    }
    let key = |x: Vec3| {
        let c = ((x - lo) / d).max(Vec3::ZERO);
        spread(c.x as u64) | spread(c.y as u64) << 1 | spread(c.z as u64) << 2
    };
    grains.sort_by_cached_key(|g| key(g.0));
}
