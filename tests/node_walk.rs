//! The node binary walking, driven through its services from an independent DDS participant
//! (Eclipse Cyclone DDS from PyPI, `tests/peers/dds_walk_session.py`), Cyclone service mapping, on
//! loopback, on a random free ROS_DOMAIN_ID.
//!
//! Needs the peers' venv: `RE_GAIT_PYTHON=$(bash tests/peers/setup_venv.sh | tail -n1) cargo
//! test --test node_walk -- --include-ignored` (a plain `cargo test` ignores the tests with the
//! peer). One node at a time (a lock); every child is killed when its guard drops and every test
//! runs under a timeout that kills what it started.
//!
//! Nothing here asserts on rates or gaps between messages: this machine wakes sleeping threads
//! 10-40 ms late at random. Time differences come from the node's own sample clock (`gait_time`
//! on /zmp) wherever it exists; see [`no_jump`].

mod common;

use common::{
    NO_GAIT, NODE_DOMAINS, Proc, TempDir, checked_in_urdf, free_domain, node_command, node_params,
    peer, peer_json, serial, urdf_joint_names, with_timeout,
};
use serde_json::{Value, json};
use std::collections::BTreeSet;
use std::fs;
use std::time::Duration;

/// The servo rate of every node here, Hz, and its period, s.
const RATE: f64 = 100.0;
const PERIOD: f64 = 1.0 / RATE;

/// The node at 100 Hz with the Cyclone service mapping, from a params file.
fn start_node(dir: &TempDir) -> (Proc, u16) {
    start_node_with(dir, "", &[])
}

/// [`start_node`] with more `node:` params lines (`extra`, indented) and environment variables
/// (the test-only fault injection, `RE_GAIT_FAULT_INJECTION`).
fn start_node_with(dir: &TempDir, extra: &str, env: &[(&str, &str)]) -> (Proc, u16) {
    let params = dir.file(
        "params.yaml",
        &node_params(&format!(
            "      servo_rate_hz: 100\n      service_mapping: cyclone\n{extra}"
        )),
    );
    let domain = free_domain(NODE_DOMAINS);
    let mut cmd = node_command(domain, &params);
    for (k, v) in env {
        cmd.env(k, v);
    }
    (Proc::spawn(cmd, dir, "node"), domain)
}

/// One setpoint as the peer recorded it: point 0 of a trajectory message joined with the /zmp
/// message of the same stamp.
#[derive(Debug, Clone)]
struct Sample {
    /// Index of the script step running when it arrived (-1: before the first step).
    step: i64,
    stamp_ns: i64,
    q: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    names_ok: bool,
    phase: Option<u64>,
    gait_time: Option<f64>,
}

/// What a session returned: the peer's report and every setpoint, in stamp order.
struct Session {
    report: Value,
    samples: Vec<Sample>,
}

impl Session {
    /// The answer of script step `i` (panics, with the report, if it was not answered).
    fn response(&self, i: usize) -> &Value {
        let s = &self.report["steps"][i];
        assert_eq!(s["answered"], true, "step {i} not answered: {s}");
        &s["response"]
    }

    fn during(&self, steps: impl Fn(i64) -> bool) -> Vec<&Sample> {
        self.samples.iter().filter(|s| steps(s.step)).collect()
    }
}

/// Run the peer with `script` against the node on `domain`; fail with the logs if it fails.
fn session(domain: u16, script: &Value, node: &Proc, dir: &TempDir, limit: Duration) -> Session {
    let script_path = dir.file("script.json", &script.to_string());
    let stream = dir.join("stream.jsonl");
    let mut cmd = peer("dds_walk_session.py");
    cmd.arg("--domain")
        .arg(domain.to_string())
        .arg("--urdf")
        .arg(checked_in_urdf("robo_erectus.urdf"))
        .arg("--script")
        .arg(&script_path)
        .arg("--stream")
        .arg(&stream)
        .arg("--node-pid")
        .arg(node.pid().to_string());
    let report = Proc::spawn(cmd, dir, "session").json(limit, Some(node));
    let text = fs::read_to_string(&stream).expect("stream file");
    let floats = |v: &Value| -> Vec<f64> {
        v.as_array()
            .expect("array")
            .iter()
            .map(|x| x.as_f64().expect("number"))
            .collect()
    };
    let mut samples: Vec<Sample> = text
        .lines()
        .map(|l| {
            let v: Value = serde_json::from_str(l).expect("stream line");
            Sample {
                step: v["step"].as_i64().expect("step"),
                stamp_ns: v["stamp"].as_i64().expect("stamp"),
                q: floats(&v["q"]),
                v: floats(&v["v"]),
                a: floats(&v["a"]),
                names_ok: v["names_ok"] == true,
                phase: v["phase"].as_u64(),
                gait_time: v["gait_time"].as_f64(),
            }
        })
        .collect();
    samples.sort_by_key(|s| s.stamp_ns);
    assert!(!samples.is_empty(), "no setpoints recorded: {report}");
    assert_eq!(report["limit_violations"], 0, "URDF limits: {report}");
    assert!(
        samples.iter().all(|s| s.names_ok && s.q.len() == 23),
        "joint names differ from the URDF"
    );
    let stamps: Vec<i64> = samples.iter().map(|s| s.stamp_ns).collect();
    assert!(
        stamps.windows(2).all(|w| w[0] < w[1]),
        "duplicate stamps on /joint_trajectory"
    );
    Session { report, samples }
}

