//! Where the main job's grasps come from. Under the default protocol, `pose-uncertainty` (after
//! Dang & Allen 2014, "Stable grasping under pose uncertainty using tactile feedback"), a
//! planner has planned grasps on each object's exact model at the pose it believes the object
//! stands in, and the object stands elsewhere: each episode draws one planned grasp and an
//! error of the true pose against the believed one (a shift in the support plane, each axis
//! N(0, sigma_xy), and a turn about the vertical, N(0, sigma_yaw)). The hand goes to the
//! planned grasp relative to the believed pose, approaches guarded and closes on the object
//! where it really is. The older protocol, `random-pregrasp`, draws blind pre-grasps around the
//! object instead ([`crate::experience::initial`]).
//!
//! Every draw of an episode comes from its seed alone, which does not depend on the method: for
//! episode i every method gets the same planned grasp and the same pose error (common random
//! numbers), so the methods can be compared pair by pair.

use serde::{Deserialize, Serialize};

pub use crate::experience::planned::{
    PlannedGrasps, PlannedStart, PoseDraw, PoseSigma, draw, plan_grasps, planned_start, with_planned_trial,
};

/// How the main job's episodes start.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum ProtocolName {
    /// A planned grasp executed on an object that is not quite where the planner believed.
    PoseUncertainty,
    /// Blind pre-grasps drawn uniformly around the object (the protocol before
    /// pose uncertainty).
    RandomPregrasp,
}

impl ProtocolName {
    /// The name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            ProtocolName::PoseUncertainty => "pose-uncertainty",
            ProtocolName::RandomPregrasp => "random-pregrasp",
        }
    }
}

/// The protocol and its pose error.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Protocol {
    /// Which.
    pub name: ProtocolName,
    /// Standard deviation of the object's shift along each support-plane axis, m.
    pub sigma_xy: f32,
    /// Standard deviation of the object's turn about the vertical, rad.
    pub sigma_yaw: f32,
    /// Planned grasps per object (the best by epsilon with distinct poses).
    pub planned_grasps: usize,
    /// Hand poses the planning stage samples per object.
    pub plan_samples: usize,
}

/// The pose error's default, m: calibrated on method (a) alone with `grasplab bench calibrate`
/// (the sigma where its mean success over the benchmark objects is closest to 50 %).
pub const DEFAULT_SIGMA_XY: f32 = 0.005;

/// The yaw error per metre of shift error in calibration, rad/m (5 degrees per cm).
pub const YAW_PER_SHIFT: f32 = 5.0 * std::f32::consts::PI / 180.0 / 0.01;

/// Hand poses the planning stage samples per object by default (the default database's).
pub const PLAN_SAMPLES: usize = 4000;

/// Planned grasps per object by default.
pub const PLANNED_GRASPS: usize = 20;

impl Protocol {
    /// The pose error's sigmas.
    pub fn sigma(&self) -> PoseSigma {
        PoseSigma {
            xy: self.sigma_xy,
            yaw: self.sigma_yaw,
        }
    }
}

