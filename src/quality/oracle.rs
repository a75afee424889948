//! Seeded wrench sets for checking the epsilon search's inner hull against qhull's: random grasps
//! of every size the benchmark times, and the degenerate cases (coplanar, collinear and duplicate
//! contacts, huge and tiny coordinates, force closure by a hair).

use std::fmt;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::epsilon::{Analysis, Kind};
use super::hull::W6;
use super::{Contact, ContactModel, QualityConfig, random_sphere_grasp, wrenches};

/// The 6-D cross-polytope's vertices (+/- each unit axis): epsilon 1/sqrt(6), 2^6 facets.
pub(crate) fn cross_polytope() -> Vec<W6> {
    let mut pts = Vec::new();
    for k in 0..6 {
        for s in [1.0, -1.0] {
            let mut p = [0.0; 6];
            p[k] = s;
            pts.push(p);
        }
    }
    pts
}

/// The kinds of set, in turn.
const KINDS: usize = 8;

/// `count` wrench sets from `seed`, the same ones for the same seed.
pub(crate) fn oracle_sets(count: usize, seed: u64) -> impl Iterator<Item = Vec<W6>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..count).map(move |k| one_set(k, &mut rng))
}

fn one_set(k: usize, rng: &mut ChaCha8Rng) -> Vec<W6> {
    let sizes = [3, 4, 6, 8, 12, 16, 24, 48];
    // One set in fifty has 96 contacts (qhull takes ~70 ms on those).
    let n = if k % 50 == 49 {
        96
    } else {
        sizes[rng.random_range(0..sizes.len())]
    };
    let config = QualityConfig {
        friction: rng.random_range(0.2..1.2),
        edges: rng.random_range(3..9),
        model: if rng.random_range(0..4) == 0 {
            ContactModel::soft()
        } else {
            ContactModel::Point
        },
        volume: false,
        force_weighted: false,
    };
    let mut grasp = random_sphere_grasp(n, 0.05, rng.random_range(0..u64::MAX));
    let tilt = |rng: &mut ChaCha8Rng, c: &mut Contact, amount: f64| {
        c.normal = c.normal.map(|x| x + amount * rng.random_range(-1.0..1.0));
    };
    match k % KINDS {
        // Plain random contacts on a sphere.
        0 | 1 => {}
        // Tilted normals and scattered radii.
        2 => {
            for c in grasp.contacts.iter_mut() {
                let s = rng.random_range(0.3..1.0);
                c.position = c.position.map(|x| x * s);
                tilt(rng, c, 0.4);
            }
        }
        // Coplanar contacts (all on the equator), normals in or out of that plane.
        3 => {
            let out_of_plane = rng.random_range(0..2) == 0;
            for c in grasp.contacts.iter_mut() {
                c.position[2] = 0.0;
                let l = (c.position[0].powi(2) + c.position[1].powi(2)).sqrt().max(1e-9);
                c.position = [0.05 * c.position[0] / l, 0.05 * c.position[1] / l, 0.0];
                c.normal = [-c.position[0] / 0.05, -c.position[1] / 0.05, 0.0];
                if out_of_plane {
                    tilt(rng, c, 0.5);
                }
            }
        }
        // Collinear contacts (on the x axis), normals across it.
        4 => {
            for c in grasp.contacts.iter_mut() {
                let x = rng.random_range(-0.05..0.05);
                c.position = [x, 0.0, 0.0];
                let a: f64 = rng.random_range(0.0..std::f64::consts::TAU);
                c.normal = [0.0, a.cos(), a.sin()];
            }
        }
        // Duplicated contacts.
        5 => {
            let copies: Vec<Contact> = grasp.contacts.iter().step_by(2).copied().collect();
            grasp.contacts.extend(copies);
        }
        // Huge or tiny coordinates (and torque radius with them).
        6 => {
            let s = if rng.random_range(0..2) == 0 { 1e6 } else { 1e-6 };
            for c in grasp.contacts.iter_mut() {
                c.position = c.position.map(|x| x * s);
            }
            grasp.max_radius *= s;
        }
        // Force closure by a hair: handled below on the wrenches.
        _ => {}
    }
    let mut w = wrenches(&grasp, &config).unwrap_or_default();
    if k % KINDS == 7 && !w.is_empty() {
        // Shift every wrench along one wrench's direction until the origin is nearly on the
        // boundary: a tiny positive epsilon or none, either side of the closure threshold.
        let pick = w[rng.random_range(0..w.len())];
        let l = pick.iter().map(|x| x * x).sum::<f64>().sqrt();
        let t = rng.random_range(0.5..1.5) * l;
        w.iter_mut()
            .for_each(|p| p.iter_mut().zip(&pick).for_each(|(x, d)| *x -= t * d / l * 0.99));
    }
    w
}

/// What a run of the oracle saw.
#[derive(Default, Debug)]
pub(crate) struct OracleStats {
    pub sets: usize,
    pub closures: usize,
    pub outside: usize,
    pub degenerate: usize,
    pub largest_relative: f64,
    /// Sets where our hull failed its checks and the analysis fell back (and qhull's did).
    pub fallbacks: usize,
    pub fallbacks_qhull: usize,
    pub facets_ours: usize,
    pub facets_qhull: usize,
}

impl OracleStats {
    pub(crate) fn record(&mut self, ours: &Analysis, qhull: &Analysis) {
        self.sets += 1;
        match qhull.kind {
            Kind::Closure => self.closures += 1,
            Kind::Outside => self.outside += 1,
            Kind::Degenerate(_) => self.degenerate += 1,
        }
        if qhull.epsilon > 0.0 {
            let rel = (ours.epsilon - qhull.epsilon).abs() / qhull.epsilon;
            self.largest_relative = self.largest_relative.max(rel);
        }
        if ours.fell_back() {
            self.fallbacks += 1;
        }
        if qhull.fell_back() {
            self.fallbacks_qhull += 1;
        }
        self.facets_ours += ours.facets_made;
        self.facets_qhull += qhull.facets_made;
    }
}

impl fmt::Display for OracleStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "oracle: {} sets ({} force closure, {} outside, {} degenerate), largest relative epsilon \
             difference {:.1e}, fallbacks: ours {}, qhull {}; inner-hull facets made: ours {}, qhull {}",
            self.sets,
            self.closures,
            self.outside,
            self.degenerate,
            self.largest_relative,
            self.fallbacks,
            self.fallbacks_qhull,
            self.facets_ours,
            self.facets_qhull
        )
    }
}
