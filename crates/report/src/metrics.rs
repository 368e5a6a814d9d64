//! The report's numbers (pure: scan records in, [`Report`] out): exposure, counts and rates per
//! fleet and group, baseline ratios, and the notices for empty, failed, zero-exposure and
//! mixed-model input. Severity, fault shares and the worst events are in [`super::severity`].

use super::group::{GroupBy, Meta};
use super::load::{EventRec, LogRec, ScanInfo, ScanSet};
use super::severity::{fault_shares, severity, worst_events, Fault, SeverityStats, WorstEvent};
use super::stats::{Rate, Ratio};
use serde::Serialize;
use std::collections::{BTreeMap, HashMap};

/// Kilometres per mile.
pub const KM_PER_MI: f64 = 1.609_344;

/// The distance unit of the rates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Units {
    Km,
    Mi,
}

impl Units {
    pub fn name(self) -> &'static str {
        match self {
            Units::Km => "km",
            Units::Mi => "mi",
        }
    }
    /// `km` in this unit.
    pub fn from_km(self, km: f64) -> f64 {
        match self {
            Units::Km => km,
            Units::Mi => km / KM_PER_MI,
        }
    }
}

/// How the report is made.
#[derive(Clone, Debug)]
pub struct ReportOptions {
    pub group_by: Option<GroupBy>,
    pub meta: Option<Meta>,
    /// A known collision rate per million `units` to compare with.
    pub baseline: Option<f64>,
    pub units: Units,
    pub top_n: usize,
    /// Confidence level of the intervals (0.95).
    pub level: f64,
}

impl Default for ReportOptions {
    fn default() -> Self {
        ReportOptions {
            group_by: None,
            meta: None,
            baseline: None,
            units: Units::Km,
            top_n: 10,
            level: 0.95,
        }
    }
}

/// Logs by status.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct LogCounts {
    pub read: u64,
    pub failed: u64,
    pub skipped: u64,
}

/// Exposure of a group.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Exposure {
    pub hours: f64,
    pub km: f64,
    /// Distance in the report's unit.
    pub distance: f64,
    pub actors_met: u64,
}

/// Event counts of a group.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Counts {
    pub alerts: u64,
    pub collisions: u64,
    /// Collisions with the ego at fault.
    pub at_fault_collisions: u64,
    /// Collisions preceded by an alert.
    pub alerted_collisions: u64,
    /// Alerts graded `serious_conflict`: no collision followed, but the pair came within 1.5 s
    /// of contact or 0.5 m ([`mlcp_scan::grade`]).
    pub serious_conflicts: u64,
    /// Alerts with a grade (scans of schema version 3 on); the others' grades are unknown.
    pub graded_alerts: u64,
}

/// The rates of a group (per 1,000 / 1,000,000 of the report's unit, per hour).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Rates {
    pub alerts_per_1k: Rate,
    pub alerts_per_hour: Rate,
    pub collisions_per_1m: Rate,
    pub at_fault_collisions_per_1m: Rate,
    /// Serious conflicts per 1,000 of the unit and per hour.
    pub serious_conflicts_per_1k: Rate,
    pub serious_conflicts_per_hour: Rate,
}

/// Ratios of a group's collision rates to the baseline.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BaselineRatios {
    pub collisions: Ratio,
    pub at_fault_collisions: Ratio,
}

/// Everything about one group (or the whole fleet).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GroupStats {
    pub name: String,
    pub logs: LogCounts,
    pub exposure: Exposure,
    pub counts: Counts,
    pub rates: Rates,
    pub baseline: Option<BaselineRatios>,
}

/// Something the reader must know (empty input, failed logs, mixed models, …).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Notice {
    pub kind: String,
    pub message: String,
}

/// A log that could not be read.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FailedLog {
    pub log: String,
    pub error: String,
}

/// The whole report (`report.json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    pub tool_version: String,
    pub units: String,
    pub confidence_level: f64,
    pub baseline_per_1m: Option<f64>,
    pub scans: Vec<ScanInfo>,
    pub mixed_models: bool,
    pub notices: Vec<Notice>,
    pub fleet: GroupStats,
    pub group_by: Option<String>,
    pub groups: Vec<GroupStats>,
    pub severity: SeverityStats,
    pub fault: Fault,
    pub worst_events: Vec<WorstEvent>,
    /// The first 100 logs that could not be read.
    pub failed_logs: Vec<FailedLog>,
}

