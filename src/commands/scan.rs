//! `mlcp-audit scan`: every log under the given paths → alert and collision events with fault,
//! written to `--out` as `events.csv`, `events.parquet`, `logs.csv`, `summary.json`, and a
//! console table.

use super::{Ctx, Outcome};
use anyhow::Context;
use mlcp_fault::FaultConfig;
use mlcp_features::condition::condition_frame;
use mlcp_features::road::RoadFrame;
use mlcp_features::Traffic;
use mlcp_frame::io::{write_csv_df, write_parquet_df};
use mlcp_frame::TrajectoryFrame;
use mlcp_ingest::ReadOptions;
use mlcp_model::{ModelSource, MODEL_ENV};
use mlcp_scan::config::{parse_class_list, parse_ego_size, ClassList, PolicyConfig, ScanConfig};
use mlcp_scan::grade::{grade_alert, Graded};
use mlcp_scan::or_ttc::horizon;
use mlcp_scan::report::{
    events_frame_detailed, logs_frame_detailed, render_table, traces_frame, EventDetail,
    EventTrace, LogEvent, LogRow,
};
use mlcp_scan::severity::{severity, trace, Severity, TracePoint};
use mlcp_scan::{
    collision, scan_conditioned, EgoChoice, LogScan, Policy, ScanSettings, TtcRule, WindowScorer,
};
use mlcp_storage::input::{list_inputs, Input, Kind, TempDir};
use mlcp_storage::out::OutDir;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `mlcp-audit scan`.
///
/// Outputs (in `--out`, default `reports/scan/`): `events.csv` and `events.parquet` (one row per
/// alert or collision: log, event (1-based number within the log), ego_id, other_id, kind,
/// start_t, end_t, peak_score, peak_t, collision_t, lead_time_s, at_fault, at_fault_id, rule,
/// closing_speed_mps, min_gap_m, min_ttc_s, evidence), `logs.csv` (one row per file: status
/// ok/error/skipped with the reason, duration, distance and time driven), `traces.parquet`
/// (per event: both poses and the score every R seconds from 3 s before to 1 s after it, for
/// `mlcp-audit report`), `summary.json`. Exit code 0: nothing found;
/// 3: alerts or collisions found; 4: some logs could not be read (the rest were scanned).
#[derive(Debug, clap::Args)]
pub struct ScanArgs {
    /// Log files or directories (searched recursively), or objects and prefixes in storage
    /// (`s3://bucket/prefix`, `gs://…`, `az://…`, `http(s)://…`; credentials from the cloud's
    /// standard environment).
    #[arg(required = true, value_name = "LOCATION")]
    pub paths: Vec<String>,
    /// The MLCP model file (default: $MLCP_AUDIT_MODEL if set, else the default model built into
    /// this binary; `mlcp-audit model show` prints its card).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Score with the time-to-collision rule (alert when the boxes would touch within this many
    /// seconds at constant velocity) instead of an MLCP: the baseline.
    #[arg(long, value_name = "SECONDS", conflicts_with = "model")]
    pub ttc: Option<f64>,
    /// Alert with the model alone at its stored threshold (or --threshold), ignoring its card's
    /// alert policy (the bundled model's is the model or the TTC rule). The policy's internals
    /// (the TTC rule's horizon in a union, its lateral cap and extrapolation, alert-start
    /// refinement) are keys of the scan configuration's `[policy]` section.
    #[arg(long, conflicts_with = "ttc")]
    pub model_only: bool,
    /// Output folder, or a prefix in storage (`s3://bucket/scans/today`).
    #[arg(long, value_name = "LOCATION", default_value = "reports/scan")]
    pub out: String,
    /// Scan shard I of N (0-based) only: the inputs whose location hashes to I (N shards take
    /// every input once). Outputs are then partitioned under --out (`events/`, `logs/`,
    /// `traces/`, `summary/` part files and `manifest/part-IIII-of-NNNN.jsonl`), and a rerun
    /// skips the inputs the manifest has done with the same content, model and settings.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<mlcp_storage::shard::Shard>,
    /// The actor to scan as the ego (logs without an ego: every vehicle in turn when omitted).
    #[arg(long)]
    pub ego: Option<u64>,
    /// Alert threshold on the model's score in [0, 1]: alert when the score is strictly above it,
    /// as with the model's stored threshold (default: the stored one, or the one the card's
    /// alert policy gives the model within the union). With a union it moves the model's
    /// threshold inside it (below 1); for the model alone at P add --model-only.
    #[arg(long)]
    pub threshold: Option<f64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// MCAP: topic of the ego's nav_msgs/msg/Odometry (default: chosen by message type).
    #[arg(long)]
    pub ego_topic: Option<String>,
    /// MCAP: topic of the derived_object_msgs/msg/ObjectArray (default: chosen by message type).
    #[arg(long)]
    pub objects_topic: Option<String>,
    /// Fault-rule parameters (TOML; see configs/fault.toml for the keys and defaults).
    #[arg(long)]
    pub fault_config: Option<PathBuf>,
    /// Scan settings (TOML; see configs/scan.toml): classes, the alert policy's internals
    /// (`[policy]`), track conditioning (smoother, gap limit), contact-versus-collision
    /// thresholds, and the ego's `[vehicle]` geometry.
    #[arg(long)]
    pub scan_config: Option<PathBuf>,
    /// The ego's bounding box, LENGTH,WIDTH in metres (e.g. 4.8,1.9): overrides the log's and
    /// the scan configuration's `[vehicle]` size.
    #[arg(long, value_name = "L,W", value_parser = parse_ego_size)]
    pub ego_size: Option<(f64, f64)>,
    /// Classes of the other actors to scan, comma-separated (car, truck, bus, motorcycle,
    /// bicycle, pedestrian, unknown, or all; default: car,truck,bus,motorcycle,unknown).
    #[arg(long, value_name = "CLASSES", value_parser = parse_class_list)]
    pub classes: Option<ClassList>,
}

