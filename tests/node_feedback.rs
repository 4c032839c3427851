//! The node with feedback from a robot (issue 12), against small peers of our own in
//! `tests/peers/` (Cyclone DDS from PyPI, on loopback): `use_sim_time`, the lock-step with a
//! simulator's `/clock`.
//!
//! Run with the peers' venv: `RE_GAIT_PYTHON=... cargo test --test node_feedback --
//! --include-ignored`.

mod common;

use common::{
    NO_GAIT, NODE_DOMAINS, Proc, TempDir, free_domain, node_command, peer, serial, with_timeout,
};
use serde_json::{Value, json};
use std::fs;
use std::time::Duration;

/// The servo rate of the nodes here, Hz, and its period, ns.
const RATE: f64 = 100.0;
const PERIOD_NS: i64 = 10_000_000;

/// A node at [`RATE`] on simulated time (`-p use_sim_time:=true`, as ROS 2 launch passes it),
/// with the Cyclone service mapping.
fn sim_node(dir: &TempDir) -> (Proc, u16) {
    let params = dir.file(
        "params.yaml",
        &common::node_params(&format!(
            "      servo_rate_hz: {RATE}\n      service_mapping: cyclone\n"
        )),
    );
    let domain = free_domain(NODE_DOMAINS);
    let mut cmd = node_command(domain, &params);
    cmd.args(["--ros-args", "-p", "use_sim_time:=true"]);
    (Proc::spawn(cmd, dir, "node"), domain)
}

/// One trajectory as `clock_drive.py` recorded it.
struct Traj {
    step: i64,
    stamp: i64,
    q: Vec<f64>,
}

/// Run `clock_drive.py` with `script`; its report and the trajectories it saw.
fn drive(domain: u16, script: &Value, node: &Proc, dir: &TempDir) -> (Value, Vec<Traj>) {
    let script_path = dir.file("script.json", &script.to_string());
    let stream = dir.join("stream.jsonl");
    let mut cmd = peer("clock_drive.py");
    cmd.arg("--domain")
        .arg(domain.to_string())
        .arg("--period-ns")
        .arg(PERIOD_NS.to_string())
        .arg("--script")
        .arg(&script_path)
        .arg("--stream")
        .arg(&stream);
    let report = Proc::spawn(cmd, dir, "clock").json(Duration::from_secs(150), Some(node));
    let text = fs::read_to_string(&stream).expect("stream file");
    let trajs = text
        .lines()
        .map(|l| {
            let v: Value = serde_json::from_str(l).expect("stream line");
            Traj {
                step: v["step"].as_i64().expect("step"),
                stamp: v["stamp"].as_i64().expect("stamp"),
                q: v["q"]
                    .as_array()
                    .expect("q")
                    .iter()
                    .map(|x| x.as_f64().expect("number"))
                    .collect(),
            }
        })
        .collect();
    (report, trajs)
}

/// The `/diagnostics` statuses received during step `i`.
fn diags(report: &Value, i: i64) -> Vec<&Value> {
    report["diagnostics"]
        .as_array()
        .expect("diagnostics")
        .iter()
        .filter(|d| d["step"] == i)
        .collect()
}

/// Every reading of a clock step was answered by exactly one trajectory with its stamp.
fn lock_stepped(step: &Value) {
    assert!(step["sent"].as_u64() > Some(0), "{step}");
    assert_eq!(
        step["answered"], step["sent"],
        "unanswered readings: {step}"
    );
    assert_eq!(
        step["received"], step["sent"],
        "one trajectory per reading: {step}"
    );
    assert_eq!(
        step["stray"],
        json!([]),
        "stamps that are no reading: {step}"
    );
    assert_eq!(step["duplicates"], 0, "{step}");
}

fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn on_sim_time_the_node_streams_one_trajectory_per_clock_stamped_with_it() {
    let _one = serial();
    with_timeout(Duration::from_secs(120), || {
        let dir = TempDir::new("simtime");
        let (node, domain) = sim_node(&dir);
        let script = json!([
            {"quiet": 2.5},
            {"walk": true, "timeout": 5},
            {"clock": 100, "speed": 0.5},
            {"clock": 300, "speed": 0},
            {"quiet": 2.5},
        ]);
        let (r, trajs) = drive(domain, &script, &node, &dir);
        let steps = &r["steps"];
        // No clock: nothing streamed, the waiting said, and /walk still answered at once (the
        // servo thread serves commands while it waits for the clock).
        assert!(
            trajs.iter().all(|t| t.step != 0),
            "streamed without a clock"
        );
        let waiting = diags(&r, 0);
        assert!(!waiting.is_empty(), "no /diagnostics without a clock: {r}");
        for d in &waiting {
            assert_eq!(d["level"], 1, "{d}");
            let m = d["message"].as_str().expect("message");
            assert!(m.contains("waiting for the first /clock"), "{m}");
            assert_eq!(d["values"]["time_source"], "sim (/clock)", "{d}");
        }
        let walk = &steps[1];
        assert_eq!(walk["answered"], true, "{walk}");
        assert_eq!(walk["response"]["message"], NO_GAIT, "{walk}");
        assert!(walk["wall_s"].as_f64() < Some(1.0), "{walk}");

        // Slower than real time (half speed), then as fast as the node answers: one trajectory
        // per reading, stamped with it, whatever the speed.
        let (slow, fast) = (&steps[2], &steps[3]);
        lock_stepped(slow);
        lock_stepped(fast);
        assert_eq!(slow["first_ns"], 0);
        assert_eq!(fast["first_ns"], 100 * PERIOD_NS);
        assert!(slow["wall_s"].as_f64() >= Some(1.9), "{slow}");
        // 3 s of simulated time in less wall time: faster than real time.
        assert!(fast["wall_s"].as_f64() < Some(3.0), "{fast}");
        let stamps: Vec<i64> = trajs.iter().map(|t| t.stamp).collect();
        let want: Vec<i64> = (0..400).map(|k| k * PERIOD_NS).collect();
        assert_eq!(stamps, want, "the stamps are the readings, in order");
        // The diagnostics of the run are stamped on simulated time and do not warn of the
        // rate, whatever the speed.
        for d in diags(&r, 2).into_iter().chain(diags(&r, 3)) {
            assert!(d["stamp"].as_i64() <= Some(400 * PERIOD_NS), "{d}");
            let m = d["message"].as_str().expect("message");
            assert!(!m.contains(" Hz of "), "{m}");
        }
        // The clock stops: the node says so.
        let stopped = diags(&r, 4);
        assert!(
            stopped.iter().any(|d| d["level"] == 1
                && d["message"]
                    .as_str()
                    .is_some_and(|m| m.contains("no /clock for"))),
            "{stopped:?}"
        );
        assert!(!node.stderr().contains("panicked"), "{}", node.stderr());
    });
}

