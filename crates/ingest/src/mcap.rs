//! ROS 2 bags in MCAP (rosbag2 storage `mcap`, profile `ros2`) read into the canonical frame, and
//! written from it ([`write`], in [`super::ros2::bag_writer`]).
//!
//! Reading memory-maps the file. When the summary lists the channels and every message is in a
//! chunk (as rosbag2 and our writer store bags), one walk over the top-level records, in place in
//! the mapped file, checks the data and summary CRCs and record lengths and finds the chunks,
//! which are then decompressed (zstd, lz4) and decoded in parallel on the rayon pool, each into
//! its own run of samples ([`super::ros2::chunks`], [`super::ros2::part`]); the runs are merged
//! in file order, so the frame is the same as one sequential pass gives. Otherwise (no summary,
//! messages outside chunks) the `mcap` crate's sans-I/O linear reader reads the file in one
//! sequential pass, chunks decompressed as they come. Either way chunk CRCs are checked (on the
//! parallel path before a chunk's messages are decoded) and no record longer than the file is
//! accepted. Topics are picked by schema name:
//! `nav_msgs/msg/Odometry` is the ego, `derived_object_msgs/msg/ObjectArray` the others
//! ([`ReadOptions::ego_topic`] / [`ReadOptions::objects_topic`] override). Each picked topic's
//! schema text is parsed and compiled, and its messages are decoded by a field-extraction
//! [`Plan`](super::ros2::plan::Plan); the merged columns go to the frame builder whole.
//!
//! Conventions: the ego is actor [`DEFAULT_EGO_ID`] (0) of [`DEFAULT_EGO_LENGTH`] x
//! [`DEFAULT_EGO_WIDTH`] m unless the bag's `mlcp_audit.ego` metadata record says otherwise (our
//! writer stores it), or an object already uses id 0 (the ego then takes the largest object
//! id plus one, with a warning). Others are actors `Object.id`. Time is `header.stamp` when
//! non-zero, else the MCAP log time; `t` counts from the first sample,
//! [`LogMeta::start_time_ns`] keeps it absolute. The ego's acceleration is not in Odometry: the frame builder derives it.

use super::ros2::chunks::{unknown_channel, ChunkErr, Worker};
use super::ros2::map::{ObjectsDecoder, OdomDecoder};
use super::ros2::part::{self, Decoders, EgoIdentity, MsgError, Part, Totals};
use super::ros2::{msgdefs, schema};
use super::{IngestError, IngestErrorKind, Log, LogFormat, LogMeta, ReadOptions, TopicInfo};
use mcap::records::Record;
use mcap::sans_io::{LinearReadEvent, LinearReader};
use mlcp_frame::{schema as cols, FrameBuilder, TrajectoryFrame};
use polars::prelude::*;
use rayon::prelude::*;
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

pub use super::ros2::bag_writer::{write, write_to, Compression, WriteOptions};
pub use super::ros2::{
    DEFAULT_EGO_ID, DEFAULT_EGO_LENGTH, DEFAULT_EGO_WIDTH, METADATA_NAME, META_EGO_ID,
    META_EGO_LENGTH, META_EGO_WIDTH,
};

/// Reads a ROS 2 MCAP bag into the canonical frame. The file is unmapped before the frame is
/// assembled, so its pages and the frame's columns are not resident at the same time.
pub fn read(path: &Path, opts: &ReadOptions) -> Result<Log, IngestError> {
    let file = std::fs::File::open(path).map_err(|e| IngestError::new(path, e))?;
    // SAFETY: the map is read-only and only lives during this call; a file truncated by another
    // process while mapped can fault (SIGBUS), the usual caveat of memory-mapped readers.
    let map = unsafe { memmap2::Mmap::map(&file) }.map_err(|e| IngestError::new(path, e))?;
    let st = State::decode(&map, opts).map_err(|k| IngestError::new(path, k))?;
    drop(map);
    st.finish(path)
}

