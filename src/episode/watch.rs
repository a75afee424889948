//! What an episode sees every step: the skin, and the stability estimator fed from it at every
//! step of each close (a fresh estimator per close), with an optional early stop of the close
//! and a per-step log.

use std::time::{Duration, Instant};

use serde::Serialize;

use crate::model::HandModel;
use crate::sim::trial::{Flow, Phase, StepObserver, StepView};
use crate::stability::{Estimate, Estimator, FeatureLayout, StabilityModel};
use crate::tactile::{TactileFrame, TactileSensor};

/// One control step as the episode controller saw it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StepLog {
    /// Trial step.
    pub step: usize,
    /// Simulated time, s.
    pub time: f32,
    /// Attempt (0: the initial grasp, then one per adjustment).
    pub attempt: usize,
    /// Phase.
    pub phase: Phase,
    /// Activated taxels.
    pub taxels: usize,
    /// Total taxel force, N.
    pub force: f32,
    /// The SVM's class at this step (`None`: no estimate this step or no model).
    pub class: Option<bool>,
    /// The filtered output.
    pub filtered: Option<f64>,
    /// Declared stable in this attempt (at this step or before).
    pub stable: Option<bool>,
}

/// Something that sees every step after the watch has read it, with the skin's frame and the
/// step log so far (a viewer that shows and paces an episode); it may end the running controller.
pub trait WatchHook {
    /// Called after the watch has read a step.
    fn after_step(&mut self, view: &StepView, frame: &TactileFrame, log: &mut Vec<StepLog>) -> Flow;
}

/// The skin and the estimator inside an episode.
pub struct EpisodeWatch<'a> {
    /// The skin.
    pub sensor: TactileSensor<'a>,
    model: Option<&'a StabilityModel>,
    layout: FeatureLayout,
    estimator: Option<Estimator<'a>>,
    features: Vec<f64>,
    /// End the close at the step the estimator declares the grasp stable.
    pub early_stop: bool,
    previous: Option<Phase>,
    /// The latest estimate of this attempt.
    pub last: Option<Estimate>,
    /// When this attempt's grasp was declared stable: (trial step, simulated time).
    pub declared: Option<(usize, f32)>,
    /// Wall time in features, scaler, SVM and filter.
    pub estimator_time: Duration,
    /// Every step, when logging.
    pub log: Vec<StepLog>,
    logging: bool,
    /// Called after every step, when set.
    pub hook: Option<&'a mut dyn WatchHook>,
}

impl<'a> EpisodeWatch<'a> {
    /// A watch over `sensor` with `model` (checked against the hand's feature layout by the
    /// caller; `None`: no estimator).
    pub fn new(sensor: TactileSensor<'a>, hand: &HandModel, model: Option<&'a StabilityModel>) -> Self {
        EpisodeWatch {
            sensor,
            model,
            layout: FeatureLayout::for_hand(hand),
            estimator: None,
            features: Vec::new(),
            early_stop: false,
            previous: None,
            last: None,
            declared: None,
            estimator_time: Duration::ZERO,
            log: Vec::new(),
            logging: false,
            hook: None,
        }
    }

    /// Keep a [`StepLog`] of every step.
    pub fn logging(mut self, on: bool) -> Self {
        self.logging = on;
        self
    }

    /// Whether this attempt's grasp has been declared stable.
    pub fn stable(&self) -> bool {
        self.declared.is_some()
    }

    /// The latest tactile frame.
    pub fn frame(&self) -> &TactileFrame {
        &self.sensor.last
    }
}

impl StepObserver for EpisodeWatch<'_> {
    fn observe(&mut self, view: &StepView) -> Flow {
        let flow = self.sensor.observe(view);
        // Each close is one sequence: a fresh estimator at its first step, as in training.
        if view.phase == Phase::Close && self.previous != Some(Phase::Close) {
            self.estimator = self.model.map(Estimator::new);
            self.last = None;
            self.declared = None;
        }
        self.previous = Some(view.phase);
        let mut estimate = None;
        if view.phase == Phase::Close
            && let Some(est) = self.estimator.as_mut()
        {
            let started = Instant::now();
            self.layout.extract(&self.sensor.last, &mut self.features);
            let e = est.update(&self.features);
            self.estimator_time += started.elapsed();
            if e.stable && self.declared.is_none() {
                self.declared = Some((view.step, view.time));
            }
            self.last = Some(e);
            estimate = Some(e);
        }
        if self.logging {
            let f = &self.sensor.last;
            self.log.push(StepLog {
                step: view.step,
                time: view.time,
                attempt: view.attempt,
                phase: view.phase,
                taxels: f.contacts.len(),
                force: f.taxel_force.iter().sum(),
                class: estimate.map(|e| e.class),
                filtered: estimate.map(|e| e.filtered),
                stable: estimate.map(|e| e.stable),
            });
        }
        if let Some(hook) = self.hook.as_mut()
            && hook.after_step(view, &self.sensor.last, &mut self.log) == Flow::Stop
        {
            return Flow::Stop;
        }
        if self.early_stop && self.declared.is_some() && view.phase == Phase::Close {
            return Flow::Stop;
        }
        flow
    }
}