/// The scorer and what the summary says about it.
pub(super) struct ScorerChoice {
    pub(super) scorer: Box<dyn WindowScorer>,
    /// The model's label (its path, or `embedded:default.mlcp`) and the SHA-256 of its bytes.
    pub(super) model: Option<(String, String)>,
    card: serde_json::Value,
}

/// The scan configuration `--scan-config` names, or the defaults.
pub(super) fn scan_config(args: &ScanArgs) -> anyhow::Result<ScanConfig> {
    Ok(match &args.scan_config {
        Some(p) => ScanConfig::load(p)?,
        None => ScanConfig::default(),
    })
}

pub(super) fn choose_scorer(
    args: &ScanArgs,
    policy: &PolicyConfig,
) -> anyhow::Result<ScorerChoice> {
    if args.model_only && policy.overrides_the_card() {
        anyhow::bail!(
            "--model-only with the scan configuration's [policy] or_ttc_s, ttc_lateral_s or \
             ttc_accel: the model alone has no TTC rule; drop --model-only or those keys"
        );
    }
    if args.ttc.is_some() && policy.or_ttc_s.is_some() {
        anyhow::bail!(
            "--ttc with the scan configuration's [policy] or_ttc_s: the TTC rule alone is not a \
             union with the model; drop one of them"
        );
    }
    let lateral = Policy::check_ttc_lateral(policy.ttc_lateral_s).map_err(anyhow::Error::msg)?;
    let ttc_accel = policy.ttc_accel.unwrap_or(false);
    if let Some(ttc_s) = args.ttc {
        let ttc_s = horizon("--ttc", ttc_s).map_err(anyhow::Error::msg)?;
        if let Some(p) = args.threshold {
            anyhow::bail!(
                "--threshold {p} with --ttc {ttc_s}: the time-to-collision rule alone has no \
                 threshold (it alerts where the boxes would touch within the horizon); drop \
                 --threshold, or change --ttc"
            );
        }
        let lateral_s = Policy::lateral(lateral, None);
        let mut card = serde_json::json!({ "kind": "ttc_rule", "ttc_s": ttc_s });
        if let Some(l) = lateral_s {
            card["ttc_lateral_s"] = serde_json::json!(l);
        }
        if ttc_accel {
            card["ttc_accel"] = serde_json::json!(true);
        }
        let rule = TtcRule {
            ttc_s,
            lateral_s,
            accel: ttc_accel,
            ..TtcRule::default()
        };
        return Ok(ScorerChoice {
            scorer: Box::new(rule),
            model: None,
            card,
        });
    }
    let chosen =
        Policy::from_flags(args.model_only, policy.or_ttc_s).map_err(anyhow::Error::msg)?;
    model_scorer(
        args.model.as_deref(),
        chosen,
        lateral,
        policy.ttc_accel,
        args.threshold,
    )
}

