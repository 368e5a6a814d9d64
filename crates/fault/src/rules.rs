//! The fault rules: find when the danger began (RSS's blame time), then apply the cut-in rule
//! (lateral distance became unsafe last) or the rear-end rule (longitudinal distance became
//! unsafe last, or the follower kept an unsafe distance throughout), with evidence.

use super::road::{PairState, PairView};
use super::FaultConfig;
use mlcp_features::road::RoadFrame;
use mlcp_frame::ActorTrack;
use serde::Serialize;
use serde_json::{json, Map, Value};

/// Who is at fault, from the ego's point of view.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Party {
    Ego,
    Other,
    Unclear,
}

impl Party {
    pub fn as_str(self) -> &'static str {
        match self {
            Party::Ego => "ego",
            Party::Other => "other",
            Party::Unclear => "unclear",
        }
    }
}

/// The rule that decided.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Rule {
    /// A vehicle moved laterally into the other's path while the longitudinal distance was
    /// already unsafe.
    CutIn,
    /// The follower kept less than the safe distance and did not brake at `a_min_brake`.
    RearEnd,
    /// The front vehicle braked harder than `a_max_brake`.
    FrontHardBrake,
    /// No rule applies; the evidence says why.
    Unclear,
}

impl Rule {
    pub fn as_str(self) -> &'static str {
        match self {
            Rule::CutIn => "cut_in",
            Rule::RearEnd => "rear_end",
            Rule::FrontHardBrake => "front_hard_brake",
            Rule::Unclear => "unclear",
        }
    }
}

/// The outcome of the rules for one event.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FaultVerdict {
    pub at_fault: Party,
    pub at_fault_id: Option<u64>,
    pub rule: Rule,
    /// Compact JSON: the blame time, lane change, gaps, RSS distances, braking, or the reason.
    pub evidence: String,
}

fn r2(x: f64) -> f64 {
    (x * 100.0).round() / 100.0
}

struct Judge<'a, 'c> {
    view: PairView<'a, 'c>,
    cfg: &'c FaultConfig,
    ego_id: u64,
    evidence: Map<String, Value>,
}

impl Judge<'_, '_> {
    fn note(&mut self, key: &str, v: impl Into<Value>) {
        self.evidence.insert(key.to_string(), v.into());
    }

    fn verdict(mut self, rule: Rule, id: Option<u64>, reason: Option<String>) -> FaultVerdict {
        if let Some(r) = reason {
            self.note("reason", r);
        }
        let at_fault = match id {
            Some(i) if i == self.ego_id => Party::Ego,
            Some(_) => Party::Other,
            None => Party::Unclear,
        };
        FaultVerdict {
            at_fault,
            at_fault_id: id,
            rule,
            evidence: Value::Object(self.evidence).to_string(),
        }
    }

    fn unclear(self, reason: String) -> FaultVerdict {
        self.verdict(Rule::Unclear, None, Some(reason))
    }

    fn record_state(&mut self, prefix: &str, s: &PairState) {
        self.note(&format!("{prefix}_gap_long_m"), r2(s.gap_long));
        self.note(&format!("{prefix}_d_min_long_m"), r2(s.d_min_long));
        self.note(&format!("{prefix}_gap_lat_m"), r2(s.gap_lat));
        self.note(&format!("{prefix}_d_min_lat_m"), r2(s.d_min_lat));
    }
}

