//! Bad input gets a clear error naming the file and the element, never a panic.

use std::path::Path;

use grasplab::model::mesh::SearchPath;
use grasplab::model::profile::ProfileFile;
use grasplab::model::scene::Scene;
use grasplab::model::urdf::{Kinematics, LoadOptions, load_hand_from_str};

mod common;
use common::*;

/// A two-link arm: base -> (revolute j1) -> finger, with a valid inertial on each link.
fn urdf(joint_type: &str, parent: &str, child: &str, mass: &str, inertia_xx: &str, origin: &str) -> String {
    format!(
        r#"<?xml version="1.0"?>
<robot name="t">
  <link name="base">
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision>
  </link>
  <link name="finger">
    <inertial><mass value="{mass}"/><inertia ixx="{inertia_xx}" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <collision><geometry><box size="0.02 0.02 0.08"/></geometry></collision>
  </link>
  <joint name="j1" type="{joint_type}">
    <parent link="{parent}"/><child link="{child}"/><origin xyz="{origin}"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="1.5" effort="1" velocity="1"/>
  </joint>
</robot>"#
    )
}

fn good() -> String {
    urdf("revolute", "base", "finger", "0.1", "0.001", "0 0 0.05")
}

#[test]
fn the_good_urdf_loads() {
    let k = Kinematics::parse(&good(), Path::new(FILE), None, &SearchPath::default()).unwrap();
    assert_eq!(k.joints().len(), 1);
    assert_eq!(k.bodies().len(), 2);
}

#[test]
fn malformed_xml() {
    let err = parse_err("<robot name=\"t\"><link name=\"a\"></robot>");
    assert_names(&err, &[FILE, "malformed XML"]);
}

#[test]
fn unknown_joint_type() {
    let err = parse_err(&urdf("hinge", "base", "finger", "0.1", "0.001", "0 0 0"));
    assert_names(&err, &[FILE, "joint 'j1'", "unknown joint type 'hinge'"]);
}

#[test]
fn missing_parent_link() {
    let err = parse_err(&urdf("revolute", "nope", "finger", "0.1", "0.001", "0 0 0"));
    assert_names(&err, &[FILE, "joint 'j1'", "parent link 'nope' does not exist"]);
}

#[test]
fn missing_child_link() {
    let err = parse_err(&urdf("revolute", "base", "ghost", "0.1", "0.001", "0 0 0"));
    assert_names(&err, &[FILE, "joint 'j1'", "child link 'ghost' does not exist"]);
}

#[test]
fn cycle() {
    let text = good().replace(
        "</robot>",
        r#"<joint name="back" type="fixed"><parent link="finger"/><child link="base"/></joint></robot>"#,
    );
    let err = parse_err(&text);
    assert_names(&err, &[FILE, "cycle"]);
}

#[test]
fn missing_mesh_file() {
    let text = good().replace(
        r#"<box size="0.02 0.02 0.08"/>"#,
        r#"<mesh filename="package://my_hand/meshes/finger.stl"/>"#,
    );
    let err = parse_err(&text);
    assert_names(
        &err,
        &[
            FILE,
            "link 'finger' <collision>",
            "package://my_hand/meshes/finger.stl",
            "not found",
        ],
    );
}

#[test]
fn non_positive_mass() {
    for m in ["0", "-1"] {
        let err = parse_err(&urdf("revolute", "base", "finger", m, "0.001", "0 0 0"));
        assert_names(&err, &[FILE, "link 'finger' <inertial>", "mass must be positive"]);
    }
}

#[test]
fn invalid_inertia() {
    // Negative moment: not positive definite.
    let err = parse_err(&urdf("revolute", "base", "finger", "0.1", "-0.001", "0 0 0"));
    assert_names(&err, &[FILE, "link 'finger' <inertial>", "positive definite"]);
}

#[test]
fn an_inertia_no_rigid_body_has_is_balanced_with_a_warning() {
    // Ixx > Iyy + Izz breaks the triangle inequality no rigid body can violate; published URDFs
    // (the Allegro hand's) carry such moments, so it loads with their mean and says so.
    let text = urdf("revolute", "base", "finger", "0.1", "0.01", "0 0 0");
    let kin = Kinematics::parse(&text, Path::new(FILE), None, &SearchPath::default()).expect("loads with a warning");
    let w = kin.warnings().join("\n");
    assert!(
        w.contains(FILE) && w.contains("link 'finger' <inertial>") && w.contains("triangle inequality"),
        "{w}"
    );
    let finger = &kin.bodies()[1].mass_properties;
    let moments = finger.principal_inertia();
    assert!(
        (moments.x - moments.z).abs() < 1e-9 && (moments.x - moments.y).abs() < 1e-9,
        "{moments:?}"
    );
}

