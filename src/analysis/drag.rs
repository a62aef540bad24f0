//! The drag on an intruder: the mean force over the steady window of a run with its error, and the
//! course's law of the normalised drag F* = F/(σ0 D W) against the wall and grain frictions,
//!
//! F*(μ_w, μ_g) = A μ_w/(B + μ_g) + C exp(−D (μ_w − E)²),
//!
//! whose fit to a sweep is [`super::fit`]'s.

use crate::error::{Error, Result};
use crate::math::{Real, Vec3, exp};

/// One sample of the force the grains exert on the intruder.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ForceSample {
    /// Simulated time (s).
    pub time: Real,
    /// The intruder's x (m).
    pub x: Real,
    /// Force of the grains on it (N).
    pub force: Vec3,
    /// Torque about its axis, z (N·m).
    pub torque: Real,
    /// The forces of the grains on the container at the same step, where known (a LAMMPS
    /// import has only the intruder's).
    pub walls: Option<WallForces>,
}

/// The forces of the grains on the container's walls at one step (N), grouped as the drag meets
/// them: the end walls across its path, the side walls along it, the floor.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WallForces {
    /// On the end walls x = 0 and x = L together.
    pub ends: Vec3,
    /// On the side walls z = 0 and z = W together (their friction along x and y).
    pub sides: Vec3,
    /// On the floor.
    pub floor: Vec3,
}

/// Where the drag goes, over the steady window: the grains' momentum balance along the drag. The
/// intruder pushes the grains with F along its motion; at steady state they pass it on to the
/// container, so `ends + sides + floor` ≈ F (the bed's own momentum changes average out). The
/// side walls can carry it only by friction, the same friction that holds the bed's weight up in
/// Janssen's screening, so the floor's share of the vertical load tells how much of that
/// screening the drag took away.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DragBudget {
    /// Mean force of the grains on the end walls along the motion (N).
    pub ends: Real,
    /// On the side walls, by friction (N).
    pub sides: Real,
    /// On the floor, by friction (N).
    pub floor: Real,
    /// The floor's share of the vertical load on the container over the window:
    /// floor / (floor + side walls + end walls), their downward forces.
    pub floor_share: Real,
}

/// The drag over the steady window of a run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DragMeasurement {
    /// Mean drag F (N): the force against the motion, −F_x sign(v).
    pub drag: Real,
    /// Its standard error (N), from the blocking analysis ([`blocked_mean`]): the run's own
    /// error, not the scatter between beds.
    pub drag_stderr: Real,
    /// Mean lift F_y (N), upwards positive.
    pub lift: Real,
    /// Its standard error (N).
    pub lift_stderr: Real,
    /// Mean torque about the axis (N·m).
    pub torque: Real,
    /// Its standard error (N·m), by blocking.
    pub torque_stderr: Real,
    /// The peak drag at the start of motion (N) and the travel it is reached at (m): the largest
    /// mean of the drag over [`PEAK_SMOOTHING`] of the diameter of travel within the first
    /// diameter (the part the window leaves out); `None` with too few samples there.
    pub peak: Option<(Real, Real)>,
    /// Samples in the window.
    pub samples: usize,
    /// Blocks of the error estimate, at the level the blocking analysis chose.
    pub blocks: usize,
    /// Samples a block at that level.
    pub block: usize,
    /// Whether the blocking analysis found its plateau (else `drag_stderr` is a lower bound).
    pub plateau: bool,
    /// The mean drag over the first and the second half of the window (N), and the standard
    /// error of their difference (N): see [`DragMeasurement::steady`].
    pub halves: (Real, Real, Real),
    /// The window's travel, from and to (m).
    pub window: (Real, Real),
    /// Where the drag goes, when every sample in the window has the walls' forces.
    pub budget: Option<DragBudget>,
}

