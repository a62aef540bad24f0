//! The passes against one contact at a time, and the galloping search of a chunk's end.

use super::pair_law::eval_pair_observed;
use super::pair_pass::block_pass_as;
use super::wall_pass::{WALL_BLOCK, WallJob, WallOut, WallSum, eval_wall, wall_pass};
use super::*;
use crate::sim::contact::NoObserver;
use crate::sim::material::{Material, TangentialHistory};
use crate::sim::{WorldBuilder, WorldConfig};

/// The forward search of a chunk's end against a binary search of the whole rest, on sorted
/// lists with runs of equal grains, from every start and for every bound.
#[test]
fn first_from_is_the_binary_search() {
    let mut seed = 7u64;
    for len in [0usize, 1, 2, 3, 17, 200] {
        let mut a = Vec::with_capacity(len);
        let mut g = 0u32;
        for _ in 0..len {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            g += (seed >> 62) as u32; // steps of 0 to 3: runs and gaps
            a.push(g);
        }
        for ke in [len, len / 2] {
            for k0 in 0..=ke {
                for c in 0..=g as usize + 2 {
                    assert_eq!(
                        galloping_partition_point(&a, k0, ke, c),
                        k0 + a[k0..ke].partition_point(|&i| (i as usize) < c),
                        "{a:?} {k0} {ke} {c}"
                    );
                }
            }
        }
    }
}

