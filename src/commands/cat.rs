//! `mlcp-audit cat`: every message of the chosen ROS 2 topics of an MCAP file, decoded with the
//! schema stored in the file, one per line (`--json`: one JSON object per line).

use super::{Ctx, Outcome};
use anyhow::bail;
use mlcp_ingest::ros2::dump::{dump, DumpOptions, Dumped};
use mlcp_ingest::IngestError;
use std::io::Write;
use std::path::PathBuf;

/// Arguments of `mlcp-audit cat`.
#[derive(Debug, clap::Args)]
pub struct CatArgs {
    /// The MCAP file.
    pub log: PathBuf,
    /// Only this topic (repeat for several); default: every ROS 2 topic that can be decoded.
    #[arg(long = "topic", value_name = "T")]
    pub topics: Vec<String>,
    /// Only messages logged at least S seconds after the file's first message.
    #[arg(long, value_name = "S")]
    pub start: Option<f64>,
    /// Only messages logged at most S seconds after the file's first message.
    #[arg(long, value_name = "S")]
    pub end: Option<f64>,
    /// One JSON object per line: topic, log_time, publish_time, sequence (ns) and message.
    #[arg(long)]
    pub json: bool,
}

pub fn run(ctx: &Ctx, args: &CatArgs) -> anyhow::Result<Outcome> {
    if let (Some(s), Some(e)) = (args.start, args.end) {
        if s > e {
            bail!("--start {s} is after --end {e}");
        }
    }
    let opts = DumpOptions {
        topics: args.topics.clone(),
        start_s: args.start,
        end_s: args.end,
    };
    let err = |k| IngestError::new(&args.log, k);
    let data = std::fs::read(&args.log).map_err(|e| err(e.into()))?;
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let mut write_err: Option<std::io::Error> = None;
    let skipped = dump(&data, &opts, |m| {
        match out.write_all(render(m, args.json).as_bytes()) {
            Ok(()) => true,
            Err(e) => {
                write_err = Some(e);
                false
            }
        }
    })
    .map_err(err)?;
    let flushed = out.flush();
    match write_err.map_or(flushed, Err) {
        // `cat … | head`: the reader went away; not a failure.
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {}
        r => r?,
    }
    for s in skipped {
        ctx.note(format!("skipped topic {s}"));
    }
    Ok(Outcome::CLEAN)
}

/// One output line.
fn render(m: &Dumped<'_>, json: bool) -> String {
    if json {
        let mut s = m.to_json_line();
        s.push('\n');
        s
    } else {
        format!(
            "{} {} [{}] {}\n",
            m.log_time, m.topic, m.message_type, m.json
        )
    }
}
