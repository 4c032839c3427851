//! Subcommands of the binary: thin wrappers that read files, call the library and print.
//!
//! The offline commands (`model`, `optimize`, `export`, `evaluate`) are always built; `bag` needs
//! the `bags` feature, and `node`, `call` and `replay` the `ros` feature.

#[cfg(feature = "bags")]
pub mod bag;
#[cfg(feature = "ros")]
pub mod call;
pub mod model;
#[cfg(feature = "ros")]
pub mod node;
pub mod optimize;
pub mod progress;
#[cfg(feature = "ros")]
pub mod replay;
