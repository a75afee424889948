//! Temporal filters on the classifier's 0/1 output (the paper's Section III-B) and the stateful
//! estimator that runs every sample: raw class, filtered value, and whether the threshold has
//! been crossed (after which the grasp stays declared stable).

use std::collections::VecDeque;

use super::model::StabilityModel;
pub use super::model::{Filter, FilterSettings};

/// A filter's running state over one sequence.
#[derive(Clone, Debug)]
pub struct FilterState {
    settings: FilterSettings,
    window: VecDeque<bool>,
    ones: usize,
    value: f64,
    samples: usize,
    decided_at: Option<usize>,
}

impl FilterState {
    /// A fresh state (the start of a sequence).
    pub fn new(settings: FilterSettings) -> FilterState {
        FilterState {
            settings,
            window: VecDeque::new(),
            ones: 0,
            value: 0.0,
            samples: 0,
            decided_at: None,
        }
    }

    /// Feed one class; returns the filtered value and whether the grasp is (now or already)
    /// declared stable.
    pub fn update(&mut self, class: bool) -> (f64, bool) {
        let x = if class { 1.0 } else { 0.0 };
        let ready = match self.settings.filter {
            Filter::None => {
                self.value = x;
                true
            }
            Filter::Mean { window } => {
                self.window.push_back(class);
                self.ones += usize::from(class);
                if self.window.len() > window {
                    let out = self.window.pop_front().expect("the window is not empty");
                    self.ones -= usize::from(out);
                }
                self.value = self.ones as f64 / self.window.len() as f64;
                self.window.len() == window
            }
            Filter::Exponential { alpha } => {
                self.value = (1.0 - alpha) * self.value + alpha * x;
                true
            }
        };
        if self.decided_at.is_none() && ready && self.value >= self.settings.threshold {
            self.decided_at = Some(self.samples);
        }
        self.samples += 1;
        (self.value, self.decided_at.is_some())
    }

    /// The sample (0-based) at which the threshold was first crossed.
    pub fn decided_at(&self) -> Option<usize> {
        self.decided_at
    }
}

/// The estimate after one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// The SVM's decision value (positive: stable).
    pub decision: f64,
    /// The raw class.
    pub class: bool,
    /// The filtered value.
    pub filtered: f64,
    /// Declared stable (the threshold has been crossed at this sample or before).
    pub stable: bool,
}

/// The continuous estimator of one grasp: scaler, SVM and filter, one sample at a time.
pub struct Estimator<'a> {
    model: &'a StabilityModel,
    state: FilterState,
    scaled: Vec<f64>,
    rewritten: Vec<f64>,
    contact: Vec<usize>,
    joints: Vec<usize>,
    /// The joint angles of the last samples, oldest first, for the joint changes.
    history: VecDeque<f64>,
}

