//! The real node binary against an independent DDS participant (Eclipse Cyclone DDS from PyPI,
//! the peers in `tests/peers/`), on loopback, on a random free ROS_DOMAIN_ID.
//!
//! The tests with a peer need the peers' venv: `RE_GAIT_PYTHON=$(bash tests/peers/setup_venv.sh |
//! tail -n1) cargo test --test node_dds -- --include-ignored`. The tests take a lock so that only
//! one node runs at a time (they measure rates on a small machine); every child process is killed
//! when its guard drops, and every test runs under a timeout that kills what it started.

mod common;

use common::{
    BIN, NO_GAIT, NODE_DOMAINS, Proc, TempDir, checked_in_urdf, free_domain, node_command,
    node_params, peer, root, serial, urdf_joint_names, with_timeout,
};
use serde_json::Value;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn node(domain: u16, params: &Path, dir: &TempDir) -> Proc {
    Proc::spawn(node_command(domain, params), dir, "node")
}

/// A peer on `domain`, its output in `dir`.
fn dds_peer(script: &str, domain: u16, args: &[&str], dir: &TempDir, name: &str) -> Proc {
    let mut cmd = peer(script);
    cmd.arg("--domain").arg(domain.to_string()).args(args);
    Proc::spawn(cmd, dir, name)
}

fn listen(domain: u16, rate: f64, dir: &TempDir) -> Proc {
    Listener {
        duration_s: 5.0,
        ..Listener::new(rate)
    }
    .start(domain, dir, "listen")
}

/// A `dds_listen.py` subscriber.
struct Listener {
    /// The node's rate, Hz.
    rate: f64,
    /// Its measurement window, s.
    duration_s: f64,
    /// Best-effort stream readers (else reliable). Default: what the node offers at `rate` with
    /// `node.stream_reliability: auto`, which a reliable reader would not match above 273 Hz.
    best_effort: bool,
    /// Its participant's lease, s (Cyclone's default 10 s when None).
    lease_s: Option<u32>,
}

impl Listener {
    fn new(rate: f64) -> Listener {
        Listener {
            rate,
            duration_s: 5.0,
            best_effort: !re_gait::app::params::StreamReliability::Auto.reliable_at(rate),
            lease_s: None,
        }
    }

    fn start(&self, domain: u16, dir: &TempDir, name: &str) -> Proc {
        let urdf = checked_in_urdf("robo_erectus.urdf").display().to_string();
        let (rate, duration) = (self.rate.to_string(), self.duration_s.to_string());
        let mut cmd = peer("dds_listen.py");
        cmd.arg("--domain").arg(domain.to_string()).args([
            "--urdf",
            &urdf,
            "--rate",
            &rate,
            "--duration",
            &duration,
            "--warmup",
            "1",
        ]);
        if self.best_effort {
            cmd.arg("--best-effort");
        }
        if let Some(lease) = self.lease_s {
            let base = fs::read_to_string(root().join("tests/peers/cyclone_lo.xml")).expect("xml");
            let xml = base.replace(
                "<ParticipantIndex>auto</ParticipantIndex>",
                &format!(
                    "<ParticipantIndex>auto</ParticipantIndex>\n      \
                     <LeaseDuration>{lease} s</LeaseDuration>"
                ),
            );
            assert!(xml.contains("LeaseDuration"), "cannot set the lease");
            let cfg = dir.file(&format!("{name}.xml"), &xml);
            cmd.env("CYCLONEDDS_URI", format!("file://{}", cfg.display()));
        }
        Proc::spawn(cmd, dir, name)
    }
}

/// What this machine lets a bare periodic thread do while a rate test runs: a SCHED_FIFO
/// sleeper at the node's servo priority (50; normal priority if that is refused), sleeping to
/// absolute deadlines at the node's rate and skipping the ticks it wakes too late for, exactly as
/// the servo loop does. The node can do no better than this; how much worse it does is what the
/// rate tests judge.
#[derive(Debug)]
struct Baseline {
    /// Ticks the sleeper made of those due.
    made: u64,
    /// Ticks due over its run.
    due: u64,
    /// It ran at SCHED_FIFO.
    fifo: bool,
    /// Its wake-up lateness, ms: p99 and max.
    late_p99_ms: f64,
    late_max_ms: f64,
}

