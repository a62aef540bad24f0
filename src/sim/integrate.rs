//! Velocity Verlet for translation and rotation (Allen & Tildesley 1987, §3.2): the half-kicks
//! v += ½Δt (f/m + g), ω += ½Δt τ/I and the drift x += Δt v, over slices of grains, compiled for
//! each SIMD path (the same scalar operations, no fused multiply–add: the same bits).

use crate::math::{Real, Vec3, Vec3A};
use crate::sim::simd::SimdKernel;
use crate::sim::simd::avx2;

/// The larger of `acc` and `x`, ignoring a NaN `x`: `f64::max(acc, x)` for an `acc` that is
/// never NaN (the integration's running maxima start at 0), in one compare.
#[inline(always)]
pub(crate) fn max_of(acc: Real, x: Real) -> Real {
    if x > acc { x } else { acc }
}

/// The largest squared displacements a drift made: of a grain since the last neighbour rebuild
/// (m²), in this step (m²), and in this step over the grain's radius squared (for the
/// tunnelling guard).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Travel {
    pub(crate) since_rebuild2: Real,
    pub(crate) step2: Real,
    pub(crate) step_per_radius2: Real,
}

impl Travel {
    /// The larger of each (an order-free reduction: the same bits whatever the chunking).
    #[inline(always)]
    pub(crate) fn max(self, o: Travel) -> Travel {
        Travel {
            since_rebuild2: max_of(self.since_rebuild2, o.since_rebuild2),
            step2: max_of(self.step2, o.step2),
            step_per_radius2: max_of(self.step_per_radius2, o.step_per_radius2),
        }
    }
}

