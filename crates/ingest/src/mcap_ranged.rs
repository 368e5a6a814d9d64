//! MCAP read through ranged requests (objects in storage): the footer and summary first, then
//! only the chunk and metadata records the summary's indexes list, decoded by the same parallel
//! chunk path as a mapped file ([`super::mcap::read_sparse`]). A bag without a summary, or whose
//! summary does not account for every message, is fetched whole and read as bytes.

use super::mcap::{read_bytes, read_sparse, wanted_channels};
use super::ros2::container::mcap_err;
use super::{IngestError, IngestErrorKind, Log, ReadOptions};
use std::ops::Range;
use std::path::Path;

/// Bytes of an object that can be fetched by range (one request per range, in parallel).
pub trait RangeSource: Sync {
    /// The object's size in bytes.
    fn size(&self) -> u64;
    /// The bytes of each range, in order. The error names no credentials.
    fn fetch(&self, ranges: &[Range<u64>]) -> Result<Vec<bytes::Bytes>, String>;
    /// The bytes of one range.
    fn fetch_one(&self, range: Range<u64>) -> Result<bytes::Bytes, String> {
        let mut v = self.fetch(std::slice::from_ref(&range))?;
        v.pop().ok_or_else(|| format!("no bytes for {range:?}"))
    }
}

/// Bytes read from the end first: the footer, and with it most summaries.
const TAIL_BYTES: u64 = 16 * 1024;
/// Footer record (opcode, length, summary start, summary offset start, CRC) plus the magic.
const FOOTER_BYTES: u64 = 1 + 8 + 8 + 8 + 4 + 8;
/// The start of the file fetched with the footer: the magic and the header record.
const HEAD_BYTES: u64 = 1024;

/// Reads a bag from `src` (`name` names it in errors and metadata).
pub fn read_ranged(
    name: &Path,
    src: &dyn RangeSource,
    opts: &ReadOptions,
) -> Result<Log, IngestError> {
    let err = |k: IngestErrorKind| IngestError::new(name, k);
    let len = src.size();
    let io = |e: String| err(IngestErrorKind::Io(std::io::Error::other(e)));
    let whole = |src: &dyn RangeSource| -> Result<Log, IngestError> {
        let all = src.fetch_one(0..len).map_err(io)?;
        read_bytes(name, &all, opts)
    };
    if len < TAIL_BYTES + HEAD_BYTES {
        return whole(src);
    }
    let n = usize::try_from(len)
        .map_err(|_| err(mcap_err("the object is too large for this machine")))?;
    let got = src
        .fetch(&[0..HEAD_BYTES, len - TAIL_BYTES..len])
        .map_err(io)?;
    let footer = &got[1][(TAIL_BYTES - FOOTER_BYTES) as usize..];
    if footer[0] != 0x02 || &footer[footer.len() - 8..] != mcap::MAGIC {
        return Err(err(mcap_err(format!(
            "the object ({len} bytes) does not end with an MCAP footer and magic: it is truncated"
        ))));
    }
    let summary_start = u64::from_le_bytes(footer[9..17].try_into().unwrap_or([0; 8]));
    if summary_start == 0 || summary_start >= len {
        return whole(src);
    }
    // A zeroed buffer of the object's size (pages untouched stay unallocated) with the fetched
    // ranges in place, so offsets are those of the object.
    let mut data = vec![0u8; n];
    data[..HEAD_BYTES as usize].copy_from_slice(&got[0]);
    let tail_from = len - TAIL_BYTES;
    if summary_start < tail_from {
        let more = src.fetch_one(summary_start..tail_from).map_err(io)?;
        data[summary_start as usize..tail_from as usize].copy_from_slice(&more);
    }
    data[tail_from as usize..].copy_from_slice(&got[1]);
    let Some(summary) = mcap::Summary::read(&data).ok().flatten() else {
        return whole(src);
    };
    let wanted_ids = wanted_channels(&summary, opts).map_err(err)?;
    let mut chunks: Vec<(usize, usize)> = Vec::with_capacity(summary.chunk_indexes.len());
    // A chunk whose index lists none of the wanted channels is not fetched (a chunk without
    // message indexes is).
    let holds_wanted = |c: &mcap::records::ChunkIndex| {
        c.message_index_offsets.is_empty()
            || c.message_index_offsets
                .keys()
                .any(|id| wanted_ids.contains(id))
    };
    for c in summary.chunk_indexes.iter().filter(|c| holds_wanted(c)) {
        let end = c.chunk_start_offset.checked_add(c.chunk_length);
        match end {
            Some(e) if e <= summary_start && c.chunk_start_offset >= 8 => {
                chunks.push((c.chunk_start_offset as usize, e as usize))
            }
            _ => {
                return Err(err(mcap_err(format!(
                    "the summary lists a chunk at byte {} of {} bytes outside the data section",
                    c.chunk_start_offset, c.chunk_length
                ))))
            }
        }
    }
    if chunks.is_empty() {
        return whole(src);
    }
    chunks.sort_unstable();
    let metadata: Vec<(usize, usize)> = summary
        .metadata_indexes
        .iter()
        .filter_map(|m| {
            let e = m.offset.checked_add(m.length)?;
            (e <= summary_start).then_some((m.offset as usize, e as usize))
        })
        .collect();
    let wanted: Vec<Range<u64>> = chunks
        .iter()
        .chain(&metadata)
        .map(|&(s, e)| s as u64..e as u64)
        .filter(|r| r.start >= HEAD_BYTES || r.end > HEAD_BYTES)
        .collect();
    let fetched = src.fetch(&wanted).map_err(io)?;
    for (r, b) in wanted.iter().zip(&fetched) {
        data[r.start as usize..r.end as usize].copy_from_slice(b);
    }
    drop(fetched);
    match read_sparse(name, &data, &summary, &chunks, &metadata, opts)? {
        Some(log) => Ok(log),
        None => {
            drop(data);
            whole(src)
        }
    }
}

#[cfg(test)]
mod tests;
