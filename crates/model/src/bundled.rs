//! The bundled default model, embedded in the binary, and where a command's model comes from
//! (`--model`, `$MLCP_AUDIT_MODEL`, else the embedded copy of `models/default.mlcp`).
//!
//! The embedded bytes are `models/default.mlcp` (and its card) as they were when the crate was
//! compiled, so an installed binary needs no source tree; a test checks that they equal the file.

use super::{Mlcp, ModelError, MODEL_ENV};
use sha2::{Digest, Sha256};
use std::fmt;
use std::path::{Path, PathBuf};

/// The bytes of `models/default.mlcp` at build time.
pub const DEFAULT_MODEL_BYTES: &[u8] = include_bytes!("../../../models/default.mlcp");
/// The bundled model's card as Markdown (`models/default.card.md` at build time).
pub const DEFAULT_CARD_MD: &str = include_str!("../../../models/default.card.md");
/// The bundled model's card as JSON (`models/default.card.json` at build time).
pub const DEFAULT_CARD_JSON: &str = include_str!("../../../models/default.card.json");
/// The file name the embedded model had in the source tree (and gets from `model export`).
pub const DEFAULT_MODEL_NAME: &str = "default.mlcp";

/// Where a model comes from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ModelSource {
    /// A model file.
    File(PathBuf),
    /// The copy of `models/default.mlcp` built into this binary.
    Embedded,
}

impl ModelSource {
    /// `--model` if given, else `$MLCP_AUDIT_MODEL` if set and not empty, else the embedded model.
    pub fn resolve(flag: Option<&Path>) -> ModelSource {
        if let Some(p) = flag {
            return ModelSource::File(p.to_path_buf());
        }
        match std::env::var_os(MODEL_ENV) {
            Some(p) if !p.is_empty() => ModelSource::File(PathBuf::from(p)),
            _ => ModelSource::Embedded,
        }
    }

    /// Reads and checks the model.
    pub fn load(&self) -> Result<LoadedModel, ModelError> {
        let bytes: std::borrow::Cow<[u8]> = match self {
            ModelSource::File(path) => std::fs::read(path)
                .map_err(|source| ModelError::Io {
                    path: path.clone(),
                    source,
                })?
                .into(),
            ModelSource::Embedded => DEFAULT_MODEL_BYTES.into(),
        };
        let model = Mlcp::from_bytes(&bytes).map_err(|e| match self {
            ModelSource::File(path) => e.at(path),
            ModelSource::Embedded => e.at(Path::new(EMBEDDED_LABEL)),
        })?;
        Ok(LoadedModel {
            model,
            source: self.clone(),
            sha256: sha256_hex(&bytes),
        })
    }

    /// What `summary.json` and messages call it: the path, or `embedded:default.mlcp`.
    pub fn label(&self) -> String {
        match self {
            ModelSource::File(p) => p.display().to_string(),
            ModelSource::Embedded => EMBEDDED_LABEL.to_string(),
        }
    }
}

impl fmt::Display for ModelSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ModelSource::File(p) => write!(f, "{}", p.display()),
            ModelSource::Embedded => write!(f, "the built-in default model ({EMBEDDED_LABEL})"),
        }
    }
}

/// How the embedded model is named in outputs.
pub const EMBEDDED_LABEL: &str = "embedded:default.mlcp";

/// A model with where it came from and the SHA-256 of its file's bytes.
#[derive(Clone, Debug)]
pub struct LoadedModel {
    pub model: Mlcp,
    pub source: ModelSource,
    /// Hex SHA-256 of the model file's bytes (for the embedded model: of the embedded bytes).
    pub sha256: String,
}

/// Hex SHA-256 of `bytes`.
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Writes the embedded model and its card into `dir` (created if missing) as `default.mlcp`,
/// `default.card.md` and `default.card.json`; returns the paths written. Existing files are
/// only replaced with `overwrite`.
pub fn export_embedded(dir: &Path, overwrite: bool) -> std::io::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let files: [(&str, &[u8]); 3] = [
        (DEFAULT_MODEL_NAME, DEFAULT_MODEL_BYTES),
        ("default.card.md", DEFAULT_CARD_MD.as_bytes()),
        ("default.card.json", DEFAULT_CARD_JSON.as_bytes()),
    ];
    if !overwrite {
        if let Some((name, _)) = files.iter().find(|(n, _)| dir.join(n).exists()) {
            return Err(std::io::Error::new(
                std::io::ErrorKind::AlreadyExists,
                format!(
                    "{} already exists (pass --force to replace it)",
                    dir.join(name).display()
                ),
            ));
        }
    }
    let mut written = Vec::with_capacity(files.len());
    for (name, bytes) in files {
        let path = dir.join(name);
        std::fs::write(&path, bytes)?;
        written.push(path);
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn source_file(name: &str) -> Vec<u8> {
        let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
            .join("models")
            .join(name);
        std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
    }

    #[test]
    fn embedded_model_is_the_file_in_models() {
        assert_eq!(
            sha256_hex(DEFAULT_MODEL_BYTES),
            sha256_hex(&source_file("default.mlcp")),
            "the embedded model differs from models/default.mlcp: rebuild"
        );
        assert_eq!(DEFAULT_CARD_MD.as_bytes(), source_file("default.card.md"));
        assert_eq!(
            DEFAULT_CARD_JSON.as_bytes(),
            source_file("default.card.json")
        );
    }

    #[test]
    fn embedded_model_loads_and_its_card_matches_the_card_files() {
        let loaded = ModelSource::Embedded.load().unwrap();
        assert_eq!(loaded.sha256, sha256_hex(DEFAULT_MODEL_BYTES));
        let card_file: serde_json::Value = serde_json::from_str(DEFAULT_CARD_JSON).unwrap();
        let card_in_model = serde_json::to_value(loaded.model.card()).unwrap();
        assert_eq!(card_in_model, card_file);
    }

    #[test]
    fn sha256_of_known_input() {
        // FIPS 180-2 example "abc".
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }

    #[test]
    fn flag_wins_over_everything() {
        let s = ModelSource::resolve(Some(Path::new("x.mlcp")));
        assert_eq!(s, ModelSource::File("x.mlcp".into()));
        assert_eq!(s.label(), "x.mlcp");
        assert_eq!(ModelSource::Embedded.label(), EMBEDDED_LABEL);
    }

    #[test]
    fn missing_file_names_the_path() {
        let err = ModelSource::File("/nonexistent/m.mlcp".into())
            .load()
            .unwrap_err();
        assert!(err.to_string().contains("/nonexistent/m.mlcp"), "{err}");
    }

    #[test]
    fn export_writes_the_three_files_and_refuses_to_overwrite() {
        let dir = tempfile::tempdir().unwrap();
        let written = export_embedded(dir.path(), false).unwrap();
        assert_eq!(written.len(), 3);
        assert_eq!(
            std::fs::read(dir.path().join("default.mlcp")).unwrap(),
            DEFAULT_MODEL_BYTES
        );
        let err = export_embedded(dir.path(), false).unwrap_err();
        assert_eq!(err.kind(), std::io::ErrorKind::AlreadyExists);
        assert!(err.to_string().contains("--force"));
        export_embedded(dir.path(), true).unwrap();
    }
}