#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn a_clock_going_back_restarts_the_stream_at_the_stand() {
    let _one = serial();
    with_timeout(Duration::from_secs(160), || {
        let dir = TempDir::new("simreset");
        let (node, domain) = sim_node(&dir);
        let script = json!([
            {"clock": 20, "speed": 0},
            {"optimize_gait": {"iterations": 20, "seed": 3, "apply": true}, "timeout": 90},
            {"clock": 300, "speed": 0},
            {"clock": 150, "speed": 0, "from_ns": 0},
            {"quiet": 1.5},
        ]);
        let (r, trajs) = drive(domain, &script, &node, &dir);
        let steps = &r["steps"];
        assert_eq!(steps[1]["response"]["success"], true, "{}", steps[1]);
        for i in [0, 2, 3] {
            lock_stepped(&steps[i]);
        }
        let stand = trajs.first().expect("a trajectory").q.clone();
        let walked = trajs
            .iter()
            .filter(|t| t.step == 2)
            .map(|t| distance(&t.q, &stand))
            .fold(0.0, f64::max);
        assert!(walked > 1e-3, "it never walked: {walked}");
        // Back at 0: the stream starts over at the stand, stamped with the new readings, and
        // stays there.
        let after: Vec<&Traj> = trajs.iter().filter(|t| t.step == 3).collect();
        assert_eq!(after.first().map(|t| t.stamp), Some(0));
        for t in &after {
            assert!(
                distance(&t.q, &stand) < 1e-9,
                "at {} ns the stream is {} rad from the stand",
                t.stamp,
                distance(&t.q, &stand)
            );
        }
        let said = diags(&r, 3).into_iter().chain(diags(&r, 4)).any(|d| {
            d["level"] == 1
                && d["message"]
                    .as_str()
                    .is_some_and(|m| m.contains("the clock went back from 3.190 s"))
        });
        assert!(said, "{}", r["diagnostics"]);
        let last = r["diagnostics"]
            .as_array()
            .and_then(|d| d.last())
            .expect("diagnostics");
        assert_eq!(last["values"]["state"], "standing", "{last}");
        assert_eq!(last["values"]["clock_resets"], "1", "{last}");
        assert!(!node.stderr().contains("panicked"), "{}", node.stderr());
    });
}

/// A node at [`RATE`] on the system clock, reading the IMU on `/imu` (the default).
fn imu_node(dir: &TempDir, fall: &str) -> (Proc, u16) {
    let params = dir.file(
        "params.yaml",
        &common::node_params(&format!(
            "      servo_rate_hz: {RATE}\n      service_mapping: cyclone\n{fall}"
        )),
    );
    let domain = free_domain(NODE_DOMAINS);
    (
        Proc::spawn(node_command(domain, &params), dir, "node"),
        domain,
    )
}

/// Run `imu_session.py` with `script`; its report.
fn imu_session(domain: u16, script: &Value, node: &Proc, dir: &TempDir) -> Value {
    let script_path = dir.file("script.json", &script.to_string());
    let mut cmd = peer("imu_session.py");
    cmd.arg("--domain")
        .arg(domain.to_string())
        .arg("--urdf")
        .arg(common::checked_in_urdf("robo_erectus.urdf"))
        .arg("--script")
        .arg(&script_path);
    Proc::spawn(cmd, dir, "imu").json(Duration::from_secs(150), Some(node))
}

/// Point 0's positions of the trajectories that arrived during step `i`.
fn poses(report: &Value, i: i64) -> Vec<Vec<f64>> {
    report["trajectories"]
        .as_array()
        .expect("trajectories")
        .iter()
        .filter(|t| t["step"] == i)
        .map(|t| {
            t["q"]
                .as_array()
                .expect("q")
                .iter()
                .map(|x| x.as_f64().expect("number"))
                .collect()
        })
        .collect()
}

