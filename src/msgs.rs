//! Wire types: the ROS 2 messages and services the node speaks, as serde structs whose field
//! order is the CDR order. They match their `.msg` / `.srv` definitions field for field:
//! `re_gait_msgs` (in `msgs/` of this repository, checked by the test below against the files
//! themselves) and the standard `std_msgs`, `builtin_interfaces`, `trajectory_msgs`, `std_srvs`
//! and `diagnostic_msgs`.
//!
//! These are kept apart from the computation types ([`crate::gait::Setpoint`]): the node converts
//! at its edge.

use ros2_client::Message;
use serde::{Deserialize, Serialize};

pub use ros2_client::builtin_interfaces::{Duration, Time};

/// A ROS 2 type name as (package, type).
pub type TypeName = (&'static str, &'static str);

/// `trajectory_msgs/msg/JointTrajectory`.
pub const JOINT_TRAJECTORY_TYPE: TypeName = ("trajectory_msgs", "JointTrajectory");
/// `re_gait_msgs/msg/ZmpState`.
pub const ZMP_STATE_TYPE: TypeName = ("re_gait_msgs", "ZmpState");
/// `diagnostic_msgs/msg/DiagnosticArray`.
pub const DIAGNOSTIC_ARRAY_TYPE: TypeName = ("diagnostic_msgs", "DiagnosticArray");
/// `re_gait_msgs/srv/OptimizeGait`.
pub const OPTIMIZE_GAIT_TYPE: TypeName = ("re_gait_msgs", "OptimizeGait");
/// `std_srvs/srv/SetBool`.
pub const SET_BOOL_TYPE: TypeName = ("std_srvs", "SetBool");

/// `std_msgs/msg/Header`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// Time of the data, ROS time (system clock unless simulated).
    pub stamp: Time,
    /// The frame the data is expressed in.
    pub frame_id: String,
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
pub struct JointTrajectoryPoint {
    /// rad (or m for prismatic joints), in the order of `joint_names`.
    pub positions: Vec<f64>,
    /// rad/s.
    pub velocities: Vec<f64>,
    /// rad/s^2.
    pub accelerations: Vec<f64>,
    /// N m; left empty by this node.
    pub effort: Vec<f64>,
    /// When to reach this point, counted from `header.stamp`.
    pub time_from_start: Duration,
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
pub struct JointTrajectory {
    /// `stamp` is when the trajectory starts.
    pub header: Header,
    /// The joints, in the order of every point's arrays.
    pub joint_names: Vec<String>,
    /// Points with strictly increasing `time_from_start`.
    pub points: Vec<JointTrajectoryPoint>,
}

/// `re_gait_msgs/msg/ZmpState` (`msgs/msg/ZmpState.msg`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ZmpState {
    /// Same stamp as the `/joint_trajectory` message of the same tick; frame `world`.
    pub header: Header,
    /// Planned ZMP, world frame, m.
    pub zmp_x: f64,
    /// Planned ZMP, m.
    pub zmp_y: f64,
    /// Desired ZMP, m.
    pub desired_x: f64,
    /// Desired ZMP, m.
    pub desired_y: f64,
    /// Centre of mass, m.
    pub com_x: f64,
    /// Centre of mass, m.
    pub com_y: f64,
    /// Centre of mass, m.
    pub com_z: f64,
    /// Signed distance from the ZMP to the support polygon's edge, m, > 0 inside.
    pub margin: f64,
    /// 0 left stance, 1 right stance, 2 double stance (biped_interfaces/Phase numbering).
    pub phase: u8,
    /// s since the streamed gait started.
    pub gait_time: f64,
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
pub struct KeyValue {
    /// What is measured.
    pub key: String,
    /// Its value, as text.
    pub value: String,
}

/// `diagnostic_msgs/msg/DiagnosticStatus`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    /// [`DiagnosticStatus::OK`], [`DiagnosticStatus::WARN`], [`DiagnosticStatus::ERROR`] or
    /// [`DiagnosticStatus::STALE`] (a `byte` on the wire).
    pub level: u8,
    /// What is reported on, e.g. `re_gait: servo`.
    pub name: String,
    /// A one-line summary.
    pub message: String,
    /// The hardware it concerns.
    pub hardware_id: String,
    /// Measurements.
    pub values: Vec<KeyValue>,
}

impl DiagnosticStatus {
    /// Level: fine.
    pub const OK: u8 = 0;
    /// Level: degraded.
    pub const WARN: u8 = 1;
    /// Level: failing.
    pub const ERROR: u8 = 2;
    /// Level: no recent data.
    pub const STALE: u8 = 3;
}

