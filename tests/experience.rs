//! The experience database end to end, through the `grasplab db` commands: a build killed with
//! SIGKILL resumes to the grasps an uninterrupted build gives, shards merge into the same
//! database, stats/export/knn read it, and bad files and names give clear errors.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use grasplab::experience::store::{Store, StoredGrasp};

fn grasplab(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_grasplab"))
        .args(args)
        .output()
        .expect("run grasplab")
}

fn ok(args: &[&str]) -> String {
    let o = grasplab(args);
    assert!(
        o.status.success(),
        "grasplab {args:?} failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn err(args: &[&str]) -> String {
    let o = grasplab(args);
    assert!(!o.status.success(), "grasplab {args:?} should fail");
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The small build every test uses: two objects, batches of 100 samples.
const OBJECTS: &str = "bottle-m,mug-s";

fn build_args<'a>(out: &'a str, samples: &'a str) -> Vec<&'a str> {
    vec![
        "db",
        "build",
        "--out",
        out,
        "--objects",
        OBJECTS,
        "--samples",
        samples,
        "--seed",
        "5",
        "--quiet",
    ]
}

fn all_grasps(p: &Path) -> Vec<StoredGrasp> {
    Store::open(p).unwrap().grasps().unwrap()
}

#[test]
fn a_killed_build_resumes_to_the_uninterrupted_database() {
    let dir = tempfile::tempdir().unwrap();
    let whole: PathBuf = dir.path().join("whole.db");
    let killed: PathBuf = dir.path().join("killed.db");
    ok(&build_args(s(&whole), "1500"));
    kill_and_resume(&whole, &killed, |out| build_args(out, "1500"));
}

/// Runs `args(killed)` with one thread, kills it with SIGKILL once a few batches are committed,
/// checks that nothing committed was lost and that the rerun skips what was done and ends with
/// exactly the grasps of `whole`, built by `args(whole)` uninterrupted.
fn kill_and_resume<'a>(whole: &Path, killed: &'a Path, args: impl Fn(&'a str) -> Vec<&'a str>) {
    let reference = all_grasps(whole);
    assert!(reference.len() > 20, "the build keeps grasps: {}", reference.len());
    let total_batches = Store::open(whole).unwrap().committed_batches().unwrap().len();

    // Kill the second build once a few batches are committed (but before it ends).
    let mut child = Command::new(env!("CARGO_BIN_EXE_grasplab"))
        .args(args(s(killed)))
        .arg("--threads")
        .arg("1")
        .spawn()
        .unwrap();
    let started = Instant::now();
    let committed_at_kill = loop {
        if let Some(status) = child.try_wait().unwrap() {
            panic!("the build ended ({status}) before it could be killed; make it longer");
        }
        if let Ok(store) = Store::open(killed)
            && let Ok(b) = store.committed_batches()
            && b.len() >= 3
        {
            child.kill().unwrap(); // SIGKILL on Unix
            child.wait().unwrap();
            break b.len();
        }
        assert!(
            started.elapsed() < Duration::from_secs(120),
            "no batch committed in 2 minutes"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    let after_kill = Store::open(killed).unwrap().committed_batches().unwrap().len();
    assert!(
        after_kill >= committed_at_kill,
        "committed batches lost: {after_kill} < {committed_at_kill}"
    );
    assert!(after_kill < total_batches, "the kill came too late to test resuming");
    // Every grasp of the killed build is one of the reference's.
    for g in all_grasps(killed) {
        assert!(
            reference.iter().any(|r| r.record == g.record),
            "grasp {} not in the reference",
            g.id
        );
    }

    let resumed = ok(&args(s(killed)));
    assert!(
        resumed.contains(&format!("({after_kill} already committed)")),
        "the rerun skips the {after_kill} committed batches: {resumed}"
    );
    assert_eq!(all_grasps(killed), reference);
    assert_eq!(Store::open(killed).unwrap().meta(), Store::open(whole).unwrap().meta());
}

/// `db build --grasps N --round R` on the test's objects.
fn grow_args<'a>(out: &'a str, grasps: &'a str, round: &'a str) -> Vec<&'a str> {
    let mut args = build_args(out, "0");
    let at = args.iter().position(|&a| a == "--samples").unwrap();
    args.splice(at..at + 2, ["--grasps", grasps, "--round", round]);
    args
}

/// The poses per object a `--grasps` build says it planned.
fn planned_from(stdout: &str) -> usize {
    let (_, tail) = stdout
        .split_once("planned from ")
        .unwrap_or_else(|| panic!("no 'planned from' in: {stdout}"));
    tail.split_whitespace().next().unwrap().parse().unwrap()
}

#[test]
fn a_build_to_a_grasp_count_is_the_build_of_its_samples() {
    let dir = tempfile::tempdir().unwrap();
    let grown = dir.path().join("grown.db");
    let out = ok(&grow_args(s(&grown), "40", "200"));
    let samples = planned_from(&out);
    assert!(samples.is_multiple_of(200) && samples > 0, "{out}");
    let grasps = all_grasps(&grown);
    // At least the count, and the first round that reaches it: one round fewer does not.
    assert!(grasps.len() >= 40, "{} grasps: {out}", grasps.len());
    let earlier = grasps
        .iter()
        .filter(|g| g.record.sample < (samples - 200) as u64)
        .count();
    assert!(
        earlier < 40,
        "{earlier} grasps a round earlier: it went a round too far"
    );

    // The same database as the build of that many samples, meta included.
    let plain = dir.path().join("plain.db");
    let n = samples.to_string();
    ok(&build_args(s(&plain), &n));
    assert_eq!(grasps, all_grasps(&plain));
    assert_eq!(Store::open(&grown).unwrap().meta(), Store::open(&plain).unwrap().meta());

    // Rerun: nothing to do. A larger count extends the file to the larger build.
    let again = ok(&grow_args(s(&grown), "40", "200"));
    assert!(again.contains("this run: 0 of "), "{again}");
    let more = ok(&grow_args(s(&grown), "80", "200"));
    let samples_more = planned_from(&more);
    assert!(samples_more > samples, "{more}");
    let plain_more = dir.path().join("plain_more.db");
    let n = samples_more.to_string();
    ok(&build_args(s(&plain_more), &n));
    assert_eq!(all_grasps(&grown), all_grasps(&plain_more));
    // A smaller count leaves a larger build as it is.
    let fewer = ok(&grow_args(s(&grown), "10", "200"));
    assert_eq!(planned_from(&fewer), samples_more, "{fewer}");

    // A build of samples that are not whole rounds, other settings and shards are refused.
    let odd = dir.path().join("odd.db");
    ok(&build_args(s(&odd), "300"));
    let e = err(&grow_args(s(&odd), "40", "200"));
    assert!(
        e.contains("odd.db") && e.contains("300") && e.contains("--samples 300"),
        "{e}"
    );
    let mut args = grow_args(s(&grown), "40", "200");
    args.extend(["--epsilon-min", "0.2"]);
    let e = err(&args);
    assert!(e.contains("settings.epsilon_min"), "{e}");
    let mut args = grow_args(s(&grown), "40", "200");
    args.extend(["--shard", "0/2"]);
    let e = err(&args);
    assert!(e.contains("--shard") && e.contains("--grasps"), "{e}");
    let e = err(&grow_args(s(&grown), "40", "150"));
    assert!(e.contains("--round 150"), "{e}");
}

#[test]
fn a_killed_build_to_a_grasp_count_resumes_to_the_uninterrupted_one() {
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole.db");
    let killed = dir.path().join("killed.db");
    let out = ok(&grow_args(s(&whole), "120", "200"));
    assert!(planned_from(&out) >= 600, "a build of several rounds: {out}");
    kill_and_resume(&whole, &killed, |out| grow_args(out, "120", "200"));
}

#[test]
fn shards_merge_into_the_single_build() {
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole.db");
    ok(&build_args(s(&whole), "400"));
    let mut shards = Vec::new();
    for i in 0..3 {
        let p = dir.path().join(format!("shard{i}.db"));
        let shard = format!("{i}/3");
        let mut args = build_args(s(&p), "400");
        args.extend(["--shard", &shard]);
        ok(&args);
        shards.push(p);
    }
    // Each shard builds its own share: together exactly the whole, none twice.
    let shard_total: usize = shards.iter().map(|p| all_grasps(p).len()).sum();
    assert_eq!(shard_total, all_grasps(&whole).len());
    let merged = dir.path().join("merged.db");
    let mut args = vec!["db", "merge", s(&merged)];
    args.extend(shards.iter().map(|p| s(p)));
    let out = ok(&args);
    assert!(out.contains("merged 3 inputs"), "{out}");
    assert_eq!(all_grasps(&merged), all_grasps(&whole));
}

#[test]
fn stats_export_and_knn_read_the_database() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("g.db");
    ok(&build_args(s(&db), "300"));
    let n = all_grasps(&db).len();
    assert!(n >= 5, "need a few grasps, got {n}");

    let stats: serde_json::Value = serde_json::from_str(&ok(&["db", "stats", s(&db), "--json"])).unwrap();
    assert_eq!(stats["schema_version"], 1);
    assert_eq!(stats["grasps"], n);

    let out = dir.path().join("csv");
    ok(&["db", "export", s(&db), "--out", s(&out)]);
    let grasps = std::fs::read_to_string(out.join("grasps.csv")).unwrap();
    let header = grasps.lines().next().unwrap();
    assert!(
        header.starts_with("id,object,epsilon,volume,px,py,pz,qx,qy,qz,qw,dof_spread,joint_"),
        "{header}"
    );
    assert_eq!(grasps.lines().count(), n + 1);
    let contacts = std::fs::read_to_string(out.join("contacts.csv")).unwrap();
    assert!(contacts.starts_with("grasp,x,y,z,nx,ny,nz"));

    let knn: serde_json::Value =
        serde_json::from_str(&ok(&["db", "knn", s(&db), "--grasp", "1", "--k", "3", "--json"])).unwrap();
    let ns = knn["neighbours"].as_array().unwrap();
    assert_eq!(ns.len(), 3.min(n - 1));
    let d: Vec<f64> = ns.iter().map(|x| x["distance"].as_f64().unwrap()).collect();
    assert!(d.windows(2).all(|w| w[0] <= w[1]), "nearest first: {d:?}");
    assert!(ns.iter().all(|x| x["id"] != 1), "the query grasp is left out");

    // The same grasp's contacts as a JSON query find it at distance 0.
    let g = Store::open(&db).unwrap().grasp(1).unwrap();
    let q = serde_json::json!({
        "contacts": g.record.contacts.iter().map(|c| serde_json::json!({"position": c.position})).collect::<Vec<_>>(),
        "dofs": g.record.dofs,
    });
    let qf = dir.path().join("q.json");
    std::fs::write(&qf, q.to_string()).unwrap();
    let knn: serde_json::Value =
        serde_json::from_str(&ok(&["db", "knn", s(&db), "--contacts", s(&qf), "--json"])).unwrap();
    assert_eq!(knn["neighbours"][0]["id"], 1);
    assert_eq!(knn["neighbours"][0]["distance"].as_f64().unwrap(), 0.0);
}

#[test]
fn bad_files_and_names_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let junk = dir.path().join("junk.db");
    std::fs::write(&junk, "hello, not a database").unwrap();
    let e = err(&["db", "stats", s(&junk)]);
    assert!(
        e.contains("junk.db") && e.contains("not a GraspLab experience database"),
        "{e}"
    );

    let e = err(&[
        "db",
        "build",
        "--out",
        s(&dir.path().join("x.db")),
        "--objects",
        "mug-m,teapot",
    ]);
    assert!(e.contains("teapot") && e.contains("mug-s"), "{e}");

    let e = err(&["db", "build", "--out", s(&dir.path().join("x.db")), "--shard", "3/3"]);
    assert!(e.contains("3/3"), "{e}");
    let e = err(&[
        "db",
        "build",
        "--out",
        s(&dir.path().join("x.db")),
        "--approach-reach",
        "0",
    ]);
    assert!(e.contains("--approach-reach"), "{e}");

    // A database of another schema version.
    let db = dir.path().join("v.db");
    ok(&build_args(s(&db), "100"));
    let conn = rusqlite::Connection::open(&db).unwrap();
    conn.execute("UPDATE meta SET value = '99' WHERE key = 'schema_version'", [])
        .unwrap();
    drop(conn);
    let e = err(&["db", "stats", s(&db)]);
    assert!(e.contains("v.db") && e.contains("99"), "{e}");

    // Resuming with other settings is refused, not mixed.
    let db2 = dir.path().join("w.db");
    ok(&build_args(s(&db2), "100"));
    let e = err(&[
        "db",
        "build",
        "--out",
        s(&db2),
        "--objects",
        OBJECTS,
        "--samples",
        "100",
        "--seed",
        "6",
    ]);
    assert!(e.contains("seed"), "{e}");
    // So is another approach reach, named.
    let mut args = build_args(s(&db2), "100");
    args.extend(["--approach-reach", "0.03"]);
    let e = err(&args);
    assert!(e.contains("settings.approach_reach"), "{e}");
    // And the dynamic confirmation switched on.
    let mut args = build_args(s(&db2), "100");
    args.push("--confirm-dynamic");
    let e = err(&args);
    assert!(e.contains("settings.confirm_dynamic"), "{e}");
}

