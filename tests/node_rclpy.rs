//! The real node binary against ROS 2 itself: rclpy over Fast DDS (`rmw_fastrtps_cpp`) from the
//! wheels of `tests/peers/setup_ros.sh`, with `re_gait_msgs` built from `msgs/` by rosidl, through
//! the node's default (Enhanced) service mapping, each test on a random free ROS_DOMAIN_ID.
//!
//! Needs that venv: `RE_GAIT_ROS_PYTHON=$(bash tests/peers/setup_ros.sh | tail -n1) cargo test
//! --test node_rclpy -- --include-ignored` (the record test also reads the bag with the peers'
//! rosbags, `RE_GAIT_PYTHON`). The tests run one at a time; every child is killed when its guard
//! drops, and every test runs under a timeout.

mod common;

use common::{
    BIN, NO_GAIT, Proc, RCLPY_DOMAINS, TempDir, free_domain, network_address, node_params,
    peer_json, rclpy_peer, rclpy_peer_over, serial, urdf_joint_names, with_timeout,
};
use serde_json::{Value, json};
use std::collections::BTreeSet;
use std::fs;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

/// What `rclpy_session.py` returned: its report and every message it received.
struct Session {
    report: Value,
    messages: Vec<Value>,
}

impl Session {
    /// The messages of `topic` received while script step `step` ran (any step: None).
    fn on(&self, topic: &str, step: Option<i64>) -> Vec<&Value> {
        self.messages
            .iter()
            .filter(|m| m["topic"] == topic && step.is_none_or(|s| m["step"] == s))
            .collect()
    }

    /// The answer of step `i` (panics, with the report, if it was not answered).
    fn response(&self, i: usize) -> &Value {
        let s = &self.report["steps"][i];
        assert_eq!(s["answered"], true, "step {i} not answered: {s}");
        &s["response"]
    }
}

/// `rclpy_session.py` with `script` on `domain` (extra arguments `args`), to its end.
fn session(
    domain: u16,
    script: &Value,
    args: &[&str],
    node: Option<&Proc>,
    dir: &TempDir,
    limit: Duration,
) -> Session {
    let mut p = start_session(domain, script, args, dir, "session");
    finish_session(&mut p, dir, "session", node, limit)
}

fn start_session(domain: u16, script: &Value, args: &[&str], dir: &TempDir, name: &str) -> Proc {
    let script_path = dir.file(&format!("{name}.json"), &script.to_string());
    let mut cmd = rclpy_peer("rclpy_session.py", domain);
    cmd.arg("--script")
        .arg(&script_path)
        .arg("--stream")
        .arg(dir.join(&format!("{name}.jsonl")))
        .args(args);
    Proc::spawn(cmd, dir, name)
}

fn finish_session(
    p: &mut Proc,
    dir: &TempDir,
    name: &str,
    node: Option<&Proc>,
    limit: Duration,
) -> Session {
    let report = p.json(limit, node);
    assert_eq!(report["rmw"], "rmw_fastrtps_cpp", "{report}");
    let text = fs::read_to_string(dir.join(&format!("{name}.jsonl"))).expect("stream file");
    let messages = text
        .lines()
        .map(|l| serde_json::from_str(l).expect("stream line"))
        .collect();
    Session { report, messages }
}

/// The node on `domain` started as ROS launch starts it, `re-gait --ros-args --params-file FILE`,
/// with `extra` arguments after it.
fn ros_node(domain: u16, params: &Path, extra: &[&str], dir: &TempDir) -> Proc {
    let mut cmd = Command::new(BIN);
    cmd.args(["--ros-args", "--params-file"])
        .arg(params)
        .args(extra)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env_remove("RMW_IMPLEMENTATION");
    Proc::spawn(cmd, dir, "node")
}

