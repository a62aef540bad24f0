//! What a drag run reports (`run drag`, and `import lammps` of another code's force on the
//! intruder): the summary (the drag, lift and torque over the steady window with their errors, F*
//! three ways, where the drag goes, the bed's Janssen profile), `force.csv`, `profile.csv` and the
//! force against travel as a figure. The summary is what `sweep` collects, one row a point.

use super::{Drag, IntruderShape};
use crate::analysis::janssen::Janssen;
use crate::analysis::tables;
use crate::error::Result;
use crate::scene::outputs::{Entry, Figure, Outputs, Summary};

impl Drag {
    /// The run's outputs (from its samples so far: a finished drag, or one whose samples another
    /// code computed).
    pub fn outputs(&self) -> Result<Outputs> {
        let p = &self.params;
        let r = self.result()?;
        let m = &r.measurement;
        let (profile, analysis) = self.profile.as_ref().expect("a drag with a result has its bed's profile");
        let budget = m.budget.map_or(Entry::Null, |b| {
            Summary::new()
                .with("end_walls", b.ends)
                .with("side_walls", b.sides)
                .with("floor", b.floor)
                .with("floor_load_share", b.floor_share)
                .with("floor_load_share_at_rest", self.floor_load_share_at_rest())
                .into()
        });
        // Archimedes' force of the bed on the intruder's volume: the bed's bulk density φ ρ times g.
        let volume = match p.shape {
            IntruderShape::Cylinder => 0.25 * std::f64::consts::PI * p.diameter * p.diameter * p.bed.width,
            IntruderShape::Sphere => std::f64::consts::PI * p.diameter.powi(3) / 6.0,
        };
        let g = self.current_world().config().gravity.length();
        let buoyancy = profile.packing_fraction * p.bed.material.density * g * volume;
        // The same bed with the intruder in and settled, as the drag starts.
        let with_rod = self.at_rest.as_ref().and_then(|a| a.analysis().map(|x| (a, x))).map_or(Entry::Null, |(a, (prof, an))| {
            let fit = an.fit.as_ref().ok();
            Summary::new()
                .with("sigma0_fit", fit.map(|f| f.sigma0))
                .with("sigma0_fit_err", fit.map(|f| f.sigma0_err))
                .with("y0_fit", fit.map(|f| f.y0))
                .with("K", an.k)
                .with("sigma_yy_at_depth", super::profile_sigma_yy_at(&prof, p.depth))
                .with("floor_load_share", a.floor_share())
                .with("intruder_load_share", a.intruder / a.weight)
                .into()
        });
        let mut notes = notes(r.inertial_number, analysis.fit.as_ref().err(), r.k, m.budget.map(|b| b.floor_share));
        if let Some(Err(why)) = self.at_rest.as_ref().and_then(|a| a.analysis()).map(|(_, an)| an.fit) {
            notes.push(format!(
                "with_intruder_at_rest.sigma0_fit is null: the Janssen fit of the bed with the intruder in is undetermined ({why})"
            ));
        }
        if !m.steady() {
            let (a, b, e) = m.halves;
            notes.push(format!(
                "the drag is not steady over the window: its first half averages {a:.4e} N, its second {b:.4e} N (their difference \
                 ± {e:.1e} N), so drag_force depends on where the window ends; drag further, or deeper in the bed"
            ));
        }
        if !m.plateau {
            notes.push(format!(
                "the blocking analysis of the drag found no plateau ({} blocks of {} samples left): the window is short against the force's \
                 correlation, and drag_force_stderr is a lower bound; drag further (sampling more often does not shorten the correlation)",
                m.blocks, m.block
            ));
        }
        let sample_travel = p.speed.abs() * p.bed.time_step() * p.force_sample_every as crate::math::Real;
        let window = Summary::new()
            .with("from_travel", m.window.0)
            .with("to_travel", m.window.1)
            .with("samples", m.samples)
            .with("blocks", m.blocks)
            .with("block_samples", m.block)
            .with("block_travel", m.block as crate::math::Real * sample_travel)
            .with("error_plateau", m.plateau);
        let summary = Summary::new()
            .with("scene", "drag")
            .with("intruder_shape", if p.shape == IntruderShape::Cylinder { "cylinder" } else { "sphere" })
            .with("intruder_diameter", p.diameter)
            .with("intruder_depth", p.depth)
            .with("intruder_start", p.start)
            .with("intruder_speed", p.speed)
            .with("drag_distance", p.drag_distance)
            .with("mu_w", p.bed.wall_friction)
            .with("mu_g", p.bed.material.friction)
            .with("mu_i", p.mu_i())
            .with("drag_force", m.drag)
            .with("drag_force_stderr", m.drag_stderr)
            .with("steady", m.steady())
            .with("lift_force", m.lift)
            .with("lift_force_stderr", m.lift_stderr)
            .with("torque", m.torque)
            .with("torque_stderr", m.torque_stderr)
            .with("peak_drag_force", m.peak.map(|p| p.0))
            .with("peak_drag_travel", m.peak.map(|p| p.1))
            .with("buoyancy", buoyancy)
            .with("lift_over_buoyancy", m.lift / buoyancy)
            .with("drag_budget", budget)
            .with("window", window)
            .with("F_star", r.f_star)
            .with("F_star_err", r.f_star_err)
            .with("F_star_err_from_drag", r.f_star.map(|f| f * m.drag_stderr / m.drag))
            .with("F_star_err_from_sigma0", r.f_star.zip(r.sigma0_fit_err).zip(r.sigma0_fit).map(|((f, e), s)| f * e / s))
            .with("F_star_formula", r.f_star_formula)
            .with("F_star_local", r.f_star_local)
            .with("sigma0_fit", r.sigma0_fit)
            .with("sigma0_fit_err", r.sigma0_fit_err)
            .with("sigma0_theory", r.sigma0_theory)
            .with("y0_fit", r.y0_fit)
            .with("K", r.k)
            .with("sigma_yy_at_depth", r.sigma_yy_at_depth)
            .with("with_intruder_at_rest", with_rod)
            .with("stress_around_intruder", self.stress_around_intruder())
            .with("frontal_area", r.frontal_area)
            .with("inertial_number", r.inertial_number)
            .with("inertial_regime", inertial_regime(r.inertial_number))
            .with("notes", notes)
            .with("grains", self.current_world().particles().len())
            .with("grains_removed", r.removed)
            .with("box", Summary::new().with("length", p.bed.length).with("width", p.bed.width))
            .with("steps", self.steps())
            .with("sim_time", self.time());
        let bed = &p.bed;
        let theory =
            Janssen::theory_box(profile.packing_fraction, bed.material.density, bed.wall_friction, analysis.k, bed.length, bed.width);
        let fit = analysis.fit.as_ref().ok();
        let force = Figure::Force {
            samples: self.samples.iter().map(|s| ((s.x - p.start).abs(), *s)).collect(),
            direction: p.speed.signum(),
            distance: p.drag_distance,
            window: m.window,
            drag: (m.drag, m.drag_stderr),
            f_star: r.f_star,
        };
        let mut tables = vec![
            ("force.csv", tables::force_csv(&self.samples, p.start)),
            ("profile.csv", tables::profile_csv(profile, &theory, fit, profile.top_pressure)),
        ];
        let mut figures = vec![("force.png", force)];
        if let Some(field) = self.field.field() {
            tables.push(("rod-field.csv", tables::field_csv_with_x(&field, profile.surface, "x_from_intruder_m")));
            let what = format!(
                "{:.0} mm rod {:.0} mm deep at {} m/s, mu_w = {}, mu_g = {}, {} samples",
                p.diameter * 1e3,
                p.depth * 1e3,
                p.speed.abs(),
                p.bed.wall_friction,
                p.bed.material.friction,
                self.field.samples()
            );
            figures.push((
                "rod-field.png",
                Figure::IntruderField {
                    field,
                    surface: profile.surface,
                    radius: 0.5 * p.diameter,
                    centre_y: profile.surface - p.depth,
                    what,
                },
            ));
        }
        Ok(Outputs { summary, tables, figures })
    }