#[derive(Default)]
struct Acc {
    logs: LogCounts,
    hours: f64,
    km: f64,
    actors_met: u64,
    counts: Counts,
}

impl Acc {
    fn add_log(&mut self, l: &LogRec) {
        match l.status.as_str() {
            "ok" => {
                self.logs.read += 1;
                self.hours += l.driven_s.unwrap_or(0.0) / 3600.0;
                self.km += l.distance_km.unwrap_or(0.0);
                self.actors_met += l.n_actors.unwrap_or(1).saturating_sub(1);
            }
            "skipped" => self.logs.skipped += 1,
            _ => self.logs.failed += 1,
        }
    }
    fn add_event(&mut self, e: &EventRec) {
        if e.collision {
            self.counts.collisions += 1;
            self.counts.at_fault_collisions += u64::from(e.at_fault == "ego");
            self.counts.alerted_collisions += u64::from(e.lead_time_s.is_some());
        } else {
            self.counts.alerts += 1;
            self.counts.graded_alerts += u64::from(e.grade.is_some());
            self.counts.serious_conflicts +=
                u64::from(e.grade.as_deref() == Some("serious_conflict"));
        }
    }
    fn finish(self, name: String, o: &ReportOptions) -> GroupStats {
        let distance = o.units.from_km(self.km);
        let c = &self.counts;
        let rates = Rates {
            alerts_per_1k: Rate::new(c.alerts, distance, 1e3, o.level),
            alerts_per_hour: Rate::new(c.alerts, self.hours, 1.0, o.level),
            collisions_per_1m: Rate::new(c.collisions, distance, 1e6, o.level),
            at_fault_collisions_per_1m: Rate::new(c.at_fault_collisions, distance, 1e6, o.level),
            serious_conflicts_per_1k: Rate::new(c.serious_conflicts, distance, 1e3, o.level),
            serious_conflicts_per_hour: Rate::new(c.serious_conflicts, self.hours, 1.0, o.level),
        };
        let baseline = o.baseline.map(|b| BaselineRatios {
            collisions: rates.collisions_per_1m.ratio_to(b),
            at_fault_collisions: rates.at_fault_collisions_per_1m.ratio_to(b),
        });
        GroupStats {
            name,
            logs: self.logs,
            exposure: Exposure {
                hours: self.hours,
                km: self.km,
                distance,
                actors_met: self.actors_met,
            },
            counts: self.counts,
            rates,
            baseline,
        }
    }
}

fn notice(kind: &str, message: String) -> Notice {
    Notice {
        kind: kind.into(),
        message,
    }
}

fn input_notices(set: &ScanSet, fleet: &GroupStats) -> Vec<Notice> {
    let mut n = Vec::new();
    let l = &fleet.logs;
    if set.logs.is_empty() {
        n.push(notice(
            "empty",
            "The scans contain no logs: there is nothing to report.".into(),
        ));
    } else if l.read == 0 {
        n.push(notice(
            "no_logs_read",
            format!(
                "No log could be read ({} failed, {} skipped): every rate is undefined.",
                l.failed, l.skipped
            ),
        ));
    } else if l.failed > 0 {
        n.push(notice(
            "failed_logs",
            format!(
                "{} of {} logs could not be read and are not in the exposure or the rates.",
                l.failed,
                l.read + l.failed
            ),
        ));
    }
    if l.read > 0 && !(fleet.exposure.km > 0.0 && fleet.exposure.hours > 0.0) {
        n.push(notice(
            "zero_exposure",
            format!(
                "Zero exposure: the logs read cover {:.3} km and {:.4} h; rates per distance or time \
                 with zero exposure are undefined and shown as \u{2014}.",
                fleet.exposure.km, fleet.exposure.hours
            ),
        ));
    }
    let mut seen: HashMap<&str, usize> = HashMap::new();
    for lg in set.logs.iter().filter(|l| l.status == "ok") {
        *seen.entry(lg.log.as_str()).or_default() += 1;
    }
    let dup = seen.values().filter(|&&c| c > 1).count();
    if dup > 0 {
        n.push(notice(
            "duplicate_logs",
            format!("{dup} logs appear in more than one scan and are counted once per scan."),
        ));
    }
    n
}