#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn a_fall_stops_the_walk_crouches_and_walking_waits_for_a_reset_upright() {
    let _one = serial();
    with_timeout(Duration::from_secs(160), || {
        let dir = TempDir::new("fall");
        let (node, domain) = imu_node(&dir, "");
        let script = json!([
            {"record": 1.0},
            {"optimize_gait": {"iterations": 20, "seed": 3, "apply": true}, "timeout": 90},
            {"record": 2.0},
            {"imu": {"tilt_rad": 0.8, "over_s": 0.3, "mark_above": 0.5}},
            {"record": 2.0},
            {"walk": true},
            {"reset": true},
            {"imu": {"tilt_rad": 0.02, "over_s": 0.5}},
            {"record": 0.8},
            {"reset": true},
            {"record": 1.5},
            {"walk": true},
            {"record": 2.0},
        ]);
        let r = imu_session(domain, &script, &node, &dir);
        let steps = &r["steps"];
        let answer = |i: usize| &steps[i]["response"];
        assert_eq!(answer(1)["success"], true, "{}", steps[1]);
        let stand = poses(&r, 0).first().expect("standing").clone();
        let walking = poses(&r, 2);
        assert!(
            walking.iter().any(|q| distance(q, &stand) > 1e-3),
            "it never walked"
        );
        // Detected within 200 ms of the first reading past node.fall.tilt_rad (0.5 rad): the
        // ERROR is reported at once.
        let tilted_at = steps[3]["crossed"].as_f64().expect("crossed");
        let error = r["diagnostics"]
            .as_array()
            .expect("diagnostics")
            .iter()
            .find(|d| {
                d["level"] == 2
                    && d["message"]
                        .as_str()
                        .is_some_and(|m| m.contains("the robot fell (torso tilt 0.5"))
            })
            .unwrap_or_else(|| panic!("no ERROR for the fall: {}", r["diagnostics"]));
        let after = error["arrival"].as_f64().expect("arrival") - tilted_at;
        eprintln!(
            "fall reported {:.0} ms after the first reading past the threshold",
            after * 1e3
        );
        assert!((0.0..0.2).contains(&after), "reported after {after} s");
        assert_eq!(error["values"]["fallen"], "true", "{error}");
        // The safe pose: the stream comes to rest at the crouch, lower than the stand (the
        // knees bend more), never faster than the velocity limits allow.
        let down = poses(&r, 4);
        let last = down.last().expect("streamed while down");
        let tail = &down[down.len() - 20..];
        assert!(tail.iter().all(|q| distance(q, last) < 1e-12), "not still");
        assert!(distance(last, &stand) > 0.05, "the crouch is the stand");
        let share = r["max_rate_share"].as_f64().expect("max_rate_share");
        assert!(share <= 1.0 + 1e-6, "a move at {share} of a velocity limit");
        // Refused while down, and a reset refused until upright.
        let walk = answer(5);
        assert_eq!(walk["success"], false, "{walk}");
        assert!(
            walk["message"]
                .as_str()
                .is_some_and(|m| m.contains("has fallen") && m.contains("/reset")),
            "{walk}"
        );
        let early = answer(6);
        assert_eq!(early["success"], false, "{early}");
        assert!(
            early["message"]
                .as_str()
                .is_some_and(|m| m.contains("not upright")),
            "{early}"
        );
        let reset = answer(9);
        assert_eq!(reset["success"], true, "{reset}");
        // Back at the stand, then walking again.
        let back = poses(&r, 10);
        assert!(
            distance(back.last().expect("after the reset"), &stand) < 1e-9,
            "not back at the stand"
        );
        let walk = answer(11);
        assert_eq!(walk["success"], true, "{walk}");
        assert!(
            poses(&r, 12).iter().any(|q| distance(q, &stand) > 1e-3),
            "it did not walk again"
        );
        assert!(!node.stderr().contains("panicked"), "{}", node.stderr());
    });
}

#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn limp_stops_the_stream_on_a_fall() {
    let _one = serial();
    with_timeout(Duration::from_secs(60), || {
        let dir = TempDir::new("limp");
        let (node, domain) = imu_node(&dir, "      fall:\n        response: limp\n");
        let script = json!([
            {"record": 1.0},
            {"imu": {"tilt_rad": 0.8, "over_s": 0.3, "mark_above": 0.5}},
            {"record": 1.5},
            {"imu": {"tilt_rad": 0.0, "over_s": 0.3}},
            {"record": 0.6},
            {"reset": true},
            {"record": 1.0},
        ]);
        let r = imu_session(domain, &script, &node, &dir);
        let trajs = r["trajectories"].as_array().expect("trajectories");
        let tilted_at = r["steps"][1]["crossed"].as_f64().expect("crossed");
        // Nothing arrives once the fall is seen (one tick and the messages in flight aside).
        let late: Vec<&Value> = trajs
            .iter()
            .filter(|t| t["arrival"].as_f64().is_some_and(|a| a > tilted_at + 0.2))
            .filter(|t| t["step"] == 2)
            .collect();
        assert!(late.is_empty(), "{} trajectories while limp", late.len());
        assert_eq!(
            r["steps"][5]["response"]["success"], true,
            "{}",
            r["steps"][5]
        );
        assert!(!poses(&r, 6).is_empty(), "the stream did not resume");
    });
}

