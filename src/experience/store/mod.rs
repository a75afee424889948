//! The experience database file: the stable grasps of one build, in SQLite.
//!
//! A build plans grasps for a hand over several objects in deterministic batches of samples.
//! Each batch's accepted grasps and the row saying "batch (object, b) done" are committed in one
//! transaction ([`Store::commit_batch`]), so a killed build loses no committed grasp and a rerun
//! resumes by skipping [`Store::committed_batches`]. Shards built into separate files are joined by
//! [`merge`] into the database one build gives.
//!
//! Schema (version [`SCHEMA_VERSION`]):
//!
//! - `meta (key TEXT PRIMARY KEY, value TEXT)`: `format` = `grasplab-experience`,
//!   `schema_version` = `1`, `build_meta` = the [`BuildMeta`] as JSON.
//! - `batches (object TEXT, batch INTEGER, grasps INTEGER, PRIMARY KEY (object, batch))`: the
//!   committed batches and how many grasps each accepted.
//! - `grasps (object TEXT, sample INTEGER, batch INTEGER, epsilon, volume, pose BLOB, joints BLOB,
//!   taxels BLOB, dofs BLOB, contacts BLOB, PRIMARY KEY (object, sample))`, indexed on
//!   `(object, batch)`. The blobs are little-endian `f32`: pose 7, joints one per
//!   `joint_names`, taxels `taxel_count`, dofs one per `dof_names`, contacts 6 per contact
//!   (position xyz, normal xyz). `epsilon` and `volume` are `f64` in columns without a declared
//!   type: older SQLite (3.40 does) stores `-0.0` in a `REAL` column as the integer `0` and reads
//!   back `+0.0`; the bundled 3.55 keeps the sign, but a column without affinity keeps every bit
//!   whichever SQLite writes. The pose is a blob for the same reason.
//!
//! Grasp ids are not stored: they are the 1-based positions in the canonical order (objects in
//! `BuildMeta::objects` order, then sample), so a resumed or merged database numbers its grasps
//! exactly as one uninterrupted build.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Duration;

use rusqlite::types::ValueRef;
use rusqlite::{Connection, ErrorCode, OpenFlags, OptionalExtension, TransactionBehavior, params};
use serde::{Deserialize, Serialize};

use super::record::{GraspRecord, RecordContact};
use crate::error::{Error, Result};

mod encode;
mod grow;
mod merge;
mod read;
mod schema;
mod stats;
#[cfg(test)]
mod tests;
mod write;

use encode::*;
use schema::*;
use write::*;

pub use merge::merge;
pub use schema::planned_samples;

/// The version of the database layout this grasplab writes and reads.
pub const SCHEMA_VERSION: i64 = 1;

/// The number of bins of [`Stats::epsilon_histogram`].
pub const HISTOGRAM_BINS: usize = 10;

/// The `meta` row that marks a file as ours.
const FORMAT: &str = "grasplab-experience";

/// What every "this file is not ours" error says.
const NOT_OURS: &str = "is not a GraspLab experience database";

/// How long a writer waits for another connection's lock before failing.
const BUSY_TIMEOUT: Duration = Duration::from_secs(10);

/// The grasp columns every read selects, in this order (see [`RowReader::read`]).
const GRASP_COLUMNS: &str = "sample, epsilon, volume, pose, joints, taxels, dofs, contacts";

/// What a database was built for: two builds (or shards) may share a file only if these are equal.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BuildMeta {
    /// The hand's name.
    pub hand: String,
    /// Every hand joint, in the order of [`GraspRecord::joints`].
    pub joint_names: Vec<String>,
    /// The selected DOFs, in the order of [`GraspRecord::dofs`].
    pub dof_names: Vec<String>,
    /// The number of taxels of the skin: the length of [`GraspRecord::taxels`].
    pub taxel_count: usize,
    /// The objects, in the canonical order of the grasps.
    pub objects: Vec<String>,
    /// The planner's seed.
    pub seed: u64,
    /// JSON of the build settings (grasps per object, epsilon threshold, batch size...).
    pub settings: String,
}

/// A grasp read from the database with its id.
#[derive(Clone, Debug, PartialEq)]
pub struct StoredGrasp {
    /// 1-based position in the canonical order (objects in `BuildMeta::objects` order, then
    /// sample).
    pub id: u64,
    /// The grasp.
    pub record: GraspRecord,
}

/// An experience database file, open for reading or for a build.
#[derive(Debug)]
pub struct Store {
    conn: Connection,
    path: PathBuf,
    meta: BuildMeta,
}

/// What [`merge`] did.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct MergeSummary {
    /// The number of input databases.
    pub inputs: usize,
    /// The batches that were not yet in the output.
    pub batches_added: usize,
    /// The grasps of those batches.
    pub grasps_added: usize,
}

/// A summary of a database (`stats`; `--json` serialises it).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Stats {
    /// The database file.
    pub file: String,
    /// Its schema version.
    pub schema_version: i64,
    /// The hand.
    pub hand: String,
    /// The planner's seed.
    pub seed: u64,
    /// All grasps.
    pub grasps: usize,
    /// All committed batches.
    pub batches: usize,
    /// Per object, in `BuildMeta::objects` order.
    pub objects: Vec<ObjectStats>,
    /// Epsilon over all grasps: [`HISTOGRAM_BINS`] equal bins from `min(0, smallest)` to the
    /// largest epsilon (the last bin includes its upper edge); empty without grasps, a single bin
    /// when all epsilons equal that lower edge.
    pub epsilon_histogram: Vec<HistogramBin>,
}

/// One object's part of [`Stats`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ObjectStats {
    /// The object.
    pub name: String,
    /// Its grasps.
    pub grasps: usize,
    /// Its committed batches.
    pub batches: usize,
    /// Its grasps' epsilon; `None` without grasps.
    pub epsilon: Option<EpsilonSummary>,
}

/// Order statistics of a set of epsilons.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct EpsilonSummary {
    /// The smallest.
    pub min: f64,
    /// The median (the mean of the two middle values for an even count).
    pub median: f64,
    /// The mean.
    pub mean: f64,
    /// The largest.
    pub max: f64,
}

/// One bin of [`Stats::epsilon_histogram`]: `lo <= epsilon < hi` (the last: `<= hi`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct HistogramBin {
    /// Lower edge.
    pub lo: f64,
    /// Upper edge.
    pub hi: f64,
    /// Grasps in the bin.
    pub count: usize,
}

// ---------------------------------------------------------------------------------------------
// Errors

/// An error while reading `file`: SQLite's own words, or "not ours" for a file that is no database.
fn read_error(file: &Path, element: impl Into<String>, e: rusqlite::Error) -> Error {
    match e.sqlite_error_code() {
        Some(ErrorCode::NotADatabase) => {
            Error::invalid(file, "file", format!("{NOT_OURS} (not an SQLite database file)"))
        }
        Some(ErrorCode::DatabaseCorrupt) => Error::invalid(file, element, format!("{NOT_OURS} or it is damaged: {e}")),
        _ => Error::invalid(file, element, e.to_string()),
    }
}

/// An error while writing `file`.
fn write_error(file: &Path, context: impl std::fmt::Display, e: impl std::fmt::Display) -> Error {
    Error::Write {
        file: file.to_path_buf(),
        source: std::io::Error::other(format!("{context}: {e}")),
    }
}
