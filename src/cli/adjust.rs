//! `grasplab bench adjust`: the Figure 3 benchmark of the tactile-experience adjustment beside
//! a random baseline, as a table, JSON, CSV and a bar chart.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::{Context, Result, bail};
use serde::Serialize;

use grasplab::bench::figure3::{Bench, BenchSettings, BenchWorld, Episode, ObjectEpisodes, Shares};
use grasplab::bench::paired::Paired;
use grasplab::experience::adjust::{AdjustSettings, Adjuster, Experience};
use grasplab::experience::kinematic::KinematicHand;
use grasplab::experience::planner::PlanSettings;
use grasplab::experience::store::Store;
use grasplab::job::cache::{default_database, progress_bar};
use grasplab::job::{check_back_off, contact_set_words};
use grasplab::model::builtin::{builtin_hand, resolve_object};
use grasplab::model::scene::ObjectSpec;
use grasplab::report::print_stdout;
use grasplab::tactile::SkinLayout;

/// What `bench adjust` takes from the command line.
pub struct AdjustBenchArgs {
    /// The experience database; `None` builds (and caches) the default one.
    pub db: Option<PathBuf>,
    /// Objects (default: the seven benchmark objects).
    pub objects: Vec<String>,
    /// Initial grasps per object.
    pub grasps_per_object: usize,
    /// Adjustments after the initial grasp.
    pub adjustments: usize,
    /// Seed.
    pub seed: u64,
    /// Print JSON.
    pub json: bool,
    /// Folder for CSV, JSON and the PNG chart.
    pub out: Option<PathBuf>,
    /// Worker threads (0: all cores).
    pub threads: usize,
    /// Algorithm 1's perturbed grasps per neighbour and DOF value.
    pub perturbations: usize,
    /// Back-off and approach distance of an adjustment, m.
    pub back_off: f32,
    /// Also run the re-close reference (the same grasp closed again in place).
    pub reclose: bool,
    /// Contact sets with one point per touching link beside the taxels
    /// ([`AdjustSettings::link_contacts`]).
    pub link_contacts: bool,
    /// Where the grasps are made.
    pub world: grasplab::bench::figure3::BenchWorld,
    /// Neighbours searched only among grasps with at least this epsilon.
    pub neighbour_epsilon_min: f64,
    /// No progress bar.
    pub quiet: bool,
}

/// One object's results.
#[derive(Serialize)]
struct ObjectResult {
    object: String,
    episodes: usize,
    experience: Shares,
    random: Shares,
    /// The re-close reference, when asked for.
    #[serde(skip_serializing_if = "Option::is_none")]
    reclose: Option<Shares>,
    /// Episodes that ended before their last adjustment (the hand could not be re-posed, or the
    /// physics blew up); their later grasps count as unstable.
    ended_early: EndedEarly,
    /// Experience against random, episode by episode (both start from the same grasp):
    /// epsilon > 0.1 after the last adjustment.
    paired: Paired,
}

/// Episodes ended early, per method.
#[derive(Serialize)]
struct EndedEarly {
    experience: usize,
    random: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    reclose: Option<usize>,
}

/// Algorithm 1 timed alone on the benchmark's own queries, one after another.
#[derive(Serialize)]
struct AloneTiming {
    queries: usize,
    threads: usize,
    mean_ms: f64,
    median_ms: f64,
    p95_ms: f64,
    max_ms: f64,
}

/// Algorithm 1's cost.
#[derive(Serialize)]
struct Timing {
    adjustments: usize,
    mean_ms: f64,
    median_ms: f64,
    p95_ms: f64,
    max_ms: f64,
    perturbations_per_adjustment: f64,
    perturbations_tried: usize,
    identity_share: f64,
    no_contact_share: f64,
    blocked_share: f64,
    /// Adjustments whose goal and the grasp itself were both blocked, re-closed re-aimed at
    /// the moved object.
    reaimed_share: f64,
    /// Median rotation of the adjustments that move the hand, degrees.
    median_angle_deg: f64,
    /// Median translation of the adjustments that move the hand, mm.
    median_shift_mm: f64,
    threads: usize,
    /// The same queries again, alone: what a controller waits for.
    alone: AloneTiming,
}

