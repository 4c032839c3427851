//! Wire types: the ROS 2 messages, services and the action the node speaks, as serde structs
//! whose field order is the CDR order. Each is tied to its definition ([`RosMessage`],
//! [`RosService`], [`RosAction`]), the `.msg`/`.srv`/`.action` text kept once in `msgs/` (this
//! package's `re_gait_msgs` and, under `msgs/std/`, the standard `std_msgs`,
//! `builtin_interfaces`, `trajectory_msgs`, `std_srvs`, `diagnostic_msgs` and `rosgraph_msgs`
//! the node uses); the test below checks every struct against its definition field for field.
//! The DDS type name and the schema a bag stores come from the definition.
//!
//! These are kept apart from the computation types ([`crate::gait::Setpoint`]): the node converts
//! at its edge.

mod interface;

pub(crate) use interface::RosMessage;
pub use interface::{Definition, Kind, RosAction, RosService};

use ros2_client::Message;
use serde::{Deserialize, Serialize};

pub(crate) use ros2_client::builtin_interfaces::{Duration, Time};

/// `std_msgs/msg/Header`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct Header {
    /// Time of the data, ROS time (system clock unless simulated).
    pub(crate) stamp: Time,
    /// The frame the data is expressed in.
    pub(crate) frame_id: String,
}

impl Default for Header {
    fn default() -> Self {
        Header {
            stamp: Time::ZERO,
            frame_id: String::new(),
        }
    }
}

/// `trajectory_msgs/msg/JointTrajectoryPoint`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct JointTrajectoryPoint {
    /// rad (or m for prismatic joints), in the order of `joint_names`.
    pub(crate) positions: Vec<f64>,
    /// rad/s.
    pub(crate) velocities: Vec<f64>,
    /// rad/s^2.
    pub(crate) accelerations: Vec<f64>,
    /// N m; left empty by this node.
    pub(crate) effort: Vec<f64>,
    /// When to reach this point, counted from `header.stamp`.
    pub(crate) time_from_start: Duration,
}

impl Default for JointTrajectoryPoint {
    fn default() -> Self {
        JointTrajectoryPoint {
            positions: Vec::new(),
            velocities: Vec::new(),
            accelerations: Vec::new(),
            effort: Vec::new(),
            time_from_start: Duration::zero(),
        }
    }
}

/// `trajectory_msgs/msg/JointTrajectory`.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub(crate) struct JointTrajectory {
    /// `stamp` is when the trajectory starts.
    pub(crate) header: Header,
    /// The joints, in the order of every point's arrays.
    pub(crate) joint_names: Vec<String>,
    /// Points with strictly increasing `time_from_start`.
    pub(crate) points: Vec<JointTrajectoryPoint>,
}

/// `re_gait_msgs/msg/ZmpState` (`msgs/msg/ZmpState.msg`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub(crate) struct ZmpState {
    /// Same stamp as the `/joint_trajectory` message of the same tick; frame `world`.
    pub(crate) header: Header,
    /// Planned ZMP, world frame, m.
    pub(crate) zmp_x: f64,
    /// Planned ZMP, m.
    pub(crate) zmp_y: f64,
    /// Desired ZMP, m.
    pub(crate) desired_x: f64,
    /// Desired ZMP, m.
    pub(crate) desired_y: f64,
    /// Centre of mass, m.
    pub(crate) com_x: f64,
    /// Centre of mass, m.
    pub(crate) com_y: f64,
    /// Centre of mass, m.
    pub(crate) com_z: f64,
    /// Signed distance from the ZMP to the support polygon's edge, m, > 0 inside.
    pub(crate) margin: f64,
    /// 0 left stance, 1 right stance, 2 double stance (biped_interfaces/Phase numbering).
    pub(crate) phase: u8,
    /// s since the streamed gait started.
    pub(crate) gait_time: f64,
}

/// `re_gait_msgs/srv/OptimizeGait` request (`msgs/srv/OptimizeGait.srv`). Zero or false means
/// "keep the configured value".
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct OptimizeGaitRequest {
    /// m, forward displacement of one step.
    pub step_length: f64,
    /// m, swing-foot clearance at the apex.
    pub step_height: f64,
    /// s, one step (half a gait cycle).
    pub step_period: f64,
    /// beta_f in [0, 1]; beta_g = 1 - beta_f.
    pub zmp_weight: f64,
    /// P.
    pub population: u32,
    /// Q, 2 <= Q < P.
    pub selected: u32,
    /// alpha in (0, 1].
    pub learning_rate: f64,
    /// Generations.
    pub iterations: u32,
    /// 0: a fresh seed, reported back.
    pub seed: u64,
    /// Stream the result (start or keep walking with it).
    pub apply: bool,
    /// Where the search starts: `cold` (or empty) or `warm` (see `app::service`).
    pub start: String,
}

