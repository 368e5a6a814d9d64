//! `mlcp-audit samples` writes a dozen scenario logs in three formats with a truth file, and every
//! one of them reads back through `inspect` with the truth's collision inside the log.

use crate::common;
use common::*;

#[test]
fn samples_write_readable_logs_with_truth() {
    let w = Workdir::new();
    let o = w.run(&["-q", "samples", "--out", "s", "--seed", "3"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let truth = std::fs::read_to_string(w.path("s/truth.csv")).unwrap();
    let rows: Vec<Vec<String>> = truth
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    assert_eq!(rows.len(), 12);
    for f in ["mcap", "highd", "csv"] {
        assert_eq!(rows.iter().filter(|r| r[1] == f).count(), 4, "{f}");
    }
    let o = w.run(&["inspect", "s", "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    for r in &rows {
        let rep = v
            .as_array()
            .unwrap()
            .iter()
            .find(|x| x["path"].as_str().unwrap().ends_with(&r[0]))
            .unwrap_or_else(|| panic!("{} not inspected", r[0]));
        assert_eq!(rep["status"], "ok", "{}", r[0]);
        assert_eq!(rep["actors"].as_array().unwrap().len(), 3);
        if let Ok(tc) = r[5].parse::<f64>() {
            let d = rep["duration_s"].as_f64().unwrap();
            assert!(
                tc <= d + 0.06,
                "{}: collision at {tc} after the end {d}",
                r[0]
            );
        }
        let at_fault = r[7].as_str();
        match r[2].as_str() {
            "cut_in_collision" => assert_eq!(at_fault, "other"),
            "ego_rear_end" => assert_eq!(at_fault, "ego"),
            _ => assert_eq!(at_fault, "none"),
        }
    }
}
