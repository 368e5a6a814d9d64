//! Fleet-scale benchmark (issue 15, item 5): `scan` of a prefix of 1,000 small logs and of one
//! 1-hour 20 Hz MCAP (the scan benchmark's dense hour), from local disk and from a local S3
//! server, in logs/s and MB/s; and the cost of resuming a sharded scan with 90 % of the inputs
//! done, against the full sharded scan. Each line is one timed run of the release binary's
//! `scan` (next to this example in `target/release/`), best of `RUNS`.
//!
//! ```text
//! cargo build --release                                       # the binary this times
//! target/moto-venv/bin/moto_server -H 127.0.0.1 -p 5555 &     # .ci/run installs moto there
//! MLCP_BENCH_S3=http://127.0.0.1:5555 cargo run --release --example fleet_storage -- [RUNS]
//! ```
//!
//! Without `MLCP_BENCH_S3` only the local lines are measured.

use mlcp_ingest::mcap::{write, WriteOptions};
use mlcp_storage::out::OutDir;
use mlcp_testkit::scripted::{frame, pace_pack};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// The `scan` command line: `scan PATHS --out OUT [--shard I/N]`.
fn args(paths: &str, out: &str, shard: Option<&str>) -> Vec<String> {
    let mut a = vec!["scan".into(), paths.into(), "--out".into(), out.into()];
    if let Some(s) = shard {
        a.extend(["--shard".into(), s.into()]);
    }
    a
}

/// The `mlcp-audit` binary of the same profile (`target/release/` beside `examples/`).
fn binary() -> anyhow::Result<PathBuf> {
    let exe = std::env::current_exe()?;
    let dir = exe
        .parent()
        .and_then(Path::parent)
        .ok_or_else(|| anyhow::anyhow!("no target directory above {}", exe.display()))?;
    let bin = dir.join(format!("mlcp-audit{}", std::env::consts::EXE_SUFFIX));
    anyhow::ensure!(
        bin.exists(),
        "{} not found: run `cargo build --release` first",
        bin.display()
    );
    Ok(bin)
}

/// Best wall time of `runs` scans (`prepare` runs before each, untimed). Exit code 3 (findings)
/// is a successful scan.
fn time(runs: usize, mut prepare: impl FnMut(), a: &[String]) -> anyhow::Result<f64> {
    let bin = binary()?;
    let mut best = f64::INFINITY;
    for _ in 0..runs {
        prepare();
        let t = Instant::now();
        let status = Command::new(&bin).args(a).status()?;
        anyhow::ensure!(
            matches!(status.code(), Some(0 | 3)),
            "`mlcp-audit {}` failed: {status}",
            a.join(" ")
        );
        best = best.min(t.elapsed().as_secs_f64());
    }
    Ok(best)
}

fn line(what: &str, logs: usize, bytes: u64, s: f64) {
    println!(
        "{what:<44} {s:>8.3} s  {:>9.1} logs/s  {:>7.1} MB/s",
        logs as f64 / s,
        bytes as f64 / 1e6 / s
    );
}

/// `PUT /bucket` on the server (moto does not check signatures; the header names the account).
fn make_bucket(endpoint: &str, bucket: &str) -> anyhow::Result<()> {
    let host = endpoint.trim_start_matches("http://");
    let mut s = std::net::TcpStream::connect(host)?;
    write!(
        s,
        "PUT /{bucket} HTTP/1.1\r\nHost: {host}\r\nContent-Length: 0\r\nAuthorization: AWS4-HMAC-SHA256 Credential=bench/20260101/us-east-1/s3/aws4_request, SignedHeaders=host, Signature=0\r\nConnection: close\r\n\r\n"
    )?;
    let mut r = String::new();
    s.read_to_string(&mut r)?;
    anyhow::ensure!(r.starts_with("HTTP/1.1 200"), "creating the bucket: {r}");
    Ok(())
}

fn upload(dir: &Path, to: &str) -> anyhow::Result<()> {
    let out = OutDir::parse(to)?;
    for e in std::fs::read_dir(dir)? {
        let p = e?.path();
        let name = p
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or_default()
            .to_string();
        out.put(&name, &std::fs::read(&p)?)?;
    }
    Ok(())
}

