//! PNG plots (plotters, with a bundled font so that no system fonts are needed).

use crate::analysis::janssen::{self, Fit, Janssen};
use crate::analysis::profile::Profile;
use crate::error::{Error, Result};
use crate::math::Real;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

static FONT: Once = Once::new();

/// Registers the bundled font as "sans-serif" (once).
pub fn ensure_font() {
    FONT.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, epaint_default_fonts::HACK_REGULAR);
    });
}

fn err<E: std::fmt::Display>(e: E) -> Error {
    Error::Scene(format!("plot: {e}"))
}

/// σ_yy and σ_rr against depth, with Janssen's curve (measured K, with μ_w and with the mobilised
/// friction) and the fit.
pub fn profile_png(path: &Path, p: &Profile, theory: &Janssen, mobilized: &Janssen, fit: &Fit, q0: Real) -> Result<()> {
    ensure_font();
    let root = BitMapBackend::new(path, (900, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let depth_max = (p.surface - p.floor).max(1e-9) * 1e3;
    let s_max =
        p.slabs.iter().map(|s| s.sigma_yy().max(s.sigma_rr())).fold(0.0, Real::max).max(theory.sigma0).max(fit.sigma0).max(q0) * 1.1;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "Janssen silo: y0 fit {:.1} ± {:.1} mm; theory {:.1} mm (μ_w), {:.1} mm (mobilised μ_w, box A/P)",
                fit.y0 * 1e3,
                fit.y0_err * 1e3,
                theory.y0 * 1e3,
                mobilized.y0 * 1e3
            ),
            ("sans-serif", 20),
        )
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..s_max, depth_max..0.0)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("stress (Pa)")
        .y_desc("depth below the free surface (mm)")
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(err)?;
    let under: Vec<_> = p.slabs.iter().filter(|s| s.y_hi <= p.surface + 1e-12).collect();
    chart
        .draw_series(under.iter().map(|s| Circle::new((s.sigma_yy(), s.depth * 1e3), 4, BLUE.filled())))
        .map_err(err)?
        .label("σ_yy measured")
        .legend(|(x, y)| Circle::new((x + 10, y), 4, BLUE.filled()));
    chart
        .draw_series(under.iter().map(|s| TriangleMarker::new((s.sigma_rr(), s.depth * 1e3), 5, RED.filled())))
        .map_err(err)?
        .label("σ_rr measured")
        .legend(|(x, y)| TriangleMarker::new((x + 10, y), 5, RED.filled()));
    let zs: Vec<Real> = (0..=200).map(|k| depth_max * 1e-3 * k as Real / 200.0).collect();
    let line = |f: &dyn Fn(Real) -> Real| zs.iter().map(|z| (f(*z), z * 1e3)).collect::<Vec<_>>();
    chart
        .draw_series(LineSeries::new(line(&|z| theory.sigma_yy(z, q0)), BLACK.stroke_width(2)))
        .map_err(err)?
        .label("Janssen, measured K, μ_w (course formula)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2)));
    chart
        .draw_series(LineSeries::new(line(&|z| mobilized.sigma_yy(z, q0)), GREEN.stroke_width(2)))
        .map_err(err)?
        .label("Janssen, measured K, mobilised μ_w (A = LW, P = 2(L+W))")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], GREEN.stroke_width(2)));
    chart
        .draw_series(LineSeries::new(line(&|z| janssen::curve(fit.sigma0, fit.y0, q0, z)), BLUE.stroke_width(1)))
        .map_err(err)?
        .label("fit σ0 (1 − e^(−z/y0)) + Q0 e^(−z/y0)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(1)));
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}