#[test]
fn a_dynamically_confirmed_build_keeps_a_share_of_the_kinematic_grasps() {
    let dir = tempfile::tempdir().unwrap();
    let (plain, confirmed) = (dir.path().join("plain.db"), dir.path().join("confirmed.db"));
    ok(&build_args(s(&plain), "200"));
    let mut args = build_args(s(&confirmed), "200");
    args.retain(|a| *a != "--quiet");
    args.push("--confirm-dynamic");
    let text = ok(&args);
    let (all, kept) = (all_grasps(&plain), all_grasps(&confirmed));
    let line = format!("{} kept,", kept.len());
    assert!(text.contains(&line), "{text}");
    let dropped = all.len() - kept.len();
    assert!(text.contains(&format!("{dropped} not confirmed dynamically")), "{text}");
    assert!(!kept.is_empty() && dropped > 0, "kept {} of {}", kept.len(), all.len());
    // `db stats` says which way each was planned.
    let stats =
        |db: &Path| -> serde_json::Value { serde_json::from_str(&ok(&["db", "stats", s(db), "--json"])).unwrap() };
    assert_eq!(stats(&confirmed)["planner"]["confirm_dynamic"], true);
    assert_eq!(stats(&plain)["planner"]["confirm_dynamic"], false);
    assert_eq!(stats(&plain)["planner"]["approach_reach"].as_f64(), Some(0.4));
    assert!(
        ok(&["db", "stats", s(&confirmed)]).contains("confirmed dynamically: yes"),
        "the table says so too"
    );
    let key = |g: &StoredGrasp| (g.record.object.clone(), g.record.sample);
    for g in &kept {
        let twin = all.iter().find(|a| key(a) == key(g));
        assert_eq!(twin.map(|a| &a.record), Some(&g.record), "{:?}", key(g));
    }
}

