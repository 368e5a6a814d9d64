//! A scan's findings inside a copy of the MCAP log they came from, for Foxglove: every record of
//! the log copied (messages with their channel, sequence, times and bytes unchanged; metadata
//! and attachments), plus three channels in JSON:
//! - [`LOG_TOPIC`] (`foxglove.Log`): one line per alert (at its start, level warning) and per
//!   collision (at contact, level error) with the pair, score, lead time and the fault verdict;
//! - [`STATE_TOPIC`] (`mlcp_audit.PairState`): the pair's state (`clear`, `alert`, `collision`),
//!   gap and latest score at every sample of the log from 3 s before the pair's first event to
//!   1 s after its last, for the State Transitions and Plot panels;
//! - [`BOXES_TOPIC`] (`foxglove.SceneUpdate`): both vehicles' boxes as the log records them at
//!   those samples, coloured by that state, with the at-fault rule over the vehicle at fault
//!   once they touch.
//!
//! Times are the log's: the scan's relative seconds plus the log's start (the MCAP reader's
//! `start_time_ns`, the same the scan used). The new messages are merged into the copy in log
//! time order.

use super::load::EventRec;
use super::traces::Trace;
use mcap::records::{Metadata, Record};
use mcap::{Attachment, Channel, Message, MessageStream, Schema, WriteOptions, Writer};
use serde_json::{json, Value};
use std::borrow::Cow;
use std::collections::{BTreeMap, HashMap};
use std::io::{Seek, Write};
use std::sync::Arc;

/// The Foxglove log lines: one per alert and per collision.
pub const LOG_TOPIC: &str = "/mlcp_audit/events";
/// The pair's state at every trace point.
pub const STATE_TOPIC: &str = "/mlcp_audit/state";
/// Both vehicles' boxes at every trace point.
pub const BOXES_TOPIC: &str = "/mlcp_audit/boxes";
/// The frame the boxes are drawn in: the log's world frame, as `scan` reads it.
pub const FRAME_ID: &str = "world";

/// What to annotate a log with: its start, the scan's events of this log, each with its trace
/// (`traces.parquet`, for the scores) when the scan wrote one, and each pair's boxes.
#[derive(Clone, Debug)]
pub struct Findings {
    /// Absolute time of the scan's `t = 0` (ns since the Unix epoch).
    pub start_ns: i64,
    pub events: Vec<(EventRec, Option<Trace>)>,
    /// Per (ego, other) pair of the events, the log's samples where both vehicles have one:
    /// `(t, ego [x, y, yaw, length, width], other [...])` in time order ([`pair_boxes`]).
    pub boxes: PairBoxes,
}

/// Per (ego, other) pair, `(t, ego box, other box)` at the samples both vehicles share; a box
/// is `[x, y, yaw, length, width]`.
pub type PairBoxes = BTreeMap<(u64, u64), Vec<(f64, [f64; 5], [f64; 5])>>;

/// Seconds of boxes before a pair's first event and after its last.
pub const BOXES_BEFORE_S: f64 = 3.0;
pub const BOXES_AFTER_S: f64 = 1.0;

