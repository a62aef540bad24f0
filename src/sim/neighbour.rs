//! Neighbour search: a cell grid builds a Verlet list of candidate pairs within R_i + R_j + skin,
//! rebuilt only when something has moved more than half the skin since the last build. The lists
//! also hold the contact history (the tangential displacement δ_t), keyed by the canonical pair
//! (i < j, or grain–wall), carried across rebuilds by a merge of the two sorted lists: persisting
//! pairs keep their spring, new pairs start at zero, vanished pairs are dropped. A pair's spring is
//! advanced exactly once per step, by the single list entry that holds it.
//!
//! Order: both lists are sorted (by i then j; by wall then grain), and only touching pairs add a
//! force, so the sums — and the trajectories — do not depend on when the lists were rebuilt.

use super::body::Body;
use super::walls::Wall;
use crate::math::{Real, Vec3};

/// What the half-skin trigger compares against: the grains' and walls' positions at the last
/// rebuild. A rebuild is due when a grain's displacement since then plus the largest wall
/// travel exceeds half the skin, or when a change marked the lists stale.
#[derive(Debug, Default, PartialEq)]
pub struct SkinReference {
    /// Grain positions at the last rebuild, in f32 (only this test reads them; their rounding,
    /// at most `x_err`, is added to the displacement).
    pub(crate) x: Vec<glam::Vec3>,
    /// The largest rounding of `x` (m).
    pub(crate) x_err: Real,
    /// Each wall's point at the last rebuild.
    pub(crate) walls: Vec<Vec3>,
    /// Each body's position at the last rebuild.
    pub(crate) bodies: Vec<Vec3>,
    /// Set when grains or walls were added or a wall moved at once: the lists must be rebuilt
    /// before the next forces.
    pub(crate) stale: bool,
}

crate::sim::clone_by_field!(SkinReference { x, x_err, walls, bodies, stale });

impl SkinReference {
    /// The reference of grains at `x` and `walls`, marked stale (no lists built yet).
    pub(crate) fn new(x: &[Vec3], walls: &[Wall]) -> SkinReference {
        SkinReference {
            x: x.iter().map(|x| x.as_vec3()).collect(),
            x_err: 0.0,
            walls: walls.iter().map(|w| w.point).collect(),
            bodies: Vec::new(),
            stale: true,
        }
    }

    /// Records the positions of a rebuild.
    pub(crate) fn record(&mut self, x: &[Vec3], walls: &[Wall], bodies: &[Body]) {
        crate::sim::clear_for(&mut self.x, x.len());
        self.x.extend(x.iter().map(|x| x.as_vec3()));
        // f32 rounds a coordinate by at most half an ulp: |x| · ε/2 per axis.
        let reach = x.iter().fold(0.0, |m: Real, x| m.max(x.abs().max_element()));
        self.x_err = reach * f32::EPSILON as Real;
        self.walls.clear();
        self.walls.extend(walls.iter().map(|w| w.point));
        self.bodies.clear();
        self.bodies.extend(bodies.iter().map(|b| b.position));
        self.stale = false;
    }

    /// The largest distance a wall moved along its normal since the last rebuild (m).
    pub(crate) fn wall_travel(&self, walls: &[Wall]) -> Real {
        walls.iter().zip(&self.walls).fold(0.0, |m: Real, (w, p)| m.max((w.point - *p).dot(w.normal).abs()))
    }

    /// The largest distance a body moved since the last rebuild (m).
    pub(crate) fn body_travel(&self, bodies: &[Body]) -> Real {
        bodies.iter().zip(&self.bodies).fold(0.0, |m: Real, (b, p)| m.max((b.position - *p).length()))
    }

    /// Whether the lists must be rebuilt: stale, or a grain moved `displacement2.sqrt()` since the
    /// last rebuild and a wall `wall_travel`, together more than half the `skin`.
    pub(crate) fn rebuild_due(&self, displacement2: Real, wall_travel: Real, skin: Real) -> bool {
        self.stale || displacement2.sqrt() + self.x_err + wall_travel > 0.5 * skin
    }

    /// Heap bytes.
    pub(crate) fn heap_bytes(&self) -> usize {
        self.x.capacity() * std::mem::size_of::<glam::Vec3>()
            + (self.walls.capacity() + self.bodies.capacity()) * std::mem::size_of::<Vec3>()
    }
}

