//! URDF to [`HandModel`]: parse with urdf-rs, check the tree, merge fixed joints, resolve the
//! hand profile against it.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use parry3d::mass_properties::MassProperties;
use parry3d::shape::SharedShape;
use rapier3d::math::{Matrix, Pose, Rotation, Vector};

use super::geometry::{all_finite, frame_from_z_x, pose_from_xyz_rpy, vec3};
use super::hand::*;
use super::mesh::{SearchPath, TriangleMesh, load_mesh};
use super::profile::ProfileFile;
use crate::error::{Error, Result};

/// How to load a URDF.
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// Load only the sub-tree under this link (overrides the profile's `root_link`).
    pub root_link: Option<String>,
    /// Where `package://` URIs are resolved.
    pub search: SearchPath,
}

/// Mass given to a moving body that has no `<inertial>` at all (kg); URDFs often omit it on
/// small frames, and a massless moving body cannot be simulated.
const DEFAULT_LINK_MASS: f32 = 0.01;

/// Load a hand from a URDF file and its profile.
pub fn load_hand(urdf: &Path, profile: &ProfileFile, profile_file: &Path, opts: &LoadOptions) -> Result<HandModel> {
    let text =
        std::fs::read_to_string(urdf).map_err(|e| Error::invalid(urdf, "robot", format!("cannot read URDF: {e}")))?;
    load_hand_from_str(&text, urdf, profile, profile_file, opts)
}

/// Load a hand from URDF text; `urdf` names the file in errors and anchors relative mesh URIs.
pub fn load_hand_from_str(
    text: &str,
    urdf: &Path,
    profile: &ProfileFile,
    profile_file: &Path,
    opts: &LoadOptions,
) -> Result<HandModel> {
    let root = opts.root_link.clone().or_else(|| profile.root_link.clone());
    let kin = Kinematics::parse(text, urdf, root.as_deref(), &opts.search)?;
    kin.into_hand(profile, profile_file, urdf)
}

/// The checked kinematic tree of a URDF, before the profile is applied.
pub struct Kinematics {
    robot_name: String,
    links: Vec<LinkInfo>,
    bodies: Vec<BodyModel>,
    joints: Vec<JointModel>,
    fixed_joints: Vec<String>,
    warnings: Vec<String>,
}

/// URDF text with a declaration added to `<robot>` for every namespace prefix used but never
/// declared (published URDFs carry `drake:` or `xacro:` elements without one; ROS tools ignore
/// them, XML parsers reject them).
fn declare_namespaces(text: &str) -> String {
    let mut prefixes: Vec<&str> = Vec::new();
    for (i, _) in text.match_indices('<') {
        let rest = &text[i + 1..];
        let rest = rest.strip_prefix('/').unwrap_or(rest);
        let name_end = rest
            .find(|c: char| c.is_whitespace() || c == '>' || c == '/')
            .unwrap_or(rest.len());
        if let Some((prefix, _)) = rest[..name_end].split_once(':')
            && !prefix.is_empty()
            && prefix
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
            && prefix != "xml"
            && prefix != "xmlns"
            && !prefixes.contains(&prefix)
            && !text.contains(&format!("xmlns:{prefix}="))
        {
            prefixes.push(prefix);
        }
    }
    let Some(at) = text.find("<robot") else {
        return text.to_string();
    };
    if prefixes.is_empty() {
        return text.to_string();
    }
    let decls: String = prefixes
        .iter()
        .map(|p| format!(" xmlns:{p}=\"urn:grasplab:undeclared:{p}\""))
        .collect();
    let insert = at + "<robot".len();
    format!("{}{}{}", &text[..insert], decls, &text[insert..])
}

/// The command that expands the xacro file `file` into a URDF beside it.
fn xacro_command(file: &Path) -> String {
    let name = file
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let out = match name.strip_suffix(".xacro") {
        Some(base) if base.ends_with(".urdf") => base.to_string(),
        Some(base) => format!("{base}.urdf"),
        None => match name.strip_suffix(".urdf") {
            Some(base) => format!("{base}.expanded.urdf"),
            None => format!("{name}.urdf"),
        },
    };
    format!("xacro {} > {}", file.display(), file.with_file_name(out).display())
}

