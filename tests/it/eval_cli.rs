//! `mlcp-audit eval` end to end on a synthetic generated-data directory: every experiment's
//! tables and plots, and bad inputs.

use mlcp_train::synthetic::write_dataset;
use std::process::Command;

/// The binary under test; `MLCP_AUDIT_BIN` overrides it (several worktrees share one target
/// directory here, and the last build's binary wins at `CARGO_BIN_EXE_mlcp-audit`).
fn bin() -> Command {
    match std::env::var_os("MLCP_AUDIT_BIN") {
        Some(p) => Command::new(p),
        None => Command::new(env!("CARGO_BIN_EXE_mlcp-audit")),
    }
}

#[test]
fn all_experiments_write_tables_and_plots() {
    let work = tempfile::tempdir().unwrap();
    let data = work.path().join("data");
    write_dataset(&data, 60, 3, 5).unwrap();
    let out = work.path().join("reports/eval");
    let model = work.path().join("m.mlcp");
    let o = bin()
        .args([
            "-q",
            "train",
            "--trees",
            "20",
            "--alert-fpr",
            "0.05",
            "--data",
        ])
        .arg(&data)
        .arg("--out")
        .arg(&model)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = bin()
        .args([
            "-q",
            "eval",
            "--experiment",
            "all",
            "--trees",
            "20",
            "--max-lead",
            "3",
            "--no-linfa-forests",
            // The LSTM (in `--features lstm` builds) has its own tests; at the dev profile's
            // opt-level 0 for candle it would take minutes here.
            "--no-lstm",
            "--data",
        ])
        .arg(&data)
        .arg("--model")
        .arg(&model)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let read =
        |n: &str| std::fs::read_to_string(out.join(n)).unwrap_or_else(|e| panic!("{n}: {e}"));
    let t1 = read("table1.md");
    for row in [
        "Random forest (ours: CART)",
        "SVM (linfa-svm, Gaussian kernel)",
        "SVM (smartcore SVC, DTW kernel)",
        "TTC threshold rule",
        "RSS minimum safe distance",
        "Model file",
    ] {
        assert!(t1.contains(row), "table1.md lacks {row}:\n{t1}");
    }
    assert!(read("table1.csv").starts_with("lead_s,model,recall"));
    let lt = read("lead_time.csv");
    // Header + 3 lead times x 5 models (forest, two SVMs, TTC, RSS).
    assert_eq!(lt.lines().count(), 1 + 3 * 5, "{lt}");
    assert!(read("lead_time.md").contains("| 3 |"));
    let png = std::fs::read(out.join("lead_time.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    assert!(read("lead_time.svg").contains("lead time X"));
    let rud = read("rudimentary.md");
    assert!(rud.contains("of 180"), "{rud}");
    assert!(read("variants.md").contains("variant paths (120 windows)"));
    assert!(read("variants.csv").lines().count() == 2);
    // The forest beats the RSS rule on this data.
    let f1 = |name: &str| -> f64 {
        let line = read("table1.csv")
            .lines()
            .find(|l| l.contains(name))
            .unwrap()
            .to_string();
        line.split(',').nth(4).unwrap().parse().unwrap()
    };
    assert!(f1("ours: CART") > f1("RSS"), "forest F1 not above RSS");
}

#[test]
fn bad_eval_inputs() {
    let work = tempfile::tempdir().unwrap();
    let o = bin()
        .args(["eval", "--experiment", "table9", "--data", "x"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let junk = work.path().join("junk.mlcp");
    std::fs::write(&junk, "{}").unwrap();
    let o = bin()
        .args(["-q", "eval", "--data"])
        .arg(work.path())
        .arg("--model")
        .arg(&junk)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not an mlcp-audit model"));
    let o = bin()
        .args(["-q", "eval", "--data"])
        .arg(work.path())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("paths.parquet"));
}
