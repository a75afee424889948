//! One physics step and one skin reading of the reference trial (`grasplab bench physics`'s
//! scene: the Barrett closed on the 0.3 kg cylinder), the grasp held: the two costs every
//! episode pays at every control step. `cargo bench --bench trial_step`.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use grasplab::bench::physics::reference_scene;
use grasplab::episode::start_on_scene;
use grasplab::model::builtin::{builtin_hand, resolve_object};
use grasplab::sim::controller::approach_and_close;
use grasplab::sim::trial::from_fn;
use grasplab::sim::{Command, Flow, StepObserver, TrialSetup, trial_seed};
use grasplab::tactile::{SkinLayout, TactileSensor};

fn trial_step(c: &mut Criterion) {
    let scene = reference_scene();
    let hand = builtin_hand("barrett").expect("the reference hand");
    let objects = vec![resolve_object(&scene.objects[0]).expect("the reference object")];
    let setup = TrialSetup {
        scene: &scene,
        hand: &hand,
        objects: &objects,
        record: false,
    };
    let (_, mut closed) = start_on_scene(&setup, trial_seed(scene.seed, 0)).expect("a clear start");
    let mut blind = from_fn(|_| Flow::Continue);
    approach_and_close(&mut closed, &mut blind).expect("the close runs");
    assert!(
        !closed.contacts().is_empty(),
        "the reference grasp touches the cylinder"
    );
    let layout = SkinLayout::new(&hand);

    let mut group = c.benchmark_group("reference_trial");
    group
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    // Steps of the held grasp; a fresh copy (warmed by one untimed step) before the step budget
    // runs out.
    group.bench_function("physics_step", |b| {
        b.iter_custom(|iters| {
            let mut trial = closed.clone();
            let _ = trial.step(Command::default());
            let mut spent = Duration::ZERO;
            for k in 0..iters {
                if k % 20_000 == 19_999 {
                    trial = closed.clone();
                    let _ = trial.step(Command::default());
                }
                let t = Instant::now();
                black_box(trial.step(Command::default()).is_ok());
                spent += t.elapsed();
            }
            spent
        })
    });
    group.bench_function("skin_reading", |b| {
        let mut sensor = TactileSensor::new(&hand, &layout, 0, 1, false);
        let view = closed.view();
        b.iter(|| black_box(sensor.observe(black_box(&view))))
    });
    group.finish();
}

criterion_group!(benches, trial_step);
criterion_main!(benches);
