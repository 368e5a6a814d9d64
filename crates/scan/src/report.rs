//! Scan outputs as data: the events table, the per-log table, the event traces, and the console
//! table (rendered to a `String`; the command decides where they go).

use super::events::Event;
use super::severity::{Severity, TracePoint};
use polars::prelude::*;
use serde::Serialize;

/// One row of `logs.csv`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LogRow {
    pub log: String,
    /// `mcap`, `highd`, `csv`, `parquet`, or empty when unknown.
    pub format: String,
    /// `ok`, `error` or `skipped`.
    pub status: String,
    pub error: String,
    pub duration_s: Option<f64>,
    pub distance_km: Option<f64>,
    pub n_actors: Option<u64>,
    pub n_alerts: u64,
    pub n_collisions: u64,
    /// Touches that are not crashes ([`super::contact`]).
    pub n_contacts: u64,
    /// Gaps that split a track ([`mlcp_features::condition`]); `None` when the log was not scanned.
    pub n_gaps: Option<u64>,
    /// Absolute time of the log's `t = 0` (ns since the Unix epoch, UTC), when its format
    /// records one (MCAP); `None` for tables, highD and CommonRoad.
    pub start_time_ns: Option<i64>,
}

/// An event with the log it came from.
#[derive(Clone, Debug)]
pub struct LogEvent {
    pub log: String,
    /// The log's [`LogRow::start_time_ns`]: the event's absolute times are this plus its
    /// relative seconds.
    pub log_start_ns: Option<i64>,
    pub event: Event,
}

/// Version of the scan's output tables (`events`, `logs`, `traces`), written to `summary.json`
/// as `schema_version`; `docs/formats.md`, "Scan outputs", lists the columns of each version.
pub const SCHEMA_VERSION: u32 = 3;

/// The type of every absolute time in the outputs: nanoseconds since the Unix epoch, UTC.
pub fn timestamp_type() -> DataType {
    DataType::Datetime(TimeUnit::Nanoseconds, Some(TimeZone::UTC))
}

/// An actor id as the outputs write it: `Int64`, the same 64 bits, so an id above
/// `i64::MAX` (possible only in a canonical table's `actor_id`) reads negative.
pub fn id_i64(id: u64) -> i64 {
    id as i64
}

/// The absolute time of `t` seconds after `start_ns`, in ns (`None` without a start, or when
/// `t` is not finite or the sum leaves the i64 range).
pub fn absolute_ns(start_ns: Option<i64>, t: f64) -> Option<i64> {
    let start = start_ns?;
    let off = (t * 1e9).round();
    if !off.is_finite() || off.abs() >= 9.2e18 {
        return None;
    }
    start.checked_add(off as i64)
}

/// A column of absolute times (ns) typed as [`timestamp_type`].
fn timestamps(name: &str, ns: Vec<Option<i64>>) -> PolarsResult<Column> {
    Ok(Series::new(name.into(), ns).cast(&timestamp_type())?.into())
}

/// What the scan knows about an event beyond [`LogEvent`]: its number in the log (1-based, in
/// the order of `LogScan.events`) and its severity (read from the frame).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EventDetail {
    pub number: u64,
    pub severity: Severity,
    /// An alert's grade ([`crate::grade`]); `None` for other events.
    pub grade: Option<crate::grade::Graded>,
}

/// Event numbers by order within each log (the numbering when no details are given).
fn numbers_in_order(rows: &[LogEvent]) -> Vec<u64> {
    let mut seen: std::collections::HashMap<&str, u64> = std::collections::HashMap::new();
    rows.iter()
        .map(|r| {
            let n = seen.entry(r.log.as_str()).or_insert(0);
            *n += 1;
            *n
        })
        .collect()
}

/// An event's trace (`traces.parquet`): the log, the event's number, and its points.
#[derive(Clone, Debug)]
pub struct EventTrace {
    pub log: String,
    /// The log's [`LogRow::start_time_ns`], for the points' absolute `time`.
    pub log_start_ns: Option<i64>,
    pub number: u64,
    /// Lane width of the ego's road frame (m).
    pub lane_width_m: f64,
    pub points: Vec<TracePoint>,
}

/// The events table (`events.csv`, `events.parquet`) without details: events are numbered in
/// order within each log and the severity columns are null.
pub fn events_frame(rows: &[LogEvent]) -> PolarsResult<DataFrame> {
    events_frame_detailed(rows, None)
}

