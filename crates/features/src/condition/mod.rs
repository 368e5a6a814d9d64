//! Track conditioning, applied to every frame before anything reads its kinematics (scanning,
//! training windows): the ego's geometry from configuration, a per-track constant-acceleration
//! Kalman filter with a Rauch–Tung–Striebel smoother (position, velocity, acceleration and
//! heading robust to tracker noise), gaps that split tracks, and a held heading while an object
//! stands still. [`condition_frame`] is the one function that does it.
//!
//! # The smoother
//! Each segment (a run of samples with no gap longer than `max_gap_s`) is smoothed on its own,
//! x and y independently, state (p, v, a), white-jerk process noise of spectral density
//! `q_jerk` (default 2 m²/s⁵), measurements of position (σ `sigma_pos_m`, 0.08 m) and of the
//! log's velocity (σ `sigma_vel_mps`, 0.15 m/s): the tracker noise of issue 12. The log's own
//! accelerations are not used (they are usually differenced from noisy velocities). With
//! these values a 20 Hz lane change keeps its lateral speed within ≈ 0.05 m/s and its
//! acceleration within ≈ 0.2 m/s² RMS under that noise (differencing gives ≈ 2 m/s²), while a
//! clean track is left within millimetres; a braking step is rounded over ≈ 0.3 s. Heading is
//! smoothed the same way (unwrapped, position-only, `q_yaw` 0.5 rad²/s⁵, σ `sigma_yaw_rad`
//! 0.01 rad). While the smoothed speed is below `stopped_speed_mps` (1 m/s) the heading is
//! held at the last moving sample's (the next one's before the object first moves); a segment
//! that never moves keeps its smoothed measured heading.
//!
//! # Gaps
//! A gap longer than `max_gap_s` (0.5 s) splits a track: the smoother restarts, and consumers
//! take [`mlcp_frame::ActorTrack::segments`], so no window, contact test or fault window is
//! interpolated across it.
//!
//! # Impacts
//! The first sample at which a vehicle's recorded box overlaps another's after they were seen
//! apart, where the recorded velocities show a crash pulse ([`impact::Impact`]), splits both
//! tracks for the smoother too: the approach is smoothed from pre-impact samples only and the
//! motion after it from post-impact samples only, so the crash's abrupt change of speed is not
//! spread back over the second before it, and a touch the recording shows for one sample (a
//! bounce) is kept. The tracks stay whole for everything else; [`Conditioned::impacts`] lists
//! the splits. Overlaps without a pulse (tracker boxes that drift into each other while both
//! drive on) are left to the scan's contact analysis, smoothed as before.

pub mod impact;
pub mod kalman;
pub mod noise;

use kalman::{Noise, Scratch};
use mlcp_frame::{ActorTrack, FrameError, Role, TrajectoryFrame};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

/// The ego's bounding box and where its pose is measured.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct VehicleGeometry {
    /// Box length (m); `None`: keep the log's.
    pub length_m: Option<f64>,
    /// Box width (m); `None`: keep the log's.
    pub width_m: Option<f64>,
    /// Where the pose's reference point is, relative to the box centre, in the vehicle frame
    /// (m, x forward, y left): `[-1.4, 0.0]` for a rear-axle `base_link` 1.4 m behind the
    /// centre. The frame is moved to the box centre.
    pub ref_offset_m: [f64; 2],
}

impl VehicleGeometry {
    /// Whether this changes anything.
    pub fn is_identity(&self) -> bool {
        self.length_m.is_none() && self.width_m.is_none() && self.ref_offset_m == [0.0, 0.0]
    }
}

/// How tracks are conditioned (see the module docs for the defaults and why).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ConditionConfig {
    /// Smooth the tracks (off: only geometry and gaps).
    pub smooth: bool,
    /// A gap between samples longer than this (s) splits the track.
    pub max_gap_s: f64,
    pub q_jerk: f64,
    pub sigma_pos_m: f64,
    pub sigma_vel_mps: f64,
    pub q_yaw: f64,
    pub sigma_yaw_rad: f64,
    pub stopped_speed_mps: f64,
    /// A recorded overlap splits the smoother only when either vehicle's recorded velocity
    /// changes by at least this much (m/s) across it ([`impact::Impact::pulse_mps`]).
    pub impact_pulse_mps: f64,
    /// The ego's geometry (`[vehicle]` in the scan configuration, `--ego-size`).
    #[serde(skip)]
    pub ego: VehicleGeometry,
}

