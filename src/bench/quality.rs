//! `grasplab bench quality`: epsilon timings, ours against qhull's inner hull and scipy's
//! `ConvexHull` on the same wrench sets, in one sitting.

use std::path::Path;
use std::time::Instant;

use crate::quality::{Backend, ContactModel, Grasp, QualityConfig, evaluate_with, random_sphere_grasp, wrenches};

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

/// Timings of one backend over one size's grasps.
struct Timed {
    /// Median ms per grasp.
    ms: f64,
    /// Share of force-closure grasps.
    fc: f64,
    /// Mean inner-hull facets made per grasp.
    facets: f64,
    /// Each grasp's epsilon.
    epsilons: Vec<f64>,
}

/// Passes over a size's grasps go on until this much time has been spent (and at least the
/// size's repeats): a pass of the small sizes takes milliseconds, and on a shared machine a burst
/// of another process's work can cover one pass entirely.
const MIN_SECONDS: f64 = 1.0;

/// Median milliseconds per grasp over `grasps`: whole passes over the grasps, at least `repeats`
/// of them and at least [`MIN_SECONDS`] in all, so a burst of noise spoils some timings of every
/// grasp rather than every timing of some (the median then passes it by).
fn time(grasps: &[Grasp], config: &QualityConfig, repeats: usize, backend: Backend) -> Timed {
    let mut all = Vec::new();
    let (mut fc, mut facets) = (0usize, 0usize);
    let mut epsilons = Vec::new();
    let started = Instant::now();
    let mut pass = 0;
    while pass < repeats.max(1) || started.elapsed().as_secs_f64() < MIN_SECONDS {
        for g in grasps {
            let t0 = Instant::now();
            let q = evaluate_with(g, config, backend).expect("valid benchmark grasp");
            all.push(t0.elapsed().as_secs_f64() * 1e3);
            if pass == 0 {
                fc += q.force_closure() as usize;
                facets += q.inner_facets;
                epsilons.push(q.epsilon);
            }
        }
        pass += 1;
        if grasps.is_empty() {
            break;
        }
    }
    let n = grasps.len().max(1) as f64;
    Timed {
        ms: median(&mut all),
        fc: fc as f64 / n,
        facets: facets as f64 / n,
        epsilons,
    }
}

/// Contact counts timed: (contacts, grasps, repeats here, repeats for scipy).
const SIZES: [(usize, usize, usize, usize); 5] = [
    (3, 400, 5, 3),
    (6, 200, 5, 3),
    (12, 100, 3, 2),
    (24, 40, 3, 1),
    (96, 12, 2, 1),
];

/// The benchmark's grasps of `n` contacts.
fn grasps_of(n: usize, count: usize) -> Vec<Grasp> {
    (0..count)
        .map(|k| random_sphere_grasp(n, 0.05, 1000 * n as u64 + k as u64))
        .collect()
}

/// FNV-1a over every coordinate's bits: tells whether scipy's results are for these sets.
fn fingerprint(sets: &[Vec<Vec<[f64; 6]>>]) -> String {
    let bytes = sets
        .iter()
        .flatten()
        .flatten()
        .flatten()
        .flat_map(|w| w.to_bits().to_le_bytes());
    format!("{:016x}", crate::hash::fnv1a(bytes))
}

/// scipy's median ms and epsilons per contact count, from `dir/scipy.json` when it is for `print`.
fn scipy_results(dir: &Path, print: &str) -> Option<Vec<(usize, f64, Vec<f64>)>> {
    let text = std::fs::read_to_string(dir.join("scipy.json")).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    if v["fingerprint"].as_str()? != print {
        return None;
    }
    v["sizes"]
        .as_array()?
        .iter()
        .map(|s| {
            let eps = s["epsilons"]
                .as_array()?
                .iter()
                .map(|e| e.as_f64())
                .collect::<Option<Vec<_>>>()?;
            Some((s["contacts"].as_u64()? as usize, s["median_ms"].as_f64()?, eps))
        })
        .collect()
}

/// The script that times scipy, as `benches/scipy_quality.py` holds it.
const SCIPY_SCRIPT: &str = include_str!("../../benches/scipy_quality.py");

