//! Round trips canonical frame → ROS 2 MCAP → frame through the real writer and reader, with
//! every compression and both CDR byte orders, plus topic selection and metadata conventions.

use mlcp_frame::{Role, TrajectoryFrame};
use mlcp_ingest::mcap::{self, Compression, WriteOptions};
use mlcp_ingest::ros2::cdr::Writer as CdrWriter;
use mlcp_ingest::ros2::map::{encode_object_array, encode_odometry, ObjectOut, OdomOut};
use mlcp_ingest::ros2::msgdefs;
use mlcp_ingest::ros2::synth::synthetic_frame;
use mlcp_ingest::{read_log, IngestErrorKind, ReadOptions};
use std::collections::BTreeMap;
use std::path::Path;

fn angle_diff(a: f64, b: f64) -> f64 {
    (a - b + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

/// Compares two frames value by value.
fn assert_same(a: &TrajectoryFrame, b: &TrajectoryFrame) {
    assert_eq!(a.len(), b.len(), "row count");
    assert_eq!(a.actor_ids(), b.actor_ids());
    assert_eq!(a.ego_id(), b.ego_id());
    for (ta, tb) in a.tracks().iter().zip(b.tracks().iter()) {
        assert_eq!(ta.role, tb.role);
        let id = ta.actor_id;
        let cols = [
            ("t", ta.t, tb.t, 1e-8),
            ("x", ta.x, tb.x, 1e-9),
            ("y", ta.y, tb.y, 1e-9),
            ("vx", ta.vx, tb.vx, 1e-9),
            ("vy", ta.vy, tb.vy, 1e-9),
            ("ax", ta.ax, tb.ax, 1e-6),
            ("ay", ta.ay, tb.ay, 1e-6),
            ("length", ta.length, tb.length, 1e-12),
            ("width", ta.width, tb.width, 1e-12),
        ];
        for (name, ca, cb, tol) in cols {
            for (i, (x, y)) in ca.iter().zip(cb.iter()).enumerate() {
                assert!((x - y).abs() <= tol, "actor {id} {name}[{i}]: {x} vs {y}");
            }
        }
        for (i, (x, y)) in ta.yaw.iter().zip(tb.yaw.iter()).enumerate() {
            assert!(
                angle_diff(*x, *y).abs() < 1e-9,
                "actor {id} yaw[{i}]: {x} vs {y}"
            );
        }
    }
}

fn round_trip(opts: &WriteOptions) {
    let frame = synthetic_frame(6.0, 20.0, 5, 7).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bag.mcap");
    mcap::write(&frame, &path, opts).unwrap();
    let log = read_log(&path, &ReadOptions::default()).unwrap();
    assert_same(&frame, &log.frame);
    assert_eq!(log.meta.start_time_ns, Some(opts.start_time_ns));
    let topics: Vec<(String, String, u64)> = log
        .meta
        .topics
        .iter()
        .map(|t| (t.name.clone(), t.message_type.clone(), t.count))
        .collect();
    assert_eq!(
        topics,
        vec![
            (opts.ego_topic.clone(), msgdefs::ODOMETRY.to_string(), 120),
            (
                opts.objects_topic.clone(),
                msgdefs::OBJECT_ARRAY.to_string(),
                120
            ),
        ]
    );
}

#[test]
fn object_sizes_that_change_come_back_row_by_row() {
    // The reader keeps an object's size per run of samples: changes within a chunk, at chunk
    // boundaries (small chunks), every row for one actor, and never for the others.
    use polars::prelude::*;
    let frame = synthetic_frame(6.0, 20.0, 4, 11).unwrap();
    let df = frame.df();
    let ids: Vec<u64> = df
        .column("actor_id")
        .unwrap()
        .u64()
        .unwrap()
        .into_no_null_iter()
        .collect();
    let t: Vec<f64> = df
        .column("t")
        .unwrap()
        .f64()
        .unwrap()
        .into_no_null_iter()
        .collect();
    let ego = frame.ego_id().unwrap();
    let (mut length, mut width): (Vec<f64>, Vec<f64>) = (Vec::new(), Vec::new());
    for (i, (&id, &t)) in ids.iter().zip(&t).enumerate() {
        let (l, w) = match id {
            _ if id == ego => (4.7, 1.9),
            1 => (4.0 + (t / 0.7).floor() * 0.25, 1.8),
            2 => (
                if i % 2 == 0 { 4.5 } else { 12.0 },
                if i % 3 == 0 { 2.5 } else { 1.7 },
            ),
            _ => (4.4, 1.8),
        };
        length.push(l);
        width.push(w);
    }
    let mut df = df.clone();
    df.with_column(Column::new("length".into(), length))
        .unwrap();
    df.with_column(Column::new("width".into(), width)).unwrap();
    let frame = TrajectoryFrame::new(df).unwrap();
    for chunk_size in [1500, 1 << 20] {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sizes.mcap");
        let opts = WriteOptions {
            chunk_size,
            ..Default::default()
        };
        mcap::write(&frame, &path, &opts).unwrap();
        let log = read_log(&path, &ReadOptions::default()).unwrap();
        assert_same(&frame, &log.frame);
    }
}

#[test]
fn round_trip_zstd() {
    round_trip(&WriteOptions::default());
}

#[test]
fn round_trip_lz4_small_chunks() {
    round_trip(&WriteOptions {
        compression: Compression::Lz4,
        chunk_size: 4096,
        ..Default::default()
    });
}

#[test]
fn round_trip_uncompressed_big_endian_other_topics() {
    round_trip(&WriteOptions {
        compression: Compression::None,
        little_endian: false,
        ego_topic: "/odom".into(),
        objects_topic: "/tracked".into(),
        start_time_ns: 5_000_000_123,
        ..Default::default()
    });
}

#[test]
fn ego_id_and_size_come_back_from_metadata() {
    let frame = synthetic_frame(2.0, 10.0, 2, 1).unwrap();
    // Ego becomes actor 2 with another size; actor 0 becomes an other.
    let df = frame.df().clone();
    let ids: Vec<u64> = df
        .column("actor_id")
        .unwrap()
        .u64()
        .unwrap()
        .into_no_null_iter()
        .collect();
    let roles: Vec<&str> = ids
        .iter()
        .map(|&i| if i == 2 { "ego" } else { "other" })
        .collect();
    let mut df = df;
    df.with_column(polars::prelude::Column::new("role".into(), roles))
        .unwrap();
    let frame = TrajectoryFrame::new(df).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("b.mcap");
    mcap::write(&frame, &path, &WriteOptions::default()).unwrap();
    let log = mcap::read(&path, &ReadOptions::default()).unwrap();
    assert_eq!(log.frame.ego_id(), Some(2));
    let ego = log.frame.track(2).unwrap();
    assert_eq!(ego.role, Role::Ego);
    let orig = frame.track(2).unwrap();
    assert!((ego.length[0] - orig.length[0]).abs() < 1e-12);
    // Actor 0 is an ordinary other here: its accelerations were stored, so they match exactly.
    let o = log.frame.track(0).unwrap();
    assert_eq!(o.role, Role::Other);
    assert!((o.ax[3] - frame.track(0).unwrap().ax[3]).abs() < 1e-12);
}

/// A bag as a foreign recorder writes it: no mlcp metadata, an extra topic, an object using id 0,
/// zero stamps on the odometry (so the log time counts), stamps out of order.
#[test]
fn foreign_bag_conventions() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("f.mcap");
    let file = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
    let mut w = ::mcap::WriteOptions::new()
        .profile("ros2")
        .create(file)
        .unwrap();
    let so = w
        .add_schema(
            msgdefs::ODOMETRY,
            "ros2msg",
            msgdefs::odometry_text().as_bytes(),
        )
        .unwrap();
    let sa = w
        .add_schema(
            msgdefs::OBJECT_ARRAY,
            "ros2msg",
            msgdefs::object_array_text().as_bytes(),
        )
        .unwrap();
    let sx = w
        .add_schema("std_msgs/msg/String", "ros2msg", b"string data")
        .unwrap();
    let none = BTreeMap::new();
    let co = w.add_channel(so, "/odom", "cdr", &none).unwrap();
    let ca = w.add_channel(sa, "/objects", "cdr", &none).unwrap();
    let cx = w.add_channel(sx, "/chatter", "cdr", &none).unwrap();
    let base: u64 = 1_000_000_000_000;
    for i in 0..10u64 {
        let t = base + i * 100_000_000;
        let mut c = CdrWriter::new(true);
        encode_odometry(
            &mut c,
            &OdomOut {
                stamp_ns: 0,
                frame_id: "map",
                child_frame_id: "base_link",
                x: i as f64,
                y: 0.0,
                yaw: std::f64::consts::FRAC_PI_2,
                vx: 0.0,
                vy: 10.0,
                yaw_rate: 0.0,
            },
        );
        let h = |ch, seq| ::mcap::records::MessageHeader {
            channel_id: ch,
            sequence: seq,
            log_time: t,
            publish_time: t,
        };
        w.write_to_known_channel(&h(co, i as u32), c.bytes())
            .unwrap();
        let obj = ObjectOut {
            id: 0,
            x: 5.0,
            y: 1.0,
            yaw: 0.0,
            vx: 1.0,
            vy: 0.0,
            ax: 0.0,
            ay: 0.0,
            length: 4.0,
            width: 2.0,
            height: 1.5,
        };
        let mut c = CdrWriter::new(true);
        // The object array is stamped 50 ms before its log time.
        encode_object_array(
            &mut c,
            (t - 50_000_000) as i64,
            "map",
            &[obj, ObjectOut { id: 9, ..obj }],
        );
        w.write_to_known_channel(&h(ca, i as u32), c.bytes())
            .unwrap();
        let mut c = CdrWriter::new(true);
        c.string("hello");
        w.write_to_known_channel(&h(cx, i as u32), c.bytes())
            .unwrap();
    }
    w.finish().unwrap();
    drop(w);
    let log = mcap::read(&path, &ReadOptions::default()).unwrap();
    // Object 0 takes id 0, so the ego becomes 9 + 1.
    assert_eq!(log.frame.ego_id(), Some(10));
    assert_eq!(log.meta.start_time_ns, Some(base as i64 - 50_000_000));
    let ego = log.frame.track(10).unwrap();
    assert_eq!(ego.length[0], mcap::DEFAULT_EGO_LENGTH);
    assert!((ego.t[0] - 0.05).abs() < 1e-9, "ego t0 {}", ego.t[0]);
    // Body-frame twist (10, 0) at yaw 90 degrees is world (0, 10).
    assert!(ego.vx[0].abs() < 1e-9 && (ego.vy[0] - 10.0).abs() < 1e-9);
    assert!(ego.ax.iter().all(|a| a.abs() < 1e-9));
    let obj = log.frame.track(0).unwrap();
    assert_eq!(obj.t[0], 0.0);
    assert_eq!(obj.length[0], 4.0);
    let w = log.meta.warnings.join("\n");
    assert!(
        w.contains("skipped topic /chatter (std_msgs/msg/String, 10 message(s)"),
        "{w}"
    );
    assert!(w.contains("the ego is actor 10 instead"), "{w}");
    assert_eq!(log.meta.topics.len(), 3);
}

fn two_odometry_bag(path: &Path) {
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = ::mcap::WriteOptions::new()
        .profile("ros2")
        .create(file)
        .unwrap();
    let so = w
        .add_schema(
            msgdefs::ODOMETRY,
            "ros2msg",
            msgdefs::odometry_text().as_bytes(),
        )
        .unwrap();
    let none = BTreeMap::new();
    for (k, topic) in ["/a/odometry", "/b/odometry"].iter().enumerate() {
        let ch = w.add_channel(so, topic, "cdr", &none).unwrap();
        for i in 0..5u64 {
            let mut c = CdrWriter::new(true);
            encode_odometry(
                &mut c,
                &OdomOut {
                    stamp_ns: 1_000_000_000 + i as i64 * 100_000_000,
                    frame_id: "map",
                    child_frame_id: "b",
                    x: k as f64 * 100.0 + i as f64,
                    y: 0.0,
                    yaw: 0.0,
                    vx: 10.0,
                    vy: 0.0,
                    yaw_rate: 0.0,
                },
            );
            let t = 1_000_000_000 + i * 100_000_000;
            let h = ::mcap::records::MessageHeader {
                channel_id: ch,
                sequence: i as u32,
                log_time: t,
                publish_time: t,
            };
            w.write_to_known_channel(&h, c.bytes()).unwrap();
        }
    }
    w.finish().unwrap();
}

#[test]
fn several_candidates_need_an_override() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("two.mcap");
    two_odometry_bag(&path);
    let e = mcap::read(&path, &ReadOptions::default()).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e.kind, IngestErrorKind::Mcap(_)));
    assert!(
        msg.contains("/a/odometry") && msg.contains("/b/odometry") && msg.contains("--ego-topic"),
        "{msg}"
    );
    let opts = ReadOptions {
        ego_topic: Some("/b/odometry".into()),
        ..Default::default()
    };
    let log = mcap::read(&path, &opts).unwrap();
    assert_eq!(log.frame.track(0).unwrap().x[0], 100.0);
    let opts = ReadOptions {
        ego_topic: Some("/nope".into()),
        ..Default::default()
    };
    let msg = mcap::read(&path, &opts).unwrap_err().to_string();
    assert!(
        msg.contains("no topic named /nope") && msg.contains("/a/odometry"),
        "{msg}"
    );
}
