//! Full ROS 2 message definitions of the mapped types, concatenated with their dependencies the way
//! rosbag2 stores them in MCAP schema records (`ros2msg`): the top-level text, then per dependency
//! (depth-first, each once) a newline, a line of 80 `=`, `MSG: pkg/Type`, and its text.
//!
//! The texts are verbatim copies of the upstream `.msg` files vendored in `../shared/ros2-msgs/`
//! (see its SOURCES.md): ros2/common_interfaces `humble` @ 53761cba (nav_msgs, geometry_msgs,
//! std_msgs, shape_msgs; Apache-2.0), ros2/rcl_interfaces `humble` @ 5e01a28f (builtin_interfaces;
//! Apache-2.0), astuff/astuff_sensor_msgs `master` @ a07119d2 (derived_object_msgs 4.0.0; MIT).
//! They are copied into this file because `include_str!` cannot reach outside the crate.

/// Schema name of the ego odometry type.
pub const ODOMETRY: &str = "nav_msgs/msg/Odometry";
/// Schema name of the object list type.
pub const OBJECT_ARRAY: &str = "derived_object_msgs/msg/ObjectArray";

/// The line rosbag2 puts before each dependency.
pub const SEPARATOR: &str =
    "================================================================================";

/// `nav_msgs/Odometry` (nav_msgs/msg/Odometry.msg), verbatim.
pub const NAV_ODOMETRY: &str = r#"# This represents an estimate of a position and velocity in free space.
# The pose in this message should be specified in the coordinate frame given by header.frame_id
# The twist in this message should be specified in the coordinate frame given by the child_frame_id

# Includes the frame id of the pose parent.
std_msgs/Header header

# Frame id the pose points to. The twist is in this coordinate frame.
string child_frame_id

# Estimated pose that is typically relative to a fixed world frame.
geometry_msgs/PoseWithCovariance pose

# Estimated linear and angular velocity relative to child_frame_id.
geometry_msgs/TwistWithCovariance twist
"#;

/// `std_msgs/Header` (std_msgs/msg/Header.msg), verbatim.
pub const STD_HEADER: &str = r#"# Standard metadata for higher-level stamped data types.
# This is generally used to communicate timestamped data
# in a particular coordinate frame.

# Two-integer timestamp that is expressed as seconds and nanoseconds.
builtin_interfaces/Time stamp

# Transform frame with which this data is associated.
string frame_id
"#;

/// `builtin_interfaces/Time` (builtin_interfaces/msg/Time.msg), verbatim.
pub const BUILTIN_TIME: &str = r#"# This message communicates ROS Time defined here:
# https://design.ros2.org/articles/clock_and_time.html

# The seconds component, valid over all int32 values.
int32 sec

# The nanoseconds component, valid in the range [0, 10e9).
uint32 nanosec
"#;

/// `geometry_msgs/PoseWithCovariance` (geometry_msgs/msg/PoseWithCovariance.msg), verbatim.
pub const GEOMETRY_POSE_WITH_COVARIANCE: &str = r#"# This represents a pose in free space with uncertainty.

Pose pose

# Row-major representation of the 6x6 covariance matrix
# The orientation parameters use a fixed-axis representation.
# In order, the parameters are:
# (x, y, z, rotation about X axis, rotation about Y axis, rotation about Z axis)
float64[36] covariance
"#;

/// `geometry_msgs/Pose` (geometry_msgs/msg/Pose.msg), verbatim.
pub const GEOMETRY_POSE: &str = r#"# A representation of pose in free space, composed of position and orientation.

Point position
Quaternion orientation
"#;

/// `geometry_msgs/Point` (geometry_msgs/msg/Point.msg), verbatim.
pub const GEOMETRY_POINT: &str = r#"# This contains the position of a point in free space
float64 x
float64 y
float64 z
"#;

/// `geometry_msgs/Quaternion` (geometry_msgs/msg/Quaternion.msg), verbatim.
pub const GEOMETRY_QUATERNION: &str = r#"# This represents an orientation in free space in quaternion form.

float64 x 0
float64 y 0
float64 z 0
float64 w 1
"#;

/// `geometry_msgs/TwistWithCovariance` (geometry_msgs/msg/TwistWithCovariance.msg), verbatim.
pub const GEOMETRY_TWIST_WITH_COVARIANCE: &str = r#"# This expresses velocity in free space with uncertainty.

Twist twist

# Row-major representation of the 6x6 covariance matrix
# The orientation parameters use a fixed-axis representation.
# In order, the parameters are:
# (x, y, z, rotation about X axis, rotation about Y axis, rotation about Z axis)
float64[36] covariance
"#;

/// `geometry_msgs/Twist` (geometry_msgs/msg/Twist.msg), verbatim.
pub const GEOMETRY_TWIST: &str = r#"# This expresses velocity in free space broken into its linear and angular parts.

