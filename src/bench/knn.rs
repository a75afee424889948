//! `grasplab bench knn`: a timing report for the kNN search ([`crate::experience::knn`]) on
//! synthetic contact-set databases ([`crate::experience::knn::synthetic`]).

use std::fmt::Write as _;
use std::time::Instant;

use crate::experience::distance::ALPHA;
use crate::experience::knn::synthetic::synthetic_sets;
use crate::experience::knn::{KnnIndex, Neighbour};

/// Rounds over the queries in [`bench_report`]: each query is timed once per round.
const ROUNDS: usize = 3;

/// Times the kNN search (k = 5, one thread) on synthetic databases of each size in `sizes`, with
/// `queries` fresh synthetic queries (not in the database), and returns a plain-text table: build
/// time, median and 95th-percentile ms per query for the pruned search over [`ROUNDS`] rounds of
/// all queries, the median over the queries of each one's fastest round (what the search costs
/// when the machine's other tenants leave it alone: on a shared machine single timings vary by
/// tens of percent from minute to minute), the same for brute force (one round), how many queries
/// returned exactly the brute-force result, and the index's memory.
///
/// Brute force runs on at most 50 queries, and above 100,000 grasps on a tenth of them (at least
/// 5), which keeps a report over 1M grasps to well under a minute; "exact" counts the queries that
/// were checked.
pub fn bench_report(sizes: &[usize], queries: usize, seed: u64) -> String {
    const K: usize = 5;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "kNN under the contact distance (Eq. 1), k = {K}, one thread per query, {queries} queries x {ROUNDS} rounds"
    );
    let _ = writeln!(
        out,
        "{:>9} | {:>7} | {:>11} | {:>11} | {:>11} | {:>10} | {:>10} | {:>7} | {:>9}",
        "grasps",
        "build s",
        "pruned med",
        "pruned p95",
        format!("best-of-{ROUNDS}"),
        "brute med",
        "brute p95",
        "exact",
        "memory MB"
    );
    for &n in sizes {
        let sets = synthetic_sets(n, seed);
        let t = Instant::now();
        let index = KnnIndex::new(sets, ALPHA);
        let build = t.elapsed().as_secs_f64();
        let qs = synthetic_sets(queries, seed ^ 0x9e37_79b9_7f4a_7c15 ^ n as u64);
        // Warm the thread's scratch so the first timing does not include its allocation.
        if let Some(q) = qs.first() {
            index.query(q, K, None);
        }
        let mut rounds = Vec::with_capacity(ROUNDS);
        let mut pruned = Vec::with_capacity(qs.len());
        // Round-robin over the queries, so a slow spell of the machine hits different queries in
        // different rounds.
        for round in 0..ROUNDS {
            let mut ms = Vec::with_capacity(qs.len());
            for q in &qs {
                let t = Instant::now();
                let r = index.query(q, K, None);
                ms.push(t.elapsed().as_secs_f64() * 1e3);
                if round == 0 {
                    pruned.push(r);
                }
            }
            rounds.push(ms);
        }
        let mut fastest = fastest_per_query(&rounds);
        let mut pruned_ms = rounds.concat();
        let n_brute = if n <= 100_000 {
            qs.len().min(50)
        } else {
            (qs.len() / 10).max(5).min(qs.len())
        };
        let mut brute_ms = Vec::with_capacity(n_brute);
        let mut exact = 0;
        for (q, r) in qs.iter().zip(&pruned).take(n_brute) {
            let t = Instant::now();
            let b = index.brute_force(q, K, None);
            brute_ms.push(t.elapsed().as_secs_f64() * 1e3);
            exact += same(r, &b) as usize;
        }
        let _ = writeln!(
            out,
            "{:>9} | {:>7.2} | {:>11.3} | {:>11.3} | {:>11.3} | {:>10.3} | {:>10.3} | {:>7} | {:>9.1}",
            n,
            build,
            percentile(&mut pruned_ms, 0.5),
            percentile(&mut pruned_ms, 0.95),
            percentile(&mut fastest, 0.5),
            percentile(&mut brute_ms, 0.5),
            percentile(&mut brute_ms, 0.95),
            format!("{exact}/{n_brute}"),
            index.memory_bytes() as f64 / 1e6,
        );
    }
    out
}

/// Each query's fastest time over the rounds (`rounds[round][query]`).
fn fastest_per_query(rounds: &[Vec<f64>]) -> Vec<f64> {
    let mut fastest = rounds.first().cloned().unwrap_or_default();
    for round in rounds.iter().skip(1) {
        for (f, &t) in fastest.iter_mut().zip(round) {
            *f = f.min(t);
        }
    }
    fastest
}

/// Same indices and the same distances, bit for bit.
fn same(a: &[Neighbour], b: &[Neighbour]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| x.index == y.index && x.distance.to_bits() == y.distance.to_bits())
}

/// The `p` quantile (nearest rank) of `v`; NaN when empty.
fn percentile(v: &mut [f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() as f64 * p).ceil() as usize).clamp(1, v.len()) - 1]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fastest_round_per_query() {
        let rounds = vec![vec![3.0, 1.0, 4.0], vec![2.0, 5.0, 4.5], vec![2.5, 1.5, 0.5]];
        assert_eq!(fastest_per_query(&rounds), vec![2.0, 1.0, 0.5]);
        assert!(fastest_per_query(&[]).is_empty());
    }

    #[test]
    fn percentile_by_nearest_rank() {
        let mut v = vec![5.0, 1.0, 4.0, 2.0, 3.0];
        assert_eq!(percentile(&mut v, 0.5), 3.0);
        assert_eq!(percentile(&mut v, 0.95), 5.0);
        assert!(percentile(&mut [], 0.5).is_nan());
    }

    #[test]
    fn report_lists_every_size_and_checks_exactness() {
        let r = bench_report(&[300, 1000], 4, 1);
        assert!(r.contains("   300 |") && r.contains("  1000 |"), "{r}");
        assert_eq!(r.matches("4/4").count(), 2, "{r}");
        // Each query's fastest round is no slower than the median over all rounds.
        for row in r.lines().skip(2) {
            let cells: Vec<f64> = row.split('|').filter_map(|c| c.trim().parse().ok()).collect();
            let (median, p95, best) = (cells[2], cells[3], cells[4]);
            assert!(best > 0.0 && best <= median && median <= p95, "{row}");
        }
    }
}
