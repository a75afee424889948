//! The contact distance between two grasps (Dang & Allen, Eq. 1):
//!
//! `dist(A, B) = 0.5 * sum_{a in A} d(a, B) + 0.5 * sum_{b in B} d(b, A) + alpha * |s_A - s_B|`,
//!
//! with `d(x, S)` the Euclidean distance from `x` to the nearest point of `S`, contact positions in
//! millimetres and `s` the selected DOF values in radians.
//!
//! Every caller (the public [`distance`], the kNN search and its brute-force reference) goes through
//! one kernel (`distance_soa`), whose result does not depend on the loop order or on the SIMD width
//! it was compiled for: squared distances are formed with the same operations for every pair, minima
//! are exact, and the two sums are accumulated in f64 in the sets' own point order. That is what lets
//! the pruned search return distances bit-identical to brute force.

use super::record::GraspRecord;

/// Weight of the DOF term, mm per rad: 0.01 rad of selected-DOF difference counts as 1 mm (paper, 4.1).
pub const ALPHA: f32 = 100.0;

/// The part of a grasp that the contact distance looks at.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ContactSet {
    /// Contact positions in the palm frame, **mm** (the record stores metres; mm keep the DOF weight
    /// [`ALPHA`] meaningful and the numbers well scaled in f32).
    pub points: Vec<[f32; 3]>,
    /// Selected DOF values, rad.
    pub dofs: Vec<f32>,
}

impl ContactSet {
    /// The contact set of a database grasp: its contact positions (m) converted to mm, and its
    /// selected DOFs.
    pub fn from_record(record: &GraspRecord) -> ContactSet {
        ContactSet {
            points: record.contacts.iter().map(|c| metres_to_mm(c.position)).collect(),
            dofs: record.dofs.clone(),
        }
    }

    /// A contact set from contact positions in metres (palm frame) and selected DOFs in rad, e.g. the
    /// contacts of a live grasp before it is stored.
    pub fn from_positions(positions_m: &[[f32; 3]], dofs: &[f32]) -> ContactSet {
        ContactSet {
            points: positions_m.iter().map(|&p| metres_to_mm(p)).collect(),
            dofs: dofs.to_vec(),
        }
    }

    /// Number of contacts.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether the set has no contacts (its distance to anything is infinite).
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}

fn metres_to_mm(p: [f32; 3]) -> [f32; 3] {
    [p[0] * 1000.0, p[1] * 1000.0, p[2] * 1000.0]
}

/// The contact distance of Eq. 1 between `a` and `b`, in mm, with DOF weight `alpha` (mm per rad;
/// normally [`ALPHA`]).
///
/// The DOF term is `alpha` times the Euclidean distance between the DOF vectors; if their lengths
/// differ the missing entries count as 0. If either set has no contacts the distance is
/// `f32::INFINITY`: the sums of Eq. 1 have no nearest point to measure to, and an infinite distance
/// keeps such a grasp last in any neighbour list instead of making it look like a perfect match.
///
/// Symmetric bit for bit (`distance(a, b, x) == distance(b, a, x)`), and deterministic: the sums
/// are accumulated in f64 in point order, so the result never depends on SIMD width or threads.
pub fn distance(a: &ContactSet, b: &ContactSet, alpha: f32) -> f32 {
    let mut soa = SoaPoints::default();
    soa.fill(&a.points);
    let mut rowmin = Vec::new();
    distance_soa(&soa, &a.dofs, &b.points, &b.dofs, alpha, &mut rowmin)
}

/// Lanes of the distance kernel: one AVX2 register of f32 (measured faster here than AVX-512's 16,
/// which waste more padding on sets of 5-40 points).
pub(crate) const LANES: usize = 8;

/// A point set transposed to structure-of-arrays, padded to a multiple of [`LANES`] with `+inf`
/// coordinates (a padded lane is infinitely far from every finite point, so it never wins a minimum).
#[derive(Clone, Debug, Default)]
pub(crate) struct SoaPoints {
    pub(crate) x: Vec<f32>,
    pub(crate) y: Vec<f32>,
    pub(crate) z: Vec<f32>,
    /// Number of real points (the rest is padding).
    pub(crate) n: usize,
}

