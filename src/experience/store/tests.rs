//! The store's tests: round trips, canonical order, checks, merging, export, SIGKILL.

use super::stats::{histogram, summarize};
use super::*;
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

const OBJECTS: [&str; 3] = ["mug-m", "box-s", "ball-l"];
const BATCH: u64 = 4;

fn meta() -> BuildMeta {
    BuildMeta {
        hand: "barrett".into(),
        joint_names: vec!["spread".into(), "f1_prox".into(), "f1_dist".into()],
        dof_names: vec!["spread".into()],
        taxel_count: 5,
        objects: OBJECTS.map(String::from).into(),
        seed: 7,
        settings: r#"{"batch_size":4,"epsilon_min":0.01,"grasps_per_object":10}"#.into(),
    }
}

/// A deterministic pseudo-random f32 (any bit pattern but NaN, so odd values are covered).
fn noise(state: &mut u64) -> f32 {
    *state = state
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let v = f32::from_bits((*state >> 32) as u32);
    if v.is_nan() { -0.0 } else { v }
}

fn record_with(meta: &BuildMeta, object: &str, sample: u64, contacts: usize) -> GraspRecord {
    let o = meta.objects.iter().position(|x| x == object).unwrap() as u64;
    let mut s = (o << 40) ^ sample ^ 0x9e37_79b9;
    let mut pose = [0.0; 7];
    pose.iter_mut().for_each(|p| *p = noise(&mut s));
    pose[1] = -0.0;
    pose[2] = f32::from_bits(1); // subnormal
    let mut taxels: Vec<f32> = (0..meta.taxel_count).map(|_| noise(&mut s)).collect();
    if let Some(t) = taxels.first_mut() {
        *t = f32::from_bits(0x7fc0_1234); // NaN with a payload: blobs keep every bit
    }
    GraspRecord {
        object: object.into(),
        sample,
        pose,
        joints: (0..meta.joint_names.len()).map(|_| noise(&mut s)).collect(),
        taxels,
        contacts: (0..contacts)
            .map(|_| RecordContact {
                position: [noise(&mut s), noise(&mut s), noise(&mut s)],
                normal: [noise(&mut s), -0.0, noise(&mut s)],
            })
            .collect(),
        dofs: (0..meta.dof_names.len()).map(|_| noise(&mut s)).collect(),
        epsilon: if sample.is_multiple_of(5) {
            -0.0
        } else {
            0.1 + 0.2 * sample as f64
        },
        volume: (sample as f64).sqrt() * 1e-300,
    }
}

fn record(object: &str, sample: u64) -> GraspRecord {
    record_with(&meta(), object, sample, (sample % 4) as usize)
}

/// The accepted grasps of a batch: the samples of the batch not divisible by 3.
fn batch_of(object: &str, batch: u64) -> Vec<GraspRecord> {
    (batch * BATCH..(batch + 1) * BATCH)
        .filter(|s| s % 3 != 0)
        .map(|s| record(object, s))
        .collect()
}

fn same(a: &GraspRecord, b: &GraspRecord) -> bool {
    a.object == b.object && EncodedGrasp::new(a).same(&EncodedGrasp::new(b))
}

fn assert_same_grasps(a: &[StoredGrasp], b: &[StoredGrasp]) {
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        assert_eq!(x.id, y.id);
        assert!(same(&x.record, &y.record), "grasp {} differs", x.id);
    }
}

/// A store holding the given batches of every object.
fn build(path: &Path, batches: impl Iterator<Item = u64> + Clone) -> Store {
    let mut store = Store::create_or_open(path, &meta()).unwrap();
    for object in OBJECTS {
        for b in batches.clone() {
            store.commit_batch(object, b, &batch_of(object, b)).unwrap();
        }
    }
    store
}

fn message<T: std::fmt::Debug>(r: Result<T>) -> String {
    r.unwrap_err().to_string()
}

