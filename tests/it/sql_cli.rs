//! `mlcp-audit sql` over real scan outputs: the tool writes sample logs with known truth, scans
//! them, and the README's example queries answer from the scan; bad statements, unknown columns
//! and folders that are not scans fail with exit code 1 and a message naming what is available.

use crate::common;
use common::*;

/// Samples (seed 3) scanned into `scan/`; the bundled model; shared by the tests of one run.
fn scanned() -> Workdir {
    let w = Workdir::new();
    let o = w.run(&["-q", "samples", "--out", "logs", "--seed", "3"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = w.run(&["-q", "scan", "logs", "--out", "scan"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    w
}

fn json(w: &Workdir, args: &[&str]) -> Vec<serde_json::Value> {
    let mut all = vec!["sql"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--over", "scan", "--format", "json"]);
    let o = w.run(&all);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    serde_json::from_str::<serde_json::Value>(&stdout(&o))
        .unwrap()
        .as_array()
        .unwrap()
        .clone()
}

/// truth.csv rows: (log, at_fault, at_fault_id) of the logs with a collision.
fn truth_collisions(w: &Workdir) -> Vec<(String, String, String)> {
    std::fs::read_to_string(w.path("logs/truth.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect::<Vec<_>>())
        .filter(|r| !r[5].is_empty())
        .map(|r| (r[0].clone(), r[7].clone(), r[8].clone()))
        .collect()
}

#[test]
fn readme_examples_answer_from_a_real_scan() {
    let w = scanned();
    // The at-fault vehicle of every collision, checked against the samples' truth.
    let rows = json(
        &w,
        &["SELECT log, other_id, at_fault, at_fault_id, rule FROM events WHERE kind = 'collision' ORDER BY log"],
    );
    let truth = truth_collisions(&w);
    assert_eq!(rows.len(), truth.len());
    for (log, at_fault, id) in &truth {
        let r = rows
            .iter()
            .find(|r| r["log"].as_str().unwrap().ends_with(log.as_str()))
            .unwrap_or_else(|| panic!("no collision row for {log}: {rows:?}"));
        assert_eq!(r["at_fault"], at_fault.as_str(), "{log}");
        if !id.is_empty() {
            assert_eq!(r["at_fault_id"].to_string(), *id, "{log}");
        }
    }
    // Alerts with lead time under a threshold: the same rows as filtering every event by hand.
    // The threshold splits the scan's alerts (the samples alert 1.06-1.32 s ahead, so the
    // README's `< 1.0` would compare two empty lists): some rows pass, not all.
    let all = json(&w, &["SELECT * FROM events"]);
    let mut leads: Vec<f64> = all
        .iter()
        .filter(|r| r["kind"] == "alert")
        .filter_map(|r| r["lead_time_s"].as_f64())
        .collect();
    leads.sort_by(|a, b| a.partial_cmp(b).unwrap());
    leads.dedup();
    assert!(
        leads.len() >= 2,
        "alerts with distinct lead times: {leads:?}"
    );
    let cut = 0.5 * (leads[0] + leads[1]);
    let late = json(
        &w,
        &[&format!(
            "SELECT log, start_t FROM events WHERE kind = 'alert' AND lead_time_s < {cut} ORDER BY log, start_t"
        )],
    );
    let mut want: Vec<(String, f64)> = all
        .iter()
        .filter(|r| r["kind"] == "alert" && r["lead_time_s"].as_f64().is_some_and(|l| l < cut))
        .map(|r| {
            (
                r["log"].as_str().unwrap().to_string(),
                r["start_t"].as_f64().unwrap(),
            )
        })
        .collect();
    want.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let got: Vec<(String, f64)> = late
        .iter()
        .map(|r| {
            (
                r["log"].as_str().unwrap().to_string(),
                r["start_t"].as_f64().unwrap(),
            )
        })
        .collect();
    assert_eq!(got, want);
    let n_alerts = all.iter().filter(|r| r["kind"] == "alert").count();
    assert!(
        !want.is_empty() && want.len() < n_alerts,
        "{} of {n_alerts}",
        want.len()
    );
    assert!(all.iter().any(|r| r["kind"] == "alert"));
    // Alert rate per hour, highest first: logs with alerts come before logs without.
    let rates = json(
        &w,
        &[
            "SELECT log, n_alerts, n_alerts / (duration_s / 3600.0) AS alerts_per_hour FROM logs \
           WHERE status = 'ok' ORDER BY alerts_per_hour DESC",
        ],
    );
    assert_eq!(rates.len(), 12);
    let r: Vec<f64> = rates
        .iter()
        .map(|r| r["alerts_per_hour"].as_f64().unwrap())
        .collect();
    assert!(r.windows(2).all(|p| p[0] >= p[1]), "{r:?}");
    assert!(r[0] > 0.0 && *r.last().unwrap() == 0.0);
}

#[test]
fn frames_join_events_and_csv_output() {
    let w = scanned();
    let rows = json(
        &w,
        &[
            "SELECT e.log, COUNT(*) AS samples FROM events e JOIN frames f ON e.log = f.log \
           WHERE e.kind = 'collision' AND f.t <= e.collision_t GROUP BY e.log ORDER BY e.log",
        ],
    );
    assert_eq!(rows.len(), truth_collisions(&w).len());
    assert!(rows.iter().all(|r| r["samples"].as_u64().unwrap() > 100));
    let o = w.run(&[
        "sql",
        "SELECT log, status FROM logs WHERE status = 'ok' ORDER BY log",
        "--over",
        "scan",
        "--format",
        "csv",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.starts_with("log,status\n"), "{out}");
    assert_eq!(out.lines().count(), 13);
    let o = w.run(&[
        "sql",
        "SELECT kind, COUNT(*) AS n FROM events GROUP BY kind",
        "--over",
        "scan",
        "-o",
        "kinds.parquet",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(w.path("kinds.parquet").is_file());
}

#[test]
fn bad_input_fails_with_what_is_available() {
    let w = scanned();
    let fail = |args: &[&str], want: &[&str]| {
        let o = w.run(args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {e}");
        for s in want {
            assert!(e.contains(s), "{args:?}: missing `{s}` in {e}");
        }
        assert!(!e.contains("panicked"), "{e}");
    };
    fail(
        &["sql", "SELEC * FROM events", "--over", "scan"],
        &["not a valid SQL statement", "available tables"],
    );
    fail(
        &["sql", "SELECT lead_time FROM events", "--over", "scan"],
        &["lead_time", "lead_time_s (f64)"],
    );
    fail(
        &["sql", "SELECT * FROM claims", "--over", "scan"],
        &["claims", "events (", "logs (", "frames ("],
    );
    fail(
        &["sql", "SELECT * FROM events", "--over", "logs"],
        &["not a scan output folder", "no events.parquet"],
    );
    fail(
        &[
            "sql",
            "SELECT * FROM events",
            "--over",
            "scan",
            "-o",
            "x.txt",
        ],
        &["unknown extension"],
    );
    let o = w.run(&["sql", "--schema", "--over", "scan"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stdout(&o).contains("collision_t (f64)"));
}
