//! `grasplab bench physics --mujoco`: the reference trials side by side with MuJoCo in one
//! sitting. GraspLab runs each trial (plain, then with its skin), then writes the scene as it ran
//! it (the hand's URDF, the object, the support, the drives, the taxels and every trial's palm
//! pose) for `benches/mujoco_physics.py`, which rebuilds the same trials with MuJoCo's own URDF
//! importer and times them; the table puts both side by side.

use std::path::Path;
use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rapier3d::math::{Pose, Rotation};
use serde_json::{Value, json};

use crate::model::hand::ActuatorRole;
use crate::model::scene::{Scene, SupportKind};
use crate::model::{HandModel, ObjectModel};
use crate::sim::script::plan_start;
use crate::sim::trial::{NoObserver, TrialSetup, object_poses};
use crate::sim::world::preshape_locks;
use crate::sim::{Flow, Outcome, StepObserver, StepView, run_trial, trial_seed};
use crate::tactile::{SkinLayout, TactileSensor};

/// The script MuJoCo's side runs, as `benches/mujoco_physics.py` holds it.
pub const MUJOCO_SCRIPT: &str = include_str!("../../benches/mujoco_physics.py");

/// The exit status of the script when `mujoco` cannot be imported.
const MISSING_MUJOCO: i32 = 3;

/// Half thickness of a touch site across its pad, m: MuJoCo counts a contact inside the box.
const SITE_HALF_THICKNESS: f32 = 0.002;

/// An observer that clocks the stepping: the time of the first and the last step it sees.
struct Clocked<'a> {
    inner: &'a mut dyn StepObserver,
    first: Option<Instant>,
    last: Option<Instant>,
    steps: usize,
}

impl<'a> Clocked<'a> {
    fn new(inner: &'a mut dyn StepObserver) -> Self {
        Clocked {
            inner,
            first: None,
            last: None,
            steps: 0,
        }
    }

    /// Seconds per step between the first step's end and the last's (one step fewer than seen).
    fn seconds_per_step(&self) -> f64 {
        match (self.first, self.last) {
            (Some(a), Some(b)) if self.steps > 1 => (b - a).as_secs_f64() / (self.steps - 1) as f64,
            _ => f64::NAN,
        }
    }
}

impl StepObserver for Clocked<'_> {
    fn observe(&mut self, view: &StepView) -> Flow {
        let flow = self.inner.observe(view);
        let now = Instant::now();
        self.first.get_or_insert(now);
        self.last = Some(now);
        self.steps += 1;
        flow
    }
}

/// One side's figures for one trial.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct TrialTiming {
    /// Steps simulated.
    pub steps: usize,
    /// Seconds per step of the stepping loop.
    pub step_s: f64,
    /// Seconds of the whole trial: building the world and stepping.
    pub whole_s: f64,
    /// Whether the object was held.
    pub held: bool,
    /// Total normal force on the object at the end of closing, N.
    pub grip_force: f64,
}

/// `[x, y, z, w, qx, qy, qz]`: a pose as MuJoCo writes it (scalar-first quaternion).
fn pose_array(p: Pose) -> [f32; 7] {
    let (t, q) = (p.translation, p.rotation);
    [t.x, t.y, t.z, q.w, q.x, q.y, q.z]
}

