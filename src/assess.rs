//! Grasp quality of a simulated grasp: the per-link contacts a trial reports, handed to
//! [`crate::quality`] (which knows nothing of the simulation), and a trial's result with its
//! quality for reports.

use rapier3d::math::{Pose, Vector};
use serde::Serialize;

use crate::model::ObjectModel;
use crate::model::scene::Scene;
use crate::quality::{self, Contact, Grasp, QualityConfig, QualityResult};
use crate::sim::TrialResult;
use crate::sim::trial::Trial;
use crate::sim::world::{HandContact, World};

/// Ferrari-Canny quality of a grasp: one contact per touching link (the force-weighted point and
/// normal of its solver contacts), the object's centre of mass (at `x_wo`) and maximum radius,
/// and the friction the solver combines (the mean of hand and object); the volume only when the
/// scene's `quality.volume` asks for it. `None` when no link touches the object.
pub fn grasp_quality(
    scene: &Scene,
    object: &ObjectModel,
    x_wo: Pose,
    contacts: &[HandContact],
) -> Option<QualityResult> {
    let f64s = |v: Vector| [v.x as f64, v.y as f64, v.z as f64];
    let contacts: Vec<Contact> = World::link_contacts(contacts)
        .iter()
        .filter(|l| l.normal.length() > 0.0)
        .map(|l| Contact {
            position: f64s(l.point),
            normal: f64s(l.normal),
            force: Some(l.force as f64),
        })
        .collect();
    if contacts.is_empty() {
        return None;
    }
    let center = x_wo.transform_point(object.center_of_mass());
    Some(contact_quality(
        object,
        center,
        contacts,
        scene.physics.hand_friction,
        scene.quality.volume,
    ))
}

/// Ferrari-Canny quality of `contacts` on `object` with its centre of mass at `center` (same
/// frame as the contacts): its maximum radius, and the friction the solver combines (the mean
/// of the hand's and the object's). Input the quality code refuses becomes a degenerate result
/// with the reason.
pub fn contact_quality(
    object: &ObjectModel,
    center: Vector,
    contacts: Vec<Contact>,
    hand_friction: f32,
    volume: bool,
) -> QualityResult {
    let grasp = Grasp {
        center: [center.x as f64, center.y as f64, center.z as f64],
        max_radius: object.max_radius as f64,
        contacts,
    };
    let config = QualityConfig {
        friction: solver_friction(hand_friction, object) as f64,
        volume,
        ..QualityConfig::default()
    };
    quality::evaluate(&grasp, &config)
        .unwrap_or_else(|e| QualityResult::degenerate(format!("{}: {}", e.field, e.message)))
}

/// The friction coefficient the solver uses between the hand (`hand_friction`) and `object`:
/// Rapier's default rule, the mean of the two.
pub fn solver_friction(hand_friction: f32, object: &ObjectModel) -> f32 {
    (hand_friction + object.friction) / 2.0
}

/// A trial's result with the quality of its grasp at the end of closing.
#[derive(Clone, Debug, Serialize)]
pub struct TrialReport {
    /// The trial.
    #[serde(flatten)]
    pub trial: TrialResult,
    /// Epsilon (and volume, when the scene asks) of the grasp at the end of closing; `null` when the hand touched
    /// nothing then (or never closed: an invalid pre-grasp, a blow-up before the close ended).
    pub quality: Option<QualityResult>,
}

impl TrialReport {
    /// Grade a trial of `scene` with its `objects`.
    pub fn of(scene: &Scene, objects: &[ObjectModel], trial: TrialResult) -> TrialReport {
        let quality = grasp_quality(
            scene,
            &objects[scene.target],
            trial.closing_object_pose,
            &trial.closing_contacts,
        );
        TrialReport { trial, quality }
    }
}

/// Epsilon of the trial's grasp now (0 without contact).
pub fn epsilon_now(trial: &Trial, object: &ObjectModel) -> f64 {
    let scene = trial.setup().scene;
    grasp_quality(scene, object, trial.world().object_pose(scene.target), trial.contacts())
        .map_or(0.0, |q| q.epsilon.max(0.0))
}
