//! URDF idioms that published robot description packages use: each loads, or fails with an error
//! naming the file, the element and what is wrong.

use std::path::{Path, PathBuf};
use std::process::Command;

use grasplab::model::mesh::SearchPath;
use grasplab::model::profile::ProfileFile;
use grasplab::model::urdf::{Kinematics, LoadOptions, load_hand_from_str};

mod common;
use common::*;

const INERTIAL: &str =
    r#"<inertial><mass value="0.1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>"#;

const MASSLESS: &str =
    r#"<inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>"#;

const JOINT: &str = r#"<joint name="j1" type="revolute"><parent link="base"/><child link="finger"/>
    <origin xyz="0 0 0.05"/><axis xyz="1 0 0"/><limit lower="0" upper="1.5" effort="1" velocity="1"/></joint>"#;

fn parse(text: &str) -> Kinematics {
    parse_in(text, Path::new(FILE))
}

fn parse_in(text: &str, file: &Path) -> Kinematics {
    match Kinematics::parse(text, file, None, &SearchPath::default()) {
        Ok(k) => k,
        Err(e) => panic!("expected the URDF to load, got: {e}"),
    }
}

/// The error of a URDF with one link per mesh URI, written as `file`.
fn mesh_error(uris: &[String], file: &Path) -> String {
    Kinematics::parse(&mesh_urdf(uris), file, None, &SearchPath::default())
        .err()
        .expect("expected an error")
        .to_string()
}

const TETRA: [[f32; 3]; 4] = [[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.04]];
const TETRA_FACES: [[usize; 3]; 4] = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];

/// The tetrahedron as binary STL (header not starting with "solid", as CAD exporters write it).
fn tetra_binary_stl() -> Vec<u8> {
    let mut b = vec![b' '; 80];
    b[..12].copy_from_slice(b"binary tetra");
    b.extend_from_slice(&(TETRA_FACES.len() as u32).to_le_bytes());
    for f in TETRA_FACES {
        for _ in 0..3 {
            b.extend_from_slice(&0f32.to_le_bytes());
        }
        for v in f {
            for c in TETRA[v] {
                b.extend_from_slice(&c.to_le_bytes());
            }
        }
        b.extend_from_slice(&0u16.to_le_bytes());
    }
    b
}

/// The tetrahedron as OBJ.
fn tetra_obj() -> String {
    let mut s = String::new();
    for [x, y, z] in TETRA {
        s.push_str(&format!("v {x} {y} {z}\n"));
    }
    for [a, b, c] in TETRA_FACES {
        s.push_str(&format!("f {} {} {}\n", a + 1, b + 1, c + 1));
    }
    s
}

/// A URDF whose links each carry one collision mesh with the given URI.
fn mesh_urdf(uris: &[String]) -> String {
    let mut links = String::new();
    let mut joints = String::new();
    for (i, uri) in uris.iter().enumerate() {
        links.push_str(&format!(
            r#"<link name="l{i}">{INERTIAL}<collision><geometry><mesh filename="{uri}"/></geometry></collision></link>
"#
        ));
        if i > 0 {
            joints.push_str(&format!(
                r#"<joint name="j{i}" type="revolute"><parent link="l0"/><child link="l{i}"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
"#
            ));
        }
    }
    format!("<?xml version=\"1.0\"?>\n<robot name=\"meshes\">\n{links}{joints}</robot>")
}

#[test]
fn massless_inertial_is_treated_like_no_inertial() {
    // base -(fixed)-> tool_frame (massless) ; base -(revolute)-> finger (massless)
    let with = |tool_inertial: &str, finger_inertial: &str| {
        format!(
            r#"<robot name="t">
  <link name="base"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="tool_frame">{tool_inertial}</link>
  <link name="finger">{finger_inertial}<collision><geometry><box size="0.02 0.02 0.08"/></geometry></collision></link>
  <joint name="tool" type="fixed"><parent link="base"/><child link="tool_frame"/><origin xyz="0.3 0 0"/></joint>
  {JOINT}
</robot>"#
        )
    };
    let massless = parse(&with(MASSLESS, MASSLESS));
    let absent = parse(&with("", ""));
    for k in [&massless, &absent] {
        assert_eq!(k.bodies().len(), 2);
        // The fixed massless frame adds nothing to the base: its centre of mass stays at the origin.
        let base = &k.bodies()[0].mass_properties;
        assert!((base.mass() - 1.0).abs() < 1e-6, "base mass {}", base.mass());
        assert!(base.local_com.length() < 1e-6, "base com {:?}", base.local_com);
        // The massless moving finger gets the default mass and the usual warning.
        let finger = &k.bodies()[1].mass_properties;
        assert!((finger.mass() - 0.01).abs() < 1e-6, "finger mass {}", finger.mass());
        assert_eq!(k.warnings().len(), 1, "{:?}", k.warnings());
        assert!(k.warnings()[0].contains("finger"), "{:?}", k.warnings());
        assert!(k.links().iter().all(|l| l.name == "base" || l.mass == 0.0));
    }
    assert_eq!(massless.warnings(), absent.warnings());
}

