//! Algorithm 1 of Dang & Allen: a hand adjustment from tactile experience. The actual grasp's
//! contacts find their k nearest stable grasps; around each neighbour the hand is perturbed
//! (wrist yaw, pitch, roll, approach depth, selected DOFs between the neighbour's and the actual
//! values), each perturbed grasp is synthesised on the neighbour's object with the kinematic
//! closing, and the perturbation whose contacts come closest to the actual ones (and closer than
//! the neighbour's own) locates the actual grasp relative to that stable one. The adjustment is
//! the inverse of that offset, in the current hand frame, with the neighbour's DOFs.

use std::time::{Duration, Instant};

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::math::{Pose, Rotation, Vector};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::distance::{ALPHA, ContactSet, distance};
use super::kinematic::{KinematicHand, KinematicParams, Target};
use super::knn::{KnnIndex, Neighbour};
use super::planner::PlanSettings;
use super::record::GraspRecord;
use super::store::Store;
use crate::error::{Error, Result};
use crate::model::scene::AdjustSpec;
use crate::model::{HandModel, ObjectModel, generated};
use crate::sim::script::trial_seed;

/// How far the Barrett's opened hand backs off and how far behind the goal its guarded approach
/// starts, m. The paper's 5 cm ("subject to change for different hands") knocks over or drops
/// the objects as the hand lets go. Measured at 5 cm and 1 cm: Figure 3, seed 1, 1.45x and
/// 1.59x the initial share of stable grasps after five adjustments; the episode benchmark,
/// seeds 1 and 2, experience adjustments 78 -> 82 % and 82 -> 84 % held after five.
pub const BACK_OFF: f32 = 0.01;

/// How Algorithm 1 searches.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AdjustSettings {
    /// Nearest neighbours searched around.
    pub k: usize,
    /// Selected-DOF values tried per neighbour, evenly from the actual grasp's to the
    /// neighbour's (both included when at least 2).
    pub dof_samples: usize,
    /// Perturbed grasps per neighbour, per DOF value: the neighbour's own pose at each DOF
    /// value, then a local search for the rest of `dof_samples * pose_samples`.
    pub pose_samples: usize,
    /// Largest wrist yaw perturbation (about the palm y axis), degrees.
    pub yaw_deg: f32,
    /// Largest wrist pitch perturbation (about the palm x axis), degrees.
    pub pitch_deg: f32,
    /// Largest roll perturbation (about the approach axis), degrees.
    pub roll_deg: f32,
    /// Largest approach-depth perturbation, m.
    pub depth: f32,
    /// How far behind a perturbed pose its guarded kinematic approach starts, m (the same
    /// back-off the dynamic world uses to apply an adjustment).
    pub reach: f32,
    /// Beyond the paper: a grasp's contact set is its activated taxels plus one point per hand
    /// link touching the object (palm frame), for the nearest-neighbour query and the
    /// localisation alike. The Barrett's taxels cover the palm and the fingertips only, and
    /// which links touch decides epsilon; off, the set is the paper's taxels alone.
    pub link_contacts: bool,
    /// Beyond the paper: only database grasps with at least this epsilon are searched as
    /// neighbours (0: all of them, the paper's). A grasp led toward a neighbour lands near it,
    /// not on it, so a neighbour barely above the stability threshold leaves no margin.
    pub neighbour_epsilon_min: f64,
}

impl Default for AdjustSettings {
    /// The paper's: the scene's `[adjust]` defaults ([`AdjustSpec`]) and the rest below.
    fn default() -> Self {
        AdjustSettings::from(&AdjustSpec::default())
    }
}

impl From<&AdjustSpec> for AdjustSettings {
    /// Algorithm 1's settings from a scene's `[adjust]` section, the rest at their defaults.
    fn from(spec: &AdjustSpec) -> Self {
        AdjustSettings {
            k: spec.k,
            dof_samples: 3,
            pose_samples: 8,
            yaw_deg: spec.yaw_deg,
            pitch_deg: spec.pitch_deg,
            roll_deg: spec.roll_deg,
            depth: spec.depth,
            reach: BACK_OFF,
            link_contacts: spec.link_contacts,
            neighbour_epsilon_min: 0.0,
        }
    }
}

/// A wrist perturbation in the hand frame: the palm turned by roll (approach axis z), yaw (y)
/// and pitch (x), then moved `depth` along its new approach axis.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Perturbation {
    /// Degrees about palm x.
    pub pitch_deg: f32,
    /// Degrees about palm y.
    pub yaw_deg: f32,
    /// Degrees about palm z.
    pub roll_deg: f32,
    /// Metres along the perturbed approach axis (positive: deeper).
    pub depth: f32,
}

