//! Training and evaluation as in the paper: SVMs trained on the last sample of each sequence;
//! k-fold cross-validation by sequence (stratified, seeded), the scaler fitted on the training
//! folds only; last-sample confusion (Table I), whole-sequence classification through a filter
//! (Tables II-IV) with the decision time of stable grasps, and grid searches of C, gamma and of
//! the filter settings.

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;

use super::dataset::Dataset;
use super::filter::{Filter, FilterSettings, decide};
use super::forest::{ExtraTrees, ForestParams};
pub use super::model::TrainOn;
use super::model::{FORMAT, StabilityModel, contact_columns, touching};
use super::scaler::Scaler;
use super::svm::RbfSvm;

/// A confusion matrix: rows true stable / unstable, columns predicted stable / unstable.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Confusion {
    /// Stable, predicted stable.
    pub stable_stable: usize,
    /// Stable, predicted unstable.
    pub stable_unstable: usize,
    /// Unstable, predicted stable.
    pub unstable_stable: usize,
    /// Unstable, predicted unstable.
    pub unstable_unstable: usize,
}

impl std::ops::AddAssign for Confusion {
    fn add_assign(&mut self, other: Confusion) {
        self.stable_stable += other.stable_stable;
        self.stable_unstable += other.stable_unstable;
        self.unstable_stable += other.unstable_stable;
        self.unstable_unstable += other.unstable_unstable;
    }
}

impl Confusion {
    /// Count one case.
    pub fn add(&mut self, truth: bool, predicted: bool) {
        match (truth, predicted) {
            (true, true) => self.stable_stable += 1,
            (true, false) => self.stable_unstable += 1,
            (false, true) => self.unstable_stable += 1,
            (false, false) => self.unstable_unstable += 1,
        }
    }

    /// Row-normalised rates: [[stable->stable, stable->unstable], [unstable->stable, unstable->unstable]].
    pub fn rates(&self) -> [[f64; 2]; 2] {
        let r = |a: usize, b: usize| {
            let n = (a + b).max(1) as f64;
            [a as f64 / n, b as f64 / n]
        };
        [
            r(self.stable_stable, self.stable_unstable),
            r(self.unstable_stable, self.unstable_unstable),
        ]
    }

    /// Mean of the two per-class accuracies.
    pub fn balanced_accuracy(&self) -> f64 {
        let r = self.rates();
        (r[0][0] + r[1][1]) / 2.0
    }
}

/// Fold of each sequence for stratified k-fold cross-validation: stable and unstable sequences
/// are each shuffled (seeded) and dealt round the folds.
pub fn folds(labels: &[bool], k: usize, seed: u64) -> Vec<usize> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut fold = vec![0; labels.len()];
    for class in [true, false] {
        let mut idx: Vec<usize> = (0..labels.len()).filter(|&i| labels[i] == class).collect();
        idx.shuffle(&mut rng);
        for (j, i) in idx.into_iter().enumerate() {
            fold[i] = j % k.max(1);
        }
    }
    fold
}

/// `eval`'s stride when it trains along the close (`train --train-on every`'s default too).
pub const EVAL_STRIDE: usize = 20;

/// `eval`'s look-back of the joint changes (screened on D1 and D2 out of fold: 5, 10 and 20
/// samples; 5 scored best).
pub const EVAL_JOINT_LAG: usize = 5;

/// `eval`'s extra-trees forest (beyond the paper): 100 trees of at least five rows a leaf, the
/// square root of the feature count tried at each node. Screened on D1 and D2 out of fold (fold
/// seeds 1-4) with 50-300 trees and 1-5 rows a leaf: every forest of 100 trees or more scored
/// 0.856-0.912 on average; this one is among the best and costs a third of 300 trees'.
pub const EVAL_FOREST: ForestParams = ForestParams {
    trees: 100,
    min_leaf: 5,
    features_per_split: 0,
    seed: 1,
};

/// Scaler and SVM trained on the last samples of the sequences `train` (the scaler sees only
/// those rows).
pub fn fit(ds: &Dataset, train: &[usize], c: f64, gamma: f64) -> Result<(Scaler, RbfSvm), String> {
    fit_on(ds, train, c, gamma, TrainOn::Last)
}

/// Scaler and SVM trained on the samples `on` picks from the sequences `train` (the scaler sees
/// only those rows).
pub fn fit_on(ds: &Dataset, train: &[usize], c: f64, gamma: f64, on: TrainOn) -> Result<(Scaler, RbfSvm), String> {
    let (scaler, rows, labels) = standardised_samples(ds, train, on);
    let svm = RbfSvm::train(&rows, &labels, c, gamma)?;
    Ok((scaler, svm))
}

/// The samples `on` picks from the sequences `train`, standardised by a scaler fitted on them
/// alone, with their sequences' labels.
fn standardised_samples(ds: &Dataset, train: &[usize], on: TrainOn) -> (Scaler, Vec<Vec<f64>>, Vec<bool>) {
    let cols = contact_columns(&ds.features);
    let picked: Vec<(&[f64], bool)> = train
        .iter()
        .flat_map(|&i| {
            let s = &ds.sequences[i];
            on.steps(&s.rows, &cols)
                .into_iter()
                .map(move |k| (s.rows[k].as_slice(), s.label))
        })
        .collect();
    let scaler = Scaler::fit(picked.iter().map(|&(r, _)| r));
    let rows: Vec<Vec<f64>> = picked.iter().map(|&(r, _)| scaler.transform(r)).collect();
    let labels: Vec<bool> = picked.iter().map(|&(_, l)| l).collect();
    (scaler, rows, labels)
}

