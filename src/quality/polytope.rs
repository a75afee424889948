//! A 6-D simplicial polytope of our own, grown one point at a time, for the epsilon search.
//!
//! The epsilon search (`epsilon.rs`) only ever asks three things of its inner hull: the facets made
//! by the last added point, whether a facet is still a facet, and "add this point, which lies
//! above this facet". That is the beneath-beyond step, and it is all this module does:
//!
//! - **Facets** are 6-vertex simplices kept in one `Vec` with compact adjacency: `adj[k]` is the
//!   facet across the ridge opposite vertex `k`, with that facet's own corner opposite the ridge.
//!   Vertices are numbered in the order they go in, so a facet's are kept ascending for free (the
//!   new point is always the last). Dead slots are reused, and a serial number tells a facet from
//!   a later one in the same slot. Nothing is allocated per facet: the scratch buffers of one
//!   addition are kept for the next.
//! - **Adding** a point walks the facets it sees (depth-first from the given one, which must see
//!   it), makes one new facet per horizon ridge (the ridge plus the point) and links the new facets
//!   to each other through a small open-addressing table keyed by their shared 4-vertex faces. The
//!   hot loops are written so that what varies from facet to facet (seen, hidden or new; a face
//!   met first or second) is data rather than branches: mispredicted branches, not instructions,
//!   were most of the time.
//! - **Planes without elimination**: a new facet's hyperplane contains the horizon ridge, so it is
//!   a combination of the two hyperplanes through that ridge, `H = H_V(p) H_N - H_N(p) H_V` (`V` the
//!   visible facet, `N` the hidden one, `p` the point): zero at `p`, negative inside. Both weights
//!   are non-negative, so the sum of two nearly equal normals never cancels; only when `V` and `N`
//!   fold back onto each other (normals nearly opposite) is the plane computed from its vertices
//!   by Gram-Schmidt instead. Each facet also keeps the interior point's height, combined the same
//!   way, so checking that a new facet faces outwards takes no dot product (3% at 12 contacts). The search recomputes the one facet that certifies epsilon from its
//!   vertices, so rounding that builds up along chains of combined planes cannot reach the answer.
//! - **Visibility** is `H(p) > tol` (a scale-relative tolerance far below the input's joggle);
//!   points nearer a facet than that count as behind it. Any broken invariant (a horizon that does
//!   not close, a new facet facing inwards) is returned as an error, and the search then falls
//!   back to qhull.

use super::hull::{Plane, W6};

const NONE: u32 = u32::MAX;

fn dot(a: &W6, b: &W6) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]
}

fn height(plane: &Plane, p: &W6) -> f64 {
    dot(&plane.normal, p) + plane.offset
}

/// A neighbour as a facet's `adj` holds it: the neighbour's slot and the corner of the neighbour
/// opposite the shared ridge, so each side finds its way back without a search.
fn tag(facet: u32, corner: usize) -> u32 {
    facet << 3 | corner as u32
}

/// One facet: a 5-simplex with its hyperplane. Two cache lines: what a visibility test reads
/// (plane, mark) in the first, the topology in the second.
#[derive(Clone, Debug)]
#[repr(C, align(64))]
struct Facet {
    plane: Plane,
    /// 0 for a dead slot.
    serial: u32,
    /// The addition (`stamp`) that found this facet visible.
    mark: u32,
    /// `adj[k]`: the neighbour across the ridge opposite `verts[k]`, as [`tag`] packs it.
    adj: [u32; 6],
    /// The polytope's own vertex numbers (the order points went in), ascending.
    verts: [u16; 6],
    /// The height above this facet of the point that the last addition to look at it adds.
    lift: f64,
    /// The interior point's height (negative): a new facet's is combined from its parents' as
    /// its plane is, so checking that it faces outwards takes no dot product.
    inside: f64,
}

/// A facet as the search refers to it: its slot and serial number.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct FacetRef {
    index: u32,
    serial: u32,
}

