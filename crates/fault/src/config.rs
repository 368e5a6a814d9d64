//! The parameters of the fault rules (RSS response time, accelerations, braking, lane width):
//! serde defaults, loading from TOML (`configs/fault.toml`), validation.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Parameters of the RSS-style fault rules. Every field has a documented default
/// (see `configs/fault.toml`); a TOML file may set any subset.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FaultConfig {
    /// Response time ρ (s): how long a vehicle may take before it responds properly.
    pub response_time_s: f64,
    /// Longitudinal: the largest acceleration of the rear vehicle during ρ (m/s²).
    pub a_max_accel: f64,
    /// Longitudinal: the braking every rear vehicle must at least apply after ρ (m/s²).
    pub a_min_brake: f64,
    /// Longitudinal: the hardest braking a front vehicle may apply (m/s²).
    pub a_max_brake: f64,
    /// Lateral: the largest lateral acceleration towards the other vehicle during ρ (m/s²).
    pub lat_a_max_accel: f64,
    /// Lateral: the lateral braking a vehicle applies after ρ to stop its lateral motion (m/s²).
    pub lat_a_min_brake: f64,
    /// Lateral: the fluctuation margin μ added to the safe lateral distance (m).
    pub lat_margin_m: f64,
    /// Lane width: metres, or `"auto"` to estimate it per ego from how the other traffic is
    /// spread across the road ([`mlcp_features::road::lane_width_from_tracks`]; the default 3.5 m when
    /// the log has too little traffic). The proximity precondition and `query`'s lanes use it.
    pub lane_width_m: LaneWidth,
    /// A vehicle moving towards the other faster than this (m/s, lateral) is changing lanes.
    pub lane_change_speed_mps: f64,
    /// Fraction of `a_min_brake` that counts as braking properly (tolerance for noisy logs).
    pub brake_tolerance: f64,
    /// How far before the event the rules look for the moment the danger began (s).
    pub lookback_s: f64,
    /// Time step of the rules' evaluation over the look-back (s).
    pub step_s: f64,
}

impl Default for FaultConfig {
    fn default() -> Self {
        FaultConfig {
            response_time_s: 0.5,
            a_max_accel: 3.5,
            a_min_brake: 4.0,
            a_max_brake: 8.0,
            lat_a_max_accel: 0.2,
            lat_a_min_brake: 0.8,
            lat_margin_m: 0.1,
            lane_width_m: LaneWidth::Metres(mlcp_features::road::DEFAULT_LANE_WIDTH),
            lane_change_speed_mps: 0.3,
            brake_tolerance: 0.9,
            lookback_s: 10.0,
            step_s: 0.05,
        }
    }
}

/// The configured lane width: metres, or estimated from the log (`"auto"` in TOML).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LaneWidth {
    Metres(f64),
    Auto,
}

impl LaneWidth {
    /// The configured width, or the default ([`mlcp_features::road::DEFAULT_LANE_WIDTH`]) for `Auto`
    /// (what is used when a log has too little traffic to estimate it).
    pub fn or_default(&self) -> f64 {
        match self {
            LaneWidth::Metres(w) => *w,
            LaneWidth::Auto => mlcp_features::road::DEFAULT_LANE_WIDTH,
        }
    }
    pub fn is_auto(&self) -> bool {
        matches!(self, LaneWidth::Auto)
    }
}

impl Serialize for LaneWidth {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            LaneWidth::Metres(w) => s.serialize_f64(*w),
            LaneWidth::Auto => s.serialize_str("auto"),
        }
    }
}

