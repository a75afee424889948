//! Figure 3 in GraspIt's world, the paper's: the benchmark object stays fixed on the table,
//! every grasp (the initial one and each adjusted one) is the kinematic closing, and epsilon is
//! the kinematic grasp's. Nothing moves or settles, so it measures Algorithm 1's localisation
//! alone, without the dynamic world's pushes and drops, several times faster than the dynamic
//! benchmark. The initial pre-grasps and seeds, the stable threshold, the random baseline and
//! the outputs are the dynamic benchmark's.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rapier3d::math::{Pose, Vector};

use super::figure3::{AdjustSize, Bench, Episode, Method};
use crate::experience::adjust::{adjusted_palm, link_points, preshape_with_dofs};
use crate::experience::apply::START_SCALES;
use crate::experience::kinematic::{KinematicGrasp, Target, kinematic_quality};
use crate::experience::planner::{PlanSettings, sample_pose, sample_seed, selected_dofs};
use crate::model::HandModel;
use crate::sim::script::SUPPORT_CLEARANCE;
use crate::sim::world::{hand_lowest_z, preshape_locks};

/// How far behind a sampled initial pre-grasp its guarded kinematic approach starts, m: the
/// dynamic trials' approach distance (the scene default).
fn initial_reach() -> f32 {
    crate::model::scene::ControllerSpec::default().approach_distance
}

/// The pre-grasp `x_o_palm` (object frame, the table at z = 0) raised, as the dynamic trials
/// raise theirs, until the open hand at the start of its approach clears the table by 2 mm: a
/// pre-grasp low on a small object would otherwise start with the fingers in the table.
fn raised_clear_of_table(hand: &HandModel, x_o_palm: Pose, preshape: &[f32]) -> Pose {
    let axis = x_o_palm.rotation * Vector::Z;
    let start = Pose::from_parts(x_o_palm.translation - axis * initial_reach(), x_o_palm.rotation);
    let lock = crate::model::scene::PhysicsSpec::default().lock_preshape;
    let locks = preshape_locks(hand, preshape, lock);
    let below = SUPPORT_CLEARANCE - hand_lowest_z(hand, start, &locks);
    let mut raised = x_o_palm;
    if below > 0.0 {
        raised.translation.z += below;
    }
    raised
}

/// One kinematic grasp and where it was made (object frame), with its selected DOFs.
#[derive(Clone)]
struct Held {
    palm: Pose,
    dofs: Vec<f32>,
    grasp: KinematicGrasp,
}

