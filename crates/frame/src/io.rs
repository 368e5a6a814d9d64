//! Writing canonical frames as Parquet and CSV (reading, with lenient column handling, is
//! [`mlcp_ingest::table`]).

use super::TrajectoryFrame;
use polars::prelude::*;
use std::fs::File;
use std::path::Path;

/// Table formats a frame can be written as.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TableFormat {
    Parquet,
    Csv,
}

impl TableFormat {
    /// From a file name's extension (`.parquet`/`.pq`, `.csv`).
    pub fn from_path(path: &Path) -> Option<TableFormat> {
        match path.extension()?.to_str()?.to_ascii_lowercase().as_str() {
            "parquet" | "pq" => Some(TableFormat::Parquet),
            "csv" => Some(TableFormat::Csv),
            _ => None,
        }
    }
}

/// Writes any data frame as Parquet (zstd) to `path`.
pub fn write_parquet_df(df: &DataFrame, path: &Path) -> PolarsResult<()> {
    let file = File::create(path)?;
    let mut df = df.clone();
    ParquetWriter::new(file)
        .with_compression(ParquetCompression::Zstd(None))
        .finish(&mut df)?;
    Ok(())
}

/// Writes any data frame as CSV with a header row to `path`.
pub fn write_csv_df(df: &DataFrame, path: &Path) -> PolarsResult<()> {
    let mut file = File::create(path)?;
    let mut df = df.clone();
    CsvWriter::new(&mut file)
        .include_header(true)
        .finish(&mut df)
}

/// Writes the frame to `path` in `format`.
pub fn write(frame: &TrajectoryFrame, path: &Path, format: TableFormat) -> PolarsResult<()> {
    match format {
        TableFormat::Parquet => write_parquet_df(frame.df(), path),
        TableFormat::Csv => write_csv_df(frame.df(), path),
    }
}