/// The events table with each event's [`EventDetail`] (`details[i]` belongs to `rows[i]`).
pub fn events_frame_detailed(
    rows: &[LogEvent],
    details: Option<&[EventDetail]>,
) -> PolarsResult<DataFrame> {
    if details.is_some_and(|d| d.len() != rows.len()) {
        return Err(PolarsError::ShapeMismatch(
            "one event detail per event is needed".into(),
        ));
    }
    let numbers = match details {
        Some(d) => d.iter().map(|x| x.number).collect(),
        None => numbers_in_order(rows),
    };
    let f = |g: fn(&Event) -> f64| rows.iter().map(|r| g(&r.event)).collect::<Vec<f64>>();
    let o = |g: fn(&Event) -> Option<f64>| {
        rows.iter()
            .map(|r| g(&r.event))
            .collect::<Vec<Option<f64>>>()
    };
    let s = |g: fn(&Event) -> &str| {
        rows.iter()
            .map(|r| g(&r.event).to_string())
            .collect::<Vec<String>>()
    };
    let sev = |g: fn(&Severity) -> Option<f64>| match details {
        Some(d) => d.iter().map(|x| g(&x.severity)).collect::<Vec<_>>(),
        None => vec![None; rows.len()],
    };
    let graded = |g: fn(&crate::grade::Graded) -> f64| match details {
        Some(d) => d
            .iter()
            .map(|x| x.grade.as_ref().map(g).filter(|v| v.is_finite()))
            .collect::<Vec<_>>(),
        None => vec![None; rows.len()],
    };
    let grades: Vec<Option<&str>> = match details {
        Some(d) => d
            .iter()
            .map(|x| x.grade.map(|g| g.grade.as_str()))
            .collect(),
        None => vec![None; rows.len()],
    };
    let cols = vec![
        Column::new(
            "log".into(),
            rows.iter().map(|r| r.log.clone()).collect::<Vec<_>>(),
        ),
        Column::new("event".into(), numbers),
        Column::new(
            "ego_id".into(),
            rows.iter()
                .map(|r| id_i64(r.event.ego_id))
                .collect::<Vec<i64>>(),
        ),
        Column::new(
            "other_id".into(),
            rows.iter()
                .map(|r| id_i64(r.event.other_id))
                .collect::<Vec<i64>>(),
        ),
        Column::new("kind".into(), s(|e| e.kind.as_str())),
        Column::new("start_t".into(), f(|e| e.start_t)),
        Column::new("end_t".into(), f(|e| e.end_t)),
        Column::new("peak_score".into(), o(|e| e.peak_score)),
        Column::new("peak_t".into(), o(|e| e.peak_t)),
        Column::new(
            "source".into(),
            rows.iter()
                .map(|r| r.event.source)
                .collect::<Vec<Option<&str>>>(),
        ),
        Column::new("collision_t".into(), o(|e| e.collision_t)),
        Column::new("lead_time_s".into(), o(|e| e.lead_time_s)),
        Column::new("at_fault".into(), s(|e| e.fault.at_fault.as_str())),
        Column::new(
            "at_fault_id".into(),
            rows.iter()
                .map(|r| r.event.fault.at_fault_id.map(id_i64))
                .collect::<Vec<Option<i64>>>(),
        ),
        Column::new("rule".into(), s(|e| e.fault.rule.as_str())),
        Column::new("closing_speed_mps".into(), sev(|s| s.closing_speed_mps)),
        Column::new("min_gap_m".into(), sev(|s| s.min_gap_m)),
        Column::new("min_ttc_s".into(), sev(|s| s.min_ttc_s)),
        Column::new("evidence".into(), s(|e| e.fault.evidence.as_str())),
        timestamps(
            "start_time",
            rows.iter()
                .map(|r| absolute_ns(r.log_start_ns, r.event.start_t))
                .collect(),
        )?,
        timestamps(
            "end_time",
            rows.iter()
                .map(|r| absolute_ns(r.log_start_ns, r.event.end_t))
                .collect(),
        )?,
        timestamps(
            "collision_time",
            rows.iter()
                .map(|r| {
                    r.event
                        .collision_t
                        .and_then(|t| absolute_ns(r.log_start_ns, t))
                })
                .collect(),
        )?,
        Column::new("grade".into(), grades),
        Column::new("closest_gap_m".into(), graded(|g| g.closest_gap_m)),
        Column::new("closest_ttc_s".into(), graded(|g| g.closest_ttc_s)),
    ];
    DataFrame::new_infer_height(cols)
}

