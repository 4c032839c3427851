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
//! test --test simulate -- --include-ignored --nocapture` (a plain `cargo test` ignores them).

mod common;

use common::{BIN, TempDir, checked_in_urdf, output_ok, python, root, run_peer, serial};
use serde_json::Value;
use std::path::Path;
use std::process::Command;

const STEPS: f64 = 10.0;
const PROGRESS_RATIO: f64 = 0.7;
const COP_TOLERANCE_M: f64 = 0.0;

fn simulate(step_length: f64) {
    python(); // before the lock: without the peers, fail at once
    let _guard = serial();
    let tmp = TempDir::new(&((step_length * 1000.0).round() as u32).to_string());
    let dir = tmp.path();

    output_ok(
        Command::new(BIN)
            .arg("optimize")
            .arg("--step-length")
            .arg(step_length.to_string())
            .arg("--out")
            .arg(dir)
            .arg("--quiet")
            .current_dir(root()),
        &format!("re-gait optimize --step-length {step_length}"),
    );
    let walk = dir.join("walk.csv");
    assert!(
        walk.exists(),
        "re-gait optimize wrote no {}",
        walk.display()
    );

    let json = dir.join("simulation.json");
    run_peer(
        "mujoco_walk.py",
        &[
            walk.as_os_str(),
            checked_in_urdf("robo_erectus.urdf").as_os_str(),
            "--json".as_ref(),
            json.as_os_str(),
            "--step-length".as_ref(),
            step_length.to_string().as_ref(),
            "--trace".as_ref(),
            dir.join("simulation_trace.csv").as_os_str(),
        ],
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
}

#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn step_0_02_walks_in_mujoco() {
    simulate(0.02);
}

#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn step_0_04_walks_in_mujoco() {
    simulate(0.04);
}

#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn step_0_06_walks_in_mujoco() {
    simulate(0.06);
}