/// Largest |q_j - pose_j| over the joints.
fn distance(q: &[f64], pose: &[f64]) -> f64 {
    q.iter()
        .zip(pose)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}

/// Every sample holds `pose` still (to `tol`) with zero velocity.
fn all_at(samples: &[&Sample], pose: &[f64], tol: f64) -> Result<(), String> {
    for s in samples {
        let d = distance(&s.q, pose);
        let v = s.v.iter().map(|x| x.abs()).fold(0.0, f64::max);
        if d > tol || v > tol {
            return Err(format!(
                "stamp {}: {d:e} rad from the pose, |v| {v:e} (step {}, phase {:?}, gait_time \
                 {:?})",
                s.stamp_ns, s.step, s.phase, s.gait_time
            ));
        }
    }
    Ok(())
}

/// NO JUMP between consecutive setpoints (stamp order).
///
/// The sample times: the node samples the walker at its tick time but stamps with the wall clock
/// after sampling, so stamp differences are off from the sampling differences by up to a period
/// plus however long the servo thread was preempted (tens of ms on this machine). Where both
/// setpoints come from one motion (`gait_time > 0` on both, increasing) the exact sample
/// difference is `dt = Δgait_time`. A motion starts at rest at the stand pose at `gait_time = 0`
/// and point 0 is sampled one period ahead, so from standing to the first walking setpoint
/// `dt = gait_time + period` from the stand (velocity 0). From walking back to standing there is
/// no sample clock: `dt = Δstamp + period + 0.1 s`, an upper bound on the real difference (the
/// bound below grows with dt, so an upper bound on dt keeps it sound).
///
/// The bound: with |q''| <= A on [t0, t1], v(s) lies under both v0 + A s and v1 + A (dt - s);
/// integrating the lower of the two gives |Δq - dt (v0 + v1) / 2| <= A dt² / 4, so
/// |Δq| <= dt (|v0| + |v1|) / 2 + A dt² / 2 (the form used, twice the slack in A), and by the mean
/// value theorem |Δv| <= A dt. A = 1.25 max |a| seen in the stream + 0.1 rad/s² (the sampled
/// accelerations need not hit the true maximum between samples). Two standing setpoints must be
/// equal.
fn no_jump(samples: &[Sample]) -> Result<(usize, f64, String), String> {
    let amax = samples
        .iter()
        .flat_map(|s| s.a.iter())
        .map(|a| a.abs())
        .fold(0.0, f64::max);
    let a_bound = 1.25 * amax + 0.1;
    let mut checked = 0;
    let mut worst = 0.0_f64; // largest |Δq| / bound seen
    let mut worst_at = String::new();
    let mut bad = Vec::new();
    for w in samples.windows(2) {
        let (p, n) = (&w[0], &w[1]);
        let (Some(gp), Some(gn)) = (p.gait_time, n.gait_time) else {
            continue; // the /zmp of one of them did not arrive: no clock
        };
        let stamp_dt = (n.stamp_ns - p.stamp_ns) as f64 * 1e-9;
        let dt = match (gp > 0.0, gn > 0.0) {
            (true, true) if gn > gp => gn - gp,
            (false, true) => gn + PERIOD,
            (true, _) => stamp_dt + PERIOD + 0.1,
            (false, false) => {
                let d = distance(&p.q, &n.q);
                if d > 1e-12 {
                    bad.push(format!(
                        "standing setpoints differ by {d:e} at {}",
                        n.stamp_ns
                    ));
                }
                checked += 1;
                continue;
            }
        };
        checked += 1;
        for j in 0..p.q.len() {
            let dq = (n.q[j] - p.q[j]).abs();
            let bound_q = dt * (p.v[j].abs() + n.v[j].abs()) / 2.0 + 0.5 * a_bound * dt * dt + 1e-6;
            let dv = (n.v[j] - p.v[j]).abs();
            let bound_v = a_bound * dt + 1e-6;
            if dq / bound_q > worst {
                worst = dq / bound_q;
                worst_at = format!("joint {j}, gait_time {gp} -> {gn}, dt {dt:.4} s");
            }
            if (dq > bound_q || dv > bound_v) && bad.len() < 10 {
                bad.push(format!(
                    "joint {j} at stamp {} (gait_time {gp} -> {gn}, dt {dt:.4} s, stamp dt \
                     {stamp_dt:.4} s): |Δq| {dq:.6} (bound {bound_q:.6}), |Δv| {dv:.6} (bound \
                     {bound_v:.6}); v {} -> {}, A {a_bound:.3}",
                    n.stamp_ns, p.v[j], n.v[j]
                ));
            }
        }
    }
    if bad.is_empty() {
        Ok((checked, worst, worst_at))
    } else {
        Err(bad.join("\n"))
    }
}