/// The object as the script builds it: one primitive, its pose in the lab with MuJoCo's axis
/// convention (a cylinder along its z, where Rapier's runs along y).
fn object_json(object: &ObjectModel, x_wo: Pose, friction: f32) -> Result<Value, String> {
    let [part] = object.parts.as_slice() else {
        return Err(format!(
            "object '{}' has {} convex pieces; the MuJoCo side builds one primitive (cylinder, box, sphere)",
            object.name,
            object.parts.len()
        ));
    };
    let pose = x_wo * part.pose;
    let mass = object.mass_properties.mass();
    let shape = &part.shape;
    let value = if let Some(c) = shape.as_cylinder() {
        let y_to_z = Pose::from_rotation(Rotation::from_rotation_x(-std::f32::consts::FRAC_PI_2));
        json!({"shape": "cylinder", "radius": c.radius, "height": 2.0 * c.half_height,
               "pose": pose_array(pose * y_to_z), "mass": mass, "friction": friction})
    } else if let Some(b) = shape.as_cuboid() {
        let h = b.half_extents;
        json!({"shape": "box", "half_extents": [h.x, h.y, h.z], "pose": pose_array(pose), "mass": mass,
               "friction": friction})
    } else if let Some(s) = shape.as_ball() {
        json!({"shape": "sphere", "radius": s.radius, "pose": pose_array(pose), "mass": mass, "friction": friction})
    } else {
        return Err(format!(
            "object '{}' is not a cylinder, box or sphere; the MuJoCo side builds only those",
            object.name
        ));
    };
    Ok(value)
}

/// Every taxel as a MuJoCo site: its link (URDF name), centre and orientation in the link frame,
/// half extents (along the row, across it, through the pad).
fn pads_json(hand: &HandModel) -> Value {
    let layout = SkinLayout::new(hand);
    let pads: Vec<Value> = layout
        .pads
        .iter()
        .zip(&hand.pads)
        .map(|(pad, model)| {
            let link = &hand.links[model.link];
            let x_lp = link.x_bl.inverse() * pad.x_bp;
            let width = model.taxel_size[1];
            let taxels: Vec<Value> = pad
                .taxels
                .iter()
                .map(|t| {
                    let p = x_lp * t.center;
                    let q = x_lp.rotation;
                    json!({"pos": [p.x, p.y, p.z], "quat": [q.w, q.x, q.y, q.z],
                           "half": [t.area / width / 2.0, width / 2.0, SITE_HALF_THICKNESS]})
                })
                .collect();
            json!({"name": pad.name, "link": link.name, "taxels": taxels})
        })
        .collect();
    Value::Array(pads)
}

/// The scene file of `benches/mujoco_physics.py`: everything it needs to rebuild `trials` of
/// `scene` as GraspLab ran them, with the hand's URDF at `urdf`.
pub fn scene_json(
    scene: &Scene,
    hand: &HandModel,
    objects: &[ObjectModel],
    urdf: &Path,
    trials: usize,
) -> Result<Value, String> {
    if scene.objects.len() != 1 {
        return Err("the MuJoCo side builds scenes of one object".into());
    }
    if scene.support.kind == SupportKind::Basket {
        return Err("the MuJoCo side builds a ground or a table top, not a basket".into());
    }
    let root_link = hand
        .links
        .iter()
        .find(|l| l.body == 0)
        .ok_or("the hand has no root link")?;
    let setup = TrialSetup {
        scene,
        hand,
        objects,
        record: false,
    };
    let mut rows = Vec::new();
    for i in 0..trials {
        let mut rng = ChaCha8Rng::seed_from_u64(trial_seed(scene.seed, i));
        let start = plan_start(&setup, &mut rng).map_err(|r| format!("trial {i}: {}", r.reason))?;
        let locks = preshape_locks(hand, &start.pregrasp.preshape, scene.physics.lock_preshape);
        // The root body's frame in the lab, then its first link's (the URDF's root link).
        let x_w_root = start.x_w_palm * hand.x_b_palm.inverse() * root_link.x_bl;
        let locks: serde_json::Map<String, Value> = locks
            .iter()
            .enumerate()
            .filter_map(|(j, l)| l.map(|v| (hand.joints[j].name.clone(), json!(v))))
            .collect();
        rows.push(json!({"index": i, "root_pose": pose_array(x_w_root), "locks": locks}));
    }
    let mut drives = Vec::new();
    for a in hand.actuators.iter().filter(|a| a.role == ActuatorRole::Close) {
        for &(j, ratio) in &a.joints {
            let (speed, limit) = (a.speed * ratio, a.torque * ratio.abs());
            let gain = crate::sim::world::CLOSE_GAIN * limit / speed.abs().max(1e-6);
            drives.push(json!({"joint": hand.joints[j].name, "speed": speed, "torque": limit, "gain": gain}));
        }
    }
    // Rapier combines two surfaces' friction by their mean; MuJoCo takes the larger. Surfaces
    // whose larger value is GraspLab's mean for the two pairs that matter: hand-object and
    // object-support.
    let target = &objects[0];
    let hand_object = (scene.physics.hand_friction + target.friction) / 2.0;
    let object_support = (target.friction + scene.support.friction) / 2.0;
    let c = &scene.controller;
    let steps = |t: f32| (t / scene.physics.dt).round() as usize;
    Ok(json!({
        "urdf": urdf.to_string_lossy(),
        "root_link": root_link.name,
        "hand_links": hand.links.iter().map(|l| l.name.clone()).collect::<Vec<_>>(),
        "dt": scene.physics.dt,
        "gravity": scene.physics.gravity,
        "friction": {"hand": hand_object, "object": hand_object.min(object_support), "support": object_support},
        "support": {"height": scene.support.height},
        "object": object_json(target, object_poses(scene)[0], target.friction)?,
        "drives": drives,
        "schedule": {"close_steps": steps(c.close_time), "lift_steps": steps(c.lift_time),
                     "hold_steps": steps(c.hold_time), "lift_height": c.lift_height,
                     "held_fraction": c.held_fraction},
        "pads": pads_json(hand),
        "trials": rows,
    }))
}

