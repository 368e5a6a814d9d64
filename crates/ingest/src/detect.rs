//! Format detection by content (magic bytes, header row, sibling meta files) and directory walks.

use super::{IngestError, IngestErrorKind, LogFormat};
use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};

/// The 8 magic bytes every MCAP file starts with.
pub const MCAP_MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";
const PARQUET_MAGIC: &[u8; 4] = b"PAR1";

/// A file found under the paths the user gave.
#[derive(Debug)]
pub struct Discovered {
    pub path: PathBuf,
    pub kind: DiscoveredKind,
}

/// What a found file is.
#[derive(Debug)]
pub enum DiscoveredKind {
    /// A log in this format.
    Log(LogFormat),
    /// Not a log (the reason is shown to the user).
    Skipped(String),
    /// Could not be looked at.
    Error(IngestError),
}

/// Detects the format of `path` from its content. `Ok(None)`: readable, but not a log format.
/// Empty files are an error.
pub fn detect(path: &Path) -> Result<Option<LogFormat>, IngestError> {
    let err = |k: IngestErrorKind| IngestError::new(path, k);
    let mut f = File::open(path).map_err(|e| err(e.into()))?;
    let mut head = vec![0u8; 64 * 1024];
    let mut n = 0;
    while n < head.len() {
        let k = f.read(&mut head[n..]).map_err(|e| err(e.into()))?;
        if k == 0 {
            break;
        }
        n += k;
    }
    head.truncate(n);
    detect_head(&head).map_err(err)
}

/// Detects the format from the first bytes of a file (up to 64 KiB; [`detect`] for the
/// rules). Used for objects in storage, of which only this much is fetched to classify them.
pub fn detect_head(head: &[u8]) -> Result<Option<LogFormat>, IngestErrorKind> {
    if head.is_empty() {
        return Err(IngestErrorKind::UnknownFormat("the file is empty".into()));
    }
    if head.starts_with(MCAP_MAGIC) {
        return Ok(Some(LogFormat::Mcap));
    }
    if head.starts_with(PARQUET_MAGIC) {
        return Ok(Some(LogFormat::Parquet));
    }
    if is_commonroad(head) {
        return Ok(Some(LogFormat::CommonRoad));
    }
    let first_line = match head.split(|&b| b == b'\n').next() {
        Some(l) => String::from_utf8_lossy(l)
            .trim()
            .trim_start_matches('\u{feff}')
            .to_string(),
        None => return Ok(None),
    };
    let cols: Vec<&str> = first_line
        .split(',')
        .map(|c| c.trim().trim_matches('"'))
        .collect();
    let has = |name: &str| cols.contains(&name);
    if has("frame") && has("id") && has("xVelocity") && has("x") && has("width") {
        return Ok(Some(LogFormat::Highd));
    }
    if has("t") && has("actor_id") {
        return Ok(Some(LogFormat::Csv));
    }
    Ok(None)
}

/// XML (after an optional BOM, whitespace and `<?xml …?>`/comments) whose first element is
/// `<commonRoad`.
pub fn is_commonroad(head: &[u8]) -> bool {
    let text = String::from_utf8_lossy(head);
    let mut rest = text.trim_start_matches('\u{feff}').trim_start();
    loop {
        if let Some(r) = rest.strip_prefix("<?") {
            match r.find("?>") {
                Some(i) => rest = r[i + 2..].trim_start(),
                None => return false,
            }
        } else if let Some(r) = rest.strip_prefix("<!--") {
            match r.find("-->") {
                Some(i) => rest = r[i + 3..].trim_start(),
                None => return false,
            }
        } else {
            return rest.starts_with("<commonRoad")
                && rest[11..].starts_with(|c: char| c.is_whitespace() || c == '>' || c == '/');
        }
    }
}

/// The recording prefix (`NN`) of a highD companion file (`NN_tracksMeta.csv`,
/// `NN_recordingMeta.csv`), which belongs to `NN_tracks.csv` and is not a log of its own.
pub fn highd_companion_of(path: &Path) -> Option<String> {
    let name = path.file_name()?.to_str()?;
    for suffix in ["_tracksMeta.csv", "_recordingMeta.csv"] {
        if let Some(prefix) = name.strip_suffix(suffix) {
            return Some(prefix.to_string());
        }
    }
    None
}

/// Walks `paths` (files and directories, recursively, in name order) and classifies each file.
pub fn discover(paths: &[PathBuf]) -> Vec<Discovered> {
    let mut out = Vec::new();
    for p in paths {
        walk(p, &mut out);
    }
    out
}

fn walk(path: &Path, out: &mut Vec<Discovered>) {
    let meta = match std::fs::metadata(path) {
        Ok(m) => m,
        Err(e) => {
            out.push(Discovered {
                path: path.to_path_buf(),
                kind: DiscoveredKind::Error(IngestError::new(path, e)),
            });
            return;
        }
    };
    if meta.is_dir() {
        let mut entries: Vec<PathBuf> = match std::fs::read_dir(path) {
            Ok(rd) => rd.filter_map(|e| e.ok().map(|e| e.path())).collect(),
            Err(e) => {
                out.push(Discovered {
                    path: path.to_path_buf(),
                    kind: DiscoveredKind::Error(IngestError::new(path, e)),
                });
                return;
            }
        };
        entries.sort();
        for e in entries {
            walk(&e, out);
        }
        return;
    }
    let kind = if let Some(rec) = highd_companion_of(path) {
        DiscoveredKind::Skipped(format!("part of the highD recording {rec}_tracks.csv"))
    } else {
        match detect(path) {
            Ok(Some(f)) => DiscoveredKind::Log(f),
            Ok(None) => DiscoveredKind::Skipped("not a supported log format".into()),
            Err(e) => DiscoveredKind::Error(e),
        }
    };
    out.push(Discovered {
        path: path.to_path_buf(),
        kind,
    });
}
