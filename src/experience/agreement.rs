//! How well the kinematic closing stands in for the simulation: the same pre-grasps closed both
//! ways (the kinematic closing with the table, the dynamic trial's guarded approach and
//! force-limited close in Rapier), compared by epsilon, touching links and taxel contacts.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::distance::{ALPHA, ContactSet, distance};
use super::kinematic::{KinematicHand, Target};
use super::planner::{PlanSettings, sample_pose, sample_seed, selected_dofs, try_pose};
use crate::assess::grasp_quality;
use crate::model::builtin::resolve_object;
use crate::model::scene::{ExplicitGrasp, ObjectSpec, Scene};
use crate::model::{HandModel, ObjectModel};
use crate::sim::trial::{Phase, TrialSetup};
use crate::sim::{World, run_trial};
use crate::tactile::{SkinLayout, TactileSensor};

/// One pre-grasp closed both ways.
#[derive(Clone, Debug, Serialize)]
pub struct AgreementRow {
    /// Sample index.
    pub sample: u64,
    /// Epsilon of the kinematic grasp.
    pub kinematic_epsilon: f64,
    /// Epsilon of the dynamic grasp at the end of its close (0 when nothing touched).
    pub dynamic_epsilon: f64,
    /// Hand bodies touching, kinematic.
    pub kinematic_links: Vec<usize>,
    /// Hand bodies touching, dynamic.
    pub dynamic_links: Vec<usize>,
    /// Activated taxels, kinematic and dynamic.
    pub taxels: [usize; 2],
    /// Contact distance (Eq. 1, mm) between the two grasps' taxel contacts; infinite when
    /// either has none.
    pub contact_distance: f32,
}

/// Close `samples` planner poses (aim offset 0) on `object_name` both ways.
pub fn agreement(hand: &HandModel, object_name: &str, samples: u64, seed: u64) -> crate::Result<Vec<AgreementRow>> {
    let spec = ObjectSpec {
        name: object_name.to_string(),
        ..ObjectSpec::default()
    };
    let object: ObjectModel = resolve_object(&spec)?;
    let layout = SkinLayout::new(hand);
    let khand = KinematicHand::new(hand, &layout);
    let settings = PlanSettings::default();
    let target = Target::new(&object, true);
    let mut rows = Vec::new();
    for sample in 0..samples {
        let mut rng = ChaCha8Rng::seed_from_u64(sample_seed(seed, object_name, sample));
        let mut pose = sample_pose(hand, &settings, &mut rng);
        pose.offset = [0.0, 0.0];
        let goal = pose.x_o_palm(&object);
        let Some((x, kg, keps)) = try_pose(&khand, &target, &settings, &pose) else {
            continue;
        };
        // The simulation's pre-grasp is where the kinematic approach stopped, 1 mm short of the
        // touch (a pre-grasp must start clear of the object).
        let backed = (goal.translation - x.translation).length();
        let depth = pose.depth - backed - 0.001;

        // The same pre-grasp in the simulation: the scene's guarded approach to it, then the close.
        let mut scene = Scene::single(&hand.name, spec.clone());
        scene.grasp.explicit = Some(ExplicitGrasp {
            depth,
            ..pose.explicit(hand)
        });
        let objects = vec![object.clone()];
        let setup = TrialSetup {
            scene: &scene,
            hand,
            objects: &objects,
            record: false,
        };
        let mut sensor = TactileSensor::new(hand, &layout, 0, sample, true);
        let trial = run_trial(&setup, sample as usize, &mut sensor);
        if !trial.outcome.is_valid() {
            continue;
        }
        let deps = grasp_quality(&scene, &object, trial.closing_object_pose, &trial.closing_contacts)
            .map_or(0.0, |q| q.epsilon);
        let close_frame = sensor.frames.iter().rev().find(|f| f.phase == Some(Phase::Close));
        let dyn_contacts: Vec<[f32; 3]> = close_frame
            .map(|f| f.contacts.iter().map(|c| c.position).collect())
            .unwrap_or_default();
        let dofs = selected_dofs(hand, &pose.preshape);
        let kin_set = ContactSet::from_positions(&kg.contacts.iter().map(|c| c.position).collect::<Vec<_>>(), &dofs);
        let dyn_set = ContactSet::from_positions(&dyn_contacts, &dofs);
        let dynamic_links = World::touching_bodies(&trial.closing_contacts);
        rows.push(AgreementRow {
            sample,
            kinematic_epsilon: keps,
            dynamic_epsilon: deps,
            kinematic_links: kg.links.iter().map(|l| l.body).collect(),
            dynamic_links,
            taxels: [kin_set.len(), dyn_set.len()],
            contact_distance: distance(&kin_set, &dyn_set, ALPHA),
        });
    }
    Ok(rows)
}

/// A summary of agreement rows as text.
pub fn summary(object: &str, rows: &[AgreementRow]) -> String {
    let n = rows.len().max(1) as f64;
    let both = |f: &dyn Fn(&AgreementRow) -> bool| rows.iter().filter(|r| f(r)).count();
    let fc_same = both(&|r| (r.kinematic_epsilon > 0.0) == (r.dynamic_epsilon > 0.0));
    let above_same = both(&|r| (r.kinematic_epsilon > 0.1) == (r.dynamic_epsilon > 0.1));
    let links_same = both(&|r| r.kinematic_links == r.dynamic_links);
    let mut d: Vec<f32> = rows
        .iter()
        .map(|r| r.contact_distance)
        .filter(|d| d.is_finite())
        .collect();
    d.sort_by(f32::total_cmp);
    let median = d.get(d.len() / 2).copied().unwrap_or(f32::NAN);
    let taxels = |i: usize| rows.iter().map(|r| r.taxels[i]).sum::<usize>() as f64 / n;
    let eps = |f: &dyn Fn(&AgreementRow) -> f64| rows.iter().map(f).sum::<f64>() / n;
    format!(
        "{object}: {} pre-grasps; force closure agrees {:.0} %, epsilon > 0.1 agrees {:.0} %, same touching links {:.0} %; \
         mean epsilon kinematic {:.3} dynamic {:.3}; taxels kinematic {:.1} dynamic {:.1}; contact distance median {:.1} mm ({} of {} with contacts both ways)\n",
        rows.len(),
        100.0 * fc_same as f64 / n,
        100.0 * above_same as f64 / n,
        100.0 * links_same as f64 / n,
        eps(&|r| r.kinematic_epsilon),
        eps(&|r| r.dynamic_epsilon),
        taxels(0),
        taxels(1),
        median,
        d.len(),
        rows.len()
    )
}
