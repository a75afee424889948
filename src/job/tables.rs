//! The main job's tables for people.

use std::fmt::Write as _;

use crate::bench::episodes::MethodSummary;
use crate::report::csv_record;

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

/// The protocol in words.
fn protocol_line(r: &Report) -> String {
    let p = &r.settings.protocol;
    match p.name {
        ProtocolName::PoseUncertainty => format!(
            "protocol: pose-uncertainty: one of {} planned grasps per object, executed on the object shifted by N(0, {:.1} cm) along each table axis and turned by N(0, {:.1} deg){}; success = held after the lift and the transport",
            p.planned_grasps,
            p.sigma_xy * 100.0,
            p.sigma_yaw.to_degrees(),
            if (p.sigma_xy - crate::bench::protocol::DEFAULT_SIGMA_XY).abs() < 1e-9 {
                " (the calibrated default)"
            } else {
                ""
            }
        ),
        ProtocolName::RandomPregrasp => {
            "protocol: random-pregrasp: blind pre-grasps drawn around the object; success = held after the lift and the transport".into()
        }
    }
}

/// Success after 0..N with Wilson 95 % intervals, and the secure share after N.
fn interval_table(out: &mut String, r: &Report, n: usize) {
    let _ = writeln!(
        out,
        "lift success after 0..{n} adjustments with Wilson 95 % intervals, and the share held securely after {n}"
    );
    let _ = write!(out, "  {:<22}", "method");
    for k in 0..=n {
        let _ = write!(out, "{:>14}", k);
    }
    let _ = writeln!(out, "{:>9}", "secure");
    for m in r.methods {
        let _ = write!(out, "  {:<22}", m.name);
        for (v, ci) in m.success.iter().zip(&m.success_interval) {
            let cell = format!("{:.0} ({:.0}-{:.0})", v * 100.0, ci[0] * 100.0, ci[1] * 100.0);
            let _ = write!(out, "{cell:>14}");
        }
        let _ = writeln!(out, "{:>9}", pct(m.secure.last().copied().unwrap_or(0.0)));
    }
}

/// The paired differences after N, overall and per object, in points with exact McNemar p.
fn paired_table(out: &mut String, r: &Report, n: usize) {
    let _ = writeln!(
        out,
        "paired differences after {n} adjustments (points; exact McNemar p; the same grasp and pose error for both)"
    );
    let _ = write!(out, "  {:<14}", "object");
    for p in r.paired {
        let _ = write!(out, "{:>26}", format!("{} - {}", short(&p.method), short(&p.against)));
    }
    let _ = writeln!(out);
    let cell = |d: f64, p: f64| format!("{:+.1} (p {})", d * 100.0, p_words(p));
    let _ = write!(out, "  {:<14}", "all");
    for p in r.paired {
        let _ = write!(out, "{:>26}", cell(p.difference, p.p_value));
    }
    let _ = writeln!(out);
    for (k, o) in r.settings.objects.iter().enumerate() {
        let _ = write!(out, "  {:<14}", o);
        for p in r.paired {
            let x = &p.per_object[k];
            let _ = write!(out, "{:>26}", cell(x.difference, x.p_value));
        }
        let _ = writeln!(out);
    }
    let _ = writeln!(
        out,
        "  (a none, b random, c experience, d experience with the early stop)"
    );
}

fn short(method: &str) -> &'static str {
    match method {
        "none" => "a",
        "random" => "b",
        "experience" => "c",
        "experience_early_stop" => "d",
        _ => "?",
    }
}

fn p_words(p: f64) -> String {
    if p < 0.001 { "<0.001".into() } else { format!("{p:.3}") }
}

/// How the episodes that did not end secure ended, per method.
fn failures_table(out: &mut String, r: &Report, n: usize) {
    let _ = writeln!(
        out,
        "how episodes ended after {n} adjustments when not held securely (episodes)"
    );
    let names = crate::bench::episodes::Failures::default()
        .parts()
        .map(|(name, _)| name);
    let _ = write!(out, "  {:<22}", "method");
    for name in names {
        let _ = write!(out, "{:>21}", name);
    }
    let _ = writeln!(out);
    for m in r.methods {
        let _ = write!(out, "  {:<22}", m.name);
        for (_, v) in m.failures.parts() {
            let _ = write!(out, "{v:>21}");
        }
        let _ = writeln!(out);
    }
}