#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn optimize_apply_walks_smoothly() {
    let _one = serial();
    with_timeout(Duration::from_secs(100), || {
        let dir = TempDir::new("walk");
        let (node, domain) = start_node(&dir);
        let script = json!([
            {"record": 1.5},
            {"optimize_gait": {"iterations": 20, "seed": 3, "apply": true}, "timeout": 60},
            {"record": 8},
            {"walk": false, "timeout": 10},
            {"record": 8},
        ]);
        let s = session(domain, &script, &node, &dir, Duration::from_secs(95));
        let r = s.response(1);
        assert_eq!(r["success"], true, "{r}");
        assert_eq!(r["feasible"], true, "{r}");
        assert!(r["cost"].as_f64().is_some_and(f64::is_finite), "{r}");
        assert_eq!(r["iterations"], 20, "{r}");
        // 20 iterations of the default population, plus the start.
        let population = u64::from(re_gait::app::params::Params::default().optimizer.population);
        assert_eq!(r["evaluations"], 1 + population * 20, "{r}");
        assert_eq!(r["seed"], 3, "{r}");
        let names: Vec<String> = serde_json::from_value(r["joint_names"].clone()).expect("names");
        assert_eq!(names, urdf_joint_names());
        assert_eq!(names.len(), 23);
        let poses = r["key_poses"].as_array().expect("key_poses");
        assert_eq!(poses.len(), 3 * 23, "{r}");
        assert!(poses.iter().all(|x| x.as_f64().is_some_and(f64::is_finite)));

        // Standing before the answer: one pose, held.
        let stand = s.samples[0].q.clone();
        let before = s.during(|i| i <= 0);
        assert!(
            before.len() > 10,
            "{} setpoints before the call",
            before.len()
        );
        all_at(&before, &stand, 1e-12).expect("standing before /optimize_gait");
        assert!(before.iter().all(|x| x.phase.is_none_or(|p| p == 2)));

        // Walking after it.
        let walking = s.during(|i| i == 2);
        assert!(
            walking.len() > 100,
            "{} setpoints while walking",
            walking.len()
        );
        let moved = walking
            .iter()
            .map(|x| distance(&x.q, &stand))
            .fold(0.0, f64::max);
        assert!(moved > 1e-3, "the joints never left the stand: {moved}");
        let phases: BTreeSet<u64> = walking.iter().filter_map(|x| x.phase).collect();
        assert_eq!(
            phases,
            BTreeSet::from([0, 1, 2]),
            "phases while walking for 8 s"
        );
        let times: Vec<f64> = walking.iter().filter_map(|x| x.gait_time).collect();
        assert!(
            times.windows(2).all(|w| w[1] > w[0]) && times.last() > Some(&5.0),
            "gait_time does not increase: {:?}..{:?}",
            times.first(),
            times.last()
        );

        let stop = &s.report["steps"][3];
        assert_eq!(stop["response"]["success"], true, "{stop}");
        // Standing again, at the pose of the start (joint space: translation does not show).
        let after = s.during(|i| i == 4);
        let last = &after.last().expect("setpoints after /walk false").q;
        assert!(
            distance(last, &stand) <= 1e-6,
            "final pose differs from the stand pose by {:e} rad",
            distance(last, &stand)
        );
        let tail = &after[after.len().saturating_sub(50)..];
        all_at(tail, &stand, 1e-6).expect("standing still at the end");
        assert!(tail.iter().all(|x| x.gait_time.is_none_or(|g| g == 0.0)));

        match no_jump(&s.samples) {
            Ok((n, worst, at)) => eprintln!(
                "no jump: {n} consecutive pairs checked, worst |Δq|/bound {worst:.3} ({at})"
            ),
            Err(e) => panic!("jumps in the stream:\n{e}"),
        }
        eprintln!("{}", stamp_skew(&s.samples));
        assert!(!node.stderr().contains("panicked"), "{}", node.stderr());
    });
}

/// How far the stamps stray from the sample clock while walking (for the report, not asserted):
/// (Δstamp - Δgait_time) between consecutive walking setpoints, ms.
fn stamp_skew(samples: &[Sample]) -> String {
    let mut d: Vec<f64> = samples
        .windows(2)
        .filter_map(|w| {
            let (gp, gn) = (w[0].gait_time?, w[1].gait_time?);
            (gp > 0.0 && gn > gp)
                .then(|| ((w[1].stamp_ns - w[0].stamp_ns) as f64 * 1e-9 - (gn - gp)) * 1e3)
        })
        .collect();
    if d.is_empty() {
        return "stamp skew: no walking pairs".into();
    }
    d.sort_by(f64::total_cmp);
    format!(
        "stamp skew while walking (Δstamp - Δgait_time, ms): min {:.2}, median {:.2}, max {:.2} \
         over {} pairs",
        d[0],
        d[d.len() / 2],
        d[d.len() - 1],
        d.len()
    )
}

/// One bad request and what its refusal must say (each piece a substring of the message).
struct Bad {
    what: &'static str,
    request: Value,
    expect: Vec<String>,
}

fn bad(what: &'static str, request: Value, expect: &[&str]) -> Bad {
    Bad {
        what,
        request,
        expect: expect.iter().map(|s| s.to_string()).collect(),
    }
}

/// `field (param) = value is out of bounds` and the bound.
fn bound(field: &str, param: &str, value: &str, rule: &str) -> Vec<String> {
    vec![
        format!("{field} ({param}) = {value} is out of bounds"),
        rule.to_string(),
    ]
}

