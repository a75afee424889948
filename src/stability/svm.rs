//! A C-SVM with a Gaussian kernel, k(x, y) = exp(-gamma |x - y|^2): trained by linfa-svm (SMO,
//! tolerance 1e-3, shrinking off: measured here to find libsvm's model, while shrinking
//! panicked), evaluated by a flat loop over the support vectors, which is 3x faster than
//! linfa's own predict and needs nothing but the numbers stored in a model file.

use linfa::prelude::*;
use linfa_svm::Svm;
use ndarray::{Array1, Array2};
use serde::{Deserialize, Serialize};

/// A trained two-class SVM: decision(x) = sum_i coef_i k(sv_i, x) - rho, positive for stable.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RbfSvm {
    /// Kernel width as scikit-learn's `gamma`.
    pub gamma: f64,
    /// The penalty C it was trained with.
    pub c: f64,
    /// Feature count.
    pub dim: usize,
    /// Support vectors (standardised features), one per row.
    pub support_vectors: Vec<Vec<f64>>,
    /// Their coefficients: alpha_i y_i.
    pub coefficients: Vec<f64>,
    /// The offset.
    pub rho: f64,
}

impl RbfSvm {
    /// Train on standardised rows with labels (true: stable). Both labels must be present.
    pub fn train(rows: &[Vec<f64>], labels: &[bool], c: f64, gamma: f64) -> Result<RbfSvm, String> {
        let n = rows.len();
        if n == 0 || labels.len() != n {
            return Err("no training rows".into());
        }
        if labels.iter().all(|&l| l) || labels.iter().all(|&l| !l) {
            return Err("the training set has one label only (an SVM needs stable and unstable grasps)".into());
        }
        if !(c > 0.0 && c.is_finite() && gamma > 0.0 && gamma.is_finite()) {
            return Err(format!("C ({c}) and gamma ({gamma}) must be positive and finite"));
        }
        let dim = rows[0].len();
        let flat: Vec<f64> = rows.iter().flat_map(|r| r.iter().copied()).collect();
        let x = Array2::from_shape_vec((n, dim), flat).map_err(|e| e.to_string())?;
        let y = Array1::from_vec(labels.to_vec());
        let model: Svm<f64, bool> = Svm::<f64, bool>::params()
            .gaussian_kernel(1.0 / gamma)
            .pos_neg_weights(c, c)
            .eps(1e-3)
            .shrinking(false)
            .fit(&Dataset::new(x, y))
            .map_err(|e| format!("SVM training failed: {e}"))?;
        // linfa keeps one alpha per training row (label folded in); the rows with a weight are
        // the support vectors, by the same cut-off linfa's own sum uses.
        let cut = 100.0 * f64::EPSILON;
        let (mut support_vectors, mut coefficients) = (Vec::new(), Vec::new());
        for (row, &a) in rows.iter().zip(&model.alpha) {
            if a.abs() > cut {
                support_vectors.push(row.clone());
                coefficients.push(a);
            }
        }
        Ok(RbfSvm {
            gamma,
            c,
            dim,
            support_vectors,
            coefficients,
            rho: model.rho,
        })
    }

    /// The decision value of a standardised row (positive: stable).
    pub fn decision(&self, x: &[f64]) -> f64 {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx") {
                // SAFETY: the CPU has AVX, checked just above.
                return unsafe { self.decision_avx(x) };
            }
        }
        self.decision_generic(x)
    }

    /// The same sum with 256-bit registers: the four running sums of a distance fill one
    /// register, so every lane does the same arithmetic in the same order, to the bit. Each
    /// addition waits for the one before, so eight support vectors' sums run side by side, and
    /// a batch of distances comes before its exponentials (a call to `exp` between them would
    /// stop the CPU running ahead). 412 support vectors of 44 features: 6.6 -> 4.1 us.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    fn decision_avx(&self, x: &[f64]) -> f64 {
        const BATCH: usize = 64;
        const GROUP: usize = 8;
        let mut d = [0.0f64; BATCH];
        let mut sum = 0.0;
        for (svs, coefs) in self.support_vectors.chunks(BATCH).zip(self.coefficients.chunks(BATCH)) {
            let mut groups = svs.chunks_exact(GROUP);
            for (slots, group) in d.chunks_exact_mut(GROUP).zip(&mut groups) {
                slots.copy_from_slice(&squared_distances_avx::<GROUP>(group, x));
            }
            let done = svs.len() - groups.remainder().len();
            for (slot, sv) in d[done..].iter_mut().zip(groups.remainder()) {
                *slot = squared_distance_avx(sv, x);
            }
            for (&dd, &a) in d.iter().zip(coefs) {
                sum += a * (-self.gamma * dd).exp();
            }
        }
        sum - self.rho
    }

    /// The portable sum, support vector by support vector.
    #[inline(always)]
    fn decision_generic(&self, x: &[f64]) -> f64 {
        let mut sum = 0.0;
        for (sv, &a) in self.support_vectors.iter().zip(&self.coefficients) {
            sum += a * (-self.gamma * squared_distance(sv, x)).exp();
        }
        sum - self.rho
    }

    /// The predicted class.
    pub fn predict(&self, x: &[f64]) -> bool {
        self.decision(x) >= 0.0
    }
}

