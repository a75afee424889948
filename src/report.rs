//! Run summaries: tables for people, JSON and CSV for tools.

use std::io::Write;

use serde::Serialize;

use crate::assess::TrialReport;
pub use crate::files::{csv_record, write_file};
use crate::model::HandModel;
use crate::sim::{Outcome, TrialResult};

/// Counts and rates over the trials of a run.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Number of trials.
    pub trials: usize,
    /// Trials whose pre-grasp was valid (all but `invalid_pregrasp`): the grasps the rates
    /// below are over.
    pub valid_trials: usize,
    /// Fraction of valid trials with outcome `held`.
    pub held_fraction: f64,
    /// Trials per outcome.
    pub outcomes: std::collections::BTreeMap<&'static str, usize>,
    /// Mean closing time over trials that touched the object, s.
    pub mean_closing_time: f64,
    /// Total simulated physics steps.
    pub steps: usize,
    /// Fraction of valid trials whose grasp at the end of closing has epsilon > 0 (force closure).
    pub epsilon_positive_fraction: f64,
    /// Fraction of valid trials with epsilon > 0.1 (what the experience database keeps).
    pub epsilon_above_0_1_fraction: f64,
}

impl Summary {
    /// Summarise results.
    pub fn of(reports: &[TrialReport]) -> Summary {
        let mut outcomes = std::collections::BTreeMap::new();
        for o in Outcome::ALL {
            outcomes.insert(o.name(), reports.iter().filter(|r| r.trial.outcome == o).count());
        }
        let valid: Vec<&TrialReport> = reports.iter().filter(|r| r.trial.outcome.is_valid()).collect();
        let touched: Vec<&TrialResult> = valid
            .iter()
            .map(|r| &r.trial)
            .filter(|r| r.outcome != Outcome::NoContact)
            .collect();
        let mean_closing_time = if touched.is_empty() {
            0.0
        } else {
            touched.iter().map(|r| r.closing_time as f64).sum::<f64>() / touched.len() as f64
        };
        let share = |n: usize| {
            if valid.is_empty() {
                0.0
            } else {
                n as f64 / valid.len() as f64
            }
        };
        let epsilon_above = |bound: f64| {
            share(
                valid
                    .iter()
                    .filter(|r| r.quality.as_ref().is_some_and(|q| q.epsilon > bound))
                    .count(),
            )
        };
        Summary {
            trials: reports.len(),
            valid_trials: valid.len(),
            held_fraction: share(outcomes["held"]),
            outcomes,
            mean_closing_time,
            steps: reports.iter().map(|r| r.trial.steps).sum(),
            epsilon_positive_fraction: epsilon_above(0.0),
            epsilon_above_0_1_fraction: epsilon_above(0.1),
        }
    }

    /// A table for people; `seconds` is the wall time of the run.
    pub fn table(&self, seconds: f64) -> String {
        let mut s = String::new();
        s.push_str(&format!("{:<22}{:>10}\n", "trials", self.trials));
        s.push_str(&format!("{:<22}{:>10}\n", "valid pre-grasps", self.valid_trials));
        s.push_str(&format!(
            "{:<22}{:>9.1}%\n",
            "held (of valid)",
            self.held_fraction * 100.0
        ));
        for (name, n) in &self.outcomes {
            s.push_str(&format!("  {:<20}{:>10}\n", name, n));
        }
        s.push_str(&format!(
            "{:<22}{:>9.3}s\n",
            "mean closing time", self.mean_closing_time
        ));
        s.push_str(&format!(
            "{:<22}{:>9.1}%\n",
            "epsilon > 0",
            self.epsilon_positive_fraction * 100.0
        ));
        s.push_str(&format!(
            "{:<22}{:>9.1}%\n",
            "epsilon > 0.1",
            self.epsilon_above_0_1_fraction * 100.0
        ));
        s.push_str(&format!("{:<22}{:>10}\n", "physics steps", self.steps));
        if seconds > 0.0 {
            s.push_str(&format!(
                "{:<22}{:>10.0}\n",
                "steps per second",
                self.steps as f64 / seconds
            ));
            s.push_str(&format!("{:<22}{:>9.2}s\n", "wall time", seconds));
        }
        s
    }
}

