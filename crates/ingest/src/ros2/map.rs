//! Mapping of the two ROS 2 message types onto trajectory samples, and back: decoders built from
//! the bag's own schema (through [`Plan`]) and encoders that write the definitions of
//! [`super::msgdefs`].
//!
//! - `nav_msgs/msg/Odometry`: pose in `header.frame_id` (world), twist in `child_frame_id` (the
//!   body frame, REP 105), so world `vx, vy` = R(yaw) · (twist.linear.x, twist.linear.y).
//! - `derived_object_msgs/msg/ObjectArray`: per `Object`, pose, twist and accel in the array's
//!   frame (world); `shape` BOX dimensions are [length, width, height].

use super::cdr::{CdrError, Writer};
use super::plan::{Plan, Request};
use super::schema::{Layout, SchemaError};

/// `shape_msgs/SolidPrimitive` type constants.
pub const SHAPE_BOX: u8 = 1;
pub const SHAPE_SPHERE: u8 = 2;
pub const SHAPE_CYLINDER: u8 = 3;
pub const SHAPE_CONE: u8 = 4;
/// `derived_object_msgs/Object` CLASSIFICATION_CAR.
pub const CLASSIFICATION_CAR: u8 = 6;

/// Yaw (rotation about z) of a quaternion.
#[inline]
pub fn yaw_of(x: f64, y: f64, z: f64, w: f64) -> f64 {
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

/// `header.stamp` in ns since the epoch, `None` when zero (unset).
#[inline]
fn stamp_ns(sec: f64, nanosec: f64) -> Option<i64> {
    if sec == 0.0 && nanosec == 0.0 {
        None
    } else {
        Some(sec as i64 * 1_000_000_000 + nanosec as i64)
    }
}

/// One decoded odometry message, velocities already in the world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OdomSample {
    pub stamp_ns: Option<i64>,
    pub x: f64,
    pub y: f64,
    pub yaw: f64,
    pub vx: f64,
    pub vy: f64,
}

const ODOM_PATHS: [&str; 10] = [
    "header.stamp.sec",
    "header.stamp.nanosec",
    "pose.pose.position.x",
    "pose.pose.position.y",
    "pose.pose.orientation.x",
    "pose.pose.orientation.y",
    "pose.pose.orientation.z",
    "pose.pose.orientation.w",
    "twist.twist.linear.x",
    "twist.twist.linear.y",
];

/// Decodes `nav_msgs/msg/Odometry` messages of one schema.
#[derive(Clone, Debug)]
pub struct OdomDecoder {
    plan: Plan,
    idx: [usize; 10],
    slots: Vec<f64>,
}

fn compile(
    layout: &Layout,
    paths: &[&str],
    optional: &[&str],
    emit: Option<&str>,
) -> Result<(Plan, Vec<Option<usize>>), SchemaError> {
    let reqs: Vec<Request<'_>> = paths
        .iter()
        .map(|p| Request {
            path: p,
            required: true,
        })
        .chain(optional.iter().map(|p| Request {
            path: p,
            required: false,
        }))
        .collect();
    let plan = Plan::compile(layout, &reqs, emit)?;
    let slots = plan.slots.clone();
    Ok((plan, slots))
}

impl OdomDecoder {
    /// Compiles the decoder; fails when the schema lacks a needed field.
    pub fn new(layout: &Layout) -> Result<Self, SchemaError> {
        let (plan, s) = compile(layout, &ODOM_PATHS, &[], None)?;
        let mut idx = [0usize; 10];
        for (k, v) in idx.iter_mut().enumerate() {
            *v = s[k].unwrap_or(0);
        }
        let slots = vec![f64::NAN; plan.n_slots()];
        Ok(OdomDecoder { plan, idx, slots })
    }

    /// Decodes one message (CDR, header included).
    pub fn decode(&mut self, msg: &[u8]) -> Result<OdomSample, CdrError> {
        self.plan.run(msg, &mut self.slots, &mut |_| {})?;
        let g = |k: usize| self.slots[self.idx[k]];
        let yaw = yaw_of(g(4), g(5), g(6), g(7));
        let (bx, by) = (g(8), g(9));
        let (s, c) = yaw.sin_cos();
        Ok(OdomSample {
            stamp_ns: stamp_ns(g(0), g(1)),
            x: g(2),
            y: g(3),
            yaw,
            vx: c * bx - s * by,
            vy: s * bx + c * by,
        })
    }
}

/// One object of an `ObjectArray`, in the world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObjectSample {
    pub id: u32,
    pub x: f64,
    pub y: f64,
    pub yaw: f64,
    pub vx: f64,
    pub vy: f64,
    pub ax: f64,
    pub ay: f64,
    pub shape_type: u8,
    /// `shape.dimensions`, NaN where absent.
    pub dims: [f64; 3],
    /// `classification`, when the schema has it.
    pub classification: Option<u8>,
}

