//! Inverse kinematics of a serial chain from the root link to a tip frame (a leg: pelvis to sole).
//!
//! Two solvers, one answer:
//!
//! - **Closed form**, for a six-joint leg with the classic kid-size geometry, detected from the
//!   URDF when the chain is built ([`Chain::has_closed_form`]): the first three joint axes meet
//!   in one point (a spherical hip), the last two meet in another (the ankle), and the fourth
//!   (the knee) passes through neither. The Robo-Erectus leg has it (hip yaw, roll and pitch
//!   meet; ankle pitch and roll meet; hip pitch, knee and ankle pitch are parallel, which this
//!   solution does not need). Writing the chain as a product of screw motions about the axes at
//!   the zero pose, the knee follows from the hip-ankle distance, the two ankle joints from where
//!   the hip lies seen from the foot, and the three hip joints from what rotation is left: three
//!   of the Paden-Kahan subproblems, up to eight solutions, of which the one nearest the guess
//!   (each angle taken within half a turn of its guess) is kept, so successive samples of a
//!   trajectory stay on one branch as the iterative solver's warm start does. The pose it gives
//!   is checked by forward kinematics; if it misses by more than the tolerance (a target at the
//!   edge of the workspace), the iterative solver polishes it.
//!   A three-joint planar leg (hip pitch, knee and ankle pitch parallel, as the sagittal
//!   model's) has one too: the ankle axis goes where the target puts it, which fixes the knee by
//!   its distance from the hip axis and then the hip; the ankle takes the rest of the rotation.
//! - **Iterative**, for every other chain (a leg whose axes do not meet, a target the closed
//!   form misses): damped Gauss-Newton on the 6-D pose error with the chain's geometric
//!   Jacobian, warm-started from the guess, on fixed-size stack buffers (no allocation).

use super::robot::{JointKind, Robot};
use super::spatial::{Placement, axis_rotation, rotation_log};
use nalgebra::Vector3;

/// Why inverse kinematics gave up.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("inverse kinematics did not converge (residual {residual:.3e})")]
pub struct IkError {
    /// The remaining pose error (m and rad, Euclidean).
    pub residual: f64,
}

/// A chain from the root to a tip link, with its actuated joints.
#[derive(Clone, Debug)]
pub struct Chain {
    /// The tip link (e.g. a sole frame).
    pub tip: usize,
    /// Links from the root (excluded) to the tip (included).
    pub links: Vec<usize>,
    /// Actuated joint indices along the chain, root side first.
    pub joints: Vec<usize>,
    /// The closed-form solver, when the chain has the geometry for it.
    closed: Option<ClosedForm>,
}

/// Largest number of Gauss-Newton steps.
const MAX_ITERATIONS: usize = 40;
/// Pose error (m, rad) at which the solution is accepted.
const TOLERANCE: f64 = 1e-12;
/// Most actuated joints a chain may have for the iterative solver's stack buffers.
const MAX_JOINTS: usize = 12;
/// How far (m) two joint axes may pass from a common point and still count as meeting there.
const MEET_TOLERANCE_M: f64 = 1e-9;
/// Smallest sine of the angle between two axes that must not be parallel.
const MIN_AXIS_SINE: f64 = 1e-3;
/// Largest sine of the angle between two axes that count as parallel (a planar leg's).
const PARALLEL_SINE: f64 = 1e-9;
/// Smallest distance (m) of the knee axis from the hip and the ankle points.
const MIN_KNEE_OFFSET_M: f64 = 1e-4;

/// A closed-form solver, for the chains that have its geometry (see the module docs). One per
/// leg chain, so the variants' sizes do not matter.
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)]
enum ClosedForm {
    /// Six joints: a spherical hip, a knee, a two-axis ankle.
    Spherical(SphericalLeg),
    /// Three parallel joints: a planar leg.
    Planar(PlanarLeg),
}

/// The planar leg's screw axes at the zero pose, all in the root frame: three parallel axes
/// (hip pitch, knee, ankle pitch), no two on one line.
#[derive(Clone, Debug)]
struct PlanarLeg {
    /// The common unit axis direction.
    w: Vector3<f64>,
    /// A point on each joint's axis.
    r: [Vector3<f64>; 3],
    /// A unit vector across the axes.
    across: Vector3<f64>,
    /// The inverse of the tip pose at the zero pose.
    home_inv: Placement,
}

