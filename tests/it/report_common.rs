//! Helpers of the report integration tests: sample logs made by the tool, scanned by the real
//! binary, and reading `report.json`.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Output;

#[allow(unused_imports)] // not every test file uses every helper
pub use crate::common::{csv_rows, stderr, stdout, Workdir};

/// `mlcp-audit samples --out logs` then `scan logs --out scan` (exit 3: collisions found).
pub fn sample_scan(w: &Workdir) -> PathBuf {
    let o = w.run(&["-q", "samples", "--out", "logs"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = w.run(&["-q", "scan", "logs", "--out", "scan"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    w.path("scan")
}

/// Runs `mlcp-audit report ARGS` and expects success.
pub fn report_ok(w: &Workdir, args: &[&str]) -> Output {
    let mut all = vec!["-q", "report"];
    all.extend_from_slice(args);
    let o = w.run(&all);
    assert_eq!(o.status.code(), Some(0), "{}\n{}", stdout(&o), stderr(&o));
    o
}

pub fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

pub fn f(v: &serde_json::Value, ptr: &str) -> f64 {
    v.pointer(ptr)
        .and_then(|x| x.as_f64())
        .unwrap_or_else(|| panic!("{ptr} is not a number: {:?}", v.pointer(ptr)))
}
