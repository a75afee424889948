//! The grasping environment's step (8 physics steps, a skin reading, the observation) alone and
//! in a vector of two stepped on two threads, per environment step: what `grasplab/Grasp-v0`
//! costs without Python. `cargo bench --bench env_step`.

use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use grasplab::env::{ACTION_LEN, EnvConfig, GraspEnv, Observation, VectorEnv};

/// Approach and close: contacts from the sixth step on, an episode that runs until truncated.
fn action(step: u64) -> [f32; ACTION_LEN] {
    if step < 6 {
        [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0]
    } else {
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
    }
}

fn env_step(c: &mut Criterion) {
    let mut config = EnvConfig::new("barrett", "cylinder");
    config.max_episode_steps = Some(60);
    let mut group = c.benchmark_group("grasp_env");
    group
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(4));
    let mut single = GraspEnv::new(config.clone()).expect("the environment builds");
    let mut obs = Observation::default();
    group.bench_function("single", |b| {
        b.iter_custom(|iters| {
            let mut spent = Duration::ZERO;
            for i in 0..iters {
                let t = i % 60;
                if t == 0 {
                    single.reset(i).expect("a clear start");
                }
                let started = Instant::now();
                single.step(&action(t)).expect("a step");
                single.observe(&mut obs);
                spent += started.elapsed();
            }
            spent
        })
    });
    let mut vector = VectorEnv::new(&config, 2).expect("the environments build");
    group.bench_function("vector_of_2_per_env_step", |b| {
        b.iter_custom(|iters| {
            let mut spent = Duration::ZERO;
            // Two environment steps per vector step.
            for i in 0..iters.div_ceil(2) {
                let t = i % 60;
                if t == 0 {
                    vector.reset(&[i, i + 1]).expect("clear starts");
                }
                let a = action(t);
                let both: Vec<f32> = a.iter().chain(a.iter()).copied().collect();
                let started = Instant::now();
                vector.step(&both).expect("a step");
                for e in 0..2 {
                    vector.observe(e, &mut obs);
                }
                spent += started.elapsed();
            }
            spent
        })
    });
    group.finish();
}

criterion_group!(benches, env_step);
criterion_main!(benches);
