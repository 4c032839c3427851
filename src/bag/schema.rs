//! What a bag stores about each topic the node records: the full `ros2msg` definition of its type
//! (the type's own text, then every nested type after a separator line, as rosbag2 writes it) and
//! the QoS the node offers, as the YAML rosbag2 keeps in `offered_qos_profiles`.

/// The line between two definitions in a `ros2msg` schema: 80 `=`.
pub const SEPARATOR: &str =
    "================================================================================";

const HEADER: &str = "\
# Timestamp and coordinate frame of the data.
builtin_interfaces/Time stamp
string frame_id
";

const TIME: &str = "\
# A point in time: seconds and nanoseconds since the epoch.
int32 sec
uint32 nanosec
";

const DURATION: &str = "\
# A span of time in seconds and nanoseconds.
int32 sec
uint32 nanosec
";

const JOINT_TRAJECTORY: &str = "\
# Points for a set of joints, each due at its time_from_start after header.stamp.
std_msgs/Header header
string[] joint_names
JointTrajectoryPoint[] points
";

const JOINT_TRAJECTORY_POINT: &str = "\
# One point: one value per joint in each non-empty array.
float64[] positions
float64[] velocities
float64[] accelerations
float64[] effort
builtin_interfaces/Duration time_from_start
";

const DIAGNOSTIC_ARRAY: &str = "\
# The statuses of the reported parts at one time.
std_msgs/Header header
DiagnosticStatus[] status
";

const DIAGNOSTIC_STATUS: &str = "\
# The state of one part.
byte OK=0
byte WARN=1
byte ERROR=2
byte STALE=3
byte level
string name
string message
string hardware_id
KeyValue[] values
";

const KEY_VALUE: &str = "\
# One named measurement, as text.
string key
string value
";

/// This repository's `msgs/msg/ZmpState.msg`, so the bag carries the file as it is.
const ZMP_STATE: &str = include_str!("../../msgs/msg/ZmpState.msg");

/// A `ros2msg` schema: the main text, then `(name, text)` of every nested type.
fn compose(main: &str, nested: &[(&str, &str)]) -> String {
    let mut s = String::from(main);
    for (name, text) in nested {
        if !s.ends_with('\n') {
            s.push('\n');
        }
        s.push_str(SEPARATOR);
        s.push_str("\nMSG: ");
        s.push_str(name);
        s.push('\n');
        s.push_str(text);
    }
    s
}

/// The `ros2msg` schema of a type the node publishes, by its full name (`pkg/msg/Type`).
pub fn definition(type_name: &str) -> Option<String> {
    let header = [
        ("std_msgs/Header", HEADER),
        ("builtin_interfaces/Time", TIME),
    ];
    match type_name {
        "trajectory_msgs/msg/JointTrajectory" => Some(compose(
            JOINT_TRAJECTORY,
            &[
                header[0],
                header[1],
                (
                    "trajectory_msgs/JointTrajectoryPoint",
                    JOINT_TRAJECTORY_POINT,
                ),
                ("builtin_interfaces/Duration", DURATION),
            ],
        )),
        "re_gait_msgs/msg/ZmpState" => Some(compose(ZMP_STATE, &header)),
        "diagnostic_msgs/msg/DiagnosticArray" => Some(compose(
            DIAGNOSTIC_ARRAY,
            &[
                header[0],
                header[1],
                ("diagnostic_msgs/DiagnosticStatus", DIAGNOSTIC_STATUS),
                ("diagnostic_msgs/KeyValue", KEY_VALUE),
            ],
        )),
        _ => None,
    }
}

/// rosbag2's way of writing an infinite QoS duration (as `rmw` reports it).
const INFINITE: &str = "{sec: 9223372036, nsec: 854775807}";

/// The offered QoS of the node's streams ([`crate::node::stream_qos`]: reliable, keep-last 10,
/// volatile, automatic liveliness, no deadline or lifespan) as rosbag2's v9 YAML list.
pub fn stream_qos_yaml(depth: u32) -> String {
    format!(
        "- history: keep_last\n  depth: {depth}\n  reliability: reliable\n  durability: volatile\n  \
         deadline: {INFINITE}\n  lifespan: {INFINITE}\n  liveliness: automatic\n  \
         liveliness_lease_duration: {INFINITE}\n  avoid_ros_namespace_conventions: false\n"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nested_types_follow_separators() {
        let d = definition("trajectory_msgs/msg/JointTrajectory").expect("known");
        assert_eq!(d.matches(SEPARATOR).count(), 4);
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
        let z = definition("re_gait_msgs/msg/ZmpState").expect("known");
        assert!(z.contains("uint8 phase") && z.contains("MSG: builtin_interfaces/Time"));
        assert!(definition("std_msgs/msg/String").is_none());
    }

    #[test]
    fn qos_is_yaml_rosbags_reads() {
        let v: serde_yaml::Value = serde_yaml::from_str(&stream_qos_yaml(10)).expect("yaml");
        assert_eq!(v[0]["depth"], 10);
        assert_eq!(v[0]["reliability"], "reliable");
        assert_eq!(v[0]["deadline"]["nsec"], 854775807);
    }
}
