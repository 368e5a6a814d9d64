//! MCAP container checks done before and around the `mcap` crate's reader: a cheap walk over the
//! top-level records that rejects chunks claiming impossible uncompressed sizes, and the
//! translation of the crate's errors into messages that say what is wrong with the file.

use crate::IngestErrorKind;
use mcap::sans_io::{LinearReader, LinearReaderOptions};
use mcap::McapError;

pub fn mcap_err(what: impl Into<String>) -> IngestErrorKind {
    IngestErrorKind::Mcap(what.into())
}

/// Explains an `mcap` crate error in the user's terms.
pub fn explain(e: &McapError, offset: usize, len: usize) -> IngestErrorKind {
    let hint = match e {
        McapError::BadMagic => "wrong magic bytes: not an MCAP file",
        McapError::UnexpectedEof => "the file ends in the middle of a record: it is truncated",
        McapError::UnexpectedEoc => {
            "a chunk ends in the middle of a record: the chunk is cut or corrupt"
        }
        McapError::BadChunkCrc { .. } => "chunk CRC mismatch: the chunk is corrupt",
        McapError::BadDataCrc { .. } => "data section CRC mismatch: the file is corrupt",
        McapError::BadSummaryCrc { .. } => "summary section CRC mismatch: the file is corrupt",
        McapError::BadAttachmentCrc { .. } => "attachment CRC mismatch: the attachment is corrupt",
        McapError::ChunkTooLarge(_) | McapError::RecordTooLarge { .. } => {
            "a record claims to be larger than the whole file: corrupt length"
        }
        McapError::BadChunkLength { .. } | McapError::BadSchemaLength { .. } => {
            "a length field points past the end of its record: corrupt"
        }
        McapError::DecompressionError(_) => "a chunk does not decompress: corrupt",
        McapError::UnsupportedCompression(_) => {
            "chunk compression not supported (zstd and lz4 are)"
        }
        _ => "invalid MCAP file",
    };
    mcap_err(format!("{hint} ({e}; near byte {offset} of {len})"))
}

/// Largest decompression ratio a chunk may claim (when it also claims more than
/// [`MAX_CHUNK_FLOOR`] bytes): an untrusted size field must not make us plan for gigabytes.
pub const MAX_CHUNK_RATIO: u64 = 1024;
/// Uncompressed chunk sizes up to this are always accepted, bytes.
pub const MAX_CHUNK_FLOOR: u64 = 64 << 20;

/// Walks the top-level records of the data section (length fields only, nothing decompressed)
/// and rejects a chunk whose claimed uncompressed size does not fit what it stores. Returns the
/// (start, end) of every chunk record found. Structural damage (a length past the end) stops
/// the walk and is left to the linear pass, which reports it with more context.
pub fn precheck_chunks(data: &[u8]) -> Result<Vec<(usize, usize)>, IngestErrorKind> {
    let mut chunks = Vec::new();
    let le64 = |p: usize| {
        data.get(p..p + 8)
            .map(|b| u64::from_le_bytes(b.try_into().unwrap_or([0; 8])))
    };
    let le32 = |p: usize| {
        data.get(p..p + 4)
            .map(|b| u32::from_le_bytes(b.try_into().unwrap_or([0; 4])))
    };
    let mut p = mcap::MAGIC.len();
    while let (Some(&op), Some(len)) = (data.get(p), le64(p + 1)) {
        let body = p + 9;
        let Some(end) = usize::try_from(len).ok().and_then(|l| body.checked_add(l)) else {
            break;
        };
        if end > data.len() || op == 0x0F {
            break;
        }
        if op == 0x06 {
            let (Some(usize_), Some(clen)) = (le64(body + 16), le32(body + 28)) else {
                break;
            };
            let Some(csize) = le64(body + 32 + clen as usize) else {
                break;
            };
            let compressed = clen > 0;
            let bad = if compressed {
                usize_ > MAX_CHUNK_FLOOR && usize_ / MAX_CHUNK_RATIO > csize
            } else {
                usize_ != csize
            };
            if bad {
                return Err(mcap_err(format!(
                    "the chunk at byte {p} claims {usize_} uncompressed bytes from {csize} stored bytes: a corrupt size, larger than the whole file ({} bytes) could hold",
                    data.len()
                )));
            }
            if !compressed {
                check_stored_records(data, p, body + 40 + clen as usize, csize, end)?;
            }
            chunks.push((p, end));
        }
        p = end;
    }
    Ok(chunks)
}

/// Checks that the records stored in an uncompressed chunk (bytes `start .. start + size`) each
/// fit inside it: the `mcap` crate's reader trusts these lengths and overflows (a panic, or a
/// wrapped length and a huge allocation in release builds) on one that runs past the chunk end.
fn check_stored_records(
    data: &[u8],
    chunk_at: usize,
    start: usize,
    size: u64,
    chunk_end: usize,
) -> Result<(), IngestErrorKind> {
    let Some(stop) = usize::try_from(size)
        .ok()
        .and_then(|n| start.checked_add(n))
    else {
        return Ok(());
    };
    if stop > chunk_end {
        // The chunk's own length fields disagree; the linear pass reports that.
        return Ok(());
    }
    let bad = |q: usize, what: String| {
        mcap_err(format!(
            "the uncompressed chunk at byte {chunk_at} is corrupt: the record at byte {q} {what}"
        ))
    };
    let mut q = start;
    while q < stop {
        let Some(head) = data.get(q..q + 9).filter(|_| q + 9 <= stop) else {
            return Err(bad(q, "is cut off by the end of the chunk".into()));
        };
        let len = u64::from_le_bytes(head[1..9].try_into().unwrap_or([0; 8]));
        let room = (stop - q - 9) as u64;
        if len > room {
            return Err(bad(
                q,
                format!("claims {len} bytes but only {room} are left in the chunk"),
            ));
        }
        q += 9 + len as usize;
    }
    Ok(())
}

/// Answers the linear reader's request for `n` more bytes from `data`, of which `*fed` were
/// given already (fewer at the end of the file: the reader then reports the truncation).
pub fn feed(reader: &mut LinearReader, data: &[u8], fed: &mut usize, n: usize) {
    let n = n.min(data.len() - *fed);
    reader.insert(n).copy_from_slice(&data[*fed..*fed + n]);
    reader.notify_read(n);
    *fed += n;
}

/// Options of the validating linear reader: chunk, data and summary CRCs checked, no record
/// longer than the file.
pub fn reader_options(data: &[u8]) -> LinearReaderOptions {
    LinearReaderOptions::default()
        .with_validate_chunk_crcs(true)
        .with_validate_data_section_crc(true)
        .with_validate_summary_section_crc(true)
        .with_record_length_limit(data.len())
}
