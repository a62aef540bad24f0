//! `run --vtk DIR`: a time series that ParaView opens directly. Each frame is three VTK XML
//! unstructured grids (`.vtu`), and each kind has a `.pvd` collection that lists its frames with
//! their simulated times:
//!
//! - `grains.pvd` → `grains_NNNNNN.vtu`: one vertex per grain, with point data `radius` (m),
//!   `velocity` (m/s), `spin` (rad/s), `force` (the contact force, N) and `stress` (the grain's
//!   own stress tensor, Pa, 9 components row-major, compression positive:
//!   [`crate::analysis::stress::grain_stress`] with φ = 1), and `id`. In ParaView: Glyph, sphere,
//!   scale by `radius`, factor 2.
//! - `contacts.pvd` → `contacts_NNNNNN.vtu`: one line per touching contact (grain to grain, or
//!   grain to its contact point on a wall or a body), with cell data `normal_force` f_n (N),
//!   `tangential_force` |f_t| (N), `mobilization` |f_t|/(μ f_n) (1 at the Coulomb cap),
//!   `force_on_second_point` (the contact's force on the grain at the line's second point, N: each
//!   line runs from the other grain, or the contact point, to the grain) and `kind` (0 grain–grain,
//!   1 grain–wall, 2 grain–body): the force chains (Tube, radius by `normal_force`). A frame
//!   without contacts holds one placeholder vertex of kind −1 and no force (a grid without cells
//!   is valid VTK, but meshio 7 cannot read it).
//! - `walls.pvd` → `walls_NNNNNN.vtu`: each wall as a quadrilateral over the box the grains and
//!   walls span, each body as a surface of quadrilaterals; cell data `wall` (the wall's index, or
//!   −1 − b for body b) and `force`, the cell's share of what the grains exert on its wall or body
//!   (N): a wall's one cell carries it all, a body's cells equal shares, so that the cells of a
//!   wall or a body add up to its force.
//!
//! A frame is written once the world holds grains (a pour's first steps have none).
//!
//! Why unstructured grids (`.vtu`) rather than poly data (`.vtp`): ParaView reads both alike, but
//! `.vtu` is also what meshio and the other independent readers read, which the tests use. The
//! data arrays are Float64 (the simulation's own bits), inline as base64 ("binary" in VTK's XML
//! terms). The format is short and documented (VTK User's Guide, "VTK XML File Formats"), and
//! these few arrays need little of what a VTK crate brings, so it is written here.

use crate::analysis::stress::{at, for_each_contact, grain_stress};
use crate::error::{Error, Result};
use crate::math::{Real, Vec3};
use crate::sim::World;
use crate::sim::body::Shape;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// VTK cell types.
const VERTEX: u8 = 1;
const LINE: u8 = 3;
const QUAD: u8 = 9;

/// A time series being written to a directory.
pub struct VtkSeries {
    dir: PathBuf,
    /// Steps between frames.
    pub every: u64,
    frames: Vec<(Real, usize)>,
}

impl VtkSeries {
    /// A series in `dir` (created), one frame every `every` steps (≥ 1), for a run now at
    /// simulated time `time`: the frames of an earlier series in `dir` before that time are kept
    /// (a run continued with `--load-state` extends its series), the others are written anew.
    pub fn new(dir: &Path, every: u64, time: Real) -> Result<VtkSeries> {
        if every == 0 {
            return Err(Error::InvalidParameter {
                name: "--vtk-every".into(),
                value: "0".into(),
                valid: "a whole number of steps ≥ 1".into(),
            });
        }
        std::fs::create_dir_all(dir).map_err(|e| Error::Scene(format!("cannot create {}: {e}", dir.display())))?;
        let mut frames = Vec::new();
        if let Ok(pvd) = std::fs::read_to_string(dir.join("grains.pvd")) {
            for (k, t) in pvd.lines().filter_map(|l| l.split("timestep=\"").nth(1)?.split('"').next()?.parse::<Real>().ok()).enumerate() {
                if t >= time {
                    break;
                }
                frames.push((t, k));
            }
        }
        Ok(VtkSeries { dir: dir.to_path_buf(), every, frames })
    }

