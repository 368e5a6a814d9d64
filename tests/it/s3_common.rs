//! A real S3-compatible server for the storage tests: moto's server mode (PyPI `moto[server]`,
//! pinned in `.ci/run`, which installs it into `target/moto-venv`), started on 127.0.0.1 on a
//! free port and stopped when dropped; plus a small HTTP client (path-style; moto does not
//! check signatures) to make buckets and put and get objects, and the environment that points
//! mlcp-audit at the server. `MLCP_AUDIT_MOTO_SERVER` names another `moto_server` binary.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// A fake secret: it must never appear in anything mlcp-audit prints or writes.
pub const FAKE_SECRET: &str = "FAKE-secret-5ee1d0e5-do-not-print";

/// A running moto server.
pub struct Moto {
    child: Child,
    pub port: u16,
}

fn moto_binary() -> PathBuf {
    if let Some(p) = std::env::var_os("MLCP_AUDIT_MOTO_SERVER") {
        return PathBuf::from(p);
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join("target/moto-venv/bin/moto_server")
}

impl Moto {
    /// Starts the server and waits (at most 60 s) until it answers. A missing binary fails
    /// the test with how to install it.
    pub fn start() -> Moto {
        let bin = moto_binary();
        assert!(
            bin.exists(),
            "no moto server at {} (set MLCP_AUDIT_MOTO_SERVER): `.ci/run` installs it with \
             python3 -m venv target/moto-venv && target/moto-venv/bin/pip install 'moto[server]==5.1.18'",
            bin.display()
        );
        let port = crate::emulator_common::free_port();
        let child = Command::new(&bin)
            .args(["-H", "127.0.0.1", "-p", &port.to_string()])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("moto_server starts");
        let moto = Moto { child, port };
        let until = Instant::now() + Duration::from_secs(60);
        while Instant::now() < until {
            if moto.request("GET", "/", &[]).is_ok() {
                return moto;
            }
            std::thread::sleep(Duration::from_millis(200));
        }
        panic!("moto_server did not answer on 127.0.0.1:{port} within 60 s");
    }

    pub fn endpoint(&self) -> String {
        format!("http://127.0.0.1:{}", self.port)
    }

    /// One HTTP/1.1 request; returns the status and the body.
    pub fn request(
        &self,
        method: &str,
        path: &str,
        body: &[u8],
    ) -> std::io::Result<(u16, Vec<u8>)> {
        // moto does not check signatures, only whose the request is: an Authorization header
        // with the test's access key makes it the same account mlcp-audit uses.
        let headers = [
            (
                "Authorization".to_string(),
                "AWS4-HMAC-SHA256 Credential=testing/20260101/us-east-1/s3/aws4_request, SignedHeaders=host;x-amz-date, Signature=0".to_string(),
            ),
            ("x-amz-date".to_string(), "20260101T000000Z".to_string()),
        ];
        crate::emulator_common::http(self.port, method, path, &headers, body)
    }

    pub fn make_bucket(&self, bucket: &str) {
        let (st, body) = self.request("PUT", &format!("/{bucket}"), &[]).unwrap();
        assert_eq!(st, 200, "{}", String::from_utf8_lossy(&body));
    }

    pub fn put(&self, bucket: &str, key: &str, data: &[u8]) {
        let (st, body) = self
            .request("PUT", &format!("/{bucket}/{key}"), data)
            .unwrap();
        assert_eq!(st, 200, "{}", String::from_utf8_lossy(&body));
    }

    /// The object's bytes; `None` when absent.
    pub fn get(&self, bucket: &str, key: &str) -> Option<Vec<u8>> {
        let (st, body) = self
            .request("GET", &format!("/{bucket}/{key}"), &[])
            .unwrap();
        (st == 200).then_some(body)
    }

    /// The keys under `prefix` (ListObjectsV2, first 1,000), sorted.
    pub fn list(&self, bucket: &str, prefix: &str) -> Vec<String> {
        let (st, body) = self
            .request(
                "GET",
                &format!("/{bucket}?list-type=2&prefix={prefix}"),
                &[],
            )
            .unwrap();
        assert_eq!(st, 200, "{}", String::from_utf8_lossy(&body));
        let xml = String::from_utf8_lossy(&body);
        let mut keys: Vec<String> = xml
            .split("<Key>")
            .skip(1)
            .filter_map(|k| k.split("</Key>").next())
            .map(str::to_string)
            .collect();
        keys.sort();
        keys
    }

    /// Uploads every file under `dir` to `bucket/prefix/<relative path>`; returns the
    /// relative paths.
    pub fn put_dir(&self, bucket: &str, prefix: &str, dir: &Path) -> Vec<String> {
        let mut files = Vec::new();
        walk(dir, dir, &mut files);
        files.sort();
        for rel in &files {
            self.put(
                bucket,
                &format!("{prefix}/{rel}"),
                &std::fs::read(dir.join(rel)).unwrap(),
            );
        }
        files
    }

    /// An mlcp-audit command with the environment that points it at this server.
    pub fn command(&self) -> Command {
        let mut c = Command::new(env!("CARGO_BIN_EXE_mlcp-audit"));
        for (k, _) in std::env::vars_os() {
            if k.to_string_lossy().starts_with("AWS_") {
                c.env_remove(&k);
            }
        }
        c.env("AWS_ENDPOINT", self.endpoint())
            .env("AWS_ALLOW_HTTP", "true")
            .env("AWS_ACCESS_KEY_ID", "testing")
            .env("AWS_SECRET_ACCESS_KEY", FAKE_SECRET)
            .env("AWS_DEFAULT_REGION", "us-east-1")
            // Never the real instance metadata service: a closed port on loopback.
            .env("AWS_METADATA_ENDPOINT", "http://127.0.0.1:9")
            .env("NO_COLOR", "1")
            .stdin(Stdio::null());
        c
    }

    /// Runs `args`, checks nothing printed holds the fake secret, returns the output.
    pub fn run(&self, args: &[&str]) -> Output {
        let out = self.command().args(args).output().unwrap();
        assert_no_secret(&out.stdout, "stdout");
        assert_no_secret(&out.stderr, "stderr");
        out
    }
}

impl Drop for Moto {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

pub fn assert_no_secret(bytes: &[u8], what: &str) {
    assert!(
        !String::from_utf8_lossy(bytes).contains(FAKE_SECRET),
        "the secret appears in {what}"
    );
}

fn walk(root: &Path, dir: &Path, out: &mut Vec<String>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            walk(root, &p, out);
        } else {
            out.push(
                p.strip_prefix(root)
                    .unwrap()
                    .to_string_lossy()
                    .replace('\\', "/"),
            );
        }
    }
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// moto as one of the stores the shared storage suites run against
/// (tests/it/emulator_common.rs).
impl crate::emulator_common::LocalStore for Moto {
    const SCHEME: &'static str = "s3";
    fn make_bucket(&self, bucket: &str) {
        Moto::make_bucket(self, bucket)
    }
    fn put(&self, bucket: &str, key: &str, data: &[u8]) {
        Moto::put(self, bucket, key, data)
    }
    fn get(&self, bucket: &str, key: &str) -> Option<Vec<u8>> {
        Moto::get(self, bucket, key)
    }
    fn list(&self, bucket: &str, prefix: &str) -> Vec<String> {
        Moto::list(self, bucket, prefix)
    }
    fn command(&self) -> Command {
        Moto::command(self)
    }
}
