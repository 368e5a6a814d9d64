//! Windows of relative kinematics for an ego–other pair: the one feature code path shared by
//! training (`mlcp`) and scanning (`scan`).
//!
//! A window of `Y` seconds sampled every `R` seconds ends at `t_end` (steps at `t_end - Y, ...,
//! t_end`). Each step's state is interpolated from the tracks with [`ActorTrack::at`], so logs at
//! any sample rate are resampled to `R`. Per step, [`STEP_FEATURES`] are computed in the road
//! frame of the ego's path ([`crate::road::RoadFrame`]: s along the road, d across it, to the
//! left), so curves and map frames change nothing: the pair's relative kinematics
//! ([`PAIR_FEATURES`]) and the intent features from the third actors around them
//! ([`INTENT_FEATURES`], from a [`Traffic`]); `out` is laid out step-major:
//! `out[k * STEP_FEATURES.len() + j]` is feature `j` at step `k` (k = 0 the oldest).
//!
//! ```
//! use mlcp_features::FeatureSpec;
//! let spec = FeatureSpec::default();
//! assert_eq!(spec.n_steps(), 11);
//! assert_eq!(spec.n_features(), 11 * 20);
//! ```

pub mod condition;
mod intent;
pub mod proximity;
pub mod road;
mod step;
mod traffic;

pub use intent::{intent_features, INTENT_FEATURES, LANE_M, LEAD_GAP_CAP_M, ROOM_CAP_M};
pub use step::{step_features, StepAnchor, PAIR_FEATURES};
pub use traffic::{neighbour_at, Neighbour, Traffic};

/// Per-step feature names, in order: the pair's, then the intent features.
pub const STEP_FEATURES: [&str; PAIR_FEATURES.len() + INTENT_FEATURES.len()] = step_names();

const fn step_names() -> [&'static str; PAIR_FEATURES.len() + INTENT_FEATURES.len()] {
    let mut a = [""; PAIR_FEATURES.len() + INTENT_FEATURES.len()];
    let mut i = 0;
    while i < PAIR_FEATURES.len() {
        a[i] = PAIR_FEATURES[i];
        i += 1;
    }
    while i < a.len() {
        a[i] = INTENT_FEATURES[i - PAIR_FEATURES.len()];
        i += 1;
    }
    a
}

use crate::road::RoadFrame;
use mlcp_frame::ActorTrack;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Version of the feature definitions; bump when any feature's meaning changes.
pub const FEATURE_VERSION: u32 = 3;

/// Features are rounded to multiples of 1/`QUANTUM_INV` (1e-6 in their units).
const QUANTUM_INV: f64 = 1e6;

/// Time tolerance (s) when a window step falls a rounding error outside a track.
const T_TOL: f64 = 1e-6;

/// What a window is: lead `X`, length `Y`, step `R`, the per-step features and their version.
/// Saved with every model and checked when a model is loaded.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FeatureSpec {
    /// Version of the feature definitions ([`FEATURE_VERSION`]).
    pub version: u32,
    /// `X`: seconds between the window's last step and the predicted collision.
    pub lead_s: f64,
    /// `Y`: seconds the window spans (first to last step).
    pub window_s: f64,
    /// `R`: seconds between steps.
    pub step_s: f64,
    /// Time-to-collision values are capped at this (s).
    pub ttc_cap_s: f64,
    /// Names of the per-step features, in order.
    pub step_features: Vec<String>,
}

impl Default for FeatureSpec {
    /// X = 1 s, Y = 2 s, R = 0.2 s (11 steps), TTC capped at 10 s.
    fn default() -> Self {
        FeatureSpec::new(1.0, 2.0, 0.2)
    }
}

