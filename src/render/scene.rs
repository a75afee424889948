//! From a world snapshot to a draw list: every part's shape tessellated into lab-frame
//! triangles with normals and colours (objects from the surface they were made from where they
//! have one), the taxels as small quads coloured by pressure, on request the hand's contacts
//! with their normals and friction cones, and the focus (what the camera presets frame). All on
//! the CPU and deterministic: the same snapshot gives the same vertices, bit for bit.

use bytemuck::{Pod, Zeroable};
use parry3d::shape::{SharedShape, TypedShape};
use rapier3d::math::{Pose, Rotation, Vector};

use super::colormap::{linear, viridis};
use crate::model::hand::VisualGeometry;
use crate::model::mesh::TriangleMesh;
use crate::model::urdf::load_visual_mesh;
use crate::model::{HandModel, ObjectModel};
use crate::sim::world::{HandContact, Snapshot, World};
use crate::tactile::SkinLayout;

/// One vertex as the shader reads it.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct Vertex {
    /// Lab-frame position, m.
    pub position: [f32; 3],
    /// Unit normal, lab frame.
    pub normal: [f32; 3],
    /// Linear RGBA.
    pub color: [f32; 4],
    /// x: how much lighting shades it (1 fully, 0 not at all); y: 1 for the floor checker;
    /// z: how far (m) it is drawn toward the camera; w: unused.
    pub material: [f32; 4],
}

/// Triangles to draw, in the lab frame: opaque ones first, then (from `translucent_from` on)
/// translucent ones, blended over the opaque picture without writing depth.
#[derive(Clone, Debug, Default)]
pub struct DrawList {
    /// Vertices.
    pub vertices: Vec<Vertex>,
    /// Three indices per triangle.
    pub indices: Vec<u32>,
    /// Where in `indices` the translucent triangles start (`None`: all are opaque).
    pub translucent_from: Option<usize>,
}

/// A shape tessellated in its own frame.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    /// Positions.
    pub positions: Vec<Vector>,
    /// Triangles (counter-clockwise seen from outside).
    pub triangles: Vec<[u32; 3]>,
}

/// Colours of the scene (sRGB, 0..1).
#[derive(Clone, Debug)]
pub struct Style {
    /// Hand links.
    pub hand: [f32; 3],
    /// The target object.
    pub target: [f32; 3],
    /// Other objects.
    pub object: [f32; 3],
    /// Ground, table or basket.
    pub support: [f32; 3],
    /// Background (clear colour).
    pub background: [f32; 3],
    /// Contact points.
    pub contact: [f32; 3],
    /// Contact normals.
    pub normal: [f32; 3],
    /// Friction cones.
    pub cone: [f32; 3],
    /// Opacity of the friction cones.
    pub cone_opacity: f32,
    /// Opacity of the target object when some taxel is loaded or contacts are drawn: the loaded
    /// pads and the contacts lie against its surface, so an opaque object would hide just what
    /// the picture is for.
    pub target_opacity_when_pressed: f32,
}

impl Default for Style {
    fn default() -> Self {
        Style {
            hand: [0.62, 0.64, 0.68],
            target: [0.86, 0.42, 0.22],
            object: [0.40, 0.55, 0.78],
            support: [0.80, 0.78, 0.74],
            background: [0.93, 0.95, 0.98],
            contact: [0.85, 0.08, 0.42],
            normal: [0.10, 0.18, 0.55],
            cone: [0.10, 0.60, 0.95],
            cone_opacity: 0.45,
            target_opacity_when_pressed: 0.5,
        }
    }
}

/// What the camera presets frame: the hand and the target object, and the hand alone.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Focus {
    /// Centre of the hand and target object's bounds, lab frame.
    pub center: Vector,
    /// Radius of the sphere around those bounds.
    pub radius: f32,
    /// Centre of the hand's bounds.
    pub hand_center: Vector,
    /// Radius of the sphere around the hand's bounds.
    pub hand_radius: f32,
    /// Pressure-weighted centre of the loaded taxels (the hand's centre when none is loaded).
    pub pressed_center: Vector,
}

/// The taxel readings to draw on the hand's pads.
pub struct Pads<'a> {
    /// The hand (pad sizes).
    pub hand: &'a HandModel,
    /// The pads' layout.
    pub layout: &'a SkinLayout,
    /// Every taxel's reading, kPa, in layout order.
    pub values: &'a [f32],
    /// The pressure at the top of the colour map, kPa.
    pub max_kpa: f32,
}

