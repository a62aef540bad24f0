//! The drag scene at small size: dragging backwards gives the opposite force, the drag grows
//! with depth and deep in the bed saturates as σ_yy does (module `full`, in the full tier), and
//! with frictionless walls it follows the local vertical stress. The drags of one check share a
//! bed: in the everyday tier a prepared bed of data/states/, which the full tier pours again.

use grainlab::analysis::janssen;
use grainlab::scene::SceneParams;
use grainlab::scene::drag::{Drag, DragParams, DragResult};
use grainlab::scene::silo::{Silo, SiloParams};

/// A bed of `count` grains in a 30 × 10 mm box, poured and measured.
fn bed(count: u64) -> Silo {
    bed_with(&[("count", count.to_string().as_str()), ("length", "0.03")])
}

/// A bed with the drag scene's defaults and `keys`, poured and measured.
fn bed_with(keys: &[(&str, &str)]) -> Silo {
    let mut silo = Silo::new(bed_params(keys)).unwrap();
    silo.run(2000, &mut |_| {}).unwrap();
    silo
}

/// The bed of the drag scene's defaults with `keys`.
fn bed_params(keys: &[(&str, &str)]) -> SiloParams {
    let mut p = DragParams::default();
    p.set_all(keys.iter().copied()).unwrap();
    p.bed
}

/// The prepared beds of data/states/ (`scripts/make-states.sh`), each with the keys it was made
/// with: the everyday tests start from them, `full::stored_beds_are_fresh_pours` pours them again.
const STORED: [(&str, &[(&str, &str)]); 3] = [
    ("drag-bed-700", &[("count", "700"), ("length", "0.03")]),
    ("drag-bed-1800", &[("count", "1800"), ("length", "0.03")]),
    ("drag-bed-3600-frictionless-walls", &[("count", "3600"), ("length", "0.06"), ("wall_friction", "0")]),
];

/// The stored bed `name` (of [`STORED`]), refused unless made with its keys and under the
/// physics of today's golden hash: it then holds the bits `bed_with` would pour.
fn stored_bed(name: &str) -> Silo {
    let (_, keys) = STORED.iter().find(|(n, _)| *n == name).expect("a stored bed");
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/states");
    let readme = std::fs::read_to_string(dir.join("README.md")).unwrap();
    let golden = format!("{:#x}", grainlab::scene::silo::GOLDEN_3000);
    assert!(
        readme.replace('_', "").contains(&format!("**{golden}**")),
        "data/states/ was made under another golden hash than today's {golden}: run scripts/make-states.sh"
    );
    let path = dir.join(format!("{name}.state"));
    let (scene, silo) = Silo::load_state(&std::fs::read(&path).unwrap(), &path.display().to_string(), None).unwrap();
    assert_eq!(scene, "silo");
    assert_eq!(silo.params, bed_params(keys), "{name}.state holds another bed: run scripts/make-states.sh");
    assert_eq!(silo.phase(), grainlab::scene::silo::Phase::Done, "{name}.state is a finished bed");
    silo
}

/// A 4 mm rod dragged 12 mm at 0.05 m/s through a copy of `bed`, its centre `depth` below the
/// surface, starting at `start` and moving along `dir` (±1).
fn drag(bed: &Silo, depth: f64, start: f64, dir: f64) -> DragResult {
    drag_with(bed, depth, start, dir, &[])
}

/// `drag` with more drag keys (`intruder_friction`, …).
fn drag_with(bed: &Silo, depth: f64, start: f64, dir: f64, keys: &[(&str, &str)]) -> DragResult {
    let mut p = DragParams::default();
    p.bed = bed.params.clone();
    p.set_all([("intruder_diameter", "4e-3"), ("drag_distance", "0.012"), ("sample_every", "5")]).unwrap();
    p.set_all(keys.iter().copied()).unwrap();
    (p.depth, p.start, p.speed) = (depth, start, 0.05 * dir);
    let mut d = Drag::from_bed(p, bed.clone()).unwrap();
    d.run(5000, &mut |_| {}).unwrap();
    d.result().unwrap()
}

