//! What a gait needs to know about its robot, found once through the robot's roles
//! ([`RobotRoles`]): the feet and leg chains, the left/right mirror map, the standing pose, the
//! arm-swing joints and whether the legs can sway sideways;
//! and the leg geometry every gait computation shares (footprints, the base that puts a sole on
//! a footprint, the leg inverse kinematics onto one).

use super::error::GaitError;
use super::mirror::Mirror;
use super::spec::GaitSpec;
use super::stand::{Legs, StandError, StandPose};
use crate::model::roles::HIP_ROLL;
use crate::model::{Feet, IkError, Placement, Robot, RobotRoles, Side};
use std::sync::Arc;

/// What a gait needs to know about the robot, computed once.
#[derive(Clone, Debug)]
pub struct GaitContext {
    /// The robot.
    pub robot: Arc<Robot>,
    /// Its feet.
    pub feet: Feet,
    /// Its leg chains.
    pub legs: Legs,
    /// The mirror map.
    pub mirror: Mirror,
    /// The standing pose (nominal arms, footprints, pelvis height).
    pub stand: StandPose,
    /// Shoulder pitch joints and the sign of their swing (left +, right -).
    pub arm_pitch: Vec<(usize, f64)>,
    /// Whether the legs can move the pelvis sideways (hip and ankle roll): full 3-D balance.
    pub lateral: bool,
}

impl GaitContext {
    /// The robot standing with its pelvis lowered by `pelvis_drop_m` (bent knees), every other
    /// joint's nominal at zero. The roles are checked against the URDF first.
    pub fn standing(
        robot: Arc<Robot>,
        roles: &RobotRoles,
        pelvis_drop_m: f64,
    ) -> Result<GaitContext, GaitError> {
        roles.check(&robot)?;
        let nominal = vec![0.0; robot.dof()];
        let stand =
            StandPose::compute(&robot, roles, &nominal, pelvis_drop_m).map_err(|e| match e {
                StandError::Model(m) => GaitError::Model(m),
                StandError::Unreachable { source, .. } => GaitError::Ik {
                    what: format!("stand pose with pelvis drop {pelvis_drop_m} m"),
                    source,
                },
            })?;
        GaitContext::new(robot, roles, stand)
    }

    /// Build for a robot standing in `stand`, its parts found by `roles` (checked against the
    /// URDF: the error names the role and the missing joint or link).
    pub fn new(
        robot: Arc<Robot>,
        roles: &RobotRoles,
        stand: StandPose,
    ) -> Result<GaitContext, GaitError> {
        roles.check(&robot)?;
        let feet = Feet::find(&robot, roles)?;
        let legs = Legs::new(&robot, &feet);
        let mirror = Mirror::new(&robot, roles)?;
        let arm_pitch = Side::BOTH
            .iter()
            .filter_map(|s| {
                let sign = if *s == Side::Left { 1.0 } else { -1.0 };
                roles
                    .arm_swing(*s)
                    .and_then(|n| robot.joint_index(n))
                    .map(|j| (j, sign))
            })
            .collect();
        let lateral = Side::BOTH
            .iter()
            .all(|s| roles.leg_joint(&robot, *s, HIP_ROLL).is_some());
        Ok(GaitContext {
            robot,
            feet,
            legs,
            mirror,
            stand,
            arm_pitch,
            lateral,
        })
    }

    /// The leg joints of one side, root first.
    pub fn leg_joints(&self, side: Side) -> &[usize] {
        &self.legs.get(side).joints
    }

    /// Number of decision variables: the stance leg's joints at the three key poses.
    pub fn decision_len(&self) -> usize {
        3 * self.leg_joints(Side::Left).len()
    }

    /// The sole pose in the world of `side` at footprint number `n` (footprints advance by one
    /// step length each; the left foot stands on even numbers, the right on odd).
    pub fn footprint(&self, side: Side, n: i64, spec: &GaitSpec) -> Placement {
        let stand = &self.stand.soles[side as usize];
        let mut p = *stand;
        p.pos.x = stand.pos.x + n as f64 * spec.step_length_m;
        p.pos.z = 0.0;
        p
    }

    /// The base pose for which the sole of `side` is at `sole_world` with joints `q`.
    pub fn base_from_sole(&self, side: Side, sole_world: &Placement, q: &[f64]) -> Placement {
        let in_root = self.robot.pose_in_root(self.feet.get(side).sole, q);
        sole_world.compose(&in_root.inverse())
    }

    /// Solve the leg of `side` so its sole is at `sole_world` with the base at `base`.
    pub fn solve_leg(
        &self,
        side: Side,
        base: &Placement,
        sole_world: &Placement,
        q: &mut [f64],
    ) -> Result<(), IkError> {
        let target = base.inverse().compose(sole_world);
        self.legs
            .get(side)
            .solve(&self.robot, &target, q)
            .map(|_| ())
    }
}
