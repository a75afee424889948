//! Grasp quality: the Ferrari-Canny epsilon and the volume of the L1 grasp wrench space.
//!
//! Plain f64 geometry; nothing here knows about Rapier. A [`Grasp`] is a set of contacts (point,
//! inward normal, optional normal force) on an object with centre of mass `c` and maximum radius
//! `rho`. Each contact's friction cone is linearised with `m` edges
//! `f_j = n + mu (cos(2 pi j/m) t1 + sin(2 pi j/m) t2)` (normal component 1, not renormalised), with
//! the tangent convention shared across tools: `t1 = normalize(a x n)`, `a = e_x`, or `e_y` when
//! `|n_x| > 0.9`, and `t2 = n x t1` ([`tangent_basis`]). Each edge gives the wrench
//! `[f_j ; (p - c) x f_j / rho]`. The L1 grasp wrench space is the convex hull of all of them,
//! computed by qhull in 6-D; epsilon is the least distance from the origin to a facet of that hull
//! when the origin is strictly inside (force closure), else 0; the volume is the hull's 6-D volume
//! in the same scaled units.
//!
//! Soft fingers ([`ContactModel::SoftFinger`]) add torsional friction as Dex-Net does: two
//! pure-torque wrenches `[0 ; +/- gamma n / rho]` per contact with `gamma = pi r^2 mu`, `r` the
//! contact patch radius (default [`DEFAULT_PATCH_RADIUS`], 5 mm as in Dex-Net). That `gamma` is
//! Dex-Net's number (it is not a physical torsion limit, which would be about `(2/3) mu r` for a
//! uniform pressure disc), kept so that soft-finger epsilons compare with Dex-Net's.
//!
//! How the epsilon is found quickly and exactly (to `1e-9`) is described in the `epsilon`
//! submodule: duplicates are merged, Wolfe's minimum-norm point settles most grasps without force
//! closure, and qhull grows an inner hull from the few wrenches that bound the epsilon. The volume
//! needs the full hull and costs what scipy's `ConvexHull` costs; [`QualityConfig::volume`] turns it
//! off.

mod epsilon;
pub use epsilon::Backend;
pub use random::random_sphere_grasp;
mod file;
mod hull;
#[cfg(test)]
mod oracle;
mod polytope;
pub mod random;

use std::fmt;

use serde::Serialize;

pub use file::{Evaluated, Grasps, evaluate_file, evaluate_file_batch, parse_grasp, parse_grasps, read_grasp};

/// Number of friction cone edges used unless told otherwise (GraspIt and Dex-Net use 8).
pub const DEFAULT_EDGES: usize = 8;
/// Friction coefficient used when neither the caller nor a contacts file gives one.
pub const DEFAULT_FRICTION: f64 = 0.5;
/// Soft-finger contact patch radius, metres (Dex-Net's `finger_radius`).
pub const DEFAULT_PATCH_RADIUS: f64 = 0.005;

/// One contact between a finger and the object.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    /// Contact point, in the same frame as the object centre.
    pub position: [f64; 3],
    /// Contact normal pointing into the object; any non-zero length (it is normalised).
    pub normal: [f64; 3],
    /// Normal force magnitude measured at the contact, if known (newtons). Used only with
    /// [`QualityConfig::force_weighted`].
    pub force: Option<f64>,
}

impl Contact {
    /// A contact without a measured force.
    pub fn new(position: [f64; 3], normal: [f64; 3]) -> Self {
        Contact {
            position,
            normal,
            force: None,
        }
    }
}

/// Contacts on one object.
#[derive(Clone, Debug, PartialEq)]
pub struct Grasp {
    /// The object's centre of mass `c`.
    pub center: [f64; 3],
    /// The object's maximum radius `rho` from `c` (GraspIt: the farthest mesh vertex); torques are
    /// divided by it.
    pub max_radius: f64,
    /// The contacts.
    pub contacts: Vec<Contact>,
}

/// How a contact transmits forces.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ContactModel {
    /// Point contact with Coulomb friction: the `m` cone edges.
    Point,
    /// Soft finger: the cone edges plus torsional friction, two pure torques `+/- pi r^2 mu n / rho`
    /// (Dex-Net's columns), `r` the patch radius in metres.
    SoftFinger {
        /// Contact patch radius `r`, metres.
        patch_radius: f64,
    },
}

