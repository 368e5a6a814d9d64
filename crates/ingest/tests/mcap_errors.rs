//! Bad ROS 2 bags: each corruption or mismatch gives a typed error naming the problem, fast and
//! without panicking. Valid bags come from the real writer; the damage is done to their bytes, or
//! records are crafted with `mcap::Writer`.

use mlcp_ingest::mcap::{self, Compression, WriteOptions};
use mlcp_ingest::ros2::cdr::Writer as CdrWriter;
use mlcp_ingest::ros2::map::{encode_object_array, encode_odometry, ObjectOut, OdomOut};
use mlcp_ingest::ros2::msgdefs;
use mlcp_ingest::ros2::synth::synthetic_frame;
use mlcp_ingest::{IngestError, IngestErrorKind, ReadOptions};
use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant};

const MAGIC_LEN: usize = 8;
const OP_CHUNK: u8 = 0x06;

fn valid_bag(compression: Compression) -> Vec<u8> {
    let frame = synthetic_frame(3.0, 20.0, 3, 3).unwrap();
    let mut out = std::io::Cursor::new(Vec::new());
    let opts = WriteOptions {
        compression,
        ..Default::default()
    };
    let _ = mcap::write_to(&frame, &mut out, &opts).unwrap();
    out.into_inner()
}

/// (offset of the opcode, body offset, body length) of each top-level record.
fn records(data: &[u8]) -> Vec<(u8, usize, usize)> {
    let mut out = Vec::new();
    let mut p = MAGIC_LEN;
    while p + 9 <= data.len() - MAGIC_LEN {
        let op = data[p];
        let len = u64::from_le_bytes(data[p + 1..p + 9].try_into().unwrap()) as usize;
        out.push((op, p + 9, len));
        p += 9 + len;
    }
    out
}

fn first_chunk(data: &[u8]) -> (usize, usize) {
    let (_, body, len) = *records(data)
        .iter()
        .find(|r| r.0 == OP_CHUNK)
        .expect("a chunk");
    (body, len)
}

fn read(data: &[u8]) -> Result<(), IngestError> {
    let start = Instant::now();
    let r = mcap::read_bytes(Path::new("bad.mcap"), data, &ReadOptions::default()).map(|_| ());
    assert!(
        start.elapsed() < Duration::from_secs(5),
        "took {:?}",
        start.elapsed()
    );
    r
}

fn expect_mcap(data: &[u8], needle: &str) {
    let e = read(data).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e.kind, IngestErrorKind::Mcap(_)), "{msg}");
    assert!(msg.contains("bad.mcap"), "{msg}");
    assert!(msg.contains(needle), "expected `{needle}` in: {msg}");
}

#[test]
fn the_valid_bag_reads() {
    for c in [Compression::Zstd, Compression::Lz4, Compression::None] {
        read(&valid_bag(c)).unwrap();
    }
}

#[test]
fn wrong_magic() {
    let mut d = valid_bag(Compression::Zstd);
    d[1] = b'X';
    expect_mcap(&d, "wrong magic");
    expect_mcap(b"PAR1 not an mcap at all", "wrong magic");
}

#[test]
fn truncated_file() {
    let d = valid_bag(Compression::Zstd);
    for cut in [MAGIC_LEN, 20, d.len() / 2, d.len() - 1] {
        expect_mcap(&d[..cut], "truncated");
    }
}

#[test]
fn cut_chunk() {
    // The file stops inside the first chunk; the end magic is put back so that only the chunk is
    // short.
    for c in [Compression::Zstd, Compression::None] {
        let d = valid_bag(c);
        let (body, len) = first_chunk(&d);
        let mut cut = d[..body + len / 2].to_vec();
        cut.extend_from_slice(&d[d.len() - MAGIC_LEN..]);
        let e = read(&cut).unwrap_err();
        assert!(matches!(e.kind, IngestErrorKind::Mcap(_)), "{e}");
    }
}

#[test]
fn bad_chunk_crc() {
    let mut d = valid_bag(Compression::None);
    let (body, len) = first_chunk(&d);
    // Inside the records, far from the chunk header.
    d[body + len - 100] ^= 0x40;
    expect_mcap(&d, "CRC");
    let mut d = valid_bag(Compression::Zstd);
    let (body, len) = first_chunk(&d);
    d[body + len - 10] ^= 0x40;
    let e = read(&d).unwrap_err();
    assert!(matches!(e.kind, IngestErrorKind::Mcap(_)), "{e}");
}

#[test]
fn chunk_claiming_a_huge_uncompressed_size() {
    for c in [Compression::Zstd, Compression::None] {
        let mut d = valid_bag(c);
        let (body, _) = first_chunk(&d);
        // message_start_time, message_end_time, then uncompressed_size.
        d[body + 16..body + 24].copy_from_slice(&(1u64 << 62).to_le_bytes());
        expect_mcap(&d, "larger than the whole file");
    }
}