/// An error when the document is an unexpanded xacro file: it uses xacro's elements
/// (`<xacro:macro>`, `<xacro:include>`, ...) or `${...}` / `$(...)` substitutions, which only
/// the `xacro` tool can evaluate. (A bare `xmlns:xacro` declaration, which xacro leaves in its
/// output, is fine.)
fn xacro_error(doc: &roxmltree::Document, file: &Path) -> Option<Error> {
    const DIRECTIVES: [&str; 10] = [
        "macro",
        "include",
        "property",
        "arg",
        "if",
        "unless",
        "insert_block",
        "call",
        "element",
        "attribute",
    ];
    let line = |n: roxmltree::Node| doc.text_pos_at(n.range().start).row;
    let owner = |n: roxmltree::Node| {
        n.ancestors()
            .find(|a| a.has_tag_name("link") || a.has_tag_name("joint"))
            .map(|a| format!("{} '{}' ", a.tag_name().name(), a.attribute("name").unwrap_or("?")))
            .unwrap_or_default()
    };
    let fail = |element: String, what: String| {
        Some(Error::invalid(
            file,
            element,
            format!(
                "this is a xacro file, not a URDF ({what}): run `{}` first (xacro comes with ROS, or without it from `pip install xacro`)",
                xacro_command(file)
            ),
        ))
    };
    for node in doc.descendants() {
        if node.is_element() {
            let tag = node.tag_name();
            let in_xacro = tag.namespace().is_some_and(|ns| ns.contains("xacro"));
            if in_xacro && DIRECTIVES.contains(&tag.name()) {
                let el = format!("<xacro:{}> (line {})", tag.name(), line(node));
                return fail(el, format!("it uses <xacro:{}>", tag.name()));
            }
            for attr in node.attributes() {
                if attr.value().contains("${") || attr.value().contains("$(") {
                    let el = format!("{}<{}> (line {})", owner(node), tag.name(), line(node));
                    let what = format!("attribute {}=\"{}\" is a xacro expression", attr.name(), attr.value());
                    return fail(el, what);
                }
            }
        } else if node.is_text() && node.text().is_some_and(|t| t.contains("${")) {
            let parent = node.parent().unwrap_or(node);
            let el = format!("{}<{}> (line {})", owner(node), parent.tag_name().name(), line(node));
            let what = format!("text \"{}\" is a xacro expression", node.text().unwrap_or("").trim());
            return fail(el, what);
        }
    }
    None
}

/// What roxmltree tells that urdf-rs does not: which links declare `<inertial>`.
fn links_with_inertial(doc: &roxmltree::Document) -> Vec<String> {
    doc.root_element()
        .children()
        .filter(|n| n.has_tag_name("link"))
        .filter(|n| n.children().any(|c| c.has_tag_name("inertial")))
        .filter_map(|n| n.attribute("name").map(str::to_string))
        .collect()
}

/// A readable cause for a document urdf-rs rejected: the element and attribute at fault.
fn diagnose(doc: &roxmltree::Document, file: &Path, parse_error: String) -> Error {
    let known = [
        "revolute",
        "continuous",
        "prismatic",
        "fixed",
        "floating",
        "planar",
        "spherical",
    ];
    for joint in doc.root_element().children().filter(|n| n.has_tag_name("joint")) {
        let name = joint.attribute("name").unwrap_or("?");
        let el = format!("joint '{name}' (line {})", doc.text_pos_at(joint.range().start).row);
        match joint.attribute("type") {
            None => return Error::invalid(file, el, "missing attribute 'type'"),
            Some(t) if !known.contains(&t) => {
                return Error::invalid(
                    file,
                    el,
                    format!("unknown joint type '{t}' (expected one of {})", known.join(", ")),
                );
            }
            _ => {}
        }
        for tag in ["parent", "child"] {
            match joint.children().find(|c| c.has_tag_name(tag)) {
                None => return Error::invalid(file, el, format!("missing <{tag}>")),
                Some(c) if c.attribute("link").is_none() => {
                    return Error::invalid(file, el, format!("<{tag}> has no 'link' attribute"));
                }
                _ => {}
            }
        }
    }
    for node in doc.descendants().filter(|n| n.is_element()) {
        for attr in node.attributes() {
            let numeric = matches!(
                attr.name(),
                "xyz"
                    | "rpy"
                    | "size"
                    | "radius"
                    | "length"
                    | "value"
                    | "lower"
                    | "upper"
                    | "effort"
                    | "velocity"
                    | "multiplier"
                    | "offset"
                    | "scale"
            ) || attr.name().starts_with('i') && attr.name().len() == 3;
            if numeric && attr.value().split_whitespace().any(|w| w.parse::<f64>().is_err()) {
                let owner = node
                    .ancestors()
                    .find(|a| a.has_tag_name("link") || a.has_tag_name("joint"))
                    .map(|a| format!("{} '{}' ", a.tag_name().name(), a.attribute("name").unwrap_or("?")))
                    .unwrap_or_default();
                return Error::invalid(
                    file,
                    format!(
                        "{owner}<{}> (line {})",
                        node.tag_name().name(),
                        doc.text_pos_at(node.range().start).row
                    ),
                    format!("attribute {}=\"{}\" is not a number list", attr.name(), attr.value()),
                );
            }
        }
    }
    Error::invalid(file, "robot", format!("invalid URDF: {parse_error}"))
}

fn check_pose(p: &urdf_rs::Pose, file: &Path, el: &str) -> Result<Pose> {
    if !all_finite(&p.xyz.0) || !all_finite(&p.rpy.0) {
        return Err(Error::invalid(file, el, "<origin> has a NaN or infinite number"));
    }
    Ok(pose_from_xyz_rpy(p.xyz.0, p.rpy.0))
}

