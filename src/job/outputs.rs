//! The main job's files for tools: JSON, CSV per object and episode, plots.

use std::path::Path;

use anyhow::{Context, Result};

use crate::bench::episodes::MethodSummary;
use crate::report::{csv_record, write_file};

use super::*;

pub(super) fn write_outputs(dir: &Path, report: &Report, file: &EpisodesFile) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let stages = file.settings.episode.attempts + 1;
    let mut header = vec!["object".to_string(), "method".into(), "episodes".into()];
    header.extend((0..stages).map(|k| format!("success_{k}")));
    header.extend((0..stages).map(|k| format!("epsilon_above_0_1_{k}")));
    header.extend(
        [
            "mean_attempts",
            "mean_decision_time",
            "mean_closing_time",
            "mean_lifts",
            "sim_time",
            "wall_time",
            "failed",
        ]
        .map(String::from),
    );
    let mut csv = csv_record(&header);
    for m in report.methods {
        csv.push_str(&summary_row("all", m));
    }
    for o in report.objects {
        for m in &o.methods {
            csv.push_str(&summary_row(&o.object, m));
        }
    }
    write_file(&dir.join("methods.csv"), csv.as_bytes())?;

    let mut header: Vec<String> = [
        "object",
        "index",
        "method",
        "seed",
        "attempts",
        "held_after",
        "decision_time",
        "sim_time",
        "steps",
        "failed",
    ]
    .map(String::from)
    .to_vec();
    header.extend((0..stages).map(|k| format!("epsilon_{k}")));
    let mut csv = csv_record(&header);
    let mut decisions = String::from("object,index,method,attempt,step,time,action,reason\n");
    for e in &file.episodes {
        let mut row = vec![
            e.object.clone(),
            e.index.to_string(),
            e.method.name().to_string(),
            e.seed.to_string(),
        ];
        row.extend(outcome_cells(e));
        row.extend((0..stages).map(|k| {
            if e.valid() {
                e.epsilon_after(k).to_string()
            } else {
                String::new()
            }
        }));
        csv.push_str(&csv_record(row));
        for d in &e.decisions {
            decisions.push_str(&csv_record([
                e.object.clone(),
                e.index.to_string(),
                e.method.name().to_string(),
                d.attempt.to_string(),
                d.step.to_string(),
                d.time.to_string(),
                serde_json::to_value(d.action)?.as_str().unwrap_or("").to_string(),
                d.reason.clone(),
            ]));
        }
    }
    write_file(&dir.join("episodes.csv"), csv.as_bytes())?;
    write_file(&dir.join("decisions.csv"), decisions.as_bytes())?;
    write_file(
        &dir.join("summary.json"),
        (serde_json::to_string_pretty(report)? + "\n").as_bytes(),
    )?;
    write_file(&dir.join("episodes.json"), serde_json::to_string(file)?.as_bytes())?;

    let curves = |f: &dyn Fn(&MethodSummary) -> Vec<f64>| -> Vec<(String, Vec<f64>)> {
        report.methods.iter().map(|m| (m.name.clone(), f(m))).collect()
    };
    crate::plot::share_curves(
        &dir.join("success.png"),
        "Grasping episodes: share of episodes after 0..N adjustments",
        &[
            ("lift success", curves(&|m| m.success.clone())),
            ("epsilon > 0.1", curves(&|m| m.epsilon_above_0_1.clone())),
        ],
    )?;
    let parts: Vec<(String, f64)> = report
        .time_split
        .parts
        .parts()
        .iter()
        .map(|(n, v)| (n.to_string(), *v))
        .collect();
    crate::plot::bars(
        &dir.join("time_split.png"),
        "Where the episodes' time went (thread-seconds)",
        &parts,
    )?;
    Ok(())
}