/// The node's endpoints, as the node's own documentation lists them (docs/interface.md), in
/// rclpy's form: (name, [type]).
fn documented(kind: &str) -> Vec<Value> {
    let v: &[(&str, &str)] = match kind {
        "publishers" => &[
            ("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray"),
            ("/joint_trajectory", "trajectory_msgs/msg/JointTrajectory"),
            (
                "/optimize_gait/_action/feedback",
                "re_gait_msgs/action/OptimizeGait_FeedbackMessage",
            ),
            (
                "/optimize_gait/_action/status",
                "action_msgs/msg/GoalStatusArray",
            ),
            ("/parameter_events", "rcl_interfaces/msg/ParameterEvent"),
            ("/rosout", "rcl_interfaces/msg/Log"),
            ("/zmp", "re_gait_msgs/msg/ZmpState"),
        ],
        "services" => &[
            ("/optimize_gait", "re_gait_msgs/srv/OptimizeGait"),
            (
                "/optimize_gait/_action/cancel_goal",
                "action_msgs/srv/CancelGoal",
            ),
            (
                "/optimize_gait/_action/get_result",
                "re_gait_msgs/action/OptimizeGait_GetResult",
            ),
            (
                "/optimize_gait/_action/send_goal",
                "re_gait_msgs/action/OptimizeGait_SendGoal",
            ),
            (
                "/re_gait/describe_parameters",
                "rcl_interfaces/srv/DescribeParameters",
            ),
            (
                "/re_gait/get_parameter_types",
                "rcl_interfaces/srv/GetParameterTypes",
            ),
            (
                "/re_gait/get_parameters",
                "rcl_interfaces/srv/GetParameters",
            ),
            (
                "/re_gait/list_parameters",
                "rcl_interfaces/srv/ListParameters",
            ),
            (
                "/re_gait/set_parameters",
                "rcl_interfaces/srv/SetParameters",
            ),
            (
                "/re_gait/set_parameters_atomically",
                "rcl_interfaces/srv/SetParametersAtomically",
            ),
            ("/reset", "std_srvs/srv/Trigger"),
            ("/walk", "std_srvs/srv/SetBool"),
        ],
        _ => unreachable!(),
    };
    v.iter().map(|(n, t)| json!([n, [t]])).collect()
}

/// The stamps (ns) of `msgs`, checked strictly increasing (no duplicates, in order).
fn stamps(msgs: &[&Value], what: &str) -> Vec<i64> {
    let s: Vec<i64> = msgs
        .iter()
        .map(|m| m["stamp"].as_i64().expect("stamp"))
        .collect();
    assert!(
        s.windows(2).all(|w| w[0] < w[1]),
        "{what}: stamps not strictly increasing"
    );
    s
}

/// Both streams of `s` over step `step` at `rate`: every message arrived (at least 95 % of the
/// ticks due over the window by arrival, the stamps at the rate within 1 % above and 5 % below),
/// the same stamps on /zmp as on /joint_trajectory, `points` points at (k+1)/rate, the URDF's
/// joints in order.
fn check_streams(s: &Session, step: i64, rate: f64, points: usize) {
    let traj = s.on("joint_trajectory", Some(step));
    let zmp = s.on("zmp", Some(step));
    let window = s.report["steps"][step as usize]["end_s"]
        .as_f64()
        .expect("end")
        - s.report["steps"][step as usize]["start_s"]
            .as_f64()
            .expect("start");
    let due = rate * window;
    let (t, z) = (stamps(&traj, "trajectory"), stamps(&zmp, "zmp"));
    for (what, st) in [("/joint_trajectory", &t), ("/zmp", &z)] {
        let n = st.len() as f64;
        let span = (st[st.len() - 1] - st[0]) as f64 * 1e-9;
        let stamp_rate = (n - 1.0) / span;
        eprintln!("{what}: {n} in {window:.2} s (due {due:.0}), stamps at {stamp_rate:.2} Hz");
        assert!(
            n >= 0.95 * due && n <= 1.01 * due + 2.0,
            "{what}: {n} messages in {window:.2} s at {rate} Hz"
        );
        assert!(
            stamp_rate <= 1.01 * rate && stamp_rate >= 0.95 * rate,
            "{what}: stamps at {stamp_rate:.2} Hz, want {rate}"
        );
    }
    // Every /zmp stamp inside the trajectory's span is a trajectory stamp, and the other way round.
    let (ts, zs): (BTreeSet<i64>, BTreeSet<i64>) =
        (t.iter().copied().collect(), z.iter().copied().collect());
    let lo = t[0].max(z[0]);
    let hi = t[t.len() - 1].min(z[z.len() - 1]);
    let inner = |a: &BTreeSet<i64>| -> BTreeSet<i64> { a.range(lo..=hi).copied().collect() };
    let (ti, zi) = (inner(&ts), inner(&zs));
    let common = ti.intersection(&zi).count() as f64;
    assert!(
        common >= 0.99 * ti.len().max(zi.len()) as f64 && common > 0.0,
        "/zmp and /joint_trajectory stamps differ: {common} shared of {} and {}",
        ti.len(),
        zi.len()
    );
    let names: Vec<String> =
        serde_json::from_value(s.report["joint_names"].clone()).expect("joint names");
    assert_eq!(names, urdf_joint_names());
    let period_ns = (1e9 / rate).round() as i64;
    let want_tfs: Vec<i64> = (1..=points as i64).map(|k| k * period_ns).collect();
    for m in &traj {
        assert_eq!(m["names_ok"], true, "joint names changed: {m}");
        assert_eq!(m["points"], points, "{m}");
        assert_eq!(m["frame_id"], "", "{m}");
        let tfs: Vec<i64> = serde_json::from_value(m["time_from_start"].clone()).expect("tfs");
        assert_eq!(tfs, want_tfs, "time_from_start");
    }
    assert!(zmp.iter().all(|m| m["frame_id"] == "world"), "/zmp frame");
}