/// Per-trial rows as CSV (one row per trial).
/// Quality columns are empty for a trial without a grasp to grade (no contact at the end of
/// closing, an invalid pre-grasp).
pub fn trials_csv(reports: &[TrialReport]) -> String {
    let mut s = String::from(
        "index,seed,outcome,family,pitch_deg,yaw_deg,roll_deg,depth,pregrasp_tries,closing_time,stalled,grip_force,object_rise,steps,epsilon,volume,force_closure,contact_links\n",
    );
    for report in reports {
        let r = &report.trial;
        let p = &r.pregrasp;
        let q = report.quality.as_ref();
        let cell = |v: Option<String>| v.unwrap_or_default();
        s.push_str(&csv_record([
            r.index.to_string(),
            r.seed.to_string(),
            r.outcome.name().to_string(),
            p.family.clone(),
            p.pitch_deg.to_string(),
            p.yaw_deg.to_string(),
            p.roll_deg.to_string(),
            p.depth.to_string(),
            r.pregrasp_tries.to_string(),
            r.closing_time.to_string(),
            r.stalled.to_string(),
            r.grip_force.to_string(),
            r.object_rise.to_string(),
            r.steps.to_string(),
            cell(q.map(|q| q.epsilon.to_string())),
            cell(q.and_then(|q| q.volume).map(|v| v.to_string())),
            cell(q.map(|q| q.force_closure().to_string())),
            r.contact_links.join(";"),
        ]));
    }
    s
}

/// A trial's recorded steps as CSV: time, phase, attempt, joints, palm frame and object poses,
/// contact totals.
pub fn steps_csv(hand: &HandModel, r: &TrialResult) -> String {
    let mut header: Vec<String> = ["time", "phase", "attempt"].map(String::from).to_vec();
    header.extend(hand.joints.iter().map(|j| format!("q_{}", j.name)));
    for who in ["palm", "object"] {
        for c in ["x", "y", "z", "qx", "qy", "qz", "qw"] {
            header.push(format!("{who}_{c}"));
        }
    }
    header.extend(["contacts".to_string(), "normal_force".to_string()]);
    let mut s = csv_record(&header);
    for step in &r.record {
        let mut line = format!("{},{},{}", step.time, step.phase.name(), step.attempt);
        for v in step.joints.iter().chain(&step.palm).chain(&step.object) {
            line.push_str(&format!(",{v}"));
        }
        let force: f32 = step.contacts.iter().map(|c| c.force).sum();
        line.push_str(&format!(",{},{}\n", step.contacts.len(), force));
        s.push_str(&line);
    }
    s
}

/// A trial's recorded contacts as CSV, one row per contact point per step.
pub fn contacts_csv(hand: &HandModel, r: &TrialResult) -> String {
    let mut s = String::from("step,time,link,px,py,pz,nx,ny,nz,force,depth\n");
    for (k, step) in r.record.iter().enumerate() {
        for c in &step.contacts {
            let n = |v: f32| v.to_string();
            s.push_str(&csv_record([
                k.to_string(),
                n(step.time),
                hand.bodies[c.body].name.clone(),
                n(c.point.x),
                n(c.point.y),
                n(c.point.z),
                n(c.normal.x),
                n(c.normal.y),
                n(c.normal.z),
                n(c.force),
                n(c.depth),
            ]));
        }
    }
    s
}

/// Flush stdout, ignoring a closed pipe.
pub fn print_stdout(text: &str) {
    let mut out = std::io::stdout().lock();
    let _ = out.write_all(text.as_bytes());
    let _ = out.flush();
}
