//! The ONE place that knows the wire layout of every message the node uses.
//!
//! Each type here is a plain Rust struct whose fields follow the `.msg`
//! definition field for field (name, type, order), so that serde + the CDR
//! serializer RustDDS uses (`cdr-encoding`) produce exactly the bytes a ROS 2
//! C/C++/Python node does. Every type implements [`RosMessage`], which carries
//!
//! - its ROS type name ([`RosMessage::TYPE_NAME`], e.g. `sensor_msgs/msg/JointState`),
//! - its `.msg` text ([`RosMessage::DEFINITION`]; the ROS 2 Kilted text for the
//!   standard types, the files of `msg/bfp_interfaces/` for ours),
//! - its field list ([`MsgDescription::fields`], as written in the `.msg`),
//!   which `tests/interfaces_match_msg_files.rs` checks against the `.msg`
//!   files and against the CDR bytes.
//!
//! [`schema_text`] builds the `ros2msg` schema text rosbag2 stores in MCAP
//! files: the type's text, then each dependency once (depth first, in the
//! order rosbag2 uses), each after a line of 80 `=` and a `MSG: pkg/Type` line.
//!
//! [`to_cdr`] / [`from_cdr`] convert to and from a CDR payload with its
//! 4-byte encapsulation header (what MCAP and `rclpy.serialization` hold).

use std::fmt::Debug;

use ros2_client::{Message, MessageTypeName, ServiceTypeName};
use serde::{de::DeserializeOwned, Deserialize, Serialize};

// ------------------------------------------------------------------ metadata

/// One field of a message, as written in its `.msg` file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Field {
    /// Field name (`position`).
    pub name: &'static str,
    /// Field type as written in the `.msg` (`float64[]`, `std_msgs/Header`,
    /// `KeyValue[]`: relative names are in the message's own package).
    pub ty: &'static str,
}

/// One named constant of a message (`uint8 OK=0`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Constant {
    pub ty: &'static str,
    pub name: &'static str,
    /// The value as written in the `.msg`.
    pub value: &'static str,
}

/// Everything known about one message type's layout.
#[derive(Clone, Copy, Debug)]
pub struct MsgDescription {
    /// Full ROS type name, `pkg/msg/Type` (`pkg/srv/Type_Request` for a
    /// service's request).
    pub type_name: &'static str,
    /// The `.msg` text (for a service part: its half of the `.srv`).
    pub definition: &'static str,
    /// Fields in wire order.
    pub fields: &'static [Field],
    /// Named constants, in the order of the `.msg`.
    pub constants: &'static [Constant],
}

const fn f(name: &'static str, ty: &'static str) -> Field {
    Field { name, ty }
}

const fn c(ty: &'static str, name: &'static str, value: &'static str) -> Constant {
    Constant { ty, name, value }
}

/// The primitive types of the ROS 2 `.msg` language.
pub const PRIMITIVE_TYPES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring",
];

/// The element type of a field type: `float64[]` -> `float64`,
/// `string<=10` -> `string`, `KeyValue[3]` -> `KeyValue`.
pub fn base_type(ty: &str) -> &str {
    let t = ty.split('[').next().unwrap_or(ty);
    t.split("<=").next().unwrap_or(t)
}

/// True for the primitive element types (`float64`, `string`, ...).
pub fn is_primitive(ty: &str) -> bool {
    PRIMITIVE_TYPES.contains(&base_type(ty))
}

impl MsgDescription {
    /// `sensor_msgs` of `sensor_msgs/msg/JointState`.
    pub fn package(&self) -> &'static str {
        self.type_name.split('/').next().unwrap_or("")
    }

    /// `JointState` of `sensor_msgs/msg/JointState`.
    pub fn name(&self) -> &'static str {
        self.type_name.rsplit('/').next().unwrap_or("")
    }

    /// `pkg/Type`, the form `.msg` files and MCAP schema headers use.
    pub fn short_name(&self) -> String {
        format!("{}/{}", self.package(), self.name())
    }

    /// Direct non-primitive dependencies as `pkg/Type`, relative names
    /// resolved in this message's package, each once, sorted (rosbag2 keeps
    /// them in a `std::set`).
    pub fn dependencies(&self) -> Vec<String> {
        let mut deps: Vec<String> = self
            .fields
            .iter()
            .filter(|fl| !is_primitive(fl.ty))
            .map(|fl| {
                let b = base_type(fl.ty);
                if b.contains('/') {
                    b.to_string()
                } else {
                    format!("{}/{}", self.package(), b)
                }
            })
            .collect();
        deps.sort();
        deps.dedup();
        deps
    }
}

/// A ROS 2 message type with a known layout.
pub trait RosMessage:
    Message + Clone + Debug + PartialEq + Default + Send + Sync + 'static
{
    /// Type name, `.msg` text, fields and constants.
    const DESCRIPTION: MsgDescription;
    /// The ROS type name, e.g. `sensor_msgs/msg/JointState`.
    const TYPE_NAME: &'static str = Self::DESCRIPTION.type_name;
    /// The `.msg` definition text.
    const DEFINITION: &'static str = Self::DESCRIPTION.definition;

    /// The type name in the form ros2-client wants for a topic.
    fn message_type_name() -> MessageTypeName {
        let d = Self::DESCRIPTION;
        MessageTypeName::new(d.package(), d.name())
    }

    /// The `ros2msg` schema text with all dependencies (see [`schema_text`]).
    fn schema_text() -> String {
        schema_text(Self::TYPE_NAME).expect("every RosMessage is in ALL_MESSAGES")
    }
}

/// Every message of this module can be recorded (the MCAP layer asks the
/// type for its name, schema and bytes; it knows no ROS type itself).
impl<M: RosMessage + Serialize> crate::record::Recordable for M {
    const TYPE_NAME: &'static str = <M as RosMessage>::TYPE_NAME;

    fn schema() -> String {
        <M as RosMessage>::schema_text()
    }

