//! The external validation corpus (`validation/sumo/`, built by `scripts/sumo/build_corpus.py`):
//! its `truth.csv` (one row per log: split, family, kind, contact time and pair, lane changer,
//! smallest gap) and the logs themselves, read with the ordinary ingest path.

use crate::error::{bail, Context, EvalError};
use mlcp_frame::TrajectoryFrame;
use mlcp_ingest::{read_log, ReadOptions};
use mlcp_scan::evaluate::KnownTruth;
use rayon::prelude::*;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Which part of the corpus to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Part {
    /// The part kept for final numbers only.
    Reported,
    /// The small part that may be used to choose thresholds.
    Validation,
    /// Both parts.
    All,
}

impl Part {
    fn admits(self, split: &str) -> bool {
        match self {
            Part::All => true,
            Part::Reported => split == "reported",
            Part::Validation => split == "validation",
        }
    }
}

/// Which of the two formats each log is read from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum CorpusFormat {
    Csv,
    Mcap,
}

/// One row of `truth.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct TruthRow {
    pub log: String,
    pub mcap: String,
    pub split: String,
    /// `cut_in`, `cut_in_brake`, `pushed_cut_in`, `ego_rear_end` or `ordinary`.
    pub family: String,
    /// `collision`, `near_miss` or `ordinary`.
    pub kind: String,
    pub ego_id: u64,
    /// The colliding pair and first contact (s since the log's first sample).
    pub collision: Option<(u64, u64, f64)>,
    pub lane_changer_id: Option<u64>,
    pub min_gap_m: Option<f64>,
}

impl TruthRow {
    /// The truth as the scan evaluator takes it (ordinary traffic counts as `safe`).
    pub fn known(&self) -> KnownTruth {
        let kind = match self.kind.as_str() {
            "ordinary" => "safe".to_string(),
            "near_miss" => "near_miss".to_string(),
            _ => self.family.clone(),
        };
        KnownTruth {
            kind,
            collision: self.collision,
            at_fault_id: None,
        }
    }
}

fn field<'a>(cols: &HashMap<&str, usize>, cells: &[&'a str], name: &str) -> &'a str {
    cols.get(name)
        .and_then(|&i| cells.get(i))
        .copied()
        .unwrap_or("")
}

fn parse_row(cols: &HashMap<&str, usize>, line: &str) -> Result<TruthRow, EvalError> {
    let cells: Vec<&str> = line.split(',').collect();
    let f = |n: &str| field(cols, &cells, n);
    let opt_f64 = |n: &str| -> Result<Option<f64>, EvalError> {
        let v = f(n);
        if v.is_empty() {
            return Ok(None);
        }
        let x: f64 = v
            .parse()
            .with_context(|| format!("`{n}` = `{v}` is not a number"))?;
        Ok(Some(x))
    };
    let id = |v: &str, n: &str| -> Result<u64, EvalError> {
        v.parse()
            .with_context(|| format!("`{n}` = `{v}` is not an actor id"))
    };
    let collision = match (f("collision_ids"), opt_f64("collision_t")?) {
        ("", None) => None,
        (ids, Some(t)) => {
            let (a, b) = ids
                .split_once('-')
                .with_context(|| format!("`collision_ids` = `{ids}` is not `A-B`"))?;
            Some((id(a, "collision_ids")?, id(b, "collision_ids")?, t))
        }
        (ids, None) => bail!("`collision_ids` = `{ids}` without a `collision_t`"),
    };
    let lane_changer_id = match f("lane_changer_id") {
        "" => None,
        v => Some(id(v, "lane_changer_id")?),
    };
    let row = TruthRow {
        log: f("log").to_string(),
        mcap: f("mcap").to_string(),
        split: f("split").to_string(),
        family: f("family").to_string(),
        kind: f("kind").to_string(),
        ego_id: id(f("ego_id"), "ego_id")?,
        collision,
        lane_changer_id,
        min_gap_m: opt_f64("min_gap_m")?,
    };
    if row.log.is_empty() || row.family.is_empty() {
        bail!("empty `log` or `family`");
    }
    if !["collision", "near_miss", "ordinary"].contains(&row.kind.as_str()) {
        bail!(
            "`kind` = `{}` is not collision, near_miss or ordinary",
            row.kind
        );
    }
    if (row.kind == "collision") != row.collision.is_some() {
        bail!("a collision row needs collision_t and collision_ids, and only it");
    }
    Ok(row)
}

