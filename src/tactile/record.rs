//! Recording a trial's tactile frames in files numpy and pandas open directly: `.npy` arrays
//! (float32, C order), CSV tables and a JSON sidecar describing the layout.

use std::path::Path;

use serde_json::json;

use super::layout::SkinLayout;
use super::sensor::TactileFrame;
use crate::error::Error;
use crate::error::Result;
use crate::files::{csv_record, write_file};
use crate::model::HandModel;
use crate::sim::TrialResult;

/// A float32 array in the `.npy` format (version 1.0), C order, of the given shape.
pub fn npy_f32(shape: &[usize], data: &[f32]) -> Vec<u8> {
    debug_assert_eq!(shape.iter().product::<usize>(), data.len());
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape_text = if dims.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    };
    let mut header = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': {shape_text}, }}");
    // Magic (6) + version (2) + length (2) + header + newline, padded to a multiple of 64.
    let unpadded = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + data.len() * 4);
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for v in data {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

/// Write one trial's frames into `dir` (created): `time.npy` (T), `joints.npy` (T x J),
/// `taxels.npy` (T x N, kPa), `moments.npy` (T x P x 6), `moments.csv`, `contacts.csv`
/// (activated taxels, palm frame), `links.csv` (aggregate link contacts, lab frame), `meta.json`.
pub fn write_trial(
    dir: &Path,
    hand: &HandModel,
    object: &str,
    layout: &SkinLayout,
    result: &TrialResult,
    frames: &[TactileFrame],
) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|source| crate::Error::Write {
        file: dir.to_path_buf(),
        source,
    })?;
    let t = frames.len();
    let (j, n, p) = (hand.joints.len(), layout.taxel_count, layout.pads.len());
    let time: Vec<f32> = frames.iter().map(|f| f.time).collect();
    let joints: Vec<f32> = frames.iter().flat_map(|f| f.joints.iter().copied()).collect();
    let taxels: Vec<f32> = frames.iter().flat_map(|f| f.values.iter().copied()).collect();
    let moments: Vec<f32> = frames
        .iter()
        .flat_map(|f| f.moments.iter().flatten().copied())
        .collect();
    write_file(&dir.join("time.npy"), &npy_f32(&[t], &time))?;
    write_file(&dir.join("joints.npy"), &npy_f32(&[t, j], &joints))?;
    write_file(&dir.join("taxels.npy"), &npy_f32(&[t, n], &taxels))?;
    write_file(&dir.join("moments.npy"), &npy_f32(&[t, p, 6], &moments))?;

    let mut header: Vec<String> = ["step", "time", "phase"].map(String::from).to_vec();
    for pad in &layout.pads {
        for m in ["m00", "m10", "m01", "m20", "m11", "m02"] {
            header.push(format!("{}_{m}", pad.name));
        }
    }
    for pad in &layout.pads {
        header.push(format!("{}_force", pad.name));
        header.push(format!("{}_rapier_force", pad.name));
    }
    let mut csv = csv_record(&header);
    for (k, f) in frames.iter().enumerate() {
        csv.push_str(&format!("{k},{},{}", f.time, phase_name(f)));
        for m in f.moments.iter().flatten() {
            csv.push_str(&format!(",{m}"));
        }
        for (a, b) in f.taxel_force.iter().zip(&f.pad_force) {
            csv.push_str(&format!(",{a},{b}"));
        }
        csv.push('\n');
    }
    write_file(&dir.join("moments.csv"), csv.as_bytes())?;

    let mut csv = String::from("step,time,pad,taxel,row,col,x,y,z,nx,ny,nz,pressure_kpa\n");
    for (k, f) in frames.iter().enumerate() {
        for c in &f.contacts {
            let tx = &layout.pads[c.pad].taxels[c.taxel];
            let n = |v: f32| v.to_string();
            csv.push_str(&csv_record([
                k.to_string(),
                n(f.time),
                layout.pads[c.pad].name.clone(),
                c.taxel.to_string(),
                tx.row.to_string(),
                tx.col.to_string(),
                n(c.position[0]),
                n(c.position[1]),
                n(c.position[2]),
                n(c.normal[0]),
                n(c.normal[1]),
                n(c.normal[2]),
                n(c.pressure),
            ]));
        }
    }
    write_file(&dir.join("contacts.csv"), csv.as_bytes())?;

    let mut csv = String::from("step,time,link,px,py,pz,nx,ny,nz,force\n");
    for (k, f) in frames.iter().enumerate() {
        for l in &f.links {
            let n = |v: f32| v.to_string();
            csv.push_str(&csv_record([
                k.to_string(),
                n(f.time),
                hand.bodies[l.body].name.clone(),
                n(l.point[0]),
                n(l.point[1]),
                n(l.point[2]),
                n(l.normal[0]),
                n(l.normal[1]),
                n(l.normal[2]),
                n(l.force),
            ]));
        }
    }
    write_file(&dir.join("links.csv"), csv.as_bytes())?;

    let pads: Vec<serde_json::Value> = layout
        .pads
        .iter()
        .map(|pad| {
            json!({
                "name": pad.name,
                "link": hand.bodies[pad.body].name,
                "address": pad.address,
                "size": pad.size(),
                "rows": pad.rows,
                "cols": pad.cols,
                "cells": pad.taxels.iter().map(|t| [t.row, t.col]).collect::<Vec<_>>(),
                "areas_m2": pad.taxels.iter().map(|t| t.area).collect::<Vec<_>>(),
            })
        })
        .collect();
    let meta = json!({
        "hand": hand.name,
        "object": object,
        "trial": result.index,
        "seed": result.seed,
        "outcome": result.outcome.name(),
        "stable": result.outcome.stable(),
        "steps": t,
        "joints": hand.joints.iter().map(|j| j.name.clone()).collect::<Vec<_>>(),
        "pads": pads,
        "units": {"time": "s", "joints": "rad or m", "taxels": "kPa", "moments": "kPa, x = column, y = row", "forces": "N"},
        "skin": hand.skin,
    });
    write_file(
        &dir.join("meta.json"),
        serde_json::to_string_pretty(&meta)
            .map_err(|e| Error::invalid(&dir.join("meta.json"), "meta", e.to_string()))?
            .as_bytes(),
    )?;
    Ok(())
}

