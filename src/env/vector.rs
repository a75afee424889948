//! Many grasping environments stepped together, their observations stacked: Gymnasium's
//! vector API with next-step autoreset (the step after an episode ends resets that
//! environment, ignores its action and reports reward 0, not done).
//!
//! The environments are split into one chunk per core, each stepped by its own thread for the
//! environment's whole life (the calling thread steps the first): a world stays in one core's
//! caches, and a worker spins briefly for the next step before it sleeps. Measured against
//! rayon's pool, which hands the chunks to whichever worker is awake: docs/benchmarks.md,
//! "Python environment".

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::grasp::{ACTION_LEN, EnvConfig, GraspEnv, Observation, Shapes, StepInfo};

/// Resets tried, with fresh seeds, before an autoreset gives up.
const AUTORESET_TRIES: usize = 10;

struct Slot {
    env: GraspEnv,
    /// Seeds of this environment's autoresets, from its last seeded reset.
    seeds: ChaCha8Rng,
    /// This step reset the environment (its action was ignored).
    autoreset: bool,
    /// The observation after the last step or reset.
    obs: Observation,
}

impl Slot {
    fn new(env: GraspEnv) -> Slot {
        Slot {
            env,
            seeds: ChaCha8Rng::seed_from_u64(0),
            autoreset: false,
            obs: Observation::default(),
        }
    }

    fn reset(&mut self, seed: u64) -> Result<(), String> {
        self.seeds = ChaCha8Rng::seed_from_u64(seed ^ 0xA070_5E7E_u64);
        self.env.reset(seed)
    }

    fn autoreset(&mut self) -> Result<(), String> {
        let mut last = String::new();
        for _ in 0..AUTORESET_TRIES {
            let seed = self.seeds.next_u64();
            match self.env.reset(seed) {
                Ok(()) => return Ok(()),
                Err(why) => last = why,
            }
        }
        Err(last)
    }

    fn step(&mut self, action: &[f32]) -> Result<(), String> {
        self.autoreset = self.env.done();
        if self.autoreset {
            self.autoreset()
        } else {
            self.env.step(action).map(|_| ())
        }
    }
}

/// What every thread does to its chunk.
#[derive(Clone)]
enum Job {
    /// Step each environment with its row of these actions.
    Step(Arc<[f32]>),
    /// Reset each environment with its seed.
    Reset(Arc<[u64]>),
}

/// How long a worker spins for the next job before it sleeps: longer than the Python between
/// two steps, shorter than a policy network's forward pass.
const SPIN: Duration = Duration::from_micros(200);

struct Shared {
    /// Chunk k holds environments `starts[k]..starts[k + 1]`.
    chunks: Vec<Mutex<Vec<Slot>>>,
    starts: Vec<usize>,
    job: Mutex<Option<Job>>,
    generation: AtomicU64,
    pending: AtomicUsize,
    errors: Mutex<Vec<(usize, String)>>,
    stop: AtomicBool,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A panic while stepping is reported as an error of that step; the data stays usable.
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl Shared {
    fn run(&self, k: usize, job: &Job) {
        let mut chunk = lock(&self.chunks[k]);
        for (j, slot) in chunk.iter_mut().enumerate() {
            let i = self.starts[k] + j;
            // Caught, so that a panic cannot leave the calling thread waiting for this worker.
            let done = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                let r = match job {
                    Job::Step(a) => slot.step(&a[i * ACTION_LEN..(i + 1) * ACTION_LEN]),
                    Job::Reset(seeds) => slot.reset(seeds[i]),
                };
                slot.env.observe(&mut slot.obs);
                r
            }))
            .unwrap_or_else(|_| Err("the environment panicked".into()));
            if let Err(e) = done {
                lock(&self.errors).push((i, e));
            }
        }
    }

    /// Wait for a generation after `seen`; `None` when the crew stops.
    fn next(&self, seen: u64) -> Option<u64> {
        let started = Instant::now();
        loop {
            if self.stop.load(Ordering::Acquire) {
                return None;
            }
            let g = self.generation.load(Ordering::Acquire);
            if g != seen {
                return Some(g);
            }
            if started.elapsed() < SPIN {
                std::hint::spin_loop();
            } else {
                std::thread::park_timeout(Duration::from_millis(10));
            }
        }
    }
}

