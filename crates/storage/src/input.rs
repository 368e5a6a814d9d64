//! The inputs under the locations a command is given — local files (walked and classified as
//! [`mlcp_ingest::discover`] does) and objects (listed; classified from their first 64 KiB
//! when asked) — and reading one into a [`Log`]: MCAP objects by ranged requests, other
//! objects (and a highD recording's companion files) fetched into a temporary folder.

use super::remote::{RangedObject, Remote};
use super::{Location, StorageError};
use mlcp_ingest::detect::{detect_head, highd_companion_of, DiscoveredKind};
use mlcp_ingest::mcap_ranged::read_ranged;
use mlcp_ingest::{discover, read_log, IngestError, IngestErrorKind, Log, LogFormat, ReadOptions};
use std::io::Read;
use std::path::{Path, PathBuf};

/// Bytes read to tell an object's format: first these, then (when they do not tell) up to
/// [`HEAD_BYTES`], as much as [`mlcp_ingest::detect`] reads of a local file.
const FIRST_BYTES: u64 = 4 * 1024;
const HEAD_BYTES: u64 = 64 * 1024;

/// Where an input's bytes are.
#[derive(Clone, Debug)]
pub enum Source {
    Local(PathBuf),
    Remote(Remote),
}

/// What an input is.
#[derive(Clone, Debug, PartialEq)]
pub enum Kind {
    Log(LogFormat),
    /// Not a log (the reason is shown to the user).
    Skipped(String),
    /// Could not be looked at (the reason names no credential).
    Error(String),
}

/// One input: a file or an object.
#[derive(Clone, Debug)]
pub struct Input {
    /// The location as reported: a local path as walked, or `scheme://bucket/key`.
    pub name: String,
    pub source: Source,
    /// Size in bytes (0 when unknown).
    pub size: u64,
    /// The object's ETag (objects only).
    pub etag: Option<String>,
    /// Known for local files and errors; objects are classified by [`Input::classify`].
    pub kind: Option<Kind>,
}

/// Every input under `locations`, in order (each location's files in name order). A local
/// path that cannot be read is an error input (as `scan` always had it); an object location
/// that cannot be listed (unknown bucket, missing credentials) is an error naming it.
pub fn list_inputs(locations: &[String]) -> Result<Vec<Input>, StorageError> {
    let mut out = Vec::new();
    for loc in locations {
        match Location::parse(loc)? {
            Location::Local(p) => out.extend(local_inputs(&p)),
            Location::Remote(r) => {
                let objs = r.objects()?;
                out.extend(objs.into_iter().map(|m| {
                    let obj = r.with_key(m.location.as_ref());
                    Input {
                        name: obj.display(),
                        source: Source::Remote(obj),
                        size: m.size,
                        etag: m.e_tag,
                        kind: None,
                    }
                }))
            }
        }
    }
    Ok(out)
}

fn local_inputs(path: &Path) -> Vec<Input> {
    discover(&[path.to_path_buf()])
        .into_iter()
        .map(|d| {
            let kind = match d.kind {
                DiscoveredKind::Log(f) => Kind::Log(f),
                DiscoveredKind::Skipped(why) => Kind::Skipped(why),
                DiscoveredKind::Error(e) => Kind::Error(e.kind.to_string()),
            };
            Input {
                name: d.path.display().to_string(),
                size: std::fs::metadata(&d.path).map_or(0, |m| m.len()),
                source: Source::Local(d.path),
                etag: None,
                kind: Some(kind),
            }
        })
        .collect()
}

impl Input {
    /// What the input is: known already for local files, else from the object's name (highD
    /// companions) and its first 64 KiB.
    pub fn classify(&self) -> Kind {
        if let Some(k) = &self.kind {
            return k.clone();
        }
        let Source::Remote(r) = &self.source else {
            return Kind::Error("not classified".into());
        };
        if let Some(rec) = highd_companion_of(Path::new(r.key())) {
            return Kind::Skipped(format!("part of the highD recording {rec}_tracks.csv"));
        }
        if self.size == 0 {
            return Kind::Error(
                IngestErrorKind::UnknownFormat("the file is empty".into()).to_string(),
            );
        }
        // The first 4 KiB tell most formats (magic bytes, a header row); 64 KiB otherwise.
        let mut found = Ok(None);
        for n in [FIRST_BYTES, HEAD_BYTES] {
            let head = match r.get_range(0..self.size.min(n)) {
                Ok(h) => h,
                Err(e) => return Kind::Error(e.message),
            };
            found = detect_head(&head);
            if !matches!(found, Ok(None)) || self.size <= n {
                break;
            }
        }
        match found {
            Ok(Some(f)) => Kind::Log(f),
            Ok(None) => Kind::Skipped("not a supported log format".into()),
            Err(e) => Kind::Error(e.to_string()),
        }
    }

