//! The manifest of a sharded scan (`manifest/part-IIII-of-NNNN.jsonl`): one JSON line per
//! input — location, size, content id, model id, settings id, status, timing — appended and
//! flushed (and synced) only after that input's results are durable, so a killed scan loses at
//! most the inputs in flight. A rerun skips the inputs whose latest line is `ok` with the same
//! content, model and settings.

use crate::storage::out::OutDir;
use crate::storage::StorageError;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::io::Write;

/// One manifest line.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    pub location: String,
    /// Bytes.
    pub size: u64,
    /// `etag:…` for objects, `xxh3:…` (of the bytes) for local files.
    pub content_id: String,
    /// `sha256:…` of the model's bytes, or `ttc:<S>`.
    pub model_id: String,
    /// xxh3 of the scan and fault settings (threshold, classes, conditioning, …).
    pub settings_id: String,
    /// `ok`, `error` (with `error`) or `skipped` (not a log, with the reason in `error`).
    pub status: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// When the input was started, seconds since the Unix epoch.
    pub started_unix_s: f64,
    /// Seconds spent on it (read, scan, staging).
    pub elapsed_s: f64,
}

impl Entry {
    /// True when this line lets a rerun skip an input with these ids.
    /// (`ok`, or `skipped`: the same bytes are still not a log.)
    pub fn done_with(&self, content_id: &str, model_id: &str, settings_id: &str) -> bool {
        (self.status == "ok" || self.status == "skipped")
            && self.content_id == content_id
            && self.model_id == model_id
            && self.settings_id == settings_id
    }
}

/// Parses a manifest; a bad line is an error naming the file and the line.
pub fn parse(text: &str, shown: &str) -> Result<Vec<Entry>, StorageError> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        match serde_json::from_str::<Entry>(line) {
            Ok(e) => out.push(e),
            // The last line of a killed writer may be cut off: it was never acknowledged.
            Err(_) if i + 1 == text.lines().count() && !text.ends_with('\n') => {}
            Err(e) => {
                return Err(StorageError::new(
                    shown,
                    format!("line {}: not a manifest entry: {e}", i + 1),
                ))
            }
        }
    }
    Ok(out)
}

/// The latest entry of each location.
pub fn latest(entries: &[Entry]) -> HashMap<String, Entry> {
    let mut m = HashMap::with_capacity(entries.len());
    for e in entries {
        m.insert(e.location.clone(), e.clone());
    }
    m
}

/// An open manifest that lines are appended to.
pub struct Journal {
    out: OutDir,
    rel: String,
    /// Local: the file, opened for appending.
    file: Option<std::fs::File>,
    /// Objects cannot be appended to: the whole manifest is written again after each line.
    lines: Vec<String>,
}

impl Journal {
    /// Opens `rel` under `out` (reading what is there), creating it when absent.
    pub fn open(out: &OutDir, rel: &str) -> Result<(Journal, Vec<Entry>), StorageError> {
        let shown = out.shown(rel);
        let text = out
            .get(rel)?
            .map(|b| String::from_utf8_lossy(&b).into_owned())
            .unwrap_or_default();
        let entries = parse(&text, &shown)?;
        let mut j = Journal {
            out: out.clone(),
            rel: rel.to_string(),
            file: None,
            lines: Vec::new(),
        };
        // Rewritten from what parsed, so a cut-off last line does not run into the next one.
        j.rewrite(&entries)?;
        Ok((j, entries))
    }

    fn open_local(&mut self) -> Result<(), StorageError> {
        if let OutDir::Local(dir) = &self.out {
            let path = dir.join(&self.rel);
            let f = std::fs::OpenOptions::new()
                .append(true)
                .create(true)
                .open(&path)
                .map_err(|e| StorageError::new(&path.display().to_string(), e))?;
            self.file = Some(f);
        }
        Ok(())
    }

    /// Appends one line and makes it durable (local: written and synced; objects: the manifest
    /// is written whole).
    pub fn append(&mut self, e: &Entry) -> Result<(), StorageError> {
        let line = serde_json::to_string(e).map_err(|x| StorageError::new(&self.rel, x))?;
        match &mut self.file {
            Some(f) => {
                let shown = self.out.shown(&self.rel);
                f.write_all(format!("{line}\n").as_bytes())
                    .and_then(|_| f.sync_data())
                    .map_err(|x| StorageError::new(&shown, x))
            }
            None => {
                self.lines.push(line);
                self.flush_whole()
            }
        }
    }

    /// Replaces the manifest with `entries` (written whole, atomically).
    pub fn rewrite(&mut self, entries: &[Entry]) -> Result<(), StorageError> {
        self.lines = entries
            .iter()
            .map(serde_json::to_string)
            .collect::<Result<_, _>>()
            .map_err(|x| StorageError::new(&self.rel, x))?;
        self.file = None;
        self.flush_whole()?;
        self.open_local()
    }

    fn flush_whole(&self) -> Result<(), StorageError> {
        let mut text = self.lines.join("\n");
        if !text.is_empty() {
            text.push('\n');
        }
        self.out.put(&self.rel, text.as_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(loc: &str, status: &str) -> Entry {
        Entry {
            location: loc.into(),
            size: 10,
            content_id: "xxh3:1".into(),
            model_id: "ttc:2.5".into(),
            settings_id: "s".into(),
            status: status.into(),
            error: None,
            started_unix_s: 1.0,
            elapsed_s: 0.5,
        }
    }

    #[test]
    fn lines_are_appended_durably_and_read_back() {
        let dir = std::env::temp_dir().join(format!("mlcp-manifest-{}", std::process::id()));
        let out = OutDir::Local(dir.clone());
        let (mut j, old) = Journal::open(&out, "manifest/part-0000-of-0001.jsonl").unwrap();
        assert!(old.is_empty());
        j.append(&entry("a", "ok")).unwrap();
        j.append(&entry("b", "error")).unwrap();
        drop(j);
        let (_, back) = Journal::open(&out, "manifest/part-0000-of-0001.jsonl").unwrap();
        assert_eq!(back, vec![entry("a", "ok"), entry("b", "error")]);
        let l = latest(&back);
        assert!(l["a"].done_with("xxh3:1", "ttc:2.5", "s"));
        assert!(!l["a"].done_with("xxh3:2", "ttc:2.5", "s"));
        assert!(!l["a"].done_with("xxh3:1", "sha256:x", "s"));
        assert!(!l["b"].done_with("xxh3:1", "ttc:2.5", "s"));
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn a_cut_off_last_line_is_dropped_and_a_bad_middle_line_named() {
        let good = serde_json::to_string(&entry("a", "ok")).unwrap();
        let text = format!("{good}\n{{\"location\":\"b\",\"si");
        assert_eq!(parse(&text, "m.jsonl").unwrap(), vec![entry("a", "ok")]);
        let bad = format!("{good}\nnot json\n{good}\n");
        let e = parse(&bad, "m.jsonl").unwrap_err().to_string();
        assert!(e.contains("m.jsonl") && e.contains("line 2"), "{e}");
    }
}