/// The `/diagnostics` statuses received during steps `from..=to` of an `imu_session.py` run.
fn diags_during(report: &Value, from: i64, to: i64) -> Vec<&Value> {
    report["diagnostics"]
        .as_array()
        .expect("diagnostics")
        .iter()
        .filter(|d| d["step"].as_i64().is_some_and(|s| (from..=to).contains(&s)))
        .collect()
}

#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn imu_faults_fall_back_to_open_loop_with_a_warning_and_no_jump() {
    let _one = serial();
    with_timeout(Duration::from_secs(160), || {
        let dir = TempDir::new("imufaults");
        let (node, domain) = imu_node(&dir, "");
        let script = json!([
            {"optimize_gait": {"iterations": 20, "seed": 3, "apply": true}, "timeout": 90},
            {"record": 1.5},
            // 2: a spike of 0.8 rad for 0.3 s, stepped in one reading (80 rad/s) and out: a
            // jump, not a fall.
            {"imu": {"tilt_rad": 0.8}},
            {"record": 0.3},
            {"imu": {"tilt_rad": 0.0}},
            {"record": 2.5},
            // 6: NaN.
            {"imu": {"nan": true}},
            {"record": 1.5},
            {"imu": {"tilt_rad": 0.0}},
            {"record": 2.5},
            // 10: silence.
            {"imu": {"stop": true}},
            {"record": 1.5},
            {"imu": {"tilt_rad": 0.0}},
            {"record": 2.5},
        ]);
        let r = imu_session(domain, &script, &node, &dir);
        assert_eq!(
            r["steps"][0]["response"]["success"], true,
            "{}",
            r["steps"][0]
        );
        let closed = |d: &&Value| d["values"]["loop"] == "closed";
        let before = diags_during(&r, 1, 1);
        assert!(
            !before.is_empty() && before.iter().all(closed),
            "{before:?}"
        );
        for (fault, said) in [
            (3, "the IMU's orientation jumped 0.800 rad"),
            (7, "the IMU reported NaN"),
            (11, "the IMU stopped"),
        ] {
            // From the fault to the end of the recovery (a status a second): `open loop: ...`
            // while it lasts, or, in the window it ended in, `the IMU's readings went wrong
            // (...) and are trusted again`.
            let during = diags_during(&r, fault, fault + 2);
            let warned = during.iter().any(|d| {
                d["level"] == 1 && d["message"].as_str().is_some_and(|m| m.contains(said))
            });
            assert!(warned, "step {fault}: no WARN `{said}`: {during:?}");
            // On /rosout (the node's log, which the terminal copies) too.
            assert!(
                node.stderr().contains(&format!("open loop: {said}")),
                "not logged: {said}"
            );
            // Trusted readings close the loop again.
            let after = diags_during(&r, fault + 2, fault + 2);
            assert!(
                after.last().is_some_and(closed),
                "step {}: {after:?}",
                fault + 2
            );
        }
        // No fault was taken for a fall, the walk went on throughout, and the setpoints never
        // jumped: no ERROR, no guard trip, every move within the velocity limits.
        let all = diags_during(&r, 1, 13);
        assert!(all.iter().all(|d| d["level"] != 2), "an ERROR: {all:?}");
        assert!(
            all.iter().all(|d| d["values"]["state"] == "walking"
                && d["values"]["falls"] == "0"
                && d["values"]["guard_trips"] == "0"),
            "{all:?}"
        );
        let share = r["max_rate_share"].as_f64().expect("max_rate_share");
        assert!(share <= 1.0 + 1e-6, "a move at {share} of a velocity limit");
        let last = poses(&r, 13);
        assert!(
            last.windows(2).any(|w| distance(&w[0], &w[1]) > 1e-6),
            "not walking at the end"
        );
    });
}

