//! Reading the generated-data directory (`paths.parquet` + `frames/*.parquet`, see TEAM.md's data
//! contract) into labelled feature windows: ego = actor 0, other = the adversary, actor 1; each
//! window ends `X` s before the path's reference time. Frames are conditioned first
//! ([`crate::condition::condition_frame`], the defaults), exactly as `scan` does, and a window
//! is read from the gap-free segment that holds its end.

use crate::condition::{condition_frame, ConditionConfig};
use crate::features::{window_features, FeatureSpec, Traffic, WindowError};
use crate::frame::TrajectoryFrame;
use crate::frame::{ActorTrack, ObjectClass};
use crate::road::{RoadFrame, DEFAULT_LANE_WIDTH};
use polars::prelude::*;
use rayon::prelude::*;
use sha2::{Digest, Sha256};
use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The ego's and the adversary's actor ids in generated frames.
pub const EGO_ID: u64 = 0;
pub const ADVERSARY_ID: u64 = 1;

/// The kinds of generated paths: the generator's vocabulary for the `path_type` column.
pub use crate::ce::PathType;

/// One row of `paths.parquet`.
#[derive(Clone, Debug, PartialEq)]
pub struct PathMeta {
    pub path_id: u64,
    pub path_type: PathType,
    pub label: u8,
    pub pair_id: u64,
    pub batch_id: u64,
    pub ref_t: f64,
    pub file: String,
}

/// Why the data directory cannot be used.
#[derive(Debug, Error)]
pub enum DataError {
    #[error("{path}: cannot read: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: not a readable table: {msg}")]
    Table { path: PathBuf, msg: String },
    #[error("{path}: column `{column}`: {msg}")]
    Column {
        path: PathBuf,
        column: &'static str,
        msg: String,
    },
    #[error("{path}: row {row}: {msg}")]
    Row {
        path: PathBuf,
        row: usize,
        msg: String,
    },
    #[error("{path}: not a canonical frame: {msg}")]
    Frame { path: PathBuf, msg: String },
    #[error("{path}: no actor {actor} ({role}) in the frame")]
    MissingActor {
        path: PathBuf,
        actor: u64,
        role: &'static str,
    },
    #[error("no usable windows: {0}")]
    NoWindows(String),
}

/// Reads and checks `DIR/paths.parquet`.
pub fn read_paths(dir: &Path) -> Result<Vec<PathMeta>, DataError> {
    let path = dir.join("paths.parquet");
    let file = File::open(&path).map_err(|source| DataError::Io {
        path: path.clone(),
        source,
    })?;
    let df = ParquetReader::new(file)
        .finish()
        .map_err(|e| DataError::Table {
            path: path.clone(),
            msg: e.to_string(),
        })?;
    let col_err = |column: &'static str, msg: String| DataError::Column {
        path: path.clone(),
        column,
        msg,
    };
    let u64s = |name: &'static str| -> Result<Vec<u64>, DataError> {
        let c = df.column(name).map_err(|e| col_err(name, e.to_string()))?;
        let c = c
            .strict_cast(&DataType::UInt64)
            .map_err(|e| col_err(name, format!("expected unsigned integers: {e}")))?;
        let ca = c.u64().map_err(|e| col_err(name, e.to_string()))?;
        ca.iter()
            .enumerate()
            .map(|(i, v)| v.ok_or_else(|| col_err(name, format!("empty cell at row {i}"))))
            .collect()
    };
    let strs = |name: &'static str| -> Result<Vec<String>, DataError> {
        let c = df.column(name).map_err(|e| col_err(name, e.to_string()))?;
        let ca = c
            .str()
            .map_err(|e| col_err(name, format!("expected strings: {e}")))?;
        ca.iter()
            .enumerate()
            .map(|(i, v)| {
                v.map(str::to_string)
                    .ok_or_else(|| col_err(name, format!("empty cell at row {i}")))
            })
            .collect()
    };
    let ref_t: Vec<f64> = {
        let c = df
            .column("ref_t")
            .map_err(|e| col_err("ref_t", e.to_string()))?;
        let c = c
            .strict_cast(&DataType::Float64)
            .map_err(|e| col_err("ref_t", format!("expected numbers: {e}")))?;
        let ca = c.f64().map_err(|e| col_err("ref_t", e.to_string()))?;
        ca.iter().map(|v| v.unwrap_or(f64::NAN)).collect()
    };
    let (ids, types, labels) = (u64s("path_id")?, strs("path_type")?, u64s("label")?);
    let (pairs, batches, files) = (u64s("pair_id")?, u64s("batch_id")?, strs("file")?);
    let mut out = Vec::with_capacity(ids.len());
    for i in 0..ids.len() {
        let row_err = |msg: String| DataError::Row {
            path: path.clone(),
            row: i,
            msg,
        };
        let path_type = PathType::parse(&types[i])
            .ok_or_else(|| row_err(format!("unknown path_type `{}`", types[i])))?;
        if labels[i] > 1 {
            return Err(row_err(format!("label {} is not 0 or 1", labels[i])));
        }
        if !ref_t[i].is_finite() {
            return Err(row_err("ref_t is empty or not finite".into()));
        }
        out.push(PathMeta {
            path_id: ids[i],
            path_type,
            label: labels[i] as u8,
            pair_id: pairs[i],
            batch_id: batches[i],
            ref_t: ref_t[i],
            file: files[i].clone(),
        });
    }
    if out.is_empty() {
        return Err(DataError::NoWindows(format!(
            "{} lists no paths",
            path.display()
        )));
    }
    Ok(out)
}

