//! `re-gait replay DIR [--rate X] [--loop] [--topics T ...]`: publish a rosbag2 bag's messages
//! at their recorded timing, without ROS.

use anyhow::{Context, Result, bail};
use re_gait::bag::{self, Bag, play, replay};
use re_gait::node::config;
use signal_hook::consts::{SIGINT, SIGTERM};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

/// `re-gait replay ...`.
#[derive(clap::Args, Debug)]
pub struct ReplayArgs {
    /// The bag directory (MCAP or sqlite3 storage).
    dir: PathBuf,
    /// Speed factor (2: twice as fast), in (0, 1000].
    #[arg(long, default_value_t = 1.0)]
    rate: f64,
    /// Play again from the start at the end, until SIGINT or SIGTERM.
    #[arg(long = "loop")]
    repeat: bool,
    /// Play only these topics.
    #[arg(long, num_args = 1.., value_name = "TOPIC")]
    topics: Vec<String>,
    /// Before playing, wait up to this long (s) for every played topic to have a subscriber
    /// (a subscriber already running would otherwise miss the messages published before
    /// discovery matched it). 0: do not wait.
    #[arg(long, default_value_t = 2.0, value_name = "SECONDS")]
    wait_for_subscribers: f64,
    /// Wait this long (s) before the first message.
    #[arg(long, default_value_t = 0.0, value_name = "SECONDS")]
    delay: f64,
    /// Busy-wait (yield) over the last this many ms before each message instead of sleeping:
    /// sub-millisecond timing on a machine whose sleeps wake late, for a busy core. 0: sleep.
    #[arg(long, default_value_t = 50.0, value_name = "MS")]
    spin_ms: f64,
}

fn seconds(name: &str, v: f64) -> Result<Duration> {
    if !(v.is_finite() && (0.0..=3600.0).contains(&v)) {
        bail!("{name} {v} is outside [0, 3600] s");
    }
    Ok(Duration::from_secs_f64(v))
}

/// Run `replay ...`.
pub fn run(a: ReplayArgs) -> Result<()> {
    let opts = replay::ReplayOptions {
        play: play::PlayOptions {
            rate: a.rate,
            repeat: a.repeat,
            topics: a.topics,
            spin: seconds("--spin-ms", a.spin_ms * 1e-3)?,
        },
        wait_for_subscribers: Some(seconds("--wait-for-subscribers", a.wait_for_subscribers)?)
            .filter(|d| !d.is_zero()),
        delay: seconds("--delay", a.delay)?,
        domain_id: config::domain_id_from_env()?,
    };
    let bag = Bag::open(&a.dir)?;
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [SIGINT, SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop))
            .context("installing signal handlers")?;
    }
    let r = replay::replay(bag, &opts, stop).map_err(|e: bag::BagError| anyhow::anyhow!(e))?;
    for c in &r.skipped {
        eprintln!("re-gait replay: {c}");
    }
    let counts: Vec<String> = r
        .published
        .iter()
        .map(|(t, n)| format!("{t} {n}"))
        .collect();
    eprintln!(
        "re-gait replay: published {} ({} failed) in {} pass(es); lateness against the \
         recorded timing p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms{}",
        counts.join(", "),
        r.failed,
        r.passes,
        r.late_ms.0,
        r.late_ms.1,
        r.late_ms.2,
        if r.truncated {
            "; the bag is cut off: its complete chunks were played"
        } else {
            ""
        }
    );
    Ok(())
}