/// The grains pass the drag on to the container: over the window, the walls' mean force along
/// the motion (end walls, side walls' friction, floor's friction) equals the drag within its
/// standard error, since what is left is the bed's mean rate of change of momentum. Returns
/// the budget's line for the log.
fn budget_closes(r: &DragResult) -> String {
    let (m, b) = (&r.measurement, r.measurement.budget.expect("a grainlab drag records the walls' forces"));
    let total = b.ends + b.sides + b.floor;
    assert!(
        (total - m.drag).abs() < m.drag_stderr,
        "the walls take {total:.4e} N along the motion (ends {:.3e}, sides {:.3e}, floor {:.3e}), the drag is {:.4e} ± {:.1e} N",
        b.ends,
        b.sides,
        b.floor,
        m.drag,
        m.drag_stderr
    );
    format!(
        "to the end walls {:.3e} N, side walls {:.3e}, floor {:.3e} (sum − F = {:.1e}); floor's share of the load {:.3}",
        b.ends,
        b.sides,
        b.floor,
        total - m.drag,
        b.floor_share
    )
}

/// The rod goes into the bed's own world: the grains it overlaps are removed, the others keep
/// their order, and every contact among them and with the walls keeps its tangential spring to
/// the bit (the wall friction the walls mobilised stays mobilised); the clock goes on.
#[test]
fn the_rod_goes_in_keeping_every_other_contacts_spring() {
    let b = stored_bed("drag-bed-700");
    let old = b.world.clone();
    let mut p = DragParams::default();
    p.bed = b.params.clone();
    p.set_all([("intruder_diameter", "4e-3"), ("drag_distance", "0.012"), ("intruder_depth", "6e-3"), ("intruder_start", "9e-3")]).unwrap();
    let d = Drag::from_bed(p, b).unwrap();
    assert_eq!(d.phase(), grainlab::scene::drag::DragPhase::Settling, "the rod is in, no step taken");
    let new = d.current_world();
    assert_eq!((new.steps(), new.time()), (old.steps(), old.time()), "the bed's clock goes on");
    let rod = &new.bodies()[0];
    let q = old.particles();
    let mut map = vec![None; q.len()];
    let mut next = 0u32;
    for i in 0..q.len() {
        if rod.gap(q.x[i], q.radius[i]) >= 0.0 {
            map[i] = Some(next);
            next += 1;
        }
    }
    let removed = q.len() - next as usize;
    assert!(removed > 5 && new.particles().len() == next as usize, "{removed} grains removed");
    for i in 0..q.len() {
        if let Some(k) = map[i] {
            assert_eq!(new.particles().x[k as usize], q.x[i], "grain {i} kept where it was");
        }
    }
    // Every touching contact of the old bed between kept grains (grain–grain, grain–wall) is
    // in the new lists with its spring, bit for bit.
    let springs = |l: &grainlab::sim::neighbour::PairList| -> Vec<((u32, u32), [u64; 3])> {
        (0..l.len())
            .filter(|&k| l.hist[k] != grainlab::Vec3::ZERO)
            .map(|k| ((l.first[k], l.second[k]), l.hist[k].to_array().map(f64::to_bits)))
            .collect()
    };
    let mut checked = [0usize; 2];
    for (n, (old_list, new_list, grains_first)) in
        [(old.pairs(), new.pairs(), true), (old.wall_pairs(), new.wall_pairs(), false)].into_iter().enumerate()
    {
        let now = springs(new_list);
        for ((a, b), h) in springs(old_list) {
            let a2 = if grains_first { map[a as usize] } else { Some(a) };
            let Some((a2, b2)) = a2.zip(map[b as usize]) else { continue };
            let found = now.iter().find(|(key, _)| *key == (a2, b2)).map(|(_, h)| *h);
            assert_eq!(found, Some(h), "the spring of ({a}, {b}), now ({a2}, {b2})");
            checked[n] += 1;
        }
    }
    eprintln!("{removed} grains removed; springs kept: {} grain–grain, {} grain–wall", checked[0], checked[1]);
    assert!(checked[0] > 500 && checked[1] > 50, "{checked:?}");
}

