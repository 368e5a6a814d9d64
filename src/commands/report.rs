//! `mlcp-audit report`: scan folders → the insurer's risk report (exposure, rates with exact
//! Poisson 95 % CIs, baseline ratio, severity, fault by rule, worst events with plots) as a
//! self-contained HTML page, Markdown and `report.json` in `reports/<name>/`.

use super::{Ctx, Outcome};
use anyhow::Context;
use mlcp_report::escape::num;
use mlcp_report::group::{GroupBy, Meta};
use mlcp_report::load::load_scans;
use mlcp_report::output::{write_report, Formats};
use mlcp_report::{build, ReportError, ReportOptions, Units};
use mlcp_storage::input::TempDir;
use mlcp_storage::out::OutDir;
use mlcp_storage::scan_dir::{localize, LocalScan};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Arguments of `mlcp-audit report`.
///
/// Reads what `mlcp-audit scan --out DIR` wrote in each folder (logs.csv, events.parquet,
/// summary.json, traces.parquet) and writes `report.html` (one file, images inlined, no
/// network), `report.md`, `report.json` (every number) and `plots/` (PNG + SVG). Rates: alerts
/// per 1,000 km (or mi) and per hour, collisions and ego-at-fault collisions per million km (or
/// mi), each with an exact Garwood 95 % interval (with zero events: the upper bound). Exit code
/// 0 when the report was written (problems with the input are marked in it), 1 on failure.
#[derive(Debug, clap::Args)]
pub struct ReportArgs {
    /// Scan outputs (made by `mlcp-audit scan --out LOCATION`): folders or prefixes in storage,
    /// plain or partitioned by `scan --shard` (then every shard must have finished).
    #[arg(required = true, value_name = "LOCATION")]
    pub scans: Vec<String>,
    /// Group logs by `folder` (the log's folder), `scan` (the scan folder), or a column of
    /// --meta (e.g. vehicle, operator).
    #[arg(long, value_name = "FIELD")]
    pub group_by: Option<String>,
    /// CSV mapping logs to fields: a `log` column (the log path as scanned, or its trailing
    /// part, e.g. the file name) and any others (vehicle, operator, …).
    #[arg(long, value_name = "FILE.csv")]
    pub meta: Option<PathBuf>,
    /// A known collision rate per million --units to compare with (e.g. a human-driver claims
    /// frequency): the report gives the rate ratio with its 95 % CI.
    #[arg(long, value_name = "RATE")]
    pub baseline: Option<f64>,
    /// Distance unit of exposure and rates.
    #[arg(long, value_enum, default_value = "km")]
    pub units: Units,
    /// Report name: the default output folder is reports/<name>.
    #[arg(long, default_value = "risk")]
    pub name: String,
    /// Output folder, or a prefix in storage (default reports/<name>).
    #[arg(long, value_name = "LOCATION")]
    pub out: Option<String>,
    /// Files to write, comma-separated: html, md, json.
    #[arg(long, value_delimiter = ',', default_value = "html,md,json")]
    pub format: Vec<String>,
    /// Number of worst events listed and drawn.
    #[arg(long, default_value_t = 10)]
    pub top: usize,
    /// Title of the report.
    #[arg(long, default_value = "Fleet risk report")]
    pub title: String,
}

fn formats(list: &[String]) -> Result<Formats, ReportError> {
    let mut f = Formats {
        html: false,
        md: false,
        json: false,
    };
    for s in list {
        match s.trim() {
            "html" => f.html = true,
            "md" | "markdown" => f.md = true,
            "json" => f.json = true,
            other => {
                return Err(ReportError::BadOption {
                    flag: "format",
                    value: other.to_string(),
                    requirement: "must be html, md or json (comma-separated)",
                })
            }
        }
    }
    Ok(f)
}

fn options(args: &ReportArgs) -> Result<ReportOptions, ReportError> {
    if let Some(b) = args.baseline {
        if !(b.is_finite() && b > 0.0) {
            return Err(ReportError::BadOption {
                flag: "baseline",
                value: b.to_string(),
                requirement: "must be a positive rate (collisions per million --units)",
            });
        }
    }
    let name_ok = !args.name.is_empty()
        && args.name != ".."
        && !args.name.contains(['/', '\\'])
        && args.name != ".";
    if !name_ok {
        return Err(ReportError::BadOption {
            flag: "name",
            value: args.name.clone(),
            requirement: "must be a plain folder name (no slashes)",
        });
    }
    let meta = args.meta.as_deref().map(Meta::load).transpose()?;
    let group_by = args
        .group_by
        .as_deref()
        .map(|g| GroupBy::parse(g, meta.as_ref()))
        .transpose()?;
    Ok(ReportOptions {
        group_by,
        meta,
        baseline: args.baseline,
        units: args.units,
        top_n: args.top,
        ..ReportOptions::default()
    })
}