// Subdivisions of curved shapes: smooth at 640x480 close-ups, cheap for the software rasteriser.
const ROUND_SUBDIV: u32 = 32;
// Taxels float this far (m) above their pad so that they never fight the link's surface for depth.
const TAXEL_LIFT: f32 = 0.0004;
// ... and are drawn this far (m) toward the camera: a loaded pad is pressed into the object's
// surface (the foam's indentation), and would otherwise hide just where it is lit. Less than any
// link's thickness, so pads on a link's far side stay hidden.
const TAXEL_PULL: f32 = 0.005;
// Contact marks, m: the point's sphere radius, the normal's length (an arrow into the object,
// longer than the cone so that its head shows), the friction cone's height.
const CONTACT_RADIUS: f32 = 0.0035;
const NORMAL_LENGTH: f32 = 0.04;
const CONE_HEIGHT: f32 = 0.03;
// Points around the marks' circles.
const MARK_SEGMENTS: usize = 20;
// Faces meeting at more than this angle keep separate normals (a box's edges stay sharp).
const CREASE_COS: f32 = 0.8; // about 37 degrees

impl From<TriangleMesh> for Mesh {
    fn from(m: TriangleMesh) -> Mesh {
        Mesh {
            positions: m.vertices,
            triangles: m.triangles,
        }
    }
}

impl Mesh {
    /// Tessellate a shape (compounds flattened into one mesh). Half-spaces and shapes without a
    /// tessellation give an empty mesh: they are not drawn.
    pub fn of_shape(shape: &SharedShape) -> Mesh {
        let mut m = Mesh::default();
        m.add(shape, Pose::IDENTITY);
        m
    }

    /// Tessellate a shape placed at `pose`.
    pub fn of_shape_at(shape: &SharedShape, pose: Pose) -> Mesh {
        let mut m = Mesh::default();
        m.add(shape, pose);
        m
    }

    fn add(&mut self, shape: &SharedShape, pose: Pose) {
        let (v, t): (Vec<Vector>, Vec<[u32; 3]>) = match shape.as_typed_shape() {
            TypedShape::Ball(s) => s.to_trimesh(ROUND_SUBDIV, ROUND_SUBDIV / 2),
            TypedShape::Cuboid(s) => s.to_trimesh(),
            TypedShape::Capsule(s) => s.to_trimesh(ROUND_SUBDIV, ROUND_SUBDIV / 2),
            TypedShape::Cylinder(s) => s.to_trimesh(ROUND_SUBDIV),
            TypedShape::Cone(s) => s.to_trimesh(ROUND_SUBDIV),
            TypedShape::ConvexPolyhedron(s) => s.to_trimesh(),
            TypedShape::RoundCuboid(s) => s.inner_shape.to_trimesh(),
            TypedShape::RoundCylinder(s) => s.inner_shape.to_trimesh(ROUND_SUBDIV),
            TypedShape::RoundCone(s) => s.inner_shape.to_trimesh(ROUND_SUBDIV),
            TypedShape::RoundConvexPolyhedron(s) => s.inner_shape.to_trimesh(),
            TypedShape::TriMesh(s) => (s.vertices().to_vec(), s.indices().to_vec()),
            TypedShape::Compound(c) => {
                for (p, s) in c.shapes() {
                    self.add(s, pose * *p);
                }
                return;
            }
            _ => return,
        };
        let base = self.positions.len() as u32;
        self.positions.extend(v.into_iter().map(|p| pose.transform_point(p)));
        self.triangles
            .extend(t.into_iter().map(|[a, b, c]| [a + base, b + base, c + base]));
    }
}

/// How the hand looks, tessellated once: for each body, its parts (mesh in the body frame,
/// colour when the URDF gives one). From the URDF `<visual>` elements, with each link that has
/// none drawn by its collision shapes; or from the collision shapes alone.
#[derive(Clone, Debug, Default)]
pub struct HandLook {
    /// Per body: mesh (body frame) and sRGB colour, if the URDF gives one.
    pub bodies: Vec<Vec<(Mesh, Option<[f32; 3]>)>>,
    /// Each `<visual>` that could not be drawn (missing or unreadable mesh), in words: its link
    /// is drawn by its collision shapes instead.
    pub warnings: Vec<String>,
}