/// Reads one path's frame (a canonical Parquet file).
pub fn read_frame(path: &Path) -> Result<TrajectoryFrame, DataError> {
    let file = File::open(path).map_err(|source| DataError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let df = ParquetReader::new(file)
        .finish()
        .map_err(|e| DataError::Table {
            path: path.to_path_buf(),
            msg: e.to_string(),
        })?;
    TrajectoryFrame::new(df).map_err(|e| DataError::Frame {
        path: path.to_path_buf(),
        msg: e.to_string(),
    })
}

/// Windows at one lead time: row-major features, labels, and the index into the path list of
/// each row.
#[derive(Clone, Debug, Default)]
pub struct WindowSet {
    pub lead_s: f64,
    pub n_features: usize,
    pub x: Vec<f64>,
    pub y: Vec<u8>,
    pub path_index: Vec<usize>,
    /// Paths whose window falls outside a track.
    pub skipped: usize,
    /// Per row: a negative whose window cannot see how it ends ([`late_avoider`]); empty when
    /// not computed.
    pub late_avoider: Vec<bool>,
}

impl WindowSet {
    pub fn len(&self) -> usize {
        self.y.len()
    }

    pub fn is_empty(&self) -> bool {
        self.y.is_empty()
    }

    pub fn row(&self, i: usize) -> &[f64] {
        &self.x[i * self.n_features..(i + 1) * self.n_features]
    }

    /// The rows whose index satisfies `keep`, as a new set.
    pub fn subset(&self, keep: impl Fn(usize) -> bool) -> WindowSet {
        let mut s = WindowSet {
            lead_s: self.lead_s,
            n_features: self.n_features,
            ..Default::default()
        };
        for i in (0..self.len()).filter(|&i| keep(i)) {
            s.x.extend_from_slice(self.row(i));
            s.y.push(self.y[i]);
            s.path_index.push(self.path_index[i]);
            if let Some(&a) = self.late_avoider.get(i) {
                s.late_avoider.push(a);
            }
        }
        s
    }

    /// True when row `i` is a [`late_avoider`].
    pub fn is_late_avoider(&self, i: usize) -> bool {
        self.late_avoider.get(i).copied().unwrap_or(false)
    }
}

/// One path's window at one lead: its features and whether it is a [`late_avoider`].
type Window = (Vec<f64>, bool);

/// Braking along the ego's heading, m/s², that counts as its avoidance in [`late_avoider`].
pub const AVOID_DECEL: f64 = 2.0;
/// Closest approach, m, under which a negative path is a near miss in [`late_avoider`].
pub const NEAR_MISS_GAP: f64 = 1.0;
/// How far before the window's end [`late_avoider`] looks for earlier braking, s.
const AVOID_LOOKBACK_S: f64 = 6.0;

/// True for a near miss whose window ending at `t_end` cannot see how it ends: the boxes come
/// within [`NEAR_MISS_GAP`] of each other at `ref_t` (a negative's closest approach), and the ego
/// first brakes harder than [`AVOID_DECEL`] only after the window, in (`t_end`, `ref_t`]. Up to
/// the window's end such a run is its own collision twin (README, "late avoiders").
pub fn late_avoider(ego: &ActorTrack, other: &ActorTrack, t_end: f64, ref_t: f64) -> bool {
    let near = match (ego.at(ref_t), other.at(ref_t)) {
        (Some(e), Some(o)) => e.obb().gap(&o.obb()) < NEAR_MISS_GAP,
        _ => false,
    };
    if !near {
        return false;
    }
    let mut braked_before = false;
    let mut braked_after = false;
    for i in 0..ego.len() {
        let t = ego.t[i];
        if t < t_end - AVOID_LOOKBACK_S || t > ref_t {
            continue;
        }
        let along = ego.ax[i] * ego.yaw[i].cos() + ego.ay[i] * ego.yaw[i].sin();
        if along < -AVOID_DECEL {
            if t <= t_end {
                braked_before = true;
            } else {
                braked_after = true;
            }
        }
    }
    braked_after && !braked_before
}

/// Builds the windows of every path for each lead time in `leads` (t_end = ref_t - X), reading
/// each frame once (sequentially: Polars runs its own thread pool), then computing the windows
/// in parallel. `on_path` is called once per path read (progress).
pub fn build_windows(
    dir: &Path,
    paths: &[PathMeta],
    spec: &FeatureSpec,
    leads: &[f64],
    on_path: &(dyn Fn() + Sync),
) -> Result<Vec<WindowSet>, DataError> {
    let nf = spec.n_features();
    let mut frames = Vec::with_capacity(paths.len());
    for p in paths {
        frames.push(read_frame(&dir.join(&p.file))?);
        on_path();
    }
    let per_path: Result<Vec<Vec<Option<Window>>>, DataError> = paths
        .par_iter()
        .zip(frames.par_iter())
        .map(|(p, frame)| {
            let path = dir.join(&p.file);
            let missing = |actor, role| DataError::MissingActor {
                path: path.clone(),
                actor,
                role,
            };
            let cfg = ConditionConfig::default();
            let c = condition_frame(frame, &cfg).map_err(|e| DataError::Frame {
                path: path.clone(),
                msg: format!("cannot condition the tracks: {e}"),
            })?;
            let ego = c
                .frame
                .track(EGO_ID)
                .ok_or_else(|| missing(EGO_ID, "ego"))?;
            let other = c
                .frame
                .track(ADVERSARY_ID)
                .ok_or_else(|| missing(ADVERSARY_ID, "adversary"))?;
            // The road frame of the ego's whole (conditioned) path, as the scanner builds it.
            let road = RoadFrame::from_track(&ego, DEFAULT_LANE_WIDTH);
            let (ego_segs, other_segs) =
                (ego.segments(cfg.max_gap_s), other.segments(cfg.max_gap_s));
            // The actors other than the ego, as the scanner sees them by default.
            let tracks = c.frame.tracks();
            let traffic = Traffic::around(&tracks, EGO_ID, &ObjectClass::VEHICLES, cfg.max_gap_s);
            let mut rows = Vec::with_capacity(leads.len());
            for &lead in leads {
                let mut out = vec![0.0; nf];
                let t_end = p.ref_t - lead;
                let (e, o) = (
                    holding(&ego_segs, t_end, &ego),
                    holding(&other_segs, t_end, &other),
                );
                match window_features(spec, &road, &traffic, &e, &o, t_end, &mut out) {
                    Ok(()) => rows.push(Some((
                        out,
                        p.label == 0 && late_avoider(&ego, &other, t_end, p.ref_t),
                    ))),
                    Err(WindowError::OutsideTrack { .. }) => rows.push(None),
                    Err(e) => {
                        return Err(DataError::Frame {
                            path: path.clone(),
                            msg: e.to_string(),
                        })
                    }
                }
            }
            Ok(rows)
        })
        .collect();
    let per_path = per_path?;
    let mut sets: Vec<WindowSet> = leads
        .iter()
        .map(|&lead_s| WindowSet {
            lead_s,
            n_features: nf,
            ..Default::default()
        })
        .collect();
    for (pi, rows) in per_path.into_iter().enumerate() {
        for (set, row) in sets.iter_mut().zip(rows) {
            match row {
                Some((r, late)) => {
                    set.x.extend_from_slice(&r);
                    set.y.push(paths[pi].label);
                    set.path_index.push(pi);
                    set.late_avoider.push(late);
                }
                None => set.skipped += 1,
            }
        }
    }
    Ok(sets)
}

/// The last segment starting at or before `t` (the first when none does): a window ending in
/// a gap or outside the track then fails as outside the track and is skipped.
fn holding<'a>(segs: &[ActorTrack<'a>], t: f64, whole: &ActorTrack<'a>) -> ActorTrack<'a> {
    segs.iter()
        .rev()
        .find(|s| s.time_range().0 <= t)
        .or(segs.first())
        .copied()
        .unwrap_or(*whole)
}