/// GraspLab's side: each trial plain and with the skin (one warm-up first), clocked.
pub fn our_timings(scene: &Scene, hand: &HandModel, objects: &[ObjectModel], trials: usize) -> Round {
    let setup = TrialSetup {
        scene,
        hand,
        objects,
        record: false,
    };
    let layout = SkinLayout::new(hand);
    let _ = run_trial(&setup, 0, &mut NoObserver);
    let timed = |i: usize, inner: &mut dyn StepObserver| {
        let mut clock = Clocked::new(inner);
        let t = Instant::now();
        let r = run_trial(&setup, i, &mut clock);
        TrialTiming {
            steps: r.steps,
            step_s: clock.seconds_per_step(),
            whole_s: t.elapsed().as_secs_f64(),
            held: r.outcome == Outcome::Held,
            grip_force: f64::from(r.grip_force),
        }
    };
    let (mut plain, mut skin) = (Vec::new(), Vec::new());
    for i in 0..trials {
        plain.push(timed(i, &mut NoObserver));
        let mut sensor = TactileSensor::new(hand, &layout, scene.target, 0, false);
        skin.push(timed(i, &mut sensor));
    }
    Round { plain, touch: skin }
}

/// MuJoCo's side as the script wrote it: its version, and each trial plain and with touch
/// sensors (and the sensor count).
pub fn read_mujoco(text: &str) -> Result<(String, Vec<TrialTiming>, Vec<TrialTiming>, usize), String> {
    let v: Value = serde_json::from_str(text).map_err(|e| format!("mujoco.json: {e}"))?;
    let side = |key: &str| -> Result<Vec<TrialTiming>, String> {
        v[key]
            .as_array()
            .ok_or(format!("mujoco.json: no '{key}' list"))?
            .iter()
            .map(|t| {
                let f = |k: &str| t[k].as_f64().ok_or(format!("mujoco.json: {key}: no number '{k}'"));
                let steps = f("steps")? as usize;
                Ok(TrialTiming {
                    steps,
                    step_s: f("step_s")? / steps.max(1) as f64,
                    whole_s: f("step_s")? + f("build_s")?,
                    held: t["held"].as_bool().unwrap_or(false),
                    grip_force: f("grip_force")?,
                })
            })
            .collect()
    };
    let sensors = v["touch"][0]["sensors"].as_u64().unwrap_or(0) as usize;
    let version = v["mujoco"].as_str().unwrap_or("?").to_string();
    Ok((version, side("plain")?, side("touch")?, sensors))
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() { f64::NAN } else { v[v.len() / 2] }
}

