//! `gs://` locations against a local Google Cloud Storage emulator: gcp-storage-emulator (PyPI,
//! pinned in `tests/python/gcs-requirements.txt`, which `.ci/run` installs into
//! `target/gcs-venv`), run by `tests/python/gcs_emulator.py`, which adds the XML API calls
//! `object_store` makes and the emulator lacks (listing, HEAD, DELETE, the ETag and
//! Last-Modified headers; its docstring lists them), in memory, on 127.0.0.1 on a free port,
//! started by each test and stopped after it. mlcp-audit is pointed at it only through the
//! environment a user would set: `GOOGLE_BASE_URL`, and `GOOGLE_SERVICE_ACCOUNT_KEY` holding a
//! service-account key with `"disable_oauth": true` (requests then carry an empty bearer token,
//! as an emulator needs; its `private_key` is a fake secret that must never appear in what is
//! printed or written). `GOOGLE_SKIP_SIGNATURE=true` alone reads (one test), but
//! `object_store`'s GCS client asks for a token before every write whatever that setting says.
//!
//! The tests: a prefix scan equals the scan of the same files on disk; a killed sharded scan,
//! rerun, ends as an uninterrupted one with each input once in the manifest; a missing bucket,
//! prefix or object is an error naming the location; MCAP objects are read by ranges
//! (tests/it/emulator_common.rs has the bodies, shared with the `az://` suite). They need the
//! emulator, so they are `#[ignore]`d for `cargo test`; `.ci/run` runs them with
//! `cargo test --features lstm -p mlcp-audit --test it storage_gcs:: -- --ignored`.

use crate::emulator_common::{
    self as suite, http, repo, stderr, wait_until, xml_values, LocalStore,
};
use crate::s3_common::FAKE_SECRET;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

/// A running emulator.
struct Gcs {
    child: Child,
    port: u16,
}

