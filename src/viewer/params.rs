//! The viewer's tuning knobs: each reads a value from the scene (or from the hand it loads, where
//! the scene leaves the profile's value) and writes it back into the scene, so that what was
//! tuned is a scene file `grasplab run` reproduces. Which knobs apply at once and which at the
//! next reset is said here, once, for the panels and the script alike.

use crate::model::HandModel;
use crate::model::hand::ActuatorRole;
use crate::model::scene::Scene;

/// The panel a knob is on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Section {
    /// Approach, close and lift.
    Controller,
    /// The physics engine and contact model.
    Physics,
    /// The tactile skin.
    Tactile,
    /// An episode's adjustments (Algorithm 1's k and ranges).
    Adjustment,
}

impl Section {
    /// Every section, in panel order.
    pub const ALL: [Section; 4] = [
        Section::Controller,
        Section::Physics,
        Section::Tactile,
        Section::Adjustment,
    ];

    /// The panel's title.
    pub fn title(self) -> &'static str {
        match self {
            Section::Controller => "Controller",
            Section::Physics => "Physics",
            Section::Tactile => "Tactile skin",
            Section::Adjustment => "Adjustment (episodes)",
        }
    }
}

/// A scene value the viewer can tune. Every scene knob applies at the next reset: a trial is
/// simulated from its start with one set of values, so that it is the trial `grasplab run`
/// gives for the saved scene.
#[derive(Clone, Copy)]
pub struct Knob {
    /// The scene key (`controller.close_time`): what scripts name, and where the value is saved.
    pub key: &'static str,
    /// The panel it is on.
    pub section: Section,
    /// Label in the panel.
    pub label: &'static str,
    /// Unit, for the label.
    pub unit: &'static str,
    /// Smallest and largest value the panel offers (the scene check may allow more).
    pub range: (f64, f64),
    /// Drag speed in the panel: change per pixel.
    pub speed: f64,
    get: fn(&Scene, &HandModel) -> f64,
    set: fn(&mut Scene, f64),
}

impl std::fmt::Debug for Knob {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.key)
    }
}

impl Knob {
    /// The value in `scene`, or the hand's where the scene keeps the profile's.
    pub fn get(&self, scene: &Scene, hand: &HandModel) -> f64 {
        (self.get)(scene, hand)
    }

    /// Whether the value is a count (iterations, k): shown and stored as a whole number.
    pub fn whole(&self) -> bool {
        self.key.ends_with("iterations") || self.key == "adjust.k"
    }

    /// Write `value` into `scene`, clamped to the knob's range.
    pub fn set(&self, scene: &mut Scene, value: f64) {
        (self.set)(scene, value.clamp(self.range.0, self.range.1));
    }

    /// The knob of a scene key.
    pub fn find(key: &str) -> Option<&'static Knob> {
        KNOBS.iter().find(|k| k.key == key)
    }
}

/// The first closing actuator's value, as the hand loads it (overrides apply to all of them).
fn closing<T>(hand: &HandModel, f: impl Fn(&crate::model::hand::Actuator) -> T, default: T) -> T {
    hand.actuators
        .iter()
        .find(|a| a.role == ActuatorRole::Close)
        .map(f)
        .unwrap_or(default)
}

macro_rules! knob {
    ($key:literal, $section:ident, $label:literal, $unit:literal, $lo:expr, $hi:expr, $speed:expr,
     |$s:ident, $h:ident| $get:expr, |$t:ident, $v:ident| $set:expr) => {
        Knob {
            key: $key,
            section: Section::$section,
            label: $label,
            unit: $unit,
            range: ($lo, $hi),
            speed: $speed,
            get: |$s: &Scene, $h: &HandModel| {
                let _ = $h;
                $get
            },
            set: |$t: &mut Scene, $v: f64| $set,
        }
    };
}

