//! The optimiser on the real problem: feasibility of the default run, determinism, the paper
//! preset's convergence, and the binary's optimize / export / evaluate workflow.

use re_gait::app::GaitProblem;
use re_gait::app::gait_file::GaitFile;
use re_gait::app::params::Params;
use re_gait::app::pipeline::{problem_for, run_configured};
use re_gait::gait::evaluate::{Evaluation, record};
use re_gait::gait::walker::{CHECK_STEPS, check_walk};
use re_gait::model::Robot;
use re_gait::optim::{Problem, RunResult, Silent};
use std::process::{Command, Stdio};
use std::sync::Arc;

mod common;

use common::{BIN, TempDir, output_ok};

/// The problem as `re-gait optimize` builds it, with the URDF the params name read from the
/// checked-in file.
fn problem(params: &Params) -> GaitProblem {
    let mut params = params.clone();
    let rel = match params.urdf.strip_prefix("embedded:") {
        _ if params.urdf.is_empty() => "urdf/robo_erectus.urdf".to_string(),
        Some(name) => format!("urdf/{name}.urdf"),
        None => params.urdf.clone(),
    };
    params.urdf = format!("{}/{}", env!("CARGO_MANIFEST_DIR"), rel);
    problem_for(&params, None).expect("problem")
}

/// The same call as `re-gait optimize` makes (`app::pipeline::run_configured`: the eda by default,
/// PBILc for the paper preset), with the iteration count and thread count overridden.
/// The run exactly as the params configure it.
fn as_configured(params: &Params, problem: &GaitProblem) -> RunResult<Evaluation> {
    let o = &params.optimizer;
    optimise(params, problem, o.iterations, o.threads as usize)
}

fn optimise(
    params: &Params,
    problem: &GaitProblem,
    iterations: u32,
    threads: usize,
) -> RunResult<Evaluation> {
    let mut o = params.optimizer;
    o.iterations = iterations;
    o.threads = threads as u32;
    run_configured(&o, problem, o.seed, &mut Silent).expect("valid optimiser settings")
}

#[test]
fn default_optimisation_is_feasible_at_1khz() {
    let params = Params::default();
    let p = problem(&params);
    let started = std::time::Instant::now();
    let r = as_configured(&params, &p);
    eprintln!(
        "default run: {} iterations, {} evaluations, cost {} feasible {} in {:.1} s",
        params.optimizer.iterations,
        r.evaluations,
        r.best.eval.cost,
        r.best.eval.feasible,
        started.elapsed().as_secs_f64()
    );
    assert!(
        r.best.eval.feasible,
        "best is infeasible: {:?}",
        r.best.eval
    );
    assert!(r.best.eval.cost <= r.history[0].best_so_far);
    let plan = p.plan(&r.best.x).expect("best repairs");
    // The node's check before it applies a gait: the whole walk (stand, start, 4 steps, stop,
    // stand) at 1 kHz against the bounds themselves (the search kept a margin inside them).
    let walk = check_walk(&Arc::new(plan.clone()), &params.cost, CHECK_STEPS);
    assert!(
        walk.feasible,
        "the node would refuse the default gait: {:?}",
        walk.violations
    );
    let dt = 1e-3;
    let count = (2.0 * plan.spec().cycle_s() / dt).round() as usize;
    let (eval, recs) = record(&plan, p.settings(), 0.0, count, dt);
    assert_eq!(recs.len(), count, "every sample evaluated (no IK failure)");
    assert_eq!(eval.violations.ik_failures, 0);
    let joints = p.context().robot.joints();
    for r in &recs {
        let s = &r.sample;
        assert!(r.margin > 0.0, "ZMP margin {} at t = {}", r.margin, s.t);
        for (j, joint) in joints.iter().enumerate() {
            let l = &joint.limits;
            assert!(
                s.q[j] >= l.lower && s.q[j] <= l.upper,
                "{} = {} outside [{}, {}] at t = {}",
                joint.name,
                s.q[j],
                l.lower,
                l.upper,
                s.t
            );
            assert!(
                s.qd[j].abs() <= l.velocity,
                "{} speed {} over {} at t = {}",
                joint.name,
                s.qd[j],
                l.velocity,
                s.t
            );
            assert!(
                r.tau[j].abs() < 2.94,
                "{} torque {} at t = {}",
                joint.name,
                r.tau[j],
                s.t
            );
        }
    }
}