#[test]
fn records_round_trip_bit_exact() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("exp.sqlite");
    let mut written = Vec::new();
    {
        let mut store = Store::create_or_open(&path, &meta()).unwrap();
        for b in 0..3 {
            let grasps = batch_of("box-s", b);
            store.commit_batch("box-s", b, &grasps).unwrap();
            written.extend(grasps);
        }
    }
    let store = Store::open(&path).unwrap();
    assert_eq!(store.meta(), &meta());
    let read = store.grasps().unwrap();
    assert_eq!(read.len(), written.len());
    assert!(written.iter().any(|r| r.epsilon.to_bits() == (-0.0f64).to_bits()));
    assert!(written.iter().any(|r| !r.contacts.is_empty()));
    for (g, r) in read.iter().zip(&written) {
        assert!(same(&g.record, r), "sample {} changed in the round trip", r.sample);
        assert_eq!(g.record.contacts.len(), r.contacts.len());
        assert_eq!(g.record.pose[1].to_bits(), (-0.0f32).to_bits());
    }
    assert_eq!(store.len().unwrap(), written.len());
}

#[test]
fn canonical_order_and_ids() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("exp.sqlite");
    let mut store = Store::create_or_open(&path, &meta()).unwrap();
    // Committed out of order: objects reversed, batches descending.
    for object in OBJECTS.iter().rev() {
        for b in (0..3).rev() {
            store.commit_batch(object, b, &batch_of(object, b)).unwrap();
        }
    }
    let grasps = store.grasps().unwrap();
    let expected: Vec<(String, u64)> = OBJECTS
        .iter()
        .flat_map(|o| (0..3).flat_map(|b| batch_of(o, b)).map(|r| (r.object, r.sample)))
        .collect();
    let got: Vec<(String, u64)> = grasps
        .iter()
        .map(|g| (g.record.object.clone(), g.record.sample))
        .collect();
    assert_eq!(got, expected);
    for (i, g) in grasps.iter().enumerate() {
        assert_eq!(g.id, i as u64 + 1);
        let one = store.grasp(g.id).unwrap();
        assert_eq!(one.id, g.id);
        assert!(same(&one.record, &g.record));
    }
    let n = grasps.len() as u64;
    for bad in [0, n + 1, u64::MAX] {
        let m = message(store.grasp(bad));
        assert!(
            m.contains(&format!("grasp {bad}")) && m.contains("no such grasp"),
            "{m}"
        );
        assert!(m.contains(&path.display().to_string()), "{m}");
    }
}

