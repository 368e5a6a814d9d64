//! Forensic questions about one log (`mlcp-audit query`): what happened around a moment, when an
//! alert would have fired, who was at fault, and two counterfactuals (kinematic estimates).
//!
//! # Flow
//! 1. **Choose the moment** ([`select`]): `--at T`, the Nth collision (the scanner's contact check
//!    over the pairs `scan` looks at; no window is scored), or event N of the log's scan
//!    (`scan::scan_frame` with `scan`'s default settings, `LogScan.events[N-1]`).
//! 2. **Cut** the log around the moment (the window `[T − before, T + after]`, plus the fault
//!    rules' look-back and the model's window before it, and the counterfactual horizon after),
//!    and scan only the cut for the ego's alerts, collisions and fault verdicts — an hour-long log
//!    is never rescanned for `--at` and `--collision`.
//! 3. **Timeline** ([`timeline`]) at the model's step R: every actor that meets the scanner's
//!    proximity precondition in the window (or `--actor`), with lanes, gaps, relative speeds,
//!    TTC, RSS distances and the MLCP score; lane changes and hard braking.
//! 4. **Alert, collision, fault**: the alert that preceded the collision (lead time), the
//!    collision's fault verdict; without a collision the alert's, else the rules applied to the
//!    first RSS-dangerous stretch in the window (the paper's guard-rail example: the encroaching
//!    vehicle is at fault though it never touched the ego).
//! 5. **Counterfactuals** for a collision in the window: [`braking`] (had the ego braked at the
//!    first alert) and [`search`] (the smallest change to the at-fault actor's motion that avoids
//!    contact). Both are kinematic estimates: the others do not react to the change.

pub mod braking;
pub mod kin;
pub mod perturb;
pub mod plot;
pub mod precrash;
pub mod render;
pub mod report;
pub mod run;
pub mod search;
pub mod select;
pub mod timeline;

pub use report::QueryReport;
pub use run::query;
pub use select::Selection;

use mlcp_fault::FaultConfig;
use mlcp_frame::FrameError;
use mlcp_scan::{ScanError, ScanSettings};
use thiserror::Error;

/// What a query asks (validated by [`QuerySettings::validate`]).
#[derive(Clone, Debug)]
pub struct QuerySettings {
    pub selection: Selection,
    /// The timeline spans `[moment − before_s, moment + after_s]`.
    pub before_s: f64,
    pub after_s: f64,
    /// Only this actor (and the actor the query is about).
    pub actor: Option<u64>,
    /// Whose point of view (default: the log's ego).
    pub ego: Option<u64>,
    /// Counterfactual braking: deceleration (m/s²) and reaction delay after the alert (s).
    pub brake_decel_mps2: f64,
    pub brake_delay_s: f64,
    pub counterfactuals: bool,
    /// Seed of the perturbation search.
    pub seed: u64,
    /// The scanner's settings (`threshold` overrides the model's).
    pub scan: ScanSettings,
    pub fault: FaultConfig,
}

impl QuerySettings {
    /// `scan`'s defaults, braking at the RSS `a_min_brake` after the response time ρ.
    pub fn new(selection: Selection, fault: FaultConfig) -> Self {
        let mut scan = ScanSettings::default();
        scan.proximity.lane_width_m = fault.lane_width_m.or_default();
        scan.proximity.lane_width_auto = fault.lane_width_m.is_auto();
        QuerySettings {
            selection,
            before_s: 5.0,
            after_s: 1.0,
            actor: None,
            ego: None,
            brake_decel_mps2: fault.a_min_brake,
            brake_delay_s: fault.response_time_s,
            counterfactuals: true,
            seed: 0,
            scan,
            fault,
        }
    }

    /// Checks the numbers once.
    pub fn validate(&self) -> Result<(), QueryError> {
        let bad = |flag: &'static str, value: f64, requirement: &'static str| {
            Err(QueryError::BadSetting {
                flag,
                value,
                requirement,
            })
        };
        let nonneg = |v: f64| v.is_finite() && v >= 0.0;
        if !nonneg(self.before_s) {
            return bad(
                "--before",
                self.before_s,
                "zero or a positive number of seconds",
            );
        }
        if !nonneg(self.after_s) {
            return bad(
                "--after",
                self.after_s,
                "zero or a positive number of seconds",
            );
        }
        if !(self.brake_decel_mps2.is_finite() && self.brake_decel_mps2 > 0.0) {
            return bad(
                "--brake-decel",
                self.brake_decel_mps2,
                "a positive deceleration in m/s²",
            );
        }
        if !nonneg(self.brake_delay_s) {
            return bad(
                "--brake-delay",
                self.brake_delay_s,
                "zero or a positive number of seconds",
            );
        }
        match self.selection {
            Selection::Collision(0) => bad(
                "--collision",
                0.0,
                "at least 1 (collisions are numbered from 1)",
            ),
            Selection::Event(0) => bad("--event", 0.0, "at least 1 (events are numbered from 1)"),
            _ => Ok(()),
        }?;
        self.scan.validate()?;
        self.fault
            .validate()
            .map_err(|e| QueryError::Fault(e.to_string()))
    }
}

/// Why a query cannot be answered; each names what is available.
#[derive(Debug, Error)]
pub enum QueryError {
    #[error("--at {t}: outside the log, which runs from {start:.3} s to {end:.3} s")]
    TimeOutsideLog { t: f64, start: f64, end: f64 },
    #[error("--collision {n}: {}", if *.count == 0 { "the log has no collision (0 detected)".to_string() } else { format!("the log has {} collision(s): {}", .count, .available) })]
    NoSuchCollision {
        n: usize,
        count: usize,
        available: String,
    },
    #[error("--event {n}: {}", if *.count == 0 { "the log's scan has no events (0 alerts or collisions)".to_string() } else { format!("the log's scan has {} event(s), numbered 1..{}: {}", .count, .count, .available) })]
    NoSuchEvent {
        n: usize,
        count: usize,
        available: String,
    },
    #[error("{flag} {id}: no such actor in the log (actors: {available})")]
    UnknownActor {
        flag: &'static str,
        id: u64,
        available: String,
    },
    #[error("--actor {id} is the ego of this query; pick another actor (actors: {available})")]
    ActorIsEgo { id: u64, available: String },
    #[error("the log has no ego vehicle: pass --ego ID (actors: {available})")]
    NoEgo { available: String },
    #[error("{flag} {value}: must be {requirement}")]
    BadSetting {
        flag: &'static str,
        value: f64,
        requirement: &'static str,
    },
    #[error("fault configuration: {0}")]
    Fault(String),
    #[error(transparent)]
    Scan(#[from] ScanError),
    #[error("cutting the log around the moment: {0}")]
    Frame(#[from] FrameError),
}

#[cfg(test)]
mod tests;