#[test]
fn negative_mass_or_zero_mass_with_inertia_is_an_error() {
    let text = |inertial: &str| {
        format!(
            r#"<robot name="t"><link name="base">{INERTIAL}</link><link name="finger">{inertial}</link>{JOINT}</robot>"#
        )
    };
    let err = parse_err(&text(
        r#"<inertial><mass value="0"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>"#,
    ));
    assert_names(
        &err,
        &[
            FILE,
            "link 'finger' <inertial>",
            "mass must be positive, got 0",
            "non-zero inertia",
        ],
    );
    let err = parse_err(&text(
        r#"<inertial><mass value="0"/><inertia ixx="0" ixy="1e-6" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>"#,
    ));
    assert_names(&err, &[FILE, "link 'finger' <inertial>", "non-zero inertia"]);
    let err = parse_err(&text(
        r#"<inertial><mass value="-1"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>"#,
    ));
    assert_names(
        &err,
        &[FILE, "link 'finger' <inertial>", "mass must be positive, got -1"],
    );
}

#[test]
fn transmission_gazebo_and_other_extension_tags_are_ignored() {
    let text = format!(
        r#"<?xml version="1.0"?>
<robot name="t">
  <ros2_control name="hw" type="system"><hardware><plugin>mock_components/GenericSystem</plugin></hardware>
    <joint name="j1"><command_interface name="position"/><state_interface name="position"/></joint></ros2_control>
  <link name="base">
    {INERTIAL}
    <collision><geometry><box size="0.1 0.1 0.1"/></geometry><verbose value="Yes"/><contact_coefficients mu="0.9" kp="1000"/></collision>
    <self_collision_checking><geometry><sphere radius="0.1"/></geometry></self_collision_checking>
    <contact><lateral_friction value="1.0"/><rolling_friction value="0.0"/></contact>
  </link>
  <link name="finger">
    {INERTIAL}
    <collision><geometry><box size="0.02 0.02 0.08"/></geometry></collision>
    <sensor name="tip_camera" type="camera"><camera><image width="64" height="48"/></camera></sensor>
  </link>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="finger"/><origin xyz="0 0 0.05"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="1.5" effort="1" velocity="1"/>
    <dynamics damping="0.1" friction="0.01"/>
    <safety_controller soft_lower_limit="0.01" soft_upper_limit="1.4" k_position="15" k_velocity="10"/>
    <calibration rising="0.0"/>
    <hardwareInterface>hardware_interface/PositionJointInterface</hardwareInterface>
  </joint>
  <transmission name="j1_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="j1"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="j1_motor"><mechanicalReduction>50</mechanicalReduction></actuator>
  </transmission>
  <gazebo reference="finger"><material>Gazebo/Grey</material><mu1>0.9</mu1><mu2>0.9</mu2><selfCollide>true</selfCollide></gazebo>
  <gazebo reference="j1"><implicitSpringDamper>true</implicitSpringDamper></gazebo>
  <gazebo>
    <plugin name="gazebo_ros_control" filename="libgazebo_ros_control.so"><robotNamespace>/hand</robotNamespace></plugin>
  </gazebo>
  <drake:collision_filter_group name="group"><drake:member link="base"/></drake:collision_filter_group>
</robot>"#
    );
    let k = parse(&text);
    assert_eq!(k.joints().len(), 1);
    assert_eq!(k.joints()[0].name, "j1");
    assert_eq!(k.bodies().len(), 2);
    assert_eq!(k.bodies()[0].colliders.len(), 1);
    assert!(k.warnings().is_empty(), "{:?}", k.warnings());
}

