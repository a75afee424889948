//! Epsilon and volume of a 6-D wrench set: epsilon on an inner hull of our own, qhull for the
//! volume and as the reference.
//!
//! The full hull of a wrench set is large (8,000 facets for 12 contacts, 28,000 for 24), so the
//! epsilon is found without building it:
//!
//! 1. **Duplicates** are merged (points closer than `1e-10` of the wrench scale: epsilon moves by
//!    less than that).
//! 2. **Origin outside**: Wolfe's minimum-norm-point algorithm looks for the point of the hull
//!    nearest the origin; when that is not the origin, `u = -x/|x|` has `u . w <= 0` for every
//!    wrench, checked directly, which proves that the origin is not strictly inside (epsilon 0).
//! 3. **Epsilon** by an inner polytope grown one wrench at a time (the expanding-polytope idea of
//!    collision detection), starting from Wolfe's last simplex completed to span 6-D: take the
//!    facet nearest the origin, at distance `d` with normal `u`, and the wrench `w` furthest along
//!    `u` (`h = u . w`). Since the inner hull lies inside the full one, `d <= epsilon`, and since
//!    `h` is the full hull's support value along `u`, `epsilon <= h`. When `h - d <= 1e-12`
//!    (scale-relative) the epsilon is `d`; otherwise `w` is added and the search goes on. Only the
//!    wrenches that can bound the epsilon ever enter the inner hull. The facets wait in a heap,
//!    nearest first; since the search stops at a facet no further than the least `h` seen so far
//!    (an upper bound on epsilon), facets made beyond that bound never enter the heap, and one
//!    check over all live facets at the end confirms the answer, with the certifying facet's plane
//!    recomputed from its vertices. The inner hull is [`Polytope`] (`polytope.rs`: simplicial
//!    facets with compact adjacency, planes of new facets combined from their two parents' planes,
//!    no allocation per facet), 7-8x faster than qhull's `qh_addpoint` on the same search; the
//!    same search on qhull ([`QhullInner`]) is kept as the reference the tests compare against.
//! 4. **Volume** (optional) is the 6-D volume of the full hull and needs every extreme wrench: the
//!    wrenches strictly inside the inner hull of step 3 are dropped (they cannot be vertices), and
//!    qhull builds the hull of the rest with `FA`.
//!
//! Precision: the wrench set is full of coplanar points (the `m` edges of one contact lie on a
//!    circle in a 2-plane). The points are joggled once, deterministically, by at most `1e-11` of
//!    the wrench scale per coordinate (qhull's own `QJ` joggle is `3e4` machine epsilons, the same
//!    size), so every facet is a simplex; the joggle moves epsilon by at most `2.5e-11` of the
//!    scale. When the inner hull fails a check (a horizon that does not close, a plane that drifted)
//!    the search runs again with a tenfold joggle, and last qhull builds the full hull of the exact
//!    points with its merging, as scipy does. 4 of 10,000 oracle sets needed the second search
//!    (the same search on qhull: 6).

use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap};

use super::hull::{Hull, Plane, Precision, W6};
use super::polytope::{FacetRef, Polytope};

/// Stop when the upper and lower bounds on epsilon are this close (times the wrench scale).
const BOUND_GAP: f64 = 1e-12;
/// A point sees a facet of the inner hull when it is this far above it (times the wrench scale):
/// a few rounding units of a height (1e-13 made 0.75% of near-coplanar sets fail a check and fall
/// back; 1e-15 4 of 10,000 in the oracle test, the qhull path 6).
const VISIBLE: f64 = 1e-15;
/// Joggle per coordinate (times the wrench scale), first try.
const JOGGLE: f64 = 1e-11;
/// Points in the same cell of this size (times the scale) count as one.
const DUPLICATE: f64 = 1e-10;
/// An epsilon at or below this (times the scale) is the origin on the boundary: no force closure.
pub(crate) const CLOSURE_MIN: f64 = 1e-10;

/// What [`analyse`] found.
#[derive(Clone, Debug)]
pub(crate) struct Analysis {
    /// The outcome.
    pub kind: Kind,
    /// Epsilon when force closure, else 0.
    pub epsilon: f64,
    /// Hull volume when asked for and computable.
    pub volume: Option<f64>,
    /// Distinct wrenches after merging duplicates.
    pub distinct: usize,
    /// Wrenches in the inner hull that certified epsilon (all of them when the full hull did).
    pub hull_points: usize,
    /// Inner-hull facets made by the epsilon search that answered.
    pub facets_made: usize,
    /// Epsilon searches run on the inner hull of our own (a second one only after the first fails).
    pub searches: usize,
    /// qhull hulls built (the volume's, and the full hull when both searches fail).
    pub qhull_runs: usize,
}

#[cfg(test)]
impl Analysis {
    /// The first search failed a check (rounding on near-degenerate input) and a fallback answered.
    pub(crate) fn fell_back(&self) -> bool {
        self.searches > 1
    }
}

