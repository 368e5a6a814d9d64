//! The scan configuration file (`--scan-config`, `configs/scan.toml`): which classes are
//! scanned, the alert policy's internals (`[policy]`), track conditioning, contact versus
//! collision, and the ego's geometry. Every key is optional; the defaults are the built-in ones.

use super::contact::ContactConfig;
use super::ScanSettings;
use mlcp_features::condition::{ConditionConfig, VehicleGeometry};
use mlcp_frame::ObjectClass;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The file's contents.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScanConfig {
    /// Classes of the other actors that are scanned.
    pub classes: Vec<ObjectClass>,
    pub policy: PolicyConfig,
    pub conditioning: ConditionConfig,
    pub contact: ContactConfig,
    /// The ego's box and the pose's reference point.
    pub vehicle: VehicleGeometry,
}

impl Default for ScanConfig {
    fn default() -> Self {
        ScanConfig {
            classes: ObjectClass::VEHICLES.to_vec(),
            policy: PolicyConfig::default(),
            conditioning: ConditionConfig::default(),
            contact: ContactConfig::default(),
            vehicle: VehicleGeometry::default(),
        }
    }
}

/// The alert policy's internals (`[policy]`): how the model and the time-to-collision rule
/// combine and how alert starts are refined. Unset keys keep the model card's own policy.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PolicyConfig {
    /// Alert where the model does or the TTC rule with this horizon (s) does, instead of the
    /// card's policy.
    pub or_ttc_s: Option<f64>,
    /// The TTC rule extrapolates the other's motion across the ego's heading for at most this
    /// many seconds of its horizon (`inf`: no cap), instead of the card's policy's cap.
    pub ttc_lateral_s: Option<f64>,
    /// The TTC rule extrapolates braking (`true`) or constant velocity (`false`), instead of
    /// what the card's policy does.
    pub ttc_accel: Option<bool>,
    /// [`ScanSettings::start_substeps`].
    pub start_substeps: u32,
}

impl Default for PolicyConfig {
    fn default() -> Self {
        PolicyConfig {
            or_ttc_s: None,
            ttc_lateral_s: None,
            ttc_accel: None,
            start_substeps: ScanSettings::default().start_substeps,
        }
    }
}

impl PolicyConfig {
    /// Whether any key changes the card's alert policy (not only alert starts).
    pub fn overrides_the_card(&self) -> bool {
        self.or_ttc_s.is_some() || self.ttc_lateral_s.is_some() || self.ttc_accel.is_some()
    }
}

/// Why a scan configuration cannot be used.
#[derive(Debug, Error)]
pub enum ScanConfigError {
    #[error("cannot read the scan configuration {}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("scan configuration {}: {source}", path.display())]
    Parse {
        path: PathBuf,
        source: Box<toml::de::Error>,
    },
    #[error("scan configuration {}: `{field}` = {value} must be {requirement}", path.display())]
    Invalid {
        path: PathBuf,
        field: &'static str,
        value: f64,
        requirement: &'static str,
    },
}

impl ScanConfig {
    /// Reads and checks a TOML file.
    pub fn load(path: &Path) -> Result<Self, ScanConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScanConfigError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let c: ScanConfig = toml::from_str(&text).map_err(|e| ScanConfigError::Parse {
            path: path.to_path_buf(),
            source: Box::new(e),
        })?;
        let policy = [
            ("policy.or_ttc_s", c.policy.or_ttc_s, "finite and positive"),
            (
                "policy.ttc_lateral_s",
                c.policy.ttc_lateral_s,
                "zero or positive (inf: no cap)",
            ),
        ];
        for (field, value, requirement) in policy {
            let ok = match (field, value) {
                (_, None) => true,
                ("policy.or_ttc_s", Some(v)) => v.is_finite() && v > 0.0,
                (_, Some(v)) => v >= 0.0,
            };
            if !ok {
                return Err(ScanConfigError::Invalid {
                    path: path.to_path_buf(),
                    field,
                    value: value.unwrap_or(f64::NAN),
                    requirement,
                });
            }
        }
        let mut s = ScanSettings::default();
        c.apply(&mut s);
        if let Err(super::ScanError::BadSetting {
            field,
            value,
            requirement,
        }) = s.validate()
        {
            return Err(ScanConfigError::Invalid {
                path: path.to_path_buf(),
                field,
                value,
                requirement,
            });
        }
        Ok(c)
    }

    /// Puts the file's settings into `s`.
    pub fn apply(&self, s: &mut ScanSettings) {
        s.classes = self.classes.clone();
        s.start_substeps = self.policy.start_substeps;
        s.conditioning = ConditionConfig {
            ego: self.vehicle,
            ..self.conditioning
        };
        s.contact = self.contact;
    }
}

/// Parses `--ego-size L,W` (metres, both positive).
pub fn parse_ego_size(s: &str) -> Result<(f64, f64), String> {
    let bad = || format!("--ego-size `{s}`: expected LENGTH,WIDTH in metres, e.g. 4.8,1.9");
    let (l, w) = s.split_once(',').ok_or_else(bad)?;
    let l: f64 = l.trim().parse().map_err(|_| bad())?;
    let w: f64 = w.trim().parse().map_err(|_| bad())?;
    if !(l.is_finite() && w.is_finite() && l > 0.0 && w > 0.0) {
        return Err(format!(
            "--ego-size `{s}`: length and width must be positive"
        ));
    }
    Ok((l, w))
}

