//! The generated-data directory: `frames/path_NNNNNN.parquet`, `paths.parquet` + `paths.csv`
//! (one row per path) and `summary.json`. Tables and the summary are rewritten atomically (temp
//! file, then rename) after every batch, so an interrupted run leaves valid output.

use super::baseline::MonteCarloBaseline;
use super::error::OutputError;
use mlcp_frame::{io, TrajectoryFrame};
use polars::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One row of the path table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PathRow {
    pub path_id: u64,
    pub path_type: String,
    pub label: i64,
    pub pair_id: u64,
    pub batch_id: u64,
    pub side: String,
    pub collision_t: Option<f64>,
    pub ref_t: f64,
    pub ce_iterations: u64,
    pub final_cost: f64,
    pub file: String,
}

/// Relative path of a path's frame.
pub fn frame_file(path_id: u64) -> String {
    format!("frames/path_{path_id:06}.parquet")
}

/// Writes one path's frame under `dir`.
pub fn write_frame(dir: &Path, path_id: u64, frame: &TrajectoryFrame) -> Result<(), OutputError> {
    let path = dir.join(frame_file(path_id));
    let tmp = path.with_extension("parquet.tmp");
    io::write_parquet_df(frame.df(), &tmp).map_err(|source| OutputError::Table {
        path: tmp.clone(),
        source,
    })?;
    rename(&tmp, &path)
}

fn rename(from: &Path, to: &Path) -> Result<(), OutputError> {
    std::fs::rename(from, to).map_err(|source| OutputError::Io {
        path: to.to_path_buf(),
        source,
    })
}

/// The path table as a data frame with the contract's column names and types.
pub fn paths_frame(rows: &[PathRow]) -> PolarsResult<DataFrame> {
    let col_u64 = |n: &str, f: fn(&PathRow) -> u64| {
        Column::new(n.into(), rows.iter().map(f).collect::<Vec<u64>>())
    };
    let cols = vec![
        col_u64("path_id", |r| r.path_id),
        Column::new(
            "path_type".into(),
            rows.iter()
                .map(|r| r.path_type.as_str())
                .collect::<Vec<_>>(),
        ),
        Column::new(
            "label".into(),
            rows.iter().map(|r| r.label).collect::<Vec<i64>>(),
        ),
        col_u64("pair_id", |r| r.pair_id),
        col_u64("batch_id", |r| r.batch_id),
        Column::new(
            "side".into(),
            rows.iter().map(|r| r.side.as_str()).collect::<Vec<_>>(),
        ),
        Column::new(
            "collision_t".into(),
            rows.iter()
                .map(|r| r.collision_t)
                .collect::<Vec<Option<f64>>>(),
        ),
        Column::new(
            "ref_t".into(),
            rows.iter().map(|r| r.ref_t).collect::<Vec<f64>>(),
        ),
        col_u64("ce_iterations", |r| r.ce_iterations),
        Column::new(
            "final_cost".into(),
            rows.iter().map(|r| r.final_cost).collect::<Vec<f64>>(),
        ),
        Column::new(
            "file".into(),
            rows.iter().map(|r| r.file.as_str()).collect::<Vec<_>>(),
        ),
    ];
    DataFrame::new(rows.len(), cols)
}

/// Rewrites `paths.parquet` and `paths.csv` atomically.
pub fn write_paths(dir: &Path, rows: &[PathRow]) -> Result<(), OutputError> {
    let df = paths_frame(rows).map_err(|source| OutputError::Table {
        path: dir.join("paths.parquet"),
        source,
    })?;
    for (name, parquet) in [("paths.parquet", true), ("paths.csv", false)] {
        let path = dir.join(name);
        let tmp = dir.join(format!(".{name}.tmp"));
        let res = if parquet {
            io::write_parquet_df(&df, &tmp)
        } else {
            io::write_csv_df(&df, &tmp)
        };
        res.map_err(|source| OutputError::Table {
            path: path.clone(),
            source,
        })?;
        rename(&tmp, &path)?;
    }
    Ok(())
}

