//! The model file: scaler, feature names, SVM and filter in one JSON document, so that other
//! tools can rebuild the classifier: standardise with `scaler`, then
//! `decision = sum_i coefficients[i] * exp(-gamma * |support_vectors[i] - x|^2) - rho`,
//! stable when at least 0; filter the 0/1 classes with `filter`. Beyond the paper, a model may
//! hold an extra-trees `forest` instead of the `svm`: its decision is the trees' mean leaf
//! share of the standardised inputs minus 1/2 (see [`super::forest`]).

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::features::FeatureLayout;
use super::forest::ExtraTrees;
use super::scaler::Scaler;
use super::svm::RbfSvm;
use crate::error::{Error, Result};
use crate::files::write_file;

/// The format name written into every model file.
pub const FORMAT: &str = "grasplab-stability-svm";

/// The longest look-back of the joint changes, samples (a close is a few hundred).
pub const MAX_JOINT_LAG: usize = 10_000;

/// A trained continuous stability estimator.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StabilityModel {
    /// Always [`FORMAT`].
    pub format: String,
    /// Format version.
    pub version: u32,
    /// The hand the features come from.
    pub hand: String,
    /// Feature names, in column order.
    pub features: Vec<String>,
    /// Standardisation fitted on the training rows.
    pub scaler: Scaler,
    /// The classifier: the SVM (absent when the model holds a forest).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub svm: Option<RbfSvm>,
    /// Beyond the paper: extremely randomised trees on the standardised inputs, in place of the
    /// SVM (absent in SVM models).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub forest: Option<ExtraTrees>,
    /// The temporal filter and threshold.
    pub filter: FilterSettings,
    /// Beyond the paper: a sample with no pressure on any pad (every `*_m00` zero) is classed
    /// unstable whatever the SVM says. The SVM only ever sees end-of-close samples, and an open
    /// hand in the air is far from all of them; without this its class there is arbitrary.
    #[serde(default)]
    pub require_contact: bool,
    /// How the pads' moments are fed to the scaler and SVM (the file's features are raw
    /// moments; `normalised` rewrites them first, see [`super::features::Moments`]).
    #[serde(default)]
    pub moments: super::features::Moments,
    /// Beyond the paper: the change of every joint angle over the last this many samples is
    /// appended to the features, in the order of the `q_*` features, before the scaler (files
    /// without it: none). The estimator keeps the angles of the samples it looks back at.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint_velocity: Option<usize>,
    /// Training sequences it was fitted on.
    pub trained_on: usize,
    /// Which samples of each training sequence it learnt from (files without it: the last).
    #[serde(default)]
    pub train_on: TrainOn,
}

impl StabilityModel {
    /// Write the model as JSON (indented, unless it holds a forest).
    pub fn save(&self, file: &Path) -> Result<()> {
        // A forest has about 10^5 nodes: indented, its file would be twice the size.
        let text = if self.forest.is_some() {
            serde_json::to_string(self)
        } else {
            serde_json::to_string_pretty(self)
        }
        .map_err(|e| Error::invalid(file, "model", e.to_string()))?;
        write_file(file, text.as_bytes())
    }

    /// Read and check a model file.
    pub fn load(file: &Path) -> Result<StabilityModel> {
        let text =
            std::fs::read_to_string(file).map_err(|e| Error::invalid(file, "model", format!("cannot read: {e}")))?;
        let m: StabilityModel =
            serde_json::from_str(&text).map_err(|e| Error::invalid(file, "model", e.to_string()))?;
        m.check(file)?;
        Ok(m)
    }

