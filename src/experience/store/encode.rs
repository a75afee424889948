//! Grasps as table rows: little-endian `f32` blobs, and the reader that checks every column.

use super::*;

// ---------------------------------------------------------------------------------------------
// Encoding

pub(super) fn encode_f32s(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

pub(super) fn encode_contacts(contacts: &[RecordContact]) -> Vec<u8> {
    contacts
        .iter()
        .flat_map(|c| c.position.iter().chain(&c.normal))
        .flat_map(|v| v.to_le_bytes())
        .collect()
}

pub(super) fn decode_f32s(bytes: &[u8]) -> Vec<f32> {
    bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect()
}

/// A grasp as its table row (less object and batch).
pub(super) struct EncodedGrasp {
    pub(super) sample: i64,
    pub(super) epsilon: f64,
    pub(super) volume: f64,
    pub(super) pose: Vec<u8>,
    pub(super) joints: Vec<u8>,
    pub(super) taxels: Vec<u8>,
    pub(super) dofs: Vec<u8>,
    pub(super) contacts: Vec<u8>,
}

impl EncodedGrasp {
    pub(super) fn new(r: &GraspRecord) -> Self {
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
    pub(super) fn same(&self, other: &Self) -> bool {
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
pub(super) struct RowReader<'a> {
    pub(super) file: &'a Path,
    pub(super) meta: &'a BuildMeta,
}

impl RowReader<'_> {
    pub(super) fn read(&self, object: &str, id: Option<u64>, row: &rusqlite::Row<'_>) -> Result<GraspRecord> {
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
