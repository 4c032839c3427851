//! The robot the params name, and the walker's check that a gait belongs to its robot: a URDF path
//! that does not exist is an error naming it (never the embedded robot of the same file name),
//! the built-in robots are named `embedded:NAME` and load from any directory, and a plan made for
//! a robot of the same name but other joints or limits is refused.

mod common;

use common::{BIN, TempDir, checked_in_urdf, root};
use re_gait::app::params::{ParamError, Params};
use re_gait::app::pipeline::{AppError, context_for, robot_for};
use re_gait::gait::walker::WalkError;
use re_gait::gait::{GaitContext, GaitPlan, KeyPoses, StandPose, Walker};
use re_gait::model::{Robot, RobotRoles};
use std::process::Command;
use std::sync::Arc;

fn params_naming(urdf: &str) -> String {
    format!("re_gait:\n  ros__parameters:\n    urdf: {urdf:?}\n")
}

/// A missing file whose name is one of the checked-in robots' is refused, naming the path.
#[test]
fn params_naming_a_missing_urdf_are_refused_with_the_path() {
    for path in [
        "/nonexistent/robo_erectus.urdf",
        "/nonexistent/re_sagittal7.urdf",
        "no/such/dir/robo_erectus.urdf",
    ] {
        let params = Params::from_yaml(&params_naming(path), "test.yaml").expect("params parse");
        let err = robot_for(&params).expect_err("a missing URDF must not load");
        assert!(matches!(err, AppError::Model { .. }), "{path}: {err:?}");
        let shown = err.to_string();
        assert!(shown.contains(path), "{path}: {shown}");
        assert!(shown.contains("cannot read URDF"), "{path}: {shown}");
        let err = context_for(&params).expect_err("nor build a context");
        assert!(err.to_string().contains(path), "{err}");
    }
}

/// `embedded:NAME` loads the built-in copies (equal to the checked-in files), from anywhere; an
/// unknown name is a params error naming the field and the known names.
#[test]
fn embedded_robots_are_named_explicitly() {
    for (value, file, name) in [
        ("embedded:robo_erectus", "robo_erectus.urdf", "robo_erectus"),
        ("embedded:re_sagittal7", "re_sagittal7.urdf", "re_sagittal7"),
        ("", "robo_erectus.urdf", "robo_erectus"),
    ] {
        let params = Params::from_yaml(&params_naming(value), "test.yaml").expect("params");
        let robot = robot_for(&params).unwrap_or_else(|e| panic!("{value:?}: {e}"));
        let file = Robot::from_urdf_file(checked_in_urdf(file)).expect("checked-in URDF");
        assert_eq!(robot.name(), name);
        assert_eq!(robot.joint_names(), file.joint_names());
        let limits = |r: &Robot| r.joints().iter().map(|j| j.limits).collect::<Vec<_>>();
        assert_eq!(limits(&robot), limits(&file));
        assert_eq!(robot.total_mass(), file.total_mass());
    }
    assert_eq!(Params::paper().urdf, "embedded:re_sagittal7");
    match Params::from_yaml(&params_naming("embedded:nao"), "test.yaml") {
        Err(ParamError::Bound {
            field,
            value,
            bound,
        }) => {
            assert_eq!(field, "urdf");
            assert!(value.contains("embedded:nao"), "{value}");
            assert!(
                bound.contains("embedded:robo_erectus") && bound.contains("embedded:re_sagittal7"),
                "{bound}"
            );
        }
        other => panic!("expected a bound error, got {other:?}"),
    }
}

/// Through the binary: one line on stderr naming the path, exit 1, nothing written.
#[test]
fn binary_refuses_params_naming_a_missing_urdf() {
    let tmp = TempDir::new("missing-urdf");
    let params = tmp.file(
        "params.yaml",
        &params_naming("/nonexistent/robo_erectus.urdf"),
    );
    let out = tmp.join("out");
    for args in [
        vec!["optimize", "--params", params.to_str().unwrap()],
        vec!["optimize", "--urdf", "/nonexistent/re_sagittal7.urdf"],
    ] {
        let run = Command::new(BIN)
            .args(&args)
            .args(["--iterations", "1", "--quiet", "--out"])
            .arg(&out)
            .current_dir(tmp.path())
            .output()
            .expect("run re-gait");
        let err = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(1), "{args:?}: {err}");
        assert_eq!(
            err.trim_end().lines().count(),
            1,
            "{args:?}: one line: {err}"
        );
        assert!(err.starts_with("re-gait: "), "{err}");
        assert!(err.contains("/nonexistent/"), "{args:?}: {err}");
        assert!(err.contains("cannot read URDF"), "{args:?}: {err}");
        assert!(
            !out.join("gait.yaml").exists(),
            "a refused run wrote output"
        );
    }
}

