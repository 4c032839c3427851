//! The node's ROS 2 parameters and `--log-level`, from ROS 2 itself: rclpy's parameter client
//! (the services `ros2 param` calls) over Fast DDS, through `tests/peers/rclpy_params.py`, each
//! test on a random free ROS_DOMAIN_ID, against the node started as ROS launch starts it with the
//! checked-in `params/robo_erectus.yaml`.
//!
//! One test calls the parameter services in the Cyclone mapping instead, from the Cyclone DDS peer
//! (`tests/peers/dds_params.py`), as `ros2 param` does under rmw_cyclonedds.
//!
//! Needs the ROS venv and the peers' venv: `RE_GAIT_ROS_PYTHON=$(bash tests/peers/setup_ros.sh |
//! tail -n1) RE_GAIT_PYTHON=$(bash tests/peers/setup_venv.sh | tail -n1) cargo test --test
//! node_rclpy_params -- --include-ignored`.

mod common;

use common::{
    BIN, Proc, RCLPY_DOMAINS, TempDir, free_domain, peer, rclpy_peer, serial, with_timeout,
};
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::Command;
use std::time::Duration;

/// rcl_interfaces/msg/ParameterType.
const BOOL: i64 = 1;
const INTEGER: i64 = 2;
const DOUBLE: i64 = 3;
const STRING: i64 = 4;

fn params_file() -> PathBuf {
    common::root().join("params/robo_erectus.yaml")
}

/// The node on `domain`: `re-gait --ros-args --params-file params/robo_erectus.yaml` and `extra`.
fn ros_node(domain: u16, extra: &[&str], dir: &TempDir, name: &str) -> Proc {
    let mut cmd = Command::new(BIN);
    cmd.args(["--ros-args", "--params-file"])
        .arg(params_file())
        .args(extra)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env_remove("RMW_IMPLEMENTATION");
    Proc::spawn(cmd, dir, name)
}

/// `rclpy_params.py` with `script` on `domain`, to its end: its report.
fn run_script(domain: u16, script: &Value, node: &Proc, dir: &TempDir, name: &str) -> Value {
    let path = dir.file(&format!("{name}.json"), &script.to_string());
    let mut cmd = rclpy_peer("rclpy_params.py", domain);
    cmd.arg("--script").arg(&path);
    let mut p = Proc::spawn(cmd, dir, name);
    let report = p.json(Duration::from_secs(240), Some(node));
    assert!(report.get("error").is_none(), "{report}");
    report
}

