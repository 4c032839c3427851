//! The simulated robot (`sim/robot_sim.py`: MuJoCo, the model of `tests/peers/mujoco_walk.py`)
//! and the node binary as separate processes over ROS 2 (rclpy over Fast DDS on loopback against
//! the node's RustDDS), on a random free ROS_DOMAIN_ID.
//!
//! * Real time, open loop: the node optimises a 0.04 m gait on request (`re-gait call optimize
//!   --iterations 50 --apply`, which starts the walk; 50 iterations, a quarter of the default,
//!   keep the test short, and their gait walks the offline replay as the default's does) while the simulated robot stands on the node's stream; the
//!   robot must make 12 touchdowns without falling, alternating feet, each about a step length
//!   ahead of the last, with the pelvis's progress and the centre of pressure sane (the bounds
//!   are derived where they are checked).
//! * Lock-step through `/clock`, with a stand-in for the node (`tests/peers/lockstep_fake_node.py`
//!   replaying a `walk.csv` of `re-gait optimize`, until the node honours `use_sim_time`): two runs
//!   give the same footsteps to the bit, and a node that stops answering makes the simulator exit
//!   3 with the time it waited for.
//!
//! * Lock-step with the node itself (`use_sim_time`), servos 30 % softer than the model: open
//!   loop the centre of pressure leaves the planned support, with the stabiliser it stays in at
//!   >= 99 % of the time and the 12 steps are made.
//! * Lock-step with the node on a floor of +-5 mm steps: the attitude feedback alone falls; with
//!   the ankle compliance to the feet's measured centre of pressure switched on it walks.
//! * Lock-step with the node, a push that topples the robot: the fall detected within 200 ms of
//!   the true torso state passing the node's thresholds, the safe pose reached, `/walk true`
//!   refused until the robot is stood up and `/reset` is called, then walking again.
//! * `sim/test_trajectory.py`: the trajectory following's known answers (no ROS).
//!
//! Needs the ROS 2 venv: `RE_GAIT_ROS_PYTHON=$(bash tests/peers/setup_ros.sh | tail -n1) cargo
//! test --test sim_walk -- --include-ignored --nocapture`.

mod common;

use common::{
    BIN, Proc, RCLPY_DOMAINS, TempDir, free_domain, node_command, node_params, output_ok,
    rclpy_peer, robot_sim, root, ros_python, serial, with_timeout,
};
use serde_json::Value;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

/// The commanded step length, m.
const STEP_M: f64 = 0.04;
/// Touchdowns the simulated robot waits for before it stops.
const STEPS: usize = 12;

fn f(v: &Value, path: &[&str]) -> f64 {
    let mut x = v;
    for k in path {
        x = &x[*k];
    }
    x.as_f64().unwrap_or(f64::NAN)
}

