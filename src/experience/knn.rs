//! Exact k-nearest-neighbour search over contact sets under the contact distance of Eq. 1
//! ([`super::distance::distance`]).
//!
//! # How the search stays exact and fast
//!
//! Every grasp `B` is summarised by up to [`CLUSTERS`] clusters of its points: centre `c_j`
//! (quantised to a byte grid over the database's bounding box), radius `r_j = max |b - c_j|`, mean
//! radius `rho_j = (1/n_j) sum |b - c_j|` and count `n_j`, all measured from the *quantised* centre
//! and rounded up, so the summary is exact about what it claims. A query `A` is clustered the same
//! way (centres `q_i`, radius `R_i`, mean radius `P_i`, count `m_i`, in f32). Three valid lower
//! bounds of `dist(A, B)` follow from the triangle inequality; each one also adds the DOF term
//! `alpha * |s_A - s_B|` exactly, since it is cheap.
//!
//! * `LB0` (clusters against clusters, scanned over every grasp, 16 at a time, SIMD), with
//!   `D_ij = |q_i - c_j|`:
//!   - for `a` in query cluster `i`, `b` in cluster `j`: `|a - b| >= D_ij - |a - q_i| - r_j`, so
//!     `d(a, B) >= min_j (D_ij - r_j) - |a - q_i|`; summing over the `m_i` points of cluster `i`
//!     (each term of Eq. 1 is >= 0): `sum_{a in i} d(a, B) >= max(0, m_i (min_j (D_ij - r_j) - P_i))`.
//!   - for `b` in cluster `j`: `d(b, A) >= d(c_j, A) - |b - c_j|` (the distance to a set is
//!     1-Lipschitz) and `d(c_j, A) >= min_i (D_ij - R_i)`; summing over the cluster,
//!     `sum_{b in j} d(b, A) >= max(0, n_j (min_i (D_ij - R_i) - rho_j))`.
//! * `LB1` (the query's real points against the clusters, on the survivors of `LB0`): the same two
//!   steps with the query points themselves, `d(a, B) >= max(0, min_j (|a - c_j| - r_j))` and
//!   `sum_{b in j} d(b, A) >= max(0, n_j (min_a |a - c_j| - rho_j))`.
//! * The exact distance, computed with the same kernel as [`super::distance::distance`], in
//!   increasing order of the bound, stopping as soon as the bound exceeds the current k-th best.
//!   Each one is itself cut short (AVX2 kernel) once the part of the second sum computed so far,
//!   with `LB1`'s bound of the first sum (`sum_a max(0, min_j (|a - c_j| - r_j))`, kept per grasp)
//!   and the DOF term, is above the k-th best: such a grasp cannot enter the top k.
//!
//! A query runs: pass 1 (`LB0` of every grasp into a scratch array, keeping the few smallest as
//! seeds); the seeds resolved (`LB1`, then exact distances in bound order), which gives a k-th-best
//! distance `tau` close to the final one; pass 2 (every grasp with `LB0 <= tau`, tightened by
//! `LB1`, resolved in bound order). At 1M grasps about 2 % of the grasps survive `LB0` and 0.15 %
//! need an exact distance.
//!
//! Layout: pass 1 streams 16-grasp blocks of byte summaries (24 bytes a grasp, lanes innermost);
//! `LB1` reads one 32-byte record per survivor (the same summary and the first two DOFs; a grasp
//! with more DOFs gets the partial DOF distance there, still a lower bound, and the full one in
//! `LB0`). The exact stage reads the grasps' points from one array. Pass 1, the survivor scan and
//! `LB1` use AVX-512 where the CPU has it (module `avx512`), else AVX2 with FMA (`avx2`), else
//! portable code; the SIMD versions take the square root as `x * rsqrt(x)` of pre-shrunk
//! coordinates, so it never overestimates.
//!
//! Not used, because it is *not* a lower bound: `|A| * |mean(A) - mean(B)|` (it overshoots
//! `sum_a d(a, B)` for about half of all pairs; see the measured notes).
//!
//! The bounds are evaluated in f32 with the summaries' radii padded by a small margin and the
//! result scaled by `1 - 1e-4`, so rounding can never push a bound above the exactly computed
//! distance; a grasp is only skipped when its bound is *strictly* greater than the k-th best
//! distance, so ties (broken by the smaller index) are never lost. The result therefore equals
//! [`KnnIndex::brute_force`]: the same indices and the same distances, bit for bit.

use std::cell::RefCell;
use std::collections::BinaryHeap;

use rayon::prelude::*;
use serde::Serialize;

use super::distance::{ContactSet, SoaPoints, distance_soa, distance_soa_below};

/// Clusters summarising each database grasp for the lower bounds; four matches the 2-4 contact
/// patches of a typical grasp and measured best in the notes.
pub const CLUSTERS: usize = 4;

/// Clusters of the query for `LB0`.
const QUERY_CLUSTERS: usize = 4;

/// Grasps per summary block: one AVX-512 register of f32 lanes.
const BLOCK: usize = 16;

/// Fields per cluster in a summary: x, y, z (grid units), r, rho (radius units), n.
const FIELDS: usize = 6;

/// Factor applied to every bound: covers the f32 rounding of the bound's own arithmetic (relative
/// error well under 1e-5 for a few dozen terms) and of the exact distance (about 1e-7).
const SAFE: f32 = 1.0 - 1e-4;