/// A 6-D simplicial polytope over a borrowed point set.
pub(crate) struct Polytope<'a> {
    points: &'a [W6],
    /// The serial number the next facet gets: facets made so far plus one.
    next_serial: u32,
    /// A point strictly inside (the seed simplex's centroid): it stays inside as the hull grows.
    interior: W6,
    tol: f64,
    buf: Buffers,
}

/// A polytope's memory, kept on its thread for the next one: thousands of facets per epsilon,
/// and fresh pages and reallocation copies cost as much as a tenth of the search.
#[derive(Default)]
struct Buffers {
    facets: Vec<Facet>,
    free: Vec<u32>,
    /// The point of each of the polytope's own vertex numbers. Numbering vertices in the order they
    /// go in puts the newest last in every new facet, so facets keep their vertices sorted for free.
    order: Vec<u32>,
    /// Counts additions; it tells the facets this addition has seen from the others.
    stamp: u32,
    // Scratch of one addition.
    stack: Vec<u32>,
    /// Visible facets with no horizon ridge (freed after the addition).
    visible: Vec<u32>,
    /// Visible facets with a horizon ridge and the set of their corners opposite one.
    horizon: Vec<(u32, u8)>,
    /// The facets the last addition made (the first `made`), with their planes' distances from
    /// the origin.
    created: Vec<(FacetRef, f64)>,
    made: usize,
    /// The face table: a face's key (see [`pack`]; 0 is an empty slot, since four ascending
    /// vertex numbers never pack to 0), emptied again at the end of each addition, failed or not
    /// (`touched`): it carries on from one polytope to the next on a thread.
    table: Vec<u64>,
    /// Beside each key: the first new facet with the face (as [`tag`] packs it), `NONE` once the
    /// face is linked.
    sides: Vec<u32>,
    /// The slots this addition filled, to empty them again.
    touched: Vec<u32>,
    /// Faces matched through the table: the two sides, as [`tag`] packs them.
    links: Vec<(u32, u32)>,
}

impl Buffers {
    /// This thread's buffers, emptied (the face table empties itself).
    fn take() -> Buffers {
        let mut b = BUFFERS.with(|b| b.take()).unwrap_or_default();
        b.facets.clear();
        b.free.clear();
        b.order.clear();
        b.stack.clear();
        b.visible.clear();
        b.horizon.clear();
        b.created.clear();
        b
    }
}

thread_local! {
    static BUFFERS: std::cell::Cell<Option<Buffers>> = const { std::cell::Cell::new(None) };
}

impl Drop for Polytope<'_> {
    fn drop(&mut self) {
        let buffers = std::mem::take(&mut self.buf);
        BUFFERS.with(|b| b.set(Some(buffers)));
    }
}

/// Four vertex numbers below 2^16 in one key.
fn pack(a: u16, b: u16, c: u16, d: u16) -> u64 {
    (a as u64) << 48 | (b as u64) << 32 | (c as u64) << 16 | d as u64
}