/// The k-fold loop both classifiers share: for each fold `f`, `classify(f, train, test)` fits on
/// the other folds' sequences `train` and returns the classes of the held-out sequences `test`,
/// in that order; they are put back in sequence order.
fn by_fold(
    ds: &Dataset,
    k: usize,
    seed: u64,
    classify: impl Fn(usize, &[usize], &[usize]) -> Result<Vec<Vec<bool>>, String>,
) -> Result<Vec<Vec<bool>>, String> {
    let labels: Vec<bool> = ds.sequences.iter().map(|s| s.label).collect();
    let fold = folds(&labels, k, seed);
    let mut classes = vec![Vec::new(); ds.sequences.len()];
    for f in 0..k {
        let train: Vec<usize> = (0..labels.len()).filter(|&i| fold[i] != f).collect();
        let test: Vec<usize> = (0..labels.len()).filter(|&i| fold[i] == f).collect();
        if test.is_empty() {
            continue;
        }
        let got = classify(f, &train, &test).map_err(|e| format!("fold {f}: {e}"))?;
        for (&i, c) in test.iter().zip(got) {
            classes[i] = c;
        }
    }
    Ok(classes)
}

/// The classes of every step of every sequence, each from the model of the fold that held the
/// sequence out (`whole`: every step; otherwise only the last).
pub fn cross_validated_classes(
    ds: &Dataset,
    k: usize,
    c: f64,
    gamma: f64,
    seed: u64,
    whole: bool,
) -> Result<Vec<Vec<bool>>, String> {
    cross_validated_classes_on(ds, k, c, gamma, seed, whole, TrainOn::Last)
}

/// [`cross_validated_classes`] with the SVMs trained on the samples `on` picks.
pub fn cross_validated_classes_on(
    ds: &Dataset,
    k: usize,
    c: f64,
    gamma: f64,
    seed: u64,
    whole: bool,
    on: TrainOn,
) -> Result<Vec<Vec<bool>>, String> {
    by_fold(ds, k, seed, |_, train, test| {
        let (scaler, svm) = fit_on(ds, train, c, gamma, on)?;
        let mut x = Vec::new();
        Ok(test
            .iter()
            .map(|&i| {
                let s = &ds.sequences[i];
                let rows: &[Vec<f64>] = if whole { &s.rows } else { &s.rows[s.rows.len() - 1..] };
                rows.iter()
                    .map(|r| {
                        scaler.transform_into(r, &mut x);
                        svm.predict(&x)
                    })
                    .collect()
            })
            .collect())
    })
}

/// Beyond the paper: scaler and extra-trees forest grown on the samples `on` picks from the
/// sequences `train` (the scaler sees only those rows). Trees do not need standardised inputs,
/// but a model standardises for either classifier, and so the forest grows on what it will see.
pub fn fit_forest_on(
    ds: &Dataset,
    train: &[usize],
    params: ForestParams,
    on: TrainOn,
) -> Result<(Scaler, ExtraTrees), String> {
    let (scaler, rows, labels) = standardised_samples(ds, train, on);
    Ok((scaler, ExtraTrees::train(&rows, &labels, params)?))
}

/// The forest's class of every step of the sequences `which` of `ds`, in that order.
fn forest_classes_of(scaler: &Scaler, forest: &ExtraTrees, ds: &Dataset, which: &[usize]) -> Vec<Vec<bool>> {
    which
        .par_iter()
        .map(|&i| {
            let mut x = Vec::new();
            ds.sequences[i]
                .rows
                .iter()
                .map(|r| {
                    scaler.transform_into(r, &mut x);
                    forest.predict(&x)
                })
                .collect()
        })
        .collect()
}

/// [`cross_validated_classes_on`] with extra-trees forests in place of SVMs, every step of
/// every sequence. Fold `f`'s forest draws from its own seed, derived from `params.seed`.
pub fn cross_validated_forest_classes(
    ds: &Dataset,
    k: usize,
    seed: u64,
    params: ForestParams,
    on: TrainOn,
) -> Result<Vec<Vec<bool>>, String> {
    by_fold(ds, k, seed, |f, train, test| {
        let p = ForestParams {
            seed: params.seed ^ (f as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15),
            ..params
        };
        let (scaler, forest) = fit_forest_on(ds, train, p, on)?;
        Ok(forest_classes_of(&scaler, &forest, ds, test))
    })
}

/// The classes with the contact gate applied: a sample without pressure on any pad is unstable.
pub fn gated(ds: &Dataset, classes: &[Vec<bool>]) -> Vec<Vec<bool>> {
    let cols = contact_columns(&ds.features);
    ds.sequences
        .iter()
        .zip(classes)
        .map(|(s, c)| {
            let first = s.rows.len() - c.len();
            c.iter()
                .zip(&s.rows[first..])
                .map(|(&k, r)| k && touching(&cols, r))
                .collect()
        })
        .collect()
}

/// Last-sample confusion from per-sequence classes.
pub fn last_sample_confusion(ds: &Dataset, classes: &[Vec<bool>]) -> Confusion {
    let mut m = Confusion::default();
    for (s, c) in ds.sequences.iter().zip(classes) {
        m.add(s.label, c.last().copied().unwrap_or(false));
    }
    m
}