/// The candidate lists of a world: grain pairs, grain–wall pairs, grain–body pairs.
pub(crate) struct Lists<'a> {
    pub(crate) pairs: &'a mut PairList,
    pub(crate) walls: &'a mut PairList,
    pub(crate) bodies: &'a mut PairList,
}

/// Rebuilds the candidate lists of `grains` with `walls` and `bodies` (grain pairs by the cell
/// grid `grid`) within the `skin`, merging the histories (and making room for recorded forces
/// with `record`), and records the positions the next trigger compares against.
#[allow(clippy::too_many_arguments)]
pub(crate) fn rebuild_lists(
    grid: &mut Grid,
    grains: &crate::sim::Particles,
    walls: &[Wall],
    bodies: &[Body],
    skin: Real,
    lists: Lists,
    reference: &mut SkinReference,
    record: bool,
) {
    grid.build_pairs(&grains.x, &grains.radius, skin, lists.pairs, record);
    build_wall_pairs(&grains.x, &grains.radius, walls, skin, lists.walls, record);
    build_body_pairs(&grains.x, &grains.radius, bodies, skin, lists.bodies, record);
    reference.record(&grains.x, walls, bodies);
}

/// Contact candidates with their history, sorted by their key (first, second): for grain pairs
/// the grains i < j; for the grain–wall and grain–body lists the wall's or body's index, then the
/// grain.
#[derive(Debug, Default, PartialEq)]
pub struct PairList {
    /// First member of each pair: grain i, or the wall's or body's index.
    pub first: Vec<u32>,
    /// Second member: grain j > i, or the grain touching the wall or body.
    pub second: Vec<u32>,
    /// Tangential displacement history δ_t (m); zero while the pair is not touching.
    pub hist: Vec<Vec3>,
    /// Force on the first grain of the pair in the last step (N) (for grain–wall pairs: on the
    /// grain); filled only while force recording is on, zero for pairs not touching.
    pub force: Vec<Vec3>,
    /// Signed normal force of the last step (N); recorded like `force`.
    pub normal: Vec<Real>,
    /// Rolling displacement history ψ (m) of [`crate::sim::RollingModel::Epsd`], one per pair
    /// while the world's rolling stage runs (some μ_r > 0), else empty; zero while not touching.
    pub roll: Vec<Vec3>,
    // Rebuild scratch, kept to avoid allocation: the keys (a, b) of the pairs with a history (the
    // touching ones, about two thirds of the candidates in a packing), whose histories wait at
    // the front of `hist` during a rebuild (see [`PairList::finish`]).
    carry: Vec<(u32, u32)>,
    // Whether the rebuild under way carries rolling histories (at the front of `roll`).
    carry_roll: bool,
}

super::clone_by_field!(vecs PairList { first, second, hist, force, normal, roll; carry, carry_roll });

impl PairList {
    /// Number of candidate pairs.
    pub fn len(&self) -> usize {
        self.first.len()
    }
    /// Whether the list is empty.
    pub fn is_empty(&self) -> bool {
        self.first.is_empty()
    }

    /// Starts a rebuild: keeps the pairs that carry a history (their keys in `carry`, their
    /// histories moved to the front of `hist`, in list order), then empties the list for the
    /// candidates, pushed with [`PairList::push_candidate`] in sorted order.
    fn begin(&mut self) {
        self.carry.clear();
        self.carry_roll = !self.roll.is_empty();
        let mut m = 0;
        for k in 0..self.first.len() {
            let rolled = self.carry_roll && self.roll[k] != Vec3::ZERO;
            if self.hist[k] != Vec3::ZERO || rolled {
                super::push_slack(&mut self.carry, (self.first[k], self.second[k]));
                // m ≤ k: the front is compacted in place.
                self.hist[m] = self.hist[k];
                if self.carry_roll {
                    self.roll[m] = self.roll[k];
                }
                m += 1;
            }
        }
        self.hist.truncate(m);
        if self.carry_roll {
            self.roll.truncate(m);
        }
        self.first.clear();
        self.second.clear();
    }

    #[inline]
    fn push_candidate(&mut self, a: u32, b: u32) {
        super::push_slack(&mut self.first, a);
        super::push_slack(&mut self.second, b);
    }