/// The graph as rclpy sees it, the streams at the rate with the same stamps, /diagnostics and
/// /rosout, and `/walk true` refused without a gait; the node started as ROS launch starts it,
/// `re-gait --ros-args --params-file FILE`, whose rate (50 Hz) and look-ahead (3 points), both
/// not the defaults, must show.
#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn graph_streams_diagnostics_and_rosout_from_a_params_file() {
    let _one = serial();
    with_timeout(Duration::from_secs(90), || {
        let dir = TempDir::new("graph");
        let params = dir.file(
            "params.yaml",
            &node_params("      servo_rate_hz: 50\n      lookahead_points: 3\n"),
        );
        let domain = free_domain(RCLPY_DOMAINS);
        let node = ros_node(domain, &params, &[], &dir);
        let script = json!([{"record": 4.0}, {"walk": true}, {"record": 0.5}]);
        let s = session(
            domain,
            &script,
            &[],
            Some(&node),
            &dir,
            Duration::from_secs(60),
        );
        let g = &s.report["graph"];
        let nodes: Vec<&str> = g["nodes"]
            .as_array()
            .expect("nodes")
            .iter()
            .map(|n| n.as_str().expect("name"))
            .collect();
        assert!(nodes.contains(&"/re_gait"), "nodes: {nodes:?}");
        for kind in ["publishers", "services"] {
            assert_eq!(
                g[kind].as_array().expect(kind),
                &documented(kind),
                "the node's {kind} as rclpy sees them"
            );
        }
        check_streams(&s, 0, 50.0, 3);

        let diag = s.on("diagnostics", Some(0));
        assert!(
            (3..=5).contains(&diag.len()),
            "{} /diagnostics in 4 s at 1 Hz",
            diag.len()
        );
        for d in &diag {
            assert_eq!(d["name"], "re_gait: servo", "{d}");
            assert_eq!(d["hardware_id"], "robo_erectus", "{d}");
            // OK, or WARN when this machine made the node miss a tick: never ERROR.
            assert!(d["level"] == 0 || d["level"] == 1, "{d}");
            assert_eq!(d["values"]["state"], "standing", "{d}");
            assert_eq!(d["values"]["servo_rate_hz"], "50.000", "{d}");
            assert_eq!(d["values"]["last_cost"], "none", "{d}");
        }

        let walk = s.response(1);
        assert_eq!(walk["success"], false, "{walk}");
        assert_eq!(walk["message"], NO_GAIT, "{walk}");
        let logged = s.on("rosout", None).iter().any(|l| {
            l["name"] == "re_gait"
                && l["msg"]
                    .as_str()
                    .is_some_and(|m| m.contains("/walk true: refused"))
        });
        assert!(
            logged,
            "no /walk line on /rosout: {:?}",
            s.on("rosout", None)
        );
        assert!(!node.stderr().contains("panicked"), "{}", node.stderr());
    });
}

/// The diagnostics states (`values.state`) received while step `step` ran.
fn states(s: &Session, step: i64) -> Vec<String> {
    s.on("diagnostics", Some(step))
        .iter()
        .map(|d| {
            d["values"]["state"]
                .as_str()
                .unwrap_or_default()
                .to_string()
        })
        .collect()
}

