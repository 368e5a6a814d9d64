//! Tests of loading scan folders and querying them.

use super::*;
use mlcp_fault::{FaultVerdict, Party, Rule};
use mlcp_frame::io::{write_csv_df, write_parquet_df};
use mlcp_scan::events::{Event, EventKind};
use mlcp_scan::report::{events_frame, logs_frame, LogEvent, LogRow};
use std::path::Path;

fn event(kind: EventKind, other: u64, t: f64, lead: Option<f64>, fault: Party) -> Event {
    Event {
        ego_id: 0,
        other_id: other,
        kind,
        start_t: t,
        end_t: t + 0.4,
        peak_score: (kind == EventKind::Alert).then_some(0.9),
        peak_t: (kind == EventKind::Alert).then_some(t + 0.2),
        collision_t: lead.map(|l| t + l),
        lead_time_s: lead,
        source: None,
        fault: FaultVerdict {
            at_fault: fault,
            at_fault_id: (fault == Party::Other).then_some(other),
            rule: if fault == Party::Other {
                Rule::CutIn
            } else {
                Rule::Unclear
            },
            evidence: "{}".into(),
        },
    }
}

fn log_row(log: &str, status: &str, hours: Option<f64>, alerts: u64, collisions: u64) -> LogRow {
    LogRow {
        log: log.into(),
        format: if status == "ok" {
            "mcap".into()
        } else {
            String::new()
        },
        status: status.into(),
        error: if status == "ok" {
            String::new()
        } else {
            "bad magic".into()
        },
        duration_s: hours.map(|h| h * 3600.0),
        distance_km: hours.map(|h| h * 100.0),
        n_actors: hours.map(|_| 5),
        n_alerts: alerts,
        n_collisions: collisions,
        n_contacts: 0,
        n_gaps: None,
        start_time_ns: (status == "ok").then_some(START_NS),
    }
}

/// 2026-12-25T00:00:00Z, the start every scanned test log is given.
const START_NS: i64 = 1_798_156_800_000_000_000;

fn write_scan(dir: &Path, events: &[LogEvent], logs: &[LogRow]) {
    std::fs::create_dir_all(dir).unwrap();
    write_parquet_df(&events_frame(events).unwrap(), &dir.join("events.parquet")).unwrap();
    let logs = logs_frame(logs).unwrap();
    write_csv_df(&logs, &dir.join("logs.csv")).unwrap();
    write_parquet_df(&logs, &dir.join("logs.parquet")).unwrap();
}

fn fleet(root: &Path) -> Vec<PathBuf> {
    let a = root.join("a");
    let b = root.join("b");
    let ev = |log: &str, e: Event| LogEvent {
        log: log.into(),
        log_start_ns: Some(START_NS),
        event: e,
    };
    write_scan(
        &a,
        &[
            ev(
                "a1.mcap",
                event(EventKind::Alert, 2, 10.0, Some(1.2), Party::Other),
            ),
            ev(
                "a1.mcap",
                event(EventKind::Collision, 2, 11.2, Some(1.2), Party::Other),
            ),
            ev(
                "a2.mcap",
                event(EventKind::Alert, 3, 5.0, None, Party::Unclear),
            ),
        ],
        &[
            log_row("a1.mcap", "ok", Some(1.0), 1, 1),
            log_row("a2.mcap", "ok", Some(0.5), 1, 0),
            log_row("bad.mcap", "error", None, 0, 0),
        ],
    );
    // A second folder with no events at all and only a failed log: its empty columns must
    // still stack with the first folder's.
    write_scan(&b, &[], &[log_row("b1.mcap", "error", None, 0, 0)]);
    vec![a, b]
}

#[test]
fn folders_stack_with_a_scan_column_and_typed_columns() {
    let tmp = tempfile::tempdir().unwrap();
    let t = ScanTables::load(&fleet(tmp.path())).unwrap();
    assert_eq!(t.events.height(), 3);
    assert_eq!(t.logs.height(), 4);
    assert_eq!(
        t.logs.column("duration_s").unwrap().dtype(),
        &DataType::Float64
    );
    assert_eq!(
        t.logs.column("n_alerts").unwrap().dtype(),
        &DataType::UInt64
    );
    let scans: Vec<String> = t
        .logs
        .column("scan")
        .unwrap()
        .str()
        .unwrap()
        .iter()
        .map(|s| s.unwrap().to_string())
        .collect();
    assert!(scans[0].ends_with('a') && scans[3].ends_with('b'));
    assert_eq!(t.readable_logs().len(), 2);
}

#[test]
fn queries_answer_the_readme_examples() {
    let tmp = tempfile::tempdir().unwrap();
    let t = ScanTables::load(&fleet(tmp.path())).unwrap();
    let at_fault = run(
        &t,
        None,
        "SELECT log, collision_t, at_fault, at_fault_id, rule FROM events WHERE kind = 'collision'",
    )
    .unwrap();
    assert_eq!(at_fault.height(), 1);
    assert_eq!(
        at_fault
            .column("at_fault_id")
            .unwrap()
            .i64()
            .unwrap()
            .get(0),
        Some(2)
    );
    let late = run(
        &t,
        None,
        "SELECT log, lead_time_s FROM events WHERE kind = 'alert' AND (lead_time_s IS NULL OR lead_time_s < 1.0)",
    )
    .unwrap();
    assert_eq!(late.height(), 1);
    let rate = run(
        &t,
        None,
        "SELECT log, n_alerts / (duration_s / 3600.0) AS alerts_per_hour FROM logs \
         WHERE status = 'ok' ORDER BY alerts_per_hour DESC LIMIT 1",
    )
    .unwrap();
    assert_eq!(
        rate.column("log").unwrap().str().unwrap().get(0),
        Some("a2.mcap")
    );
    let v = rate
        .column("alerts_per_hour")
        .unwrap()
        .f64()
        .unwrap()
        .get(0);
    assert!((v.unwrap() - 2.0).abs() < 1e-9);
}