/// The mean of a correlated series and its standard error by blocking (Flyvbjerg & Petersen
/// 1989, J. Chem. Phys. 91, 461): the series is averaged in pairs, level after level, and each
/// level's naive error σ_k = √(c0/(n_k − 1)) (c0 the level's variance over n_k) grows with the
/// block length until the blocks are longer than the correlation, where it plateaus. The block
/// is chosen by the rule B³ > 2 N (σ_k/σ_0)⁴ (B = 2^k samples a block, N samples; Lee,
/// Drummond & Needs 2011, Phys. Rev. E 83, 066706, as pyblock applies it): the first level whose
/// blocks are long against the correlation time (σ_k/σ_0)² the level itself measures.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Blocked {
    /// The mean.
    pub mean: Real,
    /// Its standard error at the chosen level (at the last level with `MIN_BLOCKS` blocks when
    /// the rule is met at none).
    pub stderr: Real,
    /// Samples a block at that level (2^k).
    pub block: usize,
    /// Blocks at that level.
    pub blocks: usize,
    /// Whether the rule was met with at least `MIN_BLOCKS` blocks left: if not, the error is a
    /// lower bound (the series is too short for its correlation).
    pub plateau: bool,
}

/// Fewest blocks a level may have to give an error.
pub const MIN_BLOCKS: usize = 4;

/// The blocking analysis of `values` (see [`Blocked`]).
pub fn blocked_mean(values: &[Real]) -> Blocked {
    let n = values.len();
    let mean = values.iter().sum::<Real>() / n.max(1) as Real;
    if n < MIN_BLOCKS {
        return Blocked { mean, stderr: Real::NAN, block: 1, blocks: n, plateau: false };
    }
    let mut level: Vec<Real> = values.to_vec();
    let (mut block, mut sigma0) = (1usize, Real::NAN);
    let mut last = Blocked { mean, stderr: Real::NAN, block: 1, blocks: n, plateau: false };
    while level.len() >= MIN_BLOCKS {
        let m = level.len();
        let mu = level.iter().sum::<Real>() / m as Real;
        let c0 = level.iter().map(|x| (x - mu) * (x - mu)).sum::<Real>() / m as Real;
        let sigma = (c0 / (m - 1) as Real).sqrt();
        if block == 1 {
            sigma0 = sigma;
        }
        last = Blocked { mean, stderr: sigma, block, blocks: m, plateau: false };
        let ratio = if sigma0 > 0.0 { sigma / sigma0 } else { 1.0 };
        if (block as Real).powi(3) > 2.0 * n as Real * ratio.powi(4) {
            return Blocked { plateau: true, ..last };
        }
        level = level.chunks_exact(2).map(|p| 0.5 * (p[0] + p[1])).collect();
        block *= 2;
    }
    last
}

/// The travel the peak drag is averaged over, as a fraction of the intruder's diameter: long
/// enough to leave out single contacts' spikes, short against the first diameter's rise.
pub const PEAK_SMOOTHING: Real = 0.05;

/// The largest mean of `drag` (samples along with their travel, in order) over a travel of
/// `span`, and the travel at its middle; `None` with fewer than two spans of samples.
fn peak_of(points: &[(Real, Real)], span: Real) -> Option<(Real, Real)> {
    let (first, last) = (points.first()?.0, points.last()?.0);
    if last - first < 2.0 * span {
        return None;
    }
    let mut best: Option<(Real, Real)> = None;
    let (mut lo, mut sum) = (0usize, 0.0);
    for (hi, &(t, f)) in points.iter().enumerate() {
        sum += f;
        while t - points[lo].0 > span {
            sum -= points[lo].1;
            lo += 1;
        }
        if t - first >= span {
            let mean = sum / (hi + 1 - lo) as Real;
            if best.is_none_or(|b| mean > b.0) {
                best = Some((mean, 0.5 * (t + points[lo].0)));
            }
        }
    }
    best
}