/// How many runs a bag decodes into: one per chunk on the parallel path, 1 when read
/// sequentially (for tests of the two paths).
#[cfg(test)]
pub(crate) fn runs_of(data: &[u8], opts: &ReadOptions) -> Result<usize, IngestErrorKind> {
    State::decode(data, opts).map(|s| s.parts.len())
}

/// Reads a bag already in memory (`path` only names it in errors and metadata).
pub fn read_bytes(path: &Path, data: &[u8], opts: &ReadOptions) -> Result<Log, IngestError> {
    State::decode(data, opts)
        .map_err(|k| IngestError::new(path, k))?
        .finish(path)
}

/// The ids of the channels a read decodes (the ego's and the objects' topics), from the summary.
pub fn wanted_channels(
    summary: &mcap::Summary,
    opts: &ReadOptions,
) -> Result<Vec<u16>, IngestErrorKind> {
    let mut st = State::new(opts);
    st.check_candidates(summary)?;
    st.channels_from(summary)?;
    Ok(st
        .channels
        .iter()
        .filter(|(_, c)| c.role != Role2::Skip)
        .map(|(&id, _)| id)
        .collect())
}

/// Reads a bag of which only some bytes are present in `data` (the object's full length, the
/// rest zero): the first record, the summary section, the chunk records (`chunks`, start and
/// end) that hold the [`wanted_channels`] by the summary's chunk index, and the metadata
/// records. Used for objects fetched by ranged requests ([`super::mcap_ranged`]): the data
/// section's CRC and the records between chunks cannot be checked, so the chunk CRCs are, and
/// each wanted channel's decoded messages must number what the summary's statistics say.
/// `Ok(None)`: the summary does not allow this (no per-channel statistics, messages outside
/// chunks, a chunk the reader must stream): fetch the whole object instead.
pub fn read_sparse(
    path: &Path,
    data: &[u8],
    summary: &mcap::Summary,
    chunks: &[(usize, usize)],
    metadata: &[(usize, usize)],
    opts: &ReadOptions,
) -> Result<Option<Log>, IngestError> {
    let err = |k: IngestErrorKind| IngestError::new(path, k);
    let Some(stats) = &summary.stats else {
        return Ok(None);
    };
    let mut st = State::new(opts);
    st.check_candidates(summary).map_err(err)?;
    st.channels_from(summary).map_err(err)?;
    let Some(parts) = st.decode_chunks(data, chunks).map_err(err)? else {
        return Ok(None);
    };
    for (&id, c) in &st.channels {
        if c.role == Role2::Skip {
            continue;
        }
        let decoded: u64 = parts.iter().map(|p| p.count_of(id)).sum();
        if stats.channel_message_counts.get(&id).copied() != Some(decoded) {
            return Ok(None);
        }
    }
    for &(start, end) in metadata {
        let rec = data
            .get(start + 9..end)
            .filter(|_| data.get(start) == Some(&0x0C))
            .ok_or_else(|| {
                err(mcap_err(format!(
                    "the metadata record at byte {start} is not where the summary says"
                )))
            })?;
        match mcap::parse_record(0x0C, rec) {
            Ok(Record::Metadata(m)) if m.name == METADATA_NAME => st.meta = m.metadata,
            Ok(_) => {}
            Err(e) => return Err(err(explain(&e, start, data.len()))),
        }
    }
    st.parts = parts;
    let mut log = st.finish(path)?;
    // Channels in chunks that were not fetched: their counts come from the statistics.
    for t in &mut log.meta.topics {
        let id = summary
            .channels
            .values()
            .find(|c| c.topic == t.name)
            .map(|c| c.id);
        if let Some(n) = id.and_then(|id| stats.channel_message_counts.get(&id)) {
            t.count = *n;
        }
    }
    Ok(Some(log))
}