fn model_scorer(
    path: Option<&Path>,
    policy: Policy,
    ttc_lateral: Option<f64>,
    ttc_accel: mlcp_scan::or_ttc::AccelFlag,
    threshold: Option<f64>,
) -> anyhow::Result<ScorerChoice> {
    let source = ModelSource::resolve(path);
    if let ModelSource::File(p) = &source {
        if !p.exists() {
            anyhow::bail!(
                "the model {} does not exist: train one (`mlcp-audit generate`, then \
                 `mlcp-audit train`; see their --help), pass another --model FILE, unset \
                 {MODEL_ENV} to use the built-in default model, or use --ttc SECONDS for the \
                 time-to-collision baseline",
                p.display()
            );
        }
    }
    let loaded = source
        .load()
        .with_context(|| format!("loading the model: {source}"))?;
    let mut card = serde_json::to_value(loaded.model.card())?;
    let (scorer, union) = policy
        .scorer_with(loaded.model, ttc_lateral, ttc_accel, threshold)
        .map_err(anyhow::Error::msg)?;
    if let Some(u) = union {
        card = serde_json::json!({
            "kind": "or_ttc", "ttc_s": u.ttc_s, "threshold": u.threshold,
            "ttc_lateral_s": u.lateral_s, "model": card
        });
        if u.accel {
            card["ttc_accel"] = serde_json::json!(true);
        }
    }
    Ok(ScorerChoice {
        scorer,
        model: Some((source.label(), loaded.sha256)),
        card,
    })
}

/// Stack of each scan worker thread.
pub(super) const WORKER_STACK_BYTES: usize = 16 << 20;

/// Where one log's scan spent its time (s of wall time; `summary.json`'s `timing.phases_s` adds
/// them over the logs, so when logs are scanned at once they overlap).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub(super) struct Phases {
    /// Reading and decoding the log into the canonical frame.
    pub(super) decode: f64,
    /// Conditioning the tracks.
    pub(super) condition: f64,
    /// The egos' road frames and traffic grids.
    pub(super) road_frame: f64,
    /// Contacts, windows, features, scoring (model and TTC), alert runs, collisions, fault.
    pub(super) pairs: f64,
    /// Each event's severity and trace, refined starts included.
    pub(super) events: f64,
}

impl Phases {
    pub(super) fn add(&mut self, o: &Phases) {
        self.decode += o.decode;
        self.condition += o.condition;
        self.road_frame += o.road_frame;
        self.pairs += o.pairs;
        self.events += o.events;
    }
}

/// What one worker returns for one file.
pub(super) struct FileResult {
    pub(super) row: LogRow,
    pub(super) phases: Phases,
    /// The ego's time covered (s), for `driven_s`.
    pub(super) driven_s: Option<f64>,
    pub(super) events: Vec<LogEvent>,
    pub(super) details: Vec<EventDetail>,
    pub(super) traces: Vec<EventTrace>,
}

impl FileResult {
    fn failed(row: LogRow, phases: Phases) -> Self {
        FileResult {
            row,
            phases,
            driven_s: None,
            events: Vec::new(),
            details: Vec::new(),
            traces: Vec::new(),
        }
    }
}

/// A log's events with their details and traces.
type Numbered = (Vec<LogEvent>, Vec<EventDetail>, Vec<EventTrace>);

