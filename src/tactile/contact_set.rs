//! The contact set a grasp is looked up by: the activated taxels and, beyond the paper, one
//! point per hand link touching the object, all in the palm frame.

use super::TactileSensor;
use crate::sim::World;
use crate::sim::trial::Trial;

/// The contact set Algorithm 1 is asked with for the trial's grasp now: the activated taxels
/// (palm frame, m) and, `with_links`, one force-weighted point per hand link touching the
/// target ([`AdjustSettings::link_contacts`](crate::experience::adjust::AdjustSettings::link_contacts)).
pub fn contact_set(trial: &Trial, sensor: &TactileSensor, with_links: bool) -> Vec<[f32; 3]> {
    let mut set: Vec<[f32; 3]> = sensor.last.contacts.iter().map(|c| c.position).collect();
    if with_links {
        set.extend(link_contact_points(trial));
    }
    set
}

/// One force-weighted point per hand link touching the trial's target now, in the palm frame
/// (m): what [`AdjustSettings::link_contacts`](crate::experience::adjust::AdjustSettings::link_contacts)
/// adds to a dynamic grasp's taxels.
pub fn link_contact_points(trial: &Trial) -> Vec<[f32; 3]> {
    let to_palm = trial.palm_frame().inverse();
    let target = trial.setup().scene.target;
    World::link_contacts(trial.contacts())
        .iter()
        .filter(|l| l.object == target)
        .map(|l| {
            let p = to_palm.transform_point(l.point);
            [p.x, p.y, p.z]
        })
        .collect()
}
