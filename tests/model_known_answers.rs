//! Known answers for the robot model, each derived here by a route that does not go through the
//! recursive Newton-Euler code it checks:
//!
//! - a single pendulum's torque, in closed form;
//! - the torques of a static pose equal gravity's, from the principle of virtual work with the
//!   potential energy differentiated numerically, once with the base held and once with the robot
//!   standing on a sole;
//! - the ZMP of a static pose is the centre of mass projected on the floor;
//! - a free-floating robot with no gravity and no contact keeps its momentum while its joints move
//!   (the base motion integrated with RK4);
//! - the base state of [`Robot::base_for_fixed_link`] keeps that link still, checked by finite
//!   differences in time.
//!
//! Sign convention for torques (ours and Pinocchio's): `tau[k]` is the torque joint `k` applies to
//! its child link about the joint's `+axis`. A motor holding a link against gravity therefore
//! pushes against the gravity torque: `tau = +dV/dq`.

use nalgebra::{Matrix3, Matrix6, Point3, Rotation3, Vector3, Vector6};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use re_gait::model::{
    BaseState, ExternalWrench, GRAVITY, JointState, Motion, Placement, Robot, Workspace, Wrench,
    zmp_from_wrench,
};
use std::path::Path;

const URDFS: [&str; 2] = ["robo_erectus.urdf", "re_sagittal7.urdf"];

fn load(name: &str) -> Robot {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("urdf")
        .join(name);
    Robot::from_urdf_file(&path).unwrap_or_else(|e| panic!("loading {}: {e}", path.display()))
}

/// Joint positions uniform within the URDF limits.
fn random_q(robot: &Robot, rng: &mut StdRng) -> Vec<f64> {
    robot
        .joints()
        .iter()
        .map(|j| rng.random_range(j.limits.lower..j.limits.upper))
        .collect()
}

fn random_vec(n: usize, scale: f64, rng: &mut StdRng) -> Vec<f64> {
    (0..n).map(|_| rng.random_range(-scale..scale)).collect()
}

fn random_vector3(scale: f64, rng: &mut StdRng) -> Vector3<f64> {
    Vector3::new(
        rng.random_range(-scale..scale),
        rng.random_range(-scale..scale),
        rng.random_range(-scale..scale),
    )
}

