//! What a silo run reports (`run silo`, `run silo-loaded`, and `import lammps` of another code's
//! dumps): the summary (the Janssen fit against the theory, K, the principal stresses, the force
//! balance, the wall friction mobilised), `profile.csv`, `stress-field.csv` and their figures.

use super::{Silo, SiloParams};
use crate::analysis::field::StressField;
use crate::analysis::janssen::{self, Janssen};
use crate::analysis::profile::{Profile, WallMobilization, wall_mobilization};
use crate::analysis::tables;
use crate::error::Result;
use crate::scene::outputs::{Entry, Figure, Outputs, Summary};

/// What a silo's measurement gives, from a run or from another code's dumps.
pub struct Measured {
    /// The averaged profile.
    pub profile: Profile,
    /// The averaged stress field.
    pub field: StressField,
    /// The side walls' friction mobilisation at the end.
    pub after: WallMobilization,
    /// Grains.
    pub particles: usize,
}

impl Silo {
    /// The finished run's outputs; `name` is its scene (`silo`, `silo-loaded`).
    pub fn outputs(&self, name: &str) -> Result<Outputs> {
        let after = wall_mobilization(&self.world, &self.box_walls().sides());
        let before = self.mobilization_before.unwrap_or_default();
        let fb = self.force_balance();
        let run = Summary::new()
            .with("steps", self.world.steps())
            .with("sim_time", self.world.time())
            .with("settled", self.settled.clone())
            .with(
                "force_balance",
                Summary::new()
                    .with("floor", fb.floor)
                    .with("wall_friction", fb.wall_friction)
                    .with("lid", fb.lid)
                    .with("weight", fb.weight)
                    .with("residual", fb.residual()),
            )
            .with(
                "wall_mobilization",
                Summary::new()
                    .with("before", before.vertical)
                    .with("after", after.vertical)
                    .with("magnitude_before", before.magnitude)
                    .with("magnitude_after", after.magnitude),
            );
        let measured = Measured { profile: self.profile()?, field: self.stress_field()?, after, particles: self.world.particles().len() };
        Ok(outputs(name, &self.params, &measured, &self.settled, run))
    }
}

/// The outputs of a silo's measurement `m` with the parameters `params`, whose settling phases
/// ended calm or not as `settled` says (empty: not known), the entries of `run` added to the
/// summary.
pub fn outputs(name: &str, params: &SiloParams, m: &Measured, settled: &[bool], run: Summary) -> Outputs {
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
    let fitted = |f: fn(&janssen::Fit) -> crate::Real| Entry::from(fit.map(f));
    let principal: Vec<Entry> = profile
        .slabs
        .iter()
        .filter(|s| s.y_hi <= profile.surface)
        .map(|s| {
            let ([s1, s2, s3], angle) = s.principal();
            Summary::new()
                .with("depth", s.depth)
                .with("sigma_1", s1)
                .with("sigma_2", s2)
                .with("sigma_3", s3)
                .with("major_angle_deg", angle)
                .into()
        })
        .collect();
    let janssen = Summary::new()
        .with("K_measured", k_bulk)
        .with("K_wall", k_wall)
        .with("K_slabs", k_slabs)
        .with("fit_undetermined", analysis.fit.as_ref().err().cloned())
        .with("y0_fit", fitted(|f| f.y0))
        .with("y0_fit_err", fitted(|f| f.y0_err))
        .with("sigma0_fit", fitted(|f| f.sigma0))
        .with("sigma0_fit_err", fitted(|f| f.sigma0_err))
        .with("fit_rms", fitted(|f| f.rms))
        .with("y0_theory", theory.y0)
        .with("sigma0_theory", theory.sigma0)
        .with("y0_theory_mobilized", theory_mob.y0)
        .with("sigma0_theory_mobilized", theory_mob.sigma0)
        .with("y0_theory_mobilized_box", box_mob.y0)
        .with("sigma0_theory_mobilized_box", box_mob.sigma0)
        .with("K_from_y0_fit", fit.map(|f| theory.y0 * k_bulk / f.y0))
        .with("K_from_y0_fit_mobilized", fit.map(|f| theory_mob.y0 * k_bulk / f.y0));
    let mut notes = Vec::new();
    if settled.contains(&false) {
        notes.push(format!(
            "a settling phase timed out (max_settle_time = {} s) before the bed was calm (settled: {settled:?}): the profile was measured in a bed still moving",
            params.max_settle_time
        ));
    }
    if after.vertical < 0.5 {
        notes.push(format!(
            "the side walls hold the grains up with {:.2} of μ_w (wall_mobilization.after): Janssen's curve for the full μ_w (y0_theory) does not apply; \
             compare with the mobilised one (y0_theory_mobilized_box)",
            after.vertical
        ));
    }
    let mut summary = Summary::new()
        .with("scene", name)
        .with("particles", m.particles)
        .with("packing_fraction", phi)
        .with("fill_height", profile.surface - profile.floor)
        .with("top_pressure", q0)
        .with("janssen", janssen)
        .with("principal_stresses", Entry::List(principal))
        .with("notes", notes);
    summary.extend(run);
    Outputs {
        summary,
        tables: vec![
            ("profile.csv", tables::profile_csv(profile, &theory, fit, q0)),
            ("stress-field.csv", tables::field_csv(field, profile.surface)),
        ],
        figures: vec![
            (
                "profile.png",
                Figure::Profile { profile: profile.clone(), theory, mobilized: box_mob, fit: analysis.fit.clone(), top_pressure: q0 },
            ),
            (
                "stress-field.png",
                Figure::StressField { field: field.clone(), surface: profile.surface, what: format!("{name}, {} grains", m.particles) },
            ),
        ],
    }
}
