//! SQL speed over a fleet-sized scan: a scan folder of 10,000 logs (30,000 events, written with
//! the scan's own table writers at run time) loaded and queried with the README's three example
//! statements. Run: `cargo bench --bench sql`.

use criterion::{criterion_group, criterion_main, Criterion};
use mlcp_fault::{FaultVerdict, Party, Rule};
use mlcp_frame::io::{write_csv_df, write_parquet_df};
use mlcp_report::sql::{run, ScanTables};
use mlcp_scan::events::{Event, EventKind};
use mlcp_scan::report::{events_frame, logs_frame, LogEvent, LogRow};
use std::path::Path;
use std::time::Duration;

const LOGS: usize = 10_000;

fn fleet_scan(dir: &Path) {
    let mut events = Vec::new();
    let mut logs = Vec::new();
    for i in 0..LOGS {
        let log = format!("fleet/vehicle_{:03}/log_{i:05}.mcap", i % 250);
        let t = 30.0 + (i % 97) as f64;
        let lead = 0.2 + (i % 31) as f64 * 0.1;
        for (k, kind) in [EventKind::Alert, EventKind::Alert, EventKind::Collision]
            .into_iter()
            .enumerate()
        {
            let collides = i % 7 == 0;
            if kind == EventKind::Collision && !collides {
                continue;
            }
            let fault = if i % 3 == 0 { Party::Ego } else { Party::Other };
            events.push(LogEvent {
                log: log.clone(),
                log_start_ns: Some(1_798_156_800_000_000_000 + i as i64 * 600_000_000_000),
                event: Event {
                    ego_id: 0,
                    other_id: 1 + k as u64,
                    kind,
                    start_t: t + k as f64 * 5.0,
                    end_t: t + k as f64 * 5.0 + 0.6,
                    peak_score: (kind == EventKind::Alert).then_some(0.8),
                    peak_t: (kind == EventKind::Alert).then_some(t + 0.4),
                    collision_t: collides.then_some(t + 10.0 + lead),
                    lead_time_s: collides.then_some(lead),
                    source: None,
                    fault: FaultVerdict {
                        at_fault: fault,
                        at_fault_id: Some(if fault == Party::Ego { 0 } else { 1 }),
                        rule: if fault == Party::Ego {
                            Rule::RearEnd
                        } else {
                            Rule::CutIn
                        },
                        evidence: r#"{"blame_t":31.2,"lat_speed_mps":0.9}"#.into(),
                    },
                },
            });
        }
        logs.push(LogRow {
            log,
            format: "mcap".into(),
            status: "ok".into(),
            error: String::new(),
            duration_s: Some(600.0 + (i % 13) as f64 * 60.0),
            distance_km: Some(15.0 + (i % 11) as f64),
            n_actors: Some(9),
            n_alerts: 2,
            n_collisions: u64::from(i % 7 == 0),
            n_contacts: 0,
            n_gaps: None,
            start_time_ns: Some(1_798_156_800_000_000_000 + i as i64 * 600_000_000_000),
        });
    }
    write_parquet_df(
        &events_frame(&events).expect("events"),
        &dir.join("events.parquet"),
    )
    .expect("write events");
    let logs = logs_frame(&logs).expect("logs");
    write_csv_df(&logs, &dir.join("logs.csv")).expect("write logs");
    write_parquet_df(&logs, &dir.join("logs.parquet")).expect("write logs");
}

const QUERIES: [(&str, &str); 3] = [
    (
        "at_fault_of_collisions",
        "SELECT log, other_id, collision_t, at_fault, at_fault_id, rule FROM events WHERE kind = 'collision'",
    ),
    (
        "alerts_under_1s",
        "SELECT log, start_t, lead_time_s FROM events WHERE kind = 'alert' AND lead_time_s < 1.0",
    ),
    (
        "alert_rate_per_hour",
        "SELECT log, n_alerts / (duration_s / 3600.0) AS alerts_per_hour FROM logs \
         WHERE status = 'ok' ORDER BY alerts_per_hour DESC LIMIT 10",
    ),
];

fn bench(c: &mut Criterion) {
    let tmp = tempfile::tempdir().expect("temp dir");
    fleet_scan(tmp.path());
    let dirs = vec![tmp.path().to_path_buf()];
    let tables = ScanTables::load(&dirs).expect("load");
    eprintln!(
        "fleet scan: {} logs, {} events",
        tables.logs.height(),
        tables.events.height()
    );
    let mut g = c.benchmark_group("sql_10k_logs");
    g.sample_size(20).measurement_time(Duration::from_secs(5));
    g.bench_function("load_scan_folder", |b| {
        b.iter(|| ScanTables::load(&dirs).expect("load"))
    });
    for (name, q) in QUERIES {
        g.bench_function(name, |b| b.iter(|| run(&tables, None, q).expect("query")));
        g.bench_function(format!("{name}_end_to_end"), |b| {
            b.iter(|| {
                let t = ScanTables::load(&dirs).expect("load");
                run(&t, None, q).expect("query")
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