/// Numbers the events of one log (1-based, in `LogScan.events` order), with their severity and
/// trace, read from the frame while it is still in memory, and each alert's grade from the
/// recorded frame `raw` ([`mlcp_scan::grade`]). Each ego's road frame (and traffic grid) is
/// built once; the events' severities, traces and grades run in parallel.
fn log_events(
    name: &str,
    start_ns: Option<i64>,
    frame: &TrajectoryFrame,
    raw: &TrajectoryFrame,
    scan: LogScan,
    scorer: &dyn WindowScorer,
    settings: &ScanSettings,
) -> Numbered {
    let lead = scorer.timing().lead_s;
    let tracks = frame.tracks();
    let max_gap_s = settings.conditioning.max_gap_s;
    let track_of = |id: u64| tracks.iter().find(|t| t.actor_id == id).copied();
    let raw_tracks = raw.tracks();
    let raw_of = |id: u64| raw_tracks.iter().find(|t| t.actor_id == id).copied();
    let mut ego_ids: Vec<u64> = scan.events.iter().map(|e| e.ego_id).collect();
    ego_ids.sort_unstable();
    ego_ids.dedup();
    let roads: Vec<(u64, RoadFrame, Traffic)> = ego_ids
        .par_iter()
        .filter_map(|&id| {
            let e = track_of(id)?;
            let p = &settings.proximity;
            let mut road = RoadFrame::from_track(&e, p.lane_width_m);
            if p.lane_width_auto {
                let others: Vec<_> = tracks
                    .iter()
                    .filter(|t| t.actor_id != e.actor_id)
                    .filter(|t| settings.classes.contains(&t.class))
                    .copied()
                    .collect();
                road.choose_lane_width(p.lane_width_m, true, &others);
            }
            // On the scorer's grid, as the scan builds it: the trace's grid points read the
            // same states instead of interpolating every other track.
            let traffic =
                match scorer.uses_traffic() {
                    true => {
                        let (t0, t1) = e.time_range();
                        Traffic::around(&tracks, e.actor_id, &settings.classes, max_gap_s)
                            .with_grid(&road, scorer.timing().step_s, t0, t1)
                    }
                    false => Traffic::empty(),
                };
            Some((id, road, traffic))
        })
        .collect();
    type Figures = (f64, Severity, Vec<TracePoint>, Option<Graded>);
    let figures: Vec<Figures> = scan
        .events
        .par_iter()
        .map(|event| {
            let pair = (track_of(event.ego_id), track_of(event.other_id));
            let road = roads.iter().find(|(id, ..)| *id == event.ego_id);
            let grade = match (raw_of(event.ego_id), raw_of(event.other_id)) {
                (Some(e), Some(o)) => grade_alert(event, &e, &o, lead, settings.merge_gap_s),
                _ => None,
            };
            match (pair, road) {
                ((Some(e), Some(o)), Some((_, road, traffic))) => {
                    let contact = collision::first_contact(&e, &o, settings.contact_step_s);
                    (
                        road.lane_width,
                        severity(event, lead, &e, &o),
                        trace(event, road, traffic, &e, &o, contact, scorer, settings),
                        grade,
                    )
                }
                _ => (
                    settings.proximity.lane_width_m,
                    Severity::default(),
                    Vec::new(),
                    grade,
                ),
            }
        })
        .collect();
    let mut events = Vec::with_capacity(scan.events.len());
    let mut details = Vec::with_capacity(scan.events.len());
    let mut traces = Vec::with_capacity(scan.events.len());
    for (i, (event, (lane_width_m, sev, points, grade))) in
        scan.events.into_iter().zip(figures).enumerate()
    {
        let number = i as u64 + 1;
        traces.push(EventTrace {
            log: name.to_string(),
            log_start_ns: start_ns,
            number,
            lane_width_m,
            points,
        });
        events.push(LogEvent {
            log: name.to_string(),
            log_start_ns: start_ns,
            event,
        });
        details.push(EventDetail {
            number,
            severity: sev,
            grade,
        });
    }
    (events, details, traces)
}

