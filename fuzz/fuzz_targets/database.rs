#![no_main]
//! An experience database file (SQLite): the bytes are written to a temporary file and opened
//! with `Store::open`; a file that opens is read in full (stats, every grasp, grasp 1). Every
//! step may fail with an error, none may panic.
use std::path::PathBuf;
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;

/// One file per fuzzing process, rewritten for every input.
fn file() -> &'static PathBuf {
    static FILE: OnceLock<PathBuf> = OnceLock::new();
    FILE.get_or_init(|| std::env::temp_dir().join(format!("grasplab-fuzz-{}.db", std::process::id())))
}

/// Removes the file and the `-wal`, `-shm` and `-journal` files SQLite may leave beside it, so
/// that no input sees what an earlier one left.
fn clean(path: &std::path::Path) {
    for suffix in ["", "-wal", "-shm", "-journal"] {
        let mut p = path.as_os_str().to_owned();
        p.push(suffix);
        let _ = std::fs::remove_file(PathBuf::from(p));
    }
}

fuzz_target!(|data: &[u8]| {
    let path = file();
    clean(path);
    std::fs::write(path, data).expect("write the temporary database file");
    if let Ok(store) = grasplab::experience::store::Store::open(path) {
        let _ = store.len();
        if let Ok(stats) = store.stats() {
            let _ = stats.table();
        }
        let _ = store.grasps();
        let _ = store.grasp(1);
    }
    clean(path);
});
