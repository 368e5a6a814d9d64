//! Events: alerts (runs of windows at or above the threshold, merged across short gaps) and
//! collisions, and matching each collision to the alert that preceded it.

use super::Source;
use mlcp_fault::FaultVerdict;
use serde::Serialize;

/// What an event is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum EventKind {
    /// The model predicted a collision: windows ending in `[start_t, end_t]` scored at or above
    /// the threshold.
    Alert,
    /// The two boxes touched at `collision_t`.
    Collision,
    /// The boxes overlapped shallowly and briefly with no change in either vehicle's motion
    /// (a tracker's touch, not a crash: [`super::contact`]); not counted as a collision.
    Contact,
    /// The boxes overlap in the data but it is no crash (a track artefact: from the first
    /// sample, for seconds with no change in motion, or only after smoothing; the reason is in
    /// the evidence, [`super::contact::Artefact`]); not counted as a collision.
    Artefact,
    /// The log ends with the two boxes close and closing but not touching; not a collision.
    #[serde(rename = "ends_close")]
    EndsClose,
}

impl EventKind {
    pub fn as_str(self) -> &'static str {
        match self {
            EventKind::Alert => "alert",
            EventKind::Collision => "collision",
            EventKind::Contact => "contact",
            EventKind::Artefact => "artefact",
            EventKind::EndsClose => "ends_close",
        }
    }
}

/// One row of `events.csv`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Event {
    pub ego_id: u64,
    pub other_id: u64,
    pub kind: EventKind,
    /// Alert: `t_end` of the first window at or above the threshold; collision: contact time.
    pub start_t: f64,
    /// Alert: `t_end` of the last such window; collision: contact time.
    pub end_t: f64,
    /// Alert: the highest score and the `t_end` of its window; `None` for collisions.
    pub peak_score: Option<f64>,
    pub peak_t: Option<f64>,
    /// The collision this alert preceded, or the collision itself.
    pub collision_t: Option<f64>,
    /// `collision_t − start_t` of the alert that preceded the collision.
    pub lead_time_s: Option<f64>,
    /// Alert: which rule raised it (`model`, `ttc` or `model+ttc`: [`Source::name`]); `None`
    /// for collisions and contacts.
    pub source: Option<&'static str>,
    pub fault: FaultVerdict,
}

/// A run of windows at or above the threshold.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AlertRun {
    pub start_t: f64,
    pub end_t: f64,
    pub peak_score: f64,
    pub peak_t: f64,
    /// Number of windows at or above the threshold in the run.
    pub n_windows: usize,
    /// The rules behind the run's windows.
    pub source: Source,
}

impl AlertRun {
    /// The run of the one window ending at `t` with `score`, raised by `source`.
    #[inline]
    pub fn one(t: f64, score: f64, source: Source) -> AlertRun {
        AlertRun {
            start_t: t,
            end_t: t,
            peak_score: score,
            peak_t: t,
            n_windows: 1,
            source,
        }
    }

    /// Takes `other`'s windows in (before or after this run's): the span covers both, the peak
    /// moves only to a strictly higher score.
    #[inline]
    pub fn absorb(&mut self, other: &AlertRun) {
        self.start_t = self.start_t.min(other.start_t);
        self.end_t = self.end_t.max(other.end_t);
        self.n_windows += other.n_windows;
        self.source = self.source.or(other.source);
        if other.peak_score > self.peak_score {
            self.peak_score = other.peak_score;
            self.peak_t = other.peak_t;
        }
    }
}

/// Turns scored windows, in time order, into alert runs: a window at or above the threshold
/// extends the open run when it ends less than `merge_gap_s` after the run's last such window,
/// else it starts a new run. Windows below the threshold (or not scored) just leave gaps.
#[derive(Clone, Debug)]
pub struct AlertGrouper {
    threshold: f64,
    merge_gap_s: f64,
    open: Option<AlertRun>,
    done: Vec<AlertRun>,
}

impl AlertGrouper {
    pub fn new(threshold: f64, merge_gap_s: f64) -> Self {
        AlertGrouper {
            threshold,
            merge_gap_s,
            open: None,
            done: Vec::new(),
        }
    }