const OBJ_PATHS: [&str; 16] = [
    "header.stamp.sec",
    "header.stamp.nanosec",
    "objects.id",
    "objects.pose.position.x",
    "objects.pose.position.y",
    "objects.pose.orientation.x",
    "objects.pose.orientation.y",
    "objects.pose.orientation.z",
    "objects.pose.orientation.w",
    "objects.twist.linear.x",
    "objects.twist.linear.y",
    "objects.accel.linear.x",
    "objects.accel.linear.y",
    "objects.shape.type",
    "objects.shape.dimensions[0]",
    "objects.shape.dimensions[1]",
];
const OBJ_OPTIONAL: [&str; 2] = ["objects.shape.dimensions[2]", "objects.classification"];

/// Decodes `derived_object_msgs/msg/ObjectArray` messages of one schema.
#[derive(Clone, Debug)]
pub struct ObjectsDecoder {
    plan: Plan,
    idx: [usize; 16],
    opt: [Option<usize>; 2],
    slots: Vec<f64>,
}

impl ObjectsDecoder {
    /// Compiles the decoder; fails when the schema lacks a needed field.
    pub fn new(layout: &Layout) -> Result<Self, SchemaError> {
        let (plan, s) = compile(layout, &OBJ_PATHS, &OBJ_OPTIONAL, Some("objects"))?;
        let mut idx = [0usize; 16];
        for (k, v) in idx.iter_mut().enumerate() {
            *v = s[k].unwrap_or(0);
        }
        let opt = [s[16], s[17]];
        let slots = vec![f64::NAN; plan.n_slots()];
        Ok(ObjectsDecoder {
            plan,
            idx,
            opt,
            slots,
        })
    }

    /// Decodes one message, calling `f(header stamp, object)` per object.
    pub fn decode<F: FnMut(Option<i64>, &ObjectSample)>(
        &mut self,
        msg: &[u8],
        f: &mut F,
    ) -> Result<(), CdrError> {
        let (idx, opt) = (self.idx, self.opt);
        self.plan.run(msg, &mut self.slots, &mut |sl: &[f64]| {
            let g = |k: usize| sl[idx[k]];
            let o = ObjectSample {
                id: g(2) as u32,
                x: g(3),
                y: g(4),
                yaw: yaw_of(g(5), g(6), g(7), g(8)),
                vx: g(9),
                vy: g(10),
                ax: g(11),
                ay: g(12),
                shape_type: g(13) as u8,
                dims: [g(14), g(15), opt[0].map_or(f64::NAN, |i| sl[i])],
                classification: opt[1]
                    .map(|i| sl[i])
                    .filter(|v| !v.is_nan())
                    .map(|v| v as u8),
            };
            f(stamp_ns(g(0), g(1)), &o);
        })
    }
}

// ---------------------------------------------------------------------------------------------
// Encoders (for the writer and tests): the field order of `msgdefs`.

fn time(w: &mut Writer, ns: i64) {
    w.i32(ns.div_euclid(1_000_000_000) as i32);
    w.u32(ns.rem_euclid(1_000_000_000) as u32);
}

fn header(w: &mut Writer, ns: i64, frame_id: &str) {
    time(w, ns);
    w.string(frame_id);
}

fn pose(w: &mut Writer, x: f64, y: f64, yaw: f64) {
    for v in [x, y, 0.0] {
        w.f64(v);
    }
    let (s, c) = (yaw / 2.0).sin_cos();
    for v in [0.0, 0.0, s, c] {
        w.f64(v);
    }
}

fn vec3(w: &mut Writer, x: f64, y: f64, z: f64) {
    w.f64(x);
    w.f64(y);
    w.f64(z);
}

/// What the writer puts into one Odometry message.
#[derive(Clone, Debug)]
pub struct OdomOut<'a> {
    pub stamp_ns: i64,
    pub frame_id: &'a str,
    pub child_frame_id: &'a str,
    pub x: f64,
    pub y: f64,
    pub yaw: f64,
    /// World-frame velocity (rotated into the body frame on writing).
    pub vx: f64,
    pub vy: f64,
    pub yaw_rate: f64,
}

/// Encodes a `nav_msgs/msg/Odometry`.
pub fn encode_odometry(w: &mut Writer, o: &OdomOut<'_>) {
    header(w, o.stamp_ns, o.frame_id);
    w.string(o.child_frame_id);
    pose(w, o.x, o.y, o.yaw);
    for _ in 0..36 {
        w.f64(0.0);
    }
    let (s, c) = o.yaw.sin_cos();
    vec3(w, c * o.vx + s * o.vy, -s * o.vx + c * o.vy, 0.0);
    vec3(w, 0.0, 0.0, o.yaw_rate);
    for _ in 0..36 {
        w.f64(0.0);
    }
}

