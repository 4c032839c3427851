//! Bad robot descriptions are refused with an error that names the file, link or joint and the
//! rule it breaks, never with a panic. Each bad URDF is the small valid one below with one edit.

mod common;

use common::TempDir;
use re_gait::model::{Feet, ModelError, Robot, RobotRoles};

/// A valid robot: a base, a thigh on a revolute hip, a shank on a revolute knee, and a massless
/// sole frame on a fixed joint. Every bad case is this text with one targeted replacement.
const VALID: &str = r#"<?xml version="1.0"?>
<robot name="tiny">
  <link name="base">
    <inertial><origin xyz="0 0 0.05"/><mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="hip" type="revolute">
    <parent link="base"/><child link="thigh"/>
    <origin xyz="0 0 -0.02"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="3" velocity="5"/>
  </joint>
  <link name="thigh">
    <inertial><origin xyz="0 0 -0.05"/><mass value="0.5"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="knee" type="revolute">
    <parent link="thigh"/><child link="shank"/>
    <origin xyz="0 0 -0.1"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="2" effort="3" velocity="5"/>
  </joint>
  <link name="shank">
    <inertial><origin xyz="0 0 -0.05"/><mass value="0.4"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/></inertial>
    <collision><origin xyz="0 0 -0.1"/><geometry><box size="0.1 0.05 0.02"/></geometry></collision>
  </link>
  <joint name="sole_joint" type="fixed">
    <parent link="shank"/><child link="left_sole"/>
    <origin xyz="0 0 -0.11"/>
  </joint>
  <link name="left_sole"/>
</robot>
"#;

/// `VALID` with `from` replaced by `to`; `from` must occur exactly once.
fn edited(from: &str, to: &str) -> String {
    assert_eq!(
        VALID.matches(from).count(),
        1,
        "edit target {from:?} must be unique"
    );
    VALID.replacen(from, to, 1)
}

/// Insert `extra` just before `</robot>`.
fn with_extra(extra: &str) -> String {
    edited("</robot>", &format!("{extra}\n</robot>"))
}

/// Parse text that must be refused, and return the error's Display.
fn refused(text: &str) -> (ModelError, String) {
    match Robot::from_urdf_str(text) {
        Ok(r) => panic!(
            "URDF was accepted (robot '{}'), expected an error",
            r.name()
        ),
        Err(e) => {
            let shown = e.to_string();
            (e, shown)
        }
    }
}

fn assert_mentions(shown: &str, parts: &[&str]) {
    for p in parts {
        assert!(shown.contains(p), "error {shown:?} does not mention {p:?}");
    }
}

#[test]
fn the_base_urdf_is_valid() {
    let robot = Robot::from_urdf_str(VALID).expect("the base URDF of these tests must load");
    assert_eq!(robot.dof(), 2);
    assert_eq!(robot.joint_names(), ["hip", "knee"]);
    assert!((robot.total_mass() - 1.9).abs() < 1e-12);
}

#[test]
fn missing_file() {
    let dir = TempDir::new("missing");
    let path = dir.join("does_not_exist.urdf");
    let err = Robot::from_urdf_file(&path).expect_err("a missing file must be refused");
    assert!(matches!(err, ModelError::Read { .. }), "{err:?}");
    assert_mentions(
        &err.to_string(),
        &["cannot read URDF", &path.display().to_string()],
    );
}

#[test]
fn malformed_xml_from_a_string() {
    let (err, shown) = refused(&VALID[..VALID.len() / 2]);
    assert!(
        matches!(err, ModelError::Malformed { origin: None, .. }),
        "{err:?}"
    );
    assert_mentions(&shown, &["malformed URDF"]);
}

#[test]
fn malformed_xml_from_a_file_names_the_file() {
    let dir = TempDir::new("malformed");
    let path = dir.file(
        "malformed.urdf",
        "<robot name=\"x\"><link name=\"a\"></robot>",
    );
    let err = Robot::from_urdf_file(&path).expect_err("malformed XML must be refused");
    assert!(
        matches!(
            err,
            ModelError::Malformed {
                origin: Some(_),
                ..
            }
        ),
        "{err:?}"
    );
    assert_mentions(
        &err.to_string(),
        &["malformed URDF", &path.display().to_string()],
    );
}

