//! Plain tables (CSV with a header row, or Parquet) in the canonical columns. `yaw`, `ax`, `ay`
//! may be missing (derived), `role` may be missing (then `--ego` names the ego, else every actor
//! is `other`); integer columns are widened to f64. A `start_time` column (as `convert` writes
//! it: a UTC timestamp in Parquet, RFC 3339 text in CSV) is the log's start, the instant of
//! `t = 0`; any other column is ignored.

use super::{IngestError, IngestErrorKind, Log, LogFormat, ReadOptions};
use mlcp_frame::{schema, FrameBuilder, ObjectClass, RawSample, Role};
use polars::prelude::*;
use std::fs::File;
use std::path::Path;

/// Reads a canonical table (`format` is Csv or Parquet).
pub fn read(path: &Path, format: LogFormat, opts: &ReadOptions) -> Result<Log, IngestError> {
    let err = |k: IngestErrorKind| IngestError::new(path, k);
    let df = match format {
        LogFormat::Parquet => {
            let f = File::open(path).map_err(|e| err(e.into()))?;
            ParquetReader::new(f).finish().map_err(|e| {
                err(IngestErrorKind::Table(format!(
                    "not a readable Parquet file: {e}"
                )))
            })?
        }
        _ => read_csv(path).map_err(err)?,
    };
    let (builder, ignored) = builder_from_df(&df, opts).map_err(err)?;
    // `start_time` is the instant of the table's `t = 0`; the frame's `t` starts at its first
    // sample (a cut made by `convert --start` begins later), so the log starts that much later.
    let start = match start_time_ns(&df).map_err(err)? {
        Some(ns) => {
            let t0 = f64_column(&df, schema::T)
                .map_err(err)?
                .into_iter()
                .filter(|t| t.is_finite())
                .fold(f64::INFINITY, f64::min);
            Some(if t0.is_finite() {
                ns + (t0 * 1e9).round() as i64
            } else {
                ns
            })
        }
        None => None,
    };
    let (frame, mut warnings) = builder.finish().map_err(|e| err(e.into()))?;
    if !ignored.is_empty() {
        warnings.push(format!("ignored columns: {}", ignored.join(", ")));
    }
    let mut log = Log::without_topics(path, format, frame, warnings);
    log.meta.start_time_ns = start;
    Ok(log)
}

/// An RFC 3339 time as nanoseconds since the Unix epoch (UTC).
fn rfc3339_ns(s: &str) -> Option<i64> {
    chrono::DateTime::parse_from_rfc3339(s)
        .ok()?
        .timestamp_nanos_opt()
}

/// The name of the column that holds the log's start.
pub const START_TIME: &str = "start_time";

/// The log's start from its `start_time` column (nanoseconds since the Unix epoch, UTC): the
/// first non-empty value; `None` without the column or with only empty cells. A value that is
/// not a time, or cells that disagree, name the column and the row.
fn start_time_ns(df: &DataFrame) -> Result<Option<i64>, IngestErrorKind> {
    let Ok(col) = df.column(START_TIME) else {
        return Ok(None);
    };
    let bad = |why: String| IngestErrorKind::Table(format!("column `{START_TIME}`: {why}"));
    let ns: Vec<Option<i64>> = match col.dtype() {
        DataType::Datetime(_, _) => {
            let c = col
                .cast(&DataType::Datetime(TimeUnit::Nanoseconds, None))
                .map_err(|e| bad(e.to_string()))?;
            let phys = c
                .to_physical_repr()
                .cast(&DataType::Int64)
                .map_err(|e| bad(e.to_string()))?;
            phys.i64().map_err(|e| bad(e.to_string()))?.iter().collect()
        }
        DataType::String => col
            .str()
            .map_err(|e| bad(e.to_string()))?
            .iter()
            .enumerate()
            .map(|(i, v)| match v.map(str::trim).filter(|s| !s.is_empty()) {
                None => Ok(None),
                Some(s) => rfc3339_ns(s).map(Some).ok_or_else(|| {
                    bad(format!(
                        "data row {}: `{s}` is not an RFC 3339 UTC time (e.g. 2024-01-31T08:00:00.000000000Z)",
                        i + 1
                    ))
                }),
            })
            .collect::<Result<_, _>>()?,
        DataType::Null => return Ok(None),
        other => return Err(bad(format!("is {other}, not a UTC timestamp"))),
    };
    let mut first: Option<(usize, i64)> = None;
    for (i, v) in ns.iter().enumerate() {
        let Some(v) = *v else { continue };
        match first {
            None => first = Some((i, v)),
            Some((_, f)) if f == v => {}
            Some(_) => {
                return Err(bad(format!(
                "data row {} gives another start than the rows before it (one log has one start)",
                i + 1
            )))
            }
        }
    }
    Ok(first.map(|(_, v)| v))
}

/// Reads a CSV with a header row; numeric columns are inferred from the whole file.
pub fn read_csv(path: &Path) -> Result<DataFrame, IngestErrorKind> {
    CsvReadOptions::default()
        .with_has_header(true)
        .with_infer_schema_length(None)
        .try_into_reader_with_file_path(Some(path.to_path_buf()))
        .and_then(|r| r.finish())
        .map_err(|e| IngestErrorKind::Table(format!("not a readable CSV table: {e}")))
}

