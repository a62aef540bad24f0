//! `grainlab field-over-beds RUN…`: the stress field of several runs of one set-up on beds poured
//! with other seeds, averaged cell by cell, with each cell's major direction given with its error
//! from the scatter between the beds. A single bed's field scatters with its own force chains;
//! only other beds average them out.

use super::io;
use crate::analysis::field::{FieldOverBeds, field_from_csv, over_beds, wrap_direction};
use crate::error::{Error, Result};
use crate::math::Real;
use serde_json::{Value, json};
use std::path::PathBuf;

/// The options of `grainlab field-over-beds`.
#[derive(clap::Args, Debug)]
pub struct FieldOverBedsArgs {
    /// Output folders of `grainlab run silo` (or silo-loaded) with the same keys but `seed`
    /// (and `threads`): each holds its summary.json and stress-field.csv.
    #[arg(required = true, num_args = 2..)]
    pub runs: Vec<PathBuf>,
    /// Folder for the averaged stress-field.csv and stress-field.png, and summary.json.
    #[arg(long)]
    pub out: PathBuf,
    /// A cell's direction counts as settled when its error is at most this (degrees).
    #[arg(long, default_value_t = 5.0)]
    pub within_deg: Real,
}

/// The keys that may differ between the beds.
const PER_BED: [&str; 2] = ["seed", "threads"];

/// Runs `grainlab field-over-beds`.
pub fn field_over_beds(a: &FieldOverBedsArgs) -> Result<()> {
    if !(a.within_deg > 0.0 && a.within_deg <= 90.0) {
        return Err(Error::InvalidParameter {
            name: "--within-deg".into(),
            value: a.within_deg.to_string(),
            valid: "0 < degrees ≤ 90".into(),
        });
    }
    let mut beds = Vec::new();
    for dir in &a.runs {
        let summary = super::points::read_summary(dir)?;
        let csv = io::read_text(&dir.join("stress-field.csv"), "a run's stress field")?;
        let (field, surface) =
            field_from_csv(&csv).map_err(|e| Error::Scene(format!("{}: {e}", dir.join("stress-field.csv").display())))?;
        beds.push((dir.clone(), summary, field, surface));
    }
    let (first, rest) = beds.split_first().expect("two runs or more");
    let scene = first.1["scene"].as_str().unwrap_or("").to_string();
    let params = first.1["parameters"].as_object().cloned().unwrap_or_default();
    for (dir, s, ..) in rest {
        if s["scene"].as_str() != Some(scene.as_str()) {
            return Err(Error::Scene(format!("{}: a `{}` run, not `{scene}` as {}", dir.display(), s["scene"], first.0.display())));
        }
        let p = s["parameters"].as_object().cloned().unwrap_or_default();
        for (k, v) in params.iter().filter(|(k, _)| !PER_BED.contains(&k.as_str())) {
            if p.get(k) != Some(v) {
                return Err(Error::Scene(format!(
                    "{}: `{k}` = {} where {} has {v}: the beds must differ only in {}",
                    dir.display(),
                    p.get(k).unwrap_or(&Value::Null),
                    first.0.display(),
                    PER_BED.join(" and ")
                )));
            }
        }
    }
    let mut seeds: Vec<String> = beds.iter().map(|b| b.1["parameters"]["seed"].as_str().unwrap_or("?").to_string()).collect();
    seeds.sort_by_key(|s| s.parse::<u64>().unwrap_or(u64::MAX));
    if let Some(w) = seeds.windows(2).find(|w| w[0] == w[1]) {
        return Err(Error::Scene(format!("seed {} comes twice: the same bed would count as two", w[0])));
    }
    let fields: Vec<_> = beds.iter().map(|b| b.2.clone()).collect();
    let o = over_beds(&fields).map_err(Error::Scene)?;
    let surfaces: Vec<Real> = beds.iter().map(|b| b.3).collect();
    let surface = mean(&surfaces);
    let y0s: Vec<Real> = beds.iter().filter_map(|b| b.1["janssen"]["y0_fit"].as_f64()).collect();
    io::create_dir(&a.out)?;
    io::write(&a.out.join("stress-field.csv"), csv(&o, surface))?;
    let what = format!(
        "{scene}, {} grains, mean of {} beds (seeds {})",
        params.get("count").and_then(|v| v.as_str()).unwrap_or("?"),
        o.beds,
        ranges(&seeds)
    );
    super::plot::stress_field_png_with_errors(&a.out.join("stress-field.png"), &o.field, surface, &what, Some(&o.angle_error_deg))?;
    let summary = summary(&o, &surfaces, &y0s, &seeds, &scene, a.within_deg);
    io::write(&a.out.join("summary.json"), serde_json::to_string_pretty(&summary).expect("JSON"))?;
    let within = &summary["angle_error_deg"];
    println!(
        "{} beds: {} cells, the major direction's error median {:.1}°, {} of {} cells within {}° (below 3 y0: {} of {}); {}",
        o.beds,
        summary["cells"],
        within["median"].as_f64().unwrap_or(Real::NAN),
        within["cells_within"],
        summary["cells"],
        a.within_deg,
        within["cells_within_below_3y0"],
        within["cells_below_3y0"],
        a.out.display()
    );
    Ok(())
}