    fn cdr(&self) -> Result<Vec<u8>, String> {
        to_cdr(self).map_err(|e| e.to_string())
    }

    fn type_hash() -> Option<&'static str> {
        type_hash(<M as RosMessage>::TYPE_NAME)
    }
}

/// A ROS 2 service type: its request and response messages and its name.
pub trait RosService {
    type Request: RosMessage;
    type Response: RosMessage;
    /// `pkg/srv/Type`.
    const TYPE_NAME: &'static str;

    /// The type name in the form ros2-client wants for a service.
    fn service_type_name() -> ServiceTypeName {
        let mut parts = Self::TYPE_NAME.split('/');
        let pkg = parts.next().unwrap_or("");
        let name = Self::TYPE_NAME.rsplit('/').next().unwrap_or("");
        ServiceTypeName::new(pkg, name)
    }
}

macro_rules! ros_message {
    ($ty:ty, $name:expr, $def:expr, [$($fname:ident : $fty:expr),* $(,)?], [$($cty:expr, $cname:expr, $cval:expr);* $(;)?]) => {
        impl Message for $ty {}
        impl RosMessage for $ty {
            const DESCRIPTION: MsgDescription = MsgDescription {
                type_name: $name,
                definition: $def,
                fields: &[$(f(stringify!($fname), $fty)),*],
                constants: &[$(c($cty, $cname, $cval)),*],
            };
        }
    };
}

// ------------------------------------------------------------------ CDR

/// The encapsulation header of a little-endian plain-CDR payload.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Error of a CDR conversion.
pub type CdrError = rustdds::serialization::Error;

/// The CDR body (no encapsulation header) of `value`, little endian: what
/// RustDDS puts after the header on the wire.
pub fn to_cdr_body<T: Serialize>(value: &T) -> Result<Vec<u8>, CdrError> {
    let mut buf = Vec::with_capacity(64);
    rustdds::serialization::to_writer_with_rep_id(
        &mut buf,
        value,
        rustdds::RepresentationIdentifier::CDR_LE,
    )?;
    Ok(buf)
}

/// A full CDR payload: the 4-byte header `00 01 00 00`, then the body.
pub fn to_cdr<T: Serialize>(value: &T) -> Result<Vec<u8>, CdrError> {
    let mut buf = Vec::with_capacity(64);
    buf.extend_from_slice(&CDR_LE_HEADER);
    rustdds::serialization::to_writer_with_rep_id(
        &mut buf,
        value,
        rustdds::RepresentationIdentifier::CDR_LE,
    )?;
    Ok(buf)
}

/// Decodes a full CDR payload (header + body, either byte order). Trailing
/// bytes after the value (alignment padding some writers add) are ignored.
pub fn from_cdr<T: DeserializeOwned>(payload: &[u8]) -> Result<T, CdrError> {
    if payload.len() < 4 {
        return Err(serde::de::Error::custom(
            "CDR payload shorter than its 4-byte header",
        ));
    }
    let rep = match [payload[0], payload[1]] {
        [0x00, 0x01] => rustdds::RepresentationIdentifier::CDR_LE,
        [0x00, 0x00] => rustdds::RepresentationIdentifier::CDR_BE,
        other => {
            return Err(serde::de::Error::custom(format!(
                "unsupported CDR representation {other:02x?} (only plain CDR LE/BE)"
            )))
        }
    };
    let (value, _) = rustdds::serialization::deserialize_from_cdr_with_rep_id(&payload[4..], rep)?;
    Ok(value)
}

// ------------------------------------------------------------------ definitions

/// `builtin_interfaces/msg/Time` as installed by the ROS 2 Kilted wheel `ros-builtin-interfaces`.
pub const TIME_MSG: &str = r#"# This message communicates ROS Time defined here:
# https://design.ros2.org/articles/clock_and_time.html

# The seconds component, valid over all int32 values.
int32 sec

# The nanoseconds component, valid in the range [0, 1e9).
uint32 nanosec
"#;

/// `std_msgs/msg/Header` as installed by the ROS 2 Kilted wheel `ros-std-msgs`.
pub const HEADER_MSG: &str = r#"# Standard metadata for higher-level stamped data types.
# This is generally used to communicate timestamped data
# in a particular coordinate frame.

# Two-integer timestamp that is expressed as seconds and nanoseconds.
builtin_interfaces/Time stamp

# Transform frame with which this data is associated.
string frame_id
"#;

/// `sensor_msgs/msg/JointState` as installed by the ROS 2 Kilted wheel `ros-sensor-msgs`.
pub const JOINT_STATE_MSG: &str = r#"# This is a message that holds data to describe the state of a set of torque controlled joints.
#
# The state of each joint (revolute or prismatic) is defined by:
#  * the position of the joint (rad or m),
#  * the velocity of the joint (rad/s or m/s) and
#  * the effort that is applied in the joint (Nm or N).
#
# Each joint is uniquely identified by its name
# The header specifies the time at which the joint states were recorded. All the joint states
# in one message have to be recorded at the same time.
#
# This message consists of a multiple arrays, one for each part of the joint state.
# The goal is to make each of the fields optional. When e.g. your joints have no
# effort associated with them, you can leave the effort array empty.
#
# All arrays in this message should have the same size, or be empty.
# This is the only way to uniquely associate the joint name with the correct
# states.

std_msgs/Header header

string[] name
float64[] position
float64[] velocity
float64[] effort
"#;

/// `sensor_msgs/msg/FluidPressure` as installed by the ROS 2 Kilted wheel `ros-sensor-msgs`.
pub const FLUID_PRESSURE_MSG: &str = r#"# Single pressure reading.  This message is appropriate for measuring the
# pressure inside of a fluid (air, water, etc).  This also includes
# atmospheric or barometric pressure.
#
# This message is not appropriate for force/pressure contact sensors.

std_msgs/Header header # timestamp of the measurement
                             # frame_id is the location of the pressure sensor

