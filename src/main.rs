//! The `re-gait` binary: parses the subcommand and calls into the library.

use anyhow::Result;
use clap::{Parser, Subcommand};
use std::path::PathBuf;

mod cli;

/// Walking gaits for the Robo-Erectus humanoid, optimised by an EDA, streamed as a ROS 2 node.
#[derive(Parser, Debug)]
#[command(name = "re-gait", version, about)]
struct Args {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Print the robot model: joints with limits, mass, height, centre of mass, soles.
    Model {
        /// The URDF (default: the checked-in Robo-Erectus).
        urdf: Option<PathBuf>,
    },
}

fn main() {
    let args = Args::parse();
    let result: Result<()> = match args.command {
        Some(Command::Model { urdf }) => cli::model::run(urdf.as_deref()),
        None => cli::model::run(None),
    };
    if let Err(e) = result {
        eprintln!("re-gait: {e:#}");
        std::process::exit(1);
    }
}