fn phase_name(f: &TactileFrame) -> &'static str {
    f.phase.map_or("", |p| p.name())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn npy_header_is_aligned_and_describes_the_array() {
        let bytes = npy_f32(&[2, 3], &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        assert_eq!(&bytes[..8], b"\x93NUMPY\x01\x00");
        let len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        assert_eq!((10 + len) % 64, 0);
        let header = std::str::from_utf8(&bytes[10..10 + len]).unwrap();
        assert!(header.contains("'shape': (2, 3)") && header.ends_with('\n'));
        assert_eq!(bytes.len(), 10 + len + 24);
        assert_eq!(f32::from_le_bytes(bytes[10 + len..14 + len].try_into().unwrap()), 1.0);
    }

    /// The header is byte for byte what `numpy.save` (2.4) writes for a float32 array of the
    /// same shape (checked with numpy; `npyz` writes `(3, )` and `(2, 3, )` instead, which numpy
    /// reads the same).
    #[test]
    fn npy_header_is_the_one_numpy_writes() {
        for (shape, text) in [(&[3][..], "(3,)"), (&[2, 3][..], "(2, 3)")] {
            let n = shape.iter().product();
            let bytes = npy_f32(shape, &vec![0.0; n]);
            let dict = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': {text}, }}");
            let mut want = b"\x93NUMPY\x01\x00v\x00".to_vec();
            want.extend_from_slice(dict.as_bytes());
            want.resize(127, b' ');
            want.push(b'\n');
            assert_eq!(&bytes[..128], &want[..], "shape {shape:?}");
            assert_eq!(bytes.len(), 128 + 4 * n);
        }
    }
}
