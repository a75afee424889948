//! End-to-end: the `grasplab` binary as a user runs it.

use std::path::Path;
use std::process::{Command, Output};

mod common;

fn grasplab(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_grasplab"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn run_json_is_deterministic_across_runs_and_thread_counts() {
    let args = [
        "run", "--hand", "barrett", "--object", "cylinder", "--trials", "4", "--seed", "7", "--json",
    ];
    let a = grasplab(&[&args[..], &["--threads", "1"]].concat());
    let b = grasplab(&[&args[..], &["--threads", "2"]].concat());
    let c = grasplab(&[&args[..], &["--threads", "2"]].concat());
    assert!(a.status.success(), "{}", stderr(&a));
    assert_eq!(a.stdout, b.stdout, "--threads 1 and --threads 2 differ");
    assert_eq!(b.stdout, c.stdout, "two identical runs differ");
    let doc: serde_json::Value = serde_json::from_slice(&a.stdout).unwrap();
    let trials = doc["trials"].as_array().unwrap();
    assert_eq!(trials.len(), 4);
    for t in trials {
        assert!(t["seed"].is_u64());
        assert!(["held", "dropped", "no_contact", "diverged"].contains(&t["outcome"].as_str().unwrap()));
    }
    assert!(doc["summary"]["held_fraction"].is_f64());
    // Different seeds give different pre-grasps.
    let d = grasplab(&["run", "--trials", "4", "--seed", "8", "--json"]);
    assert_ne!(a.stdout, d.stdout);
}