/// Seeds: the grasps with the smallest `LB0`, resolved first to get a good k-th-best distance
/// before the survivors of `LB0` are collected. One per 2048 grasps, between 32 and 512: more seeds
/// cost heap updates in pass 1 and exact distances, fewer leave a looser threshold (measured: at
/// 1M grasps 512 seeds bring the threshold to within 1 % of the final k-th distance).
fn seed_count(n: usize) -> usize {
    (n / 2048).clamp(32, 512)
}

/// How many candidates ahead the `LB1` and exact stages prefetch (they hop around memory).
const PREFETCH: usize = 8;

/// One neighbour found by [`KnnIndex::query`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Neighbour {
    /// Position of the grasp in the index (the order of the sets given to [`KnnIndex::new`]).
    pub index: usize,
    /// Its contact distance to the query, mm (Eq. 1).
    pub distance: f32,
}

/// Summaries of 16 grasps, lanes innermost so one load fills a SIMD register: `f[cluster][field]`.
#[derive(Clone, Copy)]
#[repr(C, align(64))]
struct Block {
    f: [[[u8; BLOCK]; FIELDS]; CLUSTERS],
}

/// One grasp's summary for the `LB1` stage, in one half cache line: clusters
/// (`[cluster * FIELDS + field]`, as in [`Block`]) and its first two DOFs.
#[derive(Clone, Copy, Default)]
#[repr(C, align(32))]
struct Record {
    s: [u8; CLUSTERS * FIELDS],
    dofs: [f32; 2],
}

/// The byte grid of cluster centres and the radius unit, shared by all summaries.
#[derive(Clone, Copy, Debug)]
struct Grid {
    origin: [f32; 3],
    step: [f32; 3],
    /// mm per radius unit.
    r_unit: f32,
    /// Absolute padding (mm) added to every radius, covering f32 rounding of distances.
    margin: f64,
}

/// An exact k-nearest-neighbour index over contact sets.
pub struct KnnIndex {
    /// Every grasp's contact points, one grasp after another in index order: the exact stage reads
    /// them from one array instead of chasing a separate allocation per grasp.
    points: Vec<[f32; 3]>,
    /// Grasp `i`'s points are `points[starts[i]..starts[i + 1]]`.
    starts: Vec<usize>,
    /// Every grasp's DOFs, laid out the same way.
    set_dofs: Vec<f32>,
    dof_starts: Vec<usize>,
    alpha: f32,
    grid: Grid,
    /// `LB0` summaries, 16 grasps per block, scanned in full by every query.
    blocks: Vec<Block>,
    /// The same summaries per grasp: one memory access per survivor in the `LB1` stage instead of six.
    records: Vec<Record>,
    /// Length of the DOF vectors stored below (the longest in the database; shorter ones padded
    /// with 0, as the distance does).
    dof_dim: usize,
    /// DOFs per block: `[block][dof][lane]`.
    dofs: Vec<f32>,
}

/// A query prepared once: transposed points, clusters, DOFs.
struct Prepared {
    /// The points for the exact distance.
    soa: SoaPoints,
    /// The points relative to the grid origin (for `LB1`; the SIMD versions scale them by their
    /// `DOWN` as they broadcast them).
    rel: Vec<[f32; 3]>,
    /// Query clusters relative to the grid origin, with radius, mean radius and count; padded to
    /// [`QUERY_CLUSTERS`] with copies of cluster 0 of count 0.
    centres: [[f32; 3]; QUERY_CLUSTERS],
    radius: [f32; QUERY_CLUSTERS],
    mean_radius: [f32; QUERY_CLUSTERS],
    count: [f32; QUERY_CLUSTERS],
    /// Query DOFs padded or cut to the index's `dof_dim`, and the squared norm of the cut part.
    dofs: Vec<f32>,
    dof_extra: f32,
    /// Scratch for the query's k-means.
    assign: Vec<u8>,
}

/// Reusable per-thread buffers, so a query allocates nothing once warm.
#[derive(Default)]
struct Scratch {
    lb0: Vec<f32>,
    /// Per grasp, the `LB1` stage's lower bound of the first sum of Eq. 1 (query to grasp): lets
    /// the exact stage stop a distance that cannot enter the top k. Valid for the grasps that
    /// went through `LB1` in this query, which are the only ones the exact stage sees.
    lower_a: Vec<f32>,
    survivors: Vec<u32>,
    candidates: Vec<u64>,
    seeds: BinaryHeap<(u32, u32)>,
    rowmin: Vec<f32>,
    top: Vec<Neighbour>,
    prepared: Option<Prepared>,
}

thread_local! {
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
}

impl std::fmt::Debug for KnnIndex {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("KnnIndex")
            .field("len", &self.len())
            .field("alpha", &self.alpha)
            .field("dof_dim", &self.dof_dim)
            .finish_non_exhaustive()
    }
}

