//! Grasp quality: hand-derived cases, an independent brute-force implementation, file input.
//!
//! Conventions used in the derivations: a contact at `p` on a sphere of radius `R` centred at the
//! origin, normal `n = -p/R` (inward), `rho = R`. Then `(p - c)/rho = -n` and an edge wrench is
//! `w = [n + mu t ; -mu n x t]` for a unit tangent `t` of the cone. For a direction `u = (a ; b)`
//! its support value is `u . w = a . n + mu t . (a - b x n)` (using `b . (n x t) = t . (b x n)`).

#![allow(clippy::needless_range_loop)] // small dense linear algebra reads best with indices

use std::f64::consts::PI;
use std::io::Write;

use grasplab::quality::{
    self, Contact, ContactModel, Grasp, QualityConfig, QualityResult, Verdict, evaluate, wrench_space_quality, wrenches,
};

type W = [f64; 6];

fn sphere_grasp(points: &[[f64; 3]], radius: f64) -> Grasp {
    Grasp {
        center: [0.0; 3],
        max_radius: radius,
        contacts: points
            .iter()
            .map(|p| {
                let l = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
                Contact::new(p.map(|x| x / l * radius), p.map(|x| -x / l))
            })
            .collect(),
    }
}

fn config(friction: f64, edges: usize) -> QualityConfig {
    QualityConfig {
        friction,
        edges,
        ..QualityConfig::default()
    }
}

fn q(grasp: &Grasp, cfg: &QualityConfig) -> QualityResult {
    let r = evaluate(grasp, cfg).expect("valid grasp");
    assert!(r.epsilon.is_finite() && r.epsilon >= 0.0, "epsilon {}", r.epsilon);
    if let Some(v) = r.volume {
        assert!(v.is_finite() && v >= 0.0, "volume {v}");
    }
    r
}

// ---------------------------------------------------------------------------------------------
// Hand-derived cases
// ---------------------------------------------------------------------------------------------

/// Checks the reference value: contacts on the +/-x, +/-y, +/-z axes of a sphere, mu 0.5, 8 edges,
/// rho = radius give epsilon = 1/sqrt(6). (With `u = (0 ; b)`, `b = (1,1,1)/sqrt(3)`, every contact's
/// support is `mu |b x n| = mu sqrt(2/3) = 1/sqrt(6)`, the cone's diagonal edge lying exactly along
/// `b x n`.) Also: the verdict, the JSON shape and that the radius does not matter.
#[test]
fn six_axis_contacts_give_one_over_sqrt6() {
    let axes = [
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
    ];
    for radius in [0.05, 1.0, 3e-6] {
        let r = q(&sphere_grasp(&axes, radius), &config(0.5, 8));
        assert_eq!(r.verdict, Verdict::ForceClosure);
        assert!(
            (r.epsilon - 1.0 / 6f64.sqrt()).abs() < 1e-9,
            "radius {radius}: {}",
            r.epsilon
        );
        assert!(r.volume.unwrap() > 0.0);
    }
    let r = q(&sphere_grasp(&axes, 0.05), &config(0.5, 8));
    let json = serde_json::to_value(&r).unwrap();
    let obj = json.as_object().unwrap();
    let mut keys: Vec<&str> = obj.keys().map(String::as_str).collect();
    keys.sort();
    assert_eq!(keys, ["epsilon", "force_closure", "reason", "volume"]);
    assert_eq!(obj["force_closure"], true);
    assert_eq!(obj["reason"], "force closure");
    assert!(
        r.line().contains("force closure") && r.line().contains("0.408248"),
        "{}",
        r.line()
    );
}

/// Checks a single contact: its 8 edge wrenches `[n ; r x n] + mu cos(th) [t1 ; r x t1] +
/// mu sin(th) [t2 ; r x t2]` lie on a circle in a 2-plane, so they span 2 of the 6 dimensions:
/// no force closure, epsilon 0, volume 0, and the reason says so.
#[test]
fn single_contact_is_degenerate() {
    let g = sphere_grasp(&[[1.0, 0.0, 0.0]], 0.05);
    let r = q(&g, &config(0.5, 8));
    assert_eq!(r.epsilon, 0.0);
    assert_eq!(r.volume, Some(0.0));
    assert!(!r.force_closure());
    match &r.verdict {
        Verdict::Degenerate { reason } => assert_eq!(
            reason,
            "the 8 distinct wrenches span fewer than 6 dimensions (relative tolerance 1e-9)"
        ),
        v => panic!("expected degenerate, got {v:?}"),
    }
    // Frictionless: the 8 edges coincide, one distinct wrench.
    let r = q(&g, &config(0.0, 8));
    assert_eq!(r.distinct_wrenches, 1);
    match &r.verdict {
        Verdict::Degenerate { reason } => assert_eq!(
            reason,
            "1 distinct wrench: a full-dimensional hull in 6-D needs at least 7"
        ),
        v => panic!("expected degenerate, got {v:?}"),
    }
}

