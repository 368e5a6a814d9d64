//! Chunks of an MCAP file decoded on their own (on the rayon pool, one [`Worker`] per thread):
//! each chunk record is fed to a sans-I/O reader that decompresses it, checks its CRC and yields
//! its messages, which are decoded into a [`Part`]. The reader is kept across chunks, so its
//! buffers are allocated once per thread; an empty private record fed after each chunk marks
//! where the chunk ended.

use super::container::{explain, feed, mcap_err, reader_options};
use super::part::{Decoders, MsgError, Part};
use crate::ingest::IngestErrorKind;
use mcap::records::Record;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

/// Why a chunk decoded on its own did not give a [`Part`].
pub enum ChunkErr {
    Kind(IngestErrorKind),
    Msg(MsgError),
    /// The chunk defines a channel the summary does not list: read the file sequentially.
    Fallback,
}

pub const OP_MESSAGE: u8 = 0x05;
pub const OP_CHUNK: u8 = 0x06;
pub const OP_CHANNEL: u8 = 0x04;
pub const OP_SCHEMA: u8 = 0x03;
pub const OP_METADATA: u8 = 0x0C;

pub fn unknown_channel(sequence: u32, channel: u16) -> IngestErrorKind {
    mcap_err(format!(
        "message {sequence} refers to channel {channel}, which is not defined before it"
    ))
}

/// Opcode of the empty private record fed after each chunk: when the reader yields it, the
/// chunk before it has been read completely.
const OP_SENTINEL: u8 = 0x80;
const SENTINEL: [u8; 9] = [OP_SENTINEL, 0, 0, 0, 0, 0, 0, 0, 0];

/// One thread's chunk decoder: a sans-I/O reader kept across chunks (so its buffers are
/// allocated once per thread, not once per chunk), the channel decoders, and a capacity hint
/// for per-actor rows learnt from the previous chunk.
pub struct Worker {
    reader: LinearReader,
    file_len: usize,
    dec: Decoders,
    hint: usize,
}

impl Worker {
    pub fn new(dec: Decoders, file_len: usize) -> Self {
        Worker {
            reader: Self::reader(file_len),
            file_len,
            dec,
            hint: 0,
        }
    }

    fn reader(file_len: usize) -> LinearReader {
        LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_skip_start_magic(true)
                .with_skip_end_magic(true)
                .with_validate_chunk_crcs(true)
                .with_record_length_limit(file_len),
        )
    }

    /// Decompresses and decodes one chunk record (opcode, length and body; `at` is its offset in
    /// the file): the chunk CRC is checked, no record may be longer than the file, and messages
    /// are decoded straight from the decompressed bytes. After an error the reader is replaced.
    pub fn chunk(&mut self, rec: &[u8], at: usize, known: &[u16]) -> Result<Part, ChunkErr> {
        let r = self.chunk_inner(rec, at, known);
        if r.is_err() {
            self.reader = Self::reader(self.file_len);
        }
        r
    }

    fn chunk_inner(&mut self, rec: &[u8], at: usize, known: &[u16]) -> Result<Part, ChunkErr> {
        let mut part = Part::with_hint(self.hint);
        let (file_len, total) = (self.file_len, rec.len() + SENTINEL.len());
        let mut fed = 0usize;
        let bad = |e: &mcap::McapError, fed: usize| ChunkErr::Kind(explain(e, at + fed, file_len));
        loop {
            let Some(ev) = self.reader.next_event() else {
                return Err(bad(&mcap::McapError::UnexpectedEoc, fed));
            };
            match ev.map_err(|e| bad(&e, fed))? {
                LinearReadEvent::ReadRequest(n) => {
                    if fed == total {
                        // The chunk wants more bytes than its record holds.
                        return Err(bad(&mcap::McapError::UnexpectedEoc, fed));
                    }
                    let n = n.min(total - fed);
                    let buf = self.reader.insert(n);
                    // The record's bytes, then (once they are all fed) the sentinel's.
                    let from_rec = n.min(rec.len().saturating_sub(fed));
                    buf[..from_rec].copy_from_slice(&rec[fed..fed + from_rec]);
                    let s = fed + from_rec - rec.len().min(fed + from_rec);
                    buf[from_rec..].copy_from_slice(&SENTINEL[s..s + n - from_rec]);
                    self.reader.notify_read(n);
                    fed += n;
                }
                LinearReadEvent::Record { data, opcode } => match opcode {
                    OP_SENTINEL if fed == total => break,
                    OP_MESSAGE => {
                        let Record::Message { header: h, data } =
                            mcap::parse_record(opcode, data).map_err(|e| bad(&e, fed))?
                        else {
                            continue;
                        };
                        if known.binary_search(&h.channel_id).is_err() {
                            return Err(ChunkErr::Kind(unknown_channel(h.sequence, h.channel_id)));
                        }
                        part.message(&mut self.dec, h.channel_id, h.log_time, &data)
                            .map_err(ChunkErr::Msg)?;
                    }
                    OP_CHANNEL => {
                        let rec = mcap::parse_record(opcode, data).map_err(|e| bad(&e, fed))?;
                        if let Record::Channel(c) = rec {
                            if known.binary_search(&c.id).is_err() {
                                return Err(ChunkErr::Fallback);
                            }
                        }
                    }
                    _ => {}
                },
            }
        }
        self.hint = part.largest_actor();
        Ok(part)
    }
}

