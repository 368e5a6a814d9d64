//! Per-actor sampling statistics of a frame: rate, coverage, gaps (what `inspect` shows).

use super::{Role, TrajectoryFrame};
use serde::Serialize;

/// A pause between two consecutive samples longer than this many median intervals is a gap.
pub const GAP_FACTOR: f64 = 1.5;

/// Sampling statistics of one actor.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ActorStats {
    pub actor_id: u64,
    pub role: Role,
    pub samples: usize,
    pub start_t: f64,
    pub end_t: f64,
    /// 1 / median sample interval (Hz); 0 for a single sample.
    pub rate_hz: f64,
    /// Intervals longer than [`GAP_FACTOR`] × the median interval.
    pub gaps: usize,
    /// The longest interval between samples (s).
    pub max_gap_s: f64,
    /// Distance travelled (m), not counting jumps across gaps longer than 1 s.
    pub distance_m: f64,
}

/// Statistics for every actor, in id order.
pub fn actor_stats(frame: &TrajectoryFrame) -> Vec<ActorStats> {
    let mut dts = Vec::new();
    frame
        .tracks()
        .iter()
        .map(|tr| {
            dts.clear();
            dts.extend(tr.t.windows(2).map(|w| w[1] - w[0]));
            let max_gap_s = dts.iter().copied().fold(0.0, f64::max);
            let median = if dts.is_empty() {
                0.0
            } else {
                let mut s = dts.clone();
                s.sort_by(f64::total_cmp);
                s[s.len() / 2]
            };
            let gaps = if median > 0.0 {
                dts.iter().filter(|&&d| d > GAP_FACTOR * median).count()
            } else {
                0
            };
            let (start_t, end_t) = tr.time_range();
            ActorStats {
                actor_id: tr.actor_id,
                role: tr.role,
                samples: tr.len(),
                start_t,
                end_t,
                rate_hz: if median > 0.0 { 1.0 / median } else { 0.0 },
                gaps,
                max_gap_s,
                distance_m: tr.distance_m(1.0),
            }
        })
        .collect()
}
