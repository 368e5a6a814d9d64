//! The canonical trajectory frame: the one language every stage speaks.
//!
//! A [`TrajectoryFrame`] is a Polars `DataFrame` with the columns of [`schema`], validated on
//! construction (types, finite values, strictly increasing time per actor, no duplicate
//! `(t, actor_id)`, one role per actor, at most one ego) and kept sorted by (`actor_id`, `t`) in
//! single contiguous chunks, so that [`TrajectoryFrame::tracks`] hands out zero-copy per-actor
//! slices for the hot loops (features, scanning, collision checks).
//!
//! Readers and the simulator build frames with [`FrameBuilder`], which sorts, merges agreeing
//! duplicates, derives missing heading and accelerations, and reports what it had to fix.

mod builder;
mod error;
pub mod io;
pub mod schema;
pub mod stats;
mod track;

pub use builder::{Columns, FrameBuilder};
pub use error::FrameError;
pub use schema::{RawSample, Role, Sample};
pub use track::ActorTrack;

use polars::prelude::*;

/// A validated canonical trajectory frame (see the module docs).
#[derive(Clone, Debug)]
pub struct TrajectoryFrame {
    df: DataFrame,
    /// Row ranges of each actor, in `actor_id` order.
    spans: Vec<ActorSpan>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct ActorSpan {
    actor_id: u64,
    role: Role,
    start: usize,
    end: usize,
}

impl TrajectoryFrame {
    /// Validates `df` as a canonical frame. Columns beyond the canonical ones are dropped; rows must
    /// already be sorted by (`actor_id`, `t`) — use [`FrameBuilder`] for unsorted input.
    pub fn new(df: DataFrame) -> Result<Self, FrameError> {
        if df.height() == 0 {
            return Err(FrameError::Empty);
        }
        for name in schema::COLUMNS {
            if df.column(name).is_err() {
                return Err(FrameError::MissingColumn { name: name.into() });
            }
        }
        let mut df = df.select(schema::COLUMNS)?;
        df.rechunk_mut();
        check_dtype(&df, schema::ACTOR_ID, &DataType::UInt64, "u64")?;
        check_dtype(&df, schema::ROLE, &DataType::String, "str")?;
        for name in schema::FLOAT_COLUMNS {
            check_dtype(&df, name, &DataType::Float64, "f64")?;
        }
        for name in schema::COLUMNS {
            let col = df.column(name)?;
            let nulls = col.null_count();
            if nulls > 0 {
                let row = (0..col.len())
                    .find(|&i| col.get(i).map(|v| v.is_null()).unwrap_or(false))
                    .unwrap_or(0);
                return Err(FrameError::Null {
                    column: name.into(),
                    row,
                    count: nulls,
                });
            }
        }
        let spans = validate_rows(&df)?;
        Ok(TrajectoryFrame { df, spans })
    }

    /// The underlying Polars frame (canonical columns, sorted by actor then time).
    pub fn df(&self) -> &DataFrame {
        &self.df
    }

    /// Consumes the frame, returning the Polars frame.
    pub fn into_df(self) -> DataFrame {
        self.df
    }

    /// Number of rows (samples over all actors).
    pub fn len(&self) -> usize {
        self.df.height()
    }

    /// Always false: a valid frame has rows.
    pub fn is_empty(&self) -> bool {
        self.df.height() == 0
    }

    /// Actor ids in ascending order.
    pub fn actor_ids(&self) -> Vec<u64> {
        self.spans.iter().map(|s| s.actor_id).collect()
    }

    /// The ego's id, when the log has one.
    pub fn ego_id(&self) -> Option<u64> {
        self.spans
            .iter()
            .find(|s| s.role == Role::Ego)
            .map(|s| s.actor_id)
    }

    /// First and last sample time over all actors.
    pub fn time_range(&self) -> (f64, f64) {
        let t = self.f64_col(schema::T);
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for s in &self.spans {
            lo = lo.min(t[s.start]);
            hi = hi.max(t[s.end - 1]);
        }
        (lo, hi)
    }

    /// Zero-copy per-actor views, in `actor_id` order.
    pub fn tracks(&self) -> Vec<ActorTrack<'_>> {
        let cols: [&[f64]; 10] = schema::FLOAT_COLUMNS.map(|c| self.f64_col(c));
        self.spans
            .iter()
            .map(|s| ActorTrack::from_columns(s.actor_id, s.role, &cols, s.start..s.end))
            .collect()
    }