#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn bad_requests_are_refused_and_nothing_changes() {
    let _one = serial();
    with_timeout(Duration::from_secs(80), || {
        let gait = |field: &str, param: &str, value: &str, rule: &str| {
            bound(
                field,
                param,
                value,
                &format!("must be a finite number in {rule}"),
            )
        };
        let int = |field: &str, value: &str, rule: &str| {
            bound(field, &format!("optimizer.{field}"), value, rule)
        };
        let q_rule = |p: u32| format!("must satisfy 2 <= Q < P = {p} (Q selected, P population)");
        let non_finite =
            |field: &str, v: &str| vec![format!("{field} = {v} is not a finite number")];
        let mut cases = vec![
            bad("NaN step_length", json!({"step_length": "nan"}), &[]),
            bad("+inf step_height", json!({"step_height": "inf"}), &[]),
            bad("-inf step_period", json!({"step_period": "-inf"}), &[]),
            bad("NaN learning_rate", json!({"learning_rate": "nan"}), &[]),
            bad("negative step_period", json!({"step_period": -0.5}), &[]),
            bad("step_period 100 s", json!({"step_period": 100.0}), &[]),
            bad("step_height 0.5 m", json!({"step_height": 0.5}), &[]),
            bad("step_height 1 mm", json!({"step_height": 0.001}), &[]),
            bad("step_length 1 m", json!({"step_length": 1.0}), &[]),
            bad("negative step_length", json!({"step_length": -0.01}), &[]),
            bad("zmp_weight 1.5", json!({"zmp_weight": 1.5}), &[]),
            bad("zmp_weight -0.2", json!({"zmp_weight": -0.2}), &[]),
            bad("learning_rate 2", json!({"learning_rate": 2.0}), &[]),
            bad("learning_rate -0.1", json!({"learning_rate": -0.1}), &[]),
            bad("population 2", json!({"population": 2}), &[]),
            bad("selected 1", json!({"selected": 1}), &[]),
            bad("Q == P", json!({"population": 10, "selected": 10}), &[]),
            bad("Q > P", json!({"population": 10, "selected": 30}), &[]),
            bad(
                "iterations 1e9",
                json!({"iterations": 1_000_000_000u32}),
                &[],
            ),
        ];
        let expect = [
            non_finite("step_length", "NaN"),
            non_finite("step_height", "inf"),
            non_finite("step_period", "-inf"),
            non_finite("learning_rate", "NaN"),
            gait("step_period", "gait.step_period_s", "-0.5", "[0.2, 5] s"),
            gait("step_period", "gait.step_period_s", "100", "[0.2, 5] s"),
            gait(
                "step_height",
                "gait.step_height_m",
                "0.5",
                "[0.005, 0.08] m",
            ),
            gait(
                "step_height",
                "gait.step_height_m",
                "0.001",
                "[0.005, 0.08] m",
            ),
            gait("step_length", "gait.step_length_m", "1", "[0, 0.12] m"),
            gait("step_length", "gait.step_length_m", "-0.01", "[0, 0.12] m"),
            gait("zmp_weight", "cost.zmp_weight", "1.5", "[0, 1]"),
            gait("zmp_weight", "cost.zmp_weight", "-0.2", "[0, 1]"),
            gait("learning_rate", "optimizer.learning_rate", "2", "(0, 1]"),
            gait("learning_rate", "optimizer.learning_rate", "-0.1", "(0, 1]"),
            int("population", "2", "must be an integer in [3, 10000]"),
            int("selected", "1", &q_rule(20)),
            int("selected", "10", &q_rule(10)),
            int("selected", "30", &q_rule(10)),
            int(
                "iterations",
                "1000000000",
                "must be an integer in [1, 100000]",
            ),
        ];
        for (c, e) in cases.iter_mut().zip(expect) {
            c.expect = e;
        }
        assert!(cases.len() >= 15);

        let dir = TempDir::new("bad");
        let (node, domain) = start_node(&dir);
        let mut script = vec![json!({"record": 1.0})];
        script.extend(
            cases
                .iter()
                .map(|c| json!({"optimize_gait": c.request, "timeout": 15})),
        );
        let after_bad = script.len();
        script.push(json!({"record": 1.0}));
        let busy = script.len();
        script.push(
            json!({"busy": [{"iterations": 2000, "seed": 1}, {"iterations": 20}],
                           "timeout": 15}),
        );
        script.push(json!({"record": 1.0}));
        let s = session(domain, &json!(script), &node, &dir, Duration::from_secs(75));

        let mut failures = Vec::new();
        for (i, c) in cases.iter().enumerate() {
            let r = s.response(i + 1);
            let msg = r["message"].as_str().unwrap_or_default();
            if r["success"] != false || !c.expect.iter().all(|e| msg.contains(e.as_str())) {
                failures.push(format!(
                    "{}: success {}, message `{msg}`, want {:?}",
                    c.what, r["success"], c.expect
                ));
            }
        }
        let r = s.response(busy);
        let msg = r["message"].as_str().unwrap_or_default();
        if r["success"] != false
            || !msg.starts_with("busy: an optimisation has been running for ")
            || !msg.contains("requests are not queued, call again when it has finished")
        {
            failures.push(format!(
                "second request while one runs: success {}, message `{msg}`",
                r["success"]
            ));
        }
        assert!(
            failures.is_empty(),
            "refusals:\n{}\nnode stderr: {}",
            failures.join("\n"),
            node.stderr()
        );

        // The stream went on through the refusals, and the node stood still all along. (The
        // refusals come back within milliseconds, so whether a setpoint arrives while one is
        // pending is down to the scheduler: what is checked is that the stream is there after
        // them and after the busy refusal.)
        let stand = s.samples[0].q.clone();
        all_at(&s.samples.iter().collect::<Vec<_>>(), &stand, 1e-12)
            .expect("the node moved while refusing");
        for (name, range) in [
            ("after them", after_bad as i64..busy as i64),
            ("the busy pair and after", busy as i64..busy as i64 + 2),
        ] {
            let n = s.during(|i| range.contains(&i)).len();
            let per_step: Vec<(i64, usize, String)> = (-1..script.len() as i64)
                .map(|i| {
                    let end = s.report["steps"][i.max(0) as usize]["end_s"].to_string();
                    (i, s.during(|k| k == i).len(), end)
                })
                .collect();
            assert!(
                n > 0,
                "no setpoints during {name}; (step, setpoints, end_s): {per_step:?}"
            );
        }
        assert!(
            s.samples
                .iter()
                .all(|x| x.phase.is_none_or(|p| p == 2) && x.gait_time.is_none_or(|g| g == 0.0)),
            "left double stance while refusing"
        );
        assert!(!node.stderr().contains("panicked"), "{}", node.stderr());
    });
}

