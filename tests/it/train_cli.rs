//! `mlcp-audit train` end to end on synthetic generated-data directories: outputs, determinism,
//! the card's reproduce command, and each bad-input case.

use mlcp_model::Mlcp;
use mlcp_train::synthetic::write_dataset;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

/// The binary under test; `MLCP_AUDIT_BIN` overrides it (several worktrees share one target
/// directory here, and the last build's binary wins at `CARGO_BIN_EXE_mlcp-audit`).
fn bin() -> Command {
    match std::env::var_os("MLCP_AUDIT_BIN") {
        Some(p) => Command::new(p),
        None => Command::new(env!("CARGO_BIN_EXE_mlcp-audit")),
    }
}

/// One shared data set per test binary (70 batches × 7 paths).
fn data() -> &'static Path {
    static DIR: OnceLock<tempfile::TempDir> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = tempfile::tempdir().expect("tempdir");
        write_dataset(d.path(), 70, 3, 11).expect("synthetic data");
        d
    })
    .path()
}

fn train(out: &Path, extra: &[&str]) -> Output {
    // The small test set needs a looser false-alert bound than the default 1%.
    let fpr: &[&str] = if extra.contains(&"--alert-fpr") {
        &[]
    } else {
        &["--alert-fpr", "0.05"]
    };
    bin()
        .args(["-q", "train", "--data"])
        .arg(data())
        .arg("--out")
        .arg(out)
        .args(fpr)
        .args(extra)
        .output()
        .expect("run mlcp-audit")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Trains with `extra` (as [`train`]), requires success and returns the model.
fn trained(out: &Path, extra: &[&str]) -> Mlcp {
    let o = train(out, extra);
    assert!(o.status.success(), "{}", stderr(&o));
    Mlcp::load(out).expect("model loads")
}

#[test]
fn trains_a_model_with_card_and_reproduces_it_exactly() {
    let work = tempfile::tempdir().unwrap();
    let out = work.path().join("models/x1.mlcp");
    let o = train(&out, &["--trees", "40", "--seed", "3"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("F1"), "{stdout}");
    let model = Mlcp::load(&out).expect("model loads");
    assert_eq!(model.spec().n_features(), 220);
    assert_eq!(model.forest().expect("a forest").n_trees(), 40);
    let card = model.card();
    assert_eq!(card.data.sha256.len(), 64);
    assert_eq!(card.data.n_paths, 490);
    assert!(
        card.metrics.test_majority.f1 > 0.8,
        "F1 {}",
        card.metrics.test_majority.f1
    );
    assert!(card.threshold.n_calibration_negatives >= 19);
    assert!(card.threshold.calibration_false_alert_rate <= 0.05);
    let md = std::fs::read_to_string(work.path().join("models/x1.card.md")).unwrap();
    assert!(md.contains("## Alert threshold") && md.contains(&card.command));
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(work.path().join("models/x1.card.json")).unwrap())
            .unwrap();
    assert_eq!(json["params"]["n_trees"], 40);

    // The card's command rebuilds the same bytes.
    let args: Vec<String> = card
        .command
        .split_whitespace()
        .skip(1)
        .map(String::from)
        .collect();
    assert_eq!(args[0], "train");
    let again = work.path().join("models/again.mlcp");
    let mut args2 = args.clone();
    let i = args2.iter().position(|a| a == "--out").unwrap();
    args2[i + 1] = again.display().to_string();
    let o = bin().arg("-q").args(&args2).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let (a, b) = (Mlcp::load(&out).unwrap(), Mlcp::load(&again).unwrap());
    assert_eq!(a.forest(), b.forest());
    assert_eq!(a.threshold(), b.threshold());
}

#[test]
fn config_file_sets_hyperparameters_and_flags_win() {
    let work = tempfile::tempdir().unwrap();
    let cfg = work.path().join("forest.toml");
    std::fs::write(&cfg, "trees = 7\nmax_depth = 4\n").unwrap();
    let out = work.path().join("m.mlcp");
    let o = train(
        &out,
        &["--config", cfg.to_str().unwrap(), "--max-depth", "5"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let p = Mlcp::load(&out).unwrap().card().params.clone().unwrap();
    assert_eq!((p.n_trees, p.max_depth), (7, 5));

    std::fs::write(&cfg, "tres = 7\n").unwrap();
    let o = train(&out, &["--config", cfg.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("--config"), "{}", stderr(&o));
}

fn fails_with(extra: &[&str], needle: &str) {
    let work = tempfile::tempdir().unwrap();
    let o = train(&work.path().join("m.mlcp"), extra);
    assert_eq!(o.status.code(), Some(1), "{extra:?}: {}", stderr(&o));
    assert!(
        stderr(&o).contains(needle),
        "{extra:?}: expected `{needle}` in {}",
        stderr(&o)
    );
    assert!(!work.path().join("m.mlcp").exists());
}

#[test]
fn bad_flags_are_named() {
    fails_with(&["--trees", "0"], "--trees");
    fails_with(&["--max-depth", "0"], "--max-depth");
    fails_with(&["--alert-fpr", "1.5"], "--alert-fpr");
    // Checked before the fit for the sequence families too, not after minutes of training.
    fails_with(
        &["--family", "dtw-svm", "--alert-fpr", "1.5"],
        "--alert-fpr",
    );
    fails_with(&["--family", "dtw-svm", "--alert-fpr", "0"], "--alert-fpr");
    fails_with(&["--alert-fpr", "0.001"], "calibration negative");
    fails_with(&["--window", "2.1"], "whole number of steps");
    fails_with(&["--lead", "60"], "no path has a window");
    fails_with(&["--lstm-hidden", "8"], "needs --family lstm");
    fails_with(
        &["--family", "dtw-svm", "--lstm-epochs", "5"],
        "needs --family lstm",
    );
    fails_with(
        &["--family", "lstm", "--lstm-epochs", "0"],
        "--lstm-epochs must be at least 1",
    );
    fails_with(
        &["--threshold-folds", "1"],
        "--threshold-folds must be at least 2",
    );
    fails_with(
        &["--family", "dtw-svm", "--threshold-folds", "3"],
        "--threshold-folds is a forest setting",
    );
    fails_with(
        &["--ablate", "room_up"],
        "no per-step feature is called \"room_up\"",
    );
    fails_with(&["--ablate", "ttc,ttc"], "names \"ttc\" twice");
    fails_with(
        &["--family", "dtw-svm", "--ablate", "ttc"],
        "--ablate is a forest setting",
    );
    fails_with(
        &["--sliding-negatives", "0"],
        "--sliding-negatives must be a positive number of seconds",
    );
    fails_with(
        &["--family", "dtw-svm", "--sliding-negatives", "1"],
        "--sliding-negatives is a forest setting",
    );
    fails_with(
        &["--sliding-negatives", "0.3"],
        "must be a whole number of window steps",
    );
    fails_with(
        &["--sliding-negatives", "1", "--drop-late-avoiders"],
        "cannot be combined with --drop-late-avoiders",
    );
    fails_with(
        &["--sliding-positives", "0"],
        "--sliding-positives must be a positive number of seconds",
    );
    fails_with(
        &["--family", "dtw-svm", "--sliding-positives", "1"],
        "--sliding-positives is a forest setting",
    );
    fails_with(
        &["--sliding-positives", "0.5"],
        "--sliding-positives 0.5 must be a whole number of window steps",
    );
    fails_with(
        &["--threshold", "1"],
        "--threshold must be a vote share in [0, 1), got 1",
    );
    fails_with(
        &["--family", "dtw-svm", "--threshold", "0.4"],
        "--threshold is a forest setting",
    );
}

fn copy_data(to: &Path) {
    std::fs::create_dir_all(to.join("frames")).unwrap();
    for e in std::fs::read_dir(data().join("frames")).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), to.join("frames").join(e.file_name())).unwrap();
    }
    std::fs::copy(data().join("paths.parquet"), to.join("paths.parquet")).unwrap();
}

fn train_on(dir: &Path) -> Output {
    bin()
        .args(["-q", "train", "--data"])
        .arg(dir)
        .arg("--out")
        .arg(dir.join("m.mlcp"))
        .output()
        .unwrap()
}

#[test]
fn bad_data_directories_are_reported() {
    let work = tempfile::tempdir().unwrap();
    let o = train_on(work.path());
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("paths.parquet"), "{}", stderr(&o));

    // A garbage paths table.
    std::fs::write(work.path().join("paths.parquet"), b"not parquet").unwrap();
    let o = train_on(work.path());
    assert!(
        stderr(&o).contains("not a readable table"),
        "{}",
        stderr(&o)
    );

    // A missing frame file.
    let d = work.path().join("d");
    copy_data(&d);
    std::fs::remove_file(d.join("frames/path_000003.parquet")).unwrap();
    let o = train_on(&d);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("path_000003.parquet"), "{}", stderr(&o));

    // A corrupt frame file.
    std::fs::write(d.join("frames/path_000003.parquet"), b"PAR1 junk").unwrap();
    let o = train_on(&d);
    assert!(stderr(&o).contains("path_000003.parquet"), "{}", stderr(&o));
}