impl KnnIndex {
    /// Builds the index over `sets` (their order gives the neighbours' indices), with DOF weight
    /// `alpha` (normally [`super::distance::ALPHA`]). Summaries are computed in parallel (rayon);
    /// the result does not depend on the thread count.
    ///
    /// Panics if `alpha` is negative or not finite. Coordinates are expected to be finite.
    pub fn new(sets: Vec<ContactSet>, alpha: f32) -> KnnIndex {
        // A negative weight would make the DOF term subtract, and no bound below would hold.
        assert!(
            alpha >= 0.0 && alpha.is_finite(),
            "alpha must be finite and >= 0, got {alpha}"
        );
        let grid0 = grid_of(&sets);
        // Cluster every grasp; radii are exact (f64, rounded up to f32) until the radius unit is known.
        let raw: Vec<RawSummary> = sets.par_iter().map(|s| raw_summary(&s.points, &grid0)).collect();
        let max_r = raw.iter().flat_map(|r| r.radius.iter()).fold(0.0f32, |m, &v| m.max(v));
        // 254 units span the largest radius (plus its margin), so the rounded-up byte never overflows.
        let r_unit = (((max_r as f64 + grid0.margin) * (1.0 + 1e-6)) / 254.0).max(1e-6) as f32;
        let grid = Grid { r_unit, ..grid0 };
        let records: Vec<Record> = raw
            .par_iter()
            .zip(&sets)
            .map(|(r, set)| Record {
                s: quantise(r, &grid),
                dofs: [0, 1].map(|d| set.dofs.get(d).copied().unwrap_or(0.0)),
            })
            .collect();
        drop(raw);

        let n_blocks = sets.len().div_ceil(BLOCK);
        let mut blocks = vec![
            Block {
                f: [[[0; BLOCK]; FIELDS]; CLUSTERS]
            };
            n_blocks
        ];
        for (i, r) in records.iter().enumerate() {
            let b = &mut blocks[i / BLOCK];
            for j in 0..CLUSTERS {
                for f in 0..FIELDS {
                    b.f[j][f][i % BLOCK] = r.s[j * FIELDS + f];
                }
            }
        }
        let dof_dim = sets.iter().map(|s| s.dofs.len()).max().unwrap_or(0);
        let mut dofs = vec![0.0f32; n_blocks * dof_dim * BLOCK];
        for (i, s) in sets.iter().enumerate() {
            for (d, &v) in s.dofs.iter().enumerate() {
                dofs[((i / BLOCK) * dof_dim + d) * BLOCK + i % BLOCK] = v;
            }
        }
        let mut points = Vec::with_capacity(sets.iter().map(|s| s.points.len()).sum());
        let mut set_dofs = Vec::with_capacity(sets.iter().map(|s| s.dofs.len()).sum());
        let mut starts = Vec::with_capacity(sets.len() + 1);
        let mut dof_starts = Vec::with_capacity(sets.len() + 1);
        starts.push(0);
        dof_starts.push(0);
        for s in &sets {
            points.extend_from_slice(&s.points);
            set_dofs.extend_from_slice(&s.dofs);
            starts.push(points.len());
            dof_starts.push(set_dofs.len());
        }
        KnnIndex {
            points,
            starts,
            set_dofs,
            dof_starts,
            alpha,
            grid,
            blocks,
            records,
            dof_dim,
            dofs,
        }
    }

    /// Number of grasps in the index.
    pub fn len(&self) -> usize {
        self.starts.len() - 1
    }

    /// Whether the index holds no grasps.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The contact set of grasp `i`, as given to [`KnnIndex::new`]. Panics if `i >= len()`.
    pub fn set(&self, i: usize) -> ContactSet {
        ContactSet {
            points: self.points_of(i).to_vec(),
            dofs: self.dofs_of(i).to_vec(),
        }
    }

    /// Grasp `i`'s contact points.
    #[inline(always)]
    fn points_of(&self, i: usize) -> &[[f32; 3]] {
        &self.points[self.starts[i]..self.starts[i + 1]]
    }

    /// Grasp `i`'s DOFs.
    #[inline(always)]
    fn dofs_of(&self, i: usize) -> &[f32] {
        &self.set_dofs[self.dof_starts[i]..self.dof_starts[i + 1]]
    }

    /// The DOF weight the index was built with.
    pub fn alpha(&self) -> f32 {
        self.alpha
    }

    /// Heap memory held by the index, bytes (by capacity, without the allocator's own overhead):
    /// the sets' points and DOFs and the search summaries.
    pub fn memory_bytes(&self) -> usize {
        self.points.capacity() * size_of::<[f32; 3]>()
            + (self.starts.capacity() + self.dof_starts.capacity()) * size_of::<usize>()
            + self.set_dofs.capacity() * size_of::<f32>()
            + self.blocks.capacity() * size_of::<Block>()
            + self.records.capacity() * size_of::<Record>()
            + self.dofs.capacity() * size_of::<f32>()
    }

    /// The `k` grasps nearest to `q` under Eq. 1, nearest first, ties broken by the smaller index,
    /// leaving out grasp `exclude` (e.g. the query's own entry). Exact: equal to
    /// [`KnnIndex::brute_force`], distances bit for bit. Fewer than `k` when the index holds fewer
    /// (grasps with no contacts come last, at infinite distance); empty if `q` has no contacts or
    /// `k == 0`.
    ///
    /// Single-threaded; run queries in parallel from the caller (each thread keeps its own scratch,
    /// about 4 bytes per grasp).
    pub fn query(&self, q: &ContactSet, k: usize, exclude: Option<usize>) -> Vec<Neighbour> {
        if q.points.is_empty() || k == 0 || self.is_empty() {
            return Vec::new();
        }
        SCRATCH.with(|s| match s.try_borrow_mut() {
            Ok(mut s) => self.search(&mut s, q, k, exclude),
            Err(_) => self.search(&mut Scratch::default(), q, k, exclude),
        })
    }