/// SHA-256 (hex) over `paths.parquet` and every listed frame file, in list order.
pub fn data_hash(dir: &Path, paths: &[PathMeta]) -> Result<String, DataError> {
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    let files =
        std::iter::once(dir.join("paths.parquet")).chain(paths.iter().map(|p| dir.join(&p.file)));
    for path in files {
        let mut f = File::open(&path).map_err(|source| DataError::Io {
            path: path.clone(),
            source,
        })?;
        loop {
            let n = f.read(&mut buf).map_err(|source| DataError::Io {
                path: path.clone(),
                source,
            })?;
            if n == 0 {
                break;
            }
            h.update(&buf[..n]);
        }
    }
    Ok(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::Role;

    /// 10 Hz over 0–10 s: the ego at 20 m/s behind a car 4.6 m long, both 1.9 m wide; the
    /// car's centre `gap` + 4.6 m ahead at 8 s; the ego decelerates at 4 m/s² from `brake_t`.
    struct Pair {
        t: Vec<f64>,
        ego_x: Vec<f64>,
        ego_ax: Vec<f64>,
        car_x: Vec<f64>,
        z: Vec<f64>,
        len: Vec<f64>,
        wid: Vec<f64>,
    }

    impl Pair {
        fn new(gap: f64, brake_t: f64) -> Pair {
            let t: Vec<f64> = (0..=100).map(|i| i as f64 * 0.1).collect();
            let n = t.len();
            let ego_x = t.iter().map(|&t| 20.0 * t).collect();
            let ego_ax = t
                .iter()
                .map(|&t| if t >= brake_t { -4.0 } else { 0.0 })
                .collect();
            let car_x = t
                .iter()
                .map(|&t| 160.0 + 4.6 + gap + 20.0 * (t - 8.0))
                .collect();
            Pair {
                t,
                ego_x,
                ego_ax,
                car_x,
                z: vec![0.0; n],
                len: vec![4.6; n],
                wid: vec![1.9; n],
            }
        }

        fn track<'a>(&'a self, id: u64, role: Role, x: &'a [f64], ax: &'a [f64]) -> ActorTrack<'a> {
            ActorTrack {
                actor_id: id,
                role,
                class: Default::default(),
                t: &self.t,
                x,
                y: &self.z,
                yaw: &self.z,
                vx: &self.z,
                vy: &self.z,
                ax,
                ay: &self.z,
                length: &self.len,
                width: &self.wid,
            }
        }

        fn tracks(&self) -> (ActorTrack<'_>, ActorTrack<'_>) {
            (
                self.track(0, Role::Ego, &self.ego_x, &self.ego_ax),
                self.track(1, Role::Other, &self.car_x, &self.z),
            )
        }
    }

    #[test]
    fn late_avoiders_brake_after_the_window_and_pass_close() {
        // Closest approach at 8 s, window ending at 7 s (X = 1 s).
        let late = Pair::new(0.5, 7.5);
        let (e, o) = late.tracks();
        assert!(late_avoider(&e, &o, 7.0, 8.0));
        // Braking inside the window: the window sees the avoidance.
        let early = Pair::new(0.5, 6.0);
        let (e, o) = early.tracks();
        assert!(!late_avoider(&e, &o, 7.0, 8.0));
        // Not a near miss: 3 m apart at the closest approach.
        let far = Pair::new(3.0, 7.5);
        let (e, o) = far.tracks();
        assert!(!late_avoider(&e, &o, 7.0, 8.0));
        // Never brakes (the adversary's own miss): nothing unseen.
        let none = Pair::new(0.5, 99.0);
        let (e, o) = none.tracks();
        assert!(!late_avoider(&e, &o, 7.0, 8.0));
        // A longer lead (window ending at 5 s) hides the same braking at 6 s.
        let (e, o) = early.tracks();
        assert!(late_avoider(&e, &o, 5.0, 8.0));
    }
}
