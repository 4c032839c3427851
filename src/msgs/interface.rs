//! Each interface the node speaks, defined once: its package, its name and the text of its
//! `.msg`/`.srv`/`.action` file (this package's under `msgs/msg`, `msgs/srv` and `msgs/action`,
//! the standard ones under `msgs/std/<package>/`). The DDS type name, rosbag2's type name and the `ros2msg` schema a bag
//! stores are derived from these.

/// The line between two definitions in a `ros2msg` schema: 80 `=`.
pub(crate) const SEPARATOR: &str =
    "================================================================================";

/// Whether a definition is a message, a service or an action.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A `.msg`.
    Msg,
    /// A `.srv`: request, `---`, response.
    Srv,
    /// An `.action`: goal, `---`, result, `---`, feedback.
    Action,
}

impl Kind {
    fn dir(self) -> &'static str {
        match self {
            Kind::Msg => "msg",
            Kind::Srv => "srv",
            Kind::Action => "action",
        }
    }
}

/// One interface: where it belongs, what it is called, what its file says.
#[derive(Debug, PartialEq, Eq)]
pub struct Definition {
    /// The ROS package, e.g. `std_msgs`.
    pub package: &'static str,
    /// The type, e.g. `Header`.
    pub name: &'static str,
    /// Message or service.
    pub kind: Kind,
    /// The file's text, comments included.
    pub text: &'static str,
}

/// A wire struct that is a whole message.
pub(crate) trait RosMessage {
    /// Its definition.
    const DEFINITION: &'static Definition;
}

/// A service: its request and response structs and its definition.
pub trait RosService {
    /// The request struct.
    type Request;
    /// The response struct.
    type Response;
    /// Its definition.
    const DEFINITION: &'static Definition;
}

/// An action: its goal, result and feedback structs and its definition. On the wire ros2-client
/// wraps them (`SendGoalRequest<Goal>`, `GetResultResponse<Result>`, `FeedbackMessage<Feedback>`)
/// under the type names rosidl gives the action's parts (`package::action::dds_::Name_...`).
pub trait RosAction {
    /// The goal struct.
    type Goal;
    /// The result struct.
    type Result;
    /// The feedback struct.
    type Feedback;
    /// Its definition.
    const DEFINITION: &'static Definition;
}

/// The definition of `$pkg/$name`, read from `msgs/std/$pkg/$name.msg` (or `.srv`).
macro_rules! standard {
    ($kind:ident, $pkg:literal, $name:literal, $ext:literal) => {
        Definition {
            package: $pkg,
            name: $name,
            kind: Kind::$kind,
            text: include_str!(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/msgs/std/",
                $pkg,
                "/",
                $name,
                ".",
                $ext
            )),
        }
    };
}

/// The definition of `re_gait_msgs/$name`, read from `msgs/msg/$name.msg` (or `srv/...srv`).
macro_rules! own {
    ($kind:ident, $name:literal, $ext:literal) => {
        Definition {
            package: "re_gait_msgs",
            name: $name,
            kind: Kind::$kind,
            text: include_str!(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/msgs/",
                $ext,
                "/",
                $name,
                ".",
                $ext
            )),
        }
    };
}

pub(crate) const TIME: Definition = standard!(Msg, "builtin_interfaces", "Time", "msg");
pub(crate) const DURATION: Definition = standard!(Msg, "builtin_interfaces", "Duration", "msg");
pub(crate) const HEADER: Definition = standard!(Msg, "std_msgs", "Header", "msg");
pub(crate) const JOINT_TRAJECTORY: Definition =
    standard!(Msg, "trajectory_msgs", "JointTrajectory", "msg");
pub(crate) const JOINT_TRAJECTORY_POINT: Definition =
    standard!(Msg, "trajectory_msgs", "JointTrajectoryPoint", "msg");
pub(crate) const DIAGNOSTIC_ARRAY: Definition =
    standard!(Msg, "diagnostic_msgs", "DiagnosticArray", "msg");
