//! The trial the viewer shows, simulated on a worker thread exactly as `grasplab run` simulates
//! it (the same `run_trial`, seed and skin), but paced: every physics step spends one step of a
//! budget the window grants (by playback speed, one at a time when single-stepping, none when
//! paused), so the physics never runs ahead of what is shown. The worker publishes the world,
//! the skin and the stability estimate after every step; the window takes the latest.

use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;

use crate::assess::{TrialReport, grasp_quality};
use crate::episode::watch::{EpisodeWatch, StepLog, WatchHook};
use crate::episode::{EpisodeContext, EpisodeResult, EpisodeSettings, Method, run_episode, start_on_scene};
use crate::experience::adjust::{Adjuster, Experience};
use crate::experience::kinematic::KinematicHand;
use crate::model::scene::{ApproachStop, Scene};
use crate::model::{HandModel, ObjectModel};
use crate::quality::QualityResult;
use crate::sim::trial::{Flow, Phase, StepView, TrialSetup};
use crate::sim::world::{HandContact, Snapshot};
use crate::sim::{run_trial, trial_seed};
use crate::stability::StabilityModel;
use crate::tactile::{SkinLayout, TactileSensor};

/// Everything one trial needs: the scene as tuned, its models and the trial's index.
#[derive(Clone)]
pub struct Job {
    /// The scene.
    pub scene: Scene,
    /// Its hand.
    pub hand: Arc<HandModel>,
    /// Its objects.
    pub objects: Arc<Vec<ObjectModel>>,
    /// Which trial of the scene (its seed follows from the scene's seed and this, as in `run`).
    pub trial: usize,
    /// The stability classifier to run on every close sample, if any.
    pub model: Option<Arc<StabilityModel>>,
    /// Run a blind-grasping episode (close, verdict, adjust, up to N times) instead of one trial.
    pub episode: Option<EpisodeJob>,
}

/// An episode instead of a single trial, as `grasplab run --episode` runs it.
#[derive(Clone)]
pub struct EpisodeJob {
    /// How grasps that are not stable are adjusted.
    pub method: Method,
    /// Adjustments at most.
    pub attempts: usize,
    /// The experience database (for the experience methods).
    pub experience: Option<Arc<Experience>>,
}

/// The world and skin after one step.
#[derive(Clone)]
pub struct Live {
    /// The world, lab frame.
    pub snapshot: Snapshot,
    /// Every taxel's reading, kPa (layout order).
    pub taxels: Vec<f32>,
    /// Joint positions.
    pub joints: Vec<f32>,
    /// Solver contacts between the hand and the target.
    pub contacts: Vec<HandContact>,
    /// Trial step (1 after the first).
    pub step: usize,
    /// Simulated time, s.
    pub time: f32,
    /// Phase.
    pub phase: Phase,
    /// Epsilon of the grasp as it is now (computed while closing, every few steps).
    pub quality: Option<QualityResult>,
}

/// What the worker has published.
#[derive(Default)]
struct Shared {
    /// Steps the worker may still take.
    budget: u64,
    /// End the current trial as fast as possible (no waiting), and drop its result.
    abort: bool,
    /// Stop granting at the first step of each new phase.
    pause_at_phase: bool,
    /// Set when a phase boundary paused the trial; the window reads and clears it.
    paused_at_phase: bool,
    /// Counts jobs: a result belongs to the job it was made for.
    job: u64,
    live: Option<Live>,
    fresh: bool,
    log: Vec<StepLog>,
    finished: Option<TrialReport>,
    episode: Option<EpisodeResult>,
    /// The worker is waiting for budget, or for a job.
    idle: bool,
    error: Option<String>,
}

type Sync2 = Arc<(Mutex<Shared>, Condvar)>;

fn lock(s: &Sync2) -> MutexGuard<'_, Shared> {
    // A panic on the worker poisons the lock; what it left is still worth showing.
    s.0.lock().unwrap_or_else(|p| p.into_inner())
}

/// The worker thread and what it shares with the window.
pub struct Player {
    shared: Sync2,
    jobs: Option<Sender<(u64, Job)>>,
    thread: Option<JoinHandle<()>>,
    next_job: u64,
}

/// Steps between epsilon updates while closing (a few per frame at real time).
const QUALITY_EVERY: usize = 8;

/// Sees every step of a paced trial after the skin and estimator: publishes, then waits for
/// budget.
struct Pacer<'a> {
    shared: &'a Sync2,
    job: u64,
    scene: &'a Scene,
    objects: &'a [ObjectModel],
    last_phase: Option<Phase>,
    quality: Option<QualityResult>,
}

