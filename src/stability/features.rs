//! The features of one sample: the six raw image moments up to order two of every pad, then
//! the angle of every joint that is not a mimic follower (ARMAR-like hand: 6 x 6 + 8 = 44).

use serde::{Deserialize, Serialize};

use crate::model::HandModel;
use crate::tactile::TactileFrame;

/// Moment names, in the order [`crate::tactile::sensor::moments`] computes them.
pub const MOMENTS: [&str; 6] = ["m00", "m10", "m01", "m20", "m11", "m02"];

/// How each pad's six moments enter the classifier.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Moments {
    /// The raw moments m00, m10, m01, m20, m11, m02, as the paper uses them.
    #[default]
    Raw,
    /// Beyond the paper: ln(1 + m00), the pressure centroid (m10/m00, m01/m00) and the central
    /// second moments over m00 (the patch's spread and orientation), 0 for an untouched pad. The
    /// raw moments mix the patch's size, place and shape with its pressure; these separate them.
    Normalised,
}

impl Moments {
    /// Rewrite the moment columns of a feature row in place: every `<pad>_m00` column and the five
    /// after it.
    pub fn apply(self, m00_columns: &[usize], row: &mut [f64]) {
        if self == Moments::Raw {
            return;
        }
        for &c in m00_columns {
            let Some(m) = row.get_mut(c..c + 6) else {
                continue; // not a full block of six (the model check refuses such layouts)
            };
            let m00 = m[0];
            if m00 > 0.0 {
                let (x, y) = (m[1] / m00, m[2] / m00);
                let out = [
                    m00.ln_1p(),
                    x,
                    y,
                    m[3] / m00 - x * x,
                    m[4] / m00 - x * y,
                    m[5] / m00 - y * y,
                ];
                m.copy_from_slice(&out);
            } else {
                m.copy_from_slice(&[0.0; 6]);
            }
        }
    }
}

/// Columns of the joint angles (`q_*`).
pub fn joint_columns(features: &[String]) -> Vec<usize> {
    (0..features.len()).filter(|&i| features[i].starts_with("q_")).collect()
}

/// Beyond the paper: append to every row of one sequence the change of each joint column over
/// the last `lag` samples (over the samples so far for the first `lag`; 0 at the first). The
/// SVM sees one sample at a time: a finger still closing and one the object has stopped look
/// alike in angles and pressure alone. Appended in the order of `joint_cols`.
pub fn append_joint_changes(rows: &mut [Vec<f64>], joint_cols: &[usize], lag: usize) {
    for t in (0..rows.len()).rev() {
        // Backwards, so the rows looked back at still have their original length (the joint
        // columns themselves never change).
        let back = t.saturating_sub(lag);
        let changes: Vec<f64> = joint_cols.iter().map(|&c| rows[t][c] - rows[back][c]).collect();
        rows[t].extend(changes);
    }
}

/// Which values make a feature vector, and their names in column order.
#[derive(Clone, Debug, PartialEq)]
pub struct FeatureLayout {
    /// Column names: `<pad>_m00` .. `<pad>_m02` per pad, then `q_<joint>`.
    pub names: Vec<String>,
    /// Number of pads.
    pub pads: usize,
    /// Joint indices (into the frame's joint positions) of the joint columns.
    pub joints: Vec<usize>,
}

impl FeatureLayout {
    /// The layout of a hand: every pad of its profile, every joint that is not a mimic follower.
    pub fn for_hand(hand: &HandModel) -> FeatureLayout {
        let mut names = Vec::new();
        for pad in &hand.pads {
            for m in MOMENTS {
                names.push(format!("{}_{m}", pad.name));
            }
        }
        let joints: Vec<usize> = (0..hand.joints.len())
            .filter(|&j| hand.joints[j].mimic.is_none())
            .collect();
        names.extend(joints.iter().map(|&j| format!("q_{}", hand.joints[j].name)));
        FeatureLayout {
            names,
            pads: hand.pads.len(),
            joints,
        }
    }

    /// Number of features.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Whether the layout has no features.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// The features of one tactile frame, into `out` (cleared first).
    pub fn extract(&self, frame: &TactileFrame, out: &mut Vec<f64>) {
        out.clear();
        for p in 0..self.pads {
            let m = frame.moments.get(p).copied().unwrap_or([0.0; 6]);
            out.extend(m.iter().map(|&v| v as f64));
        }
        out.extend(
            self.joints
                .iter()
                .map(|&j| frame.joints.get(j).copied().unwrap_or(0.0) as f64),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::builtin::builtin_hand;

    #[test]
    fn the_armar_hand_has_the_papers_44_features() {
        let hand = builtin_hand("armar").unwrap();
        let layout = FeatureLayout::for_hand(&hand);
        assert_eq!(layout.pads, 6);
        assert_eq!(layout.joints.len(), 8);
        assert_eq!(layout.len(), 44);
        assert!(layout.names[0].ends_with("_m00") && layout.names[43].starts_with("q_"));
        let frame = TactileFrame {
            moments: (0..6).map(|p| [p as f32, 1.0, 2.0, 3.0, 4.0, 5.0]).collect(),
            joints: (0..hand.joints.len()).map(|j| j as f32 / 10.0).collect(),
            ..TactileFrame::default()
        };
        let mut f = Vec::new();
        layout.extract(&frame, &mut f);
        assert_eq!(f.len(), 44);
        assert_eq!(f[6], 1.0, "pad 1's m00");
        assert_eq!(f[36], layout.joints[0] as f64 / 10.0);
    }

    #[test]
    fn joint_changes_look_back_lag_samples_and_to_the_first_before_that() {
        let names: Vec<String> = ["a_m00", "q_x", "b", "q_y"].iter().map(|s| s.to_string()).collect();
        let cols = joint_columns(&names);
        assert_eq!(cols, vec![1, 3]);
        let mut rows: Vec<Vec<f64>> = (0..5).map(|t| vec![9.0, t as f64, 7.0, (t * t) as f64]).collect();
        append_joint_changes(&mut rows, &cols, 2);
        let got: Vec<&[f64]> = rows.iter().map(|r| &r[4..]).collect();
        let want: [&[f64]; 5] = [&[0.0, 0.0], &[1.0, 1.0], &[2.0, 4.0], &[2.0, 8.0], &[2.0, 12.0]];
        assert_eq!(got, want);
        assert_eq!(&rows[3][..4], &[9.0, 3.0, 7.0, 9.0], "the features themselves are kept");
    }

    #[test]
    fn normalised_moments_separate_size_place_and_shape() {
        // Two cells of 2 kPa at (x, y) = (1, 0) and (3, 0): m00 4, m10 8, m01 0, m20 20, m11 0, m02 0.
        let mut row = vec![4.0, 8.0, 0.0, 20.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.7];
        Moments::Normalised.apply(&[0, 6], &mut row);
        let want = [5f64.ln(), 2.0, 0.0, 1.0, 0.0, 0.0];
        for (a, b) in row[..6].iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{row:?}");
        }
        assert_eq!(
            &row[6..],
            &[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.7],
            "untouched pad and joints"
        );
    }
}
