//! Left/right mirroring of joint vectors. Reflecting the robot in its sagittal plane (y -> -y)
//! maps a rotation about axis `a` to a rotation by the same angle about `(-a_x, a_y, -a_z)`, so a
//! joint's mirror partner (its pair in the robot's roles, itself when it is in no pair) gets the
//! angle times the dot product of that reflected axis with the partner's axis: -1 for roll and
//! yaw, +1 for pitch.

use crate::model::{ModelError, Placement, Robot, RobotRoles};
use nalgebra::Vector3;

/// The mirror map of a robot's joints.
#[derive(Clone, Debug, PartialEq)]
pub struct Mirror {
    partner: Vec<usize>,
    sign: Vec<f64>,
}

impl Mirror {
    /// Build from the roles' mirror pairs and the joints' axes.
    pub fn new(robot: &Robot, roles: &RobotRoles) -> Result<Mirror, ModelError> {
        let n = robot.dof();
        let zero = vec![0.0; n];
        let axes: Vec<Vector3<f64>> = robot
            .joints()
            .iter()
            .map(|j| {
                let link = &robot.links()[j.link];
                let axis = link.joint.as_ref().map_or(Vector3::z(), |lj| lj.axis);
                let pose: Placement = robot.pose_in_root(j.link, &zero);
                pose.rot * axis
            })
            .collect();
        let mut partner: Vec<usize> = (0..n).collect();
        for (i, pair) in roles.mirror.iter().enumerate() {
            let [a, b] = [0, 1].map(|k| {
                robot.joint_index(&pair[k]).ok_or_else(|| ModelError::Role {
                    role: format!("mirror[{i}][{k}]"),
                    problem: format!("joint '{}' is not in the URDF", pair[k]),
                })
            });
            let (a, b) = (a?, b?);
            partner[a] = b;
            partner[b] = a;
        }
        let sign = (0..n)
            .map(|i| {
                let a = axes[i];
                let reflected = Vector3::new(-a.x, a.y, -a.z);
                reflected.dot(&axes[partner[i]]).signum()
            })
            .collect();
        Ok(Mirror { partner, sign })
    }

    /// Whether every joint's limits are its mirror partner's, mirrored: the same speed and
    /// effort, and the same position range, negated and swapped where the mirror negates the
    /// angle.
    pub fn limits_mirrored(&self, robot: &Robot) -> bool {
        let joints = robot.joints();
        let same = |a: f64, b: f64| a == b || (a - b).abs() <= 1e-12 * a.abs().max(b.abs());
        (0..joints.len()).all(|i| {
            let (a, b) = (&joints[i].limits, &joints[self.partner[i]].limits);
            let (lower, upper) = if self.sign[i] > 0.0 {
                (a.lower, a.upper)
            } else {
                (-a.upper, -a.lower)
            };
            same(lower, b.lower)
                && same(upper, b.upper)
                && same(a.velocity, b.velocity)
                && same(a.effort, b.effort)
        })
    }

    /// `out = mirror(q)`.
    pub fn apply(&self, q: &[f64], out: &mut [f64]) {
        for (i, v) in q.iter().enumerate() {
            out[self.partner[i]] = self.sign[i] * v;
        }
    }

    /// The mirror image of `q`.
    pub fn mirrored(&self, q: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; q.len()];
        self.apply(q, &mut out);
        out
    }
}
