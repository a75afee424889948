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

const SCHEMA: &str = "
CREATE TABLE meta (
    key TEXT PRIMARY KEY NOT NULL,
    value TEXT NOT NULL
) WITHOUT ROWID;
CREATE TABLE batches (
    object TEXT NOT NULL,
    batch INTEGER NOT NULL,
    grasps INTEGER NOT NULL,
    PRIMARY KEY (object, batch)
) WITHOUT ROWID;
-- epsilon and volume have no declared type on purpose: REAL affinity (in SQLite 3.40, say) turns -0.0 into 0.
CREATE TABLE grasps (
    object TEXT NOT NULL,
    sample INTEGER NOT NULL,
    batch INTEGER NOT NULL,
    epsilon NOT NULL,
    volume NOT NULL,
    pose BLOB NOT NULL,
    joints BLOB NOT NULL,
    taxels BLOB NOT NULL,
    dofs BLOB NOT NULL,
    contacts BLOB NOT NULL,
    PRIMARY KEY (object, sample)
);
CREATE INDEX grasps_by_batch ON grasps (object, batch);
";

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

/// The first field in which `stored` (the file's) and `wanted` differ, as
/// `(field, stored value, wanted value)`.
fn meta_difference(stored: &BuildMeta, wanted: &BuildMeta) -> Option<(String, String, String)> {
    fn list(v: &[String]) -> String {
        format!("[{}]", v.join(", "))
    }
    let fields = [
        ("hand", stored.hand.clone(), wanted.hand.clone()),
        ("joint_names", list(&stored.joint_names), list(&wanted.joint_names)),
        ("dof_names", list(&stored.dof_names), list(&wanted.dof_names)),
        (
            "taxel_count",
            stored.taxel_count.to_string(),
            wanted.taxel_count.to_string(),
        ),
        ("objects", list(&stored.objects), list(&wanted.objects)),
        ("seed", stored.seed.to_string(), wanted.seed.to_string()),
    ];
    for (field, a, b) in fields {
        if a != b {
            return Some((field.to_string(), a, b));
        }
    }
    if stored.settings != wanted.settings {
        let parsed = (
            serde_json::from_str::<serde_json::Value>(&stored.settings),
            serde_json::from_str::<serde_json::Value>(&wanted.settings),
        );
        return match parsed {
            (Ok(a), Ok(b)) => json_difference("settings", &a, &b),
            _ => Some(("settings".to_string(), stored.settings.clone(), wanted.settings.clone())),
        };
    }
    None
}

/// The first path at which two JSON values differ (keys in sorted order).
fn json_difference(path: &str, a: &serde_json::Value, b: &serde_json::Value) -> Option<(String, String, String)> {
    use serde_json::Value;
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let keys: BTreeSet<&String> = x.keys().chain(y.keys()).collect();
            for key in keys {
                let sub = format!("{path}.{key}");
                match (x.get(key), y.get(key)) {
                    (Some(u), Some(v)) => {
                        if let Some(d) = json_difference(&sub, u, v) {
                            return Some(d);
                        }
                    }
                    (u, v) => {
                        let show = |w: Option<&Value>| w.map_or("nothing".to_string(), Value::to_string);
                        return Some((sub, show(u), show(v)));
                    }
                }
            }
            None
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => x
            .iter()
            .zip(y)
            .enumerate()
            .find_map(|(i, (u, v))| json_difference(&format!("{path}[{i}]"), u, v)),
        _ if a == b => None,
        _ => Some((path.to_string(), a.to_string(), b.to_string())),
    }
}

// ---------------------------------------------------------------------------------------------
// Encoding

fn encode_f32s(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

fn encode_contacts(contacts: &[RecordContact]) -> Vec<u8> {
    contacts
        .iter()
        .flat_map(|c| c.position.iter().chain(&c.normal))
        .flat_map(|v| v.to_le_bytes())
        .collect()
}

fn decode_f32s(bytes: &[u8]) -> Vec<f32> {
    bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect()
}

/// A grasp as its table row (less object and batch).
struct EncodedGrasp {
    sample: i64,
    epsilon: f64,
    volume: f64,
    pose: Vec<u8>,
    joints: Vec<u8>,
    taxels: Vec<u8>,
    dofs: Vec<u8>,
    contacts: Vec<u8>,
}

impl EncodedGrasp {
    fn new(r: &GraspRecord) -> Self {
        EncodedGrasp {
            // Checked by validate_record.
            sample: r.sample as i64,
            epsilon: r.epsilon,
            volume: r.volume,
            pose: encode_f32s(&r.pose),
            joints: encode_f32s(&r.joints),
            taxels: encode_f32s(&r.taxels),
            dofs: encode_f32s(&r.dofs),
            contacts: encode_contacts(&r.contacts),
        }
    }

    /// Bit-exact equality (so `-0.0 != 0.0`), the equality of what the file holds.
    fn same(&self, other: &Self) -> bool {
        self.sample == other.sample
            && self.epsilon.to_bits() == other.epsilon.to_bits()
            && self.volume.to_bits() == other.volume.to_bits()
            && self.pose == other.pose
            && self.joints == other.joints
            && self.taxels == other.taxels
            && self.dofs == other.dofs
            && self.contacts == other.contacts
    }
}

/// Decodes rows selected with [`GRASP_COLUMNS`], checking every column against the meta.
struct RowReader<'a> {
    file: &'a Path,
    meta: &'a BuildMeta,
}

impl RowReader<'_> {
    fn read(&self, object: &str, id: Option<u64>, row: &rusqlite::Row<'_>) -> Result<GraspRecord> {
        let file = self.file;
        let raw_sample = row.get_ref(0).map_err(|e| read_error(file, "grasps", e))?;
        let label = |sample: &dyn std::fmt::Display| match id {
            Some(id) => format!("grasp {id} ({object}, sample {sample})"),
            None => format!("grasp ({object}, sample {sample})"),
        };
        let sample = match raw_sample {
            ValueRef::Integer(s) if s >= 0 => s as u64,
            other => {
                return Err(Error::invalid(
                    file,
                    format!("{}, column 'sample'", label(&"?")),
                    format!("expected a non-negative integer, found {other:?}"),
                ));
            }
        };
        let element = |column: &str| format!("{}, column '{column}'", label(&sample));
        let value = |index: usize, column: &str| row.get_ref(index).map_err(|e| read_error(file, element(column), e));
        let real = |index: usize, column: &str| match value(index, column)? {
            ValueRef::Real(v) => Ok(v),
            other => Err(Error::invalid(
                file,
                element(column),
                format!("expected a float, found {}", other.data_type()),
            )),
        };
        // A blob of `count` groups of `group` f32 (count None: any number of groups).
        let floats = |index: usize, column: &str, group: usize, count: Option<usize>| -> Result<Vec<f32>> {
            let bytes = match value(index, column)? {
                ValueRef::Blob(b) => b,
                other => {
                    return Err(Error::invalid(
                        file,
                        element(column),
                        format!("expected a BLOB of f32, found {}", other.data_type()),
                    ));
                }
            };
            let stride = 4 * group;
            let fits = match count {
                Some(n) => bytes.len() == n * stride,
                None => bytes.len() % stride == 0,
            };
            if !fits {
                let expected = match count {
                    Some(n) => format!("{} bytes ({} f32)", n * stride, n * group),
                    None => format!("a multiple of {stride} bytes"),
                };
                return Err(Error::invalid(
                    file,
                    element(column),
                    format!(
                        "the blob has {} bytes, expected {expected}: the row is corrupt",
                        bytes.len()
                    ),
                ));
            }
            Ok(decode_f32s(bytes))
        };
        let epsilon = real(1, "epsilon")?;
        let volume = real(2, "volume")?;
        let pose_values = floats(3, "pose", 7, Some(1))?;
        let joints = floats(4, "joints", 1, Some(self.meta.joint_names.len()))?;
        let taxels = floats(5, "taxels", 1, Some(self.meta.taxel_count))?;
        let dofs = floats(6, "dofs", 1, Some(self.meta.dof_names.len()))?;
        let contact_values = floats(7, "contacts", 6, None)?;
        let mut pose = [0.0; 7];
        pose.copy_from_slice(&pose_values);
        let contacts = contact_values
            .chunks_exact(6)
            .map(|c| RecordContact {
                position: [c[0], c[1], c[2]],
                normal: [c[3], c[4], c[5]],
            })
            .collect();
        Ok(GraspRecord {
            object: object.to_string(),
            sample,
            pose,
            joints,
            taxels,
            contacts,
            dofs,
            epsilon,
            volume,
        })
    }
}

// ---------------------------------------------------------------------------------------------
// Opening

/// The names of the tables in the file; the first read, so it is where a non-database shows.
fn table_names(conn: &Connection, path: &Path) -> Result<BTreeSet<String>> {
    let read = || -> rusqlite::Result<BTreeSet<String>> {
        let mut stmt = conn.prepare("SELECT name FROM sqlite_master WHERE type = 'table'")?;
        let names = stmt.query_map([], |row| row.get::<_, String>(0))?;
        names.collect()
    };
    read().map_err(|e| read_error(path, "file", e))
}

/// One `meta` value (text or integer) as text; `None` if the key is absent.
fn meta_value(conn: &Connection, path: &Path, key: &str) -> Result<Option<String>> {
    conn.query_row("SELECT value FROM meta WHERE key = ?1", [key], |row| {
        Ok(match row.get_ref(0)? {
            ValueRef::Text(t) | ValueRef::Blob(t) => String::from_utf8_lossy(t).into_owned(),
            ValueRef::Integer(i) => i.to_string(),
            ValueRef::Real(r) => r.to_string(),
            ValueRef::Null => String::new(),
        })
    })
    .optional()
    .map_err(|e| read_error(path, format!("meta '{key}'"), e))
}