/// The boxes of `events`' pairs from the log's `frame`, at the samples both vehicles share,
/// from [`BOXES_BEFORE_S`] before each pair's first event to [`BOXES_AFTER_S`] after its last.
pub fn pair_boxes(frame: &mlcp_frame::TrajectoryFrame, events: &[EventRec]) -> PairBoxes {
    let mut span: BTreeMap<(u64, u64), (f64, f64)> = BTreeMap::new();
    for e in events {
        let end = e.end_t.max(e.collision_t.unwrap_or(e.end_t));
        let s = span
            .entry((e.ego_id, e.other_id))
            .or_insert((e.start_t, end));
        s.0 = s.0.min(e.start_t);
        s.1 = s.1.max(end);
    }
    let mut out = BTreeMap::new();
    for ((ego, other), (t0, t1)) in span {
        let (Some(a), Some(b)) = (frame.track(ego), frame.track(other)) else {
            continue;
        };
        let pose = |tr: &mlcp_frame::ActorTrack, i: usize| {
            [tr.x[i], tr.y[i], tr.yaw[i], tr.length[i], tr.width[i]]
        };
        let mut pts = Vec::new();
        let mut j = 0;
        for i in 0..a.t.len() {
            let t = a.t[i];
            if t < t0 - BOXES_BEFORE_S - 1e-9 || t > t1 + BOXES_AFTER_S + 1e-9 {
                continue;
            }
            while j < b.t.len() && b.t[j] < t - 1e-6 {
                j += 1;
            }
            if j < b.t.len() && (b.t[j] - t).abs() <= 1e-6 {
                pts.push((t, pose(&a, i), pose(&b, j)));
            }
        }
        out.insert((ego, other), pts);
    }
    out
}

/// What [`annotate`] wrote.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Written {
    /// Messages copied from the log.
    pub copied: usize,
    pub log_lines: usize,
    pub states: usize,
    pub scenes: usize,
}

/// Why a log could not be annotated.
#[derive(Debug, thiserror::Error)]
pub enum AnnotateError {
    #[error("not an MCAP file: {0}")]
    NotMcap(String),
    #[error("the MCAP file is unreadable: {0}")]
    Read(String),
    #[error("writing the annotated copy: {0}")]
    Write(String),
    #[error("an event's time {t} s lies outside the log's time range (start {start_ns} ns): the scan is not of this log")]
    Time { t: f64, start_ns: i64 },
}

/// JSON schemas of the three channels (the fields written; Foxglove picks its panels by the
/// schema name).
fn schema(name: &str) -> &'static str {
    match name {
        "foxglove.Log" => {
            r#"{"title":"foxglove.Log","type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"level":{"type":"integer","description":"1 debug, 2 info, 3 warning, 4 error, 5 fatal"},"message":{"type":"string"},"name":{"type":"string"},"file":{"type":"string"},"line":{"type":"integer"}}}"#
        }
        "mlcp_audit.PairState" => {
            r#"{"title":"mlcp_audit.PairState","type":"object","properties":{"ego_id":{"type":"integer"},"other_id":{"type":"integer"},"state":{"type":"string","enum":["clear","alert","collision"]},"score":{"type":["number","null"]},"gap_m":{"type":"number"}}}"#
        }
        _ => {
            r#"{"title":"foxglove.SceneUpdate","type":"object","properties":{"deletions":{"type":"array"},"entities":{"type":"array","items":{"type":"object","properties":{"timestamp":{"type":"object"},"frame_id":{"type":"string"},"id":{"type":"string"},"lifetime":{"type":"object"},"frame_locked":{"type":"boolean"},"metadata":{"type":"array"},"arrows":{"type":"array"},"cubes":{"type":"array","items":{"type":"object","properties":{"pose":{"type":"object"},"size":{"type":"object"},"color":{"type":"object"}}}},"spheres":{"type":"array"},"cylinders":{"type":"array"},"lines":{"type":"array"},"triangles":{"type":"array"},"texts":{"type":"array","items":{"type":"object","properties":{"pose":{"type":"object"},"billboard":{"type":"boolean"},"font_size":{"type":"number"},"scale_invariant":{"type":"boolean"},"color":{"type":"object"},"text":{"type":"string"}}}},"models":{"type":"array"}}}}}}"#
        }
    }
}

/// One new message: topic, log time (ns) and JSON payload.
struct Note {
    topic: &'static str,
    ns: u64,
    payload: Value,
}

