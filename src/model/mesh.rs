//! Mesh files (STL, OBJ, COLLADA): finding them from URDF URIs and turning them into shapes.

use std::path::{Path, PathBuf};

use parry3d::query::PointQuery;
use parry3d::shape::SharedShape;
use rapier3d::math::Vector;

use crate::error::{Error, Result};

/// A triangle mesh in the units of its file times its scale.
#[derive(Clone, Debug, Default)]
pub struct TriangleMesh {
    /// Vertex positions.
    pub vertices: Vec<Vector>,
    /// Triangles as indices into `vertices`.
    pub triangles: Vec<[u32; 3]>,
}

/// Where `package://` and relative mesh URIs are looked up.
#[derive(Clone, Debug, Default)]
pub struct SearchPath {
    /// Folders that hold packages (each `package://NAME/...` tries `DIR/NAME/...`), or that are
    /// a package themselves (tried when the folder's own name is `NAME`).
    pub package_dirs: Vec<PathBuf>,
}

impl SearchPath {
    /// Resolve a mesh URI written in `file` (a URDF) to an existing path.
    ///
    /// `element` names the URDF element for the error message.
    pub fn resolve(&self, uri: &str, file: &Path, element: &str) -> Result<PathBuf> {
        let base = file.parent().unwrap_or(Path::new("."));
        let mut tried = Vec::new();
        if let Some(rest) = uri.strip_prefix("package://") {
            let (package, inner) = rest.split_once('/').unwrap_or((rest, ""));
            let mut candidates = Vec::new();
            for dir in &self.package_dirs {
                candidates.push(dir.join(package).join(inner));
                if dir.file_name().is_some_and(|n| n == package) {
                    candidates.push(dir.join(inner));
                }
            }
            // The URDF usually lives inside its package: walk up from it.
            let mut up = Some(base);
            while let Some(dir) = up {
                if dir.file_name().is_some_and(|n| n == package) {
                    candidates.push(dir.join(inner));
                }
                candidates.push(dir.join(package).join(inner));
                up = dir.parent();
            }
            for c in candidates {
                if c.is_file() {
                    return Ok(c);
                }
                tried.push(c);
            }
        } else if let Some(rest) = uri.strip_prefix("file://") {
            // `file:///abs`, `file://localhost/abs`, percent-encoded; tolerate `file://rel`.
            let rest = match rest.strip_prefix("localhost") {
                Some(path) if path.starts_with('/') => path,
                _ => rest,
            };
            let mut candidates = vec![rest.to_string()];
            let decoded = percent_decode(rest);
            if decoded != rest {
                candidates.push(decoded);
            }
            for plain in candidates {
                let p = Path::new(&plain);
                let c = if p.is_absolute() { p.to_path_buf() } else { base.join(p) };
                if c.is_file() {
                    return Ok(c);
                }
                tried.push(c);
            }
        } else {
            let p = Path::new(uri);
            let c = if p.is_absolute() { p.to_path_buf() } else { base.join(p) };
            if c.is_file() {
                return Ok(c);
            }
            tried.push(c);
        }
        let shown: Vec<String> = tried.iter().take(4).map(|p| p.display().to_string()).collect();
        Err(Error::invalid(
            file,
            element,
            format!(
                "mesh file '{uri}' not found (tried {}{}); add its package folder with --package-path",
                shown.join(", "),
                if tried.len() > 4 { ", ..." } else { "" }
            ),
        ))
    }
}

/// `%XX` escapes of a URI path decoded (a space is `%20`); invalid escapes are kept as written.
fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = |c: u8| (c as char).to_digit(16);
        if b[i] == b'%'
            && i + 2 < b.len()
            && let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2]))
        {
            out.push((h * 16 + l) as u8);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).unwrap_or_else(|_| s.to_string())
}

/// What a COLLADA file's `<asset><unit meter="..."/>` asks and which geometries `mesh-loader`
/// already scaled by it: the loader applies the unit only through the transform of the visual
/// scene that `<scene>` instances, so a geometry no node of that scene instances (a file with a
/// geometry library and no scene, say) comes back in the file's own units.
struct ColladaUnit {
    meter: f32,
    scaled: std::collections::HashSet<String>,
}

/// The first child element of `node` named `name`.
fn child<'a, 'input>(node: roxmltree::Node<'a, 'input>, name: &str) -> Option<roxmltree::Node<'a, 'input>> {
    node.children().find(|c| c.is_element() && c.tag_name().name() == name)
}

