//! The soft-contact pressure model of one pad: a foam layer (a Winkler foundation) over the
//! taxels. The shape of the pressure patch comes from geometry — the gap between each taxel and
//! the object's surface along the pad normal, from parry ray casts against the object's
//! shapes — and its magnitude from physics: the foam indentation is the one whose total force
//! equals the normal force Rapier applies between that pad and the object.

use rapier3d::math::{Pose, Vector};

use super::layout::PadLayout;
use super::raycast::FastPart;

/// Gap (m) between each taxel and the object along the pad's outward normal: negative where
/// the object has sunk below the pad surface, `f32::INFINITY` where it is farther than `reach`.
pub fn gaps(pad: &PadLayout, x_w_pad: &Pose, parts: &[(Pose, &FastPart)], reach: f32, out: &mut Vec<f32>) {
    out.clear();
    // Rays start `reach` behind the surface so that an object already below it is found too.
    let back = reach;
    // Work in each part's frame: the pad's taxels and normal moved there once per part.
    out.resize(pad.taxels.len(), f32::INFINITY);
    for (pose, part) in parts {
        let x_part_pad = pose.inverse() * *x_w_pad;
        let n = x_part_pad.rotation * Vector::Z;
        for (t, best) in pad.taxels.iter().zip(out.iter_mut()) {
            let origin = x_part_pad.transform_point(t.center) - n * back;
            if let Some(toi) = part.cast(origin, n, back + reach) {
                *best = best.min(toi - back);
            }
        }
    }
}

/// The foam indentation `d` at which `stiffness * sum(area_i * max(0, d - gap_i)) = force`:
/// the total is piecewise linear and increasing in `d`, so the sorted gaps give it exactly.
/// `None` when no taxel is within reach (every gap infinite) or the force is not positive.
pub fn indentation(gaps: &[f32], areas: &[f32], stiffness: f32, force: f32) -> Option<f32> {
    if force <= 0.0 {
        return None;
    }
    let mut order: Vec<usize> = (0..gaps.len()).filter(|&i| gaps[i].is_finite()).collect();
    if order.is_empty() {
        return None;
    }
    order.sort_by(|&a, &b| gaps[a].total_cmp(&gaps[b]));
    let target = force / stiffness;
    let (mut sum_a, mut sum_ag) = (0.0f64, 0.0f64);
    for (k, &i) in order.iter().enumerate() {
        sum_a += areas[i] as f64;
        sum_ag += (areas[i] * gaps[i]) as f64;
        let d = ((target as f64 + sum_ag) / sum_a) as f32;
        let next = order.get(k + 1).map_or(f32::INFINITY, |&j| gaps[j]);
        if d <= next {
            return Some(d);
        }
    }
    None
}

/// Pressures (kPa) of a pad's taxels for an indentation `d`.
pub fn pressures_kpa(gaps: &[f32], d: f32, stiffness: f32, out: &mut [f32]) {
    for (p, g) in out.iter_mut().zip(gaps) {
        *p = if g.is_finite() {
            stiffness * (d - g).max(0.0) / 1000.0
        } else {
            0.0
        };
    }
}

/// Scratch space for [`pad_pressures`], reused across calls.
#[derive(Default)]
pub struct Scratch {
    gaps: Vec<f32>,
    areas: Vec<f32>,
    image: Vec<f32>,
    present: Vec<bool>,
    spread: Vec<f32>,
}