#[derive(Serialize)]
struct Means {
    experience: Shares,
    random: Shares,
    #[serde(skip_serializing_if = "Option::is_none")]
    reclose: Option<Shares>,
}

#[derive(Serialize)]
struct Report {
    objects: Vec<ObjectResult>,
    mean: Means,
    timing: Timing,
    database: DatabaseInfo,
    settings: BenchSettings,
    seconds: f64,
}

#[derive(Serialize)]
struct DatabaseInfo {
    file: String,
    grasps: usize,
    objects: Vec<String>,
}

/// `grasplab bench adjust`.
pub fn bench_adjust(a: AdjustBenchArgs) -> Result<()> {
    if a.grasps_per_object == 0 {
        bail!("--grasps-per-object must be at least 1");
    }
    let started = std::time::Instant::now();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads)
        .build()
        .context("cannot start worker threads")?;
    let db = match &a.db {
        Some(p) => p.clone(),
        None => pool.install(|| default_database(a.quiet, PlanSettings::default().samples))?,
    };
    let store = Store::open(&db)?;
    let experience = Experience::load(&store)?;
    if experience.is_empty() {
        bail!("{}: the database holds no grasps", db.display());
    }
    let hand = builtin_hand(&experience.hand)
        .with_context(|| format!("{}: the database's hand '{}'", db.display(), experience.hand))?;
    let layout = SkinLayout::new(&hand);
    let khand = KinematicHand::new(&hand, &layout);
    if a.perturbations == 0 {
        bail!("--perturbations must be at least 1");
    }
    check_back_off(a.back_off)?;
    if !(a.neighbour_epsilon_min.is_finite() && a.neighbour_epsilon_min >= 0.0) {
        bail!(
            "--neighbour-epsilon-min must be a non-negative number, not {}",
            a.neighbour_epsilon_min
        );
    }
    let adjust = AdjustSettings {
        pose_samples: a.perturbations,
        neighbour_epsilon_min: a.neighbour_epsilon_min,
        reach: a.back_off,
        link_contacts: a.link_contacts,
        ..AdjustSettings::default()
    };
    let adjuster = Adjuster::new(&experience, &khand, adjust.clone()).map_err(anyhow::Error::msg)?;
    let mut settings = BenchSettings {
        grasps_per_object: a.grasps_per_object,
        adjustments: a.adjustments,
        seed: a.seed,
        adjust,
        apply: grasplab::experience::apply::ApplySettings::default().with_back_off(a.back_off),
        reclose: a.reclose,
        world: a.world,
        ..BenchSettings::default()
    };
    if !a.objects.is_empty() {
        settings.objects = a.objects.clone();
    }
    let objects = settings
        .objects
        .iter()
        .map(|name| {
            resolve_object(&ObjectSpec {
                name: name.clone(),
                ..ObjectSpec::default()
            })
        })
        .collect::<grasplab::Result<Vec<_>>>()?;
    let stages = settings.adjustments + 1;
    let bench = Bench {
        hand: &hand,
        layout: &layout,
        objects,
        adjuster: &adjuster,
        settings,
    };

    let bar = progress_bar(a.quiet, "episodes");
    let methods = if a.reclose { 3 } else { 2 };
    bar.set_length((bench.objects.len() * bench.settings.grasps_per_object * methods) as u64);
    let done = AtomicUsize::new(0);
    let tick = || {
        bar.set_position(done.fetch_add(1, Ordering::Relaxed) as u64 + 1);
    };
    let mut all: Vec<ObjectEpisodes> = Vec::new();
    for o in 0..bench.objects.len() {
        bar.set_message(bench.objects[o].name.clone());
        all.push(pool.install(|| bench.object_episodes(o, &tick)));
    }
    bar.finish_and_clear();

    let results: Vec<ObjectResult> = bench
        .objects
        .iter()
        .zip(&all)
        .map(|(obj, x)| {
            let ended = |v: &[Episode]| v.iter().filter(|x| x.failed.is_some()).count();
            ObjectResult {
                object: obj.name.clone(),
                episodes: x.experience.iter().filter(|x| !x.epsilon.is_empty()).count(),
                experience: Shares::of(&x.experience, stages),
                random: Shares::of(&x.random, stages),
                reclose: a.reclose.then(|| Shares::of(&x.reclose, stages)),
                ended_early: EndedEarly {
                    experience: ended(&x.experience),
                    random: ended(&x.random),
                    reclose: a.reclose.then(|| ended(&x.reclose)),
                },
                paired: paired_last(&x.experience, &x.random),
            }
        })
        .collect();
    let mean = Means {
        experience: Shares::mean(&results.iter().map(|r| &r.experience).collect::<Vec<_>>()),
        random: Shares::mean(&results.iter().map(|r| &r.random).collect::<Vec<_>>()),
        reclose: a
            .reclose
            .then(|| Shares::mean(&results.iter().filter_map(|r| r.reclose.as_ref()).collect::<Vec<_>>())),
    };
    let experience_episodes: Vec<&Episode> = all.iter().flat_map(|x| &x.experience).collect();
    let alone = pool.install(|| time_alone(&adjuster, &experience_episodes, 200));
    let timing = timing_of(&experience_episodes, pool.current_num_threads(), alone);
    let report = Report {
        objects: results,
        mean,
        timing,
        database: DatabaseInfo {
            file: db.display().to_string(),
            grasps: experience.len(),
            objects: store.meta().objects.clone(),
        },
        settings: bench.settings.clone(),
        seconds: started.elapsed().as_secs_f64(),
    };
    if let Some(dir) = &a.out {
        write_outputs(dir, &report, &all)?;
    }
    if a.json {
        print_stdout(&(serde_json::to_string_pretty(&report)? + "\n"));
    } else {
        print_stdout(&table(&report));
    }
    Ok(())
}