    /// Consistency of the numbers (sizes, finiteness, settings).
    pub fn check(&self, file: &Path) -> Result<()> {
        let bad = |el: &str, msg: String| Err(Error::invalid(file, el.to_string(), msg));
        if self.format != FORMAT {
            return bad("format", format!("is '{}', expected '{FORMAT}'", self.format));
        }
        if self.version != 1 {
            return bad("version", format!("{} is not supported (1 is)", self.version));
        }
        if self.features.is_empty() {
            return bad("features", "no features".into());
        }
        if let Some(lag) = self.joint_velocity
            && !(1..=MAX_JOINT_LAG).contains(&lag)
        {
            return bad(
                "joint_velocity",
                format!("{lag}: must look back 1 to {MAX_JOINT_LAG} samples"),
            );
        }
        // What the scaler and SVM take: the features, then the joint changes.
        let n = self.input_len();
        if self.scaler.mean.len() != n || self.scaler.std.len() != n {
            return bad(
                "scaler",
                format!(
                    "has {} means and {} deviations for {n} inputs",
                    self.scaler.mean.len(),
                    self.scaler.std.len()
                ),
            );
        }
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if !(finite(&self.scaler.mean) && finite(&self.scaler.std) && self.scaler.std.iter().all(|&x| x > 0.0)) {
            return bad("scaler", "has a NaN, infinite or non-positive deviation".into());
        }
        match (&self.svm, &self.forest) {
            (Some(s), None) => check_svm(s, n).map_err(|(el, msg)| Error::invalid(file, el, msg))?,
            (None, Some(f)) => {
                if f.dim != n {
                    return bad("forest.dim", format!("{} for {n} inputs", f.dim));
                }
                f.check().map_err(|e| Error::invalid(file, "forest", e))?;
            }
            (Some(_), Some(_)) => return bad("forest", "a model holds an svm or a forest, not both".into()),
            (None, None) => return bad("svm", "missing (and no forest either)".into()),
        }
        if self.moments == super::features::Moments::Normalised {
            for c in contact_columns(&self.features) {
                let pad = &self.features[c][..self.features[c].len() - 4];
                let block = super::features::MOMENTS
                    .iter()
                    .enumerate()
                    .all(|(k, m)| self.features.get(c + k).is_some_and(|f| *f == format!("{pad}_{m}")));
                if !block {
                    return bad(
                        "moments",
                        format!("'normalised' needs {pad}_m00 .. {pad}_m02 in order at column {c}"),
                    );
                }
            }
        }
        if let Some(p) = self.filter.problem() {
            return bad("filter", p.into());
        }
        Ok(())
    }

    /// The classifier's decision on standardised inputs: at least 0 means stable.
    pub fn decision(&self, scaled: &[f64]) -> f64 {
        match (&self.svm, &self.forest) {
            (Some(s), _) => s.decision(scaled),
            (None, Some(f)) => f.probability(scaled) - 0.5,
            (None, None) => f64::NEG_INFINITY, // refused by `check`
        }
    }

    /// The classifier in words: support vectors or trees and nodes.
    pub fn describe_classifier(&self) -> String {
        match (&self.svm, &self.forest) {
            (Some(s), _) => format!("{} support vectors", s.support_vectors.len()),
            (None, Some(f)) => format!(
                "extra trees: {} trees, {} nodes",
                f.trees.len(),
                f.trees.iter().map(Vec::len).sum::<usize>()
            ),
            (None, None) => "no classifier".into(),
        }
    }

    /// Values the scaler and SVM take per sample: the features, then one change per joint
    /// feature with `joint_velocity`.
    pub fn input_len(&self) -> usize {
        let joints = super::features::joint_columns(&self.features).len();
        self.features.len() + if self.joint_velocity.is_some() { joints } else { 0 }
    }

    /// An error unless the model's features are the layout's (same names, same order).
    pub fn check_layout(&self, layout: &FeatureLayout, file: &Path) -> Result<()> {
        if self.features != layout.names {
            let first = self
                .features
                .iter()
                .zip(&layout.names)
                .position(|(a, b)| a != b)
                .unwrap_or(self.features.len().min(layout.names.len()));
            return Err(Error::invalid(
                file,
                "features",
                format!(
                    "the model is for another feature layout ({} features for hand '{}'; this hand has {}; first difference at column {first})",
                    self.features.len(),
                    self.hand,
                    layout.names.len()
                ),
            ));
        }
        Ok(())
    }
}

/// The SVM's sizes and numbers against `n` inputs: the element at fault and what is wrong.
fn check_svm(s: &RbfSvm, n: usize) -> std::result::Result<(), (String, String)> {
    let bad = |el: &str, msg: String| Err((el.to_string(), msg));
    if s.dim != n {
        return bad("svm.dim", format!("{} for {n} inputs", s.dim));
    }
    if s.coefficients.len() != s.support_vectors.len() {
        return bad(
            "svm.coefficients",
            format!(
                "{} for {} support vectors",
                s.coefficients.len(),
                s.support_vectors.len()
            ),
        );
    }
    if let Some(i) = s.support_vectors.iter().position(|v| v.len() != n) {
        return bad(
            &format!("svm.support_vectors[{i}]"),
            format!("has {} values for {n} inputs", s.support_vectors[i].len()),
        );
    }
    let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
    if !(finite(&s.coefficients) && s.support_vectors.iter().all(|v| finite(v)) && s.rho.is_finite()) {
        return bad("svm", "has a NaN or infinite value".into());
    }
    if !(s.gamma > 0.0 && s.gamma.is_finite()) {
        return bad("svm.gamma", "must be positive and finite".into());
    }
    Ok(())
}