float64 fluid_pressure       # Absolute pressure reading in Pascals.

float64 variance             # 0 is interpreted as variance unknown
"#;

/// `geometry_msgs/msg/Vector3` as installed by the ROS 2 Kilted wheel `ros-geometry-msgs`.
pub const VECTOR3_MSG: &str = r#"# This represents a vector in free space.

# This is semantically different than a point.
# A vector is always anchored at the origin.
# When a transform is applied to a vector, only the rotational component is applied.

float64 x
float64 y
float64 z
"#;

/// `geometry_msgs/msg/Wrench` as installed by the ROS 2 Kilted wheel `ros-geometry-msgs`.
pub const WRENCH_MSG: &str = r#"# This represents force in free space, separated into its linear and angular parts.

Vector3  force
Vector3  torque
"#;

/// `geometry_msgs/msg/WrenchStamped` as installed by the ROS 2 Kilted wheel `ros-geometry-msgs`.
pub const WRENCH_STAMPED_MSG: &str = r#"# A wrench with reference coordinate frame and timestamp

std_msgs/Header header
Wrench wrench
"#;

/// `diagnostic_msgs/msg/KeyValue` as installed by the ROS 2 Kilted wheel `ros-diagnostic-msgs`.
pub const KEY_VALUE_MSG: &str = r#"# What to label this value when viewing.
string key
# A value to track over time.
string value
"#;

/// `diagnostic_msgs/msg/DiagnosticStatus` as installed by the ROS 2 Kilted wheel `ros-diagnostic-msgs`.
pub const DIAGNOSTIC_STATUS_MSG: &str = r#"# This message holds the status of an individual component of the robot.

# Possible levels of operations.
byte OK=0
byte WARN=1
byte ERROR=2
byte STALE=3

# Level of operation enumerated above.
byte level
# A description of the test/component reporting.
string name
# A description of the status.
string message
# A hardware unique string.
string hardware_id
# An array of values associated with the status.
KeyValue[] values

"#;

/// `diagnostic_msgs/msg/DiagnosticArray` as installed by the ROS 2 Kilted wheel `ros-diagnostic-msgs`.
pub const DIAGNOSTIC_ARRAY_MSG: &str = r#"# This message is used to send diagnostic information about the state of the robot.
std_msgs/Header header # for timestamp
DiagnosticStatus[] status # an array of components being reported on
"#;

/// `rcl_interfaces/msg/ParameterValue` as installed by the ROS 2 Kilted wheel `ros-rcl-interfaces`.
pub const PARAMETER_VALUE_MSG: &str = r#"# Used to determine which of the next *_value fields are set.
# ParameterType.PARAMETER_NOT_SET indicates that the parameter was not set
# (if gotten) or is uninitialized.
# Values are enumerated in `ParameterType.msg`.

# The type of this parameter, which corresponds to the appropriate field below.
uint8 type

# "Variant" style storage of the parameter value. Only the value corresponding
# the type field will have valid information.

# Boolean value, can be either true or false.
bool bool_value

# Integer value ranging from -9,223,372,036,854,775,808 to
# 9,223,372,036,854,775,807.
int64 integer_value

# A double precision floating point value following IEEE 754.
float64 double_value

# A textual value with no practical length limit.
string string_value

# An array of bytes, used for non-textual information.
byte[] byte_array_value

# An array of boolean values.
bool[] bool_array_value

# An array of 64-bit integer values.
int64[] integer_array_value

# An array of 64-bit floating point values.
float64[] double_array_value

# An array of string values.
string[] string_array_value
"#;

/// `rcl_interfaces/msg/Parameter` as installed by the ROS 2 Kilted wheel `ros-rcl-interfaces`.
pub const PARAMETER_MSG: &str = r#"# This is the message to communicate a parameter. It is an open struct with an enum in
# the descriptor to select which value is active.

# The full name of the parameter.
string name

# The parameter's value which can be one of several types, see
# `ParameterValue.msg` and `ParameterType.msg`.
ParameterValue value
"#;

/// `rcl_interfaces/msg/ParameterEvent` as installed by the ROS 2 Kilted wheel `ros-rcl-interfaces`.
pub const PARAMETER_EVENT_MSG: &str = r#"# This message contains a parameter event.
# Because the parameter event was an atomic update, a specific parameter name
# can only be in one of the three sets.

# The time stamp when this parameter event occurred.
builtin_interfaces/Time stamp

# Fully qualified ROS path to node.
string node

# New parameters that have been set for this node.
Parameter[] new_parameters

# Parameters that have been changed during this event.
Parameter[] changed_parameters

# Parameters that have been deleted during this event.
Parameter[] deleted_parameters
"#;

/// `bfp_interfaces/msg/ForceEstimate`: the file `msg/bfp_interfaces/msg/ForceEstimate.msg`.
pub const FORCE_ESTIMATE_MSG: &str = include_str!("../../msg/bfp_interfaces/msg/ForceEstimate.msg");

/// `bfp_interfaces/msg/ContactEvent`: the file `msg/bfp_interfaces/msg/ContactEvent.msg`.
pub const CONTACT_EVENT_MSG: &str = include_str!("../../msg/bfp_interfaces/msg/ContactEvent.msg");

/// `bfp_interfaces/msg/Stiffness`: the file `msg/bfp_interfaces/msg/Stiffness.msg`.
pub const STIFFNESS_MSG: &str = include_str!("../../msg/bfp_interfaces/msg/Stiffness.msg");

/// `bfp_interfaces/srv/RecomputeStiffness`: the file `msg/bfp_interfaces/srv/RecomputeStiffness.srv`.
pub const RECOMPUTE_STIFFNESS_SRV: &str =
    include_str!("../../msg/bfp_interfaces/srv/RecomputeStiffness.srv");

/// The request half of `RecomputeStiffness.srv` (the text before `---`).
pub const RECOMPUTE_STIFFNESS_REQUEST_MSG: &str = srv_part(RECOMPUTE_STIFFNESS_SRV, false);

