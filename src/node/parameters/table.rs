//! The params tree as ROS 2 parameters, without DDS: each leaf's name, typed value and
//! description, and the rules for changing them (see the parent module).

use crate::app::params::{Bound, ParamError, Params, SharedParams, fixed_at_start};
use ros2_client::parameters::{ParameterType, ParameterValue, raw};
use ros2_client::rcl_interfaces::ListParametersResult;
use serde_yaml::Value as Yaml;
use std::collections::BTreeMap;

/// The documented params file, whose comments describe the parameters.
const PARAMS_FILE: &str = include_str!("../../../params/robo_erectus.yaml");

/// The parameters' meaning: descriptions and bounds, by dotted name.
struct Catalogue {
    descriptions: BTreeMap<String, String>,
    bounds: BTreeMap<String, Bound<'static>>,
}

impl Catalogue {
    fn new() -> Catalogue {
        Catalogue {
            descriptions: descriptions(PARAMS_FILE),
            bounds: Params::bounds()
                .into_iter()
                .map(|b| (b.field.to_string(), b))
                .collect(),
        }
    }

    fn describe(&self, name: &str, value: &ParameterValue) -> raw::ParameterDescriptor {
        let fixed = fixed_at_start(name);
        let description = match self.descriptions.get(name) {
            Some(d) => d.clone(),
            None => "(not described in params/robo_erectus.yaml)".into(),
        };
        let bound = self.bounds.get(name);
        let mut constraints = Vec::new();
        if let Some(b) = bound {
            constraints.push(format!("in {}", b.range()));
        }
        match &fixed {
            Some(why) => constraints.push(why.clone()),
            None => constraints.push("applies from the next /optimize_gait".into()),
        }
        let (integer_range, floating_point_range) = match bound {
            Some(b) if b.integer => (
                vec![raw::IntegerRange {
                    from_value: b.lo as i64,
                    to_value: b.hi as i64,
                    step: 0,
                }],
                vec![],
            ),
            Some(b) => (
                vec![],
                vec![raw::FloatingPointRange {
                    from_value: b.lo,
                    to_value: b.hi,
                    step: 0.0,
                }],
            ),
            None => (vec![], vec![]),
        };
        raw::ParameterDescriptor {
            name: name.to_string(),
            r#type: value.to_parameter_type() as u8,
            description,
            additional_constraints: constraints.join("; "),
            read_only: fixed.is_some(),
            dynamic_typing: false,
            floating_point_range,
            integer_range,
        }
    }
}

/// The comment after each key of a params file, by the key's dotted name under
/// `ros__parameters` (a comment continued on the next lines at the same column included).
fn descriptions(text: &str) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    let mut path: Vec<(usize, String)> = Vec::new();
    // The last key with a comment, and its comment's column.
    let mut last: Option<(String, usize)> = None;
    for line in text.lines() {
        let indent = line.len() - line.trim_start().len();
        let body = line.trim_start();
        if body.starts_with('#') {
            if let Some((name, col)) = &last
                && *col == indent
                && let Some(d) = out.get_mut(name)
            {
                let d: &mut String = d;
                d.push(' ');
                d.push_str(body.trim_start_matches('#').trim());
                continue;
            }
            last = None;
            continue;
        }
        let Some((key, rest)) = body.split_once(':') else {
            last = None;
            continue;
        };
        if key.is_empty() || key.contains(' ') || key.starts_with('-') {
            last = None;
            continue;
        }
        while path.last().is_some_and(|(i, _)| *i >= indent) {
            path.pop();
        }
        path.push((indent, key.to_string()));
        let name: Vec<&str> = path.iter().skip(2).map(|(_, k)| k.as_str()).collect();
        last = None;
        if name.is_empty() {
            continue;
        }
        if let Some(at) = rest.find(" #") {
            let comment = rest[at + 2..].trim();
            let col = line.len() - rest.len() + at + 1;
            let name = name.join(".");
            out.insert(name.clone(), comment.to_string());
            last = Some((name, col));
        }
    }
    out
}