impl SoaPoints {
    /// Refills from `points`, reusing the allocations.
    pub(crate) fn fill(&mut self, points: &[[f32; 3]]) {
        let padded = points.len().div_ceil(LANES) * LANES;
        self.n = points.len();
        for (v, axis) in [(&mut self.x, 0), (&mut self.y, 1), (&mut self.z, 2)] {
            v.clear();
            v.extend(points.iter().map(|p| p[axis]));
            v.resize(padded, f32::INFINITY);
        }
    }
}

/// Eq. 1 between the transposed set `a` (with DOFs `a_dofs`) and the set `b_points`, `b_dofs`.
/// `rowmin` is scratch (reused between calls to avoid allocation). Same contract as [`distance`].
pub(crate) fn distance_soa(
    a: &SoaPoints,
    a_dofs: &[f32],
    b_points: &[[f32; 3]],
    b_dofs: &[f32],
    alpha: f32,
    rowmin: &mut Vec<f32>,
) -> f32 {
    distance_soa_below(a, a_dofs, b_points, b_dofs, alpha, rowmin, 0.0, f32::INFINITY)
}

/// [`distance_soa`], or `f32::INFINITY` once it is sure that the distance is greater than
/// `cutoff`: the kNN search's exact stage, which only needs distances that can enter its top k.
/// `lower_a` must be a lower bound of the first sum of Eq. 1, `sum_{a in A} d(a, B)` (0 always
/// is). Every distance at most `cutoff` comes back exactly, bit for bit; so does any distance
/// when the kernel has no early exit (CPUs without AVX2, sets `a` of over 48 points).
#[allow(clippy::too_many_arguments)]
pub(crate) fn distance_soa_below(
    a: &SoaPoints,
    a_dofs: &[f32],
    b_points: &[[f32; 3]],
    b_dofs: &[f32],
    alpha: f32,
    rowmin: &mut Vec<f32>,
    lower_a: f32,
    cutoff: f32,
) -> f32 {
    if a.n == 0 || b_points.is_empty() {
        return f32::INFINITY;
    }
    let dof = alpha as f64 * dof_distance(a_dofs, b_dofs);
    // The kernel stops once the second sum alone passes `stop`: then
    // `0.5 * (lower_a + sum_b) + dof > cutoff * (1 + 1e-6) + 1e-6`, which rounds to an f32 above
    // `cutoff` (the margin is many f32 ulps and dwarfs the f64 rounding of this expression).
    let stop = 2.0 * (cutoff as f64 * (1.0 + 1e-6) + 1e-6 - dof) - lower_a as f64;
    rowmin.clear();
    rowmin.resize(a.x.len(), f32::INFINITY);
    let sum_b = pair_minima(a, b_points, rowmin, stop);
    if sum_b == f64::INFINITY {
        return f32::INFINITY;
    }
    // sqrt is monotone, so the minimum of squared distances gives the nearest distance exactly.
    let sum_a = sum_of_roots(&rowmin[..a.n]);
    let contact = 0.5 * (sum_a + sum_b);
    (contact + dof) as f32
}

/// `sum_{a in from} d(a, to)` in f64, written out plainly: a reference for tests.
#[cfg(test)]
pub(crate) fn nearest_sum(from: &[[f32; 3]], to: &[[f32; 3]]) -> f64 {
    let d = |a: &[f32; 3], b: &[f32; 3]| (0..3).map(|k| (a[k] as f64 - b[k] as f64).powi(2)).sum::<f64>().sqrt();
    from.iter()
        .map(|a| to.iter().map(|b| d(a, b)).fold(f64::INFINITY, f64::min))
        .sum()
}

/// `sum of sqrt(v[i]) as f64` in index order (the row minima are squared distances); the AVX2
/// build takes eight roots per instruction, with the same bits (`sqrtps` rounds like `sqrtss`).
fn sum_of_roots(v: &[f32]) -> f64 {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { registers::sum_of_roots(v) };
        }
    }
    sum_of_roots_generic(v)
}

fn sum_of_roots_generic(v: &[f32]) -> f64 {
    v.iter().map(|&m| m.sqrt() as f64).sum()
}

/// Euclidean distance between two DOF vectors in f64, missing entries counting as 0.
pub(crate) fn dof_distance(a: &[f32], b: &[f32]) -> f64 {
    let n = a.len().max(b.len());
    let mut s = 0.0f64;
    for i in 0..n {
        let d = *a.get(i).unwrap_or(&0.0) as f64 - *b.get(i).unwrap_or(&0.0) as f64;
        s += d * d;
    }
    s.sqrt()
}

