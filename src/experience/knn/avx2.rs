//! AVX2 (with FMA) versions of pass 1, of the survivor scan and of `LB1`, for CPUs without
//! AVX-512: eight lanes, so pass 1 takes each 16-grasp block as two halves and `LB1` takes the
//! survivors eight at a time (lanes are grasps, their records transposed in registers).
//!
//! The bounds are the portable code's, with each square root taken as `x * rsqrt(x)` (`sqrtps`
//! takes six times as long and would bound both passes by its throughput) of the squared distance
//! between coordinates pre-scaled by [`DOWN`], so every distance entering a bound is at most the
//! true one; a test checks the approximation's error on the CPU it runs on.

use super::*;
use std::arch::x86_64::*;

/// Lanes of one AVX register of f32.
const LANES: usize = 8;

/// Scale of pass 1's coordinates: more than twice the worst relative error of `x * rsqrt(x)`
/// (`rsqrtps`: at most 1.5 * 2^-12, in both vendors' manuals), so the approximate distance between
/// scaled points stays below the true distance.
pub(super) const DOWN: f32 = 1.0 - 1.0 / 1024.0;

/// Added to every squared distance, so `rsqrt` never sees 0 (0 * inf would be NaN); the distance
/// it adds, 1e-15 mm, is far inside the radius margin.
const TINY: f32 = 1e-30;

/// The squared distance between two points given as coordinate differences pre-scaled by
/// [`DOWN`], plus [`TINY`]: `d2 * rsqrt(d2)` is then a lower bound of their distance (also with
/// a radius subtracted in the same FMA).
#[target_feature(enable = "avx2,fma")]
#[inline]
fn dist2(dx: __m256, dy: __m256, dz: __m256) -> __m256 {
    _mm256_fmadd_ps(
        dz,
        dz,
        _mm256_fmadd_ps(dy, dy, _mm256_fmadd_ps(dx, dx, _mm256_set1_ps(TINY))),
    )
}

/// The first 8 bytes of `b` as 8 f32.
#[target_feature(enable = "avx2,fma")]
#[inline]
fn bytes(b: &[u8]) -> __m256 {
    assert!(b.len() >= LANES);
    // SAFETY: at least 8 bytes are readable, checked above; the load is unaligned.
    let v = unsafe { _mm_loadl_epi64(b.as_ptr().cast()) };
    _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(v))
}

#[target_feature(enable = "avx2,fma")]
#[inline]
fn load(v: &[f32]) -> __m256 {
    assert!(v.len() >= LANES);
    // SAFETY: at least 8 floats are readable, checked above.
    unsafe { _mm256_loadu_ps(v.as_ptr()) }
}

/// What pass 1 needs of the query, broadcast to every lane.
struct Query {
    /// Grid steps (pre-scaled) and the radius unit, negated for the radii subtracted by FMA.
    step: [__m256; 3],
    r_unit: __m256,
    neg_r_unit: __m256,
    /// Cluster centres (pre-scaled), negated radii, mean radii, counts.
    centre: [[__m256; 3]; QUERY_CLUSTERS],
    neg_radius: [__m256; QUERY_CLUSTERS],
    mean_radius: [__m256; QUERY_CLUSTERS],
    count: [__m256; QUERY_CLUSTERS],
}

/// Pass 1 (`LB0`) over every block; same contract as `KnnIndex::pass_lb0`.
#[target_feature(enable = "avx2,fma")]
pub(super) fn pass_lb0(
    ix: &KnnIndex,
    p: &Prepared,
    out: &mut [f32],
    seeds: &mut BinaryHeap<(u32, u32)>,
    exclude: Option<usize>,
) {
    let g = &ix.grid;
    let set1 = |v: f32| _mm256_set1_ps(v);
    let q = Query {
        step: g.step.map(|s| set1(s * DOWN)),
        r_unit: set1(g.r_unit),
        neg_r_unit: set1(-g.r_unit),
        centre: p.centres.map(|c| c.map(|v| set1(v * DOWN))),
        neg_radius: p.radius.map(|r| set1(-r)),
        mean_radius: p.mean_radius.map(set1),
        count: p.count.map(set1),
    };
    let dd = ix.dof_dim;
    let single_dof = dd == 1 && p.dof_extra == 0.0;
    let abs_mask = _mm256_castsi256_ps(_mm256_set1_epi32(0x7fff_ffff));
    let mut seed_max = f32::INFINITY;
    for (b, (blk, out)) in ix.blocks.iter().zip(out.chunks_exact_mut(BLOCK)).enumerate() {
        let mut block_min = set1(f32::INFINITY);
        for half in [0, LANES] {
            let contact = half_block(&q, blk, half);
            let dof = if single_dof {
                // One DOF (the Barrett spread): its distance is |x|, no square root needed.
                let x = _mm256_sub_ps(set1(p.dofs[0]), load(&ix.dofs[b * BLOCK + half..]));
                _mm256_mul_ps(set1(ix.alpha), _mm256_and_ps(x, abs_mask))
            } else {
                let mut ds = set1(p.dof_extra);
                for (d, &v) in p.dofs.iter().enumerate() {
                    let x = _mm256_sub_ps(set1(v), load(&ix.dofs[(b * dd + d) * BLOCK + half..]));
                    ds = _mm256_fmadd_ps(x, x, ds);
                }
                _mm256_mul_ps(set1(ix.alpha), _mm256_sqrt_ps(ds))
            };
            let lb = _mm256_mul_ps(_mm256_fmadd_ps(set1(0.5), contact, dof), set1(SAFE));
            // SAFETY: `out` is a chunk of 16 floats, `half + 8 <= 16`.
            unsafe { _mm256_storeu_ps(out.as_mut_ptr().add(half), lb) };
            block_min = _mm256_min_ps(block_min, lb);
        }
        if _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LT_OQ>(block_min, set1(seed_max))) != 0 {
            track_seeds(out, b * BLOCK, ix.len(), exclude, seeds, &mut seed_max);
        }
    }
}

