//! Cross-check of the robot model against Pinocchio, an independent rigid-body library, on both
//! checked-in URDFs. For each URDF, `STATES` random states (joint positions uniform within the
//! limits, velocities, accelerations, a random base pose, twist and acceleration, and one or two
//! random external wrenches on the soles) go to `tests/peers/pin_check.py` in one request file;
//! the centre of mass, the sole poses, the joint torques, the base wrench, the ground wrench and
//! the ZMP that come back must match ours to `TOLERANCE`, relative to the value's size or absolute
//! (m, N, N m) where the value is below 1.
//!
//! The Python side runs in the peers' venv: set `RE_GAIT_PYTHON` to its interpreter, e.g.
//!
//! ```text
//! RE_GAIT_PYTHON="$(tests/peers/setup_venv.sh | tail -n1)" cargo test --test pinocchio -- --include-ignored
//! ```
//!
//! (a plain `cargo test` ignores these tests).

mod common;

use common::{checked_in_urdf, pin_check};
use nalgebra::{Point3, UnitQuaternion, Vector3};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use re_gait::model::{
    BaseState, ExternalWrench, GRAVITY, JointState, Motion, Placement, Robot, Wrench,
    zmp_from_wrench,
};
use serde_json::{Value, json};
use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::Path;

const STATES: usize = 128;
/// Fewest states whose ZMP is compared (those where the floor pushes up with at least
/// `MIN_LIFT` of the weight; elsewhere the ZMP is undefined or ill-conditioned).
const MIN_ZMP_STATES: usize = 100;
const MIN_LIFT: f64 = 0.1;
const TOLERANCE: f64 = 1e-6;
const SOLES: [&str; 2] = ["left_sole", "right_sole"];

/// One random state, in our types.
struct Case {
    base: BaseState,
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
    external: Vec<ExternalWrench>,
}

fn uniform3(scale: f64, rng: &mut StdRng) -> Vector3<f64> {
    Vector3::from_fn(|_, _| rng.random_range(-scale..scale))
}

fn random_case(robot: &Robot, soles: &[usize; 2], rng: &mut StdRng) -> Case {
    let n = robot.dof();
    let q: Vec<f64> = robot
        .joints()
        .iter()
        .map(|j| {
            let (lo, hi) = (j.limits.lower, j.limits.upper);
            if lo.is_finite() && hi.is_finite() {
                rng.random_range(lo..hi)
            } else {
                rng.random_range(-PI..PI) // a continuous joint
            }
        })
        .collect();
    let qd = (0..n).map(|_| rng.random_range(-3.0..3.0)).collect();
    let qdd = (0..n).map(|_| rng.random_range(-10.0..10.0)).collect();
    let axis = uniform3(1.0, rng).normalize();
    let rot = UnitQuaternion::from_scaled_axis(axis * rng.random_range(-3.1..3.1));
    let pose = Placement {
        rot: *rot.to_rotation_matrix().matrix(),
        pos: Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(0.2..1.0),
        ),
    };
    let base = BaseState {
        pose,
        twist: Motion::new(uniform3(1.5, rng), uniform3(1.5, rng)),
        accel: Motion::new(uniform3(4.0, rng), uniform3(3.0, rng)),
    };
    // A push on the left sole, and on the right one half of the time: a force and a moment about
    // a point near the sole, given about the world origin as the interface wants.
    let mut ws = robot.workspace();
    robot.forward_kinematics(&mut ws, &base.pose, &q);
    let count = if rng.random_bool(0.5) { 2 } else { 1 };
    let external = soles[..count]
        .iter()
        .map(|&link| {
            let at = ws.link_placement(link).pos + uniform3(0.05, rng);
            let force = uniform3(30.0, rng);
            let moment = uniform3(3.0, rng) + at.cross(&force);
            ExternalWrench {
                link,
                wrench: Wrench::new(moment, force),
            }
        })
        .collect();
    Case {
        base,
        q,
        qd,
        qdd,
        external,
    }
}

fn names_to(robot: &Robot, values: &[f64]) -> Value {
    let map: serde_json::Map<String, Value> = robot
        .joint_names()
        .into_iter()
        .zip(values)
        .map(|(name, v)| (name, json!(v)))
        .collect();
    Value::Object(map)
}

fn motion_json(m: &Motion) -> Value {
    // Pinocchio's spatial vectors put the linear part first.
    json!([
        m.linear.x,
        m.linear.y,
        m.linear.z,
        m.angular.x,
        m.angular.y,
        m.angular.z
    ])
}