impl Pacer<'_> {
    /// Wait until a step may be taken (or the trial is aborted); take it from the budget.
    fn wait_for_budget(&self) -> bool {
        let (_, cv) = &**self.shared;
        let mut s = lock(self.shared);
        while s.budget == 0 && !s.abort {
            s.idle = true;
            cv.notify_all();
            s = cv.wait(s).unwrap_or_else(|p| p.into_inner());
        }
        s.idle = false;
        if s.abort {
            return false;
        }
        s.budget -= 1;
        true
    }
}

impl WatchHook for Pacer<'_> {
    fn after_step(&mut self, view: &StepView, frame: &crate::tactile::TactileFrame, log: &mut Vec<StepLog>) -> Flow {
        if lock(self.shared).abort {
            return Flow::Stop;
        }
        let closing = view.phase == Phase::Close;
        if closing && (view.step.is_multiple_of(QUALITY_EVERY) || self.last_phase != Some(Phase::Close)) {
            let target = self.scene.target;
            self.quality = grasp_quality(
                self.scene,
                &self.objects[target],
                view.world.object_pose(target),
                view.contacts,
            );
        }
        let new_phase = self.last_phase.is_some_and(|p| p != view.phase);
        self.last_phase = Some(view.phase);
        let live = Live {
            snapshot: view.world.snapshot(),
            taxels: frame.values.clone(),
            joints: view.joints.to_vec(),
            contacts: view.contacts.to_vec(),
            step: view.step,
            time: view.time,
            phase: view.phase,
            quality: self.quality.clone(),
        };
        {
            let mut s = lock(self.shared);
            if s.job != self.job {
                return Flow::Stop;
            }
            s.log.append(log);
            s.live = Some(live);
            s.fresh = true;
            if new_phase && s.pause_at_phase {
                s.budget = 0;
                s.paused_at_phase = true;
            }
        }
        if !self.wait_for_budget() {
            return Flow::Stop;
        }
        Flow::Continue
    }
}

/// What a paced job produced.
enum Produced {
    Trial(TrialReport),
    Episode(EpisodeResult),
}

fn work(shared: Sync2, jobs: Receiver<(u64, Job)>) {
    while let Ok((id, job)) = jobs.recv() {
        {
            let mut s = lock(&shared);
            if s.job != id {
                continue; // a newer job is already queued
            }
            s.abort = false;
        }
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| simulate(&shared, id, &job)));
        let mut s = lock(&shared);
        if s.job == id {
            match outcome {
                Ok(Some(Produced::Trial(report))) => s.finished = Some(report),
                Ok(Some(Produced::Episode(result))) => s.episode = Some(result),
                Ok(None) => {}
                Err(_) => s.error = Some(format!("trial {} stopped with an internal error", job.trial)),
            }
            s.idle = true;
        }
        shared.1.notify_all();
    }
}

/// Run one paced trial or episode; `None` when it was aborted.
fn simulate(shared: &Sync2, id: u64, job: &Job) -> Option<Produced> {
    let (scene, hand, objects) = (&job.scene, &*job.hand, &job.objects[..]);
    let setup = TrialSetup {
        scene,
        hand,
        objects,
        record: false,
    };
    let layout = SkinLayout::new(hand);
    let seed = trial_seed(scene.seed, job.trial);
    let mut pacer = Pacer {
        shared,
        job: id,
        scene,
        objects,
        last_phase: None,
        quality: None,
    };
    if !pacer.wait_for_budget() {
        return None;
    }
    let produced = match &job.episode {
        None => {
            // As `run` does: a palm-pad approach needs the skin to end it.
            let palm = scene.controller.approach_stop == ApproachStop::PalmPads;
            let sensor = TactileSensor::new(hand, &layout, scene.target, seed, false).stop_on_palm_contact(palm);
            let mut watch = EpisodeWatch::new(sensor, hand, job.model.as_deref()).logging(true);
            watch.hook = Some(&mut pacer);
            let result = run_trial(&setup, job.trial, &mut watch);
            Produced::Trial(TrialReport::of(scene, objects, result))
        }
        Some(e) => Produced::Episode(episode(&setup, &layout, job, e, seed, &mut pacer)),
    };
    let s = lock(shared);
    if s.abort || s.job != id {
        return None;
    }
    Some(produced)
}

