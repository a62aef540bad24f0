//! The Janssen silo: stress from contacts, force balance, Janssen's theory against the
//! measurement, top load. The 2,000-grain scenes share one pour: the default silo is poured once,
//! the world kept when its pour has settled, and every other case goes on from a copy of that
//! world with its own wall friction or lid (settled again, then the walls slide up and the stress
//! is measured, as after a pour). The deep-column checks (module `full`, in the full tier) run the
//! default 10,000-grain scene.

use grainlab::analysis::field::StressField;
use grainlab::analysis::janssen::{self, Fit, Janssen};
use grainlab::analysis::profile::{Profile, WallMobilization, wall_mobilization};
use grainlab::scene::SceneParams;
use grainlab::scene::silo::{ForceBalance, Phase, Silo, SiloParams};
use grainlab::sim::{STANDARD_GRAVITY, World};
use std::sync::OnceLock;

struct Outcome {
    params: SiloParams,
    profile: Profile,
    /// The Janssen fit, when the profile determines it.
    fit: Option<Fit>,
    k: f64,
    before: WallMobilization,
    after: WallMobilization,
    balance: ForceBalance,
    field: StressField,
}

impl Outcome {
    /// Janssen with the measured K and φ, the wall friction mobilised as measured, and the box's
    /// A/P (consistent with how the stresses are measured; see `Janssen::theory_box`).
    fn theory(&self, mobilized: bool) -> Janssen {
        let p = &self.params;
        let mu = p.wall_friction * if mobilized { self.after.vertical } else { 1.0 };
        Janssen::theory_box(self.profile.packing_fraction, p.material.density, mu, self.k, p.length, p.width)
    }
    /// Mean σ_yy of the deepest slabs below the surface, excluding the two at the floor.
    fn deep_stress(&self) -> f64 {
        let s: Vec<_> = self.profile.slabs.iter().skip(2).filter(|s| s.y_hi <= self.profile.surface).collect();
        let n = (s.len() / 3).max(1);
        s.iter().take(n).map(|s| s.sigma_yy()).sum::<f64>() / n as f64
    }
}

/// The default 2,000-grain silo, poured, and its world when the pour had settled.
fn default_2k() -> &'static (Outcome, World) {
    static O: OnceLock<(Outcome, World)> = OnceLock::new();
    O.get_or_init(|| {
        let mut params = SiloParams::default();
        params.set("count", "2000").unwrap();
        let mut silo = Silo::new(params.clone()).unwrap();
        let mut settled = None;
        silo.run(1000, &mut |s: &Silo| {
            if settled.is_none() && s.mobilization_before.is_some() {
                settled = Some(s.world.clone());
            }
        })
        .unwrap();
        (outcome(params, &silo), settled.expect("the pour settles"))
    })
}

/// A 2,000-grain case going on from the default pour, with `pairs` set (and the lid of the
/// loaded silo if `loaded`).
fn from_default_pour(pairs: &[(&str, &str)], loaded: bool) -> Outcome {
    let settled = default_2k().1.clone();
    let mut params = if loaded { SiloParams::loaded() } else { SiloParams::default() };
    params.set("count", "2000").unwrap();
    params.set_all(pairs.iter().copied()).unwrap();
    let mut silo = Silo::from_settled(params.clone(), settled).unwrap();
    silo.run(1000, &mut |_| {}).unwrap();
    outcome(params, &silo)
}

