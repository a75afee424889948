//! Continuous stability end to end: datasets from the simulation, models on disk, the estimator
//! ending a close inside a trial, and bad input.

mod common;

use std::path::Path;
use std::process::{Command, Output};

use grasplab::collect::early_stop_trial;
use grasplab::model::builtin::{builtin_hand, resolve_object};
use grasplab::model::scene::Scene;
use grasplab::sim::{Outcome, TrialSetup};
use grasplab::stability::dataset::{Dataset, Sequence};
use grasplab::stability::eval::{Inputs, TrainOn, train_model, train_model_on};
use grasplab::stability::{Estimator, FeatureLayout, FilterSettings, Moments, StabilityModel};
use grasplab::tactile::SkinLayout;

fn grasplab(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_grasplab"))
        .args(args)
        .output()
        .expect("the binary runs")
}

#[test]
fn an_early_stopped_trial_ends_its_close_at_the_decision_step() {
    let mut scene = Scene::default();
    scene.hand.name = "armar".into();
    let hand = builtin_hand("armar").unwrap();
    let objects = vec![resolve_object(&scene.objects[0]).unwrap()];
    let setup = TrialSetup {
        scene: &scene,
        hand: &hand,
        objects: &objects,
        record: false,
    };
    let skin = SkinLayout::new(&hand);
    // "Stable" as soon as any pad feels pressure (the contact gate keeps the open hand out).
    let eager = common::constant_model(&hand, -1.0, true);
    let (r, stop) = early_stop_trial(&setup, &skin, &eager, 0);
    let d = stop.decision.expect("the pads felt the cylinder");
    assert!(d.close_step >= 1, "decided during the close: {d:?}");
    let dt = scene.physics.dt;
    assert!(
        (r.closing_time - d.close_step as f32 * dt).abs() < 1e-6,
        "the close ended at the decision: {} s vs step {}",
        r.closing_time,
        d.close_step
    );
    assert!(stop.closing_time < stop.full_closing_time);
    assert!(stop.decision_fraction.unwrap() < 1.0);
    assert_eq!(stop.full_close_outcome, Outcome::Held);
    // Never stable: no decision, and the close runs as without the estimator.
    let never = common::constant_model(&hand, 1.0, true);
    let (r2, stop2) = early_stop_trial(&setup, &skin, &never, 0);
    assert!(stop2.decision.is_none());
    assert_eq!(r2.closing_time, stop2.full_closing_time);
}

fn toy_dataset() -> Dataset {
    let sequences = (0..30)
        .map(|i| {
            let label = i % 2 == 0;
            let s = if label { 1.0 } else { -1.0 };
            // One pad's six moments (a patch growing and moving with time) and one joint.
            let rows: Vec<Vec<f64>> = (0..12)
                .map(|t| {
                    let u = t as f64 / 11.0;
                    let m00 = if t < 3 {
                        0.0
                    } else {
                        5.0 + s * u * 3.0 + (i as f64 * 0.37).sin()
                    };
                    let x = 2.0 + s * u + (i as f64).cos() * 0.3;
                    vec![
                        m00,
                        m00 * x,
                        m00 * 1.5,
                        m00 * (x * x + 0.2),
                        m00 * x * 1.5,
                        m00 * 2.5,
                        u,
                    ]
                })
                .collect();
            Sequence {
                id: i,
                object: "o".into(),
                family: "top".into(),
                label,
                outcome: if label { "held" } else { "dropped" }.into(),
                times: (0..12).map(|t| t as f64 / 240.0).collect(),
                rows,
            }
        })
        .collect();
    Dataset {
        meta: serde_json::json!({"hand": "toy", "features": ["p_m00", "p_m10", "p_m01", "p_m20", "p_m11", "p_m02", "q"]}),
        features: ["p_m00", "p_m10", "p_m01", "p_m20", "p_m11", "p_m02", "q"]
            .map(String::from)
            .to_vec(),
        sequences,
    }
}