/// The node at 100 Hz on a random domain, from a params file with `extra` lines; its domain.
fn optimizing_node(dir: &TempDir, extra: &str) -> (Proc, u16) {
    let params = dir.file(
        "params.yaml",
        &node_params(&format!("      servo_rate_hz: 100\n{extra}")),
    );
    let domain = free_domain(RCLPY_DOMAINS);
    (ros_node(domain, &params, &[], dir), domain)
}

/// `/optimize_gait` refusals from rclpy with the generated types, fields set by name: a value out
/// of bounds refused naming the field and the bound, and a second request while one runs refused
/// at once as busy; `/walk true` meanwhile refused for want of a gait. (Only short answers: the
/// long request's own answer is not awaited.)
#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn optimize_gait_refuses_a_bound_and_a_second_request_while_one_runs() {
    let _one = serial();
    with_timeout(Duration::from_secs(90), || {
        let dir = TempDir::new("refuse");
        let (node, domain) = optimizing_node(&dir, "");
        let script = json!([
            {"optimize_gait": {"step_length": 0.5, "iterations": 3}, "timeout": 15},
            {"optimize_gait": {"population": 10, "selected": 10}, "timeout": 15},
            {"optimize_gait": {"iterations": 2000, "seed": 2}, "wait": false},
            {"record": 0.3},
            {"optimize_gait": {"iterations": 3}, "timeout": 15},
            {"walk": true, "timeout": 15},
            {"record": 1.0},
        ]);
        let s = session(
            domain,
            &script,
            &[],
            Some(&node),
            &dir,
            Duration::from_secs(80),
        );
        let fail = |what: &str, r: &Value| format!("{what}: {r}\nnode stderr: {}", node.stderr());
        let r = s.response(0);
        assert_eq!(r["success"], false, "{}", fail("out of bounds", r));
        assert_eq!(
            r["message"],
            "step_length (gait.step_length_m) = 0.5 is out of bounds: must be a finite number in \
             [0, 0.12] m",
            "{r}"
        );
        let r = s.response(1);
        assert_eq!(r["success"], false, "{}", fail("Q = P", r));
        assert!(
            r["message"]
                .as_str()
                .is_some_and(|m| m.contains("must satisfy 2 <= Q < P = 10")),
            "{r}"
        );
        let r = s.response(4);
        let msg = r["message"].as_str().unwrap_or_default();
        assert_eq!(r["success"], false, "{}", fail("busy", r));
        assert!(
            msg.starts_with("busy: an optimisation has been running for ")
                && msg.contains("requests are not queued"),
            "{msg}"
        );
        let r = s.response(5);
        assert_eq!(r["success"], false, "{}", fail("walk true", r));
        assert_eq!(r["message"], NO_GAIT, "{r}");
        assert!(
            states(&s, 6).iter().all(|x| x == "standing"),
            "{:?}",
            states(&s, 6)
        );
        check_streams(&s, 6, 100.0, 4);
        assert!(!node.stderr().contains("panicked"), "{}", node.stderr());
    });
}