fn outcome(params: SiloParams, silo: &Silo) -> Outcome {
    let profile = silo.profile().unwrap();
    let analysis = janssen::analyse(&profile);
    let o = Outcome {
        params,
        fit: analysis.fit.clone().ok(),
        k: analysis.k,
        before: silo.mobilization_before.unwrap(),
        after: wall_mobilization(&silo.world, &silo.box_walls().sides()),
        balance: silo.force_balance(),
        field: silo.stress_field().unwrap(),
        profile,
    };
    let (t, tm) = (o.theory(false), o.theory(true));
    eprintln!(
        "silo {} grains μ_w = {} Q0 = {:.1} Pa: φ = {:.4}, H = {:.2} mm, K = {:.3}, mobilised {:.3} → {:.3}, \
         fit {}, theory y0 {:.2} (μ_w) / {:.2} mm (mobilised), σ0 {:.1} / {:.1} Pa, force balance {:+.2e}",
        o.params.count,
        o.params.wall_friction,
        o.profile.top_pressure,
        o.profile.packing_fraction,
        (o.profile.surface - o.profile.floor) * 1e3,
        o.k,
        o.before.vertical,
        o.after.vertical,
        o.fit.map_or("not determined".to_string(), |f| format!(
            "y0 {:.2} ± {:.2} mm, σ0 {:.1} ± {:.1} Pa",
            f.y0 * 1e3,
            f.y0_err * 1e3,
            f.sigma0,
            f.sigma0_err
        )),
        t.y0 * 1e3,
        tm.y0 * 1e3,
        t.sigma0,
        tm.sigma0,
        o.balance.residual()
    );
    for s in &o.profile.slabs {
        eprintln!(
            "  depth {:7.2} mm σ_yy {:8.2} σ_rr {:8.2} K {:.3} wall σ_rr {:8.2} mobilised {:.3} φ {:.3}",
            s.depth * 1e3,
            s.sigma_yy(),
            s.sigma_rr(),
            s.k_local(),
            s.wall_sigma_rr,
            s.wall_mobilized,
            s.packing_fraction
        );
    }
    o
}

/// The default scene, 10,000 grains (a column ≈ 9 y0 tall).
fn default_10k() -> &'static Outcome {
    static O: OnceLock<Outcome> = OnceLock::new();
    O.get_or_init(|| {
        let params = SiloParams::default();
        let mut silo = Silo::new(params.clone()).unwrap();
        silo.run(1000, &mut |_| {}).unwrap();
        outcome(params, &silo)
    })
}

#[test]
fn pour_is_reproducible_from_its_seed() {
    let pour = |seed: &str| {
        let mut p = SiloParams::default();
        p.set_all([("count", "300"), ("seed", seed)]).unwrap();
        let mut s = Silo::new(p).unwrap();
        while s.phase() == Phase::Pouring {
            s.advance(500).unwrap();
        }
        s.world.state_hash()
    };
    assert_eq!(pour("5"), pour("5"));
    assert_ne!(pour("5"), pour("6"));
}

#[test]
fn settled_silo_floor_and_wall_friction_carry_the_weight() {
    let b = default_2k().0.balance;
    assert!(
        b.residual().abs() < 0.005,
        "floor {:.5} N + wall friction {:.5} N vs weight {:.5} N: {:+.3e}",
        b.floor,
        b.wall_friction,
        b.weight,
        b.residual()
    );
    assert!(b.wall_friction > 0.1 * b.weight, "the walls carry part of the weight");
}

#[test]
fn mobilization_raises_wall_friction_towards_the_cone() {
    let o = &default_2k().0;
    assert!(o.after.vertical > 2.0 * o.before.vertical, "{:?} → {:?}", o.before, o.after);
}

#[test]
fn frictionless_walls_give_a_hydrostatic_profile() {
    let o = from_default_pour(&[("wall_friction", "0")], false);
    let p = &o.profile;
    let rho_g = o.params.material.density * STANDARD_GRAVITY;
    let mut worst: f64 = 0.0;
    for s in p.slabs.iter().filter(|s| s.y_hi <= p.surface && s.depth > 2.0 * o.params.slab) {
        let hydro = p.packing_fraction * rho_g * s.depth;
        worst = worst.max((s.sigma_yy() / hydro - 1.0).abs());
    }
    assert!(worst < 0.05, "largest departure from φρg·depth: {:.1} %", 100.0 * worst);
}