/// Checks that an existing, non-empty database is ours and of our version; returns its meta.
fn check_ours(conn: &Connection, path: &Path, tables: &BTreeSet<String>) -> Result<BuildMeta> {
    if !tables.contains("meta") {
        return Err(Error::invalid(
            path,
            "tables",
            format!("is an SQLite database but {NOT_OURS} (no 'meta' table)"),
        ));
    }
    if meta_value(conn, path, "format")?.as_deref() != Some(FORMAT) {
        return Err(Error::invalid(
            path,
            "meta 'format'",
            format!("is an SQLite database but {NOT_OURS} (its meta table does not say '{FORMAT}')"),
        ));
    }
    let version = meta_value(conn, path, "schema_version")?
        .ok_or_else(|| Error::invalid(path, "meta 'schema_version'", "missing: the file is damaged"))?;
    let version: i64 = version.trim().parse().map_err(|_| {
        Error::invalid(
            path,
            "meta 'schema_version'",
            format!("'{version}' is not a number: the file is damaged"),
        )
    })?;
    if version != SCHEMA_VERSION {
        return Err(Error::invalid(
            path,
            "schema version",
            format!("the file has schema version {version}; this grasplab reads version {SCHEMA_VERSION}"),
        ));
    }
    for table in ["batches", "grasps"] {
        if !tables.contains(table) {
            return Err(Error::invalid(
                path,
                "tables",
                format!("the '{table}' table is missing: the file is damaged"),
            ));
        }
    }
    let json = meta_value(conn, path, "build_meta")?
        .ok_or_else(|| Error::invalid(path, "meta 'build_meta'", "missing: the file is damaged"))?;
    serde_json::from_str(&json).map_err(|e| Error::invalid(path, "meta 'build_meta'", format!("unreadable: {e}")))
}

/// The checks of a meta before it is written into a new file.
fn check_new_meta(path: &Path, meta: &BuildMeta) -> Result<()> {
    let mut seen = BTreeSet::new();
    for object in &meta.objects {
        if !seen.insert(object) {
            return Err(Error::invalid(
                path,
                "meta field 'objects'",
                format!("object '{object}' is listed twice"),
            ));
        }
    }
    Ok(())
}

/// `meta` with its settings' `samples` (poses per object) set to `samples`; settings that are
/// not a JSON object are returned as they are.
fn with_samples(meta: &BuildMeta, samples: u64) -> BuildMeta {
    let mut m = meta.clone();
    if let Ok(serde_json::Value::Object(mut settings)) = serde_json::from_str(&meta.settings) {
        settings.insert("samples".into(), samples.into());
        m.settings = serde_json::Value::Object(settings).to_string();
    }
    m
}

/// How many poses per object a build planned (its settings' `samples`), where they say.
pub fn planned_samples(meta: &BuildMeta) -> Option<u64> {
    serde_json::from_str::<serde_json::Value>(&meta.settings)
        .ok()?
        .get("samples")?
        .as_u64()
}

/// Where two metas differ: `(field, stored value, wanted value)`, or `None`.
type MetaDifference = fn(&BuildMeta, &BuildMeta) -> Option<(String, String, String)>;

/// [`meta_difference`] for a build that grows: the samples per object may differ.
fn difference_but_samples(stored: &BuildMeta, wanted: &BuildMeta) -> Option<(String, String, String)> {
    meta_difference(&with_samples(stored, 0), &with_samples(wanted, 0))
}

/// Opens `path` for writing: creates it with `meta`, or checks that it holds `meta`
/// (`hint` ends the error for a differing meta).
fn open_for_writing(path: &Path, meta: &BuildMeta, hint: &str) -> Result<Store> {
    open_for_writing_with(path, meta, hint, meta_difference)
}

/// [`open_for_writing`], with `difference` deciding whether the stored meta is the one wanted.
fn open_for_writing_with(path: &Path, meta: &BuildMeta, hint: &str, difference: MetaDifference) -> Result<Store> {
    if path.is_dir() {
        return Err(Error::invalid(
            path,
            "file",
            format!("is a directory, not a file: {NOT_OURS}"),
        ));
    }
    let flags = OpenFlags::SQLITE_OPEN_READ_WRITE | OpenFlags::SQLITE_OPEN_CREATE | OpenFlags::SQLITE_OPEN_NO_MUTEX;
    let mut conn = Connection::open_with_flags(path, flags).map_err(|e| write_error(path, "cannot open", e))?;
    conn.busy_timeout(BUSY_TIMEOUT)
        .map_err(|e| write_error(path, "busy timeout", e))?;
    // Read before anything is written: a file that is not ours is left untouched.
    let tables = table_names(&conn, path)?;
    if tables.is_empty() {
        check_new_meta(path, meta)?;
        set_durability(&conn, path)?;
        let json = serde_json::to_string(meta).map_err(|e| write_error(path, "meta", e))?;
        let tx = conn
            .transaction_with_behavior(TransactionBehavior::Immediate)
            .map_err(|e| write_error(path, "begin", e))?;
        // Another process may have created the schema between our read and our lock: then it is
        // checked below like any existing file.
        if table_names(&tx, path)?.is_empty() {
            tx.execute_batch(SCHEMA)
                .map_err(|e| write_error(path, "create the schema", e))?;
            let rows = [
                ("format", FORMAT.to_string()),
                ("schema_version", SCHEMA_VERSION.to_string()),
                ("build_meta", json),
            ];
            for (key, value) in rows {
                tx.execute("INSERT INTO meta (key, value) VALUES (?1, ?2)", params![key, value])
                    .map_err(|e| write_error(path, "write the meta", e))?;
            }
            tx.commit().map_err(|e| write_error(path, "commit the schema", e))?;
            return Ok(Store {
                conn,
                path: path.to_path_buf(),
                meta: meta.clone(),
            });
        }
    }
    let tables = table_names(&conn, path)?;
    let stored = check_ours(&conn, path, &tables)?;
    if let Some((field, was, asked)) = difference(&stored, meta) {
        return Err(Error::invalid(
            path,
            format!("meta field '{field}'"),
            format!("built with {field} {was}, this build asks for {field} {asked}: {hint}"),
        ));
    }
    set_durability(&conn, path)?;
    Ok(Store {
        conn,
        path: path.to_path_buf(),
        meta: stored,
    })
}

/// WAL with synchronous=NORMAL, for a connection that writes.
///
/// Why this survives SIGKILL: a commit returns once its frames, ending in a commit frame, are
/// written to the `-wal` file with write(2). From then on the data is in the OS page cache, which
/// outlives the process (SIGKILL, the OOM killer, a panic with abort): the next open replays the
/// WAL up to its last commit frame and ignores a torn, uncommitted tail. Only an OS crash or power
/// cut can lose the last few commits (never corrupt the file), and a build then redoes those
/// batches. WAL also lets `stats` read while a build writes.
fn set_durability(conn: &Connection, path: &Path) -> Result<()> {
    conn.pragma_update_and_check(None, "journal_mode", "WAL", |row| row.get::<_, String>(0))
        .map_err(|e| write_error(path, "journal_mode=WAL", e))?;
    conn.pragma_update(None, "synchronous", "NORMAL")
        .map_err(|e| write_error(path, "synchronous=NORMAL", e))
}

// ---------------------------------------------------------------------------------------------
// Batches (shared by commit_batch and merge)

fn sql_i64(path: &Path, element: &str, value: u64) -> Result<i64> {
    i64::try_from(value)
        .map_err(|_| Error::invalid(path, element, format!("{value} is too large (at most {})", i64::MAX)))
}

/// Checks a record against the meta before it is written.
fn validate_record(path: &Path, meta: &BuildMeta, object: &str, batch: u64, r: &GraspRecord) -> Result<()> {
    let element = format!("batch ({object}, {batch}), grasp sample {}", r.sample);
    let fail = |message: String| Err(Error::invalid(path, element.as_str(), message));
    if r.object != object {
        return fail(format!(
            "the grasp is for object '{}', the batch for '{object}'",
            r.object
        ));
    }
    sql_i64(path, &element, r.sample)?;
    let lengths = [
        ("joints", r.joints.len(), meta.joint_names.len(), "joint_names"),
        ("taxels", r.taxels.len(), meta.taxel_count, "taxel_count"),
        ("dofs", r.dofs.len(), meta.dof_names.len(), "dof_names"),
    ];
    for (what, have, want, field) in lengths {
        if have != want {
            return fail(format!("has {have} {what}; the database's meta ({field}) says {want}"));
        }
    }
    // SQLite stores NaN as NULL; a Ferrari-Canny epsilon or hull volume is finite anyway.
    if !r.epsilon.is_finite() || !r.volume.is_finite() {
        return fail(format!("epsilon {} and volume {} must be finite", r.epsilon, r.volume));
    }
    Ok(())
}

/// The committed batches with the grasp count each recorded.
fn batch_rows(conn: &Connection, path: &Path) -> Result<BTreeMap<(String, u64), u64>> {
    let read = || -> rusqlite::Result<Vec<(String, i64, i64)>> {
        let mut stmt = conn.prepare("SELECT object, batch, grasps FROM batches")?;
        let rows = stmt.query_map([], |row| Ok((row.get(0)?, row.get(1)?, row.get(2)?)))?;
        rows.collect()
    };
    let rows = read().map_err(|e| read_error(path, "table 'batches'", e))?;
    let mut out = BTreeMap::new();
    for (object, batch, grasps) in rows {
        if batch < 0 || grasps < 0 {
            return Err(Error::invalid(
                path,
                format!("batch ({object}, {batch})"),
                "negative batch or grasp count",
            ));
        }
        out.insert((object, batch as u64), grasps as u64);
    }
    Ok(out)
}