/// `/walk true` walks with the current gait, and only `/optimize_gait` with `apply` makes a gait
/// current (DESIGN.md section 3): before that, and after an optimisation without `apply`, it is
/// refused with the NoGait message; after `/walk false` and a stand, `/walk true` walks again.
#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn walk_without_gait_then_after_gait() {
    let _one = serial();
    with_timeout(Duration::from_secs(110), || {
        let dir = TempDir::new("nogait");
        let (node, domain) = start_node(&dir);
        let script = json!([
            {"record": 0.5},
            {"walk": true, "timeout": 10},
            {"optimize_gait": {"iterations": 20, "seed": 3}, "timeout": 60},
            {"record": 1.0},
            {"walk": true, "timeout": 10},
            {"optimize_gait": {"iterations": 20, "seed": 3, "apply": true}, "timeout": 60},
            {"record": 3.0},
            {"walk": false, "timeout": 10},
            {"record": 7.0},
            {"walk": true, "timeout": 10},
            {"record": 3.0},
        ]);
        let s = session(domain, &script, &node, &dir, Duration::from_secs(105));
        let r = s.response(1);
        assert_eq!(r["success"], false, "{r}");
        assert_eq!(r["message"], NO_GAIT, "{r}");
        let r = s.response(2);
        assert_eq!(r["success"], true, "{r}");
        assert_eq!(r["feasible"], true, "{r}");
        let stand = s.samples[0].q.clone();
        let r = s.response(4);
        assert_eq!(r["success"], false, "without apply no gait is current: {r}");
        assert_eq!(r["message"], NO_GAIT, "{r}");
        all_at(&s.during(|i| i <= 4), &stand, 1e-12).expect("standing until the apply");
        let r = s.response(5);
        assert_eq!(r["success"], true, "{r}");
        let r = s.response(9);
        assert_eq!(r["success"], true, "/walk true with a current gait: {r}");
        let walking = s.during(|i| i == 10);
        let moved = walking
            .iter()
            .map(|x| distance(&x.q, &stand))
            .fold(0.0, f64::max);
        assert!(moved > 1e-3, "the joints never left the stand: {moved}");
        let times: Vec<f64> = walking.iter().filter_map(|x| x.gait_time).collect();
        assert!(
            times.windows(2).all(|w| w[1] > w[0]) && times.last() > Some(&1.0),
            "gait_time does not increase"
        );
        if let Err(e) = no_jump(&s.samples) {
            panic!("jumps in the stream:\n{e}");
        }
        assert!(!node.stderr().contains("panicked"), "{}", node.stderr());
    });
}

/// The jump check itself catches a jump: a stream that walks smoothly (q = sin t, exact v and a)
/// passes, and the same stream with one setpoint moved by 0.01 rad fails.
#[test]
fn no_jump_catches_a_jump() {
    let stream = |bump: f64| -> Vec<Sample> {
        (0..200)
            .map(|k| {
                let t = 0.01 * (k + 1) as f64;
                let off = if k == 100 { bump } else { 0.0 };
                Sample {
                    step: 0,
                    stamp_ns: 1_000_000_000 + k * 10_000_000,
                    q: vec![t.sin() + off; 23],
                    v: vec![t.cos(); 23],
                    a: vec![-t.sin(); 23],
                    names_ok: true,
                    phase: Some(2),
                    gait_time: Some(t - PERIOD),
                }
            })
            .collect()
    };
    no_jump(&stream(0.0)).expect("a smooth stream");
    assert!(
        no_jump(&stream(0.01)).is_err(),
        "a 0.01 rad jump went unseen"
    );
}

/// The URDF velocity limits of the streamed joints, in order.
fn velocity_limits() -> Vec<f64> {
    let text = fs::read_to_string(checked_in_urdf("robo_erectus.urdf")).expect("urdf");
    text.lines()
        .filter(|l| l.contains("<limit "))
        .map(|l| {
            l.split("velocity=\"")
                .nth(1)
                .and_then(|v| v.split('"').next())
                .and_then(|v| v.parse().ok())
                .expect("a velocity limit")
        })
        .collect()
}

