#![no_main]
//! URDF XML (without meshes: the search path is empty).
use libfuzzer_sys::fuzz_target;

fuzz_target!(|text: &str| {
    let search = grasplab::model::mesh::SearchPath::default();
    let _ = grasplab::model::urdf::Kinematics::parse(text, std::path::Path::new("fuzz.urdf"), None, &search);
});