/// The stored grasps of one batch, by sample.
fn batch_grasps(
    conn: &Connection,
    path: &Path,
    meta: &BuildMeta,
    object: &str,
    batch: u64,
) -> Result<Vec<GraspRecord>> {
    let element = format!("batch ({object}, {batch})");
    let sql = format!("SELECT {GRASP_COLUMNS} FROM grasps WHERE object = ?1 AND batch = ?2 ORDER BY sample");
    let mut stmt = conn
        .prepare_cached(&sql)
        .map_err(|e| read_error(path, element.as_str(), e))?;
    let mut rows = stmt
        .query(params![object, sql_i64(path, &element, batch)?])
        .map_err(|e| read_error(path, element.as_str(), e))?;
    let reader = RowReader { file: path, meta };
    let mut out = Vec::new();
    while let Some(row) = rows.next().map_err(|e| read_error(path, element.as_str(), e))? {
        out.push(reader.read(object, None, row)?);
    }
    Ok(out)
}

/// `None` if `stored` and `given` (both sorted by sample) are bit-identical, else what differs.
fn batch_difference(stored: &[GraspRecord], given: &[GraspRecord]) -> Option<String> {
    if stored.len() != given.len() {
        return Some(format!(
            "it holds {} grasps, the new copy {}",
            stored.len(),
            given.len()
        ));
    }
    stored.iter().zip(given).find_map(|(a, b)| {
        if a.sample != b.sample {
            Some(format!(
                "it holds sample {}, the new copy sample {}",
                a.sample, b.sample
            ))
        } else if !EncodedGrasp::new(a).same(&EncodedGrasp::new(b)) {
            Some(format!("sample {} differs", a.sample))
        } else {
            None
        }
    })
}

