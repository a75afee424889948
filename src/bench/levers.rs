//! `grasplab bench levers`: what each solver setting costs or saves, and what it changes. Every
//! lever is one change to the physics settings; its trials and the baseline's run in turn in one
//! process (A then B, B then A on the next trial), so a change in the machine's speed falls on
//! both; and the accuracy guard's six scenes run with it, paired trial by trial with the
//! baseline's.

use std::time::Instant;

use super::accuracy::{Comparison, SceneOutcomes, outcomes, reference_scenes};
use crate::model::scene::{PhysicsSpec, Scene};
use crate::model::{HandModel, ObjectModel};
use crate::sim::trial::NoObserver;
use crate::sim::{TrialSetup, run_trial};

/// One lever: a name and the change it makes.
pub struct Lever {
    /// What it changes, in words.
    pub name: &'static str,
    /// The change.
    pub apply: fn(&mut PhysicsSpec),
}

/// The levers measured: each changes one setting of the default physics.
pub fn levers() -> Vec<Lever> {
    vec![
        Lever {
            name: "pgs_iterations 6 -> 5",
            apply: |p| p.pgs_iterations = 5,
        },
        Lever {
            name: "pgs_iterations 6 -> 4",
            apply: |p| p.pgs_iterations = 4,
        },
        Lever {
            name: "prediction_distance 2 -> 1 mm",
            apply: |p| p.prediction_distance = 0.001,
        },
        Lever {
            name: "contact_recycle_distance 0.5 -> 1 mm",
            apply: |p| p.contact_recycle_distance = 0.001,
        },
        Lever {
            name: "friction_in_bias_pass off",
            apply: |p| p.friction_in_bias_pass = false,
        },
        Lever {
            name: "ccd on (off is the default)",
            apply: |p| p.ccd = true,
        },
        Lever {
            name: "dt 1/240 -> 1/200 s",
            apply: |p| p.dt = 1.0 / 200.0,
        },
    ]
}

/// A lever's figures: ms per reference trial without and with it (medians), the median of the
/// per-trial ratios, and the accuracy scenes compared.
pub struct LeverRow {
    /// The lever's name.
    pub name: String,
    /// Baseline ms per trial (median).
    pub base_ms: f64,
    /// With the lever (median).
    pub lever_ms: f64,
    /// Median over trials of (with / without).
    pub ratio: f64,
    /// The six accuracy scenes, baseline against the lever.
    pub accuracy: Vec<Comparison>,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() { f64::NAN } else { v[v.len() / 2] }
}

/// Time `trials` reference trials of `base` and `lever` in turn on this thread (one warm-up each).
fn paired_times(
    base: &Scene,
    lever: &Scene,
    hand: &HandModel,
    objects: &[ObjectModel],
    trials: usize,
) -> [Vec<f64>; 2] {
    let setups = [base, lever].map(|scene| TrialSetup {
        scene,
        hand,
        objects,
        record: false,
    });
    let time = |s: &TrialSetup, i: usize| {
        let t = Instant::now();
        let _ = run_trial(s, i, &mut NoObserver);
        t.elapsed().as_secs_f64() * 1e3
    };
    for s in &setups {
        let _ = time(s, 0);
    }
    let mut ms = [Vec::new(), Vec::new()];
    for i in 0..trials {
        let order = if i % 2 == 0 { [0, 1] } else { [1, 0] };
        for k in order {
            ms[k].push(time(&setups[k], i));
        }
    }
    ms
}

/// The accuracy scenes with `change` applied (the current rayon pool runs their trials).
fn accuracy_with(change: Option<fn(&mut PhysicsSpec)>) -> Result<Vec<SceneOutcomes>, String> {
    reference_scenes()
        .into_iter()
        .map(|(name, mut scene)| {
            if let Some(apply) = change {
                apply(&mut scene.physics);
            }
            let (hand, objects) = crate::model::builtin::resolve_scene(&scene).map_err(|e| e.to_string())?;
            Ok(outcomes(&name, &scene, &hand, &objects))
        })
        .collect()
}