/// The 5-D epsilon of two antipodal point contacts on the x axis (derived below).
///
/// Contact at `+R x` has `n = -x`, contact at `-R x` has `n = +x`; the convention gives both the
/// tangents `t1 = +/-z, t2 = y`, so both cones have the 8 tangent directions at 45 degrees in the
/// yz-plane. Torques: `-mu n x t`, i.e. `+mu x x t` for the first and `-mu x x t` for the second:
/// never any torque about x. In coordinates `(f_x ; v = f_yz ; r = tau_yz)`, with `J` the 90-degree
/// rotation (`x x t = J t`): contact 1 gives `(-1 ; mu t ; mu J t)`, contact 2 `(1 ; mu t ; -mu J t)`.
/// The orthogonal change `A = (v + J^T r)/sqrt2`, `B = (v - J^T r)/sqrt2` makes them
/// `(-1 ; k t ; 0)` and `(1 ; 0 ; k t)`, `k = sqrt(2) mu`. For a unit direction `(alpha ; a ; b)` the
/// support is `max(-alpha + k h8(a), alpha + k h8(b))`, `h8` the octagon's support, at least
/// `cos(pi/8) |.|` with equality between two vertices. With `c = cos(pi/8)`, the least support over
/// unit directions: balance `alpha = kc(|a| - |b|)/2`, value `kc(|a| + |b|)/2`, subject to
/// `k^2c^2(|a|-|b|)^2/4 + |a|^2 + |b|^2 = 1`; the sum `s = |a| + |b|` is least with `|b| = 0`,
/// `s^2 = 4/(4 + k^2 c^2)`, so `eps5 = kc / sqrt(4 + k^2 c^2)` (0.310494 for mu = 0.5).
fn antipodal_eps5(mu: f64) -> f64 {
    let kc = 2f64.sqrt() * mu * (PI / 8.0).cos();
    kc / (4.0 + kc * kc).sqrt()
}

/// Checks two antipodal point contacts: every wrench has zero torque about their axis, so the
/// wrenches lie in the hyperplane `tau_x = 0` and cannot resist a torque about it: not force closure
/// (qhull finds the set flat: degenerate), epsilon 0.
#[test]
fn two_antipodal_point_contacts_cannot_resist_axial_torque() {
    let g = sphere_grasp(&[[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]], 0.05);
    let cfg = config(0.5, 8);
    let w = wrenches(&g, &cfg).unwrap();
    assert_eq!(w.len(), 16);
    assert!(w.iter().all(|w| w[3].abs() < 1e-15), "torque about x must vanish");
    let r = q(&g, &cfg);
    assert!(!r.force_closure());
    assert_eq!(r.epsilon, 0.0);
    assert!(matches!(r.verdict, Verdict::Degenerate { .. }), "{:?}", r.verdict);
}

/// Checks what soft fingers change for the antipodal pair: each contact adds the pure torques
/// `[0 ; +/- gamma' x]`, `gamma' = pi r^2 mu / rho`. The point-contact set `P` spans the 5-D
/// hyperplane `tau_x = 0` with the origin inside it (distance `eps5` to its boundary, derived at
/// `antipodal_eps5`), so the hull becomes the bipyramid over `P` with apexes `+/- gamma' e_taux`:
/// force closure. Its facets join a facet of `P` (normal `u`, distance `d`) to an apex; the
/// hyperplane `u . x + (d / gamma') tau_x = d` is at distance `d gamma' / sqrt(d^2 + gamma'^2)`,
/// increasing in `d`, so `eps = eps5 gamma' / sqrt(eps5^2 + gamma'^2)`: tiny for Dex-Net's 5 mm
/// patch on a 5 cm object (7.85e-4), larger for a 2 cm patch.
#[test]
fn two_antipodal_soft_fingers_close_with_derived_epsilon() {
    let radius = 0.05;
    let g = sphere_grasp(&[[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]], radius);
    for (patch, model) in [
        (quality::DEFAULT_PATCH_RADIUS, ContactModel::soft()),
        (0.02, ContactModel::SoftFinger { patch_radius: 0.02 }),
    ] {
        let mu = 0.5;
        let cfg = QualityConfig { model, ..config(mu, 8) };
        let gamma = PI * patch * patch * mu / radius;
        let d = antipodal_eps5(mu);
        let expect = d * gamma / (d * d + gamma * gamma).sqrt();
        let r = q(&g, &cfg);
        assert_eq!(r.verdict, Verdict::ForceClosure, "patch {patch}");
        assert!(
            (r.epsilon - expect).abs() < 1e-9,
            "patch {patch}: {} vs {expect}",
            r.epsilon
        );
    }
    // Large apexes (gamma' = 3) bring epsilon close to eps5 itself: eps5 * 3 / sqrt(eps5^2 + 9).
    let mut w = wrenches(&g, &config(0.5, 8)).unwrap();
    w.push([0.0, 0.0, 0.0, 3.0, 0.0, 0.0]);
    w.push([0.0, 0.0, 0.0, -3.0, 0.0, 0.0]);
    let d = antipodal_eps5(0.5);
    let r = wrench_space_quality(&w, false);
    assert!(
        (r.epsilon - d * 3.0 / (d * d + 9.0).sqrt()).abs() < 1e-9,
        "{}",
        r.epsilon
    );
}

