//! What of `deploy/` runs without a container runtime or a cluster: the Kubernetes Indexed Job's
//! arguments, run as written for every completion index on the sample logs, cover each input
//! once and give the events of one plain scan; the Job, the RayJob and the Dockerfile agree on
//! where the binary is; the runtime image runs as a non-root user; the RayJob's driver flags
//! exist; a scan started for a parent that is gone does not start (the driver's
//! `MLCP_AUDIT_DIE_WITH_PARENT`).

use crate::common::{csv_rows, stderr, Workdir};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::Command;

const BIN_IN_IMAGE: &str = "/usr/local/bin/mlcp-audit";

fn read(rel: &str) -> String {
    std::fs::read_to_string(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(rel))
        .unwrap_or_else(|e| panic!("{rel}: {e}"))
}

/// The value after `key:` on the first line that has it (trimmed, quotes removed).
fn yaml_value(text: &str, key: &str) -> String {
    text.lines()
        .find_map(|l| l.trim().strip_prefix(&format!("{key}:")))
        .unwrap_or_else(|| panic!("no `{key}:`"))
        .trim()
        .trim_matches('"')
        .to_string()
}

#[test]
fn the_indexed_job_covers_every_input_once_and_matches_a_plain_scan() {
    let job = read("deploy/k8s/scan-job.yaml");
    assert_eq!(yaml_value(&job, "completionMode"), "Indexed");
    let n: usize = yaml_value(&job, "completions").parse().unwrap();
    assert!(n >= 2);
    assert!(
        job.contains("fieldPath: metadata.annotations['batch.kubernetes.io/job-completion-index']")
    );
    // The container's args are a JSON-compatible flow sequence.
    let args: Vec<String> = serde_json::from_str(&yaml_value(&job, "args")).unwrap();
    let shard = args.iter().position(|a| a == "--shard").unwrap();
    assert_eq!(
        args[shard + 1],
        format!("$(SHARD_INDEX)/{n}"),
        "--shard's N is `completions`"
    );
    let jobs = args.iter().position(|a| a == "--jobs").unwrap();
    let cpu = yaml_value(&job, "cpu");
    assert_eq!(args[jobs + 1], cpu, "the scan's threads are the pod's CPUs");
    assert_eq!(args[0], "scan");
    // Every index, as Kubernetes would expand the arguments, into one output.
    let w = Workdir::new();
    let samples = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("sample_logs");
    for index in 0..n {
        let expanded: Vec<String> = args
            .iter()
            .map(|a| {
                a.replace("$(INPUTS)", samples.to_str().unwrap())
                    .replace("$(OUT)", "fleet")
                    .replace("$(SHARD_INDEX)", &index.to_string())
            })
            .collect();
        let mut cli = vec!["-q"];
        cli.extend(expanded.iter().map(String::as_str));
        let o = w.run(&cli);
        assert!(
            matches!(o.status.code(), Some(0 | 3)),
            "index {index}: {}",
            stderr(&o)
        );
    }
    let o = w.run(&["-q", "scan", samples.to_str().unwrap(), "--out", "plain"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    // The report over the N parts sees every log once, with the plain scan's events.
    let o = w.run(&[
        "-q",
        "sql",
        "SELECT log FROM logs ORDER BY log",
        "--over",
        "fleet",
        "--format",
        "csv",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let fleet_logs: Vec<String> = csv_rows(&String::from_utf8_lossy(&o.stdout))
        .into_iter()
        .map(|r| r["log"].clone())
        .collect();
    let plain_logs: Vec<String> = {
        let mut v: Vec<String> =
            csv_rows(&std::fs::read_to_string(w.path("plain/logs.csv")).unwrap())
                .into_iter()
                .map(|r| r["log"].clone())
                .collect();
        v.sort();
        v
    };
    assert_eq!(fleet_logs, plain_logs, "each input exactly once");
    let count = |dir: &str| -> BTreeMap<String, usize> {
        let o = w.run(&[
            "-q",
            "sql",
            "SELECT log, kind FROM events",
            "--over",
            dir,
            "--format",
            "csv",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let mut m = BTreeMap::new();
        for r in csv_rows(&String::from_utf8_lossy(&o.stdout)) {
            *m.entry(format!("{} {}", r["log"], r["kind"])).or_default() += 1;
        }
        m
    };
    assert_eq!(count("fleet"), count("plain"));
}

#[test]
fn the_images_and_manifests_agree_on_the_binary_and_its_user() {
    let docker = read("deploy/Dockerfile");
    for stage in ["AS builder", "AS runtime", "AS ray"] {
        assert!(docker.contains(stage), "Dockerfile stage `{stage}`");
    }
    assert!(docker.contains("cargo build --release --locked --bin mlcp-audit"));
    assert!(docker.contains(&format!("/src/target/release/mlcp-audit {BIN_IN_IMAGE}")));
    // The runtime stage is the last (the default target) and runs as a non-root user.
    let runtime = &docker[docker.rfind("FROM ").unwrap()..];
    assert!(runtime.contains("AS runtime"));
    let user = runtime
        .lines()
        .find_map(|l| l.strip_prefix("USER "))
        .expect("USER in the runtime stage");
    assert_ne!(user.trim(), "0");
    assert_ne!(user.trim(), "root");
    assert!(runtime.contains(&format!("ENTRYPOINT [\"{BIN_IN_IMAGE}\"]")));
    let job = read("deploy/k8s/scan-job.yaml");
    assert!(job.contains(&format!("runAsUser: {}", user.trim())));
    // The RayJob runs the driver the ray stage copies, with the binary there and flags it has.
    let rayjob = read("deploy/ray/rayjob.yaml");
    assert!(docker.contains("deploy/ray/driver.py /home/ray/mlcp-audit/driver.py"));
    assert!(rayjob.contains("python /home/ray/mlcp-audit/driver.py"));
    assert!(rayjob.contains(&format!("--binary {BIN_IN_IMAGE}")));
    let driver = read("deploy/ray/driver.py");
    for flag in rayjob.split_whitespace().filter(|w| w.starts_with("--")) {
        assert!(
            driver.contains(&format!("\"{flag}\"")),
            "the RayJob passes {flag}, which driver.py does not define"
        );
    }
    // Ray's CPUs per worker match the shard's CPUs, so the driver's `--jobs` fills a worker.
    let per_shard = rayjob
        .split("--cpus-per-shard")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .unwrap();
    assert!(rayjob.contains(&format!("num-cpus: \"{per_shard}\"")));
    assert!(
        !driver.contains("preexec_fn="),
        "no preexec_fn in a threaded Ray worker"
    );
    assert!(driver.contains("MLCP_AUDIT_DIE_WITH_PARENT"));
}

#[test]
fn a_scan_whose_supervisor_is_gone_does_not_start() {
    let bin = env!("CARGO_BIN_EXE_mlcp-audit");
    // Pid 1 is not this process's parent: the parent the variable names is gone.
    let o = Command::new(bin)
        .args(["ls", "."])
        .env("MLCP_AUDIT_DIE_WITH_PARENT", "1")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("is gone"), "{}", stderr(&o));
    // Started by the named parent (this test process), it runs.
    let o = Command::new(bin)
        .args(["--version"])
        .env("MLCP_AUDIT_DIE_WITH_PARENT", std::process::id().to_string())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let o = Command::new(bin)
        .args(["--version"])
        .env("MLCP_AUDIT_DIE_WITH_PARENT", "not-a-pid")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}
