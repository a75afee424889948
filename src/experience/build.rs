//! Building a database: every batch of every object (or one shard's share) planned in
//! parallel and committed one batch per transaction, skipping batches already committed, so a
//! killed build resumes where it stopped and ends with the grasps an uninterrupted one gives.

use std::path::Path;
use std::sync::mpsc;
use std::time::Instant;

use rayon::prelude::*;
use serde::Serialize;

use super::kinematic::{KinematicHand, Target};
use super::planner::{BatchCounts, PlanSettings, batch_count, plan_batch};
use super::store::{BuildMeta, Store};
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
    let todo: Vec<(usize, u64)> = mine
        .iter()
        .copied()
        .filter(|&(o, b)| !committed.contains(&(objects[o].name.clone(), b)))
        .collect();
    let mut summary = BuildSummary {
        batches: mine.len(),
        resumed: mine.len() - todo.len(),
        ..BuildSummary::default()
    };

    let layout = SkinLayout::new(hand);
    let khand = KinematicHand::new(hand, &layout);
    let targets: Vec<Target> = objects
        .iter()
        .map(|o| Target::new(o, settings.kinematic.support))
        .collect();
    // Workers plan batches; this thread alone writes (the connection is not shared), in
    // whatever order batches finish: a grasp's content depends only on its sample's seed.
    let (tx, rx) = mpsc::sync_channel(8);
    let mut result = Ok(());
    std::thread::scope(|scope| {
        let todo = &todo;
        let (khand, targets) = (&khand, &targets);
        scope.spawn(move || {
            todo.par_iter().for_each_with(tx, |tx, &(o, b)| {
                let (grasps, counts) = plan_batch(khand, &targets[o], settings, seed, b);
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
            if let Err(e) = store.commit_batch(&objects[o].name, b, &grasps) {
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
            progress(done, todo.len(), kept);
        }
    });
    result?;
    summary.grasps_total = store.len()?;
    summary.seconds = started.elapsed().as_secs_f64();
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_refuse_nonsense() {
        assert_eq!(Shard::parse("1/4"), Ok(Shard { index: 1, count: 4 }));
        for bad in ["4/4", "1", "a/2", "0/0", "-1/3"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }
}
