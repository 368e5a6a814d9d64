//! A generic walk over every record of an MCAP file, whatever its profile or encodings: the
//! top-level records in file order and, in place of each chunk, the records it holds
//! (decompressed and CRC-checked by [`Inflater`]). `inspect` describes a file with it, `cat`
//! prints its messages, and the MCAP conformance suite checks it (`tests/it/mcap_conformance.rs`).
//!
//! What is checked on the way: the magic at both ends, every record length against the file
//! (and, inside a chunk, against the chunk), the data section's CRC at `DataEnd`, the summary
//! section's CRC at `Footer`, each chunk's CRC and size, each attachment's CRC (by the record
//! parser), and that nothing follows the footer but the end magic. Records are parsed by the `mcap` crate's record parser ([`mcap::parse_record`]).

use super::chunks::{check_data_end, check_footer, Fields, Inflater, OP_CHUNK};
use super::container::{explain, mcap_err};
use crate::IngestErrorKind;
use mcap::records::Record;
use mcap::McapError;

const OP_FOOTER: u8 = 0x02;
const OP_DATA_END: u8 = 0x0F;

/// A chunk as the walk meets it, before its records.
#[derive(Clone, Debug)]
pub struct ChunkInfo {
    /// `zstd`, `lz4`, or empty for none.
    pub compression: String,
    pub compressed_size: u64,
    pub uncompressed_size: u64,
    pub message_start_time: u64,
    pub message_end_time: u64,
}

/// What the walk hands its visitor, in file order.
pub enum Item<'a> {
    /// A chunk starts; its records follow as [`Item::Record`]s with `in_chunk` set.
    Chunk(ChunkInfo),
    /// Any record but a chunk (top level, or inside the chunk announced last).
    Record { record: Record<'a>, in_chunk: bool },
}

/// Walks every record of `data` (a whole MCAP file) in file order; the visitor may stop the
/// walk with an error, which is returned as it is.
pub fn walk<F>(data: &[u8], mut visit: F) -> Result<(), IngestErrorKind>
where
    F: FnMut(Item<'_>) -> Result<(), IngestErrorKind>,
{
    let len = data.len();
    let magic = mcap::MAGIC.len();
    if !data.starts_with(mcap::MAGIC) {
        return Err(mcap_err("wrong magic bytes: not an MCAP file"));
    }
    if len < 2 * magic || !data.ends_with(mcap::MAGIC) {
        return Err(mcap_err(format!(
            "the file ({len} bytes) does not end with the MCAP magic: it is truncated"
        )));
    }
    let bad = |e: McapError, at: usize| explain(&e, at, len);
    let end = len - magic;
    let mut inflater = Inflater::default();
    let mut p = magic;
    let mut summary_from: Option<usize> = None;
    loop {
        let (op, body, next) = top_record(data, p, end).map_err(|e| bad(e, p))?;
        match op {
            OP_CHUNK => {
                let chunk = inflater.chunk(&data[p..next], p, len)?;
                visit(Item::Chunk(ChunkInfo {
                    compression: String::from_utf8_lossy(chunk.compression).into_owned(),
                    compressed_size: chunk.compressed_size as u64,
                    uncompressed_size: chunk.records.len() as u64,
                    message_start_time: chunk.message_start_time,
                    message_end_time: chunk.message_end_time,
                }))?;
                chunk_records(chunk.records, len, p, &mut visit)?;
            }
            OP_DATA_END if summary_from.is_none() => {
                check_data_end(data, body, p)?;
                summary_from = Some(next);
                visit(parsed(op, body, p, len)?)?;
            }
            OP_FOOTER => {
                check_footer(data, body, p, next, summary_from)?;
                return visit(parsed(op, body, p, len)?);
            }
            _ => visit(parsed(op, body, p, len)?)?,
        }
        p = next;
    }
}

/// The top-level record at `p`: opcode, body and where the next record starts.
fn top_record(data: &[u8], p: usize, end: usize) -> Result<(u8, &[u8], usize), McapError> {
    let mut f = Fields(data.get(p..end).unwrap_or(&[]));
    let Some(&[op]) = f.take(1) else {
        return Err(McapError::UnexpectedEof);
    };
    let n = f.u64().ok_or(McapError::UnexpectedEof)?;
    if n > data.len() as u64 {
        return Err(McapError::RecordTooLarge { opcode: op, len: n });
    }
    let body = f.take(n as usize).ok_or(McapError::UnexpectedEof)?;
    Ok((op, body, p + 9 + body.len()))
}

fn parsed<'a>(op: u8, body: &'a [u8], at: usize, len: usize) -> Result<Item<'a>, IngestErrorKind> {
    let record = mcap::parse_record(op, body).map_err(|e| explain(&e, at, len))?;
    Ok(Item::Record {
        record,
        in_chunk: false,
    })
}