#[test]
fn empty_text() {
    let (err, shown) = refused("");
    assert!(matches!(err, ModelError::Malformed { .. }), "{err:?}");
    assert_mentions(&shown, &["malformed URDF"]);
}

#[test]
fn a_robot_without_links() {
    // urdf-rs reads any root element as a robot; ours refuses it for having nothing in it.
    let (_, shown) = refused("<?xml version=\"1.0\"?><notarobot/>");
    assert_mentions(&shown, &["no links"]);
}

#[test]
fn a_joint_the_gait_needs_is_missing() {
    let robot = Robot::from_urdf_str(VALID).expect("valid");
    assert_eq!(robot.require_joint("knee").ok(), Some(1));
    let err = robot.require_joint("left_knee").expect_err("no such joint");
    assert!(
        matches!(err, ModelError::Missing { what: "joint", .. }),
        "{err:?}"
    );
    assert_mentions(
        &err.to_string(),
        &["lacks the joint 'left_knee'", "gait needs"],
    );
}

#[test]
fn a_link_the_gait_needs_is_missing() {
    let robot = Robot::from_urdf_str(VALID).expect("valid");
    let err = robot.require_link("right_sole").expect_err("no such link");
    assert_mentions(&err.to_string(), &["lacks the link 'right_sole'"]);
    // The feet need both soles: the right one is missing here.
    let err = Feet::find(&robot, &RobotRoles::default()).expect_err("only a left sole");
    assert_mentions(&err.to_string(), &["right_sole"]);
}

