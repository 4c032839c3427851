//! The robot model: a URDF loaded into a validated kinematic tree ([`Robot`]), forward kinematics,
//! floating-base inverse dynamics (recursive Newton-Euler), the contact wrench a motion requires
//! and its split between the feet, the zero-moment point, the support polygon, and leg inverse
//! kinematics. Pure computation: nothing here knows about ROS, files other than the URDF, or time.

pub mod contact;
pub mod dynamics;
pub mod error;
pub mod feet;
pub mod ik;
pub mod kinematics;
pub mod robot;
pub mod roles;
pub mod spatial;
pub mod urdf;
pub mod zmp;

pub use contact::{FootWrench, split_min_norm, split_weighted};
pub use dynamics::{BaseState, ExternalWrench, GRAVITY, JointState};
pub use error::ModelError;
pub use feet::{Feet, Foot, Side};
pub use ik::{Chain, IkError};
pub use kinematics::Workspace;
pub use robot::{ActuatedJoint, CollisionBox, JointKind, JointLimits, Link, LinkJoint, Robot};
pub use roles::{RobotRoles, SoleRectangle};
pub use spatial::{Motion, Placement, SpatialInertia, Wrench};
pub use zmp::{ConvexPolygon, zmp_from_wrench};
