//! The episode benchmark: grasping episodes on the seven benchmark objects (under the protocol of
//! [`super::protocol`]) with (a) no
//! adjustment, (b) random local adjustments, (c) experience adjustments and (d) experience
//! adjustments with the estimator's early stop; per method the lift success and the epsilon
//! shares after 0..N adjustments, the mean attempts, the mean time to the stable decision, the
//! simulated and wall time, and where the time went.
//!
//! The benchmark is a list of independent units (object, method, episode), each with its own
//! seed, so it shards: shard I of N runs every unit whose position is I modulo N, and merging
//! the shards' episodes gives exactly what one run gives.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::figure3::BENCHMARK_OBJECTS;
use super::paired::{Paired, paired_half_width, wilson};
use super::protocol::{PlannedGrasps, Protocol, ProtocolName, draw, planned_start, with_planned_trial};
use crate::episode::controller::{
    CarryStage, EpisodeContext, EpisodeResult, EpisodeSettings, Method, TimeSplit, run_episode,
};
use crate::episode::watch::EpisodeWatch;
use crate::experience::adjust::Adjuster;
use crate::experience::build::Shard;
use crate::experience::initial::with_initial_trial;
use crate::experience::planner::sample_seed;
use crate::model::{HandModel, ObjectModel};
use crate::sim::script::Outcome;
use crate::stability::StabilityModel;
use crate::tactile::{SkinLayout, TactileSensor};

/// Friction coefficient of the hand's surfaces in the benchmark: rubber on plastic or glazed
/// ceramic (the objects' own is [`BENCH_OBJECT_FRICTION`]; the solver takes their mean).
pub const BENCH_HAND_FRICTION: f32 = crate::episode::training::EPISODE_HAND_FRICTION;
/// Friction coefficient of the benchmark objects' surfaces.
pub const BENCH_OBJECT_FRICTION: f32 = crate::episode::training::EPISODE_OBJECT_FRICTION;

/// The benchmark's settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BenchSettings {
    /// The objects.
    pub objects: Vec<String>,
    /// Episodes per object and method.
    pub episodes_per_object: usize,
    /// The methods compared.
    pub methods: Vec<Method>,
    /// Seed of every draw.
    pub seed: u64,
    /// Initial palm pitch from straight down (min, max), degrees.
    pub pitch_deg: [f32; 2],
    /// Initial approach depth past the near surface (min, max), m.
    pub depth: [f32; 2],
    /// Friction coefficient of the hand's surfaces (the solver combines it with the object's
    /// by their mean).
    pub hand_friction: f32,
    /// Where the episodes' grasps come from.
    pub protocol: Protocol,
    /// How episodes run.
    pub episode: EpisodeSettings,
}

impl Default for BenchSettings {
    fn default() -> Self {
        BenchSettings {
            objects: BENCHMARK_OBJECTS.iter().map(|s| s.to_string()).collect(),
            episodes_per_object: 40,
            methods: Method::ALL.to_vec(),
            seed: 1,
            pitch_deg: [0.0, 90.0],
            depth: [-0.02, 0.03],
            hand_friction: BENCH_HAND_FRICTION,
            protocol: Protocol::default(),
            episode: EpisodeSettings {
                confusion: true,
                ..EpisodeSettings::default()
            },
        }
    }
}

/// One episode of the benchmark.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Unit {
    /// Object position in the settings.
    pub object: usize,
    /// The method.
    pub method: Method,
    /// Episode index on the object (the same initial grasp for every method).
    pub index: usize,
}

/// Every unit, object by object, method by method, episode by episode.
pub fn units(s: &BenchSettings) -> Vec<Unit> {
    let mut out = Vec::new();
    for object in 0..s.objects.len() {
        for &method in &s.methods {
            for index in 0..s.episodes_per_object {
                out.push(Unit { object, method, index });
            }
        }
    }
    out
}

/// The units of one shard: those whose position is `shard.index` modulo `shard.count`.
pub fn shard_units(s: &BenchSettings, shard: Shard) -> Vec<Unit> {
    units(s)
        .into_iter()
        .enumerate()
        .filter(|(k, _)| k % shard.count == shard.index)
        .map(|(_, u)| u)
        .collect()
}

