//! Properties of the Ferrari-Canny epsilon that hold for any contact set: translation with the
//! centre changes nothing, a rotation about x changes nothing and any other rotation stays
//! within the bounds the cone linearisation allows, a contact added never lowers it, cones that all point one way have no
//! force closure, scaling the geometry with the torque radius changes nothing; and no input,
//! however degenerate, panics or gives a NaN.

use grasplab::quality::{Contact, Grasp, QualityConfig, evaluate};
use proptest::prelude::*;

fn config() -> QualityConfig {
    QualityConfig::default()
}

/// A unit vector from two angles.
fn unit(theta: f64, phi: f64) -> [f64; 3] {
    [phi.sin() * theta.cos(), phi.sin() * theta.sin(), phi.cos()]
}

/// Contacts on a sphere of radius 5 cm with inward normals: a grasp of a ball.
fn ball(angles: &[(f64, f64)]) -> Grasp {
    Grasp {
        center: [0.0; 3],
        max_radius: 0.05,
        contacts: angles
            .iter()
            .map(|&(t, p)| {
                let n = unit(t, p);
                Contact::new([n[0] * 0.05, n[1] * 0.05, n[2] * 0.05], [-n[0], -n[1], -n[2]])
            })
            .collect(),
    }
}

fn angles(n: std::ops::Range<usize>) -> impl Strategy<Value = Vec<(f64, f64)>> {
    prop::collection::vec((0.0..std::f64::consts::TAU, 0.0..std::f64::consts::PI), n)
}

fn epsilon(g: &Grasp) -> f64 {
    evaluate(g, &config()).expect("valid input").epsilon
}

fn epsilon_with_friction(g: &Grasp, friction: f64) -> f64 {
    evaluate(g, &QualityConfig { friction, ..config() })
        .expect("valid input")
        .epsilon
}

/// Contacts on a sphere of radius 5 cm about `center` with inward normals whose x component
/// is `-u` (`|u| <= 0.89`, away from the convention's switch to `e_y` at `|n_x| > 0.9`).
fn ball_about(center: [f64; 3], normals: &[(f64, f64)]) -> Grasp {
    Grasp {
        center,
        max_radius: 0.05,
        contacts: normals
            .iter()
            .map(|&(u, phi)| {
                let s = (1.0 - u * u).sqrt();
                let n = [u, s * phi.cos(), s * phi.sin()];
                Contact::new([0, 1, 2].map(|k| center[k] + n[k] * 0.05), n.map(|x| -x))
            })
            .collect(),
    }
}

