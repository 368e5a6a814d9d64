//! Reading the generated-data directory (`paths.parquet` + `frames/*.parquet`, see TEAM.md's data
//! contract) into labelled feature windows: ego = actor 0, other = the adversary, actor 1; each
//! window ends `X` s before the path's reference time. Frames are conditioned first
//! ([`mlcp_features::condition::condition_frame`], the defaults), exactly as `scan` does, and a window
//! is read from the gap-free segment that holds its end.

use crate::split::Part;
use mlcp_features::condition::{condition_frame, ConditionConfig};
use mlcp_features::road::{RoadFrame, DEFAULT_LANE_WIDTH};
use mlcp_features::{window_features, FeatureSpec, Traffic, WindowError};
use mlcp_frame::TrajectoryFrame;
use mlcp_frame::{ActorTrack, ObjectClass};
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
pub use mlcp_ce::PathType;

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

    /// Sets per-step features `columns` (indices into the step's features) to 0 at every
    /// step of every row, so that a forest fitted on the set cannot split on them (a feature
    /// constant over a node is never a split candidate): `train --ablate`. `step_len` is the
    /// number of features per step.
    pub fn ablate(&mut self, columns: &[usize], step_len: usize) {
        if columns.is_empty() || step_len == 0 {
            return;
        }
        for row in self.x.chunks_exact_mut(self.n_features) {
            for step in row.chunks_exact_mut(step_len) {
                for &j in columns {
                    step[j] = 0.0;
                }
            }
        }
    }

    /// The set with only per-step features `columns` (indices into the step's `step_len`
    /// features, in that order) at every step.
    pub fn select_steps(&self, columns: &[usize], step_len: usize) -> WindowSet {
        let steps = self.n_features.checked_div(step_len).unwrap_or(0);
        let n_features = steps * columns.len();
        let mut x = Vec::with_capacity(self.len() * n_features);
        for row in self.x.chunks_exact(self.n_features.max(1)) {
            for step in row.chunks_exact(step_len.max(1)) {
                x.extend(columns.iter().map(|&j| step[j]));
            }
        }
        WindowSet {
            lead_s: self.lead_s,
            n_features,
            x,
            y: self.y.clone(),
            path_index: self.path_index.clone(),
            skipped: self.skipped,
            late_avoider: self.late_avoider.clone(),
        }
    }

    /// Appends the rows of `other` (the same features).
    pub fn append(&mut self, other: &WindowSet) {
        debug_assert_eq!(self.n_features, other.n_features);
        self.x.extend_from_slice(&other.x);
        self.y.extend_from_slice(&other.y);
        self.path_index.extend_from_slice(&other.path_index);
        if self.late_avoider.len() == self.len() - other.len() {
            self.late_avoider.extend(
                (0..other.len()).map(|i| other.late_avoider.get(i).copied().unwrap_or(false)),
            );
        }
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
/// the window's end such a run is its own collision twin (docs/, "late avoiders").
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
    let conditioned = condition_paths(dir, paths, on_path)?;
    windows_from(&conditioned, dir, paths, spec, leads)
}

/// Every path's frame, read in order (sequentially: Polars runs its own thread pool; `on_path`
/// is called once per path read) and then conditioned as `scan` conditions logs, in parallel.
/// [`windows_from`] and [`sliding_negatives`] take the result, so a caller that needs both reads
/// and conditions each frame once.
pub fn condition_paths(
    dir: &Path,
    paths: &[PathMeta],
    on_path: &(dyn Fn() + Sync),
) -> Result<Vec<mlcp_features::condition::Conditioned>, DataError> {
    let mut frames = Vec::with_capacity(paths.len());
    for p in paths {
        frames.push(read_frame(&dir.join(&p.file))?);
        on_path();
    }
    let cfg = ConditionConfig::default();
    frames
        .into_par_iter()
        .zip(paths.par_iter())
        .map(|(frame, p)| conditioned(&frame, &cfg, &dir.join(&p.file)))
        .collect()
}

/// [`build_windows`] on frames already conditioned by [`condition_paths`] (one per path, in
/// the same order); `dir` only names files in errors.
pub fn windows_from(
    conditioned: &[mlcp_features::condition::Conditioned],
    dir: &Path,
    paths: &[PathMeta],
    spec: &FeatureSpec,
    leads: &[f64],
) -> Result<Vec<WindowSet>, DataError> {
    windows_of(conditioned, dir, paths, spec, leads, None)
}

/// [`windows_from`] for the paths labelled `label` only (the others are not read and not
/// counted as skipped); `path_index` still indexes all of `paths`.
pub fn windows_of_label(
    conditioned: &[mlcp_features::condition::Conditioned],
    dir: &Path,
    paths: &[PathMeta],
    spec: &FeatureSpec,
    leads: &[f64],
    label: u8,
) -> Result<Vec<WindowSet>, DataError> {
    windows_of(conditioned, dir, paths, spec, leads, Some(label))
}

