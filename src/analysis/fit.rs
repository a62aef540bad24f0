//! The course's law of the normalised drag fitted to a sweep,
//!
//! F*(μ_w, μ_g) = A μ_w/(B + μ_g) + C exp(−D (μ_w − E)²)   ([`super::drag::law`]),
//!
//! as a referee would have it: weighted least squares (Levenberg–Marquardt) inside bounds (B > 0,
//! D > 0, E within the swept μ_w), from several starts chosen on a grid of the nonlinear
//! parameters (A and C are linear and solved exactly at each node), with a convergence flag; the
//! parameters' errors from the covariance and by bootstrap over the replicate beds; χ² per degree
//! of freedom with its p-value; and the Gaussian term tested by the F distribution's quantile
//! (statrs) only where the sweep can identify it.

use super::drag::{SweepPoint, law};
use crate::error::{Error, Result};
use crate::math::{Real, cos, exp, ln, pow};
use crate::rng::Rng;
use statrs::distribution::{ChiSquared, ContinuousCDF, FisherSnedecor};

/// The parameters' names, in the order of `law`'s p.
pub const NAMES: [&str; 5] = ["A", "B", "C", "D", "E"];

/// One point of a sweep with the F* of each of its beds (seeds): the bootstrap resamples these.
#[derive(Clone, Debug, PartialEq)]
pub struct PointBeds {
    /// The point as fitted: its mean F* over the beds and that mean's error.
    pub point: SweepPoint,
    /// F* of each bed.
    pub beds: Vec<Real>,
}

/// A fit of the law to a sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct LawFit {
    /// A, B, C, D, E (C, D, E zero without the Gaussian term).
    pub params: [Real; 5],
    /// Their standard errors from the covariance (JᵀWJ)⁻¹, scaled by χ²/dof.
    pub errors: [Real; 5],
    /// Their standard deviations over bootstrap resamples of the beds (NaN until
    /// [`bootstrap`] has run, or where too few resamples fitted).
    pub bootstrap: [Real; 5],
    /// Whether the Gaussian term was fitted.
    pub gaussian: bool,
    /// Weighted residual sum of squares χ².
    pub chi2: Real,
    /// Root-mean-square residual of F* (unweighted).
    pub rms: Real,
    /// Degrees of freedom (points − parameters).
    pub dof: usize,
    /// P(χ² ≥ the fit's) for χ²(dof): the probability that noise of the points' stated errors
    /// alone leaves a misfit this large. `None` when the points carry no errors (equal weights).
    pub p_value: Option<Real>,
    /// The best start ended at a minimum: the gradient of χ² along every parameter not held at a
    /// bound vanished (cosine between residuals and the parameter's column below 1e-4).
    pub converged: bool,
    /// The parameters held at a bound at the minimum (e.g. `D`): the data push them past the
    /// range where they mean something.
    pub at_bound: Vec<&'static str>,
    /// How many starts were run, and how many of them reached the best χ² (within 1e-6).
    pub starts: usize,
    pub starts_agreeing: usize,
}

/// The bounds each parameter is held in: B from just above 0 to 1000 × the largest μ_g (past it
/// 1/(B + μ_g) is flat to 0.1 % over the sweep and only A/B is determined); D from 1e-3 (a
/// Gaussian wider than 30 × the μ_w range is a constant) to the value whose width 1/√(2D) is a
/// third of the smallest μ_w step (narrower, it fits one column of points); E within the swept
/// μ_w (a peak outside them is not seen as a peak). A and C are free.
fn bounds(points: &[SweepPoint]) -> ([Real; 5], [Real; 5]) {
    let mu_g_max = points.iter().map(|q| q.mu_g.abs()).fold(0.0, Real::max).max(1e-3);
    let w = distinct(points.iter().map(|q| q.mu_w));
    let (w_lo, w_hi) = (w.first().copied().unwrap_or(0.0), w.last().copied().unwrap_or(1.0));
    let step = w.windows(2).map(|s| s[1] - s[0]).fold(Real::INFINITY, Real::min);
    let d_max = if step.is_finite() { 0.5 * (3.0 / step).powi(2) } else { 1e4 };
    ([Real::NEG_INFINITY, 1e-6 * mu_g_max, Real::NEG_INFINITY, 1e-3, w_lo], [Real::INFINITY, 1e3 * mu_g_max, Real::INFINITY, d_max, w_hi])
}

/// The distinct values, sorted (equal within 1e-12).
fn distinct(values: impl Iterator<Item = Real>) -> Vec<Real> {
    let mut v: Vec<Real> = values.collect();
    v.sort_by(Real::total_cmp);
    v.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    v
}

