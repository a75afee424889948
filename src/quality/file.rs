//! Contacts from a JSON file:
//! `{"center": [x,y,z], "max_radius": r, "friction": mu, "contacts": [{"position": [x,y,z],
//! "normal": [x,y,z]}, ...]}`, normals pointing into the object (normalised here, zero rejected),
//! `friction` optional, each contact optionally with `"force": f` (normal force, newtons). Other
//! keys are ignored.

use std::path::Path;

use serde_json::Value;

use super::{Contact, ContactModel, DEFAULT_FRICTION, Grasp, QualityConfig, QualityResult, evaluate};
use crate::error::{Error, Result};

fn vec3(file: &Path, field: &str, v: Option<&Value>) -> Result<[f64; 3]> {
    let Some(v) = v else {
        return Err(Error::invalid(file, field, "missing (expected [x, y, z])"));
    };
    let Some(a) = v.as_array() else {
        return Err(Error::invalid(file, field, format!("expected [x, y, z], got {v}")));
    };
    if a.len() != 3 {
        return Err(Error::invalid(
            file,
            field,
            format!("expected 3 numbers, got {}", a.len()),
        ));
    }
    let mut out = [0.0; 3];
    for (k, x) in a.iter().enumerate() {
        match x.as_f64() {
            Some(f) if f.is_finite() => out[k] = f,
            _ => {
                return Err(Error::invalid(
                    file,
                    field,
                    format!("element {k} is not a finite number: {x}"),
                ));
            }
        }
    }
    Ok(out)
}

fn number(file: &Path, field: &str, v: &Value) -> Result<f64> {
    match v.as_f64() {
        Some(f) if f.is_finite() => Ok(f),
        _ => Err(Error::invalid(file, field, format!("expected a number, got {v}"))),
    }
}

/// Read a grasp from a contacts file (see the module docs); also returns the file's `friction`.
pub fn read_grasp(path: &Path) -> Result<(Grasp, Option<f64>)> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::invalid(path, "file", format!("cannot read: {e}")))?;
    parse_grasp(&text, path)
}

/// Parse a contacts file's text; `path` names it in errors.
pub fn parse_grasp(text: &str, path: &Path) -> Result<(Grasp, Option<f64>)> {
    let root: Value = serde_json::from_str(text)
        .map_err(|e| Error::invalid(path, "JSON", format!("line {}, column {}: {e}", e.line(), e.column())))?;
    let Some(obj) = root.as_object() else {
        return Err(Error::invalid(path, "top level", "expected a JSON object"));
    };
    let center = vec3(path, "center", obj.get("center"))?;
    let max_radius = match obj.get("max_radius") {
        None => return Err(Error::invalid(path, "max_radius", "missing (expected a number > 0)")),
        Some(v) => number(path, "max_radius", v)?,
    };
    if max_radius <= 0.0 {
        return Err(Error::invalid(
            path,
            "max_radius",
            format!("must be > 0, got {max_radius}"),
        ));
    }
    let friction = match obj.get("friction") {
        None | Some(Value::Null) => None,
        Some(v) => {
            let f = number(path, "friction", v)?;
            if f < 0.0 {
                return Err(Error::invalid(path, "friction", format!("must be >= 0, got {f}")));
            }
            Some(f)
        }
    };
    let list = match obj.get("contacts") {
        None => {
            return Err(Error::invalid(
                path,
                "contacts",
                "missing (expected a list of contacts)",
            ));
        }
        Some(v) => v
            .as_array()
            .ok_or_else(|| Error::invalid(path, "contacts", format!("expected a list, got {v}")))?,
    };
    let mut contacts = Vec::with_capacity(list.len());
    for (i, c) in list.iter().enumerate() {
        let name = format!("contacts[{i}]");
        let Some(c) = c.as_object() else {
            return Err(Error::invalid(
                path,
                name,
                "expected an object with position and normal",
            ));
        };
        let position = vec3(path, &format!("{name}.position"), c.get("position"))?;
        let normal = vec3(path, &format!("{name}.normal"), c.get("normal"))?;
        let l = (normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]).sqrt();
        if l.is_nan() || l <= 1e-12 {
            return Err(Error::invalid(
                path,
                format!("{name}.normal"),
                "is zero (normals point into the object)",
            ));
        }
        let force = match c.get("force") {
            None | Some(Value::Null) => None,
            Some(v) => {
                let f = number(path, &format!("{name}.force"), v)?;
                if f < 0.0 {
                    return Err(Error::invalid(
                        path,
                        format!("{name}.force"),
                        format!("must be >= 0, got {f}"),
                    ));
                }
                Some(f)
            }
        };
        contacts.push(Contact {
            position,
            normal: [normal[0] / l, normal[1] / l, normal[2] / l],
            force,
        });
    }
    Ok((
        Grasp {
            center,
            max_radius,
            contacts,
        },
        friction,
    ))
}

/// Evaluate the grasp in a contacts file. `friction` overrides the file's (default
/// [`DEFAULT_FRICTION`] when neither gives one); `soft` uses soft-finger contacts with the default
/// patch. Computes the volume. Errors name the file and the field.
pub fn evaluate_file(path: &Path, friction: Option<f64>, edges: usize, soft: bool) -> Result<QualityResult> {
    let (grasp, file_friction) = read_grasp(path)?;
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
    let config = QualityConfig {
        friction,
        edges,
        model: if soft {
            ContactModel::soft()
        } else {
            ContactModel::Point
        },
        ..QualityConfig::default()
    };
    evaluate(&grasp, &config).map_err(|e| Error::invalid(path, e.field, e.message))
}
