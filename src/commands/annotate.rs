//! `annotate LOG.mcap --scan DIR -o OUT.mcap`: a copy of an MCAP log with the scan's findings
//! as Foxglove channels ([`mlcp_report::annotate`]).

use super::{Ctx, Outcome};
use anyhow::{bail, Context};
use clap::Args;
use mlcp_report::annotate::{annotate, pair_boxes, Findings, BOXES_TOPIC, LOG_TOPIC, STATE_TOPIC};
use mlcp_report::load::{load_scans, LogRec};
use mlcp_report::traces::load_traces;
use polars::prelude::{DataType, ParquetReader, SerReader};
use std::collections::HashSet;
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct AnnotateArgs {
    /// The MCAP log the scan read.
    pub log: PathBuf,
    /// The scan's output folder (`scan --out DIR`) that includes this log.
    #[arg(long)]
    pub scan: PathBuf,
    /// Where to write the annotated copy (.mcap).
    #[arg(long, short)]
    pub out: PathBuf,
}

/// The row of `logs` that is `log`: the same path as the scan was given, the same file, or the
/// only log of the scan with the same file name.
fn matching<'a>(logs: &'a [LogRec], log: &Path) -> Option<&'a LogRec> {
    let given = log.to_string_lossy();
    if let Some(r) = logs.iter().find(|r| r.log == given) {
        return Some(r);
    }
    let canon = std::fs::canonicalize(log).ok();
    if let Some(r) = logs
        .iter()
        .find(|r| canon.is_some() && std::fs::canonicalize(&r.log).ok() == canon)
    {
        return Some(r);
    }
    let name = log.file_name()?;
    let same: Vec<&LogRec> = logs
        .iter()
        .filter(|r| Path::new(&r.log).file_name() == Some(name))
        .collect();
    (same.len() == 1).then(|| same[0])
}

/// The scan's own record of the log: its start (ns) and duration (s), from `logs.parquet`
/// (scans before schema version 2 have neither file nor start: `None`).
fn recorded(scan: &Path, log: &str) -> anyhow::Result<Option<(Option<i64>, Option<f64>)>> {
    let p = scan.join("logs.parquet");
    if !p.is_file() {
        return Ok(None);
    }
    let df = ParquetReader::new(std::fs::File::open(&p)?)
        .finish()
        .map_err(|e| anyhow::anyhow!("reading {}: {e}", p.display()))?;
    let names = df.column("log")?.str()?.clone();
    let Some(i) = names.iter().position(|n| n == Some(log)) else {
        return Ok(None);
    };
    let start = df
        .column("start_time")?
        .cast(&DataType::Int64)?
        .i64()?
        .get(i);
    let duration = df.column("duration_s")?.f64()?.get(i);
    Ok(Some((start, duration)))
}

pub fn run(ctx: &Ctx, a: &AnnotateArgs) -> anyhow::Result<Outcome> {
    let shown = a.log.display();
    let bytes = std::fs::read(&a.log).with_context(|| format!("cannot read {shown}"))?;
    if !bytes.starts_with(mcap::MAGIC) {
        bail!("{shown} is not an MCAP file: annotate writes a copy of an MCAP log with the findings as Foxglove channels (CSV, Parquet, highD and CommonRoad logs have no viewer channels to add to)");
    }
    if let (Ok(x), Ok(y)) = (std::fs::canonicalize(&a.log), std::fs::canonicalize(&a.out)) {
        if x == y {
            bail!(
                "--out {} is the log itself: write the annotated copy elsewhere",
                a.out.display()
            );
        }
    }
    let set = load_scans(std::slice::from_ref(&a.scan))?;
    let Some(row) = matching(&set.logs, &a.log) else {
        let some: Vec<&str> = set.logs.iter().take(5).map(|r| r.log.as_str()).collect();
        bail!(
            "the scan in {} did not scan {shown} (its {} logs include {}): scan the log first, or give the scan that read it",
            a.scan.display(),
            set.logs.len(),
            some.join(", ")
        );
    };
    if row.status != "ok" {
        bail!(
            "the scan in {} could not read {shown} ({}): {}",
            a.scan.display(),
            row.status,
            row.error
        );
    }
    let log = mlcp_ingest::mcap::read_bytes(&a.log, &bytes, &Default::default())
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let start_ns = log
        .meta
        .start_time_ns
        .with_context(|| format!("{shown} has no messages to take a start time from"))?;
    if let Some((start, duration)) = recorded(&a.scan, &row.log)? {
        if start.is_some_and(|s| s != start_ns) {
            bail!(
                "the scan's {} started at {} ns, {shown} starts at {start_ns} ns: not the same log",
                row.log,
                start.unwrap_or_default()
            );
        }
        let (t0, t1) = log.frame.time_range();
        let here = t1 - t0;
        // Within one sample at 20 Hz: conditioning may drop an end sample.
        if duration.is_some_and(|d| (d - here).abs() > 0.05) {
            bail!(
                "the scan's {} lasts {:.3} s, {shown} lasts {here:.3} s: not the same log",
                row.log,
                duration.unwrap_or_default()
            );
        }
    }
    let events: Vec<_> = set
        .events
        .iter()
        .filter(|e| e.log == row.log)
        .cloned()
        .collect();
    let wanted: HashSet<(String, u64)> = events.iter().map(|e| (e.log.clone(), e.number)).collect();
    let mut traces = load_traces(&a.scan, &wanted)?;
    if !events.is_empty() && traces.is_empty() {
        log::warn!(
            "{}: no traces.parquet entries for {shown}: the states carry no scores",
            a.scan.display()
        );
    }
    let boxes = pair_boxes(&log.frame, &events);
    let findings = Findings {
        start_ns,
        boxes,
        events: events
            .into_iter()
            .map(|e| {
                let t = traces.remove(&(e.log.clone(), e.number));
                (e, t)
            })
            .collect(),
    };
    let tmp = a.out.with_extension("mcap.partial");
    let file =
        std::fs::File::create(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
    let written = match annotate(&bytes, &findings, std::io::BufWriter::new(file)) {
        Ok((w, buf)) => buf
            .into_inner()
            .map_err(|e| e.into_error())
            .and_then(|f| f.sync_all())
            .map(|()| w),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            return Err(anyhow::anyhow!("{shown}: {e}"));
        }
    };
    let written = match written {
        Ok(w) => w,
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            return Err(anyhow::anyhow!("writing {}: {e}", tmp.display()));
        }
    };
    std::fs::rename(&tmp, &a.out)
        .with_context(|| format!("cannot move {} to {}", tmp.display(), a.out.display()))?;
    ctx.note(format!(
        "{}: {} messages copied; {} on {LOG_TOPIC}, {} on {STATE_TOPIC}, {} on {BOXES_TOPIC}",
        a.out.display(),
        written.copied,
        written.log_lines,
        written.states,
        written.scenes
    ));
    Ok(Outcome::CLEAN)
}