/// The per-log table (`logs.csv`) with a null `driven_s` column.
pub fn logs_frame(rows: &[LogRow]) -> PolarsResult<DataFrame> {
    logs_frame_detailed(rows, None)
}

/// The per-log table; `driven_s[i]` is the time covered by log `i`'s ego samples, gaps > 1 s
/// left out (s; [`super::LogScan::driven_s`]).
pub fn logs_frame_detailed(
    rows: &[LogRow],
    driven_s: Option<&[Option<f64>]>,
) -> PolarsResult<DataFrame> {
    if driven_s.is_some_and(|d| d.len() != rows.len()) {
        return Err(PolarsError::ShapeMismatch(
            "one driven_s per log row is needed".into(),
        ));
    }
    let driven = driven_s.map_or_else(|| vec![None; rows.len()], <[Option<f64>]>::to_vec);
    let s = |g: fn(&LogRow) -> &str| {
        rows.iter()
            .map(|r| g(r).to_string())
            .collect::<Vec<String>>()
    };
    let cols = vec![
        Column::new("log".into(), s(|r| &r.log)),
        Column::new("format".into(), s(|r| &r.format)),
        Column::new("status".into(), s(|r| &r.status)),
        Column::new("error".into(), s(|r| &r.error)),
        Column::new(
            "duration_s".into(),
            rows.iter().map(|r| r.duration_s).collect::<Vec<_>>(),
        ),
        Column::new(
            "distance_km".into(),
            rows.iter().map(|r| r.distance_km).collect::<Vec<_>>(),
        ),
        Column::new("driven_s".into(), driven),
        Column::new(
            "n_actors".into(),
            rows.iter().map(|r| r.n_actors).collect::<Vec<_>>(),
        ),
        Column::new(
            "n_alerts".into(),
            rows.iter().map(|r| r.n_alerts).collect::<Vec<u64>>(),
        ),
        Column::new(
            "n_collisions".into(),
            rows.iter().map(|r| r.n_collisions).collect::<Vec<u64>>(),
        ),
        Column::new(
            "n_contacts".into(),
            rows.iter().map(|r| r.n_contacts).collect::<Vec<u64>>(),
        ),
        Column::new(
            "n_gaps".into(),
            rows.iter().map(|r| r.n_gaps).collect::<Vec<Option<u64>>>(),
        ),
        timestamps("start_time", rows.iter().map(|r| r.start_time_ns).collect())?,
    ];
    DataFrame::new_infer_height(cols)
}

/// Columns of `traces.parquet`, after `log`, `event` and `t`: the ego's and the other's pose.
pub const TRACE_POSE_COLUMNS: [&str; 10] = [
    "ego_x",
    "ego_y",
    "ego_yaw",
    "ego_length",
    "ego_width",
    "other_x",
    "other_y",
    "other_yaw",
    "other_length",
    "other_width",
];

/// Columns of `traces.parquet` after the world poses: both vehicles in the ego's road frame
/// (s along the road, d across it to the left, heading relative to the road), and the lane
/// width. Traces written before these columns existed lack them.
pub const TRACE_ROAD_COLUMNS: [&str; 7] = [
    "ego_s",
    "ego_d",
    "ego_rel_yaw",
    "other_s",
    "other_d",
    "other_rel_yaw",
    "lane_width_m",
];

