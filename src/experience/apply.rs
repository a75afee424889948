//! Section 4.3 of Dang & Allen: applying a hand adjustment in the dynamic world. Open the
//! fingers, back off, set the selected DOFs and go to a pose behind the goal with the goal
//! orientation (a re-pose of the steerable trial), approach the goal guarded, stop on contact
//! or at the goal, close.

use rapier3d::math::{Pose, Vector};

use super::adjust::{Adjustment, adjusted_palm, preshape_with_dofs};
use crate::sim::controller::{self, CloseEnd, CloseSpec, Guard};
use crate::sim::trial::{Diverged, StepObserver, Trial};

pub use super::adjust::BACK_OFF;

/// Where the open hand is re-posed behind an adjustment's goal, as multiples of the distance
/// asked for: there first, then nearer (the path near the goal is the likeliest to be clear, the
/// grasp was reached along it), then farther.
pub const START_SCALES: [f32; 6] = [1.0, 0.6, 0.4, 0.2, 2.0, 4.0];

/// How an adjustment is carried out.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ApplySettings {
    /// How far the open hand backs off along its approach before it re-poses, m.
    pub back_off: f32,
    /// How far behind the goal the re-posed hand starts its guarded approach, m (the paper's
    /// 5 cm; [`BACK_OFF`] by default); where the hand would start in contact there, 0.6, 0.4 and 0.2 times as far are
    /// tried, then 2 and 4 times.
    pub behind: f32,
    /// Longest opening, s.
    pub open_time: f32,
    /// Re-aim the goal at the object when it moved while the hand opened and backed off (it
    /// tipped or slid): the adjustment is a change of the hand pose relative to the object, and
    /// a perception system would see where the object lies now. The paper's kinematic world
    /// needs no such thing: nothing moves there.
    pub follow_object: bool,
}

impl Default for ApplySettings {
    fn default() -> Self {
        ApplySettings {
            back_off: BACK_OFF,
            behind: BACK_OFF,
            open_time: 0.6,
            follow_object: false,
        }
    }
}

impl ApplySettings {
    /// These settings backing off `distance` and starting the guarded approach as far behind
    /// the goal.
    pub fn with_back_off(self, distance: f32) -> ApplySettings {
        ApplySettings {
            back_off: distance,
            behind: distance,
            ..self
        }
    }
}

/// What became of an adjustment.
#[derive(Clone, Debug, PartialEq)]
pub enum Applied {
    /// The hand reached the goal (or touched on the way) and closed.
    Closed {
        /// How the close ended.
        close: CloseEnd,
        /// The palm frame at the end of the approach, lab.
        palm: Pose,
        /// Whether the guarded approach stopped on contact before the goal.
        touched: bool,
    },
    /// The hand could not start behind the goal: why. It is open and backed off.
    Blocked(String),
}

/// Apply `adjustment` to the grasp whose palm frame was `x_w_grasp` (lab, where it closed):
/// open, back off, re-pose behind the goal with the goal's orientation and DOFs, approach
/// guarded, close. Every step is shown to `observer`.
pub fn apply_adjustment(
    trial: &mut Trial,
    x_w_grasp: Pose,
    adjustment: &Adjustment,
    settings: &ApplySettings,
    observer: &mut dyn StepObserver,
) -> Result<Applied, Diverged> {
    let setup = trial.setup();
    let c = &setup.scene.controller;
    let target = setup.scene.target;
    let x_object_grasp = trial.world().object_pose(target);
    controller::open(trial, settings.open_time, c.stall_speed, observer)?;
    controller::back_off(trial, settings.back_off, c.approach_speed, observer)?;
    // An object wedged between the fingers may follow the hand: back off further until free.
    for _ in 0..3 {
        if !trial.world().hand_touches_objects() {
            break;
        }
        controller::back_off(trial, settings.back_off, c.approach_speed, observer)?;
    }

    let x_w_grasp = if settings.follow_object {
        trial.world().object_pose(target) * x_object_grasp.inverse() * x_w_grasp
    } else {
        x_w_grasp
    };
    let goal = adjusted_palm(x_w_grasp, adjustment);
    let preshape = preshape_with_dofs(setup.hand, &adjustment.dofs);
    let axis = goal.rotation * Vector::Z;
    // The path near the goal is the likeliest to be clear (the grasp was reached along it):
    // where the open hand cannot start `behind` the goal, it tries nearer starts, then farther.
    let mut why = String::new();
    let mut placed = None;
    for scale in START_SCALES {
        let behind = settings.behind * scale;
        let start = Pose::from_parts(goal.translation - axis * behind, goal.rotation);
        match trial.repose(start, &preshape) {
            Ok(()) => {
                placed = Some(behind);
                break;
            }
            Err(e) => why = e,
        }
    }
    let Some(behind) = placed else {
        return Ok(Applied::Blocked(why));
    };
    let ended = controller::approach(trial, axis, behind, c.approach_speed, Guard::Anything, observer)?;
    let palm = trial.palm_frame();
    let close = controller::close(trial, CloseSpec::of(c), observer)?;
    Ok(Applied::Closed {
        close,
        palm,
        touched: ended == controller::Ended::Touched,
    })
}
