//! `mlcp-audit scan --shard I/N`: one shard's inputs scanned into a partitioned, resumable
//! output under `--out` (a folder or a prefix in storage):
//!
//! ```text
//! staging/part-IIII-of-NNNN/<hash>.stage    each input's events, logs and traces tables
//! manifest/part-IIII-of-NNNN.jsonl                                 one line per input
//! events/part-IIII-of-NNNN.parquet, logs/…, traces/…, summary/….json
//! ```
//!
//! Each input's results are written to its own staging file (three Parquet tables behind a small
//! header, [`pack`]; written whole: a synced temporary file renamed, or one PUT) and only then is
//! its manifest line appended and synced, so a killed
//! run loses at most the inputs in flight. At the end the shard's part files are assembled from
//! the staging files of every input of the shard (those scanned now and those a rerun skipped),
//! each exactly once, and the manifest is rewritten with one line per input.

use super::scan::{
    blank_row, choose_scorer, classified, scan_config, scan_file, settings, summary_json, Phases,
    RunStats, ScanArgs, Totals, ENDS_AT_CONTACT, WORKER_STACK_BYTES,
};
use super::{Ctx, Outcome};
use anyhow::Context;
use mlcp_ingest::ReadOptions;
use mlcp_scan::config::PolicyConfig;
use mlcp_scan::report::{events_frame_detailed, logs_frame_detailed, traces_frame};
use mlcp_storage::input::{list_inputs, Input, Kind};
use mlcp_storage::manifest::{latest, Entry, Journal};
use mlcp_storage::out::{parquet_bytes, parquet_frame, staging_parquet_bytes, OutDir};
use mlcp_storage::shard::Shard;
use polars::prelude::*;
use rayon::prelude::*;
use std::collections::HashSet;
use std::sync::Mutex;
use std::time::{Instant, SystemTime, UNIX_EPOCH};

/// The three tables a scan writes per input, in staging files and part files alike.
const TABLES: [&str; 3] = ["events", "logs", "traces"];

/// The staging file of an input: named by the xxh3-64 of its location.
fn staging_name(part: &str, location: &str) -> String {
    let h = xxhash_rust::xxh3::xxh3_64(location.as_bytes());
    format!("staging/{part}/{h:016x}.stage")
}

/// First bytes of a staging file.
const STAGE_MAGIC: &[u8; 8] = b"MLCPSTG1";

/// The three tables of one input in one file: the magic, three little-endian u64 lengths, then
/// the tables as Parquet.
fn pack(frames: &[DataFrame; 3]) -> anyhow::Result<Vec<u8>> {
    let blobs: Vec<Vec<u8>> = frames
        .iter()
        .map(staging_parquet_bytes)
        .collect::<PolarsResult<_>>()?;
    let mut out = Vec::with_capacity(32 + blobs.iter().map(Vec::len).sum::<usize>());
    out.extend_from_slice(STAGE_MAGIC);
    for b in &blobs {
        out.extend_from_slice(&(b.len() as u64).to_le_bytes());
    }
    for b in blobs {
        out.extend_from_slice(&b);
    }
    Ok(out)
}

/// The tables of a staging file ([`pack`]).
fn unpack(data: &[u8]) -> anyhow::Result<Vec<DataFrame>> {
    anyhow::ensure!(
        data.len() >= 32 && data.starts_with(STAGE_MAGIC),
        "not a staging file (it must start with {:?})",
        std::str::from_utf8(STAGE_MAGIC).unwrap_or_default()
    );
    let mut at = 32usize;
    let mut out = Vec::with_capacity(3);
    for i in 0..3 {
        let len = u64::from_le_bytes(data[8 + 8 * i..16 + 8 * i].try_into()?) as usize;
        let blob = at
            .checked_add(len)
            .and_then(|end| data.get(at..end))
            .context("the staging file is cut off")?;
        out.push(parquet_frame(blob.to_vec())?);
        at += len;
    }
    Ok(out)
}

/// What the manifest compares besides the content: the model and the settings.
struct Ids {
    model: String,
    settings: String,
}