impl HandLook {
    /// The collision shapes, as the simulation sees the hand.
    pub fn collision(hand: &HandModel) -> HandLook {
        HandLook {
            bodies: hand
                .bodies
                .iter()
                .map(|b| {
                    b.colliders
                        .iter()
                        .map(|c| (Mesh::of_shape_at(&c.shape, c.x_bc), None))
                        .collect()
                })
                .collect(),
            warnings: Vec::new(),
        }
    }

    /// The visual geometry: every `<visual>` (mesh files read here), and the collision shapes
    /// of links without one or whose visual cannot be drawn (each such visual a warning in
    /// [`HandLook::warnings`], naming the URDF, link, element and URI).
    pub fn visual(hand: &HandModel) -> crate::Result<HandLook> {
        let mut bodies = Vec::with_capacity(hand.bodies.len());
        let mut warnings = Vec::new();
        for b in &hand.bodies {
            let mut parts = Vec::new();
            // Links drawn by a visual; the others by their collision shapes.
            let mut drawn = Vec::new();
            for v in &b.visuals {
                let rgb = v.rgba.map(|c| [c[0], c[1], c[2]]);
                let mesh = match &v.geometry {
                    VisualGeometry::Shape(shape) => Ok(Mesh::of_shape_at(shape, v.x_bv)),
                    VisualGeometry::Mesh {
                        path,
                        uri,
                        scale,
                        urdf,
                        element,
                    } => load_visual_mesh(path, uri, *scale, urdf, element).map(|m| Mesh {
                        positions: m.vertices.iter().map(|&p| v.x_bv.transform_point(p)).collect(),
                        triangles: m.triangles,
                    }),
                    VisualGeometry::Missing { file, element, message } => {
                        Err(crate::Error::invalid(file, element.clone(), message.clone()))
                    }
                };
                match mesh {
                    Ok(mesh) => {
                        parts.push((mesh, rgb));
                        drawn.push(v.link);
                    }
                    Err(e) => warnings.push(format!("{e} (drawn by the link's collision shapes instead)")),
                }
            }
            for c in &b.colliders {
                if !drawn.contains(&c.link) {
                    parts.push((Mesh::of_shape_at(&c.shape, c.x_bc), None));
                }
            }
            bodies.push(parts);
        }
        Ok(HandLook { bodies, warnings })
    }
}

/// How the objects look, made once: per object (scene order), the surface it was made from in
/// its own frame ([`ObjectModel::visual_mesh`]), or `None` where it has none and is drawn by the
/// snapshot's convex pieces.
#[derive(Clone, Debug, Default)]
pub struct ObjectLooks {
    /// Per object: its surface, object frame.
    pub objects: Vec<Option<Mesh>>,
}

impl ObjectLooks {
    /// The objects' surfaces, where they have one.
    pub fn of(objects: &[ObjectModel]) -> ObjectLooks {
        ObjectLooks {
            objects: objects.iter().map(|o| o.visual_mesh().map(Mesh::from)).collect(),
        }
    }
}

/// The hand's contacts to draw: for each hand link touching an object, the point and normal the
/// grasp quality reads (the force-weighted mean of the link's solver contacts with that object,
/// [`World::link_contacts`]) and its friction cone.
pub struct Contacts<'a> {
    /// The solver's hand-object contacts, lab frame.
    pub contacts: &'a [HandContact],
    /// Per object (scene order): the friction coefficient the solver used between the hand and
    /// it; its cone's half-angle is atan of it. An object past the end gets the last one.
    pub friction: &'a [f32],
}

impl Contacts<'_> {
    /// One contact per (object, link) with force, object by object: (object, contact).
    pub fn per_link(&self) -> Vec<(usize, HandContact)> {
        let mut objects: Vec<usize> = self.contacts.iter().map(|c| c.object).collect();
        objects.sort_unstable();
        objects.dedup();
        objects
            .into_iter()
            .flat_map(|o| {
                let of_o: Vec<HandContact> = self.contacts.iter().filter(|c| c.object == o).copied().collect();
                World::link_contacts(&of_o)
                    .into_iter()
                    .filter(|l| l.normal.length() > 0.0)
                    .map(move |l| (o, l))
            })
            .collect()
    }

    fn friction_of(&self, object: usize) -> f32 {
        self.friction
            .get(object)
            .or(self.friction.last())
            .copied()
            .unwrap_or(0.0)
            .max(0.0)
    }
}