use super::ros2::chunks::top_level_pass;
use super::ros2::container::{explain, feed, mcap_err, precheck_chunks, reader_options};
pub use super::ros2::container::{MAX_CHUNK_FLOOR, MAX_CHUNK_RATIO};

/// Which role a channel plays.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Role2 {
    Ego,
    Objects,
    Skip,
}

struct Channel {
    topic: String,
    schema_id: u16,
    encoding: String,
    role: Role2,
    count: u64,
}

struct State<'o> {
    opts: &'o ReadOptions,
    schemas: HashMap<u16, (String, String, Vec<u8>)>,
    channels: BTreeMap<u16, Channel>,
    dec: Decoders,
    /// Decoded runs of messages in file order: one per chunk, or one for a streamed file.
    parts: Vec<Part>,
    meta: BTreeMap<String, String>,
}

impl<'o> State<'o> {
    fn new(opts: &'o ReadOptions) -> Self {
        State {
            opts,
            schemas: HashMap::new(),
            channels: BTreeMap::new(),
            dec: Decoders::default(),
            parts: Vec::new(),
            meta: BTreeMap::new(),
        }
    }

    /// Checks the container, then decodes every message: chunk by chunk in parallel when the
    /// summary lists the channels and every message is in a chunk, else in one sequential pass.
    fn decode(data: &[u8], opts: &'o ReadOptions) -> Result<Self, IngestErrorKind> {
        if !data.starts_with(mcap::MAGIC) {
            return Err(mcap_err("wrong magic bytes: not an MCAP file"));
        }
        if data.len() < 2 * mcap::MAGIC.len() || !data.ends_with(mcap::MAGIC) {
            return Err(mcap_err(format!(
                "the file ({} bytes) does not end with the MCAP magic: it is truncated",
                data.len()
            )));
        }
        let clock = std::time::Instant::now();
        let chunks = precheck_chunks(data)?;
        // A damaged summary is left to the linear passes, which report it.
        let summary = mcap::Summary::read(data).ok().flatten();
        let mut st = State::new(opts);
        if let Some(s) = &summary {
            st.check_candidates(s)?;
            if !s.channels.is_empty()
                && !s.chunk_indexes.is_empty()
                && st.run_chunked(data, s, &chunks)?
            {
                log::debug!(
                    "mcap: {} chunks decoded in parallel in {:.1} ms",
                    st.parts.len(),
                    clock.elapsed().as_secs_f64() * 1e3
                );
                return Ok(st);
            }
            st = State::new(opts);
        }
        st.run(data)?;
        log::debug!(
            "mcap: decoded sequentially in {:.1} ms",
            clock.elapsed().as_secs_f64() * 1e3
        );
        Ok(st)
    }

    /// The sequential pass: every record in file order, chunks decompressed as they come.
    fn run(&mut self, data: &[u8]) -> Result<(), IngestErrorKind> {
        let mut reader = LinearReader::new_with_options(reader_options(data));
        self.parts = vec![Part::default()];
        let mut fed = 0usize;
        while let Some(ev) = reader.next_event() {
            match ev.map_err(|e| explain(&e, fed, data.len()))? {
                LinearReadEvent::ReadRequest(n) => feed(&mut reader, data, &mut fed, n),
                LinearReadEvent::Record { data: body, opcode } => {
                    let rec = mcap::parse_record(opcode, body)
                        .map_err(|e| explain(&e, fed, data.len()))?;
                    self.record(rec)?;
                }
            }
        }
        Ok(())
    }

