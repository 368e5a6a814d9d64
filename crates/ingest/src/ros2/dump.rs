//! Every message of chosen ROS 2 topics of an MCAP file, decoded generically with the schema the
//! file stores ([`super::value`]) and rendered as JSON: the library side of `mlcp-audit cat`.
//!
//! The file is walked twice ([`super::records::walk`]): once to describe it (channels, types,
//! first log time; a requested topic that does not exist or cannot be decoded is an error before
//! anything is printed), once to decode and hand over the messages in file order.

use super::describe::{describe, McapDescription};
use super::records::{walk, Item};
use super::schema::Layout;
use super::srv_event::compile;
use super::value::{decode_value, write_json};
use crate::IngestErrorKind;
use mcap::records::Record;
use std::collections::HashMap;

/// Which messages to dump.
#[derive(Clone, Debug, Default)]
pub struct DumpOptions {
    /// Topics to dump; empty: every ROS 2 topic our decoder can read.
    pub topics: Vec<String>,
    /// Keep messages logged at least this many seconds after the file's first message.
    pub start_s: Option<f64>,
    /// Keep messages logged at most this many seconds after the file's first message.
    pub end_s: Option<f64>,
}

/// One decoded message.
pub struct Dumped<'a> {
    pub topic: &'a str,
    pub message_type: &'a str,
    pub log_time: u64,
    pub publish_time: u64,
    pub sequence: u32,
    /// The message as JSON text, fields in schema order.
    pub json: &'a str,
}

impl Dumped<'_> {
    /// The message as one JSON object: topic, log time, publish time, sequence, message.
    pub fn to_json_line(&self) -> String {
        format!(
            "{{\"topic\":{},\"log_time\":{},\"publish_time\":{},\"sequence\":{},\"message\":{}}}",
            serde_json::to_string(self.topic).unwrap_or_default(),
            self.log_time,
            self.publish_time,
            self.sequence,
            self.json
        )
    }
}

/// What the dump left out: topics that are not ROS 2 or that our decoder cannot read (only when
/// no topic was asked for by name).
pub type Skipped = Vec<String>;