pub fn run(ctx: &Ctx, args: &ReportArgs) -> anyhow::Result<Outcome> {
    let formats = formats(&args.format)?;
    let opts = options(args)?;
    let local: Vec<LocalScan> = args
        .scans
        .iter()
        .map(|s| localize(s))
        .collect::<Result<_, _>>()?;
    let dirs: Vec<PathBuf> = local.iter().map(|l| l.dir.clone()).collect();
    let mut set = load_scans(&dirs)?;
    for (info, l) in set.scans.iter_mut().zip(&local) {
        info.dir = l.name.clone();
    }
    let mut report = build(&set, &opts);
    let out_loc = args
        .out
        .clone()
        .unwrap_or_else(|| format!("reports/{}", args.name));
    let out_dir = OutDir::parse(&out_loc)?;
    let (out, tmp) = match &out_dir {
        OutDir::Local(p) => (p.clone(), None),
        OutDir::Remote(_) => {
            let t = TempDir::new("report")?;
            (t.path().to_path_buf(), Some(t))
        }
    };
    if formats.html || formats.md || formats.json {
        let draw = formats.html || formats.md;
        for note in pre_crash_records(&mut report, &set.scans, &out, draw)? {
            report.notices.push(mlcp_report::metrics::Notice {
                kind: "pre_crash_record".into(),
                message: note,
            });
        }
    }
    let written = write_report(&mut report, &set, &dirs, &out, formats, &args.title)?;
    if tmp.is_some() {
        out_dir.upload_dir(&out)?;
    }
    for n in &report.notices {
        ctx.note(format!("note: {}", n.message));
    }
    let f = &report.fleet;
    let u = &report.units;
    println!(
        "{} logs read ({} failed): {} h, {} {u}; {} alerts, {} collisions ({} ego at fault)",
        f.logs.read,
        f.logs.failed,
        num(Some(f.exposure.hours)),
        num(Some(f.exposure.distance)),
        f.counts.alerts,
        f.counts.collisions,
        f.counts.at_fault_collisions
    );
    let r = &f.rates.collisions_per_1m;
    println!(
        "collisions per million {u}: {} [95 % CI {}, {}]",
        num(r.value),
        num(r.lo),
        num(r.hi)
    );
    ctx.note(format!(
        "wrote {} files in {}",
        written.files.len(),
        out_dir.display()
    ));
    Ok(Outcome::CLEAN)
}

/// The worst collisions' pre-crash records: the scan's outputs hold no samples, so each
/// collision's log is read again and queried at the collision (`query`'s own code path, as
/// `mlcp-audit query LOG --event N` does), the record's plot written to `out/plots/`
/// (`event_NN_precrash.png|svg`). A log that can no longer be read, or whose collision is not
/// found again, gives a note naming it; the rest go on.
fn pre_crash_records(
    report: &mut mlcp_report::Report,
    scans: &[mlcp_report::load::ScanInfo],
    out: &Path,
    draw: bool,
) -> anyhow::Result<Vec<String>> {
    // The worst collisions grouped by the log (and ego) they are read from: each log once.
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for k in (0..report.worst_events.len()).filter(|&k| report.worst_events[k].kind == "collision")
    {
        let e = &report.worst_events[k];
        let key = (e.scan, e.log.as_str(), e.ego_id);
        match groups.iter_mut().find(|g| {
            let f = &report.worst_events[g[0]];
            (f.scan, f.log.as_str(), f.ego_id) == key
        }) {
            Some(g) => g.push(k),
            None => groups.push(vec![k]),
        }
    }
    if groups.is_empty() {
        return Ok(Vec::new());
    }
    let plots = out.join("plots");
    if draw {
        std::fs::create_dir_all(&plots).with_context(|| format!("creating {}", plots.display()))?;
    }
    let plots = draw.then_some(plots.as_path());
    let events = &report.worst_events;
    let made: Vec<(usize, Result<mlcp_report::severity::EventRecord, String>)> = groups
        .par_iter()
        .flat_map_iter(|g| {
            let first = &events[g[0]];
            let read = ScanReading::of(scans.get(first.scan)).and_then(|how| {
                let opts = mlcp_ingest::ReadOptions {
                    ego_id: Some(first.ego_id),
                    ..mlcp_ingest::ReadOptions::default()
                };
                // The path as the scan was given it (relative ones from the folder `report`
                // runs in).
                // The note names the log; the error says why.
                mlcp_storage::input::read_location(&first.log, &opts)
                    .map(|log| (how, log))
                    .map_err(|err| err.kind.to_string())
            });
            g.iter()
                .map(|&k| {
                    let r = match &read {
                        Ok((how, log)) => pre_crash_record(&events[k], &log.frame, how, plots),
                        Err(m) => Err(m.clone()),
                    };
                    (k, r)
                })
                .collect::<Vec<_>>()
        })
        .collect();
    let mut notes = Vec::new();
    for (k, r) in made {
        let e = &mut report.worst_events[k];
        match r {
            Ok(rec) => e.pre_crash = Some(rec),
            Err(m) => notes.push(format!(
                "no pre-crash record for worst event #{} ({}, event {}): {m}",
                e.rank, e.log, e.event
            )),
        }
    }
    Ok(notes)
}

