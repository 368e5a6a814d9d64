//! What the scanner needs from a model: window timing, features of one ego–other window, batch
//! scoring and the alert threshold ([`WindowScorer`]); and the time-to-collision rule
//! ([`TtcRule`]), the baseline every MLCP is compared with.

use mlcp_features::road::RoadFrame;
use mlcp_features::{StepCache, Traffic};
use mlcp_frame::geom::Obb;
use mlcp_frame::{ActorTrack, Sample};

/// When a scorer's windows lie relative to the collision they predict (seconds).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct WindowTiming {
    /// X: the window ends this long before the predicted collision.
    pub lead_s: f64,
    /// Y: the window's length.
    pub window_s: f64,
    /// R: the step between window steps, and between scanned windows.
    pub step_s: f64,
}

/// A model that scores ego–other windows: an MLCP, or a rule baseline.
pub trait WindowScorer: Send + Sync {
    /// A short name for reports.
    fn name(&self) -> String;
    /// The window layout; scanning slides `t_end` on the `step_s` grid.
    fn timing(&self) -> WindowTiming;
    /// Number of features per window.
    fn n_features(&self) -> usize;
    /// Whether [`WindowScorer::features`] reads the third actors (else callers may pass
    /// [`Traffic::empty`] and skip building one).
    fn uses_traffic(&self) -> bool {
        false
    }
    /// Fills `out` (`n_features()` long) with the window ending at `t_end`; `false` when the
    /// window cannot be built (outside the tracks). `road` is the road frame of the ego's track,
    /// `traffic` the actors other than the ego.
    fn features(
        &self,
        road: &RoadFrame,
        traffic: &Traffic,
        ego: &ActorTrack,
        other: &ActorTrack,
        t_end: f64,
        out: &mut [f64],
    ) -> bool;
    /// [`WindowScorer::features`] of the window ending on grid point `k` (t_end = k·step_s).
    /// A scorer whose windows are rows of per-step features (the MLCP's) keeps the steps in
    /// `steps`, which the windows ending on the next grid points share; the caller clears it
    /// between pairs. By default, [`WindowScorer::features`] at k·step_s.
    #[allow(clippy::too_many_arguments)]
    fn grid_features(
        &self,
        steps: &mut StepCache,
        road: &RoadFrame,
        traffic: &Traffic,
        ego: &ActorTrack,
        other: &ActorTrack,
        k: i64,
        out: &mut [f64],
    ) -> bool {
        let _ = steps;
        let t_end = k as f64 * self.timing().step_s;
        self.features(road, traffic, ego, other, t_end, out)
    }
    /// Scores `rows` (row-major, `n_features()` wide) into `out` (cleared first).
    fn score_batch(&self, rows: &[f64], out: &mut Vec<f64>);
    /// [`WindowScorer::score_batch`] where a score is at least `level`; elsewhere any value
    /// below `level` (deciding alerts needs no more, and a forest can stop early). The
    /// default scores exactly.
    fn score_batch_above(&self, rows: &[f64], level: f64, out: &mut Vec<f64>) {
        let _ = level;
        self.score_batch(rows, out);
    }
    /// The scorer's own alert threshold, in its own rule (the MLCP: alert when the vote share is
    /// strictly above it).
    fn threshold(&self) -> f64;
    /// The level at or above which a score raises an alert, for threshold `p` in the scorer's
    /// own rule: `scan --threshold P` and the stored threshold go through it alike, so an
    /// override of P alerts exactly as a stored P would. The default: scores at or above `p`.
    fn alert_level(&self, p: f64) -> f64 {
        p
    }
    /// A union's parts ([`super::OrTtc`]): its model scorer, the threshold the model alerts at
    /// within the union, and its TTC rule, for comparing each part alone with the union;
    /// `None` for a scorer that is no union.
    fn union_parts(&self) -> Option<(&dyn WindowScorer, f64, TtcRule)> {
        None
    }
    /// Which rule an alert of this scorer comes from ([`Source`]): the model's by default.
    fn source(&self) -> Source {
        Source::MODEL
    }
    /// [`WindowScorer::score_batch_above`] at `level` (the scan's alert level: scores below it
    /// are not exact), and in `sources` (cleared first) which rules put each window at or
    /// above `level`: [`WindowScorer::source`] for the windows that alert, [`Source::NONE`]
    /// for the rest. A union ([`super::OrTtc`]) says which of its two rules fired.
    fn score_batch_sources(
        &self,
        rows: &[f64],
        level: f64,
        out: &mut Vec<f64>,
        sources: &mut Vec<Source>,
    ) {
        self.score_batch_above(rows, level, out);
        let own = self.source();
        sources.clear();
        sources.extend(
            out.iter()
                .map(|&s| if s >= level { own } else { Source::NONE }),
        );
    }
}

