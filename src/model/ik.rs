//! Inverse kinematics of a serial chain from the root link to a tip frame (a leg: pelvis to sole).
//! Damped Gauss-Newton on the 6-D pose error with the chain's geometric Jacobian, warm-started
//! from a given guess so that successive samples of a trajectory stay on one smooth branch.
//! Works for the 6-joint legs of the 23-DOF robot (square Jacobian) and for the 3-joint planar legs
//! of the sagittal model (least squares, exact when the target lies in the leg's plane).

use super::robot::Robot;
use super::spatial::{Placement, rotation_log};
use nalgebra::{DMatrix, DVector, Vector3};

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
}

/// Largest number of Gauss-Newton steps.
const MAX_ITERATIONS: usize = 40;
/// Pose error (m, rad) at which the solution is accepted.
const TOLERANCE: f64 = 1e-12;

impl Chain {
    /// The chain from the root to `tip`.
    pub fn new(robot: &Robot, tip: usize) -> Chain {
        Chain {
            tip,
            links: robot.chain_links(tip),
            joints: robot.chain_joints(tip),
        }
    }

    /// Pose of the tip in the root frame, and the Jacobian columns (linear; angular in root axes)
    /// for this chain's joints, written into `jac` (6 x n).
    fn pose_and_jacobian(&self, robot: &Robot, q: &[f64], jac: &mut DMatrix<f64>) -> Placement {
        let mut pose = Placement::identity();
        let mut axes: [(Vector3<f64>, Vector3<f64>); 12] =
            [(Vector3::zeros(), Vector3::zeros()); 12];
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
                jac[(r, c)] = lin[r];
                jac[(r + 3, c)] = a[r];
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
    pub fn solve(&self, robot: &Robot, target: &Placement, q: &mut [f64]) -> Result<f64, IkError> {
        let n = self.joints.len();
        let mut jac = DMatrix::<f64>::zeros(6, n);
        let mut residual = f64::INFINITY;
        for _ in 0..MAX_ITERATIONS {
            let pose = self.pose_and_jacobian(robot, q, &mut jac);
            let dp = target.pos - pose.pos;
            let dr = rotation_log(&(target.rot * pose.rot.transpose()));
            let e = DVector::from_column_slice(&[dp.x, dp.y, dp.z, dr.x, dr.y, dr.z]);
            residual = e.norm();
            if !residual.is_finite() {
                break;
            }
            if residual < TOLERANCE {
                return Ok(residual);
            }
            let jt = jac.transpose();
            let damping = if residual > 1e-3 { 1e-6 } else { 1e-12 };
            let h = &jt * &jac + DMatrix::<f64>::identity(n, n) * damping;
            let step = match h.cholesky() {
                Some(c) => c.solve(&(&jt * e)),
                None => break,
            };
            // Limit a step to 0.5 rad so a far target cannot throw the leg onto another branch.
            let scale = (0.5 / step.amax().max(1e-300)).min(1.0);
            for (k, &j) in self.joints.iter().enumerate() {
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
