//! `mlcp-audit sql`: one SQL statement (Polars SQL) over the `events`, `logs` and `frames`
//! tables of one or more scan folders, printed as a table, CSV or JSON, or written to a file.

use super::{Ctx, Outcome};
use anyhow::Context;
use mlcp_frame::io::write_parquet_df;
use mlcp_report::sql::{
    describe, load_frames, names_frames, run as run_statement, to_json_rows, write_csv, ScanTables,
};
use mlcp_storage::scan_dir::{localize, LocalScan};
use std::io::Write;
use std::path::PathBuf;

/// Arguments of `mlcp-audit sql`.
///
/// Tables: `events` (the scans' events.parquet: log, event, ego_id, other_id, kind, start_t,
/// end_t, peak_score, …, lead_time_s, at_fault, at_fault_id, rule, evidence), `logs` (logs.csv:
/// log, format, status, error, duration_s, distance_km, n_actors, n_alerts, n_collisions), each
/// with a `scan` column naming its folder, and `frames` (t, actor_id, role, x, y, … of every log
/// the scans read, with `log`; read from the logs again only when the statement names it).
///
/// Examples:
///   mlcp-audit sql "SELECT log, collision_t, at_fault, at_fault_id, rule FROM events WHERE kind = 'collision'"
///   mlcp-audit sql "SELECT log, lead_time_s FROM events WHERE kind = 'alert' AND lead_time_s < 1" --format csv
///   mlcp-audit sql "SELECT log, n_alerts / (duration_s / 3600) AS alerts_per_hour FROM logs WHERE status = 'ok' ORDER BY alerts_per_hour DESC LIMIT 10"
#[derive(Debug, clap::Args)]
#[command(verbatim_doc_comment)]
pub struct SqlArgs {
    /// The SQL statement (one SELECT; Polars SQL dialect).
    #[arg(required_unless_present = "schema")]
    pub query: Option<String>,
    /// Scan outputs (written by `mlcp-audit scan --out LOCATION`): folders or prefixes in
    /// storage, plain or partitioned by `scan --shard`.
    #[arg(long, num_args = 1.., value_name = "LOCATION", default_value = "reports/scan")]
    pub over: Vec<String>,
    /// How to print the result.
    #[arg(long, value_enum, default_value_t = SqlFormat::Table)]
    pub format: SqlFormat,
    /// Write the result to this file instead (.csv, .json or .parquet).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Rows shown by `--format table` (the others are counted; CSV and JSON have all rows).
    #[arg(long, default_value_t = 50)]
    pub max_rows: usize,
    /// Print the tables and their columns and exit.
    #[arg(long)]
    pub schema: bool,
}

/// Output formats of `sql`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SqlFormat {
    Table,
    Csv,
    Json,
}

pub fn run(ctx: &Ctx, args: &SqlArgs) -> anyhow::Result<Outcome> {
    let local: Vec<LocalScan> = args
        .over
        .iter()
        .map(|s| localize(s))
        .collect::<Result<_, _>>()?;
    let dirs: Vec<PathBuf> = local.iter().map(|l| l.dir.clone()).collect();
    let mut tables = ScanTables::load(&dirs)?;
    let names: Vec<(String, String)> = local
        .iter()
        .map(|l| (l.dir.display().to_string(), l.name.clone()))
        .collect();
    tables.rename_scans(&names)?;
    if args.schema {
        println!("{}", describe(&tables));
        return Ok(Outcome::CLEAN);
    }
    let query = args.query.as_deref().unwrap_or_default();
    let frames = if names_frames(query).unwrap_or(false) {
        let n = tables.readable_logs().len();
        ctx.note(format!("loading `frames` from {n} logs"));
        let skipped = |log: &str, why: &str| {
            ctx.bars
                .suspend(|| eprintln!("warning: `frames` leaves out {log}: {why}"));
        };
        Some(load_frames(&tables, &skipped)?)
    } else {
        None
    };
    let df = run_statement(&tables, frames, query)?;
    match &args.output {
        Some(path) => {
            write_file(&df, path)?;
            ctx.note(format!(
                "{} rows written to {}",
                df.height(),
                path.display()
            ));
        }
        None => print(&df, args)?,
    }
    Ok(Outcome::CLEAN)
}

fn write_file(df: &polars::prelude::DataFrame, path: &std::path::Path) -> anyhow::Result<()> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let ctx = || format!("writing {}", path.display());
    match ext.as_str() {
        "csv" => write_csv(df, std::fs::File::create(path).with_context(ctx)?).with_context(ctx),
        "json" => {
            let v = to_json_rows(df)?;
            std::fs::write(path, serde_json::to_string_pretty(&v)? + "\n").with_context(ctx)
        }
        "parquet" | "pq" => write_parquet_df(df, path).with_context(ctx),
        _ => anyhow::bail!(
            "--output {}: unknown extension (use .csv, .json or .parquet)",
            path.display()
        ),
    }
}

fn print(df: &polars::prelude::DataFrame, args: &SqlArgs) -> anyhow::Result<()> {
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    match args.format {
        SqlFormat::Csv => write_csv(df, &mut out)?,
        SqlFormat::Json => {
            let v = to_json_rows(df)?;
            writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
        }
        SqlFormat::Table => {
            set_default_env("POLARS_FMT_MAX_ROWS", &args.max_rows.to_string());
            set_default_env("POLARS_FMT_MAX_COLS", "-1");
            set_default_env("POLARS_FMT_STR_LEN", "60");
            set_default_env("POLARS_TABLE_WIDTH", "200");
            writeln!(out, "{df}")?;
        }
    }
    Ok(())
}

/// Sets a Polars display option unless the user set it (the table printer reads them).
fn set_default_env(key: &str, value: &str) {
    if std::env::var_os(key).is_none() {
        std::env::set_var(key, value);
    }
}