/// Checks a symmetric three-contact grasp, contacts at `+R x, +R y, +R z` (3-fold symmetric about
/// (1,1,1)): every edge force is `f = -e_k + mu t` with `t` a unit tangent of `e_k`, so
/// `(1,1,1) . f = -1 + mu (1,1,1) . t <= -1 + mu sqrt(2)` (the largest `(1,1,1) . t` over unit
/// `t` perpendicular to `e_k` is sqrt 2). With mu 0.5 every wrench has `(1,1,1) . f < 0`: the
/// origin is strictly outside, epsilon 0. With 4 edges (tangents along the axes) and mu 1 the largest
/// `(1,1,1) . t` is 1, so `(1,1,1) . f <= 0` with equality on some edges: the origin is on the
/// boundary, still epsilon 0. With 8 edges and mu 1 the diagonal edges pass the plane, and the
/// brute-force test below finds closure (0.106).
#[test]
fn three_contacts_in_one_octant_are_not_closure() {
    let g = sphere_grasp(&[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], 0.05);
    for (mu, m) in [(0.5, 8), (1.0, 4)] {
        let w = wrenches(&g, &config(mu, m)).unwrap();
        assert!(w.iter().all(|w| w[0] + w[1] + w[2] <= 1e-12), "mu {mu} m {m}");
        let r = q(&g, &config(mu, m));
        assert_eq!(r.verdict, Verdict::OriginOutside, "mu {mu} m {m}");
        assert_eq!(r.epsilon, 0.0);
        assert!(r.volume.unwrap() > 0.0);
    }
    let r = q(&g, &config(1.0, 8));
    assert!(r.force_closure());
    let b = brute(&wrenches(&g, &config(1.0, 8)).unwrap());
    assert!((r.epsilon - b.eps).abs() < 1e-9);
}

/// Checks a symmetric four-contact grasp: contacts at `+/-R x, +/-R y`, 4 edges (tangents along the
/// axes), epsilon = mu / sqrt(3).
///
/// Upper bound: `u = (0 ; b)`, `b = (1,1,1)/sqrt3`. For `n = +/-x` the support is
/// `mu max(|b_y|, |b_z|)` (tangents `+/-y, +/-z`, `b x n` has components `(+/-b_z, -/+b_y)` there),
/// for `n = +/-y` it is `mu max(|b_x|, |b_z|)`: all equal `mu / sqrt3`.
/// Lower bound (sketch): averaging the supports of the two contacts of a pair cancels the `a . n`
/// terms, and `|p - q| + |p + q| = 2 max(|p|, |q|)` leaves
/// `h(u) >= mu max(|a_y|, |a_z|, |b_y|, |b_z|)` from the x pair and
/// `mu max(|a_x|, |a_z|, |b_x|, |b_z|)` from the y pair; with `a = 0` this is `mu |b|_inf >= mu/sqrt3`,
/// and with only `a_z` it is `mu max(|b_z|, |a_z| + |b_x|, |a_z| + |b_y|) >= mu/sqrt3` (least at
/// `a_z = 0`). The brute force confirms no facet is nearer. Adding a fifth contact at `+R z` leaves
/// the same facet nearest (its support along `u` is `mu max(|b_x|, |b_y|)` too).
#[test]
fn four_contacts_on_two_axes() {
    let four = [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, -1.0, 0.0]];
    for mu in [0.25, 0.5, 1.0] {
        let g = sphere_grasp(&four, 0.05);
        let r = q(&g, &config(mu, 4));
        assert_eq!(r.verdict, Verdict::ForceClosure);
        assert!((r.epsilon - mu / 3f64.sqrt()).abs() < 1e-9, "mu {mu}: {}", r.epsilon);
        let b = brute(&wrenches(&g, &config(mu, 4)).unwrap());
        assert!(
            (b.eps - mu / 3f64.sqrt()).abs() < 1e-9,
            "brute force, mu {mu}: {}",
            b.eps
        );
        let mut five = four.to_vec();
        five.push([0.0, 0.0, 1.0]);
        let r = q(&sphere_grasp(&five, 0.05), &config(mu, 4));
        assert!(
            (r.epsilon - mu / 3f64.sqrt()).abs() < 1e-9,
            "five, mu {mu}: {}",
            r.epsilon
        );
    }
}

