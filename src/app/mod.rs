//! The application layer: what `re-gait optimize`, `export`, `evaluate` and the node's
//! `/optimize_gait` do, as library calls. It owns the params file ([`params`]), the gait file
//! ([`gait_file`]), the gait seen as an optimisation problem ([`problem`]), the offline pipeline
//! (robot, context, problem, the configured optimiser, the outputs: [`pipeline`]) and the
//! service's mapping of a request onto the parameters (`service`, with the `ros` feature: it
//! speaks the service's wire types). The binary's commands and the
//! node's shell call these; so do the tests.

pub mod gait_cache;
pub mod gait_file;
pub mod params;
pub mod pipeline;
pub mod problem;
#[cfg(feature = "ros")]
pub mod service;

pub use gait_file::{GaitFile, GaitFileError};
pub use params::{ParamError, Params};
pub use pipeline::{AppError, Optimized};
pub use problem::GaitProblem;
