//! The drag scene at small size: dragging backwards gives the opposite force, and the drag grows
//! with depth. The drags of one check share a bed (poured once).

use grainlab::scene::SceneParams;
use grainlab::scene::drag::{Drag, DragParams, DragResult};
use grainlab::scene::silo::Silo;

/// A bed of `count` grains in a 30 × 10 mm box, poured and measured.
fn bed(count: u64) -> Silo {
    let mut p = DragParams::default();
    p.set_all([("count", count.to_string().as_str()), ("length", "0.03")]).unwrap();
    let mut silo = Silo::new(p.bed.clone()).unwrap();
    silo.run(2000, &mut |_| {}).unwrap();
    silo
}

/// A 4 mm rod dragged 12 mm at 0.05 m/s through a copy of `bed`, its centre `depth` below the
/// surface, starting at `start` and moving along `dir` (±1).
fn drag(bed: &Silo, depth: f64, start: f64, dir: f64) -> DragResult {
    let mut p = DragParams::default();
    p.bed = bed.params.clone();
    p.set_all([("intruder_diameter", "4e-3"), ("drag_distance", "0.012"), ("sample_every", "5")]).unwrap();
    (p.depth, p.start, p.speed) = (depth, start, 0.05 * dir);
    let mut d = Drag::from_bed(p, bed.clone()).unwrap();
    d.run(5000, &mut |_| {}).unwrap();
    d.result().unwrap()
}

/// Forward from x = 9 mm and backward from the mirror image x = 21 mm through one bed: the drags
/// agree within three combined standard errors; the force on the rod points against its motion.
#[test]
fn dragging_backwards_gives_the_opposite_force() {
    let b = bed(700);
    let fwd = drag(&b, 6e-3, 9e-3, 1.0);
    let back = drag(&b, 6e-3, 21e-3, -1.0);
    let (f, g) = (fwd.measurement, back.measurement);
    eprintln!("forward {:.4e} ± {:.1e} N, backward {:.4e} ± {:.1e} N", f.drag, f.drag_stderr, g.drag, g.drag_stderr);
    assert!(f.drag > 0.0 && g.drag > 0.0, "the drag resists the motion both ways");
    let tol = 3.0 * (f.drag_stderr.powi(2) + g.drag_stderr.powi(2)).sqrt();
    assert!((f.drag - g.drag).abs() < tol, "forward {:.4e}, backward {:.4e}: differ by more than {tol:.2e} N", f.drag, g.drag);
    // F* is the drag over σ0 D W, and its three forms are finite and positive.
    for x in [fwd.f_star.unwrap(), fwd.f_star_formula, fwd.f_star_local] {
        assert!(x.is_finite() && x > 0.0, "{fwd:?}");
    }
}

/// The drag grows with the intruder's depth, beyond the run's error, as the bed's σ_yy does.
/// It does not saturate where σ_yy does: at h/D = 1.5–4.5 the rod lifts a wedge of grains up to
/// the free surface (the shallow failure of a buried anchor), whose weight grows faster than the
/// screened σ_yy. So the check also asserts that F/σ_yy(h) grows from 6 to 18 mm (Janssen's
/// σ_yy alone would keep it constant); the run's own numbers are printed.
#[test]
fn drag_grows_with_depth() {
    let b = bed(1800);
    let profile = b.profile().unwrap();
    let fit = grainlab::analysis::janssen::analyse(&profile).fit.unwrap();
    let runs: Vec<DragResult> = [6e-3, 12e-3, 18e-3].iter().map(|&depth| drag(&b, depth, 9e-3, 1.0)).collect();
    for (r, depth) in runs.iter().zip([6, 12, 18]) {
        eprintln!(
            "depth {depth} mm: F {:.4e} ± {:.1e} N, σ_yy(h) {:.1} Pa, F/(σ_yy(h) D W) {:.2}, I {:.2e} (bed: σ0 {:.1} Pa, y0 {:.2e} m)",
            r.measurement.drag, r.measurement.drag_stderr, r.sigma_yy_at_depth, r.f_star_local, r.inertial_number, fit.sigma0, fit.y0
        );
    }
    let combined = |a: &DragResult, b: &DragResult| 3.0 * a.measurement.drag_stderr.hypot(b.measurement.drag_stderr);
    for w in runs.windows(2) {
        assert!(w[0].sigma_yy_at_depth < w[1].sigma_yy_at_depth, "the bed's σ_yy grows with depth");
        let rise = w[1].measurement.drag - w[0].measurement.drag;
        assert!(
            rise > combined(&w[0], &w[1]),
            "the drag grows with depth: {:.4e} → {:.4e} N",
            w[0].measurement.drag,
            w[1].measurement.drag
        );
    }
    let err = |r: &DragResult| r.f_star_local * r.measurement.drag_stderr / r.measurement.drag;
    let (shallow, deep) = (&runs[0], &runs[2]);
    assert!(
        deep.f_star_local - shallow.f_star_local > 3.0 * err(shallow).hypot(err(deep)),
        "F/(σ_yy(h) D W) grows with depth at h/D ≤ 4.5: {:.2} → {:.2}",
        shallow.f_star_local,
        deep.f_star_local
    );
}