impl Perturbation {
    /// The perturbed palm frame in the unperturbed one.
    pub fn offset(&self) -> Pose {
        let r = Rotation::from_rotation_z(self.roll_deg.to_radians())
            * Rotation::from_rotation_y(self.yaw_deg.to_radians())
            * Rotation::from_rotation_x(self.pitch_deg.to_radians());
        Pose::from_parts(r * Vector::new(0.0, 0.0, self.depth), r)
    }

    /// A perturbation uniform within the settings' ranges.
    pub fn draw(settings: &AdjustSettings, rng: &mut ChaCha8Rng) -> Perturbation {
        let mut u = |r: f32| if r > 0.0 { rng.random_range(-r..=r) } else { 0.0 };
        Perturbation {
            pitch_deg: u(settings.pitch_deg),
            yaw_deg: u(settings.yaw_deg),
            roll_deg: u(settings.roll_deg),
            depth: u(settings.depth),
        }
    }
}

/// A hand adjustment A = <p, o, s>: where the palm should go, in the current palm frame, and
/// the selected DOFs it should have there.
#[derive(Clone, Debug, PartialEq)]
pub struct Adjustment {
    /// The goal palm frame in the current palm frame (p, o): the inverse of the offset that
    /// located the actual grasp around a stable neighbour.
    pub goal: Pose,
    /// The selected DOF values at the goal (s).
    pub dofs: Vec<f32>,
    /// The neighbour the adjustment leads to: its position in the experience, `None` when no
    /// perturbation came closer than its neighbour (the adjustment is then the identity).
    pub neighbour: Option<usize>,
    /// Contact distance (mm) from the actual grasp to that neighbour.
    pub neighbour_distance: f32,
    /// Contact distance (mm) from the actual grasp to the best perturbed grasp.
    pub distance: f32,
    /// Perturbed grasps synthesised.
    pub evaluated: usize,
    /// Perturbed poses where the open hand could not approach or close (penetrating).
    pub blocked: usize,
}

impl Adjustment {
    /// Algorithm 1's initial A*: stay, keep the DOFs.
    pub fn identity(dofs: &[f32]) -> Adjustment {
        Adjustment {
            goal: Pose::IDENTITY,
            dofs: dofs.to_vec(),
            neighbour: None,
            neighbour_distance: f32::INFINITY,
            distance: f32::INFINITY,
            evaluated: 0,
            blocked: 0,
        }
    }

    /// Rotation angle of the adjustment, rad.
    pub fn angle(&self) -> f32 {
        self.goal.rotation.to_axis_angle().1.abs()
    }

    /// Translation of the adjustment, m.
    pub fn shift(&self) -> f32 {
        self.goal.translation.length()
    }
}

/// The grasps of a database ready for Algorithm 1: their records, the kNN index over their
/// contacts and the objects they were planned on.
pub struct Experience {
    /// Database ids, in index order.
    pub ids: Vec<u64>,
    /// The grasps, in index order.
    pub grasps: Vec<GraspRecord>,
    /// The hand the database was built for.
    pub hand: String,
    /// The kinematic closing the database was built with: perturbed grasps use the same.
    pub kinematic: KinematicParams,
    index: KnnIndex,
    objects: Vec<ObjectModel>,
    object_of: Vec<usize>,
}

impl Experience {
    /// Load every grasp of a database; its objects are rebuilt from their names.
    pub fn load(store: &Store) -> Result<Experience> {
        let meta = store.meta();
        let settings: PlanSettings = serde_json::from_str(&meta.settings)
            .map_err(|e| Error::invalid(store.path(), "meta.settings", e.to_string()))?;
        let stored = store.grasps()?;
        let ids = stored.iter().map(|s| s.id).collect();
        let grasps = stored.into_iter().map(|s| s.record).collect();
        Experience::from_grasps(ids, grasps, &meta.hand, settings.kinematic)
    }

    /// An experience from grasps in memory (`ids` one per grasp).
    pub fn from_grasps(
        ids: Vec<u64>,
        grasps: Vec<GraspRecord>,
        hand: &str,
        kinematic: KinematicParams,
    ) -> Result<Experience> {
        let mut objects: Vec<ObjectModel> = Vec::new();
        let mut object_of = Vec::with_capacity(grasps.len());
        for g in &grasps {
            let i = match objects.iter().position(|o| o.name == g.object) {
                Some(i) => i,
                None => {
                    let o = generated::build(&g.object).ok_or_else(|| Error::Unknown {
                        kind: "object",
                        name: g.object.clone(),
                        known: generated::names().join(", "),
                    })?;
                    objects.push(o);
                    objects.len() - 1
                }
            };
            object_of.push(i);
        }
        let index = KnnIndex::new(grasps.iter().map(ContactSet::from_record).collect(), ALPHA);
        Ok(Experience {
            ids,
            grasps,
            hand: hand.to_string(),
            kinematic,
            index,
            objects,
            object_of,
        })
    }