/// Each point's weight 1/err², or 1 for all when some point has no usable error.
fn weights(points: &[SweepPoint]) -> Option<Vec<Real>> {
    let ok = points.iter().all(|p| p.f_star_err.is_finite() && p.f_star_err > 0.0);
    ok.then(|| points.iter().map(|p| 1.0 / (p.f_star_err * p.f_star_err)).collect())
}

/// Solves the symmetric positive system `a` x = `b` (n ≤ 5) by Gaussian elimination with partial
/// pivoting; `None` if singular.
fn solve(mut a: Vec<Vec<Real>>, mut b: Vec<Real>) -> Option<Vec<Real>> {
    let n = b.len();
    for c in 0..n {
        let piv = (c..n).max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))?;
        if a[piv][c].abs() < 1e-300 {
            return None;
        }
        a.swap(c, piv);
        b.swap(c, piv);
        for r in c + 1..n {
            let f = a[r][c] / a[c][c];
            for k in c..n {
                a[r][k] -= f * a[c][k];
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        let s: Real = (r + 1..n).map(|k| a[r][k] * x[k]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    Some(x)
}

/// One bounded Levenberg–Marquardt descent from `p0`: trial steps are projected onto the bounds.
struct Descent {
    p: [Real; 5],
    chi2: Real,
    converged: bool,
    at_bound: Vec<&'static str>,
}

struct Problem<'a> {
    points: &'a [SweepPoint],
    w: Vec<Real>,
    m: usize,
    gaussian: bool,
    lo: [Real; 5],
    hi: [Real; 5],
}

impl Problem<'_> {
    fn chi2(&self, p: &[Real; 5]) -> Real {
        self.points.iter().zip(&self.w).map(|(q, w)| w * (q.f_star - law(p, q.mu_w, q.mu_g, self.gaussian)).powi(2)).sum()
    }

    /// JᵀWJ and JᵀW r at p, the Jacobian by central differences.
    fn normal(&self, p: &[Real; 5]) -> (Vec<Vec<Real>>, Vec<Real>) {
        let m = self.m;
        let mut jtj = vec![vec![0.0; m]; m];
        let mut jtr = vec![0.0; m];
        let mut row = [0.0; 5];
        for (q, w) in self.points.iter().zip(&self.w) {
            for (k, d) in row.iter_mut().enumerate().take(m) {
                let h = 1e-7 * p[k].abs().max(1e-4);
                let (mut a, mut b) = (*p, *p);
                a[k] += h;
                b[k] -= h;
                *d = (law(&a, q.mu_w, q.mu_g, self.gaussian) - law(&b, q.mu_w, q.mu_g, self.gaussian)) / (2.0 * h);
            }
            let r = q.f_star - law(p, q.mu_w, q.mu_g, self.gaussian);
            for a in 0..m {
                jtr[a] += w * row[a] * r;
                for b in 0..m {
                    jtj[a][b] += w * row[a] * row[b];
                }
            }
        }
        (jtj, jtr)
    }

    fn clamp(&self, p: &mut [Real; 5]) {
        for k in 0..self.m {
            p[k] = p[k].clamp(self.lo[k], self.hi[k]);
        }
    }

    /// Parameters within 1e-9 (relative to the bound's size) of a bound.
    fn at_bound(&self, p: &[Real; 5]) -> Vec<&'static str> {
        (0..self.m)
            .filter(|&k| {
                let near = |b: Real| b.is_finite() && (p[k] - b).abs() <= 1e-9 * b.abs().max(1e-9);
                near(self.lo[k]) || near(self.hi[k])
            })
            .map(|k| NAMES[k])
            .collect()
    }

    fn descend(&self, p0: [Real; 5]) -> Descent {
        let m = self.m;
        let mut p = p0;
        self.clamp(&mut p);
        let mut current = self.chi2(&p);
        let mut lambda = 1e-3;
        for _ in 0..2000 {
            let (jtj, jtr) = self.normal(&p);
            let mut a = jtj.clone();
            for k in 0..m {
                a[k][k] = jtj[k][k] * (1.0 + lambda) + 1e-300;
            }
            let Some(step) = solve(a, jtr) else { break };
            let mut trial = p;
            for k in 0..m {
                trial[k] += step[k];
            }
            self.clamp(&mut trial);
            let next = self.chi2(&trial);
            if next.is_finite() && next < current {
                let gain = current - next;
                p = trial;
                current = next;
                lambda = (lambda / 3.0).max(1e-12);
                if gain <= 1e-15 * current.max(1e-300) {
                    break;
                }
            } else {
                lambda *= 4.0;
                if lambda > 1e14 {
                    break;
                }
            }
        }
        let at_bound = self.at_bound(&p);
        let (jtj, jtr) = self.normal(&p);
        let free = (0..m).filter(|&k| !at_bound.contains(&NAMES[k]));
        let cosine = |k: usize| jtr[k].abs() / (jtj[k][k] * current).sqrt().max(1e-300);
        let converged = current.is_finite() && free.map(cosine).all(|c| c < 1e-4 || current < 1e-24);
        Descent { p, chi2: current, converged, at_bound }
    }

    /// A and C (the linear parameters) by least squares at fixed B, D, E: the best start at a node.
    fn linear(&self, b: Real, d: Real, e: Real) -> Option<[Real; 5]> {
        let basis =
            |q: &SweepPoint| -> [Real; 2] { [q.mu_w / (b + q.mu_g), if self.gaussian { exp(-d * (q.mu_w - e).powi(2)) } else { 0.0 }] };
        let n = if self.gaussian { 2 } else { 1 };
        let mut a = vec![vec![0.0; n]; n];
        let mut r = vec![0.0; n];
        for (q, w) in self.points.iter().zip(&self.w) {
            let f = basis(q);
            for i in 0..n {
                r[i] += w * f[i] * q.f_star;
                for j in 0..n {
                    a[i][j] += w * f[i] * f[j];
                }
            }
        }
        let x = solve(a, r)?;
        Some([x[0], b, if self.gaussian { x[1] } else { 0.0 }, if self.gaussian { d } else { 0.0 }, if self.gaussian { e } else { 0.0 }])
    }
}

