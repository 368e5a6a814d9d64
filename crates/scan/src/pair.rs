//! Scanning one ego–other pair: windows on the R grid where the proximity precondition holds,
//! scored in batches into alert runs; first contact; fault for every event.

use super::contact::{ContactFigures, Touch};
use super::cursor::{Cursor, Slicer};
use super::events::{preceding_alert, AlertGrouper, AlertRun, Event, EventKind};
use super::{ScanSettings, Source, WindowScorer};
use mlcp_fault::{attribute, attribute_span, FaultConfig};
use mlcp_features::proximity::{in_proximity, near};
use mlcp_features::road::RoadFrame;
use mlcp_features::{StepCache, Traffic};
use mlcp_frame::ActorTrack;

/// Reused buffers of one worker (no allocation per window).
pub struct Batch {
    rows: Vec<f64>,
    t_ends: Vec<f64>,
    scores: Vec<f64>,
    sources: Vec<Source>,
    /// The current pair's window steps ([`WindowScorer::grid_features`]).
    steps: StepCache,
}

impl Batch {
    pub fn new(n_features: usize, size: usize) -> Self {
        Batch {
            rows: Vec::with_capacity(n_features * size),
            t_ends: Vec::with_capacity(size),
            scores: Vec::with_capacity(size),
            sources: Vec::with_capacity(size),
            steps: StepCache::default(),
        }
    }

    fn flush(&mut self, scorer: &dyn WindowScorer, grouper: &mut AlertGrouper) {
        if self.t_ends.is_empty() {
            return;
        }
        let level = grouper.threshold();
        scorer.score_batch_sources(&self.rows, level, &mut self.scores, &mut self.sources);
        for ((&t, &s), &src) in self.t_ends.iter().zip(&self.scores).zip(&self.sources) {
            grouper.push(t, s, src);
        }
        self.rows.clear();
        self.t_ends.clear();
    }
}

/// What scanning one pair produced.
pub struct PairScan {
    pub events: Vec<Event>,
    pub n_windows: usize,
}

/// Scans the pair (`ego`, `other`) in `road`, the road frame of the ego's whole track, with
/// `traffic`, the actors other than the ego. `touches`: the pair's touches in time order, computed by the caller
/// ([`super::collision::contacts`]; collisions are per unordered pair): contacts, then possibly
/// a collision, which ends the windows.
#[allow(clippy::too_many_arguments)]
pub fn scan_pair(
    road: &RoadFrame,
    traffic: &Traffic,
    ego: &ActorTrack,
    other: &ActorTrack,
    touches: &[(f64, ContactFigures)],
    scorer: &dyn WindowScorer,
    settings: &ScanSettings,
    fault: &FaultConfig,
    batch: &mut Batch,
) -> PairScan {
    let contact = touches
        .last()
        .filter(|(_, f)| f.is_collision())
        .map(|&(tc, _)| tc);
    // No window ends inside a track artefact's overlap: the pair's boxes are not to be trusted.
    let in_artefact = |t: f64| {
        touches.iter().any(|(tc, f)| {
            // The overlap is sampled every 0.01 s: its last step is within one contact step of
            // its true end.
            matches!(f.touch(), Touch::Artefact(_))
                && t >= *tc
                && t <= tc + f.overlap_s + settings.contact_step_s
        })
    };
    let timing = scorer.timing();
    let threshold = super::scorer::alert_level(scorer, settings.threshold);
    let mut grouper = AlertGrouper::new(threshold, settings.merge_gap_s);
    let nf = scorer.n_features();
    let (e0, e1) = ego.time_range();
    let (o0, o1) = other.time_range();
    let lo = e0.max(o0) + timing.window_s;
    let mut hi = e1.min(o1);
    if let Some(tc) = contact {
        hi = hi.min(tc);
    }
    let mut n_windows = 0usize;
    if hi >= lo {
        let r = timing.step_s;
        let k0 = (lo / r - 1e-9).ceil() as i64;
        let k1 = (hi / r + 1e-9).floor() as i64;
        batch.steps.clear();
        let (mut ce, mut co) = (Cursor::new(*ego), Cursor::new(*other));
        let (mut se, mut so) = (Slicer::new(*ego), Slicer::new(*other));
        // Windows read the tracks from t_end − Y to t_end (plus rounding room).
        let span = timing.window_s + r;
        let mut hints = [road.seg_at_time(lo); 2];
        for k in k0..=k1 {
            let on_grid = k as f64 * r;
            let t_end = on_grid.clamp(lo, hi);
            let close = match (ce.pose(t_end), co.pose(t_end)) {
                (Some(e), Some(o)) => {
                    let (c, h) = near(road, (e.x, e.y), (o.x, o.y), hints, &settings.proximity);
                    hints = h;
                    c
                }
                _ => false,
            };
            if !close || in_artefact(t_end) {
                continue;
            }
            let start = batch.rows.len();
            batch.rows.resize(start + nf, 0.0);
            let (e, o) = (se.slice(t_end - span, t_end), so.slice(t_end - span, t_end));
            let row = &mut batch.rows[start..];
            // The first and last windows may be moved onto the tracks' ends (a rounding error
            // off the grid): those are computed alone.
            let built = if t_end == on_grid {
                scorer.grid_features(&mut batch.steps, road, traffic, &e, &o, k, row)
            } else {
                scorer.features(road, traffic, &e, &o, t_end, row)
            };
            if !built {
                batch.rows.truncate(start);
                continue;
            }
            batch.t_ends.push(t_end);
            n_windows += 1;
            if batch.t_ends.len() >= settings.batch_size {
                batch.flush(scorer, &mut grouper);
            }
        }
        batch.flush(scorer, &mut grouper);
    }
    let mut runs = grouper.finish();
    if settings.start_substeps > 1 && !runs.is_empty() {
        refine_starts(
            &mut runs, road, traffic, ego, other, scorer, settings, batch, lo, threshold,
        );
    }
    let matched =
        contact.and_then(|tc| preceding_alert(&runs, tc, timing.lead_s, settings.merge_gap_s));
    let contact_verdict = contact.map(|tc| {
        let mut v = attribute(road, ego, other, tc, fault);
        if let Some((_, f)) = touches.last() {
            v.evidence = with_contact(&v.evidence, f);
        }
        v
    });
    let mut events: Vec<Event> = runs
        .iter()
        .enumerate()
        .map(|(i, run)| {
            let is_match = matched == Some(i);
            let fault = match (&contact_verdict, is_match) {
                (Some(v), true) => v.clone(),
                _ => {
                    let to = (run.end_t + timing.lead_s).min(e1.min(o1));
                    attribute_span(road, ego, other, run.start_t, to, fault)
                }
            };
            Event {
                ego_id: ego.actor_id,
                other_id: other.actor_id,
                kind: EventKind::Alert,
                start_t: run.start_t,
                end_t: run.end_t,
                peak_score: Some(run.peak_score),
                peak_t: Some(run.peak_t),
                collision_t: contact.filter(|_| is_match),
                lead_time_s: contact.filter(|_| is_match).map(|tc| tc - run.start_t),
                source: run.source.name(),
                fault,
            }
        })
        .collect();
    for (tc, figs) in touches.iter() {
        let kind = match figs.touch() {
            Touch::Collision => continue,
            Touch::Contact => EventKind::Contact,
            Touch::Artefact(_) => EventKind::Artefact,
            Touch::EndsClose => EventKind::EndsClose,
        };
        let mut v = attribute(road, ego, other, *tc, fault);
        v.evidence = with_contact(&v.evidence, figs);
        events.push(Event {
            ego_id: ego.actor_id,
            other_id: other.actor_id,
            kind,
            start_t: *tc,
            end_t: tc + figs.overlap_s,
            peak_score: None,
            peak_t: None,
            collision_t: None,
            lead_time_s: None,
            source: None,
            fault: v,
        });
    }
    if let (Some(tc), Some(fault)) = (contact, contact_verdict) {
        events.push(Event {
            ego_id: ego.actor_id,
            other_id: other.actor_id,
            kind: EventKind::Collision,
            start_t: tc,
            end_t: tc,
            peak_score: None,
            peak_t: None,
            collision_t: Some(tc),
            lead_time_s: matched.map(|i| tc - runs[i].start_t),
            source: None,
            fault,
        });
    }
    if settings.proximity.lane_width_auto {
        let lane = road.lane_width_evidence();
        for ev in &mut events {
            ev.fault.evidence = with_key(&ev.fault.evidence, "lane_width", lane.clone());
        }
    }
    PairScan { events, n_windows }
}

