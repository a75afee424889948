//! `grasplab run --episode`: episodes on any scene, its pre-grasps starting each one.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use anyhow::{Context, Result};

use crate::episode::EpisodeResult;
use crate::experience::adjust::Adjuster;
use crate::experience::kinematic::KinematicHand;
use crate::job::cache::progress_bar;
use crate::model::HandModel;
use crate::report::{csv_record, print_stdout, write_file};
use crate::tactile::SkinLayout;

use super::*;

/// What `grasplab run --episode` takes from the command line.
pub struct EpisodeRunArgs {
    /// The experience database (default: the cached default, Barrett only).
    pub db: Option<PathBuf>,
    /// The stability model (default: the cached default for the scene's hand).
    pub stability: Option<PathBuf>,
    /// Adjustments after the initial grasp, at most.
    pub attempts: usize,
    /// The method.
    pub method: String,
    /// Worker threads (0: all cores).
    pub threads: usize,
    /// Print JSON.
    pub json: bool,
    /// Per-episode CSVs.
    pub out: Option<PathBuf>,
    /// Tactile frames of every episode.
    pub record: Option<PathBuf>,
}

/// One `run --episode` episode with what it saw.
struct RunEpisode {
    result: EpisodeResult,
    log: Vec<crate::episode::StepLog>,
    frames: Vec<crate::tactile::TactileFrame>,
    pregrasp: Option<(crate::sim::sampler::PreGrasp, usize)>,
}

