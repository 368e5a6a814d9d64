//! An output folder or prefix (`--out`): files written whole and atomically (a local file
//! goes to a temporary name, is synced and renamed; an object is one PUT), read back, listed,
//! deleted. Relative names use `/`.

use super::remote::Remote;
use super::{Location, StorageError};
use polars::prelude::*;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Where a command's outputs go.
#[derive(Clone, Debug)]
pub enum OutDir {
    Local(PathBuf),
    Remote(Remote),
}

impl OutDir {
    pub fn parse(s: &str) -> Result<OutDir, StorageError> {
        Ok(match Location::parse(s)? {
            Location::Local(p) => OutDir::Local(p),
            Location::Remote(r) => OutDir::Remote(r),
        })
    }

    pub fn display(&self) -> String {
        match self {
            OutDir::Local(p) => p.display().to_string(),
            OutDir::Remote(r) => r.display(),
        }
    }

    /// `self/rel` as the user reads it.
    pub fn shown(&self, rel: &str) -> String {
        match self {
            OutDir::Local(p) => p.join(rel).display().to_string(),
            OutDir::Remote(r) => r.join(rel).display(),
        }
    }

    fn local_err(&self, p: &Path, e: std::io::Error) -> StorageError {
        StorageError::new(&p.display().to_string(), e)
    }

    /// Writes `rel` whole: readers see the old content or the new, never a part.
    pub fn put(&self, rel: &str, data: &[u8]) -> Result<(), StorageError> {
        match self {
            OutDir::Local(dir) => {
                let path = dir.join(rel);
                if let Some(parent) = path.parent() {
                    std::fs::create_dir_all(parent).map_err(|e| self.local_err(parent, e))?;
                }
                let tmp = path.with_extension(format!("tmp-{}", std::process::id()));
                let write = || -> std::io::Result<()> {
                    let mut f = std::fs::File::create(&tmp)?;
                    f.write_all(data)?;
                    f.sync_all()?;
                    std::fs::rename(&tmp, &path)
                };
                write().map_err(|e| {
                    let _ = std::fs::remove_file(&tmp);
                    self.local_err(&path, e)
                })
            }
            OutDir::Remote(r) => r.join(rel).put(data.to_vec()),
        }
    }

    /// The content of `rel`; `None` when it does not exist.
    pub fn get(&self, rel: &str) -> Result<Option<Vec<u8>>, StorageError> {
        match self {
            OutDir::Local(dir) => {
                let path = dir.join(rel);
                match std::fs::read(&path) {
                    Ok(b) => Ok(Some(b)),
                    Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
                    Err(e) => Err(self.local_err(&path, e)),
                }
            }
            OutDir::Remote(r) => {
                let obj = r.join(rel);
                match obj.head()? {
                    None => Ok(None),
                    Some(_) => obj.get().map(|b| Some(b.to_vec())),
                }
            }
        }
    }

    /// Names (relative to `self`) of the files under `rel`, recursively, sorted.
    pub fn list(&self, rel: &str) -> Result<Vec<String>, StorageError> {
        match self {
            OutDir::Local(dir) => {
                let mut out = Vec::new();
                list_local(dir, &dir.join(rel), &mut out).map_err(|e| self.local_err(dir, e))?;
                out.sort();
                Ok(out)
            }
            OutDir::Remote(r) => {
                let base = r.key().to_string();
                let under = r.join(rel);
                let strip = |k: &str| {
                    let k = k.strip_prefix(base.as_str()).unwrap_or(k);
                    k.trim_start_matches('/').to_string()
                };
                Ok(under
                    .list()?
                    .iter()
                    .map(|m| strip(m.location.as_ref()))
                    .collect())
            }
        }
    }

    /// Deletes `rel` (no error when it does not exist).
    pub fn delete(&self, rel: &str) -> Result<(), StorageError> {
        match self {
            OutDir::Local(dir) => match std::fs::remove_file(dir.join(rel)) {
                Ok(()) => Ok(()),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
                Err(e) => Err(self.local_err(&dir.join(rel), e)),
            },
            OutDir::Remote(r) => r.join(rel).delete(),
        }
    }

    /// Copies every file of the local folder `from` (recursively) to `self`.
    pub fn upload_dir(&self, from: &Path) -> Result<(), StorageError> {
        let mut files = Vec::new();
        list_local(from, from, &mut files).map_err(|e| self.local_err(from, e))?;
        for rel in files {
            let p = from.join(&rel);
            let data = std::fs::read(&p).map_err(|e| self.local_err(&p, e))?;
            self.put(&rel, &data)?;
        }
        Ok(())
    }
}

fn list_local(root: &Path, dir: &Path, out: &mut Vec<String>) -> std::io::Result<()> {
    let rd = match std::fs::read_dir(dir) {
        Ok(rd) => rd,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(e),
    };
    for e in rd {
        let p = e?.path();
        if p.is_dir() {
            list_local(root, &p, out)?;
        } else if let Ok(rel) = p.strip_prefix(root) {
            let rel: Vec<String> = rel
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect();
            out.push(rel.join("/"));
        }
    }
    Ok(())
}

/// A data frame as Parquet bytes (zstd), as [`mlcp_frame::io::write_parquet_df`] writes it.
pub fn parquet_bytes(df: &DataFrame) -> PolarsResult<Vec<u8>> {
    let mut buf = std::io::Cursor::new(Vec::new());
    let mut df = df.clone();
    ParquetWriter::new(&mut buf)
        .with_compression(ParquetCompression::Zstd(None))
        .finish(&mut df)?;
    Ok(buf.into_inner())
}

/// A data frame as Parquet bytes for a short-lived staging file: LZ4, no column statistics
/// (their distinct counts cost more than the scan of a small log in a debug build).
pub fn staging_parquet_bytes(df: &DataFrame) -> PolarsResult<Vec<u8>> {
    let mut buf = std::io::Cursor::new(Vec::new());
    let mut df = df.clone();
    ParquetWriter::new(&mut buf)
        .with_compression(ParquetCompression::Lz4Raw)
        .with_statistics(StatisticsOptions::empty())
        .finish(&mut df)?;
    Ok(buf.into_inner())
}

/// Parquet bytes as a data frame.
pub fn parquet_frame(data: Vec<u8>) -> PolarsResult<DataFrame> {
    ParquetReader::new(std::io::Cursor::new(data)).finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn local_files_are_written_whole_listed_and_read_back() {
        let dir = std::env::temp_dir().join(format!("mlcp-out-test-{}", std::process::id()));
        let out = OutDir::Local(dir.clone());
        out.put("a/b.txt", b"one").unwrap();
        out.put("a/b.txt", b"two").unwrap();
        out.put("c.txt", b"three").unwrap();
        assert_eq!(out.get("a/b.txt").unwrap().unwrap(), b"two");
        assert_eq!(out.get("nope").unwrap(), None);
        assert_eq!(out.list("").unwrap(), vec!["a/b.txt", "c.txt"]);
        assert_eq!(out.list("a").unwrap(), vec!["a/b.txt"]);
        out.delete("c.txt").unwrap();
        out.delete("c.txt").unwrap();
        assert_eq!(out.list("").unwrap(), vec!["a/b.txt"]);
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn parquet_bytes_round_trip() {
        let df = df!("log" => ["a", "b"], "x" => [1.0, 2.0]).unwrap();
        let back = parquet_frame(parquet_bytes(&df).unwrap()).unwrap();
        assert!(back.equals(&df));
    }
}
