//! The planner that fills the experience database: hand poses sampled around each object
//! (approach direction, roll, approach depth, aim offset, pre-shape), closed kinematically,
//! graded by epsilon, kept above a threshold. Every sample has its own seed, so a sample's
//! grasp does not depend on which batch, thread or shard computed it.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::math::{Pose, Vector};
use serde::{Deserialize, Serialize};

use super::confirm::dynamic_epsilon;
use super::kinematic::{KinematicGrasp, KinematicHand, KinematicParams, Target, kinematic_quality};
use super::record::GraspRecord;
use crate::model::hand::ActuatorRole;
use crate::model::scene::ExplicitGrasp;
use crate::model::{HandModel, ObjectModel};
use crate::sim::sampler::palm_pose;
use crate::sim::script::trial_seed;
use crate::sim::trial::pose7;

/// How hand poses are sampled and grasps kept. Part of a database's identity: a resumed build
/// must use the same settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlanSettings {
    /// Hand poses sampled per object.
    pub samples: usize,
    /// Samples per batch: the unit committed to the database, resumed and sharded.
    pub batch: usize,
    /// Keep grasps with epsilon above this.
    pub epsilon_min: f64,
    /// Approach angle from straight down (min, max), degrees; above 90 comes from below the
    /// horizontal, which a table allows only a little.
    pub pitch_deg: [f32; 2],
    /// Palm depth past the object's near surface (min, max), m; the hand backs off along the
    /// approach when the open hand would penetrate.
    pub depth: [f32; 2],
    /// Aim offset across the approach (+/-), m.
    pub offset: f32,
    /// Local search steps for a force-closure grasp below the threshold.
    pub refine_steps: usize,
    /// How far behind its goal the guarded approach of a sample starts, m. Left out of the
    /// written settings at its default ([`APPROACH_REACH`]), which settings without it read:
    /// databases built before it was a setting still resume, and keep their cache key.
    #[serde(skip_serializing_if = "is_default_reach")]
    pub approach_reach: f32,
    /// Keep only grasps that also pass the threshold closed in the dynamic world (see
    /// [`super::confirm`]). Left out of the written settings when off, as it is by default.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub confirm_dynamic: bool,
    /// The kinematic closing.
    pub kinematic: KinematicParams,
}

impl Default for PlanSettings {
    fn default() -> Self {
        PlanSettings {
            samples: 4000,
            batch: 100,
            epsilon_min: 0.1,
            pitch_deg: [0.0, 95.0],
            depth: [-0.02, 0.03],
            offset: 0.015,
            refine_steps: 12,
            approach_reach: APPROACH_REACH,
            confirm_dynamic: false,
            kinematic: KinematicParams::default(),
        }
    }
}

/// A sampled hand pose relative to the object.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PoseSample {
    /// Approach angle from straight down, degrees.
    pub pitch_deg: f32,
    /// Approach azimuth, degrees.
    pub yaw_deg: f32,
    /// Roll about the approach, degrees.
    pub roll_deg: f32,
    /// Palm depth past the near surface, m.
    pub depth: f32,
    /// Aim offset across the approach, palm frame x and y, m.
    pub offset: [f32; 2],
    /// Pre-shape value per actuator (the default for closing actuators).
    pub preshape: Vec<f32>,
}

impl PoseSample {
    /// This pose as a scene's explicit pre-grasp (the aim offset is not part of one).
    pub fn explicit(&self, hand: &HandModel) -> ExplicitGrasp {
        ExplicitGrasp {
            pitch_deg: self.pitch_deg,
            yaw_deg: self.yaw_deg,
            roll_deg: self.roll_deg,
            depth: self.depth,
            preshape: hand
                .actuators
                .iter()
                .zip(&self.preshape)
                .map(|(a, &v)| (a.name.clone(), v))
                .collect(),
        }
    }

    /// The palm frame in the object frame.
    pub fn x_o_palm(&self, object: &ObjectModel) -> Pose {
        let offset = Vector::new(self.offset[0], self.offset[1], 0.0);
        palm_pose(
            object,
            Pose::IDENTITY,
            [self.pitch_deg, self.yaw_deg, self.roll_deg],
            self.depth,
            offset,
        )
    }
}