/// The verdict, before it becomes the public one.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Kind {
    /// Origin strictly inside.
    Closure,
    /// Origin outside or on the boundary.
    Outside,
    /// Fewer than 7 affinely independent wrenches, or qhull gave up; qhull's reason.
    Degenerate(String),
}

fn dot(a: &W6, b: &W6) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]
}

/// The wrench furthest along `u`: (index, support value).
fn support(points: &[W6], u: &W6) -> (usize, f64) {
    let mut best = (0, f64::NEG_INFINITY);
    for (i, p) in points.iter().enumerate() {
        let v = dot(p, u);
        if v > best.1 {
            best = (i, v);
        }
    }
    best
}

/// Merge points that fall in the same cell of side `cell` (exact duplicates always do).
fn dedupe(points: &[W6], cell: f64) -> Vec<W6> {
    let mut seen: HashMap<[i64; 6], ()> = HashMap::with_capacity(points.len());
    let mut out = Vec::with_capacity(points.len());
    for p in points {
        let key = p.map(|x| (x / cell).round() as i64);
        if seen.insert(key, ()).is_none() {
            out.push(*p);
        }
    }
    out
}

/// A small deterministic generator (xorshift64*), for the joggle.
struct Jog(u64);
impl Jog {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let v = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d);
        (v >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

fn joggled(points: &[W6], amount: f64) -> Vec<W6> {
    let mut g = Jog(0x9e37_79b9_7f4a_7c15);
    points.iter().map(|p| p.map(|x| x + amount * g.next())).collect()
}

/// Wolfe's minimum-norm point of the hull of `points`: the point `x` and the wrenches whose convex
/// combination it is. Gives up (returning its best so far) on a singular system.
pub(crate) fn min_norm_point(points: &[W6], scale2: f64) -> (W6, Vec<usize>) {
    let norm2 = |p: &W6| dot(p, p);
    let first = (0..points.len())
        .min_by(|&a, &b| norm2(&points[a]).total_cmp(&norm2(&points[b])))
        .unwrap_or(0);
    let mut set = vec![first];
    let mut lam = vec![1.0];
    let mut x = points[first];
    let combine = |set: &[usize], lam: &[f64]| {
        let mut x = [0.0; 6];
        for (&i, &l) in set.iter().zip(lam) {
            for k in 0..6 {
                x[k] += l * points[i][k];
            }
        }
        x
    };
    for _ in 0..(8 * points.len().max(8)) {
        let xx = norm2(&x);
        if xx <= 1e-24 * scale2 {
            break;
        }
        let (j, xp) = support(points, &x.map(|v| -v));
        let xp = -xp;
        if xx - xp <= 1e-12 * scale2 || set.contains(&j) || set.len() >= 7 {
            break;
        }
        set.push(j);
        lam.push(0.0);
        // Minor cycles: move to the affine minimiser of the set, dropping points as needed.
        let mut ok = false;
        for _ in 0..8 {
            let Some(a) = affine_min(points, &set, scale2) else {
                break;
            };
            if a.iter().all(|&v| v > 1e-14) {
                lam = a;
                ok = true;
                break;
            }
            let mut theta = 1.0f64;
            for (l, &v) in lam.iter().zip(&a) {
                if v <= 1e-14 && *l - v > 0.0 {
                    theta = theta.min(l / (l - v));
                }
            }
            for (l, &v) in lam.iter_mut().zip(&a) {
                *l += theta * (v - *l);
            }
            let mut k = 0;
            while k < set.len() {
                if lam[k] <= 1e-14 {
                    set.swap_remove(k);
                    lam.swap_remove(k);
                } else {
                    k += 1;
                }
            }
            if set.is_empty() {
                break;
            }
            let s: f64 = lam.iter().sum();
            lam.iter_mut().for_each(|l| *l /= s);
        }
        if !ok || set.is_empty() {
            if set.is_empty() {
                set.push(first);
                lam = vec![1.0];
            }
            x = combine(&set, &lam);
            break;
        }
        x = combine(&set, &lam);
    }
    (x, set)
}

/// Coefficients `a` (summing to 1) of the point of the affine hull of `set` nearest the origin.
fn affine_min(points: &[W6], set: &[usize], scale2: f64) -> Option<Vec<f64>> {
    let k = set.len();
    let n = k + 1;
    let mut m = vec![0.0; n * (n + 1)];
    let at = |r: usize, c: usize| r * (n + 1) + c;
    for r in 0..k {
        for c in 0..k {
            m[at(r, c)] = dot(&points[set[r]], &points[set[c]]);
        }
        m[at(r, k)] = 1.0;
        m[at(k, r)] = 1.0;
    }
    m[at(k, n)] = 1.0;
    for col in 0..n {
        let piv = (col..n).max_by(|&a, &b| m[at(a, col)].abs().total_cmp(&m[at(b, col)].abs()))?;
        if m[at(piv, col)].abs() <= 1e-13 * scale2.max(1.0) {
            return None;
        }
        if piv != col {
            for c in 0..=n {
                m.swap(at(piv, c), at(col, c));
            }
        }
        for r in 0..n {
            if r != col {
                let f = m[at(r, col)] / m[at(col, col)];
                if f != 0.0 {
                    for c in col..=n {
                        m[at(r, c)] -= f * m[at(col, c)];
                    }
                }
            }
        }
    }
    let a: Vec<f64> = (0..k).map(|r| m[at(r, n)] / m[at(r, r)]).collect();
    a.iter().all(|v| v.is_finite()).then_some(a)
}

/// Distance from the affine hull of the points chosen so far, relative to the wrench scale, below
/// which a point adds no dimension.
const RANK_TOLERANCE: f64 = 1e-9;

/// Greedily complete `set` to 7 affinely independent points (farthest from the current affine
/// hull each time). False when the points span less than 6-D (relative to `scale`).
fn complete_rank(points: &[W6], set: &mut Vec<usize>, chosen: &mut [bool], scale: f64) -> bool {
    let o = points[set[0]];
    let mut basis: Vec<W6> = Vec::with_capacity(6);
    let residual = |p: &W6, basis: &[W6]| {
        let mut v = [0.0; 6];
        for k in 0..6 {
            v[k] = p[k] - o[k];
        }
        for _ in 0..2 {
            for b in basis {
                let d = dot(&v, b);
                for k in 0..6 {
                    v[k] -= d * b[k];
                }
            }
        }
        v
    };
    let tol = RANK_TOLERANCE * scale;
    for &i in set.iter().skip(1) {
        if basis.len() == 6 {
            break;
        }
        let v = residual(&points[i], &basis);
        let l = dot(&v, &v).sqrt();
        if l > tol {
            basis.push(v.map(|x| x / l));
        }
    }
    while basis.len() < 6 {
        let mut best = (0, 0.0);
        for (i, p) in points.iter().enumerate() {
            let v = residual(p, &basis);
            let l = dot(&v, &v);
            if l > best.1 {
                best = (i, l);
            }
        }
        if best.1.sqrt() <= tol {
            return false;
        }
        let v = residual(&points[best.0], &basis);
        let l = dot(&v, &v).sqrt();
        basis.push(v.map(|x| x / l));
        if !chosen[best.0] {
            chosen[best.0] = true;
            set.push(best.0);
        }
    }
    true
}

/// What the epsilon search needs of its inner hull: the hull of the seed simplex, grown one
/// wrench at a time. Ours ([`Polytope`]) is the default; qhull's ([`QhullInner`]) is the reference
/// that tests and the benchmark compare against.
pub(crate) trait InnerHull {
    /// A facet as the search holds on to it.
    type Facet: Copy;
    /// Calls `f` with each facet made by the last addition (or the seed simplex's) and its plane's
    /// distance from the origin.
    fn each_created(&mut self, f: impl FnMut(Self::Facet, f64));
    /// The facet's plane, while it is still a facet.
    fn live(&self, f: Self::Facet) -> Option<Plane>;
    /// Add wrench `p`, which lies above facet `from`; false when the hull found it inside.
    fn add(&mut self, p: usize, from: Self::Facet) -> Result<bool, String>;
    /// Every facet's plane.
    fn planes(&self) -> Vec<Plane>;
    /// The least distance from the origin to a facet's plane.
    fn least_distance(&self) -> f64 {
        self.planes().iter().map(|p| -p.offset).fold(f64::INFINITY, f64::min)
    }
    /// The facet's plane computed afresh from its vertices (the search's final check).
    fn exact(&self, f: Self::Facet) -> Option<Plane>;
    /// Facets made so far.
    fn facets_made(&self) -> usize;
}

impl InnerHull for Polytope<'_> {
    type Facet = FacetRef;
    fn each_created(&mut self, mut f: impl FnMut(FacetRef, f64)) {
        for &(r, dist) in self.created() {
            f(r, dist);
        }
    }
    fn live(&self, f: FacetRef) -> Option<Plane> {
        Polytope::live(self, f).copied()
    }
    fn add(&mut self, p: usize, from: FacetRef) -> Result<bool, String> {
        Polytope::add(self, p, from).map(|()| true)
    }
    fn planes(&self) -> Vec<Plane> {
        Polytope::planes(self)
    }
    fn least_distance(&self) -> f64 {
        Polytope::least_distance(self)
    }
    fn exact(&self, f: FacetRef) -> Option<Plane> {
        self.exact_plane(f)
    }
    fn facets_made(&self) -> usize {
        Polytope::facets_made(self)
    }
}