    /// The parallel pass. Channels come from the summary; the chunks found by the container
    /// precheck are decompressed and decoded on the rayon pool, each into its own [`Part`],
    /// while one walk over the top-level records (chunks not opened, [`top_level_pass`]) checks
    /// the data and summary CRCs and record lengths and confirms the chunk list. Returns `false`
    /// (nothing kept) when the file needs the sequential pass instead: a message outside any
    /// chunk, a channel or schema the summary lacks, or chunk lists that disagree.
    fn run_chunked(
        &mut self,
        data: &[u8],
        summary: &mcap::Summary,
        chunks: &[(usize, usize)],
    ) -> Result<bool, IngestErrorKind> {
        self.channels_from(summary)?;
        let (top, parts) =
            rayon::join(|| top_level_pass(data), || self.decode_chunks(data, chunks));
        let Some(parts) = parts? else {
            return Ok(false);
        };
        let Some(top) = top? else {
            return Ok(false);
        };
        if top.chunks != chunks {
            return Ok(false);
        }
        for rec in top.records {
            match rec {
                Record::Channel(c) if !self.channels.contains_key(&c.id) => return Ok(false),
                Record::Schema { header, .. } if !self.schemas.contains_key(&header.id) => {
                    return Ok(false)
                }
                Record::Metadata(m) if m.name == METADATA_NAME => self.meta = m.metadata,
                _ => {}
            }
        }
        self.parts = parts;
        Ok(true)
    }

    /// Schemas and channels from the summary.
    fn channels_from(&mut self, summary: &mcap::Summary) -> Result<(), IngestErrorKind> {
        let mut schemas: Vec<_> = summary.schemas.values().collect();
        schemas.sort_by_key(|s| s.id);
        for s in schemas {
            self.schemas
                .entry(s.id)
                .or_insert_with(|| (s.name.clone(), s.encoding.clone(), s.data.to_vec()));
        }
        let mut channels: Vec<_> = summary.channels.values().collect();
        channels.sort_by_key(|c| c.id);
        for c in channels {
            self.add_channel(mcap::records::Channel {
                id: c.id,
                schema_id: c.schema.as_ref().map_or(0, |s| s.id),
                topic: c.topic.clone(),
                message_encoding: c.message_encoding.clone(),
                metadata: c.metadata.clone(),
            })?;
        }
        Ok(())
    }

    /// Decompresses and decodes the chunk records `chunks` (start, end) of `data` on the rayon
    /// pool, one [`Part`] each, in file order. `None`: the file needs the sequential pass.
    fn decode_chunks(
        &self,
        data: &[u8],
        chunks: &[(usize, usize)],
    ) -> Result<Option<Vec<Part>>, IngestErrorKind> {
        let known: Vec<u16> = self.channels.keys().copied().collect();
        let dec = &self.dec;
        let results = chunks
            .par_iter()
            .map_init(
                || Worker::new(dec.clone(), data.len()),
                |w, &(start, end)| w.chunk(&data[start..end], start, &known),
            )
            .collect::<Vec<Result<Part, ChunkErr>>>();
        // Chunk errors first: the sequential pass meets them before the data section's CRC.
        let mut parts = Vec::with_capacity(results.len());
        for r in results {
            match r {
                Ok(p) => parts.push(p),
                Err(ChunkErr::Fallback) => return Ok(None),
                Err(ChunkErr::Kind(k)) => return Err(k),
                Err(ChunkErr::Msg(e)) => {
                    let before: u64 = parts.iter().map(|p: &Part| p.count_of(e.channel)).sum();
                    return Err(self.msg_error(MsgError {
                        index: before + e.index,
                        ..e
                    }));
                }
            }
        }
        Ok(Some(parts))
    }

    /// With a summary, every channel is known up front: several candidates for a role without
    /// an override are reported all at once.
    fn check_candidates(&self, summary: &mcap::Summary) -> Result<(), IngestErrorKind> {
        for (over, ty, flag) in [
            (&self.opts.ego_topic, msgdefs::ODOMETRY, "--ego-topic"),
            (
                &self.opts.objects_topic,
                msgdefs::OBJECT_ARRAY,
                "--objects-topic",
            ),
        ] {
            if over.is_some() {
                continue;
            }
            let mut topics: Vec<&str> = summary
                .channels
                .values()
                .filter(|c| c.schema.as_ref().is_some_and(|s| s.name == ty))
                .map(|c| c.topic.as_str())
                .collect();
            topics.sort_unstable();
            if topics.len() > 1 {
                return Err(mcap_err(format!(
                    "several {ty} topics ({}): pick one with {flag}",
                    topics.join(", ")
                )));
            }
        }
        Ok(())
    }

