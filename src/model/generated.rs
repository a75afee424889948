//! Procedurally generated everyday objects (mugs, bottles, vases, hand tools) made only of
//! convex pieces, z up, resting on z = 0, in three sizes (`s`, `m`, `l`). Mugs, bottles and vases
//! also have the smooth surface their pieces approximate, made only when a picture asks for it
//! ([`ObjectModel::visual_mesh`]); the tools' pieces are exact primitives already.

use std::f32::consts::{FRAC_PI_2, TAU};

use parry3d::shape::SharedShape;
use rapier3d::math::{Pose, Rotation, Vector};

use super::mesh::TriangleMesh;
use super::object::{ObjectModel, ObjectPart, ObjectVisual};

/// Size suffixes and the scale they apply to every dimension (mass scales with its cube).
const SIZES: [(&str, f32); 3] = [("s", 0.8), ("m", 1.0), ("l", 1.25)];

/// A generator: the convex pieces at a scale.
type Generator = fn(f32) -> Vec<ObjectPart>;

/// A surface generator: the smooth surface at a scale, before [`settle`]'s shift.
type Surface = fn(f32) -> TriangleMesh;

/// How an object kind's mass is stated.
#[derive(Clone, Copy)]
enum Mass {
    /// The density of the pieces' volume, kg/m^3 (the mass scales with the volume).
    Density(f32),
    /// The mass at size `m`, kg (scaled with the cube of the scale).
    Total(f32),
}

/// A ceramic mug: its pieces are the shell (walls, base, handle), of stoneware, about 2,300
/// kg/m^3 (mug-m: 129 cm^3, 0.30 kg).
pub const MUG_DENSITY: f32 = 2300.0;
/// A filled bottle: its pieces are the whole volume, full of water; the plastic wall is left out
/// (bottle-m: 681 cm^3, 0.68 kg).
pub const BOTTLE_DENSITY: f32 = 1000.0;
/// An empty glass vase: its pieces are solid, so the density is glass's, 2,500 kg/m^3, times
/// the share of the volume 3 mm walls fill, about 14 % (a 10 cm by 17 cm cylinder's surface
/// times 3 mm over its volume): 350 kg/m^3 (vase-m: 1,329 cm^3, 0.47 kg).
pub const VASE_DENSITY: f32 = 350.0;

/// Object kinds: name, generator, mass, and the surface where it is not just the pieces.
const KINDS: [(&str, Generator, Mass, Option<Surface>); 6] = [
    ("mug", mug, Mass::Density(MUG_DENSITY), Some(mug_surface)),
    ("bottle", bottle, Mass::Density(BOTTLE_DENSITY), Some(bottle_surface)),
    ("vase", vase, Mass::Density(VASE_DENSITY), Some(vase_surface)),
    ("hammer", hammer, Mass::Total(0.60), None),
    ("screwdriver", screwdriver, Mass::Total(0.10), None),
    ("wrench", wrench, Mass::Total(0.20), None),
];

// Points around the surfaces' circles: round at a close-up, cheap to draw.
const SURFACE_SEGMENTS: usize = 64;

/// Names of every generated object, e.g. "mug-s", "mug-m", "mug-l", "bottle-s", ...
pub fn names() -> Vec<String> {
    KINDS
        .iter()
        .flat_map(|(k, _, _, _)| SIZES.iter().map(move |(s, _)| format!("{k}-{s}")))
        .collect()
}

/// Smallest and largest scale a name like `mug-0.9` may ask for.
pub const SCALE_RANGE: [f32; 2] = [0.5, 2.0];

/// Build a generated object by name, or None: a size (`"mug-m"`; a bare `"mug"` means size m)
/// or any scale of size m within [`SCALE_RANGE`] (`"mug-0.9"`: other instances of a kind, such
/// as the adjustment benchmark's objects, which the database does not hold).
pub fn build(name: &str) -> Option<ObjectModel> {
    let (kind, size) = name.split_once('-').unwrap_or((name, "m"));
    let &(_, generate, mass, surface) = KINDS.iter().find(|(k, _, _, _)| *k == kind)?;
    let scale = match SIZES.iter().find(|(s, _)| *s == size) {
        Some(&(_, scale)) => scale,
        None => {
            let scale: f32 = size.parse().ok()?;
            (SCALE_RANGE[0]..=SCALE_RANGE[1]).contains(&scale).then_some(scale)?
        }
    };
    let (parts, lift) = settle(generate(scale));
    let mut obj = match mass {
        Mass::Density(d) => ObjectModel::new(format!("{kind}-{size}"), parts, d, None),
        Mass::Total(m) => ObjectModel::new(format!("{kind}-{size}"), parts, 1000.0, Some(m * scale.powi(3))),
    };
    obj.visual = surface.map(|generate| ObjectVisual::Generated { generate, scale, lift });
    Some(obj)
}

