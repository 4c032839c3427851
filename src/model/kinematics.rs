//! Forward kinematics of the floating-base tree: every link frame's pose in the world for a base
//! pose and joint positions, the whole-body centre of mass, and link poses relative to the root.

use super::robot::Robot;
use super::spatial::{Motion, Placement, Wrench};
use nalgebra::{Isometry3, Point3, Vector3};

/// Preallocated buffers for kinematics and dynamics passes, one slot per link.
#[derive(Clone, Debug)]
pub struct Workspace {
    /// Pose of each link in its parent's frame (root: in the world).
    pub(crate) local: Vec<Placement>,
    /// Pose of each link in the world.
    pub(crate) world: Vec<Placement>,
    /// Twist of each link in its own frame.
    pub(crate) vel: Vec<Motion>,
    /// Spatial acceleration of each link in its own frame (gravity folded in for RNEA).
    pub(crate) acc: Vec<Motion>,
    /// Net wrench each link's subtree transmits to its parent, in the link's frame.
    pub(crate) force: Vec<Wrench>,
    /// External wrench on each link, in the link's frame.
    pub(crate) ext: Vec<Wrench>,
    /// The base pose and joint positions `local` and `world` were last computed for (None:
    /// never), so a pass over the same state can skip them.
    fk_for: Option<(Placement, Vec<f64>)>,
}

impl Workspace {
    /// Pose of link `i` in the world, from the last kinematics pass.
    pub fn link_pose(&self, i: usize) -> Isometry3<f64> {
        self.world[i].to_isometry()
    }

    /// Pose of link `i` in the world as a [`Placement`].
    pub fn link_placement(&self, i: usize) -> &Placement {
        &self.world[i]
    }

    /// Twist of link `i` in its own frame, from the last velocity pass.
    pub fn link_twist(&self, i: usize) -> &Motion {
        &self.vel[i]
    }
}

impl Robot {
    /// Buffers sized for this robot; reuse one per thread.
    pub fn workspace(&self) -> Workspace {
        let n = self.links.len();
        Workspace {
            local: vec![Placement::identity(); n],
            world: vec![Placement::identity(); n],
            vel: vec![Motion::zero(); n],
            acc: vec![Motion::zero(); n],
            force: vec![Wrench::zero(); n],
            ext: vec![Wrench::zero(); n],
            fk_for: None,
        }
    }

    /// Fill `ws` with every link's pose for base pose `base` (the root link in the world) and
    /// joint positions `q` (rad, URDF order).
    pub fn forward_kinematics(&self, ws: &mut Workspace, base: &Placement, q: &[f64]) {
        match &mut ws.fk_for {
            Some((b, v)) => {
                *b = *base;
                v.clear();
                v.extend_from_slice(q);
            }
            None => ws.fk_for = Some((*base, q.to_vec())),
        }
        ws.local[0] = *base;
        ws.world[0] = *base;
        for (i, link) in self.links.iter().enumerate().skip(1) {
            let (Some(parent), Some(joint)) = (link.parent, link.joint.as_ref()) else {
                continue;
            };
            let local = joint.placement(joint.index().map_or(0.0, |k| q[k]));
            ws.local[i] = local;
            ws.world[i] = ws.world[parent].compose(&local);
        }
    }

    /// [`Robot::forward_kinematics`] unless `ws` already holds it for exactly this `base` and
    /// `q` (the result is the same either way).
    pub fn forward_kinematics_if_changed(&self, ws: &mut Workspace, base: &Placement, q: &[f64]) {
        if let Some((b, v)) = &ws.fk_for
            && b == base
            && v.as_slice() == q
        {
            return;
        }
        self.forward_kinematics(ws, base, q);
    }

    /// Whole-body centre of mass in the world, from the last kinematics pass.
    pub fn center_of_mass(&self, ws: &Workspace) -> Point3<f64> {
        let mut acc = Vector3::zeros();
        for (i, link) in self.links.iter().enumerate() {
            if link.mass > 0.0 {
                acc += ws.world[i].transform_point(&Point3::from(link.com)).coords * link.mass;
            }
        }
        Point3::from(acc / self.total_mass)
    }

    /// Pose of `link` relative to the root link for joint positions `q`, walking only its chain.
    pub fn pose_in_root(&self, link: usize, q: &[f64]) -> Placement {
        let mut pose = Placement::identity();
        let mut l = link;
        while let (Some(parent), Some(joint)) = (self.links[l].parent, self.links[l].joint.as_ref())
        {
            pose = joint.placement(self.joint_value(l, q)).compose(&pose);
            l = parent;
        }
        pose
    }
}