impl Baseline {
    /// The share of due ticks it made.
    fn fraction(&self) -> f64 {
        self.made as f64 / self.due as f64
    }
}

/// Run the [`Baseline`] sleeper at `rate` for `secs` on a thread of its own.
fn baseline(rate: f64, secs: f64) -> std::thread::JoinHandle<Baseline> {
    std::thread::spawn(move || {
        let param = libc::sched_param { sched_priority: 50 };
        // SAFETY: this thread, and `param` outlives the call.
        let fifo = unsafe {
            libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) == 0
        };
        let period = Duration::from_secs_f64(1.0 / rate);
        let due = (rate * secs).round() as u64;
        let start = Instant::now();
        let (mut k, mut made) = (0_u64, 0_u64);
        let mut late = Vec::with_capacity(due as usize);
        while k < due {
            let at = start + period * k as u32;
            std::thread::sleep(at.saturating_duration_since(Instant::now()));
            let l = Instant::now().saturating_duration_since(at);
            late.push(l.as_secs_f64() * 1e3);
            // Too late for this tick: skip to the latest one due, as the servo loop does.
            k += (l.as_nanos() / period.as_nanos()) as u64 + 1;
            made += 1;
        }
        late.sort_by(f64::total_cmp);
        let q = |p: f64| late[((late.len() - 1) as f64 * p) as usize];
        Baseline {
            made,
            due,
            fifo,
            late_p99_ms: q(0.99),
            late_max_ms: q(1.0),
        }
    })
}

/// What a listener report must show whatever the machine's load: all joints in URDF order, every
/// value inside the limits, `points` per message, /zmp with the same stamps, /diagnostics at 1 Hz.
fn check_content(v: &Value, points: u64) {
    for topic in ["trajectory", "zmp"] {
        assert_eq!(
            v[topic]["duplicate_stamps"], 0,
            "{topic}: duplicate stamps: {v}"
        );
        assert_eq!(
            v[topic]["off_period_stamp_gaps"], 0,
            "{topic}: stamps not on the tick grid (start + k x period): {v}"
        );
        assert!(
            v[topic]["count"].as_u64() > Some(0),
            "no {topic} messages: {v}"
        );
    }
    assert!(
        v["zmp_same_stamp_fraction"].as_f64().expect("fraction") > 0.999,
        "/zmp stamps differ from /joint_trajectory stamps: {v}"
    );
    let names: Vec<String> = serde_json::from_value(v["joint_names"].clone()).expect("names");
    assert_eq!(names.len(), 23, "the Robo-Erectus has 23 actuated joints");
    assert_eq!(names, urdf_joint_names());
    assert_eq!(v["name_mismatches"], 0, "{v}");
    assert_eq!(
        v["limit_violations"], 0,
        "values outside the URDF limits: {}",
        v["problems"]
    );
    assert_eq!(v["points_per_message"], serde_json::json!([points]));
    assert_eq!(v["zmp_frame_ids"], serde_json::json!(["world"]));
    let d = &v["diagnostics"];
    assert_eq!(d["name"], "re_gait: servo", "{v}");
    for key in [
        "state",
        "achieved_rate_hz",
        "missed_ticks",
        "zmp_margin_m",
        "last_cost",
    ] {
        assert!(d["values"][key].is_string(), "diagnostics lacks {key}: {d}");
    }
    assert_eq!(d["values"]["state"], "standing");
    let diag = v["diagnostics_count"].as_u64().expect("diagnostics count");
    let window = v["window_s"].as_f64().expect("window");
    assert!(
        (4..=6).contains(&diag),
        "{diag} /diagnostics in {window} s at 1 Hz"
    );
}