#[test]
fn committed_batches_and_commit_checks() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("exp.sqlite");
    let mut store = build(&path, [0, 2].into_iter());
    let expected: BTreeSet<(String, u64)> = OBJECTS
        .iter()
        .flat_map(|o| [0, 2].map(|b| (o.to_string(), b)))
        .collect();
    assert_eq!(store.committed_batches().unwrap(), expected);
    // An empty batch is committed too.
    store.commit_batch("mug-m", 5, &[]).unwrap();
    assert!(store.committed_batches().unwrap().contains(&("mug-m".to_string(), 5)));
    let len = store.len().unwrap();

    // Recommitting the same grasps (in another order) is a no-op.
    let mut again = batch_of("mug-m", 2);
    again.reverse();
    store.commit_batch("mug-m", 2, &again).unwrap();
    assert_eq!(store.len().unwrap(), len);
    // Different grasps for a committed batch are an error.
    let mut changed = batch_of("mug-m", 2);
    changed[0].joints[0] = f32::from_bits(changed[0].joints[0].to_bits() ^ 1);
    let m = message(store.commit_batch("mug-m", 2, &changed));
    assert!(m.contains("already committed") && m.contains("batch (mug-m, 2)"), "{m}");
    let m = message(store.commit_batch("mug-m", 2, &changed[1..]));
    assert!(m.contains("already committed"), "{m}");
    // -0.0 and 0.0 are different grasps.
    let mut zero = batch_of("mug-m", 2);
    let i = zero
        .iter()
        .position(|r| r.epsilon.to_bits() == (-0.0f64).to_bits())
        .unwrap();
    zero[i].epsilon = 0.0;
    assert!(store.commit_batch("mug-m", 2, &zero).is_err());

    // A sample stored by another batch.
    let m = message(store.commit_batch("mug-m", 9, &[record("mug-m", 1)]));
    assert!(m.contains("already stored") && m.contains("by batch 0"), "{m}");
    // Nothing of the failed batch stays.
    assert!(!store.committed_batches().unwrap().contains(&("mug-m".to_string(), 9)));
    assert_eq!(store.len().unwrap(), len);
    let m = message(store.commit_batch("mug-m", 9, &[record("mug-m", 40), record("mug-m", 40)]));
    assert!(m.contains("twice"), "{m}");
    let m = message(store.commit_batch("mug-m", 9, &[record("box-s", 40)]));
    assert!(m.contains("for object 'box-s'"), "{m}");
    let m = message(store.commit_batch("cup", 9, &[]));
    assert!(m.contains("not one of the database's objects"), "{m}");
    let mut short = record("mug-m", 40);
    short.joints.pop();
    let m = message(store.commit_batch("mug-m", 9, &[short]));
    assert!(m.contains("joint_names"), "{m}");
    let mut nan = record("mug-m", 40);
    nan.epsilon = f64::NAN;
    assert!(message(store.commit_batch("mug-m", 9, &[nan])).contains("finite"));
    let m = message(store.commit_batch("mug-m", 1 << 63, &[]));
    assert!(m.contains("too large"), "{m}");
    assert_eq!(store.len().unwrap(), len);

    // A batch failing midway (sample 7 is inserted, then 8 clashes with batch 2) leaves
    // nothing behind: one transaction.
    let m = message(store.commit_batch("mug-m", 9, &[record("mug-m", 8), record("mug-m", 7)]));
    assert!(m.contains("already stored") && m.contains("by batch 2"), "{m}");
    assert_eq!(store.len().unwrap(), len);
    assert!(
        !store
            .grasps()
            .unwrap()
            .iter()
            .any(|g| g.record.object == "mug-m" && g.record.sample == 7)
    );
    drop(store);
    let reopened = Store::open(&path).unwrap();
    assert_eq!(reopened.len().unwrap(), len);
    assert_eq!(reopened.committed_batches().unwrap().len(), expected.len() + 1);
}

#[test]
fn reopen_with_other_meta_names_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("exp.sqlite");
    build(&path, 0..1);
    Store::create_or_open(&path, &meta()).unwrap();

    let mut other = meta();
    other.seed = 8;
    let m = message(Store::create_or_open(&path, &other));
    assert!(m.contains(&path.display().to_string()), "{m}");
    assert!(
        m.contains("built with seed 7, this build asks for seed 8: use another --out"),
        "{m}"
    );

    let mut other = meta();
    other.settings = r#"{"batch_size":8,"epsilon_min":0.01,"grasps_per_object":10}"#.into();
    let m = message(Store::create_or_open(&path, &other));
    assert!(
        m.contains("settings.batch_size 4") && m.contains("settings.batch_size 8"),
        "{m}"
    );
    // The same settings written differently are the same settings.
    let mut other = meta();
    other.settings = r#"{ "grasps_per_object": 10, "epsilon_min": 0.01, "batch_size": 4 }"#.into();
    Store::create_or_open(&path, &other).unwrap();

    let mut other = meta();
    other.objects.swap(0, 1);
    other.seed = 9;
    let m = message(Store::create_or_open(&path, &other));
    assert!(m.contains("'objects'") && !m.contains("seed"), "{m}");
    let mut other = meta();
    other.taxel_count = 6;
    assert!(message(Store::create_or_open(&path, &other)).contains("taxel_count 5"));
    let mut other = meta();
    other.hand = "armar".into();
    assert!(message(Store::create_or_open(&path, &other)).contains("built with hand barrett"));

    let mut twice = meta();
    twice.objects.push("mug-m".into());
    let m = message(Store::create_or_open(&dir.path().join("new.sqlite"), &twice));
    assert!(m.contains("listed twice"), "{m}");
}