/// What every episode of the benchmark shares.
pub struct Bench<'a> {
    /// The hand.
    pub hand: &'a HandModel,
    /// Its skin.
    pub skin: SkinLayout,
    /// The objects, in settings order.
    pub objects: Vec<ObjectModel>,
    /// Each object's planned grasps, in settings order (pose uncertainty; empty otherwise).
    pub planned: Vec<PlannedGrasps>,
    /// The stability model (needed by every method but `none`).
    pub model: Option<&'a StabilityModel>,
    /// Algorithm 1 over the experience (needed by the experience methods).
    pub adjuster: Option<&'a Adjuster<'a>>,
    /// The settings.
    pub settings: BenchSettings,
}

impl Bench<'_> {
    /// Run one unit: the initial grasp of episode `index` on its object (the same for every
    /// method), then the method's loop.
    pub fn run(&self, u: Unit) -> EpisodeResult {
        let s = &self.settings;
        let object = &self.objects[u.object];
        let seed = sample_seed(s.seed, &object.name, u.index as u64);
        let mut r = EpisodeResult::new(&object.name, u.index, seed, u.method);
        let model = if u.method.uses_estimator() { self.model } else { None };
        let ctx = EpisodeContext {
            hand: self.hand,
            object,
            adjuster: self.adjuster,
            settings: &s.episode,
        };
        let sensor = || TactileSensor::new(self.hand, &self.skin, 0, seed, false);
        // Without a start the episode stays empty (not valid).
        match s.protocol.name {
            ProtocolName::RandomPregrasp => {
                let _ = with_initial_trial(
                    self.hand,
                    object,
                    s.pitch_deg,
                    s.depth,
                    s.hand_friction,
                    seed,
                    |trial, start| {
                        let mut watch = EpisodeWatch::new(sensor(), self.hand, model);
                        run_episode(&ctx, u.method, trial, &start.pregrasp.preshape, &mut watch, &mut r);
                    },
                );
            }
            ProtocolName::PoseUncertainty => {
                let Some(planned) = self.planned.get(u.object).filter(|p| !p.grasps.is_empty()) else {
                    return r;
                };
                let d = draw(seed, planned.grasps.len(), s.protocol.sigma());
                r.planned_grasp = Some(d.grasp);
                r.pose_error = Some([d.shift[0], d.shift[1], d.yaw]);
                let Some(start) = planned_start(self.hand, object, &planned.grasps[d.grasp], &d, s.hand_friction, seed)
                else {
                    return r;
                };
                let _ = with_planned_trial(self.hand, object, &start, |trial| {
                    let mut watch = EpisodeWatch::new(sensor(), self.hand, model);
                    run_episode(&ctx, u.method, trial, &start.preshape, &mut watch, &mut r);
                });
            }
        }
        r
    }

    /// Run `units` in parallel (the current rayon pool), in their order whatever the thread
    /// count; `tick` after each.
    pub fn run_all(&self, units: &[Unit], tick: &(dyn Fn() + Sync)) -> Vec<EpisodeResult> {
        units
            .par_iter()
            .map(|&u| {
                let r = self.run(u);
                tick();
                r
            })
            .collect()
    }
}