/// The response half of `RecomputeStiffness.srv` (the text after `---`).
pub const RECOMPUTE_STIFFNESS_RESPONSE_MSG: &str = srv_part(RECOMPUTE_STIFFNESS_SRV, true);

/// One half of a `.srv` text, split at its `---` line, at compile time.
const fn srv_part(srv: &'static str, response: bool) -> &'static str {
    let b = srv.as_bytes();
    let mut i = 0;
    while i + 3 <= b.len() {
        let at_line_start = i == 0 || b[i - 1] == b'\n';
        let line_ends = i + 3 == b.len() || b[i + 3] == b'\n';
        if at_line_start && line_ends && b[i] == b'-' && b[i + 1] == b'-' && b[i + 2] == b'-' {
            let (head, tail) = b.split_at(i);
            let part = if response {
                tail.split_at(if i + 3 < b.len() { 4 } else { 3 }).1
            } else {
                head
            };
            return match core::str::from_utf8(part) {
                Ok(text) => text,
                Err(_) => panic!("a .srv half is not UTF-8"),
            };
        }
        i += 1;
    }
    panic!("a .srv text without a --- line")
}

// ------------------------------------------------------------------ builtin_interfaces, std_msgs

/// `builtin_interfaces/msg/Time`: seconds and nanoseconds since the Unix epoch.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
)]
pub struct Time {
    pub sec: i32,
    /// In `[0, 1e9)`.
    pub nanosec: u32,
}
ros_message!(Time, "builtin_interfaces/msg/Time", TIME_MSG, [sec: "int32", nanosec: "uint32"], []);

impl Time {
    pub const ZERO: Time = Time { sec: 0, nanosec: 0 };

    /// From nanoseconds since the epoch; `nanosec` stays in `[0, 1e9)` also
    /// for negative times, seconds saturate at the `i32` range.
    pub fn from_nanos(nanos: i64) -> Time {
        let sec = nanos.div_euclid(1_000_000_000);
        let nanosec = nanos.rem_euclid(1_000_000_000) as u32;
        if sec > i32::MAX as i64 {
            Time {
                sec: i32::MAX,
                nanosec: 999_999_999,
            }
        } else if sec < i32::MIN as i64 {
            Time {
                sec: i32::MIN,
                nanosec: 0,
            }
        } else {
            Time {
                sec: sec as i32,
                nanosec,
            }
        }
    }

    /// Nanoseconds since the epoch.
    pub fn to_nanos(self) -> i64 {
        self.sec as i64 * 1_000_000_000 + self.nanosec as i64
    }

    /// Seconds since the epoch as a float.
    pub fn to_secs_f64(self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }

    /// The system clock now.
    pub fn now() -> Time {
        match std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH) {
            Ok(d) => Time::from_nanos(i64::try_from(d.as_nanos()).unwrap_or(i64::MAX)),
            Err(e) => Time::from_nanos(-i64::try_from(e.duration().as_nanos()).unwrap_or(i64::MAX)),
        }
    }
}

impl From<ros2_client::ROSTime> for Time {
    fn from(t: ros2_client::ROSTime) -> Time {
        Time::from_nanos(t.to_nanos())
    }
}

impl From<Time> for ros2_client::ROSTime {
    fn from(t: Time) -> ros2_client::ROSTime {
        ros2_client::ROSTime::from_nanos(t.to_nanos())
    }
}

impl From<ros2_client::builtin_interfaces::Time> for Time {
    fn from(t: ros2_client::builtin_interfaces::Time) -> Time {
        Time::from_nanos(t.to_nanos())
    }
}

impl From<Time> for ros2_client::builtin_interfaces::Time {
    fn from(t: Time) -> ros2_client::builtin_interfaces::Time {
        ros2_client::builtin_interfaces::Time::from_nanos(t.to_nanos())
    }
}

/// `std_msgs/msg/Header`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}
ros_message!(Header, "std_msgs/msg/Header", HEADER_MSG,
    [stamp: "builtin_interfaces/Time", frame_id: "string"], []);

impl Header {
    pub fn new(stamp: Time, frame_id: impl Into<String>) -> Header {
        Header {
            stamp,
            frame_id: frame_id.into(),
        }
    }
}

// ------------------------------------------------------------------ sensor_msgs

/// `sensor_msgs/msg/JointState`: the piezo input (`position` in m).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    pub header: Header,
    pub name: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub effort: Vec<f64>,
}
ros_message!(JointState, "sensor_msgs/msg/JointState", JOINT_STATE_MSG,
    [header: "std_msgs/Header", name: "string[]", position: "float64[]",
     velocity: "float64[]", effort: "float64[]"], []);

/// `sensor_msgs/msg/FluidPressure`: the pipette pressure input (Pa).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FluidPressure {
    pub header: Header,
    /// Pa (defined as absolute; the node subtracts `pressure_offset`).
    pub fluid_pressure: f64,
    /// 0 = unknown.
    pub variance: f64,
}
ros_message!(FluidPressure, "sensor_msgs/msg/FluidPressure", FLUID_PRESSURE_MSG,
    [header: "std_msgs/Header", fluid_pressure: "float64", variance: "float64"], []);

// ------------------------------------------------------------------ geometry_msgs

/// `geometry_msgs/msg/Vector3`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}
ros_message!(Vector3, "geometry_msgs/msg/Vector3", VECTOR3_MSG,
    [x: "float64", y: "float64", z: "float64"], []);

/// `geometry_msgs/msg/Wrench`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Wrench {
    pub force: Vector3,
    pub torque: Vector3,
}
ros_message!(Wrench, "geometry_msgs/msg/Wrench", WRENCH_MSG,
    [force: "Vector3", torque: "Vector3"], []);

/// `geometry_msgs/msg/WrenchStamped`: the `force/wrench` mirror (force.z = axial force, N).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct WrenchStamped {
    pub header: Header,
    pub wrench: Wrench,
}
ros_message!(WrenchStamped, "geometry_msgs/msg/WrenchStamped", WRENCH_STAMPED_MSG,
    [header: "std_msgs/Header", wrench: "Wrench"], []);

