//! Reading what `scan --out DIR` wrote — `logs.csv`, `events.parquet` (or `events.csv`),
//! `summary.json`, `traces.parquet` — and the optional metadata CSV, into plain records.
//! Scans written before the `event` and severity columns existed still load: events are then
//! numbered in file order and severities are missing.

use super::ReportError;
use polars::prelude::*;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// What one scan folder says about how it was made.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ScanInfo {
    pub dir: String,
    pub scorer: String,
    pub model_name: String,
    /// The model card's training-data SHA-256 (identifies the model's data).
    pub model_data_sha256: String,
    pub model_tool_version: String,
    /// Where the scan's model came from: its path, or `embedded:default.mlcp` for the copy built
    /// into the binary (empty for scans made before this was recorded, or with a rule).
    pub model_source: String,
    /// SHA-256 of the model file's bytes (empty when unknown).
    pub model_sha256: String,
    pub threshold: Option<f64>,
    pub has_traces: bool,
    /// The scan's `settings` and `fault_config` as summary.json records them (`Null` when it
    /// has none): what reading a log again needs to find the same collisions.
    #[serde(skip)]
    pub settings: serde_json::Value,
    #[serde(skip)]
    pub fault_config: serde_json::Value,
}

impl ScanInfo {
    /// What must agree for two scans' rates to be comparable.
    pub fn model_key(&self) -> String {
        format!(
            "{} {} {} thr={}",
            self.scorer,
            self.model_data_sha256,
            self.model_tool_version,
            self.threshold.map_or("?".into(), |t| format!("{t:.6}"))
        )
    }
}

/// One row of a scan's `logs.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct LogRec {
    pub scan: usize,
    pub log: String,
    pub status: String,
    pub error: String,
    /// Hours of exposure: `driven_s` when the scan wrote it, else `duration_s`.
    pub driven_s: Option<f64>,
    pub distance_km: Option<f64>,
    pub n_actors: Option<u64>,
}

/// One event of a scan's events table.
#[derive(Clone, Debug, PartialEq)]
pub struct EventRec {
    pub scan: usize,
    pub log: String,
    pub number: u64,
    pub ego_id: u64,
    pub other_id: u64,
    pub collision: bool,
    pub start_t: f64,
    pub end_t: f64,
    pub peak_score: Option<f64>,
    pub collision_t: Option<f64>,
    pub lead_time_s: Option<f64>,
    pub at_fault: String,
    pub rule: String,
    pub closing_speed_mps: Option<f64>,
    pub min_gap_m: Option<f64>,
    pub min_ttc_s: Option<f64>,
    /// The fault rules' evidence (JSON text from the scan).
    pub evidence: String,
    /// An alert's grade (`collision`, `serious_conflict`, `no_conflict`; scan outputs of schema
    /// version 3 on), else `None`.
    pub grade: Option<String>,
}

/// Everything loaded from the scan folders.
#[derive(Clone, Debug, Default)]
pub struct ScanSet {
    pub scans: Vec<ScanInfo>,
    pub logs: Vec<LogRec>,
    pub events: Vec<EventRec>,
}