/// Inserts a batch's grasps and its row (inside the caller's transaction).
fn insert_batch(conn: &Connection, path: &Path, object: &str, batch: u64, grasps: &[GraspRecord]) -> Result<()> {
    let element = format!("batch ({object}, {batch})");
    let batch_sql = sql_i64(path, &element, batch)?;
    let mut insert = conn
        .prepare_cached(
            "INSERT INTO grasps (object, sample, batch, epsilon, volume, pose, joints, taxels, dofs, contacts) \
             VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10)",
        )
        .map_err(|e| write_error(path, &element, e))?;
    for r in grasps {
        let g = EncodedGrasp::new(r);
        let done = insert.execute(params![
            object, g.sample, batch_sql, g.epsilon, g.volume, g.pose, g.joints, g.taxels, g.dofs, g.contacts
        ]);
        if let Err(e) = done {
            if e.sqlite_error_code() == Some(ErrorCode::ConstraintViolation) {
                let holder: Option<i64> = conn
                    .query_row(
                        "SELECT batch FROM grasps WHERE object = ?1 AND sample = ?2",
                        params![object, g.sample],
                        |row| row.get(0),
                    )
                    .optional()
                    .unwrap_or(None);
                let held = holder.map_or(String::new(), |b| format!(" (by batch {b})"));
                return Err(Error::invalid(
                    path,
                    format!("{element}, grasp sample {}", r.sample),
                    format!("sample {} of object '{object}' is already stored{held}", r.sample),
                ));
            }
            return Err(write_error(path, format!("{element}, grasp sample {}", r.sample), e));
        }
    }
    conn.execute(
        "INSERT INTO batches (object, batch, grasps) VALUES (?1, ?2, ?3)",
        params![object, batch_sql, grasps.len() as i64],
    )
    .map_err(|e| write_error(path, &element, e))?;
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Store

impl Store {
    /// Opens the database a build writes into: a new (or empty) file gets the schema and `meta`;
    /// an existing one must be an experience database of [`SCHEMA_VERSION`] built with exactly
    /// `meta`, else the error names the file and the first differing field.
    pub fn create_or_open(path: &Path, meta: &BuildMeta) -> Result<Store> {
        open_for_writing(path, meta, "use another --out or the same settings")
    }

    /// Opens the database a build grown to a grasp count (`db build --grasps`) writes into:
    /// as [`Store::create_or_open`], except that the stored build may have planned another
    /// number of poses per object (`settings.samples`), which [`Store::grow_to`] raises.
    pub fn create_or_open_to_grow(path: &Path, meta: &BuildMeta) -> Result<Store> {
        open_for_writing_with(
            path,
            meta,
            "use another --out or the same settings",
            difference_but_samples,
        )
    }

    /// Raises the poses per object the database is built for to those of `meta`, which must
    /// otherwise be the stored meta, in one transaction. A growing build calls it before it
    /// commits any batch beyond the old count, so the file always says how far it was planned.
    pub fn grow_to(&mut self, meta: &BuildMeta) -> Result<()> {
        let path = self.path.as_path();
        if let Some((field, was, asked)) = difference_but_samples(&self.meta, meta) {
            return Err(Error::invalid(
                path,
                format!("meta field '{field}'"),
                format!("built with {field} {was}, this build asks for {field} {asked}"),
            ));
        }
        let (old, new) = (planned_samples(&self.meta), planned_samples(meta));
        if new < old {
            return Err(Error::invalid(
                path,
                "meta field 'settings.samples'",
                format!(
                    "planned {} poses per object; a build only grows, not to {}",
                    old.unwrap_or(0),
                    new.unwrap_or(0)
                ),
            ));
        }
        let json = serde_json::to_string(meta).map_err(|e| write_error(path, "meta", e))?;
        self.conn
            .execute("UPDATE meta SET value = ?1 WHERE key = 'build_meta'", params![json])
            .map_err(|e| write_error(path, "write the meta", e))?;
        self.meta = meta.clone();
        Ok(())
    }

    /// The grasps planned from samples below `end` (each object's samples are numbered from 0).
    pub fn grasps_below_sample(&self, end: u64) -> Result<usize> {
        let end = sql_i64(&self.path, "sample", end)?;
        self.conn
            .query_row("SELECT COUNT(*) FROM grasps WHERE sample < ?1", params![end], |row| {
                row.get::<_, i64>(0)
            })
            .map(|n| n as usize)
            .map_err(|e| read_error(&self.path, "table 'grasps'", e))
    }

    /// Opens an existing database for reading (stats, export, knn). Errors name the file: it does
    /// not exist, it is not an SQLite database, it lacks our tables, or it has another schema
    /// version.
    pub fn open(path: &Path) -> Result<Store> {
        match std::fs::metadata(path) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Err(Error::invalid(path, "file", "no such file"));
            }
            Err(e) => return Err(Error::invalid(path, "file", e.to_string())),
            Ok(m) if m.is_dir() => {
                return Err(Error::invalid(
                    path,
                    "file",
                    format!("is a directory, not a file: {NOT_OURS}"),
                ));
            }
            Ok(_) => {}
        }
        let flags = OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX;
        let conn = Connection::open_with_flags(path, flags).map_err(|e| read_error(path, "file", e))?;
        conn.busy_timeout(BUSY_TIMEOUT)
            .map_err(|e| read_error(path, "file", e))?;
        let tables = table_names(&conn, path)?;
        if tables.is_empty() {
            return Err(Error::invalid(
                path,
                "tables",
                format!("{NOT_OURS} (it holds no tables)"),
            ));
        }
        let meta = check_ours(&conn, path, &tables)?;
        Ok(Store {
            conn,
            path: path.to_path_buf(),
            meta,
        })
    }

    /// The database file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// What the database was built for.
    pub fn meta(&self) -> &BuildMeta {
        &self.meta
    }

    /// The committed batches as `(object, batch)`.
    pub fn committed_batches(&self) -> Result<BTreeSet<(String, u64)>> {
        Ok(batch_rows(&self.conn, &self.path)?.into_keys().collect())
    }

    /// Commits one batch in one transaction: its accepted `grasps` (keyed by object and sample)
    /// and the row saying the batch is done. Every grasp must be for `object` and match the meta
    /// (joint, taxel and DOF counts; finite epsilon and volume), and no sample may be stored
    /// already. Committing a batch that is already committed changes nothing: it succeeds if the
    /// stored grasps are bit-identical to `grasps` (in any order) and is an error otherwise.
    pub fn commit_batch(&mut self, object: &str, batch: u64, grasps: &[GraspRecord]) -> Result<()> {
        let path = self.path.as_path();
        let element = format!("batch ({object}, {batch})");
        if !self.meta.objects.iter().any(|o| o == object) {
            return Err(Error::invalid(
                path,
                element,
                format!(
                    "'{object}' is not one of the database's objects: {}",
                    self.meta.objects.join(", ")
                ),
            ));
        }
        sql_i64(path, &element, batch)?;
        let mut samples = BTreeSet::new();
        for r in grasps {
            validate_record(path, &self.meta, object, batch, r)?;
            if !samples.insert(r.sample) {
                return Err(Error::invalid(
                    path,
                    element,
                    format!("sample {} appears twice", r.sample),
                ));
            }
        }
        let mut sorted: Vec<&GraspRecord> = grasps.iter().collect();
        sorted.sort_by_key(|r| r.sample);
        let tx = self
            .conn
            .transaction_with_behavior(TransactionBehavior::Immediate)
            .map_err(|e| write_error(path, &element, e))?;
        let exists: Option<i64> = tx
            .query_row(
                "SELECT grasps FROM batches WHERE object = ?1 AND batch = ?2",
                params![object, batch as i64],
                |row| row.get(0),
            )
            .optional()
            .map_err(|e| read_error(path, element.as_str(), e))?;
        if exists.is_some() {
            let stored = batch_grasps(&tx, path, &self.meta, object, batch)?;
            let given: Vec<GraspRecord> = sorted.into_iter().cloned().collect();
            return match batch_difference(&stored, &given) {
                None => Ok(()),
                Some(d) => Err(Error::invalid(
                    path,
                    element,
                    format!("the batch is already committed and {d}"),
                )),
            };
        }
        let given: Vec<GraspRecord> = sorted.into_iter().cloned().collect();
        insert_batch(&tx, path, object, batch, &given)?;
        tx.commit().map_err(|e| write_error(path, &element, e))
    }

    /// The number of grasps.
    pub fn len(&self) -> Result<usize> {
        self.conn
            .query_row("SELECT COUNT(*) FROM grasps", [], |row| row.get::<_, i64>(0))
            .map(|n| n as usize)
            .map_err(|e| read_error(&self.path, "table 'grasps'", e))
    }

    /// Whether the database holds no grasp.
    pub fn is_empty(&self) -> Result<bool> {
        Ok(self.len()? == 0)
    }

    /// The grasp counts per object, in meta order; an error for grasps of unknown objects.
    fn counts(&self) -> Result<Vec<(String, usize)>> {
        let read = || -> rusqlite::Result<BTreeMap<String, i64>> {
            let mut stmt = self
                .conn
                .prepare("SELECT object, COUNT(*) FROM grasps GROUP BY object")?;
            let rows = stmt.query_map([], |row| Ok((row.get(0)?, row.get(1)?)))?;
            rows.collect()
        };
        let mut counts = read().map_err(|e| read_error(&self.path, "table 'grasps'", e))?;
        let out = self
            .meta
            .objects
            .iter()
            .map(|o| (o.clone(), counts.remove(o).unwrap_or(0) as usize))
            .collect();
        if let Some((object, n)) = counts.into_iter().next() {
            return Err(Error::invalid(
                &self.path,
                "table 'grasps'",
                format!("{n} grasps are for object '{object}', which the meta does not list: the file is damaged"),
            ));
        }
        Ok(out)
    }

    /// Every grasp in the canonical order (objects in `meta().objects` order, then sample), `id`
    /// running from 1.
    pub fn grasps(&self) -> Result<Vec<StoredGrasp>> {
        let path = self.path.as_path();
        let counts = self.counts()?;
        let total = counts.iter().map(|(_, n)| n).sum();
        let sql = format!("SELECT {GRASP_COLUMNS} FROM grasps WHERE object = ?1 ORDER BY sample");
        let mut stmt = self
            .conn
            .prepare(&sql)
            .map_err(|e| read_error(path, "table 'grasps'", e))?;
        let reader = RowReader {
            file: path,
            meta: &self.meta,
        };
        let mut out = Vec::with_capacity(total);
        for object in &self.meta.objects {
            let mut rows = stmt
                .query([object])
                .map_err(|e| read_error(path, "table 'grasps'", e))?;
            while let Some(row) = rows.next().map_err(|e| read_error(path, "table 'grasps'", e))? {
                let id = out.len() as u64 + 1;
                out.push(StoredGrasp {
                    id,
                    record: reader.read(object, Some(id), row)?,
                });
            }
        }
        Ok(out)
    }

    /// The grasp with this id (see [`StoredGrasp::id`]).
    pub fn grasp(&self, id: u64) -> Result<StoredGrasp> {
        let path = self.path.as_path();
        let counts = self.counts()?;
        let total: usize = counts.iter().map(|(_, n)| n).sum();
        let unknown = || {
            Error::invalid(
                path,
                format!("grasp {id}"),
                if total == 0 {
                    "no such grasp: the database holds none".to_string()
                } else {
                    format!("no such grasp; ids run from 1 to {total}")
                },
            )
        };
        let mut offset = id.checked_sub(1).ok_or_else(unknown)?;
        for (object, n) in counts {
            if offset < n as u64 {
                let sql =
                    format!("SELECT {GRASP_COLUMNS} FROM grasps WHERE object = ?1 ORDER BY sample LIMIT 1 OFFSET ?2");
                let element = format!("grasp {id}");
                let mut stmt = self
                    .conn
                    .prepare(&sql)
                    .map_err(|e| read_error(path, element.as_str(), e))?;
                let mut rows = stmt
                    .query(params![object, offset as i64])
                    .map_err(|e| read_error(path, element.as_str(), e))?;
                let row = rows
                    .next()
                    .map_err(|e| read_error(path, element.as_str(), e))?
                    .ok_or_else(unknown)?;
                let record = RowReader {
                    file: path,
                    meta: &self.meta,
                }
                .read(&object, Some(id), row)?;
                return Ok(StoredGrasp { id, record });
            }
            offset -= n as u64;
        }
        Err(unknown())
    }

    /// A summary: version, hand, seed, totals, per-object epsilon statistics and a histogram.
    pub fn stats(&self) -> Result<Stats> {
        let path = self.path.as_path();
        let read = || -> rusqlite::Result<Vec<(String, i64, ValueOwned)>> {
            let mut stmt = self.conn.prepare("SELECT object, sample, epsilon FROM grasps")?;
            let rows = stmt.query_map([], |row| {
                let eps = match row.get_ref(2)? {
                    ValueRef::Real(v) => ValueOwned::Real(v),
                    other => ValueOwned::Other(other.data_type().to_string()),
                };
                Ok((row.get(0)?, row.get(1)?, eps))
            })?;
            rows.collect()
        };
        let rows = read().map_err(|e| read_error(path, "table 'grasps'", e))?;
        let mut per_object: BTreeMap<String, Vec<f64>> = BTreeMap::new();
        for (object, sample, eps) in rows {
            match eps {
                ValueOwned::Real(v) => per_object.entry(object).or_default().push(v),
                ValueOwned::Other(t) => {
                    return Err(Error::invalid(
                        path,
                        format!("grasp ({object}, sample {sample}), column 'epsilon'"),
                        format!("expected a float, found {t}"),
                    ));
                }
            }
        }
        let batches = batch_rows(&self.conn, path)?;
        let mut all = Vec::new();
        let mut objects = Vec::new();
        for name in &self.meta.objects {
            let mut eps = per_object.remove(name).unwrap_or_default();
            eps.sort_by(f64::total_cmp);
            all.extend_from_slice(&eps);
            objects.push(ObjectStats {
                name: name.clone(),
                grasps: eps.len(),
                batches: batches.keys().filter(|(o, _)| o == name).count(),
                epsilon: summarize(&eps),
            });
        }
        if let Some((object, eps)) = per_object.into_iter().next() {
            return Err(Error::invalid(
                path,
                "table 'grasps'",
                format!(
                    "{} grasps are for object '{object}', which the meta does not list: the file is damaged",
                    eps.len()
                ),
            ));
        }
        Ok(Stats {
            file: path.display().to_string(),
            schema_version: SCHEMA_VERSION,
            hand: self.meta.hand.clone(),
            seed: self.meta.seed,
            grasps: all.len(),
            batches: batches.len(),
            objects,
            epsilon_histogram: histogram(&all),
        })
    }

    /// Writes `grasps.csv` (`id,object,epsilon,volume,px,py,pz,qx,qy,qz,qw,dof_<name>...,
    /// joint_<name>...`) and `contacts.csv` (`grasp,x,y,z,nx,ny,nz`, hand frame, m; `grasp` is the
    /// id) into `dir`, creating it if needed.
    pub fn export(&self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|source| Error::Write {
            file: dir.to_path_buf(),
            source,
        })?;
        let grasps = self.grasps()?;
        let grasps_file = dir.join("grasps.csv");
        let contacts_file = dir.join("contacts.csv");
        let csv_error = |file: &Path| {
            let file = file.to_path_buf();
            move |e: csv::Error| {
                let source = match e.into_kind() {
                    csv::ErrorKind::Io(io) => io,
                    other => std::io::Error::other(format!("{other:?}")),
                };
                Error::Write {
                    file: file.clone(),
                    source,
                }
            }
        };
        let mut field = String::new();
        {
            let mut w = csv::Writer::from_path(&grasps_file).map_err(csv_error(&grasps_file))?;
            let mut header: Vec<String> = [
                "id", "object", "epsilon", "volume", "px", "py", "pz", "qx", "qy", "qz", "qw",
            ]
            .map(String::from)
            .into();
            header.extend(self.meta.dof_names.iter().map(|n| format!("dof_{n}")));
            header.extend(self.meta.joint_names.iter().map(|n| format!("joint_{n}")));
            w.write_record(&header).map_err(csv_error(&grasps_file))?;
            for g in &grasps {
                let r = &g.record;
                let mut put = |w: &mut csv::Writer<std::fs::File>, value: &dyn std::fmt::Display| {
                    field.clear();
                    let _ = write!(field, "{value}");
                    w.write_field(field.as_bytes())
                };
                let e = csv_error(&grasps_file);
                put(&mut w, &g.id).map_err(&e)?;
                put(&mut w, &r.object).map_err(&e)?;
                put(&mut w, &r.epsilon).map_err(&e)?;
                put(&mut w, &r.volume).map_err(&e)?;
                for v in r.pose.iter().chain(&r.dofs).chain(&r.joints) {
                    put(&mut w, v).map_err(&e)?;
                }
                w.write_record(None::<&[u8]>).map_err(&e)?;
            }
            w.flush().map_err(|source| Error::Write {
                file: grasps_file.clone(),
                source,
            })?;
        }
        {
            let mut w = csv::Writer::from_path(&contacts_file).map_err(csv_error(&contacts_file))?;
            let e = csv_error(&contacts_file);
            w.write_record(["grasp", "x", "y", "z", "nx", "ny", "nz"]).map_err(&e)?;
            for g in &grasps {
                for c in &g.record.contacts {
                    field.clear();
                    let _ = write!(field, "{}", g.id);
                    w.write_field(field.as_bytes()).map_err(&e)?;
                    for v in c.position.iter().chain(&c.normal) {
                        field.clear();
                        let _ = write!(field, "{v}");
                        w.write_field(field.as_bytes()).map_err(&e)?;
                    }
                    w.write_record(None::<&[u8]>).map_err(&e)?;
                }
            }
            w.flush().map_err(|source| Error::Write {
                file: contacts_file.clone(),
                source,
            })?;
        }
        Ok(())
    }
}

/// An epsilon cell of [`Store::stats`]'s query.
enum ValueOwned {
    Real(f64),
    Other(String),
}