fn model_notices(scans: &[ScanInfo]) -> (bool, Vec<Notice>) {
    let mut by_key: BTreeMap<String, Vec<&str>> = BTreeMap::new();
    for s in scans {
        by_key.entry(s.model_key()).or_default().push(&s.dir);
    }
    let mut n = Vec::new();
    let mixed = by_key.len() > 1;
    if mixed {
        let list: Vec<String> = scans
            .iter()
            .map(|s| {
                format!(
                    "{}: {} (model data {}, threshold {})",
                    s.dir,
                    s.scorer,
                    s.model_data_sha256.get(..12).unwrap_or("unknown"),
                    s.threshold.map_or("unknown".into(), |t| format!("{t:.3}"))
                )
            })
            .collect();
        n.push(notice(
            "mixed_models",
            format!(
                "Mixed model versions: the scans were made with {} different scorers or models, so \
                 their alerts are not comparable and the pooled alert rates mix them. {}",
                by_key.len(),
                list.join("; ")
            ),
        ));
    }
    if let Some(s) = scans.iter().find(|s| !s.has_traces) {
        n.push(notice(
            "no_traces",
            format!(
                "{} has no traces.parquet (scanned by an older version): its events have no \
                 bird's-eye plots.",
                s.dir
            ),
        ));
    }
    (mixed, n)
}

/// The report over `set`.
pub fn build(set: &ScanSet, o: &ReportOptions) -> Report {
    let meta = o.meta.as_ref();
    let group_of = |scan: usize, log: &str| -> Option<String> {
        let by = o.group_by.as_ref()?;
        let dir = set.scans.get(scan).map_or("", |s| s.dir.as_str());
        Some(by.group_of(dir, log, meta))
    };
    let mut fleet = Acc::default();
    let mut groups: BTreeMap<String, Acc> = BTreeMap::new();
    let mut log_group: HashMap<(usize, &str), String> = HashMap::new();
    for l in &set.logs {
        fleet.add_log(l);
        if let Some(g) = group_of(l.scan, &l.log) {
            groups.entry(g.clone()).or_default().add_log(l);
            log_group.insert((l.scan, l.log.as_str()), g);
        }
    }
    let mut event_groups = Vec::with_capacity(set.events.len());
    for e in &set.events {
        fleet.add_event(e);
        let g = log_group
            .get(&(e.scan, e.log.as_str()))
            .cloned()
            .or_else(|| group_of(e.scan, &e.log));
        if let Some(g) = &g {
            groups.entry(g.clone()).or_default().add_event(e);
        }
        event_groups.push(g);
    }
    let fleet = fleet.finish("fleet".into(), o);
    let mut notices = input_notices(set, &fleet);
    let (mixed, mn) = model_notices(&set.scans);
    notices.extend(mn);
    if let Some(GroupBy::Meta { .. }) = &o.group_by {
        let unmapped = groups
            .get(super::group::UNMAPPED)
            .map_or(0, |a| a.logs.read + a.logs.failed + a.logs.skipped);
        if unmapped > 0 {
            notices.push(notice(
                "unmapped_logs",
                format!(
                    "{unmapped} logs have no row in --meta and are grouped as \"{}\".",
                    super::group::UNMAPPED
                ),
            ));
        }
    }
    let failed_logs = set
        .logs
        .iter()
        .filter(|l| l.status == "error")
        .take(100)
        .map(|l| FailedLog {
            log: l.log.clone(),
            error: l.error.clone(),
        })
        .collect();
    Report {
        tool_version: env!("CARGO_PKG_VERSION").into(),
        units: o.units.name().into(),
        confidence_level: o.level,
        baseline_per_1m: o.baseline,
        scans: set.scans.clone(),
        mixed_models: mixed,
        notices,
        fleet,
        group_by: o.group_by.as_ref().map(|g| g.name().to_string()),
        groups: groups
            .into_iter()
            .map(|(name, acc)| acc.finish(name, o))
            .collect(),
        severity: severity(&set.events),
        fault: fault_shares(&set.events),
        worst_events: worst_events(set, &event_groups, o.top_n),
        failed_logs,
    }
}

#[cfg(test)]
#[path = "metrics_tests.rs"]
mod tests;