impl Bench<'_> {
    /// The contact set Algorithm 1 is asked with for a kinematic grasp: its activated taxels
    /// and, with links, one point per touching link (palm frame).
    fn kinematic_set(&self, h: &Held) -> Vec<[f32; 3]> {
        let mut set: Vec<[f32; 3]> = h.grasp.contacts.iter().map(|c| c.position).collect();
        if self.settings.adjust.link_contacts {
            set.extend(link_points(&h.grasp.links, h.palm));
        }
        set
    }

    /// Episode `index` on object `o` with `method` in the kinematic world (`pool`: the sizes the
    /// random baseline draws from). The initial pre-grasps are drawn as the dynamic benchmark
    /// draws them (the same distribution and seed), raised clear of the table as the dynamic
    /// trials raise them, approached guarded from 3 cm back and closed kinematically; a draw
    /// whose approach is blocked is drawn again (20 draws at most).
    pub fn kinematic_episode(&self, o: usize, index: usize, method: Method, pool: &[AdjustSize]) -> Episode {
        let s = &self.settings;
        let object = &self.objects[o];
        let mut episode = Episode::new(&object.name, index, method);
        let (khand, params) = self.adjuster.kinematic();
        let kin = crate::experience::kinematic::KinematicParams {
            support: true,
            ..params
        };
        let target = Target::new(object, true);
        let seed = sample_seed(s.seed, &object.name, index as u64);
        let plan = PlanSettings {
            pitch_deg: s.pitch_deg,
            depth: s.depth,
            offset: 0.0,
            ..PlanSettings::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let initial = (0..20).find_map(|_| {
            let pose = sample_pose(self.hand, &plan, &mut rng);
            let goal = raised_clear_of_table(self.hand, pose.x_o_palm(object), &pose.preshape);
            let (x, grasp) = khand.approach_and_close(&target, goal, &pose.preshape, initial_reach(), &kin)?;
            let grasp = grasp.ok()?;
            Some(Held {
                palm: x,
                dofs: selected_dofs(self.hand, &pose.preshape),
                grasp,
            })
        });
        let Some(mut now) = initial else {
            return episode;
        };
        let quality = |g: &KinematicGrasp| kinematic_quality(object, g, &kin, false).epsilon.max(0.0);
        let mut eps = quality(&now.grasp);
        episode.record(eps, &now.grasp);
        // The last grasp with something to look up: a grasp that touches nothing says nothing.
        let mut last_touch: Option<Held> = None;
        for a in 0..s.adjustments {
            if eps > s.stable_epsilon {
                episode.record(eps, &now.grasp);
                continue;
            }
            let set = self.kinematic_set(&now);
            let (from, contacts) = match &last_touch {
                Some(t) if set.is_empty() => (t.clone(), self.kinematic_set(t)),
                _ => {
                    last_touch = Some(now.clone());
                    (now.clone(), set)
                }
            };
            let step_seed = crate::sim::script::trial_seed(seed, a + 1);
            let (adjustment, goal_dofs) =
                self.adjustment_for(&mut episode, method, pool, &contacts, &from.dofs, step_seed);
            let preshape = preshape_with_dofs(self.hand, &adjustment.dofs);
            // Applied as the dynamic world applies it: a guarded approach toward the goal from
            // `behind` back (nearer starts first, then farther), then the close.
            let goal = adjusted_palm(from.palm, &adjustment);
            let reached = START_SCALES.iter().find_map(|scale| {
                let (x, grasp) = khand.approach_and_close(&target, goal, &preshape, s.apply.behind * scale, &kin)?;
                let grasp = grasp.ok()?;
                Some(Held {
                    palm: x,
                    dofs: goal_dofs.clone(),
                    grasp,
                })
            });
            match reached {
                Some(h) => now = h,
                // Nothing moved: closing the same grasp again gives the same grasp.
                None => {
                    episode.blocked += 1;
                    now = from;
                }
            }
            eps = quality(&now.grasp);
            episode.record(eps, &now.grasp);
        }
        episode
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::figure3::{BenchSettings, BenchWorld};
    use crate::experience::adjust::{AdjustSettings, Adjuster, Experience};
    use crate::experience::kinematic::{KinematicHand, KinematicParams};
    use crate::experience::planner::{SampleOutcome, plan_sample};
    use crate::model::builtin::builtin_hand;
    use crate::model::generated;
    use crate::tactile::SkinLayout;

    /// Kept planner grasps on bottle-s, as a small experience.
    fn experience(khand: &KinematicHand) -> Experience {
        let obj = generated::build("bottle-s").unwrap();
        let plan = PlanSettings::default();
        let target = Target::new(&obj, plan.kinematic.support);
        let grasps: Vec<_> = (0..300)
            .filter_map(|i| match plan_sample(khand, &target, &plan, 3, i) {
                SampleOutcome::Kept(r) => Some(*r),
                _ => None,
            })
            .take(20)
            .collect();
        let ids = (0..grasps.len() as u64).collect();
        Experience::from_grasps(ids, grasps, "barrett", KinematicParams::default()).unwrap()
    }

    #[test]
    fn the_kinematic_world_closes_the_sampled_pre_grasp_and_a_re_close_in_place_changes_nothing() {
        let hand = builtin_hand("barrett").unwrap();
        let layout = SkinLayout::new(&hand);
        let khand = KinematicHand::new(&hand, &layout);
        let experience = experience(&khand);
        let adjuster = Adjuster::new(&experience, &khand, AdjustSettings::default()).unwrap();
        // A small mug (its low pre-grasps are raised clear of the table) and a tall bottle.
        let names = ["mug-0.7", "bottle-0.9"];
        let settings = BenchSettings {
            objects: names.iter().map(|n| n.to_string()).collect(),
            grasps_per_object: 6,
            adjustments: 3,
            world: BenchWorld::Kinematic,
            ..BenchSettings::default()
        };
        let objects: Vec<_> = names.iter().map(|n| generated::build(n).unwrap()).collect();
        let bench = Bench {
            hand: &hand,
            layout: &layout,
            objects: objects.clone(),
            adjuster: &adjuster,
            settings: settings.clone(),
        };
        let kin = KinematicParams {
            support: true,
            ..KinematicParams::default()
        };
        let plan = PlanSettings {
            pitch_deg: settings.pitch_deg,
            depth: settings.depth,
            offset: 0.0,
            ..PlanSettings::default()
        };
        let (mut grasped, mut moved) = ([0; 2], 0);
        for (o, object) in objects.iter().enumerate() {
            let target = Target::new(object, true);
            for i in 0..settings.grasps_per_object {
                // The initial grasp: the first sampled pre-grasp, raised clear of the table, that
                // approaches clear, closed kinematically; its epsilon the kinematic one.
                let mut rng = ChaCha8Rng::seed_from_u64(sample_seed(settings.seed, &object.name, i as u64));
                let expected = (0..20).find_map(|_| {
                    let pose = sample_pose(&hand, &plan, &mut rng);
                    let goal = raised_clear_of_table(&hand, pose.x_o_palm(object), &pose.preshape);
                    let (_, g) = khand.approach_and_close(&target, goal, &pose.preshape, 0.03, &kin)?;
                    let g = g.ok()?;
                    Some(kinematic_quality(object, &g, &kin, false).epsilon.max(0.0))
                });
                let reclose = bench.kinematic_episode(o, i, Method::Reclose, &[]);
                let Some(expected) = expected else {
                    assert!(reclose.epsilon.is_empty());
                    continue;
                };
                grasped[o] += 1;
                assert_eq!(reclose.epsilon.len(), 4, "the initial grasp and three adjustments");
                assert_eq!(reclose.epsilon[0], expected, "{} episode {i}", object.name);
                // Nothing moves in GraspIt's world: closing the same grasp again is the same grasp.
                assert!(reclose.epsilon.iter().all(|&e| e == expected), "{:?}", reclose.epsilon);
                let exp = bench.kinematic_episode(o, i, Method::Experience, &[]);
                assert_eq!(exp.epsilon[0], expected, "every method starts from the same grasp");
                assert_eq!(
                    exp.epsilon,
                    bench.kinematic_episode(o, i, Method::Experience, &[]).epsilon
                );
                moved += usize::from(exp.epsilon.iter().any(|&e| e != expected));
            }
        }
        assert!(grasped.iter().all(|&n| n > 0), "both objects are grasped: {grasped:?}");
        assert!(moved > 0, "some experience adjustment changes the grasp");
    }
}