/// Parses `truth.csv` text; `path` names the file in errors.
pub fn parse_truth(text: &str, path: &Path) -> Result<Vec<TruthRow>, EvalError> {
    let mut lines = text.lines();
    let header = lines
        .next()
        .with_context(|| format!("{}: empty file", path.display()))?;
    let cols: HashMap<&str, usize> = header.split(',').enumerate().map(|(i, c)| (c, i)).collect();
    for need in [
        "log",
        "mcap",
        "split",
        "family",
        "kind",
        "ego_id",
        "collision_t",
        "collision_ids",
    ] {
        if !cols.contains_key(need) {
            bail!("{}: missing column `{need}`", path.display());
        }
    }
    lines
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            parse_row(&cols, l).with_context(|| format!("{}: row {}", path.display(), i + 2))
        })
        .collect()
}

/// One corpus log, read.
pub struct CorpusLog {
    pub path: PathBuf,
    pub truth: TruthRow,
    pub frame: TrajectoryFrame,
}

/// Reads `dir/truth.csv` and every log of `part` in `format` (in parallel).
pub fn load(dir: &Path, part: Part, format: CorpusFormat) -> Result<Vec<CorpusLog>, EvalError> {
    let tp = dir.join("truth.csv");
    let text = std::fs::read_to_string(&tp).with_context(|| {
        format!(
            "cannot read {} (build the corpus with scripts/sumo/build_corpus.py)",
            tp.display()
        )
    })?;
    let rows: Vec<TruthRow> = parse_truth(&text, &tp)?
        .into_iter()
        .filter(|r| part.admits(&r.split))
        .collect();
    if rows.is_empty() {
        bail!("{}: no logs in the {part:?} part", tp.display());
    }
    rows.into_par_iter()
        .map(|truth| {
            let rel = match format {
                CorpusFormat::Csv => &truth.log,
                CorpusFormat::Mcap => &truth.mcap,
            };
            let path = dir.join(rel);
            let log = read_log(&path, &ReadOptions::default())
                .with_context(|| format!("corpus log {}", path.display()))?;
            Ok(CorpusLog {
                path,
                truth,
                frame: log.frame,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEAD: &str =
        "log,mcap,split,family,kind,ego_id,collision_t,collision_ids,lane_changer_id,min_gap_m\n";

    #[test]
    fn parses_rows_and_maps_kinds() {
        let text = format!(
            "{HEAD}r/csv/a.csv,r/mcap/a.mcap,reported,cut_in,collision,0,9.880,0-1,1,0.000\n\
             r/csv/b.csv,r/mcap/b.mcap,validation,ego_rear_end,near_miss,0,,,,0.627\n\
             r/csv/c.csv,r/mcap/c.mcap,reported,ordinary,ordinary,0,,,,3.1\n"
        );
        let rows = parse_truth(&text, Path::new("truth.csv")).unwrap();
        assert_eq!(rows.len(), 3);
        assert_eq!(rows[0].collision, Some((0, 1, 9.88)));
        assert_eq!(rows[0].lane_changer_id, Some(1));
        assert_eq!(rows[0].known().kind, "cut_in");
        assert_eq!(rows[1].known().kind, "near_miss");
        assert_eq!(rows[1].min_gap_m, Some(0.627));
        assert_eq!(rows[2].known().kind, "safe");
        assert!(Part::Reported.admits("reported") && !Part::Reported.admits("validation"));
    }

    #[test]
    fn bad_rows_name_the_file_row_and_field() {
        let text = format!("{HEAD}a.csv,a.mcap,reported,cut_in,collision,0,x,0-1,1,0\n");
        let e = format!("{:#}", parse_truth(&text, Path::new("t.csv")).unwrap_err());
        assert!(
            e.contains("t.csv: row 2") && e.contains("collision_t"),
            "{e}"
        );
        let text = format!("{HEAD}a.csv,a.mcap,reported,cut_in,collision,0,,,1,0\n");
        let e = format!("{:#}", parse_truth(&text, Path::new("t.csv")).unwrap_err());
        assert!(e.contains("needs collision_t"), "{e}");
        let e = format!(
            "{:#}",
            parse_truth("log,kind\n", Path::new("t.csv")).unwrap_err()
        );
        assert!(e.contains("missing column"), "{e}");
    }
}
