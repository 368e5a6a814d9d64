//! `mlcp-audit inspect`: per log the format, duration, sample rate and gaps per actor, the actors,
//! and the topics with message types and counts; `--json` for machines. Any valid MCAP file is
//! described (like `ros2 bag info` / `mcap info`: size, compression, chunks, time range, every
//! channel with its encodings and counts, and whether our decoder reads its ROS 2 type); one with
//! no trajectory topics is described with a note, not an error.

use super::{Ctx, Outcome};
use mlcp_frame::stats::{actor_stats, ActorStats};
use mlcp_ingest::detect::DiscoveredKind;
use mlcp_ingest::ros2::describe::{describe, McapDescription};
use mlcp_ingest::ros2::msgdefs;
use mlcp_ingest::{discover, read_log, IngestError, LogFormat, LogMeta, ReadOptions, TopicInfo};
use mlcp_storage::input::{list_inputs, Input, Kind};
use rayon::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::PathBuf;

/// Arguments of `mlcp-audit inspect`.
#[derive(Debug, clap::Args)]
pub struct InspectArgs {
    /// Log files or directories (searched recursively), or objects and prefixes in storage
    /// (`s3://…`, `gs://…`, `az://…`, `http(s)://…`).
    #[arg(required = true, value_name = "LOCATION")]
    pub paths: Vec<String>,
    /// Print JSON (one array of log reports) instead of text.
    #[arg(long)]
    pub json: bool,
    /// MCAP: topic of the ego's nav_msgs/msg/Odometry (default: chosen by message type).
    #[arg(long)]
    pub ego_topic: Option<String>,
    /// MCAP: topic of the derived_object_msgs/msg/ObjectArray (default: chosen by message type).
    #[arg(long)]
    pub objects_topic: Option<String>,
}

/// What `inspect` reports about one file.
#[derive(Debug, Serialize)]
pub struct LogReport {
    pub path: PathBuf,
    /// `ok`, `error` or `skipped`.
    pub status: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub meta: Option<LogMeta>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ego_id: Option<u64>,
    pub actors: Vec<ActorStats>,
    /// MCAP files: the container and every channel, whatever the profile.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mcap: Option<McapDescription>,
    /// What the user should know that is not an error (e.g. no trajectory topics).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
}

pub fn run(ctx: &Ctx, args: &InspectArgs) -> anyhow::Result<Outcome> {
    let opts = ReadOptions {
        ego_topic: args.ego_topic.clone(),
        objects_topic: args.objects_topic.clone(),
        ego_id: None,
    };
    // Local paths are walked as before; objects and prefixes are listed.
    let mut found: Vec<Either> = Vec::new();
    for loc in &args.paths {
        if mlcp_storage::is_remote(loc) {
            found.extend(
                list_inputs(std::slice::from_ref(loc))?
                    .into_iter()
                    .map(Either::Remote),
            );
        } else {
            found.extend(
                discover(&[PathBuf::from(loc)])
                    .into_iter()
                    .map(Either::Local),
            );
        }
    }
    let pb = ctx.progress(found.len() as u64, "inspect");
    let reports: Vec<LogReport> = found
        .into_par_iter()
        .map(|f| {
            let r = match f {
                Either::Local(d) => inspect_one(d.path, d.kind, &opts),
                Either::Remote(input) => inspect_remote(&input, &opts),
            };
            pb.inc(1);
            r
        })
        .collect();
    pb.finish_and_clear();
    if args.json {
        println!("{}", serde_json::to_string_pretty(&reports)?);
    } else {
        print!("{}", render_text(&reports));
    }
    Ok(Outcome {
        findings: false,
        input_errors: reports.iter().any(|r| r.status == "error"),
    })
}

impl LogReport {
    /// A report for `path` that says nothing yet but "ok".
    fn ok(path: PathBuf) -> Self {
        LogReport {
            path,
            status: "ok",
            error: None,
            meta: None,
            duration_s: None,
            ego_id: None,
            actors: Vec::new(),
            mcap: None,
            notes: Vec::new(),
        }
    }
}