#[test]
fn robot_level_materials_are_referenced_by_name() {
    let text = format!(
        r#"<?xml version="1.0"?>
<robot name="t">
  <material name="grey"><color rgba="0.5 0.5 0.5 1.0"/></material>
  <material name="skin"><texture filename="package://nowhere/textures/skin.png"/></material>
  <link name="base">
    {INERTIAL}
    <visual><geometry><box size="0.1 0.1 0.1"/></geometry><material name="grey"/></visual>
    <visual><geometry><sphere radius="0.01"/></geometry><material name="skin"/></visual>
    <collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision>
  </link>
  <link name="finger">
    {INERTIAL}
    <visual><origin xyz="0 0 0.04"/><geometry><box size="0.02 0.02 0.08"/></geometry>
      <material name="blue"><color rgba="0 0 0.8 1"/></material></visual>
    <visual><geometry><cylinder radius="0.005" length="0.01"/></geometry><material name="blue"/></visual>
    <visual><geometry><mesh filename="package://nowhere/meshes/finger_visual.dae"/></geometry><material name="grey"/></visual>
    <collision><geometry><box size="0.02 0.02 0.08"/></geometry></collision>
  </link>
  {JOINT}
  <material name="black"><color rgba="0 0 0 1"/></material>
</robot>"#
    );
    let k = parse(&text);
    assert_eq!(k.bodies().len(), 2);
    assert_eq!(k.bodies()[1].colliders.len(), 1, "visuals make no colliders");
}

#[test]
fn upper_and_mixed_case_mesh_extensions_load() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("finger.STL"), TETRA_STL).unwrap();
    std::fs::write(d.join("palm.OBJ"), tetra_obj()).unwrap();
    std::fs::write(d.join("tip.DAE"), TETRA_DAE).unwrap();
    std::fs::write(d.join("knuckle.Stl"), tetra_binary_stl()).unwrap();
    std::fs::write(d.join("nail.stl"), tetra_binary_stl()).unwrap();
    let uris: Vec<String> = ["palm.OBJ", "finger.STL", "tip.DAE", "knuckle.Stl", "nail.stl"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let k = parse_in(&mesh_urdf(&uris), &d.join("hand.urdf"));
    assert_eq!(k.bodies().len(), 5);
    for b in k.bodies() {
        let hull = b.colliders[0].shape.as_convex_polyhedron().expect("a convex hull");
        assert_eq!(hull.points().len(), 4, "body {}", b.name);
    }
    // A mesh in a format the loader does not know names the file and the formats it knows.
    std::fs::write(d.join("palm.ply"), "ply\n").unwrap();
    let err = mesh_error(&["palm.ply".to_string()], &d.join("hand.urdf"));
    assert_names(
        &err,
        &["hand.urdf", "link 'l0' <collision>", "palm.ply", "STL, OBJ or COLLADA"],
    );
}

#[test]
fn file_uris_and_absolute_mesh_paths_load() {
    let dir = tempfile::tempdir().unwrap();
    let meshes: PathBuf = dir.path().join("meshes");
    std::fs::create_dir_all(&meshes).unwrap();
    std::fs::write(meshes.join("finger.stl"), TETRA_STL).unwrap();
    let abs = meshes.join("finger.stl");
    assert!(abs.is_absolute());
    let spaced = dir.path().join("my meshes");
    std::fs::create_dir_all(&spaced).unwrap();
    std::fs::write(spaced.join("finger.stl"), TETRA_STL).unwrap();
    let uris = vec![
        format!("file://{}", abs.display()),
        abs.display().to_string(),
        format!("file://localhost{}", abs.display()),
        format!("file://{}", spaced.join("finger.stl").display()).replace(' ', "%20"),
    ];
    // The URDF lives somewhere else entirely: nothing is resolved against its folder.
    let elsewhere = tempfile::tempdir().unwrap();
    let k = parse_in(&mesh_urdf(&uris), &elsewhere.path().join("hand.urdf"));
    assert_eq!(k.bodies().len(), 4);
    assert!(k.bodies().iter().all(|b| b.colliders.len() == 1));
    // A missing absolute file names the URI and the path tried.
    let gone = format!("file://{}", meshes.join("gone.stl").display());
    let err = mesh_error(std::slice::from_ref(&gone), &elsewhere.path().join("hand.urdf"));
    assert_names(&err, &["hand.urdf", "link 'l0' <collision>", &gone, "not found"]);
}