/// NO SETPOINT MOVES FASTER THAN ITS JOINT CAN: between consecutive setpoints (stamp order) each
/// joint moves at most its velocity limit times (Δstamp + 50 ms). The 50 ms cover this machine's
/// preemptions between a tick's sampling and its stamp; at the 5.24 rad/s of these joints the
/// bound is then at least 0.31 rad per 10 ms tick, 6 times what a walk moves, and a 0.5 rad jump
/// in one tick breaks it.
fn within_velocity_limits(samples: &[Sample]) -> Result<(), String> {
    let vmax = velocity_limits();
    let mut bad = Vec::new();
    for w in samples.windows(2) {
        let dt = (w[1].stamp_ns - w[0].stamp_ns) as f64 * 1e-9 + 0.05;
        for (j, v) in vmax.iter().enumerate() {
            let dq = (w[1].q[j] - w[0].q[j]).abs();
            if dq > v * dt && bad.len() < 10 {
                bad.push(format!(
                    "joint {j} moves {dq:.4} rad at stamp {} (bound {:.4})",
                    w[1].stamp_ns,
                    v * dt
                ));
            }
        }
    }
    if bad.is_empty() {
        Ok(())
    } else {
        Err(bad.join("\n"))
    }
}

/// The longest run of consecutive setpoints that are all the same pose and still.
fn longest_hold(samples: &[&Sample]) -> usize {
    let (mut best, mut run) = (0, 0);
    for w in samples.windows(2) {
        let still = w[1].v.iter().all(|v| *v == 0.0);
        if still && w[1].q == w[0].q {
            run += 1;
            best = best.max(run);
        } else {
            run = 0;
        }
    }
    best
}

/// A fault on the servo thread while walking (`fault`, injected by the test-only hook) trips the
/// rate guard: the stream holds its last good setpoint (not the stand: no jump there in one
/// tick), the walk stops, the node logs ERROR with the reason, `/walk true` is refused while it
/// holds, and once the walker stands the stream returns to the stand at a quarter of the velocity
/// limits; then `/walk true` walks again. No setpoint ever moves faster than its joint can.
fn fault_holds_then_returns(fault: &str, reason: &str) {
    let dir = TempDir::new("fault");
    let (node, domain) = start_node_with(&dir, "", &[("RE_GAIT_FAULT_INJECTION", fault)]);
    let script = json!([
        {"record": 1.0},
        {"optimize_gait": {"iterations": 5, "seed": 3, "apply": true}, "timeout": 60},
        {"record": 1.3},
        {"walk": true, "timeout": 5},
        {"record": 6.0},
        {"walk": true, "timeout": 5},
        {"record": 0.8},
    ]);
    let s = session(domain, &script, &node, &dir, Duration::from_secs(95));
    let r = s.response(1);
    assert_eq!(r["success"], true, "{r}");
    let r = s.response(3);
    assert_eq!(r["success"], false, "/walk true while holding: {r}");
    assert!(
        r["message"]
            .as_str()
            .is_some_and(|m| m.contains("holds after a fault")),
        "{r}"
    );
    within_velocity_limits(&s.samples).expect("a setpoint jumped");
    let after = s.during(|i| (2..=4).contains(&i));
    let hold = longest_hold(&after);
    assert!(hold >= 30, "the stream held one pose for only {hold} ticks");
    let stand = s.samples[0].q.clone();
    let back = s.during(|i| i == 4);
    let tail = &back[back.len().saturating_sub(20)..];
    all_at(tail, &stand, 1e-6).expect("back at the stand");
    // Held is not the stand: the guard kept the pose the walk had reached.
    let held = after
        .windows(2)
        .find(|w| w[0].q == w[1].q && distance(&w[0].q, &stand) > 1e-3);
    assert!(
        held.is_some(),
        "the stream never held a pose away from the stand"
    );
    let r = s.response(5);
    assert_eq!(r["success"], true, "/walk true after the return: {r}");
    let log = node.stderr();
    assert!(
        log.contains("[ERROR]") && log.contains(reason),
        "no ERROR naming '{reason}':\n{log}"
    );
    assert!(!log.contains("panicked"), "{log}");
}

#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn a_jump_trips_the_rate_guard_which_holds_then_returns_to_the_stand() {
    let _one = serial();
    with_timeout(Duration::from_secs(100), || {
        fault_holds_then_returns("jump@1.0", "would move");
    });
}

#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn an_ik_failure_holds_the_last_setpoint_never_jumping_to_the_stand() {
    let _one = serial();
    with_timeout(Duration::from_secs(100), || {
        fault_holds_then_returns("ik@1.0", "no setpoint");
    });
}