/// One episode as `grasplab run --episode` runs episode `job.trial` of the scene.
fn episode(
    setup: &TrialSetup,
    layout: &SkinLayout,
    job: &Job,
    e: &EpisodeJob,
    seed: u64,
    pacer: &mut Pacer,
) -> EpisodeResult {
    let (scene, hand) = (setup.scene, setup.hand);
    let target = &setup.objects[scene.target];
    let mut r = EpisodeResult::new(&target.name, job.trial, seed, e.method);
    let khand = KinematicHand::new(hand, layout);
    let settings = EpisodeSettings {
        attempts: e.attempts,
        random: crate::experience::adjust::AdjustSettings::from(&scene.adjust),
        ..EpisodeSettings::default()
    };
    // The scene's alpha: the database as loaded, or searched again with another (only for the
    // methods that search it).
    let reindexed = match &e.experience {
        Some(x) if e.method.uses_experience() && x.alpha() != scene.adjust.alpha => {
            match x.with_alpha(scene.adjust.alpha) {
                Ok(again) => Some(again),
                Err(why) => {
                    r.failed = Some(why.to_string());
                    return r;
                }
            }
        }
        _ => None,
    };
    let experience = reindexed.as_ref().or(e.experience.as_deref());
    let adjuster = match (experience, e.method.uses_experience()) {
        (Some(x), true) => match Adjuster::new(x, &khand, settings.random.clone()) {
            Ok(a) => Some(a),
            Err(why) => {
                r.failed = Some(why);
                return r;
            }
        },
        (None, true) => {
            r.failed = Some("the experience methods need a database (--db)".into());
            return r;
        }
        _ => None,
    };
    let ctx = EpisodeContext {
        hand,
        object: target,
        adjuster: adjuster.as_ref(),
        settings: &settings,
    };
    let (start, mut trial) = match start_on_scene(setup, seed) {
        Ok(s) => s,
        Err(why) => {
            r.failed = Some(why);
            return r;
        }
    };
    let sensor = TactileSensor::new(hand, layout, scene.target, seed, false);
    let model = if e.method.uses_estimator() {
        job.model.as_deref()
    } else {
        None
    };
    let mut watch = EpisodeWatch::new(sensor, hand, model).logging(true);
    watch.hook = Some(pacer);
    run_episode(&ctx, e.method, &mut trial, &start.pregrasp.preshape, &mut watch, &mut r);
    r
}

impl Default for Player {
    fn default() -> Self {
        Self::new()
    }
}

impl Player {
    /// A player with its worker thread, showing nothing yet.
    pub fn new() -> Player {
        let shared: Sync2 = Arc::new((Mutex::new(Shared::default()), Condvar::new()));
        let (tx, rx) = channel();
        let worker = shared.clone();
        let thread = std::thread::Builder::new()
            .name("viewer-physics".into())
            .spawn(move || work(worker, rx))
            .ok();
        Player {
            shared,
            jobs: Some(tx),
            thread,
            next_job: 0,
        }
    }

    /// Abandon the current trial and start `job` from its beginning: the first step is taken at
    /// once (so there is a world to show), the rest as budget is granted.
    pub fn start(&mut self, job: Job) {
        self.next_job += 1;
        {
            let mut s = lock(&self.shared);
            s.job = self.next_job;
            s.abort = true;
            s.budget = 1;
            s.live = None;
            s.fresh = false;
            s.log.clear();
            s.finished = None;
            s.episode = None;
            s.error = None;
            s.paused_at_phase = false;
        }
        self.shared.1.notify_all();
        let sent = self
            .jobs
            .as_ref()
            .is_some_and(|tx| tx.send((self.next_job, job)).is_ok());
        if self.thread.is_none() || !sent {
            lock(&self.shared).error = Some("the physics thread could not be started".into());
        }
    }

    /// Let the worker take `steps` more steps.
    pub fn grant(&self, steps: u64) {
        if steps == 0 {
            return;
        }
        lock(&self.shared).budget += steps;
        self.shared.1.notify_all();
    }

    /// Take back the steps granted and not yet taken (a pause).
    pub fn hold(&self) {
        lock(&self.shared).budget = 0;
    }

    /// Steps granted and not yet taken.
    pub fn budget(&self) -> u64 {
        lock(&self.shared).budget
    }

    /// Pause at the first step of every phase (approach, close, lift, hold).
    pub fn set_pause_at_phase(&self, on: bool) {
        lock(&self.shared).pause_at_phase = on;
    }

    /// Whether a phase boundary paused the trial since the last call.
    pub fn take_paused_at_phase(&self) -> bool {
        std::mem::take(&mut lock(&self.shared).paused_at_phase)
    }

