//! What the object-storage suites share (tests/it/storage_s3.rs against moto,
//! tests/it/storage_azure.rs against Azurite, tests/it/storage_gcs.rs against
//! gcp-storage-emulator): a small HTTP/1.1 client for the tests'
//! own set-up calls, [`LocalStore`] (what each local server offers the tests: make a bucket, put,
//! get and list objects, and the environment that points mlcp-audit at it, with a fake secret in
//! it), and the test bodies every suite runs: a prefix scan
//! equals the scan of the same files on disk; a killed sharded scan, rerun, ends as an
//! uninterrupted one with each input once in the manifest; a missing bucket, prefix or object is
//! an error naming the location; MCAP objects are read by ranges.
#![allow(dead_code)]

use crate::s3_common::FAKE_SECRET;
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::Arc;
use std::time::{Duration, Instant};

pub fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

pub fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free port on 127.0.0.1")
}

/// One HTTP/1.1 request to 127.0.0.1:`port` (`path` with its query string); returns the status
/// and the body (de-chunked).
pub fn http(
    port: u16,
    method: &str,
    path: &str,
    headers: &[(String, String)],
    body: &[u8],
) -> std::io::Result<(u16, Vec<u8>)> {
    let mut s = TcpStream::connect(("127.0.0.1", port))?;
    s.set_read_timeout(Some(Duration::from_secs(60)))?;
    let mut head = format!(
        "{method} {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Length: {}\r\nConnection: close\r\n",
        body.len()
    );
    for (k, v) in headers {
        head.push_str(&format!("{k}: {v}\r\n"));
    }
    head.push_str("\r\n");
    s.write_all(head.as_bytes())?;
    s.write_all(body)?;
    let mut resp = Vec::new();
    s.read_to_end(&mut resp)?;
    let end = resp
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .ok_or_else(|| std::io::Error::other("no HTTP header end"))?;
    let head = String::from_utf8_lossy(&resp[..end]).to_ascii_lowercase();
    let status: u16 = head
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .ok_or_else(|| std::io::Error::other("no status"))?;
    let mut body = resp[end + 4..].to_vec();
    if head.contains("transfer-encoding: chunked") {
        body = dechunk(&body);
    }
    Ok((status, body))
}

fn dechunk(mut b: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    while let Some(i) = b.windows(2).position(|w| w == b"\r\n") {
        let n = usize::from_str_radix(String::from_utf8_lossy(&b[..i]).trim(), 16).unwrap_or(0);
        if n == 0 {
            break;
        }
        out.extend_from_slice(&b[i + 2..i + 2 + n]);
        b = &b[i + 2 + n + 2..];
    }
    out
}

/// The texts between `<tag>` and `</tag>` in an XML answer, in order.
pub fn xml_values(xml: &str, tag: &str) -> Vec<String> {
    let (open, close) = (format!("<{tag}>"), format!("</{tag}>"));
    xml.split(&open)
        .skip(1)
        .filter_map(|k| k.split(&close).next())
        .map(|k| k.replace("&amp;", "&"))
        .collect()
}