/// A leaf of the tree as a ROS parameter value. A sequence of one kind of scalar is an array of
/// that type; any other sequence an array of strings (`~` for none).
fn to_ros(v: &Yaml) -> ParameterValue {
    match v {
        Yaml::Null => ParameterValue::NotSet,
        Yaml::Bool(b) => ParameterValue::Boolean(*b),
        Yaml::Number(n) => match n.as_i64() {
            Some(i) if !n.is_f64() => ParameterValue::Integer(i),
            _ => ParameterValue::Double(n.as_f64().unwrap_or(f64::NAN)),
        },
        Yaml::String(s) => ParameterValue::String(s.clone()),
        Yaml::Sequence(items) => array(items),
        other => ParameterValue::String(yaml_text(other)),
    }
}

fn array(items: &[Yaml]) -> ParameterValue {
    let all = |f: fn(&Yaml) -> bool| !items.is_empty() && items.iter().all(f);
    if all(Yaml::is_bool) {
        ParameterValue::BooleanArray(items.iter().filter_map(Yaml::as_bool).collect())
    } else if all(|v| v.is_i64() && !v.is_f64()) {
        ParameterValue::IntegerArray(items.iter().filter_map(Yaml::as_i64).collect())
    } else if all(Yaml::is_number) {
        ParameterValue::DoubleArray(items.iter().filter_map(Yaml::as_f64).collect())
    } else {
        ParameterValue::StringArray(
            items
                .iter()
                .map(|v| match v {
                    Yaml::String(s) => s.clone(),
                    Yaml::Null => "~".into(),
                    other => yaml_text(other),
                })
                .collect(),
        )
    }
}

fn yaml_text(v: &Yaml) -> String {
    serde_yaml::to_string(v)
        .unwrap_or_default()
        .trim()
        .to_string()
}

fn type_name(t: ParameterType) -> &'static str {
    match t {
        ParameterType::NotSet => "not set",
        ParameterType::Bool => "bool",
        ParameterType::Integer => "integer",
        ParameterType::Double => "double",
        ParameterType::String => "string",
        ParameterType::ByteArray => "byte array",
        ParameterType::BoolArray => "bool array",
        ParameterType::IntegerArray => "integer array",
        ParameterType::DoubleArray => "double array",
        ParameterType::StringArray => "string array",
    }
}

/// `value` as the tree's value for a leaf that now holds `current`: of the same type, or an
/// integer for a double (`ros2 param set` reads `1` as an integer).
fn from_ros(name: &str, value: &ParameterValue, current: &ParameterValue) -> Result<Yaml, String> {
    use ParameterValue as P;
    let v = match (value, current) {
        (P::Integer(i), P::Double(_)) => Yaml::from(*i as f64),
        (P::Boolean(b), P::Boolean(_)) => Yaml::Bool(*b),
        (P::Integer(i), P::Integer(_)) => Yaml::from(*i),
        (P::Double(d), P::Double(_)) => Yaml::from(*d),
        (P::String(s), P::String(_)) => Yaml::String(s.clone()),
        (P::BooleanArray(a), P::BooleanArray(_)) => a.iter().map(|b| Yaml::Bool(*b)).collect(),
        (P::IntegerArray(a), P::IntegerArray(_)) => a.iter().map(|i| Yaml::from(*i)).collect(),
        (P::DoubleArray(a), P::DoubleArray(_)) => a.iter().map(|d| Yaml::from(*d)).collect(),
        (P::StringArray(a), P::StringArray(_)) => {
            a.iter().map(|s| Yaml::String(s.clone())).collect()
        }
        _ => {
            let given = value.to_parameter_type();
            let shown = match value {
                P::String(s) => format!("{s:?}"),
                P::NotSet => "(not set)".into(),
                other => format!("{other:?}"),
            };
            let message = if given == ParameterType::NotSet {
                "the node's parameters cannot be unset".to_string()
            } else {
                format!(
                    "must be of type {}, not {}",
                    type_name(current.to_parameter_type()),
                    type_name(given)
                )
            };
            return Err(ParamError::Type {
                field: name.to_string(),
                value: shown,
                message,
            }
            .to_string());
        }
    };
    Ok(v)
}

