//! `annotate LOG.mcap --scan DIR -o OUT.mcap` through the real binary on the bundled sample
//! logs: every original message is in the copy unchanged (channel, sequence, times, bytes, in
//! order) with the metadata records, the added channels hold one log line per alert and
//! collision at the scan's absolute times, the pair's states and boxes; the copy is read back
//! with the mcap crate and (an ignored test CI runs) with the Python reference reader; bad
//! inputs are errors naming the problem.

use crate::common::{csv_rows, stderr, Workdir};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const LOG: &str = "sample_logs/mcap/cut_in_collision_7.mcap";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A scan of `sample_logs/` with the TTC rule, run once (from the repository, so `log` names
/// are `sample_logs/…`), kept for the tests of this file.
fn scan_dir() -> &'static Path {
    static SCAN: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    let (_, p) = SCAN.get_or_init(|| {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("scan");
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_mlcp-audit"))
            .args(["-q", "scan", "sample_logs", "--ttc", "2.5", "--out"])
            .arg(&out)
            .current_dir(root())
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
        (tmp, out)
    });
    p
}

/// Runs `annotate` from the repository folder.
fn annotate(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_mlcp-audit"))
        .arg("annotate")
        .args(args)
        .current_dir(root())
        .output()
        .unwrap()
}

type Msg = (String, u32, u64, u64, Vec<u8>);
/// A metadata record: name and map.
type Meta = (String, BTreeMap<String, String>);

/// Every message of an MCAP file in file order, and its metadata records.
fn read(path: &Path) -> (Vec<Msg>, Vec<Meta>) {
    let bytes = std::fs::read(path).unwrap();
    let msgs = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            (
                m.channel.topic.clone(),
                m.sequence,
                m.log_time,
                m.publish_time,
                m.data.to_vec(),
            )
        })
        .collect();
    let mut meta = Vec::new();
    for rec in mcap::read::LinearReader::new(&bytes).unwrap() {
        if let mcap::records::Record::Metadata(m) = rec.unwrap() {
            meta.push((m.name, m.metadata));
        }
    }
    (msgs, meta)
}

fn json_of(m: &Msg) -> serde_json::Value {
    serde_json::from_slice(&m.4).unwrap()
}