impl Default for ConditionConfig {
    fn default() -> Self {
        ConditionConfig {
            smooth: true,
            max_gap_s: 0.5,
            q_jerk: 2.0,
            sigma_pos_m: 0.08,
            sigma_vel_mps: 0.15,
            q_yaw: 0.5,
            sigma_yaw_rad: 0.01,
            stopped_speed_mps: 1.0,
            impact_pulse_mps: 1.5,
            ego: VehicleGeometry::default(),
        }
    }
}

impl ConditionConfig {
    /// The first setting that is out of range, as (field, value, requirement).
    pub fn invalid(&self) -> Option<(&'static str, f64, &'static str)> {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        let g = &self.ego;
        let checks = [
            ("max_gap_s", self.max_gap_s, pos(self.max_gap_s)),
            ("q_jerk", self.q_jerk, pos(self.q_jerk)),
            (
                "impact_pulse_mps",
                self.impact_pulse_mps,
                pos(self.impact_pulse_mps),
            ),
            ("sigma_pos_m", self.sigma_pos_m, pos(self.sigma_pos_m)),
            ("sigma_vel_mps", self.sigma_vel_mps, pos(self.sigma_vel_mps)),
            ("q_yaw", self.q_yaw, pos(self.q_yaw)),
            ("sigma_yaw_rad", self.sigma_yaw_rad, pos(self.sigma_yaw_rad)),
            (
                "stopped_speed_mps",
                self.stopped_speed_mps,
                self.stopped_speed_mps.is_finite() && self.stopped_speed_mps >= 0.0,
            ),
            (
                "vehicle.length_m",
                g.length_m.unwrap_or(1.0),
                pos(g.length_m.unwrap_or(1.0)),
            ),
            (
                "vehicle.width_m",
                g.width_m.unwrap_or(1.0),
                pos(g.width_m.unwrap_or(1.0)),
            ),
            (
                "vehicle.ref_offset_m",
                g.ref_offset_m[0].abs() + g.ref_offset_m[1].abs(),
                g.ref_offset_m.iter().all(|v| v.is_finite()),
            ),
        ];
        checks
            .into_iter()
            .find(|c| !c.2)
            .map(|(f, v, _)| (f, v, "positive and finite (offsets: finite)"))
    }
}

/// A conditioned frame and what conditioning found.
#[derive(Clone, Debug)]
pub struct Conditioned {
    pub frame: TrajectoryFrame,
    /// The frame as it was recorded (its columns are shared, not copied): the test of whether
    /// the recorded boxes touch where the conditioned ones do (the scan's contact analysis).
    pub raw: TrajectoryFrame,
    /// Gaps longer than `max_gap_s` over all tracks.
    pub n_gaps: usize,
    pub max_gap_s: f64,
    /// The first impact of every pair whose recorded boxes touch with a crash pulse (the ego's
    /// box with its configured geometry), where the smoother split both tracks.
    pub impacts: Vec<impact::Impact>,
}

impl Conditioned {
    /// The impact of actors `a` and `b`, if their recorded boxes touch with a crash pulse.
    pub fn impact_of(&self, a: u64, b: u64) -> Option<&impact::Impact> {
        self.impacts.iter().find(|i| i.is_pair(a, b))
    }

    /// Every actor's gap-free segments, in `actor_id` then time order.
    pub fn segments(&self) -> Vec<ActorTrack<'_>> {
        self.frame
            .tracks()
            .iter()
            .flat_map(|t| t.segments(self.max_gap_s))
            .collect()
    }
}

/// One actor's conditioned columns: its rows of the new frame's columns, and the heading
/// smoother's rate outputs.
struct TrackOut<'a> {
    x: &'a mut [f64],
    y: &'a mut [f64],
    yaw: &'a mut [f64],
    vx: &'a mut [f64],
    vy: &'a mut [f64],
    ax: &'a mut [f64],
    ay: &'a mut [f64],
    length: &'a mut [f64],
    width: &'a mut [f64],
    rate: Vec<f64>,
    rate_dot: Vec<f64>,
}