fn table_err(path: &Path, e: impl std::fmt::Display) -> ReportError {
    ReportError::Table {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Reads a CSV with every column as text.
pub fn read_csv_text(path: &Path) -> Result<DataFrame, ReportError> {
    CsvReadOptions::default()
        .with_has_header(true)
        .with_infer_schema_length(Some(0))
        .try_into_reader_with_file_path(Some(path.to_path_buf()))
        .and_then(|r| r.finish())
        .map_err(|e| table_err(path, e))
}

/// Typed access to the columns of one table, with errors that name the file and column.
pub struct Cols<'a> {
    pub df: &'a DataFrame,
    pub path: &'a Path,
}

impl Cols<'_> {
    fn column(&self, name: &str, required: bool) -> Result<Option<&Column>, ReportError> {
        match self.df.column(name) {
            Ok(c) => Ok(Some(c)),
            Err(_) if !required => Ok(None),
            Err(_) => Err(ReportError::Column {
                path: self.path.to_path_buf(),
                column: name.to_string(),
                message: "missing".into(),
            }),
        }
    }

    fn cast(&self, c: &Column, to: &DataType) -> Result<Column, ReportError> {
        c.cast(to).map_err(|e| ReportError::Column {
            path: self.path.to_path_buf(),
            column: c.name().to_string(),
            message: e.to_string(),
        })
    }

    /// Text cells (`None` when null or when an optional column is missing).
    pub fn strs(&self, name: &str, required: bool) -> Result<Vec<Option<String>>, ReportError> {
        let Some(c) = self.column(name, required)? else {
            return Ok(vec![None; self.df.height()]);
        };
        let c = self.cast(c, &DataType::String)?;
        let ca = c.str().map_err(|e| table_err(self.path, e))?;
        Ok(ca.iter().map(|v| v.map(str::to_string)).collect())
    }

    /// Numbers; empty text cells are `None`, other non-numbers are an error.
    pub fn f64s(&self, name: &str, required: bool) -> Result<Vec<Option<f64>>, ReportError> {
        let Some(c) = self.column(name, required)? else {
            return Ok(vec![None; self.df.height()]);
        };
        if c.dtype() == &DataType::String {
            let ca = c.str().map_err(|e| table_err(self.path, e))?;
            return ca
                .iter()
                .enumerate()
                .map(|(i, v)| match v.map(str::trim) {
                    None | Some("") => Ok(None),
                    Some(s) => s.parse::<f64>().map(Some).map_err(|_| ReportError::Column {
                        path: self.path.to_path_buf(),
                        column: name.to_string(),
                        message: format!("row {}: `{s}` is not a number", i + 1),
                    }),
                })
                .collect();
        }
        let c = self.cast(c, &DataType::Float64)?;
        let ca = c.f64().map_err(|e| table_err(self.path, e))?;
        Ok(ca.iter().map(|v| v.filter(|x| x.is_finite())).collect())
    }

    /// Actor ids: `Int64` (schema version 2: an id above `i64::MAX` is written with the same 64
    /// bits, so it reads negative and is turned back here), `UInt64` (older scans), or as
    /// [`Cols::u64s`] for text.
    pub fn ids(&self, name: &str, required: bool) -> Result<Vec<Option<u64>>, ReportError> {
        let Some(c) = self.column(name, required)? else {
            return Ok(vec![None; self.df.height()]);
        };
        match c.dtype() {
            DataType::UInt64 => {
                let ca = c.u64().map_err(|e| table_err(self.path, e))?;
                Ok(ca.iter().collect())
            }
            d if d.is_integer() => {
                let c = self.cast(c, &DataType::Int64)?;
                let ca = c.i64().map_err(|e| table_err(self.path, e))?;
                Ok(ca.iter().map(|v| v.map(|x| x as u64)).collect())
            }
            _ => self.u64s(name, required),
        }
    }

    /// Non-negative integers (through `f64s`, so text and any numeric type work).
    pub fn u64s(&self, name: &str, required: bool) -> Result<Vec<Option<u64>>, ReportError> {
        let v = self.f64s(name, required)?;
        v.into_iter()
            .enumerate()
            .map(|(i, x)| match x {
                Some(x) if x >= 0.0 && x.fract() == 0.0 && x < 1.8e19 => Ok(Some(x as u64)),
                None => Ok(None),
                Some(x) => Err(ReportError::Column {
                    path: self.path.to_path_buf(),
                    column: name.to_string(),
                    message: format!("row {}: {x} is not a non-negative integer", i + 1),
                }),
            })
            .collect()
    }
}