/// The digest `tests/python/read_annotated.py` prints for the original messages.
fn original_digest(msgs: &[Msg]) -> String {
    let mut h = Sha256::new();
    for (topic, seq, log_time, publish_time, data) in msgs {
        h.update(topic.as_bytes());
        h.update(seq.to_le_bytes());
        h.update(log_time.to_le_bytes());
        h.update(publish_time.to_le_bytes());
        h.update(data);
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

#[test]
fn the_copy_keeps_every_record_and_adds_the_findings() {
    let w = Workdir::new();
    let out = w.path("annotated.mcap");
    let o = annotate(&[
        LOG,
        "--scan",
        scan_dir().to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (orig, orig_meta) = read(&root().join(LOG));
    let (copy, copy_meta) = read(&out);
    let (added, kept): (Vec<Msg>, Vec<Msg>) = copy
        .into_iter()
        .partition(|m| m.0.starts_with("/mlcp_audit/"));
    assert_eq!(kept.len(), orig.len());
    assert!(kept == orig, "the original messages differ in the copy");
    assert_eq!(copy_meta, orig_meta);
    assert!(!orig_meta.is_empty(), "the sample log has its ego metadata");
    // One log line per alert and collision of this log, at the scan's absolute times.
    let events: Vec<_> = csv_rows(&std::fs::read_to_string(scan_dir().join("events.csv")).unwrap())
        .into_iter()
        .filter(|e| e["log"] == LOG && (e["kind"] == "alert" || e["kind"] == "collision"))
        .collect();
    assert!(events.iter().any(|e| e["kind"] == "collision"));
    let lines: Vec<&Msg> = added
        .iter()
        .filter(|m| m.0 == "/mlcp_audit/events")
        .collect();
    assert_eq!(lines.len(), events.len());
    let start = orig.iter().map(|m| m.2).min().unwrap();
    for e in &events {
        let (t, level) = match e["kind"].as_str() {
            "collision" => (&e["collision_t"], 4),
            _ => (&e["start_t"], 3),
        };
        let ns = start + (t.parse::<f64>().unwrap() * 1e9).round() as u64;
        let line = lines
            .iter()
            .find(|m| m.2 == ns)
            .unwrap_or_else(|| panic!("no log line at {ns} for {e:?}"));
        let v = json_of(line);
        assert_eq!(v["level"], level);
        let text = v["message"].as_str().unwrap();
        assert!(text.contains(&e["rule"]), "{text}");
        assert!(text.contains(&format!("other {}", e["other_id"])), "{text}");
    }
    // States and boxes at the same trace points, in time order; the boxes of both vehicles.
    let states: Vec<&Msg> = added
        .iter()
        .filter(|m| m.0 == "/mlcp_audit/state")
        .collect();
    let boxes: Vec<&Msg> = added
        .iter()
        .filter(|m| m.0 == "/mlcp_audit/boxes")
        .collect();
    assert!(states.len() >= 10 && states.len() == boxes.len());
    assert!(states.windows(2).all(|p| p[0].2 <= p[1].2));
    let seen: Vec<String> = states
        .iter()
        .map(|m| json_of(m)["state"].as_str().unwrap().to_string())
        .collect();
    for s in ["alert", "collision"] {
        assert!(seen.iter().any(|x| x == s), "{s} missing in {seen:?}");
    }
    let last = json_of(boxes.last().unwrap());
    let ents = last["entities"].as_array().unwrap();
    assert_eq!(ents.len(), 2);
    assert!(ents
        .iter()
        .all(|e| e["cubes"][0]["size"]["x"].as_f64().unwrap() > 1.0));
    assert!(
        ents.iter().any(|e| e["texts"][0]["text"]
            .as_str()
            .is_some_and(|t| t.contains("at fault"))),
        "the at-fault rule is written over a vehicle: {last}"
    );
    // The copy is itself a log the scan reads the same.
    let again = w.run(&[
        "-q",
        "scan",
        out.to_str().unwrap(),
        "--ttc",
        "2.5",
        "--out",
        "again",
    ]);
    assert_eq!(again.status.code(), Some(3), "{}", stderr(&again));
    let n = csv_rows(&std::fs::read_to_string(w.path("again/events.csv")).unwrap())
        .iter()
        .filter(|e| e["kind"] == "alert" || e["kind"] == "collision")
        .count();
    assert_eq!(n, events.len());
}

#[test]
fn bad_inputs_are_named() {
    let w = Workdir::new();
    let scan = scan_dir().to_str().unwrap();
    let out = w.path("x.mcap");
    let out = out.to_str().unwrap();
    let fails = |args: &[&str], want: &str| {
        let o = annotate(args);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{args:?}: {}", stderr(&o));
        assert!(!Path::new(out).exists(), "{args:?} left an output");
    };
    // Not MCAP.
    fails(
        &[
            "sample_logs/csv/cut_in_collision_9.csv",
            "--scan",
            scan,
            "-o",
            out,
        ],
        "is not an MCAP file",
    );
    // A log the scan did not read.
    let other = w.path("elsewhere/unrelated.mcap");
    std::fs::create_dir_all(other.parent().unwrap()).unwrap();
    std::fs::copy(root().join(LOG), &other).unwrap();
    fails(
        &[other.to_str().unwrap(), "--scan", scan, "-o", out],
        "did not scan",
    );
    // Same file name, other content: the scan's record of the log does not match.
    let imposter = w.path("elsewhere/cut_in_collision_7.mcap");
    std::fs::copy(
        root().join("sample_logs/mcap/ego_rear_end_7.mcap"),
        &imposter,
    )
    .unwrap();
    fails(
        &[imposter.to_str().unwrap(), "--scan", scan, "-o", out],
        "not the same log",
    );
    // Not a scan folder.
    fails(&[LOG, "--scan", "no/such/scan", "-o", out], "no/such/scan");
    // A truncated copy of the log.
    let bytes = std::fs::read(root().join(LOG)).unwrap();
    let cut = w.path("elsewhere2/cut_in_collision_7.mcap");
    std::fs::create_dir_all(cut.parent().unwrap()).unwrap();
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    fails(
        &[cut.to_str().unwrap(), "--scan", scan, "-o", out],
        "cut_in_collision_7.mcap",
    );
    // The output is the log itself.
    let o = annotate(&[LOG, "--scan", scan, "-o", LOG]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("is the log itself"), "{}", stderr(&o));
    assert_eq!(std::fs::read(root().join(LOG)).unwrap(), bytes);
}

/// The reference Python reader (`mcap`, pinned in `tests/python/requirements.txt`) reads the
/// copy: the same original messages (by digest), the three added channels with their Foxglove
/// schema names and JSON encoding, valid JSON in log-time order, the metadata. `.ci/run` runs it
/// with `MLCP_MCAP_PYTHON` set to a venv with the pinned reader.
#[test]
#[ignore = "needs the pinned Python mcap reader: MLCP_MCAP_PYTHON=venv/bin/python (.ci/run sets it)"]
fn the_python_reference_reader_reads_the_copy() {
    let python = std::env::var_os("MLCP_MCAP_PYTHON").expect(
        "MLCP_MCAP_PYTHON is not set: python3 -m venv V && V/bin/pip install -r tests/python/requirements.txt",
    );
    let w = Workdir::new();
    let out = w.path("annotated.mcap");
    let o = annotate(&[
        LOG,
        "--scan",
        scan_dir().to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let py = std::process::Command::new(python)
        .arg(root().join("tests/python/read_annotated.py"))
        .arg(&out)
        .output()
        .unwrap();
    assert!(py.status.success(), "{}", stderr(&py));
    let v: serde_json::Value = serde_json::from_slice(&py.stdout).unwrap();
    let (orig, _) = read(&root().join(LOG));
    assert_eq!(v["original_sha256"], original_digest(&orig));
    for (topic, schema) in [
        ("/mlcp_audit/events", "foxglove.Log"),
        ("/mlcp_audit/state", "mlcp_audit.PairState"),
        ("/mlcp_audit/boxes", "foxglove.SceneUpdate"),
    ] {
        assert_eq!(v["kinds"][topic][0], schema);
        assert_eq!(v["kinds"][topic][1], "jsonschema");
        assert_eq!(v["kinds"][topic][2], "json");
        assert!(v["counts"][topic].as_u64().unwrap() >= 2, "{topic}: {v}");
        assert_eq!(v["ordered"][topic], true, "{topic}");
    }
    assert_eq!(v["metadata"], serde_json::json!(["mlcp_audit.ego"]));
}
