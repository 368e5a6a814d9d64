//! rosbag2's own MCAP test bags (ros2/rosbag2 test resources, vendored under
//! `tests/data/external/rosbag2`, see SOURCES.md) read by the real binary:
//! - `cat --json` decodes every message of every topic, and each one equals, field by field, what
//!   the independent `rosbags` Python decoder made of it (`scripts/rosbag2_expected.py`, run once;
//!   its outputs `*.rosbags.jsonl` are committed);
//! - `inspect --json` describes every bag (exit 0, no trajectory topics: a note) with the
//!   topics, types and counts that rosbags and the bag's own `metadata.yaml` give.

use crate::common;

use common::{stderr, stdout, Workdir};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::PathBuf;

const BAGS: &str = "tests/data/external/rosbag2";
/// rosbag2's bag for a wrong serialization format: its channels say `wrong_format`, not `cdr`.
/// rosbags decodes them as CDR anyway; we do not guess an encoding: `cat` skips them and says
/// why, `inspect` shows the encoding and no ROS 2 support.
const WRONG_FORMAT: &str = "wrong_rmw_test_0.mcap";

fn is_wrong_format(f: &std::path::Path) -> bool {
    f.file_name().is_some_and(|n| n == WRONG_FORMAT)
}

fn bags() -> Vec<PathBuf> {
    fn walk(d: &std::path::Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "mcap") {
                out.push(p);
            }
        }
    }
    let mut v = Vec::new();
    walk(&std::fs::canonicalize(BAGS).unwrap(), &mut v);
    v.sort();
    v
}

fn jsonl(text: &str) -> Vec<Value> {
    text.lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect()
}

/// Messages per topic as (log time, message), sorted by log time (stable).
fn by_topic(msgs: &[Value]) -> BTreeMap<String, Vec<(u64, Value)>> {
    let mut m: BTreeMap<String, Vec<(u64, Value)>> = BTreeMap::new();
    for v in msgs {
        let topic = v["topic"].as_str().unwrap().to_string();
        let t = v["log_time"].as_u64().unwrap();
        m.entry(topic).or_default().push((t, v["message"].clone()));
    }
    for v in m.values_mut() {
        v.sort_by_key(|(t, _)| *t);
    }
    m
}

/// The first place two decoded values differ, as a path, or `None`.
fn diff(a: &Value, b: &Value, path: &str) -> Option<String> {
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let kx: Vec<_> = x.keys().collect();
            let ky: Vec<_> = y.keys().collect();
            if kx != ky {
                return Some(format!("{path}: fields {kx:?} vs {ky:?}"));
            }
            x.iter()
                .find_map(|(k, v)| diff(v, &y[k], &format!("{path}.{k}")))
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => x
            .iter()
            .zip(y)
            .enumerate()
            .find_map(|(i, (p, q))| diff(p, q, &format!("{path}[{i}]"))),
        (Value::Number(x), Value::Number(y)) if x.is_f64() || y.is_f64() => {
            (x.as_f64() != y.as_f64()).then(|| format!("{path}: {x} vs {y}"))
        }
        _ => (a != b).then(|| format!("{path}: {a} vs {b}")),
    }
}

#[test]
fn every_message_decodes_as_rosbags_decodes_it() {
    let w = Workdir::new();
    let files = bags();
    assert_eq!(files.len(), 18, "{files:?}");
    let mut total = 0;
    for f in &files {
        let out = w.run(&["-q", "cat", "--json", f.to_str().unwrap()]);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}: {}",
            f.display(),
            stderr(&out)
        );
        let ours = jsonl(&stdout(&out));
        if is_wrong_format(f) {
            let out = w.run(&["cat", "--json", f.to_str().unwrap()]);
            assert!(ours.is_empty());
            assert!(
                stderr(&out).contains("message encoding `wrong_format` is not ROS 2 CDR"),
                "{}",
                stderr(&out)
            );
            continue;
        }
        for m in &ours {
            assert!(m["publish_time"].is_u64() && m["sequence"].is_u64(), "{m}");
        }
        let want_text = std::fs::read_to_string(format!("{}.rosbags.jsonl", f.display())).unwrap();
        let want = jsonl(&want_text);
        assert_eq!(ours.len(), want.len(), "{}", f.display());
        let (a, b) = (by_topic(&ours), by_topic(&want));
        assert_eq!(
            a.keys().collect::<Vec<_>>(),
            b.keys().collect::<Vec<_>>(),
            "{}",
            f.display()
        );
        for (topic, msgs) in &a {
            for (i, ((t1, m1), (t2, m2))) in msgs.iter().zip(&b[topic]).enumerate() {
                assert_eq!(t1, t2, "{} {topic} #{i}: log time", f.display());
                if let Some(d) = diff(m1, m2, "message") {
                    panic!("{} {topic} #{i}: {d}", f.display());
                }
            }
        }
        total += ours.len();
    }
    assert!(total > 8000, "{total}");
}

