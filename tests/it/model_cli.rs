//! The default model travels inside the binary: a copy of the binary alone, run outside the
//! source tree, scans and queries with it; `model show` and `model export` give its card and
//! bytes, which equal `models/` in the checkout.

use crate::common;

use common::{stderr, stdout, Workdir};
use mlcp_model::bundled::sha256_hex;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn checkout(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// A work folder holding a copy of the binary (`bin/mlcp-audit`) and one sample log
/// (`logs/cut.csv`), and nothing else from the checkout.
struct Lone {
    w: Workdir,
    bin: PathBuf,
}

impl Lone {
    fn new() -> Lone {
        let w = Workdir::new();
        let bin = w.path("bin/mlcp-audit");
        std::fs::create_dir_all(bin.parent().unwrap()).unwrap();
        std::fs::copy(env!("CARGO_BIN_EXE_mlcp-audit"), &bin).unwrap();
        std::fs::create_dir_all(w.path("logs")).unwrap();
        std::fs::copy(
            checkout("sample_logs/csv/cut_in_collision_9.csv"),
            w.path("logs/cut.csv"),
        )
        .unwrap();
        Lone { w, bin }
    }

    /// Runs the copied binary in the work folder, with no model named by the environment.
    fn run(&self, args: &[&str]) -> Output {
        Command::new(&self.bin)
            .args(args)
            .current_dir(self.w.dir.path())
            .env_remove("MLCP_AUDIT_MODEL")
            .output()
            .unwrap()
    }
}

fn model_file_sha() -> String {
    sha256_hex(&std::fs::read(checkout("models/default.mlcp")).unwrap())
}

fn card_file() -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(checkout("models/default.card.json")).unwrap())
        .unwrap()
}

