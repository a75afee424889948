//! Beyond the paper: extremely randomised trees (Geurts, Ernst and Wehenkel, 2006) as the
//! per-sample classifier. Each node tries a few features at random, each at one threshold drawn
//! uniformly between the node's smallest and largest value of it, and keeps the split that
//! lowers the class-weighted Gini impurity most. Screened against the RBF SVM on the same
//! samples (trained along the close), it classified whole D1 sequences 0.04-0.08 better out of
//! fold (fold seeds 1-4). linfa-trees grows exact CART splits over all features and
//! linfa-ensemble's forest draws one feature subset per tree, not per node, so the trees are
//! grown here. Nodes are kept
//! flat (feature, threshold, children), so a model file holds plain numbers and a prediction is
//! a walk down each tree.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// How a forest is grown.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForestParams {
    /// Number of trees.
    pub trees: usize,
    /// Fewest training rows in a leaf.
    pub min_leaf: usize,
    /// Features tried at each node; 0: the square root of the feature count, rounded.
    pub features_per_split: usize,
    /// Seed of the trees' random draws (tree `t` draws from its own stream, so a forest does
    /// not depend on the thread count).
    pub seed: u64,
}

impl Default for ForestParams {
    fn default() -> ForestParams {
        ForestParams {
            trees: 100,
            min_leaf: 5,
            features_per_split: 0,
            seed: 1,
        }
    }
}

/// Marks a leaf in [`Node::feature`].
const LEAF: u32 = u32::MAX;

/// One node of a flat tree: a split (`x[feature] <= threshold` goes to `left`, else `right`)
/// or, when `feature` is `u32::MAX`, a leaf whose `threshold` holds the weighted share of
/// stable training rows that reached it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Node {
    /// Feature index, or `u32::MAX` for a leaf.
    pub feature: u32,
    /// Split threshold, or the leaf's stable share.
    pub threshold: f64,
    /// Index of the left child (unused in a leaf).
    pub left: u32,
    /// Index of the right child (unused in a leaf).
    pub right: u32,
}

/// A trained forest of two-class trees: the stable probability of a row is the mean over the
/// trees of the stable share of the leaf it reaches; stable from 1/2 up.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExtraTrees {
    /// How it was grown.
    pub params: ForestParams,
    /// Feature count.
    pub dim: usize,
    /// The trees, each a flat node list with its root first.
    pub trees: Vec<Vec<Node>>,
}

impl ExtraTrees {
    /// Grow a forest on rows with labels (true: stable); both labels must be present. The two
    /// classes weigh alike in the impurity whatever their counts.
    pub fn train(rows: &[Vec<f64>], labels: &[bool], params: ForestParams) -> Result<ExtraTrees, String> {
        let n = rows.len();
        if n == 0 || labels.len() != n {
            return Err("no training rows".into());
        }
        let stable = labels.iter().filter(|&&l| l).count();
        if stable == 0 || stable == n {
            return Err("the training set has one label only (a classifier needs stable and unstable grasps)".into());
        }
        if params.trees == 0 || params.min_leaf == 0 {
            return Err(format!(
                "a forest needs at least one tree and one row per leaf (trees {}, min_leaf {})",
                params.trees, params.min_leaf
            ));
        }
        let dim = rows[0].len();
        if rows.iter().any(|r| r.len() != dim || r.iter().any(|v| !v.is_finite())) {
            return Err("training rows differ in length or hold a non-finite value".into());
        }
        let weights = [n as f64 / (2.0 * (n - stable) as f64), n as f64 / (2.0 * stable as f64)];
        let tries = match params.features_per_split {
            0 => ((dim as f64).sqrt().round() as usize).max(1),
            k => k.min(dim.max(1)),
        };
        let grower = Grower {
            rows,
            labels,
            weights,
            tries,
            min_leaf: params.min_leaf,
        };
        let trees = (0..params.trees)
            .into_par_iter()
            .map(|t| {
                let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
                rng.set_stream(t as u64);
                grower.tree(&mut rng)
            })
            .collect();
        Ok(ExtraTrees { params, dim, trees })
    }

    /// The stable probability of a row: the trees' mean leaf share, summed in tree order.
    pub fn probability(&self, x: &[f64]) -> f64 {
        // Eight trees are walked side by side: a walk is a chain of dependent loads, mostly
        // cache misses, and eight chains overlap their waits (measured 1.4x faster than one
        // tree after another, 100 trees on D1).
        const LANES: usize = 8;
        let mut sum = 0.0;
        for group in self.trees.chunks(LANES) {
            let mut at = [0u32; LANES];
            loop {
                let mut moved = false;
                for (tree, at) in group.iter().zip(&mut at) {
                    let node = &tree[*at as usize];
                    if node.feature != LEAF {
                        let v = x.get(node.feature as usize).copied().unwrap_or(0.0);
                        *at = if v <= node.threshold { node.left } else { node.right };
                        moved = true;
                    }
                }
                if !moved {
                    break;
                }
            }
            for (tree, &at) in group.iter().zip(&at) {
                sum += tree[at as usize].threshold;
            }
        }
        sum / self.trees.len().max(1) as f64
    }

