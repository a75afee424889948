#![no_main]
//! Scene TOML: any text gives a scene or an error, never a panic.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|text: &str| {
    let _ = grasplab::model::scene::Scene::parse(text, std::path::Path::new("fuzz.toml"));
});