impl ContactModel {
    /// Soft fingers with the default 5 mm patch.
    pub fn soft() -> Self {
        ContactModel::SoftFinger {
            patch_radius: DEFAULT_PATCH_RADIUS,
        }
    }
}

/// Settings of one quality evaluation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QualityConfig {
    /// Friction coefficient `mu`.
    pub friction: f64,
    /// Friction cone edges `m` (at least 3).
    pub edges: usize,
    /// Point or soft-finger contacts.
    pub model: ContactModel,
    /// Compute the hull volume. It needs the full 6-D hull, at about scipy's cost (2-3x faster);
    /// without it only the wrenches that bound epsilon are hulled, 55-300 times faster than scipy
    /// (`grasplab bench quality --scipy` measures it).
    pub volume: bool,
    /// Scale each contact's wrenches by its normal force relative to the largest one (contacts
    /// without a force count as the largest; a zero force drops the contact). Off by default: the
    /// Ferrari-Canny L1 metric gives every contact a unit normal force.
    pub force_weighted: bool,
}

impl Default for QualityConfig {
    fn default() -> Self {
        QualityConfig {
            friction: DEFAULT_FRICTION,
            edges: DEFAULT_EDGES,
            model: ContactModel::Point,
            volume: true,
            force_weighted: false,
        }
    }
}

/// Whether and why a grasp is (not) force closure.
#[derive(Clone, Debug, PartialEq)]
pub enum Verdict {
    /// The origin is strictly inside the wrench hull: the grasp resists any disturbance wrench.
    ForceClosure,
    /// The origin is outside the wrench hull or on its boundary (epsilon within `1e-10` of the
    /// wrench scale of 0).
    OriginOutside,
    /// The wrenches do not span 6-D (too few, or flat), or qhull could not build their hull.
    Degenerate {
        /// Why, in words: too few distinct wrenches, wrenches spanning fewer than 6 dimensions, or
        /// qhull's message when qhull failed (for example `QH6154 Qhull precision error: ...`).
        reason: String,
    },
    /// No contacts at all.
    NoContacts,
}

/// The quality of one grasp.
#[derive(Clone, Debug, PartialEq)]
pub struct QualityResult {
    /// Ferrari-Canny epsilon: the least distance from the origin to a facet of the wrench hull when
    /// force closure, else 0. Never NaN.
    pub epsilon: f64,
    /// Volume of the 6-D wrench hull (0 when degenerate); `None` when not asked for (or, very
    /// rarely, when qhull could not build the full hull).
    pub volume: Option<f64>,
    /// The verdict.
    pub verdict: Verdict,
    /// Edge (and torsion) wrenches built from the contacts.
    pub wrenches: usize,
    /// Distinct wrenches after merging duplicates.
    pub distinct_wrenches: usize,
    /// Wrenches in the inner hull that certified epsilon.
    pub hull_points: usize,
    /// Facets the epsilon search made in its inner hull.
    pub inner_facets: usize,
    /// Epsilon searches on the inner hull (a second, with a larger joggle, only when the first
    /// fails).
    pub searches: usize,
    /// qhull hulls built: the volume's, and the full hull when both searches fail.
    pub qhull_runs: usize,
}

impl QualityResult {
    /// A degenerate result with a reason, for inputs that could not be evaluated.
    pub fn degenerate(reason: String) -> Self {
        Self::empty(Verdict::Degenerate { reason }, true)
    }

    /// Whether the grasp is force closure.
    pub fn force_closure(&self) -> bool {
        self.verdict == Verdict::ForceClosure
    }

    /// The verdict in words, as in the JSON `reason`.
    pub fn reason(&self) -> String {
        match &self.verdict {
            Verdict::ForceClosure => "force closure".into(),
            Verdict::OriginOutside => "origin outside the grasp wrench space (or on its boundary)".into(),
            Verdict::Degenerate { reason } => format!("degenerate: {reason}"),
            Verdict::NoContacts => "no contacts".into(),
        }
    }

    /// A readable one-line summary.
    pub fn line(&self) -> String {
        let head = if self.force_closure() {
            "force closure".to_string()
        } else {
            format!("no force closure ({})", self.reason())
        };
        let volume = match self.volume {
            Some(v) => format!("volume {v:.6e}"),
            None => "volume not computed".into(),
        };
        format!(
            "{head}: epsilon {:.6}, {volume} ({} wrenches, {} distinct)",
            self.epsilon, self.wrenches, self.distinct_wrenches
        )
    }

