//! Benchmark of `mlcp-audit report` over a synthetic scan of 10,000 logs, built at run time with
//! the scan's own table writers (logs.csv, logs.parquet, events.parquet, traces.parquet, summary.json; seeded):
//! loading, the numbers alone, and the whole report (plots, HTML, Markdown, JSON).
//!
//! `cargo bench --bench report`. With `REPORT_BENCH_SCAN_DIR=DIR` the synthetic scan is also
//! written to DIR and kept (to measure the binary's memory: `/usr/bin/time -v mlcp-audit report DIR`).

use criterion::{criterion_group, criterion_main, Criterion};
use mlcp_fault::{FaultVerdict, Party, Rule};
use mlcp_frame::io::{write_csv_df, write_parquet_df};
use mlcp_report::group::GroupBy;
use mlcp_report::load::load_scans;
use mlcp_report::output::{write_report, Formats};
use mlcp_report::{build, ReportOptions};
use mlcp_scan::report::{
    events_frame_detailed, logs_frame_detailed, traces_frame, EventDetail, EventTrace, LogEvent,
    LogRow,
};
use mlcp_scan::severity::{Severity, TracePoint};
use mlcp_scan::{Event, EventKind};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};
use std::time::Duration;

const N_LOGS: usize = 10_000;

fn trace(rng: &mut StdRng, t0: f64, t1: f64) -> Vec<TracePoint> {
    let n = ((t1 - t0) / 0.2) as usize + 1;
    let lane = if rng.gen_bool(0.5) { 3.5 } else { -3.5 };
    (0..n)
        .map(|k| {
            let t = t0 + k as f64 * 0.2;
            let frac = (k as f64 / n as f64).min(1.0);
            TracePoint {
                t,
                ego: [25.0 * t, 0.0, 0.0, 4.6, 1.9],
                other: [
                    25.0 * t + 20.0 - 15.0 * frac,
                    lane * (1.0 - frac),
                    0.0,
                    4.6,
                    1.9,
                ],
                ego_road: [25.0 * t, 0.0, 0.0],
                other_road: [25.0 * t + 20.0 - 15.0 * frac, lane * (1.0 - frac), 0.0],
                score: (k > 2).then(|| (0.3 + 0.7 * frac).min(1.0)),
            }
        })
        .collect()
}

fn event(kind: EventKind, t: f64, lead: Option<f64>, ego_fault: bool) -> Event {
    Event {
        ego_id: 0,
        other_id: 1,
        kind,
        start_t: t,
        end_t: if kind == EventKind::Alert { t + 1.0 } else { t },
        peak_score: (kind == EventKind::Alert).then_some(0.95),
        peak_t: (kind == EventKind::Alert).then_some(t + 0.4),
        collision_t: lead.map(|l| t + l),
        lead_time_s: lead,
        source: None,
        fault: FaultVerdict {
            at_fault: if ego_fault { Party::Ego } else { Party::Other },
            at_fault_id: Some(u64::from(!ego_fault)),
            rule: if ego_fault {
                Rule::RearEnd
            } else {
                Rule::CutIn
            },
            evidence: r#"{"blame_t":1.0,"gap_m":3.2}"#.into(),
        },
    }
}