/// The traces table (`traces.parquet`): one row per trace point — `log`, `event`, `t`, the
/// world poses ([`TRACE_POSE_COLUMNS`]), the road poses ([`TRACE_ROAD_COLUMNS`]), `score`
/// (null where the window was not scored) and `time` (`t` as a UTC instant, null without a log
/// start).
pub fn traces_frame(traces: &[EventTrace]) -> PolarsResult<DataFrame> {
    let n: usize = traces.iter().map(|t| t.points.len()).sum();
    let mut log = Vec::with_capacity(n);
    let mut event = Vec::with_capacity(n);
    let mut t = Vec::with_capacity(n);
    let mut score = Vec::with_capacity(n);
    let mut time = Vec::with_capacity(n);
    let mut pose: Vec<Vec<f64>> = (0..10).map(|_| Vec::with_capacity(n)).collect();
    let mut road: Vec<Vec<f64>> = (0..7).map(|_| Vec::with_capacity(n)).collect();
    for tr in traces {
        for p in &tr.points {
            log.push(tr.log.clone());
            event.push(tr.number);
            t.push(p.t);
            score.push(p.score);
            time.push(absolute_ns(tr.log_start_ns, p.t));
            for (k, v) in p.ego.iter().chain(&p.other).enumerate() {
                pose[k].push(*v);
            }
            let lane = [tr.lane_width_m];
            for (k, v) in p
                .ego_road
                .iter()
                .chain(&p.other_road)
                .chain(&lane)
                .enumerate()
            {
                road[k].push(*v);
            }
        }
    }
    let mut cols = vec![
        Column::new("log".into(), log),
        Column::new("event".into(), event),
        Column::new("t".into(), t),
    ];
    for (name, v) in TRACE_POSE_COLUMNS.iter().zip(pose) {
        cols.push(Column::new((*name).into(), v));
    }
    for (name, v) in TRACE_ROAD_COLUMNS.iter().zip(road) {
        cols.push(Column::new((*name).into(), v));
    }
    cols.push(Column::new("score".into(), score));
    cols.push(timestamps("time", time)?);
    DataFrame::new_infer_height(cols)
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map(|x| format!("{x:.digits$}"))
        .unwrap_or_else(|| "-".into())
}