#[test]
fn bench_adjust_prints_figure_3_with_its_baseline_whatever_the_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("g.db");
    ok(&build_args(s(&db), "200"));
    let out = dir.path().join("fig");
    let run = |threads: &str, extra: &[&str]| {
        let mut args = vec![
            "bench",
            "adjust",
            "--db",
            s(&db),
            "--objects",
            "bottle-0.9,mug-0.7",
            "--grasps-per-object",
            "4",
            "--adjustments",
            "2",
            "--threads",
            threads,
            "--quiet",
        ];
        args.extend_from_slice(extra);
        ok(&args)
    };
    let json: serde_json::Value = serde_json::from_str(&run("1", &["--json", "--out", s(&out)])).unwrap();
    let objects = json["objects"].as_array().unwrap();
    assert_eq!(objects.len(), 2);
    for o in objects {
        for method in ["experience", "random"] {
            for share in ["epsilon_positive", "epsilon_above_0_1"] {
                let v: Vec<f64> = o[method][share]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect();
                assert_eq!(v.len(), 3, "initial grasp and two adjustments");
                assert!(v.iter().all(|x| (0.0..=1.0).contains(x)));
            }
        }
        // Both methods start from the same initial grasps.
        assert_eq!(
            o["experience"]["epsilon_positive"][0],
            o["random"]["epsilon_positive"][0]
        );
        assert_eq!(
            o["experience"]["epsilon_above_0_1"][0],
            o["random"]["epsilon_above_0_1"][0]
        );
    }
    assert!(json["mean"]["experience"]["epsilon_above_0_1"].is_array());
    assert!(json["timing"]["adjustments"].as_u64().unwrap() > 0, "Algorithm 1 ran");
    for f in ["figure3.csv", "episodes.csv", "figure3.json", "figure3.png"] {
        assert!(out.join(f).exists(), "{f} written");
    }
    let csv = std::fs::read_to_string(out.join("figure3.csv")).unwrap();
    assert!(csv.starts_with("object,method,adjustments,epsilon_positive,epsilon_above_0_1"));
    assert_eq!(
        csv.lines().count(),
        1 + 3 * 2 * 3,
        "two objects and the mean, two methods, three stages"
    );

    // Two threads: the same shares.
    let two: serde_json::Value = serde_json::from_str(&run("2", &["--json"])).unwrap();
    assert_eq!(two["objects"], json["objects"]);
    // The table names both methods and the goal.
    let table = run("2", &[]);
    assert!(
        table.contains("Figure 3 (b)") && table.contains("random") && table.contains("goal"),
        "{table}"
    );
    assert!(table.contains("episodes ended early"), "{table}");
    // The contact sets: the taxels and the touching links by default, the paper's taxels alone
    // when asked; the initial grasps are the same either way.
    assert_eq!(json["settings"]["adjust"]["link_contacts"], true);
    assert!(
        table.contains("contact sets: activated taxels and one point per touching link"),
        "{table}"
    );
    let paper: serde_json::Value = serde_json::from_str(&run("2", &["--contact-set", "taxels", "--json"])).unwrap();
    assert_eq!(paper["settings"]["adjust"]["link_contacts"], false);
    for (a, b) in paper["objects"].as_array().unwrap().iter().zip(objects) {
        assert_eq!(
            a["experience"]["epsilon_above_0_1"][0],
            b["experience"]["epsilon_above_0_1"][0]
        );
    }
    assert!(
        run("2", &["--contact-set", "taxels"]).contains("contact sets: activated taxels (the paper's)"),
        "the table says which"
    );
    // The kinematic world: the settings and the table say so, and its grasps are other grasps
    // (the same draws, closed kinematically on the fixed object).
    assert_eq!(json["settings"]["world"], "dynamic");
    assert_eq!(json["settings"]["adjust"]["neighbour_epsilon_min"], 0.15);
    let e = err(&["bench", "adjust", "--db", s(&db), "--neighbour-epsilon-min=-1"]);
    assert!(
        e.contains("--neighbour-epsilon-min must be a non-negative number"),
        "{e}"
    );
    let kinematic: serde_json::Value = serde_json::from_str(&run("2", &["--world", "kinematic", "--json"])).unwrap();
    assert_eq!(kinematic["settings"]["world"], "kinematic");
    assert_eq!(kinematic["objects"].as_array().unwrap().len(), 2);
    assert_ne!(kinematic["objects"], json["objects"]);
    assert!(
        run("1", &["--world", "kinematic"]).contains("world: kinematic"),
        "the table names the world"
    );
    let episodes_csv = std::fs::read_to_string(out.join("episodes.csv")).unwrap();
    assert!(episodes_csv.lines().next().unwrap().ends_with("blocked,reaimed,failed"));
    // Each object's count of episodes ended early is its episodes with a reason in the CSV.
    for o in objects {
        for method in ["experience", "random"] {
            let failed = episodes_csv
                .lines()
                .skip(1)
                .filter(|l| l.starts_with(&format!("{},{method},", o["object"].as_str().unwrap())))
                .filter(|l| !l.ends_with(','))
                .count() as u64;
            assert_eq!(o["ended_early"][method].as_u64().unwrap(), failed, "{o}");
        }
    }
    // The paired comparison: episode i of each method, stable after the last adjustment, as
    // episodes.csv has them.
    let header: Vec<&str> = episodes_csv.lines().next().unwrap().split(',').collect();
    let last = header.iter().position(|&h| h == "epsilon_2").unwrap();
    assert!(table.contains("paired, epsilon > 0.1 after 2"), "{table}");
    for o in objects {
        let stable = |method: &str| -> Vec<bool> {
            episodes_csv
                .lines()
                .skip(1)
                .map(|l| l.split(',').collect::<Vec<_>>())
                .filter(|r| r[0] == o["object"].as_str().unwrap() && r[1] == method)
                .map(|r| r[last].parse::<f64>().unwrap() > 0.1)
                .collect()
        };
        let (e, r) = (stable("experience"), stable("random"));
        let count = |want: (bool, bool)| e.iter().zip(&r).filter(|&(&a, &b)| (a, b) == want).count() as u64;
        let p = &o["paired"];
        assert_eq!(p["both"].as_u64(), Some(count((true, true))), "{o}");
        assert_eq!(p["first_only"].as_u64(), Some(count((true, false))), "{o}");
        assert_eq!(p["second_only"].as_u64(), Some(count((false, true))), "{o}");
        assert_eq!(p["neither"].as_u64(), Some(count((false, false))), "{o}");
        assert!((0.0..=1.0).contains(&p["p_value"].as_f64().unwrap()), "{o}");
    }

    // The re-close reference: asked for, it adds a third method and changes neither other.
    assert!(json["objects"][0].get("reclose").is_none() && json["mean"].get("reclose").is_none());
    let out3 = dir.path().join("fig3");
    let three: serde_json::Value =
        serde_json::from_str(&run("2", &["--reclose", "--json", "--out", s(&out3)])).unwrap();
    for (a, b) in three["objects"].as_array().unwrap().iter().zip(objects) {
        assert_eq!((&a["experience"], &a["random"]), (&b["experience"], &b["random"]));
        assert_eq!(
            a["reclose"]["epsilon_above_0_1"][0],
            b["experience"]["epsilon_above_0_1"][0]
        );
        assert_eq!(a["reclose"]["epsilon_above_0_1"].as_array().unwrap().len(), 3);
        assert!(a["ended_early"]["reclose"].is_u64(), "{a}");
    }
    assert!(three["mean"]["reclose"]["epsilon_positive"].is_array());
    // Every re-close adjustment is the identity: the grasp is closed again where it was.
    let episodes3 = std::fs::read_to_string(out3.join("episodes.csv")).unwrap();
    let header: Vec<&str> = episodes3.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (adjusted, identity) = (col("adjusted"), col("identity"));
    let reclosed: Vec<Vec<&str>> = episodes3
        .lines()
        .filter(|l| l.contains(",reclose,"))
        .map(|l| l.split(',').collect())
        .collect();
    assert!(!reclosed.is_empty());
    assert!(
        reclosed.iter().any(|r| r[adjusted] != "0"),
        "some grasps were re-closed"
    );
    for r in &reclosed {
        assert_eq!(r[adjusted], r[identity], "{r:?}");
    }
    let figure3_csv = std::fs::read_to_string(out3.join("figure3.csv")).unwrap();
    assert_eq!(figure3_csv.lines().count(), 1 + 3 * 3 * 3, "three methods now");
    let table = run("2", &["--reclose"]);
    assert!(
        table.contains("re-close reference") && table.contains("re-close "),
        "{table}"
    );
    // Its summary counts the objects where experience ends above each reference.
    let last = |o: &serde_json::Value, m: &str| o[m]["epsilon_above_0_1"][2].as_f64().unwrap();
    let ahead = |m: &str| {
        three["objects"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|o| last(o, "experience") > last(o, m))
            .count()
    };
    let summary = format!(
        "experience ahead of it on {} of 2 objects, of random adjustments on {}",
        ahead("reclose"),
        ahead("random")
    );
    assert!(table.contains(&summary), "{summary}\n{table}");

    // Bad input: a clear error, not a panic.
    let e = err(&["bench", "adjust", "--db", s(&db), "--objects", "teapot", "--quiet"]);
    assert!(e.contains("unknown object 'teapot'"), "{e}");
    let e = err(&["bench", "adjust", "--db", s(&dir.path().join("none.db")), "--quiet"]);
    assert!(e.contains("none.db"), "{e}");
}
