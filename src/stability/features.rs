//! The features of one sample: the six raw image moments up to order two of every pad, then
//! the angle of every joint that is not a mimic follower (ARMAR-like hand: 6 x 6 + 8 = 44).

use crate::model::HandModel;
use crate::tactile::TactileFrame;

/// Moment names, in the order [`crate::tactile::sensor::moments`] computes them.
pub const MOMENTS: [&str; 6] = ["m00", "m10", "m01", "m20", "m11", "m02"];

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
}