#[test]
fn cat_picks_topics_and_a_time_window() {
    let w = Workdir::new();
    let bag = std::fs::canonicalize(format!("{BAGS}/cdr_test/cdr_test_0.mcap")).unwrap();
    let bag = bag.to_str().unwrap();
    let out = w.run(&["cat", bag, "--json", "--topic", "/array_topic"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let msgs = jsonl(&stdout(&out));
    assert_eq!(msgs.len(), 4);
    assert!(msgs.iter().all(|m| m["topic"] == "/array_topic"));
    assert_eq!(msgs[0]["message"]["string_values"][0], "Complex Hello1");
    // The bag spans 0.151 s; the first 0.05 s hold fewer messages than the whole.
    let out = w.run(&["cat", bag, "--json", "--start", "0", "--end", "0.05"]);
    let early = jsonl(&stdout(&out));
    assert!(!early.is_empty() && early.len() < 7, "{}", early.len());
    // Text lines: log time, topic, [type], message.
    let out = w.run(&["cat", bag, "--topic", "/test_topic"]);
    let first = stdout(&out).lines().next().unwrap().to_string();
    assert!(
        first.contains(" /test_topic [test_msgs/msg/BasicTypes] {"),
        "{first}"
    );
    // A topic that is not there: an error naming the topics.
    let out = w.run(&["cat", bag, "--topic", "/nope"]);
    assert_ne!(out.status.code(), Some(0));
    assert!(stderr(&out).contains("/array_topic"), "{}", stderr(&out));
}

#[test]
fn inspect_matches_the_bags_own_statistics() {
    let w = Workdir::new();
    let mut with_metadata = 0;
    for f in bags() {
        let out = w.run(&["-q", "inspect", "--json", f.to_str().unwrap()]);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}: {}",
            f.display(),
            stderr(&out)
        );
        let rep: Value = serde_json::from_str(&stdout(&out)).unwrap();
        let rep = &rep[0];
        assert_eq!(rep["status"], "ok");
        assert!(rep["notes"][0]
            .as_str()
            .unwrap()
            .contains("no ego trajectory"));
        let d = &rep["mcap"];
        assert_eq!(d["profile"], "ros2");
        assert_eq!(d["file_size"], std::fs::metadata(&f).unwrap().len());
        let mut got = BTreeMap::new();
        for c in d["channels"].as_array().unwrap() {
            if is_wrong_format(&f) {
                assert_eq!(c["message_encoding"], "wrong_format");
                assert!(c["ros2"].is_null(), "{c}");
            } else {
                assert_eq!(c["message_encoding"], "cdr");
                assert_eq!(c["ros2"]["decodable"], true, "{c}");
            }
            got.insert(
                c["topic"].as_str().unwrap().to_string(),
                (c["message_type"].clone(), c["message_count"].clone()),
            );
        }
        let stats: Value = serde_json::from_str(
            &std::fs::read_to_string(format!("{}.stats.json", f.display())).unwrap(),
        )
        .unwrap();
        let want = |v: &Value| -> BTreeMap<String, (Value, Value)> {
            v["topics"]
                .as_object()
                .unwrap()
                .iter()
                .map(|(k, t)| (k.clone(), (t["type"].clone(), t["count"].clone())))
                .collect()
        };
        assert_eq!(got, want(&stats["rosbags"]), "{}: rosbags", f.display());
        if !stats["metadata_yaml"].is_null() {
            let m = &stats["metadata_yaml"];
            assert_eq!(got, want(m), "{}: metadata.yaml", f.display());
            assert_eq!(d["messages"], m["message_count"], "{}", f.display());
            with_metadata += 1;
        }
    }
    assert_eq!(with_metadata, 7);
}
