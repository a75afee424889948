//! The stability forest's probability, the estimator's hot path with `--classifier
//! extra-trees`: 100 and 300 trees of at least five rows a leaf grown on 2,500 noisy rows of 52
//! inputs (`stability eval` grows 100 on D1's samples along the close, about 225 nodes a tree;
//! these noisy rows grow larger ones). `cargo bench --bench forest`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use grasplab::stability::forest::{ExtraTrees, ForestParams};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Rows whose label is a noisy nonlinear function of a few of the inputs, so that the trees
/// grow deep as on real data.
fn rows(n: usize, dim: usize, rng: &mut ChaCha8Rng) -> (Vec<Vec<f64>>, Vec<bool>) {
    let rows: Vec<Vec<f64>> = (0..n)
        .map(|_| (0..dim).map(|_| rng.random_range(-2.0..2.0)).collect())
        .collect();
    let labels = rows
        .iter()
        .map(|r| (r[0] * r[1] + r[2].sin() + rng.random_range(-0.7..0.7)) > 0.0)
        .collect();
    (rows, labels)
}

fn forest(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let (train, labels) = rows(2500, 52, &mut rng);
    let (queries, _) = rows(64, 52, &mut rng);
    let mut group = c.benchmark_group("forest_probability_52_inputs");
    group
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for trees in [100, 300] {
        let params = ForestParams {
            trees,
            ..ForestParams::default()
        };
        let f = ExtraTrees::train(&train, &labels, params).expect("two labels");
        let mut i = 0;
        group.bench_function(format!("{trees}_trees"), |b| {
            b.iter(|| {
                i = (i + 1) % queries.len();
                black_box(f.probability(black_box(&queries[i])))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, forest);
criterion_main!(benches);
