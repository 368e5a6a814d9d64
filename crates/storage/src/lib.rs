//! Where inputs and outputs live: local paths or objects in storage (`s3://`, `gs://`, `az://`,
//! `http(s)://`) through the `object_store` crate, with credentials from each cloud's standard
//! environment. Errors name the location and never a credential ([`redact`]).
//!
//! | module | owns |
//! |---|---|
//! | [`remote`] | building stores from URLs and the environment; list, get, ranges, put |
//! | [`input`] | the logs under the locations a command is given, and reading one |
//! | [`out`] | an output folder or prefix: files written whole, read back, listed |
//! | [`scan_dir`] | a scan output (a folder, a prefix, a partitioned output) as a local folder |

pub mod input;
pub mod manifest;
pub mod out;
pub mod remote;
pub mod scan_dir;
pub mod shard;

use std::path::PathBuf;
use thiserror::Error;

pub use remote::Remote;

/// A problem with a location (the location is named; no credential is).
#[derive(Debug, Error)]
#[error("{location}: {message}")]
pub struct StorageError {
    pub location: String,
    pub message: String,
}

impl StorageError {
    pub fn new(location: &str, message: impl std::fmt::Display) -> Self {
        StorageError {
            location: redact(location),
            message: redact(&message.to_string()),
        }
    }
}

/// A local path or an object (or prefix) in storage.
#[derive(Clone, Debug)]
pub enum Location {
    Local(PathBuf),
    Remote(Remote),
}

/// URL schemes read through `object_store`.
pub const REMOTE_SCHEMES: &[&str] = &["s3://", "gs://", "az://", "abfs://", "http://", "https://"];

/// True when `s` names an object in storage rather than a local path.
pub fn is_remote(s: &str) -> bool {
    REMOTE_SCHEMES.iter().any(|p| s.starts_with(p))
}

impl Location {
    /// Parses a command-line location; remote ones get their store (credentials from the
    /// environment) here.
    pub fn parse(s: &str) -> Result<Location, StorageError> {
        if is_remote(s) {
            Remote::parse(s).map(Location::Remote)
        } else {
            Ok(Location::Local(PathBuf::from(s)))
        }
    }

    pub fn is_remote(&self) -> bool {
        matches!(self, Location::Remote(_))
    }

    /// The location as the user reads it (local paths as given).
    pub fn display(&self) -> String {
        match self {
            Location::Local(p) => p.display().to_string(),
            Location::Remote(r) => r.display(),
        }
    }

    /// `self/rel` (`rel` uses `/`).
    pub fn join(&self, rel: &str) -> Location {
        match self {
            Location::Local(p) => Location::Local(p.join(rel)),
            Location::Remote(r) => Location::Remote(r.join(rel)),
        }
    }
}

/// Environment variables whose values are secrets: every one that is set is cut out of
/// messages, whatever library wrote them.
const SECRET_VARS: &[&str] = &[
    "AWS_SECRET_ACCESS_KEY",
    "AWS_SESSION_TOKEN",
    "AZURE_STORAGE_ACCOUNT_KEY",
    "AZURE_STORAGE_ACCESS_KEY",
    "AZURE_STORAGE_MASTER_KEY",
    "AZURE_STORAGE_SAS_KEY",
    "AZURE_STORAGE_SAS_TOKEN",
    "AZURE_STORAGE_TOKEN",
    "AZURE_CLIENT_SECRET",
    "GOOGLE_SERVICE_ACCOUNT_KEY",
];

/// `text` with the values of the [`SECRET_VARS`] that are set, and any URL query string (SAS
/// tokens, signatures), replaced by `***`.
pub fn redact(text: &str) -> String {
    let mut out = strip_queries(text);
    for var in SECRET_VARS {
        if let Ok(v) = std::env::var(var) {
            if v.len() >= 8 {
                out = out.replace(&v, "***");
            }
        }
    }
    out
}

/// Cuts `?…` from every `scheme://…` URL in `text` (up to the next whitespace or quote).
fn strip_queries(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(i) = rest.find("://") {
        let end = rest[i..]
            .find(|c: char| c.is_whitespace() || c == '"' || c == '\'' || c == '>')
            .map_or(rest.len(), |e| i + e);
        let url = &rest[..end];
        match url[i..].find('?') {
            Some(q) => {
                out.push_str(&url[..i + q]);
                out.push_str("?***");
            }
            None => out.push_str(url),
        }
        rest = &rest[end..];
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn remote_schemes_are_told_from_paths() {
        assert!(is_remote("s3://b/k"));
        assert!(is_remote("gs://b"));
        assert!(is_remote("https://h/x.mcap"));
        assert!(!is_remote("sample_logs/"));
        assert!(!is_remote("/tmp/s3:/x"));
    }

    #[test]
    fn query_strings_are_cut_from_urls() {
        let t = "GET https://acct.blob.core.windows.net/c/x?sv=2020&sig=SECRET failed: \"https://h/y?t=1\"";
        let r = strip_queries(t);
        assert!(!r.contains("SECRET"), "{r}");
        assert!(!r.contains("t=1"), "{r}");
        assert!(
            r.contains("https://acct.blob.core.windows.net/c/x?***"),
            "{r}"
        );
        assert_eq!(strip_queries("no urls here"), "no urls here");
    }
}
