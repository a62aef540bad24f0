//! The step allocates nothing: with 1, 2 and 3 threads, steps that need no neighbour rebuild make
//! no heap allocation at all (counted by a global allocator), including the threaded pair pass
//! and the threaded kick and drift (≥ 4,096 grains).

mod common;
use common::gas_box;
use grainlab::sim::{Material, WorldConfig};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn steps_without_a_rebuild_allocate_nothing() {
    let m = Material { restitution: 0.5, friction: 0.5, ..Default::default() };
    for threads in [1, 2, 3] {
        // 17³ = 4,913 grains on a lattice 0.5 % closer than touching: every neighbour pair is a
        // contact (with friction, so the tangential stage runs), and they move too little in the
        // counted steps to use up the skin.
        let config = WorldConfig { dt: 4e-6, threads, ..Default::default() };
        let mut w = gas_box(17, 1e-3, 1.99e-3, 0.0, 0.0, m.clone(), config, 1).build().unwrap();
        w.run(300).unwrap(); // past the first rollback checkpoint (step 256), which sizes its copy
        let rebuilds = w.stats().rebuilds;
        assert!(w.stats().contacts > 10_000, "{} contacts", w.stats().contacts);
        ALLOCATIONS.store(0, Ordering::Relaxed);
        COUNTING.store(true, Ordering::Relaxed);
        let result = w.run(600);
        COUNTING.store(false, Ordering::Relaxed);
        result.unwrap();
        assert_eq!(w.stats().rebuilds, rebuilds, "the counted steps should need no rebuild");
        let n = ALLOCATIONS.load(Ordering::Relaxed);
        assert_eq!(n, 0, "{threads} threads: {n} allocations in 600 steps (two rollback checkpoints among them)");
    }
}