/// Lowest z of a piece (its support point in direction -z).
fn lowest(p: &ObjectPart) -> f32 {
    let map = p.shape.as_support_map().expect("generated pieces are convex");
    p.pose
        .transform_point(map.local_support_point(p.pose.rotation.inverse() * -Vector::Z))
        .z
}

/// Shift the pieces vertically so the lowest point is exactly at z = 0; with the shift.
fn settle(mut parts: Vec<ObjectPart>) -> (Vec<ObjectPart>, f32) {
    let min = parts.iter().map(lowest).fold(f32::MAX, f32::min);
    parts.iter_mut().for_each(|p| p.pose.translation.z -= min);
    (parts, -min)
}

/// A piece with an identity pose.
fn at_origin(shape: SharedShape) -> ObjectPart {
    ObjectPart {
        pose: Pose::IDENTITY,
        shape,
    }
}

/// Convex hull of points (never degenerate here).
fn hull(points: &[Vector]) -> ObjectPart {
    at_origin(SharedShape::convex_hull(points).expect("non-degenerate convex hull"))
}

/// Points of a horizontal regular polygon of radius `r` at height `z`.
fn circle(z: f32, r: f32, segments: usize) -> impl Iterator<Item = Vector> {
    (0..segments).map(move |i| {
        let a = TAU * i as f32 / segments as f32;
        Vector::new(r * a.cos(), r * a.sin(), z)
    })
}

/// Convex frustum between circles (z0, r0) and (z1, r1), as a polygon hull.
fn frustum(z0: f32, r0: f32, z1: f32, r1: f32, segments: usize) -> ObjectPart {
    hull(
        &circle(z0, r0, segments)
            .chain(circle(z1, r1, segments))
            .collect::<Vec<_>>(),
    )
}

/// Upright cylinder of radius `r` from z0 to z1 on the z axis.
fn cylinder_z(z0: f32, z1: f32, r: f32) -> ObjectPart {
    ObjectPart {
        pose: Pose::from_parts(
            Vector::new(0.0, 0.0, (z0 + z1) / 2.0),
            Rotation::from_rotation_x(FRAC_PI_2),
        ),
        shape: SharedShape::cylinder((z1 - z0) / 2.0, r),
    }
}

/// Horizontal cylinder of radius `r` from x0 to x1 along the x axis.
fn cylinder_x(x0: f32, x1: f32, r: f32) -> ObjectPart {
    ObjectPart {
        pose: Pose::from_parts(
            Vector::new((x0 + x1) / 2.0, 0.0, 0.0),
            Rotation::from_rotation_z(FRAC_PI_2),
        ),
        shape: SharedShape::cylinder((x1 - x0) / 2.0, r),
    }
}

/// Box with half extents `half` centred at `c`.
fn cuboid(c: Vector, half: Vector) -> ObjectPart {
    ObjectPart {
        pose: Pose::from_translation(c),
        shape: SharedShape::cuboid(half.x, half.y, half.z),
    }
}

/// A closed cylindrical wall between radii r_in and r_out from z0 to z1, as `n` convex
/// annular sectors.
fn ring_walls(r_in: f32, r_out: f32, z0: f32, z1: f32, n: usize) -> Vec<ObjectPart> {
    (0..n)
        .map(|i| {
            let angles = [i, i + 1].map(|k| TAU * k as f32 / n as f32);
            let pts: Vec<Vector> = angles
                .iter()
                .flat_map(|a| [r_in, r_out].map(|r| (r * a.cos(), r * a.sin())))
                .flat_map(|(x, y)| [z0, z1].map(|z| Vector::new(x, y, z)))
                .collect();
            hull(&pts)
        })
        .collect()
}