/// One method's results.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MethodSummary {
    /// The method.
    pub name: String,
    /// Episodes with an initial grasp.
    pub episodes: usize,
    /// Share of episodes holding the object after 0, 1, .. N adjustments (success is `held`).
    pub success: Vec<f64>,
    /// Wilson 95 % interval of each share in `success`, [low, high].
    #[serde(default)]
    pub success_interval: Vec<[f64; 2]>,
    /// Share of episodes holding the object after 0, 1, .. N adjustments: `success` again,
    /// under the name of the outcome it counts.
    #[serde(default)]
    pub held: Vec<f64>,
    /// Share of episodes holding it securely (moved less than 1 cm and 10 degrees in the hand
    /// since the lift began) after 0, 1, .. N adjustments.
    #[serde(default)]
    pub secure: Vec<f64>,
    /// How the episodes that did not end secure ended, after N.
    #[serde(default)]
    pub failures: Failures,
    /// Each episode's outcome after N, by episode index: `1` held, `0` not, `-` no start
    /// (what `--baseline` pairs a run's episodes with).
    #[serde(default)]
    pub outcomes: String,
    /// The estimator's verdicts against what the grasps did (methods that read it).
    #[serde(default)]
    pub verdicts: VerdictCounts,
    /// Share of episodes whose grasp after 0, 1, .. N adjustments has epsilon > 0.1 (an episode
    /// that stopped keeps its last grasp).
    pub epsilon_above_0_1: Vec<f64>,
    /// Mean grasps (closes) per episode.
    pub mean_attempts: f64,
    /// Mean simulated time from the start of an episode to the decision to lift the grasp that
    /// held, over the episodes that held, s (`null`: none held).
    pub mean_decision_time: Option<f64>,
    /// Mean closing time of a grasp, s.
    pub mean_closing_time: f64,
    /// Lifts per episode.
    pub mean_lifts: f64,
    /// Simulated time of all its episodes, s.
    pub sim_time: f64,
    /// Wall time of all its episodes, thread-seconds.
    pub wall_time: f64,
    /// Episodes ended by a physics blow-up.
    pub failed: usize,
}

/// The estimator's verdicts in the loop against whether each grasp held: a lifted grasp's own
/// lift, or for a grasp sent to adjustment the lift of a copy of the world (unknown with
/// `--no-confusion`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct VerdictCounts {
    /// Called stable, and held.
    pub stable_held: usize,
    /// Called stable, and dropped: failing grasps let through.
    pub stable_dropped: usize,
    /// Called unstable, and would have held: grasps adjusted for nothing.
    pub unstable_held: usize,
    /// Called unstable, and would have dropped.
    pub unstable_dropped: usize,
    /// Called unstable and adjusted, without a copy lifted to tell.
    pub unstable_unknown: usize,
}

impl VerdictCounts {
    /// Count the verdicts of `e`'s grasps.
    pub fn add(&mut self, e: &EpisodeResult) {
        for a in &e.attempts {
            let held = match a.lift {
                Some(o) => Some(o == Outcome::Held),
                None => a.would_have_held,
            };
            match (a.verdict, held) {
                (None, _) => {}
                (Some(true), Some(true)) => self.stable_held += 1,
                (Some(true), _) => self.stable_dropped += 1,
                (Some(false), Some(true)) => self.unstable_held += 1,
                (Some(false), Some(false)) => self.unstable_dropped += 1,
                (Some(false), None) => self.unstable_unknown += 1,
            }
        }
    }

    /// Balanced accuracy over the known verdicts (`None` without both kinds of grasp).
    pub fn balanced_accuracy(&self) -> Option<f64> {
        let held = self.stable_held + self.unstable_held;
        let dropped = self.stable_dropped + self.unstable_dropped;
        (held > 0 && dropped > 0)
            .then(|| 0.5 * (self.stable_held as f64 / held as f64 + self.unstable_dropped as f64 / dropped as f64))
    }
}

/// How episodes that did not end secure ended.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Failures {
    /// The last grasp lifted touched nothing.
    pub no_contact: usize,
    /// Lost during the lift and hold.
    pub dropped_in_lift: usize,
    /// Lost during the transport.
    pub dropped_in_transport: usize,
    /// Held to the end, but moved in the hand (not secure).
    pub slipped_but_held: usize,
    /// Ended without a last lift (the hand could not be re-posed).
    pub not_lifted: usize,
    /// A physics blow-up ended the episode.
    pub diverged: usize,
    /// No start: no valid pre-grasp (or planned start) to begin from.
    pub invalid: usize,
}

