//! Objects to grasp: convex pieces with mass from density, centre of mass and maximum radius,
//! and the surface they were made from for pictures.

use std::path::Path;
use std::sync::Arc;

use parry3d::mass_properties::MassProperties;
use parry3d::shape::{SharedShape, TypedShape};
use rapier3d::math::{Pose, Rotation, Vector};

use super::mesh::{TriangleMesh, load_mesh};
use crate::error::{Error, Result};

/// One convex piece of an object, in the object frame.
#[derive(Clone)]
pub struct ObjectPart {
    /// Pose of the piece in the object frame.
    pub pose: Pose,
    /// The convex shape.
    pub shape: SharedShape,
}

/// The surface an object was made from, for pictures (its convex pieces are what the simulation
/// touches). Nothing is computed until [`ObjectModel::visual_mesh`] asks.
#[derive(Clone)]
pub enum ObjectVisual {
    /// The triangle mesh of its file, object frame (loaded anyway to make the pieces; shared,
    /// not copied, by clones).
    Mesh(Arc<TriangleMesh>),
    /// A generated object's surface: `generate(scale)`, raised by `lift` (m) as its pieces were
    /// to rest on z = 0.
    Generated {
        /// Builds the surface at a scale.
        generate: fn(f32) -> TriangleMesh,
        /// Scale.
        scale: f32,
        /// Height added to every vertex.
        lift: f32,
    },
}

/// An object ready to simulate. The object frame has z up when the object stands on its base,
/// and its origin on the base (so a pose with z = 0 rests on the support).
#[derive(Clone)]
pub struct ObjectModel {
    /// Name (for example `cylinder` or `mug-m`).
    pub name: String,
    /// Convex pieces.
    pub parts: Vec<ObjectPart>,
    /// Mass properties in the object frame (centre of mass included).
    pub mass_properties: MassProperties,
    /// Largest distance from the centre of mass to the surface (m): the epsilon quality's rho.
    pub max_radius: f32,
    /// Friction coefficient of its surface.
    pub friction: f32,
    /// The surface it was made from, where there is one (mesh files, generated mugs, bottles
    /// and vases); pictures draw the convex pieces otherwise.
    pub visual: Option<ObjectVisual>,
}

impl ObjectModel {
    /// Build from parts and a density (kg/m^3), or a total mass that overrides the density.
    pub fn new(name: impl Into<String>, parts: Vec<ObjectPart>, density: f32, mass: Option<f32>) -> Self {
        let mut mp: MassProperties = parts
            .iter()
            .map(|p| p.shape.mass_properties(density).transform_by(&p.pose))
            .sum();
        if let Some(m) = mass {
            mp.set_mass(m, true);
        }
        let com = mp.local_com;
        let max_radius = parts
            .iter()
            .map(|p| farthest_distance(&p.shape, &p.pose, com))
            .fold(0.0f32, f32::max);
        ObjectModel {
            name: name.into(),
            parts,
            mass_properties: mp,
            max_radius,
            friction: 0.8,
            visual: None,
        }
    }

    /// The surface it was made from (object frame, closed, wound outward), or `None` where its
    /// convex pieces are all there is. Computed (or copied) on each call: meant for pictures.
    pub fn visual_mesh(&self) -> Option<TriangleMesh> {
        match self.visual.as_ref()? {
            ObjectVisual::Mesh(m) => {
                let mut m = TriangleMesh::clone(m);
                // Pictures cull back faces: a file wound inward is turned round.
                if m.signed_volume() < 0.0 {
                    m.triangles.iter_mut().for_each(|t| t.swap(1, 2));
                }
                Some(m)
            }
            ObjectVisual::Generated { generate, scale, lift } => {
                let mut m = generate(*scale);
                m.vertices.iter_mut().for_each(|v| v.z += lift);
                Some(m)
            }
        }
    }

    /// Mass (kg).
    pub fn mass(&self) -> f32 {
        self.mass_properties.mass()
    }

    /// Centre of mass in the object frame.
    pub fn center_of_mass(&self) -> Vector {
        self.mass_properties.local_com
    }

    /// Extent along a direction: the largest `d . (p - com)` over the object's surface points.
    pub fn support_distance(&self, dir: Vector) -> f32 {
        let com = self.center_of_mass();
        self.parts
            .iter()
            .map(|p| {
                let local_dir = p.pose.rotation.inverse() * dir;
                let s = p.pose.transform_point(
                    p.shape
                        .as_support_map()
                        .map_or(Vector::ZERO, |m| m.local_support_point(local_dir)),
                );
                dir.dot(s - com)
            })
            .fold(f32::MIN, f32::max)
    }