/// What a picture of a snapshot shows beyond its bodies' collision shapes; every layer optional.
#[derive(Clone, Copy, Default)]
pub struct Layers<'a> {
    /// The hand drawn as this look has it (its visual geometry, say); without one, by the
    /// snapshot's collision shapes.
    pub hand: Option<&'a HandLook>,
    /// The objects drawn from their surfaces where these looks have one; without them, by the
    /// snapshot's convex pieces.
    pub objects: Option<&'a ObjectLooks>,
    /// The taxels, coloured by pressure.
    pub pads: Option<&'a Pads<'a>>,
    /// The contacts, with their normals and friction cones.
    pub contacts: Option<&'a Contacts<'a>>,
}

impl DrawList {
    /// An empty list.
    pub fn new() -> DrawList {
        DrawList::default()
    }

    /// Add `mesh` placed at `pose` in `rgb` (sRGB) with `opacity` (1: opaque; less only after
    /// [`DrawList::begin_translucent`]), `material` as in [`Vertex::material`]. Normals are
    /// smoothed across edges flatter than the crease angle, so cylinders look round and boxes
    /// keep their edges.
    pub fn add_mesh(&mut self, mesh: &Mesh, pose: Pose, rgb: [f32; 3], opacity: f32, material: [f32; 4]) {
        let lin = linear(rgb);
        let color = [lin[0], lin[1], lin[2], opacity];
        let p: Vec<Vector> = mesh.positions.iter().map(|&v| pose.transform_point(v)).collect();
        let face: Vec<Vector> = mesh
            .triangles
            .iter()
            .map(|&[a, b, c]| {
                let (a, b, c) = (p[a as usize], p[b as usize], p[c as usize]);
                // Area-weighted: the cross product's length is twice the area.
                (b - a).cross(c - a)
            })
            .collect();
        // Faces around each vertex, for the smoothed normals.
        let mut around: Vec<Vec<u32>> = vec![Vec::new(); p.len()];
        for (f, tri) in mesh.triangles.iter().enumerate() {
            for &v in tri {
                around[v as usize].push(f as u32);
            }
        }
        for (f, tri) in mesh.triangles.iter().enumerate() {
            let n_f = face[f].normalize_or_zero();
            if n_f == Vector::ZERO {
                continue; // degenerate triangle
            }
            let base = self.vertices.len() as u32;
            for &v in tri {
                let mut n = Vector::ZERO;
                for &g in &around[v as usize] {
                    let w = face[g as usize];
                    if w.normalize_or_zero().dot(n_f) >= CREASE_COS {
                        n += w;
                    }
                }
                let n = n.normalize_or(n_f);
                self.vertices.push(Vertex {
                    position: p[v as usize].into(),
                    normal: n.into(),
                    color,
                    material,
                });
            }
            self.indices.extend([base, base + 1, base + 2]);
        }
    }

    /// Add a flat quad: centre, two half-edge vectors (the normal is their cross product),
    /// `rgb` (sRGB), `material` as in [`Vertex::material`].
    pub fn add_quad(&mut self, center: Vector, half_u: Vector, half_v: Vector, rgb: [f32; 3], material: [f32; 4]) {
        let lin = linear(rgb);
        let color = [lin[0], lin[1], lin[2], 1.0];
        let n = half_u.cross(half_v).normalize_or_zero();
        let base = self.vertices.len() as u32;
        for (su, sv) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            self.vertices.push(Vertex {
                position: (center + half_u * su + half_v * sv).into(),
                normal: n.into(),
                color,
                material,
            });
        }
        self.indices
            .extend([base, base + 1, base + 2, base, base + 2, base + 3]);
    }

    /// Number of triangles.
    pub fn triangles(&self) -> usize {
        self.indices.len() / 3
    }

    /// Everything added from now on is drawn in the translucent pass.
    pub fn begin_translucent(&mut self) {
        self.translucent_from = Some(self.indices.len());
    }

    /// The opaque and the translucent index ranges.
    pub fn ranges(&self) -> (std::ops::Range<u32>, std::ops::Range<u32>) {
        let n = self.indices.len() as u32;
        let t = self.translucent_from.map_or(n, |t| (t as u32).min(n));
        (0..t, t..n)
    }
}