impl WrenchStamped {
    /// The mirror of an axial force (N): force.z, nothing else.
    pub fn axial(header: Header, force: f64) -> WrenchStamped {
        WrenchStamped {
            header,
            wrench: Wrench {
                force: Vector3 {
                    x: 0.0,
                    y: 0.0,
                    z: force,
                },
                torque: Vector3::default(),
            },
        }
    }
}

// ------------------------------------------------------------------ diagnostic_msgs

/// `diagnostic_msgs/msg/KeyValue`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct KeyValue {
    pub key: String,
    pub value: String,
}
ros_message!(KeyValue, "diagnostic_msgs/msg/KeyValue", KEY_VALUE_MSG,
    [key: "string", value: "string"], []);

impl KeyValue {
    pub fn new(key: impl Into<String>, value: impl ToString) -> KeyValue {
        KeyValue {
            key: key.into(),
            value: value.to_string(),
        }
    }
}

/// `diagnostic_msgs/msg/DiagnosticStatus`; `level` is a `byte` (u8 on the
/// wire), one of [`DiagnosticStatus::OK`] .. [`DiagnosticStatus::STALE`].
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    pub level: u8,
    pub name: String,
    pub message: String,
    pub hardware_id: String,
    pub values: Vec<KeyValue>,
}
ros_message!(DiagnosticStatus, "diagnostic_msgs/msg/DiagnosticStatus", DIAGNOSTIC_STATUS_MSG,
    [level: "byte", name: "string", message: "string", hardware_id: "string",
     values: "KeyValue[]"],
    ["byte", "OK", "0"; "byte", "WARN", "1"; "byte", "ERROR", "2"; "byte", "STALE", "3"]);

impl DiagnosticStatus {
    pub const OK: u8 = 0;
    pub const WARN: u8 = 1;
    pub const ERROR: u8 = 2;
    pub const STALE: u8 = 3;
}

/// `diagnostic_msgs/msg/DiagnosticArray`: what `/diagnostics` carries.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct DiagnosticArray {
    pub header: Header,
    pub status: Vec<DiagnosticStatus>,
}
ros_message!(DiagnosticArray, "diagnostic_msgs/msg/DiagnosticArray", DIAGNOSTIC_ARRAY_MSG,
    [header: "std_msgs/Header", status: "DiagnosticStatus[]"], []);

// ------------------------------------------------------------------ bfp_interfaces

/// `bfp_interfaces/msg/ForceEstimate`: one estimate per piezo sample (SI units;
/// see `msg/bfp_interfaces/msg/ForceEstimate.msg` for each field).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ForceEstimate {
    pub header: Header,
    pub deflection: f64,
    pub force: f64,
    pub contact_radius: f64,
    pub stiffness: f64,
    pub tension: f64,
    pub curvature_radius: f64,
    pub projection_length: f64,
    pub pressure: f64,
    pub tier: String,
    pub error_bound: f64,
    pub force_error: f64,
    /// Calibration uncertainty (N, 1 sigma; NaN without `*_sigma` keys):
    /// systematic, never mixed with `force_error`.
    pub force_uncertainty: f64,
    pub valid: bool,
    /// One of [`ForceEstimate::OK`] .. [`ForceEstimate::BAD_INPUT`].
    pub status: u8,
    pub message: String,
}
ros_message!(ForceEstimate, "bfp_interfaces/msg/ForceEstimate", FORCE_ESTIMATE_MSG,
    [header: "std_msgs/Header", deflection: "float64", force: "float64",
     contact_radius: "float64", stiffness: "float64", tension: "float64",
     curvature_radius: "float64", projection_length: "float64", pressure: "float64",
     tier: "string", error_bound: "float64", force_error: "float64",
     force_uncertainty: "float64", valid: "bool", status: "uint8", message: "string"],
    ["uint8", "OK", "0"; "uint8", "PAST_FORCE_MAXIMUM", "1"; "uint8", "TIER_FALLBACK", "2";
     "uint8", "NO_PRESSURE_YET", "3"; "uint8", "NO_SOLUTION", "4"; "uint8", "BAD_INPUT", "5"]);

impl ForceEstimate {
    pub const OK: u8 = 0;
    pub const PAST_FORCE_MAXIMUM: u8 = 1;
    pub const TIER_FALLBACK: u8 = 2;
    pub const NO_PRESSURE_YET: u8 = 3;
    pub const NO_SOLUTION: u8 = 4;
    pub const BAD_INPUT: u8 = 5;
}

/// `bfp_interfaces/msg/Stiffness`: the calibration at one pressure.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Stiffness {
    pub header: Header,
    pub pressure: f64,
    pub k_eq29: f64,
    /// N/m, 1 sigma; NaN without `*_sigma` keys.
    pub k_eq29_uncertainty: f64,
    pub k_eq30: f64,
    pub k_evans: f64,
    pub tension: f64,
    pub cell_radius: f64,
    pub projection_length: f64,
    pub linear_range: f64,
    pub force_maximum: f64,
    pub force_minimum: f64,
}
ros_message!(Stiffness, "bfp_interfaces/msg/Stiffness", STIFFNESS_MSG,
    [header: "std_msgs/Header", pressure: "float64", k_eq29: "float64",
     k_eq29_uncertainty: "float64", k_eq30: "float64", k_evans: "float64", tension: "float64", cell_radius: "float64",
     projection_length: "float64", linear_range: "float64", force_maximum: "float64",
     force_minimum: "float64"], []);