    /// The weight of the DOF term in the contact distance its neighbours are found by (mm per
    /// rad; [`ALPHA`] as loaded).
    pub fn alpha(&self) -> f32 {
        self.index.alpha()
    }

    /// The same experience searched with DOF weight `alpha` (the index rebuilt; milliseconds for
    /// a default database). Fails for a negative or non-finite `alpha`.
    pub fn with_alpha(&self, alpha: f32) -> Result<Experience> {
        if !(alpha.is_finite() && alpha >= 0.0) {
            return Err(Error::invalid(
                std::path::Path::new("<experience>"),
                "alpha",
                format!("must be finite and non-negative, not {alpha}"),
            ));
        }
        let sets = self.grasps.iter().map(ContactSet::from_record).collect();
        Ok(Experience {
            ids: self.ids.clone(),
            grasps: self.grasps.clone(),
            hand: self.hand.clone(),
            kinematic: self.kinematic,
            index: KnnIndex::new(sets, alpha),
            objects: self.objects.clone(),
            object_of: self.object_of.clone(),
        })
    }

    /// Number of grasps.
    pub fn len(&self) -> usize {
        self.grasps.len()
    }

    /// Whether there are no grasps.
    pub fn is_empty(&self) -> bool {
        self.grasps.is_empty()
    }

    /// The kNN index.
    pub fn index(&self) -> &KnnIndex {
        &self.index
    }
}

/// A database grasp's palm frame in its object's frame.
pub fn record_pose(r: &GraspRecord) -> Pose {
    let p = r.pose;
    Pose::from_parts(
        Vector::new(p[0], p[1], p[2]),
        Rotation::from_xyzw(p[3], p[4], p[5], p[6]).normalize(),
    )
}

/// The pre-shape (one value per actuator) with the selected DOFs at `dofs` and every other
/// actuator at its default.
pub fn preshape_with_dofs(hand: &HandModel, dofs: &[f32]) -> Vec<f32> {
    let mut pre: Vec<f32> = hand.actuators.iter().map(|a| a.preshape).collect();
    for (&a, &v) in hand.selected_dofs.iter().zip(dofs) {
        let [lo, hi] = hand.actuators[a].preshape_range;
        pre[a] = v.clamp(lo.min(hi), hi.max(lo));
    }
    pre
}

/// One point per hand link touching the object (`links`, object frame), in the palm frame at
/// `x_o_palm`: what [`AdjustSettings::link_contacts`] adds to a kinematic grasp's contact set.
pub fn link_points(links: &[super::kinematic::LinkTouch], x_o_palm: Pose) -> Vec<[f32; 3]> {
    let to_palm = x_o_palm.inverse();
    links
        .iter()
        .map(|l| {
            let p = to_palm.transform_point(l.point);
            [p.x, p.y, p.z]
        })
        .collect()
}

/// The contact sets of `experience`'s grasps `members` with their touching links added: each
/// grasp is closed again kinematically at its pose on its object (the closing is deterministic,
/// so these are the links the planner saw), its link points appended to its taxel contacts.
/// `targets`: the experience's objects, prepared in its order.
fn sets_with_links(
    experience: &Experience,
    khand: &KinematicHand,
    targets: &[Target],
    members: &[usize],
) -> Vec<ContactSet> {
    let kin = &experience.kinematic;
    members
        .par_iter()
        .map(|&i| {
            let rec = &experience.grasps[i];
            let x = record_pose(rec);
            let mut points: Vec<[f32; 3]> = rec.contacts.iter().map(|c| c.position).collect();
            let preshape = preshape_with_dofs(khand.hand, &rec.dofs);
            if let Ok(g) = khand.close(&targets[experience.object_of[i]], x, &preshape, kin) {
                points.extend(link_points(&g.links, x));
            }
            ContactSet::from_positions(&points, &rec.dofs)
        })
        .collect()
}

/// The neighbours Algorithm 1 searches when they are not the experience's own index: the
/// grasps with [`AdjustSettings::neighbour_epsilon_min`], their sets with
/// [`AdjustSettings::link_contacts`]' link points.
struct OwnIndex {
    index: KnnIndex,
    /// The experience position of each of the index's grasps.
    members: Vec<usize>,
}

/// The best perturbation found around one neighbour.
struct Local {
    distance: f32,
    /// The reached perturbed palm frame in the neighbour's palm frame.
    offset: Pose,
    evaluated: usize,
    blocked: usize,
}

/// Where Algorithm 1's time went (wall time of the calling thread).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AdjustTiming {
    /// The k-nearest-neighbour query.
    pub knn: Duration,
    /// The perturbed grasps synthesised around the neighbours (in parallel).
    pub search: Duration,
}