/// What the writer puts into one Object.
#[derive(Clone, Copy, Debug)]
pub struct ObjectOut {
    pub id: u32,
    pub x: f64,
    pub y: f64,
    pub yaw: f64,
    pub vx: f64,
    pub vy: f64,
    pub ax: f64,
    pub ay: f64,
    pub length: f64,
    pub width: f64,
    pub height: f64,
}

/// Encodes a `derived_object_msgs/msg/ObjectArray`.
pub fn encode_object_array(w: &mut Writer, stamp_ns: i64, frame_id: &str, objects: &[ObjectOut]) {
    header(w, stamp_ns, frame_id);
    w.seq_len(objects.len());
    for o in objects {
        header(w, stamp_ns, frame_id);
        w.u32(o.id);
        w.u8(1); // detection_level: OBJECT_TRACKED
        w.u8(1); // object_classified
        pose(w, o.x, o.y, o.yaw);
        vec3(w, o.vx, o.vy, 0.0);
        vec3(w, 0.0, 0.0, 0.0);
        vec3(w, o.ax, o.ay, 0.0);
        vec3(w, 0.0, 0.0, 0.0);
        w.seq_len(0); // polygon.points
        w.u8(SHAPE_BOX);
        w.seq_len(3);
        w.f64(o.length);
        w.f64(o.width);
        w.f64(o.height);
        w.seq_len(0); // shape.polygon.points
        w.u8(CLASSIFICATION_CAR);
        w.u8(255); // classification_certainty
        w.u32(1); // classification_age
    }
}

#[cfg(test)]
mod tests {
    use super::super::cdr::{decode_value, Value};
    use super::super::msgdefs;
    use super::super::schema::compile_text;
    use super::*;

    #[test]
    fn odometry_round_trip_rotates_twist() {
        let l = compile_text(msgdefs::ODOMETRY, &msgdefs::odometry_text()).unwrap();
        let out = OdomOut {
            stamp_ns: 1_700_000_000_250_000_000,
            frame_id: "map",
            child_frame_id: "ego_vehicle",
            x: 10.0,
            y: -3.0,
            yaw: 2.5,
            vx: -8.0,
            vy: 4.0,
            yaw_rate: 0.1,
        };
        let mut d = OdomDecoder::new(&l).unwrap();
        for le in [true, false] {
            let mut w = Writer::new(le);
            encode_odometry(&mut w, &out);
            let msg = w.into_bytes();
            // The generic decoder agrees that the bytes match the schema.
            let Value::Struct(f) = decode_value(&l, &msg).unwrap() else {
                panic!("struct")
            };
            assert_eq!(f[1], Value::Str("ego_vehicle".into()));
            let s = d.decode(&msg).unwrap();
            assert_eq!(s.stamp_ns, Some(out.stamp_ns));
            assert!((s.yaw - 2.5).abs() < 1e-12);
            assert!((s.vx + 8.0).abs() < 1e-12 && (s.vy - 4.0).abs() < 1e-12);
        }
    }

    #[test]
    fn object_array_round_trip() {
        let l = compile_text(msgdefs::OBJECT_ARRAY, &msgdefs::object_array_text()).unwrap();
        let o = ObjectOut {
            id: 42,
            x: 1.0,
            y: 2.0,
            yaw: -0.5,
            vx: 3.0,
            vy: 4.0,
            ax: 0.5,
            ay: -0.25,
            length: 4.5,
            width: 1.8,
            height: 1.5,
        };
        let mut w = Writer::new(true);
        encode_object_array(&mut w, 5, "map", &[o, ObjectOut { id: 7, ..o }]);
        let msg = w.into_bytes();
        decode_value(&l, &msg).unwrap();
        let mut d = ObjectsDecoder::new(&l).unwrap();
        let mut got = Vec::new();
        d.decode(&msg, &mut |t, s| got.push((t, *s))).unwrap();
        assert_eq!(got.len(), 2);
        assert_eq!(got[0].0, Some(5));
        let s = got[1].1;
        assert_eq!(s.id, 7);
        assert_eq!(
            (s.x, s.y, s.vx, s.vy, s.ax, s.ay),
            (1.0, 2.0, 3.0, 4.0, 0.5, -0.25)
        );
        assert!((s.yaw + 0.5).abs() < 1e-12);
        assert_eq!(s.dims, [4.5, 1.8, 1.5]);
        assert_eq!(s.classification, Some(CLASSIFICATION_CAR));
    }
}