/// Conditions `frame` (see the module docs): the ego's geometry, then per track and per
/// segment the smoother and the held heading. Tracks run in parallel, each writing its rows of
/// the new columns in place (tracks are contiguous row ranges in frame order); each worker
/// reuses its buffers. The result is a valid canonical frame with the same rows, ids, roles
/// and classes.
pub fn condition_frame(
    frame: &TrajectoryFrame,
    cfg: &ConditionConfig,
) -> Result<Conditioned, FrameError> {
    let tracks = frame.tracks();
    let n = frame.len();
    if tracks.iter().map(|t| t.len()).sum::<usize>() != n {
        return Err(FrameError::Empty);
    }
    // Impacts are found on the recorded boxes, the ego's with its configured geometry: without
    // smoothing they are read off the result below.
    let found = if cfg.ego.is_identity() {
        Some(impact::impacts(&tracks, cfg.impact_pulse_mps))
    } else if cfg.smooth {
        let geometry_only = ConditionConfig {
            smooth: false,
            ..*cfg
        };
        Some(condition_frame(frame, &geometry_only)?.impacts)
    } else {
        None
    };
    let impacts = found.clone().unwrap_or_default();
    let splits: Vec<Vec<usize>> = tracks
        .iter()
        .map(|tr| {
            let mut k: Vec<usize> = impacts
                .iter()
                .filter(|i| i.a == tr.actor_id || i.b == tr.actor_id)
                .filter_map(|i| i.split_index(tr.t))
                .collect();
            k.sort_unstable();
            k.dedup();
            k
        })
        .collect();
    let mut f: [Vec<f64>; 9] = std::array::from_fn(|_| vec![0.0; n]);
    let mut rest: Vec<&mut [f64]> = f.iter_mut().map(|v| v.as_mut_slice()).collect();
    let mut rows: Vec<[&mut [f64]; 9]> = Vec::with_capacity(tracks.len());
    for tr in &tracks {
        rows.push(std::array::from_fn(|k| {
            let (mine, later) = std::mem::take(&mut rest[k]).split_at_mut(tr.len());
            rest[k] = later;
            mine
        }));
    }
    tracks
        .par_iter()
        .zip(rows)
        .zip(&splits)
        .for_each_init(Scratch::default, |s, ((tr, cols), at)| {
            condition_track(tr, cfg, at, s, cols)
        });
    let n_gaps = tracks.iter().map(|tr| tr.n_gaps(cfg.max_gap_s)).sum();
    let raw = frame.clone();
    let frame = frame.with_kinematics(f)?;
    let impacts = match found {
        Some(i) => i,
        None => impact::impacts(&frame.tracks(), cfg.impact_pulse_mps),
    };
    Ok(Conditioned {
        frame,
        raw,
        n_gaps,
        max_gap_s: cfg.max_gap_s,
        impacts,
    })
}

/// Conditions one track into `cols` (its rows of the nine kinematic columns, in
/// [`TrajectoryFrame::with_kinematics`] order), smoothing separately before and after each
/// index in `impacts` (sorted) and each gap.
fn condition_track(
    tr: &ActorTrack,
    cfg: &ConditionConfig,
    impacts: &[usize],
    s: &mut Scratch,
    cols: [&mut [f64]; 9],
) {
    let [x, y, yaw, vx, vy, ax, ay, length, width] = cols;
    let src = [
        tr.x, tr.y, tr.yaw, tr.vx, tr.vy, tr.ax, tr.ay, tr.length, tr.width,
    ];
    let mut o = TrackOut {
        x,
        y,
        yaw,
        vx,
        vy,
        ax,
        ay,
        length,
        width,
        rate: vec![0.0; tr.len()],
        rate_dot: vec![0.0; tr.len()],
    };
    let dst = [
        &mut *o.x,
        &mut *o.y,
        &mut *o.yaw,
        &mut *o.vx,
        &mut *o.vy,
        &mut *o.ax,
        &mut *o.ay,
        &mut *o.length,
        &mut *o.width,
    ];
    for (d, s) in dst.into_iter().zip(src) {
        d.copy_from_slice(s);
    }
    if tr.role == Role::Ego {
        apply_geometry(&mut o, &cfg.ego);
    }
    if !cfg.smooth {
        return;
    }
    let mut start = 0;
    for end in 1..=tr.len() {
        if end == tr.len()
            || tr.t[end] - tr.t[end - 1] > cfg.max_gap_s
            || impacts.binary_search(&end).is_ok()
        {
            smooth_segment(
                &tr.t[start..end],
                (tr.vx, tr.vy),
                &mut o,
                start..end,
                cfg,
                s,
            );
            start = end;
        }
    }
}

