//! The node's `/optimize_gait` action against ROS 2 itself: rclpy's `ActionClient` over Fast DDS
//! (`tests/peers/rclpy_action.py`, from the wheels of `tests/peers/setup_ros.sh`, with
//! `re_gait_msgs` built from `msgs/` by rosidl), each test on a random free ROS_DOMAIN_ID; and
//! `re-gait call optimize`, which uses the action, against the node.
//!
//! Needs that venv: `RE_GAIT_ROS_PYTHON=$(bash tests/peers/setup_ros.sh | tail -n1) cargo test
//! --test node_rclpy_action -- --include-ignored`. The tests run one at a time; every child is
//! killed when its guard drops, and every test runs under a timeout. Fast DDS runs on loopback
//! only (see `tests/common`): a result with key poses is larger than one datagram.

mod common;

use common::{
    BIN, NO_GAIT, Proc, RCLPY_DOMAINS, TempDir, free_domain, node_command, node_params, rclpy_peer,
    serial, urdf_joint_names, with_timeout,
};
use serde_json::{Value, json};
use std::process::Command;
use std::time::Duration;

/// rcl's goal statuses (action_msgs/msg/GoalStatus).
const SUCCEEDED: i64 = 4;
const CANCELED: i64 = 5;
const ABORTED: i64 = 6;

/// The node on `domain` with the default parameters (100 Hz), its logs in `dir`, and a gait
/// cache of its own (a node whose cache holds the request answers from it, without iterations).
fn node(domain: u16, dir: &TempDir, name: &str) -> Proc {
    let params = dir.file(
        &format!("{name}.yaml"),
        &node_params("      servo_rate_hz: 100\n"),
    );
    let mut cmd = node_command(domain, &params);
    cmd.env("XDG_CACHE_HOME", dir.join(&format!("{name}-cache")));
    Proc::spawn(cmd, dir, name)
}

/// `rclpy_action.py` with `script` on `domain`, to its end: its report.
fn session(domain: u16, script: &Value, node: &Proc, dir: &TempDir, name: &str) -> Value {
    let path = dir.file(&format!("{name}.json"), &script.to_string());
    let mut cmd = rclpy_peer("rclpy_action.py", domain);
    cmd.arg("--script").arg(&path);
    let mut p = Proc::spawn(cmd, dir, name);
    p.json(Duration::from_secs(120), Some(node))
}

fn num(v: &Value, what: &str) -> f64 {
    v.as_f64()
        .unwrap_or_else(|| panic!("{what}: not a number: {v}"))
}

/// The fields an optimisation's answer shares with any other of the same request and seed: all
/// but the wall time and the message.
fn outcome(r: &Value) -> Value {
    let mut r = r.clone();
    let o = r.as_object_mut().expect("an answer");
    o.remove("elapsed");
    o.remove("message");
    r
}

/// Feedback as rclpy received it, checked: iterations 1, 2, ... in order, evaluations
/// 1 + P x iteration, the best cost never rising, the planned count the same throughout.
fn check_feedback(feedback: &[Value], population: u64, planned: u64) {
    assert!(!feedback.is_empty(), "no feedback");
    let mut best = f64::INFINITY;
    for (k, f) in feedback.iter().enumerate() {
        let it = f["iteration"].as_u64().expect("iteration");
        assert_eq!(it, k as u64 + 1, "feedback {k}: {f}");
        assert_eq!(f["evaluations"], 1 + population * it, "{f}");
        assert_eq!(f["planned_iterations"], planned, "{f}");
        let cost = num(&f["best_cost"], "best_cost");
        assert!(
            cost <= best,
            "the best cost rose at iteration {it}: {cost} > {best}"
        );
        best = cost;
        assert!(num(&f["elapsed"], "elapsed") > 0.0, "{f}");
    }
}