    /// [`Drag::stress_around`] for the summary (null when not sampled).
    fn stress_around_intruder(&self) -> Entry {
        let Some(a) = self.stress_around() else { return Entry::Null };
        Summary::new()
            .with("samples", self.field.samples())
            .with("cell", a.cell)
            .with("sigma_xx_ahead", a.sigma_xx_ahead)
            .with("sigma_xx_behind", a.sigma_xx_behind)
            .with("sigma_yy_ahead", a.sigma_yy_ahead)
            .with("sigma_yy_behind", a.sigma_yy_behind)
            .into()
    }
}

/// The inertial number's regime (GDR MiDi, Eur. Phys. J. E 14, 341 (2004); da Cruz et al., Phys.
/// Rev. E 72, 021309 (2005)): `quasi-static` below 1e-3, where the drag does not depend on the
/// speed; `dense flow` up to 0.1; `collisional` beyond.
pub fn inertial_regime(i: crate::Real) -> &'static str {
    if i < 1e-3 {
        "quasi-static"
    } else if i < 0.1 {
        "dense flow"
    } else {
        "collisional"
    }
}

/// Why a value of the summary is missing or to be read with care, one sentence each.
fn notes(inertial_number: crate::Real, fit: Option<&String>, k: crate::Real, floor_share: Option<crate::Real>) -> Vec<String> {
    let mut notes = Vec::new();
    if let Some(why) = fit {
        notes.push(format!(
            "F_star, F_star_err, sigma0_fit and y0_fit are null: the bed's Janssen fit is undetermined ({why}); \
             F_star_local (σ_yy at the intruder's depth) and F_star_formula (σ0 of Janssen's theory) stand in"
        ));
    }
    if !k.is_finite() {
        notes.push("K is null: no slab of the bed's profile lies under the free surface and above the floor's two".into());
    }
    if inertial_number >= 1e-3 {
        notes.push(format!(
            "inertial_number {inertial_number:.3e} is not below 1e-3: the drag is not quasi-static ({}), so it depends on \
             intruder_speed, and F_star is the drag at this speed, not its quasi-static limit",
            inertial_regime(inertial_number)
        ));
    }
    if let Some(f) = floor_share.filter(|&f| f > 1.0) {
        notes.push(format!(
            "drag_budget.floor_load_share {f:.3} is above 1: on balance the walls' friction pulls the grains down (grains the \
             intruder heaves up slide up along the walls), so the floor carries more than the container's whole vertical load"
        ));
    }
    notes
}