/// The stress field around the moving rod, sampled in its frame every 20 steps over the steady
/// window: sampling it changes no number of the run (the force record is the same to the bit as
/// without it), and it shows the passive zone the rod pushes ahead: at the rod's depth σ_xx
/// within a diameter ahead of it is more than three times σ_xx behind, where the grains lose
/// contact with its back, and more than twice the bed's σ_yy there at rest (a wall pushed into
/// a cohesionless bed meets Rankine's passive pressure, (1 + sin φ)/(1 − sin φ) ≈ 3 times the
/// vertical stress at φ ≈ 30°; the factor of two leaves room for the arching in this small box).
#[test]
fn the_rod_compresses_the_grains_ahead_of_it() {
    let b = stored_bed("drag-bed-700");
    let run = |every: &str| {
        let mut p = DragParams::default();
        p.bed = b.params.clone();
        p.set_all([("intruder_diameter", "4e-3"), ("drag_distance", "0.012"), ("sample_every", "5"), ("field_every", every)]).unwrap();
        (p.depth, p.start, p.speed) = (6e-3, 9e-3, 0.05);
        let mut d = Drag::from_bed(p, b.clone()).unwrap();
        d.run(5000, &mut |_| {}).unwrap();
        d
    };
    let (plain, sampled) = (run("0"), run("20"));
    assert_eq!(plain.samples, sampled.samples, "sampling the field changes no force");
    assert_eq!(plain.field.samples(), 0);
    let field = sampled.field.field().expect("sampled");
    let stress = match sampled.outputs().unwrap().summary.get("stress_around_intruder") {
        Some(grainlab::scene::outputs::Entry::Map(m)) => m.clone(),
        other => panic!("{other:?}"),
    };
    let num = |k: &str| match stress.get(k) {
        Some(grainlab::scene::outputs::Entry::Num(x)) => *x,
        other => panic!("{k}: {other:?}"),
    };
    let (ahead, behind) = (num("sigma_xx_ahead"), num("sigma_xx_behind"));
    let at_rest = sampled.result().unwrap().sigma_yy_at_depth;
    eprintln!(
        "{} samples on {} × {} cells: σ_xx {ahead:.1} Pa ahead, {behind:.1} Pa behind; σ_yy at rest {at_rest:.1} Pa",
        sampled.field.samples(),
        field.grid.nx,
        field.grid.ny
    );
    assert!(sampled.field.samples() > 50);
    assert!(ahead > 3.0 * behind, "σ_xx {ahead:.1} Pa ahead, {behind:.1} Pa behind");
    assert!(ahead > 2.0 * at_rest, "σ_xx ahead {ahead:.1} Pa, σ_yy at rest {at_rest:.1} Pa");
    // Placed in the box where the rod ended, the field keeps its tensors; dragged the other way
    // (from the mirror image of the start), its frame is mirrored, and in the box the compressed
    // side is again the one the rod moves towards (x below the rod's).
    let placed = sampled.field_in_box().unwrap();
    let x_end = sampled.current_world().bodies()[0].position.x;
    assert_eq!((placed.sigma.clone(), placed.grid.x0), (field.sigma.clone(), field.grid.x0 + x_end));
    let mut p = sampled.params.clone();
    (p.start, p.speed) = (21e-3, -0.05);
    let mut back = Drag::from_bed(p, b.clone()).unwrap();
    back.run(5000, &mut |_| {}).unwrap();
    let placed = back.field_in_box().unwrap();
    let g = placed.grid;
    let x_rod = back.current_world().bodies()[0].position.x;
    let row = ((back.profile.as_ref().unwrap().0.surface - 6e-3 - g.y0) / g.cell_y).floor() as usize;
    let side = |towards: bool| {
        let cells: Vec<f64> = (0..g.nx)
            .map(|ix| placed.cell(ix, row))
            .filter(|c| if towards { c.x < x_rod - 2e-3 && c.x >= x_rod - 6e-3 } else { c.x > x_rod + 2e-3 && c.x <= x_rod + 6e-3 })
            .map(|c| c.sigma.col(0).x)
            .collect();
        cells.iter().sum::<f64>() / cells.len() as f64
    };
    let (towards, away) = (side(true), side(false));
    eprintln!("dragged back: σ_xx {towards:.1} Pa on the side it moves to, {away:.1} Pa behind");
    assert!(towards > 3.0 * away, "{towards:.1} against {away:.1} Pa");
}

