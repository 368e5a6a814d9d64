//! The timeline around the ego: per model step, each nearby actor's position, lane, gaps,
//! relative speeds, time-to-collision, RSS safe distances ([`mlcp_fault`]'s road view) and the
//! MLCP score of the window ending there; lane changes and hard braking on a finer grid.

use super::report::{ActorRow, ActorTimeline, EgoRow, EgoTimeline, HardBrake, LaneChange};
use mlcp_fault::{FaultConfig, LaneWidth, PairView};
use mlcp_features::Traffic;
use mlcp_frame::geom::Obb;
use mlcp_frame::{ActorTrack, Sample};
use mlcp_scan::{in_proximity, ScanSettings, TtcRule, WindowScorer};

/// Deceleration (m/s²) at or above which braking counts as hard (≈ 0.3 g, the usual threshold
/// in naturalistic-driving studies).
pub const HARD_BRAKE_MPS2: f64 = 3.0;
/// Horizon of the time-to-collision (s).
pub const TTC_HORIZON_S: f64 = 10.0;
/// Step of the lane-change and braking detection (s).
const FINE_STEP_S: f64 = 0.05;

/// True when `t` lies between two steps of the model's grid k·`step` (an alert start that
/// `scan` refined, [`ScanSettings::start_substeps`]).
pub fn off_grid(t: f64, step: f64) -> bool {
    ((t / step) - (t / step).round()).abs() > 1e-6
}

/// What the timeline needs besides the tracks.
pub struct TimelineCtx<'a> {
    pub scorer: &'a dyn WindowScorer,
    pub threshold: f64,
    pub scan: &'a ScanSettings,
    pub fault: &'a FaultConfig,
    /// Timeline steps: the model's grid k·R within the window, and alert starts between them.
    pub times: Vec<f64>,
}

/// The ego's road frame ([`mlcp_features::road::RoadFrame`], from its whole track) and the lateral
/// reference (the ego's offset across the road at the window start): lanes are counted from there.
#[derive(Clone, Debug)]
pub struct RoadFrame {
    pub road: mlcp_features::road::RoadFrame,
    /// The road's direction at the ego at the window start (the counterfactuals' straight axis).
    pub ux: f64,
    pub uy: f64,
    pub d_ref: f64,
    pub lane_width: f64,
}

impl RoadFrame {
    /// The road frame of the ego's path with `lane_width` (for `Auto`, estimated from
    /// `others`: [`mlcp_features::road::RoadFrame::choose_lane_width`]); lanes counted from the ego at
    /// `t0`.
    pub fn for_ego(
        ego: &ActorTrack,
        t0: f64,
        lane_width: LaneWidth,
        others: &[ActorTrack],
    ) -> Self {
        let mut road = mlcp_features::road::RoadFrame::from_track(ego, lane_width.or_default());
        road.choose_lane_width(lane_width.or_default(), lane_width.is_auto(), others);
        let lane_width = road.lane_width;
        let s = ego.at(t0.max(ego.t[0])).unwrap_or_else(|| ego.sample(0));
        let f = road.project(s.x, s.y, road.seg_at_time(s.t));
        RoadFrame {
            road,
            ux: f.tx,
            uy: f.ty,
            d_ref: f.d,
            lane_width,
        }
    }
    fn at(&self, x: f64, y: f64) -> mlcp_features::road::Frenet {
        // The nearest vertex by arc length from the start would do; a time hint is unknown here.
        self.road.project(x, y, 0)
    }
    pub fn s(&self, x: f64, y: f64) -> f64 {
        self.at(x, y).s
    }
    pub fn d(&self, x: f64, y: f64) -> f64 {
        self.at(x, y).d
    }
    /// (s, d − d_ref): along the road, and across it from the ego's lane at the window start.
    pub fn sd(&self, x: f64, y: f64) -> (f64, f64) {
        let f = self.at(x, y);
        (f.s, f.d - self.d_ref)
    }
    pub fn lane(&self, x: f64, y: f64) -> i64 {
        ((self.d(x, y) - self.d_ref) / self.lane_width).round() as i64
    }
    /// Speed along the road and across it, and acceleration along it.
    fn kin(&self, s: &Sample) -> (f64, f64, f64) {
        let p = self.road.pose(s, self.road.seg_at_time(s.t));
        (p.v_s, p.v_d, p.a_s)
    }
}

