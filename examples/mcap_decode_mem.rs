//! Peak-memory and speed check of the MCAP reader on the benchmark's 1-hour bag (20 Hz ego
//! odometry + object arrays of 8 objects, zstd). Two steps, so that writing does not count:
//!
//! ```text
//! cargo run --release --example mcap_decode_mem -- write /tmp/hour.mcap
//! /usr/bin/time -v target/release/examples/mcap_decode_mem read /tmp/hour.mcap
//! ```
//! (`write-dense` writes the scan benchmark's hour instead: the ego and 8 others around it;
//! `write-events` an hour with dense events: the bundled simulator's scripted scenarios one
//! after the other, 1 s apart — cut-in and rear-end collisions, near misses, safe traffic —
//! each scenario's other vehicles under ids of their own.)
//! `read` prints the frame's size, the file's size and the decode time; `time -v` gives the peak
//! resident set size to compare against (2 x frame + file). `read FILE N` reads it N times in
//! one process and reports the fastest (`RAYON_NUM_THREADS=1` for the one-core figure).

use mlcp_ingest::mcap::{self, WriteOptions};
use mlcp_ingest::ros2::synth::synthetic_frame;
use mlcp_ingest::ReadOptions;
use std::path::Path;
use std::time::Instant;

// The binary's allocator (src/main.rs).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> anyhow::Result<()> {
    // `RUST_LOG=debug` prints the reader's phase timings.
    env_logger::init();
    let args: Vec<String> = std::env::args().collect();
    let (mode, path, repeat) = match args.as_slice() {
        [_, m, p] => (m.as_str(), Path::new(p), 1),
        [_, m, p, n] => (m.as_str(), Path::new(p), n.parse()?),
        _ => {
            anyhow::bail!("usage: mcap_decode_mem write|write-dense|read|stream FILE.mcap [REPEAT]")
        }
    };
    match mode {
        "write" => {
            let frame = synthetic_frame(3600.0, 20.0, 8, 42)?;
            mcap::write(&frame, path, &WriteOptions::default())?;
            println!("wrote {} rows to {}", frame.len(), path.display());
        }
        "write-dense" => {
            // The scan benchmark's hour: the ego and 8 others keeping pace around it.
            use mlcp_testkit::scripted::{frame, pace_pack};
            let scripts = pace_pack();
            let f = frame(&scripts, 0.05, 3600.0 - 0.05);
            mcap::write(&f, path, &WriteOptions::default())?;
            println!("wrote {} rows to {}", f.len(), path.display());
        }
        "write-events" => {
            let f = events_hour()?;
            mcap::write(&f, path, &WriteOptions::default())?;
            println!("wrote {} rows to {}", f.len(), path.display());
        }
        "read" => {
            // With REPEAT > 1 the file is read that many times in one process (as the criterion
            // benchmark does) and the fastest read is reported.
            let mut secs = f64::INFINITY;
            let mut log = None;
            for _ in 0..repeat.max(1) {
                drop(log.take());
                let start = Instant::now();
                log = Some(mcap::read(path, &ReadOptions::default())?);
                secs = secs.min(start.elapsed().as_secs_f64());
            }
            let log = log.expect("read at least once");
            let rows = log.frame.len();
            let objects = rows
                - log
                    .frame
                    .track(log.frame.ego_id().unwrap_or(0))
                    .map_or(0, |t| t.t.len());
            let frame_mb = log.frame.df().estimated_size() as f64 / 1e6;
            let file_mb = std::fs::metadata(path)?.len() as f64 / 1e6;
            println!(
                "rows {rows}, objects {objects}, decode {secs:.3} s ({:.2} M objects/s), frame {frame_mb:.1} MB, file {file_mb:.1} MB, 2 x frame + file = {:.1} MB",
                objects as f64 / secs / 1e6,
                2.0 * frame_mb + file_mb
            );
        }
        "stream" => {
            // Baseline: the mcap crate iterating and decompressing the raw messages.
            let file = std::fs::File::open(path)?;
            let map = unsafe { memmap2::Mmap::map(&file) }?;
            let start = Instant::now();
            let (mut n, mut bytes) = (0usize, 0usize);
            for m in ::mcap::MessageStream::new(&map)? {
                bytes += m?.data.len();
                n += 1;
            }
            println!(
                "mcap::MessageStream: {n} messages, {:.1} MB, {:.3} s",
                bytes as f64 / 1e6,
                start.elapsed().as_secs_f64()
            );
        }
        _ => anyhow::bail!("mode must be write, write-dense, read or stream"),
    }
    Ok(())
}

/// An hour of the bundled simulator's scenarios back to back, 1 s apart (so each is its own
/// gap-free segment of the ego's track): per round of 5, two cut-in collisions, an ego rear-end,
/// a near miss and safe traffic, seeds counting up. The ego keeps id 0; scenario k's others get
/// ids 1000·(k+1) + their own.
fn events_hour() -> anyhow::Result<mlcp_frame::TrajectoryFrame> {
    use mlcp_frame::{FrameBuilder, RawSample};
    use mlcp_sim::scenario::{simulate_scenario, ScenarioKind};
    const KINDS: [ScenarioKind; 5] = [
        ScenarioKind::CutInCollision,
        ScenarioKind::EgoRearEnd,
        ScenarioKind::NearMiss,
        ScenarioKind::CutInCollision,
        ScenarioKind::SafeTraffic,
    ];
    let mut b = FrameBuilder::new();
    let mut t0 = 0.0;
    let mut k = 0u64;
    while t0 < 3600.0 {
        let log = simulate_scenario(KINDS[k as usize % KINDS.len()], 7_000 + k);
        let (_, t_end) = log.frame.time_range();
        for tr in log.frame.tracks() {
            let id = if tr.actor_id == 0 {
                0
            } else {
                1000 * (k + 1) + tr.actor_id
            };
            for i in 0..tr.len() {
                if t0 + tr.t[i] >= 3600.0 {
                    break;
                }
                b.push(RawSample {
                    t: t0 + tr.t[i],
                    actor_id: id,
                    role: tr.role,
                    x: tr.x[i],
                    y: tr.y[i],
                    yaw: Some(tr.yaw[i]),
                    vx: tr.vx[i],
                    vy: tr.vy[i],
                    ax: Some(tr.ax[i]),
                    ay: Some(tr.ay[i]),
                    length: tr.length[i],
                    width: tr.width[i],
                    class: tr.class,
                });
            }
        }
        t0 += t_end + 1.0;
        k += 1;
    }
    Ok(b.finish()?.0)
}