/// The six-joint leg's screw axes at the zero pose, all in the root frame.
#[derive(Clone, Debug)]
struct SphericalLeg {
    /// Unit axis direction of each joint.
    w: [Vector3<f64>; 6],
    /// A point on each joint's axis.
    r: [Vector3<f64>; 6],
    /// Where the three hip axes meet.
    hip: Vector3<f64>,
    /// Where the two ankle axes meet, at the zero pose.
    ankle: Vector3<f64>,
    /// A unit vector across the third hip axis.
    across3: Vector3<f64>,
    /// The inverse of the tip pose at the zero pose.
    home_inv: Placement,
}

/// The screw motion by `angle` about the axis through `r` along unit `w`.
fn screw(w: &Vector3<f64>, r: &Vector3<f64>, angle: f64) -> Placement {
    let rot = axis_rotation(w, angle);
    Placement {
        rot,
        pos: r - rot * r,
    }
}

/// The point nearest both lines (`r1` along `w1`, `r2` along `w2`) and its larger distance from
/// them; None when the lines are (nearly) parallel.
fn meeting_point(
    r1: &Vector3<f64>,
    w1: &Vector3<f64>,
    r2: &Vector3<f64>,
    w2: &Vector3<f64>,
) -> Option<(Vector3<f64>, f64)> {
    let n = w1.cross(w2);
    let s2 = n.norm_squared();
    if s2.sqrt() < MIN_AXIS_SINE {
        return None;
    }
    let d = r2 - r1;
    let t1 = d.cross(w2).dot(&n) / s2;
    let t2 = d.cross(w1).dot(&n) / s2;
    let (p1, p2) = (r1 + w1 * t1, r2 + w2 * t2);
    let mid = (p1 + p2) * 0.5;
    Some((mid, 0.5 * (p1 - p2).norm()))
}

/// Distance of point `p` from the line through `r` along unit `w`.
fn line_distance(p: &Vector3<f64>, r: &Vector3<f64>, w: &Vector3<f64>) -> f64 {
    let d = p - r;
    (d - w * w.dot(&d)).norm()
}

/// Paden-Kahan subproblem 1: the angle about the axis (`w` through `r`) taking `p` to `q`.
fn rotation_to(w: &Vector3<f64>, r: &Vector3<f64>, p: &Vector3<f64>, q: &Vector3<f64>) -> f64 {
    let (u, v) = (p - r, q - r);
    let up = u - w * w.dot(&u);
    let vp = v - w * w.dot(&v);
    w.dot(&up.cross(&vp)).atan2(up.dot(&vp))
}

/// Paden-Kahan subproblem 2: the angles `(a1, a2)` with `screw(w1, a1) screw(w2, a2) p = q`, for
/// two axes meeting at `r`; none, one or two pairs.
fn two_rotations(
    w1: &Vector3<f64>,
    w2: &Vector3<f64>,
    r: &Vector3<f64>,
    p: &Vector3<f64>,
    q: &Vector3<f64>,
) -> ([(f64, f64); 2], usize) {
    let (u, v) = (p - r, q - r);
    let c = w1.dot(w2);
    let den = c * c - 1.0;
    let alpha = (c * w2.dot(&u) - w1.dot(&v)) / den;
    let beta = (c * w1.dot(&v) - w2.dot(&u)) / den;
    let n = w1.cross(w2);
    let g2 = (u.norm_squared() - alpha * alpha - beta * beta - 2.0 * alpha * beta * c)
        / n.norm_squared();
    let scale = u.norm_squared().max(v.norm_squared()).max(1e-300);
    if g2 < -1e-9 * scale {
        return ([(0.0, 0.0); 2], 0);
    }
    let gamma = g2.max(0.0).sqrt();
    let mut out = [(0.0, 0.0); 2];
    let count = if gamma == 0.0 { 1 } else { 2 };
    for (k, sign) in [1.0, -1.0].iter().take(count).enumerate() {
        let mid = r + w1 * alpha + w2 * beta + n * (sign * gamma);
        out[k] = (rotation_to(w1, r, &mid, q), rotation_to(w2, r, p, &mid));
    }
    (out, count)
}