/// A slice of grains as the first half-kick and drift see it: x, v, ω (changed), then f, τ, 1/m,
/// 1/I, R and the positions at the last rebuild (read).
pub(crate) type DriftGrains<'a> =
    ((&'a mut [Vec3], &'a mut [Vec3], &'a mut [Vec3]), (&'a [Vec3A], &'a [Vec3A], &'a [Real], &'a [Real], &'a [Real], &'a [glam::Vec3]));

/// A slice of grains as the second half-kick sees it: v, ω (changed), then f, τ, 1/m, 1/I (read).
pub(crate) type KickGrains<'a> = ((&'a mut [Vec3], &'a mut [Vec3]), (&'a [Vec3A], &'a [Vec3A], &'a [Real], &'a [Real]));

/// The constants of the kicks and the drift.
#[derive(Clone, Copy)]
pub(crate) struct KickStep {
    /// ½Δt (s).
    pub(crate) half: Real,
    /// Δt (s).
    pub(crate) dt: Real,
    /// Gravity (m/s²).
    pub(crate) g: Vec3,
    /// Whether spins are integrated (any friction or rolling resistance).
    pub(crate) tangential: bool,
    /// The grains' common radius and 1/mass, if they have one (see [`Skips::uniform_grains`] and
    /// [`World::uniform_grains`]): the loops then take them
    /// as constants, and the largest step over radius² is the largest step over R², one
    /// division instead of one per grain (dividing by a positive constant keeps the order, so
    /// the maximum of the quotients is the quotient of the maximum: the same bits).
    pub(crate) uniform: Option<(Real, Real)>,
}

/// First half-kick and drift of a slice of grains; returns how far they went ([`Travel`]).
///
/// Runs [`kick_drift_grains`] compiled for AVX2 where the processor has it (see [`SimdKernel`]): the
/// same scalar operations either way (no fused multiply–add), so the same bits.
#[inline]
pub(crate) fn kick_drift(grains: DriftGrains, step: KickStep, kernel: SimdKernel) -> Travel {
    match kernel {
        // SAFETY: `for_cpu` found AVX2 (AVX-512 implies it).
        #[cfg(target_arch = "x86_64")]
        SimdKernel::Avx512vl { .. } | SimdKernel::Avx2 { .. } => unsafe { kick_drift_avx2(grains, step) },
        SimdKernel::Baseline => kick_drift_grains(grains, step),
    }
}

/// Second half-kick of a slice of grains; returns whether every velocity stayed finite. Compiled
/// for AVX2 where the processor has it, as [`kick_drift`].
#[inline]
pub(crate) fn kick(grains: KickGrains, step: KickStep, kernel: SimdKernel) -> bool {
    match kernel {
        // SAFETY: `for_cpu` found AVX2 (AVX-512 implies it).
        #[cfg(target_arch = "x86_64")]
        SimdKernel::Avx512vl { .. } | SimdKernel::Avx2 { .. } => unsafe { kick_avx2(grains, step) },
        SimdKernel::Baseline => kick_grains(grains, step),
    }
}

/// The fused integration of a slice of grains ([`FusedIntegration`]): [`kick`], then [`kick_drift`], in one
/// sweep. Returns whether the kick's velocities stayed finite, and the drift's maxima. Compiled
/// for AVX2 where the processor has it, as [`kick_drift`].
#[inline]
pub(crate) fn kick_kick_drift(grains: DriftGrains, step: KickStep, kernel: SimdKernel) -> (bool, Travel) {
    match kernel {
        // SAFETY: `for_cpu` found AVX2 (AVX-512 implies it).
        #[cfg(target_arch = "x86_64")]
        SimdKernel::Avx512vl { .. } | SimdKernel::Avx2 { .. } => unsafe { kick_kick_drift_avx2(grains, step) },
        SimdKernel::Baseline => kick_kick_drift_grains(grains, step),
    }
}

avx2!(kick_drift_avx2, kick_drift_grains(grains: DriftGrains, step: KickStep) -> Travel);

avx2!(kick_avx2, kick_grains(grains: KickGrains, step: KickStep) -> bool);

avx2!(kick_kick_drift_avx2, kick_kick_drift_grains(grains: DriftGrains, step: KickStep) -> (bool, Travel));

/// The loop of [`kick_drift`]: v += ½Δt (f/m + g), x += Δt v, ω += ½Δt τ/I (velocity Verlet).
#[inline(always)]
pub(crate) fn kick_drift_grains(grains: DriftGrains, step: KickStep) -> Travel {
    match step.uniform {
        Some(u) => kick_drift_loop::<false, true>(grains, step, u).1,
        None => kick_drift_loop::<false, false>(grains, step, (0.0, 0.0)).1,
    }
}

/// The loops of [`kick_drift_grains`] and, with `TWICE`, of [`kick_kick_drift`]: each grain's
/// [`kick_grains`] first, then its [`kick_drift_grains`]. Both kicks add the same increment
/// ½Δt (f/m + g) (and ½Δt τ/I), so it is computed once and added twice: the same operations on the
/// same values, so the same bits as the two loops. Returns whether the first kick's velocities
/// stayed finite (`true` without `TWICE`) and the drift's maxima.
#[inline(always)]
pub(crate) fn kick_drift_loop<const TWICE: bool, const UNIFORM: bool>(
    ((x, v, w), (f, t, im, ii, r, x_ref)): DriftGrains,
    KickStep { half, dt, g, tangential, .. }: KickStep,
    (r_u, im_u): (Real, Real),
) -> (bool, Travel) {
    let mut finite = true;
    let (mut disp2, mut step2, mut travel2): (Real, Real, Real) = (0.0, 0.0, 0.0);
    let n = x.len();
    let (v, f, im, r, x_ref) = (&mut v[..n], &f[..n], &im[..n], &r[..n], &x_ref[..n]);
    for (((((x, v), f), im), r), xr) in x.iter_mut().zip(v.iter_mut()).zip(f).zip(im).zip(r).zip(x_ref) {
        let dv = half * (f.get() * if UNIFORM { im_u } else { *im } + g);
        let mut vi = *v + dv;
        if TWICE {
            finite &= vi.is_finite();
            vi += dv;
        }
        *v = vi;
        let dx = dt * vi;
        let l2 = dx.length_squared();
        step2 = max_of(step2, l2);
        if !UNIFORM {
            travel2 = max_of(travel2, l2 / (r * r));
        }
        let xi = *x + dx;
        *x = xi;
        disp2 = max_of(disp2, (xi - xr.as_dvec3()).length_squared());
    }
    if UNIFORM && n > 0 {
        travel2 = max_of(travel2, step2 / (r_u * r_u));
    }
    if tangential {
        let (t, ii) = (&t[..w.len()], &ii[..w.len()]);
        for ((w, t), ii) in w.iter_mut().zip(t).zip(ii) {
            let dw = half * t.get() * *ii;
            let mut wi = *w + dw;
            if TWICE {
                finite &= wi.is_finite();
                wi += dw;
            }
            *w = wi;
        }
    }
    (finite, Travel { since_rebuild2: disp2, step2, step_per_radius2: travel2 })
}

/// [`kick_drift_loop`] with both kicks.
#[inline(always)]
pub(crate) fn kick_kick_drift_grains(grains: DriftGrains, step: KickStep) -> (bool, Travel) {
    match step.uniform {
        Some(u) => kick_drift_loop::<true, true>(grains, step, u),
        None => kick_drift_loop::<true, false>(grains, step, (0.0, 0.0)),
    }
}

/// The loop of [`kick`]: v += ½Δt (f/m + g), ω += ½Δt τ/I.
#[inline(always)]
pub(crate) fn kick_grains(((v, w), (f, t, im, ii)): KickGrains, KickStep { half, g, tangential, .. }: KickStep) -> bool {
    let mut finite = true;
    let (f, im) = (&f[..v.len()], &im[..v.len()]);
    for ((v, f), im) in v.iter_mut().zip(f).zip(im) {
        let vi = *v + half * (f.get() * *im + g);
        finite &= vi.is_finite();
        *v = vi;
    }
    if tangential {
        let (t, ii) = (&t[..w.len()], &ii[..w.len()]);
        for ((w, t), ii) in w.iter_mut().zip(t).zip(ii) {
            let wi = *w + half * t.get() * *ii;
            finite &= wi.is_finite();
            *w = wi;
        }
    }
    finite
}
