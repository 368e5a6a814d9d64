//! Chunks of an MCAP file decoded on their own (on the rayon pool, one [`Worker`] per thread).
//! A chunk record is parsed here, its records decompressed in one call into a buffer the worker
//! keeps (zstd, lz4, or none: then they are read in place), their CRC checked, and the messages
//! decoded straight from that buffer into a [`Part`].
//!
//! This is the hot path of reading a bag, so it does not go through the `mcap` crate's
//! streaming reader: that one copies each compressed chunk into its own buffer, decompresses in
//! 64 KiB steps and parses every record header generically, which cost about a quarter of the
//! read. [`top_level_pass`] walks the top-level records in place for the same reason. The crate
//! still reads the summary, parses the schema, channel and metadata records and, in the
//! sequential fallback, reads everything; its error types name what is wrong here too
//! ([`explain`]). One difference from the sequential path: here a chunk's CRC is checked before
//! its messages are decoded, so a corrupt chunk is reported as corrupt rather than as the first
//! message that fails to decode.

use super::container::{explain, mcap_err};
use super::part::{Decoders, MsgError, Part};
use crate::IngestErrorKind;
use mcap::records::Record;
use mcap::McapError;
use std::io::Read;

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

/// Bytes of a message record's header: channel id, sequence, log time, publish time.
const MESSAGE_HEADER: usize = 2 + 4 + 8 + 8;

pub fn unknown_channel(sequence: u32, channel: u16) -> IngestErrorKind {
    mcap_err(format!(
        "message {sequence} refers to channel {channel}, which is not defined before it"
    ))
}

/// Little-endian fields read off a byte slice, front to back; `None` past its end.
pub struct Fields<'a>(pub &'a [u8]);

impl<'a> Fields<'a> {
    pub fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        if n > self.0.len() {
            return None;
        }
        let (a, b) = self.0.split_at(n);
        self.0 = b;
        Some(a)
    }
    pub fn u32(&mut self) -> Option<u32> {
        self.take(4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    pub fn u64(&mut self) -> Option<u64> {
        self.take(8)
            .and_then(|b| b.try_into().ok())
            .map(u64::from_le_bytes)
    }
    /// A `u32`- or `u64`-length-prefixed byte string.
    pub fn bytes(&mut self, wide: bool) -> Option<&'a [u8]> {
        let n = if wide {
            self.u64()?
        } else {
            u64::from(self.u32()?)
        };
        self.take(usize::try_from(n).ok()?)
    }
}

/// A chunk decompressor: the zstd context and output buffer, kept across chunks so that they are
/// allocated once per thread, not once per chunk. Also used by the generic record walk
/// ([`super::records`]).
#[derive(Default)]
pub struct Inflater {
    zstd: Option<zstd::bulk::Decompressor<'static>>,
    buf: Vec<u8>,
}

/// A chunk record's header fields and its records, decompressed and CRC-checked.
pub struct ChunkRecords<'a> {
    pub message_start_time: u64,
    pub message_end_time: u64,
    pub compression: &'a [u8],
    pub compressed_size: usize,
    pub records: &'a [u8],
}