/// Paden-Kahan subproblem 3: the angles about the axis (`w` through `r`) that put `p` at
/// distance `delta` from `d`; none, one or two.
fn rotations_at_distance(
    w: &Vector3<f64>,
    r: &Vector3<f64>,
    p: &Vector3<f64>,
    d: &Vector3<f64>,
    delta: f64,
) -> ([f64; 2], usize) {
    let (u, v) = (p - r, d - r);
    let up = u - w * w.dot(&u);
    let vp = v - w * w.dot(&v);
    let along = w.dot(&(p - d));
    let dp2 = delta * delta - along * along;
    let (nu, nv) = (up.norm(), vp.norm());
    let theta0 = w.dot(&up.cross(&vp)).atan2(up.dot(&vp));
    let cos = (nu * nu + nv * nv - dp2) / (2.0 * nu * nv);
    if !cos.is_finite() || cos.abs() > 1.0 + 1e-9 {
        return ([0.0; 2], 0);
    }
    let spread = cos.clamp(-1.0, 1.0).acos();
    if spread == 0.0 {
        ([theta0, theta0], 1)
    } else {
        ([theta0 - spread, theta0 + spread], 2)
    }
}

/// `angle` moved by whole turns to within half a turn of `near`.
fn nearest_turn(angle: f64, near: f64) -> f64 {
    let turn = std::f64::consts::TAU;
    angle + turn * ((near - angle) / turn).round()
}

/// Axis directions, points on the axes, and the tip pose, at the zero pose.
type ZeroPoseAxes<const N: usize> = ([Vector3<f64>; N], [Vector3<f64>; N], Placement);

/// The chain's revolute axes at the zero pose in the root frame (direction, a point) and the tip
/// pose there; None unless the chain's actuated joints are exactly `N` revolute joints.
fn zero_pose_axes<const N: usize>(
    robot: &Robot,
    links: &[usize],
    joints: &[usize],
) -> Option<ZeroPoseAxes<N>> {
    if joints.len() != N {
        return None;
    }
    let mut pose = Placement::identity();
    let mut w = [Vector3::zeros(); N];
    let mut r = [Vector3::zeros(); N];
    let mut n = 0;
    for &l in links {
        let Some(joint) = robot.links[l].joint.as_ref() else {
            continue;
        };
        pose = pose.compose(&joint.placement(0.0));
        if let JointKind::Revolute { .. } = joint.kind {
            if n == N {
                return None;
            }
            w[n] = (pose.rot * joint.axis).normalize();
            r[n] = pose.pos;
            n += 1;
        }
    }
    (n == N).then_some((w, r, pose))
}

impl ClosedForm {
    /// The closed-form solver of the chain `links` (root side first) with actuated `joints`,
    /// when it has the geometry of one (see the module docs).
    fn detect(robot: &Robot, links: &[usize], joints: &[usize]) -> Option<ClosedForm> {
        SphericalLeg::detect(robot, links, joints)
            .map(ClosedForm::Spherical)
            .or_else(|| PlanarLeg::detect(robot, links, joints).map(ClosedForm::Planar))
    }

    /// The chain's joint angles (chain order, the first `guess.len()` of the array) that put the
    /// tip at `target`, near `guess`; None when the target is out of reach.
    fn solve(&self, target: &Placement, guess: &[f64]) -> Option<[f64; 6]> {
        match self {
            ClosedForm::Spherical(leg) => leg.solve(target, guess.try_into().ok()?),
            ClosedForm::Planar(leg) => {
                let q = leg.solve(target, guess.try_into().ok()?)?;
                Some([q[0], q[1], q[2], 0.0, 0.0, 0.0])
            }
        }
    }
}