/// Applies the rules to an event at `t_event` (a collision's first contact, or the end of an
/// alert's dangerous stretch) between the ego and another vehicle, in `road` (the road frame
/// of the ego's path).
pub fn attribute(
    road: &RoadFrame,
    ego: &ActorTrack,
    other: &ActorTrack,
    t_event: f64,
    cfg: &FaultConfig,
) -> FaultVerdict {
    let view = PairView::new(*ego, *other, road, cfg);
    let mut j = Judge {
        view,
        cfg,
        ego_id: ego.actor_id,
        evidence: Map::new(),
    };
    j.note("t_event", r2(t_event));
    let Some((lo, hi)) = view.overlap() else {
        return j.unclear("the two tracks never overlap in time".into());
    };
    let t_hi = t_event.min(hi);
    let t_lo = (t_event - cfg.lookback_s).max(lo);
    let Some(at_event) = view.state(t_hi).filter(|_| t_hi >= t_lo) else {
        return j.unclear("the event lies outside the tracks".into());
    };
    j.record_state("event", &at_event);
    if !at_event.dangerous() {
        return j.unclear("distances RSS-safe at the event".into());
    }
    // Walk back to the start of the dangerous stretch that contains the event.
    let mut t_b = t_hi;
    let mut before: Option<PairState> = None;
    let mut k = 1usize;
    loop {
        let t = t_hi - k as f64 * cfg.step_s;
        if t < t_lo {
            break;
        }
        match view.state(t) {
            Some(s) if s.dangerous() => t_b = t,
            Some(s) => {
                before = Some(s);
                break;
            }
            None => break,
        }
        k += 1;
    }
    j.note("blame_t", r2(t_b));
    let Some(at_b) = view.state(t_b) else {
        return j.unclear("no state at the blame time".into());
    };
    j.record_state("blame", &at_b);
    match before {
        Some(b) if !b.lat_unsafe() => cut_in(j, t_b, t_hi),
        Some(_) => rear_end(j, t_b, t_hi),
        None if at_b.gap_lat <= 0.0 => {
            j.note("dangerous_since_lookback_start", true);
            rear_end(j, t_b, t_hi)
        }
        None => j.unclear(format!(
            "dangerous throughout the {:.1} s look-back without the vehicles sharing a lane",
            cfg.lookback_s
        )),
    }
}

/// Mean lateral approach speed of each vehicle over `[t0, t1]`, and the peak.
fn approach_speeds(view: &PairView, t0: f64, t1: f64, step: f64) -> ([f64; 2], [f64; 2]) {
    let (mut sum, mut peak, mut n) = ([0.0; 2], [f64::NEG_INFINITY; 2], 0usize);
    let mut t = t0;
    while t <= t1 + 1e-9 {
        if let Some(s) = view.state(t) {
            sum[0] += s.u_a;
            sum[1] += s.u_b;
            peak[0] = peak[0].max(s.u_a);
            peak[1] = peak[1].max(s.u_b);
            n += 1;
        }
        t += step;
    }
    let n = n.max(1) as f64;
    ([sum[0] / n, sum[1] / n], peak)
}

/// When the mover's lateral approach speed first exceeded the lane-change speed, walking back
/// from `t_b` (the lane-change start).
fn lane_change_start(view: &PairView, mover: usize, t_b: f64, cfg: &FaultConfig) -> f64 {
    let mut start = t_b;
    let mut t = t_b;
    while t >= t_b - cfg.lookback_s {
        match view.state(t) {
            Some(s) if [s.u_a, s.u_b][mover] > 0.5 * cfg.lane_change_speed_mps => start = t,
            _ => break,
        }
        t -= cfg.step_s;
    }
    start
}

fn cut_in(mut j: Judge, t_b: f64, t_hi: f64) -> FaultVerdict {
    let cfg = j.cfg;
    let view = j.view;
    let t0 = t_b - cfg.response_time_s;
    let t1 = (t_b + cfg.response_time_s).min(t_hi);
    let (mean, peak) = approach_speeds(&view, t0, t1, cfg.step_s);
    let ids = [view.a.actor_id, view.b.actor_id];
    j.note("became_unsafe", "lateral");
    j.note(
        "lat_speed_towards_mps",
        json!({ ids[0].to_string(): r2(mean[0]), ids[1].to_string(): r2(mean[1]) }),
    );
    let movers: Vec<usize> = (0..2)
        .filter(|&i| mean[i] > cfg.lane_change_speed_mps)
        .collect();
    match movers.as_slice() {
        [m] => {
            let m = *m;
            j.note("lane_changer", ids[m]);
            j.note("lane_change_start_t", r2(lane_change_start(&view, m, t_b, cfg)));
            j.note("peak_lat_speed_mps", r2(peak[m]));
            j.verdict(Rule::CutIn, Some(ids[m]), None)
        }
        [] => j.unclear(format!(
            "lateral distance became unsafe without a lane change (approach speeds {:.2} and {:.2} m/s, threshold {:.2})",
            mean[0], mean[1], cfg.lane_change_speed_mps
        )),
        _ => j.unclear(format!(
            "both vehicles moved laterally towards each other ({:.2} and {:.2} m/s)",
            mean[0], mean[1]
        )),
    }
}

