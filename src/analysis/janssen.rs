//! Janssen's theory of the stress in a silo (Janssen 1895; Sperl 2006's translation), for a
//! rectangular L × W box and an added top load Q0:
//!
//! σ_yy(z) = σ0 (1 − e^{−z/y0}) + Q0 e^{−z/y0},  σ0 = φ ρ g y0,
//! y0 = (1/(2 μ_w K)) (L − 2r)(W − 2r)/(L + W − 4r),
//!
//! with z = H − y the depth below the free surface H, K = σ_rr/σ_yy, and (L − 2r)(W − 2r) and
//! 2(L + W − 4r) the area and perimeter of the region the grain centres can reach. The formula is
//! monotone in z, so it cannot show the overshoot of the base stress that Ovarlez, Fond & Clément
//! (2003) measured with Q0 ≈ σ0.

use super::profile::Profile;
use crate::math::{Real, exp};
use crate::sim::world::STANDARD_GRAVITY;

/// Janssen's saturation length and stress.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Janssen {
    /// Saturation length y0 (m).
    pub y0: Real,
    /// Saturation stress σ0 = φ ρ g y0 (Pa).
    pub sigma0: Real,
}

impl Janssen {
    /// The box form y0 = A/(P μ_w K) with the full cross-section A = L W and perimeter
    /// P = 2(L + W): consistent with how grainlab measures σ_yy (force over L W), φ (grain volume
    /// over L W h) and the wall stress (force over P h), so that in the saturated region the wall
    /// friction μ_w K σ P carries exactly the weight φ ρ g A. The course's form [`Janssen::theory`]
    /// uses the area and perimeter reachable by grain centres, 10 % smaller in A/P for r = 1 mm in a
    /// 20 mm box.
    pub fn theory_box(phi: Real, rho: Real, mu_w: Real, k: Real, length: Real, width: Real) -> Janssen {
        let y0 = length * width / (2.0 * (length + width) * mu_w * k);
        Janssen { y0, sigma0: phi * rho * STANDARD_GRAVITY * y0 }
    }

    /// The course's theory for packing fraction `phi`, grain density `rho` (kg/m³), wall friction
    /// `mu_w`, stress ratio `k`, box `length` × `width` (m) and grain radius `r` (m).
    pub fn theory(phi: Real, rho: Real, mu_w: Real, k: Real, length: Real, width: Real, r: Real) -> Janssen {
        let y0 = (length - 2.0 * r) * (width - 2.0 * r) / ((length + width - 4.0 * r) * 2.0 * mu_w * k);
        Janssen { y0, sigma0: phi * rho * STANDARD_GRAVITY * y0 }
    }

    /// σ_yy at depth `z` (m) with top load `q0` (Pa).
    pub fn sigma_yy(&self, z: Real, q0: Real) -> Real {
        curve(self.sigma0, self.y0, q0, z)
    }
}

/// σ0 (1 − e^{−z/y0}) + Q0 e^{−z/y0}.
pub fn curve(sigma0: Real, y0: Real, q0: Real, z: Real) -> Real {
    let e = exp(-z.max(0.0) / y0);
    sigma0 * (1.0 - e) + q0 * e
}

/// A least-squares fit of σ0 and y0 to a measured σ_yy(z), with the top load Q0 fixed.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Fit {
    /// Fitted σ0 (Pa).
    pub sigma0: Real,
    /// Fitted y0 (m).
    pub y0: Real,
    /// One-standard-deviation uncertainty of σ0 (Pa), from s² (JᵀJ)⁻¹.
    pub sigma0_err: Real,
    /// One-standard-deviation uncertainty of y0 (m).
    pub y0_err: Real,
    /// Root-mean-square residual (Pa).
    pub rms: Real,
    /// Points used.
    pub points: usize,
}