#[test]
fn nan_and_infinite_numbers() {
    let err = parse_err(&urdf("revolute", "base", "finger", "0.1", "0.001", "0 NaN 0.05"));
    assert_names(&err, &[FILE, "joint 'j1'", "NaN or infinite"]);
    let err = parse_err(&urdf("revolute", "base", "finger", "inf", "0.001", "0 0 0"));
    assert_names(&err, &[FILE, "link 'finger' <inertial>", "NaN or infinite"]);
    let err = parse_err(&urdf("revolute", "base", "finger", "0.1", "0.001", "0 zero 0"));
    assert_names(&err, &[FILE, "joint 'j1'", "not a number"]);
}

#[test]
fn profile_naming_a_missing_joint_or_link() {
    let profile_file = Path::new("hand.profile.toml");
    let load = |toml: &str| {
        let profile = ProfileFile::parse(toml, profile_file).unwrap();
        load_hand_from_str(
            &good(),
            Path::new(FILE),
            &profile,
            profile_file,
            &LoadOptions::default(),
        )
        .err()
        .expect("expected an error")
        .to_string()
    };
    let err = load("[[actuators]]\nname = \"a\"\njoints = [\"j9\"]\n");
    assert_names(
        &err,
        &["hand.profile.toml", "actuator 'a'", "joint 'j9' does not exist"],
    );
    let err = load(
        "[[actuators]]\nname = \"a\"\njoints = [\"j1\"]\n[[pads]]\nname = \"p\"\nlink = \"thumb\"\nrows = 2\ncols = 2\ntaxel_size = [0.004, 0.004]\npitch = [0.005, 0.005]\n",
    );
    assert_names(&err, &["hand.profile.toml", "pad 'p'", "link 'thumb' does not exist"]);
    let err = load("palm_link = \"wrist\"\n[[actuators]]\nname = \"a\"\njoints = [\"j1\"]\n");
    assert_names(&err, &["palm_link", "link 'wrist' does not exist"]);
}

#[test]
fn unknown_profile_key() {
    let err = ProfileFile::parse(
        "[[actuators]]\nname = \"a\"\njoints = [\"j1\"]\ntorqe = 1.0\n",
        Path::new("p.toml"),
    )
    .unwrap_err()
    .to_string();
    assert_names(&err, &["p.toml", "torqe"]);
}

#[test]
fn unknown_scene_key() {
    let err = Scene::parse("seed = 3\n[controller]\nlift_hight = 0.2\n", Path::new("scene.toml"))
        .unwrap_err()
        .to_string();
    assert_names(&err, &["scene.toml", "lift_hight"]);
}

#[test]
fn out_of_range_solver_setting() {
    let err = Scene::parse("[physics]\npgs_iterations = 0\n", Path::new("scene.toml"))
        .unwrap_err()
        .to_string();
    assert_names(&err, &["scene.toml", "physics.pgs_iterations", "1..=100"]);
}

#[test]
fn default_scene_file_matches_the_built_in_defaults() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/default.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let scene = Scene::parse(&text, &path).unwrap();
    assert_eq!(scene.physics, Scene::default().physics);
    assert_eq!(scene.controller, Scene::default().controller);
    assert_eq!(scene.adjust, Scene::default().adjust);
}

#[test]
fn mimic_of_a_missing_joint() {
    let text = good().replace(
        r#"<limit lower="0" upper="1.5" effort="1" velocity="1"/>"#,
        r#"<limit lower="0" upper="1.5" effort="1" velocity="1"/><mimic joint="j0"/>"#,
    );
    let err = parse_err(&text);
    assert_names(&err, &[FILE, "joint 'j1' <mimic>", "'j0', which does not exist"]);
}

#[test]
fn root_link_outside_the_urdf() {
    let err = match Kinematics::parse(&good(), Path::new(FILE), Some("hand_base"), &SearchPath::default()) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    };
    assert_names(&err, &[FILE, "link 'hand_base'", "does not exist"]);
}
