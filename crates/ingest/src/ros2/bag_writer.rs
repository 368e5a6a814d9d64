//! Canonical frame → ROS 2 bag in MCAP (profile `ros2`, schema encoding `ros2msg` with the full
//! definitions of [`super::msgdefs`], message encoding `cdr`): one `nav_msgs/msg/Odometry` per
//! ego sample (twist rotated into the body frame, orientation from the yaw) and one
//! `derived_object_msgs/msg/ObjectArray` per distinct time step of the other actors. The ego's id
//! and size go into the `mlcp_audit.ego` metadata record so that a read gives them back.

use super::cdr::Writer as CdrWriter;
use super::map::{encode_object_array, encode_odometry, ObjectOut, OdomOut};
use super::msgdefs;
use super::{METADATA_NAME, META_EGO_ID, META_EGO_LENGTH, META_EGO_WIDTH};
use crate::{IngestError, IngestErrorKind};
use mcap::records::{MessageHeader, Metadata};
use mlcp_frame::{ActorTrack, Role, TrajectoryFrame};
use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::path::Path;

/// Chunk compression of the written bag.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Compression {
    /// zstd, rosbag2's default for MCAP.
    #[default]
    Zstd,
    Lz4,
    None,
}

/// `header.stamp` of `t = 0` when not given: 2023-11-14T22:13:20Z.
pub const DEFAULT_START_TIME_NS: i64 = 1_700_000_000_000_000_000;

/// How the bag is written.
#[derive(Clone, Debug)]
pub struct WriteOptions {
    pub compression: Compression,
    pub ego_topic: String,
    pub objects_topic: String,
    /// World frame (`header.frame_id`).
    pub frame_id: String,
    /// Body frame of the ego (`child_frame_id`).
    pub child_frame_id: String,
    /// Absolute time of `t = 0`, ns since the Unix epoch.
    pub start_time_ns: i64,
    /// CDR byte order (ROS 2 on x86/ARM writes little-endian).
    pub little_endian: bool,
    /// Height written into the objects' BOX (the frame has none), m.
    pub object_height: f64,
    /// Target uncompressed chunk size, bytes.
    pub chunk_size: u64,
}

impl Default for WriteOptions {
    fn default() -> Self {
        WriteOptions {
            compression: Compression::Zstd,
            ego_topic: "/carla/ego_vehicle/odometry".into(),
            objects_topic: "/carla/ego_vehicle/objects".into(),
            frame_id: "map".into(),
            child_frame_id: "ego_vehicle".into(),
            start_time_ns: DEFAULT_START_TIME_NS,
            little_endian: true,
            object_height: 1.5,
            chunk_size: 1 << 20,
        }
    }
}

/// Writes `frame` as a ROS 2 MCAP bag at `path`.
pub fn write(frame: &TrajectoryFrame, path: &Path, opts: &WriteOptions) -> Result<(), IngestError> {
    let file = std::fs::File::create(path).map_err(|e| IngestError::new(path, e))?;
    let out = std::io::BufWriter::with_capacity(1 << 20, file);
    let mut out = write_to(frame, out, opts).map_err(|k| IngestError::new(path, k))?;
    out.flush().map_err(|e| IngestError::new(path, e))
}

fn merr(e: mcap::McapError) -> IngestErrorKind {
    IngestErrorKind::Mcap(format!("writing: {e}"))
}

fn stamp(opts: &WriteOptions, t: f64) -> Result<i64, IngestErrorKind> {
    let ns = opts.start_time_ns as f64 + (t * 1e9).round();
    if !(0.0..9.2e18).contains(&ns) {
        return Err(IngestErrorKind::Mcap(format!(
            "t = {t} s gives a time stamp outside the MCAP range"
        )));
    }
    Ok(opts.start_time_ns + (t * 1e9).round() as i64)
}