/// `/optimize_gait` answered to rclpy: a few iterations give the result (iterations, evaluations,
/// seed, the joints and the key poses); the time budget ends a long run with the best so far; an
/// apply makes the robot walk; `/walk false` brings it back to the stand; `/walk true` walks
/// again.
#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn optimize_gait_answers_then_apply_walks_and_walk_false_stands() {
    let _one = serial();
    with_timeout(Duration::from_secs(150), || {
        let dir = TempDir::new("optimize");
        let (node, domain) = optimizing_node(&dir, "      optimize_timeout_s: 2\n");
        let script = json!([
            {"optimize_gait": {"iterations": 3, "seed": 1}, "timeout": 30},
            {"optimize_gait": {"iterations": 2000, "seed": 2}, "timeout": 30},
            {"optimize_gait": {"iterations": 5, "seed": 3, "apply": true}, "timeout": 40},
            {"record": 3.0},
            {"walk": false, "timeout": 15},
            {"record": 5.0},
            {"walk": true, "timeout": 15},
            {"record": 2.0},
        ]);
        let s = session(
            domain,
            &script,
            &["--stop-unanswered"],
            Some(&node),
            &dir,
            Duration::from_secs(140),
        );
        let fail = |what: &str, r: &Value| format!("{what}: {r}\nnode stderr: {}", node.stderr());

        let r = s.response(0);
        let population = u64::from(re_gait::app::params::Params::default().optimizer.population);
        assert_eq!(r["success"], true, "{}", fail("3 iterations", r));
        assert_eq!(r["iterations"], 3, "{r}");
        assert_eq!(r["evaluations"], 1 + 3 * population, "{r}");
        assert_eq!(r["seed"], 1, "{r}");
        let names: Vec<String> = serde_json::from_value(r["joint_names"].clone()).expect("names");
        assert_eq!(names, urdf_joint_names(), "{r}");
        assert_eq!(
            r["key_poses"].as_array().expect("key poses").len(),
            3 * names.len(),
            "{r}"
        );
        assert!(r["cost"].as_f64().is_some_and(|c| c > 0.0), "{r}");

        let r = s.response(1);
        assert!(
            r["message"]
                .as_str()
                .is_some_and(|m| m.contains("node.optimize_timeout_s = 2 s")),
            "{}",
            fail("the long request", r)
        );

        let r = s.response(2);
        assert_eq!(r["success"], true, "{}", fail("apply", r));
        assert_eq!(r["feasible"], true, "{r}");
        // Walking: the diagnostics say so, the /zmp phase leaves double stance, the gait time runs.
        assert!(
            states(&s, 3).iter().any(|x| x == "walking"),
            "states after the apply: {:?}",
            states(&s, 3)
        );
        let zmp = s.on("zmp", Some(3));
        assert!(
            zmp.iter().any(|m| m["phase"] != 2),
            "never left double stance"
        );
        assert!(
            zmp.iter().any(|m| m["gait_time"].as_f64() > Some(1.0)),
            "the gait time did not run"
        );
        let moved = s.on("joint_trajectory", Some(3));
        assert!(
            moved.first().map(|m| &m["q"]) != moved.last().map(|m| &m["q"]),
            "the setpoints did not move while walking"
        );

        let r = s.response(4);
        assert_eq!(r["success"], true, "{}", fail("walk false", r));
        let after = states(&s, 5);
        assert_eq!(
            after.last().map(String::as_str),
            Some("standing"),
            "states after /walk false: {after:?}"
        );
        let last = s.on("zmp", Some(5));
        assert!(
            last.last()
                .is_some_and(|m| m["phase"] == 2 && m["gait_time"] == 0.0),
            "not back in the stand: {:?}",
            last.last()
        );

        let r = s.response(6);
        assert_eq!(r["success"], true, "{}", fail("walk true", r));
        assert!(
            states(&s, 7).iter().any(|x| x == "walking"),
            "states after /walk true: {:?}",
            states(&s, 7)
        );
        check_streams(&s, 5, 100.0, 4);
        assert!(!node.stderr().contains("panicked"), "{}", node.stderr());
    });
}

/// `/optimize_gait` answered to an rclpy client that reaches the node over the machine's network
/// interface only (Fast DDS on UDP over that address: no loopback, no shared memory), as a laptop
/// beside the robot does. RustDDS sizes its datagrams by the path's MTU there (1,400 bytes on
/// this machine's eth0) and its fragments do not reach Fast DDS, so every answer must fit one
/// datagram: a cold answer and the same request again, answered from the gait cache with a long
/// message, both arrive whole.
#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn optimize_gait_answers_reach_a_client_over_the_network() {
    let _one = serial();
    let address = network_address().expect(
        "this test needs an IPv4 interface other than loopback (the robot's network): none found",
    );
    with_timeout(Duration::from_secs(120), move || {
        let dir = TempDir::new("network");
        let (node, domain) = optimizing_node(&dir, "");
        let request = json!({"iterations": 3, "seed": 5});
        let script = json!([
            {"optimize_gait": request, "timeout": 30},
            {"optimize_gait": request, "timeout": 30},
        ]);
        let script_path = dir.file("network.json", &script.to_string());
        let mut cmd = rclpy_peer_over("rclpy_session.py", domain, address, &dir);
        cmd.arg("--script")
            .arg(&script_path)
            .arg("--stream")
            .arg(dir.join("network.jsonl"))
            .args(["--discovery", "40"]);
        let mut p = Proc::spawn(cmd, &dir, "network");
        let s = finish_session(
            &mut p,
            &dir,
            "network",
            Some(&node),
            Duration::from_secs(110),
        );
        let fail = |what: &str, r: &Value| format!("{what}: {r}\nnode stderr: {}", node.stderr());

        let cold = s.response(0);
        assert_eq!(cold["success"], true, "{}", fail("cold", cold));
        assert_eq!(cold["cached"], false, "{cold}");
        let again = s.response(1);
        assert_eq!(again["success"], true, "{}", fail("again", again));
        assert_eq!(again["cached"], true, "{again}");
        assert_eq!(again["key_poses"], cold["key_poses"], "{again}");
        assert_eq!(again["cost"], cold["cost"], "{again}");
        let names = again["joint_names"].as_array().map_or(0, Vec::len);
        assert_eq!(names, urdf_joint_names().len(), "{again}");
        assert!(!node.stderr().contains("panicked"), "{}", node.stderr());
    });
}

