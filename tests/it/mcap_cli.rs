//! The real binary on ROS 2 bags: `inspect --json` reports the bag's topics and actors,
//! `convert` turns a bag into the canonical table with the same values, topic flags are honoured,
//! and a damaged bag among good ones gives exit code 4 with the file named.

use mlcp_ingest::mcap::{self, WriteOptions};
use mlcp_ingest::ros2::synth::synthetic_frame;
use mlcp_ingest::{read_log, ReadOptions};
use std::path::Path;
use std::process::{Command, Output};

fn bin(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mlcp-audit"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run mlcp-audit")
}

fn bag(dir: &Path, name: &str, opts: &WriteOptions) {
    let frame = synthetic_frame(4.0, 20.0, 3, 11).unwrap();
    mcap::write(&frame, &dir.join(name), opts).unwrap();
}

#[test]
fn inspect_json_lists_topics_and_actors() {
    let dir = tempfile::tempdir().unwrap();
    bag(dir.path(), "b.mcap", &WriteOptions::default());
    let out = bin(&["inspect", "--json", "b.mcap"], dir.path());
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let r = &v[0];
    assert_eq!(r["status"], "ok");
    assert_eq!(r["ego_id"], 0);
    assert_eq!(r["actors"].as_array().unwrap().len(), 4);
    let topics = r["meta"]["topics"].as_array().unwrap();
    assert_eq!(topics.len(), 2);
    assert_eq!(topics[0]["message_type"], "nav_msgs/msg/Odometry");
    assert_eq!(topics[0]["count"], 80);
    assert_eq!(topics[1]["name"], "/carla/ego_vehicle/objects");
    assert_eq!(r["meta"]["format"], "mcap");
}

#[test]
fn convert_writes_the_same_values_and_honours_topic_flags() {
    let dir = tempfile::tempdir().unwrap();
    let opts = WriteOptions {
        ego_topic: "/odom".into(),
        objects_topic: "/objs".into(),
        ..Default::default()
    };
    bag(dir.path(), "b.mcap", &opts);
    let out = bin(
        &[
            "convert",
            "b.mcap",
            "-o",
            "b.parquet",
            "--ego-topic",
            "/odom",
            "--objects-topic",
            "/objs",
        ],
        dir.path(),
    );
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let back = read_log(&dir.path().join("b.parquet"), &ReadOptions::default())
        .unwrap()
        .frame;
    let direct = mcap::read(&dir.path().join("b.mcap"), &ReadOptions::default())
        .unwrap()
        .frame;
    assert_eq!(back.len(), direct.len());
    for (a, b) in back.tracks().iter().zip(direct.tracks().iter()) {
        assert_eq!(a.actor_id, b.actor_id);
        for (x, y) in a.x.iter().zip(b.x) {
            assert!((x - y).abs() < 1e-12);
        }
        for (x, y) in a.ax.iter().zip(b.ax) {
            assert!((x - y).abs() < 1e-9);
        }
    }
    let out = bin(
        &[
            "convert",
            "b.mcap",
            "-o",
            "c.csv",
            "--ego-topic",
            "/missing",
        ],
        dir.path(),
    );
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no topic named /missing") && err.contains("/odom"),
        "{err}"
    );
}

#[test]
fn a_damaged_bag_among_good_ones() {
    let dir = tempfile::tempdir().unwrap();
    bag(dir.path(), "good.mcap", &WriteOptions::default());
    let bytes = std::fs::read(dir.path().join("good.mcap")).unwrap();
    std::fs::write(dir.path().join("cut.mcap"), &bytes[..bytes.len() / 2]).unwrap();
    let out = bin(&["inspect", "--json", "good.mcap", "cut.mcap"], dir.path());
    assert_eq!(
        out.status.code(),
        Some(4),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let reports = v.as_array().unwrap();
    let cut = reports
        .iter()
        .find(|r| r["path"].as_str().unwrap().ends_with("cut.mcap"))
        .unwrap();
    assert_eq!(cut["status"], "error");
    let msg = cut["error"].as_str().unwrap();
    assert!(
        msg.contains("cut.mcap") && msg.contains("truncated"),
        "{msg}"
    );
    let good = reports
        .iter()
        .find(|r| r["path"].as_str().unwrap().ends_with("good.mcap"))
        .unwrap();
    assert_eq!(good["status"], "ok");
}

#[test]
fn bundled_sample_bags_read() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("sample_logs/mcap");
    // The samples are committed (`mlcp-audit samples` rewrites them): missing is a failure.
    let entries = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}; the bundled samples are missing", dir.display()));
    let mut n = 0;
    for e in entries {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "mcap") {
            let log = mcap::read(&p, &ReadOptions::default()).unwrap();
            assert!(log.frame.ego_id().is_some(), "{}", p.display());
            n += 1;
        }
    }
    assert!(n > 0, "no bags in {}", dir.display());
}