/// Exact hyperplane through six points, oriented with `inside` below it; None when they are flat.
fn plane_through(points: &[W6; 6], inside: &W6) -> Option<Plane> {
    let o = points[0];
    let mut basis: [W6; 5] = [[0.0; 6]; 5];
    for (b, p) in basis.iter_mut().zip(&points[1..]) {
        let mut v = [0.0; 6];
        for k in 0..6 {
            v[k] = p[k] - o[k];
        }
        *b = v;
    }
    let scale = basis.iter().map(|v| dot(v, v).sqrt()).fold(0.0, f64::max);
    if scale.is_nan() || scale <= 0.0 {
        return None;
    }
    // Modified Gram-Schmidt, twice for stability.
    for i in 0..5 {
        for _ in 0..2 {
            for j in 0..i {
                let (done, rest) = basis.split_at_mut(i);
                let d = dot(&rest[0], &done[j]);
                rest[0].iter_mut().zip(&done[j]).for_each(|(x, y)| *x -= d * y);
            }
        }
        let l = dot(&basis[i], &basis[i]).sqrt();
        if l.is_nan() || l <= 1e-13 * scale {
            return None;
        }
        basis[i] = basis[i].map(|x| x / l);
    }
    // The axis with the largest part orthogonal to the facet gives the normal.
    let mut best = ([0.0; 6], 0.0);
    for axis in 0..6 {
        let mut r = [0.0; 6];
        r[axis] = 1.0;
        for _ in 0..2 {
            for b in &basis {
                let d = dot(&r, b);
                for k in 0..6 {
                    r[k] -= d * b[k];
                }
            }
        }
        let l = dot(&r, &r);
        if l > best.1 {
            best = (r, l);
        }
    }
    let l = best.1.sqrt();
    if l.is_nan() || l <= 0.1 {
        return None;
    }
    let mut normal = best.0.map(|x| x / l);
    let mut offset = -dot(&normal, &o);
    if dot(&normal, inside) + offset > 0.0 {
        normal = normal.map(|x| -x);
        offset = -offset;
    }
    Some(Plane { normal, offset })
}

impl<'a> Polytope<'a> {
    /// The simplex of seven affinely independent `seed` points; `tol` is the visibility tolerance.
    pub(crate) fn new(points: &'a [W6], seed: &[usize], tol: f64) -> Result<Self, String> {
        if seed.len() != 7 {
            return Err(format!("the seed simplex needs 7 points, got {}", seed.len()));
        }
        if points.len() > u16::MAX as usize {
            return Err(format!(
                "{} wrenches: the inner hull takes at most {}",
                points.len(),
                u16::MAX
            ));
        }
        let mut interior = [0.0; 6];
        for &i in seed {
            for k in 0..6 {
                interior[k] += points[i][k] / 7.0;
            }
        }
        let mut poly = Polytope {
            points,
            next_serial: 1,
            interior,
            tol,
            buf: Buffers::take(),
        };
        poly.buf.order.extend(seed.iter().map(|&s| s as u32));
        // Facet `k` leaves out seed vertex `k` (the polytope's vertex `k`); its neighbour across the
        // ridge opposite seed `j` is facet `j`, where seed `k` is the corner opposite that ridge.
        for k in 0..7 {
            let mut verts = [0u16; 6];
            let mut adj = [0u32; 6];
            let mut slot = 0;
            for j in 0..7 {
                if j != k {
                    verts[slot] = j as u16;
                    adj[slot] = tag(j as u32, if k < j { k } else { k - 1 });
                    slot += 1;
                }
            }
            let plane =
                plane_through(&verts.map(|v| points[seed[v as usize]]), &interior).ok_or("the seed simplex is flat")?;
            poly.buf.facets.push(Facet {
                verts,
                adj,
                plane,
                serial: poly.next_serial,
                mark: 0,
                lift: 0.0,
                inside: height(&plane, &interior),
            });
            poly.next_serial += 1;
            let made = FacetRef {
                index: k as u32,
                serial: poly.buf.facets[k].serial,
            };
            poly.buf.created.push((made, -plane.offset));
        }
        poly.buf.made = 7;
        Ok(poly)
    }

    /// The facets made by the last [`Polytope::add`] (or the seed simplex's, before any), all
    /// still facets, with their planes' distances from the origin.
    pub(crate) fn created(&self) -> &[(FacetRef, f64)] {
        &self.buf.created[..self.buf.made]
    }

    /// The hyperplane of `f` when it is still a facet.
    pub(crate) fn live(&self, f: FacetRef) -> Option<&Plane> {
        let facet = self.buf.facets.get(f.index as usize)?;
        (facet.serial == f.serial).then_some(&facet.plane)
    }

    /// The points at a facet's corners.
    fn corners(&self, verts: &[u16; 6]) -> [W6; 6] {
        corners(self.points, &self.buf.order, verts)
    }