#[test]
fn raising_wall_friction_lowers_the_saturation_stress() {
    let low = from_default_pour(&[("wall_friction", "0.2")], false);
    let high = from_default_pour(&[("wall_friction", "0.8")], false);
    assert!(high.deep_stress() < 0.9 * low.deep_stress(), "μ_w 0.8: {:.1} Pa, μ_w 0.2: {:.1} Pa", high.deep_stress(), low.deep_stress());
}

#[test]
fn top_load_decays_towards_the_saturation_stress() {
    let o = from_default_pour(&[], true);
    let p = &o.profile;
    let q0 = p.top_pressure;
    assert!((q0 / o.params.top_pressure - 1.0).abs() < 0.03, "lid pressure {q0:.1} Pa vs target {:.1}", o.params.top_pressure);
    let t = o.theory(true);
    let under: Vec<_> = p.slabs.iter().filter(|s| s.y_hi <= p.surface).collect();
    let rms = (under.iter().map(|s| (s.sigma_yy() - t.sigma_yy(s.depth, q0)).powi(2)).sum::<f64>() / under.len() as f64).sqrt();
    let peak = under.iter().map(|s| s.sigma_yy()).fold(0.0, f64::max);
    let base = under.first().unwrap().sigma_yy();
    eprintln!(
        "loaded: Q0 {q0:.1} Pa, theory σ0 {:.1} Pa, rms departure {:.1} Pa ({:.1} % of Q0), peak {peak:.1} Pa, base {base:.1} Pa, overshoot of the base over σ0: {:+.1} %",
        t.sigma0,
        rms,
        100.0 * rms / q0,
        100.0 * (base / t.sigma0 - 1.0)
    );
    // The shallowest slab carries the lid's pressure; the theory's curve goes from Q0 to σ0.
    let top = under.last().unwrap().sigma_yy();
    assert!((top / q0 - 1.0).abs() < 0.25, "top slab {top:.1} Pa vs Q0 {q0:.1} Pa");
    // Q0 = 2 σ0 (estimated): the stress relaxes with depth, by Janssen to σ0 + (Q0 − σ0) e^{−H/y0}
    // near the floor (about half of Q0 with the mobilised theory at 2,000 grains); 0.75 Q0 leaves
    // room for the scatter of a slab.
    let bottom = o.deep_stress();
    assert!(bottom < 0.75 * q0, "the deep stress {bottom:.1} Pa has not relaxed from Q0 = {q0:.1} Pa");
    assert!(rms < 0.25 * q0, "profile departs from Janssen's curve by {rms:.1} Pa rms");
}

/// The deep column (the default 10,000-grain scene, poured, about 4 minutes of one core): the full
/// tier (`./scripts/test.sh --full`) runs these, the everyday one leaves them out.
mod full {
    use super::*;

    /// In the deep default column the fitted y0 (and σ0) agree with Janssen's, computed from the
    /// measured K, φ and mobilised wall friction.
    #[test]
    fn fitted_y0_matches_janssen_with_the_mobilised_friction() {
        let o = default_10k();
        let t = o.theory(true);
        let fit = o.fit.expect("the deep column determines the fit");
        let err0 = (fit.sigma0 / t.sigma0 - 1.0).abs();
        assert!(err0 < 0.15, "σ0 fit {:.1} Pa vs theory {:.1} Pa", fit.sigma0, t.sigma0);
        let err = (fit.y0 / t.y0 - 1.0).abs();
        assert!(err < 0.15, "y0 fit {:.3e} ± {:.1e} m vs theory {:.3e} m: {:.1} %", fit.y0, fit.y0_err, t.y0, 100.0 * err);
    }

