//! Scanning logs: for every ego–other pair in proximity, slide the model's window every R
//! seconds, score the windows in batches, turn runs above the threshold into alert events,
//! detect collisions from the boxes, match collisions to the alerts that preceded them, and
//! attribute fault ([`mlcp_fault`]) for every event.
//!
//! # Proximity precondition
//! The paper's "Future Work" asks for a precondition before the MLCP's window starts. A window
//! ending at `t_end` is scored only when, at `t_end`, the other vehicle's centre lies in a box in
//! the road frame of the ego's path ([`mlcp_features::road::RoadFrame`]; lon along the road, lat across
//! it, both relative to the ego): `−behind_m ≤ lon ≤ ahead_m` (default −30..+60 m)
//! and `|lat| < lateral_lanes · lane_width` (default 1.5 × 3.5 m = 5.25 m: the ego's lane and
//! the lanes next to it; the lane width is the configured one, or with `lane_width_auto` the
//! road frame's estimate from the other traffic, noted in every event's evidence). Windows must also fit in both tracks (`t_end − Y` at or after both
//! starts) and end no later than the pair's first contact.
//!
//! # Windows and alerts
//! `t_end` runs on the grid `k·R` (R = the model's step). An alert is a run of windows with
//! score ≥ threshold; runs separated by less than `merge_gap_s` (1 s) merge. An alert's
//! `start_t`/`end_t` are the first/last alerting `t_end`; it predicts a collision around
//! `t_end + X`.
//!
//! # Collisions
//! First contact of the two oriented boxes ([`collision::first_contact`]): checked every
//! `contact_step_s` (0.05 s) on interpolated states, refined to 1 ms. A collision is matched to
//! the latest alert of the pair that started at or before it and whose horizon
//! (`end_t + X + merge_gap_s`) reaches it; lead time = collision time − alert start.
//!
//! Every touch is assessed ([`contact`]): a shallow, brief overlap with no change in either
//! vehicle's motion is a `contact` event (listed, not a collision) and the search goes on;
//! anything else is the pair's collision.
//!
//! # Conditioning, segments, classes
//! [`scan_frame`] conditions the frame first ([`mlcp_features::condition`]: smoother, ego geometry);
//! pairs are formed between gap-free segments, so no window, contact test or fault window
//! spans a gap. Other actors are scanned when their class is in `settings.classes`.
//!
//! # Egos
//! A log with an ego is scanned from the ego's point of view; [`EgoChoice::Actor`] picks
//! another vehicle; a log without an ego (highD) is scanned with every vehicle as the ego in
//! turn ([`EgoChoice::EachVehicle`]): each alert once per unordered pair ([`dedup`]), each
//! collision once (for the lower id as the ego).

pub mod collision;
pub mod config;
pub mod contact;
mod cursor;
mod dedup;
pub mod evaluate;
pub mod events;
pub mod exposure;
pub mod grade;
mod model;
pub mod or_ttc;
mod pair;
pub mod report;
mod scorer;
pub mod severity;

pub use events::{AlertGrouper, AlertRun, Event, EventKind};
pub use mlcp_features::proximity::{in_proximity, Proximity};
pub use model::MlcpScorer;
pub use or_ttc::{OrTtc, Policy};
pub use scorer::{alert_level, Source, TtcRule, WindowScorer, WindowTiming};

use contact::ContactConfig;
use mlcp_fault::FaultConfig;
use mlcp_features::condition::{condition_frame, ConditionConfig, Conditioned};
use mlcp_features::road::RoadFrame;
use mlcp_features::Traffic;
use mlcp_frame::{ActorTrack, FrameError, ObjectClass, TrajectoryFrame};
use pair::{scan_pair, Batch};
use rayon::prelude::*;
use serde::Serialize;
use thiserror::Error;

/// Whose point of view the log is scanned from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum EgoChoice {
    /// The log's ego; every vehicle in turn when the log has none.
    #[default]
    Log,
    /// This actor.
    Actor(u64),
    /// Every vehicle in turn.
    EachVehicle,
}

fn is_one(n: &u32) -> bool {
    *n == 1
}

/// The largest [`ScanSettings::start_substeps`].
pub const MAX_START_SUBSTEPS: u32 = 10;