#[test]
fn a_frame_root_with_fixed_joints_down_to_the_hand_loads() {
    let text = format!(
        r#"<?xml version="1.0"?>
<robot name="arm_with_hand">
  <link name="world"/>
  <link name="base_link">{MASSLESS}</link>
  <link name="flange"/>
  <link name="base"><inertial><origin xyz="0 0 0.02"/><mass value="0.5"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <collision><geometry><box size="0.08 0.08 0.04"/></geometry></collision></link>
  <link name="finger">{INERTIAL}<collision><geometry><box size="0.02 0.02 0.08"/></geometry></collision></link>
  <joint name="world_joint" type="fixed"><parent link="world"/><child link="base_link"/></joint>
  <joint name="mount" type="fixed"><parent link="base_link"/><child link="flange"/><origin xyz="0 0 0.1" rpy="0 0 1.5708"/></joint>
  <joint name="flange_to_hand" type="fixed"><parent link="flange"/><child link="base"/><origin xyz="0 0 0.01"/></joint>
  {JOINT}
</robot>"#
    );
    let k = parse(&text);
    assert_eq!(k.links().len(), 5);
    assert_eq!(k.bodies().len(), 2, "the frames and the hand base are one body");
    assert_eq!(k.fixed_joints(), ["world_joint", "mount", "flange_to_hand"]);
    assert_eq!(k.bodies()[0].name, "world");
    let root = &k.bodies()[0].mass_properties;
    assert!((root.mass() - 0.5).abs() < 1e-6, "root mass {}", root.mass());
    assert!((root.local_com.z - 0.13).abs() < 1e-5, "root com {:?}", root.local_com);
    assert!(k.warnings().is_empty(), "{:?}", k.warnings());

    // A profile whose palm is the hand base, below the frames, loads into a hand.
    let profile_file = Path::new("hand.profile.toml");
    let profile = ProfileFile::parse(
        "palm_link = \"base\"\n[[actuators]]\nname = \"a\"\njoints = [\"j1\"]\n",
        profile_file,
    )
    .unwrap();
    let hand = load_hand_from_str(&text, Path::new(FILE), &profile, profile_file, &LoadOptions::default())
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(hand.palm_body, 0);
    assert_eq!(hand.actuators.len(), 1);
}

