//! The walker: the pure state machine behind the servo stream. The node calls
//! [`Walker::update`] once per tick with the current time, then [`Walker::sample`] for that tick
//! and any look-ahead points; sampling never changes state and never allocates.

use super::setpoint::{Phase, Setpoint};
use super::stand::StandPose;
use crate::model::{Feet, Robot, Side, zmp_from_wrench};
use nalgebra::Point2;
use std::sync::Arc;

/// What the walker is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WalkState {
    /// Streaming the standing pose.
    Standing,
    /// Streaming a gait.
    Walking,
    /// Finishing the current step before standing.
    Stopping,
}

impl WalkState {
    /// Lower-case name for diagnostics.
    pub fn name(self) -> &'static str {
        match self {
            WalkState::Standing => "standing",
            WalkState::Walking => "walking",
            WalkState::Stopping => "stopping",
        }
    }
}

/// Why a walk request was refused.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum WalkError {
    /// There is no feasible gait to walk with yet.
    #[error("no gait to walk with: call /optimize_gait with apply = true first")]
    NoGait,
}

/// The state machine and what it streams.
#[derive(Clone, Debug)]
pub struct Walker {
    robot: Arc<Robot>,
    stand: StandPose,
    stand_sample: Setpoint,
    state: WalkState,
}

impl Walker {
    /// A walker that stands in `stand`.
    pub fn standing(robot: Arc<Robot>, stand: StandPose) -> Walker {
        let stand_sample = static_sample(&robot, &stand);
        Walker {
            robot,
            stand,
            stand_sample,
            state: WalkState::Standing,
        }
    }

    /// Number of joints streamed.
    pub fn dof(&self) -> usize {
        self.robot.dof()
    }

    /// The robot.
    pub fn robot(&self) -> &Arc<Robot> {
        &self.robot
    }

    /// The standing pose.
    pub fn stand(&self) -> &StandPose {
        &self.stand
    }

    /// What it is doing.
    pub fn state(&self) -> WalkState {
        self.state
    }

    /// Advance the state machine to time `t` (s, monotonic).
    pub fn update(&mut self, _t: f64) {}

    /// Ask to walk (true) or to stop at the next double support and stand (false).
    pub fn request_walk(&mut self, walk: bool, _t: f64) -> Result<(), WalkError> {
        if walk {
            return Err(WalkError::NoGait);
        }
        Ok(())
    }

    /// The setpoint at time `t` (s); pure, no allocation.
    pub fn sample(&self, _t: f64, out: &mut Setpoint) {
        out.clone_from(&self.stand_sample);
    }
}

/// The setpoint of a pose held still: the ZMP is the centre of mass projected on the floor.
fn static_sample(robot: &Robot, stand: &StandPose) -> Setpoint {
    let mut s = Setpoint::new(robot.dof());
    s.positions.copy_from_slice(&stand.q);
    let mut ws = robot.workspace();
    let zeros = vec![0.0; robot.dof()];
    let mut tau = vec![0.0; robot.dof()];
    let base = crate::model::BaseState::at_rest(stand.base);
    let w = robot.required_contact_wrench(
        &mut ws,
        &base,
        &stand.q,
        &zeros,
        &zeros,
        crate::model::GRAVITY,
        &mut tau,
    );
    let zmp = zmp_from_wrench(&w).unwrap_or_else(|| Point2::new(stand.com.x, stand.com.y));
    s.zmp = [zmp.x, zmp.y];
    s.com = [stand.com.x, stand.com.y, stand.com.z];
    if let Ok(feet) = Feet::find(robot) {
        let poly = feet.support_polygon(&ws, &Side::BOTH);
        let c = poly.centroid();
        s.desired_zmp = [c.x, c.y];
        s.margin = poly.signed_distance(&zmp);
    }
    s.phase = Phase::DoubleStance;
    s
}