/// " (lateral 1.5 s, with accelerations)": how the summary's TTC rule extrapolates, if not
/// plainly at constant velocity over the whole horizon.
fn ttc_details(v: &serde_json::Value) -> String {
    let mut how = Vec::new();
    if let Some(l) = v
        .pointer("/model_card/ttc_lateral_s")
        .and_then(|x| x.as_f64())
    {
        how.push(format!("lateral {l} s"));
    }
    if v.pointer("/model_card/ttc_accel").and_then(|x| x.as_bool()) == Some(true) {
        how.push("with accelerations".to_string());
    }
    if how.is_empty() {
        String::new()
    } else {
        format!(" ({})", how.join(", "))
    }
}

fn read_summary(dir: &Path, has_traces: bool) -> Result<ScanInfo, ReportError> {
    let path = dir.join("summary.json");
    let text = std::fs::read_to_string(&path).map_err(|e| ReportError::Io {
        path: path.clone(),
        message: e.to_string(),
    })?;
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| table_err(&path, e))?;
    let s = |p: &str| {
        v.pointer(p)
            .and_then(|x| x.as_str())
            .unwrap_or("")
            .to_string()
    };
    let card_kind = s("/model_card/kind");
    // A union with the TTC rule (`or_ttc`) nests the model's card under `model`.
    let card = if card_kind == "or_ttc" {
        "/model_card/model"
    } else {
        "/model_card"
    };
    Ok(ScanInfo {
        dir: dir.display().to_string(),
        scorer: s("/scorer"),
        model_name: match card_kind.as_str() {
            "" => s("/model_card/name"),
            "or_ttc" => format!(
                "{} or TTC < {} s{}",
                s("/model_card/model/name"),
                v.pointer("/model_card/ttc_s")
                    .and_then(|x| x.as_f64())
                    .unwrap_or(f64::NAN),
                ttc_details(&v)
            ),
            _ => card_kind,
        },
        model_data_sha256: s(&format!("{card}/data/sha256")),
        model_tool_version: s(&format!("{card}/tool_version")),
        model_source: s("/model_path"),
        model_sha256: s("/model_sha256"),
        threshold: v.pointer("/threshold").and_then(|x| x.as_f64()),
        has_traces,
        settings: v.pointer("/settings").cloned().unwrap_or_default(),
        fault_config: v.pointer("/fault_config").cloned().unwrap_or_default(),
    })
}

fn read_logs(dir: &Path, scan: usize) -> Result<Vec<LogRec>, ReportError> {
    let path = dir.join("logs.csv");
    let df = read_csv_text(&path)?;
    let c = Cols {
        df: &df,
        path: &path,
    };
    let log = c.strs("log", true)?;
    let status = c.strs("status", true)?;
    let error = c.strs("error", false)?;
    let driven = c.f64s("driven_s", false)?;
    let duration = c.f64s("duration_s", false)?;
    let km = c.f64s("distance_km", false)?;
    let actors = c.u64s("n_actors", false)?;
    Ok((0..df.height())
        .map(|i| LogRec {
            scan,
            log: log[i].clone().unwrap_or_default(),
            status: status[i].clone().unwrap_or_default(),
            error: error[i].clone().unwrap_or_default(),
            driven_s: driven[i].or(duration[i]),
            distance_km: km[i],
            n_actors: actors[i],
        })
        .collect())
}

fn read_events_df(dir: &Path) -> Result<(DataFrame, PathBuf), ReportError> {
    let pq = dir.join("events.parquet");
    if pq.exists() {
        let f = std::fs::File::open(&pq).map_err(|e| table_err(&pq, e))?;
        return Ok((
            ParquetReader::new(f)
                .finish()
                .map_err(|e| table_err(&pq, e))?,
            pq,
        ));
    }
    let csv = dir.join("events.csv");
    if !csv.exists() {
        return Err(ReportError::NotAScan {
            dir: dir.to_path_buf(),
            missing: "events.parquet or events.csv not found".into(),
        });
    }
    let df = read_csv_text(&csv)?;
    Ok((df, csv))
}