/// `bfp_interfaces/msg/ContactEvent`: one contact cycle (SI; NaN, or a zero
/// stamp, where a value does not apply; see the `.msg` for each field).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactEvent {
    pub header: Header,
    pub cycle: u32,
    pub contact_start: Time,
    pub contact_end: Time,
    pub contact_duration: f64,
    pub compressive_force: f64,
    pub compressive_force_error: f64,
    pub compressive_force_uncertainty: f64,
    pub contact_radius: f64,
    pub bond: bool,
    pub rupture_stamp: Time,
    pub rupture_force: f64,
    pub rupture_force_error: f64,
    pub rupture_force_uncertainty: f64,
    pub loading_rate: f64,
    pub loading_rate_error: f64,
    pub clamp_force: f64,
    pub clamp_force_error: f64,
    pub clamp_force_uncertainty: f64,
    pub lifetime: f64,
    pub noise: f64,
    pub baseline: f64,
    pub samples: u32,
    pub invalid_samples: u32,
}
ros_message!(ContactEvent, "bfp_interfaces/msg/ContactEvent", CONTACT_EVENT_MSG,
    [header: "std_msgs/Header", cycle: "uint32", contact_start: "builtin_interfaces/Time",
     contact_end: "builtin_interfaces/Time", contact_duration: "float64",
     compressive_force: "float64", compressive_force_error: "float64",
     compressive_force_uncertainty: "float64", contact_radius: "float64", bond: "bool",
     rupture_stamp: "builtin_interfaces/Time", rupture_force: "float64",
     rupture_force_error: "float64", rupture_force_uncertainty: "float64",
     loading_rate: "float64", loading_rate_error: "float64", clamp_force: "float64",
     clamp_force_error: "float64", clamp_force_uncertainty: "float64", lifetime: "float64", noise: "float64", baseline: "float64", samples: "uint32",
     invalid_samples: "uint32"], []);

/// Request of `bfp_interfaces/srv/RecomputeStiffness`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RecomputeStiffnessRequest {
    /// Pa; 0 or NaN = the latest measured pressure.
    pub pressure: f64,
}
ros_message!(RecomputeStiffnessRequest, "bfp_interfaces/srv/RecomputeStiffness_Request",
    RECOMPUTE_STIFFNESS_REQUEST_MSG, [pressure: "float64"], []);

/// Response of `bfp_interfaces/srv/RecomputeStiffness`: success, message,
/// then the [`Stiffness`] fields from `pressure` on.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RecomputeStiffnessResponse {
    pub success: bool,
    pub message: String,
    pub pressure: f64,
    pub k_eq29: f64,
    pub k_eq29_uncertainty: f64,
    pub k_eq30: f64,
    pub k_evans: f64,
    pub tension: f64,
    pub cell_radius: f64,
    pub projection_length: f64,
    pub linear_range: f64,
    pub force_maximum: f64,
    pub force_minimum: f64,
}
ros_message!(RecomputeStiffnessResponse, "bfp_interfaces/srv/RecomputeStiffness_Response",
    RECOMPUTE_STIFFNESS_RESPONSE_MSG,
    [success: "bool", message: "string", pressure: "float64", k_eq29: "float64",
     k_eq29_uncertainty: "float64", k_eq30: "float64", k_evans: "float64", tension: "float64", cell_radius: "float64",
     projection_length: "float64", linear_range: "float64", force_maximum: "float64",
     force_minimum: "float64"], []);

impl RecomputeStiffnessResponse {
    /// A successful response carrying `s`'s values.
    pub fn from_stiffness(s: &Stiffness, message: impl Into<String>) -> Self {
        RecomputeStiffnessResponse {
            success: true,
            message: message.into(),
            pressure: s.pressure,
            k_eq29: s.k_eq29,
            k_eq29_uncertainty: s.k_eq29_uncertainty,
            k_eq30: s.k_eq30,
            k_evans: s.k_evans,
            tension: s.tension,
            cell_radius: s.cell_radius,
            projection_length: s.projection_length,
            linear_range: s.linear_range,
            force_maximum: s.force_maximum,
            force_minimum: s.force_minimum,
        }
    }

    /// A failed response (all numbers NaN).
    pub fn failure(message: impl Into<String>) -> Self {
        RecomputeStiffnessResponse {
            success: false,
            message: message.into(),
            pressure: f64::NAN,
            k_eq29: f64::NAN,
            k_eq29_uncertainty: f64::NAN,
            k_eq30: f64::NAN,
            k_evans: f64::NAN,
            tension: f64::NAN,
            cell_radius: f64::NAN,
            projection_length: f64::NAN,
            linear_range: f64::NAN,
            force_maximum: f64::NAN,
            force_minimum: f64::NAN,
        }
    }
}

/// `bfp_interfaces/srv/RecomputeStiffness`.
#[derive(Clone, Copy, Debug, Default)]
pub struct RecomputeStiffness;

impl RosService for RecomputeStiffness {
    type Request = RecomputeStiffnessRequest;
    type Response = RecomputeStiffnessResponse;
    const TYPE_NAME: &'static str = "bfp_interfaces/srv/RecomputeStiffness";
}

// ------------------------------------------------------------------ rcl_interfaces: parameter events

/// `rcl_interfaces/msg/ParameterValue`: a parameter's type and value (the
/// node's parameters are doubles and strings; the other kinds are kept for
/// what other nodes send).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ParameterValue {
    /// One of the `ParameterValue::NOT_SET` .. constants (`ParameterType.msg`).
    pub r#type: u8,
    pub bool_value: bool,
    pub integer_value: i64,
    pub double_value: f64,
    pub string_value: String,
    pub byte_array_value: Vec<u8>,
    pub bool_array_value: Vec<bool>,
    pub integer_array_value: Vec<i64>,
    pub double_array_value: Vec<f64>,
    pub string_array_value: Vec<String>,
}