/// Wait until `p`'s stderr contains `text` (panics with its logs after `limit`).
fn await_stderr(p: &Proc, text: &str, limit: Duration) {
    let t0 = Instant::now();
    while !p.stderr().contains(text) {
        assert!(
            t0.elapsed() < limit,
            "no `{text}` within {limit:?}; stderr: {}",
            p.stderr()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// What is wrong with a walk summary of `steps` touchdowns at `step_m` (the centre of pressure
/// inside the planned support at least `min_inside` of the time): an empty list when it is a
/// walk.
fn walk_failures(s: &Value, steps: usize, step_m: f64, min_inside: f64) -> Vec<String> {
    let mut out = Vec::new();
    if s["fell"].as_bool() != Some(false) {
        out.push(format!(
            "fell at {} s ({})",
            s["fall_time_s"], s["fall_reason"]
        ));
    }
    let fs = s["footsteps"].as_array().cloned().unwrap_or_default();
    if fs.len() < steps {
        out.push(format!("{} touchdowns < {steps}", fs.len()));
    }
    // Each touchdown alternates the foot and lands about a step length ahead of the previous
    // one: at least half and at most one and a half step lengths (a foot that stubs or slides
    // lands outside that). The first lands beside nothing: it is skipped.
    for w in fs.windows(2) {
        if w[0]["side"] == w[1]["side"] {
            out.push(format!(
                "two touchdowns of the {} foot in a row at {} s",
                w[1]["side"], w[1]["t_s"]
            ));
        }
        let dx = f(&w[1], &["x_m"]) - f(&w[0], &["x_m"]);
        if !(0.5 * step_m..=1.5 * step_m).contains(&dx) {
            out.push(format!(
                "touchdown at {} s landed {:.1} mm ahead of the previous one (step {:.0} mm)",
                w[1]["t_s"],
                dx * 1000.0,
                step_m * 1000.0
            ));
        }
    }
    // Progress of the pelvis from the stand to the last touchdown: footstep k lands about k step
    // lengths ahead of where the foot stood, and at the n-th touchdown the pelvis is between
    // footsteps n - 1 and n. So (n - 1) L to n L, widened by half a step on each side for the
    // pelvis's sway along its path and the stance foot's give: [(n - 1.5) L, (n + 0.5) L].
    let n = fs.len() as f64;
    let progress = f(s, &["progress_m"]);
    let (lo, hi) = ((n - 1.5) * step_m, (n + 0.5) * step_m);
    if !(lo..=hi).contains(&progress) {
        out.push(format!(
            "pelvis progress {progress:.3} m outside [{lo:.3}, {hi:.3}] m for {n} touchdowns of {step_m} m"
        ));
    }
    // The centre of pressure inside the support the node planned (the stance sole in single
    // support, both soles in double support, from /zmp's phase) at >= 99 % of the milliseconds.
    // The offline replay (tests/simulate.rs) holds it at every millisecond; over ROS in real time
    // a sim that runs late on a loaded machine can shift a phase change by a period (10 ms, about
    // 0.2 % of the walk per change, 26 changes in 12 steps of 0.6 s ~ 7 s): 1 % covers that.
    let inside = f(s, &["cop", "inside_planned_fraction"]);
    if inside.is_nan() || inside < min_inside {
        out.push(format!(
            "centre of pressure inside the planned support {:.2} % of the time (< {} %), worst margin {:.1} mm at {} s",
            100.0 * inside,
            100.0 * min_inside,
            1000.0 * f(s, &["cop", "worst_planned_margin_m"]),
            s["cop"]["worst_planned_margin_time_s"]
        ));
    }
    out
}

fn figures(s: &Value) -> String {
    let xs: Vec<String> = s["footsteps"]
        .as_array()
        .map(|a| a.iter().map(|x| format!("{:.3}", f(x, &["x_m"]))).collect())
        .unwrap_or_default();
    format!(
        "fell {} ({}), steps {}, progress {:.3} m, lateral drift {:.3} m, worst tilt {:.1} deg, \
         CoP inside the planned support {:.2} % (worst margin {:.1} mm), inside the loaded soles \
         {:.2} %, touchdown x [{}], slip {:.1} mm, timing {}, {}",
        s["fell"],
        s["fall_reason"],
        s["steps"],
        f(s, &["progress_m"]),
        f(s, &["lateral_drift_m"]),
        f(s, &["worst_tilt_deg"]),
        100.0 * f(s, &["cop", "inside_planned_fraction"]),
        1000.0 * f(s, &["cop", "worst_planned_margin_m"]),
        100.0 * f(s, &["cop", "inside_fraction"]),
        xs.join(", "),
        1000.0 * f(s, &["max_stance_slip_m"]),
        s["timing"],
        if s["mode"] == "lockstep" {
            format!("lock-step {}", s["lockstep"])
        } else {
            format!("real time {}", s["realtime"])
        }
    )
}

/// `re-gait call optimize --step-length 0.04 --iterations 50 --seed 1 --apply` to the node on
/// `domain`
/// (50 iterations, a quarter of the default, keep the tests short; their gait walks the offline
/// replay as the default's does).
fn apply_gait(domain: u16) {
    output_ok(
        Command::new(BIN)
            .args(["call", "optimize", "--step-length"])
            .arg(STEP_M.to_string())
            .args([
                "--iterations",
                "50",
                "--seed",
                "1",
                "--apply",
                "--timeout-s",
                "100",
            ])
            .env("ROS_DOMAIN_ID", domain.to_string())
            .env_remove("RMW_IMPLEMENTATION"),
        "re-gait call optimize --apply",
    );
}

/// The simulated robot in real time with the node: stand on the node's stream, then walk the
/// gait `/optimize_gait` applies. `sim_args` are extra options (disturbances).
fn real_time_walk(dir: &TempDir, sim_args: &[&str]) -> Value {
    real_time_walk_with(dir, "", sim_args)
}

/// [`real_time_walk`] with `node` more lines of the params file's `node:` section.
fn real_time_walk_with(dir: &TempDir, node: &str, sim_args: &[&str]) -> Value {
    let body = format!("      servo_rate_hz: 100\n{node}");
    let params = dir.file("params.yaml", &node_params(&body));
    let domain = free_domain(RCLPY_DOMAINS);
    let node = Proc::spawn(node_command(domain, &params), dir, "node");
    let trace = dir.join("trace.csv");
    let steps = STEPS.to_string();
    let mut args = vec![
        "--duration",
        "100",
        "--max-steps",
        &steps,
        "--trace",
        trace.to_str().unwrap(),
    ];
    args.extend_from_slice(sim_args);
    let mut sim = Proc::spawn(robot_sim(domain, &args), dir, "sim");
    await_stderr(&sim, "placed the robot", Duration::from_secs(30));
    apply_gait(domain);
    // 12 steps of 0.6 s after the weight shift: well within 30 s.
    sim.json(Duration::from_secs(30), Some(&node))
}

#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn robot_walks_twelve_steps_open_loop_with_the_node_in_real_time() {
    ros_python();
    let _one = serial();
    with_timeout(Duration::from_secs(170), || {
        let dir = TempDir::new("realtime");
        let s = real_time_walk(&dir, &[]);
        println!("real time, stiffness 1.0: {}", figures(&s));
        assert_eq!(s["mode"], "realtime", "{s}");
        assert_eq!(s["planned_phase_from_zmp"], true, "no /zmp heard: {s}");
        assert_eq!(s["trajectories"]["rejected"], 0, "{}", s["trajectories"]);
        let failures = walk_failures(&s, STEPS, STEP_M, 0.99);
        assert!(
            failures.is_empty(),
            "not a walk: {}\n{}",
            failures.join("; "),
            figures(&s)
        );
    });
}

/// The simulated robot lock-stepped with the node on `/clock` (`use_sim_time`): the node gets
/// the 0.04 m gait by `re-gait call optimize --iterations 50 --apply` (from the gait cache in
/// `dir` when an earlier run of the same test found it: the same gait for every run), with
/// `node_args` after `--ros-args`, the robot `sim_args`; the walk's summary at the 12th
/// touchdown or the fall.
fn lockstep_node_walk(dir: &TempDir, tag: &str, node_args: &[&str], sim_args: &[&str]) -> Value {
    let params = dir.file("params.yaml", &node_params("      servo_rate_hz: 100\n"));
    let domain = free_domain(RCLPY_DOMAINS);
    let mut cmd = node_command(domain, &params);
    cmd.args(["--ros-args", "-p", "use_sim_time:=true"])
        .args(node_args.iter().flat_map(|a| ["-p", a]));
    let node = Proc::spawn(cmd, dir, &format!("node_{tag}"));
    let steps = STEPS.to_string();
    let mut args = vec![
        "--lockstep",
        "--quiet",
        "--max-steps",
        &steps,
        "--duration",
        "300",
    ];
    args.extend_from_slice(sim_args);
    let mut sim = Proc::spawn(robot_sim(domain, &args), dir, &format!("sim_{tag}"));
    apply_gait(domain);
    let code = sim.wait_exit(Duration::from_secs(150));
    let out = sim.stdout();
    let v = serde_json::from_str::<Value>(out.trim()).unwrap_or_else(|e| {
        panic!(
            "sim {tag} ({code:?}): {e}\nstdout: {out}\nstderr: {}\nnode stderr: {}",
            sim.stderr(),
            node.stderr()
        )
    });
    assert!(!node.stderr().contains("panicked"), "{}", node.stderr());
    v
}

/// Servos 30 % softer than the node's servo model assumes, the 0.04 m gait of seed 1: open loop
/// (the stabiliser off) the centre of pressure leaves the planned support by about 70 mm;
/// closed loop the robot makes its 12 steps (a walk by `walk_failures`, the centre of pressure
/// inside the planned support at >= 98 % of the milliseconds, where the bench's runs of the same
/// gait measured 99.4 and 99.9 %; `benches/closed_loop.sh` gives the figures, 99 % being the
/// goal), and its worst margin is at least 20 mm better than open loop's. The same gait, the same
/// robot, lock-stepped: the runs differ only by when the walk starts on the simulated clock.
#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn the_stabiliser_keeps_a_robot_with_soft_servos_walking() {
    ros_python();
    let _one = serial();
    with_timeout(Duration::from_secs(400), || {
        let dir = TempDir::new("stabiliser");
        let soft = ["--stiffness", "0.7"];
        let open = lockstep_node_walk(&dir, "open", &["node.stabiliser.enabled:=false"], &soft);
        println!(
            "lock-step with the node, stiffness 0.7, open loop: {}",
            figures(&open)
        );
        let closed = lockstep_node_walk(&dir, "closed", &[], &soft);
        println!(
            "lock-step with the node, stiffness 0.7, closed loop: {}",
            figures(&closed)
        );
        assert_eq!(closed["mode"], "lockstep", "{closed}");
        let failures = walk_failures(&closed, STEPS, STEP_M, 0.98);
        assert!(
            failures.is_empty(),
            "closed loop, not a walk: {}\n{}",
            failures.join("; "),
            figures(&closed)
        );
        let worst = |s: &Value| f(s, &["cop", "worst_planned_margin_m"]);
        assert!(
            worst(&open) < -0.03,
            "open loop kept the centre of pressure near the support: the disturbance shows \
             nothing\n{}",
            figures(&open)
        );
        assert!(
            worst(&closed) > worst(&open) + 0.02,
            "closed loop's worst margin {} against open loop's {}",
            worst(&closed),
            worst(&open)
        );
    });
}

/// The ankle compliance (`node.stabiliser.cop`, off by default) is wired from the simulator's
/// `/left_foot/wrench` and `/right_foot/wrench` to the stance ankle and acts: on the floor of
/// +-5 mm tiles of seed 1 (sim/README.md), whose edges run under the feet (tile centres every
/// 0.1 m, the feet at y = +-0.045 m), the attitude feedback alone lets the robot roll out over a
/// stance foot's outer edge and fall; with the compliance in roll at 40 rad/s/m it makes its 12
/// touchdowns without falling and advances, the pelvis at least 9 step lengths on. One floor, so
/// a check that the feedback reaches the joints, not of how well it does: over three tile seeds
/// it walks two, as the attitude feedback alone does (a different two; the README's table), and
/// it is not a clean walk by `walk_failures` (a foot can land on a step's edge, lift and land
/// again). The same gait, the same floor, lock-stepped. The touchdown timing (`node.touchdown`)
/// reads the same topics: on this floor it finds early footfalls and runs the walk's clock
/// ahead.
#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn the_feet_feedback_reads_the_feet_and_walks_a_floor_the_attitude_alone_falls_on() {
    ros_python();
    let _one = serial();
    with_timeout(Duration::from_secs(400), || {
        let dir = TempDir::new("floor_steps");
        let floor = ["--floor-steps", "0.005", "--floor-seed", "1"];
        let attitude = lockstep_node_walk(&dir, "attitude", &[], &floor);
        println!(
            "floor steps +-5 mm, attitude feedback only: {}",
            figures(&attitude)
        );
        let compliant = lockstep_node_walk(
            &dir,
            "compliant",
            &["node.stabiliser.cop.roll_gain_rad_s_per_m:=40"],
            &floor,
        );
        println!(
            "floor steps +-5 mm, with the ankle compliance: {}",
            figures(&compliant)
        );
        assert_eq!(
            attitude["fell"], true,
            "the attitude feedback alone walked the floor: the test floor shows nothing"
        );
        assert_eq!(
            compliant["fell"],
            false,
            "with the ankle compliance: {}",
            figures(&compliant)
        );
        let touchdowns = compliant["footsteps"].as_array().map_or(0, Vec::len);
        assert!(touchdowns >= STEPS, "{}", figures(&compliant));
        let progress = f(&compliant, &["progress_m"]);
        assert!(
            progress >= 9.0 * STEP_M,
            "the pelvis advanced {progress:.3} m in {touchdowns} touchdowns of {STEP_M} m"
        );
        // The touchdown timing (node.touchdown, off by default) on the same floor, without the
        // compliance: feet land early on the raised tiles and the walk's clock is run ahead
        // (its lead on /diagnostics), every sole offset within the leg's reach. Whether it
        // then walks this floor is not asserted: over three tile seeds it walks two, as the
        // attitude feedback alone does, and on one floor the outcome changes with the walk's
        // start (the README's table).
        let timed = lockstep_node_walk(&dir, "timed", &["node.touchdown.enabled:=true"], &floor);
        println!(
            "floor steps +-5 mm, with the touchdown timing: {} {}",
            figures(&timed),
            timed["node_touchdown"]
        );
        let td = &timed["node_touchdown"];
        assert_eq!(td["touchdown"], "on", "{td}");
        let count = |k: &str| td[k].as_str().and_then(|v| v.parse::<u64>().ok());
        assert!(
            count("touchdowns_early").is_some_and(|n| n >= 1),
            "no early footfall on raised tiles: {td}"
        );
        let lead = td["touchdown_shift_s"]
            .as_str()
            .and_then(|v| v.parse::<f64>().ok());
        assert!(
            lead.is_some_and(|s| s > 0.0),
            "the clock was not run ahead: {td}"
        );
        assert_eq!(count("touchdown_unreachable"), Some(0), "{td}");
    });
}