/// Order statistics of sorted values; `None` if empty.
fn summarize(sorted: &[f64]) -> Option<EpsilonSummary> {
    let n = sorted.len();
    if n == 0 {
        return None;
    }
    let median = if n % 2 == 1 {
        sorted[n / 2]
    } else {
        (sorted[n / 2 - 1] + sorted[n / 2]) / 2.0
    };
    Some(EpsilonSummary {
        min: sorted[0],
        median,
        mean: sorted.iter().sum::<f64>() / n as f64,
        max: sorted[n - 1],
    })
}

/// [`HISTOGRAM_BINS`] equal bins from `min(0, smallest)` to the largest value.
fn histogram(values: &[f64]) -> Vec<HistogramBin> {
    let Some(max) = values.iter().copied().reduce(f64::max) else {
        return Vec::new();
    };
    let lo = values.iter().copied().fold(0.0, f64::min);
    let width = (max - lo) / HISTOGRAM_BINS as f64;
    if !(width > 0.0 && width.is_finite()) {
        return vec![HistogramBin {
            lo,
            hi: max,
            count: values.len(),
        }];
    }
    let mut bins: Vec<HistogramBin> = (0..HISTOGRAM_BINS)
        .map(|i| HistogramBin {
            lo: lo + width * i as f64,
            hi: if i + 1 == HISTOGRAM_BINS {
                max
            } else {
                lo + width * (i + 1) as f64
            },
            count: 0,
        })
        .collect();
    for v in values {
        // Float-to-int `as` saturates; the last bin takes the maximum.
        let i = (((v - lo) / width).floor() as usize).min(HISTOGRAM_BINS - 1);
        bins[i].count += 1;
    }
    bins
}

impl Stats {
    /// A plain text table of the summary.
    pub fn table(&self) -> String {
        self.table_with(&[])
    }

    /// [`Stats::table`] with more `(label, value)` lines in its header, after the store's own
    /// (what callers know of the file that the store keeps opaque, such as the planner's
    /// settings).
    pub fn table_with(&self, extra: &[(&str, String)]) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "file            {}", self.file);
        let _ = writeln!(s, "schema version  {}", self.schema_version);
        let _ = writeln!(s, "hand            {}", self.hand);
        let _ = writeln!(s, "seed            {}", self.seed);
        let _ = writeln!(s, "grasps          {}", self.grasps);
        let _ = writeln!(s, "batches         {}", self.batches);
        for (label, value) in extra {
            let _ = writeln!(s, "{label:<15} {value}");
        }
        let _ = writeln!(s);
        let width = self
            .objects
            .iter()
            .map(|o| o.name.len())
            .max()
            .unwrap_or(0)
            .max("object".len());
        let _ = writeln!(
            s,
            "{:<width$}  {:>7}  {:>7}  {:>10}  {:>10}  {:>10}  {:>10}",
            "object", "grasps", "batches", "eps min", "eps median", "eps mean", "eps max"
        );
        for o in &self.objects {
            let _ = write!(s, "{:<width$}  {:>7}  {:>7}", o.name, o.grasps, o.batches);
            match &o.epsilon {
                Some(e) => {
                    let _ = writeln!(
                        s,
                        "  {:>10.5}  {:>10.5}  {:>10.5}  {:>10.5}",
                        e.min, e.median, e.mean, e.max
                    );
                }
                None => {
                    let _ = writeln!(s, "  {:>10}  {:>10}  {:>10}  {:>10}", "-", "-", "-", "-");
                }
            }
        }
        let _ = writeln!(s);
        let _ = writeln!(s, "epsilon histogram");
        if self.epsilon_histogram.is_empty() {
            let _ = writeln!(s, "  (no grasps)");
        }
        let most = self.epsilon_histogram.iter().map(|b| b.count).max().unwrap_or(0).max(1);
        for (i, b) in self.epsilon_histogram.iter().enumerate() {
            let close = if i + 1 == self.epsilon_histogram.len() {
                ']'
            } else {
                ')'
            };
            let bar = "#".repeat((b.count * 40).div_ceil(most));
            let _ = writeln!(s, "  [{:.5}, {:.5}{close}  {:>7}  {bar}", b.lo, b.hi, b.count);
        }
        s
    }
}

// ---------------------------------------------------------------------------------------------
// Merge

