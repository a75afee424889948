//! What the viewer is doing, apart from any window: playback, the orbit camera, the scene being
//! tuned, the live stability filter. Mouse, panels and scripts all change it through
//! [`Action`]s, so one code path serves a person and a CI script, and tests drive it without a
//! display.

use std::path::{Path, PathBuf};

use rapier3d::math::Vector;

use super::params::Knob;
use crate::episode::Method;
use crate::model::HandModel;
use crate::model::scene::Scene;
use crate::render::Camera;
use crate::stability::{Filter, FilterSettings};

/// Something a person or a script asks the viewer to do.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// Play at the current speed.
    Play,
    /// Pause.
    Pause,
    /// Take this many physics steps, then pause.
    Step(u64),
    /// Start the trial again from its beginning with the values tuned so far.
    Reset,
    /// Playback speed: simulated seconds per wall-clock second.
    Speed(f64),
    /// Show trial N of the scene (resets).
    Trial(usize),
    /// Pause at the first step of every phase (approach, close, lift, hold).
    PhaseByPhase(bool),
    /// Set a scene value by its key (applies at the next reset).
    Set(String, f64),
    /// Grasp another built-in hand (applies at the next reset).
    Hand(String),
    /// Grasp another built-in object (applies at the next reset).
    Object(String),
    /// Stability filter: none, mean over a window, or exponential (live).
    Filter(FilterSettings),
    /// Run blind-grasping episodes with this method instead of single trials (`None`: single
    /// trials); applies at the next reset.
    Episode(Option<Method>),
    /// Adjustments an episode may make, at most (applies at the next reset).
    Attempts(usize),
    /// Turn the camera: degrees of azimuth and elevation.
    Orbit(f32, f32),
    /// Move the point looked at across the view, in fractions of the view's height.
    Pan(f32, f32),
    /// Zoom: positive moves closer (each unit 10%).
    Zoom(f32),
    /// Frame the hand and object again.
    Frame,
    /// Open another scene file and start its trial (tuned values are dropped).
    LoadScene(PathBuf),
    /// Save the tuned scene as TOML.
    SaveScene(PathBuf),
    /// Save a screenshot of the window as PNG.
    Screenshot(PathBuf),
    /// Close the viewer.
    Quit,
}

/// What the window must do after an action that the state alone cannot carry out.
#[derive(Clone, Debug, PartialEq)]
pub enum Effect {
    /// Start the trial again with the state's scene (models reloaded when `reload`).
    Restart {
        /// The hand or objects changed: load them again.
        reload: bool,
    },
    /// Write a screenshot.
    Screenshot(PathBuf),
    /// Close.
    Quit,
}

/// Single trials, or episodes of a method (as `grasplab run --episode` runs them).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Mode {
    /// `None`: single trials.
    pub method: Option<Method>,
    /// Adjustments an episode may make.
    pub attempts: usize,
}

/// Playback, camera and tuning.
#[derive(Clone, Debug)]
pub struct ViewerState {
    /// The scene the running trial was started with.
    pub active: Scene,
    /// The scene as tuned: the next reset starts from it.
    pub tuned: Scene,
    /// Which trial of the scene.
    pub trial: usize,
    /// What the running trial is: one grasp, or an episode.
    pub mode: Mode,
    /// The mode as tuned: the next reset starts from it.
    pub tuned_mode: Mode,
    /// Playing (else paused).
    pub playing: bool,
    /// Simulated seconds per wall-clock second.
    pub speed: f64,
    /// Pause at each new phase.
    pub phase_by_phase: bool,
    /// The camera.
    pub camera: Camera,
    /// The camera has been moved by hand (else it follows the grasp).
    pub camera_moved: bool,
    /// The stability filter the plot and verdict use (starts as the model's).
    pub filter: FilterSettings,
    /// Steps owed to the physics from fractions of a step at slow speeds.
    carry: f64,
    /// A line for the status bar (the last thing done, or what went wrong).
    pub status: String,
}

impl ViewerState {
    /// A viewer playing trial `trial` of `scene`.
    pub fn new(scene: Scene, trial: usize, filter: FilterSettings) -> ViewerState {
        let mode = Mode {
            method: None,
            attempts: 5,
        };
        ViewerState {
            active: scene.clone(),
            tuned: scene,
            trial,
            mode,
            tuned_mode: mode,
            playing: true,
            speed: 1.0,
            phase_by_phase: false,
            camera: Camera {
                target: Vector::new(0.0, 0.0, 0.1),
                azimuth_deg: 0.0,
                elevation_deg: 20.0,
                distance: 0.6,
                fov_y_deg: 35.0,
            },
            camera_moved: false,
            filter,
            carry: 0.0,
            status: String::new(),
        }
    }

