//! `mlcp-audit ls`: the inputs under local paths and object-store prefixes as `scan` lists them
//! (same walk, same order, same deduplication), optionally one shard's share: what a fleet
//! driver (`deploy/ray/driver.py`) counts before it fans shards out, without reading any log.

use super::{Ctx, Outcome};
use mlcp_storage::input::{list_inputs, Input, Kind};
use mlcp_storage::shard::{shard_of, Shard};
use std::collections::HashSet;
use std::io::Write;

/// Arguments of `mlcp-audit ls`.
#[derive(Debug, clap::Args)]
pub struct LsArgs {
    /// Log files, folders, or object-store locations and prefixes (s3://, gs://, az://,
    /// http(s)://), as `scan` takes them.
    #[arg(required = true)]
    pub paths: Vec<String>,
    /// Only the inputs that `scan --shard I/N` takes.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<Shard>,
    /// Say what each input is (a log format, skipped, or an error). Free for local files; an
    /// object's first bytes are fetched to tell its format.
    #[arg(long)]
    pub classify: bool,
    /// One JSON object per line: location, size, etag, shard (with --shard), kind, reason.
    #[arg(long)]
    pub json: bool,
}

/// One listed input, as printed.
#[derive(Debug, PartialEq, serde::Serialize)]
struct Row {
    location: String,
    size: u64,
    #[serde(skip_serializing_if = "Option::is_none")]
    etag: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    shard: Option<u32>,
    /// `mcap`, `csv`, … for a log; `skipped`; `error`; `unclassified` (an object, without
    /// `--classify`).
    kind: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    reason: Option<String>,
}

pub fn run(_ctx: &Ctx, args: &LsArgs) -> anyhow::Result<Outcome> {
    let rows = rows(list_inputs(&args.paths)?, args.shard, args.classify);
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    for r in &rows {
        if args.json {
            writeln!(out, "{}", serde_json::to_string(r)?)?;
        } else {
            let why = r
                .reason
                .as_deref()
                .map(|w| format!("\t{w}"))
                .unwrap_or_default();
            writeln!(out, "{}\t{}\t{}{why}", r.location, r.size, r.kind)?;
        }
    }
    out.flush()?;
    let errors = rows.iter().any(|r| r.kind == "error");
    Ok(Outcome {
        findings: false,
        input_errors: errors,
    })
}

/// The inputs `scan` would take, each location once, in listing order.
fn rows(inputs: Vec<Input>, shard: Option<Shard>, classify: bool) -> Vec<Row> {
    let mut seen = HashSet::new();
    inputs
        .into_iter()
        .filter(|i| shard.is_none_or(|s| s.takes(&i.name)) && seen.insert(i.name.clone()))
        .map(|i| {
            let kind = match (&i.kind, classify) {
                (Some(k), _) => Some(k.clone()),
                (None, true) => Some(i.classify()),
                (None, false) => None,
            };
            let (kind, reason) = match kind {
                Some(Kind::Log(f)) => (f.as_str().to_string(), None),
                Some(Kind::Skipped(why)) => ("skipped".to_string(), Some(why)),
                Some(Kind::Error(why)) => ("error".to_string(), Some(why)),
                None => ("unclassified".to_string(), None),
            };
            Row {
                shard: shard.map(|s| shard_of(&i.name, s.count)),
                location: i.name,
                size: i.size,
                etag: i.etag,
                kind,
                reason,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn sumo_csv() -> Vec<String> {
        let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("validation/sumo");
        ["validation/csv", "reported/csv"]
            .iter()
            .map(|p| root.join(p).to_string_lossy().to_string())
            .collect()
    }

    #[test]
    fn shards_split_the_listing_exactly_and_classify_locals_for_free() {
        let all = rows(list_inputs(&sumo_csv()).unwrap(), None, false);
        assert_eq!(all.len(), 104, "the SUMO corpus's CSV logs");
        assert!(
            all.iter().all(|r| r.kind == "csv" && r.size > 0),
            "{:?}",
            all[0]
        );
        let mut union: Vec<String> = Vec::new();
        for index in 0..3 {
            let s = Shard { index, count: 3 };
            let part = rows(list_inputs(&sumo_csv()).unwrap(), Some(s), false);
            assert!(part.iter().all(|r| r.shard == Some(index)));
            union.extend(part.into_iter().map(|r| r.location));
        }
        union.sort();
        let mut names: Vec<String> = all.into_iter().map(|r| r.location).collect();
        names.sort();
        assert_eq!(union, names, "3 shards list every input exactly once");
    }

    #[test]
    fn a_location_given_twice_is_listed_once() {
        let mut twice = sumo_csv();
        twice.push(twice[0].clone());
        assert_eq!(rows(list_inputs(&twice).unwrap(), None, false).len(), 104);
    }

    #[test]
    fn a_missing_path_is_an_error_row_naming_it() {
        let missing = "/nonexistent/mlcp-ls-test".to_string();
        let r = rows(
            list_inputs(std::slice::from_ref(&missing)).unwrap(),
            None,
            true,
        );
        assert_eq!(r.len(), 1);
        assert_eq!(r[0].kind, "error");
        assert!(r[0].location.contains("mlcp-ls-test"), "{:?}", r[0]);
    }
}