/// Seeds as ranges: 1–8, 10.
fn ranges(seeds: &[String]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut run: Option<(u64, u64)> = None;
    let flush = |run: Option<(u64, u64)>, out: &mut Vec<String>| {
        if let Some((a, b)) = run {
            out.push(if a == b { a.to_string() } else { format!("{a}–{b}") });
        }
    };
    for s in seeds {
        match (s.parse::<u64>(), run) {
            (Ok(n), Some((a, b))) if n == b + 1 => run = Some((a, n)),
            (Ok(n), _) => {
                flush(run, &mut out);
                run = Some((n, n));
            }
            (Err(_), _) => {
                flush(run.take(), &mut out);
                out.push(s.clone());
            }
        }
    }
    flush(run, &mut out);
    out.join(", ")
}

fn mean(v: &[Real]) -> Real {
    v.iter().sum::<Real>() / v.len().max(1) as Real
}

fn sd(v: &[Real]) -> Real {
    let m = mean(v);
    (v.iter().map(|x| (x - m).powi(2)).sum::<Real>() / (v.len().max(2) - 1) as Real).sqrt()
}

fn median(mut v: Vec<Real>) -> Real {
    v.sort_by(Real::total_cmp);
    if v.is_empty() { Real::NAN } else { 0.5 * (v[(v.len() - 1) / 2] + v[v.len() / 2]) }
}

/// The averaged field as the run's CSV, with each cell's direction error and the beds.
fn csv(o: &FieldOverBeds, surface: Real) -> String {
    let base = crate::analysis::tables::field_csv(&o.field, surface);
    let mut lines = base.lines();
    let mut out = format!("{},major_angle_error_deg,beds\n", lines.next().unwrap_or(""));
    for (line, e) in lines.zip(&o.angle_error_deg) {
        out.push_str(&format!("{line},{e:.3},{}\n", o.beds));
    }
    out
}

/// What the averaged field says: the error of the directions, overall and below 3 y0 (the
/// saturated part), and each column's mean direction there.
fn summary(o: &FieldOverBeds, surfaces: &[Real], y0s: &[Real], seeds: &[String], scene: &str, within: Real) -> Value {
    let surface = mean(surfaces);
    let y0 = if y0s.is_empty() { Real::NAN } else { mean(y0s) };
    let cells: Vec<_> = o.field.cells().zip(&o.angle_error_deg).filter(|(c, _)| c.y < surface).collect();
    let deep: Vec<_> = cells.iter().filter(|(c, _)| surface - c.y > 3.0 * y0).collect();
    let g = &o.field.grid;
    let columns: Vec<Value> = (0..g.nx)
        .map(|ix| {
            let col: Vec<_> = deep.iter().filter(|(c, _)| ((c.x - g.x0) / g.cell_x).floor() as usize == ix).collect();
            // The column's mean direction: the directions' mean as directions (doubled angles).
            let (s, c2) = col.iter().fold((0.0, 0.0), |(s, c), (cell, _)| {
                let t = (2.0 * cell.angle_deg).to_radians();
                (s + t.sin(), c + t.cos())
            });
            let angle = 0.5 * s.atan2(c2).to_degrees();
            let errs: Vec<Real> = col.iter().map(|(_, e)| **e).collect();
            json!({
                "x": g.x0 + (ix as Real + 0.5) * g.cell_x,
                "cells_below_3y0": col.len(),
                "major_angle_deg": angle,
                "cell_spread_deg": sd(&col.iter().map(|(cell, _)| wrap_direction(cell.angle_deg - angle)).collect::<Vec<_>>()),
                "median_error_deg": median(errs),
            })
        })
        .collect();
    json!({
        "scene": scene,
        "beds": o.beds,
        "seeds": seeds,
        "cells": cells.len(),
        "cell": [g.cell_x, g.cell_y],
        "surface": { "mean": surface, "sd": sd(surfaces) },
        "y0_fit_mean": y0,
        "angle_error_deg": {
            "within": within,
            "median": median(cells.iter().map(|(_, e)| **e).collect()),
            "cells_within": cells.iter().filter(|(_, e)| **e <= within).count(),
            "cells_below_3y0": deep.len(),
            "median_below_3y0": median(deep.iter().map(|(_, e)| **e).collect()),
            "cells_within_below_3y0": deep.iter().filter(|(_, e)| **e <= within).count(),
        },
        "columns_below_3y0": columns,
    })
}
