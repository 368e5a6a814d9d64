//! Severity, fault shares and the worst events of a set of scan events (pure).

use super::load::{EventRec, ScanSet};
use super::stats::{summarize, Summary};
use serde::Serialize;
use std::cmp::Ordering;
use std::collections::BTreeMap;

/// One histogram bin `[lo, hi)`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Bin {
    pub lo: f64,
    pub hi: f64,
    pub count: u64,
}

/// How severe the events were.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct SeverityStats {
    pub collisions: u64,
    /// Collisions preceded by an alert, and those alerted at least 1 s / 3 s ahead.
    pub collisions_alerted: u64,
    pub collisions_alerted_1s: u64,
    pub collisions_alerted_3s: u64,
    /// Lead time of the alerted collisions (s).
    pub lead_time_s: Summary,
    pub lead_time_histogram: Vec<Bin>,
    /// Closing speed at collision (m/s).
    pub closing_speed_mps: Summary,
    /// Alerts not followed by a collision (near misses): smallest gap (m) and TTC (s).
    pub near_misses: u64,
    pub near_miss_min_gap_m: Summary,
    pub near_miss_min_ttc_s: Summary,
}

fn bin_width(range: f64) -> f64 {
    [0.1, 0.25, 0.5, 1.0, 2.0, 5.0]
        .into_iter()
        .find(|w| range / w <= 16.0)
        .unwrap_or(10.0)
}

/// A histogram of finite `values` with a round bin width (empty for no values).
pub fn histogram(values: &[f64]) -> Vec<Bin> {
    let v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    let (Some(lo), Some(hi)) = (
        v.iter().copied().reduce(f64::min),
        v.iter().copied().reduce(f64::max),
    ) else {
        return Vec::new();
    };
    let w = bin_width(hi - lo);
    let start = (lo / w).floor() * w;
    let n = (((hi - start) / w).floor() as usize + 1).min(1000);
    let mut bins: Vec<Bin> = (0..n)
        .map(|i| Bin {
            lo: start + i as f64 * w,
            hi: start + (i + 1) as f64 * w,
            count: 0,
        })
        .collect();
    for x in v {
        let i = (((x - start) / w).floor() as usize).min(n - 1);
        bins[i].count += 1;
    }
    bins
}

/// The severity of `events`.
pub fn severity(events: &[EventRec]) -> SeverityStats {
    let collisions: Vec<&EventRec> = events.iter().filter(|e| e.collision).collect();
    let leads: Vec<f64> = collisions.iter().filter_map(|e| e.lead_time_s).collect();
    let near: Vec<&EventRec> = events
        .iter()
        .filter(|e| !e.collision && e.collision_t.is_none())
        .collect();
    let count = |min: f64| leads.iter().filter(|&&l| l >= min).count() as u64;
    SeverityStats {
        collisions: collisions.len() as u64,
        collisions_alerted: leads.len() as u64,
        collisions_alerted_1s: count(1.0),
        collisions_alerted_3s: count(3.0),
        lead_time_s: summarize(leads.iter().copied()),
        lead_time_histogram: histogram(&leads),
        closing_speed_mps: summarize(collisions.iter().filter_map(|e| e.closing_speed_mps)),
        near_misses: near.len() as u64,
        near_miss_min_gap_m: summarize(near.iter().filter_map(|e| e.min_gap_m)),
        near_miss_min_ttc_s: summarize(near.iter().filter_map(|e| e.min_ttc_s)),
    }
}

/// Who was at fault under one rule.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct FaultRow {
    pub rule: String,
    pub ego: u64,
    pub other: u64,
    pub unclear: u64,
    pub total: u64,
    /// Share of these events with the ego at fault (`None` when there are none).
    pub ego_share: Option<f64>,
}

/// Fault shares by rule, for collisions and for alerts.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Fault {
    pub collisions: Vec<FaultRow>,
    pub alerts: Vec<FaultRow>,
    pub collisions_ego_share: Option<f64>,
    pub alerts_ego_share: Option<f64>,
}

fn fault_rows<'a>(events: impl Iterator<Item = &'a EventRec>) -> (Vec<FaultRow>, Option<f64>) {
    let mut by: BTreeMap<&str, FaultRow> = BTreeMap::new();
    let (mut ego, mut total) = (0u64, 0u64);
    for e in events {
        let r = by.entry(e.rule.as_str()).or_insert_with(|| FaultRow {
            rule: e.rule.clone(),
            ..FaultRow::default()
        });
        match e.at_fault.as_str() {
            "ego" => r.ego += 1,
            "other" => r.other += 1,
            _ => r.unclear += 1,
        }
        r.total += 1;
        ego += u64::from(e.at_fault == "ego");
        total += 1;
    }
    let share = |a: u64, n: u64| (n > 0).then(|| a as f64 / n as f64);
    let rows = by
        .into_values()
        .map(|mut r| {
            r.ego_share = share(r.ego, r.total);
            r
        })
        .collect();
    (rows, share(ego, total))
}

/// Fault shares of `events`.
pub fn fault_shares(events: &[EventRec]) -> Fault {
    let (collisions, c) = fault_rows(events.iter().filter(|e| e.collision));
    let (alerts, a) = fault_rows(events.iter().filter(|e| !e.collision));
    Fault {
        collisions,
        alerts,
        collisions_ego_share: c,
        alerts_ego_share: a,
    }
}