/// Checks that duplicated contacts change nothing and that soft fingers never lower epsilon (they
/// only add wrenches), and that no contacts give the NoContacts verdict.
#[test]
fn duplicates_soft_fingers_and_no_contacts() {
    let g = quality::random_sphere_grasp(6, 0.05, 7);
    let base = q(&g, &config(0.5, 8));
    let mut dup = g.clone();
    dup.contacts.extend(g.contacts.iter().copied());
    dup.contacts.push(g.contacts[0]);
    let r = q(&dup, &config(0.5, 8));
    assert_eq!(r.distinct_wrenches, base.distinct_wrenches);
    assert!((r.epsilon - base.epsilon).abs() < 1e-12);
    assert!((r.volume.unwrap() - base.volume.unwrap()).abs() < 1e-9 * base.volume.unwrap().max(1.0));
    let soft = q(
        &g,
        &QualityConfig {
            model: ContactModel::soft(),
            ..config(0.5, 8)
        },
    );
    assert!(soft.epsilon >= base.epsilon - 1e-10);
    let none = q(&Grasp { contacts: vec![], ..g }, &config(0.5, 8));
    assert_eq!(none.verdict, Verdict::NoContacts);
    assert_eq!(none.epsilon, 0.0);
    assert_eq!(serde_json::to_value(&none).unwrap()["reason"], "no contacts");
}

/// Checks that invalid input is refused with the value at fault named.
#[test]
fn invalid_input_names_the_field() {
    let mut g = sphere_grasp(&[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], 0.05);
    g.contacts[1].normal = [0.0; 3];
    assert_eq!(evaluate(&g, &config(0.5, 8)).unwrap_err().field, "contacts[1].normal");
    g.contacts[1].normal = [0.0, 0.0, 1.0];
    g.contacts[0].position[2] = f64::NAN;
    assert_eq!(evaluate(&g, &config(0.5, 8)).unwrap_err().field, "contacts[0].position");
    g.contacts[0].position[2] = 0.0;
    assert_eq!(evaluate(&g, &config(-0.1, 8)).unwrap_err().field, "friction");
    assert_eq!(evaluate(&g, &config(0.5, 2)).unwrap_err().field, "edges");
    g.max_radius = 0.0;
    assert_eq!(evaluate(&g, &config(0.5, 8)).unwrap_err().field, "max_radius");
}

// ---------------------------------------------------------------------------------------------
// Independent slow implementation: brute-force facet enumeration
// ---------------------------------------------------------------------------------------------

/// Brute-force facets of the hull of a small 6-D point set: every 6-subset whose hyperplane has all
/// points on one side. Independent of qhull and of the module (its own linear algebra).
struct Brute {
    /// The points span 6-D.
    full: bool,
    /// Least signed distance from the origin to a supporting facet plane (negative: outside), or 0
    /// when not full-dimensional.
    signed: f64,
    /// Epsilon: `signed` when the points are full-dimensional and it is positive, else 0.
    eps: f64,
    /// Supporting planes: unit outer normal and offset (`u . x <= d` inside) and the subset.
    planes: Vec<(W, f64, [usize; 6])>,
}

fn det(m: &mut [[f64; 5]; 5]) -> f64 {
    let mut d = 1.0;
    for c in 0..5 {
        let p = (c..5).max_by(|&a, &b| m[a][c].abs().total_cmp(&m[b][c].abs())).unwrap();
        if m[p][c] == 0.0 {
            return 0.0;
        }
        if p != c {
            m.swap(p, c);
            d = -d;
        }
        d *= m[c][c];
        for r in c + 1..5 {
            let f = m[r][c] / m[c][c];
            for k in c..5 {
                m[r][k] -= f * m[c][k];
            }
        }
    }
    d
}

