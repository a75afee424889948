//! An experience database that owns its hand and keeps the Algorithm 1 adjusters it made, one
//! per search setting: what a long-lived caller (the Python module) asks again and again.
//! Making an adjuster is the costly part of a single adjustment when the contact sets include
//! the touching links (every grasp's link contacts are computed then).

use std::sync::Mutex;

use self_cell::self_cell;

use super::adjust::{AdjustSettings, Adjuster, Adjustment, Experience};
use super::kinematic::KinematicHand;
use crate::model::HandModel;
use crate::tactile::layout::SkinLayout;

/// The database and the hand it was built for.
pub struct Parts {
    /// The database.
    pub experience: Experience,
    /// Its hand.
    pub hand: HandModel,
    /// The hand's taxel pads.
    pub layout: SkinLayout,
}

self_cell!(
    struct HandCell {
        owner: Parts,
        #[covariant]
        dependent: KinematicHand,
    }
);

/// The adjusters made so far.
struct Adjusters<'a> {
    khand: &'a KinematicHand<'a>,
    made: Mutex<Vec<Adjuster<'a>>>,
}

self_cell!(
    struct AdjusterCell {
        owner: HandCell,
        #[not_covariant]
        dependent: Adjusters,
    }
);

/// An experience database with its hand, adjusting grasps with adjusters made once per setting.
pub struct OwnedExperience {
    cell: AdjusterCell,
}

impl OwnedExperience {
    /// Own `parts` (the database and its hand).
    pub fn new(parts: Parts) -> OwnedExperience {
        let hand = HandCell::new(parts, |p| KinematicHand::new(&p.hand, &p.layout));
        let cell = AdjusterCell::new(hand, |h| Adjusters {
            khand: h.borrow_dependent(),
            made: Mutex::new(Vec::new()),
        });
        OwnedExperience { cell }
    }

    /// The database and its hand.
    pub fn parts(&self) -> &Parts {
        self.cell.borrow_owner().borrow_owner()
    }

    /// Adjusters made so far.
    pub fn adjusters(&self) -> usize {
        self.cell
            .with_dependent(|_, a| a.made.lock().unwrap_or_else(|e| e.into_inner()).len())
    }

    /// Algorithm 1 on a grasp's contact set (`contacts`, palm frame) and selected DOFs, with the
    /// adjuster for `settings` (made on its first use, kept after).
    pub fn adjust(
        &self,
        settings: &AdjustSettings,
        contacts: &[[f32; 3]],
        dofs: &[f32],
        seed: u64,
    ) -> Result<Adjustment, String> {
        self.cell.with_dependent(|owner, a| {
            let experience = &owner.borrow_owner().experience;
            // A poisoned lock only means another call panicked; the adjusters are unchanged.
            let mut made = a.made.lock().unwrap_or_else(|e| e.into_inner());
            let i = match made.iter().position(|m| &m.settings == settings) {
                Some(i) => i,
                None => {
                    made.push(Adjuster::new(experience, a.khand, settings.clone())?);
                    made.len() - 1
                }
            };
            Ok(made[i].adjust(contacts, dofs, seed))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experience::build::{Shard, build, resolve_objects};
    use crate::experience::planner::PlanSettings;
    use crate::experience::store::Store;
    use crate::model::builtin::builtin_hand;

    #[test]
    fn an_adjuster_is_made_once_per_setting_and_adjusts_as_a_fresh_one() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("db.sqlite");
        let hand = builtin_hand("barrett").unwrap();
        let objects = resolve_objects(&["mug-m".to_string()]).unwrap();
        let plan = PlanSettings {
            samples: 300,
            ..PlanSettings::default()
        };
        build(&path, &hand, &objects, 1, &plan, Shard::ALL, &|_, _, _| {}).unwrap();
        let experience = Experience::load(&Store::open(&path).unwrap()).unwrap();
        assert!(!experience.is_empty());
        let layout = SkinLayout::new(&hand);
        let grasp = &experience.grasps[0];
        let contacts: Vec<[f32; 3]> = grasp.contacts.iter().map(|c| c.position).collect();
        let dofs = grasp.dofs.clone();
        let settings = AdjustSettings::default();
        let fresh = {
            let khand = KinematicHand::new(&hand, &layout);
            Adjuster::new(&experience, &khand, settings.clone())
                .unwrap()
                .adjust(&contacts, &dofs, 7)
        };

        let owned = OwnedExperience::new(Parts {
            experience,
            hand,
            layout,
        });
        let first = owned.adjust(&settings, &contacts, &dofs, 7).unwrap();
        let again = owned.adjust(&settings, &contacts, &dofs, 7).unwrap();
        assert_eq!(owned.adjusters(), 1, "the same setting reuses its adjuster");
        assert_eq!(first, fresh);
        assert_eq!(again, fresh);
        let links = AdjustSettings {
            link_contacts: true,
            ..settings
        };
        owned.adjust(&links, &contacts, &dofs, 7).unwrap();
        assert_eq!(owned.adjusters(), 2, "another setting, another adjuster");
    }
}
