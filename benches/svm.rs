//! The stability SVM's decision, the estimator's hot path: 412 support vectors of 44 features,
//! the size `stability train --train-on every` gives on D1 (77 trained on last samples alone).
//! `cargo bench --bench svm`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use grasplab::stability::svm::RbfSvm;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A model of `count` support vectors with standardised-looking values.
fn model(count: usize, dim: usize, rng: &mut ChaCha8Rng) -> RbfSvm {
    RbfSvm {
        gamma: 1.0 / dim as f64,
        c: 3.0,
        dim,
        support_vectors: (0..count)
            .map(|_| (0..dim).map(|_| rng.random_range(-2.0..2.0)).collect())
            .collect(),
        coefficients: (0..count).map(|_| rng.random_range(-3.0..3.0)).collect(),
        rho: 0.1,
    }
}

fn svm(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let queries: Vec<Vec<f64>> = (0..64)
        .map(|_| (0..44).map(|_| rng.random_range(-2.0..2.0)).collect())
        .collect();
    let mut group = c.benchmark_group("svm_decision_44_features");
    group
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for count in [77, 412] {
        let m = model(count, 44, &mut rng);
        let mut i = 0;
        group.bench_function(format!("{count}_support_vectors"), |b| {
            b.iter(|| {
                i = (i + 1) % queries.len();
                black_box(m.decision(black_box(&queries[i])))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, svm);
criterion_main!(benches);