/// Draw a pose: uniform in every parameter, pre-shape actuators uniform in their range.
pub fn sample_pose(hand: &HandModel, settings: &PlanSettings, rng: &mut ChaCha8Rng) -> PoseSample {
    let span = |r: [f32; 2], rng: &mut ChaCha8Rng| {
        if r[1] > r[0] {
            rng.random_range(r[0]..=r[1])
        } else {
            r[0]
        }
    };
    let pitch_deg = span(settings.pitch_deg, rng);
    let yaw_deg = rng.random_range(0.0..360.0);
    let roll_deg = rng.random_range(0.0..360.0);
    let depth = span(settings.depth, rng);
    let o = settings.offset;
    let offset = [span([-o, o], rng), span([-o, o], rng)];
    let preshape = hand
        .actuators
        .iter()
        .map(|a| match a.role {
            ActuatorRole::Preshape => {
                let [lo, hi] = a.preshape_range;
                span([lo.min(hi), hi.max(lo)], rng)
            }
            ActuatorRole::Close => a.preshape,
        })
        .collect();
    PoseSample {
        pitch_deg,
        yaw_deg,
        roll_deg,
        depth,
        offset,
        preshape,
    }
}

/// A stable hash of a name (FNV-1a), so each object's samples have their own seeds.
pub fn name_hash(name: &str) -> u64 {
    crate::hash::fnv1a(name.bytes())
}

/// The seed of sample `sample` of `object` in a build with `seed`.
pub fn sample_seed(seed: u64, object: &str, sample: u64) -> u64 {
    trial_seed(seed ^ name_hash(object), sample as usize)
}

/// How far behind its goal the guarded approach of a sample starts by default, m: past any
/// object's reach, so the open fingertips stop on whatever they meet first. Starting where the
/// benchmarks' trials start (3 cm behind their pre-grasp, `db build --approach-reach 0.03`)
/// keeps 2.8x the grasps (3,377 against 1,205 in the default build) but did not move Figure 3:
/// 1.50 / 1.71 / 1.78 times the initial share after five adjustments on seeds 1-3, against
/// 1.60 / 1.67 / 1.75.
pub const APPROACH_REACH: f32 = 0.4;

fn is_default_reach(reach: &f32) -> bool {
    *reach == APPROACH_REACH
}

/// What became of one sample.
#[derive(Clone, Debug)]
pub enum SampleOutcome {
    /// Kept: epsilon above the threshold.
    Kept(Box<GraspRecord>),
    /// Closed, but epsilon at or below the threshold.
    Weak(f64),
    /// The open hand penetrates the table (or the object, after backing off).
    Blocked,
    /// Above the threshold kinematically, but not when closed in the dynamic world: the
    /// dynamic epsilon (only with [`PlanSettings::confirm_dynamic`]).
    Unconfirmed(f64),
}

/// The selected DOF values of a pre-shape.
pub fn selected_dofs(hand: &HandModel, preshape: &[f32]) -> Vec<f32> {
    hand.selected_dofs.iter().map(|&a| preshape[a]).collect()
}

/// Plan one sample: draw its pose, approach it guarded from afar (stopping at the first touch),
/// close kinematically, grade.
pub fn plan_sample(
    khand: &KinematicHand,
    target: &Target,
    settings: &PlanSettings,
    seed: u64,
    sample: u64,
) -> SampleOutcome {
    let hand = khand.hand;
    let object = target.object;
    let own_seed = sample_seed(seed, &object.name, sample);
    let mut rng = ChaCha8Rng::seed_from_u64(own_seed);
    let mut pose = sample_pose(hand, settings, &mut rng);
    let Some((mut x_o_palm, mut g, mut epsilon)) = try_pose(khand, target, settings, &pose) else {
        return SampleOutcome::Blocked;
    };
    // A force-closure grasp below the threshold is refined by a short local search (random
    // steps kept when epsilon grows), as GraspIt's planners refine promising grasps.
    if epsilon > 0.0 {
        for _ in 0..settings.refine_steps {
            if epsilon > settings.epsilon_min {
                break;
            }
            let step = perturb(hand, &pose, &mut rng);
            if let Some((x, gs, e)) = try_pose(khand, target, settings, &step)
                && e > epsilon
            {
                (pose, x_o_palm, g, epsilon) = (step, x, gs, e);
            }
        }
    }
    if epsilon <= settings.epsilon_min || g.contacts.is_empty() {
        return SampleOutcome::Weak(epsilon);
    }
    if settings.confirm_dynamic {
        let dynamic = dynamic_epsilon(hand, object, x_o_palm, &pose.preshape, own_seed);
        if dynamic <= settings.epsilon_min {
            return SampleOutcome::Unconfirmed(dynamic);
        }
    }
    let volume = kinematic_quality(object, &g, &settings.kinematic, true)
        .volume
        .unwrap_or(0.0);
    SampleOutcome::Kept(Box::new(GraspRecord {
        object: object.name.clone(),
        sample,
        pose: pose7(&x_o_palm),
        dofs: selected_dofs(hand, &pose.preshape),
        joints: g.joints,
        taxels: g.taxels,
        contacts: g.contacts,
        epsilon,
        volume,
    }))
}

