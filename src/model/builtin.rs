//! Built-in hands and objects, shipped inside the binary so a fresh install needs no files.

use std::path::{Path, PathBuf};

use super::hand::{ActuatorRole, HandModel};
use super::mesh::SearchPath;
use super::object::{ObjectModel, Primitive, object_from_mesh};
use super::profile::ProfileFile;
use super::scene::{HandSpec, ObjectSpec, Scene};
use super::urdf::{LoadOptions, load_hand, load_hand_from_str};
use crate::error::{Error, Result};

/// A hand that ships with GraspLab.
pub struct BuiltinHand {
    /// Name used on the command line.
    pub name: &'static str,
    /// Path of its URDF in the source tree (shown in messages).
    pub urdf_path: &'static str,
    /// URDF text.
    pub urdf: &'static str,
    /// Profile path in the source tree.
    pub profile_path: &'static str,
    /// Profile text.
    pub profile: &'static str,
}

macro_rules! hand {
    ($name:literal, $dir:literal, $file:literal) => {
        BuiltinHand {
            name: $name,
            urdf_path: concat!("assets/hands/", $dir, "/", $file, ".urdf"),
            urdf: include_str!(concat!("../../assets/hands/", $dir, "/", $file, ".urdf")),
            profile_path: concat!("assets/hands/", $dir, "/", $file, ".profile.toml"),
            profile: include_str!(concat!("../../assets/hands/", $dir, "/", $file, ".profile.toml")),
        }
    };
}

/// Every built-in hand.
pub const HANDS: &[BuiltinHand] = &[
    hand!("barrett", "barrett", "barrett"),
    hand!("armar", "armar", "armar"),
    hand!("parallel-jaw", "parallel-jaw", "parallel_jaw"),
];

/// Load a built-in hand by name.
pub fn builtin_hand(name: &str) -> Result<HandModel> {
    let h = HANDS.iter().find(|h| h.name == name).ok_or_else(|| Error::Unknown {
        kind: "hand",
        name: name.to_string(),
        known: HANDS.iter().map(|h| h.name).collect::<Vec<_>>().join(", "),
    })?;
    let profile_path = Path::new(h.profile_path);
    let profile = ProfileFile::parse(h.profile, profile_path)?;
    load_hand_from_str(
        h.urdf,
        Path::new(h.urdf_path),
        &profile,
        profile_path,
        &LoadOptions::default(),
    )
}

/// The profile path that goes with a URDF when none is given: `NAME.profile.toml` beside it.
pub fn default_profile_path(urdf: &Path) -> PathBuf {
    urdf.with_extension("profile.toml")
}

/// Load the hand a scene or command line names (a built-in name or a URDF path), with the
/// scene's grip and skin settings in place of the profile's.
pub fn resolve_hand(spec: &HandSpec) -> Result<HandModel> {
    let mut hand = load_named_hand(spec)?;
    apply_overrides(&mut hand, spec);
    Ok(hand)
}

/// The scene's `[hand]` grip and `[hand.skin]` settings put into the hand.
fn apply_overrides(hand: &mut HandModel, spec: &HandSpec) {
    for a in hand.actuators.iter_mut().filter(|a| a.role == ActuatorRole::Close) {
        if let Some(t) = spec.close_torque {
            a.torque = t;
        }
        if let Some(v) = spec.close_speed {
            a.speed = v;
        }
    }
    let skin = &spec.skin;
    if let Some(v) = skin.stiffness {
        hand.skin.stiffness = v;
    }
    if let Some(v) = skin.thickness {
        hand.skin.thickness = v;
    }
    if let Some(v) = skin.noise_kpa {
        hand.skin.noise_kpa = v;
    }
}

/// The hand and objects a scene names, in scene order.
pub fn resolve_scene(scene: &Scene) -> Result<(HandModel, Vec<ObjectModel>)> {
    let hand = resolve_hand(&scene.hand)?;
    let objects = scene.objects.iter().map(resolve_object).collect::<Result<Vec<_>>>()?;
    Ok((hand, objects))
}

