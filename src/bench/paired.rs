//! Paired comparison of two adjustment methods run from the same initial grasps: the Figure 3
//! benchmark starts episode i of every method from the same sampled pose, so whether the
//! experience adjustment or the random baseline ends stable can be compared grasp by grasp,
//! and McNemar's exact test says whether the difference on an object is more than chance
//! (100 grasps per object move a share by about 5 points either way).

use serde::Serialize;

/// Outcomes of pairs of episodes (method a, method b) from the same initial grasps.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Paired {
    /// Pairs where both end stable.
    pub both: usize,
    /// Pairs where only method a ends stable.
    pub first_only: usize,
    /// Pairs where only method b ends stable.
    pub second_only: usize,
    /// Pairs where neither does.
    pub neither: usize,
    /// Two-sided exact McNemar p-value of the discordant pairs (1 when there are none).
    pub p_value: f64,
}

impl Paired {
    /// Count the pairs `(a[i], b[i])` (stable or not) and test them.
    pub fn of(a: &[bool], b: &[bool]) -> Paired {
        let mut p = Paired::default();
        for (&x, &y) in a.iter().zip(b) {
            match (x, y) {
                (true, true) => p.both += 1,
                (true, false) => p.first_only += 1,
                (false, true) => p.second_only += 1,
                (false, false) => p.neither += 1,
            }
        }
        p.p_value = mcnemar_exact(p.first_only, p.second_only);
        p
    }

    /// The pairs counted.
    pub fn pairs(&self) -> usize {
        self.both + self.first_only + self.second_only + self.neither
    }

    /// Pooled over several objects (the p-value of the pooled counts).
    pub fn pooled(all: &[Paired]) -> Paired {
        let sum = |f: fn(&Paired) -> usize| all.iter().map(f).sum::<usize>();
        let (first_only, second_only) = (sum(|p| p.first_only), sum(|p| p.second_only));
        Paired {
            both: sum(|p| p.both),
            first_only,
            second_only,
            neither: sum(|p| p.neither),
            p_value: mcnemar_exact(first_only, second_only),
        }
    }
}

/// Two-sided exact McNemar test of `b` pairs won by one method against `c` won by the other:
/// under the null hypothesis each discordant pair goes either way with probability 1/2, so the
/// p-value is twice the binomial tail of the smaller count, at most 1.
pub fn mcnemar_exact(b: usize, c: usize) -> f64 {
    let n = b + c;
    let k = b.min(c);
    // Binomial(n, 1/2) probabilities in logs: 0.5^n underflows for n above about 1,070.
    let ln_half_n = n as f64 * 0.5f64.ln();
    let mut ln_choose = 0.0f64;
    let mut tail = 0.0;
    for i in 0..=k {
        if i > 0 {
            ln_choose += ((n - i + 1) as f64).ln() - (i as f64).ln();
        }
        tail += (ln_choose + ln_half_n).exp();
    }
    (2.0 * tail).min(1.0)
}

/// The Wilson score interval of `successes` out of `n` at the normal quantile `z` (1.96: 95 %):
/// unlike the normal approximation it stays inside [0, 1] and is not empty at 0 or n. `[0, 1]`
/// when `n` is 0.
pub fn wilson(successes: usize, n: usize, z: f64) -> [f64; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    let (k, n) = (successes as f64, n as f64);
    let p = k / n;
    let z2 = z * z;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = z / (1.0 + z2 / n) * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    [(centre - half).max(0.0), (centre + half).min(1.0)]
}

/// Half the width of the 95 % interval of a paired difference of shares with `first_only` and
/// `second_only` discordant pairs out of `pairs` (the normal approximation of the difference's
/// variance, (b + c - (b - c)^2 / n) / n^2).
pub fn paired_half_width(first_only: usize, second_only: usize, pairs: usize) -> f64 {
    if pairs == 0 {
        return 0.0;
    }
    let (b, c, n) = (first_only as f64, second_only as f64, pairs as f64);
    1.96 * ((b + c - (b - c).powi(2) / n).max(0.0)).sqrt() / n
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_known_intervals() {
        // 8 of 10 at 95 %: (0.4902, 0.9433), as tabulated by Newcombe (1998) and R's prop.test
        // without continuity correction.
        let [lo, hi] = wilson(8, 10, 1.96);
        assert!((lo - 0.4902).abs() < 5e-4 && (hi - 0.9433).abs() < 5e-4, "{lo} {hi}");
        // 0 of 20: (0, 0.1611).
        let [lo, hi] = wilson(0, 20, 1.96);
        assert!(lo == 0.0 && (hi - 0.1611).abs() < 5e-4, "{lo} {hi}");
        assert_eq!(wilson(3, 0, 1.96), [0.0, 1.0]);
        let [lo, hi] = wilson(50, 100, 1.96);
        assert!((lo + hi - 1.0).abs() < 1e-12, "symmetric at one half");
    }

    #[test]
    fn paired_half_width_is_zero_without_discordance_and_grows_with_it() {
        assert_eq!(paired_half_width(0, 0, 50), 0.0);
        assert_eq!(paired_half_width(3, 3, 0), 0.0);
        let small = paired_half_width(2, 1, 100);
        let large = paired_half_width(20, 10, 100);
        assert!(small > 0.0 && large > small);
        // b = 10, c = 0 of 10: every pair differs the same way, no variance left.
        assert!(paired_half_width(10, 0, 10).abs() < 1e-12);
    }

    #[test]
    fn mcnemar_matches_hand_computed_binomial_tails() {
        assert_eq!(mcnemar_exact(0, 0), 1.0);
        // 10 discordant pairs all one way: 2 * 0.5^10.
        assert!((mcnemar_exact(10, 0) - 2.0 / 1024.0).abs() < 1e-15);
        assert_eq!(mcnemar_exact(10, 0), mcnemar_exact(0, 10));
        // 2 against 8: 2 * (1 + 10 + 45) / 1024.
        assert!((mcnemar_exact(2, 8) - 112.0 / 1024.0).abs() < 1e-12);
        assert_eq!(mcnemar_exact(5, 5), 1.0);
        // Large counts stay finite and tiny where they should.
        let p = mcnemar_exact(900, 400);
        assert!(p > 0.0 && p < 1e-40, "{p}");
        assert!((mcnemar_exact(600, 600) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn pairs_are_counted_by_outcome_and_pooled() {
        let a = [true, true, false, false, true];
        let b = [true, false, true, false, false];
        let p = Paired::of(&a, &b);
        assert_eq!((p.both, p.first_only, p.second_only, p.neither), (1, 2, 1, 1));
        assert_eq!(p.pairs(), 5);
        assert!((p.p_value - 1.0).abs() < 1e-12, "2 against 1 is chance");
        let q = Paired::of(&[true; 8], &[false; 8]);
        let pooled = Paired::pooled(&[p, q]);
        assert_eq!((pooled.first_only, pooled.second_only, pooled.pairs()), (10, 1, 13));
        assert!((pooled.p_value - mcnemar_exact(10, 1)).abs() < 1e-15);
        assert!(pooled.p_value < 0.05);
    }
}
