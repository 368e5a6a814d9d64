//! Answering one query: choose the moment, cut and scan the window, build the timeline, pick the
//! collision, alert and fault decision, and run the counterfactuals (see the module docs of
//! [`super`]).

use super::braking::{braking_counterfactual, braking_grid, BrakingInput};
use super::perturb::{PerturbScene, BASE_LEAD_S};
use super::report::*;
use super::search::perturbation_counterfactual;
use super::select::choose;
use super::timeline::{actor_timeline, ego_timeline, is_nearby, off_grid, RoadFrame, TimelineCtx};
use super::{QueryError, QuerySettings};
use mlcp_fault::{attribute_span, FaultVerdict, Party};
use mlcp_features::condition::impact::Impact;
use mlcp_features::condition::{condition_frame, Conditioned};
use mlcp_features::Traffic;
use mlcp_frame::{ActorTrack, TrajectoryFrame};
use mlcp_scan::{
    scan_conditioned, EgoChoice, Event, EventKind, ScanError, ScanSettings, WindowScorer,
};
use rayon::prelude::*;

/// How far past the window the cut reaches, for the counterfactuals (s).
const CUT_AFTER_S: f64 = 16.0;
/// The perturbation counterfactual runs this long past the recorded contact (s).
const PERTURB_HORIZON_S: f64 = 3.0;

/// The label every counterfactual carries.
pub const KINEMATIC_LABEL: &str = "kinematic estimate: the braking ego follows the bundled \
simulator's vehicle model and the changed actor its recorded motion shifted in road \
coordinates; nobody else reacts to the change, and motion after a vehicle's last usable sample \
(its recorded contact, or the end of its track) is extrapolated along the road at its last \
deceleration";