/// Algorithm 1 over an experience, for one hand.
pub struct Adjuster<'a> {
    experience: &'a Experience,
    khand: &'a KinematicHand<'a>,
    targets: Vec<Target<'a>>,
    /// The index searched with [`AdjustSettings::link_contacts`] or a neighbour epsilon
    /// threshold (the experience's own without either).
    own: Option<OwnIndex>,
    /// The search settings.
    pub settings: AdjustSettings,
}

impl<'a> Adjuster<'a> {
    /// An adjuster over `experience` for `khand` (the database's hand).
    pub fn new(
        experience: &'a Experience,
        khand: &'a KinematicHand<'a>,
        settings: AdjustSettings,
    ) -> std::result::Result<Self, String> {
        if khand.hand.name != experience.hand {
            return Err(format!(
                "the experience was built for hand '{}', not '{}'",
                experience.hand, khand.hand.name
            ));
        }
        let targets: Vec<Target> = experience
            .objects
            .iter()
            .map(|o| Target::new(o, experience.kinematic.support))
            .collect();
        let members: Vec<usize> = (0..experience.len())
            .filter(|&i| experience.grasps[i].epsilon >= settings.neighbour_epsilon_min)
            .collect();
        let own = (settings.link_contacts || members.len() < experience.len()).then(|| {
            let sets = if settings.link_contacts {
                sets_with_links(experience, khand, &targets, &members)
            } else {
                members
                    .iter()
                    .map(|&i| ContactSet::from_record(&experience.grasps[i]))
                    .collect()
            };
            OwnIndex {
                index: KnnIndex::new(sets, experience.alpha()),
                members,
            }
        });
        Ok(Adjuster {
            experience,
            khand,
            targets,
            own,
            settings,
        })
    }

    /// The kinematic hand and closing the perturbed grasps are made with (the database's).
    pub fn kinematic(&self) -> (&KinematicHand<'a>, KinematicParams) {
        (self.khand, self.experience.kinematic)
    }

    /// The adjustment for an actual grasp with contact set `contacts` (palm frame, m: its
    /// activated taxels, and with [`AdjustSettings::link_contacts`] one point per touching link)
    /// and selected DOFs `dofs`. Every random draw comes from `seed`; the result does not depend on
    /// the thread count. A grasp without contacts gets the identity.
    pub fn adjust(&self, contacts: &[[f32; 3]], dofs: &[f32], seed: u64) -> Adjustment {
        self.adjust_timed(contacts, dofs, seed).0
    }

    /// [`Adjuster::adjust`], with the wall time of its nearest-neighbour search and of its
    /// local search around the neighbours.
    pub fn adjust_timed(&self, contacts: &[[f32; 3]], dofs: &[f32], seed: u64) -> (Adjustment, AdjustTiming) {
        let mut timing = AdjustTiming::default();
        let actual = ContactSet::from_positions(contacts, dofs);
        let mut best = Adjustment::identity(dofs);
        if actual.is_empty() || self.experience.is_empty() {
            return (best, timing);
        }
        let started = Instant::now();
        let neighbours = self.neighbours(&actual);
        timing.knn = started.elapsed();
        let started = Instant::now();
        let locals: Vec<Local> = neighbours
            .par_iter()
            .enumerate()
            .map(|(rank, n)| self.localise(&actual, n.index, n.distance, trial_seed(seed, rank)))
            .collect();
        timing.search = started.elapsed();
        let mut min = f32::INFINITY;
        for (n, l) in neighbours.iter().zip(locals) {
            best.evaluated += l.evaluated;
            best.blocked += l.blocked;
            // Algorithm 1, line 11: closer than the neighbour itself and than any so far.
            if l.distance < n.distance && l.distance < min {
                min = l.distance;
                best.goal = l.offset.inverse();
                best.dofs = self.experience.grasps[n.index].dofs.clone();
                best.neighbour = Some(n.index);
                best.neighbour_distance = n.distance;
                best.distance = l.distance;
            }
        }
        (best, timing)
    }

    /// The k nearest grasps Algorithm 1 searches around, nearest first, by their experience
    /// positions.
    fn neighbours(&self, actual: &ContactSet) -> Vec<Neighbour> {
        match &self.own {
            Some(own) => own
                .index
                .query(actual, self.settings.k, None)
                .into_iter()
                .map(|n| Neighbour {
                    index: own.members[n.index],
                    ..n
                })
                .collect(),
            None => self.experience.index.query(actual, self.settings.k, None),
        }
    }