impl<'a> Estimator<'a> {
    /// A fresh estimator with the model's filter.
    pub fn new(model: &'a StabilityModel) -> Estimator<'a> {
        Self::with_filter(model, model.filter)
    }

    /// A fresh estimator with another filter.
    pub fn with_filter(model: &'a StabilityModel, settings: FilterSettings) -> Estimator<'a> {
        Estimator {
            model,
            state: FilterState::new(settings),
            scaled: Vec::with_capacity(model.features.len()),
            rewritten: Vec::with_capacity(model.input_len()),
            contact: super::model::contact_columns(&model.features),
            joints: super::features::joint_columns(&model.features),
            history: VecDeque::new(),
        }
    }

    /// Feed the features of one sample (in the model's feature order).
    pub fn update(&mut self, features: &[f64]) -> Estimate {
        let input = if self.model.moments == super::features::Moments::Raw && self.model.joint_velocity.is_none() {
            features
        } else {
            self.rewritten.clear();
            self.rewritten.extend_from_slice(features);
            self.model.moments.apply(&self.contact, &mut self.rewritten);
            if let Some(lag) = self.model.joint_velocity {
                // As `append_joint_changes` does over a whole sequence: against the angles
                // `lag` samples back, or the first sample's while fewer have been seen.
                let n = self.joints.len();
                self.history.extend(self.joints.iter().map(|&c| features[c]));
                while self.history.len() > (lag + 1) * n {
                    self.history.pop_front();
                }
                for (k, &c) in self.joints.iter().enumerate() {
                    self.rewritten.push(features[c] - self.history[k]);
                }
            }
            &self.rewritten
        };
        self.model.scaler.transform_into(input, &mut self.scaled);
        let decision = self.model.decision(&self.scaled);
        let touching = !self.model.require_contact || super::model::touching(&self.contact, features);
        let class = decision >= 0.0 && touching;
        let (filtered, stable) = self.state.update(class);
        Estimate {
            decision,
            class,
            filtered,
            stable,
        }
    }

    /// The sample at which the grasp was declared stable.
    pub fn decided_at(&self) -> Option<usize> {
        self.state.decided_at()
    }
}

/// Run a filter over a whole class sequence: the sample at which it declares stable, if any.
pub fn decide(settings: FilterSettings, classes: impl IntoIterator<Item = bool>) -> Option<usize> {
    let mut s = FilterState::new(settings);
    for c in classes {
        if s.update(c).1 {
            break;
        }
    }
    s.decided_at()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn values(settings: FilterSettings, classes: &[u8]) -> Vec<(f64, bool)> {
        let mut s = FilterState::new(settings);
        classes.iter().map(|&c| s.update(c == 1)).collect()
    }

    #[test]
    fn the_mean_filter_averages_its_window_and_waits_for_it_to_fill() {
        let st = FilterSettings {
            filter: Filter::Mean { window: 3 },
            threshold: 0.6,
        };
        // 1 1 1 would pass the threshold at once without the wait.
        let v = values(st, &[1, 1, 0, 1, 0, 0, 1, 1]);
        let means: Vec<f64> = v.iter().map(|x| x.0).collect();
        let want = [
            1.0,
            1.0,
            2.0 / 3.0,
            2.0 / 3.0,
            1.0 / 3.0,
            1.0 / 3.0,
            1.0 / 3.0,
            2.0 / 3.0,
        ];
        for (m, w) in means.iter().zip(want) {
            assert!((m - w).abs() < 1e-12, "{means:?}");
        }
        // Filled at sample 2 (value 2/3 >= 0.6): stable from there on, latched.
        assert_eq!(v.iter().position(|x| x.1), Some(2));
        assert!(v[4].1 && v[5].1);
        // Never before the window is full, even on a run of ones.
        let st5 = FilterSettings {
            filter: Filter::Mean { window: 5 },
            threshold: 0.5,
        };
        assert_eq!(decide(st5, [true; 10]), Some(4));
        assert_eq!(decide(st5, [true; 4]), None);
    }

    #[test]
    fn the_exponential_filter_follows_its_recursion() {
        let st = FilterSettings {
            filter: Filter::Exponential { alpha: 0.5 },
            threshold: 0.8,
        };
        let v = values(st, &[1, 1, 0, 1, 1]);
        let got: Vec<f64> = v.iter().map(|x| x.0).collect();
        assert_eq!(got, vec![0.5, 0.75, 0.375, 0.6875, 0.84375]);
        assert_eq!(v.iter().position(|x| x.1), Some(4));
        // The paper's alpha needs 17 ones in a row to pass 0.61: 1 - 0.944^17 = 0.627.
        assert_eq!(decide(FilterSettings::PAPER_EXPONENTIAL, [true; 40]), Some(16));
    }

    #[test]
    fn no_filter_decides_at_the_first_stable_sample() {
        assert_eq!(decide(FilterSettings::NONE, [false, false, true, false]), Some(2));
        assert_eq!(decide(FilterSettings::NONE, [false; 5]), None);
    }

    #[test]
    fn bad_settings_are_named() {
        let bad = FilterSettings {
            filter: Filter::Exponential { alpha: 1.5 },
            threshold: 0.6,
        };
        assert!(bad.problem().unwrap().contains("alpha"));
        assert!(FilterSettings::PAPER_MEAN.problem().is_none());
    }
}