/// Mass properties of one link from its `<inertial>`, checked; `None` for a massless link
/// (mass 0 and an all-zero inertia, the way URDFs mark frames), which is like no `<inertial>`.
/// Principal moments that break the triangle inequality (no rigid body has them, yet published
/// URDFs do: the Allegro hand's) are replaced by their mean about every axis, with a warning, as
/// MuJoCo's `balanceinertia` does.
fn link_inertia(link: &urdf_rs::Link, file: &Path, warnings: &mut Vec<String>) -> Result<Option<MassProperties>> {
    let el = format!("link '{}' <inertial>", link.name);
    let i = &link.inertial;
    let m = i.mass.value;
    let t = &i.inertia;
    let nums = [m, t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz];
    if !all_finite(&nums) {
        return Err(Error::invalid(file, el, "mass or inertia is NaN or infinite"));
    }
    if m == 0.0 {
        if nums.iter().all(|v| *v == 0.0) {
            return Ok(None);
        }
        return Err(Error::invalid(
            file,
            el,
            "mass must be positive, got 0 with a non-zero inertia (a massless link has mass 0 and \
             an all-zero inertia, or no <inertial>)",
        ));
    }
    if m < 0.0 {
        return Err(Error::invalid(file, el, format!("mass must be positive, got {m}")));
    }
    let inertia = Matrix::from_cols_array(&[
        t.ixx as f32,
        t.ixy as f32,
        t.ixz as f32,
        t.ixy as f32,
        t.iyy as f32,
        t.iyz as f32,
        t.ixz as f32,
        t.iyz as f32,
        t.izz as f32,
    ]);
    let eig = rapier3d::math::SymmetricEigen3::new(inertia).eigenvalues;
    let (a, b, c) = (eig.x, eig.y, eig.z);
    let scale = a.abs().max(b.abs()).max(c.abs());
    let tol = 1e-4 * scale;
    if scale <= 0.0 || a <= 0.0 || b <= 0.0 || c <= 0.0 {
        return Err(Error::invalid(
            file,
            el,
            format!("inertia must be positive definite (principal moments {a:.3e}, {b:.3e}, {c:.3e})"),
        ));
    }
    let mut inertia = inertia;
    if a + b + tol < c || a + c + tol < b || b + c + tol < a {
        let mean = (a + b + c) / 3.0;
        warnings.push(format!(
            "{}: {el}: principal moments {a:.3e}, {b:.3e}, {c:.3e} break the triangle inequality (no rigid body has them); using {mean:.3e} about every axis, their mean",
            file.display()
        ));
        inertia = Matrix::from_diagonal(Vector::splat(mean));
    }
    let origin = check_pose(&i.origin, file, &el)?;
    // Inertia given in the inertial frame; express it in the link frame.
    let r = Matrix::from_quat(origin.rotation);
    let inertia_link = r * inertia * r.transpose();
    Ok(Some(MassProperties::with_inertia_matrix(
        origin.translation,
        m as f32,
        inertia_link,
    )))
}

/// The shape of one `<collision>`, with URDF's z-axis cylinders turned onto parry's y axis.
fn collision_shape(
    geometry: &urdf_rs::Geometry,
    file: &Path,
    el: &str,
    search: &SearchPath,
    cache: &mut HashMap<(PathBuf, [u32; 3]), SharedShape>,
) -> Result<(SharedShape, Pose)> {
    let positive = |vals: &[f64], what: &str| -> Result<()> {
        if vals.iter().all(|v| v.is_finite() && *v > 0.0) {
            Ok(())
        } else {
            Err(Error::invalid(file, el, format!("{what} must be positive and finite")))
        }
    };
    let z_up = Pose::from_rotation(Rotation::from_rotation_x(std::f32::consts::FRAC_PI_2));
    Ok(match geometry {
        urdf_rs::Geometry::Box { size } => {
            positive(&size.0, "<box> size")?;
            let h = vec3(size.0) * 0.5;
            (SharedShape::cuboid(h.x, h.y, h.z), Pose::IDENTITY)
        }
        urdf_rs::Geometry::Sphere { radius } => {
            positive(&[*radius], "<sphere> radius")?;
            (SharedShape::ball(*radius as f32), Pose::IDENTITY)
        }
        urdf_rs::Geometry::Cylinder { radius, length } => {
            positive(&[*radius, *length], "<cylinder> radius and length")?;
            (SharedShape::cylinder(*length as f32 / 2.0, *radius as f32), z_up)
        }
        urdf_rs::Geometry::Capsule { radius, length } => {
            positive(&[*radius, *length], "<capsule> radius and length")?;
            (
                SharedShape::capsule_z(*length as f32 / 2.0, *radius as f32),
                Pose::IDENTITY,
            )
        }
        urdf_rs::Geometry::Mesh { filename, scale } => {
            let s = scale.as_ref().map(|s| s.0).unwrap_or([1.0; 3]);
            if !all_finite(&s) || s.contains(&0.0) {
                return Err(Error::invalid(file, el, "<mesh> scale must be finite and non-zero"));
            }
            let path = search.resolve(filename, file, el)?;
            let key = (path.clone(), s.map(|v| (v as f32).to_bits()));
            if let Some(shape) = cache.get(&key) {
                return Ok((shape.clone(), Pose::IDENTITY));
            }
            // Name the URDF element as well as the mesh file when the mesh is at fault.
            let in_urdf = |e: Error| match e {
                Error::Invalid { message, .. } => {
                    Error::invalid(file, el, format!("mesh {}: {message}", path.display()))
                }
                other => other,
            };
            let mesh = load_mesh(&path, vec3(s)).map_err(in_urdf)?;
            let shape = mesh.convex_hull(&path).map_err(in_urdf)?;
            cache.insert(key, shape.clone());
            (shape, Pose::IDENTITY)
        }
    })
}