/// Experience against random after the last adjustment (epsilon > 0.1), pair by pair: episode
/// i of both starts from the same initial grasp. Pairs where either had no initial grasp are
/// left out.
fn paired_last(experience: &[Episode], random: &[Episode]) -> Paired {
    let stable = |e: &Episode| e.epsilon.last().is_some_and(|&x| x > 0.1);
    let (a, b): (Vec<bool>, Vec<bool>) = experience
        .iter()
        .zip(random)
        .filter(|(x, y)| !x.epsilon.is_empty() && !y.epsilon.is_empty())
        .map(|(x, y)| {
            debug_assert_eq!(x.index, y.index, "episodes pair by index");
            (stable(x), stable(y))
        })
        .unzip();
    Paired::of(&a, &b)
}

/// Percentiles of milliseconds: mean, median, p95, max.
fn percentiles(mut ms: Vec<f64>) -> [f64; 4] {
    ms.sort_by(f64::total_cmp);
    let n = ms.len();
    let at = |q: f64| {
        if n == 0 {
            0.0
        } else {
            ms[((n - 1) as f64 * q).round() as usize]
        }
    };
    [ms.iter().sum::<f64>() / n.max(1) as f64, at(0.5), at(0.95), at(1.0)]
}

/// Run up to `limit` of the benchmark's Algorithm 1 queries again, one at a time (each may use
/// every worker thread over its neighbours), nothing else running.
fn time_alone(adjuster: &Adjuster, episodes: &[&Episode], limit: usize) -> AloneTiming {
    let queries: Vec<_> = episodes.iter().flat_map(|e| &e.queries).take(limit).collect();
    let ms: Vec<f64> = queries
        .iter()
        .map(|q| {
            let t = std::time::Instant::now();
            let _ = adjuster.adjust(&q.contacts, &q.dofs, q.seed);
            t.elapsed().as_secs_f64() * 1000.0
        })
        .collect();
    let [mean_ms, median_ms, p95_ms, max_ms] = percentiles(ms);
    AloneTiming {
        queries: queries.len(),
        threads: rayon::current_num_threads(),
        mean_ms,
        median_ms,
        p95_ms,
        max_ms,
    }
}