    /// Height of the object's top above its base (z of the highest point in the object frame).
    pub fn height(&self) -> f32 {
        self.support_distance(Vector::Z) + self.center_of_mass().z
    }
}

/// Largest distance from `from` to a point of `shape` placed at `pose`: exact for balls,
/// boxes and polyhedra, from a fine tessellation for round shapes.
fn farthest_distance(shape: &SharedShape, pose: &Pose, from: Vector) -> f32 {
    let local_from = pose.inverse_transform_point(from);
    match shape.as_typed_shape() {
        TypedShape::Ball(b) => local_from.length() + b.radius,
        TypedShape::Capsule(c) => {
            (c.segment.a - local_from)
                .length()
                .max((c.segment.b - local_from).length())
                + c.radius
        }
        TypedShape::ConvexPolyhedron(p) => p
            .points()
            .iter()
            .map(|v| (*v - local_from).length())
            .fold(0.0, f32::max),
        _ => {
            let Some(map) = shape.as_support_map() else {
                return 0.0;
            };
            // Farthest point from a point over a convex set: sample support points densely.
            let mut best = 0.0f32;
            let n = 48;
            for i in 0..n {
                let theta = std::f32::consts::PI * (i as f32 + 0.5) / n as f32;
                for k in 0..2 * n {
                    let phi = std::f32::consts::PI * k as f32 / n as f32;
                    let d = Vector::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos());
                    best = best.max((map.local_support_point(d) - local_from).length());
                }
            }
            best
        }
    }
}

/// A z-up cylinder, capsule or cone piece: parry's round shapes stand on the y axis.
fn z_up(offset: Vector) -> Pose {
    Pose::from_parts(offset, Rotation::from_rotation_x(std::f32::consts::FRAC_PI_2))
}

/// Primitive objects, sized in metres, standing on their base at the origin.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum Primitive {
    /// A box with full extents.
    Box {
        /// Full size along x, y, z.
        size: [f32; 3],
    },
    /// A sphere.
    Sphere {
        /// Radius.
        radius: f32,
    },
    /// An upright cylinder.
    Cylinder {
        /// Radius.
        radius: f32,
        /// Height.
        height: f32,
    },
    /// An upright capsule (height excludes the caps).
    Capsule {
        /// Radius.
        radius: f32,
        /// Length of the straight part.
        height: f32,
    },
    /// An upright cone, apex up.
    Cone {
        /// Base radius.
        radius: f32,
        /// Height.
        height: f32,
    },
}

impl Primitive {
    /// The convex piece.
    pub fn part(&self) -> ObjectPart {
        match *self {
            Primitive::Box { size } => ObjectPart {
                pose: Pose::from_translation(Vector::new(0.0, 0.0, size[2] / 2.0)),
                shape: SharedShape::cuboid(size[0] / 2.0, size[1] / 2.0, size[2] / 2.0),
            },
            Primitive::Sphere { radius } => ObjectPart {
                pose: Pose::from_translation(Vector::new(0.0, 0.0, radius)),
                shape: SharedShape::ball(radius),
            },
            Primitive::Cylinder { radius, height } => ObjectPart {
                pose: z_up(Vector::new(0.0, 0.0, height / 2.0)),
                shape: SharedShape::cylinder(height / 2.0, radius),
            },
            Primitive::Capsule { radius, height } => ObjectPart {
                pose: Pose::from_translation(Vector::new(0.0, 0.0, height / 2.0 + radius)),
                shape: SharedShape::capsule_z(height / 2.0, radius),
            },
            Primitive::Cone { radius, height } => ObjectPart {
                pose: z_up(Vector::new(0.0, 0.0, height / 2.0)),
                shape: SharedShape::cone(height / 2.0, radius),
            },
        }
    }

    /// Every dimension positive and finite.
    pub fn is_valid(&self) -> bool {
        let dims: Vec<f32> = match *self {
            Primitive::Box { size } => size.to_vec(),
            Primitive::Sphere { radius } => vec![radius],
            Primitive::Cylinder { radius, height }
            | Primitive::Capsule { radius, height }
            | Primitive::Cone { radius, height } => vec![radius, height],
        };
        dims.iter().all(|d| d.is_finite() && *d > 0.0)
    }
}