/// The unit of a COLLADA file (`None` when it is a metre or the file is not COLLADA XML).
fn collada_unit(path: &Path) -> Result<Option<ColladaUnit>> {
    let Ok(bytes) = std::fs::read(path) else {
        return Ok(None);
    };
    let Ok(text) = std::str::from_utf8(&bytes) else {
        return Ok(None);
    };
    let Ok(doc) = roxmltree::Document::parse(text.trim_start_matches('\u{feff}')) else {
        return Ok(None);
    };
    let root = doc.root_element();
    if root.tag_name().name() != "COLLADA" {
        return Ok(None);
    }
    let Some(unit) = child(root, "asset").and_then(|a| child(a, "unit")) else {
        return Ok(None);
    };
    let Some(text) = unit.attribute("meter") else {
        return Ok(None);
    };
    let meter: f32 = match text.trim().replace(',', ".").parse() {
        Ok(m) if f32::is_finite(m) && m > 0.0 => m,
        _ => {
            return Err(Error::invalid(
                path,
                "COLLADA <unit meter>",
                format!("'{text}' is not a positive number of metres"),
            ));
        }
    };
    if meter == 1.0 {
        return Ok(None);
    }
    let url = |node: roxmltree::Node<'_, '_>| node.attribute("url").map(|u| u.trim_start_matches('#').to_string());
    let scene_id = child(root, "scene")
        .and_then(|s| child(s, "instance_visual_scene"))
        .and_then(url);
    let scene = scene_id.and_then(|id| {
        child(root, "library_visual_scenes")?
            .children()
            .find(|v| v.is_element() && v.tag_name().name() == "visual_scene" && v.attribute("id") == Some(&id))
    });
    let scaled = scene
        .map(|s| {
            s.descendants()
                .filter(|n| n.is_element() && n.tag_name().name() == "instance_geometry")
                .filter_map(url)
                .collect()
        })
        .unwrap_or_default();
    Ok(Some(ColladaUnit { meter, scaled }))
}

/// A binary STL is 84 + 50 n bytes, n the triangle count at bytes 80..84; its 80-byte header
/// is free text, and some exporters begin it with "solid", which readers take for ASCII ("expected
/// facet normal"). A file of exactly that size is binary whatever its header says: the header's
/// first bytes are blanked so the reader reads it as binary. Anything else is left as it is.
fn as_binary_stl(mut bytes: Vec<u8>) -> Vec<u8> {
    if bytes.len() >= 84 {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        if n.checked_mul(50).and_then(|b| b.checked_add(84)) == Some(bytes.len()) && bytes.starts_with(b"solid") {
            bytes[..5].fill(0);
        }
    }
    bytes
}

/// Load every mesh in a STL, OBJ or COLLADA file, merged, scaled (a COLLADA file's
/// `<unit meter>` included).
///
/// The format comes from the extension in any case (`.stl`, `.STL`, `.Stl`, ...); a file
/// with another extension is recognised by its content when it can be.
pub fn load_mesh(path: &Path, scale: Vector) -> Result<TriangleMesh> {
    // Not merged by the loader: a COLLADA mesh's name says whether its unit is applied yet.
    let loader = mesh_loader::Loader::default();
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let loaded = match ext.as_str() {
        "stl" => match std::fs::read(path) {
            Ok(bytes) => loader.load_stl_from_slice(&as_binary_stl(bytes), path),
            Err(e) => Err(e),
        },
        "obj" => loader.load_obj(path),
        "dae" => loader.load_collada(path),
        _ => loader.load(path),
    };
    let scene = loaded.map_err(|e| {
        let message = if e.kind() == std::io::ErrorKind::Unsupported {
            let shown = if ext.is_empty() {
                "no extension".to_string()
            } else {
                format!("extension '.{ext}'")
            };
            format!("unknown mesh format ({shown}): GraspLab reads STL, OBJ or COLLADA (.dae) files")
        } else {
            format!("cannot read mesh: {e}")
        };
        Error::invalid(path, "mesh", message)
    })?;
    let unit = match ext.as_str() {
        "stl" | "obj" => None,
        _ => collada_unit(path)?,
    };
    let mut out = TriangleMesh::default();
    for mesh in scene.meshes {
        let offset = out.vertices.len() as u32;
        let scale = match &unit {
            Some(u) if !u.scaled.contains(&mesh.name) => scale * u.meter,
            _ => scale,
        };
        for v in &mesh.vertices {
            let p = Vector::new(v[0], v[1], v[2]) * scale;
            if !p.is_finite() {
                return Err(Error::invalid(path, "mesh vertex", "vertex is NaN or infinite"));
            }
            out.vertices.push(p);
        }
        for f in &mesh.faces {
            out.triangles.push([f[0] + offset, f[1] + offset, f[2] + offset]);
        }
    }
    if out.vertices.len() < 4 || out.triangles.is_empty() {
        return Err(Error::invalid(
            path,
            "mesh",
            format!(
                "mesh has {} vertices and {} triangles; a solid needs at least 4 and 1",
                out.vertices.len(),
                out.triangles.len()
            ),
        ));
    }
    Ok(out)
}