fn windows_of(
    conditioned: &[mlcp_features::condition::Conditioned],
    dir: &Path,
    paths: &[PathMeta],
    spec: &FeatureSpec,
    leads: &[f64],
    label: Option<u8>,
) -> Result<Vec<WindowSet>, DataError> {
    let nf = spec.n_features();
    debug_assert_eq!(conditioned.len(), paths.len());
    let per_path: Result<Vec<Vec<Option<Window>>>, DataError> = paths
        .par_iter()
        .zip(conditioned.par_iter())
        .map(|(p, c)| {
            if label.is_some_and(|l| l != p.label) {
                return Ok(Vec::new());
            }
            let path = dir.join(&p.file);
            let cfg = ConditionConfig::default();
            let ego = actor(c, EGO_ID, "ego", &path)?;
            let other = actor(c, ADVERSARY_ID, "adversary", &path)?;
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
                if window_inside(spec, (&road, &traffic), (&e, &o), t_end, &mut out, &path)? {
                    let late = p.label == 0 && late_avoider(&ego, &other, t_end, p.ref_t);
                    rows.push(Some((out, late)));
                } else {
                    rows.push(None);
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

/// A generated frame conditioned as `scan` conditions logs ([`condition_frame`]).
fn conditioned(
    frame: &TrajectoryFrame,
    cfg: &ConditionConfig,
    path: &Path,
) -> Result<mlcp_features::condition::Conditioned, DataError> {
    condition_frame(frame, cfg).map_err(|e| DataError::Frame {
        path: path.to_path_buf(),
        msg: format!("cannot condition the tracks: {e}"),
    })
}

/// Actor `id` (the `role` it plays) of a conditioned frame, or an error naming the file.
fn actor<'a>(
    c: &'a mlcp_features::condition::Conditioned,
    id: u64,
    role: &'static str,
    path: &Path,
) -> Result<ActorTrack<'a>, DataError> {
    c.frame.track(id).ok_or_else(|| DataError::MissingActor {
        path: path.to_path_buf(),
        actor: id,
        role,
    })
}

/// The window of `pair` ending at `t_end` into `out`: `Ok(false)` when it falls outside a
/// track (the path is skipped there), any other problem an error naming the frame's `path`.
fn window_inside(
    spec: &FeatureSpec,
    (road, traffic): (&RoadFrame, &Traffic),
    (ego, other): (&ActorTrack, &ActorTrack),
    t_end: f64,
    out: &mut [f64],
    path: &Path,
) -> Result<bool, DataError> {
    match window_features(spec, road, traffic, ego, other, t_end, out) {
        Ok(()) => Ok(true),
        Err(WindowError::OutsideTrack { .. }) => Ok(false),
        Err(e) => Err(DataError::Frame {
            path: path.to_path_buf(),
            msg: e.to_string(),
        }),
    }
}

/// `set` (split into `parts`) with the rows of `extra` whose paths' batches are in the train
/// part appended, as train rows; the others are dropped, so calibration and test keep one
/// window per path and no batch straddles parts. Returns the joined set, its parts and how many
/// extra rows were kept. `path_index` of both sets points into `paths`.
pub fn add_to_train_part(
    set: &WindowSet,
    parts: &[Part],
    extra: &WindowSet,
    paths: &[PathMeta],
) -> (WindowSet, Vec<Part>, usize) {
    let batch = |pi: usize| paths[pi].batch_id;
    let train: std::collections::BTreeSet<u64> = (0..set.len())
        .filter(|&i| parts[i] == Part::Train)
        .map(|i| batch(set.path_index[i]))
        .collect();
    let extra = extra.subset(|i| train.contains(&batch(extra.path_index[i])));
    let mut all = set.clone();
    all.append(&extra);
    let mut p = parts.to_vec();
    p.extend(std::iter::repeat_n(Part::Train, extra.len()));
    (all, p, extra.len())
}

/// The independent adversary's actor id in generated frames (the third vehicle).
pub const INDEPENDENT_ID: u64 = mlcp_sim::world::INDEPENDENT;

/// Extra negative windows for `train --sliding-negatives S`: from every path labelled 0 (nothing
/// collides in it), windows ending every `every_s` seconds (on the `R` grid) over the whole
/// path, of the ego with every other vehicle (the adversary, the third vehicle, a dense
/// scene's traffic), wherever `scan` would score
/// them (both tracks hold the window, and the other meets the scan's proximity precondition at
/// the window's end, [`mlcp_features::proximity::in_proximity`] with the default settings). One window per
/// path at its reference time, as [`build_windows`] takes, shows the forest a few moments of
/// each negative run; `scan` slides over all of them. `conditioned` holds every path's frame
/// from [`condition_paths`] (one per path, in order; `dir` only names files in errors). Rows
/// point at their path (`path_index`), so a grouped split keeps them with their batch.
pub fn sliding_negatives(
    conditioned: &[mlcp_features::condition::Conditioned],
    dir: &Path,
    paths: &[PathMeta],
    spec: &FeatureSpec,
    every_s: f64,
) -> Result<WindowSet, DataError> {
    let nf = spec.n_features();
    let stride = (every_s / spec.step_s).round().max(1.0);
    let proximity = mlcp_features::proximity::Proximity::default();
    debug_assert_eq!(conditioned.len(), paths.len());
    let negatives: Vec<usize> = (0..paths.len()).filter(|&i| paths[i].label == 0).collect();
    let per_path: Result<Vec<Vec<f64>>, DataError> = negatives
        .par_iter()
        .map(|&pi| {
            let path = dir.join(&paths[pi].file);
            let cfg = ConditionConfig::default();
            let c = &conditioned[pi];
            let ego = actor(c, EGO_ID, "ego", &path)?;
            let road = RoadFrame::from_track(&ego, DEFAULT_LANE_WIDTH);
            let ego_segs = ego.segments(cfg.max_gap_s);
            let tracks = c.frame.tracks();
            let traffic = Traffic::around(&tracks, EGO_ID, &ObjectClass::VEHICLES, cfg.max_gap_s);
            let mut rows = Vec::new();
            let mut out = vec![0.0; nf];
            let ids = c.frame.actor_ids();
            for &id in ids.iter().filter(|&&id| id != EGO_ID) {
                let Some(other) = c.frame.track(id) else {
                    continue;
                };
                let other_segs = other.segments(cfg.max_gap_s);
                let (t0, t1) = ego.time_range();
                let first = ((t0 + spec.window_s) / spec.step_s / stride).ceil() as i64;
                let last = (t1 / spec.step_s / stride).floor() as i64;
                for k in first..=last {
                    let t_end = k as f64 * stride * spec.step_s;
                    let (e, o) = (
                        holding(&ego_segs, t_end, &ego),
                        holding(&other_segs, t_end, &other),
                    );
                    let near = match (e.at(t_end), o.at(t_end)) {
                        (Some(se), Some(so)) => {
                            mlcp_features::proximity::in_proximity(&road, &se, &so, &proximity)
                        }
                        _ => false,
                    };
                    if !near {
                        continue;
                    }
                    if window_inside(spec, (&road, &traffic), (&e, &o), t_end, &mut out, &path)? {
                        rows.extend_from_slice(&out);
                    }
                }
            }
            Ok(rows)
        })
        .collect();
    let mut set = WindowSet {
        lead_s: spec.lead_s,
        n_features: nf,
        ..Default::default()
    };
    for (&pi, rows) in negatives.iter().zip(per_path?) {
        let n = rows.len() / nf;
        set.x.extend_from_slice(&rows);
        set.y.extend(std::iter::repeat_n(0, n));
        set.path_index.extend(std::iter::repeat_n(pi, n));
        set.late_avoider.extend(std::iter::repeat_n(false, n));
    }
    Ok(set)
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
    use mlcp_frame::Role;

    /// A small synthetic data directory, its paths and every path's conditioned frame.
    fn synthetic_data() -> (
        tempfile::TempDir,
        Vec<PathMeta>,
        Vec<mlcp_features::condition::Conditioned>,
    ) {
        let dir = tempfile::tempdir().unwrap();
        crate::synthetic::write_dataset(dir.path(), 6, 2, 5).unwrap();
        let paths = read_paths(dir.path()).unwrap();
        let conditioned = condition_paths(dir.path(), &paths, &|| {}).unwrap();
        (dir, paths, conditioned)
    }

    #[test]
    fn sliding_negatives_come_from_negative_paths_only_and_grow_with_the_rate() {
        let (dir, paths, c) = synthetic_data();
        let spec = FeatureSpec::default();
        let every_1 = sliding_negatives(&c, dir.path(), &paths, &spec, 1.0).unwrap();
        let every_2 = sliding_negatives(&c, dir.path(), &paths, &spec, 2.0).unwrap();
        assert!(!every_1.is_empty());
        assert_eq!(every_1.x.len(), every_1.len() * spec.n_features());
        assert!(every_1.y.iter().all(|&y| y == 0));
        assert!(every_1.path_index.iter().all(|&p| paths[p].label == 0));
        assert_eq!(every_1.late_avoider.len(), every_1.len());
        // Windows every 2 s are every other one of those every 1 s (both on the R grid).
        assert!(every_2.len() < every_1.len() && every_2.len() * 3 > every_1.len());
        let rows = |s: &WindowSet| -> Vec<Vec<u64>> {
            (0..s.len())
                .map(|i| s.row(i).iter().map(|v| v.to_bits()).collect())
                .collect()
        };
        let one = rows(&every_1);
        assert!(rows(&every_2).iter().all(|r| one.contains(r)));
    }

    /// Windows of one label are those rows of all windows, nothing else: the other paths are
    /// neither read nor counted as skipped, and `path_index` indexes all paths.
    #[test]
    fn windows_of_one_label_are_the_rows_of_that_label() {
        let (dir, paths, c) = synthetic_data();
        let spec = FeatureSpec::default();
        let leads = [1.0, 1.2];
        let all = windows_from(&c, dir.path(), &paths, &spec, &leads).unwrap();
        let pos = windows_of_label(&c, dir.path(), &paths, &spec, &leads, 1).unwrap();
        assert_eq!(all.len(), pos.len());
        for (a, p) in all.iter().zip(&pos) {
            let want = a.subset(|i| a.y[i] == 1);
            assert!(!p.is_empty() && p.y.iter().all(|&y| y == 1));
            assert_eq!((&p.x, &p.path_index), (&want.x, &want.path_index));
            assert!(p.path_index.iter().all(|&i| paths[i].label == 1));
            let skipped_pos = paths.iter().filter(|m| m.label == 1).count() - p.len();
            assert_eq!(p.skipped, skipped_pos);
        }
    }

    #[test]
    fn sliding_rows_join_the_train_part_only_and_only_from_its_batches() {
        let (dir, paths, c) = synthetic_data();
        let spec = FeatureSpec::default();
        let set = &windows_from(&c, dir.path(), &paths, &spec, &[1.0]).unwrap()[0];
        let parts =
            crate::training::split_windows(&paths, set, crate::training::DEFAULT_FRACTIONS, 1);
        assert!(Part::ALL.iter().all(|p| parts.contains(p)), "{parts:?}");
        let extra = sliding_negatives(&c, dir.path(), &paths, &spec, 1.0).unwrap();
        let (all, p, kept) = add_to_train_part(set, &parts, &extra, &paths);
        let part_of_batch = |b: u64| {
            (0..set.len())
                .find(|&i| paths[set.path_index[i]].batch_id == b)
                .map(|i| parts[i])
        };
        // The extra rows of train batches, and no others, are appended as train rows.
        let want = (0..extra.len())
            .filter(|&i| part_of_batch(paths[extra.path_index[i]].batch_id) == Some(Part::Train))
            .count();
        assert!(
            kept > 0 && kept == want && kept < extra.len(),
            "{kept} {want}"
        );
        assert_eq!((all.len(), p.len()), (set.len() + kept, set.len() + kept));
        assert_eq!(&p[..set.len()], &parts[..]);
        assert_eq!(all.x[..set.x.len()], set.x[..]);
        for i in set.len()..all.len() {
            let b = paths[all.path_index[i]].batch_id;
            assert_eq!((p[i], part_of_batch(b)), (Part::Train, Some(Part::Train)));
        }
        // Calibration and test still have exactly the one window per path they had.
        for q in [Part::Calibration, Part::Test] {
            let n = |ps: &[Part]| ps.iter().filter(|&&x| x == q).count();
            assert_eq!(n(&p), n(&parts));
        }
    }

    #[test]
    fn ablate_zeroes_the_named_columns_at_every_step_and_nothing_else() {
        // Two rows of two steps of three features: values 1..=12.
        let mut set = WindowSet {
            n_features: 6,
            x: (1..=12).map(f64::from).collect(),
            y: vec![0, 1],
            path_index: vec![0, 1],
            ..Default::default()
        };
        set.ablate(&[1], 3);
        assert_eq!(
            set.x,
            [1., 0., 3., 4., 0., 6., 7., 0., 9., 10., 0., 12.].to_vec()
        );
        set.ablate(&[], 3);
        set.ablate(&[0, 2], 3);
        assert!(set.x.iter().all(|&v| v == 0.0));
    }

    #[test]
    fn select_steps_keeps_the_named_columns_of_every_step_in_order() {
        let set = WindowSet {
            n_features: 6,
            x: (1..=12).map(f64::from).collect(),
            y: vec![0, 1],
            path_index: vec![3, 4],
            ..Default::default()
        };
        let s = set.select_steps(&[2, 0], 3);
        assert_eq!(s.n_features, 4);
        assert_eq!(s.x, [3., 1., 6., 4., 9., 7., 12., 10.].to_vec());
        assert_eq!((s.y, s.path_index), (vec![0, 1], vec![3, 4]));
    }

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