pub(super) fn scan_file(
    input: &Input,
    opts: &ReadOptions,
    scorer: &dyn WindowScorer,
    settings: &ScanSettings,
    fault: &FaultConfig,
) -> FileResult {
    let name = input.name.clone();
    let mut row = blank_row(&name, "error", String::new());
    let mut phases = Phases::default();
    let clock = Instant::now();
    let log = input.read(opts);
    phases.decode = clock.elapsed().as_secs_f64();
    let log = match log {
        Ok(l) => l,
        Err(e) => {
            row.error = e.kind.to_string();
            return FileResult::failed(row, phases);
        }
    };
    row.format = log.meta.format.to_string();
    row.start_time_ns = log.meta.start_time_ns;
    if let Some(id) = log
        .frame
        .actor_ids()
        .into_iter()
        .find(|&id| id > i64::MAX as u64)
    {
        log::warn!(
            "{name}: actor id {id} is above 2^63 - 1: the outputs write it as the signed 64-bit integer with the same bits ({})",
            mlcp_scan::report::id_i64(id)
        );
    }
    // The frames are dropped at the end of this function: only events are kept. Everything
    // below (events, severity, traces) reads the conditioned frame.
    let clock = Instant::now();
    let conditioned = condition_frame(&log.frame, &settings.conditioning);
    phases.condition = clock.elapsed().as_secs_f64();
    let conditioned = match conditioned {
        Ok(c) => c,
        Err(e) => {
            row.error = format!("cannot condition the tracks: {e}");
            return FileResult::failed(row, phases);
        }
    };
    drop(log.frame);
    match scan_conditioned(&conditioned, scorer, settings, fault) {
        Ok(s) => {
            row.status = "ok".into();
            row.duration_s = Some(s.duration_s);
            row.distance_km = Some(s.distance_km);
            row.n_actors = Some(s.n_actors as u64);
            row.n_alerts = s.n_alerts() as u64;
            row.n_collisions = s.n_collisions() as u64;
            row.n_contacts = s.n_contacts() as u64;
            row.n_gaps = Some(s.n_gaps as u64);
            let driven_s = Some(s.driven_s);
            phases.road_frame = s.road_s;
            phases.pairs = s.pairs_s;
            let clock = Instant::now();
            let (events, details, traces) = log_events(
                &name,
                row.start_time_ns,
                &conditioned.frame,
                &conditioned.raw,
                s,
                scorer,
                settings,
            );
            phases.events = clock.elapsed().as_secs_f64();
            FileResult {
                row,
                phases,
                driven_s,
                events,
                details,
                traces,
            }
        }
        Err(e) => {
            row.error = e.to_string();
            FileResult::failed(row, phases)
        }
    }
}

pub(super) fn settings(
    args: &ScanArgs,
    file: &ScanConfig,
    fault: &FaultConfig,
) -> anyhow::Result<ScanSettings> {
    let mut s = ScanSettings {
        threshold: args.threshold,
        ego: args.ego.map(EgoChoice::Actor).unwrap_or_default(),
        ..ScanSettings::default()
    };
    file.apply(&mut s);
    if let Some((l, w)) = args.ego_size {
        s.conditioning.ego.length_m = Some(l);
        s.conditioning.ego.width_m = Some(w);
    }
    if let Some(c) = &args.classes {
        s.classes = c.0.clone();
    }
    s.proximity.lane_width_m = fault.lane_width_m.or_default();
    s.proximity.lane_width_auto = fault.lane_width_m.is_auto();
    s.validate()
        .map_err(|e| anyhow::anyhow!("{e} (check --threshold and the scan configuration)"))?;
    Ok(s)
}