/// Symmetric 6x6 eigen-decomposition by cyclic Jacobi rotations: (eigenvalues, eigenvectors as
/// columns).
fn jacobi(mut a: [[f64; 6]; 6]) -> ([f64; 6], [[f64; 6]; 6]) {
    let mut v = [[0.0; 6]; 6];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for _ in 0..100 {
        let off: f64 = (0..6)
            .flat_map(|i| (0..6).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i][j] * a[i][j])
            .sum();
        let diag: f64 = (0..6).map(|i| a[i][i] * a[i][i]).sum();
        if off <= 1e-40 * diag.max(1e-300) {
            break;
        }
        for p in 0..6 {
            for q in p + 1..6 {
                if a[p][q].abs() < 1e-300 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..6 {
                    let (akp, akq) = (a[k][p], a[k][q]);
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for k in 0..6 {
                    let (apk, aqk) = (a[p][k], a[q][k]);
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                for row in v.iter_mut() {
                    let (vkp, vkq) = (row[p], row[q]);
                    row[p] = c * vkp - s * vkq;
                    row[q] = s * vkp + c * vkq;
                }
            }
        }
    }
    ([0, 1, 2, 3, 4, 5].map(|i| a[i][i]), v)
}

/// Brute force. Facets are found in whitened coordinates (an affine map that makes the point set's
/// covariance the identity: being a facet is affine-invariant, and thin sets become well
/// conditioned), and their planes are mapped back to measure the origin's distance.
fn brute(points: &[W]) -> Brute {
    let n = points.len();
    let mean: W = [0, 1, 2, 3, 4, 5].map(|k| points.iter().map(|p| p[k]).sum::<f64>() / n as f64);
    let mut cov = [[0.0; 6]; 6];
    for p in points {
        for i in 0..6 {
            for j in 0..6 {
                cov[i][j] += (p[i] - mean[i]) * (p[j] - mean[j]) / n as f64;
            }
        }
    }
    let (vals, vecs) = jacobi(cov);
    let top = vals.iter().cloned().fold(0.0, f64::max);
    let full = n >= 7 && top > 0.0 && vals.iter().all(|&l| l > 1e-22 * top);
    // y = A (x - mean), A = diag(1/sqrt(l)) V^T
    let a: [[f64; 6]; 6] =
        [0, 1, 2, 3, 4, 5].map(|i| [0, 1, 2, 3, 4, 5].map(|k| vecs[k][i] / vals[i].max(1e-300).sqrt()));
    let y: Vec<W> = points
        .iter()
        .map(|p| [0, 1, 2, 3, 4, 5].map(|i| (0..6).map(|k| a[i][k] * (p[k] - mean[k])).sum()))
        .collect();
    let scale = y
        .iter()
        .map(|p| p.iter().map(|x| x * x).sum::<f64>().sqrt())
        .fold(0.0, f64::max);
    let mut planes = Vec::new();
    let mut signed = f64::INFINITY;
    if full {
        let mut idx = [0usize, 1, 2, 3, 4, 5];
        'subsets: loop {
            let rows: Vec<W> = (1..6)
                .map(|r| [0, 1, 2, 3, 4, 5].map(|k| y[idx[r]][k] - y[idx[0]][k]))
                .collect();
            let mut u = [0.0; 6];
            for (col, uk) in u.iter_mut().enumerate() {
                let mut m = [[0.0; 5]; 5];
                for r in 0..5 {
                    let mut c2 = 0;
                    for c in 0..6 {
                        if c != col {
                            m[r][c2] = rows[r][c];
                            c2 += 1;
                        }
                    }
                }
                *uk = if col % 2 == 0 { det(&mut m) } else { -det(&mut m) };
            }
            let len = u.iter().map(|x| x * x).sum::<f64>().sqrt();
            if len > 1e-9 * scale.powi(5) {
                let mut u = u.map(|x| x / len);
                let d0: f64 = (0..6).map(|k| u[k] * y[idx[0]][k]).sum();
                let tol = 1e-10 * scale;
                let (mut hi, mut lo) = (f64::NEG_INFINITY, f64::INFINITY);
                for p in &y {
                    let v: f64 = (0..6).map(|k| u[k] * p[k]).sum::<f64>() - d0;
                    hi = hi.max(v);
                    lo = lo.min(v);
                }
                let supporting = if hi <= tol {
                    true
                } else if lo >= -tol {
                    u = u.map(|x| -x);
                    true
                } else {
                    false
                };
                if supporting {
                    // Back to the original coordinates: u . A (x - mean) <= d_y.
                    let d_y: f64 = (0..6).map(|k| u[k] * y[idx[0]][k]).sum();
                    let nrm: W = [0, 1, 2, 3, 4, 5].map(|k| (0..6).map(|i| u[i] * a[i][k]).sum());
                    let l = nrm.iter().map(|x| x * x).sum::<f64>().sqrt();
                    let nrm = nrm.map(|x| x / l);
                    let d = (d_y
                        + (0..6)
                            .map(|k| (0..6).map(|i| u[i] * a[i][k]).sum::<f64>() * mean[k])
                            .sum::<f64>())
                        / l;
                    signed = signed.min(d);
                    planes.push((nrm, d, idx));
                }
            }
            // next 6-subset in lexicographic order
            let mut i = 6;
            loop {
                if i == 0 {
                    break 'subsets;
                }
                i -= 1;
                if idx[i] < n - 6 + i {
                    break;
                }
            }
            idx[i] += 1;
            for j in i + 1..6 {
                idx[j] = idx[j - 1] + 1;
            }
        }
    }
    if !signed.is_finite() {
        signed = 0.0;
    }
    Brute {
        full,
        signed,
        eps: if full && signed > 0.0 { signed } else { 0.0 },
        planes,
    }
}

/// Seeded generator for the random sets (the project's ChaCha8).
struct Rng(rand_chacha::ChaCha8Rng);
impl Rng {
    fn new(seed: u64) -> Self {
        Rng(rand::SeedableRng::seed_from_u64(seed))
    }
    fn f(&mut self) -> f64 {
        rand::RngExt::random_range(&mut self.0, 0.0..1.0)
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.f()
    }
    fn unit(&mut self) -> [f64; 3] {
        loop {
            let v = [self.range(-1.0, 1.0), self.range(-1.0, 1.0), self.range(-1.0, 1.0)];
            let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            if l > 0.1 && l <= 1.0 {
                return v.map(|x| x / l);
            }
        }
    }
}