    /// The hyperplane of a live facet `f` recomputed from its vertices.
    pub(crate) fn exact_plane(&self, f: FacetRef) -> Option<Plane> {
        self.live(f)?;
        plane_through(&self.corners(&self.buf.facets[f.index as usize].verts), &self.interior)
    }

    /// Every facet's hyperplane.
    pub(crate) fn planes(&self) -> Vec<Plane> {
        self.buf
            .facets
            .iter()
            .filter(|f| f.serial != 0)
            .map(|f| f.plane)
            .collect()
    }

    /// The least distance from the origin to a facet's plane.
    pub(crate) fn least_distance(&self) -> f64 {
        self.buf
            .facets
            .iter()
            .filter(|f| f.serial != 0)
            .map(|f| -f.plane.offset)
            .fold(f64::INFINITY, f64::min)
    }

    /// Facets made in total (the seed simplex's included).
    pub(crate) fn facets_made(&self) -> usize {
        self.next_serial as usize - 1
    }

    /// Add point `p`, which must lie above the live facet `from` by more than the tolerance.
    pub(crate) fn add(&mut self, p: usize, from: FacetRef) -> Result<(), String> {
        let point = self.points[p];
        let lift = match self.live(from) {
            Some(plane) if height(plane, &point) > self.tol => height(plane, &point),
            Some(_) => return Err("the point does not see the facet it was added from".into()),
            None => return Err("the facet to add from is gone".into()),
        };
        self.buf.stamp = self.buf.stamp.wrapping_add(1);
        if self.buf.stamp == 0 {
            // After 2^32 additions on this thread: forget every mark so none is taken for new.
            self.buf.facets.iter_mut().for_each(|f| f.mark = 0);
            self.buf.stamp = 1;
        }
        let seen = self.buf.stamp;
        let tol = self.tol;
        let buf = &mut self.buf;
        buf.visible.clear();
        buf.horizon.clear();
        // The walk's stack, written without a branch: each facet goes on it once at most.
        if buf.stack.len() <= buf.facets.len() {
            buf.stack.resize(buf.facets.len() + 1, 0);
        }
        let (facets, stack) = (&mut buf.facets[..], &mut buf.stack[..]);
        stack[0] = from.index;
        let mut top = 1;
        facets[from.index as usize].mark = seen;
        facets[from.index as usize].lift = lift;
        let mut ridges = 0usize;
        while top > 0 {
            top -= 1;
            let f = stack[top];
            let adj = facets[f as usize].adj;
            let mut mask = 0u8;
            // Every neighbour's height, even when it is known already (the same number again):
            // which neighbours are new, seen or hidden is then data, not branches to mispredict.
            for (k, &a) in adj.iter().enumerate() {
                let other = &mut facets[(a >> 3) as usize];
                let h = height(&other.plane, &point);
                let up = h > tol;
                let new = up & (other.mark != seen);
                other.lift = h;
                other.mark = if up { seen } else { 0 };
                stack[top] = a >> 3;
                top += new as usize;
                mask |= (!up as u8) << k;
            }
            if mask == 0 {
                buf.visible.push(f);
            } else {
                ridges += mask.count_ones() as usize;
                buf.horizon.push((f, mask));
            }
        }
        if buf.horizon.is_empty() {
            return Err("the point sees every facet".into());
        }
        // Slots for the new facets: each visible facet with a horizon ridge hands its own to the
        // first of its new facets, the others come off the free list, grown here to hold enough.
        let fresh = (ridges - buf.horizon.len()).saturating_sub(buf.free.len());
        let n = buf.facets.len();
        let dead = Facet {
            plane: Plane {
                normal: [0.0; 6],
                offset: 0.0,
            },
            serial: 0,
            mark: 0,
            adj: [NONE; 6],
            verts: [0; 6],
            lift: 0.0,
            inside: 0.0,
        };
        buf.facets.resize(n + fresh, dead);
        buf.free.extend((n..n + fresh).map(|i| i as u32));
        self.make_cone(p, ridges)?;
        for i in 0..self.buf.visible.len() {
            let f = self.buf.visible[i];
            self.buf.facets[f as usize].serial = 0;
            self.buf.free.push(f);
        }
        Ok(())
    }

