//! `grasplab bench stability`: the stability estimator's training time on the D1 preset
//! (collected first) and its cost per sample, the paper's SVM beside the variants beyond it.

use std::time::Instant;

use crate::model::builtin;
use crate::model::scene::Scene;
use crate::stability::{Estimator, FeatureLayout, StabilityModel, eval};
use crate::tactile::TactileFrame;

/// Train on the D1 preset (collected here) and time one estimator sample.
pub fn stability_report() -> Result<String, String> {
    let mut out = String::new();
    let preset = crate::collect::preset("d1").expect("d1 exists");
    let mut scene = Scene::default();
    scene.hand.name = "armar".into();
    let hand = builtin::resolve_hand(&scene.hand).map_err(|e| e.to_string())?;
    let t = Instant::now();
    let ds = crate::collect::Collector::new(&scene, &hand, preset, preset.seed)
        .map_err(|e| e.to_string())?
        .collect(preset.sequences, &|| {});
    let collect_s = t.elapsed().as_secs_f64();
    let gamma = 1.0 / ds.features.len() as f64;
    let mut fits = Vec::new();
    let normalised: eval::Inputs = crate::stability::Moments::Normalised.into();
    let train_with = |inputs: eval::Inputs, on: eval::TrainOn, c: f64, gamma: f64| {
        eval::train_model_on(
            &ds,
            c,
            gamma,
            crate::stability::FilterSettings::PAPER_EXPONENTIAL,
            true,
            inputs,
            on,
        )
    };
    let mut model = None;
    for _ in 0..20 {
        let t = Instant::now();
        model = Some(train_with(normalised, eval::TrainOn::Last, 10.0, gamma)?);
        fits.push(t.elapsed().as_secs_f64() * 1000.0);
    }
    let model = model.expect("trained");
    fits.sort_by(f64::total_cmp);
    // Per sample: features from a tactile frame, standardising, the SVM, the filter.
    let layout = FeatureLayout::for_hand(&hand);
    let frames: Vec<TactileFrame> = ds
        .sequences
        .iter()
        .flat_map(|s| s.rows.iter())
        .take(20_000)
        .map(|r| TactileFrame {
            moments: r[..36]
                .chunks(6)
                .map(|c| {
                    [
                        c[0] as f32,
                        c[1] as f32,
                        c[2] as f32,
                        c[3] as f32,
                        c[4] as f32,
                        c[5] as f32,
                    ]
                })
                .collect(),
            joints: {
                let mut q = vec![0.0f32; hand.joints.len()];
                for (k, &j) in layout.joints.iter().enumerate() {
                    q[j] = r[36 + k] as f32;
                }
                q
            },
            ..TactileFrame::default()
        })
        .collect();
    let per_sample = |model: &crate::stability::StabilityModel| {
        let mut est = Estimator::new(model);
        let mut x = Vec::new();
        let mut stable = 0usize;
        let t = Instant::now();
        for f in &frames {
            layout.extract(f, &mut x);
            stable += usize::from(est.update(&x).class);
        }
        (t.elapsed().as_secs_f64() * 1e6 / frames.len().max(1) as f64, stable)
    };
    let (per, stable) = per_sample(&model);
    // Beyond the paper: trained along the close at the C and gamma `train --train-on every`
    // picks on D1 (its default 10 folds, fold seed 1), many more rows and support vectors; with
    // `inputs`: (C, gamma), the model and its training time, ms.
    let every = eval::TrainOn::Every {
        stride: eval::EVAL_STRIDE,
    };
    let along_the_close = |inputs: eval::Inputs| -> Result<((f64, f64), StabilityModel, f64), String> {
        let picked = eval::search_svm_sequences(&inputs.apply(&ds), true, 10, 1, every, (None, None))?;
        let t = Instant::now();
        let model = train_with(inputs, every, picked.c, picked.gamma)?;
        Ok(((picked.c, picked.gamma), model, t.elapsed().as_secs_f64() * 1000.0))
    };
    let (picked, along, along_ms) = along_the_close(normalised)?;
    let (along_per, along_stable) = per_sample(&along);
    // Beyond the paper, again: with the joints' changes over the last samples as well.
    let moving = eval::Inputs {
        joint_velocity: Some(eval::EVAL_JOINT_LAG),
        ..normalised
    };
    let (vpicked, velocity, velocity_ms) = along_the_close(moving)?;
    let (velocity_per, velocity_stable) = per_sample(&velocity);
    // Beyond the paper, once more: extra trees in place of the SVM, on the same inputs.
    let forest_params = eval::EVAL_FOREST;
    let t = Instant::now();
    let forest = eval::train_forest_model(
        &ds,
        forest_params,
        crate::stability::FilterSettings::PAPER_EXPONENTIAL,
        true,
        moving,
        every,
    )?;
    let forest_ms = t.elapsed().as_secs_f64() * 1000.0;
    let (forest_per, forest_stable) = per_sample(&forest);
    outln!(
        out,
        "dataset: D1 preset, {} sequences, {} samples, collected in {collect_s:.1} s",
        ds.sequences.len(),
        ds.sequences.iter().map(|s| s.rows.len()).sum::<usize>()
    );
    outln!(
        out,
        "training (last samples, C = 10, gamma = 1/44): {:.2} ms median of 20 ({})",
        fits[10],
        model.describe_classifier()
    );
    outln!(
        out,
        "per sample (features, scaler, SVM, filter): {per:.2} us over {} samples ({stable} classed stable)",
        frames.len()
    );
    outln!(
        out,
        "trained along the close ({}; C = {}, gamma = {:.5}, as `train --train-on every` picks them): {along_ms:.0} ms ({}), {along_per:.2} us per sample ({along_stable} classed stable)",
        every.describe(),
        picked.0,
        picked.1,
        along.describe_classifier()
    );
    outln!(
        out,
        "the same with joint changes over {} samples (C = {}, gamma = {:.5}, as `train --train-on every --joint-velocity {}` picks them): {velocity_ms:.0} ms ({}), {velocity_per:.2} us per sample ({velocity_stable} classed stable)",
        eval::EVAL_JOINT_LAG,
        vpicked.0,
        vpicked.1,
        eval::EVAL_JOINT_LAG,
        velocity.describe_classifier()
    );
    outln!(
        out,
        "extra trees on the same inputs ({} trees, as `stability eval` and `train --classifier extra-trees` grow them): {forest_ms:.0} ms ({}), {forest_per:.2} us per sample ({forest_stable} classed stable)",
        forest_params.trees,
        forest.describe_classifier()
    );
    outln!(out, "targets: training well under a second; at most 5 us per sample");
    Ok(out)
}
