//! Writing files: one CSV record, one whole file named in any error. The lowest room but
//! `error`: the model, the skin, the stability datasets and the reports all write through it.

use std::path::Path;

use crate::error::{Error, Result};

/// One CSV record with its newline, each field quoted where it needs it (a comma, a quote or a
/// newline in a URDF link name, say), by the `csv` crate.
pub fn csv_record<I, T>(fields: I) -> String
where
    I: IntoIterator<Item = T>,
    T: AsRef<[u8]>,
{
    let mut w = csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new());
    // Writing into memory cannot fail.
    let _ = w.write_record(fields);
    let bytes = w.into_inner().unwrap_or_default();
    String::from_utf8(bytes).unwrap_or_default()
}

/// Write one file, naming it in any error.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    std::fs::write(path, bytes).map_err(|source| Error::Write {
        file: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_fields_with_commas_and_quotes_are_quoted() {
        assert_eq!(csv_record(["a,b", "c\"d", "e"]), "\"a,b\",\"c\"\"d\",e\n");
        assert_eq!(csv_record(["1", "2.5"]), "1,2.5\n");
    }
}