#[test]
fn a_saved_model_loads_back_with_bit_identical_predictions() {
    let ds = toy_dataset();
    let model = train_model(
        &ds,
        3.0,
        0.5,
        FilterSettings::PAPER_EXPONENTIAL,
        false,
        Moments::Normalised,
    )
    .unwrap();
    assert_eq!(model.moments, Moments::Normalised);
    // Models without joint changes are written as before them.
    assert!(serde_json::to_value(&model).unwrap().get("joint_velocity").is_none());
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("m.json");
    model.save(&file).unwrap();
    let back = StabilityModel::load(&file).unwrap();
    assert_eq!(back, model);
    for s in &ds.sequences {
        let (mut a, mut b) = (Estimator::new(&model), Estimator::new(&back));
        for r in &s.rows {
            let (x, y) = (a.update(r), b.update(r));
            assert_eq!(x.decision.to_bits(), y.decision.to_bits());
            assert_eq!(
                (x.class, x.filtered.to_bits(), x.stable),
                (y.class, y.filtered.to_bits(), y.stable)
            );
        }
    }
}

#[test]
fn a_model_with_joint_changes_sees_them_as_training_did_and_loads_back() {
    let mut ds = toy_dataset();
    ds.features[6] = "q_finger".into();
    let inputs = Inputs {
        moments: Moments::Normalised,
        joint_velocity: Some(3),
    };
    let model = train_model_on(
        &ds,
        3.0,
        0.5,
        FilterSettings::PAPER_EXPONENTIAL,
        false,
        inputs,
        TrainOn::Every { stride: 2 },
    )
    .unwrap();
    assert_eq!((model.joint_velocity, model.scaler.mean.len()), (Some(3), 8));
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("m.json");
    model.save(&file).unwrap();
    let back = StabilityModel::load(&file).unwrap();
    assert_eq!(back, model);
    // The estimator, one sample at a time, against the SVM on the rows training saw.
    let seen = inputs.apply(&ds);
    assert_eq!(seen.features.last().map(String::as_str), Some("dq_finger"));
    for (s, t) in ds.sequences.iter().zip(&seen.sequences) {
        let mut est = Estimator::new(&back);
        for (raw, x) in s.rows.iter().zip(&t.rows) {
            let want = model.svm.as_ref().unwrap().decision(&model.scaler.transform(x));
            assert_eq!(est.update(raw).decision.to_bits(), want.to_bits());
        }
    }
    // A look-back of 0, or a model whose scaler lacks the changes, is refused by name.
    let v = serde_json::to_value(&model).unwrap();
    let load = |v: &serde_json::Value| {
        std::fs::write(&file, v.to_string()).unwrap();
        StabilityModel::load(&file).unwrap_err().to_string()
    };
    let mut zero = v.clone();
    zero["joint_velocity"] = 0.into();
    assert!(load(&zero).contains("joint_velocity"), "{}", load(&zero));
    let mut huge = v.clone();
    huge["joint_velocity"] = u64::MAX.into();
    assert!(load(&huge).contains("joint_velocity"), "{}", load(&huge));
    let mut none = v.clone();
    none.as_object_mut().unwrap().remove("joint_velocity");
    assert!(load(&none).contains("scaler"), "{}", load(&none));
}