// By hand: the macro would name the field `r#type`.
impl Message for ParameterValue {}
impl RosMessage for ParameterValue {
    const DESCRIPTION: MsgDescription = MsgDescription {
        type_name: "rcl_interfaces/msg/ParameterValue",
        definition: PARAMETER_VALUE_MSG,
        fields: &[
            f("type", "uint8"),
            f("bool_value", "bool"),
            f("integer_value", "int64"),
            f("double_value", "float64"),
            f("string_value", "string"),
            f("byte_array_value", "byte[]"),
            f("bool_array_value", "bool[]"),
            f("integer_array_value", "int64[]"),
            f("double_array_value", "float64[]"),
            f("string_array_value", "string[]"),
        ],
        constants: &[],
    };
}

impl ParameterValue {
    /// `rcl_interfaces/msg/ParameterType` values.
    pub const NOT_SET: u8 = 0;
    pub const BOOL: u8 = 1;
    pub const INTEGER: u8 = 2;
    pub const DOUBLE: u8 = 3;
    pub const STRING: u8 = 4;

    /// A scene parameter's value.
    pub fn from_scene(v: &crate::scene::ParamValue) -> ParameterValue {
        use crate::scene::ParamValue as P;
        let mut out = ParameterValue::default();
        match v {
            P::Bool(b) => (out.r#type, out.bool_value) = (Self::BOOL, *b),
            P::Integer(i) => (out.r#type, out.integer_value) = (Self::INTEGER, *i),
            P::Double(x) => (out.r#type, out.double_value) = (Self::DOUBLE, *x),
            P::String(s) => (out.r#type, out.string_value) = (Self::STRING, s.clone()),
        }
        out
    }

    /// As a scene parameter's value; None for the kinds no scene parameter takes.
    pub fn to_scene(&self) -> Option<crate::scene::ParamValue> {
        use crate::scene::ParamValue as P;
        match self.r#type {
            Self::BOOL => Some(P::Bool(self.bool_value)),
            Self::INTEGER => Some(P::Integer(self.integer_value)),
            Self::DOUBLE => Some(P::Double(self.double_value)),
            Self::STRING => Some(P::String(self.string_value.clone())),
            _ => None,
        }
    }
}

/// `rcl_interfaces/msg/Parameter`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Parameter {
    pub name: String,
    pub value: ParameterValue,
}
ros_message!(Parameter, "rcl_interfaces/msg/Parameter", PARAMETER_MSG,
    [name: "string", value: "ParameterValue"], []);

/// `rcl_interfaces/msg/ParameterEvent`: what `/parameter_events` carries;
/// the node records one for every parameter change it accepts.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ParameterEvent {
    pub stamp: Time,
    /// The node's fully qualified name.
    pub node: String,
    pub new_parameters: Vec<Parameter>,
    pub changed_parameters: Vec<Parameter>,
    pub deleted_parameters: Vec<Parameter>,
}
ros_message!(ParameterEvent, "rcl_interfaces/msg/ParameterEvent", PARAMETER_EVENT_MSG,
    [stamp: "builtin_interfaces/Time", node: "string", new_parameters: "Parameter[]",
     changed_parameters: "Parameter[]", deleted_parameters: "Parameter[]"], []);

// ------------------------------------------------------------------ rosgraph_msgs

/// `rosgraph_msgs/msg/Clock` as installed by the ROS 2 Kilted wheel `ros-rosgraph-msgs`.
pub const CLOCK_MSG: &str = r#"# This message communicates the current time.
#
# For more information, see https://design.ros2.org/articles/clock_and_time.html.
builtin_interfaces/Time clock
"#;

/// `rosgraph_msgs/msg/Clock`: the time of `/clock`, which a node under
/// `use_sim_time` takes as its clock (what `ros2 bag play --clock` and
/// `bfp play --clock` publish).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Clock {
    pub clock: Time,
}
ros_message!(Clock, "rosgraph_msgs/msg/Clock", CLOCK_MSG, [clock: "builtin_interfaces/Time"], []);

// ------------------------------------------------------------------ lifecycle_msgs

mod lifecycle;
pub use lifecycle::*;

// ------------------------------------------------------------------ std_srvs/srv/Trigger

/// `std_srvs/srv/Trigger` as installed by the ROS 2 Kilted wheel `ros-std-srvs`.
pub const TRIGGER_SRV: &str = "---
bool success   # indicate successful run of triggered service
string message # informational, e.g. for error messages
";

/// Request of `std_srvs/srv/Trigger`: empty in the `.srv`; on the wire the
/// one byte rosidl gives every empty structure (without it rclpy drops the
/// request).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TriggerRequest {
    pub structure_needs_at_least_one_member: u8,
}
ros_message!(TriggerRequest, "std_srvs/srv/Trigger_Request", srv_part(TRIGGER_SRV, false),
    [structure_needs_at_least_one_member: "uint8"], []);

/// Response of `std_srvs/srv/Trigger`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TriggerResponse {
    pub success: bool,
    pub message: String,
}
ros_message!(TriggerResponse, "std_srvs/srv/Trigger_Response", srv_part(TRIGGER_SRV, true),
    [success: "bool", message: "string"], []);

/// `std_srvs/srv/Trigger` (the node's `tare`). Not in [`ALL_MESSAGES`]: it
/// is never recorded, and its request's wire member is not in the `.srv`.
#[derive(Clone, Copy, Debug, Default)]
pub struct Trigger;

impl RosService for Trigger {
    type Request = TriggerRequest;
    type Response = TriggerResponse;
    const TYPE_NAME: &'static str = "std_srvs/srv/Trigger";
}

// ------------------------------------------------------------------ registry and schemas

/// Every message type of this module (service parts included).
pub const ALL_MESSAGES: &[MsgDescription] = &[
    Time::DESCRIPTION,
    Header::DESCRIPTION,
    JointState::DESCRIPTION,
    FluidPressure::DESCRIPTION,
    Vector3::DESCRIPTION,
    Wrench::DESCRIPTION,
    WrenchStamped::DESCRIPTION,
    KeyValue::DESCRIPTION,
    DiagnosticStatus::DESCRIPTION,
    DiagnosticArray::DESCRIPTION,
    ForceEstimate::DESCRIPTION,
    Stiffness::DESCRIPTION,
    ContactEvent::DESCRIPTION,
    RecomputeStiffnessRequest::DESCRIPTION,
    RecomputeStiffnessResponse::DESCRIPTION,
    ParameterValue::DESCRIPTION,
    Parameter::DESCRIPTION,
    ParameterEvent::DESCRIPTION,
    Clock::DESCRIPTION,
    State::DESCRIPTION,
    Transition::DESCRIPTION,
    TransitionDescription::DESCRIPTION,
    TransitionEvent::DESCRIPTION,
];