/// Why a feature spec is unusable, or does not match the one a model was trained with.
#[derive(Debug, Error, PartialEq)]
pub enum SpecError {
    #[error("feature spec field `{field}` must be finite and positive, got {value}")]
    NotPositive { field: &'static str, value: f64 },
    #[error("window length Y = {window_s} s is not a whole number of steps R = {step_s} s")]
    NotWholeSteps { window_s: f64, step_s: f64 },
    #[error("feature version {found} is not supported (this build computes version {supported})")]
    Version { found: u32, supported: u32 },
    #[error("per-step features differ from this build's: expected [{expected}], found [{found}]")]
    StepFeatures { expected: String, found: String },
    #[error("feature spec mismatch in `{field}`: model has {model}, requested {requested}")]
    Mismatch {
        field: &'static str,
        model: String,
        requested: String,
    },
}

/// Why a window could not be built.
#[derive(Debug, Error, PartialEq)]
pub enum WindowError {
    #[error(
        "window step at t = {t:.3} s is outside actor {actor_id}'s track ({start:.3}–{end:.3} s)"
    )]
    OutsideTrack {
        actor_id: u64,
        t: f64,
        start: f64,
        end: f64,
    },
    #[error("output buffer has {found} slots, the feature spec needs {expected}")]
    BufferLength { expected: usize, found: usize },
    #[error("window end t_end = {0} is not finite")]
    NonFiniteTime(f64),
    #[error("actor {0} is not in the frame")]
    NoActor(u64),
}

impl FeatureSpec {
    /// A spec with lead `x`, window `y` and step `r` (seconds) and this build's features.
    pub fn new(lead_s: f64, window_s: f64, step_s: f64) -> Self {
        FeatureSpec {
            version: FEATURE_VERSION,
            lead_s,
            window_s,
            step_s,
            ttc_cap_s: 10.0,
            step_features: STEP_FEATURES.iter().map(|s| s.to_string()).collect(),
        }
    }

    /// The same spec with another lead time `X`.
    pub fn with_lead(&self, lead_s: f64) -> Self {
        FeatureSpec {
            lead_s,
            ..self.clone()
        }
    }

    /// Steps per window: `Y / R + 1`.
    pub fn n_steps(&self) -> usize {
        (self.window_s / self.step_s).round() as usize + 1
    }

    /// Features per window: steps × per-step features.
    pub fn n_features(&self) -> usize {
        self.n_steps() * self.step_features.len()
    }

    /// Feature names in `out` order, e.g. `rel_x@-2.0s` (step 2 s before `t_end`).
    pub fn names(&self) -> Vec<String> {
        let n = self.n_steps();
        let mut names = Vec::with_capacity(self.n_features());
        for k in 0..n {
            let dt = (n - 1 - k) as f64 * self.step_s;
            for f in &self.step_features {
                names.push(format!("{f}@-{dt:.1}s"));
            }
        }
        names
    }

    /// Checks that the spec is usable by this build.
    pub fn validate(&self) -> Result<(), SpecError> {
        if self.version != FEATURE_VERSION {
            return Err(SpecError::Version {
                found: self.version,
                supported: FEATURE_VERSION,
            });
        }
        for (field, value) in [
            ("lead_s", self.lead_s),
            ("window_s", self.window_s),
            ("step_s", self.step_s),
            ("ttc_cap_s", self.ttc_cap_s),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(SpecError::NotPositive { field, value });
            }
        }
        let steps = self.window_s / self.step_s;
        if (steps - steps.round()).abs() > 1e-6 {
            return Err(SpecError::NotWholeSteps {
                window_s: self.window_s,
                step_s: self.step_s,
            });
        }
        if self
            .step_features
            .iter()
            .map(String::as_str)
            .ne(STEP_FEATURES)
        {
            return Err(SpecError::StepFeatures {
                expected: STEP_FEATURES.join(", "),
                found: self.step_features.join(", "),
            });
        }
        Ok(())
    }

    /// Checks that `self` (a model's spec) computes the same features as `requested` (the spec a
    /// caller built its windows with). The lead time may differ only if `check_lead` is false.
    pub fn check_compatible(
        &self,
        requested: &FeatureSpec,
        check_lead: bool,
    ) -> Result<(), SpecError> {
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9;
        let fields = [
            ("lead_s", self.lead_s, requested.lead_s, check_lead),
            ("window_s", self.window_s, requested.window_s, true),
            ("step_s", self.step_s, requested.step_s, true),
            ("ttc_cap_s", self.ttc_cap_s, requested.ttc_cap_s, true),
        ];
        for (field, m, r, check) in fields {
            if check && !close(m, r) {
                return Err(SpecError::Mismatch {
                    field,
                    model: m.to_string(),
                    requested: r.to_string(),
                });
            }
        }
        if self.version != requested.version {
            return Err(SpecError::Mismatch {
                field: "version",
                model: self.version.to_string(),
                requested: requested.version.to_string(),
            });
        }
        if self.step_features != requested.step_features {
            return Err(SpecError::Mismatch {
                field: "step_features",
                model: self.step_features.join(","),
                requested: requested.step_features.join(","),
            });
        }
        Ok(())
    }
}

