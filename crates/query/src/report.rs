//! What a query answers, as plain serde data: the chosen moment, the timeline of the ego and the
//! actors around it, the alert, the fault decision and the counterfactuals. The console text, the
//! JSON and the plot all render this.

use super::braking::BrakingCounterfactual;
use super::search::PerturbationCounterfactual;
use mlcp_scan::Event;
use serde::Serialize;

/// How the moment was chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum MomentKind {
    /// `--at T`.
    Time,
    /// `--collision N`: the Nth detected collision in time order.
    Collision,
    /// `--event N`: event N of the log's scan.
    Event,
}

/// The moment the timeline is centred on.
#[derive(Clone, Debug, Serialize)]
pub struct Moment {
    pub kind: MomentKind,
    /// s since the log's first sample.
    pub t: f64,
    /// N of `--collision N` / `--event N`, and how many there are.
    pub number: Option<usize>,
    pub of: Option<usize>,
    /// The selected event (`--event`), or the collision (`--collision`), from the full log.
    pub event: Option<Event>,
}

/// The timeline's span and step.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Window {
    pub start_t: f64,
    pub end_t: f64,
    /// The model's step R (s).
    pub step_s: f64,
}

/// The ego at one timeline step.
#[derive(Clone, Debug, Serialize)]
pub struct EgoRow {
    pub t: f64,
    pub x: f64,
    pub y: f64,
    /// Along the ego's road frame, and across it from the ego's lane centre at the window
    /// start (m, + = left): what the plot draws.
    pub s_m: f64,
    pub d_m: f64,
    pub speed_mps: f64,
    /// Acceleration along the road (m/s², negative = braking).
    pub accel_mps2: f64,
    /// Lane relative to the ego's lane at the window start (+1 = one lane left).
    pub lane: i64,
}

/// One other actor at one timeline step, relative to the ego.
#[derive(Clone, Debug, Serialize)]
pub struct ActorRow {
    pub t: f64,
    pub x: f64,
    pub y: f64,
    /// Road coordinates as in [`EgoRow`] (m).
    pub s_m: f64,
    pub d_m: f64,
    /// Lane relative to the ego's lane at the window start (+1 = one lane left).
    pub lane: i64,
    /// Position relative to the ego along / across the road (m, + = ahead / left).
    pub ds_m: f64,
    pub dd_m: f64,
    /// Bumper gap along the road and side gap across it (m, negative = overlapping on that
    /// axis), and the box-to-box gap (0 when touching).
    pub gap_long_m: f64,
    pub gap_lat_m: f64,
    pub gap_m: f64,
    /// Relative speed along / across the road (other − ego, m/s).
    pub rel_v_long_mps: f64,
    pub rel_v_lat_mps: f64,
    /// Time until the boxes touch at constant velocities (None beyond 10 s).
    pub ttc_s: Option<f64>,
    /// RSS safe distances and whether each distance is safe; dangerous = both unsafe.
    pub d_min_long_m: f64,
    pub d_min_lat_m: f64,
    pub long_safe: bool,
    pub lat_safe: bool,
    pub dangerous: bool,
    /// The scanner's proximity precondition holds (windows are scored only then).
    pub in_proximity: bool,
    /// MLCP score of the window ending here; None when not scored.
    pub score: Option<f64>,
    /// The score is at or above the alert threshold.
    pub alert: bool,
}

/// A lane change (a crossing of a lane line) by one actor.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct LaneChange {
    pub actor_id: u64,
    pub from_lane: i64,
    pub to_lane: i64,
    /// When the lateral motion began, the line was crossed, and the motion ended (s).
    pub start_t: f64,
    pub cross_t: f64,
    pub end_t: f64,
    pub peak_lat_speed_mps: f64,
}

/// A stretch of hard braking by one actor.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct HardBrake {
    pub actor_id: u64,
    pub start_t: f64,
    pub end_t: f64,
    pub peak_decel_mps2: f64,
}

/// The ego over the window.
#[derive(Clone, Debug, Serialize)]
pub struct EgoTimeline {
    pub actor_id: u64,
    /// Box size (m).
    pub length_m: f64,
    pub width_m: f64,
    pub rows: Vec<EgoRow>,
    pub lane_changes: Vec<LaneChange>,
    pub hard_brakes: Vec<HardBrake>,
}

/// One actor around the ego over the window.
#[derive(Clone, Debug, Serialize)]
pub struct ActorTimeline {
    pub actor_id: u64,
    /// Box size (m).
    pub length_m: f64,
    pub width_m: f64,
    pub rows: Vec<ActorRow>,
    pub lane_changes: Vec<LaneChange>,
    pub hard_brakes: Vec<HardBrake>,
    pub min_gap_m: Option<f64>,
    pub min_gap_t: Option<f64>,
    pub min_ttc_s: Option<f64>,
    pub peak_score: Option<f64>,
}

/// The collision the query is about.
#[derive(Clone, Debug, Serialize)]
pub struct CollisionInfo {
    pub t: f64,
    pub other_id: u64,
    /// Each vehicle's speed (m/s) and heading (rad) just before the contact: at a recorded
    /// impact its last sample before it, smoothed from pre-impact samples only
    /// (`mlcp_scan::contact::ImpactFigures`).
    pub ego_speed_mps: f64,
    pub other_speed_mps: f64,
    pub ego_heading_rad: f64,
    pub other_heading_rad: f64,
    /// The magnitude of the relative velocity just before the contact (m/s).
    pub impact_speed_mps: f64,
    /// How fast the centres approached each other just before it (m/s).
    pub closing_speed_mps: f64,
    /// |velocity after − before| across the impact (m/s), from the post-impact motion.
    pub ego_delta_v_mps: Option<f64>,
    pub other_delta_v_mps: Option<f64>,
    /// Whether the figures come from a recorded impact (the tracks split there).
    pub recorded_impact: bool,
    /// Whether that impact lies between two samples (no sample shows the boxes overlapping).
    pub between_samples: bool,
}