/// The rules behind an alert: the model, the time-to-collision rule, or both (a bit set; an
/// alert's is the union of its windows').
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Source(u8);

impl Source {
    pub const NONE: Source = Source(0);
    pub const MODEL: Source = Source(1);
    pub const TTC: Source = Source(2);
    pub const BOTH: Source = Source(3);

    /// Both sets' rules.
    #[inline]
    pub fn or(self, other: Source) -> Source {
        Source(self.0 | other.0)
    }

    /// The name in `events.*` (`source`): `model`, `ttc` or `model+ttc`; `None` for no rule.
    pub fn name(self) -> Option<&'static str> {
        match self.0 {
            1 => Some("model"),
            2 => Some("ttc"),
            3 => Some("model+ttc"),
            _ => None,
        }
    }
}

/// The alert level of a scan: `settings.threshold` (an override) or the scorer's own threshold,
/// through [`WindowScorer::alert_level`].
pub fn alert_level<S: WindowScorer + ?Sized>(scorer: &S, threshold: Option<f64>) -> f64 {
    scorer.alert_level(threshold.unwrap_or_else(|| scorer.threshold()))
}

/// The time-to-collision baseline: alert when, extrapolating both vehicles at their current
/// velocities (boxes keep their headings), their boxes would overlap within `ttc_s` seconds.
/// The single feature is that time (`f64::INFINITY` beyond the horizon); the score is 1 when it
/// is below `ttc_s`, else 0. With `lateral_s`, the other's motion across the ego's heading,
/// relative to the ego, is extrapolated for at most that long (`--ttc-lateral`) when the other
/// heads the ego's way (within [`SAME_DIRECTION_DEG`]: a lane change ends in a lane); oncoming
/// and crossing traffic keeps its own velocity.
#[derive(Clone, Copy, Debug)]
pub struct TtcRule {
    /// Alert horizon (s); 2.5 s by default.
    pub ttc_s: f64,
    /// Extrapolation step (s).
    pub step_s: f64,
    /// Scan step (s), matched to the MLCP's R for a fair comparison.
    pub scan_step_s: f64,
    /// How long the relative lateral motion of same-direction traffic is extrapolated (s);
    /// `None`: the whole horizon.
    pub lateral_s: Option<f64>,
    /// Extrapolate each vehicle's braking (its deceleration along its velocity), not constant
    /// velocity (`--ttc-accel`): a braking vehicle slows down to a stop and stays there. A
    /// vehicle that speeds up is taken at constant velocity: a recorded track's positive
    /// accelerations are mostly its noise, and they only make contacts that do not come.
    pub accel: bool,
}

impl Default for TtcRule {
    fn default() -> Self {
        TtcRule {
            ttc_s: 2.5,
            step_s: 0.05,
            scan_step_s: 0.2,
            lateral_s: None,
            accel: false,
        }
    }
}

/// Vehicles whose headings differ by at most this (degrees) travel the same way: the TTC
/// rule's lateral cap applies to them, and the union's model scores only them
/// ([`super::or_ttc`]).
pub const SAME_DIRECTION_DEG: f64 = 45.0;