impl Failures {
    /// The reasons with their names, in report order.
    pub fn parts(&self) -> [(&'static str, usize); 7] {
        [
            ("no_contact", self.no_contact),
            ("dropped_in_lift", self.dropped_in_lift),
            ("dropped_in_transport", self.dropped_in_transport),
            ("slipped_but_held", self.slipped_but_held),
            ("not_lifted", self.not_lifted),
            ("diverged", self.diverged),
            ("invalid", self.invalid),
        ]
    }

    /// Count why `e` did not end secure (nothing when it did).
    pub fn add(&mut self, e: &EpisodeResult) {
        if !e.valid() {
            self.invalid += 1;
            return;
        }
        if let Some(h) = e.held_after {
            if !e.attempts[h].carry.is_some_and(|c| c.secure) {
                self.slipped_but_held += 1;
            }
            return;
        }
        if e.failed.is_some() {
            self.diverged += 1;
            return;
        }
        match e.attempts.iter().rev().find(|a| a.lift.is_some()) {
            Some(a) if a.lift == Some(Outcome::NoContact) => self.no_contact += 1,
            Some(a) if a.carry.and_then(|c| c.dropped_in) == Some(CarryStage::Transport) => {
                self.dropped_in_transport += 1
            }
            Some(a) if e.attempts.last().is_some_and(|l| l.attempt == a.attempt) => self.dropped_in_lift += 1,
            _ => self.not_lifted += 1,
        }
    }
}

/// One object's results, method by method.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObjectSummary {
    /// The object.
    pub object: String,
    /// Its methods' results.
    pub methods: Vec<MethodSummary>,
}

/// Summarise one method's episodes, with `stages` = N + 1 shares.
pub fn summarise_method(method: Method, episodes: &[&EpisodeResult], stages: usize) -> MethodSummary {
    let valid: Vec<&&EpisodeResult> = episodes.iter().filter(|e| e.valid()).collect();
    let n = valid.len().max(1) as f64;
    let share = |f: &dyn Fn(&EpisodeResult) -> bool| valid.iter().filter(|e| f(e)).count() as f64 / n;
    let held: Vec<f64> = valid.iter().filter_map(|e| e.decision_time).map(f64::from).collect();
    let grasps: usize = valid.iter().map(|e| e.attempts.len()).sum();
    let held_within = |e: &EpisodeResult, k: usize| e.held_after.is_some_and(|h| h <= k);
    let success: Vec<f64> = (0..stages).map(|k| share(&|e| held_within(e, k))).collect();
    let mut failures = Failures::default();
    let mut verdicts = VerdictCounts::default();
    for e in episodes {
        failures.add(e);
        verdicts.add(e);
    }
    let mut by_index: Vec<&&EpisodeResult> = episodes.iter().collect();
    by_index.sort_by_key(|e| e.index);
    MethodSummary {
        name: method.name().to_string(),
        episodes: valid.len(),
        success_interval: (0..stages)
            .map(|k| wilson(valid.iter().filter(|e| held_within(e, k)).count(), valid.len(), 1.96))
            .collect(),
        held: success.clone(),
        secure: (0..stages)
            .map(|k| {
                share(&|e| {
                    e.held_after
                        .is_some_and(|h| h <= k && e.attempts[h].carry.is_some_and(|c| c.secure))
                })
            })
            .collect(),
        failures,
        verdicts,
        outcomes: by_index
            .iter()
            .map(|e| match (e.valid(), e.held_after.is_some()) {
                (false, _) => '-',
                (true, true) => '1',
                (true, false) => '0',
            })
            .collect(),
        success,
        epsilon_above_0_1: (0..stages).map(|k| share(&|e| e.epsilon_after(k) > 0.1)).collect(),
        mean_attempts: grasps as f64 / n,
        mean_decision_time: (!held.is_empty()).then(|| held.iter().sum::<f64>() / held.len() as f64),
        mean_closing_time: valid
            .iter()
            .flat_map(|e| e.attempts.iter().map(|a| a.closing_time as f64))
            .sum::<f64>()
            / grasps.max(1) as f64,
        mean_lifts: valid
            .iter()
            .map(|e| e.attempts.iter().filter(|a| a.lift.is_some()).count())
            .sum::<usize>() as f64
            / n,
        sim_time: episodes.iter().map(|e| e.sim_time as f64).sum(),
        wall_time: episodes.iter().map(|e| e.wall_time).sum(),
        failed: episodes.iter().filter(|e| e.failed.is_some()).count(),
    }
}

