//! Growing a build to more poses per object (`db build --grasps`).

use super::*;

impl Store {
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
}
