//! `grainlab run silo | silo-loaded`: pour, settle, mobilise, measure; summary, profile, stress
//! field, plots.

use crate::analysis::janssen::{self, Janssen};
use crate::analysis::profile::wall_mobilization;
use crate::analysis::tables;
use crate::error::{Error, Result};
use crate::scene::packing::format_packing;
use crate::scene::silo::{Phase, Silo, SiloParams};
use serde_json::json;
use std::path::Path;

/// Runs a silo scene and writes DIR/summary.json, DIR/profile.csv, DIR/profile.png,
/// DIR/stress-field.csv and DIR/stress-field.png. A Janssen fit the profile does not determine
/// is reported (null, and `fit_undetermined` says why) and the rest is written.
pub fn run_silo(
    name: &str,
    params: SiloParams,
    out: &Path,
    save_packing: Option<&Path>,
    packing: Option<&[(crate::Vec3, crate::Real)]>,
    state: super::RunFiles,
) -> Result<()> {
    let start = std::time::Instant::now();
    let mut silo = match (state.load, packing) {
        (Some(path), _) => {
            let bytes = std::fs::read(path).map_err(|e| Error::Scene(format!("cannot read the state file {}: {e}", path.display())))?;
            let (saved, silo) = Silo::load_state(&bytes, &path.display().to_string(), Some(params.threads))?;
            if saved != name {
                return Err(Error::Scene(format!("{}: a state of a `{saved}` run, not of `{name}`", path.display())));
            }
            silo
        }
        (None, Some(grains)) => {
            let mut p = params.clone();
            p.count = grains.len() as u64;
            Silo::from_packing(p, grains)?
        }
        (None, None) => Silo::new(params.clone())?,
    };
    let params = silo.params.clone();
    // A packing saved by the run that this one continues is not written again.
    let mut saved = silo.mobilization_before.is_some();
    let finished = super::drive::drive(&mut silo, name, state, |silo| {
        if !saved && silo.mobilization_before.is_some() {
            if let Some(path) = save_packing {
                save_packing_of(silo, name, path)?;
            }
            saved = true;
        }
        Ok(())
    })?;
    if !finished {
        return Ok(());
    }
    let wall_seconds = start.elapsed().as_secs_f64();
    let after = wall_mobilization(&silo.world, &silo.box_walls().sides());
    let before = silo.mobilization_before.unwrap_or_default();
    let fb = silo.force_balance();
    let run = json!({
        "steps": silo.world.steps(),
        "sim_time": silo.world.time(),
        "wall_seconds": wall_seconds,
        "settled": silo.settled,
        "force_balance": { "floor": fb.floor, "wall_friction": fb.wall_friction, "lid": fb.lid, "weight": fb.weight, "residual": fb.residual() },
        "wall_mobilization": { "before": before.vertical, "after": after.vertical, "magnitude_before": before.magnitude, "magnitude_after": after.magnitude },
    });
    let measured = Measured { profile: silo.profile()?, field: silo.stress_field()?, after, particles: silo.world.particles().len() };
    write_outputs(name, &params, &measured, run, out)
}

/// What a silo's measurement gives, from a run or from another code's dumps.
pub struct Measured {
    /// The averaged profile.
    pub profile: crate::analysis::profile::Profile,
    /// The averaged stress field.
    pub field: crate::analysis::field::StressField,
    /// The side walls' friction mobilisation at the end.
    pub after: crate::analysis::profile::WallMobilization,
    /// Grains.
    pub particles: usize,
}

