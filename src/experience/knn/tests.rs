//! The kNN search against brute force on every code path, the bounds, the widened roots.

use super::synthetic::synthetic_sets;
use super::*;
use crate::experience::distance::{ALPHA, distance, nearest_sum};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn same(a: &[Neighbour], b: &[Neighbour]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| x.index == y.index && x.distance.to_bits() == y.distance.to_bits())
}

fn check(index: &KnnIndex, q: &ContactSet, k: usize, exclude: Option<usize>) {
    let got = index.query(q, k, exclude);
    let want = index.brute_force(q, k, exclude);
    assert!(
        same(&got, &want),
        "k={k} exclude={exclude:?}\n got {got:?}\nwant {want:?}"
    );
    for n in &got {
        assert_eq!(
            n.distance.to_bits(),
            distance(q, &index.set(n.index), index.alpha()).to_bits()
        );
    }
}

/// A copy of `s` moved by up to `jitter` mm per coordinate, sometimes with a contact dropped or
/// added, its DOF moved by up to 0.02 rad.
fn perturbed(s: &ContactSet, jitter: f32, rng: &mut ChaCha8Rng) -> ContactSet {
    let mut points: Vec<[f32; 3]> = s
        .points
        .iter()
        .map(|p| p.map(|v| v + rng.random_range(-jitter..=jitter)))
        .collect();
    match rng.random_range(0..3) {
        0 if points.len() > 1 => {
            points.swap_remove(rng.random_range(0..points.len()));
        }
        1 => points.push(points[0].map(|v| v + 2.0)),
        _ => {}
    }
    ContactSet {
        points,
        dofs: s.dofs.iter().map(|d| d + rng.random_range(-0.02..0.02)).collect(),
    }
}

#[test]
fn fresh_queries_match_brute_force() {
    let index = KnnIndex::new(synthetic_sets(3000, 11), ALPHA);
    for (i, q) in synthetic_sets(200, 12).iter().enumerate() {
        // 100 is more than the 32 seeds.
        check(&index, q, [1, 5, 17, 100][i % 4], None);
    }
}

/// Every code path this CPU can run, best first (so the last one is the portable code).
fn levels() -> Vec<Simd> {
    let best = simd();
    [Simd::Avx512, Simd::Avx2, Simd::Portable]
        .into_iter()
        .filter(|&l| l <= best)
        .collect()
}

/// Runs `f` with the search capped at `level`, restoring the cap afterwards.
fn at_level<T>(level: Simd, f: impl FnOnce() -> T) -> T {
    SIMD_CAP.with(|c| c.set(level));
    let out = f();
    SIMD_CAP.with(|c| c.set(Simd::Avx512));
    out
}

/// The same with each lower code path: AVX2 (what a CPU without AVX-512 runs) and portable.
#[test]
fn every_code_path_matches_brute_force() {
    let levels = levels();
    if !levels.contains(&Simd::Avx2) {
        println!("AVX2 path not tested: this CPU has no AVX2 and FMA");
    }
    let index = KnnIndex::new(synthetic_sets(2000, 13), ALPHA);
    for &level in levels.iter().skip(1) {
        at_level(level, || {
            let mut rng = ChaCha8Rng::seed_from_u64(14);
            for (i, q) in synthetic_sets(100, 15).iter().enumerate() {
                // 100 is more than the 32 seeds.
                check(&index, q, [1, 5, 17, 100][i % 4], None);
                let src = rng.random_range(0..index.len());
                let p = perturbed(&index.set(src), 0.3, &mut rng);
                check(&index, &p, 5, Some(src));
            }
        });
    }
}

/// The survivor scan of every code path against a plain filter: appended after what the
/// vector holds, in index order, ties with `tau` kept, NaN and grasps from `n` on left out,
/// for lengths that end inside a group of 8 and of 16.
#[test]
fn survivor_scans_match_a_plain_filter() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let lb0: Vec<f32> = (0..1008)
        .map(|i| {
            if i % 37 == 0 {
                f32::NAN
            } else {
                rng.random_range(0.0..100.0)
            }
        })
        .collect();
    for level in levels() {
        at_level(level, || {
            for n in [0usize, 1, 7, 8, 9, 15, 16, 17, 500, 997, 1000, 1008] {
                let lb0 = &lb0[..n.div_ceil(BLOCK).max(1) * BLOCK];
                for tau in [-1.0, 0.0, 8.0, lb0[5], 50.0, f32::INFINITY] {
                    let mut got = vec![7, 3];
                    survivors(lb0, tau, n, &mut got);
                    let want: Vec<u32> = [7, 3]
                        .into_iter()
                        .chain((0..n as u32).filter(|&i| lb0[i as usize] <= tau))
                        .collect();
                    assert_eq!(got, want, "{level:?}, n {n}, tau {tau}");
                }
            }
        });
    }
}