fn timing_of(episodes: &[&Episode], threads: usize, alone: AloneTiming) -> Timing {
    let ms: Vec<f64> = episodes.iter().flat_map(|e| e.adjust_ms.iter().copied()).collect();
    let n = ms.len();
    let [mean_ms, median_ms, p95_ms, max_ms] = percentiles(ms);
    let tried: usize = episodes.iter().flat_map(|e| &e.evaluated).sum();
    let adjusted: usize = episodes.iter().map(|e| e.adjusted).sum();
    let share = |k: usize| k as f64 / adjusted.max(1) as f64;
    let moving: Vec<&grasplab::bench::figure3::AdjustSize> = episodes
        .iter()
        .flat_map(|e| &e.sizes)
        .filter(|s| s.angle > 0.0 || s.shift > 0.0)
        .collect();
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(0.0)
    };
    Timing {
        adjustments: n,
        mean_ms,
        median_ms,
        p95_ms,
        max_ms,
        perturbations_per_adjustment: tried as f64 / n.max(1) as f64,
        perturbations_tried: tried,
        identity_share: share(episodes.iter().map(|e| e.identity).sum()),
        no_contact_share: share(episodes.iter().map(|e| e.no_contacts).sum()),
        blocked_share: share(episodes.iter().map(|e| e.blocked).sum()),
        reaimed_share: share(episodes.iter().map(|e| e.reaimed).sum()),
        median_angle_deg: median(moving.iter().map(|s| (s.angle as f64).to_degrees()).collect()),
        median_shift_mm: median(moving.iter().map(|s| s.shift as f64 * 1000.0).collect()),
        threads,
        alone,
    }
}

fn row(out: &mut String, object: &str, method: &str, values: &[f64]) {
    let _ = write!(out, "{object:<12} {method:<11}");
    for v in values {
        let _ = write!(out, " {:>5.0}%", v * 100.0);
    }
    out.push('\n');
}

/// A p-value in two decimals, in powers of ten below 0.01.
fn p_text(p: f64) -> String {
    if p < 0.01 {
        format!("{p:.1e}")
    } else {
        format!("{p:.2}")
    }
}

/// The paired comparison of experience and random: per object, and how many differences are
/// more than chance.
fn paired_summary(out: &mut String, r: &Report, adjustments: usize) {
    let per: Vec<String> = r
        .objects
        .iter()
        .map(|o| {
            format!(
                "{} {} / {} (p {})",
                o.object,
                o.paired.first_only,
                o.paired.second_only,
                p_text(o.paired.p_value)
            )
        })
        .collect();
    // Objects where experience's one-sided pairs compare with random's as `way`.
    let count = |way: std::cmp::Ordering, significant: bool| {
        r.objects
            .iter()
            .filter(|o| {
                let p = &o.paired;
                p.first_only.cmp(&p.second_only) == way && (!significant || p.p_value < 0.05)
            })
            .count()
    };
    let pooled = Paired::pooled(&r.objects.iter().map(|o| o.paired).collect::<Vec<_>>());
    let _ = writeln!(
        out,
        "paired, epsilon > 0.1 after {adjustments} (episode i of both methods starts from the same grasp), pairs stable with experience only / random only (McNemar exact p): {}",
        per.join(", ")
    );
    let _ = writeln!(
        out,
        "  experience ahead on {} objects ({} with p < 0.05), behind on {} ({} with p < 0.05); all objects pooled {} / {} (p {})",
        count(std::cmp::Ordering::Greater, false),
        count(std::cmp::Ordering::Greater, true),
        count(std::cmp::Ordering::Less, false),
        count(std::cmp::Ordering::Less, true),
        pooled.first_only,
        pooled.second_only,
        p_text(pooled.p_value)
    );
}