/// The bed with the rod in and settled, as the drag starts, is in equilibrium: the floor's push,
/// the walls' friction and the rod's support carry the grains' weight within 1 % (what is left
/// is the grains' residual acceleration under the settling threshold). The rod holds up part of
/// it, and the bed's profile with the rod is measured.
#[test]
fn the_bed_at_rest_with_the_rod_carries_its_weight() {
    let b = stored_bed("drag-bed-700");
    let mut p = DragParams::default();
    p.bed = b.params.clone();
    p.set_all([("intruder_diameter", "4e-3"), ("drag_distance", "0.012"), ("intruder_depth", "6e-3"), ("intruder_start", "9e-3")]).unwrap();
    let mut d = Drag::from_bed(p, b).unwrap();
    d.prepare().unwrap();
    let a = d.at_rest.as_ref().expect("measured as the drag starts");
    let sum = a.floor + a.wall_friction + a.intruder;
    eprintln!(
        "weight {:.4e} N: floor {:.4e}, walls' friction {:.4e}, rod {:.4e} (sum/weight − 1 = {:.1e}); floor's share {:.3}",
        a.weight,
        a.floor,
        a.wall_friction,
        a.intruder,
        sum / a.weight - 1.0,
        a.floor_share()
    );
    assert!((sum / a.weight - 1.0).abs() < 0.01, "{a:?}");
    assert!(a.intruder > 0.01 * a.weight, "the rod holds grains up: {:.3e} of {:.3e} N", a.intruder, a.weight);
    let (profile, _) = a.analysis().expect("a profile");
    assert!(profile.slabs.len() > 3);
}

/// Forward from x = 9 mm and backward from the mirror image x = 21 mm through one bed: the drags
/// agree within three combined standard errors; the force on the rod points against its motion.
#[test]
fn dragging_backwards_gives_the_opposite_force() {
    let b = stored_bed("drag-bed-700");
    let fwd = drag(&b, 6e-3, 9e-3, 1.0);
    let back = drag(&b, 6e-3, 21e-3, -1.0);
    let (f, g) = (fwd.measurement, back.measurement);
    eprintln!("forward {:.4e} ± {:.1e} N, backward {:.4e} ± {:.1e} N", f.drag, f.drag_stderr, g.drag, g.drag_stderr);
    eprintln!("forward: {}\nbackward: {}", budget_closes(&fwd), budget_closes(&back));
    assert!(f.drag > 0.0 && g.drag > 0.0, "the drag resists the motion both ways");
    let tol = 3.0 * (f.drag_stderr.powi(2) + g.drag_stderr.powi(2)).sqrt();
    assert!((f.drag - g.drag).abs() < tol, "forward {:.4e}, backward {:.4e}: differ by more than {tol:.2e} N", f.drag, g.drag);
    // F* is the drag over σ0 D W, and its three forms are finite and positive.
    for x in [fwd.f_star.unwrap(), fwd.f_star_formula, fwd.f_star_local] {
        assert!(x.is_finite() && x > 0.0, "{fwd:?}");
    }
}

/// Near the surface the drag grows with the intruder's depth faster than the bed's σ_yy: from 6
/// to 18 mm (h/D = 1.5–4.5) F rises at each depth, its slope against depth is beyond three of its
/// standard errors, and F/σ_yy(h) grows beyond its error, which a drag
/// set by the local stress would keep constant; the check asserts both. At this depth the rod's
/// failure zone reaches the top of the bed, as over a shallow anchor: even under a piston lid the
/// drag grows through a saturated σ_yy (docs/drag.md, "Depth"). Deeper, it
/// saturates (`deep_in_the_bed_the_drag_saturates`). The run's own numbers and where its drag
/// goes (in this 30 mm box, nearly all to the far end wall) are printed.
#[test]
fn drag_grows_with_depth() {
    let b = stored_bed("drag-bed-1800");
    let profile = b.profile().unwrap();
    let fit = grainlab::analysis::janssen::analyse(&profile).fit.unwrap();
    let rest = b.force_balance();
    eprintln!("the bed at rest: the floor carries {:.3} of the load", rest.floor_share());
    let runs: Vec<DragResult> = [6e-3, 12e-3, 18e-3].iter().map(|&depth| drag(&b, depth, 9e-3, 1.0)).collect();
    for (r, depth) in runs.iter().zip([6, 12, 18]) {
        eprintln!(
            "depth {depth} mm: F {:.4e} ± {:.1e} N, σ_yy(h) {:.1} Pa, F/(σ_yy(h) D W) {:.2}, I {:.2e} (bed: σ0 {:.1} Pa, y0 {:.2e} m)",
            r.measurement.drag, r.measurement.drag_stderr, r.sigma_yy_at_depth, r.f_star_local, r.inertial_number, fit.sigma0, fit.y0
        );
        eprintln!("  {}", budget_closes(r));
    }
    for w in runs.windows(2) {
        assert!(w[0].sigma_yy_at_depth < w[1].sigma_yy_at_depth, "the bed's σ_yy grows with depth");
        assert!(
            w[1].measurement.drag > w[0].measurement.drag,
            "the drag rises at each depth: {:.4e} → {:.4e} N",
            w[0].measurement.drag,
            w[1].measurement.drag
        );
    }
    // The weighted least-squares slope of F against depth over the three runs exceeds three of
    // its standard errors (weights 1/σ²).
    let pts: Vec<(f64, f64, f64)> =
        runs.iter().zip([6e-3, 12e-3, 18e-3]).map(|(r, h)| (h, r.measurement.drag, r.measurement.drag_stderr)).collect();
    let sw: f64 = pts.iter().map(|p| p.2.powi(-2)).sum();
    let hm = pts.iter().map(|p| p.0 * p.2.powi(-2)).sum::<f64>() / sw;
    let fm = pts.iter().map(|p| p.1 * p.2.powi(-2)).sum::<f64>() / sw;
    let sxx: f64 = pts.iter().map(|p| (p.0 - hm).powi(2) * p.2.powi(-2)).sum();
    let slope = pts.iter().map(|p| (p.0 - hm) * (p.1 - fm) * p.2.powi(-2)).sum::<f64>() / sxx;
    let slope_err = sxx.powf(-0.5);
    eprintln!("dF/dh = {slope:.3} ± {slope_err:.3} N/m");
    assert!(slope > 3.0 * slope_err, "the drag grows with depth: dF/dh = {slope:.3} ± {slope_err:.3} N/m");
    let err = |r: &DragResult| r.f_star_local * r.measurement.drag_stderr / r.measurement.drag;
    let (shallow, deep) = (&runs[0], &runs[2]);
    assert!(
        deep.f_star_local - shallow.f_star_local > 3.0 * err(shallow).hypot(err(deep)),
        "F/(σ_yy(h) D W) grows with depth at h/D ≤ 4.5: {:.2} → {:.2}",
        shallow.f_star_local,
        deep.f_star_local
    );
}