/// The log-spaced values from lo to hi, n of them.
fn log_grid(lo: Real, hi: Real, n: usize) -> Vec<Real> {
    (0..n).map(|i| lo * pow(hi / lo, i as Real / (n - 1) as Real)).collect()
}

/// How many of a grid's best nodes each start a descent.
pub const STARTS: usize = 8;

/// Fits the law to `points` (with `gaussian`, all five parameters; without, A and B): bounded LM
/// from the [`STARTS`] best nodes of a grid over B (and D, E), the best minimum kept. An error
/// says why the sweep does not determine the law (too few points; B run to its bound, when F*
/// does not fall with μ_g; a singular covariance).
pub fn fit_law(points: &[SweepPoint], gaussian: bool) -> Result<LawFit> {
    let m = if gaussian { 5 } else { 2 };
    if points.len() <= m {
        return Err(Error::Scene(format!("{} sweep points cannot fit {m} parameters: at least {} are needed", points.len(), m + 1)));
    }
    // A μ_w/(B + μ_g) along one μ_g is one slope: A and B are then one number, not two.
    let n_g = distinct(points.iter().map(|q| q.mu_g)).len();
    if n_g < 2 {
        return Err(Error::Scene(format!("{n_g} value of μ_g cannot determine A and B apart: the law needs at least 2")));
    }
    let weighted = weights(points);
    let w = weighted.clone().unwrap_or_else(|| vec![1.0; points.len()]);
    let (lo, hi) = bounds(points);
    let problem = Problem { points, w, m, gaussian, lo, hi };
    let (d_grid, e_grid) =
        if gaussian { (log_grid(lo[3].max(0.1), hi[3], 6), distinct(points.iter().map(|q| q.mu_w))) } else { (vec![0.0], vec![0.0]) };
    let mut nodes: Vec<(Real, [Real; 5])> = Vec::new();
    for &b in &log_grid(lo[1].max(1e-3 * hi[1] / 1e3), hi[1], 13) {
        for &d in &d_grid {
            for &e in &e_grid {
                if let Some(p) = problem.linear(b, d, e) {
                    nodes.push((problem.chi2(&p), p));
                }
            }
        }
    }
    nodes.sort_by(|a, b| a.0.total_cmp(&b.0));
    let descents: Vec<Descent> = nodes.iter().take(STARTS).map(|n| problem.descend(n.1)).collect();
    let best = descents
        .iter()
        .min_by(|a, b| a.chi2.total_cmp(&b.chi2))
        .ok_or_else(|| Error::Scene("no start of the fit could be evaluated".into()))?;
    let agreeing = descents.iter().filter(|d| d.chi2 <= best.chi2 * (1.0 + 1e-6) + 1e-300).count();
    let p = best.p;
    if best.at_bound.contains(&"B") && (p[1] - hi[1]).abs() <= 1e-9 * hi[1] {
        return Err(Error::Scene(format!(
            "the sweep does not determine A and B apart (B ran to its bound {:.3e} = 1000 × the largest μ_g: F* does not fall with μ_g as A μ_w/(B + μ_g) needs; A/B = {:.4})",
            p[1],
            p[0] / p[1]
        )));
    }
    let (jtj, _) = problem.normal(&p);
    let dof = points.len() - m;
    let s2 = best.chi2 / dof as Real;
    let mut errors = [0.0; 5];
    for (k, e) in errors.iter_mut().enumerate().take(m) {
        let mut unit = vec![0.0; m];
        unit[k] = 1.0;
        let col = solve(jtj.clone(), unit)
            .ok_or_else(|| Error::Scene("the sweep does not determine the law's parameters (singular fit)".into()))?;
        *e = (col[k] * s2).sqrt();
        if !e.is_finite() {
            return Err(Error::Scene(format!("the sweep does not determine {} (fitted {:.3e}, its error not finite)", NAMES[k], p[k])));
        }
    }
    let rms = (points.iter().map(|q| (q.f_star - law(&p, q.mu_w, q.mu_g, gaussian)).powi(2)).sum::<Real>() / points.len() as Real).sqrt();
    let p_value = weighted.map(|_| ChiSquared::new(dof as Real).map_or(Real::NAN, |c| c.sf(best.chi2)));
    Ok(LawFit {
        params: p,
        errors,
        bootstrap: [Real::NAN; 5],
        gaussian,
        chi2: best.chi2,
        rms,
        dof,
        p_value,
        converged: best.converged,
        at_bound: best.at_bound.clone(),
        starts: descents.len(),
        starts_agreeing: agreeing,
    })
}