    /// Perturb the hand around neighbour `i` and find the perturbed grasp closest to `actual`:
    /// first the neighbour's own pose at every DOF value, then a local search that draws
    /// perturbations around the closest so far, shrinking from the full ranges to a quarter.
    fn localise(&self, actual: &ContactSet, i: usize, neighbour_distance: f32, seed: u64) -> Local {
        let s = &self.settings;
        let rec = &self.experience.grasps[i];
        let target = &self.targets[self.experience.object_of[i]];
        let kin = &self.experience.kinematic;
        let x_i = record_pose(rec);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let dof_list = dof_steps(&actual.dofs, &rec.dofs, s.dof_samples);
        let preshapes: Vec<Vec<f32>> = dof_list
            .iter()
            .map(|d| preshape_with_dofs(self.khand.hand, d))
            .collect();
        let mut local = Local {
            distance: neighbour_distance,
            offset: Pose::IDENTITY,
            evaluated: 0,
            blocked: 0,
        };
        let mut found = false;
        // The closest perturbation so far, closer than the neighbour or not: where the search goes on.
        let mut current: Option<(f32, Perturbation, usize)> = None;
        let mut try_one =
            |p: Perturbation, k: usize, local: &mut Local, current: &mut Option<(f32, Perturbation, usize)>| {
                let goal = x_i * p.offset();
                let grasp = self
                    .khand
                    .approach_and_close(target, goal, &preshapes[k], s.reach, kin)
                    .and_then(|(x, g)| g.ok().map(|g| (x, g)));
                let Some((x, g)) = grasp else {
                    local.blocked += 1;
                    return;
                };
                local.evaluated += 1;
                let mut positions: Vec<[f32; 3]> = g.contacts.iter().map(|c| c.position).collect();
                if s.link_contacts {
                    positions.extend(link_points(&g.links, x));
                }
                let d = distance(
                    &ContactSet::from_positions(&positions, &dof_list[k]),
                    actual,
                    self.experience.alpha(),
                );
                if current.is_none_or(|c| d < c.0) {
                    *current = Some((d, p, k));
                }
                if d < local.distance {
                    local.distance = d;
                    local.offset = x_i.inverse() * x;
                    found = true;
                }
            };
        for k in 0..dof_list.len() {
            try_one(Perturbation::default(), k, &mut local, &mut current);
        }
        let budget = (s.dof_samples * s.pose_samples).saturating_sub(dof_list.len());
        for it in 0..budget {
            let scale = 1.0 - 0.75 * it as f32 / budget.max(1) as f32;
            let step = Perturbation::draw(s, &mut rng);
            let (base, mut k) = current.map_or((Perturbation::default(), 0), |c| (c.1, c.2));
            // Now and then another DOF value, so the search is not stuck on the first one.
            if dof_list.len() > 1 && rng.random_range(0..3) == 0 {
                k = rng.random_range(0..dof_list.len());
            }
            let p = Perturbation {
                pitch_deg: base.pitch_deg + step.pitch_deg * scale,
                yaw_deg: base.yaw_deg + step.yaw_deg * scale,
                roll_deg: base.roll_deg + step.roll_deg * scale,
                depth: base.depth + step.depth * scale,
            };
            if !dof_list.is_empty() {
                try_one(p, k, &mut local, &mut current);
            }
        }
        // Without any perturbation closer than the neighbour, report the counts alone.
        if !found {
            local.distance = f32::INFINITY;
        }
        local
    }
}

/// `count` DOF vectors evenly from `from` to `to` (both included when `count >= 2`; `to` alone
/// when 1 or when both are the same).
pub fn dof_steps(from: &[f32], to: &[f32], count: usize) -> Vec<Vec<f32>> {
    if count > 0 && from == to {
        return vec![to.to_vec()];
    }
    match count {
        0 => Vec::new(),
        1 => vec![to.to_vec()],
        _ => (0..count)
            .map(|j| {
                let u = j as f32 / (count - 1) as f32;
                from.iter().zip(to).map(|(a, b)| a + (b - a) * u).collect()
            })
            .collect(),
    }
}