/// Waits (at most 60 s) until `answers` is true.
pub fn wait_until(what: &str, mut answers: impl FnMut() -> bool) {
    let until = Instant::now() + Duration::from_secs(60);
    while Instant::now() < until {
        if answers() {
            return;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    panic!("{what} did not answer within 60 s");
}

/// A local object store the tests run mlcp-audit against.
pub trait LocalStore {
    /// The URL scheme: `s3`, `az` or `gs`.
    const SCHEME: &'static str;
    fn make_bucket(&self, bucket: &str);
    fn put(&self, bucket: &str, key: &str, data: &[u8]);
    /// The object's bytes; `None` when absent.
    fn get(&self, bucket: &str, key: &str) -> Option<Vec<u8>>;
    /// The keys under `prefix`, sorted.
    fn list(&self, bucket: &str, prefix: &str) -> Vec<String>;
    /// An mlcp-audit command with the environment (only that) pointing it at this store.
    fn command(&self) -> Command;
    /// What must never appear in anything mlcp-audit prints or writes: the fake secret, as the
    /// environment holds it.
    fn secrets(&self) -> Vec<String> {
        vec![FAKE_SECRET.to_string()]
    }

    /// `SCHEME://bucket/key`.
    fn url(&self, bucket: &str, key: &str) -> String {
        format!("{}://{bucket}/{key}", Self::SCHEME)
    }

    fn assert_no_secret(&self, bytes: &[u8], what: &str) {
        let text = String::from_utf8_lossy(bytes);
        for s in self.secrets() {
            assert!(!text.contains(&s), "the secret appears in {what}");
        }
    }

    /// Runs `args`, checks nothing printed holds the secret, returns the output.
    fn run(&self, args: &[&str]) -> Output {
        let out = self
            .command()
            .args(args)
            .stdin(Stdio::null())
            .output()
            .unwrap();
        self.assert_no_secret(&out.stdout, "stdout");
        self.assert_no_secret(&out.stderr, "stderr");
        out
    }

    /// Uploads every file under `dir` to `bucket/prefix/<relative path>`; returns the relative
    /// paths.
    fn put_dir(&self, bucket: &str, prefix: &str, dir: &Path) -> Vec<String> {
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

    /// The lines of a manifest object (none when absent).
    fn manifest_lines(&self, bucket: &str, key: &str) -> Vec<serde_json::Value> {
        let text = self.get(bucket, key).unwrap_or_default();
        String::from_utf8_lossy(&text)
            .lines()
            .filter(|l| !l.trim().is_empty())
            .map(|l| serde_json::from_str(l).unwrap())
            .collect()
    }

    /// The one-line objects a sharded scan into object storage writes under
    /// `<out>/journal/<part>/` before it folds them into `<out>/manifest/<part>.jsonl`.
    fn pending_lines(&self, bucket: &str, out: &str, part: &str) -> Vec<serde_json::Value> {
        self.list(bucket, &format!("{out}/journal/{part}/"))
            .iter()
            .flat_map(|k| self.manifest_lines(bucket, k))
            .collect()
    }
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

/// `sample_logs/` and four SUMO validation bags in a temporary folder (the local twin of the
/// prefix).
fn inputs() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    copy_dir(&repo("sample_logs"), dir.path());
    let sumo = dir.path().join("sumo");
    std::fs::create_dir_all(&sumo).unwrap();
    for f in [
        "cut_in_collision_13.mcap",
        "ordinary_10.mcap",
        "pushed_cut_in_collision_02.mcap",
        "close_pass_near_miss_04.mcap",
    ] {
        std::fs::copy(repo("validation/sumo/reported/mcap").join(f), sumo.join(f)).unwrap();
    }
    dir
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        let dest = to.join(p.file_name().unwrap());
        if p.is_dir() {
            copy_dir(&p, &dest);
        } else {
            std::fs::copy(&p, &dest).unwrap();
        }
    }
}

/// The events of scan outputs as CSV, one row per event in (log, event) order, with `log`
/// names relative to `strip`.
fn events_csv<S: LocalStore>(s: &S, over: &[&str], strip: &str) -> String {
    let mut args = vec![
        "-q",
        "sql",
        "SELECT log, event, ego_id, other_id, kind, start_t, end_t, peak_score, collision_t, lead_time_s, at_fault, rule FROM events ORDER BY log, event",
        "--format",
        "csv",
        "--over",
    ];
    args.extend_from_slice(over);
    let o = s.run(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    stdout(&o).replace(strip, "")
}

/// A prefix scan (outputs local) equals the scan of the same files on disk, event for event;
/// sharded into the bucket, `sql` and `report` over the outputs there give the same events and
/// counts as over the local scan; nothing printed or written holds the secret.
pub fn a_prefix_scan_equals_the_scan_of_the_same_files_on_disk<S: LocalStore>(s: &S) {
    s.make_bucket("fleet");
    let dir = inputs();
    let files = s.put_dir("fleet", "in", dir.path());
    assert!(files.len() > 20);
    let out = tempfile::tempdir().unwrap();
    let local_in = format!("{}/", dir.path().display());
    let local_out = out.path().join("local");
    let disk = s.run(&[
        "-q",
        "scan",
        &local_in,
        "--out",
        local_out.to_str().unwrap(),
    ]);
    assert_eq!(disk.status.code(), Some(3), "{}", stderr(&disk));
    // Plain layout, outputs to a local folder.
    let prefix = s.url("fleet", "in/");
    let remote_out = out.path().join("remote");
    let remote = s.run(&["-q", "scan", &prefix, "--out", remote_out.to_str().unwrap()]);
    assert_eq!(remote.status.code(), Some(3), "{}", stderr(&remote));
    let read = |p: &Path| std::fs::read_to_string(p).unwrap();
    let disk_events = read(&local_out.join("events.csv")).replace(&local_in, "");
    let remote_events = read(&remote_out.join("events.csv")).replace(&prefix, "");
    assert!(disk_events.lines().count() > 10, "{disk_events}");
    assert_eq!(disk_events, remote_events);
    for f in ["events.csv", "logs.csv", "summary.json"] {
        s.assert_no_secret(read(&remote_out.join(f)).as_bytes(), f);
    }
    // Sharded, outputs to the bucket; `sql` and `report` read them there.
    let sharded = s.url("fleet", "out");
    for shard in ["0/2", "1/2"] {
        let o = s.run(&[
            "-q",
            "scan",
            &s.url("fleet", "in"),
            "--shard",
            shard,
            "--out",
            &sharded,
        ]);
        assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stderr(&o));
    }
    let local_sql = events_csv(s, &[local_out.to_str().unwrap()], &local_in);
    let sharded_sql = events_csv(s, &[&sharded], &prefix);
    assert_eq!(local_sql, sharded_sql);
    let r = s.run(&["-q", "report", &sharded, "--out", &s.url("fleet", "report")]);
    assert!(r.status.success(), "{}", stderr(&r));
    let report: serde_json::Value = serde_json::from_slice(
        &s.get("fleet", "report/report.json")
            .expect("report.json in the bucket"),
    )
    .unwrap();
    let local_r = s.run(&[
        "-q",
        "report",
        local_out.to_str().unwrap(),
        "--out",
        out.path().join("rep").to_str().unwrap(),
    ]);
    assert!(local_r.status.success(), "{}", stderr(&local_r));
    let local_report: serde_json::Value =
        serde_json::from_str(&read(&out.path().join("rep/report.json"))).unwrap();
    assert_eq!(report["fleet"]["counts"], local_report["fleet"]["counts"]);
    // Exposure is a sum of the same numbers in another order (shard by shard).
    for (k, v) in local_report["fleet"]["exposure"].as_object().unwrap() {
        let (a, b) = (
            v.as_f64().unwrap(),
            report["fleet"]["exposure"][k].as_f64().unwrap(),
        );
        assert!((a - b).abs() <= 1e-9 * a.abs().max(1.0), "{k}: {a} vs {b}");
    }
    for key in [
        "out/manifest/part-0000-of-0002.jsonl",
        "out/summary/part-0001-of-0002.json",
        "report/report.json",
    ] {
        s.assert_no_secret(&s.get("fleet", key).unwrap(), key);
    }
}

/// A sharded scan killed after a few inputs, rerun, skips what it had done, scans the rest and
/// ends with each input once in the manifest and the events of an uninterrupted scan; a third
/// run skips everything, and a changed object is scanned again.
pub fn a_killed_scan_rerun_ends_as_an_uninterrupted_one_with_no_log_twice<S: LocalStore>(s: &S) {
    s.make_bucket("fleet");
    let n_logs = s
        .put_dir("fleet", "many", &repo("validation/sumo/reported/mcap"))
        .len();
    assert!(n_logs >= 40);
    let input = s.url("fleet", "many");
    let args = [
        "-q",
        "scan",
        input.as_str(),
        "--shard",
        "0/1",
        "--jobs",
        "1",
        "--out",
    ];
    let killed = s.url("fleet", "killed");
    let mut child = s
        .command()
        .args(args)
        .arg(&killed)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let key = "killed/manifest/part-0000-of-0001.jsonl";
    let part = "part-0000-of-0001";
    // Each input done is one PUT of a one-line object (not the manifest written whole again).
    let done =
        || s.manifest_lines("fleet", key).len() + s.pending_lines("fleet", "killed", part).len();
    let until = Instant::now() + Duration::from_secs(300);
    while done() < 3 {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the scan ended before it could be killed"
        );
        assert!(Instant::now() < until, "no manifest lines within 300 s");
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(
        child.try_wait().unwrap().is_none(),
        "the scan ended before it could be killed"
    );
    child.kill().unwrap();
    child.wait().unwrap();
    let done_before = done();
    assert!(
        !s.pending_lines("fleet", "killed", part).is_empty(),
        "a killed scan's newest lines are pending objects"
    );
    assert!(
        done_before >= 3 && done_before < n_logs,
        "{done_before} of {n_logs}"
    );
    assert!(s
        .get("fleet", "killed/events/part-0000-of-0001.parquet")
        .is_none());
    let rerun = s.run(&[&args[..], &[killed.as_str()]].concat());
    assert_eq!(rerun.status.code(), Some(3), "{}", stderr(&rerun));
    let said = stdout(&rerun);
    assert!(
        said.contains(&format!("{n_logs} inputs; {done_before} already done")),
        "{said}"
    );
    let lines = s.manifest_lines("fleet", key);
    assert!(
        s.pending_lines("fleet", "killed", part).is_empty(),
        "the finished rerun folded every pending line into the manifest and deleted it"
    );
    let mut locs: Vec<&str> = lines
        .iter()
        .map(|l| l["location"].as_str().unwrap())
        .collect();
    locs.sort_unstable();
    let before = locs.len();
    locs.dedup();
    assert_eq!(before, locs.len(), "a log twice in the manifest");
    assert_eq!(locs.len(), n_logs);
    assert!(lines
        .iter()
        .all(|l| l["status"] == "ok" && l["content_id"].as_str().unwrap().starts_with("etag:")));
    let clean = s.url("fleet", "clean");
    let o = s.run(&[&args[..], &[clean.as_str()]].concat());
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert_eq!(events_csv(s, &[&killed], ""), events_csv(s, &[&clean], ""));
    // A third run skips everything; a changed object is scanned again.
    let again = s.run(&[&args[..], &[killed.as_str()]].concat());
    assert!(
        stdout(&again).contains(&format!("{n_logs} already done")),
        "{}",
        stdout(&again)
    );
    let bucket_url = s.url("fleet", "");
    let key_of = |l: &serde_json::Value| {
        l["location"]
            .as_str()
            .unwrap()
            .trim_start_matches(&bucket_url)
            .to_string()
    };
    let other = s.get("fleet", &key_of(&lines[1])).unwrap();
    s.put("fleet", &key_of(&lines[0]), &other);
    let changed = s.run(&[&args[..], &[killed.as_str()]].concat());
    assert!(
        stdout(&changed).contains(&format!("{} already done", n_logs - 1)),
        "{}",
        stdout(&changed)
    );
}

/// A missing bucket, an empty prefix and a missing object each stop the command (exit 1) with
/// an error that names the location (and, for the bucket, the server's `bucket_error` code),
/// never a panic; with the same environment the existing prefix scans.
pub fn a_missing_bucket_or_object_is_an_error_naming_the_location<S: LocalStore>(
    s: &S,
    bucket_error: &str,
) {
    s.make_bucket("fleet");
    s.put(
        "fleet",
        "in/a.mcap",
        &std::fs::read(repo("sample_logs/mcap/cut_in_collision_7.mcap")).unwrap(),
    );
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().to_str().unwrap();
    let no_bucket = s.url("no-such-bucket", "logs");
    let o = s.run(&["-q", "scan", &format!("{no_bucket}/"), "--out", out]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert_eq!(e.trim_end().lines().count(), 1, "one line: {e}");
    assert!(e.contains(&no_bucket) && e.contains(bucket_error), "{e}");
    let cases: [(Vec<String>, String); 4] = [
        (
            vec!["scan".into(), s.url("fleet", "nothing-here/")],
            s.url("fleet", "nothing-here"),
        ),
        (
            vec!["scan".into(), s.url("fleet", "in/missing.mcap")],
            s.url("fleet", "in/missing.mcap"),
        ),
        (
            vec![
                "convert".into(),
                s.url("fleet", "in/missing.mcap"),
                "-o".into(),
                tmp.path().join("x.parquet").to_string_lossy().into(),
            ],
            s.url("fleet", "in/missing.mcap"),
        ),
        (
            vec![
                "report".into(),
                s.url("fleet", "nothing-here"),
                "--out".into(),
                s.url("fleet", "r"),
            ],
            s.url("fleet", "nothing-here"),
        ),
    ];
    for (args, location) in cases {
        let mut a = vec!["-q"];
        a.extend(args.iter().map(String::as_str));
        if a[1] == "scan" {
            a.extend(["--out", out]);
        }
        let o = s.run(&a);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{a:?}: {e}");
        assert!(e.contains(&location), "{a:?}: {e}");
        assert!(!e.contains("panicked"), "{a:?}: {e}");
    }
    // The same environment reads the prefix that is there: the errors were the locations.
    let ok = s.run(&[
        "-q",
        "scan",
        &s.url("fleet", "in/"),
        "--out",
        tmp.path().join("ok").to_str().unwrap(),
    ]);
    assert_eq!(ok.status.code(), Some(3), "{}", stderr(&ok));
}

/// `bag` rewritten with a `/camera` topic of 8 KiB messages in bursts (20 after every 50
/// messages), in chunks of 32 KiB: most of the object is chunks the scan does not need.
fn with_camera(bag: &[u8]) -> Vec<u8> {
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .chunk_size(Some(32 * 1024))
        .create(std::io::Cursor::new(Vec::new()))
        .unwrap();
    let camera = Arc::new(mcap::Channel {
        id: 0,
        topic: "/camera".into(),
        schema: None,
        message_encoding: "raw".into(),
        metadata: BTreeMap::new(),
    });
    // Incompressible (as images are): a pseudo-random byte sequence.
    let mut x = 0x9E37_79B9_7F4A_7C15u64;
    let blob: Vec<u8> = (0..8192)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x as u8
        })
        .collect();
    let mut seq = 0;
    for (i, m) in mcap::MessageStream::new(bag).unwrap().enumerate() {
        let m = m.unwrap();
        w.write(&m).unwrap();
        if i % 50 == 49 {
            for _ in 0..20 {
                seq += 1;
                w.write(&mcap::Message {
                    channel: camera.clone(),
                    sequence: seq,
                    log_time: m.log_time,
                    publish_time: m.log_time,
                    data: Cow::Borrowed(&blob),
                })
                .unwrap();
            }
        }
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

/// An MCAP object scans as the same file on disk while less than half of it is fetched (the
/// server answers byte ranges).
pub fn mcap_objects_are_read_by_ranges_not_whole<S: LocalStore>(s: &S) {
    s.make_bucket("fleet");
    let bag =
        with_camera(&std::fs::read(repo("sample_logs/mcap/cut_in_collision_7.mcap")).unwrap());
    let size = bag.len() as u64;
    s.put("fleet", "cam/cut_in.mcap", &bag);
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("cut_in.mcap"), &bag).unwrap();
    let local = s.run(&[
        "-q",
        "scan",
        dir.path().join("cut_in.mcap").to_str().unwrap(),
        "--out",
        dir.path().join("l").to_str().unwrap(),
    ]);
    assert_eq!(local.status.code(), Some(3), "{}", stderr(&local));
    let remote = s.run(&[
        "-q",
        "scan",
        &s.url("fleet", "cam/cut_in.mcap"),
        "--out",
        dir.path().join("r").to_str().unwrap(),
    ]);
    assert_eq!(remote.status.code(), Some(3), "{}", stderr(&remote));
    let read = |p: &str| std::fs::read_to_string(dir.path().join(p)).unwrap();
    assert_eq!(
        read("l/events.csv").replace(&format!("{}/", dir.path().display()), ""),
        read("r/events.csv").replace(&s.url("fleet", "cam/"), "")
    );
    let summary: serde_json::Value = serde_json::from_str(&read("r/summary.json")).unwrap();
    let fetched = summary["timing"]["bytes_fetched_from_storage"]
        .as_u64()
        .unwrap();
    eprintln!("fetched {fetched} of {size} bytes");
    assert!(
        fetched > 0 && (fetched as f64) < 0.5 * size as f64,
        "fetched {fetched} of {size} bytes"
    );
}
