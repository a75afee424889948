//! Helpers shared by the end-to-end tests: loading inline URDFs and meshes written in the test.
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
        svm: grasplab::stability::svm::RbfSvm {
            gamma: 0.1,
            c: 1.0,
            dim: n,
            support_vectors: Vec::new(),
            coefficients: Vec::new(),
            rho,
        },
        filter: FilterSettings::NONE,
        require_contact,
        moments: Moments::Raw,
        trained_on: 0,
    }
}