/// The draw list of a snapshot: the support, the objects (the target in its own colour), the
/// hand's links and the other `layers` given. When some taxel is loaded or contacts are drawn,
/// the target object is drawn translucent (see [`Style::target_opacity_when_pressed`]).
pub fn build(snapshot: &Snapshot, target: usize, layers: &Layers, style: &Style) -> DrawList {
    const LIT: [f32; 4] = [1.0, 0.0, 0.0, 0.0];
    let mut list = DrawList::new();
    let pressed = layers.pads.is_some_and(|p| p.values.iter().any(|&v| v > 0.0));
    let marks = layers.contacts.map(|c| c.per_link()).unwrap_or_default();
    let see_through = (pressed || !marks.is_empty()) && style.target_opacity_when_pressed < 1.0;
    let add_object = |list: &mut DrawList, i: usize, rgb: [f32; 3], opacity: f32| {
        let body = &snapshot.objects[i];
        match layers.objects.and_then(|l| l.objects.get(i)).and_then(Option::as_ref) {
            Some(mesh) => list.add_mesh(mesh, body.pose, rgb, opacity, LIT),
            None => {
                for part in &body.parts {
                    list.add_mesh(&Mesh::of_shape(&part.shape), part.pose, rgb, opacity, LIT);
                }
            }
        }
    };
    for i in 0..snapshot.objects.len() {
        if see_through && i == target {
            continue;
        }
        let rgb = if i == target { style.target } else { style.object };
        add_object(&mut list, i, rgb, 1.0);
    }
    for (b, body) in snapshot.hand.iter().enumerate() {
        match layers.hand.and_then(|l| l.bodies.get(b)) {
            Some(parts) => {
                for (mesh, rgb) in parts {
                    list.add_mesh(mesh, body.pose, rgb.unwrap_or(style.hand), 1.0, LIT);
                }
            }
            None => {
                for part in &body.parts {
                    list.add_mesh(&Mesh::of_shape(&part.shape), part.pose, style.hand, 1.0, LIT);
                }
            }
        }
    }
    if let Some(pads) = layers.pads {
        add_taxels(&mut list, snapshot, pads);
    }
    // Each contact's point and its normal, an arrow into the object.
    let (ball, arrow) = (contact_ball(), normal_arrow());
    for (_, c) in &marks {
        let x = mark_pose(c);
        list.add_mesh(&ball, x, style.contact, 1.0, LIT);
        list.add_mesh(&arrow, x, style.normal, 1.0, LIT);
    }
    // The support last: where the hand or an object covers it, the depth test rejects it before
    // shading (cheaper on a software rasteriser, and it covers most of the picture).
    for part in &snapshot.support.parts {
        list.add_mesh(
            &Mesh::of_shape(&part.shape),
            part.pose,
            style.support,
            1.0,
            [1.0, 1.0, 0.0, 0.0],
        );
    }
    list.begin_translucent();
    // The cones lie inside the object, behind its front surface: drawn before it.
    if let Some(contacts) = layers.contacts {
        let opacity = style.cone_opacity.clamp(0.0, 1.0);
        for (o, c) in &marks {
            if let Some(cone) = friction_cone(contacts.friction_of(*o)) {
                list.add_mesh(&cone, mark_pose(c), style.cone, opacity, LIT);
            }
        }
    }
    if see_through && target < snapshot.objects.len() {
        let opacity = style.target_opacity_when_pressed.clamp(0.0, 1.0);
        add_object(&mut list, target, style.target, opacity);
    }
    list
}

/// A contact's frame: origin at its point, z along its normal (into the object).
fn mark_pose(c: &HandContact) -> Pose {
    Pose::from_parts(c.point, Rotation::from_rotation_arc(Vector::Z, c.normal))
}

/// The contact point's ball, centred on the origin.
fn contact_ball() -> Mesh {
    let n = MARK_SEGMENTS / 2;
    let profile: Vec<(f32, f32)> = (0..=n)
        .map(|k| {
            let a = std::f32::consts::PI * k as f32 / n as f32;
            if k == 0 || k == n {
                (0.0, -a.cos() * CONTACT_RADIUS)
            } else {
                (a.sin() * CONTACT_RADIUS, -a.cos() * CONTACT_RADIUS)
            }
        })
        .collect();
    TriangleMesh::lathe(&profile, MARK_SEGMENTS).into()
}