/// Whole-sequence classification through a filter: a sequence is predicted stable when the
/// filtered output crosses the threshold at any step.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct SequenceResult {
    /// The filter.
    pub filter: FilterSettings,
    /// Confusion over sequences.
    pub confusion: Confusion,
    /// Mean decision step of the stable sequences predicted stable, as a fraction of the sequence.
    pub decision_fraction: f64,
}

/// Classify whole sequences from their per-step classes.
pub fn classify_sequences(ds: &Dataset, classes: &[Vec<bool>], filter: FilterSettings) -> SequenceResult {
    let decided: Vec<Option<usize>> = classes.iter().map(|c| decide(filter, c.iter().copied())).collect();
    tally(ds, classes, &decided, 0..ds.sequences.len(), filter)
}

/// The whole-sequence result over the sequences `which`, from each sequence's decision step
/// (`decided`, `None`: never declared stable).
fn tally(
    ds: &Dataset,
    classes: &[Vec<bool>],
    decided: &[Option<usize>],
    which: impl IntoIterator<Item = usize>,
    filter: FilterSettings,
) -> SequenceResult {
    let mut m = Confusion::default();
    let (mut sum, mut n) = (0.0, 0usize);
    for i in which {
        let (label, at) = (ds.sequences[i].label, decided[i]);
        m.add(label, at.is_some());
        if let (true, Some(k)) = (label, at) {
            sum += (k + 1) as f64 / classes[i].len().max(1) as f64;
            n += 1;
        }
    }
    SequenceResult {
        filter,
        confusion: m,
        decision_fraction: if n == 0 { 0.0 } else { sum / n as f64 },
    }
}

/// C and gamma (scikit-learn's convention) by k-fold cross-validated last-sample balanced
/// accuracy over a log grid around gamma = 1 / features.
pub fn search_svm(ds: &Dataset, k: usize, seed: u64) -> Result<(f64, f64, f64), String> {
    let d = ds.features.len().max(1) as f64;
    let mut best: Option<(f64, f64, f64)> = None;
    for c in [0.3, 1.0, 3.0, 10.0, 30.0, 100.0] {
        for g in [0.125, 0.25, 0.5, 1.0, 2.0, 4.0] {
            let gamma = g / d;
            let classes = cross_validated_classes(ds, k, c, gamma, seed, false)?;
            let acc = last_sample_confusion(ds, &classes).balanced_accuracy();
            if best.is_none_or(|b| acc > b.2 + 1e-12) {
                best = Some((c, gamma, acc));
            }
        }
    }
    best.ok_or_else(|| "empty grid".to_string())
}

/// What [`search_svm_sequences`] found.
pub struct SequenceSearch {
    /// C.
    pub c: f64,
    /// Gamma.
    pub gamma: f64,
    /// The cross-validated whole-sequence balanced accuracy with the better filter.
    pub accuracy: f64,
    /// The cross-validated per-step classes of every sequence at every C and gamma of the grid
    /// (gated when the gate is on), so callers need not fit the folds again.
    pub grid: Vec<Candidate>,
    /// Which of them is the best (its C and gamma are the fields above).
    pub best: usize,
}

impl SequenceSearch {
    /// The cross-validated per-step classes at the chosen C and gamma.
    pub fn classes(&self) -> &[Vec<bool>] {
        &self.grid[self.best].classes
    }
}

/// C and gamma for SVMs trained on more than the last samples: each fit sees many rows per
/// sequence, so the grid is small (C 3, 10, 30; gamma 0.5, 1, 2, 4 over the feature count, or
/// the given value of either), scored by the cross-validated whole-sequence balanced accuracy
/// with the better of the mean and exponential filters found by [`search_filter`] (ties: the
/// earlier decision). `ds` has its moments as the SVM takes them ([`with_moments`]).
pub fn search_svm_sequences(
    ds: &Dataset,
    contact_gate: bool,
    k: usize,
    seed: u64,
    on: TrainOn,
    given: (Option<f64>, Option<f64>),
) -> Result<SequenceSearch, String> {
    let d = ds.features.len().max(1) as f64;
    let cs: Vec<f64> = given.0.map_or(vec![3.0, 10.0, 30.0], |c| vec![c]);
    let gammas: Vec<f64> = given.1.map_or(vec![0.5 / d, 1.0 / d, 2.0 / d, 4.0 / d], |g| vec![g]);
    // The grid's fits run side by side (rayon's pool); the best is picked in grid order, so
    // the result does not depend on the thread count.
    let pairs: Vec<(f64, f64)> = cs.iter().flat_map(|&c| gammas.iter().map(move |&g| (c, g))).collect();
    let grid: Vec<Candidate> = pairs
        .par_iter()
        .map(|&(c, gamma)| {
            let classes = cross_validated_classes_on(ds, k, c, gamma, seed, true, on)?;
            // The gate reads pressure (m00 > 0), which the moments' rewriting keeps.
            let classes = if contact_gate { gated(ds, &classes) } else { classes };
            Ok(Candidate {
                c: Some(c),
                gamma: Some(gamma),
                classes,
            })
        })
        .collect::<Result<_, String>>()?;
    let mut best: Option<(SequenceResult, f64, usize)> = None;
    for (at, cand) in grid.iter().enumerate() {
        let r = ["mean", "exponential"]
            .map(|kind| search_filter(ds, &cand.classes, kind))
            .into_iter()
            .reduce(|a, b| if better(&b, &a) { b } else { a })
            .expect("two filters");
        if best.as_ref().is_none_or(|b| better(&r, &b.0)) {
            let accuracy = r.confusion.balanced_accuracy();
            best = Some((r, accuracy, at));
        }
    }
    let (_, accuracy, at) = best.ok_or_else(|| "empty grid".to_string())?;
    Ok(SequenceSearch {
        c: pairs[at].0,
        gamma: pairs[at].1,
        accuracy,
        grid,
        best: at,
    })
}