    /// The default scene (10,000 grains): σ_yy rises monotonically and saturates — no mid-depth peak.
    /// Slab values scatter by ±5–8 %, so the profile is smoothed over three slabs (12 mm). The
    /// protocols this scene avoids (floor lowered, or walls slid by only 0.1 d) give a deep/peak ratio
    /// near 0.6 and a fall of 40 % with depth (docs/silo.md); the thresholds 0.85 and
    /// 15 % separate those from a saturating profile.
    #[test]
    fn default_silo_saturates_without_a_mid_depth_peak() {
        let o = default_10k();
        let p = &o.profile;
        let under: Vec<_> = p.slabs.iter().filter(|s| s.y_hi <= p.surface).collect();
        let smooth: Vec<f64> =
            (1..under.len() - 1).map(|k| (under[k - 1].sigma_yy() + under[k].sigma_yy() + under[k + 1].sigma_yy()) / 3.0).collect();
        let peak = smooth.iter().copied().fold(0.0, f64::max);
        let n = smooth.len() / 3;
        let deep = smooth[1..1 + n].iter().sum::<f64>() / n as f64;
        eprintln!("smoothed: peak {peak:.1} Pa, deepest third {deep:.1} Pa ({:.3})", deep / peak);
        assert!(deep > 0.85 * peak, "deep stress {deep:.1} Pa below the peak {peak:.1} Pa: a mid-depth peak");
        // Saturation: across the deepest third the smoothed stress changes by less than 10 %.
        let (a, b) = (smooth[1], smooth[1 + n]);
        assert!((a / b - 1.0).abs() < 0.1, "σ_yy {a:.1} Pa vs {b:.1} Pa across the deepest third: not saturated");
        // Monotone within the scatter: no smoothed slab falls 15 % below a shallower one.
        let mut shallow_max: f64 = 0.0;
        for s in smooth.iter().rev() {
            assert!(*s > 0.85 * shallow_max, "σ_yy falls with depth: {s:.1} Pa below {shallow_max:.1} Pa");
            shallow_max = shallow_max.max(*s);
        }
    }

    /// The stress field of the default scene in its saturated part (deeper than 3 y0, above the two
    /// slabs at the floor): at the side walls x = 0 and x = L the major principal direction turns
    /// away from the vertical, to opposite sides (arching by the wall friction), while the middle
    /// column's direction scatters about the vertical. Each column has about 30 cells, whose angles
    /// scatter far more in the middle than at the walls; the thresholds (30° at the walls, 15°
    /// between the mirror images, 30° in the middle) sit several standard errors of the columns'
    /// means away from what arching, and its absence, give (the test prints the means).
    #[test]
    fn the_major_direction_turns_away_from_the_vertical_at_the_walls() {
        let o = default_10k();
        let (f, p) = (&o.field, &o.profile);
        let y0 = o.fit.expect("the default scene determines y0").y0;
        let g = &f.grid;
        let column = |ix: usize| -> (f64, usize) {
            let a: Vec<f64> = (0..g.ny)
                .map(|iy| f.cell(ix, iy))
                .filter(|c| c.y + 0.5 * g.cell_y <= p.surface && p.surface - c.y > 3.0 * y0 && c.y - g.y0 > 2.0 * g.cell_y)
                .map(|c| c.angle_deg)
                .collect();
            (a.iter().sum::<f64>() / a.len() as f64, a.len())
        };
        let ((left, n), (right, _), (middle, _)) = (column(0), column(g.nx - 1), column(g.nx / 2));
        eprintln!("major direction from the vertical: x = 0 wall {left:.1}°, middle {middle:.1}°, x = L wall {right:.1}° ({n} cells each)");
        assert!(n >= 15, "{n} cells in the saturated part");
        assert!(left > 30.0 && right < -30.0, "the walls' columns lean {left:.1}° and {right:.1}°");
        assert!((left + right).abs() < 15.0, "mirror images: {left:.1}° and {right:.1}°");
        assert!(middle.abs() < 30.0, "the middle column leans {middle:.1}°");
    }
}