/// qhull's incremental hull (`qh_addpoint`, no merging) behind [`InnerHull`]: the epsilon search
/// as it ran before the hull of our own, kept as the reference.
pub(crate) struct QhullInner<'p> {
    hull: Hull<'p>,
    points: &'p [W6],
    /// Planes handed out, and the number of wrenches in the hull when each was made.
    planes: Vec<(Plane, u32)>,
    fresh: Vec<u32>,
    /// The wrenches in the hull, in the order they went in.
    order: Vec<usize>,
    /// A facet with a later wrench this far above it is gone from qhull's hull.
    gone: f64,
}

impl<'p> QhullInner<'p> {
    pub(crate) fn new(points: &'p [W6], seed: &[usize], scale: f64) -> Result<Self, String> {
        let start: Vec<W6> = seed.iter().map(|&i| points[i]).collect();
        let hull = Hull::build(&start, Precision::Simplicial, false)?;
        let mut inner = QhullInner {
            hull,
            points,
            planes: Vec::new(),
            fresh: Vec::new(),
            order: seed.to_vec(),
            gone: 1e-9 * scale,
        };
        for p in inner.hull.planes() {
            inner.fresh.push(inner.planes.len() as u32);
            inner.planes.push((p, seed.len() as u32));
        }
        inner.hull.for_new_planes(|_| ()); // marks the current facets as seen
        Ok(inner)
    }
}