/// Writes `frame` into `out` (any seekable writer) and returns it.
pub fn write_to<W: Write + Seek>(
    frame: &TrajectoryFrame,
    out: W,
    opts: &WriteOptions,
) -> Result<W, IngestErrorKind> {
    let tracks = frame.tracks();
    let ego = tracks.iter().find(|t| t.role == Role::Ego).ok_or_else(|| {
        IngestErrorKind::Mcap("the frame has no ego; a ROS 2 bag needs the ego's odometry".into())
    })?;
    let others: Vec<&ActorTrack<'_>> = tracks.iter().filter(|t| t.role == Role::Other).collect();
    for o in &others {
        if u32::try_from(o.actor_id).is_err() {
            return Err(IngestErrorKind::Mcap(format!(
                "actor id {} does not fit derived_object_msgs/Object.id (uint32)",
                o.actor_id
            )));
        }
    }
    // (stamp, track, sample) of every other sample, grouped by stamp.
    let mut steps: Vec<(i64, u32, u32)> =
        Vec::with_capacity(others.iter().map(|o| o.t.len()).sum());
    for (k, o) in others.iter().enumerate() {
        for (i, &t) in o.t.iter().enumerate() {
            steps.push((stamp(opts, t)?, k as u32, i as u32));
        }
    }
    steps.sort_unstable();
    let ego_stamps: Vec<i64> = ego
        .t
        .iter()
        .map(|&t| stamp(opts, t))
        .collect::<Result<_, _>>()?;

    let compression = match opts.compression {
        Compression::Zstd => Some(mcap::Compression::Zstd),
        Compression::Lz4 => Some(mcap::Compression::Lz4),
        Compression::None => None,
    };
    let mut w = mcap::WriteOptions::new()
        .compression(compression)
        .profile("ros2")
        .library(concat!("mlcp-audit ", env!("CARGO_PKG_VERSION")))
        .chunk_size(Some(opts.chunk_size))
        .compression_threads(0)
        .create(out)
        .map_err(merr)?;
    let mut meta = BTreeMap::new();
    meta.insert(META_EGO_ID.to_string(), ego.actor_id.to_string());
    meta.insert(META_EGO_LENGTH.to_string(), ego.length[0].to_string());
    meta.insert(META_EGO_WIDTH.to_string(), ego.width[0].to_string());
    w.write_metadata(&Metadata {
        name: METADATA_NAME.into(),
        metadata: meta,
    })
    .map_err(merr)?;
    let odom_schema = w
        .add_schema(
            msgdefs::ODOMETRY,
            "ros2msg",
            msgdefs::odometry_text().as_bytes(),
        )
        .map_err(merr)?;
    let obj_schema = w
        .add_schema(
            msgdefs::OBJECT_ARRAY,
            "ros2msg",
            msgdefs::object_array_text().as_bytes(),
        )
        .map_err(merr)?;
    let none = BTreeMap::new();
    let odom_ch = w
        .add_channel(odom_schema, &opts.ego_topic, "cdr", &none)
        .map_err(merr)?;
    let obj_ch = if others.is_empty() {
        None
    } else {
        Some(
            w.add_channel(obj_schema, &opts.objects_topic, "cdr", &none)
                .map_err(merr)?,
        )
    };

    let mut buf = Vec::with_capacity(4096);
    let mut objs: Vec<ObjectOut> = Vec::new();
    let (mut ei, mut si) = (0usize, 0usize);
    let (mut eseq, mut oseq) = (0u32, 0u32);
    while ei < ego_stamps.len() || si < steps.len() {
        let next_obj = steps.get(si).map(|s| s.0);
        let ego_first = ei < ego_stamps.len() && next_obj.is_none_or(|t| ego_stamps[ei] <= t);
        if ego_first {
            let i = ei;
            let yaw_rate = yaw_rate(ego, i);
            let mut cw = CdrWriter::with_buffer(std::mem::take(&mut buf), opts.little_endian);
            encode_odometry(
                &mut cw,
                &OdomOut {
                    stamp_ns: ego_stamps[i],
                    frame_id: &opts.frame_id,
                    child_frame_id: &opts.child_frame_id,
                    x: ego.x[i],
                    y: ego.y[i],
                    yaw: ego.yaw[i],
                    vx: ego.vx[i],
                    vy: ego.vy[i],
                    yaw_rate,
                },
            );
            buf = cw.into_bytes();
            put(&mut w, odom_ch, eseq, ego_stamps[i], &buf)?;
            eseq += 1;
            ei += 1;
        } else if let (Some(t), Some(ch)) = (next_obj, obj_ch) {
            objs.clear();
            while let Some(&(ts, k, i)) = steps.get(si) {
                if ts != t {
                    break;
                }
                let (o, i) = (others[k as usize], i as usize);
                objs.push(ObjectOut {
                    id: o.actor_id as u32,
                    x: o.x[i],
                    y: o.y[i],
                    yaw: o.yaw[i],
                    vx: o.vx[i],
                    vy: o.vy[i],
                    ax: o.ax[i],
                    ay: o.ay[i],
                    length: o.length[i],
                    width: o.width[i],
                    height: opts.object_height,
                });
                si += 1;
            }
            let mut cw = CdrWriter::with_buffer(std::mem::take(&mut buf), opts.little_endian);
            encode_object_array(&mut cw, t, &opts.frame_id, &objs);
            buf = cw.into_bytes();
            put(&mut w, ch, oseq, t, &buf)?;
            oseq += 1;
        }
    }
    w.finish().map_err(merr)?;
    Ok(w.into_inner())
}

fn put<W: Write + Seek>(
    w: &mut mcap::Writer<W>,
    channel_id: u16,
    sequence: u32,
    ns: i64,
    data: &[u8],
) -> Result<(), IngestErrorKind> {
    let header = MessageHeader {
        channel_id,
        sequence,
        log_time: ns as u64,
        publish_time: ns as u64,
    };
    w.write_to_known_channel(&header, data).map_err(merr)
}

/// Central-difference yaw rate of the ego at sample `i` (rad/s), unwrapped.
fn yaw_rate(ego: &ActorTrack<'_>, i: usize) -> f64 {
    let n = ego.t.len();
    let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
    let dt = ego.t[b] - ego.t[a];
    if b == a || dt <= 0.0 {
        return 0.0;
    }
    let d = (ego.yaw[b] - ego.yaw[a] + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
        - std::f64::consts::PI;
    d / dt
}
