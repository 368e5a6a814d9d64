//! The pre-crash record of a collision, modelled on the event data recorder (EDR) elements of
//! US 49 CFR Part 563 (Table I: speed, longitudinal acceleration, service brake, yaw rate; at
//! the log's own rate, not the EDR's 2 Hz): for both vehicles, every sample of the 5 s before
//! the impact, from the recorded data and from the conditioned (smoothed) data side by side. The
//! conditioned tracks are split at the recorded impact, so their last seconds contain no
//! post-impact motion. The brake pedal is not in the logs: "braking" is inferred from the
//! conditioned deceleration.

use super::timeline::RoadFrame;
use mlcp_frame::ActorTrack;

/// How far before the impact the record reaches (s; 49 CFR 563's pre-crash data).
pub const RECORD_S: f64 = 5.0;
/// A vehicle decelerating along its heading at least this hard (m/s²) counts as braking.
pub const BRAKING_DECEL_MPS2: f64 = 1.5;

pub use super::report::{PreCrashRecord, PreCrashRow, PreCrashVehicle};

/// Central difference of `v` at `i` over the samples of `t` (`None` at the ends).
fn central(t: &[f64], v: impl Fn(usize) -> f64, i: usize) -> Option<f64> {
    if i == 0 || i + 1 >= t.len() {
        return None;
    }
    let dt = t[i + 1] - t[i - 1];
    (dt > 0.0).then(|| (v(i + 1) - v(i - 1)) / dt)
}

/// The offset (m) from the nearest lane centre of a lateral position `d` (m, from a centre).
fn lane_offset(d: f64, lane_width: f64) -> f64 {
    d - lane_width * (d / lane_width).round()
}

/// One vehicle's record: its conditioned track `tr` and recorded track `raw` (the same rows),
/// samples in `[impact − RECORD_S, impact)`. The conditioned rows after the last pre-impact
/// sample (`until`, exclusive) are left out, so no differenced value reaches across the impact.
fn vehicle(
    tr: &ActorTrack,
    raw: &ActorTrack,
    impact_t: f64,
    until: f64,
    road: &RoadFrame,
) -> PreCrashVehicle {
    let speed = |t: &ActorTrack, i: usize| t.vx[i].hypot(t.vy[i]);
    let along = |t: &ActorTrack, i: usize| {
        let (s, c) = t.yaw[i].sin_cos();
        t.vx[i] * c + t.vy[i] * s
    };
    let end = tr.t.partition_point(|&t| t < until);
    let begin = tr.t.partition_point(|&t| t < impact_t - RECORD_S);
    // Differences only within the pre-impact samples.
    let pre_t = &tr.t[..end];
    let yaw_unwrapped = |t: &ActorTrack| {
        let mut out = Vec::with_capacity(end);
        let mut prev = 0.0;
        for i in 0..end {
            let y = if i == 0 {
                t.yaw[0]
            } else {
                prev + mlcp_frame::wrap_angle(t.yaw[i] - t.yaw[i - 1])
            };
            out.push(y);
            prev = y;
        }
        out
    };
    let (yaw_c, yaw_r) = (yaw_unwrapped(tr), yaw_unwrapped(raw));
    let rows: Vec<PreCrashRow> = (begin..end)
        .map(|i| {
            let (sn, cs) = tr.yaw[i].sin_cos();
            let accel = tr.ax[i] * cs + tr.ay[i] * sn;
            let (_, d) = road.sd(tr.x[i], tr.y[i]);
            let (_, rd) = road.sd(raw.x[i], raw.y[i]);
            PreCrashRow {
                t: tr.t[i],
                t_to_impact_s: tr.t[i] - impact_t,
                speed_mps: speed(tr, i),
                raw_speed_mps: speed(raw, i),
                accel_mps2: accel,
                raw_accel_mps2: central(pre_t, |j| along(raw, j), i),
                yaw_rate_radps: central(pre_t, |j| yaw_c[j], i),
                raw_yaw_rate_radps: central(pre_t, |j| yaw_r[j], i),
                lane_offset_m: lane_offset(d, road.lane_width),
                raw_lane_offset_m: lane_offset(rd, road.lane_width),
                braking: accel <= -BRAKING_DECEL_MPS2,
            }
        })
        .collect();
    let onset = rows.iter().rposition(|r| r.braking).map(|last| {
        let mut k = last;
        while k > 0 && rows[k - 1].braking {
            k -= 1;
        }
        rows[k].t
    });
    PreCrashVehicle {
        actor_id: tr.actor_id,
        braking_onset_t: onset,
        braking_at_impact: rows.last().is_some_and(|r| r.braking),
        rows,
    }
}

/// The record of the collision at `impact_t` between `ego` and `other` (conditioned tracks)
/// with their recorded tracks; `until`: the first recorded overlapping sample (the impact's
/// `t_first`), or `impact_t` without a recorded impact.
pub fn pre_crash_record(
    (ego, raw_ego): (&ActorTrack, &ActorTrack),
    (other, raw_other): (&ActorTrack, &ActorTrack),
    impact_t: f64,
    until: f64,
    road: &RoadFrame,
) -> PreCrashRecord {
    PreCrashRecord {
        impact_t,
        record_s: RECORD_S,
        vehicles: vec![
            vehicle(ego, raw_ego, impact_t, until, road),
            vehicle(other, raw_other, impact_t, until, road),
        ],
    }
}