#[test]
fn chunk_with_an_unknown_compression() {
    let mut d = valid_bag(Compression::Zstd);
    let (body, _) = first_chunk(&d);
    // The compression name follows the start and end times, the size and the CRC.
    assert_eq!(&d[body + 32..body + 36], b"zstd");
    d[body + 32..body + 36].copy_from_slice(b"brot");
    expect_mcap(&d, "compression not supported");
    expect_mcap(&d, "brot");
}

#[test]
fn chunk_whose_uncompressed_size_is_wrong() {
    // Slightly off sizes pass the plausibility precheck; decompression must notice them.
    for c in [Compression::Zstd, Compression::Lz4] {
        for delta in [-1i64, 1, 4096] {
            let mut d = valid_bag(c);
            let (body, _) = first_chunk(&d);
            let size = u64::from_le_bytes(d[body + 16..body + 24].try_into().unwrap());
            let claim = (size as i64 + delta) as u64;
            d[body + 16..body + 24].copy_from_slice(&claim.to_le_bytes());
            // Too small a claim: the claimed bytes are read and fail the CRC; too large: fewer
            // bytes come out than claimed.
            expect_mcap(
                &d,
                if delta < 0 {
                    "CRC"
                } else {
                    "does not decompress"
                },
            );
        }
    }
}

#[test]
fn corrupt_compressed_bytes() {
    for c in [Compression::Zstd, Compression::Lz4] {
        let mut d = valid_bag(c);
        let (body, len) = first_chunk(&d);
        // Overwrite the middle of the compressed records: a decoding error or a CRC mismatch,
        // either way a typed MCAP error.
        for b in &mut d[body + len / 2..body + len / 2 + 64] {
            *b = 0xA5;
        }
        let e = read(&d).unwrap_err();
        assert!(matches!(e.kind, IngestErrorKind::Mcap(_)), "{e}");
        assert!(e.to_string().contains("corrupt"), "{e}");
    }
}

#[test]
fn record_running_past_its_uncompressed_chunk() {
    // A length inside an uncompressed chunk that overruns the chunk (found by the proptest):
    // the `mcap` crate's reader would overflow on it; we stop it first.
    let d0 = valid_bag(Compression::None);
    let (body, len) = first_chunk(&d0);
    let clen = u32::from_le_bytes(d0[body + 28..body + 32].try_into().unwrap()) as usize;
    let first = body + 40 + clen;
    for claim in [len as u64, u64::MAX / 2, 1 << 40] {
        let mut d = d0.clone();
        d[first + 1..first + 9].copy_from_slice(&claim.to_le_bytes());
        expect_mcap(&d, "uncompressed chunk");
    }
    // A later record too, not only the chunk's first.
    let mut d = d0.clone();
    let second =
        first + 9 + u64::from_le_bytes(d[first + 1..first + 9].try_into().unwrap()) as usize;
    d[second + 1..second + 9].copy_from_slice(&(len as u64).to_le_bytes());
    expect_mcap(&d, "claims");
}

/// A bag with one Odometry channel whose schema text and messages are given.
fn crafted(schema_name: &str, encoding: &str, schema: &str, messages: &[Vec<u8>]) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    {
        let mut w = ::mcap::WriteOptions::new()
            .profile("ros2")
            .create(&mut out)
            .unwrap();
        let s = w
            .add_schema(schema_name, encoding, schema.as_bytes())
            .unwrap();
        let ch = w.add_channel(s, "/odom", "cdr", &BTreeMap::new()).unwrap();
        for (i, m) in messages.iter().enumerate() {
            let t = 1_000 + i as u64;
            let h = ::mcap::records::MessageHeader {
                channel_id: ch,
                sequence: i as u32,
                log_time: t,
                publish_time: t,
            };
            w.write_to_known_channel(&h, m).unwrap();
        }
        w.finish().unwrap();
    }
    out.into_inner()
}

fn odom(le: bool) -> Vec<u8> {
    let mut c = CdrWriter::new(le);
    encode_odometry(
        &mut c,
        &OdomOut {
            stamp_ns: 5,
            frame_id: "map",
            child_frame_id: "b",
            x: 1.0,
            y: 2.0,
            yaw: 0.0,
            vx: 1.0,
            vy: 0.0,
            yaw_rate: 0.0,
        },
    );
    c.into_bytes()
}

fn expect_kind(data: &[u8], schema_err: bool, needles: &[&str]) {
    let e = read(data).unwrap_err();
    let msg = e.to_string();
    let ok = if schema_err {
        matches!(e.kind, IngestErrorKind::Schema(_))
    } else {
        matches!(e.kind, IngestErrorKind::Cdr(_))
    };
    assert!(ok, "wrong kind: {msg}");
    for n in needles {
        assert!(msg.contains(n), "expected `{n}` in: {msg}");
    }
}