/// The stabiliser, standing (both legs on the floor): the IMU reads the torso pitched
/// 0.04 rad (a step, within `node.imu_max_rate_rad_s`; its rates zero, so the gyro bias learnt
/// while standing stays zero), against the stand's level plan. Every leg's ankle and hip pitch
/// commands move by the gains times the error beyond the deadband (`node.stabiliser.pitch`: 1
/// and 0.3, `deadband_rad` 0.02: 0.02 and 0.006 rad), in the sense of their URDF axes (all +y
/// here: +1; `gait::stabilise`'s tests check with the kinematics that this turns the pelvis
/// back), never faster than `max_rate_rad_s` (1 rad/s: 0.01 rad a tick); the roll joints and
/// every other joint stay at the stand. A NaN opens the loop, and the commands return to the
/// stand at the same rate. With `node.stabiliser.enabled: false` nothing moves.
#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn the_stabiliser_turns_the_ankles_and_hips_against_the_torso_pitch() {
    let _one = serial();
    with_timeout(Duration::from_secs(120), || {
        let names = common::urdf_joint_names();
        let at = |n: &str| names.iter().position(|x| x == n).expect(n);
        let script = json!([
            {"imu": {"tilt_rad": 0.0}},
            {"record": 1.0},
            {"imu": {"tilt_rad": 0.04}},
            {"record": 2.0},
            {"imu": {"nan": true}},
            {"record": 1.0},
        ]);
        let per_tick = 1.0 / RATE;
        for enabled in [true, false] {
            let dir = TempDir::new(if enabled { "stab_on" } else { "stab_off" });
            let extra = if enabled {
                ""
            } else {
                "      stabiliser:\n        enabled: false\n"
            };
            let (node, domain) = imu_node(&dir, extra);
            let r = imu_session(domain, &script, &node, &dir);
            let stand = poses(&r, 1).last().cloned().expect("standing poses");
            let tilted = poses(&r, 3).last().cloned().expect("tilted poses");
            let back = poses(&r, 5).last().cloned().expect("poses after the NaN");
            for (j, n) in names.iter().enumerate() {
                let want = match (enabled, n.as_str()) {
                    (true, "left_ankle_pitch" | "right_ankle_pitch") => 1.0 * (0.04 - 0.02),
                    (true, "left_hip_pitch" | "right_hip_pitch") => 0.3 * (0.04 - 0.02),
                    _ => 0.0,
                };
                let moved = tilted[j] - stand[j];
                assert!(
                    (moved - want).abs() < 1e-6,
                    "enabled {enabled}: {n} moved {moved} rad, want {want}"
                );
                assert!(
                    (back[j] - stand[j]).abs() < 1e-9,
                    "enabled {enabled}: {n} not back at the stand after the NaN: {} against {}",
                    back[j],
                    stand[j]
                );
            }
            // Never faster than the rate limit, the ramp in and the return alike.
            let all: Vec<Vec<f64>> = (1..=5).flat_map(|i| poses(&r, i)).collect();
            let ankle = at("left_ankle_pitch");
            let fastest = all
                .windows(2)
                .map(|w| (w[1][ankle] - w[0][ankle]).abs())
                .fold(0.0, f64::max);
            assert!(
                fastest <= per_tick + 1e-9,
                "the left ankle moved {fastest} rad in a tick"
            );
            if enabled {
                assert!(fastest > 0.5 * per_tick, "no ramp seen: {fastest}");
            }
            let diag = diags_during(&r, 3, 3);
            let said = diag
                .last()
                .map(|d| d["values"]["stabiliser"].as_str().unwrap_or("").to_string())
                .expect("a status while tilted");
            if enabled {
                assert_eq!(said, "on", "{diag:?}");
                let c: f64 = diag.last().expect("status")["values"]["stabiliser_correction_rad"]
                    .as_str()
                    .and_then(|v| v.parse().ok())
                    .expect("stabiliser_correction_rad");
                assert!((c - 0.02).abs() < 1e-3, "{diag:?}");
            } else {
                assert!(said.starts_with("off"), "{diag:?}");
            }
            assert!(!node.stderr().contains("panicked"), "{}", node.stderr());
        }
    });
}

