//! `grasplab profile draft`: profiles drafted from URDFs alone hold the reference cylinder as the
//! hand-written ones do, for the built-in hands and for a four-finger hand written here.

use std::path::{Path, PathBuf};
use std::process::Command;

use grasplab::model::HandModel;
use grasplab::model::builtin::{HANDS, builtin_hand, resolve_object};
use grasplab::model::draft::draft_profile;
use grasplab::model::mesh::SearchPath;
use grasplab::model::profile::ProfileFile;
use grasplab::model::scene::{GraspFamily, ObjectSpec, Scene};
use grasplab::model::urdf::Kinematics;
use grasplab::sim::trial::NoObserver;
use grasplab::sim::{Outcome, TrialSetup, run_trial};

/// Trials per hand and profile.
const TRIALS: usize = 40;

fn drafted(urdf_text: &str, urdf: &Path) -> (String, HandModel) {
    let parse = || Kinematics::parse(urdf_text, urdf, None, &SearchPath::default()).unwrap();
    let text = draft_profile(&parse(), urdf, None).unwrap();
    let file = ProfileFile::parse(&text, Path::new("draft.profile.toml")).unwrap_or_else(|e| panic!("{e}\n{text}"));
    let hand = parse().into_hand(&file, Path::new("draft.profile.toml"), urdf).unwrap();
    (text, hand)
}

/// Share of `TRIALS` top grasps of the 0.3 kg reference cylinder that hold.
fn held_share(hand: &HandModel) -> f64 {
    let mut scene = Scene {
        trials: TRIALS,
        ..Scene::default()
    };
    scene.grasp.family = GraspFamily::Top;
    let objects = vec![resolve_object(&ObjectSpec::default()).unwrap()];
    let setup = TrialSetup {
        scene: &scene,
        hand,
        objects: &objects,
        record: false,
    };
    let held = (0..TRIALS)
        .filter(|&i| run_trial(&setup, i, &mut NoObserver).outcome == Outcome::Held)
        .count();
    held as f64 / TRIALS as f64
}

#[test]
fn drafts_of_the_built_in_hands_hold_within_ten_points_of_their_profiles() {
    for h in HANDS {
        let (text, draft) = drafted(h.urdf, Path::new(h.urdf_path));
        let written = builtin_hand(h.name).unwrap();
        let (a, b) = (held_share(&written), held_share(&draft));
        eprintln!(
            "{}: hand-written profile {:.0} %, draft {:.0} %",
            h.name,
            100.0 * a,
            100.0 * b
        );
        assert!((a - b).abs() <= 0.10, "{}: profile {a}, draft {b}\n{text}", h.name);
        assert!(b > 0.5, "{}: the draft holds {b}\n{text}", h.name);
    }
}

#[test]
fn the_barretts_draft_finds_its_fingers_spread_and_palm() {
    let h = &HANDS[0];
    let (text, hand) = drafted(h.urdf, Path::new(h.urdf_path));
    // Three closing actuators on the proximal joints (the distal ones follow by mimic), the spread
    // a pre-shape, pads on every distal and proximal link and the palm.
    let closing: Vec<&str> = hand
        .actuators
        .iter()
        .filter(|a| a.role == grasplab::model::hand::ActuatorRole::Close)
        .map(|a| a.name.as_str())
        .collect();
    assert_eq!(
        closing,
        ["f1_proximal_joint", "f2_proximal_joint", "f3_proximal_joint"],
        "{text}"
    );
    assert!(text.contains("role = \"preshape\"\njoints = [\"f1_spread\"]"), "{text}");
    assert_eq!(hand.pads.len(), 7, "{text}");
    assert!(text.contains("approach = [0.0000, 0.0000, 1.0000]"), "{text}");
    assert!(text.contains("palm_center = [0.0000, 0.0000, 0.0000]"), "{text}");
    // The fingertip pad faces the inside of the finger, as the hand-written one does.
    assert!(
        text.contains("link = \"f1_distal\"\nxyz = [0.0000, -0.0090, 0.0280]\nnormal = [0.0000, -1.0000, 0.0000]"),
        "{text}"
    );
    // The comments say what was guessed.
    assert!(
        text.contains("# Closes:") && text.contains("follows 'f1_proximal_joint' (URDF mimic)"),
        "{text}"
    );
}

