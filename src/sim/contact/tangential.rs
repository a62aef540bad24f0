//! The tangential part of the contact law (steps 3–5 of [`super`]): the remembered displacement
//! turned onto the new tangent plane, the spring and its increment, and the Coulomb cap with the
//! spring reset.

use super::LawParams;
use crate::sim::lanes::{Lane, LaneVec};
use crate::sim::material::{ContactModel, HistoryRotation, TangentialHistory, TangentialStiffness};

/// The history `old` turned onto the tangent plane of `n`: δ_t − n(δ_t·n) (the course's update),
/// and with `history = rescale` stretched back to its old length (LAMMPS `pair granular`).
#[inline(always)]
pub fn rotate_history<S: Lane>(model: &ContactModel, old: S::V, n: S::V) -> S::V {
    let mut h = old - n.scale(old.dot(n));
    if let HistoryRotation::ProjectRescale = model.history_rotation {
        let l2 = h.dot(h);
        h = S::V::select(l2.gt(S::splat(0.0)), h.scale((old.dot(old) / l2).sqrt()), h);
    }
    h
}

/// The tangential stiffness k_t (N/m): Mindlin's 8 G* a (Mindlin 1949) at contact radius `a`, or
/// the model's constant.
#[inline(always)]
pub fn stiffness<S: Lane>(p: &LawParams<S>, model: &ContactModel, a: S) -> S {
    match model.tangential_stiffness {
        TangentialStiffness::Mindlin => S::splat(8.0) * p.g_star * a,
        TangentialStiffness::Constant(k) => S::splat(k),
    }
}

/// This step's slip added to the turned history `h`: returns the new history (the trial, before
/// the cap) and the spring force. Displacement history: δ_t += u_t Δt, spring −k_t δ_t. Force
/// history: the elastic force itself, advanced by −k_t u_t Δt.
#[inline(always)]
pub fn slip<S: Lane>(model: &ContactModel, h: S::V, u_t: S::V, k_t: S, dt: S) -> (S::V, S::V) {
    if model.tangential_history == TangentialHistory::Force {
        let h = h - u_t.scale(k_t * dt);
        (h, h)
    } else {
        let h = h + u_t.scale(dt);
        (h, h.scale(-k_t))
    }
}

/// The largest tangential force the contact holds (N): μ f_n (Coulomb; f_n ≥ 0), or τ_y π a² if
/// smaller (Coulomb–Orowan; `orowan` = τ_y π, infinite when off).
#[inline(always)]
pub fn cap<S: Lane>(p: &LawParams<S>, f_n: S, a: S) -> S {
    (p.friction * f_n.max(S::splat(0.0))).min(p.orowan * a * a)
}

/// The Coulomb cap |f_t| ≤ `cap`: where the trial force `f_t` exceeds it, f_t is scaled onto the
/// cap and the spring reset to hold exactly that force, δ_t = −(f_t + γ_t u_t)/k_t (Luding 2008,
/// Granular Matter 10:235, eq. 21; for a force history h = f_t + γ_t u_t). Returns the force, the
/// history and which lanes slide.
#[inline(always)]
pub fn coulomb_cap<S: Lane>(model: &ContactModel, f_t: S::V, trial: S::V, u_t: S::V, gamma_t: S, k_t: S, cap: S) -> (S::V, S::V, S::Mask) {
    let zero = S::splat(0.0);
    let (mut f_t, mut h) = (f_t, trial);
    let ft2 = f_t.dot(f_t);
    let sliding = ft2.gt(cap * cap);
    if S::any(sliding) {
        f_t = S::V::select(sliding & ft2.gt(zero), f_t.scale(cap / ft2.sqrt()), f_t);
        if model.tangential_history == TangentialHistory::Force {
            h = S::V::select(sliding, f_t + u_t.scale(gamma_t), h);
        } else {
            h = S::V::select(sliding & k_t.gt(zero), (-(f_t + u_t.scale(gamma_t))).div_by(k_t), h);
        }
    }
    (f_t, h, sliding)
}
