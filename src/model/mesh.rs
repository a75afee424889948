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

/// Load every mesh in a STL, OBJ or COLLADA file, merged, scaled.
///
/// The format comes from the extension in any case (`.stl`, `.STL`, `.Stl`, ...); a file
/// with another extension is recognised by its content when it can be.
pub fn load_mesh(path: &Path, scale: Vector) -> Result<TriangleMesh> {
    let loader = mesh_loader::Loader::default().merge_meshes(true);
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let loaded = match ext.as_str() {
        "stl" => loader.load_stl(path),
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
    let mut out = TriangleMesh::default();
    for mesh in scene.meshes {
        let offset = out.vertices.len() as u32;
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