fn load_named_hand(spec: &HandSpec) -> Result<HandModel> {
    let looks_like_file = spec.name.ends_with(".urdf") || spec.name.contains('/') || Path::new(&spec.name).is_file();
    if !looks_like_file {
        return builtin_hand(&spec.name);
    }
    let urdf = Path::new(&spec.name);
    let profile_path = spec
        .profile
        .as_ref()
        .map(PathBuf::from)
        .unwrap_or_else(|| default_profile_path(urdf));
    if !profile_path.is_file() {
        return Err(Error::invalid(
            &profile_path,
            "profile",
            format!(
                "a URDF hand needs a hand profile (actuators, pads); write this file or give one with --profile \
                 (see README, 'Adding a hand'); `grasplab check-urdf {}` checks the URDF alone",
                urdf.display()
            ),
        ));
    }
    let profile = ProfileFile::load(&profile_path)?;
    let opts = LoadOptions {
        root_link: spec.root_link.clone(),
        search: SearchPath {
            package_dirs: spec.package_path.iter().map(PathBuf::from).collect(),
        },
    };
    load_hand(urdf, &profile, &profile_path, &opts)
}

/// Built-in primitive objects with their default sizes and masses.
pub fn primitive_objects() -> Vec<(&'static str, Primitive, f32)> {
    vec![
        (
            "cylinder",
            Primitive::Cylinder {
                radius: 0.03,
                height: 0.12,
            },
            0.3,
        ),
        (
            "box",
            Primitive::Box {
                size: [0.05, 0.05, 0.1],
            },
            0.25,
        ),
        ("sphere", Primitive::Sphere { radius: 0.035 }, 0.2),
        (
            "capsule",
            Primitive::Capsule {
                radius: 0.025,
                height: 0.08,
            },
            0.2,
        ),
        (
            "cone",
            Primitive::Cone {
                radius: 0.04,
                height: 0.1,
            },
            0.15,
        ),
    ]
}

/// Names of every built-in object.
pub fn object_names() -> Vec<String> {
    let mut names: Vec<String> = primitive_objects().iter().map(|(n, _, _)| n.to_string()).collect();
    names.extend(super::generated::names());
    names
}

/// Build the object a scene or command line names.
pub fn resolve_object(spec: &ObjectSpec) -> Result<ObjectModel> {
    let mut obj = if let Some(p) = spec.primitive {
        ObjectModel::new(spec.name.clone(), vec![p.part()], spec.density, spec.mass)
    } else if let Some((name, p, mass)) = primitive_objects().into_iter().find(|(n, _, _)| *n == spec.name) {
        ObjectModel::new(name, vec![p.part()], spec.density, Some(spec.mass.unwrap_or(mass)))
    } else if let Some(mut o) = super::generated::build(&spec.name) {
        if let Some(m) = spec.mass {
            o = ObjectModel {
                visual: o.visual.clone(),
                ..ObjectModel::new(o.name.clone(), o.parts.clone(), 1000.0, Some(m))
            };
        }
        o
    } else if Path::new(&spec.name).extension().is_some() {
        object_from_mesh(Path::new(&spec.name), spec.scale, spec.density, spec.mass)?
    } else {
        return Err(Error::Unknown {
            kind: "object",
            name: spec.name.clone(),
            known: object_names().join(", "),
        });
    };
    obj.friction = spec.friction;
    Ok(obj)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_hand_loads() {
        for h in HANDS {
            let hand = builtin_hand(h.name).unwrap_or_else(|e| panic!("{}: {e}", h.name));
            assert!(hand.total_mass() > 0.0);
            assert!(!hand.actuators.is_empty());
        }
    }

    #[test]
    fn armar_has_eight_encoders_and_six_pads() {
        let hand = builtin_hand("armar").unwrap();
        let independent = hand.joints.iter().filter(|j| j.mimic.is_none()).count();
        assert_eq!(independent, 8);
        let mut sizes: Vec<usize> = hand.pads.iter().map(|p| p.taxel_count()).collect();
        sizes.sort_unstable();
        assert_eq!(sizes, vec![24, 24, 24, 28, 28, 28]);
    }

    #[test]
    fn barrett_has_four_dofs_eight_joints_and_96_taxels() {
        let hand = builtin_hand("barrett").unwrap();
        assert_eq!(hand.actuated_dofs(), 4);
        assert_eq!(hand.joints.len(), 8);
        assert_eq!(hand.pads.iter().map(|p| p.taxel_count()).sum::<usize>(), 96);
        let distal = &hand.joints[hand.joint_index("f1_distal_joint").unwrap()];
        let m = distal.mimic.unwrap();
        assert_eq!(hand.joints[m.leader].name, "f1_proximal_joint");
        assert!((distal.rest - 0.7411).abs() < 1e-4);
    }
}
