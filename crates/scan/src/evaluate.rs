//! Scoring a scorer against logs with known truth: recall of collisions alerted ≥ 1 s and
//! ≥ 3 s ahead, false alerts per hour on safe driving, alerts on near misses, and fault
//! accuracy. Used by `examples/scan_eval.rs` on fresh simulator scenarios.

use super::{scan_frame, EventKind, LogScan, ScanError, ScanSettings, WindowScorer};
use mlcp_fault::FaultConfig;
use mlcp_frame::TrajectoryFrame;
use rayon::prelude::*;
use serde::Serialize;

/// What a log is known to contain.
#[derive(Clone, Debug, PartialEq)]
pub struct KnownTruth {
    /// `safe`, `near_miss`, or a collision kind (e.g. `cut_in_collision`, `ego_rear_end`).
    pub kind: String,
    /// The colliding pair and the contact time, when there is a collision.
    pub collision: Option<(u64, u64, f64)>,
    /// The actor at fault for the collision.
    pub at_fault_id: Option<u64>,
}

/// Totals and rates for one scorer.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct EvalReport {
    pub scorer: String,
    pub n_logs: usize,
    pub n_collisions: usize,
    /// Truth collisions the scan also detected (boxes overlap within 0.2 s of the truth).
    pub n_detected: usize,
    pub alerted_1s: usize,
    pub alerted_3s: usize,
    pub recall_1s: f64,
    pub recall_3s: f64,
    pub safe_hours: f64,
    pub safe_alerts: usize,
    pub false_alerts_per_hour: f64,
    pub near_miss_logs: usize,
    pub near_miss_logs_alerted: usize,
    /// Alerted near misses with an alert graded a serious conflict ([`crate::grade`]: the pair
    /// came within 1.5 s of contact or 0.5 m over the alert's horizon), and the rest.
    pub near_miss_logs_alerted_serious: usize,
    pub near_miss_logs_alerted_no_conflict: usize,
    pub fault_known: usize,
    pub fault_right: usize,
    pub fault_accuracy: f64,
    /// Mean lead time (s) over collisions alerted at all.
    pub mean_lead_s: f64,
    /// Per truth collision, in log order: alerted ≥ 1 s ahead (for paired comparisons of two
    /// scorers on the same collisions).
    #[serde(skip)]
    pub collisions_alerted_1s: Vec<bool>,
}

fn ratio(a: usize, b: usize) -> f64 {
    if b == 0 {
        f64::NAN
    } else {
        a as f64 / b as f64
    }
}

/// Scans every log and compares with its truth. Collision events count when they involve the
/// truth's pair; alerts in `safe` logs are false alerts.
pub fn evaluate(
    logs: &[(&TrajectoryFrame, &KnownTruth)],
    scorer: &dyn WindowScorer,
    settings: &ScanSettings,
    fault: &FaultConfig,
) -> Result<EvalReport, ScanError> {
    let scans: Vec<LogScan> = logs
        .par_iter()
        .map(|(f, _)| scan_frame(f, scorer, settings, fault))
        .collect::<Result<_, _>>()?;
    let mut r = EvalReport {
        scorer: scorer.name(),
        ..Default::default()
    };
    let mut lead_sum = 0.0;
    let mut lead_n = 0usize;
    let (lead, merge) = (scorer.timing().lead_s, settings.merge_gap_s);
    for (s, (frame, truth)) in scans.iter().zip(logs) {
        r.n_logs += 1;
        let alerts = s.n_alerts();
        match truth.kind.as_str() {
            "safe" => {
                r.safe_hours += s.duration_s / 3600.0;
                r.safe_alerts += alerts;
            }
            "near_miss" => {
                r.near_miss_logs += 1;
                r.near_miss_logs_alerted += usize::from(alerts > 0);
                let serious = s.events.iter().any(|e| {
                    let (Some(a), Some(b)) = (frame.track(e.ego_id), frame.track(e.other_id))
                    else {
                        return false;
                    };
                    crate::grade::grade_alert(e, &a, &b, lead, merge)
                        .is_some_and(|g| g.grade != crate::grade::Grade::NoConflict)
                });
                if alerts > 0 {
                    r.near_miss_logs_alerted_serious += usize::from(serious);
                    r.near_miss_logs_alerted_no_conflict += usize::from(!serious);
                }
            }
            _ => {}
        }
        let Some((a, b, tc)) = truth.collision else {
            continue;
        };
        r.n_collisions += 1;
        r.collisions_alerted_1s.push(false);
        let hit = s.events.iter().find(|e| {
            e.kind == EventKind::Collision
                && ((e.ego_id, e.other_id) == (a, b) || (e.ego_id, e.other_id) == (b, a))
                && e.collision_t.is_some_and(|t| (t - tc).abs() < 0.2)
        });
        let Some(hit) = hit else { continue };
        r.n_detected += 1;
        if let Some(lead) = hit.lead_time_s {
            if let Some(last) = r.collisions_alerted_1s.last_mut() {
                *last = lead >= 1.0;
            }
            r.alerted_1s += usize::from(lead >= 1.0);
            r.alerted_3s += usize::from(lead >= 3.0);
            lead_sum += lead;
            lead_n += 1;
        }
        if let Some(want) = truth.at_fault_id {
            r.fault_known += 1;
            r.fault_right += usize::from(hit.fault.at_fault_id == Some(want));
        }
    }
    r.recall_1s = ratio(r.alerted_1s, r.n_collisions);
    r.recall_3s = ratio(r.alerted_3s, r.n_collisions);
    r.false_alerts_per_hour = if r.safe_hours > 0.0 {
        r.safe_alerts as f64 / r.safe_hours
    } else {
        f64::NAN
    };
    r.fault_accuracy = ratio(r.fault_right, r.fault_known);
    r.mean_lead_s = if lead_n > 0 {
        lead_sum / lead_n as f64
    } else {
        f64::NAN
    };
    Ok(r)
}