/// The ego's rows, lane changes and hard braking.
pub fn ego_timeline(ego: &ActorTrack, road: &RoadFrame, ctx: &TimelineCtx) -> EgoTimeline {
    let rows = ctx
        .times
        .iter()
        .filter_map(|&t| {
            let s = ego.at(t)?;
            let (vs, _, a) = road.kin(&s);
            let (s_m, d_m) = road.sd(s.x, s.y);
            Some(EgoRow {
                t,
                x: s.x,
                y: s.y,
                s_m,
                d_m,
                speed_mps: s.vx.hypot(s.vy).copysign(vs),
                accel_mps2: a,
                lane: road.lane(s.x, s.y),
            })
        })
        .collect();
    let (t0, t1) = span(ctx);
    EgoTimeline {
        actor_id: ego.actor_id,
        length_m: ego.length[0],
        width_m: ego.width[0],
        rows,
        lane_changes: lane_changes(ego, road, t0, t1, ctx.fault),
        hard_brakes: hard_brakes(ego, road, t0, t1),
    }
}

fn span(ctx: &TimelineCtx) -> (f64, f64) {
    (
        ctx.times.first().copied().unwrap_or(0.0),
        ctx.times.last().copied().unwrap_or(0.0),
    )
}

/// True when `other` meets the proximity precondition at some timeline step.
pub fn is_nearby(
    ego: &ActorTrack,
    other: &ActorTrack,
    road: &RoadFrame,
    ctx: &TimelineCtx,
) -> bool {
    ctx.times.iter().any(|&t| match (ego.at(t), other.at(t)) {
        (Some(e), Some(o)) => in_proximity(&road.road, &e, &o, &ctx.scan.proximity),
        _ => false,
    })
}

/// One actor's timeline relative to the ego. `contact`: the pair's first contact (windows are
/// scored up to it, as in the scanner).
pub fn actor_timeline(
    ego: &ActorTrack,
    other: &ActorTrack,
    contact: Option<f64>,
    road: &RoadFrame,
    traffic: &Traffic,
    ctx: &TimelineCtx,
) -> ActorTimeline {
    let view = PairView::new(*ego, *other, &road.road, ctx.fault);
    let ttc = TtcRule {
        ttc_s: TTC_HORIZON_S,
        ..TtcRule::default()
    };
    let nf = ctx.scorer.n_features();
    let mut feats: Vec<f64> = Vec::new();
    let mut scored: Vec<usize> = Vec::new();
    let mut rows: Vec<ActorRow> = Vec::new();
    for &t in &ctx.times {
        let (Some(e), Some(o), Some(ps)) = (ego.at(t), other.at(t), view.state(t)) else {
            continue;
        };
        let near = in_proximity(&road.road, &e, &o, &ctx.scan.proximity);
        if near && contact.is_none_or(|tc| t <= tc + 1e-9) {
            let start = feats.len();
            feats.resize(start + nf, 0.0);
            if ctx
                .scorer
                .features(&road.road, traffic, ego, other, t, &mut feats[start..])
            {
                scored.push(rows.len());
            } else {
                feats.truncate(start);
            }
        }
        let (evs, evd, _) = road.kin(&e);
        let (ovs, ovd, _) = road.kin(&o);
        let box_gap = Obb::new(e.x, e.y, e.yaw, e.length, e.width)
            .distance(&Obb::new(o.x, o.y, o.yaw, o.length, o.width));
        let ttc_s = ttc.ttc(&e, &o);
        let (s_m, d_m) = road.sd(o.x, o.y);
        rows.push(ActorRow {
            t,
            x: o.x,
            y: o.y,
            s_m,
            d_m,
            lane: road.lane(o.x, o.y),
            ds_m: road.s(o.x, o.y) - road.s(e.x, e.y),
            dd_m: road.d(o.x, o.y) - road.d(e.x, e.y),
            gap_long_m: ps.gap_long,
            gap_lat_m: ps.gap_lat,
            gap_m: box_gap,
            rel_v_long_mps: ovs - evs,
            rel_v_lat_mps: ovd - evd,
            ttc_s: ttc_s.is_finite().then_some(ttc_s),
            d_min_long_m: ps.d_min_long,
            d_min_lat_m: ps.d_min_lat,
            long_safe: !ps.long_unsafe(),
            lat_safe: !ps.lat_unsafe(),
            dangerous: ps.dangerous(),
            in_proximity: near,
            score: None,
            alert: false,
        });
    }
    let mut scores = Vec::new();
    if !scored.is_empty() {
        ctx.scorer.score_batch(&feats, &mut scores);
    }
    for (&i, &s) in scored.iter().zip(&scores) {
        rows[i].score = Some(s);
        rows[i].alert = s >= ctx.threshold;
    }
    summarise(other, rows, road, ctx)
}