/// Higher balanced accuracy, or the same and an earlier decision.
fn better(r: &SequenceResult, than: &SequenceResult) -> bool {
    let (a, b) = (r.confusion.balanced_accuracy(), than.confusion.balanced_accuracy());
    a > b + 1e-12 || ((a - b).abs() <= 1e-12 && r.decision_fraction < than.decision_fraction)
}

/// The grid [`search_filter`] searches for one filter kind (`mean` or `exponential`; any
/// other kind: no filter): widths or weights times thresholds 0.5 to 1 in steps of 0.025.
pub fn filter_grid(kind: &str) -> Vec<FilterSettings> {
    let filters: Vec<Filter> = match kind {
        "mean" => [5, 10, 15, 20, 25, 35, 50, 75, 100, 150]
            .map(|w| Filter::Mean { window: w })
            .to_vec(),
        "exponential" => [0.005, 0.01, 0.02, 0.03, 0.056, 0.08, 0.12, 0.2, 0.3]
            .map(|a| Filter::Exponential { alpha: a })
            .to_vec(),
        _ => return vec![FilterSettings::NONE],
    };
    filters
        .into_iter()
        .flat_map(|filter| {
            (20..=40).map(move |t| FilterSettings {
                filter,
                threshold: t as f64 * 0.025,
            })
        })
        .collect()
}

/// The best settings of one filter kind by balanced accuracy of whole-sequence classification
/// (ties: the earlier decision), over [`filter_grid`].
pub fn search_filter(ds: &Dataset, classes: &[Vec<bool>], kind: &str) -> SequenceResult {
    filter_grid(kind)
        .into_iter()
        .map(|f| classify_sequences(ds, classes, f))
        .reduce(|best, r| if better(&r, &best) { r } else { best })
        .expect("a non-empty grid")
}

/// The cross-validated per-step classes of every sequence at one C and gamma (or of another
/// classifier, without them): one candidate of an out-of-fold selection.
#[derive(Clone, Debug)]
pub struct Candidate {
    /// C (`None`: not an SVM).
    pub c: Option<f64>,
    /// Gamma (`None`: not an SVM).
    pub gamma: Option<f64>,
    /// Classes of every step of every sequence, each from the fold model that held it out.
    pub classes: Vec<Vec<bool>>,
}

/// The settings one fold was classified with, chosen on the other folds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FoldChoice {
    /// The held-out fold.
    pub fold: usize,
    /// C (absent for a classifier that is not an SVM).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub c: Option<f64>,
    /// Gamma (absent for a classifier that is not an SVM).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gamma: Option<f64>,
    /// Filter and threshold.
    pub filter: FilterSettings,
}

/// Whole-sequence classification with the settings chosen out of fold.
#[derive(Clone, Debug, Serialize)]
pub struct OutOfFold {
    /// Confusion over all sequences, each classified with its fold's choice.
    pub confusion: Confusion,
    /// Mean decision step of the stable sequences predicted stable, as a fraction of the sequence.
    pub decision_fraction: f64,
    /// What each fold was classified with.
    pub choices: Vec<FoldChoice>,
}

/// An honest score for settings found by search: for each fold, the candidate (C, gamma), the
/// filter kind, its width or weight and the threshold that score best (ties: the earlier
/// decision) on the sequences of the other folds, applied to the held-out fold's sequences; the
/// held-out labels never take part in the choice made for them. The search "on the same folds"
/// picks the best of a few thousand settings on the very sequences it scores, so it reads high.
/// `fold` is the fold of each sequence, as the candidates' cross-validation dealt them.
pub fn select_out_of_fold(ds: &Dataset, candidates: &[Candidate], fold: &[usize], kinds: &[&str]) -> OutOfFold {
    let settings: Vec<FilterSettings> = kinds.iter().flat_map(|k| filter_grid(k)).collect();
    // Every sequence's decision step for every candidate and setting, computed once.
    let decided: Vec<Vec<Option<usize>>> = candidates
        .iter()
        .flat_map(|cand| {
            settings
                .iter()
                .map(|&f| cand.classes.iter().map(|c| decide(f, c.iter().copied())).collect())
        })
        .collect();
    let k = fold.iter().copied().max().map_or(0, |m| m + 1);
    let n = ds.sequences.len();
    let mut confusion = Confusion::default();
    let (mut sum, mut counted) = (0.0, 0usize);
    let mut choices = Vec::new();
    for f in 0..k {
        let held: Vec<usize> = (0..n).filter(|&i| fold[i] == f).collect();
        if held.is_empty() {
            continue;
        }
        let mut best: Option<(SequenceResult, usize)> = None;
        for (j, d) in decided.iter().enumerate() {
            let cand = &candidates[j / settings.len()];
            let r = tally(
                ds,
                &cand.classes,
                d,
                (0..n).filter(|&i| fold[i] != f),
                settings[j % settings.len()],
            );
            if best.as_ref().is_none_or(|(b, _)| better(&r, b)) {
                best = Some((r, j));
            }
        }
        let Some((_, j)) = best else { continue };
        let cand = &candidates[j / settings.len()];
        let r = tally(
            ds,
            &cand.classes,
            &decided[j],
            held.iter().copied(),
            settings[j % settings.len()],
        );
        confusion += r.confusion;
        sum += r.decision_fraction * r.confusion.stable_stable as f64;
        counted += r.confusion.stable_stable;
        choices.push(FoldChoice {
            fold: f,
            c: cand.c,
            gamma: cand.gamma,
            filter: r.filter,
        });
    }
    OutOfFold {
        confusion,
        decision_fraction: if counted == 0 { 0.0 } else { sum / counted as f64 },
        choices,
    }
}