/// The classes `--classes` names (a newtype, so clap takes the list as one value).
#[derive(Clone, Debug, PartialEq)]
pub struct ClassList(pub Vec<ObjectClass>);

/// [`parse_classes`] for clap.
pub fn parse_class_list(s: &str) -> Result<ClassList, String> {
    parse_classes(s).map(ClassList)
}

/// Parses `--classes car,truck,…` (`all` for every class).
pub fn parse_classes(s: &str) -> Result<Vec<ObjectClass>, String> {
    if s.trim().eq_ignore_ascii_case("all") {
        return Ok(ObjectClass::ALL.to_vec());
    }
    let mut out = Vec::new();
    for part in s.split(',') {
        let c = ObjectClass::parse(part).filter(|_| !part.trim().is_empty());
        let c = c.ok_or_else(|| {
            format!(
                "--classes: `{}` is not a class (car, truck, bus, motorcycle, bicycle, pedestrian, unknown, or all)",
                part.trim()
            )
        })?;
        if !out.contains(&c) {
            out.push(c);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ego_size_and_classes_parse_or_name_the_flag() {
        assert_eq!(parse_ego_size("4.8, 1.9"), Ok((4.8, 1.9)));
        for bad in ["4.8", "a,b", "4.8,-1", "0,2", "4.8,1.9,2"] {
            let e = parse_ego_size(bad).unwrap_err();
            assert!(e.contains("--ego-size"), "{bad}: {e}");
        }
        assert_eq!(
            parse_classes("Car,truck,car").unwrap(),
            vec![ObjectClass::Car, ObjectClass::Truck]
        );
        assert_eq!(parse_classes("all").unwrap().len(), 7);
        let e = parse_classes("car,tram").unwrap_err();
        assert!(e.contains("--classes") && e.contains("tram"), "{e}");
        assert!(parse_classes("car,,bus").is_err());
    }

    /// `configs/scan.toml` documents the built-in defaults: it must load to exactly them.
    #[test]
    fn the_documented_file_is_the_defaults() {
        let p = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("configs/scan.toml");
        let c = ScanConfig::load(&p).unwrap();
        assert_eq!(c, ScanConfig::default());
    }

    #[test]
    fn the_file_is_checked_and_names_itself() {
        let dir = std::env::temp_dir().join(format!("mlcp-scan-config-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("scan.toml");
        std::fs::write(
            &p,
            "classes = [\"car\"]\n[vehicle]\nlength_m = 4.8\nref_offset_m = [-1.4, 0.0]\n[contact]\nmax_depth_m = 0.05\n",
        )
        .unwrap();
        let c = ScanConfig::load(&p).unwrap();
        assert_eq!(c.classes, vec![ObjectClass::Car]);
        assert_eq!(c.vehicle.length_m, Some(4.8));
        assert_eq!(c.contact.max_depth_m, 0.05);
        std::fs::write(&p, "[conditioning]\nmax_gap_s = -1\n").unwrap();
        let e = ScanConfig::load(&p).unwrap_err().to_string();
        assert!(e.contains("scan.toml") && e.contains("max_gap_s"), "{e}");
        std::fs::write(&p, "[policy]\nstart_substeps = 4\n").unwrap();
        let mut s = ScanSettings::default();
        let c = ScanConfig::load(&p).unwrap();
        c.apply(&mut s);
        assert_eq!(s.start_substeps, 4);
        assert!(!c.policy.overrides_the_card());
        std::fs::write(
            &p,
            "[policy]\nor_ttc_s = 2.5\nttc_lateral_s = inf\nttc_accel = false\n",
        )
        .unwrap();
        let c = ScanConfig::load(&p).unwrap().policy;
        assert_eq!(c.or_ttc_s, Some(2.5));
        assert_eq!(c.ttc_lateral_s, Some(f64::INFINITY));
        assert_eq!(c.ttc_accel, Some(false));
        assert!(c.overrides_the_card());
        for bad in ["or_ttc_s = 0", "or_ttc_s = inf", "ttc_lateral_s = -1"] {
            std::fs::write(&p, format!("[policy]\n{bad}\n")).unwrap();
            let e = ScanConfig::load(&p).unwrap_err().to_string();
            assert!(
                e.contains("scan.toml") && e.contains("policy."),
                "{bad}: {e}"
            );
        }
        std::fs::write(&p, "start_substeps = 4\n").unwrap();
        let e = ScanConfig::load(&p).unwrap_err().to_string();
        assert!(e.contains("start_substeps"), "a key outside [policy]: {e}");
        std::fs::write(&p, "[policy]\nstart_substeps = 0\n").unwrap();
        let e = ScanConfig::load(&p).unwrap_err().to_string();
        assert!(
            e.contains("scan.toml") && e.contains("start_substeps"),
            "{e}"
        );
        std::fs::write(&p, "classes = [\"tram\"]\n").unwrap();
        let e = ScanConfig::load(&p).unwrap_err().to_string();
        assert!(e.contains("scan.toml"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