/// A placement with a uniformly random rotation axis and angle and a random position.
fn random_placement(rng: &mut StdRng) -> Placement {
    let axis = random_vector3(1.0, rng);
    let angle = rng.random_range(-3.1..3.1);
    let rot = Rotation3::new(axis.normalize() * angle);
    Placement {
        rot: *rot.matrix(),
        pos: random_vector3(1.0, rng),
    }
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Joint torques and base wrench from one RNEA call.
fn rnea(
    robot: &Robot,
    base: &BaseState,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    ext: &[ExternalWrench],
    gravity: f64,
) -> (Vec<f64>, Wrench) {
    let mut ws = robot.workspace();
    let mut tau = vec![0.0; robot.dof()];
    let w = robot.rnea(
        &mut ws,
        base,
        JointState::new(q, qd, qdd),
        ext,
        gravity,
        &mut tau,
    );
    (tau, w)
}

fn com_of(robot: &Robot, base: &Placement, q: &[f64]) -> Point3<f64> {
    let mut ws = robot.workspace();
    robot.forward_kinematics(&mut ws, base, q);
    robot.center_of_mass(&ws)
}

// ------------------------------------------------------------------------ (a) single pendulum

const PEND_MASS: f64 = 0.7;
const PEND_LENGTH: f64 = 0.35;
const PEND_IYY: f64 = 0.002;

/// A heavy anchor (the floating base, kept at rest) and a bob on a hinge about +y, its centre of
/// mass `PEND_LENGTH` below the hinge.
fn pendulum() -> Robot {
    let text = format!(
        r#"<robot name="pendulum">
  <link name="anchor">
    <inertial><mass value="1000"/><inertia ixx="10" ixy="0" ixz="0" iyy="10" iyz="0" izz="10"/></inertial>
  </link>
  <joint name="hinge" type="revolute">
    <parent link="anchor"/><child link="bob"/><origin xyz="0.1 -0.2 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-3.2" upper="3.2" effort="100" velocity="100"/>
  </joint>
  <link name="bob">
    <inertial><origin xyz="0 0 {z}"/><mass value="{m}"/>
      <inertia ixx="{i}" ixy="0" ixz="0" iyy="{i}" iyz="0" izz="{i}"/></inertial>
  </link>
</robot>"#,
        z = -PEND_LENGTH,
        m = PEND_MASS,
        i = PEND_IYY
    );
    Robot::from_urdf_str(&text).expect("pendulum URDF")
}

/// Rotating by theta about +y carries the bob from (0, 0, -l) to (-l sin theta, 0, -l cos theta);
/// gravity's torque about +y is then -m g l sin theta, so the hinge must apply +m g l sin theta.
#[test]
fn pendulum_holding_torque_is_m_g_l_sin_theta() {
    let robot = pendulum();
    let base = BaseState::at_rest(Placement::identity());
    for k in 0..=24 {
        let theta = -3.0 + 0.25 * k as f64;
        let (tau, _) = rnea(&robot, &base, &[theta], &[0.0], &[0.0], &[], GRAVITY);
        let want = PEND_MASS * GRAVITY * PEND_LENGTH * theta.sin();
        assert!(
            (tau[0] - want).abs() < 1e-12,
            "theta {theta}: tau {} != m g l sin theta = {want}",
            tau[0]
        );
    }
}

/// Moving: tau = (m l^2 + I_yy) qdd + m g l sin theta. The velocity adds no torque about the hinge
/// (the bob's inertia is diagonal and its angular velocity lies along the axis).
#[test]
fn pendulum_dynamic_torque() {
    let robot = pendulum();
    let base = BaseState::at_rest(Placement::identity());
    let mut rng = StdRng::seed_from_u64(11);
    for _ in 0..50 {
        let (theta, qd, qdd) = (
            rng.random_range(-3.0..3.0),
            rng.random_range(-10.0..10.0),
            rng.random_range(-50.0..50.0),
        );
        let (tau, _) = rnea(&robot, &base, &[theta], &[qd], &[qdd], &[], GRAVITY);
        let inertia = PEND_MASS * PEND_LENGTH * PEND_LENGTH + PEND_IYY;
        let want = inertia * qdd + PEND_MASS * GRAVITY * PEND_LENGTH * theta.sin();
        assert!((tau[0] - want).abs() < 1e-10 * want.abs().max(1.0));
    }
}

/// The base wrench of the pendulum at rest carries the weight of both bodies and the moment of
/// the bob's weight about the base origin.
#[test]
fn pendulum_base_wrench_at_rest() {
    let robot = pendulum();
    let base = BaseState::at_rest(Placement::identity());
    let theta: f64 = 0.8;
    let (_, w) = rnea(&robot, &base, &[theta], &[0.0], &[0.0], &[], GRAVITY);
    let bob = Vector3::new(
        0.1 - PEND_LENGTH * theta.sin(),
        -0.2,
        0.3 - PEND_LENGTH * theta.cos(),
    );
    let weight_bob = Vector3::new(0.0, 0.0, PEND_MASS * GRAVITY);
    let total = Vector3::new(0.0, 0.0, (1000.0 + PEND_MASS) * GRAVITY);
    assert!((w.force - total).norm() < 1e-9);
    // The anchor's centre of mass is at its origin, so only the bob's weight has a moment.
    assert!((w.moment - bob.cross(&weight_bob)).norm() < 1e-12);
}

// ------------------------------------------------------------------- (b) static torques = gravity

/// Central difference of `f` along each joint.
fn gradient(n: usize, q: &[f64], h: f64, f: impl Fn(&[f64]) -> f64) -> Vec<f64> {
    (0..n)
        .map(|k| {
            let mut qp = q.to_vec();
            let mut qm = q.to_vec();
            qp[k] += h;
            qm[k] -= h;
            (f(&qp) - f(&qm)) / (2.0 * h)
        })
        .collect()
}

/// With the base held still, the virtual work of the joint torques balances the change of the
/// potential energy V(q) = M g z_com(q): tau = dV/dq. The gradient comes from central differences
/// of the centre of mass given by forward kinematics only.
#[test]
fn static_torques_with_the_base_held_equal_the_gradient_of_the_potential() {
    let mut rng = StdRng::seed_from_u64(21);
    for name in URDFS {
        let robot = load(name);
        let n = robot.dof();
        let weight = robot.total_mass() * GRAVITY;
        for _ in 0..20 {
            let q = random_q(&robot, &mut rng);
            let pose = random_placement(&mut rng);
            let (tau, _) = rnea(
                &robot,
                &BaseState::at_rest(pose),
                &q,
                &vec![0.0; n],
                &vec![0.0; n],
                &[],
                GRAVITY,
            );
            let want = gradient(n, &q, 1e-6, |qq| weight * com_of(&robot, &pose, qq).z);
            let err = max_abs_diff(&tau, &want);
            assert!(
                err < 1e-7,
                "{name}: static torques differ from dV/dq by {err:.3e} N m"
            );
        }
    }
}

/// Standing on the left sole: the ground pushes with the whole required contact wrench on that
/// sole, so nothing is left for the base (its wrench is zero). The sole does not move, so the
/// ground's wrench does no virtual work and again tau = dV/dq, now with the base moving so the
/// sole stays put: base(q) = sole_pose * (sole in root at q)^-1.
#[test]
fn static_torques_standing_on_a_sole_equal_the_gradient_of_the_potential() {
    let mut rng = StdRng::seed_from_u64(22);
    for name in URDFS {
        let robot = load(name);
        let n = robot.dof();
        let sole = robot.require_link("left_sole").expect("left_sole");
        let weight = robot.total_mass() * GRAVITY;
        for _ in 0..20 {
            let q = random_q(&robot, &mut rng);
            let sole_pose = random_placement(&mut rng);
            let base_at = |qq: &[f64]| sole_pose.compose(&robot.pose_in_root(sole, qq).inverse());
            let base = BaseState::at_rest(base_at(&q));
            let (zeros, mut ws) = (vec![0.0; n], robot.workspace());
            let mut scratch = vec![0.0; n];
            let ground = robot.required_contact_wrench(
                &mut ws,
                &base,
                JointState::new(&q, &zeros, &zeros),
                GRAVITY,
                &mut scratch,
            );
            let ext = [ExternalWrench {
                link: sole,
                wrench: ground,
            }];
            let (tau, base_wrench) = rnea(&robot, &base, &q, &zeros, &zeros, &ext, GRAVITY);
            assert!(base_wrench.force.norm() < 1e-10 && base_wrench.moment.norm() < 1e-10);
            let want = gradient(n, &q, 1e-6, |qq| {
                weight * com_of(&robot, &base_at(qq), qq).z
            });
            let err = max_abs_diff(&tau, &want);
            assert!(
                err < 1e-7,
                "{name}: standing torques differ from dV/dq by {err:.3e} N m"
            );
        }
    }
}

// --------------------------------------------------------------------- (c) static ZMP = COM

#[test]
fn static_zmp_is_the_centre_of_mass_on_the_floor() {
    let mut rng = StdRng::seed_from_u64(31);
    for name in URDFS {
        let robot = load(name);
        let n = robot.dof();
        let (zeros, mut scratch) = (vec![0.0; n], vec![0.0; n]);
        let mut ws = robot.workspace();
        for _ in 0..100 {
            let q = random_q(&robot, &mut rng);
            let base = BaseState::at_rest(random_placement(&mut rng));
            let w = robot.required_contact_wrench(
                &mut ws,
                &base,
                JointState::new(&q, &zeros, &zeros),
                GRAVITY,
                &mut scratch,
            );
            let com = robot.center_of_mass(&ws);
            let weight = Vector3::new(0.0, 0.0, robot.total_mass() * GRAVITY);
            assert!(
                (w.force - weight).norm() < 1e-10,
                "{name}: static force {:?}",
                w.force
            );
            let zmp = zmp_from_wrench(&w).expect("the floor pushes up");
            let err = ((zmp.x - com.x).powi(2) + (zmp.y - com.y).powi(2)).sqrt();
            assert!(
                err < 1e-12,
                "{name}: static ZMP {zmp:?} is {err:.3e} m from the CoM"
            );
        }
    }
}

// ------------------------------------------------------------ (d) free-floating momentum

/// Prescribed joint motion: q_k(t) = c_k + a_k sin(w_k t + p_k).
struct JointMotion {
    centre: Vec<f64>,
    amplitude: Vec<f64>,
    omega: Vec<f64>,
    phase: Vec<f64>,
}

impl JointMotion {
    fn random(robot: &Robot, rng: &mut StdRng) -> JointMotion {
        let n = robot.dof();
        JointMotion {
            centre: robot
                .joints()
                .iter()
                .map(|j| 0.5 * (j.limits.lower + j.limits.upper))
                .collect(),
            amplitude: random_vec(n, 0.5, rng),
            omega: (0..n).map(|_| rng.random_range(2.0..12.0)).collect(),
            phase: random_vec(n, 3.0, rng),
        }
    }

    /// Position, velocity and acceleration at `t`.
    fn at(&self, t: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let n = self.centre.len();
        let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for k in 0..n {
            let (s, c) = (self.omega[k] * t + self.phase[k]).sin_cos();
            let (a, w) = (self.amplitude[k], self.omega[k]);
            q[k] = self.centre[k] + a * s;
            qd[k] = a * w * c;
            qdd[k] = -a * w * w * s;
        }
        (q, qd, qdd)
    }
}

/// The floating base: its pose and its twist in its own frame.
#[derive(Clone, Copy)]
struct Floating {
    rot: Matrix3<f64>,
    pos: Vector3<f64>,
    twist: Vector6<f64>, // angular then linear, base frame
}

fn motion_of(v: &Vector6<f64>) -> Motion {
    Motion::new(v.fixed_rows::<3>(0).into(), v.fixed_rows::<3>(3).into())
}

fn wrench_vec(w: &Wrench) -> Vector6<f64> {
    Vector6::new(
        w.moment.x, w.moment.y, w.moment.z, w.force.x, w.force.y, w.force.z,
    )
}

/// The base acceleration for which no wrench acts on the base. The base wrench is affine in the
/// base acceleration, f(a) = A a + b, with A the robot's composite inertia seen from the base:
/// its columns are the base wrenches for unit accelerations with everything else at rest.
fn free_base_accel(
    robot: &Robot,
    s: &Floating,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
) -> Vector6<f64> {
    let n = robot.dof();
    let pose = Placement {
        rot: s.rot,
        pos: s.pos,
    };
    let moving = BaseState {
        pose,
        twist: motion_of(&s.twist),
        accel: Motion::zero(),
    };
    let b = wrench_vec(&rnea(robot, &moving, q, qd, qdd, &[], 0.0).1);
    let zeros = vec![0.0; n];
    let mut a = Matrix6::zeros();
    for k in 0..6 {
        let unit = BaseState {
            pose,
            twist: Motion::zero(),
            accel: motion_of(&Vector6::ith(k, 1.0)),
        };
        let col = wrench_vec(&rnea(robot, &unit, q, &zeros, &zeros, &[], 0.0).1);
        a.set_column(k, &col);
    }
    a.cholesky()
        .expect("composite inertia is positive definite")
        .solve(&-b)
}

/// Time derivative of the floating state: R' = R [w]x, p' = R v, twist' = base acceleration (the
/// derivative of a body-frame twist's coordinates is the body-frame spatial acceleration).
fn derivative(robot: &Robot, motion: &JointMotion, t: f64, s: &Floating) -> Floating {
    let (q, qd, qdd) = motion.at(t);
    let w: Vector3<f64> = s.twist.fixed_rows::<3>(0).into();
    let v: Vector3<f64> = s.twist.fixed_rows::<3>(3).into();
    Floating {
        rot: s.rot * w.cross_matrix(),
        pos: s.rot * v,
        twist: free_base_accel(robot, s, &q, &qd, &qdd),
    }
}

fn step(s: &Floating, d: &Floating, h: f64) -> Floating {
    Floating {
        rot: s.rot + d.rot * h,
        pos: s.pos + d.pos * h,
        twist: s.twist + d.twist * h,
    }
}

fn rk4(robot: &Robot, motion: &JointMotion, t: f64, s: &Floating, h: f64) -> Floating {
    let k1 = derivative(robot, motion, t, s);
    let k2 = derivative(robot, motion, t + h / 2.0, &step(s, &k1, h / 2.0));
    let k3 = derivative(robot, motion, t + h / 2.0, &step(s, &k2, h / 2.0));
    let k4 = derivative(robot, motion, t + h, &step(s, &k3, h));
    let mut out = Floating {
        rot: s.rot + (k1.rot + k2.rot * 2.0 + k3.rot * 2.0 + k4.rot) * (h / 6.0),
        pos: s.pos + (k1.pos + k2.pos * 2.0 + k3.pos * 2.0 + k4.pos) * (h / 6.0),
        twist: s.twist + (k1.twist + k2.twist * 2.0 + k3.twist * 2.0 + k4.twist) * (h / 6.0),
    };
    // Keep the rotation orthonormal (RK4 drifts off SO(3) at O(h^5) per step).
    out.rot = *Rotation3::from_matrix(&out.rot).matrix();
    out
}

fn momentum(robot: &Robot, motion: &JointMotion, t: f64, s: &Floating) -> Vector6<f64> {
    let (q, qd, qdd) = motion.at(t);
    let base = BaseState {
        pose: Placement {
            rot: s.rot,
            pos: s.pos,
        },
        twist: motion_of(&s.twist),
        accel: Motion::zero(),
    };
    let mut ws = robot.workspace();
    let mut tau = vec![0.0; robot.dof()];
    robot.rnea(
        &mut ws,
        &base,
        JointState::new(&q, &qd, &qdd),
        &[],
        0.0,
        &mut tau,
    );
    wrench_vec(&robot.momentum_world(&ws))
}

/// No gravity, no contact: the joints swing, the base floats, and the total momentum (linear,
/// and angular about the world origin) stays what it was.
#[test]
fn free_floating_motion_keeps_its_momentum() {
    let mut rng = StdRng::seed_from_u64(41);
    for name in URDFS {
        let robot = load(name);
        let motion = JointMotion::random(&robot, &mut rng);
        let start = random_placement(&mut rng);
        let mut s = Floating {
            rot: start.rot,
            pos: start.pos,
            twist: Vector6::from_iterator((0..6).map(|_| rng.random_range(-1.0..1.0))),
        };
        let h0 = momentum(&robot, &motion, 0.0, &s);
        let (dt, steps) = (1e-3, 500);
        let mut worst: f64 = 0.0;
        for i in 0..steps {
            let t = i as f64 * dt;
            s = rk4(&robot, &motion, t, &s, dt);
            let h = momentum(&robot, &motion, t + dt, &s);
            worst = worst.max((h - h0).amax());
        }
        let scale = h0.amax().max(1e-3);
        eprintln!(
            "{name}: momentum {:?}, worst drift {worst:.3e} over 0.5 s",
            h0.as_slice()
        );
        // The base really moved: it is not a trivial rest.
        assert!(
            (s.pos - start.pos).norm() > 1e-3,
            "{name}: the base did not move"
        );
        assert!(
            worst < 1e-9 * scale.max(1.0),
            "{name}: momentum drifted by {worst:.3e} (scale {scale:.3e}) over 0.5 s"
        );
    }
}

// ------------------------------------------------------------------- (e) base_for_fixed_link

/// The body-frame twist (angular, linear) that moves `a` to `b` in time `2 dt`, by a central
/// difference about `mid`: w = vee(R^T dR/dt), v = R^T dp/dt.
fn finite_twist(a: &Placement, mid: &Placement, b: &Placement, dt: f64) -> Motion {
    let rdot = (b.rot - a.rot) / (2.0 * dt);
    let wx = mid.rot.transpose() * rdot;
    let w = Vector3::new(
        wx[(2, 1)] - wx[(1, 2)],
        wx[(0, 2)] - wx[(2, 0)],
        wx[(1, 0)] - wx[(0, 1)],
    ) * 0.5;
    let v = mid.rot.transpose() * (b.pos - a.pos) / (2.0 * dt);
    Motion::new(w, v)
}

fn motion_diff(a: &Motion, b: &Motion) -> f64 {
    (a.angular - b.angular)
        .amax()
        .max((a.linear - b.linear).amax())
}

#[test]
fn base_for_fixed_link_keeps_the_link_still() {
    let mut rng = StdRng::seed_from_u64(51);
    for name in URDFS {
        let robot = load(name);
        let n = robot.dof();
        for link_name in ["left_sole", "right_sole"] {
            let link = robot.require_link(link_name).expect("sole");
            for _ in 0..10 {
                let q = random_q(&robot, &mut rng);
                let qd = random_vec(n, 2.0, &mut rng);
                let qdd = random_vec(n, 10.0, &mut rng);
                let target = random_placement(&mut rng);
                let mut ws = robot.workspace();
                let at = |t: f64, ws: &mut Workspace| {
                    let qt: Vec<f64> = (0..n)
                        .map(|k| q[k] + qd[k] * t + 0.5 * qdd[k] * t * t)
                        .collect();
                    let qdt: Vec<f64> = (0..n).map(|k| qd[k] + qdd[k] * t).collect();
                    robot.base_for_fixed_link(ws, link, &target, &qt, &qdt, &qdd)
                };
                let b0 = at(0.0, &mut ws);
                // The link is where it was asked to be, and it does not move.
                robot.forward_kinematics(&mut ws, &b0.pose, &q);
                let p = ws.link_placement(link);
                assert!((p.pos - target.pos).amax() < 1e-12 && (p.rot - target.rot).amax() < 1e-12);
                let mut tau = vec![0.0; n];
                robot.rnea(
                    &mut ws,
                    &b0,
                    JointState::new(&q, &qd, &qdd),
                    &[],
                    0.0,
                    &mut tau,
                );
                let tw = ws.link_twist(link);
                assert!(
                    tw.angular.amax() < 1e-12 && tw.linear.amax() < 1e-12,
                    "{tw:?}"
                );
                // The base twist is the rate of the base pose; its acceleration, the twist's rate.
                let dt = 1e-5;
                let (bm, bp) = (at(-dt, &mut ws), at(dt, &mut ws));
                let twist_fd = finite_twist(&bm.pose, &b0.pose, &bp.pose, dt);
                let e_twist = motion_diff(&twist_fd, &b0.twist);
                assert!(
                    e_twist < 1e-7,
                    "{name} {link_name}: twist off by {e_twist:.3e}"
                );
                let accel_fd = Motion::new(
                    (bp.twist.angular - bm.twist.angular) / (2.0 * dt),
                    (bp.twist.linear - bm.twist.linear) / (2.0 * dt),
                );
                let e_accel = motion_diff(&accel_fd, &b0.accel);
                assert!(
                    e_accel < 1e-5,
                    "{name} {link_name}: accel off by {e_accel:.3e}"
                );
            }
        }
    }
}

/// At rest, the base that holds a link still is itself at rest.
#[test]
fn base_for_fixed_link_at_rest_is_at_rest() {
    let robot = load("robo_erectus.urdf");
    let mut rng = StdRng::seed_from_u64(52);
    let link = robot.require_link("right_sole").expect("sole");
    let zeros = vec![0.0; robot.dof()];
    let mut ws = robot.workspace();
    let q = random_q(&robot, &mut rng);
    let b = robot.base_for_fixed_link(
        &mut ws,
        link,
        &random_placement(&mut rng),
        &q,
        &zeros,
        &zeros,
    );
    assert!(motion_diff(&b.twist, &Motion::zero()) < 1e-15);
    assert!(motion_diff(&b.accel, &Motion::zero()) < 1e-15);
}
