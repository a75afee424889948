//! A trial that owns what it borrows: the scene, the hand, the objects and the skin layout live
//! in one value with the running [`Trial`] and its [`TactileSensor`], so a caller that keeps a
//! trial across calls (the Python module, the Gymnasium environments) holds a single owned
//! value. The borrows are checked by `self_cell`; no unsafe code here.

use rand_chacha::ChaCha8Rng;
use rapier3d::math::Pose;
use self_cell::self_cell;

use crate::model::builtin::resolve_scene;
use crate::model::scene::Scene;
use crate::model::{HandModel, ObjectModel};
use crate::sim::script::{Start, plan_start};
use crate::sim::trial::{Trial, TrialSetup};
use crate::tactile::layout::SkinLayout;
use crate::tactile::sensor::TactileSensor;

/// Everything a trial reads and never changes while it runs.
pub struct Models {
    /// The scene (its seed, object positions and settings).
    pub scene: Scene,
    /// The hand.
    pub hand: HandModel,
    /// The objects, in scene order.
    pub objects: Vec<ObjectModel>,
    /// The hand's taxel pads.
    pub layout: SkinLayout,
}

impl Models {
    /// Resolve a scene's hand and objects.
    pub fn of(scene: Scene) -> crate::Result<Models> {
        let (hand, objects) = resolve_scene(&scene)?;
        let layout = SkinLayout::new(&hand);
        Ok(Models {
            scene,
            hand,
            objects,
            layout,
        })
    }
}

self_cell!(
    struct SetupCell {
        owner: Models,
        #[covariant]
        dependent: TrialSetup,
    }
);

/// A running trial and the skin that reads it.
pub struct Live<'a> {
    /// The trial.
    pub trial: Trial<'a>,
    /// Its skin.
    pub sensor: TactileSensor<'a>,
    /// Where the approach started.
    pub start: Pose,
}

self_cell!(
    struct LiveCell {
        owner: SetupCell,
        #[covariant]
        dependent: Live,
    }
);

/// An owned trial: the models and the trial running on them.
pub struct Session {
    cell: LiveCell,
}

/// A start that failed, with the models given back.
pub struct Failed {
    /// The models, for another try.
    pub models: Models,
    /// Why the trial could not start, in words.
    pub reason: String,
}

fn setup_cell(models: Models) -> SetupCell {
    SetupCell::new(models, |m| TrialSetup {
        scene: &m.scene,
        hand: &m.hand,
        objects: &m.objects,
        record: false,
    })
}

impl Session {
    /// Plan a start as the CLI's trials do: a pre-grasp drawn from the scene's grasp family with
    /// `rng`, the approach distance back, clear of every object. The models come back either way.
    pub fn plan(models: Models, rng: &mut ChaCha8Rng) -> (Models, Result<Start, String>) {
        let cell = setup_cell(models);
        let planned = plan_start(cell.borrow_dependent(), rng).map_err(|r| format!("no valid pre-grasp: {}", r.reason));
        (cell.into_owner(), planned)
    }

    /// Build the trial with the palm frame at `x_w_palm` and the pre-shape `preshape`, fingers
    /// open, the objects at their scene positions; the skin's noise comes from `skin_seed`.
    pub fn build(models: Models, x_w_palm: Pose, preshape: &[f32], skin_seed: u64) -> Result<Session, Box<Failed>> {
        let built = LiveCell::try_new_or_recover(setup_cell(models), |cell| {
            let setup = cell.borrow_dependent();
            let m = cell.borrow_owner();
            let trial = Trial::new(setup, x_w_palm, preshape)?;
            let sensor = TactileSensor::new(&m.hand, &m.layout, m.scene.target, skin_seed, false);
            Ok::<_, String>(Live {
                trial,
                sensor,
                start: x_w_palm,
            })
        });
        match built {
            Ok(cell) => {
                let mut s = Session { cell };
                s.read_skin();
                Ok(s)
            }
            Err((cell, reason)) => Err(Box::new(Failed {
                models: cell.into_owner(),
                reason,
            })),
        }
    }

    /// [`Session::plan`] then [`Session::build`] at the planned start.
    pub fn start(models: Models, rng: &mut ChaCha8Rng, skin_seed: u64) -> Result<Session, Box<Failed>> {
        match Session::plan(models, rng) {
            (models, Ok(start)) => Session::build(models, start.x_w_palm, &start.pregrasp.preshape, skin_seed),
            (models, Err(reason)) => Err(Box::new(Failed { models, reason })),
        }
    }

    /// End the trial and take the models back.
    pub fn into_models(self) -> Models {
        self.cell.into_owner().into_owner()
    }

    /// The models the trial runs on.
    pub fn models(&self) -> &Models {
        self.cell.borrow_owner().borrow_owner()
    }

    /// The running trial and its skin, read-only.
    pub fn live(&self) -> &Live<'_> {
        self.cell.borrow_dependent()
    }

    /// Work on the running trial and its skin.
    pub fn with_live<R>(&mut self, f: impl for<'a> FnOnce(&Models, &mut Live<'a>) -> R) -> R {
        self.cell
            .with_dependent_mut(|setup, live| f(setup.borrow_owner(), live))
    }

    /// Read the skin from the trial's last step.
    pub fn read_skin(&mut self) {
        self.with_live(|_, live| live.sensor.read(&live.trial.view()));
    }
}
