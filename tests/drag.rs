//! The drag scene at small size: a run end to end, dragging backwards gives the opposite force,
//! and the drag grows with depth and saturates, as the bed's σ_yy does (Janssen's screening).
//! The drags of one check share a bed (poured once).

use grainlab::scene::SceneParams;
use grainlab::scene::drag::{Drag, DragParams, DragResult};
use grainlab::scene::silo::Silo;
use std::sync::OnceLock;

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

fn shallow_bed() -> &'static Silo {
    static B: OnceLock<Silo> = OnceLock::new();
    B.get_or_init(|| {
        bed(700)
    })
}

/// Forward from x = 9 mm and backward from the mirror image x = 21 mm through one bed: the drags
/// agree within three combined standard errors; the force on the rod points against its motion.
#[test]
fn dragging_backwards_gives_the_opposite_force() {
    let b = shallow_bed();
    let fwd = drag(b, 6e-3, 9e-3, 1.0);
    let back = drag(b, 6e-3, 21e-3, -1.0);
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

/// Janssen's screening: the drag grows with depth near the surface and saturates below a few
/// y0, as σ_yy does. In a column ≈ 4 y0 deep: F(6 mm) < F(12 mm), and F(18 mm) and F(24 mm) agree
/// within three combined errors while both exceed F(6 mm).
#[test]
fn drag_grows_with_depth_and_saturates() {
    static B: OnceLock<Silo> = OnceLock::new();
    let b = B.get_or_init(|| {
        bed(1800)
    });
    let (profile, analysis) = (b.profile().unwrap(), grainlab::analysis::janssen::analyse(&b.profile().unwrap()));
    eprintln!("DEBUG bed surface {:.4} floor {:.4} fit {:?} k {}", profile.surface, profile.floor, analysis.fit, analysis.k);
    for s in &profile.slabs { eprintln!("DEBUG slab depth {:.4} σyy {:.1} mob {:.3}", s.depth, s.sigma_yy(), s.wall_mobilized); }
    let f: Vec<(f64, f64)> = [6e-3, 12e-3, 18e-3, 24e-3]
        .iter()
        .map(|&depth| {
            let r = drag(b, depth, 9e-3, 1.0);
            eprintln!("DEBUG depth {depth}: F {:.4e} ± {:.1e}, σyy(depth) {:.1}, F*local {:.3}, F* {:?}, I {:.3e}, lift {:.3e}", r.measurement.drag, r.measurement.drag_stderr, r.sigma_yy_at_depth, r.f_star_local, r.f_star, r.inertial_number, r.measurement.lift);
            let m = r.measurement;
            (m.drag, m.drag_stderr)
        })
        .collect();
    eprintln!("drag against depth 6/12/18/24 mm: {f:?}");
    let combined = |a: (f64, f64), b: (f64, f64)| 3.0 * (a.1 * a.1 + b.1 * b.1).sqrt();
    assert!(f[1].0 - f[0].0 > combined(f[0], f[1]), "the drag grows from 6 to 12 mm: {f:?}");
    assert!((f[3].0 - f[2].0).abs() < combined(f[2], f[3]), "saturated from 18 to 24 mm: {f:?}");
    assert!(f[2].0 > f[0].0 && f[3].0 > f[0].0, "{f:?}");
}