/// Approach a pose guarded and close there: the palm frame reached, the grasp and its epsilon;
/// `None` when the hand is blocked.
pub fn try_pose(
    khand: &KinematicHand,
    target: &Target,
    settings: &PlanSettings,
    pose: &PoseSample,
) -> Option<(Pose, KinematicGrasp, f64)> {
    let goal = pose.x_o_palm(target.object);
    let (x, g) = khand.approach_and_close(
        target,
        goal,
        &pose.preshape,
        settings.approach_reach,
        &settings.kinematic,
    )?;
    let g = g.ok()?;
    let e = kinematic_quality(target.object, &g, &settings.kinematic, false).epsilon;
    Some((x, g, e))
}

/// A small random step from a pose: a few degrees, millimetres and a tenth of a radian.
fn perturb(hand: &HandModel, pose: &PoseSample, rng: &mut ChaCha8Rng) -> PoseSample {
    let mut p = pose.clone();
    let mut jitter = |v: &mut f32, r: f32| *v += rng.random_range(-r..=r);
    jitter(&mut p.pitch_deg, 8.0);
    jitter(&mut p.yaw_deg, 8.0);
    jitter(&mut p.roll_deg, 15.0);
    jitter(&mut p.depth, 0.008);
    jitter(&mut p.offset[0], 0.005);
    jitter(&mut p.offset[1], 0.005);
    for (a, v) in hand.actuators.iter().zip(p.preshape.iter_mut()) {
        if a.role == ActuatorRole::Preshape {
            let [lo, hi] = a.preshape_range;
            jitter(v, 0.1);
            *v = v.clamp(lo.min(hi), hi.max(lo));
        }
    }
    p
}

/// Counts of a batch's outcomes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct BatchCounts {
    /// Kept grasps.
    pub kept: usize,
    /// Closed but too weak.
    pub weak: usize,
    /// Blocked poses.
    pub blocked: usize,
    /// Kept kinematically, not confirmed dynamically.
    pub unconfirmed: usize,
}

/// Plan samples `batch * size .. (batch + 1) * size` (capped at the settings' sample count).
pub fn plan_batch(
    khand: &KinematicHand,
    target: &Target,
    settings: &PlanSettings,
    seed: u64,
    batch: u64,
) -> (Vec<GraspRecord>, BatchCounts) {
    let size = settings.batch.max(1) as u64;
    let end = ((batch + 1) * size).min(settings.samples as u64);
    let mut kept = Vec::new();
    let mut counts = BatchCounts::default();
    for sample in batch * size..end {
        match plan_sample(khand, target, settings, seed, sample) {
            SampleOutcome::Kept(r) => {
                counts.kept += 1;
                kept.push(*r);
            }
            SampleOutcome::Weak(_) => counts.weak += 1,
            SampleOutcome::Blocked => counts.blocked += 1,
            SampleOutcome::Unconfirmed(_) => counts.unconfirmed += 1,
        }
    }
    (kept, counts)
}