/// The benchmark's results: per method over all objects, per object, and where the time went.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Each method over every object's episodes.
    pub methods: Vec<MethodSummary>,
    /// Each object.
    pub objects: Vec<ObjectSummary>,
    /// Thread-seconds per part, summed over every episode.
    pub time_split: TimeSplit,
    /// The paired differences after N: experience against none and random, the early stop
    /// against experience (those whose methods ran).
    pub paired: Vec<PairedDifference>,
}

/// One method against another after N adjustments, episode by episode (the same start for
/// both): the difference of success shares and its exact McNemar p-value, over every object and
/// per object.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PairedDifference {
    /// The method.
    pub method: String,
    /// The method it is compared with.
    pub against: String,
    /// Success share of `method` minus that of `against`, over the pairs.
    pub difference: f64,
    /// Two-sided exact McNemar p-value.
    pub p_value: f64,
    /// Pairs where only `method` held.
    pub method_only: usize,
    /// Pairs where only `against` held.
    pub against_only: usize,
    /// Pairs (episodes with a start under both).
    pub pairs: usize,
    /// Half the width of the difference's 95 % interval.
    pub half_width: f64,
    /// Each object.
    pub per_object: Vec<ObjectDifference>,
}

/// A paired difference on one object.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObjectDifference {
    /// The object.
    pub object: String,
    /// Success share of the method minus that of the other, over this object's pairs.
    pub difference: f64,
    /// Two-sided exact McNemar p-value.
    pub p_value: f64,
    /// Pairs.
    pub pairs: usize,
}

/// The pairs the main job tests: (c) against (a) and (b), (d) against (c).
pub const PAIRS: [(Method, Method); 3] = [
    (Method::Experience, Method::None),
    (Method::Experience, Method::Random),
    (Method::ExperienceEarlyStop, Method::Experience),
];

/// Held after N or not, for each episode index with a start under both methods.
fn pair_outcomes(episodes: &[EpisodeResult], a: Method, b: Method, object: Option<&str>) -> (Vec<bool>, Vec<bool>) {
    use std::collections::BTreeMap;
    let mut by: BTreeMap<(&str, usize), [Option<bool>; 2]> = BTreeMap::new();
    for e in episodes
        .iter()
        .filter(|e| e.valid() && object.is_none_or(|o| e.object == o))
    {
        let slot = if e.method == a {
            0
        } else if e.method == b {
            1
        } else {
            continue;
        };
        by.entry((e.object.as_str(), e.index)).or_default()[slot] = Some(e.held_after.is_some());
    }
    by.values().filter_map(|[x, y]| Some(((*x)?, (*y)?))).unzip()
}

/// The paired difference of `a` against `b` over the objects.
pub fn paired_difference(episodes: &[EpisodeResult], objects: &[String], a: Method, b: Method) -> PairedDifference {
    let diff = |x: &[bool], y: &[bool]| {
        let n = x.len().max(1) as f64;
        (x.iter().filter(|&&v| v).count() as f64 - y.iter().filter(|&&v| v).count() as f64) / n
    };
    let (x, y) = pair_outcomes(episodes, a, b, None);
    let p = Paired::of(&x, &y);
    PairedDifference {
        method: a.name().into(),
        against: b.name().into(),
        difference: diff(&x, &y),
        p_value: p.p_value,
        method_only: p.first_only,
        against_only: p.second_only,
        pairs: p.pairs(),
        half_width: paired_half_width(p.first_only, p.second_only, p.pairs()),
        per_object: objects
            .iter()
            .map(|o| {
                let (x, y) = pair_outcomes(episodes, a, b, Some(o));
                let p = Paired::of(&x, &y);
                ObjectDifference {
                    object: o.clone(),
                    difference: diff(&x, &y),
                    p_value: p.p_value,
                    pairs: p.pairs(),
                }
            })
            .collect(),
    }
}

