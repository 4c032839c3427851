//! Subcommands of the binary: thin wrappers that read files, call the library and print.

pub mod model;
