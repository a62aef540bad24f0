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