/// Every leaf of the params file, read here from the file itself (not through the node's code):
/// dotted name, value.
fn file_leaves() -> BTreeMap<String, serde_yaml::Value> {
    fn walk(prefix: &str, v: &serde_yaml::Value, out: &mut BTreeMap<String, serde_yaml::Value>) {
        match v {
            serde_yaml::Value::Mapping(m) => {
                for (k, v) in m {
                    let k = k.as_str().expect("string keys");
                    let name = if prefix.is_empty() {
                        k.to_string()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    walk(&name, v, out);
                }
            }
            leaf => {
                out.insert(prefix.to_string(), leaf.clone());
            }
        }
    }
    let text = std::fs::read_to_string(params_file()).expect("params file");
    let doc: serde_yaml::Value = serde_yaml::from_str(&text).expect("yaml");
    let mut out = BTreeMap::new();
    walk("", &doc["re_gait"]["ros__parameters"], &mut out);
    assert!(out.len() > 30, "{out:?}");
    out
}

/// The file's value as rclpy reports it: (ParameterType, value).
fn expected(v: &serde_yaml::Value) -> (i64, Value) {
    match v {
        serde_yaml::Value::Bool(b) => (BOOL, json!(b)),
        serde_yaml::Value::Number(n) if n.is_f64() => (DOUBLE, json!(n.as_f64())),
        serde_yaml::Value::Number(n) => (INTEGER, json!(n.as_i64())),
        serde_yaml::Value::String(s) => (STRING, json!(s)),
        other => panic!("a leaf of the params file not expected here: {other:?}"),
    }
}

/// Which parameters `ros2 param set` may change: the gait, cost and optimizer sections, less the
/// servo model (the stream uses it too).
fn settable(name: &str) -> bool {
    let fixed = ["cost.servo_stall_error_rad", "cost.rotor_inertia_kg_m2"];
    ["gait.", "cost.", "optimizer."]
        .iter()
        .any(|s| name.starts_with(s))
        && !fixed.contains(&name)
}

fn set_ok(step: &Value) {
    for r in step.as_array().expect("set results") {
        assert_eq!(r["successful"], true, "{step}");
    }
}

/// `ros2 param list/get/describe/set /re_gait` through rclpy: every leaf of the params file is a
/// parameter with the file's value and type; describe gives types, ranges and read-only; a set
/// of `optimizer.iterations` (and `population`) changes the next `/optimize_gait`'s iterations
/// and evaluations; a value out of bounds, one breaking a cross-field rule, one of the wrong type
/// and one fixed at start are refused with the named error and change nothing; accepted changes
/// appear on `/parameter_events`; and at the default level INFO lines reach `/rosout`, DEBUG
/// lines do not.
#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn parameters_list_get_describe_and_set_through_rclpy() {
    let _one = serial();
    with_timeout(Duration::from_secs(420), || {
        let dir = TempDir::new("rclpy_params");
        let domain = free_domain(RCLPY_DOMAINS);
        let node = ros_node(domain, &[], &dir, "node");
        let probe = [
            "optimizer.iterations",
            "optimizer.population",
            "optimizer.selected",
            "gait.step_length_m",
            "node.servo_rate_hz",
        ];
        let script = json!([
            {"list": {}},
            {"get": "all"},
            {"describe": "all"},
            {"types": ["gait.step_length_m", "optimizer.iterations", "optimizer.algorithm",
                       "node.record_fsync"]},
            {"set": {"optimizer.iterations": 3}},
            {"optimize_gait": {"seed": 7}},
            {"set_atomically": {"optimizer.iterations": 2, "optimizer.population": 12}},
            {"optimize_gait": {"seed": 7}},
            {"set": {"gait.step_length_m": 0.5}},
            {"set_atomically": {"optimizer.iterations": 5, "optimizer.selected": 6}},
            {"set": {"node.servo_rate_hz": 50.0}},
            {"set": {"optimizer.algorithm": 3}},
            {"get": probe},
            {"optimize_gait": {"seed": 7}},
        ]);
        let r = run_script(domain, &script, &node, &dir, "params");
        let steps = r["steps"].as_array().expect("steps");

        // list: every leaf of the file, and use_sim_time.
        let names: Vec<&str> = steps[0]["names"]
            .as_array()
            .expect("names")
            .iter()
            .map(|n| n.as_str().expect("a name"))
            .collect();
        let leaves = file_leaves();
        for leaf in leaves.keys() {
            assert!(
                names.contains(&leaf.as_str()),
                "{leaf} not listed: {names:?}"
            );
        }
        assert!(names.contains(&"use_sim_time"), "{names:?}");

        // get: the file's values, with the file's types.
        let got = &steps[1];
        for (leaf, v) in &leaves {
            let (ty, want) = expected(v);
            let g = &got[leaf];
            assert_eq!(g["type"], ty, "{leaf}: {g}");
            match ty {
                DOUBLE => {
                    let (a, b) = (g["value"].as_f64(), want.as_f64());
                    assert!(
                        (a.expect("a double") - b.expect("the file's")).abs() < 1e-12,
                        "{leaf}: {g} vs {want}"
                    );
                }
                _ => assert_eq!(g["value"], want, "{leaf}"),
            }
        }

        // describe: types as get, read-only exactly where set is refused, ranges from the bounds.
        let described = steps[2].as_array().expect("descriptors");
        assert_eq!(described.len(), names.len());
        let by_name: BTreeMap<&str, &Value> = described
            .iter()
            .map(|d| (d["name"].as_str().expect("name"), d))
            .collect();
        for n in &names {
            let d = by_name[n];
            assert_eq!(d["type"], got[n]["type"], "{n}: {d}");
            assert_eq!(d["read_only"], !settable(n), "{n}: {d}");
            assert!(!d["description"].as_str().unwrap_or("").is_empty(), "{d}");
        }
        let d = by_name["gait.step_length_m"];
        assert_eq!(d["floating_point_range"], json!([[0.0, 0.12]]), "{d}");
        assert_eq!(
            d["description"], "[0, 0.12] forward displacement of one step",
            "{d}"
        );
        let d = by_name["optimizer.iterations"];
        assert_eq!(d["integer_range"], json!([[1, 100000]]), "{d}");
        assert!(by_name["node.servo_rate_hz"]["read_only"] == true);

        assert_eq!(steps[3], json!([DOUBLE, INTEGER, STRING, BOOL]));

        // set takes effect at the next optimisation: P = 20 from the file, 3 then 2 iterations.
        set_ok(&steps[4]);
        assert_eq!(steps[5]["success"], true, "{}", steps[5]);
        assert_eq!(steps[5]["iterations"], 3, "{}", steps[5]);
        assert_eq!(steps[5]["evaluations"], 1 + 20 * 3, "{}", steps[5]);
        assert_eq!(steps[6]["successful"], true, "{}", steps[6]);
        assert_eq!(steps[7]["iterations"], 2, "{}", steps[7]);
        assert_eq!(steps[7]["evaluations"], 1 + 12 * 2, "{}", steps[7]);

        // Refusals name the field and the bound, or say why.
        let refused = |i: usize| -> String {
            let s = &steps[i];
            let r = if s.is_array() { &s[0] } else { s };
            assert_eq!(r["successful"], false, "step {i}: {s}");
            r["reason"].as_str().expect("reason").to_string()
        };
        let why = refused(8);
        assert!(
            why.starts_with("gait.step_length_m = 0.5") && why.contains("[0, 0.12] m"),
            "{why}"
        );
        let why = refused(9);
        assert!(
            why.starts_with("optimizer.selected = 6") && why.contains("P/2 = 6"),
            "{why}"
        );
        let why = refused(10);
        assert!(
            why.contains("node.servo_rate_hz") && why.contains("fixed at start"),
            "{why}"
        );
        let why = refused(11);
        assert!(
            why.contains("optimizer.algorithm") && why.contains("must be of type string"),
            "{why}"
        );

        // Nothing refused changed anything.
        let now = &steps[12];
        assert_eq!(now["optimizer.iterations"]["value"], 2, "{now}");
        assert_eq!(now["optimizer.population"]["value"], 12, "{now}");
        assert_eq!(now["optimizer.selected"]["value"], 5, "{now}");
        assert_eq!(now["gait.step_length_m"]["value"], 0.04, "{now}");
        assert_eq!(now["node.servo_rate_hz"]["value"], 100.0, "{now}");
        assert_eq!(steps[13]["iterations"], 2, "{}", steps[13]);
        assert_eq!(steps[13]["evaluations"], 25, "{}", steps[13]);

        // /parameter_events: the two accepted sets, and nothing else.
        let events = r["events"].as_array().expect("events");
        let changed: Vec<(i64, &Value)> = events
            .iter()
            .map(|e| (e["step"].as_i64().expect("step"), &e["changed"]))
            .collect();
        // Each event arrives after its set's answer: while the set's step runs or during the
        // next one (an /optimize_gait the peer spins for).
        assert_eq!(changed.len(), 2, "{events:?}");
        assert!((4..=5).contains(&changed[0].0), "{events:?}");
        assert_eq!(
            changed[0].1["optimizer.iterations"],
            json!({"type": INTEGER, "value": 3})
        );
        assert!((6..=7).contains(&changed[1].0), "{events:?}");
        assert_eq!(changed[1].1["optimizer.population"]["value"], 12);
        assert_eq!(changed[1].1["optimizer.iterations"]["value"], 2);

        // The default level: INFO lines on /rosout (the accepted set), no DEBUG ones.
        let rosout = r["rosout"].as_array().expect("rosout");
        let at = |level: &'static str| rosout.iter().filter(move |l| l["level"] == level);
        assert!(
            at("INFO").any(|l| l["msg"]
                .as_str()
                .is_some_and(|m| m.contains("optimizer.iterations set"))),
            "{rosout:?}"
        );
        assert_eq!(at("DEBUG").count(), 0, "{rosout:?}");
    });
}