/// Fits σ0, y0 to points (z, σ_yy) with Q0 fixed: for each y0 the best σ0 is linear; y0 is found
/// by a scan of log y0 and a golden-section refinement.
pub fn fit(points: &[(Real, Real)], q0: Real) -> Option<Fit> {
    if points.len() < 3 {
        return None;
    }
    let best_sigma0 = |y0: Real| -> (Real, Real) {
        let (mut num, mut den) = (0.0, 0.0);
        for &(z, s) in points {
            let e = exp(-z / y0);
            num += (s - q0 * e) * (1.0 - e);
            den += (1.0 - e) * (1.0 - e);
        }
        let s0 = if den > 0.0 { num / den } else { 0.0 };
        let rss: Real = points.iter().map(|&(z, s)| (s - curve(s0, y0, q0, z)).powi(2)).sum();
        (s0, rss)
    };
    let zmax = points.iter().map(|p| p.0).fold(0.0, Real::max);
    let (lo, hi) = (1e-3 * zmax.max(1e-9), 1e3 * zmax.max(1e-9));
    let mut best = (lo, Real::INFINITY);
    let n_scan = 400;
    for k in 0..=n_scan {
        let y0 = lo * crate::math::pow(hi / lo, k as Real / n_scan as Real);
        let rss = best_sigma0(y0).1;
        if rss < best.1 {
            best = (y0, rss);
        }
    }
    let ratio = crate::math::pow(hi / lo, 1.0 / n_scan as Real);
    let (mut a, mut b) = (crate::math::ln(best.0 / ratio), crate::math::ln(best.0 * ratio));
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..100 {
        let c = b - g * (b - a);
        let d = a + g * (b - a);
        if best_sigma0(exp(c)).1 < best_sigma0(exp(d)).1 { b = d } else { a = c }
    }
    let y0 = exp(0.5 * (a + b));
    let (sigma0, rss) = best_sigma0(y0);
    // Covariance s² (JᵀJ)⁻¹ of (σ0, y0).
    let (mut j11, mut j12, mut j22) = (0.0, 0.0, 0.0);
    for &(z, _) in points {
        let e = exp(-z / y0);
        let ds = 1.0 - e;
        let dy = -(sigma0 - q0) * e * z / (y0 * y0);
        j11 += ds * ds;
        j12 += ds * dy;
        j22 += dy * dy;
    }
    let n = points.len();
    let s2 = rss / (n as Real - 2.0).max(1.0);
    let det = j11 * j22 - j12 * j12;
    let (v11, v22) = if det > 0.0 { (j22 / det * s2, j11 / det * s2) } else { (Real::NAN, Real::NAN) };
    Some(Fit { sigma0, y0, sigma0_err: v11.sqrt(), y0_err: v22.sqrt(), rms: (rss / n as Real).sqrt(), points: n })
}

/// What a measured profile says about Janssen's law: the fit of σ0 and y0 (with Q0 the lid's
/// measured pressure) when the profile determines it, and K = σ_rr/σ_yy of the saturated slabs.
#[derive(Clone, Debug, PartialEq)]
pub struct Analysis {
    /// The fit, or why the profile does not determine σ0 and y0.
    pub fit: std::result::Result<Fit, String>,
    /// Mean bulk σ_rr/σ_yy of the saturated slabs (see [`k_saturated`]).
    pub k: Real,
    /// Mean side-wall σ_rr/σ_yy of the same slabs.
    pub k_wall: Real,
    /// Slabs the means are over.
    pub k_slabs: usize,
}

impl Analysis {
    /// The fitted y0 (m), if determined.
    pub fn y0(&self) -> Option<Real> {
        self.fit.as_ref().ok().map(|f| f.y0)
    }
}

/// Fits Janssen's curve to `profile` and measures K. The fit counts as determined only when y0
/// lies within 5 % of the column's depth and the depth itself, and both parameters have finite
/// errors below a third of their values: a column shorter than y0 has not begun to saturate, so
/// its σ0 is an extrapolation, and with a top load close to σ0 the curve is flat and y0 is not
/// determined. K is taken below y0 (or the lower half of the column without a fit).
pub fn analyse(profile: &Profile) -> Analysis {
    let points = profile_points(profile);
    let depth = (profile.surface - profile.floor).max(0.0);
    let fit = match fit(&points, profile.top_pressure) {
        None => Err(format!("{} slabs below the free surface: at least 3 are needed to fit σ0 and y0", points.len())),
        Some(f) if !(f.y0 > 0.05 * depth && f.y0 <= depth) => Err(format!(
            "y0 = {:.3e} m is not determined by a column {:.3e} m deep (it must lie between 5 % of the depth and the depth: \
             a longer y0 means the column has not saturated, and σ0 is an extrapolation{})",
            f.y0,
            depth,
            if profile.top_pressure > 0.0 { "; with Q0 close to σ0 the profile is flat" } else { "" }
        )),
        Some(f) if !(3.0 * f.y0_err < f.y0 && 3.0 * f.sigma0_err < f.sigma0.abs()) => Err(format!(
            "the fit's errors are a third of its values or more (y0 = {:.3e} ± {:.1e} m, σ0 = {:.3e} ± {:.1e} Pa)",
            f.y0, f.y0_err, f.sigma0, f.sigma0_err
        )),
        Some(f) => Ok(f),
    };
    let y0 = fit.as_ref().map_or(Real::INFINITY, |f| f.y0);
    let (k, k_wall, k_slabs) = k_saturated(profile, y0);
    Analysis { fit, k, k_wall, k_slabs }
}