    /// Finishes a rebuild: merges the carried histories into the new list (both sorted by pair),
    /// in place, without a copy of the old list.
    ///
    /// 1. The carried pairs missing from the new list are dropped (a grain moved more than the
    ///    skin in one step; the pair is no longer a candidate, so it does not touch), keeping the
    ///    order, front to back: the slot written is never after the slot read.
    /// 2. The histories are spread to their new places, back to front. Carried pair c goes to
    ///    new index idx_c ≥ c (the carried pairs are all in the new list now, in the same order),
    ///    so the slot idx written is after every carried pair not yet moved: nothing is
    ///    overwritten before it is read.
    fn finish(&mut self, record: bool) {
        let n = self.first.len();
        let key = |l: &PairList, idx: usize| (l.first[idx], l.second[idx]);
        let (mut w, mut idx) = (0, 0);
        for c in 0..self.carry.len() {
            while idx < n && key(self, idx) < self.carry[c] {
                idx += 1;
            }
            if idx < n && key(self, idx) == self.carry[c] {
                self.carry[w] = self.carry[c];
                self.hist[w] = self.hist[c];
                if self.carry_roll {
                    self.roll[w] = self.roll[c];
                }
                w += 1;
            }
        }
        self.carry.truncate(w);
        self.hist.truncate(w);
        if self.hist.capacity() < n {
            self.hist.reserve_exact(n + n / 8 - self.hist.len());
        }
        self.hist.resize(n, Vec3::ZERO);
        let rolls = self.carry_roll;
        if rolls {
            self.roll.truncate(w);
            if self.roll.capacity() < n {
                self.roll.reserve_exact(n + n / 8 - self.roll.len());
            }
            self.roll.resize(n, Vec3::ZERO);
        }
        let mut c = w;
        for idx in (0..n).rev() {
            let carried = c > 0 && self.carry[c - 1] == key(self, idx);
            if carried {
                c -= 1;
            }
            self.hist[idx] = if carried { self.hist[c] } else { Vec3::ZERO };
            if rolls {
                self.roll[idx] = if carried { self.roll[c] } else { Vec3::ZERO };
            }
        }
        debug_assert_eq!(c, 0, "every carried pair is in the new list");
        if record {
            super::clear_for(&mut self.force, n);
            self.force.resize(n, Vec3::ZERO);
            super::clear_for(&mut self.normal, n);
            self.normal.resize(n, 0.0);
        } else {
            self.force.clear();
            self.normal.clear();
        }
    }

    /// Renumbers the grains of the list after a removal: `map[i]` is grain i's new id, `u32::MAX`
    /// if it was removed. Pairs with a removed grain go; the others keep their history, in their
    /// order (the map keeps the grains' order, so the list stays sorted). `grains_first`: the first
    /// member is a grain too (grain–grain pairs), not a wall's or body's index.
    pub(crate) fn renumber(&mut self, map: &[u32], grains_first: bool) {
        let recorded = self.force.len() == self.first.len();
        let mut w = 0;
        for k in 0..self.first.len() {
            let a = if grains_first { map[self.first[k] as usize] } else { self.first[k] };
            let b = map[self.second[k] as usize];
            if a == u32::MAX || b == u32::MAX {
                continue;
            }
            (self.first[w], self.second[w], self.hist[w]) = (a, b, self.hist[k]);
            if !self.roll.is_empty() {
                self.roll[w] = self.roll[k];
            }
            if recorded {
                (self.force[w], self.normal[w]) = (self.force[k], self.normal[k]);
            }
            w += 1;
        }
        self.first.truncate(w);
        self.second.truncate(w);
        self.hist.truncate(w);
        if !self.roll.is_empty() {
            self.roll.truncate(w);
        }
        if recorded {
            self.force.truncate(w);
            self.normal.truncate(w);
        }
    }

    /// Keeps a rolling history for every pair (`on`: zero for pairs that had none) or none.
    pub(crate) fn set_rolling(&mut self, on: bool) {
        if on {
            self.roll.resize(self.first.len(), Vec3::ZERO);
        } else {
            self.roll = Vec::new();
        }
    }

