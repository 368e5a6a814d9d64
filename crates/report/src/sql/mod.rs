//! SQL over scan outputs with Polars SQL: the tables `events` and `logs` of one or more scan
//! folders (stacked, each row tagged with its folder in column `scan`) and, loaded only when a
//! query names it, `frames` (the canonical frames of every log the scans read, tagged with `log`).

mod load;
mod render;

pub use load::{load_frames, ScanTables};
pub use render::{to_json_rows, write_csv};

use polars::prelude::*;
use polars::sql::{extract_table_identifiers, SQLContext};
use std::path::PathBuf;
use thiserror::Error;

/// The tables a query can name.
pub const TABLES: [&str; 3] = ["events", "logs", "frames"];

/// Why a query could not be answered.
#[derive(Debug, Error)]
pub enum SqlError {
    #[error("{dir}: not a scan output folder ({what}); write one with `mlcp-audit scan LOGS --out {dir}`")]
    NotAScan { dir: PathBuf, what: String },
    #[error("{path}: cannot read: {msg}")]
    Read { path: PathBuf, msg: String },
    #[error("the scan folders do not fit together: {0}")]
    Mismatch(String),
    #[error("not a valid SQL statement: {msg}\n{available}")]
    Parse { msg: String, available: String },
    #[error("the query failed: {msg}\n{available}")]
    Query { msg: String, available: String },
    #[error("no logs to load `frames` from: {0}")]
    NoFrames(String),
}

/// The column names and types of the tables, for error messages and `--schema`.
pub fn describe(tables: &ScanTables) -> String {
    let cols = |df: &DataFrame| {
        df.schema()
            .iter()
            .map(|(n, t)| format!("{n} ({t})"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let frame_cols = mlcp_frame::schema::COLUMNS.join(", ");
    format!(
        "available tables:\n  events ({} rows): {}\n  logs ({} rows): {}\n  frames (loaded on use from the {} readable logs): log, {}",
        tables.events.height(),
        cols(&tables.events),
        tables.logs.height(),
        cols(&tables.logs),
        tables.readable_logs().len(),
        frame_cols
    )
}

/// Whether the statement reads the `frames` table (then it has to be loaded).
pub fn names_frames(query: &str) -> Result<bool, SqlError> {
    let ids = extract_table_identifiers(query, false, true).map_err(|e| SqlError::Parse {
        msg: e.to_string(),
        available: String::new(),
    })?;
    Ok(ids.iter().any(|t| t.eq_ignore_ascii_case("frames")))
}

/// Runs one SQL statement over the tables; `frames` is the frames table when the caller loaded
/// it (see [`names_frames`], [`load_frames`]).
pub fn run(
    tables: &ScanTables,
    frames: Option<DataFrame>,
    query: &str,
) -> Result<DataFrame, SqlError> {
    let available = || describe(tables);
    if query.trim().is_empty() {
        return Err(SqlError::Parse {
            msg: "the statement is empty".into(),
            available: available(),
        });
    }
    // Parse errors are reported as such, before anything runs.
    extract_table_identifiers(query, false, true).map_err(|e| SqlError::Parse {
        msg: clean(&e),
        available: available(),
    })?;
    let mut ctx = SQLContext::new();
    ctx.register("events", tables.events.clone().lazy());
    ctx.register("logs", tables.logs.clone().lazy());
    if let Some(f) = frames {
        ctx.register("frames", f.lazy());
    }
    ctx.execute(query)
        .and_then(|lf| lf.collect())
        .map_err(|e| SqlError::Query {
            msg: clean(&e),
            available: available(),
        })
}

/// A Polars error as one readable message (without the backtrace hint Polars appends).
fn clean(e: &PolarsError) -> String {
    let s = e.to_string();
    s.lines()
        .filter(|l| !l.contains("POLARS_BACKTRACE") && !l.trim().is_empty())
        .collect::<Vec<_>>()
        .join("\n")
}

#[cfg(test)]
mod tests;
