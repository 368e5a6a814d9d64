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

pub mod geom;

mod builder;
mod error;
pub mod io;
pub mod schema;
pub mod stats;
mod track;

pub use builder::{Columns, FrameBuilder};
pub use error::FrameError;
pub use schema::{ObjectClass, RawSample, Role, Sample};
pub use track::{wrap_angle, ActorTrack};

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
    class: ObjectClass,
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
        let mut df = df;
        if df.column(schema::CLASS).is_err() {
            let unknown = ObjectClass::Unknown.as_str();
            let col = Column::new_scalar(
                schema::CLASS.into(),
                Scalar::new(DataType::String, AnyValue::StringOwned(unknown.into())),
                df.height(),
            );
            df.with_column(col)?;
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
        check_dtype(&df, schema::CLASS, &DataType::String, "str")?;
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
        let mut spans = validate_rows(&df)?;
        assign_classes(&df, &mut spans)?;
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
            .map(|s| ActorTrack::from_columns(s.actor_id, s.role, s.class, &cols, s.start..s.end))
            .collect()
    }

    /// The class of each actor, in `actor_id` order.
    pub fn actor_classes(&self) -> Vec<(u64, ObjectClass)> {
        self.spans.iter().map(|s| (s.actor_id, s.class)).collect()
    }

    /// The track of one actor.
    pub fn track(&self, actor_id: u64) -> Option<ActorTrack<'_>> {
        let s = self.spans.iter().find(|s| s.actor_id == actor_id)?;
        let cols: [&[f64]; 10] = schema::FLOAT_COLUMNS.map(|c| self.f64_col(c));
        Some(ActorTrack::from_columns(
            s.actor_id,
            s.role,
            s.class,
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

    /// The same rows with new kinematics and sizes (`f`: x, y, yaw, vx, vy, ax, ay, length,
    /// width, each one value per row in the frame's order): times, ids, roles and classes are
    /// kept, so only the new values are checked (finite; sizes positive).
    pub fn with_kinematics(&self, f: [Vec<f64>; 9]) -> Result<Self, FrameError> {
        let ids = self.df.column(schema::ACTOR_ID)?.u64()?.cont_slice()?;
        let t = self.f64_col(schema::T);
        let mut df = self.df.clone();
        for (name, v) in schema::FLOAT_COLUMNS[1..].iter().zip(f) {
            if v.len() != self.len() {
                return Err(FrameError::Empty);
            }
            let size = *name == schema::LENGTH || *name == schema::WIDTH;
            if let Some(i) = first_bad(&v, size) {
                return Err(FrameError::NonFinite {
                    column: (*name).into(),
                    value: v[i],
                    actor_id: ids[i],
                    t: t[i],
                });
            }
            df.with_column(Float64Chunked::from_vec((*name).into(), v).into_column())?;
        }
        Ok(TrajectoryFrame {
            df,
            spans: self.spans.clone(),
        })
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
    // One chunk and no nulls (checked by the caller): the columns are read in place.
    let ids = df.column(schema::ACTOR_ID)?.u64()?.cont_slice()?;
    let roles = df.column(schema::ROLE)?.str()?;
    let t = df.column(schema::T)?.f64()?.cont_slice()?;
    for name in schema::FLOAT_COLUMNS {
        let col = df.column(name)?.f64()?.cont_slice()?;
        let size = name == schema::LENGTH || name == schema::WIDTH;
        let Some(i) = first_bad(col, size) else {
            continue;
        };
        let v = col[i];
        return Err(if v.is_finite() {
            FrameError::NonPositive {
                column: name.into(),
                value: v,
                actor_id: ids[i],
                t: t[i],
            }
        } else {
            FrameError::NonFinite {
                column: name.into(),
                value: v,
                actor_id: ids[i],
                t: t[i],
            }
        });
    }
    let spans = match actor_spans(ids, t, roles) {
        Some(spans) => spans,
        None => first_row_error(ids, t, roles)?,
    };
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

/// Checks every row's class and gives each actor the class most of its rows name (`unknown`
/// only when no row names another; ties go to the first class in [`ObjectClass::ALL`]). The
/// seven names are compared once per distinct string view, not parsed per row.
fn assign_classes(df: &DataFrame, spans: &mut [ActorSpan]) -> Result<(), FrameError> {
    let col = df.column(schema::CLASS)?.str()?;
    for s in spans.iter_mut() {
        let mut counts = [0usize; 7];
        let mut last: Option<(&str, ObjectClass)> = None;
        for (k, v) in col
            .slice(s.start as i64, s.end - s.start)
            .iter()
            .enumerate()
        {
            let v = v.unwrap_or("");
            let class = match last {
                Some((prev, c)) if prev == v => c,
                _ => {
                    let c = ObjectClass::parse(v).ok_or_else(|| FrameError::BadClass {
                        row: s.start + k,
                        value: v.to_string(),
                    })?;
                    last = Some((v, c));
                    c
                }
            };
            counts[class.code()] += 1;
        }
        let known = counts[..6]
            .iter()
            .enumerate()
            .max_by_key(|&(i, &n)| (n, usize::MAX - i));
        s.class = match known {
            Some((i, &n)) if n > 0 => ObjectClass::ALL[i],
            _ => ObjectClass::Unknown,
        };
    }
    Ok(())
}

/// Index of the first value that is not finite (or, with `positive`, not above 0). Branch-free
/// passes over blocks (vectorised); the value itself is looked for only when a block has one.
pub(crate) fn first_bad(col: &[f64], positive: bool) -> Option<usize> {
    let ok = |b: &[f64]| {
        if positive {
            b.iter()
                .fold(true, |ok, &v| ok & (v > 0.0) & (v < f64::INFINITY))
        } else {
            b.iter().fold(true, |ok, v| ok & v.is_finite())
        }
    };
    if col.chunks(1024).all(ok) {
        return None;
    }
    col.iter()
        .position(|&v| !(v.is_finite() && (!positive || v > 0.0)))
}

/// The per-actor row spans when every row is in order (ids ascending, time strictly increasing
/// per actor) and each actor keeps one valid role; `None` when some row is not, which
/// [`first_row_error`] then names. Works on whole spans: a role is parsed once per actor and its
/// rows compared in one vectorised pass.
fn actor_spans(ids: &[u64], t: &[f64], roles: &StringChunked) -> Option<Vec<ActorSpan>> {
    let mut spans = Vec::new();
    let mut start = 0;
    while start < ids.len() {
        let id = ids[start];
        let end = start
            + ids[start..]
                .iter()
                .position(|&i| i != id)
                .unwrap_or(ids.len() - start);
        if ids.get(end).is_some_and(|&next| next < id) {
            return None;
        }
        if !t[start..end].windows(2).all(|w| w[0] < w[1]) {
            return None;
        }
        let first = roles.get(start)?;
        let role = Role::parse(first)?;
        if !roles.slice(start as i64, end - start).equal(first).all() {
            return None;
        }
        spans.push(ActorSpan {
            actor_id: id,
            role,
            class: ObjectClass::Unknown,
            start,
            end,
        });
        start = end;
    }
    Some(spans)
}

/// Walks the rows in order and reports the first one that is out of order or has a bad or
/// changing role (the spans when there is none).
fn first_row_error(
    ids: &[u64],
    t: &[f64],
    roles: &StringChunked,
) -> Result<Vec<ActorSpan>, FrameError> {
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
                class: ObjectClass::Unknown,
                start: i,
                end: i + 1,
            }),
        }
    }
    Ok(spans)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A frame of rows (t, actor id, role), with x = t and fixed other values.
    fn df(rows: &[(f64, u64, &str)]) -> DataFrame {
        let t: Vec<f64> = rows.iter().map(|r| r.0).collect();
        let ids: Vec<u64> = rows.iter().map(|r| r.1).collect();
        let roles: Vec<&str> = rows.iter().map(|r| r.2).collect();
        let n = rows.len();
        let mut cols = vec![
            Column::new(schema::T.into(), t.clone()),
            Column::new(schema::ACTOR_ID.into(), ids),
            Column::new(schema::ROLE.into(), roles),
        ];
        for name in &schema::FLOAT_COLUMNS[1..] {
            let v = if *name == schema::X {
                t.clone()
            } else {
                vec![1.0; n]
            };
            cols.push(Column::new((*name).into(), v));
        }
        DataFrame::new(n, cols).unwrap()
    }

    #[test]
    fn spans_and_roles_of_a_valid_frame() {
        let f = TrajectoryFrame::new(df(&[
            (0.0, 1, "ego"),
            (0.1, 1, "ego"),
            (0.0, 4, "other"),
            (0.1, 4, "other"),
            (0.2, 4, "other"),
        ]))
        .unwrap();
        assert_eq!(f.actor_ids(), vec![1, 4]);
        assert_eq!(f.ego_id(), Some(1));
        assert_eq!(f.track(4).unwrap().t.len(), 3);
    }

    #[test]
    fn role_spelling_may_vary_but_not_the_role() {
        // Case differs within an actor: still one role.
        let f = TrajectoryFrame::new(df(&[(0.0, 1, "EGO"), (0.1, 1, "ego"), (0.0, 2, "Other")]));
        assert_eq!(f.unwrap().ego_id(), Some(1));
        let e = TrajectoryFrame::new(df(&[(0.0, 1, "ego"), (0.1, 1, "other")])).unwrap_err();
        assert!(
            matches!(e, FrameError::RoleChange { actor_id: 1, .. }),
            "{e}"
        );
        let e = TrajectoryFrame::new(df(&[(0.0, 1, "ego"), (0.0, 2, "cyclist")])).unwrap_err();
        assert!(matches!(e, FrameError::BadRole { row: 1, .. }), "{e}");
    }

    #[test]
    fn the_first_bad_row_is_reported() {
        // Time going back within an actor, ids going back, a repeated time.
        let e = TrajectoryFrame::new(df(&[(0.0, 1, "ego"), (0.2, 1, "ego"), (0.1, 1, "ego")]))
            .unwrap_err();
        assert!(matches!(e, FrameError::Unsorted { actor_id: 1, .. }), "{e}");
        let e = TrajectoryFrame::new(df(&[(0.0, 2, "ego"), (0.0, 1, "other")])).unwrap_err();
        assert!(matches!(e, FrameError::Unsorted { actor_id: 1, .. }), "{e}");
        let e = TrajectoryFrame::new(df(&[(0.0, 1, "ego"), (0.0, 1, "ego")])).unwrap_err();
        assert!(matches!(e, FrameError::Unsorted { .. }), "{e}");
        // A bad role before an ordering error is named first, as a row-by-row pass meets it.
        let e = TrajectoryFrame::new(df(&[(0.0, 1, "ego"), (0.0, 1, "x")])).unwrap_err();
        assert!(matches!(e, FrameError::BadRole { row: 1, .. }), "{e}");
        let e = TrajectoryFrame::new(df(&[(0.0, 1, "ego"), (0.0, 2, "ego")])).unwrap_err();
        assert!(matches!(e, FrameError::SeveralEgos { count: 2, .. }), "{e}");
    }

    #[test]
    fn non_finite_and_non_positive_values_name_the_row() {
        // Past the first block of 1,024 values, to exercise the block pass and the search.
        let rows: Vec<(f64, u64, &str)> = (0..3000).map(|i| (i as f64, 1, "ego")).collect();
        let mut d = df(&rows);
        let mut y = vec![1.0; 3000];
        y[2500] = f64::NAN;
        d.with_column(Column::new(schema::Y.into(), y)).unwrap();
        let e = TrajectoryFrame::new(d.clone()).unwrap_err();
        assert!(
            matches!(e, FrameError::NonFinite { ref column, t, .. } if column == "y" && t == 2500.0),
            "{e}"
        );
        let mut w = vec![1.8; 3000];
        w[1700] = 0.0;
        w[2900] = f64::INFINITY;
        d.with_column(Column::new(schema::Y.into(), vec![1.0; 3000]))
            .unwrap();
        d.with_column(Column::new(schema::WIDTH.into(), w)).unwrap();
        let e = TrajectoryFrame::new(d).unwrap_err();
        assert!(
            matches!(e, FrameError::NonPositive { ref column, t, .. } if column == "width" && t == 1700.0),
            "{e}"
        );
    }

    #[test]
    fn the_class_column_is_optional_and_an_actor_takes_its_majority_class() {
        let rows = [
            (0.0, 1, "ego"),
            (0.1, 1, "ego"),
            (0.0, 4, "other"),
            (0.1, 4, "other"),
            (0.2, 4, "other"),
        ];
        let f = TrajectoryFrame::new(df(&rows)).unwrap();
        assert_eq!(
            f.actor_classes(),
            vec![(1, ObjectClass::Unknown), (4, ObjectClass::Unknown)]
        );
        let mut d = df(&rows);
        let class = ["car", "car", "Truck", "unknown", "truck"];
        d.with_column(Column::new(schema::CLASS.into(), class))
            .unwrap();
        let f = TrajectoryFrame::new(d.clone()).unwrap();
        assert_eq!(f.track(4).unwrap().class, ObjectClass::Truck);
        let class = ["car", "car", "truck", "tram", "truck"];
        d.with_column(Column::new(schema::CLASS.into(), class))
            .unwrap();
        let e = TrajectoryFrame::new(d).unwrap_err();
        assert!(
            matches!(e, FrameError::BadClass { row: 3, ref value } if value == "tram"),
            "{e}"
        );
    }
}
