//! The gait: key poses joined by C2 cubic splines, the standing pose, and the walker that turns
//! them into the stream of setpoints.

pub mod evaluate;
pub mod export;
pub mod mirror;
pub mod motion;
pub mod plan;
pub mod servo;
pub mod setpoint;
pub mod spline;
pub mod stand;
pub mod walker;

pub use plan::{GaitContext, GaitError, GaitPlan, GaitSample, GaitSpec, KeyPoses};
pub use setpoint::{Phase, Setpoint};
pub use stand::{Legs, StandPose};
pub use walker::{WalkState, Walker};
