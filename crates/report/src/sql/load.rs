//! Loading scan folders into the `events` and `logs` tables (stacked over folders, columns
//! aligned by name) and the logs they read into the `frames` table.

use super::SqlError;
use mlcp_ingest::ReadOptions;
use mlcp_storage::input::read_location;
use polars::prelude::*;
use rayon::prelude::*;
use std::fs::File;
use std::path::{Path, PathBuf};

/// The `events` and `logs` tables of one or more scan folders.
#[derive(Clone, Debug)]
pub struct ScanTables {
    pub events: DataFrame,
    pub logs: DataFrame,
}

/// The types of `logs.csv`'s columns (CSV inference would make an all-empty column a string).
fn logs_schema() -> Schema {
    Schema::from_iter([
        Field::new("log".into(), DataType::String),
        Field::new("format".into(), DataType::String),
        Field::new("status".into(), DataType::String),
        Field::new("error".into(), DataType::String),
        Field::new("duration_s".into(), DataType::Float64),
        Field::new("distance_km".into(), DataType::Float64),
        Field::new("driven_s".into(), DataType::Float64),
        Field::new("n_actors".into(), DataType::UInt64),
        Field::new("n_alerts".into(), DataType::UInt64),
        Field::new("n_collisions".into(), DataType::UInt64),
    ])
}

impl ScanTables {
    /// Reads `events.parquet` and `logs.parquet` (or, from older scans, `logs.csv`) of every
    /// folder.
    pub fn load(dirs: &[PathBuf]) -> Result<ScanTables, SqlError> {
        if dirs.is_empty() {
            return Err(SqlError::Mismatch("no scan folder given".into()));
        }
        let parts: Vec<(DataFrame, DataFrame)> = dirs
            .par_iter()
            .map(|d| load_one(d))
            .collect::<Result<_, _>>()?;
        let (events, logs): (Vec<_>, Vec<_>) = parts.into_iter().unzip();
        Ok(ScanTables {
            events: stack(events, "events")?,
            logs: stack(logs, "logs")?,
        })
    }

    /// Names the scans in the `scan` column by `(folder, name)` pairs (a scan fetched or
    /// stacked into a temporary folder is named by the location the user gave).
    pub fn rename_scans(&mut self, names: &[(String, String)]) -> Result<(), SqlError> {
        for df in [&mut self.events, &mut self.logs] {
            let Ok(col) = df.column("scan") else {
                continue;
            };
            let renamed: Vec<Option<String>> = col
                .str()
                .map_err(|e| SqlError::Mismatch(e.to_string()))?
                .iter()
                .map(|v| {
                    v.map(|v| {
                        names
                            .iter()
                            .find(|(dir, _)| dir == v)
                            .map_or(v.to_string(), |(_, n)| n.clone())
                    })
                })
                .collect();
            df.with_column(Column::new("scan".into(), renamed))
                .map_err(|e| SqlError::Mismatch(e.to_string()))?;
        }
        Ok(())
    }

    /// `(scan folder, log path)` of every log the scans read without error.
    pub fn readable_logs(&self) -> Vec<(String, String)> {
        let (Ok(scan), Ok(log), Ok(status)) = (
            self.logs.column("scan").and_then(|c| c.str().cloned()),
            self.logs.column("log").and_then(|c| c.str().cloned()),
            self.logs.column("status").and_then(|c| c.str().cloned()),
        ) else {
            return Vec::new();
        };
        scan.iter()
            .zip(log.iter())
            .zip(status.iter())
            .filter(|(_, st)| *st == Some("ok"))
            .filter_map(|((s, l), _)| Some((s?.to_string(), l?.to_string())))
            .collect()
    }
}

