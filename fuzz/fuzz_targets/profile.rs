#![no_main]
//! Hand profile TOML.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|text: &str| {
    let _ = grasplab::model::profile::ProfileFile::parse(text, std::path::Path::new("fuzz.profile.toml"));
});