pub fn run(ctx: &Ctx, args: &ScanArgs) -> anyhow::Result<Outcome> {
    if let Some(shard) = args.shard {
        return super::scan_shard::run(ctx, args, shard);
    }
    let started = Instant::now();
    let fault = match &args.fault_config {
        Some(p) => FaultConfig::load(p)?,
        None => FaultConfig::default(),
    };
    let config = scan_config(args)?;
    let settings = settings(args, &config, &fault)?;
    let choice = choose_scorer(args, &config.policy)?;
    let scorer = choice.scorer.as_ref();
    let opts = ReadOptions {
        ego_topic: args.ego_topic.clone(),
        objects_topic: args.objects_topic.clone(),
        ego_id: args.ego,
    };
    let mut rows: Vec<LogRow> = Vec::new();
    let mut logs: Vec<Input> = Vec::new();
    for (input, kind) in classified(list_inputs(&args.paths)?) {
        let blank = |status: &str, error: String| blank_row(&input.name, status, error);
        match kind {
            Kind::Log(_) => logs.push(input),
            Kind::Skipped(why) => rows.push(blank("skipped", why)),
            Kind::Error(e) => rows.push(blank("error", e)),
        }
    }
    // Polars' readers are stack-hungry; rayon's default 2 MiB per worker is not enough for
    // nested work stealing over many files.
    let mut pool = rayon::ThreadPoolBuilder::new().stack_size(WORKER_STACK_BYTES);
    if let Some(j) = args.jobs {
        anyhow::ensure!(j > 0, "--jobs must be at least 1");
        pool = pool.num_threads(j);
    }
    let pool = pool.build().context("cannot start the worker threads")?;
    // Many logs: one log per worker, pairs in sequence; few logs: pairs in parallel too.
    let settings = ScanSettings {
        parallel_pairs: logs.len() < pool.current_num_threads(),
        ..settings
    };
    let pb = ctx.progress(logs.len() as u64, "scanning");
    let results: Vec<FileResult> = pool.install(|| {
        logs.par_iter()
            .map(|p| {
                let r = scan_file(p, &opts, scorer, &settings, &fault);
                pb.inc(1);
                r
            })
            .collect()
    });
    pb.finish_and_clear();
    let mut events: Vec<LogEvent> = Vec::new();
    let mut details: Vec<EventDetail> = Vec::new();
    let mut traces: Vec<EventTrace> = Vec::new();
    let mut driven: HashMap<String, f64> = HashMap::new();
    let n_scanned = results.len();
    let mut phases = Phases::default();
    for r in results {
        phases.add(&r.phases);
        if let Some(d) = r.driven_s {
            driven.insert(r.row.log.clone(), d);
        }
        rows.push(r.row);
        events.extend(r.events);
        details.extend(r.details);
        traces.extend(r.traces);
    }
    rows.sort_by(|a, b| a.log.cmp(&b.log));
    let driven_s: Vec<Option<f64>> = rows.iter().map(|r| driven.get(&r.log).copied()).collect();
    let elapsed = started.elapsed().as_secs_f64();
    let mut stats = RunStats {
        elapsed_s: elapsed,
        n_scanned,
        jobs: pool.current_num_threads(),
        phases,
        write_s: 0.0,
    };
    let tables = Tables {
        events: &events,
        details: &details,
        rows: &rows,
        driven_s: &driven_s,
        traces: &traces,
    };
    let out = OutDir::parse(&args.out)?;
    // A remote --out is written to a temporary folder, then uploaded.
    let mut tmp = None;
    let dir = match &out {
        OutDir::Local(d) => d.clone(),
        OutDir::Remote(_) => tmp.insert(TempDir::new("scan-out")?).path().to_path_buf(),
    };
    // The write time is measured on the tables, so summary.json gives the time of every file
    // but itself.
    let clock = Instant::now();
    write_tables(&dir, &tables)?;
    stats.write_s = clock.elapsed().as_secs_f64();
    log::info!(
        "time per phase (s, summed over the logs): decode {:.3}, conditioning {:.3}, road frame {:.3}, pairs {:.3}, events {:.3}; writing {:.3}; wall {:.3}",
        phases.decode,
        phases.condition,
        phases.road_frame,
        phases.pairs,
        phases.events,
        stats.write_s,
        elapsed
    );
    write_summary(&dir, &tables, &choice, &settings, &fault, &stats)?;
    if tmp.is_some() {
        out.upload_dir(&dir)?;
    }
    print!("{}", render_table(&events, &rows, 20));
    warn_failed(&rows);
    ctx.note(format!("reports in {}", out.display()));
    Ok(Outcome {
        findings: !events.is_empty(),
        input_errors: rows.iter().any(|r| r.status == "error"),
    })
}