fn load_one(dir: &Path) -> Result<(DataFrame, DataFrame), SqlError> {
    if !dir.is_dir() {
        return Err(SqlError::NotAScan {
            dir: dir.to_path_buf(),
            what: "not a folder".into(),
        });
    }
    let need = |name: &str| {
        let p = dir.join(name);
        if p.is_file() {
            Ok(p)
        } else {
            Err(SqlError::NotAScan {
                dir: dir.to_path_buf(),
                what: format!("no {name}"),
            })
        }
    };
    let events_path = need("events.parquet")?;
    let read_err = |p: &Path, e: PolarsError| SqlError::Read {
        path: p.to_path_buf(),
        msg: e.to_string(),
    };
    let read_parquet = |p: &Path| {
        File::open(p)
            .map_err(PolarsError::from)
            .and_then(|f| ParquetReader::new(f).finish())
            .map_err(|e| read_err(p, e))
    };
    let mut events = read_parquet(&events_path)?;
    // `logs.parquet` keeps the column types (timestamps among them); scans written before it
    // existed have only `logs.csv`.
    let logs_pq = dir.join("logs.parquet");
    let mut logs = if logs_pq.is_file() {
        read_parquet(&logs_pq)?
    } else {
        let logs_path = need("logs.csv")?;
        CsvReadOptions::default()
            .with_has_header(true)
            .with_schema_overwrite(Some(logs_schema().into()))
            .with_infer_schema_length(None)
            .try_into_reader_with_file_path(Some(logs_path.clone()))
            .and_then(|r| r.finish())
            .map_err(|e| read_err(&logs_path, e))?
    };
    let tag = dir.display().to_string();
    for df in [&mut events, &mut logs] {
        let n = df.height();
        df.with_column(Column::new("scan".into(), vec![tag.clone(); n]))
            .map_err(|e| read_err(dir, e))?;
    }
    Ok((events, logs))
}

/// Stacks the folders' tables; a column missing in one folder (an older scan) is null there,
/// and an integer column typed differently in two folders (ids were unsigned before schema
/// version 2) is read as `Int64` in all.
fn stack(parts: Vec<DataFrame>, table: &str) -> Result<DataFrame, SqlError> {
    let mut fields: Vec<(PlSmallStr, DataType)> = Vec::new();
    for df in &parts {
        for (name, dtype) in df.schema().iter() {
            match fields.iter_mut().find(|(n, _)| n == name) {
                Some((_, t)) if t.is_integer() && dtype.is_integer() => {
                    if t != dtype {
                        *t = DataType::Int64;
                    }
                }
                Some((_, t)) if t != dtype && *dtype != DataType::Null => {
                    if *t != DataType::Null {
                        return Err(SqlError::Mismatch(format!(
                            "column `{name}` of `{table}` is {t} in one folder and {dtype} in another"
                        )));
                    }
                    *t = dtype.clone();
                }
                Some(_) => {}
                None => fields.push((name.clone(), dtype.clone())),
            }
        }
    }
    let mut out: Option<DataFrame> = None;
    for df in parts {
        let n = df.height();
        let cols: Vec<Column> = fields
            .iter()
            .map(|(name, dtype)| match df.column(name) {
                Ok(c) => c.cast(dtype),
                Err(_) => Ok(Column::full_null(name.clone(), n, dtype)),
            })
            .collect::<PolarsResult<_>>()
            .map_err(|e| SqlError::Mismatch(format!("`{table}`: {e}")))?;
        let df = DataFrame::new(n, cols).map_err(|e| SqlError::Mismatch(e.to_string()))?;
        out = Some(match out {
            None => df,
            Some(mut acc) => {
                acc.vstack_mut(&df)
                    .map_err(|e| SqlError::Mismatch(format!("`{table}`: {e}")))?;
                acc
            }
        });
    }
    let mut df = out.unwrap_or_default();
    df.rechunk_mut();
    Ok(df)
}

/// Reads every log the scans read without error into one `frames` table (canonical columns plus
/// `log`, the path as `logs.csv` gives it). A log that cannot be read now (moved, changed) is
/// passed to `skipped` with the reason and left out.
pub fn load_frames(
    tables: &ScanTables,
    skipped: &(dyn Fn(&str, &str) + Sync),
) -> Result<DataFrame, SqlError> {
    let logs = tables.readable_logs();
    if logs.is_empty() {
        return Err(SqlError::NoFrames(
            "the scans read no log without error".into(),
        ));
    }
    let parts: Vec<DataFrame> = logs
        .par_iter()
        .filter_map(|(_, log)| {
            let frame = match read_location(log, &ReadOptions::default()) {
                Ok(l) => l.frame,
                Err(e) => {
                    skipped(log, &e.to_string());
                    return None;
                }
            };
            let mut df = frame.into_df();
            let n = df.height();
            match df.insert_column(0, Column::new("log".into(), vec![log.clone(); n])) {
                Ok(_) => Some(df),
                Err(e) => {
                    skipped(log, &e.to_string());
                    None
                }
            }
        })
        .collect();
    if parts.is_empty() {
        return Err(SqlError::NoFrames(format!(
            "none of the {} logs could be read again (were they moved? paths in logs.csv are as the scan was given them)",
            logs.len()
        )));
    }
    stack(parts, "frames")
}
