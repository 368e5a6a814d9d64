//! `train --family dtw-svm|lstm` then `scan --model` on the sample logs, end to end with the real
//! binary: the model file carries its family, the scan runs with it and finds every collision of
//! `sample_logs/truth.csv`; an unknown family is an error naming the file.

use crate::common;

use common::{csv_rows, stderr, stdout, Workdir};
use mlcp_model::Mlcp;
use mlcp_train::synthetic::write_dataset;
use std::path::Path;

fn sample_logs() -> String {
    format!("{}/sample_logs", env!("CARGO_MANIFEST_DIR"))
}

/// Trains a `family` model on a small synthetic data set in `w` (with `extra` flags) and
/// returns the run's output; the model is `w/m.mlcp`.
fn train(w: &Workdir, family: &str, extra: &[&str]) -> std::process::Output {
    write_dataset(&w.path("data"), 70, 3, 11).expect("synthetic data");
    let mut args = vec![
        "-q",
        "train",
        "--data",
        "data",
        "--out",
        "m.mlcp",
        "--alert-fpr",
        "0.05",
        "--family",
        family,
    ];
    args.extend_from_slice(extra);
    w.run(&args)
}

/// Scans the sample logs with `model` and checks that every truth collision is reported.
fn scan_finds_the_sample_collisions(w: &Workdir, model: &Path, family: &str) {
    let o = w.run(&[
        "-q",
        "scan",
        &sample_logs(),
        "--model",
        model.to_str().unwrap(),
        "--out",
        "out",
    ]);
    assert_eq!(o.status.code(), Some(3), "{}{}", stdout(&o), stderr(&o));
    let truth = std::fs::read_to_string(format!("{}/truth.csv", sample_logs())).unwrap();
    let want = csv_rows(&truth)
        .iter()
        .filter(|t| !t["collision_t"].is_empty())
        .count();
    let events = std::fs::read_to_string(w.path("out/events.csv")).unwrap();
    let got = csv_rows(&events)
        .iter()
        .filter(|e| e["kind"] == "collision")
        .count();
    assert!(want >= 6, "{want} truth collisions");
    assert_eq!(got, want, "{events}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(w.path("out/summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["model_card"]["family"], family, "{summary}");
}

#[test]
fn dtw_svm_model_file_trains_and_scans_the_sample_logs() {
    let w = Workdir::new();
    let o = train(&w, "dtw-svm", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("dtw-svm"), "{}", stdout(&o));
    let m = Mlcp::load(w.path("m.mlcp")).expect("model loads");
    assert_eq!(m.family(), "dtw-svm");
    let c = m.card();
    assert!(c.metrics.test_majority.f1 > 0.7, "{:?}", c.metrics);
    assert!(c.command.contains("--family dtw-svm"), "{}", c.command);
    scan_finds_the_sample_collisions(&w, &w.path("m.mlcp"), "dtw-svm");
}

#[cfg(feature = "lstm")]
#[test]
fn lstm_model_file_trains_and_scans_the_sample_logs() {
    let w = Workdir::new();
    // A small net (the defaults are 32 units, up to 150 epochs): candle is unoptimised in
    // test builds, and this checks the pipeline, not the LSTM's best quality.
    let o = train(&w, "lstm", &["--lstm-hidden", "8", "--lstm-epochs", "40"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let m = Mlcp::load(w.path("m.mlcp")).expect("model loads");
    assert_eq!(m.family(), "lstm");
    assert!(
        m.card()
            .command
            .contains("--lstm-hidden 8 --lstm-epochs 40"),
        "{}",
        m.card().command
    );
    assert!(
        m.card().metrics.test_majority.f1 > 0.7,
        "{:?}",
        m.card().metrics
    );
    scan_finds_the_sample_collisions(&w, &w.path("m.mlcp"), "lstm");
}

#[cfg(not(feature = "lstm"))]
#[test]
fn lstm_training_without_the_feature_says_how_to_get_it() {
    let w = Workdir::new();
    let o = train(&w, "lstm", &[]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    assert!(stderr(&o).contains("--features lstm"), "{}", stderr(&o));
}

#[test]
fn scan_with_an_unknown_family_names_the_file() {
    let w = Workdir::new();
    let text = r#"{"format":"mlcp-audit-model","format_version":1,"family":"gbm"}"#;
    let p = w.write("odd.mlcp", text);
    let o = w.run(&[
        "-q",
        "scan",
        &sample_logs(),
        "--model",
        p.to_str().unwrap(),
        "--out",
        "out",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    let e = stderr(&o);
    assert!(
        e.contains("odd.mlcp") && e.contains("unknown model family `gbm`"),
        "{e}"
    );
}
