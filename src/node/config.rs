//! The node's parameters: a serde schema with units, defaults and bounds, validated once at start,
//! read from the `node:` section of a ROS 2 params file
//! (`re_gait: {ros__parameters: {node: {...}}}`), plus the environment the node reads
//! (`ROS_DOMAIN_ID`, `RMW_IMPLEMENTATION`).

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Where the node section sits in a params file, for error messages.
const NODE_SECTION: &str = "re_gait.ros__parameters.node";

/// Which ROS 2 service wire mapping the node's servers and the `call` clients use.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ServiceMappingParam {
    /// rmw_fastrtps style (the request identity in inline QoS): the ROS 2 default RMW.
    Enhanced,
    /// rmw_cyclonedds style (a 16-byte request header before the body).
    Cyclone,
    /// Cyclone when `RMW_IMPLEMENTATION=rmw_cyclonedds_cpp`, else Enhanced.
    #[default]
    Auto,
}

/// The two concrete mappings (what `auto` resolves to).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mapping {
    /// See [`ServiceMappingParam::Enhanced`].
    Enhanced,
    /// See [`ServiceMappingParam::Cyclone`].
    Cyclone,
}

impl Mapping {
    /// Lower-case name, as in the params file.
    pub fn name(self) -> &'static str {
        match self {
            Mapping::Enhanced => "enhanced",
            Mapping::Cyclone => "cyclone",
        }
    }
}

impl ServiceMappingParam {
    /// The concrete mapping, given the value of `RMW_IMPLEMENTATION` (if set).
    pub(crate) fn resolve(self, rmw_implementation: Option<&str>) -> Mapping {
        match self {
            ServiceMappingParam::Enhanced => Mapping::Enhanced,
            ServiceMappingParam::Cyclone => Mapping::Cyclone,
            ServiceMappingParam::Auto => match rmw_implementation.map(str::trim) {
                Some("rmw_cyclonedds_cpp") => Mapping::Cyclone,
                _ => Mapping::Enhanced,
            },
        }
    }

    /// [`Self::resolve`] with this process's environment.
    pub fn resolve_from_env(self) -> Mapping {
        self.resolve(std::env::var("RMW_IMPLEMENTATION").ok().as_deref())
    }
}

/// Parameters of the ROS 2 node shell.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NodeParams {
    /// Servo loop rate, Hz: one `/joint_trajectory` and one `/zmp` message per tick.
    /// Default 100, bounds [1, 1000].
    pub servo_rate_hz: f64,
    /// Points in each `/joint_trajectory` message, point k due at `(k + 1) / servo_rate_hz` s
    /// after the stamp. Default 4: the controller keeps following the plan through three late or
    /// lost messages instead of stopping at the end of a one-point trajectory. Bounds [1, 100].
    pub lookahead_points: u32,
    /// Service wire mapping: `enhanced`, `cyclone` or `auto` (default: from
    /// `RMW_IMPLEMENTATION`).
    pub service_mapping: ServiceMappingParam,
    /// Period of `/diagnostics`, s. Default 1.0, bounds [0.1, 60].
    pub diagnostics_period_s: f64,
    /// Real-time (SCHED_FIFO) priority of the servo thread, as ros2_control's controller manager
    /// uses for its loop; 0 keeps the normal scheduler. Default 50, bounds [0, 99]. Needs
    /// CAP_SYS_NICE or an rtprio limit (`ulimit -r`); without either the node warns and runs at
    /// normal priority.
    pub servo_priority: u32,
    /// Record `/joint_trajectory`, `/zmp` and `/diagnostics` as published into this new rosbag2
    /// bag directory (MCAP storage); empty: do not record. `re-gait node --record DIR` sets it.
    pub record_dir: String,
    /// Chunk compression of the recording: `zstd` (default), `lz4` or `none`.
    pub record_compression: crate::bag::Compression,
    /// Target uncompressed size of a recording's chunks, KiB. Default 1024, bounds [16, 65536].
    /// A chunk is also written out at least once a second.
    pub record_chunk_kib: u32,
}

impl Default for NodeParams {
    fn default() -> Self {
        NodeParams {
            servo_rate_hz: 100.0,
            lookahead_points: 4,
            service_mapping: ServiceMappingParam::Auto,
            diagnostics_period_s: 1.0,
            servo_priority: 50,
            record_dir: String::new(),
            record_compression: crate::bag::Compression::Zstd,
            record_chunk_kib: 1024,
        }
    }
}

