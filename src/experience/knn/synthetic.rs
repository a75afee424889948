//! Synthetic contact-set databases, for the kNN benchmark and the tests that check the search.
//!
//! The sets imitate what a hand with tactile skins records: a few contact patches somewhere on a
//! 150 mm hand, each a Gaussian blob of taxel centres, and one selected DOF (the Barrett spread).

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::experience::distance::ContactSet;

/// `n` hand-like contact sets, reproducible from `seed`: 2-4 patches with a Gaussian spread
/// (sigma 3-8 mm) centred anywhere in a 150 x 100 x 40 mm box around palm and fingers, 5-40
/// contacts per grasp (each on a random patch), points in mm, and one DOF uniform in [0, 1.05) rad.
pub fn synthetic_sets(n: usize, seed: u64) -> Vec<ContactSet> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| synthetic_set(&mut rng)).collect()
}

fn synthetic_set(rng: &mut ChaCha8Rng) -> ContactSet {
    let n_patches = rng.random_range(2..=4usize);
    let mut patches = [([0.0f32; 3], 0.0f32); 4];
    for p in patches.iter_mut().take(n_patches) {
        let c = [
            rng.random_range(0.0..150.0),
            rng.random_range(-50.0..50.0),
            rng.random_range(-20.0..20.0),
        ];
        *p = (c, rng.random_range(3.0..8.0));
    }
    let n_points = rng.random_range(5..=40usize);
    let points = (0..n_points)
        .map(|_| {
            let (c, sigma) = patches[rng.random_range(0..n_patches)];
            [
                c[0] + sigma * gauss(rng),
                c[1] + sigma * gauss(rng),
                c[2] + sigma * gauss(rng),
            ]
        })
        .collect();
    ContactSet {
        points,
        dofs: vec![rng.random_range(0.0..1.05)],
    }
}

/// A standard normal sample.
fn gauss(rng: &mut ChaCha8Rng) -> f32 {
    rng.sample(rand_distr::StandardNormal)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn synthetic_sets_are_reproducible_and_hand_like() {
        let a = synthetic_sets(200, 3);
        assert_eq!(a, synthetic_sets(200, 3));
        assert_ne!(a, synthetic_sets(200, 4));
        for s in &a {
            assert!((5..=40).contains(&s.points.len()));
            assert_eq!(s.dofs.len(), 1);
            assert!((0.0..1.05).contains(&s.dofs[0]));
            // Patch centres lie in the box; 8 sigma beyond it would be a generator bug.
            for p in &s.points {
                assert!(
                    p[0] > -70.0 && p[0] < 220.0 && p[1].abs() < 120.0 && p[2].abs() < 90.0,
                    "{p:?}"
                );
            }
        }
        let mean = a.iter().map(|s| s.points.len()).sum::<usize>() as f64 / a.len() as f64;
        assert!((18.0..27.0).contains(&mean), "mean {mean}");
    }
}
