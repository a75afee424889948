//! Writing: a build's batches, each with its grasps in one transaction.

use super::*;

// ---------------------------------------------------------------------------------------------
// Batches (shared by commit_batch and merge)

pub(super) fn sql_i64(path: &Path, element: &str, value: u64) -> Result<i64> {
    i64::try_from(value)
        .map_err(|_| Error::invalid(path, element, format!("{value} is too large (at most {})", i64::MAX)))
}

/// Checks a record against the meta before it is written.
pub(super) fn validate_record(path: &Path, meta: &BuildMeta, object: &str, batch: u64, r: &GraspRecord) -> Result<()> {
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
pub(super) fn batch_rows(conn: &Connection, path: &Path) -> Result<BTreeMap<(String, u64), u64>> {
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
pub(super) fn batch_grasps(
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
pub(super) fn batch_difference(stored: &[GraspRecord], given: &[GraspRecord]) -> Option<String> {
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
pub(super) fn insert_batch(
    conn: &Connection,
    path: &Path,
    object: &str,
    batch: u64,
    grasps: &[GraspRecord],
) -> Result<()> {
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

impl Store {
    /// Opens the database a build writes into: a new (or empty) file gets the schema and `meta`;
    /// an existing one must be an experience database of [`SCHEMA_VERSION`] built with exactly
    /// `meta`, else the error names the file and the first differing field.
    pub fn create_or_open(path: &Path, meta: &BuildMeta) -> Result<Store> {
        open_for_writing(path, meta, "use another --out or the same settings")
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
}