#[test]
fn binary_alone_scans_with_the_built_in_model() {
    let lone = Lone::new();
    let o = lone.run(&["-q", "scan", "logs", "--out", "out"]);
    assert_eq!(o.status.code(), Some(3), "{}{}", stdout(&o), stderr(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(lone.w.path("out/summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["model_path"], "embedded:default.mlcp");
    assert_eq!(summary["model_sha256"], model_file_sha().as_str());
    // The bundled card's alert policy: the union nests the model's card.
    let card = card_file();
    assert_eq!(summary["model_card"]["kind"], "or_ttc");
    assert_eq!(summary["model_card"]["model"], card);
    assert_eq!(
        summary["model_card"]["ttc_s"],
        card["alert_policy"]["ttc_s"]
    );
    let events = std::fs::read_to_string(lone.w.path("out/events.csv")).unwrap();
    assert!(events.contains(",collision,"), "{events}");
    assert!(events.contains(",alert,"), "{events}");

    // The risk report names the same model and hash.
    let o = lone.run(&[
        "-q", "report", "out", "--out", "risk", "--format", "json,md",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}{}", stdout(&o), stderr(&o));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(lone.w.path("risk/report.json")).unwrap())
            .unwrap();
    assert_eq!(report["scans"][0]["model_source"], "embedded:default.mlcp");
    assert_eq!(
        report["scans"][0]["model_sha256"],
        model_file_sha().as_str()
    );
    assert_eq!(
        report["scans"][0]["model_name"],
        "default or TTC < 2 s (lateral 1.5 s, with accelerations)"
    );
    assert_eq!(
        report["scans"][0]["model_data_sha256"],
        card["data"]["sha256"]
    );
    let md = std::fs::read_to_string(lone.w.path("risk/report.md")).unwrap();
    assert!(md.contains("embedded:default.mlcp"), "{md}");
}

#[test]
fn binary_alone_queries_with_the_built_in_model() {
    let lone = Lone::new();
    let o = lone.run(&[
        "query",
        "logs/cut.csv",
        "--collision",
        "1",
        "--no-counterfactual",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(3), "{}{}", stdout(&o), stderr(&o));
    let report: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    // The card's alert policy, as in `scan`: the alert says which rule raised it.
    let source = report["alert"]["source"].as_str().unwrap_or_default();
    assert!(
        ["model", "ttc", "model+ttc"].contains(&source),
        "{}",
        stdout(&o)
    );
    assert!(report["scorer"]
        .as_str()
        .unwrap()
        .ends_with("|ttc<2.0s,lat1.5s,accel"));
    // `--no-ttc-accel` sets the card's accelerations aside, as in `scan`.
    let o = lone.run(&[
        "query",
        "logs/cut.csv",
        "--collision",
        "1",
        "--no-counterfactual",
        "--json",
        "--no-ttc-accel",
    ]);
    assert_eq!(o.status.code(), Some(3), "{}{}", stdout(&o), stderr(&o));
    let report: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert!(report["scorer"]
        .as_str()
        .unwrap()
        .ends_with("|ttc<2.0s,lat1.5s"));
    let o = lone.run(&[
        "query",
        "logs/cut.csv",
        "--collision",
        "1",
        "--threshold",
        "1",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("silence it"), "{}", stderr(&o));
}

#[test]
fn binary_holds_no_path_into_the_source_tree_for_data() {
    let bytes = std::fs::read(env!("CARGO_BIN_EXE_mlcp-audit")).unwrap();
    for dir in ["models", "configs", "sample_logs"] {
        let needle = format!("{}/{dir}", env!("CARGO_MANIFEST_DIR"));
        assert!(
            memchr::memmem::find(&bytes, needle.as_bytes()).is_none(),
            "the binary names {needle}"
        );
    }
}

#[test]
fn model_show_prints_the_built_in_card_and_its_hash() {
    let lone = Lone::new();
    let o = lone.run(&["model", "show"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let md = std::fs::read_to_string(checkout("models/default.card.md")).unwrap();
    let first_heading = md.lines().find(|l| l.starts_with('#')).unwrap();
    assert!(stdout(&o).contains(first_heading), "{}", stdout(&o));
    assert!(stdout(&o).contains(&model_file_sha()), "{}", stdout(&o));

    let o = lone.run(&["model", "show", "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["source"], "embedded:default.mlcp");
    assert_eq!(v["sha256"], model_file_sha().as_str());
    let card = card_file();
    assert_eq!(v["card"], card);
}

#[test]
fn model_show_of_a_file_and_of_a_bad_file() {
    let lone = Lone::new();
    std::fs::copy(checkout("models/default.mlcp"), lone.w.path("m.mlcp")).unwrap();
    let o = lone.run(&["model", "show", "m.mlcp", "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["source"], "m.mlcp");
    assert_eq!(v["sha256"], model_file_sha().as_str());

    lone.w.write("bad.mlcp", "{ not a model");
    let o = lone.run(&["model", "show", "bad.mlcp"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("bad.mlcp"), "{}", stderr(&o));
    let o = lone.run(&["model", "show", "missing.mlcp"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("missing.mlcp"), "{}", stderr(&o));
}

#[test]
fn model_export_writes_the_built_in_files_and_they_scan_the_same() {
    let lone = Lone::new();
    let o = lone.run(&["model", "export", "exported"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    for name in ["default.mlcp", "default.card.md", "default.card.json"] {
        assert_eq!(
            std::fs::read(lone.w.path(&format!("exported/{name}"))).unwrap(),
            std::fs::read(checkout(&format!("models/{name}"))).unwrap(),
            "{name}"
        );
    }
    let again = lone.run(&["model", "export", "exported"]);
    assert_eq!(again.status.code(), Some(1));
    assert!(stderr(&again).contains("--force"), "{}", stderr(&again));
    let forced = lone.run(&["model", "export", "exported", "--force"]);
    assert_eq!(forced.status.code(), Some(0), "{}", stderr(&forced));

    // The exported file, given with --model, scans exactly as the built-in copy.
    let a = lone.run(&["-q", "scan", "logs", "--out", "a"]);
    let b = lone.run(&[
        "-q",
        "scan",
        "logs",
        "--out",
        "b",
        "--model",
        "exported/default.mlcp",
    ]);
    assert_eq!(a.status.code(), b.status.code());
    assert_eq!(
        std::fs::read_to_string(lone.w.path("a/events.csv")).unwrap(),
        std::fs::read_to_string(lone.w.path("b/events.csv")).unwrap()
    );
}
