//! Seeded random grasps, for the quality benchmark and the tests that check epsilon against qhull.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::UnitSphere;

use super::{Contact, Grasp};

/// `n` contacts at uniformly random points of a sphere of radius `radius` centred at the origin,
/// normals inward, `max_radius` the radius: the benchmark's grasps.
pub fn random_sphere_grasp(n: usize, radius: f64, seed: u64) -> Grasp {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5151_2024);
    let contacts = (0..n)
        .map(|_| {
            let d: [f64; 3] = rng.sample(UnitSphere);
            Contact::new([radius * d[0], radius * d[1], radius * d[2]], [-d[0], -d[1], -d[2]])
        })
        .collect();
    Grasp {
        center: [0.0; 3],
        max_radius: radius,
        contacts,
    }
}