#[test]
fn barrett_holds_the_cylinder_in_most_default_top_grasps() {
    let o = grasplab(&[
        "run", "--hand", "barrett", "--object", "cylinder", "--trials", "20", "--seed", "1", "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let held = doc["summary"]["outcomes"]["held"].as_u64().unwrap();
    assert!(held >= 16, "held only {held} of 20");
}

#[test]
fn out_dir_gets_csv_files_pandas_can_read() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("res");
    let o = grasplab(&["run", "--trials", "2", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("held"));
    let trials = std::fs::read_to_string(out.join("trials.csv")).unwrap();
    assert_eq!(trials.lines().count(), 3, "header plus one row per trial");
    let steps = std::fs::read_to_string(out.join("trial_0000_steps.csv")).unwrap();
    let header: Vec<&str> = steps.lines().next().unwrap().split(',').collect();
    assert!(header.contains(&"q_f1_proximal_joint") && header.contains(&"object_z"));
    for line in steps.lines().skip(1) {
        assert_eq!(line.split(',').count(), header.len());
    }
    assert!(out.join("trial_0001_contacts.csv").is_file());
    assert!(out.join("summary.json").is_file());
}

#[test]
fn lists_hands_and_objects() {
    let o = grasplab(&["hands"]);
    assert!(o.status.success());
    for name in ["barrett", "parallel-jaw"] {
        assert!(stdout(&o).contains(name));
    }
    let o = grasplab(&["objects"]);
    assert!(o.status.success());
    for name in [
        "cylinder", "box", "sphere", "capsule", "cone", "mug-m", "bottle-s", "hammer-l",
    ] {
        assert!(stdout(&o).contains(name), "{name} missing");
    }
}

#[test]
fn bad_scene_fails_with_the_file_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("scene.toml");
    std::fs::write(&scene, "[physics]\nstep = 0.01\n").unwrap();
    let o = grasplab(&["run", scene.to_str().unwrap()]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(err.contains("scene.toml") && err.contains("step"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn unknown_hand_and_object_are_named() {
    let o = grasplab(&["run", "--hand", "shadow"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("unknown hand 'shadow'"), "{}", stderr(&o));
    let o = grasplab(&["run", "--object", "teapot"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("unknown object 'teapot'"), "{}", stderr(&o));
}

/// Writes a small package with meshes in three formats and a URDF that uses `package://` URIs.
fn write_mesh_package(root: &Path) -> std::path::PathBuf {
    let pkg = root.join("pkgs").join("toy_gripper");
    std::fs::create_dir_all(pkg.join("meshes")).unwrap();
    std::fs::create_dir_all(pkg.join("urdf")).unwrap();
    // A unit-ish box as OBJ (in millimetres, scaled in the URDF).
    let mut obj = String::new();
    for &(x, y, z) in &[
        (0, 0, 0),
        (40, 0, 0),
        (40, 20, 0),
        (0, 20, 0),
        (0, 0, 30),
        (40, 0, 30),
        (40, 20, 30),
        (0, 20, 30),
    ] {
        obj.push_str(&format!("v {x} {y} {z}\n"));
    }
    for f in [
        "1 3 2", "1 4 3", "5 6 7", "5 7 8", "1 2 6", "1 6 5", "2 3 7", "2 7 6", "3 4 8", "3 8 7", "4 1 5", "4 5 8",
    ] {
        obj.push_str(&format!("f {f}\n"));
    }
    std::fs::write(pkg.join("meshes/base.obj"), obj).unwrap();
    // A tetrahedron as ASCII STL and as COLLADA.
    std::fs::write(pkg.join("meshes/finger.stl"), common::TETRA_STL).unwrap();
    std::fs::write(pkg.join("meshes/tip.dae"), common::TETRA_DAE).unwrap();
    let urdf = r#"<?xml version="1.0"?>
<robot name="toy">
  <link name="world"/>
  <link name="arm"><inertial><mass value="2"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial></link>
  <link name="hand_base">
    <inertial><mass value="0.3"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <collision><geometry><mesh filename="package://toy_gripper/meshes/base.obj" scale="0.001 0.001 0.001"/></geometry></collision>
  </link>
  <link name="left"><inertial><mass value="0.02"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
    <collision><geometry><mesh filename="package://toy_gripper/meshes/finger.stl"/></geometry></collision></link>
  <link name="right"><inertial><mass value="0.02"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
    <collision><geometry><mesh filename="package://toy_gripper/meshes/tip.dae"/></geometry></collision></link>
  <joint name="shoulder" type="revolute"><parent link="world"/><child link="arm"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
  <joint name="wrist" type="fixed"><parent link="arm"/><child link="hand_base"/><origin xyz="0 0 0.5"/></joint>
  <joint name="left_joint" type="prismatic"><parent link="hand_base"/><child link="left"/><origin xyz="0.03 0 0.03"/><axis xyz="-1 0 0"/><limit lower="0" upper="0.02" effort="20" velocity="0.1"/></joint>
  <joint name="right_joint" type="prismatic"><parent link="hand_base"/><child link="right"/><origin xyz="-0.03 0 0.03"/><axis xyz="1 0 0"/><limit lower="0" upper="0.02" effort="20" velocity="0.1"/>
    <mimic joint="left_joint" multiplier="1" offset="0"/></joint>
</robot>"#;
    let path = pkg.join("urdf/toy.urdf");
    std::fs::write(&path, urdf).unwrap();
    path
}

#[test]
fn check_urdf_resolves_package_meshes_in_three_formats_and_loads_a_sub_tree() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = write_mesh_package(dir.path());
    let pkgs = dir.path().join("pkgs");
    let o = grasplab(&[
        "check-urdf",
        urdf.to_str().unwrap(),
        "--package-path",
        pkgs.to_str().unwrap(),
        "--root-link",
        "hand_base",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("left_joint") && out.contains("right_joint"), "{out}");
    assert!(out.contains("mimics left_joint"), "{out}");
    assert!(!out.contains("shoulder"), "the arm is outside the sub-tree: {out}");
    assert!(out.contains("colliders: 3"), "{out}");
    // The whole robot loads too, with the arm joint.
    let o = grasplab(&[
        "check-urdf",
        urdf.to_str().unwrap(),
        "--package-path",
        pkgs.to_str().unwrap(),
    ]);
    assert!(stdout(&o).contains("shoulder"), "{}", stderr(&o));
}

#[test]
fn check_urdf_lists_the_mass_used_and_takes_zero_limits_as_not_given() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = dir.path().join("bare.urdf");
    // As some hands are published: no <inertial> on the finger, effort and velocity 0.
    std::fs::write(
        &urdf,
        r#"<?xml version="1.0"?>
<robot name="bare">
  <link name="palm"><inertial><mass value="0.4"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <collision><geometry><box size="0.08 0.08 0.02"/></geometry></collision></link>
  <link name="finger"><collision><geometry><box size="0.02 0.02 0.06"/></geometry></collision></link>
  <joint name="knuckle" type="revolute"><parent link="palm"/><child link="finger"/>
    <origin xyz="0 0 0.04"/><axis xyz="1 0 0"/><limit lower="0" upper="1.5" effort="0" velocity="0"/></joint>
</robot>"#,
    )
    .unwrap();
    let o = grasplab(&["check-urdf", urdf.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    let finger = out.lines().find(|l| l.trim_start().starts_with("finger")).unwrap();
    assert!(
        finger.contains("mass 0.0100 kg") && finger.contains("the default"),
        "{out}"
    );
    assert!(out.contains("total mass: 0.4100 kg"), "{out}");
    assert!(
        out.contains("joint 'knuckle' <limit> effort and velocity 0: taken as not given"),
        "{out}"
    );
}

#[test]
fn check_urdf_names_a_missing_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = write_mesh_package(dir.path());
    std::fs::remove_file(dir.path().join("pkgs/toy_gripper/meshes/finger.stl")).unwrap();
    let o = grasplab(&["check-urdf", urdf.to_str().unwrap()]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(
        err.contains("toy.urdf") && err.contains("link 'left'") && err.contains("finger.stl"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn a_non_convex_mesh_object_is_decomposed_and_grasped() {
    let dir = tempfile::tempdir().unwrap();
    // An L-shaped block (non-convex), 6 cm tall, as OBJ.
    let pts = [
        (0.0, 0.0),
        (0.05, 0.0),
        (0.05, 0.02),
        (0.02, 0.02),
        (0.02, 0.05),
        (0.0, 0.05),
    ];
    let mut obj = String::new();
    for z in [0.0, 0.06] {
        for (x, y) in pts {
            obj.push_str(&format!("v {x} {y} {z}\n"));
        }
    }
    // Caps as a fan from the concave corner's opposite vertex (0,0) and side quads.
    for i in 1..5 {
        obj.push_str(&format!("f 1 {} {}\n", i + 2, i + 1));
        obj.push_str(&format!("f 7 {} {}\n", i + 7, i + 8));
    }
    for i in 0..6 {
        let (a, b) = (i + 1, (i + 1) % 6 + 1);
        obj.push_str(&format!("f {a} {b} {}\nf {a} {} {}\n", b + 6, b + 6, a + 6));
    }
    let path = dir.path().join("ell.obj");
    std::fs::write(&path, obj).unwrap();
    let o = grasplab(&[
        "run",
        "--object",
        path.to_str().unwrap(),
        "--mass",
        "0.2",
        "--trials",
        "2",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(doc["object"], "ell");
    assert_eq!(doc["trials"].as_array().unwrap().len(), 2);
}

#[test]
fn quality_command_reads_a_contacts_file() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("six.json");
    // Six contacts on the axes of a 5 cm sphere: epsilon 1/sqrt(6) with mu 0.5 and 8 edges.
    std::fs::write(
        &file,
        r#"{"center": [0,0,0], "max_radius": 0.05, "friction": 0.5, "contacts": [
            {"position": [0.05,0,0], "normal": [-1,0,0]}, {"position": [-0.05,0,0], "normal": [1,0,0]},
            {"position": [0,0.05,0], "normal": [0,-1,0]}, {"position": [0,-0.05,0], "normal": [0,1,0]},
            {"position": [0,0,0.05], "normal": [0,0,-1]}, {"position": [0,0,-0.05], "normal": [0,0,1]}]}"#,
    )
    .unwrap();
    let o = grasplab(&["quality", "--contacts", file.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!((v["epsilon"].as_f64().unwrap() - 1.0 / 6f64.sqrt()).abs() < 1e-9);
    assert_eq!(v["force_closure"], true);
    // The volume needs the full hull: only with --volume, as `run` does.
    assert!(v["volume"].is_null(), "{v}");
    let o = grasplab(&["quality", "--contacts", file.to_str().unwrap(), "--json", "--volume"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["volume"].as_f64().unwrap() > 0.0, "{v}");
    let o = grasplab(&["quality", "--contacts", file.to_str().unwrap()]);
    assert!(stdout(&o).contains("force closure"));
    assert!(stdout(&o).contains("volume not computed"), "{}", stdout(&o));
    // A bad field is named.
    std::fs::write(&file, r#"{"center": [0,0,0], "max_radius": -1, "contacts": []}"#).unwrap();
    let o = grasplab(&["quality", "--contacts", file.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("max_radius"), "{}", stderr(&o));
}

#[test]
fn trial_json_carries_grasp_quality() {
    let o = grasplab(&["run", "--trials", "3", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for t in doc["trials"].as_array().unwrap() {
        let q = &t["quality"];
        assert!(q["epsilon"].as_f64().unwrap() >= 0.0);
        assert!(q["force_closure"].is_boolean() && q["reason"].is_string());
    }
    let s = &doc["summary"];
    assert!(s["epsilon_positive_fraction"].as_f64().unwrap() >= s["epsilon_above_0_1_fraction"].as_f64().unwrap());
}

#[test]
fn record_and_tactile_write_numpy_files_and_print_heatmaps() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("rec");
    let o = grasplab(&["run", "--trials", "2", "--record", rec.to_str().unwrap(), "--tactile"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("f1_tip (8 x 3)") && stdout(&o).contains('█'),
        "{}",
        stdout(&o)
    );
    let trial = rec.join("trial_0000");
    let meta: serde_json::Value = serde_json::from_slice(&std::fs::read(trial.join("meta.json")).unwrap()).unwrap();
    let steps = meta["steps"].as_u64().unwrap() as usize;
    let taxels = std::fs::read(trial.join("taxels.npy")).unwrap();
    let header_len = u16::from_le_bytes([taxels[8], taxels[9]]) as usize;
    let header = std::str::from_utf8(&taxels[10..10 + header_len]).unwrap();
    assert!(header.contains(&format!("'shape': ({steps}, 96)")), "{header}");
    assert_eq!(taxels.len(), 10 + header_len + steps * 96 * 4);
    let moments = std::fs::read_to_string(trial.join("moments.csv")).unwrap();
    assert_eq!(moments.lines().count(), steps + 1, "one row per control step");
    assert!(rec.join("trials.csv").is_file());
}

#[test]
fn invalid_pregrasps_are_counted_apart_and_write_no_trial_files() {
    let dir = tempfile::tempdir().unwrap();
    let (out, rec) = (dir.path().join("out"), dir.path().join("rec"));
    let o = grasplab(&[
        "run",
        "--object",
        "vase-l",
        "--family",
        "side",
        "--trials",
        "2",
        "--json",
        "--out",
        out.to_str().unwrap(),
        "--record",
        rec.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let s = &doc["summary"];
    assert_eq!(s["outcomes"]["invalid_pregrasp"], 2);
    assert_eq!(s["outcomes"]["diverged"], 0);
    assert_eq!(s["valid_trials"], 0);
    assert_eq!(s["held_fraction"], 0.0);
    for t in doc["trials"].as_array().unwrap() {
        assert_eq!(t["outcome"], "invalid_pregrasp");
        assert!(t["reason"].as_str().unwrap().contains("inside object 'vase-l'"), "{t}");
        assert!(t["quality"].is_null());
    }
    let csv = std::fs::read_to_string(out.join("trials.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3, "both trials listed");
    assert!(
        !out.join("trial_0000_steps.csv").exists(),
        "no steps for a trial never simulated"
    );
    assert!(!rec.join("trial_0000").exists(), "no tactile recording of a non-grasp");
    // The table says it too.
    let o = grasplab(&["run", "--object", "vase-l", "--family", "side", "--trials", "2"]);
    let text = stdout(&o);
    assert!(
        text.contains("valid pre-grasps") && text.contains("invalid_pregrasp"),
        "{text}"
    );
}

#[test]
fn step_files_carry_the_palm_frame_and_the_attempt() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("res");
    let o = grasplab(&["run", "--trials", "1", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let steps = std::fs::read_to_string(out.join("trial_0000_steps.csv")).unwrap();
    let header: Vec<&str> = steps.lines().next().unwrap().split(',').collect();
    assert_eq!(&header[..3], &["time", "phase", "attempt"]);
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("no {name}"))
    };
    assert!(!header.iter().any(|h| h.starts_with("wrist")));
    // A top grasp: the palm rises by the lift height.
    let rows: Vec<Vec<f64>> = steps
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap_or(f64::NAN)).collect())
        .collect();
    let z = col("palm_z");
    let lowest = rows.iter().map(|r| r[z]).fold(f64::MAX, f64::min);
    let rise = rows.last().unwrap()[z] - lowest;
    assert!(
        (rise - 0.1).abs() < 1e-3,
        "palm rose {rise} m from the end of the approach"
    );
    // Its z axis is the approach: straight down.
    let r = &rows[0];
    let (x, y, zq, w) = (
        r[col("palm_qx")],
        r[col("palm_qy")],
        r[col("palm_qz")],
        r[col("palm_qw")],
    );
    let axis_z = [
        2.0 * (x * zq + w * y),
        2.0 * (y * zq - w * x),
        1.0 - 2.0 * (x * x + y * y),
    ];
    assert!(axis_z[2] < -0.999, "palm z axis {axis_z:?}");
    assert!(rows.iter().all(|r| r[col("attempt")] == 0.0));
}
