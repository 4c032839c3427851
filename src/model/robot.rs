//! The robot as a kinematic tree: links in parent-before-child order, each with the joint that
//! carries it, its inertia and its collision boxes; the actuated joints in URDF file order.
//! Built once by [`crate::model::urdf`], validated there, and immutable afterwards.

use super::error::ModelError;
use super::spatial::{Placement, SpatialInertia, axis_rotation};
use nalgebra::{Matrix3, Vector3};

/// Position, velocity and effort limits of an actuated joint, from the URDF `<limit>`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct JointLimits {
    /// Lowest position, rad.
    pub lower: f64,
    /// Highest position, rad.
    pub upper: f64,
    /// Largest speed, rad/s.
    pub velocity: f64,
    /// Largest torque, N m.
    pub effort: f64,
}

impl JointLimits {
    /// Clamp a position into `[lower, upper]`.
    pub fn clamp(&self, q: f64) -> f64 {
        q.clamp(self.lower, self.upper)
    }
}

/// How a link moves relative to its parent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointKind {
    /// Rotation about the joint axis; `index` is the joint's place among the actuated joints.
    Revolute {
        /// Index into the actuated joint vector (URDF order).
        index: usize,
    },
    /// Rigidly attached.
    Fixed,
}

/// The joint that attaches a link to its parent.
#[derive(Clone, Debug)]
pub struct LinkJoint {
    /// URDF joint name.
    pub name: String,
    /// Revolute (actuated) or fixed.
    pub kind: JointKind,
    /// Pose of the joint frame in the parent link's frame at zero joint angle.
    pub origin: Placement,
    /// Whether `origin.rot` is the identity (the common case), to skip a matrix product.
    pub origin_is_translation: bool,
    /// Unit joint axis in the joint (child) frame.
    pub axis: Vector3<f64>,
}

impl LinkJoint {
    /// Pose of the child link in the parent link's frame at joint position `q` (rad).
    pub fn placement(&self, q: f64) -> Placement {
        match self.kind {
            JointKind::Fixed => self.origin,
            JointKind::Revolute { .. } => {
                let r = axis_rotation(&self.axis, q);
                let rot = if self.origin_is_translation {
                    r
                } else {
                    self.origin.rot * r
                };
                Placement {
                    rot,
                    pos: self.origin.pos,
                }
            }
        }
    }

    /// The actuated-joint index, if the joint moves.
    pub fn index(&self) -> Option<usize> {
        match self.kind {
            JointKind::Revolute { index } => Some(index),
            JointKind::Fixed => None,
        }
    }
}

/// A box of collision geometry, in its link's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CollisionBox {
    /// Pose of the box centre in the link frame.
    pub origin: Placement,
    /// Edge lengths along the box's own x, y, z, m.
    pub size: Vector3<f64>,
}

impl CollisionBox {
    /// The eight corners in the link frame.
    pub fn corners(&self) -> [Vector3<f64>; 8] {
        let h = self.size * 0.5;
        let mut out = [Vector3::zeros(); 8];
        for (i, c) in out.iter_mut().enumerate() {
            let sx = if i & 1 == 0 { -h.x } else { h.x };
            let sy = if i & 2 == 0 { -h.y } else { h.y };
            let sz = if i & 4 == 0 { -h.z } else { h.z };
            *c = self.origin.rot * Vector3::new(sx, sy, sz) + self.origin.pos;
        }
        out
    }
}

/// A rigid link of the tree.
#[derive(Clone, Debug)]
pub struct Link {
    /// URDF link name.
    pub name: String,
    /// Index of the parent link; `None` for the root (the floating base).
    pub parent: Option<usize>,
    /// The joint that carries this link; `None` for the root.
    pub joint: Option<LinkJoint>,
    /// Mass, kg (zero only for massless frames on fixed joints).
    pub mass: f64,
    /// Centre of mass in the link frame, m.
    pub com: Vector3<f64>,
    /// Rotational inertia about the centre of mass, in the link frame, kg m^2.
    pub inertia_com: Matrix3<f64>,
    /// The same, as a spatial inertia about the link origin.
    pub spatial: SpatialInertia,
    /// Box collision geometry.
    pub boxes: Vec<CollisionBox>,
}

/// An actuated joint, in URDF order.
#[derive(Clone, Debug)]
pub struct ActuatedJoint {
    /// URDF joint name.
    pub name: String,
    /// The link this joint carries.
    pub link: usize,
    /// URDF limits.
    pub limits: JointLimits,
}

/// The whole robot: a validated kinematic tree.
#[derive(Clone, Debug)]
pub struct Robot {
    pub(crate) name: String,
    pub(crate) links: Vec<Link>,
    pub(crate) actuated: Vec<ActuatedJoint>,
    pub(crate) total_mass: f64,
}

impl Robot {
    /// The URDF robot name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Links in parent-before-child order; index 0 is the root.
    pub fn links(&self) -> &[Link] {
        &self.links
    }

    /// Actuated joints in URDF order.
    pub fn joints(&self) -> &[ActuatedJoint] {
        &self.actuated
    }

    /// Number of actuated joints.
    pub fn dof(&self) -> usize {
        self.actuated.len()
    }

    /// Actuated joint names in URDF order.
    pub fn joint_names(&self) -> Vec<String> {
        self.actuated.iter().map(|j| j.name.clone()).collect()
    }

    /// Sum of all link masses, kg.
    pub fn total_mass(&self) -> f64 {
        self.total_mass
    }

    /// Index of a link by name.
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    /// Index of an actuated joint by name.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.actuated.iter().position(|j| j.name == name)
    }

    /// Index of a link by name, or an error naming it.
    pub fn require_link(&self, name: &str) -> Result<usize, ModelError> {
        self.link_index(name).ok_or_else(|| ModelError::Missing {
            what: "link",
            name: name.to_string(),
        })
    }

    /// Index of an actuated joint by name, or an error naming it.
    pub fn require_joint(&self, name: &str) -> Result<usize, ModelError> {
        self.joint_index(name).ok_or_else(|| ModelError::Missing {
            what: "joint",
            name: name.to_string(),
        })
    }

    /// The actuated joints on the path from the root to `link`, root side first.
    pub fn chain_joints(&self, link: usize) -> Vec<usize> {
        let mut out = Vec::new();
        let mut l = link;
        while let Some(p) = self.links[l].parent {
            if let Some(i) = self.links[l].joint.as_ref().and_then(LinkJoint::index) {
                out.push(i);
            }
            l = p;
        }
        out.reverse();
        out
    }

    /// The links on the path from the root (excluded) to `link` (included), root side first.
    pub fn chain_links(&self, link: usize) -> Vec<usize> {
        let mut out = Vec::new();
        let mut l = link;
        while self.links[l].parent.is_some() {
            out.push(l);
            l = self.links[l].parent.unwrap_or(0);
        }
        out.reverse();
        out
    }

    /// Check that a joint vector has one value per actuated joint.
    pub fn check_len(&self, what: &'static str, v: &[f64]) -> Result<(), ModelError> {
        if v.len() == self.dof() {
            Ok(())
        } else {
            Err(ModelError::Dimension {
                what,
                got: v.len(),
                expected: self.dof(),
            })
        }
    }

    /// Joint position `q` of the joint carrying `link`, or 0 for a fixed or root link.
    pub(crate) fn joint_value(&self, link: usize, q: &[f64]) -> f64 {
        self.links[link]
            .joint
            .as_ref()
            .and_then(LinkJoint::index)
            .map_or(0.0, |i| q[i])
    }
}