    /// One new facet per horizon ridge, linked to the hidden facet across it and to each other.
    /// Each visible facet with a horizon ridge hands its slot to the first of its new facets.
    fn make_cone(&mut self, p: usize, ridges: usize) -> Result<(), String> {
        let id = self.buf.order.len();
        if id > u16::MAX as usize {
            return Err("too many vertices".into());
        }
        let id = id as u16;
        self.buf.order.push(p as u32);
        let first_serial = self.next_serial;
        self.next_serial = u32::try_from(ridges)
            .ok()
            .and_then(|r| self.next_serial.checked_add(r))
            .ok_or("too many facets")?;
        if self.buf.facets.len() > 1 << 29 {
            return Err("too many facets".into());
        }
        // Each new facet has five faces through `p` to link; each face is shared by two new facets.
        let faces = ridges * 5;
        // A table sized for this addition (the front of the buffer), at most an eighth full: a
        // quarter cost 4% more time at 12 and 24 contacts, probing on past other faces; a
        // sixteenth gained nothing. Keys alone (8 bytes, the sides apart) keep it small: with
        // 16-byte slots marked by the addition that wrote them it was 8-10% slower.
        let size = (faces * 4).next_power_of_two().max(16);
        let buf = &mut self.buf;
        if buf.table.len() < size {
            buf.table.resize(size, 0);
            buf.sides.resize(size, NONE);
        }
        if buf.touched.len() < faces {
            buf.touched.resize(faces, 0);
        }
        // Every table lookup writes its pair here; only a match moves `matched` on.
        if buf.links.len() <= faces {
            buf.links.resize(faces + 1, (NONE, NONE));
        }
        let dummy = FacetRef { index: 0, serial: 0 };
        // Grown, never cleared: the front `ridges` entries are this addition's.
        if buf.created.len() < ridges {
            buf.created.resize(ridges, (dummy, 0.0));
        }
        buf.made = ridges;
        // The buffers as slices of a fixed length, so their lengths and addresses stay in registers.
        let facets = &mut buf.facets[..];
        let table = &mut buf.table[..size];
        let sides = &mut buf.sides[..size];
        let touched = &mut buf.touched[..];
        let mut filled = 0usize;
        let links = &mut buf.links[..];
        let created = &mut buf.created[..];
        let free = &buf.free[..];
        let mut next_free = free.len();
        let mask = size - 1;
        // Fibonacci hashing: the top bits of the product are the well-mixed ones.
        let shift = 64 - size.trailing_zeros();
        let mut matched = 0usize;
        let mut tripled = false;
        let mut flat = false;
        let mut made = 0usize;
        for &(f, ridge_mask) in &buf.horizon {
            let (verts, adj, visible_plane, above, visible_inside) = {
                let facet = &facets[f as usize];
                (facet.verts, facet.adj, facet.plane, facet.lift, facet.inside)
            };
            let mut first = true;
            let mut ks = ridge_mask;
            while ks != 0 {
                let k = ks.trailing_zeros() as usize;
                ks &= ks - 1;
                let across = adj[k];
                let hidden = (across >> 3) as usize;
                let (hidden_plane, below, hidden_inside) = {
                    let facet = &facets[hidden];
                    (facet.plane, facet.lift, facet.inside)
                };
                // The ridge (ascending, as `verts` is), then the new point, the highest number.
                let mut new_verts = [id; 6];
                for i in 0..5 {
                    new_verts[i] = if i < k { verts[i] } else { verts[i + 1] };
                }
                let (plane, inside) = match cone_plane(
                    (&visible_plane, visible_inside),
                    above,
                    (&hidden_plane, hidden_inside),
                    below,
                ) {
                    Some(made) => made,
                    // The two facets fold back onto each other: the plane from the vertices.
                    None => match plane_through(&corners(self.points, &buf.order, &new_verts), &self.interior) {
                        Some(plane) => (plane, height(&plane, &self.interior)),
                        // Not returned at once: the table must be emptied first (below).
                        None => {
                            flat = true;
                            (visible_plane, visible_inside)
                        }
                    },
                };
                let mut new_adj = [NONE; 6];
                new_adj[5] = across;
                let serial = first_serial + made as u32;
                let index = if first {
                    first = false;
                    f
                } else {
                    next_free -= 1;
                    free[next_free]
                };
                facets[index as usize] = Facet {
                    verts: new_verts,
                    adj: new_adj,
                    plane,
                    serial,
                    mark: 0,
                    lift: 0.0,
                    inside,
                };
                created[made] = (FacetRef { index, serial }, -plane.offset);
                made += 1;
                // The hidden facet now borders the new one instead of the visible one.
                facets[hidden].adj[(across & 7) as usize] = tag(index, 5);
                // The five faces through `p`: the one opposite corner `c` is the ridge less
                // `new_verts[c]`; each meets the other new facet with it in the table.
                let [r0, r1, r2, r3, r4, _] = new_verts;
                let keys = [
                    pack(r1, r2, r3, r4),
                    pack(r0, r2, r3, r4),
                    pack(r0, r1, r3, r4),
                    pack(r0, r1, r2, r4),
                    pack(r0, r1, r2, r3),
                ];
                for (corner, &key) in keys.iter().enumerate() {
                    let side = tag(index, corner);
                    let mut slot = (key.wrapping_mul(0x9e37_79b9_7f4a_7c15) >> shift) as usize;
                    let mut entry = table[slot];
                    // A slot with another face: probe on (rare at an eighth full).
                    while (entry != 0) & (entry != key) {
                        slot = (slot + 1) & mask;
                        entry = table[slot];
                    }
                    // Insert, or match and mark the face linked; no branch on which.
                    let found = entry == key;
                    let other = sides[slot];
                    table[slot] = key;
                    sides[slot] = if found { NONE } else { side };
                    touched[filled] = slot as u32;
                    filled += !found as usize;
                    links[matched] = (side, other);
                    matched += found as usize;
                    tripled |= found & (other == NONE);
                }
            }
        }
        buf.free.truncate(next_free);
        for &slot in &touched[..filled] {
            table[slot as usize] = 0;
        }
        if flat {
            return Err("a new facet is flat".into());
        }
        if tripled {
            return Err("a face of the horizon is shared by three new facets".into());
        }
        if matched * 2 != faces {
            return Err("the horizon does not close".into());
        }
        for &(a, b) in &links[..matched] {
            facets[(a >> 3) as usize].adj[(a & 7) as usize] = b;
            facets[(b >> 3) as usize].adj[(b & 7) as usize] = a;
        }
        Ok(())
    }
}