/// Fills `fit.bootstrap`: the standard deviation of each parameter over `resamples` refits, each
/// to the points' means over beds drawn with replacement (a point's beds' deviations from their
/// mean scaled by √(n/(n − 1)), so a resampled mean varies as s²/n, not (n − 1)/n of it; a point
/// of one bed drawn from a normal of its own error). The weights stay the points' own. A resample
/// whose fit fails or runs to a bound counts as failed; with fewer than half fitted, the
/// bootstrap is left NaN. Returns the fraction that fitted. Seeded: the same sweep, the same
/// errors.
pub fn bootstrap(fit: &mut LawFit, points: &[PointBeds], resamples: usize, seed: u64) -> Real {
    let mut rng = Rng::new(seed);
    let mut sums = [0.0; 5];
    let mut squares = [0.0; 5];
    let mut good = 0usize;
    let base: Vec<SweepPoint> = points.iter().map(|p| p.point).collect();
    let (lo, hi) = bounds(&base);
    let w = weights(&base).unwrap_or_else(|| vec![1.0; base.len()]);
    let m = if fit.gaussian { 5 } else { 2 };
    for _ in 0..resamples {
        let drawn: Vec<SweepPoint> = points
            .iter()
            .map(|p| {
                let n = p.beds.len();
                let f_star = if n >= 2 {
                    let mean = p.beds.iter().sum::<Real>() / n as Real;
                    let scale = (n as Real / (n as Real - 1.0)).sqrt();
                    let draw: Real = (0..n).map(|_| p.beds[(rng.next_u64() % n as u64) as usize]).sum::<Real>() / n as Real;
                    mean + scale * (draw - mean)
                } else {
                    let (u1, u2) = (rng.uniform().max(1e-300), rng.uniform());
                    p.point.f_star + p.point.f_star_err * (-2.0 * ln(u1)).sqrt() * cos(2.0 * std::f64::consts::PI * u2)
                };
                SweepPoint { f_star, ..p.point }
            })
            .collect();
        let problem = Problem { points: &drawn, w: w.clone(), m, gaussian: fit.gaussian, lo, hi };
        let d = problem.descend(fit.params);
        if d.converged && d.at_bound.is_empty() {
            good += 1;
            for k in 0..m {
                sums[k] += d.p[k];
                squares[k] += d.p[k] * d.p[k];
            }
        }
    }
    if good * 2 >= resamples && good > 1 {
        for k in 0..m {
            let mean = sums[k] / good as Real;
            fit.bootstrap[k] = ((squares[k] / good as Real - mean * mean).max(0.0) * good as Real / (good - 1) as Real).sqrt();
        }
    }
    good as Real / resamples.max(1) as Real
}

/// The test of the Gaussian term: the F statistic of its three added parameters and its p-value
/// for F(3, dof), or why the sweep cannot test it.
#[derive(Clone, Debug, PartialEq)]
pub struct GaussianTest {
    /// ((χ²₂ − χ²₅)/3) / (χ²₅/dof₅).
    pub f: Real,
    /// P(F(3, dof₅) ≥ f): small when the term explains more than noise would.
    pub p_value: Real,
    /// `Ok` when the term is identifiable and so the test means something; else why not.
    pub identifiable: std::result::Result<(), String>,
}

