//! Helpers shared by the end-to-end tests: loading inline URDFs and meshes written in the test,
//! and a small real experience database and stability model.
#![allow(dead_code)] // each test crate uses a part

use std::path::Path;

use grasplab::model::mesh::SearchPath;
use grasplab::model::urdf::Kinematics;

/// The file name inline URDFs are parsed as.
pub const FILE: &str = "hand.urdf";

/// The error an inline URDF gives (it must give one).
pub fn parse_err(text: &str) -> String {
    match Kinematics::parse(text, Path::new(FILE), None, &SearchPath::default()) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

/// Every one of `parts` appears in `err`.
pub fn assert_names(err: &str, parts: &[&str]) {
    for p in parts {
        assert!(err.contains(p), "error {err:?} does not mention {p:?}");
    }
}

/// A 1 x 1 x 4 cm tetrahedron as ASCII STL.
pub const TETRA_STL: &str = "solid t\n\
    facet normal 0 0 -1\n outer loop\n vertex 0 0 0\n vertex 0.01 0 0\n vertex 0 0.01 0\n endloop\nendfacet\n\
    facet normal 0 -1 0\n outer loop\n vertex 0 0 0\n vertex 0 0 0.04\n vertex 0.01 0 0\n endloop\nendfacet\n\
    facet normal -1 0 0\n outer loop\n vertex 0 0 0\n vertex 0 0.01 0\n vertex 0 0 0.04\n endloop\nendfacet\n\
    facet normal 1 1 1\n outer loop\n vertex 0.01 0 0\n vertex 0 0 0.04\n vertex 0 0.01 0\n endloop\nendfacet\nendsolid t\n";

/// The tetrahedron as COLLADA.
pub const TETRA_DAE: &str = r##"<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <library_geometries><geometry id="g"><mesh>
    <source id="p"><float_array id="pa" count="12">0 0 0 0.01 0 0 0 0.01 0 0 0 0.04</float_array>
      <technique_common><accessor source="#pa" count="4" stride="3"><param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/></accessor></technique_common></source>
    <vertices id="v"><input semantic="POSITION" source="#p"/></vertices>
    <triangles count="4"><input semantic="VERTEX" source="#v" offset="0"/><p>0 2 1 0 1 3 0 3 2 1 2 3</p></triangles>
  </mesh></geometry></library_geometries>
  <library_visual_scenes><visual_scene id="s"><node><instance_geometry url="#g"/></node></visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#s"/></scene>
</COLLADA>"##;

/// A stability model with no support vectors: its decision is `-rho` everywhere, so it calls
/// every sample stable (rho < 0) or none (rho > 0); `require_contact` adds the contact gate.
pub fn constant_model(
    hand: &grasplab::model::HandModel,
    rho: f64,
    require_contact: bool,
) -> grasplab::stability::StabilityModel {
    use grasplab::stability::{FeatureLayout, FilterSettings, Moments, StabilityModel};
    let layout = FeatureLayout::for_hand(hand);
    let n = layout.len();
    StabilityModel {
        format: grasplab::stability::model::FORMAT.into(),
        version: 1,
        hand: hand.name.clone(),
        features: layout.names,
        scaler: grasplab::stability::scaler::Scaler {
            mean: vec![0.0; n],
            std: vec![1.0; n],
        },
        forest: None,
        svm: Some(grasplab::stability::svm::RbfSvm {
            gamma: 0.1,
            c: 1.0,
            dim: n,
            support_vectors: Vec::new(),
            coefficients: Vec::new(),
            rho,
        }),
        filter: FilterSettings::NONE,
        require_contact,
        moments: Moments::Raw,
        joint_velocity: None,
        trained_on: 0,
        train_on: Default::default(),
    }
}

/// A Barrett model that calls nothing stable, saved as `dir/never.json`.
pub fn never_stable_barrett(dir: &Path) -> std::path::PathBuf {
    let hand = grasplab::model::builtin::builtin_hand("barrett").unwrap();
    let model = dir.join("never.json");
    constant_model(&hand, 1.0, false).save(&model).unwrap();
    model
}

/// A small real experience database (200 samples on two objects, built by the binary) and a
/// small real stability model (16 grasps on four other objects), in `dir`: (database, model).
pub fn small_database_and_model(dir: &Path) -> (std::path::PathBuf, std::path::PathBuf) {
    use grasplab::episode::training::{TrainingSettings, collect};
    use grasplab::experience::build::resolve_objects;
    use grasplab::model::builtin::builtin_hand;
    use grasplab::stability::eval::{TrainSettings, train_searched};

    let db = dir.join("small.db");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_grasplab"))
        .args([
            "db",
            "build",
            "--objects",
            "bottle-m,mug-s",
            "--samples",
            "200",
            "--seed",
            "5",
            "--quiet",
            "--out",
        ])
        .arg(&db)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let hand = builtin_hand("barrett").unwrap();
    let recipe = TrainingSettings {
        objects: vec!["bottle-l".into(), "mug-m".into(), "vase-l".into(), "bottle-s".into()],
        per_object: 4,
        ..TrainingSettings::default()
    };
    let objects = resolve_objects(&recipe.objects).unwrap();
    let ds = collect(&hand, &objects, &[], &recipe, &|| {});
    let (stable, unstable) = ds.label_counts();
    assert!(stable > 0 && unstable > 0, "both labels: {stable} / {unstable}");
    let train = TrainSettings {
        c: Some(3.0),
        gamma: Some(0.02),
        folds: 2,
        ..TrainSettings::default()
    };
    let model = dir.join("model.json");
    train_searched(&ds, &train).unwrap().model.save(&model).unwrap();
    (db, model)
}
