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

/// How [`write_csv_df`] writes a timestamp: RFC 3339 in UTC with nanoseconds and a `Z`
/// (every timestamp our tables hold is UTC).
pub const CSV_DATETIME_FORMAT: &str = "%Y-%m-%dT%H:%M:%S%.9fZ";

/// Writes any data frame as CSV with a header row to `path`; timestamps as
/// [`CSV_DATETIME_FORMAT`].
pub fn write_csv_df(df: &DataFrame, path: &Path) -> PolarsResult<()> {
    let mut file = File::create(path)?;
    let mut df = df.clone();
    CsvWriter::new(&mut file)
        .include_header(true)
        .with_datetime_format(Some(CSV_DATETIME_FORMAT.into()))
        .finish(&mut df)
}

/// Writes the frame to `path` in `format`.
pub fn write(frame: &TrajectoryFrame, path: &Path, format: TableFormat) -> PolarsResult<()> {
    match format {
        TableFormat::Parquet => write_parquet_df(frame.df(), path),
        TableFormat::Csv => write_csv_df(frame.df(), path),
    }
}

#[cfg(test)]
mod datetime_tests {
    use super::*;

    #[test]
    fn utc_timestamps_write_as_rfc3339_text_and_as_parquet_timestamps() {
        let dir = tempfile::tempdir().unwrap();
        let ns: Vec<Option<i64>> = vec![Some(1_766_620_800_123_456_789), None];
        let s = Series::new("start_time".into(), ns.clone())
            .cast(&DataType::Datetime(
                TimeUnit::Nanoseconds,
                Some(TimeZone::UTC),
            ))
            .unwrap();
        let df = DataFrame::new_infer_height(vec![s.into()]).unwrap();
        write_csv_df(&df, &dir.path().join("t.csv")).unwrap();
        let text = std::fs::read_to_string(dir.path().join("t.csv")).unwrap();
        assert_eq!(text, "start_time\n2025-12-25T00:00:00.123456789Z\n\n");
        write_parquet_df(&df, &dir.path().join("t.parquet")).unwrap();
        let back = ParquetReader::new(File::open(dir.path().join("t.parquet")).unwrap())
            .finish()
            .unwrap();
        let col = back.column("start_time").unwrap();
        assert_eq!(
            col.dtype(),
            &DataType::Datetime(TimeUnit::Nanoseconds, Some(TimeZone::UTC))
        );
        let got: Vec<Option<i64>> = col
            .cast(&DataType::Int64)
            .unwrap()
            .i64()
            .unwrap()
            .iter()
            .collect();
        assert_eq!(got, ns);
    }
}
