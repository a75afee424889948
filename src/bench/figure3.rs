//! The Figure 3 protocol of Dang & Allen in the dynamic world: on each benchmark object, initial
//! grasps from uniformly sampled palm pitch, yaw, roll, approach depth and spread, closed; then
//! up to five consecutive adjustments of every grasp not yet stable; after the initial grasp and
//! after each adjustment, the shares of grasps with epsilon > 0 and epsilon > 0.1. Beside the
//! experience adjustment, a baseline of random adjustments whose sizes (rotation angle,
//! translation, DOF change) are drawn from the experience adjustments made on the same object,
//! from the same initial grasps, so the gain is measured rather than assumed.

use std::time::Instant;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::math::{Pose, Rotation, Vector};
use rayon::prelude::*;
use serde::Serialize;

use crate::assess::epsilon_now;
use crate::experience::adjust::{AdjustSettings, Adjuster, Adjustment, preshape_with_dofs};
use crate::experience::apply::{Applied, ApplySettings, apply_adjustment};
use crate::experience::initial::with_initial_trial;
use crate::experience::planner::{sample_seed, selected_dofs};
use crate::model::{HandModel, ObjectModel};
use crate::sim::World;
use crate::sim::controller;
use crate::sim::script::trial_seed;
use crate::sim::trial::{Diverged, StepObserver, Trial};
use crate::tactile::contact_set::contact_set;
use crate::tactile::{SkinLayout, TactileSensor};

/// The seven benchmark objects: instances of the database's kinds at scales the database does
/// not hold (it has sizes s = 0.8, m = 1.0 and l = 1.25), so the benchmark measures how
/// experience generalises to objects it has not seen.
pub const BENCHMARK_OBJECTS: [&str; 7] = [
    "mug-0.7",
    "mug-0.9",
    "bottle-0.7",
    "bottle-0.9",
    "vase-0.7",
    "vase-0.9",
    "bottle-1.1",
];

/// The benchmark's default [`AdjustSettings::neighbour_epsilon_min`]: half as much again as the
/// stable threshold, 0.1. Measured (dynamic, links, seeds 1-5): 1.86 / 2.02 / 2.03 / 1.79 /
/// 2.02x after five with every grasp, 2.02 / 2.09 / 2.27 / 1.92 / 2.20x with this; in the
/// kinematic world (seeds 1 / 2) 0.13, 0.15 and 0.17 all gained 0.1-0.2.
pub const NEIGHBOUR_EPSILON_MIN: f64 = 0.15;

/// The benchmark's settings.
#[derive(Clone, Debug, Serialize)]
pub struct BenchSettings {
    /// The objects.
    pub objects: Vec<String>,
    /// Initial grasps per object.
    pub grasps_per_object: usize,
    /// Consecutive adjustments after the initial grasp.
    pub adjustments: usize,
    /// Seed of every draw.
    pub seed: u64,
    /// A grasp with epsilon above this is stable and is not adjusted further.
    pub stable_epsilon: f64,
    /// Initial palm pitch from straight down (min, max), degrees.
    pub pitch_deg: [f32; 2],
    /// Initial approach depth past the near surface (min, max), m.
    pub depth: [f32; 2],
    /// Algorithm 1.
    pub adjust: AdjustSettings,
    /// Applying an adjustment.
    #[serde(skip)]
    pub apply: ApplySettings,
    /// Also run the re-close reference ([`Method::Reclose`]).
    pub reclose: bool,
    /// Where the grasps are made: the simulation, or GraspIt's kinematic world.
    pub world: BenchWorld,
}

/// Where the benchmark's grasps are made.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BenchWorld {
    /// The Rapier simulation: the object on the table moves, settles and can fall; epsilon of
    /// the dynamic contacts.
    #[default]
    Dynamic,
    /// The paper's (GraspIt's): the object fixed on the table, every grasp the kinematic
    /// closing, epsilon of its touching links ([`Bench::kinematic_episode`]).
    Kinematic,
}