#[test]
fn files_that_are_not_ours() {
    let dir = tempfile::tempdir().unwrap();
    let hello = dir.path().join("hello.sqlite");
    std::fs::write(&hello, "hello").unwrap();
    for m in [
        message(Store::open(&hello)),
        message(Store::create_or_open(&hello, &meta())),
    ] {
        assert!(m.contains("is not a GraspLab experience database"), "{m}");
        assert!(m.contains(&hello.display().to_string()), "{m}");
    }
    assert_eq!(std::fs::read(&hello).unwrap(), b"hello");

    let missing = dir.path().join("missing.sqlite");
    let m = message(Store::open(&missing));
    assert!(
        m.contains("no such file") && m.contains(&missing.display().to_string()),
        "{m}"
    );
    assert!(!missing.exists());

    let foreign = dir.path().join("foreign.sqlite");
    Connection::open(&foreign)
        .unwrap()
        .execute_batch("CREATE TABLE foo (x); INSERT INTO foo VALUES (1);")
        .unwrap();
    for m in [
        message(Store::open(&foreign)),
        message(Store::create_or_open(&foreign, &meta())),
    ] {
        assert!(
            m.contains("SQLite database but is not a GraspLab experience database"),
            "{m}"
        );
        assert!(m.contains(&foreign.display().to_string()), "{m}");
    }
    let other_meta = dir.path().join("other-meta.sqlite");
    Connection::open(&other_meta)
        .unwrap()
        .execute_batch("CREATE TABLE meta (key, value); INSERT INTO meta VALUES ('schema_version', 1);")
        .unwrap();
    assert!(message(Store::open(&other_meta)).contains("is not a GraspLab experience database"));

    let empty = dir.path().join("empty.sqlite");
    std::fs::write(&empty, "").unwrap();
    assert!(message(Store::open(&empty)).contains("is not a GraspLab experience database"));
    // ...but a build may start in an empty file.
    Store::create_or_open(&empty, &meta()).unwrap();
    Store::open(&empty).unwrap();

    assert!(message(Store::open(dir.path())).contains("is a directory"));
    assert!(message(Store::create_or_open(dir.path(), &meta())).contains("is a directory"));
}

#[test]
fn wrong_schema_version() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("exp.sqlite");
    build(&path, 0..1);
    Connection::open(&path)
        .unwrap()
        .execute("UPDATE meta SET value = '2' WHERE key = 'schema_version'", [])
        .unwrap();
    for m in [
        message(Store::open(&path)),
        message(Store::create_or_open(&path, &meta())),
    ] {
        assert!(m.contains(&path.display().to_string()), "{m}");
        assert!(m.contains("has schema version 2; this grasplab reads version 1"), "{m}");
    }
    // Even with tables of a future layout, the version is what the error says.
    Connection::open(&path)
        .unwrap()
        .execute_batch("DROP TABLE grasps")
        .unwrap();
    assert!(message(Store::open(&path)).contains("schema version 2"));
    Connection::open(&path)
        .unwrap()
        .execute("UPDATE meta SET value = 1 WHERE key = 'schema_version'", [])
        .unwrap();
    assert!(message(Store::open(&path)).contains("'grasps' table is missing"));
}

