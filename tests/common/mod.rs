//! Helpers shared by the integration tests. Each test file includes this module with
//! `mod common;`, so every test crate compiles its own copy, with its own lock, child registry
//! and set of domains taken.
//!
//! A test that needs the Python peers (`tests/peers/`, in the venv `tests/peers/setup_venv.sh`
//! makes) carries `#[ignore = "needs the peers: bash tests/run_all.sh"]`: a plain `cargo test`
//! passes without them, and `tests/run_all.sh` runs them with `--include-ignored`.

// Each test crate uses only some of these helpers, and dead-code analysis runs per crate, so the
// ones a crate leaves unused would each be a warning there.
#![allow(dead_code)]

use serde_json::Value;
use std::collections::BTreeSet;
use std::ffi::OsStr;
use std::fs;
use std::hash::{BuildHasher, Hasher};
use std::net::UdpSocket;
use std::ops::RangeInclusive;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::mpsc;
use std::sync::{Mutex, MutexGuard, PoisonError};
use std::time::{Duration, Instant};

/// The `re-gait` binary built for these tests.
pub const BIN: &str = env!("CARGO_BIN_EXE_re-gait");
/// The repository root.
pub const ROOT: &str = env!("CARGO_MANIFEST_DIR");
/// The node's refusal of `/walk true` while no gait is current.
pub const NO_GAIT: &str = "no gait to walk with: call /optimize_gait with apply = true first";

/// The repository root, as a path.
pub fn root() -> &'static Path {
    Path::new(ROOT)
}

/// A checked-in URDF, `urdf/<file>`.
pub fn checked_in_urdf(file: &str) -> PathBuf {
    root().join("urdf").join(file)
}

static SERIAL: Mutex<()> = Mutex::new(());

/// Held for a whole test by the tests of one file that must not run in parallel (they start DDS
/// participants, or use every core). A test that failed while holding it does not block the next.
pub fn serial() -> MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(PoisonError::into_inner)
}

/// A number that differs between calls and between processes (not for statistics).
pub fn random() -> u64 {
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    h.write_u128(now.as_nanos());
    h.write_u32(std::process::id());
    h.finish()
}

/// A fresh directory `re_gait_<test crate>_<pid>_<tag>_<random>` in the system's temp dir,
/// removed on drop; kept (and its path printed) when the test is failing, for the files in it.
pub struct TempDir(PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> TempDir {
        let p = std::env::temp_dir().join(format!(
            "re_gait_{}_{}_{tag}_{}",
            env!("CARGO_CRATE_NAME"),
            std::process::id(),
            random() % 1_000_000
        ));
        fs::create_dir_all(&p).unwrap_or_else(|e| panic!("temp dir {}: {e}", p.display()));
        TempDir(p)
    }

    pub fn path(&self) -> &Path {
        &self.0
    }

    /// The path of `name` inside the directory.
    pub fn join(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }

    /// Write `text` to `name` inside the directory; its path.
    pub fn file(&self, name: &str, text: &str) -> PathBuf {
        let p = self.join(name);
        fs::write(&p, text).unwrap_or_else(|e| panic!("writing {}: {e}", p.display()));
        p
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("kept {} (the test failed)", self.0.display());
        } else {
            let _ = fs::remove_dir_all(&self.0);
        }
    }
}