/// Answers the query about `frame` (the log named `log`) with `scorer`.
pub fn query(
    frame: &TrajectoryFrame,
    log: &str,
    scorer: &dyn WindowScorer,
    s: &QuerySettings,
) -> Result<QueryReport, QueryError> {
    s.validate()?;
    let ids = frame.actor_ids();
    let listing = || {
        ids.iter()
            .map(u64::to_string)
            .collect::<Vec<_>>()
            .join(", ")
    };
    if let Some(a) = s.actor.filter(|a| !ids.contains(a)) {
        return Err(QueryError::UnknownActor {
            flag: "--actor",
            id: a,
            available: listing(),
        });
    }
    // Conditioned once, as `scan` conditions the whole log: the selection (collisions, events)
    // and the timeline below see the same smoothed tracks as the scan's windows.
    s.scan.validate()?;
    let whole = condition_frame(frame, &s.scan.conditioning).map_err(ScanError::Condition)?;
    let chosen = choose(frame, &whole, scorer, s, &s.fault)?;
    if let Some(a) = s.actor.filter(|&a| a == chosen.ego_id) {
        return Err(QueryError::ActorIsEgo {
            id: a,
            available: listing(),
        });
    }
    let timing = scorer.timing();
    let (lo, hi) = frame.time_range();
    let t = chosen.moment.t;
    let (w0, w1) = ((t - s.before_s).max(lo), (t + s.after_s).min(hi));
    let before = s.fault.lookback_s.max(timing.window_s + BASE_LEAD_S) + timing.window_s + 1.0;
    let settings = ScanSettings {
        ego: EgoChoice::Actor(chosen.ego_id),
        ..s.scan.clone()
    };
    settings.validate()?;
    // The whole conditioned log, then cut: the timeline's scores, gaps and fault windows are
    // computed from the same smoothed tracks as the scan's windows (cutting first would smooth
    // the cut's ends differently; not conditioning would score raw tracks). The cut reaches
    // `road::CONTEXT_S` beyond the window on both sides, so the road frame built from it is the
    // whole log's there.
    let cut_frame = whole.frame.cut(
        Some(w0 - before - mlcp_features::road::CONTEXT_S),
        Some(w1 + CUT_AFTER_S.max(mlcp_features::road::CONTEXT_S)),
        None,
    )?;
    let raw = whole.raw.cut(
        Some(w0 - before - mlcp_features::road::CONTEXT_S),
        Some(w1 + CUT_AFTER_S.max(mlcp_features::road::CONTEXT_S)),
        None,
    )?;
    let cut = Conditioned {
        raw,
        n_gaps: cut_frame
            .tracks()
            .iter()
            .map(|t| t.n_gaps(whole.max_gap_s))
            .sum(),
        frame: cut_frame,
        max_gap_s: whole.max_gap_s,
        impacts: whole.impacts.clone(),
    };
    let scan = scan_conditioned(&cut, scorer, &settings, &s.fault)?;
    let raw_cut = cut.raw.clone();
    let cut = cut.frame;
    let threshold = mlcp_scan::alert_level(scorer, s.scan.threshold);
    let r = timing.step_s;
    let times = timeline_times(w0, w1, r, &scan.events);
    let ctx = TimelineCtx {
        scorer,
        threshold,
        scan: &settings,
        fault: &s.fault,
        times,
    };
    let tracks = cut.tracks();
    let ego = *tracks
        .iter()
        .find(|tr| tr.actor_id == chosen.ego_id)
        .ok_or(QueryError::NoEgo {
            available: listing(),
        })?;
    let others_all: Vec<ActorTrack> = tracks
        .iter()
        .filter(|t| t.actor_id != ego.actor_id && s.scan.classes.contains(&t.class))
        .copied()
        .collect();
    let road = RoadFrame::for_ego(&ego, w0, s.fault.lane_width_m, &others_all);
    let traffic = if scorer.uses_traffic() {
        Traffic::new(others_all.clone())
    } else {
        Traffic::empty()
    };
    let window_events: Vec<Event> = scan
        .events
        .iter()
        .filter(|e| e.end_t >= w0 - timing.lead_s && e.start_t <= w1)
        .cloned()
        .collect();
    let contact_of = |id: u64| {
        scan.events
            .iter()
            .find(|e| e.kind == EventKind::Collision && e.other_id == id)
            .map(|e| e.start_t)
    };
    let others: Vec<ActorTrack> = tracks
        .iter()
        .filter(|tr| tr.actor_id != ego.actor_id)
        .copied()
        .collect();
    let shown: Vec<&ActorTrack> = others
        .iter()
        .filter(|tr| match s.actor {
            Some(a) => tr.actor_id == a,
            None => chosen.focus == Some(tr.actor_id) || is_nearby(&ego, tr, &road, &ctx),
        })
        .collect();
    let actors: Vec<ActorTimeline> = shown
        .par_iter()
        .map(|tr| {
            let contact = contact_of(tr.actor_id);
            actor_timeline(&ego, tr, contact, &road, &traffic, &ctx)
        })
        .collect();
    let collision_ev = pick_collision(&window_events, chosen.focus, w0, w1);
    let focus = chosen
        .focus
        .or(collision_ev.map(|e| e.other_id))
        .or_else(|| most_critical(&actors));
    let alert_ev = pick_alert(&window_events, collision_ev, focus);
    let mut notes = Vec::new();
    if t - s.before_s < lo || t + s.after_s > hi {
        notes.push(format!("window clipped to the log ({lo:.2}–{hi:.2} s)"));
    }
    if s.fault.lane_width_m.is_auto() {
        notes.push(format!(
            "lane width {:.2} m ({})",
            road.lane_width,
            road.road.lane_width_source.as_str()
        ));
    }
    let fault = fault_info(collision_ev, alert_ev, focus, &ego, &others, (w0, w1), s);
    let collision = collision_ev.and_then(|e| collision_info(e, &ego, &others, &whole.impacts));
    let pre_crash = collision_ev.and_then(|e| {
        let raw_tracks = raw_cut.tracks();
        let raw_of = |id: u64| raw_tracks.iter().find(|t| t.actor_id == id).copied();
        let o = others.iter().find(|o| o.actor_id == e.other_id)?;
        let (re, ro) = (raw_of(ego.actor_id)?, raw_of(o.actor_id)?);
        if re.len() != ego.len() || ro.len() != o.len() {
            return None;
        }
        let until = whole
            .impact_of(ego.actor_id, o.actor_id)
            .filter(|i| i.spans(e.start_t))
            .map_or(e.start_t, |i| i.t_first);
        Some(super::precrash::pre_crash_record(
            (&ego, &re),
            (o, &ro),
            e.start_t,
            until,
            &road,
        ))
    });
    let counterfactuals = if s.counterfactuals {
        Some(counterfactuals(
            collision_ev.map(|e| CollisionFacts {
                event: e,
                impact_mps: collision.as_ref().map(|c| c.impact_speed_mps),
                ego_speed_mps: collision.as_ref().map(|c| c.ego_speed_mps),
                recorded_until_t: whole
                    .impact_of(ego.actor_id, e.other_id)
                    .filter(|i| i.spans(e.start_t))
                    .map_or(e.start_t, |i| i.t_before),
            }),
            &window_events,
            &ego,
            &others,
            w0,
            &road,
            s,
        ))
    } else {
        None
    };
    let mut moment = chosen.moment.clone();
    if moment.event.is_none() && moment.kind == super::report::MomentKind::Collision {
        moment.event = collision_ev.cloned();
    }
    Ok(QueryReport {
        log: log.to_string(),
        moment,
        window: Window {
            start_t: w0,
            end_t: w1,
            step_s: r,
        },
        ego_id: chosen.ego_id,
        focus_id: focus,
        scorer: scorer.name(),
        // The threshold as the user states it (the alert level adds the strict rule's margin).
        threshold: s.scan.threshold.unwrap_or_else(|| scorer.threshold()),
        lead_s: timing.lead_s,
        road: RoadAxis {
            ux: road.ux,
            uy: road.uy,
            d_ref: road.d_ref,
            lane_width_m: road.lane_width,
        },
        ego: ego_timeline(&ego, &road, &ctx),
        collision,
        pre_crash,
        alert: alert_ev.map(|e| AlertInfo {
            other_id: e.other_id,
            start_t: e.start_t,
            end_t: e.end_t,
            peak_score: e.peak_score.unwrap_or(0.0),
            peak_t: e.peak_t.unwrap_or(e.start_t),
            lead_time_s: e.lead_time_s,
            source: e.source,
        }),
        actors: order_actors(actors, focus),
        events: window_events,
        fault,
        counterfactuals,
        notes,
    })
}