/// The true pressures (kPa) of a pad pressed with `force` (N, the solver's normal force on the
/// pad) by an object made of `parts`: the foam indentation that carries the force, over the
/// gaps found by ray casts, optionally spread by the foam kernel. All zeros when the force is
/// not positive or no taxel is within a foam thickness of the object.
#[allow(clippy::too_many_arguments)]
pub fn pad_pressures(
    pad: &PadLayout,
    x_w_pad: &Pose,
    parts: &[(Pose, &FastPart)],
    force: f32,
    thickness: f32,
    stiffness: f32,
    kernel: bool,
    scratch: &mut Scratch,
    out: &mut [f32],
) {
    out.iter_mut().for_each(|v| *v = 0.0);
    if force <= 0.0 {
        return;
    }
    gaps(pad, x_w_pad, parts, thickness, &mut scratch.gaps);
    scratch.areas.clear();
    scratch.areas.extend(pad.taxels.iter().map(|t| t.area));
    let Some(d) = indentation(&scratch.gaps, &scratch.areas, stiffness, force) else {
        return;
    };
    pressures_kpa(&scratch.gaps, d, stiffness, out);
    if kernel {
        // Foam spreads force, not pressure: taxels differ in area.
        let cells = pad.rows * pad.cols;
        scratch.image.clear();
        scratch.image.resize(cells, 0.0);
        scratch.present.clear();
        scratch.present.resize(cells, false);
        for (t, v) in pad.taxels.iter().zip(out.iter()) {
            scratch.image[t.row * pad.cols + t.col] = *v * t.area;
            scratch.present[t.row * pad.cols + t.col] = true;
        }
        spread(
            &mut scratch.image,
            &scratch.present,
            pad.rows,
            pad.cols,
            &mut scratch.spread,
        );
        for (t, v) in pad.taxels.iter().zip(out.iter_mut()) {
            *v = scratch.image[t.row * pad.cols + t.col] / t.area;
        }
    }
}

/// Spread an image over its 3x3 neighbourhood with binomial weights (1 2 1), keeping its sum:
/// weights falling off the grid or onto missing cells go back to the centre.
pub fn spread(image: &mut [f32], present: &[bool], rows: usize, cols: usize, scratch: &mut Vec<f32>) {
    scratch.clear();
    scratch.resize(image.len(), 0.0);
    const W: [f32; 3] = [0.25, 0.5, 0.25];
    for r in 0..rows {
        for c in 0..cols {
            let v = image[r * cols + c];
            if v == 0.0 {
                continue;
            }
            let mut kept = 0.0;
            for (dr, wr) in W.iter().enumerate() {
                for (dc, wc) in W.iter().enumerate() {
                    let (rr, cc) = (r as isize + dr as isize - 1, c as isize + dc as isize - 1);
                    if rr < 0 || cc < 0 || rr >= rows as isize || cc >= cols as isize {
                        continue;
                    }
                    let k = rr as usize * cols + cc as usize;
                    if (dr, dc) != (1, 1) && present[k] {
                        scratch[k] += v * wr * wc;
                        kept += wr * wc;
                    }
                }
            }
            scratch[r * cols + c] += v * (1.0 - kept);
        }
    }
    image.copy_from_slice(scratch);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn indentation_balances_the_force() {
        // Two taxels of 1 cm^2, gaps 0 and 1 mm, stiffness 1e7 Pa/m: 10 N needs
        // 1e7 * 1e-4 * (d + d - 0.001) = 10  =>  d = 5.5 mm.
        let d = indentation(&[0.0, 0.001], &[1e-4, 1e-4], 1e7, 10.0).unwrap();
        assert!((d - 0.0055).abs() < 1e-7, "{d}");
        // 0.5 N: only the first taxel is pressed, d = 0.5 mm, below the second gap.
        let d = indentation(&[0.0, 0.001], &[1e-4, 1e-4], 1e7, 0.5).unwrap();
        assert!((d - 0.0005).abs() < 1e-8, "{d}");
        assert!(indentation(&[f32::INFINITY], &[1e-4], 1e7, 1.0).is_none());
        assert!(indentation(&[0.0], &[1e-4], 1e7, 0.0).is_none());
    }

    #[test]
    fn spread_keeps_the_sum_and_widens_a_point() {
        let (rows, cols) = (3, 3);
        let mut img = vec![0.0; 9];
        img[4] = 16.0;
        let present = vec![true; 9];
        spread(&mut img, &present, rows, cols, &mut Vec::new());
        assert!((img.iter().sum::<f32>() - 16.0).abs() < 1e-5);
        assert!((img[4] - 4.0).abs() < 1e-6 && (img[1] - 2.0).abs() < 1e-6 && (img[0] - 1.0).abs() < 1e-6);
        // At a corner, what falls off the grid stays on the cell.
        let mut img = vec![0.0; 9];
        img[0] = 16.0;
        spread(&mut img, &present, rows, cols, &mut Vec::new());
        assert!((img.iter().sum::<f32>() - 16.0).abs() < 1e-5);
    }
}
