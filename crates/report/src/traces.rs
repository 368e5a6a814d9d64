//! Reading the traces of chosen events from a scan's `traces.parquet` (written by `scan`, see
//! [`mlcp_scan::severity::trace`]): both vehicles' poses (world and, in scans since the road
//! columns were added, road coordinates) and the score every R seconds around each event.

use super::load::Cols;
use super::ReportError;
use mlcp_scan::report::{TRACE_POSE_COLUMNS, TRACE_ROAD_COLUMNS};
use polars::prelude::*;
use std::collections::{HashMap, HashSet};
use std::path::Path;

/// One event's trace: times, ego and other poses `[x, y, yaw, length, width]`, scores, and the
/// road poses when the file has them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trace {
    pub t: Vec<f64>,
    pub ego: Vec<[f64; 5]>,
    pub other: Vec<[f64; 5]>,
    pub score: Vec<Option<f64>>,
    /// `None` for traces written before `traces.parquet` had road columns.
    pub road: Option<RoadTrace>,
}

/// Both vehicles in the ego's road frame, per trace point: `[s, d, heading relative to the
/// road]` (m, m, rad), and the lane width.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RoadTrace {
    pub ego: Vec<[f64; 3]>,
    pub other: Vec<[f64; 3]>,
    pub lane_width_m: f64,
}

/// The traces of the events `wanted` (log, event number) in `dir/traces.parquet`; events
/// without a trace are absent from the map. A scan without the file gives an empty map.
pub fn load_traces(
    dir: &Path,
    wanted: &HashSet<(String, u64)>,
) -> Result<HashMap<(String, u64), Trace>, ReportError> {
    let path = dir.join("traces.parquet");
    let mut out: HashMap<(String, u64), Trace> = HashMap::new();
    if wanted.is_empty() || !path.exists() {
        return Ok(out);
    }
    let err = |e: PolarsError| ReportError::Table {
        path: path.clone(),
        message: e.to_string(),
    };
    let f = std::fs::File::open(&path).map_err(|e| ReportError::Io {
        path: path.clone(),
        message: e.to_string(),
    })?;
    let df = ParquetReader::new(f).finish().map_err(err)?;
    let c = Cols {
        df: &df,
        path: &path,
    };
    let logs = c.strs("log", true)?;
    let events = c.u64s("event", true)?;
    let rows: Vec<usize> = (0..df.height())
        .filter(|&i| match (&logs[i], events[i]) {
            (Some(l), Some(n)) => wanted.contains(&(l.clone(), n)),
            _ => false,
        })
        .collect();
    if rows.is_empty() {
        return Ok(out);
    }
    let t = c.f64s("t", true)?;
    let score = c.f64s("score", true)?;
    let pose: Vec<Vec<Option<f64>>> = TRACE_POSE_COLUMNS
        .iter()
        .map(|n| c.f64s(n, true))
        .collect::<Result<_, _>>()?;
    let has_road = TRACE_ROAD_COLUMNS
        .iter()
        .all(|n| df.get_column_names().iter().any(|c| c.as_str() == *n));
    let road: Vec<Vec<Option<f64>>> = if has_road {
        TRACE_ROAD_COLUMNS
            .iter()
            .map(|n| c.f64s(n, true))
            .collect::<Result<_, _>>()?
    } else {
        Vec::new()
    };
    for i in rows {
        let (Some(log), Some(n), Some(ti)) = (&logs[i], events[i], t[i]) else {
            continue;
        };
        let get = |k: usize| pose[k][i].unwrap_or(0.0);
        let tr = out.entry((log.clone(), n)).or_default();
        tr.t.push(ti);
        tr.ego.push([get(0), get(1), get(2), get(3), get(4)]);
        tr.other.push([get(5), get(6), get(7), get(8), get(9)]);
        tr.score.push(score[i]);
        if has_road {
            let get = |k: usize| road[k][i].unwrap_or(f64::NAN);
            let r = tr.road.get_or_insert_with(RoadTrace::default);
            r.ego.push([get(0), get(1), get(2)]);
            r.other.push([get(3), get(4), get(5)]);
            r.lane_width_m = get(6);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use mlcp_frame::io::write_parquet_df;
    use mlcp_scan::report::{traces_frame, EventTrace};
    use mlcp_scan::severity::TracePoint;

    fn traces() -> Vec<EventTrace> {
        let p = |t: f64| TracePoint {
            t,
            ego: [t, 0.0, 0.0, 4.5, 1.8],
            other: [t + 10.0, 3.5, 0.0, 4.5, 1.8],
            ego_road: [t, 0.1, 0.0],
            other_road: [t + 10.0, 3.6, 0.01],
            score: Some(0.5),
        };
        vec![EventTrace {
            log: "a.csv".into(),
            log_start_ns: None,
            number: 1,
            lane_width_m: 3.4,
            points: vec![p(0.0), p(0.2)],
        }]
    }

    #[test]
    fn road_columns_are_read_and_old_files_without_them_still_load() {
        let dir = tempfile::tempdir().unwrap();
        let wanted: HashSet<(String, u64)> = [("a.csv".to_string(), 1)].into();
        let mut df = traces_frame(&traces()).unwrap();
        write_parquet_df(&df, &dir.path().join("traces.parquet")).unwrap();
        let got = load_traces(dir.path(), &wanted).unwrap();
        let r = got[&("a.csv".to_string(), 1)]
            .road
            .clone()
            .expect("road columns");
        assert_eq!(r.other[1], [10.2, 3.6, 0.01]);
        assert_eq!((r.ego.len(), r.lane_width_m), (2, 3.4));
        // A scan from before the road columns: the world poses only.
        for c in TRACE_ROAD_COLUMNS {
            df = df.drop(c).unwrap();
        }
        write_parquet_df(&df, &dir.path().join("traces.parquet")).unwrap();
        let got = load_traces(dir.path(), &wanted).unwrap();
        let tr = &got[&("a.csv".to_string(), 1)];
        assert_eq!((tr.t.len(), tr.road.is_none()), (2, true));
        assert_eq!(tr.other[0][1], 3.5);
    }
}