fn request_state(robot: &Robot, case: &Case) -> Value {
    let quat = case.base.pose.to_isometry().rotation;
    let p = case.base.pose.pos;
    let fext: Vec<Value> = case
        .external
        .iter()
        .map(|e| {
            let (f, m) = (e.wrench.force, e.wrench.moment);
            json!({"link": robot.links()[e.link].name,
                   "wrench_world": [f.x, f.y, f.z, m.x, m.y, m.z]})
        })
        .collect();
    json!({
        "base_pos": [p.x, p.y, p.z],
        "base_quat": [quat.w, quat.i, quat.j, quat.k],
        "base_twist": motion_json(&case.base.twist),
        "base_acc": motion_json(&case.base.accel),
        "q": names_to(robot, &case.q),
        "qd": names_to(robot, &case.qd),
        "qdd": names_to(robot, &case.qdd),
        "fext": fext,
    })
}

/// Our answers for one state, in the response's layout.
struct Ours {
    com: Point3<f64>,
    soles: [Placement; 2],
    tau: Vec<f64>,
    base_wrench: Wrench,
    ground: Wrench,
}

fn evaluate(robot: &Robot, soles: &[usize; 2], case: &Case) -> Ours {
    let mut ws = robot.workspace();
    let mut tau = vec![0.0; robot.dof()];
    let c = case;
    let base_wrench = robot.rnea(
        &mut ws,
        &c.base,
        JointState::new(&c.q, &c.qd, &c.qdd),
        &c.external,
        GRAVITY,
        &mut tau,
    );
    let com = robot.center_of_mass(&ws);
    let soles = soles.map(|s| *ws.link_placement(s));
    let mut scratch = vec![0.0; robot.dof()];
    let ground = robot.required_contact_wrench(
        &mut ws,
        &c.base,
        JointState::new(&c.q, &c.qd, &c.qdd),
        GRAVITY,
        &mut scratch,
    );
    Ours {
        com,
        soles,
        tau,
        base_wrench,
        ground,
    }
}

/// The largest error of one quantity over all states, and where it was.
#[derive(Default)]
struct Worst {
    /// Error relative to max(|reference|, 1): the figure held to `TOLERANCE`.
    scaled: f64,
    /// The same error, absolute.
    absolute: f64,
    state: usize,
    compared: usize,
    /// The largest |reference value| seen, to show the comparison is not of zeros.
    largest: f64,
}

impl Worst {
    fn add(&mut self, state: usize, ours: &[f64], theirs: &[f64]) {
        assert_eq!(ours.len(), theirs.len(), "length mismatch in state {state}");
        for (a, b) in ours.iter().zip(theirs) {
            self.largest = self.largest.max(b.abs());
            let abs = (a - b).abs();
            let scaled = abs / b.abs().max(1.0);
            if scaled > self.scaled || !scaled.is_finite() {
                (self.scaled, self.absolute, self.state) = (scaled, abs, state);
            }
        }
        self.compared += 1;
    }
}

fn numbers(v: &Value, what: &str) -> Vec<f64> {
    fn flatten(v: &Value, out: &mut Vec<f64>) -> bool {
        match v {
            Value::Number(n) => n.as_f64().map(|x| out.push(x)).is_some(),
            Value::Array(items) => items.iter().all(|i| flatten(i, out)),
            _ => false,
        }
    }
    let mut out = Vec::new();
    assert!(
        flatten(v, &mut out),
        "response field {what} is not numeric: {v}"
    );
    out
}

fn rot_rows(p: &Placement) -> Vec<f64> {
    (0..3)
        .flat_map(|r| (0..3).map(move |c| p.rot[(r, c)]))
        .collect()
}

/// The quantities compared, in report order.
const QUANTITIES: [&str; 8] = [
    "com (m)",
    "sole position (m)",
    "sole rotation (-)",
    "joint torque (N m)",
    "base force (N)",
    "base moment (N m)",
    "ground wrench (N, N m)",
    "zmp (m)",
];