/// The console table: up to `max_rows` events (collisions first), then a totals line.
pub fn render_table(events: &[LogEvent], logs: &[LogRow], max_rows: usize) -> String {
    let mut order: Vec<&LogEvent> = events.iter().collect();
    order.sort_by_key(|e| e.event.kind != super::EventKind::Collision);
    let mut out = String::new();
    if !order.is_empty() {
        out.push_str(&format!(
            "{:<28} {:>6} {:>6} {:<9} {:>8} {:>8} {:>6} {:<9} {:>6} {:<7} {:<16}\n",
            "log",
            "ego",
            "other",
            "kind",
            "start_s",
            "end_s",
            "peak",
            "source",
            "lead_s",
            "fault",
            "rule"
        ));
    }
    for e in order.iter().take(max_rows) {
        let ev = &e.event;
        let name: String = if e.log.chars().count() > 28 {
            let tail: Vec<char> = e.log.chars().rev().take(27).collect();
            format!("…{}", tail.into_iter().rev().collect::<String>())
        } else {
            e.log.clone()
        };
        let fault = match ev.fault.at_fault_id {
            Some(id) => format!("{}:{id}", ev.fault.at_fault.as_str()),
            None => ev.fault.at_fault.as_str().to_string(),
        };
        out.push_str(&format!(
            "{:<28} {:>6} {:>6} {:<9} {:>8.2} {:>8.2} {:>6} {:<9} {:>6} {:<7} {:<16}\n",
            name,
            ev.ego_id,
            ev.other_id,
            ev.kind.as_str(),
            ev.start_t,
            ev.end_t,
            // Three decimals: the bundled forest's vote shares are multiples of 0.005 (100 trees; a
            // tied leaf votes ½).
            opt(ev.peak_score, 3),
            ev.source.unwrap_or("-"),
            opt(ev.lead_time_s, 2),
            fault,
            ev.fault.rule.as_str()
        ));
    }
    if order.len() > max_rows {
        out.push_str(&format!(
            "… {} more events in events.csv\n",
            order.len() - max_rows
        ));
    }
    let count = |s: &str| logs.iter().filter(|l| l.status == s).count();
    let alerts: u64 = logs.iter().map(|l| l.n_alerts).sum();
    let collisions: u64 = logs.iter().map(|l| l.n_collisions).sum();
    let contacts: u64 = logs.iter().map(|l| l.n_contacts).sum();
    out.push_str(&format!(
        "{} logs scanned ({} failed, {} skipped): {} alerts, {} collisions{}\n",
        count("ok"),
        count("error"),
        count("skipped"),
        alerts,
        collisions,
        if contacts > 0 {
            format!(", {contacts} contacts (touches that are not crashes)")
        } else {
            String::new()
        }
    ));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::EventKind;
    use mlcp_fault::{FaultVerdict, Party, Rule};

    fn event(kind: EventKind, lead: Option<f64>) -> LogEvent {
        LogEvent {
            log: "logs/a_very_long_directory_name/cut_in_collision_7.mcap".into(),
            log_start_ns: None,
            event: Event {
                ego_id: 0,
                other_id: 1,
                kind,
                start_t: 10.4,
                end_t: 12.0,
                peak_score: (kind == EventKind::Alert).then_some(0.93),
                peak_t: None,
                collision_t: Some(12.07),
                lead_time_s: lead,
                source: (kind == EventKind::Alert).then_some("model+ttc"),
                fault: FaultVerdict {
                    at_fault: Party::Other,
                    at_fault_id: Some(1),
                    rule: Rule::CutIn,
                    evidence: r#"{"blame_t":9.1}"#.into(),
                },
            },
        }
    }

    fn log_row(status: &str, alerts: u64, collisions: u64) -> LogRow {
        LogRow {
            log: "x".into(),
            format: "csv".into(),
            status: status.into(),
            error: String::new(),
            duration_s: Some(1.0),
            distance_km: None,
            n_actors: Some(3),
            n_alerts: alerts,
            n_collisions: collisions,
            n_contacts: 0,
            n_gaps: None,
            start_time_ns: None,
        }
    }

    #[test]
    fn table_lists_collisions_first_and_totals() {
        let events = [
            event(EventKind::Alert, Some(1.67)),
            event(EventKind::Collision, Some(1.67)),
        ];
        let logs = [
            log_row("ok", 1, 1),
            log_row("error", 0, 0),
            log_row("skipped", 0, 0),
        ];
        let t = render_table(&events, &logs, 20);
        let lines: Vec<&str> = t.lines().collect();
        assert!(
            lines[0].starts_with("log") && lines[0].contains("lead_s"),
            "{t}"
        );
        assert!(
            lines[1].contains("collision") && lines[1].contains("other:1"),
            "{t}"
        );
        assert!(
            lines[1].starts_with('…') && lines[1].contains("cut_in_collision_7.mcap"),
            "{t}"
        );
        assert!(
            lines[2].contains("alert")
                && lines[2].contains("0.930")
                && lines[2].contains("model+ttc")
                && lines[2].contains("1.67")
        );
        assert_eq!(
            lines[3],
            "1 logs scanned (1 failed, 1 skipped): 1 alerts, 1 collisions"
        );
        let short = render_table(&events, &logs, 1);
        assert!(short.contains("… 1 more events in events.csv"), "{short}");
        assert_eq!(render_table(&[], &logs[..1], 5).lines().count(), 1);
    }

    #[test]
    fn frames_have_the_documented_columns_and_nulls() {
        let df = events_frame(&[event(EventKind::Collision, None)]).unwrap();
        let names: Vec<String> = df
            .get_column_names()
            .iter()
            .map(|s| s.to_string())
            .collect();
        for c in [
            "log",
            "ego_id",
            "other_id",
            "kind",
            "start_t",
            "end_t",
            "peak_score",
            "source",
            "collision_t",
            "lead_time_s",
            "at_fault",
            "at_fault_id",
            "rule",
            "closing_speed_mps",
            "min_gap_m",
            "min_ttc_s",
            "evidence",
            "start_time",
            "end_time",
            "collision_time",
        ] {
            assert!(names.iter().any(|n| n == c), "{c}");
        }
        assert_eq!(df.column("ego_id").unwrap().dtype(), &DataType::Int64);
        assert_eq!(df.column("at_fault_id").unwrap().dtype(), &DataType::Int64);
        // Without a log start every absolute time is null.
        for c in ["start_time", "end_time", "collision_time"] {
            assert_eq!(df.column(c).unwrap().dtype(), &timestamp_type());
            assert_eq!(df.column(c).unwrap().null_count(), 1, "{c}");
        }
        assert_eq!(df.column("peak_score").unwrap().null_count(), 1);
        assert_eq!(df.column("source").unwrap().null_count(), 1);
        assert_eq!(df.column("lead_time_s").unwrap().null_count(), 1);
        let logs = logs_frame(&[log_row("ok", 2, 0)]).unwrap();
        assert_eq!(logs.width(), 13);
        assert_eq!(df.column("event").unwrap().u64().unwrap().get(0), Some(1));
        assert_eq!(df.column("min_ttc_s").unwrap().null_count(), 1);
        // Without details events are numbered in order within each log.
        let evs = [
            event(EventKind::Alert, None),
            event(EventKind::Collision, None),
        ];
        let df = events_frame(&evs).unwrap();
        let n: Vec<Option<u64>> = df.column("event").unwrap().u64().unwrap().iter().collect();
        assert_eq!(n, [Some(1), Some(2)]);
        let d = [
            EventDetail {
                number: 5,
                severity: Severity {
                    min_ttc_s: Some(0.4),
                    ..Severity::default()
                },
                grade: None,
            },
            EventDetail::default(),
        ];
        let df = events_frame_detailed(&evs, Some(&d)).unwrap();
        assert_eq!(df.column("event").unwrap().u64().unwrap().get(0), Some(5));
        assert_eq!(
            df.column("min_ttc_s").unwrap().f64().unwrap().get(0),
            Some(0.4)
        );
        assert!(events_frame_detailed(&evs, Some(&d[..1])).is_err());
        let rows = [log_row("ok", 1, 0)];
        let l = logs_frame_detailed(&rows, Some(&[Some(12.5)])).unwrap();
        assert_eq!(
            l.column("driven_s").unwrap().f64().unwrap().get(0),
            Some(12.5)
        );
        assert_eq!(logs.height(), 1);
    }

    #[test]
    fn absolute_times_are_the_log_start_plus_the_relative_seconds() {
        let start = 1_766_620_800_000_000_000_i64;
        let mut e = event(EventKind::Collision, Some(1.0));
        e.log_start_ns = Some(start);
        e.event.other_id = u64::MAX;
        let df = events_frame(&[e]).unwrap();
        let ns = |c: &str| {
            df.column(c)
                .unwrap()
                .cast(&DataType::Int64)
                .unwrap()
                .i64()
                .unwrap()
                .get(0)
        };
        assert_eq!(ns("start_time"), Some(start + 10_400_000_000));
        assert_eq!(ns("end_time"), Some(start + 12_000_000_000));
        assert_eq!(ns("collision_time"), Some(start + 12_070_000_000));
        // An id above i64::MAX keeps its 64 bits and reads negative.
        assert_eq!(ns("other_id"), Some(-1));
        let mut row = log_row("ok", 0, 0);
        row.start_time_ns = Some(start);
        let logs = logs_frame(&[row, log_row("error", 0, 0)]).unwrap();
        let col = logs.column("start_time").unwrap();
        assert_eq!(col.dtype(), &timestamp_type());
        assert_eq!(col.null_count(), 1);
        assert_eq!(absolute_ns(Some(start), f64::NAN), None);
        assert_eq!(absolute_ns(Some(i64::MAX), 1.0), None);
        assert_eq!(absolute_ns(Some(start), -0.5), Some(start - 500_000_000));
    }

    #[test]
    fn traces_have_one_row_per_point_and_null_scores() {
        let p = |t: f64, score: Option<f64>| TracePoint {
            t,
            ego: [t, 0.0, 0.0, 4.5, 1.8],
            other: [t + 10.0, 3.5, 0.0, 4.5, 1.8],
            ego_road: [t, 0.0, 0.0],
            other_road: [t + 10.0, 3.5, 0.0],
            score,
        };
        let traces = [
            EventTrace {
                log: "a".into(),
                log_start_ns: Some(5_000_000_000),
                number: 1,
                lane_width_m: 3.5,
                points: vec![p(0.0, None), p(0.2, Some(0.9))],
            },
            EventTrace {
                log: "b".into(),
                log_start_ns: None,
                number: 2,
                lane_width_m: 3.5,
                points: vec![p(1.0, Some(0.1))],
            },
        ];
        let df = traces_frame(&traces).unwrap();
        assert_eq!((df.height(), df.width()), (3, 22));
        let time: Vec<Option<i64>> = df
            .column("time")
            .unwrap()
            .cast(&DataType::Int64)
            .unwrap()
            .i64()
            .unwrap()
            .iter()
            .collect();
        assert_eq!(time, [Some(5_000_000_000), Some(5_200_000_000), None]);
        let od = df.column("other_d").unwrap().f64().unwrap().get(2);
        assert_eq!(od, Some(3.5));
        assert_eq!(df.column("score").unwrap().null_count(), 1);
        let ox = df.column("other_x").unwrap().f64().unwrap().get(2);
        assert_eq!(ox, Some(11.0));
        assert_eq!(df.column("event").unwrap().u64().unwrap().get(2), Some(2));
    }
}