/// An object from a mesh file (OBJ, STL, COLLADA), scaled; convex meshes stay one piece,
/// others are split into convex pieces (V-HACD). The mesh is shifted so its base sits at z = 0.
pub fn object_from_mesh(path: &Path, scale: f32, density: f32, mass: Option<f32>) -> Result<ObjectModel> {
    if !(scale.is_finite() && scale > 0.0) {
        return Err(Error::invalid(path, "scale", "must be positive and finite"));
    }
    let mut mesh = load_mesh(path, Vector::splat(scale))?;
    let min_z = mesh.vertices.iter().map(|v| v.z).fold(f32::MAX, f32::min);
    for v in &mut mesh.vertices {
        v.z -= min_z;
    }
    let shape = if mesh.is_convex(1e-4 * scale.max(1e-3)) {
        mesh.convex_hull(path)?
    } else {
        mesh.convex_decomposition()
    };
    let parts = match shape.as_compound() {
        Some(c) => c
            .shapes()
            .iter()
            .map(|(pose, s)| ObjectPart {
                pose: *pose,
                shape: s.clone(),
            })
            .collect(),
        None => vec![ObjectPart {
            pose: Pose::IDENTITY,
            shape,
        }],
    };
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "mesh".into());
    let mut obj = ObjectModel::new(name, parts, density, mass);
    if !(obj.mass() > 0.0 && obj.mass().is_finite()) {
        return Err(Error::invalid(path, "mesh", "mesh encloses no volume (is it closed?)"));
    }
    obj.visual = Some(ObjectVisual::Mesh(Arc::new(mesh)));
    Ok(obj)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cylinder_mass_com_and_radius() {
        let c = Primitive::Cylinder {
            radius: 0.03,
            height: 0.12,
        };
        let obj = ObjectModel::new("cylinder", vec![c.part()], 1000.0, None);
        let volume = std::f32::consts::PI * 0.03 * 0.03 * 0.12;
        assert!((obj.mass() - volume * 1000.0).abs() < 1e-4);
        assert!((obj.center_of_mass() - Vector::new(0.0, 0.0, 0.06)).length() < 1e-5);
        // Farthest surface point: a rim corner, sqrt(r^2 + (h/2)^2).
        let expected = (0.03f32 * 0.03 + 0.06 * 0.06).sqrt();
        assert!((obj.max_radius - expected).abs() < 2e-4, "{}", obj.max_radius);
        assert!((obj.height() - 0.12).abs() < 1e-5);
    }

    #[test]
    fn mass_override_keeps_com() {
        let b = Primitive::Box { size: [0.1, 0.2, 0.3] };
        let obj = ObjectModel::new("box", vec![b.part()], 1000.0, Some(0.5));
        assert!((obj.mass() - 0.5).abs() < 1e-6);
        let expected = (0.05f32.powi(2) + 0.1f32.powi(2) + 0.15f32.powi(2)).sqrt();
        assert!((obj.max_radius - expected).abs() < 1e-5);
    }

    #[test]
    fn a_mesh_object_keeps_its_mesh_for_pictures_resting_on_its_base_and_wound_outward() {
        // A 4 x 2 x 1 cm box standing 5 cm up, every face wound inward.
        let mut obj = String::new();
        for &(x, y, z) in &[
            (0.0, 0.0, 0.05),
            (4.0, 0.0, 0.05),
            (4.0, 2.0, 0.05),
            (0.0, 2.0, 0.05),
            (0.0, 0.0, 1.05),
            (4.0, 0.0, 1.05),
            (4.0, 2.0, 1.05),
            (0.0, 2.0, 1.05),
        ] {
            obj.push_str(&format!("v {x} {y} {z}\n"));
        }
        for f in [
            [1, 2, 3, 4],
            [8, 7, 6, 5],
            [1, 5, 6, 2],
            [2, 6, 7, 3],
            [3, 7, 8, 4],
            [4, 8, 5, 1],
        ] {
            obj.push_str(&format!("f {} {} {}\nf {} {} {}\n", f[0], f[1], f[2], f[0], f[2], f[3]));
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("brick.obj");
        std::fs::write(&path, obj).unwrap();
        let o = object_from_mesh(&path, 0.01, 500.0, None).unwrap();
        let m = o.visual_mesh().expect("a mesh object keeps its mesh");
        assert_eq!(m.triangles.len(), 12);
        let v = m.signed_volume();
        assert!((v - 8e-6).abs() < 1e-9, "{v}: wound outward, 4 x 2 x 1 cm");
        let low = m.vertices.iter().map(|p| p.z).fold(f32::MAX, f32::min);
        assert!(low.abs() < 1e-7, "the mesh rests on z = 0 as the pieces do: {low}");
        // Plain objects have none.
        let c = Primitive::Cylinder {
            radius: 0.03,
            height: 0.1,
        };
        assert!(
            ObjectModel::new("cylinder", vec![c.part()], 1000.0, None)
                .visual_mesh()
                .is_none()
        );
    }
}