/// Solid of revolution: each pair of consecutive (z, radius) stations is one convex frustum.
fn lathe(profile: &[(f32, f32)], segments: usize) -> Vec<ObjectPart> {
    profile
        .windows(2)
        .map(|w| frustum(w[0].0, w[0].1, w[1].0, w[1].1, segments))
        .collect()
}

/// Mug: 14 wall sectors, a bottom disk and a handle of 5 capsules arcing out along +x.
fn mug(s: f32) -> Vec<ObjectPart> {
    let (r_out, wall, h, bottom) = (0.041 * s, 0.004 * s, 0.095 * s, 0.006 * s);
    let mut parts = ring_walls(r_out - wall, r_out, 0.0, h, 14);
    parts.push(cylinder_z(0.0, bottom, r_out - wall));
    // Handle: arc of radius 0.028 in the xz plane, centred just inside the wall.
    let (cx, cz, rh, thick) = (r_out - 0.004 * s, 0.052 * s, 0.028 * s, 0.006 * s);
    let n = 5;
    let arc: Vec<Vector> = (0..=n)
        .map(|i| {
            let a = (-80.0f32 + 160.0 * i as f32 / n as f32).to_radians();
            Vector::new(cx + rh * a.cos(), 0.0, cz + rh * a.sin())
        })
        .collect();
    parts.extend(
        arc.windows(2)
            .map(|w| at_origin(SharedShape::capsule(w[0], w[1], thick))),
    );
    parts
}

/// The mug's surface: a round wall with its rim and inside, the bottom, and the handle as one
/// smooth tube along the arc its capsules follow.
fn mug_surface(s: f32) -> TriangleMesh {
    let (r_out, wall, h, bottom) = (0.041 * s, 0.004 * s, 0.095 * s, 0.006 * s);
    let r_in = r_out - wall;
    let mut m = TriangleMesh::lathe(
        &[
            (0.0, 0.0),
            (r_out, 0.0),
            (r_out, h),
            (r_in, h),
            (r_in, bottom),
            (0.0, bottom),
        ],
        SURFACE_SEGMENTS,
    );
    let (cx, cz, rh, thick) = (r_out - 0.004 * s, 0.052 * s, 0.028 * s, 0.006 * s);
    let arc: Vec<Vector> = (0..=24)
        .map(|i| {
            let a = (-80.0f32 + 160.0 * i as f32 / 24.0).to_radians();
            Vector::new(cx + rh * a.cos(), 0.0, cz + rh * a.sin())
        })
        .collect();
    m.append(&TriangleMesh::tube(&arc, thick, Vector::Y, 24));
    m
}

/// Bottle (about 0.5 l): body cylinder, shoulder frustum, neck and cap.
fn bottle(s: f32) -> Vec<ObjectPart> {
    vec![
        cylinder_z(0.0, 0.15 * s, 0.035 * s),
        frustum(0.15 * s, 0.035 * s, 0.19 * s, 0.013 * s, 24),
        cylinder_z(0.19 * s, 0.22 * s, 0.013 * s),
        cylinder_z(0.22 * s, 0.235 * s, 0.0155 * s),
    ]
}

/// The bottle's surface: body, shoulder, neck and cap turned as one.
fn bottle_surface(s: f32) -> TriangleMesh {
    let profile = [
        (0.0, 0.0),
        (0.035, 0.0),
        (0.035, 0.15),
        (0.013, 0.19),
        (0.013, 0.22),
        (0.0155, 0.22),
        (0.0155, 0.235),
        (0.0, 0.235),
    ];
    TriangleMesh::lathe(&profile.map(|(r, z)| (r * s, z * s)), SURFACE_SEGMENTS)
}

/// Vase: a lathe profile with a belly, a narrow waist and a flared lip.
fn vase(s: f32) -> Vec<ObjectPart> {
    lathe(&VASE_PROFILE.map(|(z, r)| (z * s, r * s)), 24)
}

/// The vase's (z, radius) stations at size m.
const VASE_PROFILE: [(f32, f32); 6] = [
    (0.0, 0.035),
    (0.015, 0.05),
    (0.07, 0.06),
    (0.13, 0.04),
    (0.17, 0.028),
    (0.2, 0.04),
];