    /// The latest step's world and skin, if a step was taken since the last call.
    pub fn take_live(&self) -> Option<Live> {
        let mut s = lock(&self.shared);
        if !s.fresh {
            return None;
        }
        s.fresh = false;
        s.live.clone()
    }

    /// Every step of the trial so far: phase, skin summary and the estimator's output.
    pub fn log(&self) -> Vec<StepLog> {
        lock(&self.shared).log.clone()
    }

    /// Bring `log` (a copy of the first steps logged) up to date: the steps logged since are
    /// appended, so a frame copies only what is new.
    pub fn extend_log(&self, log: &mut Vec<StepLog>) {
        let s = lock(&self.shared);
        if log.len() > s.log.len() {
            log.clear();
        }
        log.extend_from_slice(&s.log[log.len()..]);
    }

    /// Steps logged so far (cheaper than [`Player::log`]).
    pub fn log_len(&self) -> usize {
        lock(&self.shared).log.len()
    }

    /// The trial's result with its epsilon, once it has ended.
    pub fn finished(&self) -> Option<TrialReport> {
        lock(&self.shared).finished.clone()
    }

    /// The episode's result, once it has ended.
    pub fn episode(&self) -> Option<EpisodeResult> {
        lock(&self.shared).episode.clone()
    }

    /// Why the trial could not run, if it could not.
    pub fn error(&self) -> Option<String> {
        lock(&self.shared).error.clone()
    }

    /// Wait until the worker has spent its budget or finished the trial (scripted runs, tests).
    pub fn wait_idle(&self) {
        let (_, cv) = &*self.shared;
        let mut s = lock(&self.shared);
        while !(s.idle && (s.budget == 0 || s.finished.is_some() || s.episode.is_some() || s.error.is_some())) {
            s = cv.wait(s).unwrap_or_else(|p| p.into_inner());
        }
    }
}

impl Drop for Player {
    fn drop(&mut self) {
        {
            let mut s = lock(&self.shared);
            s.abort = true;
            s.job = u64::MAX;
        }
        self.shared.1.notify_all();
        self.jobs = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::builtin::resolve_scene;
    use crate::sim::trial::NoObserver;

    fn job(scene: Scene, trial: usize) -> Job {
        let (hand, objects) = resolve_scene(&scene).unwrap();
        Job {
            scene,
            hand: Arc::new(hand),
            objects: Arc::new(objects),
            trial,
            model: None,
            episode: None,
        }
    }

    #[test]
    fn a_paced_trial_is_the_trial_run_gives() {
        let scene = Scene::default();
        let j = job(scene.clone(), 1);
        let mut player = Player::new();
        player.start(j.clone());
        player.wait_idle();
        // Paused after the first step: nothing ran ahead.
        assert_eq!(player.log_len(), 1);
        assert!(player.finished().is_none());
        player.grant(10);
        player.wait_idle();
        assert_eq!(player.log_len(), 11);
        player.grant(u64::MAX / 2);
        player.wait_idle();
        let report = player.finished().expect("the trial ends");
        let setup = TrialSetup {
            scene: &scene,
            hand: &j.hand,
            objects: &j.objects,
            record: false,
        };
        let direct = TrialReport::of(&scene, &j.objects, run_trial(&setup, 1, &mut NoObserver));
        assert_eq!(
            serde_json::to_value(&report).unwrap(),
            serde_json::to_value(&direct).unwrap()
        );
        assert_eq!(player.log_len(), direct.trial.steps);
    }

    #[test]
    fn a_restart_abandons_the_old_trial_and_phases_can_pause() {
        let mut player = Player::new();
        player.start(job(Scene::default(), 0));
        player.grant(50);
        player.set_pause_at_phase(true);
        player.start(job(Scene::default(), 2));
        player.wait_idle();
        assert_eq!(player.log_len(), 1, "the new trial starts from its first step");
        player.grant(100_000);
        player.wait_idle();
        assert!(player.take_paused_at_phase(), "the close's first step pauses");
        let log = player.log();
        let last = log.last().unwrap();
        assert_ne!(last.phase, log[0].phase);
        // A copy of the first steps is brought up to date; one longer than the log starts over.
        let mut copy = log[..3].to_vec();
        player.extend_log(&mut copy);
        assert_eq!(copy, log);
        let mut stale = vec![log[0].clone(); log.len() + 1];
        player.extend_log(&mut stale);
        assert_eq!(stale, log);
        assert!(player.finished().is_none());
        assert_eq!(player.budget(), 0);
    }
}