/// Merges databases (shards, or partial builds) into `out`: the union of their batches and
/// grasps, one transaction per input. Every input must have the same meta (else the error names
/// the input and the first differing field); `out` is created if absent, and if it exists its meta
/// must match too. A batch already in `out` (or in an earlier input) is skipped after checking
/// that its grasps are bit-identical (else an error naming the input and the batch).
pub fn merge(out: &Path, inputs: &[PathBuf]) -> Result<MergeSummary> {
    let Some(first_path) = inputs.first() else {
        return Err(Error::invalid(out, "merge", "no input databases given"));
    };
    let canonical_out = std::fs::canonicalize(out).ok();
    let mut stores = Vec::with_capacity(inputs.len());
    for input in inputs {
        if canonical_out.is_some() && std::fs::canonicalize(input).ok() == canonical_out {
            return Err(Error::invalid(
                input,
                "merge",
                "is also the output; merge into another file",
            ));
        }
        stores.push(Store::open(input)?);
    }
    let meta = stores[0].meta.clone();
    for store in &stores[1..] {
        if let Some((field, was, first)) = meta_difference(&store.meta, &meta) {
            return Err(Error::invalid(
                &store.path,
                format!("meta field '{field}'"),
                format!(
                    "built with {field} {was}, but {} with {field} {first}: only databases of the same build merge",
                    first_path.display()
                ),
            ));
        }
    }
    let mut target = open_for_writing(out, &meta, "merge into another file, or inputs of the same build")?;
    let path = target.path.clone();
    let mut summary = MergeSummary {
        inputs: inputs.len(),
        batches_added: 0,
        grasps_added: 0,
    };
    for input in &stores {
        let wanted = batch_rows(&input.conn, &input.path)?;
        let in_batches: u64 = wanted.values().sum();
        let held = input.len()? as u64;
        if in_batches != held {
            return Err(Error::invalid(
                &input.path,
                "table 'batches'",
                format!("its batches count {in_batches} grasps, the grasps table holds {held}: the file is damaged"),
            ));
        }
        let tx = target
            .conn
            .transaction_with_behavior(TransactionBehavior::Immediate)
            .map_err(|e| write_error(&path, format!("merge {}", input.path.display()), e))?;
        let present = batch_rows(&tx, &path)?;
        let (mut batches, mut grasps) = (0, 0);
        for ((object, batch), count) in wanted {
            let records = batch_grasps(&input.conn, &input.path, &meta, &object, batch)?;
            if records.len() as u64 != count {
                return Err(Error::invalid(
                    &input.path,
                    format!("batch ({object}, {batch})"),
                    format!(
                        "its row says {count} grasps, the table holds {}: the file is damaged",
                        records.len()
                    ),
                ));
            }
            if present.contains_key(&(object.clone(), batch)) {
                let stored = batch_grasps(&tx, &path, &meta, &object, batch)?;
                if let Some(d) = batch_difference(&stored, &records) {
                    return Err(Error::invalid(
                        &input.path,
                        format!("batch ({object}, {batch})"),
                        format!(
                            "{} already holds this batch and {d}: the inputs are not of one deterministic build",
                            path.display()
                        ),
                    ));
                }
                continue;
            }
            for r in &records {
                validate_record(&input.path, &meta, &object, batch, r)?;
            }
            insert_batch(&tx, &path, &object, batch, &records)?;
            batches += 1;
            grasps += records.len();
        }
        tx.commit()
            .map_err(|e| write_error(&path, format!("merge {}", input.path.display()), e))?;
        summary.batches_added += batches;
        summary.grasps_added += grasps;
    }
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::{BufRead, BufReader};
    use std::process::{Command, Stdio};

    const OBJECTS: [&str; 3] = ["mug-m", "box-s", "ball-l"];
    const BATCH: u64 = 4;

    fn meta() -> BuildMeta {
        BuildMeta {
            hand: "barrett".into(),
            joint_names: vec!["spread".into(), "f1_prox".into(), "f1_dist".into()],
            dof_names: vec!["spread".into()],
            taxel_count: 5,
            objects: OBJECTS.map(String::from).into(),
            seed: 7,
            settings: r#"{"batch_size":4,"epsilon_min":0.01,"grasps_per_object":10}"#.into(),
        }
    }

    /// A deterministic pseudo-random f32 (any bit pattern but NaN, so odd values are covered).
    fn noise(state: &mut u64) -> f32 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let v = f32::from_bits((*state >> 32) as u32);
        if v.is_nan() { -0.0 } else { v }
    }

    fn record_with(meta: &BuildMeta, object: &str, sample: u64, contacts: usize) -> GraspRecord {
        let o = meta.objects.iter().position(|x| x == object).unwrap() as u64;
        let mut s = (o << 40) ^ sample ^ 0x9e37_79b9;
        let mut pose = [0.0; 7];
        pose.iter_mut().for_each(|p| *p = noise(&mut s));
        pose[1] = -0.0;
        pose[2] = f32::from_bits(1); // subnormal
        let mut taxels: Vec<f32> = (0..meta.taxel_count).map(|_| noise(&mut s)).collect();
        if let Some(t) = taxels.first_mut() {
            *t = f32::from_bits(0x7fc0_1234); // NaN with a payload: blobs keep every bit
        }
        GraspRecord {
            object: object.into(),
            sample,
            pose,
            joints: (0..meta.joint_names.len()).map(|_| noise(&mut s)).collect(),
            taxels,
            contacts: (0..contacts)
                .map(|_| RecordContact {
                    position: [noise(&mut s), noise(&mut s), noise(&mut s)],
                    normal: [noise(&mut s), -0.0, noise(&mut s)],
                })
                .collect(),
            dofs: (0..meta.dof_names.len()).map(|_| noise(&mut s)).collect(),
            epsilon: if sample.is_multiple_of(5) {
                -0.0
            } else {
                0.1 + 0.2 * sample as f64
            },
            volume: (sample as f64).sqrt() * 1e-300,
        }
    }

    fn record(object: &str, sample: u64) -> GraspRecord {
        record_with(&meta(), object, sample, (sample % 4) as usize)
    }

    /// The accepted grasps of a batch: the samples of the batch not divisible by 3.
    fn batch_of(object: &str, batch: u64) -> Vec<GraspRecord> {
        (batch * BATCH..(batch + 1) * BATCH)
            .filter(|s| s % 3 != 0)
            .map(|s| record(object, s))
            .collect()
    }

    fn same(a: &GraspRecord, b: &GraspRecord) -> bool {
        a.object == b.object && EncodedGrasp::new(a).same(&EncodedGrasp::new(b))
    }

    fn assert_same_grasps(a: &[StoredGrasp], b: &[StoredGrasp]) {
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(b) {
            assert_eq!(x.id, y.id);
            assert!(same(&x.record, &y.record), "grasp {} differs", x.id);
        }
    }

    /// A store holding the given batches of every object.
    fn build(path: &Path, batches: impl Iterator<Item = u64> + Clone) -> Store {
        let mut store = Store::create_or_open(path, &meta()).unwrap();
        for object in OBJECTS {
            for b in batches.clone() {
                store.commit_batch(object, b, &batch_of(object, b)).unwrap();
            }
        }
        store
    }

    fn message<T: std::fmt::Debug>(r: Result<T>) -> String {
        r.unwrap_err().to_string()
    }

    #[test]
    fn records_round_trip_bit_exact() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("exp.sqlite");
        let mut written = Vec::new();
        {
            let mut store = Store::create_or_open(&path, &meta()).unwrap();
            for b in 0..3 {
                let grasps = batch_of("box-s", b);
                store.commit_batch("box-s", b, &grasps).unwrap();
                written.extend(grasps);
            }
        }
        let store = Store::open(&path).unwrap();
        assert_eq!(store.meta(), &meta());
        let read = store.grasps().unwrap();
        assert_eq!(read.len(), written.len());
        assert!(written.iter().any(|r| r.epsilon.to_bits() == (-0.0f64).to_bits()));
        assert!(written.iter().any(|r| !r.contacts.is_empty()));
        for (g, r) in read.iter().zip(&written) {
            assert!(same(&g.record, r), "sample {} changed in the round trip", r.sample);
            assert_eq!(g.record.contacts.len(), r.contacts.len());
            assert_eq!(g.record.pose[1].to_bits(), (-0.0f32).to_bits());
        }
        assert_eq!(store.len().unwrap(), written.len());
    }

    #[test]
    fn canonical_order_and_ids() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("exp.sqlite");
        let mut store = Store::create_or_open(&path, &meta()).unwrap();
        // Committed out of order: objects reversed, batches descending.
        for object in OBJECTS.iter().rev() {
            for b in (0..3).rev() {
                store.commit_batch(object, b, &batch_of(object, b)).unwrap();
            }
        }
        let grasps = store.grasps().unwrap();
        let expected: Vec<(String, u64)> = OBJECTS
            .iter()
            .flat_map(|o| (0..3).flat_map(|b| batch_of(o, b)).map(|r| (r.object, r.sample)))
            .collect();
        let got: Vec<(String, u64)> = grasps
            .iter()
            .map(|g| (g.record.object.clone(), g.record.sample))
            .collect();
        assert_eq!(got, expected);
        for (i, g) in grasps.iter().enumerate() {
            assert_eq!(g.id, i as u64 + 1);
            let one = store.grasp(g.id).unwrap();
            assert_eq!(one.id, g.id);
            assert!(same(&one.record, &g.record));
        }
        let n = grasps.len() as u64;
        for bad in [0, n + 1, u64::MAX] {
            let m = message(store.grasp(bad));
            assert!(
                m.contains(&format!("grasp {bad}")) && m.contains("no such grasp"),
                "{m}"
            );
            assert!(m.contains(&path.display().to_string()), "{m}");
        }
    }

    #[test]
    fn committed_batches_and_commit_checks() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("exp.sqlite");
        let mut store = build(&path, [0, 2].into_iter());
        let expected: BTreeSet<(String, u64)> = OBJECTS
            .iter()
            .flat_map(|o| [0, 2].map(|b| (o.to_string(), b)))
            .collect();
        assert_eq!(store.committed_batches().unwrap(), expected);
        // An empty batch is committed too.
        store.commit_batch("mug-m", 5, &[]).unwrap();
        assert!(store.committed_batches().unwrap().contains(&("mug-m".to_string(), 5)));
        let len = store.len().unwrap();

        // Recommitting the same grasps (in another order) is a no-op.
        let mut again = batch_of("mug-m", 2);
        again.reverse();
        store.commit_batch("mug-m", 2, &again).unwrap();
        assert_eq!(store.len().unwrap(), len);
        // Different grasps for a committed batch are an error.
        let mut changed = batch_of("mug-m", 2);
        changed[0].joints[0] = f32::from_bits(changed[0].joints[0].to_bits() ^ 1);
        let m = message(store.commit_batch("mug-m", 2, &changed));
        assert!(m.contains("already committed") && m.contains("batch (mug-m, 2)"), "{m}");
        let m = message(store.commit_batch("mug-m", 2, &changed[1..]));
        assert!(m.contains("already committed"), "{m}");
        // -0.0 and 0.0 are different grasps.
        let mut zero = batch_of("mug-m", 2);
        let i = zero
            .iter()
            .position(|r| r.epsilon.to_bits() == (-0.0f64).to_bits())
            .unwrap();
        zero[i].epsilon = 0.0;
        assert!(store.commit_batch("mug-m", 2, &zero).is_err());

        // A sample stored by another batch.
        let m = message(store.commit_batch("mug-m", 9, &[record("mug-m", 1)]));
        assert!(m.contains("already stored") && m.contains("by batch 0"), "{m}");
        // Nothing of the failed batch stays.
        assert!(!store.committed_batches().unwrap().contains(&("mug-m".to_string(), 9)));
        assert_eq!(store.len().unwrap(), len);
        let m = message(store.commit_batch("mug-m", 9, &[record("mug-m", 40), record("mug-m", 40)]));
        assert!(m.contains("twice"), "{m}");
        let m = message(store.commit_batch("mug-m", 9, &[record("box-s", 40)]));
        assert!(m.contains("for object 'box-s'"), "{m}");
        let m = message(store.commit_batch("cup", 9, &[]));
        assert!(m.contains("not one of the database's objects"), "{m}");
        let mut short = record("mug-m", 40);
        short.joints.pop();
        let m = message(store.commit_batch("mug-m", 9, &[short]));
        assert!(m.contains("joint_names"), "{m}");
        let mut nan = record("mug-m", 40);
        nan.epsilon = f64::NAN;
        assert!(message(store.commit_batch("mug-m", 9, &[nan])).contains("finite"));
        let m = message(store.commit_batch("mug-m", 1 << 63, &[]));
        assert!(m.contains("too large"), "{m}");
        assert_eq!(store.len().unwrap(), len);

        // A batch failing midway (sample 7 is inserted, then 8 clashes with batch 2) leaves
        // nothing behind: one transaction.
        let m = message(store.commit_batch("mug-m", 9, &[record("mug-m", 8), record("mug-m", 7)]));
        assert!(m.contains("already stored") && m.contains("by batch 2"), "{m}");
        assert_eq!(store.len().unwrap(), len);
        assert!(
            !store
                .grasps()
                .unwrap()
                .iter()
                .any(|g| g.record.object == "mug-m" && g.record.sample == 7)
        );
        drop(store);
        let reopened = Store::open(&path).unwrap();
        assert_eq!(reopened.len().unwrap(), len);
        assert_eq!(reopened.committed_batches().unwrap().len(), expected.len() + 1);
    }

    #[test]
    fn reopen_with_other_meta_names_the_field() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("exp.sqlite");
        build(&path, 0..1);
        Store::create_or_open(&path, &meta()).unwrap();

        let mut other = meta();
        other.seed = 8;
        let m = message(Store::create_or_open(&path, &other));
        assert!(m.contains(&path.display().to_string()), "{m}");
        assert!(
            m.contains("built with seed 7, this build asks for seed 8: use another --out"),
            "{m}"
        );

        let mut other = meta();
        other.settings = r#"{"batch_size":8,"epsilon_min":0.01,"grasps_per_object":10}"#.into();
        let m = message(Store::create_or_open(&path, &other));
        assert!(
            m.contains("settings.batch_size 4") && m.contains("settings.batch_size 8"),
            "{m}"
        );
        // The same settings written differently are the same settings.
        let mut other = meta();
        other.settings = r#"{ "grasps_per_object": 10, "epsilon_min": 0.01, "batch_size": 4 }"#.into();
        Store::create_or_open(&path, &other).unwrap();

        let mut other = meta();
        other.objects.swap(0, 1);
        other.seed = 9;
        let m = message(Store::create_or_open(&path, &other));
        assert!(m.contains("'objects'") && !m.contains("seed"), "{m}");
        let mut other = meta();
        other.taxel_count = 6;
        assert!(message(Store::create_or_open(&path, &other)).contains("taxel_count 5"));
        let mut other = meta();
        other.hand = "armar".into();
        assert!(message(Store::create_or_open(&path, &other)).contains("built with hand barrett"));

        let mut twice = meta();
        twice.objects.push("mug-m".into());
        let m = message(Store::create_or_open(&dir.path().join("new.sqlite"), &twice));
        assert!(m.contains("listed twice"), "{m}");
    }

    #[test]
    fn files_that_are_not_ours() {
        let dir = tempfile::tempdir().unwrap();
        let hello = dir.path().join("hello.sqlite");
        std::fs::write(&hello, "hello").unwrap();
        for m in [
            message(Store::open(&hello)),
            message(Store::create_or_open(&hello, &meta())),
        ] {
            assert!(m.contains("is not a GraspLab experience database"), "{m}");
            assert!(m.contains(&hello.display().to_string()), "{m}");
        }
        assert_eq!(std::fs::read(&hello).unwrap(), b"hello");

        let missing = dir.path().join("missing.sqlite");
        let m = message(Store::open(&missing));
        assert!(
            m.contains("no such file") && m.contains(&missing.display().to_string()),
            "{m}"
        );
        assert!(!missing.exists());

        let foreign = dir.path().join("foreign.sqlite");
        Connection::open(&foreign)
            .unwrap()
            .execute_batch("CREATE TABLE foo (x); INSERT INTO foo VALUES (1);")
            .unwrap();
        for m in [
            message(Store::open(&foreign)),
            message(Store::create_or_open(&foreign, &meta())),
        ] {
            assert!(
                m.contains("SQLite database but is not a GraspLab experience database"),
                "{m}"
            );
            assert!(m.contains(&foreign.display().to_string()), "{m}");
        }
        let other_meta = dir.path().join("other-meta.sqlite");
        Connection::open(&other_meta)
            .unwrap()
            .execute_batch("CREATE TABLE meta (key, value); INSERT INTO meta VALUES ('schema_version', 1);")
            .unwrap();
        assert!(message(Store::open(&other_meta)).contains("is not a GraspLab experience database"));

        let empty = dir.path().join("empty.sqlite");
        std::fs::write(&empty, "").unwrap();
        assert!(message(Store::open(&empty)).contains("is not a GraspLab experience database"));
        // ...but a build may start in an empty file.
        Store::create_or_open(&empty, &meta()).unwrap();
        Store::open(&empty).unwrap();

        assert!(message(Store::open(dir.path())).contains("is a directory"));
        assert!(message(Store::create_or_open(dir.path(), &meta())).contains("is a directory"));
    }

    #[test]
    fn wrong_schema_version() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("exp.sqlite");
        build(&path, 0..1);
        Connection::open(&path)
            .unwrap()
            .execute("UPDATE meta SET value = '2' WHERE key = 'schema_version'", [])
            .unwrap();
        for m in [
            message(Store::open(&path)),
            message(Store::create_or_open(&path, &meta())),
        ] {
            assert!(m.contains(&path.display().to_string()), "{m}");
            assert!(m.contains("has schema version 2; this grasplab reads version 1"), "{m}");
        }
        // Even with tables of a future layout, the version is what the error says.
        Connection::open(&path)
            .unwrap()
            .execute_batch("DROP TABLE grasps")
            .unwrap();
        assert!(message(Store::open(&path)).contains("schema version 2"));
        Connection::open(&path)
            .unwrap()
            .execute("UPDATE meta SET value = 1 WHERE key = 'schema_version'", [])
            .unwrap();
        assert!(message(Store::open(&path)).contains("'grasps' table is missing"));
    }

    #[test]
    fn corrupt_blob_is_an_error_naming_grasp_and_column() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("exp.sqlite");
        build(&path, 0..2);
        let store = Store::open(&path).unwrap();
        let id = store
            .grasps()
            .unwrap()
            .iter()
            .find(|g| g.record.object == "box-s" && g.record.sample == 5)
            .unwrap()
            .id;
        drop(store);
        let raw = Connection::open(&path).unwrap();
        raw.execute(
            "UPDATE grasps SET taxels = x'0102' WHERE object = 'box-s' AND sample = 5",
            [],
        )
        .unwrap();
        let store = Store::open(&path).unwrap();
        for m in [message(store.grasps()), message(store.grasp(id))] {
            assert!(m.contains(&path.display().to_string()), "{m}");
            assert!(
                m.contains(&format!("grasp {id} (box-s, sample 5), column 'taxels'")),
                "{m}"
            );
            assert!(m.contains("2 bytes, expected 20 bytes"), "{m}");
        }
        raw.execute(
            "UPDATE grasps SET taxels = zeroblob(20), contacts = x'00000000' WHERE object = 'box-s' AND sample = 5",
            [],
        )
        .unwrap();
        assert!(message(store.grasps()).contains("column 'contacts'"));
        raw.execute(
            "UPDATE grasps SET contacts = x'', pose = 'text' WHERE object = 'box-s' AND sample = 5",
            [],
        )
        .unwrap();
        assert!(message(store.grasps()).contains("column 'pose'"));
        raw.execute(
            "UPDATE grasps SET pose = zeroblob(28), epsilon = 'x' WHERE object = 'box-s' AND sample = 5",
            [],
        )
        .unwrap();
        assert!(message(store.grasps()).contains("column 'epsilon'"));
        assert!(message(store.stats()).contains("column 'epsilon'"));
        raw.execute(
            "UPDATE grasps SET epsilon = 0.5 WHERE object = 'box-s' AND sample = 5",
            [],
        )
        .unwrap();
        store.grasps().unwrap();
        raw.execute(
            "UPDATE grasps SET object = 'cup' WHERE object = 'box-s' AND sample = 5",
            [],
        )
        .unwrap();
        assert!(message(store.grasps()).contains("object 'cup'"));
    }

    #[test]
    fn merged_shards_equal_one_build() {
        let dir = tempfile::tempdir().unwrap();
        let single = build(&dir.path().join("single.sqlite"), 0..6);
        let a = dir.path().join("a.sqlite");
        let b = dir.path().join("b.sqlite");
        // Shard a: even batches, shard b: odd ones plus batch 2 again.
        build(&a, (0..6).filter(|b| b % 2 == 0));
        build(&b, (0..6).filter(|b| b % 2 == 1 || *b == 2));
        let out = dir.path().join("merged").join("out.sqlite");
        std::fs::create_dir_all(out.parent().unwrap()).unwrap();
        let summary = merge(&out, &[a.clone(), b.clone()]).unwrap();
        let total = single.len().unwrap();
        assert_eq!(
            summary,
            MergeSummary {
                inputs: 2,
                batches_added: 18,
                grasps_added: total
            }
        );
        let merged = Store::open(&out).unwrap();
        assert_eq!(merged.meta(), single.meta());
        assert_eq!(merged.committed_batches().unwrap(), single.committed_batches().unwrap());
        assert_same_grasps(&merged.grasps().unwrap(), &single.grasps().unwrap());
        drop(merged);
        // Merging again adds nothing; into a database holding some batches, adds the rest.
        assert_eq!(merge(&out, &[b.clone(), a.clone()]).unwrap().batches_added, 0);
        let partial = dir.path().join("partial.sqlite");
        build(&partial, 0..1);
        let summary = merge(&partial, &[a.clone(), b.clone()]).unwrap();
        assert_eq!(summary.batches_added, 15);
        assert_same_grasps(
            &Store::open(&partial).unwrap().grasps().unwrap(),
            &single.grasps().unwrap(),
        );
        // The output may not be an input.
        assert!(message(merge(&a, std::slice::from_ref(&a))).contains("is also the output"));
        assert!(message(merge(&out, &[])).contains("no input"));
    }

    #[test]
    fn merge_rejects_mismatches() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.sqlite");
        let b = dir.path().join("b.sqlite");
        build(&a, 0..2);
        let mut other = meta();
        other.seed = 8;
        Store::create_or_open(&b, &other).unwrap();
        let out = dir.path().join("out.sqlite");
        let m = message(merge(&out, &[a.clone(), b.clone()]));
        assert!(m.contains(&b.display().to_string()) && m.contains("'seed'"), "{m}");
        assert!(m.contains("built with seed 8") && m.contains("with seed 7"), "{m}");
        assert!(!out.exists(), "nothing is written before the inputs are checked");

        // An existing output of another build.
        Store::create_or_open(&out, &other).unwrap();
        let m = message(merge(&out, std::slice::from_ref(&a)));
        assert!(m.contains(&out.display().to_string()) && m.contains("seed"), "{m}");

        // The same batch with different grasps.
        let c = dir.path().join("c.sqlite");
        let mut store = Store::create_or_open(&c, &meta()).unwrap();
        let mut changed = batch_of("mug-m", 1);
        changed[1].taxels[2] = 42.0;
        store.commit_batch("mug-m", 1, &changed).unwrap();
        // A new batch that the merge meets (and inserts) before the clashing one.
        store.commit_batch("ball-l", 7, &batch_of("ball-l", 7)).unwrap();
        drop(store);
        let out2 = dir.path().join("out2.sqlite");
        let m = message(merge(&out2, &[a.clone(), c.clone()]));
        assert!(
            m.contains(&c.display().to_string()) && m.contains("batch (mug-m, 1)"),
            "{m}"
        );
        assert!(m.contains("sample 5 differs"), "{m}");
        // The first input's transaction stays, the failing one adds nothing.
        let merged = Store::open(&out2).unwrap();
        assert_eq!(merged.len().unwrap(), Store::open(&a).unwrap().len().unwrap());
        assert_eq!(
            merged.committed_batches().unwrap(),
            Store::open(&a).unwrap().committed_batches().unwrap()
        );
    }

    #[test]
    fn export_writes_both_files() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("exp.sqlite");
        let store = build(&path, 0..2);
        let out = dir.path().join("export").join("deep");
        store.export(&out).unwrap();
        let grasps = store.grasps().unwrap();

        let mut r = csv::Reader::from_path(out.join("grasps.csv")).unwrap();
        let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
        let expected =
            "id,object,epsilon,volume,px,py,pz,qx,qy,qz,qw,dof_spread,joint_spread,joint_f1_prox,joint_f1_dist";
        assert_eq!(header.join(","), expected);
        let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
        assert_eq!(rows.len(), grasps.len());
        for (row, g) in rows.iter().zip(&grasps) {
            assert_eq!(row.len(), header.len());
            assert_eq!(row[0].parse::<u64>().unwrap(), g.id);
            assert_eq!(&row[1], g.record.object);
            assert_eq!(row[2].parse::<f64>().unwrap().to_bits(), g.record.epsilon.to_bits());
            assert_eq!(row[4].parse::<f32>().unwrap().to_bits(), g.record.pose[0].to_bits());
            assert_eq!(row[11].parse::<f32>().unwrap().to_bits(), g.record.dofs[0].to_bits());
            assert_eq!(row[14].parse::<f32>().unwrap().to_bits(), g.record.joints[2].to_bits());
        }

        let mut r = csv::Reader::from_path(out.join("contacts.csv")).unwrap();
        assert_eq!(
            r.headers().unwrap().iter().collect::<Vec<_>>(),
            ["grasp", "x", "y", "z", "nx", "ny", "nz"]
        );
        let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
        let contacts: Vec<(u64, RecordContact)> = grasps
            .iter()
            .flat_map(|g| g.record.contacts.iter().map(move |c| (g.id, *c)))
            .collect();
        assert!(!contacts.is_empty());
        assert_eq!(rows.len(), contacts.len());
        for (row, (id, c)) in rows.iter().zip(&contacts) {
            assert_eq!(row[0].parse::<u64>().unwrap(), *id);
            assert_eq!(row[3].parse::<f32>().unwrap().to_bits(), c.position[2].to_bits());
            assert_eq!(row[6].parse::<f32>().unwrap().to_bits(), c.normal[2].to_bits());
        }

        // A folder that cannot be created: the error names it.
        let blocked = dir.path().join("file");
        std::fs::write(&blocked, "x").unwrap();
        let m = message(store.export(&blocked.join("sub")));
        assert!(m.contains(&blocked.display().to_string()), "{m}");
    }

    #[test]
    fn stats_of_hand_made_epsilons() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("exp.sqlite");
        let mut store = Store::create_or_open(&path, &meta()).unwrap();
        let with = |object: &str, sample: u64, epsilon: f64| GraspRecord {
            epsilon,
            ..record(object, sample)
        };
        store
            .commit_batch("mug-m", 0, &[with("mug-m", 0, 0.25), with("mug-m", 1, 0.05)])
            .unwrap();
        store
            .commit_batch("mug-m", 1, &[with("mug-m", 4, 0.35), with("mug-m", 5, 0.15)])
            .unwrap();
        store.commit_batch("box-s", 0, &[with("box-s", 2, 1.0)]).unwrap();
        store.commit_batch("box-s", 1, &[]).unwrap();
        let stats = store.stats().unwrap();
        assert_eq!(stats.schema_version, 1);
        assert_eq!(stats.hand, "barrett");
        assert_eq!(stats.seed, 7);
        assert_eq!(stats.grasps, 5);
        assert_eq!(stats.batches, 4);
        let names: Vec<&str> = stats.objects.iter().map(|o| o.name.as_str()).collect();
        assert_eq!(names, OBJECTS);
        let mug = &stats.objects[0];
        assert_eq!((mug.grasps, mug.batches), (4, 2));
        let e = mug.epsilon.unwrap();
        assert_eq!((e.min, e.max), (0.05, 0.35));
        assert!((e.median - 0.2).abs() < 1e-12 && (e.mean - 0.2).abs() < 1e-12, "{e:?}");
        let bx = &stats.objects[1];
        assert_eq!((bx.grasps, bx.batches), (1, 2));
        assert_eq!(
            bx.epsilon.unwrap(),
            EpsilonSummary {
                min: 1.0,
                median: 1.0,
                mean: 1.0,
                max: 1.0
            }
        );
        assert_eq!((stats.objects[2].grasps, stats.objects[2].epsilon), (0, None));
        let counts: Vec<usize> = stats.epsilon_histogram.iter().map(|b| b.count).collect();
        assert_eq!(counts, [1, 1, 1, 1, 0, 0, 0, 0, 0, 1]);
        assert_eq!(stats.epsilon_histogram[0].lo, 0.0);
        assert_eq!(stats.epsilon_histogram[9].hi, 1.0);
        assert!((stats.epsilon_histogram[3].lo - 0.3).abs() < 1e-12);
        let median3 = summarize(&[1.0, 2.0, 7.0]).unwrap();
        assert_eq!((median3.median, median3.mean), (2.0, 10.0 / 3.0));

        let json = serde_json::to_value(&stats).unwrap();
        assert_eq!(json["grasps"], 5);
        assert_eq!(json["objects"][2]["epsilon"], serde_json::Value::Null);
        let table = stats.table();
        for needle in ["barrett", "mug-m", "box-s", "ball-l", "0.20000", "epsilon histogram"] {
            assert!(table.contains(needle), "{needle} missing from\n{table}");
        }

        let empty = Store::create_or_open(&dir.path().join("empty.sqlite"), &meta())
            .unwrap()
            .stats()
            .unwrap();
        assert!(empty.epsilon_histogram.is_empty());
        assert!(empty.table().contains("no grasps"));
        assert_eq!(
            histogram(&[0.0, 0.0]),
            vec![HistogramBin {
                lo: 0.0,
                hi: 0.0,
                count: 2
            }]
        );
    }

    const KILL_ENV: &str = "GRASPLAB_STORE_SIGKILL_DB";
    const KILL_BATCHES: u64 = 40;

    fn kill_meta() -> BuildMeta {
        BuildMeta {
            taxel_count: 2000,
            ..meta()
        }
    }

    /// Heavy batches (each ~0.5 MB), so the kill likely lands inside a transaction.
    fn kill_batch(object: &str, batch: u64) -> Vec<GraspRecord> {
        let m = kill_meta();
        (batch * 64..(batch + 1) * 64)
            .filter(|s| s % 7 != 0)
            .map(|s| record_with(&m, object, s, 3))
            .collect()
    }

    /// The child of `sigkill_keeps_committed_batches`: builds until it is killed.
    #[test]
    #[ignore = "run by sigkill_keeps_committed_batches"]
    fn sigkill_child() {
        let Some(path) = std::env::var_os(KILL_ENV) else { return };
        let mut store = Store::create_or_open(Path::new(&path), &kill_meta()).unwrap();
        let mut done = 0;
        for b in 0..KILL_BATCHES {
            for object in OBJECTS {
                store.commit_batch(object, b, &kill_batch(object, b)).unwrap();
                done += 1;
                println!("committed {done}");
            }
        }
        std::thread::sleep(Duration::from_secs(60));
    }

    #[test]
    fn sigkill_keeps_committed_batches_and_resume_matches() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("killed.sqlite");
        let mut child = Command::new(std::env::current_exe().unwrap())
            .args([
                "experience::store::tests::sigkill_child",
                "--exact",
                "--ignored",
                "--nocapture",
                "--test-threads=1",
            ])
            .env(KILL_ENV, &path)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
        let mut seen = 0;
        for line in lines.by_ref() {
            if let Some(n) = line.unwrap().strip_prefix("committed ") {
                seen = n.trim().parse::<u64>().unwrap();
                if seen >= 5 {
                    break;
                }
            }
        }
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        drop(lines);
        assert!(seen >= 5, "the child did not commit");

        // Every batch reported committed is there, complete; nothing partial is.
        let store = Store::open(&path).unwrap();
        let committed = store.committed_batches().unwrap();
        assert!(committed.len() as u64 >= seen, "{} < {seen}", committed.len());
        let expected: usize = committed.iter().map(|(o, b)| kill_batch(o, *b).len()).sum();
        println!(
            "killed after {seen} reported commits; {} batches committed of {}",
            committed.len(),
            KILL_BATCHES * 3
        );
        assert_eq!(store.len().unwrap(), expected);
        for (object, batch) in &committed {
            let stored = batch_grasps(&store.conn, &path, &kill_meta(), object, *batch).unwrap();
            assert!(batch_difference(&stored, &kill_batch(object, *batch)).is_none());
        }
        drop(store);

        // Resume: skip the committed batches; the result equals an uninterrupted build.
        let mut resumed = Store::create_or_open(&path, &kill_meta()).unwrap();
        let mut whole = Store::create_or_open(&dir.path().join("whole.sqlite"), &kill_meta()).unwrap();
        for b in 0..KILL_BATCHES {
            for object in OBJECTS {
                if !committed.contains(&(object.to_string(), b)) {
                    resumed.commit_batch(object, b, &kill_batch(object, b)).unwrap();
                }
                whole.commit_batch(object, b, &kill_batch(object, b)).unwrap();
            }
        }
        assert_same_grasps(&resumed.grasps().unwrap(), &whole.grasps().unwrap());
        assert_eq!(resumed.committed_batches().unwrap(), whole.committed_batches().unwrap());
    }

    /// `cargo test --lib experience::store::tests::grasps_timing -- --ignored --nocapture`
    #[test]
    #[ignore = "timing"]
    fn grasps_timing() {
        let n: u64 = std::env::var("GRASPLAB_TIMING_N")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(20_000);
        let m = BuildMeta {
            joint_names: (0..8).map(|i| format!("j{i}")).collect(),
            taxel_count: 96,
            objects: vec!["mug-m".into()],
            ..meta()
        };
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("timing.sqlite");
        let mut store = Store::create_or_open(&path, &m).unwrap();
        let t = std::time::Instant::now();
        for b in 0..n / 100 {
            let batch: Vec<GraspRecord> = (b * 100..(b + 1) * 100)
                .map(|s| record_with(&m, "mug-m", s, 12))
                .collect();
            store.commit_batch("mug-m", b, &batch).unwrap();
        }
        let write = t.elapsed();
        drop(store);
        let store = Store::open(&path).unwrap();
        let t = std::time::Instant::now();
        let grasps = store.grasps().unwrap();
        let read = t.elapsed();
        assert_eq!(grasps.len() as u64, n / 100 * 100);
        let t = std::time::Instant::now();
        store.export(&dir.path().join("csv")).unwrap();
        let export = t.elapsed();
        let size = std::fs::metadata(&path).unwrap().len();
        println!(
            "{} grasps (96 taxels, 8 joints, 12 contacts): commit {write:?} (batches of 100), grasps() {read:?}, \
             export {export:?}, file {:.1} MB",
            grasps.len(),
            size as f64 / 1e6
        );
    }
}
