//! The MCAP conformance suite (foxglove/mcap `tests/conformance/data`, all 416 inputs with their
//! expected outputs, vendored under `tests/data/external/mcap-conformance`, see SOURCES.md) run
//! against our container reader: for every input, the records our walk yields (messages with
//! channel, sequence, log and publish time and data; schemas; channels; attachments; metadata)
//! equal the suite's expected JSON, and `inspect --json` describes every file (exit 0).
//! Every variant is read: chunked or not, message / chunk / attachment / metadata indexes,
//! statistics, repeated schemas and channels in the summary, summary offsets, padded records.

use crate::common;

use common::{stdout, Workdir};
use mcap::records::Record;
use mlcp_ingest::ros2::describe::describe;
use mlcp_ingest::ros2::records::{walk, Item};
use serde_json::{json, Value};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

const SUITE: &str = "tests/data/external/mcap-conformance";

fn inputs() -> Vec<PathBuf> {
    let mut v = Vec::new();
    for d in std::fs::read_dir(SUITE).unwrap() {
        let d = d.unwrap().path();
        if d.is_dir() {
            for f in std::fs::read_dir(&d).unwrap() {
                let f = f.unwrap().path();
                if f.extension().is_some_and(|e| e == "mcap") {
                    v.push(f);
                }
            }
        }
    }
    v.sort();
    v
}

/// A field of an expected record (`fields` is a list of [name, value] pairs).
fn field<'a>(rec: &'a Value, name: &str) -> &'a Value {
    rec["fields"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f[0] == name)
        .map(|f| &f[1])
        .unwrap_or_else(|| panic!("no field {name} in {rec}"))
}

fn bytes_json(b: &[u8]) -> Value {
    Value::Array(b.iter().map(|x| json!(x.to_string())).collect())
}

fn map_json(m: &BTreeMap<String, String>) -> Value {
    Value::Object(m.iter().map(|(k, v)| (k.clone(), json!(v))).collect())
}

/// The records of a kind the comparison covers, as the suite writes them (numbers as strings).
fn ours(data: &[u8]) -> Vec<(String, Value)> {
    let mut out = Vec::new();
    walk(data, |it| {
        let Item::Record { record, .. } = it else {
            return Ok(());
        };
        let rec = match record {
            Record::Message { header, data } => json!({
                "channel_id": header.channel_id.to_string(),
                "sequence": header.sequence.to_string(),
                "log_time": header.log_time.to_string(),
                "publish_time": header.publish_time.to_string(),
                "data": bytes_json(&data),
            }),
            Record::Schema { header, data } => json!({
                "id": header.id.to_string(), "name": header.name,
                "encoding": header.encoding, "data": bytes_json(&data),
            }),
            Record::Channel(c) => json!({
                "id": c.id.to_string(), "topic": c.topic,
                "message_encoding": c.message_encoding,
                "schema_id": c.schema_id.to_string(), "metadata": map_json(&c.metadata),
            }),
            Record::Attachment { header, data, .. } => json!({
                "name": header.name, "media_type": header.media_type,
                "log_time": header.log_time.to_string(),
                "create_time": header.create_time.to_string(), "data": bytes_json(&data),
            }),
            Record::Metadata(m) => json!({"name": m.name, "metadata": map_json(&m.metadata)}),
            _ => return Ok(()),
        };
        let kind = match rec.get("channel_id") {
            Some(_) => "Message",
            None if rec.get("topic").is_some() => "Channel",
            None if rec.get("media_type").is_some() => "Attachment",
            None if rec.get("encoding").is_some() => "Schema",
            None => "Metadata",
        };
        out.push((kind.to_string(), rec));
        Ok(())
    })
    .unwrap_or_else(|e| panic!("our reader failed: {e}"));
    out
}

/// The suite's records of those kinds, in file order.
fn expected(json_path: &Path) -> Vec<(String, Value)> {
    let v: Value = serde_json::from_str(&std::fs::read_to_string(json_path).unwrap()).unwrap();
    let kinds = ["Message", "Schema", "Channel", "Attachment", "Metadata"];
    v["records"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| kinds.contains(&r["type"].as_str().unwrap()))
        .map(|r| {
            let obj = r["fields"]
                .as_array()
                .unwrap()
                .iter()
                .map(|f| (f[0].as_str().unwrap().to_string(), f[1].clone()))
                .collect::<serde_json::Map<_, _>>();
            (r["type"].as_str().unwrap().to_string(), Value::Object(obj))
        })
        .collect()
}

#[test]
fn the_vendored_suite_is_the_published_one() {
    let sums = std::fs::read_to_string(Path::new(SUITE).join("SHA256SUMS")).unwrap();
    let mut n = 0;
    for line in sums.lines() {
        let (want, name) = line.split_once("  ").unwrap();
        let data = std::fs::read(Path::new(SUITE).join(name)).unwrap();
        let got = format!("{:x}", Sha256::digest(&data));
        assert_eq!(got, want, "{name} differs from the suite's Git LFS object");
        n += 1;
    }
    assert_eq!(n, 416);
    assert_eq!(inputs().len(), 416);
}

#[test]
fn every_input_reads_as_the_suite_expects() {
    let files = inputs();
    assert_eq!(files.len(), 416);
    let mut messages = 0;
    for f in &files {
        let data = std::fs::read(f).unwrap();
        let want = expected(&f.with_extension("json"));
        let got = ours(&data);
        assert_eq!(got, want, "{}", f.display());
        messages += got.iter().filter(|(k, _)| k == "Message").count();
        // The description agrees with the file's own Statistics record, where it has one.
        let desc = describe(&data).unwrap();
        let all: Value =
            serde_json::from_str(&std::fs::read_to_string(f.with_extension("json")).unwrap())
                .unwrap();
        for st in all["records"].as_array().unwrap() {
            if st["type"] == "Statistics" {
                let count = field(st, "message_count").as_str().unwrap();
                assert_eq!(desc.messages.to_string(), count, "{}", f.display());
                let chunks = field(st, "chunk_count").as_str().unwrap();
                assert_eq!(desc.chunks.to_string(), chunks, "{}", f.display());
                let att = field(st, "attachment_count").as_str().unwrap();
                assert_eq!(desc.attachments.to_string(), att, "{}", f.display());
            }
        }
    }
    // 128 OneMessage-like variants of 1 message, TenMessages' of 10, ...: the suite has messages.
    assert!(messages > 1000, "{messages}");
}

#[test]
fn inspect_describes_every_input() {
    let w = Workdir::new();
    let suite = std::fs::canonicalize(SUITE).unwrap();
    let out = w.run(&["-q", "inspect", "--json", suite.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", common::stderr(&out));
    let reports: Value = serde_json::from_str(&stdout(&out)).unwrap();
    let reports = reports.as_array().unwrap();
    let mcaps: Vec<&Value> = reports
        .iter()
        .filter(|r| r["path"].as_str().unwrap().ends_with(".mcap"))
        .collect();
    assert_eq!(mcaps.len(), 416);
    for r in mcaps {
        assert_eq!(r["status"], "ok", "{r}");
        assert!(r["notes"][0]
            .as_str()
            .unwrap()
            .contains("no ego trajectory"));
        let name = r["path"].as_str().unwrap();
        let want = if name.contains("TenMessages") {
            10
        } else if name.contains("OneMessage") || name.contains("OneSchemaless") {
            1
        } else {
            0
        };
        assert_eq!(r["mcap"]["messages"], want, "{name}");
        if want > 0 {
            let ch = &r["mcap"]["channels"][0];
            assert_eq!(ch["topic"], "example");
            assert_eq!(ch["message_count"], want);
        }
    }
}
