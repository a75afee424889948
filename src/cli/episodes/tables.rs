//! The main job's tables for people.

use std::fmt::Write as _;

use grasplab::bench::episodes::MethodSummary;
use grasplab::report::csv_record;

use super::*;

pub(super) fn pct(v: f64) -> String {
    format!("{:.0}%", v * 100.0)
}

/// A share with one decimal, where whole percents would hide the difference.
pub(super) fn pct1(v: f64) -> String {
    format!("{:.1}%", v * 100.0)
}

pub(super) fn shares_table(
    out: &mut String,
    title: &str,
    methods: &[MethodSummary],
    f: impl Fn(&MethodSummary) -> &[f64],
) {
    let stages = methods.first().map_or(0, |m| f(m).len());
    let _ = writeln!(out, "{title}");
    let _ = write!(out, "  {:<22}", "method");
    for k in 0..stages {
        let _ = write!(out, "{k:>6}");
    }
    let _ = writeln!(out);
    for m in methods {
        let _ = write!(out, "  {:<22}", m.name);
        for v in f(m) {
            let _ = write!(out, "{:>6}", pct(*v));
        }
        let _ = writeln!(out);
    }
}

pub(super) fn tables(r: &Report) -> String {
    let mut out = String::new();
    let n = r.settings.episode.attempts;
    if let Some(s) = r.shard {
        let _ = writeln!(
            out,
            "shard {}/{} only ({} episodes): merge all shards with `grasplab bench --merge DIR...` for the result",
            s.index, s.count, r.episodes
        );
    }
    shares_table(
        &mut out,
        &format!("lift success after 0..{n} adjustments (share of episodes holding the object)"),
        r.methods,
        |m| &m.success,
    );
    let _ = writeln!(out);
    shares_table(
        &mut out,
        &format!("grasps with epsilon > 0.1 after 0..{n} adjustments"),
        r.methods,
        |m| &m.epsilon_above_0_1,
    );
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "  {:<22}{:>9}{:>10}{:>12}{:>11}{:>10}{:>10}{:>8}",
        "method", "episodes", "attempts", "decision s", "closing s", "sim s", "wall s", "failed"
    );
    for m in r.methods {
        let _ = writeln!(
            out,
            "  {:<22}{:>9}{:>10.2}{:>12}{:>11.2}{:>10.0}{:>10.0}{:>8}",
            m.name,
            m.episodes,
            m.mean_attempts,
            m.mean_decision_time.map_or("-".into(), |t| format!("{t:.2}")),
            m.mean_closing_time,
            m.sim_time,
            m.wall_time,
            m.failed
        );
    }
    let _ = writeln!(
        out,
        "  (decision s: simulated time from the start of an episode to the decision to lift the grasp that held)"
    );
    let _ = writeln!(out);
    let _ = writeln!(out, "lift success after {n} adjustments, per object");
    let _ = write!(out, "  {:<14}", "object");
    for m in r.methods {
        let _ = write!(out, "{:>23}", m.name);
    }
    let _ = writeln!(out);
    for o in r.objects {
        let _ = write!(out, "  {:<14}", o.object);
        for m in &o.methods {
            let _ = write!(
                out,
                "{:>23}",
                format!("{} ({})", pct(m.success.last().copied().unwrap_or(0.0)), m.episodes)
            );
        }
        let _ = writeln!(out);
    }
    if let Some(t) = &r.targets {
        let _ = writeln!(out);
        let _ = writeln!(
            out,
            "targets: experience beats no adjustment and random adjustments after {n} on {} of {} objects{}",
            t.experience_beats_both.len(),
            t.experience_beats_both.len() + t.experience_does_not.len(),
            if t.experience_does_not.is_empty() {
                String::new()
            } else {
                format!(" (not on {})", t.experience_does_not.join(", "))
            }
        );
        let find = |name: &str| r.methods.iter().find(|m| m.name == name);
        if let (Some(c), Some(d)) = (find("experience"), find("experience_early_stop")) {
            let _ = writeln!(
                out,
                "         the early stop decides sooner: {} ({} s vs {} s); keeps the success: {} ({} vs {})",
                if t.early_stop_decides_sooner { "yes" } else { "no" },
                d.mean_decision_time.map_or("-".into(), |t| format!("{t:.2}")),
                c.mean_decision_time.map_or("-".into(), |t| format!("{t:.2}")),
                if t.early_stop_keeps_success { "yes" } else { "no" },
                pct1(d.success.last().copied().unwrap_or(0.0)),
                pct1(c.success.last().copied().unwrap_or(0.0)),
            );
        }
    }
    let ts = &r.time_split;
    let total = ts.episodes_thread_seconds.max(1e-9);
    let _ = writeln!(out);
    let _ = write!(out, "where the episodes' time went ({:.0} thread-seconds):", total);
    for (name, v) in ts.parts.parts() {
        let _ = write!(out, " {name} {:.0}%", v / total * 100.0);
    }
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "wall time {:.0} s: database {:.0} s, stability model {:.0} s, episodes {:.0} s on {} threads",
        ts.elapsed, ts.database, ts.model, ts.episodes, ts.threads
    );
    let _ = writeln!(
        out,
        "database: {} grasps ({}); stability model: {} training grasps ({}); Algorithm 1's contact sets: {}",
        r.database.size,
        r.database.file,
        r.model.size,
        r.model.file,
        crate::cli::adjust::contact_set_words(r.settings.episode.random.link_contacts)
    );
    out
}

pub(super) fn summary_row(object: &str, m: &MethodSummary) -> String {
    let mut row = vec![object.to_string(), m.name.clone(), m.episodes.to_string()];
    row.extend(m.success.iter().map(|v| v.to_string()));
    row.extend(m.epsilon_above_0_1.iter().map(|v| v.to_string()));
    row.extend([
        m.mean_attempts.to_string(),
        m.mean_decision_time.map_or(String::new(), |t| t.to_string()),
        m.mean_closing_time.to_string(),
        m.mean_lifts.to_string(),
        m.sim_time.to_string(),
        m.wall_time.to_string(),
        m.failed.to_string(),
    ]);
    csv_record(row)
}
