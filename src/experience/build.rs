//! Building a database: every batch of every object (or one shard's share) planned in
//! parallel and committed one batch per transaction, skipping batches already committed, so a
//! killed build resumes where it stopped and ends with the grasps an uninterrupted one gives.

use std::collections::BTreeSet;
use std::path::Path;
use std::sync::mpsc;
use std::time::Instant;

use rayon::prelude::*;
use serde::Serialize;

use super::kinematic::{KinematicHand, Target};
use super::planner::{BatchCounts, PlanSettings, batch_count, plan_batch};
use super::store::{BuildMeta, Store, planned_samples};
use crate::error::{Error, Result};
use crate::model::generated;
use crate::model::{HandModel, ObjectModel};
use crate::tactile::SkinLayout;

/// Which share of the batches a build makes: batch `b` of object `o` (counted over all
/// objects in order) belongs to shard `(o * batches + b) % count`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
pub struct Shard {
    /// This shard, 0-based.
    pub index: usize,
    /// How many shards.
    pub count: usize,
}

impl Shard {
    /// The whole build.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Parse `I/N` (0 <= I < N).
    pub fn parse(text: &str) -> std::result::Result<Shard, String> {
        let (i, n) = text
            .split_once('/')
            .ok_or_else(|| format!("shard '{text}': expected I/N, for example 0/4"))?;
        let index: usize = i
            .trim()
            .parse()
            .map_err(|_| format!("shard '{text}': I is not a number"))?;
        let count: usize = n
            .trim()
            .parse()
            .map_err(|_| format!("shard '{text}': N is not a number"))?;
        if count == 0 || index >= count {
            return Err(format!("shard '{text}': need 0 <= I < N"));
        }
        Ok(Shard { index, count })
    }
}

/// The objects the database is built from by default: every generated object in every size.
pub fn default_objects() -> Vec<String> {
    generated::names()
}

/// Look up generated objects by name, with a clear error for an unknown one.
pub fn resolve_objects(names: &[String]) -> Result<Vec<ObjectModel>> {
    names
        .iter()
        .map(|n| {
            generated::build(n).ok_or_else(|| Error::Unknown {
                kind: "object",
                name: n.clone(),
                known: generated::names().join(", "),
            })
        })
        .collect()
}

/// The identity of a build: what a resumed or merged build must match.
pub fn build_meta(hand: &HandModel, objects: &[ObjectModel], seed: u64, settings: &PlanSettings) -> BuildMeta {
    BuildMeta {
        hand: hand.name.clone(),
        joint_names: hand.joints.iter().map(|j| j.name.clone()).collect(),
        dof_names: hand
            .selected_dofs
            .iter()
            .map(|&a| hand.actuators[a].name.clone())
            .collect(),
        taxel_count: hand.pads.iter().map(|p| p.taxel_count()).sum(),
        objects: objects.iter().map(|o| o.name.clone()).collect(),
        seed,
        settings: serde_json::to_string(settings).unwrap_or_default(),
    }
}

/// What a build did.
#[derive(Clone, Debug, Default, Serialize)]
pub struct BuildSummary {
    /// Batches this shard owns.
    pub batches: usize,
    /// Of those, already committed before this run (resumed).
    pub resumed: usize,
    /// Samples planned in this run.
    pub samples: usize,
    /// Outcomes of this run's samples.
    pub counts: BatchCounts,
    /// Grasps in the database at the end.
    pub grasps_total: usize,
    /// Wall time of this run, s.
    pub seconds: f64,
}

/// Build (or resume) the database at `out`. `progress` is told after every committed batch:
/// (batches done, batches to do, grasps kept so far in this run).
pub fn build(
    out: &Path,
    hand: &HandModel,
    objects: &[ObjectModel],
    seed: u64,
    settings: &PlanSettings,
    shard: Shard,
    progress: &(dyn Fn(usize, usize, usize) + Sync),
) -> Result<BuildSummary> {
    let started = Instant::now();
    let meta = build_meta(hand, objects, seed, settings);
    let mut store = Store::create_or_open(out, &meta)?;
    let committed = store.committed_batches()?;
    let per_object = batch_count(settings);
    let mine: Vec<(usize, u64)> = (0..objects.len())
        .flat_map(|o| (0..per_object).map(move |b| (o, b)))
        .filter(|&(o, b)| (o as u64 * per_object + b) % shard.count as u64 == shard.index as u64)
        .collect();
    let todo = not_committed(&mine, &committed, objects);
    let mut summary = BuildSummary {
        batches: mine.len(),
        resumed: mine.len() - todo.len(),
        ..BuildSummary::default()
    };
    with_planner(hand, objects, seed, settings, |planner| {
        planner.run(&mut store, &todo, &mut summary, &|done, kept| {
            progress(done, todo.len(), kept)
        })
    })?;
    summary.grasps_total = store.len()?;
    summary.seconds = started.elapsed().as_secs_f64();
    Ok(summary)
}

