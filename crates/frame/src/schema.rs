//! The canonical trajectory frame's schema: column names, types, units, and the actor role.
//!
//! One row per actor per sample, SI units, world frame (x forward along the map, y to the left,
//! z up). Rows are kept sorted by (`actor_id`, `t`). See `../shared/formats.md`.

use serde::{Deserialize, Serialize};

/// Seconds since the first sample of the log (f64).
pub const T: &str = "t";
/// Stable id of the actor within the log (u64).
pub const ACTOR_ID: &str = "actor_id";
/// `ego` or `other` (str).
pub const ROLE: &str = "role";
/// Centre of the bounding box, metres, world frame (f64).
pub const X: &str = "x";
/// Centre of the bounding box, metres, world frame, y to the left of x (f64).
pub const Y: &str = "y";
/// Heading of the vehicle's x axis, radians, counter-clockwise from world x (f64).
pub const YAW: &str = "yaw";
/// Velocity of the centre in the world frame, m/s (f64).
pub const VX: &str = "vx";
/// Velocity of the centre in the world frame, m/s (f64).
pub const VY: &str = "vy";
/// Acceleration in the world frame, m/s² (f64).
pub const AX: &str = "ax";
/// Acceleration in the world frame, m/s² (f64).
pub const AY: &str = "ay";
/// Bounding box along the heading, metres (f64).
pub const LENGTH: &str = "length";
/// Bounding box across the heading, metres (f64).
pub const WIDTH: &str = "width";

/// What kind of road user the actor is (str, [`ObjectClass`]); optional on input (`unknown`).
pub const CLASS: &str = "class";

/// The float columns, in canonical order (every column but `actor_id` and `role`).
pub const FLOAT_COLUMNS: [&str; 10] = [T, X, Y, YAW, VX, VY, AX, AY, LENGTH, WIDTH];

/// All columns, in canonical order.
pub const COLUMNS: [&str; 13] = [
    T, ACTOR_ID, ROLE, X, Y, YAW, VX, VY, AX, AY, LENGTH, WIDTH, CLASS,
];

/// Columns a plain table may omit: they are derived (yaw from the velocity, accelerations by
/// finite differences). `role` may be omitted when the ego is named on the command line;
/// `class` is `unknown` when absent.
pub const OPTIONAL_COLUMNS: [&str; 5] = [YAW, AX, AY, ROLE, CLASS];

/// What kind of road user an actor is. An actor's class is the one most of its rows give
/// (a tracker's classification can flicker), `unknown` counting only when no row gives another.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord, Default,
)]
#[serde(rename_all = "lowercase")]
pub enum ObjectClass {
    Car,
    Truck,
    Bus,
    Motorcycle,
    Bicycle,
    Pedestrian,
    #[default]
    Unknown,
}

impl ObjectClass {
    /// Every class, in code order.
    pub const ALL: [ObjectClass; 7] = [
        ObjectClass::Car,
        ObjectClass::Truck,
        ObjectClass::Bus,
        ObjectClass::Motorcycle,
        ObjectClass::Bicycle,
        ObjectClass::Pedestrian,
        ObjectClass::Unknown,
    ];

    /// The classes `scan` covers by default: motor vehicles, and `unknown` (logs whose tracker
    /// gives no classification must still be scanned).
    pub const VEHICLES: [ObjectClass; 5] = [
        ObjectClass::Car,
        ObjectClass::Truck,
        ObjectClass::Bus,
        ObjectClass::Motorcycle,
        ObjectClass::Unknown,
    ];