#[test]
fn corrupt_blob_is_an_error_naming_grasp_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("exp.sqlite");
    build(&path, 0..2);
    let store = Store::open(&path).unwrap();
    let id = store
        .grasps()
        .unwrap()
        .iter()
        .find(|g| g.record.object == "box-s" && g.record.sample == 5)
        .unwrap()
        .id;
    drop(store);
    let raw = Connection::open(&path).unwrap();
    raw.execute(
        "UPDATE grasps SET taxels = x'0102' WHERE object = 'box-s' AND sample = 5",
        [],
    )
    .unwrap();
    let store = Store::open(&path).unwrap();
    for m in [message(store.grasps()), message(store.grasp(id))] {
        assert!(m.contains(&path.display().to_string()), "{m}");
        assert!(
            m.contains(&format!("grasp {id} (box-s, sample 5), column 'taxels'")),
            "{m}"
        );
        assert!(m.contains("2 bytes, expected 20 bytes"), "{m}");
    }
    raw.execute(
        "UPDATE grasps SET taxels = zeroblob(20), contacts = x'00000000' WHERE object = 'box-s' AND sample = 5",
        [],
    )
    .unwrap();
    assert!(message(store.grasps()).contains("column 'contacts'"));
    raw.execute(
        "UPDATE grasps SET contacts = x'', pose = 'text' WHERE object = 'box-s' AND sample = 5",
        [],
    )
    .unwrap();
    assert!(message(store.grasps()).contains("column 'pose'"));
    raw.execute(
        "UPDATE grasps SET pose = zeroblob(28), epsilon = 'x' WHERE object = 'box-s' AND sample = 5",
        [],
    )
    .unwrap();
    assert!(message(store.grasps()).contains("column 'epsilon'"));
    assert!(message(store.stats()).contains("column 'epsilon'"));
    raw.execute(
        "UPDATE grasps SET epsilon = 0.5 WHERE object = 'box-s' AND sample = 5",
        [],
    )
    .unwrap();
    store.grasps().unwrap();
    raw.execute(
        "UPDATE grasps SET object = 'cup' WHERE object = 'box-s' AND sample = 5",
        [],
    )
    .unwrap();
    assert!(message(store.grasps()).contains("object 'cup'"));
}

#[test]
fn merged_shards_equal_one_build() {
    let dir = tempfile::tempdir().unwrap();
    let single = build(&dir.path().join("single.sqlite"), 0..6);
    let a = dir.path().join("a.sqlite");
    let b = dir.path().join("b.sqlite");
    // Shard a: even batches, shard b: odd ones plus batch 2 again.
    build(&a, (0..6).filter(|b| b % 2 == 0));
    build(&b, (0..6).filter(|b| b % 2 == 1 || *b == 2));
    let out = dir.path().join("merged").join("out.sqlite");
    std::fs::create_dir_all(out.parent().unwrap()).unwrap();
    let summary = merge(&out, &[a.clone(), b.clone()]).unwrap();
    let total = single.len().unwrap();
    assert_eq!(
        summary,
        MergeSummary {
            inputs: 2,
            batches_added: 18,
            grasps_added: total
        }
    );
    let merged = Store::open(&out).unwrap();
    assert_eq!(merged.meta(), single.meta());
    assert_eq!(merged.committed_batches().unwrap(), single.committed_batches().unwrap());
    assert_same_grasps(&merged.grasps().unwrap(), &single.grasps().unwrap());
    drop(merged);
    // Merging again adds nothing; into a database holding some batches, adds the rest.
    assert_eq!(merge(&out, &[b.clone(), a.clone()]).unwrap().batches_added, 0);
    let partial = dir.path().join("partial.sqlite");
    build(&partial, 0..1);
    let summary = merge(&partial, &[a.clone(), b.clone()]).unwrap();
    assert_eq!(summary.batches_added, 15);
    assert_same_grasps(
        &Store::open(&partial).unwrap().grasps().unwrap(),
        &single.grasps().unwrap(),
    );
    // The output may not be an input.
    assert!(message(merge(&a, std::slice::from_ref(&a))).contains("is also the output"));
    assert!(message(merge(&out, &[])).contains("no input"));
}