fn ids(
    args: &ScanArgs,
    policy: &PolicyConfig,
    model: &Option<(String, String)>,
    scan: &impl serde::Serialize,
    fault: &impl serde::Serialize,
) -> Ids {
    // The union with the TTC rule (`[policy] or_ttc_s`) is another scorer than the model alone,
    // and `--model-only` another than the card's alert policy (which the model's bytes hold).
    let model = match (model, args.ttc, policy.or_ttc_s) {
        (Some((_, sha)), _, Some(t)) => format!("sha256:{sha}|ttc:{t}"),
        (Some((_, sha)), _, None) if args.model_only => format!("sha256:{sha}|model-only"),
        (Some((_, sha)), _, None) => format!("sha256:{sha}"),
        (None, Some(t), _) => format!("ttc:{t}"),
        (None, None, _) => "unknown".into(),
    };
    let mut key = serde_json::json!({
        "settings": scan,
        "fault": fault,
        "threshold": args.threshold,
        "ego": args.ego,
        "ego_topic": args.ego_topic,
        "objects_topic": args.objects_topic,
    });
    // Only when given, so that manifests written without them keep their settings id.
    if let Some(l) = policy.ttc_lateral_s {
        // As text: JSON has no infinity (`inf` is no cap).
        key["ttc_lateral"] = serde_json::json!(l.to_string());
    }
    if let Some(a) = policy.ttc_accel {
        key["ttc_accel"] = serde_json::json!(a);
    }
    let settings = format!(
        "xxh3:{:016x}",
        xxhash_rust::xxh3::xxh3_64(key.to_string().as_bytes())
    );
    Ids { model, settings }
}

