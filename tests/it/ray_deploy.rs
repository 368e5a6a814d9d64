//! The Ray reference deployment (`deploy/ray/driver.py`) against a real local Ray head node with
//! two worker processes: a sharded fleet scan through Ray equals one plain `scan` of the same
//! files, event for event; a worker killed mid-run is retried and the result is the same, with no
//! log twice in the manifest; a shard that fails for good fails the driver, and a rerun resumes.
//!
//! The cluster runs in a private network namespace (`unshare --net`, `nsenter`) whose only
//! interface is loopback: Ray's GCS and raylets listen on every interface, and there they can
//! reach nothing else. The tests are `#[ignore]`d, so `cargo test` shows them as ignored;
//! `.ci/run` installs Ray (pinned in `deploy/ray/requirements.txt`) into a virtualenv and runs them
//! with `cargo test --features lstm --test it ray_deploy:: -- --ignored --test-threads 1`, with `MLCP_RAY_PYTHON`
//! naming its Python.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicU16, Ordering};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_mlcp-audit");

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The Python that has Ray (asked for, a missing one fails the test with how to get it).
fn python() -> PathBuf {
    let p = std::env::var_os("MLCP_RAY_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            panic!(
                "MLCP_RAY_PYTHON is not set: python3 -m venv V && V/bin/pip install -r \
             deploy/ray/requirements.txt, then MLCP_RAY_PYTHON=V/bin/python (.ci/run does)"
            )
        });
    assert!(p.exists(), "MLCP_RAY_PYTHON={} does not exist", p.display());
    p
}

/// A Ray head node (`--num-cpus 2`: two worker processes run tasks at once) inside a network
/// namespace held open by a `sleep` process; stopped on drop.
struct Cluster {
    holder: Child,
    python: PathBuf,
    port: u16,
    _temp: tempfile::TempDir,
}

static PORT: AtomicU16 = AtomicU16::new(6390);

impl Cluster {
    /// Up to three tries, each in a new namespace with a new port and temp dir; a failure shows
    /// every try's `ray start` output and the tail of its GCS and raylet logs.
    fn start() -> Cluster {
        let python = python();
        let mut failures = Vec::new();
        for _ in 0..3 {
            match Cluster::try_start(&python) {
                Ok(c) => return c,
                Err(e) => failures.push(e),
            }
        }
        panic!("ray start failed three times:\n{}", failures.join("\n\n"));
    }

    fn try_start(python: &Path) -> Result<Cluster, String> {
        let holder = Command::new("unshare")
            .args(["--net", "--", "sleep", "3600"])
            .spawn()
            .expect("unshare (util-linux) must exist and be allowed to create a network namespace");
        let temp = tempfile::Builder::new()
            .prefix("ray-")
            .tempdir_in("/tmp")
            .unwrap();
        let port = PORT.fetch_add(1, Ordering::SeqCst);
        let cluster = Cluster {
            holder,
            python: python.to_path_buf(),
            port,
            _temp: temp,
        };
        cluster.wait_for_namespace()?;
        // `ray start` was once seen to hang with its GCS up and no raylet: coreutils `timeout`.
        let out = cluster
            .ns_cmd("timeout")
            .args(["--kill-after=5", "120"])
            .arg(cluster.ray())
            .args([
                "start",
                "--head",
                "--node-ip-address=127.0.0.1",
                "--num-cpus=2",
            ])
            .arg(format!("--port={port}"))
            .args(["--include-dashboard=false", "--disable-usage-stats"])
            .arg(format!("--temp-dir={}", cluster._temp.path().display()))
            .output()
            .unwrap();
        if out.status.success() {
            return Ok(cluster);
        }
        Err(format!("{}\n{}", text(&out), cluster.log_tails()))
    }

