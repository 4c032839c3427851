//! The soak's 60 s version (`benches/soak.sh --duration 60`) against this build of the binary:
//! the node at 1 kHz, recording, walking the whole time with a new gait applied halfway, 1,000 bad
//! requests, a reliable subscriber stopped, continued and killed; the script's own checks decide
//! (no setpoint outside the URDF limits, no per-tick change over the velocity limit, the bag read
//! back by rosbags equal to what a subscriber received, exit 0 after SIGINT, every bad request
//! refused). The full run is `bash benches/soak.sh` (10 minutes, the release binary).
//!
//! Needs the peers' venv: `RE_GAIT_PYTHON=$(bash tests/peers/setup_venv.sh | tail -n1) cargo
//! test --test soak -- --include-ignored`.

mod common;

use common::{BIN, TempDir, python, root};
use std::fs;
use std::os::unix::process::CommandExt;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The run, and the time the script may take over it (start, optimisations, shutdown, reading
/// the bag back).
const DURATION_S: u64 = 60;
const SLACK: Duration = Duration::from_secs(240);

fn signal_group(pgid: u32, sig: libc::c_int) {
    // SAFETY: kill(2) on the process group of the script this test started; no memory is shared.
    unsafe {
        libc::kill(-(pgid as libc::pid_t), sig);
    }
}

#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn soak_for_60_s() {
    let py = python();
    let dir = TempDir::new("soak");
    let (out_path, err_path) = (dir.join("soak.out"), dir.join("soak.err"));
    let mut child = Command::new("bash")
        .arg(root().join("benches/soak.sh"))
        .args(["--duration", &DURATION_S.to_string(), "--bin", BIN])
        .current_dir(root())
        .env("RE_GAIT_PYTHON", &py)
        .stdin(Stdio::null())
        .stdout(fs::File::create(&out_path).expect("stdout file"))
        .stderr(fs::File::create(&err_path).expect("stderr file"))
        // Its own process group: on a timeout the script and everything it started are ended.
        .process_group(0)
        .spawn()
        .expect("cannot start bash benches/soak.sh");
    let pgid = child.id();
    let limit = Duration::from_secs(DURATION_S) + SLACK;
    let t0 = Instant::now();
    let status = loop {
        if let Some(st) = child.try_wait().expect("try_wait") {
            break Some(st);
        }
        if t0.elapsed() > limit {
            signal_group(pgid, libc::SIGTERM);
            std::thread::sleep(Duration::from_secs(2));
            signal_group(pgid, libc::SIGKILL);
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(200));
    };
    let stdout = fs::read_to_string(&out_path).unwrap_or_default();
    let stderr = fs::read_to_string(&err_path).unwrap_or_default();
    // The summary, for the log of a passing run too (`--nocapture` shows it).
    println!("{stdout}");
    eprintln!("{stderr}");
    let status = status.unwrap_or_else(|| panic!("the soak did not end within {limit:?}"));
    assert!(
        status.success(),
        "the soak failed ({status}):\n{stdout}\n{stderr}"
    );
    assert!(
        stdout.contains("== soak summary ==") && !stdout.contains("FAIL"),
        "no clean summary:\n{stdout}"
    );
}