/// Both streams at `rate` over the window, counted on arrival and from the stamps, against what
/// this machine's own periodic thread made in the same run ([`Baseline`]): at most 1 % over the
/// rate, and a share of the due ticks at most [`BEHIND_BASELINE`] below the sleeper's. On failure
/// the message carries the report, the node's log and the baseline.
/// How far (share of the due ticks) the node's stream may fall behind the bare sleeper. At
/// 100 Hz both make every tick here; at 1 kHz the node made 0 to 0.96 points fewer than the
/// sleeper over five runs on this 2-core VM (its servo thread shares the cores with the DDS
/// threads and the Python subscriber), so 1 point would fail by chance; 2 points still catch a
/// node that loses one tick in fifty more than the machine makes it.
const BEHIND_BASELINE: f64 = 0.02;

fn check_rates(v: &Value, rate: f64, node_log: &str, base: &Baseline) {
    let context = || {
        format!(
            "\nreport: {v}\nnode stderr: {node_log}\nthis machine's {} sleeper at {rate} Hz in the \
             same run: {} of {} ticks ({:.2} %), lateness p99 {:.3} ms, max {:.3} ms",
            if base.fifo {
                "SCHED_FIFO"
            } else {
                "normal-priority"
            },
            base.made,
            base.due,
            100.0 * base.fraction(),
            base.late_p99_ms,
            base.late_max_ms
        )
    };
    let window = v["window_s"].as_f64().expect("window");
    let want = rate * window;
    let floor = base.fraction() - BEHIND_BASELINE;
    eprintln!(
        "baseline at {rate} Hz: {:.2} % of the ticks (fifo {}), so the node needs {:.2} %",
        100.0 * base.fraction(),
        base.fifo,
        100.0 * floor
    );
    for topic in ["trajectory", "zmp"] {
        let t = &v[topic];
        let count = t["count"].as_f64().expect("count");
        let stamp_rate = t["stamp_rate_hz"].as_f64().expect("stamp rate");
        eprintln!(
            "{topic}: {count} of {want} in {window} s ({:.2} %), stamps at {stamp_rate:.2} Hz",
            100.0 * count / want
        );
        assert!(
            count <= 1.01 * want && count / want >= floor,
            "{topic}: {count} messages in {window} s, want {want}, at most 2 points below the \
             sleeper's share{}",
            context()
        );
        assert!(
            stamp_rate <= 1.01 * rate && stamp_rate / rate >= floor,
            "{topic}: stamps at {stamp_rate} Hz, want {rate}, at most 2 points below the sleeper's share{}",
            context()
        );
    }
}

/// Signal the node and check it exits 0 within 1 s without a panic.
fn stop(mut node: Proc, sig: libc::c_int) -> String {
    let t0 = Instant::now();
    node.signal(sig);
    let code = node.wait(Duration::from_secs(3));
    let took = t0.elapsed();
    assert_eq!(
        code,
        Some(Some(0)),
        "exit after signal {sig}; stderr: {}",
        node.stderr()
    );
    assert!(
        took < Duration::from_secs(1),
        "took {took:?} to exit after signal {sig}"
    );
    let log = node.stderr();
    assert!(!log.contains("panicked"), "{log}");
    log
}

/// SIGINT and SIGTERM end a streaming node with exit 0 within 1 s (asserted in `stop`), while a
/// Cyclone DDS subscriber is connected.
#[test]
fn sigint_and_sigterm_exit_zero_within_a_second() {
    let _one = serial();
    with_timeout(Duration::from_secs(60), || {
        for (tag, sig) in [("int", libc::SIGINT), ("term", libc::SIGTERM)] {
            let dir = TempDir::new(tag);
            let params = dir.file("params.yaml", &node_params("      servo_rate_hz: 1000\n"));
            let domain = free_domain(NODE_DOMAINS);
            let node = node(domain, &params, &dir);
            std::thread::sleep(Duration::from_secs(2));
            let log = stop(node, sig);
            assert!(log.contains("streaming 23 joints"), "{log}");
        }
    });
}