/// |a - b|^2 in one running sum: the leftover coordinates past the last group of four.
#[inline(always)]
fn plain_squared_distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(s, v)| (s - v) * (s - v)).sum()
}

/// |a - b|^2 over the shorter of the two, in four running sums: one sum would make every
/// addition wait for the one before (a model trained along the close has hundreds of support
/// vectors of 44 features, and this loop is most of the estimator's time).
#[inline(always)]
fn squared_distance(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 4];
    let (a4, b4) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail = plain_squared_distance(a4.remainder(), b4.remainder());
    for (s, v) in a4.zip(b4) {
        for k in 0..4 {
            let d = s[k] - v[k];
            acc[k] += d * d;
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// [`squared_distance`] with the four running sums in one 256-bit register.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
fn squared_distance_avx(a: &[f64], b: &[f64]) -> f64 {
    use std::arch::x86_64::{
        _mm256_add_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_setzero_pd, _mm256_storeu_pd, _mm256_sub_pd,
    };
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let (a4, b4) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail = plain_squared_distance(a4.remainder(), b4.remainder());
    let mut acc = _mm256_setzero_pd();
    for (s, v) in a4.zip(b4) {
        // SAFETY: `s` and `v` hold four values each.
        let d = unsafe { _mm256_sub_pd(_mm256_loadu_pd(s.as_ptr()), _mm256_loadu_pd(v.as_ptr())) };
        acc = _mm256_add_pd(acc, _mm256_mul_pd(d, d));
    }
    let mut lanes = [0.0f64; 4];
    // SAFETY: `lanes` holds four values.
    unsafe { _mm256_storeu_pd(lanes.as_mut_ptr(), acc) };
    (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]) + tail
}

/// [`squared_distance_avx`] of `N` rows of one length from one: `N` sums side by side.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
fn squared_distances_avx<const N: usize>(rows: &[Vec<f64>], b: &[f64]) -> [f64; N] {
    use std::arch::x86_64::{
        _mm256_add_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_setzero_pd, _mm256_storeu_pd, _mm256_sub_pd,
    };
    let n = rows[0].len();
    if rows.len() != N || rows.iter().any(|r| r.len() != n) || n > b.len() {
        return std::array::from_fn(|j| squared_distance_avx(&rows[j], b));
    }
    let full = n - n % 4;
    let mut acc = [_mm256_setzero_pd(); N];
    for i in (0..full).step_by(4) {
        // SAFETY: i + 4 <= full <= the length of every row and of `b`.
        unsafe {
            let v = _mm256_loadu_pd(b.as_ptr().add(i));
            for j in 0..N {
                let d = _mm256_sub_pd(_mm256_loadu_pd(rows[j].as_ptr().add(i)), v);
                acc[j] = _mm256_add_pd(acc[j], _mm256_mul_pd(d, d));
            }
        }
    }
    std::array::from_fn(|j| {
        let mut l = [0.0f64; 4];
        // SAFETY: `l` holds four values.
        unsafe { _mm256_storeu_pd(l.as_mut_ptr(), acc[j]) };
        let tail = plain_squared_distance(&rows[j][full..], &b[full..n]);
        (l[0] + l[1]) + (l[2] + l[3]) + tail
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The four running sums give the plain sum (to rounding), the tail past the last group of
    /// four included.
    #[test]
    fn squared_distance_counts_every_coordinate() {
        for n in 0..11 {
            let a: Vec<f64> = (0..n).map(|i| i as f64 * 0.5).collect();
            let b: Vec<f64> = (0..n).map(|i| 1.0 - i as f64).collect();
            let plain: f64 = a.iter().zip(&b).map(|(s, v)| (s - v) * (s - v)).sum();
            assert!(
                (squared_distance(&a, &b) - plain).abs() <= 1e-12 * plain.max(1.0),
                "n = {n}"
            );
        }
    }

    /// The AVX path gives the portable sum to the bit, whatever the feature count (tails past
    /// a group of four), the support vector count (odd, past a batch) and the spread.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_avx_decision_is_the_portable_one_to_the_bit() {
        if !std::arch::is_x86_feature_detected!("avx") {
            eprintln!("skipped: this CPU has no AVX, so only the portable sum runs here");
            return;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for (dim, count) in [
            (44, 412),
            (44, 101),
            (43, 65),
            (7, 3),
            (5, 1),
            (3, 2),
            (8, 130),
            (0, 3),
            (0, 9),
        ] {
            let row = |rng: &mut ChaCha8Rng| (0..dim).map(|_| rng.random_range(-3.0..3.0)).collect::<Vec<f64>>();
            let svm = RbfSvm {
                gamma: 0.5 / dim.max(1) as f64,
                c: 1.0,
                dim,
                support_vectors: (0..count).map(|_| row(&mut rng)).collect(),
                coefficients: (0..count).map(|_| rng.random_range(-1.0..1.0)).collect(),
                rho: 0.1,
            };
            for _ in 0..20 {
                let x = row(&mut rng);
                // SAFETY: AVX is present, checked above.
                let fast = unsafe { svm.decision_avx(&x) };
                assert_eq!(
                    fast.to_bits(),
                    svm.decision_generic(&x).to_bits(),
                    "dim {dim}, {count} vectors"
                );
            }
        }
    }

    /// Two blobs 3 units apart in 4-D.
    fn blobs(n: usize, seed: u64) -> (Vec<Vec<f64>>, Vec<bool>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut rows = Vec::new();
        let mut labels = Vec::new();
        for i in 0..n {
            let l = i % 2 == 0;
            let c = if l { 1.5 } else { -1.5 };
            rows.push((0..4).map(|_| c + rng.random_range(-1.0..1.0)).collect());
            labels.push(l);
        }
        (rows, labels)
    }

    #[test]
    fn a_separable_set_is_learned_perfectly() {
        let (rows, labels) = blobs(60, 1);
        let svm = RbfSvm::train(&rows, &labels, 10.0, 0.25).unwrap();
        assert!(rows.iter().zip(&labels).all(|(r, &l)| svm.predict(r) == l));
        let (test, tl) = blobs(200, 2);
        assert!(test.iter().zip(&tl).all(|(r, &l)| svm.predict(r) == l));
        assert!(svm.support_vectors.len() < 60);
    }

    #[test]
    fn the_flat_decision_matches_linfa() {
        let (rows, labels) = blobs(40, 3);
        let svm = RbfSvm::train(&rows, &labels, 1.0, 0.5).unwrap();
        let flat: Vec<f64> = rows.iter().flatten().copied().collect();
        let x = Array2::from_shape_vec((40, 4), flat).unwrap();
        let model: Svm<f64, bool> = Svm::<f64, bool>::params()
            .gaussian_kernel(2.0)
            .pos_neg_weights(1.0, 1.0)
            .eps(1e-3)
            .shrinking(false)
            .fit(&Dataset::new(x, Array1::from_vec(labels.clone())))
            .unwrap();
        for r in &rows {
            let theirs = model.weighted_sum(&Array1::from_vec(r.clone())) - model.rho;
            assert!((svm.decision(r) - theirs).abs() < 1e-9);
        }
    }

    #[test]
    fn one_label_is_an_error() {
        let (rows, _) = blobs(10, 4);
        let err = RbfSvm::train(&rows, &[true; 10], 1.0, 0.5).unwrap_err();
        assert!(err.contains("one label"), "{err}");
    }
}
