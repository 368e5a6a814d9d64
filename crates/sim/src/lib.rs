//! The bundled kinematic highway simulator: road and grid, bicycle vehicles, the ego's ADAS, the
//! adversaries' hybrid paths, exact collision detection, recording, and scripted scenarios.
//!
//! - [`road`]: a straight multi-lane highway along +x (lane centres at `y = k * lane_width`) and
//!   the paper's Fig. 5 grid (cells one vehicle length long, half a lane wide).
//! - [`curve`]: curved roads — recorded frames bent onto an arc (radius range in the config).
//! - [`vehicle`]: kinematic bicycle model with acceleration, jerk, steering and steering-rate limits.
//! - [`control`]: the ego's ADAS (lane keeping, IDM adaptive cruise with configurable headway,
//!   optional AEB; it perceives only actors within its sensing range) and the lateral controller.
//! - [`world`]: one rollout of ego (id 0), adversary (id 1) and independent adversary (id 2);
//!   collisions are checked exactly (separating axes, [`mlcp_frame::geom::Obb::overlaps`]) at every
//!   integration step `dt` (default 0.05 s; validated to be at most 0.05 s). At 0.05 s no contact
//!   is skipped while the relative displacement per step (relative speed x dt) stays below the
//!   smallest vehicle dimension (1.9 m), i.e. for relative speeds below 38 m/s.
//! - [`record`]: turns a recorded rollout into a canonical [`mlcp_frame::TrajectoryFrame`].
//! - [`scenario`]: scripted, seeded scenarios with known truth (cut-in collisions, near misses,
//!   safe traffic, ego rear-end collisions).
//!
//! Rollouts are deterministic functions of the config, the scene and the plans; the step loop
//! allocates nothing. Parallelism lives with the callers (rayon over rollouts).

pub mod control;
pub mod curve;
pub mod families;
pub mod record;
pub mod road;
pub mod scenario;
pub mod space;
pub mod tune;
pub mod vehicle;
pub mod world;

pub use control::{EgoParams, LateralParams};
pub use curve::{bend_frame, rigid_frame, CurveConfig};
pub use record::to_frame;
pub use road::Road;
pub use space::BehaviourSpace;
pub use tune::{ActorTune, EgoScript};
pub use vehicle::{VehicleParams, VehicleState};
pub use world::{
    rollout, ActorPlan, Collision, Recorder, RolloutResult, Scene, SimConfig, Start, ADVERSARY,
    EGO, INDEPENDENT,
};