/// A bad parameter, params file or environment variable.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file cannot be read.
    #[error("cannot read params file {}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The file is not YAML, or a value has the wrong type, an unknown key or is out of bounds.
    #[error("params file {}: {detail}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parser's message, with the key path.
        detail: String,
    },
    /// A value is outside its bounds.
    #[error("{NODE_SECTION}.{field} = {value} is outside {bound}")]
    OutOfRange {
        /// The parameter.
        field: &'static str,
        /// Its value.
        value: String,
        /// The allowed range, with the unit.
        bound: &'static str,
    },
    /// An environment variable is malformed.
    #[error("{name}={value:?} is not valid: {expected}")]
    Env {
        /// The variable.
        name: &'static str,
        /// Its value.
        value: String,
        /// What it should be.
        expected: &'static str,
    },
}

impl NodeParams {
    /// Check every bound; the error names the field and the bound.
    pub(crate) fn validate(&self) -> Result<(), ConfigError> {
        check_f64(
            "servo_rate_hz",
            self.servo_rate_hz,
            1.0,
            1000.0,
            "[1, 1000] Hz",
        )?;
        if !(1..=100).contains(&self.lookahead_points) {
            return Err(ConfigError::OutOfRange {
                field: "lookahead_points",
                value: self.lookahead_points.to_string(),
                bound: "[1, 100] points",
            });
        }
        if self.servo_priority > 99 {
            return Err(ConfigError::OutOfRange {
                field: "servo_priority",
                value: self.servo_priority.to_string(),
                bound: "[0, 99] (SCHED_FIFO priority; 0: normal scheduling)",
            });
        }
        if !(16..=65536).contains(&self.record_chunk_kib) {
            return Err(ConfigError::OutOfRange {
                field: "record_chunk_kib",
                value: self.record_chunk_kib.to_string(),
                bound: "[16, 65536] KiB",
            });
        }
        check_f64(
            "diagnostics_period_s",
            self.diagnostics_period_s,
            0.1,
            60.0,
            "[0.1, 60] s",
        )
    }

    /// Read the `node:` section of the ROS 2 params file at `path` and validate it. A file
    /// without a `node:` section gives the defaults; other sections of `ros__parameters` belong to
    /// other parts of the program and are not looked at here.
    pub fn from_params_file(path: &Path) -> Result<NodeParams, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let params = Self::from_params_str(&text).map_err(|detail| ConfigError::Parse {
            path: path.to_path_buf(),
            detail,
        })?;
        params.validate().map_err(|e| ConfigError::Parse {
            path: path.to_path_buf(),
            detail: e.to_string(),
        })?;
        Ok(params)
    }

    /// Parse the `node:` section of params-file text (not validated).
    pub(crate) fn from_params_str(text: &str) -> Result<NodeParams, String> {
        let doc: serde_yaml::Value = serde_yaml::from_str(text).map_err(|e| e.to_string())?;
        let root = doc
            .as_mapping()
            .ok_or("expected a mapping with a `re_gait:` key at the top")?;
        // ROS 2 accepts the node name with or without the leading slash, or the wildcard.
        let node = ["re_gait", "/re_gait", "/**"]
            .iter()
            .find_map(|k| root.get(*k))
            .ok_or("no `re_gait:` section (the node is named re_gait)")?;
        let ros = node
            .get("ros__parameters")
            .ok_or("no `re_gait: ros__parameters:` section")?;
        Self::from_section(ros.get("node"))
    }

    /// Parse the `node:` section itself (`None`: absent, the defaults; not validated). For a
    /// caller that has already split the params file into its sections.
    pub(crate) fn from_section(node: Option<&serde_yaml::Value>) -> Result<NodeParams, String> {
        match node {
            None => Ok(NodeParams::default()),
            Some(v) => {
                serde_yaml::from_value(v.clone()).map_err(|e| format!("{NODE_SECTION}: {e}"))
            }
        }
    }
}

fn check_f64(
    field: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
    bound: &'static str,
) -> Result<(), ConfigError> {
    // Written so that NaN fails too.
    if value >= lo && value <= hi {
        Ok(())
    } else {
        Err(ConfigError::OutOfRange {
            field,
            value: value.to_string(),
            bound,
        })
    }
}