#[test]
fn bad_rows_in_the_paths_table_are_named() {
    use polars::prelude::*;
    let work = tempfile::tempdir().unwrap();
    let d: PathBuf = work.path().join("d");
    copy_data(&d);
    let df = ParquetReader::new(std::fs::File::open(d.join("paths.parquet")).unwrap())
        .finish()
        .unwrap();
    let mut types: Vec<String> = df
        .column("path_type")
        .unwrap()
        .str()
        .unwrap()
        .iter()
        .map(|v| v.unwrap_or("").to_string())
        .collect();
    types[5] = "wobbly".into();
    let mut df2 = df.clone();
    df2.with_column(Column::new("path_type".into(), types))
        .unwrap();
    ParquetWriter::new(std::fs::File::create(d.join("paths.parquet")).unwrap())
        .finish(&mut df2)
        .unwrap();
    let o = train_on(&d);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(e.contains("row 5") && e.contains("wobbly"), "{e}");

    let mut df3 = df.drop("ref_t").unwrap();
    ParquetWriter::new(std::fs::File::create(d.join("paths.parquet")).unwrap())
        .finish(&mut df3)
        .unwrap();
    let o = train_on(&d);
    assert!(stderr(&o).contains("ref_t"), "{}", stderr(&o));
}

#[test]
fn drop_late_avoiders_is_reported_and_recorded_in_the_card() {
    let work = tempfile::tempdir().unwrap();
    let out = work.path().join("m.mlcp");
    let o = bin()
        .args(["train", "--trees", "10", "--alert-fpr", "0.05", "--data"])
        .arg(data())
        .arg("--out")
        .arg(&out)
        .arg("--drop-late-avoiders")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    // The synthetic negatives are not near misses: nothing is left out, and it says so.
    assert!(
        stderr(&o).contains("0 late-avoider windows left out of the train and calibration parts"),
        "{}",
        stderr(&o)
    );
    let card = Mlcp::load(&out).unwrap().card().clone();
    assert!(
        card.command.ends_with(" --drop-late-avoiders"),
        "{}",
        card.command
    );
}

