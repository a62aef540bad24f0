//! The DEM core: no UI, no files, no threads required; builds for `wasm32-unknown-unknown`.

pub mod body;
pub mod contact;
pub(crate) mod integrate;
pub(crate) mod lanes;
pub mod material;
pub mod neighbour;
pub(crate) mod parallel;
pub mod particles;
pub(crate) mod pass;
pub mod simd;
pub mod timers;
pub mod walls;
pub mod world;

pub use body::{Body, Motion, Shape};
pub use contact::{Contact, ContactForce, HertzImpact, contact_force};
pub use material::{
    ContactModel, Damping, HistoryRotation, Material, PairParams, RollingDamping, RollingModel, RollingStiffness, TangentialHistory,
    TangentialStiffness,
};
pub use parallel::MAX_THREADS;
pub use particles::Particles;
pub use simd::{Simd, SimdPath};
pub use timers::StageTimes;
pub use walls::{BoxWalls, Wall, open_box};
pub use world::{
    CriticalStep, EnergyBalance, EnergyLedger, Guard, MAX_GRAINS, RecordedContact, STANDARD_GRAVITY, Skips, StepStats, World, WorldBuilder,
    WorldConfig,
};

/// Pushes onto a vector that grows by an eighth (not the standard doubling) when full: the
/// world's per-grain and per-pair arrays then hold at most 12.5 % slack (memory per grain is a
/// target), and once their size settles they stop reallocating.
#[inline]
pub(crate) fn push_slack<T>(v: &mut Vec<T>, item: T) {
    if v.len() == v.capacity() {
        v.reserve_exact(v.capacity() / 8 + 16);
    }
    v.push(item);
}

/// Clears a vector and sizes it for `n` items with at most an eighth of slack.
#[inline]
pub(crate) fn clear_for<T>(v: &mut Vec<T>, n: usize) {
    v.clear();
    if v.capacity() < n {
        v.reserve_exact(n + n / 8);
    }
}

/// `Clone` for a struct of vectors whose `clone_from` goes field by field, so that a copy into an
/// existing one (the rollback checkpoint, every few hundred steps) reuses its buffers instead of
/// allocating new ones (`#[derive(Clone)]`'s `clone_from` clones whole). Fields after `;` are
/// scratch: not copied, empty in a clone. With `vecs` (every field a vector), a copy that must
/// grow a buffer grows it to the length and an eighth, as the lists grow themselves
/// ([`push_slack`]), not to twice its old capacity, as `Vec::clone_from` would (which would let
/// the rollback checkpoint's buffers grow past the state they copy).
macro_rules! clone_by_field {
    ($t:ident { $($f:ident),* $(; $($scratch:ident),*)? }) => {
        $crate::sim::clone_by_field!(@with Clone::clone_from; $t { $($f),* $(; $($scratch),*)? });
    };
    (vecs $t:ident { $($f:ident),* $(; $($scratch:ident),*)? }) => {
        $crate::sim::clone_by_field!(@with $crate::sim::copy_slack; $t { $($f),* $(; $($scratch),*)? });
    };
    (@with $copy:path; $t:ident { $($f:ident),* $(; $($scratch:ident),*)? }) => {
        impl Clone for $t {
            fn clone(&self) -> Self {
                $t { $($f: self.$f.clone(),)* $($($scratch: Default::default(),)*)? }
            }
            fn clone_from(&mut self, src: &Self) {
                $($copy(&mut self.$f, &src.$f);)*
            }
        }
    };
}
pub(crate) use clone_by_field;

/// `dst.clone_from(src)` for vectors, sizing `dst` with [`clear_for`] (see [`clone_by_field`]).
pub(crate) fn copy_slack<T: Clone>(dst: &mut Vec<T>, src: &[T]) {
    clear_for(dst, src.len());
    dst.extend_from_slice(src);
}