impl Default for BenchSettings {
    fn default() -> Self {
        BenchSettings {
            objects: BENCHMARK_OBJECTS.iter().map(|s| s.to_string()).collect(),
            grasps_per_object: 100,
            adjustments: 5,
            seed: 1,
            stable_epsilon: 0.1,
            pitch_deg: [0.0, 90.0],
            depth: [-0.02, 0.03],
            adjust: AdjustSettings::default(),
            apply: ApplySettings::default(),
            reclose: false,
            world: BenchWorld::Dynamic,
        }
    }
}

/// How a grasp is adjusted.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Algorithm 1 over the experience database.
    Experience,
    /// Random adjustments of the experience adjustments' sizes.
    Random,
    /// No adjustment: the same grasp opened, backed off and closed again in place (what any
    /// re-grasp gains, the floor both adjustments stand on).
    Reclose,
}

/// The size of one adjustment, what the random baseline draws.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AdjustSize {
    /// Rotation angle, rad.
    pub angle: f32,
    /// Translation, m.
    pub shift: f32,
    /// Change of each selected DOF, rad.
    pub dof_change: Vec<f32>,
}

/// One question put to Algorithm 1: the actual grasp's tactile contacts (palm frame, m), its
/// selected DOFs and the seed.
#[derive(Clone, Debug, PartialEq)]
pub struct AdjustQuery {
    /// Activated taxel centres, palm frame, m.
    pub contacts: Vec<[f32; 3]>,
    /// Selected DOF values, rad.
    pub dofs: Vec<f32>,
    /// The seed of the perturbations.
    pub seed: u64,
}

/// One initial grasp and its adjustments.
#[derive(Clone, Debug, Serialize)]
pub struct Episode {
    /// The object.
    pub object: String,
    /// Episode index on the object.
    pub index: usize,
    /// The method.
    pub method: Method,
    /// Epsilon after the initial grasp and after each adjustment (0: no force closure or no
    /// contact); empty when no initial pre-grasp started clear.
    pub epsilon: Vec<f64>,
    /// Activated taxels at the end of each close.
    pub taxels: Vec<usize>,
    /// Hand bodies touching the object at the end of each close.
    pub links: Vec<usize>,
    /// Adjustments computed (grasps already stable are not adjusted).
    pub adjusted: usize,
    /// Of those, identities (no perturbation came closer than its neighbour, or no contact).
    pub identity: usize,
    /// Of those, grasps with an empty contact set (no activated taxel, nor a touching link when
    /// links count: nothing to look up, the identity).
    pub no_contacts: usize,
    /// Of those, where the hand could not start behind the goal (the same grasp was re-closed).
    pub blocked: usize,
    /// Of the blocked, where the same grasp could not be started from either (the object had
    /// moved into the open hand's way) and was re-closed re-aimed at where the object lies now.
    pub reaimed: usize,
    /// Milliseconds per adjustment computed (Algorithm 1; 0 for the random baseline).
    pub adjust_ms: Vec<f64>,
    /// Perturbed grasps synthesised per adjustment.
    pub evaluated: Vec<usize>,
    /// The sizes of the adjustments made.
    pub sizes: Vec<AdjustSize>,
    /// What Algorithm 1 was asked each time (contacts, DOFs, seed), to time it again alone.
    #[serde(skip)]
    pub queries: Vec<AdjustQuery>,
    /// Why the episode stopped early (a physics blow-up), if it did; later epsilons are 0.
    pub failed: Option<String>,
}

impl Episode {
    /// An episode with nothing recorded yet.
    pub fn new(object: &str, index: usize, method: Method) -> Episode {
        Episode {
            object: object.to_string(),
            index,
            method,
            epsilon: Vec::new(),
            taxels: Vec::new(),
            links: Vec::new(),
            adjusted: 0,
            identity: 0,
            no_contacts: 0,
            blocked: 0,
            reaimed: 0,
            adjust_ms: Vec::new(),
            evaluated: Vec::new(),
            sizes: Vec::new(),
            queries: Vec::new(),
            failed: None,
        }
    }

    /// Record a kinematic grasp's stage: its epsilon, activated taxels and touching links.
    pub(super) fn record(&mut self, epsilon: f64, grasp: &crate::experience::kinematic::KinematicGrasp) {
        self.epsilon.push(epsilon);
        self.taxels.push(grasp.contacts.len());
        self.links.push(grasp.links.len());
    }
}