/// A Markdown table comparing scorers.
pub fn render_markdown(reports: &[EvalReport]) -> String {
    let mut s = String::from(
        "| scorer | logs | collisions | recall ≥1 s | recall ≥3 s | mean lead (s) | false alerts / h (safe) | near misses alerted | fault accuracy |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in reports {
        s.push_str(&format!(
            "| {} | {} | {} | {:.3} ({}/{}) | {:.3} ({}/{}) | {:.2} | {:.2} ({} in {:.2} h) | {}/{} | {:.3} ({}/{}) |\n",
            r.scorer, r.n_logs, r.n_collisions,
            r.recall_1s, r.alerted_1s, r.n_collisions,
            r.recall_3s, r.alerted_3s, r.n_collisions,
            r.mean_lead_s,
            r.false_alerts_per_hour, r.safe_alerts, r.safe_hours,
            r.near_miss_logs_alerted, r.near_miss_logs,
            r.fault_accuracy, r.fault_right, r.fault_known,
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::TtcRule;
    use mlcp_testkit::scripted::cut_in_and_ordinary;

    #[test]
    fn counts_recall_false_alerts_and_fault() {
        let (cut, safe) = cut_in_and_ordinary();
        let tc = 5.17;
        let truths = [
            KnownTruth {
                kind: "cut_in_collision".into(),
                collision: Some((0, 1, tc)),
                at_fault_id: Some(1),
            },
            KnownTruth {
                kind: "safe".into(),
                collision: None,
                at_fault_id: None,
            },
            // Wrong truth on purpose: fault must count as wrong, time as missed.
            KnownTruth {
                kind: "cut_in_collision".into(),
                collision: Some((0, 1, tc)),
                at_fault_id: Some(0),
            },
        ];
        let logs = [(&cut, &truths[0]), (&safe, &truths[1]), (&cut, &truths[2])];
        let r = evaluate(
            &logs,
            &TtcRule::default(),
            &ScanSettings::default(),
            &FaultConfig::default(),
        )
        .unwrap();
        assert_eq!((r.n_logs, r.n_collisions, r.n_detected), (3, 2, 2));
        assert_eq!(r.alerted_1s, 2);
        assert_eq!((r.fault_known, r.fault_right), (2, 1));
        assert!((r.safe_hours - 0.1).abs() < 1e-9);
        assert_eq!(r.safe_alerts, 0);
        assert_eq!(r.false_alerts_per_hour, 0.0);
        assert!(render_markdown(&[r]).contains("| ttc<2.5s | 3 | 2 |"));
    }
}