pub(crate) const DIAGNOSTIC_STATUS: Definition =
    standard!(Msg, "diagnostic_msgs", "DiagnosticStatus", "msg");
pub(crate) const KEY_VALUE: Definition = standard!(Msg, "diagnostic_msgs", "KeyValue", "msg");
pub(crate) const SET_BOOL: Definition = standard!(Srv, "std_srvs", "SetBool", "srv");
pub(crate) const QUATERNION: Definition = standard!(Msg, "geometry_msgs", "Quaternion", "msg");
pub(crate) const VECTOR3: Definition = standard!(Msg, "geometry_msgs", "Vector3", "msg");
pub(crate) const IMU: Definition = standard!(Msg, "sensor_msgs", "Imu", "msg");
pub(crate) const WRENCH: Definition = standard!(Msg, "geometry_msgs", "Wrench", "msg");
pub(crate) const WRENCH_STAMPED: Definition =
    standard!(Msg, "geometry_msgs", "WrenchStamped", "msg");
pub(crate) const TRIGGER: Definition = standard!(Srv, "std_srvs", "Trigger", "srv");
pub(crate) const CLOCK: Definition = standard!(Msg, "rosgraph_msgs", "Clock", "msg");
pub(crate) const ZMP_STATE: Definition = own!(Msg, "ZmpState", "msg");
pub(crate) const OPTIMIZE_GAIT: Definition = own!(Srv, "OptimizeGait", "srv");
pub(crate) const OPTIMIZE_GAIT_ACTION: Definition = own!(Action, "OptimizeGait", "action");

/// Every message definition, where nested field types are looked up.
pub(crate) const MESSAGES: &[&Definition] = &[
    &TIME,
    &DURATION,
    &HEADER,
    &JOINT_TRAJECTORY,
    &JOINT_TRAJECTORY_POINT,
    &DIAGNOSTIC_ARRAY,
    &DIAGNOSTIC_STATUS,
    &KEY_VALUE,
    &CLOCK,
    &QUATERNION,
    &VECTOR3,
    &IMU,
    &WRENCH,
    &WRENCH_STAMPED,
    &ZMP_STATE,
];

/// Every service definition.
#[cfg(test)]
pub(crate) const SERVICES: &[&Definition] = &[&SET_BOOL, &TRIGGER, &OPTIMIZE_GAIT];

/// Every action definition.
#[cfg(test)]
pub(crate) const ACTIONS: &[&Definition] = &[&OPTIMIZE_GAIT_ACTION];

/// The primitive field types of the ROS 2 interface language.
const PRIMITIVES: [&str; 15] = [
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring",
];

/// One field line: its type as written (`float64[]`, `JointTrajectoryPoint[]`, ...) and name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Field<'a> {
    pub(crate) ty: &'a str,
    pub(crate) name: &'a str,
}

impl<'a> Field<'a> {
    /// The element type without array or string bounds (`float64[<=3]` -> `float64`).
    pub(crate) fn base(&self) -> &'a str {
        let t = self.ty.split('[').next().unwrap_or(self.ty);
        t.split("<=").next().unwrap_or(t)
    }

    /// Whether the field is an array (`[]`, `[N]` or `[<=N]`).
    #[cfg(test)]
    pub(crate) fn is_array(&self) -> bool {
        self.ty.contains('[')
    }

    /// The nested type as (package, type), `None` for a primitive; a bare `Type` is in `package`.
    pub(crate) fn nested(&self, package: &'a str) -> Option<(&'a str, &'a str)> {
        let base = self.base();
        if PRIMITIVES.contains(&base) {
            return None;
        }
        let mut parts = base.split('/');
        let first = parts.next().unwrap_or(base);
        Some(match parts.next_back() {
            Some(last) => (first, last),
            None => (package, first),
        })
    }
}