fn missing(e: Error) -> VisualGeometry {
    match e {
        Error::Invalid { file, element, message } => VisualGeometry::Missing { file, element, message },
        other => VisualGeometry::Missing {
            file: PathBuf::new(),
            element: String::new(),
            message: other.to_string(),
        },
    }
}

/// A `<visual>`'s pose in its link and what it draws. Mesh files are resolved, not read.
fn visual_geometry(v: &urdf_rs::Visual, file: &Path, el: &str, search: &SearchPath) -> (Pose, VisualGeometry) {
    let origin = match check_pose(&v.origin, file, el) {
        Ok(o) => o,
        Err(e) => return (Pose::IDENTITY, missing(e)),
    };
    match &v.geometry {
        urdf_rs::Geometry::Mesh { filename, scale } => {
            let s = scale.as_ref().map(|s| s.0).unwrap_or([1.0; 3]);
            if !all_finite(&s) || s.contains(&0.0) {
                let e = Error::invalid(file, el, "<mesh> scale must be finite and non-zero");
                return (origin, missing(e));
            }
            match search.resolve(filename, file, el) {
                Ok(path) => (
                    origin,
                    VisualGeometry::Mesh {
                        path,
                        uri: filename.clone(),
                        scale: vec3(s),
                        urdf: file.to_path_buf(),
                        element: el.to_string(),
                    },
                ),
                Err(e) => (origin, missing(e)),
            }
        }
        // Primitives are built as collision shapes are (no file is read for them).
        other => match collision_shape(other, file, el, search, &mut HashMap::new()) {
            Ok((shape, local)) => (origin * local, VisualGeometry::Shape(shape)),
            Err(e) => (origin, missing(e)),
        },
    }
}

/// A `<visual>`'s colour: its material's `<color>`, or that of the robot-level material it names.
fn visual_color(v: &urdf_rs::Visual, materials: &[urdf_rs::Material]) -> Option<[f32; 4]> {
    let m = v.material.as_ref()?;
    let c = m.color.as_ref().or_else(|| {
        materials
            .iter()
            .find(|r| r.name == m.name)
            .and_then(|r| r.color.as_ref())
    })?;
    let rgba = c.rgba.0.map(|x| x as f32);
    rgba.iter()
        .all(|x| x.is_finite())
        .then(|| rgba.map(|x| x.clamp(0.0, 1.0)))
}

/// Read a visual mesh; an error names the URDF, the element and the URI as well as the mesh.
pub fn load_visual_mesh(path: &Path, uri: &str, scale: Vector, urdf: &Path, element: &str) -> Result<TriangleMesh> {
    load_mesh(path, scale).map_err(|e| match e {
        Error::Invalid { message, .. } => {
            Error::invalid(urdf, element, format!("mesh '{uri}' ({}): {message}", path.display()))
        }
        other => other,
    })
}

/// Why `v` cannot be drawn (a missing or unreadable mesh, naming the file, link, element and
/// URI); `None` when it can. Mesh files are read here.
pub fn visual_error(v: &VisualModel) -> Option<Error> {
    match &v.geometry {
        VisualGeometry::Missing { file, element, message } => {
            Some(Error::invalid(file, element.clone(), message.clone()))
        }
        VisualGeometry::Mesh {
            path,
            uri,
            scale,
            urdf,
            element,
        } => load_visual_mesh(path, uri, *scale, urdf, element).err(),
        VisualGeometry::Shape(_) => None,
    }
}

