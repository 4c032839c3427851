//! Property tests of the robot model over random states of both checked-in robots.
//!
//! Dynamics are checked against quantities built without the Newton-Euler recursion:
//! - the power balance dT/dt = tau . qd + f_base . v_base (no gravity), by central differences of
//!   [`Robot::kinetic_energy`];
//! - the mass matrix assembled from RNEA columns is symmetric positive definite and gives the same
//!   kinetic energy, and the RNEA is that matrix times the acceleration plus a bias;
//! - each joint torque obeys Lagrange's equation, tau_j = d/dt(dT/dqd_j) - dT/dq_j + dV/dq_j,
//!   with every derivative taken numerically from the kinetic energy and the centre of mass
//!   (the base twist is a body-frame quasi-velocity, which adds no term to the joints' equations);
//! - the required contact wrench equals the rate of change of the total momentum minus gravity's
//!   wrench (Newton-Euler for the whole robot), the momentum differentiated along the motion.
//!
//! Kinematics: placement algebra round trips, forward kinematics against the chain walk, leg IK
//! round trips. Contact and support: the minimum-norm split of a wrench between two feet, and the
//! signed distance to a rectangle.

use nalgebra::{DMatrix, DVector, Matrix3, Point2, Point3, Rotation3, Vector3};
use proptest::prelude::*;
use re_gait::model::{
    BaseState, Chain, ConvexPolygon, GRAVITY, JointState, Motion, Placement, Robot, Wrench,
    split_min_norm, split_weighted,
};
use std::path::Path;
use std::sync::LazyLock;

const CASES: u32 = 64;
/// More joints than either robot has; each robot uses the first `dof` entries.
const MAX_DOF: usize = 23;