/// The parameters as ROS parameters, and the rules for changing them.
pub(super) struct Table {
    params: SharedParams,
    catalogue: Catalogue,
}

impl Table {
    /// The table of `params`.
    pub(super) fn new(params: SharedParams) -> Table {
        Table {
            params,
            catalogue: Catalogue::new(),
        }
    }

    /// Every parameter and its value now, by name.
    pub(super) fn values(&self) -> BTreeMap<String, ParameterValue> {
        self.params
            .get()
            .leaves()
            .unwrap_or_default()
            .iter()
            .map(|(name, v)| (name.clone(), to_ros(v)))
            .collect()
    }

    /// The names under `prefixes` (all without any) within `depth` further levels (0: any), as
    /// rclcpp lists them, and the namespaces of the names listed.
    pub(super) fn list(&self, prefixes: &[String], depth: u64) -> ListParametersResult {
        let shallow = |rest: &str| depth == 0 || (rest.matches('.').count() as u64) < depth;
        let mut result = ListParametersResult {
            names: Vec::new(),
            prefixes: Vec::new(),
        };
        for name in self.values().into_keys() {
            let listed = if prefixes.is_empty() {
                shallow(&name)
            } else {
                prefixes.iter().any(|p| {
                    *p == name
                        || name
                            .strip_prefix(p.as_str())
                            .is_some_and(|rest| rest.starts_with('.') && shallow(rest))
                })
            };
            if !listed {
                continue;
            }
            if let Some((ns, _)) = name.rsplit_once('.')
                && !result.prefixes.iter().any(|p| p == ns)
            {
                result.prefixes.push(ns.to_string());
            }
            result.names.push(name);
        }
        result
    }

    pub(super) fn get(&self, names: &[String]) -> Vec<ParameterValue> {
        let values = self.values();
        names
            .iter()
            .map(|n| values.get(n).cloned().unwrap_or(ParameterValue::NotSet))
            .collect()
    }

    pub(super) fn describe(&self, names: &[String]) -> Vec<raw::ParameterDescriptor> {
        let values = self.values();
        names
            .iter()
            .map(|n| match values.get(n) {
                Some(v) => self.catalogue.describe(n, v),
                None => raw::ParameterDescriptor {
                    name: n.clone(),
                    r#type: ParameterType::NotSet as u8,
                    description: ParamError::Unknown { name: n.clone() }.to_string(),
                    additional_constraints: String::new(),
                    read_only: true,
                    dynamic_typing: false,
                    floating_point_range: vec![],
                    integer_range: vec![],
                },
            })
            .collect()
    }

    /// The change `p` asks for as the tree's leaf and value, or why it is refused.
    fn change_of(
        &self,
        p: &raw::Parameter,
        values: &BTreeMap<String, ParameterValue>,
    ) -> Result<(String, Yaml), String> {
        let Some(current) = values.get(&p.name) else {
            return Err(ParamError::Unknown {
                name: p.name.clone(),
            }
            .to_string());
        };
        if let Some(why) = fixed_at_start(&p.name) {
            return Err(why);
        }
        let value = ParameterValue::from(p.value.clone());
        Ok((p.name.clone(), from_ros(&p.name, &value, current)?))
    }

    /// Make `changes`, all or none; the leaves changed, with their values as now stored.
    fn apply(&self, changes: &[(String, Yaml)]) -> Result<Vec<raw::Parameter>, String> {
        let after = self.params.change(changes).map_err(|e| e.to_string())?;
        let leaves: BTreeMap<String, Yaml> =
            after.leaves().unwrap_or_default().into_iter().collect();
        Ok(changes
            .iter()
            .filter_map(|(name, _)| {
                leaves.get(name).map(|v| raw::Parameter {
                    name: name.clone(),
                    value: to_ros(v).into(),
                })
            })
            .collect())
    }