fn compare(robot: &Robot, cases: &[Case], ours: &[Ours], response: &Value) -> [Worst; 8] {
    let mut worst: [Worst; 8] = Default::default();
    let results = response["results"].as_array().expect("results array");
    assert_eq!(results.len(), cases.len(), "one result per state");
    let mass = response["total_mass"].as_f64().expect("total_mass");
    assert!(
        (mass - robot.total_mass()).abs() < 1e-12,
        "total mass {mass} != ours"
    );
    for (i, (r, o)) in results.iter().zip(ours).enumerate() {
        worst[0].add(i, o.com.coords.as_slice(), &numbers(&r["com"], "com"));
        for (k, name) in SOLES.iter().enumerate() {
            let frame = &r["frames"][*name];
            worst[1].add(i, o.soles[k].pos.as_slice(), &numbers(&frame["pos"], "pos"));
            worst[2].add(i, &rot_rows(&o.soles[k]), &numbers(&frame["rot"], "rot"));
        }
        let tau: Vec<f64> = robot
            .joint_names()
            .iter()
            .map(|n| r["tau"][n].as_f64().unwrap_or(f64::NAN))
            .collect();
        worst[3].add(i, &o.tau, &tau);
        let bw = numbers(&r["base_wrench_local"], "base_wrench_local");
        worst[4].add(i, o.base_wrench.force.as_slice(), &bw[0..3]);
        worst[5].add(i, o.base_wrench.moment.as_slice(), &bw[3..6]);
        let gw = numbers(&r["ground_wrench_world"], "ground_wrench_world");
        let g: Vec<f64> = o
            .ground
            .force
            .iter()
            .chain(o.ground.moment.iter())
            .copied()
            .collect();
        worst[6].add(i, &g, &gw);
        let lifted = gw[2] > MIN_LIFT * robot.total_mass() * GRAVITY;
        if let (true, Some(z)) = (lifted, zmp_from_wrench(&o.ground)) {
            worst[7].add(i, &[z.x, z.y], &numbers(&r["zmp"], "zmp"));
        }
    }
    worst
}

fn report(name: &str, version: &str, worst: &[Worst; 8]) -> String {
    let mut s =
        format!("\nPinocchio {version} vs re-gait on {name}, worst errors over {STATES} states:\n");
    let _ = writeln!(
        s,
        "  {:<24} {:>12} {:>12} {:>7} {:>9} {:>10}",
        "quantity", "absolute", "scaled", "state", "compared", "largest"
    );
    for (q, w) in QUANTITIES.iter().zip(worst) {
        let _ = writeln!(
            s,
            "  {:<24} {:>12.3e} {:>12.3e} {:>7} {:>9} {:>10.3e}",
            q, w.absolute, w.scaled, w.state, w.compared, w.largest
        );
    }
    s
}

fn check_urdf(path: &Path, seed: u64) {
    let file = path.file_name().map_or("?".into(), |f| f.to_string_lossy());
    let robot = Robot::from_urdf_file(path).unwrap_or_else(|e| panic!("{e}"));
    let soles = SOLES.map(|s| robot.require_link(s).expect("sole link"));
    let mut rng = StdRng::seed_from_u64(seed);
    let cases: Vec<Case> = (0..STATES)
        .map(|_| random_case(&robot, &soles, &mut rng))
        .collect();
    let request = json!({
        "urdf": path.to_string_lossy(),
        "frames": SOLES,
        "states": cases.iter().map(|c| request_state(&robot, c)).collect::<Vec<_>>(),
    });
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("pinocchio");
    std::fs::create_dir_all(&dir).expect("temp dir");
    let stem = file.trim_end_matches(".urdf");
    let response = pin_check(&request, &dir, stem);
    let ours: Vec<Ours> = cases.iter().map(|c| evaluate(&robot, &soles, c)).collect();
    let worst = compare(&robot, &cases, &ours, &response);
    let version = response["pinocchio_version"].as_str().unwrap_or("?");
    let table = report(&file, version, &worst);
    eprintln!("{table}");
    assert!(
        worst[7].compared >= MIN_ZMP_STATES,
        "only {} states had a ZMP to compare{table}",
        worst[7].compared
    );
    for (q, w) in QUANTITIES.iter().zip(&worst) {
        assert!(
            w.scaled <= TOLERANCE,
            "{q} differs from Pinocchio by {:.3e} (state {}){table}",
            w.scaled,
            w.state
        );
    }
}

#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn robo_erectus_agrees_with_pinocchio() {
    check_urdf(&checked_in_urdf("robo_erectus.urdf"), 0x5eed_0023);
}

#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn sagittal_model_agrees_with_pinocchio() {
    check_urdf(&checked_in_urdf("re_sagittal7.urdf"), 0x5eed_0006);
}