/// The (depth, σ_yy) points of a profile's slabs that lie wholly below the free surface.
pub fn profile_points(p: &Profile) -> Vec<(Real, Real)> {
    p.slabs.iter().filter(|s| s.y_hi <= p.surface).map(|s| (s.depth, s.sigma_yy())).collect()
}

/// Means of K over the saturated region: slabs deeper than `y0` and at least two slabs above the
/// floor (the floor's own stress state is excluded). Returns (bulk σ_rr/σ_yy, wall σ_rr/σ_yy,
/// slabs used); falls back to the lower half of the column without such slabs, and to every slab
/// above the floor's two in a column too short for that.
pub fn k_saturated(p: &Profile, y0: Real) -> (Real, Real, usize) {
    let below: Vec<_> = p.slabs.iter().enumerate().filter(|(k, s)| s.y_hi <= p.surface && *k >= 2).map(|(_, s)| s).collect();
    let mut sel: Vec<_> = below.iter().filter(|s| s.depth >= y0).collect();
    if sel.is_empty() {
        let h = 0.5 * (p.surface - p.floor);
        sel = below.iter().filter(|s| s.depth >= h).collect();
    }
    if sel.is_empty() {
        // A column only a few slabs deep: every slab above the floor's two.
        sel = below.iter().collect();
    }
    if sel.is_empty() {
        return (Real::NAN, Real::NAN, 0);
    }
    let n = sel.len() as Real;
    let kb = sel.iter().map(|s| s.k_local()).sum::<Real>() / n;
    let kw = sel.iter().map(|s| s.wall_sigma_rr / s.sigma_yy()).sum::<Real>() / n;
    (kb, kw, sel.len())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::profile::Slab;

    /// A column `depth` m deep of 2 mm slabs whose σ_yy follows Janssen's curve (σ0, y0) with a
    /// relative scatter `noise` alternating in sign.
    fn column(depth: Real, sigma0: Real, y0: Real, noise: Real) -> Profile {
        let n = (depth / 2e-3).round() as usize;
        let slabs = (0..n)
            .map(|k| {
                let (y_lo, y_hi) = (k as Real * 2e-3, (k + 1) as Real * 2e-3);
                let d = depth - 0.5 * (y_lo + y_hi);
                let s = curve(sigma0, y0, 0.0, d) * (1.0 + if k % 2 == 0 { noise } else { -noise });
                let mut slab = Slab { y_lo, y_hi, depth: d, packing_fraction: 0.6, grains: 10.0, ..Default::default() };
                slab.sigma = glam::DMat3::from_diagonal(glam::DVec3::new(0.8 * s, s, 0.8 * s));
                slab
            })
            .collect();
        Profile { slabs, floor: 0.0, surface: depth, packing_fraction: 0.6, top_pressure: 0.0 }
    }

    /// A deep column determines its fit; one shorter than its y0 (it has not saturated: σ0 would
    /// be an extrapolation) and one whose scatter leaves errors of a third of the values do not,
    /// each with its reason.
    #[test]
    fn a_fit_is_determined_only_by_a_column_that_saturates() {
        let deep = analyse(&column(0.08, 200.0, 0.015, 0.01));
        let f = deep.fit.expect("a column of 5 y0 determines the fit");
        assert!((f.y0 / 0.015 - 1.0).abs() < 0.05 && (f.sigma0 / 200.0 - 1.0).abs() < 0.05, "{f:?}");
        let short = analyse(&column(0.04, 1400.0, 0.11, 0.002)).fit.expect_err("y0 = 111 mm in a 40 mm column");
        assert!(short.contains("has not saturated"), "{short}");
        let noisy = analyse(&column(0.03, 200.0, 0.02, 0.25)).fit.expect_err("errors of a third");
        assert!(noisy.contains("a third of its values"), "{noisy}");
    }
}