static ROBOTS: LazyLock<Vec<Robot>> = LazyLock::new(|| {
    ["robo_erectus.urdf", "re_sagittal7.urdf"]
        .iter()
        .map(|name| {
            let path = Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("urdf")
                .join(name);
            Robot::from_urdf_file(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        })
        .collect()
});

/// A random state, independent of the robot: joint positions as fractions of the limit range.
#[derive(Clone, Debug)]
struct Sample {
    unit_q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
    rot: [f64; 3],
    pos: [f64; 3],
    twist: [f64; 6],
    accel: [f64; 6],
}

fn sample() -> impl Strategy<Value = Sample> {
    (
        prop::collection::vec(0.0..1.0f64, MAX_DOF),
        prop::collection::vec(-3.0..3.0f64, MAX_DOF),
        prop::collection::vec(-20.0..20.0f64, MAX_DOF),
        prop::array::uniform3(-1.8..1.8f64),
        prop::array::uniform3(-1.0..1.0f64),
        prop::array::uniform6(-2.0..2.0f64),
        prop::array::uniform6(-10.0..10.0f64),
    )
        .prop_map(|(unit_q, qd, qdd, rot, pos, twist, accel)| Sample {
            unit_q,
            qd,
            qdd,
            rot,
            pos,
            twist,
            accel,
        })
}

/// A sample made concrete for one robot.
struct State {
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
    base: BaseState,
}

fn motion6(v: &[f64; 6]) -> Motion {
    Motion::new(
        Vector3::new(v[0], v[1], v[2]),
        Vector3::new(v[3], v[4], v[5]),
    )
}

fn placement(rot: &[f64; 3], pos: &[f64; 3]) -> Placement {
    Placement {
        rot: *Rotation3::new(Vector3::from(*rot)).matrix(),
        pos: Vector3::from(*pos),
    }
}

impl State {
    fn new(robot: &Robot, s: &Sample) -> State {
        let n = robot.dof();
        let q = robot
            .joints()
            .iter()
            .zip(&s.unit_q)
            .map(|(j, u)| j.limits.lower + u * (j.limits.upper - j.limits.lower))
            .collect();
        State {
            q,
            qd: s.qd[..n].to_vec(),
            qdd: s.qdd[..n].to_vec(),
            base: BaseState {
                pose: placement(&s.rot, &s.pos),
                twist: motion6(&s.twist),
                accel: motion6(&s.accel),
            },
        }
    }

    /// The state a time `t` later along q(t) = q + qd t + qdd t^2/2 and a base twist growing at
    /// the constant rate `accel` (body frame), the base pose integrated exactly to second order.
    fn at(&self, t: f64) -> State {
        let n = self.q.len();
        let q = (0..n)
            .map(|k| self.q[k] + self.qd[k] * t + 0.5 * self.qdd[k] * t * t)
            .collect();
        let qd = (0..n).map(|k| self.qd[k] + self.qdd[k] * t).collect();
        let b = &self.base;
        let xi = b.twist.add_scaled(&b.accel, 0.5 * t);
        let pose = b.pose.compose(&se3_exp(&xi.angular, &xi.linear, t));
        State {
            q,
            qd,
            qdd: self.qdd.clone(),
            base: BaseState {
                pose,
                twist: b.twist.add_scaled(&b.accel, t),
                accel: b.accel,
            },
        }
    }
}

/// exp of the body twist (w, v) held for time t: rotation exp([w t]), translation J(w t) v t.
fn se3_exp(w: &Vector3<f64>, v: &Vector3<f64>, t: f64) -> Placement {
    let phi = w * t;
    let theta = phi.norm();
    // (1 - cos x) / x^2 and (x - sin x) / x^3, by their series where they cancel.
    let (a, b) = if theta < 1e-2 {
        let t2 = theta * theta;
        (
            0.5 - t2 / 24.0 + t2 * t2 / 720.0,
            1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0,
        )
    } else {
        (
            (1.0 - theta.cos()) / (theta * theta),
            (theta - theta.sin()) / (theta * theta * theta),
        )
    };
    let k = phi.cross_matrix();
    let jac = Matrix3::identity() + k * a + k * k * b;
    Placement {
        rot: *Rotation3::new(phi).matrix(),
        pos: jac * (v * t),
    }
}

fn rnea(robot: &Robot, s: &State, gravity: f64) -> (Vec<f64>, Wrench) {
    let mut ws = robot.workspace();
    let mut tau = vec![0.0; robot.dof()];
    let w = robot.rnea(
        &mut ws,
        &s.base,
        JointState::new(&s.q, &s.qd, &s.qdd),
        &[],
        gravity,
        &mut tau,
    );
    (tau, w)
}

/// Kinetic energy with generalised velocity nu = (base angular, base linear, joint rates).
fn kinetic(robot: &Robot, q: &[f64], nu: &[f64]) -> f64 {
    let mut ws = robot.workspace();
    let v0 = Motion::new(
        Vector3::new(nu[0], nu[1], nu[2]),
        Vector3::new(nu[3], nu[4], nu[5]),
    );
    robot.kinetic_energy(&mut ws, q, &v0, &nu[6..])
}

fn nu_of(s: &State) -> Vec<f64> {
    let t = &s.base.twist;
    let mut nu = vec![
        t.angular.x,
        t.angular.y,
        t.angular.z,
        t.linear.x,
        t.linear.y,
        t.linear.z,
    ];
    nu.extend_from_slice(&s.qd);
    nu
}

fn wrench_vec(w: &Wrench) -> [f64; 6] {
    [
        w.moment.x, w.moment.y, w.moment.z, w.force.x, w.force.y, w.force.z,
    ]
}

/// The mass matrix by columns: the base wrench and torques for a unit generalised acceleration
/// with zero velocity and no gravity. Rows pair with nu: (base moment, base force, torques).
fn mass_matrix(robot: &Robot, pose: &Placement, q: &[f64]) -> DMatrix<f64> {
    let n = robot.dof();
    let mut m = DMatrix::zeros(n + 6, n + 6);
    let zeros = vec![0.0; n];
    for c in 0..n + 6 {
        let mut acc = [0.0; 6];
        let mut qdd = zeros.clone();
        if c < 6 {
            acc[c] = 1.0;
        } else {
            qdd[c - 6] = 1.0;
        }
        let s = State {
            q: q.to_vec(),
            qd: zeros.clone(),
            qdd,
            base: BaseState {
                pose: *pose,
                twist: Motion::zero(),
                accel: motion6(&acc),
            },
        };
        let (tau, w) = rnea(robot, &s, 0.0);
        let col: Vec<f64> = wrench_vec(&w).into_iter().chain(tau).collect();
        m.set_column(c, &DVector::from_vec(col));
    }
    m
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

type Checked = Result<(), TestCaseError>;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(CASES))]

    #[test]
    fn energy_rate_is_the_power_of_torques_and_base_wrench(s in sample()) {
        for robot in ROBOTS.iter() {
            energy_rate(robot, &State::new(robot, &s))?;
        }
    }

    #[test]
    fn mass_matrix_from_rnea_columns(s in sample()) {
        for robot in ROBOTS.iter() {
            mass_matrix_properties(robot, &State::new(robot, &s))?;
        }
    }

    #[test]
    fn joint_torques_obey_lagrange(s in sample()) {
        for robot in ROBOTS.iter() {
            lagrange(robot, &State::new(robot, &s))?;
        }
    }

    #[test]
    fn contact_wrench_is_momentum_rate_minus_gravity(s in sample()) {
        for robot in ROBOTS.iter() {
            momentum_rate(robot, &State::new(robot, &s))?;
        }
    }

    #[test]
    fn placement_round_trips(
        ra in prop::array::uniform3(-3.0..3.0f64), pa in prop::array::uniform3(-2.0..2.0f64),
        rb in prop::array::uniform3(-3.0..3.0f64), pb in prop::array::uniform3(-2.0..2.0f64),
        rc in prop::array::uniform3(-3.0..3.0f64), pc in prop::array::uniform3(-2.0..2.0f64),
        m in prop::array::uniform6(-5.0..5.0f64), f in prop::array::uniform6(-5.0..5.0f64),
    ) {
        let abc = [placement(&ra, &pa), placement(&rb, &pb), placement(&rc, &pc)];
        placement_algebra(&abc, &motion6(&m), &wrench6(&f))?;
    }

    #[test]
    fn forward_kinematics_agrees_with_the_chain_walk(s in sample()) {
        for robot in ROBOTS.iter() {
            chain_walk(robot, &State::new(robot, &s))?;
        }
    }

    #[test]
    fn leg_ik_round_trip(s in sample(), noise in prop::collection::vec(-0.1..0.1f64, MAX_DOF)) {
        for robot in ROBOTS.iter() {
            for side in ["left", "right"] {
                ik_round_trip(robot, side, &s.unit_q, &noise)?;
            }
        }
    }

    #[test]
    fn split_min_norm_is_exact_and_least_norm(
        total in prop::array::uniform6(-50.0..50.0f64),
        left in prop::array::uniform3(-0.3..0.3f64),
        right in prop::array::uniform3(-0.3..0.3f64),
        moves in prop::collection::vec(prop::array::uniform6(-10.0..10.0f64), 8),
    ) {
        let points = [left, right].map(|p| Point3::from(Vector3::from(p)));
        let moves: Vec<Wrench> = moves.iter().map(wrench6).collect();
        least_norm_split(&wrench6(&total), &points, &moves)?;
    }

    #[test]
    fn split_weighted_is_exact_least_weighted_norm_and_ends_in_single_support(
        total in prop::array::uniform6(-50.0..50.0f64),
        left in prop::array::uniform3(-0.3..0.3f64),
        right in prop::array::uniform3(-0.3..0.3f64),
        share in 0.01..0.99f64,
        moves in prop::collection::vec(prop::array::uniform6(-10.0..10.0f64), 8),
    ) {
        let points = [left, right].map(|p| Point3::from(Vector3::from(p)));
        let moves: Vec<Wrench> = moves.iter().map(wrench6).collect();
        weighted_split(&wrench6(&total), &points, share, &moves)?;
    }

    #[test]
    fn rectangle_signed_distance(
        corner in (-1.0..1.0f64, -1.0..1.0f64), size in (0.05..1.0f64, 0.05..1.0f64),
        interior in prop::collection::vec((0.0..1.0f64, 0.0..1.0f64), 0..6),
        points in prop::collection::vec((-2.5..2.5f64, -2.5..2.5f64), 16),
    ) {
        let (x1, y1) = (corner.0 + size.0, corner.1 + size.1);
        let rect = Rect { x0: corner.0, y0: corner.1, x1, y1 };
        rectangle_distance(&rect, &interior, &points)?;
    }
}

