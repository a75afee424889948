//! `grasplab bench --merge DIR...`: shards joined into the result one run gives.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};

use crate::bench::episodes::{summarise, targets, units};
use crate::episode::EpisodeResult;
use crate::experience::build::Shard;

use super::*;

/// `grasplab bench --merge DIR...`: join shards into the result one run gives.
pub(super) fn merge(a: &EpisodesArgs) -> Result<()> {
    let started = Instant::now();
    let mut files: Vec<(PathBuf, EpisodesFile)> = Vec::new();
    for dir in &a.merge {
        let path = if dir.is_dir() {
            dir.join("episodes.json")
        } else {
            dir.clone()
        };
        let text =
            std::fs::read_to_string(&path).with_context(|| format!("cannot read the shard {}", path.display()))?;
        let f: EpisodesFile = serde_json::from_str(&text).with_context(|| {
            format!(
                "{}: not an episodes file written by `grasplab bench --shard`",
                path.display()
            )
        })?;
        if f.format != EPISODES_FORMAT || f.version != EPISODES_VERSION {
            bail!(
                "{}: format '{}' version {}, expected '{EPISODES_FORMAT}' version 1",
                path.display(),
                f.format,
                f.version
            );
        }
        files.push((path, f));
    }
    let (first_path, first) = &files[0];
    let count = first.shard.count;
    let mut seen = vec![None::<&Path>; count];
    for (path, f) in &files {
        let differs = |what: &str| {
            anyhow::anyhow!(
                "{}: its {what} differs from {}'s: shards of one run share every setting",
                path.display(),
                first_path.display()
            )
        };
        if serde_json::to_value(&f.settings)? != serde_json::to_value(&first.settings)? {
            return Err(differs("settings"));
        }
        if f.database.fingerprint != first.database.fingerprint {
            return Err(differs("experience database"));
        }
        if f.model.fingerprint != first.model.fingerprint {
            return Err(differs("stability model"));
        }
        if f.shard.count != count {
            return Err(differs("shard count"));
        }
        if let Some(other) = seen[f.shard.index] {
            bail!(
                "{} and {} are both shard {}/{count}",
                other.display(),
                path.display(),
                f.shard.index
            );
        }
        seen[f.shard.index] = Some(path);
    }
    let missing: Vec<String> = (0..count)
        .filter(|&i| seen[i].is_none())
        .map(|i| format!("{i}/{count}"))
        .collect();
    if !missing.is_empty() {
        bail!("missing shards: {}", missing.join(", "));
    }
    let settings = first.settings.clone();
    // Put the episodes back in the one run's order.
    let order = units(&settings);
    let mut episodes: Vec<EpisodeResult> = files.iter().flat_map(|(_, f)| f.episodes.iter().cloned()).collect();
    let position = |e: &EpisodeResult| {
        order
            .iter()
            .position(|u| settings.objects[u.object] == e.object && u.method == e.method && u.index == e.index)
    };
    let mut keyed = Vec::with_capacity(episodes.len());
    for e in episodes.drain(..) {
        let k = position(&e).with_context(|| {
            format!(
                "an episode ({} #{} {}) is not in the run's settings",
                e.object,
                e.index,
                e.method.name()
            )
        })?;
        keyed.push((k, e));
    }
    keyed.sort_by_key(|(k, _)| *k);
    if keyed.len() != order.len() || keyed.windows(2).any(|w| w[0].0 == w[1].0) {
        bail!(
            "the shards hold {} episodes, the run has {}: a shard is incomplete or repeated",
            keyed.len(),
            order.len()
        );
    }
    let episodes: Vec<EpisodeResult> = keyed.into_iter().map(|(_, e)| e).collect();
    let summary = summarise(&settings, &episodes);
    let setup = files.iter().fold([0.0f64; 2], |acc, (_, f)| {
        [acc[0].max(f.setup[0]), acc[1].max(f.setup[1])]
    });
    let file = EpisodesFile {
        format: EPISODES_FORMAT.into(),
        version: EPISODES_VERSION,
        settings: settings.clone(),
        database: first.database.clone(),
        model: first.model.clone(),
        shard: Shard::ALL,
        setup,
        episodes,
    };
    let report = Report {
        protocol: ProtocolReport::of(&settings),
        paired: &summary.paired,
        methods: &summary.methods,
        time_split: TimeReport {
            parts: summary.time_split,
            episodes_thread_seconds: summary.time_split.total(),
            database: setup[0],
            model: setup[1],
            planning: 0.0,
            episodes: 0.0,
            elapsed: started.elapsed().as_secs_f64(),
            threads: 0,
        },
        objects: &summary.objects,
        targets: targets(&summary),
        settings: &settings,
        database: &file.database,
        model: &file.model,
        shard: None,
        episodes: file.episodes.len(),
    };
    if let Some(dir) = &a.out {
        write_outputs(dir, &report, &file)?;
    }
    emit(a, &report)
}