/// A goal of 8 iterations: one feedback message per iteration with increasing iteration numbers
/// and a best cost that never rises (the last one the result's cost), status SUCCEEDED; its
/// result equal, bit for bit in the costs and key poses, to what a fresh node's service answers
/// for the same request and seed. A bad goal is accepted and ends ABORTED with the error that
/// names the field and the bound.
#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn feedback_every_iteration_and_the_result_is_the_services() {
    let _one = serial();
    with_timeout(Duration::from_secs(240), || {
        let dir = TempDir::new("action_result");
        let request = json!({"iterations": 8, "seed": 5});
        let domain = free_domain(RCLPY_DOMAINS);
        let a = node(domain, &dir, "node_a");
        let script = json!([
            {"goal": request, "name": "good"},
            {"goal": {"step_period": 50.0}, "name": "bad"},
        ]);
        let report = session(domain, &script, &a, &dir, "action");
        drop(a);
        let good = &report["goals"]["good"];
        assert_eq!(good["accepted"], true, "{good}");
        assert_eq!(good["status"], SUCCEEDED, "{good}");
        let result = &good["result"];
        assert_eq!(result["success"], true, "{result}");
        assert_eq!(result["iterations"], 8);
        let raw = good["raw_feedback"].as_array().expect("feedback");
        // Every iteration's feedback was published, once, in order.
        assert_eq!(raw.len(), 8, "{raw:?}");
        check_feedback(raw, 20, 8);
        let last = &raw[raw.len() - 1];
        assert_eq!(last["evaluations"], result["evaluations"]);
        // The search scores one step of the cycle (the robot is mirror symmetric), the result
        // is the whole cycle's evaluation of the same gait: equal to rounding.
        let (fed, got) = (
            num(&last["best_cost"], "best_cost"),
            num(&result["cost"], "cost"),
        );
        assert!(
            (fed - got).abs() <= 1e-9 * got.abs(),
            "the last feedback's best {fed} is not the result {got}"
        );
        // What a user's callback sees: the same messages, a prefix of them (rclpy drops a goal's
        // feedback callback once its result is in).
        let seen = good["feedback"].as_array().expect("callback feedback");
        assert!(
            !seen.is_empty(),
            "the ActionClient's callback got no feedback"
        );
        for (s, r) in seen.iter().zip(raw) {
            assert_eq!(outcome_fb(s), outcome_fb(r));
        }
        let names: Vec<String> =
            serde_json::from_value(result["joint_names"].clone()).expect("names");
        assert_eq!(names, urdf_joint_names());
        assert_eq!(
            result["key_poses"].as_array().expect("poses").len(),
            3 * names.len()
        );

        let bad = &report["goals"]["bad"];
        assert_eq!(
            bad["accepted"], true,
            "a bad goal is accepted to say why: {bad}"
        );
        assert_eq!(bad["status"], ABORTED, "{bad}");
        let message = bad["result"]["message"].as_str().expect("message");
        assert!(
            message.starts_with("step_period (gait.step_period_s) = 50")
                && message.contains("[0.2, 5] s"),
            "{message}"
        );
        assert_eq!(bad["raw_feedback"].as_array().map(Vec::len), Some(0));

        // The service on a fresh node with an empty cache (this node's holds the action's gait).
        let domain = free_domain(RCLPY_DOMAINS);
        let b = node(domain, &dir, "node_b");
        let report = session(domain, &json!([{"call": request}]), &b, &dir, "service");
        let answer = &report["steps"][0]["response"];
        assert_eq!(answer["success"], true, "{answer}");
        assert_eq!(
            outcome(result),
            outcome(answer),
            "the action's result and the service's"
        );
        let bits = |v: &Value| -> Vec<u64> {
            v["key_poses"]
                .as_array()
                .expect("poses")
                .iter()
                .map(|x| num(x, "pose").to_bits())
                .collect()
        };
        assert_eq!(bits(result), bits(answer));
        assert_eq!(
            num(&result["cost"], "cost").to_bits(),
            num(&answer["cost"], "cost").to_bits()
        );
    });
}

/// A feedback message without its arrival time.
fn outcome_fb(f: &Value) -> Value {
    let mut f = f.clone();
    f.as_object_mut().expect("feedback").remove("t");
    f
}