/// Batches per object.
pub fn batch_count(settings: &PlanSettings) -> u64 {
    (settings.samples as u64).div_ceil(settings.batch.max(1) as u64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::builtin::builtin_hand;
    use crate::model::generated;
    use crate::tactile::SkinLayout;

    fn kept(settings: &PlanSettings, seed: u64, samples: std::ops::Range<u64>) -> Vec<GraspRecord> {
        let hand = builtin_hand("barrett").unwrap();
        let layout = SkinLayout::new(&hand);
        let khand = KinematicHand::new(&hand, &layout);
        let obj = generated::build("bottle-s").unwrap();
        let target = Target::new(&obj, settings.kinematic.support);
        samples
            .filter_map(|s| match plan_sample(&khand, &target, settings, seed, s) {
                SampleOutcome::Kept(r) => Some(*r),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn a_sample_is_its_seed_and_index_alone() {
        let settings = PlanSettings::default();
        let a = kept(&settings, 9, 0..60);
        assert!(!a.is_empty(), "bottle-s keeps some grasps");
        // The same samples planned again, in another order and batch split, are the same grasps.
        let mut b = kept(&settings, 9, 30..60);
        b.splice(0..0, kept(&settings, 9, 0..30));
        assert_eq!(a, b);
        // Another seed, other grasps.
        assert_ne!(a, kept(&settings, 10, 0..60));
    }

    #[test]
    fn kept_grasps_pass_the_threshold_and_carry_contacts() {
        let settings = PlanSettings::default();
        for r in kept(&settings, 9, 0..60) {
            assert!(r.epsilon > settings.epsilon_min, "{}", r.epsilon);
            assert!(!r.contacts.is_empty());
            assert_eq!(r.taxels.len(), 96);
            assert_eq!(r.joints.len(), 8);
            assert_eq!(r.dofs.len(), 1);
            let q = &r.pose[3..];
            let norm: f32 = q.iter().map(|v| v * v).sum::<f32>().sqrt();
            assert!((norm - 1.0).abs() < 1e-4);
        }
    }

    #[test]
    fn the_approach_reach_is_written_only_when_it_is_not_the_default() {
        let default = serde_json::to_string(&PlanSettings::default()).unwrap();
        assert!(!default.contains("approach_reach"), "{default}");
        let back: PlanSettings = serde_json::from_str(&default).unwrap();
        assert_eq!(back.approach_reach, APPROACH_REACH);
        let near = PlanSettings {
            approach_reach: 0.03,
            ..PlanSettings::default()
        };
        let written = serde_json::to_string(&near).unwrap();
        assert!(written.contains("\"approach_reach\":0.03"), "{written}");
        assert_eq!(serde_json::from_str::<PlanSettings>(&written).unwrap(), near);
    }

    #[test]
    fn the_dynamic_confirmation_is_written_only_when_on() {
        let default = serde_json::to_string(&PlanSettings::default()).unwrap();
        assert!(!default.contains("confirm_dynamic"), "{default}");
        assert!(!serde_json::from_str::<PlanSettings>(&default).unwrap().confirm_dynamic);
        let on = PlanSettings {
            confirm_dynamic: true,
            ..PlanSettings::default()
        };
        let written = serde_json::to_string(&on).unwrap();
        assert!(written.contains("\"confirm_dynamic\":true"), "{written}");
        assert_eq!(serde_json::from_str::<PlanSettings>(&written).unwrap(), on);
    }

    #[test]
    fn confirmed_grasps_are_the_kinematic_ones_that_also_hold_dynamically() {
        let hand = builtin_hand("barrett").unwrap();
        let layout = SkinLayout::new(&hand);
        let khand = KinematicHand::new(&hand, &layout);
        // The mug is where the two closings disagree most.
        let obj = generated::build("mug-s").unwrap();
        let plain = PlanSettings::default();
        let confirm = PlanSettings {
            confirm_dynamic: true,
            ..PlanSettings::default()
        };
        let target = Target::new(&obj, plain.kinematic.support);
        let (mut confirmed, mut unconfirmed) = (0, 0);
        for sample in 0..200 {
            let a = plan_sample(&khand, &target, &plain, 2, sample);
            match (a, plan_sample(&khand, &target, &confirm, 2, sample)) {
                (SampleOutcome::Kept(k), SampleOutcome::Kept(c)) => {
                    assert_eq!(k, c, "a confirmed grasp is the kinematic grasp");
                    confirmed += 1;
                }
                (SampleOutcome::Kept(_), SampleOutcome::Unconfirmed(e)) => {
                    assert!(e <= confirm.epsilon_min, "{e}");
                    unconfirmed += 1;
                }
                (SampleOutcome::Kept(_), other) => panic!("sample {sample}: kept, then {other:?}"),
                (_, SampleOutcome::Kept(_) | SampleOutcome::Unconfirmed(_)) => {
                    panic!("sample {sample}: confirmed a grasp the kinematic planner did not keep")
                }
                _ => {}
            }
        }
        assert!(
            confirmed > 0 && unconfirmed > 0,
            "confirmed {confirmed}, unconfirmed {unconfirmed}"
        );
    }

    #[test]
    fn the_approach_starts_at_the_reach() {
        let hand = builtin_hand("barrett").unwrap();
        let layout = SkinLayout::new(&hand);
        let khand = KinematicHand::new(&hand, &layout);
        let obj = generated::build("bottle-s").unwrap();
        let target = Target::new(&obj, true);
        let near = PlanSettings {
            approach_reach: 0.03,
            ..PlanSettings::default()
        };
        // From 3 cm back the open fingers of some poses start inside the bottle, which an
        // approach from 40 cm avoids: it stops at the first touch, never nearer the goal than
        // one that starts nearer.
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let (mut near_blocked, mut far_blocked, mut deeper) = (0, 0, 0);
        for _ in 0..40 {
            let pose = sample_pose(&hand, &near, &mut rng);
            let goal = pose.x_o_palm(&obj).translation;
            let reached =
                |s: &PlanSettings| try_pose(&khand, &target, s, &pose).map(|(x, _, _)| (x.translation - goal).length());
            match (reached(&near), reached(&PlanSettings::default())) {
                (Some(n), Some(f)) => {
                    assert!(n <= f + 1e-3, "near {n} m from the goal, far {f} m");
                    deeper += usize::from(n + 0.01 < f);
                }
                (n, f) => {
                    (near_blocked, far_blocked) = (
                        near_blocked + usize::from(n.is_none()),
                        far_blocked + usize::from(f.is_none()),
                    )
                }
            }
        }
        assert!(
            near_blocked > far_blocked,
            "blocked: near {near_blocked}, far {far_blocked}"
        );
        assert!(deeper > 0, "no pose reached deeper from 3 cm");
    }
}