/// The dataset with its moment columns rewritten (`Raw`: unchanged).
pub fn with_moments(ds: &Dataset, moments: super::features::Moments) -> Dataset {
    let mut out = ds.clone();
    let cols = contact_columns(&ds.features);
    for s in &mut out.sequences {
        for r in &mut s.rows {
            moments.apply(&cols, r);
        }
    }
    out
}

/// What the SVM takes of the files' features: the moments as they are or rewritten, and
/// (beyond the paper) the joints' changes over the last samples.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Inputs {
    /// How the pads' moments are rewritten.
    pub moments: super::features::Moments,
    /// Look-back, in samples, of the joint changes appended ([`super::features::append_joint_changes`]).
    pub joint_velocity: Option<usize>,
}

impl From<super::features::Moments> for Inputs {
    fn from(moments: super::features::Moments) -> Inputs {
        Inputs {
            moments,
            joint_velocity: None,
        }
    }
}

impl Inputs {
    /// The dataset as the SVM takes it: moments rewritten, joint changes appended as `dq_*`.
    pub fn apply(&self, ds: &Dataset) -> Dataset {
        let mut out = with_moments(ds, self.moments);
        if let Some(lag) = self.joint_velocity {
            let joints = super::features::joint_columns(&ds.features);
            for s in &mut out.sequences {
                super::features::append_joint_changes(&mut s.rows, &joints, lag);
            }
            out.features
                .extend(joints.iter().map(|&c| format!("d{}", ds.features[c])));
        }
        out
    }
}

/// Train the model on every sequence's last sample of `ds` (raw moments, as in the files;
/// `moments` says how the model rewrites them).
pub fn train_model(
    ds: &Dataset,
    c: f64,
    gamma: f64,
    filter: FilterSettings,
    require_contact: bool,
    moments: super::features::Moments,
) -> Result<StabilityModel, String> {
    train_model_on(ds, c, gamma, filter, require_contact, moments.into(), TrainOn::Last)
}

/// [`train_model`] on the samples `on` picks from every sequence.
pub fn train_model_on(
    ds: &Dataset,
    c: f64,
    gamma: f64,
    filter: FilterSettings,
    require_contact: bool,
    inputs: Inputs,
    on: TrainOn,
) -> Result<StabilityModel, String> {
    let all: Vec<usize> = (0..ds.sequences.len()).collect();
    let (scaler, svm) = fit_on(&inputs.apply(ds), &all, c, gamma, on)?;
    Ok(model_of(
        ds,
        scaler,
        (Some(svm), None),
        filter,
        require_contact,
        inputs,
        on,
    ))
}

/// Beyond the paper: [`train_model_on`] with an extra-trees forest in place of the SVM.
pub fn train_forest_model(
    ds: &Dataset,
    params: ForestParams,
    filter: FilterSettings,
    require_contact: bool,
    inputs: Inputs,
    on: TrainOn,
) -> Result<StabilityModel, String> {
    let all: Vec<usize> = (0..ds.sequences.len()).collect();
    let (scaler, forest) = fit_forest_on(&inputs.apply(ds), &all, params, on)?;
    Ok(model_of(
        ds,
        scaler,
        (None, Some(forest)),
        filter,
        require_contact,
        inputs,
        on,
    ))
}

/// The model file of a classifier (SVM or forest) fitted on every sequence of `ds`.
fn model_of(
    ds: &Dataset,
    scaler: Scaler,
    (svm, forest): (Option<RbfSvm>, Option<ExtraTrees>),
    filter: FilterSettings,
    require_contact: bool,
    inputs: Inputs,
    on: TrainOn,
) -> StabilityModel {
    StabilityModel {
        format: FORMAT.into(),
        version: 1,
        hand: ds.hand().to_string(),
        features: ds.features.clone(),
        scaler,
        svm,
        forest,
        filter,
        require_contact,
        moments: inputs.moments,
        joint_velocity: inputs.joint_velocity,
        trained_on: ds.sequences.len(),
        train_on: on,
    }
}

/// How [`train_searched`] trains.
#[derive(Clone, Debug)]
pub struct TrainSettings {
    /// SVM penalty C; `None`: cross-validated grid search (with gamma).
    pub c: Option<f64>,
    /// Kernel gamma; `None`: cross-validated grid search (with C).
    pub gamma: Option<f64>,
    /// Folds of the cross-validation.
    pub folds: usize,
    /// Seed of the fold assignment.
    pub seed: u64,
    /// The filter kind stored with the model: `exponential`, `mean` or `none` (its settings by
    /// grid search on the cross-validated sequences).
    pub filter: String,
    /// Class a sample with no pressure on any pad unstable.
    pub contact_gate: bool,
    /// How the pads' moments enter the SVM.
    pub moments: super::features::Moments,
    /// Which samples of each sequence the SVM learns from.
    pub train_on: TrainOn,
    /// Beyond the paper: joint changes over this many samples appended to the features.
    pub joint_velocity: Option<usize>,
    /// Beyond the paper: grow an extra-trees forest instead of the SVM (C and gamma unused).
    pub forest: Option<ForestParams>,
}