impl InnerHull for QhullInner<'_> {
    type Facet = u32;
    fn each_created(&mut self, mut f: impl FnMut(u32, f64)) {
        for &i in &self.fresh {
            f(i, -self.planes[i as usize].0.offset);
        }
    }
    fn live(&self, f: u32) -> Option<Plane> {
        // qhull deletes every facet visible from a new point: a facet clearly below a wrench
        // added after it was made is gone. An entry kept by mistake only weakens the lower bound.
        let (plane, born) = self.planes[f as usize];
        let stale = self.order[born as usize..]
            .iter()
            .any(|&q| dot(&plane.normal, &self.points[q]) + plane.offset > self.gone);
        (!stale).then_some(plane)
    }
    fn add(&mut self, p: usize, _from: u32) -> Result<bool, String> {
        self.fresh.clear();
        let added = self.hull.add(&self.points[p])?;
        if added {
            self.order.push(p);
            let born = self.order.len() as u32;
            let (planes, fresh) = (&mut self.planes, &mut self.fresh);
            self.hull.for_new_planes(|pl| {
                fresh.push(planes.len() as u32);
                planes.push((pl, born));
            });
        }
        Ok(added)
    }
    fn planes(&self) -> Vec<Plane> {
        self.hull.planes()
    }
    fn exact(&self, f: u32) -> Option<Plane> {
        Some(self.planes[f as usize].0)
    }
    fn facets_made(&self) -> usize {
        self.planes.len()
    }
}

