//! highD-style drone recordings: `NN_tracks.csv` with its siblings `NN_tracksMeta.csv` and
//! `NN_recordingMeta.csv` (levelXData family), read into the canonical frame and written back.
//!
//! Conventions (see `shared/formats.md`): `x`, `y` are the upper-left corner of the bounding box in
//! image-aligned metres with y pointing down; `width` is the extent along x (the vehicle's
//! length), `height` across (its width). The centre is `(x + width/2, y + height/2)`; y, the y
//! velocity and the y acceleration are negated to get a right-handed, y-up world frame. Time is
//! `frame / frameRate`, relative to the first frame in the file. There is no ego.

use super::table::{f64_column, read_csv};
use super::{IngestError, IngestErrorKind, Log, LogFormat, ReadOptions};
use mlcp_frame::{FrameBuilder, ObjectClass, RawSample, Role, TrajectoryFrame};
use polars::prelude::*;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// highD's own frame rate, used when `NN_recordingMeta.csv` is missing (with a warning).
pub const DEFAULT_FRAME_RATE: f64 = 25.0;

/// The recording prefix `NN` of `NN_tracks.csv`.
pub fn recording_prefix(tracks: &Path) -> Option<String> {
    let name = tracks.file_name()?.to_str()?;
    name.strip_suffix("_tracks.csv").map(str::to_string)
}

fn sibling(tracks: &Path, suffix: &str) -> Option<PathBuf> {
    let prefix = recording_prefix(tracks)?;
    Some(tracks.with_file_name(format!("{prefix}{suffix}")))
}

/// Reads a highD recording given its `NN_tracks.csv`.
pub fn read(path: &Path, opts: &ReadOptions) -> Result<Log, IngestError> {
    let err = |k: IngestErrorKind| IngestError::new(path, k);
    let mut warnings = Vec::new();
    let frame_rate = match sibling(path, "_recordingMeta.csv").filter(|p| p.exists()) {
        Some(p) => read_frame_rate(&p).map_err(|k| IngestError::new(&p, k))?,
        None => {
            warnings.push(format!(
                "no sibling NN_recordingMeta.csv: assuming highD's {DEFAULT_FRAME_RATE} frames/s"
            ));
            DEFAULT_FRAME_RATE
        }
    };
    let classes = match sibling(path, "_tracksMeta.csv").filter(|p| p.exists()) {
        Some(p) => read_classes(&p).map_err(|k| IngestError::new(&p, k))?,
        None => {
            warnings.push("no sibling NN_tracksMeta.csv: every vehicle's class is unknown".into());
            HashMap::new()
        }
    };
    let df = read_csv(path).map_err(err)?;
    if df.height() == 0 {
        return Err(err(IngestErrorKind::Highd(
            "the tracks file has a header but no rows".into(),
        )));
    }
    let col = |n: &str| {
        f64_column(&df, n).map_err(|e| match e {
            IngestErrorKind::Table(m) => err(IngestErrorKind::Highd(m)),
            other => err(other),
        })
    };
    let (frame, id, x, y, w, h) = (
        col("frame")?,
        col("id")?,
        col("x")?,
        col("y")?,
        col("width")?,
        col("height")?,
    );
    let (vx, vy, ax, ay) = (
        col("xVelocity")?,
        col("yVelocity")?,
        col("xAcceleration")?,
        col("yAcceleration")?,
    );
    if let Some(i) = id.iter().position(|v| *v < 0.0 || v.fract() != 0.0) {
        return Err(err(IngestErrorKind::Highd(format!(
            "column `id`, data row {}: `{}` is not a non-negative integer",
            i + 1,
            id[i]
        ))));
    }
    let f0 = frame.iter().copied().fold(f64::INFINITY, f64::min);
    let mut b = FrameBuilder::with_capacity(df.height());
    for i in 0..df.height() {
        let aid = id[i] as u64;
        b.push(RawSample {
            t: (frame[i] - f0) / frame_rate,
            actor_id: aid,
            role: if opts.ego_id == Some(aid) {
                Role::Ego
            } else {
                Role::Other
            },
            x: x[i] + w[i] / 2.0,
            y: -(y[i] + h[i] / 2.0),
            yaw: None,
            vx: vx[i],
            vy: -vy[i],
            ax: Some(ax[i]),
            ay: Some(-ay[i]),
            length: w[i],
            width: h[i],
            class: classes.get(&aid).copied().unwrap_or_default(),
        });
    }
    let (frame, mut w2) = b.finish().map_err(|e| err(e.into()))?;
    warnings.append(&mut w2);
    Ok(Log::without_topics(path, LogFormat::Highd, frame, warnings))
}