fn table(r: &Report) -> String {
    let mut out = String::new();
    let stages = r.settings.adjustments + 1;
    for (title, pick) in [
        ("(a) share of grasps with epsilon > 0", 0usize),
        ("(b) share of grasps with epsilon > 0.1", 1),
    ] {
        let get = |s: &Shares| {
            if pick == 0 {
                s.epsilon_positive.clone()
            } else {
                s.epsilon_above_0_1.clone()
            }
        };
        let _ = writeln!(out, "Figure 3 {title}: after the initial grasp (0) and each adjustment");
        let _ = write!(out, "{:<12} {:<11}", "object", "method");
        for k in 0..stages {
            let _ = write!(out, " {k:>6}");
        }
        out.push('\n');
        for o in &r.objects {
            row(&mut out, &o.object, "experience", &get(&o.experience));
            row(&mut out, "", "random", &get(&o.random));
            if let Some(re) = &o.reclose {
                row(&mut out, "", "re-close", &get(re));
            }
        }
        row(&mut out, "mean", "experience", &get(&r.mean.experience));
        row(&mut out, "", "random", &get(&r.mean.random));
        if let Some(re) = &r.mean.reclose {
            row(&mut out, "", "re-close", &get(re));
        }
        out.push('\n');
    }
    let above = &r.mean.experience.epsilon_above_0_1;
    let (first, last) = (above[0], above[above.len() - 1]);
    let _ = writeln!(
        out,
        "epsilon > 0.1, mean over objects: {:.0}% initially, {:.0}% after {} adjustments ({}; goal: twice the initial share); random baseline {:.0}%",
        first * 100.0,
        last * 100.0,
        stages - 1,
        if first > 0.0 {
            format!("{:.2}x", last / first)
        } else {
            "no initial grasps".to_string()
        },
        r.mean.random.epsilon_above_0_1[stages - 1] * 100.0
    );
    paired_summary(&mut out, r, stages - 1);
    if let Some(re) = &r.mean.reclose {
        let ahead = |f: fn(&ObjectResult) -> Option<&Shares>| {
            r.objects
                .iter()
                .filter(|o| {
                    f(o).is_some_and(|b| o.experience.epsilon_above_0_1[stages - 1] > b.epsilon_above_0_1[stages - 1])
                })
                .count()
        };
        let _ = writeln!(
            out,
            "re-close reference (the same grasp closed again in place each time): {:.0}% after {} ({:.2}x); experience ahead of it on {} of {} objects, of random adjustments on {}",
            re.epsilon_above_0_1[stages - 1] * 100.0,
            stages - 1,
            re.epsilon_above_0_1[stages - 1] / re.epsilon_above_0_1[0].max(1e-12),
            ahead(|o| o.reclose.as_ref()),
            r.objects.len(),
            ahead(|o| Some(&o.random))
        );
    }
    let t = &r.timing;
    let _ = writeln!(
        out,
        "Algorithm 1 (k = {}): {} adjustments, {:.1} ms mean, {:.1} median, {:.1} p95, {:.1} max ({} worker threads busy; target 50 ms); {:.0} perturbed grasps synthesised per adjustment; identities {:.0}% (nothing to look up: {:.0}%), goals blocked {:.0}% (the grasp itself too, re-aimed at the moved object: {:.0}%); median move {:.1} degrees, {:.1} mm",
        r.settings.adjust.k,
        t.adjustments,
        t.mean_ms,
        t.median_ms,
        t.p95_ms,
        t.max_ms,
        t.threads,
        t.perturbations_per_adjustment,
        t.identity_share * 100.0,
        t.no_contact_share * 100.0,
        t.blocked_share * 100.0,
        t.reaimed_share * 100.0,
        t.median_angle_deg,
        t.median_shift_mm
    );
    let _ = writeln!(
        out,
        "Algorithm 1 alone (the same queries one after another, {} threads): {:.1} ms mean, {:.1} median, {:.1} p95, {:.1} max over {} adjustments",
        t.alone.threads, t.alone.mean_ms, t.alone.median_ms, t.alone.p95_ms, t.alone.max_ms, t.alone.queries
    );
    let ended = |f: fn(&EndedEarly) -> usize| r.objects.iter().map(|o| f(&o.ended_early)).sum::<usize>();
    let episodes: usize = r.objects.iter().map(|o| o.episodes).sum();
    let _ = writeln!(
        out,
        "episodes ended early (the hand could not be re-posed, or the physics blew up; later grasps count as unstable): experience {} of {episodes}, random {}{}",
        ended(|e| e.experience),
        ended(|e| e.random),
        if r.mean.reclose.is_some() {
            format!(", re-close {}", ended(|e| e.reclose.unwrap_or(0)))
        } else {
            String::new()
        }
    );
    let _ = writeln!(
        out,
        "{} episodes per object and method; database {} ({} grasps); contact sets: {}; {}; {:.0} s",
        r.settings.grasps_per_object,
        r.database.file,
        r.database.grasps,
        contact_set_words(r.settings.adjust.link_contacts),
        match r.settings.world {
            BenchWorld::Dynamic => "world: the simulation",
            BenchWorld::Kinematic => "world: kinematic (the object fixed, kinematic closings and epsilon)",
        },
        r.seconds
    );
    out
}