/// The records of one decompressed chunk (the chunk record is at `at` in the file).
fn chunk_records<F>(
    mut rest: &[u8],
    file_len: usize,
    at: usize,
    visit: &mut F,
) -> Result<(), IngestErrorKind>
where
    F: FnMut(Item<'_>) -> Result<(), IngestErrorKind>,
{
    let bad = |e: McapError| explain(&e, at, file_len);
    while let Some((&op, after)) = rest.split_first() {
        let mut f = Fields(after);
        let body = f.bytes(true).ok_or_else(|| bad(McapError::UnexpectedEoc))?;
        rest = f.0;
        let record = mcap::parse_record(op, body).map_err(bad)?;
        visit(Item::Record {
            record,
            in_chunk: true,
        })?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;
    use std::io::Cursor;

    fn file(compression: Option<mcap::Compression>) -> Vec<u8> {
        let mut out = Cursor::new(Vec::new());
        {
            let mut w = mcap::WriteOptions::new()
                .compression(compression)
                .chunk_size(Some(64))
                .create(&mut out)
                .unwrap();
            let s = w.add_schema("S", "x", b"abc").unwrap();
            let c = w.add_channel(s, "/t", "y", &BTreeMap::new()).unwrap();
            for i in 0..20u32 {
                let h = mcap::records::MessageHeader {
                    channel_id: c,
                    sequence: i,
                    log_time: u64::from(i) * 10,
                    publish_time: u64::from(i),
                };
                w.write_to_known_channel(&h, &i.to_le_bytes()).unwrap();
            }
            w.finish().unwrap();
        }
        out.into_inner()
    }

    /// (sequence, log time, data) of one message.
    type Msg = (u32, u64, Vec<u8>);

    fn messages(data: &[u8]) -> Result<(Vec<Msg>, usize), IngestErrorKind> {
        let mut msgs = Vec::new();
        let mut chunks = 0;
        walk(data, |it| {
            match it {
                Item::Chunk(_) => chunks += 1,
                Item::Record {
                    record: Record::Message { header, data },
                    ..
                } => msgs.push((header.sequence, header.log_time, data.into_owned())),
                _ => {}
            }
            Ok(())
        })?;
        Ok((msgs, chunks))
    }

    #[test]
    fn every_message_of_every_compression_in_order() {
        for c in [
            None,
            Some(mcap::Compression::Zstd),
            Some(mcap::Compression::Lz4),
        ] {
            let (msgs, chunks) = messages(&file(c)).unwrap();
            assert_eq!(msgs.len(), 20, "{c:?}");
            assert!(chunks > 1, "{c:?}: {chunks} chunks");
            for (i, (seq, t, d)) in msgs.iter().enumerate() {
                assert_eq!((*seq, *t), (i as u32, i as u64 * 10));
                assert_eq!(d, &(i as u32).to_le_bytes());
            }
        }
    }

    #[test]
    fn damage_is_named() {
        let good = file(Some(mcap::Compression::Zstd));
        let mut cut = good.clone();
        cut.truncate(good.len() - 3);
        let e = messages(&cut).unwrap_err().to_string();
        assert!(e.contains("truncated"), "{e}");
        // A flipped byte in the middle of the data section: a chunk or data CRC fails.
        let mut flipped = good.clone();
        let mid = good.len() / 3;
        flipped[mid] ^= 0x55;
        let e = messages(&flipped).unwrap_err().to_string();
        assert!(e.contains("CRC") || e.contains("corrupt"), "{e}");
        assert!(messages(b"not an mcap file at all").is_err());
    }

    #[test]
    fn a_corrupt_attachment_is_named() {
        let mut out = Cursor::new(Vec::new());
        {
            let mut w = mcap::WriteOptions::new().create(&mut out).unwrap();
            let a = mcap::Attachment {
                log_time: 1,
                create_time: 2,
                name: "calib".into(),
                media_type: "text/plain".into(),
                data: std::borrow::Cow::Borrowed(b"hello attachment"),
            };
            w.attach(&a).unwrap();
            w.finish().unwrap();
        }
        let good = out.into_inner();
        assert!(messages(&good).is_ok());
        let at = good
            .windows(16)
            .position(|w| w == b"hello attachment")
            .unwrap();
        let mut bad = good.clone();
        bad[at] = b'j';
        let e = messages(&bad).unwrap_err().to_string();
        // Met before `DataEnd`, whose data-section CRC would catch it too.
        assert!(e.contains("attachment CRC mismatch"), "{e}");
    }
}
