//! The insurer's risk report over scan results (`mlcp-audit report`): exposure, event rates per
//! distance and time with exact Poisson (Garwood) 95 % confidence intervals, rate ratios against
//! a baseline, severity, fault shares by rule, the worst events — per fleet and per group — as
//! plain data ([`Report`], serialised as `report.json`), plots (PNG and SVG), a self-contained
//! HTML page and a Markdown page.
//!
//! ```text
//!  scan dirs ──load──► ScanSet ──metrics──► Report ──► report.json
//!  (logs.csv, events.parquet,               │  plots ──► plots/*.png, *.svg
//!   summary.json, traces.parquet)           └──────► report.html (images inlined), report.md
//! ```
//!
//! # Definitions
//! - **Exposure**: hours = time covered by the ego's samples (gaps > 1 s left out; the scan's
//!   `driven_s`, else `duration_s`), distance = the scan's `distance_km` (ego path length, jitter
//!   and gaps not counted, see [`mlcp_scan::exposure`]), logs read / failed / skipped, actors
//!   met = Σ (actors in the log − 1) over the logs read.
//! - **Rates**: alerts per 1,000 km (or mi) and per hour; collisions and *at-fault* collisions
//!   (the ego at fault) per million km (or mi); each with the central 95 % Garwood interval of
//!   the count divided by the exposure. With zero events the value is 0 and the upper end, 3.689
//!   events / exposure, is the one-sided 97.5 % upper bound (the central interval's end; the
//!   one-sided 95 % bound would be 2.996); with zero exposure a rate is undefined (`null`).
//! - **Rate ratio**: a rate divided by the user's known baseline rate (`--baseline`, collisions
//!   per million of the chosen unit); the interval is the rate's interval divided by it (the
//!   baseline is taken as exact).
//! - **Severity**: lead time of alerted collisions; closing speed at collision; smallest gap and
//!   time-to-collision of the alerts that were not followed by a collision (near misses).
//! - **Worst events**: collisions first (fastest closing speed first), then alerts (smallest TTC,
//!   then highest score).

pub mod annotate;
pub mod escape;
pub mod group;
pub mod html;
pub mod load;
pub mod markdown;
pub mod metrics;
pub mod output;
pub mod plots;
pub mod severity;
pub mod sql;
pub mod stats;
pub mod trace_plot;
pub mod traces;

pub use metrics::{build, Report, ReportOptions, Units};

use std::path::PathBuf;
use thiserror::Error;

/// Why a report cannot be made.
#[derive(Debug, Error)]
pub enum ReportError {
    #[error(
        "{dir} is not a scan output folder: {missing} (run `mlcp-audit scan --out DIR` first)"
    )]
    NotAScan { dir: PathBuf, missing: String },
    #[error("{path}: {message}")]
    Io { path: PathBuf, message: String },
    #[error("{path}: not a readable table: {message}")]
    Table { path: PathBuf, message: String },
    #[error("{path}: column `{column}`: {message}")]
    Column {
        path: PathBuf,
        column: String,
        message: String,
    },
    #[error("--meta {path}: {message}")]
    Meta { path: PathBuf, message: String },
    #[error("--group-by {field}: {message}")]
    GroupBy { field: String, message: String },
    #[error("--{flag} {value}: {requirement}")]
    BadOption {
        flag: &'static str,
        value: String,
        requirement: &'static str,
    },
    #[error("plot {path}: {message}")]
    Plot { path: PathBuf, message: String },
}
