//! The core in the browser (wasm32, headless Chromium): impact validation cases, a short silo
//! pour, and the golden hash, which must equal the native one (grainlab/tests/core.rs) bit for bit.
#![cfg(target_arch = "wasm32")]

use wasm_bindgen_test::*;
wasm_bindgen_test_configure!(run_in_browser);

fn assert_group(name: &str) {
    if let Err(e) = grainlab::validate::check_group(name) {
        panic!("{e}");
    }
}

#[wasm_bindgen_test]
fn impact_t1_elastic_spheres() {
    assert_group("t1");
}

#[wasm_bindgen_test]
fn impact_t3_restitution() {
    assert_group("t3");
}

#[wasm_bindgen_test]
fn impact_t4_oblique() {
    assert_group("t4");
}

#[wasm_bindgen_test]
fn impact_t7_opposite_spins() {
    assert_group("t7");
}

#[wasm_bindgen_test]
fn short_silo_pour_settles_grains_inside_the_box() {
    use grainlab::scene::SceneParams;
    let mut p = grainlab::scene::silo::SiloParams::default();
    p.set_all([("count", "150"), ("length", "0.01"), ("width", "0.01")]).unwrap();
    let mut s = grainlab::scene::silo::Silo::new(p).unwrap();
    s.advance(20_000).unwrap();
    let w = &s.world;
    assert!(w.particles().len() >= 100, "{} grains poured", w.particles().len());
    for x in &w.particles().x {
        assert!(x.is_finite() && x.y > 0.0 && x.x > 0.0 && x.x < 0.01 && x.z > 0.0 && x.z < 0.01, "{x}");
    }
}

/// The same value as the native run (tests/core.rs): `scene::silo::GOLDEN_3000`.
#[wasm_bindgen_test]
fn golden_hash_matches_the_native_run() {
    let h = grainlab::scene::silo::golden_hash(3000).unwrap();
    assert_eq!(h, grainlab::scene::silo::GOLDEN_3000, "browser hash {h:#018x} differs from the native run");
}

/// The native bench's workload (`grainlab bench --packing data/packings/silo-2000.txt --steps
/// 2000`), timed in the browser: it must end in the native state bit for bit; its rate is printed
/// (scripts/test.sh prints the native bench's beside it), never asserted.
#[wasm_bindgen_test]
fn bench_workload_matches_the_native_run() {
    use grainlab::scene::silo::{BENCH_2000_HASH, BENCH_STEPS, bench_world};
    let mut w = bench_world(include_str!("../../data/packings/silo-2000.txt")).unwrap();
    let start = js_sys::Date::now();
    w.run(BENCH_STEPS).unwrap();
    let seconds = (js_sys::Date::now() - start) / 1e3;
    let h = w.state_hash();
    assert_eq!(h, BENCH_2000_HASH, "browser bench hash {h:#018x} differs from the native run");
    let n = w.particles().len() as f64;
    console_log!(
        "browser bench: {} grains, {BENCH_STEPS} steps in {seconds:.3} s, {:.3e} particle-steps/s (simd path {})",
        n,
        n * BENCH_STEPS as f64 / seconds,
        w.simd_path()
    );
}