impl Inflater {
    /// Decompresses one chunk record (opcode, length and body; `at` is its offset in the file
    /// of `file_len` bytes) and checks its CRC. The buffer is sized up front from the chunk's
    /// claimed uncompressed size only when that claim is a plausible ratio of what it stores
    /// ([`UPFRONT_RATIO`]); otherwise, and whenever the one-call decompression fails, the chunk is
    /// decompressed as a stream whose buffer grows only with real output, at most to the claim.
    pub fn chunk<'a>(
        &'a mut self,
        rec: &'a [u8],
        at: usize,
        file_len: usize,
    ) -> Result<ChunkRecords<'a>, IngestErrorKind> {
        let bad = |e: McapError| explain(&e, at, file_len);
        let cut = || {
            bad(McapError::BadChunkLength {
                header: rec.len() as u64,
                available: rec.len() as u64,
            })
        };
        let mut f = Fields(rec.get(9..).ok_or_else(cut)?);
        let (start, end) = (f.u64().ok_or_else(cut)?, f.u64().ok_or_else(cut)?);
        let size = f.u64().ok_or_else(cut)?;
        let crc = f.u32().ok_or_else(cut)?;
        let compression = f.bytes(false).ok_or_else(cut)?;
        let stored = f.bytes(true).ok_or_else(cut)?;
        let size = usize::try_from(size).map_err(|_| bad(McapError::ChunkTooLarge(size)))?;
        let undecodable = |e: std::io::Error| bad(McapError::DecompressionError(e.to_string()));
        let plausible = size <= stored.len().saturating_mul(UPFRONT_RATIO).max(1 << 20);
        let records: &[u8] = match compression {
            b"" => stored,
            b"zstd" => {
                self.buf.clear();
                let mut done = false;
                if plausible {
                    let z = match &mut self.zstd {
                        Some(z) => z,
                        None => self
                            .zstd
                            .insert(zstd::bulk::Decompressor::new().map_err(undecodable)?),
                    };
                    // A reservation the system refuses goes to the stream too.
                    done = self.buf.try_reserve(size).is_ok()
                        && z.decompress_to_buffer(stored, &mut self.buf).is_ok();
                }
                if !done {
                    // As the `mcap` crate reads a chunk: frame after frame until the claimed
                    // size is out, bytes after that ignored.
                    self.buf.clear();
                    zstd::stream::read::Decoder::with_buffer(stored)
                        .and_then(|d| read_at_most(d, size, &mut self.buf))
                        .map_err(undecodable)?;
                }
                &self.buf
            }
            b"lz4" => {
                self.buf.clear();
                if plausible {
                    // Only a hint: refused, the buffer grows with the output instead.
                    let _ = self.buf.try_reserve(size);
                }
                lz4::Decoder::new(stored)
                    .and_then(|d| read_at_most(d, size, &mut self.buf))
                    .map_err(undecodable)?;
                &self.buf
            }
            other => {
                let name = String::from_utf8_lossy(other).into_owned();
                return Err(bad(McapError::UnsupportedCompression(name)));
            }
        };
        if records.len() != size {
            return Err(bad(McapError::DecompressionError(format!(
                "the chunk holds {} bytes, its header says {size}",
                records.len()
            ))));
        }
        if crc != 0 {
            let calculated = crc32fast::hash(records);
            if calculated != crc {
                return Err(bad(McapError::BadChunkCrc {
                    saved: crc,
                    calculated,
                }));
            }
        }
        Ok(ChunkRecords {
            message_start_time: start,
            message_end_time: end,
            compression,
            compressed_size: stored.len(),
            records,
        })
    }
}

/// One thread's chunk decoder: the [`Inflater`], the channel decoders, and a capacity hint for
/// per-actor rows learnt from the previous chunk.
pub struct Worker {
    inflater: Inflater,
    file_len: usize,
    dec: Decoders,
    hint: usize,
}

impl Worker {
    pub fn new(dec: Decoders, file_len: usize) -> Self {
        Worker {
            inflater: Inflater::default(),
            file_len,
            dec,
            hint: 0,
        }
    }

    /// Decompresses ([`Inflater::chunk`]) and decodes one chunk record (`at` is its offset in
    /// the file, `known` the channel ids the summary lists, sorted). The chunk CRC is checked
    /// before any message is decoded.
    pub fn chunk(&mut self, rec: &[u8], at: usize, known: &[u16]) -> Result<Part, ChunkErr> {
        let file_len = self.file_len;
        let bad = |e: McapError| ChunkErr::Kind(explain(&e, at, file_len));
        let records = self
            .inflater
            .chunk(rec, at, file_len)
            .map_err(ChunkErr::Kind)?
            .records;
        let part = decode_records(records, known, &mut self.dec, self.hint, file_len, &bad)?;
        self.hint = part.largest_actor();
        Ok(part)
    }
}

/// Largest uncompressed-to-stored ratio (beyond 1 MiB) for which a chunk's buffer is sized
/// from its claimed size before decompressing. Real chunks compress 3-10x; a higher claim is
/// decompressed as a stream, so an untrusted size field cannot make us allocate it up front.
pub const UPFRONT_RATIO: usize = 64;

/// Reads up to `limit` bytes of `r` into `out`, growing it only as data arrives.
fn read_at_most(r: impl Read, limit: usize, out: &mut Vec<u8>) -> std::io::Result<usize> {
    r.take(limit as u64).read_to_end(out)
}