fn summarise(
    other: &ActorTrack,
    rows: Vec<ActorRow>,
    road: &RoadFrame,
    ctx: &TimelineCtx,
) -> ActorTimeline {
    let (t0, t1) = span(ctx);
    let min_gap = rows
        .iter()
        .min_by(|a, b| a.gap_m.total_cmp(&b.gap_m))
        .map(|r| (r.gap_m, r.t));
    let min_ttc = rows.iter().filter_map(|r| r.ttc_s).min_by(f64::total_cmp);
    let peak = rows.iter().filter_map(|r| r.score).max_by(f64::total_cmp);
    ActorTimeline {
        actor_id: other.actor_id,
        length_m: other.length[0],
        width_m: other.width[0],
        lane_changes: lane_changes(other, road, t0, t1, ctx.fault),
        hard_brakes: hard_brakes(other, road, t0, t1),
        rows,
        min_gap_m: min_gap.map(|g| g.0),
        min_gap_t: min_gap.map(|g| g.1),
        min_ttc_s: min_ttc,
        peak_score: peak,
    }
}

/// Fine-grid samples of `tr` over `[t0, t1]`.
fn fine(tr: &ActorTrack, t0: f64, t1: f64) -> Vec<Sample> {
    let n = ((t1 - t0) / FINE_STEP_S).floor().max(0.0) as usize;
    (0..=n)
        .filter_map(|k| tr.at(t0 + k as f64 * FINE_STEP_S))
        .collect()
}

/// Crossings of a lane line over `[t0, t1]`, with the start and end of the lateral motion
/// (lateral speed above half the fault rules' lane-change speed, as in the cut-in rule).
pub fn lane_changes(
    tr: &ActorTrack,
    road: &RoadFrame,
    t0: f64,
    t1: f64,
    cfg: &FaultConfig,
) -> Vec<LaneChange> {
    // Look a little before the window so that a lane change in progress has its start.
    let s = fine(tr, t0 - 3.0, t1);
    let lanes: Vec<i64> = s.iter().map(|p| road.lane(p.x, p.y)).collect();
    let lat: Vec<f64> = s.iter().map(|p| road.kin(p).1).collect();
    let moving = |i: usize| lat[i].abs() > 0.5 * cfg.lane_change_speed_mps;
    let mut out = Vec::new();
    for i in 1..s.len() {
        if lanes[i] == lanes[i - 1] || s[i].t < t0 {
            continue;
        }
        let (mut a, mut b) = (i, i);
        while a > 0 && moving(a - 1) {
            a -= 1;
        }
        while b + 1 < s.len() && moving(b + 1) {
            b += 1;
        }
        let peak = lat[a..=b].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        out.push(LaneChange {
            actor_id: tr.actor_id,
            from_lane: lanes[i - 1],
            to_lane: lanes[i],
            start_t: s[a].t,
            cross_t: s[i].t,
            end_t: s[b].t,
            peak_lat_speed_mps: peak,
        });
    }
    out
}