/// Mean deceleration (m/s², positive = slowing) of vehicle `id` along the road over `[t0, t1]`.
fn mean_decel(view: &PairView, id: u64, t0: f64, t1: f64) -> Option<f64> {
    let v = |t: f64| {
        view.state(t)
            .map(|s| if s.a.id == id { s.a.v_s } else { s.b.v_s })
    };
    if t1 - t0 < 1e-6 {
        return None;
    }
    Some((v(t0)? - v(t1)?) / (t1 - t0))
}

/// The hardest braking (m/s²) of vehicle `id` over any `window`-long stretch of `[t0, t1]`.
fn peak_decel(view: &PairView, id: u64, t0: f64, t1: f64, window: f64, step: f64) -> f64 {
    let mut best: f64 = 0.0;
    let mut t = t0;
    while t + window <= t1 + 1e-9 {
        if let Some(d) = mean_decel(view, id, t, t + window) {
            best = best.max(d);
        }
        t += step;
    }
    best
}

fn rear_end(mut j: Judge, t_b: f64, t_hi: f64) -> FaultVerdict {
    let cfg = j.cfg;
    let view = j.view;
    let Some(at_b) = view.state(t_b) else {
        return j.unclear("no state at the blame time".into());
    };
    let (rear, front) = at_b.rear_front();
    let (rear_id, front_id, rear_v) = (rear.id, front.id, rear.v_s);
    j.note("became_unsafe", "longitudinal");
    j.note("rear_id", rear_id);
    j.note("front_id", front_id);
    let front_decel = peak_decel(&view, front_id, t_b, t_hi, cfg.response_time_s, cfg.step_s);
    j.note("front_decel_mps2", r2(front_decel));
    let front_hard = front_decel > cfg.a_max_brake;
    let t_resp = t_b + cfg.response_time_s;
    if t_hi - t_resp < cfg.step_s {
        j.note("time_to_respond_s", r2(t_hi - t_b));
        if front_hard {
            return j.verdict(Rule::FrontHardBrake, Some(front_id), None);
        }
        return j.unclear(format!(
            "the danger arose {:.2} s before the event, less than the response time {:.2} s",
            t_hi - t_b,
            cfg.response_time_s
        ));
    }
    let rear_decel = mean_decel(&view, rear_id, t_resp, t_hi).unwrap_or(0.0);
    let rear_v_end = view
        .state(t_hi)
        .map(|s| if s.a.id == rear_id { s.a.v_s } else { s.b.v_s })
        .unwrap_or(rear_v);
    j.note("rear_decel_mps2", r2(rear_decel));
    j.note("rear_speed_mps", r2(rear_v));
    let proper = rear_decel >= cfg.brake_tolerance * cfg.a_min_brake || rear_v_end < 0.5;
    if !proper {
        return j.verdict(Rule::RearEnd, Some(rear_id), None);
    }
    if front_hard {
        return j.verdict(Rule::FrontHardBrake, Some(front_id), None);
    }
    j.unclear(format!(
        "the follower braked properly ({rear_decel:.2} m/s²) and the front vehicle within a_max_brake"
    ))
}

/// Applies the rules to an alert: the event is the end of the first RSS-dangerous stretch in
/// `[t_from, t_to]`; when there is none, the verdict is unclear.
pub fn attribute_span(
    road: &RoadFrame,
    ego: &ActorTrack,
    other: &ActorTrack,
    t_from: f64,
    t_to: f64,
    cfg: &FaultConfig,
) -> FaultVerdict {
    let view = PairView::new(*ego, *other, road, cfg);
    let mut t = t_from;
    let mut found: Option<f64> = None;
    while t <= t_to + 1e-9 {
        match view.state(t) {
            Some(s) if s.dangerous() => found = Some(t),
            _ if found.is_some() => break,
            _ => {}
        }
        t += cfg.step_s;
    }
    match found {
        Some(t_event) => attribute(road, ego, other, t_event, cfg),
        None => {
            let evidence = json!({
                "reason": format!("distances RSS-safe throughout {:.2}..{:.2} s", t_from, t_to)
            })
            .to_string();
            FaultVerdict {
                at_fault: Party::Unclear,
                at_fault_id: None,
                rule: Rule::Unclear,
                evidence,
            }
        }
    }
}
