//! The robot's roles are data: a copy of `urdf/robo_erectus.urdf` with other joint and link names
//! (`l_hip_yaw`, `r_ank_roll`, `l_foot_sole`) and mesh collisions on the feet, described by a
//! `robot` section, walks the same gait as the original with the default roles, cost bit for bit;
//! a role that does not fit the URDF is refused with an error naming it.

use re_gait::app::gait_file::GaitFile;
use re_gait::app::params::Params;
use re_gait::app::pipeline::{context_for, problem_for, run_configured};
use re_gait::gait::KeyPoses;
use re_gait::model::{Robot, RobotRoles, Side};
use re_gait::optim::{Problem, Silent};
use std::process::Command;

mod common;

use common::{BIN, TempDir, checked_in_urdf, output_ok};

/// A joint or link name of the team's URDF for one of `robo_erectus.urdf`: the side prefixes
/// shortened, the ankle roll joints and the soles named otherwise.
fn renamed(name: &str) -> String {
    let special = [
        ("left_sole", "l_foot_sole"),
        ("right_sole", "r_foot_sole"),
        ("left_ankle_roll", "l_ank_roll"),
        ("right_ankle_roll", "r_ank_roll"),
    ];
    if let Some((_, to)) = special.iter().find(|(from, _)| *from == name) {
        return to.to_string();
    }
    if let Some(rest) = name.strip_prefix("left_") {
        format!("l_{rest}")
    } else if let Some(rest) = name.strip_prefix("right_") {
        format!("r_{rest}")
    } else {
        name.to_string()
    }
}

/// The checked-in URDF with every joint and link renamed by [`renamed`] and each foot's
/// collision box replaced by a mesh (the loader does not open meshes, so the file need not exist).
fn team_urdf() -> String {
    let text = std::fs::read_to_string(checked_in_urdf("robo_erectus.urdf")).expect("urdf");
    let mut out = String::new();
    let mut rest = text.as_str();
    // Every quoted name: `name="..."`, `link="..."`.
    while let Some(at) = rest.find('"') {
        out.push_str(&rest[..=at]);
        rest = &rest[at + 1..];
        let end = rest.find('"').expect("closing quote");
        out.push_str(&renamed(&rest[..end]));
        out.push('"');
        rest = &rest[end + 1..];
    }
    out.push_str(rest);
    for foot in ["l_foot", "r_foot"] {
        let start = out
            .find(&format!("<link name=\"{foot}\">"))
            .expect("foot link");
        let len = out[start..].find("</link>").expect("end of the foot link");
        let link = out[start..start + len].to_string();
        let c = link.find("<collision>").expect("foot collision");
        let (head, collision) = link.split_at(c);
        assert_eq!(collision.matches("<box ").count(), 1, "{collision}");
        let b = collision.find("<box ").expect("box");
        let b_end = b + collision[b..].find("/>").expect("end of box") + 2;
        let meshed = format!(
            "{head}{}<mesh filename=\"package://team_robot/meshes/{foot}.stl\"/>{}",
            &collision[..b],
            &collision[b_end..]
        );
        out.replace_range(start..start + len, &meshed);
    }
    assert!(!out.contains("\"left_") && !out.contains("\"right_"));
    assert_eq!(out.matches("<mesh ").count(), 2);
    out
}