fn wrench6(v: &[f64; 6]) -> Wrench {
    let m = motion6(v);
    Wrench::new(m.angular, m.linear)
}

fn motion_vec(m: &Motion) -> [f64; 6] {
    wrench_vec(&Wrench::new(m.angular, m.linear))
}

/// With no gravity, the rate of change of kinetic energy is the power of the joint torques and of
/// the wrench on the base.
fn energy_rate(robot: &Robot, st: &State) -> Checked {
    let (tau, w) = rnea(robot, st, 0.0);
    let power = dot(&tau, &st.qd) + st.base.twist.dot(&w);
    let h = 1e-5;
    let (sp, sm) = (st.at(h), st.at(-h));
    let rate =
        (kinetic(robot, &sp.q, &nu_of(&sp)) - kinetic(robot, &sm.q, &nu_of(&sm))) / (2.0 * h);
    prop_assert!(
        (rate - power).abs() < 1e-6 * power.abs().max(1.0),
        "{}: dT/dt {rate} != power {power}",
        robot.name()
    );
    Ok(())
}

/// The mass matrix from RNEA columns is symmetric positive definite, gives the kinetic energy as
/// 1/2 nu^T M nu, and RNEA is M times the acceleration plus the zero-acceleration bias.
fn mass_matrix_properties(robot: &Robot, st: &State) -> Checked {
    let name = robot.name();
    let m = mass_matrix(robot, &st.base.pose, &st.q);
    let asym = (&m - m.transpose()).amax();
    prop_assert!(
        asym < 1e-12 * m.amax(),
        "{name}: M not symmetric ({asym:.3e})"
    );
    let eig = m.clone().symmetric_eigen().eigenvalues;
    prop_assert!(
        eig.min() > 0.0,
        "{name}: M not positive definite ({})",
        eig.min()
    );
    let nu = DVector::from_vec(nu_of(st));
    let ke = 0.5 * nu.dot(&(&m * &nu));
    let ke_direct = kinetic(robot, &st.q, nu.as_slice());
    prop_assert!(
        (ke - ke_direct).abs() < 1e-10 * ke_direct.max(1.0),
        "{name}: 1/2 nu^T M nu = {ke} but T = {ke_direct}"
    );
    // tau(q, nu, nu') = M nu' + tau(q, nu, 0).
    let (tau, w) = rnea(robot, st, GRAVITY);
    let mut rest = st.at(0.0);
    rest.qdd = vec![0.0; robot.dof()];
    rest.base.accel = Motion::zero();
    let (tau0, w0) = rnea(robot, &rest, GRAVITY);
    let nu_dot: Vec<f64> = motion_vec(&st.base.accel)
        .into_iter()
        .chain(st.qdd.clone())
        .collect();
    let predicted = &m * DVector::from_vec(nu_dot);
    let full: Vec<f64> = wrench_vec(&w).into_iter().chain(tau).collect();
    let bias: Vec<f64> = wrench_vec(&w0).into_iter().chain(tau0).collect();
    for k in 0..full.len() {
        let want = predicted[k] + bias[k];
        prop_assert!(
            (full[k] - want).abs() < 1e-9 * want.abs().max(1.0),
            "{name}: row {k}: rnea {} != M a + b {want}",
            full[k]
        );
    }
    Ok(())
}