#[test]
fn merge_rejects_mismatches() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.sqlite");
    let b = dir.path().join("b.sqlite");
    build(&a, 0..2);
    let mut other = meta();
    other.seed = 8;
    Store::create_or_open(&b, &other).unwrap();
    let out = dir.path().join("out.sqlite");
    let m = message(merge(&out, &[a.clone(), b.clone()]));
    assert!(m.contains(&b.display().to_string()) && m.contains("'seed'"), "{m}");
    assert!(m.contains("built with seed 8") && m.contains("with seed 7"), "{m}");
    assert!(!out.exists(), "nothing is written before the inputs are checked");

    // An existing output of another build.
    Store::create_or_open(&out, &other).unwrap();
    let m = message(merge(&out, std::slice::from_ref(&a)));
    assert!(m.contains(&out.display().to_string()) && m.contains("seed"), "{m}");

    // The same batch with different grasps.
    let c = dir.path().join("c.sqlite");
    let mut store = Store::create_or_open(&c, &meta()).unwrap();
    let mut changed = batch_of("mug-m", 1);
    changed[1].taxels[2] = 42.0;
    store.commit_batch("mug-m", 1, &changed).unwrap();
    // A new batch that the merge meets (and inserts) before the clashing one.
    store.commit_batch("ball-l", 7, &batch_of("ball-l", 7)).unwrap();
    drop(store);
    let out2 = dir.path().join("out2.sqlite");
    let m = message(merge(&out2, &[a.clone(), c.clone()]));
    assert!(
        m.contains(&c.display().to_string()) && m.contains("batch (mug-m, 1)"),
        "{m}"
    );
    assert!(m.contains("sample 5 differs"), "{m}");
    // The first input's transaction stays, the failing one adds nothing.
    let merged = Store::open(&out2).unwrap();
    assert_eq!(merged.len().unwrap(), Store::open(&a).unwrap().len().unwrap());
    assert_eq!(
        merged.committed_batches().unwrap(),
        Store::open(&a).unwrap().committed_batches().unwrap()
    );
}

#[test]
fn export_writes_both_files() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("exp.sqlite");
    let store = build(&path, 0..2);
    let out = dir.path().join("export").join("deep");
    store.export(&out).unwrap();
    let grasps = store.grasps().unwrap();

    let mut r = csv::Reader::from_path(out.join("grasps.csv")).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let expected = "id,object,epsilon,volume,px,py,pz,qx,qy,qz,qw,dof_spread,joint_spread,joint_f1_prox,joint_f1_dist";
    assert_eq!(header.join(","), expected);
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
    assert_eq!(rows.len(), grasps.len());
    for (row, g) in rows.iter().zip(&grasps) {
        assert_eq!(row.len(), header.len());
        assert_eq!(row[0].parse::<u64>().unwrap(), g.id);
        assert_eq!(&row[1], g.record.object);
        assert_eq!(row[2].parse::<f64>().unwrap().to_bits(), g.record.epsilon.to_bits());
        assert_eq!(row[4].parse::<f32>().unwrap().to_bits(), g.record.pose[0].to_bits());
        assert_eq!(row[11].parse::<f32>().unwrap().to_bits(), g.record.dofs[0].to_bits());
        assert_eq!(row[14].parse::<f32>().unwrap().to_bits(), g.record.joints[2].to_bits());
    }

    let mut r = csv::Reader::from_path(out.join("contacts.csv")).unwrap();
    assert_eq!(
        r.headers().unwrap().iter().collect::<Vec<_>>(),
        ["grasp", "x", "y", "z", "nx", "ny", "nz"]
    );
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
    let contacts: Vec<(u64, RecordContact)> = grasps
        .iter()
        .flat_map(|g| g.record.contacts.iter().map(move |c| (g.id, *c)))
        .collect();
    assert!(!contacts.is_empty());
    assert_eq!(rows.len(), contacts.len());
    for (row, (id, c)) in rows.iter().zip(&contacts) {
        assert_eq!(row[0].parse::<u64>().unwrap(), *id);
        assert_eq!(row[3].parse::<f32>().unwrap().to_bits(), c.position[2].to_bits());
        assert_eq!(row[6].parse::<f32>().unwrap().to_bits(), c.normal[2].to_bits());
    }

    // A folder that cannot be created: the error names it.
    let blocked = dir.path().join("file");
    std::fs::write(&blocked, "x").unwrap();
    let m = message(store.export(&blocked.join("sub")));
    assert!(m.contains(&blocked.display().to_string()), "{m}");
}