    /// `unshare` is the holder's pid before and after it creates the namespace, so `nsenter` into
    /// it too early enters this process's own namespace: wait until the holder's namespace is a
    /// new one, then bring its loopback up and check that it is up.
    fn wait_for_namespace(&self) -> Result<(), String> {
        let own = std::fs::read_link("/proc/self/ns/net").map_err(|e| e.to_string())?;
        let theirs = format!("/proc/{}/ns/net", self.holder.id());
        let deadline = Instant::now() + Duration::from_secs(10);
        while std::fs::read_link(&theirs).ok().is_none_or(|ns| ns == own) {
            if Instant::now() > deadline {
                return Err("unshare made no new network namespace within 10 s".into());
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let up = self.ns_cmd("ip").args(["link", "set", "lo", "up"]).output();
        let show = self
            .ns_cmd("ip")
            .args(["-o", "link", "show", "lo"])
            .output();
        match (up, show) {
            (Ok(u), Ok(s))
                if u.status.success() && String::from_utf8_lossy(&s.stdout).contains(",UP") =>
            {
                Ok(())
            }
            (u, s) => Err(format!("loopback not up in the namespace: {u:?} {s:?}")),
        }
    }

    /// The last lines of the GCS and raylet logs of this cluster's session.
    fn log_tails(&self) -> String {
        let logs = self._temp.path().join("session_latest/logs");
        let mut tails = String::new();
        for name in [
            "gcs_server.out",
            "gcs_server.err",
            "raylet.out",
            "raylet.err",
        ] {
            let body = std::fs::read_to_string(logs.join(name)).unwrap_or_default();
            let lines: Vec<&str> = body.lines().collect();
            let tail = lines[lines.len().saturating_sub(15)..].join("\n");
            tails.push_str(&format!("--- {name}\n{tail}\n"));
        }
        tails
    }

    fn ray(&self) -> PathBuf {
        self.python.with_file_name("ray")
    }

    /// `nsenter` into the cluster's network namespace, then `prog`.
    fn ns_cmd(&self, prog: impl AsRef<std::ffi::OsStr>) -> Command {
        let mut c = Command::new("nsenter");
        c.arg("-t")
            .arg(self.holder.id().to_string())
            .arg("-n")
            .arg(prog);
        c
    }

    /// The driver over `inputs` into `out`, `extra` before the `--` that ends its own options.
    fn driver(&self, inputs: &[PathBuf], out: &Path, extra: &[&str]) -> Command {
        let mut c = self.ns_cmd(&self.python);
        c.arg(repo().join("deploy/ray/driver.py"))
            .arg(format!("--address=127.0.0.1:{}", self.port))
            .args(["--binary", BIN, "--inputs"])
            .args(inputs)
            .arg("--out")
            .arg(out)
            .args(extra)
            .args(["--", "--ttc", "2.5"])
            .env("RAYON_NUM_THREADS", "1");
        c
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let _ = self.ns_cmd(self.ray()).args(["stop", "--force"]).output();
        let _ = self.holder.kill();
        let _ = self.holder.wait();
    }
}

fn text(out: &Output) -> String {
    format!(
        "status {:?}\n--- stdout\n{}\n--- stderr\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// The SUMO corpus's CSV logs of both parts: 104 small real third-party logs.
fn inputs() -> Vec<PathBuf> {
    let sumo = repo().join("validation/sumo");
    vec![sumo.join("validation/csv"), sumo.join("reported/csv")]
}

/// The events of a scan output (plain or partitioned), through `mlcp-audit sql`, in one order.
fn events(over: &Path) -> String {
    let out = Command::new(BIN)
        .args([
            "sql",
            "select log, ego_id, other_id, kind, start_t, end_t, peak_score, collision_t, \
             at_fault_id, rule from events order by log, ego_id, other_id, kind, start_t",
            "--format",
            "csv",
            "--over",
        ])
        .arg(over)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "sql over {}:\n{}",
        over.display(),
        text(&out)
    );
    let csv = String::from_utf8(out.stdout).unwrap();
    // Locations differ (a folder scan names paths as given); keep the file name only.
    csv.lines()
        .map(|l| match l.split_once(',') {
            Some((log, rest)) => format!("{},{rest}", log.rsplit('/').next().unwrap_or(log)),
            None => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Every manifest line under `out/manifest/`: location → (count, statuses).
fn manifest(out: &Path) -> BTreeMap<String, (usize, BTreeSet<String>)> {
    let mut seen: BTreeMap<String, (usize, BTreeSet<String>)> = BTreeMap::new();
    let Ok(dir) = std::fs::read_dir(out.join("manifest")) else {
        return seen;
    };
    for entry in dir {
        let body = std::fs::read_to_string(entry.unwrap().path()).unwrap();
        for line in body.lines().filter(|l| !l.trim().is_empty()) {
            let v: serde_json::Value = serde_json::from_str(line).unwrap();
            let loc = v["location"].as_str().unwrap().to_string();
            let e = seen.entry(loc).or_default();
            e.0 += 1;
            e.1.insert(v["status"].as_str().unwrap_or("?").to_string());
        }
    }
    seen
}

/// The events of one plain (unsharded) `scan` of the inputs, run once per test binary.
fn plain_events() -> &'static str {
    static EVENTS: OnceLock<String> = OnceLock::new();
    EVENTS.get_or_init(|| {
        let work = tempfile::tempdir().unwrap();
        let out = work.path().join("plain");
        let r = Command::new(BIN)
            .arg("scan")
            .args(inputs())
            .args(["--ttc", "2.5", "--out"])
            .arg(&out)
            .output()
            .unwrap();
        let done = matches!(r.status.code(), Some(0 | 3));
        assert!(done, "plain scan:\n{}", text(&r));
        events(&out)
    })
}

/// The `mlcp-audit scan … --shard` processes writing into `out`, with their parents (Ray workers).
fn shard_scans(out: &Path) -> Vec<(u32, u32)> {
    let needle = out.to_string_lossy().to_string();
    let mut found = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(cmdline) = std::fs::read(entry.path().join("cmdline")) else {
            continue;
        };
        let args: Vec<String> = cmdline
            .split(|b| *b == 0)
            .map(|a| String::from_utf8_lossy(a).to_string())
            .collect();
        let is_scan = args.first().is_some_and(|a| a.ends_with("mlcp-audit"))
            && args.iter().any(|a| a == "scan")
            && args.iter().any(|a| a == "--shard")
            && args.contains(&needle);
        if !is_scan {
            continue;
        }
        let stat = std::fs::read_to_string(entry.path().join("stat")).unwrap_or_default();
        // pid (comm) state ppid ...: the comm may hold spaces, so split after the last ')'.
        let ppid = stat
            .rsplit_once(')')
            .and_then(|(_, rest)| rest.split_whitespace().nth(1))
            .and_then(|p| p.parse().ok());
        if let Some(ppid) = ppid {
            found.push((pid, ppid));
        }
    }
    found
}

fn assert_each_once(out: &Path, expect_logs: usize) {
    let m = manifest(out);
    assert_eq!(
        m.len(),
        expect_logs,
        "manifest locations: {:?}",
        m.keys().collect::<Vec<_>>()
    );
    for (loc, (n, status)) in &m {
        assert_eq!(*n, 1, "{loc} is in the manifest {n} times: scanned twice");
        assert!(status.contains("ok"), "{loc}: {status:?}");
    }
}

#[test]
#[ignore = "needs Ray (MLCP_RAY_PYTHON) and unshare: run by .ci/run with --ignored"]
fn ray_fleet_scan_equals_plain_scan_and_survives_a_killed_worker() {
    let work = tempfile::tempdir().unwrap();
    let expected = plain_events();
    let n_logs = listed_log_count();
    let cluster = Cluster::start();

    // 1. A clean run over 4 shards: the same events as the plain scan, each log once.
    let out = work.path().join("fleet");
    let r = cluster
        .driver(&inputs(), &out, &["--shards", "4"])
        .output()
        .unwrap();
    assert!(r.status.success(), "driver:\n{}", text(&r));
    assert!(
        String::from_utf8_lossy(&r.stdout).contains("all 4 shards done"),
        "{}",
        text(&r)
    );
    assert_eq!(events(&out), expected);
    assert_each_once(&out, n_logs);
    assert!(
        out.join("report").exists(),
        "the driver runs report at the end"
    );

    // 2. Kill the Ray worker of a running shard once it has finished some logs: Ray retries the
    // task, the retry resumes from the manifest, and the result is the same.
    let out = work.path().join("killed");
    let (killed, r) = run_killing_a_worker(&cluster, &out, &["--shards", "2", "--retries", "2"]);
    assert!(
        r.status.success(),
        "driver after a killed worker:\n{}",
        text(&r)
    );
    assert!(
        killed.is_some(),
        "no shard was caught mid-run:\n{}",
        text(&r)
    );
    assert_eq!(events(&out), expected);
    assert_each_once(&out, n_logs);

    // 3. A rerun of the finished scan scans nothing again and changes nothing.
    let r = cluster
        .driver(&inputs(), &out, &["--shards", "2"])
        .output()
        .unwrap();
    assert!(r.status.success(), "rerun:\n{}", text(&r));
    assert_eq!(events(&out), expected);
    assert_each_once(&out, n_logs);
}

#[test]
#[ignore = "needs Ray (MLCP_RAY_PYTHON) and unshare: run by .ci/run with --ignored"]
fn ray_shard_that_fails_for_good_fails_the_driver_and_a_rerun_resumes() {
    let work = tempfile::tempdir().unwrap();
    let expected = plain_events();
    let n_logs = listed_log_count();
    let cluster = Cluster::start();
    let out = work.path().join("fleet");
    let (killed, r) = run_killing_a_worker(&cluster, &out, &["--shards", "2", "--retries", "0"]);
    assert!(
        killed.is_some(),
        "no shard was caught mid-run:\n{}",
        text(&r)
    );
    assert_eq!(
        r.status.code(),
        Some(1),
        "a shard lost with no retries left:\n{}",
        text(&r)
    );
    assert!(
        String::from_utf8_lossy(&r.stderr).contains("rerun to resume"),
        "{}",
        text(&r)
    );
    let partial = manifest(&out);
    assert!(
        !partial.is_empty() && partial.len() < n_logs,
        "{} of {n_logs}",
        partial.len()
    );

    let r = cluster
        .driver(&inputs(), &out, &["--shards", "2", "--retries", "0"])
        .output()
        .unwrap();
    assert!(r.status.success(), "rerun:\n{}", text(&r));
    assert_eq!(events(&out), expected);
    assert_each_once(&out, n_logs);
}

/// How many logs the inputs hold, by `mlcp-audit ls` (the listing the driver uses).
fn listed_log_count() -> usize {
    let out = Command::new(BIN)
        .arg("ls")
        .args(inputs())
        .arg("--json")
        .output()
        .unwrap();
    assert!(out.status.success(), "ls:\n{}", text(&out));
    let n = String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter(|l| !l.trim().is_empty())
        .count();
    assert!(n >= 100, "the SUMO corpus has 104 CSV logs, ls found {n}");
    n
}

/// Runs the driver and kills a Ray worker mid-shard ([`kill_a_worker_mid_shard`]); returns the
/// killed worker's pid (None if every shard finished first) and the driver's output.
fn run_killing_a_worker(cluster: &Cluster, out: &Path, extra: &[&str]) -> (Option<u32>, Output) {
    let mut child = cluster
        .driver(&inputs(), out, extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let killed = kill_a_worker_mid_shard(out, &mut child);
    (killed, child.wait_with_output().unwrap())
}

/// Waits until a shard's manifest has a line and its scan is still running, then kills that
/// scan's parent, the Ray worker (SIGKILL). Returns the killed worker's pid, or None if every
/// shard finished first.
fn kill_a_worker_mid_shard(out: &Path, driver: &mut Child) -> Option<u32> {
    let deadline = Instant::now() + Duration::from_secs(300);
    while Instant::now() < deadline {
        if driver.try_wait().unwrap().is_some() {
            return None;
        }
        if !manifest(out).is_empty() {
            if let Some(&(_, worker)) = shard_scans(out).first() {
                let ok = Command::new("kill")
                    .args(["-KILL", &worker.to_string()])
                    .status();
                if ok.map(|s| s.success()).unwrap_or(false) {
                    return Some(worker);
                }
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    panic!("the driver did not finish within 300 s");
}