/// For every point of `b`: the distance to its nearest point of `a` (summed in f64 in `b`'s order,
/// returned); and for every point of `a`, its nearest squared distance to `b`, folded into `rowmin`.
/// The AVX2 register kernel returns `f64::INFINITY` instead (with `rowmin` half done) as soon as
/// the sum passes `stop` after a group of eight points; the other kernels never stop early.
/// Dispatches to an AVX2 build of the same code when the CPU has it; the results are identical bit
/// for bit (each squared distance is the same IEEE sub/mul/add sequence in every width, nothing is
/// fused, and minima are exact whatever the order).
fn pair_minima(a: &SoaPoints, b_points: &[[f32; 3]], rowmin: &mut [f32], stop: f64) -> f64 {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { pair_minima_avx2(a, b_points, rowmin, stop) };
        }
    }
    pair_minima_generic::<LANES>(a, b_points, rowmin)
}

/// The AVX2 kernel: for an `a` of up to [`REGISTER_CHUNKS`] chunks its row minima stay in locals
/// (the general loop's conditional store to `rowmin` compiles to a masked store, which is slow on
/// AMD CPUs and stalls the next point's load of the same minima).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn pair_minima_avx2(a: &SoaPoints, b_points: &[[f32; 3]], rowmin: &mut [f32], stop: f64) -> f64 {
    match a.x.len() / LANES {
        n if n > REGISTER_CHUNKS => pair_minima_generic::<LANES>(a, b_points, rowmin),
        1 => registers::pair_minima::<1>(a, b_points, rowmin, stop),
        2 => registers::pair_minima::<2>(a, b_points, rowmin, stop),
        3 => registers::pair_minima::<3>(a, b_points, rowmin, stop),
        4 => registers::pair_minima::<4>(a, b_points, rowmin, stop),
        5 => registers::pair_minima::<5>(a, b_points, rowmin, stop),
        6 => registers::pair_minima::<6>(a, b_points, rowmin, stop),
        _ => pair_minima_generic::<LANES>(a, b_points, rowmin),
    }
}

/// Chunks of `a` (48 points, more than most grasps have) up to which the AVX2 kernel keeps its row
/// minima in locals: in registers for small sets, and past a few chunks (with `a`'s coordinates, 4
/// registers a chunk) partly on the stack, as plain loads and stores instead of masked ones.
#[cfg(target_arch = "x86_64")]
const REGISTER_CHUNKS: usize = 6;

#[cfg(target_arch = "x86_64")]
mod registers {
    use super::{LANES, SoaPoints};
    use std::arch::x86_64::*;