/// The AVX2 and AVX-512 bounds take `x * rsqrt(x)` for a square root and rely on the
/// instruction's documented worst relative error, 1.5 * 2^-12 (Intel SDM, AMD APM), being
/// below the coordinates' pre-scaling: checked here, on this CPU, over every f32 in [1, 4)
/// (the approximation depends on the mantissa and the exponent's parity) and a sample of the
/// whole range.
#[cfg(target_arch = "x86_64")]
#[test]
fn rsqrt_error_stays_inside_the_pre_scaling() {
    use std::arch::x86_64::*;
    if !levels().contains(&Simd::Avx2) {
        println!("skipped: this CPU has no AVX2 and FMA, so the search takes no rsqrt");
        return;
    }
    let (one, four) = (1.0f32.to_bits(), 4.0f32.to_bits());
    let sample = (1e-30f32.to_bits()..1e30f32.to_bits()).step_by(1021);
    let bits: Vec<u32> = (one..four).chain(sample).collect();
    let mut worst = 0.0f64;
    for chunk in bits.chunks_exact(8) {
        let x: [f32; 8] = std::array::from_fn(|l| f32::from_bits(chunk[l]));
        let mut d = [0.0f32; 8];
        // SAFETY: AVX2 is present (checked above); both arrays are 8 floats.
        unsafe {
            let v = _mm256_loadu_ps(x.as_ptr());
            _mm256_storeu_ps(d.as_mut_ptr(), _mm256_mul_ps(v, _mm256_rsqrt_ps(v)));
        }
        for l in 0..8 {
            let exact = (x[l] as f64).sqrt();
            worst = worst.max((d[l] as f64 / exact - 1.0).abs());
        }
    }
    // The documented bound plus the product's rounding.
    let bound = 1.5 / 4096.0 + f32::EPSILON as f64;
    assert!(worst <= bound, "x * rsqrt(x) off by {worst:e}, more than {bound:e}");
    // Pre-scaling by avx2::DOWN keeps every approximate distance below the true one.
    assert!((1.0 + worst) * (avx2::DOWN as f64) < 1.0);
    println!("worst relative error of x * rsqrt(x): {worst:e} (bound {bound:e})");
}

#[test]
fn perturbed_copies_match_brute_force_with_and_without_exclude() {
    let index = KnnIndex::new(synthetic_sets(3000, 21), ALPHA);
    let mut rng = ChaCha8Rng::seed_from_u64(22);
    for t in 0..200 {
        let src = rng.random_range(0..index.len());
        let jitter = [0.0, 0.3, 3.0][t % 3];
        let q = perturbed(&index.set(src), jitter, &mut rng);
        check(&index, &q, 5, None);
        check(&index, &q, 5, Some(src));
        let r = index.query(&q, 5, Some(src));
        assert!(r.iter().all(|n| n.index != src));
    }
    // An exact copy finds itself first at distance 0, and excluding it finds something else.
    let q = index.set(1234);
    assert_eq!(
        index.query(&q, 1, None),
        vec![Neighbour {
            index: 1234,
            distance: 0.0
        }]
    );
    assert_ne!(index.query(&q, 1, Some(1234))[0].index, 1234);
}

#[test]
fn ties_go_to_the_smaller_index() {
    let mut sets = synthetic_sets(400, 31);
    let dup = sets[7].clone();
    for i in [300, 42, 150] {
        sets[i] = dup.clone();
    }
    let index = KnnIndex::new(sets, ALPHA);
    let mut q = dup.clone();
    q.points[0][0] += 5.0;
    let r = index.query(&q, 3, None);
    assert_eq!(r.iter().map(|n| n.index).collect::<Vec<_>>(), vec![7, 42, 150]);
    assert!(r.iter().all(|n| n.distance == r[0].distance));
    let r = index.query(&q, 3, Some(42));
    assert_eq!(r.iter().map(|n| n.index).collect::<Vec<_>>(), vec![7, 150, 300]);
    check(&index, &q, 4, Some(150));
}

