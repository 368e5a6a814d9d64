//! Logs in object storage, against a real S3-compatible server (moto's server mode, started on
//! 127.0.0.1 by each test and stopped after it): a prefix scan equals the scan of the same files
//! on disk, event for event (plain and sharded, with `sql` and `report` over the outputs in the
//! bucket); a killed sharded scan, rerun, ends as an uninterrupted one with no log twice in the
//! manifest; a bad object is an error row while the rest is scanned; an unknown bucket or
//! missing credentials is an error naming the location; MCAP objects are read by ranges. A fake
//! secret in the environment never appears in what is printed or written.
//!
//! The tests need the server, so they are `#[ignore]`d for `cargo test`; `.ci/run` installs
//! moto into `target/moto-venv` and runs them with `cargo test --features lstm --test it storage_s3:: -- --ignored`.

use crate::s3_common;

use s3_common::{assert_no_secret, stderr, stdout, Moto};
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// `sample_logs/` and four SUMO validation bags in a temporary folder (the local twin of the
/// prefix).
fn inputs() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    copy_dir(&repo("sample_logs"), dir.path());
    let sumo = dir.path().join("sumo");
    std::fs::create_dir_all(&sumo).unwrap();
    for f in [
        "cut_in_collision_13.mcap",
        "ordinary_10.mcap",
        "pushed_cut_in_collision_02.mcap",
        "close_pass_near_miss_04.mcap",
    ] {
        std::fs::copy(repo("validation/sumo/reported/mcap").join(f), sumo.join(f)).unwrap();
    }
    dir
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        let dest = to.join(p.file_name().unwrap());
        if p.is_dir() {
            copy_dir(&p, &dest);
        } else {
            std::fs::copy(&p, &dest).unwrap();
        }
    }
}

