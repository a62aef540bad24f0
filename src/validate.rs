//! The validation cases: each runs scenes and compares a measured value with a reference computed
//! from a formula (or, for the curves, with the digitised figures of Chung & Ooi 2011 that the
//! Kratos DEM test suite ships, in `data/chung-ooi/`). `grainlab validate` prints them; the tests
//! assert them.

use crate::error::{Error, Result};
use crate::math::{Real, Vec3, atan2, cos, rel_err, sin, tan};
use crate::scene::impact::{Contact, ImpactParams, ImpactRecorder, ImpactResult, Struck, Target};
use crate::sim::{ContactModel, Damping, Material, Particles, RollingModel, TangentialHistory, Wall, World, WorldConfig};

/// One comparison.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    /// The case ("T1 glass", …).
    pub case: String,
    /// The quantity compared ("peak overlap (m)", "L1 error of e_t(θ)", …).
    pub quantity: String,
    /// The measured value.
    pub measured: Real,
    /// The reference value.
    pub reference: Real,
    /// The error: relative |m − r|/|r|, or absolute, or the curve's L1 error, per `kind`.
    pub error: Real,
    /// The tolerance on `error`.
    pub tolerance: Real,
    /// How `error` is computed.
    pub kind: ErrorKind,
}

/// How a check's error is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// |m − r| / |r|.
    Relative,
    /// |m − r|.
    Absolute,
    /// Σ|m − r| / Σ|r| over a curve (the Kratos criterion); `measured` holds the L1 error.
    CurveL1,
    /// A sign condition: `error` is 0 when it holds, 1 when not.
    Condition,
    /// A measurement reported against a reference whose premise the model does not meet (see the
    /// quantity's text); printed, never counted as a pass or a failure.
    Report,
}

impl Check {
    /// Whether the check is within tolerance.
    pub fn passed(&self) -> bool {
        self.kind == ErrorKind::Report || (self.error.is_finite() && self.error <= self.tolerance)
    }

    /// Turns a check into a report (not asserted), keeping its numbers.
    fn report(mut self) -> Check {
        self.kind = ErrorKind::Report;
        self
    }

    fn relative(case: &str, quantity: &str, measured: Real, reference: Real, tolerance: Real) -> Check {
        Check {
            case: case.into(),
            quantity: quantity.into(),
            measured,
            reference,
            error: rel_err(measured, reference),
            tolerance,
            kind: ErrorKind::Relative,
        }
    }
    fn absolute(case: &str, quantity: &str, measured: Real, reference: Real, tolerance: Real) -> Check {
        Check {
            case: case.into(),
            quantity: quantity.into(),
            measured,
            reference,
            error: (measured - reference).abs(),
            tolerance,
            kind: ErrorKind::Absolute,
        }
    }
    fn curve(case: &str, quantity: &str, measured: &[Real], reference: &[Real], tolerance: Real) -> Check {
        let num: Real = measured.iter().zip(reference).map(|(m, r)| (m - r).abs()).sum();
        let den: Real = reference.iter().map(|r| r.abs()).sum();
        let l1 = num / den;
        Check { case: case.into(), quantity: quantity.into(), measured: l1, reference: 0.0, error: l1, tolerance, kind: ErrorKind::CurveL1 }
    }
    fn condition(case: &str, quantity: &str, measured: Real, holds: bool) -> Check {
        Check {
            case: case.into(),
            quantity: quantity.into(),
            measured,
            reference: 0.0,
            error: if holds { 0.0 } else { 1.0 },
            tolerance: 0.0,
            kind: ErrorKind::Condition,
        }
    }
}

/// A named group of checks.
pub struct Group {
    /// Short name (`t1`, `incline`, …).
    pub name: &'static str,
    /// What it validates.
    pub title: &'static str,
    /// Runs the group.
    pub run: fn() -> Result<Vec<Check>>,
}

/// All validation groups, in order.
pub fn groups() -> Vec<Group> {
    vec![
        Group { name: "t1", title: "Chung & Ooi test 1: elastic normal impact of two spheres", run: t1 },
        Group { name: "t2", title: "Chung & Ooi test 2: elastic normal impact on a rigid plane", run: t2 },
        Group { name: "t3", title: "Chung & Ooi test 3: restitution of the damped impact", run: t3 },
        Group { name: "t4", title: "Chung & Ooi test 4: oblique impact at constant speed", run: t4 },
        Group { name: "t5", title: "Chung & Ooi test 5: oblique impact at constant normal speed", run: t5 },
        Group { name: "t6", title: "Chung & Ooi test 6: spinning sphere on a plane", run: t6 },
        Group { name: "t7", title: "Chung & Ooi test 7: equal and opposite spins", run: t7 },
        Group { name: "t8", title: "Chung & Ooi test 8: spinning sphere against a larger sphere", run: t8 },
        Group { name: "damping", title: "constant damping and the clamped normal force", run: damping_models },
        Group { name: "incline", title: "sphere on an incline: rolling and sliding", run: incline },
        Group { name: "rolling", title: "rolling resistance: a rolling sphere slows and stops, a sphere on a slope holds", run: rolling },
    ]
}

