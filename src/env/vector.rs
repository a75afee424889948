//! Many grasping environments stepped together on rayon's threads, their observations stacked:
//! Gymnasium's vector API with next-step autoreset (the step after an episode ends resets that
//! environment, ignores its action and reports reward 0, not done).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::grasp::{ACTION_LEN, EnvConfig, GraspEnv, Observation, StepInfo};

/// Resets tried, with fresh seeds, before an autoreset gives up.
const AUTORESET_TRIES: usize = 10;

struct Slot {
    env: GraspEnv,
    /// Seeds of this environment's autoresets, from its last seeded reset.
    seeds: ChaCha8Rng,
    /// This step reset the environment (its action was ignored).
    autoreset: bool,
}

impl Slot {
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

/// `n` grasping environments of one configuration.
pub struct VectorEnv {
    slots: Vec<Slot>,
}

impl VectorEnv {
    /// `n` environments of `config`, each reset with seed `i`.
    pub fn new(config: &EnvConfig, n: usize) -> Result<VectorEnv, String> {
        if n == 0 {
            return Err("num_envs must be at least 1".into());
        }
        let slots = (0..n)
            .into_par_iter()
            .map(|i| {
                let env = GraspEnv::new(config.clone())?;
                let mut slot = Slot {
                    env,
                    seeds: ChaCha8Rng::seed_from_u64(0),
                    autoreset: false,
                };
                slot.reset(i as u64)?;
                Ok(slot)
            })
            .collect::<Result<Vec<_>, String>>()?;
        Ok(VectorEnv { slots })
    }

    /// Number of environments.
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// Never: there is at least one environment.
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// The first environment (every one has the same shapes and names).
    pub fn first(&self) -> &GraspEnv {
        &self.slots[0].env
    }

    /// Reset environment `i` with `seeds[i]`, all in parallel.
    pub fn reset(&mut self, seeds: &[u64]) -> Result<(), String> {
        if seeds.len() != self.slots.len() {
            return Err(format!("{} seeds for {} environments", seeds.len(), self.slots.len()));
        }
        self.slots
            .par_iter_mut()
            .zip(seeds.par_iter())
            .try_for_each(|(s, &seed)| s.reset(seed))
    }

    /// Step every environment with its row of `actions` (n x [`ACTION_LEN`], row-major), in
    /// parallel; an environment whose episode ended at the last step is reset instead.
    pub fn step(&mut self, actions: &[f32]) -> Result<(), String> {
        let n = self.slots.len();
        if actions.len() != n * ACTION_LEN {
            return Err(format!(
                "actions must be {n} x {ACTION_LEN} values, not {} in all",
                actions.len()
            ));
        }
        self.slots
            .par_iter_mut()
            .zip(actions.par_chunks(ACTION_LEN))
            .enumerate()
            .try_for_each(|(i, (s, a))| s.step(a).map_err(|e| format!("environment {i}: {e}")))
    }

    /// Whether environment `i` was reset by the last step.
    pub fn autoreset(&self, i: usize) -> bool {
        self.slots[i].autoreset
    }

    /// Environment `i`'s last step info (reward 0 and not done after an autoreset).
    pub fn info(&self, i: usize) -> &StepInfo {
        self.slots[i].env.last_info()
    }

    /// Environment `i`'s observation into `out`.
    pub fn observe(&self, i: usize, out: &mut Observation) {
        self.slots[i].env.observe(out)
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