    /// The class of a row: stable when at least half the trees' weight says so (as a model's
    /// decision, probability - 1/2, is stable from 0 up).
    pub fn predict(&self, x: &[f64]) -> bool {
        self.probability(x) >= 0.5
    }

    /// Whether every tree is well formed: children inside the tree and after their parent (so
    /// every walk ends), features below `dim`, finite thresholds, leaf shares in [0, 1].
    pub fn check(&self) -> Result<(), String> {
        if self.trees.is_empty() {
            return Err("the forest has no trees".into());
        }
        for (t, tree) in self.trees.iter().enumerate() {
            if tree.is_empty() {
                return Err(format!("tree {t} has no nodes"));
            }
            for (i, node) in tree.iter().enumerate() {
                let bad = if node.feature == LEAF {
                    !(0.0..=1.0).contains(&node.threshold)
                } else {
                    let child_ok = |c: u32| (c as usize) > i && (c as usize) < tree.len();
                    node.feature as usize >= self.dim
                        || !node.threshold.is_finite()
                        || !child_ok(node.left)
                        || !child_ok(node.right)
                };
                if bad {
                    return Err(format!("tree {t}, node {i} is malformed"));
                }
            }
        }
        Ok(())
    }
}

/// What every tree of one forest grows from.
struct Grower<'a> {
    rows: &'a [Vec<f64>],
    labels: &'a [bool],
    /// Weight of an unstable and of a stable row.
    weights: [f64; 2],
    tries: usize,
    min_leaf: usize,
}

impl Grower<'_> {
    fn tree(&self, rng: &mut ChaCha8Rng) -> Vec<Node> {
        let mut nodes = Vec::new();
        let mut all: Vec<usize> = (0..self.rows.len()).collect();
        self.grow(&mut all, &mut nodes, rng);
        nodes
    }

    /// Weighted (unstable, stable) sums of `rows`.
    fn masses(&self, rows: &[usize]) -> [f64; 2] {
        let mut m = [0.0; 2];
        for &r in rows {
            let c = usize::from(self.labels[r]);
            m[c] += self.weights[c];
        }
        m
    }

    /// Grow the subtree of `rows` depth first, its root at the end of `nodes`; returns its index.
    fn grow(&self, rows: &mut [usize], nodes: &mut Vec<Node>, rng: &mut ChaCha8Rng) -> u32 {
        let at = nodes.len();
        let mass = self.masses(rows);
        let share = mass[1] / (mass[0] + mass[1]);
        nodes.push(Node {
            feature: LEAF,
            threshold: share,
            left: 0,
            right: 0,
        });
        if mass[0] == 0.0 || mass[1] == 0.0 || rows.len() < 2 * self.min_leaf {
            return at as u32;
        }
        let Some((feature, threshold)) = self.split(rows, mass, rng) else {
            return at as u32;
        };
        // Partition in place: rows going left first.
        let mut k = 0;
        for i in 0..rows.len() {
            if self.rows[rows[i]][feature] <= threshold {
                rows.swap(i, k);
                k += 1;
            }
        }
        let (left_rows, right_rows) = rows.split_at_mut(k);
        let left = self.grow(left_rows, nodes, rng);
        let right = self.grow(right_rows, nodes, rng);
        nodes[at] = Node {
            feature: feature as u32,
            threshold,
            left,
            right,
        };
        at as u32
    }

    /// The best of up to `tries` random splits (features drawn without replacement, constant
    /// ones skipped, each at a uniform threshold between its extremes) that leaves `min_leaf`
    /// rows on each side, by weighted Gini impurity; `None` when no feature varies or no split
    /// keeps the leaves full.
    fn split(&self, rows: &[usize], mass: [f64; 2], rng: &mut ChaCha8Rng) -> Option<(usize, f64)> {
        let dim = self.rows[rows[0]].len();
        let mut order: Vec<usize> = (0..dim).collect();
        let parent = gini(mass);
        let mut best: Option<(f64, usize, f64)> = None;
        let mut tried = 0;
        for i in 0..dim {
            if tried == self.tries {
                break;
            }
            let j = rng.random_range(i..dim);
            order.swap(i, j);
            let f = order[i];
            let (lo, hi) = rows.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &r| {
                let v = self.rows[r][f];
                (lo.min(v), hi.max(v))
            });
            if hi <= lo {
                continue;
            }
            tried += 1;
            let t = lo + rng.random_range(0.0..1.0) * (hi - lo);
            let t = if t >= hi { lo } else { t };
            let (mut left, mut count) = ([0.0; 2], 0usize);
            for &r in rows {
                if self.rows[r][f] <= t {
                    let c = usize::from(self.labels[r]);
                    left[c] += self.weights[c];
                    count += 1;
                }
            }
            if count < self.min_leaf || rows.len() - count < self.min_leaf {
                continue;
            }
            let right = [mass[0] - left[0], mass[1] - left[1]];
            let (wl, wr) = (left[0] + left[1], right[0] + right[1]);
            let impurity = (wl * gini(left) + wr * gini(right)) / (wl + wr);
            let gain = parent - impurity;
            if best.is_none_or(|b| gain > b.0) {
                best = Some((gain, f, t));
            }
        }
        best.map(|(_, f, t)| (f, t))
    }
}