fn stamp(ns: u64) -> Value {
    json!({ "sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000 })
}

/// The pair's state at `t` from the events of the pair.
fn state_at(pair: &[&EventRec], t: f64) -> &'static str {
    const EPS: f64 = 1e-6;
    if pair
        .iter()
        .any(|e| e.collision && e.collision_t.is_some_and(|c| t + EPS >= c))
    {
        "collision"
    } else if pair
        .iter()
        .any(|e| !e.collision && t + EPS >= e.start_t && t <= e.end_t + EPS)
    {
        "alert"
    } else {
        "clear"
    }
}

fn colour(state: &str) -> Value {
    let (r, g, b) = match state {
        "collision" => (0.86, 0.1, 0.1),
        "alert" => (1.0, 0.6, 0.0),
        _ => (0.2, 0.7, 0.3),
    };
    json!({ "r": r, "g": g, "b": b, "a": 0.8 })
}

fn pose(x: f64, y: f64, z: f64, yaw: f64) -> Value {
    json!({
        "position": { "x": x, "y": y, "z": z },
        "orientation": { "x": 0.0, "y": 0.0, "z": (yaw / 2.0).sin(), "w": (yaw / 2.0).cos() }
    })
}

/// A box entity `id` with pose `[x, y, yaw, length, width]`, visible for `life_ns`.
fn entity(
    id: String,
    ns: u64,
    life_ns: u64,
    b: &[f64; 5],
    state: &str,
    text: Option<String>,
) -> Value {
    let texts: Vec<Value> = text
        .map(|t| {
            json!({
                "pose": pose(b[0], b[1], 2.5, 0.0),
                "billboard": true,
                "font_size": 14.0,
                "scale_invariant": true,
                "color": { "r": 1.0, "g": 1.0, "b": 1.0, "a": 1.0 },
                "text": t,
            })
        })
        .into_iter()
        .collect();
    json!({
        "timestamp": stamp(ns),
        "frame_id": FRAME_ID,
        "id": id,
        "lifetime": stamp(life_ns),
        "frame_locked": false,
        "metadata": [{ "key": "state", "value": state }],
        "arrows": [], "spheres": [], "cylinders": [], "lines": [], "triangles": [], "models": [],
        "cubes": [{
            "pose": pose(b[0], b[1], 0.75, b[2]),
            "size": { "x": b[3], "y": b[4], "z": 1.5 },
            "color": colour(state),
        }],
        "texts": texts,
    })
}

fn verdict(e: &EventRec) -> String {
    match e.at_fault.as_str() {
        "ego" => format!("at fault: ego {} ({})", e.ego_id, e.rule),
        "other" => format!("at fault: other {} ({})", e.other_id, e.rule),
        _ => format!("fault unclear ({})", e.rule),
    }
}

fn log_line(e: &EventRec) -> (f64, Value) {
    let pair = format!("ego {} / other {}", e.ego_id, e.other_id);
    let fmt = |x: Option<f64>, unit: &str| x.map_or("–".to_string(), |v| format!("{v:.2}{unit}"));
    if e.collision {
        let t = e.collision_t.unwrap_or(e.start_t);
        let text = format!(
            "collision #{}: {pair} at {t:.2} s; {}; closing {}, alerted {} ahead",
            e.number,
            verdict(e),
            fmt(e.closing_speed_mps, " m/s"),
            fmt(e.lead_time_s, " s"),
        );
        (t, json!({ "level": 4, "message": text }))
    } else {
        let text = format!(
            "alert #{}: {pair} from {:.2} to {:.2} s, peak score {}, {}; {}",
            e.number,
            e.start_t,
            e.end_t,
            fmt(e.peak_score, ""),
            match (e.collision_t, e.lead_time_s) {
                (Some(c), Some(l)) => format!("{l:.2} s before the collision at {c:.2} s"),
                _ => "no collision followed".to_string(),
            },
            verdict(e),
        );
        (e.start_t, json!({ "level": 3, "message": text }))
    }
}

/// The new messages, sorted by log time.
fn notes(f: &Findings) -> Result<Vec<Note>, AnnotateError> {
    let abs = |t: f64| -> Result<u64, AnnotateError> {
        mlcp_scan::report::absolute_ns(Some(f.start_ns), t)
            .and_then(|ns| u64::try_from(ns).ok())
            .ok_or(AnnotateError::Time {
                t,
                start_ns: f.start_ns,
            })
    };
    let mut out = Vec::new();
    for (e, _) in &f.events {
        let (t, mut v) = log_line(e);
        let ns = abs(t)?;
        v["timestamp"] = stamp(ns);
        v["name"] = json!("mlcp-audit");
        v["file"] = json!("");
        v["line"] = json!(0);
        out.push(Note {
            topic: LOG_TOPIC,
            ns,
            payload: v,
        });
    }
    // Per pair: its events, the latest score of its traces, and its boxes.
    let mut pairs: BTreeMap<(u64, u64), Vec<usize>> = BTreeMap::new();
    for (i, (e, _)) in f.events.iter().enumerate() {
        pairs.entry((e.ego_id, e.other_id)).or_default().push(i);
    }
    for ((ego, other), idx) in pairs {
        let evs: Vec<&EventRec> = idx.iter().map(|&i| &f.events[i].0).collect();
        let fault_text = evs
            .iter()
            .find(|e| e.collision)
            .map(|e| (e.at_fault.clone(), verdict(e)));
        let mut scores: Vec<(f64, f64)> = idx
            .iter()
            .filter_map(|&i| f.events[i].1.as_ref())
            .flat_map(|tr| {
                tr.t.iter()
                    .zip(&tr.score)
                    .filter_map(|(t, s)| s.map(|s| (*t, s)))
            })
            .collect();
        scores.sort_by(|x, y| x.0.total_cmp(&y.0));
        let score_at = |t: f64| {
            let k = scores.partition_point(|p| p.0 <= t + 1e-9);
            (k > 0 && t - scores[k - 1].0 <= 0.2 + 1e-9).then(|| scores[k - 1].1)
        };
        let Some(points) = f.boxes.get(&(ego, other)) else {
            continue;
        };
        for (n, (t, eb, ob)) in points.iter().enumerate() {
            let ns = abs(*t)?;
            // Visible until the next sample (at most 1 s), so the boxes do not pile up.
            let next = points
                .get(n + 1)
                .map_or(0.1, |p| (p.0 - t).clamp(0.01, 1.0));
            let life = (next * 1e9) as u64;
            let state = state_at(&evs, *t);
            let gap = ((eb[0] - ob[0]).powi(2) + (eb[1] - ob[1]).powi(2)).sqrt();
            out.push(Note {
                topic: STATE_TOPIC,
                ns,
                payload: json!({
                    "ego_id": ego, "other_id": other, "state": state,
                    "score": score_at(*t), "gap_m": gap,
                }),
            });
            let label = |who: &str| match (&fault_text, state) {
                (Some((party, text)), "collision") if party == who => Some(text.clone()),
                _ => None,
            };
            out.push(Note {
                topic: BOXES_TOPIC,
                ns,
                payload: json!({
                    "deletions": [],
                    "entities": [
                        entity(format!("ego_{ego}"), ns, life, eb, state, label("ego")),
                        entity(format!("other_{other}"), ns, life, ob, state, label("other")),
                    ],
                }),
            });
        }
    }
    out.sort_by_key(|n| n.ns);
    Ok(out)
}

/// Writes a copy of the MCAP `log` with `findings` to `out`; returns what was written and
/// `out` back (to flush and close).
pub fn annotate<W: Write + Seek>(
    log: &[u8],
    findings: &Findings,
    out: W,
) -> Result<(Written, W), AnnotateError> {
    if !log.starts_with(mcap::MAGIC) {
        return Err(AnnotateError::NotMcap(
            "no MCAP magic at the start (annotate copies MCAP logs only)".into(),
        ));
    }
    let read = |e: mcap::McapError| AnnotateError::Read(e.to_string());
    let write = |e: mcap::McapError| AnnotateError::Write(e.to_string());
    // The header's profile, the top-level metadata and attachments, and the ids in use.
    let mut profile = String::new();
    let mut metadata: Vec<Metadata> = Vec::new();
    let mut attachments: Vec<Attachment> = Vec::new();
    for rec in mcap::read::LinearReader::new(log).map_err(read)? {
        match rec.map_err(read)? {
            Record::Header(h) => profile = h.profile,
            Record::Metadata(m) => metadata.push(m),
            Record::Attachment { header, data, .. } => attachments.push(Attachment {
                log_time: header.log_time,
                create_time: header.create_time,
                name: header.name,
                media_type: header.media_type,
                data,
            }),
            _ => {}
        }
    }
    let (mut max_channel, mut max_schema) = (0u16, 0u16);
    for m in MessageStream::new(log).map_err(read)? {
        let m = m.map_err(read)?;
        max_channel = max_channel.max(m.channel.id);
        if let Some(s) = &m.channel.schema {
            max_schema = max_schema.max(s.id);
        }
    }
    let new_notes = notes(findings)?;
    let mut w = Writer::with_options(out, WriteOptions::new().profile(profile)).map_err(write)?;
    let mut channels: HashMap<&str, Arc<Channel>> = HashMap::new();
    for (k, (topic, name)) in [
        (LOG_TOPIC, "foxglove.Log"),
        (STATE_TOPIC, "mlcp_audit.PairState"),
        (BOXES_TOPIC, "foxglove.SceneUpdate"),
    ]
    .into_iter()
    .enumerate()
    {
        let id = |max: u16| {
            max.checked_add(1 + k as u16)
                .ok_or_else(|| AnnotateError::Write("the log uses every channel id".into()))
        };
        let schema = Arc::new(Schema {
            id: id(max_schema)?,
            name: name.to_string(),
            encoding: "jsonschema".into(),
            data: Cow::Borrowed(schema(name).as_bytes()),
        });
        channels.insert(
            topic,
            Arc::new(Channel {
                id: id(max_channel)?,
                topic: topic.to_string(),
                schema: Some(schema),
                message_encoding: "json".into(),
                metadata: BTreeMap::new(),
            }),
        );
    }
    let mut written = Written::default();
    let mut sequence: HashMap<&str, u32> = HashMap::new();
    let mut pending = new_notes.into_iter().peekable();
    let mut put =
        |w: &mut Writer<W>, n: Note, written: &mut Written| -> Result<(), AnnotateError> {
            let seq = sequence.entry(n.topic).or_insert(0);
            *seq += 1;
            let data =
                serde_json::to_vec(&n.payload).map_err(|e| AnnotateError::Write(e.to_string()))?;
            w.write(&Message {
                channel: channels[n.topic].clone(),
                sequence: *seq,
                log_time: n.ns,
                publish_time: n.ns,
                data: Cow::Owned(data),
            })
            .map_err(|e| AnnotateError::Write(e.to_string()))?;
            match n.topic {
                LOG_TOPIC => written.log_lines += 1,
                STATE_TOPIC => written.states += 1,
                _ => written.scenes += 1,
            }
            Ok(())
        };
    for m in MessageStream::new(log).map_err(read)? {
        let m = m.map_err(read)?;
        while pending.peek().is_some_and(|n| n.ns < m.log_time) {
            let n = pending.next().expect("peeked");
            put(&mut w, n, &mut written)?;
        }
        w.write(&m).map_err(write)?;
        written.copied += 1;
    }
    for n in pending {
        put(&mut w, n, &mut written)?;
    }
    for m in &metadata {
        w.write_metadata(m).map_err(write)?;
    }
    for a in &attachments {
        w.attach(a).map_err(write)?;
    }
    w.finish().map_err(write)?;
    Ok((written, w.into_inner()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ev(number: u64, collision: bool, start: f64, end: f64, tc: Option<f64>) -> EventRec {
        EventRec {
            scan: 0,
            log: "a.mcap".into(),
            number,
            ego_id: 0,
            other_id: 1,
            collision,
            start_t: start,
            end_t: end,
            peak_score: (!collision).then_some(0.9),
            collision_t: tc,
            lead_time_s: tc.map(|c| c - start),
            at_fault: "other".into(),
            rule: "cut_in".into(),
            closing_speed_mps: Some(6.0),
            min_gap_m: Some(0.0),
            min_ttc_s: None,
            evidence: String::new(),
            grade: None,
        }
    }

    #[test]
    fn states_follow_the_alert_window_and_the_contact() {
        let a = ev(1, false, 9.7, 11.6, Some(11.61));
        let c = ev(2, true, 11.61, 11.61, Some(11.61));
        let pair = [&a, &c];
        assert_eq!(state_at(&pair, 9.0), "clear");
        assert_eq!(state_at(&pair, 9.7), "alert");
        assert_eq!(state_at(&pair, 11.6), "alert");
        assert_eq!(state_at(&pair, 11.61), "collision");
        assert_eq!(state_at(&pair, 12.0), "collision");
        assert!(verdict(&c).contains("other 1 (cut_in)"));
    }

    #[test]
    fn notes_are_time_ordered_and_times_outside_the_range_are_errors() {
        let tr = Trace {
            t: vec![9.6, 9.8, 11.8],
            ego: vec![[0.0, 0.0, 0.0, 4.5, 1.8]; 3],
            other: vec![[10.0, 3.5, 0.1, 4.5, 1.8]; 3],
            score: vec![None, Some(0.9), Some(1.0)],
            road: None,
        };
        let b = |t: f64| {
            (
                t,
                [t * 20.0, 0.0, 0.0, 4.5, 1.8],
                [t * 20.0 + 5.0, 3.5, 0.1, 4.5, 1.8],
            )
        };
        let f = Findings {
            start_ns: 1_000_000_000,
            events: vec![
                (ev(1, false, 9.7, 11.6, Some(11.61)), Some(tr.clone())),
                (ev(2, true, 11.61, 11.61, Some(11.61)), Some(tr)),
            ],
            boxes: BTreeMap::from([((0, 1), vec![b(9.6), b(9.8), b(11.7)])]),
        };
        let n = notes(&f).unwrap();
        assert!(n.windows(2).all(|w| w[0].ns <= w[1].ns));
        // Two log lines; three samples, each a state and a scene.
        assert_eq!(n.iter().filter(|x| x.topic == LOG_TOPIC).count(), 2);
        let states: Vec<&Note> = n.iter().filter(|x| x.topic == STATE_TOPIC).collect();
        assert_eq!(states.len(), 3);
        // The latest score within 0.2 s: none at 9.6, 0.9 at 9.8, none at 11.7 (11.8 is later).
        assert_eq!(states[0].payload["score"], Value::Null);
        assert_eq!(states[1].payload["score"], 0.9);
        assert_eq!(states[2].payload["state"], "collision");
        let last = n.iter().rfind(|x| x.topic == BOXES_TOPIC).unwrap();
        let other = &last.payload["entities"][1];
        assert_eq!(other["metadata"][0]["value"], "collision");
        assert!(other["texts"][0]["text"]
            .as_str()
            .unwrap()
            .contains("cut_in"));
        assert_eq!(
            last.payload["entities"][0]["texts"]
                .as_array()
                .unwrap()
                .len(),
            0
        );
        let early = Findings {
            start_ns: 0,
            events: vec![(ev(1, false, -5.0, 1.0, None), None)],
            boxes: BTreeMap::new(),
        };
        assert!(matches!(notes(&early), Err(AnnotateError::Time { .. })));
    }

    #[test]
    fn a_file_without_the_magic_is_refused() {
        let f = Findings {
            start_ns: 0,
            events: vec![],
            boxes: BTreeMap::new(),
        };
        let out = std::io::Cursor::new(Vec::new());
        let e = annotate(b"t,actor_id\n0,1\n", &f, out).unwrap_err();
        assert!(matches!(e, AnnotateError::NotMcap(_)), "{e}");
    }
}