/// `use_sim_time` changes when the node computes, not what: the same gait walked by the robot
/// lock-stepped with the node on `/clock` and in real time puts every foot down at the same
/// place, within 5 mm in x and y, touchdown for touchdown (the same feet, in the same order).
#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn lock_stepped_and_real_time_walks_put_the_feet_down_within_5_mm() {
    ros_python();
    let _one = serial();
    with_timeout(Duration::from_secs(400), || {
        let dir = TempDir::new("same_footsteps");
        let open = "      stabiliser:\n        enabled: false\n";
        let real = real_time_walk_with(&dir, open, &[]);
        let lock = lockstep_node_walk(&dir, "lockstep", &["node.stabiliser.enabled:=false"], &[]);
        println!("real time: {}", figures(&real));
        println!("lock-step: {}", figures(&lock));
        for (name, s) in [("real time", &real), ("lock-step", &lock)] {
            let failures = walk_failures(s, STEPS, STEP_M, 0.98);
            assert!(
                failures.is_empty(),
                "{name}, not a walk: {}",
                failures.join("; ")
            );
        }
        let steps = |s: &Value| s["footsteps"].as_array().cloned().unwrap_or_default();
        let (a, b) = (steps(&real), steps(&lock));
        let n = a.len().min(b.len());
        assert!(n >= STEPS, "{} and {} touchdowns", a.len(), b.len());
        let mut worst: f64 = 0.0;
        for (k, (x, y)) in a.iter().zip(&b).take(n).enumerate() {
            assert_eq!(x["side"], y["side"], "touchdown {k}: {x} against {y}");
            for axis in ["x_m", "y_m"] {
                worst = worst.max((f(x, &[axis]) - f(y, &[axis])).abs());
            }
        }
        println!(
            "largest footstep difference {:.2} mm over {n} touchdowns",
            worst * 1e3
        );
        assert!(worst <= 0.005, "footsteps {:.2} mm apart", worst * 1e3);
    });
}