#[test]
fn a_forest_model_sees_what_training_saw_loads_back_and_refuses_a_broken_tree() {
    use grasplab::stability::eval::{fit_forest_on, train_forest_model};
    use grasplab::stability::forest::ForestParams;
    let mut ds = toy_dataset();
    ds.features[6] = "q_finger".into();
    let inputs = Inputs {
        moments: Moments::Normalised,
        joint_velocity: Some(3),
    };
    let params = ForestParams {
        trees: 15,
        ..ForestParams::default()
    };
    let on = TrainOn::Every { stride: 2 };
    let model = train_forest_model(&ds, params, FilterSettings::PAPER_EXPONENTIAL, false, inputs, on).unwrap();
    assert!(model.svm.is_none());
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("f.json");
    model.save(&file).unwrap();
    let back = StabilityModel::load(&file).unwrap();
    assert_eq!(back, model);
    // The estimator, one sample at a time, against the forest grown on the rows training saw.
    let seen = inputs.apply(&ds);
    let all: Vec<usize> = (0..ds.sequences.len()).collect();
    let (scaler, forest) = fit_forest_on(&seen, &all, params, on).unwrap();
    assert_eq!(Some(&forest), model.forest.as_ref());
    let mut stable = 0;
    for (s, t) in ds.sequences.iter().zip(&seen.sequences) {
        let mut est = Estimator::new(&back);
        for (raw, x) in s.rows.iter().zip(&t.rows) {
            let p = forest.probability(&scaler.transform(x));
            let e = est.update(raw);
            assert_eq!(e.decision.to_bits(), (p - 0.5).to_bits());
            assert_eq!(e.class, p >= 0.5);
            stable += usize::from(e.class);
        }
    }
    assert!(stable > 0, "some samples are classed stable");
    // Broken files are refused by name: a child pointing back up, a forest beside an SVM, neither.
    let v = serde_json::to_value(&model).unwrap();
    let load = |v: &serde_json::Value| {
        std::fs::write(&file, v.to_string()).unwrap();
        StabilityModel::load(&file).unwrap_err().to_string()
    };
    let mut looped = v.clone();
    let split = looped["forest"]["trees"][0]
        .as_array()
        .unwrap()
        .iter()
        .position(|n| n["feature"] != u32::MAX)
        .unwrap();
    looped["forest"]["trees"][0][split]["right"] = 0.into();
    let err = load(&looped);
    assert!(err.contains("forest") && err.contains("tree 0"), "{err}");
    let mut both = v.clone();
    both["svm"] = serde_json::to_value(common::constant_model(&builtin_hand("armar").unwrap(), 0.0, true).svm).unwrap();
    assert!(load(&both).contains("not both"), "{}", load(&both));
    let mut neither = v.clone();
    neither.as_object_mut().unwrap().remove("forest");
    assert!(load(&neither).contains("svm"), "{}", load(&neither));
}

#[test]
fn bad_model_files_are_named_with_what_is_wrong() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("bad.json");
    let load = |text: &str| {
        std::fs::write(&file, text).unwrap();
        StabilityModel::load(&file).unwrap_err().to_string()
    };
    let err = load("{ not json");
    assert!(err.contains("bad.json"), "{err}");
    let hand = builtin_hand("armar").unwrap();
    let good = serde_json::to_value(common::constant_model(&hand, 0.0, true)).unwrap();
    let mut v = good.clone();
    v["format"] = "something-else".into();
    assert!(load(&v.to_string()).contains("format"));
    let mut v = good.clone();
    v["svm"]["dim"] = 3.into();
    assert!(load(&v.to_string()).contains("svm.dim"));
    let mut v = good.clone();
    v["svm"]["support_vectors"] = serde_json::json!([[0.0, 1.0]]);
    v["svm"]["coefficients"] = serde_json::json!([1.0]);
    assert!(load(&v.to_string()).contains("svm.support_vectors[0]"));
    let mut v = good.clone();
    v["filter"] = serde_json::json!({"filter": {"kind": "mean", "window": 0}, "threshold": 0.6});
    assert!(load(&v.to_string()).contains("window"));
    let mut v = good.clone();
    v["moments"] = "normalised".into();
    v["features"][1] = "thumb_m99".into();
    assert!(load(&v.to_string()).contains("moments"));
    // A model for another hand's features.
    let model = common::constant_model(&hand, 0.0, true);
    let barrett = FeatureLayout::for_hand(&builtin_hand("barrett").unwrap());
    let err = model
        .check_layout(&barrett, Path::new("armar.json"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("armar.json") && err.contains("another feature layout"),
        "{err}"
    );
}

