//! `grasplab bench accuracy`: the guard on changes to the simulation. Six reference scenes (the
//! Barrett's top, tilted, side and mixed grasps, the ARMAR-like and the parallel-jaw hands' mixed
//! grasps, all on the reference cylinder), 120 trials each from fixed seeds; every trial's
//! outcome is saved, and a saved file from another binary is compared trial by trial: the
//! held share of both, how many trials agree, and McNemar's exact test of the trials that flip.
//! A speed-up passes when no scene's flips are more than chance (p > 0.05).
//!
//! The stability model's training labels are guarded too: the default training set's candidates
//! (540 grasps on the Barrett, the episodes' recipe) are labelled by both binaries and paired; a
//! change passes while at most [`LABEL_NOISE`] of them flip.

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

/// The share of the training labels that may flip between two binaries: the label noise the
/// issue 9 note measured (a last-bit change of the approach speed flips about 5 % of them).
pub const LABEL_NOISE: f64 = 0.05;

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
    /// The stability training labels (absent from files of older versions, and from runs with
    /// physics overrides, which the training set does not take).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub labels: Option<LabelOutcomes>,
}

/// The stability model's default training set labelled, candidate by candidate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LabelOutcomes {
    /// The hand.
    pub hand: String,
    /// Per candidate (object by object, then index): held after the lift, or `None` where the
    /// candidate gave no sequence.
    pub labels: Vec<Option<bool>>,
}

impl LabelOutcomes {
    /// Stable and labelled counts, in words.
    pub fn summary(&self) -> String {
        let labelled = self.labels.iter().flatten().count();
        let stable = self.labels.iter().flatten().filter(|&&l| l).count();
        format!(
            "stability labels: {stable} stable of {labelled} labelled ({} candidates)",
            self.labels.len()
        )
    }
}

/// Label the default training set of the episodes' stability model with `hand` (in parallel on
/// the current rayon pool).
pub fn labels(hand: &crate::model::HandModel) -> crate::Result<LabelOutcomes> {
    let recipe = crate::episode::training::TrainingSettings::default();
    let mut objects = crate::experience::build::resolve_objects(&recipe.objects)?;
    for o in &mut objects {
        o.friction = recipe.object_friction;
    }
    Ok(LabelOutcomes {
        hand: hand.name.clone(),
        labels: crate::episode::training::labels(hand, &objects, &recipe),
    })
}

/// The training labels compared: candidates labelled by both, paired.
#[derive(Clone, Debug, PartialEq)]
pub struct LabelComparison {
    /// Stable in both, in the baseline only, now only, in neither; McNemar's test.
    pub paired: Paired,
    /// Candidates labelled by one binary only (a start clear in one, a blow-up in the other).
    pub one_sided: usize,
}

impl LabelComparison {
    /// Share of the paired labels that flipped.
    pub fn flip_share(&self) -> f64 {
        let p = &self.paired;
        (p.first_only + p.second_only) as f64 / p.pairs().max(1) as f64
    }

    /// Whether the flips stay within the label noise.
    pub fn passes(&self) -> bool {
        self.flip_share() <= LABEL_NOISE
    }

    /// One line for the agreement table.
    pub fn line(&self) -> String {
        let p = &self.paired;
        format!(
            "{} ({} of {} labels flipped, {:.1} %; at most {:.0} % pass; {} labelled by one side only)",
            table_row("stability labels", p, 1.0 - self.flip_share(), self.passes()),
            p.first_only + p.second_only,
            p.pairs(),
            100.0 * self.flip_share(),
            100.0 * LABEL_NOISE,
            self.one_sided
        )
    }
}

/// Pair the labels of `now` with the `baseline`'s: an error when they are of another hand or
/// another number of candidates.
pub fn compare_labels(baseline: &LabelOutcomes, now: &LabelOutcomes) -> Result<LabelComparison, String> {
    if baseline.hand != now.hand || baseline.labels.len() != now.labels.len() {
        return Err(format!(
            "stability labels: {} candidates of '{}' in the baseline, {} of '{}' now",
            baseline.labels.len(),
            baseline.hand,
            now.labels.len(),
            now.hand
        ));
    }
    let (mut a, mut b, mut one_sided) = (Vec::new(), Vec::new(), 0);
    for (x, y) in baseline.labels.iter().zip(&now.labels) {
        match (x, y) {
            (Some(x), Some(y)) => {
                a.push(*x);
                b.push(*y);
            }
            (None, None) => {}
            _ => one_sided += 1,
        }
    }
    Ok(LabelComparison {
        paired: Paired::of(&a, &b),
        one_sided,
    })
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

/// One row of the agreement table: held before and now, both, lost, won, the share `same`
/// (0 to 1), McNemar's p and the verdict.
fn table_row(name: &str, p: &Paired, same: f64, passes: bool) -> String {
    format!(
        "{:<20} {:>8} {:>8} {:>6} {:>6} {:>6} {:>6.1}% {:>8.3}  {}",
        name,
        p.both + p.first_only,
        p.both + p.second_only,
        p.both,
        p.first_only,
        p.second_only,
        100.0 * same,
        p.p_value,
        if passes { "same" } else { "CHANGED" }
    )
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
        let same = r.same_outcome as f64 / r.paired.pairs().max(1) as f64;
        outln!(out, "{}", table_row(&r.name, &r.paired, same, r.passes()));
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
            labels: None,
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

    fn labelled(labels: Vec<Option<bool>>) -> LabelOutcomes {
        LabelOutcomes {
            hand: "barrett".into(),
            labels,
        }
    }

    #[test]
    fn labels_flipping_within_the_label_noise_pass_and_beyond_it_fail() {
        let before = labelled([vec![Some(true); 50], vec![Some(false); 50]].concat());
        // Five of 100 flip: 5 %, the noise itself.
        let mut few = before.labels.clone();
        few[..3].fill(Some(false));
        few[50..52].fill(Some(true));
        let c = compare_labels(&before, &labelled(few.clone())).unwrap();
        assert_eq!((c.paired.first_only, c.paired.second_only, c.one_sided), (3, 2, 0));
        assert!(c.passes(), "{}", c.line());
        // A candidate labelled by one side only is left out of the pairs.
        few[99] = None;
        let c = compare_labels(&before, &labelled(few)).unwrap();
        assert_eq!((c.paired.pairs(), c.one_sided), (99, 1));
        assert!((c.flip_share() - 5.0 / 99.0).abs() < 1e-12);
        // Six of 100: beyond the noise.
        let mut many = before.labels.clone();
        many[..6].fill(Some(false));
        let c = compare_labels(&before, &labelled(many)).unwrap();
        assert!(!c.passes() && c.line().contains("CHANGED"), "{}", c.line());
        // Eight of 100 flip, four each way: chance to McNemar, yet beyond the label noise.
        let mut balanced = before.labels.clone();
        balanced[..4].fill(Some(false));
        balanced[50..54].fill(Some(true));
        let c = compare_labels(&before, &labelled(balanced)).unwrap();
        assert!(c.paired.p_value > ALPHA && !c.passes(), "{}", c.line());
        assert!(compare_labels(&before, &labelled(vec![Some(true); 3])).is_err());
    }

    #[test]
    fn old_files_without_labels_still_read() {
        let text = r#"{"version": "0.1.0", "scenes": [{"name": "s", "outcomes": ["held"]}]}"#;
        let f: AccuracyFile = serde_json::from_str(text).unwrap();
        assert_eq!(f.labels, None);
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
