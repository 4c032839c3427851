//! Physics check of the default gait: `re-gait optimize --step-length L` (default iterations),
//! then `tests/peers/mujoco_walk.py` replays its `walk.csv` (stand, weight shift, 10 steps, stop,
//! stand; the servo commands the node would stream, its `cmd_<joint>` columns) on
//! `urdf/robo_erectus.urdf` in MuJoCo: free-floating base, box collision geometry, a
//! floor with friction 1, position servos of a digital hobby servo (kp = 2.94 N m / 3 deg,
//! kv = 2.94 N m / 5.24 rad/s, force limited to the URDF's 2.94 N m). See the script's docstring
//! for every modelling choice.
//!
//! The pass rule (issue 5): no fall (torso tilt < 30 deg, pelvis above 70 % of its standing
//! height), forward progress >= 0.7 x L x 10 steps, at least 10 touchdowns, and the simulator's
//! centre of pressure inside the planned support (the stance foot's sole in single support, both
//! soles in double support) at every millisecond. The figures are printed whether it passes or not.
//!
//! One test per step length, so a failure names its length and one can be run alone
//! (`cargo test --test simulate step_0_04`); they take a lock and run one at a time, because the
//! optimiser already uses every core of a 2-core machine and parallel runs would only contend.
//!
//! Needs the peers' venv: `RE_GAIT_PYTHON=$(bash tests/peers/setup_venv.sh | tail -n1) cargo
//! test --test simulate -- --nocapture`.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;

const STEPS: f64 = 10.0;
const PROGRESS_RATIO: f64 = 0.7;
const COP_TOLERANCE_M: f64 = 0.0;

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

fn python() -> PathBuf {
    match std::env::var_os("RE_GAIT_PYTHON") {
        Some(p) if !p.is_empty() => PathBuf::from(p),
        _ => panic!(
            "RE_GAIT_PYTHON is not set: the simulator test needs the MuJoCo peer's venv; run \
             RE_GAIT_PYTHON=$(bash tests/peers/setup_venv.sh | tail -n1) cargo test --test simulate"
        ),
    }
}

fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn simulate(step_length: f64) {
    let py = python();
    let _guard = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = std::env::temp_dir().join(format!(
        "re_gait_simulate_{}_{}",
        std::process::id(),
        (step_length * 1000.0).round() as u32
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();

    let out = Command::new(env!("CARGO_BIN_EXE_re-gait"))
        .arg("optimize")
        .arg("--step-length")
        .arg(step_length.to_string())
        .arg("--out")
        .arg(&dir)
        .arg("--quiet")
        .current_dir(repo())
        .output()
        .expect("run re-gait optimize");
    assert!(
        out.status.success(),
        "re-gait optimize --step-length {step_length} failed: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let walk = dir.join("walk.csv");
    assert!(
        walk.exists(),
        "re-gait optimize wrote no {}",
        walk.display()
    );

    let json = dir.join("simulation.json");
    let out = Command::new(&py)
        .arg(repo().join("tests/peers/mujoco_walk.py"))
        .arg(&walk)
        .arg(repo().join("urdf/robo_erectus.urdf"))
        .arg("--json")
        .arg(&json)
        .arg("--step-length")
        .arg(step_length.to_string())
        .arg("--trace")
        .arg(dir.join("simulation_trace.csv"))
        .output()
        .unwrap_or_else(|e| panic!("run {}: {e}", py.display()));
    assert!(
        out.status.success(),
        "mujoco_walk.py failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s: Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let f = |k: &str| s[k].as_f64().unwrap_or(f64::NAN);

    let progress = f("progress_m");
    let need = PROGRESS_RATIO * step_length * STEPS;
    let margin = f("worst_cop_margin_m");
    let steps = s["steps"].as_u64().unwrap_or(0);
    let fell = s["fell"].as_bool().unwrap_or(true);
    let figures = format!(
        "simulate step {step_length:.3} m: fell {fell}{}, progress {progress:.3} m (need {need:.3}, \
         planned {:.3}), speed {:.3} m/s, lateral drift {:.3} m, worst tilt {:.1} deg at {:.3} s, \
         lowest pelvis {:.0} % of standing, touchdowns {steps}, worst CoP margin {:.1} mm at {:.3} s \
         (phase {}), swing foot landed up to {} ms early carrying up to {:.0} N, stance slip {:.1} mm, \
         saturated servo-ms {}, self-contacts {}; files in {}",
        if fell {
            format!(" at {:.3} s ({})", f("fall_time_s"), s["fall_reason"])
        } else {
            String::new()
        },
        f("planned_progress_m"),
        f("speed_m_per_s"),
        f("lateral_drift_m"),
        f("worst_tilt_deg"),
        f("worst_tilt_time_s"),
        100.0 * f("min_height_ratio"),
        1000.0 * margin,
        f("worst_cop_margin_time_s"),
        s["worst_cop_margin_phase"],
        s["worst_early_touchdown_ms"],
        f("max_swing_foot_load_N"),
        1000.0 * f("max_stance_slip_m"),
        s["saturated_ms"],
        s["self_contact_pairs_ms"],
        dir.display(),
    );
    println!("{figures}");
    // Also kept for tests/run_all.sh, which prints them after the run (cargo captures the
    // output of tests that pass).
    let log = Path::new(env!("CARGO_TARGET_TMPDIR")).join("simulate-figures.txt");
    if let Ok(mut f) = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&log)
    {
        use std::io::Write;
        let _ = writeln!(f, "{figures}");
    }

    let mut failures = Vec::new();
    if fell {
        failures.push(format!(
            "fell at {} s ({})",
            s["fall_time_s"], s["fall_reason"]
        ));
    }
    if progress.is_nan() || progress < need {
        failures.push(format!("progress {progress:.3} m < {need:.3} m"));
    }
    if (steps as f64) < STEPS {
        failures.push(format!("{steps} touchdowns < {STEPS}"));
    }
    if margin.is_nan() || margin < -COP_TOLERANCE_M {
        failures.push(format!(
            "CoP {:.1} mm outside the stance foot at t = {} s",
            -1000.0 * margin,
            s["worst_cop_margin_time_s"]
        ));
    }
    assert!(
        failures.is_empty(),
        "step length {step_length} m fails the simulator's pass rule: {}",
        failures.join("; ")
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn step_0_02_walks_in_mujoco() {
    simulate(0.02);
}

#[test]
fn step_0_04_walks_in_mujoco() {
    simulate(0.04);
}

#[test]
fn step_0_06_walks_in_mujoco() {
    simulate(0.06);
}