/// The batches (object index, batch) of `batches` that are not in `committed`.
fn not_committed(
    batches: &[(usize, u64)],
    committed: &BTreeSet<(String, u64)>,
    objects: &[ObjectModel],
) -> Vec<(usize, u64)> {
    batches
        .iter()
        .copied()
        .filter(|&(o, b)| !committed.contains(&(objects[o].name.clone(), b)))
        .collect()
}

/// Poses per object a growing build (`db build --grasps`) adds per round by default.
pub const GROW_ROUND: usize = 1000;

/// Rounds without any grasp after which a growing build gives up.
const BARREN_ROUNDS: usize = 10;

/// The most poses per object a growing build plans.
pub const GROW_LIMIT: usize = 10_000_000;

/// What a build grown to a grasp count did.
#[derive(Clone, Debug, Default, Serialize)]
pub struct GrowSummary {
    /// The batches, samples and outcomes of this run, as for a build of [`Self::samples`].
    pub build: BuildSummary,
    /// Poses per object the database is now planned for: it is the database that
    /// `--samples` of this many builds.
    pub samples: usize,
    /// Why the build stopped short of the target; `None` when the database holds it.
    pub why_not: Option<String>,
}

/// Build (or resume, or extend) the database at `out` until it holds at least `target` grasps.
///
/// Poses are added in rounds of `round` per object, every object alike, and the build stops
/// after the first round that reaches `target`; so the database is exactly the one [`build`]
/// makes with that many samples per object (`settings.samples` is not used), whatever the thread
/// count and however often the build was killed and rerun. A database planned further than that
/// already is completed to its own count and not grown. It stops short, keeping what it built,
/// when its first [`BARREN_ROUNDS`] rounds kept no grasp, or at [`GROW_LIMIT`] poses per object.
/// `progress` is told after every committed batch: (grasps, poses per object of this round).
#[allow(clippy::too_many_arguments)]
pub fn build_until(
    out: &Path,
    hand: &HandModel,
    objects: &[ObjectModel],
    seed: u64,
    settings: &PlanSettings,
    target: usize,
    round: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<GrowSummary> {
    let started = Instant::now();
    let batch = settings.batch.max(1);
    if round == 0 || !round.is_multiple_of(batch) {
        return Err(Error::invalid(
            out,
            format!("--round {round}"),
            format!("a round is a whole number of batches of {batch} poses"),
        ));
    }
    let planned = |samples: usize| PlanSettings {
        samples,
        ..settings.clone()
    };
    let mut store = Store::create_or_open_to_grow(out, &build_meta(hand, objects, seed, &planned(round)))?;
    let stored = planned_samples(store.meta()).unwrap_or(0) as usize;
    if !stored.is_multiple_of(round) {
        return Err(Error::invalid(
            out,
            "meta field 'settings.samples'",
            format!(
                "built with {stored} poses per object, not a whole number of rounds of {round}: \
                 rerun it with --samples {stored}, or grow it with a round that divides {stored}"
            ),
        ));
    }
    let committed = store.committed_batches()?;
    let mut grow = GrowSummary::default();
    let per_round = (round / batch) as u64;
    // A batch's samples end at the build's count: plan with the most a growing build can reach,
    // so no round's batch is cut short (a batch is the same for any count past its end).
    let reach = planned(stored.max(GROW_LIMIT));
    with_planner(hand, objects, seed, &reach, |planner| -> Result<()> {
        for r in 0.. {
            let samples = (r + 1) * round;
            if samples > stored {
                store.grow_to(&build_meta(hand, objects, seed, &planned(samples)))?;
            }
            let batches: Vec<(usize, u64)> = (0..objects.len())
                .flat_map(|o| (r as u64 * per_round..(r as u64 + 1) * per_round).map(move |b| (o, b)))
                .collect();
            let todo = not_committed(&batches, &committed, objects);
            grow.build.batches += batches.len();
            grow.build.resumed += batches.len() - todo.len();
            // Grasps of earlier rounds and of this round's batches committed before this run.
            let before = store.grasps_below_sample(samples as u64)?;
            planner.run(&mut store, &todo, &mut grow.build, &|_, kept| {
                progress(before + kept, samples)
            })?;
            grow.samples = samples;
            let grasps = store.grasps_below_sample(samples as u64)?;
            progress(grasps, samples);
            if samples >= stored && grasps >= target {
                break;
            }
            if samples >= stored && grasps == 0 && r + 1 >= BARREN_ROUNDS {
                grow.why_not = Some(format!(
                    "no grasp in {samples} poses per object: the objects or --epsilon-min give none"
                ));
                break;
            }
            if samples >= stored && samples >= GROW_LIMIT {
                grow.why_not = Some(format!(
                    "{grasps} grasps at {GROW_LIMIT} poses per object, the most a build plans"
                ));
                break;
            }
        }
        Ok(())
    })?;
    grow.build.grasps_total = store.len()?;
    grow.build.seconds = started.elapsed().as_secs_f64();
    Ok(grow)
}

/// What every build's workers share: the hand, its skin and the objects, prepared once.
struct Planner<'a> {
    objects: &'a [ObjectModel],
    seed: u64,
    settings: &'a PlanSettings,
    khand: &'a KinematicHand<'a>,
    targets: &'a [Target<'a>],
}