/// Decodes the records of one decompressed chunk into a [`Part`]. No record may be longer than
/// the file (as the `mcap` crate's reader has it on the sequential path).
fn decode_records(
    mut rest: &[u8],
    known: &[u16],
    dec: &mut Decoders,
    hint: usize,
    file_len: usize,
    bad: &dyn Fn(McapError) -> ChunkErr,
) -> Result<Part, ChunkErr> {
    let mut part = Part::with_hint(hint);
    while !rest.is_empty() {
        let Some((&op, after)) = rest.split_first() else {
            break;
        };
        let mut f = Fields(after);
        let body = f.bytes(true).ok_or_else(|| bad(McapError::UnexpectedEoc))?;
        if body.len() > file_len {
            let len = body.len() as u64;
            return Err(bad(McapError::RecordTooLarge { opcode: op, len }));
        }
        rest = f.0;
        match op {
            OP_MESSAGE if body.len() >= MESSAGE_HEADER => {
                let channel = u16::from_le_bytes([body[0], body[1]]);
                let sequence = u32::from_le_bytes([body[2], body[3], body[4], body[5]]);
                let log_time = u64::from_le_bytes(body[6..14].try_into().unwrap_or([0; 8]));
                if known.binary_search(&channel).is_err() {
                    return Err(ChunkErr::Kind(unknown_channel(sequence, channel)));
                }
                part.message(dec, channel, log_time, &body[MESSAGE_HEADER..])
                    .map_err(ChunkErr::Msg)?;
            }
            OP_MESSAGE | OP_CHANNEL => match mcap::parse_record(op, body).map_err(bad)? {
                Record::Channel(c) if known.binary_search(&c.id).is_err() => {
                    return Err(ChunkErr::Fallback)
                }
                _ => {}
            },
            _ => {}
        }
    }
    Ok(part)
}

/// What the top-level pass of the parallel read found: the chunk records' (start, end)
/// and the other top-level records that matter (schemas, channels, metadata).
pub struct TopLevel {
    pub chunks: Vec<(usize, usize)>,
    pub records: Vec<Record<'static>>,
}