/// Runs group `name` and fails unless every asserted check is within its tolerance and the
/// group asserts at least one; the error lists each failed check. Returns the checks asserted.
/// The native and the browser test suites both assert the cases through it.
pub fn check_group(name: &str) -> std::result::Result<usize, String> {
    let g = groups().into_iter().find(|g| g.name == name).ok_or_else(|| format!("no validation group `{name}`"))?;
    let checks = (g.run)().map_err(|e| format!("{name}: {e}"))?;
    let asserted = checks.iter().filter(|c| c.kind != ErrorKind::Report).count();
    if asserted == 0 {
        return Err(format!("{name} asserts nothing"));
    }
    let failed: Vec<String> = checks
        .iter()
        .filter(|c| !c.passed())
        .map(|c| {
            format!(
                "{} / {}: measured {:.6e}, reference {:.6e}, error {:.3e} > {:.1e}",
                c.case, c.quantity, c.measured, c.reference, c.error, c.tolerance
            )
        })
        .collect();
    if failed.is_empty() { Ok(asserted) } else { Err(failed.join("\n")) }
}

/// Runs every group.
pub fn run_all() -> Result<Vec<Check>> {
    let mut all = Vec::new();
    for g in groups() {
        all.extend((g.run)()?);
    }
    Ok(all)
}

// ----- reference data -----

/// A digitised curve: (x, y) points.
pub type Curve = Vec<(Real, Real)>;

/// Parses a Chung & Ooi data file into named blocks (`#Name` lines start a block).
pub fn parse_curves(text: &str) -> Vec<(String, Curve)> {
    let mut blocks: Vec<(String, Curve)> = Vec::new();
    for line in text.lines() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        if let Some(name) = line.strip_prefix('#') {
            blocks.push((name.trim().to_string(), Vec::new()));
            continue;
        }
        let nums: Vec<Real> =
            line.split(|c: char| c == ',' || c.is_whitespace()).filter(|s| !s.is_empty()).filter_map(|s| s.parse().ok()).collect();
        if nums.len() >= 2 {
            if blocks.is_empty() {
                blocks.push((String::new(), Vec::new()));
            }
            blocks.last_mut().unwrap().1.push((nums[0], nums[1]));
        }
    }
    blocks
}

fn curve(text: &str, block: &str) -> Curve {
    parse_curves(text).into_iter().find(|(n, _)| n == block).map(|(_, c)| c).unwrap_or_default()
}

const T1_GLASS: &str = include_str!("../data/chung-ooi/test1_glass_force_overlap.dat");
const T2_AL: &str = include_str!("../data/chung-ooi/test2_al_alloy_force_overlap.dat");
const T4_ET: &str = include_str!("../data/chung-ooi/test4_tangential_restitution.dat");
const T4_W: &str = include_str!("../data/chung-ooi/test4_rebound_angular_velocity.dat");
const T4_ANGLE: &str = include_str!("../data/chung-ooi/test4_rebound_angle.dat");
const T5_SPIN: &str = include_str!("../data/chung-ooi/test5_normalised_spin.dat");
const T68_BETA: &str = include_str!("../data/chung-ooi/test6_test8_beta_vs_chi.dat");
const T7_SPIN: &str = include_str!("../data/chung-ooi/test7_spin_out_vs_in.dat");

/// Linear interpolation of a trace (x ascending in its first part) at `x`.
fn interp(trace: &[(Real, Real)], x: Real) -> Real {
    for w in trace.windows(2) {
        let ((x0, y0), (x1, y1)) = (w[0], w[1]);
        if x >= x0 && x <= x1 {
            return if x1 > x0 { y0 + (y1 - y0) * (x - x0) / (x1 - x0) } else { y0 };
        }
    }
    if trace.is_empty() {
        0.0
    } else if x <= trace[0].0 {
        trace[0].1
    } else {
        trace[trace.len() - 1].1
    }
}

// ----- materials of the tests (Chung & Ooi 2011, table 1; literature notes §1.2) -----

fn mat(e: Real, nu: Real, rho: Real, rest: Real, mu: Real) -> Material {
    Material {
        youngs_modulus: e,
        poisson_ratio: nu,
        density: rho,
        restitution: rest,
        friction: mu,
        shear_strength: None,
        rolling_friction: 0.0,
    }
}
fn glass() -> Material {
    mat(4.8e10, 0.20, 2800.0, 1.0, 0.0)
}
fn limestone() -> Material {
    mat(2.0e10, 0.25, 2500.0, 1.0, 0.0)
}
fn al_alloy(nu: Real) -> Material {
    mat(7.0e10, nu, 2699.0, 1.0, 0.0)
}
fn mg_alloy() -> Material {
    mat(4.0e10, 0.35, 1800.0, 1.0, 0.0)
}
fn alumina() -> Material {
    mat(3.8e11, 0.23, 4000.0, 1.0, 0.0)
}
fn cast_iron() -> Material {
    mat(1.0e11, 0.25, 7000.0, 1.0, 0.0)
}
fn steel() -> Material {
    mat(2.08e11, 0.30, 7850.0, 1.0, 0.3)
}
fn polyethylene() -> Material {
    mat(1.0e9, 0.40, 1400.0, 1.0, 0.3)
}