/// The vase's surface: its profile turned round (solid, as its pieces are).
fn vase_surface(s: f32) -> TriangleMesh {
    let mut profile = vec![(0.0, 0.0)];
    profile.extend(VASE_PROFILE.iter().map(|&(z, r)| (r, z)));
    profile.push((0.0, VASE_PROFILE[VASE_PROFILE.len() - 1].0));
    let profile: Vec<(f32, f32)> = profile.iter().map(|&(r, z)| (r * s, z * s)).collect();
    TriangleMesh::lathe(&profile, SURFACE_SEGMENTS)
}

/// Claw-less hammer lying flat: capsule handle along x, steel head box across it at +x.
fn hammer(s: f32) -> Vec<ObjectPart> {
    let handle = SharedShape::capsule(
        Vector::new(-0.15 * s, 0.0, 0.0),
        Vector::new(0.12 * s, 0.0, 0.0),
        0.013 * s,
    );
    vec![
        at_origin(handle),
        cuboid(Vector::new(0.134 * s, 0.0, 0.0), Vector::new(0.014, 0.06, 0.014) * s),
    ]
}

/// Screwdriver lying flat along x: handle, shaft and a flat blade tip.
fn screwdriver(s: f32) -> Vec<ObjectPart> {
    vec![
        cylinder_x(-0.10 * s, 0.0, 0.014 * s),
        cylinder_x(0.0, 0.10 * s, 0.003 * s),
        cuboid(Vector::new(0.104 * s, 0.0, 0.0), Vector::new(0.004, 0.003, 0.0006) * s),
    ]
}

