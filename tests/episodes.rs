//! Episodes end to end: the controller's decisions on real trials, the benchmark (the main job)
//! with a real database and a real trained model, its determinism, sharding and bad input.

mod common;

use std::path::Path;
use std::process::{Command, Output};

use grasplab::episode::controller::Action;
use grasplab::episode::{EpisodeContext, EpisodeResult, EpisodeSettings, EpisodeWatch, Method, run_episode};
use grasplab::model::HandModel;
use grasplab::model::builtin::{builtin_hand, resolve_object};
use grasplab::model::scene::Scene;
use grasplab::sim::script::plan_start;
use grasplab::sim::{Trial, TrialSetup, trial_seed};
use grasplab::stability::StabilityModel;
use grasplab::tactile::{SkinLayout, TactileSensor};
use rand::SeedableRng;

fn grasplab(args: &[&str]) -> Output {
    // The planned grasps and any default these runs build stay in the test's own cache.
    Command::new(env!("CARGO_BIN_EXE_grasplab"))
        .env(
            "GRASPLAB_CACHE",
            Path::new(env!("CARGO_TARGET_TMPDIR")).join("episodes-cache"),
        )
        .args(args)
        .output()
        .expect("the binary runs")
}

fn ok(args: &[&str]) -> String {
    let out = grasplab(args);
    assert!(
        out.status.success(),
        "grasplab {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn err(args: &[&str]) -> String {
    let out = grasplab(args);
    assert!(!out.status.success(), "grasplab {args:?} should fail");
    String::from_utf8(out.stderr).unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Episode 0 of the default scene (Barrett, top grasps of the cylinder) with `model`.
fn default_episode(model: &StabilityModel, method: Method, attempts: usize) -> EpisodeResult {
    let settings = EpisodeSettings {
        attempts,
        ..EpisodeSettings::default()
    };
    episode_with(&builtin_hand("barrett").unwrap(), model, &settings, method)
}

/// Episode 0 of the default scene with this hand, model and settings.
fn episode_with(hand: &HandModel, model: &StabilityModel, settings: &EpisodeSettings, method: Method) -> EpisodeResult {
    let scene = Scene::default();
    let objects = vec![resolve_object(&scene.objects[0]).unwrap()];
    let setup = TrialSetup {
        scene: &scene,
        hand,
        objects: &objects,
        record: false,
    };
    let seed = trial_seed(scene.seed, 0);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let start = plan_start(&setup, &mut rng).unwrap();
    let mut trial = Trial::new(&setup, start.x_w_palm, &start.pregrasp.preshape).unwrap();
    let layout = SkinLayout::new(hand);
    let sensor = TactileSensor::new(hand, &layout, 0, seed, false);
    let mut watch = EpisodeWatch::new(sensor, hand, Some(model)).logging(true);
    // No adjuster: an experience episode that asked for an adjustment would fail, saying so.
    let ctx = EpisodeContext {
        hand,
        object: &objects[0],
        adjuster: None,
        settings,
    };
    let mut r = EpisodeResult::new("cylinder", 0, seed, method);
    run_episode(&ctx, method, &mut trial, &start.pregrasp.preshape, &mut watch, &mut r);
    // The log covers every step, and the estimator ran on the closes only.
    assert_eq!(watch.log.len(), r.steps);
    assert!(
        watch
            .log
            .iter()
            .all(|l| l.class.is_some() == (l.phase == grasplab::sim::Phase::Close))
    );
    r
}

#[test]
fn an_episode_stable_at_once_lifts_and_never_adjusts() {
    let hand = builtin_hand("barrett").unwrap();
    let stable = common::constant_model(&hand, -1.0, false);
    let full = default_episode(&stable, Method::Experience, 5);
    assert_eq!(full.failed, None);
    assert_eq!(full.attempts.len(), 1, "{:?}", full.decisions);
    assert!(full.attempts[0].adjustment.is_none());
    assert_eq!(full.attempts[0].verdict, Some(true));
    assert_eq!(full.decisions[0].action, Action::Lift);
    assert!(
        full.decisions[0].reason.contains("declared the grasp stable"),
        "{:?}",
        full.decisions
    );
    assert_eq!(full.held_after, Some(0), "the default grasp holds the cylinder");
    // With the early stop the close ends at its first step, and the lift is decided sooner.
    let early = default_episode(&stable, Method::ExperienceEarlyStop, 5);
    assert_eq!(early.attempts[0].close_ended, "stopped");
    assert_eq!(full.attempts[0].close_ended, "stalled");
    assert!(early.attempts[0].closing_time < full.attempts[0].closing_time);
    assert_eq!(early.decisions[0].action, Action::Lift);
    assert!(early.decisions[0].time < full.decisions[0].time);
}

#[test]
fn an_unstable_close_asks_for_an_adjustment_says_why_and_stops_at_n() {
    let hand = builtin_hand("barrett").unwrap();
    let never = common::constant_model(&hand, 1.0, false);
    let r = default_episode(&never, Method::Random, 2);
    assert_eq!(r.failed, None);
    assert_eq!(r.attempts.len(), 3, "the initial grasp and two adjustments");
    assert!(
        r.attempts[..2]
            .iter()
            .all(|a| a.adjustment.is_some() && a.lift.is_none())
    );
    assert!(r.attempts[2].adjustment.is_none() && r.attempts[2].lift.is_some());
    let adjust: Vec<_> = r.decisions.iter().filter(|d| d.action == Action::Adjust).collect();
    assert_eq!(adjust.len(), 2);
    assert!(adjust[0].reason.contains("without a stable verdict"), "{:?}", adjust[0]);
    let lift = r.decisions.iter().find(|d| d.action == Action::Lift).unwrap();
    assert_eq!(lift.attempt, 2);
    assert!(lift.reason.contains("no adjustment left"), "{lift:?}");
    // No adjustment at all: one grasp, lifted whatever the estimator thinks.
    let none = default_episode(&never, Method::None, 2);
    assert_eq!(none.attempts.len(), 1);
    assert_eq!(none.attempts[0].verdict, None);
    // An experience episode without a database fails loudly instead of adjusting blind.
    let blind = default_episode(&never, Method::Experience, 2);
    assert!(blind.failed.unwrap().contains("experience database"));
}

#[test]
fn a_grasp_the_pads_do_not_feel_is_lifted_to_test_it_unless_asked_to_adjust() {
    // A skin whose dead zone swallows every reading: the hand holds the cylinder, no pad feels it.
    let mut numb = builtin_hand("barrett").unwrap();
    numb.skin.dead_zone_kpa = 1e9;
    let never = common::constant_model(&numb, 1.0, false);
    let mut settings = EpisodeSettings {
        attempts: 2,
        ..EpisodeSettings::default()
    };
    for method in [Method::Random, Method::Experience] {
        let r = episode_with(&numb, &never, &settings, method);
        assert_eq!(
            r.failed, None,
            "{method:?}: no adjustment asked for, so no database needed"
        );
        assert_eq!(r.attempts.len(), 1, "{:?}", r.decisions);
        assert!(r.attempts[0].links > 0 && r.attempts[0].taxels == 0);
        assert_eq!(r.decisions[0].action, Action::Lift);
        assert!(
            r.decisions[0].reason.contains("pads feel nothing"),
            "{:?}",
            r.decisions[0]
        );
        assert_eq!(r.held_after, Some(0));
    }
    // The papers' loop: the gate's "unstable" is acted on, and the grasp adjusted.
    settings.lift_unfelt = false;
    let r = episode_with(&numb, &never, &settings, Method::Random);
    assert_eq!(r.attempts.len(), 3, "{:?}", r.decisions);
    assert!(
        r.decisions[0].reason.contains("without a stable verdict"),
        "{:?}",
        r.decisions[0]
    );
    // A skin that feels the grasp: the estimator's "unstable" is acted on as before.
    let r = default_episode(&never, Method::Random, 2);
    assert!(r.attempts[0].taxels > 0 && r.attempts[0].adjustment.is_some());
}

/// A small real database and a small real model, written into `dir`.
fn fixtures(dir: &Path) -> (String, String) {
    let (db, model) = common::small_database_and_model(dir);
    (s(&db).to_string(), s(&model).to_string())
}

/// The methods' results without their wall times (which no two runs share).
fn deterministic(json: &serde_json::Value) -> serde_json::Value {
    let mut methods = json["methods"].clone();
    for m in methods.as_array_mut().unwrap() {
        m.as_object_mut().unwrap().remove("wall_time");
    }
    methods
}

#[test]
fn the_benchmark_compares_four_methods_deterministically_and_shards() {
    let dir = tempfile::tempdir().unwrap();
    let (db, model) = fixtures(dir.path());
    let run = |extra: &[&str]| -> String {
        let mut args = vec![
            "bench",
            "--db",
            &db,
            "--stability",
            &model,
            "--objects",
            "mug-0.9,bottle-0.7",
            "--episodes",
            "3",
            "--adjustments",
            "2",
            "--plan-samples",
            "300",
            "--quiet",
        ];
        args.extend_from_slice(extra);
        ok(&args)
    };
    let out = dir.path().join("out");
    let one: serde_json::Value = serde_json::from_str(&run(&["--threads", "1", "--json", "--out", s(&out)])).unwrap();
    let methods = one["methods"].as_array().unwrap();
    let names: Vec<&str> = methods.iter().map(|m| m["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["none", "random", "experience", "experience_early_stop"]);
    for m in methods {
        for key in ["success", "epsilon_above_0_1"] {
            let v = m[key].as_array().unwrap();
            assert_eq!(v.len(), 3, "{key}: after 0, 1 and 2 adjustments");
            let v: Vec<f64> = v.iter().map(|x| x.as_f64().unwrap()).collect();
            assert!(
                v.windows(2).all(|w| w[0] <= w[1] || key != "success"),
                "success never falls: {v:?}"
            );
        }
        for key in ["mean_attempts", "sim_time", "wall_time"] {
            assert!(m[key].as_f64().unwrap() > 0.0, "{key}");
        }
        assert!(m.get("mean_decision_time").is_some());
        assert_eq!(m["episodes"], 6);
    }
    assert_eq!(methods[0]["mean_attempts"], 1.0, "no adjustment: one grasp each");
    for part in [
        "physics",
        "tactile",
        "quality",
        "estimator",
        "knn",
        "adjustment_search",
        "confusion",
        "other",
    ] {
        assert!(one["time_split"][part].as_f64().is_some(), "time_split.{part}");
    }
    assert!(one["time_split"]["physics"].as_f64().unwrap() > 0.0);
    for f in [
        "methods.csv",
        "episodes.csv",
        "decisions.csv",
        "summary.json",
        "episodes.json",
        "success.png",
        "time_split.png",
    ] {
        assert!(out.join(f).exists(), "{f} written");
    }
    let csv = std::fs::read_to_string(out.join("episodes.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 2 * 4 * 3, "one row per episode");

    // Two threads: the same episodes.
    let two: serde_json::Value = serde_json::from_str(&run(&["--threads", "2", "--json"])).unwrap();
    assert_eq!(deterministic(&two), deterministic(&one));
    assert_eq!(two["objects"].as_array().unwrap().len(), 2);

    // Shards merge into the one run.
    let shard = |i: &str| {
        let d = dir.path().join(format!("shard{i}"));
        run(&["--shard", &format!("{i}/2"), "--out", s(&d)]);
        d
    };
    let (a, b) = (shard("0"), shard("1"));
    let merged: serde_json::Value = serde_json::from_str(&ok(&["bench", "--merge", s(&a), s(&b), "--json"])).unwrap();
    assert_eq!(deterministic(&merged), deterministic(&one));
    let e = err(&["bench", "--merge", s(&a), "--json"]);
    assert!(e.contains("missing shards: 1/2"), "{e}");
    let e = err(&["bench", "--merge", s(&a), s(&a)]);
    assert!(e.contains("both shard 0/2"), "{e}");
    // A shard that backs off farther is another run: its settings carry the distance.
    let far = dir.path().join("far1");
    run(&["--shard", "1/2", "--back-off", "0.05", "--out", s(&far)]);
    let e = err(&["bench", "--merge", s(&a), s(&far)]);
    assert!(e.contains("far1") && e.contains("its settings differ"), "{e}");

    // The table prints the comparison and the time split.
    let table = run(&["--methods", "none,experience"]);
    assert!(table.contains("lift success after 0..2 adjustments"), "{table}");
    assert!(table.contains("where the episodes' time went"), "{table}");
    // Algorithm 1 asks with the paper's taxels unless told to add the touching links.
    assert_eq!(one["settings"]["episode"]["random"]["link_contacts"], false);
    assert!(
        table.contains("contact sets: activated taxels (the paper's)"),
        "{table}"
    );
    let links: serde_json::Value = serde_json::from_str(&run(&[
        "--methods",
        "experience",
        "--contact-set",
        "taxels-and-links",
        "--json",
    ]))
    .unwrap();
    assert_eq!(links["settings"]["episode"]["random"]["link_contacts"], true);
}

#[test]
fn missing_or_mismatched_databases_and_models_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let armar = builtin_hand("armar").unwrap();
    let model = dir.path().join("armar.json");
    common::constant_model(&armar, 1.0, false).save(&model).unwrap();
    let none = dir.path().join("none.db");
    let e = err(&["bench", "--db", s(&none), "--stability", s(&model), "--quiet"]);
    assert!(e.contains("none.db") && e.contains("no such file"), "{e}");
    let e = err(&["bench", "--methods", "none,random", "--stability", s(&model), "--quiet"]);
    assert!(
        e.contains("armar.json") && e.contains("trained for hand 'armar'"),
        "{e}"
    );
    let e = err(&["bench", "--back-off", "0", "--methods", "none", "--quiet"]);
    assert!(e.contains("--back-off must be above 0"), "{e}");
    let e = err(&["bench", "--methods", "sideways", "--quiet"]);
    assert!(e.contains("unknown method 'sideways'"), "{e}");
    let e = err(&["bench", "--shard", "0/2", "--methods", "none", "--quiet"]);
    assert!(e.contains("--shard needs --out"), "{e}");
    let e = err(&[
        "run",
        "--episode",
        "--hand",
        "armar",
        "--method",
        "experience",
        "--json",
    ]);
    assert!(e.contains("default experience database is for hand 'barrett'"), "{e}");
    let e = err(&[
        "run",
        "--episode",
        "--stability",
        s(&model),
        "--method",
        "random",
        "--json",
    ]);
    assert!(e.contains("trained for hand 'armar'"), "{e}");
}

#[test]
fn run_episode_writes_decisions_steps_and_tactile_records() {
    let dir = tempfile::tempdir().unwrap();
    let model = common::never_stable_barrett(dir.path());
    let out = dir.path().join("out");
    let rec = dir.path().join("rec");
    let json: serde_json::Value = serde_json::from_str(&ok(&[
        "run",
        "--episode",
        "--trials",
        "2",
        "--method",
        "random",
        "--attempts",
        "1",
        "--stability",
        s(&model),
        "--json",
        "--out",
        s(&out),
        "--record",
        s(&rec),
    ]))
    .unwrap();
    let episodes = json["episodes"].as_array().unwrap();
    assert_eq!(episodes.len(), 2);
    for e in episodes {
        assert_eq!(
            e["attempts"].as_array().unwrap().len(),
            2,
            "never stable: adjusted once"
        );
    }
    let decisions = std::fs::read_to_string(out.join("decisions.csv")).unwrap();
    assert!(decisions.starts_with("episode,attempt,step,time,action,reason"));
    assert!(decisions.contains("without a stable verdict"), "{decisions}");
    let steps = std::fs::read_to_string(out.join("episode_0000_steps.csv")).unwrap();
    assert!(
        steps.lines().any(|l| l.contains(",close,") && l.ends_with(",0,0,0")),
        "classes logged"
    );
    assert!(
        steps.contains(",shake,") || steps.contains(",lift,"),
        "the final lift is logged"
    );
    assert!(rec.join("episode_0000").join("taxels.npy").exists());
}

/// The scene's `[adjust]` ranges are what the random method draws from: with every range zero
/// the palm never moves between grasps; with the defaults it does.
#[test]
fn the_scenes_adjust_ranges_bound_the_adjustments() {
    let dir = tempfile::tempdir().unwrap();
    let model = common::never_stable_barrett(dir.path());
    let still = dir.path().join("still.toml");
    std::fs::write(
        &still,
        "[adjust]\npitch_deg = 0.0\nyaw_deg = 0.0\nroll_deg = 0.0\ndepth = 0.0\n",
    )
    .unwrap();
    let largest_move = |scene: Option<&Path>| -> f64 {
        let mut args = vec!["run"];
        if let Some(p) = scene {
            args.push(s(p));
        }
        args.extend([
            "--episode",
            "--trials",
            "2",
            "--method",
            "random",
            "--attempts",
            "2",
            "--stability",
            s(&model),
            "--json",
        ]);
        let json: serde_json::Value = serde_json::from_str(&ok(&args)).unwrap();
        let moves: Vec<f64> = json["episodes"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|e| e["attempts"].as_array().unwrap().clone())
            .filter_map(|a| {
                let adj = &a["adjustment"];
                (!adj.is_null()).then(|| adj["angle_deg"].as_f64().unwrap() + adj["shift_mm"].as_f64().unwrap())
            })
            .collect();
        assert_eq!(moves.len(), 4, "never stable: two adjustments in each of two episodes");
        moves.into_iter().fold(0.0, f64::max)
    };
    assert!(largest_move(Some(&still)) < 1e-3);
    assert!(largest_move(None) > 0.5);
}

/// The JSON episodes of `run SCENE --episode` with experience adjustments, one each.
fn experience_episodes(scene: &Path, trials: usize, db: &str, model: &Path) -> Vec<serde_json::Value> {
    let json: serde_json::Value = serde_json::from_str(&ok(&[
        "run",
        s(scene),
        "--episode",
        "--trials",
        &trials.to_string(),
        "--method",
        "experience",
        "--attempts",
        "1",
        "--db",
        db,
        "--stability",
        s(model),
        "--json",
    ]))
    .unwrap();
    json["episodes"].as_array().unwrap().clone()
}

/// The scene's `[adjust] alpha` is the DOF weight the experience's neighbours are found by: the
/// contact distances the adjustments report change with it.
#[test]
fn the_scenes_alpha_weights_the_contact_distance() {
    let dir = tempfile::tempdir().unwrap();
    let (db, _) = fixtures(dir.path());
    let model = common::never_stable_barrett(dir.path());
    let distances = |alpha: f32| -> Vec<serde_json::Value> {
        let scene = dir.path().join(format!("alpha{alpha}.toml"));
        std::fs::write(&scene, format!("[adjust]\nalpha = {alpha:.1}\n")).unwrap();
        experience_episodes(&scene, 2, &db, &model)
            .iter()
            .flat_map(|e| e["attempts"].as_array().unwrap().clone())
            .map(|a| a["adjustment"]["distances"].clone())
            .filter(|d| !d.is_null())
            .collect()
    };
    let paper = distances(100.0);
    assert!(!paper.is_empty(), "never stable: the experience adjusts");
    assert_eq!(paper, distances(100.0), "the same alpha, the same search");
    assert_ne!(paper, distances(0.0), "alpha 0 drops the DOF term");
}

/// The scene's `[adjust] link_contacts` asks Algorithm 1 with the touching links as well as the
/// taxels: each experience adjustment reports the size of the set it was asked with.
#[test]
fn the_scenes_link_contacts_add_the_touching_links_to_the_set_algorithm_1_is_asked_with() {
    let dir = tempfile::tempdir().unwrap();
    let (db, _) = fixtures(dir.path());
    let model = common::never_stable_barrett(dir.path());
    // (asked, taxels, links) of every adjustment, from the attempt it adjusted.
    let asked = |links: bool| -> Vec<(u64, u64, u64)> {
        let scene = dir.path().join(format!("links{links}.toml"));
        std::fs::write(&scene, format!("[adjust]\nlink_contacts = {links}\n")).unwrap();
        experience_episodes(&scene, 3, &db, &model)
            .iter()
            .filter_map(|e| {
                // With one adjustment it starts from the initial grasp.
                let a = &e["attempts"][0];
                let adj = &a["adjustment"];
                (!adj.is_null()).then(|| {
                    (
                        adj["asked"].as_u64().unwrap(),
                        a["taxels"].as_u64().unwrap(),
                        a["links"].as_u64().unwrap(),
                    )
                })
            })
            .collect()
    };
    let paper = asked(false);
    assert!(!paper.is_empty(), "never stable: the experience adjusts");
    assert!(paper.iter().all(|&(n, taxels, _)| n == taxels), "{paper:?}");
    let with_links = asked(true);
    assert!(
        with_links
            .iter()
            .all(|&(n, taxels, links)| n >= taxels && n <= taxels + links),
        "{with_links:?}"
    );
    assert!(
        with_links.iter().any(|&(n, taxels, _)| n > taxels),
        "some grasp touches with a link: {with_links:?}"
    );
}

/// `bench` on one object with method (a) and a small planning stage, plus `extra`.
fn small_bench(extra: &[&str]) -> Output {
    let mut args = vec![
        "bench",
        "--methods",
        "none",
        "--objects",
        "bottle-0.9",
        "--episodes",
        "4",
        "--plan-samples",
        "300",
        "--quiet",
    ];
    args.extend_from_slice(extra);
    grasplab(&args)
}

#[test]
fn the_baseline_gate_passes_on_its_own_result_and_fails_on_a_better_one() {
    let dir = tempfile::tempdir().unwrap();
    let out = small_bench(&["--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let mut json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["protocol"]["name"], "pose-uncertainty");
    assert_eq!(json["protocol"]["success"], "held");
    assert!(json["protocol"]["sigma_xy"].as_f64().unwrap() > 0.0);
    let m = &json["methods"][0];
    assert_eq!(m["success_interval"].as_array().unwrap().len(), 6);
    for key in ["held", "secure"] {
        assert_eq!(m[key].as_array().unwrap().len(), 6, "{key}");
    }
    assert!(m["failures"]["dropped_in_transport"].as_u64().is_some());
    let own = dir.path().join("own.json");
    std::fs::write(&own, &out.stdout).unwrap();
    let pass = small_bench(&["--baseline", s(&own)]);
    assert!(pass.status.success(), "{}", String::from_utf8_lossy(&pass.stderr));
    assert!(String::from_utf8_lossy(&pass.stdout).contains("against the baseline"));

    // Success raised by 0.2 everywhere: this run falls below it.
    let raise = |v: &mut serde_json::Value| {
        for x in v["success"].as_array_mut().unwrap() {
            *x = serde_json::json!(x.as_f64().unwrap() + 0.2);
        }
    };
    raise(&mut json["methods"][0]);
    for o in json["objects"].as_array_mut().unwrap() {
        raise(&mut o["methods"][0]);
    }
    let better = dir.path().join("better.json");
    std::fs::write(&better, serde_json::to_string(&json).unwrap()).unwrap();
    let fail = small_bench(&["--baseline", s(&better)]);
    assert_eq!(fail.status.code(), Some(1));
    let e = String::from_utf8_lossy(&fail.stderr);
    assert!(e.contains("regression") && e.contains("none on bottle-0.9"), "{e}");

    // Another protocol is refused, saying why.
    let other = small_bench(&["--sigma-xy", "0.02", "--baseline", s(&own)]);
    assert!(!other.status.success());
    let e = String::from_utf8_lossy(&other.stderr);
    assert!(e.contains("cannot be compared") && e.contains("protocol"), "{e}");
    let e = err(&["bench", "--methods", "none", "--sigma-xy=-1", "--quiet"]);
    assert!(e.contains("--sigma-xy"), "{e}");
}

#[test]
fn calibration_sweeps_the_baseline_alone_and_picks_a_sigma() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("calib");
    let text = ok(&[
        "bench",
        "calibrate",
        "--objects",
        "bottle-0.9",
        "--episodes",
        "3",
        "--plan-samples",
        "300",
        "--quiet",
        "--out",
        s(&out),
    ]);
    assert!(text.contains("closest to 50 %"), "{text}");
    for f in ["calibration.csv", "calibration.json", "calibration.png"] {
        assert!(out.join(f).exists(), "{f}");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("calibration.json")).unwrap()).unwrap();
    assert_eq!(json["method"], "none");
    let points = json["points"].as_array().unwrap();
    assert_eq!(points.len(), 6);
    let sigmas: Vec<f64> = points.iter().map(|p| p["sigma_xy"].as_f64().unwrap()).collect();
    assert_eq!(sigmas[0], 0.0);
    assert!((sigmas[5] - 0.03).abs() < 1e-6);
    assert!(json["picked"]["sigma_xy"].as_f64().is_some());
    assert_eq!(json["settings"]["methods"], serde_json::json!(["none"]));
}