#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn stream_at_100_hz_with_cyclone_services_then_sigterm() {
    let _one = serial();
    with_timeout(Duration::from_secs(90), || {
        let dir = TempDir::new("100");
        let params = dir.file(
            "params.yaml",
            &node_params("      servo_rate_hz: 100\n      service_mapping: cyclone\n"),
        );
        let domain = free_domain(NODE_DOMAINS);
        let node = node(domain, &params, &dir);
        let mut listener = listen(domain, 100.0, &dir);
        // Over the listener's discovery, warm-up second and 5 s window.
        let base = baseline(100.0, 8.0);
        // Inside the measured window: the services must not disturb the stream.
        std::thread::sleep(Duration::from_secs(3));
        let call = |args: &[&str], name: &str| {
            let mut a = vec!["--timeout", "15"];
            a.extend_from_slice(args);
            dds_peer("dds_call.py", domain, &a, &dir, name)
                .json(Duration::from_secs(30), Some(&node))
        };
        let walk = call(&["walk", "true"], "walk_true");
        assert_eq!(walk["answered"], true, "{walk}");
        assert_eq!(walk["response"]["success"], false, "{walk}");
        assert_eq!(walk["response"]["message"], NO_GAIT);
        let stand = call(&["walk", "false"], "walk_false");
        assert_eq!(stand["response"]["success"], true, "{stand}");
        let report = listener.json(Duration::from_secs(40), Some(&node));
        check_content(&report, 4);
        // The node logs each /walk on /rosout as well as on the terminal.
        let logged = report["rosout"]
            .as_array()
            .expect("rosout")
            .iter()
            .any(|l| l[1] == "re_gait" && l[2].as_str().is_some_and(|m| m.contains("/walk true")));
        assert!(logged, "no /walk line on /rosout: {}", report["rosout"]);
        assert!(
            node.stderr().contains("/walk true: refused"),
            "{}",
            node.stderr()
        );
        let log = stop(node, libc::SIGTERM);
        check_rates(&report, 100.0, &log, &base.join().expect("baseline"));
    });
}

#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn stream_at_1_khz_then_enhanced_call_then_sigint() {
    let _one = serial();
    with_timeout(Duration::from_secs(90), || {
        let dir = TempDir::new("1k");
        let params = dir.file(
            "params.yaml",
            // Reliable here (auto is best-effort at 1 kHz), so that the count measures the node,
            // not what a best-effort Python reader drops; no subscriber stalls in this test.
            &node_params(
                "      servo_rate_hz: 1000\n      lookahead_points: 2\n      \
                 stream_reliability: reliable\n",
            ),
        );
        let domain = free_domain(NODE_DOMAINS);
        let node = node(domain, &params, &dir);
        let listener = Listener {
            best_effort: false,
            ..Listener::new(1000.0)
        };
        let mut listener = listener.start(domain, &dir, "listen");
        let base = baseline(1000.0, 8.0);
        let report = listener.json(Duration::from_secs(40), Some(&node));
        check_content(&report, 2);
        let call = |data: &str, name: &str| {
            let mut cmd = Command::new(BIN);
            cmd.args(["call", "walk", data, "--timeout-s", "15"])
                .env("ROS_DOMAIN_ID", domain.to_string())
                .env_remove("RMW_IMPLEMENTATION");
            let mut p = Proc::spawn(cmd, &dir, name);
            let code = p.wait(Duration::from_secs(30)).expect("call finished");
            (code, p.stdout(), p.stderr())
        };
        let (code, out, err) = call("false", "call_false");
        assert_eq!(code, Some(0), "stdout {out} stderr {err}");
        assert!(
            out.contains("success: true") && out.contains("standing"),
            "{out}"
        );
        let (code, out, err) = call("true", "call_true");
        assert_eq!(code, Some(1), "stdout {out} stderr {err}");
        assert!(out.contains("success: false"), "{out}");
        assert!(err.contains(NO_GAIT), "{err}");
        let log = stop(node, libc::SIGINT);
        check_rates(&report, 1000.0, &log, &base.join().expect("baseline"));
    });
}