fn read_events(dir: &Path, scan: usize) -> Result<Vec<EventRec>, ReportError> {
    let (df, path) = read_events_df(dir)?;
    let c = Cols {
        df: &df,
        path: &path,
    };
    let log = c.strs("log", true)?;
    let number = c.u64s("event", false)?;
    let ego = c.ids("ego_id", true)?;
    let other = c.ids("other_id", true)?;
    let kind = c.strs("kind", true)?;
    let f = |n: &str, req: bool| c.f64s(n, req);
    let (start, end, peak) = (
        f("start_t", true)?,
        f("end_t", true)?,
        f("peak_score", false)?,
    );
    let (tc, lead) = (f("collision_t", false)?, f("lead_time_s", false)?);
    let (cs, gap, ttc) = (
        f("closing_speed_mps", false)?,
        f("min_gap_m", false)?,
        f("min_ttc_s", false)?,
    );
    let (fault, rule) = (c.strs("at_fault", false)?, c.strs("rule", false)?);
    let evidence = c.strs("evidence", false)?;
    // Scans before schema version 3 have no grades.
    let grade = if df.column("grade").is_ok() {
        c.strs("grade", false)?
    } else {
        vec![None; df.height()]
    };
    let mut seen: HashMap<String, u64> = HashMap::new();
    let mut out = Vec::with_capacity(df.height());
    for i in 0..df.height() {
        let log_i = log[i].clone().unwrap_or_default();
        let counter = seen.entry(log_i.clone()).or_insert(0);
        *counter += 1;
        let kind_i = kind[i].as_deref().unwrap_or("");
        // Contacts, track artefacts and close log ends (touches or near touches that are not
        // crashes) are listed by `scan`, not counted here.
        if matches!(kind_i, "contact" | "artefact" | "ends_close") {
            continue;
        }
        if kind_i != "alert" && kind_i != "collision" {
            return Err(ReportError::Column {
                path: path.clone(),
                column: "kind".into(),
                message: format!(
                    "row {}: `{kind_i}` is not alert, collision, contact, artefact or ends_close",
                    i + 1
                ),
            });
        }
        let need = |v: Option<f64>, col: &str| {
            v.ok_or_else(|| ReportError::Column {
                path: path.clone(),
                column: col.into(),
                message: format!("row {}: empty", i + 1),
            })
        };
        out.push(EventRec {
            scan,
            log: log_i,
            number: number[i].unwrap_or(*counter),
            ego_id: ego[i].unwrap_or(0),
            other_id: other[i].unwrap_or(0),
            collision: kind_i == "collision",
            start_t: need(start[i], "start_t")?,
            end_t: need(end[i], "end_t")?,
            peak_score: peak[i],
            collision_t: tc[i],
            lead_time_s: lead[i],
            at_fault: fault[i].clone().unwrap_or_else(|| "unclear".into()),
            rule: rule[i].clone().unwrap_or_else(|| "unclear".into()),
            closing_speed_mps: cs[i],
            min_gap_m: gap[i],
            min_ttc_s: ttc[i],
            evidence: evidence[i].clone().unwrap_or_default(),
            grade: grade[i].clone().filter(|g| !g.is_empty()),
        });
    }
    Ok(out)
}

/// Loads every scan folder (in order; scan `i` is `dirs[i]`).
pub fn load_scans(dirs: &[PathBuf]) -> Result<ScanSet, ReportError> {
    let mut set = ScanSet::default();
    for (i, dir) in dirs.iter().enumerate() {
        if !dir.is_dir() {
            return Err(ReportError::NotAScan {
                dir: dir.clone(),
                missing: "no such folder".into(),
            });
        }
        for f in ["logs.csv", "summary.json"] {
            if !dir.join(f).exists() {
                return Err(ReportError::NotAScan {
                    dir: dir.clone(),
                    missing: format!("{f} not found"),
                });
            }
        }
        set.scans
            .push(read_summary(dir, dir.join("traces.parquet").exists())?);
        set.logs.extend(read_logs(dir, i)?);
        set.events.extend(read_events(dir, i)?);
    }
    Ok(set)
}
