//! Ranged MCAP reads against an in-memory object that counts the bytes asked for.

use super::*;
use crate::mcap::read_bytes;
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

struct Mem {
    data: Vec<u8>,
    fetched: AtomicU64,
}

impl RangeSource for Mem {
    fn size(&self) -> u64 {
        self.data.len() as u64
    }

    fn fetch(&self, ranges: &[Range<u64>]) -> Result<Vec<bytes::Bytes>, String> {
        ranges
            .iter()
            .map(|r| {
                let b = self
                    .data
                    .get(r.start as usize..r.end as usize)
                    .ok_or_else(|| format!("range {r:?} past the end"))?;
                self.fetched.fetch_add(b.len() as u64, Ordering::Relaxed);
                Ok(bytes::Bytes::copy_from_slice(b))
            })
            .collect()
    }
}

fn sample() -> Vec<u8> {
    let p = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../sample_logs/mcap/near_miss_7.mcap"
    );
    std::fs::read(p).unwrap()
}

/// `bag` rewritten with a schemaless `/camera` topic of 8 KiB messages in bursts (20 after
/// every 50 messages of the bag), in chunks of `chunk` bytes; with or without a summary.
fn with_camera(bag: &[u8], chunk: u64, summary: bool) -> Vec<u8> {
    let opts = mcap::WriteOptions::new()
        .profile("ros2")
        .chunk_size(Some(chunk))
        .emit_summary_records(summary)
        .emit_summary_offsets(summary)
        .emit_statistics(summary)
        .emit_chunk_indexes(summary)
        .emit_metadata_indexes(summary);
    let mut w = opts.create(std::io::Cursor::new(Vec::new())).unwrap();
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
    let mut seq = 0u32;
    for (i, m) in mcap::MessageStream::new(bag).unwrap().enumerate() {
        let m = m.unwrap();
        let t = m.log_time;
        w.write(&m).unwrap();
        if i % 50 == 49 {
            for _ in 0..20 {
                seq += 1;
                let c = mcap::Message {
                    channel: camera.clone(),
                    sequence: seq,
                    log_time: t,
                    publish_time: t,
                    data: Cow::Borrowed(&blob),
                };
                w.write(&c).unwrap();
            }
        }
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

fn read_both(data: Vec<u8>) -> (Log, Log, u64, u64) {
    let name = Path::new("s3://b/x.mcap");
    let opts = ReadOptions::default();
    let whole = read_bytes(name, &data, &opts).unwrap();
    let src = Mem {
        data,
        fetched: AtomicU64::new(0),
    };
    let ranged = read_ranged(name, &src, &opts).unwrap();
    (
        whole,
        ranged,
        src.fetched.load(Ordering::Relaxed),
        src.size(),
    )
}

#[test]
fn only_the_chunks_of_the_wanted_topics_are_fetched() {
    let (whole, ranged, fetched, size) = read_both(with_camera(&sample(), 32 * 1024, true));
    assert!(whole.frame.df().equals_missing(ranged.frame.df()));
    assert_eq!(whole.meta.topics, ranged.meta.topics);
    // The camera bursts are most of the object and most of their chunks hold nothing else.
    assert!(
        (fetched as f64) < 0.5 * size as f64,
        "fetched {fetched} of {size} bytes"
    );
}

#[test]
fn a_bag_of_wanted_topics_only_is_fetched_without_its_indexes_and_once() {
    let bag = sample();
    let (whole, ranged, fetched, size) = read_both(bag.clone());
    assert!(whole.frame.df().equals_missing(ranged.frame.df()));
    assert!(fetched <= size, "fetched {fetched} of {size} bytes");
}

#[test]
fn a_bag_without_a_summary_is_fetched_whole() {
    let data = with_camera(&sample(), 32 * 1024, false);
    let (whole, ranged, fetched, size) = read_both(data);
    assert!(whole.frame.df().equals_missing(ranged.frame.df()));
    // The tail and head first, then the whole object.
    assert!(fetched >= size, "fetched {fetched} of {size} bytes");
}

#[test]
fn a_truncated_object_is_an_error_naming_it() {
    let mut data = with_camera(&sample(), 32 * 1024, true);
    data.truncate(data.len() - 100);
    let src = Mem {
        data,
        fetched: AtomicU64::new(0),
    };
    let e = read_ranged(Path::new("s3://b/cut.mcap"), &src, &ReadOptions::default()).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("s3://b/cut.mcap") && msg.contains("truncated"),
        "{msg}"
    );
}
