//! Query speed on a 1-hour 20 Hz log (built at run time): the ego at 30 m/s with 8 others keeping
//! pace around it (all inside the proximity box all hour, as in the scan bench) and one more that
//! cuts in ahead of the ego and brakes half-way through the hour, so the log has a collision.
//! Measures `query` for each way of choosing the moment, from the frame in memory, and
//! `--collision 1` end to end from a Parquet file (read + query). The model is the bundled one
//! when it exists, else a fixture forest. Run: `cargo bench --bench query`.

#[path = "../tests/it/scan_common.rs"]
mod scan_common;

use criterion::{criterion_group, criterion_main, Criterion};
use mlcp_fault::FaultConfig;
use mlcp_frame::io::{write, TableFormat};
use mlcp_frame::TrajectoryFrame;
use mlcp_ingest::{read_log, ReadOptions};
use mlcp_query::{query, QuerySettings, Selection};
use mlcp_scan::MlcpScorer;
use mlcp_testkit::scripted::{frame, pace_pack, Script};
use std::time::{Duration, Instant};

/// The cut-in starts here (s): half-way through the hour.
const CUT_IN_T: f64 = 1795.0;

fn hour_with_a_cut_in() -> TrajectoryFrame {
    let mut scripts = pace_pack();
    scripts.push(
        Script::new(9, 17.0, -3.5, 30.0)
            .lane_change(CUT_IN_T, 3.0, 3.5)
            .brake(CUT_IN_T + 2.5, 6.0),
    );
    frame(&scripts, 0.05, 3600.0 - 0.05)
}

fn settings(sel: Selection) -> QuerySettings {
    QuerySettings::new(sel, FaultConfig::default())
}

fn bench(c: &mut Criterion) {
    let frame = hour_with_a_cut_in();
    let scorer = MlcpScorer::new(scan_common::bundled_or_fixture_model());
    let dir = tempfile::tempdir().expect("temp dir");
    let file = dir.path().join("hour.parquet");
    write(&frame, &file, TableFormat::Parquet).expect("write parquet");
    let started = Instant::now();
    let r = query(&frame, "hour", &scorer, &settings(Selection::Collision(1))).expect("query");
    eprintln!(
        "1 h log: {} rows, {} actors; collision at {:.2} s with actor {:?}, fault {:?}, alert lead {:?} s; one query {:.0} ms",
        frame.len(),
        frame.actor_ids().len(),
        r.moment.t,
        r.focus_id,
        r.fault.as_ref().map(|f| (&f.at_fault, &f.rule)),
        r.alert.as_ref().and_then(|a| a.lead_time_s),
        started.elapsed().as_secs_f64() * 1e3
    );
    let n_events = mlcp_scan::scan_frame(
        &frame,
        &scorer,
        &settings(Selection::Event(1)).scan,
        &FaultConfig::default(),
    )
    .expect("scan")
    .events
    .len();
    let mut g = c.benchmark_group("query_1h_20hz_9_others");
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    g.bench_function("at_time_frame", |b| {
        b.iter(|| {
            query(
                &frame,
                "hour",
                &scorer,
                &settings(Selection::At(CUT_IN_T + 4.0)),
            )
            .expect("query")
        })
    });
    g.bench_function("collision_frame", |b| {
        b.iter(|| {
            query(&frame, "hour", &scorer, &settings(Selection::Collision(1))).expect("query")
        })
    });
    g.bench_function("collision_no_counterfactual_frame", |b| {
        let mut s = settings(Selection::Collision(1));
        s.counterfactuals = false;
        b.iter(|| query(&frame, "hour", &scorer, &s).expect("query"))
    });
    g.bench_function("event_last_frame", |b| {
        let s = settings(Selection::Event(n_events));
        b.iter(|| query(&frame, "hour", &scorer, &s).expect("query"))
    });
    g.bench_function("collision_parquet_end_to_end", |b| {
        b.iter(|| {
            let log = read_log(&file, &ReadOptions::default()).expect("read");
            query(
                &log.frame,
                "hour",
                &scorer,
                &settings(Selection::Collision(1)),
            )
            .expect("query")
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
