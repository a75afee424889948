//! Confirming a planned grasp in the dynamic world: the kinematic closing holds the object
//! still, the simulation does not, and on some objects (the mugs, whose handle the fingers push
//! on) the two disagree about which grasps are stable. A grasp the planner would keep is closed
//! again in Rapier, from the same pose relative to the object, the way the benchmarks close
//! theirs (guarded approach from the scene's approach distance behind it, force-limited close),
//! and graded by the epsilon of the contacts the solver reports.

use rapier3d::math::{Pose, Vector};

use crate::assess::epsilon_now;
use crate::model::scene::Scene;
use crate::model::{HandModel, ObjectModel};
use crate::sim::controller;
use crate::sim::trial::{NoObserver, Trial, TrialSetup, object_poses};

/// The epsilon of closing the hand dynamically at `x_o_palm` (the palm frame in the object's
/// frame, the object standing on the default table) with the pre-shape `preshape`; 0 when the
/// open hand cannot start behind it (1, 2 or 4 times the approach distance), the close touches
/// nothing or the physics blows up.
pub fn dynamic_epsilon(hand: &HandModel, object: &ObjectModel, x_o_palm: Pose, preshape: &[f32], seed: u64) -> f64 {
    let scene = Scene::on_table(&hand.name, &object.name, seed);
    let setup = TrialSetup {
        scene: &scene,
        hand,
        objects: std::slice::from_ref(object),
        record: false,
    };
    let goal = object_poses(&scene)[scene.target] * x_o_palm;
    let axis = goal.rotation * Vector::Z;
    let reach = scene.controller.approach_distance;
    let c = &scene.controller;
    for scale in [1.0, 2.0, 4.0] {
        let behind = reach * scale;
        let start = Pose::from_parts(goal.translation - axis * behind, goal.rotation);
        let Ok(mut trial) = Trial::new(&setup, start, preshape) else {
            continue;
        };
        // The approach goes a little past the goal: the kinematic grasp stopped at its first
        // touch, which the solver's contact margin may place a hair farther on.
        let closed = controller::approach(
            &mut trial,
            axis,
            behind + 0.005,
            c.approach_speed,
            controller::Guard::Anything,
            &mut NoObserver,
        )
        .and_then(|_| controller::close(&mut trial, controller::CloseSpec::of(c), &mut NoObserver));
        return match closed {
            Ok(_) => epsilon_now(&trial, object),
            Err(_) => 0.0,
        };
    }
    0.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experience::adjust::{preshape_with_dofs, record_pose};
    use crate::experience::kinematic::{KinematicHand, Target};
    use crate::experience::planner::{PlanSettings, SampleOutcome, plan_sample};
    use crate::model::builtin::builtin_hand;
    use crate::model::generated;
    use crate::tactile::SkinLayout;

    #[test]
    fn planned_grasps_mostly_hold_when_closed_dynamically() {
        let hand = builtin_hand("barrett").unwrap();
        let layout = SkinLayout::new(&hand);
        let khand = KinematicHand::new(&hand, &layout);
        let obj = generated::build("bottle-m").unwrap();
        let settings = PlanSettings::default();
        let target = Target::new(&obj, settings.kinematic.support);
        let (mut kept, mut confirmed) = (0, 0);
        for sample in 0..200 {
            if let SampleOutcome::Kept(r) = plan_sample(&khand, &target, &settings, 4, sample) {
                kept += 1;
                let preshape = preshape_with_dofs(&hand, &r.dofs);
                let e = dynamic_epsilon(&hand, &obj, record_pose(&r), &preshape, 4);
                confirmed += usize::from(e > settings.epsilon_min);
            }
        }
        assert!(kept >= 3, "kept {kept}");
        // The bottle is where the closings agree best (95-98 % on epsilon > 0.1).
        assert!(2 * confirmed > kept, "{confirmed} of {kept} confirmed");
        // Far from the object, nothing is touched.
        let away = Pose::from_parts(Vector::new(0.0, 0.0, 1.0), Pose::IDENTITY.rotation);
        let open = preshape_with_dofs(&hand, &[]);
        assert_eq!(dynamic_epsilon(&hand, &obj, away, &open, 4), 0.0);
    }
}
