//! The manifest of a sharded scan (`manifest/part-IIII-of-NNNN.jsonl`): one JSON line per
//! input — location, size, content id, model id, settings id, status, timing — appended and
//! flushed (and synced) only after that input's results are durable, so a killed scan loses at
//! most the inputs in flight. A rerun skips the inputs whose latest line is `ok` with the same
//! content, model and settings.
//!
//! Objects cannot be appended to. In object storage each line is first its own small object,
//! `journal/part-IIII-of-NNNN/SEQ-NONCE.json` (one PUT per input, whatever the shard's size),
//! and the manifest object is written whole only when the shard ends and when a rerun opens it:
//! then the pending lines are folded in, in order, and their objects deleted. So while a shard
//! runs (or after it was killed) its newest lines are under `journal/`, not yet in the manifest.

use crate::out::OutDir;
use crate::StorageError;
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
    /// Every line, for writing the manifest whole (objects).
    lines: Vec<String>,
    /// Objects: the folder of the pending one-line objects, the pending ones (this process's
    /// and those found on opening), the next sequence number and this process's nonce.
    pending_dir: String,
    pending: Vec<String>,
    seq: u64,
    nonce: String,
}

impl Journal {
    /// Opens `rel` under `out` (`manifest/<part>.jsonl`; reading what is there, with any pending
    /// lines of an earlier run folded in), creating it when absent.
    pub fn open(out: &OutDir, rel: &str) -> Result<(Journal, Vec<Entry>), StorageError> {
        let shown = out.shown(rel);
        let text = out
            .get(rel)?
            .map(|b| String::from_utf8_lossy(&b).into_owned())
            .unwrap_or_default();
        let mut entries = parse(&text, &shown)?;
        let part = rel
            .trim_start_matches("manifest/")
            .trim_end_matches(".jsonl");
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos());
        let mut j = Journal {
            out: out.clone(),
            rel: rel.to_string(),
            file: None,
            lines: Vec::new(),
            pending_dir: format!("journal/{part}"),
            pending: Vec::new(),
            seq: 0,
            nonce: format!("{:x}-{nanos:x}", std::process::id()),
        };
        if matches!(out, OutDir::Remote(_)) {
            // Sequence numbers first, so names sort in the order the lines were written. A line
            // already in the manifest (a run killed between writing it whole and deleting the
            // pending objects) is not taken twice.
            let mut names = out.list(&j.pending_dir)?;
            names.sort();
            let known: std::collections::HashSet<String> =
                text.lines().map(str::to_string).collect();
            for name in names {
                let body = out.get(&name)?.unwrap_or_default();
                let body = String::from_utf8_lossy(&body);
                let fresh: String = body
                    .lines()
                    .filter(|l| !known.contains(*l))
                    .map(|l| format!("{l}\n"))
                    .collect();
                entries.extend(parse(&fresh, &out.shown(&name))?);
                let seq = name
                    .rsplit('/')
                    .next()
                    .and_then(|n| n.split('-').next())
                    .and_then(|n| n.parse::<u64>().ok());
                j.seq = j.seq.max(seq.map_or(0, |s| s + 1));
                j.pending.push(name);
            }
        }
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

    /// Appends one line and makes it durable (local: written and synced; objects: one PUT of a
    /// one-line object under `journal/`).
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
                let name = format!("{}/{:010}-{}.json", self.pending_dir, self.seq, self.nonce);
                self.out.put(&name, format!("{line}\n").as_bytes())?;
                self.seq += 1;
                self.pending.push(name);
                self.lines.push(line);
                Ok(())
            }
        }
    }

    /// Replaces the manifest with `entries` (written whole, atomically), then deletes the
    /// pending one-line objects it now holds.
    pub fn rewrite(&mut self, entries: &[Entry]) -> Result<(), StorageError> {
        self.lines = entries
            .iter()
            .map(serde_json::to_string)
            .collect::<Result<_, _>>()
            .map_err(|x| StorageError::new(&self.rel, x))?;
        self.file = None;
        self.flush_whole()?;
        for name in std::mem::take(&mut self.pending) {
            self.out.delete(&name)?;
        }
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