/// What the benchmark shares with every episode.
pub struct Bench<'a> {
    /// The hand.
    pub hand: &'a HandModel,
    /// Its skin layout.
    pub layout: &'a SkinLayout,
    /// The objects, in settings order.
    pub objects: Vec<ObjectModel>,
    /// Algorithm 1 over the database.
    pub adjuster: &'a Adjuster<'a>,
    /// The settings.
    pub settings: BenchSettings,
}

/// The last grasp whose taxels touched the object: palm frame and object pose (lab), the
/// selected DOFs and the tactile contacts.
struct Touch {
    palm: Pose,
    object: Pose,
    dofs: Vec<f32>,
    contacts: Vec<[f32; 3]>,
}

/// The grasp an adjustment starts from (palm, DOFs, contacts): this one when its taxels touch
/// the object (or when none has yet), else the last one that did, re-aimed at where the object
/// lies now, as the episode controller does: a grasp that closed on nothing has no contacts to
/// look up, and adjusting it blindly moves the hand further away (measured: 39 % of adjustments
/// had no contacts, 15 % with this).
fn adjust_from(
    last: &mut Option<Touch>,
    palm: Pose,
    object_now: Pose,
    dofs: &[f32],
    contacts: Vec<[f32; 3]>,
) -> (Pose, Vec<f32>, Vec<[f32; 3]>) {
    match last {
        Some(t) if contacts.is_empty() => (
            object_now * t.object.inverse() * t.palm,
            t.dofs.clone(),
            t.contacts.clone(),
        ),
        _ => {
            *last = Some(Touch {
                palm,
                object: object_now,
                dofs: dofs.to_vec(),
                contacts: contacts.clone(),
            });
            (palm, dofs.to_vec(), contacts)
        }
    }
}

/// Close the grasp whose palm frame was `x_grasp` (lab) again, where it was, when the object
/// lay at `object_then`; where the open hand cannot start there any more (the object tipped or
/// slid into its way as the fingers let go), the same grasp relative to where the object lies
/// now, as the episodes do, rather than end the episode. Whether it was re-aimed comes back.
/// Measured on seeds 1-3 (100 grasps per object): episodes ended early, experience 72 / 58 / 70
/// -> 42 / 28 / 30, random 95 / 84 / 93 -> 60 / 42 / 41; the mean ratio after five adjustments
/// moved within its noise (1.60 / 1.67 / 1.75 -> 1.61 / 1.68 / 1.76).
pub fn close_again(
    trial: &mut Trial,
    x_grasp: Pose,
    object_then: Pose,
    dofs: &[f32],
    apply: &ApplySettings,
    observer: &mut dyn StepObserver,
) -> Result<(Applied, bool), Diverged> {
    let stay = Adjustment::identity(dofs);
    let applied = apply_adjustment(trial, x_grasp, &stay, apply, observer)?;
    if !matches!(applied, Applied::Blocked(_)) {
        return Ok((applied, false));
    }
    let object_now = trial.world().object_pose(trial.setup().scene.target);
    let reaimed = object_now * object_then.inverse() * x_grasp;
    // The object may lie in the way of every start near it: this last try also starts up to
    // four times farther back, from where the guarded approach stops at the first touch.
    let farther = ApplySettings {
        behind: 4.0 * apply.behind,
        ..*apply
    };
    Ok((apply_adjustment(trial, reaimed, &stay, &farther, observer)?, true))
}

/// A uniformly random unit vector.
fn unit(rng: &mut ChaCha8Rng) -> Vector {
    let [x, y, z]: [f32; 3] = rng.sample(rand_distr::UnitSphere);
    Vector::new(x, y, z)
}

/// A random adjustment with a size drawn from `pool`: a uniformly random rotation axis and
/// translation direction, each DOF changed by the drawn amount in a random direction.
pub fn random_adjustment(pool: &[AdjustSize], dofs: &[f32], rng: &mut ChaCha8Rng) -> Adjustment {
    let mut adj = Adjustment::identity(dofs);
    if pool.is_empty() {
        return adj;
    }
    let size = &pool[rng.random_range(0..pool.len())];
    let rotation = Rotation::from_axis_angle(unit(rng), size.angle);
    let shift = unit(rng) * size.shift;
    adj.goal = Pose::from_parts(shift, rotation);
    for (v, d) in adj.dofs.iter_mut().zip(&size.dof_change) {
        let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        *v += sign * d.abs();
    }
    adj
}

