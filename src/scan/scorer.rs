//! What the scanner needs from a model: window timing, features of one ego–other window, batch
//! scoring and the alert threshold ([`WindowScorer`]); and the time-to-collision rule
//! ([`TtcRule`]), the baseline every MLCP is compared with.

use crate::features::{StepCache, Traffic};
use crate::frame::{ActorTrack, Sample};
use crate::geom::Obb;
use crate::road::RoadFrame;

/// When a scorer's windows lie relative to the collision they predict (seconds).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct WindowTiming {
    /// X: the window ends this long before the predicted collision.
    pub lead_s: f64,
    /// Y: the window's length.
    pub window_s: f64,
    /// R: the step between window steps, and between scanned windows.
    pub step_s: f64,
}

/// A model that scores ego–other windows: an MLCP, or a rule baseline.
pub trait WindowScorer: Send + Sync {
    /// A short name for reports.
    fn name(&self) -> String;
    /// The window layout; scanning slides `t_end` on the `step_s` grid.
    fn timing(&self) -> WindowTiming;
    /// Number of features per window.
    fn n_features(&self) -> usize;
    /// Whether [`WindowScorer::features`] reads the third actors (else callers may pass
    /// [`Traffic::empty`] and skip building one).
    fn uses_traffic(&self) -> bool {
        false
    }
    /// Fills `out` (`n_features()` long) with the window ending at `t_end`; `false` when the
    /// window cannot be built (outside the tracks). `road` is the road frame of the ego's track,
    /// `traffic` the actors other than the ego.
    fn features(
        &self,
        road: &RoadFrame,
        traffic: &Traffic,
        ego: &ActorTrack,
        other: &ActorTrack,
        t_end: f64,
        out: &mut [f64],
    ) -> bool;
    /// [`WindowScorer::features`] of the window ending on grid point `k` (t_end = k·step_s).
    /// A scorer whose windows are rows of per-step features (the MLCP's) keeps the steps in
    /// `steps`, which the windows ending on the next grid points share; the caller clears it
    /// between pairs. By default, [`WindowScorer::features`] at k·step_s.
    #[allow(clippy::too_many_arguments)]
    fn grid_features(
        &self,
        steps: &mut StepCache,
        road: &RoadFrame,
        traffic: &Traffic,
        ego: &ActorTrack,
        other: &ActorTrack,
        k: i64,
        out: &mut [f64],
    ) -> bool {
        let _ = steps;
        let t_end = k as f64 * self.timing().step_s;
        self.features(road, traffic, ego, other, t_end, out)
    }
    /// Scores `rows` (row-major, `n_features()` wide) into `out` (cleared first).
    fn score_batch(&self, rows: &[f64], out: &mut Vec<f64>);
    /// The scorer's own alert threshold, in its own rule (the MLCP: alert when the vote share is
    /// strictly above it).
    fn threshold(&self) -> f64;
    /// The level at or above which a score raises an alert, for threshold `p` in the scorer's
    /// own rule: `scan --threshold P` and the stored threshold go through it alike, so an
    /// override of P alerts exactly as a stored P would. The default: scores at or above `p`.
    fn alert_level(&self, p: f64) -> f64 {
        p
    }
}

/// The alert level of a scan: `settings.threshold` (an override) or the scorer's own threshold,
/// through [`WindowScorer::alert_level`].
pub fn alert_level<S: WindowScorer + ?Sized>(scorer: &S, threshold: Option<f64>) -> f64 {
    scorer.alert_level(threshold.unwrap_or_else(|| scorer.threshold()))
}

/// The time-to-collision baseline: alert when, extrapolating both vehicles at their current
/// velocities (boxes keep their headings), their boxes would overlap within `ttc_s` seconds.
/// The single feature is that time (`f64::INFINITY` beyond the horizon); the score is 1 when it
/// is below `ttc_s`, else 0.
#[derive(Clone, Copy, Debug)]
pub struct TtcRule {
    /// Alert horizon (s); 2.5 s by default.
    pub ttc_s: f64,
    /// Extrapolation step (s).
    pub step_s: f64,
    /// Scan step (s), matched to the MLCP's R for a fair comparison.
    pub scan_step_s: f64,
}

impl Default for TtcRule {
    fn default() -> Self {
        TtcRule {
            ttc_s: 2.5,
            step_s: 0.05,
            scan_step_s: 0.2,
        }
    }
}

fn obb_at(s: &Sample, dt: f64) -> Obb {
    Obb::new(s.x + s.vx * dt, s.y + s.vy * dt, s.yaw, s.length, s.width)
}

impl TtcRule {
    /// Time until the constant-velocity boxes first overlap, within the horizon.
    pub fn ttc(&self, ego: &Sample, other: &Sample) -> f64 {
        let n = (self.ttc_s / self.step_s).ceil() as usize;
        (0..=n)
            .map(|k| k as f64 * self.step_s)
            .find(|&dt| obb_at(ego, dt).overlaps(&obb_at(other, dt)))
            .unwrap_or(f64::INFINITY)
    }
}

impl WindowScorer for TtcRule {
    fn name(&self) -> String {
        format!("ttc<{:.1}s", self.ttc_s)
    }
    fn timing(&self) -> WindowTiming {
        WindowTiming {
            lead_s: self.ttc_s,
            window_s: 0.0,
            step_s: self.scan_step_s,
        }
    }
    fn n_features(&self) -> usize {
        1
    }
    fn features(
        &self,
        _road: &RoadFrame,
        _traffic: &Traffic,
        ego: &ActorTrack,
        other: &ActorTrack,
        t_end: f64,
        out: &mut [f64],
    ) -> bool {
        match (ego.at(t_end), other.at(t_end), out.first_mut()) {
            (Some(e), Some(o), Some(slot)) => {
                *slot = self.ttc(&e, &o);
                true
            }
            _ => false,
        }
    }
    fn score_batch(&self, rows: &[f64], out: &mut Vec<f64>) {
        out.clear();
        out.extend(
            rows.iter()
                .map(|&ttc| if ttc <= self.ttc_s { 1.0 } else { 0.0 }),
        );
    }
    fn threshold(&self) -> f64 {
        0.5
    }
}
