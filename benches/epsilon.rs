//! Epsilon of seeded random grasps (contacts on a 5 cm sphere, mu 0.5, 8 edges, volume off) on the
//! inner hull of our own and on qhull's, at 6, 12 and 24 contacts. `cargo bench --bench epsilon`;
//! `grasplab bench quality --scipy` puts scipy beside them.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use grasplab::quality::random_sphere_grasp;
use grasplab::quality::{Backend, ContactModel, QualityConfig, evaluate_with};

fn epsilon(c: &mut Criterion) {
    let config = QualityConfig {
        volume: false,
        model: ContactModel::Point,
        ..QualityConfig::default()
    };
    for n in [6usize, 12, 24] {
        // Several grasps, cycled, so one easy grasp cannot dominate.
        let grasps: Vec<_> = (0..16)
            .map(|k| random_sphere_grasp(n, 0.05, 1000 * n as u64 + k))
            .collect();
        let mut group = c.benchmark_group(format!("epsilon_{n}_contacts"));
        group
            .warm_up_time(Duration::from_millis(500))
            .measurement_time(Duration::from_secs(3))
            .sample_size(20);
        for (name, backend) in [("own_hull", Backend::Own), ("qhull", Backend::Qhull)] {
            let mut i = 0;
            group.bench_function(name, |b| {
                b.iter(|| {
                    i = (i + 1) % grasps.len();
                    black_box(evaluate_with(black_box(&grasps[i]), &config, backend).unwrap())
                })
            });
        }
        group.finish();
    }
}

criterion_group!(benches, epsilon);
criterion_main!(benches);
