//! A scan output given to `report` or `sql` — a local folder, a prefix in storage, either in the
//! plain layout (`logs.csv`, `events.parquet`, …) or partitioned by `scan --shard`
//! (`events/part-*.parquet`, `logs/…`, `traces/…`, `summary/….json`) — as a local folder in the
//! plain layout: plain local folders as they are, the others fetched and stacked into a
//! temporary folder. A partitioned output must have every one of its N parts.

use super::input::TempDir;
use super::out::{parquet_frame, OutDir};
use super::StorageError;
use mlcp_frame::io::{write_csv_df, write_parquet_df};
use polars::prelude::*;
use std::path::{Path, PathBuf};

/// A scan output readable as a local folder.
pub struct LocalScan {
    /// The location as the user gave it (shown in reports and the `scan` column).
    pub name: String,
    pub dir: PathBuf,
    _tmp: Option<TempDir>,
}

/// Files of the plain layout, fetched from a prefix when present.
const PLAIN: &[&str] = &[
    "logs.csv",
    "logs.parquet",
    "events.parquet",
    "events.csv",
    "summary.json",
    "traces.parquet",
];

/// Makes `location` a local plain-layout folder.
pub fn localize(location: &str) -> Result<LocalScan, StorageError> {
    let out = OutDir::parse(location)?;
    if let OutDir::Local(p) = &out {
        if !p.join("logs").is_dir() || p.join("logs.csv").is_file() {
            return Ok(LocalScan {
                name: location.to_string(),
                dir: p.clone(),
                _tmp: None,
            });
        }
    }
    let files = out.list("")?;
    let tmp = TempDir::new("scan").map_err(|e| StorageError::new(location, e))?;
    let dir = tmp.path().to_path_buf();
    if files.iter().any(|f| f == "logs.csv") {
        for f in PLAIN.iter().filter(|f| files.iter().any(|x| x == *f)) {
            if let Some(b) = out.get(f)? {
                std::fs::write(dir.join(f), b).map_err(|e| StorageError::new(location, e))?;
            }
        }
    } else {
        stack_parts(&out, &files, &dir)?;
    }
    Ok(LocalScan {
        name: location.to_string(),
        dir,
        _tmp: Some(tmp),
    })
}

/// The part files of one table (`events/part-….parquet`), sorted, and the shard count their
/// names give.
fn parts_of<'a>(files: &'a [String], table: &str, ext: &str) -> Vec<&'a str> {
    let mut v: Vec<&str> = files
        .iter()
        .map(String::as_str)
        .filter(|f| f.starts_with(&format!("{table}/part-")) && f.ends_with(ext))
        .collect();
    v.sort_unstable();
    v
}

/// `part-IIII-of-NNNN` → (I, N).
fn part_numbers(name: &str) -> Option<(u32, u32)> {
    let stem = name.rsplit('/').next()?.strip_prefix("part-")?;
    let stem = stem.split('.').next()?;
    let (i, n) = stem.split_once("-of-")?;
    Some((i.parse().ok()?, n.parse().ok()?))
}

/// Checks that the `logs` parts are exactly shards 0..N of one N.
fn check_complete(out: &OutDir, logs: &[&str]) -> Result<(), StorageError> {
    let shown = out.display();
    let nums: Vec<(u32, u32)> = logs
        .iter()
        .map(|f| {
            part_numbers(f).ok_or_else(|| {
                StorageError::new(&out.shown(f), "not a part file name (part-IIII-of-NNNN)")
            })
        })
        .collect::<Result<_, _>>()?;
    let Some(&(_, n)) = nums.first() else {
        return Err(StorageError::new(
            &shown,
            "not a scan output: no logs.csv, and no logs/part-*.parquet of a sharded scan",
        ));
    };
    if nums.iter().any(|&(_, m)| m != n) {
        return Err(StorageError::new(
            &shown,
            "holds parts of scans split into different numbers of shards",
        ));
    }
    let missing: Vec<String> = (0..n)
        .filter(|i| !nums.iter().any(|&(j, _)| j == *i))
        .map(|i| format!("{i}/{n}"))
        .collect();
    if !missing.is_empty() {
        return Err(StorageError::new(
            &shown,
            format!(
                "shards {} of this sharded scan have not finished (no logs part): run them first",
                missing.join(", ")
            ),
        ));
    }
    Ok(())
}

