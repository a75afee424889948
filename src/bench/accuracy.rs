//! `grasplab bench accuracy`: the guard on changes to the simulation. Six reference scenes (the
//! Barrett's top, tilted, side and mixed grasps, the ARMAR-like and the parallel-jaw hands' mixed
//! grasps, all on the reference cylinder), 120 trials each from fixed seeds; every trial's
//! outcome is saved, and a saved file from another binary is compared trial by trial: the
//! held share of both, how many trials agree, and McNemar's exact test of the trials that flip.
//! A speed-up passes when no scene's flips are more than chance (p > 0.05).

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::paired::Paired;
use crate::model::scene::{GraspFamily, Scene};
use crate::sim::trial::NoObserver;
use crate::sim::{Outcome, TrialSetup, run_trial};

/// Trials per reference scene.
pub const TRIALS: usize = 120;

/// A flip count whose McNemar p-value is at or below this fails the guard.
pub const ALPHA: f64 = 0.05;

/// The reference scenes, by name: hand and grasp family on the reference cylinder, the scene's
/// defaults otherwise (guarded approach, close until stall, lift, hold), seed 1.
pub fn reference_scenes() -> Vec<(String, Scene)> {
    let cases = [
        ("barrett", GraspFamily::Top),
        ("barrett", GraspFamily::TiltedTop),
        ("barrett", GraspFamily::Side),
        ("barrett", GraspFamily::Mixed),
        ("armar", GraspFamily::Mixed),
        ("parallel-jaw", GraspFamily::Mixed),
    ];
    cases
        .iter()
        .map(|&(hand, family)| {
            let mut scene = Scene::default();
            scene.hand.name = hand.to_string();
            scene.grasp.family = family;
            scene.trials = TRIALS;
            let family = serde_json::to_value(family)
                .ok()
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap_or_default();
            (format!("{hand}/{family}"), scene)
        })
        .collect()
}

/// One scene's outcomes, trial by trial.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneOutcomes {
    /// `hand/family`.
    pub name: String,
    /// Every trial's outcome, in trial order.
    pub outcomes: Vec<Outcome>,
}

impl SceneOutcomes {
    /// Whether each trial held.
    pub fn held(&self) -> Vec<bool> {
        self.outcomes.iter().map(|&o| o == Outcome::Held).collect()
    }
}

/// What `--out` saves: the outcomes of every reference scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AccuracyFile {
    /// The GraspLab version that ran them.
    pub version: String,
    /// Per scene.
    pub scenes: Vec<SceneOutcomes>,
}

/// Run `trials` trials of `scene` (in parallel on the current rayon pool; each trial's result
/// depends on its seed alone).
pub fn outcomes(
    name: &str,
    scene: &Scene,
    hand: &crate::model::HandModel,
    objects: &[crate::model::ObjectModel],
) -> SceneOutcomes {
    let setup = TrialSetup {
        scene,
        hand,
        objects,
        record: false,
    };
    let outcomes = (0..scene.trials)
        .into_par_iter()
        .map(|i| run_trial(&setup, i, &mut NoObserver).outcome)
        .collect();
    SceneOutcomes {
        name: name.to_string(),
        outcomes,
    }
}

/// One scene compared: the baseline's and this binary's trials paired.
#[derive(Clone, Debug, PartialEq)]
pub struct Comparison {
    /// `hand/family`.
    pub name: String,
    /// Held (baseline first, this binary second), both, neither, and the McNemar test.
    pub paired: Paired,
    /// Trials whose outcome (held, dropped, no contact, diverged, invalid) is the same in both.
    pub same_outcome: usize,
}

impl Comparison {
    /// The same scene's trials paired: `before` (the baseline) against `now`.
    pub fn of(before: &SceneOutcomes, now: &SceneOutcomes) -> Comparison {
        Comparison {
            name: now.name.clone(),
            paired: Paired::of(&before.held(), &now.held()),
            same_outcome: before
                .outcomes
                .iter()
                .zip(&now.outcomes)
                .filter(|(a, b)| a == b)
                .count(),
        }
    }

    /// Whether the flips are within chance.
    pub fn passes(&self) -> bool {
        self.paired.p_value > ALPHA
    }
}

