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
    /// Run the ROS 2 node `re_gait` (also what no subcommand does).
    #[cfg(feature = "ros")]
    Node(cli::node::NodeArgs),
    /// Call a service of a running node: `call optimize [...]`, `call walk true|false`.
    #[cfg(feature = "ros")]
    Call(cli::call::CallArgs),
    /// Optimise a gait offline; write gait.yaml, trajectory.csv and SVG pictures.
    Optimize(cli::optimize::OptimizeArgs),
    /// Write the trajectory and pictures of an existing gait file.
    Export(cli::optimize::ExportArgs),
    /// Serve the cost function on stdin/stdout for external optimisers.
    Evaluate(cli::optimize::EvaluateArgs),
    /// Inspect or recover a rosbag2 bag: `bag info DIR`, `bag recover DIR`.
    #[cfg(feature = "bags")]
    Bag(cli::bag::BagArgs),
    /// Publish a rosbag2 bag's messages at their recorded timing, like `ros2 bag play`.
    #[cfg(feature = "ros")]
    Replay(cli::replay::ReplayArgs),
}

fn main() {
    // ROS launch appends `--ros-args ...`: take that part out before clap sees the rest.
    #[cfg(feature = "ros")]
    let (argv, ros_args) = cli::node::split_ros_args(std::env::args_os());
    #[cfg(not(feature = "ros"))]
    let argv = std::env::args_os();
    let args = Args::parse_from(argv);
    let result: Result<()> = match args.command {
        Some(Command::Model { urdf }) => cli::model::run(urdf.as_deref()),
        #[cfg(feature = "ros")]
        Some(Command::Node(a)) => cli::node::run(a, ros_args),
        #[cfg(feature = "ros")]
        Some(Command::Call(c)) => cli::call::run(c),
        Some(Command::Optimize(a)) => cli::optimize::run_optimize(a),
        Some(Command::Export(a)) => cli::optimize::run_export(a),
        Some(Command::Evaluate(a)) => cli::optimize::run_evaluate(a),
        #[cfg(feature = "bags")]
        Some(Command::Bag(a)) => cli::bag::run_bag(a),
        #[cfg(feature = "ros")]
        Some(Command::Replay(a)) => cli::replay::run(a),
        #[cfg(feature = "ros")]
        None => cli::node::run(Default::default(), ros_args),
        #[cfg(not(feature = "ros"))]
        None => Err(anyhow::anyhow!(
            "no subcommand given, and this build has no ROS node (built without the `ros` \
             feature): see `re-gait --help`"
        )),
    };
    if let Err(e) = result {
        eprintln!("re-gait: {e:#}");
        std::process::exit(1);
    }
}