    fn record(&mut self, rec: Record<'_>) -> Result<(), IngestErrorKind> {
        match rec {
            Record::Schema { header, data } => {
                self.schemas
                    .entry(header.id)
                    .or_insert_with(|| (header.name, header.encoding, data.into_owned()));
            }
            Record::Channel(c) if !self.channels.contains_key(&c.id) => self.add_channel(c)?,
            Record::Message { header, data } => self.message(&header, &data)?,
            Record::Metadata(m) if m.name == METADATA_NAME => self.meta = m.metadata,
            _ => {}
        }
        Ok(())
    }

    fn schema_name(&self, id: u16) -> String {
        self.schemas
            .get(&id)
            .map(|s| s.0.clone())
            .unwrap_or_else(|| {
                if id == 0 {
                    "(no schema)".into()
                } else {
                    format!("(unknown schema {id})")
                }
            })
    }

    fn add_channel(&mut self, c: mcap::records::Channel) -> Result<(), IngestErrorKind> {
        let ty = self.schema_name(c.schema_id);
        let wants = |over: &Option<String>, want: &str| match over {
            Some(t) => *t == c.topic,
            None => ty == want,
        };
        let role = if wants(&self.opts.ego_topic, msgdefs::ODOMETRY) {
            Role2::Ego
        } else if wants(&self.opts.objects_topic, msgdefs::OBJECT_ARRAY) {
            Role2::Objects
        } else {
            Role2::Skip
        };
        if role != Role2::Skip {
            let want = if role == Role2::Ego {
                msgdefs::ODOMETRY
            } else {
                msgdefs::OBJECT_ARRAY
            };
            if ty != want {
                return Err(mcap_err(format!(
                    "topic {} has type {ty}, expected {want}",
                    c.topic
                )));
            }
            let taken = self.channels.values().find(|o| o.role == role);
            if let Some(o) = taken {
                let flag = if role == Role2::Ego {
                    "--ego-topic"
                } else {
                    "--objects-topic"
                };
                return Err(mcap_err(format!(
                    "several {want} topics ({}, {}): pick one with {flag}",
                    o.topic, c.topic
                )));
            }
            if c.message_encoding != "cdr" {
                return Err(mcap_err(format!(
                    "topic {} has message encoding `{}`, expected cdr",
                    c.topic, c.message_encoding
                )));
            }
            let layout = self.layout(c.schema_id, &c.topic)?;
            let serr = |e: schema::SchemaError| {
                IngestErrorKind::Schema(format!("topic {} ({ty}): {e}", c.topic))
            };
            if role == Role2::Ego {
                self.dec.odom = Some((c.id, OdomDecoder::new(&layout).map_err(serr)?));
            } else {
                self.dec.objs = Some((c.id, ObjectsDecoder::new(&layout).map_err(serr)?));
            }
        }
        self.channels.insert(
            c.id,
            Channel {
                topic: c.topic,
                schema_id: c.schema_id,
                encoding: c.message_encoding,
                role,
                count: 0,
            },
        );
        Ok(())
    }

    fn layout(&self, id: u16, topic: &str) -> Result<schema::Layout, IngestErrorKind> {
        let (name, enc, data) = self.schemas.get(&id).ok_or_else(|| {
            IngestErrorKind::Schema(format!(
                "topic {topic} refers to schema {id}, which the file does not define"
            ))
        })?;
        let e = |w: String| IngestErrorKind::Schema(format!("topic {topic} ({name}): {w}"));
        if enc != "ros2msg" {
            return Err(e(format!(
                "schema encoding `{enc}` is not supported (ros2msg is)"
            )));
        }
        let text = std::str::from_utf8(data).map_err(|_| e("schema text is not UTF-8".into()))?;
        schema::compile_text(name, text).map_err(|x| e(x.to_string()))
    }