    /// [`super::pair_minima_generic`] for an `a` of exactly `C` chunks, with the same IEEE
    /// operations in the same order (no fused multiply-add; `minps(d2, m)` is `if d2 < m { d2 }
    /// else { m }`), so the results are the same bit for bit.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(super) fn pair_minima<const C: usize>(
        a: &SoaPoints,
        b_points: &[[f32; 3]],
        rowmin: &mut [f32],
        stop: f64,
    ) -> f64 {
        let n = C * LANES;
        assert!(a.x.len() >= n && a.y.len() >= n && a.z.len() >= n && rowmin.len() >= n);
        // SAFETY (every load and store below): offsets `c * LANES + 0..LANES` with `c < C` stay
        // below `n`, checked above.
        let load = |v: &[f32], c: usize| unsafe { _mm256_loadu_ps(v.as_ptr().add(c * LANES)) };
        let ax: [__m256; C] = std::array::from_fn(|c| load(&a.x, c));
        let ay: [__m256; C] = std::array::from_fn(|c| load(&a.y, c));
        let az: [__m256; C] = std::array::from_fn(|c| load(&a.z, c));
        let mut rm: [__m256; C] = std::array::from_fn(|c| load(rowmin, c));
        // The squared distances from point `p` of `b` to every point of `a`, folded into the
        // row minima; returns them for `p`'s own (column) minimum.
        let mut column = |p: &[f32; 3]| {
            let (px, py, pz) = (_mm256_set1_ps(p[0]), _mm256_set1_ps(p[1]), _mm256_set1_ps(p[2]));
            let mut colmin = _mm256_set1_ps(f32::INFINITY);
            for c in 0..C {
                let dx = _mm256_sub_ps(ax[c], px);
                let dy = _mm256_sub_ps(ay[c], py);
                let dz = _mm256_sub_ps(az[c], pz);
                let d2 = _mm256_add_ps(
                    _mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)),
                    _mm256_mul_ps(dz, dz),
                );
                colmin = _mm256_min_ps(d2, colmin);
                rm[c] = _mm256_min_ps(d2, rm[c]);
            }
            colmin
        };
        let mut sum_b = 0.0f64;
        // Eight points of `b` at a time: their eight column minima reduced together in registers
        // and square-rooted in one instruction (`sqrtps` rounds like `sqrtss`), then added in
        // point order, as the loop below does one by one.
        let mut groups = b_points.chunks_exact(LANES);
        for group in &mut groups {
            let cols: [__m256; LANES] = std::array::from_fn(|k| column(&group[k]));
            add_in_order(&mut sum_b, _mm256_sqrt_ps(min_of_each(cols)));
            if sum_b > stop {
                return f64::INFINITY;
            }
        }
        for p in groups.remainder() {
            let colmin = column(p);
            let mut lanes = [0.0f32; LANES];
            // SAFETY: `lanes` is 8 floats.
            unsafe { _mm256_storeu_ps(lanes.as_mut_ptr(), colmin) };
            let m = lanes.iter().fold(f32::INFINITY, |m, &v| if v < m { v } else { m });
            sum_b += m.sqrt() as f64;
        }
        for (c, r) in rm.iter().enumerate() {
            // SAFETY: see above.
            unsafe { _mm256_storeu_ps(rowmin.as_mut_ptr().add(c * LANES), *r) };
        }
        sum_b
    }

    /// Adds the eight lanes of `v`, widened to f64, to `sum` in lane order (as a scalar loop would).
    #[target_feature(enable = "avx2")]
    #[inline]
    fn add_in_order(sum: &mut f64, v: __m256) {
        let mut d = [0.0f64; LANES];
        // SAFETY: `d` is 8 doubles, two stores of 4.
        unsafe {
            _mm256_storeu_pd(d.as_mut_ptr(), _mm256_cvtps_pd(_mm256_castps256_ps128(v)));
            _mm256_storeu_pd(d.as_mut_ptr().add(4), _mm256_cvtps_pd(_mm256_extractf128_ps::<1>(v)));
        }
        for x in d {
            *sum += x;
        }
    }

    /// [`super::sum_of_roots_generic`], eight roots at a time.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(super) fn sum_of_roots(v: &[f32]) -> f64 {
        // Where `Iterator::sum` starts, so even an empty slice gives the same bits.
        let mut sum = -0.0f64;
        let mut chunks = v.chunks_exact(LANES);
        for c in &mut chunks {
            // SAFETY: `c` is 8 floats.
            add_in_order(&mut sum, _mm256_sqrt_ps(unsafe { _mm256_loadu_ps(c.as_ptr()) }));
        }
        for &m in chunks.remainder() {
            sum += m.sqrt() as f64;
        }
        sum
    }

    /// Lane `k` of the result is the minimum over the lanes of `v[k]`: a transposing reduction
    /// (21 shuffles and minima for eight vectors instead of eight stores and 56 scalar minima).
    /// Exact, as every minimum of non-NaN values is.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(super) fn min_of_each(v: [__m256; LANES]) -> __m256 {
        // Per 128-bit half: [v0 over {0,2}, v1 over {0,2}, v0 over {1,3}, v1 over {1,3}].
        let pair = |a: __m256, b: __m256| _mm256_min_ps(_mm256_unpacklo_ps(a, b), _mm256_unpackhi_ps(a, b));
        // Per 128-bit half: [v0, v1, v2, v3] each over its four lanes of that half.
        let quad = |t0: __m256, t1: __m256| {
            _mm256_min_ps(
                _mm256_shuffle_ps::<0b01_00_01_00>(t0, t1),
                _mm256_shuffle_ps::<0b11_10_11_10>(t0, t1),
            )
        };
        let u = quad(pair(v[0], v[1]), pair(v[2], v[3]));
        let w = quad(pair(v[4], v[5]), pair(v[6], v[7]));
        _mm256_min_ps(
            _mm256_permute2f128_ps::<0x20>(u, w),
            _mm256_permute2f128_ps::<0x31>(u, w),
        )
    }
}