/// A random small grasp: kind 0 on a sphere, 1 anywhere with normals roughly inward, 2 with
/// duplicated contacts, 3 coplanar (all in z = 0, normals in the plane), 4 tiny (1e-6) object,
/// 5 tiny contact spread on a large object (nearly flat torques), 6 nearly coincident contacts.
fn random_grasp(rng: &mut Rng, kind: usize) -> (Grasp, QualityConfig) {
    let n = 2 + (rng.f() * 3.0) as usize; // 2..4 contacts
    let soft = rng.f() < 0.3;
    let edges = if soft { 3 } else { 3 + (rng.f() * 2.0) as usize }; // 3 or 4 edges: small sets
    let mu = rng.range(0.2, 1.2);
    let radius = if kind == 4 { 1e-6 } else { 0.05 };
    let mut contacts = Vec::new();
    for _ in 0..n {
        let d = rng.unit();
        let c = match kind {
            1 => {
                let p = d.map(|x| x * radius * rng.range(0.3, 1.0));
                let jitter = rng.unit();
                let nrm = [0, 1, 2].map(|k| -d[k] + 0.5 * jitter[k]);
                Contact::new(p, nrm)
            }
            3 => {
                let l = (d[0] * d[0] + d[1] * d[1]).sqrt().max(1e-3);
                let e = [d[0] / l, d[1] / l, 0.0];
                Contact::new(e.map(|x| x * radius), e.map(|x| -x))
            }
            5 => Contact::new(d.map(|x| x * 1e-6), d.map(|x| -x)),
            _ => Contact::new(d.map(|x| x * radius), d.map(|x| -x)),
        };
        contacts.push(c);
    }
    if kind == 2 {
        contacts.push(contacts[0]);
    }
    if kind == 6 {
        let mut c = contacts[0];
        c.position[0] += 1e-13;
        c.normal[1] += 1e-13;
        contacts.push(c);
    }
    let grasp = Grasp {
        center: [0.0; 3],
        max_radius: if kind == 5 { 0.05 } else { radius },
        contacts,
    };
    let radius_for_torque = grasp.max_radius;
    let cfg = QualityConfig {
        friction: mu,
        edges,
        // Patch sized so the torsion wrench is 0.1 (gamma' = pi r^2 mu / rho): comparable to the
        // others, whatever the object's size.
        model: if soft {
            ContactModel::SoftFinger {
                patch_radius: (0.1 * radius_for_torque / (PI * mu)).sqrt(),
            }
        } else {
            ContactModel::Point
        },
        volume: rng.f() < 0.5,
        force_weighted: false,
    };
    (grasp, cfg)
}

/// Checks the fast implementation against the brute force on 420 seeded random contact sets of
/// every kind above (2-5 contacts, 3-4 edges, point and soft): the same epsilon within 1e-9 and
/// the same verdict away from the boundary (|signed distance| > 1e-8), never NaN, never a panic.
#[test]
fn brute_force_agrees_on_random_sets() {
    let mut rng = Rng::new(2024);
    let mut closures = 0;
    let mut counted = 0;
    for case in 0..420 {
        let kind = case % 7;
        let (g, cfg) = random_grasp(&mut rng, kind);
        let w = wrenches(&g, &cfg).unwrap();
        let r = q(&g, &cfg);
        let b = brute(&w);
        let ctx = format!(
            "case {case} kind {kind}: fast {} {:?}, brute {} (full {})",
            r.epsilon, r.verdict, b.signed, b.full
        );
        if b.full && b.signed.abs() > 1e-8 {
            assert_eq!(r.force_closure(), b.signed > 0.0, "{ctx}");
            assert!((r.epsilon - b.eps).abs() < 1e-9, "{ctx}");
            counted += 1;
            closures += r.force_closure() as usize;
        } else {
            assert!(r.epsilon <= 1e-8, "{ctx}");
        }
        if !b.full {
            assert!(!r.force_closure(), "{ctx}");
        }
    }
    println!("brute force: {counted} of 420 sets compared away from the boundary, {closures} force closure");
    assert!(counted > 250, "too many borderline cases: {counted}");
    assert!(
        closures > 40 && closures < counted - 40,
        "want a mix of verdicts: {closures} of {counted}"
    );
}