    /// Tuned values that the running trial does not use yet.
    pub fn pending(&self) -> bool {
        self.tuned != self.active || self.tuned_mode != self.mode
    }

    /// Physics steps to grant for `wall` seconds of playback (none when paused).
    pub fn steps_for(&mut self, wall: f64) -> u64 {
        if !self.playing {
            self.carry = 0.0;
            return 0;
        }
        let steps = wall.max(0.0) * self.speed / self.active.physics.dt as f64 + self.carry;
        // (dt is an f32: 1/240 s is a hair more, so a second would otherwise give 239 steps)
        let whole = (steps + 1e-3).floor();
        self.carry = (steps - whole).max(0.0);
        whole as u64
    }

    /// Carry out `action`; what the window must do comes back.
    pub fn apply(&mut self, action: &Action, hand: &HandModel) -> Option<Effect> {
        match action {
            Action::Play => self.playing = true,
            Action::Pause => self.playing = false,
            Action::Step(_) => self.playing = false,
            Action::Reset => return Some(self.restart()),
            Action::Speed(s) => self.speed = s.clamp(0.01, 100.0),
            Action::Trial(n) => {
                self.trial = *n;
                return Some(self.restart());
            }
            Action::PhaseByPhase(on) => self.phase_by_phase = *on,
            Action::Set(key, value) => match Knob::find(key) {
                Some(knob) => {
                    knob.set(&mut self.tuned, *value);
                    // Scene values are f32: shown as such (1.6, not 1.600000023841858).
                    let v = knob.get(&self.tuned, hand) as f32;
                    self.status = format!("{key} = {v} (applies at reset)");
                }
                None => self.status = format!("no knob named {key}"),
            },
            Action::Hand(name) => {
                self.tuned.hand = crate::model::scene::HandSpec {
                    name: name.clone(),
                    ..Default::default()
                };
                self.status = format!("hand {name} (applies at reset)");
            }
            Action::Object(name) => {
                let t = self.tuned.target;
                if let Some(o) = self.tuned.objects.get_mut(t) {
                    o.name = name.clone();
                    o.primitive = None;
                }
                self.status = format!("object {name} (applies at reset)");
            }
            Action::Episode(m) => {
                self.tuned_mode.method = *m;
                self.status = format!(
                    "{} (applies at reset)",
                    m.map_or("single trials".to_string(), |m| format!(
                        "episodes, method {}",
                        m.name()
                    ))
                );
            }
            Action::Attempts(n) => {
                self.tuned_mode.attempts = (*n).min(20);
                self.status = format!("at most {} adjustments (applies at reset)", self.tuned_mode.attempts);
            }
            Action::Filter(f) => match f.problem() {
                Some(p) => self.status = format!("filter not changed: {p}"),
                None => self.filter = *f,
            },
            Action::Orbit(daz, del) => {
                self.camera.azimuth_deg = (self.camera.azimuth_deg + daz).rem_euclid(360.0);
                self.camera.elevation_deg = (self.camera.elevation_deg + del).clamp(-89.0, 89.0);
                self.camera_moved = true;
            }
            Action::Pan(dx, dy) => {
                let c = &mut self.camera;
                let eye = c.eye();
                let forward = (c.target - eye).normalize_or_zero();
                let right = forward.cross(Vector::Z).normalize_or(Vector::X);
                let up = right.cross(forward);
                // A fraction of the view's height at the target's distance.
                let height = 2.0 * c.distance * (c.fov_y_deg.to_radians() / 2.0).tan();
                c.target += (right * -dx + up * dy) * height;
                self.camera_moved = true;
            }
            Action::Zoom(z) => {
                self.camera.distance = (self.camera.distance * 0.9f32.powf(*z)).clamp(0.02, 20.0);
                self.camera_moved = true;
            }
            Action::Frame => self.camera_moved = false,
            Action::LoadScene(path) => match Scene::load(path) {
                Ok(scene) => {
                    self.tuned = scene;
                    self.trial = 0;
                    self.camera_moved = false;
                    let effect = self.restart();
                    self.status = format!("scene {} opened", path.display());
                    return Some(effect);
                }
                Err(e) => self.status = format!("scene not opened: {e}"),
            },
            Action::SaveScene(path) => {
                // The saved scene's run must include the trial shown.
                let mut scene = self.tuned.clone();
                scene.trials = scene.trials.max(self.trial + 1);
                let note = if self.pending() {
                    " (with tuned values not run yet: reset to see them)"
                } else {
                    ""
                };
                self.status = match save_scene(&scene, path) {
                    Ok(()) => format!(
                        "scene saved to {}{note}; `grasplab run` reruns trial {}",
                        path.display(),
                        self.trial
                    ),
                    Err(e) => format!("scene not saved: {e}"),
                }
            }
            Action::Screenshot(path) => return Some(Effect::Screenshot(path.clone())),
            Action::Quit => return Some(Effect::Quit),
        }
        None
    }