/// The drag of `samples` over the steady window: from one `diameter` of travel from `start` to
/// the end of the `distance` travelled.
pub fn measure(samples: &[ForceSample], start: Real, diameter: Real, distance: Real) -> Result<DragMeasurement> {
    let dir = samples.last().map_or(1.0, |s| (s.x - start).signum());
    let window: Vec<&ForceSample> = samples.iter().filter(|s| (s.x - start).abs() >= diameter).collect();
    if window.len() < 4 * MIN_BLOCKS {
        return Err(Error::Scene(format!(
            "{} force samples after the first diameter of travel: at least {} are needed (drag further, or sample more often)",
            window.len(),
            4 * MIN_BLOCKS
        )));
    }
    let drag: Vec<Real> = window.iter().map(|s| -s.force.x * dir).collect();
    let lift: Vec<Real> = window.iter().map(|s| s.force.y).collect();
    let half = drag.len() / 2;
    let (first, second) = (blocked_mean(&drag[..half]), blocked_mean(&drag[half..]));
    let halves = (first.mean, second.mean, first.stderr.hypot(second.stderr));
    let blocked = blocked_mean(&drag);
    let (drag, drag_stderr) = (blocked.mean, blocked.stderr);
    let lifted = blocked_mean(&lift);
    let (lift, lift_stderr) = (lifted.mean, lifted.stderr);
    let torque: Vec<Real> = window.iter().map(|s| s.torque).collect();
    let turned = blocked_mean(&torque);
    let (torque, torque_stderr) = (turned.mean, turned.stderr);
    let early: Vec<(Real, Real)> =
        samples.iter().filter(|s| (s.x - start).abs() < diameter).map(|s| ((s.x - start).abs(), -s.force.x * dir)).collect();
    let peak = peak_of(&early, PEAK_SMOOTHING * diameter);
    let budget = window.iter().all(|s| s.walls.is_some()).then(|| {
        let n = window.len() as Real;
        let mean = |f: fn(&WallForces) -> Real| window.iter().filter_map(|s| s.walls.as_ref()).map(f).sum::<Real>() / n;
        let (ends, sides, floor) = (mean(|w| w.ends.y), mean(|w| w.sides.y), mean(|w| w.floor.y));
        DragBudget {
            ends: dir * mean(|w| w.ends.x),
            sides: dir * mean(|w| w.sides.x),
            floor: dir * mean(|w| w.floor.x),
            floor_share: floor / (floor + sides + ends),
        }
    });
    Ok(DragMeasurement {
        drag,
        drag_stderr,
        lift,
        lift_stderr,
        torque,
        torque_stderr,
        peak,
        samples: window.len(),
        blocks: blocked.blocks,
        block: blocked.block,
        plateau: blocked.plateau,
        halves,
        window: (diameter, distance),
        budget,
    })
}

impl DragMeasurement {
    /// Whether the window's force is steady: its two halves' means differ by less than three
    /// standard errors of the difference (each half's error from its blocking analysis). A force still
    /// rising or falling has no steady mean, whatever its error says.
    pub fn steady(&self) -> bool {
        let (a, b, e) = self.halves;
        (b - a).abs() < 3.0 * e
    }
}

/// One point of a sweep: the frictions and the measured F* with its error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SweepPoint {
    /// Wall friction μ_w.
    pub mu_w: Real,
    /// Grain friction μ_g.
    pub mu_g: Real,
    /// The measured F*.
    pub f_star: Real,
    /// Its standard error (weights the fit; 0 or NaN counts as equal weights).
    pub f_star_err: Real,
}

/// The course's law with parameters p = (A, B, C, D, E); `gaussian` false drops its second term.
pub fn law(p: &[Real; 5], mu_w: Real, mu_g: Real, gaussian: bool) -> Real {
    let first = p[0] * mu_w / (p[1] + mu_g);
    if gaussian { first + p[2] * exp(-p[3] * (mu_w - p[4]) * (mu_w - p[4])) } else { first }
}