impl PlanarLeg {
    /// The planar solver of a chain of three revolute joints with parallel axes, no two of them
    /// on one line.
    fn detect(robot: &Robot, links: &[usize], joints: &[usize]) -> Option<PlanarLeg> {
        let (w, r, home) = zero_pose_axes::<3>(robot, links, joints)?;
        let parallel = w[1..].iter().all(|v| w[0].cross(v).norm() < PARALLEL_SINE);
        let apart = line_distance(&r[1], &r[0], &w[0]) >= MIN_KNEE_OFFSET_M
            && line_distance(&r[2], &r[1], &w[0]) >= MIN_KNEE_OFFSET_M;
        if !(parallel && apart) {
            return None;
        }
        let w0 = w[0];
        let helper = if w0.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        Some(PlanarLeg {
            w: w0,
            r,
            across: w0.cross(&helper).normalize(),
            home_inv: home.inverse(),
        })
    }

    /// The angles that put the tip at `target`, near `guess`. With `g` the screw product the
    /// target asks for: the ankle axis's point goes where `g` takes it, which fixes the knee by
    /// its distance from the hip axis (two branches, the one nearer the guess kept) and then the
    /// hip by the direction; the ankle takes what is left of `g`'s rotation about the common axis.
    /// A target out of the plane is not reached: the caller's check of the pose sends it on to
    /// the iterative solver.
    fn solve(&self, target: &Placement, guess: &[f64; 3]) -> Option<[f64; 3]> {
        let (w, r) = (&self.w, &self.r);
        let g = target.compose(&self.home_inv);
        let ankle_to = g.rot * r[2] + g.pos;
        let d = ankle_to - r[0];
        let in_plane = d - w * w.dot(&d);
        let along = w.dot(&(r[2] - r[0]));
        let reach = (in_plane.norm_squared() + along * along).sqrt();
        let (knees, nk) = rotations_at_distance(w, &r[1], &r[2], &r[0], reach);
        let q2 = nearest(&knees[..nk], |&a| {
            (nearest_turn(a, guess[1]) - guess[1]).abs()
        })?;
        let q2 = nearest_turn(q2, guess[1]);
        let e2 = screw(w, &r[1], q2);
        let ankle_now = e2.rot * r[2] + e2.pos;
        let q1 = nearest_turn(rotation_to(w, &r[0], &ankle_now, &ankle_to), guess[0]);
        let turned = g.rot * self.across;
        let total = w
            .dot(&self.across.cross(&turned))
            .atan2(self.across.dot(&turned));
        let q3 = nearest_turn(total - q1 - q2, guess[2]);
        Some([q1, q2, q3])
    }
}

impl SphericalLeg {
    /// The six-joint solver of the chain `links` (root side first) with actuated `joints`,
    /// when it has the geometry (see the module docs).
    fn detect(robot: &Robot, links: &[usize], joints: &[usize]) -> Option<SphericalLeg> {
        let (w, r, pose) = zero_pose_axes::<6>(robot, links, joints)?;
        let (hip, gap) = meeting_point(&r[0], &w[0], &r[1], &w[1])?;
        let hip_ok = gap < MEET_TOLERANCE_M
            && line_distance(&hip, &r[2], &w[2]) < MEET_TOLERANCE_M
            && w[0].cross(&w[2]).norm() >= MIN_AXIS_SINE
            && w[1].cross(&w[2]).norm() >= MIN_AXIS_SINE;
        let (ankle, gap) = meeting_point(&r[4], &w[4], &r[5], &w[5])?;
        let ankle_ok = gap < MEET_TOLERANCE_M;
        let knee_ok = line_distance(&hip, &r[3], &w[3]) >= MIN_KNEE_OFFSET_M
            && line_distance(&ankle, &r[3], &w[3]) >= MIN_KNEE_OFFSET_M;
        if !(hip_ok && ankle_ok && knee_ok) {
            return None;
        }
        let helper = if w[2].x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let across3 = w[2].cross(&helper).normalize();
        Some(SphericalLeg {
            w,
            r,
            hip,
            ankle,
            across3,
            home_inv: pose.inverse(),
        })
    }