/// Names, on the console, the logs that could not be scanned and why (the first 20; all of
/// them are in logs.csv).
pub(super) fn warn_failed(rows: &[LogRow]) {
    const SHOWN: usize = 20;
    let failed: Vec<&LogRow> = rows.iter().filter(|r| r.status == "error").collect();
    for r in failed.iter().take(SHOWN) {
        log::warn!("{}: not scanned: {}", r.log, r.error);
    }
    if failed.len() > SHOWN {
        log::warn!(
            "... and {} more logs not scanned (logs.csv lists every one with its error)",
            failed.len() - SHOWN
        );
    }
}

/// How the run went, for the summary.
pub(super) struct RunStats {
    pub(super) elapsed_s: f64,
    pub(super) n_scanned: usize,
    pub(super) jobs: usize,
    /// Time per phase, summed over the logs.
    pub(super) phases: Phases,
    /// Writing the tables (s).
    pub(super) write_s: f64,
}

/// What the scan writes.
struct Tables<'a> {
    events: &'a [LogEvent],
    details: &'a [EventDetail],
    rows: &'a [LogRow],
    driven_s: &'a [Option<f64>],
    traces: &'a [EventTrace],
}

fn write_tables(out: &Path, tables: &Tables) -> anyhow::Result<()> {
    let (events, rows) = (tables.events, tables.rows);
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create --out {}", out.display()))?;
    let ev = events_frame_detailed(events, Some(tables.details))?;
    write_csv_df(&ev, &out.join("events.csv"))
        .with_context(|| format!("writing {}", out.join("events.csv").display()))?;
    write_parquet_df(&ev, &out.join("events.parquet"))
        .with_context(|| format!("writing {}", out.join("events.parquet").display()))?;
    let logs = logs_frame_detailed(rows, Some(tables.driven_s))?;
    write_csv_df(&logs, &out.join("logs.csv"))
        .with_context(|| format!("writing {}", out.join("logs.csv").display()))?;
    write_parquet_df(&logs, &out.join("logs.parquet"))
        .with_context(|| format!("writing {}", out.join("logs.parquet").display()))?;
    write_parquet_df(&traces_frame(tables.traces)?, &out.join("traces.parquet"))
        .with_context(|| format!("writing {}", out.join("traces.parquet").display()))?;
    Ok(())
}

fn write_summary(
    out: &Path,
    tables: &Tables,
    choice: &ScorerChoice,
    settings: &ScanSettings,
    fault: &FaultConfig,
    stats: &RunStats,
) -> anyhow::Result<()> {
    let totals = Totals::of_structs(tables.events, tables.rows, tables.driven_s);
    let summary = summary_json(&totals, choice, settings, fault, stats);
    std::fs::write(
        out.join("summary.json"),
        serde_json::to_string_pretty(&summary)?,
    )
    .with_context(|| format!("writing {}", out.join("summary.json").display()))?;
    Ok(())
}

/// The counts `summary.json` gives, from the scan's records or (sharded scans) its tables.
#[derive(Clone, Debug, Default, PartialEq)]
pub(super) struct Totals {
    pub(super) files: usize,
    pub(super) ok: usize,
    pub(super) error: usize,
    pub(super) skipped: usize,
    pub(super) alerts: usize,
    pub(super) collisions: usize,
    pub(super) collisions_where_the_log_ends: usize,
    pub(super) contacts: usize,
    pub(super) artefacts: usize,
    pub(super) ends_close: usize,
    pub(super) alerted_1s: usize,
    pub(super) alerted_3s: usize,
    pub(super) duration_s: f64,
    pub(super) distance_km: f64,
    pub(super) driven_s: f64,
}

