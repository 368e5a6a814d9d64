//! Typed errors of the generation stage: bad configuration values and output failures.

use std::path::PathBuf;

/// A configuration that cannot be used, naming the setting to fix.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read config {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("config {path} is not valid TOML for `generate`: {message}")]
    Parse { path: PathBuf, message: String },
    #[error("config value `{field}` = {value} is invalid: {reason}")]
    Invalid {
        field: &'static str,
        value: String,
        reason: &'static str,
    },
}

impl ConfigError {
    pub(crate) fn invalid(field: &'static str, value: impl ToString, reason: &'static str) -> Self {
        ConfigError::Invalid {
            field,
            value: value.to_string(),
            reason,
        }
    }
}

/// Failures while writing the generated-data directory.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("cannot write {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot write table {path}: {source}")]
    Table {
        path: PathBuf,
        source: polars::error::PolarsError,
    },
    #[error("simulated path {path_id} does not form a valid frame: {source}")]
    Frame {
        path_id: u64,
        source: mlcp_frame::FrameError,
    },
    #[error("cannot draw plot {path}: {message}")]
    Plot { path: PathBuf, message: String },
}
