//! Why a table is not a valid canonical trajectory frame.

use thiserror::Error;

/// A violation of the canonical frame's contract, with the values that explain it.
#[derive(Debug, Error)]
pub enum FrameError {
    #[error("the frame has no rows")]
    Empty,
    #[error("missing column `{name}` (the canonical columns are t, actor_id, role, x, y, yaw, vx, vy, ax, ay, length, width)")]
    MissingColumn { name: String },
    #[error("column `{column}` has type {found}, expected {expected}")]
    WrongType {
        column: String,
        expected: &'static str,
        found: String,
    },
    #[error("column `{column}` has {count} empty (null) cell(s), first at row {row}")]
    Null {
        column: String,
        row: usize,
        count: usize,
    },
    #[error("column `{column}` has a non-finite value ({value}) at t = {t} for actor {actor_id}")]
    NonFinite {
        column: String,
        value: f64,
        actor_id: u64,
        t: f64,
    },
    #[error("actor {actor_id}: column `{column}` must be positive, found {value} at t = {t}")]
    NonPositive {
        column: String,
        value: f64,
        actor_id: u64,
        t: f64,
    },
    #[error("row {row}: role `{value}` is neither `ego` nor `other`")]
    BadRole { row: usize, value: String },
    #[error("row {row}: class `{value}` is not one of car, truck, bus, motorcycle, bicycle, pedestrian, unknown")]
    BadClass { row: usize, value: String },
    #[error(
        "actor {actor_id}: time is not strictly increasing at t = {t} (previous sample at {prev})"
    )]
    Unsorted { actor_id: u64, t: f64, prev: f64 },
    #[error(
        "actor {actor_id} has two different samples at t = {t} (column `{column}`: {a} vs {b})"
    )]
    ConflictingDuplicate {
        actor_id: u64,
        t: f64,
        column: String,
        a: f64,
        b: f64,
    },
    #[error("actor {actor_id} changes role within the log (at t = {t})")]
    RoleChange { actor_id: u64, t: f64 },
    #[error("{count} actors have role `ego` ({ids}); a log has at most one ego")]
    SeveralEgos { count: usize, ids: String },
    #[error("actor {actor_id}: {what}")]
    Implausible { actor_id: u64, what: String },
    #[error("polars: {0}")]
    Polars(#[from] polars::error::PolarsError),
}