/// What the top-level pass of the parallel read found: the chunk records' (start, end)
/// and the other top-level records that matter (schemas, channels, metadata).
pub struct TopLevel {
    pub chunks: Vec<(usize, usize)>,
    pub records: Vec<Record<'static>>,
}

/// One pass of the linear reader over the top-level records, chunks not opened: CRCs of the
/// data and summary sections and record lengths are checked. `None` when a message lies
/// outside the chunks.
pub fn top_level_pass(data: &[u8]) -> Result<Option<TopLevel>, IngestErrorKind> {
    let mut reader = LinearReader::new_with_options(reader_options(data).with_emit_chunks(true));
    let mut top = TopLevel {
        chunks: Vec::new(),
        records: Vec::new(),
    };
    let mut fed = 0usize;
    while let Some(ev) = reader.next_event() {
        match ev.map_err(|e| explain(&e, fed, data.len()))? {
            LinearReadEvent::ReadRequest(n) => feed(&mut reader, data, &mut fed, n),
            LinearReadEvent::Record { data: body, opcode } => match opcode {
                OP_MESSAGE => return Ok(None),
                // The reader asks for exactly the bytes it needs, so a chunk record ends where
                // the feeding stopped.
                OP_CHUNK => top.chunks.push((fed.saturating_sub(body.len() + 9), fed)),
                OP_SCHEMA | OP_CHANNEL | OP_METADATA => {
                    let rec = mcap::parse_record(opcode, body)
                        .map_err(|e| explain(&e, fed, data.len()))?;
                    top.records.push(rec.into_owned());
                }
                _ => {}
            },
        }
    }
    Ok(Some(top))
}

#[cfg(test)]
mod tests {
    use super::super::bag_writer::{write_to, WriteOptions};
    use super::super::cdr::Writer as CdrWriter;
    use super::super::map::{encode_odometry, OdomOut};
    use super::super::msgdefs;
    use super::super::synth::synthetic_frame;
    use super::OP_CHUNK;
    use crate::ingest::mcap::{read_bytes, runs_of};
    use crate::ingest::{IngestErrorKind, Log, ReadOptions};
    use std::collections::{BTreeMap, HashMap};
    use std::io::Cursor;
    use std::path::Path;

    fn bag(chunk_size: u64) -> Vec<u8> {
        let frame = synthetic_frame(30.0, 20.0, 4, 7).unwrap();
        let opts = WriteOptions {
            chunk_size,
            ..Default::default()
        };
        write_to(&frame, Cursor::new(Vec::new()), &opts)
            .unwrap()
            .into_inner()
    }

    /// The same messages and metadata written again with other writer options.
    fn rewrite(data: &[u8], opts: ::mcap::WriteOptions) -> Vec<u8> {
        let mut out = Cursor::new(Vec::new());
        {
            let mut w = opts.profile("ros2").create(&mut out).unwrap();
            let summary = ::mcap::Summary::read(data).unwrap().unwrap();
            for idx in &summary.metadata_indexes {
                w.write_metadata(&::mcap::read::metadata(data, idx).unwrap())
                    .unwrap();
            }
            let mut ids: HashMap<u16, u16> = HashMap::new();
            for m in ::mcap::MessageStream::new(data).unwrap() {
                let m = m.unwrap();
                let ch = match ids.get(&m.channel.id) {
                    Some(&c) => c,
                    None => {
                        let s = m.channel.schema.as_ref().unwrap();
                        let sid = w.add_schema(&s.name, &s.encoding, &s.data).unwrap();
                        let c = w
                            .add_channel(sid, &m.channel.topic, "cdr", &BTreeMap::new())
                            .unwrap();
                        ids.insert(m.channel.id, c);
                        c
                    }
                };
                let h = ::mcap::records::MessageHeader {
                    channel_id: ch,
                    sequence: m.sequence,
                    log_time: m.log_time,
                    publish_time: m.publish_time,
                };
                w.write_to_known_channel(&h, &m.data).unwrap();
            }
            w.finish().unwrap();
        }
        out.into_inner()
    }

