//! Choosing the moment of a query: a time in the log, the Nth collision (found cheaply by the
//! scanner's contact check over the same pairs `scan` looks at, without scoring any window), or
//! event N of the log's scan (`scan::scan_frame` with the default settings, `events[N-1]`).

use super::report::{Moment, MomentKind};
use super::{QueryError, QuerySettings};
use mlcp_fault::FaultConfig;
use mlcp_features::condition::Conditioned;
use mlcp_frame::TrajectoryFrame;
use mlcp_scan::{scan_conditioned, EgoChoice, Event, EventKind, WindowScorer};
use rayon::prelude::*;

/// What the user asked for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Selection {
    /// `--at T` (s since the log's first sample).
    At(f64),
    /// `--collision N` (from 1, in time order).
    Collision(usize),
    /// `--event N` (from 1, in the scan's order).
    Event(usize),
}

/// The chosen moment, whose point of view, and the actor it is about.
#[derive(Clone, Debug)]
pub struct Chosen {
    pub moment: Moment,
    pub ego_id: u64,
    pub focus: Option<u64>,
}

/// A collision between the ego of a pair and another actor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    pub t: f64,
    pub ego_id: u64,
    pub other_id: u64,
}

fn list(ids: &[u64]) -> String {
    ids.iter()
        .map(u64::to_string)
        .collect::<Vec<_>>()
        .join(", ")
}

/// The egos `scan` would use: `--ego`, else the log's ego, else every vehicle.
pub fn egos(frame: &TrajectoryFrame, ego: Option<u64>) -> Result<Vec<u64>, QueryError> {
    let ids = frame.actor_ids();
    match ego {
        Some(id) if ids.contains(&id) => Ok(vec![id]),
        Some(id) => Err(QueryError::UnknownActor {
            flag: "--ego",
            id,
            available: list(&ids),
        }),
        None => Ok(frame.ego_id().map(|e| vec![e]).unwrap_or(ids)),
    }
}

/// Every collision `scan` would report, in time order: the first contact of each ego–other pair
/// (each unordered pair once when every vehicle is an ego), found as `scan` finds them (issue
/// 12): on the conditioned frame (`conditioned`, the one the query scans), checked against the
/// recorded one (`raw`) and timed at the recorded impacts (`conditioned.impacts`), contacts,
/// track artefacts and close log ends left out.
pub fn collisions(
    raw: &TrajectoryFrame,
    conditioned: &Conditioned,
    egos: &[u64],
    step_s: f64,
    touch: &mlcp_scan::contact::ContactConfig,
) -> Vec<Contact> {
    let tracks = conditioned.frame.tracks();
    let raw_tracks = raw.tracks();
    let pairs: Vec<(usize, usize)> = tracks
        .iter()
        .enumerate()
        .filter(|(_, t)| egos.contains(&t.actor_id))
        .flat_map(|(e, et)| {
            let each = egos.len() > 1;
            tracks
                .iter()
                .enumerate()
                .filter(move |(o, ot)| {
                    *o != e && !(each && egos.contains(&ot.actor_id) && ot.actor_id < et.actor_id)
                })
                .map(move |(o, _)| (e, o))
        })
        .collect();
    let mut out: Vec<Contact> = pairs
        .par_iter()
        .filter_map(|&(e, o)| {
            let raw = mlcp_scan::collision::recorded_pair(&raw_tracks, &tracks, e, o);
            let (a, b) = (&tracks[e], &tracks[o]);
            let impact = conditioned.impact_of(a.actor_id, b.actor_id);
            mlcp_scan::collision::contacts(a, b, raw, impact, step_s, touch)
                .into_iter()
                .find(|(_, f)| f.is_collision())
                .map(|(t, _)| Contact {
                    t,
                    ego_id: tracks[e].actor_id,
                    other_id: tracks[o].actor_id,
                })
        })
        .collect();
    out.sort_by(|a, b| {
        a.t.total_cmp(&b.t)
            .then(a.ego_id.cmp(&b.ego_id))
            .then(a.other_id.cmp(&b.other_id))
    });
    out
}

/// Resolves the selection (see the module docs) in `frame`, conditioned as `scan` conditions it
/// (`conditioned`).
pub fn choose(
    frame: &TrajectoryFrame,
    conditioned: &Conditioned,
    scorer: &dyn WindowScorer,
    s: &QuerySettings,
    fault: &FaultConfig,
) -> Result<Chosen, QueryError> {
    match s.selection {
        Selection::At(t) => at_time(frame, t, s),
        Selection::Collision(n) => nth_collision(frame, conditioned, n, s),
        Selection::Event(n) => nth_event(frame, conditioned, n, scorer, s, fault),
    }
}