Vector3  linear
Vector3  angular
"#;

/// `geometry_msgs/Vector3` (geometry_msgs/msg/Vector3.msg), verbatim.
pub const GEOMETRY_VECTOR3: &str = r#"# This represents a vector in free space.

# This is semantically different than a point.
# A vector is always anchored at the origin.
# When a transform is applied to a vector, only the rotational component is applied.

float64 x
float64 y
float64 z
"#;

/// `derived_object_msgs/ObjectArray` (derived_object_msgs/msg/ObjectArray.msg), verbatim.
pub const DERIVED_OBJECT_ARRAY: &str = r#"std_msgs/Header header

derived_object_msgs/Object[] objects
"#;

/// `derived_object_msgs/Object` (derived_object_msgs/msg/Object.msg), verbatim.
pub const DERIVED_OBJECT: &str = r#"# This represents a detected or tracked object with reference coordinate frame and timestamp.

std_msgs/Header header

# The id of the object (presumably from the detecting sensor).
uint32 id

# A Detected object is one which has been seen in at least one scan/frame of a sensor.
# A Tracked object is one which has been correlated over multiple scans/frames of a sensor.
# An object which is detected can only be assumed to have valid pose and shape properties.
# An object which is tracked should also be assumed to have valid twist and accel properties.
uint8 detection_level
uint8 OBJECT_DETECTED=0
uint8 OBJECT_TRACKED=1

# A Classified object is one which has been identified as a certain object type.
# Classified objects should have valid classification, classification_certainty, and classification_age properties.
bool object_classified

# The detected position and orientation of the object.
geometry_msgs/Pose pose

# The detected linear and angular velocities of the object.
geometry_msgs/Twist twist

# The detected linear and angular accelerations of the object.
geometry_msgs/Accel accel

# (OPTIONAL) The polygon defining the detection points at the outer edges of the object.
geometry_msgs/Polygon polygon

# A shape conforming to the outer bounding edges of the object.
shape_msgs/SolidPrimitive shape

# The type of classification given to this object.
uint8 classification
uint8 CLASSIFICATION_UNKNOWN=0
uint8 CLASSIFICATION_UNKNOWN_SMALL=1
uint8 CLASSIFICATION_UNKNOWN_MEDIUM=2
uint8 CLASSIFICATION_UNKNOWN_BIG=3
uint8 CLASSIFICATION_PEDESTRIAN=4
uint8 CLASSIFICATION_BIKE=5
uint8 CLASSIFICATION_CAR=6
uint8 CLASSIFICATION_TRUCK=7
uint8 CLASSIFICATION_MOTORCYCLE=8
uint8 CLASSIFICATION_OTHER_VEHICLE=9
uint8 CLASSIFICATION_BARRIER=10
uint8 CLASSIFICATION_SIGN=11

# The certainty of the classification from the originating sensor.
# Higher value indicates greater certainty (MAX=255).
# It is recommended that a native sensor value be scaled to 0-255 for interoperability.
uint8 classification_certainty

# The number of scans/frames from the sensor that this object has been classified as the current classification.
uint32 classification_age
"#;

/// `geometry_msgs/Accel` (geometry_msgs/msg/Accel.msg), verbatim.
pub const GEOMETRY_ACCEL: &str = r#"# This expresses acceleration in free space broken into its linear and angular parts.
Vector3  linear
Vector3  angular
"#;

/// `geometry_msgs/Polygon` (geometry_msgs/msg/Polygon.msg), verbatim.
pub const GEOMETRY_POLYGON: &str = r#"# A specification of a polygon where the first and last points are assumed to be connected

Point32[] points
"#;

/// `geometry_msgs/Point32` (geometry_msgs/msg/Point32.msg), verbatim.
pub const GEOMETRY_POINT32: &str = r#"# This contains the position of a point in free space(with 32 bits of precision).
# It is recommended to use Point wherever possible instead of Point32.
#
# This recommendation is to promote interoperability.
#
# This message is designed to take up less space when sending
# lots of points at once, as in the case of a PointCloud.

float32 x
float32 y
float32 z
"#;

/// `shape_msgs/SolidPrimitive` (shape_msgs/msg/SolidPrimitive.msg), verbatim.
pub const SHAPE_SOLID_PRIMITIVE: &str = r#"# Defines box, sphere, cylinder, cone and prism.
# All shapes are defined to have their bounding boxes centered around 0,0,0.

uint8 BOX=1
uint8 SPHERE=2
uint8 CYLINDER=3
uint8 CONE=4
uint8 PRISM=5

# The type of the shape
uint8 type

# The dimensions of the shape
float64[<=3] dimensions  # At no point will dimensions have a length > 3.

# The meaning of the shape dimensions: each constant defines the index in the 'dimensions' array.

# For type BOX, the X, Y, and Z dimensions are the length of the corresponding sides of the box.
uint8 BOX_X=0
uint8 BOX_Y=1
uint8 BOX_Z=2