#[test]
fn collect_train_eval_and_predict_run_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let n = "24";
    let o = grasplab(&[
        "stability",
        "collect",
        "--out",
        a.to_str().unwrap(),
        "--sequences",
        n,
        "--threads",
        "1",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = grasplab(&[
        "stability",
        "collect",
        "--out",
        b.to_str().unwrap(),
        "--sequences",
        n,
        "--threads",
        "2",
    ]);
    assert!(o.status.success());
    for f in ["meta.json", "sequences.csv", "features.csv"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f} depends on the thread count"
        );
    }
    let ds = Dataset::read(&a).unwrap();
    assert_eq!(ds.sequences.len(), 24);
    assert_eq!(ds.features.len(), 44);
    let header = std::fs::read_to_string(a.join("features.csv")).unwrap();
    let header = header.lines().next().unwrap();
    assert!(header.starts_with("sequence,step,time,label,") && header.split(',').count() == 48);
    // Every sequence starts with the open hand in the air and ends at the close.
    for s in &ds.sequences {
        assert!(
            s.rows[0][..36].iter().all(|&m| m == 0.0),
            "sequence {} starts touching",
            s.id
        );
        assert!(s.rows.len() > 20);
    }
    let (stable, unstable) = ds.label_counts();
    assert!(stable > 0 && unstable > 0, "{stable} stable, {unstable} unstable");

    // `stability train` with 3 folds and the options given: what it printed and the model it wrote.
    let train = |name: &str, extra: &[&str]| {
        let file = dir.path().join(name);
        let mut args = vec![
            "stability",
            "train",
            a.to_str().unwrap(),
            "--out",
            file.to_str().unwrap(),
            "--folds",
            "3",
        ];
        args.extend_from_slice(extra);
        let o = grasplab(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        (
            String::from_utf8_lossy(&o.stdout).to_string(),
            StabilityModel::load(&file).unwrap(),
        )
    };
    let (said, m) = train("m.json", &[]);
    assert!(
        said.contains("scored out of fold (each fold classified with the filter settings"),
        "{said}"
    );
    let model = dir.path().join("m.json");
    assert_eq!(m.trained_on, 24);
    assert_eq!(m.train_on, TrainOn::Last);
    // Beyond the paper: trained along the close; the model file says so.
    let (said, along) = train("along.json", &["--train-on", "every", "--stride", "15"]);
    assert!(said.contains("every 15th sample"));
    assert!(
        said.contains("scored out of fold (each fold classified with the C, gamma and filter settings"),
        "{said}"
    );
    assert_eq!(along.train_on, TrainOn::Every { stride: 15 });
    let vectors = |m: &StabilityModel| m.svm.as_ref().unwrap().support_vectors.len();
    assert!(
        vectors(&along) > vectors(&m),
        "{} support vectors from many samples, {} from last samples",
        vectors(&along),
        vectors(&m)
    );
    // Beyond the paper: extra trees in place of the SVM; no SVM in the file, and no C or gamma.
    let (said, trees) = train(
        "trees.json",
        &["--classifier", "extra-trees", "--trees", "20", "--train-on", "every"],
    );
    assert!(said.contains("extra trees: 20 trees"), "{said}");
    assert!(!said.contains("gamma"), "{said}");
    assert!(trees.svm.is_none());
    assert_eq!(trees.forest.as_ref().map(|f| f.trees.len()), Some(20));
    // `train` with `flags` fails, saying `why`.
    let refused = |flags: &[&str], why: &str| {
        let mut args = vec!["stability", "train", a.to_str().unwrap(), "--out", "/dev/null"];
        args.extend_from_slice(flags);
        let o = grasplab(&args);
        assert!(!o.status.success(), "{flags:?}");
        assert!(String::from_utf8_lossy(&o.stderr).contains(why), "{flags:?}");
    };
    refused(
        &["--classifier", "extra-trees", "--gamma", "0.1"],
        "--classifier extra-trees",
    );
    // Beyond the paper: joint changes over the last samples.
    let (said, moving) = train("moving.json", &["--joint-velocity", "4"]);
    assert!(said.contains("joint changes over 4 samples"));
    assert_eq!(moving.joint_velocity, Some(4));
    assert_eq!(moving.scaler.mean.len(), 44 + 8);
    refused(&["--joint-velocity", "0"], "--joint-velocity");
    let plots = dir.path().join("plots");
    let o = grasplab(&[
        "stability",
        "eval",
        a.to_str().unwrap(),
        "--test",
        b.to_str().unwrap(),
        "--folds",
        "3",
        "--json",
        "--plots",
        plots.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for key in [
        "table_i",
        "table_ii",
        "table_iii",
        "table_iv",
        "table_v",
        "trained_along_the_close",
    ] {
        assert!(doc.get(key).is_some(), "no {key}");
    }
    assert_eq!(doc["table_i"]["paper_rates"][0][0], 0.79);
    assert_eq!(doc["extra_trees"]["forest"]["trees"], 100);
    assert!(doc["table_v"]["searched_extra_trees"]["balanced_accuracy"].is_number());
    // The forest's fold choices carry a filter and no SVM settings.
    let choice = &doc["extra_trees"]["out_of_fold"]["choices"][0];
    assert!(choice.get("filter").is_some() && choice.get("c").is_none(), "{choice}");
    assert!(doc["joint_velocity"]["out_of_fold"]["choices"][0].get("c").is_some());
    // Scored out of fold: one choice per fold, every sequence classified once.
    for key in [
        "normalised_moments",
        "trained_along_the_close",
        "joint_velocity",
        "extra_trees",
    ] {
        let oof = &doc[key]["out_of_fold"];
        assert_eq!(oof["choices"].as_array().map(Vec::len), Some(3), "{key}: {oof}");
        let c = &oof["confusion"];
        let n: u64 = [
            "stable_stable",
            "stable_unstable",
            "unstable_stable",
            "unstable_unstable",
        ]
        .iter()
        .map(|k| c[k].as_u64().unwrap())
        .sum();
        assert_eq!(n as usize, ds.sequences.len(), "{key}");
    }
    // Figures 1 and 2: one stable and one unstable sequence, as PNGs.
    let pngs: Vec<_> = std::fs::read_dir(&plots).unwrap().map(|e| e.unwrap().path()).collect();
    assert_eq!(pngs.len(), 2, "{pngs:?}");
    for p in &pngs {
        let bytes = std::fs::read(p).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        assert!(bytes.len() > 10_000, "{} is nearly empty", p.display());
    }
    let csv = dir.path().join("p.csv");
    let o = grasplab(&[
        "stability",
        "predict",
        model.to_str().unwrap(),
        a.to_str().unwrap(),
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = std::fs::read_to_string(&csv).unwrap();
    let samples: usize = ds.sequences.iter().map(|s| s.rows.len()).sum();
    assert_eq!(rows.lines().count(), samples + 1);
    assert!(rows.starts_with("sequence,step,decision,class,filtered,stable\n"));
}

#[test]
fn empty_and_one_class_datasets_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let mut one = toy_dataset();
    for s in &mut one.sequences {
        s.label = true;
    }
    let d = dir.path().join("one");
    one.write(&d).unwrap();
    let o = grasplab(&["stability", "train", d.to_str().unwrap(), "--out", "/dev/null"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("one") && err.contains("only stable"), "{err}");
    // No sequences at all.
    let e = dir.path().join("empty");
    std::fs::create_dir_all(&e).unwrap();
    std::fs::write(e.join("meta.json"), r#"{"hand": "armar", "features": ["a"]}"#).unwrap();
    std::fs::write(e.join("sequences.csv"), "sequence,object,family,label,steps,outcome\n").unwrap();
    std::fs::write(e.join("features.csv"), "sequence,step,time,label,a\n").unwrap();
    let err = Dataset::read(&e).unwrap_err().to_string();
    assert!(err.contains("sequences.csv") && err.contains("no sequences"), "{err}");
}
