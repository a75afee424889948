//! AVX-512 versions of pass 1, of the survivor scan and of `LB1`. The bounds are the same as the
//! portable code's, with the square root taken as `x * rsqrt14(x)` (relative error below 2^-14,
//! Intel SDM) of the squared distance between coordinates pre-scaled by `1 - 2^-13`, so every
//! distance entering a bound is at most the true one.

use super::*;
use std::arch::x86_64::*;

/// Scale of all coordinates: twice the worst relative error of `x * rsqrt14(x)`, so that the
/// approximate distance between scaled points stays below the true distance.
const DOWN: f32 = 1.0 - 1.0 / 8192.0;
/// Added to every squared distance, so `rsqrt14` never sees 0 (0 * inf would be NaN); the
/// distance it adds, 1e-15 mm, is far inside the radius margin.
const TINY: f32 = 1e-30;

/// A lower bound of the distance between two points given as pre-scaled coordinate differences.
#[target_feature(enable = "avx512f")]
#[inline]
fn dist_lo(dx: __m512, dy: __m512, dz: __m512) -> __m512 {
    let d2 = _mm512_fmadd_ps(
        dz,
        dz,
        _mm512_fmadd_ps(dy, dy, _mm512_fmadd_ps(dx, dx, _mm512_set1_ps(TINY))),
    );
    _mm512_mul_ps(d2, _mm512_rsqrt14_ps(d2))
}

/// 16 bytes to 16 f32.
#[target_feature(enable = "avx512f")]
#[inline]
fn bytes(b: &[u8; BLOCK]) -> __m512 {
    // SAFETY: `b` is 16 readable bytes; the load is unaligned.
    let v = unsafe { _mm_loadu_si128(b.as_ptr().cast()) };
    _mm512_cvtepi32_ps(_mm512_cvtepu8_epi32(v))
}

#[target_feature(enable = "avx512f")]
#[inline]
fn load(v: &[f32]) -> __m512 {
    assert!(v.len() >= BLOCK);
    // SAFETY: at least 16 floats are readable, checked above.
    unsafe { _mm512_loadu_ps(v.as_ptr()) }
}

/// Pass 1 (`LB0`) over every block; same contract as `KnnIndex::pass_lb0`.
#[target_feature(enable = "avx512f")]
pub(super) fn pass_lb0(
    ix: &KnnIndex,
    p: &Prepared,
    out: &mut [f32],
    seeds: &mut BinaryHeap<(u32, u32)>,
    exclude: Option<usize>,
) {
    let g = &ix.grid;
    let set1 = _mm512_set1_ps;
    let (sx, sy, sz) = (set1(g.step[0] * DOWN), set1(g.step[1] * DOWN), set1(g.step[2] * DOWN));
    let ru = set1(g.r_unit);
    let qx = p.centres.map(|c| set1(c[0] * DOWN));
    let qy = p.centres.map(|c| set1(c[1] * DOWN));
    let qz = p.centres.map(|c| set1(c[2] * DOWN));
    let rq: [__m512; QUERY_CLUSTERS] = std::array::from_fn(|i| set1(p.radius[i]));
    let pq: [__m512; QUERY_CLUSTERS] = std::array::from_fn(|i| set1(p.mean_radius[i]));
    let cq: [__m512; QUERY_CLUSTERS] = std::array::from_fn(|i| set1(p.count[i]));
    let (zero, inf) = (_mm512_setzero_ps(), set1(f32::INFINITY));
    let dd = ix.dof_dim;
    let mut seed_max = f32::INFINITY;
    for (b, (blk, out)) in ix.blocks.iter().zip(out.chunks_exact_mut(BLOCK)).enumerate() {
        let mut t1 = [inf; QUERY_CLUSTERS];
        let mut t2 = zero;
        for f in &blk.f {
            let cx = _mm512_mul_ps(bytes(&f[0]), sx);
            let cy = _mm512_mul_ps(bytes(&f[1]), sy);
            let cz = _mm512_mul_ps(bytes(&f[2]), sz);
            let r = _mm512_mul_ps(bytes(&f[3]), ru);
            let mut cmin = inf;
            for i in 0..QUERY_CLUSTERS {
                let d = dist_lo(
                    _mm512_sub_ps(qx[i], cx),
                    _mm512_sub_ps(qy[i], cy),
                    _mm512_sub_ps(qz[i], cz),
                );
                t1[i] = _mm512_min_ps(t1[i], _mm512_sub_ps(d, r));
                cmin = _mm512_min_ps(cmin, _mm512_sub_ps(d, rq[i]));
            }
            let rho = _mm512_mul_ps(bytes(&f[4]), ru);
            t2 = _mm512_fmadd_ps(bytes(&f[5]), _mm512_max_ps(_mm512_sub_ps(cmin, rho), zero), t2);
        }
        let mut t = t2;
        for i in 0..QUERY_CLUSTERS {
            t = _mm512_fmadd_ps(cq[i], _mm512_max_ps(_mm512_sub_ps(t1[i], pq[i]), zero), t);
        }
        let mut ds = set1(p.dof_extra);
        for (d, &q) in p.dofs.iter().enumerate() {
            let x = _mm512_sub_ps(set1(q), load(&ix.dofs[(b * dd + d) * BLOCK..]));
            ds = _mm512_fmadd_ps(x, x, ds);
        }
        let dof = _mm512_mul_ps(set1(ix.alpha), _mm512_sqrt_ps(ds));
        let lb = _mm512_mul_ps(_mm512_fmadd_ps(set1(0.5), t, dof), set1(SAFE));
        // SAFETY: `out` is a chunk of exactly 16 floats.
        unsafe { _mm512_storeu_ps(out.as_mut_ptr(), lb) };
        if _mm512_cmp_ps_mask::<_CMP_LT_OQ>(lb, set1(seed_max)) != 0 {
            track_seeds(out, b * BLOCK, ix.len(), exclude, seeds, &mut seed_max);
        }
    }
}