pub fn run(ctx: &Ctx, args: &ScanArgs, shard: Shard) -> anyhow::Result<Outcome> {
    let started = Instant::now();
    let fault = match &args.fault_config {
        Some(p) => mlcp_fault::FaultConfig::load(p)?,
        None => mlcp_fault::FaultConfig::default(),
    };
    let config = scan_config(args)?;
    let settings = settings(args, &config, &fault)?;
    let choice = choose_scorer(args, &config.policy)?;
    let ids = ids(args, &config.policy, &choice.model, &settings, &fault);
    let out = OutDir::parse(&args.out)?;
    let part = shard.part_name();
    let mut seen = HashSet::new();
    let inputs: Vec<Input> = list_inputs(&args.paths)?
        .into_iter()
        .filter(|i| shard.takes(&i.name) && seen.insert(i.name.clone()))
        .collect();
    let (journal, old) = Journal::open(&out, &format!("manifest/{part}.jsonl"))?;
    let last = latest(&old);
    let staged: HashSet<String> = out.list(&format!("staging/{part}"))?.into_iter().collect();
    let is_staged = |loc: &str| staged.contains(&staging_name(&part, loc));
    let mut pool = rayon::ThreadPoolBuilder::new().stack_size(WORKER_STACK_BYTES);
    if let Some(j) = args.jobs {
        anyhow::ensure!(j > 0, "--jobs must be at least 1");
        pool = pool.num_threads(j);
    }
    let pool = pool.build().context("cannot start the worker threads")?;
    // Content ids (hashes of local files, ETags of objects) decide what a rerun skips.
    let cids: Vec<Result<String, String>> =
        pool.install(|| inputs.par_iter().map(Input::content_id).collect());
    let mut kept: Vec<Entry> = Vec::new();
    let mut todo: Vec<(Input, String)> = Vec::new();
    for (input, cid) in inputs.iter().zip(cids) {
        let cid = cid.unwrap_or_else(|e| format!("unreadable: {e}"));
        match last.get(&input.name) {
            Some(e) if e.done_with(&cid, &ids.model, &ids.settings) && is_staged(&input.name) => {
                kept.push(e.clone())
            }
            _ => todo.push((input.clone(), cid)),
        }
    }
    println!(
        "shard {shard}: {} inputs; {} already done with the same content, model and settings (skipped); {} to scan",
        inputs.len(),
        kept.len(),
        todo.len()
    );
    let opts = ReadOptions {
        ego_topic: args.ego_topic.clone(),
        objects_topic: args.objects_topic.clone(),
        ego_id: args.ego,
    };
    let settings = mlcp_scan::ScanSettings {
        parallel_pairs: todo.len() < pool.current_num_threads(),
        ..settings
    };
    let journal = Mutex::new(journal);
    let phases = Mutex::new(Phases::default());
    let pb = ctx.progress(todo.len() as u64, "scanning");
    let job = Job {
        phases: &phases,
        out: &out,
        part: &part,
        ids: &ids,
        opts: &opts,
        scorer: choice.scorer.as_ref(),
        settings: &settings,
        fault: &fault,
        journal: &journal,
    };
    // On the worker pool (large stacks): Polars' readers are stack-hungry.
    let todo = pool.install(|| classified_todo(todo));
    let done: Vec<Entry> = pool.install(|| {
        todo.par_iter()
            .map(|(input, kind, cid)| {
                let e = job.one(input, kind, cid);
                pb.inc(1);
                e
            })
            .collect::<anyhow::Result<_>>()
    })?;
    pb.finish_and_clear();
    let n_scanned = done.len();
    let mut entries: Vec<Entry> = kept.into_iter().chain(done).collect();
    let order: std::collections::HashMap<&str, usize> = inputs
        .iter()
        .enumerate()
        .map(|(i, x)| (x.name.as_str(), i))
        .collect();
    entries.sort_by_key(|e| {
        order
            .get(e.location.as_str())
            .copied()
            .unwrap_or(usize::MAX)
    });
    let clock = Instant::now();
    let tables = pool.install(|| assemble(&out, &part, &entries))?;
    let stats = RunStats {
        elapsed_s: started.elapsed().as_secs_f64(),
        n_scanned,
        jobs: pool.current_num_threads(),
        phases: phases.into_inner().unwrap_or_else(|p| p.into_inner()),
        write_s: clock.elapsed().as_secs_f64(),
    };
    let totals = totals_of(&tables)?;
    let mut summary = summary_json(&totals, &choice, &settings, &fault, &stats);
    summary["shard"] = serde_json::json!({ "index": shard.index, "count": shard.count, "skipped_as_done": inputs.len() - n_scanned });
    out.put(
        &format!("summary/{part}.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    journal
        .into_inner()
        .unwrap_or_else(|p| p.into_inner())
        .rewrite(&entries)?;
    println!(
        "shard {shard}: {} logs ok, {} errors, {} skipped (not logs); {} alerts, {} collisions, {} contacts",
        totals.ok, totals.error, totals.skipped, totals.alerts, totals.collisions, totals.contacts
    );
    ctx.note(format!("partitioned outputs in {}", out.display()));
    Ok(Outcome {
        findings: totals.alerts + totals.collisions + totals.contacts > 0,
        input_errors: totals.error > 0,
    })
}

/// The inputs to scan with what each is (objects classified in parallel).
fn classified_todo(todo: Vec<(Input, String)>) -> Vec<(Input, Kind, String)> {
    let (inputs, cids): (Vec<Input>, Vec<String>) = todo.into_iter().unzip();
    classified(inputs)
        .into_iter()
        .zip(cids)
        .map(|((i, k), c)| (i, k, c))
        .collect()
}

/// What every input's scan shares.
struct Job<'a> {
    out: &'a OutDir,
    part: &'a str,
    ids: &'a Ids,
    opts: &'a ReadOptions,
    scorer: &'a dyn mlcp_scan::WindowScorer,
    settings: &'a mlcp_scan::ScanSettings,
    fault: &'a mlcp_fault::FaultConfig,
    journal: &'a Mutex<Journal>,
    /// Time per phase, added up over the logs this run scans.
    phases: &'a Mutex<Phases>,
}

impl Job<'_> {
    /// Scans one input, stages its three tables, then appends its manifest line.
    fn one(&self, input: &Input, kind: &Kind, cid: &str) -> anyhow::Result<Entry> {
        let t0 = Instant::now();
        let started_unix_s = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0.0, |d| d.as_secs_f64());
        let (frames, status, error) = match kind {
            Kind::Log(_) => {
                let r = scan_file(input, self.opts, self.scorer, self.settings, self.fault);
                self.phases
                    .lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .add(&r.phases);
                let status = r.row.status.clone();
                super::scan::warn_failed(std::slice::from_ref(&r.row));
                let error = (!r.row.error.is_empty()).then(|| r.row.error.clone());
                let frames = [
                    events_frame_detailed(&r.events, Some(&r.details))?,
                    logs_frame_detailed(std::slice::from_ref(&r.row), Some(&[r.driven_s]))?,
                    traces_frame(&r.traces)?,
                ];
                (frames, status, error)
            }
            Kind::Skipped(why) | Kind::Error(why) => {
                let status = if matches!(kind, Kind::Skipped(_)) {
                    "skipped"
                } else {
                    "error"
                };
                let row = blank_row(&input.name, status, why.clone());
                let frames = [
                    events_frame_detailed(&[], Some(&[]))?,
                    logs_frame_detailed(&[row], Some(&[None]))?,
                    traces_frame(&[])?,
                ];
                (frames, status.to_string(), Some(why.clone()))
            }
        };
        self.out
            .put(&staging_name(self.part, &input.name), &pack(&frames)?)?;
        let entry = Entry {
            location: input.name.clone(),
            size: input.size,
            content_id: cid.to_string(),
            model_id: self.ids.model.clone(),
            settings_id: self.ids.settings.clone(),
            status,
            error,
            started_unix_s,
            elapsed_s: t0.elapsed().as_secs_f64(),
        };
        self.journal
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .append(&entry)?;
        Ok(entry)
    }
}

