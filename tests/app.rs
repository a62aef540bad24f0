//! The app's live controls, natively and without a window: each control calls the same method the
//! panel's widget calls.
#![cfg(feature = "app")]

use grainlab::app::GrainApp;

fn warmed() -> GrainApp {
    let mut app = GrainApp::headless();
    for _ in 0..40 {
        app.tick(1.0 / 60.0, 20.0);
    }
    app
}

#[test]
fn wall_friction_slider_changes_the_worlds_wall_friction() {
    let mut app = warmed();
    app.set_wall_friction(0.2);
    let w = &app.silo().unwrap().world;
    assert!(w.walls().iter().all(|wall| wall.friction == 0.2));
    assert_eq!(w.wall_params(1, 0).friction, 0.2, "mixed pair table follows at the next step");
    app.set_grain_friction(0.3);
    assert_eq!(app.silo().unwrap().world.pair_params(0, 0).friction, 0.3);
}

#[test]
fn k_slider_changes_the_theory_curve() {
    let mut app = warmed();
    let a = app.theory().expect("a profile after a second of pouring");
    app.k_theory = 2.0 * app.k_theory;
    let b = app.theory().unwrap();
    // y0 ∝ 1/K and σ0 = φρg y0.
    assert!((a.y0 / b.y0 - 2.0).abs() < 1e-12 && (a.sigma0 / b.sigma0 - 2.0).abs() < 1e-12);
}

#[test]
fn container_resize_moves_the_walls_smoothly() {
    let mut app = warmed();
    let (l0, w0) = (app.params().length, app.params().width);
    app.resize(l0 + 0.004, w0 + 0.002);
    let x1 = |a: &GrainApp| a.silo().unwrap().world.walls()[2].point.x;
    let z1 = |a: &GrainApp| a.silo().unwrap().world.walls()[4].point.z;
    app.tick(1.0 / 60.0, 10.0);
    let first = x1(&app) - l0;
    assert!(first > 0.0 && first < 0.004, "moves gradually: {first:.2e} m after one frame");
    for _ in 0..400 {
        app.tick(1.0 / 60.0, 10.0);
    }
    assert!((x1(&app) - (l0 + 0.004)).abs() < 1e-6 && (z1(&app) - (w0 + 0.002)).abs() < 1e-6, "{} {}", x1(&app), z1(&app));
    assert!(app.error().is_none(), "{:?}", app.error());
}