#[test]
fn zero_mass_on_a_moving_link() {
    let (err, shown) = refused(&edited(r#"<mass value="0.5"/>"#, r#"<mass value="0"/>"#));
    assert!(matches!(err, ModelError::Inertia { .. }), "{err:?}");
    // Zero mass with a non-zero inertia is refused as such; with no inertial at all, the rule
    // about massless frames applies. Both name the link.
    assert_mentions(&shown, &["'thigh'", "mass"]);
    assert!(
        shown.contains("is 0 kg") || shown.contains("must be > 0"),
        "{shown}"
    );
}

#[test]
fn a_moving_link_without_inertial() {
    let text = edited(
        r#"<inertial><origin xyz="0 0 -0.05"/><mass value="0.5"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="knee""#,
        r#"</link>
  <joint name="knee""#,
    );
    let (err, shown) = refused(&text);
    assert!(matches!(err, ModelError::Inertia { .. }), "{err:?}");
    assert_mentions(&shown, &["'thigh'", "mass must be > 0 kg", "fixed joints"]);
}

#[test]
fn negative_mass() {
    let (_, shown) = refused(&edited(r#"<mass value="0.4"/>"#, r#"<mass value="-0.4"/>"#));
    assert_mentions(&shown, &["'shank'", "mass -0.4 kg", "> 0"]);
}

#[test]
fn massless_root() {
    let (_, shown) = refused(&edited(
        r#"<inertial><origin xyz="0 0 0.05"/><mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#,
        "",
    ));
    assert_mentions(&shown, &["'base'", "root link", "mass > 0"]);
}

#[test]
fn inertia_not_positive_definite() {
    let (err, shown) = refused(&edited(
        r#"<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>"#,
        r#"<inertia ixx="0.01" ixy="0" ixz="0" iyy="-0.01" iyz="0" izz="0.01"/>"#,
    ));
    assert!(matches!(err, ModelError::Inertia { .. }), "{err:?}");
    assert_mentions(&shown, &["'base'", "not positive definite"]);
}

#[test]
fn inertia_with_large_products_is_not_positive_definite() {
    // Diagonal entries are positive, but ixy = 0.02 > sqrt(ixx iyy) makes an eigenvalue negative.
    let (_, shown) = refused(&edited(
        r#"<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>"#,
        r#"<inertia ixx="0.01" ixy="0.02" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>"#,
    ));
    assert_mentions(&shown, &["'base'", "not positive definite"]);
}

#[test]
fn inertia_breaks_the_triangle_inequality() {
    let (_, shown) = refused(&edited(
        r#"<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>"#,
        r#"<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.03"/>"#,
    ));
    assert_mentions(&shown, &["'base'", "triangle inequality"]);
}

#[test]
fn inverted_limits() {
    let (err, shown) = refused(&edited(
        r#"<limit lower="0" upper="2""#,
        r#"<limit lower="2" upper="0""#,
    ));
    assert!(
        matches!(err, ModelError::Limit { field: "lower", .. }),
        "{err:?}"
    );
    assert_mentions(
        &shown,
        &["'knee'", "inverted limits", "lower = 2", "upper = 0"],
    );
}

#[test]
fn equal_limits_are_refused_too() {
    let (_, shown) = refused(&edited(
        r#"<limit lower="0" upper="2""#,
        r#"<limit lower="1" upper="1""#,
    ));
    assert_mentions(&shown, &["'knee'", "inverted limits"]);
}

#[test]
fn zero_effort_limit() {
    let (_, shown) = refused(&edited(
        r#"upper="2" effort="3""#,
        r#"upper="2" effort="0""#,
    ));
    assert_mentions(&shown, &["'knee'", "limit effort = 0", "(0, 1000] N m"]);
}

/// The knee's `<limit>` in `VALID`.
const KNEE_LIMIT: &str = r#"<limit lower="0" upper="2" effort="3" velocity="5"/>"#;

/// `VALID` with the knee's `<limit>` attribute `field` set to `value`.
fn knee_limit(field: &str, value: &str) -> String {
    let from = format!(r#"{field}="{}""#, attr(KNEE_LIMIT, field));
    edited(
        KNEE_LIMIT,
        &KNEE_LIMIT.replacen(&from, &format!(r#"{field}="{value}""#), 1),
    )
}

fn attr<'a>(tag: &'a str, field: &str) -> &'a str {
    let start = tag.find(&format!("{field}=\"")).expect("attribute") + field.len() + 2;
    let len = tag[start..].find('"').expect("closing quote");
    &tag[start..start + len]
}

/// Each bad `<limit>` value is refused with the joint, the attribute, the value and the bound.
#[test]
fn limits_out_of_bounds_are_refused_naming_joint_field_and_bound() {
    let cases: [(&str, &str, &[&str]); 11] = [
        ("velocity", "0", &["limit velocity = 0", "(0, 100] rad/s"]),
        ("velocity", "-5", &["limit velocity = -5", "(0, 100] rad/s"]),
        ("velocity", "NaN", &["limit velocity = NaN", "finite"]),
        ("velocity", "inf", &["limit velocity = inf", "finite"]),
        (
            "velocity",
            "1e300",
            &["limit velocity = 1e300", "(0, 100] rad/s"],
        ),
        (
            "velocity",
            "100.5",
            &["limit velocity = 100.5", "(0, 100] rad/s"],
        ),
        ("effort", "NaN", &["limit effort = NaN", "(0, 1000] N m"]),
        (
            "effort",
            "1e300",
            &["limit effort = 1e300", "(0, 1000] N m"],
        ),
        ("effort", "1001", &["limit effort = 1001", "(0, 1000] N m"]),
        ("lower", "NaN", &["limit lower = NaN", "finite"]),
        ("upper", "1e300", &["limit upper = 1e300", "12.5664 rad"]),
    ];
    for (field, value, parts) in cases {
        let (err, shown) = refused(&knee_limit(field, value));
        match &err {
            ModelError::Limit {
                joint, field: f, ..
            } => {
                assert_eq!(joint, "knee", "{shown}");
                assert_eq!(*f, field, "{shown}");
            }
            other => panic!("{field}={value}: expected a limit error, got {other:?}"),
        }
        assert_mentions(&shown, &["joint 'knee'"]);
        assert_mentions(&shown, parts);
    }
}

/// The bounds themselves are accepted: the largest effort and velocity, two turns each way.
#[test]
fn limits_at_their_bounds_load() {
    let text = edited(
        KNEE_LIMIT,
        r#"<limit lower="-12.566" upper="12.566" effort="1000" velocity="100"/>"#,
    );
    let robot = Robot::from_urdf_str(&text).expect("limits at their bounds load");
    let knee = &robot.joints()[1].limits;
    assert_eq!((knee.effort, knee.velocity), (1000.0, 100.0));
    assert_eq!((knee.lower, knee.upper), (-12.566, 12.566));
}

/// `VALID` with the knee continuous and its `<limit>` replaced by `limit`.
fn continuous_knee(limit: &str) -> String {
    edited(
        r#"<joint name="knee" type="revolute">"#,
        r#"<joint name="knee" type="continuous">"#,
    )
    .replacen(KNEE_LIMIT, limit, 1)
}

/// A continuous joint has no position limits: whatever `lower`/`upper` say (here nothing, and
/// an inverted pair) it loads with infinite ones, but it still needs effort and velocity.
#[test]
fn a_continuous_joint_loads_without_position_limits() {
    for limit in [
        r#"<limit effort="3" velocity="5"/>"#,
        r#"<limit lower="2" upper="-2" effort="3" velocity="5"/>"#,
    ] {
        let robot = Robot::from_urdf_str(&continuous_knee(limit)).expect("continuous loads");
        let knee = &robot.joints()[1];
        assert_eq!(knee.name, "knee");
        assert_eq!(knee.limits.lower, f64::NEG_INFINITY);
        assert_eq!(knee.limits.upper, f64::INFINITY);
        assert_eq!((knee.limits.effort, knee.limits.velocity), (3.0, 5.0));
    }
    for (limit, field, shown_value) in [
        (
            r#"<limit effort="3" velocity="1e300"/>"#,
            "velocity",
            "velocity = 1e300",
        ),
        // No <limit> at all: nothing bounds the joint's speed.
        ("", "velocity", "velocity = 0"),
        (
            r#"<limit effort="NaN" velocity="5"/>"#,
            "effort",
            "effort = NaN",
        ),
    ] {
        let (err, shown) = refused(&continuous_knee(limit));
        assert!(
            matches!(&err, ModelError::Limit { field: f, .. } if *f == field),
            "{err:?}"
        );
        assert_mentions(&shown, &["'knee'", shown_value]);
    }
}

#[test]
fn zero_axis() {
    let (_, shown) = refused(&edited(
        r#"<origin xyz="0 0 -0.1"/><axis xyz="0 1 0"/>"#,
        r#"<origin xyz="0 0 -0.1"/><axis xyz="0 0 0"/>"#,
    ));
    assert_mentions(&shown, &["'knee'", "axis"]);
}

#[test]
fn unsupported_joint_type() {
    let (_, shown) = refused(&edited(
        r#"<joint name="knee" type="revolute">"#,
        r#"<joint name="knee" type="prismatic">"#,
    ));
    assert_mentions(&shown, &["'knee'", "not supported"]);
}

#[test]
fn two_roots() {
    let extra = r#"<link name="stray">
    <inertial><mass value="0.1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>"#;
    let (err, shown) = refused(&with_extra(extra));
    assert!(matches!(err, ModelError::Structure(_)), "{err:?}");
    assert_mentions(&shown, &["exactly one root", "found 2", "base", "stray"]);
}

#[test]
fn a_link_with_two_parents() {
    let extra = r#"<joint name="second_parent" type="fixed">
    <parent link="base"/><child link="shank"/>
  </joint>"#;
    let (err, shown) = refused(&with_extra(extra));
    assert!(matches!(err, ModelError::Structure(_)), "{err:?}");
    assert_mentions(&shown, &["'shank'", "more than one parent"]);
}

#[test]
fn a_cycle_through_the_root() {
    // The base becomes the child of its own descendant: no link is left without a parent.
    let extra = r#"<joint name="loop" type="fixed">
    <parent link="left_sole"/><child link="base"/>
  </joint>"#;
    let (_, shown) = refused(&with_extra(extra));
    assert_mentions(&shown, &["exactly one root", "found 0"]);
}

#[test]
fn a_detached_cycle() {
    // Two links that carry each other hang nowhere: one root, but not one connected tree.
    let extra = r#"<link name="a"><inertial><mass value="0.1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <link name="b"><inertial><mass value="0.1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <joint name="a_to_b" type="fixed"><parent link="a"/><child link="b"/></joint>
  <joint name="b_to_a" type="fixed"><parent link="b"/><child link="a"/></joint>"#;
    let (_, shown) = refused(&with_extra(extra));
    assert_mentions(&shown, &["cycle"]);
}

#[test]
fn a_joint_naming_a_link_that_does_not_exist() {
    let (_, shown) = refused(&edited(
        r#"<parent link="shank"/><child link="left_sole"/>"#,
        r#"<parent link="shin"/><child link="left_sole"/>"#,
    ));
    assert_mentions(&shown, &["'sole_joint'", "'shin'", "does not exist"]);
}

#[test]
fn two_links_with_one_name() {
    let extra = r#"<link name="thigh"/>"#;
    let (_, shown) = refused(&with_extra(extra));
    assert_mentions(&shown, &["share a name"]);
}

#[test]
fn a_foot_without_a_collision_box() {
    let text = edited(
        r#"<collision><origin xyz="0 0 -0.1"/><geometry><box size="0.1 0.05 0.02"/></geometry></collision>"#,
        "",
    );
    let text = text.replace(
        "</robot>",
        r#"<joint name="right_sole_joint" type="fixed">
    <parent link="base"/><child link="right_sole"/><origin xyz="0 -0.1 -0.3"/>
  </joint>
  <link name="right_sole"/>
</robot>"#,
    );
    let robot = Robot::from_urdf_str(&text).expect("valid without the box");
    let err = Feet::find(&robot, &RobotRoles::default()).expect_err("the left foot has no box");
    assert!(matches!(err, ModelError::NoSole { .. }), "{err:?}");
    assert_mentions(&err.to_string(), &["'shank'", "no box collision geometry"]);
}

// Non-finite numbers in poses and geometry: refused, since a NaN would spread through every
// kinematic and dynamic result.

#[test]
fn non_finite_joint_origin() {
    let (_, shown) = refused(&edited(
        r#"<origin xyz="0 0 -0.1"/><axis xyz="0 1 0"/>"#,
        r#"<origin xyz="nan 0 -0.1"/><axis xyz="0 1 0"/>"#,
    ));
    assert_mentions(&shown, &["'knee'", "origin"]);
}

#[test]
fn infinite_joint_rotation() {
    let (_, shown) = refused(&edited(
        r#"<origin xyz="0 0 -0.1"/><axis xyz="0 1 0"/>"#,
        r#"<origin xyz="0 0 -0.1" rpy="inf 0 0"/><axis xyz="0 1 0"/>"#,
    ));
    assert_mentions(&shown, &["'knee'", "origin"]);
}

#[test]
fn non_finite_centre_of_mass() {
    let (_, shown) = refused(&edited(
        r#"<inertial><origin xyz="0 0 0.05"/>"#,
        r#"<inertial><origin xyz="0 NaN 0.05"/>"#,
    ));
    assert_mentions(&shown, &["'base'", "origin"]);
}

#[test]
fn bad_box_size() {
    let (_, shown) = refused(&edited(
        r#"<box size="0.1 0.05 0.02"/>"#,
        r#"<box size="0.1 -0.05 nan"/>"#,
    ));
    assert_mentions(&shown, &["'shank'", "box"]);
}
