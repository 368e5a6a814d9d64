//! `mlcp-audit scan` with an MLCP: a model file trained on scripted windows, the model card in
//! the summary, and the error for a missing default model.

use crate::common;
use crate::scan_common;

use common::{stderr, stdout, Workdir};
use mlcp_frame::io::{write, TableFormat};
use scan_common::{cut_in, fixture_model, near_miss, safe};

#[test]
fn model_alerts_cut_ins_ahead_and_stays_quiet_on_safe_logs() {
    let w = Workdir::new();
    fixture_model().save(w.path("m.mlcp")).unwrap();
    std::fs::create_dir_all(w.path("logs")).unwrap();
    for s in 0..4u64 {
        write(
            &cut_in(s),
            &w.path(&format!("logs/cut_{s}.parquet")),
            TableFormat::Parquet,
        )
        .unwrap();
        write(
            &near_miss(s),
            &w.path(&format!("logs/miss_{s}.csv")),
            TableFormat::Csv,
        )
        .unwrap();
        write(
            &safe(s, 60.0),
            &w.path(&format!("logs/safe_{s}.parquet")),
            TableFormat::Parquet,
        )
        .unwrap();
    }
    let o = w.run(&[
        "-q", "scan", "logs", "--model", "m.mlcp", "--out", "out", "--jobs", "2",
    ]);
    assert_eq!(o.status.code(), Some(3), "{}{}", stdout(&o), stderr(&o));
    let events = std::fs::read_to_string(w.path("out/events.csv")).unwrap();
    let collisions: Vec<&str> = events
        .lines()
        .filter(|l| common::kind_is(l, "collision"))
        .collect();
    assert_eq!(collisions.len(), 4, "{events}");
    for c in &collisions {
        assert!(c.contains("cut_"), "{c}");
        assert!(c.contains(",other,1,cut_in,"), "{c}");
    }
    assert!(
        !events.contains("safe_"),
        "alerts on safe traffic: {events}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(w.path("out/summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["model_card"]["name"], "scan-fixture");
    assert!(summary["model_path"].as_str().unwrap().ends_with("m.mlcp"));
    assert_eq!(summary["window"]["lead_s"], 1.0);
    let ahead = summary["events"]["collisions_alerted_1s_ahead"]
        .as_u64()
        .unwrap();
    assert!(
        ahead >= 3,
        "only {ahead} of 4 cut-ins alerted 1 s ahead: {events}"
    );
}

#[test]
fn missing_default_model_says_how_to_get_one() {
    let w = Workdir::new();
    write(&safe(1, 10.0), &w.path("s.csv"), TableFormat::Csv).unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_mlcp-audit"))
        .args(["scan", "s.csv"])
        .current_dir(w.dir.path())
        .env("MLCP_AUDIT_MODEL", w.path("nope.mlcp"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(
        err.contains("nope.mlcp") && err.contains("mlcp-audit train") && err.contains("--ttc"),
        "{err}"
    );
}

#[test]
fn corrupt_model_file_is_a_clear_error() {
    let w = Workdir::new();
    write(&safe(1, 10.0), &w.path("s.csv"), TableFormat::Csv).unwrap();
    w.write("bad.mlcp", "{ not a model");
    let o = w.run(&["scan", "s.csv", "--model", "bad.mlcp"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("bad.mlcp"), "{}", stderr(&o));
}