/// Double open-end wrench lying flat: a thin bar along x with a U-shaped jaw at each end.
fn wrench(s: f32) -> Vec<ObjectPart> {
    let (half_len, t) = (0.07 * s, 0.0035 * s);
    let mut parts = vec![cuboid(Vector::ZERO, Vector::new(half_len, 0.008 * s, 0.003 * s))];
    for (dir, gap) in [(1.0, 0.013 * s), (-1.0, 0.010 * s)] {
        let (back, prong, len) = (0.008 * s, 0.007 * s, 0.018 * s);
        let x = dir * half_len;
        parts.push(cuboid(
            Vector::new(x + dir * back / 2.0, 0.0, 0.0),
            Vector::new(back / 2.0, gap / 2.0 + prong, t),
        ));
        for side in [-1.0, 1.0] {
            let c = Vector::new(x + dir * (back + len / 2.0), side * (gap + prong) / 2.0, 0.0);
            parts.push(cuboid(c, Vector::new(len / 2.0, prong / 2.0, t)));
        }
    }
    parts
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Realistic mass range (kg) of each kind at size m.
    fn mass_range(kind: &str) -> (f32, f32) {
        match kind {
            "mug" => (0.2, 0.45),
            "bottle" => (0.3, 0.8),
            "vase" => (0.2, 0.6),
            "hammer" => (0.4, 0.9),
            "screwdriver" => (0.05, 0.2),
            "wrench" => (0.1, 0.35),
            _ => panic!("no mass range for {kind}"),
        }
    }

    #[test]
    fn every_name_builds_with_its_own_name() {
        let names = names();
        assert_eq!(names.len(), KINDS.len() * SIZES.len());
        for n in &names {
            assert_eq!(build(n).unwrap_or_else(|| panic!("{n} does not build")).name, *n);
        }
        assert_eq!(build("mug").unwrap().name, "mug-m");
        assert!(build("teapot").is_none() && build("mug-xl").is_none());
        // Other instances by scale: a 0.8 mug is the small one, under another name.
        let (s, b) = (build("mug-s").unwrap(), build("mug-0.8").unwrap());
        assert_eq!(b.name, "mug-0.8");
        assert!((s.mass() - b.mass()).abs() < 1e-6 && (s.height() - b.height()).abs() < 1e-6);
        assert!(build("mug-0.4").is_none() && build("mug-2.5").is_none() && build("mug-nan").is_none());
    }

    #[test]
    fn lowest_point_is_on_the_table() {
        for n in names() {
            let obj = build(&n).unwrap();
            // From the parts' support maps, and from the model's own support distance.
            let min = obj.parts.iter().map(lowest).fold(f32::MAX, f32::min);
            if let Some(m) = obj.visual_mesh() {
                let low = m.vertices.iter().map(|v| v.z).fold(f32::MAX, f32::min);
                assert!(low.abs() < 1e-4, "{n}: the surface's lowest z {low}");
            }
            assert!(min.abs() < 1e-4, "{n}: lowest z {min}");
            let below = obj.center_of_mass().z - obj.support_distance(-Vector::Z);
            assert!(below.abs() < 1e-4, "{n}: lowest z {below}");
        }
    }

    #[test]
    fn masses_are_realistic_and_scale_with_volume() {
        for (kind, _, _, _) in KINDS {
            let (lo, hi) = mass_range(kind);
            for (size, scale) in SIZES {
                let m = build(&format!("{kind}-{size}")).unwrap().mass();
                let range = (lo * scale.powi(3), hi * scale.powi(3));
                assert!(m > range.0 && m < range.1, "{kind}-{size}: {m} kg outside {range:?}");
            }
        }
    }

    #[test]
    fn radii_are_bounded_and_grow_with_size() {
        for (kind, _, _, _) in KINDS {
            let r: Vec<f32> = SIZES
                .iter()
                .map(|(s, _)| build(&format!("{kind}-{s}")).unwrap().max_radius)
                .collect();
            assert!(r.iter().all(|&r| r > 0.0 && r < 0.3), "{kind}: radii {r:?}");
            assert!(r[0] < r[1] && r[1] < r[2], "{kind}: radii not increasing {r:?}");
        }
    }

    #[test]
    fn mug_handle_pulls_centre_of_mass_toward_plus_x() {
        let com = build("mug-m").unwrap().center_of_mass();
        assert!(com.x > 2e-3 && com.y.abs() < 1e-5, "{com:?}");
    }

    #[test]
    fn every_part_is_convex() {
        for n in names() {
            for p in build(&n).unwrap().parts {
                assert!(
                    p.shape.is_convex() && p.shape.as_support_map().is_some(),
                    "{n}: a non-convex part"
                );
            }
        }
    }

    #[test]
    fn vase_waist_gives_one_frustum_per_station_pair() {
        let vase = build("vase-m").unwrap();
        assert_eq!(vase.parts.len(), 5);
        assert!((vase.height() - 0.2).abs() < 1e-4, "{}", vase.height());
    }

    #[test]
    fn surfaces_are_closed_outward_and_where_the_pieces_are() {
        for n in names() {
            let obj = build(&n).unwrap();
            let Some(m) = obj.visual_mesh() else {
                assert!(
                    !["mug", "bottle", "vase"].iter().any(|k| n.starts_with(k)),
                    "{n}: no surface"
                );
                continue;
            };
            assert!(m.is_closed(), "{n}: the surface has holes or flipped triangles");
            // The same bounds as the pieces, to a millimetre (the surface's circles are rounder).
            let (mut lo, mut hi) = (Vector::splat(f32::MAX), Vector::splat(f32::MIN));
            for p in &obj.parts {
                let aabb = p.shape.compute_aabb(&p.pose);
                lo = lo.min(aabb.mins);
                hi = hi.max(aabb.maxs);
            }
            let (mlo, mhi) = m
                .vertices
                .iter()
                .fold((Vector::splat(f32::MAX), Vector::splat(f32::MIN)), |(a, b), v| {
                    (a.min(*v), b.max(*v))
                });
            assert!(
                (mlo - lo).abs().max_element() < 1.5e-3 && (mhi - hi).abs().max_element() < 1.5e-3,
                "{n}: surface {mlo:?}..{mhi:?}, pieces {lo:?}..{hi:?}"
            );
            // Wound outward, and about as big as the pieces (a solid vase and bottle within 3 %;
            // the mug's handle tube and capsules overlap its wall differently).
            let pieces: f32 = obj.parts.iter().map(|p| p.shape.mass_properties(1.0).mass()).sum();
            let v = m.signed_volume();
            let tolerance = if n.starts_with("mug") { 0.1 } else { 0.03 };
            assert!(
                v > 0.0 && (v - pieces).abs() < tolerance * pieces,
                "{n}: volume {v} vs pieces {pieces}"
            );
        }
    }
}