/// The `robot` section of the team's params file: the default roles renamed, and the sole
/// rectangle of the feet's former boxes (13 x 8 cm, centred 1 cm ahead of the sole frame).
fn robot_section() -> String {
    let d = RobotRoles::default();
    let leg = |l: &[Option<String>; 6]| {
        l.iter()
            .map(|j| renamed(j.as_deref().expect("a full leg")))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mirror: String = d
        .mirror
        .iter()
        .map(|[a, b]| format!("        - [{}, {}]\n", renamed(a), renamed(b)))
        .collect();
    format!(
        "    robot:\n      left_leg: [{}]\n      right_leg: [{}]\n      left_sole: l_foot_sole\n      \
         right_sole: r_foot_sole\n      mirror:\n{mirror}      left_arm_swing: l_shoulder_pitch\n      \
         right_arm_swing: r_shoulder_pitch\n      sole_rectangle: {{length_m: 0.13, width_m: 0.08, \
         center_m: [0.01, 0.0]}}\n",
        leg(&d.left_leg),
        leg(&d.right_leg),
    )
}

/// A params file for the URDF at `urdf`, with `robot` (a section's text) and `extra` lines.
fn params_text(urdf: &std::path::Path, robot: &str, extra: &str) -> String {
    format!(
        "re_gait:\n  ros__parameters:\n    urdf: {:?}\n{robot}{extra}",
        urdf.display().to_string()
    )
}

/// The team's URDF and its params, parsed as the program reads them.
fn team(dir: &TempDir) -> Params {
    let urdf = dir.file("team.urdf", &team_urdf());
    Params::from_yaml(&params_text(&urdf, &robot_section(), ""), "team params").expect("parses")
}

/// The original with the default roles.
fn original() -> Params {
    Params {
        urdf: checked_in_urdf("robo_erectus.urdf").display().to_string(),
        ..Params::default()
    }
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn the_team_urdf_walks_the_same_gait_bit_for_bit() {
    let dir = TempDir::new("same_gait");
    let team = team(&dir);
    let original = original();
    assert!(original.robot.is_none() && team.robot.is_some());

    let (a, b) = (
        context_for(&original).expect("original"),
        context_for(&team).expect("team"),
    );
    assert_eq!(b.robot.joint_names()[0], "l_hip_yaw");
    for s in Side::BOTH {
        assert_eq!(a.leg_joints(s), b.leg_joints(s), "{s:?}");
        let (fa, fb) = (a.feet.get(s), b.feet.get(s));
        assert_eq!(
            fa.corners_in_sole.map(|c| bits(c.as_slice())),
            fb.corners_in_sole.map(|c| bits(c.as_slice())),
            "{s:?} sole corners"
        );
    }
    assert_eq!(a.mirror, b.mirror);
    assert_eq!(a.arm_pitch, b.arm_pitch);
    assert_eq!(bits(&a.stand.q), bits(&b.stand.q));
    let spec = original.gait;
    let (ka, kb) = (
        KeyPoses::initial(&a, &spec).expect("original key poses"),
        KeyPoses::initial(&b, &spec).expect("team key poses"),
    );
    for k in 0..3 {
        assert_eq!(bits(&ka.poses[k]), bits(&kb.poses[k]), "key pose {k}");
    }

    let (pa, pb) = (
        problem_for(&original, None).expect("original problem"),
        problem_for(&team, None).expect("team problem"),
    );
    assert_eq!(bits(pa.initial()), bits(pb.initial()));
    let mut o = original.optimizer;
    o.iterations = 5;
    o.threads = 1;
    o.seed = 7;
    let ra = run_configured(&o, &pa, o.seed, &mut Silent).expect("original run");
    let rb = run_configured(&o, &pb, o.seed, &mut Silent).expect("team run");
    assert!(ra.best.eval.cost.is_finite());
    assert_eq!(ra.best.eval.cost.to_bits(), rb.best.eval.cost.to_bits());
    assert_eq!(ra.best.eval.feasible, rb.best.eval.feasible);
    assert_eq!(bits(&ra.best.x), bits(&rb.best.x));
    assert_eq!(ra.evaluations, rb.evaluations);
    let history = |r: &re_gait::optim::RunResult<_>| -> Vec<u64> {
        r.history.iter().map(|h| h.best.to_bits()).collect()
    };
    assert_eq!(history(&ra), history(&rb));
}

/// The error of building the team's context with `edit` applied to its params text.
fn refusal(dir: &TempDir, edit: impl Fn(String) -> String) -> String {
    let urdf = dir.file("team.urdf", &team_urdf());
    let text = edit(params_text(&urdf, &robot_section(), ""));
    let params = Params::from_yaml(&text, "team params").expect("parses");
    context_for(&params)
        .expect_err("a role that does not fit")
        .to_string()
}

fn assert_mentions(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "{p:?} is not in: {msg}");
    }
}

#[test]
fn a_role_that_does_not_fit_the_urdf_is_named() {
    let dir = TempDir::new("refused");
    let e = refusal(&dir, |t| t.replacen(", l_knee,", ", l_knie,", 1));
    assert_mentions(&e, &["robot.left_leg[3]", "'l_knie'", "not in the URDF"]);

    let e = refusal(&dir, |t| {
        t.replace(
            "- [l_elbow_yaw, r_elbow_yaw]",
            "- [l_elbow_yaw, r_elbow_yw]",
        )
    });
    assert_mentions(
        &e,
        &["robot.mirror[8][1]", "'r_elbow_yw'", "not in the URDF"],
    );

    let e = refusal(&dir, |t| {
        t.replace("right_sole: r_foot_sole", "right_sole: r_sole")
    });
    assert_mentions(
        &e,
        &["robot.right_sole", "link 'r_sole'", "not in the URDF"],
    );

    let e = refusal(&dir, |t| {
        let start = t.find("      sole_rectangle").expect("rectangle");
        t[..start].to_string()
    });
    assert_mentions(
        &e,
        &[
            "foot link 'l_foot'",
            "'l_foot_sole'",
            "robot.sole_rectangle",
        ],
    );

    // A leg that is not the chain from the root to its sole, and legs the mirror does not pair.
    let e = refusal(&dir, |t| {
        t.replacen("l_hip_roll, l_hip_pitch", "l_hip_pitch, l_hip_roll", 1)
    });
    assert_mentions(
        &e,
        &["robot.left_leg:", "l_foot_sole", "l_hip_roll, l_hip_pitch"],
    );
    let e = refusal(&dir, |t| t.replace("        - [l_knee, r_knee]\n", ""));
    assert_mentions(&e, &["robot.mirror:", "knee", "'l_knee'", "'r_knee'"]);
    let e = refusal(&dir, |t| {
        t.replace(
            "- [l_knee, r_knee]",
            "- [l_knee, r_knee]\n        - [r_knee, head_yaw]",
        )
    });
    assert_mentions(
        &e,
        &[
            "robot.mirror[",
            "'r_knee' is already paired in robot.mirror[3]",
        ],
    );

    // Without a robot section the team's URDF is read by the checked-in names, which it lacks.
    let urdf = dir.file("team.urdf", &team_urdf());
    let params = Params::from_yaml(&params_text(&urdf, "", ""), "no roles").expect("parses");
    let e = context_for(&params).expect_err("no left_sole").to_string();
    assert_mentions(&e, &["robot.left_sole", "'left_sole'"]);
}