/// The normal's arrow along +z from the origin: a thin shaft and a cone-shaped head.
fn normal_arrow() -> Mesh {
    let (shaft, head, head_len) = (0.0008, 0.0022, 0.008);
    TriangleMesh::lathe(
        &[
            (0.0, 0.0),
            (shaft, 0.0),
            (shaft, NORMAL_LENGTH - head_len),
            (head, NORMAL_LENGTH - head_len),
            (0.0, NORMAL_LENGTH),
        ],
        MARK_SEGMENTS,
    )
    .into()
}

/// The friction cone of coefficient `mu`: apex at the origin, opening along +z with the
/// half-angle atan(mu), [`CONE_HEIGHT`] tall, closed by its base. `None` for mu = 0 (a line).
pub fn friction_cone(mu: f32) -> Option<Mesh> {
    let r = CONE_HEIGHT * mu;
    (r.is_finite() && r > 1e-5)
        .then(|| TriangleMesh::lathe(&[(0.0, 0.0), (r, CONE_HEIGHT), (0.0, CONE_HEIGHT)], 2 * MARK_SEGMENTS).into())
}

/// Every taxel as a quad on its pad, coloured by its reading on the viridis map.
fn add_taxels(list: &mut DrawList, snapshot: &Snapshot, pads: &Pads) {
    let max = if pads.max_kpa > 0.0 { pads.max_kpa } else { 1.0 };
    for (pad, model) in pads.layout.pads.iter().zip(&pads.hand.pads) {
        let Some(body) = snapshot.hand.get(pad.body) else {
            continue;
        };
        let x_wp = body.pose * pad.x_bp;
        let (u, v, n) = (
            x_wp.transform_vector(Vector::X),
            x_wp.transform_vector(Vector::Y),
            x_wp.transform_vector(Vector::Z),
        );
        // Taxels are drawn a little smaller than their cells so that the grid reads.
        let half_w = model.taxel_size[1] * 0.5 * 0.88;
        for (i, t) in pad.taxels.iter().enumerate() {
            let value = pads.values.get(pad.address + i).copied().unwrap_or(0.0);
            let len = model.row_sizes.get(t.row).copied().unwrap_or(model.taxel_size[0]);
            let c = x_wp.transform_point(t.center) + n * TAXEL_LIFT;
            // Mostly unlit so the colour reads true against the map; a little shading keeps the
            // pad's orientation visible.
            let material = [0.25, 0.0, TAXEL_PULL, 0.0];
            list.add_quad(c, u * (len * 0.5 * 0.88), v * half_w, viridis(value / max), material);
        }
    }
}

/// Lab-frame centre of each taxel with its reading, pad by pad.
fn taxel_centers<'a>(snapshot: &'a Snapshot, pads: &'a Pads) -> impl Iterator<Item = (Vector, f32)> + 'a {
    pads.layout.pads.iter().flat_map(move |pad| {
        let x_wp = snapshot.hand.get(pad.body).map(|b| b.pose * pad.x_bp);
        pad.taxels.iter().enumerate().filter_map(move |(i, t)| {
            let v = pads.values.get(pad.address + i).copied().unwrap_or(0.0);
            x_wp.map(|x| (x.transform_point(t.center), v))
        })
    })
}

