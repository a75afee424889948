//! Contacts from a JSON file:
//! `{"center": [x,y,z], "max_radius": r, "friction": mu, "contacts": [{"position": [x,y,z],
//! "normal": [x,y,z]}, ...]}`, normals pointing into the object (normalised here, zero rejected),
//! `friction` optional, each contact optionally with `"force": f` (normal force, newtons). Other
//! keys are ignored. A file may also hold a JSON array of such grasps (a batch); errors then name
//! the grasp as `[i].field`.

use std::path::Path;

use serde::Deserialize;
use serde_json::Value;

use super::{Contact, ContactModel, DEFAULT_FRICTION, Grasp, QualityConfig, QualityResult, evaluate};
use crate::error::{Error, Result};

/// A grasp object as written. Required fields are optional here so that a missing one gets its
/// own message; other keys are ignored.
#[derive(Deserialize)]
struct GraspJson {
    center: Option<[f64; 3]>,
    max_radius: Option<f64>,
    friction: Option<f64>,
    contacts: Option<Vec<ContactJson>>,
}

/// A contact as written.
#[derive(Deserialize)]
struct ContactJson {
    position: Option<[f64; 3]>,
    normal: Option<[f64; 3]>,
    force: Option<f64>,
}

/// Read a grasp from a contacts file (see the module docs); also returns the file's `friction`.
pub fn read_grasp(path: &Path) -> Result<(Grasp, Option<f64>)> {
    parse_grasp(&read_text(path)?, path)
}

fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| Error::invalid(path, "file", format!("cannot read: {e}")))
}

/// Parse a contacts file's text; `path` names it in errors. A batch file (an array) is refused:
/// see [`parse_grasps`].
pub fn parse_grasp(text: &str, path: &Path) -> Result<(Grasp, Option<f64>)> {
    match parse_grasps(text, path)? {
        Grasps::One(g) => Ok(g),
        Grasps::Many(_) => Err(Error::invalid(
            path,
            "top level",
            "expected one grasp object, got an array",
        )),
    }
}

/// One grasp, or a batch of them, with each grasp's `friction`.
#[derive(Clone, Debug)]
pub enum Grasps {
    /// The file holds one grasp object.
    One((Grasp, Option<f64>)),
    /// The file holds an array of grasp objects.
    Many(Vec<(Grasp, Option<f64>)>),
}

/// Parse a contacts file's text holding one grasp object or an array of them; `path` names it in
/// errors.
pub fn parse_grasps(text: &str, path: &Path) -> Result<Grasps> {
    let root: Value = serde_json::from_str(text)
        .map_err(|e| Error::invalid(path, "JSON", format!("line {}, column {}: {e}", e.line(), e.column())))?;
    match &root {
        Value::Array(items) => items
            .iter()
            .enumerate()
            .map(|(i, v)| grasp_of(v, path, &format!("[{i}].")))
            .collect::<Result<Vec<_>>>()
            .map(Grasps::Many),
        Value::Object(_) => grasp_of(&root, path, "").map(Grasps::One),
        _ => Err(Error::invalid(
            path,
            "top level",
            "expected a grasp object or an array of them",
        )),
    }
}