/// A panic on the servo thread (injected) is caught: the node logs ERROR and exits non-zero
/// (within about a second: the session ends 1.6 s after the walk began, the panic comes at 0.5 s,
/// and by then the node has gone), so that launch's respawn or systemd restarts it.
#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn a_servo_panic_is_reported_and_the_node_exits_non_zero() {
    let _one = serial();
    with_timeout(Duration::from_secs(100), || {
        let dir = TempDir::new("panic");
        let (mut node, domain) =
            start_node_with(&dir, "", &[("RE_GAIT_FAULT_INJECTION", "panic@0.5")]);
        let script = json!([
            {"record": 1.0},
            {"optimize_gait": {"iterations": 5, "seed": 3, "apply": true}, "timeout": 60},
            {"record": 1.6},
        ]);
        let s = session(domain, &script, &node, &dir, Duration::from_secs(95));
        assert_eq!(s.response(1)["success"], true);
        let code = node
            .wait(Duration::from_millis(10))
            .unwrap_or_else(|| panic!("still running 1.1 s after the panic: {}", node.stderr()));
        assert!(
            code.is_some_and(|c| c != 0),
            "exit {code:?}: {}",
            node.stderr()
        );
        let log = node.stderr();
        assert!(
            log.contains("[ERROR]") && log.contains("servo thread panicked"),
            "{log}"
        );
    });
}

/// SIGTERM while walking is a controlled stop: the walk finishes through its closing step into
/// the stand, the stand is streamed, the bag is closed (rosbags reads it, its last trajectory
/// message at the stand), and the node exits 0 within `node.shutdown_timeout_s`.
#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn sigterm_while_walking_stops_at_the_stand_and_closes_the_bag() {
    let _one = serial();
    with_timeout(Duration::from_secs(100), || {
        let dir = TempDir::new("sigterm");
        let bag = dir.join("bag");
        let rec = format!("      record_dir: {}\n", bag.display());
        let (mut node, domain) = start_node_with(&dir, &rec, &[]);
        let script = json!([
            {"record": 1.0},
            {"optimize_gait": {"iterations": 5, "seed": 3, "apply": true}, "timeout": 60},
            {"record": 2.0},
            {"signal": libc::SIGTERM},
            {"record": 4.0},
        ]);
        let s = session(domain, &script, &node, &dir, Duration::from_secs(95));
        assert_eq!(s.response(1)["success"], true);
        let code = node.wait_exit(Duration::from_secs(1));
        assert_eq!(code, Some(0), "{}", node.stderr());
        let walking = s.during(|i| i == 2);
        assert!(
            walking.iter().any(|x| x.gait_time.is_some_and(|g| g > 1.0)),
            "not walking when the signal came"
        );
        let stand = s.samples[0].q.clone();
        let after = s.during(|i| i >= 3);
        let last = after.last().expect("setpoints after the signal");
        assert!(
            distance(&last.q, &stand) <= 1e-6,
            "the stream ended {:e} rad from the stand",
            distance(&last.q, &stand)
        );
        assert!(
            after.len() > 30,
            "only {} setpoints after the signal: no closing step",
            after.len()
        );
        within_velocity_limits(&s.samples).expect("a setpoint jumped");
        if let Err(e) = no_jump(&s.samples) {
            panic!("jumps in the stream:\n{e}");
        }
        let out = peer_json("bag_read.py", &[bag.to_str().expect("path")]);
        let traj = &out["topics"]["/joint_trajectory"];
        let count = traj["count"].as_u64().unwrap_or(0);
        assert!(count > 100, "{count} trajectory messages in the bag");
        assert_eq!(
            traj["decoded"].as_u64(),
            Some(count),
            "undecodable messages"
        );
        // Everything the subscriber received while walking and stopping is in the bag too.
        assert!(
            count >= s.during(|i| i >= 2).len() as u64,
            "the bag has {count} trajectory messages, the subscriber received more"
        );
        assert!(
            node.stderr().contains("shutdown: standing"),
            "{}",
            node.stderr()
        );
    });
}

/// The operator's stop wins: `/walk false` while an `/optimize_gait` with `apply` runs makes the
/// apply set the gait but stay standing, and the answer says so; `/walk true` then walks with it.
#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn walk_false_during_an_apply_keeps_the_robot_standing() {
    let _one = serial();
    with_timeout(Duration::from_secs(100), || {
        let dir = TempDir::new("stopwins");
        let (node, domain) = start_node(&dir);
        let script = json!([
            {"record": 1.0},
            {"optimize_gait": {"iterations": 40, "seed": 3, "apply": true}, "timeout": 60,
             "wait": false},
            {"record": 0.3},
            {"walk": false, "timeout": 5},
            {"await": 1},
            {"record": 2.0},
            {"walk": true, "timeout": 5},
            {"record": 2.0},
        ]);
        let s = session(domain, &script, &node, &dir, Duration::from_secs(95));
        let r = s.response(1);
        assert_eq!(r["success"], true, "{r}");
        assert!(
            r["message"]
                .as_str()
                .is_some_and(|m| m.contains("applied, but standing")),
            "{r}"
        );
        assert_eq!(s.response(3)["success"], true);
        let stand = s.samples[0].q.clone();
        all_at(&s.during(|i| i <= 5), &stand, 1e-12).expect("standing after the apply");
        assert_eq!(s.response(6)["success"], true, "the applied gait walks");
        let moved = s
            .during(|i| i == 7)
            .iter()
            .map(|x| distance(&x.q, &stand))
            .fold(0.0, f64::max);
        assert!(moved > 1e-3, "the joints never left the stand: {moved}");
    });
}

