//! The servo model: what a position servo does under load, so that the angles the node commands
//! make the joints reach the angles the gait planned.
//!
//! A hobby servo is a proportional position loop with a geared DC motor. It pushes with a torque
//! that grows with its angle error and reaches the stall torque (the URDF's `effort`) at a small
//! error, its proportional band `e_stall` (about 3 degrees for a digital servo). Its stiffness is
//! therefore `k = effort / e_stall` (2.94 N m / 3 deg = 56 N m/rad here), and a joint that must
//! carry the torque `tau` settles `tau / k` short of its command. A gait planned at 75-80 % of the
//! stall torque sags 2-3 degrees at the stance knee and ankle under that rule, enough to roll the
//! robot over the edge of its sole (the MuJoCo walk, issue 5). The motor also has to accelerate its
//! own rotor, whose inertia the gear train reflects to the joint (`I_r`, rotor inertia times the
//! gear ratio squared: about 0.01 kg m^2 for a 30 kg cm servo with a ~300:1 train).
//!
//! So the actuator torque at a joint is `tau_a = tau + I_r qdd` (`tau` from the rigid-body
//! dynamics of the URDF, which has no rotors), the torque limits apply to `tau_a`, and the node
//! commands `q_cmd = q + tau_a / k = q + e_stall tau_a / effort`: the planned angle plus the
//! deflection at which the servo produces the torque the plan needs. With `e_stall = 0` the model
//! is off (a stiff, torque-controlled or externally compensated actuator): `q_cmd = q`.
//!
//! Calibrate `e_stall` on the robot: hold a joint against a known torque (a weight on a lever) and
//! read the deflection; `e_stall = deflection x effort / torque`.

use crate::model::Robot;

/// The servo model's two numbers (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ServoModel {
    /// Angle error at which a servo gives its stall torque (the URDF effort), rad; 0: no model.
    pub stall_error_rad: f64,
    /// Rotor inertia reflected to the joint, kg m^2.
    pub rotor_inertia_kg_m2: f64,
}

impl Default for ServoModel {
    /// A digital hobby servo of the Robo-Erectus class: stall at 3 deg, 0.01 kg m^2 reflected.
    fn default() -> Self {
        ServoModel {
            stall_error_rad: 3f64.to_radians(),
            rotor_inertia_kg_m2: 0.01,
        }
    }
}

impl ServoModel {
    /// No servo model: commands are the planned angles, actuator torques the rigid-body ones.
    pub const NONE: ServoModel = ServoModel {
        stall_error_rad: 0.0,
        rotor_inertia_kg_m2: 0.0,
    };

    /// The actuator torque for rigid-body torque `tau` at acceleration `qdd`, N m.
    pub fn actuator_torque(&self, tau: f64, qdd: f64) -> f64 {
        tau + self.rotor_inertia_kg_m2 * qdd
    }

    /// The command offset for actuator torque `tau_a` at a joint of stall torque `effort`, rad.
    pub fn offset(&self, effort: f64, tau_a: f64) -> f64 {
        if self.stall_error_rad == 0.0 || effort <= 0.0 {
            0.0
        } else {
            self.stall_error_rad * tau_a / effort
        }
    }

    /// The commands for planned angles `q` at actuator torques `tau_a` (URDF joint order) into
    /// `out`. Not clamped: the caller checks or holds them inside the joint limits.
    pub fn commands(&self, robot: &Robot, q: &[f64], tau_a: &[f64], out: &mut [f64]) {
        for (j, joint) in robot.joints().iter().enumerate() {
            out[j] = q[j] + self.offset(joint.limits.effort, tau_a[j]);
        }
    }
}
