//! How well the kinematic closing stands in for the simulation: the pre-grasps the benchmarks
//! start from (Figure 3's initial grasps) closed both ways, the kinematic approach and closing
//! with the table, and the simulation's guarded approach and force-limited close in Rapier,
//! compared by epsilon, touching links, taxel contacts and the pads' forces.

use serde::Serialize;

use super::figure3::BenchSettings;
use crate::assess::epsilon_now;
use crate::experience::distance::{ALPHA, ContactSet, distance};
use crate::experience::initial::with_initial_trial;
use crate::experience::kinematic::{KinematicHand, KinematicParams, Target, kinematic_quality};
use crate::experience::planner::{sample_seed, selected_dofs};
use crate::model::builtin::resolve_object;
use crate::model::scene::{ObjectSpec, PhysicsSpec};
use crate::model::{HandModel, ObjectModel};
use crate::sim::{World, controller};
use crate::tactile::{SkinLayout, TactileSensor};

/// One pre-grasp closed both ways.
#[derive(Clone, Debug, Serialize)]
pub struct AgreementRow {
    /// Sample index.
    pub sample: u64,
    /// Epsilon of the kinematic grasp (0 when it touches nothing).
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
    /// The solver's normal force on each pad that carries one at the end of the dynamic
    /// close, N (what the kinematic skin's nominal pad force stands for).
    pub dynamic_pad_forces: Vec<f32>,
}

/// Close `samples` of the benchmarks' initial pre-grasps on `object_name` both ways: palm pitch
/// 0-90 degrees, any yaw and roll, depth -2 to +3 cm, any spread, as Figure 3 draws them.
pub fn agreement(hand: &HandModel, object_name: &str, samples: u64, seed: u64) -> crate::Result<Vec<AgreementRow>> {
    let spec = ObjectSpec {
        name: object_name.to_string(),
        ..ObjectSpec::default()
    };
    let object: ObjectModel = resolve_object(&spec)?;
    let layout = SkinLayout::new(hand);
    let khand = KinematicHand::new(hand, &layout);
    let params = KinematicParams::default();
    let target = Target::new(&object, true);
    let friction = PhysicsSpec::default().hand_friction;
    // The initial grasps' ranges, as Figure 3 draws them.
    let initial = BenchSettings::default();
    let mut rows = Vec::new();
    for sample in 0..samples {
        let grasp_seed = sample_seed(seed, &object.name, sample);
        let row = with_initial_trial(
            hand,
            &object,
            initial.pitch_deg,
            initial.depth,
            friction,
            grasp_seed,
            |trial, start| {
                // The kinematic hand approaches the same goal (object frame), guarded, from the same
                // start: the scene's approach distance behind it.
                let scene = trial.setup().scene;
                let (x_wo, reach) = (
                    trial.world().object_pose(scene.target),
                    scene.controller.approach_distance,
                );
                let goal = x_wo.inverse() * start.pregrasp.x_w_palm;
                let preshape = &start.pregrasp.preshape;
                let kinematic = khand
                    .approach_and_close(&target, goal, preshape, reach, &params)
                    .and_then(|(_, g)| g.ok())?;
                let keps = kinematic_quality(&object, &kinematic, &params, false).epsilon.max(0.0);
                let mut sensor = TactileSensor::new(hand, &layout, 0, grasp_seed, false);
                controller::approach_and_close(trial, &mut sensor).ok()?;
                let dofs = selected_dofs(hand, preshape);
                let kin: Vec<[f32; 3]> = kinematic.contacts.iter().map(|c| c.position).collect();
                let dyn_: Vec<[f32; 3]> = sensor.last.contacts.iter().map(|c| c.position).collect();
                let (kin_set, dyn_set) = (
                    ContactSet::from_positions(&kin, &dofs),
                    ContactSet::from_positions(&dyn_, &dofs),
                );
                Some(AgreementRow {
                    sample,
                    kinematic_epsilon: keps,
                    dynamic_epsilon: epsilon_now(trial, &object),
                    kinematic_links: kinematic.links.iter().map(|l| l.body).collect(),
                    dynamic_links: World::touching_bodies(trial.contacts()),
                    taxels: [kin_set.len(), dyn_set.len()],
                    contact_distance: distance(&kin_set, &dyn_set, ALPHA),
                    dynamic_pad_forces: sensor.last.pad_force.iter().copied().filter(|&f| f > 0.0).collect(),
                })
            },
        );
        rows.extend(row.flatten());
    }
    Ok(rows)
}

/// The median of `values` (`None` when empty).
fn median(mut values: Vec<f32>) -> Option<f32> {
    values.sort_by(f32::total_cmp);
    values.get(values.len() / 2).copied()
}

/// A summary of agreement rows as text.
pub fn summary(object: &str, rows: &[AgreementRow]) -> String {
    let n = rows.len().max(1) as f64;
    let both = |f: &dyn Fn(&AgreementRow) -> bool| rows.iter().filter(|r| f(r)).count();
    let fc_same = both(&|r| (r.kinematic_epsilon > 0.0) == (r.dynamic_epsilon > 0.0));
    let above_same = both(&|r| (r.kinematic_epsilon > 0.1) == (r.dynamic_epsilon > 0.1));
    let links_same = both(&|r| r.kinematic_links == r.dynamic_links);
    let finite: Vec<f32> = rows
        .iter()
        .map(|r| r.contact_distance)
        .filter(|d| d.is_finite())
        .collect();
    let with_both = finite.len();
    let distance = median(finite).map_or("none".to_string(), |d| format!("{d:.1} mm"));
    let force = median(rows.iter().flat_map(|r| r.dynamic_pad_forces.iter().copied()).collect())
        .map_or("none".to_string(), |f| format!("{f:.1} N"));
    let taxels = |i: usize| rows.iter().map(|r| r.taxels[i]).sum::<usize>() as f64 / n;
    let eps = |f: &dyn Fn(&AgreementRow) -> f64| rows.iter().map(f).sum::<f64>() / n;
    format!(
        "{object}: {} pre-grasps; force closure agrees {:.0} %, epsilon > 0.1 agrees {:.0} %, same touching links {:.0} %; \
         mean epsilon kinematic {:.3} dynamic {:.3}; taxels kinematic {:.1} dynamic {:.1}; contact distance median {distance} ({with_both} of {} with contacts both ways); \
         dynamic pad force median {force}\n",
        rows.len(),
        100.0 * fc_same as f64 / n,
        100.0 * above_same as f64 / n,
        100.0 * links_same as f64 / n,
        eps(&|r| r.kinematic_epsilon),
        eps(&|r| r.dynamic_epsilon),
        taxels(0),
        taxels(1),
        rows.len()
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::builtin::builtin_hand;

    #[test]
    fn both_closings_of_the_same_pre_grasps_are_compared() {
        let hand = builtin_hand("barrett").unwrap();
        let rows = agreement(&hand, "bottle-m", 8, 1).unwrap();
        assert!(!rows.is_empty());
        let both = rows.iter().filter(|r| r.contact_distance.is_finite()).count();
        assert!(both > 0, "some grasps light taxels both ways: {rows:?}");
        assert!(rows.iter().any(|r| !r.dynamic_pad_forces.is_empty()));
        let text = summary("bottle-m", &rows);
        assert!(
            text.contains(&format!("({both} of {} with contacts both ways)", rows.len())),
            "{text}"
        );
        assert!(!text.contains("NaN"), "{text}");
        assert!(summary("none", &[]).contains("contact distance median none"));
    }
}
