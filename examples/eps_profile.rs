//! A fixed epsilon workload for instruction counting (`valgrind --tool=callgrind`): the grasps of
//! `grasplab bench quality` at one contact count, our inner hull only, volume off.
//! `cargo run --release --example eps_profile -- CONTACTS [GRASPS] [REPEATS]`
use grasplab::quality::bench::random_sphere_grasp;
use grasplab::quality::{Backend, ContactModel, QualityConfig, evaluate_with};

fn main() {
    let args: Vec<usize> = std::env::args().skip(1).map(|a| a.parse().expect("a number")).collect();
    let n = args.first().copied().unwrap_or(12);
    let count = args.get(1).copied().unwrap_or(20);
    let repeats = args.get(2).copied().unwrap_or(1);
    let config = QualityConfig {
        volume: false,
        model: ContactModel::Point,
        ..QualityConfig::default()
    };
    let grasps: Vec<_> = (0..count)
        .map(|k| random_sphere_grasp(n, 0.05, 1000 * n as u64 + k as u64))
        .collect();
    let (mut eps, mut facets, mut fc) = (0.0, 0usize, 0usize);
    // The fastest pass: the one least disturbed by whatever else runs on the machine.
    let mut best = f64::INFINITY;
    for _ in 0..repeats {
        let t0 = std::time::Instant::now();
        for g in &grasps {
            let q = evaluate_with(g, &config, Backend::Own).unwrap();
            eps += q.epsilon;
            facets += q.inner_facets;
            fc += q.force_closure() as usize;
        }
        best = best.min(t0.elapsed().as_secs_f64());
    }
    println!(
        "{n} contacts x {count} grasps x {repeats}: epsilon sum {eps:.17e}, facets {facets}, closures {fc}; \
         fastest pass {:.4} ms per grasp",
        best * 1e3 / count as f64
    );
}