/// Whether `other` heads the same way as `ego` ([`SAME_DIRECTION_DEG`]).
#[inline]
pub fn same_direction(ego: &Sample, other: &Sample) -> bool {
    mlcp_frame::wrap_angle(other.yaw - ego.yaw).abs() <= SAME_DIRECTION_DEG.to_radians()
}

/// How far a vehicle at speed `v` (m/s) with acceleration `a` (m/s²) along its path travels in
/// `dt` seconds, never backwards: a braking vehicle stops and stays.
#[inline]
fn travelled(v: f64, a: f64, dt: f64) -> f64 {
    if a < 0.0 && v + a * dt < 0.0 {
        // Stops at t = −v / a.
        -0.5 * v * v / a
    } else {
        v * dt + 0.5 * a * dt * dt
    }
}

/// How one vehicle's position is extrapolated, worked out once per state: its displacement
/// after `dt` is `dir · travelled(speed, accel, dt)`. At constant velocity `dir` is the velocity
/// itself with unit speed and no acceleration, so the displacement is exactly `v · dt`; with
/// accelerations it is the unit velocity, the speed and the braking along the velocity (0 when
/// the vehicle stands, speeds up or the acceleration is unknown).
#[derive(Clone, Copy, Debug)]
struct Extrapolation {
    dir: (f64, f64),
    speed: f64,
    accel: f64,
}

impl Extrapolation {
    #[inline]
    fn of(s: &Sample, accel: bool) -> Extrapolation {
        let at_constant_velocity = Extrapolation {
            dir: (s.vx, s.vy),
            speed: 1.0,
            accel: 0.0,
        };
        if !accel {
            return at_constant_velocity;
        }
        let v = s.vx.hypot(s.vy);
        if v.is_nan() || v <= 1e-9 {
            return Extrapolation {
                dir: (0.0, 0.0),
                speed: 0.0,
                accel: 0.0,
            };
        }
        let a = (s.ax * s.vx + s.ay * s.vy) / v;
        Extrapolation {
            dir: (s.vx / v, s.vy / v),
            speed: v,
            accel: if a.is_finite() { a.min(0.0) } else { 0.0 },
        }
    }

    /// The displacement after `dt` seconds.
    #[inline]
    fn at(&self, dt: f64) -> (f64, f64) {
        let d = travelled(self.speed, self.accel, dt);
        (self.dir.0 * d, self.dir.1 * d)
    }
}

/// Whether a relative position `p` moving at `v` for `len` seconds comes within `reach`.
#[inline]
fn segment_meets(p: (f64, f64), v: (f64, f64), len: f64, reach: f64) -> bool {
    let vv = v.0 * v.0 + v.1 * v.1;
    // The time of closest approach, clamped to the segment.
    let t = if vv > 0.0 {
        (-(p.0 * v.0 + p.1 * v.1) / vv).clamp(0.0, len)
    } else {
        0.0
    };
    let (dx, dy) = (p.0 + v.0 * t, p.1 + v.1 * t);
    // NaN states (no box) compare false here and keep the box checks, which handle them.
    (dx * dx + dy * dy).partial_cmp(&(reach * reach)) != Some(std::cmp::Ordering::Greater)
}

/// Whether the boxes' circumscribed circles come within touching distance at some time in
/// [0, horizon], the other moving as [`TtcRule::ttc`] extrapolates it (its relative velocity,
/// less `w` after `cap` seconds): when they do not, neither can the boxes (each box lies inside
/// its circle), so the box checks are skipped.
///
/// `slack` widens the reach: with accelerations ([`TtcRule::accel`]) each vehicle's position
/// departs from its constant-velocity one by at most ½·|a|·t² (a braking vehicle that stops
/// departs by less), so the sum of both at the horizon bounds it.
#[inline]
fn circles_meet(
    ego: &Sample,
    other: &Sample,
    cap: f64,
    horizon: f64,
    w: (f64, f64),
    slack: f64,
) -> bool {
    let p = (other.x - ego.x, other.y - ego.y);
    let v = (other.vx - ego.vx, other.vy - ego.vy);
    // A micrometre of margin for rounding in the boxes' corners.
    let reach =
        0.5 * (ego.length.hypot(ego.width) + other.length.hypot(other.width)) + 1e-6 + slack;
    segment_meets(p, v, cap, reach)
        || (horizon > cap
            && segment_meets(
                (p.0 + v.0 * cap, p.1 + v.1 * cap),
                (v.0 - w.0, v.1 - w.1),
                horizon - cap,
                reach,
            ))
}

