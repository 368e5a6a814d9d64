//! `mlcp-audit generate` end to end: the generated-data directory contract, determinism,
//! interrupted runs, and bad input.

use mlcp_frame::geom::Obb;
use mlcp_frame::Role;
use mlcp_frame::TrajectoryFrame;
use polars::prelude::*;
use std::path::Path;
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_mlcp-audit"))
}

fn generate(out: &Path, extra: &[&str]) -> Output {
    let mut c = bin();
    c.args(["-q", "generate", "--out"]).arg(out).args(extra);
    c.output().expect("runs")
}

fn read_parquet(path: &Path) -> DataFrame {
    let f = std::fs::File::open(path).unwrap();
    ParquetReader::new(f).finish().unwrap()
}

fn read_paths(dir: &Path) -> DataFrame {
    read_parquet(&dir.join("paths.parquet"))
}

/// A canonical frame file, validated by the frame's own checks.
fn read_frame(path: &Path) -> TrajectoryFrame {
    TrajectoryFrame::new(read_parquet(path)).unwrap()
}

fn str_col(df: &DataFrame, name: &str) -> Vec<String> {
    df.column(name)
        .unwrap()
        .str()
        .unwrap()
        .iter()
        .map(|s| s.unwrap_or("").to_string())
        .collect()
}

fn u64_col(df: &DataFrame, name: &str) -> Vec<u64> {
    df.column(name)
        .unwrap()
        .u64()
        .unwrap()
        .into_no_null_iter()
        .collect()
}

fn f64_col(df: &DataFrame, name: &str) -> Vec<Option<f64>> {
    df.column(name).unwrap().f64().unwrap().iter().collect()
}