/// The paper preset and the export of its gait (which takes the embedded 7-link model for a
/// `re_sagittal7` gait) work from a directory without `urdf/`.
#[test]
fn paper_preset_runs_from_another_directory() {
    let tmp = TempDir::new("paper-cwd");
    assert!(!tmp.join("urdf").exists());
    let run = Command::new(BIN)
        .args([
            "optimize",
            "--preset",
            "paper",
            "--iterations",
            "1",
            "--quiet",
        ])
        .args(["--out", "out"])
        .current_dir(tmp.path())
        .output()
        .expect("run re-gait");
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let gait = std::fs::read_to_string(tmp.join("out/gait.yaml")).expect("gait.yaml");
    assert!(gait.contains("robot: re_sagittal7"), "{gait}");
    let export = Command::new(BIN)
        .args(["export", "out/gait.yaml", "--out", "again"])
        .current_dir(tmp.path())
        .output()
        .expect("run re-gait export");
    assert!(
        export.status.success(),
        "{}",
        String::from_utf8_lossy(&export.stderr)
    );
    assert!(tmp.join("again/trajectory.csv").exists());
}

/// A plan on the robot of `text`, with the default gait's initial key poses.
fn plan_for(text: &str) -> Arc<GaitPlan> {
    let robot = Arc::new(Robot::from_urdf_str(text).expect("edited URDF loads"));
    let roles = RobotRoles::default();
    let stand = StandPose::compute(&robot, &roles, &vec![0.0; robot.dof()], 0.03).expect("stand");
    let ctx = Arc::new(GaitContext::new(robot, &roles, stand).expect("context"));
    let spec = Params::default().gait;
    let key = KeyPoses::initial(&ctx, &spec).expect("initial key poses");
    Arc::new(GaitPlan::new(ctx, spec, key).expect("plan"))
}

/// `Walker::apply` compares the joints and their limits, not only the robot's name.
#[test]
fn walker_refuses_a_plan_for_other_joints_or_limits() {
    let text = std::fs::read_to_string(root().join("urdf/robo_erectus.urdf")).expect("urdf");
    let robot = Arc::new(Robot::from_urdf_str(&text).expect("urdf"));
    let roles = RobotRoles::default();
    let stand = StandPose::compute(&robot, &roles, &vec![0.0; robot.dof()], 0.03).expect("stand");
    let mut walker = Walker::standing(robot.clone(), &roles, stand);

    // The last joint of the file is head_yaw: its velocity limit 5.24 becomes 5 rad/s.
    let head_at = text.rfind("<limit ").expect("a limit");
    assert!(text[..head_at].rfind("<joint name=\"head_yaw\"") > text[..head_at].rfind("</joint>"));
    let head_end = head_at + text[head_at..].find("/>").expect("end") + 2;
    let slower = format!(
        "{}{}{}",
        &text[..head_at],
        text[head_at..head_end].replace(r#"velocity="5.24""#, r#"velocity="5""#),
        &text[head_end..]
    );
    assert_ne!(slower, text, "the edit must change the URDF");
    let renamed = text.replace(r#"name="head_yaw""#, r#"name="neck_yaw""#);
    assert_ne!(renamed, text);
    let cases = [
        (slower, &["head_yaw", "5 rad/s", "5.24 rad/s"][..]),
        (renamed, &["neck_yaw", "head_yaw"][..]),
    ];
    for (edited, parts) in cases {
        let plan = plan_for(&edited);
        assert_eq!(plan.context().robot.name(), robot.name(), "same name");
        let err = walker
            .apply(plan, false, 0.0)
            .expect_err("a plan for other joints or limits is refused");
        let WalkError::Mismatch(why) = &err else {
            panic!("expected a mismatch, got {err:?}");
        };
        for p in parts {
            assert!(why.contains(p), "{why:?} lacks {p:?}");
        }
        assert!(walker.gait().is_none(), "a refused plan is not kept");
    }
    // The same URDF loaded again (another robot value, same joints and limits) is accepted.
    walker
        .apply(plan_for(&text), false, 0.0)
        .expect("a plan for an equal robot is accepted");
    assert!(walker.gait().is_some());
}