/// Lagrange's equations for the joints, every derivative taken numerically: the generalised
/// momentum dT/dqd_j exactly by a unit central difference (T is quadratic in nu), its rate and
/// dT/dq_j by central differences, and the gravity force dV/dq_j from the centre of mass with the
/// base pose fixed.
fn lagrange(robot: &Robot, st: &State) -> Checked {
    let (tau, _) = rnea(robot, st, GRAVITY);
    let momentum = |q: &[f64], nu: &[f64], k: usize| {
        let (mut up, mut down) = (nu.to_vec(), nu.to_vec());
        up[k] += 1.0;
        down[k] -= 1.0;
        (kinetic(robot, q, &up) - kinetic(robot, q, &down)) / 2.0
    };
    let h = 1e-5;
    let (sp, sm) = (st.at(h), st.at(-h));
    let (nu, nup, num) = (nu_of(st), nu_of(&sp), nu_of(&sm));
    let weight = robot.total_mass() * GRAVITY;
    let height = |q: &[f64]| {
        let mut ws = robot.workspace();
        robot.forward_kinematics(&mut ws, &st.base.pose, q);
        weight * robot.center_of_mass(&ws).z
    };
    for j in 0..robot.dof() {
        let p_rate = (momentum(&sp.q, &nup, 6 + j) - momentum(&sm.q, &num, 6 + j)) / (2.0 * h);
        let (mut qp, mut qm) = (st.q.clone(), st.q.clone());
        qp[j] += h;
        qm[j] -= h;
        let dt_dq = (kinetic(robot, &qp, &nu) - kinetic(robot, &qm, &nu)) / (2.0 * h);
        let dv_dq = (height(&qp) - height(&qm)) / (2.0 * h);
        let want = p_rate - dt_dq + dv_dq;
        prop_assert!(
            (tau[j] - want).abs() < 1e-6 * want.abs().max(1.0),
            "{}: joint {j}: rnea {} != Lagrange {want}",
            robot.name(),
            tau[j]
        );
    }
    Ok(())
}