#[test]
fn stats_of_hand_made_epsilons() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("exp.sqlite");
    let mut store = Store::create_or_open(&path, &meta()).unwrap();
    let with = |object: &str, sample: u64, epsilon: f64| GraspRecord {
        epsilon,
        ..record(object, sample)
    };
    store
        .commit_batch("mug-m", 0, &[with("mug-m", 0, 0.25), with("mug-m", 1, 0.05)])
        .unwrap();
    store
        .commit_batch("mug-m", 1, &[with("mug-m", 4, 0.35), with("mug-m", 5, 0.15)])
        .unwrap();
    store.commit_batch("box-s", 0, &[with("box-s", 2, 1.0)]).unwrap();
    store.commit_batch("box-s", 1, &[]).unwrap();
    let stats = store.stats().unwrap();
    assert_eq!(stats.schema_version, 1);
    assert_eq!(stats.hand, "barrett");
    assert_eq!(stats.seed, 7);
    assert_eq!(stats.grasps, 5);
    assert_eq!(stats.batches, 4);
    let names: Vec<&str> = stats.objects.iter().map(|o| o.name.as_str()).collect();
    assert_eq!(names, OBJECTS);
    let mug = &stats.objects[0];
    assert_eq!((mug.grasps, mug.batches), (4, 2));
    let e = mug.epsilon.unwrap();
    assert_eq!((e.min, e.max), (0.05, 0.35));
    assert!((e.median - 0.2).abs() < 1e-12 && (e.mean - 0.2).abs() < 1e-12, "{e:?}");
    let bx = &stats.objects[1];
    assert_eq!((bx.grasps, bx.batches), (1, 2));
    assert_eq!(
        bx.epsilon.unwrap(),
        EpsilonSummary {
            min: 1.0,
            median: 1.0,
            mean: 1.0,
            max: 1.0
        }
    );
    assert_eq!((stats.objects[2].grasps, stats.objects[2].epsilon), (0, None));
    let counts: Vec<usize> = stats.epsilon_histogram.iter().map(|b| b.count).collect();
    assert_eq!(counts, [1, 1, 1, 1, 0, 0, 0, 0, 0, 1]);
    assert_eq!(stats.epsilon_histogram[0].lo, 0.0);
    assert_eq!(stats.epsilon_histogram[9].hi, 1.0);
    assert!((stats.epsilon_histogram[3].lo - 0.3).abs() < 1e-12);
    let median3 = summarize(&[1.0, 2.0, 7.0]).unwrap();
    assert_eq!((median3.median, median3.mean), (2.0, 10.0 / 3.0));

    let json = serde_json::to_value(&stats).unwrap();
    assert_eq!(json["grasps"], 5);
    assert_eq!(json["objects"][2]["epsilon"], serde_json::Value::Null);
    let table = stats.table();
    for needle in ["barrett", "mug-m", "box-s", "ball-l", "0.20000", "epsilon histogram"] {
        assert!(table.contains(needle), "{needle} missing from\n{table}");
    }

    let empty = Store::create_or_open(&dir.path().join("empty.sqlite"), &meta())
        .unwrap()
        .stats()
        .unwrap();
    assert!(empty.epsilon_histogram.is_empty());
    assert!(empty.table().contains("no grasps"));
    assert_eq!(
        histogram(&[0.0, 0.0]),
        vec![HistogramBin {
            lo: 0.0,
            hi: 0.0,
            count: 2
        }]
    );
}

const KILL_ENV: &str = "GRASPLAB_STORE_SIGKILL_DB";
const KILL_BATCHES: u64 = 40;

fn kill_meta() -> BuildMeta {
    BuildMeta {
        taxel_count: 2000,
        ..meta()
    }
}

/// Heavy batches (each ~0.5 MB), so the kill likely lands inside a transaction.
fn kill_batch(object: &str, batch: u64) -> Vec<GraspRecord> {
    let m = kill_meta();
    (batch * 64..(batch + 1) * 64)
        .filter(|s| s % 7 != 0)
        .map(|s| record_with(&m, object, s, 3))
        .collect()
}

/// The child of `sigkill_keeps_committed_batches`: builds until it is killed.
#[test]
#[ignore = "run by sigkill_keeps_committed_batches"]
fn sigkill_child() {
    let Some(path) = std::env::var_os(KILL_ENV) else { return };
    let mut store = Store::create_or_open(Path::new(&path), &kill_meta()).unwrap();
    let mut done = 0;
    for b in 0..KILL_BATCHES {
        for object in OBJECTS {
            store.commit_batch(object, b, &kill_batch(object, b)).unwrap();
            done += 1;
            println!("committed {done}");
        }
    }
    std::thread::sleep(Duration::from_secs(60));
}