/// The contact part of `LB0` (both sums, before the factor 1/2) for lanes `half..half + 8` of a
/// block. The grid coordinates enter each difference through one FMA (`q - byte * step`), and
/// each radius is subtracted from `d2 * rsqrt(d2)` in the same FMA: fewer, shorter dependency
/// chains than converting the centres first (pass 1 alone about 15 % faster in a micro-benchmark
/// on an AMD Zen 3).
#[target_feature(enable = "avx2,fma")]
#[inline]
fn half_block(q: &Query, blk: &Block, half: usize) -> __m256 {
    let zero = _mm256_setzero_ps();
    let inf = _mm256_set1_ps(f32::INFINITY);
    let mut t1 = [inf; QUERY_CLUSTERS];
    let mut t2 = zero;
    for f in &blk.f {
        let bx = bytes(&f[0][half..]);
        let by = bytes(&f[1][half..]);
        let bz = bytes(&f[2][half..]);
        let neg_r = _mm256_mul_ps(bytes(&f[3][half..]), q.neg_r_unit);
        let mut cmin = inf;
        for ((t1, c), &neg_radius) in t1.iter_mut().zip(&q.centre).zip(&q.neg_radius) {
            let d2 = dist2(
                _mm256_fnmadd_ps(bx, q.step[0], c[0]),
                _mm256_fnmadd_ps(by, q.step[1], c[1]),
                _mm256_fnmadd_ps(bz, q.step[2], c[2]),
            );
            let y = _mm256_rsqrt_ps(d2);
            *t1 = _mm256_min_ps(*t1, _mm256_fmadd_ps(d2, y, neg_r));
            cmin = _mm256_min_ps(cmin, _mm256_fmadd_ps(d2, y, neg_radius));
        }
        let rho = _mm256_mul_ps(bytes(&f[4][half..]), q.r_unit);
        let n = bytes(&f[5][half..]);
        t2 = _mm256_fmadd_ps(n, _mm256_max_ps(_mm256_sub_ps(cmin, rho), zero), t2);
    }
    let mut t = t2;
    for ((t1, &count), &mean_radius) in t1.iter().zip(&q.count).zip(&q.mean_radius) {
        t = _mm256_fmadd_ps(count, _mm256_max_ps(_mm256_sub_ps(*t1, mean_radius), zero), t);
    }
    t
}

/// For each 8-bit mask, the positions of its set bits in increasing order (the rest 0).
static SET_LANES: [[u32; LANES]; 256] = set_lanes();

const fn set_lanes() -> [[u32; LANES]; 256] {
    let mut table = [[0u32; LANES]; 256];
    let mut mask = 0;
    while mask < 256 {
        let (mut lane, mut k) = (0, 0);
        while lane < LANES {
            if (mask >> lane) & 1 == 1 {
                table[mask][k] = lane as u32;
                k += 1;
            }
            lane += 1;
        }
        mask += 1;
    }
    table
}

