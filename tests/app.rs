//! UI tests of the app, natively and without a window: egui_kittest drives the real panel through
//! AccessKit (the slider's `SetValue` action is what a screen reader or a drag ends in), then the
//! test reads the world the panel changed.
#![cfg(feature = "app")]

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use grainlab::app::{GrainApp, SceneKind};

/// The slider with this label (its number box carries the same label).
fn slider<'h>(h: &'h Harness<'_, GrainApp>, label: &'h str) -> egui_kittest::Node<'h> {
    h.get_by_role_and_label(egui::accesskit::Role::Slider, label)
}

/// The app after about a second of pouring (so a stress profile exists), in a 1280 × 800 harness.
fn harness() -> Harness<'static, GrainApp> {
    let mut app = GrainApp::headless();
    for _ in 0..40 {
        app.tick(1.0 / 60.0, 20.0);
    }
    let mut h = Harness::builder().with_size(egui::vec2(1280.0, 800.0)).build_ui_state(|ui, app: &mut GrainApp| app.frame(ui), app);
    h.step();
    h
}

#[test]
fn wall_friction_slider_changes_the_worlds_wall_friction() {
    let mut h = harness();
    slider(&h, "μ_w walls").set_value_accesskit(0.2);
    h.step();
    let w = &h.state().silo().unwrap().world;
    assert!(w.walls().iter().all(|wall| wall.friction == 0.2), "{:?}", w.walls().iter().map(|w| w.friction).collect::<Vec<_>>());
    assert_eq!(w.wall_params(1, 0).friction, 0.2, "the grain–wall pair table follows");
    slider(&h, "μ_g grains").set_value_accesskit(0.3);
    h.step();
    assert_eq!(h.state().silo().unwrap().world.pair_params(0, 0).friction, 0.3);
    // The widget's range is the valid range: 5 cannot be entered (μ stays within 0–1).
    slider(&h, "μ_w walls").set_value_accesskit(5.0);
    h.step();
    assert_eq!(h.state().silo().unwrap().world.walls()[1].friction, 1.0);
    assert!(h.state().error().is_none(), "{:?}", h.state().error());
}

#[test]
fn k_slider_changes_the_theory_curve() {
    let mut h = harness();
    let a = h.state().theory().expect("a profile after a second of pouring");
    let k0 = h.state().k_theory;
    slider(&h, "K (theory curve)").set_value_accesskit(1.5 * k0);
    h.step();
    let b = h.state().theory().unwrap();
    assert_eq!(h.state().k_theory, 1.5 * k0);
    // Janssen: y0 = A/(P μ_w K) ∝ 1/K (σ0 = φρg y0 also moves with φ, which changes between frames).
    assert!((a.y0 / b.y0 - 1.5).abs() < 1e-12, "y0 {} → {}", a.y0, b.y0);
    // The legend names the curve with the slider's K.
    h.get_by_label(&format!("Janssen, K = {:.2}", 1.5 * k0));
}

#[test]
fn container_resize_moves_the_walls_smoothly() {
    let mut h = harness();
    let (l0, w0) = (h.state().params().length, h.state().params().width);
    slider(&h, "L (mm)").set_value_accesskit((l0 + 0.004) * 1e3);
    slider(&h, "W (mm)").set_value_accesskit((w0 + 0.002) * 1e3);
    h.step();
    let x1 = |h: &Harness<'_, GrainApp>| h.state().silo().unwrap().world.walls()[2].point.x;
    let z1 = |h: &Harness<'_, GrainApp>| h.state().silo().unwrap().world.walls()[4].point.z;
    h.step();
    let first = x1(&h) - l0;
    assert!(first > 0.0 && first < 0.004, "moves gradually: {first:.2e} m after one frame");
    for _ in 0..600 {
        h.step();
        if (x1(&h) - (l0 + 0.004)).abs() < 1e-6 && (z1(&h) - (w0 + 0.002)).abs() < 1e-6 {
            break;
        }
    }
    assert!((x1(&h) - (l0 + 0.004)).abs() < 1e-6 && (z1(&h) - (w0 + 0.002)).abs() < 1e-6, "{} {}", x1(&h), z1(&h));
    assert!(h.state().error().is_none(), "{:?}", h.state().error());
}

#[test]
fn impact_scene_traces_force_against_overlap_on_hertz() {
    let mut h = harness();
    h.get_by_label("impact").click();
    h.step();
    assert_eq!(h.state().kind(), SceneKind::Impact);
    // Head-on and elastic: the trace must lie on Hertz's curve F = (4/3) E* √R* δ^{3/2}.
    slider(&h, "angle from normal (°)").set_value_accesskit(0.0);
    h.step();
    slider(&h, "restitution e").set_value_accesskit(1.0);
    h.step();
    let mut peak = 0.0f64;
    for _ in 0..400 {
        h.step();
        let d = h.state().impact().unwrap();
        if d.last.is_some() {
            break;
        }
        peak = peak.max(d.shown_trace().iter().map(|p| p.0).fold(0.0, f64::max));
    }
    let d = h.state().impact().unwrap();
    let r = d.last.clone().expect("one impact completes within 400 frames of slow motion");
    let worst = d.shown_trace().iter().map(|p| (p.1 - d.hertz.force(p.0)).abs() / d.hertz.max_force).fold(0.0, f64::max);
    assert!(worst < 1e-9, "elastic trace off Hertz by {worst:.2e} of F_max");
    assert!((r.max_overlap / d.hertz.max_overlap - 1.0).abs() < 2e-3, "δ_max {} vs Hertz {}", r.max_overlap, d.hertz.max_overlap);
    assert!((r.restitution - 1.0).abs() < 2e-3, "e = {}", r.restitution);
    // The overlap was drawn while the contact lasted, up to the peak.
    assert!((peak / r.max_overlap - 1.0).abs() < 1e-12, "the live trace reached {peak:.3e} m of the peak {:.3e} m", r.max_overlap);
}

/// The drag scene: the bed pours, the rod goes in and is dragged; the live sliders reach the
/// rod (μ_i, its speed) and the walls (μ_w) of the running world, and the plot shows the force
/// against travel with its running mean.
#[test]
fn drag_scene_sliders_reach_the_intruder_and_the_walls() {
    let mut h = harness();
    h.get_by_label("drag").click();
    h.step();
    assert_eq!(h.state().kind(), SceneKind::Drag);
    let dragging = |h: &Harness<'_, GrainApp>| h.state().drag().is_some_and(|d| d.phase() == grainlab::scene::drag::DragPhase::Dragging);
    for _ in 0..2000 {
        if dragging(&h) && h.state().drag().unwrap().measurement_so_far().is_some() {
            break;
        }
        h.state_mut().tick(1.0 / 60.0, 200.0);
    }
    assert!(dragging(&h), "the rod is dragged within 2000 frames: {}", h.state().status());
    h.step();
    slider(&h, "μ_i intruder").set_value_accesskit(0.2);
    h.step();
    slider(&h, "speed (m/s)").set_value_accesskit(0.02);
    h.step();
    slider(&h, "μ_w walls").set_value_accesskit(0.3);
    h.step();
    let d = h.state().drag().unwrap();
    let w = d.current_world();
    let body = &w.bodies()[0];
    assert_eq!(body.friction, 0.2, "μ_i set on the rod, and kept when μ_w changes");
    assert_eq!(body.motion.velocity.x, 0.02, "the rod's speed");
    assert!(w.walls().iter().all(|wall| wall.friction == 0.3), "μ_w on the walls");
    assert!(h.state().error().is_none(), "{:?}", h.state().error());
    h.get_by_label("running mean from 1 D of travel");
}
