//! ROS 2 message handling without a ROS install: the ros2msg schema parser ([`schema`]) and its
//! compiled [`layout`], CDR reading and writing ([`cdr`]) with a generic [`value`] codec, the fast
//! field-extraction plans ([`plan`]), the mapping of Odometry / ObjectArray onto trajectory
//! samples ([`map`]), the full message definitions the writer stores ([`msgdefs`]), the bag
//! writer ([`bag_writer`]), MCAP container checks ([`container`]) and synthetic traffic for
//! round trips and benchmarks ([`synth`]); the generic record walk ([`records`]) and the
//! description of any MCAP file ([`describe`]), every message as JSON ([`dump`]), with service
//! events ([`srv_event`]).

pub mod bag_writer;
pub mod cdr;
pub mod chunks;
pub mod container;
pub mod describe;
pub mod dump;
pub mod layout;
pub mod map;
pub mod msgdefs;
pub mod part;
pub mod plan;
pub mod records;
pub mod schema;
pub mod srv_event;
pub mod synth;
pub mod value;

/// Actor id of the ego when the bag does not say.
pub const DEFAULT_EGO_ID: u64 = 0;
/// Ego bounding box length (m) when the bag does not say: Odometry has no dimensions.
pub const DEFAULT_EGO_LENGTH: f64 = 4.7;
/// Ego bounding box width (m) when the bag does not say.
pub const DEFAULT_EGO_WIDTH: f64 = 1.9;
/// Name of the MCAP metadata record with the ego's id and size (keys below).
pub const METADATA_NAME: &str = "mlcp_audit.ego";
/// Metadata keys.
pub const META_EGO_ID: &str = "actor_id";
pub const META_EGO_LENGTH: &str = "length";
pub const META_EGO_WIDTH: &str = "width";