fn order_actors(mut actors: Vec<ActorTimeline>, focus: Option<u64>) -> Vec<ActorTimeline> {
    actors.sort_by(|a, b| {
        (Some(b.actor_id) == focus)
            .cmp(&(Some(a.actor_id) == focus))
            .then(
                a.min_gap_m
                    .unwrap_or(f64::INFINITY)
                    .total_cmp(&b.min_gap_m.unwrap_or(f64::INFINITY)),
            )
    });
    actors
}

/// The focus pair's collision in the window, else the ego's first one there.
fn pick_collision(events: &[Event], focus: Option<u64>, w0: f64, w1: f64) -> Option<&Event> {
    let mut cols = events.iter().filter(|e| {
        e.kind == EventKind::Collision && e.start_t >= w0 - 1e-9 && e.start_t <= w1 + 1e-9
    });
    let all: Vec<&Event> = cols.by_ref().collect();
    all.iter()
        .find(|e| Some(e.other_id) == focus)
        .or_else(|| all.iter().min_by(|a, b| a.start_t.total_cmp(&b.start_t)))
        .copied()
}

/// The alert that preceded the collision; else the focus actor's first alert in the window.
fn pick_alert<'a>(
    events: &'a [Event],
    collision: Option<&Event>,
    focus: Option<u64>,
) -> Option<&'a Event> {
    let alerts = || events.iter().filter(|e| e.kind == EventKind::Alert);
    if let Some(c) = collision {
        let matched =
            alerts().find(|e| e.other_id == c.other_id && e.collision_t == Some(c.start_t));
        if matched.is_some() {
            return matched;
        }
    }
    alerts()
        .filter(|e| focus.is_none_or(|f| e.other_id == f))
        .min_by(|a, b| a.start_t.total_cmp(&b.start_t))
}