/// Columns of the pads' total pressure (`*_m00`).
pub fn contact_columns(features: &[String]) -> Vec<usize> {
    (0..features.len()).filter(|&i| features[i].ends_with("_m00")).collect()
}

/// Whether a raw feature row shows pressure on any pad (a `*_m00` column above 0).
pub fn touching(m00_columns: &[usize], row: &[f64]) -> bool {
    m00_columns.iter().any(|&c| row.get(c).is_some_and(|&v| v > 0.0))
}

/// A filter on the 0/1 class sequence.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Filter {
    /// The class itself.
    None,
    /// The mean over the last `window` samples; no decision before the window has filled.
    Mean {
        /// Window width, samples.
        window: usize,
    },
    /// y(t) = (1 - alpha) y(t - 1) + alpha x(t), from y = 0.
    Exponential {
        /// Weight of the newest sample, in (0, 1].
        alpha: f64,
    },
}

/// A filter and the threshold its output must reach for a stable verdict.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FilterSettings {
    /// The filter.
    pub filter: Filter,
    /// Threshold on the filtered value (reached: stable).
    pub threshold: f64,
}

impl FilterSettings {
    /// The paper's mean filter: w = 25, thr = 0.61.
    pub const PAPER_MEAN: FilterSettings = FilterSettings {
        filter: Filter::Mean { window: 25 },
        threshold: 0.61,
    };
    /// The paper's exponential filter: alpha = 0.056, thr = 0.61.
    pub const PAPER_EXPONENTIAL: FilterSettings = FilterSettings {
        filter: Filter::Exponential { alpha: 0.056 },
        threshold: 0.61,
    };
    /// No filter: the first sample classified stable decides.
    pub const NONE: FilterSettings = FilterSettings {
        filter: Filter::None,
        threshold: 0.5,
    };

    /// What is wrong with the settings, if anything.
    pub fn problem(&self) -> Option<&'static str> {
        match self.filter {
            Filter::Mean { window: 0 } => Some("a mean filter needs a window of at least 1"),
            Filter::Exponential { alpha } if !(alpha > 0.0 && alpha <= 1.0) => Some("alpha must be in (0, 1]"),
            _ if !(self.threshold.is_finite() && self.threshold > 0.0 && self.threshold <= 1.0) => {
                Some("the threshold must be in (0, 1]")
            }
            _ => None,
        }
    }
}

/// Which samples of a sequence the SVM learns from, each labelled with the sequence's outcome.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TrainOn {
    /// The last sample, as in the paper: the grasp as the close ended.
    #[default]
    Last,
    /// Beyond the paper: every `stride`-th sample with pressure on some pad, and the last. The
    /// estimator is asked about every sample while the hand closes, and an SVM that has only
    /// seen ends of closes calls mid-close stable grasps unstable, so the verdict comes late.
    Every {
        /// Steps between training samples.
        stride: usize,
    },
}

impl TrainOn {
    /// The samples in words, as the CLI prints them.
    pub fn describe(self) -> String {
        match self {
            TrainOn::Last => "last samples".to_string(),
            TrainOn::Every { stride } => format!("every {stride}th sample in contact and the last"),
        }
    }

    /// The step indices of a sequence of `rows` samples to train on.
    pub fn steps<'a>(self, rows: &'a [Vec<f64>], m00_columns: &'a [usize]) -> Vec<usize> {
        let n = rows.len();
        match self {
            _ if n == 0 => Vec::new(),
            TrainOn::Last => vec![n - 1],
            TrainOn::Every { stride } => {
                let mut steps: Vec<usize> = (0..n - 1)
                    .step_by(stride.max(1))
                    .filter(|&k| touching(m00_columns, &rows[k]))
                    .collect();
                steps.push(n - 1);
                steps
            }
        }
    }
}