impl TriangleMesh {
    /// The convex hull as one shape (what hand links use: fast and robust contacts).
    pub fn convex_hull(&self, path: &Path) -> Result<SharedShape> {
        SharedShape::convex_hull(&self.vertices)
            .ok_or_else(|| Error::invalid(path, "mesh", "mesh is flat or degenerate: no convex hull"))
    }

    /// Convex pieces of a possibly non-convex mesh (V-HACD), as a compound shape.
    pub fn convex_decomposition(&self) -> SharedShape {
        SharedShape::convex_decomposition(&self.vertices, &self.triangles)
    }

    /// True when the mesh is (nearly) its own convex hull: every vertex lies on the hull surface.
    pub fn is_convex(&self, tolerance: f32) -> bool {
        let Some(hull) = SharedShape::convex_hull(&self.vertices) else {
            return false;
        };
        let Some(poly) = hull.as_convex_polyhedron() else {
            return false;
        };
        // A non-convex mesh has vertices strictly inside its hull, away from its boundary.
        self.vertices.iter().all(|v| {
            let proj = poly.project_local_point(*v, false);
            (proj.point - *v).length() <= tolerance
        })
    }
}

/// One ring of a swept surface ([`TriangleMesh::sweep`]): the points `center + radius (cos a u +
/// sin a w)`; a radius of 0 is a single pole point.
#[derive(Clone, Copy, Debug)]
pub struct Ring {
    /// Centre.
    pub center: Vector,
    /// Radius (0: a pole).
    pub radius: f32,
    /// First unit vector of the ring's plane.
    pub u: Vector,
    /// Second unit vector of the ring's plane.
    pub w: Vector,
}

impl Ring {
    /// A horizontal ring about the z axis at height `z`: what a solid of revolution is made of.
    pub fn about_z(radius: f32, z: f32) -> Ring {
        Ring {
            center: Vector::new(0.0, 0.0, z),
            radius,
            u: Vector::X,
            w: Vector::Y,
        }
    }
}

impl TriangleMesh {
    /// The surface through `rings`, `segments` points a ring, consecutive rings joined by a band
    /// of triangles (a fan where one is a pole). Wound counter-clockwise seen from the side
    /// `w x t = u` points to, `t` the direction from one ring to the next: outward for
    /// [`TriangleMesh::lathe`] profiles and for tubes whose rings have `w = t x u`. Closed
    /// when the first and last rings are poles.
    pub fn sweep(rings: &[Ring], segments: usize) -> TriangleMesh {
        let segments = segments.max(3);
        let mut m = TriangleMesh::default();
        let mut starts = Vec::with_capacity(rings.len());
        for r in rings {
            starts.push(m.vertices.len() as u32);
            if r.radius == 0.0 {
                m.vertices.push(r.center);
                continue;
            }
            m.vertices.extend((0..segments).map(|k| {
                let a = std::f32::consts::TAU * k as f32 / segments as f32;
                r.center + (r.u * a.cos() + r.w * a.sin()) * r.radius
            }));
        }
        let n = segments as u32;
        for i in 0..rings.len().saturating_sub(1) {
            let (s0, s1) = (starts[i], starts[i + 1]);
            let (pole0, pole1) = (rings[i].radius == 0.0, rings[i + 1].radius == 0.0);
            for j in 0..n {
                let k = (j + 1) % n;
                // a, b: this ring at angles j, j + 1; d, c: the next ring at j, j + 1.
                let (a, b) = if pole0 { (s0, s0) } else { (s0 + j, s0 + k) };
                let (d, c) = if pole1 { (s1, s1) } else { (s1 + j, s1 + k) };
                if !pole0 {
                    m.triangles.push([a, b, c]);
                }
                if !pole1 {
                    m.triangles.push([a, c, d]);
                }
            }
        }
        m
    }