#[test]
fn writes_the_generated_data_contract() {
    let dir = tempfile::tempdir().unwrap();
    // Seed 4: both sides yield a pair in two batches on the wide CE space (issue 13; with seed 3
    // only the right-hand batches did).
    let out = generate(dir.path(), &["--batches", "2", "--seed", "4"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The settings the run used, overrides applied, beside the data.
    let used = std::fs::read_to_string(dir.path().join("generate.toml")).unwrap();
    let used = mlcp_ce::GenerateConfig::from_toml(&used).unwrap();
    assert_eq!((used.seed, used.run.batches), (4, 2));
    assert!(
        mlcp_ce::made_with_custom_config(dir.path()),
        "--batches 2 is not the default"
    );
    let df = read_paths(dir.path());
    let names: Vec<&str> = df.get_column_names().iter().map(|s| s.as_str()).collect();
    assert_eq!(
        names,
        [
            "path_id",
            "path_type",
            "label",
            "pair_id",
            "batch_id",
            "side",
            "collision_t",
            "ref_t",
            "ce_iterations",
            "final_cost",
            "file"
        ]
    );
    assert_eq!(df.column("label").unwrap().dtype(), &DataType::Int64);
    let types = str_col(&df, "path_type");
    let labels: Vec<i64> = df
        .column("label")
        .unwrap()
        .i64()
        .unwrap()
        .into_no_null_iter()
        .collect();
    let files = str_col(&df, "file");
    let ids = u64_col(&df, "path_id");
    let collision = f64_col(&df, "collision_t");
    let ref_t = f64_col(&df, "ref_t");
    let sides = str_col(&df, "side");
    assert_eq!(ids, (0..df.height() as u64).collect::<Vec<_>>());
    for want in [
        "vanilla",
        "perturbed",
        "variant_vanilla",
        "variant_perturbed",
        "rudimentary",
    ] {
        assert!(types.iter().any(|t| t == want), "no {want}");
    }
    assert!(sides.iter().any(|s| s == "left") && sides.iter().any(|s| s == "right"));
    for i in 0..df.height() {
        let positive = types[i] == "perturbed" || types[i] == "variant_perturbed";
        assert_eq!(labels[i], positive as i64);
        assert_eq!(collision[i].is_some(), positive, "row {i}");
        assert_eq!(files[i], format!("frames/path_{:06}.parquet", ids[i]));
        let frame = read_frame(&dir.path().join(&files[i]));
        assert_eq!(frame.actor_ids(), vec![0, 1, 2]);
        assert_eq!(frame.track(0).unwrap().role, Role::Ego);
        let (_, t_end) = frame.time_range();
        if let Some(tc) = collision[i] {
            // The frame ends at the collision, where the ego and adversary boxes overlap.
            assert!((t_end - tc).abs() < 1e-9);
            assert!((ref_t[i].unwrap() - tc).abs() < 1e-9);
            let (e, a) = (frame.track(0).unwrap(), frame.track(1).unwrap());
            let n = e.len() - 1;
            let bx = |t: &mlcp_frame::ActorTrack, k: usize| {
                Obb::new(t.x[k], t.y[k], t.yaw[k], t.length[k], t.width[k])
            };
            assert!(bx(&e, n).overlaps(&bx(&a, n)));
            assert!(!bx(&e, n - 1).overlaps(&bx(&a, n - 1)));
            assert!(tc >= 3.5);
        } else {
            assert!(t_end >= 9.99, "label-0 frames run the whole horizon");
        }
    }
    // Every path of a batch shares the core pair's collision time as ref_t (perturbed ones their own).
    let batch = u64_col(&df, "batch_id");
    for i in 0..df.height() {
        if types[i] == "vanilla" {
            assert_eq!(ref_t[i], ref_t[i + 1]);
            assert_eq!(batch[i], batch[i + 1]);
        }
    }
    let csv = std::fs::read_to_string(dir.path().join("paths.csv")).unwrap();
    assert_eq!(csv.lines().count(), df.height() + 1);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(s["complete"], true);
    assert_eq!(s["paths"].as_u64().unwrap() as usize, df.height());
    assert_eq!(s["pairs_found"], 2);
    assert_eq!(
        s["positive"].as_u64().unwrap() as usize,
        labels.iter().filter(|&&l| l == 1).count()
    );
    assert!(
        s["batches"][0]["gamma"]
            .as_array()
            .unwrap()
            .last()
            .unwrap()
            .as_f64()
            .unwrap()
            < 0.0
    );
    assert!(s["monte_carlo"]["rollouts"].as_u64().unwrap() > 0);
    assert_eq!(s["integration_step_s"], 0.05);
    for p in [
        "pair_on_grid.png",
        "pair_on_grid.svg",
        "gamma_per_iteration.png",
        "gamma_per_iteration.svg",
    ] {
        assert!(
            std::fs::metadata(dir.path().join("plots").join(p))
                .unwrap()
                .len()
                > 1000,
            "{p}"
        );
    }
}

#[test]
fn same_seed_same_data_other_seed_other_data() {
    let (a, b, c) = (
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
    );
    let cfg = small_config(a.path());
    let args = ["--batches", "1", "--config", cfg.to_str().unwrap()];
    for d in [&a, &b] {
        assert!(generate(d.path(), &[&args[..], &["--seed", "11"]].concat())
            .status
            .success());
    }
    assert!(generate(c.path(), &[&args[..], &["--seed", "12"]].concat())
        .status
        .success());
    let read = |d: &Path| std::fs::read_to_string(d.join("paths.csv")).unwrap();
    assert_eq!(read(a.path()), read(b.path()));
    assert_ne!(read(a.path()), read(c.path()));
    let fa = std::fs::read(a.path().join("frames/path_000001.parquet")).unwrap();
    let fb = std::fs::read(b.path().join("frames/path_000001.parquet")).unwrap();
    assert_eq!(fa, fb);
}

/// A faster configuration for tests: fewer helper paths, no Monte Carlo baseline.
fn small_config(dir: &Path) -> std::path::PathBuf {
    let p = dir.join("small.toml");
    std::fs::write(
        &p,
        "[helpers]\nrudimentary = 2\nvariant_vanilla = 1\nvariant_perturbed = 1\n[run]\nmonte_carlo_baseline = false\n",
    )
    .unwrap();
    p
}

#[test]
fn an_interrupted_run_leaves_valid_output() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = small_config(dir.path());
    let mut child = bin()
        .args(["-q", "generate", "--batches", "60", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(dir.path())
        .spawn()
        .unwrap();
    let summary = dir.path().join("summary.json");
    // Killed in the middle of a write: the moment a temporary file exists (a frame, a table or
    // the summary being written before its rename), after the first batch was saved.
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    let tmp_exists = |d: &Path| {
        let has_tmp = |d: &Path| {
            std::fs::read_dir(d).is_ok_and(|rd| {
                rd.filter_map(Result::ok)
                    .any(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
            })
        };
        has_tmp(d) || has_tmp(&d.join("frames"))
    };
    let pairs_saved = || {
        std::fs::read_to_string(&summary)
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|v| v["pairs_found"].as_u64())
            .unwrap_or(0)
    };
    while pairs_saved() < 1 && std::time::Instant::now() < deadline {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let mut caught = false;
    while std::time::Instant::now() < deadline {
        if tmp_exists(dir.path()) {
            caught = true;
            break;
        }
        std::thread::yield_now();
    }
    assert!(caught, "no write in progress was seen within 120 s");
    child.kill().unwrap();
    child.wait().unwrap();
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(s["complete"], false, "killed before the end");
    let df = read_paths(dir.path());
    assert!(df.height() >= 1);
    for f in str_col(&df, "file") {
        read_frame(&dir.path().join(f));
    }
}

fn fails_with(out: Output, code: i32, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "{err}");
    assert!(err.contains(needle), "stderr lacks {needle:?}: {err}");
}

#[test]
fn bad_input_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let missing = dir.path().join("nope.toml");
    fails_with(
        generate(&out, &["--config", missing.to_str().unwrap()]),
        1,
        "nope.toml",
    );
    for (text, needle) in [
        ("[sim]\ndt = 0.2\n", "sim.dt"),
        ("[ce]\nrho = 0.0\n", "ce.rho"),
        ("[sim.road]\nlanes = 2\n", "sim.road.lanes"),
        ("[ce]\nsampels = 10\n", "sampels"),
        ("not toml at all [", "not valid TOML"),
    ] {
        let p = dir.path().join("bad.toml");
        std::fs::write(&p, text).unwrap();
        fails_with(
            generate(&out, &["--config", p.to_str().unwrap()]),
            1,
            needle,
        );
    }
    fails_with(generate(&out, &["--batches", "many"]), 2, "--batches");
    let mut c = bin();
    fails_with(c.args(["generate"]).output().unwrap(), 2, "--out");
}