fn read_parts(out: &OutDir, parts: &[&str]) -> Result<Option<DataFrame>, StorageError> {
    let mut acc: Option<DataFrame> = None;
    for p in parts {
        let bytes = out
            .get(p)?
            .ok_or_else(|| StorageError::new(&out.shown(p), "disappeared while being read"))?;
        let df = parquet_frame(bytes).map_err(|e| StorageError::new(&out.shown(p), e))?;
        match &mut acc {
            None => acc = Some(df),
            Some(a) => {
                a.vstack_mut(&df)
                    .map_err(|e| StorageError::new(&out.shown(p), e))?;
            }
        }
    }
    Ok(acc)
}

/// Stacks a partitioned output's parts into the plain layout in `dir`.
fn stack_parts(out: &OutDir, files: &[String], dir: &Path) -> Result<(), StorageError> {
    let logs = parts_of(files, "logs", ".parquet");
    check_complete(out, &logs)?;
    let write_err = |p: &Path, e: PolarsError| StorageError::new(&p.display().to_string(), e);
    if let Some(df) = read_parts(out, &logs)? {
        let p = dir.join("logs.csv");
        write_csv_df(&df, &p).map_err(|e| write_err(&p, e))?;
        let p = dir.join("logs.parquet");
        write_parquet_df(&df, &p).map_err(|e| write_err(&p, e))?;
    }
    for t in ["events", "traces"] {
        if let Some(df) = read_parts(out, &parts_of(files, t, ".parquet"))? {
            let p = dir.join(format!("{t}.parquet"));
            write_parquet_df(&df, &p).map_err(|e| write_err(&p, e))?;
        }
    }
    let summary = merged_summary(out, &parts_of(files, "summary", ".json"))?;
    let p = dir.join("summary.json");
    std::fs::write(&p, summary.to_string())
        .map_err(|e| StorageError::new(&p.display().to_string(), e))
}

/// One summary for the shards: the first shard's model and settings (every shard must have
/// used the same model and threshold), counts and exposure added up.
fn merged_summary(out: &OutDir, parts: &[&str]) -> Result<serde_json::Value, StorageError> {
    let mut merged: Option<serde_json::Value> = None;
    for p in parts {
        let bytes = out.get(p)?.unwrap_or_default();
        let s: serde_json::Value =
            serde_json::from_slice(&bytes).map_err(|e| StorageError::new(&out.shown(p), e))?;
        let Some(m) = &mut merged else {
            merged = Some(s);
            continue;
        };
        for key in ["scorer", "model_sha256", "threshold"] {
            if m[key] != s[key] {
                return Err(StorageError::new(
                    &out.shown(p),
                    format!("its {key} ({}) differs from the other shards' ({}): rescan it with the same model", s[key], m[key]),
                ));
            }
        }
        for group in ["logs", "events"] {
            if let Some(obj) = s[group].as_object() {
                for (k, v) in obj {
                    let sum = m[group][k].as_u64().unwrap_or(0) + v.as_u64().unwrap_or(0);
                    m[group][k] = sum.into();
                }
            }
        }
        for k in ["duration_h", "distance_km", "driven_h"] {
            let sum = m[k].as_f64().unwrap_or(0.0) + s[k].as_f64().unwrap_or(0.0);
            m[k] = sum.into();
        }
    }
    let mut m =
        merged.ok_or_else(|| StorageError::new(&out.display(), "no summary/part-*.json"))?;
    m["shard"] = serde_json::json!({ "parts": parts.len() });
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn part_names_parse() {
        assert_eq!(
            part_numbers("logs/part-0003-of-0010.parquet"),
            Some((3, 10))
        );
        assert_eq!(part_numbers("summary/part-0000-of-0001.json"), Some((0, 1)));
        assert_eq!(part_numbers("logs/other.parquet"), None);
    }

    #[test]
    fn a_missing_shard_is_named() {
        let out = OutDir::Local(PathBuf::from("/nonexistent/scan"));
        let e = check_complete(
            &out,
            &[
                "logs/part-0000-of-0003.parquet",
                "logs/part-0002-of-0003.parquet",
            ],
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("1/3") && e.contains("/nonexistent/scan"), "{e}");
        let e = check_complete(&out, &[]).unwrap_err().to_string();
        assert!(e.contains("not a scan output"), "{e}");
    }
}