/// Decodes the chosen messages of `data` and hands each to `sink` in file order; `sink` returns
/// `false` to stop early (e.g. the reader of a pipe went away).
pub fn dump<F>(data: &[u8], opts: &DumpOptions, mut sink: F) -> Result<Skipped, IngestErrorKind>
where
    F: FnMut(&Dumped<'_>) -> bool,
{
    let desc = describe(data)?;
    let (chosen, skipped) = choose(&desc, &opts.topics)?;
    let t0 = desc.start_time_ns.unwrap_or(0);
    let at = |s: Option<f64>, dflt: u64| {
        s.map_or(dflt, |s| {
            t0.saturating_add((s.max(0.0) * 1e9).round() as u64)
        })
    };
    let (lo, hi) = (at(opts.start_s, 0), at(opts.end_s, u64::MAX));
    let mut schemas: HashMap<u16, (String, Vec<u8>)> = HashMap::new();
    let mut layouts: HashMap<u16, (Layout, String)> = HashMap::new();
    let mut counts: HashMap<u16, u64> = HashMap::new();
    let mut json = String::new();
    let mut stopped = false;
    walk(data, |it| {
        let Item::Record { record, .. } = it else {
            return Ok(());
        };
        match record {
            Record::Schema { header, data } => {
                schemas
                    .entry(header.id)
                    .or_insert_with(|| (header.name, data.into_owned()));
            }
            Record::Channel(c) if chosen.contains_key(&c.id) && !layouts.contains_key(&c.id) => {
                let (name, text) = schemas.get(&c.schema_id).ok_or_else(|| {
                    IngestErrorKind::Schema(format!(
                        "topic {}: schema {} is not defined before its channel",
                        c.topic, c.schema_id
                    ))
                })?;
                layouts.insert(c.id, (layout(name, text, &c.topic)?, name.clone()));
            }
            Record::Message { header, data } if !stopped => {
                let Some(topic) = chosen.get(&header.channel_id) else {
                    return Ok(());
                };
                let n = counts.entry(header.channel_id).or_default();
                *n += 1;
                if header.log_time < lo || header.log_time > hi {
                    return Ok(());
                }
                let (layout, ty) = layouts.get(&header.channel_id).ok_or_else(|| {
                    IngestErrorKind::Mcap(format!("topic {topic}: a message before its channel"))
                })?;
                let fail = |e: super::cdr::CdrError| {
                    IngestErrorKind::Cdr(format!(
                        "topic {topic} ({ty}), message #{} (log time {} ns): {e}",
                        *n - 1,
                        header.log_time
                    ))
                };
                let v = decode_value(layout, &data).map_err(fail)?;
                json.clear();
                write_json(layout, &v, &mut json).map_err(fail)?;
                stopped = !sink(&Dumped {
                    topic,
                    message_type: ty,
                    log_time: header.log_time,
                    publish_time: header.publish_time,
                    sequence: header.sequence,
                    json: &json,
                });
            }
            _ => {}
        }
        Ok(())
    })?;
    Ok(skipped)
}

fn layout(name: &str, text: &[u8], topic: &str) -> Result<Layout, IngestErrorKind> {
    let e = |w: String| IngestErrorKind::Schema(format!("topic {topic} ({name}): {w}"));
    let text = std::str::from_utf8(text).map_err(|_| e("schema text is not UTF-8".into()))?;
    compile(name, text).map_err(|x| e(x.to_string()))
}

/// The channels to dump (id -> topic) and what was left out. A topic asked for by name must
/// exist and be decodable.
fn choose(
    desc: &McapDescription,
    topics: &[String],
) -> Result<(HashMap<u16, String>, Skipped), IngestErrorKind> {
    let mut chosen = HashMap::new();
    let mut skipped = Vec::new();
    for t in topics {
        if !desc.channels.iter().any(|c| &c.topic == t) {
            let all: Vec<&str> = desc.channels.iter().map(|c| c.topic.as_str()).collect();
            return Err(IngestErrorKind::Mcap(format!(
                "no topic named {t} (topics: {})",
                if all.is_empty() {
                    "none".into()
                } else {
                    all.join(", ")
                }
            )));
        }
    }
    for c in &desc.channels {
        if !topics.is_empty() && !topics.contains(&c.topic) {
            continue;
        }
        let why = match &c.ros2 {
            Some(r) if r.decodable => None,
            Some(r) => Some(r.reason.clone().unwrap_or_default()),
            None => Some(format!(
                "message encoding `{}` is not ROS 2 CDR",
                c.message_encoding
            )),
        };
        match why {
            None => {
                chosen.insert(c.id, c.topic.clone());
            }
            Some(why) if topics.is_empty() => skipped.push(format!("{}: {why}", c.topic)),
            Some(why) => {
                return Err(IngestErrorKind::Schema(format!(
                    "topic {} ({}) cannot be decoded: {why}",
                    c.topic,
                    c.message_type.as_deref().unwrap_or("no schema")
                )))
            }
        }
    }
    Ok((chosen, skipped))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros2::bag_writer::{write_to, WriteOptions};
    use crate::ros2::synth::synthetic_frame;
    use std::io::Cursor;

    fn bag() -> Vec<u8> {
        let frame = synthetic_frame(2.0, 10.0, 1, 3).unwrap();
        write_to(&frame, Cursor::new(Vec::new()), &WriteOptions::default())
            .unwrap()
            .into_inner()
    }

    #[test]
    fn topics_and_time_window_select_messages() {
        let data = bag();
        let desc = describe(&data).unwrap();
        let odom = desc
            .channels
            .iter()
            .find(|c| c.ros2.as_ref().unwrap().trajectory_role == Some("ego"))
            .unwrap();
        let mut lines = Vec::new();
        let opts = DumpOptions {
            topics: vec![odom.topic.clone()],
            ..Default::default()
        };
        dump(&data, &opts, |m| {
            lines.push(m.to_json_line());
            true
        })
        .unwrap();
        assert_eq!(lines.len() as u64, odom.message_count);
        let first: serde_json::Value = serde_json::from_str(&lines[0]).unwrap();
        assert_eq!(first["topic"], odom.topic.as_str());
        assert!(first["message"]["pose"]["pose"]["position"]["x"].is_number());
        let mut n = 0;
        let window = DumpOptions {
            start_s: Some(0.5),
            end_s: Some(1.0),
            ..opts
        };
        dump(&data, &window, |m| {
            let dt = (m.log_time - desc.start_time_ns.unwrap()) as f64 / 1e9;
            assert!((0.5 - 1e-9..=1.0 + 1e-9).contains(&dt), "{dt}");
            n += 1;
            true
        })
        .unwrap();
        assert!(n > 0 && n < lines.len(), "{n}");
    }

    #[test]
    fn an_unknown_topic_is_an_error_naming_the_topics() {
        let opts = DumpOptions {
            topics: vec!["/nope".into()],
            ..Default::default()
        };
        let e = dump(&bag(), &opts, |_| true).unwrap_err().to_string();
        assert!(e.contains("/nope") && e.contains("topics:"), "{e}");
    }
}