#[test]
fn small_indices_k_zero_and_empty_sets() {
    let sets = synthetic_sets(3, 41);
    let q = synthetic_sets(1, 42).remove(0);
    let index = KnnIndex::new(sets.clone(), ALPHA);
    assert_eq!(index.len(), 3);
    assert!(!index.is_empty());
    assert_eq!(index.query(&q, 5, None).len(), 3);
    assert_eq!(index.query(&q, 5, Some(1)).len(), 2);
    check(&index, &q, 5, None);
    check(&index, &q, 5, Some(1));
    assert!(index.query(&q, 0, None).is_empty());
    assert!(index.brute_force(&q, 0, None).is_empty());
    let empty_q = ContactSet {
        points: vec![],
        dofs: vec![0.5],
    };
    assert!(index.query(&empty_q, 5, None).is_empty());
    assert!(index.brute_force(&empty_q, 5, None).is_empty());

    let none = KnnIndex::new(Vec::new(), ALPHA);
    assert!(none.is_empty());
    assert!(none.query(&q, 5, None).is_empty());

    // A database grasp with no contacts is infinitely far: last, and only when k reaches it.
    let mut with_empty = sets;
    with_empty.insert(
        1,
        ContactSet {
            points: vec![],
            dofs: vec![0.2],
        },
    );
    let index = KnnIndex::new(with_empty, ALPHA);
    let r = index.query(&q, 4, None);
    assert_eq!(r.len(), 4);
    assert_eq!(
        r[3],
        Neighbour {
            index: 1,
            distance: f32::INFINITY
        }
    );
    check(&index, &q, 4, None);
    check(&index, &q, 2, None);
}

#[test]
fn dof_vectors_of_other_lengths() {
    let mut sets = synthetic_sets(500, 51);
    let mut rng = ChaCha8Rng::seed_from_u64(52);
    for s in sets.iter_mut().step_by(3) {
        s.dofs.push(rng.random_range(0.0..1.0));
    }
    sets[5].dofs.clear();
    let index = KnnIndex::new(sets, ALPHA);
    for (i, mut q) in synthetic_sets(30, 53).into_iter().enumerate() {
        match i % 3 {
            0 => q.dofs.clear(),
            1 => q.dofs.extend([0.3, 0.9]),
            _ => {}
        }
        check(&index, &q, 5, None);
    }
}

/// Every bound against the exact distance on whole databases, including far-off and tiny
/// queries (one or two contacts) and a weight other than ALPHA.
#[test]
fn bounds_never_exceed_the_distance() {
    for (alpha, seed) in [(ALPHA, 61), (7.0, 62)] {
        let index = KnnIndex::new(synthetic_sets(1500, seed), alpha);
        let mut queries = synthetic_sets(40, seed + 100);
        queries.push(ContactSet {
            points: vec![[10.0, 0.0, 0.0]],
            dofs: vec![0.1],
        });
        queries.push(ContactSet {
            points: vec![[300.0, -90.0, 50.0], [0.0, 0.0, 0.0]],
            dofs: vec![],
        });
        queries.push(index.set(3));
        let distances: Vec<Vec<f32>> = queries
            .iter()
            .map(|q| (0..index.len()).map(|i| distance(q, &index.set(i), alpha)).collect())
            .collect();
        // The first sum of Eq. 1 alone (the DOF term and the second sum weighted 0).
        let first_sums: Vec<Vec<f32>> = queries
            .iter()
            .map(|q| {
                (0..index.len())
                    .map(|i| nearest_sum(&q.points, &index.set(i).points) as f32)
                    .collect()
            })
            .collect();
        let all: Vec<u32> = (0..index.len() as u32).collect();
        let zeros = vec![0.0; index.blocks.len() * BLOCK];
        let mut tight = 0usize;
        // Each code path this CPU runs, against the exact distance and against the portable
        // LB1 (the same bound, differently rounded).
        for level in levels() {
            let mut lb0 = vec![0.0; index.blocks.len() * BLOCK];
            let mut seeds = BinaryHeap::new();
            for ((q, d), first) in queries.iter().zip(&distances).zip(&first_sums) {
                let mut p = Prepared::empty();
                let mut keys = Vec::new();
                let mut lower_a = vec![f32::NAN; lb0.len()];
                at_level(level, || {
                    index.prepare(q, &mut p);
                    index.pass_lb0(&p, &mut lb0, &mut seeds, None);
                    // LB1 of every grasp (against LB0 = 0, no threshold).
                    index.lb1_batch(&p, &all, &zeros, f32::INFINITY, &mut keys, &mut lower_a);
                });
                for (i, (&l, &f)) in lower_a.iter().zip(first).enumerate() {
                    assert!(l <= f, "{level:?} first-sum bound {l} > {f} for grasp {i}");
                }
                if level != Simd::Avx512 {
                    let tight = lower_a.iter().zip(first).filter(|(l, f)| **l > 0.5 * **f).count();
                    assert!(
                        tight * 2 > index.len(),
                        "{level:?}: only {tight} useful first-sum bounds"
                    );
                }
                assert_eq!(keys.len(), index.len());
                for (i, &kk) in keys.iter().enumerate() {
                    let (b1, at) = unkey(kk);
                    assert_eq!(at, i);
                    let d = d[i];
                    assert!(lb0[i] <= d, "{level:?} LB0 {} > distance {d} for grasp {i}", lb0[i]);
                    assert!(b1 <= d, "{level:?} LB1 {b1} > distance {d} for grasp {i}");
                    let portable = index.lb1_generic(i, &p).0;
                    assert!(
                        (b1 - portable).abs() <= 2e-3 * d.max(1.0),
                        "{level:?} LB1 {b1} vs portable {portable}"
                    );
                    tight += (b1 > 0.5 * d) as usize;
                }
            }
        }
        let tight = tight / levels().len();
        // And they are not vacuous: most LB1 are within a factor of 2 of the distance.
        assert!(tight * 2 > queries.len() * index.len(), "only {tight} tight bounds");
    }
}