    /// Steps until the next frame is due (0: now) for a world at `step`.
    pub fn steps_to_next(&self, step: u64) -> u64 {
        (self.every - step % self.every) % self.every
    }

    /// Frames written so far.
    pub fn frames(&self) -> usize {
        self.frames.len()
    }

    /// Writes a frame of `world` (its contacts need recorded forces) at the run's simulated time
    /// `time` (s) and rewrites the collections, so that the series opens whenever the run stops.
    /// A second frame at the same time is skipped, and so is a world without grains.
    pub fn write(&mut self, world: &World, time: Real) -> Result<()> {
        if world.particles().is_empty() || self.frames.last().is_some_and(|&(t, _)| t == time) {
            return Ok(());
        }
        let k = self.frames.len();
        let files = [("grains", grains(world)), ("contacts", contacts(world)), ("walls", walls(world))];
        for (kind, text) in &files {
            self.put(&format!("{kind}_{k:06}.vtu"), text)?;
        }
        self.frames.push((time, k));
        for (kind, _) in &files {
            let mut pvd = String::from(
                "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
            );
            for &(t, f) in &self.frames {
                let _ = writeln!(pvd, "    <DataSet timestep=\"{t:e}\" group=\"\" part=\"0\" file=\"{kind}_{f:06}.vtu\"/>");
            }
            pvd.push_str("  </Collection>\n</VTKFile>\n");
            self.put(&format!("{kind}.pvd"), &pvd)?;
        }
        Ok(())
    }

    fn put(&self, name: &str, text: &str) -> Result<()> {
        let path = self.dir.join(name);
        std::fs::write(&path, text).map_err(|e| Error::Scene(format!("cannot write {}: {e}", path.display())))
    }
}

/// An unstructured grid being assembled.
#[derive(Default)]
struct Grid {
    points: Vec<Vec3>,
    cells: Vec<(u8, Vec<usize>)>,
    point_data: String,
    cell_data: String,
}

impl Grid {
    fn to_xml(&self) -> String {
        let mut s = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<UnstructuredGrid>\n",
        );
        let _ = writeln!(s, "<Piece NumberOfPoints=\"{}\" NumberOfCells=\"{}\">", self.points.len(), self.cells.len());
        s.push_str("<Points>\n");
        s.push_str(&array_f64("Points", 3, self.points.iter().flat_map(|p| p.to_array())));
        s.push_str("</Points>\n<Cells>\n");
        s.push_str(&array_i64("connectivity", self.cells.iter().flat_map(|(_, c)| c.iter().map(|&k| k as i64))));
        let mut end = 0;
        s.push_str(&array_i64(
            "offsets",
            self.cells.iter().map(|(_, c)| {
                end += c.len() as i64;
                end
            }),
        ));
        s.push_str(&array_u8("types", self.cells.iter().map(|(t, _)| *t)));
        s.push_str("</Cells>\n");
        let _ = write!(s, "<PointData>\n{}</PointData>\n<CellData>\n{}</CellData>\n", self.point_data, self.cell_data);
        s.push_str("</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
        s
    }
}

fn grains(world: &World) -> String {
    let p = world.particles();
    let n = p.len();
    let stress = grain_stress(world, 1.0);
    let mut g = Grid { points: p.x.clone(), cells: (0..n).map(|i| (VERTEX, vec![i])).collect(), ..Default::default() };
    let d = &mut g.point_data;
    d.push_str(&array_i64("id", 0..n as i64));
    d.push_str(&array_f64("radius", 1, p.radius.iter().copied()));
    d.push_str(&array_f64("velocity", 3, p.v.iter().flat_map(|v| v.to_array())));
    d.push_str(&array_f64("spin", 3, p.omega.iter().flat_map(|v| v.to_array())));
    d.push_str(&array_f64("force", 3, p.force.iter().flat_map(|v| v.get().to_array())));
    d.push_str(&array_f64("stress", 9, stress.iter().flat_map(|m| (0..9).map(move |k| at(m, k / 3, k % 3)))));
    g.to_xml()
}