fn inspect_one(path: PathBuf, kind: DiscoveredKind, opts: &ReadOptions) -> LogReport {
    let mut rep = LogReport::ok(path);
    match kind {
        DiscoveredKind::Skipped(why) => {
            rep.status = "skipped";
            rep.error = Some(why);
        }
        DiscoveredKind::Error(e) => {
            rep.status = "error";
            rep.error = Some(e.to_string());
        }
        DiscoveredKind::Log(LogFormat::Mcap) if !describe_mcap(&mut rep, opts) => {}
        DiscoveredKind::Log(_) => {
            let read = read_log(&rep.path, opts);
            describe_read(&mut rep, read);
        }
    }
    rep
}

/// What a log's frame says (duration, ego, actors, metadata) into `rep`, or its read error.
fn describe_read(rep: &mut LogReport, read: Result<mlcp_ingest::Log, mlcp_ingest::IngestError>) {
    match read {
        Ok(log) => {
            let (t0, t1) = log.frame.time_range();
            rep.duration_s = Some(t1 - t0);
            rep.ego_id = log.frame.ego_id();
            rep.actors = actor_stats(&log.frame);
            rep.meta = Some(log.meta);
        }
        Err(e) => {
            rep.status = "error";
            rep.error = Some(e.to_string());
        }
    }
}

/// A local file found by walking, or an object listed.
enum Either {
    Local(mlcp_ingest::Discovered),
    Remote(Input),
}

/// An object in storage (or a location that could not be listed): read through storage; an
/// MCAP object's container is not described (only its summary and chunks are fetched).
fn inspect_remote(input: &Input, opts: &ReadOptions) -> LogReport {
    let mut rep = LogReport::ok(PathBuf::from(&input.name));
    match input.classify() {
        Kind::Skipped(why) => {
            rep.status = "skipped";
            rep.error = Some(why);
        }
        Kind::Error(e) => {
            rep.status = "error";
            rep.error = Some(format!("{}: {e}", input.name));
        }
        Kind::Log(f) => {
            if f == LogFormat::Mcap {
                rep.notes.push(
                    "an object in storage: read by ranged requests (summary and chunks); the container is not described".into(),
                );
            }
            describe_read(&mut rep, input.read(opts));
        }
    }
    rep
}

/// Describes an MCAP file into `rep`. Returns whether its trajectory should be read too: not
/// when the file is bad (then `rep` is an error) or has no ego topic (then `rep` says so).
fn describe_mcap(rep: &mut LogReport, opts: &ReadOptions) -> bool {
    let desc = std::fs::read(&rep.path)
        .map_err(|e| IngestError::new(&rep.path, e))
        .and_then(|data| describe(&data).map_err(|k| IngestError::new(&rep.path, k)));
    let desc = match desc {
        Ok(d) => d,
        Err(e) => {
            rep.status = "error";
            rep.error = Some(e.to_string());
            return false;
        }
    };
    let read = desc.has_ego_type() || opts.ego_topic.is_some();
    if !read {
        rep.notes.push(format!(
            "no {} topic: the file holds no ego trajectory to scan (described only)",
            msgdefs::ODOMETRY
        ));
        rep.duration_s = Some(desc.duration_s);
        rep.meta = Some(LogMeta {
            path: rep.path.clone(),
            format: LogFormat::Mcap,
            start_time_ns: desc.start_time_ns.and_then(|t| i64::try_from(t).ok()),
            topics: desc
                .channels
                .iter()
                .map(|c| TopicInfo {
                    name: c.topic.clone(),
                    message_type: c.message_type.clone().unwrap_or_default(),
                    count: c.message_count,
                })
                .collect(),
            warnings: Vec::new(),
        });
    }
    rep.mcap = Some(desc);
    read
}

