//! The tables grainlab writes, one home for the command line and the app: the stress profile
//! with Janssen's curves and the principal stresses, the stress field's cells, and the force on
//! a dragged intruder against its travel.

use super::drag::ForceSample;
use super::field::StressField;
use super::janssen::{self, Fit, Janssen};
use super::profile::Profile;
use super::stress::at;
use crate::math::Real;

/// The profile's slabs as CSV, with Janssen's curve (`theory`) and the fit (when determined) at
/// each slab's depth.
pub fn profile_csv(profile: &Profile, theory: &Janssen, fit: Option<&Fit>, q0: Real) -> String {
    let mut csv = String::from(
        "depth,sigma_yy,sigma_xx,sigma_zz,sigma_rr,wall_sigma_rr,K_local,grains,packing_fraction,wall_mobilized,janssen_theory,janssen_fit,\
         sigma_1,sigma_2,sigma_3,major_angle_deg\n",
    );
    for s in &profile.slabs {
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
    let mut csv = String::from("x,y,depth,sigma_xx,sigma_yy,sigma_zz,sigma_xy,sigma_major,sigma_minor,major_angle_deg\n");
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
/// every figure to its last bit (the shortest text that reads back the same f64).
pub fn force_csv(samples: &[ForceSample], start: Real) -> String {
    let mut csv = String::from("time,x,travel,Fx,Fy,Fz,torque_z,end_walls_Fx,end_walls_Fy,side_walls_Fx,side_walls_Fy,floor_Fx,floor_Fy\n");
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