#[test]
fn crafted_valid_bag_reads() {
    let d = crafted(
        msgdefs::ODOMETRY,
        "ros2msg",
        &msgdefs::odometry_text(),
        &[odom(true), odom(false)],
    );
    read(&d).unwrap();
}

#[test]
fn unknown_type_in_schema() {
    let text =
        msgdefs::odometry_text().replace("MSG: geometry_msgs/Pose\n", "MSG: geometry_msgs/Pos\n");
    let d = crafted(msgdefs::ODOMETRY, "ros2msg", &text, &[odom(true)]);
    expect_kind(&d, true, &["/odom", "unknown type", "geometry_msgs/Pose"]);
}

#[test]
fn malformed_schema() {
    for text in [
        "std_msgs/Header header\nfloat64[x] nope\n",
        "this is not a schema at all\n",
        "int32 A=notanumber\n",
    ] {
        let d = crafted(msgdefs::ODOMETRY, "ros2msg", text, &[odom(true)]);
        expect_kind(&d, true, &["/odom", "nav_msgs/msg/Odometry"]);
    }
    let d = crafted(
        msgdefs::ODOMETRY,
        "ros2idl",
        "module nav_msgs {};",
        &[odom(true)],
    );
    expect_kind(&d, true, &["ros2idl"]);
    // A schema that parses but lacks the fields the ego needs.
    let d = crafted(msgdefs::ODOMETRY, "ros2msg", "float64 x\n", &[odom(true)]);
    expect_kind(&d, true, &["pose.pose.position.x"]);
}

#[test]
fn self_referential_schema() {
    let sep = "=".repeat(80);
    let text = format!("Loop a\n{sep}\nMSG: nav_msgs/Loop\nnav_msgs/Odometry back\n");
    let d = crafted(msgdefs::ODOMETRY, "ros2msg", &text, &[odom(true)]);
    expect_kind(&d, true, &["refers to itself"]);
}

#[test]
fn message_not_matching_its_schema() {
    let mut arr = CdrWriter::new(true);
    let o = ObjectOut {
        id: 1,
        x: 0.0,
        y: 0.0,
        yaw: 0.0,
        vx: 0.0,
        vy: 0.0,
        ax: 0.0,
        ay: 0.0,
        length: 1.0,
        width: 1.0,
        height: 1.0,
    };
    encode_object_array(&mut arr, 5, "map", &[o; 3]);
    let d = crafted(
        msgdefs::ODOMETRY,
        "ros2msg",
        &msgdefs::odometry_text(),
        &[odom(true), arr.into_bytes()],
    );
    expect_kind(&d, false, &["/odom", "message #1"]);
    // Cut short.
    let short = odom(true)[..100].to_vec();
    let d = crafted(
        msgdefs::ODOMETRY,
        "ros2msg",
        &msgdefs::odometry_text(),
        &[short],
    );
    expect_kind(&d, false, &["message #0", "left"]);
    // A huge length prefix (the frame_id string): fails on the length, allocates nothing.
    let mut huge = odom(true);
    huge[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
    let d = crafted(
        msgdefs::ODOMETRY,
        "ros2msg",
        &msgdefs::odometry_text(),
        &[huge],
    );
    expect_kind(&d, false, &["claims 4294967295"]);
    // Parameter-list CDR.
    let mut pl = odom(true);
    pl[1] = 0x03;
    let d = crafted(
        msgdefs::ODOMETRY,
        "ros2msg",
        &msgdefs::odometry_text(),
        &[pl],
    );
    expect_kind(&d, false, &["PL_CDR"]);
}

#[test]
fn no_odometry_topic() {
    let mut arr = CdrWriter::new(true);
    encode_object_array(&mut arr, 5, "map", &[]);
    let d = crafted(
        msgdefs::OBJECT_ARRAY,
        "ros2msg",
        &msgdefs::object_array_text(),
        &[arr.into_bytes()],
    );
    expect_mcap(&d, "no nav_msgs/msg/Odometry topic");
    let d = crafted(msgdefs::ODOMETRY, "ros2msg", &msgdefs::odometry_text(), &[]);
    expect_mcap(&d, "has no messages");
}

#[test]
fn wrong_type_on_the_named_topic() {
    let d = crafted(
        "std_msgs/msg/String",
        "ros2msg",
        "string data\n",
        &[vec![0, 1, 0, 0, 1, 0, 0, 0, 0]],
    );
    let opts = ReadOptions {
        ego_topic: Some("/odom".into()),
        ..Default::default()
    };
    let e = mcap::read_bytes(Path::new("x.mcap"), &d, &opts)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("/odom has type std_msgs/msg/String, expected nav_msgs/msg/Odometry"),
        "{e}"
    );
}