/// Recording while an rclpy subscriber listens: every message it received is in the bag (read
/// with rosbags), so the bag holds at least as many. Then `re-gait replay` of that bag into an
/// rclpy subscriber already listening: the recorded messages arrive typed, with their stamps.
#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn record_while_rclpy_listens_then_replay_into_rclpy() {
    let _one = serial();
    with_timeout(Duration::from_secs(120), || {
        let dir = TempDir::new("record");
        let bag = dir.join("run1");
        let domain = free_domain(RCLPY_DOMAINS);
        let params = dir.file(
            "params.yaml",
            &node_params(&format!(
                "      servo_rate_hz: 100\n      record_dir: {}\n",
                bag.display()
            )),
        );
        let mut node = ros_node(domain, &params, &[], &dir);
        let live = session(
            domain,
            &json!([{"record": 3.0}]),
            &[],
            Some(&node),
            &dir,
            Duration::from_secs(60),
        );
        node.signal(libc::SIGINT);
        assert_eq!(
            node.wait_exit(Duration::from_secs(5)),
            Some(0),
            "{}",
            node.stderr()
        );

        let v = peer_json("bag_read.py", &[bag.to_str().expect("utf-8")]);
        let in_bag = |topic: &str| -> BTreeSet<i64> {
            serde_json::from_value(v["topics"][topic]["stamps"].clone())
                .unwrap_or_else(|e| panic!("{topic} stamps in the bag: {e}: {v}"))
        };
        for (topic, key) in [("/joint_trajectory", "joint_trajectory"), ("/zmp", "zmp")] {
            let got = stamps(&live.on(key, None), key);
            let bagged = in_bag(topic);
            let missing = got.iter().filter(|t| !bagged.contains(t)).count();
            eprintln!(
                "{topic}: {} received live, {} in the bag",
                got.len(),
                bagged.len()
            );
            assert!(
                got.len() > 200,
                "{topic}: only {} received in 3 s",
                got.len()
            );
            assert_eq!(
                missing,
                0,
                "{topic}: {missing} of {} received are not in the bag",
                got.len()
            );
            assert!(bagged.len() >= got.len());
        }

        // The replay, into a subscriber that is up (and has no node to wait for).
        let ready = dir.join("replayed.ready");
        let ready_arg = ready.display().to_string();
        let mut listener = start_session(
            domain,
            &json!([{"record": 12.0}]),
            &["--no-node", "--ready", &ready_arg],
            &dir,
            "replayed",
        );
        let t0 = Instant::now();
        while !ready.exists() {
            assert!(
                t0.elapsed() < Duration::from_secs(20),
                "replay listener not ready: {}",
                listener.stderr()
            );
            std::thread::sleep(Duration::from_millis(50));
        }
        let mut replay = Command::new(BIN);
        replay
            .arg("replay")
            .arg(&bag)
            .env("ROS_DOMAIN_ID", domain.to_string())
            .env_remove("RMW_IMPLEMENTATION");
        let mut player = Proc::spawn(replay, &dir, "replay");
        assert_eq!(
            player.wait_exit(Duration::from_secs(30)),
            Some(0),
            "{}",
            player.stderr()
        );
        let back = finish_session(
            &mut listener,
            &dir,
            "replayed",
            None,
            Duration::from_secs(30),
        );
        for (topic, key) in [
            ("/joint_trajectory", "joint_trajectory"),
            ("/zmp", "zmp"),
            ("/diagnostics", "diagnostics"),
        ] {
            let bagged = in_bag(topic);
            let got = stamps(&back.on(key, None), key);
            let foreign = got.iter().filter(|t| !bagged.contains(t)).count();
            eprintln!(
                "{topic}: {} replayed into rclpy of {} in the bag",
                got.len(),
                bagged.len()
            );
            assert_eq!(
                foreign, 0,
                "{topic}: {foreign} replayed stamps are not in the bag"
            );
            // The player waits for its subscribers (by default), so none of the first ones is
            // lost: every recorded message arrives.
            assert_eq!(
                got.len(),
                bagged.len(),
                "{topic}: {} of the {} in the bag were replayed into rclpy",
                got.len(),
                bagged.len()
            );
        }
        let names: Vec<String> =
            serde_json::from_value(back.report["joint_names"].clone()).expect("names");
        assert_eq!(names, urdf_joint_names());
    });
}

