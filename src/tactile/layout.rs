//! Taxel layouts: every taxel of every pad with its centre, outward normal and area, and the
//! address of each pad's slice in the flat taxel array.

use rapier3d::math::{Pose, Vector};

use crate::model::HandModel;

/// One taxel, in its pad's frame (z: the outward normal; x: along the rows; y: across).
#[derive(Clone, Copy, Debug)]
pub struct Taxel {
    /// Centre on the pad surface, pad frame.
    pub center: Vector,
    /// Area, m^2.
    pub area: f32,
    /// Grid row.
    pub row: usize,
    /// Grid column.
    pub col: usize,
}

/// One pad: where it is and its taxels.
#[derive(Clone, Debug)]
pub struct PadLayout {
    /// Name from the profile.
    pub name: String,
    /// Hand body it sits on.
    pub body: usize,
    /// Pad frame in the body frame.
    pub x_bp: Pose,
    /// Grid rows.
    pub rows: usize,
    /// Grid columns.
    pub cols: usize,
    /// First index of this pad in the flat taxel array.
    pub address: usize,
    /// Taxels, in row-major order.
    pub taxels: Vec<Taxel>,
    /// Half extents of the taxel grid (x, y) in the pad frame, m.
    pub half_extent: [f32; 2],
}

impl PadLayout {
    /// Number of taxels.
    pub fn size(&self) -> usize {
        self.taxels.len()
    }

    /// Distance of a pad-frame point outside the grid's rectangle (0 inside).
    pub fn outside_distance(&self, p: Vector) -> f32 {
        let dx = (p.x.abs() - self.half_extent[0]).max(0.0);
        let dy = (p.y.abs() - self.half_extent[1]).max(0.0);
        (dx * dx + dy * dy).sqrt()
    }
}

/// Every pad of a hand.
#[derive(Clone, Debug)]
pub struct SkinLayout {
    /// Pads in profile order.
    pub pads: Vec<PadLayout>,
    /// Total taxels.
    pub taxel_count: usize,
}

impl SkinLayout {
    /// Lay out the pads of a hand's profile.
    pub fn new(hand: &HandModel) -> Self {
        let mut pads = Vec::new();
        let mut address = 0;
        for p in &hand.pads {
            // Rows sit edge to edge along x, centred on the pad origin.
            let gap = (p.pitch[0] - p.taxel_size[0]).max(0.0);
            let total: f32 = p.row_sizes.iter().sum::<f32>() + gap * (p.rows.saturating_sub(1)) as f32;
            let mut taxels = Vec::new();
            let mut x0 = -total / 2.0;
            for (row, (&cells, &len)) in p.row_cells.iter().zip(&p.row_sizes).enumerate() {
                let x = x0 + len / 2.0;
                // Cells are centred across the row.
                let first = (p.cols - cells) / 2;
                for c in 0..cells {
                    let col = first + c;
                    let y = (col as f32 - (p.cols as f32 - 1.0) / 2.0) * p.pitch[1];
                    taxels.push(Taxel {
                        center: Vector::new(x, y, 0.0),
                        area: len * p.taxel_size[1],
                        row,
                        col,
                    });
                }
                x0 += len + gap;
            }
            let half_y = ((p.cols as f32 - 1.0) * p.pitch[1] + p.taxel_size[1]) / 2.0;
            let size = taxels.len();
            pads.push(PadLayout {
                name: p.name.clone(),
                body: p.body,
                x_bp: p.x_bp,
                rows: p.rows,
                cols: p.cols,
                address,
                taxels,
                half_extent: [total / 2.0, half_y],
            });
            address += size;
        }
        SkinLayout {
            pads,
            taxel_count: address,
        }
    }

    /// The pad a contact of hand body `body` at `point` presses on: the nearest of the body's
    /// pads whose grid the point lies on or within a foam `thickness` of (and within two of its
    /// surface); `None` when it misses them all. `pad_pose` gives each pad's frame in the frame
    /// of `point`. The simulation's skin and the kinematic closing share this rule.
    pub fn pressed_pad(
        &self,
        body: usize,
        point: Vector,
        thickness: f32,
        pad_pose: impl Fn(usize) -> Pose,
    ) -> Option<usize> {
        let mut best: Option<(usize, f32)> = None;
        for (pi, pad) in self.pads.iter().enumerate() {
            if pad.body != body {
                continue;
            }
            let local = pad_pose(pi).inverse_transform_point(point);
            let off = pad.outside_distance(local);
            if local.z.abs() <= 2.0 * thickness && off <= thickness && best.is_none_or(|(_, d)| off < d) {
                best = Some((pi, off));
            }
        }
        best.map(|(pi, _)| pi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::builtin::builtin_hand;

    #[test]
    fn a_contact_presses_the_pad_it_lies_on_or_within_a_foam_thickness_of() {
        let skin = SkinLayout::new(&builtin_hand("barrett").unwrap());
        let palm = &skin.pads[0];
        let pose = |_: usize| Pose::IDENTITY;
        let t = 0.004;
        let edge = palm.half_extent[0];
        assert_eq!(
            skin.pressed_pad(palm.body, Vector::new(0.0, 0.0, 0.001), t, pose),
            Some(0)
        );
        assert_eq!(
            skin.pressed_pad(palm.body, Vector::new(edge + 0.003, 0.0, 0.0), t, pose),
            Some(0)
        );
        assert_eq!(
            skin.pressed_pad(palm.body, Vector::new(edge + 0.005, 0.0, 0.0), t, pose),
            None,
            "beside the grid"
        );
        assert_eq!(
            skin.pressed_pad(palm.body, Vector::new(0.0, 0.0, 0.009), t, pose),
            None,
            "off the surface"
        );
        let other = skin.pads.iter().map(|p| p.body).find(|&b| b != palm.body).unwrap();
        let on_other = skin.pressed_pad(other, Vector::new(0.0, 0.0, 0.0), t, pose);
        assert!(
            on_other.is_some_and(|pi| skin.pads[pi].body == other),
            "a body presses only its own pads"
        );
    }

    #[test]
    fn barrett_pads_have_24_taxels_each_and_contiguous_addresses() {
        let skin = SkinLayout::new(&builtin_hand("barrett").unwrap());
        assert_eq!(skin.taxel_count, 96);
        let mut next = 0;
        for pad in &skin.pads {
            assert_eq!(pad.size(), 24, "{}", pad.name);
            assert_eq!(pad.address, next);
            next += pad.size();
        }
        // The palm's rows of 5/7/7/5 cells, 10 mm cells on an 11 mm pitch, centred.
        let palm = &skin.pads[0];
        let row0: Vec<&Taxel> = palm.taxels.iter().filter(|t| t.row == 0).collect();
        assert_eq!(row0.len(), 5);
        assert_eq!(row0[0].col, 1);
        assert!((row0[0].area - 1e-4).abs() < 1e-9);
        let ys: Vec<f32> = palm.taxels.iter().filter(|t| t.row == 1).map(|t| t.center.y).collect();
        assert!((ys[0] + 0.033).abs() < 1e-6 && (ys[6] - 0.033).abs() < 1e-6);
        // Fingertip rows shrink toward the tip: the last row is the shortest.
        let tip = &skin.pads[1];
        let first = tip.taxels.iter().find(|t| t.row == 0).unwrap().area;
        let last = tip.taxels.iter().find(|t| t.row == 7).unwrap().area;
        assert!(last < first / 2.0);
    }
}