fn work(shared: Arc<Shared>, k: usize) {
    let mut seen = 0;
    while let Some(g) = shared.next(seen) {
        seen = g;
        let job = lock(&shared.job).clone();
        if let Some(job) = job {
            shared.run(k, &job);
        }
        shared.pending.fetch_sub(1, Ordering::AcqRel);
    }
}

/// `n` grasping environments of one configuration.
pub struct VectorEnv {
    shared: Arc<Shared>,
    workers: Vec<JoinHandle<()>>,
    n: usize,
    shapes: Shapes,
}

impl VectorEnv {
    /// `n` environments of `config`, each reset with seed `i`, on one thread per core (at most
    /// `n`).
    pub fn new(config: &EnvConfig, n: usize) -> Result<VectorEnv, String> {
        if n == 0 {
            return Err("num_envs must be at least 1".into());
        }
        let first = GraspEnv::new(config.clone())?;
        let shapes = first.shapes().clone();
        let mut slots = vec![Slot::new(first)];
        for _ in 1..n {
            slots.push(Slot::new(GraspEnv::new(config.clone())?));
        }
        let threads = std::thread::available_parallelism().map_or(1, |p| p.get()).min(n);
        let mut starts = vec![0];
        let mut chunks = Vec::new();
        let mut rest = slots.into_iter();
        for k in 0..threads {
            let size = n / threads + usize::from(k < n % threads);
            chunks.push(Mutex::new(rest.by_ref().take(size).collect()));
            starts.push(starts[k] + size);
        }
        let shared = Arc::new(Shared {
            chunks,
            starts,
            job: Mutex::new(None),
            generation: AtomicU64::new(0),
            pending: AtomicUsize::new(0),
            errors: Mutex::new(Vec::new()),
            stop: AtomicBool::new(false),
        });
        let mut workers = Vec::new();
        for k in 1..threads {
            let s = Arc::clone(&shared);
            let handle = std::thread::Builder::new()
                .name(format!("grasplab-env-{k}"))
                .spawn(move || work(s, k))
                .map_err(|e| format!("cannot start a stepping thread: {e}"))?;
            workers.push(handle);
        }
        let mut v = VectorEnv {
            shared,
            workers,
            n,
            shapes,
        };
        let seeds: Vec<u64> = (0..n as u64).collect();
        v.reset(&seeds)?;
        Ok(v)
    }

    /// Number of environments.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Never: there is at least one environment.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Observation sizes (every environment has the same).
    pub fn shapes(&self) -> &Shapes {
        &self.shapes
    }