/// The checked-in URDFs have only pure-translation joint origins, axis-aligned joint axes and
/// diagonal inertias at unrotated centres of mass. This one exercises what they leave out:
/// rotated joint origins, tilted axes, rotated inertial frames with products of inertia, a
/// continuous joint, and mass on fixed joints (a link Pinocchio merges into its parent body).
const TWISTED: &str = r#"<?xml version="1.0"?>
<robot name="twisted">
  <link name="base">
    <inertial><origin xyz="0.01 -0.02 0.03" rpy="0.2 -0.1 0.3"/><mass value="2.0"/>
      <inertia ixx="0.02" ixy="0.002" ixz="-0.001" iyy="0.03" iyz="0.003" izz="0.025"/></inertial>
  </link>
  <joint name="battery_mount" type="fixed">
    <parent link="base"/><child link="battery"/><origin xyz="0.04 0 0.05" rpy="0.5 0.2 -0.4"/>
  </joint>
  <link name="battery">
    <inertial><origin xyz="0.01 0.02 0" rpy="0 0.3 0"/><mass value="0.3"/>
      <inertia ixx="0.0004" ixy="0.00005" ixz="0" iyy="0.0006" iyz="0" izz="0.0007"/></inertial>
  </link>
  <joint name="left_a" type="revolute">
    <parent link="battery"/><child link="left_upper"/>
    <origin xyz="0.05 0.08 -0.03" rpy="0.3 -0.2 0.5"/><axis xyz="0 0.6 0.8"/>
    <limit lower="-1.2" upper="1.4" effort="5" velocity="5"/>
  </joint>
  <link name="left_upper">
    <inertial><origin xyz="0.005 0 -0.06" rpy="0.1 0.2 -0.3"/><mass value="0.4"/>
      <inertia ixx="0.0015" ixy="0.0001" ixz="0.0002" iyy="0.0014" iyz="-0.0001" izz="0.0004"/></inertial>
  </link>
  <joint name="left_b" type="continuous">
    <parent link="left_upper"/><child link="left_lower"/>
    <origin xyz="0 0.01 -0.12" rpy="-0.4 0.1 0.2"/><axis xyz="0.6 0.8 0"/>
    <limit effort="5" velocity="5"/>
  </joint>
  <link name="left_lower">
    <inertial><origin xyz="0 0 -0.05" rpy="0.3 0 0.1"/><mass value="0.3"/>
      <inertia ixx="0.001" ixy="0" ixz="0.0001" iyy="0.0012" iyz="0" izz="0.0003"/></inertial>
  </link>
  <joint name="left_sole_joint" type="fixed">
    <parent link="left_lower"/><child link="left_sole"/><origin xyz="0.01 0 -0.1" rpy="0.1 -0.2 0.3"/>
  </joint>
  <link name="left_sole"/>
  <joint name="right_a" type="revolute">
    <parent link="base"/><child link="right_upper"/>
    <origin xyz="0.02 -0.08 -0.04" rpy="-0.3 0.2 -0.5"/><axis xyz="1 0 0"/>
    <limit lower="-0.9" upper="0.7" effort="5" velocity="5"/>
  </joint>
  <link name="right_upper">
    <inertial><origin xyz="0 -0.01 -0.05"/><mass value="0.35"/>
      <inertia ixx="0.0012" ixy="0" ixz="0" iyy="0.0011" iyz="0" izz="0.0003"/></inertial>
  </link>
  <joint name="right_knee_mount" type="fixed">
    <parent link="right_upper"/><child link="right_bracket"/><origin xyz="0 0 -0.1" rpy="0 0.4 0"/>
  </joint>
  <link name="right_bracket">
    <inertial><origin xyz="0 0 -0.01"/><mass value="0.05"/>
      <inertia ixx="0.00002" ixy="0" ixz="0" iyy="0.00002" iyz="0" izz="0.00002"/></inertial>
  </link>
  <joint name="right_b" type="revolute">
    <parent link="right_bracket"/><child link="right_lower"/>
    <origin xyz="0 0 -0.02" rpy="0.2 0 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="5" velocity="5"/>
  </joint>
  <link name="right_lower">
    <inertial><origin xyz="0.01 0 -0.05" rpy="-0.2 0.1 0"/><mass value="0.25"/>
      <inertia ixx="0.0009" ixy="0.00002" ixz="0" iyy="0.0008" iyz="0" izz="0.0002"/></inertial>
  </link>
  <joint name="right_sole_joint" type="fixed">
    <parent link="right_lower"/><child link="right_sole"/><origin xyz="0 0 -0.1" rpy="0 0 -0.6"/>
  </joint>
  <link name="right_sole"/>
</robot>
"#;

#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn twisted_model_agrees_with_pinocchio() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("pinocchio");
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("twisted.urdf");
    std::fs::write(&path, TWISTED).expect("write twisted.urdf");
    check_urdf(&path, 0x5eed_0004);
}