/// The field lines of a definition (one part of a service), in order: comments, blank lines and
/// constants (`byte OK=0`) left out.
pub(crate) fn fields(text: &str) -> Vec<Field<'_>> {
    text.lines()
        .map(|l| l.split('#').next().unwrap_or("").trim())
        .filter(|l| !l.is_empty() && !l.contains('='))
        .map(|l| {
            let mut it = l.split_whitespace();
            Field {
                ty: it.next().unwrap_or(""),
                name: it.next().unwrap_or(""),
            }
        })
        .collect()
}

/// The message `package/name`, if it is one of [`MESSAGES`].
pub(crate) fn lookup(package: &str, name: &str) -> Option<&'static Definition> {
    MESSAGES
        .iter()
        .copied()
        .find(|d| d.package == package && d.name == name)
}

impl Definition {
    /// `package/msg/Type` (or `package/srv/Type`, `package/action/Type`): the type name in
    /// rosbag2's metadata and MCAP channels, and the one `ros2 action` is given.
    pub(crate) fn full_name(&self) -> String {
        format!("{}/{}/{}", self.package, self.kind.dir(), self.name)
    }

    /// The request and response texts of a service (an action's goal and result); a message's
    /// whole text and `""`.
    #[cfg(test)]
    pub(crate) fn parts(&self) -> (&'static str, &'static str) {
        let s = self.sections();
        (s[0], s.get(1).copied().unwrap_or(""))
    }

