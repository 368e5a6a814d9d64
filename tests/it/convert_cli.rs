//! `convert`'s `start_time` column: the real binary on a sample MCAP and on a bag whose start
//! has nanoseconds writes the log's start as `inspect --json` reports it (a UTC nanosecond
//! timestamp in Parquet, RFC 3339 text in CSV), the same in every row and after a time cut
//! (`t` stays seconds from the log's first sample); a highD recording, which records no start,
//! gets a null column.

use crate::common::{csv_rows, stderr, Workdir};
use mlcp_ingest::mcap::{self, WriteOptions};
use mlcp_ingest::ros2::synth::synthetic_frame;
use polars::prelude::*;
use std::path::{Path, PathBuf};

fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// `inspect --json`'s start time of the log at `path`.
fn inspected_start_ns(w: &Workdir, path: &str) -> Option<i64> {
    let o = w.run(&["inspect", "--json", path]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    v[0]["meta"]["start_time_ns"].as_i64()
}

/// The `start_time` column of a Parquet file as ns, with its type checked; and `t`.
fn parquet_start_and_t(path: &Path) -> (Vec<Option<i64>>, Vec<f64>) {
    let df = ParquetReader::new(std::fs::File::open(path).unwrap())
        .finish()
        .unwrap();
    let col = df.column("start_time").unwrap();
    assert_eq!(
        col.dtype(),
        &DataType::Datetime(TimeUnit::Nanoseconds, Some(TimeZone::UTC))
    );
    let start = col
        .cast(&DataType::Int64)
        .unwrap()
        .i64()
        .unwrap()
        .iter()
        .collect();
    let t = df
        .column("t")
        .unwrap()
        .f64()
        .unwrap()
        .into_no_null_iter()
        .collect();
    (start, t)
}

/// `ns` since the Unix epoch as the CSVs write instants (RFC 3339, UTC, nanoseconds, `Z`).
fn rfc3339(ns: i64) -> String {
    chrono::DateTime::from_timestamp_nanos(ns)
        .format("%Y-%m-%dT%H:%M:%S%.9fZ")
        .to_string()
}

#[test]
fn rfc3339_of_known_instants() {
    assert_eq!(rfc3339(0), "1970-01-01T00:00:00.000000000Z");
    // The instant crates/frame's own timestamp test writes.
    assert_eq!(
        rfc3339(1_766_620_800_123_456_789),
        "2025-12-25T00:00:00.123456789Z"
    );
    assert_eq!(
        rfc3339(1_700_000_000_000_000_000),
        "2023-11-14T22:13:20.000000000Z"
    );
}

#[test]
fn convert_writes_the_logs_start_time_as_inspect_reports_it() {
    let w = Workdir::new();
    let sample = repo("sample_logs/mcap/cut_in_collision_7.mcap");
    let frame = synthetic_frame(4.0, 20.0, 3, 11).unwrap();
    let odd_start = 1_766_620_800_123_456_789;
    mcap::write(
        &frame,
        &w.path("odd.mcap"),
        &WriteOptions {
            start_time_ns: odd_start,
            ..Default::default()
        },
    )
    .unwrap();
    for (log, expected) in [
        (sample.to_str().unwrap().to_string(), None),
        (
            w.path("odd.mcap").to_str().unwrap().to_string(),
            Some(odd_start),
        ),
    ] {
        let start = inspected_start_ns(&w, &log).expect("an MCAP records its start");
        if let Some(e) = expected {
            assert_eq!(start, e);
        }
        let o = w.run(&["-q", "convert", &log, "-o", "all.parquet"]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let (starts, t) = parquet_start_and_t(&w.path("all.parquet"));
        let n_rows = starts.len();
        assert!(n_rows > 10);
        assert!(
            starts.iter().all(|s| *s == Some(start)),
            "{log}: {starts:?}"
        );
        assert_eq!(t.iter().cloned().fold(f64::INFINITY, f64::min), 0.0);
        // A cut keeps `t` from the log's first sample, so the start stays the log's.
        let o = w.run(&[
            "-q",
            "convert",
            &log,
            "-o",
            "cut.parquet",
            "--start",
            "1",
            "--end",
            "2",
        ]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let (starts, t) = parquet_start_and_t(&w.path("cut.parquet"));
        assert!(starts.iter().all(|s| *s == Some(start)));
        assert!(t.iter().all(|t| (1.0..=2.0).contains(t)), "{t:?}");
        let o = w.run(&["-q", "convert", &log, "-o", "all.csv"]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let rows = csv_rows(&std::fs::read_to_string(w.path("all.csv")).unwrap());
        assert_eq!(rows.len(), n_rows);
        assert!(rows.iter().all(|r| r["start_time"] == rfc3339(start)));
    }
}

#[test]
fn convert_of_a_log_without_a_recorded_start_writes_a_null_start_time() {
    let w = Workdir::new();
    let tracks = repo("sample_logs/highd/01_tracks.csv");
    let tracks = tracks.to_str().unwrap();
    assert_eq!(inspected_start_ns(&w, tracks), None);
    let o = w.run(&["-q", "convert", tracks, "--ego", "1", "-o", "h.parquet"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let (starts, _) = parquet_start_and_t(&w.path("h.parquet"));
    assert!(!starts.is_empty() && starts.iter().all(Option::is_none));
    let o = w.run(&["-q", "convert", tracks, "--ego", "1", "-o", "h.csv"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let rows = csv_rows(&std::fs::read_to_string(w.path("h.csv")).unwrap());
    assert!(!rows.is_empty() && rows.iter().all(|r| r["start_time"].is_empty()));
}

/// A converted table scanned again keeps the log's start: `logs.csv` gives the same
/// `start_time` for the MCAP and for its CSV and Parquet copies, with no warning about the
/// column. A `start_time` cell that is not a time, or a second start in one table, is an error
/// row naming the file, the column and the row; the other logs are scanned.
#[test]
fn a_converted_table_scanned_again_keeps_the_logs_start() {
    let w = Workdir::new();
    let frame = synthetic_frame(4.0, 20.0, 3, 11).unwrap();
    let start = 1_766_620_800_123_456_789;
    std::fs::create_dir_all(w.path("logs")).unwrap();
    mcap::write(
        &frame,
        &w.path("logs/odd.mcap"),
        &WriteOptions {
            start_time_ns: start,
            ..Default::default()
        },
    )
    .unwrap();
    for ext in ["csv", "parquet"] {
        let o = w.run(&[
            "-q",
            "convert",
            w.path("logs/odd.mcap").to_str().unwrap(),
            "-o",
            w.path(&format!("logs/odd_copy.{ext}")).to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    }
    let o = w.run(&["scan", "logs", "--out", "scan"]);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stderr(&o));
    assert!(!stderr(&o).contains("ignored columns"), "{}", stderr(&o));
    let logs = csv_rows(&std::fs::read_to_string(w.path("scan/logs.csv")).unwrap());
    assert_eq!(logs.len(), 3);
    for l in &logs {
        assert_eq!(l["status"], "ok", "{l:?}");
        assert_eq!(l["start_time"], rfc3339(start), "{l:?}");
    }
    // A cut from 1.5 s: read back, its first sample is t = 0 and the log starts 1.5 s later,
    // so every absolute time is the uncut log's.
    std::fs::create_dir_all(w.path("cut")).unwrap();
    let o = w.run(&[
        "-q",
        "convert",
        w.path("logs/odd.mcap").to_str().unwrap(),
        "-o",
        w.path("cut/odd_cut.csv").to_str().unwrap(),
        "--start",
        "1.5",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = w.run(&["-q", "scan", "cut", "--out", "scan_cut"]);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stderr(&o));
    let logs = csv_rows(&std::fs::read_to_string(w.path("scan_cut/logs.csv")).unwrap());
    assert_eq!(
        logs[0]["start_time"],
        rfc3339(start + 1_500_000_000),
        "{logs:?}"
    );
    // Broken copies of the CSV: a cell that is not a time, and a second start.
    let text = std::fs::read_to_string(w.path("logs/odd_copy.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let other = rfc3339(start + 1_000_000_000);
    let swap = |line: &str, to: &str| match line.rsplit_once(',') {
        Some((head, _)) => format!("{head},{to}"),
        None => line.to_string(),
    };
    lines[3] = swap(&lines[3], "yesterday");
    std::fs::create_dir_all(w.path("bad")).unwrap();
    w.write("bad/not_a_time.csv", lines.join("\n") + "\n");
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    lines[5] = swap(&lines[5], &other);
    w.write("bad/two_starts.csv", lines.join("\n") + "\n");
    w.write("bad/fine.csv", &text);
    let o = w.run(&["-q", "scan", "bad", "--out", "scan_bad"]);
    assert_eq!(o.status.code(), Some(4), "{}", stderr(&o));
    let logs = csv_rows(&std::fs::read_to_string(w.path("scan_bad/logs.csv")).unwrap());
    let row = |name: &str| logs.iter().find(|l| l["log"].ends_with(name)).unwrap();
    assert_eq!(row("fine.csv")["status"], "ok");
    let e = &row("not_a_time.csv")["error"];
    assert!(
        e.contains("start_time") && e.contains("data row 3") && e.contains("yesterday"),
        "{e}"
    );
    let e = &row("two_starts.csv")["error"];
    assert!(
        e.contains("start_time") && e.contains("data row 5") && e.contains("another start"),
        "{e}"
    );
}