/// The estimator's verdicts in the loop against what the grasps did.
fn verdicts_table(out: &mut String, r: &Report) {
    let _ = writeln!(
        out,
        "the estimator in the loop: each verdict against whether the grasp held (a lift, or the lift of a copy of the world)"
    );
    let _ = writeln!(
        out,
        "  {:<22}{:>13}{:>16}{:>17}{:>18}{:>10}{:>11}",
        "method", "stable held", "stable dropped", "unstable held", "unstable dropped", "unknown", "balanced"
    );
    for m in r.methods.iter().filter(|m| m.verdicts != Default::default()) {
        let v = &m.verdicts;
        let _ = writeln!(
            out,
            "  {:<22}{:>13}{:>16}{:>17}{:>18}{:>10}{:>11}",
            m.name,
            v.stable_held,
            v.stable_dropped,
            v.unstable_held,
            v.unstable_dropped,
            v.unstable_unknown,
            v.balanced_accuracy().map_or("-".into(), |b| format!("{b:.3}"))
        );
    }
    let _ = writeln!(
        out,
        "  (stable dropped: failing grasps let through; unstable held: grasps sent to adjustment that would have held)"
    );
}

/// The targets, each with its figure.
fn targets_lines(out: &mut String, t: &Targets, n: usize) {
    let yes = |b: bool| if b { "met" } else { "missed" };
    let _ = writeln!(out, "targets (after {n} adjustments):");
    let _ = writeln!(
        out,
        "  (a) between 35 and 65 %: {} ({})",
        pct1(t.baseline_success),
        yes(t.baseline_in_range)
    );
    let _ = writeln!(
        out,
        "  (c) - (a) at least +15 points, p < 0.01, ahead on 6 of 7 objects: {:+.1} points, p {}, ahead on {} ({})",
        t.experience_vs_none[0] * 100.0,
        p_words(t.experience_vs_none[1]),
        t.experience_ahead_on.len(),
        yes(t.experience_beats_none)
    );
    let _ = writeln!(
        out,
        "  (c) - (b) at least +5 points, p < 0.05: {:+.1} points, p {} ({})",
        t.experience_vs_random[0] * 100.0,
        p_words(t.experience_vs_random[1]),
        yes(t.experience_beats_random)
    );
    let _ = writeln!(
        out,
        "  (d) decides at least 30 % sooner than (c), success within 2 points: {} sooner, {:+.1} points ({})",
        t.early_stop_sooner_by
            .map_or("-".into(), |s| format!("{:.0} %", s * 100.0)),
        t.early_stop_difference * 100.0,
        yes(t.early_stop_meets)
    );
}

pub(super) fn tables(r: &Report) -> String {
    let mut out = String::new();
    let n = r.settings.episode.attempts;
    let _ = writeln!(out, "{}", protocol_line(r));
    if let Some(c) = &r.model.classifier {
        let _ = writeln!(out, "stability model: {}", choice_words(c));
    }
    let _ = writeln!(out);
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
    interval_table(&mut out, r, n);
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
    if !r.paired.is_empty() {
        let _ = writeln!(out);
        paired_table(&mut out, r, n);
    }
    let _ = writeln!(out);
    failures_table(&mut out, r, n);
    if r.methods.iter().any(|m| m.verdicts != Default::default()) {
        let _ = writeln!(out);
        verdicts_table(&mut out, r);
    }
    if let Some(t) = &r.targets {
        let _ = writeln!(out);
        targets_lines(&mut out, t, n);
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
        "wall time {:.0} s: database {:.0} s, stability model {:.0} s, planned grasps {:.0} s, episodes {:.0} s on {} threads",
        ts.elapsed, ts.database, ts.model, ts.planning, ts.episodes, ts.threads
    );
    let _ = writeln!(
        out,
        "database: {} grasps ({}); stability model: {} training grasps ({}); Algorithm 1's contact sets: {}",
        r.database.size,
        r.database.file,
        r.model.size,
        r.model.file,
        contact_set_words(r.settings.episode.random.link_contacts)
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