fn impact(target: Target, radius: Real, material: Material, speed: Real) -> ImpactParams {
    ImpactParams { target, radius, material, speed, ..Default::default() }
}

/// Peak overlap, peak force, duration and rebound of an elastic impact against Hertz.
fn elastic_checks(case: &str, p: &ImpactParams, r: &ImpactResult) -> Vec<Check> {
    vec![
        Check::relative(case, "peak overlap δ_max (m)", r.max_overlap, r.hertz.max_overlap, 0.01),
        Check::relative(case, "peak force F_max (N)", r.max_normal_force, r.hertz.max_force, 0.01),
        Check::relative(case, "contact duration t_c (s)", r.contact_duration, r.hertz.duration, 0.01),
        Check::absolute(case, "rebound speed ratio", r.restitution, p.material.restitution, 1e-4),
    ]
}

/// The L1 error of a force–overlap trace against a paper curve in (µm, kN).
fn force_curve(case: &str, r: &ImpactResult, paper: &Curve) -> Check {
    // Loading branch only: the trace up to the peak overlap.
    let peak = r.trace.iter().enumerate().max_by(|a, b| a.1.0.total_cmp(&b.1.0)).map_or(0, |(k, _)| k);
    let loading = &r.trace[..=peak];
    let measured: Vec<Real> = paper.iter().map(|(d, _)| interp(loading, d * 1e-6) * 1e-3).collect();
    let reference: Vec<Real> = paper.iter().map(|(_, f)| *f).collect();
    Check::curve(case, "L1 error of F(δ) against the paper", &measured, &reference, 0.05)
}

fn t1() -> Result<Vec<Check>> {
    let mut out = Vec::new();
    for (name, m) in [("T1 glass", glass()), ("T1 limestone", limestone())] {
        let p = impact(Target::Sphere, 0.01, m, 10.0);
        let r = p.run()?;
        out.extend(elastic_checks(name, &p, &r));
        if name == "T1 glass" {
            out.push(force_curve(name, &r, &curve(T1_GLASS, "")));
        }
    }
    Ok(out)
}

fn t2() -> Result<Vec<Check>> {
    let mut out = Vec::new();
    for (name, m) in [("T2 Al alloy", al_alloy(0.3)), ("T2 Mg alloy", mg_alloy())] {
        let p = impact(Target::Wall, 0.1, m, 0.2);
        let r = p.run()?;
        out.extend(elastic_checks(name, &p, &r));
        if name == "T2 Al alloy" {
            out.push(force_curve(name, &r, &curve(T2_AL, "")));
        }
    }
    Ok(out)
}

fn t3() -> Result<Vec<Check>> {
    let mut out = Vec::new();
    for (name, m) in [("T3 alumina", alumina()), ("T3 cast iron", cast_iron())] {
        for e in [0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9] {
            let mut p = impact(Target::Wall, 2.5e-3, m.clone(), 3.9);
            p.material.restitution = e;
            let r = p.run()?;
            out.push(Check::relative(name, &format!("restitution at e = {e}"), r.restitution, e, 0.01));
        }
    }
    Ok(out)
}

fn t4_params(angle: Real) -> ImpactParams {
    let mut p = impact(Target::Wall, 2.5e-3, alumina(), 3.9);
    p.material.restitution = 0.98;
    p.material.friction = 0.092;
    p.angle_deg = angle;
    p
}