/// [`ScanSettings::start_substeps`]: moves each run's start back by R/N while the window ending
/// there fits in the pair's tracks (at or after `lo`), is in proximity and scores at or above
/// `level`; then merges runs that the earlier starts brought within the merge gap.
#[allow(clippy::too_many_arguments)]
fn refine_starts(
    runs: &mut Vec<AlertRun>,
    road: &RoadFrame,
    traffic: &Traffic,
    ego: &ActorTrack,
    other: &ActorTrack,
    scorer: &dyn WindowScorer,
    settings: &ScanSettings,
    batch: &mut Batch,
    lo: f64,
    level: f64,
) {
    let n = settings.start_substeps;
    let sub = scorer.timing().step_s / f64::from(n);
    let nf = scorer.n_features();
    for run in runs.iter_mut() {
        for _ in 1..n {
            let t = run.start_t - sub;
            if t < lo - 1e-9 {
                break;
            }
            let close = match (ego.at(t), other.at(t)) {
                (Some(e), Some(o)) => in_proximity(road, &e, &o, &settings.proximity),
                _ => false,
            };
            if !close {
                break;
            }
            batch.rows.clear();
            batch.rows.resize(nf, 0.0);
            if !scorer.features(road, traffic, ego, other, t, &mut batch.rows) {
                break;
            }
            scorer.score_batch_sources(&batch.rows, level, &mut batch.scores, &mut batch.sources);
            let (score, src) = (batch.scores[0], batch.sources[0]);
            if score < level {
                break;
            }
            run.absorb(&AlertRun::one(t, score, src));
        }
    }
    batch.rows.clear();
    let merge_gap = settings.merge_gap_s;
    let mut merged: Vec<AlertRun> = Vec::with_capacity(runs.len());
    for run in runs.drain(..) {
        match merged.last_mut() {
            Some(prev) if run.start_t - prev.end_t < merge_gap => prev.absorb(&run),
            _ => merged.push(run),
        }
    }
    *runs = merged;
}

/// The fault evidence (a JSON object) with the contact's figures under `contact`.
fn with_contact(evidence: &str, figs: &ContactFigures) -> String {
    with_key(
        evidence,
        "contact",
        serde_json::to_value(figs).unwrap_or_default(),
    )
}

/// The fault evidence (a JSON object) with `value` under `key`.
fn with_key(evidence: &str, key: &str, value: serde_json::Value) -> String {
    let mut v: serde_json::Value =
        serde_json::from_str(evidence).unwrap_or_else(|_| serde_json::json!({}));
    match v.as_object_mut() {
        Some(o) => {
            o.insert(key.into(), value);
        }
        None => v = serde_json::json!({ "rule_evidence": v, key: value }),
    }
    v.to_string()
}
