//! The viewer end to end (feature `viewer`): `grasplab view` under a virtual display (Xvfb)
//! with scripted input tunes the scene, reruns the trial, saves the scene and a screenshot and
//! exits cleanly; the saved scene run headless gives the trial the viewer showed; without a
//! display the viewer says so and exits 1.
//! Without `xvfb-run` the display tests fail when `CI` is set and otherwise skip, saying what
//! to install.
#![cfg(feature = "viewer")]

mod common;

use std::path::Path;
use std::process::Command;

fn grasplab() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_grasplab"));
    c.env("XDG_RUNTIME_DIR", std::env::temp_dir());
    c
}

/// `xvfb-run` with a screen big enough for the window, or why the test cannot run.
fn xvfb() -> Option<Command> {
    let found = Command::new("xvfb-run").arg("--help").output().is_ok();
    if !found {
        let why = "xvfb-run is not installed (Debian: apt-get install xvfb xauth)";
        assert!(std::env::var_os("CI").is_none(), "{why}; CI must run the viewer");
        eprintln!("skipped: {why}");
        return None;
    }
    let mut c = Command::new("xvfb-run");
    c.args(["-a", "-s", "-screen 0 1280x800x24", env!("CARGO_BIN_EXE_grasplab")]);
    c.env("XDG_RUNTIME_DIR", std::env::temp_dir());
    Some(c)
}

fn run_json(scene: &Path) -> serde_json::Value {
    let out = grasplab()
        .args(["run", "--json"])
        .arg(scene)
        .output()
        .expect("grasplab runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).expect("run --json prints JSON");
    doc["trials"][1].clone()
}

#[test]
fn without_a_display_the_viewer_says_so_and_exits_1() {
    let out = grasplab()
        .args(["view", "--frames", "1"])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("no display") && err.contains("xvfb-run"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    // A display that is not there: the same, no panic.
    let out = grasplab()
        .args(["view", "--frames", "1"])
        .env("DISPLAY", ":4711")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("no display") && !err.contains("panicked"), "{err}");
}

#[test]
fn a_scripted_session_tunes_reruns_and_saves_a_scene_that_run_reproduces() {
    let Some(mut view) = xvfb() else { return };
    let dir = tempfile::tempdir().unwrap();
    let saved = dir.path().join("tuned.toml");
    let shot = dir.path().join("last.png");
    let report = dir.path().join("report.json");
    let script = dir.path().join("script.txt");
    std::fs::write(
        &script,
        format!(
            "0 speed 4\n\
             10 orbit 25 10\n\
             12 zoom 1.5\n\
             20 set physics.hand_friction 0.6\n\
             20 set hand.close_torque 1.6\n\
             20 set controller.hold_time 0.2\n\
             21 reset\n\
             150 save-scene {}\n",
            saved.display()
        ),
    )
    .unwrap();
    let out = view
        .args(["view", "--trial", "1", "--frames", "160", "--script"])
        .arg(&script)
        .arg("--screenshot")
        .arg(&shot)
        .arg("--report")
        .arg(&report)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("160 frames") && err.contains("the trial ended"), "{err}");

    // The screenshot shows something: many colours, not one flat fill.
    let picture = image::open(&shot).expect("a PNG").to_rgb8();
    assert_eq!(picture.dimensions(), (1280, 800));
    let mut colours: Vec<[u8; 3]> = picture.pixels().map(|p| p.0).collect();
    colours.sort_unstable();
    colours.dedup();
    assert!(colours.len() > 500, "{} colours: a blank window?", colours.len());

    // The saved scene, run headless, gives the trial the viewer showed, number for number.
    let shown: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert!(shown.is_object(), "the trial ended: {shown}");
    let headless = run_json(&saved);
    assert_eq!(shown, headless);
    // ...and the tuning mattered: the default scene's trial 1 is another trial.
    let default_scene = dir.path().join("default.toml");
    std::fs::write(&default_scene, "").unwrap();
    assert_ne!(shown, run_json(&default_scene), "the tuned values changed nothing");
    let text = std::fs::read_to_string(&saved).unwrap();
    assert!(
        text.contains("close_torque = 1.6") && text.contains("hand_friction = 0.6"),
        "{text}"
    );
}

#[test]
fn a_bad_script_is_refused_before_a_window_opens() {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("bad.txt");
    std::fs::write(&script, "0 play\n5 set physics.nothing 1\n").unwrap();
    let out = grasplab()
        .args(["view", "--frames", "5", "--script"])
        .arg(&script)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("bad.txt") && err.contains("line 2") && err.contains("physics.nothing"),
        "{err}"
    );
}

/// The episode mode shows the episode `run --episode` runs, adjustments and all.
#[test]
fn an_episode_in_the_viewer_is_the_episode_run_gives() {
    let Some(mut view) = xvfb() else { return };
    let dir = tempfile::tempdir().unwrap();
    let (db, model) = common::small_database_and_model(dir.path());
    // A scene with its own adjustment settings, which both must read.
    let scene = dir.path().join("adjust.toml");
    std::fs::write(&scene, "[adjust]\nk = 3\nroll_deg = 12.0\ndepth = 0.01\n").unwrap();
    let common = |c: &mut Command| {
        c.arg(&scene)
            .args(["--object", "bottle-l", "--db"])
            .arg(&db)
            .arg("--stability")
            .arg(&model);
    };
    let mut run = grasplab();
    run.args(["run", "--episode", "--method", "experience", "--trials", "6", "--json"]);
    common(&mut run);
    let out = run.output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let without_timing = |e: &serde_json::Value| {
        let mut e = e.clone();
        e.as_object_mut().unwrap().remove("wall_time");
        e.as_object_mut().unwrap().remove("split");
        e
    };
    // An episode that adjusted at least once.
    let (index, expected) = doc["episodes"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
        .find(|(_, e)| e["attempts"].as_array().unwrap().len() > 1)
        .map(|(i, e)| (i, without_timing(e)))
        .expect("one of six blind episodes on the large bottle adjusts");
    let report = dir.path().join("episode.json");
    let script = dir.path().join("fast.txt");
    std::fs::write(&script, "0 speed 10\n").unwrap();
    view.args(["view", "--episode", "experience", "--frames", "200", "--trial"])
        .arg(index.to_string())
        .arg("--script")
        .arg(&script)
        .arg("--report")
        .arg(&report);
    common(&mut view);
    let out = view.output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("ended as an episode"), "{err}");
    let shown: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(without_timing(&shown), expected);
}

#[test]
fn render_without_a_runtime_dir_prints_no_wayland_complaint() {
    // Mesa's Vulkan driver probes Wayland, which complains on stderr when XDG_RUNTIME_DIR is
    // missing; grasplab points a missing one at the temporary folder before anything starts.
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("x.png");
    let out = Command::new(env!("CARGO_BIN_EXE_grasplab"))
        .env_remove("XDG_RUNTIME_DIR")
        .args(["render", "--out"])
        .arg(&png)
        .output()
        .expect("grasplab runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() && std::env::var_os("CI").is_none() && stderr.contains("adapter") {
        eprintln!("skipped: no GPU adapter (Debian: apt-get install mesa-vulkan-drivers libvulkan1): {stderr}");
        return;
    }
    assert!(out.status.success(), "{stderr}");
    assert!(png.exists());
    assert!(!stderr.contains("XDG_RUNTIME_DIR"), "{stderr}");
}