#[test]
fn same_seed_same_result_any_thread_count() {
    let params = Params::default();
    let p = problem(&params);
    let a = optimise(&params, &p, 5, 2);
    let b = optimise(&params, &p, 5, 2);
    let c = optimise(&params, &p, 5, 1);
    let bits = |r: &RunResult<Evaluation>| {
        (
            r.best.x.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            r.best.eval.cost.to_bits(),
            r.history
                .iter()
                .map(|h| {
                    (
                        h.best.to_bits(),
                        h.mean.to_bits(),
                        h.tracked_sigma.to_bits(),
                    )
                })
                .collect::<Vec<_>>(),
        )
    };
    assert_eq!(bits(&a), bits(&b), "threads 2, run twice");
    assert_eq!(bits(&a), bits(&c), "threads 2 vs 1");
    assert_eq!(a.evaluations, 1 + 5 * params.optimizer.population);
    // Another seed explores differently.
    let mut other = params.clone();
    other.optimizer.seed = 2;
    let d = optimise(&other, &p, 5, 2);
    assert_ne!(
        bits(&a).2,
        bits(&d).2,
        "seed 2 gave the same history as seed 1"
    );
}

#[test]
fn paper_preset_converges() {
    let params = Params::paper();
    let p = problem(&params);
    assert_eq!(p.dim(), 9, "7-link model: 3 leg joints at 3 key poses");
    let started = std::time::Instant::now();
    let r = as_configured(&params, &p);
    eprintln!(
        "paper run: {} evaluations, cost {} -> {}, sigma {} -> {}, {:.1} s",
        r.evaluations,
        p.evaluate(p.initial(), &mut p.scratch()).cost,
        r.best.eval.cost,
        r.history[0].tracked_sigma,
        r.history.last().unwrap().tracked_sigma,
        started.elapsed().as_secs_f64()
    );
    assert_eq!(r.history.len(), 200);
    assert_eq!(params.optimizer.population, 40);
    assert_eq!(r.evaluations, 8001);
    assert_eq!(r.history.last().unwrap().evaluations, 8001);
    let initial = p.evaluate(p.initial(), &mut p.scratch()).cost;
    let last = r.history.last().unwrap();
    assert!(
        last.best_so_far < initial,
        "cost {} did not fall below {initial}",
        last.best_so_far
    );
    assert_eq!(last.best_so_far, r.best.eval.cost);
    assert!(
        last.tracked_sigma < r.history[0].tracked_sigma,
        "sigma {} did not narrow from {}",
        last.tracked_sigma,
        r.history[0].tracked_sigma
    );
    // best_so_far never rises.
    for w in r.history.windows(2) {
        assert!(w[1].best_so_far <= w[0].best_so_far);
    }
}