fn write_outputs(dir: &Path, report: &Report, all: &[ObjectEpisodes]) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let stages = report.settings.adjustments + 1;
    let mut shares = csv::Writer::from_path(dir.join("figure3.csv"))?;
    shares.write_record([
        "object",
        "method",
        "adjustments",
        "epsilon_positive",
        "epsilon_above_0_1",
    ])?;
    let mut put = |object: &str, method: &str, s: &Shares| -> Result<()> {
        for k in 0..stages {
            shares.write_record([
                object.to_string(),
                method.to_string(),
                k.to_string(),
                s.epsilon_positive[k].to_string(),
                s.epsilon_above_0_1[k].to_string(),
            ])?;
        }
        Ok(())
    };
    for o in &report.objects {
        put(&o.object, "experience", &o.experience)?;
        put(&o.object, "random", &o.random)?;
        if let Some(re) = &o.reclose {
            put(&o.object, "reclose", re)?;
        }
    }
    put("mean", "experience", &report.mean.experience)?;
    put("mean", "random", &report.mean.random)?;
    if let Some(re) = &report.mean.reclose {
        put("mean", "reclose", re)?;
    }
    shares.flush()?;

    let mut ep = csv::Writer::from_path(dir.join("episodes.csv"))?;
    let mut header = vec!["object".to_string(), "method".into(), "index".into()];
    header.extend((0..stages).map(|k| format!("epsilon_{k}")));
    header.extend((0..stages).map(|k| format!("taxels_{k}")));
    header.extend((0..stages).map(|k| format!("links_{k}")));
    header.extend(["adjusted", "identity", "blocked", "reaimed", "failed"].map(String::from));
    ep.write_record(&header)?;
    for e in all
        .iter()
        .flat_map(|x| x.experience.iter().chain(&x.random).chain(&x.reclose))
    {
        if e.epsilon.is_empty() {
            continue;
        }
        let mut rec = vec![
            e.object.clone(),
            serde_json::to_value(e.method)?.as_str().unwrap_or_default().to_string(),
            e.index.to_string(),
        ];
        rec.extend(e.epsilon.iter().map(|v| v.to_string()));
        rec.extend(e.taxels.iter().map(|v| v.to_string()));
        rec.extend(e.links.iter().map(|v| v.to_string()));
        rec.extend([
            e.adjusted.to_string(),
            e.identity.to_string(),
            e.blocked.to_string(),
            e.reaimed.to_string(),
            e.failed.clone().unwrap_or_default(),
        ]);
        ep.write_record(&rec)?;
    }
    ep.flush()?;
    std::fs::write(dir.join("figure3.json"), serde_json::to_string_pretty(report)? + "\n")
        .with_context(|| format!("cannot write {}", dir.join("figure3.json").display()))?;
    let groups: Vec<String> = report.objects.iter().map(|o| o.object.clone()).collect();
    let pick = |f: fn(&Shares) -> &Vec<f64>| -> Vec<[Vec<f64>; 2]> {
        report
            .objects
            .iter()
            .map(|o| [f(&o.experience).clone(), f(&o.random).clone()])
            .collect()
    };
    grasplab::plot::figure3(
        &dir.join("figure3.png"),
        &groups,
        &[
            ("(a) grasps with epsilon > 0", pick(|s| &s.epsilon_positive)),
            ("(b) grasps with epsilon > 0.1", pick(|s| &s.epsilon_above_0_1)),
        ],
    )?;
    Ok(())
}