/// The grasps below `n` whose bound in `lb0` is at most `tau`, in index order. Without branches
/// on the data: each group of 8 stores all 8 lane indices picked by its mask from a table and
/// advances by the mask's popcount (about 8 % of the grasps pass, too few and too scattered for a
/// predictable branch).
#[target_feature(enable = "avx2,fma")]
pub(super) fn survivors(lb0: &[f32], tau: f32, n: usize, out: &mut Vec<u32>) {
    let t = _mm256_set1_ps(tau);
    let n = n.min(lb0.len());
    let full = n / LANES;
    assert!(n <= i32::MAX as usize);
    out.reserve(full * LANES + LANES);
    let mut len = out.len();
    for c in 0..full {
        // Ordered compare: NaN (seeds, the excluded grasp) never passes.
        let mask = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(load(&lb0[c * LANES..]), t)) as usize;
        // SAFETY: each table row is 8 u32.
        let lanes = unsafe { _mm256_loadu_si256(SET_LANES[mask].as_ptr().cast()) };
        let index = _mm256_add_epi32(lanes, _mm256_set1_epi32((c * LANES) as i32));
        // SAFETY: `len` grew by at most 8 per earlier group from the length at `reserve`, which
        // made room for 8 per group and 8 more, so these 8 u32 lie inside the capacity.
        unsafe { _mm256_storeu_si256(out.as_mut_ptr().add(len).cast(), index) };
        len += mask.count_ones() as usize;
    }
    // SAFETY: every entry below `len` was written above (or was already there); `len` is within
    // the capacity.
    unsafe { out.set_len(len) };
    for (i, &v) in lb0.iter().enumerate().take(n).skip(full * LANES) {
        if v <= tau {
            out.push(i as u32);
        }
    }
}

/// Eight 8-dword rows to eight 8-dword columns: `out[w]` lane `l` is `rows[l]` dword `w`.
#[target_feature(enable = "avx2,fma")]
#[inline]
fn transpose(r: [__m256i; LANES]) -> [__m256i; LANES] {
    let t0 = _mm256_unpacklo_epi32(r[0], r[1]);
    let t1 = _mm256_unpackhi_epi32(r[0], r[1]);
    let t2 = _mm256_unpacklo_epi32(r[2], r[3]);
    let t3 = _mm256_unpackhi_epi32(r[2], r[3]);
    let t4 = _mm256_unpacklo_epi32(r[4], r[5]);
    let t5 = _mm256_unpackhi_epi32(r[4], r[5]);
    let t6 = _mm256_unpacklo_epi32(r[6], r[7]);
    let t7 = _mm256_unpackhi_epi32(r[6], r[7]);
    // Per 128-bit half, dwords (0, 4), (1, 5), (2, 6), (3, 7) of rows 0-3 and of rows 4-7.
    let u0 = _mm256_unpacklo_epi64(t0, t2);
    let u1 = _mm256_unpackhi_epi64(t0, t2);
    let u2 = _mm256_unpacklo_epi64(t1, t3);
    let u3 = _mm256_unpackhi_epi64(t1, t3);
    let u4 = _mm256_unpacklo_epi64(t4, t6);
    let u5 = _mm256_unpackhi_epi64(t4, t6);
    let u6 = _mm256_unpacklo_epi64(t5, t7);
    let u7 = _mm256_unpackhi_epi64(t5, t7);
    [
        _mm256_permute2x128_si256::<0x20>(u0, u4),
        _mm256_permute2x128_si256::<0x20>(u1, u5),
        _mm256_permute2x128_si256::<0x20>(u2, u6),
        _mm256_permute2x128_si256::<0x20>(u3, u7),
        _mm256_permute2x128_si256::<0x31>(u0, u4),
        _mm256_permute2x128_si256::<0x31>(u1, u5),
        _mm256_permute2x128_si256::<0x31>(u2, u6),
        _mm256_permute2x128_si256::<0x31>(u3, u7),
    ]
}