/// Newton-Euler for the whole robot: the contact wrench it needs is the rate of change of its
/// momentum (world axes, about the world origin) minus gravity's wrench.
fn momentum_rate(robot: &Robot, st: &State) -> Checked {
    let n = robot.dof();
    let mut ws = robot.workspace();
    let mut scratch = vec![0.0; n];
    let (base, q, qd, qdd) = (&st.base, &st.q, &st.qd, &st.qdd);
    let needed = robot.required_contact_wrench(
        &mut ws,
        base,
        JointState::new(q, qd, qdd),
        GRAVITY,
        &mut scratch,
    );
    let com = robot.center_of_mass(&ws);
    let momentum_at = |t: f64| {
        let sx = st.at(t);
        let mut ws = robot.workspace();
        let mut tau = vec![0.0; n];
        robot.rnea(
            &mut ws,
            &sx.base,
            JointState::new(&sx.q, &sx.qd, &sx.qdd),
            &[],
            0.0,
            &mut tau,
        );
        robot.momentum_world(&ws)
    };
    let h = 1e-5;
    let (hp, hm) = (momentum_at(h), momentum_at(-h));
    let rate = Wrench::new(
        (hp.moment - hm.moment) / (2.0 * h),
        (hp.force - hm.force) / (2.0 * h),
    );
    let g = Vector3::new(0.0, 0.0, -robot.total_mass() * GRAVITY);
    let want = rate - Wrench::new(com.coords.cross(&g), g);
    let err = (needed.force - want.force)
        .amax()
        .max((needed.moment - want.moment).amax());
    let scale = want.force.amax().max(want.moment.amax()).max(1.0);
    prop_assert!(
        err < 1e-6 * scale,
        "{}: contact wrench off by {err:.3e}",
        robot.name()
    );
    Ok(())
}

fn placement_gap(x: &Placement, y: &Placement) -> f64 {
    (x.rot - y.rot).amax().max((x.pos - y.pos).amax())
}

fn motion_gap(a: &Motion, b: &Motion) -> f64 {
    (a.angular - b.angular)
        .amax()
        .max((a.linear - b.linear).amax())
}

/// Placements: compose with the inverse is the identity, composition is associative and acts on
/// points as the two in turn, the isometry round trip is exact, motions and wrenches go to the
/// child frame and back unchanged, and power does not depend on the frame.
fn placement_algebra([a, b, c]: &[Placement; 3], mo: &Motion, wr: &Wrench) -> Checked {
    let id = Placement::identity();
    prop_assert!(placement_gap(&a.compose(&a.inverse()), &id) < 1e-14);
    prop_assert!(placement_gap(&a.inverse().compose(a), &id) < 1e-14);
    prop_assert!(placement_gap(&a.compose(b).compose(c), &a.compose(&b.compose(c))) < 1e-14);
    prop_assert!(
        placement_gap(&a.compose(b).inverse(), &b.inverse().compose(&a.inverse())) < 1e-14
    );
    let p = Point3::from(c.pos);
    let once = a.compose(b).transform_point(&p);
    let twice = a.transform_point(&b.transform_point(&p));
    prop_assert!((once - twice).amax() < 1e-14);
    prop_assert!(placement_gap(&Placement::from_isometry(&a.to_isometry()), a) < 1e-14);
    let back = a.motion_to_parent(&a.motion_to_child(mo));
    prop_assert!(motion_gap(&back, mo) < 1e-13);
    let wback = a.wrench_to_parent(&a.wrench_to_child(wr));
    prop_assert!(
        (wback.moment - wr.moment)
            .amax()
            .max((wback.force - wr.force).amax())
            < 1e-13
    );
    let power_child = a.motion_to_child(mo).dot(&a.wrench_to_child(wr));
    prop_assert!((power_child - mo.dot(wr)).abs() < 1e-12);
    // A composite placement moves motions as its two parts in turn.
    let via = b.motion_to_child(&a.motion_to_child(mo));
    prop_assert!(motion_gap(&via, &a.compose(b).motion_to_child(mo)) < 1e-13);
    Ok(())
}

