//! `az://` locations against **Azurite**, Microsoft's Azure Storage emulator (npm `azurite`,
//! pinned in `.ci/run`, which installs it into `target/azurite`; its Blob service, in memory,
//! started on 127.0.0.1 on a free port by each test and stopped after it). mlcp-audit is pointed
//! at it only through the environment a user would set: `AZURE_STORAGE_USE_EMULATOR=true`,
//! `AZURITE_BLOB_STORAGE_URL`, `AZURE_STORAGE_ACCOUNT_NAME` and `AZURE_STORAGE_ACCOUNT_KEY` (an
//! account Azurite is given with `AZURITE_ACCOUNTS`, whose key is a fake secret that must never
//! appear in what is printed or written). Azurite checks Shared Key signatures, so the tests'
//! own set-up calls (make a container, put, get and list blobs) are signed here (HMAC-SHA256 of
//! the request's canonical string, with the account key).
//!
//! The tests: a prefix scan equals the scan of the same files on disk; a killed sharded scan,
//! rerun, ends as an uninterrupted one with each input once in the manifest; a missing
//! container, prefix or blob is an error naming the location; MCAP blobs are read by ranges
//! (tests/it/emulator_common.rs has the bodies, shared with the `gs://` suite). They need
//! Azurite, so they are `#[ignore]`d for `cargo test`; `.ci/run` runs them with
//! `cargo test --features lstm -p mlcp-audit --test it storage_azure:: -- --ignored`.

use crate::emulator_common::{self as suite, free_port, http, wait_until, xml_values, LocalStore};
use crate::s3_common::FAKE_SECRET;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

/// The storage account the tests make in Azurite (not the emulator's well-known
/// `devstoreaccount1`, whose key is public: this one's key is the fake secret).
const ACCOUNT: &str = "mlcpaudit";
/// The REST API version of the tests' own calls.
const API_VERSION: &str = "2021-08-06";

/// A running Azurite Blob service.
struct Azurite {
    child: Child,
    port: u16,
    /// Azurite's working folder (it keeps nothing there in memory mode).
    _dir: tempfile::TempDir,
    /// The account key: the fake secret, base64-encoded (Azure keys are base64).
    key: String,
}