/// One of the worst events.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WorstEvent {
    pub rank: usize,
    pub scan: usize,
    pub log: String,
    pub event: u64,
    pub group: Option<String>,
    pub kind: String,
    pub ego_id: u64,
    pub other_id: u64,
    pub start_t: f64,
    pub end_t: f64,
    pub collision_t: Option<f64>,
    pub lead_time_s: Option<f64>,
    pub peak_score: Option<f64>,
    pub closing_speed_mps: Option<f64>,
    pub min_gap_m: Option<f64>,
    pub min_ttc_s: Option<f64>,
    pub at_fault: String,
    pub rule: String,
    /// The fault rules' evidence (JSON text from the scan).
    pub evidence: String,
    /// The event's plot (PNG, relative to the report folder), when drawn.
    pub plot: Option<String>,
    /// A collision's impact, from the scan's `evidence.contact.impact`.
    pub impact: Option<Impact>,
    /// A collision's pre-crash record, read back from its log by the caller (the report
    /// itself reads only scan outputs); `None` when not made.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pre_crash: Option<EventRecord>,
}

/// A table and a plot about one worst event that the caller made from the event's log (the
/// pre-crash record of a collision): shown on the report's page under the event.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct EventRecord {
    pub title: String,
    /// What the cells hold.
    pub legend: String,
    /// Column names of `rows`.
    pub columns: Vec<String>,
    pub rows: Vec<Vec<String>>,
    /// The plot's PNG (an SVG beside it), relative to the report folder, when drawn.
    pub plot: Option<String>,
    /// Every value of the record (report.json).
    pub data: serde_json::Value,
}

/// Both vehicles' motion at a collision (the scan's `evidence.contact.impact`; m/s).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Impact {
    pub ego_speed_mps: Option<f64>,
    pub other_speed_mps: Option<f64>,
    pub relative_speed_mps: Option<f64>,
    pub ego_delta_v_mps: Option<f64>,
    pub other_delta_v_mps: Option<f64>,
    pub recorded_impact: bool,
    /// The recorded impact falls between two samples (no sample shows the boxes overlapping).
    pub between_samples: bool,
}

impl Impact {
    /// The impact in a scan's evidence JSON, if it has one.
    pub fn from_evidence(evidence: &str) -> Option<Impact> {
        let v: serde_json::Value = serde_json::from_str(evidence).ok()?;
        let i = v.get("contact")?.get("impact")?;
        let f = |k: &str| i.get(k).and_then(serde_json::Value::as_f64);
        Some(Impact {
            ego_speed_mps: f("ego_speed_mps"),
            other_speed_mps: f("other_speed_mps"),
            relative_speed_mps: f("relative_speed_mps"),
            ego_delta_v_mps: f("ego_delta_v_mps"),
            other_delta_v_mps: f("other_delta_v_mps"),
            recorded_impact: i
                .get("recorded_impact")
                .and_then(serde_json::Value::as_bool)
                .unwrap_or(false),
            between_samples: i
                .get("between_samples")
                .and_then(serde_json::Value::as_bool)
                .unwrap_or(false),
        })
    }
}

/// `None` sorts last in either direction.
fn cmp_opt(a: Option<f64>, b: Option<f64>, descending: bool) -> Ordering {
    match (a, b) {
        (Some(x), Some(y)) if descending => y.total_cmp(&x),
        (Some(x), Some(y)) => x.total_cmp(&y),
        (Some(_), None) => Ordering::Less,
        (None, Some(_)) => Ordering::Greater,
        (None, None) => Ordering::Equal,
    }
}

/// The worst-first order (see the module docs of [`super`]).
fn worse(a: &EventRec, b: &EventRec) -> Ordering {
    b.collision.cmp(&a.collision).then_with(|| {
        if a.collision {
            cmp_opt(a.closing_speed_mps, b.closing_speed_mps, true)
        } else {
            cmp_opt(a.min_ttc_s, b.min_ttc_s, false).then(cmp_opt(a.peak_score, b.peak_score, true))
        }
    })
}

/// The `n` worst events (ties in scan order); `groups[i]` is the group of event `i`.
pub fn worst_events(set: &ScanSet, groups: &[Option<String>], n: usize) -> Vec<WorstEvent> {
    let mut idx: Vec<usize> = (0..set.events.len()).collect();
    let cmp = |&a: &usize, &b: &usize| worse(&set.events[a], &set.events[b]).then(a.cmp(&b));
    if n < idx.len() && n > 0 {
        idx.select_nth_unstable_by(n - 1, cmp);
        idx.truncate(n);
    }
    idx.truncate(n);
    idx.sort_by(cmp);
    idx.into_iter()
        .enumerate()
        .map(|(rank, i)| {
            let e = &set.events[i];
            WorstEvent {
                rank: rank + 1,
                scan: e.scan,
                log: e.log.clone(),
                event: e.number,
                group: groups.get(i).cloned().flatten(),
                kind: if e.collision { "collision" } else { "alert" }.into(),
                ego_id: e.ego_id,
                other_id: e.other_id,
                start_t: e.start_t,
                end_t: e.end_t,
                collision_t: e.collision_t,
                lead_time_s: e.lead_time_s,
                peak_score: e.peak_score,
                closing_speed_mps: e.closing_speed_mps,
                min_gap_m: e.min_gap_m,
                min_ttc_s: e.min_ttc_s,
                at_fault: e.at_fault.clone(),
                rule: e.rule.clone(),
                evidence: e.evidence.clone(),
                plot: None,
                impact: if e.collision {
                    Impact::from_evidence(&e.evidence)
                } else {
                    None
                },
                pre_crash: None,
            }
        })
        .collect()
}
