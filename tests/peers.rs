//! The side-by-side physics bench against MuJoCo (`bench physics --mujoco`) end to end, with the
//! real `mujoco` package, and the guard on simulation changes (`bench accuracy`).
//!
//! The MuJoCo test needs a Python with `mujoco`: `$GRASPLAB_MUJOCO_PYTHON` (`.ci/run` makes a
//! venv with it), else `python3` when it has the package; without one it says so and skips.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn grasplab(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_grasplab"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn tmp(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// A Python that imports mujoco, or None.
fn mujoco_python() -> Option<String> {
    let candidates = std::env::var("GRASPLAB_MUJOCO_PYTHON")
        .into_iter()
        .chain(["python3".to_string()]);
    for python in candidates {
        let ok = Command::new(&python)
            .args(["-c", "import mujoco, numpy"])
            .output()
            .is_ok_and(|o| o.status.success());
        if ok {
            return Some(python);
        }
    }
    None
}

#[test]
fn mujoco_runs_the_same_trials_side_by_side() {
    let Some(python) = mujoco_python() else {
        if std::env::var_os("GRASPLAB_MUJOCO_PYTHON").is_some() {
            panic!("$GRASPLAB_MUJOCO_PYTHON is set but cannot import mujoco");
        }
        eprintln!("SKIPPED: no Python with mujoco (pip install mujoco, or set GRASPLAB_MUJOCO_PYTHON)");
        return;
    };
    let dir = tmp("mujoco-side-by-side");
    let d = dir.to_str().unwrap();
    let out = grasplab(&[
        "bench", "physics", "--mujoco", "--trials", "3", "--rounds", "2", "--python", &python, "--out", d,
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}\n{}", String::from_utf8_lossy(&out.stderr));
    // Both engines hold the reference cylinder in every trial, plain and with touch.
    for row in [
        "GraspLab (Rapier)",
        "MuJoCo ",
        "GraspLab + skin (96 taxels)",
        "MuJoCo + 96 touch sensors",
    ] {
        let line = text
            .lines()
            .find(|l| l.starts_with(row))
            .unwrap_or_else(|| panic!("no row '{row}':\n{text}"));
        assert!(line.contains(" 3/3 "), "{line}");
    }
    assert!(text.contains("ratio GraspLab / MuJoCo"), "{text}");
    // MuJoCo's side: what its script measured, per round and trial, and a grip force like ours
    // (both near 35-40 N on this grasp: the motors' torque limit sets it).
    for round in 0..2 {
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join(format!("mujoco-{round}.json"))).unwrap()).unwrap();
        for t in v["plain"].as_array().unwrap() {
            assert_eq!(t["steps"], 600);
            let rise = t["rise"].as_f64().unwrap();
            assert!((0.09..0.12).contains(&rise), "{t}");
            let grip = t["grip_force"].as_f64().unwrap();
            assert!((20.0..60.0).contains(&grip), "{t}");
        }
        assert_eq!(v["touch"][0]["sensors"], 96);
    }
    let ours: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("grasplab.json")).unwrap()).unwrap();
    assert_eq!(ours["rounds"].as_array().unwrap().len(), 2);
}

#[test]
fn a_python_without_mujoco_is_named_with_the_install_step() {
    // The real interpreter with its site-packages shut off: neither numpy nor mujoco imports.
    let dir = tmp("mujoco-missing");
    std::fs::create_dir_all(&dir).unwrap();
    let python = dir.join("bare-python");
    std::fs::write(&python, "#!/bin/sh\nexec python3 -I -S \"$@\"\n").unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&python, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    if Command::new("python3").arg("--version").output().is_err() {
        eprintln!("SKIPPED: no python3 on this machine");
        return;
    }
    let out = grasplab(&[
        "bench",
        "physics",
        "--mujoco",
        "--trials",
        "1",
        "--rounds",
        "1",
        "--python",
        python.to_str().unwrap(),
        "--out",
        dir.join("out").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("has no mujoco package: pip install mujoco"), "{err}");
    let out = grasplab(&[
        "bench",
        "physics",
        "--mujoco",
        "--python",
        "/nonexistent/python",
        "--trials",
        "1",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("cannot run '/nonexistent/python'"),
        "{err}"
    );
}

#[test]
fn the_accuracy_guard_passes_itself_and_fails_a_changed_simulation() {
    let dir = tmp("accuracy");
    let d = dir.to_str().unwrap();
    let out = grasplab(&["bench", "accuracy", "--quiet", "--out", d]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let saved = dir.join("accuracy.json");
    // The same binary against itself: every trial the same.
    let out = grasplab(&["bench", "accuracy", "--quiet", "--baseline", saved.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert_eq!(text.matches("100.0%").count(), 7, "six scenes and the labels: {text}");
    assert!(text.contains("stability labels") && text.contains("(0 of "), "{text}");
    // A baseline in which every tilted Barrett grasp held: against it, this binary has lost
    // each of its drops, as a change that broke those grasps would.
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&saved).unwrap()).unwrap();
    let tilted = v["scenes"]
        .as_array_mut()
        .unwrap()
        .iter_mut()
        .find(|s| s["name"] == "barrett/tilted_top")
        .unwrap();
    let lost = tilted["outcomes"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|o| *o != "held")
        .count();
    assert!(
        lost >= 6,
        "too few drops on barrett/tilted_top to test the guard: {lost}"
    );
    for o in tilted["outcomes"].as_array_mut().unwrap() {
        *o = serde_json::json!("held");
    }
    // And a tenth of the stability labels flipped: beyond the label noise.
    let labels = v["labels"]["labels"].as_array_mut().unwrap();
    let mut flipped = 0;
    for l in labels.iter_mut().filter(|l| l.is_boolean()).step_by(10) {
        *l = serde_json::json!(!l.as_bool().unwrap());
        flipped += 1;
    }
    assert!(flipped >= 20, "too few labelled candidates: {flipped}");
    let changed = dir.join("changed.json");
    std::fs::write(&changed, v.to_string()).unwrap();
    let out = grasplab(&["bench", "accuracy", "--quiet", "--baseline", changed.to_str().unwrap()]);
    let (text, err) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(!out.status.success(), "{text}");
    assert!(
        text.contains("CHANGED") && err.contains("barrett/tilted_top") && err.contains("the stability labels"),
        "{text}\n{err}"
    );
}
