//! The episode benchmark: blind-grasping episodes on the seven benchmark objects with (a) no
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
use crate::episode::controller::{EpisodeContext, EpisodeResult, EpisodeSettings, Method, TimeSplit, run_episode};
use crate::episode::watch::EpisodeWatch;
use crate::experience::adjust::Adjuster;
use crate::experience::build::Shard;
use crate::experience::initial::with_initial_trial;
use crate::experience::planner::sample_seed;
use crate::model::{HandModel, ObjectModel};
use crate::stability::StabilityModel;
use crate::tactile::{SkinLayout, TactileSensor};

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
            hand_friction: crate::model::scene::PhysicsSpec::default().hand_friction,
            episode: EpisodeSettings::default(),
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
        // Without an initial grasp the episode stays empty (not valid).
        let _ = with_initial_trial(
            self.hand,
            object,
            s.pitch_deg,
            s.depth,
            s.hand_friction,
            seed,
            |trial, start| {
                let sensor = TactileSensor::new(self.hand, &self.skin, 0, seed, false);
                let mut watch = EpisodeWatch::new(sensor, self.hand, model);
                run_episode(&ctx, u.method, trial, &start.pregrasp.preshape, &mut watch, &mut r);
            },
        );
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
    /// Share of episodes holding the object after 0, 1, .. N adjustments.
    pub success: Vec<f64>,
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
    MethodSummary {
        name: method.name().to_string(),
        episodes: valid.len(),
        success: (0..stages)
            .map(|k| share(&|e| e.held_after.is_some_and(|h| h <= k)))
            .collect(),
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
    }
}

/// Whether the targets hold, object by object: (c) beats (a) and (b) on success after N
/// adjustments, and (d) decides sooner than (c) without losing success.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Targets {
    /// Objects where experience beats no adjustment and random adjustments after N.
    pub experience_beats_both: Vec<String>,
    /// Objects where it does not.
    pub experience_does_not: Vec<String>,
    /// Overall: the early stop's mean decision time is below the full close's.
    pub early_stop_decides_sooner: bool,
    /// Overall: the early stop's success after N is at least the full close's.
    pub early_stop_keeps_success: bool,
}

/// Check the targets on a summary (`None` unless all four methods ran).
pub fn targets(summary: &Summary) -> Option<Targets> {
    let find = |ms: &[MethodSummary], m: Method| ms.iter().find(|x| x.name == m.name()).cloned();
    let last = |m: &MethodSummary| m.success.last().copied().unwrap_or(0.0);
    let mut beats = Vec::new();
    let mut not = Vec::new();
    for o in &summary.objects {
        let (a, b, c) = (
            find(&o.methods, Method::None)?,
            find(&o.methods, Method::Random)?,
            find(&o.methods, Method::Experience)?,
        );
        if last(&c) > last(&a) && last(&c) > last(&b) {
            beats.push(o.object.clone());
        } else {
            not.push(o.object.clone());
        }
    }
    let c = find(&summary.methods, Method::Experience)?;
    let d = find(&summary.methods, Method::ExperienceEarlyStop)?;
    Some(Targets {
        experience_beats_both: beats,
        experience_does_not: not,
        early_stop_decides_sooner: match (d.mean_decision_time, c.mean_decision_time) {
            (Some(x), Some(y)) => x < y,
            _ => false,
        },
        early_stop_keeps_success: last(&d) >= last(&c),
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
                adjustment: None,
            });
        }
        e.held_after = held_after;
        e.decision_time = held_after.map(|h| 1.0 + h as f32);
        e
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
