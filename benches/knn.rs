//! One k = 5 query against 20,000 synthetic grasps: the pruned exact search and brute force.
//! `cargo bench --bench knn`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use grasplab::experience::distance::ALPHA;
use grasplab::experience::knn::KnnIndex;
use grasplab::experience::knn::synthetic::synthetic_sets;

fn knn(c: &mut Criterion) {
    let index = KnnIndex::new(synthetic_sets(20_000, 1), ALPHA);
    // Fresh grasps, not in the database, cycled so one lucky query cannot dominate.
    let queries = synthetic_sets(64, 2);
    let mut group = c.benchmark_group("knn_20k_k5");
    // Short runs: a query takes well under a millisecond, brute force a few.
    group
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3))
        .sample_size(30);
    let mut i = 0;
    group.bench_function("pruned", |b| {
        b.iter(|| {
            i = (i + 1) % queries.len();
            black_box(index.query(black_box(&queries[i]), 5, None))
        })
    });
    let mut i = 0;
    group.bench_function("brute_force", |b| {
        b.iter(|| {
            i = (i + 1) % queries.len();
            black_box(index.brute_force(black_box(&queries[i]), 5, None))
        })
    });
    group.finish();
}

criterion_group!(benches, knn);
criterion_main!(benches);
