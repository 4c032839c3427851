//! # re-gait
//!
//! Walking-gait generation and optimisation for the Robo-Erectus kid-size humanoid, after
//! "Biped Gait Optimization Using Estimation of Distribution Algorithm": key poses joined by C2
//! cubic splines, scored by ZMP deviation and joint torque under joint, velocity, torque, geometry
//! and balance constraints, searched by an estimation of distribution algorithm.
//!
//! The library is the pure core; the ROS 2 node is a thin shell around it. Its modules stand in
//! layers, and a module uses only modules of the layers below it (`tests/layering.rs` checks
//! this on the source):
//!
//! | layer | module | what it is |
//! | --- | --- | --- |
//! | 0 | [`model`] | the robot from its URDF: kinematics, dynamics (RNEA), contact wrenches, ZMP |
//! | 0 | [`optim`] | problems and optimisers apart: the run loop, the default eda, the paper's PBILc |
//! | 1 | [`gait`] | the stand, key poses and splines, the walk, the cost and constraints, the walker |
//! | 2 | [`report`] | the pictures and the stick-figure animation |
//! | 2 | [`msgs`] | the wire types of the ROS 2 messages and services |
//! | 3 | [`app`] | the params schema, the gait file, the gait as a problem, the pipeline, the service |
//! | 4 | `bag` | rosbag2 recording, reading and replay (feature `bags`) |
//! | 5 | `node` | the ROS 2 shell: servo loop, services, parameters, diagnostics (feature `ros`) |
//!
//! So: model <- gait <- app <- node, with optim beside model (it knows nothing of gaits: a
//! problem's evaluation is its own type, the optimisers see only its score). The binary's
//! commands (`src/cli/`) call [`app`] and `node`.

pub mod app;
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
pub mod report;