/// Moves the pose from the reference point to the box centre and sets the box size.
fn apply_geometry(o: &mut TrackOut, g: &VehicleGeometry) {
    if g.is_identity() {
        return;
    }
    let [dx, dy] = g.ref_offset_m;
    for i in 0..o.x.len() {
        let (sn, cs) = o.yaw[i].sin_cos();
        o.x[i] -= dx * cs - dy * sn;
        o.y[i] -= dx * sn + dy * cs;
        if let Some(l) = g.length_m {
            o.length[i] = l;
        }
        if let Some(w) = g.width_m {
            o.width[i] = w;
        }
    }
}

fn smooth_segment(
    t: &[f64],
    raw_v: (&[f64], &[f64]),
    o: &mut TrackOut,
    r: std::ops::Range<usize>,
    cfg: &ConditionConfig,
    s: &mut Scratch,
) {
    let pos_noise = Noise {
        q: cfg.q_jerk,
        sigma_p: cfg.sigma_pos_m,
        sigma_v: Some(cfg.sigma_vel_mps),
    };
    let (x, vx, ax) = (
        &mut o.x[r.clone()],
        &mut o.vx[r.clone()],
        &mut o.ax[r.clone()],
    );
    kalman::smooth(t, x, vx, ax, &pos_noise, s);
    let (y, vy, ay) = (
        &mut o.y[r.clone()],
        &mut o.vy[r.clone()],
        &mut o.ay[r.clone()],
    );
    kalman::smooth(t, y, vy, ay, &pos_noise, s);
    // Moving: both the log's and the smoothed speed at or above `stopped_speed_mps`. The
    // headings of stopped samples are replaced before the heading is smoothed, so a standing
    // object's random headings never reach the smoother.
    let yaw = &mut o.yaw[r.clone()];
    let v_stop = cfg.stopped_speed_mps;
    let (rvx, rvy) = (&raw_v.0[r.clone()], &raw_v.1[r.clone()]);
    let (svx, svy) = (&o.vx[r.clone()], &o.vy[r.clone()]);
    let moving = |i: usize| rvx[i].hypot(rvy[i]).min(svx[i].hypot(svy[i])) >= v_stop;
    hold_heading_while_stopped(yaw, moving);
    unwrap(yaw);
    let yaw_noise = Noise {
        q: cfg.q_yaw,
        sigma_p: cfg.sigma_yaw_rad,
        sigma_v: None,
    };
    // The yaw's rate and its derivative are not kept.
    let (rate, rate_dot) = (&mut o.rate[r.clone()], &mut o.rate_dot[r]);
    kalman::smooth(t, yaw, rate, rate_dot, &yaw_noise, s);
    for v in yaw.iter_mut() {
        *v = mlcp_frame::wrap_angle(*v);
    }
}

/// Removes jumps of more than π between neighbouring headings.
fn unwrap(yaw: &mut [f64]) {
    let mut offset = 0.0;
    for i in 1..yaw.len() {
        let d = yaw[i] + offset - yaw[i - 1];
        offset -= TAU * (d / TAU).round();
        yaw[i] += offset;
    }
}

/// Holds the heading while not `moving`: the last moving sample's, or the first moving one's
/// before the object moves at all; untouched when it never moves.
fn hold_heading_while_stopped(yaw: &mut [f64], moving: impl Fn(usize) -> bool) {
    let Some(first) = (0..yaw.len()).find(|&i| moving(i)) else {
        return;
    };
    let mut held = yaw[first];
    for (i, y) in yaw.iter_mut().enumerate() {
        if moving(i) {
            held = *y;
        } else {
            *y = held;
        }
    }
}

#[cfg(test)]
mod tests;