#[test]
fn sigkill_keeps_committed_batches_and_resume_matches() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("killed.sqlite");
    let mut child = Command::new(std::env::current_exe().unwrap())
        .args([
            "experience::store::tests::sigkill_child",
            "--exact",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(KILL_ENV, &path)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let mut seen = 0;
    for line in lines.by_ref() {
        if let Some(n) = line.unwrap().strip_prefix("committed ") {
            seen = n.trim().parse::<u64>().unwrap();
            if seen >= 5 {
                break;
            }
        }
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    drop(lines);
    assert!(seen >= 5, "the child did not commit");

    // Every batch reported committed is there, complete; nothing partial is.
    let store = Store::open(&path).unwrap();
    let committed = store.committed_batches().unwrap();
    assert!(committed.len() as u64 >= seen, "{} < {seen}", committed.len());
    let expected: usize = committed.iter().map(|(o, b)| kill_batch(o, *b).len()).sum();
    println!(
        "killed after {seen} reported commits; {} batches committed of {}",
        committed.len(),
        KILL_BATCHES * 3
    );
    assert_eq!(store.len().unwrap(), expected);
    for (object, batch) in &committed {
        let stored = batch_grasps(&store.conn, &path, &kill_meta(), object, *batch).unwrap();
        assert!(batch_difference(&stored, &kill_batch(object, *batch)).is_none());
    }
    drop(store);

    // Resume: skip the committed batches; the result equals an uninterrupted build.
    let mut resumed = Store::create_or_open(&path, &kill_meta()).unwrap();
    let mut whole = Store::create_or_open(&dir.path().join("whole.sqlite"), &kill_meta()).unwrap();
    for b in 0..KILL_BATCHES {
        for object in OBJECTS {
            if !committed.contains(&(object.to_string(), b)) {
                resumed.commit_batch(object, b, &kill_batch(object, b)).unwrap();
            }
            whole.commit_batch(object, b, &kill_batch(object, b)).unwrap();
        }
    }
    assert_same_grasps(&resumed.grasps().unwrap(), &whole.grasps().unwrap());
    assert_eq!(resumed.committed_batches().unwrap(), whole.committed_batches().unwrap());
}

/// `cargo test --lib experience::store::tests::grasps_timing -- --ignored --nocapture`
#[test]
#[ignore = "timing"]
fn grasps_timing() {
    let n: u64 = std::env::var("GRASPLAB_TIMING_N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20_000);
    let m = BuildMeta {
        joint_names: (0..8).map(|i| format!("j{i}")).collect(),
        taxel_count: 96,
        objects: vec!["mug-m".into()],
        ..meta()
    };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("timing.sqlite");
    let mut store = Store::create_or_open(&path, &m).unwrap();
    let t = std::time::Instant::now();
    for b in 0..n / 100 {
        let batch: Vec<GraspRecord> = (b * 100..(b + 1) * 100)
            .map(|s| record_with(&m, "mug-m", s, 12))
            .collect();
        store.commit_batch("mug-m", b, &batch).unwrap();
    }
    let write = t.elapsed();
    drop(store);
    let store = Store::open(&path).unwrap();
    let t = std::time::Instant::now();
    let grasps = store.grasps().unwrap();
    let read = t.elapsed();
    assert_eq!(grasps.len() as u64, n / 100 * 100);
    let t = std::time::Instant::now();
    store.export(&dir.path().join("csv")).unwrap();
    let export = t.elapsed();
    let size = std::fs::metadata(&path).unwrap().len();
    println!(
        "{} grasps (96 taxels, 8 joints, 12 contacts): commit {write:?} (batches of 100), grasps() {read:?}, \
         export {export:?}, file {:.1} MB",
        grasps.len(),
        size as f64 / 1e6
    );
}
