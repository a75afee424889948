#![no_main]
//! The `quality --contacts` JSON, evaluated when it parses.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|text: &str| {
    if let Ok((grasp, friction)) = grasplab::quality::parse_grasp(text, std::path::Path::new("fuzz.json")) {
        let config = grasplab::quality::QualityConfig {
            friction: friction.unwrap_or(0.5),
            ..Default::default()
        };
        if grasp.contacts.len() <= 16 {
            if let Ok(q) = grasplab::quality::evaluate(&grasp, &config) {
                assert!(q.epsilon.is_finite());
            }
        }
    }
});