/// A long goal with `apply`, canceled after its third feedback: while it runs a second goal is
/// rejected and a service call refused as busy; the cancel is accepted, the goal ends CANCELED
/// within about one iteration (at most two iterations past the feedback seen when the cancel
/// was sent, and in less than two of its longest iterations plus a second), with the best so
/// far (its cost the last feedback's) and `success` false, not applied: /diagnostics still says
/// standing with no cost, and `/walk true` is refused for want of a gait.
#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn cancel_returns_the_best_so_far_unapplied_and_a_busy_goal_is_rejected() {
    let _one = serial();
    with_timeout(Duration::from_secs(240), || {
        let dir = TempDir::new("action_cancel");
        let domain = free_domain(RCLPY_DOMAINS);
        let n = node(domain, &dir, "node");
        let script = json!([
            {"goal": {"iterations": 200, "seed": 7, "apply": true}, "name": "long", "wait": false},
            {"feedback": "long", "count": 3},
            {"goal": {"iterations": 5}, "name": "second"},
            {"call": {"iterations": 5}},
            {"cancel": "long"},
            {"result": "long"},
            {"record": 2.5},
            {"walk": true},
        ]);
        let report = session(domain, &script, &n, &dir, "cancel");
        let second = &report["goals"]["second"];
        assert_eq!(second["accepted"], false, "a goal while one runs: {second}");
        let busy = &report["steps"][3]["response"];
        assert_eq!(busy["success"], false, "{busy}");
        assert!(
            busy["message"]
                .as_str()
                .expect("message")
                .starts_with("busy"),
            "{busy}"
        );

        let long = &report["goals"]["long"];
        assert_eq!(long["cancel"]["return_code"], 0, "{long}");
        assert_eq!(long["cancel"]["goals_canceling"], 1, "{long}");
        assert_eq!(long["status"], CANCELED, "{long}");
        let result = &long["result"];
        assert_eq!(result["success"], false, "{result}");
        let message = result["message"].as_str().expect("message");
        assert!(message.contains("not applied"), "{message}");
        let done = result["iterations"].as_u64().expect("iterations");
        let at_cancel = long["feedback_at_cancel"].as_u64().expect("count");
        assert!(
            done >= at_cancel && done <= at_cancel + 2,
            "{done} iterations run, {at_cancel} seen when the cancel was sent"
        );
        assert_eq!(result["evaluations"], 1 + 20 * done);
        let raw = long["raw_feedback"].as_array().expect("feedback");
        assert_eq!(raw.len() as u64, done, "one feedback per iteration run");
        check_feedback(raw, 20, 200);
        let (fed, got) = (
            num(&raw[raw.len() - 1]["best_cost"], "best"),
            num(&result["cost"], "cost"),
        );
        assert!(
            (fed - got).abs() <= 1e-9 * got.abs(),
            "the best so far {fed} is not the result {got} (equal to rounding: see above)"
        );
        assert_eq!(
            result["key_poses"].as_array().map(Vec::len),
            Some(3 * urdf_joint_names().len())
        );
        // Timing, judged against this run's own iterations.
        let times: Vec<f64> = raw.iter().map(|f| num(&f["elapsed"], "elapsed")).collect();
        let longest = times
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(times[0], f64::max);
        let took = num(&long["result_s"], "result") - num(&long["cancel_sent_s"], "sent");
        eprintln!("canceled in {took:.3} s; the longest iteration {longest:.3} s");
        assert!(
            took < 2.0 * longest + 1.0,
            "canceled in {took:.3} s; the longest iteration took {longest:.3} s"
        );

        // Not applied.
        let after: Vec<&Value> = report["diagnostics"]
            .as_array()
            .expect("diagnostics")
            .iter()
            .filter(|d| d["step"] == 6)
            .collect();
        assert!(!after.is_empty(), "no /diagnostics after the cancel");
        for d in &after {
            assert_eq!(d["state"], "standing", "{d}");
            assert_eq!(d["optimising"], "false", "{d}");
            assert_eq!(d["last_cost"], "none", "{d}");
        }
        let walk = &report["steps"][7]["response"];
        assert_eq!(walk["success"], false, "{walk}");
        assert_eq!(walk["message"], NO_GAIT, "{walk}");
    });
}