impl<'de> Deserialize<'de> for LaneWidth {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = LaneWidth;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a lane width in metres or \"auto\"")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<LaneWidth, E> {
                Ok(LaneWidth::Metres(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<LaneWidth, E> {
                Ok(LaneWidth::Metres(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<LaneWidth, E> {
                Ok(LaneWidth::Metres(v as f64))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<LaneWidth, E> {
                match v {
                    "auto" => Ok(LaneWidth::Auto),
                    _ => Err(E::invalid_value(serde::de::Unexpected::Str(v), &self)),
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// Why a fault configuration cannot be used.
#[derive(Debug, Error)]
pub enum FaultConfigError {
    #[error("cannot read the fault configuration {}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("fault configuration {}: {source}", path.display())]
    Parse {
        path: PathBuf,
        source: Box<toml::de::Error>,
    },
    #[error("fault configuration: `{field}` = {value} must be {requirement}")]
    Invalid {
        field: &'static str,
        value: f64,
        requirement: &'static str,
    },
}

impl FaultConfig {
    /// Reads and validates a TOML file.
    pub fn load(path: &Path) -> Result<FaultConfig, FaultConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| FaultConfigError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let cfg: FaultConfig = toml::from_str(&text).map_err(|e| FaultConfigError::Parse {
            path: path.to_path_buf(),
            source: Box::new(e),
        })?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Checks every parameter once; the rules rely on these bounds.
    pub fn validate(&self) -> Result<(), FaultConfigError> {
        let positive: [(&'static str, f64); 9] = [
            ("response_time_s", self.response_time_s),
            ("a_min_brake", self.a_min_brake),
            ("a_max_brake", self.a_max_brake),
            ("lat_a_min_brake", self.lat_a_min_brake),
            ("lane_width_m", self.lane_width_m.or_default()),
            ("lane_change_speed_mps", self.lane_change_speed_mps),
            ("brake_tolerance", self.brake_tolerance),
            ("lookback_s", self.lookback_s),
            ("step_s", self.step_s),
        ];
        for (field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(FaultConfigError::Invalid {
                    field,
                    value,
                    requirement: "a positive number",
                });
            }
        }
        let non_negative: [(&'static str, f64); 3] = [
            ("a_max_accel", self.a_max_accel),
            ("lat_a_max_accel", self.lat_a_max_accel),
            ("lat_margin_m", self.lat_margin_m),
        ];
        for (field, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return Err(FaultConfigError::Invalid {
                    field,
                    value,
                    requirement: "zero or a positive number",
                });
            }
        }
        if self.a_max_brake < self.a_min_brake {
            return Err(FaultConfigError::Invalid {
                field: "a_max_brake",
                value: self.a_max_brake,
                requirement: "at least a_min_brake",
            });
        }
        if self.brake_tolerance > 1.0 {
            return Err(FaultConfigError::Invalid {
                field: "brake_tolerance",
                value: self.brake_tolerance,
                requirement: "at most 1",
            });
        }
        if self.step_s > self.lookback_s {
            return Err(FaultConfigError::Invalid {
                field: "step_s",
                value: self.step_s,
                requirement: "at most lookback_s",
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_the_shipped_file_matches_them() {
        FaultConfig::default().validate().unwrap();
        let path =
            Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("configs/fault.toml");
        assert_eq!(FaultConfig::load(&path).unwrap(), FaultConfig::default());
    }

    #[test]
    fn partial_file_keeps_defaults() {
        let cfg: FaultConfig = toml::from_str("response_time_s = 1.0").unwrap();
        assert_eq!(cfg.response_time_s, 1.0);
        assert_eq!(cfg.a_min_brake, FaultConfig::default().a_min_brake);
    }

    #[test]
    fn lane_width_is_metres_or_auto() {
        let cfg: FaultConfig = toml::from_str("lane_width_m = \"auto\"").unwrap();
        assert_eq!(cfg.lane_width_m, LaneWidth::Auto);
        assert_eq!(cfg.lane_width_m.or_default(), 3.5);
        let cfg: FaultConfig = toml::from_str("lane_width_m = 3").unwrap();
        assert_eq!(cfg.lane_width_m, LaneWidth::Metres(3.0));
        let e = toml::from_str::<FaultConfig>("lane_width_m = \"wide\"").unwrap_err();
        assert!(e.to_string().contains("\"auto\""), "{e}");
        let back = toml::to_string(&FaultConfig {
            lane_width_m: LaneWidth::Auto,
            ..FaultConfig::default()
        })
        .unwrap();
        assert!(back.contains("lane_width_m = \"auto\""), "{back}");
    }

    #[test]
    fn bad_values_are_named() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("f.toml");
        std::fs::write(&p, "a_min_brake = -1.0").unwrap();
        let e = FaultConfig::load(&p).unwrap_err().to_string();
        assert!(e.contains("a_min_brake"), "{e}");
        std::fs::write(&p, "a_max_brake = 2.0").unwrap();
        let e = FaultConfig::load(&p).unwrap_err().to_string();
        assert!(
            e.contains("a_max_brake") && e.contains("a_min_brake"),
            "{e}"
        );
        std::fs::write(&p, "response_tme_s = 1.0").unwrap();
        assert!(matches!(
            FaultConfig::load(&p),
            Err(FaultConfigError::Parse { .. })
        ));
        std::fs::write(&p, "response_time_s = \"x\"").unwrap();
        assert!(matches!(
            FaultConfig::load(&p),
            Err(FaultConfigError::Parse { .. })
        ));
        assert!(matches!(
            FaultConfig::load(&dir.path().join("missing.toml")),
            Err(FaultConfigError::Io { .. })
        ));
    }
}