/// Fills `out` (length `spec.n_features()`) with the window of `other` relative to `ego` whose
/// last step is at `t_end`, in `road` (the road frame of the ego's whole track), with the third
/// actors of `traffic`. Fails when a step lies outside either track or `out` has the wrong
/// length. Does not allocate.
pub fn window_features(
    spec: &FeatureSpec,
    road: &RoadFrame,
    traffic: &Traffic,
    ego: &ActorTrack,
    other: &ActorTrack,
    t_end: f64,
    out: &mut [f64],
) -> Result<(), WindowError> {
    check_len(spec, out)?;
    let n_steps = spec.n_steps();
    if !t_end.is_finite() {
        return Err(WindowError::NonFiniteTime(t_end));
    }
    // A window ending exactly on the R grid (as a scan's do) has its steps at m·R, as the
    // scan's [`StepCache`] computes them.
    let k_end = (t_end / spec.step_s).round();
    let on_grid = k_end * spec.step_s == t_end;
    let step_t = |back: usize| {
        if on_grid {
            (k_end - back as f64) * spec.step_s
        } else {
            t_end - back as f64 * spec.step_s
        }
    };
    let seg = road.seg_at_time(step_t(n_steps - 1));
    let mut hints = (seg, seg);
    assemble(out, |k| {
        let t = step_t(n_steps - 1 - k);
        let step = PairStep::at(spec, road, traffic, ego, other, t, hints)?;
        hints = step.segs;
        Ok(step)
    })
}

/// `out` holds exactly one window of `spec`.
fn check_len(spec: &FeatureSpec, out: &[f64]) -> Result<(), WindowError> {
    let expected = spec.n_steps() * STEP_FEATURES.len();
    if out.len() != expected {
        return Err(WindowError::BufferLength {
            expected,
            found: out.len(),
        });
    }
    Ok(())
}

/// Writes the window's steps into `out`, `step_at(j)` being its j-th (0 = the first), each with
/// `lane_offset` relative to the ego's d at the first step: the one assembly [`window_features`]
/// and [`StepCache::window`] share.
fn assemble(
    out: &mut [f64],
    mut step_at: impl FnMut(usize) -> Result<PairStep, WindowError>,
) -> Result<(), WindowError> {
    let mut anchor_d = 0.0;
    for (j, chunk) in out.chunks_exact_mut(STEP_FEATURES.len()).enumerate() {
        let step = step_at(j)?;
        if j == 0 {
            anchor_d = step.ego_d;
        }
        step.write(anchor_d, chunk);
    }
    Ok(())
}

/// Index of `lane_offset` in [`STEP_FEATURES`]: the one feature that depends on the window (on
/// the ego's d at its first step), not only on the step.
const LANE_OFFSET: usize = 12;
const _: () = assert!(matches!(
    PAIR_FEATURES[LANE_OFFSET].as_bytes(),
    b"lane_offset"
));