#[test]
fn absolute_times_are_timestamps_that_sql_can_compare() {
    let tmp = tempfile::tempdir().unwrap();
    let t = ScanTables::load(&fleet(tmp.path())).unwrap();
    let ts = mlcp_scan::report::timestamp_type();
    assert_eq!(t.logs.column("start_time").unwrap().dtype(), &ts);
    assert_eq!(t.events.column("collision_time").unwrap().dtype(), &ts);
    // The failed log has no start; every scanned one has the fleet's.
    assert_eq!(t.logs.column("start_time").unwrap().null_count(), 2);
    let c = run(
        &t,
        None,
        "SELECT log, collision_t, collision_time FROM events \
         WHERE kind = 'collision' AND collision_time > start_time ORDER BY collision_time",
    )
    .unwrap();
    assert_eq!(c.height(), 1);
    let t_rel = c
        .column("collision_t")
        .unwrap()
        .f64()
        .unwrap()
        .get(0)
        .unwrap();
    let abs = c
        .column("collision_time")
        .unwrap()
        .cast(&DataType::Int64)
        .unwrap()
        .i64()
        .unwrap()
        .get(0)
        .unwrap();
    assert_eq!(abs, START_NS + (t_rel * 1e9).round() as i64);
}

/// A folder written before schema version 2 (unsigned ids, `logs.csv` only) stacks with a new
/// one: ids are read as Int64 in both, the missing timestamps are null.
#[test]
fn an_older_scan_folder_stacks_with_a_new_one() {
    let tmp = tempfile::tempdir().unwrap();
    let mut dirs = fleet(tmp.path());
    let old = tmp.path().join("old");
    std::fs::create_dir_all(&old).unwrap();
    let mut ev = DataFrame::new_infer_height(vec![
        Column::new("log".into(), ["o1.mcap"]),
        Column::new("ego_id".into(), [0u64]),
        Column::new("other_id".into(), [7u64]),
        Column::new("kind".into(), ["alert"]),
        Column::new("start_t".into(), [1.0]),
        Column::new("end_t".into(), [2.0]),
    ])
    .unwrap();
    ParquetWriter::new(std::fs::File::create(old.join("events.parquet")).unwrap())
        .finish(&mut ev)
        .unwrap();
    std::fs::write(
        old.join("logs.csv"),
        "log,format,status,error,duration_s,distance_km,driven_s,n_actors,n_alerts,n_collisions\n\
         o1.mcap,mcap,ok,,60.0,1.0,60.0,3,1,0\n",
    )
    .unwrap();
    dirs.push(old);
    let t = ScanTables::load(&dirs).unwrap();
    assert_eq!(
        t.events.column("other_id").unwrap().dtype(),
        &DataType::Int64
    );
    assert_eq!(t.events.height(), 4);
    assert_eq!(t.logs.height(), 5);
    assert_eq!(t.logs.column("start_time").unwrap().null_count(), 3);
}

#[test]
fn bad_statements_and_columns_say_what_is_available() {
    let tmp = tempfile::tempdir().unwrap();
    let t = ScanTables::load(&fleet(tmp.path())).unwrap();
    let e = run(&t, None, "SELEC log FROM events").unwrap_err();
    assert!(matches!(e, SqlError::Parse { .. }), "{e}");
    let e = run(&t, None, "SELECT no_such_column FROM events")
        .unwrap_err()
        .to_string();
    assert!(e.contains("no_such_column"), "{e}");
    assert!(e.contains("lead_time_s (f64)"), "{e}");
    let e = run(&t, None, "SELECT * FROM trips")
        .unwrap_err()
        .to_string();
    assert!(e.contains("trips") && e.contains("available tables"), "{e}");
    assert!(run(&t, None, "   ").is_err());
}

#[test]
fn frames_are_named_only_when_used() {
    assert!(names_frames("SELECT * FROM frames WHERE t < 1").unwrap());
    assert!(names_frames("SELECT e.log FROM events e JOIN frames f ON e.log = f.log").unwrap());
    assert!(!names_frames("SELECT * FROM events").unwrap());
}

#[test]
fn not_a_scan_folder_is_named() {
    let tmp = tempfile::tempdir().unwrap();
    let e = ScanTables::load(&[tmp.path().to_path_buf()])
        .unwrap_err()
        .to_string();
    assert!(e.contains("no events.parquet"), "{e}");
    let e = ScanTables::load(&[tmp.path().join("nope")])
        .unwrap_err()
        .to_string();
    assert!(e.contains("not a folder"), "{e}");
}

#[test]
fn json_rows_keep_types_and_nulls() {
    let df = DataFrame::new_infer_height(vec![
        Column::new("a".into(), vec![Some(1.5f64), None, Some(f64::NAN)]),
        Column::new("b".into(), vec![1u64, 2, 3]),
        Column::new("c".into(), vec!["x", "<y>", "z"]),
    ])
    .unwrap();
    let v = to_json_rows(&df).unwrap();
    assert_eq!(v[0]["a"], serde_json::json!(1.5));
    assert!(v[1]["a"].is_null() && v[2]["a"].is_null());
    assert_eq!(v[1]["b"], serde_json::json!(2));
    assert_eq!(v[1]["c"], serde_json::json!("<y>"));
    let mut csv = Vec::new();
    write_csv(&df, &mut csv).unwrap();
    assert!(String::from_utf8(csv)
        .unwrap()
        .starts_with("a,b,c\n1.5,1,x\n"));
}