    /// The reference for [`KnnIndex::query`]: the exact distance to every grasp, same contract.
    pub fn brute_force(&self, q: &ContactSet, k: usize, exclude: Option<usize>) -> Vec<Neighbour> {
        if q.points.is_empty() || k == 0 {
            return Vec::new();
        }
        let mut soa = SoaPoints::default();
        soa.fill(&q.points);
        let mut rowmin = Vec::new();
        let mut top = Vec::with_capacity(k + 1);
        for i in 0..self.len() {
            if Some(i) == exclude {
                continue;
            }
            let d = distance_soa(
                &soa,
                &q.dofs,
                self.points_of(i),
                self.dofs_of(i),
                self.alpha,
                &mut rowmin,
            );
            push_top(&mut top, k, Neighbour { index: i, distance: d });
        }
        top
    }

    fn search(&self, s: &mut Scratch, q: &ContactSet, k: usize, exclude: Option<usize>) -> Vec<Neighbour> {
        let mut p = s.prepared.take().unwrap_or_else(Prepared::empty);
        self.prepare(q, &mut p);
        let n = self.len();
        s.top.clear();

        // Pass 1: LB0 for every grasp, remembering the smallest few (the seeds).
        s.lb0.resize(self.blocks.len() * BLOCK, 0.0);
        s.lower_a.resize(self.blocks.len() * BLOCK, 0.0);
        s.seeds.clear();
        self.pass_lb0(&p, &mut s.lb0, &mut s.seeds, exclude);

        // Seeds first: a k-th-best distance from the most promising grasps.
        s.survivors.clear();
        s.survivors.extend(s.seeds.iter().map(|&(_, i)| i));
        s.survivors.sort_unstable();
        s.candidates.clear();
        self.lb1_batch(
            &p,
            &s.survivors,
            &s.lb0,
            f32::INFINITY,
            &mut s.candidates,
            &mut s.lower_a,
        );
        for &i in &s.survivors {
            s.lb0[i as usize] = f32::NAN; // NaN fails every `<=`: never collected again below.
        }
        self.resolve(s, &p, q, k);

        // Pass 2: the survivors of LB0, tightened by LB1, resolved in bound order.
        if let Some(e) = exclude {
            s.lb0[e] = f32::NAN;
        }
        let tau = kth(&s.top, k);
        s.survivors.clear();
        survivors(&s.lb0, tau, n, &mut s.survivors);
        s.candidates.clear();
        self.lb1_batch(&p, &s.survivors, &s.lb0, tau, &mut s.candidates, &mut s.lower_a);
        self.resolve(s, &p, q, k);
        s.prepared = Some(p);
        s.top.clone()
    }

    /// Exact distances for `s.candidates` in increasing bound order, until a bound exceeds the
    /// current k-th best (every later one is at least as large, so none of them can enter).
    fn resolve(&self, s: &mut Scratch, p: &Prepared, q: &ContactSet, k: usize) {
        s.candidates.sort_unstable();
        for (c, &key) in s.candidates.iter().enumerate() {
            let (lb, i) = unkey(key);
            let cutoff = kth(&s.top, k);
            if lb > cutoff {
                break;
            }
            if let Some(&ahead) = s.candidates.get(c + PREFETCH / 2) {
                let points = self.points_of(unkey(ahead).1);
                prefetch(points.as_ptr().cast(), size_of_val(points));
            }
            if let Some(&ahead) = s.candidates.get(c + PREFETCH) {
                prefetch((&raw const self.starts[unkey(ahead).1]).cast(), 2 * size_of::<usize>());
            }
            // Exact when it can enter the top k; infinite (and rejected) when it cannot.
            let d = distance_soa_below(
                &p.soa,
                &q.dofs,
                self.points_of(i),
                self.dofs_of(i),
                self.alpha,
                &mut s.rowmin,
                s.lower_a[i],
                cutoff,
            );
            push_top(&mut s.top, k, Neighbour { index: i, distance: d });
        }
    }

    fn prepare(&self, q: &ContactSet, p: &mut Prepared) {
        let g = &self.grid;
        p.soa.fill(&q.points);
        p.rel.clear();
        p.rel
            .extend(q.points.iter().map(|a| [0, 1, 2].map(|k| a[k] - g.origin[k])));
        let mut centres = [[0.0f32; 3]; QUERY_CLUSTERS];
        let mut assign = std::mem::take(&mut p.assign);
        let nc = kmeans(&q.points, &mut centres, &mut assign);
        let mut radius = [0.0f64; QUERY_CLUSTERS];
        let mut sum = [0.0f64; QUERY_CLUSTERS];
        let mut count = [0usize; QUERY_CLUSTERS];
        for (a, &j) in q.points.iter().zip(&assign) {
            let d = dist64(a, &centres[j as usize]);
            let j = j as usize;
            radius[j] = radius[j].max(d);
            sum[j] += d;
            count[j] += 1;
        }
        p.assign = assign;
        for j in 0..QUERY_CLUSTERS {
            // Unused slots copy cluster 0 with count 0: no change to any minimum, nothing summed.
            let src = if j < nc { j } else { 0 };
            let c = centres[src];
            p.centres[j] = [c[0] - g.origin[0], c[1] - g.origin[1], c[2] - g.origin[2]];
            p.radius[j] = round_up(radius[src] + g.margin);
            p.count[j] = if j < nc { count[j] as f32 } else { 0.0 };
            p.mean_radius[j] = if j < nc {
                round_up(sum[j] / count[j].max(1) as f64 + g.margin)
            } else {
                0.0
            };
        }
        p.dofs.clear();
        p.dofs
            .extend((0..self.dof_dim).map(|d| q.dofs.get(d).copied().unwrap_or(0.0)));
        p.dof_extra = q.dofs.iter().skip(self.dof_dim).map(|&v| v * v).sum();
    }