/// When the alert fired.
#[derive(Clone, Debug, Serialize)]
pub struct AlertInfo {
    pub other_id: u64,
    pub start_t: f64,
    pub end_t: f64,
    pub peak_score: f64,
    pub peak_t: f64,
    /// Collision time − alert start, when the alert preceded the collision.
    pub lead_time_s: Option<f64>,
    /// Which rule raised it (`model`, `ttc`, `model+ttc`), as in `events.*`.
    pub source: Option<&'static str>,
}

/// The fault decision and where it comes from.
#[derive(Clone, Debug, Serialize)]
pub struct FaultInfo {
    /// `collision`, `alert`, or `window` (the first RSS-dangerous stretch in the window).
    pub source: String,
    pub other_id: u64,
    pub at_fault: String,
    pub at_fault_id: Option<u64>,
    pub rule: String,
    pub evidence: serde_json::Value,
}

/// Both counterfactuals, or why each was not computed.
#[derive(Clone, Debug, Serialize)]
pub struct Counterfactuals {
    /// Always "kinematic estimate …": what these numbers are and are not.
    pub label: String,
    pub braking: Option<BrakingCounterfactual>,
    /// The braking counterfactual over decelerations 4, 6, 8 m/s² and delays 0.5, 1.0, 1.5 s.
    pub braking_grid: Vec<super::braking::BrakingCell>,
    pub braking_skipped: Option<String>,
    pub perturbation: Option<PerturbationCounterfactual>,
    pub perturbation_skipped: Option<String>,
}

/// The road axis the timeline uses (the ego's median direction of travel) and the lateral
/// reference lanes are counted from.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct RoadAxis {
    pub ux: f64,
    pub uy: f64,
    /// The ego's position across the road at the window start (m).
    pub d_ref: f64,
    pub lane_width_m: f64,
}

/// The answer to one query.
#[derive(Clone, Debug, Serialize)]
pub struct QueryReport {
    pub log: String,
    pub moment: Moment,
    pub window: Window,
    pub ego_id: u64,
    /// The actor the query is about (collision partner, event's other, `--actor`, or the most
    /// critical one).
    pub focus_id: Option<u64>,
    pub scorer: String,
    pub threshold: f64,
    /// The model's lead X (s): an alert at t predicts a collision around t + X.
    pub lead_s: f64,
    pub road: RoadAxis,
    pub ego: EgoTimeline,
    pub actors: Vec<ActorTimeline>,
    /// Alerts and collisions of the ego in and around the window (scan of the cut log).
    pub events: Vec<Event>,
    pub collision: Option<CollisionInfo>,
    /// The 5 s before the collision, both vehicles, recorded and conditioned (EDR-style).
    pub pre_crash: Option<PreCrashRecord>,
    pub alert: Option<AlertInfo>,
    pub fault: Option<FaultInfo>,
    pub counterfactuals: Option<Counterfactuals>,
    pub notes: Vec<String>,
}

impl QueryReport {
    /// The focus actor's timeline.
    pub fn focus(&self) -> Option<&ActorTimeline> {
        let id = self.focus_id?;
        self.actors.iter().find(|a| a.actor_id == id)
    }
}

/// The pre-crash record of a collision ([`super::precrash`]).
/// One sample of the record.
#[derive(Clone, Debug, Serialize)]
pub struct PreCrashRow {
    /// Log time (s) and time to the impact (s, negative before it).
    pub t: f64,
    pub t_to_impact_s: f64,
    /// Speed (m/s): conditioned, and as recorded.
    pub speed_mps: f64,
    pub raw_speed_mps: f64,
    /// Acceleration along the heading (m/s², negative braking): conditioned, and differenced
    /// from the recorded speeds (central differences; `None` at the ends).
    pub accel_mps2: f64,
    pub raw_accel_mps2: Option<f64>,
    /// Yaw rate (rad/s, + left), differenced from the conditioned and from the recorded headings.
    pub yaw_rate_radps: Option<f64>,
    pub raw_yaw_rate_radps: Option<f64>,
    /// Lateral position (m, + left) from the centre of the lane the vehicle is in, on the ego's
    /// road frame's lane grid: conditioned, and as recorded.
    pub lane_offset_m: f64,
    pub raw_lane_offset_m: f64,
    /// Conditioned deceleration ≥ [`super::precrash::BRAKING_DECEL_MPS2`].
    pub braking: bool,
}

/// One vehicle's record.
#[derive(Clone, Debug, Serialize)]
pub struct PreCrashVehicle {
    pub actor_id: u64,
    /// The start of the last braking run in the record (s), if it brakes.
    pub braking_onset_t: Option<f64>,
    /// Whether it is still braking at its last sample before the impact.
    pub braking_at_impact: bool,
    pub rows: Vec<PreCrashRow>,
}

/// The record of both vehicles, the ego's first.
#[derive(Clone, Debug, Serialize)]
pub struct PreCrashRecord {
    pub impact_t: f64,
    pub record_s: f64,
    pub vehicles: Vec<PreCrashVehicle>,
}
