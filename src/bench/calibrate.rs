//! Calibrating the pose-uncertainty protocol on the baseline alone: method (a), no adjustment,
//! at each sigma of a sweep; the sigma where its mean success over the objects is closest to
//! one half becomes the protocol's default. The methods are compared only once it is fixed, so
//! the protocol's difficulty never depends on what they score.

use serde::{Deserialize, Serialize};

use super::episodes::{Bench, summarise, units};
use super::paired::wilson;
use super::protocol::YAW_PER_SHIFT;
use crate::episode::Method;

/// The sigmas swept, m (the yaw sigma follows at [`YAW_PER_SHIFT`]).
pub const CALIBRATION_SIGMAS: [f32; 6] = [0.0, 0.005, 0.01, 0.015, 0.02, 0.03];

/// The success of (a) the calibration aims at.
pub const CALIBRATION_TARGET: f64 = 0.5;

/// (a)'s success at one sigma.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CalibrationPoint {
    /// Shift sigma, m.
    pub sigma_xy: f32,
    /// Yaw sigma, rad.
    pub sigma_yaw: f32,
    /// Success per object, in the settings' order: (object, share, episodes with a start).
    pub per_object: Vec<(String, f64, usize)>,
    /// Mean of the objects' shares.
    pub mean: f64,
    /// Wilson 95 % interval of the pooled share (every object's episodes together).
    pub pooled_interval: [f64; 2],
}

/// Run method (a) of `bench` at each of `sigmas` (its other settings as they are); `tick` after
/// each episode.
pub fn calibrate(bench: &mut Bench, sigmas: &[f32], tick: &(dyn Fn() + Sync)) -> Vec<CalibrationPoint> {
    bench.settings.methods = vec![Method::None];
    let mut out = Vec::new();
    for &sigma in sigmas {
        bench.settings.protocol.sigma_xy = sigma;
        bench.settings.protocol.sigma_yaw = sigma * YAW_PER_SHIFT;
        let todo = units(&bench.settings);
        let episodes = bench.run_all(&todo, tick);
        let summary = summarise(&bench.settings, &episodes);
        let per_object: Vec<(String, f64, usize)> = summary
            .objects
            .iter()
            .map(|o| {
                let m = &o.methods[0];
                (o.object.clone(), m.success[0], m.episodes)
            })
            .collect();
        let held: usize = episodes.iter().filter(|e| e.held_after.is_some()).count();
        let valid: usize = episodes.iter().filter(|e| e.valid()).count();
        out.push(CalibrationPoint {
            sigma_xy: sigma,
            sigma_yaw: sigma * YAW_PER_SHIFT,
            mean: per_object.iter().map(|p| p.1).sum::<f64>() / per_object.len().max(1) as f64,
            pooled_interval: wilson(held, valid, 1.96),
            per_object,
        });
    }
    out
}

/// The point whose mean success is closest to [`CALIBRATION_TARGET`] (the smaller sigma on a
/// tie); `None` for no points.
pub fn pick(points: &[CalibrationPoint]) -> Option<usize> {
    let gap = |p: &CalibrationPoint| (p.mean - CALIBRATION_TARGET).abs();
    (0..points.len()).min_by(|&a, &b| gap(&points[a]).total_cmp(&gap(&points[b])).then(a.cmp(&b)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(sigma: f32, mean: f64) -> CalibrationPoint {
        CalibrationPoint {
            sigma_xy: sigma,
            sigma_yaw: 0.0,
            per_object: Vec::new(),
            mean,
            pooled_interval: [0.0, 1.0],
        }
    }

    #[test]
    fn picks_the_sigma_closest_to_one_half() {
        let pts = [point(0.0, 0.8), point(0.01, 0.62), point(0.02, 0.45), point(0.03, 0.3)];
        assert_eq!(pick(&pts), Some(2));
        let tie = [point(0.0, 0.75), point(0.01, 0.25)];
        assert_eq!(pick(&tie), Some(0), "the smaller sigma on a tie");
        assert_eq!(pick(&[]), None);
    }
}
