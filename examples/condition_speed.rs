//! How long track conditioning (`condition::condition_frame`: smoother, held headings, gaps)
//! takes on the scan benchmark's dense hour (1 h at 20 Hz, the ego and 8 others: 647,991 rows),
//! best of 5. `cargo bench --bench scan -- conditioning_only` measures the same in release.
//!
//! ```text
//! cargo run --example condition_speed          # dev profile: our crate at opt-level 2
//! ```

use mlcp_features::condition::{condition_frame, ConditionConfig};
use mlcp_testkit::scripted::{frame, pace_pack};
use std::time::Instant;

fn main() -> anyhow::Result<()> {
    let f = frame(&pace_pack(), 0.05, 3600.0 - 0.05);
    let cfg = ConditionConfig::default();
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let t0 = Instant::now();
        let c = condition_frame(&f, &cfg)?;
        best = best.min(t0.elapsed().as_secs_f64());
        assert_eq!(c.frame.len(), f.len());
    }
    println!(
        "{} rows, {} threads: best {:.1} ms ({:.1} M rows/s)",
        f.len(),
        rayon::current_num_threads(),
        best * 1e3,
        f.len() as f64 / best / 1e6
    );
    Ok(())
}
