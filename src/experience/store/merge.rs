//! Joining shards or partial builds into one database (`db merge`).

use super::*;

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