    /// A solid of revolution about the z axis: `profile` is (radius, z) from the axis at the
    /// bottom, up the outside and back to the axis at the top (a radius of 0 ends it at the
    /// axis); closed, wound outward.
    pub fn lathe(profile: &[(f32, f32)], segments: usize) -> TriangleMesh {
        let rings: Vec<Ring> = profile.iter().map(|&(r, z)| Ring::about_z(r, z)).collect();
        TriangleMesh::sweep(&rings, segments)
    }

    /// A tube of `radius` along `path` with a half-sphere on each end (a swept sphere, as a
    /// chain of capsules is): closed, wound outward. `up` is any direction not along the path.
    pub fn tube(path: &[Vector], radius: f32, up: Vector, segments: usize) -> TriangleMesh {
        let n = path.len();
        if n < 2 {
            return TriangleMesh::default();
        }
        let tangent = |i: usize| (path[(i + 1).min(n - 1)] - path[i.saturating_sub(1)]).normalize_or(Vector::X);
        let ring = |center: Vector, t: Vector, r: f32| {
            let u = (up - t * up.dot(t)).normalize_or(t.any_orthonormal_vector());
            Ring {
                center,
                radius: r,
                u,
                w: t.cross(u),
            }
        };
        let cap = segments.div_ceil(4).max(2);
        let mut rings = Vec::with_capacity(n + 2 * cap + 2);
        let (t0, t1) = (tangent(0), tangent(n - 1));
        for k in 0..cap {
            let phi = std::f32::consts::FRAC_PI_2 * k as f32 / cap as f32;
            let r = if k == 0 { 0.0 } else { radius * phi.sin() };
            rings.push(ring(path[0] - t0 * radius * phi.cos(), t0, r));
        }
        rings.extend((0..n).map(|i| ring(path[i], tangent(i), radius)));
        for k in (0..cap).rev() {
            let phi = std::f32::consts::FRAC_PI_2 * k as f32 / cap as f32;
            let r = if k == 0 { 0.0 } else { radius * phi.sin() };
            rings.push(ring(path[n - 1] + t1 * radius * phi.cos(), t1, r));
        }
        TriangleMesh::sweep(&rings, segments)
    }

    /// Add `other`'s triangles to this mesh.
    pub fn append(&mut self, other: &TriangleMesh) {
        let base = self.vertices.len() as u32;
        self.vertices.extend_from_slice(&other.vertices);
        self.triangles
            .extend(other.triangles.iter().map(|t| t.map(|i| i + base)));
    }

