//! [`Mlcp`]: a trained detector of one family (forest, DTW-kernel SVM or LSTM, see
//! [`super::detector`]) with its feature spec, alert threshold and card; the versioned model file
//! (JSON) it is saved as and checked when loaded. The file's `family` tag says which detector
//! field it holds (`forest`, `dtw_svm` or `lstm`); a file without the tag is a forest, as every
//! file written before the tag existed.

use super::card::ModelCard;
use super::detector::{Detector, FAMILIES};
use super::dtw_svm::DtwSvm;
use super::forest::FlatForest;
use super::lstm_net::LstmNet;
use super::ModelError;
use mlcp_features::FeatureSpec;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Value of the file's `format` field.
pub const MODEL_FORMAT: &str = "mlcp-audit-model";
/// Version of the model file layout; bump when it changes.
pub const MODEL_FORMAT_VERSION: u32 = 1;

/// A machine-learned correctness property: "will the other vehicle collide with the ego X s
/// after this window?", answered by a score in [0, 1] (a forest's vote share, the logistic of
/// the DTW SVM's decision value, or the LSTM's sigmoid output).
#[derive(Clone, Debug, PartialEq)]
pub struct Mlcp {
    spec: FeatureSpec,
    threshold: f64,
    card: ModelCard,
    detector: Detector,
}

#[derive(Serialize, Deserialize)]
struct ModelFile {
    format: String,
    format_version: u32,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    family: Option<String>,
    spec: FeatureSpec,
    threshold: f64,
    card: ModelCard,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    forest: Option<FlatForest>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    dtw_svm: Option<DtwSvm>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    lstm: Option<LstmNet>,
}

#[derive(Deserialize)]
struct Header {
    format: Option<String>,
    format_version: Option<u32>,
    family: Option<String>,
}

impl Mlcp {
    /// Assembles a forest model, checking that the forest fits the spec.
    pub fn new(
        spec: FeatureSpec,
        forest: FlatForest,
        threshold: f64,
        card: ModelCard,
    ) -> Result<Self, ModelError> {
        forest.validate()?;
        Mlcp::with_detector(spec, Detector::forest(forest), threshold, card)
    }

    /// Assembles a model of any family, checking the detector against the spec.
    pub fn with_detector(
        spec: FeatureSpec,
        detector: Detector,
        threshold: f64,
        card: ModelCard,
    ) -> Result<Self, ModelError> {
        spec.validate()?;
        detector.validate(&spec)?;
        if !(0.0..=1.0).contains(&threshold) {
            return Err(ModelError::Threshold(threshold));
        }
        Ok(Mlcp {
            spec,
            threshold,
            card,
            detector,
        })
    }