fn csv_header_expected(names: &[String]) -> Vec<String> {
    let mut h: Vec<String> = [
        "t", "phase", "base_x", "base_y", "base_z", "base_qw", "base_qx", "base_qy", "base_qz",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    h.extend(names.iter().cloned());
    h.extend(["zmp_x", "zmp_y", "com_x", "com_y", "com_z"].map(String::from));
    h.extend(names.iter().map(|n| format!("tau_{n}")));
    h.extend(names.iter().map(|n| format!("cmd_{n}")));
    h
}

#[test]
fn binary_optimize_export_and_evaluate() {
    let dir = TempDir::new("opt");
    output_ok(
        Command::new(BIN)
            .args(["optimize", "--iterations", "3", "--quiet", "--out"])
            .arg(dir.path()),
        "optimize",
    );
    let gait = std::fs::read_to_string(dir.join("gait.yaml")).expect("gait.yaml");
    let file = GaitFile::from_yaml(&gait).expect("gait.yaml parses");
    assert_eq!(file.history.len(), 3);
    assert_eq!(file.optimizer.iterations, 3);

    // The URDF's joint order.
    let robot = Robot::from_urdf_file(format!(
        "{}/urdf/robo_erectus.urdf",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    let names = robot.joint_names();
    assert_eq!(names.len(), 23);
    assert_eq!(file.joint_names, names);

    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).expect("trajectory.csv");
    let mut lines = csv.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    assert_eq!(header, csv_header_expected(&names));
    assert_eq!(header.len(), 9 + 23 + 5 + 23 + 23);
    let rows: Vec<Vec<f64>> = lines
        .map(|l| {
            l.split(',')
                .map(|v| v.parse::<f64>().expect("number"))
                .collect()
        })
        .collect();
    let cycle = file.spec.cycle_s();
    let expected_rows = (2.0 * cycle / 1e-3).round() as usize;
    assert_eq!(rows.len(), expected_rows, "1 kHz over two cycles");
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r.len(), header.len(), "row {i}");
        assert!(
            (r[0] - i as f64 * 1e-3).abs() < 1e-6,
            "row {i}: t = {}",
            r[0]
        );
        assert!([0.0, 1.0, 2.0].contains(&r[1]), "row {i}: phase {}", r[1]);
        // The documented servo model: a servo of stiffness effort / 3 deg commanded `cmd_j`
        // settles at `q_j` while it delivers `tau_j`, so cmd_j - q_j = 3 deg x tau_j / effort.
        for (j, joint) in robot.joints().iter().enumerate() {
            let (q, tau, cmd) = (r[9 + j], r[9 + 23 + 5 + j], r[9 + 23 + 5 + 23 + j]);
            let k = joint.limits.effort / 3f64.to_radians();
            assert!(
                (k * (cmd - q) - tau).abs() < 1e-6,
                "row {i}, {}: servo torque {} at the command, planned {tau}",
                joint.name,
                k * (cmd - q)
            );
        }
    }
    for svg in [
        "convergence.svg",
        "probability_model.svg",
        "torques.svg",
        "zmp.svg",
    ] {
        let text = std::fs::read_to_string(dir.join(svg)).unwrap_or_else(|_| panic!("{svg}"));
        let doc = roxmltree::Document::parse(&text)
            .unwrap_or_else(|e| panic!("{svg} is not well-formed XML: {e}"));
        assert!(
            doc.root_element()
                .has_tag_name(("http://www.w3.org/2000/svg", "svg")),
            "{svg}: root {:?}",
            doc.root_element().tag_name()
        );
    }

    // Export reproduces the trajectory.
    let dir2 = TempDir::new("export");
    output_ok(
        Command::new(BIN)
            .arg("export")
            .arg(dir.join("gait.yaml"))
            .arg("--out")
            .arg(dir2.path()),
        "export",
    );
    let csv2 = std::fs::read_to_string(dir2.join("trajectory.csv")).expect("exported csv");
    assert!(
        csv == csv2,
        "export's trajectory.csv differs from optimize's"
    );

    // evaluate --describe.
    let out = Command::new(BIN)
        .args(["evaluate", "--describe"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(text.trim().lines().count(), 1, "one JSON line: {text}");
    let d: serde_json::Value = serde_json::from_str(text.trim()).expect("JSON");
    let len = |k: &str| d[k].as_array().unwrap_or_else(|| panic!("{k} array")).len();
    let p = problem(&Params::default());
    for k in ["names", "lower", "upper", "initial"] {
        assert_eq!(len(k), p.dim(), "{k}");
    }
    // Parsed exactly (std's parser; serde_json without `float_roundtrip` may be 1 ulp off).
    let initial = exact_array(text.trim(), "initial");
    assert_eq!(
        initial,
        p.initial(),
        "--describe's start differs from the in-process one"
    );

    // evaluate on stdin: same cost as in-process.
    let in_process = p.evaluate(p.initial(), &mut p.scratch());
    let line = json_array(&initial);
    let reply = evaluate_stdin(&format!("{line}\n"));
    assert!(reply.0, "evaluate failed: {}", reply.2);
    let v: serde_json::Value = serde_json::from_str(reply.1.trim()).expect("reply JSON");
    let cost = exact_number(reply.1.trim(), "cost");
    // What the binary actually scores: serde_json's parse of the line.
    let parsed: Vec<f64> = serde_json::from_str(&line).unwrap();
    let off: Vec<usize> = (0..parsed.len())
        .filter(|&i| parsed[i].to_bits() != initial[i].to_bits())
        .collect();
    let as_parsed = p.evaluate(&parsed, &mut p.scratch()).cost;
    assert_eq!(
        cost.to_bits(),
        in_process.cost.to_bits(),
        "evaluate returned {cost}, in-process {}; serde_json parses variables {off:?} of the \
         line to other doubles (the in-process cost of its parse is {as_parsed})",
        in_process.cost
    );
    assert_eq!(v["feasible"].as_bool(), Some(in_process.feasible));

    // Wrong length: non-zero exit, the message names the expected count.
    let short = json_array(&initial[..initial.len() - 1]);
    let (ok, _, err) = evaluate_stdin(&format!("{short}\n"));
    assert!(!ok, "a short vector was accepted");
    assert!(
        err.contains(&format!("expected {}", p.dim())),
        "message does not name {}: {err}",
        p.dim()
    );
    assert!(!err.contains("panicked"), "{err}");
}

fn evaluate_stdin(input: &str) -> (bool, String, String) {
    use std::io::Write;
    let mut child = Command::new(BIN)
        .arg("evaluate")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn evaluate");
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A JSON array of shortest round-trip decimals.
fn json_array(x: &[f64]) -> String {
    let parts: Vec<String> = x.iter().map(|v| format!("{v:?}")).collect();
    format!("[{}]", parts.join(","))
}

/// The numbers of `"key":[...]` in `json`, parsed with `str::parse` (correctly rounded).
fn exact_array(json: &str, key: &str) -> Vec<f64> {
    let start = json.find(&format!("\"{key}\":[")).expect("key") + key.len() + 4;
    let end = start + json[start..].find(']').expect("]");
    json[start..end]
        .split(',')
        .map(|v| v.trim().parse::<f64>().expect("number"))
        .collect()
}

/// The number after `"key":` in `json`, parsed with `str::parse`.
fn exact_number(json: &str, key: &str) -> f64 {
    let start = json.find(&format!("\"{key}\":")).expect("key") + key.len() + 3;
    let end = start + json[start..].find([',', '}']).expect("end of number");
    json[start..end].trim().parse().expect("number")
}
