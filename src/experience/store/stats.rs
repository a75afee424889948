//! A database's summary (`db stats`) and its export to CSV and JSON (`db export`).

use super::*;

impl Store {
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
pub(super) enum ValueOwned {
    Real(f64),
    Other(String),
}

/// Order statistics of sorted values; `None` if empty.
pub(super) fn summarize(sorted: &[f64]) -> Option<EpsilonSummary> {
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
pub(super) fn histogram(values: &[f64]) -> Vec<HistogramBin> {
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