/// Compare every scene of `current` with the same scene of `baseline`; an error names a scene
/// missing from the baseline or run with another trial count.
pub fn compare(baseline: &AccuracyFile, current: &AccuracyFile) -> Result<Vec<Comparison>, String> {
    current
        .scenes
        .iter()
        .map(|now| {
            let before = baseline
                .scenes
                .iter()
                .find(|s| s.name == now.name)
                .ok_or_else(|| format!("the baseline has no scene '{}'", now.name))?;
            if before.outcomes.len() != now.outcomes.len() {
                return Err(format!(
                    "scene '{}': {} trials in the baseline, {} now",
                    now.name,
                    before.outcomes.len(),
                    now.outcomes.len()
                ));
            }
            Ok(Comparison::of(before, now))
        })
        .collect()
}

/// The agreement table.
pub fn comparison_table(rows: &[Comparison]) -> String {
    let mut out = String::new();
    outln!(
        out,
        "{:<20} {:>8} {:>8} {:>6} {:>6} {:>6} {:>7} {:>8}  verdict",
        "scene",
        "held was",
        "held now",
        "both",
        "lost",
        "won",
        "same",
        "p"
    );
    for r in rows {
        let p = &r.paired;
        let n = p.pairs();
        outln!(
            out,
            "{:<20} {:>8} {:>8} {:>6} {:>6} {:>6} {:>6.1}% {:>8.3}  {}",
            r.name,
            p.both + p.first_only,
            p.both + p.second_only,
            p.both,
            p.first_only,
            p.second_only,
            100.0 * r.same_outcome as f64 / n.max(1) as f64,
            p.p_value,
            if r.passes() { "same" } else { "CHANGED" }
        );
    }
    outln!(
        out,
        "lost: held before, not now; won: the reverse; same: trials with the same outcome; p: McNemar's exact test of lost against won (a change fails at p <= {ALPHA})"
    );
    out
}

/// A scene's held count, for the table of one run.
pub fn held_table(file: &AccuracyFile) -> String {
    let mut out = String::new();
    for s in &file.scenes {
        let held = s.held().iter().filter(|&&h| h).count();
        outln!(out, "{:<20} held {held:>4}/{}", s.name, s.outcomes.len());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(name: &str, outcomes: Vec<Outcome>) -> AccuracyFile {
        AccuracyFile {
            version: "test".into(),
            scenes: vec![SceneOutcomes {
                name: name.into(),
                outcomes,
            }],
        }
    }

    #[test]
    fn the_reference_scenes_are_six_of_120_trials() {
        let scenes = reference_scenes();
        let names: Vec<&str> = scenes.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            [
                "barrett/top",
                "barrett/tilted_top",
                "barrett/side",
                "barrett/mixed",
                "armar/mixed",
                "parallel-jaw/mixed"
            ]
        );
        assert!(scenes.iter().all(|(_, s)| s.trials == TRIALS));
    }

    #[test]
    fn flips_beyond_chance_fail_and_a_few_pass() {
        use Outcome::*;
        let before = file("s", vec![Held; 40]);
        // Two of 40 lost: chance (p = 0.5).
        let mut few = vec![Held; 40];
        few[0] = Dropped;
        few[1] = NoContact;
        let rows = compare(&before, &file("s", few)).unwrap();
        assert!(rows[0].passes(), "{rows:?}");
        assert_eq!((rows[0].paired.first_only, rows[0].same_outcome), (2, 38));
        // Ten lost, none won: p = 2^-9.
        let mut many = vec![Held; 40];
        many[..10].fill(Dropped);
        let rows = compare(&before, &file("s", many)).unwrap();
        assert!(!rows[0].passes(), "{rows:?}");
        assert!(comparison_table(&rows).contains("CHANGED"));
    }

    #[test]
    fn scenes_that_cannot_be_paired_are_an_error() {
        let before = file("a", vec![Outcome::Held; 3]);
        assert!(
            compare(&before, &file("b", vec![Outcome::Held; 3]))
                .unwrap_err()
                .contains("no scene 'b'")
        );
        assert!(
            compare(&before, &file("a", vec![Outcome::Held; 4]))
                .unwrap_err()
                .contains("3 trials")
        );
    }

    #[test]
    fn trials_are_deterministic_whatever_the_thread_count() {
        let (name, mut scene) = reference_scenes().remove(0);
        scene.trials = 4;
        let (hand, objects) = crate::model::builtin::resolve_scene(&scene).unwrap();
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let a = one.install(|| outcomes(&name, &scene, &hand, &objects));
        let b = two.install(|| outcomes(&name, &scene, &hand, &objects));
        assert_eq!(a, b);
        assert_eq!(a.outcomes.len(), 4);
    }
}