/// The touchdown timing (`node.touchdown`) at its extremes, with feet that lie: both feet
/// always loaded (every landing foot is down before its footfall: an early footfall each step,
/// the clock run ahead, the sole held up) and both never loaded (every footfall late: the clock
/// waits `max_delay_s` each step and the sole is lowered). Either way the walk goes on, the
/// stream never moves a joint faster than its URDF velocity limit nor out of its position
/// limits, the guard never trips, and once the robot stands the soles' offsets are gone.
#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn the_touchdown_timing_never_trips_the_guard_whatever_the_feet_say() {
    let _one = serial();
    with_timeout(Duration::from_secs(300), || {
        let robot = re_gait::model::Robot::from_urdf_str(
            &fs::read_to_string(common::checked_in_urdf("robo_erectus.urdf")).expect("urdf"),
        )
        .expect("the checked-in URDF");
        let limits: Vec<_> = robot.joints().iter().map(|j| j.limits).collect();
        for (force, early) in [(100.0, true), (0.0, false)] {
            let dir = TempDir::new(if early {
                "feet_loaded"
            } else {
                "feet_unloaded"
            });
            let (node, domain) = imu_node(&dir, "      touchdown:\n        enabled: true\n");
            let script = json!([
                {"imu": {"tilt_rad": 0.0}},
                {"feet": {"left_n": force, "right_n": force}},
                {"record": 0.5},
                {"optimize_gait": {"iterations": 20, "seed": 3, "apply": true}, "timeout": 90},
                // Diagnostics come once a second: the last one while walking is up to 1 s old.
                {"walk": true},
                {"record": 5.0},
                // The stop (the next double support, a closing step, the shift onto both feet)
                // took 2.4 to 3.1 s here, the late footfalls' waits included.
                {"walk": false},
                {"record": 5.0},
            ]);
            let r = imu_session(domain, &script, &node, &dir);
            let value = |d: &Value, k: &str| d["values"][k].as_str().unwrap_or("").to_string();
            let walking = diags_during(&r, 5, 5);
            let last = walking.last().expect("a status while walking");
            assert_eq!(value(last, "touchdown"), "on", "{last}");
            assert_eq!(value(last, "state"), "walking", "{last}");
            let (key, other) = if early {
                ("touchdowns_early", "touchdowns_late")
            } else {
                ("touchdowns_late", "touchdowns_early")
            };
            let n: u64 = value(last, key).parse().expect(key);
            assert!(n >= 3, "{n} {key} in 5 s of walking: {last}");
            assert_eq!(value(last, other), "0", "{last}");
            let lead: f64 = value(last, "touchdown_shift_s").parse().expect("lead");
            assert!(
                if early { lead > 0.0 } else { lead < 0.0 },
                "clock lead {lead} s: {last}"
            );
            let end = diags_during(&r, 7, 7);
            let end = end.last().expect("a status after the stop");
            assert_eq!(value(end, "state"), "standing", "{end}");
            assert_eq!(value(end, "guard_trips"), "0", "{end}");
            assert_eq!(value(end, "touchdown_unreachable"), "0", "{end}");
            assert_eq!(value(end, "touchdown_extension_m"), "0.0000", "{end}");
            let share = r["max_rate_share"].as_f64().expect("max_rate_share");
            assert!(share <= 1.0 + 1e-9, "a joint moved at {share} of its limit");
            for i in 0..=7 {
                for q in poses(&r, i) {
                    for (j, (x, l)) in q.iter().zip(&limits).enumerate() {
                        assert!(
                            (l.lower - 1e-9..=l.upper + 1e-9).contains(x),
                            "joint {j} at {x} outside [{}, {}]",
                            l.lower,
                            l.upper
                        );
                    }
                }
            }
            println!(
                "feet at {force} N: {n} {key}, clock lead {lead} s, fastest joint at {share:.3} \
                 of its limit"
            );
            assert!(!node.stderr().contains("panicked"), "{}", node.stderr());
        }
    });
}