/// Single contacts on whole millimetres in a 255 mm box: every grid step is exactly 1 mm, a
/// grasp's only cluster is its point, and `LB1` is as tight as a bound gets. It must still keep
/// the headroom that absorbs rounding.
#[test]
fn tight_bounds_keep_their_rounding_headroom() {
    let mut rng = ChaCha8Rng::seed_from_u64(81);
    let mut point = || [0, 1, 2].map(|_| rng.random_range(0..=255) as f32);
    let mut sets: Vec<ContactSet> = (0..300)
        .map(|_| ContactSet {
            points: vec![point()],
            dofs: vec![0.5],
        })
        .collect();
    sets[0].points[0] = [0.0; 3];
    sets[1].points[0] = [255.0; 3];
    let queries: Vec<ContactSet> = (0..20)
        .map(|_| ContactSet {
            points: vec![point()],
            dofs: vec![0.5],
        })
        .collect();
    let index = KnnIndex::new(sets, ALPHA);
    assert_eq!(index.grid.step, [1.0; 3]);
    let all: Vec<u32> = (0..index.len() as u32).collect();
    for level in levels() {
        let mut lb0 = vec![0.0; index.blocks.len() * BLOCK];
        let mut seeds = BinaryHeap::new();
        let mut tight = 0;
        for q in &queries {
            let mut p = Prepared::empty();
            let mut keys = Vec::new();
            at_level(level, || {
                index.prepare(q, &mut p);
                index.pass_lb0(&p, &mut lb0, &mut seeds, None);
                index.lb1_batch(
                    &p,
                    &all,
                    &vec![0.0; lb0.len()],
                    f32::INFINITY,
                    &mut keys,
                    &mut vec![0.0; lb0.len()],
                );
            });
            for (i, &kk) in keys.iter().enumerate() {
                let d = distance(q, &index.set(i), ALPHA);
                for b in [lb0[i], unkey(kk).0, index.lb1_generic(i, &p).0] {
                    assert!(
                        b <= d * (1.0 - 5e-5),
                        "{level:?}: bound {b} leaves no headroom below {d} (grasp {i})"
                    );
                }
                // The AVX2 code gives up 0.1 % to its pre-scaling, the others 0.01 %.
                tight += (unkey(kk).0 > d * 0.997) as usize;
            }
            at_level(level, || check(&index, q, 5, None));
        }
        assert!(tight > 5000, "{level:?}: only {tight} tight bounds");
    }
}

#[test]
fn quantised_radii_cover_radius_plus_margin() {
    let g = Grid {
        origin: [0.0; 3],
        step: [1.0; 3],
        r_unit: 0.0123,
        margin: 0.004,
    };
    for r in [0.0f32, 0.001, 0.5, 1.2345, 3.0] {
        let raw = RawSummary {
            centre: [[0; 3]; CLUSTERS],
            radius: [r; CLUSTERS],
            mean_radius: [r; CLUSTERS],
            count: [1; CLUSTERS],
        };
        let s = quantise(&raw, &g);
        for j in 0..CLUSTERS {
            for f in [3, 4] {
                assert!(
                    (s[j * FIELDS + f] as f32 * g.r_unit) as f64 >= r as f64 + g.margin,
                    "radius {r}"
                );
            }
        }
    }
}

#[test]
fn parallel_queries_agree_with_sequential_ones() {
    let index = KnnIndex::new(synthetic_sets(2000, 71), ALPHA);
    let qs = synthetic_sets(64, 72);
    let par: Vec<Vec<Neighbour>> = qs.par_iter().map(|q| index.query(q, 5, None)).collect();
    for (q, r) in qs.iter().zip(&par) {
        assert!(same(r, &index.query(q, 5, None)));
    }
}
