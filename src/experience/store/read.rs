//! Reading: opening a database, its grasps in the canonical order, one grasp by id.

use super::*;

impl Store {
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
}