/// The container and channel lines of an MCAP file.
fn render_mcap(s: &mut String, d: &McapDescription) {
    let range = match (d.start_time_ns, d.end_time_ns) {
        (Some(a), Some(b)) => format!("log time {a}..{b} ns ({:.3} s)", d.duration_s),
        _ => "no messages".into(),
    };
    let _ = writeln!(
        s,
        "  mcap: {} bytes, profile `{}`, library `{}`, compression {}, {} chunk(s), {} message(s), {range}, {} attachment(s), {} metadata record(s)",
        d.file_size,
        d.profile,
        d.library,
        if d.compression.is_empty() { "-".into() } else { d.compression.join(", ") },
        d.chunks,
        d.messages,
        d.attachments,
        d.metadata.len()
    );
    for c in &d.channels {
        let ros2 = match &c.ros2 {
            None => String::new(),
            Some(r) if r.decodable => match r.trajectory_role {
                Some(role) => format!("  ros2: decodable, trajectory ({role})"),
                None => "  ros2: decodable".into(),
            },
            Some(r) => format!(
                "  ros2: not decodable ({})",
                r.reason.as_deref().unwrap_or("?")
            ),
        };
        let _ = writeln!(
            s,
            "  channel {} {}  {}  schema {}  messages {}  {} msgs{ros2}",
            c.id,
            c.topic,
            c.message_type.as_deref().unwrap_or("(no schema)"),
            c.schema_encoding.as_deref().unwrap_or("-"),
            c.message_encoding,
            c.message_count
        );
    }
}

/// The human-readable report.
pub fn render_text(reports: &[LogReport]) -> String {
    let mut s = String::new();
    for r in reports {
        match r.status {
            "ok" => {
                let meta = r.meta.as_ref();
                let _ = writeln!(
                    s,
                    "{}  [{}]  {:.2} s, {} actors{}",
                    r.path.display(),
                    meta.map(|m| m.format.as_str()).unwrap_or("?"),
                    r.duration_s.unwrap_or(0.0),
                    r.actors.len(),
                    r.ego_id
                        .map(|e| format!(", ego {e}"))
                        .unwrap_or_else(|| ", no ego".into())
                );
                if let Some(d) = &r.mcap {
                    render_mcap(&mut s, d);
                }
                for n in &r.notes {
                    let _ = writeln!(s, "  note: {n}");
                }
                if let Some(m) = meta {
                    if let Some(ns) = m.start_time_ns {
                        let _ = writeln!(s, "  start time: {ns} ns since the Unix epoch");
                    }
                    for t in m.topics.iter().filter(|_| r.mcap.is_none()) {
                        let _ = writeln!(
                            s,
                            "  topic {}  {}  {} msgs",
                            t.name, t.message_type, t.count
                        );
                    }
                    for w in &m.warnings {
                        let _ = writeln!(s, "  warning: {w}");
                    }
                }
                if r.actors.is_empty() {
                    continue;
                }
                let _ = writeln!(
                    s,
                    "  {:>8} {:>5} {:>8} {:>9} {:>9} {:>8} {:>5} {:>9} {:>10}",
                    "actor",
                    "role",
                    "samples",
                    "start_s",
                    "end_s",
                    "rate_hz",
                    "gaps",
                    "max_gap_s",
                    "dist_m"
                );
                for a in &r.actors {
                    let _ = writeln!(
                        s,
                        "  {:>8} {:>5} {:>8} {:>9.2} {:>9.2} {:>8.2} {:>5} {:>9.3} {:>10.1}",
                        a.actor_id,
                        a.role.as_str(),
                        a.samples,
                        a.start_t,
                        a.end_t,
                        a.rate_hz,
                        a.gaps,
                        a.max_gap_s,
                        a.distance_m
                    );
                }
            }
            status => {
                let _ = writeln!(
                    s,
                    "{}  [{status}]  {}",
                    r.path.display(),
                    r.error.as_deref().unwrap_or("")
                );
            }
        }
    }
    s
}