/// `re-gait call optimize` (the action) against the node: a progress line on stderr for every
/// iteration (stderr is not a terminal here), the result as YAML on stdout; and `re-gait call
/// optimize --service` on a fresh node answers the same for the same request and seed.
#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn call_optimize_shows_the_feedback_and_matches_the_service() {
    let _one = serial();
    with_timeout(Duration::from_secs(240), || {
        let dir = TempDir::new("action_call");
        let args = ["call", "optimize", "--iterations", "6", "--seed", "9"];
        let run = |extra: &[&str], name: &str| -> (Value, String) {
            let domain = free_domain(RCLPY_DOMAINS);
            let n = node(domain, &dir, &format!("node_{name}"));
            let mut cmd = Command::new(BIN);
            cmd.args(args)
                .args(extra)
                .env("ROS_DOMAIN_ID", domain.to_string())
                .env_remove("RMW_IMPLEMENTATION");
            let mut p = Proc::spawn(cmd, &dir, name);
            let code = p.wait_exit(Duration::from_secs(120));
            assert_eq!(
                code,
                Some(0),
                "{name}: {}\nnode: {}",
                p.stderr(),
                n.stderr()
            );
            let yaml: serde_yaml::Value = serde_yaml::from_str(&p.stdout()).expect("YAML");
            (serde_json::to_value(yaml).expect("as JSON"), p.stderr())
        };
        let (action, progress) = run(&[], "action");
        let lines: Vec<&str> = progress
            .lines()
            .filter(|l| l.trim_start().starts_with("iteration"))
            .collect();
        assert_eq!(
            lines.len(),
            6,
            "one progress line per iteration:\n{progress}"
        );
        for (k, l) in lines.iter().enumerate() {
            assert!(
                l.contains(&format!("iteration {:>4}/6", k + 1)),
                "line {k}: {l}"
            );
        }
        assert_eq!(action["success"], true, "{action}");
        let (service, quiet) = run(&["--service"], "service");
        assert!(
            !quiet.contains("iteration"),
            "the service has no progress to show: {quiet}"
        );
        assert_eq!(outcome(&action), outcome(&service));
    });
}

/// `re-gait call optimize` and Ctrl-C: SIGINT after the second progress line cancels the goal;
/// the best so far is printed (`success: false`, the message naming the iterations run, far fewer
/// than the 200 asked) and the exit code is 1.
#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn call_optimize_cancels_on_sigint() {
    let _one = serial();
    with_timeout(Duration::from_secs(180), || {
        let dir = TempDir::new("action_sigint");
        let domain = free_domain(RCLPY_DOMAINS);
        let n = node(domain, &dir, "node");
        let mut cmd = Command::new(BIN);
        cmd.args(["call", "optimize", "--iterations", "200", "--seed", "4"])
            .env("ROS_DOMAIN_ID", domain.to_string())
            .env_remove("RMW_IMPLEMENTATION");
        let mut p = Proc::spawn(cmd, &dir, "call");
        let progressed = |p: &Proc| p.stderr().matches("iteration ").count() >= 2;
        let until = std::time::Instant::now() + Duration::from_secs(60);
        while !progressed(&p) {
            assert!(
                std::time::Instant::now() < until,
                "no progress: {}\nnode: {}",
                p.stderr(),
                n.stderr()
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        p.signal(libc::SIGINT);
        let code = p.wait_exit(Duration::from_secs(60));
        let err = p.stderr();
        assert_eq!(code, Some(1), "{err}");
        assert!(err.contains("canceling the goal"), "{err}");
        let yaml: serde_yaml::Value = serde_yaml::from_str(&p.stdout()).expect("YAML");
        let result = serde_json::to_value(yaml).expect("as JSON");
        assert_eq!(result["success"], false, "{result}");
        let done = result["iterations"].as_u64().expect("iterations");
        assert!((2..200).contains(&done), "{done} iterations");
        let message = result["message"].as_str().expect("message");
        assert!(
            message.contains(&format!("after {done} of 200 iterations")),
            "{message}"
        );
        assert_eq!(result["key_poses"].as_array().map(Vec::len), Some(69));
    });
}
