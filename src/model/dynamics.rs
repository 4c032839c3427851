//! Floating-base inverse dynamics by the recursive Newton-Euler algorithm (Featherstone 2008,
//! section 5.3 and 9.3 with a free-floating base): given the base motion, joint positions,
//! velocities and accelerations, and external wrenches, it returns the joint torques and the wrench
//! that must act on the base. With no external wrench, that base wrench is the total contact
//! wrench the motion requires (the paper's FC1, eq. 6, with the rotational terms included).
//!
//! Also here: the base motion implied by one link staying fixed in the world (the stance foot),
//! and the kinetic energy and momentum used by the tests.

use super::kinematics::Workspace;
use super::robot::Robot;
use super::spatial::{Motion, Placement, Wrench};
use nalgebra::Vector3;

/// Standard gravity, m/s^2, acting along -z in the world.
pub const GRAVITY: f64 = 9.81;

/// Pose and motion of the floating base (the URDF root link).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BaseState {
    /// Pose of the base in the world.
    pub pose: Placement,
    /// Twist of the base in its own frame.
    pub twist: Motion,
    /// Spatial acceleration of the base in its own frame (the time derivative of `twist`).
    pub accel: Motion,
}

impl BaseState {
    /// A base at rest at `pose`.
    pub fn at_rest(pose: Placement) -> Self {
        Self {
            pose,
            twist: Motion::zero(),
            accel: Motion::zero(),
        }
    }
}

/// An external wrench on a link, in the world frame with its moment about the world origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExternalWrench {
    /// The link it acts on.
    pub link: usize,
    /// The wrench, world frame, about the world origin.
    pub wrench: Wrench,
}

/// The joints' positions (rad), velocities (rad/s) and accelerations (rad/s^2), in URDF order.
#[derive(Clone, Copy, Debug)]
pub struct JointState<'a> {
    /// Positions.
    pub q: &'a [f64],
    /// Velocities.
    pub qd: &'a [f64],
    /// Accelerations.
    pub qdd: &'a [f64],
}

impl<'a> JointState<'a> {
    /// The state from its three vectors.
    pub fn new(q: &'a [f64], qd: &'a [f64], qdd: &'a [f64]) -> JointState<'a> {
        JointState { q, qd, qdd }
    }
}

impl Robot {
    /// Recursive Newton-Euler: writes joint torques (N m, URDF order) into `tau` and returns the
    /// wrench that must act on the base, in the base frame about its origin. Leaves every link's
    /// pose (world), twist and acceleration in `ws`. `gravity` is the magnitude along -z.
    pub fn rnea(
        &self,
        ws: &mut Workspace,
        base: &BaseState,
        joints: JointState<'_>,
        external: &[ExternalWrench],
        gravity: f64,
        tau: &mut [f64],
    ) -> Wrench {
        let JointState { q, qd, qdd } = joints;
        self.forward_kinematics_if_changed(ws, &base.pose, q);
        let g_world = Motion::new(Vector3::zeros(), Vector3::new(0.0, 0.0, gravity));
        // Fold gravity in as an upward acceleration of the base (Featherstone 5.3).
        let g_base = base.pose.motion_to_child(&g_world);
        self.motion_pass(ws, base.twist, base.accel + g_base, qd, qdd);
        self.force_pass(ws, external, tau)
    }

    /// [`Robot::rnea`] again for the state of the last call on `ws` (its kinematics and motion
    /// pass are still in `ws`: no pass over `ws` may come between), with other external
    /// wrenches: only the backward force pass runs. The result is the same as a full call's.
    pub fn rnea_same_motion(
        &self,
        ws: &mut Workspace,
        external: &[ExternalWrench],
        tau: &mut [f64],
    ) -> Wrench {
        self.force_pass(ws, external, tau)
    }

    /// The backward pass of RNEA from the motion in `ws`: link forces, joint torques, and the
    /// wrench on the base.
    fn force_pass(
        &self,
        ws: &mut Workspace,
        external: &[ExternalWrench],
        tau: &mut [f64],
    ) -> Wrench {
        for w in ws.ext.iter_mut() {
            *w = Wrench::zero();
        }
        for e in external {
            let local = ws.world[e.link].wrench_to_child(&e.wrench);
            ws.ext[e.link] += local;
        }
        for (i, link) in self.links.iter().enumerate() {
            let iv = link.spatial.mul_motion(&ws.vel[i]);
            ws.force[i] =
                link.spatial.mul_motion(&ws.acc[i]) + ws.vel[i].cross_force(&iv) - ws.ext[i];
        }
        for i in (1..self.links.len()).rev() {
            let link = &self.links[i];
            let (Some(parent), Some(joint)) = (link.parent, link.joint.as_ref()) else {
                continue;
            };
            if let Some(k) = joint.index() {
                tau[k] = joint.axis.dot(&ws.force[i].moment);
            }
            let up = ws.local[i].wrench_to_parent(&ws.force[i]);
            ws.force[parent] += up;
        }
        ws.force[0]
    }

