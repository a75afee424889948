#![no_main]
//! A stability model file: parsed and checked, then run on one sample when it passes.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|text: &str| {
    let file = std::path::Path::new("fuzz.model.json");
    if let Ok(m) = serde_json::from_str::<grasplab::stability::StabilityModel>(text) {
        if m.check(file).is_ok() {
            let mut est = grasplab::stability::Estimator::new(&m);
            let x = vec![1.0; m.features.len()];
            let e = est.update(&x);
            assert!(e.filtered.is_finite());
        }
    }
});
