//! The standing pose: both soles flat on the floor at their zero-pose footprints, the pelvis
//! lowered so the knees are bent (a servo-driven robot stands on bent knees), and the pelvis moved
//! forward or back until the centre of mass is over the middle of the feet. Found by leg inverse
//! kinematics; the static ZMP of this pose is its centre of mass projected on the floor.

use crate::model::roles::KNEE;
use crate::model::{Chain, Feet, ModelError, Placement, Robot, RobotRoles, Side, Workspace};
use nalgebra::{Point3, Vector3};

/// Why a standing pose could not be found.
#[derive(Debug, thiserror::Error)]
pub enum StandError {
    /// The model lacks something.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The legs cannot reach the floor with the requested crouch.
    #[error(
        "stand pose: the {side:?} leg cannot reach its footprint with pelvis drop {drop_m} m ({source})"
    )]
    Unreachable {
        /// Which leg.
        side: Side,
        /// The requested crouch.
        drop_m: f64,
        /// The IK failure.
        source: crate::model::IkError,
    },
}

/// A standing pose and where everything is in it.
#[derive(Clone, Debug)]
pub struct StandPose {
    /// Joint positions, rad, URDF order.
    pub q: Vec<f64>,
    /// The pelvis (root link) pose in the world.
    pub base: Placement,
    /// Each sole frame's pose in the world (left, right).
    pub soles: [Placement; 2],
    /// Centre of mass in the world.
    pub com: Point3<f64>,
}

/// The leg chains from the root to each sole.
#[derive(Clone, Debug)]
pub struct Legs {
    /// Left then right.
    pub chains: [Chain; 2],
}

impl Legs {
    /// Both leg chains of a robot.
    pub fn new(robot: &Robot, feet: &Feet) -> Legs {
        Legs {
            chains: Side::BOTH.map(|s| Chain::new(robot, feet.get(s).sole)),
        }
    }

    /// One chain.
    pub fn get(&self, side: Side) -> &Chain {
        &self.chains[side as usize]
    }
}

impl StandPose {
    /// Stand with the pelvis `drop_m` below its zero-pose height, arms and other joints at
    /// `nominal` (URDF order; legs are overwritten), on the feet the roles name.
    pub fn compute(
        robot: &Robot,
        roles: &RobotRoles,
        nominal: &[f64],
        drop_m: f64,
    ) -> Result<StandPose, StandError> {
        robot.check_len("nominal pose", nominal)?;
        let feet = Feet::find(robot, roles)?;
        let legs = Legs::new(robot, &feet);
        let zero = vec![0.0; robot.dof()];
        // Soles at the zero pose, with the floor at the soles.
        let soles0 = Side::BOTH.map(|s| robot.pose_in_root(feet.get(s).sole, &zero));
        let floor = soles0[0].pos.z;
        let soles = soles0.map(|p| Placement {
            rot: p.rot,
            pos: Vector3::new(p.pos.x, p.pos.y, 0.0),
        });
        let target_x = 0.5
            * (feet
                .get(Side::Left)
                .corners_in_sole
                .iter()
                .map(|c| c.x)
                .sum::<f64>()
                + feet
                    .get(Side::Right)
                    .corners_in_sole
                    .iter()
                    .map(|c| c.x)
                    .sum::<f64>())
            / 4.0
            + 0.5 * (soles[0].pos.x + soles[1].pos.x);
        let mut q = nominal.to_vec();
        // A bent-knee initial guess keeps IK on the knee-forward branch.
        for s in Side::BOTH {
            for &j in &legs.get(s).joints {
                q[j] = 0.0;
            }
            if let Some(k) = roles.leg_joint(robot, s, KNEE) {
                q[k] = 0.6;
            }
        }
        let mut base = Placement::identity();
        base.pos.z = -floor - drop_m;
        let mut ws = robot.workspace();
        let mut com = Point3::origin();
        for _ in 0..20 {
            for s in Side::BOTH {
                let target = base.inverse().compose(&soles[s as usize]);
                legs.get(s)
                    .solve(robot, &target, &mut q)
                    .map_err(|source| StandError::Unreachable {
                        side: s,
                        drop_m,
                        source,
                    })?;
            }
            robot.forward_kinematics(&mut ws, &base, &q);
            com = robot.center_of_mass(&ws);
            let err = target_x - com.x;
            if err.abs() < 1e-9 {
                break;
            }
            base.pos.x += err;
        }
        Ok(StandPose {
            q,
            base,
            soles,
            com,
        })
    }

    /// Every link's pose for this stand, in `ws`.
    pub fn kinematics(&self, robot: &Robot, ws: &mut Workspace) {
        robot.forward_kinematics(ws, &self.base, &self.q);
    }
}
