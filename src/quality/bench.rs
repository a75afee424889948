//! `grasplab bench quality`: epsilon timings against scipy's `ConvexHull` figures.

use std::time::Instant;

use super::{Contact, ContactModel, Grasp, QualityConfig, evaluate};

/// Contact counts timed, and scipy's `ConvexHull` milliseconds per grasp for them on this machine
/// (random contacts on a 5 cm sphere, mu 0.5, 8 edges; from the shared reference notes).
pub const SCIPY_MS: [(usize, f64); 5] = [(3, 2.35), (6, 9.9), (12, 35.0), (24, 138.0), (96, 3250.0)];

/// The project's seeded generator with the two draws the benchmark needs.
struct Rng(rand_chacha::ChaCha8Rng);
impl Rng {
    fn new(seed: u64) -> Self {
        Rng(rand::SeedableRng::seed_from_u64(seed))
    }
    fn next_f64(&mut self) -> f64 {
        rand::RngExt::random_range(&mut self.0, 0.0..1.0)
    }
    fn gaussian(&mut self) -> f64 {
        let u = self.next_f64().max(1e-300);
        let v = self.next_f64();
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

/// `n` contacts at uniformly random points of a sphere of radius `radius` centred at the origin,
/// normals inward, `max_radius` the radius: the benchmark's grasps.
pub fn random_sphere_grasp(n: usize, radius: f64, seed: u64) -> Grasp {
    let mut rng = Rng::new(seed ^ 0x5151_2024);
    let contacts = (0..n)
        .map(|_| {
            let d = loop {
                let d = [rng.gaussian(), rng.gaussian(), rng.gaussian()];
                let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                if l > 1e-9 {
                    break [d[0] / l, d[1] / l, d[2] / l];
                }
            };
            Contact::new([radius * d[0], radius * d[1], radius * d[2]], [-d[0], -d[1], -d[2]])
        })
        .collect();
    Grasp {
        center: [0.0; 3],
        max_radius: radius,
        contacts,
    }
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let k = v.len() / 2;
    if v.len() % 2 == 1 {
        v[k]
    } else {
        0.5 * (v[k - 1] + v[k])
    }
}

/// Median milliseconds per grasp over `grasps` (each timed `repeats` times), and the median over
/// the force-closure grasps alone.
fn time(grasps: &[Grasp], config: &QualityConfig, repeats: usize) -> (f64, f64, f64) {
    let mut all = Vec::new();
    let mut closure = Vec::new();
    let mut fc = 0usize;
    for g in grasps {
        for r in 0..repeats {
            let t0 = Instant::now();
            let q = evaluate(g, config).expect("valid benchmark grasp");
            let ms = t0.elapsed().as_secs_f64() * 1e3;
            all.push(ms);
            if q.force_closure() {
                closure.push(ms);
                if r == 0 {
                    fc += 1;
                }
            }
        }
    }
    (
        median(&mut all),
        median(&mut closure),
        fc as f64 / grasps.len().max(1) as f64,
    )
}

/// Time epsilon (and epsilon with volume) for 3, 6, 12, 24 and 96 seeded random contacts on a 5 cm
/// sphere (mu 0.5, 8 edges, point contacts), medians over repeated runs, and compare with scipy.
/// Takes about ten seconds in a release build.
pub fn bench_report() -> String {
    let eps_only = QualityConfig {
        volume: false,
        model: ContactModel::Point,
        ..QualityConfig::default()
    };
    let with_volume = QualityConfig {
        volume: true,
        ..eps_only
    };
    let mut s = String::new();
    if cfg!(debug_assertions) {
        s.push_str("warning: debug build; time a release build (cargo run --release)\n");
    }
    s.push_str("Ferrari-Canny L1 epsilon, random contacts on a 5 cm sphere, mu 0.5, 8 edges (ms per grasp, medians)\n");
    s.push_str(&format!(
        "{:>8} {:>6} {:>11} {:>9} {:>11} {:>13} {:>9} {:>10}\n",
        "contacts", "fc %", "epsilon ms", "x scipy", "fc-only ms", "+volume ms", "x scipy", "scipy ms"
    ));
    for (n, scipy) in SCIPY_MS {
        let (grasps, repeats, vol_grasps) = match n {
            3 => (400, 5, 40),
            6 => (200, 5, 20),
            12 => (100, 3, 10),
            24 => (40, 3, 5),
            _ => (12, 2, 2),
        };
        let set: Vec<Grasp> = (0..grasps)
            .map(|k| random_sphere_grasp(n, 0.05, 1000 * n as u64 + k))
            .collect();
        let (eps, fc_only, fc) = time(&set, &eps_only, repeats);
        let (vol, _, _) = time(&set[..vol_grasps], &with_volume, 1);
        let fc_only = if fc_only.is_finite() {
            format!("{fc_only:.4}")
        } else {
            "-".into()
        };
        s.push_str(&format!(
            "{:>8} {:>6.1} {:>11.4} {:>8.0}x {:>11} {:>13.3} {:>8.1}x {:>10}\n",
            n,
            fc * 100.0,
            eps,
            scipy / eps,
            fc_only,
            vol,
            scipy / vol,
            scipy
        ));
    }
    s.push_str(
        "epsilon: verdict and epsilon only (volume off); fc-only: median over the force-closure grasps;\n\
         +volume: epsilon and the full-hull volume (needs every hull facet, as scipy does).\n",
    );
    s
}