/// Calls `f` with the planner of `hand` and `objects` (prepared here, as they borrow the skin).
fn with_planner<R>(
    hand: &HandModel,
    objects: &[ObjectModel],
    seed: u64,
    settings: &PlanSettings,
    f: impl FnOnce(&Planner) -> R,
) -> R {
    let layout = SkinLayout::new(hand);
    let khand = KinematicHand::new(hand, &layout);
    let targets: Vec<Target> = objects
        .iter()
        .map(|o| Target::new(o, settings.kinematic.support))
        .collect();
    f(&Planner {
        objects,
        seed,
        settings,
        khand: &khand,
        targets: &targets,
    })
}

impl Planner<'_> {
    /// Plans the batches `todo` (object index, batch) in parallel and commits each, adding the
    /// outcomes to `summary`; `progress` is told (batches done, grasps kept) after each commit.
    fn run(
        &self,
        store: &mut Store,
        todo: &[(usize, u64)],
        summary: &mut BuildSummary,
        progress: &(dyn Fn(usize, usize) + Sync),
    ) -> Result<()> {
        // Workers plan batches; this thread alone writes (the connection is not shared), in
        // whatever order batches finish: a grasp's content depends only on its sample's seed.
        let (tx, rx) = mpsc::sync_channel(8);
        let mut result = Ok(());
        std::thread::scope(|scope| {
            scope.spawn(move || {
                todo.par_iter().for_each_with(tx, |tx, &(o, b)| {
                    let (grasps, counts) = plan_batch(self.khand, &self.targets[o], self.settings, self.seed, b);
                    // A closed channel means the writer failed; stop quietly.
                    let _ = tx.send((o, b, grasps, counts));
                });
            });
            let mut done = 0;
            let mut kept = 0;
            for (o, b, grasps, counts) in rx.iter() {
                if result.is_err() {
                    continue;
                }
                if let Err(e) = store.commit_batch(&self.objects[o].name, b, &grasps) {
                    result = Err(e);
                    continue;
                }
                done += 1;
                kept += grasps.len();
                summary.samples += counts.kept + counts.weak + counts.blocked + counts.unconfirmed;
                summary.counts.kept += counts.kept;
                summary.counts.weak += counts.weak;
                summary.counts.blocked += counts.blocked;
                summary.counts.unconfirmed += counts.unconfirmed;
                progress(done, kept);
            }
        });
        result
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::builtin::builtin_hand;

    #[test]
    fn a_grown_build_plans_past_the_settings_samples() {
        // `settings.samples` (the CLI's default 4,000 poses) once capped every batch of a
        // growing build, whose rounds beyond it then planned nothing.
        let hand = builtin_hand("barrett").unwrap();
        let objects = resolve_objects(&["mug-s".to_string()]).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let few = PlanSettings {
            samples: 100,
            ..PlanSettings::default()
        };
        let grown_db = dir.path().join("grown.db");
        let grown = build_until(&grown_db, &hand, &objects, 3, &few, 15, 200, &|_, _| {}).unwrap();
        assert_eq!(grown.why_not, None);
        assert!(grown.samples > few.samples, "{grown:?}");
        let plain_db = dir.path().join("plain.db");
        let all = PlanSettings {
            samples: grown.samples,
            ..few
        };
        build(&plain_db, &hand, &objects, 3, &all, Shard::ALL, &|_, _, _| {}).unwrap();
        let grasps = Store::open(&grown_db).unwrap().grasps().unwrap();
        assert!(grasps.len() >= 15 && grasps.iter().any(|g| g.record.sample >= 100));
        assert_eq!(grasps, Store::open(&plain_db).unwrap().grasps().unwrap());
    }

    #[test]
    fn shards_parse_and_refuse_nonsense() {
        assert_eq!(Shard::parse("1/4"), Ok(Shard { index: 1, count: 4 }));
        for bad in ["4/4", "1", "a/2", "0/0", "-1/3"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }
}