/// Summarise the episodes of a run (or of merged shards).
pub fn summarise(s: &BenchSettings, episodes: &[EpisodeResult]) -> Summary {
    let stages = s.episode.attempts + 1;
    let pick = |m: Method, object: Option<&str>| -> Vec<&EpisodeResult> {
        episodes
            .iter()
            .filter(|e| e.method == m && object.is_none_or(|o| e.object == o))
            .collect()
    };
    let mut split = TimeSplit::default();
    for e in episodes {
        split.add(&e.split);
    }
    Summary {
        methods: s
            .methods
            .iter()
            .map(|&m| summarise_method(m, &pick(m, None), stages))
            .collect(),
        objects: s
            .objects
            .iter()
            .map(|o| ObjectSummary {
                object: o.clone(),
                methods: s
                    .methods
                    .iter()
                    .map(|&m| summarise_method(m, &pick(m, Some(o)), stages))
                    .collect(),
            })
            .collect(),
        time_split: split,
        paired: PAIRS
            .iter()
            .filter(|(a, b)| s.methods.contains(a) && s.methods.contains(b))
            .map(|&(a, b)| paired_difference(episodes, &s.objects, a, b))
            .collect(),
    }
}

/// The main job's targets at the calibrated sigma, each with its figures: (a) between 35 and
/// 65 %; (c) ahead of (a) by at least 15 points after N, McNemar p < 0.01, and on at least 6 of
/// 7 objects; (c) ahead of (b) by at least 5 points, p < 0.05; (d) deciding at least 30 %
/// sooner than (c) with success within 2 points.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Targets {
    /// (a)'s success after N.
    pub baseline_success: f64,
    /// Whether it is between 35 and 65 %.
    pub baseline_in_range: bool,
    /// (c) - (a) after N, and its p-value.
    pub experience_vs_none: [f64; 2],
    /// Objects where (c) is ahead of (a) after N.
    pub experience_ahead_on: Vec<String>,
    /// Whether (c) beats (a) by 15 points, p < 0.01, on at least 6 of 7 objects (all but one).
    pub experience_beats_none: bool,
    /// (c) - (b) after N, and its p-value.
    pub experience_vs_random: [f64; 2],
    /// Whether (c) beats (b) by 5 points, p < 0.05.
    pub experience_beats_random: bool,
    /// How much sooner (d) decides than (c): 1 - mean decision time of (d) / that of (c).
    pub early_stop_sooner_by: Option<f64>,
    /// (d) - (c) after N.
    pub early_stop_difference: f64,
    /// Whether (d) decides at least 30 % sooner with success within 2 points.
    pub early_stop_meets: bool,
}