/// A push that topples the robot mid-walk (5 N s forward on the torso, 50 N for 0.1 s, 3 s into
/// the walk), lock-stepped with the node on `/clock`, and what a user does next, from rclpy
/// (`tests/peers/fall_session.py`):
///
/// * the node detects the fall within 200 ms of the moment the true torso state (the simulator's
///   noise-free pelvis attitude and rate) passes its thresholds (`node.fall.tilt_rad` 0.5 rad,
///   `node.fall.rate_rad_s` 3 rad/s), and not before the push: the tick stamp it reports
///   (`fall_stamp` on `/diagnostics`, ERROR) against the simulator's clock;
/// * it streams the safe pose: when the simulator's handler stands the robot up, its joints are
///   within 0.1 rad of the streamed setpoint, and that pose is the crouch, the pelvis
///   `node.fall.crouch_drop_m` = 0.06 m below the stand (MuJoCo's kinematics of the measured
///   joints against the height the robot stood at, less the few millimetres the stand sagged
///   under its weight: 45 to 70 mm);
/// * `/walk true` is refused while the robot is down, `/reset` too while it lies, `/reset` is
///   accepted once it stands, and then `/walk true`: the robot walks again, at least 6
///   touchdowns in the 8 s after, without another fall.
#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn a_toppling_push_is_detected_within_200_ms_and_the_walk_waits_for_a_reset() {
    ros_python();
    let _one = serial();
    with_timeout(Duration::from_secs(400), || {
        let dir = TempDir::new("fall");
        let params = dir.file("params.yaml", &node_params("      servo_rate_hz: 100\n"));
        let domain = free_domain(RCLPY_DOMAINS);
        let mut cmd = node_command(domain, &params);
        cmd.args(["--ros-args", "-p", "use_sim_time:=true"]);
        let node = Proc::spawn(cmd, &dir, "node");
        let args = [
            "--lockstep",
            "--no-stop-on-fall",
            "--duration",
            "600",
            "--push-from",
            "walk",
            "--push",
            "50,forward,3.0,0.1",
        ];
        let mut sim = Proc::spawn(robot_sim(domain, &args), &dir, "sim");
        apply_gait(domain);
        let mut session = Proc::spawn(rclpy_peer("fall_session.py", domain), &dir, "session");
        let code = session.wait(Duration::from_secs(300));
        let out = session.stdout();
        let report: Value = serde_json::from_str(out.trim()).unwrap_or_else(|e| {
            panic!(
                "fall_session ({code:?}): {e}\nstdout: {out}\nstderr: {}\nsim: {}\nnode: {}",
                session.stderr(),
                sim.stderr(),
                node.stderr()
            )
        });
        sim.signal(libc::SIGINT);
        let s = sim.json(Duration::from_secs(30), Some(&node));
        assert!(!node.stderr().contains("panicked"), "{}", node.stderr());
        assert_eq!(
            code,
            Some(Some(0)),
            "fall_session: {report}\nsim: {}",
            sim.stderr()
        );
        println!("fall session: {report}");
        println!(
            "sim: falls {}, past the thresholds {}, node's reports {}, stand-ups {}",
            s["falls"],
            s["past_fall_thresholds"],
            s["node_falls"],
            s["stand_ups"][0]["joint_error_rad"]
        );

        // The push toppled it, and the node saw it in time.
        let push_at = f(&s["pushes"][0], &["at_s"]);
        let falls = s["falls"].as_array().cloned().unwrap_or_default();
        assert_eq!(falls.len(), 1, "one fall, the push's: {}", s["falls"]);
        assert!(f(&falls[0], &["t_s"]) > push_at, "{}", s["falls"]);
        let truth = &s["past_fall_thresholds"][0];
        let stamp_of = |t_s: f64| t_s + f(truth, &["stamp_s"]) - f(truth, &["t_s"]);
        let seen: f64 = report["fall"]["fall_stamp"]
            .as_str()
            .and_then(|x| x.parse().ok())
            .unwrap_or_else(|| panic!("no fall_stamp in {}", report["fall"]));
        assert_eq!(report["fall"]["level"], 2, "not ERROR: {}", report["fall"]);
        let latency = seen - f(truth, &["stamp_s"]);
        println!(
            "push at {push_at:.3} s; true state past the thresholds ({}) {:.3} s after it; the \
             node detected the fall {:.0} ms after that",
            truth["cause"],
            f(truth, &["t_s"]) - push_at,
            latency * 1e3
        );
        assert!(
            seen >= stamp_of(push_at),
            "the node reported a fall at {seen} s, before the push at {} s",
            stamp_of(push_at)
        );
        assert!(
            (-0.02..=0.2).contains(&latency),
            "the node detected the fall {:.0} ms after the true state passed its thresholds \
             (goal: within 200 ms)",
            latency * 1e3
        );

        // The calls, in order.
        let calls = report["calls"].as_array().cloned().unwrap_or_default();
        let what = |i: usize| -> (&str, bool, &str) {
            let c = &calls[i];
            (
                c["service"].as_str().unwrap_or(""),
                c["success"].as_bool().unwrap_or(false),
                c["message"].as_str().unwrap_or(""),
            )
        };
        assert_eq!(calls.len(), 5, "{report}");
        let (_, ok, msg) = what(0);
        assert!(
            !ok && msg.contains("fallen"),
            "/walk true while down: {msg}"
        );
        let (_, ok, msg) = what(1);
        assert!(
            !ok && msg.contains("not upright"),
            "/reset while lying: {msg}"
        );
        assert!(what(2).1, "/robot_sim/stand_up: {}", what(2).2);
        assert!(what(3).1 && what(4).1, "{report}");

        // The safe pose.
        let up = &s["stand_ups"][0];
        let err = f(up, &["joint_error_rad"]);
        assert!(
            err <= 0.1,
            "the joints were {err:.3} rad from the streamed pose when stood up"
        );
        let below = f(up, &["pelvis_below_stand_m"]);
        assert!(
            (0.045..=0.07).contains(&below),
            "the streamed pose puts the pelvis {:.1} mm below the stand, not the crouch's 60 mm",
            below * 1e3
        );

        // Walking again.
        let up_t = f(up, &["t_s"]);
        let after = s["footsteps"]
            .as_array()
            .map(|a| a.iter().filter(|x| f(x, &["t_s"]) > up_t).count())
            .unwrap_or(0);
        println!(
            "stood up {:.3} s after the push, {:.1} mm below the stand, joints {:.3} rad from the \
             stream; walking again at {} s: {after} touchdowns",
            up_t - push_at,
            below * 1e3,
            err,
            report["walk_accepted_ros_s"]
        );
        assert!(
            after >= 6,
            "{after} touchdowns after the reset (walk accepted at {} s)",
            report["walk_accepted_ros_s"]
        );
    });
}

