//! The node at 1 kHz and the default gait: streamed at one point a millisecond, the commands of
//! an optimised gait (the plan plus the servo give) can move a joint faster than its URDF
//! velocity limit although the plan itself stays within it (the give's rate adds to the
//! plan's), and the last guard would then stop the walk mid-step. `/optimize_gait` must either
//! refuse such a gait before it walks, saying why, or walk it without a guard trip.

mod common;

use common::{BIN, NODE_DOMAINS, Proc, TempDir, free_domain, node_command, node_params, serial};
use std::process::Command;
use std::time::Duration;

#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn at_1_khz_a_gait_is_refused_or_walked_never_stopped_by_the_guard() {
    let _one = serial();
    let dir = TempDir::new("command_rate");
    let params = dir.file("params.yaml", &node_params("      servo_rate_hz: 1000\n"));
    let domain = free_domain(NODE_DOMAINS);
    let node = Proc::spawn(node_command(domain, &params), &dir, "node");
    let call = |args: &[&str], name: &str| {
        let mut cmd = Command::new(BIN);
        cmd.args(["call"])
            .args(args)
            .env("ROS_DOMAIN_ID", domain.to_string())
            .env_remove("RMW_IMPLEMENTATION");
        let mut p = Proc::spawn(cmd, &dir, name);
        let code = p.wait(Duration::from_secs(320)).expect("the call ended");
        (code, p.stdout())
    };
    let (_, answer) = call(
        &[
            "optimize",
            "--seed",
            "1",
            "--apply",
            "--service",
            "--timeout-s",
            "300",
        ],
        "optimize",
    );
    let answer: serde_yaml::Value = serde_yaml::from_str(&answer).expect("the answer as YAML");
    let message = answer["message"].as_str().unwrap_or_default().to_string();
    if answer["success"].as_bool() == Some(true) {
        // Applied: it walks; a second and a half of it (the start and two steps) without a trip.
        std::thread::sleep(Duration::from_millis(2500));
        let (_, state) = call(&["walk", "false"], "walk_false");
        assert!(
            state.contains("stopping"),
            "the walk had ended before /walk false: {state}\nnode: {}",
            node.stderr()
        );
    } else {
        assert!(
            message.starts_with("not applied: streamed at 1000 Hz, the command of '"),
            "{answer:?}"
        );
        assert!(
            node.stderr().contains("past its velocity limit"),
            "the whole reason is not in the log: {}",
            node.stderr()
        );
    }
    assert!(
        !node.stderr().contains("stream held"),
        "the guard stopped the walk: {}",
        node.stderr()
    );
}