    /// What identifies this input's content: the ETag of an object (else its size), the xxh3
    /// hash of a local file's bytes.
    pub fn content_id(&self) -> Result<String, String> {
        match &self.source {
            Source::Remote(_) => Ok(match &self.etag {
                Some(e) => format!("etag:{}", e.trim_matches('"')),
                None => format!("size:{}", self.size),
            }),
            Source::Local(p) => hash_file(p)
                .map(|h| format!("xxh3:{h:032x}"))
                .map_err(|e| format!("{}: {e}", p.display())),
        }
    }

    /// Reads the log.
    pub fn read(&self, opts: &ReadOptions) -> Result<Log, IngestError> {
        let name = Path::new(&self.name);
        match &self.source {
            Source::Local(p) => read_log(p, opts),
            Source::Remote(r) => match self.classify() {
                Kind::Log(LogFormat::Mcap) => {
                    let obj = RangedObject {
                        remote: r,
                        size: self.size,
                    };
                    read_ranged(name, &obj, opts)
                }
                Kind::Log(_) => read_fetched(name, r, opts),
                Kind::Skipped(why) | Kind::Error(why) => {
                    Err(IngestError::new(name, IngestErrorKind::UnknownFormat(why)))
                }
            },
        }
    }
}

/// Reads the log at one location (a local path, or one object).
pub fn read_location(location: &str, opts: &ReadOptions) -> Result<Log, IngestError> {
    if !super::is_remote(location) {
        return read_log(Path::new(location), opts);
    }
    let name = Path::new(location);
    let fail = |e: StorageError| {
        IngestError::new(name, IngestErrorKind::Io(std::io::Error::other(e.message)))
    };
    let r = Remote::parse(location).map_err(fail)?;
    let meta = r
        .head()
        .map_err(fail)?
        .ok_or_else(|| fail(StorageError::new(location, "no such object")))?;
    Input {
        name: location.to_string(),
        source: Source::Remote(r),
        size: meta.size,
        etag: meta.e_tag,
        kind: None,
    }
    .read(opts)
}

/// xxh3-128 of a file's bytes, read in 1 MiB blocks.
pub fn hash_file(path: &Path) -> std::io::Result<u128> {
    let mut f = std::fs::File::open(path)?;
    let mut h = xxhash_rust::xxh3::Xxh3::new();
    let mut buf = vec![0u8; 1 << 20];
    loop {
        let n = f.read(&mut buf)?;
        if n == 0 {
            return Ok(h.digest128());
        }
        h.update(&buf[..n]);
    }
}

/// A folder under the system's temporary directory, removed on drop.
pub struct TempDir(PathBuf);

impl TempDir {
    pub fn new(what: &str) -> std::io::Result<TempDir> {
        use std::sync::atomic::{AtomicU64, Ordering};
        static N: AtomicU64 = AtomicU64::new(0);
        let n = N.fetch_add(1, Ordering::Relaxed);
        let p = std::env::temp_dir().join(format!("mlcp-audit-{what}-{}-{n}", std::process::id()));
        std::fs::create_dir_all(&p)?;
        Ok(TempDir(p))
    }

    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Fetches the object (and, for a highD `NN_tracks.csv`, its companion meta files beside it)
/// into a temporary folder and reads it there; errors name the object, not the folder.
fn read_fetched(name: &Path, r: &Remote, opts: &ReadOptions) -> Result<Log, IngestError> {
    let io = |e: std::io::Error| IngestError::new(name, e);
    let tmp = TempDir::new("fetch").map_err(io)?;
    let file_name = r.key().rsplit('/').next().unwrap_or("log").to_string();
    let local = tmp.path().join(&file_name);
    let mut objects = vec![(r.clone(), local.clone())];
    if let Some(rec) = file_name.strip_suffix("_tracks.csv") {
        let dir = r.key().rsplit_once('/').map_or("", |(d, _)| d);
        for suffix in ["_tracksMeta.csv", "_recordingMeta.csv"] {
            let sib = format!("{rec}{suffix}");
            let key = if dir.is_empty() {
                sib.clone()
            } else {
                format!("{dir}/{sib}")
            };
            objects.push((r.with_key(&key), tmp.path().join(sib)));
        }
    }
    for (obj, path) in &objects {
        match obj.get() {
            Ok(b) => std::fs::write(path, &b).map_err(io)?,
            // A missing companion is reported by the highD reader, naming the file it wants.
            Err(_) if path != &local => {}
            Err(e) => {
                return Err(IngestError::new(
                    name,
                    IngestErrorKind::Io(std::io::Error::other(e.message)),
                ))
            }
        }
    }
    let shown = tmp.path().display().to_string();
    let base = r.display();
    let base_dir = base.rsplit_once('/').map_or(base.as_str(), |(d, _)| d);
    match read_log(&local, opts) {
        Ok(mut log) => {
            log.meta.path = name.to_path_buf();
            Ok(log)
        }
        Err(e) => {
            let msg = e.kind.to_string().replace(&shown, base_dir);
            Err(IngestError::new(name, IngestErrorKind::Table(msg)))
        }
    }
}