/// Forward kinematics places every link at base * (its pose relative to the root).
fn chain_walk(robot: &Robot, st: &State) -> Checked {
    let mut ws = robot.workspace();
    robot.forward_kinematics(&mut ws, &st.base.pose, &st.q);
    for i in 0..robot.links().len() {
        let want = st.base.pose.compose(&robot.pose_in_root(i, &st.q));
        prop_assert!(placement_gap(ws.link_placement(i), &want) < 1e-14);
    }
    Ok(())
}

/// FK -> IK -> FK for one leg: from a start perturbed by up to 0.1 rad per joint, leg IK reaches
/// the sole pose that forward kinematics gave. The 3-joint sagittal legs get in-plane targets
/// because the targets come from their own forward kinematics.
fn ik_round_trip(robot: &Robot, side: &str, unit: &[f64], noise: &[f64]) -> Checked {
    let sole = robot.require_link(&format!("{side}_sole")).expect("sole");
    let chain = Chain::new(robot, sole);
    let mut q = leg_pose(robot, &chain, unit);
    let target = chain.tip_pose(robot, &q);
    for (k, &j) in chain.joints.iter().enumerate() {
        q[j] += noise[k];
    }
    let residual = chain.solve(robot, &target, &mut q);
    prop_assert!(residual.is_ok(), "{} {side}: {residual:?}", robot.name());
    let err = placement_gap(&chain.tip_pose(robot, &q), &target);
    prop_assert!(
        err < 1e-9,
        "{} {side}: IK pose error {err:.3e}",
        robot.name()
    );
    Ok(())
}

/// The weighted split adds up to the total; any other split that does has a larger weighted norm
/// `|x_1|^2 / (1 - s) + |x_2|^2 / s`; at share 0 (1) the second (first) foot carries exactly nothing
/// and the other foot the whole wrench, as in single support.
fn weighted_split(
    total: &Wrench,
    [p1, p2]: &[Point3<f64>; 2],
    s: f64,
    moves: &[Wrench],
) -> Checked {
    let scale = wrench_vec(total).iter().fold(1.0f64, |a, b| a.max(b.abs()));
    let gap = |w: &Wrench| {
        (w.moment - total.moment)
            .amax()
            .max((w.force - total.force).amax())
    };
    let [a, b] = split_weighted(total, p1, p2, s);
    prop_assert!(gap(&(a.about_origin() + b.about_origin())) < 1e-10 * scale);
    let wnorm = |x1: &Wrench, x2: &Wrench| {
        let (v1, v2) = (wrench_vec(x1), wrench_vec(x2));
        dot(&v1, &v1) / (1.0 - s) + dot(&v2, &v2) / s
    };
    let best = wnorm(&a.wrench, &b.wrench);
    for d in moves {
        let d1 = Wrench::new(d.moment_about(p1), d.force);
        let d2 = Wrench::new(-d.moment_about(p2), -d.force);
        prop_assert!(
            wnorm(&(a.wrench + d1), &(b.wrench + d2)) > best * (1.0 - 1e-12),
            "another split has a smaller weighted norm"
        );
    }
    for (share, idle) in [(0.0, 1), (1.0, 0)] {
        let w = split_weighted(total, p1, p2, share);
        prop_assert!(wrench_vec(&w[idle].wrench).iter().all(|v| *v == 0.0));
        prop_assert!(gap(&w[1 - idle].about_origin()) < 1e-10 * scale);
    }
    Ok(())
}