impl Default for TrainSettings {
    fn default() -> Self {
        TrainSettings {
            c: None,
            gamma: None,
            folds: 10,
            seed: 1,
            filter: "exponential".into(),
            contact_gate: true,
            moments: super::features::Moments::Normalised,
            train_on: TrainOn::Last,
            joint_velocity: None,
            forest: None,
        }
    }
}

/// A model and how its settings were found.
pub struct Trained {
    /// The model, fitted on every sequence's last sample.
    pub model: StabilityModel,
    /// C (`None` for a forest).
    pub c: Option<f64>,
    /// Gamma (`None` for a forest).
    pub gamma: Option<f64>,
    /// The grid search's cross-validated balanced accuracy (`None` when C and gamma were
    /// given): of last samples when training on last samples, else of whole sequences with the
    /// best filter.
    pub cv_accuracy: Option<f64>,
    /// Whole-sequence classification of the cross-validated sequences with the chosen filter.
    pub sequences: SequenceResult,
    /// The same choices scored out of fold ([`select_out_of_fold`]): C and gamma among the
    /// candidates the search scored on whole sequences (only the chosen pair when training on
    /// last samples or when both are given), the filter's settings of the stored kind.
    pub out_of_fold: OutOfFold,
}

/// Train a model as `grasplab stability train` does: C and gamma by k-fold grid search unless
/// given, the filter's settings by grid search on the cross-validated sequences (gated when
/// the contact gate is on), then the SVM fitted on every sequence's last sample.
pub fn train_searched(ds: &Dataset, s: &TrainSettings) -> Result<Trained, String> {
    if !matches!(s.filter.as_str(), "mean" | "exponential" | "none") {
        return Err(format!("unknown filter '{}'; known: exponential, mean, none", s.filter));
    }
    let inputs = Inputs {
        moments: s.moments,
        joint_velocity: s.joint_velocity,
    };
    let rewritten = inputs.apply(ds);
    if let Some(params) = s.forest {
        return train_forest_searched(ds, &rewritten, s, inputs, params);
    }
    // The classes of the folds at the chosen C and gamma, when the search has them already.
    let (c, gamma, cv_accuracy, searched) = match (s.c, s.gamma, s.train_on) {
        (Some(c), Some(g), _) => (c, g, None, None),
        (_, _, TrainOn::Last) => {
            let (c, g, acc) = search_svm(&rewritten, s.folds, s.seed)?;
            (s.c.unwrap_or(c), s.gamma.unwrap_or(g), Some(acc), None)
        }
        (_, _, on) => {
            let found = search_svm_sequences(&rewritten, s.contact_gate, s.folds, s.seed, on, (s.c, s.gamma))?;
            (found.c, found.gamma, Some(found.accuracy), Some(found))
        }
    };
    // The candidates an out-of-fold score chooses among: the grid the search scored on whole
    // sequences, or the one C and gamma.
    let (grid, at) = match searched {
        Some(found) => (found.grid, found.best),
        None => {
            let classes = cross_validated_classes_on(&rewritten, s.folds, c, gamma, s.seed, true, s.train_on)?;
            let classes = if s.contact_gate { gated(ds, &classes) } else { classes };
            (
                vec![Candidate {
                    c: Some(c),
                    gamma: Some(gamma),
                    classes,
                }],
                0,
            )
        }
    };
    let sequences = search_filter(ds, &grid[at].classes, &s.filter);
    let labels: Vec<bool> = ds.sequences.iter().map(|q| q.label).collect();
    let out_of_fold = select_out_of_fold(ds, &grid, &folds(&labels, s.folds, s.seed), &[s.filter.as_str()]);
    let model = train_model_on(ds, c, gamma, sequences.filter, s.contact_gate, inputs, s.train_on)?;
    Ok(Trained {
        model,
        c: Some(c),
        gamma: Some(gamma),
        cv_accuracy,
        sequences,
        out_of_fold,
    })
}

/// [`train_searched`] with a forest: the filter's settings by grid search on the
/// cross-validated forests' sequences (`rewritten`: `ds` as `inputs` gives it), scored out of
/// fold as well, then the forest grown on every sequence.
fn train_forest_searched(
    ds: &Dataset,
    rewritten: &Dataset,
    s: &TrainSettings,
    inputs: Inputs,
    params: ForestParams,
) -> Result<Trained, String> {
    let classes = cross_validated_forest_classes(rewritten, s.folds, s.seed, params, s.train_on)?;
    let classes = if s.contact_gate { gated(ds, &classes) } else { classes };
    let sequences = search_filter(ds, &classes, &s.filter);
    let labels: Vec<bool> = ds.sequences.iter().map(|q| q.label).collect();
    let candidates = [Candidate {
        c: None,
        gamma: None,
        classes,
    }];
    let out_of_fold = select_out_of_fold(ds, &candidates, &folds(&labels, s.folds, s.seed), &[s.filter.as_str()]);
    let model = train_forest_model(ds, params, sequences.filter, s.contact_gate, inputs, s.train_on)?;
    Ok(Trained {
        model,
        c: None,
        gamma: None,
        cv_accuracy: None,
        sequences,
        out_of_fold,
    })
}

