//! The analytic validation cases of `grainlab validate`, asserted (one test per group).

use grainlab::validate::check_group;

fn assert_group(name: &str) {
    if let Err(e) = check_group(name) {
        panic!("{e}");
    }
}

#[test]
fn chung_ooi_t1_elastic_spheres() {
    assert_group("t1");
}
#[test]
fn chung_ooi_t2_elastic_wall() {
    assert_group("t2");
}
#[test]
fn chung_ooi_t3_restitution() {
    assert_group("t3");
}
#[test]
fn chung_ooi_t4_oblique() {
    assert_group("t4");
}
#[test]
fn chung_ooi_t5_plateau() {
    assert_group("t5");
}
#[test]
fn chung_ooi_t6_spin_on_plane() {
    assert_group("t6");
}
#[test]
fn chung_ooi_t7_opposite_spins() {
    assert_group("t7");
}
#[test]
fn chung_ooi_t8_spin_on_sphere() {
    assert_group("t8");
}
#[test]
fn damping_models_restitution_against_speed() {
    assert_group("damping");
}
#[test]
fn incline_rolls_and_slides() {
    assert_group("incline");
}
#[test]
fn rolling_resistance_slows_stops_and_holds() {
    assert_group("rolling");
}