/// The minimum-norm split adds up to the total, and any other split that adds up to the total
/// (some wrench moved from one foot to the other) has a larger norm: the least-norm solution is
/// orthogonal to every such move.
fn least_norm_split(total: &Wrench, [pl, pr]: &[Point3<f64>; 2], moves: &[Wrench]) -> Checked {
    let [l, r] = split_min_norm(total, pl, pr);
    let scale = wrench_vec(total).iter().fold(1.0f64, |a, b| a.max(b.abs()));
    let gap = |w: &Wrench| {
        (w.moment - total.moment)
            .amax()
            .max((w.force - total.force).amax())
    };
    prop_assert!(gap(&(l.about_origin() + r.about_origin())) < 1e-12 * scale);
    let x: Vec<f64> = wrench_vec(&l.wrench)
        .into_iter()
        .chain(wrench_vec(&r.wrench))
        .collect();
    let norm2 = dot(&x, &x);
    for d in moves {
        // Move the wrench d (about the origin) from the right foot to the left one, each part
        // written about its own foot's point as the split's wrenches are.
        let dl = Wrench::new(d.moment_about(pl), d.force);
        let dr = Wrench::new(-d.moment_about(pr), -d.force);
        let z: Vec<f64> = wrench_vec(&dl).into_iter().chain(wrench_vec(&dr)).collect();
        let other: Vec<f64> = x.iter().zip(&z).map(|(a, b)| a + b).collect();
        prop_assert!(
            dot(&other, &other) > norm2,
            "another split has a smaller norm"
        );
        prop_assert!(dot(&x, &z).abs() < 1e-9 * norm2.sqrt().max(1.0) * dot(&z, &z).sqrt());
        // That other split is valid too: it adds up to the total.
        let about_origin =
            |w: Wrench, p: &Point3<f64>| Wrench::new(w.moment + p.coords.cross(&w.force), w.force);
        let sum = about_origin(l.wrench + dl, pl) + about_origin(r.wrench + dr, pr);
        prop_assert!(gap(&sum) < 1e-10 * scale);
    }
    Ok(())
}

/// An axis-aligned rectangle [x0, x1] x [y0, y1].
struct Rect {
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
}

impl Rect {
    /// Inside: the distance to the nearest edge; outside: minus the Euclidean distance to the
    /// rectangle (to a corner in the corner regions).
    fn signed_distance(&self, p: &Point2<f64>) -> f64 {
        let dx = (self.x0 - p.x).max(0.0).max(p.x - self.x1);
        let dy = (self.y0 - p.y).max(0.0).max(p.y - self.y1);
        if dx > 0.0 || dy > 0.0 {
            -(dx * dx + dy * dy).sqrt()
        } else {
            (p.x - self.x0)
                .min(self.x1 - p.x)
                .min(p.y - self.y0)
                .min(self.y1 - p.y)
        }
    }
}

/// Signed distance to the hull of a rectangle's corners (and some interior points, which the
/// hull must drop), against the closed form; at and beyond the corners; at the centre.
fn rectangle_distance(r: &Rect, interior: &[(f64, f64)], points: &[(f64, f64)]) -> Checked {
    let (w, h) = (r.x1 - r.x0, r.y1 - r.y0);
    let mut pts = vec![
        Point2::new(r.x1, r.y1),
        Point2::new(r.x0, r.y0),
        Point2::new(r.x0, r.y1),
        Point2::new(r.x1, r.y0),
    ];
    pts.extend(
        interior
            .iter()
            .map(|(u, v)| Point2::new(r.x0 + u * w, r.y0 + v * h)),
    );
    let poly = ConvexPolygon::hull(&pts);
    prop_assert_eq!(poly.vertices().len(), 4);
    for (px, py) in points {
        let p = Point2::new(*px, *py);
        let (got, want) = (poly.signed_distance(&p), r.signed_distance(&p));
        prop_assert!((got - want).abs() < 1e-12, "at {p:?}: {got} != {want}");
    }
    let centre = Point2::new(r.x0 + w / 2.0, r.y0 + h / 2.0);
    for corner in [Point2::new(r.x0, r.y0), Point2::new(r.x1, r.y1)] {
        prop_assert!(poly.signed_distance(&corner).abs() < 1e-12);
        let out = corner + (corner - centre).normalize() * 0.1;
        prop_assert!((poly.signed_distance(&out) + 0.1).abs() < 1e-12);
    }
    prop_assert!((poly.signed_distance(&centre) - w.min(h) / 2.0).abs() < 1e-12);
    Ok(())
}

/// A leg pose away from the straight-knee singularity: every leg joint within the inner 80 % of
/// its range, the knee bent at least 0.3 rad; the other joints at zero.
fn leg_pose(robot: &Robot, chain: &Chain, unit: &[f64]) -> Vec<f64> {
    let mut q = vec![0.0; robot.dof()];
    for (k, &j) in chain.joints.iter().enumerate() {
        let joint = &robot.joints()[j];
        let (mut lo, mut hi) = (joint.limits.lower, joint.limits.upper);
        if joint.name.ends_with("knee") {
            lo = lo.max(0.3);
        }
        let margin = 0.1 * (hi - lo);
        (lo, hi) = (lo + margin, hi - margin);
        q[j] = lo + unit[k] * (hi - lo);
    }
    q
}