/// Writes DIR/summary.json (the entries of `run` and the measurement's), DIR/profile.csv,
/// DIR/profile.png, DIR/stress-field.csv and DIR/stress-field.png, and prints the summary.
pub fn write_outputs(name: &str, params: &SiloParams, m: &Measured, run: serde_json::Value, out: &Path) -> Result<()> {
    let io = |e: std::io::Error| Error::Scene(format!("cannot write to {}: {e}", out.display()));
    let (profile, field, after) = (&m.profile, &m.field, m.after);
    let q0 = profile.top_pressure;
    let analysis = janssen::analyse(profile);
    let fit = analysis.fit.as_ref().ok();
    let (k_bulk, k_wall, k_slabs) = (analysis.k, analysis.k_wall, analysis.k_slabs);
    let phi = profile.packing_fraction;
    let (rho, mu_w) = (params.material.density, params.wall_friction);
    let theory = Janssen::theory(phi, rho, mu_w, k_bulk, params.length, params.width, params.radius);
    let theory_mob = Janssen::theory(phi, rho, mu_w * after.vertical, k_bulk, params.length, params.width, params.radius);
    let box_mob = Janssen::theory_box(phi, rho, mu_w * after.vertical, k_bulk, params.length, params.width);
    // A value the run cannot give (an undetermined fit, K of a column too short) is null.
    let num = |x: crate::Real| if x.is_finite() { json!(x) } else { json!(null) };
    let fitted = |f: fn(&janssen::Fit) -> crate::Real| fit.map_or(json!(null), |v| num(f(v)));
    let principal: Vec<_> = profile
        .slabs
        .iter()
        .filter(|s| s.y_hi <= profile.surface)
        .map(|s| {
            let ([s1, s2, s3], angle) = s.principal();
            json!({ "depth": s.depth, "sigma_1": s1, "sigma_2": s2, "sigma_3": s3, "major_angle_deg": angle })
        })
        .collect();
    let summary = json!({
        "scene": name,
        "particles": m.particles,
        "packing_fraction": phi,
        "fill_height": profile.surface - profile.floor,
        "top_pressure": q0,
        "janssen": {
            "K_measured": num(k_bulk), "K_wall": num(k_wall), "K_slabs": k_slabs,
            "fit_undetermined": analysis.fit.as_ref().err(),
            "y0_fit": fitted(|f| f.y0), "y0_fit_err": fitted(|f| f.y0_err),
            "sigma0_fit": fitted(|f| f.sigma0), "sigma0_fit_err": fitted(|f| f.sigma0_err), "fit_rms": fitted(|f| f.rms),
            "y0_theory": num(theory.y0), "sigma0_theory": num(theory.sigma0),
            "y0_theory_mobilized": num(theory_mob.y0), "sigma0_theory_mobilized": num(theory_mob.sigma0),
            "y0_theory_mobilized_box": num(box_mob.y0), "sigma0_theory_mobilized_box": num(box_mob.sigma0),
            "K_from_y0_fit": fit.map_or(json!(null), |f| num(theory.y0 * k_bulk / f.y0)),
            "K_from_y0_fit_mobilized": fit.map_or(json!(null), |f| num(theory_mob.y0 * k_bulk / f.y0)),
        },
        "principal_stresses": principal,
    });
    let mut summary = summary;
    if let (Some(s), serde_json::Value::Object(r)) = (summary.as_object_mut(), run) {
        s.extend(r);
    }
    std::fs::write(out.join("summary.json"), serde_json::to_string_pretty(&summary).unwrap()).map_err(io)?;
    let csv = tables::profile_csv(profile, &theory, fit, q0);
    std::fs::write(out.join("profile.csv"), csv).map_err(io)?;
    super::plot::profile_png(&out.join("profile.png"), profile, &theory, &box_mob, analysis.fit.as_ref().map_err(|e| e.as_str()), q0)?;
    std::fs::write(out.join("stress-field.csv"), tables::field_csv(field, profile.surface)).map_err(io)?;
    super::plot::stress_field_png(&out.join("stress-field.png"), field, profile.surface, &format!("{name}, {} grains", m.particles))?;
    println!("{}", serde_json::to_string(&summary).unwrap());
    Ok(())
}

impl super::drive::Staged for Silo {
    fn world(&self) -> &crate::sim::World {
        &self.world
    }
    fn steps(&self) -> u64 {
        self.world.steps()
    }
    fn time(&self) -> crate::Real {
        self.world.time()
    }
    fn done(&self) -> bool {
        self.phase() == Phase::Done
    }
    fn advance(&mut self, max_steps: u64) -> Result<()> {
        Silo::advance(self, max_steps).map(|_| ())
    }
    fn progress(&self) -> crate::Real {
        Silo::progress(self)
    }
    fn phase_name(&self) -> &'static str {
        self.phase().name()
    }
    fn status(&self) -> String {
        format!("{} {}", self.phase().name(), self.world.particles().len())
    }
    fn state(&self, name: &str) -> Result<Vec<u8>> {
        self.save_state(name)
    }
    fn record_forces(&mut self) {
        self.world.set_record_forces(true);
    }
}

/// Writes a state file through a temporary file renamed over it, so that a run killed while
/// writing leaves the previous state whole.
pub(super) fn write_state(path: &Path, bytes: &[u8]) -> Result<()> {
    let err = |e: std::io::Error| Error::Scene(format!("cannot write the state file {}: {e}", path.display()));
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    std::fs::write(&tmp, bytes).map_err(err)?;
    std::fs::rename(&tmp, path).map_err(err)
}

/// Writes the settled pour of `silo` (scene `name`) to `path` as a packing file.
pub fn save_packing_of(silo: &Silo, name: &str, path: &Path) -> Result<()> {
    let p = silo.world.particles();
    let text = format_packing(
        (0..p.len()).map(|i| (p.x[i], p.radius[i])),
        &format!("grainlab packing: {} grains, settled pour of scene `{name}` (seed {})", p.len(), silo.params.seed),
    );
    std::fs::write(path, text).map_err(|e| Error::Scene(format!("cannot write the packing to {}: {e}", path.display())))
}