#[cfg(test)]
fn obb_at(s: &Sample, dt: f64) -> Obb {
    Obb::new(s.x + s.vx * dt, s.y + s.vy * dt, s.yaw, s.length, s.width)
}

impl TtcRule {
    /// Time until the extrapolated boxes first overlap, within the horizon.
    pub fn ttc(&self, ego: &Sample, other: &Sample) -> f64 {
        let n = (self.ttc_s / self.step_s).ceil() as usize;
        let horizon = n as f64 * self.step_s;
        // The across-heading unit vector and the other's relative speed along it, when the
        // lateral motion stops before the horizon.
        let (nx, ny, vl, cap) = match self.lateral_s {
            Some(l) if l < horizon && same_direction(ego, other) => {
                let (sin, cos) = ego.yaw.sin_cos();
                let (nx, ny) = (-sin, cos);
                let vl = (other.vx - ego.vx) * nx + (other.vy - ego.vy) * ny;
                (nx, ny, vl, l.max(0.0))
            }
            _ => (0.0, 0.0, 0.0, horizon),
        };
        let (em, om) = (
            Extrapolation::of(ego, self.accel),
            Extrapolation::of(other, self.accel),
        );
        // The largest departure from constant velocity within the horizon (both vehicles; 0 at
        // constant velocity).
        let slack = 0.5 * (em.accel.abs() + om.accel.abs()) * horizon * horizon;
        if !circles_meet(ego, other, cap, horizon, (nx * vl, ny * vl), slack) {
            return f64::INFINITY;
        }
        (0..=n)
            .map(|k| k as f64 * self.step_s)
            .find(|&dt| {
                let back = (dt - cap).max(0.0) * vl;
                let (odx, ody) = om.at(dt);
                let (edx, edy) = em.at(dt);
                let o = Obb::new(
                    other.x + odx - nx * back,
                    other.y + ody - ny * back,
                    other.yaw,
                    other.length,
                    other.width,
                );
                let e = Obb::new(ego.x + edx, ego.y + edy, ego.yaw, ego.length, ego.width);
                e.overlaps(&o)
            })
            .unwrap_or(f64::INFINITY)
    }
}