/// Start the node with bad input; it must exit non-zero with one line on stderr that contains
/// `expect`, and no panic.
fn refused(args: &[&str], env: &[(&str, &str)], expect: &str, dir: &TempDir) {
    let mut cmd = Command::new(BIN);
    cmd.args(args).env("ROS_DOMAIN_ID", "0");
    for (k, v) in env {
        cmd.env(k, v);
    }
    let mut p = Proc::spawn(cmd, dir, "bad");
    let code = p.wait(Duration::from_secs(10));
    let err = p.stderr();
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert!(
        matches!(code, Some(Some(c)) if c != 0),
        "{args:?}: exit {code:?}, stderr {err}"
    );
    assert_eq!(lines.len(), 1, "{args:?}: want one line, got:\n{err}");
    assert!(lines[0].starts_with("re-gait: "), "{}", lines[0]);
    assert!(
        lines[0].contains(expect),
        "{args:?}: `{}` lacks `{expect}`",
        lines[0]
    );
    assert!(!err.contains("panicked"), "{err}");
}

/// One bad start: arguments, extra environment, and what the error line must contain.
struct Case {
    args: Vec<String>,
    env: Vec<(&'static str, &'static str)>,
    expect: &'static str,
}

impl Case {
    fn new(args: Vec<String>, expect: &'static str) -> Case {
        Case {
            args,
            env: Vec::new(),
            expect,
        }
    }
}

#[test]
fn bad_input_exits_non_zero_with_one_clear_line() {
    let _one = serial();
    with_timeout(Duration::from_secs(60), || {
        let dir = TempDir::new("bad");
        let unknown = dir.file("unknown.yaml", &node_params("      servo_rate: 100\n"));
        let range = dir.file("range.yaml", &node_params("      servo_rate_hz: 5000\n"));
        let malformed = dir.file("malformed.yaml", "re_gait: [\n");
        let typed = dir.file("typed.yaml", &node_params("      lookahead_points: many\n"));
        // 101 walking samples a tick at 1 kHz: each takes tens of microseconds here, so the tick
        // needs several periods.
        let heavy = dir.file(
            "heavy.yaml",
            &node_params("      servo_rate_hz: 1000\n      lookahead_points: 100\n"),
        );
        let urdf = fs::read_to_string(checked_in_urdf("robo_erectus.urdf")).expect("urdf");
        let no_ankle = dir.file(
            "no_ankle.urdf",
            &urdf.replace(
                r#"<joint name="left_ankle_roll" type="revolute">"#,
                r#"<joint name="left_ankle_roll" type="fixed">"#,
            ),
        );
        let no_elbow = dir.file(
            "no_elbow.urdf",
            &without_leaf(&urdf, "right_elbow_pitch", "right_forearm"),
        );
        let truncated = dir.file("truncated.urdf", &urdf[..urdf.len() / 2]);
        let params = |p: &PathBuf| vec!["node".into(), "--params".into(), p.display().to_string()];
        let urdf_arg = |p: &str| vec!["node".to_string(), "--urdf".into(), p.to_string()];
        let path = |p: &PathBuf| p.display().to_string();
        let ros_args = vec!["--ros-args".into(), "--params-file".into(), path(&range)];
        let cases = [
            Case::new(params(&unknown), "servo_rate"),
            Case::new(
                params(&range),
                "node.servo_rate_hz = 5000 is out of bounds: must be a finite number in [1, 1000]",
            ),
            Case::new(params(&malformed), "malformed.yaml"),
            Case::new(params(&typed), "many"),
            Case::new(
                params(&heavy),
                "node.servo_rate_hz = 1000 with node.lookahead_points = 100: a walking tick takes",
            ),
            Case::new(
                params(&"/nonexistent/p.yaml".into()),
                "cannot read params file",
            ),
            Case::new(ros_args, "servo_rate_hz"),
            Case::new(urdf_arg("/nonexistent/r.urdf"), "cannot read URDF"),
            Case::new(urdf_arg(&path(&truncated)), "malformed URDF"),
            Case::new(urdf_arg(&path(&no_ankle)), "left_ankle_roll"),
            Case::new(urdf_arg(&path(&no_elbow)), "right_elbow_pitch"),
            Case {
                env: vec![("ROS_DOMAIN_ID", "300")],
                ..Case::new(vec!["node".into()], "ROS_DOMAIN_ID")
            },
            Case {
                env: vec![("RE_GAIT_OPTIMIZER_PRIORITY", "fifo")],
                ..Case::new(
                    vec!["node".into()],
                    "RE_GAIT_OPTIMIZER_PRIORITY = \"fifo\": must be idle, nice or normal",
                )
            },
        ];
        for c in &cases {
            let a: Vec<&str> = c.args.iter().map(String::as_str).collect();
            refused(&a, &c.env, c.expect, &dir);
        }
    });
}