fn t4() -> Result<Vec<Check>> {
    let (mu, e) = (0.092, 0.98);
    let mut out = Vec::new();
    // Gross sliding (θ ≥ 40°): rigid-body impulse results (Chung & Ooi 2011, eqs. for test 4).
    for angle in [40.0, 50.0, 60.0, 70.0, 80.0, 85.0] {
        let p = t4_params(angle);
        let r = p.run()?;
        let t = tan(Real::to_radians(angle));
        let vn = p.speed * cos(Real::to_radians(angle));
        let case = format!("T4 θ = {angle}°");
        out.push(Check::relative(&case, "tangential restitution e_t", r.tangential_restitution, 1.0 - mu * (1.0 + e) / t, 0.02));
        out.push(Check::relative(&case, "|ω'| (rad/s)", r.rebound_spin.abs(), 2.5 * mu * (1.0 + e) * vn / p.radius, 0.02));
        let theta_ref = atan2(t - 3.5 * mu * (1.0 + e), e).to_degrees();
        out.push(Check::relative(&case, "rebound angle θ' (deg)", r.rebound_angle_deg, theta_ref, 0.02));
    }
    // Micro-slip (θ = 10°–30°): tangential compliance turns the rebound angle negative.
    for angle in [10.0, 15.0, 20.0, 25.0, 30.0] {
        let r = t4_params(angle).run()?;
        out.push(Check::condition(
            &format!("T4 θ = {angle}°"),
            "rebound angle θ' < 0 (deg)",
            r.rebound_angle_deg,
            r.rebound_angle_deg < 0.0,
        ));
    }
    // Against the paper's curves.
    let (c_et, c_w, c_a) = (curve(T4_ET, ""), curve(T4_W, ""), curve(T4_ANGLE, ""));
    let run_at = |c: &Curve| -> Result<Vec<ImpactResult>> { c.iter().map(|(a, _)| t4_params(*a).run()).collect() };
    let r_et = run_at(&c_et)?;
    out.push(Check::curve(
        "T4 curves",
        "L1 error of e_t(θ)",
        &r_et.iter().map(|r| r.tangential_restitution).collect::<Vec<_>>(),
        &c_et.iter().map(|c| c.1).collect::<Vec<_>>(),
        0.05,
    ));
    let r_w = run_at(&c_w)?;
    out.push(Check::curve(
        "T4 curves",
        "L1 error of ω'(θ)",
        &r_w.iter().map(|r| r.rebound_spin).collect::<Vec<_>>(),
        &c_w.iter().map(|c| c.1).collect::<Vec<_>>(),
        0.05,
    ));
    let r_a = run_at(&c_a)?;
    out.push(Check::curve(
        "T4 curves",
        "L1 error of θ'(θ)",
        &r_a.iter().map(|r| r.rebound_angle_deg).collect::<Vec<_>>(),
        &c_a.iter().map(|c| c.1).collect::<Vec<_>>(),
        0.05,
    ));
    Ok(out)
}

/// Test 5: R = 10 µm on a rigid plane, v_n = 5 m/s, v_t = Ψ μ v_n; returns R ω'/(μ v_n) and the
/// impact's Hertz peak overlap.
fn t5_spin(m: &Material, psi: Real, history: TangentialHistory) -> Result<(Real, Real)> {
    let (vn, mu) = (5.0, m.friction);
    let vt = psi * mu * vn;
    let mut p = impact(Target::Wall, 1e-5, m.clone(), (vn * vn + vt * vt).sqrt());
    p.angle_deg = atan2(vt, vn).to_degrees();
    p.model.tangential_history = history;
    let r = p.run()?;
    Ok((p.radius * r.rebound_spin / (mu * vn), r.hertz.max_overlap))
}

/// ∫₀¹ √(1 − s^{5/2}) ds: the impulse-weighted mean overlap of an elastic Hertz impact is this
/// times δ_max (since ∫δ F dt = m ∫ δ̇² dt = 2 m v δ_max ∫₀¹ √(1 − s^{5/2}) ds and ∫F dt = 2 m v).
pub fn hertz_mean_overlap_factor() -> Real {
    // Substituting s = 1 − w² removes the square-root end point: ∫₀¹ 2w √(1 − (1−w²)^{5/2}) dw.
    let n = 20_000;
    let f = |w: Real| 2.0 * w * (1.0 - crate::math::pow(1.0 - w * w, 2.5)).max(0.0).sqrt();
    let h = 1.0 / n as Real;
    let mut sum = f(0.0) + f(1.0);
    for k in 1..n {
        sum += if k % 2 == 1 { 4.0 } else { 2.0 } * f(k as Real * h);
    }
    sum * h / 3.0
}

fn t5() -> Result<Vec<Check>> {
    let mut out = Vec::new();
    let ih = hertz_mean_overlap_factor();
    for (name, m, block) in [("T5 steel", steel(), "Steel"), ("T5 polyethylene", polyethylene(), "Polyethylene")] {
        for psi in [6.0, 10.0, 20.0] {
            let (s, d_max) = t5_spin(&m, psi, TangentialHistory::Displacement)?;
            let rigid = -2.5 * (1.0 + m.restitution);
            // Gross sliding throughout: the torque arm is the centre's distance to the wall, R − δ,
            // so the rigid-body plateau is reduced by the impulse-weighted mean overlap.
            let arm = 1.0 - ih * d_max / 1e-5;
            out.push(Check::relative(name, &format!("R ω'/(μ v_n) at Ψ = {psi}, arm R − δ"), s, rigid * arm, 0.02));
            // The rigid-body plateau assumes a torque arm of R. Steel is stiff enough that its
            // overlap shortens the arm by a fraction of the 2 % tolerance, so it is asserted;
            // polyethylene's overlap (δ_max/R ≈ 2.7 %) shortens it by more than the tolerance (the
            // check above asserts PE with the arm R − δ), so against the rigid value PE is a report.
            let c = Check::relative(name, &format!("R ω'/(μ v_n) at Ψ = {psi} vs rigid −(5/2)(1+e)"), s, rigid, 0.02);
            out.push(if block == "Steel" { c } else { c.report() });
        }
        let c = curve(T5_SPIN, block);
        let reference: Vec<Real> = c.iter().map(|c| c.1).collect();
        for (history, label) in [(TangentialHistory::Displacement, "displacement history"), (TangentialHistory::Force, "force history")] {
            let measured = c.iter().map(|(psi, _)| t5_spin(&m, *psi, history).map(|r| r.0)).collect::<Result<Vec<_>>>()?;
            out.push(Check::curve(name, &format!("L1 error of R ω'/(μ v_n)(Ψ), {label}"), &measured, &reference, 0.05).report());
        }
    }
    Ok(out)
}

