//! How long `scan` takes on the scan benchmark's dense hour (1 h at 20 Hz, the ego and 8 others
//! all in proximity: 647,991 rows, 143,920 windows), frame → events with the bundled model, split
//! into conditioning and the rest, best of N runs. For profiling (`perf record`, callgrind) and
//! for a quick number without criterion; `cargo bench --bench scan` is the measurement of record.
//!
//! ```text
//! cargo run --release --example scan_speed -- [RUNS]     # default 5
//! ```

use mlcp_fault::FaultConfig;
use mlcp_features::condition::condition_frame;
use mlcp_model::bundled::ModelSource;
use mlcp_scan::{scan_conditioned, MlcpScorer, ScanSettings};
use mlcp_testkit::scripted::{frame, pace_pack};
use std::time::Instant;

#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> anyhow::Result<()> {
    let runs: usize = match std::env::args().nth(1) {
        Some(a) => a.parse()?,
        None => 5,
    };
    let f = frame(&pace_pack(), 0.05, 3600.0 - 0.05);
    let scorer = MlcpScorer::new(ModelSource::resolve(None).load()?.model);
    let settings = ScanSettings::default();
    let fault = FaultConfig::default();
    let (mut best_c, mut best_s) = (f64::INFINITY, f64::INFINITY);
    let mut summary = String::new();
    for _ in 0..runs {
        let t0 = Instant::now();
        let c = condition_frame(&f, &settings.conditioning)?;
        let t1 = Instant::now();
        let r = scan_conditioned(&c, &scorer, &settings, &fault)?;
        let t2 = Instant::now();
        best_c = best_c.min((t1 - t0).as_secs_f64());
        best_s = best_s.min((t2 - t1).as_secs_f64());
        summary = format!("{} windows, {} events", r.n_windows, r.events.len());
    }
    println!(
        "{} rows, {summary}, {} threads, best of {runs}: conditioning {:.1} ms, scan {:.1} ms, total {:.1} ms",
        f.len(),
        rayon::current_num_threads(),
        best_c * 1e3,
        best_s * 1e3,
        (best_c + best_s) * 1e3
    );
    Ok(())
}