/// `diagnostic_msgs/msg/DiagnosticArray`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticArray {
    /// When the statuses were collected.
    pub header: Header,
    /// One status per reported part.
    pub status: Vec<DiagnosticStatus>,
}

impl Message for Header {}
impl Message for JointTrajectoryPoint {}
impl Message for JointTrajectory {}
impl Message for ZmpState {}
impl Message for OptimizeGaitRequest {}
impl Message for OptimizeGaitResponse {}
impl Message for SetBoolRequest {}
impl Message for SetBoolResponse {}
impl Message for KeyValue {}
impl Message for DiagnosticStatus {}
impl Message for DiagnosticArray {}

#[cfg(test)]
mod schema_test {
    //! Checks every wire struct against its interface definition: the `.msg`/`.srv` files in
    //! `msgs/` (read from disk, so an edit to either side that is not made to the other fails) and
    //! the standard definitions written out below. A serde serializer records what a sample value
    //! of each struct emits (field names, primitive types, nesting, in order), and that is compared
    //! with the parsed definition.

    use super::*;
    use serde::ser::{self, Impossible, Serialize};
    use std::collections::BTreeMap;
    use std::fmt;

    // --- the shape a serde value emits -------------------------------------------------------

    /// A field type as emitted by serde, in ROS IDL terms.
    #[derive(Clone, Debug, PartialEq)]
    enum Shape {
        Prim(&'static str),
        Seq(Box<Shape>),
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
    struct SeqShape(Option<Shape>);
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
        type SerializeTuple = Impossible<Shape, Unsupported>;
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
            Ok(SeqShape(None))
        }
        fn serialize_tuple(self, _: usize) -> Result<Self::SerializeTuple, Unsupported> {
            unsupported("a tuple (fixed array)")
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
            Ok(Shape::Seq(Box::new(elem)))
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

    /// The standard definitions the node uses (field lines only, as in their `.msg` files).
    const STANDARD: &[(&str, &str)] = &[
        ("builtin_interfaces/Time", "int32 sec\nuint32 nanosec"),
        ("builtin_interfaces/Duration", "int32 sec\nuint32 nanosec"),
        (
            "std_msgs/Header",
            "builtin_interfaces/Time stamp\nstring frame_id",
        ),
        (
            "trajectory_msgs/JointTrajectory",
            "std_msgs/Header header\nstring[] joint_names\nJointTrajectoryPoint[] points",
        ),
        (
            "trajectory_msgs/JointTrajectoryPoint",
            "float64[] positions\nfloat64[] velocities\nfloat64[] accelerations\n\
             float64[] effort\nbuiltin_interfaces/Duration time_from_start",
        ),
        ("std_srvs/SetBool_Request", "bool data"),
        ("std_srvs/SetBool_Response", "bool success\nstring message"),
        ("diagnostic_msgs/KeyValue", "string key\nstring value"),
        (
            "diagnostic_msgs/DiagnosticStatus",
            "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\nbyte level\nstring name\n\
             string message\nstring hardware_id\nKeyValue[] values",
        ),
        (
            "diagnostic_msgs/DiagnosticArray",
            "std_msgs/Header header\nDiagnosticStatus[] status",
        ),
    ];

    /// Field lines of a definition: (type, name), comments, blank lines and constants dropped.
    fn fields(text: &str) -> Vec<(String, String)> {
        text.lines()
            .map(|l| l.split('#').next().unwrap_or("").trim())
            .filter(|l| !l.is_empty() && !l.contains('='))
            .map(|l| {
                let mut it = l.split_whitespace();
                let ty = it.next().expect("a type").to_string();
                let name = it
                    .next()
                    .unwrap_or_else(|| panic!("no field name in `{l}`"));
                (ty, name.to_string())
            })
            .collect()
    }

    /// All definitions by `pkg/Type`: the standard ones and every file under `msgs/`.
    fn definitions() -> BTreeMap<String, String> {
        let mut defs: BTreeMap<String, String> = STANDARD
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        let root = concat!(env!("CARGO_MANIFEST_DIR"), "/msgs");
        for (dir, ext) in [("msg", "msg"), ("srv", "srv")] {
            let entries = std::fs::read_dir(format!("{root}/{dir}")).expect("msgs/ directory");
            for e in entries {
                let path = e.expect("directory entry").path();
                if path.extension().and_then(|x| x.to_str()) != Some(ext) {
                    continue;
                }
                let stem = path
                    .file_stem()
                    .and_then(|s| s.to_str())
                    .expect("file name");
                let text = std::fs::read_to_string(&path).expect("readable definition");
                if ext == "msg" {
                    defs.insert(format!("re_gait_msgs/{stem}"), text);
                } else {
                    let (req, resp) = text
                        .split_once("\n---")
                        .unwrap_or_else(|| panic!("{} lacks `---`", path.display()));
                    defs.insert(format!("re_gait_msgs/{stem}_Request"), req.to_string());
                    defs.insert(format!("re_gait_msgs/{stem}_Response"), resp.to_string());
                }
            }
        }
        defs
    }

    /// The shape a definition declares, nested types resolved (`Type` means `pkg/Type`).
    fn declared(defs: &BTreeMap<String, String>, full: &str) -> Shape {
        let pkg = full.split('/').next().expect("package");
        let text = defs
            .get(full)
            .unwrap_or_else(|| panic!("no definition of {full}"));
        let mut out = Vec::new();
        for (ty, name) in fields(text) {
            let (base, seq) = match ty.strip_suffix("[]") {
                Some(b) => (b, true),
                None => (ty.as_str(), false),
            };
            let elem = match base {
                "bool" | "int8" | "int16" | "int32" | "int64" | "uint8" | "uint16" | "uint32"
                | "uint64" | "float32" | "float64" | "string" => Shape::Prim(primitive_name(base)),
                "byte" | "char" => Shape::Prim("uint8"),
                t if t.contains('/') => declared(defs, t),
                t => declared(defs, &format!("{pkg}/{t}")),
            };
            let s = if seq {
                Shape::Seq(Box::new(elem))
            } else {
                elem
            };
            out.push((name, s));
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
        .expect("a primitive")
    }

    // --- samples: one element in every sequence, so the element type is seen ----------------

    fn header() -> Header {
        Header {
            stamp: Time::new(1, 2),
            frame_id: "world".into(),
        }
    }

    fn check<T: Serialize>(defs: &BTreeMap<String, String>, full: &str, sample: &T) {
        assert_eq!(
            shape_of(sample),
            declared(defs, full),
            "the Rust struct for {full} does not match its definition"
        );
    }

    #[test]
    fn wire_structs_match_their_definitions() {
        let defs = definitions();
        let point = JointTrajectoryPoint {
            positions: vec![0.0],
            velocities: vec![0.0],
            accelerations: vec![0.0],
            effort: vec![0.0],
            time_from_start: Duration::from_secs(1),
        };
        let traj = JointTrajectory {
            header: header(),
            joint_names: vec!["j".into()],
            points: vec![point],
        };
        check(&defs, "trajectory_msgs/JointTrajectory", &traj);
        let zmp = ZmpState {
            header: header(),
            ..Default::default()
        };
        check(&defs, "re_gait_msgs/ZmpState", &zmp);
        check(
            &defs,
            "re_gait_msgs/OptimizeGait_Request",
            &OptimizeGaitRequest::default(),
        );
        let resp = OptimizeGaitResponse {
            joint_names: vec!["j".into()],
            key_poses: vec![0.0],
            ..Default::default()
        };
        check(&defs, "re_gait_msgs/OptimizeGait_Response", &resp);
        check(
            &defs,
            "std_srvs/SetBool_Request",
            &SetBoolRequest::default(),
        );
        check(
            &defs,
            "std_srvs/SetBool_Response",
            &SetBoolResponse::default(),
        );
        let diag = DiagnosticArray {
            header: header(),
            status: vec![DiagnosticStatus {
                values: vec![KeyValue::default()],
                ..Default::default()
            }],
        };
        check(&defs, "diagnostic_msgs/DiagnosticArray", &diag);
    }

    #[test]
    fn every_interface_file_has_a_struct() {
        // The structs checked above; a new file under msgs/ must be added there too.
        let covered = [
            "re_gait_msgs/ZmpState",
            "re_gait_msgs/OptimizeGait_Request",
            "re_gait_msgs/OptimizeGait_Response",
        ];
        for name in definitions()
            .keys()
            .filter(|k| k.starts_with("re_gait_msgs/"))
        {
            assert!(
                covered.contains(&name.as_str()),
                "{name} has no Rust struct"
            );
        }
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
        let defs = definitions();
        let want = declared(&defs, "std_srvs/SetBool_Response");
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