/// `re_gait_msgs/srv/OptimizeGait` response.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct OptimizeGaitResponse {
    /// The optimisation ran (and, with `apply`, the gait is streaming).
    pub success: bool,
    /// Why not, when `success` is false.
    pub message: String,
    /// Every constraint met.
    pub feasible: bool,
    /// Total cost.
    pub cost: f64,
    /// The ZMP part of the cost.
    pub zmp_cost: f64,
    /// The torque part of the cost.
    pub torque_cost: f64,
    /// Generations run.
    pub iterations: u32,
    /// Cost evaluations.
    pub evaluations: u32,
    /// s, wall time of the optimisation.
    pub elapsed: f64,
    /// The seed used.
    pub seed: u64,
    /// The optimised joints, in order.
    pub joint_names: Vec<String>,
    /// Row-major: key pose k, joint j at `k * joint_names.len() + j`, rad.
    pub key_poses: Vec<f64>,
    /// What the answer started from: `cache`, `initial guess` or `cached gait <file>`.
    pub started_from: String,
    /// Answered from the gait cache.
    pub cached: bool,
}

impl OptimizeGaitResponse {
    /// A refusal: `success` false with the reason.
    pub fn refused(message: impl Into<String>) -> Self {
        OptimizeGaitResponse {
            message: message.into(),
            ..Default::default()
        }
    }
}

/// `re_gait_msgs/action/OptimizeGait` goal (`msgs/action/OptimizeGait.action`): the fields of
/// [`OptimizeGaitRequest`], in its order; convert with `From` both ways.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct OptimizeGaitGoal {
    /// m, forward displacement of one step.
    pub step_length: f64,
    /// m, swing-foot clearance at the apex.
    pub step_height: f64,
    /// s, one step (half a gait cycle).
    pub step_period: f64,
    /// beta_f in [0, 1]; beta_g = 1 - beta_f.
    pub zmp_weight: f64,
    /// P.
    pub population: u32,
    /// Q, 2 <= Q < P.
    pub selected: u32,
    /// alpha in (0, 1].
    pub learning_rate: f64,
    /// Generations.
    pub iterations: u32,
    /// 0: a fresh seed, reported back.
    pub seed: u64,
    /// Stream the result (start or keep walking with it).
    pub apply: bool,
    /// Where the search starts: `cold` (or empty) or `warm`.
    pub start: String,
}

/// `re_gait_msgs/action/OptimizeGait` result: the fields of [`OptimizeGaitResponse`], in its
/// order; convert with `From` both ways.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct OptimizeGaitResult {
    /// The optimisation ran to its end (and, with `apply`, the gait is streaming).
    pub success: bool,
    /// Why not, when `success` is false.
    pub message: String,
    /// Every constraint met.
    pub feasible: bool,
    /// Total cost.
    pub cost: f64,
    /// The ZMP part of the cost.
    pub zmp_cost: f64,
    /// The torque part of the cost.
    pub torque_cost: f64,
    /// Generations run.
    pub iterations: u32,
    /// Cost evaluations.
    pub evaluations: u32,
    /// s, wall time of the optimisation.
    pub elapsed: f64,
    /// The seed used.
    pub seed: u64,
    /// The optimised joints, in order.
    pub joint_names: Vec<String>,
    /// Row-major: key pose k, joint j at `k * joint_names.len() + j`, rad.
    pub key_poses: Vec<f64>,
    /// What the answer started from: `cache`, `initial guess` or `cached gait <file>`.
    pub started_from: String,
    /// Answered from the gait cache.
    pub cached: bool,
}

/// `re_gait_msgs/action/OptimizeGait` feedback, sent after every iteration.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct OptimizeGaitFeedback {
    /// Iteration number, from 1.
    pub iteration: u32,
    /// The goal's iterations, or the configured number when it is 0.
    pub planned_iterations: u32,
    /// Cost evaluations so far.
    pub evaluations: u32,
    /// The lowest cost so far.
    pub best_cost: f64,
    /// Whether that best is feasible.
    pub feasible: bool,
    /// s since the optimisation started.
    pub elapsed: f64,
}

// The conversions between the action's goal and result and the service's request and response,
// the one place they are written. Each destructures its input without `..`, so a field added to
// one side and not the other does not compile (and `msgs/` is held to the same by a test).

