//! Fast solid ray casts against the convex parts of objects, for the taxel gaps.
//!
//! parry casts rays against cylinders, cones and convex polyhedra with a general GJK loop;
//! the skin casts one ray per taxel per step, so the common shapes get closed forms here
//! (a quadratic for cylinders, slab clipping for polyhedra) and a bounding-sphere test skips
//! parts a ray cannot reach. Everything else goes to parry.

use parry3d::query::Ray;
use parry3d::shape::{SharedShape, TypedShape};
use rapier3d::math::Vector;

/// A part prepared for repeated ray casts in its local frame.
pub enum PreparedPart {
    /// A cylinder along y.
    Cylinder {
        /// Half height.
        half_height: f32,
        /// Radius.
        radius: f32,
    },
    /// A convex polytope as the intersection of half-spaces `n . p <= d`.
    Planes(Vec<(Vector, f32)>),
    /// Any other shape, cast by parry.
    Other(SharedShape),
}

/// A part with its bounding sphere (local frame).
pub struct FastPart {
    /// The shape, prepared.
    pub part: PreparedPart,
    /// Bounding sphere centre.
    pub center: Vector,
    /// Bounding sphere radius.
    pub radius: f32,
}

impl FastPart {
    /// Prepare a shape.
    pub fn new(shape: &SharedShape) -> Self {
        let bs = shape.compute_local_bounding_sphere();
        let part = match shape.as_typed_shape() {
            TypedShape::Cylinder(c) => PreparedPart::Cylinder {
                half_height: c.half_height,
                radius: c.radius,
            },
            TypedShape::Cuboid(c) => {
                let h = c.half_extents;
                PreparedPart::Planes(vec![
                    (Vector::X, h.x),
                    (Vector::NEG_X, h.x),
                    (Vector::Y, h.y),
                    (Vector::NEG_Y, h.y),
                    (Vector::Z, h.z),
                    (Vector::NEG_Z, h.z),
                ])
            }
            TypedShape::ConvexPolyhedron(p) => {
                let pts = p.points();
                let adj = p.vertices_adj_to_face();
                PreparedPart::Planes(
                    p.faces()
                        .iter()
                        .map(|f| {
                            let v = pts[adj[f.first_vertex_or_edge as usize] as usize];
                            (f.normal, f.normal.dot(v))
                        })
                        .collect(),
                )
            }
            _ => PreparedPart::Other(shape.clone()),
        };
        FastPart {
            part,
            center: bs.center,
            radius: bs.radius,
        }
    }

    /// Time of impact of a solid ray (0 when it starts inside), up to `max_toi`.
    pub fn cast(&self, origin: Vector, dir: Vector, max_toi: f32) -> Option<f32> {
        // Bounding sphere first: most rays miss most parts of a compound object.
        let oc = origin - self.center;
        let b = oc.dot(dir);
        let c = oc.length_squared() - self.radius * self.radius;
        if c > 0.0 && (b > 0.0 || b * b < c * dir.length_squared()) {
            return None;
        }
        let toi = match &self.part {
            PreparedPart::Cylinder { half_height, radius } => cylinder(origin, dir, *half_height, *radius),
            PreparedPart::Planes(planes) => polytope(origin, dir, planes),
            PreparedPart::Other(shape) => shape.cast_local_ray(&Ray::new(origin, dir), max_toi, true),
        }?;
        (toi <= max_toi).then_some(toi)
    }
}

/// Solid ray against the convex polytope `n . p <= d` for every plane (slab clipping).
fn polytope(o: Vector, d: Vector, planes: &[(Vector, f32)]) -> Option<f32> {
    let (mut enter, mut exit) = (0.0f32, f32::INFINITY);
    for (n, off) in planes {
        let dist = off - n.dot(o);
        let along = n.dot(d);
        if along.abs() < 1e-12 {
            if dist < 0.0 {
                return None;
            }
            continue;
        }
        let t = dist / along;
        if along < 0.0 {
            enter = enter.max(t);
        } else {
            exit = exit.min(t);
        }
        if enter > exit {
            return None;
        }
    }
    Some(enter)
}