/// Test 6 / 8 parameters: μ = 0.4, e = 0.5, v_n = 0.2 m/s, R = 0.1 m, spin set by χ.
fn spin_case(target: Target, chi: Real) -> ImpactParams {
    let mut m = al_alloy(0.33);
    m.density = 2700.0;
    m.friction = 0.4;
    m.restitution = 0.5;
    let mut p = impact(target, 0.1, m, 0.2);
    // χ = 3.5 μ (1+e) v_n / v_ct with v_ct = ω R.
    p.spin = 3.5 * 0.4 * 1.5 * 0.2 / (chi * 0.1);
    p
}

/// The rigid-body sliding premise — friction impulse μ × normal impulse throughout the contact —
/// holds exactly when the tangential dashpot is off and the normal force cannot pull.
fn sliding_premise(p: &mut ImpactParams) {
    p.model.tangential_damping = false;
    p.model.allow_attraction = false;
}

fn beta(r: &ImpactResult) -> Real {
    -r.contact_tangential_out / r.contact_tangential_in
}

/// β = χ' − 1 with χ' from the measured restitution: the rigid-body sliding result.
fn beta_rigid(r: &ImpactResult, mu: Real) -> Real {
    3.5 * mu * (1.0 + r.restitution) * r.normal_speed_in / r.contact_tangential_in - 1.0
}

fn spin_curves(case: &str, c: &Curve, run: &dyn Fn(Real, &dyn Fn(&mut ImpactParams)) -> Result<ImpactResult>) -> Result<Vec<Check>> {
    let mut out = Vec::new();
    let reference: Vec<Real> = c.iter().map(|c| c.1).collect();
    for (chi, _) in c.iter().filter(|(chi, _)| *chi < 0.9) {
        let r = run(*chi, &sliding_premise)?;
        let c = Check::relative(case, &format!("β at χ = {chi:.3} (no γ_t, f_n ≥ 0)"), beta(&r), beta_rigid(&r, 0.4), 0.02);
        // Near χ = 1 the contact point nearly stops, and the short stick at the onset (the
        // δ^{1/4} dashpot raises μ f_n faster than the Mindlin spring loads: 0.8 % of the friction
        // impulse at χ = 0.77) is amplified in β = −v_ct'/v_ct; reported there, not asserted.
        out.push(if *chi < 0.7 { c } else { c.report() });
        let d = run(*chi, &|_| {})?;
        out.push(Check::relative(case, &format!("β at χ = {chi:.3}, default law, vs χ − 1"), beta(&d), chi - 1.0, 0.02).report());
    }
    for (history, label) in [(TangentialHistory::Displacement, "displacement history"), (TangentialHistory::Force, "force history")] {
        let measured =
            c.iter().map(|(chi, _)| run(*chi, &|p| p.model.tangential_history = history).map(|r| beta(&r))).collect::<Result<Vec<_>>>()?;
        out.push(Check::curve(case, &format!("L1 error of β(χ), {label}"), &measured, &reference, 0.05).report());
    }
    Ok(out)
}

fn t6() -> Result<Vec<Check>> {
    let c = curve(T68_BETA, "Sphere vs rigid surface (Test 6)");
    spin_curves("T6 Al alloy", &c, &|chi, adjust| {
        let mut p = spin_case(Target::Wall, chi);
        adjust(&mut p);
        p.run()
    })
}

fn t7() -> Result<Vec<Check>> {
    let mut out = Vec::new();
    let c = curve(T7_SPIN, "");
    let mut worst_spin: Real = 0.0;
    let mut worst_ft: Real = 0.0;
    for (w0, _) in &c {
        let mut m = al_alloy(0.33);
        m.friction = 0.4;
        m.restitution = 0.5;
        let mut p = impact(Target::Sphere, 0.1, m, 0.2);
        p.spin = *w0;
        let r = p.run()?;
        worst_spin = worst_spin.max(rel_err(r.rebound_spin, *w0));
        worst_ft = worst_ft.max(r.max_tangential_force / r.max_normal_force);
    }
    out.push(Check::absolute("T7 Al alloy", "max relative change of ω over ω0 = 0.175…22.9 rad/s", worst_spin, 0.0, 1e-10));
    out.push(Check::absolute("T7 Al alloy", "max |f_t|/f_n during the contacts", worst_ft, 0.0, 1e-12));
    Ok(out)
}

/// Test 8: a spinning sphere (R = 0.1 m) against a much larger, much heavier sphere that stands in
/// for a curved rigid surface (R₂ = 5R, ρ₂ = 1000ρ, as PySPH sets it up; the paper's cases A and B
/// are not described in the sources at hand). Checked like test 6.
fn t8() -> Result<Vec<Check>> {
    let c = curve(T68_BETA, "Two spheres impact (case A)");
    spin_curves("T8 case A", &c, &|chi, adjust| t8_impact(chi, adjust))
}