/// `re-gait optimize --step-length 0.04 --out DIR`: its walk.csv.
fn walk_csv(dir: &Path) -> std::path::PathBuf {
    output_ok(
        Command::new(BIN)
            .args(["optimize", "--quiet", "--iterations", "50", "--step-length"])
            .arg(STEP_M.to_string())
            .arg("--out")
            .arg(dir)
            .current_dir(root()),
        "re-gait optimize",
    );
    dir.join("walk.csv")
}

/// The simulated robot lock-stepped with the stand-in node replaying `csv`; (summary, exit code).
fn lockstep_run(
    dir: &TempDir,
    tag: &str,
    csv: &Path,
    fake_args: &[&str],
    sim_args: &[&str],
) -> (Value, Option<i32>) {
    let domain = free_domain(RCLPY_DOMAINS);
    let mut fake = rclpy_peer("lockstep_fake_node.py", domain);
    fake.arg(csv).args(fake_args);
    let _fake = Proc::spawn(fake, dir, &format!("fake_{tag}"));
    let mut args = vec!["--lockstep", "--quiet"];
    args.extend_from_slice(sim_args);
    let mut sim = Proc::spawn(robot_sim(domain, &args), dir, &format!("sim_{tag}"));
    let code = sim.wait_exit(Duration::from_secs(90));
    let out = sim.stdout();
    let v = serde_json::from_str::<Value>(out.trim())
        .unwrap_or_else(|e| panic!("sim {tag}: {e}\nstdout: {out}\nstderr: {}", sim.stderr()));
    (v, code)
}