/// How logs are scanned.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ScanSettings {
    pub proximity: Proximity,
    /// Alert runs closer than this (s) merge.
    pub merge_gap_s: f64,
    /// Where an alert run starts on the R grid, the windows ending R/N, 2R/N, … before its
    /// first window are scored too, and the run starts at the earliest of them that alerts
    /// (back to the first that does not): an alert can start between grid points, as it would
    /// in a scan every R/N, at the cost of a few windows per run. 1: off (`--start-substeps`);
    /// default 2 (chosen on SUMO validation logs, docs/ "Alert starts between grid points").
    /// Left out of the serialised settings when 1, so that shard manifests written before it
    /// keep their settings id for a scan that gives what they recorded.
    #[serde(skip_serializing_if = "is_one")]
    pub start_substeps: u32,
    /// Collision check step (s).
    pub contact_step_s: f64,
    /// Windows scored per batch.
    pub batch_size: usize,
    /// Overrides the scorer's threshold.
    pub threshold: Option<f64>,
    /// Scan the pairs of one log in parallel (on the current rayon pool). Turn off when many
    /// logs are already scanned in parallel: nested work stealing only adds stack depth.
    pub parallel_pairs: bool,
    #[serde(skip)]
    pub ego: EgoChoice,
    /// Track conditioning before anything else ([`mlcp_features::condition`]).
    pub conditioning: ConditionConfig,
    /// Contact versus collision ([`contact`]).
    pub contact: ContactConfig,
    /// The classes of the other actors that are scanned (the ego always is).
    pub classes: Vec<ObjectClass>,
}

impl Default for ScanSettings {
    fn default() -> Self {
        ScanSettings {
            proximity: Proximity::default(),
            merge_gap_s: 1.0,
            start_substeps: 2,
            contact_step_s: 0.05,
            batch_size: 512,
            threshold: None,
            parallel_pairs: true,
            ego: EgoChoice::Log,
            conditioning: ConditionConfig::default(),
            contact: ContactConfig::default(),
            classes: ObjectClass::VEHICLES.to_vec(),
        }
    }
}