/// Stretches over `[t0, t1]` where the deceleration along the road is at least
/// [`HARD_BRAKE_MPS2`].
pub fn hard_brakes(tr: &ActorTrack, road: &RoadFrame, t0: f64, t1: f64) -> Vec<HardBrake> {
    let mut out: Vec<HardBrake> = Vec::new();
    let mut open: Option<HardBrake> = None;
    for p in fine(tr, t0, t1) {
        let decel = -road.kin(&p).2;
        match (&mut open, decel >= HARD_BRAKE_MPS2) {
            (Some(b), true) => {
                b.end_t = p.t;
                b.peak_decel_mps2 = b.peak_decel_mps2.max(decel);
            }
            (None, true) => {
                open = Some(HardBrake {
                    actor_id: tr.actor_id,
                    start_t: p.t,
                    end_t: p.t,
                    peak_decel_mps2: decel,
                })
            }
            (Some(_), false) => out.extend(open.take()),
            (None, false) => {}
        }
    }
    out.extend(open);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use mlcp_testkit::scripted::{frame, Script};

    fn ctx<'a>(
        scorer: &'a TtcRule,
        scan: &'a ScanSettings,
        fault: &'a FaultConfig,
    ) -> TimelineCtx<'a> {
        TimelineCtx {
            scorer,
            threshold: 0.5,
            scan,
            fault,
            times: (0..=20).map(|k| k as f64 * 0.2).collect(),
        }
    }

    #[test]
    fn gaps_relative_speed_and_ttc_of_a_scripted_follower() {
        // Ego at 30 m/s, leader 30 m ahead (centres) at 20 m/s: bumper gap 25.5 m at t = 0,
        // closing 10 m/s, so gap 25.5 − 10 t and TTC = gap / 10.
        let f = frame(
            &[
                Script::new(0, 0.0, 0.0, 30.0),
                Script::new(1, 30.0, 0.0, 20.0),
            ],
            0.05,
            4.0,
        );
        let (e, o) = (f.track(0).unwrap(), f.track(1).unwrap());
        let (rule, scan, fault) = (
            TtcRule::default(),
            ScanSettings::default(),
            FaultConfig::default(),
        );
        let c = ctx(&rule, &scan, &fault);
        let road = RoadFrame::for_ego(&e, 0.0, fault.lane_width_m, &[]);
        let tl = actor_timeline(&e, &o, None, &road, &Traffic::empty(), &c);
        assert_eq!(tl.rows.len(), 21);
        let r = &tl.rows[5]; // t = 1.0
        assert!((r.gap_long_m - 15.5).abs() < 1e-6, "{}", r.gap_long_m);
        assert!((r.gap_m - 15.5).abs() < 1e-6);
        assert!((r.rel_v_long_mps + 10.0).abs() < 1e-9);
        assert!((r.ttc_s.unwrap() - 1.55).abs() < 0.051, "{:?}", r.ttc_s);
        assert_eq!((r.lane, r.dd_m.abs() < 1e-9), (0, true));
        // RSS: rear 30, front 20 → d_min = 15.4375 + 31.75²/8 − 400/16 = 116.45 m: unsafe.
        assert!((r.d_min_long_m - (15.4375 + 31.75f64.powi(2) / 8.0 - 25.0)).abs() < 1e-6);
        assert!(!r.long_safe && !r.lat_safe && r.dangerous);
        // The TTC rule's score: 1 once TTC ≤ 2.5 s (from the start here).
        assert_eq!(r.score, Some(1.0));
        assert!(r.alert);
        assert!((tl.min_gap_m.unwrap() - (25.5 - 40.0f64).max(0.0)).abs() < 1e-6);
    }

    #[test]
    fn lane_change_and_hard_braking_are_found() {
        let f = frame(
            &[
                Script::new(0, 0.0, 0.0, 25.0),
                Script::new(1, 20.0, 3.5, 25.0)
                    .lane_change(1.0, 2.0, -3.5)
                    .brake(2.5, 5.0),
            ],
            0.05,
            4.0,
        );
        let (e, o) = (f.track(0).unwrap(), f.track(1).unwrap());
        let fault = FaultConfig::default();
        let road = RoadFrame::for_ego(&e, 0.0, fault.lane_width_m, &[]);
        let lc = lane_changes(&o, &road, 0.0, 4.0, &fault);
        assert_eq!(lc.len(), 1, "{lc:?}");
        assert_eq!((lc[0].from_lane, lc[0].to_lane), (1, 0));
        assert!((lc[0].cross_t - 2.0).abs() < 0.06, "{:?}", lc[0]);
        assert!(lc[0].start_t > 1.0 && lc[0].start_t < 1.3, "{:?}", lc[0]);
        assert!((lc[0].peak_lat_speed_mps - 3.5 * std::f64::consts::PI / 4.0).abs() < 0.05);
        let hb = hard_brakes(&o, &road, 0.0, 4.0);
        assert_eq!(hb.len(), 1);
        assert!((hb[0].start_t - 2.55).abs() < 0.06 && (hb[0].peak_decel_mps2 - 5.0).abs() < 1e-6);
        assert!(hard_brakes(&e, &road, 0.0, 4.0).is_empty());
    }
}