/// Writes a synthetic scan of `N_LOGS` 10-minute logs in 50 vehicle folders: 30 % have a near
/// miss, 2 % an alerted collision, 1 % an unalerted one.
fn write_scan(dir: &Path) {
    std::fs::create_dir_all(dir).unwrap();
    let mut rng = StdRng::seed_from_u64(11);
    let (mut rows, mut events, mut traces) = (Vec::new(), Vec::new(), Vec::new());
    let (mut details, mut driven) = (Vec::new(), Vec::new());
    for i in 0..N_LOGS {
        let log = format!("fleet/vehicle_{:02}/drive_{i:05}.mcap", i % 50);
        let failed = i % 500 == 7;
        let mut evs: Vec<(Event, Severity)> = Vec::new();
        if !failed {
            if rng.gen_bool(0.3) {
                let t = rng.gen_range(10.0..500.0);
                let sev = Severity {
                    closing_speed_mps: Some(3.0),
                    min_gap_m: Some(rng.gen_range(0.2..3.0)),
                    min_ttc_s: Some(rng.gen_range(0.5..3.0)),
                };
                evs.push((event(EventKind::Alert, t, None, rng.gen_bool(0.2)), sev));
            }
            let p: f64 = rng.gen();
            if p < 0.03 {
                let t = rng.gen_range(10.0..500.0);
                let lead = (p < 0.02).then(|| rng.gen_range(0.8..2.5));
                let fault = rng.gen_bool(0.3);
                let sev = Severity {
                    closing_speed_mps: Some(rng.gen_range(2.0..15.0)),
                    min_gap_m: Some(0.0),
                    min_ttc_s: Some(0.0),
                };
                if let Some(l) = lead {
                    evs.push((event(EventKind::Alert, t, Some(l), fault), sev));
                }
                evs.push((
                    event(EventKind::Collision, t + lead.unwrap_or(0.0), lead, fault),
                    sev,
                ));
            }
        }
        for (k, (ev, sev)) in evs.iter().enumerate() {
            traces.push(EventTrace {
                log: log.clone(),
                log_start_ns: Some(1_798_156_800_000_000_000 + i as i64 * 600_000_000_000),
                number: k as u64 + 1,
                lane_width_m: 3.5,
                points: trace(&mut rng, ev.start_t - 3.0, ev.end_t + 1.0),
            });
            events.push(LogEvent {
                log: log.clone(),
                log_start_ns: Some(1_798_156_800_000_000_000 + i as i64 * 600_000_000_000),
                event: ev.clone(),
            });
            details.push(EventDetail {
                number: k as u64 + 1,
                severity: *sev,
                grade: None,
            });
        }
        let n_alerts = evs.iter().filter(|e| e.0.kind == EventKind::Alert).count() as u64;
        rows.push(LogRow {
            log,
            format: "mcap".into(),
            status: if failed { "error" } else { "ok" }.into(),
            error: if failed {
                "bad chunk CRC".into()
            } else {
                String::new()
            },
            duration_s: (!failed).then_some(600.0),
            distance_km: (!failed).then(|| rng.gen_range(5.0..20.0)),
            n_actors: (!failed).then(|| rng.gen_range(2..40)),
            n_alerts,
            n_collisions: evs.len() as u64 - n_alerts,
            n_contacts: 0,
            n_gaps: None,
            start_time_ns: Some(1_798_156_800_000_000_000 + i as i64 * 600_000_000_000),
        });
        driven.push((!failed).then_some(600.0));
    }
    let events = events_frame_detailed(&events, Some(&details)).unwrap();
    write_parquet_df(&events, &dir.join("events.parquet")).unwrap();
    let logs = logs_frame_detailed(&rows, Some(&driven)).unwrap();
    write_csv_df(&logs, &dir.join("logs.csv")).unwrap();
    write_parquet_df(&logs, &dir.join("logs.parquet")).unwrap();
    write_parquet_df(&traces_frame(&traces).unwrap(), &dir.join("traces.parquet")).unwrap();
    let summary = serde_json::json!({
        "scorer": "mlcp:default", "threshold": 0.86,
        "model_card": { "name": "default", "tool_version": "0.1.0", "data": { "sha256": "abc" } }
    });
    std::fs::write(dir.join("summary.json"), summary.to_string()).unwrap();
}

fn bench(c: &mut Criterion) {
    let tmp = tempfile::tempdir().unwrap();
    let scan = match std::env::var_os("REPORT_BENCH_SCAN_DIR") {
        Some(d) => PathBuf::from(d),
        None => tmp.path().join("scan"),
    };
    write_scan(&scan);
    let dirs = vec![scan.clone()];
    let set = load_scans(&dirs).unwrap();
    eprintln!(
        "synthetic scan: {} logs, {} events",
        set.logs.len(),
        set.events.len()
    );
    let opts = ReportOptions {
        group_by: Some(GroupBy::Folder),
        baseline: Some(2.0),
        ..ReportOptions::default()
    };
    let mut g = c.benchmark_group("report_10k_logs");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    g.bench_function("load_scan_tables", |b| {
        b.iter(|| load_scans(&dirs).unwrap())
    });
    g.bench_function("numbers_only", |b| b.iter(|| build(&set, &opts)));
    let all = Formats {
        html: true,
        md: true,
        json: true,
    };
    g.bench_function("full_report_html_md_json_top10_plots", |b| {
        b.iter(|| {
            let set = load_scans(&dirs).unwrap();
            let mut r = build(&set, &opts);
            write_report(&mut r, &set, &dirs, &tmp.path().join("out"), all, "bench").unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