    /// Set each of `params` on its own; each one's result, and the leaves changed.
    pub(super) fn set(
        &self,
        params: &[raw::Parameter],
    ) -> (Vec<Result<(), String>>, Vec<raw::Parameter>) {
        let mut changed = Vec::new();
        let results = params
            .iter()
            .map(|p| {
                let change = self.change_of(p, &self.values())?;
                changed.extend(self.apply(&[change])?);
                Ok(())
            })
            .collect();
        (results, changed)
    }

    /// Set all of `params` or none; the leaves changed.
    pub(super) fn set_atomically(
        &self,
        params: &[raw::Parameter],
    ) -> Result<Vec<raw::Parameter>, String> {
        let values = self.values();
        let changes = params
            .iter()
            .map(|p| self.change_of(p, &values))
            .collect::<Result<Vec<_>, String>>()?;
        self.apply(&changes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(p: Params) -> Table {
        Table::new(SharedParams::new(p))
    }

    fn param(name: &str, value: ParameterValue) -> raw::Parameter {
        raw::Parameter {
            name: name.into(),
            value: value.into(),
        }
    }

    #[test]
    fn every_leaf_is_a_typed_parameter() {
        let t = table(Params::default());
        let v = t.values();
        let d = Params::default();
        assert_eq!(
            v["gait.step_length_m"],
            ParameterValue::Double(d.gait.step_length_m)
        );
        assert_eq!(
            v["optimizer.iterations"],
            ParameterValue::Integer(d.optimizer.iterations.into())
        );
        assert_eq!(
            v["optimizer.algorithm"],
            ParameterValue::String("eda".into())
        );
        assert_eq!(v["node.record_fsync"], ParameterValue::Boolean(true));
        assert_eq!(v["node.servo_rate_hz"], ParameterValue::Double(100.0));
        assert_eq!(v["use_sim_time"], ParameterValue::Boolean(false));
        assert_eq!(v.len(), d.leaves().expect("leaves").len());
    }

    #[test]
    fn the_robot_section_flattens_with_arrays_and_indices() {
        let text = "re_gait:\n  ros__parameters:\n    robot:\n      sole_rectangle: \
                    {length_m: 0.13, width_m: 0.08, center_m: [0.01, 0.0]}\n";
        let p = Params::from_yaml(text, "test").expect("parses");
        let v = table(p).values();
        let ParameterValue::StringArray(left) = &v["robot.left_leg"] else {
            panic!("{:?}", v["robot.left_leg"]);
        };
        assert_eq!(left.len(), 6);
        assert_eq!(
            v["robot.mirror.0"],
            ParameterValue::StringArray(vec!["left_hip_yaw".into(), "right_hip_yaw".into()])
        );
        assert_eq!(
            v["robot.sole_rectangle.center_m"],
            ParameterValue::DoubleArray(vec![0.01, 0.0])
        );
    }

    #[test]
    fn every_leaf_of_the_params_file_is_described() {
        let t = table(Params::default());
        let d = &t.catalogue.descriptions;
        let missing: Vec<String> = t
            .values()
            .into_keys()
            .filter(|n| !d.contains_key(n))
            .collect();
        assert!(
            missing.is_empty(),
            "add a `# comment` after these keys in params/robo_erectus.yaml: {missing:?}"
        );
        assert_eq!(
            d["gait.step_length_m"],
            "[0, 0.12] forward displacement of one step"
        );
        // Continued on the next line at the same column.
        assert!(
            d["urdf"].ends_with("else a file path (must exist)"),
            "{}",
            d["urdf"]
        );
    }

    #[test]
    fn describe_gives_type_range_and_read_only() {
        let t = table(Params::default());
        let names: Vec<String> = [
            "gait.step_length_m",
            "optimizer.iterations",
            "node.servo_rate_hz",
            "cost.zmp_scale_m",
            "optimizer.algorithm",
            "nope",
        ]
        .map(String::from)
        .into();
        let d = t.describe(&names);
        assert_eq!(d[0].r#type, ParameterType::Double as u8);
        assert!(!d[0].read_only);
        assert_eq!(d[0].floating_point_range[0].to_value, 0.12);
        assert_eq!(d[1].r#type, ParameterType::Integer as u8);
        assert_eq!(
            (
                d[1].integer_range[0].from_value,
                d[1].integer_range[0].to_value
            ),
            (1, 100_000)
        );
        assert!(d[2].read_only, "{}", d[2].additional_constraints);
        assert!(d[2].additional_constraints.contains("fixed at start"));
        assert!(d[3].additional_constraints.contains("(0, 1] m"));
        assert!(d[4].floating_point_range.is_empty() && d[4].integer_range.is_empty());
        assert_eq!(d[5].r#type, ParameterType::NotSet as u8);
    }

    #[test]
    fn set_validates_as_the_params_file_and_refuses_whole() {
        let t = table(Params::default());
        let (r, changed) = t.set(&[
            param("optimizer.iterations", ParameterValue::Integer(3)),
            param("gait.step_length_m", ParameterValue::Double(0.5)),
            param("node.servo_rate_hz", ParameterValue::Double(50.0)),
            param("gait.step_period_s", ParameterValue::String("x".into())),
            param("gait.step_period_s", ParameterValue::Integer(1)),
            param("use_sim_time", ParameterValue::Boolean(true)),
            param("gait.nope", ParameterValue::Double(1.0)),
        ]);
        assert_eq!(r[0], Ok(()));
        let e = r[1].as_ref().expect_err("out of bounds");
        assert!(
            e.starts_with("gait.step_length_m = 0.5") && e.contains("[0, 0.12] m"),
            "{e}"
        );
        assert!(r[2].as_ref().expect_err("fixed").contains("fixed at start"));
        let e = r[3].as_ref().expect_err("a string");
        assert!(e.contains("must be of type double, not string"), "{e}");
        assert_eq!(r[4], Ok(()), "an integer for a double");
        assert!(
            r[5].as_ref()
                .expect_err("sim time")
                .contains("fixed at start")
        );
        assert!(
            r[6].as_ref()
                .expect_err("unknown")
                .contains("no `gait.nope`")
        );
        let p = t.params.get();
        assert_eq!(p.optimizer.iterations, 3);
        assert_eq!(p.gait.step_length_m, Params::default().gait.step_length_m);
        assert_eq!(p.gait.step_period_s, 1.0);
        let names: Vec<&str> = changed.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["optimizer.iterations", "gait.step_period_s"]);
        assert_eq!(changed[1].value.ptype, raw::ParameterType::DOUBLE);
        // A cross-field rule: Q < P/2 for the eda.
        let before = t.params.get();
        let e = t
            .set_atomically(&[
                param("optimizer.iterations", ParameterValue::Integer(7)),
                param("optimizer.selected", ParameterValue::Integer(10)),
            ])
            .expect_err("Q = P/2");
        assert!(e.starts_with("optimizer.selected = 10"), "{e}");
        assert_eq!(t.params.get(), before, "a refused set changed something");
    }

    #[test]
    fn list_follows_rclcpp() {
        let t = table(Params::default());
        let all = t.list(&[], 0);
        assert!(all.names.contains(&"gait.step_length_m".to_string()));
        assert!(all.prefixes.contains(&"gait".to_string()));
        assert_eq!(t.list(&[], 1).names, ["urdf", "use_sim_time"]);
        let gait = t.list(&["gait".into()], 0);
        assert!(gait.names.iter().all(|n| n.starts_with("gait.")));
        assert_eq!(gait.prefixes, ["gait"]);
        assert!(t.list(&["gait".into()], 1).names.is_empty());
        assert_eq!(
            t.list(&["gait.apex_ratio".into()], 0).names,
            ["gait.apex_ratio"]
        );
    }
}