/// Without a collision or `--actor`: the actor with the highest score, then the smallest gap.
fn most_critical(actors: &[ActorTimeline]) -> Option<u64> {
    actors
        .iter()
        .max_by(|a, b| {
            a.peak_score
                .unwrap_or(-1.0)
                .total_cmp(&b.peak_score.unwrap_or(-1.0))
                .then(
                    b.min_gap_m
                        .unwrap_or(f64::INFINITY)
                        .total_cmp(&a.min_gap_m.unwrap_or(f64::INFINITY)),
                )
        })
        .map(|a| a.actor_id)
}

fn verdict_info(source: &str, other_id: u64, v: &FaultVerdict) -> FaultInfo {
    FaultInfo {
        source: source.into(),
        other_id,
        at_fault: v.at_fault.as_str().into(),
        at_fault_id: v.at_fault_id,
        rule: v.rule.as_str().into(),
        evidence: serde_json::from_str(&v.evidence)
            .unwrap_or(serde_json::Value::String(v.evidence.clone())),
    }
}

fn fault_info(
    collision: Option<&Event>,
    alert: Option<&Event>,
    focus: Option<u64>,
    ego: &ActorTrack,
    others: &[ActorTrack],
    (w0, w1): (f64, f64),
    s: &QuerySettings,
) -> Option<FaultInfo> {
    if let Some(c) = collision {
        return Some(verdict_info("collision", c.other_id, &c.fault));
    }
    if let Some(a) = alert {
        return Some(verdict_info("alert", a.other_id, &a.fault));
    }
    let other = others.iter().find(|o| Some(o.actor_id) == focus)?;
    let road = mlcp_features::road::RoadFrame::from_track(ego, s.fault.lane_width_m.or_default());
    let v = attribute_span(&road, ego, other, w0, w1, &s.fault);
    Some(verdict_info("window", other.actor_id, &v))
}

fn collision_info(
    e: &Event,
    ego: &ActorTrack,
    others: &[ActorTrack],
    impacts: &[Impact],
) -> Option<CollisionInfo> {
    let o = others.iter().find(|o| o.actor_id == e.other_id)?;
    let tc = e.start_t;
    let impact = impacts
        .iter()
        .find(|i| i.is_pair(ego.actor_id, o.actor_id) && i.spans(tc));
    let f = mlcp_scan::contact::impact_figures(ego, o, tc, impact);
    if !f.ego_speed_mps.is_finite() {
        return None;
    }
    Some(CollisionInfo {
        t: tc,
        other_id: e.other_id,
        ego_speed_mps: f.ego_speed_mps,
        other_speed_mps: f.other_speed_mps,
        ego_heading_rad: f.ego_heading_rad,
        other_heading_rad: f.other_heading_rad,
        impact_speed_mps: f.relative_speed_mps,
        closing_speed_mps: f.closing_speed_mps,
        ego_delta_v_mps: f.ego_delta_v_mps,
        other_delta_v_mps: f.other_delta_v_mps,
        recorded_impact: f.recorded_impact,
        between_samples: f.between_samples,
    })
}

/// Every actor but `target`, with its usable end: for the collision `partner`, `until` (the end
/// of its own motion: the last sample before a recorded impact, else the contact), for the
/// others their track's end.
fn usable<'a>(
    others: &[ActorTrack<'a>],
    skip: u64,
    partner: u64,
    until: f64,
) -> Vec<(ActorTrack<'a>, f64)> {
    others
        .iter()
        .filter(|o| o.actor_id != skip)
        .map(|o| {
            (
                *o,
                if o.actor_id == partner {
                    until
                } else {
                    o.time_range().1
                },
            )
        })
        .collect()
}

/// What the counterfactuals need of the collision: its event, the relative impact speed, the
/// ego's speed just before it (m/s) and the end of the driver's own motion (s).
struct CollisionFacts<'a> {
    event: &'a Event,
    impact_mps: Option<f64>,
    ego_speed_mps: Option<f64>,
    recorded_until_t: f64,
}

