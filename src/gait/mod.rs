//! The gait: key poses joined by C2 cubic splines, the standing pose, and the walker that turns
//! them into the stream of setpoints.

pub mod actuator;
pub mod context;
pub mod error;
pub mod evaluate;
pub mod export;
pub mod fall;
pub mod footsteps;
pub mod key_poses;
pub mod mirror;
pub mod plan;
pub mod sampling;
pub mod setpoint;
pub mod spec;
pub mod spline;
pub mod stabilise;
pub mod stand;
pub mod touchdown;
pub mod walk;
pub mod walker;

pub use context::GaitContext;
pub use error::GaitError;
pub use footsteps::{SET_DOWN_RATIO, StepFrame, SwingPath};
pub use key_poses::KeyPoses;
pub use plan::GaitPlan;
pub use sampling::{GaitSample, PoseSample, SampleScratch};
pub use setpoint::{Landing, Phase, Setpoint};
pub use spec::GaitSpec;
pub use stand::{Legs, StandPose};
pub use walker::{WalkState, Walker};