/// Writes `value` as pretty JSON to `path` atomically.
pub fn write_json(path: &Path, value: &impl Serialize) -> Result<(), OutputError> {
    let tmp: PathBuf = path.with_extension("json.tmp");
    let text = serde_json::to_string_pretty(value).map_err(|e| OutputError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e),
    })?;
    std::fs::write(&tmp, text).map_err(|source| OutputError::Io {
        path: tmp.clone(),
        source,
    })?;
    rename(&tmp, path)
}

/// One batch in the summary.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BatchSummary {
    pub batch_id: u64,
    pub side: String,
    /// A core pair was found (gamma_t < 0).
    pub found_pair: bool,
    pub iterations: usize,
    /// gamma_t per iteration.
    pub gamma: Vec<f64>,
    pub search_rollouts: u64,
    pub helper_rollouts: u64,
    pub final_cost: Option<f64>,
    /// Paths written, by type.
    pub paths: BTreeMap<String, u64>,
    pub wall_time_s: f64,
}

/// `summary.json`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    pub seed: u64,
    /// False while the run is still going (or was interrupted).
    pub complete: bool,
    pub paths: u64,
    pub positive: u64,
    pub negative: u64,
    pub by_type: BTreeMap<String, u64>,
    pub by_side: BTreeMap<String, u64>,
    pub batches_attempted: u64,
    pub pairs_found: u64,
    pub wall_time_s: f64,
    pub rollouts_total: u64,
    pub rollouts_search: u64,
    pub rollouts_helpers: u64,
    pub rollouts_recording: u64,
    pub integration_step_s: f64,
    /// CE search rollouts per discovered pair.
    pub ce_rollouts_per_pair: Option<f64>,
    /// Plain Monte Carlo from u with the same rollout budget as the CE search.
    pub monte_carlo: Option<MonteCarloBaseline>,
    pub batches: Vec<BatchSummary>,
    /// `--estimate` result, when asked for.
    pub estimate: Option<super::estimate::Estimate>,
}

impl RunSummary {
    /// Recounts the totals from the path rows.
    pub fn count(&mut self, rows: &[PathRow]) {
        self.paths = rows.len() as u64;
        self.positive = rows.iter().filter(|r| r.label == 1).count() as u64;
        self.negative = self.paths - self.positive;
        self.by_type.clear();
        self.by_side.clear();
        for r in rows {
            *self.by_type.entry(r.path_type.clone()).or_default() += 1;
            *self.by_side.entry(r.side.clone()).or_default() += 1;
        }
    }
}

impl Default for PathRow {
    fn default() -> Self {
        PathRow {
            path_id: 0,
            path_type: String::new(),
            label: 0,
            pair_id: 0,
            batch_id: 0,
            side: String::new(),
            collision_t: None,
            ref_t: 0.0,
            ce_iterations: 0,
            final_cost: 0.0,
            file: String::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn path_table_round_trips_with_contract_types() {
        let dir = tempfile::tempdir().unwrap();
        let rows = vec![
            PathRow {
                path_id: 0,
                path_type: "vanilla".into(),
                label: 0,
                pair_id: 0,
                batch_id: 0,
                side: "left".into(),
                collision_t: None,
                ref_t: 5.0,
                ce_iterations: 3,
                final_cost: -6.0,
                file: frame_file(0),
            },
            PathRow {
                path_id: 1,
                path_type: "perturbed".into(),
                label: 1,
                collision_t: Some(5.0),
                file: frame_file(1),
                ..Default::default()
            },
        ];
        write_paths(dir.path(), &rows).unwrap();
        let f = std::fs::File::open(dir.path().join("paths.parquet")).unwrap();
        let back = ParquetReader::new(f).finish().unwrap();
        assert_eq!(back.height(), 2);
        assert_eq!(back.column("path_id").unwrap().dtype(), &DataType::UInt64);
        assert_eq!(back.column("label").unwrap().dtype(), &DataType::Int64);
        assert_eq!(back.column("collision_t").unwrap().null_count(), 1);
        assert!(std::fs::read_to_string(dir.path().join("paths.csv")).unwrap().starts_with("path_id,path_type,label,pair_id,batch_id,side,collision_t,ref_t,ce_iterations,final_cost,file"));
    }
}
