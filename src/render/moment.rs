//! Run a trial of a scene headless to a moment (the end of a phase, or a step) and keep the
//! world's snapshot and the skin's reading there: what a picture is made of. The trial runs
//! exactly as `grasplab run` runs it (same seed, same skin in the loop), to its end.

use crate::model::scene::{ApproachStop, Scene};
use crate::model::{HandModel, ObjectModel};
use crate::sim::trial::{Flow, Phase, StepObserver, StepView, TrialSetup};
use crate::sim::world::{HandContact, Snapshot};
use crate::sim::{TrialResult, run_trial, trial_seed};
use crate::tactile::{SkinLayout, TactileSensor};

/// When to take the picture.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Moment {
    /// The last step of the approach: the open hand at the object.
    Approach,
    /// The last step of the close: fingers stalled on the object, pads loaded.
    Closed,
    /// The last step of the lift and hold.
    Lifted,
    /// After this many steps of the trial (1 is after the first).
    Step(usize),
}

impl Moment {
    /// In words, for messages.
    pub fn describe(self) -> String {
        match self {
            Moment::Approach => "the end of the approach".into(),
            Moment::Closed => "the end of the close".into(),
            Moment::Lifted => "the end of the lift and hold".into(),
            Moment::Step(n) => format!("step {n}"),
        }
    }

    fn matches(self, view: &StepView) -> bool {
        match self {
            Moment::Approach => view.phase == Phase::Approach,
            Moment::Closed => view.phase == Phase::Close,
            Moment::Lifted => matches!(view.phase, Phase::Lift | Phase::Hold),
            Moment::Step(n) => view.step == n,
        }
    }
}

/// The world and skin at a moment of a trial.
pub struct Captured {
    /// The world, lab frame.
    pub snapshot: Snapshot,
    /// Every taxel's reading, kPa (layout order).
    pub taxels: Vec<f32>,
    /// Joint positions.
    pub joints: Vec<f32>,
    /// The solver's contacts between the hand and the target object at that step, lab frame.
    pub contacts: Vec<HandContact>,
    /// Step number.
    pub step: usize,
    /// Simulated time, s.
    pub time: f32,
    /// Phase of that step.
    pub phase: Phase,
    /// How the whole trial ended.
    pub result: TrialResult,
}

/// What one matching step showed.
struct Seen {
    snapshot: Snapshot,
    taxels: Vec<f32>,
    joints: Vec<f32>,
    contacts: Vec<HandContact>,
    step: usize,
    time: f32,
    phase: Phase,
}

/// The skin in the loop, and a copy of the world whenever a moment matches (the last match wins).
struct Capture<'a> {
    sensor: TactileSensor<'a>,
    moments: &'a [Moment],
    got: Vec<Option<Seen>>,
}

impl StepObserver for Capture<'_> {
    fn observe(&mut self, view: &StepView) -> Flow {
        let flow = self.sensor.observe(view);
        for (m, slot) in self.moments.iter().zip(&mut self.got) {
            if m.matches(view) {
                *slot = Some(Seen {
                    snapshot: view.world.snapshot(),
                    taxels: self.sensor.last.values.clone(),
                    joints: view.joints.to_vec(),
                    contacts: view.contacts.to_vec(),
                    step: view.step,
                    time: view.time,
                    phase: view.phase,
                });
            }
        }
        flow
    }
}

/// Run trial `index` of `scene` and capture `moment`. The error says why there is no such
/// moment (an invalid pre-grasp, a trial that never lifted, a step past its end).
pub fn capture(
    scene: &Scene,
    hand: &HandModel,
    objects: &[ObjectModel],
    layout: &SkinLayout,
    index: usize,
    moment: Moment,
) -> Result<Captured, String> {
    let (mut shots, result) = capture_all(scene, hand, objects, layout, index, &[moment]);
    shots.pop().flatten().ok_or_else(|| {
        format!(
            "trial {index} has no {} to show: it ended {} after {} steps ({})",
            moment.describe(),
            result.outcome.name(),
            result.steps,
            result.reason
        )
    })
}

/// Run trial `index` of `scene` once and capture every moment of `moments` that occurs (`None`
/// for one that does not), with how the trial ended.
pub fn capture_all(
    scene: &Scene,
    hand: &HandModel,
    objects: &[ObjectModel],
    layout: &SkinLayout,
    index: usize,
    moments: &[Moment],
) -> (Vec<Option<Captured>>, TrialResult) {
    let setup = TrialSetup {
        scene,
        hand,
        objects,
        record: false,
    };
    let seed = trial_seed(scene.seed, index);
    // As `grasplab run` does: a palm-pad approach needs the skin to end it.
    let palm = scene.controller.approach_stop == ApproachStop::PalmPads;
    let mut capture = Capture {
        sensor: TactileSensor::new(hand, layout, scene.target, seed, false).stop_on_palm_contact(palm),
        moments,
        got: (0..moments.len()).map(|_| None).collect(),
    };
    let result = run_trial(&setup, index, &mut capture);
    let shots = capture
        .got
        .into_iter()
        .map(|seen| {
            seen.map(|seen| Captured {
                snapshot: seen.snapshot,
                taxels: seen.taxels,
                joints: seen.joints,
                contacts: seen.contacts,
                step: seen.step,
                time: seen.time,
                phase: seen.phase,
                result: result.clone(),
            })
        })
        .collect();
    (shots, result)
}