/// `grasplab run --episode`: episodes instead of single trials on the run's scene: its
/// pre-grasps start each episode, the estimator and the adjuster decide the rest.
pub fn run_episodes(
    a: EpisodeRunArgs,
    scene: &crate::model::scene::Scene,
    hand: &HandModel,
    objects: &[crate::model::ObjectModel],
) -> Result<()> {
    use crate::episode::{EpisodeContext, EpisodeSettings, EpisodeWatch, run_episode, start_on_scene};
    use crate::sim::trial::TrialSetup;

    let method = resolve_methods(std::slice::from_ref(&a.method))?[0];
    let started = Instant::now();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads)
        .build()
        .context("cannot start worker threads")?;
    let quiet = a.json;
    let (experience, model) =
        pool.install(|| episode_inputs(method, a.db.as_deref(), a.stability.as_deref(), hand, quiet))?;
    let experience = match experience {
        Some(e) if e.alpha() != scene.adjust.alpha => Some(e.with_alpha(scene.adjust.alpha)?),
        e => e,
    };
    let layout = SkinLayout::new(hand);
    let khand = KinematicHand::new(hand, &layout);
    let settings = EpisodeSettings {
        attempts: a.attempts,
        random: crate::experience::adjust::AdjustSettings::from(&scene.adjust),
        ..EpisodeSettings::default()
    };
    let adjuster = match &experience {
        Some(e) => Some(Adjuster::new(e, &khand, settings.random.clone()).map_err(anyhow::Error::msg)?),
        None => None,
    };
    let setup = TrialSetup {
        scene,
        hand,
        objects,
        record: false,
    };
    let target = &objects[scene.target];
    let ctx = EpisodeContext {
        hand,
        object: target,
        adjuster: adjuster.as_ref(),
        settings: &settings,
    };
    let bar = progress_bar(quiet, "episodes");
    bar.set_length(scene.trials as u64);
    let done = AtomicUsize::new(0);
    let one = |i: usize| -> RunEpisode {
        let seed = crate::sim::trial_seed(scene.seed, i);
        let mut r = EpisodeResult::new(&target.name, i, seed, method);
        let mut out = RunEpisode {
            result: r.clone(),
            log: Vec::new(),
            frames: Vec::new(),
            pregrasp: None,
        };
        let (start, mut trial) = match start_on_scene(&setup, seed) {
            Ok(s) => s,
            Err(why) => {
                r.failed = Some(why);
                out.result = r;
                return out;
            }
        };
        out.pregrasp = Some((start.pregrasp.clone(), start.tries));
        let sensor = crate::tactile::TactileSensor::new(hand, &layout, scene.target, seed, a.record.is_some());
        let mut watch = EpisodeWatch::new(sensor, hand, model.as_ref()).logging(a.out.is_some());
        run_episode(&ctx, method, &mut trial, &start.pregrasp.preshape, &mut watch, &mut r);
        out.result = r;
        out.log = std::mem::take(&mut watch.log);
        out.frames = std::mem::take(&mut watch.sensor.frames);
        bar.set_position(done.fetch_add(1, Ordering::Relaxed) as u64 + 1);
        out
    };
    let runs: Vec<RunEpisode> = pool.install(|| {
        use rayon::prelude::*;
        (0..scene.trials).into_par_iter().map(one).collect()
    });
    bar.finish_and_clear();
    let results: Vec<EpisodeResult> = runs.iter().map(|r| r.result.clone()).collect();
    let refs: Vec<&EpisodeResult> = results.iter().collect();
    let summary = crate::bench::episodes::summarise_method(method, &refs, settings.attempts + 1);
    let json = serde_json::json!({"summary": summary, "episodes": results, "settings": settings});

    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let mut decisions = String::from("episode,attempt,step,time,action,reason\n");
        let mut episodes =
            String::from("episode,seed,method,attempts,held_after,decision_time,sim_time,steps,failed,epsilons\n");
        for (k, run) in runs.iter().enumerate() {
            let e = &run.result;
            let mut row = vec![k.to_string(), e.seed.to_string(), e.method.name().to_string()];
            row.extend(outcome_cells(e));
            row.push(
                e.attempts
                    .iter()
                    .map(|x| x.epsilon.to_string())
                    .collect::<Vec<_>>()
                    .join(" "),
            );
            episodes.push_str(&csv_record(row));
            for d in &e.decisions {
                decisions.push_str(&csv_record([
                    k.to_string(),
                    d.attempt.to_string(),
                    d.step.to_string(),
                    d.time.to_string(),
                    serde_json::to_value(d.action)?.as_str().unwrap_or("").to_string(),
                    d.reason.clone(),
                ]));
            }
            let mut steps = String::from("step,time,attempt,phase,taxels,force,class,filtered,stable\n");
            let opt = |v: Option<String>| v.unwrap_or_default();
            for s in &run.log {
                steps.push_str(&csv_record([
                    s.step.to_string(),
                    s.time.to_string(),
                    s.attempt.to_string(),
                    s.phase.name().to_string(),
                    s.taxels.to_string(),
                    s.force.to_string(),
                    opt(s.class.map(|c| u8::from(c).to_string())),
                    opt(s.filtered.map(|f| f.to_string())),
                    opt(s.stable.map(|c| u8::from(c).to_string())),
                ]));
            }
            write_file(&dir.join(format!("episode_{k:04}_steps.csv")), steps.as_bytes())?;
        }
        write_file(&dir.join("episodes.csv"), episodes.as_bytes())?;
        write_file(&dir.join("decisions.csv"), decisions.as_bytes())?;
        write_file(
            &dir.join("summary.json"),
            (serde_json::to_string_pretty(&json)? + "\n").as_bytes(),
        )?;
    }
    if let Some(dir) = &a.record {
        for (k, run) in runs.iter().enumerate() {
            let Some((pregrasp, tries)) = &run.pregrasp else {
                continue;
            };
            let e = &run.result;
            let outcome = match (e.held_after, e.attempts.last().and_then(|x| x.lift)) {
                (Some(_), _) => crate::sim::Outcome::Held,
                (None, Some(o)) => o,
                (None, None) if e.failed.is_some() => crate::sim::Outcome::Diverged,
                (None, None) => crate::sim::Outcome::Dropped,
            };
            let result = crate::sim::TrialResult {
                index: k,
                seed: e.seed,
                outcome,
                reason: e.decisions.last().map(|d| d.reason.clone()).unwrap_or_default(),
                pregrasp: pregrasp.clone(),
                pregrasp_tries: *tries,
                closing_time: e.attempts.iter().map(|x| x.closing_time).sum(),
                stalled: e.attempts.last().is_some_and(|x| x.close_ended == "stalled"),
                contact_links: Vec::new(),
                grip_force: 0.0,
                object_rise: 0.0,
                steps: e.steps,
                closing_contacts: Vec::new(),
                closing_object_pose: rapier3d::math::Pose::IDENTITY,
                record: Vec::new(),
            };
            crate::tactile::record::write_trial(
                &dir.join(format!("episode_{k:04}")),
                hand,
                &target.name,
                &layout,
                &result,
                &run.frames,
            )?;
        }
    }
    if a.json {
        print_stdout(&(serde_json::to_string_pretty(&json)? + "\n"));
    } else {
        let mut out = String::new();
        let _ = writeln!(
            out,
            "{} episodes of {} with {} on {} (up to {} adjustments), {:.1} s",
            scene.trials,
            method.name(),
            hand.name,
            target.name,
            settings.attempts,
            started.elapsed().as_secs_f64()
        );
        shares_table(
            &mut out,
            "held after 0..N adjustments",
            std::slice::from_ref(&summary),
            |m| &m.success,
        );
        let _ = writeln!(
            out,
            "mean grasps per episode {:.2}, lifts {:.2}; time to the decision to lift a grasp that held {} s (simulated)",
            summary.mean_attempts,
            summary.mean_lifts,
            summary.mean_decision_time.map_or("-".into(), |t| format!("{t:.2}"))
        );
        for e in &results {
            let _ = writeln!(
                out,
                "  episode {:>3}: {:<8} after {} grasps; {}",
                e.index,
                if e.held_after.is_some() { "held" } else { "not held" },
                e.attempts.len(),
                e.decisions
                    .last()
                    .map_or_else(|| e.failed.clone().unwrap_or_default(), |d| d.reason.clone())
            );
        }
        print_stdout(&out);
    }
    Ok(())
}
