//! The main job as a regression gate: a run against a saved `--json` result of the same
//! protocol, scale, seed and objects. Episode i of both runs starts from the same grasp and
//! pose error, so each method's success after the last adjustment is compared pair by pair:
//! a fall by more than the paired 95 % interval is a regression.

use serde::Deserialize;

use super::episodes::{BenchSettings, MethodSummary, ObjectSummary};
use super::paired::paired_half_width;

/// What a gate reads of a saved result (the rest of the file is ignored).
#[derive(Clone, Debug, Deserialize)]
pub struct SavedRun {
    /// Each method over every object.
    pub methods: Vec<MethodSummary>,
    /// Each object.
    pub objects: Vec<ObjectSummary>,
    /// The settings it ran with.
    pub settings: BenchSettings,
}

/// One method on one object (or `all`): the baseline's success after N and this run's.
#[derive(Clone, Debug, PartialEq)]
pub struct GateRow {
    /// The method.
    pub method: String,
    /// The object, or `all`.
    pub object: String,
    /// The baseline's success after N.
    pub baseline: f64,
    /// This run's.
    pub current: f64,
    /// Half the width of the paired difference's 95 % interval.
    pub half_width: f64,
}

impl GateRow {
    /// Whether this run fell below the baseline by more than the interval.
    pub fn regressed(&self) -> bool {
        self.current - self.baseline < -self.half_width - 1e-12
    }
}

/// Why two runs cannot be compared, in words; `None` when they can.
pub fn incompatible(baseline: &BenchSettings, current: &BenchSettings) -> Option<String> {
    let differ = |what: &str, a: String, b: String| Some(format!("the baseline's {what} is {a}, this run's {b}"));
    let p = |s: &BenchSettings| {
        format!(
            "{} (sigma_xy {} m, sigma_yaw {} rad, {} planned grasps)",
            s.protocol.name.name(),
            s.protocol.sigma_xy,
            s.protocol.sigma_yaw,
            s.protocol.planned_grasps
        )
    };
    if baseline.protocol != current.protocol {
        return differ("protocol", p(baseline), p(current));
    }
    if baseline.objects != current.objects {
        return differ("object set", baseline.objects.join(","), current.objects.join(","));
    }
    if baseline.episodes_per_object != current.episodes_per_object {
        return differ(
            "scale",
            format!("{} episodes per object", baseline.episodes_per_object),
            format!("{}", current.episodes_per_object),
        );
    }
    if baseline.episode.attempts != current.episode.attempts {
        return differ(
            "number of adjustments",
            baseline.episode.attempts.to_string(),
            current.episode.attempts.to_string(),
        );
    }
    if baseline.seed != current.seed {
        return differ("seed", baseline.seed.to_string(), current.seed.to_string());
    }
    None
}

fn row(object: &str, base: &MethodSummary, cur: &MethodSummary) -> GateRow {
    let last = |m: &MethodSummary| m.success.last().copied().unwrap_or(0.0);
    let (mut gained, mut lost, mut pairs) = (0, 0, 0);
    for (b, c) in base.outcomes.chars().zip(cur.outcomes.chars()) {
        if b == '-' || c == '-' {
            continue;
        }
        pairs += 1;
        match (b, c) {
            ('0', '1') => gained += 1,
            ('1', '0') => lost += 1,
            _ => {}
        }
    }
    GateRow {
        method: cur.name.clone(),
        object: object.to_string(),
        baseline: last(base),
        current: last(cur),
        half_width: paired_half_width(gained, lost, pairs),
    }
}

