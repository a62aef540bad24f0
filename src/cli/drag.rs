//! `grainlab run drag`: a bed, its Janssen profile, an intruder dragged through it; the drag
//! with its error and F* three ways (summary.json), the force against travel (force.csv,
//! force.png) and the bed's profile (profile.csv).

use crate::analysis::janssen::Janssen;
use crate::error::{Error, Result};
use crate::math::Real;
use crate::scene::drag::{Drag, DragParams, DragPhase, DragResult};
use plotters::prelude::*;
use serde_json::json;
use std::path::Path;

/// Runs a drag scene and writes its outputs to `out`; `packing` starts the bed from a settled
/// packing instead of a pour; `save_packing` writes the bed's settled pour (before its walls
/// slide), as `run silo` does.
pub fn run_drag(
    params: DragParams,
    out: &Path,
    save_packing: Option<&Path>,
    packing: Option<&[(crate::Vec3, Real)]>,
    state: super::RunFiles,
) -> Result<()> {
    let start = std::time::Instant::now();
    let mut drag = match (state.load, packing) {
        (Some(path), _) => {
            let bytes = std::fs::read(path).map_err(|e| Error::Scene(format!("cannot read the state file {}: {e}", path.display())))?;
            Drag::load_state(&bytes, &path.display().to_string(), Some(params.bed.threads))?
        }
        (None, Some(grains)) => Drag::from_packing(params.clone(), grains)?,
        (None, None) => Drag::new(params.clone())?,
    };
    // A packing saved by the run that this one continues is not written again.
    let mut saved = save_packing.is_none() || drag.bed.mobilization_before.is_some();
    let finished = super::drive::drive(&mut drag, "drag", state, |drag| {
        if !saved && drag.bed.mobilization_before.is_some() {
            if let Some(path) = save_packing {
                super::silo::save_packing_of(&drag.bed, "drag", path)?;
            }
            saved = true;
        }
        Ok(())
    })?;
    if !finished {
        return Ok(());
    }
    write_outputs(&drag, out, start.elapsed().as_secs_f64(), json!({}))
}

/// Writes DIR/summary.json, DIR/force.csv, DIR/force.png and DIR/profile.csv of `drag` (its
/// samples so far) and prints the summary; `extra` replaces or adds entries of the summary (the
/// source of samples another code computed, for `import lammps`).
pub fn write_outputs(drag: &Drag, out: &Path, wall_seconds: Real, extra: serde_json::Value) -> Result<()> {
    let io = |e: std::io::Error| Error::Scene(format!("cannot write to {}: {e}", out.display()));
    let params = &drag.params;
    let r = drag.result()?;
    let (profile, analysis) = drag.profile.as_ref().expect("a drag with a result has its bed's profile");
    let mut summary = summary(params, &r, drag, wall_seconds);
    if let (Some(s), serde_json::Value::Object(e)) = (summary.as_object_mut(), extra) {
        s.extend(e);
    }
    std::fs::write(out.join("summary.json"), serde_json::to_string_pretty(&summary).unwrap()).map_err(io)?;
    let csv = crate::analysis::tables::force_csv(&drag.samples, params.start);
    std::fs::write(out.join("force.csv"), csv).map_err(io)?;
    let bed = &params.bed;
    let theory = Janssen::theory_box(profile.packing_fraction, bed.material.density, bed.wall_friction, analysis.k, bed.length, bed.width);
    let fit = analysis.fit.as_ref().ok();
    std::fs::write(out.join("profile.csv"), crate::analysis::tables::profile_csv(profile, &theory, fit, profile.top_pressure))
        .map_err(io)?;
    force_png(&out.join("force.png"), params, drag, &r)?;
    println!("{}", serde_json::to_string(&summary).unwrap());
    Ok(())
}

impl super::drive::Staged for Drag {
    fn world(&self) -> &crate::sim::World {
        self.current_world()
    }
    fn steps(&self) -> u64 {
        Drag::steps(self)
    }
    fn time(&self) -> Real {
        Drag::time(self)
    }
    fn done(&self) -> bool {
        self.phase() == DragPhase::Done
    }
    fn advance(&mut self, max_steps: u64) -> Result<()> {
        Drag::advance(self, max_steps).map(|_| ())
    }
    fn progress(&self) -> Real {
        Drag::progress(self)
    }
    fn phase_name(&self) -> &'static str {
        self.phase().name()
    }
    fn status(&self) -> String {
        format!("{} {:.1} mm", self.phase().name(), self.travel() * 1e3)
    }
    fn state(&self, _name: &str) -> Result<Vec<u8>> {
        self.save_state()
    }
    fn record_forces(&mut self) {
        self.set_record_forces(true);
    }
}