/// Gait A walking, gait B applied mid-walk: the switch goes through a stop and a fresh start, with
/// no jump anywhere.
#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn a_second_gait_applied_mid_walk_switches_without_a_jump() {
    let _one = serial();
    with_timeout(Duration::from_secs(100), || {
        let dir = TempDir::new("switch");
        let (node, domain) = start_node(&dir);
        let script = json!([
            {"record": 1.0},
            {"optimize_gait": {"iterations": 5, "seed": 3, "apply": true}, "timeout": 60},
            {"record": 2.0},
            {"optimize_gait": {"iterations": 5, "seed": 7, "apply": true}, "timeout": 60},
            {"record": 8.0},
        ]);
        let s = session(domain, &script, &node, &dir, Duration::from_secs(95));
        assert_eq!(s.response(1)["success"], true);
        assert_eq!(s.response(3)["success"], true);
        // Walking at the end, with the second gait: gait_time restarted after the switch.
        let end = s.during(|i| i == 4);
        let times: Vec<f64> = end.iter().filter_map(|x| x.gait_time).collect();
        assert!(
            times.windows(2).any(|w| w[1] < w[0]) || times.first() < Some(&1.0),
            "no fresh start after the switch"
        );
        assert!(times.last() > Some(&1.0), "not walking at the end");
        within_velocity_limits(&s.samples).expect("a setpoint jumped");
        if let Err(e) = no_jump(&s.samples) {
            panic!("jumps in the stream:\n{e}");
        }
    });
}

/// Overload (each tick injected 1.5 periods longer, so every wake-up is late) does not leave
/// commands unread: `/walk false` is answered and carried out.
#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn under_overload_walk_false_is_still_carried_out() {
    let _one = serial();
    with_timeout(Duration::from_secs(100), || {
        let dir = TempDir::new("overload");
        let (node, domain) = start_node_with(&dir, "", &[("RE_GAIT_FAULT_INJECTION", "stall@1.0")]);
        let script = json!([
            {"record": 1.0},
            {"optimize_gait": {"iterations": 5, "seed": 3, "apply": true}, "timeout": 60},
            {"record": 2.0},
            {"walk": false, "timeout": 5},
            {"record": 8.0},
        ]);
        let s = session(domain, &script, &node, &dir, Duration::from_secs(95));
        let r = s.response(3);
        assert_eq!(r["success"], true, "/walk false under overload: {r}");
        let stand = s.samples[0].q.clone();
        let end = s.during(|i| i == 4);
        let last = end.last().expect("setpoints");
        assert!(distance(&last.q, &stand) <= 1e-6, "not standing at the end");
    });
}

/// A command reached after its asker stopped waiting is dropped, not carried out late: one tick
/// frozen for 2 s (injected) holds up a `/walk false`; its caller is told it was not carried out,
/// and the walk goes on; the node reports the dropped command.
#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn a_command_past_its_deadline_is_dropped_not_run_late() {
    let _one = serial();
    with_timeout(Duration::from_secs(100), || {
        let dir = TempDir::new("expired");
        let (node, domain) =
            start_node_with(&dir, "", &[("RE_GAIT_FAULT_INJECTION", "freeze@1.0")]);
        let script = json!([
            {"record": 1.0},
            {"optimize_gait": {"iterations": 5, "seed": 3, "apply": true}, "timeout": 60},
            {"record": 1.2},
            {"walk": false, "timeout": 5},
            {"record": 4.0},
        ]);
        let s = session(domain, &script, &node, &dir, Duration::from_secs(95));
        let r = s.response(3);
        assert_eq!(r["success"], false, "{r}");
        assert!(
            r["message"]
                .as_str()
                .is_some_and(|m| m.contains("not carried out")),
            "{r}"
        );
        let end = s.during(|i| i == 4);
        let times: Vec<f64> = end.iter().filter_map(|x| x.gait_time).collect();
        assert!(
            times.last() > Some(&5.0),
            "the walk did not go on: gait_time {:?}",
            times.last()
        );
        assert!(
            node.stderr().contains("servo commands dropped"),
            "{}",
            node.stderr()
        );
    });
}

/// A truncated request is logged and dropped, and the valid requests behind it are answered
/// promptly: a short `/optimize_gait` and a short `/walk`, each followed by a `/walk`.
#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn a_truncated_request_is_dropped_and_the_next_one_answered() {
    let _one = serial();
    with_timeout(Duration::from_secs(60), || {
        let dir = TempDir::new("truncated");
        let (node, domain) = start_node(&dir);
        let script = json!([
            {"record": 0.5},
            {"truncated": "optimize_gait"},
            {"walk": false, "timeout": 5},
            {"truncated": "walk"},
            {"walk": true, "timeout": 5},
            {"record": 0.5},
        ]);
        let s = session(domain, &script, &node, &dir, Duration::from_secs(55));
        for (i, answer) in [(2, "standing"), (4, NO_GAIT)] {
            let step = &s.report["steps"][i];
            assert_eq!(step["response"]["message"], answer, "{step}");
            let latency = step["latency_s"].as_f64().expect("latency");
            assert!(latency < 1.0, "answered after {latency} s: {step}");
        }
        let log = node.stderr();
        for service in ["/optimize_gait", "/walk"] {
            assert!(
                log.contains(&format!("{service}: a malformed request dropped")),
                "{service}: {log}"
            );
        }
    });
}