/// Measure every lever against the default physics: timings of `trials` reference trials on one
/// thread, and the accuracy scenes on the current rayon pool.
pub fn measure(trials: usize, progress: &dyn Fn(&str)) -> Result<Vec<LeverRow>, String> {
    let base = super::physics::reference_scene();
    let (hand, objects) = crate::model::builtin::resolve_scene(&base).map_err(|e| e.to_string())?;
    progress("accuracy scenes, default physics");
    let base_outcomes = accuracy_with(None)?;
    let mut rows = Vec::new();
    for lever in levers() {
        progress(lever.name);
        let mut scene = base.clone();
        (lever.apply)(&mut scene.physics);
        let [a, b] = paired_times(&base, &scene, &hand, &objects, trials);
        let ratio = median(a.iter().zip(&b).map(|(a, b)| b / a).collect());
        let with = accuracy_with(Some(lever.apply))?;
        let accuracy = base_outcomes
            .iter()
            .zip(&with)
            .map(|(before, now)| Comparison::of(before, now))
            .collect();
        rows.push(LeverRow {
            name: lever.name.to_string(),
            base_ms: median(a),
            lever_ms: median(b),
            ratio,
            accuracy,
        });
    }
    Ok(rows)
}

/// The lever table: time ratio, and per lever the accuracy scenes' flips (lost / won) and the
/// smallest McNemar p.
pub fn lever_table(rows: &[LeverRow]) -> String {
    let mut out = String::new();
    outln!(
        out,
        "{:<38} {:>8} {:>8} {:>7}   {:>10} {:>8} {:>7}  verdict",
        "lever (one change to the default physics)",
        "ms was",
        "ms now",
        "ratio",
        "lost/won",
        "same",
        "min p"
    );
    for r in rows {
        let lost: usize = r.accuracy.iter().map(|c| c.paired.first_only).sum();
        let won: usize = r.accuracy.iter().map(|c| c.paired.second_only).sum();
        let same: usize = r.accuracy.iter().map(|c| c.same_outcome).sum();
        let n: usize = r.accuracy.iter().map(|c| c.paired.pairs()).sum();
        let worst = r
            .accuracy
            .iter()
            .min_by(|a, b| a.paired.p_value.total_cmp(&b.paired.p_value));
        let passes = r.accuracy.iter().all(Comparison::passes);
        outln!(
            out,
            "{:<38} {:>8.2} {:>8.2} {:>7.3}   {:>10} {:>7.1}% {:>7.3}  {}",
            r.name,
            r.base_ms,
            r.lever_ms,
            r.ratio,
            format!("{lost}/{won}"),
            100.0 * same as f64 / n.max(1) as f64,
            worst.map_or(1.0, |c| c.paired.p_value),
            match (passes, worst) {
                (true, _) => "same".to_string(),
                (false, Some(w)) => format!("CHANGED ({})", w.name),
                (false, None) => "CHANGED".to_string(),
            }
        );
    }
    outln!(
        out,
        "ms: reference trial (Barrett, cylinder, 600 steps), one thread, baseline and lever in turn, medians; ratio: median of per-trial ratios (below 1: faster)"
    );
    outln!(
        out,
        "lost/won, same, min p: the accuracy guard's six scenes x 120 trials with the lever against without (held lost, held won, same outcome, least McNemar p)"
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_lever_changes_one_setting_and_a_valid_one() {
        let base = PhysicsSpec::default();
        for lever in levers() {
            let mut p = base.clone();
            (lever.apply)(&mut p);
            assert_ne!(p, base, "{} changes nothing", lever.name);
            let scene = Scene {
                physics: p,
                ..Scene::default()
            };
            scene.check(std::path::Path::new(lever.name)).unwrap();
        }
    }
}