    /// The joint angles (chain order) that put the tip at `target`, near `guess`; None when the
    /// target is out of reach. Each stage keeps its solution nearest the guess (the knee, then
    /// the ankle pair, then the hip pair): the branches differ by far more than a guess does.
    fn solve(&self, target: &Placement, guess: &[f64; 6]) -> Option<[f64; 6]> {
        let (w, r) = (&self.w, &self.r);
        let g = target.compose(&self.home_inv);
        let g_inv = g.inverse();
        let ankle_now = g.rot * self.ankle + g.pos;
        let reach = (ankle_now - self.hip).norm();
        let (knees, nk) = rotations_at_distance(&w[3], &r[3], &self.ankle, &self.hip, reach);
        let q4 = nearest(&knees[..nk], |&a| {
            (nearest_turn(a, guess[3]) - guess[3]).abs()
        })?;
        let q4 = nearest_turn(q4, guess[3]);
        let e4 = screw(&w[3], &r[3], q4);
        let e4_inv = e4.inverse();
        let hip_in_shank = e4_inv.rot * self.hip + e4_inv.pos;
        let hip_from_foot = g_inv.rot * self.hip + g_inv.pos;
        let (ankles, na) = two_rotations(&w[4], &w[5], &self.ankle, &hip_from_foot, &hip_in_shank);
        let pair_gap = |(a, b): (f64, f64), i: usize| {
            (nearest_turn(a, guess[i]) - guess[i]).powi(2)
                + (nearest_turn(b, guess[i + 1]) - guess[i + 1]).powi(2)
        };
        let (q5, q6) = nearest(&ankles[..na], |&p| pair_gap(p, 4))?;
        let (q5, q6) = (nearest_turn(q5, guess[4]), nearest_turn(q6, guess[5]));
        let e456 = e4
            .compose(&screw(&w[4], &r[4], q5))
            .compose(&screw(&w[5], &r[5], q6));
        let g1 = g.compose(&e456.inverse());
        let p3 = self.hip + w[2];
        let p3_to = g1.rot * p3 + g1.pos;
        let (hips, nh) = two_rotations(&w[0], &w[1], &self.hip, &p3, &p3_to);
        let (q1, q2) = nearest(&hips[..nh], |&p| pair_gap(p, 0))?;
        let (q1, q2) = (nearest_turn(q1, guess[0]), nearest_turn(q2, guess[1]));
        let e12 = screw(&w[0], &r[0], q1).compose(&screw(&w[1], &r[1], q2));
        let rest = e12.inverse().compose(&g1);
        let p = self.hip + self.across3;
        let p_to = rest.rot * p + rest.pos;
        let q3 = nearest_turn(rotation_to(&w[2], &self.hip, &p, &p_to), guess[2]);
        Some([q1, q2, q3, q4, q5, q6])
    }
}

/// The item of `items` with the smallest `gap`; None when there is none.
fn nearest<T: Copy>(items: &[T], gap: impl Fn(&T) -> f64) -> Option<T> {
    items
        .iter()
        .copied()
        .min_by(|a, b| gap(a).total_cmp(&gap(b)))
}

/// The pose error (m and rad, Euclidean) of `pose` against `target`.
fn pose_error(target: &Placement, pose: &Placement) -> f64 {
    let dp = target.pos - pose.pos;
    let dr = rotation_log(&(target.rot * pose.rot.transpose()));
    (dp.norm_squared() + dr.norm_squared()).sqrt()
}

/// Solve `h x = b` in place for symmetric positive definite `h` (n x n, top-left of the
/// buffers) by Cholesky; false when `h` is not positive definite.
fn cholesky_solve(
    h: &mut [[f64; MAX_JOINTS]; MAX_JOINTS],
    b: &mut [f64; MAX_JOINTS],
    n: usize,
) -> bool {
    for j in 0..n {
        let d = h[j][..j].iter().fold(h[j][j], |d, v| d - v * v);
        if d.is_nan() || d <= 0.0 {
            return false;
        }
        let d = d.sqrt();
        h[j][j] = d;
        for i in j + 1..n {
            let s = h[i][..j]
                .iter()
                .zip(&h[j][..j])
                .fold(h[i][j], |s, (a, b)| s - a * b);
            h[i][j] = s / d;
        }
    }
    for i in 0..n {
        let s = h[i][..i]
            .iter()
            .zip(&b[..i])
            .fold(b[i], |s, (a, v)| s - a * v);
        b[i] = s / h[i][i];
    }
    for i in (0..n).rev() {
        let s = (i + 1..n).fold(b[i], |s, k| s - h[k][i] * b[k]);
        b[i] = s / h[i][i];
    }
    true
}