/// Compare every method both runs hold, over all objects and per object.
pub fn compare(baseline: &SavedRun, current: &SavedRun) -> Result<Vec<GateRow>, String> {
    if let Some(why) = incompatible(&baseline.settings, &current.settings) {
        return Err(why);
    }
    let mut rows = Vec::new();
    let find = |ms: &[MethodSummary], name: &str| ms.iter().find(|m| m.name == name).cloned();
    for cur in &current.methods {
        let Some(base) = find(&baseline.methods, &cur.name) else {
            continue;
        };
        if base.outcomes.is_empty() {
            return Err(format!(
                "the baseline's method '{}' has no per-episode outcomes (a file from before they were written): save it again",
                base.name
            ));
        }
        rows.push(row("all", &base, cur));
        for o in &current.objects {
            let b = baseline.objects.iter().find(|x| x.object == o.object);
            if let (Some(b), Some(c)) = (b.and_then(|b| find(&b.methods, &cur.name)), find(&o.methods, &cur.name)) {
                rows.push(row(&o.object, &b, &c));
            }
        }
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::episodes::{Summary, summarise};
    use crate::episode::{EpisodeResult, Method};

    fn run(held: &[bool]) -> (BenchSettings, Summary) {
        let settings = BenchSettings {
            objects: vec!["o".into()],
            episodes_per_object: held.len(),
            methods: vec![Method::None],
            ..BenchSettings::default()
        };
        let episodes: Vec<EpisodeResult> = held
            .iter()
            .enumerate()
            .map(|(i, &h)| {
                let mut e = EpisodeResult::new("o", i, 0, Method::None);
                e.attempts.push(crate::episode::controller::AttemptLog {
                    attempt: 0,
                    close_end: 1.0,
                    closing_time: 0.5,
                    close_ended: "stalled".into(),
                    declared_stable: None,
                    verdict: None,
                    epsilon: 0.2,
                    taxels: 3,
                    links: 3,
                    lift: None,
                    carry: None,
                    would_have_held: None,
                    adjustment: None,
                });
                e.held_after = h.then_some(0);
                e
            })
            .collect();
        let summary = summarise(&settings, &episodes);
        (settings, summary)
    }

    fn saved(s: &BenchSettings, summary: &Summary) -> SavedRun {
        // Through JSON, as a baseline file is read.
        let json = serde_json::json!({
            "methods": summary.methods,
            "objects": summary.objects,
            "settings": s,
            "time_split": {},
        });
        serde_json::from_value(json).unwrap()
    }

    #[test]
    fn a_run_passes_against_itself_and_fails_against_a_better_baseline() {
        let (s, summary) = run(&[true, false, true, true, false, true, false, true, true, false]);
        let current = saved(&s, &summary);
        let rows = compare(&current, &current).unwrap();
        assert!(rows.iter().all(|r| !r.regressed()), "{rows:?}");
        let mut better = current.clone();
        for m in better
            .methods
            .iter_mut()
            .chain(better.objects.iter_mut().flat_map(|o| o.methods.iter_mut()))
        {
            for v in m.success.iter_mut() {
                *v += 0.2;
            }
        }
        let rows = compare(&better, &current).unwrap();
        let failed: Vec<&GateRow> = rows.iter().filter(|r| r.regressed()).collect();
        assert!(!failed.is_empty());
        assert!(failed.iter().all(|r| r.method == "none"), "{failed:?}");
        assert!(failed.iter().any(|r| r.object == "o"));
        // A real fall beyond the pairs' noise fails; one discordant pair does not.
        let (_, worse) = run(&[false, false, false, true, false, true, false, false, true, false]);
        let rows = compare(&current, &saved(&s, &worse)).unwrap();
        assert!(rows.iter().any(|r| r.regressed()), "{rows:?}");
        let (_, one_off) = run(&[true, false, true, true, false, true, false, true, false, false]);
        let rows = compare(&current, &saved(&s, &one_off)).unwrap();
        assert!(rows.iter().all(|r| !r.regressed()), "{rows:?}");
    }

    #[test]
    fn a_baseline_of_another_protocol_scale_or_object_set_is_refused() {
        let (s, summary) = run(&[true, false, true]);
        let current = saved(&s, &summary);
        let mut other = current.clone();
        other.settings.protocol.sigma_xy = 0.02;
        let e = compare(&other, &current).unwrap_err();
        assert!(e.contains("protocol") && e.contains("sigma_xy 0.02"), "{e}");
        let mut other = current.clone();
        other.settings.protocol.name = crate::bench::protocol::ProtocolName::RandomPregrasp;
        assert!(compare(&other, &current).unwrap_err().contains("random-pregrasp"));
        let mut other = current.clone();
        other.settings.episodes_per_object = 60;
        assert!(compare(&other, &current).unwrap_err().contains("scale"));
        let mut other = current.clone();
        other.settings.objects = vec!["p".into()];
        assert!(compare(&other, &current).unwrap_err().contains("object set"));
    }
}