/// How many distinct μ_w the Gaussian term needs: along one μ_g the law is A' μ_w + C exp(−D (μ_w
/// − E)²), four parameters in μ_w, so five values leave one degree of freedom to test them.
pub const GAUSSIAN_MIN_MU_W: usize = 5;

/// Tests the Gaussian term: `with` against `without`, both fitted to `points`.
pub fn gaussian_test(points: &[SweepPoint], without: &LawFit, with: &LawFit) -> GaussianTest {
    let f = ((without.chi2 - with.chi2) / 3.0) / (with.chi2 / with.dof as Real);
    let p_value = FisherSnedecor::new(3.0, with.dof as Real).map_or(Real::NAN, |d| d.sf(f.max(0.0)));
    let n_w = distinct(points.iter().map(|q| q.mu_w)).len();
    let (c, sc) = (with.params[2], if with.bootstrap[2].is_finite() { with.bootstrap[2].max(with.errors[2]) } else { with.errors[2] });
    let identifiable = if n_w < GAUSSIAN_MIN_MU_W {
        Err(format!(
            "{n_w} values of μ_w cannot constrain the Gaussian term (C, D, E besides A μ_w/(B + μ_g)): it needs {GAUSSIAN_MIN_MU_W}"
        ))
    } else if !with.converged {
        Err("the fit with the Gaussian term did not converge".into())
    } else if !with.at_bound.is_empty() {
        Err(format!(
            "the fit with the Gaussian term holds {} at a bound: the data push it past where it means something",
            with.at_bound.join(", ")
        ))
    } else if c.abs() < 2.0 * sc {
        Err(format!("C = {c:.3} ± {sc:.3} is consistent with 0, where D and E are undefined"))
    } else {
        Ok(())
    };
    GaussianTest { f, p_value, identifiable }
}

/// A law other than the course's, for the comparison a referee asks for: its formula, its
/// parameters' names, the function F*(p, μ_w, μ_g) and where its descents start.
#[derive(Clone, Copy, Debug)]
pub struct Model {
    /// The formula, as written in fit.json.
    pub law: &'static str,
    /// The parameters' names.
    pub names: &'static [&'static str],
    /// F*(p, μ_w, μ_g).
    pub f: fn(&[Real], Real, Real) -> Real,
    /// Starting points of the descents (each as long as `names`).
    pub starts: &'static [&'static [Real]],
}

/// The laws a sweep's F* is also compared with, from the fewest parameters up: F* ∝ μ_w alone;
/// linear in μ_w; the course's first term with μ_g's part turned over (rising and saturating
/// in μ_g, as the study's map does); and linear in μ_w times a saturation in μ_g.
pub const ALTERNATIVES: [Model; 4] = [
    Model { law: "F* = a mu_w", names: &["a"], f: |p, w, _| p[0] * w, starts: &[&[1.0]] },
    Model { law: "F* = a + b mu_w", names: &["a", "b"], f: |p, w, _| p[0] + p[1] * w, starts: &[&[0.0, 1.0]] },
    Model {
        law: "F* = a mu_w mu_g/(b + mu_g)",
        names: &["a", "b"],
        f: |p, w, g| p[0] * w * g / (p[1] + g),
        starts: &[&[4.0, 0.1], &[4.0, 0.5], &[8.0, 2.0]],
    },
    Model {
        law: "F* = (a + b mu_w)(1 - exp(-mu_g/c))",
        names: &["a", "b", "c"],
        f: |p, w, g| (p[0] + p[1] * w) * (1.0 - exp(-g / p[2])),
        starts: &[&[0.5, 2.0, 0.1], &[0.0, 4.0, 0.3], &[1.0, 1.0, 0.05]],
    },
];

/// A model fitted to a sweep, with each point's normalised residual.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelFit {
    /// The formula.
    pub law: &'static str,
    /// The parameters' names, values and standard errors (covariance scaled by χ²/dof).
    pub names: &'static [&'static str],
    pub params: Vec<Real>,
    pub errors: Vec<Real>,
    /// Weighted residual sum of squares, degrees of freedom and P(χ²(dof) ≥ χ²).
    pub chi2: Real,
    pub dof: usize,
    pub p_value: Option<Real>,
    /// The descent ended where χ²'s gradient vanishes (as [`LawFit::converged`]).
    pub converged: bool,
    /// (F* − law)/err at each point, in the points' order.
    pub residuals: Vec<Real>,
}

