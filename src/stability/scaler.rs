//! Standardisation to zero mean and unit deviation, fitted on training rows only.

use serde::{Deserialize, Serialize};

/// Per-feature mean and standard deviation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scaler {
    /// Mean of each feature over the training rows.
    pub mean: Vec<f64>,
    /// Standard deviation (population) of each feature; 1 where a feature is constant.
    pub std: Vec<f64>,
}

impl Scaler {
    /// Fit on rows of equal length (at least one).
    pub fn fit<'a>(rows: impl IntoIterator<Item = &'a [f64]>) -> Scaler {
        let mut n = 0usize;
        let mut sum: Vec<f64> = Vec::new();
        let mut sq: Vec<f64> = Vec::new();
        for r in rows {
            if sum.is_empty() {
                sum = vec![0.0; r.len()];
                sq = vec![0.0; r.len()];
            }
            for (i, &v) in r.iter().enumerate() {
                sum[i] += v;
                sq[i] += v * v;
            }
            n += 1;
        }
        let n = n.max(1) as f64;
        let mean: Vec<f64> = sum.iter().map(|s| s / n).collect();
        let std = sq
            .iter()
            .zip(&mean)
            .map(|(q, m)| {
                let var = (q / n - m * m).max(0.0);
                if var > 1e-24 { var.sqrt() } else { 1.0 }
            })
            .collect();
        Scaler { mean, std }
    }

    /// Standardise one row into `out`.
    pub fn transform_into(&self, row: &[f64], out: &mut Vec<f64>) {
        out.clear();
        out.extend(
            row.iter()
                .zip(self.mean.iter().zip(&self.std))
                .map(|(v, (m, s))| (v - m) / s),
        );
    }

    /// Standardise one row.
    pub fn transform(&self, row: &[f64]) -> Vec<f64> {
        let mut out = Vec::with_capacity(row.len());
        self.transform_into(row, &mut out);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standardised_training_rows_have_zero_mean_and_unit_deviation() {
        let rows = [vec![1.0, 5.0, 2.0], vec![3.0, 5.0, 4.0], vec![5.0, 5.0, 9.0]];
        let s = Scaler::fit(rows.iter().map(|r| r.as_slice()));
        assert_eq!(s.mean, vec![3.0, 5.0, 5.0]);
        assert_eq!(s.std[1], 1.0, "a constant feature is left unscaled");
        let t: Vec<Vec<f64>> = rows.iter().map(|r| s.transform(r)).collect();
        for j in [0, 2] {
            let m: f64 = t.iter().map(|r| r[j]).sum::<f64>() / 3.0;
            let v: f64 = t.iter().map(|r| r[j] * r[j]).sum::<f64>() / 3.0;
            assert!(m.abs() < 1e-12 && (v - 1.0).abs() < 1e-12);
        }
    }
}