/// Every `<visual>` of `bodies` that cannot be drawn, and every visual mesh that cannot be read,
/// as an error naming the file, link, element and URI (the first one found).
pub fn check_visuals(bodies: &[BodyModel]) -> Result<()> {
    match bodies.iter().flat_map(|b| &b.visuals).find_map(visual_error) {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// Every `<visual>` of `bodies` that cannot be drawn or whose mesh cannot be read, each as the
/// error's message (naming the file, link, element and URI): what `check-urdf` warns of, and what
/// a renderer draws by the link's collision shapes instead.
pub fn visual_problems(bodies: &[BodyModel]) -> Vec<String> {
    bodies
        .iter()
        .flat_map(|b| &b.visuals)
        .filter_map(visual_error)
        .map(|e| e.to_string())
        .collect()
}

impl Kinematics {
    /// Every `<visual>` that cannot be drawn, and every visual mesh that cannot be read, as an
    /// error naming the file, link, element and URI (the first one; loading a hand only warns,
    /// since headless runs draw nothing).
    pub fn check_visuals(&self) -> Result<()> {
        check_visuals(&self.bodies)
    }

    /// Every `<visual>` that cannot be drawn, each in words ([`visual_problems`]).
    pub fn visual_problems(&self) -> Vec<String> {
        visual_problems(&self.bodies)
    }

    /// Parse and check a URDF; keep only the sub-tree under `root_link` when given.
    pub fn parse(text: &str, file: &Path, root_link: Option<&str>, search: &SearchPath) -> Result<Self> {
        // roxmltree is stricter than urdf-rs (it rejects undeclared namespace prefixes such as
        // `drake:` that some published URDFs carry), so it only explains failures and tells
        // which links declare `<inertial>`; urdf-rs decides what parses.
        let declared = declare_namespaces(text);
        let text = declared.as_str();
        let doc = roxmltree::Document::parse(text);
        if let Ok(doc) = &doc
            && !doc.root_element().has_tag_name("robot")
        {
            return Err(Error::invalid(
                file,
                format!("<{}>", doc.root_element().tag_name().name()),
                "the root element must be <robot>",
            ));
        }
        if let Ok(doc) = &doc
            && let Some(e) = xacro_error(doc, file)
        {
            return Err(e);
        }
        // urdf-rs's XML layer (RustyXML) panics on some malformed documents (an element named
        // `<xmlns:a>`, found by fuzzing): such a panic is the malformed-XML error.
        let read = std::panic::catch_unwind(|| urdf_rs::read_from_string(text)).unwrap_or_else(|_| {
            Err(urdf_rs::UrdfError::from(
                "the XML cannot be read (urdf-rs failed on it)",
            ))
        });
        let robot = read.map_err(|e| match &doc {
            Ok(doc) => diagnose(doc, file, e.to_string()),
            Err(xml) => Error::invalid(file, "XML", format!("malformed XML: {xml}")),
        })?;
        let with_inertial: Vec<String> = match &doc {
            Ok(doc) => links_with_inertial(doc),
            // Without a document, a link whose mass and inertia are all zero (urdf-rs's default)
            // counts as having no <inertial>; anything else is checked.
            Err(_) => robot
                .links
                .iter()
                .filter(|l| {
                    let (m, t) = (l.inertial.mass.value, &l.inertial.inertia);
                    [m, t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz].iter().any(|v| *v != 0.0)
                })
                .map(|l| l.name.clone())
                .collect(),
        };

        // Names must be unique, and every joint must name existing links.
        let mut link_index = HashMap::new();
        for (i, l) in robot.links.iter().enumerate() {
            if link_index.insert(l.name.as_str(), i).is_some() {
                return Err(Error::invalid(file, format!("link '{}'", l.name), "defined twice"));
            }
        }
        let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
        let mut joint_names = HashMap::new();
        for (ji, j) in robot.joints.iter().enumerate() {
            let el = format!("joint '{}'", j.name);
            if joint_names.insert(j.name.as_str(), ji).is_some() {
                return Err(Error::invalid(file, el, "defined twice"));
            }
            let &p = link_index
                .get(j.parent.link.as_str())
                .ok_or_else(|| Error::invalid(file, &el, format!("parent link '{}' does not exist", j.parent.link)))?;
            let &c = link_index
                .get(j.child.link.as_str())
                .ok_or_else(|| Error::invalid(file, &el, format!("child link '{}' does not exist", j.child.link)))?;
            if p == c {
                return Err(Error::invalid(file, el, "parent and child are the same link"));
            }
            if let Some(other) = parent_joint[c] {
                return Err(Error::invalid(
                    file,
                    el,
                    format!(
                        "link '{}' already has parent joint '{}'",
                        j.child.link, robot.joints[other].name
                    ),
                ));
            }
            parent_joint[c] = Some(ji);
        }
        // A cycle leaves links whose ancestry never reaches a root.
        for start in 0..robot.links.len() {
            let mut at = start;
            let mut steps = 0;
            while let Some(ji) = parent_joint[at] {
                at = link_index[robot.joints[ji].parent.link.as_str()];
                steps += 1;
                if steps > robot.links.len() {
                    return Err(Error::invalid(
                        file,
                        format!("joint '{}'", robot.joints[ji].name),
                        "the joints form a cycle: a link is its own ancestor",
                    ));
                }
            }
        }
        let root = match root_link {
            Some(name) => *link_index.get(name).ok_or_else(|| {
                Error::invalid(file, format!("link '{name}'"), "root link does not exist in the URDF")
            })?,
            None => {
                let roots: Vec<usize> = (0..robot.links.len()).filter(|&i| parent_joint[i].is_none()).collect();
                match roots.as_slice() {
                    [r] => *r,
                    [] => return Err(Error::invalid(file, "robot", "no links")),
                    many => {
                        let names: Vec<&str> = many.iter().map(|&i| robot.links[i].name.as_str()).collect();
                        return Err(Error::invalid(
                            file,
                            "robot",
                            format!("several root links ({}): the links are not one tree", names.join(", ")),
                        ));
                    }
                }
            }
        };

        // Walk the sub-tree breadth first so parents come before children.
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
        for (ji, j) in robot.joints.iter().enumerate() {
            children[link_index[j.parent.link.as_str()]].push(ji);
        }
        let mut kin = Kinematics {
            robot_name: robot.name.clone(),
            links: Vec::new(),
            bodies: Vec::new(),
            joints: Vec::new(),
            fixed_joints: Vec::new(),
            warnings: Vec::new(),
        };
        let mut link_slot: HashMap<usize, usize> = HashMap::new(); // urdf link -> kin.links index
        let mut urdf_joint_to_model: HashMap<usize, usize> = HashMap::new();
        let mut body_mass: Vec<MassProperties> = Vec::new();
        let mut cache = HashMap::new();
        let mut queue = std::collections::VecDeque::from([(root, None::<usize>)]);
        while let Some((li, via)) = queue.pop_front() {
            let link = &robot.links[li];
            // Where this link lives: a new body for the root and movable joints, else its parent's body.
            let (body, x_bl) = match via {
                None => (
                    Self::new_body(&mut kin, &mut body_mass, &link.name, None),
                    Pose::IDENTITY,
                ),
                Some(ji) => {
                    let j = &robot.joints[ji];
                    let el = format!("joint '{}'", j.name);
                    let origin = check_pose(&j.origin, file, &el)?;
                    let parent = &kin.links[link_slot[&link_index[j.parent.link.as_str()]]];
                    let (pb, x_bp) = (parent.body, parent.x_bl);
                    match &j.joint_type {
                        urdf_rs::JointType::Fixed => {
                            kin.fixed_joints.push(j.name.clone());
                            (pb, x_bp * origin)
                        }
                        urdf_rs::JointType::Revolute
                        | urdf_rs::JointType::Continuous
                        | urdf_rs::JointType::Prismatic => {
                            let model = Self::joint_model(j, file, pb, x_bp * origin)?;
                            // Published URDFs write 0 where they give no limit; the actuators'
                            // torque and speed come from the hand profile, never from these.
                            let unset: Vec<&str> = [("effort", j.limit.effort), ("velocity", j.limit.velocity)]
                                .into_iter()
                                .filter(|&(_, v)| v <= 0.0)
                                .map(|(name, _)| name)
                                .collect();
                            if !unset.is_empty() {
                                kin.warnings.push(format!(
                                    "joint '{}' <limit> {} 0: taken as not given (the hand profile's torque and speed drive it)",
                                    j.name,
                                    unset.join(" and ")
                                ));
                            }
                            let jm = kin.joints.len();
                            urdf_joint_to_model.insert(ji, jm);
                            let b = Self::new_body(&mut kin, &mut body_mass, &link.name, Some(jm));
                            kin.joints.push(JointModel { child_body: b, ..model });
                            (b, Pose::IDENTITY)
                        }
                        other => {
                            return Err(Error::invalid(
                                file,
                                el,
                                format!(
                                    "joint type {other:?} is not supported in a hand (use revolute, continuous, prismatic or fixed)"
                                ),
                            ));
                        }
                    }
                }
            };
            let mut mass = 0.0;
            if with_inertial.iter().any(|n| n == &link.name)
                && let Some(mp) = link_inertia(link, file, &mut kin.warnings)?
            {
                mass = mp.mass();
                body_mass[body] += mp.transform_by(&x_bl);
            }
            let slot = kin.links.len();
            link_slot.insert(li, slot);
            kin.links.push(LinkInfo {
                name: link.name.clone(),
                body,
                x_bl,
                mass,
            });
            for (ci, c) in link.collision.iter().enumerate() {
                let el = format!(
                    "link '{}' <collision>{}",
                    link.name,
                    c.name
                        .as_ref()
                        .map(|n| format!(" '{n}'"))
                        .unwrap_or_else(|| format!(" #{ci}"))
                );
                let origin = check_pose(&c.origin, file, &el)?;
                let (shape, local) = collision_shape(&c.geometry, file, &el, search, &mut cache)?;
                kin.bodies[body].colliders.push(ColliderModel {
                    link: slot,
                    x_bc: x_bl * origin * local,
                    shape,
                });
            }
            for (vi, v) in link.visual.iter().enumerate() {
                let el = format!(
                    "link '{}' <visual>{}",
                    link.name,
                    v.name
                        .as_ref()
                        .map(|n| format!(" '{n}'"))
                        .unwrap_or_else(|| format!(" #{vi}"))
                );
                let (x_lv, geometry) = visual_geometry(v, file, &el, search);
                let rgba = visual_color(v, &robot.materials);
                kin.bodies[body].visuals.push(VisualModel {
                    link: slot,
                    x_bv: x_bl * x_lv,
                    geometry,
                    rgba,
                });
            }
            for &ji in &children[li] {
                queue.push_back((link_index[robot.joints[ji].child.link.as_str()], Some(ji)));
            }
        }
        // Visuals only draw: one that cannot is no reason to stop a headless run, but it is said
        // once here, and check-urdf and renderers report each one.
        let missing: Vec<String> = kin
            .bodies
            .iter()
            .flat_map(|b| &b.visuals)
            .filter_map(|v| match &v.geometry {
                VisualGeometry::Missing { element, message, .. } => Some(format!("{element}: {message}")),
                _ => None,
            })
            .collect();
        if let Some(first) = missing.first() {
            kin.warnings.push(format!(
                "{} <visual> element(s) cannot be drawn and are skipped (headless runs draw nothing); first: {first}",
                missing.len()
            ));
        }

        // Mimic joints: resolve each follower to its ultimate leader.
        for (ji, j) in robot.joints.iter().enumerate() {
            let (Some(&follower), Some(m)) = (urdf_joint_to_model.get(&ji), &j.mimic) else {
                continue;
            };
            let el = format!("joint '{}' <mimic>", j.name);
            let (mut mult, mut off) = (m.multiplier.unwrap_or(1.0), m.offset.unwrap_or(0.0));
            if !mult.is_finite() || !off.is_finite() {
                return Err(Error::invalid(file, el, "multiplier or offset is NaN or infinite"));
            }
            let mut leader_name = m.joint.clone();
            let mut hops = 0;
            let leader = loop {
                let &lj = joint_names.get(leader_name.as_str()).ok_or_else(|| {
                    Error::invalid(file, &el, format!("mimics joint '{leader_name}', which does not exist"))
                })?;
                let Some(&lm) = urdf_joint_to_model.get(&lj) else {
                    return Err(Error::invalid(
                        file,
                        &el,
                        format!("mimics joint '{leader_name}', which is fixed or outside the loaded sub-tree"),
                    ));
                };
                match &robot.joints[lj].mimic {
                    Some(next) => {
                        // q = mult (m2 q_l + o2) + off
                        let (m2, o2) = (next.multiplier.unwrap_or(1.0), next.offset.unwrap_or(0.0));
                        off += mult * o2;
                        mult *= m2;
                        leader_name = next.joint.clone();
                        hops += 1;
                        if hops > robot.joints.len() {
                            return Err(Error::invalid(file, el, "mimic joints form a cycle"));
                        }
                    }
                    None => break lm,
                }
            };
            if leader == follower {
                return Err(Error::invalid(file, el, "a joint cannot mimic itself"));
            }
            kin.joints[follower].mimic = Some(Mimic {
                leader,
                multiplier: mult as f32,
                offset: off as f32,
            });
        }

        // Bodies without any mass get a small default so they can move.
        for (b, mp) in body_mass.into_iter().enumerate() {
            let mp = if mp.mass() > 0.0 {
                mp
            } else {
                kin.warnings.push(format!(
                    "body '{}' has no <inertial>: given {DEFAULT_LINK_MASS} kg",
                    kin.bodies[b].name
                ));
                let r = 0.01f32;
                let i = 0.4 * DEFAULT_LINK_MASS * r * r;
                MassProperties::new(Vector::ZERO, DEFAULT_LINK_MASS, Vector::splat(i))
            };
            kin.bodies[b].mass_properties = mp;
        }
        kin.set_rest_positions();
        Ok(kin)
    }

    /// Name of the robot element.
    pub fn robot_name(&self) -> &str {
        &self.robot_name
    }
    /// Links of the loaded sub-tree.
    pub fn links(&self) -> &[LinkInfo] {
        &self.links
    }
    /// Movable joints.
    pub fn joints(&self) -> &[JointModel] {
        &self.joints
    }
    /// Rigid bodies after merging fixed joints.
    pub fn bodies(&self) -> &[BodyModel] {
        &self.bodies
    }
    /// Fixed joints merged away.
    pub fn fixed_joints(&self) -> &[String] {
        &self.fixed_joints
    }
    /// Warnings raised while loading.
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    fn new_body(kin: &mut Kinematics, masses: &mut Vec<MassProperties>, name: &str, joint: Option<usize>) -> usize {
        kin.bodies.push(BodyModel {
            name: name.to_string(),
            parent_joint: joint,
            mass_properties: MassProperties::default(),
            colliders: Vec::new(),
            visuals: Vec::new(),
        });
        masses.push(MassProperties::default());
        kin.bodies.len() - 1
    }

    fn joint_model(j: &urdf_rs::Joint, file: &Path, parent_body: usize, x_pj: Pose) -> Result<JointModel> {
        let el = format!("joint '{}'", j.name);
        if !all_finite(&j.axis.xyz.0) {
            return Err(Error::invalid(file, el, "<axis> has a NaN or infinite number"));
        }
        let axis = vec3(j.axis.xyz.0);
        if axis.length() < 1e-6 {
            return Err(Error::invalid(file, el, "<axis> is zero"));
        }
        let kind = match j.joint_type {
            urdf_rs::JointType::Revolute => JointKind::Revolute,
            urdf_rs::JointType::Continuous => JointKind::Continuous,
            _ => JointKind::Prismatic,
        };
        let l = &j.limit;
        if !all_finite(&[l.lower, l.upper, l.effort, l.velocity]) {
            return Err(Error::invalid(file, el, "<limit> has a NaN or infinite number"));
        }
        let limits = match kind {
            JointKind::Continuous => None,
            _ => {
                if l.lower > l.upper {
                    return Err(Error::invalid(
                        file,
                        el,
                        format!("<limit> lower {} is above upper {}", l.lower, l.upper),
                    ));
                }
                Some([l.lower as f32, l.upper as f32])
            }
        };
        Ok(JointModel {
            name: j.name.clone(),
            kind,
            parent_body,
            child_body: usize::MAX,
            x_pj,
            axis: axis.normalize(),
            limits,
            effort: l.effort as f32,
            mimic: None,
            rest: 0.0,
        })
    }

    /// The open hand: each leader at 0 clamped into its limits, each follower where its mimic puts it.
    fn set_rest_positions(&mut self) {
        for j in &mut self.joints {
            j.rest = match j.limits {
                Some([lo, hi]) => 0f32.clamp(lo, hi),
                None => 0.0,
            };
        }
        for i in 0..self.joints.len() {
            if let Some(m) = self.joints[i].mimic {
                self.joints[i].rest = m.follow(self.joints[m.leader].rest);
            }
        }
    }

    /// Apply a profile: resolve actuator, pad and palm names.
    pub fn into_hand(self, profile: &ProfileFile, profile_file: &Path, urdf: &Path) -> Result<HandModel> {
        let pf = profile_file;
        let link_named = |name: &str, what: &str| -> Result<usize> {
            self.links.iter().position(|l| l.name == name).ok_or_else(|| {
                Error::invalid(
                    pf,
                    what.to_string(),
                    format!(
                        "link '{name}' does not exist in {} (or is outside the loaded sub-tree)",
                        urdf.display()
                    ),
                )
            })
        };
        let palm_link = match &profile.palm_link {
            Some(n) => link_named(n, "palm_link")?,
            None => 0,
        };
        let palm_body = self.links[palm_link].body;
        if palm_body != 0 {
            return Err(Error::invalid(
                pf,
                "palm_link",
                "the palm must be the root link or fixed to it",
            ));
        }
        // Palm frame: z along the approach, x along the roll axis made perpendicular.
        let rot = frame_from_z_x(vec3(profile.approach), vec3(profile.roll_axis))
            .ok_or_else(|| Error::invalid(pf, "approach/roll_axis", "must be non-zero and not parallel"))?;
        let x_lp = Pose::from_parts(vec3(profile.palm_center), rot);
        let x_b_palm = self.links[palm_link].x_bl * x_lp;

        let mut actuators = Vec::new();
        for a in &profile.actuators {
            let el = format!("actuator '{}'", a.name);
            let mut joints = Vec::new();
            for (k, name) in a.joints.iter().enumerate() {
                let ji = self.joints.iter().position(|j| &j.name == name).ok_or_else(|| {
                    Error::invalid(
                        pf,
                        &el,
                        format!("joint '{name}' does not exist or is not movable in {}", urdf.display()),
                    )
                })?;
                if self.joints[ji].mimic.is_some() {
                    return Err(Error::invalid(
                        pf,
                        &el,
                        format!("joint '{name}' is a mimic follower; drive its leader"),
                    ));
                }
                if actuators
                    .iter()
                    .any(|x: &Actuator| x.joints.iter().any(|(j, _)| *j == ji))
                {
                    return Err(Error::invalid(
                        pf,
                        &el,
                        format!("joint '{name}' is already driven by another actuator"),
                    ));
                }
                joints.push((ji, a.ratios.get(k).copied().unwrap_or(1.0) as f32));
            }
            let first = &self.joints[joints[0].0];
            let range = a
                .preshape_range
                .map(|r| [r[0] as f32, r[1] as f32])
                .or(first.limits)
                .unwrap_or([-std::f32::consts::PI, std::f32::consts::PI]);
            actuators.push(Actuator {
                name: a.name.clone(),
                joints,
                role: a.role,
                torque: a.torque as f32,
                speed: a.speed as f32,
                preshape: a.preshape.map(|v| v as f32).unwrap_or(first.rest),
                preshape_range: range,
            });
        }
        let mut pads = Vec::new();
        for p in &profile.pads {
            let link = link_named(&p.link, &format!("pad '{}'", p.name))?;
            if !all_finite(&p.xyz) || !all_finite(&p.rpy) {
                return Err(Error::invalid(
                    pf,
                    format!("pad '{}'", p.name),
                    "xyz or rpy is NaN or infinite",
                ));
            }
            let info = &self.links[link];
            let x_lp = match (p.normal, p.row_axis) {
                (None, None) => pose_from_xyz_rpy(p.xyz, p.rpy),
                (Some(n), Some(r)) => {
                    let el = format!("pad '{}'", p.name);
                    let rot = frame_from_z_x(vec3(n), vec3(r)).ok_or_else(|| {
                        Error::invalid(pf, el, "normal and row_axis must be non-zero and not parallel")
                    })?;
                    Pose::from_parts(vec3(p.xyz), rot)
                }
                _ => {
                    return Err(Error::invalid(
                        pf,
                        format!("pad '{}'", p.name),
                        "give both normal and row_axis, or rpy",
                    ));
                }
            };
            pads.push(PadModel {
                name: p.name.clone(),
                link,
                body: info.body,
                x_bp: info.x_bl * x_lp,
                rows: p.rows,
                cols: p.cols,
                row_cells: if p.row_cells.is_empty() {
                    vec![p.cols; p.rows]
                } else {
                    p.row_cells.clone()
                },
                taxel_size: [p.taxel_size[0] as f32, p.taxel_size[1] as f32],
                pitch: [p.pitch[0] as f32, p.pitch[1] as f32],
                row_sizes: if p.row_sizes.is_empty() {
                    vec![p.taxel_size[0] as f32; p.rows]
                } else {
                    p.row_sizes.iter().map(|&v| v as f32).collect()
                },
            });
        }
        let selected_dofs = profile
            .selected_dofs
            .iter()
            .map(|n| actuators.iter().position(|a: &Actuator| &a.name == n).unwrap_or(0))
            .collect();
        let name = profile.name.clone().unwrap_or(self.robot_name.clone());
        Ok(HandModel {
            name,
            description: profile.description.clone(),
            links: self.links,
            bodies: self.bodies,
            joints: self.joints,
            fixed_joints: self.fixed_joints,
            actuators,
            pads,
            selected_dofs,
            palm_body,
            x_b_palm,
            skin: profile.skin.clone(),
            warnings: self.warnings,
        })
    }
}