impl From<OptimizeGaitGoal> for OptimizeGaitRequest {
    fn from(g: OptimizeGaitGoal) -> Self {
        let OptimizeGaitGoal {
            step_length,
            step_height,
            step_period,
            zmp_weight,
            population,
            selected,
            learning_rate,
            iterations,
            seed,
            apply,
            start,
        } = g;
        OptimizeGaitRequest {
            step_length,
            step_height,
            step_period,
            zmp_weight,
            population,
            selected,
            learning_rate,
            iterations,
            seed,
            apply,
            start,
        }
    }
}

impl From<OptimizeGaitRequest> for OptimizeGaitGoal {
    fn from(r: OptimizeGaitRequest) -> Self {
        let OptimizeGaitRequest {
            step_length,
            step_height,
            step_period,
            zmp_weight,
            population,
            selected,
            learning_rate,
            iterations,
            seed,
            apply,
            start,
        } = r;
        OptimizeGaitGoal {
            step_length,
            step_height,
            step_period,
            zmp_weight,
            population,
            selected,
            learning_rate,
            iterations,
            seed,
            apply,
            start,
        }
    }
}

impl From<OptimizeGaitResponse> for OptimizeGaitResult {
    fn from(r: OptimizeGaitResponse) -> Self {
        let OptimizeGaitResponse {
            success,
            message,
            feasible,
            cost,
            zmp_cost,
            torque_cost,
            iterations,
            evaluations,
            elapsed,
            seed,
            joint_names,
            key_poses,
            started_from,
            cached,
        } = r;
        OptimizeGaitResult {
            success,
            message,
            feasible,
            cost,
            zmp_cost,
            torque_cost,
            iterations,
            evaluations,
            elapsed,
            seed,
            joint_names,
            key_poses,
            started_from,
            cached,
        }
    }
}

impl From<OptimizeGaitResult> for OptimizeGaitResponse {
    fn from(r: OptimizeGaitResult) -> Self {
        let OptimizeGaitResult {
            success,
            message,
            feasible,
            cost,
            zmp_cost,
            torque_cost,
            iterations,
            evaluations,
            elapsed,
            seed,
            joint_names,
            key_poses,
            started_from,
            cached,
        } = r;
        OptimizeGaitResponse {
            success,
            message,
            feasible,
            cost,
            zmp_cost,
            torque_cost,
            iterations,
            evaluations,
            elapsed,
            seed,
            joint_names,
            key_poses,
            started_from,
            cached,
        }
    }
}

/// `std_srvs/srv/SetBool` request.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SetBoolRequest {
    /// For `/walk`: true to walk, false to stop at the next double support and stand.
    pub data: bool,
}

/// `std_srvs/srv/SetBool` response.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SetBoolResponse {
    /// The request was accepted.
    pub success: bool,
    /// What happens now, or why not.
    pub message: String,
}

/// `diagnostic_msgs/msg/KeyValue`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub(crate) struct KeyValue {
    /// What is measured.
    pub(crate) key: String,
    /// Its value, as text.
    pub(crate) value: String,
}

/// `diagnostic_msgs/msg/DiagnosticStatus`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub(crate) struct DiagnosticStatus {
    /// [`DiagnosticStatus::OK`], [`DiagnosticStatus::WARN`], [`DiagnosticStatus::ERROR`] or
    /// [`DiagnosticStatus::STALE`] (a `byte` on the wire).
    pub(crate) level: u8,
    /// What is reported on, e.g. `re_gait: servo`.
    pub(crate) name: String,
    /// A one-line summary.
    pub(crate) message: String,
    /// The hardware it concerns.
    pub(crate) hardware_id: String,
    /// Measurements.
    pub(crate) values: Vec<KeyValue>,
}

impl DiagnosticStatus {
    /// Level: fine.
    pub(crate) const OK: u8 = 0;
    /// Level: degraded.
    pub(crate) const WARN: u8 = 1;
    /// Level: failing.
    pub(crate) const ERROR: u8 = 2;
    /// Level: no recent data (the node never reports it; kept as the definition has it).
    #[cfg_attr(not(test), allow(dead_code))]
    pub(crate) const STALE: u8 = 3;
}

/// `diagnostic_msgs/msg/DiagnosticArray`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub(crate) struct DiagnosticArray {
    /// When the statuses were collected.
    pub(crate) header: Header,
    /// One status per reported part.
    pub(crate) status: Vec<DiagnosticStatus>,
}

/// `rosgraph_msgs/msg/Clock`: the simulated time on `/clock`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct Clock {
    /// The simulation's time now.
    pub(crate) clock: Time,
}

/// `geometry_msgs/msg/Quaternion`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub(crate) struct Quaternion {
    /// Vector part.
    pub(crate) x: f64,
    /// Vector part.
    pub(crate) y: f64,
    /// Vector part.
    pub(crate) z: f64,
    /// Scalar part.
    pub(crate) w: f64,
}