/// The DDS domain from the value of `ROS_DOMAIN_ID` (unset or empty: 0), as ROS 2 reads it.
pub(crate) fn domain_id(value: Option<&str>) -> Result<u16, ConfigError> {
    let v = match value.map(str::trim) {
        None | Some("") => return Ok(0),
        Some(v) => v,
    };
    match v.parse::<u16>() {
        Ok(d) if d <= 232 => Ok(d),
        _ => Err(ConfigError::Env {
            name: "ROS_DOMAIN_ID",
            value: v.to_string(),
            expected: "an integer in [0, 232]",
        }),
    }
}

/// [`domain_id`] from this process's environment.
pub fn domain_id_from_env() -> Result<u16, ConfigError> {
    domain_id(std::env::var("ROS_DOMAIN_ID").ok().as_deref())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        NodeParams::default().validate().expect("valid defaults");
    }

    #[test]
    fn reads_the_node_section_and_ignores_others() {
        let p = NodeParams::from_params_str(
            "re_gait:\n  ros__parameters:\n    gait: {step_length_m: 0.05}\n    node:\n      \
             servo_rate_hz: 1000\n      service_mapping: cyclone\n",
        )
        .expect("parses");
        assert_eq!(p.servo_rate_hz, 1000.0);
        assert_eq!(p.service_mapping, ServiceMappingParam::Cyclone);
        assert_eq!(p.lookahead_points, 4);
        p.validate().expect("valid");
    }

    #[test]
    fn no_node_section_gives_defaults() {
        let p = NodeParams::from_params_str("/re_gait:\n  ros__parameters: {}\n").expect("parses");
        assert_eq!(p, NodeParams::default());
    }

    #[test]
    fn unknown_key_is_named() {
        let e = NodeParams::from_params_str(
            "re_gait:\n  ros__parameters:\n    node:\n      servo_rate: 100\n",
        )
        .expect_err("unknown key");
        assert!(e.contains("re_gait.ros__parameters.node"), "{e}");
        assert!(e.contains("servo_rate"), "{e}");
    }

    #[test]
    fn wrong_shape_is_explained() {
        assert!(
            NodeParams::from_params_str("- 1\n- 2\n")
                .expect_err("not a mapping")
                .contains("re_gait")
        );
        assert!(
            NodeParams::from_params_str("other_node:\n  ros__parameters: {}\n")
                .expect_err("no section")
                .contains("re_gait")
        );
        assert!(NodeParams::from_params_str("re_gait: [").is_err());
    }

    #[test]
    fn bounds_name_field_and_range() {
        for (p, field) in [
            (
                NodeParams {
                    servo_rate_hz: 1500.0,
                    ..Default::default()
                },
                "servo_rate_hz",
            ),
            (
                NodeParams {
                    servo_rate_hz: f64::NAN,
                    ..Default::default()
                },
                "servo_rate_hz",
            ),
            (
                NodeParams {
                    lookahead_points: 0,
                    ..Default::default()
                },
                "lookahead_points",
            ),
            (
                NodeParams {
                    diagnostics_period_s: 0.0,
                    ..Default::default()
                },
                "diagnostics_period_s",
            ),
            (
                NodeParams {
                    servo_priority: 100,
                    ..Default::default()
                },
                "servo_priority",
            ),
        ] {
            let msg = p.validate().expect_err("out of range").to_string();
            assert!(msg.contains(field) && msg.contains('['), "{msg}");
        }
    }

    #[test]
    fn mapping_follows_rmw_implementation_when_auto() {
        let auto = ServiceMappingParam::Auto;
        assert_eq!(auto.resolve(None), Mapping::Enhanced);
        assert_eq!(auto.resolve(Some("rmw_fastrtps_cpp")), Mapping::Enhanced);
        assert_eq!(auto.resolve(Some("rmw_cyclonedds_cpp")), Mapping::Cyclone);
        assert_eq!(
            ServiceMappingParam::Enhanced.resolve(Some("rmw_cyclonedds_cpp")),
            Mapping::Enhanced
        );
    }

    #[test]
    fn domain_id_as_ros_reads_it() {
        assert_eq!(domain_id(None).expect("unset"), 0);
        assert_eq!(domain_id(Some("")).expect("empty"), 0);
        assert_eq!(domain_id(Some("42")).expect("42"), 42);
        assert!(domain_id(Some("233")).is_err());
        assert!(domain_id(Some("x")).is_err());
    }
}