/// The run's summary (what `sweep` collects, one row a point).
pub fn summary(p: &DragParams, r: &DragResult, drag: &Drag, wall_seconds: Real) -> serde_json::Value {
    let m = &r.measurement;
    let opt = |x: Option<Real>| x.map_or(serde_json::Value::Null, |v| json!(v));
    let w = drag.current_world();
    json!({
        "scene": "drag",
        "intruder_shape": match p.shape { crate::scene::drag::IntruderShape::Cylinder => "cylinder", _ => "sphere" },
        "intruder_diameter": p.diameter,
        "intruder_depth": p.depth,
        "intruder_start": p.start,
        "intruder_speed": p.speed,
        "drag_distance": p.distance,
        "mu_w": p.bed.wall_friction,
        "mu_g": p.bed.material.friction,
        "mu_i": p.intruder_friction(),
        "drag_force": m.drag,
        "drag_force_stderr": m.drag_stderr,
        "lift_force": m.lift,
        "lift_force_stderr": m.lift_stderr,
        "torque": m.torque,
        "drag_budget": m.budget.map_or(serde_json::Value::Null, |b| {
            json!({
                "end_walls": b.ends,
                "side_walls": b.sides,
                "floor": b.floor,
                "floor_load_share": b.floor_share,
                "floor_load_share_at_rest": drag.floor_load_share_at_rest(),
            })
        }),
        "window": { "from_travel": m.window.0, "to_travel": m.window.1, "samples": m.samples, "blocks": m.blocks },
        "F_star": opt(r.f_star),
        "F_star_err": opt(r.f_star.map(|f| f * m.drag_stderr / m.drag)),
        "F_star_formula": r.f_star_formula,
        "F_star_local": r.f_star_local,
        "sigma0_fit": opt(r.sigma0_fit),
        "sigma0_theory": r.sigma0_theory,
        "y0_fit": opt(r.y0_fit),
        "K": r.k,
        "sigma_yy_at_depth": r.sigma_yy_at_depth,
        "frontal_area": r.frontal_area,
        "inertial_number": r.inertial_number,
        "grains": w.particles().len(),
        "grains_removed": r.removed,
        "box": { "length": p.bed.length, "width": p.bed.width },
        "steps": drag.steps(),
        "sim_time": drag.time(),
        "wall_seconds": wall_seconds,
    })
}

fn err<E: std::fmt::Display>(e: E) -> Error {
    Error::Scene(format!("plot: {e}"))
}

/// The drag and the lift against travel, the steady window shaded, its mean and ± error.
fn force_png(path: &Path, p: &DragParams, drag: &Drag, r: &DragResult) -> Result<()> {
    super::plot::ensure_font();
    let root = BitMapBackend::new(path, (1000, 620)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let dir = p.speed.signum();
    let pts: Vec<(Real, Real, Real)> = drag.samples.iter().map(|s| ((s.x - p.start).abs() * 1e3, -s.force.x * dir, s.force.y)).collect();
    // Where the drag goes, as means over 30 blocks of samples (travel, side walls, end walls,
    // along the motion): the raw walls' forces are as noisy as the drag's.
    let walls: Option<Vec<_>> = drag.samples.iter().map(|s| s.walls.map(|w| (s, w))).collect();
    let budget: Vec<(Real, Real, Real)> = walls.map_or(Vec::new(), |w| {
        w.chunks(w.len().div_ceil(30).max(1))
            .map(|c| {
                let n = c.len() as Real;
                let (t, side, end) =
                    c.iter().fold((0.0, 0.0, 0.0), |(t, si, e), (s, w)| (t + (s.x - p.start).abs(), si + w.sides.x, e + w.ends.x));
                (1e3 * t / n, dir * side / n, dir * end / n)
            })
            .collect()
    });
    // From the lowest value (or 0) to the highest: the drag and mostly the lift are positive.
    // Below the lowest, room for the legend, so that it hides no curve.
    let values = pts.iter().flat_map(|q| [q.1, q.2]).chain(budget.iter().flat_map(|q| [q.1, q.2]));
    let (lo, hi) = values.fold((0.0, 1e-12), |(lo, hi): (Real, Real), v| (lo.min(v), hi.max(v)));
    let (f_min, f_max) = (lo - 0.35 * (hi - lo), hi + 0.05 * (hi - lo));
    let travel_max = p.distance * 1e3;
    let m = &r.measurement;
    let (a, b) = (m.window.0 * 1e3, m.window.1 * 1e3);
    let title = format!(
        "Drag F = {:.3e} ± {:.1e} N over {a:.0}–{b:.0} mm; F* = {}",
        m.drag,
        m.drag_stderr,
        r.f_star.map_or("—".into(), |f| format!("{f:.2}"))
    );
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..travel_max, f_min..f_max)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("travel of the intruder (mm)")
        .y_desc("force of the grains on the intruder, or on the walls (N)")
        .x_label_formatter(&super::plot::tick)
        .y_label_formatter(&super::plot::tick)
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(err)?;
    chart.draw_series(std::iter::once(Rectangle::new([(a, f_min), (b, f_max)], RGBColor(230, 240, 255).filled()))).map_err(err)?;
    chart
        .draw_series(LineSeries::new(pts.iter().map(|q| (q.0, q.1)), BLUE.stroke_width(1)))
        .map_err(err)?
        .label("drag (against the motion)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
    chart
        .draw_series(LineSeries::new(pts.iter().map(|q| (q.0, q.2)), RED.mix(0.7).stroke_width(1)))
        .map_err(err)?
        .label("lift (up)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
    let sides: Vec<(Real, Real)> = budget.iter().map(|q| (q.0, q.1)).collect();
    let ends: Vec<(Real, Real)> = budget.iter().map(|q| (q.0, q.2)).collect();
    for (curve, colour, name) in
        [(sides, RGBColor(0, 150, 60), "to the side walls (block means)"), (ends, RGBColor(200, 120, 0), "to the end walls (block means)")]
    {
        if !curve.is_empty() {
            chart
                .draw_series(LineSeries::new(curve, colour.stroke_width(3)))
                .map_err(err)?
                .label(name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(3)));
        }
    }
    for (v, style) in
        [(m.drag, BLACK.stroke_width(2)), (m.drag + m.drag_stderr, BLACK.stroke_width(1)), (m.drag - m.drag_stderr, BLACK.stroke_width(1))]
    {
        chart.draw_series(LineSeries::new([(a, v), (b, v)], style)).map_err(err)?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .position(SeriesLabelPosition::LowerRight)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}