    /// Pass 1 over every block into `out`, tracking the [`seed_count`] smallest bounds in `seeds`;
    /// AVX-512 or AVX2 where the CPU has it, else the portable code (the same bound, slightly
    /// differently rounded).
    fn pass_lb0(&self, p: &Prepared, out: &mut [f32], seeds: &mut BinaryHeap<(u32, u32)>, exclude: Option<usize>) {
        #[cfg(target_arch = "x86_64")]
        match simd() {
            // SAFETY: `simd()` found the CPU features each version is compiled for.
            Simd::Avx512 => return unsafe { avx512::pass_lb0(self, p, out, seeds, exclude) },
            Simd::Avx2 => return unsafe { avx2::pass_lb0(self, p, out, seeds, exclude) },
            Simd::Portable => {}
        }
        self.pass_lb0_generic(p, out, seeds, exclude)
    }

    /// Portable pass 1, written so that it vectorises over the 16 lanes of a block.
    #[inline(always)]
    fn pass_lb0_generic(
        &self,
        p: &Prepared,
        out: &mut [f32],
        seeds: &mut BinaryHeap<(u32, u32)>,
        exclude: Option<usize>,
    ) {
        let g = &self.grid;
        let dd = self.dof_dim;
        let mut seed_max = f32::INFINITY;
        for (b, (blk, out)) in self.blocks.iter().zip(out.chunks_exact_mut(BLOCK)).enumerate() {
            let mut t1min = [[f32::INFINITY; BLOCK]; QUERY_CLUSTERS];
            let mut t2 = [0.0f32; BLOCK];
            for j in 0..CLUSTERS {
                let f = &blk.f[j];
                let mut cmin = [f32::INFINITY; BLOCK];
                let mut cx = [0.0f32; BLOCK];
                let mut cy = [0.0f32; BLOCK];
                let mut cz = [0.0f32; BLOCK];
                let mut r = [0.0f32; BLOCK];
                for l in 0..BLOCK {
                    cx[l] = f[0][l] as f32 * g.step[0];
                    cy[l] = f[1][l] as f32 * g.step[1];
                    cz[l] = f[2][l] as f32 * g.step[2];
                    r[l] = f[3][l] as f32 * g.r_unit;
                }
                for ((t1, qc), &rq) in t1min.iter_mut().zip(&p.centres).zip(&p.radius) {
                    for l in 0..BLOCK {
                        let dx = qc[0] - cx[l];
                        let dy = qc[1] - cy[l];
                        let dz = qc[2] - cz[l];
                        let d = (dx * dx + dy * dy + dz * dz).sqrt();
                        let a = d - r[l];
                        t1[l] = if a < t1[l] { a } else { t1[l] };
                        let c = d - rq;
                        cmin[l] = if c < cmin[l] { c } else { cmin[l] };
                    }
                }
                for l in 0..BLOCK {
                    let rho = f[4][l] as f32 * g.r_unit;
                    let cnt = f[5][l] as f32;
                    t2[l] += cnt * (cmin[l] - rho).max(0.0);
                }
            }
            let mut lb = [0.0f32; BLOCK];
            for (i, t1) in t1min.iter().enumerate() {
                for l in 0..BLOCK {
                    lb[l] += p.count[i] * (t1[l] - p.mean_radius[i]).max(0.0);
                }
            }
            let mut ds = [p.dof_extra; BLOCK];
            for d in 0..dd {
                let s = &self.dofs[(b * dd + d) * BLOCK..(b * dd + d + 1) * BLOCK];
                for l in 0..BLOCK {
                    let x = p.dofs[d] - s[l];
                    ds[l] += x * x;
                }
            }
            let mut bmin = f32::INFINITY;
            for l in 0..BLOCK {
                let v = (0.5 * (lb[l] + t2[l]) + self.alpha * ds[l].sqrt()) * SAFE;
                out[l] = v;
                bmin = if v < bmin { v } else { bmin };
            }
            if bmin < seed_max {
                track_seeds(out, b * BLOCK, self.len(), exclude, seeds, &mut seed_max);
            }
        }
    }

    /// `max(LB0, LB1)` of every grasp in `survivors`, pushed as a sort key onto `out` when it is
    /// at most `tau`; and into `lower_a[i]` of each, a lower bound of the first sum of Eq. 1.
    fn lb1_batch(
        &self,
        p: &Prepared,
        survivors: &[u32],
        lb0: &[f32],
        tau: f32,
        out: &mut Vec<u64>,
        lower_a: &mut [f32],
    ) {
        #[cfg(target_arch = "x86_64")]
        match simd() {
            // The AVX-512 gather addresses records by i32 dword offsets: 8 per grasp.
            // SAFETY: `simd()` found the CPU features each version is compiled for.
            Simd::Avx512 if self.records.len() < 1 << 28 => {
                unsafe { avx512::lb1_batch(self, p, survivors, lb0, tau, out) };
                // This version keeps no part of its bound; 0 is always a lower bound.
                for &i in survivors {
                    lower_a[i as usize] = 0.0;
                }
                return;
            }
            Simd::Avx512 | Simd::Avx2 => {
                return unsafe { avx2::lb1_batch(self, p, survivors, lb0, tau, out, lower_a) };
            }
            Simd::Portable => {}
        }
        self.lb1_batch_generic(p, survivors, lb0, tau, out, lower_a)
    }