/// A four-finger hand like the Allegro: a palm box, three fingers on one side and a thumb
/// opposite, each a spread joint and three flexion joints (16 joints), box links and sphere
/// tips. The thumb's flexion axes are the fingers' own, so it closes with negative angles.
fn four_finger_urdf() -> String {
    let inertial = |m: f64| {
        format!(
            r#"<inertial><mass value="{m}"/><inertia ixx="2e-5" ixy="0" ixz="0" iyy="2e-5" iyz="0" izz="2e-5"/></inertial>"#
        )
    };
    let mut links = format!(
        r#"<link name="palm">{}<collision><origin xyz="0 0 -0.015"/><geometry><box size="0.1 0.11 0.03"/></geometry></collision></link>"#,
        inertial(0.4)
    );
    let mut joints = String::new();
    let fingers = [
        ("index", 0.03, 0.04, 1.0),
        ("middle", 0.0, 0.04, 1.0),
        ("ring", -0.03, 0.04, 1.0),
        ("thumb", 0.0, -0.045, -1.0),
    ];
    for (name, x, y, sign) in fingers {
        let (lo, hi) = if sign > 0.0 { (0.0, 1.6) } else { (-1.6, 0.0) };
        links += &format!(
            r#"<link name="{name}_base">{}<collision><geometry><box size="0.02 0.02 0.01"/></geometry></collision></link>"#,
            inertial(0.02)
        );
        joints += &format!(
            r#"<joint name="{name}_spread" type="revolute"><parent link="palm"/><child link="{name}_base"/><origin xyz="{x} {y} 0.005"/><axis xyz="0 0 1"/><limit lower="-0.3" upper="0.3" effort="0.5" velocity="2"/></joint>"#
        );
        let mut parent = format!("{name}_base");
        let mut offset = 0.005;
        for (segment, length) in [("proximal", 0.045), ("middle", 0.035), ("distal", 0.03)] {
            let link = format!("{name}_{segment}");
            let tip = if segment == "distal" {
                format!(
                    r#"<collision><origin xyz="0 0 {length}"/><geometry><sphere radius="0.011"/></geometry></collision>"#
                )
            } else {
                String::new()
            };
            links += &format!(
                r#"<link name="{link}">{}<collision><origin xyz="0 0 {}"/><geometry><box size="0.02 0.02 {length}"/></geometry></collision>{tip}</link>"#,
                inertial(0.03),
                length / 2.0
            );
            joints += &format!(
                r#"<joint name="{link}_joint" type="revolute"><parent link="{parent}"/><child link="{link}"/><origin xyz="0 0 {offset}"/><axis xyz="1 0 0"/><limit lower="{lo}" upper="{hi}" effort="0.8" velocity="2"/></joint>"#
            );
            parent = link;
            offset = length;
        }
    }
    format!(r#"<?xml version="1.0"?><robot name="four_finger">{links}{joints}</robot>"#)
}

#[test]
fn a_four_finger_hand_written_here_drafts_and_holds() {
    let text = four_finger_urdf();
    let (profile, hand) = drafted(&text, Path::new("four_finger.urdf"));
    assert_eq!(hand.joints.len(), 16);
    // Twelve flexion joints close (the thumb's with ratio -1), four spreads are pre-shapes.
    assert_eq!(profile.matches("role = \"preshape\"").count(), 4, "{profile}");
    assert_eq!(profile.matches("ratios = [-1.0]").count(), 3, "{profile}");
    assert!(
        profile.contains("name = \"thumb_proximal_joint\"\njoints = [\"thumb_proximal_joint\"]\nratios = [-1.0]"),
        "{profile}"
    );
    let share = held_share(&hand);
    eprintln!(
        "four-finger hand, drafted profile: {:.0} % of top grasps held",
        100.0 * share
    );
    assert!(share >= 0.5, "the drafted four-finger hand holds {share}\n{profile}");
}

/// A hand whose fingers stand along the palm and curl towards its face (+x), as the Allegro's
/// and the LEAP's do: three fingers up the palm, a thumb out of its side turning the same way.
fn wrapping_urdf() -> String {
    wrapping_urdf_with(false)
}

/// [`wrapping_urdf`]; with `twists`, each finger first turns about its own length, as the
/// Allegro's first joints do (a symmetric range, as theirs).
fn wrapping_urdf_with(twists: bool) -> String {
    let inertial = r#"<inertial><mass value="0.03"/><inertia ixx="2e-5" ixy="0" ixz="0" iyy="2e-5" iyz="0" izz="2e-5"/></inertial>"#;
    let mut links = format!(
        r#"<link name="palm">{inertial}<collision><origin xyz="0 0 -0.05"/><geometry><box size="0.02 0.1 0.1"/></geometry></collision></link>"#
    );
    let mut joints = String::new();
    let chains = [
        ("index", "0 -0.03 0", "0 0 0", "0 1 0"),
        ("middle", "0 0 0", "0 0 0", "0 1 0"),
        ("ring", "0 0.03 0", "0 0 0", "0 1 0"),
        // Out of the palm's side along +y (its frame's z); turning about the palm's -z (its
        // frame's y) moves its tip towards +x.
        ("thumb", "0 0.05 -0.07", "-1.5708 0 0", "0 1 0"),
    ];
    for (name, xyz, rpy, axis) in chains {
        let mut parent = "palm".to_string();
        let mut origin = format!(r#"xyz="{xyz}" rpy="{rpy}""#);
        if twists {
            let link = format!("{name}_base");
            links += &format!(
                r#"<link name="{link}">{inertial}<collision><origin xyz="0 0 0.004"/><geometry><box size="0.018 0.018 0.008"/></geometry></collision></link>"#
            );
            joints += &format!(
                r#"<joint name="{link}_twist" type="revolute"><parent link="{parent}"/><child link="{link}"/><origin {origin}/><axis xyz="0 0 1"/><limit lower="-0.47" upper="0.47" effort="1" velocity="2"/></joint>"#
            );
            parent = link;
            origin = r#"xyz="0 0 0.008""#.to_string();
        }
        for segment in ["proximal", "middle", "distal"] {
            let link = format!("{name}_{segment}");
            links += &format!(
                r#"<link name="{link}">{inertial}<collision><origin xyz="0 0 0.02"/><geometry><box size="0.018 0.018 0.04"/></geometry></collision></link>"#
            );
            // The thumb's effort a placeholder, as the Allegro's URDF states 15 N m.
            let effort = if name == "thumb" { 15 } else { 1 };
            joints += &format!(
                r#"<joint name="{link}_joint" type="revolute"><parent link="{parent}"/><child link="{link}"/><origin {origin}/><axis xyz="{axis}"/><limit lower="-0.2" upper="1.6" effort="{effort}" velocity="2"/></joint>"#
            );
            parent = link;
            origin = r#"xyz="0 0 0.04""#.to_string();
        }
    }
    format!(r#"<?xml version="1.0"?><robot name="wrapping">{links}{joints}</robot>"#)
}

/// How many of a hand's actuators close (the others hold a pre-shape).
fn closing_actuators(hand: &HandModel) -> usize {
    hand.actuators
        .iter()
        .filter(|a| a.role == grasplab::model::hand::ActuatorRole::Close)
        .count()
}

#[test]
fn a_hand_whose_fingers_curl_towards_its_palm_approaches_with_the_palm() {
    let (text, hand) = drafted(&wrapping_urdf(), Path::new("wrapping.urdf"));
    assert!(text.contains("# The fingers wrap"), "{text}");
    assert!(text.contains("approach = [1.0000, 0.0000, 0.0000]"), "{text}");
    // Every hinge closes into the larger side of its range: no ratio -1, no pre-shape.
    assert_eq!(closing_actuators(&hand), 12, "{text}");
    assert!(!text.contains("ratios = [-1.0]"), "{text}");
    // A placeholder effort is capped, and the comment says so.
    let torque = |name: &str| hand.actuators.iter().find(|a| a.name == name).map(|a| a.torque);
    assert_eq!(
        (torque("thumb_proximal_joint"), torque("index_proximal_joint")),
        (Some(3.0), Some(1.0))
    );
    assert!(text.contains("15 N m, capped at 3 N m"), "{text}");
    // The built-in hands' fingers oppose each other.
    for h in HANDS {
        let (text, _) = drafted(h.urdf, Path::new(h.urdf_path));
        assert!(text.contains("# The fingers oppose each other"), "{}: {text}", h.name);
    }
}

#[test]
fn a_joint_that_twists_its_finger_about_its_length_is_a_pre_shape_at_rest() {
    let (text, hand) = drafted(&wrapping_urdf_with(true), Path::new("twisting.urdf"));
    assert!(text.contains("# The fingers wrap"), "{text}");
    for finger in ["index", "middle", "ring", "thumb"] {
        let name = format!("{finger}_base_twist");
        let a = hand
            .actuators
            .iter()
            .find(|a| a.name == name)
            .unwrap_or_else(|| panic!("{name}\n{text}"));
        assert_eq!(a.role, grasplab::model::hand::ActuatorRole::Preshape, "{name}\n{text}");
        assert_eq!(a.preshape, 0.0, "{name} held at rest");
    }
    assert_eq!(text.matches("twists the finger about its length").count(), 4, "{text}");
    // The flexions still close, as without the twists.
    assert_eq!(closing_actuators(&hand), 12, "{text}");
}

#[test]
fn a_bare_root_frame_fixed_to_the_palm_drafts_the_same_palm() {
    // Published hands often root their tree at a frame without geometry (the LEAP hand's
    // `base`), the palm fixed below it.
    let plain = four_finger_urdf();
    let framed = plain.replacen(
        "<link name=\"palm\">",
        "<link name=\"base\"/><joint name=\"base_joint\" type=\"fixed\"><parent link=\"base\"/><child link=\"palm\"/></joint><link name=\"palm\">",
        1,
    );
    let (a, _) = drafted(&plain, Path::new("four_finger.urdf"));
    let (b, hand) = drafted(&framed, Path::new("four_finger.urdf"));
    let line = |t: &str, key: &str| t.lines().find(|l| l.starts_with(key)).map(str::to_string);
    for key in ["approach", "palm_center", "roll_axis"] {
        assert_eq!(line(&a, key), line(&b, key), "{key}\n{b}");
    }
    assert!(hand.pads.iter().any(|p| p.name == "palm"), "{b}");
}

fn grasplab(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_grasplab"))
        .args(args)
        .output()
        .expect("the binary runs")
}

#[test]
fn the_command_writes_a_draft_that_run_closes_and_lifts_with() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("profile-draft");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = dir.join("four_finger.urdf");
    std::fs::write(&urdf, four_finger_urdf()).unwrap();
    let out = dir.join("four_finger.draft.toml");
    let (u, o) = (urdf.to_str().unwrap(), out.to_str().unwrap());
    let r = grasplab(&["profile", "draft", u, "--out", o]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(String::from_utf8_lossy(&r.stderr).contains("16 actuators (12 closing, 4 pre-shape)"));
    // An existing file is kept.
    let r = grasplab(&["profile", "draft", u, "--out", o]);
    assert!(!r.status.success() && String::from_utf8_lossy(&r.stderr).contains("--force"));
    let r = grasplab(&["run", "--hand", u, "--profile", o, "--family", "top", "--trials", "10"]);
    let text = String::from_utf8_lossy(&r.stdout);
    assert!(r.status.success(), "{text}{}", String::from_utf8_lossy(&r.stderr));
    let held: usize = text
        .lines()
        .find_map(|l| l.trim().strip_prefix("held ").and_then(|v| v.trim().parse().ok()))
        .unwrap_or(0);
    assert!(held >= 5, "{text}");
    // A URDF without moving joints cannot be drafted, and says why.
    let fixed = dir.join("fixed.urdf");
    std::fs::write(
        &fixed,
        r#"<robot name="brick"><link name="palm"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link></robot>"#,
    )
    .unwrap();
    let r = grasplab(&["profile", "draft", fixed.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && err.contains("fixed.urdf") && err.contains("no moving joint"),
        "{err}"
    );
}