    /// Reads and checks a model file.
    pub fn load(path: impl AsRef<Path>) -> Result<Mlcp, ModelError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| ModelError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Mlcp::from_bytes(&bytes).map_err(|e| e.at(path))
    }

    /// Parses and checks a model from the bytes of a model file.
    pub fn from_bytes(bytes: &[u8]) -> Result<Mlcp, ModelError> {
        let header: Header =
            serde_json::from_slice(bytes).map_err(|e| ModelError::NotAModel(e.to_string()))?;
        match (header.format.as_deref(), header.format_version) {
            (Some(MODEL_FORMAT), Some(MODEL_FORMAT_VERSION)) => {}
            (Some(MODEL_FORMAT), v) => {
                return Err(ModelError::FormatVersion {
                    found: v.unwrap_or(0),
                    supported: MODEL_FORMAT_VERSION,
                })
            }
            (f, _) => {
                return Err(ModelError::NotAModel(format!(
                    "`format` is {f:?}, expected \"{MODEL_FORMAT}\""
                )))
            }
        }
        let family = header.family.unwrap_or_else(|| FAMILIES[0].into());
        if !FAMILIES.contains(&family.as_str()) {
            return Err(ModelError::NotAModel(format!(
                "unknown model family `{family}` (this build reads {})",
                FAMILIES.join(", ")
            )));
        }
        let f: ModelFile =
            serde_json::from_slice(bytes).map_err(|e| ModelError::NotAModel(e.to_string()))?;
        let missing = || {
            ModelError::NotAModel(format!(
                "a `{family}` model file needs its `{}` field",
                family.replace('-', "_")
            ))
        };
        let detector = match family.as_str() {
            "forest" => Detector::forest(f.forest.ok_or_else(missing)?),
            "dtw-svm" => Detector::DtwSvm(f.dtw_svm.ok_or_else(missing)?),
            _ => Detector::Lstm(f.lstm.ok_or_else(missing)?),
        };
        Mlcp::with_detector(f.spec, detector, f.threshold, f.card)
    }

    /// The model file's bytes (JSON).
    pub fn to_bytes(&self) -> Vec<u8> {
        let d = &self.detector;
        let f = ModelFile {
            format: MODEL_FORMAT.into(),
            format_version: MODEL_FORMAT_VERSION,
            // Forest files stay as they were (no tag), so older builds still read them.
            family: (d.family() != FAMILIES[0]).then(|| d.family().into()),
            spec: self.spec.clone(),
            threshold: self.threshold,
            card: self.card.clone(),
            forest: match d {
                Detector::Forest { forest, .. } => Some(forest.clone()),
                _ => None,
            },
            dtw_svm: match d {
                Detector::DtwSvm(s) => Some(s.clone()),
                _ => None,
            },
            lstm: match d {
                Detector::Lstm(n) => Some(n.clone()),
                _ => None,
            },
        };
        // Serialising plain structs of numbers and strings cannot fail.
        serde_json::to_vec(&f).unwrap_or_default()
    }

    /// Writes the model file.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), ModelError> {
        let path = path.as_ref();
        std::fs::write(path, self.to_bytes()).map_err(|source| ModelError::Io {
            path: path.to_path_buf(),
            source,
        })
    }

    /// The feature spec windows must be built with.
    pub fn spec(&self) -> &FeatureSpec {
        &self.spec
    }

    /// Errors when windows built with `spec` are not what this model was trained on.
    pub fn check_spec(&self, spec: &FeatureSpec) -> Result<(), ModelError> {
        Ok(self.spec.check_compatible(spec, true)?)
    }

    /// The stored alert threshold: alert when `score > threshold()`.
    pub fn threshold(&self) -> f64 {
        self.threshold
    }

    /// The model card.
    pub fn card(&self) -> &ModelCard {
        &self.card
    }

    /// The model family: `forest`, `dtw-svm` or `lstm`.
    pub fn family(&self) -> &'static str {
        self.detector.family()
    }

    /// The trained detector.
    pub fn detector(&self) -> &Detector {
        &self.detector
    }

    /// The forest, when the model is one.
    pub fn forest(&self) -> Option<&FlatForest> {
        match &self.detector {
            Detector::Forest { forest, .. } => Some(forest),
            _ => None,
        }
    }

    /// Score in [0, 1] for one window of `spec().n_features()` values (NaN when the length
    /// is wrong; see [`Mlcp::try_score_batch`] for an error instead).
    pub fn score(&self, features: &[f64]) -> f64 {
        if features.len() != self.spec.n_features() {
            return f64::NAN;
        }
        self.detector.score(features)
    }

    /// Scores of row-major windows, in parallel (NaN for all rows when `n_features` is not
    /// the model's).
    pub fn score_batch(&self, rows: &[f64], n_features: usize) -> Vec<f64> {
        self.try_score_batch(rows, n_features)
            .unwrap_or_else(|_| vec![f64::NAN; rows.len() / n_features.max(1)])
    }

    /// [`score_batch`](Self::score_batch) where a score is at least `level`, and a value below
    /// `level` (not necessarily the score) elsewhere: what deciding alerts at `level` needs, and
    /// cheaper where scores stay low (a forest stops once its trees cannot reach `level`).
    pub fn score_batch_above(&self, rows: &[f64], n_features: usize, level: f64) -> Vec<f64> {
        match self.check_rows(rows, n_features) {
            Ok(()) => self.detector.score_rows_above(rows, n_features, level),
            Err(_) => vec![f64::NAN; rows.len() / n_features.max(1)],
        }
    }

    /// Scores of row-major windows; errors when the shape does not fit the model.
    pub fn try_score_batch(&self, rows: &[f64], n_features: usize) -> Result<Vec<f64>, ModelError> {
        self.check_rows(rows, n_features)?;
        Ok(self.detector.score_rows(rows, n_features))
    }

    /// Whether row-major `rows` of `n_features` values fit the model.
    fn check_rows(&self, rows: &[f64], n_features: usize) -> Result<(), ModelError> {
        let model = self.spec.n_features();
        if n_features != model || rows.len() % n_features.max(1) != 0 {
            return Err(ModelError::FeatureCount {
                model,
                spec: n_features,
            });
        }
        Ok(())
    }
}
