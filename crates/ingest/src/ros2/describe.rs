//! What any valid MCAP file holds, as `inspect` (like `ros2 bag info` and `mcap info`) reports
//! it: size, profile, compression, chunks, time range, and every channel with its topic, type,
//! encodings and message count; for ROS 2 channels, whether our decoder can read the type.

use super::msgdefs;
use super::records::{walk, Item};
use crate::IngestErrorKind;
use mcap::records::Record;
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet};

/// One MCAP file described.
#[derive(Clone, Debug, Default, Serialize)]
pub struct McapDescription {
    pub file_size: u64,
    pub profile: String,
    pub library: String,
    /// Distinct chunk compressions (`none`, `zstd`, `lz4`), sorted.
    pub compression: Vec<String>,
    pub chunks: u64,
    pub messages: u64,
    /// Smallest and largest message log time, ns (absent without messages).
    pub start_time_ns: Option<u64>,
    pub end_time_ns: Option<u64>,
    pub duration_s: f64,
    pub attachments: u64,
    /// Names of the metadata records.
    pub metadata: Vec<String>,
    pub channels: Vec<ChannelDescription>,
}

/// One channel.
#[derive(Clone, Debug, Default, Serialize)]
pub struct ChannelDescription {
    pub id: u16,
    pub topic: String,
    /// The schema's name (absent for a schemaless channel).
    pub message_type: Option<String>,
    pub schema_encoding: Option<String>,
    pub message_encoding: String,
    pub message_count: u64,
    /// For ROS 2 channels (message encoding `cdr`): can `cat` decode it, and does `scan` read
    /// it as a trajectory.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ros2: Option<Ros2Support>,
}

/// Whether our CDR decoder has a plan for a ROS 2 channel's type.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Ros2Support {
    pub decodable: bool,
    /// Why not, when not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// `ego` (Odometry) or `objects` (ObjectArray) when the type maps onto the frame.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub trajectory_role: Option<&'static str>,
}

impl McapDescription {
    /// Whether a channel carries a type that reads as the ego's trajectory.
    pub fn has_ego_type(&self) -> bool {
        self.channels
            .iter()
            .any(|c| c.message_type.as_deref() == Some(msgdefs::ODOMETRY))
    }
}

/// Describes the MCAP file `data` (checked as [`walk`] checks it).
pub fn describe(data: &[u8]) -> Result<McapDescription, IngestErrorKind> {
    let mut d = McapDescription {
        file_size: data.len() as u64,
        ..Default::default()
    };
    let mut schemas: BTreeMap<u16, (String, String, Vec<u8>)> = BTreeMap::new();
    let mut channels: BTreeMap<u16, ChannelDescription> = BTreeMap::new();
    let mut compression = BTreeSet::new();
    walk(data, |it| {
        match it {
            Item::Chunk(c) => {
                d.chunks += 1;
                compression.insert(if c.compression.is_empty() {
                    "none".to_string()
                } else {
                    c.compression
                });
            }
            Item::Record { record, .. } => match record {
                Record::Header(h) => {
                    d.profile = h.profile;
                    d.library = h.library;
                }
                Record::Schema { header, data } => {
                    schemas
                        .entry(header.id)
                        .or_insert_with(|| (header.name, header.encoding, data.into_owned()));
                }
                Record::Channel(c) => {
                    channels.entry(c.id).or_insert_with(|| ChannelDescription {
                        id: c.id,
                        topic: c.topic,
                        message_type: Some(c.schema_id.to_string()),
                        message_encoding: c.message_encoding,
                        ..Default::default()
                    });
                }
                Record::Message { header, .. } => {
                    let Some(c) = channels.get_mut(&header.channel_id) else {
                        return Err(super::chunks::unknown_channel(
                            header.sequence,
                            header.channel_id,
                        ));
                    };
                    c.message_count += 1;
                    d.messages += 1;
                    let t = header.log_time;
                    d.start_time_ns = Some(d.start_time_ns.map_or(t, |s| s.min(t)));
                    d.end_time_ns = Some(d.end_time_ns.map_or(t, |e| e.max(t)));
                }
                Record::Attachment { .. } => d.attachments += 1,
                Record::Metadata(m) => d.metadata.push(m.name),
                _ => {}
            },
        }
        Ok(())
    })?;
    d.compression = compression.into_iter().collect();
    if let (Some(s), Some(e)) = (d.start_time_ns, d.end_time_ns) {
        d.duration_s = (e - s) as f64 / 1e9;
    }
    d.channels = channels
        .into_values()
        .map(|c| resolve(c, &schemas))
        .collect::<Result<_, _>>()?;
    Ok(d)
}

/// Fills in a channel's schema (its id was kept in `message_type`) and ROS 2 support.
fn resolve(
    mut c: ChannelDescription,
    schemas: &BTreeMap<u16, (String, String, Vec<u8>)>,
) -> Result<ChannelDescription, IngestErrorKind> {
    let id: u16 = c
        .message_type
        .take()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    if id != 0 {
        let (name, enc, text) = schemas.get(&id).ok_or_else(|| {
            IngestErrorKind::Schema(format!(
                "channel {} ({}) refers to schema {id}, which the file does not define",
                c.id, c.topic
            ))
        })?;
        c.message_type = Some(name.clone());
        c.schema_encoding = Some(enc.clone());
        if c.message_encoding == "cdr" {
            c.ros2 = Some(ros2_support(name, enc, text));
        }
    } else if c.message_encoding == "cdr" {
        c.ros2 = Some(Ros2Support {
            decodable: false,
            reason: Some("the channel has no schema".into()),
            trajectory_role: None,
        });
    }
    Ok(c)
}

fn ros2_support(name: &str, encoding: &str, text: &[u8]) -> Ros2Support {
    let role = match name {
        msgdefs::ODOMETRY => Some("ego"),
        msgdefs::OBJECT_ARRAY => Some("objects"),
        _ => None,
    };
    let reason = if encoding != "ros2msg" {
        Some(format!(
            "schema encoding `{encoding}` is not supported (ros2msg is)"
        ))
    } else {
        match std::str::from_utf8(text) {
            Err(_) => Some("the schema text is not UTF-8".into()),
            Ok(t) => super::srv_event::compile(name, t)
                .err()
                .map(|e| e.to_string()),
        }
    };
    Ros2Support {
        decodable: reason.is_none(),
        reason,
        trajectory_role: role,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros2::bag_writer::{write_to, WriteOptions};
    use crate::ros2::synth::synthetic_frame;
    use std::io::Cursor;

    #[test]
    fn our_own_bag_is_described() {
        let frame = synthetic_frame(5.0, 10.0, 2, 3).unwrap();
        let data = write_to(&frame, Cursor::new(Vec::new()), &WriteOptions::default())
            .unwrap()
            .into_inner();
        let d = describe(&data).unwrap();
        assert_eq!(d.profile, "ros2");
        assert_eq!(d.file_size, data.len() as u64);
        assert!(d.chunks >= 1);
        assert_eq!(d.channels.len(), 2);
        assert_eq!(
            d.messages,
            d.channels.iter().map(|c| c.message_count).sum::<u64>()
        );
        assert!(d.has_ego_type());
        for c in &d.channels {
            let r = c.ros2.as_ref().unwrap();
            assert!(r.decodable, "{c:?}");
            assert!(r.trajectory_role.is_some());
        }
        assert!(d.duration_s > 4.0 && d.duration_s < 5.5, "{}", d.duration_s);
    }
}