/// Heap entry: a facet by distance from the origin, nearest first. The distance is kept as its
/// bits mapped to an integer of the same order (`f64::total_cmp`'s), so the heap compares
/// integers.
struct Near<F> {
    key: u64,
    facet: F,
}
impl<F> Near<F> {
    fn new(dist: f64, facet: F) -> Self {
        let bits = dist.to_bits();
        // Negative numbers count down as their bits count up: flip them all; positive ones go
        // above every negative one.
        let key = if bits >> 63 == 1 { !bits } else { bits | 1 << 63 };
        Near { key, facet }
    }
    fn dist(&self) -> f64 {
        let bits = if self.key >> 63 == 1 {
            self.key & !(1 << 63)
        } else {
            !self.key
        };
        f64::from_bits(bits)
    }
}
impl<F> PartialEq for Near<F> {
    fn eq(&self, o: &Self) -> bool {
        self.key == o.key
    }
}
impl<F> Eq for Near<F> {}
impl<F> PartialOrd for Near<F> {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl<F> Ord for Near<F> {
    fn cmp(&self, o: &Self) -> Ordering {
        o.key.cmp(&self.key)
    }
}

/// The outcome of the inner-polytope search.
enum Search {
    /// Lower bound `d` certified within the gap: epsilon (signed: negative means outside).
    Bound(f64),
    /// Some direction has support at most the closure threshold: no force closure.
    Outside,
}

struct SearchOut {
    result: Search,
    /// Facets of the final inner hull, when asked for (the volume filter needs them).
    planes: Vec<Plane>,
    hull_points: usize,
    facets_made: usize,
}

/// Step 3 on `points` (joggled) with the inner hull `hull` of the seven `seed` points; with
/// `keep_planes`, the answer carries the final inner hull's planes.
fn search<H: InnerHull>(
    mut hull: H,
    points: &[W6],
    seed: &[usize],
    scale: f64,
    keep_planes: bool,
) -> Result<SearchOut, String> {
    let gap = BOUND_GAP * scale;
    let closure = CLOSURE_MIN * scale;
    let mut chosen = vec![false; points.len()];
    for &i in seed {
        chosen[i] = true;
    }
    let mut hull_points = seed.len();
    let mut heap: BinaryHeap<Near<H::Facet>> = BinaryHeap::new();
    // The least support value seen so far: an upper bound on epsilon. The search stops at a facet
    // no further than that, so facets beyond it (plus the gap) never need to enter the heap.
    let mut upper = f64::INFINITY;
    let push_new = |heap: &mut BinaryHeap<Near<H::Facet>>, hull: &mut H, upper: f64| {
        hull.each_created(|facet, dist| {
            if dist < upper + gap {
                heap.push(Near::new(dist, facet));
            }
        });
    };
    push_new(&mut heap, &mut hull, upper);
    loop {
        let Some(near) = heap.pop() else {
            return Err("the inner hull ran out of facets".into());
        };
        let Some(plane) = hull.live(near.facet) else {
            continue; // replaced since it was pushed
        };
        let dist = near.dist();
        let (i, h) = support(points, &plane.normal);
        if h <= closure {
            return Ok(SearchOut {
                result: Search::Outside,
                planes: Vec::new(),
                hull_points,
                facets_made: hull.facets_made(),
            });
        }
        upper = upper.min(h);
        if h - dist <= gap {
            // Certified: `dist` is the least distance over every live facet (all those within
            // the upper bound are in the heap); check that once, and that the facet's plane (ours
            // builds it from its neighbours' planes) is its vertices' plane.
            if hull.least_distance() < dist - gap {
                return Err("a facet nearer than the certified one was skipped".into());
            }
            let exact = hull.exact(near.facet).ok_or("the certifying facet is flat")?;
            let (_, h_exact) = support(points, &exact.normal);
            if (-exact.offset - dist).abs() > gap || h_exact + exact.offset > gap {
                return Err("the certifying facet's plane drifted from its vertices".into());
            }
            return Ok(SearchOut {
                result: Search::Bound(dist),
                planes: if keep_planes { hull.planes() } else { Vec::new() },
                hull_points,
                facets_made: hull.facets_made(),
            });
        }
        if chosen[i] {
            // A wrench already in the hull above a live facet: only rounding (or, with qhull, a
            // facet that has since been replaced) does that. Skipping the facet leaves it live,
            // and the final check above then refuses the answer.
            continue;
        }
        chosen[i] = true;
        hull_points += hull.add(i, near.facet)? as usize;
        push_new(&mut heap, &mut hull, upper);
    }
}

/// The seed set: Wolfe's last simplex, completed to span 6-D (extreme points along the axes were
/// tried too: they make the search slower). None when the points are flat.
fn seed(points: &[W6], wolfe: &[usize], scale: f64) -> Option<Vec<usize>> {
    let mut chosen = vec![false; points.len()];
    let mut set = Vec::new();
    let take = |i: usize, set: &mut Vec<usize>, chosen: &mut [bool]| {
        if !chosen[i] {
            chosen[i] = true;
            set.push(i);
        }
    };
    for &i in wolfe {
        take(i, &mut set, &mut chosen);
    }
    complete_rank(points, &mut set, &mut chosen, scale).then_some(set)
}

/// Volume of the hull of `points`, dropping first those inside `inner` (facets of the joggled inner
/// hull) by more than `INSIDE` of the scale, far more than the joggle: they are strictly inside the
/// exact inner hull too, so they cannot be vertices of the full hull.
fn volume(points: &[W6], inner: &[Plane], scale: f64, runs: &mut usize) -> Option<f64> {
    const INSIDE: f64 = 1e-9;
    let keep: Vec<W6> = points
        .iter()
        .filter(|p| inner.is_empty() || inner.iter().any(|f| dot(&f.normal, p) + f.offset >= -INSIDE * scale))
        .copied()
        .collect();
    let attempts: [(f64, Precision); 3] = [
        (JOGGLE, Precision::Simplicial),
        (JOGGLE * 10.0, Precision::Simplicial),
        (0.0, Precision::Merged),
    ];
    for (amount, precision) in attempts {
        let pts = if amount > 0.0 {
            joggled(&keep, amount * scale)
        } else {
            keep.clone()
        };
        *runs += 1;
        if let Ok(h) = Hull::build(&pts, precision, true) {
            let v = h.volume();
            if v.is_finite() && v >= 0.0 {
                return Some(v);
            }
        }
    }
    None
}

/// The last resort, as scipy does it: the full hull of the exact points, merged.
fn full_hull(points: &[W6], runs: &mut usize) -> Result<(f64, Vec<Plane>), String> {
    *runs += 1;
    let hull = Hull::build(points, Precision::Merged, false)?;
    let planes = hull.planes();
    let least = planes.iter().map(|p| -p.offset).fold(f64::INFINITY, f64::min);
    if !least.is_finite() {
        return Err("qhull returned a hull without facets".into());
    }
    Ok((least, planes))
}

/// Which inner hull the epsilon search grows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backend {
    /// The 6-D polytope of our own (the default).
    Own,
    /// qhull's incremental hull: the reference.
    Qhull,
}

/// Epsilon, verdict and (with `want_volume`) volume of the hull of `raw`.
#[cfg(test)]
pub(crate) fn analyse(raw: &[W6], want_volume: bool) -> Analysis {
    analyse_with(raw, want_volume, Backend::Own)
}