/// `geometry_msgs/msg/Vector3`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub(crate) struct Vector3 {
    /// x.
    pub(crate) x: f64,
    /// y.
    pub(crate) y: f64,
    /// z.
    pub(crate) z: f64,
}

/// `sensor_msgs/msg/Imu`: the torso IMU's reading on `/imu`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct Imu {
    /// When it was measured; the sensor's frame.
    pub(crate) header: Header,
    /// The sensor frame's orientation in a fixed frame with z up.
    pub(crate) orientation: Quaternion,
    /// Row-major 3 x 3; -1 first: no orientation given.
    pub(crate) orientation_covariance: [f64; 9],
    /// rad/s, sensor frame.
    pub(crate) angular_velocity: Vector3,
    /// Row-major 3 x 3.
    pub(crate) angular_velocity_covariance: [f64; 9],
    /// m/s^2, sensor frame.
    pub(crate) linear_acceleration: Vector3,
    /// Row-major 3 x 3.
    pub(crate) linear_acceleration_covariance: [f64; 9],
}

/// `geometry_msgs/msg/Wrench`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub(crate) struct Wrench {
    /// N.
    pub(crate) force: Vector3,
    /// N m.
    pub(crate) torque: Vector3,
}

/// `geometry_msgs/msg/WrenchStamped`: a foot's contact wrench on `/left_foot/wrench` or
/// `/right_foot/wrench`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct WrenchStamped {
    /// When it was measured; the frame it is given in (the sole's).
    pub(crate) header: Header,
    /// The floor's force on the foot and its moment about the frame's origin, in its axes.
    pub(crate) wrench: Wrench,
}

/// `std_srvs/srv/Trigger` request: no field; CDR carries rosidl's one placeholder byte of an
/// empty structure.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TriggerRequest {
    /// Always 0.
    pub structure_needs_at_least_one_member: u8,
}

/// `std_srvs/srv/Trigger` response.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TriggerResponse {
    /// It was done.
    pub success: bool,
    /// What happened, or why not.
    pub message: String,
}

/// Ties a wire struct to its definition, and makes it a ros2-client message.
macro_rules! message {
    ($ty:ty, $def:ident) => {
        impl RosMessage for $ty {
            const DEFINITION: &'static Definition = &interface::$def;
        }
        impl Message for $ty {}
    };
}

message!(Header, HEADER);
message!(JointTrajectoryPoint, JOINT_TRAJECTORY_POINT);
message!(JointTrajectory, JOINT_TRAJECTORY);
message!(ZmpState, ZMP_STATE);
message!(KeyValue, KEY_VALUE);
message!(DiagnosticStatus, DIAGNOSTIC_STATUS);
message!(DiagnosticArray, DIAGNOSTIC_ARRAY);
message!(Clock, CLOCK);
message!(Quaternion, QUATERNION);
message!(Vector3, VECTOR3);
message!(Imu, IMU);
message!(Wrench, WRENCH);
message!(WrenchStamped, WRENCH_STAMPED);

// ros2-client makes its builtin types messages itself.
impl RosMessage for Time {
    const DEFINITION: &'static Definition = &interface::TIME;
}
impl RosMessage for Duration {
    const DEFINITION: &'static Definition = &interface::DURATION;
}

impl Message for OptimizeGaitRequest {}
impl Message for OptimizeGaitResponse {}
impl Message for SetBoolRequest {}
impl Message for SetBoolResponse {}
impl Message for OptimizeGaitGoal {}
impl Message for OptimizeGaitResult {}
impl Message for OptimizeGaitFeedback {}
impl Message for TriggerRequest {}
impl Message for TriggerResponse {}

/// `std_srvs/srv/Trigger`.
#[derive(Clone, Copy, Debug)]
pub struct Trigger;

impl RosService for Trigger {
    type Request = TriggerRequest;
    type Response = TriggerResponse;
    const DEFINITION: &'static Definition = &interface::TRIGGER;
}

/// `re_gait_msgs/srv/OptimizeGait`.
#[derive(Clone, Copy, Debug)]
pub struct OptimizeGait;

impl RosService for OptimizeGait {
    type Request = OptimizeGaitRequest;
    type Response = OptimizeGaitResponse;
    const DEFINITION: &'static Definition = &interface::OPTIMIZE_GAIT;
}

/// `re_gait_msgs/action/OptimizeGait`.
#[derive(Clone, Copy, Debug)]
pub struct OptimizeGaitAction;

impl RosAction for OptimizeGaitAction {
    type Goal = OptimizeGaitGoal;
    type Result = OptimizeGaitResult;
    type Feedback = OptimizeGaitFeedback;
    const DEFINITION: &'static Definition = &interface::OPTIMIZE_GAIT_ACTION;
}