/// With `node.service_mapping: cyclone` the parameter services speak rmw_cyclonedds' mapping, as
/// the node's other services do (ros2-client's own parameter services are always Enhanced): a
/// Cyclone DDS client lists the parameters, sets one, is refused one fixed at start, and gets the
/// new value.
#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn parameters_follow_the_cyclone_mapping() {
    let _one = serial();
    with_timeout(Duration::from_secs(120), || {
        let dir = TempDir::new("cyclone_params");
        let domain = free_domain(RCLPY_DOMAINS);
        let node = ros_node(
            domain,
            &["-p", "node.service_mapping:=cyclone"],
            &dir,
            "node",
        );
        let mut cmd = peer("dds_params.py");
        cmd.arg("--domain").arg(domain.to_string()).args([
            "--set",
            "optimizer.iterations=4",
            "--set-double",
            "node.servo_rate_hz=50",
        ]);
        let r = Proc::spawn(cmd, &dir, "dds_params").json(Duration::from_secs(60), Some(&node));
        assert!(r.get("error").is_none(), "{r}");
        let names = r["names"].as_array().expect("names");
        for n in file_leaves().keys() {
            assert!(names.contains(&json!(n)), "{n} not listed: {names:?}");
        }
        assert_eq!(r["set"][0]["successful"], true, "{r}");
        assert_eq!(r["set"][1]["successful"], false, "{r}");
        let why = r["set"][1]["reason"].as_str().expect("reason");
        assert!(why.contains("fixed at start"), "{why}");
        assert_eq!(r["iterations"], json!({"type": INTEGER, "value": 4}), "{r}");
    });
}