    /// Feeds the window ending at `t_end` with `score`, raised by the rules in `source`.
    #[inline]
    pub fn push(&mut self, t_end: f64, score: f64, source: Source) {
        if score < self.threshold {
            return;
        }
        match &mut self.open {
            Some(run) if t_end - run.end_t < self.merge_gap_s => {
                run.absorb(&AlertRun::one(t_end, score, source));
            }
            _ => {
                if let Some(run) = self.open.take() {
                    self.done.push(run);
                }
                self.open = Some(AlertRun::one(t_end, score, source));
            }
        }
    }

    /// The level at or above which a window alerts.
    pub fn threshold(&self) -> f64 {
        self.threshold
    }

    /// The finished runs.
    pub fn finish(mut self) -> Vec<AlertRun> {
        if let Some(run) = self.open.take() {
            self.done.push(run);
        }
        self.done
    }
}

/// The alert that preceded a collision at `collision_t`: the latest-starting run that started
/// at or before the collision and whose prediction horizon (`end_t + lead_s + merge_gap_s`)
/// reaches it.
pub fn preceding_alert(
    runs: &[AlertRun],
    collision_t: f64,
    lead_s: f64,
    merge_gap_s: f64,
) -> Option<usize> {
    runs.iter()
        .enumerate()
        .filter(|(_, r)| r.start_t <= collision_t && collision_t <= r.end_t + lead_s + merge_gap_s)
        .max_by(|a, b| a.1.start_t.total_cmp(&b.1.start_t))
        .map(|(i, _)| i)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn runs(scores: &[(f64, f64)]) -> Vec<AlertRun> {
        let mut g = AlertGrouper::new(0.5, 1.0);
        for &(t, s) in scores {
            g.push(t, s, Source::MODEL);
        }
        g.finish()
    }

    #[test]
    fn runs_start_end_and_peak() {
        let r = runs(&[(0.0, 0.1), (0.2, 0.6), (0.4, 0.9), (0.6, 0.7), (0.8, 0.2)]);
        assert_eq!(r.len(), 1);
        assert_eq!((r[0].start_t, r[0].end_t), (0.2, 0.6));
        assert_eq!(
            (r[0].peak_score, r[0].peak_t, r[0].n_windows),
            (0.9, 0.4, 3)
        );
    }

    #[test]
    fn short_gaps_merge_long_gaps_split() {
        // Gap 0.8 s (< 1 s) merges; gap 1.2 s splits.
        let r = runs(&[(1.0, 0.6), (1.8, 0.6), (3.0, 0.7)]);
        assert_eq!(r.len(), 2);
        assert_eq!((r[0].start_t, r[0].end_t), (1.0, 1.8));
        assert_eq!((r[1].start_t, r[1].end_t), (3.0, 3.0));
        // Exactly 1 s apart does not merge ("separated by < 1 s").
        assert_eq!(runs(&[(1.0, 0.6), (2.0, 0.6)]).len(), 2);
        assert!(runs(&[(1.0, 0.4), (2.0, 0.49)]).is_empty());
    }

    #[test]
    fn a_run_s_source_is_its_alerting_windows_rules() {
        let mut g = AlertGrouper::new(0.5, 1.0);
        g.push(1.0, 0.6, Source::MODEL);
        g.push(1.2, 0.1, Source::TTC); // below the level: not part of the run
        g.push(1.4, 1.0, Source::TTC);
        g.push(5.0, 1.0, Source::TTC);
        let r = g.finish();
        assert_eq!(r.len(), 2);
        assert_eq!((r[0].source, r[1].source), (Source::BOTH, Source::TTC));
        assert_eq!(r[0].source.name(), Some("model+ttc"));
        assert_eq!(Source::MODEL.name(), Some("model"));
        assert_eq!(Source::NONE.name(), None);
    }

    #[test]
    fn threshold_is_inclusive() {
        assert_eq!(runs(&[(1.0, 0.5)]).len(), 1);
    }

    #[test]
    fn collision_matches_the_alert_before_it() {
        let r = runs(&[(1.0, 0.9), (1.2, 0.9), (6.0, 0.8), (6.2, 0.8)]);
        assert_eq!(preceding_alert(&r, 7.0, 1.0, 1.0), Some(1));
        assert_eq!(preceding_alert(&r, 3.0, 1.0, 1.0), Some(0));
        assert_eq!(preceding_alert(&r, 4.0, 1.0, 1.0), None);
        assert_eq!(preceding_alert(&r, 0.5, 1.0, 1.0), None);
    }
}