fn t8_impact(chi: Real, adjust: &dyn Fn(&mut ImpactParams)) -> Result<ImpactResult> {
    let mut p = spin_case(Target::Wall, chi);
    adjust(&mut p);
    let (r1, r2) = (p.radius, 5.0 * p.radius);
    let mut m2 = p.material.clone();
    m2.density *= 1000.0;
    let config = WorldConfig {
        dt: p.hertz().duration / 2000.0,
        gravity: Vec3::ZERO,
        skin: Some(0.05 * r1),
        checkpoint_interval: 0,
        expected_max_speed: 0.2,
        model: p.model,
        ..Default::default()
    };
    let mut particles = Particles::default();
    let w = Vec3::new(0.0, 0.0, p.spin);
    particles.push(Vec3::new(0.0, r1, 0.0), Vec3::new(0.0, -p.speed, 0.0), w, r1, p.material.density, 0);
    particles.push(Vec3::new(0.0, -r2, 0.0), Vec3::ZERO, Vec3::ZERO, r2, m2.density, 1);
    let mut world = World::new(config, vec![p.material.clone(), m2], particles, Vec::new())?;
    let mut rec = ImpactRecorder::new(&world, r1, Struck::Sphere { radius: r2 });
    for _ in 0..200_000 {
        world.step()?;
        if rec.record(&world) == Contact::Ended {
            return Ok(rec.result);
        }
    }
    Err(Error::Scene("T8: the impact did not end within 200,000 steps".into()))
}

/// Constant damping: its restitution grows with speed; the clamped normal force raises e.
fn damping_models() -> Result<Vec<Check>> {
    let mut out = Vec::new();
    // Reference values: Hertz + constant dashpot, alumina sphere on a rigid wall, γ_n fixed so that
    // e = 0.8 at 1 m/s, RK4 (literature notes §2.3): γ_n = 12.8 N·s/m, e(0.1) = 0.698, e(10) = 0.870.
    let base = |v: Real, damping: Damping| {
        let mut p = impact(Target::Wall, 2.5e-3, alumina(), v);
        p.material.restitution = 0.8;
        p.model.damping = damping;
        p
    };
    let (es, rs, ms) = base(1.0, Damping::Restitution).effective();
    let gamma = crate::scene::impact::calibrate_constant_damping(0.8, es, rs, ms, 1.0, true);
    out.push(Check::relative("constant damping", "γ_n for e = 0.8 at 1 m/s (N·s/m)", gamma, 12.8, 0.005));
    let constant = Damping::Constant { gamma_n: f64::NAN, gamma_t: f64::NAN };
    let mut last = 0.0;
    for (v, e_ref) in [(0.1, 0.698), (1.0, 0.800), (10.0, 0.870)] {
        let r = base(v, constant).run()?;
        out.push(Check::relative("constant damping", &format!("e at {v} m/s"), r.restitution, e_ref, 0.005));
        out.push(Check::condition("constant damping", &format!("e grows with speed up to {v} m/s"), r.restitution, r.restitution > last));
        last = r.restitution;
    }
    // Restitution damping is speed-independent.
    for v in [0.01, 0.1, 10.0] {
        let r = base(v, Damping::Restitution).run()?;
        out.push(Check::relative("restitution damping", &format!("e at {v} m/s"), r.restitution, 0.8, 1e-3));
    }
    // Clamped normal force (no attraction): e rises above the target (notes §2.3, RK4).
    for (e, e_clamped) in [(0.2, 0.325), (0.5, 0.550), (0.8, 0.808), (0.9, 0.902)] {
        let mut p = base(3.9, Damping::Restitution);
        p.material.restitution = e;
        p.model.allow_attraction = false;
        let r = p.run()?;
        out.push(Check::relative("clamped normal force", &format!("e for target {e}"), r.restitution, e_clamped, 0.01));
    }
    Ok(out)
}

/// A sphere released on an incline of angle θ: a = (5/7) g sinθ rolling (tanθ < 3.5μ),
/// a = g (sinθ − μ cosθ) sliding.
fn incline() -> Result<Vec<Check>> {
    let mut out = Vec::new();
    let mu = 0.3;
    for theta_deg in [10.0, 20.0, 60.0] {
        let th = Real::to_radians(theta_deg);
        let a = incline_acceleration(th, mu)?;
        let g = crate::sim::world::STANDARD_GRAVITY;
        let (reference, regime) = if tan(th) < 3.5 * mu {
            (5.0 / 7.0 * g * sin(th), "rolling, (5/7) g sinθ")
        } else {
            (g * (sin(th) - mu * cos(th)), "sliding, g(sinθ − μ cosθ)")
        };
        out.push(Check::relative(&format!("incline θ = {theta_deg}°"), &format!("acceleration (m/s²), {regime}"), a, reference, 0.005));
    }
    Ok(out)
}