/// The settings a scan recorded in its summary.json that decide which collisions a log shows:
/// track conditioning, contact versus collision, the fault rules (lane width).
struct ScanReading {
    conditioning: mlcp_features::condition::ConditionConfig,
    contact: mlcp_scan::contact::ContactConfig,
    fault: mlcp_fault::FaultConfig,
}

impl ScanReading {
    /// The scan's own settings; the defaults where its summary.json has none (scans written
    /// before they were recorded); an error when they cannot be read.
    fn of(scan: Option<&mlcp_report::load::ScanInfo>) -> Result<ScanReading, String> {
        fn field<T: serde::de::DeserializeOwned + Default>(
            v: Option<&serde_json::Value>,
            what: &str,
        ) -> Result<T, String> {
            match v {
                None | Some(serde_json::Value::Null) => Ok(T::default()),
                Some(v) => serde_json::from_value(v.clone())
                    .map_err(|e| format!("the scan's summary.json has unusable {what}: {e}")),
            }
        }
        let settings = scan.map(|s| &s.settings);
        Ok(ScanReading {
            conditioning: field(
                settings.and_then(|v| v.get("conditioning")),
                "settings.conditioning",
            )?,
            contact: field(settings.and_then(|v| v.get("contact")), "settings.contact")?,
            fault: field(scan.map(|s| &s.fault_config), "fault_config")?,
        })
    }
}

/// One collision's record ([`pre_crash_records`]) from its log's `frame`, read and conditioned
/// with the scan's settings `how`; its plot drawn into `plots` when given.
fn pre_crash_record(
    e: &mlcp_report::severity::WorstEvent,
    frame: &mlcp_frame::TrajectoryFrame,
    how: &ScanReading,
    plots: Option<&Path>,
) -> Result<mlcp_report::severity::EventRecord, String> {
    use mlcp_query::{query, QuerySettings, Selection};
    let (t0, t1) = frame.time_range();
    if e.start_t < t0 || e.start_t > t1 {
        return Err(format!(
            "the log now runs from {t0:.2} s to {t1:.2} s, not to the collision at {:.2} s \
             (changed since the scan?)",
            e.start_t
        ));
    }
    let mut s = QuerySettings::new(Selection::At(e.start_t), how.fault.clone());
    s.scan.conditioning = how.conditioning;
    s.scan.contact = how.contact;
    s.ego = Some(e.ego_id);
    s.actor = Some(e.other_id);
    s.counterfactuals = false;
    // The record needs the collision, not the alerts: any scorer finds the same contacts.
    let q =
        query(frame, &e.log, &mlcp_scan::TtcRule::default(), &s).map_err(|err| err.to_string())?;
    let rec = q
        .pre_crash
        .filter(|r| (r.impact_t - e.start_t).abs() <= 0.05)
        .ok_or_else(|| {
            format!(
                "the log no longer shows this collision at {:.2} s (changed since the scan?)",
                e.start_t
            )
        })?;
    let title = format!(
        "{}: ego {} and actor {}, the {:.0} s before the impact at {:.2} s",
        e.log, e.ego_id, e.other_id, rec.record_s, rec.impact_t
    );
    let stem = format!("event_{:02}_precrash", e.rank);
    if let Some(plots) = plots {
        for ext in ["png", "svg"] {
            let path = plots.join(format!("{stem}.{ext}"));
            mlcp_query::plot::write_pre_crash_plot(&rec, &title, &path)
                .map_err(|err| err.to_string())?;
        }
    }
    let (columns, rows) = mlcp_query::precrash::pre_crash_table(&rec, e.ego_id);
    Ok(mlcp_report::severity::EventRecord {
        title,
        legend: mlcp_query::precrash::PRE_CRASH_TABLE_KEY.to_string(),
        columns,
        rows,
        plot: plots.map(|_| format!("plots/{stem}.png")),
        data: serde_json::to_value(&rec).map_err(|err| err.to_string())?,
    })
}