/// ROS command-line conventions, seen from rclpy in the graph: `-r __ns:=/robot1` and
/// `-r __node:=legs` name the node, `-r joint_trajectory:=/arm/joint_trajectory` moves one topic
/// (absolute), `-r walk:=~/walk` a service into the node's own namespace, the rest follow the
/// namespace; `-p node.servo_rate_hz:=50` overrides the params file's rate.
#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn ros_args_name_the_node_remap_its_endpoints_and_override_a_param() {
    let _one = serial();
    with_timeout(Duration::from_secs(90), || {
        let dir = TempDir::new("remap");
        let params = dir.file(
            "params.yaml",
            &node_params("      servo_rate_hz: 100\n      lookahead_points: 2\n"),
        );
        let domain = free_domain(RCLPY_DOMAINS);
        let node = ros_node(
            domain,
            &params,
            &[
                "-r",
                "__ns:=/robot1",
                "-r",
                "__node:=legs",
                "-r",
                "joint_trajectory:=/arm/joint_trajectory",
                "--remap",
                "walk:=~/walk",
                "-p",
                "node.servo_rate_hz:=50",
            ],
            &dir,
        );
        let script = json!([{"record": 3.0}, {"walk": true}, {"record": 0.5}]);
        let args = [
            "--node",
            "legs",
            "--namespace",
            "/robot1",
            "--topic-prefix",
            "/robot1/",
            "--at",
            "joint_trajectory=/arm/joint_trajectory",
            "--at",
            "walk=/robot1/legs/walk",
        ];
        let s = session(
            domain,
            &script,
            &args,
            Some(&node),
            &dir,
            Duration::from_secs(60),
        );
        let g = &s.report["graph"];
        let has = |kind: &str, name: &str, ty: &str| {
            g[kind]
                .as_array()
                .expect(kind)
                .iter()
                .any(|e| *e == json!([name, [ty]]))
        };
        assert!(
            g["nodes"]
                .as_array()
                .expect("nodes")
                .contains(&json!("/robot1/legs")),
            "nodes: {}",
            g["nodes"]
        );
        for (kind, name, ty) in [
            (
                "publishers",
                "/arm/joint_trajectory",
                "trajectory_msgs/msg/JointTrajectory",
            ),
            ("publishers", "/robot1/zmp", "re_gait_msgs/msg/ZmpState"),
            (
                "publishers",
                "/robot1/diagnostics",
                "diagnostic_msgs/msg/DiagnosticArray",
            ),
            (
                "services",
                "/robot1/optimize_gait",
                "re_gait_msgs/srv/OptimizeGait",
            ),
            ("services", "/robot1/legs/walk", "std_srvs/srv/SetBool"),
        ] {
            assert!(
                has(kind, name, ty),
                "no {name} ({ty}) among the {kind}: {}",
                g[kind]
            );
        }
        assert!(!has(
            "publishers",
            "/joint_trajectory",
            "trajectory_msgs/msg/JointTrajectory"
        ));
        check_streams(&s, 0, 50.0, 2);
        let walk = s.response(1);
        assert_eq!(walk["message"], NO_GAIT, "{walk}");
        let logged = s.on("rosout", None).iter().any(|l| {
            l["name"] == "legs" && l["msg"].as_str().is_some_and(|m| m.contains("/walk true"))
        });
        assert!(
            logged,
            "no /walk line from `legs` on /rosout: {:?}",
            s.on("rosout", None)
        );
        assert!(!node.stderr().contains("panicked"), "{}", node.stderr());
    });
}