#[test]
fn the_robot_section_is_validated_and_written_back() {
    let dir = TempDir::new("schema");
    let team = team(&dir);
    let back = Params::from_yaml(&team.to_yaml().expect("yaml"), "written").expect("reads back");
    assert_eq!(back, team);
    assert!(!Params::default().to_yaml().expect("yaml").contains("robot"));
    // Keys a section leaves out take robo_erectus.urdf's names.
    let p = Params::from_yaml(
        "re_gait:\n  ros__parameters:\n    robot: {left_sole: l_foot_sole}\n",
        "partial",
    )
    .expect("parses");
    let r = p.robot.expect("a section");
    assert_eq!(r.left_sole, "l_foot_sole");
    assert_eq!(r.right_leg, RobotRoles::default().right_leg);
    for (text, field) in [
        (
            "robot: {sole_rectangle: {length_m: 0, width_m: 0.08, center_m: [0, 0]}}",
            "robot.sole_rectangle.length_m",
        ),
        (
            "robot: {left_leg: [a, b, '', d, e, f]}",
            "robot.left_leg[2]",
        ),
        ("robot: {lef_sole: x}", "lef_sole"),
        ("robot: {left_leg: [a, b, c]}", "left_leg"),
    ] {
        let e = Params::from_yaml(
            &format!("re_gait:\n  ros__parameters:\n    {text}\n"),
            "bad",
        )
        .expect_err(text)
        .to_string();
        assert!(e.contains(field), "{text}: {e}");
    }
}

#[test]
fn a_planar_leg_has_empty_slots() {
    // The paper's 7-link model has no hip yaw, hip roll or ankle roll: its conventional roles
    // leave those slots empty, and the gait has no lateral balance.
    let r7 = Robot::from_urdf_file(checked_in_urdf("re_sagittal7.urdf")).expect("urdf");
    let roles = RobotRoles::conventional(&r7);
    let names: Vec<Option<&str>> = roles.left_leg.iter().map(|j| j.as_deref()).collect();
    assert_eq!(
        names,
        [
            None,
            None,
            Some("left_hip_pitch"),
            Some("left_knee"),
            Some("left_ankle_pitch"),
            None
        ]
    );
    roles.check(&r7).expect("fits");
    let ctx = context_for(&Params::paper()).expect("paper context");
    assert!(!ctx.lateral);
    assert_eq!(ctx.leg_joints(Side::Left).len(), 3);
}

#[test]
fn the_binary_optimises_the_team_robot() {
    let dir = TempDir::new("binary");
    let urdf = dir.file("team.urdf", &team_urdf());
    let params = dir.file(
        "team.yaml",
        &params_text(&urdf, &robot_section(), "    optimizer: {threads: 1}\n"),
    );
    let out = dir.join("out");
    output_ok(
        Command::new(BIN)
            .arg("optimize")
            .arg("--params")
            .arg(&params)
            .args(["--iterations", "2", "--quiet", "--out"])
            .arg(&out),
        "optimize with the team's URDF",
    );
    let text = std::fs::read_to_string(out.join("gait.yaml")).expect("gait.yaml");
    let file = GaitFile::from_yaml(&text).expect("gait file");
    assert_eq!(file.optimizer.iterations, 2);
    assert!(file.evaluation.cost.is_finite());
    for k in &file.key_poses {
        assert!(k.joints.contains_key("l_ank_roll"), "{:?}", k.joints.keys());
    }
    for f in ["trajectory.csv", "walk.csv", "animation.svg"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let svg = std::fs::read_to_string(out.join("animation.svg")).expect("animation");
    assert!(svg.contains("id=\"side-sole-left\""), "the soles are drawn");
}

#[test]
fn the_commented_robot_section_of_the_example_is_the_default() {
    let text = std::fs::read_to_string(common::root().join("params/robo_erectus.yaml"))
        .expect("params/robo_erectus.yaml");
    let section: String = text
        .lines()
        .skip_while(|l| !l.starts_with("    # robot:"))
        .take_while(|l| l.starts_with("    # "))
        .map(|l| format!("    {}\n", &l["    # ".len()..]))
        .filter(|l| !l.trim_start().starts_with('#'))
        .collect();
    assert!(section.contains("sole_rectangle"), "{section}");
    let p = Params::from_yaml(
        &format!("re_gait:\n  ros__parameters:\n{section}"),
        "the commented section",
    )
    .expect("parses");
    assert_eq!(p.robot, Some(RobotRoles::default()));
}