    /// The texts between the `---` lines: one for a message, request and response for a
    /// service, goal, result and feedback for an action.
    #[cfg(test)]
    pub(crate) fn sections(&self) -> Vec<&'static str> {
        let mut out = Vec::new();
        let mut rest = self.text;
        while let Some((part, tail)) = rest.split_once("\n---") {
            out.push(part);
            rest = tail.strip_prefix('\n').unwrap_or(tail);
        }
        out.push(rest);
        out
    }

    /// The message types its fields use, directly or through other nested types, each once, in
    /// depth-first order of first use.
    ///
    /// # Panics
    ///
    /// If a field names a type that is not in [`MESSAGES`] (every definition is checked by a
    /// test).
    pub(crate) fn nested(&self) -> Vec<&'static Definition> {
        fn walk(d: &Definition, out: &mut Vec<&'static Definition>) {
            for f in fields(d.text) {
                let Some((pkg, name)) = f.nested(d.package) else {
                    continue;
                };
                let n = lookup(pkg, name).unwrap_or_else(|| {
                    panic!(
                        "{}/{}: field {} has type {pkg}/{name}, which has no definition",
                        d.package, d.name, f.name
                    )
                });
                if !out.contains(&n) {
                    out.push(n);
                    walk(n, out);
                }
            }
        }
        let mut out = Vec::new();
        walk(self, &mut out);
        out
    }

    /// The `ros2msg` schema rosbag2 stores for a message: its text, then for every nested type
    /// (depth first, each once) a line of 80 `=`, `MSG: package/Type` and that type's text.
    pub(crate) fn schema(&self) -> String {
        let mut s = String::from(self.text);
        for n in self.nested() {
            if !s.ends_with('\n') {
                s.push('\n');
            }
            s.push_str(SEPARATOR);
            s.push_str("\nMSG: ");
            s.push_str(n.package);
            s.push('/');
            s.push_str(n.name);
            s.push('\n');
            s.push_str(n.text);
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schema_is_the_text_then_each_nested_type() {
        // Known answer, assembled from the files: ZmpState uses Header, which uses Time.
        let sep = format!("{SEPARATOR}\n");
        let mut want = ZMP_STATE.text.to_string();
        if !want.ends_with('\n') {
            want.push('\n');
        }
        want += &format!("{sep}MSG: std_msgs/Header\n{}", HEADER.text);
        want += &format!("{sep}MSG: builtin_interfaces/Time\n{}", TIME.text);
        assert_eq!(ZMP_STATE.schema(), want);
        assert_eq!(ZMP_STATE.full_name(), "re_gait_msgs/msg/ZmpState");
        assert_eq!(SET_BOOL.full_name(), "std_srvs/srv/SetBool");
        assert_eq!(
            OPTIMIZE_GAIT_ACTION.full_name(),
            "re_gait_msgs/action/OptimizeGait"
        );
    }

    #[test]
    fn nested_types_follow_separators() {
        let d = JOINT_TRAJECTORY.schema();
        assert_eq!(d.matches(SEPARATOR).count(), 4);
        let heads: Vec<&str> = d.lines().filter(|l| l.starts_with("MSG: ")).collect();
        assert_eq!(
            heads,
            [
                "MSG: std_msgs/Header",
                "MSG: builtin_interfaces/Time",
                "MSG: trajectory_msgs/JointTrajectoryPoint",
                "MSG: builtin_interfaces/Duration",
            ]
        );
        let point = d
            .find("\nMSG: trajectory_msgs/JointTrajectoryPoint\n")
            .expect("the nested point type has its own section");
        let next = d[point + 1..]
            .find("\nMSG: ")
            .map_or(d.len(), |i| point + 1 + i);
        assert!(
            d[point..next].contains("\nfloat64[] positions"),
            "the point's section holds its fields"
        );
        let diag: Vec<String> = DIAGNOSTIC_ARRAY
            .nested()
            .iter()
            .map(|n| n.name.to_string())
            .collect();
        assert_eq!(diag, ["Header", "Time", "DiagnosticStatus", "KeyValue"]);
    }

    #[test]
    fn every_nested_type_has_a_definition() {
        for d in MESSAGES.iter().chain(SERVICES).chain(ACTIONS) {
            for f in d.sections().into_iter().flat_map(fields) {
                assert!(!f.name.is_empty(), "{}: `{}` has no name", d.name, f.ty);
                if let Some((pkg, name)) = f.nested(d.package) {
                    assert!(lookup(pkg, name).is_some(), "{}: no {pkg}/{name}", d.name);
                }
            }
            if d.kind == Kind::Msg {
                assert!(d.schema().starts_with(d.text));
            }
        }
        assert!(lookup("std_msgs", "String").is_none());
    }

    #[test]
    fn field_types_parse() {
        let f = |ty| Field { ty, name: "x" };
        assert_eq!(f("float64[<=3]").base(), "float64");
        assert_eq!(f("string<=8").base(), "string");
        assert!(f("float64[4]").is_array() && !f("float64").is_array());
        assert_eq!(
            f("KeyValue[]").nested("diagnostic_msgs"),
            Some(("diagnostic_msgs", "KeyValue"))
        );
        assert_eq!(
            f("std_msgs/Header").nested("x"),
            Some(("std_msgs", "Header"))
        );
        assert_eq!(
            f("std_msgs/msg/Header").nested("x"),
            Some(("std_msgs", "Header"))
        );
        assert_eq!(f("byte").nested("x"), None);
        let (q, a) = SET_BOOL.parts();
        assert_eq!(
            fields(q),
            [Field {
                ty: "bool",
                name: "data"
            }]
        );
        assert_eq!(fields(a).len(), 2);
        let s = OPTIMIZE_GAIT_ACTION.sections();
        assert_eq!(s.len(), 3, "goal, result, feedback");
        assert_eq!(fields(s[2])[0].name, "iteration");
    }

    /// The action's goal is the service's request and its result the service's response, field
    /// for field: the conversions between them (`msgs.rs`) rely on it.
    #[test]
    fn the_action_speaks_the_services_fields() {
        let (q, a) = OPTIMIZE_GAIT.parts();
        let (g, r) = OPTIMIZE_GAIT_ACTION.parts();
        assert_eq!(fields(g), fields(q));
        assert_eq!(fields(r), fields(a));
    }
}