/// Requests that log at each level: a parameter get (DEBUG), `/walk true` with no gait (INFO,
/// refused), `/optimize_gait` with a step length out of bounds (WARN).
fn logging_script() -> Value {
    json!([
        {"get": ["use_sim_time"]},
        {"walk": true},
        {"optimize_gait": {"step_length": 5.0}},
        {"sleep": 0.5},
    ])
}

/// The levels of the node's lines on /rosout, and of its terminal lines.
fn levels(report: &Value, node: &Proc) -> (Vec<String>, Vec<String>) {
    let rosout = report["rosout"]
        .as_array()
        .expect("rosout")
        .iter()
        .map(|l| l["level"].as_str().expect("level").to_string())
        .collect();
    let terminal = node
        .stderr()
        .lines()
        .filter_map(|l| l.strip_prefix('[')?.split(']').next().map(String::from))
        .collect();
    (rosout, terminal)
}

/// `--ros-args --log-level warn` hides the INFO and DEBUG lines from `/rosout` and from the
/// terminal while WARN ones still arrive; `--log-level re_gait:=debug` (the per-logger form)
/// shows all three.
#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn log_level_sets_what_reaches_rosout_and_the_terminal() {
    let _one = serial();
    with_timeout(Duration::from_secs(300), || {
        let dir = TempDir::new("rclpy_log_level");
        let domain = free_domain(RCLPY_DOMAINS);
        let mut node = ros_node(domain, &["--log-level", "warn"], &dir, "node_warn");
        let r = run_script(domain, &logging_script(), &node, &dir, "warn");
        assert_eq!(r["steps"][2]["success"], false, "{r}");
        node.signal(libc::SIGINT);
        node.wait_exit(Duration::from_secs(10));
        let (rosout, terminal) = levels(&r, &node);
        assert!(rosout.iter().any(|l| l == "WARN"), "{rosout:?}");
        assert!(
            rosout.iter().all(|l| l != "INFO" && l != "DEBUG"),
            "{rosout:?}"
        );
        assert!(terminal.iter().any(|l| l == "WARN"), "{terminal:?}");
        assert!(
            terminal.iter().all(|l| l != "INFO" && l != "DEBUG"),
            "{}",
            node.stderr()
        );

        let domain = free_domain(RCLPY_DOMAINS);
        let mut node = ros_node(
            domain,
            &["--log-level", "re_gait:=debug"],
            &dir,
            "node_debug",
        );
        let r = run_script(domain, &logging_script(), &node, &dir, "debug");
        node.signal(libc::SIGINT);
        node.wait_exit(Duration::from_secs(10));
        let (rosout, terminal) = levels(&r, &node);
        for level in ["DEBUG", "INFO", "WARN"] {
            assert!(rosout.iter().any(|l| l == level), "{level}: {rosout:?}");
            assert!(terminal.iter().any(|l| l == level), "{level}: {terminal:?}");
        }
    });
}

/// A level that is not one of ROS 2's is refused at start, naming the argument and the levels.
#[test]
fn a_bad_log_level_is_refused_naming_it() {
    with_timeout(Duration::from_secs(60), || {
        let dir = TempDir::new("bad_log_level");
        let mut node = ros_node(0, &["--log-level", "loud"], &dir, "node");
        let code = node.wait_exit(Duration::from_secs(20));
        assert_ne!(code, Some(0));
        let err = node.stderr();
        assert!(
            err.contains("--log-level loud") && err.contains("debug, info, warn, error or fatal"),
            "{err}"
        );
    });
}