fn python() -> PathBuf {
    if let Some(p) = std::env::var_os("MLCP_AUDIT_GCS_PYTHON") {
        return PathBuf::from(p);
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join("target/gcs-venv/bin/python")
}

impl Gcs {
    /// Starts the emulator (it prints its port when it listens) and waits until it answers. A
    /// missing venv fails the test with how to install it.
    fn start() -> Gcs {
        let py = python();
        assert!(
            py.exists(),
            "no Python at {} (set MLCP_AUDIT_GCS_PYTHON): `.ci/run` installs the emulator with \
             python3 -m venv target/gcs-venv && target/gcs-venv/bin/pip install -r tests/python/gcs-requirements.txt",
            py.display()
        );
        let mut child = Command::new(&py)
            .arg(repo("tests/python/gcs_emulator.py"))
            .args(["--host", "127.0.0.1", "--port", "0"])
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("the emulator starts");
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        let port = line
            .trim()
            .parse()
            .unwrap_or_else(|_| panic!("the emulator prints its port, not {line:?}"));
        let gcs = Gcs { child, port };
        wait_until("the GCS emulator", || {
            matches!(http(port, "GET", "/", &[], &[]), Ok((200, _)))
        });
        gcs
    }

    fn endpoint(&self) -> String {
        format!("http://127.0.0.1:{}", self.port)
    }
}

impl Drop for Gcs {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn octets() -> Vec<(String, String)> {
    vec![("Content-Type".into(), "application/octet-stream".into())]
}

impl LocalStore for Gcs {
    const SCHEME: &'static str = "gs";

    /// Through the JSON API (`POST /storage/v1/b`), as `gsutil mb` would.
    fn make_bucket(&self, bucket: &str) {
        let body = format!("{{\"name\": \"{bucket}\"}}");
        let headers = [("Content-Type".to_string(), "application/json".to_string())];
        let (st, body) = http(
            self.port,
            "POST",
            "/storage/v1/b",
            &headers,
            body.as_bytes(),
        )
        .unwrap();
        assert_eq!(st, 200, "{}", String::from_utf8_lossy(&body));
    }

    /// The XML API's `PUT /bucket/key`.
    fn put(&self, bucket: &str, key: &str, data: &[u8]) {
        let (st, body) = http(
            self.port,
            "PUT",
            &format!("/{bucket}/{key}"),
            &octets(),
            data,
        )
        .unwrap();
        assert_eq!(st, 200, "{}", String::from_utf8_lossy(&body));
    }

    fn get(&self, bucket: &str, key: &str) -> Option<Vec<u8>> {
        let (st, body) = http(self.port, "GET", &format!("/{bucket}/{key}"), &[], &[]).unwrap();
        (st == 200).then_some(body)
    }

    /// The keys under `prefix` (the XML listing's first 1,000), sorted.
    fn list(&self, bucket: &str, prefix: &str) -> Vec<String> {
        let path = format!("/{bucket}?list-type=2&prefix={prefix}");
        let (st, body) = http(self.port, "GET", &path, &[], &[]).unwrap();
        assert_eq!(st, 200, "{}", String::from_utf8_lossy(&body));
        let mut keys = xml_values(&String::from_utf8_lossy(&body), "Key");
        keys.sort();
        keys
    }

    /// Only the emulator's environment: every other `GOOGLE_*` and `GCE_*` variable removed,
    /// and the instance metadata service, should anything ask it for a token, a closed port on
    /// loopback (never the real one).
    fn command(&self) -> Command {
        let mut c = Command::new(env!("CARGO_BIN_EXE_mlcp-audit"));
        for (k, _) in std::env::vars_os() {
            let k = k.to_string_lossy().to_string();
            if k.starts_with("GOOGLE_") || k.starts_with("GCE_") {
                c.env_remove(&k);
            }
        }
        let key = serde_json::json!({
            "type": "service_account",
            "client_email": "mlcp-audit-tests@example.invalid",
            "private_key_id": "tests",
            "private_key": FAKE_SECRET,
            "disable_oauth": true,
        });
        c.env("GOOGLE_BASE_URL", self.endpoint())
            .env("GOOGLE_SERVICE_ACCOUNT_KEY", key.to_string())
            .env("GCE_METADATA_HOST", "127.0.0.1:9")
            .env("GCE_METADATA_IP", "127.0.0.1:9")
            .env("NO_COLOR", "1");
        c
    }
}

#[test]
#[ignore = "needs the GCS emulator: .ci/run installs it and runs these with --ignored"]
fn a_prefix_scan_equals_the_scan_of_the_same_files_on_disk() {
    suite::a_prefix_scan_equals_the_scan_of_the_same_files_on_disk(&Gcs::start());
}

#[test]
#[ignore = "needs the GCS emulator: .ci/run installs it and runs these with --ignored"]
fn a_killed_scan_rerun_ends_as_an_uninterrupted_one_with_no_log_twice() {
    suite::a_killed_scan_rerun_ends_as_an_uninterrupted_one_with_no_log_twice(&Gcs::start());
}

#[test]
#[ignore = "needs the GCS emulator: .ci/run installs it and runs these with --ignored"]
fn a_missing_bucket_or_object_is_an_error_naming_the_location() {
    suite::a_missing_bucket_or_object_is_an_error_naming_the_location(
        &Gcs::start(),
        "NoSuchBucket",
    );
}

#[test]
#[ignore = "needs the GCS emulator: .ci/run installs it and runs these with --ignored"]
fn mcap_objects_are_read_by_ranges_not_whole() {
    suite::mcap_objects_are_read_by_ranges_not_whole(&Gcs::start());
}

/// `GOOGLE_SKIP_SIGNATURE=true` without a key: unsigned reads scan a prefix (outputs local),
/// as for a public bucket; a write to the bucket then fails naming the location, within the
/// retry timeout.
#[test]
#[ignore = "needs the GCS emulator: .ci/run installs it and runs these with --ignored"]
fn unsigned_requests_read_a_prefix_and_writes_need_a_credential() {
    let gcs = Gcs::start();
    gcs.make_bucket("fleet");
    for f in ["cut_in_collision_7.mcap", "near_miss_7.mcap"] {
        gcs.put(
            "fleet",
            &format!("in/{f}"),
            &std::fs::read(repo("sample_logs/mcap").join(f)).unwrap(),
        );
    }
    let unsigned = || {
        let mut c = gcs.command();
        c.env_remove("GOOGLE_SERVICE_ACCOUNT_KEY")
            .env("GOOGLE_SKIP_SIGNATURE", "true")
            .stdin(Stdio::null());
        c
    };
    let dir = tempfile::tempdir().unwrap();
    let o = unsigned()
        .args(["-q", "scan", "gs://fleet/in/", "--out"])
        .arg(dir.path().join("r"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let events = std::fs::read_to_string(dir.path().join("r/events.csv")).unwrap();
    assert!(
        events.contains("gs://fleet/in/cut_in_collision_7.mcap"),
        "{events}"
    );
    let started = std::time::Instant::now();
    let o = unsigned()
        .args([
            "-q",
            "scan",
            "gs://fleet/in/",
            "--shard",
            "0/1",
            "--out",
            "gs://fleet/out",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("gs://fleet/out/") && e.contains("token"), "{e}");
    assert!(started.elapsed() < std::time::Duration::from_secs(90));
}
