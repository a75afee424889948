//! Inputs the fuzz targets (`fuzz/`) crashed on, kept so that the normal test run covers them.
//! Each file in `tests/fuzz_inputs/` is named after its target; each must give an error or a
//! result, never a panic.

use std::path::Path;

use grasplab::model::mesh::SearchPath;
use grasplab::model::urdf::Kinematics;

fn inputs(target: &str) -> Vec<std::path::PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz_inputs");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with(&format!("{target}-"))
        })
        .collect();
    files.sort();
    files
}

/// As the `urdf` target does: any text, no mesh search path.
fn parse_urdf(text: &str) -> Result<Kinematics, grasplab::Error> {
    Kinematics::parse(text, Path::new("fuzz.urdf"), None, &SearchPath::default())
}

#[test]
fn urdf_crash_inputs_give_errors() {
    let files = inputs("urdf");
    assert!(!files.is_empty());
    for f in files {
        let bytes = std::fs::read(&f).unwrap();
        let text = String::from_utf8_lossy(&bytes);
        let err = parse_urdf(&text)
            .err()
            .unwrap_or_else(|| panic!("{}: expected an error", f.display()));
        assert!(err.to_string().contains("fuzz.urdf"), "{}: {err}", f.display());
    }
}

/// The crash found at 902,253 executions, reduced: an element with the reserved prefix `xmlns`
/// made GraspLab declare `xmlns:xmlns` on `<robot>` (as for any undeclared prefix), and RustyXML
/// (under urdf-rs) panicked on it. Now the element is an unknown one, ignored as ROS tools do.
#[test]
fn an_element_with_the_xmlns_prefix_is_ignored() {
    for text in [
        r#"<robot name="r"><xmlns:a/><link name="b"/></robot>"#,
        r#"<robot name="r"><link name="b"><xmlns:a/></link></robot>"#,
    ] {
        let k = parse_urdf(text).unwrap_or_else(|e| panic!("{text}: {e}"));
        assert_eq!(k.links().len(), 1, "{text}");
    }
}
