//! Scanning speed: a 1-hour 20 Hz log with the ego and 8 others all in proximity, frame → events
//! (MLCP and TTC rule) and end to end from a ROS 2 MCAP bag (zstd chunks; the MLCP alone and
//! the bundled card's default alert policy), plus the ros2
//! helper's lighter synthetic traffic; and the `scan` command over 1,000
//! small logs (the release binary, as users run it). Inputs are built at run time; the model is the bundled one when it exists
//! (`models/default.mlcp` or `$MLCP_AUDIT_MODEL`), else a fixture forest trained on scripted
//! windows. Run: `cargo bench --bench scan`.

#[path = "../tests/it/scan_common.rs"]
mod scan_common;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use mlcp_fault::FaultConfig;
use mlcp_frame::io::{write, TableFormat};
use mlcp_frame::TrajectoryFrame;
use mlcp_ingest::ros2::bag_writer::{self, WriteOptions};
use mlcp_ingest::ros2::synth::synthetic_frame;
use mlcp_ingest::{read_log, ReadOptions};
use mlcp_scan::{scan_frame, MlcpScorer, Policy, ScanSettings, TtcRule};
use mlcp_testkit::scripted::{frame, pace_pack};
use std::time::Duration;

// The binary's allocator (src/main.rs), so that the bench measures what the tool does.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// One hour at 20 Hz: the ego at 30 m/s and 8 others keeping pace in its lane and the lanes
/// next to it, all inside the proximity box the whole time (every pair is scored every R).
fn dense_hour() -> TrajectoryFrame {
    let scripts = pace_pack();
    frame(&scripts, 0.05, 3600.0 - 0.05)
}

fn one_hour(c: &mut Criterion) {
    let frame = dense_hour();
    let light = synthetic_frame(3600.0, 20.0, 8, 42).expect("synthetic frame");
    let scorer = MlcpScorer::new(scan_common::bundled_or_fixture_model());
    // What plain `scan` runs: the card's alert policy (the bundled model's is the model or the
    // TTC rule; the fixture has none, so it is the model alone).
    let (default_scorer, _) = Policy::Stored
        .scorer(scan_common::bundled_or_fixture_model(), None, None)
        .expect("a scorer");
    let settings = ScanSettings::default();
    let fault = FaultConfig::default();
    let dir = tempfile::tempdir().expect("temp dir");
    let bag = dir.path().join("hour.mcap");
    bag_writer::write(&frame, &bag, &WriteOptions::default()).expect("write bag");
    let mb = std::fs::metadata(&bag)
        .map(|m| m.len() as f64 / 1e6)
        .unwrap_or(0.0);
    let light_bag = dir.path().join("light.mcap");
    bag_writer::write(&light, &light_bag, &WriteOptions::default()).expect("write bag");
    let light_mb = std::fs::metadata(&light_bag)
        .map(|m| m.len() as f64 / 1e6)
        .unwrap_or(0.0);
    let r = scan_frame(&frame, &scorer, &settings, &fault).expect("scan");
    eprintln!(
        "dense 1 h log: {} rows, bag {mb:.1} MB, {} windows, {} events",
        frame.len(),
        r.n_windows,
        r.events.len()
    );
    let rl = scan_frame(&light, &scorer, &settings, &fault).expect("scan");
    eprintln!(
        "ros2 synthetic 1 h log: {} rows, bag {light_mb:.1} MB, {} windows",
        light.len(),
        rl.n_windows
    );
    let mut g = c.benchmark_group("scan_1h_20hz_8_others");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    g.bench_function("frame_to_events_mlcp", |b| {
        b.iter(|| scan_frame(&frame, &scorer, &settings, &fault).expect("scan"))
    });
    g.bench_function("conditioning_only", |b| {
        b.iter(|| {
            mlcp_features::condition::condition_frame(&frame, &settings.conditioning)
                .expect("condition")
        })
    });
    g.bench_function("frame_to_events_ttc", |b| {
        b.iter(|| scan_frame(&frame, &TtcRule::default(), &settings, &fault).expect("scan"))
    });
    g.bench_function("synthetic_traffic_frame_to_events_mlcp", |b| {
        b.iter(|| scan_frame(&light, &scorer, &settings, &fault).expect("scan"))
    });
    g.bench_function("mcap_to_events_mlcp", |b| {
        b.iter(|| {
            let log = read_log(&bag, &ReadOptions::default()).expect("read bag");
            scan_frame(&log.frame, &scorer, &settings, &fault).expect("scan")
        })
    });
    g.bench_function("mcap_to_events_default", |b| {
        b.iter(|| {
            let log = read_log(&bag, &ReadOptions::default()).expect("read bag");
            scan_frame(&log.frame, default_scorer.as_ref(), &settings, &fault).expect("scan")
        })
    });
    // The same without refining alert starts between grid points (`--start-substeps 1`).
    let grid = ScanSettings {
        start_substeps: 1,
        ..settings.clone()
    };
    g.bench_function("mcap_to_events_default_grid", |b| {
        b.iter(|| {
            let log = read_log(&bag, &ReadOptions::default()).expect("read bag");
            scan_frame(&log.frame, default_scorer.as_ref(), &grid, &fault).expect("scan")
        })
    });
    g.bench_function("synthetic_traffic_mcap_to_events_mlcp", |b| {
        b.iter(|| {
            let log = read_log(&light_bag, &ReadOptions::default()).expect("read bag");
            scan_frame(&log.frame, &scorer, &settings, &fault).expect("scan")
        })
    });
    g.finish();
}

fn many_small_logs(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("temp dir");
    let logs = dir.path().join("logs");
    std::fs::create_dir_all(&logs).expect("logs dir");
    for i in 0..1000u64 {
        let f = match i % 3 {
            0 => scan_common::cut_in(i),
            1 => scan_common::near_miss(i),
            _ => scan_common::safe(i, 15.0),
        };
        write(
            &f,
            &logs.join(format!("log_{i:04}.parquet")),
            TableFormat::Parquet,
        )
        .expect("write");
    }
    let model_path = dir.path().join("m.mlcp");
    scan_common::bundled_or_fixture_model()
        .save(&model_path)
        .expect("save model");
    let out = dir.path().join("out");
    let scan = || {
        let status = std::process::Command::new(env!("CARGO_BIN_EXE_mlcp-audit"))
            .arg("scan")
            .arg(&logs)
            .arg("--model")
            .arg(&model_path)
            .arg("--out")
            .arg(&out)
            .status()
            .expect("run mlcp-audit");
        assert!(
            matches!(status.code(), Some(0 | 3)),
            "scan failed: {status}"
        );
    };
    let mut g = c.benchmark_group("scan_command");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    g.throughput(Throughput::Elements(1000));
    g.bench_function("1000_small_parquet_logs", |b| b.iter(scan));
    g.finish();
}

criterion_group!(benches, one_hour, many_small_logs);
criterion_main!(benches);