fn contacts(world: &World) -> String {
    let p = world.particles();
    let mut g = Grid { points: p.x.clone(), ..Default::default() };
    let (mut fn_, mut ft, mut mob, mut force, mut kind) = (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for_each_contact(world, |b| {
        let m = p.material[b.grain];
        let (n, mu, other, k) = match (b.other, b.wall, b.body) {
            (Some(j), ..) => ((b.end - b.start).normalize(), world.pair_params(m, p.material[j]).friction, j, 0),
            (None, Some(w), _) => {
                g.points.push(b.start);
                (world.walls()[w].normal, world.wall_params(w, m).friction, g.points.len() - 1, 1)
            }
            (None, None, Some(body)) => {
                g.points.push(b.start);
                ((b.end - b.start).normalize_or_zero(), world.body_params(body, m).friction, g.points.len() - 1, 2)
            }
            (None, None, None) => return,
        };
        let t = (b.force - b.force.dot(n) * n).length();
        g.cells.push((LINE, vec![other, b.grain]));
        fn_.push(b.normal);
        ft.push(t);
        mob.push(if mu * b.normal > 0.0 { t / (mu * b.normal) } else { 0.0 });
        force.extend(b.force.to_array());
        kind.push(k);
    });
    if g.cells.is_empty() {
        // A grid without cells is valid VTK, but not every reader takes it (meshio 7 fails):
        // a frame without contacts holds one placeholder vertex, of kind −1 and no force.
        g.cells.push((VERTEX, vec![0]));
        (fn_, ft, mob, force, kind) = (vec![0.0], vec![0.0], vec![0.0], vec![0.0; 3], vec![-1]);
    }
    let d = &mut g.cell_data;
    d.push_str(&array_f64("normal_force", 1, fn_));
    d.push_str(&array_f64("tangential_force", 1, ft));
    d.push_str(&array_f64("mobilization", 1, mob));
    d.push_str(&array_f64("force_on_second_point", 3, force));
    d.push_str(&array_i64("kind", kind));
    g.to_xml()
}

fn walls(world: &World) -> String {
    let p = world.particles();
    // The box the grains span, bounded by the axis-aligned walls where there are some.
    let (mut lo, mut hi) = (Vec3::splat(Real::INFINITY), Vec3::splat(Real::NEG_INFINITY));
    for i in 0..p.len() {
        lo = lo.min(p.x[i] - Vec3::splat(p.radius[i]));
        hi = hi.max(p.x[i] + Vec3::splat(p.radius[i]));
    }
    for w in world.walls() {
        lo = lo.min(w.point);
        hi = hi.max(w.point);
    }
    for w in world.walls() {
        for a in 0..3 {
            if w.normal[a] == 1.0 {
                lo[a] = w.point[a];
            } else if w.normal[a] == -1.0 {
                hi[a] = w.point[a];
            }
        }
    }
    if !(lo.is_finite() && hi.is_finite()) {
        (lo, hi) = (Vec3::ZERO, Vec3::ZERO);
    }
    let mut g = Grid::default();
    let (mut id, mut force) = (Vec::new(), Vec::new());
    let mut quad = |g: &mut Grid, c: [Vec3; 4], tag: i64, f: Vec3| {
        let k = g.points.len();
        g.points.extend(c);
        g.cells.push((QUAD, vec![k, k + 1, k + 2, k + 3]));
        id.push(tag);
        force.extend(f.to_array());
    };
    for (w, wall) in world.walls().iter().enumerate() {
        let n = wall.normal;
        let axis = (0..3).find(|&a| (n[a].abs() - 1.0).abs() < 1e-12);
        let corners = match axis {
            // An axis-aligned wall: the box's face at the wall's plane.
            Some(a) => {
                let (b, c) = ((a + 1) % 3, (a + 2) % 3);
                let corner = |u: Real, v: Real| {
                    let mut x = Vec3::ZERO;
                    x[a] = wall.point[a];
                    x[b] = u;
                    x[c] = v;
                    x
                };
                [corner(lo[b], lo[c]), corner(hi[b], lo[c]), corner(hi[b], hi[c]), corner(lo[b], hi[c])]
            }
            // Any other plane: a square as wide as the box's diagonal, about the box's centre.
            None => {
                let centre = 0.5 * (lo + hi);
                let c = centre - wall.distance(centre) * n;
                let t1 = n.any_orthonormal_vector();
                let t2 = n.cross(t1);
                let h = 0.5 * (hi - lo).length().max(Real::MIN_POSITIVE);
                [c - h * t1 - h * t2, c + h * t1 - h * t2, c + h * t1 + h * t2, c - h * t1 + h * t2]
            }
        };
        quad(&mut g, corners, w as i64, wall.force);
    }
    for (b, body) in world.bodies().iter().enumerate() {
        let tag = -1 - b as i64;
        let (c, r) = (body.position, body.shape.radius());
        let around = 32;
        let ring = |k: usize| 2.0 * std::f64::consts::PI * k as Real / around as Real;
        match body.shape {
            Shape::Cylinder { .. } => {
                let share = body.force / around as Real;
                for k in 0..around {
                    let (a0, a1) = (ring(k), ring(k + 1));
                    let at = |a: Real, z: Real| Vec3::new(c.x + r * a.cos(), c.y + r * a.sin(), z);
                    quad(&mut g, [at(a0, lo.z), at(a1, lo.z), at(a1, hi.z), at(a0, hi.z)], tag, share);
                }
            }
            Shape::Sphere { .. } => {
                let rows = around / 2;
                let share = body.force / (around * rows) as Real;
                let at = |a: Real, k: usize| {
                    let polar = std::f64::consts::PI * k as Real / rows as Real;
                    c + r * Vec3::new(polar.sin() * a.cos(), polar.cos(), polar.sin() * a.sin())
                };
                for k in 0..around {
                    for row in 0..rows {
                        let (a0, a1) = (ring(k), ring(k + 1));
                        quad(&mut g, [at(a0, row), at(a0, row + 1), at(a1, row + 1), at(a1, row)], tag, share);
                    }
                }
            }
        }
    }
    g.cell_data.push_str(&array_i64("wall", id));
    g.cell_data.push_str(&array_f64("force", 3, force));
    g.to_xml()
}

/// A Float64 data array of `components` per tuple, inline base64.
fn array_f64(name: &str, components: usize, values: impl IntoIterator<Item = Real>) -> String {
    let bytes: Vec<u8> = values.into_iter().flat_map(|v| v.to_le_bytes()).collect();
    data_array(name, "Float64", components, &bytes)
}

fn array_i64(name: &str, values: impl IntoIterator<Item = i64>) -> String {
    let bytes: Vec<u8> = values.into_iter().flat_map(|v| v.to_le_bytes()).collect();
    data_array(name, "Int64", 1, &bytes)
}

fn array_u8(name: &str, values: impl IntoIterator<Item = u8>) -> String {
    let bytes: Vec<u8> = values.into_iter().collect();
    data_array(name, "UInt8", 1, &bytes)
}

/// VTK's inline binary: base64 of the byte count (UInt64, the file's `header_type`) followed by
/// the bytes.
fn data_array(name: &str, ty: &str, components: usize, bytes: &[u8]) -> String {
    let mut block = (bytes.len() as u64).to_le_bytes().to_vec();
    block.extend_from_slice(bytes);
    format!(
        "<DataArray type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"{components}\" format=\"binary\">{}</DataArray>\n",
        base64(&block)
    )
}

/// Standard base64 (RFC 4648, with padding).
fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let v = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            if k <= c.len() {
                s.push(A[(v >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

#[cfg(test)]
mod tests {
    #[test]
    fn base64_is_rfc_4648() {
        // RFC 4648, section 10.
        for (raw, enc) in
            [("", ""), ("f", "Zg=="), ("fo", "Zm8="), ("foo", "Zm9v"), ("foob", "Zm9vYg=="), ("fooba", "Zm9vYmE="), ("foobar", "Zm9vYmFy")]
        {
            assert_eq!(super::base64(raw.as_bytes()), enc);
        }
    }
}