/// One step of a pair's window, which every window holding that step shares: the quantised
/// [`STEP_FEATURES`] (`lane_offset` is filled in by [`PairStep::write`]), the two road offsets
/// `lane_offset` is made of, and the road segments of both (hints for the next step).
#[derive(Clone, Copy, Debug)]
struct PairStep {
    feats: [f64; STEP_FEATURES.len()],
    ego_d: f64,
    other_d: f64,
    segs: (usize, usize),
}

impl PairStep {
    #[allow(clippy::too_many_arguments)]
    fn at(
        spec: &FeatureSpec,
        road: &RoadFrame,
        traffic: &Traffic,
        ego: &ActorTrack,
        other: &ActorTrack,
        t: f64,
        hints: (usize, usize),
    ) -> Result<PairStep, WindowError> {
        let e = state_at(ego, t)?;
        let o = state_at(other, t)?;
        let re = road.pose(&e, hints.0);
        let ro = road.pose(&o, hints.1);
        let mut feats = [0.0; STEP_FEATURES.len()];
        let (pair, intent) = feats.split_at_mut(PAIR_FEATURES.len());
        step_features(
            &e,
            &re,
            &ro,
            &StepAnchor::from_ego(&re),
            spec.ttc_cap_s,
            pair,
        );
        intent_features(
            road,
            traffic,
            t,
            ego.actor_id,
            other.actor_id,
            &re,
            &ro,
            intent,
        );
        feats.iter_mut().for_each(|v| *v = quantise(*v));
        Ok(PairStep {
            feats,
            ego_d: re.d,
            other_d: ro.d,
            segs: (re.seg, ro.seg),
        })
    }

    /// The step's features in a window whose first step has the ego at `anchor_d`.
    fn write(&self, anchor_d: f64, out: &mut [f64]) {
        out.copy_from_slice(&self.feats);
        out[LANE_OFFSET] = quantise(self.other_d - anchor_d);
    }
}

/// `v` on the 1 µ grid: a value that is exactly 0 on a straight road (a tree may split there)
/// stays 0 when the same log comes in a rotated or far-away map frame (±1e-9 m).
#[inline]
fn quantise(v: f64) -> f64 {
    round_half_away(v * QUANTUM_INV) / QUANTUM_INV
}

/// `f64::round` (half away from zero) without the libm call it compiles to on baseline x86-64
/// (9 % of a scan's instructions went there): truncate through i64, then compare the fraction,
/// which is exact below 2^52; at and above it every double is already an integer.
#[inline]
fn round_half_away(x: f64) -> f64 {
    const EXACT: f64 = 4_503_599_627_370_496.0; // 2^52
    if x.is_nan() || x.abs() >= EXACT {
        return x; // NaN, infinite or already integral
    }
    let t = x as i64 as f64;
    let f = x - t;
    let r = if f >= 0.5 {
        t + 1.0
    } else if f <= -0.5 {
        t - 1.0
    } else {
        t
    };
    // round(-0.3) is -0.0.
    r.copysign(x)
}

/// The steps of one pair on the grid t = m·R, kept for the windows that share them: a scan's
/// windows end on consecutive grid points, so each new window needs one new step, not
/// `n_steps`. [`StepCache::window`] writes what [`window_features`] writes for t_end = k·R, bit
/// for bit: both put the steps at m·R, and the road projection does not depend on its hint
/// ([`RoadFrame::project`]). Clear it between pairs.
#[derive(Clone, Debug, Default)]
pub struct StepCache {
    slots: Vec<Option<(i64, PairStep)>>,
}

impl StepCache {
    /// Forgets every step (a new pair, road or traffic).
    pub fn clear(&mut self) {
        self.slots.iter_mut().for_each(|s| *s = None);
    }