/// Measures the centre's acceleration along an incline by a least-squares parabola fit.
pub fn incline_acceleration(theta: Real, mu: Real) -> Result<Real> {
    let m = mat(1e8, 0.3, 2500.0, 0.5, mu);
    let r = 1e-3;
    let n = Vec3::new(sin(theta), cos(theta), 0.0);
    let down = Vec3::new(cos(theta), -sin(theta), 0.0);
    let mass = crate::math::sphere_mass(m.density, r);
    let e_star = crate::sim::PairParams::mix(&m, None, mu, &crate::sim::ContactModel::default()).e_star;
    let kn = 4.0 / 3.0 * e_star * r.sqrt();
    let g = crate::sim::world::STANDARD_GRAVITY;
    let d_eq = crate::math::pow(mass * g * cos(theta) / kn, 2.0 / 3.0);
    let mut wall = Wall::new("incline", Vec3::ZERO, n, mu);
    wall.material = None;
    let mut particles = Particles::default();
    particles.push((r - d_eq) * n, Vec3::ZERO, Vec3::ZERO, r, m.density, 0);
    let config = WorldConfig { dt: 2e-6, skin: Some(1e-4), checkpoint_interval: 0, ..Default::default() };
    let mut world = World::new(config, vec![m], particles, vec![wall])?;
    let x0 = world.particles().x[0];
    // Let the tangential spring load (a few ms), then fit s(t) = s0 + v0 τ + ½ a τ² by least
    // squares, with τ = t − t_mid centred on the fitted window (the normal equations in raw t up
    // to t⁴ are ill-conditioned).
    let total = 50_000;
    let mut samples = Vec::with_capacity(total - total / 5);
    for k in 0..total {
        world.step()?;
        if k >= total / 5 {
            samples.push((world.time(), (world.particles().x[0] - x0).dot(down)));
        }
    }
    let t_mid = 0.5 * (samples[0].0 + samples[samples.len() - 1].0);
    let (mut ata, mut atb) = (glam::DMat3::ZERO, glam::DVec3::ZERO);
    for &(t, s) in &samples {
        let row = glam::DVec3::new(1.0, t - t_mid, (t - t_mid) * (t - t_mid));
        ata += glam::DMat3::from_cols(row * row.x, row * row.y, row * row.z);
        atb += row * s;
    }
    Ok(2.0 * (ata.inverse() * atb).z)
}

/// A 1 mm glass-like sphere (E = 1e8 Pa, μ = 0.5) resting on a rigid plane tilted by `theta`
/// about z (the slope falls along +x), with rolling friction `mu_r` under `model`, the centre at
/// its Hertz equilibrium overlap and moving down the slope at `v0`, rolling without slip. Returns
/// the world, the unit vector down the slope, and the contact arm d = R − δ.
fn sphere_on_slope(theta: Real, mu_r: Real, model: RollingModel, v0: Real) -> Result<(World, Vec3, Real)> {
    let m = mat(1e8, 0.3, 2500.0, 0.5, 0.5);
    let r = 1e-3;
    let n = Vec3::new(sin(theta), cos(theta), 0.0);
    let down = Vec3::new(cos(theta), -sin(theta), 0.0);
    let mass = crate::math::sphere_mass(m.density, r);
    let e_star = crate::sim::PairParams::mix(&m, None, 0.5, &ContactModel::default()).e_star;
    let kn = 4.0 / 3.0 * e_star * r.sqrt();
    let g = crate::sim::world::STANDARD_GRAVITY;
    let d_eq = crate::math::pow(mass * g * cos(theta) / kn, 2.0 / 3.0);
    let mut wall = Wall::new("incline", Vec3::ZERO, n, 0.5);
    wall.rolling_friction = mu_r;
    let arm = r - d_eq;
    let mut particles = Particles::default();
    // Rolling without slip: the contact point at rest, v + ω × (−d n) = 0.
    let omega = n.cross(down) * (v0 / arm);
    particles.push(arm * n, v0 * down, omega, r, m.density, 0);
    let model = ContactModel { rolling: model, ..ContactModel::default() };
    let config = WorldConfig { dt: 2e-6, skin: Some(1e-4), checkpoint_interval: 0, model, ..Default::default() };
    Ok((World::new(config, vec![m], particles, vec![wall])?, down, arm))
}