/// Where an adjustment sends the palm: the goal palm frame in the lab, from the palm frame of
/// the grasp it adjusts.
pub fn adjusted_palm(x_w_palm: Pose, adjustment: &Adjustment) -> Pose {
    x_w_palm * adjustment.goal
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experience::planner::{PlanSettings, SampleOutcome, plan_sample};
    use crate::model::builtin::builtin_hand;
    use crate::tactile::SkinLayout;
    use std::f32::consts::FRAC_PI_2;

    #[test]
    fn scene_adjust_section_converts_to_algorithm_1_settings() {
        // The scene's defaults are the paper's and the database's alpha.
        assert_eq!(AdjustSpec::default().alpha, ALPHA);
        let spec = AdjustSpec {
            k: 3,
            pitch_deg: 5.0,
            yaw_deg: 6.0,
            roll_deg: 7.0,
            depth: 0.01,
            alpha: 50.0,
            link_contacts: true,
        };
        let s = AdjustSettings::from(&spec);
        assert_eq!(
            (s.k, s.pitch_deg, s.yaw_deg, s.roll_deg, s.depth),
            (3, 5.0, 6.0, 7.0, 0.01)
        );
        assert!(s.link_contacts);
        let d = AdjustSettings::default();
        assert_eq!((d.k, d.dof_samples, d.pose_samples, d.roll_deg), (5, 3, 8, 30.0));
        assert_eq!((d.reach, d.neighbour_epsilon_min), (BACK_OFF, 0.0));
    }

    /// Kept planner grasps on bottle-s.
    fn stable_grasps(hand: &HandModel, khand: &KinematicHand, n: usize) -> Vec<GraspRecord> {
        let obj = generated::build("bottle-s").unwrap();
        let settings = PlanSettings::default();
        let target = Target::new(&obj, settings.kinematic.support);
        let _ = hand;
        (0..400)
            .filter_map(|i| match plan_sample(khand, &target, &settings, 3, i) {
                SampleOutcome::Kept(r) => Some(*r),
                _ => None,
            })
            .take(n)
            .collect()
    }

    #[test]
    fn algorithm_1_leads_a_perturbed_grasp_back_toward_its_stable_neighbour() {
        let hand = builtin_hand("barrett").unwrap();
        let layout = SkinLayout::new(&hand);
        let khand = KinematicHand::new(&hand, &layout);
        let grasps = stable_grasps(&hand, &khand, 10);
        assert!(grasps.len() >= 3, "bottle-s keeps grasps");
        let settings = AdjustSettings {
            pose_samples: 12,
            ..AdjustSettings::default()
        };
        let mut closer = 0;
        let mut tried = 0;
        for (gi, g) in grasps.iter().enumerate() {
            // One stable grasp in the experience; the actual grasp is it perturbed.
            let exp =
                Experience::from_grasps(vec![1], vec![g.clone()], &hand.name, KinematicParams::default()).unwrap();
            let adjuster = Adjuster::new(&exp, &khand, settings.clone()).unwrap();
            let obj = generated::build(&g.object).unwrap();
            let target = Target::new(&obj, false);
            let x_i = record_pose(g);
            let p = Perturbation {
                pitch_deg: 4.0,
                yaw_deg: -3.0,
                roll_deg: 8.0,
                depth: 0.0,
            };
            let preshape = preshape_with_dofs(&hand, &g.dofs);
            let kin = KinematicParams::default();
            let Some(x_actual) = khand.approach(&target, x_i * p.offset(), &preshape, settings.reach, &kin) else {
                continue;
            };
            let actual = khand.close(&target, x_actual, &preshape, &kin).unwrap();
            if actual.contacts.is_empty() {
                continue;
            }
            tried += 1;
            let positions: Vec<[f32; 3]> = actual.contacts.iter().map(|c| c.position).collect();
            let adj = adjuster.adjust(&positions, &g.dofs, gi as u64);
            assert!(adj.evaluated > 0 && adj.evaluated + adj.blocked <= 3 * 12);
            if adj.neighbour.is_some() {
                assert!(adj.distance < adj.neighbour_distance, "{adj:?}");
                assert_eq!(adj.dofs, g.dofs, "the adjustment takes the neighbour's DOFs");
            }
            // The adjusted grasp's contacts are nearer the stable grasp's than the actual ones
            // (poses are not comparable: a bottle turned about its axis gives the same contacts).
            let pre = preshape_with_dofs(&hand, &adj.dofs);
            let after = khand
                .approach(&target, adjusted_palm(x_actual, &adj), &pre, settings.reach, &kin)
                .and_then(|x| khand.close(&target, x, &pre, &kin).ok());
            let stable = ContactSet::from_record(g);
            let before = distance(&ContactSet::from_positions(&positions, &g.dofs), &stable, ALPHA);
            if let Some(a) = after {
                let pos: Vec<[f32; 3]> = a.contacts.iter().map(|c| c.position).collect();
                let d = distance(&ContactSet::from_positions(&pos, &adj.dofs), &stable, ALPHA);
                eprintln!(
                    "grasp {gi}: contact distance to the stable grasp {before:.1} mm -> {d:.1} mm (search {:.1} vs neighbour {:.1}, {} evaluated)",
                    adj.distance, adj.neighbour_distance, adj.evaluated
                );
                if d < before {
                    closer += 1;
                }
            }
        }
        eprintln!("{closer} of {tried} adjusted grasps came closer to the stable one");
        assert!(tried >= 4, "perturbed grasps with contacts: {tried}");
        assert!(
            closer * 2 >= tried && closer >= 3,
            "{closer} of {tried} adjusted grasps came closer to the stable one"
        );
    }

    #[test]
    fn link_points_are_the_touching_links_in_the_palm_frame() {
        let touch = |x: f32| super::super::kinematic::LinkTouch {
            body: 1,
            point: Vector::new(x, 0.0, 0.0),
            normal: Vector::X,
            distance: 0.0,
        };
        // The palm 10 cm up the object's x axis, turned a quarter about z.
        let x_o_palm = Pose::from_parts(Vector::new(0.1, 0.0, 0.0), Rotation::from_rotation_z(FRAC_PI_2));
        let p = link_points(&[touch(0.1), touch(0.2)], x_o_palm);
        assert_eq!(p.len(), 2);
        assert!(p[0].iter().all(|v| v.abs() < 1e-6), "{p:?}");
        // 10 cm further along object x is 10 cm along palm -y.
        assert!(
            (p[1][0]).abs() < 1e-6 && (p[1][1] + 0.1).abs() < 1e-6 && p[1][2].abs() < 1e-6,
            "{p:?}"
        );
    }

    #[test]
    fn a_neighbour_epsilon_threshold_searches_only_the_grasps_above_it() {
        let hand = builtin_hand("barrett").unwrap();
        let layout = SkinLayout::new(&hand);
        let khand = KinematicHand::new(&hand, &layout);
        let grasps = stable_grasps(&hand, &khand, 16);
        let mut eps: Vec<f64> = grasps.iter().map(|g| g.epsilon).collect();
        eps.sort_by(f64::total_cmp);
        let threshold = eps[eps.len() / 2];
        let ids = (0..grasps.len() as u64).collect();
        let exp = Experience::from_grasps(ids, grasps, "barrett", KinematicParams::default()).unwrap();
        for link_contacts in [false, true] {
            let settings = AdjustSettings {
                neighbour_epsilon_min: threshold,
                link_contacts,
                ..AdjustSettings::default()
            };
            let adjuster = Adjuster::new(&exp, &khand, settings).unwrap();
            let own = adjuster.own.as_ref().expect("a threshold gets its own index");
            assert!(own.members.len() < exp.len() && !own.members.is_empty());
            let mut shifted = false;
            for (j, g) in exp.grasps.iter().enumerate() {
                let found = adjuster.neighbours(&ContactSet::from_record(g));
                assert!(!found.is_empty());
                assert!(
                    found.iter().all(|n| exp.grasps[n.index].epsilon >= threshold),
                    "only grasps at or above the threshold"
                );
                // A member finds itself first, by its experience position.
                if g.epsilon >= threshold && !link_contacts {
                    assert_eq!(found[0].index, j);
                    assert!(found[0].distance < 1e-3);
                    shifted |= own.members.iter().position(|&m| m == j) != Some(j);
                }
            }
            assert!(link_contacts || shifted, "some member sits elsewhere in the own index");
        }
        // Without a threshold or links the experience's own index serves.
        let plain = Adjuster::new(&exp, &khand, AdjustSettings::default()).unwrap();
        assert!(plain.own.is_none());
    }

    #[test]
    fn with_link_contacts_the_search_and_the_localisation_both_see_the_links() {
        let hand = builtin_hand("barrett").unwrap();
        let layout = SkinLayout::new(&hand);
        let khand = KinematicHand::new(&hand, &layout);
        let grasps = stable_grasps(&hand, &khand, 3);
        let g = grasps[0].clone();
        let exp = Experience::from_grasps(vec![1], vec![g.clone()], &hand.name, KinematicParams::default()).unwrap();
        let settings = AdjustSettings {
            link_contacts: true,
            ..AdjustSettings::default()
        };
        let adjuster = Adjuster::new(&exp, &khand, settings).unwrap();
        // The grasp closed again where it was planned: the record's taxels, and its links.
        let obj = generated::build(&g.object).unwrap();
        let target = Target::new(&obj, false);
        let kin = KinematicParams::default();
        let x = record_pose(&g);
        let again = khand
            .close(&target, x, &preshape_with_dofs(&hand, &g.dofs), &kin)
            .unwrap();
        // The same grasp, to the rounding of the stored pose.
        assert_eq!(again.contacts.len(), g.contacts.len());
        for (a, b) in again.contacts.iter().zip(&g.contacts) {
            let d: f32 = (0..3).map(|k| (a.position[k] - b.position[k]).powi(2)).sum();
            assert!(d.sqrt() < 1e-4, "{a:?} {b:?}");
        }
        assert!(again.links.len() >= 2, "{:?}", again.links);
        let mut with_links: Vec<[f32; 3]> = g.contacts.iter().map(|c| c.position).collect();
        with_links.extend(link_points(&again.links, x));
        // The index holds the grasp's links: the same set is at distance 0 from it.
        let found =
            adjuster
                .own
                .as_ref()
                .unwrap()
                .index
                .query(&ContactSet::from_positions(&with_links, &g.dofs), 1, None);
        assert!(found[0].distance < 1e-3, "{found:?}");
        let taxels_only = exp
            .index()
            .query(&ContactSet::from_positions(&with_links, &g.dofs), 1, None);
        assert!(
            taxels_only[0].distance > 1.0,
            "without links it is not: {taxels_only:?}"
        );
        // The same grasp with another spread: the localisation's first tries include the
        // neighbour's own pose at the actual spread, whose set (links included) is the actual one.
        let spread = [(g.dofs[0] + 0.3).min(3.0)];
        let pre = preshape_with_dofs(&hand, &spread);
        let reached = khand.approach(&target, x, &pre, adjuster.settings.reach, &kin).unwrap();
        let actual = khand.close(&target, reached, &pre, &kin).unwrap();
        let mut set: Vec<[f32; 3]> = actual.contacts.iter().map(|c| c.position).collect();
        set.extend(link_points(&actual.links, reached));
        let adj = adjuster.adjust(&set, &spread, 7);
        assert!(adj.neighbour.is_some(), "{adj:?}");
        assert!(adj.distance < 1e-3, "the actual grasp found exactly: {adj:?}");
    }

    #[test]
    fn a_grasp_without_contacts_or_experience_gets_the_identity() {
        let hand = builtin_hand("barrett").unwrap();
        let layout = SkinLayout::new(&hand);
        let khand = KinematicHand::new(&hand, &layout);
        let exp = Experience::from_grasps(vec![], vec![], &hand.name, KinematicParams::default()).unwrap();
        let adjuster = Adjuster::new(&exp, &khand, AdjustSettings::default()).unwrap();
        let adj = adjuster.adjust(&[[0.0, 0.0, 0.1]], &[0.3], 1);
        assert_eq!(adj, Adjustment::identity(&[0.3]));
        let other = Experience::from_grasps(vec![], vec![], "parallel-jaw", KinematicParams::default()).unwrap();
        assert!(Adjuster::new(&other, &khand, AdjustSettings::default()).is_err());
    }

    fn close(a: Pose, b: Pose) -> bool {
        (a.translation - b.translation).length() < 1e-5 && a.rotation.angle_between(b.rotation) < 1e-4
    }

    #[test]
    fn applying_the_adjustment_to_the_perturbed_grasp_lands_on_the_neighbour() {
        // A neighbour somewhere on an object, a perturbation of it: the actual grasp.
        let x_i = Pose::from_parts(
            Vector::new(0.02, -0.05, 0.11),
            Rotation::from_rotation_y(1.1) * Rotation::from_rotation_z(0.3),
        );
        let p = Perturbation {
            pitch_deg: 7.0,
            yaw_deg: -11.0,
            roll_deg: 23.0,
            depth: 0.012,
        };
        let x_actual = x_i * p.offset();
        let adj = Adjustment {
            goal: (x_i.inverse() * x_actual).inverse(),
            ..Adjustment::identity(&[0.0])
        };
        assert!(close(adjusted_palm(x_actual, &adj), x_i));
        // And the adjustment is the perturbation undone, whatever frame the object is in.
        let x_wo = Pose::from_parts(Vector::new(0.4, 0.1, 0.7), Rotation::from_rotation_z(2.0));
        assert!(close(adjusted_palm(x_wo * x_actual, &adj), x_wo * x_i));
        assert!((adj.angle() - p.offset().rotation.to_axis_angle().1.abs()).abs() < 1e-5);
        assert!(adj.shift() > 0.0);
    }

    #[test]
    fn a_perturbation_moves_along_its_own_approach_axis() {
        let p = Perturbation {
            pitch_deg: 90.0,
            depth: 0.01,
            ..Perturbation::default()
        };
        let x = p.offset();
        // Pitch 90 degrees about x turns z into -y.
        assert!((x.translation - Vector::new(0.0, -0.01, 0.0)).length() < 1e-6);
        assert!(close(Perturbation::default().offset(), Pose::IDENTITY));
    }

    #[test]
    fn dof_steps_run_from_the_actual_to_the_neighbour() {
        assert_eq!(dof_steps(&[0.0], &[1.0], 3), vec![vec![0.0], vec![0.5], vec![1.0]]);
        assert_eq!(dof_steps(&[0.0], &[1.0], 1), vec![vec![1.0]]);
        assert!(dof_steps(&[0.0], &[1.0], 0).is_empty());
        assert_eq!(dof_steps(&[0.5], &[0.5], 3), vec![vec![0.5]]);
    }
}