/// Solid ray against a cylinder along y.
fn cylinder(o: Vector, d: Vector, h: f32, r: f32) -> Option<f32> {
    let inside = |p: Vector| p.y.abs() <= h && p.x * p.x + p.z * p.z <= r * r;
    if inside(o) {
        return Some(0.0);
    }
    let mut best = f32::INFINITY;
    // Side: (ox + t dx)^2 + (oz + t dz)^2 = r^2.
    let a = d.x * d.x + d.z * d.z;
    if a > 1e-12 {
        let b = o.x * d.x + o.z * d.z;
        let c = o.x * o.x + o.z * o.z - r * r;
        let disc = b * b - a * c;
        if disc >= 0.0 {
            let t = (-b - disc.sqrt()) / a;
            if t >= 0.0 && (o.y + t * d.y).abs() <= h {
                best = best.min(t);
            }
        }
    }
    // Caps.
    if d.y.abs() > 1e-12 {
        for cap in [h, -h] {
            let t = (cap - o.y) / d.y;
            if t >= 0.0 {
                let p = o + d * t;
                if p.x * p.x + p.z * p.z <= r * r {
                    best = best.min(t);
                }
            }
        }
    }
    best.is_finite().then_some(best)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn closed_forms_find_the_entry_point_parry_finds() {
        let hull = SharedShape::convex_hull(&[
            Vector::new(0.0, 0.0, 0.0),
            Vector::new(0.05, 0.0, 0.01),
            Vector::new(0.0, 0.04, 0.0),
            Vector::new(0.01, 0.01, 0.06),
            Vector::new(0.03, 0.03, 0.03),
        ])
        .unwrap();
        let shapes = [
            SharedShape::cylinder(0.06, 0.03),
            SharedShape::cuboid(0.02, 0.03, 0.04),
            hull,
        ];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for shape in &shapes {
            let fast = FastPart::new(shape);
            let (mut hits, mut agree, mut missed) = (0, 0, 0);
            for _ in 0..2000 {
                let o = Vector::new(
                    rng.random_range(-0.1..0.1),
                    rng.random_range(-0.1..0.1),
                    rng.random_range(-0.1..0.1),
                );
                let target = Vector::new(
                    rng.random_range(-0.03..0.03),
                    rng.random_range(-0.03..0.03),
                    rng.random_range(-0.03..0.03),
                );
                let d = (target - o).normalize();
                let ours = fast.cast(o, d, 1.0);
                let theirs = shape.cast_local_ray(&Ray::new(o, d), 1.0, true);
                if let Some(t) = ours {
                    hits += 1;
                    // A true entry: on the surface (or starting inside), outside just before, inside just after.
                    let p = o + d * t;
                    if t > 0.0 {
                        assert!(
                            (shape.project_local_point(p, false).point - p).length() < 1e-5,
                            "{t} is off the surface"
                        );
                        assert!(!shape.contains_local_point(o + d * (t - 1e-4)), "entered before {t}");
                    }
                    let past = o + d * (t + 1e-4);
                    let grazing = (shape.project_local_point(past, false).point - past).length() < 2e-4;
                    assert!(shape.contains_local_point(past) || grazing, "not inside after {t}");
                    if theirs.is_some_and(|b| (b - t).abs() < 1e-4) {
                        agree += 1;
                    }
                } else if theirs.is_some() {
                    missed += 1;
                }
            }
            assert!(hits > 200, "the test rays hit the shape ({hits})");
            // Rays parry sees hitting and we miss can only be grazing ones: rare.
            assert!(
                missed * 100 <= hits,
                "{:?}: missed {missed} rays parry hits",
                shape.shape_type()
            );
            // parry's GJK ray cast on round shapes stops up to millimetres past the entry on some
            // rays (seen here on cylinders); on flat-faced shapes both agree everywhere.
            assert!(
                agree * 10 >= hits * 9,
                "{:?}: agreed on {agree} of {hits}",
                shape.shape_type()
            );
        }
    }
}