/// The events of scan outputs as CSV, one row per event in (log, event) order, with `log`
/// names relative to `strip`.
fn events_csv(moto: &Moto, over: &[&str], strip: &str) -> String {
    let mut args = vec![
        "-q",
        "sql",
        "SELECT log, event, ego_id, other_id, kind, start_t, end_t, peak_score, collision_t, lead_time_s, at_fault, rule FROM events ORDER BY log, event",
        "--format",
        "csv",
        "--over",
    ];
    args.extend_from_slice(over);
    let o = moto.run(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    stdout(&o).replace(strip, "")
}

fn manifest_lines(moto: &Moto, bucket: &str, key: &str) -> Vec<serde_json::Value> {
    let text = moto.get(bucket, key).unwrap_or_default();
    String::from_utf8_lossy(&text)
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// The one-line objects a sharded scan into object storage writes under
/// `<out>/journal/<part>/` before it folds them into `<out>/manifest/<part>.jsonl`.
fn pending_lines(moto: &Moto, bucket: &str, out: &str, part: &str) -> Vec<serde_json::Value> {
    moto.list(bucket, &format!("{out}/journal/{part}/"))
        .iter()
        .flat_map(|k| manifest_lines(moto, bucket, k))
        .collect()
}

#[test]
#[ignore = "needs moto's S3 server: .ci/run installs it and runs these with --ignored"]
fn a_prefix_scan_equals_the_scan_of_the_same_files_on_disk() {
    let moto = Moto::start();
    moto.make_bucket("fleet");
    let dir = inputs();
    let files = moto.put_dir("fleet", "in", dir.path());
    assert!(files.len() > 20);
    let out = tempfile::tempdir().unwrap();
    let local_in = format!("{}/", dir.path().display());
    let local_out = out.path().join("local");
    let disk = moto.run(&[
        "-q",
        "scan",
        &local_in,
        "--out",
        local_out.to_str().unwrap(),
    ]);
    assert_eq!(disk.status.code(), Some(3), "{}", stderr(&disk));
    // Plain layout, outputs to a local folder.
    let s3_out = out.path().join("s3");
    let s3 = moto.run(&[
        "-q",
        "scan",
        "s3://fleet/in/",
        "--out",
        s3_out.to_str().unwrap(),
    ]);
    assert_eq!(s3.status.code(), Some(3), "{}", stderr(&s3));
    let read = |p: &Path| std::fs::read_to_string(p).unwrap();
    let disk_events = read(&local_out.join("events.csv")).replace(&local_in, "");
    let s3_events = read(&s3_out.join("events.csv")).replace("s3://fleet/in/", "");
    assert!(disk_events.lines().count() > 10, "{disk_events}");
    assert_eq!(disk_events, s3_events);
    for f in ["events.csv", "logs.csv", "summary.json"] {
        assert_no_secret(read(&s3_out.join(f)).as_bytes(), f);
    }
    // Sharded, outputs to the bucket; `sql` and `report` read them there.
    for shard in ["0/2", "1/2"] {
        let o = moto.run(&[
            "-q",
            "scan",
            "s3://fleet/in",
            "--shard",
            shard,
            "--out",
            "s3://fleet/out",
        ]);
        assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stderr(&o));
    }
    let local_sql = events_csv(&moto, &[local_out.to_str().unwrap()], &local_in);
    let sharded_sql = events_csv(&moto, &["s3://fleet/out"], "s3://fleet/in/");
    assert_eq!(local_sql, sharded_sql);
    let r = moto.run(&[
        "-q",
        "report",
        "s3://fleet/out",
        "--out",
        "s3://fleet/report",
    ]);
    assert!(r.status.success(), "{}", stderr(&r));
    let report: serde_json::Value = serde_json::from_slice(
        &moto
            .get("fleet", "report/report.json")
            .expect("report.json in the bucket"),
    )
    .unwrap();
    let local_r = moto.run(&[
        "-q",
        "report",
        local_out.to_str().unwrap(),
        "--out",
        out.path().join("rep").to_str().unwrap(),
    ]);
    assert!(local_r.status.success(), "{}", stderr(&local_r));
    let local_report: serde_json::Value =
        serde_json::from_str(&read(&out.path().join("rep/report.json"))).unwrap();
    assert_eq!(report["fleet"]["counts"], local_report["fleet"]["counts"]);
    // Exposure is a sum of the same numbers in another order (shard by shard).
    for (k, v) in local_report["fleet"]["exposure"].as_object().unwrap() {
        let (a, b) = (
            v.as_f64().unwrap(),
            report["fleet"]["exposure"][k].as_f64().unwrap(),
        );
        assert!((a - b).abs() <= 1e-9 * a.abs().max(1.0), "{k}: {a} vs {b}");
    }
    for key in [
        "manifest/part-0000-of-0002.jsonl",
        "summary/part-0001-of-0002.json",
        "report/report.json",
    ] {
        let k = if key.starts_with("report/") {
            key.to_string()
        } else {
            format!("out/{key}")
        };
        assert_no_secret(&moto.get("fleet", &k).unwrap(), key);
    }
}

#[test]
#[ignore = "needs moto's S3 server: .ci/run installs it and runs these with --ignored"]
fn a_killed_scan_rerun_ends_as_an_uninterrupted_one_with_no_log_twice() {
    let moto = Moto::start();
    moto.make_bucket("fleet");
    let n_logs = moto
        .put_dir("fleet", "many", &repo("validation/sumo/reported/mcap"))
        .len();
    assert!(n_logs >= 40);
    let args = [
        "-q",
        "scan",
        "s3://fleet/many",
        "--shard",
        "0/1",
        "--jobs",
        "1",
        "--out",
    ];
    let mut child = moto
        .command()
        .args(args)
        .arg("s3://fleet/killed")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let key = "killed/manifest/part-0000-of-0001.jsonl";
    let part = "part-0000-of-0001";
    // Each input done is one PUT of a one-line object (not the manifest written whole again).
    let done = || {
        manifest_lines(&moto, "fleet", key).len()
            + pending_lines(&moto, "fleet", "killed", part).len()
    };
    let until = Instant::now() + Duration::from_secs(300);
    while done() < 3 {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the scan ended before it could be killed"
        );
        assert!(Instant::now() < until, "no manifest lines within 300 s");
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(
        child.try_wait().unwrap().is_none(),
        "the scan ended before it could be killed"
    );
    child.kill().unwrap();
    child.wait().unwrap();
    let done_before = done();
    assert!(
        !pending_lines(&moto, "fleet", "killed", part).is_empty(),
        "a killed scan's newest lines are pending objects"
    );
    assert!(
        done_before >= 3 && done_before < n_logs,
        "{done_before} of {n_logs}"
    );
    assert!(moto
        .get("fleet", "killed/events/part-0000-of-0001.parquet")
        .is_none());
    let rerun = moto.run(&[&args[..], &["s3://fleet/killed"]].concat());
    assert_eq!(rerun.status.code(), Some(3), "{}", stderr(&rerun));
    let said = stdout(&rerun);
    assert!(
        said.contains(&format!("{n_logs} inputs; {done_before} already done")),
        "{said}"
    );
    let lines = manifest_lines(&moto, "fleet", key);
    assert!(
        pending_lines(&moto, "fleet", "killed", part).is_empty(),
        "the finished rerun folded every pending line into the manifest and deleted it"
    );
    let mut locs: Vec<&str> = lines
        .iter()
        .map(|l| l["location"].as_str().unwrap())
        .collect();
    locs.sort_unstable();
    let before = locs.len();
    locs.dedup();
    assert_eq!(before, locs.len(), "a log twice in the manifest");
    assert_eq!(locs.len(), n_logs);
    assert!(lines
        .iter()
        .all(|l| l["status"] == "ok" && l["content_id"].as_str().unwrap().starts_with("etag:")));
    let clean = moto.run(&[&args[..], &["s3://fleet/clean"]].concat());
    assert_eq!(clean.status.code(), Some(3), "{}", stderr(&clean));
    assert_eq!(
        events_csv(&moto, &["s3://fleet/killed"], ""),
        events_csv(&moto, &["s3://fleet/clean"], "")
    );
    // A third run skips everything; a changed object is scanned again.
    let again = moto.run(&[&args[..], &["s3://fleet/killed"]].concat());
    assert!(
        stdout(&again).contains(&format!("{n_logs} already done")),
        "{}",
        stdout(&again)
    );
    let first = lines[0]["location"]
        .as_str()
        .unwrap()
        .trim_start_matches("s3://fleet/")
        .to_string();
    let other = moto
        .get(
            "fleet",
            lines[1]["location"]
                .as_str()
                .unwrap()
                .trim_start_matches("s3://fleet/"),
        )
        .unwrap();
    moto.put("fleet", &first, &other);
    let changed = moto.run(&[&args[..], &["s3://fleet/killed"]].concat());
    assert!(
        stdout(&changed).contains(&format!("{} already done", n_logs - 1)),
        "{}",
        stdout(&changed)
    );
}

#[test]
#[ignore = "needs moto's S3 server: .ci/run installs it and runs these with --ignored"]
fn a_bad_object_is_an_error_row_and_the_rest_goes_on() {
    let moto = Moto::start();
    moto.make_bucket("fleet");
    let good = std::fs::read(repo("sample_logs/mcap/near_miss_7.mcap")).unwrap();
    moto.put("fleet", "mixed/good.mcap", &good);
    moto.put(
        "fleet",
        "mixed/good.csv",
        &std::fs::read(repo("sample_logs/csv/cut_in_collision_9.csv")).unwrap(),
    );
    moto.put("fleet", "mixed/cut.mcap", &good[..good.len() / 2]);
    let mut garbage = b"\x89MCAP0\r\n".to_vec();
    garbage.extend(std::iter::repeat_n(0xAB, 5000));
    moto.put("fleet", "mixed/garbage.mcap", &garbage);
    moto.put("fleet", "mixed/empty.csv", b"");
    for (layout, out) in [(None, "plain"), (Some("0/1"), "sharded")] {
        let mut args = vec!["-q", "scan", "s3://fleet/mixed/", "--out"];
        let target = format!("s3://fleet/{out}");
        args.push(&target);
        if let Some(s) = layout {
            args.extend(["--shard", s]);
        }
        let o = moto.run(&args);
        assert_eq!(o.status.code(), Some(4), "{}", stderr(&o));
        let q = moto.run(&[
            "-q",
            "sql",
            "SELECT log, status, error FROM logs ORDER BY log",
            "--format",
            "csv",
            "--over",
            &target,
        ]);
        assert!(q.status.success(), "{}", stderr(&q));
        let rows = stdout(&q);
        let row = |name: &str| {
            rows.lines()
                .find(|l| l.starts_with(&format!("s3://fleet/mixed/{name},")))
                .unwrap_or_else(|| panic!("no row for {name} in {rows}"))
                .to_string()
        };
        assert!(row("good.mcap").contains(",ok,"), "{rows}");
        assert!(row("good.csv").contains(",ok,"), "{rows}");
        assert!(
            row("cut.mcap").contains(",error,") && row("cut.mcap").contains("truncated"),
            "{rows}"
        );
        assert!(row("garbage.mcap").contains(",error,"), "{rows}");
        assert!(
            row("empty.csv").contains(",error,") && row("empty.csv").contains("empty"),
            "{rows}"
        );
    }
    let lines = manifest_lines(&moto, "fleet", "sharded/manifest/part-0000-of-0001.jsonl");
    assert_eq!(lines.len(), 5);
    let status = |name: &str| {
        let l = lines
            .iter()
            .find(|l| l["location"] == format!("s3://fleet/mixed/{name}"))
            .unwrap();
        (
            l["status"].as_str().unwrap().to_string(),
            l["error"].as_str().unwrap_or("").to_string(),
        )
    };
    assert_eq!(status("good.mcap").0, "ok");
    let (st, why) = status("cut.mcap");
    assert!(st == "error" && why.contains("truncated"), "{why}");
}

#[test]
#[ignore = "needs moto's S3 server: .ci/run installs it and runs these with --ignored"]
fn an_unknown_bucket_or_missing_credentials_is_an_error_naming_the_location() {
    let moto = Moto::start();
    moto.make_bucket("fleet");
    moto.put(
        "fleet",
        "in/a.mcap",
        &std::fs::read(repo("sample_logs/mcap/cut_in_collision_7.mcap")).unwrap(),
    );
    let o = moto.run(&["-q", "scan", "s3://no-such-bucket/logs/"]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains("s3://no-such-bucket/logs") && e.contains("NoSuchBucket"),
        "{e}"
    );
    assert_eq!(e.trim().lines().count(), 1, "one line: {e}");
    let o = moto.run(&[
        "-q",
        "report",
        "s3://fleet/nothing-here",
        "--out",
        "s3://fleet/r",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("s3://fleet/nothing-here"),
        "{}",
        stderr(&o)
    );
    let started = Instant::now();
    let o = moto
        .command()
        .env_remove("AWS_ACCESS_KEY_ID")
        .env_remove("AWS_SECRET_ACCESS_KEY")
        .args(["-q", "scan", "s3://fleet/in/", "--out"])
        .arg(tempfile::tempdir().unwrap().path())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains("s3://fleet/in") && e.contains("no AWS credentials"),
        "{e}"
    );
    assert!(started.elapsed() < Duration::from_secs(90));
    // With credentials the same prefix scans: the error was the credentials.
    let ok = moto.run(&[
        "-q",
        "scan",
        "s3://fleet/in/",
        "--out",
        tempfile::tempdir().unwrap().path().to_str().unwrap(),
    ]);
    assert_eq!(ok.status.code(), Some(3), "{}", stderr(&ok));
}

/// `bag` rewritten with a `/camera` topic of 8 KiB messages in bursts (20 after every 50
/// messages), in chunks of 32 KiB: most of the object is chunks the scan does not need.
fn with_camera(bag: &[u8]) -> Vec<u8> {
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .chunk_size(Some(32 * 1024))
        .create(std::io::Cursor::new(Vec::new()))
        .unwrap();
    let camera = Arc::new(mcap::Channel {
        id: 0,
        topic: "/camera".into(),
        schema: None,
        message_encoding: "raw".into(),
        metadata: BTreeMap::new(),
    });
    // Incompressible (as images are): a pseudo-random byte sequence.
    let mut x = 0x9E37_79B9_7F4A_7C15u64;
    let blob: Vec<u8> = (0..8192)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x as u8
        })
        .collect();
    let mut seq = 0;
    for (i, m) in mcap::MessageStream::new(bag).unwrap().enumerate() {
        let m = m.unwrap();
        w.write(&m).unwrap();
        if i % 50 == 49 {
            for _ in 0..20 {
                seq += 1;
                w.write(&mcap::Message {
                    channel: camera.clone(),
                    sequence: seq,
                    log_time: m.log_time,
                    publish_time: m.log_time,
                    data: Cow::Borrowed(&blob),
                })
                .unwrap();
            }
        }
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

#[test]
#[ignore = "needs moto's S3 server: .ci/run installs it and runs these with --ignored"]
fn mcap_objects_are_read_by_ranges_not_whole() {
    let moto = Moto::start();
    moto.make_bucket("fleet");
    let bag =
        with_camera(&std::fs::read(repo("sample_logs/mcap/cut_in_collision_7.mcap")).unwrap());
    let size = bag.len() as u64;
    moto.put("fleet", "cam/cut_in.mcap", &bag);
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("cut_in.mcap"), &bag).unwrap();
    let local = moto.run(&[
        "-q",
        "scan",
        dir.path().join("cut_in.mcap").to_str().unwrap(),
        "--out",
        dir.path().join("l").to_str().unwrap(),
    ]);
    assert_eq!(local.status.code(), Some(3), "{}", stderr(&local));
    let remote = moto.run(&[
        "-q",
        "scan",
        "s3://fleet/cam/cut_in.mcap",
        "--out",
        dir.path().join("r").to_str().unwrap(),
    ]);
    assert_eq!(remote.status.code(), Some(3), "{}", stderr(&remote));
    let read = |p: &str| std::fs::read_to_string(dir.path().join(p)).unwrap();
    assert_eq!(
        read("l/events.csv").replace(&format!("{}/", dir.path().display()), ""),
        read("r/events.csv").replace("s3://fleet/cam/", "")
    );
    let summary: serde_json::Value = serde_json::from_str(&read("r/summary.json")).unwrap();
    let fetched = summary["timing"]["bytes_fetched_from_storage"]
        .as_u64()
        .unwrap();
    eprintln!("fetched {fetched} of {size} bytes");
    assert!(
        fetched > 0 && (fetched as f64) < 0.5 * size as f64,
        "fetched {fetched} of {size} bytes"
    );
}