impl Totals {
    fn of_structs(events: &[LogEvent], rows: &[LogRow], driven_s: &[Option<f64>]) -> Totals {
        use mlcp_scan::EventKind;
        let count = |s: &str| rows.iter().filter(|r| r.status == s).count();
        let of_kind = |k: EventKind| events.iter().filter(move |e| e.event.kind == k);
        let collisions: Vec<&LogEvent> = of_kind(EventKind::Collision).collect();
        let alerted = |lead: f64| {
            collisions
                .iter()
                .filter(|e| e.event.lead_time_s.is_some_and(|l| l >= lead))
                .count()
        };
        Totals {
            files: rows.len(),
            ok: count("ok"),
            error: count("error"),
            skipped: count("skipped"),
            alerts: of_kind(EventKind::Alert).count(),
            collisions: collisions.len(),
            collisions_where_the_log_ends: collisions
                .iter()
                .filter(|e| e.event.fault.evidence.contains(ENDS_AT_CONTACT))
                .count(),
            contacts: of_kind(EventKind::Contact).count(),
            artefacts: of_kind(EventKind::Artefact).count(),
            ends_close: of_kind(EventKind::EndsClose).count(),
            alerted_1s: alerted(1.0),
            alerted_3s: alerted(3.0),
            duration_s: rows.iter().filter_map(|r| r.duration_s).sum(),
            distance_km: rows.iter().filter_map(|r| r.distance_km).sum(),
            driven_s: driven_s.iter().flatten().sum(),
        }
    }
}

/// How the evidence of a collision at the end of its log says so.
pub(super) const ENDS_AT_CONTACT: &str = "\"ends_at_contact\":true";

/// `summary.json`: the totals, the model and the settings, the timing.
pub(super) fn summary_json(
    t: &Totals,
    choice: &ScorerChoice,
    settings: &ScanSettings,
    fault: &FaultConfig,
    stats: &RunStats,
) -> serde_json::Value {
    let timing = choice.scorer.timing();
    serde_json::json!({
        "schema_version": mlcp_scan::report::SCHEMA_VERSION,
        "logs": { "files": t.files, "ok": t.ok, "error": t.error, "skipped": t.skipped },
        "events": {
            "alerts": t.alerts,
            "collisions": t.collisions,
            "collisions_where_the_log_ends": t.collisions_where_the_log_ends,
            "contacts": t.contacts,
            "track_artefacts": t.artefacts,
            "ends_close": t.ends_close,
            "collisions_alerted_1s_ahead": t.alerted_1s,
            "collisions_alerted_3s_ahead": t.alerted_3s,
        },
        "duration_h": t.duration_s / 3600.0,
        "distance_km": t.distance_km,
        "driven_h": t.driven_s / 3600.0,
        "scorer": choice.scorer.name(),
        "model_path": choice.model.as_ref().map(|(label, _)| label),
        "model_sha256": choice.model.as_ref().map(|(_, sha)| sha),
        "model_card": choice.card,
        "threshold": settings.threshold.unwrap_or_else(|| choice.scorer.threshold()),
        "window": timing,
        "settings": settings,
        "ego_geometry": settings.conditioning.ego,
        "fault_config": fault,
        "timing": {
            "elapsed_s": stats.elapsed_s,
            "logs_per_s": if stats.elapsed_s > 0.0 { stats.n_scanned as f64 / stats.elapsed_s } else { 0.0 },
            "jobs": stats.jobs,
            "phases_s": stats.phases,
            "write_s": stats.write_s,
            "bytes_fetched_from_storage": mlcp_storage::remote::BYTES_FETCHED.load(std::sync::atomic::Ordering::Relaxed),
        },
    })
}

/// A `logs.csv` row for an input that was not scanned.
pub(super) fn blank_row(log: &str, status: &str, error: String) -> LogRow {
    LogRow {
        log: log.to_string(),
        format: String::new(),
        status: status.into(),
        error,
        duration_s: None,
        distance_km: None,
        n_actors: None,
        n_alerts: 0,
        n_collisions: 0,
        n_contacts: 0,
        n_gaps: None,
        start_time_ns: None,
    }
}

/// The inputs with what each is (objects are classified in parallel, from their first bytes).
pub(super) fn classified(inputs: Vec<Input>) -> Vec<(Input, Kind)> {
    inputs
        .into_par_iter()
        .map(|i| {
            let k = i.classify();
            (i, k)
        })
        .collect()
}