/// Fits `model` to `points` by weighted least squares (Levenberg–Marquardt, unbounded, the
/// Jacobian by central differences) from each of its starts, keeping the best minimum.
pub fn fit_model(points: &[SweepPoint], model: &Model) -> Result<ModelFit> {
    let m = model.names.len();
    if points.len() <= m {
        return Err(Error::Scene(format!("{} sweep points cannot fit {m} parameters of {}", points.len(), model.law)));
    }
    let weighted = weights(points);
    let w = weighted.clone().unwrap_or_else(|| vec![1.0; points.len()]);
    let f = model.f;
    let chi2 = |p: &[Real]| -> Real { points.iter().zip(&w).map(|(q, w)| w * (q.f_star - f(p, q.mu_w, q.mu_g)).powi(2)).sum() };
    let normal = |p: &[Real]| -> (Vec<Vec<Real>>, Vec<Real>) {
        let (mut jtj, mut jtr) = (vec![vec![0.0; m]; m], vec![0.0; m]);
        for (q, w) in points.iter().zip(&w) {
            let row: Vec<Real> = (0..m)
                .map(|k| {
                    let h = 1e-7 * p[k].abs().max(1e-4);
                    let (mut a, mut b) = (p.to_vec(), p.to_vec());
                    a[k] += h;
                    b[k] -= h;
                    (f(&a, q.mu_w, q.mu_g) - f(&b, q.mu_w, q.mu_g)) / (2.0 * h)
                })
                .collect();
            let r = q.f_star - f(p, q.mu_w, q.mu_g);
            for a in 0..m {
                jtr[a] += w * row[a] * r;
                for b in 0..m {
                    jtj[a][b] += w * row[a] * row[b];
                }
            }
        }
        (jtj, jtr)
    };
    let descend = |p0: &[Real]| -> (Vec<Real>, Real) {
        let (mut p, mut lambda) = (p0.to_vec(), 1e-3);
        let mut current = chi2(&p);
        for _ in 0..2000 {
            let (jtj, jtr) = normal(&p);
            let mut a = jtj.clone();
            for k in 0..m {
                a[k][k] = jtj[k][k] * (1.0 + lambda) + 1e-300;
            }
            let Some(step) = solve(a, jtr) else { break };
            let trial: Vec<Real> = p.iter().zip(&step).map(|(x, d)| x + d).collect();
            let next = chi2(&trial);
            if next.is_finite() && next < current {
                let gain = current - next;
                (p, current) = (trial, next);
                lambda = (lambda / 3.0).max(1e-12);
                if gain <= 1e-15 * current.max(1e-300) {
                    break;
                }
            } else {
                lambda *= 4.0;
                if lambda > 1e14 {
                    break;
                }
            }
        }
        (p, current)
    };
    let (p, best) = model
        .starts
        .iter()
        .map(|s| descend(s))
        .filter(|(_, c)| c.is_finite())
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .ok_or_else(|| Error::Scene(format!("no start of {} could be evaluated", model.law)))?;
    let (jtj, jtr) = normal(&p);
    let converged = (0..m).all(|k| jtr[k].abs() / (jtj[k][k] * best).sqrt().max(1e-300) < 1e-4 || best < 1e-24);
    let dof = points.len() - m;
    let s2 = best / dof as Real;
    let mut errors = Vec::with_capacity(m);
    for k in 0..m {
        let mut unit = vec![0.0; m];
        unit[k] = 1.0;
        let col =
            solve(jtj.clone(), unit).ok_or_else(|| Error::Scene(format!("the sweep does not determine {} (singular fit)", model.law)))?;
        errors.push((col[k] * s2).sqrt());
    }
    let residuals =
        points.iter().map(|q| (q.f_star - f(&p, q.mu_w, q.mu_g)) / if weighted.is_some() { q.f_star_err } else { 1.0 }).collect();
    let p_value = weighted.map(|_| ChiSquared::new(dof as Real).map_or(Real::NAN, |c| c.sf(best)));
    Ok(ModelFit { law: model.law, names: model.names, params: p, errors, chi2: best, dof, p_value, converged, residuals })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Normal deviate by Box–Muller.
    fn normal(rng: &mut Rng) -> Real {
        let (u1, u2) = (rng.uniform().max(1e-300), rng.uniform());
        (-2.0 * ln(u1)).sqrt() * cos(2.0 * std::f64::consts::PI * u2)
    }

    /// A 5 × 5 sweep of 3 beds per point, each bed F* = law(truth) + offset with noise of 4 % of
    /// it and 0.01 (F* = 0 at μ_w = 0 without the Gaussian).
    fn synthetic(truth: [Real; 5], gaussian: bool, offset: Real, seed: u64) -> Vec<PointBeds> {
        let mut rng = Rng::new(seed);
        let mut out = Vec::new();
        for &mu_w in &[0.0, 0.25, 0.5, 0.75, 1.0] {
            for &mu_g in &[0.1, 0.3, 0.5, 0.7, 1.0] {
                let f = law(&truth, mu_w, mu_g, gaussian) + offset;
                let sd = 0.04 * f + 0.01;
                let beds: Vec<Real> = (0..3).map(|_| f + sd * normal(&mut rng)).collect();
                let mean = beds.iter().sum::<Real>() / 3.0;
                out.push(PointBeds { point: SweepPoint { mu_w, mu_g, f_star: mean, f_star_err: sd / 3f64.sqrt() }, beds });
            }
        }
        out
    }

    /// Another law fitted by `fit_model`: synthetic F* = (a + b μ_w)(1 − exp(−μ_g/c)) with 4 %
    /// noise on 3 beds a point; each parameter is recovered within three of its errors, the
    /// normalised residuals have a standard deviation near 1, and the course's law without its
    /// Gaussian, whose F* falls with μ_g, is refused on these data (B runs to its bound).
    #[test]
    fn another_law_is_fitted_with_its_residuals() {
        let model = Model {
            law: "(a + b mu_w)(1 - exp(-mu_g/c))",
            names: &["a", "b", "c"],
            f: |p, w, g| (p[0] + p[1] * w) * (1.0 - exp(-g / p[2])),
            starts: &[&[1.0, 1.0, 0.1], &[0.5, 3.0, 0.5]],
        };
        let truth = [0.6, 2.5, 0.2];
        let mut rng = Rng::new(5);
        let mut sweep = Vec::new();
        for &mu_w in &[0.25, 0.5, 0.75, 1.0] {
            for &mu_g in &[0.1, 0.25, 0.5, 0.75, 1.0] {
                let f = (model.f)(&truth, mu_w, mu_g);
                let sd = 0.04 * f;
                let mean = (0..3).map(|_| f + sd * normal(&mut rng)).sum::<Real>() / 3.0;
                sweep.push(SweepPoint { mu_w, mu_g, f_star: mean, f_star_err: sd / 3f64.sqrt() });
            }
        }
        let fit = fit_model(&sweep, &model).unwrap();
        assert!(fit.converged && fit.dof == 17, "{fit:?}");
        for k in 0..3 {
            assert!(
                (fit.params[k] - truth[k]).abs() < 3.0 * fit.errors[k],
                "{}: {:.4} ± {:.4}, truth {}",
                fit.names[k],
                fit.params[k],
                fit.errors[k],
                truth[k]
            );
        }
        let sd = (fit.residuals.iter().map(|r| r * r).sum::<Real>() / fit.residuals.len() as Real).sqrt();
        assert!((0.6..1.5).contains(&sd), "residuals' rms {sd:.3}");
        assert!(fit_law(&sweep, false).is_err(), "F* rises with μ_g: the course's A μ_w/(B + μ_g) is not determined");
    }

    /// The p-values are the distributions' own: the 95 % points of χ²(10) (18.307) and F(3, 10)
    /// (3.708) and the 99 % point of F(3, 20) (4.938), from the standard tables, give 0.05 and
    /// 0.01 within 1e-3.
    #[test]
    fn the_p_values_are_the_distributions_quantiles() {
        assert!((ChiSquared::new(10.0).unwrap().sf(18.307) - 0.05).abs() < 1e-3);
        assert!((FisherSnedecor::new(3.0, 10.0).unwrap().sf(3.708) - 0.05).abs() < 1e-3);
        assert!((FisherSnedecor::new(3.0, 20.0).unwrap().sf(4.938) - 0.01).abs() < 1e-3);
    }

    /// Synthetic F* from known A…E, 3 beds per point with 4 % noise: the fit recovers each
    /// parameter within three of its errors, at least two starts reach the same minimum, the
    /// bootstrap and covariance errors agree within a factor 2, χ²'s p-value is not small, and
    /// the Gaussian term is identifiable and supported (p < 1e-3), while the law without it is
    /// rejected (p < 1e-3).
    #[test]
    fn the_fit_recovers_known_parameters_with_bootstrap_errors() {
        let truth = [2.0, 0.3, 0.8, 12.0, 0.45];
        let points = synthetic(truth, true, 0.0, 11);
        let sweep: Vec<SweepPoint> = points.iter().map(|p| p.point).collect();
        let mut with = fit_law(&sweep, true).unwrap();
        assert!(with.converged && with.at_bound.is_empty(), "{with:?}");
        assert!(with.starts_agreeing >= 2, "{with:?}");
        let fitted = bootstrap(&mut with, &points, 200, 1);
        assert!(fitted > 0.9, "{fitted}");
        for k in 0..5 {
            let (p, e, b) = (with.params[k], with.errors[k], with.bootstrap[k]);
            assert!(b > 0.0 && b.is_finite(), "{}: bootstrap {b}", NAMES[k]);
            assert!((p - truth[k]).abs() < 3.0 * b.max(e), "{}: {p:.4} ± {b:.4} vs {}", NAMES[k], truth[k]);
            assert!(b / e > 0.5 && b / e < 2.0, "{}: bootstrap {b:.4} vs covariance {e:.4}", NAMES[k]);
        }
        assert!(with.p_value.unwrap() > 0.01, "{with:?}");
        let without = fit_law(&sweep, false).unwrap();
        let t = gaussian_test(&sweep, &without, &with);
        assert!(t.identifiable.is_ok() && t.p_value < 1e-3, "{t:?}");
        assert!(without.p_value.unwrap() < 1e-3, "the law without its Gaussian misses it: {without:?}");
    }

    /// A law the data do not follow is rejected by its p-value: F* with a constant 0.5 added
    /// (8–30 % of F*, 3–10 × the points' errors) gives p < 1e-3 for the law without the
    /// Gaussian, which has no constant to absorb it.
    #[test]
    fn a_law_the_data_do_not_follow_has_a_small_p_value() {
        let points = synthetic([2.0, 0.3, 0.0, 0.0, 0.0], false, 0.5, 3);
        let sweep: Vec<SweepPoint> = points.iter().map(|p| p.point).collect();
        let without = fit_law(&sweep, false).unwrap();
        assert!(without.p_value.unwrap() < 1e-3, "{without:?}");
    }

    /// With C = 0 in the truth the Gaussian is flagged as not identifiable (C consistent with 0
    /// or D, E at a bound); with three values of μ_w it is flagged whatever C is.
    #[test]
    fn an_unidentifiable_gaussian_is_flagged() {
        let points = synthetic([2.0, 0.3, 0.0, 0.0, 0.0], false, 0.0, 7);
        let sweep: Vec<SweepPoint> = points.iter().map(|p| p.point).collect();
        let without = fit_law(&sweep, false).unwrap();
        let mut with = fit_law(&sweep, true).unwrap();
        bootstrap(&mut with, &points, 100, 2);
        let t = gaussian_test(&sweep, &without, &with);
        assert!(t.identifiable.is_err(), "{t:?} {with:?}");
        assert!(without.p_value.unwrap() > 0.01, "the law without its Gaussian is the truth here: {without:?}");
        let three: Vec<SweepPoint> = synthetic([2.0, 0.3, 0.8, 12.0, 0.45], true, 0.0, 9)
            .iter()
            .map(|p| p.point)
            .filter(|p| [0.0, 0.5, 1.0].contains(&p.mu_w))
            .collect();
        let (without, with) = (fit_law(&three, false).unwrap(), fit_law(&three, true));
        if let Ok(with) = with {
            let t = gaussian_test(&three, &without, &with);
            assert!(t.identifiable.as_ref().is_err_and(|why| why.contains("3 values of μ_w")), "{t:?}");
        }
    }

    /// F* that rises with μ_g (no fall for A μ_w/(B + μ_g) to fit) runs B to its bound, which is
    /// reported as A and B not determined apart, not as numbers; so is a sweep of one μ_g.
    #[test]
    fn a_law_the_points_leave_free_is_reported_undetermined() {
        let points: Vec<SweepPoint> = [(0.2, 0.2, 1.0), (0.2, 0.6, 1.05), (0.6, 0.2, 3.0), (0.6, 0.6, 3.1), (0.4, 0.4, 2.05)]
            .iter()
            .map(|&(mu_w, mu_g, f_star)| SweepPoint { mu_w, mu_g, f_star, f_star_err: 0.05 })
            .collect();
        let why = fit_law(&points, false).unwrap_err().to_string();
        assert!(why.contains("does not determine A and B apart"), "{why}");
        let one: Vec<SweepPoint> = points.iter().map(|p| SweepPoint { mu_g: 0.5, ..*p }).collect();
        let why = fit_law(&one, false).unwrap_err().to_string();
        assert!(why.contains("1 value of μ_g"), "{why}");
    }
}