/// Why a log cannot be scanned.
#[derive(Debug, Error)]
pub enum ScanError {
    #[error("--ego {id}: no such actor in the log (actors: {available})")]
    NoSuchEgo { id: u64, available: String },
    #[error("scan setting `{field}` = {value} must be {requirement}")]
    BadSetting {
        field: &'static str,
        value: f64,
        requirement: &'static str,
    },
    #[error("cannot condition the tracks: {0}")]
    Condition(#[from] FrameError),
}

impl ScanSettings {
    /// Checks the settings once.
    pub fn validate(&self) -> Result<(), ScanError> {
        let p = &self.proximity;
        let checks: [(&'static str, f64, bool, &'static str); 7] = [
            ("ahead_m", p.ahead_m, p.ahead_m >= 0.0, "zero or positive"),
            (
                "behind_m",
                p.behind_m,
                p.behind_m >= 0.0,
                "zero or positive",
            ),
            (
                "lateral_lanes",
                p.lateral_lanes,
                p.lateral_lanes > 0.0,
                "positive",
            ),
            (
                "lane_width_m",
                p.lane_width_m,
                p.lane_width_m > 0.0,
                "positive",
            ),
            (
                "merge_gap_s",
                self.merge_gap_s,
                self.merge_gap_s >= 0.0,
                "zero or positive",
            ),
            (
                "contact_step_s",
                self.contact_step_s,
                self.contact_step_s > 0.0 && self.contact_step_s <= 0.05,
                "in (0, 0.05]",
            ),
            (
                "threshold",
                self.threshold.unwrap_or(0.5),
                self.threshold.is_none_or(|t| (0.0..=1.0).contains(&t)),
                "in [0, 1]",
            ),
        ];
        for (field, value, ok, requirement) in checks {
            if !(ok && value.is_finite()) {
                return Err(ScanError::BadSetting {
                    field,
                    value,
                    requirement,
                });
            }
        }
        if let Some((field, value, requirement)) = self.conditioning.invalid() {
            return Err(ScanError::BadSetting {
                field,
                value,
                requirement,
            });
        }
        if let Some((field, value)) = self.contact.invalid() {
            return Err(ScanError::BadSetting {
                field,
                value,
                requirement: "positive and finite",
            });
        }
        if !(1..=MAX_START_SUBSTEPS).contains(&self.start_substeps) {
            return Err(ScanError::BadSetting {
                field: "start_substeps",
                value: f64::from(self.start_substeps),
                requirement: "a whole number in [1, 10]",
            });
        }
        if self.batch_size == 0 {
            return Err(ScanError::BadSetting {
                field: "batch_size",
                value: 0.0,
                requirement: "positive",
            });
        }
        Ok(())
    }
}

/// What scanning one log produced.
#[derive(Clone, Debug, Serialize)]
pub struct LogScan {
    /// Alerts and collisions, by ego, other, then start time.
    pub events: Vec<Event>,
    /// The egos the log was scanned for.
    pub egos: Vec<u64>,
    pub n_actors: usize,
    pub duration_s: f64,
    /// Distance driven by the ego(s), km ([`exposure::exposure`]: jitter and gaps > 1 s
    /// are not counted).
    pub distance_km: f64,
    /// Time covered by the ego(s)' samples, gaps > 1 s left out (s).
    pub driven_s: f64,
    /// Pairs considered and windows scored.
    pub n_pairs: usize,
    pub n_windows: usize,
    /// Gaps longer than the conditioning's `max_gap_s` over all tracks (each splits a track).
    pub n_gaps: usize,
    /// Wall time spent building the egos' road frames and traffic grids (s).
    pub road_s: f64,
    /// Wall time spent on the pairs: contacts, windows, features, scoring, alert runs, fault
    /// (s).
    pub pairs_s: f64,
}

impl LogScan {
    pub fn n_alerts(&self) -> usize {
        self.events
            .iter()
            .filter(|e| e.kind == EventKind::Alert)
            .count()
    }
    pub fn n_collisions(&self) -> usize {
        self.events
            .iter()
            .filter(|e| e.kind == EventKind::Collision)
            .count()
    }
    pub fn n_contacts(&self) -> usize {
        self.events
            .iter()
            .filter(|e| e.kind == EventKind::Contact)
            .count()
    }
}

/// Gaps longer than this (s) are not counted as distance driven.
const MAX_DISTANCE_GAP_S: f64 = 1.0;

/// Scans one frame (see the module docs): conditions it ([`condition_frame`] with
/// `settings.conditioning`), then [`scan_conditioned`].
pub fn scan_frame(
    frame: &TrajectoryFrame,
    scorer: &dyn WindowScorer,
    settings: &ScanSettings,
    fault: &FaultConfig,
) -> Result<LogScan, ScanError> {
    settings.validate()?;
    let c = condition_frame(frame, &settings.conditioning)?;
    scan_conditioned(&c, scorer, settings, fault)
}

/// The actor indices scanned as the ego.
fn choose_egos(
    frame: &TrajectoryFrame,
    tracks: &[ActorTrack],
    ego: EgoChoice,
) -> Result<Vec<usize>, ScanError> {
    let index = |id: u64| tracks.iter().position(|t| t.actor_id == id);
    Ok(match ego {
        EgoChoice::Actor(id) => vec![index(id).ok_or_else(|| ScanError::NoSuchEgo {
            id,
            available: frame
                .actor_ids()
                .iter()
                .map(u64::to_string)
                .collect::<Vec<_>>()
                .join(", "),
        })?],
        EgoChoice::Log => match frame.ego_id().and_then(index) {
            Some(i) => vec![i],
            None => (0..tracks.len()).collect(),
        },
        EgoChoice::EachVehicle => (0..tracks.len()).collect(),
    })
}

/// Scans a conditioned frame. Pairs are formed between gap-free segments of the ego and of
/// each other actor of a scanned class whose times overlap; they run in parallel on the
/// current rayon pool.
pub fn scan_conditioned(
    c: &Conditioned,
    scorer: &dyn WindowScorer,
    settings: &ScanSettings,
    fault: &FaultConfig,
) -> Result<LogScan, ScanError> {
    settings.validate()?;
    let frame = &c.frame;
    let tracks = frame.tracks();
    let egos = choose_egos(frame, &tracks, settings.ego)?;
    let each = egos.len() > 1;
    let segs: Vec<Vec<ActorTrack>> = tracks.iter().map(|t| t.segments(c.max_gap_s)).collect();
    let keep = |i: usize| settings.classes.contains(&tracks[i].class);
    let egos: Vec<usize> = egos.into_iter().filter(|&e| !each || keep(e)).collect();
    let scanned = |o: usize, e: usize| o != e && keep(o);
    let raw_tracks = c.raw.tracks();
    // (ego index, other index, ego segment, other segment): the ego's index picks its road
    // frame.
    let mut pairs: Vec<(usize, usize, ActorTrack, ActorTrack)> = Vec::new();
    for &e in &egos {
        for o in (0..tracks.len()).filter(|&o| scanned(o, e)) {
            for se in &segs[e] {
                for so in &segs[o] {
                    let ((a0, a1), (b0, b1)) = (se.time_range(), so.time_range());
                    if a0.max(b0) <= a1.min(b1) {
                        pairs.push((e, o, *se, *so));
                    }
                }
            }
        }
    }
    let nf = scorer.n_features();
    // One road frame per ego, from its whole conditioned track (features, proximity and fault
    // share it; a gap splits the pairs, not the road).
    let mut roads: Vec<Option<(RoadFrame, Traffic)>> = vec![None; tracks.len()];
    let p = &settings.proximity;
    let clock = std::time::Instant::now();
    let built: Vec<(usize, RoadFrame, Traffic)> = egos
        .par_iter()
        .map(|&e| {
            let mut road = RoadFrame::from_track(&tracks[e], p.lane_width_m);
            if p.lane_width_auto {
                let others: Vec<ActorTrack> = (0..tracks.len())
                    .filter(|&o| scanned(o, e))
                    .map(|o| tracks[o])
                    .collect();
                road.choose_lane_width(p.lane_width_m, true, &others);
            }
            let traffic = if scorer.uses_traffic() {
                let (t0, t1) = tracks[e].time_range();
                Traffic::around(&tracks, tracks[e].actor_id, &settings.classes, c.max_gap_s)
                    .with_grid(&road, scorer.timing().step_s, t0, t1)
            } else {
                Traffic::empty()
            };
            (e, road, traffic)
        })
        .collect();
    for (e, r, t) in built {
        roads[e] = Some((r, t));
    }
    let road_s = clock.elapsed().as_secs_f64();
    let clock = std::time::Instant::now();
    let scan_one =
        |batch: &mut Batch, (e, o, ego, other): &(usize, usize, ActorTrack, ActorTrack)| {
            let (road, traffic) = roads[*e].as_ref().expect("a road frame per ego");
            let raw = collision::recorded_pair(&raw_tracks, &tracks, *e, *o);
            let impact = c.impact_of(ego.actor_id, other.actor_id);
            let touches = collision::contacts(
                ego,
                other,
                raw,
                impact,
                settings.contact_step_s,
                &settings.contact,
            );
            let mut r = scan_pair(
                road, traffic, ego, other, &touches, scorer, settings, fault, batch,
            );
            // Touches are per unordered pair: in each-vehicle mode the lower id reports them.
            if each && ego.actor_id > other.actor_id {
                r.events.retain(|ev| ev.kind == EventKind::Alert);
            }
            (r.events, r.n_windows)
        };
    let results: Vec<(Vec<Event>, usize)> = if settings.parallel_pairs {
        pairs
            .par_iter()
            .map_init(|| Batch::new(nf, settings.batch_size), scan_one)
            .collect()
    } else {
        let mut batch = Batch::new(nf, settings.batch_size);
        pairs.iter().map(|p| scan_one(&mut batch, p)).collect()
    };
    let pairs_s = clock.elapsed().as_secs_f64();
    let mut events = Vec::new();
    let mut n_windows = 0;
    for (ev, n) in results {
        events.extend(ev);
        n_windows += n;
    }
    if each {
        events = dedup::once_per_unordered_pair(events, settings.merge_gap_s);
    }
    events.sort_by(|a, b| {
        (a.ego_id, a.other_id)
            .cmp(&(b.ego_id, b.other_id))
            .then(a.start_t.total_cmp(&b.start_t))
    });
    let (t0, t1) = frame.time_range();
    let driven = egos.iter().map(|&i| {
        let tr = &tracks[i];
        exposure::exposure(tr.t, tr.x, tr.y, MAX_DISTANCE_GAP_S)
    });
    let (distance_m, driven_s) =
        driven.fold((0.0, 0.0), |(d, s), e| (d + e.distance_m, s + e.time_s));
    Ok(LogScan {
        events,
        egos: egos.iter().map(|&i| tracks[i].actor_id).collect(),
        n_actors: tracks.len(),
        duration_s: t1 - t0,
        distance_km: distance_m / 1000.0,
        driven_s,
        n_pairs: pairs.len(),
        n_windows,
        n_gaps: c.n_gaps,
        road_s,
        pairs_s,
    })
}

#[cfg(test)]
mod tests;