/// [`analyse`] with a chosen inner hull.
pub(crate) fn analyse_with(raw: &[W6], want_volume: bool, backend: Backend) -> Analysis {
    let scale = raw.iter().map(|p| dot(p, p).sqrt()).fold(0.0, f64::max);
    let mut out = Analysis {
        kind: Kind::Outside,
        epsilon: 0.0,
        volume: None,
        distinct: 0,
        hull_points: 0,
        facets_made: 0,
        searches: 0,
        qhull_runs: 0,
    };
    if !(scale.is_finite() && scale > 0.0) {
        out.kind = Kind::Degenerate("all wrenches are zero".into());
        out.volume = want_volume.then_some(0.0);
        return out;
    }
    let points = dedupe(raw, DUPLICATE * scale);
    out.distinct = points.len();
    // Our own rank test decides; the reason says which way the set falls short. (Asking qhull
    // for its message cost a temporary file, a formatted error and a fresh file after it on
    // every such set: 15-25 % of a database build's CPU time, where most sampled grasps are
    // degenerate.)
    let degenerate = |out: &mut Analysis, points: &[W6], reason: String| {
        out.hull_points = points.len();
        out.kind = Kind::Degenerate(reason);
        out.volume = want_volume.then_some(0.0);
    };
    if points.len() < 7 {
        let n = points.len();
        let plural = if n == 1 { "" } else { "es" };
        let reason = format!("{n} distinct wrench{plural}: a full-dimensional hull in 6-D needs at least 7");
        degenerate(&mut out, &points, reason);
        return out;
    }
    let scale2 = scale * scale;
    let (x, wolfe) = min_norm_point(&points, scale2);
    let xn = dot(&x, &x).sqrt();
    let Some(seed) = seed(&points, &wolfe, scale) else {
        let reason = format!(
            "the {} distinct wrenches span fewer than 6 dimensions (relative tolerance {:.0e})",
            points.len(),
            RANK_TOLERANCE
        );
        degenerate(&mut out, &points, reason);
        return out;
    };
    // Step 2: a separating direction proves the origin is not strictly inside.
    let mut outside = false;
    if xn > 0.0 {
        let u = x.map(|v| -v / xn);
        let (_, h) = support(&points, &u);
        outside = h <= 0.0;
    }
    let mut inner: Vec<Plane> = Vec::new();
    if outside {
        out.kind = Kind::Outside;
    } else {
        let mut found = None;
        let mut last_err = String::new();
        for amount in [JOGGLE, JOGGLE * 10.0] {
            let pts = joggled(&points, amount * scale);
            out.searches += 1;
            let found_here = match backend {
                Backend::Own => {
                    Polytope::new(&pts, &seed, VISIBLE * scale).and_then(|h| search(h, &pts, &seed, scale, want_volume))
                }
                Backend::Qhull => {
                    out.qhull_runs += 1;
                    QhullInner::new(&pts, &seed, scale).and_then(|h| search(h, &pts, &seed, scale, want_volume))
                }
            };
            match found_here {
                Ok(s) => {
                    out.facets_made += s.facets_made;
                    found = Some(s);
                    break;
                }
                Err(e) => last_err = e,
            }
        }
        match found {
            Some(s) => {
                out.hull_points = s.hull_points;
                inner = s.planes;
                match s.result {
                    Search::Outside => out.kind = Kind::Outside,
                    Search::Bound(d) => set_bound(&mut out, d, scale),
                }
            }
            None => match full_hull(&points, &mut out.qhull_runs) {
                Ok((d, planes)) => {
                    out.hull_points = points.len();
                    inner = planes;
                    set_bound(&mut out, d, scale);
                }
                Err(e) => {
                    out.kind = Kind::Degenerate(format!("{e} (after the inner hull failed: {last_err})"));
                    out.volume = want_volume.then_some(0.0);
                    return out;
                }
            },
        }
    }
    if want_volume {
        out.volume = volume(&points, &inner, scale, &mut out.qhull_runs);
    }
    out
}