    /// One message of the sequential pass.
    fn message(
        &mut self,
        h: &mcap::records::MessageHeader,
        data: &[u8],
    ) -> Result<(), IngestErrorKind> {
        if !self.channels.contains_key(&h.channel_id) {
            return Err(unknown_channel(h.sequence, h.channel_id));
        }
        let part = self.parts.last_mut().ok_or_else(|| mcap_err("no part"))?;
        part.message(&mut self.dec, h.channel_id, h.log_time, data)
            .map_err(|e| self.msg_error(e))
    }

    /// A message that does not decode, named by topic and its number on it.
    fn msg_error(&self, e: MsgError) -> IngestErrorKind {
        let topic = self
            .channels
            .get(&e.channel)
            .map_or("?", |c| c.topic.as_str());
        IngestErrorKind::Cdr(format!(
            "topic {topic}, message #{} (log time {} ns): {}",
            e.index, e.log_time, e.err
        ))
    }

    fn finish(mut self, path: &Path) -> Result<Log, IngestError> {
        let err = |k: IngestErrorKind| IngestError::new(path, k);
        for p in &self.parts {
            for &(id, n) in &p.counts {
                if let Some(c) = self.channels.get_mut(&id) {
                    c.count += n;
                }
            }
        }
        let topics: Vec<TopicInfo> = self
            .channels
            .values()
            .map(|c| TopicInfo {
                name: c.topic.clone(),
                message_type: self.schema_name(c.schema_id),
                count: c.count,
            })
            .collect();
        let list = || {
            topics
                .iter()
                .map(|t| format!("{} ({})", t.name, t.message_type))
                .collect::<Vec<_>>()
                .join(", ")
        };
        for (over, what) in [
            (&self.opts.ego_topic, "ego"),
            (&self.opts.objects_topic, "objects"),
        ] {
            if let Some(t) = over {
                if !self.channels.values().any(|c| &c.topic == t) {
                    return Err(err(mcap_err(format!(
                        "no topic named {t} for the {what} (topics: {})",
                        list()
                    ))));
                }
            }
        }
        let Some(ego_ch) = self.channels.values().find(|c| c.role == Role2::Ego) else {
            return Err(err(mcap_err(format!(
                "no {} topic for the ego (topics: {}); name one with --ego-topic",
                msgdefs::ODOMETRY,
                if topics.is_empty() {
                    "none".into()
                } else {
                    list()
                }
            ))));
        };
        let totals = Totals::of(&self.parts);
        if totals.n_ego == 0 {
            return Err(err(mcap_err(format!(
                "the ego topic {} has no messages",
                ego_ch.topic
            ))));
        }
        let mut warnings = self.skipped_warnings(&totals);
        let ego = self.ego_identity(&totals, &mut warnings).map_err(err)?;
        let t0 = totals.t0.unwrap_or(0);
        // ROS messages are SI by REP 103, so the builder's unit heuristics (km/h detection) are
        // off.
        let clock = std::time::Instant::now();
        let columns = part::merge(&mut self.parts, ego, t0)
            .ok_or_else(|| err(mcap_err("internal error: inconsistent row counts")))?;
        self.parts = Vec::new();
        let merged = clock.elapsed();
        let builder = FrameBuilder::from_columns(columns).trusted();
        let (frame, w) = builder.finish().map_err(|e| err(e.into()))?;
        log::debug!(
            "mcap: merged {} rows in {:.1} ms, frame built and validated in {:.1} ms",
            frame.len(),
            merged.as_secs_f64() * 1e3,
            (clock.elapsed() - merged).as_secs_f64() * 1e3
        );
        warnings.extend(w);
        let frame = if totals.min_ns < t0 {
            shift_time(frame, (t0 - totals.min_ns) as f64 / 1e9).map_err(err)?
        } else {
            frame
        };
        Ok(Log {
            frame,
            meta: LogMeta {
                path: path.to_path_buf(),
                format: LogFormat::Mcap,
                start_time_ns: Some(totals.min_ns.min(t0)),
                topics,
                warnings,
            },
        })
    }