/// What the camera presets frame, from the bounds of the hand and the target object (the
/// support is left out: it is large), and where the loaded taxels are. A snapshot without a
/// hand frames the origin.
pub fn focus(snapshot: &Snapshot, target: usize, pads: Option<&Pads>) -> Focus {
    let bounds = |bodies: &mut dyn Iterator<Item = &crate::sim::world::SnapshotPart>| {
        let mut lo = Vector::splat(f32::MAX);
        let mut hi = Vector::splat(f32::MIN);
        for part in bodies {
            let aabb = part.shape.compute_aabb(&part.pose);
            if aabb.mins.is_finite() && aabb.maxs.is_finite() {
                lo = lo.min(aabb.mins);
                hi = hi.max(aabb.maxs);
            }
        }
        (lo.x <= hi.x).then_some((lo, hi))
    };
    let hand = bounds(&mut snapshot.hand.iter().flat_map(|b| b.parts.iter()));
    let both = bounds(
        &mut snapshot
            .hand
            .iter()
            .chain(snapshot.objects.get(target))
            .flat_map(|b| b.parts.iter()),
    );
    let sphere = |b: Option<(Vector, Vector)>| match b {
        Some((lo, hi)) => ((lo + hi) * 0.5, ((hi - lo) * 0.5).length()),
        None => (Vector::ZERO, 0.2),
    };
    let (center, radius) = sphere(both);
    let (hand_center, hand_radius) = sphere(hand);
    let (mut sum, mut weight) = (Vector::ZERO, 0.0);
    if let Some(pads) = pads {
        for (p, v) in taxel_centers(snapshot, pads) {
            if v > 0.0 && v.is_finite() {
                sum += p * v;
                weight += v;
            }
        }
    }
    Focus {
        center,
        radius,
        hand_center,
        hand_radius,
        pressed_center: if weight > 0.0 { sum / weight } else { hand_center },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_visual_that_cannot_be_drawn_is_drawn_by_its_collision_shapes_with_a_warning() {
        let urdf = r#"<?xml version="1.0"?>
<robot name="t">
  <link name="palm">
    <visual><geometry><mesh filename="meshes/absent_palm.stl"/></geometry></visual>
    <collision><geometry><box size="0.1 0.1 0.02"/></geometry></collision>
  </link>
  <link name="finger">
    <visual><geometry><box size="0.02 0.02 0.08"/></geometry></visual>
    <collision><geometry><box size="0.02 0.02 0.08"/></geometry></collision>
  </link>
  <joint name="j" type="revolute"><parent link="palm"/><child link="finger"/>
    <origin xyz="0 0 0.05"/><axis xyz="1 0 0"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint>
</robot>"#;
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("t.urdf");
        let kin = crate::model::urdf::Kinematics::parse(urdf, &file, None, &Default::default()).unwrap();
        let look_bodies = kin.bodies();
        let palm = &look_bodies[0];
        assert_eq!(palm.visuals.len(), 1);
        let hand = crate::model::builtin::builtin_hand("barrett").unwrap();
        // The Barrett draws whole: no warnings.
        assert!(HandLook::visual(&hand).unwrap().warnings.is_empty());
        // A hand whose palm visual is missing: one warning naming it, the palm drawn by its box.
        let mut broken = hand.clone();
        broken.bodies[0].visuals = palm.visuals.clone();
        broken.bodies[0].visuals[0].link = broken.bodies[0].colliders[0].link;
        let look = HandLook::visual(&broken).unwrap();
        assert_eq!(look.warnings.len(), 1, "{:?}", look.warnings);
        assert!(look.warnings[0].contains("absent_palm.stl"), "{}", look.warnings[0]);
        assert_eq!(
            look.bodies[0].len(),
            broken.bodies[0].colliders.len(),
            "the palm's collision shapes stand in for its visual"
        );
    }

    #[test]
    fn a_box_keeps_sharp_edges_and_a_cylinder_is_smooth() {
        let mut list = DrawList::new();
        let cube = Mesh::of_shape(&SharedShape::cuboid(0.5, 0.5, 0.5));
        list.add_mesh(&cube, Pose::IDENTITY, [1.0; 3], 1.0, [1.0, 0.0, 0.0, 0.0]);
        assert_eq!(list.triangles(), 12);
        // Every normal of a box is one of its six face normals.
        for v in &list.vertices {
            let n = Vector::from(v.normal);
            assert!(n.abs().max_element() > 0.999, "{n:?}");
        }
        let mut list = DrawList::new();
        let cyl = Mesh::of_shape(&SharedShape::cylinder(0.5, 0.1));
        list.add_mesh(&cyl, Pose::IDENTITY, [1.0; 3], 1.0, [1.0, 0.0, 0.0, 0.0]);
        // Side normals are radial (y is the cylinder's axis in parry): some are neither axis-aligned nor vertical.
        assert!(list.vertices.iter().any(|v| {
            let n = Vector::from(v.normal);
            n.y.abs() < 1e-3 && n.x.abs() > 0.2 && n.z.abs() > 0.2
        }));
    }

    /// One ball object, no hand, an empty support.
    fn one_ball() -> Snapshot {
        use crate::sim::world::{SnapshotBody, SnapshotPart};
        let body = |name: &str, parts| SnapshotBody {
            name: name.into(),
            pose: Pose::IDENTITY,
            parts,
        };
        Snapshot {
            hand: Vec::new(),
            objects: vec![body(
                "ball",
                vec![SnapshotPart {
                    pose: Pose::IDENTITY,
                    shape: SharedShape::ball(0.05),
                }],
            )],
            support: body("support", Vec::new()),
        }
    }

    #[test]
    fn a_friction_cone_opens_into_the_object_with_half_angle_atan_mu() {
        let snapshot = one_ball();
        let style = Style::default();
        // A contact on the ball's side, pushing toward its centre.
        let (point, normal, mu) = (Vector::new(0.05, 0.0, 0.0), -Vector::X, 0.6f32);
        let contacts = [HandContact {
            body: 3,
            object: 0,
            point,
            normal,
            force: 2.0,
            depth: 0.0,
        }];
        let marks = Contacts {
            contacts: &contacts,
            friction: &[mu],
        };
        let layers = Layers {
            contacts: Some(&marks),
            ..Default::default()
        };
        let list = build(&snapshot, 0, &layers, &style);
        let plain = build(&snapshot, 0, &Layers::default(), &style);
        assert!(list.triangles() > plain.triangles());
        let colour = |rgb: [f32; 3], a: f32| {
            let l = linear(rgb);
            [l[0], l[1], l[2], a]
        };
        let (_, translucent) = list.ranges();
        let cone: Vec<Vector> = list.indices[translucent.start as usize..translucent.end as usize]
            .iter()
            .map(|&i| list.vertices[i as usize])
            .filter(|v| v.color == colour(style.cone, style.cone_opacity))
            .map(|v| Vector::from(v.position))
            .collect();
        assert!(!cone.is_empty(), "no friction cone drawn");
        let mut widest = 0.0f32;
        for v in &cone {
            let d = *v - point;
            let along = d.dot(normal);
            let across = (d - normal * along).length();
            // Inside the cone, on the object's side of the contact.
            assert!(along > -1e-6 && along <= CONE_HEIGHT + 1e-6, "{along}");
            assert!(across <= along * mu + 1e-5, "{across} outside the cone at {along}");
            widest = widest.max(across / along.max(1e-9));
        }
        assert!(
            (widest.atan() - mu.atan()).abs() < 1e-3,
            "half-angle {} vs {}",
            widest.atan(),
            mu.atan()
        );
        // The point's ball is centred on the contact, the normal's arrow runs into the object.
        let of = |rgb| {
            list.vertices
                .iter()
                .filter(|v| v.color == colour(rgb, 1.0))
                .map(|v| Vector::from(v.position))
                .collect::<Vec<_>>()
        };
        let ball = of(style.contact);
        let centre = ball.iter().copied().sum::<Vector>() / ball.len() as f32;
        assert!((centre - point).length() < 1e-4, "{centre:?}");
        let arrow = of(style.normal);
        let reach = arrow.iter().map(|v| (*v - point).dot(normal)).fold(f32::MIN, f32::max);
        assert!((reach - NORMAL_LENGTH).abs() < 1e-5, "{reach}");
        // With the contacts drawn the target is see-through, as when its pads are pressed.
        assert!(plain.ranges().1.is_empty() && !translucent.is_empty());
    }

    #[test]
    fn an_object_with_a_surface_is_drawn_from_it() {
        let snapshot = one_ball();
        let style = Style::default();
        let surface = TriangleMesh::lathe(&[(0.0, 0.0), (0.05, 0.0), (0.05, 0.1), (0.0, 0.1)], 7);
        let looks = ObjectLooks {
            objects: vec![Some(surface.clone().into())],
        };
        let layers = Layers {
            objects: Some(&looks),
            ..Default::default()
        };
        let list = build(&snapshot, 0, &layers, &style);
        assert_eq!(list.triangles(), surface.triangles.len());
        let pieces = build(&snapshot, 0, &Layers::default(), &style);
        assert_eq!(
            pieces.triangles(),
            Mesh::of_shape(&SharedShape::ball(0.05)).triangles.len()
        );
    }
}