/// Time epsilon for 3, 6, 12, 24 and 96 seeded random contacts on a 5 cm sphere (mu 0.5, 8 edges,
/// point contacts), medians over repeated runs: the inner hull of our own, qhull's (the search as
/// it ran before), and ours with the volume. With `out`, the wrench sets go to `out/sets.json`
/// (and the script beside them); with `scipy`, `python3` runs the script on them now (in a
/// temporary folder when there is no `out`), and when `out/scipy.json` is for these sets the table
/// has scipy's figures and the ratios, and the largest difference from scipy's epsilons.
pub fn bench_report(out: Option<&Path>, scipy: bool) -> std::io::Result<String> {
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
    let sets: Vec<Vec<Grasp>> = SIZES.iter().map(|&(n, count, _, _)| grasps_of(n, count)).collect();
    let wrench_sets: Vec<Vec<Vec<[f64; 6]>>> = sets
        .iter()
        .map(|gs| {
            gs.iter()
                .map(|g| wrenches(g, &eps_only).expect("valid benchmark grasp"))
                .collect()
        })
        .collect();
    let print = fingerprint(&wrench_sets);
    let temp;
    let dir = match (out, scipy) {
        (Some(d), _) => Some(d.to_path_buf()),
        (None, true) => {
            temp = std::env::temp_dir().join(format!("grasplab-bench-quality-{}", std::process::id()));
            Some(temp)
        }
        (None, false) => None,
    };
    if let Some(dir) = &dir {
        std::fs::create_dir_all(dir)?;
        let sizes: Vec<serde_json::Value> = SIZES
            .iter()
            .zip(&wrench_sets)
            .map(|(&(n, _, _, repeats), w)| serde_json::json!({"contacts": n, "repeats": repeats, "grasps": w}))
            .collect();
        let json = serde_json::json!({"fingerprint": print, "sizes": sizes});
        std::fs::write(dir.join("sets.json"), serde_json::to_string(&json)?)?;
        std::fs::write(dir.join("scipy_quality.py"), SCIPY_SCRIPT)?;
        if scipy {
            let status = std::process::Command::new("python3")
                .arg(dir.join("scipy_quality.py"))
                .arg(dir.join("sets.json"))
                .arg(dir.join("scipy.json"))
                .stdout(std::process::Stdio::inherit())
                .status();
            match status {
                Ok(st) if st.success() => {}
                Ok(st) => s.push_str(&format!(
                    "warning: the scipy script failed ({st}); is scipy installed?\n"
                )),
                Err(e) => s.push_str(&format!("warning: cannot run python3: {e}\n")),
            }
        }
    }
    let theirs = dir.as_deref().and_then(|d| scipy_results(d, &print));
    s.push_str("Ferrari-Canny L1 epsilon, random contacts on a 5 cm sphere, mu 0.5, 8 edges (ms per grasp, medians)\n");
    s.push_str(&format!(
        "{:>8} {:>6} {:>10} {:>12} {:>7} {:>10} {:>9} {:>10} {:>11} {:>8} {:>11}\n",
        "contacts",
        "fc %",
        "ours ms",
        "qhull-path",
        "x",
        "scipy ms",
        "x scipy",
        "+volume",
        "facets",
        "ns/facet",
        "vs scipy eps"
    ));
    for (k, &(n, _, repeats, _)) in SIZES.iter().enumerate() {
        let grasps = &sets[k];
        let ours = time(grasps, &eps_only, repeats, Backend::Own);
        let qhull = time(grasps, &eps_only, repeats, Backend::Qhull);
        let vol = time(&grasps[..grasps.len().min(20)], &with_volume, 1, Backend::Own);
        let (scipy_ms, ratio, diff) = match theirs.as_ref().and_then(|t| t.iter().find(|t| t.0 == n)) {
            Some((_, ms, eps)) => {
                let worst = ours
                    .epsilons
                    .iter()
                    .zip(eps)
                    .map(|(a, b)| if *b > 0.0 { (a - b).abs() / b } else { a.abs() })
                    .fold(0.0, f64::max);
                (
                    format!("{ms:.3}"),
                    format!("{:.0}x", ms / ours.ms),
                    format!("{worst:.1e}"),
                )
            }
            None => ("-".into(), "-".into(), "-".into()),
        };
        s.push_str(&format!(
            "{:>8} {:>6.1} {:>10.4} {:>12.4} {:>6.1}x {:>10} {:>9} {:>10.3} {:>11.0} {:>8.0} {:>11}\n",
            n,
            ours.fc * 100.0,
            ours.ms,
            qhull.ms,
            qhull.ms / ours.ms,
            scipy_ms,
            ratio,
            vol.ms,
            ours.facets,
            ours.ms * 1e6 / ours.facets.max(1.0),
            diff
        ));
    }
    s.push_str(
        "ours: verdict and epsilon on the inner hull of our own (volume off); qhull-path: the same search\n\
         on qhull's incremental hull; +volume: ours and the full-hull volume (qhull, every facet, as scipy);\n\
         facets: inner-hull facets made per grasp; vs scipy eps: largest relative difference from scipy's epsilon.\n",
    );
    match (&dir, &theirs) {
        (Some(d), None) => s.push_str(&format!(
            "scipy: no results for these sets; run `python3 {0}/scipy_quality.py {0}/sets.json` and this bench again, or add --scipy\n",
            d.display()
        )),
        (None, _) => s.push_str("scipy: add --scipy (python3 with numpy and scipy) to time it on the same sets in this sitting\n"),
        _ => {}
    }
    Ok(s)
}
