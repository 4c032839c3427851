//! What the servo loop streams at each tick: joint positions, velocities and accelerations in URDF
//! order, with the planned ZMP, the desired ZMP, the centre of mass, the balance margin and the
//! support phase. Allocated once and refilled in place.

/// The support phase (biped_interfaces/Phase numbering).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[repr(u8)]
pub enum Phase {
    /// Standing on the left foot only.
    LeftStance = 0,
    /// Standing on the right foot only.
    RightStance = 1,
    /// Both feet on the floor.
    DoubleStance = 2,
}

impl Phase {
    /// The foot the robot stands on alone, in single support.
    pub fn stance(self) -> Option<crate::model::Side> {
        match self {
            Phase::LeftStance => Some(crate::model::Side::Left),
            Phase::RightStance => Some(crate::model::Side::Right),
            Phase::DoubleStance => None,
        }
    }
}

/// The foot a step lands, from its lift-off to the end of the double support after it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Landing {
    /// Which foot.
    pub side: crate::model::Side,
    /// The planned time left to its footfall (the end of its set-down), s; negative after it.
    pub left_s: f64,
    /// Its sole's planned height above the floor (the footprints' plane), m.
    pub height_m: f64,
}

/// One sample of the streamed motion.
#[derive(Clone, Debug, PartialEq)]
pub struct Setpoint {
    /// Joint position commands, rad, URDF order: the planned angles plus the servo model's give
    /// under the planned load (the angles themselves when the model is off; see
    /// [`super::actuator`]).
    pub positions: Vec<f64>,
    /// Their rates, rad/s (the planned joint velocities plus the give's rate).
    pub velocities: Vec<f64>,
    /// Their second derivatives, rad/s^2.
    pub accelerations: Vec<f64>,
    /// Planned ZMP in the world, m.
    pub zmp: [f64; 2],
    /// Desired ZMP, m.
    pub desired_zmp: [f64; 2],
    /// Centre of mass in the world, m.
    pub com: [f64; 3],
    /// Signed distance of the ZMP to the support polygon's edge, m, > 0 inside.
    pub margin: f64,
    /// Support phase.
    pub phase: Phase,
    /// Time since the streamed gait started, s (0 while standing).
    pub gait_time: f64,
    /// The planned attitude of the base link: roll and pitch (rad, z-y-x convention) and their
    /// rates (the base's angular velocity about its own x and y, rad/s); what the stabiliser
    /// compares the IMU with ([`super::stabilise`]).
    pub base_attitude: super::stabilise::Attitude,
    /// In single support, the planned ZMP in the planned stance sole's frame (x, y on the sole),
    /// m: what the stance foot's measured centre of pressure is compared with.
    pub stance_zmp: Option<[f64; 2]>,
    /// While walking, the foot this step lands and where it is in the plan: what the feet's
    /// contacts are timed against ([`super::touchdown`]). `None` while standing, starting or
    /// stopping.
    pub landing: Option<Landing>,
}

impl Setpoint {
    /// A zeroed setpoint for `dof` joints.
    pub fn new(dof: usize) -> Self {
        Self {
            positions: vec![0.0; dof],
            velocities: vec![0.0; dof],
            accelerations: vec![0.0; dof],
            zmp: [0.0; 2],
            desired_zmp: [0.0; 2],
            com: [0.0; 3],
            margin: 0.0,
            phase: Phase::DoubleStance,
            gait_time: 0.0,
            base_attitude: super::stabilise::Attitude::default(),
            stance_zmp: None,
            landing: None,
        }
    }
}