# For the SPHERE type, only one component is used, and it gives the radius of the sphere.
uint8 SPHERE_RADIUS=0

# For the CYLINDER and CONE types, the center line is oriented along the Z axis.
# Therefore the CYLINDER_HEIGHT (CONE_HEIGHT) component of dimensions gives the
# height of the cylinder (cone).
# The CYLINDER_RADIUS (CONE_RADIUS) component of dimensions gives the radius of
# the base of the cylinder (cone).
# Cone and cylinder primitives are defined to be circular. The tip of the cone
# is pointing up, along +Z axis.

uint8 CYLINDER_HEIGHT=0
uint8 CYLINDER_RADIUS=1

uint8 CONE_HEIGHT=0
uint8 CONE_RADIUS=1

# For the type PRISM, the center line is oriented along Z axis.
# The PRISM_HEIGHT component of dimensions gives the
# height of the prism.
# The polygon defines the Z axis centered base of the prism.
# The prism is constructed by extruding the base in +Z and -Z
# directions by half of the PRISM_HEIGHT
# Only x and y fields of the points are used in the polygon.
# Points of the polygon are ordered counter-clockwise.

uint8 PRISM_HEIGHT=0
geometry_msgs/Polygon polygon
"#;

/// Dependencies of `nav_msgs/msg/Odometry`, in the order rosbag2 writes them.
pub const ODOMETRY_DEPS: &[(&str, &str)] = &[
    ("std_msgs/Header", STD_HEADER),
    ("builtin_interfaces/Time", BUILTIN_TIME),
    (
        "geometry_msgs/PoseWithCovariance",
        GEOMETRY_POSE_WITH_COVARIANCE,
    ),
    ("geometry_msgs/Pose", GEOMETRY_POSE),
    ("geometry_msgs/Point", GEOMETRY_POINT),
    ("geometry_msgs/Quaternion", GEOMETRY_QUATERNION),
    (
        "geometry_msgs/TwistWithCovariance",
        GEOMETRY_TWIST_WITH_COVARIANCE,
    ),
    ("geometry_msgs/Twist", GEOMETRY_TWIST),
    ("geometry_msgs/Vector3", GEOMETRY_VECTOR3),
];

/// Dependencies of `derived_object_msgs/msg/ObjectArray`, in the order rosbag2 writes them.
pub const OBJECT_ARRAY_DEPS: &[(&str, &str)] = &[
    ("std_msgs/Header", STD_HEADER),
    ("builtin_interfaces/Time", BUILTIN_TIME),
    ("derived_object_msgs/Object", DERIVED_OBJECT),
    ("geometry_msgs/Pose", GEOMETRY_POSE),
    ("geometry_msgs/Point", GEOMETRY_POINT),
    ("geometry_msgs/Quaternion", GEOMETRY_QUATERNION),
    ("geometry_msgs/Twist", GEOMETRY_TWIST),
    ("geometry_msgs/Vector3", GEOMETRY_VECTOR3),
    ("geometry_msgs/Accel", GEOMETRY_ACCEL),
    ("geometry_msgs/Polygon", GEOMETRY_POLYGON),
    ("geometry_msgs/Point32", GEOMETRY_POINT32),
    ("shape_msgs/SolidPrimitive", SHAPE_SOLID_PRIMITIVE),
];

/// Concatenates a definition and its dependencies as rosbag2 does.
pub fn full_text(root: &str, deps: &[(&str, &str)]) -> String {
    let mut s = root.to_string();
    for (name, text) in deps {
        s.push('\n');
        s.push_str(SEPARATOR);
        s.push_str("\nMSG: ");
        s.push_str(name);
        s.push('\n');
        s.push_str(text);
    }
    s
}

/// The full schema text of `nav_msgs/msg/Odometry`.
pub fn odometry_text() -> String {
    full_text(NAV_ODOMETRY, ODOMETRY_DEPS)
}

/// The full schema text of `derived_object_msgs/msg/ObjectArray`.
pub fn object_array_text() -> String {
    full_text(DERIVED_OBJECT_ARRAY, OBJECT_ARRAY_DEPS)
}

#[cfg(test)]
mod tests {
    use super::super::schema::compile_text;
    use super::*;

    #[test]
    fn definitions_compile() {
        let o = compile_text(ODOMETRY, &odometry_text()).unwrap();
        assert_eq!(o.root().name, "nav_msgs/Odometry");
        let names: Vec<&str> = o.root().fields.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["header", "child_frame_id", "pose", "twist"]);
        let a = compile_text(OBJECT_ARRAY, &object_array_text()).unwrap();
        assert_eq!(a.root().name, "derived_object_msgs/ObjectArray");
        assert!(a
            .structs
            .iter()
            .any(|s| s.name == "shape_msgs/SolidPrimitive"));
    }
}