/// The points of a sweep's `sweep.csv` (its `mu_w`, `mu_g`, `F_star` and `F_star_err` columns;
/// rows without an F* are left out).
pub fn read_sweep_points(csv: &str) -> Vec<SweepPoint> {
    let mut lines = csv.lines();
    let header = super::tables::split_csv_line(lines.next().unwrap_or(""));
    let col = |name: &str| header.iter().position(|h| *h == name);
    let (Some(w), Some(g), Some(f), e) = (col("mu_w"), col("mu_g"), col("F_star"), col("F_star_err")) else { return Vec::new() };
    lines
        .filter_map(|l| {
            let c = super::tables::split_csv_line(l);
            let num = |k: usize| c.get(k).and_then(|x| x.parse::<Real>().ok());
            Some(SweepPoint { mu_w: num(w)?, mu_g: num(g)?, f_star: num(f)?, f_star_err: e.and_then(num).unwrap_or(Real::NAN) })
        })
        .collect()
}

/// The law of a sweep's `fit.csv`: the parameters A…E of the full law if it was fitted, else of
/// the law without its Gaussian term (C = D = E = 0), with whether the Gaussian is in; `None`
/// when neither was determined.
pub fn read_law_csv(csv: &str) -> Option<([Real; 5], bool)> {
    for (model, k) in [("with_gaussian", 5), ("without_gaussian", 2)] {
        let mut p = [0.0; 5];
        let mut found = 0;
        for l in csv.lines().skip(1) {
            let c = super::tables::split_csv_line(l);
            if c.len() >= 3 && c[0] == model {
                if let (Some(i), Ok(v)) = (["A", "B", "C", "D", "E"].iter().position(|n| *n == c[1]), c[2].parse::<Real>()) {
                    p[i] = v;
                    found += 1;
                }
            }
        }
        if found == k {
            return Some((p, k == 5));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    /// A force that fluctuates about a constant is steady; one that climbs through the window
    /// (0.05 to 0.11 N, as a run whose running mean still rises) is not, though its mean has
    /// a small error.
    #[test]
    fn a_climbing_force_is_not_steady() {
        let sample = |k: usize, f: f64| ForceSample {
            time: k as f64 * 1e-4,
            x: k as f64 * 1e-5,
            force: crate::math::Vec3::new(-f, 0.0, 0.0),
            torque: 0.0,
            walls: None,
        };
        let noise = |k: usize| 0.01 * (((k * 7919) % 101) as f64 / 50.0 - 1.0);
        let flat: Vec<ForceSample> = (0..2000).map(|k| sample(k, 0.08 + noise(k))).collect();
        let climb: Vec<ForceSample> = (0..2000).map(|k| sample(k, 0.05 + 0.06 * k as f64 / 2000.0 + noise(k))).collect();
        let (a, b) = (measure(&flat, 0.0, 1e-3, 0.02).unwrap(), measure(&climb, 0.0, 1e-3, 0.02).unwrap());
        assert!(a.steady(), "{:?}", a.halves);
        assert!(!b.steady(), "{:?}", b.halves);
        assert!(b.drag_stderr < 0.1 * b.drag, "the climbing mean's own error is small: {} ± {}", b.drag, b.drag_stderr);
    }

    use super::*;
    use crate::rng::Rng;

    /// A drag towards −x: the budget gives each wall group's mean force along the motion and the
    /// floor's share of the vertical load, over the window only; one sample without the walls'
    /// forces (as a LAMMPS import's) leaves no budget.
    #[test]
    fn the_budget_is_the_walls_mean_force_along_the_motion() {
        let walls = |k: Real| WallForces {
            ends: Vec3::new(-0.5 - k, -1.0, 0.0),
            sides: Vec3::new(-0.25 + k, -2.0 - k, 0.3),
            floor: Vec3::new(-0.25, -1.0 + k, 0.0),
        };
        // 40 samples from x = 0.05 to 0.01 (start 0.05, D = 0.01): the first 10 are before one
        // diameter of travel and carry a different load, which must not count.
        let mut samples: Vec<ForceSample> = (0..40)
            .map(|i| {
                let k = if i < 10 {
                    7.0
                } else if i % 2 == 0 {
                    0.125
                } else {
                    -0.125
                };
                ForceSample {
                    time: i as Real,
                    x: 0.05 - 0.001 * i as Real,
                    force: Vec3::new(1.0, 0.0, 0.0),
                    torque: 0.0,
                    walls: Some(walls(k)),
                }
            })
            .collect();
        let m = measure(&samples, 0.05, 0.01, 0.04).unwrap();
        assert_eq!(m.drag, 1.0);
        let b = m.budget.unwrap();
        assert_eq!((b.ends, b.sides, b.floor), (0.5, 0.25, 0.25), "along the motion (−x)");
        assert_eq!(b.floor_share, 0.25, "1 of the 1 + 2 + 1 N the container carries");
        samples[20].walls = None;
        assert_eq!(measure(&samples, 0.05, 0.01, 0.04).unwrap().budget, None);
    }

    /// The peak at the start of motion: a drag that rises linearly to 2 N at a third of a diameter
    /// of travel, falls back to 1 N at two thirds and stays there, with ±0.2 N alternating noise
    /// (which the smoothing over D/20 averages out), peaks at 2 N within the noise's residue and
    /// the smoothing's rounding of the apex, at a third of D within the smoothing span.
    #[test]
    fn the_peak_drag_at_the_start_of_motion_is_found() {
        let d = 0.006;
        let samples: Vec<ForceSample> = (0..4000)
            .map(|k| {
                let travel = k as Real * 1e-5;
                let u = travel / d;
                let shape = if u < 1.0 / 3.0 {
                    6.0 * u
                } else if u < 2.0 / 3.0 {
                    2.0 - 3.0 * (u - 1.0 / 3.0)
                } else {
                    1.0
                };
                let noise = if k % 2 == 0 { 0.2 } else { -0.2 };
                ForceSample { x: 0.01 + travel, force: Vec3::new(-(shape + noise), 0.0, 0.0), ..Default::default() }
            })
            .collect();
        let m = measure(&samples, 0.01, d, 0.04).unwrap();
        let (peak, at) = m.peak.unwrap();
        assert!((peak - 2.0).abs() < 0.1, "peak {peak}");
        assert!((at - d / 3.0).abs() < PEAK_SMOOTHING * d, "at {at} vs {}", d / 3.0);
        assert!((m.drag - 1.0).abs() < 1e-3, "steady {}", m.drag);
    }

    /// Blocking against two series whose error of the mean is known: white noise (σ/√n; the rule
    /// still asks B³ > 2N) and an AR(1) series x_t = φ x_(t−1) + ε_t with φ = 0.9, whose error is
    /// σ_x/√n · √((1 + φ)/(1 − φ)), √19 = 4.4 times the naive one, for n ≫ 1/(1 − φ); both within
    /// 15 % (the plateau level's own uncertainty, 1/√(2 blocks), is 3–9 % here). A series too
    /// short for its correlation is flagged.
    #[test]
    fn blocking_recovers_the_error_of_correlated_means() {
        let mut rng = Rng::new(5);
        let n = 1 << 16;
        let white: Vec<Real> = (0..n).map(|_| rng.uniform()).collect();
        let b = blocked_mean(&white);
        let expect = (1.0 / 12.0f64).sqrt() / (n as Real).sqrt();
        assert!(b.plateau && (b.stderr / expect - 1.0).abs() < 0.15, "{b:?} vs {expect:.3e}");
        let phi = 0.9;
        let mut x = 0.0;
        let ar: Vec<Real> = (0..n)
            .map(|_| {
                x = phi * x + (rng.uniform() - 0.5);
                x
            })
            .collect();
        let b = blocked_mean(&ar);
        let sigma_x = ((1.0 / 12.0) / (1.0 - phi * phi) as Real).sqrt();
        let expect = sigma_x / (n as Real).sqrt() * ((1.0 + phi) / (1.0 - phi)).sqrt();
        assert!(b.plateau && b.block >= 16 && (b.stderr / expect - 1.0).abs() < 0.15, "{b:?} vs {expect:.3e}");
        let short = blocked_mean(&ar[..64]);
        assert!(!short.plateau, "64 samples of a series correlated over ~20: {short:?}");
    }
}