impl Chain {
    /// The chain from the root to `tip`, with its closed-form solver when it has the geometry.
    pub fn new(robot: &Robot, tip: usize) -> Chain {
        let links = robot.chain_links(tip);
        let joints = robot.chain_joints(tip);
        let closed = ClosedForm::detect(robot, &links, &joints);
        Chain {
            tip,
            links,
            joints,
            closed,
        }
    }

    /// The same chain without its closed-form solver: every solve is iterative.
    pub fn iterative_only(&self) -> Chain {
        Chain {
            closed: None,
            ..self.clone()
        }
    }

    /// Whether the chain has the closed-form geometry (and [`Chain::solve`] uses it).
    pub fn has_closed_form(&self) -> bool {
        self.closed.is_some()
    }

    /// Pose of the tip in the root frame, and the Jacobian columns (linear; angular in root axes)
    /// for this chain's joints, written into `jac` (row r of column c at `jac[c][r]`).
    fn pose_and_jacobian(
        &self,
        robot: &Robot,
        q: &[f64],
        jac: &mut [[f64; 6]; MAX_JOINTS],
    ) -> Placement {
        let mut pose = Placement::identity();
        let mut axes: [(Vector3<f64>, Vector3<f64>); MAX_JOINTS] =
            [(Vector3::zeros(), Vector3::zeros()); MAX_JOINTS];
        let mut n = 0;
        for &l in &self.links {
            let Some(joint) = robot.links[l].joint.as_ref() else {
                continue;
            };
            pose = pose.compose(&joint.placement(robot.joint_value(l, q)));
            if joint.index().is_some() && n < axes.len() {
                axes[n] = (pose.rot * joint.axis, pose.pos);
                n += 1;
            }
        }
        for (c, (a, o)) in axes.iter().take(n).enumerate() {
            let lin = a.cross(&(pose.pos - o));
            for r in 0..3 {
                jac[c][r] = lin[r];
                jac[c][r + 3] = a[r];
            }
        }
        pose
    }

    /// Pose of the tip in the root frame at `q`.
    pub fn tip_pose(&self, robot: &Robot, q: &[f64]) -> Placement {
        robot.pose_in_root(self.tip, q)
    }

    /// Solve for the chain's joints so the tip reaches `target` (root frame), starting from and
    /// writing into `q` (the full joint vector; other joints untouched). Returns the residual.
    /// Closed form when the chain has it (the solution nearest `q`), else iterative from `q`.
    pub fn solve(&self, robot: &Robot, target: &Placement, q: &mut [f64]) -> Result<f64, IkError> {
        if let Some(cf) = &self.closed {
            let mut guess = [0.0; 6];
            for (g, &j) in guess.iter_mut().zip(&self.joints) {
                *g = q[j];
            }
            if let Some(sol) = cf.solve(target, &guess[..self.joints.len()]) {
                for (&v, &j) in sol.iter().zip(&self.joints) {
                    q[j] = v;
                }
                let residual = pose_error(target, &self.tip_pose(robot, q));
                if residual < TOLERANCE {
                    return Ok(residual);
                }
                // Near the workspace's edge: polish from the closed form's answer.
                return self.solve_iterative(robot, target, q);
            }
        }
        self.solve_iterative(robot, target, q)
    }