    /// Ensures the recording arrays match the list length (after recording is switched on).
    pub(crate) fn ensure_recording(&mut self, record: bool) {
        let n = if record { self.first.len() } else { 0 };
        self.force.resize(n, Vec3::ZERO);
        self.normal.resize(n, 0.0);
    }

    /// Heap bytes held (including rebuild scratch).
    pub fn heap_bytes(&self) -> usize {
        let v3 = std::mem::size_of::<Vec3>();
        (self.first.capacity() + self.second.capacity()) * 4
            + (self.hist.capacity() + self.force.capacity() + self.roll.capacity()) * v3
            + self.normal.capacity() * 8
            + self.carry.capacity() * std::mem::size_of::<(u32, u32)>()
    }
}

/// A uniform cell grid over the grains' bounding box, rebuilt with a counting sort.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Grid {
    origin: Vec3,
    inv_h: Real,
    dims: [usize; 3],
    cell_start: Vec<u32>,
    items: Vec<u32>,
    cell_of: Vec<u32>,
    cand: Vec<u32>,
}

impl Grid {
    /// Builds the grain-pair candidate list into `pairs` (pairs closer than R_i + R_j + skin).
    pub fn build_pairs(&mut self, x: &[Vec3], radius: &[Real], skin: Real, pairs: &mut PairList, record: bool) {
        pairs.begin();
        let n = x.len();
        if n < 2 {
            pairs.finish(record);
            return;
        }
        let r_max = radius.iter().copied().fold(0.0, Real::max);
        let mut lo = x[0];
        let mut hi = x[0];
        for p in x {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        let mut h = 2.0 * r_max + skin;
        let ext = hi - lo;
        // Keep the cell count within a few per grain even when grains are spread out.
        let max_cells = (4 * n + 64) as Real;
        loop {
            let cells = ((ext.x / h).floor() + 1.0) * ((ext.y / h).floor() + 1.0) * ((ext.z / h).floor() + 1.0);
            if cells <= max_cells {
                break;
            }
            h *= (cells / max_cells).cbrt() * 1.01;
        }
        self.origin = lo;
        self.inv_h = 1.0 / h;
        self.dims = [(ext.x * self.inv_h) as usize + 1, (ext.y * self.inv_h) as usize + 1, (ext.z * self.inv_h) as usize + 1];
        let [nx, ny, nz] = self.dims;
        let n_cells = nx * ny * nz;
        super::clear_for(&mut self.cell_start, n_cells + 1);
        self.cell_start.resize(n_cells + 1, 0);
        super::clear_for(&mut self.cell_of, n);
        for p in x {
            let c = self.cell_coords(*p);
            let id = (c[2] * ny + c[1]) * nx + c[0];
            self.cell_of.push(id as u32);
            self.cell_start[id + 1] += 1;
        }
        for c in 0..n_cells {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        super::clear_for(&mut self.items, n);
        self.items.resize(n, 0);
        {
            // Counting sort, stable in grain id: each cell lists its grains in increasing order.
            let mut fill: Vec<u32> = std::mem::take(&mut self.cand);
            super::clear_for(&mut fill, n_cells);
            fill.extend_from_slice(&self.cell_start[..n_cells]);
            for i in 0..n {
                let c = self.cell_of[i] as usize;
                self.items[fill[c] as usize] = i as u32;
                fill[c] += 1;
            }
            self.cand = fill;
        }
        for i in 0..n {
            let xi = x[i];
            let ri = radius[i];
            let c = self.cell_coords(xi);
            self.cand.clear();
            // The three cells of a row (x, then y, then z) are consecutive ids, so their grains
            // are one run of `items`: nine runs instead of 27 cells.
            let (x0, x1) = (c[0].saturating_sub(1), (c[0] + 1).min(nx - 1));
            for cz in c[2].saturating_sub(1)..=(c[2] + 1).min(nz - 1) {
                for cy in c[1].saturating_sub(1)..=(c[1] + 1).min(ny - 1) {
                    let row = (cz * ny + cy) * nx;
                    for &j in &self.items[self.cell_start[row + x0] as usize..self.cell_start[row + x1 + 1] as usize] {
                        if (j as usize) > i {
                            let cut = ri + radius[j as usize] + skin;
                            if (x[j as usize] - xi).length_squared() < cut * cut {
                                self.cand.push(j);
                            }
                        }
                    }
                }
            }
            self.cand.sort_unstable();
            for &j in &self.cand {
                pairs.push_candidate(i as u32, j);
            }
        }
        pairs.finish(record);
    }

    #[inline]
    fn cell_coords(&self, p: Vec3) -> [usize; 3] {
        let q = (p - self.origin) * self.inv_h;
        [
            (q.x.max(0.0) as usize).min(self.dims[0] - 1),
            (q.y.max(0.0) as usize).min(self.dims[1] - 1),
            (q.z.max(0.0) as usize).min(self.dims[2] - 1),
        ]
    }

    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        (self.cell_start.capacity() + self.items.capacity() + self.cell_of.capacity() + self.cand.capacity()) * 4
    }
}

/// Builds the grain–wall candidate list: grain i near wall w when its centre is closer than
/// R_i + skin to the plane (walls in order, grains in increasing id).
pub fn build_wall_pairs(x: &[Vec3], radius: &[Real], walls: &[super::walls::Wall], skin: Real, pairs: &mut PairList, record: bool) {
    pairs.begin();
    for (w, wall) in walls.iter().enumerate() {
        for i in 0..x.len() {
            if wall.distance(x[i]) < radius[i] + skin {
                pairs.push_candidate(w as u32, i as u32);
            }
        }
    }
    pairs.finish(record);
}

/// Builds the grain–body candidate list: grain i near body b when its surface is closer than the
/// skin to the body's (bodies in order, grains in increasing id). A body is far from most grains,
/// and this runs only at rebuilds, so it tests every grain.
pub fn build_body_pairs(x: &[Vec3], radius: &[Real], bodies: &[Body], skin: Real, pairs: &mut PairList, record: bool) {
    pairs.begin();
    for (b, body) in bodies.iter().enumerate() {
        for i in 0..x.len() {
            if body.gap(x[i], radius[i]) < skin {
                pairs.push_candidate(b as u32, i as u32);
            }
        }
    }
    pairs.finish(record);
}

crate::persist::persist_fields!(PairList { first, second, hist, force, normal, roll; carry, carry_roll });
crate::persist::persist_fields!(SkinReference { x, x_err, walls, bodies, stale });

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use std::collections::BTreeMap;