/// `std_srvs/srv/SetBool`.
#[derive(Clone, Copy, Debug)]
pub struct SetBool;

impl RosService for SetBool {
    type Request = SetBoolRequest;
    type Response = SetBoolResponse;
    const DEFINITION: &'static Definition = &interface::SET_BOOL;
}

#[cfg(test)]
mod schema_test {
    //! Checks every wire struct against its interface definition: the `.msg`/`.srv` files in
    //! `msgs/` (read from disk, so an edit to either side that is not made to the other fails) and
    //! the standard definitions written out below. A serde serializer records what a sample value
    //! of each struct emits (field names, primitive types, nesting, in order), and that is compared
    //! with the parsed definition.

    use super::*;
    use serde::ser::{self, Impossible, Serialize};
    use std::fmt;

    // --- the shape a serde value emits -------------------------------------------------------

    /// A field type as emitted by serde, in ROS IDL terms.
    #[derive(Clone, Debug, PartialEq)]
    enum Shape {
        Prim(&'static str),
        Seq(Box<Shape>),
        /// A fixed-size array (`float64[9]`).
        Array(usize, Box<Shape>),
        Struct(Vec<(String, Shape)>),
    }

    #[derive(Debug)]
    struct Unsupported(String);
    impl fmt::Display for Unsupported {
        fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str(&self.0)
        }
    }
    impl std::error::Error for Unsupported {}
    impl ser::Error for Unsupported {
        fn custom<T: fmt::Display>(msg: T) -> Self {
            Unsupported(msg.to_string())
        }
    }

    fn shape_of<T: Serialize + ?Sized>(v: &T) -> Shape {
        v.serialize(ShapeSer)
            .expect("serializable into a ROS shape")
    }

    struct ShapeSer;
    /// The element seen, and the length of a fixed array (`None`: a sequence).
    struct SeqShape(Option<Shape>, Option<usize>);
    struct StructShape(Vec<(String, Shape)>);

    fn unsupported<T>(what: &str) -> Result<T, Unsupported> {
        Err(Unsupported(format!(
            "{what} has no ROS IDL equivalent here"
        )))
    }

    impl ser::Serializer for ShapeSer {
        type Ok = Shape;
        type Error = Unsupported;
        type SerializeSeq = SeqShape;
        type SerializeTuple = SeqShape;
        type SerializeTupleStruct = Impossible<Shape, Unsupported>;
        type SerializeTupleVariant = Impossible<Shape, Unsupported>;
        type SerializeMap = Impossible<Shape, Unsupported>;
        type SerializeStruct = StructShape;
        type SerializeStructVariant = Impossible<Shape, Unsupported>;