/// The control of `drag_grows_with_depth`: with frictionless walls (μ_w = 0, the rod's μ_i = 0.5)
/// nothing screens the bed's weight, so σ_yy grows as ρ φ g h, and the walls can take the drag
/// only by their normal forces. There the drag follows the local vertical stress: F/(σ_yy(h) D W)
/// is the same at 12 and 18 mm (h/D = 3 and 4.5) within three combined standard errors, the drag
/// linear in the pressure around the rod (Seguin, Bertho, Gondret & Crassous, PRL 107, 048001,
/// 2011). A 3,600-grain bed in a 60 × 10 mm box.
#[test]
fn with_frictionless_walls_the_drag_follows_the_local_stress() {
    let b = stored_bed("drag-bed-3600-frictionless-walls");
    let runs: Vec<DragResult> = [12e-3, 18e-3].iter().map(|&h| drag_with(&b, h, 9e-3, 1.0, &[("intruder_friction", "0.5")])).collect();
    let err = |r: &DragResult| r.f_star_local * r.measurement.drag_stderr / r.measurement.drag;
    for (r, depth) in runs.iter().zip([12, 18]) {
        eprintln!(
            "depth {depth} mm: F {:.4e} ± {:.1e} N, σ_yy(h) {:.1} Pa, F/(σ_yy(h) D W) {:.2} ± {:.2}",
            r.measurement.drag,
            r.measurement.drag_stderr,
            r.sigma_yy_at_depth,
            r.f_star_local,
            err(r)
        );
        eprintln!("  {}", budget_closes(r));
    }
    let (a, c) = (&runs[0], &runs[1]);
    assert!(
        c.sigma_yy_at_depth > 1.3 * a.sigma_yy_at_depth,
        "unscreened, σ_yy grows with depth: {:.1} → {:.1} Pa",
        a.sigma_yy_at_depth,
        c.sigma_yy_at_depth
    );
    assert!(
        c.measurement.drag > a.measurement.drag + 3.0 * a.measurement.drag_stderr.hypot(c.measurement.drag_stderr),
        "and so does the drag"
    );
    let tol = 3.0 * err(a).hypot(err(c));
    assert!(
        (c.f_star_local - a.f_star_local).abs() < tol,
        "F/(σ_yy(h) D W) {:.2} at 12 mm and {:.2} at 18 mm differ by more than {tol:.2}",
        a.f_star_local,
        c.f_star_local
    );
}

/// The deep bed (6,000 grains poured, four drags: about 3 minutes of two cores): in the full tier
/// (`./scripts/test.sh --full`), not the everyday one.
mod full {
    use super::*;