    fn empty(verdict: Verdict, volume: bool) -> Self {
        QualityResult {
            epsilon: 0.0,
            volume: volume.then_some(0.0),
            verdict,
            wrenches: 0,
            distinct_wrenches: 0,
            hull_points: 0,
            inner_facets: 0,
            searches: 0,
            qhull_runs: 0,
        }
    }
}

impl fmt::Display for QualityResult {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.line())
    }
}

/// Serialised as `{"epsilon": e, "volume": v, "force_closure": b, "reason": "..."}` (`volume` is
/// `null` when not computed).
impl Serialize for QualityResult {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        #[derive(Serialize)]
        struct Out {
            epsilon: f64,
            volume: Option<f64>,
            force_closure: bool,
            reason: String,
        }
        Out {
            epsilon: self.epsilon,
            volume: self.volume,
            force_closure: self.force_closure(),
            reason: self.reason(),
        }
        .serialize(s)
    }
}

/// Invalid input to [`evaluate`] or [`wrenches`]; the message names the value at fault.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct InputError {
    /// The value at fault, for example `contacts[2].normal`.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

fn bad(field: impl Into<String>, message: impl Into<String>) -> InputError {
    InputError {
        field: field.into(),
        message: message.into(),
    }
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// The tangent basis of the shared convention for a unit inward normal `n`: `t1 = normalize(a x n)`
/// with `a = e_x`, or `e_y` when `|n_x| > 0.9`; `t2 = n x t1`.
pub fn tangent_basis(n: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let a = if n[0].abs() > 0.9 {
        [0.0, 1.0, 0.0]
    } else {
        [1.0, 0.0, 0.0]
    };
    let t = cross(a, n);
    let l = norm(t);
    let t1 = [t[0] / l, t[1] / l, t[2] / l];
    (t1, cross(n, t1))
}

fn finite3(v: [f64; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn check_config(config: &QualityConfig) -> Result<(), InputError> {
    if !(config.friction.is_finite() && config.friction >= 0.0) {
        return Err(bad(
            "friction",
            format!("must be a finite number >= 0, got {}", config.friction),
        ));
    }
    if config.edges < 3 {
        return Err(bad(
            "edges",
            format!("a friction cone needs at least 3 edges, got {}", config.edges),
        ));
    }
    if config.edges > 4096 {
        return Err(bad("edges", format!("at most 4096 edges, got {}", config.edges)));
    }
    if let ContactModel::SoftFinger { patch_radius } = config.model
        && !(patch_radius.is_finite() && patch_radius >= 0.0)
    {
        return Err(bad(
            "patch_radius",
            format!("must be a finite number >= 0, got {patch_radius}"),
        ));
    }
    Ok(())
}

/// The edge (and, for soft fingers, torsion) wrenches of a grasp, `[f ; (p - c) x f / rho]`, in
/// contact order, `m` edges per contact starting at `t1` (then the two torsion wrenches, `+` first).
pub fn wrenches(grasp: &Grasp, config: &QualityConfig) -> Result<Vec<[f64; 6]>, InputError> {
    check_config(config)?;
    if !finite3(grasp.center) {
        return Err(bad("center", "must be three finite numbers"));
    }
    let rho = grasp.max_radius;
    if !(rho.is_finite() && rho > 0.0) {
        return Err(bad("max_radius", format!("must be a finite number > 0, got {rho}")));
    }
    let mut normals = Vec::with_capacity(grasp.contacts.len());
    for (i, c) in grasp.contacts.iter().enumerate() {
        if !finite3(c.position) {
            return Err(bad(format!("contacts[{i}].position"), "must be three finite numbers"));
        }
        if !finite3(c.normal) {
            return Err(bad(format!("contacts[{i}].normal"), "must be three finite numbers"));
        }
        let l = norm(c.normal);
        if l.is_nan() || l <= 1e-12 || !l.is_finite() {
            return Err(bad(format!("contacts[{i}].normal"), "is zero"));
        }
        if let Some(f) = c.force
            && !(f.is_finite() && f >= 0.0)
        {
            return Err(bad(
                format!("contacts[{i}].force"),
                format!("must be a finite number >= 0, got {f}"),
            ));
        }
        normals.push([c.normal[0] / l, c.normal[1] / l, c.normal[2] / l]);
    }
    let max_force = grasp.contacts.iter().filter_map(|c| c.force).fold(0.0, f64::max);
    let mu = config.friction;
    let m = config.edges;
    let torsion = match config.model {
        ContactModel::Point => None,
        ContactModel::SoftFinger { patch_radius } => Some(std::f64::consts::PI * patch_radius * patch_radius * mu),
    };
    let per = m + if torsion.is_some() { 2 } else { 0 };
    let mut out = Vec::with_capacity(per * grasp.contacts.len());
    for (c, n) in grasp.contacts.iter().zip(&normals) {
        let weight = match (config.force_weighted, c.force) {
            (true, Some(f)) if max_force > 0.0 => f / max_force,
            (true, Some(_)) => 0.0,
            _ => 1.0,
        };
        if weight <= 0.0 {
            continue;
        }
        let n = *n;
        let (t1, t2) = tangent_basis(n);
        let r = [
            c.position[0] - grasp.center[0],
            c.position[1] - grasp.center[1],
            c.position[2] - grasp.center[2],
        ];
        for j in 0..m {
            let theta = 2.0 * std::f64::consts::PI * j as f64 / m as f64;
            let (s, co) = theta.sin_cos();
            let f = [0, 1, 2].map(|k| n[k] + mu * (co * t1[k] + s * t2[k]));
            let t = cross(r, f);
            out.push([f[0], f[1], f[2], t[0] / rho, t[1] / rho, t[2] / rho].map(|v| v * weight));
        }
        if let Some(g) = torsion {
            for sign in [1.0, -1.0] {
                let k = sign * g / rho * weight;
                out.push([0.0, 0.0, 0.0, k * n[0], k * n[1], k * n[2]]);
            }
        }
    }
    Ok(out)
}

/// Epsilon, volume (when `volume`) and verdict of the convex hull of arbitrary 6-D wrenches.
pub fn wrench_space_quality(wrenches: &[[f64; 6]], volume: bool) -> QualityResult {
    wrench_space_quality_with(wrenches, volume, Backend::Own)
}

/// [`wrench_space_quality`] with the epsilon search's inner hull chosen: ours, or qhull's (the
/// reference the tests and `bench quality` compare against).
pub fn wrench_space_quality_with(wrenches: &[[f64; 6]], volume: bool, backend: Backend) -> QualityResult {
    if wrenches.is_empty() {
        return QualityResult::empty(Verdict::NoContacts, volume);
    }
    let degenerate = |reason: &str, volume: bool| QualityResult {
        wrenches: wrenches.len(),
        ..QualityResult::empty(Verdict::Degenerate { reason: reason.into() }, volume)
    };
    if wrenches.iter().any(|w| w.iter().any(|x| !x.is_finite())) {
        return degenerate("a wrench is not finite", volume);
    }
    // qhull is C: a panic cannot come from it, but the bindings' own bookkeeping could (a failed
    // temporary file), and so could a bug in our inner hull's indexing; never let that escape to
    // the caller.
    let analysis = std::panic::catch_unwind(|| epsilon::analyse_with(wrenches, volume, backend));
    let a = match analysis {
        Ok(a) => a,
        Err(_) => return degenerate("the epsilon search failed (panic caught)", false),
    };
    let verdict = match a.kind {
        epsilon::Kind::Closure => Verdict::ForceClosure,
        epsilon::Kind::Outside => Verdict::OriginOutside,
        epsilon::Kind::Degenerate(reason) => Verdict::Degenerate { reason },
    };
    QualityResult {
        epsilon: if a.epsilon.is_finite() { a.epsilon } else { 0.0 },
        volume: a.volume.filter(|v| v.is_finite()),
        verdict,
        wrenches: wrenches.len(),
        distinct_wrenches: a.distinct,
        hull_points: a.hull_points,
        inner_facets: a.facets_made,
        searches: a.searches,
        qhull_runs: a.qhull_runs,
    }
}

/// Epsilon, volume and verdict of a grasp.
pub fn evaluate(grasp: &Grasp, config: &QualityConfig) -> Result<QualityResult, InputError> {
    evaluate_with(grasp, config, Backend::Own)
}

/// [`evaluate`] with the epsilon search's inner hull chosen.
pub fn evaluate_with(grasp: &Grasp, config: &QualityConfig, backend: Backend) -> Result<QualityResult, InputError> {
    let w = wrenches(grasp, config)?;
    if grasp.contacts.is_empty() || w.is_empty() {
        return Ok(QualityResult::empty(Verdict::NoContacts, config.volume));
    }
    Ok(wrench_space_quality_with(&w, config.volume, backend))
}