        fn serialize_bool(self, _: bool) -> Result<Shape, Unsupported> {
            Ok(Shape::Prim("bool"))
        }
        fn serialize_i8(self, _: i8) -> Result<Shape, Unsupported> {
            Ok(Shape::Prim("int8"))
        }
        fn serialize_i16(self, _: i16) -> Result<Shape, Unsupported> {
            Ok(Shape::Prim("int16"))
        }
        fn serialize_i32(self, _: i32) -> Result<Shape, Unsupported> {
            Ok(Shape::Prim("int32"))
        }
        fn serialize_i64(self, _: i64) -> Result<Shape, Unsupported> {
            Ok(Shape::Prim("int64"))
        }
        fn serialize_u8(self, _: u8) -> Result<Shape, Unsupported> {
            Ok(Shape::Prim("uint8"))
        }
        fn serialize_u16(self, _: u16) -> Result<Shape, Unsupported> {
            Ok(Shape::Prim("uint16"))
        }
        fn serialize_u32(self, _: u32) -> Result<Shape, Unsupported> {
            Ok(Shape::Prim("uint32"))
        }
        fn serialize_u64(self, _: u64) -> Result<Shape, Unsupported> {
            Ok(Shape::Prim("uint64"))
        }
        fn serialize_f32(self, _: f32) -> Result<Shape, Unsupported> {
            Ok(Shape::Prim("float32"))
        }
        fn serialize_f64(self, _: f64) -> Result<Shape, Unsupported> {
            Ok(Shape::Prim("float64"))
        }
        fn serialize_char(self, _: char) -> Result<Shape, Unsupported> {
            unsupported("char")
        }
        fn serialize_str(self, _: &str) -> Result<Shape, Unsupported> {
            Ok(Shape::Prim("string"))
        }
        fn serialize_bytes(self, _: &[u8]) -> Result<Shape, Unsupported> {
            Ok(Shape::Seq(Box::new(Shape::Prim("uint8"))))
        }
        fn serialize_none(self) -> Result<Shape, Unsupported> {
            unsupported("Option")
        }
        fn serialize_some<T: Serialize + ?Sized>(self, _: &T) -> Result<Shape, Unsupported> {
            unsupported("Option")
        }
        fn serialize_unit(self) -> Result<Shape, Unsupported> {
            unsupported("()")
        }
        fn serialize_unit_struct(self, _: &'static str) -> Result<Shape, Unsupported> {
            unsupported("a unit struct")
        }
        fn serialize_unit_variant(
            self,
            _: &'static str,
            _: u32,
            _: &'static str,
        ) -> Result<Shape, Unsupported> {
            unsupported("an enum")
        }
        fn serialize_newtype_struct<T: Serialize + ?Sized>(
            self,
            _: &'static str,
            v: &T,
        ) -> Result<Shape, Unsupported> {
            v.serialize(self)
        }
        fn serialize_newtype_variant<T: Serialize + ?Sized>(
            self,
            _: &'static str,
            _: u32,
            _: &'static str,
            _: &T,
        ) -> Result<Shape, Unsupported> {
            unsupported("an enum")
        }
        fn serialize_seq(self, _: Option<usize>) -> Result<SeqShape, Unsupported> {
            Ok(SeqShape(None, None))
        }
        fn serialize_tuple(self, n: usize) -> Result<Self::SerializeTuple, Unsupported> {
            Ok(SeqShape(None, Some(n)))
        }
        fn serialize_tuple_struct(
            self,
            _: &'static str,
            _: usize,
        ) -> Result<Self::SerializeTupleStruct, Unsupported> {
            unsupported("a tuple struct")
        }
        fn serialize_tuple_variant(
            self,
            _: &'static str,
            _: u32,
            _: &'static str,
            _: usize,
        ) -> Result<Self::SerializeTupleVariant, Unsupported> {
            unsupported("an enum")
        }
        fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, Unsupported> {
            unsupported("a map")
        }
        fn serialize_struct(self, _: &'static str, _: usize) -> Result<StructShape, Unsupported> {
            Ok(StructShape(Vec::new()))
        }
        fn serialize_struct_variant(
            self,
            _: &'static str,
            _: u32,
            _: &'static str,
            _: usize,
        ) -> Result<Self::SerializeStructVariant, Unsupported> {
            unsupported("an enum")
        }
    }

    impl ser::SerializeSeq for SeqShape {
        type Ok = Shape;
        type Error = Unsupported;
        fn serialize_element<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Unsupported> {
            let s = v.serialize(ShapeSer)?;
            match &self.0 {
                Some(prev) if *prev != s => Err(Unsupported("mixed sequence".into())),
                _ => {
                    self.0 = Some(s);
                    Ok(())
                }
            }
        }
        fn end(self) -> Result<Shape, Unsupported> {
            let elem = self
                .0
                .ok_or_else(|| Unsupported("empty sequence: give the sample one element".into()))?;
            Ok(match self.1 {
                Some(n) => Shape::Array(n, Box::new(elem)),
                None => Shape::Seq(Box::new(elem)),
            })
        }
    }

    impl ser::SerializeTuple for SeqShape {
        type Ok = Shape;
        type Error = Unsupported;
        fn serialize_element<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Unsupported> {
            ser::SerializeSeq::serialize_element(self, v)
        }
        fn end(self) -> Result<Shape, Unsupported> {
            ser::SerializeSeq::end(self)
        }
    }

    impl ser::SerializeStruct for StructShape {
        type Ok = Shape;
        type Error = Unsupported;
        fn serialize_field<T: Serialize + ?Sized>(
            &mut self,
            key: &'static str,
            v: &T,
        ) -> Result<(), Unsupported> {
            self.0.push((key.to_string(), v.serialize(ShapeSer)?));
            Ok(())
        }
        fn end(self) -> Result<Shape, Unsupported> {
            Ok(Shape::Struct(self.0))
        }
    }

    // --- the shape an interface definition declares ------------------------------------------

    /// The shape a definition's text declares, nested types resolved (`Type` means
    /// `package/Type`).
    fn declared(package: &str, text: &str) -> Shape {
        let mut out = Vec::new();
        for f in interface::fields(text) {
            let elem = match f.nested(package) {
                None => Shape::Prim(match f.base() {
                    "byte" | "char" => "uint8",
                    b => primitive_name(b),
                }),
                Some((pkg, name)) => {
                    let d =
                        interface::lookup(pkg, name).unwrap_or_else(|| panic!("no {pkg}/{name}"));
                    declared(d.package, d.text)
                }
            };
            let fixed =
                f.ty.split('[')
                    .nth(1)
                    .and_then(|r| r.trim_end_matches(']').parse().ok());
            let s = match (f.is_array(), fixed) {
                (true, Some(n)) => Shape::Array(n, Box::new(elem)),
                (true, None) => Shape::Seq(Box::new(elem)),
                (false, _) => elem,
            };
            out.push((f.name.to_string(), s));
        }
        Shape::Struct(out)
    }