/// The values of a numeric column as f64; names the first cell that is not a number.
pub fn f64_column(df: &DataFrame, name: &str) -> Result<Vec<f64>, IngestErrorKind> {
    let col = df
        .column(name)
        .map_err(|_| IngestErrorKind::Table(format!("missing column `{name}`")))?;
    if let DataType::String = col.dtype() {
        let ca = col.str()?;
        for (i, v) in ca.iter().enumerate() {
            if let Some(s) = v {
                if s.trim().parse::<f64>().is_err() {
                    return Err(IngestErrorKind::Table(format!(
                        "column `{name}`, data row {}: `{s}` is not a number",
                        i + 1
                    )));
                }
            }
        }
    }
    if !col.dtype().is_primitive_numeric() && !matches!(col.dtype(), DataType::String) {
        return Err(IngestErrorKind::Table(format!(
            "column `{name}` has type {}, expected numbers",
            col.dtype()
        )));
    }
    let cast = col.cast(&DataType::Float64)?;
    let ca = cast.f64()?;
    if ca.null_count() > 0 {
        let row = ca.iter().position(|v| v.is_none()).unwrap_or(0);
        return Err(IngestErrorKind::Table(format!(
            "column `{name}` has {} empty cell(s), first in data row {}",
            ca.null_count(),
            row + 1
        )));
    }
    Ok(ca.into_no_null_iter().collect())
}

/// The values of a class column (empty cells are `unknown`); names the first bad cell.
pub fn class_column(df: &DataFrame, name: &str) -> Result<Vec<ObjectClass>, IngestErrorKind> {
    let col = df.column(name)?.cast(&DataType::String)?;
    let ca = col.str()?;
    let mut out = Vec::with_capacity(ca.len());
    let mut last: Option<(&str, ObjectClass)> = None;
    for (i, v) in ca.iter().enumerate() {
        let v = v.unwrap_or("");
        let c = match last {
            Some((p, c)) if p == v => c,
            _ => {
                let c = ObjectClass::parse(v).ok_or_else(|| {
                    IngestErrorKind::Table(format!(
                        "column `{name}`, data row {}: `{v}` is not a class (car, truck, bus, motorcycle, bicycle, pedestrian, unknown)",
                        i + 1
                    ))
                })?;
                last = Some((v, c));
                c
            }
        };
        out.push(c);
    }
    Ok(out)
}

fn builder_from_df(
    df: &DataFrame,
    opts: &ReadOptions,
) -> Result<(FrameBuilder, Vec<String>), IngestErrorKind> {
    if df.height() == 0 {
        return Err(IngestErrorKind::Table(
            "the table has a header but no rows".into(),
        ));
    }
    let has = |n: &str| df.column(n).is_ok();
    let required = [
        schema::T,
        schema::ACTOR_ID,
        schema::X,
        schema::Y,
        schema::VX,
        schema::VY,
        schema::LENGTH,
        schema::WIDTH,
    ];
    let missing: Vec<&str> = required.iter().copied().filter(|c| !has(c)).collect();
    if !missing.is_empty() {
        return Err(IngestErrorKind::Table(format!(
            "missing column(s) {}; a canonical table needs t, actor_id, x, y, vx, vy, length, width (yaw, ax, ay, role, class optional)",
            missing.join(", ")
        )));
    }
    let ids = f64_column(df, schema::ACTOR_ID)?;
    if let Some(i) = ids
        .iter()
        .position(|v| *v < 0.0 || v.fract() != 0.0 || !v.is_finite())
    {
        return Err(IngestErrorKind::Table(format!(
            "column `actor_id`, data row {}: `{}` is not a non-negative integer",
            i + 1,
            ids[i]
        )));
    }
    let get = |n: &str| f64_column(df, n);
    let (t, x, y, vx, vy, len, wid) = (
        get(schema::T)?,
        get(schema::X)?,
        get(schema::Y)?,
        get(schema::VX)?,
        get(schema::VY)?,
        get(schema::LENGTH)?,
        get(schema::WIDTH)?,
    );
    let opt = |n: &str| -> Result<Option<Vec<f64>>, IngestErrorKind> {
        if has(n) {
            get(n).map(Some)
        } else {
            Ok(None)
        }
    };
    let (yaw, ax, ay) = (opt(schema::YAW)?, opt(schema::AX)?, opt(schema::AY)?);
    let roles: Option<Vec<Role>> = if has(schema::ROLE) && opts.ego_id.is_none() {
        let col = df.column(schema::ROLE)?.cast(&DataType::String)?;
        let ca = col.str()?;
        let mut v = Vec::with_capacity(ca.len());
        for (i, r) in ca.iter().enumerate() {
            let r = r.unwrap_or("");
            v.push(Role::parse(r.trim()).ok_or_else(|| {
                IngestErrorKind::Table(format!(
                    "column `role`, data row {}: `{r}` is neither `ego` nor `other`",
                    i + 1
                ))
            })?);
        }
        Some(v)
    } else {
        None
    };
    let classes = if has(schema::CLASS) {
        Some(class_column(df, schema::CLASS)?)
    } else {
        None
    };
    let mut b = FrameBuilder::with_capacity(df.height()).rebase_time();
    for i in 0..df.height() {
        let id = ids[i] as u64;
        let role = match (&roles, opts.ego_id) {
            (Some(r), _) => r[i],
            (None, Some(e)) if e == id => Role::Ego,
            _ => Role::Other,
        };
        b.push(RawSample {
            t: t[i],
            actor_id: id,
            role,
            x: x[i],
            y: y[i],
            yaw: yaw.as_ref().map(|v| v[i]),
            vx: vx[i],
            vy: vy[i],
            ax: ax.as_ref().map(|v| v[i]),
            ay: ay.as_ref().map(|v| v[i]),
            length: len[i],
            width: wid[i],
            class: classes.as_ref().map_or(ObjectClass::Unknown, |c| c[i]),
        });
    }
    let ignored = df
        .get_column_names()
        .into_iter()
        .map(|s| s.to_string())
        .filter(|c| !schema::COLUMNS.contains(&c.as_str()) && c != START_TIME)
        .collect();
    Ok((b, ignored))
}
