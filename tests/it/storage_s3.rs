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

use crate::emulator_common::{self as suite, LocalStore};
use crate::s3_common;

use s3_common::{stderr, stdout, Moto};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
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
    let lines = moto.manifest_lines("fleet", "sharded/manifest/part-0000-of-0001.jsonl");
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

// The bodies shared with the `az://` and `gs://` suites (tests/it/emulator_common.rs).

#[test]
#[ignore = "needs moto's S3 server: .ci/run installs it and runs these with --ignored"]
fn a_prefix_scan_equals_the_scan_of_the_same_files_on_disk() {
    suite::a_prefix_scan_equals_the_scan_of_the_same_files_on_disk(&Moto::start());
}

#[test]
#[ignore = "needs moto's S3 server: .ci/run installs it and runs these with --ignored"]
fn a_killed_scan_rerun_ends_as_an_uninterrupted_one_with_no_log_twice() {
    suite::a_killed_scan_rerun_ends_as_an_uninterrupted_one_with_no_log_twice(&Moto::start());
}

#[test]
#[ignore = "needs moto's S3 server: .ci/run installs it and runs these with --ignored"]
fn mcap_objects_are_read_by_ranges_not_whole() {
    suite::mcap_objects_are_read_by_ranges_not_whole(&Moto::start());
}
