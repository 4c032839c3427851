//! `/optimize_gait`'s starts and its gait cache, through the node over DDS (our own client,
//! `re-gait call optimize`, in the default mapping) against the offline `re-gait optimize`: a
//! cold request with a seed gives what `re-gait optimize` gives with that seed, bit for bit; the
//! same request again is answered from the cache, also after the node restarts; a warm request
//! starts at the cached gait.

mod common;

use common::{BIN, NODE_DOMAINS, Proc, TempDir, free_domain, node_command, node_params, serial};
use std::process::Command;
use std::time::Duration;

/// `re-gait call optimize ARGS` against the node on `domain`: the answer as YAML.
fn call(domain: u16, args: &[&str], dir: &TempDir, name: &str) -> serde_yaml::Value {
    let mut cmd = Command::new(BIN);
    cmd.args(["call", "optimize", "--timeout-s", "300"])
        .args(args)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env_remove("RMW_IMPLEMENTATION");
    let mut p = Proc::spawn(cmd, dir, name);
    let code = p.wait(Duration::from_secs(320)).expect("the call ended");
    assert_eq!(code, Some(0), "{name}: {} {}", p.stdout(), p.stderr());
    serde_yaml::from_str(&p.stdout()).expect("the answer as YAML")
}

fn f(v: &serde_yaml::Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("no number {key} in {v:?}"))
}

fn s<'a>(v: &'a serde_yaml::Value, key: &str) -> &'a str {
    v[key]
        .as_str()
        .unwrap_or_else(|| panic!("no text {key} in {v:?}"))
}

#[test]
fn cold_is_re_gait_optimize_and_the_cache_answers_the_same_request_again() {
    let _one = serial();
    let dir = TempDir::new("gait_cache");
    let params = dir.file("params.yaml", &node_params("      servo_rate_hz: 100\n"));
    let domain = free_domain(NODE_DOMAINS);
    let seed = ["--seed", "21", "--iterations", "12"];

    // The offline run: gait.yaml's cost and key poses.
    let out = dir.join("offline");
    let run = Command::new(BIN)
        .args([
            "optimize",
            "--quiet",
            "--seed",
            "21",
            "--iterations",
            "12",
            "--out",
        ])
        .arg(&out)
        .output()
        .expect("re-gait optimize");
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let gait: serde_yaml::Value =
        serde_yaml::from_str(&std::fs::read_to_string(out.join("gait.yaml")).expect("gait.yaml"))
            .expect("gait.yaml as YAML");
    let offline_cost = f(&gait["evaluation"], "cost");

    let mut node = Proc::spawn(node_command(domain, &params), &dir, "node");
    let first = call(domain, &seed, &dir, "first");
    assert_eq!(first["cached"].as_bool(), Some(false), "{first:?}");
    assert_eq!(s(&first, "started_from"), "initial guess");
    assert_eq!(
        f(&first, "cost").to_bits(),
        offline_cost.to_bits(),
        "the node's cold answer {} is not re-gait optimize's {offline_cost}",
        f(&first, "cost")
    );
    // The key poses by joint name, as gait.yaml has them.
    let names: Vec<&str> = first["joint_names"]
        .as_sequence()
        .expect("joint_names")
        .iter()
        .map(|n| n.as_str().expect("a name"))
        .collect();
    let key: Vec<f64> = first["key_poses"]
        .as_sequence()
        .expect("key_poses")
        .iter()
        .map(|v| v.as_f64().expect("a number"))
        .collect();
    let poses = gait["key_poses"]
        .as_sequence()
        .expect("gait.yaml key poses");
    assert_eq!(poses.len() * names.len(), key.len());
    for (k, pose) in poses.iter().enumerate() {
        for (j, n) in names.iter().enumerate() {
            let want = pose["joints"][*n].as_f64().expect("a joint angle");
            assert_eq!(
                key[k * names.len() + j].to_bits(),
                want.to_bits(),
                "pose {k} {n}"
            );
        }
    }

    let again = call(domain, &seed, &dir, "again");
    assert_eq!(again["cached"].as_bool(), Some(true), "{again:?}");
    assert_eq!(s(&again, "started_from"), "cache");
    assert_eq!(f(&again, "cost").to_bits(), offline_cost.to_bits());
    assert_eq!(again["key_poses"], first["key_poses"]);
    assert!(s(&again, "message").contains("answered from the gait cache"));

    // A restarted node keeps its cache (the test's own: Proc::spawn puts XDG_CACHE_HOME in dir).
    node.signal(libc::SIGINT);
    assert_eq!(
        node.wait_exit(Duration::from_secs(10)),
        Some(0),
        "{}",
        node.stderr()
    );
    let _node = Proc::spawn(node_command(domain, &params), &dir, "node2");
    let restarted = call(domain, &seed, &dir, "restarted");
    assert_eq!(restarted["cached"].as_bool(), Some(true), "{restarted:?}");
    assert_eq!(f(&restarted, "cost").to_bits(), offline_cost.to_bits());

    // Warm, two iterations with another seed: from the cached gait, ending no worse.
    let warm = call(
        domain,
        &["--start", "warm", "--seed", "22", "--iterations", "2"],
        &dir,
        "warm",
    );
    assert!(
        s(&warm, "started_from").starts_with("cached gait "),
        "{warm:?}"
    );
    assert!(f(&warm, "cost") <= offline_cost, "{warm:?}");
    assert_eq!(warm["cached"].as_bool(), Some(false));
}