fn azurite_binary() -> PathBuf {
    if let Some(p) = std::env::var_os("MLCP_AUDIT_AZURITE") {
        return PathBuf::from(p);
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join("target/azurite/node_modules/.bin/azurite-blob")
}

impl Azurite {
    /// Starts the Blob service and waits (at most 60 s) until it answers. A missing binary
    /// fails the test with how to install it.
    fn start() -> Azurite {
        let bin = azurite_binary();
        assert!(
            bin.exists(),
            "no Azurite at {} (set MLCP_AUDIT_AZURITE): `.ci/run` installs it with \
             npm install --prefix target/azurite azurite@3.35.0",
            bin.display()
        );
        let port = free_port();
        let key = base64(FAKE_SECRET.as_bytes());
        let dir = tempfile::tempdir().unwrap();
        let child = Command::new(&bin)
            .args(["--blobHost", "127.0.0.1", "--blobPort", &port.to_string()])
            .args(["--inMemoryPersistence", "--disableTelemetry", "--silent"])
            .env("AZURITE_ACCOUNTS", format!("{ACCOUNT}:{key}"))
            .current_dir(dir.path())
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("azurite-blob starts (it needs node on PATH)");
        let az = Azurite {
            child,
            port,
            _dir: dir,
            key,
        };
        wait_until("Azurite", || az.request("GET", "", &[], &[], &[]).is_ok());
        az
    }

    fn endpoint(&self) -> String {
        format!("http://127.0.0.1:{}", self.port)
    }

    /// One request to `/<account><path>?<query>`, signed with the account key (Shared Key:
    /// <https://learn.microsoft.com/rest/api/storageservices/authorize-with-shared-key>).
    fn request(
        &self,
        method: &str,
        path: &str,
        query: &[(&str, &str)],
        extra: &[(&str, &str)],
        body: &[u8],
    ) -> std::io::Result<(u16, Vec<u8>)> {
        let mut ms: Vec<(String, String)> = vec![
            ("x-ms-date".into(), http_date(std::time::SystemTime::now())),
            ("x-ms-version".into(), API_VERSION.into()),
        ];
        ms.extend(extra.iter().map(|(k, v)| (k.to_string(), v.to_string())));
        ms.sort();
        let length = if body.is_empty() {
            String::new()
        } else {
            body.len().to_string()
        };
        let mut q: Vec<(&str, &str)> = query.to_vec();
        q.sort();
        // The emulator's URLs are path-style: the account is the path's first segment, so it
        // appears twice in the canonical resource.
        let mut to_sign = format!("{method}\n\n\n{length}\n\n\n\n\n\n\n\n\n");
        for (k, v) in &ms {
            to_sign.push_str(&format!("{k}:{v}\n"));
        }
        to_sign.push_str(&format!("/{ACCOUNT}/{ACCOUNT}{path}"));
        for (k, v) in &q {
            to_sign.push_str(&format!("\n{k}:{v}"));
        }
        let key = unbase64(&self.key);
        let signature = base64(&hmac_sha256(&key, to_sign.as_bytes()));
        ms.push((
            "Authorization".into(),
            format!("SharedKey {ACCOUNT}:{signature}"),
        ));
        let query: Vec<String> = q.iter().map(|(k, v)| format!("{k}={v}")).collect();
        let target = if query.is_empty() {
            format!("/{ACCOUNT}{path}")
        } else {
            format!("/{ACCOUNT}{path}?{}", query.join("&"))
        };
        http(self.port, method, &target, &ms, body)
    }
}

impl Drop for Azurite {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl LocalStore for Azurite {
    const SCHEME: &'static str = "az";

    fn make_bucket(&self, container: &str) {
        let (st, body) = self
            .request(
                "PUT",
                &format!("/{container}"),
                &[("restype", "container")],
                &[],
                &[],
            )
            .unwrap();
        assert_eq!(st, 201, "{}", String::from_utf8_lossy(&body));
    }

    fn put(&self, container: &str, blob: &str, data: &[u8]) {
        let (st, body) = self
            .request(
                "PUT",
                &format!("/{container}/{blob}"),
                &[],
                &[("x-ms-blob-type", "BlockBlob")],
                data,
            )
            .unwrap();
        assert_eq!(st, 201, "{}", String::from_utf8_lossy(&body));
    }

    fn get(&self, container: &str, blob: &str) -> Option<Vec<u8>> {
        let (st, body) = self
            .request("GET", &format!("/{container}/{blob}"), &[], &[], &[])
            .unwrap();
        (st == 200).then_some(body)
    }

    /// The blob names under `prefix` (the first 5,000), sorted.
    fn list(&self, container: &str, prefix: &str) -> Vec<String> {
        let (st, body) = self
            .request(
                "GET",
                &format!("/{container}"),
                &[
                    ("comp", "list"),
                    ("prefix", prefix),
                    ("restype", "container"),
                ],
                &[],
                &[],
            )
            .unwrap();
        assert_eq!(st, 200, "{}", String::from_utf8_lossy(&body));
        let mut names = xml_values(&String::from_utf8_lossy(&body), "Name");
        names.sort();
        names
    }

    /// Only the emulator's environment: every other `AZURE_*` variable (and the managed
    /// identity's endpoint) removed.
    fn command(&self) -> Command {
        let mut c = Command::new(env!("CARGO_BIN_EXE_mlcp-audit"));
        for (k, _) in std::env::vars_os() {
            let k = k.to_string_lossy().to_string();
            if k.starts_with("AZURE_") || k.starts_with("AZURITE_") || k == "IDENTITY_ENDPOINT" {
                c.env_remove(&k);
            }
        }
        c.env("AZURE_STORAGE_USE_EMULATOR", "true")
            .env("AZURITE_BLOB_STORAGE_URL", self.endpoint())
            .env("AZURE_STORAGE_ACCOUNT_NAME", ACCOUNT)
            .env("AZURE_STORAGE_ACCOUNT_KEY", &self.key)
            .env("NO_COLOR", "1");
        c
    }

    fn secrets(&self) -> Vec<String> {
        vec![FAKE_SECRET.to_string(), self.key.clone()]
    }
}

/// An HTTP date (RFC 1123, GMT), as `x-ms-date` takes it.
fn http_date(t: std::time::SystemTime) -> String {
    chrono::DateTime::<chrono::Utc>::from(t)
        .format("%a, %d %b %Y %H:%M:%S GMT")
        .to_string()
}

/// HMAC-SHA256 (RFC 2104).
fn hmac_sha256(key: &[u8], msg: &[u8]) -> Vec<u8> {
    use hmac::Mac;
    let mut mac = hmac::Hmac::<sha2::Sha256>::new_from_slice(key).expect("any key length");
    mac.update(msg);
    mac.finalize().into_bytes().to_vec()
}

/// Standard base64 with padding.
fn base64(data: &[u8]) -> String {
    use base64::Engine;
    base64::engine::general_purpose::STANDARD.encode(data)
}

fn unbase64(s: &str) -> Vec<u8> {
    use base64::Engine;
    base64::engine::general_purpose::STANDARD
        .decode(s)
        .expect("base64")
}

#[test]
fn the_signing_helpers_match_known_values() {
    assert_eq!(base64(b"hello"), "aGVsbG8=");
    assert_eq!(base64(b"hi!"), "aGkh");
    assert_eq!(unbase64("aGVsbG8="), b"hello");
    assert_eq!(
        unbase64(&base64(FAKE_SECRET.as_bytes())),
        FAKE_SECRET.as_bytes()
    );
    // RFC 4231, test case 2.
    let mac = hmac_sha256(b"Jefe", b"what do ya want for nothing?");
    let hex: String = mac.iter().map(|b| format!("{b:02x}")).collect();
    assert_eq!(
        hex,
        "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843"
    );
    let t = std::time::UNIX_EPOCH + std::time::Duration::from_secs(1_766_620_800);
    assert_eq!(http_date(t), "Thu, 25 Dec 2025 00:00:00 GMT");
}

#[test]
#[ignore = "needs Azurite: .ci/run installs it and runs these with --ignored"]
fn a_prefix_scan_equals_the_scan_of_the_same_files_on_disk() {
    suite::a_prefix_scan_equals_the_scan_of_the_same_files_on_disk(&Azurite::start());
}

#[test]
#[ignore = "needs Azurite: .ci/run installs it and runs these with --ignored"]
fn a_killed_scan_rerun_ends_as_an_uninterrupted_one_with_no_log_twice() {
    suite::a_killed_scan_rerun_ends_as_an_uninterrupted_one_with_no_log_twice(&Azurite::start());
}

#[test]
#[ignore = "needs Azurite: .ci/run installs it and runs these with --ignored"]
fn a_missing_container_or_blob_is_an_error_naming_the_location() {
    suite::a_missing_bucket_or_object_is_an_error_naming_the_location(
        &Azurite::start(),
        "ContainerNotFound",
    );
}

#[test]
#[ignore = "needs Azurite: .ci/run installs it and runs these with --ignored"]
fn mcap_blobs_are_read_by_ranges_not_whole() {
    suite::mcap_objects_are_read_by_ranges_not_whole(&Azurite::start());
}