/// Every knob, in panel order.
pub static KNOBS: &[Knob] = &[
    knob!(
        "hand.close_torque",
        Controller,
        "grip torque",
        "N m",
        0.01,
        50.0,
        0.01,
        |s, h| s.hand.close_torque.unwrap_or_else(|| closing(h, |a| a.torque, 0.0)) as f64,
        |s, v| s.hand.close_torque = Some(v as f32)
    ),
    knob!(
        "hand.close_speed",
        Controller,
        "closing speed",
        "rad/s",
        0.01,
        10.0,
        0.01,
        |s, h| s.hand.close_speed.unwrap_or_else(|| closing(h, |a| a.speed, 0.0)) as f64,
        |s, v| s.hand.close_speed = Some(v as f32)
    ),
    knob!(
        "controller.approach_speed",
        Controller,
        "approach speed",
        "m/s",
        0.001,
        1.0,
        0.001,
        |s, h| s.controller.approach_speed as f64,
        |s, v| s.controller.approach_speed = v as f32
    ),
    knob!(
        "controller.close_time",
        Controller,
        "longest close",
        "s",
        0.05,
        10.0,
        0.01,
        |s, h| s.controller.close_time as f64,
        |s, v| s.controller.close_time = v as f32
    ),
    knob!(
        "controller.lift_height",
        Controller,
        "lift height",
        "m",
        0.0,
        0.5,
        0.001,
        |s, h| s.controller.lift_height as f64,
        |s, v| s.controller.lift_height = v as f32
    ),
    knob!(
        "controller.lift_time",
        Controller,
        "lift time",
        "s",
        0.05,
        10.0,
        0.01,
        |s, h| s.controller.lift_time as f64,
        |s, v| s.controller.lift_time = v as f32
    ),
    knob!(
        "controller.hold_time",
        Controller,
        "hold time",
        "s",
        0.0,
        10.0,
        0.01,
        |s, h| s.controller.hold_time as f64,
        |s, v| s.controller.hold_time = v as f32
    ),
    knob!(
        "physics.hand_friction",
        Physics,
        "hand friction",
        "",
        0.0,
        3.0,
        0.01,
        |s, h| s.physics.hand_friction as f64,
        |s, v| s.physics.hand_friction = v as f32
    ),
    knob!(
        "object.friction",
        Physics,
        "object friction",
        "",
        0.0,
        3.0,
        0.01,
        |s, h| s.objects.get(s.target).map_or(0.0, |o| o.friction as f64),
        |s, v| if let Some(o) = s.objects.get_mut(s.target) {
            o.friction = v as f32
        }
    ),
    knob!(
        "physics.dt",
        Physics,
        "time step",
        "s",
        0.0005,
        0.02,
        0.0001,
        |s, h| s.physics.dt as f64,
        |s, v| s.physics.dt = v as f32
    ),
    knob!(
        "physics.solver_iterations",
        Physics,
        "solver substeps",
        "",
        1.0,
        20.0,
        0.05,
        |s, h| s.physics.solver_iterations as f64,
        |s, v| s.physics.solver_iterations = v.round() as usize
    ),
    knob!(
        "physics.pgs_iterations",
        Physics,
        "PGS iterations",
        "",
        1.0,
        50.0,
        0.05,
        |s, h| s.physics.pgs_iterations as f64,
        |s, v| s.physics.pgs_iterations = v.round() as usize
    ),
    knob!(
        "physics.contact_natural_frequency",
        Physics,
        "contact stiffness",
        "Hz",
        1.0,
        500.0,
        0.5,
        |s, h| s.physics.contact_natural_frequency as f64,
        |s, v| s.physics.contact_natural_frequency = v as f32
    ),
    knob!(
        "physics.contact_damping_ratio",
        Physics,
        "contact damping",
        "",
        0.1,
        50.0,
        0.05,
        |s, h| s.physics.contact_damping_ratio as f64,
        |s, v| s.physics.contact_damping_ratio = v as f32
    ),
    knob!(
        "hand.skin.stiffness",
        Tactile,
        "foam stiffness",
        "MPa/m",
        0.1,
        1000.0,
        0.1,
        |s, h| s.hand.skin.stiffness.unwrap_or(h.skin.stiffness) / 1e6,
        |s, v| s.hand.skin.stiffness = Some(v * 1e6)
    ),
    knob!(
        "hand.skin.thickness",
        Tactile,
        "foam thickness",
        "mm",
        0.1,
        20.0,
        0.01,
        |s, h| s.hand.skin.thickness.unwrap_or(h.skin.thickness) * 1e3,
        |s, v| s.hand.skin.thickness = Some(v / 1e3)
    ),
    knob!(
        "hand.skin.noise_kpa",
        Tactile,
        "noise",
        "kPa",
        0.0,
        100.0,
        0.1,
        |s, h| s.hand.skin.noise_kpa.unwrap_or(h.skin.noise_kpa),
        |s, v| s.hand.skin.noise_kpa = Some(v)
    ),
    knob!(
        "adjust.k",
        Adjustment,
        "neighbours k",
        "",
        1.0,
        20.0,
        0.05,
        |s, h| s.adjust.k as f64,
        |s, v| s.adjust.k = v.round() as usize
    ),
    knob!(
        "adjust.pitch_deg",
        Adjustment,
        "largest pitch",
        "deg",
        0.0,
        90.0,
        0.1,
        |s, h| s.adjust.pitch_deg as f64,
        |s, v| s.adjust.pitch_deg = v as f32
    ),
    knob!(
        "adjust.yaw_deg",
        Adjustment,
        "largest yaw",
        "deg",
        0.0,
        90.0,
        0.1,
        |s, h| s.adjust.yaw_deg as f64,
        |s, v| s.adjust.yaw_deg = v as f32
    ),
    knob!(
        "adjust.roll_deg",
        Adjustment,
        "largest roll",
        "deg",
        0.0,
        180.0,
        0.1,
        |s, h| s.adjust.roll_deg as f64,
        |s, v| s.adjust.roll_deg = v as f32
    ),
    knob!(
        "adjust.depth",
        Adjustment,
        "largest depth change",
        "m",
        0.0,
        0.2,
        0.001,
        |s, h| s.adjust.depth as f64,
        |s, v| s.adjust.depth = v as f32
    ),
    knob!(
        "adjust.alpha",
        Adjustment,
        "DOF weight alpha",
        "mm/rad",
        0.0,
        1000.0,
        0.5,
        |s, h| s.adjust.alpha as f64,
        |s, v| s.adjust.alpha = v as f32
    ),
];

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::model::builtin::resolve_scene;

    #[test]
    fn every_knob_writes_what_it_reads_back_and_the_scene_stays_valid() {
        for hand in ["barrett", "parallel-jaw"] {
            let base = Scene::single(hand, Default::default());
            let (model, _) = resolve_scene(&base).unwrap();
            for knob in KNOBS {
                for v in [knob.range.0, knob.range.1, (knob.range.0 + knob.range.1) / 2.0] {
                    let mut scene = base.clone();
                    knob.set(&mut scene, v);
                    let before = knob.get(&base, &model);
                    let expect = if knob.whole() { v.round() } else { v };
                    if (before - expect).abs() > 1e-6 * expect.abs().max(1.0) {
                        assert_ne!(scene, base, "{knob:?} = {v} changed nothing");
                    }
                    // A hand loaded from the tuned scene reports the tuned value, so the panel
                    // shows what the next trial will use.
                    let (tuned, _) = resolve_scene(&scene).unwrap();
                    let back = knob.get(&scene, &tuned);
                    assert!(
                        (back - expect).abs() <= 1e-6 * expect.abs().max(1.0),
                        "{knob:?}: {back} vs {v}"
                    );
                    scene
                        .check(Path::new("tuned.toml"))
                        .unwrap_or_else(|e| panic!("{knob:?} = {v}: {e}"));
                }
                // Out of range is clamped, never written as given.
                let mut scene = base.clone();
                knob.set(&mut scene, knob.range.1 * 10.0 + 1.0);
                // (within f32's rounding: the scene keeps most values as f32)
                assert!(
                    knob.get(&scene, &model) <= knob.range.1 * (1.0 + 1e-6) + 1e-9,
                    "{knob:?}"
                );
            }
        }
    }

    #[test]
    fn the_hand_overrides_reach_the_loaded_hand() {
        let mut scene = Scene::default();
        Knob::find("hand.close_torque").unwrap().set(&mut scene, 0.7);
        Knob::find("hand.skin.stiffness").unwrap().set(&mut scene, 3.0);
        let (hand, _) = resolve_scene(&scene).unwrap();
        for a in hand.actuators.iter().filter(|a| a.role == ActuatorRole::Close) {
            assert!((a.torque - 0.7).abs() < 1e-6);
        }
        assert!((hand.skin.stiffness - 3.0e6).abs() < 1e-3);
        // Saved and read back, the scene loads the same hand.
        let text = scene.to_toml().unwrap();
        let again = Scene::parse(&text, Path::new("saved.toml")).unwrap();
        assert_eq!(again, scene);
    }

    #[test]
    fn keys_are_unique() {
        for (i, a) in KNOBS.iter().enumerate() {
            assert!(KNOBS[i + 1..].iter().all(|b| b.key != a.key), "{a:?} twice");
        }
    }
}
