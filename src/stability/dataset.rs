//! A stability dataset on disk: `meta.json` (hand, preset, seed, feature names in column order,
//! pad layout, units), `sequences.csv` (one row per grasp sequence) and `features.csv` (one row
//! per control step: `sequence, step, time, label`, then the features). pandas reads both.

use std::fmt::Write as _;
use std::path::Path;

use crate::error::{Error, Result};
use crate::files::{csv_record, write_file};

/// One grasp: every control step from the start of the approach to the end of the close.
#[derive(Clone, Debug, PartialEq)]
pub struct Sequence {
    /// Sequence number in the dataset.
    pub id: usize,
    /// The grasped object.
    pub object: String,
    /// Pre-grasp family.
    pub family: String,
    /// Stable (held after the lift) or not.
    pub label: bool,
    /// The trial's outcome (`held`, `dropped`, `no_contact`).
    pub outcome: String,
    /// Time of each step, s.
    pub times: Vec<f64>,
    /// Features of each step.
    pub rows: Vec<Vec<f64>>,
}

impl Sequence {
    /// The last sample: the end of the close.
    pub fn last(&self) -> &[f64] {
        self.rows.last().map(|r| r.as_slice()).unwrap_or(&[])
    }
}

/// A whole dataset.
#[derive(Clone, Debug, PartialEq)]
pub struct Dataset {
    /// Everything `meta.json` says (hand, preset, seed, features, pads, units...).
    pub meta: serde_json::Value,
    /// Feature names, in column order.
    pub features: Vec<String>,
    /// The sequences.
    pub sequences: Vec<Sequence>,
}

impl Dataset {
    /// The hand named in the metadata.
    pub fn hand(&self) -> &str {
        self.meta["hand"].as_str().unwrap_or("")
    }

    /// Counts of stable and unstable sequences.
    pub fn label_counts(&self) -> (usize, usize) {
        let stable = self.sequences.iter().filter(|s| s.label).count();
        (stable, self.sequences.len() - stable)
    }