    fn primitive_name(t: &str) -> &'static str {
        [
            "bool", "int8", "int16", "int32", "int64", "uint8", "uint16", "uint32", "uint64",
            "float32", "float64", "string",
        ]
        .into_iter()
        .find(|p| *p == t)
        .unwrap_or_else(|| panic!("{t}: not a primitive the node uses"))
    }

    // --- samples: one element in every sequence, so the element type is seen ----------------

    fn header() -> Header {
        Header {
            stamp: Time::new(1, 2),
            frame_id: "world".into(),
        }
    }

    fn check<T: Serialize>(name: &str, package: &str, text: &str, sample: &T) {
        let mut want = declared(package, text);
        // rosidl gives an empty structure one placeholder byte, and so does its CDR.
        if want == Shape::Struct(Vec::new()) {
            want = Shape::Struct(vec![(
                "structure_needs_at_least_one_member".into(),
                Shape::Prim("uint8"),
            )]);
        }
        assert_eq!(
            shape_of(sample),
            want,
            "the Rust struct for {package}/{name} does not match its definition"
        );
    }

    fn check_message<T: RosMessage + Serialize>(sample: &T) {
        let d = T::DEFINITION;
        check(d.name, d.package, d.text, sample);
    }

    fn check_service<S: RosService>(request: &S::Request, response: &S::Response)
    where
        S::Request: Serialize,
        S::Response: Serialize,
    {
        let d = S::DEFINITION;
        let (q, a) = d.parts();
        check(&format!("{}_Request", d.name), d.package, q, request);
        check(&format!("{}_Response", d.name), d.package, a, response);
    }

    fn check_action<A: RosAction>(goal: &A::Goal, result: &A::Result, feedback: &A::Feedback)
    where
        A::Goal: Serialize,
        A::Result: Serialize,
        A::Feedback: Serialize,
    {
        let d = A::DEFINITION;
        let s = d.sections();
        assert_eq!(s.len(), 3, "{}: goal, result, feedback", d.name);
        check(&format!("{}_Goal", d.name), d.package, s[0], goal);
        check(&format!("{}_Result", d.name), d.package, s[1], result);
        check(&format!("{}_Feedback", d.name), d.package, s[2], feedback);
    }

    #[test]
    fn wire_structs_match_their_definitions() {
        let point = JointTrajectoryPoint {
            positions: vec![0.0],
            velocities: vec![0.0],
            accelerations: vec![0.0],
            effort: vec![0.0],
            time_from_start: Duration::from_secs(1),
        };
        check_message(&point);
        check_message(&header());
        check_message(&Time::new(1, 2));
        check_message(&Duration::from_secs(1));
        let traj = JointTrajectory {
            header: header(),
            joint_names: vec!["j".into()],
            points: vec![point],
        };
        check_message(&traj);
        let zmp = ZmpState {
            header: header(),
            ..Default::default()
        };
        check_message(&zmp);
        let resp = OptimizeGaitResponse {
            joint_names: vec!["j".into()],
            key_poses: vec![0.0],
            ..Default::default()
        };
        check_service::<OptimizeGait>(&OptimizeGaitRequest::default(), &resp);
        check_action::<OptimizeGaitAction>(
            &OptimizeGaitGoal::default(),
            &OptimizeGaitResult::from(resp.clone()),
            &OptimizeGaitFeedback::default(),
        );
        check_service::<SetBool>(&SetBoolRequest::default(), &SetBoolResponse::default());
        let status = DiagnosticStatus {
            values: vec![KeyValue::default()],
            ..Default::default()
        };
        check_message(&KeyValue::default());
        check_message(&status);
        let diag = DiagnosticArray {
            header: header(),
            status: vec![status],
        };
        check_message(&diag);
        check_message(&Clock {
            clock: Time::new(1, 2),
        });
        check_message(&Imu {
            header: header(),
            orientation: Quaternion::default(),
            orientation_covariance: [0.0; 9],
            angular_velocity: Vector3::default(),
            angular_velocity_covariance: [0.0; 9],
            linear_acceleration: Vector3::default(),
            linear_acceleration_covariance: [0.0; 9],
        });
        check_message(&Wrench::default());
        check_message(&WrenchStamped {
            header: header(),
            wrench: Wrench::default(),
        });
        check_service::<Trigger>(&TriggerRequest::default(), &TriggerResponse::default());
    }

    #[test]
    fn every_interface_file_has_a_definition() {
        // Every file under msgs/ (read from disk) is one of the definitions, and so has a wire
        // struct checked above; a new file must be added to both.
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("msgs");
        let mut files = Vec::new();
        for dir in ["msg", "srv", "action"] {
            for e in std::fs::read_dir(root.join(dir)).expect("msgs/ directory") {
                files.push(("re_gait_msgs".to_string(), e.expect("entry").path()));
            }
        }
        for p in std::fs::read_dir(root.join("std")).expect("msgs/std/ directory") {
            let p = p.expect("entry").path();
            let pkg = p.file_name().and_then(|s| s.to_str()).expect("a package");
            for e in std::fs::read_dir(&p).expect("a package directory") {
                files.push((pkg.to_string(), e.expect("entry").path()));
            }
        }
        let known: Vec<&Definition> = interface::MESSAGES
            .iter()
            .chain(interface::SERVICES)
            .chain(interface::ACTIONS)
            .copied()
            .collect();
        assert_eq!(files.len(), known.len(), "{files:?}");
        for (pkg, path) in files {
            let stem = path.file_stem().and_then(|s| s.to_str()).expect("name");
            let ext = path
                .extension()
                .and_then(|s| s.to_str())
                .expect("extension");
            let kind = match ext {
                "srv" => Kind::Srv,
                "action" => Kind::Action,
                _ => Kind::Msg,
            };
            // A service and an action may share a name (OptimizeGait): the kind tells them apart.
            let d = known
                .iter()
                .find(|d| d.package == pkg && d.name == stem && d.kind == kind)
                .unwrap_or_else(|| panic!("{} has no definition", path.display()));
            let text = std::fs::read_to_string(&path).expect("readable");
            assert_eq!(d.text, text, "{}", path.display());
        }
    }

    #[test]
    fn diagnostic_levels_are_the_definitions_constants() {
        let declared: Vec<(String, u8)> = DiagnosticStatus::DEFINITION
            .text
            .lines()
            .filter_map(|l| l.strip_prefix("byte "))
            .filter_map(|l| l.split_once('='))
            .map(|(k, v)| (k.trim().to_string(), v.trim().parse().expect("a byte")))
            .collect();
        let ours = [
            ("OK", DiagnosticStatus::OK),
            ("WARN", DiagnosticStatus::WARN),
            ("ERROR", DiagnosticStatus::ERROR),
            ("STALE", DiagnosticStatus::STALE),
        ];
        let ours: Vec<(String, u8)> = ours.iter().map(|(k, v)| (k.to_string(), *v)).collect();
        assert_eq!(declared, ours);
    }

    #[test]
    fn the_checker_catches_drift() {
        // A struct with two fields swapped must not pass.
        #[derive(Serialize)]
        struct Swapped {
            success: bool,
            message: String,
        }
        #[derive(Serialize)]
        struct Reordered {
            message: String,
            success: bool,
        }
        let want = declared("std_srvs", SetBool::DEFINITION.parts().1);
        assert_eq!(
            shape_of(&Swapped {
                success: true,
                message: String::new()
            }),
            want
        );
        assert_ne!(
            shape_of(&Reordered {
                message: String::new(),
                success: true
            }),
            want
        );
    }

    #[test]
    fn cdr_bytes_of_a_zmp_state() {
        // Known answer: XCDR1 little endian, as every DDS peer decodes it.
        use ros2_client::dds::rustdds::serialization::{
            RepresentationIdentifier, to_writer_with_rep_id,
        };
        let z = ZmpState {
            header: Header {
                stamp: Time::new(3, 4),
                frame_id: "w".into(),
            },
            zmp_x: 1.0,
            phase: 2,
            gait_time: 0.5,
            ..Default::default()
        };
        let mut bytes = Vec::new();
        to_writer_with_rep_id(&mut bytes, &z, RepresentationIdentifier::CDR_LE)
            .expect("serializable");
        // sec, nanosec, string "w" (len 2 incl. NUL), pad to 8, 8 float64, phase, pad, float64.
        assert_eq!(&bytes[0..8], &[3, 0, 0, 0, 4, 0, 0, 0]);
        assert_eq!(&bytes[8..14], &[2, 0, 0, 0, b'w', 0]);
        assert_eq!(&bytes[16..24], &1.0f64.to_le_bytes());
        assert_eq!(bytes[80], 2);
        assert_eq!(&bytes[88..96], &0.5f64.to_le_bytes());
        assert_eq!(bytes.len(), 96);
    }
}