fn at_time(frame: &TrajectoryFrame, t: f64, s: &QuerySettings) -> Result<Chosen, QueryError> {
    let (lo, hi) = frame.time_range();
    if !(t.is_finite() && t >= lo && t <= hi) {
        return Err(QueryError::TimeOutsideLog {
            t,
            start: lo,
            end: hi,
        });
    }
    let ego_id = match (s.ego, frame.ego_id()) {
        (Some(id), _) => egos(frame, Some(id))?[0],
        (None, Some(id)) => id,
        (None, None) => {
            return Err(QueryError::NoEgo {
                available: list(&frame.actor_ids()),
            })
        }
    };
    Ok(Chosen {
        moment: Moment {
            kind: MomentKind::Time,
            t,
            number: None,
            of: None,
            event: None,
        },
        ego_id,
        focus: s.actor,
    })
}

fn nth_collision(
    frame: &TrajectoryFrame,
    conditioned: &Conditioned,
    n: usize,
    s: &QuerySettings,
) -> Result<Chosen, QueryError> {
    let egos = egos(frame, s.ego)?;
    let all = collisions(
        frame,
        conditioned,
        &egos,
        s.scan.contact_step_s,
        &s.scan.contact,
    );
    let Some(c) = n.checked_sub(1).and_then(|i| all.get(i)) else {
        return Err(QueryError::NoSuchCollision {
            n,
            count: all.len(),
            available: all
                .iter()
                .enumerate()
                .take(10)
                .map(|(i, c)| {
                    format!(
                        "{}: t = {:.3} s, actors {} and {}",
                        i + 1,
                        c.t,
                        c.ego_id,
                        c.other_id
                    )
                })
                .collect::<Vec<_>>()
                .join("; "),
        });
    };
    // The moment's event is the scanner's collision row, filled in once the window is scanned.
    Ok(Chosen {
        moment: Moment {
            kind: MomentKind::Collision,
            t: c.t,
            number: Some(n),
            of: Some(all.len()),
            event: None,
        },
        ego_id: c.ego_id,
        focus: s.actor.or(Some(c.other_id)),
    })
}

/// The moment of an event: a collision's contact; an alert's collision when it preceded one,
/// else the end of its prediction horizon (last alerting window + X).
pub fn event_moment(e: &Event, lead_s: f64) -> f64 {
    match (e.kind, e.collision_t) {
        (
            EventKind::Collision | EventKind::Contact | EventKind::Artefact | EventKind::EndsClose,
            _,
        ) => e.start_t,
        (EventKind::Alert, Some(tc)) => tc,
        (EventKind::Alert, None) => e.end_t + lead_s,
    }
}

fn nth_event(
    frame: &TrajectoryFrame,
    conditioned: &Conditioned,
    n: usize,
    scorer: &dyn WindowScorer,
    s: &QuerySettings,
    fault: &FaultConfig,
) -> Result<Chosen, QueryError> {
    let settings = mlcp_scan::ScanSettings {
        ego: s.ego.map(EgoChoice::Actor).unwrap_or_default(),
        ..s.scan.clone()
    };
    if let Some(id) = s.ego {
        egos(frame, Some(id))?;
    }
    settings.validate()?;
    let scan = scan_conditioned(conditioned, scorer, &settings, fault)?;
    let count = scan.events.len();
    let Some(e) = n.checked_sub(1).and_then(|i| scan.events.get(i)) else {
        return Err(QueryError::NoSuchEvent {
            n,
            count,
            available: scan
                .events
                .iter()
                .enumerate()
                .take(10)
                .map(|(i, e)| {
                    format!(
                        "{}: {} {}–{} at {:.2} s",
                        i + 1,
                        e.kind.as_str(),
                        e.ego_id,
                        e.other_id,
                        e.start_t
                    )
                })
                .collect::<Vec<_>>()
                .join("; "),
        });
    };
    let (lo, hi) = frame.time_range();
    let t = event_moment(e, scorer.timing().lead_s).clamp(lo, hi);
    Ok(Chosen {
        moment: Moment {
            kind: MomentKind::Event,
            t,
            number: Some(n),
            of: Some(count),
            event: Some(e.clone()),
        },
        ego_id: e.ego_id,
        focus: s.actor.or(Some(e.other_id)),
    })
}
