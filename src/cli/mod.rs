//! Subcommands of the binary: thin wrappers that read files, call the library and print.

pub mod bag;
pub mod call;
pub mod model;
pub mod node;
pub mod optimize;
