//! The scene a command line names: a scene file or the default, with the hand, object and seed
//! the flags give instead of the file's; and the models it names.

use std::path::Path;

use anyhow::Result;

use grasplab::model::builtin;
use grasplab::model::scene::{HandSpec, ObjectSpec, Scene};
use grasplab::model::{HandModel, ObjectModel};

/// A scene file (or the default scene) with the hand (and its profile), the target object and
/// the seed a command line names instead of the file's; not checked yet.
pub(crate) fn scene_overridden(
    path: Option<&Path>,
    hand: Option<&str>,
    profile: Option<&str>,
    object: Option<&str>,
    seed: Option<u64>,
) -> Result<Scene> {
    let mut scene = match path {
        Some(p) => Scene::load(p)?,
        None => Scene::default(),
    };
    if let Some(h) = hand {
        scene.hand = HandSpec {
            name: h.to_string(),
            profile: profile.map(str::to_string),
            ..scene.hand
        };
    }
    if let Some(o) = object {
        scene.objects[scene.target] = ObjectSpec {
            name: o.to_string(),
            primitive: None,
            ..scene.objects[scene.target].clone()
        };
    }
    if let Some(s) = seed {
        scene.seed = s;
    }
    Ok(scene)
}

/// [`scene_overridden`] without a profile, checked (`render` and `view`).
#[cfg(feature = "render")]
pub(crate) fn scene_with(
    path: Option<&Path>,
    hand: Option<&str>,
    object: Option<&str>,
    seed: Option<u64>,
) -> Result<Scene> {
    let scene = scene_overridden(path, hand, None, object, seed)?;
    scene.check(path.unwrap_or(Path::new("<command line>")))?;
    Ok(scene)
}

/// The hand and objects a scene names.
pub(crate) fn load_models(scene: &Scene) -> Result<(HandModel, Vec<ObjectModel>)> {
    Ok(builtin::resolve_scene(scene)?)
}