impl WindowScorer for TtcRule {
    fn name(&self) -> String {
        let accel = if self.accel { ",accel" } else { "" };
        match self.lateral_s {
            Some(l) => format!("ttc<{:.1}s,lat{l}s{accel}", self.ttc_s),
            None => format!("ttc<{:.1}s{accel}", self.ttc_s),
        }
    }
    fn timing(&self) -> WindowTiming {
        WindowTiming {
            lead_s: self.ttc_s,
            window_s: 0.0,
            step_s: self.scan_step_s,
        }
    }
    fn n_features(&self) -> usize {
        1
    }
    fn features(
        &self,
        _road: &RoadFrame,
        _traffic: &Traffic,
        ego: &ActorTrack,
        other: &ActorTrack,
        t_end: f64,
        out: &mut [f64],
    ) -> bool {
        match (ego.at(t_end), other.at(t_end), out.first_mut()) {
            (Some(e), Some(o), Some(slot)) => {
                *slot = self.ttc(&e, &o);
                true
            }
            _ => false,
        }
    }
    fn score_batch(&self, rows: &[f64], out: &mut Vec<f64>) {
        out.clear();
        out.extend(
            rows.iter()
                .map(|&ttc| if ttc <= self.ttc_s { 1.0 } else { 0.0 }),
        );
    }
    fn threshold(&self) -> f64 {
        0.5
    }
    fn source(&self) -> Source {
        Source::TTC
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The TTC rule's box checks at every step, without the circle prefilter: the other's
    /// position is its constant-velocity one less the relative lateral motion after `lateral_s`.
    fn ttc_by_boxes(rule: &TtcRule, ego: &Sample, other: &Sample) -> f64 {
        let n = (rule.ttc_s / rule.step_s).ceil() as usize;
        let (nx, ny) = (-ego.yaw.sin(), ego.yaw.cos());
        let vl = (other.vx - ego.vx) * nx + (other.vy - ego.vy) * ny;
        (0..=n)
            .map(|k| k as f64 * rule.step_s)
            .find(|&dt| {
                let back = rule.lateral_s.map_or(0.0, |l| (dt - l).max(0.0) * vl);
                let (odx, ody) = Extrapolation::of(other, rule.accel).at(dt);
                let (edx, edy) = Extrapolation::of(ego, rule.accel).at(dt);
                let mut o = *other;
                o.x = other.x + odx - nx * back;
                o.y = other.y + ody - ny * back;
                let mut e = *ego;
                e.x = ego.x + edx;
                e.y = ego.y + edy;
                obb_at(&e, 0.0).overlaps(&obb_at(&o, 0.0))
            })
            .unwrap_or(f64::INFINITY)
    }

    fn sample(x: f64, y: f64, yaw: f64, vx: f64, vy: f64, length: f64, width: f64) -> Sample {
        Sample {
            t: 0.0,
            actor_id: 0,
            role: mlcp_frame::Role::Other,
            x,
            y,
            yaw,
            vx,
            vy,
            ax: 0.0,
            ay: 0.0,
            length,
            width,
        }
    }

    proptest! {
        /// The circle prefilter never changes the time to collision.
        #[test]
        fn the_circle_prefilter_keeps_every_time_to_collision(
            x in -60.0..60.0f64, y in -8.0..8.0f64, yaw in -0.5..0.5f64,
            vx in -15.0..15.0f64, vy in -3.0..3.0f64,
            l in 3.5..18.0f64, w in 1.5..2.6f64, ttc_s in 0.5..6.0f64,
            ego_yaw in -0.3..0.3f64, lateral in proptest::option::of(0.0..3.0f64),
            accel in proptest::bool::ANY, ego_a in -9.0..4.0f64, other_a in -9.0..4.0f64,
            ego_v in 0.0..35.0f64,
        ) {
            let rule = TtcRule { ttc_s, lateral_s: lateral, accel, ..TtcRule::default() };
            let mut ego = sample(0.0, 0.0, ego_yaw, ego_v, 0.0, 4.6, 1.9);
            ego.ax = ego_a;
            let mut other = sample(x, y, yaw, ego_v + vx, vy, l, w);
            other.ax = other_a * (ego_v + vx).signum();
            prop_assert_eq!(rule.ttc(&ego, &other), ttc_by_boxes(&rule, &ego, &other));
        }
    }

    #[test]
    fn a_car_closing_head_on_and_one_far_beside_are_timed_as_before() {
        let rule = TtcRule::default();
        let ego = sample(0.0, 0.0, 0.0, 25.0, 0.0, 4.6, 1.9);
        let ahead = sample(30.0, 0.0, 0.0, 15.0, 0.0, 4.6, 1.9);
        // 25.4 m of bumper gap closing at 10 m/s: at the horizon's edge, as the box checks say.
        let t = rule.ttc(&ego, &ahead);
        assert_eq!(t, ttc_by_boxes(&rule, &ego, &ahead));
        // 15.4 m: the first overlapping check is at 1.55 s.
        let near = sample(20.0, 0.0, 0.0, 15.0, 0.0, 4.6, 1.9);
        let t = rule.ttc(&ego, &near);
        assert!((1.5..1.6).contains(&t), "{t}");
        let beside = sample(0.0, 7.0, 0.0, 25.0, 0.0, 4.6, 1.9);
        assert_eq!(rule.ttc(&ego, &beside), f64::INFINITY);
    }

    /// A car alongside drifting towards the ego at 1 m/s from a 2.2 m side gap touches it in
    /// 2.2 s at constant velocity; with the lateral motion extrapolated for 1.5 s it closes only
    /// 1.5 m and does not. A cut-in at 2.5 m/s still touches within the cap.
    #[test]
    fn a_lateral_cap_ignores_slow_drift_but_not_a_cut_in() {
        let full = TtcRule::default();
        let capped = TtcRule {
            lateral_s: Some(1.5),
            ..TtcRule::default()
        };
        let ego = sample(0.0, 0.0, 0.0, 25.0, 0.0, 4.6, 1.9);
        let drift = sample(0.0, 4.1, 0.0, 25.0, -1.0, 4.6, 1.9);
        assert!((2.15..=2.25).contains(&full.ttc(&ego, &drift)));
        assert_eq!(capped.ttc(&ego, &drift), f64::INFINITY);
        let cut_in = sample(3.0, 4.1, 0.0, 25.0, -2.5, 4.6, 1.9);
        let t = capped.ttc(&ego, &cut_in);
        assert!(t < 1.0 && t == full.ttc(&ego, &cut_in), "{t}");
        assert_eq!(capped.name(), "ttc<2.5s,lat1.5s");
        assert_eq!(full.name(), "ttc<2.5s");
    }

    /// `accel`: a leader braking hard 12 m ahead at the ego's speed is no threat at constant
    /// velocity but is at its deceleration: the gap closes by ½·7·t² (≈ 12 m at t ≈ 1.85 s);
    /// a vehicle that brakes to a stop stays there (it never backs into the ego behind it); and
    /// without accelerations the rule is the constant-velocity one.
    #[test]
    fn accelerations_are_extrapolated_and_a_braking_vehicle_stops() {
        let cv = TtcRule::default();
        let acc = TtcRule {
            accel: true,
            ..TtcRule::default()
        };
        let ego = sample(0.0, 0.0, 0.0, 20.0, 0.0, 4.6, 1.9);
        let mut leader = sample(16.6, 0.0, 0.0, 20.0, 0.0, 4.6, 1.9);
        leader.ax = -7.0;
        assert_eq!(cv.ttc(&ego, &leader), f64::INFINITY);
        let t = acc.ttc(&ego, &leader);
        // Bumper gap 12 m = ½ · 7 · t² at t = 1.852 s, checked every 0.05 s.
        assert!((1.85..=1.91).contains(&t), "{t}");
        assert_eq!(acc.name(), "ttc<2.5s,accel");
        // A car 6 m ahead of a stopped ego, driving away at 2 m/s and braking at 8 m/s², stops
        // after 0.25 m and never reverses into the ego.
        let stopped_ego = sample(0.0, 0.0, 0.0, 0.0, 0.0, 4.6, 1.9);
        let mut slowing = sample(6.0, 0.0, 0.0, 2.0, 0.0, 4.6, 1.9);
        slowing.ax = -8.0;
        assert_eq!(acc.ttc(&stopped_ego, &slowing), f64::INFINITY);
        assert_eq!(travelled(2.0, -8.0, 10.0), 0.25);
        assert_eq!(travelled(2.0, 1.0, 2.0), 6.0);
        // No acceleration: the two extrapolations agree.
        let cut_in = sample(3.0, 4.1, 0.0, 25.0, -2.5, 4.6, 1.9);
        let ego = sample(0.0, 0.0, 0.0, 25.0, 0.0, 4.6, 1.9);
        assert_eq!(acc.ttc(&ego, &cut_in), cv.ttc(&ego, &cut_in));
    }
}