/// The rows at the first sample of every 0.5 s before the impact, and the last row: what the
/// text and the report's tables show (`--json` and report.json have every sample).
pub fn every_half_second(rows: &[PreCrashRow]) -> Vec<&PreCrashRow> {
    let mut out = Vec::new();
    let mut next = f64::NEG_INFINITY;
    let n = rows.len();
    for (i, row) in rows.iter().enumerate() {
        if row.t_to_impact_s + 1e-6 < next && i + 1 != n {
            continue;
        }
        next = (row.t_to_impact_s / 0.5).floor() * 0.5 + 0.5;
        out.push(row);
    }
    out
}

/// `v` with `p` decimals, a value that rounds to zero as plain zero (not "-0.0").
pub(crate) fn fixed(v: f64, p: usize) -> String {
    let s = format!("{v:.p$}");
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_string()
    } else {
        s
    }
}

/// The legend of [`pre_crash_table`]'s cells.
pub const PRE_CRASH_TABLE_KEY: &str = "each cell: conditioned | recorded; accel along the heading \
    (m/s², negative braking); in lane: offset from the lane centre (m, + left); braking: \
    conditioned deceleration ≥ 1.5 m/s²";

/// The record as a table of text every 0.5 s ([`every_half_second`]), both vehicles (`ego_id`
/// named "ego"), each cell "conditioned | recorded": the column names and the rows.
pub fn pre_crash_table(rec: &PreCrashRecord, ego_id: u64) -> (Vec<String>, Vec<Vec<String>>) {
    let columns = [
        "vehicle",
        "t − impact (s)",
        "speed (m/s)",
        "accel (m/s²)",
        "yaw rate (rad/s)",
        "in lane (m)",
        "braking",
    ]
    .map(String::from)
    .to_vec();
    let f = |x: Option<f64>, p: usize| x.map_or("–".to_string(), |v| fixed(v, p));
    let mut rows = Vec::new();
    for v in &rec.vehicles {
        let who = if v.actor_id == ego_id {
            format!("ego {}", v.actor_id)
        } else {
            format!("actor {}", v.actor_id)
        };
        for r in every_half_second(&v.rows) {
            rows.push(vec![
                who.clone(),
                fixed(r.t_to_impact_s, 2),
                format!("{} | {}", fixed(r.speed_mps, 1), fixed(r.raw_speed_mps, 1)),
                format!("{} | {}", fixed(r.accel_mps2, 1), f(r.raw_accel_mps2, 1)),
                format!(
                    "{} | {}",
                    f(r.yaw_rate_radps, 2),
                    f(r.raw_yaw_rate_radps, 2)
                ),
                format!(
                    "{} | {}",
                    fixed(r.lane_offset_m, 2),
                    fixed(r.raw_lane_offset_m, 2)
                ),
                if r.braking { "yes" } else { "" }.to_string(),
            ]);
        }
    }
    (columns, rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_value_that_rounds_to_zero_prints_as_zero() {
        assert_eq!(fixed(-0.004, 2), "0.00");
        assert_eq!(fixed(-0.04, 1), "0.0");
        assert_eq!(fixed(-0.06, 1), "-0.1");
        assert_eq!(fixed(-12.5, 1), "-12.5");
        assert_eq!(fixed(0.0, 2), "0.00");
    }
    use mlcp_fault::LaneWidth;
    use mlcp_testkit::scripted::{frame, Script};

    #[test]
    fn the_record_covers_five_seconds_and_finds_the_braking_onset() {
        // Ego at 25 m/s brakes at 6 m/s² from 8.0 s; the other cruises at 10 m/s.
        let f = frame(
            &[
                Script::new(0, 0.0, 0.0, 25.0).brake(8.0, 6.0),
                Script::new(1, 300.0, 0.0, 10.0),
            ],
            0.1,
            12.0,
        );
        let (e, o) = (f.track(0).unwrap(), f.track(1).unwrap());
        let road = RoadFrame::for_ego(&e, 0.0, LaneWidth::Metres(3.5), &[o]);
        let r = pre_crash_record((&e, &e), (&o, &o), 10.0, 10.0, &road);
        let ego = &r.vehicles[0];
        assert_eq!(ego.rows.len(), 50, "{:?}", ego.rows.first());
        assert!((ego.rows[0].t_to_impact_s + 5.0).abs() < 1e-9);
        let onset = ego.braking_onset_t.expect("the ego brakes");
        assert!((onset - 8.0).abs() <= 0.3, "{onset}");
        assert!(ego.braking_at_impact);
        let last = ego.rows.last().unwrap();
        assert!((last.accel_mps2 + 6.0).abs() < 0.5, "{last:?}");
        // Differences never reach across the impact: the last row has none of its own.
        assert_eq!(last.raw_accel_mps2, None);
        let before = &ego.rows[ego.rows.len() - 2];
        assert!(
            (before.raw_accel_mps2.unwrap() + 6.0).abs() < 0.5,
            "{before:?}"
        );
        assert!(last.lane_offset_m.abs() < 0.01);
        assert_eq!(r.vehicles[1].braking_onset_t, None);
    }
}
