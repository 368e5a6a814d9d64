//! Readers that turn recorded logs into canonical trajectory frames, and format detection.
//!
//! | format | reader | detected by |
//! |---|---|---|
//! | ROS 2 bag in MCAP | [`mcap`] | the MCAP magic bytes |
//! | highD-style recording | [`highd`] | `NN_tracks.csv` with its sibling `NN_tracksMeta.csv` / `NN_recordingMeta.csv` |
//! | plain table | [`table`] | a CSV header row with the canonical columns, or the Parquet magic |
//! | CommonRoad scenario (XML) | [`commonroad`] | a `<commonRoad` root element in the first 64 KiB |
//!
//! Every reader returns a [`Log`]: the frame plus [`LogMeta`]. Errors are [`IngestError`]s that
//! name the file and the problem; a reader never panics on bad input.

pub mod commonroad;
pub mod detect;
pub mod highd;
pub mod mcap;
pub mod mcap_ranged;
pub mod ros2;
pub mod table;

pub use detect::{detect, discover, Discovered};

use mlcp_frame::{FrameError, TrajectoryFrame};
use serde::Serialize;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The log formats mlcp-audit reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LogFormat {
    /// ROS 2 bag stored as MCAP (`ros2msg` schemas, CDR messages).
    Mcap,
    /// highD-style drone recording (`NN_tracks.csv` + meta files).
    Highd,
    /// Canonical columns as CSV.
    Csv,
    /// Canonical columns as Parquet.
    Parquet,
    /// CommonRoad scenario XML (2020a and later).
    #[serde(rename = "commonroad")]
    CommonRoad,
}

impl LogFormat {
    pub fn as_str(self) -> &'static str {
        match self {
            LogFormat::Mcap => "mcap",
            LogFormat::Highd => "highd",
            LogFormat::Csv => "csv",
            LogFormat::Parquet => "parquet",
            LogFormat::CommonRoad => "commonroad",
        }
    }
}

impl std::fmt::Display for LogFormat {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A topic (channel) of a log with its message type and message count.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TopicInfo {
    pub name: String,
    pub message_type: String,
    pub count: u64,
}

/// What a reader knows about a log besides its frame.
#[derive(Clone, Debug, Serialize)]
pub struct LogMeta {
    pub path: PathBuf,
    pub format: LogFormat,
    /// Absolute time of `t = 0`, nanoseconds since the Unix epoch, when the source has it.
    pub start_time_ns: Option<i64>,
    /// Topics (MCAP) with types and counts; empty for tables.
    pub topics: Vec<TopicInfo>,
    /// What the reader had to fix or skip (sorted rows, dropped duplicates, unknown topics).
    pub warnings: Vec<String>,
}

/// A log read into the canonical frame.
#[derive(Clone, Debug)]
pub struct Log {
    pub frame: TrajectoryFrame,
    pub meta: LogMeta,
}

impl Log {
    /// A log of a source without absolute time or topics (tables, highD, CommonRoad), with the
    /// reader's warnings, each also logged.
    pub fn without_topics(
        path: &Path,
        format: LogFormat,
        frame: TrajectoryFrame,
        warnings: Vec<String>,
    ) -> Log {
        for w in &warnings {
            log::warn!("{}: {w}", path.display());
        }
        Log {
            frame,
            meta: LogMeta {
                path: path.to_path_buf(),
                format,
                start_time_ns: None,
                topics: Vec::new(),
                warnings,
            },
        }
    }
}

/// Choices the user can make about how logs are read.
#[derive(Clone, Debug, Default)]
pub struct ReadOptions {
    /// MCAP: the topic of the ego's `nav_msgs/msg/Odometry` (default: picked by type).
    pub ego_topic: Option<String>,
    /// MCAP: the topic of the `derived_object_msgs/msg/ObjectArray` (default: picked by type).
    pub objects_topic: Option<String>,
    /// Tables, highD and CommonRoad: the actor to treat as the ego.
    pub ego_id: Option<u64>,
}

/// Why a log could not be read.
#[derive(Debug, Error)]
pub enum IngestErrorKind {
    #[error("cannot read the file: {0}")]
    Io(#[from] std::io::Error),
    #[error("not a supported log format ({0})")]
    UnknownFormat(String),
    #[error("invalid trajectory data: {0}")]
    Frame(#[from] FrameError),
    #[error("{0}")]
    Table(String),
    #[error("{0}")]
    Highd(String),
    #[error("CommonRoad: {0}")]
    CommonRoad(String),
    #[error("MCAP: {0}")]
    Mcap(String),
    #[error("ROS 2 message schema: {0}")]
    Schema(String),
    #[error("CDR message: {0}")]
    Cdr(String),
    #[error("polars: {0}")]
    Polars(#[from] polars::error::PolarsError),
}

/// An error reading one log: the file and the problem.
#[derive(Debug, Error)]
#[error("{}: {kind}", path.display())]
pub struct IngestError {
    pub path: PathBuf,
    #[source]
    pub kind: IngestErrorKind,
}

impl IngestError {
    pub fn new(path: &Path, kind: impl Into<IngestErrorKind>) -> Self {
        IngestError {
            path: path.to_path_buf(),
            kind: kind.into(),
        }
    }
}

/// Reads one log, detecting its format by content.
pub fn read_log(path: &Path, opts: &ReadOptions) -> Result<Log, IngestError> {
    match detect(path)? {
        Some(LogFormat::Mcap) => mcap::read(path, opts),
        Some(LogFormat::Highd) => highd::read(path, opts),
        Some(f @ (LogFormat::Csv | LogFormat::Parquet)) => table::read(path, f, opts),
        Some(LogFormat::CommonRoad) => commonroad::read(path, opts),
        None => Err(IngestError::new(
            path,
            IngestErrorKind::UnknownFormat(
                "expected an MCAP file, a highD NN_tracks.csv, a CommonRoad scenario, or a CSV/Parquet table with the canonical columns".into(),
            ),
        )),
    }
}
