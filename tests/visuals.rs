//! URDF `<visual>` elements: loaded for renderers (primitives as shapes, meshes resolved but not
//! read, colours from the material or the robot-level material it names); a visual that cannot
//! be drawn is one warning for a headless load, a warning naming the file, link, element and URI
//! for `check-urdf`, and drawn by the link's collision shapes in a renderer.

use std::path::Path;

use grasplab::model::hand::VisualGeometry;
use grasplab::model::mesh::SearchPath;
use grasplab::model::urdf::Kinematics;

const INERTIAL: &str =
    r#"<inertial><mass value="0.1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>"#;

fn urdf(finger_visual: &str) -> String {
    format!(
        r#"<?xml version="1.0"?>
<robot name="t">
  <material name="grey"><color rgba="0.5 0.5 0.5 1.0"/></material>
  <link name="base">
    {INERTIAL}
    <visual><origin xyz="0 0 0.01"/><geometry><cylinder radius="0.05" length="0.02"/></geometry><material name="grey"/></visual>
    <collision><geometry><box size="0.1 0.1 0.02"/></geometry></collision>
  </link>
  <link name="finger">
    {INERTIAL}
    {finger_visual}
    <collision><origin xyz="0 0 0.04"/><geometry><box size="0.02 0.02 0.08"/></geometry></collision>
  </link>
  <link name="tip">
    {INERTIAL}
    <collision><geometry><sphere radius="0.01"/></geometry></collision>
  </link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="finger"/>
    <origin xyz="0 0 0.05"/><axis xyz="1 0 0"/><limit lower="0" upper="1.5" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="finger"/><child link="tip"/>
    <origin xyz="0 0 0.08"/><axis xyz="1 0 0"/><limit lower="0" upper="1.5" effort="1" velocity="1"/></joint>
</robot>"#
    )
}

fn parse(text: &str, file: &Path) -> Kinematics {
    Kinematics::parse(text, file, None, &SearchPath::default()).unwrap_or_else(|e| panic!("should load: {e}"))
}

#[test]
fn visuals_load_with_their_colours_and_links_without_one_have_none() {
    let text = urdf(
        r#"<visual><origin xyz="0 0 0.04"/><geometry><box size="0.02 0.02 0.08"/></geometry>
      <material name="blue"><color rgba="0 0 0.8 1"/></material></visual>"#,
    );
    let k = parse(&text, Path::new("hand.urdf"));
    assert!(k.warnings().is_empty(), "{:?}", k.warnings());
    assert!(k.check_visuals().is_ok());
    let [base, finger, tip] = k.bodies() else {
        panic!("three bodies")
    };
    assert_eq!(base.visuals.len(), 1);
    assert!(matches!(base.visuals[0].geometry, VisualGeometry::Shape(_)));
    // A robot-level material named by the visual gives its colour.
    assert_eq!(base.visuals[0].rgba, Some([0.5, 0.5, 0.5, 1.0]));
    // The visual's origin is kept (the cylinder also turned from URDF's z onto parry's y).
    assert!((base.visuals[0].x_bv.translation.z - 0.01).abs() < 1e-6);
    assert_eq!(finger.visuals[0].rgba, Some([0.0, 0.0, 0.8, 1.0]));
    assert!(tip.visuals.is_empty(), "no <visual>: drawn by its collision shape");
    assert_eq!(finger.colliders.len(), 1, "visuals make no colliders");
}

#[test]
fn a_missing_visual_mesh_warns_once_on_load_and_check_urdf_names_file_link_element_and_uri() {
    let text = urdf(
        r#"<visual name="shell"><geometry><mesh filename="package://nowhere/meshes/finger_visual.dae"/></geometry></visual>
    <visual><geometry><mesh filename="meshes/also_missing.stl"/></geometry></visual>"#,
    );
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("hand.urdf");
    // Headless loading goes on: the kinematics and collisions are whole.
    let k = parse(&text, &file);
    assert_eq!(k.joints().len(), 2);
    assert_eq!(k.warnings().len(), 1, "{:?}", k.warnings());
    let w = &k.warnings()[0];
    assert!(w.starts_with("2 <visual> element(s) cannot be drawn"), "{w}");
    let err = k.check_visuals().unwrap_err().to_string();
    for part in [
        file.display().to_string(),
        "link 'finger' <visual> 'shell'".into(),
        "package://nowhere/meshes/finger_visual.dae".into(),
    ] {
        assert!(err.contains(&part), "'{part}' missing from: {err}");
    }
    // Each of them in words, as check-urdf warns of them.
    let problems = k.visual_problems();
    assert_eq!(problems.len(), 2, "{problems:?}");
    assert!(problems[1].contains("also_missing.stl"), "{problems:?}");

    // check-urdf loads the hand and warns, naming each visual; it does not fail.
    std::fs::write(&file, &text).unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_grasplab"))
        .args(["check-urdf", file.to_str().unwrap()])
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.contains("movable joints: 2"), "{out}");
    assert!(
        out.contains("warning: ") && out.contains("finger_visual.dae") && out.contains("collision shapes instead"),
        "{out}"
    );
}

#[test]
fn an_unreadable_visual_mesh_is_reported_with_the_urdf_element() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("broken.stl"), "solid nothing\nthis is not stl\n").unwrap();
    let text = urdf(r#"<visual><geometry><mesh filename="broken.stl"/></geometry></visual>"#);
    let file = dir.path().join("hand.urdf");
    let k = parse(&text, &file);
    // Resolved, so no warning: the file is only read when something draws it.
    assert!(k.warnings().is_empty(), "{:?}", k.warnings());
    let err = k.check_visuals().unwrap_err().to_string();
    assert!(err.contains("link 'finger' <visual> #0"), "{err}");
    assert!(err.contains("mesh 'broken.stl'"), "{err}");
}