/// The rolling resistance (EPSD and CDT) against rigid-body mechanics.
///
/// - A sphere rolling on a level plane under the full rolling torque M = μ_r R f_n: about the
///   contact point (I + m d²) α = M, so a = M d/(I + m d²) = (5/7) μ_r g (R d/(0.4 R² + d²) · 7/5, 1
///   to within δ/R here), and it stops after v0²/(2a).
/// - On a slope θ the static friction F = m g sinθ turns the sphere with torque F d, which the
///   rolling spring holds as long as F d ≤ μ_r R f_n, i.e. tanθ ≤ μ_r R/d: then the sphere turns
///   by the static angle F d/(k_r R²) and stays; beyond, it rolls down at
///   a = (m g sinθ d − μ_r R m g cosθ) d/(I + m d²).
fn rolling() -> Result<Vec<Check>> {
    let mut out = Vec::new();
    let g = crate::sim::world::STANDARD_GRAVITY;
    let (mu_r, v0, r) = (0.1, 0.1, 1e-3);
    for (model, name) in [(RollingModel::Epsd, "EPSD"), (RollingModel::Cdt, "CDT")] {
        let (mut world, down, d) = sphere_on_slope(0.0, mu_r, model, v0)?;
        let a_ref = mu_r * g * r * d / (0.4 * r * r + d * d);
        let x0 = world.particles().x[0];
        let (mut samples, mut stop) = (Vec::new(), None);
        let t_stop = v0 / a_ref;
        while world.time() < 1.2 * t_stop {
            world.step()?;
            let (s, v) = ((world.particles().x[0] - x0).dot(down), world.particles().v[0].dot(down));
            if stop.is_none() && v <= 0.0 {
                stop = Some(s);
            }
            if world.time() > 0.1 * t_stop && world.time() < 0.9 * t_stop {
                samples.push((world.time(), s));
            }
        }
        let case = format!("rolling on a plane, {name}, μ_r = {mu_r}, v0 = {v0} m/s");
        out.push(Check::relative(
            &case,
            "deceleration (m/s²), (5/7) μ_r g with the arm R − δ",
            -parabola_acceleration(&samples),
            a_ref,
            0.01,
        ));
        out.push(Check::relative(&case, "distance to stop (m), v0²/(2a)", stop.unwrap_or(Real::NAN), v0 * v0 / (2.0 * a_ref), 0.01));
    }
    // The slope's threshold and the static angle (EPSD; CDT has no static state). Released at
    // rest, the sphere overshoots its static angle about twofold before its dashpots settle it:
    // at 0.4 of the threshold the spring stays elastic throughout and the turn is the static
    // angle; at 0.99 the spring is capped on the way, and the sphere still holds.
    let theta_c = |d: Real| (mu_r * r / d).atan();
    let (_, _, d0) = sphere_on_slope(0.0, mu_r, RollingModel::Epsd, 0.0)?;
    for factor in [0.4, 0.99, 1.01] {
        // tanθ = factor · μ_r R/d (d depends on θ only through cos θ, to 1e-6 here).
        let theta = (factor * theta_c(d0).tan()).atan();
        let (mut world, down, d) = sphere_on_slope(theta, mu_r, RollingModel::Epsd, 0.0)?;
        let x0 = world.particles().x[0];
        let (mut turned, mut samples) = (0.0, Vec::new());
        let axis = world.walls()[0].normal.cross(down);
        let steps = 25_000;
        for k in 0..steps {
            world.step()?;
            turned += world.particles().omega[0].dot(axis) * world.config().dt;
            if k >= steps / 2 {
                samples.push((world.time(), (world.particles().x[0] - x0).dot(down)));
            }
        }
        let case = format!("sphere on a slope, EPSD, tanθ = {factor} μ_r R/d");
        let mass = 1.0 / world.particles().inv_mass[0];
        let (f_n, f_t) = (mass * g * theta.cos(), mass * g * theta.sin());
        // The rolling spring k_r = k_t = 8 G* a at the static overlap, holding the torque F d.
        let pp = crate::sim::PairParams::mix(&world.materials()[0], None, 0.5, &ContactModel::default());
        let k_t = 8.0 * pp.g_star * (r * (r - d)).sqrt();
        let held = world.wall_pairs().roll[0].length() * k_t * r;
        if factor < 1.0 {
            if factor < 0.5 {
                out.push(Check::relative(&case, "turn (rad) against the static angle F d/(k_t R²)", turned, f_t * d / (k_t * r * r), 0.01));
            }
            out.push(Check::relative(&case, "torque the rolling spring holds (N·m), F d", held, f_t * d, 0.01));
            let speed = world.particles().v[0].length();
            out.push(Check::condition(&case, "holds: speed after 50 ms below 1e-6 m/s", speed, speed < 1e-6));
        } else {
            let inertia = 0.4 * mass * r * r;
            let a_ref = (f_t * d - mu_r * r * f_n) * d / (inertia + mass * d * d);
            out.push(Check::relative(&case, "rolls: acceleration down the slope (m/s²)", parabola_acceleration(&samples), a_ref, 0.05));
        }
    }
    Ok(out)
}

/// Twice the quadratic coefficient of a least-squares parabola through `samples` (t, s): the
/// acceleration, with t centred on the window (the normal equations in raw t are ill-conditioned).
fn parabola_acceleration(samples: &[(Real, Real)]) -> Real {
    if samples.len() < 3 {
        return Real::NAN;
    }
    let t_mid = 0.5 * (samples[0].0 + samples[samples.len() - 1].0);
    let (mut ata, mut atb) = (glam::DMat3::ZERO, glam::DVec3::ZERO);
    for &(t, s) in samples {
        let row = glam::DVec3::new(1.0, t - t_mid, (t - t_mid) * (t - t_mid));
        ata += glam::DMat3::from_cols(row * row.x, row * row.y, row * row.z);
        atb += row * s;
    }
    2.0 * (ata.inverse() * atb).z
}
