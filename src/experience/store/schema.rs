//! The schema, opening a file, and the checks that it is ours, of our version and built as asked.

use super::*;

pub(super) const SCHEMA: &str = "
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

/// The first field in which `stored` (the file's) and `wanted` differ, as
/// `(field, stored value, wanted value)`.
pub(super) fn meta_difference(stored: &BuildMeta, wanted: &BuildMeta) -> Option<(String, String, String)> {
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
pub(super) fn json_difference(
    path: &str,
    a: &serde_json::Value,
    b: &serde_json::Value,
) -> Option<(String, String, String)> {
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
// Opening

/// The names of the tables in the file; the first read, so it is where a non-database shows.
pub(super) fn table_names(conn: &Connection, path: &Path) -> Result<BTreeSet<String>> {
    let read = || -> rusqlite::Result<BTreeSet<String>> {
        let mut stmt = conn.prepare("SELECT name FROM sqlite_master WHERE type = 'table'")?;
        let names = stmt.query_map([], |row| row.get::<_, String>(0))?;
        names.collect()
    };
    read().map_err(|e| read_error(path, "file", e))
}

/// One `meta` value (text or integer) as text; `None` if the key is absent.
pub(super) fn meta_value(conn: &Connection, path: &Path, key: &str) -> Result<Option<String>> {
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
pub(super) fn check_ours(conn: &Connection, path: &Path, tables: &BTreeSet<String>) -> Result<BuildMeta> {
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
pub(super) fn check_new_meta(path: &Path, meta: &BuildMeta) -> Result<()> {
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
pub(super) fn with_samples(meta: &BuildMeta, samples: u64) -> BuildMeta {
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
pub(super) type MetaDifference = fn(&BuildMeta, &BuildMeta) -> Option<(String, String, String)>;

/// [`meta_difference`] for a build that grows: the samples per object may differ.
pub(super) fn difference_but_samples(stored: &BuildMeta, wanted: &BuildMeta) -> Option<(String, String, String)> {
    meta_difference(&with_samples(stored, 0), &with_samples(wanted, 0))
}

/// Opens `path` for writing: creates it with `meta`, or checks that it holds `meta`
/// (`hint` ends the error for a differing meta).
pub(super) fn open_for_writing(path: &Path, meta: &BuildMeta, hint: &str) -> Result<Store> {
    open_for_writing_with(path, meta, hint, meta_difference)
}

/// [`open_for_writing`], with `difference` deciding whether the stored meta is the one wanted.
pub(super) fn open_for_writing_with(
    path: &Path,
    meta: &BuildMeta,
    hint: &str,
    difference: MetaDifference,
) -> Result<Store> {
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
pub(super) fn set_durability(conn: &Connection, path: &Path) -> Result<()> {
    conn.pragma_update_and_check(None, "journal_mode", "WAL", |row| row.get::<_, String>(0))
        .map_err(|e| write_error(path, "journal_mode=WAL", e))?;
    conn.pragma_update(None, "synchronous", "NORMAL")
        .map_err(|e| write_error(path, "synchronous=NORMAL", e))
}