    /// [`window_features`] of the window whose last step is at grid point `k_end` (t = k_end·R),
    /// reusing the steps of earlier windows of the same pair.
    #[allow(clippy::too_many_arguments)]
    pub fn window(
        &mut self,
        spec: &FeatureSpec,
        road: &RoadFrame,
        traffic: &Traffic,
        ego: &ActorTrack,
        other: &ActorTrack,
        k_end: i64,
        out: &mut [f64],
    ) -> Result<(), WindowError> {
        check_len(spec, out)?;
        let n_steps = spec.n_steps();
        if self.slots.len() != n_steps {
            self.slots = vec![None; n_steps];
        }
        let slot = |m: i64| m.rem_euclid(n_steps as i64) as usize;
        let m0 = k_end - (n_steps as i64 - 1);
        let slots = &mut self.slots;
        assemble(out, |j| {
            let m = m0 + j as i64;
            if let Some((tag, step)) = slots[slot(m)] {
                if tag == m {
                    return Ok(step);
                }
            }
            let t = m as f64 * spec.step_s;
            if !t.is_finite() {
                return Err(WindowError::NonFiniteTime(t));
            }
            let hints = match slots[slot(m - 1)] {
                Some((tag, prev)) if tag == m - 1 => prev.segs,
                _ => {
                    let seg = road.seg_at_time(t);
                    (seg, seg)
                }
            };
            let step = PairStep::at(spec, road, traffic, ego, other, t, hints)?;
            slots[slot(m)] = Some((m, step));
            Ok(step)
        })
    }
}

/// [`window_features`] of `other_id` relative to `ego_id` in `frame`, with the ego's road frame
/// (lanes of 3.5 m) and every other actor of the frame as its traffic: the window a scan with
/// default settings computes on a frame of gap-free vehicle tracks (conditioning aside). For
/// fixtures and examples that train small models on simulated frames.
pub fn frame_window(
    spec: &FeatureSpec,
    frame: &mlcp_frame::TrajectoryFrame,
    ego_id: u64,
    other_id: u64,
    t_end: f64,
    out: &mut [f64],
) -> Result<(), WindowError> {
    let tracks = frame.tracks();
    let find = |id: u64| tracks.iter().find(|t| t.actor_id == id).copied();
    let ego = find(ego_id).ok_or(WindowError::NoActor(ego_id))?;
    let other = find(other_id).ok_or(WindowError::NoActor(other_id))?;
    let road = RoadFrame::from_track(&ego, 3.5);
    let third = tracks.iter().filter(|t| t.actor_id != ego_id).copied();
    let traffic = Traffic::new(third.collect());
    window_features(spec, &road, &traffic, &ego, &other, t_end, out)
}

/// The earliest and latest `t_end` for which a window fits inside both tracks, if any.
pub fn t_end_range(spec: &FeatureSpec, ego: &ActorTrack, other: &ActorTrack) -> Option<(f64, f64)> {
    if ego.is_empty() || other.is_empty() {
        return None;
    }
    let (e0, e1) = ego.time_range();
    let (o0, o1) = other.time_range();
    let lo = e0.max(o0) + spec.window_s;
    let hi = e1.min(o1);
    (lo <= hi).then_some((lo, hi))
}

fn state_at(track: &ActorTrack, t: f64) -> Result<mlcp_frame::Sample, WindowError> {
    if let Some(s) = track.at(t) {
        return Ok(s);
    }
    if track.is_empty() {
        return Err(WindowError::OutsideTrack {
            actor_id: track.actor_id,
            t,
            start: f64::NAN,
            end: f64::NAN,
        });
    }
    let (start, end) = track.time_range();
    // Tolerate a rounding error at either end of the track.
    let tc = t.clamp(start, end);
    if (tc - t).abs() <= T_TOL {
        if let Some(mut s) = track.at(tc) {
            s.t = t;
            return Ok(s);
        }
    }
    Err(WindowError::OutsideTrack {
        actor_id: track.actor_id,
        t,
        start,
        end,
    })
}

#[cfg(test)]
mod tests;
