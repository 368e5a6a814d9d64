//! Grouping logs: by the folder a log lies in, by the scan folder it came from, or by a field of
//! a metadata CSV that maps logs to vehicles, operators, … (`--meta FILE --group-by FIELD`).
//!
//! The metadata CSV has a `log` column and any others. A log matches the row whose `log` equals
//! its path as the scan wrote it, or the longest row whose `log` is a trailing part of that path
//! at a `/` boundary (`csv/a.csv` and `a.csv` both match `fleet/csv/a.csv`). Logs without a row
//! are grouped as [`UNMAPPED`].

use super::load::read_csv_text;
use super::load::Cols;
use super::ReportError;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The group of a log that has no row in the metadata CSV.
pub const UNMAPPED: &str = "(not in --meta)";
/// The group of a log whose metadata field is empty.
pub const EMPTY: &str = "(empty)";

/// The metadata CSV: one row of fields per log key.
#[derive(Clone, Debug, Default)]
pub struct Meta {
    pub path: PathBuf,
    pub fields: Vec<String>,
    rows: HashMap<String, Vec<String>>,
}

impl Meta {
    /// Reads the CSV (every column as text; `log` is required and unique).
    pub fn load(path: &Path) -> Result<Meta, ReportError> {
        let bad = |message: String| ReportError::Meta {
            path: path.to_path_buf(),
            message,
        };
        if !path.is_file() {
            return Err(bad("no such file".into()));
        }
        let df = read_csv_text(path).map_err(|e| bad(e.to_string()))?;
        let c = Cols { df: &df, path };
        let logs = c
            .strs("log", true)
            .map_err(|_| bad("needs a `log` column".into()))?;
        let fields: Vec<String> = df
            .get_column_names()
            .iter()
            .map(|s| s.to_string())
            .filter(|s| s != "log")
            .collect();
        let cols: Vec<Vec<Option<String>>> = fields
            .iter()
            .map(|f| c.strs(f, true))
            .collect::<Result<_, _>>()?;
        let mut rows = HashMap::new();
        for (i, log) in logs.into_iter().enumerate() {
            let key = log
                .map(|s| s.trim().trim_start_matches("./").to_string())
                .filter(|s| !s.is_empty())
                .ok_or_else(|| bad(format!("row {}: empty `log`", i + 1)))?;
            let vals = cols.iter().map(|c| c[i].clone().unwrap_or_default());
            if rows.insert(key.clone(), vals.collect()).is_some() {
                return Err(bad(format!("log `{key}` appears twice")));
            }
        }
        Ok(Meta {
            path: path.to_path_buf(),
            fields,
            rows,
        })
    }

    /// The row of `log`: exact path, else the longest matching trailing part.
    pub fn lookup(&self, log: &str) -> Option<&[String]> {
        let log = log.trim_start_matches("./");
        if let Some(r) = self.rows.get(log) {
            return Some(r);
        }
        log.match_indices('/')
            .find_map(|(i, _)| self.rows.get(&log[i + 1..]))
            .map(Vec::as_slice)
    }

    /// The column index of `field`.
    pub fn field(&self, field: &str) -> Option<usize> {
        self.fields.iter().position(|f| f == field)
    }
}

/// How logs are grouped.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum GroupBy {
    /// The folder the log lies in.
    Folder,
    /// The scan folder the log was read from.
    Scan,
    /// A field of the metadata CSV (its column index).
    Meta { field: String, index: usize },
}

impl GroupBy {
    /// `folder`, `scan`, or a column of `meta`.
    pub fn parse(field: &str, meta: Option<&Meta>) -> Result<GroupBy, ReportError> {
        match (field, meta) {
            ("folder", _) => Ok(GroupBy::Folder),
            ("scan", _) => Ok(GroupBy::Scan),
            (_, Some(m)) => m
                .field(field)
                .map(|index| GroupBy::Meta {
                    field: field.to_string(),
                    index,
                })
                .ok_or_else(|| ReportError::GroupBy {
                    field: field.to_string(),
                    message: format!(
                        "not a column of --meta {} (columns: {}; or use `folder` or `scan`)",
                        m.path.display(),
                        m.fields.join(", ")
                    ),
                }),
            (_, None) => Err(ReportError::GroupBy {
                field: field.to_string(),
                message: "use `folder`, `scan`, or a column of a --meta FILE.csv".into(),
            }),
        }
    }

    /// A short name for the report.
    pub fn name(&self) -> &str {
        match self {
            GroupBy::Folder => "folder",
            GroupBy::Scan => "scan",
            GroupBy::Meta { field, .. } => field,
        }
    }

    /// The group of `log` from scan folder `scan_dir`.
    pub fn group_of(&self, scan_dir: &str, log: &str, meta: Option<&Meta>) -> String {
        match self {
            GroupBy::Folder => match Path::new(log).parent() {
                Some(p) if !p.as_os_str().is_empty() => p.display().to_string(),
                _ => ".".into(),
            },
            GroupBy::Scan => scan_dir.to_string(),
            GroupBy::Meta { index, .. } => match meta.and_then(|m| m.lookup(log)) {
                None => UNMAPPED.into(),
                Some(row) => match row.get(*index).map(|s| s.trim()) {
                    Some(v) if !v.is_empty() => v.to_string(),
                    _ => EMPTY.into(),
                },
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn meta(text: &str) -> Result<Meta, ReportError> {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("meta.csv");
        std::fs::write(&p, text).unwrap();
        Meta::load(&p)
    }

    #[test]
    fn meta_fields_match_by_path_or_trailing_part() {
        let m = meta("log,vehicle,operator\nfleet/a.csv,V1,acme\nb.mcap,V2,\ncsv/a.csv,V3,x\n")
            .unwrap();
        let by = GroupBy::parse("vehicle", Some(&m)).unwrap();
        assert_eq!(by.group_of("s", "fleet/a.csv", Some(&m)), "V1");
        assert_eq!(by.group_of("s", "./fleet/a.csv", Some(&m)), "V1");
        assert_eq!(by.group_of("s", "x/y/b.mcap", Some(&m)), "V2");
        // The longest trailing part wins.
        assert_eq!(by.group_of("s", "root/csv/a.csv", Some(&m)), "V3");
        assert_eq!(by.group_of("s", "nob.mcap", Some(&m)), UNMAPPED);
        let op = GroupBy::parse("operator", Some(&m)).unwrap();
        assert_eq!(op.group_of("s", "b.mcap", Some(&m)), EMPTY);
    }

    #[test]
    fn folder_and_scan_groups() {
        assert_eq!(
            GroupBy::Folder.group_of("s", "logs/v1/a.mcap", None),
            "logs/v1"
        );
        assert_eq!(GroupBy::Folder.group_of("s", "a.mcap", None), ".");
        assert_eq!(GroupBy::Scan.group_of("scan1", "a.mcap", None), "scan1");
    }

    #[test]
    fn bad_meta_and_fields_are_errors() {
        assert!(matches!(
            meta("vehicle\nV1\n"),
            Err(ReportError::Meta { .. })
        ));
        let e = meta("log,v\na,1\na,2\n").unwrap_err().to_string();
        assert!(e.contains("appears twice"), "{e}");
        let m = meta("log,vehicle\na,1\n").unwrap();
        let e = GroupBy::parse("driver", Some(&m)).unwrap_err().to_string();
        assert!(e.contains("driver") && e.contains("vehicle"), "{e}");
        assert!(GroupBy::parse("vehicle", None).is_err());
        assert!(Meta::load(Path::new("/nonexistent/meta.csv")).is_err());
    }
}