    /// The string stored in the `class` column.
    pub fn as_str(self) -> &'static str {
        match self {
            ObjectClass::Car => "car",
            ObjectClass::Truck => "truck",
            ObjectClass::Bus => "bus",
            ObjectClass::Motorcycle => "motorcycle",
            ObjectClass::Bicycle => "bicycle",
            ObjectClass::Pedestrian => "pedestrian",
            ObjectClass::Unknown => "unknown",
        }
    }

    /// Parses a class name (case-insensitive; highD's `Car`/`Truck` and a few common synonyms:
    /// `van` → car, `lorry` → truck, `motorbike` → motorcycle, `bike`/`cyclist` → bicycle,
    /// `person` → pedestrian, empty → unknown).
    pub fn parse(s: &str) -> Option<ObjectClass> {
        let s = s.trim().to_ascii_lowercase();
        Some(match s.as_str() {
            "car" | "van" => ObjectClass::Car,
            "truck" | "lorry" => ObjectClass::Truck,
            "bus" => ObjectClass::Bus,
            "motorcycle" | "motorbike" => ObjectClass::Motorcycle,
            "bicycle" | "bike" | "cyclist" => ObjectClass::Bicycle,
            "pedestrian" | "person" => ObjectClass::Pedestrian,
            "unknown" | "" => ObjectClass::Unknown,
            _ => return None,
        })
    }

    /// The class of a `derived_object_msgs/Object.classification` code: 4 pedestrian, 5 bike,
    /// 6 car, 7 truck, 8 motorcycle; unknown (0–3), other vehicle (9), barrier (10), sign (11)
    /// and anything else are `unknown`.
    pub fn from_ros(code: u8) -> ObjectClass {
        match code {
            4 => ObjectClass::Pedestrian,
            5 => ObjectClass::Bicycle,
            6 => ObjectClass::Car,
            7 => ObjectClass::Truck,
            8 => ObjectClass::Motorcycle,
            _ => ObjectClass::Unknown,
        }
    }

    /// A small integer code (the index in [`ObjectClass::ALL`]).
    pub fn code(self) -> usize {
        self as usize
    }
}

impl std::fmt::Display for ObjectClass {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Which vehicle a row belongs to: the one whose log it is, or any other actor.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    /// The vehicle that recorded the log: the system under test.
    Ego,
    /// Any other actor.
    Other,
}

impl Role {
    /// The string stored in the `role` column.
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Ego => "ego",
            Role::Other => "other",
        }
    }

    /// Parses the `role` column's value (case-insensitive).
    pub fn parse(s: &str) -> Option<Role> {
        if s.eq_ignore_ascii_case("ego") {
            Some(Role::Ego)
        } else if s.eq_ignore_ascii_case("other") {
            Some(Role::Other)
        } else {
            None
        }
    }
}

impl std::fmt::Display for Role {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One sample of one actor, all fields known.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    pub t: f64,
    pub actor_id: u64,
    pub role: Role,
    pub x: f64,
    pub y: f64,
    pub yaw: f64,
    pub vx: f64,
    pub vy: f64,
    pub ax: f64,
    pub ay: f64,
    pub length: f64,
    pub width: f64,
}

impl Sample {
    /// The actor's oriented box at this sample.
    pub fn obb(&self) -> crate::geom::Obb {
        crate::geom::Obb::new(self.x, self.y, self.yaw, self.length, self.width)
    }
}

/// One sample as a reader found it: heading and acceleration may be missing and are then
/// derived by [`crate::FrameBuilder`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RawSample {
    pub t: f64,
    pub actor_id: u64,
    pub role: Role,
    pub x: f64,
    pub y: f64,
    pub yaw: Option<f64>,
    pub vx: f64,
    pub vy: f64,
    pub ax: Option<f64>,
    pub ay: Option<f64>,
    pub length: f64,
    pub width: f64,
    pub class: ObjectClass,
}

impl From<Sample> for RawSample {
    fn from(s: Sample) -> Self {
        RawSample {
            t: s.t,
            actor_id: s.actor_id,
            role: s.role,
            x: s.x,
            y: s.y,
            yaw: Some(s.yaw),
            vx: s.vx,
            vy: s.vy,
            ax: Some(s.ax),
            ay: Some(s.ay),
            length: s.length,
            width: s.width,
            class: ObjectClass::Unknown,
        }
    }
}
