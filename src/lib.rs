//! # re-gait
//!
//! Walking-gait generation and optimisation for the Robo-Erectus kid-size humanoid, after
//! "Biped Gait Optimization Using Estimation of Distribution Algorithm": key poses joined by C2
//! cubic splines, scored by ZMP deviation and joint torque under joint, velocity, torque, geometry
//! and balance constraints, searched by an estimation of distribution algorithm.
//!
//! The library is the pure core; the ROS 2 node is a thin shell around it.
//!
//! - [`model`]: the robot from its URDF: kinematics, dynamics, contact wrenches, ZMP.
//! - [`gait`]: the standing pose, key poses and splines, the walker that streams setpoints.

#[cfg(feature = "bags")]
pub mod bag;
#[cfg(feature = "ros")]
pub mod exec;
pub mod gait;
pub mod model;
#[cfg(feature = "ros")]
pub mod msgs;
#[cfg(feature = "ros")]
pub mod node;
pub mod optim;
pub mod params;
pub mod report;