impl Default for Protocol {
    fn default() -> Self {
        Protocol {
            name: ProtocolName::PoseUncertainty,
            sigma_xy: DEFAULT_SIGMA_XY,
            sigma_yaw: DEFAULT_SIGMA_XY * YAW_PER_SHIFT,
            planned_grasps: PLANNED_GRASPS,
            plan_samples: PLAN_SAMPLES,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experience::adjust::{preshape_with_dofs, record_pose};
    use crate::experience::kinematic::KinematicHand;
    use crate::experience::planned::*;
    use crate::experience::planner::PlanSettings;
    use crate::model::builtin::builtin_hand;
    use crate::model::generated;
    use crate::model::scene::Scene;
    use crate::model::{HandModel, ObjectModel};
    use crate::sim::trial::object_poses;
    use crate::tactile::SkinLayout;
    use rapier3d::math::Vector;

    fn planned() -> (HandModel, ObjectModel, PlannedGrasps) {
        let hand = builtin_hand("barrett").unwrap();
        let object = generated::build("bottle-0.9").unwrap();
        let layout = SkinLayout::new(&hand);
        let khand = KinematicHand::new(&hand, &layout);
        let settings = PlanSettings {
            samples: 300,
            ..PlanSettings::default()
        };
        let p = plan_grasps(&khand, &object, &settings, 1, 5);
        (hand, object, p)
    }

    #[test]
    fn planned_grasps_are_the_best_distinct_ones() {
        let (_, _, p) = planned();
        assert!(!p.grasps.is_empty() && p.grasps.len() <= 5, "{} grasps", p.grasps.len());
        assert!(p.kept >= p.grasps.len());
        for w in p.grasps.windows(2) {
            assert!(w[0].epsilon >= w[1].epsilon, "best first");
        }
        for (i, a) in p.grasps.iter().enumerate() {
            for b in &p.grasps[..i] {
                let (x, y) = (record_pose(a), record_pose(b));
                assert!(
                    (x.translation - y.translation).length() >= DISTINCT_SHIFT
                        || x.rotation.angle_between(y.rotation).to_degrees() >= DISTINCT_TURN_DEG
                );
            }
        }
    }

    #[test]
    fn sigma_zero_executes_the_planned_grasp_exactly() {
        let (hand, object, p) = planned();
        let protocol = Protocol {
            sigma_xy: 0.0,
            sigma_yaw: 0.0,
            ..Protocol::default()
        };
        let d = draw(42, p.grasps.len(), protocol.sigma());
        assert_eq!((d.shift, d.yaw), ([0.0, 0.0], 0.0));
        let g = &p.grasps[d.grasp];
        let s = planned_start(&hand, &object, g, &d, 0.6, 42).expect("a planned grasp starts clear");
        let believed = object_poses(&Scene::on_table(&hand.name, &object.name, 42))[0];
        assert_eq!(
            object_poses(&s.scene)[0],
            believed,
            "the object stands where the planner believed"
        );
        assert_eq!(s.x_w_planned, believed * record_pose(g));
        let axis = s.x_w_start.rotation * Vector::Z;
        let reached = s.x_w_start.translation + axis * s.scene.controller.approach_distance;
        assert!((reached - s.x_w_planned.translation).length() < 1e-6);
        let base = Scene::on_table(&hand.name, &object.name, 42)
            .controller
            .approach_distance;
        assert_eq!(
            s.scene.controller.approach_distance, base,
            "no extra back-off where nothing is in the way"
        );
        assert_eq!(s.x_w_start.rotation, s.x_w_planned.rotation);
        assert_eq!(s.preshape, preshape_with_dofs(&hand, &g.dofs));
    }

    /// The believed pose turned into the true one by `error`, written out apart from the scene's
    /// object placement it checks.
    fn true_pose(believed: rapier3d::math::Pose, error: &PoseDraw) -> rapier3d::math::Pose {
        rapier3d::math::Pose::from_parts(
            believed.translation + Vector::new(error.shift[0], error.shift[1], 0.0),
            rapier3d::math::Rotation::from_rotation_z(error.yaw) * believed.rotation,
        )
    }

    #[test]
    fn an_error_moves_the_object_not_the_hand() {
        let (hand, object, p) = planned();
        let protocol = Protocol {
            sigma_xy: 0.02,
            sigma_yaw: 0.2,
            ..Protocol::default()
        };
        let d = draw(7, p.grasps.len(), protocol.sigma());
        assert!(d.shift[0] != 0.0 && d.yaw != 0.0);
        let zero = draw(7, p.grasps.len(), PoseSigma { xy: 0.0, yaw: 0.0 });
        assert_eq!(d.grasp, zero.grasp, "the sigma scales the error, the grasp drawn stays");
        let s = planned_start(&hand, &object, &p.grasps[d.grasp], &d, 0.6, 7).expect("starts");
        let believed = object_poses(&Scene::on_table(&hand.name, &object.name, 7))[0];
        assert!((object_poses(&s.scene)[0].translation - true_pose(believed, &d).translation).length() < 1e-6);
        assert_eq!(s.x_w_planned, believed * record_pose(&p.grasps[d.grasp]));
    }
}