/// Checks the volume against the brute force on random 6-D clouds in general position (every facet
/// a simplex): volume = sum over facets of (5-D simplex volume x height from the centroid) / 6.
#[test]
fn volume_matches_brute_force_on_clouds() {
    let mut rng = Rng::new(77);
    for case in 0..30 {
        let n = 8 + case % 7;
        let shift = rng.range(-0.5, 0.5);
        let pts: Vec<W> = (0..n).map(|_| [0; 6].map(|_| rng.range(-1.0, 1.0) + shift)).collect();
        let b = brute(&pts);
        let z: W = [0, 1, 2, 3, 4, 5].map(|k| pts.iter().map(|p| p[k]).sum::<f64>() / n as f64);
        let mut vol = 0.0;
        for (u, d, idx) in &b.planes {
            let e: Vec<W> = (1..6)
                .map(|r| [0, 1, 2, 3, 4, 5].map(|k| pts[idx[r]][k] - pts[idx[0]][k]))
                .collect();
            let mut g = [[0.0; 5]; 5];
            for r in 0..5 {
                for c in 0..5 {
                    g[r][c] = (0..6).map(|k| e[r][k] * e[c][k]).sum();
                }
            }
            let area = det(&mut g).max(0.0).sqrt() / 120.0;
            let h = d - (0..6).map(|k| u[k] * z[k]).sum::<f64>();
            vol += area * h / 6.0;
        }
        let r = wrench_space_quality(&pts, true);
        let v = r.volume.unwrap();
        assert!((v - vol).abs() < 1e-8 * vol.max(1e-3), "case {case}: {v} vs {vol}");
        assert!(
            (r.epsilon - b.eps).abs() < 1e-9,
            "case {case}: {} vs {}",
            r.epsilon,
            b.eps
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Files
// ---------------------------------------------------------------------------------------------

fn write(dir: &tempfile::TempDir, name: &str, text: &str) -> std::path::PathBuf {
    let path = dir.path().join(name);
    std::fs::File::create(&path)
        .unwrap()
        .write_all(text.as_bytes())
        .unwrap();
    path
}

/// Checks a hand-written file: six axis contacts (unnormalised normals), friction from the file or
/// from the argument, soft fingers, JSON output.
#[test]
fn file_evaluates_like_the_library() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(
        &dir,
        "six.json",
        r#"{"center": [0, 0, 0], "max_radius": 0.05, "friction": 0.5, "contacts": [
            {"position": [0.05, 0, 0], "normal": [-2, 0, 0]},
            {"position": [-0.05, 0, 0], "normal": [1, 0, 0]},
            {"position": [0, 0.05, 0], "normal": [0, -1, 0]},
            {"position": [0, -0.05, 0], "normal": [0, 3, 0]},
            {"position": [0, 0, 0.05], "normal": [0, 0, -1], "force": 2.5},
            {"position": [0, 0, -0.05], "normal": [0, 0, 1], "note": "ignored"}]}"#,
    );
    let r = quality::evaluate_file(&path, None, 8, false).unwrap();
    assert!((r.epsilon - 1.0 / 6f64.sqrt()).abs() < 1e-9);
    let r2 = quality::evaluate_file(&path, Some(0.25), 8, false).unwrap();
    assert!(r2.epsilon < r.epsilon && r2.force_closure());
    let soft = quality::evaluate_file(&path, None, 8, true).unwrap();
    assert!(soft.epsilon >= r.epsilon - 1e-10);
    let json: serde_json::Value = serde_json::from_str(&serde_json::to_string(&r).unwrap()).unwrap();
    assert!(
        (json["epsilon"].as_f64().unwrap() - 1.0 / 6f64.sqrt()).abs() < 1e-9,
        "{json}"
    );
    assert_eq!(json["force_closure"], true);
    let (grasp, friction) = quality::read_grasp(&path).unwrap();
    assert_eq!(friction, Some(0.5));
    assert_eq!(grasp.contacts[0].normal, [-1.0, 0.0, 0.0]);
    assert_eq!(grasp.contacts[4].force, Some(2.5));
}