/// One side's trials in one round: plain, and with touch (GraspLab's skin, MuJoCo's sensors).
#[derive(Clone, Debug, serde::Serialize)]
pub struct Round {
    /// Physics alone.
    pub plain: Vec<TrialTiming>,
    /// With the touch readings every step.
    pub touch: Vec<TrialTiming>,
}

/// The median over rounds of each round's median over trials of `f`.
fn over_rounds(rounds: &[&[TrialTiming]], f: impl Fn(&TrialTiming) -> f64) -> f64 {
    median(rounds.iter().map(|r| median(r.iter().map(&f).collect())).collect())
}

/// One row of the table: steps per second of the stepping, microseconds per step, ms per whole
/// trial (medians over trials, then over rounds), held count, mean grip force at the end of
/// closing (the first round's: the simulation is the same in every round). Returns s per step.
fn row(out: &mut String, name: &str, rounds: &[&[TrialTiming]]) -> f64 {
    let per_step = over_rounds(rounds, |t| t.step_s);
    let whole = over_rounds(rounds, |t| t.whole_s);
    let first = rounds.first().copied().unwrap_or(&[]);
    let held = first.iter().filter(|t| t.held).count();
    let grip = first.iter().map(|t| t.grip_force).sum::<f64>() / first.len().max(1) as f64;
    outln!(
        out,
        "{name:<34} {:>9.0} {:>8.1} {:>9.2} {:>6}/{:<3} {:>8.1}",
        1.0 / per_step,
        per_step * 1e6,
        whole * 1e3,
        held,
        first.len(),
        grip
    );
    per_step
}

/// Each round's ratio of steps per second, GraspLab over MuJoCo, of `pick`'s trials.
fn round_ratios(ours: &[Round], mujoco: &[Round], pick: impl Fn(&Round) -> &[TrialTiming]) -> Vec<f64> {
    ours.iter()
        .zip(mujoco)
        .map(|(o, m)| {
            median(pick(m).iter().map(|t| t.step_s).collect()) / median(pick(o).iter().map(|t| t.step_s).collect())
        })
        .collect()
}

/// The side-by-side table from both sides' rounds (run alternately, so a change in the machine's
/// load falls on both).
pub fn side_by_side_table(scene: &Scene, hand: &HandModel, ours: &[Round], mujoco: (&str, &[Round], usize)) -> String {
    let mut out = String::new();
    let (version, mj, sensors) = mujoco;
    let trials = ours.first().map_or(0, |r| r.plain.len());
    let steps = ours.first().and_then(|r| r.plain.first()).map_or(0, |t| t.steps);
    let taxels = SkinLayout::new(hand).taxel_count;
    outln!(
        out,
        "side by side, one thread each, the same {trials} trials ({} on '{}', {steps} steps at 1/{:.0} s: close, lift, hold), {} rounds taken in turn",
        hand.name,
        scene.objects[0].name,
        1.0 / scene.physics.dt,
        ours.len()
    );
    outln!(
        out,
        "{:<34} {:>9} {:>8} {:>9} {:>10} {:>8}",
        "",
        "steps/s",
        "us/step",
        "ms/trial",
        "held",
        "grip N"
    );
    fn plain(r: &[Round]) -> Vec<&[TrialTiming]> {
        r.iter().map(|r| r.plain.as_slice()).collect()
    }
    fn touch(r: &[Round]) -> Vec<&[TrialTiming]> {
        r.iter().map(|r| r.touch.as_slice()).collect()
    }
    let ours_plain = row(&mut out, "GraspLab (Rapier)", &plain(ours));
    let mj_plain = row(&mut out, &format!("MuJoCo {version}"), &plain(mj));
    let ours_skin = row(&mut out, &format!("GraspLab + skin ({taxels} taxels)"), &touch(ours));
    let mj_touch = row(&mut out, &format!("MuJoCo + {sensors} touch sensors"), &touch(mj));
    let list = |v: Vec<f64>| v.iter().map(|r| format!("{r:.2}")).collect::<Vec<_>>().join(", ");
    outln!(
        out,
        "ratio GraspLab / MuJoCo, steps per second: physics {:.2} (rounds: {}); with touch {:.2} (rounds: {})",
        mj_plain / ours_plain,
        list(round_ratios(ours, mj, |r| &r.plain)),
        mj_touch / ours_skin,
        list(round_ratios(ours, mj, |r| &r.touch))
    );
    outln!(
        out,
        "touch readings: GraspLab's skin {:.1} us a step, MuJoCo's touch sensors {:.1} us",
        (ours_skin - ours_plain) * 1e6,
        (mj_touch - mj_plain) * 1e6
    );
    outln!(
        out,
        "steps/s and us/step: the stepping loop alone; ms/trial: building the world and stepping (medians over trials, then rounds); grip: total normal force on the object at the end of closing (mean)"
    );
    out
}