/// The shard's events, logs and traces, each stacked from the staging files of `entries` (in
/// their order) and written as the shard's part files.
fn assemble(out: &OutDir, part: &str, entries: &[Entry]) -> anyhow::Result<[DataFrame; 3]> {
    let read = |e: &Entry| -> anyhow::Result<Vec<DataFrame>> {
        let rel = staging_name(part, &e.location);
        let bytes = out
            .get(&rel)?
            .with_context(|| format!("{} is missing: rerun the shard", out.shown(&rel)))?;
        unpack(&bytes).with_context(|| format!("reading {}", out.shown(&rel)))
    };
    let staged: Vec<Vec<DataFrame>> = entries
        .par_iter()
        .map(read)
        .collect::<anyhow::Result<_>>()?;
    let empty = [
        events_frame_detailed(&[], Some(&[]))?,
        logs_frame_detailed(&[], Some(&[]))?,
        traces_frame(&[])?,
    ];
    let mut tables = empty;
    for per_input in staged {
        for (acc, df) in tables.iter_mut().zip(per_input) {
            anyhow::Context::with_context(acc.vstack_mut(&df), || {
                format!(
                    "staging files of {part} disagree in their columns: remove {} and rerun",
                    out.shown("staging")
                )
            })?;
        }
    }
    for (t, df) in TABLES.iter().zip(tables.iter_mut()) {
        df.align_chunks_par();
        out.put(&format!("{t}/{part}.parquet"), &parquet_bytes(df)?)?;
    }
    Ok(tables)
}

/// `summary.json`'s counts from the shard's tables.
fn totals_of(tables: &[DataFrame; 3]) -> anyhow::Result<Totals> {
    let [events, logs, _] = tables;
    let strs = |df: &DataFrame, c: &str| -> anyhow::Result<Vec<String>> {
        Ok(df
            .column(c)?
            .str()?
            .iter()
            .map(|v| v.unwrap_or_default().to_string())
            .collect())
    };
    let f64s = |df: &DataFrame, c: &str| -> anyhow::Result<Vec<Option<f64>>> {
        Ok(df
            .column(c)?
            .cast(&DataType::Float64)?
            .f64()?
            .iter()
            .collect())
    };
    let status = strs(logs, "status")?;
    let kind = strs(events, "kind")?;
    let evidence = strs(events, "evidence")?;
    let lead = f64s(events, "lead_time_s")?;
    let count = |v: &[String], s: &str| v.iter().filter(|x| *x == s).count();
    let collision = |i: usize| kind[i] == "collision";
    let alerted = |l: f64| {
        (0..kind.len())
            .filter(|&i| collision(i) && lead[i].is_some_and(|x| x >= l))
            .count()
    };
    let sum = |c: &str| -> anyhow::Result<f64> { Ok(f64s(logs, c)?.into_iter().flatten().sum()) };
    Ok(Totals {
        files: logs.height(),
        ok: count(&status, "ok"),
        error: count(&status, "error"),
        skipped: count(&status, "skipped"),
        alerts: count(&kind, "alert"),
        collisions: count(&kind, "collision"),
        collisions_where_the_log_ends: (0..kind.len())
            .filter(|&i| collision(i) && evidence[i].contains(ENDS_AT_CONTACT))
            .count(),
        contacts: count(&kind, "contact"),
        artefacts: count(&kind, "artefact"),
        ends_close: count(&kind, "ends_close"),
        alerted_1s: alerted(1.0),
        alerted_3s: alerted(3.0),
        duration_s: sum("duration_s")?,
        distance_km: sum("distance_km")?,
        driven_s: sum("driven_s")?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn staging_files_round_trip_and_reject_damage() {
        let frames = [
            df!("log" => ["a"], "event" => [1u64]).unwrap(),
            df!("log" => ["a"], "status" => ["ok"]).unwrap(),
            df!("log" => Vec::<String>::new()).unwrap(),
        ];
        let packed = pack(&frames).unwrap();
        let back = unpack(&packed).unwrap();
        for (a, b) in frames.iter().zip(&back) {
            assert!(a.equals(b));
        }
        assert!(unpack(&packed[..packed.len() - 10]).is_err());
        assert!(unpack(b"not a staging file at all, no........").is_err());
    }

    #[test]
    fn staging_names_differ_by_location() {
        let a = staging_name("part-0000-of-0002", "s3://b/x.mcap");
        assert!(a.starts_with("staging/part-0000-of-0002/") && a.ends_with(".stage"));
        assert_ne!(a, staging_name("part-0000-of-0002", "s3://b/y.mcap"));
    }
}