    fn restart(&mut self) -> Effect {
        let reload = self.tuned.hand != self.active.hand || self.tuned.objects != self.active.objects;
        self.active = self.tuned.clone();
        self.mode = self.tuned_mode;
        self.carry = 0.0;
        Effect::Restart { reload }
    }
}

/// Write `scene` as TOML to `path` (through a temporary file, so a failed write leaves an
/// earlier file whole).
pub fn save_scene(scene: &Scene, path: &Path) -> crate::Result<()> {
    let text = scene.to_toml()?;
    let header = "# Saved by `grasplab view`: `grasplab run THIS_FILE` runs these trials headless.\n";
    let tmp = path.with_extension("toml.part");
    let io = |e: std::io::Error| crate::Error::invalid(path, "scene", format!("cannot write: {e}"));
    std::fs::write(&tmp, format!("{header}{text}")).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}

/// A scripted input: at frame `frame`, do `action`.
#[derive(Clone, Debug, PartialEq)]
pub struct Scripted {
    /// Frame number (0 is the first).
    pub frame: u64,
    /// What to do.
    pub action: Action,
}

/// Parse a script: one `FRAME ACTION [ARGS]` per line, `#` comments. Actions: `play`, `pause`,
/// `step [N]`, `reset`, `speed X`, `trial N`, `phases on|off`, `set KEY VALUE`, `episode
/// off|METHOD`, `attempts N`, `hand NAME`,
/// `object NAME`, `filter none|mean W|exp ALPHA [THRESHOLD]`, `orbit DAZ DEL`, `pan DX DY`,
/// `zoom Z`, `frame`, `open-scene FILE`, `save-scene FILE`, `screenshot FILE`, `quit`. Frames
/// must not decrease.
pub fn parse_script(text: &str, file: &Path) -> crate::Result<Vec<Scripted>> {
    let mut out: Vec<Scripted> = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let bad = |msg: String| crate::Error::invalid(file, format!("line {}", n + 1), msg);
        let words: Vec<&str> = line.split_whitespace().collect();
        let frame: u64 = words[0]
            .parse()
            .map_err(|_| bad(format!("'{}' is not a frame number", words[0])))?;
        if out.last().is_some_and(|s| s.frame > frame) {
            return Err(bad(format!("frame {frame} comes before the line above's")));
        }
        let args = &words[1..];
        let num = |i: usize| -> crate::Result<f64> {
            let w = args
                .get(i)
                .ok_or_else(|| bad(format!("'{}' needs a number", args[0])))?;
            w.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(format!("'{w}' is not a number")))
        };
        let word = |i: usize| -> crate::Result<String> {
            args.get(i)
                .map(|s| s.to_string())
                .ok_or_else(|| bad(format!("'{}' needs a value", args[0])))
        };
        let Some(&name) = args.first() else {
            return Err(bad("a frame number needs an action after it".into()));
        };
        let count = |v: f64| -> crate::Result<u64> {
            if v >= 0.0 && v.fract() == 0.0 {
                Ok(v as u64)
            } else {
                Err(bad(format!("'{v}' is not a count")))
            }
        };
        let action = match name {
            "play" => Action::Play,
            "pause" => Action::Pause,
            "step" => Action::Step(if args.len() > 1 { count(num(1)?)? } else { 1 }),
            "reset" => Action::Reset,
            "speed" => Action::Speed(num(1)?),
            "trial" => Action::Trial(count(num(1)?)? as usize),
            "phases" => match word(1)?.as_str() {
                "on" => Action::PhaseByPhase(true),
                "off" => Action::PhaseByPhase(false),
                other => return Err(bad(format!("phases takes on or off, not '{other}'"))),
            },
            "set" => {
                let key = word(1)?;
                if Knob::find(&key).is_none() {
                    let known: Vec<&str> = super::params::KNOBS.iter().map(|k| k.key).collect();
                    return Err(bad(format!("no knob '{key}'; known: {}", known.join(", "))));
                }
                Action::Set(key, num(2)?)
            }
            "episode" => match word(1)?.as_str() {
                "off" => Action::Episode(None),
                name => match Method::from_name(name) {
                    Some(m) => Action::Episode(Some(m)),
                    None => {
                        return Err(bad(format!(
                            "episode takes off, none, random, experience or experience_early_stop, not '{name}'"
                        )));
                    }
                },
            },
            "attempts" => Action::Attempts(count(num(1)?)? as usize),
            "hand" => Action::Hand(word(1)?),
            "object" => Action::Object(word(1)?),
            "filter" => {
                let kind = word(1)?;
                let (filter, thr_at) = match kind.as_str() {
                    "none" => (Filter::None, 2),
                    "mean" => (
                        Filter::Mean {
                            window: count(num(2)?)? as usize,
                        },
                        3,
                    ),
                    "exp" => (Filter::Exponential { alpha: num(2)? }, 3),
                    other => return Err(bad(format!("filter takes none, mean W or exp ALPHA, not '{other}'"))),
                };
                let threshold = if args.len() > thr_at { num(thr_at)? } else { 0.61 };
                let f = FilterSettings { filter, threshold };
                if let Some(p) = f.problem() {
                    return Err(bad(p.into()));
                }
                Action::Filter(f)
            }
            "orbit" => Action::Orbit(num(1)? as f32, num(2)? as f32),
            "pan" => Action::Pan(num(1)? as f32, num(2)? as f32),
            "zoom" => Action::Zoom(num(1)? as f32),
            "frame" => Action::Frame,
            "open-scene" => Action::LoadScene(PathBuf::from(word(1)?)),
            "save-scene" => Action::SaveScene(PathBuf::from(word(1)?)),
            "screenshot" => Action::Screenshot(PathBuf::from(word(1)?)),
            "quit" => Action::Quit,
            other => return Err(bad(format!("unknown action '{other}'"))),
        };
        out.push(Scripted { frame, action });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::builtin::resolve_scene;

    fn state() -> (ViewerState, HandModel) {
        let scene = Scene::default();
        let (hand, _) = resolve_scene(&scene).unwrap();
        (ViewerState::new(scene, 0, FilterSettings::PAPER_MEAN), hand)
    }

    #[test]
    fn playback_grants_steps_by_speed_and_none_when_paused() {
        let (mut s, hand) = state();
        s.apply(&Action::Pause, &hand);
        assert_eq!(s.steps_for(1.0), 0, "paused");
        s.apply(&Action::Play, &hand);
        assert_eq!(s.steps_for(1.0), 240, "real time at 1/240 s");
        s.apply(&Action::Speed(0.1), &hand);
        // 0.1 s of wall time at a tenth of real time: 2.4 steps, the fraction carried over.
        let total: u64 = (0..10).map(|_| s.steps_for(0.1)).sum();
        assert_eq!(total, 24);
        s.apply(&Action::Pause, &hand);
        assert_eq!(s.steps_for(1.0), 0);
    }

    #[test]
    fn tuning_waits_for_a_reset_and_a_new_hand_reloads() {
        let (mut s, hand) = state();
        assert_eq!(s.apply(&Action::Set("physics.hand_friction".into(), 0.4), &hand), None);
        assert!(s.pending());
        assert_eq!(s.active.physics.hand_friction, Scene::default().physics.hand_friction);
        assert_eq!(s.apply(&Action::Reset, &hand), Some(Effect::Restart { reload: false }));
        assert!(!s.pending());
        assert!((s.active.physics.hand_friction - 0.4).abs() < 1e-6);
        s.apply(&Action::Hand("parallel-jaw".into()), &hand);
        assert_eq!(
            s.apply(&Action::Trial(3), &hand),
            Some(Effect::Restart { reload: true })
        );
        assert_eq!((s.trial, s.active.hand.name.as_str()), (3, "parallel-jaw"));
        s.apply(&Action::Set("no.such".into(), 1.0), &hand);
        assert!(s.status.contains("no knob"));
        // Episodes too wait for the reset.
        s.apply(&Action::Episode(Some(Method::Random)), &hand);
        s.apply(&Action::Attempts(2), &hand);
        assert!(s.pending() && s.mode.method.is_none());
        s.apply(&Action::Reset, &hand);
        assert_eq!((s.mode.method, s.mode.attempts), (Some(Method::Random), 2));
    }

    #[test]
    fn the_camera_orbits_pans_and_zooms_within_bounds() {
        let (mut s, hand) = state();
        let c0 = s.camera;
        s.apply(&Action::Orbit(30.0, 100.0), &hand);
        assert_eq!(s.camera.azimuth_deg, 30.0);
        assert_eq!(s.camera.elevation_deg, 89.0);
        s.apply(&Action::Zoom(1.0), &hand);
        assert!((s.camera.distance - c0.distance * 0.9).abs() < 1e-6);
        for _ in 0..1000 {
            s.apply(&Action::Zoom(1.0), &hand);
        }
        assert!(s.camera.distance >= 0.02 && s.camera.is_valid());
        let (mut s, _) = state();
        s.apply(&Action::Pan(0.5, 0.0), &hand);
        // Half a view height to the left, seen from the front: along -x.
        let moved = s.camera.target - c0.target;
        assert!(
            moved.x < 0.0 && moved.y.abs() < 1e-6 && moved.z.abs() < 1e-6,
            "{moved:?}"
        );
        assert!(s.camera_moved);
        s.apply(&Action::Frame, &hand);
        assert!(!s.camera_moved);
    }

    #[test]
    fn scripts_parse_and_bad_lines_are_named() {
        let text = "# warm up\n0 play\n10 step 5\n10 set controller.close_time 0.8\n12 filter exp 0.1 0.5\n\
                    20 orbit 15 -5   # turn\n30 screenshot shot.png\n40 quit\n";
        let s = parse_script(text, Path::new("s.txt")).unwrap();
        assert_eq!(s.len(), 7);
        let e = parse_script(
            "0 episode experience_early_stop\n0 attempts 3\n1 episode off\n",
            Path::new("e.txt"),
        )
        .unwrap();
        assert_eq!(
            e.iter().map(|s| s.action.clone()).collect::<Vec<_>>(),
            [
                Action::Episode(Some(Method::ExperienceEarlyStop)),
                Action::Attempts(3),
                Action::Episode(None)
            ]
        );
        assert_eq!(s[1].action, Action::Step(5));
        assert_eq!(s[2].action, Action::Set("controller.close_time".into(), 0.8));
        assert_eq!(
            s[3].action,
            Action::Filter(FilterSettings {
                filter: Filter::Exponential { alpha: 0.1 },
                threshold: 0.5
            })
        );
        for (bad, says) in [
            ("x play", "not a frame number"),
            ("1 jump", "unknown action 'jump'"),
            ("1 set physics.nothing 2", "no knob 'physics.nothing'"),
            ("5 play\n3 pause", "comes before"),
            ("1 speed fast", "'fast' is not a number"),
            ("1 filter mean 0", "window of at least 1"),
            ("1 step 2.5", "not a count"),
            ("7", "needs an action"),
            ("1 episode sometimes", "episode takes off, none"),
        ] {
            let e = parse_script(bad, Path::new("s.txt")).unwrap_err().to_string();
            assert!(
                e.contains(says) && e.contains("s.txt") && e.contains("line"),
                "{bad}: {e}"
            );
        }
    }

    #[test]
    fn a_saved_scene_reads_back_as_tuned() {
        let (mut s, hand) = state();
        s.apply(&Action::Set("hand.close_torque".into(), 1.5), &hand);
        s.apply(&Action::Set("physics.pgs_iterations".into(), 9.0), &hand);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("tuned.toml");
        s.apply(&Action::SaveScene(path.clone()), &hand);
        assert!(s.status.starts_with("scene saved"), "{}", s.status);
        assert!(s.status.contains("not run yet"), "{}", s.status);
        assert_eq!(Scene::load(&path).unwrap(), s.tuned);
        // A trial past the scene's count: the saved scene runs enough trials to include it.
        s.apply(&Action::Trial(25), &hand);
        s.apply(&Action::SaveScene(path.clone()), &hand);
        assert_eq!(Scene::load(&path).unwrap().trials, 26);
        assert!(!s.status.contains("not run yet"), "{}", s.status);
        let missing = dir.path().join("no/such/dir/x.toml");
        s.apply(&Action::SaveScene(missing.clone()), &hand);
        assert!(s.status.starts_with("scene not saved"), "{}", s.status);
        // Opened again, the saved scene is what runs (its grip torque is the hand's: a reload);
        // a missing file changes nothing.
        let mut fresh = state().0;
        assert_eq!(
            fresh.apply(&Action::LoadScene(path.clone()), &hand),
            Some(Effect::Restart { reload: true })
        );
        assert_eq!(fresh.active, Scene::load(&path).unwrap());
        assert_eq!(fresh.apply(&Action::LoadScene(missing), &hand), None);
        assert!(fresh.status.starts_with("scene not opened"), "{}", fresh.status);
    }
}