/// One walk over the top-level records, read in place from the mapped file (chunks not
/// opened): record lengths are checked against the file, the data section's and the summary
/// section's CRCs against what `DataEnd` and `Footer` store (when they store one). `None` when
/// a message lies outside the chunks. (The `mcap` crate's linear reader copies the whole file
/// into its own zeroed buffer to do this: two passes over the file more than the CRCs need.)
/// The little-endian `u32` at byte `k` of a record body.
fn crc_at(body: &[u8], k: usize) -> Option<u32> {
    body.get(k..k + 4)
        .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// A `DataEnd` record at `p`: its data-section CRC (0: not written) over every byte before it.
pub(super) fn check_data_end(data: &[u8], body: &[u8], p: usize) -> Result<(), IngestErrorKind> {
    let bad = |e: McapError| explain(&e, p, data.len());
    let saved = crc_at(body, 0).ok_or_else(|| bad(McapError::UnexpectedEof))?;
    if saved != 0 {
        let calculated = crc32fast::hash(&data[..p]);
        if calculated != saved {
            return Err(bad(McapError::BadDataCrc { saved, calculated }));
        }
    }
    Ok(())
}

/// The `Footer` record at `p` (ending at `next`): summary_start, summary_offset_start,
/// summary_crc; the CRC covers the summary section (from `summary_from`, the byte after
/// `DataEnd`) up to and including summary_offset_start. Nothing may stand between the footer
/// and the end magic.
pub(super) fn check_footer(
    data: &[u8],
    body: &[u8],
    p: usize,
    next: usize,
    summary_from: Option<usize>,
) -> Result<(), IngestErrorKind> {
    let bad = |e: McapError| explain(&e, p, data.len());
    let end = data.len() - mcap::MAGIC.len();
    let saved = crc_at(body, 16).ok_or_else(|| bad(McapError::UnexpectedEof))?;
    if saved != 0 {
        let from = summary_from.unwrap_or(p);
        let calculated = crc32fast::hash(&data[from..p + 9 + 16]);
        if calculated != saved {
            return Err(bad(McapError::BadSummaryCrc { saved, calculated }));
        }
    }
    if next != end {
        return Err(mcap_err(format!(
            "{} bytes between the footer and the end magic: the file is corrupt",
            end - next
        )));
    }
    Ok(())
}

pub fn top_level_pass(data: &[u8]) -> Result<Option<TopLevel>, IngestErrorKind> {
    const OP_FOOTER: u8 = 0x02;
    const OP_DATA_END: u8 = 0x0F;
    let len = data.len();
    let bad = |e: McapError, at: usize| explain(&e, at, len);
    let magic = mcap::MAGIC.len();
    if len < 2 * magic {
        return Err(bad(McapError::UnexpectedEof, len));
    }
    let end = len - magic;
    let mut top = TopLevel {
        chunks: Vec::new(),
        records: Vec::new(),
    };
    let mut p = magic;
    // Where the summary section starts (the byte after `DataEnd`), once it was met.
    let mut summary_from: Option<usize> = None;
    loop {
        let mut f = Fields(data.get(p..end).unwrap_or(&[]));
        let Some(&[op]) = f.take(1) else {
            return Err(bad(McapError::UnexpectedEof, p));
        };
        let Some(n) = f.u64() else {
            return Err(bad(McapError::UnexpectedEof, p));
        };
        if n > len as u64 {
            return Err(bad(McapError::RecordTooLarge { opcode: op, len: n }, p));
        }
        let Some(body) = f.take(n as usize) else {
            return Err(bad(McapError::UnexpectedEof, p));
        };
        let next = p + 9 + body.len();
        match op {
            OP_MESSAGE if summary_from.is_none() => return Ok(None),
            OP_CHUNK if summary_from.is_none() => top.chunks.push((p, next)),
            OP_SCHEMA | OP_CHANNEL | OP_METADATA if summary_from.is_none() => {
                let rec = mcap::parse_record(op, body).map_err(|e| bad(e, p))?;
                top.records.push(rec.into_owned());
            }
            OP_DATA_END if summary_from.is_none() => {
                check_data_end(data, body, p)?;
                summary_from = Some(next);
            }
            OP_FOOTER => {
                check_footer(data, body, p, next, summary_from)?;
                return Ok(Some(top));
            }
            _ => {}
        }
        p = next;
    }
}

#[cfg(test)]
mod tests {
    use super::super::bag_writer::{write_to, WriteOptions};
    use super::super::cdr::Writer as CdrWriter;
    use super::super::map::{encode_odometry, OdomOut};
    use super::super::msgdefs;
    use super::super::synth::synthetic_frame;
    use super::OP_CHUNK;
    use crate::mcap::{read_bytes, runs_of};
    use crate::{IngestErrorKind, Log, ReadOptions};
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

    /// (opcode offset, body offset, body length) of the top-level records.
    fn top_records(d: &[u8]) -> Vec<(u8, usize, usize)> {
        let (mut p, mut out) = (8usize, Vec::new());
        while p + 9 <= d.len() - 8 {
            let len = u64::from_le_bytes(d[p + 1..p + 9].try_into().unwrap()) as usize;
            out.push((d[p], p + 9, len));
            p += 9 + len;
        }
        out
    }

    #[test]
    fn data_and_summary_crcs_are_checked() {
        let d0 = bag(16 << 10);
        let recs = top_records(&d0);
        let body_of = |op: u8| recs.iter().find(|r| r.0 == op).unwrap().1;
        // A byte of a metadata record (data section, outside any chunk): only the data CRC
        // covers it.
        let meta = body_of(0x0C);
        let mut d = d0.clone();
        d[meta + 6] ^= 0x01;
        let msg = read_bytes(Path::new("bad.mcap"), &d, &ReadOptions::default())
            .unwrap_err()
            .to_string();
        assert!(msg.contains("data section CRC mismatch"), "{msg}");
        // The footer's summary CRC.
        let footer = body_of(0x02);
        let mut d = d0.clone();
        d[footer + 16] ^= 0x01;
        let msg = read_bytes(Path::new("bad.mcap"), &d, &ReadOptions::default())
            .unwrap_err()
            .to_string();
        assert!(msg.contains("summary section CRC mismatch"), "{msg}");
        // Zero CRCs mean "not computed": accepted.
        let mut d = d0.clone();
        let data_end = body_of(0x0F);
        d[data_end..data_end + 4].fill(0);
        d[footer + 16..footer + 20].fill(0);
        assert!(read_bytes(Path::new("ok.mcap"), &d, &ReadOptions::default()).is_ok());
    }

    #[test]
    fn bytes_after_the_footer_are_reported() {
        let mut d = bag(16 << 10);
        let at = d.len() - 8;
        d.splice(at..at, [0u8; 5]);
        let e = read_bytes(Path::new("bad.mcap"), &d, &ReadOptions::default()).unwrap_err();
        assert!(matches!(e.kind, IngestErrorKind::Mcap(_)), "{e}");
    }

    /// `n` message records on channel 1, each the same odometry message (so they compress far
    /// beyond [`super::UPFRONT_RATIO`]).
    fn odometry_records(n: usize) -> Vec<u8> {
        let mut c = CdrWriter::new(true);
        encode_odometry(
            &mut c,
            &OdomOut {
                stamp_ns: 5_000_000_000,
                frame_id: "map",
                child_frame_id: "b",
                x: 1.0,
                y: 2.0,
                yaw: 0.0,
                vx: 20.0,
                vy: 0.0,
                yaw_rate: 0.0,
            },
        );
        let msg = c.into_bytes();
        let mut out = Vec::new();
        for _ in 0..n {
            out.push(super::OP_MESSAGE);
            out.extend_from_slice(&((22 + msg.len()) as u64).to_le_bytes());
            out.extend_from_slice(&1u16.to_le_bytes());
            out.extend_from_slice(&[0u8; 20]);
            out.extend_from_slice(&msg);
        }
        out
    }

    /// A chunk record (opcode and length included) storing `stored` for `records`.
    fn chunk_record(compression: &str, records: &[u8], stored: &[u8]) -> Vec<u8> {
        let mut body = Vec::new();
        body.extend_from_slice(&[0u8; 16]);
        body.extend_from_slice(&(records.len() as u64).to_le_bytes());
        body.extend_from_slice(&crc32fast::hash(records).to_le_bytes());
        body.extend_from_slice(&(compression.len() as u32).to_le_bytes());
        body.extend_from_slice(compression.as_bytes());
        body.extend_from_slice(&(stored.len() as u64).to_le_bytes());
        body.extend_from_slice(stored);
        let mut rec = vec![OP_CHUNK];
        rec.extend_from_slice(&(body.len() as u64).to_le_bytes());
        rec.extend_from_slice(&body);
        rec
    }

    fn odometry_worker(file_len: usize) -> super::Worker {
        let l = super::super::schema::compile_text(msgdefs::ODOMETRY, &msgdefs::odometry_text())
            .unwrap();
        let dec = super::Decoders {
            odom: Some((1, super::super::map::OdomDecoder::new(&l).unwrap())),
            objs: None,
        };
        super::Worker::new(dec, file_len)
    }

    #[test]
    fn unusual_but_valid_chunks_decode() {
        let records = odometry_records(3000);
        let z = zstd::bulk::compress(&records, 3).unwrap();
        assert!(records.len() > 64 * z.len(), "want a high ratio");
        let mut w = odometry_worker(1 << 30);
        // A high ratio: decompressed as a stream, not sized from the claim.
        let part = w.chunk(&chunk_record("zstd", &records, &z), 0, &[1]).ok();
        assert_eq!(part.map(|p| p.ego.len()), Some(3000));
        // Bytes after the last zstd frame (the `mcap` crate ignores them): the one-call
        // decompression refuses them, the stream reads the claimed size and stops.
        let few = odometry_records(20);
        let mut stored = zstd::bulk::compress(&few, 3).unwrap();
        stored.extend_from_slice(&[0xAB; 7]);
        let part = w.chunk(&chunk_record("zstd", &few, &stored), 0, &[1]).ok();
        assert_eq!(part.map(|p| p.ego.len()), Some(20));
        // Two zstd frames in one chunk.
        let mut two = zstd::bulk::compress(&few[..few.len() / 2], 1).unwrap();
        two.extend(zstd::bulk::compress(&few[few.len() / 2..], 1).unwrap());
        let part = w.chunk(&chunk_record("zstd", &few, &two), 0, &[1]).ok();
        assert_eq!(part.map(|p| p.ego.len()), Some(20));
    }

    #[test]
    fn a_record_longer_than_the_file_is_refused_inside_a_chunk() {
        let records = odometry_records(2);
        let z = zstd::bulk::compress(&records, 3).unwrap();
        let rec = chunk_record("zstd", &records, &z);
        // The "file" is shorter than one message record.
        let mut w = odometry_worker(300);
        match w.chunk(&rec, 0, &[1]) {
            Err(super::ChunkErr::Kind(k)) => {
                let msg = k.to_string();
                assert!(msg.contains("larger than the whole file"), "{msg}");
            }
            _ => panic!("expected an error"),
        }
    }

    #[test]
    fn a_corrupt_later_chunk_is_reported() {
        let mut d = bag(16 << 10);
        let (_, body, len) = *top_records(&d).iter().rfind(|r| r.0 == OP_CHUNK).unwrap();
        d[body + len - 20] ^= 0x55;
        let e = read_bytes(Path::new("bad.mcap"), &d, &ReadOptions::default()).unwrap_err();
        let msg = e.to_string();
        assert!(matches!(e.kind, IngestErrorKind::Mcap(_)), "{msg}");
        assert!(msg.contains("bad.mcap") && msg.contains("corrupt"), "{msg}");
    }
}