/// Check the targets on a summary (`None` unless all four methods ran).
pub fn targets(summary: &Summary) -> Option<Targets> {
    let find = |ms: &[MethodSummary], m: Method| ms.iter().find(|x| x.name == m.name()).cloned();
    let pair = |a: Method, b: Method| {
        summary
            .paired
            .iter()
            .find(|p| p.method == a.name() && p.against == b.name())
            .cloned()
    };
    let a = find(&summary.methods, Method::None)?;
    let c = find(&summary.methods, Method::Experience)?;
    let d = find(&summary.methods, Method::ExperienceEarlyStop)?;
    find(&summary.methods, Method::Random)?;
    let ca = pair(Method::Experience, Method::None)?;
    let cb = pair(Method::Experience, Method::Random)?;
    let dc = pair(Method::ExperienceEarlyStop, Method::Experience)?;
    let baseline = a.success.last().copied().unwrap_or(0.0);
    let ahead: Vec<String> = ca
        .per_object
        .iter()
        .filter(|o| o.difference > 0.0)
        .map(|o| o.object.clone())
        .collect();
    let objects = ca.per_object.len();
    let sooner = match (d.mean_decision_time, c.mean_decision_time) {
        (Some(x), Some(y)) if y > 0.0 => Some(1.0 - x / y),
        _ => None,
    };
    Some(Targets {
        baseline_success: baseline,
        baseline_in_range: (0.35..=0.65).contains(&baseline),
        experience_ahead_on: ahead.clone(),
        experience_beats_none: ca.difference >= 0.15 && ca.p_value < 0.01 && ahead.len() + 1 >= objects,
        experience_vs_none: [ca.difference, ca.p_value],
        experience_vs_random: [cb.difference, cb.p_value],
        experience_beats_random: cb.difference >= 0.05 && cb.p_value < 0.05,
        early_stop_sooner_by: sooner,
        early_stop_difference: dc.difference,
        early_stop_meets: sooner.is_some_and(|s| s >= 0.3) && dc.difference >= -0.02,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_units() {
        let s = BenchSettings {
            episodes_per_object: 3,
            ..BenchSettings::default()
        };
        let all = units(&s);
        assert_eq!(all.len(), 7 * 4 * 3);
        let mut joined: Vec<Unit> = (0..5)
            .flat_map(|i| shard_units(&s, Shard { index: i, count: 5 }))
            .collect();
        assert_eq!(joined.len(), all.len());
        let key = |u: &Unit| (u.object, u.method, u.index);
        joined.sort_by_key(key);
        let mut sorted = all.clone();
        sorted.sort_by_key(key);
        assert_eq!(joined, sorted);
        assert_ne!(shard_units(&s, Shard { index: 0, count: 5 }), all);
    }

    fn episode(method: Method, held_after: Option<usize>, eps: &[f64]) -> EpisodeResult {
        let mut e = EpisodeResult::new("o", 0, 0, method);
        for (k, &x) in eps.iter().enumerate() {
            e.attempts.push(crate::episode::controller::AttemptLog {
                attempt: k,
                close_end: 1.0,
                closing_time: 0.5,
                close_ended: "stalled".into(),
                declared_stable: None,
                verdict: None,
                epsilon: x,
                taxels: 0,
                links: 0,
                lift: None,
                carry: None,
                would_have_held: None,
                adjustment: None,
            });
        }
        e.held_after = held_after;
        e.decision_time = held_after.map(|h| 1.0 + h as f32);
        e
    }

    /// An episode of `method` at `index` that held (securely or not) or dropped in `stage`.
    fn ended(method: Method, index: usize, held: bool, secure: bool, stage: Option<CarryStage>) -> EpisodeResult {
        let mut e = episode(method, held.then_some(0), &[0.2]);
        e.index = index;
        e.attempts[0].lift = Some(if held { Outcome::Held } else { Outcome::Dropped });
        e.attempts[0].carry = Some(crate::episode::controller::CarryLog {
            dropped_in: stage,
            secure,
            slip_mm: 0.0,
            slip_deg: 0.0,
        });
        e
    }

    #[test]
    fn failures_verdicts_and_secure_shares_are_counted_by_what_happened() {
        let mut eps = [
            ended(Method::Random, 0, true, true, None),
            ended(Method::Random, 1, true, false, None),
            ended(Method::Random, 2, false, false, Some(CarryStage::Transport)),
            ended(Method::Random, 3, false, false, Some(CarryStage::Lift)),
            EpisodeResult::new("o", 4, 0, Method::Random),
            ended(Method::Random, 5, false, false, Some(CarryStage::Transport)),
        ];
        eps[0].attempts[0].verdict = Some(true);
        eps[2].attempts[0].verdict = Some(true);
        eps[3].attempts[0].verdict = Some(false);
        let refs: Vec<&EpisodeResult> = eps.iter().collect();
        let m = summarise_method(Method::Random, &refs, 1);
        let f = m.failures;
        assert_eq!(
            (
                f.slipped_but_held,
                f.dropped_in_transport,
                f.dropped_in_lift,
                f.invalid,
                f.no_contact
            ),
            (1, 2, 1, 1, 0)
        );
        assert_eq!(m.held, vec![0.4]);
        assert_eq!(m.secure, vec![0.2]);
        assert_eq!(m.outcomes, "1100-0");
        let v = m.verdicts;
        assert_eq!((v.stable_held, v.stable_dropped, v.unstable_dropped), (1, 1, 1));
        assert_eq!(v.balanced_accuracy(), Some(0.75));
        let [lo, hi] = m.success_interval[0];
        assert!(lo < 0.5 && hi > 0.5);
    }

    #[test]
    fn paired_differences_pair_episodes_by_index() {
        // (c) holds on indices 0, 1, 2; (a) on 2 only; index 3 neither.
        let mut eps = Vec::new();
        for i in 0..4 {
            eps.push(ended(Method::Experience, i, i < 3, true, None));
            eps.push(ended(Method::None, i, i == 2, true, None));
        }
        let d = paired_difference(&eps, &["o".to_string()], Method::Experience, Method::None);
        assert_eq!((d.method_only, d.against_only, d.pairs), (2, 0, 4));
        assert!((d.difference - 0.5).abs() < 1e-12);
        assert!(
            (d.p_value - 0.5).abs() < 1e-12,
            "two discordant pairs one way: 2 * 0.25"
        );
        assert_eq!(d.per_object[0].pairs, 4);
        // An index one method lacks pairs with nothing.
        eps.retain(|e| !(e.method == Method::None && e.index == 0));
        let d = paired_difference(&eps, &["o".to_string()], Method::Experience, Method::None);
        assert_eq!(d.pairs, 3);
    }

    #[test]
    fn one_episode_index_gives_every_method_the_same_grasp_and_error() {
        use crate::experience::kinematic::KinematicHand;
        use crate::experience::planned::plan_grasps;
        use crate::experience::planner::PlanSettings;
        let hand = crate::model::builtin::builtin_hand("barrett").unwrap();
        let object = crate::model::generated::build("bottle-0.9").unwrap();
        let skin = SkinLayout::new(&hand);
        let khand = KinematicHand::new(&hand, &skin);
        let mut plan = PlanSettings {
            samples: 200,
            ..PlanSettings::default()
        };
        plan.kinematic.support = true;
        let planned = plan_grasps(&khand, &object, &plan, 1, 5);
        let mut settings = BenchSettings {
            objects: vec![object.name.clone()],
            episodes_per_object: 3,
            methods: vec![Method::None, Method::Random],
            ..BenchSettings::default()
        };
        settings.episode.attempts = 1;
        settings.protocol.sigma_xy = 0.01;
        settings.protocol.sigma_yaw = 0.1;
        let bench = Bench {
            hand: &hand,
            skin,
            objects: vec![object],
            planned: vec![planned],
            model: None,
            adjuster: None,
            settings,
        };
        let a = bench.run(Unit {
            object: 0,
            method: Method::None,
            index: 2,
        });
        let b = bench.run(Unit {
            object: 0,
            method: Method::Random,
            index: 2,
        });
        let c = bench.run(Unit {
            object: 0,
            method: Method::None,
            index: 1,
        });
        assert!(a.valid() && b.valid());
        assert_eq!((a.planned_grasp, a.pose_error), (b.planned_grasp, b.pose_error));
        assert!(a.pose_error.is_some_and(|e| e != [0.0; 3]));
        assert_eq!(a.seed, b.seed);
        // The same start and close: the first grasp is the same grasp.
        assert_eq!(a.attempts[0].epsilon, b.attempts[0].epsilon);
        assert_eq!(a.attempts[0].close_end, b.attempts[0].close_end);
        assert_ne!(a.pose_error, c.pose_error, "another index, another error");
    }

    #[test]
    fn success_counts_episodes_held_within_k_adjustments() {
        let eps = [
            episode(Method::Experience, Some(0), &[0.2]),
            episode(Method::Experience, Some(2), &[0.0, 0.05, 0.15]),
            episode(Method::Experience, None, &[0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
            EpisodeResult::new("o", 3, 0, Method::Experience),
        ];
        let refs: Vec<&EpisodeResult> = eps.iter().collect();
        let m = summarise_method(Method::Experience, &refs, 6);
        assert_eq!(m.episodes, 3, "the episode without an initial grasp is left out");
        let third = 1.0 / 3.0;
        assert_eq!(
            m.success,
            vec![third, third, 2.0 * third, 2.0 * third, 2.0 * third, 2.0 * third]
        );
        assert_eq!(
            m.epsilon_above_0_1,
            vec![third, third, 2.0 * third, 2.0 * third, 2.0 * third, 2.0 * third]
        );
        assert_eq!(m.mean_attempts, 10.0 / 3.0);
        assert_eq!(m.mean_decision_time, Some(2.0), "(1 + 3) / 2 over the held episodes");
    }
}
