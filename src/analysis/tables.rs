//! The tables grainlab writes, one home for the command line and the app: the stress profile
//! with Janssen's curves and the principal stresses, the stress field's cells, and the force on
//! a dragged intruder against its travel. Every CSV names a dimensional column with its SI unit
//! as a suffix (`depth_m`, `sigma_yy_Pa`, `Fx_N`; [`unit_suffix`]); a column without a suffix is
//! a pure number. Fields holding commas or quotes are quoted as RFC 4180 says ([`csv_field`],
//! read back by [`split_csv_line`]).

use super::drag::ForceSample;
use super::field::StressField;
use super::janssen::{self, Fit, Janssen};
use super::profile::Profile;
use super::stress::at;
use crate::math::Real;

/// The suffix a column of values in `unit` takes (`Pa` → `_Pa`, `m/s` → `_m_per_s`, `N m` →
/// `_N_m`, `m^2` → `_m2`); none for a pure number (`1`) or text.
pub fn unit_suffix(unit: &str) -> String {
    match unit {
        "" | "1" | "text" | "list" | "object" | "bool" => String::new(),
        u => format!("_{}", u.replace("1/", "per_").replace('/', "_per_").replace(' ', "_").replace('^', "")),
    }
}

/// `name` with the suffix of `unit`, unless it ends with it already (`major_angle_deg`).
pub fn with_unit(name: &str, unit: &str) -> String {
    let suffix = unit_suffix(unit);
    if name.ends_with(&suffix) { name.to_string() } else { format!("{name}{suffix}") }
}

/// A CSV field: as it is, or quoted (its quotes doubled) when it holds a comma, a quote or a
/// line break (RFC 4180).
pub fn csv_field(s: &str) -> std::borrow::Cow<'_, str> {
    if s.contains([',', '"', '\n', '\r']) { format!("\"{}\"", s.replace('"', "\"\"")).into() } else { s.into() }
}

/// The fields of one CSV line, quoted fields unquoted (RFC 4180; a line break inside quotes is
/// not supported).
pub fn split_csv_line(line: &str) -> Vec<String> {
    let (mut out, mut field, mut quoted, mut chars) = (Vec::new(), String::new(), false, line.chars().peekable());
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                field.push('"');
                chars.next();
            }
            ('"', _) => quoted = !quoted,
            (',', false) => out.push(std::mem::take(&mut field)),
            (c, _) => field.push(c),
        }
    }
    out.push(field);
    out
}

/// The profile's slabs wholly below the free surface as CSV (the slab the surface cuts holds
/// part of its volume in air, as the summary leaves out), with Janssen's curve (`theory`) and the
/// fit (when determined) at each slab's depth. `grains` is the mean number of grain centres in
/// the slab over the samples, hence fractional.
pub fn profile_csv(profile: &Profile, theory: &Janssen, fit: Option<&Fit>, q0: Real) -> String {
    let mut csv = String::from(
        "depth_m,sigma_yy_Pa,sigma_xx_Pa,sigma_zz_Pa,sigma_rr_Pa,wall_sigma_rr_Pa,K_local,grains,packing_fraction,wall_mobilized,\
         janssen_theory_Pa,janssen_fit_Pa,sigma_1_Pa,sigma_2_Pa,sigma_3_Pa,major_angle_deg\n",
    );
    for s in profile.slabs.iter().filter(|s| s.y_hi <= profile.surface) {
        let ([s1, s2, s3], angle) = s.principal();
        csv.push_str(&format!(
            "{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.2},{:.5},{:.5},{:.6e},{:.6e},{s1:.6e},{s2:.6e},{s3:.6e},{angle:.3}\n",
            s.depth,
            s.sigma_yy(),
            s.sigma_xx(),
            s.sigma_zz(),
            s.sigma_rr(),
            s.wall_sigma_rr,
            s.k_local(),
            s.grains,
            s.packing_fraction,
            s.wall_mobilized,
            theory.sigma_yy(s.depth, q0),
            fit.map_or(f64::NAN, |f| janssen::curve(f.sigma0, f.y0, q0, s.depth))
        ));
    }
    csv
}

/// The stress field's cells as CSV: centre, depth below the free surface `surface`, the tensor's
/// x–y block and σ_zz, and the in-plane principal stresses with the major direction's angle.
pub fn field_csv(field: &StressField, surface: Real) -> String {
    field_csv_with_x(field, surface, "x_m")
}

/// [`field_csv`] with the x column named `x_name` (`x_from_intruder_m` in the intruder's frame).
pub fn field_csv_with_x(field: &StressField, surface: Real, x_name: &str) -> String {
    let mut csv =
        format!("{x_name},y_m,depth_m,sigma_xx_Pa,sigma_yy_Pa,sigma_zz_Pa,sigma_xy_Pa,sigma_major_Pa,sigma_minor_Pa,major_angle_deg\n");
    for c in field.cells() {
        let at = |i, j| at(&c.sigma, i, j);
        csv.push_str(&format!(
            "{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.3}\n",
            c.x,
            c.y,
            surface - c.y,
            at(0, 0),
            at(1, 1),
            at(2, 2),
            0.5 * (at(0, 1) + at(1, 0)),
            c.major,
            c.minor,
            c.angle_deg
        ));
    }
    csv
}

/// The force on the intruder against time and travel (from `start`, m), and the grains' forces on
/// the end walls, the side walls and the floor along x and y (empty where a sample has none),
/// every figure to its last bit (the shortest text that reads back the same f64), at the run's
/// time.
pub fn force_csv(samples: &[ForceSample], start: Real) -> String {
    let mut csv = String::from(
        "time_s,x_m,travel_m,Fx_N,Fy_N,Fz_N,torque_z_N_m,end_walls_Fx_N,end_walls_Fy_N,side_walls_Fx_N,side_walls_Fy_N,floor_Fx_N,floor_Fy_N\n",
    );
    for s in samples {
        let walls = s.walls.map_or(",,,,,".into(), |w| {
            format!("{:e},{:e},{:e},{:e},{:e},{:e}", w.ends.x, w.ends.y, w.sides.x, w.sides.y, w.floor.x, w.floor.y)
        });
        csv.push_str(&format!(
            "{:e},{:e},{:e},{:e},{:e},{:e},{:e},{walls}\n",
            s.time,
            s.x,
            (s.x - start).abs(),
            s.force.x,
            s.force.y,
            s.force.z,
            s.torque
        ));
    }
    csv
}