/// Each vehicle's `class` (highD: `Car`, `Truck`) from `NN_tracksMeta.csv`; empty when the
/// file has no `class` column.
fn read_classes(path: &Path) -> Result<HashMap<u64, ObjectClass>, IngestErrorKind> {
    let df = read_csv(path)?;
    if df.column("class").is_err() {
        return Ok(HashMap::new());
    }
    let ids = f64_column(&df, "id")?;
    let classes = super::table::class_column(&df, "class")?;
    Ok(ids.iter().map(|&i| i as u64).zip(classes).collect())
}

fn read_frame_rate(path: &Path) -> Result<f64, IngestErrorKind> {
    let df = read_csv(path)?;
    let fr = f64_column(&df, "frameRate")?;
    match fr.first() {
        Some(&r) if r.is_finite() && r > 0.0 => Ok(r),
        Some(&r) => Err(IngestErrorKind::Highd(format!(
            "frameRate {r} is not a positive number"
        ))),
        None => Err(IngestErrorKind::Highd(
            "the recording meta file has no rows".into(),
        )),
    }
}

/// Writes `frame` as a highD-style recording `dir/NN_tracks.csv` (+ `NN_tracksMeta.csv`,
/// `NN_recordingMeta.csv`) at `frame_rate`. Times must lie on the `1/frame_rate` grid. Lane ids
/// and neighbour ids are not reconstructed (written as 0, highD's "none"), except `laneId`, which
/// numbers lanes of `lane_width` metres from y = 0. Returns the tracks file's path.
pub fn write(
    frame: &TrajectoryFrame,
    dir: &Path,
    recording: u32,
    frame_rate: f64,
    lane_width: f64,
) -> Result<PathBuf, IngestError> {
    let tracks_path = dir.join(format!("{recording:02}_tracks.csv"));
    let err = |k: IngestErrorKind| IngestError::new(&tracks_path, k);
    let n = frame.len();
    let (mut fr, mut ids, mut xs, mut ys, mut ws, mut hs) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    let (mut vxs, mut vys, mut axs, mut ays, mut lanes) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    let mut meta_rows: Vec<(u64, f64, f64, i64, i64, i64, &str)> = Vec::new();
    for tr in frame.tracks() {
        let (mut first, mut last) = (i64::MAX, i64::MIN);
        for i in 0..tr.len() {
            let f = tr.t[i] * frame_rate;
            let fi = f.round();
            if (f - fi).abs() > 1e-6 * frame_rate.max(1.0) {
                return Err(err(IngestErrorKind::Highd(format!(
                    "actor {} sample at t = {} is not on the 1/{frame_rate} s frame grid",
                    tr.actor_id, tr.t[i]
                ))));
            }
            let fi = fi as i64;
            first = first.min(fi);
            last = last.max(fi);
            fr.push(fi);
            ids.push(tr.actor_id);
            xs.push(tr.x[i] - tr.length[i] / 2.0);
            ys.push(-tr.y[i] - tr.width[i] / 2.0);
            ws.push(tr.length[i]);
            hs.push(tr.width[i]);
            vxs.push(tr.vx[i]);
            vys.push(-tr.vy[i]);
            axs.push(tr.ax[i]);
            ays.push(-tr.ay[i]);
            lanes.push((tr.y[i] / lane_width).round() as i64 + 1);
        }
        let dir = if tr.vx.iter().sum::<f64>() < 0.0 {
            1
        } else {
            2
        };
        // highD's spelling; classes it lacks keep ours.
        let class = match tr.class {
            ObjectClass::Car | ObjectClass::Unknown => "Car",
            ObjectClass::Truck => "Truck",
            other => other.as_str(),
        };
        meta_rows.push((
            tr.actor_id,
            tr.length[0],
            tr.width[0],
            first,
            last,
            dir,
            class,
        ));
    }
    let zeros = vec![0i64; fr.len()];
    let zf = vec![0f64; fr.len()];
    let z = |name: &str| Column::new(name.into(), zeros.clone());
    let zc = |name: &str| Column::new(name.into(), zf.clone());
    let cols = vec![
        Column::new("frame".into(), fr),
        Column::new("id".into(), ids),
        Column::new("x".into(), xs),
        Column::new("y".into(), ys),
        Column::new("width".into(), ws),
        Column::new("height".into(), hs),
        Column::new("xVelocity".into(), vxs),
        Column::new("yVelocity".into(), vys),
        Column::new("xAcceleration".into(), axs),
        Column::new("yAcceleration".into(), ays),
        zc("frontSightDistance"),
        zc("backSightDistance"),
        zc("dhw"),
        zc("thw"),
        zc("ttc"),
        zc("precedingXVelocity"),
        z("precedingId"),
        z("followingId"),
        z("leftPrecedingId"),
        z("leftAlongsideId"),
        z("leftFollowingId"),
        z("rightPrecedingId"),
        z("rightAlongsideId"),
        z("rightFollowingId"),
        Column::new("laneId".into(), lanes),
    ];
    let tracks = DataFrame::new_infer_height(cols).map_err(|e| err(e.into()))?;
    mlcp_frame::io::write_csv_df(&tracks, &tracks_path).map_err(|e| err(e.into()))?;

    let m = &meta_rows;
    let tracks_meta = DataFrame::new_infer_height(vec![
        Column::new("id".into(), m.iter().map(|r| r.0).collect::<Vec<_>>()),
        Column::new("width".into(), m.iter().map(|r| r.1).collect::<Vec<_>>()),
        Column::new("height".into(), m.iter().map(|r| r.2).collect::<Vec<_>>()),
        Column::new(
            "initialFrame".into(),
            m.iter().map(|r| r.3).collect::<Vec<_>>(),
        ),
        Column::new(
            "finalFrame".into(),
            m.iter().map(|r| r.4).collect::<Vec<_>>(),
        ),
        Column::new(
            "numFrames".into(),
            m.iter().map(|r| r.4 - r.3 + 1).collect::<Vec<_>>(),
        ),
        Column::new("class".into(), m.iter().map(|r| r.6).collect::<Vec<_>>()),
        Column::new(
            "drivingDirection".into(),
            m.iter().map(|r| r.5).collect::<Vec<_>>(),
        ),
    ])
    .map_err(|e| err(e.into()))?;
    let meta_path = dir.join(format!("{recording:02}_tracksMeta.csv"));
    mlcp_frame::io::write_csv_df(&tracks_meta, &meta_path).map_err(|e| err(e.into()))?;

    let (t0, t1) = frame.time_range();
    let rec = DataFrame::new_infer_height(vec![
        Column::new("id".into(), vec![recording as i64]),
        Column::new("frameRate".into(), vec![frame_rate]),
        Column::new("locationId".into(), vec![0i64]),
        Column::new("speedLimit".into(), vec![-1.0f64]),
        Column::new("duration".into(), vec![t1 - t0]),
        Column::new("numVehicles".into(), vec![m.len() as i64]),
    ])
    .map_err(|e| err(e.into()))?;
    let rec_path = dir.join(format!("{recording:02}_recordingMeta.csv"));
    mlcp_frame::io::write_csv_df(&rec, &rec_path).map_err(|e| err(e.into()))?;
    Ok(tracks_path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classes_come_from_the_tracks_meta_and_bad_ones_name_the_file() {
        let mut b = FrameBuilder::new();
        for (id, class) in [(1u64, ObjectClass::Truck), (2, ObjectClass::Car)] {
            for k in 0..10 {
                b.push(RawSample {
                    t: k as f64 * 0.04,
                    actor_id: id,
                    role: Role::Other,
                    x: 20.0 * k as f64 * 0.04,
                    y: 3.5 * id as f64,
                    yaw: None,
                    vx: 20.0,
                    vy: 0.0,
                    ax: Some(0.0),
                    ay: Some(0.0),
                    length: 4.5,
                    width: 1.8,
                    class,
                });
            }
        }
        let (f, _) = b.finish().unwrap();
        let dir = tempfile::tempdir().unwrap();
        let tracks = write(&f, dir.path(), 3, 25.0, 3.5).unwrap();
        let log = read(&tracks, &ReadOptions::default()).unwrap();
        let classes = log.frame.actor_classes();
        assert_eq!(
            classes,
            vec![(1, ObjectClass::Truck), (2, ObjectClass::Car)]
        );
        let meta = dir.path().join("03_tracksMeta.csv");
        let text = std::fs::read_to_string(&meta).unwrap();
        std::fs::write(&meta, text.replace("Truck", "Tram")).unwrap();
        let e = read(&tracks, &ReadOptions::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("03_tracksMeta.csv") && e.contains("Tram"), "{e}");
    }
}