/// Run `cmd` to its end and return its output; panic, with its stdout and stderr, if it cannot
/// start or exits unsuccessfully. `what` names it in the message.
pub fn output_ok(cmd: &mut Command, what: &str) -> Output {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", cmd.get_program().to_string_lossy()));
    assert!(
        out.status.success(),
        "{what} failed ({}):\nstdout: {}\nstderr: {}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

// ------------------------------------------------------------------------- child processes

/// The pids of the children now running, for [`with_timeout`] to kill.
static CHILDREN: Mutex<Vec<u32>> = Mutex::new(Vec::new());

fn children() -> MutexGuard<'static, Vec<u32>> {
    CHILDREN.lock().unwrap_or_else(PoisonError::into_inner)
}

fn send_signal(pid: u32, sig: libc::c_int) {
    // SAFETY: kill(2) on a child we started and have not reaped; no memory is shared.
    unsafe {
        libc::kill(pid as libc::pid_t, sig);
    }
}

/// Run `body` with a deadline; on timeout kill every child still running and fail.
pub fn with_timeout(limit: Duration, body: impl FnOnce() + Send + 'static) {
    let (tx, rx) = mpsc::channel();
    let h = std::thread::spawn(move || {
        body();
        let _ = tx.send(());
    });
    match rx.recv_timeout(limit) {
        Ok(()) => h.join().expect("test body"),
        Err(mpsc::RecvTimeoutError::Disconnected) => {
            // The body panicked: re-raise its panic.
            if let Err(p) = h.join() {
                std::panic::resume_unwind(p);
            }
        }
        Err(mpsc::RecvTimeoutError::Timeout) => {
            for pid in children().drain(..) {
                send_signal(pid, libc::SIGKILL);
            }
            panic!("test timed out after {limit:?}");
        }
    }
}

/// A child process, killed on drop; its stdout and stderr go to `<name>.out` and `<name>.err` in
/// a [`TempDir`].
pub struct Proc {
    child: Option<Child>,
    name: String,
    out: PathBuf,
    err: PathBuf,
}

impl Proc {
    /// Start `cmd` with its output in `dir`. Unless the caller set `XDG_CACHE_HOME`, it is
    /// `dir/cache`: a node's gait cache (`node.gait_cache_dir` by default under it) is then the
    /// test's own, never the user's nor another test's, and lasts across the test's restarts.
    pub fn spawn(mut cmd: Command, dir: &TempDir, name: &str) -> Proc {
        let out = dir.join(&format!("{name}.out"));
        let err = dir.join(&format!("{name}.err"));
        if !cmd.get_envs().any(|(k, _)| k == "XDG_CACHE_HOME") {
            cmd.env("XDG_CACHE_HOME", dir.join("cache"));
        }
        cmd.stdin(Stdio::null())
            .stdout(fs::File::create(&out).expect("stdout file"))
            .stderr(fs::File::create(&err).expect("stderr file"));
        let child = cmd
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {name}: {e}"));
        children().push(child.id());
        Proc {
            child: Some(child),
            name: name.to_string(),
            out,
            err,
        }
    }

    pub fn pid(&self) -> u32 {
        self.child.as_ref().expect("running").id()
    }

    /// Send `sig` to the process if it is still ours to signal.
    pub fn signal(&self, sig: libc::c_int) {
        if let Some(c) = &self.child {
            send_signal(c.id(), sig);
        }
    }

    /// Wait up to `limit`: the exit code (None: killed by a signal), or None on timeout (or when
    /// it was already waited for).
    pub fn wait(&mut self, limit: Duration) -> Option<Option<i32>> {
        let t0 = Instant::now();
        let child = self.child.as_mut()?;
        loop {
            if let Some(st) = child.try_wait().expect("try_wait") {
                self.reaped();
                return Some(st.code());
            }
            if t0.elapsed() > limit {
                return None;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Wait up to `limit` and panic if it is still running then: the exit code (None: killed by
    /// a signal).
    pub fn wait_exit(&mut self, limit: Duration) -> Option<i32> {
        match self.wait(limit) {
            Some(code) => code,
            None => panic!("{} did not end within {limit:?}", self.name),
        }
    }

    /// Wait up to `limit` for a peer that prints one JSON object, and parse it; panic, with the
    /// logs (and those of `node`), unless it exits 0 with valid JSON.
    pub fn json(&mut self, limit: Duration, node: Option<&Proc>) -> Value {
        let code = self.wait(limit);
        let out = self.stdout();
        match (code, serde_json::from_str::<Value>(out.trim())) {
            (Some(Some(0)), Ok(v)) => v,
            (code, _) => panic!(
                "{} failed ({code:?}).\nstdout: {out}\nstderr: {}{}",
                self.name,
                self.stderr(),
                node.map_or(String::new(), |n| format!("\nnode stderr: {}", n.stderr()))
            ),
        }
    }

    pub fn stdout(&self) -> String {
        fs::read_to_string(&self.out).unwrap_or_default()
    }

    pub fn stderr(&self) -> String {
        fs::read_to_string(&self.err).unwrap_or_default()
    }

    fn reaped(&mut self) {
        if let Some(c) = self.child.take() {
            children().retain(|p| *p != c.id());
        }
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if let Some(c) = self.child.as_mut() {
            let _ = c.kill();
            let _ = c.wait();
        }
        self.reaped();
    }
}

// ------------------------------------------------------------------------------- the peers

/// The peers' Python, from `RE_GAIT_PYTHON`; panics with how to get it when unset.
pub fn python() -> PathBuf {
    match std::env::var_os("RE_GAIT_PYTHON") {
        Some(p) if !p.is_empty() => PathBuf::from(p),
        _ => panic!(
            "RE_GAIT_PYTHON is not set: this test needs the Python peers' venv; run `bash \
             tests/run_all.sh`, or RE_GAIT_PYTHON=$(bash tests/peers/setup_venv.sh | tail -n1) \
             cargo test --test {} -- --include-ignored",
            env!("CARGO_CRATE_NAME")
        ),
    }
}

/// `tests/peers/<script>` under the peers' Python, run from the repository root, with Cyclone
/// DDS on loopback (`tests/peers/cyclone_lo.xml`).
pub fn peer(script: &str) -> Command {
    let mut cmd = Command::new(python());
    cmd.arg(root().join("tests/peers").join(script))
        .current_dir(root())
        .env(
            "CYCLONEDDS_URI",
            format!("file://{ROOT}/tests/peers/cyclone_lo.xml"),
        );
    cmd
}

/// The ROS 2 venv's python wrapper (`<venv>/bin/ros-python`, made by `tests/peers/setup_ros.sh`),
/// from `RE_GAIT_ROS_PYTHON`; panics with how to get it when unset.
pub fn ros_python() -> PathBuf {
    match std::env::var_os("RE_GAIT_ROS_PYTHON") {
        Some(p) if !p.is_empty() => PathBuf::from(p),
        _ => panic!(
            "RE_GAIT_ROS_PYTHON is not set: this test needs ROS 2 (rclpy) from the venv that \
             tests/peers/setup_ros.sh makes; run `bash tests/run_all.sh`, or \
             RE_GAIT_ROS_PYTHON=$(bash tests/peers/setup_ros.sh | tail -n1) cargo test --test {} \
             -- --include-ignored",
            env!("CARGO_CRATE_NAME")
        ),
    }
}

/// `tests/peers/<script>` under ROS 2's python on `domain`, rclpy over Fast DDS, run from the
/// repository root.
pub fn rclpy_peer(script: &str, domain: u16) -> Command {
    rclpy_script(&root().join("tests/peers").join(script), domain)
}

/// The simulated robot, `sim/robot_sim.py`, under ROS 2's python on `domain` (rclpy over Fast
/// DDS on loopback, as [`rclpy_peer`]), with `args`.
pub fn robot_sim(domain: u16, args: &[&str]) -> Command {
    let mut cmd = rclpy_script(&root().join("sim/robot_sim.py"), domain);
    cmd.args(args);
    cmd
}

/// This machine's address on its default route (no packet is sent: connecting a UDP socket only
/// picks the interface), when it has one other than loopback.
pub fn network_address() -> Option<std::net::Ipv4Addr> {
    let s = UdpSocket::bind(("0.0.0.0", 0)).ok()?;
    s.connect(("192.0.2.200", 9)).ok()?;
    match s.local_addr().ok()?.ip() {
        std::net::IpAddr::V4(a) if !a.is_loopback() && !a.is_unspecified() => Some(a),
        _ => None,
    }
}

/// [`rclpy_peer`] with Fast DDS on UDP over the interface of `address` only (no loopback, no
/// shared memory), through a profile written into `dir`: what a client on another machine of
/// the robot's network sees.
pub fn rclpy_peer_over(
    script: &str,
    domain: u16,
    address: std::net::Ipv4Addr,
    dir: &TempDir,
) -> Command {
    let profile = dir.file(
        "fastdds_network.xml",
        &format!(
            r#"<?xml version="1.0" encoding="UTF-8"?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>udp_network</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList><address>{address}</address></interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="network" is_default_profile="true">
    <rtps>
      <userTransports><transport_id>udp_network</transport_id></userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
"#
        ),
    );
    let mut cmd = rclpy_peer(script, domain);
    cmd.env("FASTRTPS_DEFAULT_PROFILES_FILE", &profile)
        .env("FASTDDS_DEFAULT_PROFILES_FILE", &profile);
    cmd
}

/// A Python script under ROS 2's python on `domain`, rclpy over Fast DDS restricted to loopback
/// (`tests/peers/fastdds_lo.xml`), run from the repository root.
fn rclpy_script(script: &Path, domain: u16) -> Command {
    let mut cmd = Command::new(ros_python());
    cmd.arg(script)
        .current_dir(root())
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
        .env(
            "FASTRTPS_DEFAULT_PROFILES_FILE",
            root().join("tests/peers/fastdds_lo.xml"),
        )
        .env(
            "FASTDDS_DEFAULT_PROFILES_FILE",
            root().join("tests/peers/fastdds_lo.xml"),
        );
    cmd
}

/// Run a peer to its end; its output (panics with its stdout and stderr if it fails).
pub fn run_peer<S: AsRef<OsStr>>(script: &str, args: &[S]) -> Output {
    output_ok(peer(script).args(args), script)
}

/// Run a peer that prints one JSON object, and parse it; it must not report an `error`.
pub fn peer_json(script: &str, args: &[&str]) -> Value {
    let out = run_peer(script, args);
    let text = String::from_utf8_lossy(&out.stdout);
    let v: Value = serde_json::from_str(text.trim()).unwrap_or_else(|e| {
        panic!(
            "{script} {args:?}: {e}\nstdout: {text}\nstderr: {}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    assert!(v.get("error").is_none(), "{script} {args:?}: {v}");
    v
}

/// Pinocchio's answer (`tests/peers/pin_check.py`) to `request`, through the files
/// `<stem>_request.json` and `<stem>_response.json` in `dir`.
pub fn pin_check(request: &Value, dir: &Path, stem: &str) -> Value {
    let req = dir.join(format!("{stem}_request.json"));
    let resp = dir.join(format!("{stem}_response.json"));
    fs::write(
        &req,
        serde_json::to_string(request).expect("serialise request"),
    )
    .unwrap_or_else(|e| panic!("writing {}: {e}", req.display()));
    let _ = fs::remove_file(&resp);
    run_peer("pin_check.py", &[&req, &resp]);
    let text =
        fs::read_to_string(&resp).unwrap_or_else(|e| panic!("reading {}: {e}", resp.display()));
    serde_json::from_str(&text).expect("pin_check.py wrote invalid JSON")
}

// -------------------------------------------------------------------------------- the node

/// The domains of the node tests (tests/node_dds.rs, tests/node_walk.rs).
pub const NODE_DOMAINS: RangeInclusive<u16> = 1..=100;
/// The domains of the bag tests (tests/bag.rs).
pub const BAG_DOMAINS: RangeInclusive<u16> = 101..=200;
/// The domains of the rclpy tests (tests/node_rclpy.rs).
pub const RCLPY_DOMAINS: RangeInclusive<u16> = 201..=232;

/// A ROS_DOMAIN_ID in `range` that no test of this crate has taken and whose participant-0
/// unicast ports are free on this machine.
pub fn free_domain(range: RangeInclusive<u16>) -> u16 {
    static TAKEN: Mutex<BTreeSet<u16>> = Mutex::new(BTreeSet::new());
    let mut taken = TAKEN.lock().unwrap_or_else(PoisonError::into_inner);
    let (lo, hi) = (*range.start(), *range.end());
    for _ in 0..200 {
        let d = lo + (random() % u64::from(hi - lo + 1)) as u16;
        if taken.contains(&d) {
            continue;
        }
        let base = 7400 + 250 * u32::from(d);
        let free = [base + 10, base + 11]
            .iter()
            .all(|p| UdpSocket::bind(("0.0.0.0", *p as u16)).is_ok());
        if free {
            taken.insert(d);
            return d;
        }
    }
    panic!("no free ROS_DOMAIN_ID in {lo}..={hi}");
}

/// A params file's text with `body` (indented lines) as its `node` section.
pub fn node_params(body: &str) -> String {
    format!("re_gait:\n  ros__parameters:\n    node:\n{body}")
}

/// `re-gait node --params <params>` on `domain`, whatever RMW the environment names.
pub fn node_command(domain: u16, params: &Path) -> Command {
    let mut cmd = Command::new(BIN);
    cmd.args(["node", "--params"])
        .arg(params)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env_remove("RMW_IMPLEMENTATION");
    cmd
}

/// The actuated joints of `urdf/robo_erectus.urdf` in file order, read from the text.
pub fn urdf_joint_names() -> Vec<String> {
    let text = fs::read_to_string(checked_in_urdf("robo_erectus.urdf")).expect("urdf");
    text.lines()
        .filter(|l| l.contains("<joint ") && !l.contains("type=\"fixed\""))
        .filter_map(|l| {
            l.split("name=\"")
                .nth(1)?
                .split('"')
                .next()
                .map(String::from)
        })
        .collect()
}