/// Run both sides in one sitting, `rounds` times in turn: our trials, then the script on the
/// scene file in `dir` with `python`. The hand's URDF text is written beside it.
#[allow(clippy::too_many_arguments)]
pub fn mujoco_report(
    scene: &Scene,
    hand: &HandModel,
    urdf_text: &str,
    objects: &[ObjectModel],
    trials: usize,
    rounds: usize,
    dir: &Path,
    python: &str,
) -> Result<String, String> {
    let io = |what: &Path, e: std::io::Error| format!("{}: {e}", what.display());
    std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    let urdf = dir.join("hand.urdf");
    std::fs::write(&urdf, urdf_text).map_err(|e| io(&urdf, e))?;
    let scene_file = dir.join("scene.json");
    let value = scene_json(scene, hand, objects, Path::new("hand.urdf"), trials)?;
    let text = serde_json::to_string_pretty(&value).map_err(|e| e.to_string())?;
    std::fs::write(&scene_file, text).map_err(|e| io(&scene_file, e))?;
    let script = dir.join("mujoco_physics.py");
    std::fs::write(&script, MUJOCO_SCRIPT).map_err(|e| io(&script, e))?;

    let (mut ours, mut mj, mut version, mut sensors) = (Vec::new(), Vec::new(), String::new(), 0);
    for round in 0..rounds.max(1) {
        ours.push(our_timings(scene, hand, objects, trials));
        let result = format!("mujoco-{round}.json");
        let status = std::process::Command::new(python)
            .current_dir(dir)
            .arg("mujoco_physics.py")
            .arg("scene.json")
            .arg(&result)
            .status()
            .map_err(|e| format!("cannot run '{python}': {e} (give a Python with --python)"))?;
        match status.code() {
            Some(0) => {}
            Some(MISSING_MUJOCO) => {
                return Err(format!(
                    "'{python}' has no mujoco package: pip install mujoco (in a venv: --python VENV/bin/python)"
                ));
            }
            _ => return Err(format!("{} failed ({status})", script.display())),
        }
        let path = dir.join(&result);
        let text = std::fs::read_to_string(&path).map_err(|e| io(&path, e))?;
        let (v, plain, touch, n) = read_mujoco(&text)?;
        (version, sensors) = (v, n);
        mj.push(Round { plain, touch });
    }
    let ours_file = dir.join("grasplab.json");
    let text = serde_json::to_string(&json!({"version": env!("CARGO_PKG_VERSION"), "rounds": ours}))
        .map_err(|e| e.to_string())?;
    std::fs::write(&ours_file, text).map_err(|e| io(&ours_file, e))?;
    let mut out = side_by_side_table(scene, hand, &ours, (&version, &mj, sensors));
    outln!(
        out,
        "files: {} (scene.json, hand.urdf, mujoco_physics.py; per trial and round: grasplab.json, mujoco-R.json)",
        dir.display()
    );
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::physics::reference_scene;
    use crate::model::builtin;
    use rapier3d::math::Vector;

    #[test]
    fn the_scene_file_is_the_trial_as_grasplab_runs_it() {
        let scene = reference_scene();
        let (hand, objects) = builtin::resolve_scene(&scene).unwrap();
        let v = scene_json(&scene, &hand, &objects, Path::new("hand.urdf"), 3).unwrap();
        assert_eq!(v["root_link"], "palm");
        assert_eq!(v["trials"].as_array().unwrap().len(), 3);
        // The Barrett's spread is locked in both of its joints (the second by mimic).
        let locks = v["trials"][0]["locks"].as_object().unwrap();
        assert!(
            locks.contains_key("f1_spread") && locks.contains_key("f2_spread"),
            "{locks:?}"
        );
        // Three closing drives, GraspLab's law: gain 20 x 1.2 / 1.5.
        let drives = v["drives"].as_array().unwrap();
        assert_eq!(drives.len(), 3);
        assert!((drives[0]["gain"].as_f64().unwrap() - 16.0).abs() < 1e-4);
        // The reference cylinder stands on the ground: centre 6 cm up, axis vertical.
        let o = &v["object"];
        assert_eq!(o["shape"], "cylinder");
        assert!((o["pose"][2].as_f64().unwrap() - 0.06).abs() < 1e-6);
        assert!((o["mass"].as_f64().unwrap() - 0.3).abs() < 1e-6);
        // MuJoCo's axis: the object's z stays the lab's z (w = 1 up to sign).
        assert!(o["pose"][3].as_f64().unwrap().abs() > 0.999, "{o}");
        // The max rule on these values gives the mean rule's pairs: 0.9 and 0.7.
        let f = &v["friction"];
        let max = |a: &str, b: &str| f[a].as_f64().unwrap().max(f[b].as_f64().unwrap());
        assert!((max("hand", "object") - 0.9).abs() < 1e-6 && (max("object", "support") - 0.7).abs() < 1e-6);
        // 96 taxels, each with a site.
        let taxels: usize = v["pads"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["taxels"].as_array().unwrap().len())
            .sum();
        assert_eq!(taxels, 96);
        // The palm faces down over the cylinder: its +z (the approach) points to -z in the lab.
        let q = &v["trials"][0]["root_pose"];
        let q = Rotation::from_xyzw(
            q[4].as_f64().unwrap() as f32,
            q[5].as_f64().unwrap() as f32,
            q[6].as_f64().unwrap() as f32,
            q[3].as_f64().unwrap() as f32,
        );
        assert!((q * Vector::Z).z < -0.99);
        let s = &v["schedule"];
        assert_eq!(
            (
                s["close_steps"].as_u64(),
                s["lift_steps"].as_u64(),
                s["hold_steps"].as_u64()
            ),
            (Some(240), Some(240), Some(120))
        );
    }

    #[test]
    fn the_clock_counts_steps_between_the_first_and_the_last() {
        let mut inner = NoObserver;
        let mut c = Clocked::new(&mut inner);
        assert!(c.seconds_per_step().is_nan());
        let t = Instant::now();
        c.first = Some(t);
        c.last = Some(t + std::time::Duration::from_millis(10));
        c.steps = 11;
        assert!((c.seconds_per_step() - 0.001).abs() < 1e-12);
    }

    #[test]
    fn mujoco_results_are_read_per_step() {
        let text = r#"{"mujoco": "9.9", "plain": [{"steps": 100, "step_s": 0.01, "build_s": 0.002, "held": true, "grip_force": 3.0}],
                      "touch": [{"steps": 100, "step_s": 0.02, "build_s": 0.003, "held": false, "grip_force": 2.0, "sensors": 96}]}"#;
        let (v, p, t, n) = read_mujoco(text).unwrap();
        assert_eq!((v.as_str(), n), ("9.9", 96));
        assert!((p[0].step_s - 1e-4).abs() < 1e-12 && (p[0].whole_s - 0.012).abs() < 1e-12);
        assert!(p[0].held && !t[0].held);
        assert!(read_mujoco(r#"{"plain": []}"#).is_err());
    }
}