    fn lb1_batch_generic(
        &self,
        p: &Prepared,
        survivors: &[u32],
        lb0: &[f32],
        tau: f32,
        out: &mut Vec<u64>,
        lower_a: &mut [f32],
    ) {
        for (k, &i) in survivors.iter().enumerate() {
            if let Some(&ahead) = survivors.get(k + PREFETCH) {
                prefetch((&raw const self.records[ahead as usize]).cast(), size_of::<Record>());
            }
            let i = i as usize;
            let (lb1, first_sum) = self.lb1_generic(i, p);
            lower_a[i] = first_sum;
            let lb = lb0[i].max(lb1);
            if lb <= tau {
                out.push(key(lb, i));
            }
        }
    }

    /// Portable `LB1` of grasp `i`: the query's real points against the grasp's clusters (module
    /// docs); and its lower bound of the first sum of Eq. 1 alone (`t1`, with the same safety factor).
    fn lb1_generic(&self, i: usize, p: &Prepared) -> (f32, f32) {
        let g = &self.grid;
        let s = &self.records[i].s;
        let mut c = [[0.0f32; CLUSTERS]; 3];
        let mut r = [0.0f32; CLUSTERS];
        for j in 0..CLUSTERS {
            for (k, axis) in c.iter_mut().enumerate() {
                axis[j] = s[j * FIELDS + k] as f32 * g.step[k];
            }
            r[j] = s[j * FIELDS + 3] as f32 * g.r_unit;
        }
        let mut near = [f32::INFINITY; CLUSTERS];
        let mut t1 = 0.0f32;
        for a in &p.rel {
            let mut m = f32::INFINITY;
            for j in 0..CLUSTERS {
                let dx = a[0] - c[0][j];
                let dy = a[1] - c[1][j];
                let dz = a[2] - c[2][j];
                let d = (dx * dx + dy * dy + dz * dz).sqrt();
                near[j] = if d < near[j] { d } else { near[j] };
                let v = d - r[j];
                m = if v < m { v } else { m };
            }
            t1 += m.max(0.0);
        }
        let mut t2 = 0.0f32;
        for j in 0..CLUSTERS {
            let rho = s[j * FIELDS + 4] as f32 * g.r_unit;
            t2 += s[j * FIELDS + 5] as f32 * (near[j] - rho).max(0.0);
        }
        ((0.5 * (t1 + t2) + self.alpha * self.lb1_dof(i, p)) * SAFE, t1 * SAFE)
    }

    /// The DOF distance over the first two DOFs (those in the [`Record`]) and the query's DOFs past
    /// the index's: a lower bound of the full one, exact for up to two DOFs.
    #[inline(always)]
    fn lb1_dof(&self, i: usize, p: &Prepared) -> f32 {
        let rec = &self.records[i];
        let mut ds = p.dof_extra;
        for (d, &v) in p.dofs.iter().take(2).enumerate() {
            let x = v - rec.dofs[d];
            ds += x * x;
        }
        ds.sqrt()
    }
}

/// Appends to `out` the grasps below `n` whose bound in `lb0` is at most `tau`, in index order.
fn survivors(lb0: &[f32], tau: f32, n: usize, out: &mut Vec<u32>) {
    #[cfg(target_arch = "x86_64")]
    match simd() {
        // SAFETY: `simd()` found the CPU features each version is compiled for.
        Simd::Avx512 => return unsafe { avx512::survivors(lb0, tau, n, out) },
        Simd::Avx2 => return unsafe { avx2::survivors(lb0, tau, n, out) },
        Simd::Portable => {}
    }
    for (c, chunk) in lb0.chunks_exact(BLOCK).enumerate() {
        let mut mask = 0u32;
        for (l, &v) in chunk.iter().enumerate() {
            // NaN (seeds, the excluded grasp) never passes.
            mask |= ((v <= tau) as u32) << l;
        }
        while mask != 0 {
            let i = c * BLOCK + mask.trailing_zeros() as usize;
            mask &= mask - 1;
            if i < n {
                out.push(i as u32);
            }
        }
    }
}

/// Folds a block's bounds `lb` (grasps `base..base + 16`) into the heap of the [`seed_count`] smallest,
/// skipping padding lanes and the excluded grasp; `seed_max` is the heap's largest once full.
#[inline(always)]
fn track_seeds(
    lb: &[f32],
    base: usize,
    n: usize,
    exclude: Option<usize>,
    seeds: &mut BinaryHeap<(u32, u32)>,
    seed_max: &mut f32,
) {
    let cap = seed_count(n);
    for (l, &v) in lb.iter().enumerate() {
        let i = base + l;
        if v < *seed_max && i < n && Some(i) != exclude {
            // Non-negative f32 bits order like the values.
            seeds.push((v.to_bits(), i as u32));
            if seeds.len() > cap {
                seeds.pop();
            }
            if seeds.len() == cap {
                *seed_max = f32::from_bits(seeds.peek().map_or(u32::MAX, |s| s.0));
            }
        }
    }
}

/// The instruction sets the search has code for, in increasing order of preference.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
enum Simd {
    Portable,
    Avx2,
    Avx512,
}