#[test]
fn threshold_folds_sets_the_threshold_on_every_train_and_calibration_negative() {
    let work = tempfile::tempdir().unwrap();
    let out = work.path().join("m.mlcp");
    let o = train(&out, &["--trees", "10", "--threshold-folds", "3"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let card = Mlcp::load(&out).unwrap().card().clone();
    assert!(
        card.command.ends_with(" --threshold-folds 3"),
        "{}",
        card.command
    );
    let t = &card.threshold;
    assert!(t.method.starts_with("cross-conformal"), "{}", t.method);
    let negatives = |part: &str| card.split.windows[part][0];
    assert_eq!(
        t.n_calibration_negatives,
        negatives("train") + negatives("calibration")
    );
    assert!(t.calibration_false_alert_rate <= 0.05, "{t:?}");
    assert!(t.value > 0.0 && t.value < 1.0, "{t:?}");
}

/// `--threshold P` stores P instead of the conformal threshold; the card says where it came
/// from, keeps the conformal value it replaced, and reports the false-alert rates at P. The
/// forest is the same as without the flag (the same seed), and the model scores at P.
/// `--or-ttc S --or-ttc-threshold P [--or-ttc-lateral L]` stores an alert policy on the card
/// (the forest is the same), the card's reproduce command and markdown say so, and bad or
/// incomplete values are refused before training.
#[test]
fn an_alert_policy_is_stored_on_the_card() {
    let work = tempfile::tempdir().unwrap();
    let plain = trained(&work.path().join("plain.mlcp"), &["--trees", "10"]);
    assert!(plain.card().alert_policy.is_none());
    let out = work.path().join("policy.mlcp");
    let flags = [
        "--trees",
        "10",
        "--or-ttc",
        "2",
        "--or-ttc-threshold",
        "0.35",
        "--or-ttc-lateral",
        "1",
    ];
    let m = trained(&out, &flags);
    assert_eq!(m.forest(), plain.forest(), "the same forest");
    assert_eq!(
        m.threshold(),
        plain.threshold(),
        "the model alone's threshold"
    );
    let a = m.card().alert_policy.clone().expect("a policy");
    assert_eq!(
        (a.ttc_s, a.threshold, a.ttc_lateral_s),
        (2.0, 0.35, Some(1.0))
    );
    assert!(
        m.card()
            .command
            .ends_with(" --or-ttc 2 --or-ttc-threshold 0.35 --or-ttc-lateral 1"),
        "{}",
        m.card().command
    );
    let md = std::fs::read_to_string(work.path().join("policy.card.md")).unwrap();
    assert!(md.contains("## Alert policy"), "{md}");
    assert!(md.contains("for at most **1 s** of it"), "{md}");
    // Without the cap the policy has none.
    let m = trained(
        &work.path().join("uncapped.mlcp"),
        &[
            "--trees",
            "10",
            "--or-ttc",
            "2",
            "--or-ttc-threshold",
            "0.35",
        ],
    );
    assert_eq!(m.card().alert_policy.as_ref().unwrap().ttc_lateral_s, None);
    fails_with(
        &[
            "--or-ttc",
            "2",
            "--or-ttc-threshold",
            "0.35",
            "--or-ttc-lateral=-1",
        ],
        "--or-ttc-lateral must be a non-negative number of seconds",
    );
    fails_with(
        &["--or-ttc", "2", "--or-ttc-threshold", "1"],
        "--or-ttc-threshold must be a score in [0, 1)",
    );
    fails_with(
        &["--or-ttc", "0", "--or-ttc-threshold", "0.3"],
        "--or-ttc 0",
    );
    // Each needs --or-ttc (and --or-ttc the threshold): a usage error.
    for extra in [
        &["--or-ttc-lateral", "1"][..],
        &["--or-ttc-threshold", "0.3"][..],
        &["--or-ttc", "2"][..],
    ] {
        let o = train(&work.path().join("x.mlcp"), extra);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {}", stderr(&o));
    }
}

#[test]
fn a_fixed_threshold_is_stored_and_the_card_says_so() {
    let work = tempfile::tempdir().unwrap();
    let plain = trained(&work.path().join("plain.mlcp"), &["--trees", "10"]);
    let out = work.path().join("fixed.mlcp");
    let fixed = trained(&out, &["--trees", "10", "--threshold", "0.4"]);
    assert_eq!(fixed.threshold(), 0.4);
    assert_eq!(fixed.forest(), plain.forest(), "the same forest");
    let (c, p) = (fixed.card(), plain.card());
    assert!(c.threshold.fixed && !p.threshold.fixed);
    assert_eq!(c.threshold.value, 0.4);
    assert!(
        c.threshold.method.contains("train --threshold 0.4"),
        "{}",
        c.threshold.method
    );
    let conformal = format!("gave {:.4}", p.threshold.value);
    assert!(
        c.threshold.method.contains(&conformal),
        "{}",
        c.threshold.method
    );
    assert!(c.command.ends_with(" --threshold 0.4"), "{}", c.command);
    // The rates at 0.4 can only be at most those at a lower conformal threshold, and the other
    // way round.
    let (fa, fa0) = (
        c.threshold.test_false_alert_rate,
        p.threshold.test_false_alert_rate,
    );
    if p.threshold.value < 0.4 {
        assert!(fa <= fa0, "{fa} {fa0}");
    } else {
        assert!(fa >= fa0, "{fa} {fa0}");
    }
    assert_eq!(c.metrics.test_majority, p.metrics.test_majority);
    let md = std::fs::read_to_string(work.path().join("fixed.card.md")).unwrap();
    assert!(md.contains("Observed false-alert rate at it"), "{md}");
    assert!(!md.contains("bounds the false-alert rate"), "{md}");
}

#[test]
fn ablated_features_are_never_used_and_the_card_says_so() {
    let work = tempfile::tempdir().unwrap();
    let full = work.path().join("full.mlcp");
    let f = trained(&full, &["--trees", "10"]);
    // Ablate the feature the full model splits on most, and one it may not use at all.
    let top = f.card().top_features[0].feature.clone();
    assert!(f.card().top_features[0].splits > 0);
    let out = work.path().join("ablated.mlcp");
    let model = trained(
        &out,
        &["--trees", "10", "--ablate", &format!("{top}, room_left")],
    );
    let card = model.card().clone();
    let mut want = vec![top.clone(), "room_left".to_string()];
    let order = |n: &String| {
        mlcp_features::STEP_FEATURES
            .iter()
            .position(|f| f == n)
            .unwrap()
    };
    want.sort_by_key(order);
    assert_eq!(card.ablated_features, want);
    assert!(
        card.command
            .ends_with(&format!(" --ablate {top},room_left")),
        "{}",
        card.command
    );
    for f in &card.top_features {
        assert!(!want.contains(&f.feature) || f.splits == 0, "{f:?}");
    }
    let md = std::fs::read_to_string(work.path().join("ablated.card.md")).unwrap();
    assert!(md.contains("Ablated: "), "{md}");
    // Scores do not depend on the ablated columns, whatever their values.
    let spec = model.spec().clone();
    let per = spec.step_features.len();
    let cols: Vec<usize> = want.iter().map(order).collect();
    let nf = spec.n_features();
    let mut differs = false;
    for r in 0..50u32 {
        let row: Vec<f64> = (0..nf)
            .map(|i| ((i as f64 * 0.37 + f64::from(r) * 1.91).sin()) * 20.0)
            .collect();
        let mut moved = row.clone();
        for k in 0..spec.n_steps() {
            for &j in &cols {
                moved[k * per + j] += 50.0 * f64::from(r + 1);
            }
        }
        assert_eq!(model.score(&row), model.score(&moved), "row {r}");
        // The same move changes the full model's scores somewhere (it uses `top`).
        differs |= f.score(&row) != f.score(&moved);
    }
    assert!(differs, "the full model should depend on {top}");
}

#[test]
fn sliding_negatives_go_to_the_train_part_only_and_the_card_counts_them() {
    let work = tempfile::tempdir().unwrap();
    let plain = work.path().join("plain.mlcp");
    let a = trained(&plain, &["--trees", "10"]).card().clone();
    let out = work.path().join("sliding.mlcp");
    let b = trained(&out, &["--trees", "10", "--sliding-negatives", "1"])
        .card()
        .clone();
    let sn = b.sliding_negatives.clone().expect("the card records them");
    assert!(
        !b.threshold.method.contains("sliding"),
        "{}",
        b.threshold.method
    );
    assert_eq!(sn.every_s, 1.0);
    assert!(sn.windows > 0, "{sn:?}");
    assert!(a.sliding_negatives.is_none());
    // The same split; only the train part's negatives grow, by exactly that many.
    assert_eq!(
        b.split.windows["train"][0],
        a.split.windows["train"][0] + sn.windows
    );
    assert_eq!(b.split.windows["train"][1], a.split.windows["train"][1]);
    for part in ["calibration", "test"] {
        assert_eq!(b.split.windows[part], a.split.windows[part], "{part}");
    }
    assert!(
        b.command.ends_with(" --sliding-negatives 1"),
        "{}",
        b.command
    );
    let md = std::fs::read_to_string(work.path().join("sliding.card.md")).unwrap();
    assert!(md.contains("Sliding negatives: "), "{md}");
    // With a cross-conformal threshold the out-of-fold pool holds them, and the card says so.
    let folds = work.path().join("folds.mlcp");
    let args = [
        "--trees",
        "10",
        "--sliding-negatives",
        "1",
        "--threshold-folds",
        "3",
    ];
    let c = trained(&folds, &args).card().clone();
    let pool = format!("the train part's {} sliding negatives included", sn.windows);
    assert!(c.threshold.method.contains(&pool), "{}", c.threshold.method);
    let negatives = |part: &str| c.split.windows[part][0];
    assert_eq!(
        c.threshold.n_calibration_negatives,
        negatives("train") + negatives("calibration")
    );
    // Sliding positives: only the train part's positives grow, by the card's count, and the
    // flag is in the card's command.
    let pos = work.path().join("positives.mlcp");
    let d = trained(&pos, &["--trees", "10", "--sliding-positives", "0.4"])
        .card()
        .clone();
    let sp = d.sliding_positives.clone().expect("the card records them");
    assert_eq!(sp.up_to_s, 0.4);
    assert!(sp.windows > 0, "{sp:?}");
    assert!(a.sliding_positives.is_none() && d.sliding_negatives.is_none());
    assert_eq!(
        d.split.windows["train"][1],
        a.split.windows["train"][1] + sp.windows
    );
    assert_eq!(d.split.windows["train"][0], a.split.windows["train"][0]);
    for part in ["calibration", "test"] {
        assert_eq!(d.split.windows[part], a.split.windows[part], "{part}");
    }
    assert!(
        d.command.ends_with(" --sliding-positives 0.4"),
        "{}",
        d.command
    );
    let md = std::fs::read_to_string(work.path().join("positives.card.md")).unwrap();
    assert!(md.contains("Sliding positives: "), "{md}");
}