/// One grasp object; `prefix` goes before every field name in errors.
fn grasp_of(root: &Value, path: &Path, prefix: &str) -> Result<(Grasp, Option<f64>)> {
    if !root.is_object() {
        return Err(Error::invalid(
            path,
            prefix.trim_end_matches('.'),
            format!("expected a grasp object, got {root}"),
        ));
    }
    let field = |name: &str| format!("{prefix}{name}");
    let g: GraspJson = serde_path_to_error::deserialize(root).map_err(|e| {
        let at = e.path().to_string();
        Error::invalid(path, field(&at), e.into_inner().to_string())
    })?;
    let missing = |name: &str, what: &str| Error::invalid(path, field(name), format!("missing (expected {what})"));
    let center = g.center.ok_or_else(|| missing("center", "[x, y, z]"))?;
    let max_radius = g.max_radius.ok_or_else(|| missing("max_radius", "a number > 0"))?;
    if max_radius <= 0.0 {
        return Err(Error::invalid(
            path,
            field("max_radius"),
            format!("must be > 0, got {max_radius}"),
        ));
    }
    if let Some(f) = g.friction
        && f < 0.0
    {
        return Err(Error::invalid(
            path,
            field("friction"),
            format!("must be >= 0, got {f}"),
        ));
    }
    let list = g.contacts.ok_or_else(|| missing("contacts", "a list of contacts"))?;
    let mut contacts = Vec::with_capacity(list.len());
    for (i, c) in list.into_iter().enumerate() {
        let name = field(&format!("contacts[{i}]"));
        let position = c
            .position
            .ok_or_else(|| Error::invalid(path, format!("{name}.position"), "missing (expected [x, y, z])"))?;
        let normal = c
            .normal
            .ok_or_else(|| Error::invalid(path, format!("{name}.normal"), "missing (expected [x, y, z])"))?;
        let l = (normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]).sqrt();
        if l.is_nan() || l <= 1e-12 {
            return Err(Error::invalid(
                path,
                format!("{name}.normal"),
                "is zero (normals point into the object)",
            ));
        }
        if let Some(f) = c.force
            && f < 0.0
        {
            return Err(Error::invalid(
                path,
                format!("{name}.force"),
                format!("must be >= 0, got {f}"),
            ));
        }
        contacts.push(Contact {
            position,
            normal: [normal[0] / l, normal[1] / l, normal[2] / l],
            force: c.force,
        });
    }
    Ok((
        Grasp {
            center,
            max_radius,
            contacts,
        },
        g.friction,
    ))
}

/// Evaluate the grasp in a contacts file. `friction` overrides the file's (default
/// [`DEFAULT_FRICTION`] when neither gives one); `soft` uses soft-finger contacts with the default
/// patch. Computes the volume. Errors name the file and the field. A batch file is refused: see
/// [`evaluate_file_batch`].
pub fn evaluate_file(path: &Path, friction: Option<f64>, edges: usize, soft: bool) -> Result<QualityResult> {
    let (grasp, file_friction) = read_grasp(path)?;
    evaluate_one(
        path,
        "",
        &grasp,
        file_friction,
        friction,
        &file_config(edges, soft, true),
    )
}

/// What a contacts file evaluates to: one result, or one per grasp of a batch, in file order.
#[derive(Clone, Debug)]
pub enum Evaluated {
    /// The file held one grasp.
    One(QualityResult),
    /// The file held an array of grasps.
    Many(Vec<QualityResult>),
}

/// [`evaluate_file`] for a file with one grasp or an array of them; the volume only when
/// `volume` asks for it (it needs the full hull, at about scipy's cost).
pub fn evaluate_file_batch(
    path: &Path,
    friction: Option<f64>,
    edges: usize,
    soft: bool,
    volume: bool,
) -> Result<Evaluated> {
    let config = file_config(edges, soft, volume);
    match parse_grasps(&read_text(path)?, path)? {
        Grasps::One((g, f)) => evaluate_one(path, "", &g, f, friction, &config).map(Evaluated::One),
        Grasps::Many(list) => list
            .iter()
            .enumerate()
            .map(|(i, (g, f))| evaluate_one(path, &format!("[{i}]."), g, *f, friction, &config))
            .collect::<Result<Vec<_>>>()
            .map(Evaluated::Many),
    }
}

/// The settings of a file's evaluation but its friction.
fn file_config(edges: usize, soft: bool, volume: bool) -> QualityConfig {
    QualityConfig {
        edges,
        model: if soft {
            ContactModel::soft()
        } else {
            ContactModel::Point
        },
        volume,
        ..QualityConfig::default()
    }
}

fn evaluate_one(
    path: &Path,
    prefix: &str,
    grasp: &Grasp,
    file_friction: Option<f64>,
    friction: Option<f64>,
    config: &QualityConfig,
) -> Result<QualityResult> {
    let friction = match friction {
        Some(f) if !(f.is_finite() && f >= 0.0) => {
            return Err(Error::invalid(
                path,
                "friction",
                format!("the given friction must be >= 0, got {f}"),
            ));
        }
        Some(f) => f,
        None => file_friction.unwrap_or(DEFAULT_FRICTION),
    };
    let config = QualityConfig { friction, ..*config };
    evaluate(grasp, &config).map_err(|e| Error::invalid(path, format!("{prefix}{}", e.field), e.message))
}