    /// Propagate twists and accelerations from the base outwards (needs local poses in `ws`).
    pub(crate) fn motion_pass(
        &self,
        ws: &mut Workspace,
        v0: Motion,
        a0: Motion,
        qd: &[f64],
        qdd: &[f64],
    ) {
        ws.vel[0] = v0;
        ws.acc[0] = a0;
        for (i, link) in self.links.iter().enumerate().skip(1) {
            let (Some(parent), Some(joint)) = (link.parent, link.joint.as_ref()) else {
                continue;
            };
            let mut v = ws.local[i].motion_to_child(&ws.vel[parent]);
            let mut a = ws.local[i].motion_to_child(&ws.acc[parent]);
            if let Some(k) = joint.index() {
                let s = Motion::new(joint.axis, Vector3::zeros());
                v = v.add_scaled(&s, qd[k]);
                a = a
                    .add_scaled(&s, qdd[k])
                    .add_scaled(&v.cross_motion(&s), qd[k]);
            }
            ws.vel[i] = v;
            ws.acc[i] = a;
        }
    }

    /// The wrench the environment must apply for the given motion, in the world frame about the
    /// world origin: the base wrench of [`Robot::rnea`] with no external wrenches, moved to the
    /// world. This is the paper's FC1 total foot force (eq. 6), moments included.
    pub fn required_contact_wrench(
        &self,
        ws: &mut Workspace,
        base: &BaseState,
        joints: JointState<'_>,
        gravity: f64,
        tau_scratch: &mut [f64],
    ) -> Wrench {
        let f0 = self.rnea(ws, base, joints, &[], gravity, tau_scratch);
        base.pose.wrench_to_parent(&f0)
    }

    /// The base state for which `link` sits at `link_pose` in the world with zero velocity and
    /// zero acceleration, given the joint motion: the floating base of a robot standing on that
    /// link (the stance foot). Exact, from the affine dependence of the link's twist and
    /// acceleration on the base's.
    pub fn base_for_fixed_link(
        &self,
        ws: &mut Workspace,
        link: usize,
        link_pose: &Placement,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
    ) -> BaseState {
        let in_root = self.pose_in_root(link, q);
        let base_pose = link_pose.compose(&in_root.inverse());
        // The link's twist is X v_base + (joint terms): find the joint terms with v_base = 0.
        self.forward_kinematics(ws, &base_pose, q);
        self.motion_pass(ws, Motion::zero(), Motion::zero(), qd, qdd);
        let twist = -in_root.motion_to_parent(&ws.vel[link]);
        // With the true base twist and zero base acceleration, the remainder fixes the base's.
        self.motion_pass(ws, twist, Motion::zero(), qd, qdd);
        let accel = -in_root.motion_to_parent(&ws.acc[link]);
        BaseState {
            pose: base_pose,
            twist,
            accel,
        }
    }

    /// Kinetic energy (J) of the robot moving with base twist `v0` and joint velocities `qd`
    /// at joint positions `q`.
    pub fn kinetic_energy(&self, ws: &mut Workspace, q: &[f64], v0: &Motion, qd: &[f64]) -> f64 {
        self.forward_kinematics(ws, &Placement::identity(), q);
        self.motion_pass(ws, *v0, Motion::zero(), qd, qd);
        self.links
            .iter()
            .enumerate()
            .map(|(i, l)| 0.5 * ws.vel[i].dot(&l.spatial.mul_motion(&ws.vel[i])))
            .sum()
    }

    /// Total spatial momentum in the world frame about the world origin (needs a motion pass).
    pub fn momentum_world(&self, ws: &Workspace) -> Wrench {
        let mut h = Wrench::zero();
        for (i, l) in self.links.iter().enumerate() {
            h += ws.world[i].wrench_to_parent(&l.spatial.mul_motion(&ws.vel[i]));
        }
        h
    }
}