/// The description of a type given as `pkg/msg/Type` or `pkg/Type`.
pub fn describe(type_name: &str) -> Option<&'static MsgDescription> {
    ALL_MESSAGES.iter().find(|d| {
        d.type_name == type_name || (!type_name.contains("/msg/") && d.short_name() == type_name)
    })
}

/// The line rosbag2 writes between the definitions of a `ros2msg` schema.
pub const SCHEMA_SEPARATOR: &str =
    "================================================================================";

/// The `ros2msg` schema text of a type (`pkg/msg/Type` or `pkg/Type`), as
/// rosbag2 writes it into MCAP files: the type's `.msg` text, then for every
/// dependency, recursively and each once (depth first, the direct
/// dependencies of a type in sorted order), a newline, a line of 80 `=`, a
/// line `MSG: pkg/Type` and that type's text. `None` if the type or one of
/// its dependencies is not in [`ALL_MESSAGES`].
pub fn schema_text(type_name: &str) -> Option<String> {
    fn append(d: &MsgDescription, seen: &mut Vec<String>, out: &mut String) -> Option<()> {
        out.push_str(d.definition);
        for dep in d.dependencies() {
            if seen.contains(&dep) {
                continue;
            }
            seen.push(dep.clone());
            let dd = describe(&dep)?;
            out.push('\n');
            out.push_str(SCHEMA_SEPARATOR);
            out.push('\n');
            out.push_str("MSG: ");
            out.push_str(&dep);
            out.push('\n');
            append(dd, seen, out)?;
        }
        Some(())
    }
    let d = describe(type_name)?;
    let mut out = String::new();
    let mut seen = Vec::new();
    append(d, &mut seen, &mut out)?;
    Some(out)
}

// ------------------------------------------------------------------ type hashes

/// The RIHS01 type hash (REP 2016) of a type of this module, `pkg/msg/Type`,
/// as the Kilted interface packages generate it (`type_hashes` of
/// `share/<pkg>/msg/<Type>.json`) and rosbag2 stores it on each channel
/// (`topic_type_hash`). The hash covers the type's fields and those of its
/// dependencies, so a changed `.msg` changes it:
/// `tests/interfaces_match_msg_files.rs` compares this table with the
/// installed json files, bfp_interfaces' with the one its build produced.
pub fn type_hash(type_name: &str) -> Option<&'static str> {
    Some(match type_name {
        "builtin_interfaces/msg/Time" => {
            "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197"
        }
        "std_msgs/msg/Header" => {
            "RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01"
        }
        "sensor_msgs/msg/JointState" => {
            "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"
        }
        "sensor_msgs/msg/FluidPressure" => {
            "RIHS01_22dfb2b145a0bd5a31a1ac3882a1b32148b51d9b2f3bab250290d66f3595bc32"
        }
        "geometry_msgs/msg/Vector3" => {
            "RIHS01_cc12fe83e4c02719f1ce8070bfd14aecd40f75a96696a67a2a1f37f7dbb0765d"
        }
        "geometry_msgs/msg/Wrench" => {
            "RIHS01_018e8519d57c16adbe97c9fe1460ef21fec7e31bc541de3d653a35895677ce52"
        }
        "geometry_msgs/msg/WrenchStamped" => {
            "RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77"
        }
        "diagnostic_msgs/msg/KeyValue" => {
            "RIHS01_d68081eaa540288c5440753baecef0c4e16e81a5f78ad68902ded5100413bb42"
        }
        "diagnostic_msgs/msg/DiagnosticStatus" => {
            "RIHS01_b0e3e692ea2d54a8af2f4ef1930e81556a2db55216b771f8a7d2724ed47bf0e4"
        }
        "diagnostic_msgs/msg/DiagnosticArray" => {
            "RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e"
        }
        "bfp_interfaces/msg/ForceEstimate" => {
            "RIHS01_d50099e1b3afc62f49d3d973594e6e3d3af476b83e69a09b29b34b6a99449c41"
        }
        "bfp_interfaces/msg/Stiffness" => {
            "RIHS01_608af89a48153c22cd2d200d4387943211c7588318c97291423e7d4725b90834"
        }
        "bfp_interfaces/msg/ContactEvent" => {
            "RIHS01_30cd4f20a712091f8020f3dafe727559ea55f8dfa70ff1c9bc0df34f6ce479b1"
        }
        "bfp_interfaces/srv/RecomputeStiffness_Request" => {
            "RIHS01_8bf34669c41225b886d7595630059bcf9c26970d2674028d83149a0afdbf70d2"
        }
        "bfp_interfaces/srv/RecomputeStiffness_Response" => {
            "RIHS01_cf81e4033ad3fc095a57df442b205d2bd079445e0d52d68f816beb4f130fc0f7"
        }
        "rcl_interfaces/msg/ParameterValue" => {
            "RIHS01_115fc089a387e23c7ecd3525c9189c379109119d6ab82e8dfbde0fdf6a7f9b68"
        }
        "rcl_interfaces/msg/Parameter" => {
            "RIHS01_ddfe6442cffc462317adb5c92536a7b6dd55858c5c3e1e328165a6b73c2831af"
        }
        "rcl_interfaces/msg/ParameterEvent" => {
            "RIHS01_043e627780fcad87a22d225bc2a037361dba713fca6a6b9f4b869a5aa0393204"
        }
        "rosgraph_msgs/msg/Clock" => {
            "RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564"
        }
        _ => return None,
    })
}