    /// The in-place merge of a rebuild against a map from pair to history: every pair of the new
    /// list gets the history it had in the old one (zero if it had none), whatever the lists'
    /// overlap, including carried pairs missing from the new list (dropped) and new lists shorter
    /// or longer than the old.
    #[test]
    fn rebuild_merge_keeps_each_pairs_history() {
        let mut rng = Rng::new(7);
        let mut list = PairList::default();
        for round in 0..200 {
            // A random sorted set of pairs (i < j) over a few grains, about half with a history.
            let grains = 2 + (rng.next_u64() % 40) as u32;
            let density = rng.uniform();
            let mut set = Vec::new();
            for i in 0..grains {
                for j in i + 1..grains {
                    if rng.uniform() < density * 0.3 {
                        set.push((i, j));
                    }
                }
            }
            // The old list is what the last round left; give each pair a fresh history or none.
            let old: BTreeMap<(u32, u32), Vec3> = (0..list.len())
                .map(|k| {
                    let h = if rng.uniform() < 0.5 { Vec3::ZERO } else { Vec3::new(rng.uniform(), -rng.uniform(), round as Real) };
                    list.hist[k] = h;
                    ((list.first[k], list.second[k]), h)
                })
                .collect();
            list.begin();
            for &(i, j) in &set {
                list.push_candidate(i, j);
            }
            list.finish(round % 3 == 0);
            assert_eq!((list.first.len(), list.second.len(), list.hist.len()), (set.len(), set.len(), set.len()));
            for (k, &key) in set.iter().enumerate() {
                assert_eq!((list.first[k], list.second[k]), key);
                let want = old.get(&key).copied().unwrap_or(Vec3::ZERO);
                assert_eq!(list.hist[k].to_array().map(f64::to_bits), want.to_array().map(f64::to_bits), "round {round}, pair {key:?}");
            }
            assert_eq!(list.force.len(), if round % 3 == 0 { set.len() } else { 0 });
        }
    }
}