impl Bench<'_> {
    /// The adjustment `method` makes of a grasp with contact set `contacts` and selected DOFs
    /// `dofs`, counted in `episode` (an empty set, Algorithm 1's time, perturbed grasps and
    /// question, identities, the adjustment's size), with the selected DOFs it really sets
    /// (clamped to their range). Both worlds ask the same way.
    pub(super) fn adjustment_for(
        &self,
        episode: &mut Episode,
        method: Method,
        pool: &[AdjustSize],
        contacts: &[[f32; 3]],
        dofs: &[f32],
        step_seed: u64,
    ) -> (Adjustment, Vec<f32>) {
        episode.no_contacts += usize::from(contacts.is_empty());
        let adjustment = match method {
            Method::Experience => {
                let t = Instant::now();
                let adj = self.adjuster.adjust(contacts, dofs, step_seed);
                // A grasp without contacts asks nothing: it is not timed.
                if !contacts.is_empty() {
                    episode.adjust_ms.push(t.elapsed().as_secs_f64() * 1000.0);
                    episode.evaluated.push(adj.evaluated);
                    episode.queries.push(AdjustQuery {
                        contacts: contacts.to_vec(),
                        dofs: dofs.to_vec(),
                        seed: step_seed,
                    });
                }
                adj
            }
            Method::Random => {
                let mut rng = ChaCha8Rng::seed_from_u64(step_seed);
                random_adjustment(pool, dofs, &mut rng)
            }
            Method::Reclose => Adjustment::identity(dofs),
        };
        // What the adjustment really does, after the DOFs are clamped to their range.
        let goal_dofs = selected_dofs(self.hand, &preshape_with_dofs(self.hand, &adjustment.dofs));
        episode.adjusted += 1;
        if adjustment.goal == Pose::IDENTITY && goal_dofs == dofs {
            episode.identity += 1;
        }
        episode.sizes.push(AdjustSize {
            angle: adjustment.angle(),
            shift: adjustment.shift(),
            dof_change: goal_dofs.iter().zip(dofs).map(|(g, d)| g - d).collect(),
        });
        (adjustment, goal_dofs)
    }

    /// Run episode `index` on object `o` with `method` (`pool`: the sizes the random baseline
    /// draws from).
    pub fn episode(&self, o: usize, index: usize, method: Method, pool: &[AdjustSize]) -> Episode {
        let s = &self.settings;
        let object = &self.objects[o];
        let mut episode = Episode::new(&object.name, index, method);
        let seed = sample_seed(s.seed, &object.name, index as u64);
        let friction = crate::model::scene::PhysicsSpec::default().hand_friction;
        let ran = with_initial_trial(
            self.hand,
            object,
            s.pitch_deg,
            s.depth,
            friction,
            seed,
            |trial, start| {
                let mut sensor = TactileSensor::new(self.hand, self.layout, 0, seed, false);
                let mut dofs = selected_dofs(self.hand, &start.pregrasp.preshape);
                (|| -> Result<(), Diverged> {
                    let (mut x_grasp, _) = controller::approach_and_close(trial, &mut sensor)?;
                    let mut eps = epsilon_now(trial, object);
                    episode.epsilon.push(eps);
                    episode.taxels.push(sensor.last.contacts.len());
                    episode.links.push(World::touching_bodies(trial.contacts()).len());
                    let mut last_touch = None;
                    for a in 0..s.adjustments {
                        if eps > s.stable_epsilon {
                            episode.epsilon.push(eps);
                            episode.taxels.push(episode.taxels[a]);
                            episode.links.push(episode.links[a]);
                            continue;
                        }
                        let contacts = contact_set(trial, &sensor, s.adjust.link_contacts);
                        let object_now = trial.world().object_pose(trial.setup().scene.target);
                        let (palm, from_dofs, contacts) =
                            adjust_from(&mut last_touch, x_grasp, object_now, &dofs, contacts);
                        (x_grasp, dofs) = (palm, from_dofs);
                        let step_seed = trial_seed(seed, a + 1);
                        let (adjustment, goal_dofs) =
                            self.adjustment_for(&mut episode, method, pool, &contacts, &dofs, step_seed);
                        let mut applied = apply_adjustment(trial, x_grasp, &adjustment, &s.apply, &mut sensor)?;
                        if let Applied::Blocked(_) = applied {
                            // The goal cannot be started from: close again where the grasp was.
                            episode.blocked += 1;
                            let reaimed;
                            (applied, reaimed) = close_again(trial, x_grasp, object_now, &dofs, &s.apply, &mut sensor)?;
                            episode.reaimed += usize::from(reaimed);
                        } else {
                            dofs = goal_dofs;
                        }
                        match applied {
                            Applied::Closed { palm, .. } => {
                                x_grasp = palm;
                                eps = epsilon_now(trial, object);
                            }
                            Applied::Blocked(why) => return Err(Diverged(format!("cannot re-pose the hand: {why}"))),
                        }
                        episode.epsilon.push(eps);
                        episode.taxels.push(sensor.last.contacts.len());
                        episode.links.push(World::touching_bodies(trial.contacts()).len());
                    }
                    Ok(())
                })()
            },
        );
        let Some(result) = ran else {
            return episode;
        };
        if let Err(Diverged(why)) = result {
            episode.failed = Some(why);
            episode.epsilon.resize(s.adjustments + 1, 0.0);
            episode.taxels.resize(s.adjustments + 1, 0);
            episode.links.resize(s.adjustments + 1, 0);
        }
        episode
    }

    /// Every episode of object `o`, experience first, then the random baseline drawing its
    /// sizes from the experience adjustments, then (when asked) the re-close reference; in
    /// index order whatever the thread count.
    pub fn object_episodes(&self, o: usize, progress: &(dyn Fn() + Sync)) -> ObjectEpisodes {
        let n = self.settings.grasps_per_object;
        let run = |method: Method, pool: &[AdjustSize]| -> Vec<Episode> {
            (0..n)
                .into_par_iter()
                .map(|i| {
                    let e = match self.settings.world {
                        BenchWorld::Dynamic => self.episode(o, i, method, pool),
                        BenchWorld::Kinematic => self.kinematic_episode(o, i, method, pool),
                    };
                    progress();
                    e
                })
                .collect()
        };
        let experience = run(Method::Experience, &[]);
        let pool: Vec<AdjustSize> = experience.iter().flat_map(|e| e.sizes.iter().cloned()).collect();
        let random = run(Method::Random, &pool);
        let reclose = if self.settings.reclose {
            run(Method::Reclose, &[])
        } else {
            Vec::new()
        };
        ObjectEpisodes {
            experience,
            random,
            reclose,
        }
    }
}