/// Per-step classes of every sequence of `ds` by a trained model (its own scaler).
pub fn model_classes(model: &StabilityModel, ds: &Dataset) -> Vec<Vec<bool>> {
    ds.sequences
        .iter()
        .map(|s| {
            let mut est = super::filter::Estimator::new(model);
            s.rows.iter().map(|r| est.update(r).class).collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stability::dataset::Sequence;

    /// Sequences whose features drift toward +1 (stable) or -1 (unstable) over 30 steps, with
    /// the test fold's rows on a scale far from the training folds'.
    fn drifting(n: usize) -> Dataset {
        let sequences = (0..n)
            .map(|i| {
                let label = i % 2 == 0;
                let end = if label { 1.0 } else { -1.0 };
                let rows: Vec<Vec<f64>> = (0..30)
                    .map(|t| {
                        let u = t as f64 / 29.0;
                        vec![end * u + (i % 3) as f64 * 0.01, 100.0 + end * u * 50.0]
                    })
                    .collect();
                Sequence {
                    id: i,
                    object: "o".into(),
                    family: "top".into(),
                    label,
                    outcome: String::new(),
                    times: (0..30).map(|t| t as f64 * 0.01).collect(),
                    rows,
                }
            })
            .collect();
        Dataset {
            meta: serde_json::json!({"hand": "toy"}),
            features: vec!["a".into(), "b".into()],
            sequences,
        }
    }

    #[test]
    fn forests_learn_the_drift_from_the_training_folds_only_whatever_the_threads() {
        let ds = drifting(20);
        let params = ForestParams {
            trees: 20,
            ..ForestParams::default()
        };
        let every = TrainOn::Every { stride: 5 };
        let classes = cross_validated_forest_classes(&ds, 5, 1, params, every).unwrap();
        for (s, c) in ds.sequences.iter().zip(&classes) {
            assert_eq!(c.len(), s.rows.len());
            assert_eq!(*c.last().unwrap(), s.label, "sequence {}", s.id);
        }
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let again = one.install(|| cross_validated_forest_classes(&ds, 5, 1, params, every).unwrap());
        assert_eq!(again, classes);
        // Leakage would show: flip the held-out sequences' labels and their rows' meaning; the
        // forest grown on the other sequences does not change.
        let train: Vec<usize> = (0..10).collect();
        let forest = fit_forest_on(&ds, &train, params, every).unwrap();
        let mut skewed = ds.clone();
        for s in &mut skewed.sequences[10..] {
            s.label = !s.label;
            for r in &mut s.rows {
                r[0] = 1e6;
            }
        }
        assert_eq!(fit_forest_on(&skewed, &train, params, every).unwrap(), forest);
        assert_ne!(
            fit_forest_on(&skewed, &(0..20).collect::<Vec<_>>(), params, every).unwrap(),
            forest,
            "the forest does depend on the sequences it is given"
        );
    }

    #[test]
    fn folds_are_stratified_and_seeded() {
        let labels: Vec<bool> = (0..40).map(|i| i % 4 == 0).collect();
        let f = folds(&labels, 5, 1);
        for k in 0..5 {
            let stable = (0..40).filter(|&i| f[i] == k && labels[i]).count();
            assert_eq!(stable, 2, "fold {k}");
        }
        assert_eq!(f, folds(&labels, 5, 1));
        assert_ne!(f, folds(&labels, 5, 2));
    }

    #[test]
    fn the_scaler_sees_the_training_folds_only() {
        let ds = drifting(20);
        let train: Vec<usize> = (0..10).collect();
        let (scaler, _) = fit(&ds, &train, 1.0, 0.5).unwrap();
        let mean_b: f64 = train.iter().map(|&i| ds.sequences[i].last()[1]).sum::<f64>() / 10.0;
        assert!((scaler.mean[1] - mean_b).abs() < 1e-9);
        // Leakage would show: make the held-out sequences' last samples huge.
        let mut skewed = ds.clone();
        for s in &mut skewed.sequences[10..] {
            *s.rows.last_mut().unwrap() = vec![1e6, 1e6];
        }
        let (again, _) = fit(&skewed, &train, 1.0, 0.5).unwrap();
        assert_eq!(again, scaler);
    }

    #[test]
    fn training_along_the_close_picks_every_strideth_touching_sample_and_the_last() {
        // Column 0 is a pad's m00: no pressure for the first four steps.
        let rows: Vec<Vec<f64>> = (0..12).map(|t| vec![if t < 4 { 0.0 } else { 1.0 }, t as f64]).collect();
        let cols = [0];
        assert_eq!(TrainOn::Last.steps(&rows, &cols), vec![11]);
        assert_eq!(TrainOn::Every { stride: 3 }.steps(&rows, &cols), vec![6, 9, 11]);
        assert_eq!(TrainOn::Every { stride: 5 }.steps(&rows, &cols), vec![5, 10, 11]);
        assert_eq!(
            TrainOn::Every { stride: 0 }.steps(&rows, &cols).len(),
            8,
            "stride 0 counts as 1"
        );
        assert!(TrainOn::Every { stride: 3 }.steps(&[], &cols).is_empty());
    }

    #[test]
    fn training_along_the_close_fits_on_those_samples_of_the_training_folds_only() {
        let mut ds = drifting(20);
        ds.features = vec!["pad_m00".into(), "b".into()];
        // Pressure everywhere but the first step (column 0 drifts from 0 at step 0).
        for s in &mut ds.sequences {
            s.rows[0][0] = 0.0;
            for r in &mut s.rows[1..] {
                r[0] = r[0].abs() + 0.5;
            }
        }
        let train: Vec<usize> = (0..10).collect();
        let on = TrainOn::Every { stride: 4 };
        let (scaler, _) = fit_on(&ds, &train, 1.0, 0.5, on).unwrap();
        let picked: Vec<f64> = train
            .iter()
            .flat_map(|&i| {
                let s = &ds.sequences[i];
                on.steps(&s.rows, &[0]).into_iter().map(move |k| s.rows[k][1])
            })
            .collect();
        assert_eq!(picked.len(), 10 * 8, "steps 4, 8, ..., 28 and the last, per sequence");
        let mean = picked.iter().sum::<f64>() / picked.len() as f64;
        assert!((scaler.mean[1] - mean).abs() < 1e-9, "{} vs {mean}", scaler.mean[1]);
        let (last_only, _) = fit(&ds, &train, 1.0, 0.5).unwrap();
        // Mid-close samples lie nearer the start than the ends do: a narrower spread.
        assert!(
            last_only.std[1] > scaler.std[1] + 5.0,
            "the samples along the close count"
        );
        let mut skewed = ds.clone();
        for s in &mut skewed.sequences[10..] {
            s.rows.iter_mut().for_each(|r| *r = vec![1e6, 1e6]);
        }
        assert_eq!(fit_on(&skewed, &train, 1.0, 0.5, on).unwrap().0, scaler);
    }

    /// Per-step classes that know nothing of the labels: seeded coin flips, a bias per sequence.
    fn noise(ds: &Dataset, seed: u64) -> Vec<Vec<bool>> {
        use rand::RngExt;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        ds.sequences
            .iter()
            .map(|s| {
                // Two halves of the close with their own rates: filters of other widths and
                // weights rank the sequences differently.
                let (p, q): (f64, f64) = (rng.random_range(0.0..0.5), rng.random_range(0.0..0.5));
                let n = s.rows.len();
                (0..n).map(|t| rng.random_bool(if t < n / 2 { p } else { q })).collect()
            })
            .collect()
    }

    #[test]
    fn out_of_fold_selection_never_looks_at_the_held_out_labels() {
        let ds = drifting(60);
        let candidates = [1, 2].map(|seed| Candidate {
            c: Some(seed as f64),
            gamma: Some(0.5),
            classes: noise(&ds, seed),
        });
        let labels: Vec<bool> = ds.sequences.iter().map(|s| s.label).collect();
        let fold = folds(&labels, 3, 7);
        let kinds = ["mean", "exponential"];
        let before = select_out_of_fold(&ds, &candidates, &fold, &kinds);
        assert_eq!(before.choices.len(), 3);
        // Flip the labels of fold 0: what fold 0 is classified with must not move.
        let mut flipped = ds.clone();
        for (s, &f) in flipped.sequences.iter_mut().zip(&fold) {
            if f == 0 {
                s.label = !s.label;
            }
        }
        let after = select_out_of_fold(&flipped, &candidates, &fold, &kinds);
        assert_eq!(after.choices[0], before.choices[0]);
        assert_ne!(
            after.choices[1..],
            before.choices[1..],
            "the other folds' choices see fold 0"
        );
    }

    #[test]
    fn out_of_fold_selection_reads_lower_than_the_search_on_noise_and_keeps_a_separable_set() {
        let ds = drifting(60);
        let classes = noise(&ds, 3);
        let labels: Vec<bool> = ds.sequences.iter().map(|s| s.label).collect();
        let fold = folds(&labels, 5, 1);
        let optimistic = search_filter(&ds, &classes, "mean").confusion.balanced_accuracy();
        let candidates = [Candidate {
            c: Some(1.0),
            gamma: Some(0.5),
            classes,
        }];
        let honest = select_out_of_fold(&ds, &candidates, &fold, &["mean"]);
        let n: usize = [
            honest.confusion.stable_stable,
            honest.confusion.stable_unstable,
            honest.confusion.unstable_stable,
            honest.confusion.unstable_unstable,
        ]
        .iter()
        .sum();
        assert_eq!(n, 60, "every sequence is classified once");
        assert!(
            honest.confusion.balanced_accuracy() + 0.05 < optimistic,
            "noise: out of fold {} against the search's {optimistic}",
            honest.confusion.balanced_accuracy()
        );
        let separable = cross_validated_classes(&ds, 5, 1.0, 0.5, 1, true).unwrap();
        let candidates = [Candidate {
            c: Some(1.0),
            gamma: Some(0.5),
            classes: separable,
        }];
        let r = select_out_of_fold(&ds, &candidates, &folds(&labels, 5, 1), &["mean", "exponential"]);
        assert_eq!(r.confusion.balanced_accuracy(), 1.0, "{:?}", r.confusion);
        assert!(r.decision_fraction > 0.0 && r.decision_fraction <= 1.0);
    }

    #[test]
    fn cross_validation_separates_a_separable_set_and_filters_decide_late() {
        let ds = drifting(40);
        let classes = cross_validated_classes(&ds, 5, 1.0, 0.5, 3, true).unwrap();
        let last = last_sample_confusion(&ds, &classes);
        assert_eq!(last.balanced_accuracy(), 1.0, "{last:?}");
        let none = classify_sequences(&ds, &classes, FilterSettings::NONE);
        let mean = classify_sequences(
            &ds,
            &classes,
            FilterSettings {
                filter: Filter::Mean { window: 10 },
                threshold: 0.9,
            },
        );
        // A mean filter decides no earlier than the raw classes do.
        assert!(mean.decision_fraction >= none.decision_fraction);
        assert_eq!(mean.confusion.stable_stable, 20);
    }
}
