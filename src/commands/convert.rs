//! `mlcp-audit convert`: one log (MCAP, highD, CommonRoad, CSV, Parquet) to a canonical frame file, cut by time
//! and actors — ROS 2 messages to CSV/Parquet without a ROS install. The file adds one column to
//! the canonical ones, `start_time`: the log's `t = 0` as an instant (as `logs.parquet` writes
//! it), null where the format records none (`docs/formats.md`).

use super::{Ctx, Outcome};
use anyhow::{bail, Context};
use mlcp_frame::io::{write_csv_df, write_parquet_df, TableFormat};
use mlcp_ingest::ReadOptions;
use mlcp_storage::input::read_location;
use polars::prelude::{Column, DataFrame, NamedFrom, PolarsResult, Series};
use std::path::PathBuf;

/// Arguments of `mlcp-audit convert`.
#[derive(Debug, clap::Args)]
pub struct ConvertArgs {
    /// The log to convert (MCAP, highD NN_tracks.csv, CommonRoad XML, CSV or Parquet).
    /// A local path or one object in storage (`s3://bucket/key`, `gs://…`, `az://…`, `https://…`).
    #[arg(value_name = "LOCATION")]
    pub log: String,
    /// Output file; its extension, `.parquet` or `.csv`, decides the format.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Keep samples with t >= START (seconds since the log's first sample).
    #[arg(long)]
    pub start: Option<f64>,
    /// Keep samples with t <= END (seconds since the log's first sample).
    #[arg(long)]
    pub end: Option<f64>,
    /// Keep only these actor ids (comma-separated, e.g. `--actors 0,3,7`).
    #[arg(long, value_delimiter = ',')]
    pub actors: Option<Vec<u64>>,
    /// MCAP: topic of the ego's nav_msgs/msg/Odometry (default: chosen by message type).
    #[arg(long)]
    pub ego_topic: Option<String>,
    /// MCAP: topic of the derived_object_msgs/msg/ObjectArray (default: chosen by message type).
    #[arg(long)]
    pub objects_topic: Option<String>,
    /// Tables, highD and CommonRoad: the actor id to mark as the ego.
    #[arg(long)]
    pub ego: Option<u64>,
}

pub fn run(ctx: &Ctx, args: &ConvertArgs) -> anyhow::Result<Outcome> {
    let Some(format) = TableFormat::from_path(&args.output) else {
        bail!(
            "--output {}: the file name must end in .parquet or .csv",
            args.output.display()
        );
    };
    if let (Some(s), Some(e)) = (args.start, args.end) {
        if s > e {
            bail!("--start {s} is after --end {e}");
        }
    }
    let opts = ReadOptions {
        ego_topic: args.ego_topic.clone(),
        objects_topic: args.objects_topic.clone(),
        ego_id: args.ego,
    };
    let log = read_location(&args.log, &opts)?;
    for w in &log.meta.warnings {
        ctx.note(format!("warning: {}: {w}", args.log));
    }
    if let Some(ids) = &args.actors {
        let known = log.frame.actor_ids();
        let unknown: Vec<String> = ids
            .iter()
            .filter(|i| !known.contains(i))
            .map(|i| i.to_string())
            .collect();
        if !unknown.is_empty() {
            bail!(
                "--actors: no actor {} in {}; its actors are {}",
                unknown.join(", "),
                args.log,
                known
                    .iter()
                    .map(|i| i.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
    }
    let (t0, t1) = log.frame.time_range();
    let cut = log
        .frame
        .cut(args.start, args.end, args.actors.as_deref())
        .with_context(|| {
            format!("nothing left after the cut (the log spans t = {t0:.3} .. {t1:.3} s)")
        })?;
    let df = with_start_time(cut.df(), log.meta.start_time_ns)
        .with_context(|| format!("writing {}", args.output.display()))?;
    match format {
        TableFormat::Parquet => write_parquet_df(&df, &args.output),
        TableFormat::Csv => write_csv_df(&df, &args.output),
    }
    .with_context(|| format!("writing {}", args.output.display()))?;
    ctx.note(format!(
        "wrote {} rows ({} actors) to {}",
        cut.len(),
        cut.actor_ids().len(),
        args.output.display()
    ));
    Ok(Outcome::CLEAN)
}

/// The frame's columns and `start_time`: the log's `t = 0` as an instant (nanoseconds, UTC, the
/// type of every absolute time in the scan outputs) in every row, null when the log records none.
fn with_start_time(df: &DataFrame, start_time_ns: Option<i64>) -> PolarsResult<DataFrame> {
    let start = Series::new("start_time".into(), vec![start_time_ns; df.height()])
        .cast(&mlcp_scan::report::timestamp_type())?;
    let mut out = df.clone();
    out.with_column(Column::from(start))?;
    Ok(out)
}