/// Gini impurity of weighted (unstable, stable) masses.
fn gini(m: [f64; 2]) -> f64 {
    let total = m[0] + m[1];
    if total <= 0.0 {
        return 0.0;
    }
    let p = m[1] / total;
    2.0 * p * (1.0 - p)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(trees: usize, seed: u64) -> ForestParams {
        ForestParams {
            trees,
            seed,
            min_leaf: 2,
            ..ForestParams::default()
        }
    }

    /// Two noisy clouds that a line through the origin separates, plus one useless feature.
    fn clouds(n: usize, seed: u64) -> (Vec<Vec<f64>>, Vec<bool>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (mut rows, mut labels) = (Vec::new(), Vec::new());
        for i in 0..n {
            let stable = i % 3 == 0; // unbalanced: one in three stable
            let a: f64 = rng.random_range(-1.0..1.0);
            let b: f64 = rng.random_range(0.2..1.0) * if stable { 1.0 } else { -1.0 };
            rows.push(vec![a + b, a - b, rng.random_range(-1.0..1.0)]);
            labels.push(stable);
        }
        (rows, labels)
    }

    #[test]
    fn a_separable_set_is_learned_and_new_rows_are_classed_right() {
        let (rows, labels) = clouds(300, 1);
        let forest = ExtraTrees::train(&rows, &labels, params(30, 7)).unwrap();
        forest.check().unwrap();
        for (r, &l) in rows.iter().zip(&labels) {
            assert_eq!(forest.predict(r), l);
        }
        let (test, truth) = clouds(300, 2);
        let right = test
            .iter()
            .zip(&truth)
            .filter(|(r, l)| forest.predict(r) == **l)
            .count();
        assert!(right >= 285, "{right} of 300 held-out rows right");
    }

    #[test]
    fn the_same_seed_grows_the_same_forest_whatever_the_threads() {
        let (rows, labels) = clouds(200, 3);
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let a = one.install(|| ExtraTrees::train(&rows, &labels, params(12, 5)).unwrap());
        let b = ExtraTrees::train(&rows, &labels, params(12, 5)).unwrap();
        assert_eq!(a, b);
        let c = ExtraTrees::train(&rows, &labels, params(12, 6)).unwrap();
        assert_ne!(a, c, "another seed draws other splits");
        // Every tree draws its own splits.
        assert_ne!(a.trees[0], a.trees[1]);
    }

    #[test]
    fn leaves_hold_at_least_min_leaf_rows_and_the_classes_weigh_alike() {
        let (rows, labels) = clouds(120, 4);
        let p = ForestParams {
            trees: 5,
            min_leaf: 7,
            ..ForestParams::default()
        };
        let forest = ExtraTrees::train(&rows, &labels, p).unwrap();
        for tree in &forest.trees {
            let mut reached = vec![0usize; tree.len()];
            for r in &rows {
                let mut at = 0;
                while tree[at].feature != LEAF {
                    let n = tree[at];
                    at = if r[n.feature as usize] <= n.threshold {
                        n.left
                    } else {
                        n.right
                    } as usize;
                }
                reached[at] += 1;
            }
            for (i, n) in tree.iter().enumerate() {
                if n.feature == LEAF {
                    assert!(reached[i] >= 7, "a leaf with {} rows", reached[i]);
                }
            }
        }
        // A stump at the root of a one-node forest reads the balanced share, not 1/3.
        let root = ExtraTrees::train(
            &rows,
            &labels,
            ForestParams {
                trees: 1,
                min_leaf: 1000,
                ..ForestParams::default()
            },
        )
        .unwrap();
        assert_eq!(root.trees[0].len(), 1);
        assert!((root.probability(&rows[0]) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn one_label_empty_input_and_malformed_trees_are_refused() {
        let (rows, _) = clouds(10, 5);
        assert!(
            ExtraTrees::train(&rows, &[true; 10], params(3, 1))
                .unwrap_err()
                .contains("one label")
        );
        assert!(ExtraTrees::train(&[], &[], params(3, 1)).is_err());
        let labels: Vec<bool> = (0..10).map(|i| i % 2 == 0).collect();
        assert!(ExtraTrees::train(&rows, &labels, params(0, 1)).is_err());
        let mut nan = rows.clone();
        nan[3][1] = f64::NAN;
        assert!(ExtraTrees::train(&nan, &labels, params(3, 1)).is_err());
        let mut forest = ExtraTrees::train(&rows, &labels, params(3, 1)).unwrap();
        forest.check().unwrap();
        let split = forest.trees[0].iter().position(|n| n.feature != LEAF).unwrap();
        forest.trees[0][split].left = split as u32; // a loop
        assert!(forest.check().unwrap_err().contains("tree 0"));
    }
}