    /// Run `job` on every chunk: the workers' in their threads, the first here; the first error
    /// by environment index, if any.
    fn dispatch(&mut self, job: Job) -> Result<(), String> {
        let s = &self.shared;
        lock(&s.errors).clear();
        *lock(&s.job) = Some(job.clone());
        s.pending.store(self.workers.len(), Ordering::Release);
        s.generation.fetch_add(1, Ordering::AcqRel);
        for w in &self.workers {
            w.thread().unpark();
        }
        s.run(0, &job);
        let started = Instant::now();
        while s.pending.load(Ordering::Acquire) > 0 {
            if started.elapsed() < SPIN {
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
        }
        let mut errors = lock(&s.errors);
        errors.sort_by_key(|e| e.0);
        match errors.first() {
            Some((i, e)) => Err(format!("environment {i}: {e}")),
            None => Ok(()),
        }
    }

    /// Reset environment `i` with `seeds[i]`, all in parallel.
    pub fn reset(&mut self, seeds: &[u64]) -> Result<(), String> {
        if seeds.len() != self.n {
            return Err(format!("{} seeds for {} environments", seeds.len(), self.n));
        }
        self.dispatch(Job::Reset(seeds.into()))
    }

    /// Step every environment with its row of `actions` (n x [`ACTION_LEN`], row-major), in
    /// parallel; an environment whose episode ended at the last step is reset instead.
    pub fn step(&mut self, actions: &[f32]) -> Result<(), String> {
        let n = self.n;
        if actions.len() != n * ACTION_LEN {
            return Err(format!(
                "actions must be {n} x {ACTION_LEN} values, not {} in all",
                actions.len()
            ));
        }
        self.dispatch(Job::Step(actions.into()))
    }

    /// Work on environment `i`'s slot (between steps, when no thread steps it).
    fn with_slot<R>(&self, i: usize, f: impl FnOnce(&Slot) -> R) -> R {
        let k = self.shared.starts.partition_point(|&s| s <= i) - 1;
        let chunk = lock(&self.shared.chunks[k]);
        f(&chunk[i - self.shared.starts[k]])
    }

    /// Work on the first environment (every one has the same shapes, names and bounds).
    pub fn with_first<R>(&self, f: impl FnOnce(&GraspEnv) -> R) -> R {
        self.with_slot(0, |s| f(&s.env))
    }

    /// Whether environment `i` was reset by the last step.
    pub fn autoreset(&self, i: usize) -> bool {
        self.with_slot(i, |s| s.autoreset)
    }

    /// Environment `i`'s last step info (reward 0 and not done after an autoreset).
    pub fn info(&self, i: usize) -> StepInfo {
        self.with_slot(i, |s| s.env.last_info().clone())
    }

    /// Environment `i`'s observation into `out`.
    pub fn observe(&self, i: usize, out: &mut Observation) {
        self.with_slot(i, |s| out.clone_from(&s.obs))
    }
}

impl Drop for VectorEnv {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Release);
        for w in self.workers.drain(..) {
            w.thread().unpark();
            let _ = w.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_ended_episode_resets_at_the_next_step() {
        let mut config = EnvConfig::new("parallel-jaw", "box");
        config.max_episode_steps = Some(3);
        let mut v = VectorEnv::new(&config, 2).unwrap();
        v.reset(&[4, 5]).unwrap();
        let still = vec![0.0f32; 2 * ACTION_LEN];
        for _ in 0..3 {
            v.step(&still).unwrap();
        }
        assert!((0..2).all(|i| v.info(i).truncated && !v.autoreset(i)));
        v.step(&still).unwrap();
        assert!((0..2).all(|i| v.autoreset(i) && !v.info(i).truncated && v.info(i).reward == 0.0));
    }

    #[test]
    fn a_vector_env_steps_as_its_environments_alone() {
        let config = EnvConfig::new("barrett", "cylinder");
        let mut v = VectorEnv::new(&config, 2).unwrap();
        v.reset(&[7, 8]).unwrap();
        let mut alone = GraspEnv::new(config).unwrap();
        alone.reset(8).unwrap();
        let mut a = vec![0.0f32; 2 * ACTION_LEN];
        a[ACTION_LEN + 2] = 0.5;
        a[ACTION_LEN + 6] = 1.0;
        for _ in 0..12 {
            v.step(&a).unwrap();
            alone.step(&a[ACTION_LEN..]).unwrap();
        }
        let (mut x, mut y) = (Observation::default(), Observation::default());
        v.observe(1, &mut x);
        alone.observe(&mut y);
        assert_eq!(x, y);
        assert!(v.step(&a[..ACTION_LEN]).unwrap_err().contains("2 x 7"));
        assert!(VectorEnv::new(&EnvConfig::new("barrett", "cylinder"), 0).is_err());
    }
}