fn counterfactuals(
    collision: Option<CollisionFacts>,
    events: &[Event],
    ego: &ActorTrack,
    others: &[ActorTrack],
    w0: f64,
    road: &RoadFrame,
    s: &QuerySettings,
) -> Counterfactuals {
    let mut out = Counterfactuals {
        label: KINEMATIC_LABEL.into(),
        braking: None,
        braking_grid: Vec::new(),
        braking_skipped: None,
        perturbation: None,
        perturbation_skipped: None,
    };
    let Some(facts) = collision else {
        let why = "no collision in the window: nothing to avoid".to_string();
        out.braking_skipped = Some(why.clone());
        out.perturbation_skipped = Some(why);
        return out;
    };
    let c = facts.event;
    let tc = c.start_t;
    let axis = (road.ux, road.uy);
    let first_alert = events
        .iter()
        .filter(|e| e.kind == EventKind::Alert && e.start_t <= tc)
        .filter(|e| e.collision_t == Some(tc) || e.start_t >= tc - s.before_s)
        .min_by(|a, b| a.start_t.total_cmp(&b.start_t));
    match first_alert {
        Some(a) => {
            let input = BrakingInput {
                ego: *ego,
                // The other's motion is its own up to the last sample before a recorded
                // impact (after it, the crash pushes it), then carried on.
                others: usable(others, ego.actor_id, c.other_id, facts.recorded_until_t),
                alert_t: a.start_t,
                alert_other_id: a.other_id,
                collision_t: tc,
                collision_other_id: c.other_id,
                recorded_until_t: facts.recorded_until_t,
                recorded_impact_speed_mps: facts.ego_speed_mps,
                delay_s: s.brake_delay_s,
                decel_mps2: s.brake_decel_mps2,
                t0: w0.min(a.start_t),
                axis,
            };
            let mut b = braking_counterfactual(&input);
            out.braking_grid = braking_grid(&input, facts.impact_mps);
            b.ego_path_road = b
                .ego_path
                .iter()
                .map(|&[t, x, y]| {
                    let (s, d) = road.sd(x, y);
                    [t, s, d]
                })
                .collect();
            out.braking = Some(b);
        }
        None => {
            out.braking_skipped = Some(format!(
                "no alert fired in the {:.1} s before the collision (scores stayed below the threshold)",
                s.before_s
            ))
        }
    }
    let (target_id, why) = match (c.fault.at_fault, c.fault.at_fault_id) {
        (Party::Ego | Party::Other, Some(id)) => {
            (id, format!("at fault by rule {}", c.fault.rule.as_str()))
        }
        _ => (
            c.other_id,
            "fault unclear: the ego's collision partner is changed".to_string(),
        ),
    };
    let everyone: Vec<ActorTrack> = std::iter::once(*ego)
        .chain(others.iter().copied())
        .collect();
    let Some(target) = everyone.iter().find(|t| t.actor_id == target_id) else {
        out.perturbation_skipped = Some(format!("actor {target_id} is not in the window"));
        return out;
    };
    let partner = if target_id == ego.actor_id {
        c.other_id
    } else {
        ego.actor_id
    };
    let rest = usable(&everyone, target_id, partner, facts.recorded_until_t);
    let scene = PerturbScene::new(
        (*target, tc),
        &road.road,
        axis,
        (w0, tc + PERTURB_HORIZON_S),
        &rest,
    );
    out.perturbation = Some(perturbation_counterfactual(&scene, why, s.seed));
    out
}

/// The timeline's steps: the model's grid k·R within `[w0, w1]`, plus the start of every alert
/// in the window that `scan` refined to between two grid steps
/// ([`ScanSettings::start_substeps`]), so that the first alerting row is the alert's start.
fn timeline_times(w0: f64, w1: f64, r: f64, events: &[Event]) -> Vec<f64> {
    let mut times: Vec<f64> = ((w0 / r - 1e-9).ceil() as i64..=(w1 / r + 1e-9).floor() as i64)
        .map(|k| k as f64 * r)
        .collect();
    times.extend(
        events
            .iter()
            .filter(|e| e.kind == EventKind::Alert)
            .map(|e| e.start_t)
            .filter(|&t| t >= w0 - 1e-9 && t <= w1 + 1e-9 && off_grid(t, r)),
    );
    times.sort_by(f64::total_cmp);
    times.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    times
}