    fn skipped_warnings(&self, totals: &Totals) -> Vec<String> {
        let mut w: Vec<String> = self
            .channels
            .values()
            .filter(|c| c.role == Role2::Skip)
            .map(|c| {
                format!(
                    "skipped topic {} ({}, {} message(s), encoding {}): not a mapped type",
                    c.topic,
                    self.schema_name(c.schema_id),
                    c.count,
                    c.encoding
                )
            })
            .collect();
        if totals.bad_shapes > 0 {
            w.push(format!(
                "{} object sample(s) had no usable BOX/SPHERE/CYLINDER/CONE dimensions; used {DEFAULT_EGO_LENGTH} x {DEFAULT_EGO_WIDTH} m",
                totals.bad_shapes
            ));
        }
        let classes = totals.classes.iter().enumerate().filter(|(_, n)| **n > 0);
        let non_vehicle: u64 = classes
            .clone()
            .filter(|(c, _)| !matches!(*c, 6..=9))
            .map(|(_, n)| n)
            .sum();
        if non_vehicle > 0 {
            let parts: Vec<String> = classes.map(|(c, n)| format!("{c}: {n}")).collect();
            w.push(format!(
                "objects that are not cars, trucks or motorcycles: scan skips pedestrians and bicycles unless --classes names them; samples per classification {}",
                parts.join(", ")
            ));
        }
        w
    }

    fn ego_identity(
        &self,
        totals: &Totals,
        warnings: &mut Vec<String>,
    ) -> Result<EgoIdentity, IngestErrorKind> {
        let num = |k: &str| -> Result<Option<f64>, IngestErrorKind> {
            match self.meta.get(k) {
                None => Ok(None),
                Some(v) => v.trim().parse::<f64>().map(Some).map_err(|_| {
                    mcap_err(format!(
                        "metadata {METADATA_NAME}: `{k}` = `{v}` is not a number"
                    ))
                }),
            }
        };
        let mut id = match self.meta.get(META_EGO_ID) {
            None => DEFAULT_EGO_ID,
            Some(v) => v.trim().parse::<u64>().map_err(|_| {
                mcap_err(format!(
                    "metadata {METADATA_NAME}: actor_id `{v}` is not an id"
                ))
            })?,
        };
        let length = num(META_EGO_LENGTH)?.unwrap_or(DEFAULT_EGO_LENGTH);
        let width = num(META_EGO_WIDTH)?.unwrap_or(DEFAULT_EGO_WIDTH);
        if self.meta.is_empty() {
            warnings.push(format!(
                "the ego is actor {id} with the default size {DEFAULT_EGO_LENGTH} x {DEFAULT_EGO_WIDTH} m (Odometry carries no dimensions)"
            ));
        }
        if !self.meta.contains_key(META_EGO_ID) && totals.default_id_taken {
            let new = totals.max_obj_id.unwrap_or(0) + 1;
            warnings.push(format!(
                "an object uses id {id}; the ego is actor {new} instead"
            ));
            id = new;
        }
        Ok(EgoIdentity { id, length, width })
    }
}

/// Adds `dt` to every `t` (when a later message carried an earlier stamp than the first one).
fn shift_time(frame: TrajectoryFrame, dt: f64) -> Result<TrajectoryFrame, IngestErrorKind> {
    let mut df = frame.into_df();
    let t: Vec<f64> = df
        .column(cols::T)?
        .f64()?
        .into_no_null_iter()
        .map(|t| t + dt)
        .collect();
    df.with_column(Column::new(cols::T.into(), t))?;
    Ok(TrajectoryFrame::new(df)?)
}