/// Keeps the first 90 % of a local manifest's lines: a resume with 90 % done.
fn cut_manifest(out: &Path) {
    let p = out.join("manifest/part-0000-of-0001.jsonl");
    let text = std::fs::read_to_string(&p).expect("the manifest");
    let lines: Vec<&str> = text.lines().collect();
    let keep = lines.len() * 9 / 10;
    std::fs::write(&p, lines[..keep].join("\n") + "\n").expect("rewrite");
}

fn main() -> anyhow::Result<()> {
    let runs: usize = std::env::args().nth(1).map_or(Ok(3), |a| a.parse())?;
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let tmp = std::env::temp_dir().join(format!("mlcp-fleet-bench-{}", std::process::id()));
    let small = tmp.join("small");
    std::fs::create_dir_all(&small)?;
    let samples: Vec<PathBuf> = std::fs::read_dir(root.join("sample_logs/mcap"))?
        .map(|e| e.map(|e| e.path()))
        .collect::<Result<_, _>>()?;
    let mut small_bytes = 0;
    for i in 0..1000 {
        let src = &samples[i % samples.len()];
        let data = std::fs::read(src)?;
        small_bytes += data.len() as u64;
        std::fs::write(small.join(format!("log_{i:04}.mcap")), data)?;
    }
    let hour_dir = tmp.join("hour");
    std::fs::create_dir_all(&hour_dir)?;
    let hour = hour_dir.join("hour.mcap");
    write(
        &frame(&pace_pack(), 0.05, 3600.0 - 0.05),
        &hour,
        &WriteOptions::default(),
    )?;
    let hour_bytes = std::fs::metadata(&hour)?.len();
    println!(
        "{} threads; 1,000 small MCAP logs ({:.1} MB), one 1-hour MCAP ({:.1} MB); best of {runs}",
        rayon::current_num_threads(),
        small_bytes as f64 / 1e6,
        hour_bytes as f64 / 1e6
    );
    let out = tmp.join("out");
    let o = out.to_str().unwrap_or_default().to_string();
    let clear = || {
        let _ = std::fs::remove_dir_all(&out);
    };
    let s = small.to_str().unwrap_or_default();
    let h = hour.to_str().unwrap_or_default();
    line(
        "1,000 small, local disk",
        1000,
        small_bytes,
        time(runs, clear, &args(s, &o, None))?,
    );
    line(
        "1-hour MCAP, local disk",
        1,
        hour_bytes,
        time(runs, clear, &args(h, &o, None))?,
    );
    let full = time(runs, clear, &args(s, &o, Some("0/1")))?;
    line(
        "1,000 small, local, --shard 0/1 from scratch",
        1000,
        small_bytes,
        full,
    );
    let resume = time(runs, || cut_manifest(&out), &args(s, &o, Some("0/1")))?;
    line(
        "… resumed with 90 % done (100 scanned)",
        1000,
        small_bytes,
        resume,
    );
    if let Ok(endpoint) = std::env::var("MLCP_BENCH_S3") {
        std::env::set_var("AWS_ENDPOINT", &endpoint);
        std::env::set_var("AWS_ALLOW_HTTP", "true");
        std::env::set_var("AWS_ACCESS_KEY_ID", "bench");
        std::env::set_var("AWS_SECRET_ACCESS_KEY", "bench-secret");
        std::env::set_var("AWS_DEFAULT_REGION", "us-east-1");
        make_bucket(&endpoint, "bench")?;
        upload(&small, "s3://bench/small")?;
        upload(&hour_dir, "s3://bench/hour")?;
        line(
            "1,000 small, S3 (moto on loopback)",
            1000,
            small_bytes,
            time(runs, clear, &args("s3://bench/small/", &o, None))?,
        );
        line(
            "1-hour MCAP, S3 (moto on loopback)",
            1,
            hour_bytes,
            time(runs, clear, &args("s3://bench/hour/hour.mcap", &o, None))?,
        );
        let full = time(runs, clear, &args("s3://bench/small/", &o, Some("0/1")))?;
        line(
            "1,000 small, S3, --shard 0/1 from scratch",
            1000,
            small_bytes,
            full,
        );
        let resume = time(
            runs,
            || cut_manifest(&out),
            &args("s3://bench/small/", &o, Some("0/1")),
        )?;
        line(
            "… resumed with 90 % done (100 scanned)",
            1000,
            small_bytes,
            resume,
        );
    }
    let _ = std::fs::remove_dir_all(&tmp);
    Ok(())
}