/// `LB1` over `survivors`, 8 grasps at a time; same contract as `KnnIndex::lb1_batch`.
#[target_feature(enable = "avx2,fma")]
pub(super) fn lb1_batch(
    ix: &KnnIndex,
    p: &Prepared,
    survivors: &[u32],
    lb0: &[f32],
    tau: f32,
    out: &mut Vec<u64>,
    lower_a: &mut [f32],
) {
    let g = &ix.grid;
    let set1 = _mm256_set1_ps;
    let zero = _mm256_setzero_ps();
    let inf = set1(f32::INFINITY);
    let (sx, sy, sz) = (set1(g.step[0] * DOWN), set1(g.step[1] * DOWN), set1(g.step[2] * DOWN));
    let ru = set1(g.r_unit);
    let neg_ru = set1(-g.r_unit);
    let byte_mask = _mm256_set1_epi32(0xff);
    let q0 = set1(p.dofs.first().copied().unwrap_or(0.0));
    let q1 = set1(p.dofs.get(1).copied().unwrap_or(0.0));
    let mut b0 = [0.0f32; LANES];
    let mut lb = [0.0f32; LANES];
    let mut first = [0.0f32; LANES];
    for (gi, group) in survivors.chunks(LANES).enumerate() {
        for &ahead in survivors.iter().skip((gi + 1) * LANES).take(LANES) {
            prefetch((&raw const ix.records[ahead as usize]).cast(), size_of::<Record>());
        }
        // Short last group: repeat its last grasp; the extra lanes are not read back.
        let rows: [__m256i; LANES] = std::array::from_fn(|l| {
            let rec = &ix.records[group[l.min(group.len() - 1)] as usize];
            // SAFETY: a `Record` is 32 bytes aligned to 32.
            unsafe { _mm256_load_si256((&raw const *rec).cast()) }
        });
        let words = transpose(rows);
        let field = |j: usize, f: usize| -> __m256 {
            let b = j * FIELDS + f;
            let w = match b % 4 {
                0 => words[b / 4],
                1 => _mm256_srli_epi32::<8>(words[b / 4]),
                2 => _mm256_srli_epi32::<16>(words[b / 4]),
                _ => _mm256_srli_epi32::<24>(words[b / 4]),
            };
            _mm256_cvtepi32_ps(_mm256_and_si256(w, byte_mask))
        };
        let cx: [__m256; CLUSTERS] = std::array::from_fn(|j| _mm256_mul_ps(field(j, 0), sx));
        let cy: [__m256; CLUSTERS] = std::array::from_fn(|j| _mm256_mul_ps(field(j, 1), sy));
        let cz: [__m256; CLUSTERS] = std::array::from_fn(|j| _mm256_mul_ps(field(j, 2), sz));
        let neg_r: [__m256; CLUSTERS] = std::array::from_fn(|j| _mm256_mul_ps(field(j, 3), neg_ru));
        // Nearest query point to each cluster centre, as a squared distance: the square root (a
        // monotone function) is taken once, after the minimum.
        let mut near2 = [inf; CLUSTERS];
        let mut t1 = zero;
        for a in &p.rel {
            let (ax, ay, az) = (set1(a[0] * DOWN), set1(a[1] * DOWN), set1(a[2] * DOWN));
            let mut m = inf;
            for j in 0..CLUSTERS {
                let d2 = dist2(
                    _mm256_sub_ps(ax, cx[j]),
                    _mm256_sub_ps(ay, cy[j]),
                    _mm256_sub_ps(az, cz[j]),
                );
                near2[j] = _mm256_min_ps(near2[j], d2);
                m = _mm256_min_ps(m, _mm256_fmadd_ps(d2, _mm256_rsqrt_ps(d2), neg_r[j]));
            }
            t1 = _mm256_add_ps(t1, _mm256_max_ps(m, zero));
        }
        // SAFETY: `first` is 8 f32.
        unsafe { _mm256_storeu_ps(first.as_mut_ptr(), _mm256_mul_ps(t1, set1(SAFE))) };
        for (&i, &f) in group.iter().zip(&first) {
            lower_a[i as usize] = f;
        }
        let mut t = t1;
        for (j, &near2) in near2.iter().enumerate() {
            let near = _mm256_mul_ps(near2, _mm256_rsqrt_ps(near2));
            let rho = _mm256_mul_ps(field(j, 4), ru);
            t = _mm256_fmadd_ps(field(j, 5), _mm256_max_ps(_mm256_sub_ps(near, rho), zero), t);
        }
        // DOFs 0 and 1 of the records (dwords 6 and 7), as `lb1_dof`.
        let mut ds = set1(p.dof_extra);
        if !p.dofs.is_empty() {
            let x = _mm256_sub_ps(q0, _mm256_castsi256_ps(words[6]));
            ds = _mm256_fmadd_ps(x, x, ds);
        }
        if p.dofs.len() > 1 {
            let x = _mm256_sub_ps(q1, _mm256_castsi256_ps(words[7]));
            ds = _mm256_fmadd_ps(x, x, ds);
        }
        let dof = _mm256_mul_ps(set1(ix.alpha), _mm256_sqrt_ps(ds));
        for (b, &i) in b0.iter_mut().zip(group) {
            *b = lb0[i as usize];
        }
        let v = _mm256_max_ps(_mm256_mul_ps(_mm256_fmadd_ps(set1(0.5), t, dof), set1(SAFE)), load(&b0));
        // SAFETY: `lb` is 8 f32.
        unsafe { _mm256_storeu_ps(lb.as_mut_ptr(), v) };
        for (&i, &v) in group.iter().zip(&lb) {
            if v <= tau {
                out.push(key(v, i as usize));
            }
        }
    }
}