/// Checks that bad files give errors naming the file and the field.
#[test]
fn bad_files_name_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let ok_contact = r#"{"position": [0.05, 0, 0], "normal": [-1, 0, 0]}"#;
    let cases = [
        ("syntax", "{\"center\": [0, 0, 0],".to_string(), "JSON"),
        ("toplevel", "\"a grasp\"".to_string(), "top level"),
        (
            "nocenter",
            format!(r#"{{"max_radius": 1, "contacts": [{ok_contact}]}}"#),
            "center",
        ),
        (
            "shortcenter",
            format!(r#"{{"center": [0, 0], "max_radius": 1, "contacts": [{ok_contact}]}}"#),
            "center",
        ),
        (
            "radius",
            format!(r#"{{"center": [0, 0, 0], "max_radius": -1, "contacts": [{ok_contact}]}}"#),
            "max_radius",
        ),
        (
            "noradius",
            format!(r#"{{"center": [0, 0, 0], "contacts": [{ok_contact}]}}"#),
            "max_radius",
        ),
        (
            "friction",
            format!(r#"{{"center": [0, 0, 0], "max_radius": 1, "friction": "high", "contacts": [{ok_contact}]}}"#),
            "friction",
        ),
        (
            "nocontacts",
            r#"{"center": [0, 0, 0], "max_radius": 1}"#.to_string(),
            "contacts",
        ),
        (
            "zeronormal",
            format!(
                r#"{{"center": [0, 0, 0], "max_radius": 1, "contacts": [{ok_contact}, {{"position": [0, 0, 1], "normal": [0, 0, 0]}}]}}"#
            ),
            "contacts[1].normal",
        ),
        (
            "position",
            format!(
                r#"{{"center": [0, 0, 0], "max_radius": 1, "contacts": [{{"position": [0, "a", 1], "normal": [0, 0, 1]}}, {ok_contact}]}}"#
            ),
            "contacts[0].position[1]",
        ),
        (
            "nonormal",
            r#"{"center": [0, 0, 0], "max_radius": 1, "contacts": [{"position": [0, 0, 1]}]}"#.to_string(),
            "contacts[0].normal",
        ),
        (
            "force",
            format!(
                r#"{{"center": [0, 0, 0], "max_radius": 1, "contacts": [{ok_contact}, {{"position": [0, 0, 1], "normal": [0, 0, -1], "force": -3}}]}}"#
            ),
            "contacts[1].force",
        ),
    ];
    for (name, text, field) in cases {
        let path = write(&dir, &format!("{name}.json"), &text);
        let err = quality::evaluate_file(&path, None, 8, false).unwrap_err().to_string();
        assert!(err.contains(&format!("{name}.json")), "{name}: {err}");
        assert!(
            err.contains(&format!(": {field}: ")),
            "{name}: expected field {field}: {err}"
        );
    }
    let path = write(
        &dir,
        "fine.json",
        &format!(r#"{{"center": [0, 0, 0], "max_radius": 1, "contacts": [{ok_contact}]}}"#),
    );
    let err = quality::evaluate_file(&path, None, 2, false).unwrap_err().to_string();
    assert!(err.contains(": edges: "), "{err}");
    let err = quality::evaluate_file(&path, Some(-1.0), 8, false)
        .unwrap_err()
        .to_string();
    assert!(err.contains(": friction: "), "{err}");
    let missing = dir.path().join("missing.json");
    let err = quality::evaluate_file(&missing, None, 8, false)
        .unwrap_err()
        .to_string();
    assert!(err.contains("missing.json") && err.contains("file"), "{err}");
}

/// A batch file (an array of grasps) gives one result per grasp, in order, each as the grasp alone
/// in its own file gives; a bad grasp in a batch is named by its index; a batch given where one
/// grasp is expected is refused.
#[test]
fn batch_files_give_one_result_per_grasp_in_order() {
    let dir = tempfile::tempdir().unwrap();
    let grasps: Vec<String> = [3, 6, 12]
        .iter()
        .map(|&n| {
            let g = quality::random_sphere_grasp(n, 0.05, n as u64);
            let contacts: Vec<String> = g
                .contacts
                .iter()
                .map(|c| format!(r#"{{"position": {:?}, "normal": {:?}}}"#, c.position, c.normal))
                .collect();
            format!(
                r#"{{"center": [0, 0, 0], "max_radius": 0.05, "contacts": [{}]}}"#,
                contacts.join(", ")
            )
        })
        .collect();
    let batch = write(&dir, "batch.json", &format!("[{}]", grasps.join(", ")));
    let quality::Evaluated::Many(list) = quality::evaluate_file_batch(&batch, None, 8, false, true).unwrap() else {
        panic!("an array is a batch");
    };
    assert_eq!(list.len(), 3);
    for (i, text) in grasps.iter().enumerate() {
        let one = write(&dir, &format!("one{i}.json"), text);
        let alone = quality::evaluate_file(&one, None, 8, false).unwrap();
        assert_eq!(list[i], alone, "grasp {i}");
        let quality::Evaluated::One(same) = quality::evaluate_file_batch(&one, None, 8, false, true).unwrap() else {
            panic!("an object is one grasp");
        };
        assert_eq!(same, alone);
    }
    assert!(list[2].force_closure() && list[2].epsilon > 0.0);
    let bad = write(
        &dir,
        "bad.json",
        &format!(
            r#"[{}, {{"center": [0, 0, 0], "max_radius": 1, "contacts": [{{"position": [0, 0, 1], "normal": [0, 0, 0]}}]}}]"#,
            grasps[0]
        ),
    );
    let err = quality::evaluate_file_batch(&bad, None, 8, false, true)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("bad.json") && err.contains(": [1].contacts[0].normal: "),
        "{err}"
    );
    let err = quality::evaluate_file(&batch, None, 8, false).unwrap_err().to_string();
    assert!(err.contains(": top level: ") && err.contains("array"), "{err}");
}

/// Checks that qhull's memory is given back: 300 evaluations (two hulls each) must not grow the
/// resident set by more than 40 MB (without freeing qhull's short-memory pool they grow it by
/// about 330 MB).
#[cfg(target_os = "linux")]
#[test]
fn repeated_evaluations_do_not_leak() {
    fn rss_kb() -> usize {
        let s = std::fs::read_to_string("/proc/self/status").unwrap();
        let line = s.lines().find(|l| l.starts_with("VmRSS")).unwrap();
        line.split_whitespace().nth(1).unwrap().parse().unwrap()
    }
    let g = quality::random_sphere_grasp(6, 0.05, 3);
    let cfg = QualityConfig::default();
    q(&g, &cfg);
    let before = rss_kb();
    for _ in 0..300 {
        q(&g, &cfg);
    }
    let grown = rss_kb().saturating_sub(before);
    assert!(grown < 40_000, "resident set grew by {grown} kB");
}