/// The rotation matrix of the unit quaternion `q` (`[w, x, y, z]`, normalised here).
fn matrix(q: [f64; 4]) -> [[f64; 3]; 3] {
    let l = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    let [w, x, y, z] = q.map(|v| v / l);
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// The rotation about the x axis by `angle`: its first row and column are exactly `e_x`.
fn about_x(angle: f64) -> [[f64; 3]; 3] {
    let (s, c) = angle.sin_cos();
    [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
}

fn apply(r: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    r.map(|row| row[0] * v[0] + row[1] * v[1] + row[2] * v[2])
}

/// The whole grasp rotated by `r` about the origin: centre, contact points and normals.
fn rotated(g: &Grasp, r: &[[f64; 3]; 3]) -> Grasp {
    let mut out = g.clone();
    out.center = apply(r, g.center);
    for c in &mut out.contacts {
        c.position = apply(r, c.position);
        c.normal = apply(r, c.normal);
    }
    out
}

/// Normals with `|n_x| <= 0.89`, as `(u, phi)` for [`ball_about`].
fn x_normals(n: std::ops::Range<usize>) -> impl Strategy<Value = Vec<(f64, f64)>> {
    prop::collection::vec((-0.89f64..0.89, 0.0..std::f64::consts::TAU), n)
}

proptest! {
    // A fixed seed: the same cases on every run and machine (set another here to explore).
    #![proptest_config(ProptestConfig {
        cases: 48,
        rng_seed: proptest::test_runner::RngSeed::Fixed(20_261_215),
        ..ProptestConfig::default()
    })]

    #[test]
    fn translating_contacts_with_the_centre_changes_nothing(a in angles(3..9), d in prop::array::uniform3(-2.0f64..2.0)) {
        let g = ball(&a);
        let mut moved = g.clone();
        moved.center = d;
        for c in &mut moved.contacts {
            for (p, dk) in c.position.iter_mut().zip(d) {
                *p += dk;
            }
        }
        let (e0, e1) = (epsilon(&g), epsilon(&moved));
        prop_assert!((e0 - e1).abs() <= 1e-9 + 1e-6 * e0, "{e0} vs {e1}");
    }

    /// A rotation `R` about x fixes `e_x` and every `n_x`, so each contact keeps the branch
    /// `t1 = normalize(e_x x n)` of the tangent convention and `e_x x R n = R (e_x x n)`: the
    /// cone edges become exactly `R f_j`, each wrench `[R f ; R (r x f) / rho]`, an orthogonal map
    /// of the 6-D hull that keeps every facet distance. Epsilon agrees to rounding and to the
    /// joggle, which does not turn with the grasp: it moves epsilon by at most 2.5e-11 of the
    /// wrench scale (under 2 here) each way.
    #[test]
    fn a_rotation_about_x_with_the_centre_changes_nothing(
        normals in x_normals(3..9),
        center in prop::array::uniform3(-1.0f64..1.0),
        angle in -std::f64::consts::PI..std::f64::consts::PI,
    ) {
        let g = ball_about(center, &normals);
        let (e0, e1) = (epsilon(&g), epsilon(&rotated(&g, &about_x(angle))));
        prop_assert!((e0 - e1).abs() <= 1e-9 * e0 + 1e-10, "{e0} vs {e1}");
    }

    /// Any other rotation turns each linearised cone about its normal by some angle (the
    /// convention's `t1` does not rotate with the grasp), so epsilon may change, within the
    /// bounds this gives: an `m`-edge pyramid of friction `mu`, whatever its phase, contains the
    /// circular cone of friction `mu cos(pi/m)` and so every pyramid of that friction, and the
    /// wrench hull (and the origin's distance to its boundary) grows with the cones. Hence
    /// epsilon at `mu cos(pi/m)` of either grasp is at most epsilon at `mu` of the other.
    #[test]
    fn any_rotation_keeps_epsilon_within_the_linearisation_bounds(
        a in angles(3..9),
        center in prop::array::uniform3(-1.0f64..1.0),
        q in prop::array::uniform4(-1.0f64..1.0),
    ) {
        prop_assume!(q.iter().map(|x| x * x).sum::<f64>() > 1e-3);
        let mut g = ball(&a);
        g.center = center;
        for c in &mut g.contacts {
            for (p, ck) in c.position.iter_mut().zip(center) {
                *p += ck;
            }
        }
        let turned = rotated(&g, &matrix(q));
        let mu = config().friction;
        let inner = mu * (std::f64::consts::PI / config().edges as f64).cos();
        let (e0, e1) = (epsilon_with_friction(&g, mu), epsilon_with_friction(&turned, mu));
        let (i0, i1) = (epsilon_with_friction(&g, inner), epsilon_with_friction(&turned, inner));
        prop_assert!(i0 <= e1 + 1e-9, "inner {i0} > rotated {e1}");
        prop_assert!(i1 <= e0 + 1e-9, "rotated inner {i1} > {e0}");
    }

    #[test]
    fn a_contact_added_never_lowers_epsilon(a in angles(3..9), extra in (0.0..std::f64::consts::TAU, 0.0..std::f64::consts::PI)) {
        let g = ball(&a);
        let mut more = a.clone();
        more.push(extra);
        let (e0, e1) = (epsilon(&g), epsilon(&ball(&more)));
        prop_assert!(e1 >= e0 - 1e-9, "{e0} -> {e1}");
    }

    #[test]
    fn cones_that_all_point_up_have_no_force_closure(a in prop::collection::vec((0.0..std::f64::consts::TAU, 0.0..0.9f64), 1..10)) {
        // Every normal within 0.9 rad of +z; with mu = 0.5 (cone half-angle 0.46 rad) every
        // contact force pushes up: nothing resists a push down.
        let g = Grasp {
            center: [0.0; 3],
            max_radius: 0.05,
            contacts: a.iter().map(|&(t, p)| {
                let n = unit(t, p);
                Contact::new([-n[0] * 0.05, -n[1] * 0.05, -n[2] * 0.05], n)
            }).collect(),
        };
        let q = evaluate(&g, &config()).unwrap();
        prop_assert_eq!(q.epsilon, 0.0);
        prop_assert!(!q.force_closure());
    }

    #[test]
    fn scaling_the_geometry_with_the_torque_radius_changes_nothing(a in angles(4..9), s in 0.1f64..10.0) {
        let g = ball(&a);
        let mut scaled = g.clone();
        scaled.max_radius *= s;
        for c in &mut scaled.contacts {
            for p in &mut c.position {
                *p *= s;
            }
        }
        let (e0, e1) = (epsilon(&g), epsilon(&scaled));
        prop_assert!((e0 - e1).abs() <= 1e-9 + 1e-6 * e0, "{e0} vs {e1}");
    }

    #[test]
    fn no_input_panics_or_gives_a_nan(
        raw in prop::collection::vec(
            (prop::array::uniform3(prop_oneof![-1e9f64..1e9, -1e-9f64..1e-9, Just(0.0), Just(f64::NAN), Just(1.0)]),
             prop::array::uniform3(prop_oneof![-1.0f64..1.0, Just(0.0), Just(f64::INFINITY)])),
            0..12),
        dup in 0usize..4,
        radius in prop_oneof![Just(0.05), Just(0.0), Just(1e-12), Just(f64::NAN), 1e-3f64..1e3],
        friction in prop_oneof![Just(0.5), Just(0.0), Just(-1.0), 0.0f64..3.0],
    ) {
        let mut contacts: Vec<Contact> = raw.iter().map(|&(p, n)| Contact::new(p, n)).collect();
        // Duplicates and collinear copies.
        for k in 0..dup.min(contacts.len()) {
            let c = contacts[k];
            contacts.push(c);
            contacts.push(Contact::new([c.position[0] * 2.0, c.position[1] * 2.0, c.position[2] * 2.0], c.normal));
        }
        let g = Grasp { center: [0.0; 3], max_radius: radius, contacts };
        let cfg = QualityConfig { friction, ..config() };
        if let Ok(q) = evaluate(&g, &cfg) {
            prop_assert!(q.epsilon.is_finite() && q.epsilon >= 0.0, "epsilon {}", q.epsilon);
            prop_assert!(q.volume.is_none_or(|v| v.is_finite()));
        }
    }
}

#[test]
fn coplanar_contacts_are_degenerate_not_a_crash() {
    // Four contacts on the equator with horizontal normals and no friction: the wrenches span
    // too few dimensions for a 6-D hull.
    use std::f64::consts::{FRAC_PI_2, PI};
    let g = ball(&[
        (0.0, FRAC_PI_2),
        (FRAC_PI_2, FRAC_PI_2),
        (PI, FRAC_PI_2),
        (3.0 * FRAC_PI_2, FRAC_PI_2),
    ]);
    let q = evaluate(
        &g,
        &QualityConfig {
            friction: 0.0,
            ..config()
        },
    )
    .unwrap();
    assert_eq!(q.epsilon, 0.0);
    assert!(!q.force_closure());
}