fn set_bound(out: &mut Analysis, d: f64, scale: f64) {
    if d > CLOSURE_MIN * scale {
        out.kind = Kind::Closure;
        out.epsilon = d;
    } else {
        out.kind = Kind::Outside;
        out.epsilon = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Plain reference: the full qhull hull of the exact points (what scipy computes), epsilon as the
    /// least facet distance when every facet has the origin strictly inside.
    fn reference(points: &[W6]) -> Option<f64> {
        let mut runs = 0;
        let (d, _) = full_hull(points, &mut runs).ok()?;
        Some(if d > CLOSURE_MIN { d } else { 0.0 })
    }

    fn rng_points(seed: u64, n: usize) -> Vec<W6> {
        let mut g = Jog(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1);
        (0..n).map(|_| [0; 6].map(|_| g.next())).collect()
    }

    /// The cross-polytope (+/- unit axis points) has volume 2^6/6! and every facet at 1/sqrt(6).
    #[test]
    fn cross_polytope() {
        let pts = crate::quality::oracle::cross_polytope();
        let a = analyse(&pts, true);
        assert_eq!(a.kind, Kind::Closure);
        assert!((a.epsilon - 1.0 / 6f64.sqrt()).abs() < 1e-9, "{}", a.epsilon);
        let v = a.volume.unwrap();
        assert!((v - 64.0 / 720.0).abs() < 1e-9, "{v}");
    }

    /// The cube [-1, 1]^6: epsilon 1, volume 64; shifted by 0.25 along x, epsilon 0.75.
    #[test]
    fn cube() {
        let mut pts = Vec::new();
        for bits in 0..64u32 {
            pts.push([0, 1, 2, 3, 4, 5].map(|k| if bits >> k & 1 == 1 { 1.0 } else { -1.0 }));
        }
        let a = analyse(&pts, true);
        assert!(
            (a.epsilon - 1.0).abs() < 1e-9 && (a.volume.unwrap() - 64.0).abs() < 1e-8,
            "{a:?}"
        );
        let shifted: Vec<W6> = pts
            .iter()
            .map(|p| [p[0] + 0.25, p[1], p[2], p[3], p[4], p[5]])
            .collect();
        let b = analyse(&shifted, true);
        assert!(
            (b.epsilon - 0.75).abs() < 1e-9 && (b.volume.unwrap() - 64.0).abs() < 1e-8,
            "{b:?}"
        );
    }

    /// Wolfe's point: for points all with x0 >= 1 the nearest hull point is at distance 1.
    #[test]
    fn min_norm_separates() {
        let pts: Vec<W6> = rng_points(3, 40)
            .into_iter()
            .map(|mut p| {
                p[0] = 1.0 + p[0].abs();
                p
            })
            .collect();
        let (x, _) = min_norm_point(&pts, 16.0);
        assert!(dot(&x, &x).sqrt() >= 1.0 - 1e-9);
        let u = x.map(|v| -v);
        assert!(support(&pts, &u).1 < 0.0);
    }

    /// The heap's integer keys order distances as `f64::total_cmp` does and give them back.
    #[test]
    fn heap_keys_keep_the_order_of_distances() {
        let d = [
            f64::NEG_INFINITY,
            -1e300,
            -2.5,
            -1e-300,
            -0.0,
            0.0,
            1e-300,
            3.0,
            7.5,
            1e300,
            f64::INFINITY,
        ];
        for (i, &a) in d.iter().enumerate() {
            assert_eq!(Near::new(a, ()).dist().to_bits(), a.to_bits());
            for &b in &d[i + 1..] {
                assert!(Near::new(a, ()).key < Near::new(b, ()).key, "{a} {b}");
                // The heap pops the nearest first.
                assert_eq!(Near::new(a, ()).cmp(&Near::new(b, ())), Ordering::Greater);
            }
        }
    }

    /// The heap holds only facets within the least support value seen so far; if that ever dropped
    /// a facet the search needed, the first search would fail its final check over all live facets
    /// and `analyse` would quietly fall back to slower attempts. So the first search on our own
    /// hull must certify alone, with no qhull at all, and agree with qhull's full hull of the same
    /// joggled points, on seeded force-closure grasps of 6 to 24 contacts.
    #[test]
    fn first_search_certifies_alone() {
        use crate::quality::{QualityConfig, random_sphere_grasp, wrenches};
        let config = QualityConfig {
            volume: false,
            ..QualityConfig::default()
        };
        let mut checked = 0;
        for k in 0..40u64 {
            let n = [6, 8, 12, 24][(k % 4) as usize];
            let w = wrenches(&random_sphere_grasp(n, 0.05, 500 + k), &config).unwrap();
            let scale = w.iter().map(|p| dot(p, p).sqrt()).fold(0.0, f64::max);
            let points = dedupe(&w, DUPLICATE * scale);
            let (_, wolfe) = min_norm_point(&points, scale * scale);
            let sd = seed(&points, &wolfe, scale).unwrap();
            let pts = joggled(&points, JOGGLE * scale);
            let poly = Polytope::new(&pts, &sd, VISIBLE * scale).unwrap();
            let s =
                search(poly, &pts, &sd, scale, false).unwrap_or_else(|e| panic!("grasp {k}: first search failed: {e}"));
            let Search::Bound(d) = s.result else {
                continue;
            };
            let full = Hull::build(&pts, Precision::Simplicial, false).unwrap().planes();
            let least = full.iter().map(|p| -p.offset).fold(f64::INFINITY, f64::min);
            assert!((d - least).abs() <= 1e-11 * scale, "grasp {k}: {d} vs {least}");
            let a = analyse(&w, false);
            assert_eq!((a.searches, a.qhull_runs), (1, 0), "grasp {k}: fell back");
            checked += 1;
        }
        assert!(checked >= 30, "only {checked} force-closure grasps");
    }

    /// Our inner hull against qhull's, the same search on both: identical verdicts and epsilon
    /// within 1e-9 relative, on seeded sets of every size the benchmark times (3 to 96 contacts)
    /// and on degenerate ones (coplanar, collinear and duplicated contacts, huge and tiny
    /// coordinates, force closure by a hair). `GRASPLAB_ORACLE_SETS` sets how many (the default
    /// keeps the test run short; the closing note of issue 15 reports a run of 10,000).
    #[test]
    fn own_hull_matches_the_qhull_path() {
        use crate::quality::oracle::{OracleStats, oracle_sets};
        let sets: usize = std::env::var("GRASPLAB_ORACLE_SETS")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(300);
        let mut stats = OracleStats::default();
        for (k, w) in oracle_sets(sets, 20261215).enumerate() {
            let ours = analyse_with(&w, false, Backend::Own);
            let theirs = analyse_with(&w, false, Backend::Qhull);
            stats.record(&ours, &theirs);
            let same_kind = std::mem::discriminant(&ours.kind) == std::mem::discriminant(&theirs.kind);
            assert!(
                same_kind,
                "set {k} ({} wrenches): {:?} vs qhull {:?}",
                w.len(),
                ours.kind,
                theirs.kind
            );
            let rel = (ours.epsilon - theirs.epsilon).abs() / theirs.epsilon.abs().max(1e-300);
            assert!(
                ours.epsilon == theirs.epsilon || rel <= 1e-9,
                "set {k} ({} wrenches): epsilon {} vs qhull {} (relative {rel:.1e})",
                w.len(),
                ours.epsilon,
                theirs.epsilon
            );
        }
        println!("{stats}");
        assert!(
            stats.closures * 4 >= sets,
            "too few force-closure sets to mean much: {stats}"
        );
        // Falling back is correct but slow; 4 of 10,000 sets needed it when this was written.
        assert!(
            stats.fallbacks * 100 <= sets,
            "our hull failed its checks too often: {stats}"
        );
    }

    /// The search against the plain full hull on random clouds (origin inside and outside).
    #[test]
    fn search_matches_full_hull_on_clouds() {
        for seed in 0..60u64 {
            let n = 8 + (seed as usize % 40);
            let shift = (seed % 5) as f64 * 0.15;
            let pts: Vec<W6> = rng_points(seed + 1, n)
                .into_iter()
                .map(|mut p| {
                    p[1] += shift;
                    p
                })
                .collect();
            let a = analyse(&pts, false);
            let r = reference(&pts).unwrap();
            assert!((a.epsilon - r).abs() < 1e-9, "seed {seed}: {} vs {r}", a.epsilon);
        }
    }

    /// The evidence that the shrinking leaves epsilon alone: the search (duplicates merged, Wolfe's
    /// test, qhull on the inner polytope only, joggled) against the plain full qhull hull of the
    /// exact wrenches, on 260 seeded grasps: random contacts on a sphere (3 to 24 contacts, and two
    /// of 96), and random points with tilted normals, mu 0.2-1.2, 3-8 edges, some soft, some with
    /// duplicated contacts. Largest difference below 1e-9 (printed). The volume (inner points
    /// dropped, joggled) against qhull's volume of the full exact hull on 80 of them, to 1e-8.
    #[test]
    fn search_matches_full_hull_on_grasps() {
        use crate::quality::{ContactModel, QualityConfig, random_sphere_grasp, wrenches};
        let mut g = Jog(12345);
        let mut worst: f64 = 0.0;
        let mut closures = 0;
        let mut total = 0;
        for k in 0..260u64 {
            let n = match k {
                0 | 1 => 96,
                _ => [3, 4, 6, 8, 12, 24][(k % 6) as usize],
            };
            let mut grasp = random_sphere_grasp(n, 0.05, 77 + k);
            if k % 3 == 1 {
                for c in grasp.contacts.iter_mut() {
                    let s = 0.3 + 0.35 * (g.next() + 1.0);
                    c.position = c.position.map(|x| x * s);
                    c.normal = c.normal.map(|x| x + 0.4 * g.next());
                }
            }
            if k % 7 == 3 {
                let c = grasp.contacts[0];
                grasp.contacts.push(c);
            }
            let config = QualityConfig {
                friction: 0.7 + 0.5 * g.next(),
                edges: if n >= 24 { 8 } else { 3 + (k as usize % 6) },
                model: if k % 4 == 2 {
                    ContactModel::soft()
                } else {
                    ContactModel::Point
                },
                volume: false,
                force_weighted: false,
            };
            let w = wrenches(&grasp, &config).unwrap();
            let with_volume = k < 80 && n <= 12;
            let a = analyse(&w, with_volume);
            let r = reference(&w).unwrap();
            if with_volume {
                let v = Hull::build(&w, Precision::Merged, true).unwrap().volume();
                let got = a.volume.unwrap();
                assert!((got - v).abs() <= 1e-8 * v.max(1e-12), "grasp {k}: volume {got} vs {v}");
            }
            worst = worst.max((a.epsilon - r).abs());
            assert!(
                (a.epsilon - r).abs() < 1e-9,
                "grasp {k} ({n} contacts): {} vs {r}",
                a.epsilon
            );
            assert_eq!(a.kind == Kind::Closure, r > 0.0, "grasp {k}");
            closures += (r > 0.0) as usize;
            total += 1;
        }
        println!("search vs full hull: {total} grasps, {closures} force closure, largest difference {worst:.2e}");
    }
}
