//! Left/right mirroring of joint vectors. Reflecting the robot in its sagittal plane (y -> -y)
//! maps a rotation about axis `a` to a rotation by the same angle about `(-a_x, a_y, -a_z)`, so a
//! joint's mirror partner (the `right_` joint for a `left_` one, itself otherwise) gets the angle
//! times the dot product of that reflected axis with the partner's axis: -1 for roll and yaw, +1
//! for pitch.

use crate::model::{ModelError, Placement, Robot};
use nalgebra::Vector3;

/// The mirror map of a robot's joints.
#[derive(Clone, Debug, PartialEq)]
pub struct Mirror {
    partner: Vec<usize>,
    sign: Vec<f64>,
}

impl Mirror {
    /// Build from the joint names and axes.
    pub fn new(robot: &Robot) -> Result<Mirror, ModelError> {
        let n = robot.dof();
        let names = robot.joint_names();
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
        let mut partner = vec![0; n];
        let mut sign = vec![1.0; n];
        for (i, name) in names.iter().enumerate() {
            let other = if let Some(rest) = name.strip_prefix("left_") {
                format!("right_{rest}")
            } else if let Some(rest) = name.strip_prefix("right_") {
                format!("left_{rest}")
            } else {
                name.clone()
            };
            let p = robot.require_joint(&other)?;
            partner[i] = p;
            let a = axes[i];
            let reflected = Vector3::new(-a.x, a.y, -a.z);
            sign[i] = reflected.dot(&axes[p]).signum();
        }
        Ok(Mirror { partner, sign })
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
