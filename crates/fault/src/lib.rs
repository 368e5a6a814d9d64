//! Fault attribution for collisions and alerts: a documented rule set in the spirit of
//! Responsibility-Sensitive Safety (RSS; Shalev-Shwartz, Shammah, Shashua 2017), with its
//! parameters in [`FaultConfig`] (`configs/fault.toml`).
//!
//! # The rules
//! Both vehicles are seen in road coordinates: the Frenet frame (s along, d across) of the
//! ego's path ([`mlcp_features::road::RoadFrame`]), so curved roads and map frames change nothing. At every step (`step_s`) over the look-back
//! before the event the rules compute the bumper-to-bumper gap along the road and the
//! side-to-side gap across it, and RSS's safe distances ([`rss`]):
//! the longitudinal `d_min` for the rear vehicle behind the front one, and the lateral
//! `d_min,lat` from both vehicles' lateral speeds towards each other. A distance is *unsafe* when
//! the gap is below its safe distance (or the boxes overlap along that axis); the situation is
//! *dangerous* when both are unsafe.
//!
//! 1. **Blame time.** Walking back from the event, `blame_t` is the start of the dangerous
//!    stretch that contains the event. An event that is not dangerous is `unclear`.
//! 2. **Cut-in** (`cut_in`): the lateral distance was safe just before `blame_t` (so the
//!    vehicle came laterally into the other's path while the longitudinal distance was already
//!    unsafe). The vehicle whose mean lateral speed towards the other over
//!    `blame_t ± ρ` exceeds `lane_change_speed_mps` is at fault. Both or neither: `unclear`.
//! 3. **Rear-end** (`rear_end`): the longitudinal distance became unsafe last (the vehicles
//!    already shared a lane slot), or the situation was dangerous throughout the look-back with
//!    the vehicles in one lane. The rear vehicle must brake at least
//!    `brake_tolerance · a_min_brake` on average from `blame_t + ρ` to the event (or stop); if it
//!    did not, it is at fault.
//! 4. **Front hard brake** (`front_hard_brake`): otherwise, a front vehicle that braked harder
//!    than `a_max_brake` (mean deceleration over any ρ-long part of the stretch) is at fault.
//! 5. Anything else is `unclear` with a reason (for example a danger that arose less than ρ
//!    before contact).
//!
//! The ego can be at fault like any other vehicle. Alerts are judged at the end of the first
//! dangerous stretch within the alert and its prediction horizon ([`attribute_span`]): "who is
//! creating the danger". The evidence is a compact JSON object (blame time, which distance
//! became unsafe, lane changer and lane-change start, lateral speeds, gaps and RSS distances at
//! the blame time and at the event, decelerations, or the reason).

mod config;
mod road;
pub mod rss;
mod rules;

pub use config::{FaultConfig, FaultConfigError, LaneWidth};
pub use road::{PairState, PairView, RoadState};
pub use rules::{attribute, attribute_span, FaultVerdict, Party, Rule};

#[cfg(test)]
mod tests;