/// The grasps below `n` whose bound in `lb0` is at most `tau`, in index order.
#[target_feature(enable = "avx512f")]
pub(super) fn survivors(lb0: &[f32], tau: f32, n: usize, out: &mut Vec<u32>) {
    let t = _mm512_set1_ps(tau);
    for (c, chunk) in lb0.chunks_exact(BLOCK).enumerate() {
        // Ordered compare: NaN (seeds, the excluded grasp) never passes.
        let mut mask = _mm512_cmp_ps_mask::<_CMP_LE_OQ>(load(chunk), t) as u32;
        while mask != 0 {
            let i = c * BLOCK + mask.trailing_zeros() as usize;
            mask &= mask - 1;
            if i < n {
                out.push(i as u32);
            }
        }
    }
}

/// `LB1` over `survivors`, 16 grasps at a time (lanes are grasps, gathered from their
/// records); same contract as `KnnIndex::lb1_batch`.
#[target_feature(enable = "avx512f")]
pub(super) fn lb1_batch(ix: &KnnIndex, p: &Prepared, survivors: &[u32], lb0: &[f32], tau: f32, out: &mut Vec<u64>) {
    let g = &ix.grid;
    let set1 = _mm512_set1_ps;
    let zero = _mm512_setzero_ps();
    let inf = set1(f32::INFINITY);
    let (sx, sy, sz) = (set1(g.step[0] * DOWN), set1(g.step[1] * DOWN), set1(g.step[2] * DOWN));
    let ru = set1(g.r_unit);
    let byte_mask = _mm512_set1_epi32(0xff);
    let base: *const i32 = ix.records.as_ptr().cast();
    let q0 = set1(p.dofs.first().copied().unwrap_or(0.0));
    let q1 = set1(p.dofs.get(1).copied().unwrap_or(0.0));
    let mut lanes = [0u32; BLOCK];
    let mut lb = [0.0f32; BLOCK];
    for (gi, group) in survivors.chunks(BLOCK).enumerate() {
        for &ahead in survivors.iter().skip((gi + 1) * BLOCK).take(BLOCK) {
            prefetch((&raw const ix.records[ahead as usize]).cast(), size_of::<Record>());
        }
        // Short last group: repeat its first grasp; the extra lanes are not read back.
        lanes.fill(group[0]);
        lanes[..group.len()].copy_from_slice(group);
        // SAFETY: `lanes` is 16 u32.
        let idx = unsafe { _mm512_loadu_si512(lanes.as_ptr().cast()) };
        // Record i is 8 dwords at dword offset 8 i; every index is < records.len() < 2^28
        // (checked by the caller), so the offsets fit an i32.
        let at = _mm512_slli_epi32::<3>(idx);
        let mut words = [_mm512_setzero_si512(); 8];
        for (w, word) in words.iter_mut().enumerate() {
            let off = _mm512_add_epi32(at, _mm512_set1_epi32(w as i32));
            // SAFETY: every offset addresses a dword inside `ix.records`.
            *word = unsafe { _mm512_i32gather_epi32::<4>(off, base) };
        }
        let field = |j: usize, f: usize| -> __m512 {
            let b = j * FIELDS + f;
            let w = match b % 4 {
                0 => words[b / 4],
                1 => _mm512_srli_epi32::<8>(words[b / 4]),
                2 => _mm512_srli_epi32::<16>(words[b / 4]),
                _ => _mm512_srli_epi32::<24>(words[b / 4]),
            };
            _mm512_cvtepi32_ps(_mm512_and_si512(w, byte_mask))
        };
        let cx: [__m512; CLUSTERS] = std::array::from_fn(|j| _mm512_mul_ps(field(j, 0), sx));
        let cy: [__m512; CLUSTERS] = std::array::from_fn(|j| _mm512_mul_ps(field(j, 1), sy));
        let cz: [__m512; CLUSTERS] = std::array::from_fn(|j| _mm512_mul_ps(field(j, 2), sz));
        let r: [__m512; CLUSTERS] = std::array::from_fn(|j| _mm512_mul_ps(field(j, 3), ru));
        let mut near = [inf; CLUSTERS];
        let mut t1 = zero;
        for a in &p.rel {
            let (ax, ay, az) = (set1(a[0] * DOWN), set1(a[1] * DOWN), set1(a[2] * DOWN));
            let mut m = inf;
            for j in 0..CLUSTERS {
                let d = dist_lo(
                    _mm512_sub_ps(ax, cx[j]),
                    _mm512_sub_ps(ay, cy[j]),
                    _mm512_sub_ps(az, cz[j]),
                );
                near[j] = _mm512_min_ps(near[j], d);
                m = _mm512_min_ps(m, _mm512_sub_ps(d, r[j]));
            }
            t1 = _mm512_add_ps(t1, _mm512_max_ps(m, zero));
        }
        let mut t = t1;
        for (j, &near) in near.iter().enumerate() {
            let rho = _mm512_mul_ps(field(j, 4), ru);
            t = _mm512_fmadd_ps(field(j, 5), _mm512_max_ps(_mm512_sub_ps(near, rho), zero), t);
        }
        // DOFs 0 and 1 of the records (dwords 6 and 7), as `lb1_dof`.
        let mut ds = set1(p.dof_extra);
        if !p.dofs.is_empty() {
            let x = _mm512_sub_ps(q0, _mm512_castsi512_ps(words[6]));
            ds = _mm512_fmadd_ps(x, x, ds);
        }
        if p.dofs.len() > 1 {
            let x = _mm512_sub_ps(q1, _mm512_castsi512_ps(words[7]));
            ds = _mm512_fmadd_ps(x, x, ds);
        }
        let dof = _mm512_mul_ps(set1(ix.alpha), _mm512_sqrt_ps(ds));
        // SAFETY: every index is < lb0.len() (lb0 covers every grasp).
        let b0 = unsafe { _mm512_i32gather_ps::<4>(idx, lb0.as_ptr()) };
        let v = _mm512_max_ps(_mm512_mul_ps(_mm512_fmadd_ps(set1(0.5), t, dof), set1(SAFE)), b0);
        // SAFETY: `lb` is 16 f32.
        unsafe { _mm512_storeu_ps(lb.as_mut_ptr(), v) };
        for (&i, &v) in group.iter().zip(&lb) {
            if v <= tau {
                out.push(key(v, i as usize));
            }
        }
    }
}