/// One object's episodes, per method.
pub struct ObjectEpisodes {
    /// With experience adjustments.
    pub experience: Vec<Episode>,
    /// With random adjustments.
    pub random: Vec<Episode>,
    /// Re-closed in place (empty unless [`BenchSettings::reclose`]).
    pub reclose: Vec<Episode>,
}

/// Shares of stable grasps after the initial grasp and each adjustment.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Shares {
    /// Share with epsilon > 0.
    pub epsilon_positive: Vec<f64>,
    /// Share with epsilon > 0.1.
    pub epsilon_above_0_1: Vec<f64>,
}

impl Shares {
    /// The shares over the episodes that had an initial grasp.
    pub fn of(episodes: &[Episode], stages: usize) -> Shares {
        let valid: Vec<&Episode> = episodes.iter().filter(|e| !e.epsilon.is_empty()).collect();
        let n = valid.len().max(1) as f64;
        let share = |k: usize, above: f64| valid.iter().filter(|e| e.epsilon[k] > above).count() as f64 / n;
        Shares {
            epsilon_positive: (0..stages).map(|k| share(k, 0.0)).collect(),
            epsilon_above_0_1: (0..stages).map(|k| share(k, 0.1)).collect(),
        }
    }

    /// The mean of several objects' shares.
    pub fn mean(all: &[&Shares]) -> Shares {
        let n = all.len().max(1) as f64;
        let stages = all.first().map_or(0, |s| s.epsilon_positive.len());
        let avg = |f: &dyn Fn(&Shares) -> &Vec<f64>| {
            (0..stages)
                .map(|k| all.iter().map(|s| f(s)[k]).sum::<f64>() / n)
                .collect()
        };
        Shares {
            epsilon_positive: avg(&|s| &s.epsilon_positive),
            epsilon_above_0_1: avg(&|s| &s.epsilon_above_0_1),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_adjustment_starts_from_the_last_grasp_that_touched_re_aimed_at_the_object() {
        let at = |x: f32, y: f32, z: f32| Pose::from_translation(Vector::new(x, y, z));
        let mut last = None;
        // No grasp has touched yet: this one, as it is.
        let (palm, dofs, c) = adjust_from(&mut last, at(0.0, 0.0, 0.3), at(0.0, 0.0, 0.0), &[0.1], vec![]);
        assert_eq!((palm, dofs, c), (at(0.0, 0.0, 0.3), vec![0.1], vec![]));
        // A touching grasp: itself.
        let touched = vec![[0.01, 0.0, 0.02]];
        let (palm, dofs, c) = adjust_from(&mut last, at(0.0, 0.1, 0.2), at(0.0, 0.0, 0.0), &[0.2], touched.clone());
        assert_eq!((palm, dofs, c), (at(0.0, 0.1, 0.2), vec![0.2], touched.clone()));
        // Then one that closed on nothing after the object slid 5 cm along x: the touching
        // grasp, moved with the object.
        let (palm, dofs, c) = adjust_from(&mut last, at(0.3, 0.3, 0.3), at(0.05, 0.0, 0.0), &[0.7], vec![]);
        assert!(
            (palm.translation - Vector::new(0.05, 0.1, 0.2)).length() < 1e-6,
            "{palm:?}"
        );
        assert_eq!((dofs, c), (vec![0.2], touched));
    }

    /// A Barrett top grasp of bottle-m closed in its trial: `f` gets the trial, its sensor, the
    /// spread and the palm frame the close ended at.
    fn with_top_grasp(f: impl FnOnce(&mut Trial, &mut TactileSensor, Vec<f32>, Pose)) {
        let hand = crate::model::builtin::builtin_hand("barrett").unwrap();
        let layout = SkinLayout::new(&hand);
        let object = crate::model::generated::build("bottle-m").unwrap();
        let ran = with_initial_trial(&hand, &object, [0.0, 0.0], [0.0, 0.0], 0.5, 4, |trial, start| {
            let mut sensor = TactileSensor::new(&hand, &layout, 0, 4, false);
            let dofs = selected_dofs(&hand, &start.pregrasp.preshape);
            let (x_grasp, _) = controller::approach_and_close(trial, &mut sensor).unwrap();
            f(trial, &mut sensor, dofs, x_grasp);
        });
        assert!(ran.is_some(), "the top grasp starts clear");
    }

    /// `x` moved `depth` along its approach axis.
    fn deeper(x: Pose, depth: f32) -> Pose {
        Pose::from_parts(x.translation + x.rotation * Vector::Z * depth, x.rotation)
    }

    #[test]
    fn a_grasp_the_hand_cannot_close_again_where_it_was_is_closed_re_aimed_at_the_object() {
        let apply = ApplySettings::default();
        with_top_grasp(|trial, sensor, dofs, x_clear| {
            let target = trial.setup().scene.target;
            let object_now = trial.world().object_pose(target);
            // A record of the grasp half a metre deeper, below the table: the open hand cannot
            // start there, however far behind.
            let x_inside = deeper(x_clear, 0.5);
            let stay = Adjustment::identity(&dofs);
            let there = apply_adjustment(trial, x_inside, &stay, &apply, sensor).unwrap();
            assert!(matches!(there, Applied::Blocked(_)), "{there:?}");
            // Recorded when the bottle lay where that was its grasp: the same grasp relative to
            // where the bottle lies now is the clear one.
            let object_then = x_inside * x_clear.inverse() * object_now;
            let (applied, reaimed) = close_again(trial, x_inside, object_then, &dofs, &apply, sensor).unwrap();
            assert!(reaimed);
            let Applied::Closed { palm, .. } = applied else {
                panic!("{applied:?}");
            };
            assert!(
                (palm.translation - x_clear.translation).length() < 0.02,
                "{palm:?} {x_clear:?}"
            );
            // A grasp the hand can close again where it was is not re-aimed.
            let object_now = trial.world().object_pose(target);
            let (again, reaimed) = close_again(trial, palm, object_now, &dofs, &apply, sensor).unwrap();
            assert!(!reaimed);
            assert!(matches!(again, Applied::Closed { .. }), "{again:?}");
        });
    }

    #[test]
    fn a_re_aimed_grasp_the_hand_cannot_start_near_is_approached_from_farther_back() {
        let apply = ApplySettings::default();
        with_top_grasp(|trial, sensor, dofs, x_grasp| {
            let target = trial.setup().scene.target;
            let object_now = trial.world().object_pose(target);
            // Re-aimed 6 cm into the bottle: from 1-4 cm behind the open hand would start
            // inside it; from 8 cm it starts clear and its guarded approach stops on the bottle.
            let x_inside = deeper(x_grasp, 0.5);
            let goal = deeper(x_grasp, 0.06);
            let object_then = x_inside * goal.inverse() * object_now;
            let (applied, reaimed) = close_again(trial, x_inside, object_then, &dofs, &apply, sensor).unwrap();
            assert!(reaimed);
            let Applied::Closed { palm, touched, .. } = applied else {
                panic!("{applied:?}");
            };
            assert!(touched, "stopped on contact");
            assert!((palm.translation - goal.translation).length() > 0.03, "{palm:?}");
        });
    }

    #[test]
    fn a_contact_set_with_links_adds_one_point_per_touching_link_near_the_palm() {
        with_top_grasp(|trial, sensor, _, _| {
            let taxels = contact_set(trial, sensor, false);
            assert_eq!(taxels.len(), sensor.last.contacts.len());
            let links = World::touching_bodies(trial.contacts()).len();
            assert!(links >= 2, "the top grasp touches with {links} links");
            let set = contact_set(trial, sensor, true);
            assert_eq!(set.len(), taxels.len() + links);
            assert_eq!(set[..taxels.len()], taxels[..]);
            // Palm frame: the links touch within the hand's reach of the palm, not at the
            // bottle's place in the lab.
            for p in &set[taxels.len()..] {
                let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
                assert!(r < 0.2, "{p:?}");
            }
        });
    }

    #[test]
    fn a_random_adjustment_has_a_size_of_the_pool_in_a_random_direction() {
        let pool = vec![AdjustSize {
            angle: 0.2,
            shift: 0.01,
            dof_change: vec![-0.1],
        }];
        let mut axes = Vec::new();
        for seed in 0..20 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let a = random_adjustment(&pool, &[0.5], &mut rng);
            assert!((a.angle() - 0.2).abs() < 1e-4, "{}", a.angle());
            assert!((a.shift() - 0.01).abs() < 1e-6);
            assert!((a.dofs[0] - 0.5).abs() > 0.099 && (a.dofs[0] - 0.5).abs() < 0.101);
            axes.push(a.goal.rotation.to_axis_angle().0);
        }
        // Directions differ from draw to draw, both DOF signs occur.
        assert!(axes.windows(2).any(|w| w[0].dot(w[1]) < 0.5));
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        assert_eq!(random_adjustment(&[], &[0.5], &mut rng), Adjustment::identity(&[0.5]));
    }

    #[test]
    fn shares_count_episodes_with_an_initial_grasp() {
        let ep = |eps: Vec<f64>| Episode {
            epsilon: eps,
            ..Episode::new("o", 0, Method::Experience)
        };
        let eps = [ep(vec![0.0, 0.05]), ep(vec![0.05, 0.2]), ep(vec![0.2, 0.2]), ep(vec![])];
        let s = Shares::of(&eps, 2);
        assert_eq!(s.epsilon_positive, vec![2.0 / 3.0, 1.0]);
        assert_eq!(s.epsilon_above_0_1, vec![1.0 / 3.0, 2.0 / 3.0]);
        let m = Shares::mean(&[&s, &Shares::of(&eps[2..3], 2)]);
        assert_eq!(
            m.epsilon_above_0_1,
            vec![(1.0 / 3.0 + 1.0) / 2.0, (2.0 / 3.0 + 1.0) / 2.0]
        );
    }
}