/// The points at a facet's corners.
fn corners(points: &[W6], order: &[u32], verts: &[u16; 6]) -> [W6; 6] {
    verts.map(|v| points[order[v as usize] as usize])
}

/// The hyperplane through the horizon ridge of `visible` and `hidden` and the point, which is `a`
/// above `visible` and `b` above (that is, on or below) `hidden`, with the interior point's height
/// (each facet comes with its own); None when the two fold back onto each other (or the
/// combination does not have the interior below it).
fn cone_plane(visible: (&Plane, f64), a: f64, hidden: (&Plane, f64), b: f64) -> Option<(Plane, f64)> {
    let ((visible, visible_inside), (hidden, hidden_inside)) = (visible, hidden);
    let normal: W6 = std::array::from_fn(|k| a * hidden.normal[k] - b * visible.normal[k]);
    let offset = a * hidden.offset - b * visible.offset;
    let l = dot(&normal, &normal).sqrt();
    if l > 0.25 * (a + b.abs()) && l.is_finite() {
        let inv = 1.0 / l;
        // The combination's height of the interior is the same combination of its parents'.
        let inside = (a * hidden_inside - b * visible_inside) * inv;
        if inside < 0.0 {
            let plane = Plane {
                normal: normal.map(|x| x * inv),
                offset: offset * inv,
            };
            return Some((plane, inside));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quality::oracle::cross_polytope;

    /// Every live facet has its vertices on its plane, every adjacency is mutual and shares five
    /// vertices, and every point added is on or below every facet.
    fn check(poly: &Polytope, added: &[usize]) {
        // The face table carries on to the next addition and polytope on this thread: empty.
        assert!(poly.buf.table.iter().all(|&k| k == 0), "the face table was not emptied");
        for (i, f) in poly.buf.facets.iter().enumerate() {
            if f.serial == 0 {
                continue;
            }
            assert!(
                f.verts.windows(2).all(|w| w[0] < w[1]),
                "facet {i}: vertices not ascending"
            );
            for (&v, p) in f.verts.iter().zip(poly.corners(&f.verts)) {
                let h = height(&f.plane, &p);
                assert!(h.abs() < 1e-12, "facet {i}: vertex {v} at {h}");
            }
            for (k, &a) in f.adj.iter().enumerate() {
                let (g, back) = ((a >> 3) as usize, (a & 7) as usize);
                let other = &poly.buf.facets[g];
                assert!(other.serial != 0, "facet {i} borders a dead facet");
                assert_eq!(other.adj[back], tag(i as u32, k), "facet {i} -> {g} is not mutual");
                let shared = f
                    .verts
                    .iter()
                    .enumerate()
                    .filter(|&(m, v)| m != k && other.verts.contains(v))
                    .count();
                assert_eq!(shared, 5, "facet {i} and {g} share {shared} vertices");
                assert!(!f.verts.contains(&other.verts[back]), "facet {i} -> {g}: wrong corner");
            }
            for &p in added {
                assert!(height(&f.plane, &poly.points[p]) < 1e-12, "point {p} above facet {i}");
            }
        }
    }

    #[test]
    fn builds_the_cross_polytope_point_by_point() {
        let pts = cross_polytope();
        // Seven affinely independent points: +e0..+e5 and -e0.
        let seed = [0, 2, 4, 6, 8, 10, 1];
        let mut poly = Polytope::new(&pts, &seed, 1e-12).unwrap();
        let mut added: Vec<usize> = seed.to_vec();
        check(&poly, &added);
        for p in [3, 5, 7, 9, 11] {
            let from = poly
                .buf
                .facets
                .iter()
                .enumerate()
                .find(|(_, f)| f.serial != 0 && height(&f.plane, &pts[p]) > 1e-9)
                .map(|(i, f)| FacetRef {
                    index: i as u32,
                    serial: f.serial,
                })
                .unwrap();
            poly.add(p, from).unwrap();
            added.push(p);
            check(&poly, &added);
        }
        let planes = poly.planes();
        assert_eq!(planes.len(), 64, "the cross-polytope has 2^6 facets");
        for pl in planes {
            assert!((-pl.offset - 1.0 / 6f64.sqrt()).abs() < 1e-12);
        }
    }

    #[test]
    fn a_flat_seed_is_an_error() {
        let mut pts = cross_polytope();
        pts.push([0.5, 0.5, 0.0, 0.0, 0.0, 0.0]);
        assert!(Polytope::new(&pts, &[0, 2, 4, 6, 8, 10, 1], 1e-12).is_ok());
        // The midpoint of +e0 and +e1 with both of them, or a repeated point: flat.
        assert!(Polytope::new(&pts, &[0, 2, 12, 4, 6, 8, 10], 1e-12).is_err());
        assert!(Polytope::new(&pts, &[0, 0, 2, 4, 6, 8, 10], 1e-12).is_err());
    }
}