    /// Deep in the bed the drag saturates, as the screened σ_yy does. A 6,000-grain bed 150 mm deep
    /// in a 30 × 10 mm box (y0 ≈ 11 mm); the 4 mm rod at 10, 40, 70 and 100 mm (h/D = 2.5 to 25).
    /// The bed's fitted profile has saturated at 40 mm: it is more than 3 y0 deep, where σ_yy is
    /// within 5 % of σ0. The drag grows from 10 to 40 mm beyond three combined errors; from 40 mm to
    /// 70 and to 100 mm it changes by less than three combined errors. Unscreened weight (σ_yy ∝ h)
    /// would have raised it from 40 to 100 mm twice as much as from 10 to 40 mm: the check rejects
    /// that growth by three combined errors too. The drag saturates deeper than σ_yy does: at
    /// h/D ≲ 5 it grows faster than σ_yy (`drag_grows_with_depth`), as over a shallow anchor whose
    /// failure zone reaches the top. The drags run at once.
    #[test]
    fn deep_in_the_bed_the_drag_saturates() {
        let b = bed(6000);
        let fit = grainlab::analysis::janssen::analyse(&b.profile().unwrap()).fit.unwrap();
        let depths = [10e-3, 40e-3, 70e-3, 100e-3];
        let runs: Vec<DragResult> = std::thread::scope(|s| {
            let b = &b;
            let handles: Vec<_> = depths.iter().map(|&h| s.spawn(move || drag(b, h, 9e-3, 1.0))).collect();
            handles.into_iter().map(|h| h.join().unwrap()).collect()
        });
        let rest = b.force_balance();
        eprintln!("the bed: σ0 {:.1} Pa, y0 {:.2e} m; at rest the floor carries {:.3} of the load", fit.sigma0, fit.y0, rest.floor_share());
        for (r, h) in runs.iter().zip(depths) {
            eprintln!(
                "depth {:.0} mm: F {:.4e} ± {:.1e} N, fitted σ_yy(h) {:.1} Pa, measured {:.1} Pa",
                h * 1e3,
                r.measurement.drag,
                r.measurement.drag_stderr,
                janssen::curve(fit.sigma0, fit.y0, 0.0, h),
                r.sigma_yy_at_depth
            );
            eprintln!("  {}", budget_closes(r));
        }
        assert!(depths[1] > 3.0 * fit.y0, "the bed's σ_yy has saturated at 40 mm (y0 = {:.2e} m)", fit.y0);
        let (f, e): (Vec<f64>, Vec<f64>) = runs.iter().map(|r| (r.measurement.drag, r.measurement.drag_stderr)).unzip();
        let rise_shallow = f[1] - f[0];
        assert!(rise_shallow > 3.0 * e[0].hypot(e[1]), "F grows from 10 to 40 mm: {:.4e} → {:.4e} N", f[0], f[1]);
        for k in [2, 3] {
            let tol = 3.0 * e[1].hypot(e[k]);
            assert!(
                (f[k] - f[1]).abs() < tol,
                "F saturates: {:.4e} N at 40 mm, {:.4e} at {:.0} mm (tolerance {tol:.1e})",
                f[1],
                f[k],
                depths[k] * 1e3
            );
        }
        // σ_yy ∝ h would raise F by 2 (F(40) − F(10)) from 40 to 100 mm; 3 F(40) − 2 F(10) − F(100)
        // has the standard error √(4 e10² + 9 e40² + e100²).
        let (unscreened, rise_deep) = (2.0 * rise_shallow, f[3] - f[1]);
        assert!(
            unscreened - rise_deep > 3.0 * (4.0 * e[0].powi(2) + 9.0 * e[1].powi(2) + e[3].powi(2)).sqrt(),
            "F's rise from 40 to 100 mm, {rise_deep:.3e} N, is told apart from an unscreened one, {unscreened:.3e} N"
        );
    }

    /// Each stored bed of data/states/ is what a fresh pour with its keys gives, to the byte: the
    /// everyday tests that start from them so test what a pour would have given.
    #[test]
    fn stored_beds_are_fresh_pours() {
        std::thread::scope(|s| {
            for (name, keys) in STORED {
                s.spawn(move || {
                    let fresh = bed_with(keys).save_state("silo").unwrap();
                    let stored = stored_bed(name).save_state("silo").unwrap();
                    assert!(fresh == stored, "{name}.state is not what a fresh pour gives: run scripts/make-states.sh");
                });
            }
        });
    }
}
