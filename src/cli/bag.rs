//! `re-gait bag info DIR` and `re-gait bag recover DIR [--out OUT]`: rosbag2 bags without ROS.

use anyhow::Result;
use re_gait::bag::{Bag, recover};
use std::path::PathBuf;

/// `re-gait bag ...`.
#[derive(clap::Args, Debug)]
pub struct BagArgs {
    #[command(subcommand)]
    command: BagCommand,
}

#[derive(clap::Subcommand, Debug)]
enum BagCommand {
    /// Topics, types, counts, duration of a bag (MCAP or sqlite3), like `ros2 bag info`.
    Info {
        /// The bag directory.
        dir: PathBuf,
    },
    /// Write a closed copy of a bag whose recorder was killed: every complete chunk.
    Recover {
        /// The damaged bag directory.
        dir: PathBuf,
        /// The new bag directory (default: DIR_recovered).
        #[arg(long, value_name = "OUT")]
        out: Option<PathBuf>,
    },
}

/// Run `bag ...`.
pub fn run_bag(a: BagArgs) -> Result<()> {
    match a.command {
        BagCommand::Info { dir } => {
            let bag = Bag::open(&dir)?;
            let s = bag.summary()?;
            print!("{}", bag.describe(&s));
            Ok(())
        }
        BagCommand::Recover { dir, out } => {
            let out = out.unwrap_or_else(|| {
                let mut s = dir.clone().into_os_string();
                s.push("_recovered");
                PathBuf::from(s)
            });
            let r = recover::recover(&dir, &out)?;
            for c in &r.skipped {
                println!("{c}");
            }
            println!(
                "{}: {} messages written to {}{}",
                dir.display(),
                r.info.message_count,
                out.display(),
                if r.truncated {
                    " (the source was cut off: every complete chunk was kept)"
                } else if !r.skipped.is_empty() {
                    " (the damaged chunks listed above were left out, every other was kept)"
                } else {
                    " (the source was complete)"
                }
            );
            Ok(())
        }
    }
}