    /// The track of one actor.
    pub fn track(&self, actor_id: u64) -> Option<ActorTrack<'_>> {
        let s = self.spans.iter().find(|s| s.actor_id == actor_id)?;
        let cols: [&[f64]; 10] = schema::FLOAT_COLUMNS.map(|c| self.f64_col(c));
        Some(ActorTrack::from_columns(
            s.actor_id,
            s.role,
            &cols,
            s.start..s.end,
        ))
    }

    /// The same frame with another actor as the ego (every other actor becomes `other`). Used for
    /// logs without an ego (highD), where each vehicle is the ego in turn.
    pub fn with_ego(&self, ego: u64) -> Result<Self, FrameError> {
        if !self.spans.iter().any(|s| s.actor_id == ego) {
            return Err(FrameError::Implausible {
                actor_id: ego,
                what: "no such actor in the log".into(),
            });
        }
        let ids = self.df.column(schema::ACTOR_ID)?.u64()?;
        let roles: Vec<&str> = ids
            .into_no_null_iter()
            .map(|id| if id == ego { "ego" } else { "other" })
            .collect();
        let mut df = self.df.clone();
        df.with_column(Column::new(schema::ROLE.into(), roles))?;
        TrajectoryFrame::new(df)
    }

    /// Rows with `start <= t <= end` of the actors in `actors` (all when `None`).
    pub fn cut(
        &self,
        start: Option<f64>,
        end: Option<f64>,
        actors: Option<&[u64]>,
    ) -> Result<Self, FrameError> {
        let t = self.f64_col(schema::T);
        let ids = self.df.column(schema::ACTOR_ID)?.u64()?;
        let lo = start.unwrap_or(f64::NEG_INFINITY);
        let hi = end.unwrap_or(f64::INFINITY);
        let mask: BooleanChunked = t
            .iter()
            .zip(ids.into_no_null_iter())
            .map(|(&t, id)| t >= lo && t <= hi && actors.is_none_or(|a| a.contains(&id)))
            .collect();
        let df = self.df.filter(&mask)?;
        TrajectoryFrame::new(df)
    }

    fn f64_col(&self, name: &str) -> &[f64] {
        // Validated on construction: present, f64, no nulls, one chunk.
        self.df
            .column(name)
            .ok()
            .and_then(|c| c.f64().ok())
            .and_then(|ca| ca.cont_slice().ok())
            .unwrap_or(&[])
    }
}

fn check_dtype(
    df: &DataFrame,
    name: &str,
    want: &DataType,
    expected: &'static str,
) -> Result<(), FrameError> {
    let found = df.column(name)?.dtype();
    if found != want {
        return Err(FrameError::WrongType {
            column: name.into(),
            expected,
            found: found.to_string(),
        });
    }
    Ok(())
}

/// Checks finite values, ordering, roles and sizes; returns the per-actor row spans.
fn validate_rows(df: &DataFrame) -> Result<Vec<ActorSpan>, FrameError> {
    let ids: Vec<u64> = df
        .column(schema::ACTOR_ID)?
        .u64()?
        .into_no_null_iter()
        .collect();
    let roles = df.column(schema::ROLE)?.str()?;
    let t = df.column(schema::T)?.f64()?.cont_slice()?.to_vec();
    for name in schema::FLOAT_COLUMNS {
        let col = df.column(name)?.f64()?.cont_slice()?;
        for (i, &v) in col.iter().enumerate() {
            if !v.is_finite() {
                return Err(FrameError::NonFinite {
                    column: name.into(),
                    value: v,
                    actor_id: ids[i],
                    t: t[i],
                });
            }
            if (name == schema::LENGTH || name == schema::WIDTH) && v <= 0.0 {
                return Err(FrameError::NonPositive {
                    column: name.into(),
                    value: v,
                    actor_id: ids[i],
                    t: t[i],
                });
            }
        }
    }
    let mut spans: Vec<ActorSpan> = Vec::new();
    for (i, role_str) in roles.iter().enumerate() {
        let role_str = role_str.unwrap_or("");
        let role = Role::parse(role_str).ok_or_else(|| FrameError::BadRole {
            row: i,
            value: role_str.to_string(),
        })?;
        match spans.last_mut() {
            Some(s) if s.actor_id == ids[i] => {
                if t[i] <= t[i - 1] {
                    return Err(FrameError::Unsorted {
                        actor_id: ids[i],
                        t: t[i],
                        prev: t[i - 1],
                    });
                }
                if s.role != role {
                    return Err(FrameError::RoleChange {
                        actor_id: ids[i],
                        t: t[i],
                    });
                }
                s.end = i + 1;
            }
            Some(s) if s.actor_id > ids[i] => {
                return Err(FrameError::Unsorted {
                    actor_id: ids[i],
                    t: t[i],
                    prev: t[i - 1],
                });
            }
            _ => spans.push(ActorSpan {
                actor_id: ids[i],
                role,
                start: i,
                end: i + 1,
            }),
        }
    }
    let egos: Vec<String> = spans
        .iter()
        .filter(|s| s.role == Role::Ego)
        .map(|s| s.actor_id.to_string())
        .collect();
    if egos.len() > 1 {
        return Err(FrameError::SeveralEgos {
            count: egos.len(),
            ids: egos.join(", "),
        });
    }
    Ok(spans)
}