    /// The iterative solver alone (damped Gauss-Newton from `q`), whatever the chain's geometry.
    pub fn solve_iterative(
        &self,
        robot: &Robot,
        target: &Placement,
        q: &mut [f64],
    ) -> Result<f64, IkError> {
        let n = self.joints.len().min(MAX_JOINTS);
        let mut jac = [[0.0; 6]; MAX_JOINTS];
        let mut residual = f64::INFINITY;
        for _ in 0..MAX_ITERATIONS {
            let pose = self.pose_and_jacobian(robot, q, &mut jac);
            let dp = target.pos - pose.pos;
            let dr = rotation_log(&(target.rot * pose.rot.transpose()));
            let e = [dp.x, dp.y, dp.z, dr.x, dr.y, dr.z];
            residual = e.iter().map(|v| v * v).sum::<f64>().sqrt();
            if !residual.is_finite() {
                break;
            }
            if residual < TOLERANCE {
                return Ok(residual);
            }
            let damping = if residual > 1e-3 { 1e-6 } else { 1e-12 };
            // The normal equations (J^T J + damping I) step = J^T e.
            let mut h = [[0.0; MAX_JOINTS]; MAX_JOINTS];
            let mut step = [0.0; MAX_JOINTS];
            for a in 0..n {
                for b in 0..=a {
                    let v: f64 = (0..6).map(|k| jac[a][k] * jac[b][k]).sum();
                    h[a][b] = v;
                    h[b][a] = v;
                }
                h[a][a] += damping;
                step[a] = (0..6).map(|k| jac[a][k] * e[k]).sum();
            }
            if !cholesky_solve(&mut h, &mut step, n) {
                break;
            }
            // Limit a step to 0.5 rad so a far target cannot throw the leg onto another branch.
            let largest = step[..n].iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let scale = (0.5 / largest.max(1e-300)).min(1.0);
            for (k, &j) in self.joints.iter().take(n).enumerate() {
                q[j] += step[k] * scale;
            }
        }
        // A least-squares chain (fewer joints than 6) can stall above the tolerance when the
        // target is exactly reachable only up to rounding: accept a tiny residual.
        if residual < 1e-9 {
            Ok(residual)
        } else {
            Err(IkError { residual })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};

    /// The checked-in `urdf/<name>.urdf` (the model layer reads files, not the app's embedded
    /// copies).
    fn robot(name: &str) -> Robot {
        let path = format!("{}/urdf/{name}.urdf", env!("CARGO_MANIFEST_DIR"));
        Robot::from_urdf_file(&path).expect("loads")
    }

    fn leg(robot: &Robot, side: &str) -> Chain {
        Chain::new(
            robot,
            robot.link_index(&format!("{side}_sole")).expect("sole"),
        )
    }

    /// A leg pose away from the straight-knee singularity: every leg joint within the inner 80 %
    /// of its range, the knee bent at least 0.3 rad; the other joints at zero.
    fn leg_pose(robot: &Robot, chain: &Chain, rng: &mut StdRng) -> Vec<f64> {
        let mut q = vec![0.0; robot.dof()];
        for &j in &chain.joints {
            let joint = &robot.joints()[j];
            let (mut lo, hi) = (joint.limits.lower, joint.limits.upper);
            if joint.name.ends_with("knee") {
                lo = lo.max(0.3);
            }
            let margin = 0.1 * (hi - lo);
            q[j] = rng.random_range(lo + margin..hi - margin);
        }
        q
    }

    /// The Robo-Erectus legs have the spherical-hip geometry, the sagittal model's 3-joint legs
    /// the planar one; a planar leg with its ankle axis turned off parallel has neither.
    #[test]
    fn the_closed_form_is_found_where_the_geometry_is() {
        let re = robot("robo_erectus");
        for side in ["left", "right"] {
            let chain = leg(&re, side);
            assert!(matches!(chain.closed, Some(ClosedForm::Spherical(_))));
            let chain = leg(&robot("re_sagittal7"), side);
            assert!(matches!(chain.closed, Some(ClosedForm::Planar(_))));
        }
        let path = format!("{}/urdf/re_sagittal7.urdf", env!("CARGO_MANIFEST_DIR"));
        let text = std::fs::read_to_string(path).expect("the checked-in URDF");
        let at = text
            .find("<joint name=\"left_ankle_pitch\"")
            .expect("joint");
        let axis = at
            + text[at..]
                .find("<axis xyz=\"0.0 1.0 0.0\"/>")
                .expect("axis");
        let len = "<axis xyz=\"0.0 1.0 0.0\"/>".len();
        let edited = format!(
            "{}<axis xyz=\"0.1 1.0 0.0\"/>{}",
            &text[..axis],
            &text[axis + len..]
        );
        let skewed = Robot::from_urdf_str(&edited).expect("edited URDF");
        assert!(!leg(&skewed, "left").has_closed_form());
        assert!(leg(&skewed, "right").has_closed_form());
    }

    /// On 2,000 random leg poses of each leg of both robots, from a guess up to 0.1 rad off in
    /// every joint: the closed form's own answer (before any polish) reaches the sole pose
    /// forward kinematics gave within 1e-12, and equals the iterative solver's answer from the
    /// same guess within 1e-9 rad (the same branch).
    #[test]
    fn the_closed_form_agrees_with_forward_kinematics_and_the_iterative_solver() {
        for (name, side) in [
            ("robo_erectus", "left"),
            ("robo_erectus", "right"),
            ("re_sagittal7", "left"),
            ("re_sagittal7", "right"),
        ] {
            let re = robot(name);
            let mut rng = StdRng::seed_from_u64(14);
            let chain = leg(&re, side);
            let cf = chain.closed.as_ref().expect("closed form");
            let mut worst_pose: f64 = 0.0;
            let mut worst_gap: f64 = 0.0;
            for _ in 0..2000 {
                let truth = leg_pose(&re, &chain, &mut rng);
                let target = chain.tip_pose(&re, &truth);
                let mut guess = truth.clone();
                for &j in &chain.joints {
                    guess[j] += rng.random_range(-0.1..0.1);
                }
                let g: Vec<f64> = chain.joints.iter().map(|&j| guess[j]).collect();
                let sol = cf.solve(&target, &g).expect("reachable");
                let mut q = guess.clone();
                for (k, &j) in chain.joints.iter().enumerate() {
                    q[j] = sol[k];
                }
                worst_pose = worst_pose.max(pose_error(&target, &chain.tip_pose(&re, &q)));
                let mut it = guess.clone();
                chain
                    .solve_iterative(&re, &target, &mut it)
                    .expect("iterative converges");
                for &j in &chain.joints {
                    worst_gap = worst_gap.max((it[j] - q[j]).abs());
                }
                let mut full = guess.clone();
                chain.solve(&re, &target, &mut full).expect("solve");
                assert!(pose_error(&target, &chain.tip_pose(&re, &full)) < TOLERANCE);
            }
            assert!(
                worst_pose < 1e-12,
                "{name} {side}: closed-form pose error {worst_pose:.3e}"
            );
            assert!(
                worst_gap < 1e-9,
                "{name} {side}: closed form vs iterative {worst_gap:.3e} rad"
            );
        }
    }

    /// A leg whose ankle axes do not meet (the ankle roll joint moved 1 cm below the ankle
    /// pitch axis) has no closed form: `solve` falls back to the iterative solver and still
    /// reaches every target.
    #[test]
    fn a_leg_without_the_geometry_falls_back_to_the_iterative_solver() {
        let text = std::fs::read_to_string(format!(
            "{}/urdf/robo_erectus.urdf",
            env!("CARGO_MANIFEST_DIR")
        ))
        .expect("the checked-in URDF");
        let at = text.find("<joint name=\"left_ankle_roll\"").expect("joint");
        let origin = at
            + text[at..]
                .find("<origin xyz=\"0.0 0.0 0.0\"")
                .expect("origin");
        let edited = format!(
            "{}<origin xyz=\"0.0 0.0 -0.01\"{}",
            &text[..origin],
            &text[origin + "<origin xyz=\"0.0 0.0 0.0\"".len()..]
        );
        let robot = Robot::from_urdf_str(&edited).expect("edited URDF");
        let chain = leg(&robot, "left");
        assert!(!chain.has_closed_form());
        assert!(leg(&robot, "right").has_closed_form());
        let mut rng = StdRng::seed_from_u64(7);
        for _ in 0..200 {
            let truth = leg_pose(&robot, &chain, &mut rng);
            let target = chain.tip_pose(&robot, &truth);
            let mut q = truth.clone();
            for &j in &chain.joints {
                q[j] += rng.random_range(-0.1..0.1);
            }
            chain.solve(&robot, &target, &mut q).expect("iterative");
            assert!(pose_error(&target, &chain.tip_pose(&robot, &q)) < TOLERANCE);
        }
    }

    /// An unreachable target (the sole 1 m below the hip) is refused by both solvers alike.
    #[test]
    fn an_unreachable_target_is_an_error() {
        let re = robot("robo_erectus");
        let chain = leg(&re, "left");
        let mut q = vec![0.0; re.dof()];
        let mut target = chain.tip_pose(&re, &q);
        target.pos.z -= 1.0;
        assert!(chain.solve(&re, &target, &mut q).is_err());
    }
}