    fn read(data: &[u8]) -> Log {
        read_bytes(Path::new("t.mcap"), data, &ReadOptions::default()).unwrap()
    }

    #[test]
    fn parallel_and_sequential_paths_agree() {
        let chunked = bag(16 << 10);
        let opts = ReadOptions::default();
        let runs = runs_of(&chunked, &opts).unwrap();
        assert!(runs > 10, "expected many chunks, got {runs}");
        let unchunked = rewrite(&chunked, ::mcap::WriteOptions::new().use_chunks(false));
        let no_summary = rewrite(
            &chunked,
            ::mcap::WriteOptions::new()
                .chunk_size(Some(16 << 10))
                .emit_summary_records(false),
        );
        let a = read(&chunked);
        for other in [&unchunked, &no_summary] {
            assert_eq!(runs_of(other, &opts).unwrap(), 1);
            let b = read(other);
            assert!(a.frame.df().equals(b.frame.df()));
            assert_eq!(a.meta.warnings, b.meta.warnings);
            let counts = |l: &Log| -> Vec<(String, u64)> {
                l.meta
                    .topics
                    .iter()
                    .map(|t| (t.name.clone(), t.count))
                    .collect()
            };
            assert_eq!(counts(&a), counts(&b));
            assert_eq!(a.meta.start_time_ns, b.meta.start_time_ns);
        }
    }

    /// 300 odometry messages in small chunks; message `bad` is cut short.
    fn odometry_bag(bad: usize, use_chunks: bool) -> Vec<u8> {
        let mut out = Cursor::new(Vec::new());
        {
            let mut w = ::mcap::WriteOptions::new()
                .profile("ros2")
                .use_chunks(use_chunks)
                .chunk_size(Some(4 << 10))
                .create(&mut out)
                .unwrap();
            let text = msgdefs::odometry_text();
            let s = w
                .add_schema(msgdefs::ODOMETRY, "ros2msg", text.as_bytes())
                .unwrap();
            let ch = w.add_channel(s, "/odom", "cdr", &BTreeMap::new()).unwrap();
            for i in 0..300usize {
                let mut c = CdrWriter::new(true);
                encode_odometry(
                    &mut c,
                    &OdomOut {
                        stamp_ns: 1_000_000 + i as i64 * 50_000_000,
                        frame_id: "map",
                        child_frame_id: "b",
                        x: i as f64,
                        y: 0.0,
                        yaw: 0.0,
                        vx: 20.0,
                        vy: 0.0,
                        yaw_rate: 0.0,
                    },
                );
                let mut m = c.into_bytes();
                if i == bad {
                    m.truncate(m.len() / 2);
                }
                let h = ::mcap::records::MessageHeader {
                    channel_id: ch,
                    sequence: i as u32,
                    log_time: i as u64,
                    publish_time: i as u64,
                };
                w.write_to_known_channel(&h, &m).unwrap();
            }
            w.finish().unwrap();
        }
        out.into_inner()
    }

    #[test]
    fn a_bad_message_in_a_later_chunk_is_numbered_like_the_sequential_pass() {
        for chunks in [true, false] {
            let d = odometry_bag(250, chunks);
            if chunks {
                assert!(
                    runs_of(&odometry_bag(usize::MAX, true), &ReadOptions::default())
                        .is_ok_and(|n| n > 5)
                );
            }
            let e = read_bytes(Path::new("bad.mcap"), &d, &ReadOptions::default()).unwrap_err();
            let msg = e.to_string();
            assert!(matches!(e.kind, IngestErrorKind::Cdr(_)), "{msg}");
            assert!(msg.contains("bad.mcap"), "{msg}");
            assert!(msg.contains("topic /odom, message #250 "), "{msg}");
        }
    }

    #[test]
    fn a_corrupt_later_chunk_is_reported() {
        let mut d = bag(16 << 10);
        // The last chunk record: walk the top-level records.
        let (mut p, mut last) = (8usize, None);
        while p + 9 <= d.len() - 8 {
            let len = u64::from_le_bytes(d[p + 1..p + 9].try_into().unwrap()) as usize;
            if d[p] == OP_CHUNK {
                last = Some((p + 9, len));
            }
            p += 9 + len;
        }
        let (body, len) = last.unwrap();
        d[body + len - 20] ^= 0x55;
        let e = read_bytes(Path::new("bad.mcap"), &d, &ReadOptions::default()).unwrap_err();
        let msg = e.to_string();
        assert!(matches!(e.kind, IngestErrorKind::Mcap(_)), "{msg}");
        assert!(msg.contains("bad.mcap") && msg.contains("corrupt"), "{msg}");
    }
}