/// The URDF without the joint `joint` and its child link `link` (a leaf).
fn without_leaf(urdf: &str, joint: &str, link: &str) -> String {
    let cut = |s: &str, open: &str, close: &str| -> String {
        let a = s
            .find(open)
            .unwrap_or_else(|| panic!("{open} not in the URDF"));
        let b = a + s[a..].find(close).expect("closing tag") + close.len();
        format!("{}{}", &s[..a], &s[b..])
    };
    let s = cut(urdf, &format!(r#"<joint name="{joint}""#), "</joint>");
    cut(&s, &format!(r#"<link name="{link}">"#), "</link>")
}

/// What a healthy listener saw while other subscribers misbehaved: its trajectory count, the
/// ticks the node published meanwhile (the sum of `achieved_rate_hz` over the once-a-second
/// diagnostics), and the publishes the node had refused, first and last status of the window.
fn healthy_view(v: &Value) -> (f64, f64, u64) {
    let hist = v["diagnostics_history"]
        .as_array()
        .expect("diagnostics history");
    assert!(hist.len() > 5, "{} diagnostics in the window", hist.len());
    let num = |h: &Value, k: &str| -> f64 {
        h[k].as_str()
            .and_then(|x| x.parse().ok())
            .unwrap_or_else(|| panic!("{k} in {h}"))
    };
    // The first and last status cover partial seconds of the window: leave them out of both.
    let inner = &hist[1..hist.len() - 1];
    let published: f64 = inner.iter().map(|h| num(h, "achieved_rate_hz")).sum();
    let refused =
        num(&hist[hist.len() - 1], "publish_failures") - num(&hist[0], "publish_failures");
    let count = v["trajectory"]["count"].as_f64().expect("count");
    (count, published, refused as u64)
}

/// One subscriber stopped with SIGSTOP for 60 s and another killed with SIGKILL must not stall
/// the stream for a third: with the streams as `auto` offers them at `rate`, the healthy
/// subscriber receives at least 99 % of what the node published (and the node refuses no
/// publish). The stopped one has a 20 s lease (Fast DDS's default: it is dropped only that long
/// after it stopped).
fn stalled_peers_do_not_stall_the_stream(rate: f64) {
    let dir = TempDir::new("stalled");
    let params = dir.file(
        "params.yaml",
        &node_params(&format!(
            "      servo_rate_hz: {rate}\n      servo_priority: 0\n"
        )),
    );
    let domain = free_domain(NODE_DOMAINS);
    let node = node(domain, &params, &dir);
    let victim = |lease| Listener {
        duration_s: 120.0,
        lease_s: lease,
        ..Listener::new(rate)
    };
    let stopped = victim(Some(20)).start(domain, &dir, "stopped");
    let killed = victim(None).start(domain, &dir, "killed");
    let mut healthy = Listener {
        duration_s: 62.0,
        ..Listener::new(rate)
    }
    .start(domain, &dir, "healthy");
    // Discovery, and the healthy one's warm-up second.
    std::thread::sleep(Duration::from_secs(3));
    stopped.signal(libc::SIGSTOP);
    killed.signal(libc::SIGKILL);
    let v = healthy.json(Duration::from_secs(90), Some(&node));
    stopped.signal(libc::SIGCONT);
    let (count, published, refused) = healthy_view(&v);
    eprintln!(
        "{rate} Hz: the healthy subscriber got {count} of {published:.0} published ({:.2} %), {refused} refused",
        100.0 * count / published
    );
    assert_eq!(
        refused, 0,
        "the node refused publishes while a subscriber was stopped"
    );
    assert!(
        count >= 0.99 * published,
        "the healthy subscriber got {count} of {published:.0} messages"
    );
    let log = stop(node, libc::SIGINT);
    assert!(log.contains("/joint_trajectory and /zmp are"), "{log}");
}

#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn at_100_hz_reliable_a_stopped_and_a_killed_subscriber_stall_no_one() {
    let _one = serial();
    with_timeout(Duration::from_secs(150), || {
        stalled_peers_do_not_stall_the_stream(100.0);
    });
}

#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn at_1_khz_best_effort_a_stopped_and_a_killed_subscriber_stall_no_one() {
    let _one = serial();
    with_timeout(Duration::from_secs(150), || {
        stalled_peers_do_not_stall_the_stream(1000.0);
    });
}

/// Why `auto` turns best-effort above 273 Hz, shown against RustDDS itself: at 1 kHz with
/// `stream_reliability: reliable`, one reliable subscriber stopped with SIGSTOP (lease 20 s) pins
/// the writer's 8192-sample window after 8.2 s, and from then every publish is refused, for
/// everyone, until its lease runs out. If RustDDS's window changes this test fails, and the
/// threshold in `StreamReliability` must follow.
#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn at_1_khz_forced_reliable_a_stopped_subscriber_stalls_everyone() {
    let _one = serial();
    with_timeout(Duration::from_secs(120), || {
        let dir = TempDir::new("pinned");
        let params = dir.file(
            "params.yaml",
            &node_params(
                "      servo_rate_hz: 1000\n      servo_priority: 0\n      \
                 stream_reliability: reliable\n",
            ),
        );
        let domain = free_domain(NODE_DOMAINS);
        let node = node(domain, &params, &dir);
        let reliable = |duration_s, lease_s| Listener {
            duration_s,
            best_effort: false,
            lease_s,
            ..Listener::new(1000.0)
        };
        let stopped = reliable(120.0, Some(20)).start(domain, &dir, "stopped");
        let mut healthy = reliable(30.0, None).start(domain, &dir, "healthy");
        std::thread::sleep(Duration::from_secs(3));
        stopped.signal(libc::SIGSTOP);
        let v = healthy.json(Duration::from_secs(60), Some(&node));
        stopped.signal(libc::SIGCONT);
        let hist = v["diagnostics_history"].as_array().expect("history");
        let refused: Vec<u64> = hist
            .iter()
            .map(|h| {
                h["publish_failures"]
                    .as_str()
                    .and_then(|x| x.parse().ok())
                    .expect("n")
            })
            .collect();
        eprintln!("refused publishes, once a second after the stop: {refused:?}");
        let (count, published, total) = healthy_view(&v);
        eprintln!("the healthy subscriber got {count} of {published:.0}; {total} refused");
        // Pinned for about 20 - 8.2 s: thousands refused at 1 kHz.
        assert!(
            total > 2000,
            "only {total} publishes refused: the window did not pin"
        );
        let log = stop(node, libc::SIGINT);
        assert!(log.contains("less than a 30 s participant lease"), "{log}");
    });
}