    /// Enclosed volume (divergence theorem): positive for a closed mesh wound outward, negative
    /// for one wound inward.
    pub fn signed_volume(&self) -> f32 {
        self.triangles
            .iter()
            .map(|&[a, b, c]| {
                let (a, b, c) = (
                    self.vertices[a as usize],
                    self.vertices[b as usize],
                    self.vertices[c as usize],
                );
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }

    /// True when every edge is shared by exactly two triangles, once in each direction (a
    /// closed, consistently wound surface).
    pub fn is_closed(&self) -> bool {
        let mut edges = std::collections::HashMap::new();
        for t in &self.triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                *edges.entry((a, b)).or_insert(0i32) += 1;
            }
        }
        edges
            .iter()
            .all(|(&(a, b), &n)| n == 1 && edges.get(&(b, a)) == Some(&1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A binary STL of a tetrahedron with `header` as its 80-byte header.
    fn binary_tetrahedron(header: &[u8]) -> Vec<u8> {
        let v = [[0.0f32, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.1]];
        let faces = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
        let mut out = vec![b' '; 80];
        out[..header.len()].copy_from_slice(header);
        out.extend_from_slice(&(faces.len() as u32).to_le_bytes());
        for f in faces {
            out.extend_from_slice(&[0u8; 12]); // normal: readers recompute it
            for i in f {
                for c in v[i] {
                    out.extend_from_slice(&c.to_le_bytes());
                }
            }
            out.extend_from_slice(&[0, 0]);
        }
        out
    }

    #[test]
    fn stl_is_read_as_it_comes_binary_whatever_its_header_and_ascii_with_any_whitespace() {
        let dir = tempfile::tempdir().unwrap();
        // As some exporters write it (the TriFinger's meshes): "solid", a name and a line break,
        // which makes a reader expect "facet normal" next.
        for header in [
            &b"solid finger_tip\n"[..],
            b"solid exported by a CAD tool",
            b"binary stl",
        ] {
            let path = dir.path().join("part.stl");
            std::fs::write(&path, binary_tetrahedron(header)).unwrap();
            let m =
                load_mesh(&path, Vector::ONE).unwrap_or_else(|e| panic!("{:?}: {e}", String::from_utf8_lossy(header)));
            assert_eq!((m.vertices.len() >= 4, m.triangles.len()), (true, 4));
        }
        // ASCII with tabs, runs of spaces and CRLF line ends reads too.
        let facet = |n: &str, a: &str, b: &str, c: &str| {
            format!(
                "\tfacet   normal {n}\r\n\t\touter loop\r\n\t\t\tvertex\t{a}\r\n  vertex  {b}\r\n vertex {c}\r\n\t\tendloop\r\n\tendfacet\r\n"
            )
        };
        let (o, x, y, z) = ("0 0 0", "0.1 0 0", "0 0.1 0", "0 0 0.1");
        let text = format!(
            "solid t\r\n{}{}{}{}endsolid t\r\n",
            facet("0 0 -1", o, y, x),
            facet("0 -1 0", o, x, z),
            facet("-1 0 0", o, z, y),
            facet("1 1 1", x, y, z)
        );
        let path = dir.path().join("spaced.stl");
        std::fs::write(&path, text).unwrap();
        assert_eq!(load_mesh(&path, Vector::ONE).unwrap().triangles.len(), 4);
        // An ASCII STL is still read as ASCII.
        let ascii = "solid t\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n   vertex 0 1 0\n  endloop\n endfacet\nendsolid t\n";
        let path = dir.path().join("ascii.stl");
        std::fs::write(&path, ascii).unwrap();
        let scene = mesh_loader::Loader::default()
            .load_stl_from_slice(&as_binary_stl(ascii.as_bytes().to_vec()), &path)
            .unwrap();
        assert_eq!(scene.meshes[0].faces.len(), 1);
    }

    #[test]
    fn a_lathed_cylinder_is_closed_outward_and_holds_its_volume() {
        let (r, h, n) = (0.03f32, 0.1f32, 48);
        let m = TriangleMesh::lathe(&[(0.0, 0.0), (r, 0.0), (r, h), (0.0, h)], n);
        assert!(m.is_closed());
        // The inscribed polygon's area times the height.
        let polygon = n as f32 / 2.0 * r * r * (std::f32::consts::TAU / n as f32).sin();
        let v = m.signed_volume();
        assert!((v - polygon * h).abs() < 1e-3 * v, "{v} vs {}", polygon * h);
        // Every triangle faces away from the axis or along it, never inward.
        for &[a, b, c] in &m.triangles {
            let (a, b, c) = (m.vertices[a as usize], m.vertices[b as usize], m.vertices[c as usize]);
            let centre = (a + b + c) / 3.0;
            let out = Vector::new(centre.x, centre.y, 0.0) + Vector::Z * (centre.z - h / 2.0);
            assert!((b - a).cross(c - a).dot(out) > 0.0);
        }
    }

    #[test]
    fn a_tube_is_a_closed_swept_sphere() {
        let (r, len) = (0.01f32, 0.2f32);
        let path: Vec<Vector> = (0..=10).map(|i| Vector::new(len * i as f32 / 10.0, 0.0, 0.0)).collect();
        let m = TriangleMesh::tube(&path, r, Vector::Z, 64);
        assert!(m.is_closed());
        let expected = std::f32::consts::PI * r * r * len + 4.0 / 3.0 * std::f32::consts::PI * r.powi(3);
        let v = m.signed_volume();
        assert!(v > 0.0 && (v - expected).abs() < 0.02 * expected, "{v} vs {expected}");
        // The caps reach one radius past the ends.
        let (lo, hi) = m
            .vertices
            .iter()
            .fold((f32::MAX, f32::MIN), |(lo, hi), p| (lo.min(p.x), hi.max(p.x)));
        assert!((lo + r).abs() < 1e-6 && (hi - len - r).abs() < 1e-6, "{lo} {hi}");
    }
}
