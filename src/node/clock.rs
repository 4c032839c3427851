//! Simulated time (`use_sim_time`, the ROS 2 convention): the servo loop ticks on the times a
//! simulator publishes on `/clock` (`rosgraph_msgs/Clock`) instead of the monotonic clock.
//!
//! The lock-step the node keeps with a simulator: the simulator publishes its sensors stamped
//! t, then `/clock` t, once per control period (the node's servo period); on each `/clock` the
//! loop makes the ticks due by t (tick k is due at the first clock's time plus k periods, and is
//! stamped with that nominal time) and publishes their `/joint_trajectory`; the simulator waits
//! for the message stamped t before it steps on. So a slow machine slows the simulation down
//! instead of making the robot miss setpoints.
//!
//! [`Schedule`] is the pure part (which ticks a clock reading makes due, and when the clock went
//! back); [`feed`] starts the thread that reads `/clock` and hands each reading to the servo loop
//! through its command channel, so that the loop waits on one thing only and every command is
//! still served at once while no clock comes.

use super::feed::Feed;
use super::servo::{ServoCommand, ServoStats};
use crate::msgs::Clock;
use ros2_client::Subscription;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::sync::mpsc::Sender;

/// Ticks one clock reading makes at most; when more are due (the clock leapt forward) the
/// earlier ones are skipped and counted as missed, as a late wake-up does in real time. Equal to
/// the streams' keep-last depth, so a burst never pushes out a message not yet sent.
pub(crate) const CATCH_UP_TICKS: u64 = super::STREAM_DEPTH as u64;

/// What a clock reading makes due.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Due {
    /// Not yet time for the next tick (or the same time again).
    Nothing,
    /// Make ticks `first..=last` (counted from the schedule's start), in order; the `skipped`
    /// ticks before `first` are missed.
    Ticks {
        /// The first tick to make.
        first: u64,
        /// The last tick to make.
        last: u64,
        /// Due ticks left out.
        skipped: u64,
    },
    /// The clock went back from `from_ns` to `to_ns` (a simulation reset): restart the stream
    /// there; tick 0 of the new schedule is due now.
    Restart {
        /// The reading before.
        from_ns: i64,
        /// The reading now: the new start.
        to_ns: i64,
    },
}

/// Which ticks are due by the simulated time: tick k at `start + k x period`, `start` being the
/// first reading (or the reading the clock went back to).
#[derive(Clone, Debug)]
pub(crate) struct Schedule {
    period_ns: i64,
    start_ns: Option<i64>,
    next: u64,
    last_ns: i64,
}

impl Schedule {
    /// A schedule of `period_ns` (> 0) that has seen no clock yet.
    pub(crate) fn new(period_ns: u64) -> Schedule {
        Schedule {
            period_ns: period_ns.max(1) as i64,
            start_ns: None,
            next: 0,
            last_ns: 0,
        }
    }

    /// The time tick 0 was due, ns (`None` before the first reading).
    pub(crate) fn start_ns(&self) -> Option<i64> {
        self.start_ns
    }

    /// The last reading, s after the start (0 before the first).
    pub(crate) fn now_s(&self) -> f64 {
        self.start_ns
            .map_or(0.0, |s| (self.last_ns - s) as f64 * 1e-9)
    }

    /// Take the reading `ns`: what it makes due.
    pub(crate) fn on_clock(&mut self, ns: i64) -> Due {
        let Some(start) = self.start_ns else {
            self.begin(ns);
            return Due::Ticks {
                first: 0,
                last: 0,
                skipped: 0,
            };
        };
        if ns < self.last_ns {
            let from_ns = self.last_ns;
            self.begin(ns);
            return Due::Restart { from_ns, to_ns: ns };
        }
        self.last_ns = ns;
        let due = ((ns - start) / self.period_ns) as u64;
        if due < self.next {
            return Due::Nothing;
        }
        let first = self.next.max((due + 1).saturating_sub(CATCH_UP_TICKS));
        let skipped = first - self.next;
        self.next = due + 1;
        Due::Ticks {
            first,
            last: due,
            skipped,
        }
    }

    /// Start over at `ns`, tick 0 taken.
    fn begin(&mut self, ns: i64) {
        self.start_ns = Some(ns);
        self.last_ns = ns;
        self.next = 1;
    }
}

/// Read `/clock` on a thread of its own ([`Feed`]), sending every reading into `to` as
/// [`ServoCommand::Clock`]; readings that cannot be decoded are counted in
/// [`ServoStats::bad_clocks`]. It ends with [`Feed::stop`], or when the loop has gone.
pub(crate) fn feed(
    sub: Subscription<Clock>,
    to: Sender<ServoCommand>,
    stats: Arc<ServoStats>,
) -> std::io::Result<Feed> {
    Feed::spawn(
        "re_gait clock",
        sub,
        move |c: Clock| to.send(ServoCommand::Clock(c.clock.to_nanos())).is_ok(),
        move || {
            stats.bad_clocks.fetch_add(1, Ordering::Relaxed);
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: u64 = 10_000_000;

    fn ticks(first: u64, last: u64, skipped: u64) -> Due {
        Due::Ticks {
            first,
            last,
            skipped,
        }
    }

    #[test]
    fn one_tick_per_period_stamped_from_the_first_reading() {
        let mut s = Schedule::new(P);
        let t0 = 5_000_000_000;
        assert_eq!(s.on_clock(t0), ticks(0, 0, 0));
        assert_eq!(s.start_ns(), Some(t0));
        for k in 1..50 {
            assert_eq!(s.on_clock(t0 + k as i64 * P as i64), ticks(k, k, 0));
        }
        assert!((s.now_s() - 49.0 * 0.01).abs() < 1e-12);
    }

    #[test]
    fn readings_between_ticks_or_repeated_make_nothing() {
        let mut s = Schedule::new(P);
        assert_eq!(s.on_clock(0), ticks(0, 0, 0));
        assert_eq!(s.on_clock(0), Due::Nothing);
        assert_eq!(s.on_clock(4_000_000), Due::Nothing);
        assert_eq!(s.on_clock(9_999_999), Due::Nothing);
        assert_eq!(s.on_clock(10_000_000), ticks(1, 1, 0));
        // A clock at twice the servo period makes two ticks each time.
        assert_eq!(s.on_clock(30_000_000), ticks(2, 3, 0));
    }

    #[test]
    fn a_leap_forward_makes_the_last_ticks_and_counts_the_rest_missed() {
        let mut s = Schedule::new(P);
        s.on_clock(0);
        // 1 s at once: ticks 1..=100 due, the last CATCH_UP_TICKS made.
        let d = s.on_clock(1_000_000_000);
        let n = CATCH_UP_TICKS;
        assert_eq!(d, ticks(101 - n, 100, 100 - n));
        assert_eq!(s.on_clock(1_010_000_000), ticks(101, 101, 0));
    }

    #[test]
    fn the_clock_going_back_restarts_the_schedule_there() {
        let mut s = Schedule::new(P);
        s.on_clock(2_000_000_000);
        s.on_clock(2_010_000_000);
        assert_eq!(
            s.on_clock(0),
            Due::Restart {
                from_ns: 2_010_000_000,
                to_ns: 0
            }
        );
        assert_eq!(s.start_ns(), Some(0));
        assert_eq!(s.now_s(), 0.0);
        assert_eq!(s.on_clock(10_000_000), ticks(1, 1, 0));
    }

    #[test]
    fn before_any_reading_the_time_is_zero() {
        let s = Schedule::new(P);
        assert_eq!(s.start_ns(), None);
        assert_eq!(s.now_s(), 0.0);
    }
}