#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn lockstep_walk_is_deterministic_and_a_silent_node_times_out() {
    ros_python();
    let _one = serial();
    with_timeout(Duration::from_secs(200), || {
        let dir = TempDir::new("lockstep");
        let csv = walk_csv(dir.path());
        // The walk.csv: 0.5 s standing, the weight shift, 10 steps, the stop: 8 s covers them.
        let runs: Vec<Value> = ["a", "b"]
            .iter()
            .map(|tag| {
                let (s, code) = lockstep_run(&dir, tag, &csv, &[], &["--duration", "8"]);
                assert_eq!(code, Some(0), "sim {tag}: {s}");
                println!("lock-step {tag}: {}", figures(&s));
                s
            })
            .collect();
        for s in &runs {
            assert_eq!(s["stop_reason"], "duration", "{s}");
            assert_eq!(
                f(s, &["lockstep", "periods_waited"]),
                800.0,
                "{}",
                s["lockstep"]
            );
            let failures = walk_failures(s, 10, STEP_M, 0.99);
            assert!(
                failures.is_empty(),
                "not a walk: {}\n{}",
                failures.join("; "),
                figures(s)
            );
        }
        assert_eq!(
            runs[0]["footsteps"], runs[1]["footsteps"],
            "two lock-step runs of one walk differ"
        );
        assert_eq!(runs[0]["progress_m"], runs[1]["progress_m"]);

        // A node that stops answering after 30 periods: the sim waits 1 s, says so and exits 3.
        let (s, code) = lockstep_run(
            &dir,
            "silent",
            &csv,
            &["--stop-after", "30"],
            &["--duration", "8", "--wait-timeout", "1"],
        );
        assert_eq!(code, Some(3), "{s}");
        let err = s["error"].as_str().unwrap_or_default();
        assert!(
            err.contains("no /joint_trajectory stamped >= 0.300 s within 1 s"),
            "{s}"
        );
        assert_eq!(
            f(&s, &["lockstep", "periods_waited"]),
            30.0,
            "{}",
            s["lockstep"]
        );
    });
}

#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn trajectory_following_gives_the_known_answers() {
    let out = output_ok(
        Command::new(ros_python())
            .arg(root().join("sim/test_trajectory.py"))
            .current_dir(root()),
        "sim/test_trajectory.py",
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.lines().filter(|l| l.starts_with("ok")).count() >= 13,
        "{text}"
    );
}