#[cfg(test)]
thread_local! {
    /// Tests lower this to run the AVX2 or the portable code on a CPU that has more.
    static SIMD_CAP: std::cell::Cell<Simd> = const { std::cell::Cell::new(Simd::Avx512) };
}

/// The best code path this CPU runs (detection is cached by the standard library).
#[inline(always)]
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
fn simd() -> Simd {
    #[cfg(target_arch = "x86_64")]
    let best = {
        // Every AVX-512 CPU has AVX2 and FMA too; the AVX-512 level relies on them where its gather
        // cannot address the records.
        let avx2 = std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma");
        if avx2 && std::arch::is_x86_feature_detected!("avx512f") {
            Simd::Avx512
        } else if avx2 {
            Simd::Avx2
        } else {
            Simd::Portable
        }
    };
    #[cfg(not(target_arch = "x86_64"))]
    let best = Simd::Portable;
    #[cfg(test)]
    let best = best.min(SIMD_CAP.with(|c| c.get()));
    best
}

/// Hints the CPU to fetch `len` bytes at `ptr` into cache (at most eight lines); no effect on results.
#[inline(always)]
fn prefetch(ptr: *const u8, len: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        for off in (0..len.min(512)).step_by(64) {
            // SAFETY: a prefetch never faults and reads nothing the program can observe; the
            // address stays inside the allocation `ptr` points into.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(ptr.wrapping_add(off).cast()) };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (ptr, len);
}

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;
pub mod synthetic;

impl Prepared {
    fn empty() -> Prepared {
        Prepared {
            soa: SoaPoints::default(),
            rel: Vec::new(),
            centres: [[0.0; 3]; QUERY_CLUSTERS],
            radius: [0.0; QUERY_CLUSTERS],
            mean_radius: [0.0; QUERY_CLUSTERS],
            count: [0.0; QUERY_CLUSTERS],
            dofs: Vec::new(),
            dof_extra: 0.0,
            assign: Vec::new(),
        }
    }
}

/// Sort key: a non-negative f32's bits order like the value, so (bound, index) sorts as one u64.
fn key(lb: f32, i: usize) -> u64 {
    ((lb.to_bits() as u64) << 32) | i as u64
}

fn unkey(k: u64) -> (f32, usize) {
    (f32::from_bits((k >> 32) as u32), (k & 0xffff_ffff) as usize)
}

/// The k-th best distance so far, or infinity while fewer than k are known (nothing can be pruned).
fn kth(top: &[Neighbour], k: usize) -> f32 {
    if top.len() < k {
        f32::INFINITY
    } else {
        top[k - 1].distance
    }
}

/// Inserts `n` into the ascending (distance, index) list `top`, keeping at most `k`.
fn push_top(top: &mut Vec<Neighbour>, k: usize, n: Neighbour) {
    let before = |a: &Neighbour, b: &Neighbour| a.distance.total_cmp(&b.distance).then(a.index.cmp(&b.index)).is_lt();
    if top.len() == k && !before(&n, &top[k - 1]) {
        return;
    }
    let at = top.partition_point(|t| before(t, &n));
    top.insert(at, n);
    top.truncate(k);
}

fn dist64(a: &[f32; 3], c: &[f32; 3]) -> f64 {
    let d = |k: usize| a[k] as f64 - c[k] as f64;
    (d(0) * d(0) + d(1) * d(1) + d(2) * d(2)).sqrt()
}

/// The smallest f32 not below `x`.
fn round_up(x: f64) -> f32 {
    let f = x as f32;
    if (f as f64) < x { f.next_up() } else { f }
}

/// The byte grid over the database's bounding box; the radius unit is filled in later.
fn grid_of(sets: &[ContactSet]) -> Grid {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in sets.iter().flat_map(|s| s.points.iter()) {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    if lo[0] > hi[0] {
        lo = [0.0; 3];
        hi = [0.0; 3];
    }
    let step = [0, 1, 2].map(|k| if hi[k] > lo[k] { (hi[k] - lo[k]) / 255.0 } else { 1.0 });
    // f32 distances between points of this magnitude are off by a few ulps of the coordinates;
    // a margin far above that keeps every padded radius an upper bound.
    let scale = (0..3).map(|k| lo[k].abs().max(hi[k].abs())).fold(1.0f32, f32::max) as f64;
    Grid {
        origin: lo,
        step,
        r_unit: 1.0,
        margin: 1e-3 + 1e-5 * scale,
    }
}

/// A grasp's clusters before radius quantisation: byte centres, exact radii rounded up.
struct RawSummary {
    centre: [[u8; 3]; CLUSTERS],
    radius: [f32; CLUSTERS],
    mean_radius: [f32; CLUSTERS],
    count: [u8; CLUSTERS],
}

fn raw_summary(points: &[[f32; 3]], g: &Grid) -> RawSummary {
    let mut out = RawSummary {
        centre: [[0; 3]; CLUSTERS],
        radius: [0.0; CLUSTERS],
        mean_radius: [0.0; CLUSTERS],
        count: [0; CLUSTERS],
    };
    if points.is_empty() {
        // Any finite bound is a lower bound of an infinite distance.
        return out;
    }
    let mut centres = [[0.0f32; 3]; CLUSTERS];
    let mut assign = Vec::new();
    let nc = kmeans(points, &mut centres, &mut assign);
    // Snap the centres to the grid, then measure everything from the snapped centres (f64), so the
    // stored summary is exact about the centre it stores.
    let mut q = [[0u8; 3]; CLUSTERS];
    let mut qf = [[0.0f64; 3]; CLUSTERS];
    for j in 0..nc {
        for k in 0..3 {
            let u = ((centres[j][k] - g.origin[k]) / g.step[k]).round().clamp(0.0, 255.0) as u8;
            q[j][k] = u;
            qf[j][k] = g.origin[k] as f64 + u as f64 * g.step[k] as f64;
        }
    }
    let mut radius = [0.0f64; CLUSTERS];
    let mut sum = [0.0f64; CLUSTERS];
    let mut count = [0usize; CLUSTERS];
    for p in points {
        // Nearest snapped centre: any assignment is valid, the nearest gives the tightest radii.
        let mut best = (f64::INFINITY, 0);
        for (j, c) in qf.iter().enumerate().take(nc) {
            let d = ((p[0] as f64 - c[0]).powi(2) + (p[1] as f64 - c[1]).powi(2) + (p[2] as f64 - c[2]).powi(2)).sqrt();
            if d < best.0 {
                best = (d, j);
            }
        }
        let (d, j) = best;
        radius[j] = radius[j].max(d);
        sum[j] += d;
        count[j] += 1;
    }
    let used: Vec<usize> = (0..nc).filter(|&j| count[j] > 0).collect();
    for j in 0..CLUSTERS {
        // Slots past the used clusters copy the first with count 0 and mean radius 0: the copy
        // changes no minimum in the bounds and adds nothing to a sum.
        let (src, real) = if j < used.len() {
            (used[j], true)
        } else {
            (used[0], false)
        };
        out.centre[j] = q[src];
        out.radius[j] = round_up(radius[src]);
        if real {
            out.mean_radius[j] = round_up(sum[src] / count[src] as f64);
            // Saturating is valid: the count only multiplies a non-negative term.
            out.count[j] = count[src].min(255) as u8;
        }
    }
    out
}

/// Radii to bytes, rounded up with the margin, so `byte * r_unit >= radius + margin`.
fn quantise(r: &RawSummary, g: &Grid) -> [u8; CLUSTERS * FIELDS] {
    let up = |x: f32| -> u8 {
        let want = x as f64 + g.margin;
        let mut u = (want / g.r_unit as f64).ceil().max(0.0) as u32;
        while ((u as f32 * g.r_unit) as f64) < want {
            u += 1;
        }
        u.min(255) as u8
    };
    let mut s = [0u8; CLUSTERS * FIELDS];
    for j in 0..CLUSTERS {
        s[j * FIELDS..j * FIELDS + 3].copy_from_slice(&r.centre[j]);
        s[j * FIELDS + 3] = up(r.radius[j]);
        s[j * FIELDS + 4] = if r.count[j] > 0 { up(r.mean_radius[j]) } else { 0 };
        s[j * FIELDS + 5] = r.count[j];
    }
    s
}

/// k-means into at most [`CLUSTERS`] clusters: farthest-point start (from the point farthest from
/// the mean), then a few Lloyd steps. Deterministic. Returns the number of clusters; `assign` gets
/// each point's cluster.
fn kmeans<const C: usize>(points: &[[f32; 3]], centres: &mut [[f32; 3]; C], assign: &mut Vec<u8>) -> usize {
    assign.clear();
    assign.resize(points.len(), 0);
    if points.is_empty() {
        return 0;
    }
    let d2 = |a: &[f32; 3], b: &[f32; 3]| {
        let (x, y, z) = (a[0] - b[0], a[1] - b[1], a[2] - b[2]);
        x * x + y * y + z * z
    };
    let inv = 1.0 / points.len() as f32;
    let mean = points.iter().fold([0.0f32; 3], |m, p| {
        [m[0] + p[0] * inv, m[1] + p[1] * inv, m[2] + p[2] * inv]
    });
    let mut nearest: Vec<f32> = points.iter().map(|p| d2(p, &mean)).collect();
    let mut nc = 0;
    while nc < C {
        let (far, &fd) = nearest
            .iter()
            .enumerate()
            .fold((0, &-1.0f32), |b, (i, d)| if *d > *b.1 { (i, d) } else { b });
        if nc > 0 && fd <= 0.0 {
            break;
        }
        centres[nc] = points[far];
        for (n, p) in nearest.iter_mut().zip(points) {
            *n = if nc == 0 {
                d2(p, &centres[0])
            } else {
                n.min(d2(p, &centres[nc]))
            };
        }
        nc += 1;
    }
    for _ in 0..4 {
        for (a, p) in assign.iter_mut().zip(points) {
            let mut best = (f32::INFINITY, 0u8);
            for (j, c) in centres.iter().enumerate().take(nc) {
                let d = d2(p, c);
                if d < best.0 {
                    best = (d, j as u8);
                }
            }
            *a = best.1;
        }
        let mut sum = [[0.0f64; 3]; C];
        let mut cnt = [0usize; C];
        for (&a, p) in assign.iter().zip(points) {
            for k in 0..3 {
                sum[a as usize][k] += p[k] as f64;
            }
            cnt[a as usize] += 1;
        }
        for j in 0..nc {
            if cnt[j] > 0 {
                centres[j] = [0, 1, 2].map(|k| (sum[j][k] / cnt[j] as f64) as f32);
            }
        }
    }
    nc
}

#[cfg(test)]
mod tests;