#[test]
fn a_xacro_file_says_to_run_xacro_first() {
    let plain = format!(
        r#"<robot name="t"><link name="base">{INERTIAL}</link><link name="finger">{INERTIAL}</link>{JOINT}</robot>"#
    );
    let cases = [
        (
            "macro",
            plain.replace(
                "<robot name=\"t\">",
                r#"<robot name="t" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="finger" params="prefix"><link name="${prefix}_finger"/></xacro:macro>"#,
            ),
        ),
        (
            "include",
            plain.replace(
                "<robot name=\"t\">",
                r#"<robot name="t" xmlns:xacro="http://ros.org/wiki/xacro"><xacro:include filename="$(find my_hand)/urdf/finger.xacro"/>"#,
            ),
        ),
        (
            "expression",
            plain.replace(
                "<robot name=\"t\">",
                r#"<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="t">"#,
            )
            .replace(r#"<origin xyz="0 0 0.05"/>"#, r#"<origin xyz="0 0 ${palm_length / 2}"/>"#),
        ),
        (
            "property, undeclared prefix",
            plain.replace(
                "<robot name=\"t\">",
                r#"<robot name="t"><xacro:property name="palm_length" value="0.1"/>"#,
            ),
        ),
    ];
    for (what, text) in &cases {
        let err = parse_err(text);
        assert_names(
            &err,
            &[
                FILE,
                "xacro file",
                "run `xacro hand.urdf > hand.expanded.urdf` first",
                "pip install xacro",
            ],
        );
        assert!(!err.contains("not a number"), "{what}: {err}");
    }
    // Through the command line: the error names the file it was given.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("my_hand.urdf.xacro");
    std::fs::write(&path, &cases[0].1).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_grasplab"))
        .args(["check-urdf", path.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains(&format!("{}", path.display())), "{err}");
    assert!(err.contains("xacro file") && err.contains("xacro:macro"), "{err}");
    assert!(!err.contains("panicked"), "{err}");

    // xacro's own output keeps the namespace declaration and is a plain URDF.
    let processed = plain.replace(
        "<robot name=\"t\">",
        r#"<robot name="t" xmlns:xacro="http://www.ros.org/wiki/xacro">"#,
    );
    assert_eq!(parse(&processed).joints().len(), 1);
}

/// The tetrahedron of [`TETRA_DAE`] in millimetres with `<unit meter="0.001"/>`, as CAD exporters
/// write COLLADA; `scene` keeps its visual scene (the geometry is instanced by a node), else the
/// file only has the geometry library.
fn tetra_dae_in_mm(scene: bool) -> String {
    let mut dae = TETRA_DAE
        .replace("0 0 0 0.01 0 0 0 0.01 0 0 0 0.04", "0 0 0 10 0 0 0 10 0 0 0 40")
        .replace(
            r#"version="1.4.1">"#,
            r#"version="1.4.1">
  <asset><unit meter="0.001" name="millimeter"/><up_axis>Z_UP</up_axis></asset>"#,
        );
    if !scene {
        let start = dae.find("<library_visual_scenes>").unwrap();
        let end = dae.find("</COLLADA>").unwrap();
        dae.replace_range(start..end, "");
    }
    dae
}

/// The largest x, y and z of a body's collision hull.
fn hull_extent(b: &grasplab::model::hand::BodyModel) -> [f32; 3] {
    let hull = b.colliders[0].shape.as_convex_polyhedron().expect("a convex hull");
    let mut out = [f32::MIN; 3];
    for p in hull.points() {
        for (o, v) in out.iter_mut().zip([p.x, p.y, p.z]) {
            *o = o.max(v);
        }
    }
    out
}

fn assert_extent(b: &grasplab::model::hand::BodyModel, want: [f32; 3]) {
    let got = hull_extent(b);
    for (g, w) in got.iter().zip(want) {
        assert!(
            (g - w).abs() <= 1e-6 * w.max(1.0),
            "body {}: extent {got:?}, want {want:?}",
            b.name
        );
    }
}

#[test]
fn collada_unit_scales_apply_with_and_without_a_visual_scene() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("metres.dae"), TETRA_DAE).unwrap();
    std::fs::write(d.join("mm.dae"), tetra_dae_in_mm(true)).unwrap();
    std::fs::write(d.join("mm_geometry_only.dae"), tetra_dae_in_mm(false)).unwrap();
    let uris: Vec<String> = ["metres.dae", "mm.dae", "mm_geometry_only.dae"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let mut text = mesh_urdf(&uris);
    // The URDF's own scale multiplies the file's unit.
    text = text.replace(
        r#"<mesh filename="mm.dae"/>"#,
        r#"<mesh filename="mm.dae" scale="2 2 2"/>"#,
    );
    let k = parse_in(&text, &d.join("hand.urdf"));
    assert_eq!(k.bodies().len(), 3);
    assert_extent(&k.bodies()[0], [0.01, 0.01, 0.04]);
    assert_extent(&k.bodies()[1], [0.02, 0.02, 0.08]);
    assert_extent(&k.bodies()[2], [0.01, 0.01, 0.04]);

    // A unit that is no length is an error naming the mesh and the element.
    std::fs::write(d.join("zero.dae"), tetra_dae_in_mm(true).replace("0.001", "0")).unwrap();
    let err = mesh_error(&["zero.dae".to_string()], &d.join("hand.urdf"));
    assert_names(&err, &["hand.urdf", "zero.dae", "not a positive number of metres"]);
}

/// [`TETRA_STL`] with a duplicate facet, a facet with a repeated vertex and one with three
/// collinear vertices (zero area), as meshes exported from CAD often have.
fn tetra_stl_with_bad_facets() -> String {
    let facet = |v: [[f32; 3]; 3]| {
        let mut s = String::from("facet normal 0 0 0\n outer loop\n");
        for [x, y, z] in v {
            s.push_str(&format!(" vertex {x} {y} {z}\n"));
        }
        s.push_str(" endloop\nendfacet\n");
        s
    };
    let [a, b, c, _] = TETRA;
    let extra = [
        facet([a, c, b]),                 // a duplicate of the first facet
        facet([a, a, b]),                 // a repeated vertex
        facet([a, [0.005, 0.0, 0.0], b]), // collinear
    ]
    .concat();
    TETRA_STL.replace("endsolid", &format!("{extra}endsolid"))
}

/// [`tetra_obj`] with the same bad faces.
fn tetra_obj_with_bad_faces() -> String {
    format!("{}v 0.005 0 0\nf 1 3 2\nf 1 1 2\nf 1 5 2\n", tetra_obj())
}

#[test]
fn meshes_with_degenerate_and_duplicate_triangles_load() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("bad.stl"), tetra_stl_with_bad_facets()).unwrap();
    std::fs::write(d.join("bad.obj"), tetra_obj_with_bad_faces()).unwrap();
    let uris = vec!["bad.stl".to_string(), "bad.obj".to_string()];
    let k = parse_in(&mesh_urdf(&uris), &d.join("hand.urdf"));
    assert_eq!(k.bodies().len(), 2);
    for b in k.bodies() {
        assert_extent(b, [0.01, 0.01, 0.04]);
    }
    // As grasp objects: the same solid, the same mass (1,000 kg/m^3 times 1 x 1 x 4 cm / 6).
    for name in ["bad.stl", "bad.obj"] {
        let obj = grasplab::model::object::object_from_mesh(&d.join(name), 1.0, 1000.0, None)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let want = 1000.0 * 0.01 * 0.01 * 0.04 / 6.0;
        assert!(
            (obj.mass() - want).abs() < 1e-3 * want,
            "{name}: mass {} vs {want}",
            obj.mass()
        );
    }
}