    /// Write `meta.json`, `sequences.csv` and `features.csv` into `dir` (created if needed).
    pub fn write(&self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|source| Error::Write {
            file: dir.to_path_buf(),
            source,
        })?;
        let meta = serde_json::to_string_pretty(&self.meta)
            .map_err(|e| Error::invalid(&dir.join("meta.json"), "meta", e.to_string()))?;
        write_file(&dir.join("meta.json"), meta.as_bytes())?;
        let mut s = String::from("sequence,object,family,label,steps,outcome\n");
        for q in &self.sequences {
            s.push_str(&csv_record([
                q.id.to_string(),
                q.object.clone(),
                q.family.clone(),
                u8::from(q.label).to_string(),
                q.rows.len().to_string(),
                q.outcome.clone(),
            ]));
        }
        write_file(&dir.join("sequences.csv"), s.as_bytes())?;
        let mut f = csv_record(
            ["sequence", "step", "time", "label"]
                .iter()
                .map(|s| s.to_string())
                .chain(self.features.iter().cloned()),
        );
        for q in &self.sequences {
            for (k, (t, row)) in q.times.iter().zip(&q.rows).enumerate() {
                let _ = write!(f, "{},{k},{t},{}", q.id, u8::from(q.label));
                for v in row {
                    let _ = write!(f, ",{v}");
                }
                f.push('\n');
            }
        }
        write_file(&dir.join("features.csv"), f.as_bytes())
    }

    /// Read a dataset folder, checking that the three files agree.
    pub fn read(dir: &Path) -> Result<Dataset> {
        let read = |name: &str| {
            let file = dir.join(name);
            std::fs::read_to_string(&file).map_err(|e| Error::invalid(&file, "file", format!("cannot read: {e}")))
        };
        Self::parse(
            dir,
            &read("meta.json")?,
            &read("sequences.csv")?,
            &read("features.csv")?,
        )
    }

    /// Parse the texts of `meta.json`, `sequences.csv` and `features.csv` (errors name them in
    /// `dir`).
    pub fn parse(dir: &Path, meta_text: &str, seq_text: &str, feat_text: &str) -> Result<Dataset> {
        let meta_file = dir.join("meta.json");
        let meta: serde_json::Value =
            serde_json::from_str(meta_text).map_err(|e| Error::invalid(&meta_file, "meta", e.to_string()))?;
        let features: Vec<String> = meta["features"]
            .as_array()
            .map(|a| a.iter().filter_map(|v| v.as_str().map(String::from)).collect())
            .unwrap_or_default();
        if features.is_empty() {
            return Err(Error::invalid(&meta_file, "features", "no feature names"));
        }

        let seq_file = dir.join("sequences.csv");
        let mut sequences: Vec<Sequence> = Vec::new();
        let mut steps_of = Vec::new();
        for rec in csv::Reader::from_reader(seq_text.as_bytes()).records() {
            let c = rec.map_err(|e| Error::invalid(&seq_file, "csv", e.to_string()))?;
            let el = format!("line {}", c.position().map_or(0, |p| p.line()));
            if c.len() != 6 {
                return Err(Error::invalid(
                    &seq_file,
                    el,
                    format!("{} columns, expected 6", c.len()),
                ));
            }
            let num = |i: usize| {
                c[i].parse::<usize>()
                    .map_err(|_| Error::invalid(&seq_file, el.clone(), format!("'{}' is not a count", &c[i])))
            };
            sequences.push(Sequence {
                id: num(0)?,
                object: c[1].to_string(),
                family: c[2].to_string(),
                label: num(3)? == 1,
                outcome: c[5].to_string(),
                times: Vec::new(),
                rows: Vec::new(),
            });
            steps_of.push(num(4)?);
        }
        if sequences.is_empty() {
            return Err(Error::invalid(&seq_file, "sequences", "the dataset has no sequences"));
        }
        let index: std::collections::HashMap<usize, usize> =
            sequences.iter().enumerate().map(|(i, s)| (s.id, i)).collect();

        let feat_file = dir.join("features.csv");
        let mut reader = csv::Reader::from_reader(feat_text.as_bytes());
        let cols = reader
            .headers()
            .map_err(|e| Error::invalid(&feat_file, "header", e.to_string()))?
            .clone();
        if cols.len() != 4 + features.len() || cols.iter().skip(4).zip(&features).any(|(a, b)| a != b) {
            return Err(Error::invalid(
                &feat_file,
                "header",
                "columns differ from meta.json's features",
            ));
        }
        for rec in reader.records() {
            let vals = rec.map_err(|e| Error::invalid(&feat_file, "csv", e.to_string()))?;
            let line = vals.position().map_or(0, |p| p.line());
            let el = || format!("line {line}");
            let id: usize = vals[0]
                .parse()
                .map_err(|_| Error::invalid(&feat_file, el(), "bad sequence number"))?;
            let Some(&si) = index.get(&id) else {
                return Err(Error::invalid(
                    &feat_file,
                    el(),
                    format!("sequence {id} is not in sequences.csv"),
                ));
            };
            let mut row = Vec::with_capacity(features.len());
            for v in vals.iter().skip(4) {
                let x: f64 = v
                    .parse()
                    .map_err(|_| Error::invalid(&feat_file, el(), format!("'{v}' is not a number")))?;
                if !x.is_finite() {
                    return Err(Error::invalid(&feat_file, el(), "a NaN or infinite feature"));
                }
                row.push(x);
            }
            let t: f64 = vals[2]
                .parse()
                .map_err(|_| Error::invalid(&feat_file, el(), "bad time"))?;
            sequences[si].times.push(t);
            sequences[si].rows.push(row);
        }
        for (s, &n) in sequences.iter().zip(&steps_of) {
            if s.rows.len() != n || n == 0 {
                return Err(Error::invalid(
                    &feat_file,
                    format!("sequence {}", s.id),
                    format!("{} steps, sequences.csv says {n}", s.rows.len()),
                ));
            }
        }
        Ok(Dataset {
            meta,
            features,
            sequences,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn toy() -> Dataset {
        let seq = |id: usize, label: bool| Sequence {
            id,
            object: "mug, \"large\"".into(),
            family: "top".into(),
            label,
            outcome: if label { "held" } else { "dropped" }.into(),
            times: vec![0.0, 0.004],
            rows: vec![vec![id as f64, 0.5], vec![id as f64 + 0.25, -1.0]],
        };
        Dataset {
            meta: serde_json::json!({"hand": "armar", "features": ["a", "b"]}),
            features: vec!["a".into(), "b".into()],
            sequences: vec![seq(0, true), seq(1, false)],
        }
    }

    #[test]
    fn a_dataset_reads_back_as_written() {
        let dir = tempfile::tempdir().unwrap();
        let d = toy();
        d.write(dir.path()).unwrap();
        assert_eq!(Dataset::read(dir.path()).unwrap(), d);
    }

    #[test]
    fn a_truncated_features_file_is_named() {
        let dir = tempfile::tempdir().unwrap();
        toy().write(dir.path()).unwrap();
        let f = dir.path().join("features.csv");
        let text = std::fs::read_to_string(&f).unwrap();
        std::fs::write(&f, text.lines().take(3).collect::<Vec<_>>().join("\n")).unwrap();
        let err = Dataset::read(dir.path()).unwrap_err().to_string();
        assert!(err.contains("features.csv") && err.contains("sequence 1"), "{err}");
    }
}