/// The lane passes against one contact at a time: on a settled packing of two materials (one
/// frictionless, one stiffer) against five walls, with histories built up, the pair pass and
/// the wall pass give the forces, torques, histories and wall sums of [`eval_pair_observed`]
/// and [`eval_wall`] summed in list order, bit for bit, on every kernel this processor has
/// (hardware gathers or loads), in both compilations of the pair pass (for ranges with every
/// second grain inside, and for any range) and with the list split between them.
#[test]
fn lane_passes_equal_one_contact_at_a_time() {
    let grains = crate::scene::packing::parse_packing(include_str!("../../../tests/data/packing-500.txt")).unwrap();
    let mut b = WorldBuilder::new(WorldConfig { checkpoint_interval: 0, ..Default::default() });
    let rough = b.material(Material { friction: 0.5, restitution: 0.5, ..Default::default() });
    let smooth = b.material(Material { friction: 0.0, youngs_modulus: 3e7, restitution: 0.7, ..Default::default() });
    for (k, (x, r)) in grains.iter().enumerate() {
        b.grain(*x, *r, if k % 3 == 0 { smooth } else { rough });
    }
    b.walls = crate::sim::walls::open_box(0.02, 0.02, 0.3);
    let mut w = b.build().unwrap();
    w.run(300).unwrap();
    assert!(w.stats().contacts > 300, "{} contacts", w.stats().contacts);
    assert!(w.state.pairs.hist.iter().filter(|h| **h != Vec3::ZERO).count() > 150);
    assert!(w.state.wall_pairs.hist.iter().filter(|h| **h != Vec3::ZERO).count() > 50);

    let p = &w.state.particles;
    let n = p.len();
    let kin = PassGrains::read(p);
    // One radius and one density: the pass also runs compiled for uniform grains.
    assert!(w.uniform.is_some());
    let law = |kernel, uniform: Option<(Real, Real)>, model| PassConstants {
        params: &w.pair_params,
        n_materials: w.materials.len(),
        model,
        dt: w.config.dt,
        tangential: w.tangential,
        skip_frictionless: true,
        uniform,
        // With the uniform grains, also the prefetches of the large worlds.
        prefetch: uniform.is_some(),
        kernel,
    };
    let (pairs, wp) = (&w.state.pairs, &w.state.wall_pairs);
    let blocks = n.div_ceil(WALL_BLOCK);
    use crate::sim::material::{Damping, HistoryRotation, TangentialStiffness};
    // The default model (which the pair pass compiles with its choices known) and one that
    // differs in every choice.
    let other = ContactModel {
        damping: Damping::Constant { gamma_n: 1e-3, gamma_t: 5e-4 },
        tangential_stiffness: TangentialStiffness::Constant(2e4),
        history_rotation: HistoryRotation::ProjectRescale,
        tangential_history: TangentialHistory::Force,
        allow_attraction: false,
        tangential_damping: false,
        // The force passes do not read the rolling stage's choices.
        ..ContactModel::DEFAULT
    };
    assert_eq!(w.config.model, ContactModel::DEFAULT);
    for model in [&ContactModel::DEFAULT, &other] {
        // One contact at a time.
        let scalar = law(SimdKernel::Baseline, None, model);
        let (mut f, mut t, mut h, mut wh) = (vec![Vec3::ZERO; n], vec![Vec3::ZERO; n], pairs.hist.clone(), wp.hist.clone());
        let mut sums = vec![WallSum::default(); w.state.walls.len() * blocks];
        // The pass's counters: touching pairs, sliding ones, and the worst overlap (the first
        // pair of equals).
        let mut stats = PassStats::default();
        for (k, hk) in h.iter_mut().enumerate() {
            let (i, j) = (pairs.first[k] as usize, pairs.second[k] as usize);
            if let Some(o) = eval_pair_observed(&kin, &scalar, &kin.grain(i), j, hk, &mut NoObserver) {
                stats.contacts += 1;
                stats.sliding += o.sliding as usize;
                if o.ratio > stats.worst.ratio {
                    stats.worst = WorstOverlap { ratio: o.ratio, index: k, i, j, with: Touching::Grain };
                }
                f[i] += o.force;
                t[i] -= o.ti;
                f[j] -= o.force;
                t[j] -= o.tj;
            }
        }
        for (k, hk) in wh.iter_mut().enumerate() {
            let (wi, i) = (wp.first[k] as usize, wp.second[k] as usize);
            let (wall, pp) = (&w.state.walls[wi], &w.wall_params[wi * w.materials.len() + p.material[i] as usize]);
            if let Some((c, dist, _)) = eval_wall(wall, i, &kin, pp, &scalar, hk, &mut NoObserver) {
                f[i] += c.force;
                t[i] -= dist * wall.normal.cross(c.tangential);
                let s = &mut sums[wi * blocks + i / WALL_BLOCK];
                s.force -= c.force;
                s.normal += c.normal;
                s.tangential += c.tangential.length();
            }
        }
        // The passes, on each kernel.
        // The first entry whose bits differ, if any.
        let differ = |a: &[Vec3], b: &[Vec3]| {
            let bits = |v: &Vec3| [v.x, v.y, v.z].map(f64::to_bits);
            (0..a.len().max(b.len())).find(|&k| a.get(k).map(bits) != b.get(k).map(bits)).map(|k| (k, a.get(k).copied(), b.get(k).copied()))
        };
        // Every kernel this processor runs (the baseline always; the others are forced in
        // turn, whatever `GRAINLAB_SIMD` says).
        let kernels = SimdKernel::all();
        assert_eq!(kernels[0], SimdKernel::Baseline);
        println!("lane passes checked on: {}", kernels.iter().map(|k| k.path().to_string()).collect::<Vec<_>>().join(", "));
        // Each kernel three ways: the compilation for pairs inside, the general one, and the
        // list split between them at its middle; each with the radii and masses loaded and taken
        // as the grains' common ones.
        let ways = kernels.into_iter().flat_map(|k| [(k, 0), (k, 1), (k, 2)]).flat_map(|(k, way)| [(k, way, None), (k, way, w.uniform)]);
        for (kernel, way, uniform) in ways {
            let law = law(kernel, uniform, model);
            let (mut lf, mut lt, mut lh, mut lwh) = (vec![Vec3A::ZERO; n], vec![Vec3A::ZERO; n], pairs.hist.clone(), wp.hist.clone());
            let mut lsums = vec![WallSum::default(); sums.len()];
            let out = RangeOut { force: &mut lf, torque: &mut lt, hist: &mut lh, rec_force: &mut [], rec_normal: &mut [] };
            let range = (0, n, 0, pairs.len());
            let lstats = match way {
                0 | 1 => block_pass_as(&kin, &law, (&pairs.first, &pairs.second), range, out, &[], way == 0),
                _ => block_pass(&kin, &law, (&pairs.first, &pairs.second), range, out, &[], pairs.len() / 2),
            };
            let out = WallOut {
                hist: lwh.as_mut_ptr(),
                rec_force: std::ptr::null_mut(),
                rec_normal: std::ptr::null_mut(),
                record: false,
                sums: lsums.as_mut_ptr(),
                blocks,
            };
            // SAFETY: one call over the whole list; the pointers are into live vectors of the
            // list's and the sums' lengths.
            let job = WallJob { walls: &w.state.walls, params: &w.wall_params, list: (&wp.first, &wp.second), out };
            unsafe { wall_pass(&kin, &law, job, &[(0, wp.len() as u32)], 0, &mut lf, &mut lt) };
            let kernel = format!("{kernel:?}, way {way}, uniform {uniform:?}, {model:?}");
            let (lf, lt): (Vec<Vec3>, Vec<Vec3>) = (lf.iter().map(|v| v.get()).collect(), lt.iter().map(|v| v.get()).collect());
            assert_eq!(differ(&lf, &f), None, "forces, {kernel}");
            assert_eq!(differ(&lt, &t), None, "torques, {kernel}");
            assert_eq!(differ(&lh, &h), None, "pair histories, {kernel}");
            assert_eq!(differ(&lwh, &wh), None, "wall histories, {kernel}");
            assert_eq!(lsums, sums, "wall sums, {kernel}");
            assert_eq!(
                (lstats.contacts, lstats.sliding, lstats.worst.ratio.to_bits(), lstats.worst.index, lstats.worst.i, lstats.worst.j),
                (stats.contacts, stats.sliding, stats.worst.ratio.to_bits(), stats.worst.index, stats.worst.i, stats.worst.j),
                "pass counters, {kernel}"
            );
        }
        assert!(stats.sliding > 0 && stats.worst.ratio > 0.0, "the scene has sliding contacts and overlaps");
    }
}