/// The kernel, `L` lanes of `a` at a time (`L` divides [`LANES`]).
#[inline(always)]
fn pair_minima_generic<const L: usize>(a: &SoaPoints, b_points: &[[f32; 3]], rowmin: &mut [f32]) -> f64 {
    let chunks = a.x.len() / L;
    let (ax, ay, az) = (&a.x[..chunks * L], &a.y[..chunks * L], &a.z[..chunks * L]);
    let rowmin = &mut rowmin[..chunks * L];
    let mut sum_b = 0.0f64;
    for p in b_points {
        let mut colmin = [f32::INFINITY; L];
        for c in 0..chunks {
            let o = c * L;
            let (cx, cy, cz) = (&ax[o..o + L], &ay[o..o + L], &az[o..o + L]);
            let rm = &mut rowmin[o..o + L];
            for l in 0..L {
                let dx = cx[l] - p[0];
                let dy = cy[l] - p[1];
                let dz = cz[l] - p[2];
                let d2 = dx * dx + dy * dy + dz * dz;
                // `if <` rather than f32::min: the same value for non-NaN input, and it compiles to a
                // plain vector min.
                colmin[l] = if d2 < colmin[l] { d2 } else { colmin[l] };
                rm[l] = if d2 < rm[l] { d2 } else { rm[l] };
            }
        }
        let m = colmin.iter().fold(f32::INFINITY, |m, &v| if v < m { v } else { m });
        sum_b += m.sqrt() as f64;
    }
    sum_b
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experience::RecordContact;

    fn set(points: &[[f32; 3]], dofs: &[f32]) -> ContactSet {
        ContactSet {
            points: points.to_vec(),
            dofs: dofs.to_vec(),
        }
    }

    /// Eq. 1 written out the obvious way, in f64, as an independent check of the kernel.
    fn naive(a: &ContactSet, b: &ContactSet, alpha: f64) -> f64 {
        0.5 * nearest_sum(&a.points, &b.points)
            + 0.5 * nearest_sum(&b.points, &a.points)
            + alpha * dof_distance(&a.dofs, &b.dofs)
    }

    #[test]
    fn two_single_points_3mm_apart() {
        let a = set(&[[0.0, 0.0, 0.0]], &[0.3]);
        let b = set(&[[0.0, 3.0, 0.0]], &[0.3]);
        // 0.5 * 3 + 0.5 * 3 + 0.
        assert_eq!(distance(&a, &b, ALPHA), 3.0);
    }

    #[test]
    fn two_points_against_one() {
        let a = set(&[[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]], &[]);
        let b = set(&[[0.0, 0.0, 0.0]], &[]);
        // 0.5 * (0 + 10) + 0.5 * 0 = 5.
        assert_eq!(distance(&a, &b, ALPHA), 5.0);
        assert_eq!(distance(&b, &a, ALPHA), 5.0);
    }

    #[test]
    fn worked_example_with_both_directions_and_dofs() {
        // a = {(0,0,0), (4,0,0)}, b = {(0,3,0)}: a->b: 3 + 5 = 8; b->a: 3. 0.5*8 + 0.5*3 = 5.5.
        // DOFs (0, 0) vs (0.03, 0.04): |ds| = 0.05 rad -> 100 * 0.05 = 5 mm. Total 10.5.
        let a = set(&[[0.0, 0.0, 0.0], [4.0, 0.0, 0.0]], &[0.0, 0.0]);
        let b = set(&[[0.0, 3.0, 0.0]], &[0.03, 0.04]);
        assert!((distance(&a, &b, ALPHA) - 10.5).abs() < 1e-5);
    }

    #[test]
    fn alpha_term_alone() {
        let pts = [[1.0, 2.0, 3.0], [-4.0, 5.0, 6.0]];
        let a = set(&pts, &[0.50]);
        let b = set(&pts, &[0.51]);
        // Same points; 0.01 rad apart -> 1 mm.
        assert!((distance(&a, &b, ALPHA) - 1.0).abs() < 1e-4);
        assert!((distance(&a, &b, 20.0) - 0.2).abs() < 1e-5);
        // Missing DOF entries count as 0.
        assert!((distance(&set(&pts, &[]), &set(&pts, &[0.02]), ALPHA) - 2.0).abs() < 1e-4);
    }

    #[test]
    fn zero_for_identical_sets() {
        let pts: Vec<[f32; 3]> = (0..19)
            .map(|i| [i as f32 * 1.7, (i * i) as f32 * 0.3, -(i as f32)])
            .collect();
        let a = set(&pts, &[0.7]);
        assert_eq!(distance(&a, &a.clone(), ALPHA), 0.0);
    }

    #[test]
    fn infinite_for_an_empty_set() {
        let a = set(&[[0.0, 0.0, 0.0]], &[0.0]);
        let e = set(&[], &[0.0]);
        assert_eq!(distance(&a, &e, ALPHA), f32::INFINITY);
        assert_eq!(distance(&e, &a, ALPHA), f32::INFINITY);
        assert_eq!(distance(&e, &e, ALPHA), f32::INFINITY);
    }

    #[test]
    fn symmetric_and_matches_the_naive_formula() {
        // A fixed pseudo-random sweep over sizes that cross the lane width.
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 40) as f32 / (1u64 << 24) as f32) * 100.0 - 50.0
        };
        for na in 1..20 {
            for nb in [1, 3, 8, 9, 17] {
                let a = ContactSet {
                    points: (0..na).map(|_| [next(), next(), next()]).collect(),
                    dofs: vec![next()],
                };
                let b = ContactSet {
                    points: (0..nb).map(|_| [next(), next(), next()]).collect(),
                    dofs: vec![next()],
                };
                let d = distance(&a, &b, ALPHA);
                assert_eq!(
                    d.to_bits(),
                    distance(&b, &a, ALPHA).to_bits(),
                    "not symmetric at {na}x{nb}"
                );
                let n = naive(&a, &b, ALPHA as f64);
                assert!((d as f64 - n).abs() <= 1e-5 * n, "{d} vs naive {n} at {na}x{nb}");
            }
        }
    }

    #[test]
    fn every_kernel_width_gives_the_same_bits() {
        // Sizes of `a` covering every register-kept chunk count and the general loop past them.
        #[cfg(target_arch = "x86_64")]
        let largest = REGISTER_CHUNKS * LANES + 9;
        #[cfg(not(target_arch = "x86_64"))]
        let largest = 57;
        // Sizes of `b` around the AVX2 kernel's groups of eight points.
        for (na, nb) in [1, 7, 8, 9, 16, 17, 23, 24, 33, 40, 41, 48, largest]
            .into_iter()
            .flat_map(|na| [1, 7, 8, 11, 16, 19].map(|nb| (na, nb)))
        {
            let a: Vec<[f32; 3]> = (0..na)
                .map(|i| [i as f32 * 1.3, (i % 5) as f32 * 7.1, -(i as f32) * 0.7])
                .collect();
            let b: Vec<[f32; 3]> = (0..nb).map(|i| [i as f32 * 2.9 - 4.0, 3.3, (i % 3) as f32]).collect();
            let mut soa = SoaPoints::default();
            soa.fill(&a);
            let run = |f: &dyn Fn(&mut Vec<f32>) -> f64| {
                // Row minima that start finite too, as a caller may fold several `b` into one.
                let mut rowmin: Vec<f32> = (0..soa.x.len()).map(|i| 1e6 + i as f32).collect();
                let s = f(&mut rowmin);
                (s.to_bits(), rowmin.iter().map(|v| v.to_bits()).collect::<Vec<_>>())
            };
            let dispatched = run(&|r| pair_minima(&soa, &b, r, f64::INFINITY));
            assert_eq!(
                dispatched,
                run(&|r| pair_minima_generic::<1>(&soa, &b, r)),
                "{na} x {nb} points"
            );
            assert_eq!(
                dispatched,
                run(&|r| pair_minima_generic::<4>(&soa, &b, r)),
                "{na} x {nb} points"
            );
            assert_eq!(
                dispatched,
                run(&|r| pair_minima_generic::<8>(&soa, &b, r)),
                "{na} x {nb} points"
            );
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn min_of_each_reduces_every_vector_to_its_own_lane() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            println!("skipped: this CPU has no AVX2");
            return;
        }
        use std::arch::x86_64::*;
        // Distinct values everywhere, each vector's minimum in a different lane.
        let rows: [[f32; LANES]; LANES] =
            std::array::from_fn(|k| std::array::from_fn(|l| 10.0 * k as f32 + ((l + 8 - k) % 8) as f32 + 0.5));
        // SAFETY: AVX2 was detected above; every row is 8 floats.
        let got = unsafe {
            let v = rows.map(|r| _mm256_loadu_ps(r.as_ptr()));
            let mut out = [0.0f32; LANES];
            _mm256_storeu_ps(out.as_mut_ptr(), registers::min_of_each(v));
            out
        };
        let want = rows.map(|r| r.iter().copied().fold(f32::INFINITY, f32::min));
        assert_eq!(got, want);
    }

    #[test]
    fn a_distance_below_the_cutoff_is_exact_and_one_above_may_stop_early() {
        let mut rng_state = 7u64;
        let mut next = move || {
            rng_state = rng_state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (rng_state >> 40) as f32 / (1u64 << 24) as f32
        };
        let mut stopped = 0;
        let mut rowmin = Vec::new();
        for trial in 0..400 {
            let mut cloud = |n: usize, shift: f32| -> Vec<[f32; 3]> {
                (0..n).map(|_| [0, 1, 2].map(|_| 40.0 * next() + shift)).collect()
            };
            let (na, nb) = (1 + trial % 30, 1 + (trial * 7) % 40);
            let a = set(&cloud(na, 0.0), &[0.2]);
            let b = set(
                &cloud(nb, (trial % 5) as f32 * 10.0),
                &[0.2 + 0.01 * (trial % 3) as f32],
            );
            let mut soa = SoaPoints::default();
            soa.fill(&a.points);
            let exact = distance(&a, &b, ALPHA);
            // A valid lower bound of the first sum: half of it, or none.
            let lower_a = [0.0, 0.5 * nearest_sum(&a.points, &b.points) as f32][trial % 2];
            for cutoff in [0.0, 0.5 * exact, exact.next_down(), exact, 1.5 * exact, f32::INFINITY] {
                let got = distance_soa_below(&soa, &a.dofs, &b.points, &b.dofs, ALPHA, &mut rowmin, lower_a, cutoff);
                if got == f32::INFINITY {
                    assert!(exact > cutoff, "stopped at cutoff {cutoff} with distance {exact}");
                    stopped += 1;
                } else {
                    assert_eq!(got.to_bits(), exact.to_bits(), "cutoff {cutoff}");
                }
            }
        }
        // On a CPU with the AVX2 kernel, most sets past the first eight points stop early
        // against a cutoff of half their distance.
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            assert!(stopped > 200, "only {stopped} early stops");
        }
        println!("{stopped} early stops");
    }

    #[test]
    fn sum_of_roots_is_the_plain_sum_bit_for_bit() {
        // Values spanning many magnitudes, so a change of order or rounding would show in the bits.
        for n in [0, 1, 7, 8, 9, 16, 23, 41] {
            let v: Vec<f32> = (0..n).map(|i| (1.7f32).powi(i % 23) * (i as f32 + 0.3)).collect();
            let plain: f64 = v.iter().map(|&m| m.sqrt() as f64).sum();
            assert_eq!(sum_of_roots(&v).to_bits(), plain.to_bits(), "{n} values");
        }
    }

    #[test]
    fn from_record_and_from_positions_convert_metres_to_mm() {
        let c = |x: f32| RecordContact {
            position: [x, 0.002, -0.001],
            normal: [0.0, 0.0, 1.0],
        };
        let record = GraspRecord {
            object: "mug-m".into(),
            sample: 3,
            pose: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
            joints: vec![0.1, 0.2],
            taxels: vec![],
            contacts: vec![c(0.01), c(0.05)],
            dofs: vec![0.4],
            epsilon: 0.1,
            volume: 0.2,
        };
        let s = ContactSet::from_record(&record);
        assert_eq!(s.dofs, vec![0.4]);
        assert_eq!(s.points.len(), 2);
        for (p, want) in s.points.iter().zip([[10.0, 2.0, -1.0], [50.0, 2.0, -1.0]]) {
            for k in 0..3 {
                assert!((p[k] - want[k]).abs() < 1e-4, "{p:?} vs {want:?}");
            }
        }
        let t = ContactSet::from_positions(&[[0.01, 0.002, -0.001], [0.05, 0.002, -0.001]], &[0.4]);
        assert_eq!(s, t);
    }
}
