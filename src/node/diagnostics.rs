//! `/diagnostics`: every `diagnostics_period_s` one `diagnostic_msgs/DiagnosticArray` with one
//! status, `re_gait: servo`, built from the servo loop's counters: the walker state, whether an
//! optimisation runs, the configured and achieved rate, missed ticks, refused publishes, values the
//! last-line guard had to hold inside the URDF limits, the worst wake-up lateness, the ZMP margin
//! and the cost of the last optimisation; and the faults ([`Faults`]): ERROR while the rate guard
//! holds the stream or after the servo thread panicked, WARN for a guard trip since recovered, a
//! walk that could not start again, and commands dropped because their askers stopped waiting;
//! and, when recording, whether a write error stopped the recording ([`add_recording`]).

use super::servo::ServoStats;
use crate::gait::WalkState;
use crate::msgs::{DiagnosticArray, DiagnosticStatus, Header, KeyValue, Time};
use std::sync::atomic::Ordering;
use std::time::Instant;

/// The counters at one moment.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Snapshot {
    /// When taken.
    pub(crate) at: Instant,
    /// Ticks published so far.
    pub(crate) ticks: u64,
    /// Ticks skipped so far.
    pub(crate) missed: u64,
    /// Refused publishes so far.
    pub(crate) publish_failures: u64,
    /// Values held inside the limits so far.
    pub(crate) clamped: u64,
    /// Worst wake-up lateness since the previous snapshot, s.
    pub(crate) max_late_s: f64,
    /// Longest tick since the previous snapshot, s.
    pub(crate) max_tick_s: f64,
    /// Last ZMP margin, m.
    pub(crate) margin_m: f64,
    /// Last walker state.
    pub(crate) state: WalkState,
    /// The faults so far.
    pub(crate) faults: Faults,
    /// The `/clock` readings so far (with `use_sim_time`).
    pub(crate) clock: ClockCounts,
    /// Falls and the IMU.
    pub(crate) fall: FallCounts,
}

/// What the servo loop counted of the IMU and of falls at one moment.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct FallCounts {
    /// IMU readings received.
    pub(crate) imu_readings: u64,
    /// IMU messages that could not be read.
    pub(crate) bad_imu: u64,
    /// Foot wrench readings received (both feet).
    pub(crate) foot_wrenches: u64,
    /// Foot wrench messages that could not be read.
    pub(crate) bad_foot_wrenches: u64,
    /// Falls detected.
    pub(crate) falls: u64,
    /// Down now.
    pub(crate) fallen: bool,
    /// The last fall's cause.
    pub(crate) cause: String,
    /// The stamp of the tick that detected it, ns of ROS time (0: no fall yet).
    pub(crate) stamp_ns: i64,
    /// The last tilt, rad (NaN: no reading).
    pub(crate) tilt_rad: f64,
    /// The IMU's readings are trusted.
    pub(crate) loop_closed: bool,
    /// Why the loop is open or closed.
    pub(crate) loop_reason: String,
    /// Times the readings went wrong.
    pub(crate) sensor_faults: u64,
    /// The last time they did, in words.
    pub(crate) sensor_fault: String,
    /// The stabiliser's largest joint correction now, rad.
    pub(crate) correction_rad: f64,
    /// Its largest since the start, rad.
    pub(crate) max_correction_rad: f64,
    /// Early and late footfalls the touchdown timing answered.
    pub(crate) touchdowns_early: u64,
    pub(crate) touchdowns_late: u64,
    /// The walk clock's lead over real time from them, s.
    pub(crate) touchdown_shift_s: f64,
    /// The larger sole offset now (lowered or raised), m.
    pub(crate) touchdown_extension_m: f64,
    /// Points streamed without their lowering (the leg could not reach it).
    pub(crate) touchdown_unreachable: u64,
}

impl FallCounts {
    fn take(stats: &ServoStats) -> FallCounts {
        FallCounts {
            imu_readings: stats.imu_readings.load(Ordering::Relaxed),
            bad_imu: stats.bad_imu.load(Ordering::Relaxed),
            foot_wrenches: stats.foot_wrenches.load(Ordering::Relaxed),
            bad_foot_wrenches: stats.bad_foot_wrenches.load(Ordering::Relaxed),
            falls: stats.falls.load(Ordering::Relaxed),
            fallen: stats.fallen.load(Ordering::Relaxed),
            cause: stats
                .fall_cause
                .lock()
                .map(|c| c.clone())
                .unwrap_or_default(),
            stamp_ns: stats.fall_stamp_ns.load(Ordering::Relaxed),
            tilt_rad: f64::from_bits(stats.tilt_bits.load(Ordering::Relaxed)),
            loop_closed: stats.loop_closed.load(Ordering::Relaxed),
            loop_reason: stats
                .loop_reason
                .lock()
                .map(|c| c.clone())
                .unwrap_or_default(),
            sensor_faults: stats.sensor_faults.load(Ordering::Relaxed),
            sensor_fault: stats
                .sensor_fault
                .lock()
                .map(|c| c.clone())
                .unwrap_or_default(),
            correction_rad: f64::from_bits(stats.correction_bits.load(Ordering::Relaxed)),
            max_correction_rad: f64::from_bits(stats.max_correction_bits.load(Ordering::Relaxed)),
            touchdowns_early: stats.touchdowns_early.load(Ordering::Relaxed),
            touchdowns_late: stats.touchdowns_late.load(Ordering::Relaxed),
            touchdown_shift_s: f64::from_bits(stats.touchdown_shift_bits.load(Ordering::Relaxed)),
            touchdown_extension_m: f64::from_bits(
                stats.touchdown_extension_bits.load(Ordering::Relaxed),
            ),
            touchdown_unreachable: stats.touchdown_unreachable.load(Ordering::Relaxed),
        }
    }
}

/// What the servo loop counted of `/clock` at one moment.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct ClockCounts {
    /// Readings taken.
    pub(crate) readings: u64,
    /// The last reading, ns.
    pub(crate) ns: i64,
    /// Times the clock went back.
    pub(crate) resets: u64,
    /// The reading before the last time it went back, ns.
    pub(crate) reset_from_ns: i64,
    /// Messages that could not be read.
    pub(crate) bad: u64,
}

impl ClockCounts {
    fn take(stats: &ServoStats) -> ClockCounts {
        ClockCounts {
            readings: stats.clocks.load(Ordering::Relaxed),
            ns: stats.clock_ns.load(Ordering::Relaxed),
            resets: stats.clock_resets.load(Ordering::Relaxed),
            reset_from_ns: stats.reset_from_ns.load(Ordering::Relaxed),
            bad: stats.bad_clocks.load(Ordering::Relaxed),
        }
    }
}

/// The servo loop's fault counters at one moment.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Faults {
    /// Times the rate guard tripped.
    pub(crate) guard_trips: u64,
    /// The guard holds the stream (or is bringing it back to the stand).
    pub(crate) holding: bool,
    /// Walks that could not start again after a stop.
    pub(crate) restart_failures: u64,
    /// Commands dropped past their deadline.
    pub(crate) expired: u64,
    /// The last fault in words.
    pub(crate) last: String,
    /// The servo thread's panic.
    pub(crate) panic: Option<String>,
}

impl Faults {
    fn take(stats: &ServoStats) -> Faults {
        Faults {
            guard_trips: stats.guard_trips.load(Ordering::Relaxed),
            holding: stats.holding.load(Ordering::Relaxed),
            restart_failures: stats.restart_failures.load(Ordering::Relaxed),
            expired: stats.expired.load(Ordering::Relaxed),
            last: stats.fault(),
            panic: stats.panicked(),
        }
    }
}

impl Snapshot {
    /// Read the counters (and restart the lateness maximum).
    pub(crate) fn take(stats: &ServoStats) -> Snapshot {
        Snapshot {
            at: Instant::now(),
            ticks: stats.ticks.load(Ordering::Relaxed),
            missed: stats.missed.load(Ordering::Relaxed),
            publish_failures: stats.publish_failures.load(Ordering::Relaxed),
            clamped: stats.clamped.load(Ordering::Relaxed),
            max_late_s: stats.max_late_ns.swap(0, Ordering::Relaxed) as f64 * 1e-9,
            max_tick_s: stats.max_tick_ns.swap(0, Ordering::Relaxed) as f64 * 1e-9,
            margin_m: stats.margin(),
            state: stats.state(),
            faults: Faults::take(stats),
            clock: ClockCounts::take(stats),
            fall: FallCounts::take(stats),
        }
    }
}

/// What goes into one status besides the counters.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Context {
    /// Configured servo rate, Hz.
    pub(crate) rate_hz: f64,
    /// An optimisation is running.
    pub(crate) optimising: bool,
    /// Cost of the last successful optimisation.
    pub(crate) last_cost: Option<f64>,
    /// The robot's name, as the hardware id.
    pub(crate) hardware_id: String,
    /// The servo thread runs at real-time priority.
    pub(crate) realtime: bool,
    /// The loop ticks on `/clock` (`use_sim_time`).
    pub(crate) sim_time: bool,
    /// The stabiliser is enabled (`node.stabiliser.enabled`).
    pub(crate) stabiliser: bool,
    /// The touchdown timing runs (`node.touchdown.enabled`, with foot topics).
    pub(crate) touchdown: bool,
}

/// Achieved rate over a window, Hz.
pub(crate) fn achieved_rate_hz(prev: &Snapshot, now: &Snapshot) -> f64 {
    let dt = now.at.saturating_duration_since(prev.at).as_secs_f64();
    if dt > 0.0 {
        now.ticks.saturating_sub(prev.ticks) as f64 / dt
    } else {
        0.0
    }
}

/// The status for the window from `prev` to `now`.
pub(crate) fn status(prev: &Snapshot, now: &Snapshot, ctx: &Context) -> DiagnosticStatus {
    let rate = achieved_rate_hz(prev, now);
    // A status sent early (at a fall) covers too short a window to judge the rate by.
    let short = now.at.saturating_duration_since(prev.at).as_secs_f64() < 0.5;
    let missed_now = now.missed.saturating_sub(prev.missed);
    let failed_now = now.publish_failures.saturating_sub(prev.publish_failures);
    let mut problems: Vec<String> = Vec::new();
    let mut level = DiagnosticStatus::OK;
    if now.clamped > 0 {
        level = DiagnosticStatus::ERROR;
        problems.push(format!(
            "{} setpoint values held at the URDF limits",
            now.clamped
        ));
    }
    let f = &now.faults;
    if let Some(p) = &f.panic {
        level = DiagnosticStatus::ERROR;
        problems.push(format!("the servo thread panicked ({p}); the node exits"));
    }
    if now.fall.fallen {
        level = DiagnosticStatus::ERROR;
        problems.push(format!(
            "the robot fell ({}): /walk is refused until it stands and /reset is called",
            now.fall.cause
        ));
    } else if f.holding {
        level = DiagnosticStatus::ERROR;
        problems.push(f.last.clone());
    }
    let mut warn = |p: String| {
        level = level.max(DiagnosticStatus::WARN);
        problems.push(p);
    };
    if !f.holding && f.guard_trips > prev.faults.guard_trips {
        warn(format!("the rate guard tripped and recovered: {}", f.last));
    }
    if f.restart_failures > prev.faults.restart_failures {
        warn(f.last.clone());
    }
    let fl = &now.fall;
    if !fl.loop_closed && fl.sensor_faults > 0 {
        warn(format!("open loop: {}", fl.loop_reason));
    } else if fl.sensor_faults > prev.fall.sensor_faults {
        warn(format!(
            "the IMU's readings went wrong ({}) and are trusted again",
            fl.sensor_fault
        ));
    }
    let expired_now = f.expired.saturating_sub(prev.faults.expired);
    if expired_now > 0 {
        warn(format!(
            "{expired_now} commands dropped: their askers had stopped waiting"
        ));
    }
    if missed_now > 0 {
        warn(format!("{missed_now} ticks missed"));
    }
    if failed_now > 0 {
        warn(format!("{failed_now} publishes refused (send window full)"));
    }
    if ctx.sim_time {
        // The rate follows the simulation, whatever its speed.
        clock_problems(prev, now).into_iter().for_each(&mut warn);
    } else if (rate - ctx.rate_hz).abs() > 0.01 * ctx.rate_hz && !now.fall.fallen && !short {
        warn(format!("rate {rate:.1} Hz of {:.1} Hz", ctx.rate_hz));
    }
    if now.margin_m < 0.0 {
        warn(format!(
            "ZMP {:.4} m outside the support polygon",
            -now.margin_m
        ));
    }
    let mut message = now.state.name().to_string();
    if ctx.optimising {
        message.push_str(", optimising");
    }
    for p in &problems {
        message.push_str("; ");
        message.push_str(p);
    }
    let kv = |k: &str, v: String| KeyValue {
        key: k.into(),
        value: v,
    };
    let mut values = vec![
        kv("state", now.state.name().into()),
        kv("optimising", ctx.optimising.to_string()),
        kv("servo_rate_hz", format!("{:.3}", ctx.rate_hz)),
        kv("achieved_rate_hz", format!("{rate:.3}")),
        kv("missed_ticks", now.missed.to_string()),
        kv("publish_failures", now.publish_failures.to_string()),
        kv("limit_holds", now.clamped.to_string()),
        kv("guard_trips", f.guard_trips.to_string()),
        kv("holding", f.holding.to_string()),
        kv("restart_failures", f.restart_failures.to_string()),
        kv("expired_commands", f.expired.to_string()),
        kv("max_wake_late_ms", format!("{:.3}", now.max_late_s * 1e3)),
        kv("max_tick_ms", format!("{:.3}", now.max_tick_s * 1e3)),
        kv("realtime", ctx.realtime.to_string()),
        kv("zmp_margin_m", format!("{:.5}", now.margin_m)),
        kv(
            "last_cost",
            ctx.last_cost
                .map_or_else(|| "none".into(), |c| format!("{c:.6}")),
        ),
    ];
    values.extend(clock_values(prev, now, ctx));
    values.extend([
        kv(
            "loop",
            if fl.loop_closed { "closed" } else { "open" }.into(),
        ),
        kv("loop_reason", fl.loop_reason.clone()),
        kv(
            "stabiliser",
            match (ctx.stabiliser, fl.loop_closed) {
                (false, _) => "off (node.stabiliser.enabled false)",
                (true, true) => "on",
                (true, false) => "on, idle while the loop is open",
            }
            .into(),
        ),
        kv(
            "stabiliser_correction_rad",
            format!("{:.4}", fl.correction_rad),
        ),
        kv(
            "stabiliser_max_correction_rad",
            format!("{:.4}", fl.max_correction_rad),
        ),
        kv(
            "touchdown",
            if ctx.touchdown {
                "on"
            } else {
                "off (node.touchdown.enabled false, or no foot wrench topics)"
            }
            .into(),
        ),
        kv("touchdowns_early", fl.touchdowns_early.to_string()),
        kv("touchdowns_late", fl.touchdowns_late.to_string()),
        kv("touchdown_shift_s", format!("{:.4}", fl.touchdown_shift_s)),
        kv(
            "touchdown_extension_m",
            format!("{:.4}", fl.touchdown_extension_m),
        ),
        kv(
            "touchdown_unreachable",
            fl.touchdown_unreachable.to_string(),
        ),
        kv("sensor_faults", fl.sensor_faults.to_string()),
        kv("fallen", fl.fallen.to_string()),
        kv("falls", fl.falls.to_string()),
        kv(
            "fall_stamp",
            if fl.falls > 0 {
                stamp_text(fl.stamp_ns)
            } else {
                "none".into()
            },
        ),
        kv("imu_readings", fl.imu_readings.to_string()),
        kv("foot_wrench_readings", fl.foot_wrenches.to_string()),
        kv("foot_wrench_unreadable", fl.bad_foot_wrenches.to_string()),
        kv(
            "torso_tilt_rad",
            if fl.tilt_rad.is_finite() {
                format!("{:.4}", fl.tilt_rad)
            } else {
                "none".into()
            },
        ),
    ]);
    DiagnosticStatus {
        level,
        name: "re_gait: servo".into(),
        message,
        hardware_id: ctx.hardware_id.clone(),
        values,
    }
}

/// What is wrong with `/clock` in the window from `prev` to `now` (with `use_sim_time`).
fn clock_problems(prev: &Snapshot, now: &Snapshot) -> Vec<String> {
    let (was, is) = (&prev.clock, &now.clock);
    let mut out = Vec::new();
    if is.readings == was.readings {
        out.push(if is.readings == 0 {
            "use_sim_time: waiting for the first /clock; nothing is streamed".to_string()
        } else {
            format!(
                "use_sim_time: no /clock for {:.1} s (the last at {:.3} s); nothing is streamed",
                now.at.saturating_duration_since(prev.at).as_secs_f64(),
                is.ns as f64 * 1e-9
            )
        });
    }
    if is.resets > was.resets {
        out.push(format!(
            "the clock went back from {:.3} s (a simulation reset): the stream restarted at the \
             stand",
            is.reset_from_ns as f64 * 1e-9
        ));
    }
    if is.bad > was.bad {
        out.push(format!(
            "{} /clock messages could not be read",
            is.bad - was.bad
        ));
    }
    out
}

/// The time source, and with `use_sim_time` the simulated time and its speed.
fn clock_values(prev: &Snapshot, now: &Snapshot, ctx: &Context) -> Vec<KeyValue> {
    let kv = |k: &str, v: String| KeyValue {
        key: k.into(),
        value: v,
    };
    if !ctx.sim_time {
        return vec![kv("time_source", "system".into())];
    }
    let wall = now.at.saturating_duration_since(prev.at).as_secs_f64();
    let sim = (now.clock.ns - prev.clock.ns) as f64 * 1e-9;
    let factor = if wall > 0.0 && prev.clock.readings > 0 {
        format!("{:.3}", sim / wall)
    } else {
        "none".into()
    };
    vec![
        kv("time_source", "sim (/clock)".into()),
        kv("sim_time_s", format!("{:.3}", now.clock.ns as f64 * 1e-9)),
        kv("clock_readings", now.clock.readings.to_string()),
        kv("real_time_factor", factor),
        kv("clock_resets", now.clock.resets.to_string()),
    ]
}

/// A ROS time as seconds with all nine digits of its nanoseconds (`12.340000000`), as
/// `ros2 topic echo` shows a stamp.
fn stamp_text(ns: i64) -> String {
    let (sec, nsec) = (ns.div_euclid(1_000_000_000), ns.rem_euclid(1_000_000_000));
    format!("{sec}.{nsec:09}")
}

/// Add the recorder's state to `status` (when the node records): `recording` is `ok`, or, once a
/// write error (a full disk) stopped the recording, `stopped` with the level ERROR and the reason
/// in the message; `recorded` and `record_dropped` count the messages. Messages dropped since the
/// last status (the bag writer fell a whole pool behind, a slow disk) raise the level to WARN and
/// say how many. The stream goes on either way.
pub(crate) fn add_recording(
    status: &mut DiagnosticStatus,
    failure: Option<&str>,
    (written, dropped, new_drops): (u64, u64, u64),
) {
    let value = match failure {
        None => {
            if new_drops > 0 {
                status.level = status.level.max(DiagnosticStatus::WARN);
                status.message.push_str(&format!(
                    "; {new_drops} messages not recorded: the bag writer fell behind (a slow disk)"
                ));
            }
            "ok"
        }
        Some(why) => {
            status.level = DiagnosticStatus::ERROR;
            status.message.push_str("; ");
            status.message.push_str(why);
            "stopped"
        }
    };
    for (key, value) in [
        ("recording", value.to_string()),
        ("recorded", written.to_string()),
        ("record_dropped", dropped.to_string()),
    ] {
        status.values.push(KeyValue {
            key: key.into(),
            value,
        });
    }
}

/// The array for one status, stamped `stamp`.
pub(crate) fn array(stamp: Time, status: DiagnosticStatus) -> DiagnosticArray {
    DiagnosticArray {
        header: Header {
            stamp,
            frame_id: String::new(),
        },
        status: vec![status],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    fn snap(at: Instant, ticks: u64) -> Snapshot {
        Snapshot {
            at,
            ticks,
            missed: 0,
            publish_failures: 0,
            clamped: 0,
            max_late_s: 0.0,
            max_tick_s: 0.0,
            margin_m: 0.02,
            state: WalkState::Standing,
            faults: Faults::default(),
            clock: ClockCounts::default(),
            fall: FallCounts::default(),
        }
    }

    fn ctx() -> Context {
        Context {
            rate_hz: 100.0,
            optimising: false,
            last_cost: None,
            hardware_id: "robo_erectus".into(),
            realtime: true,
            sim_time: false,
            stabiliser: true,
            touchdown: false,
        }
    }

    fn value<'a>(s: &'a DiagnosticStatus, key: &str) -> &'a str {
        &s.values.iter().find(|kv| kv.key == key).expect(key).value
    }

    #[test]
    fn steady_stream_is_ok() {
        let t0 = Instant::now();
        let s = status(
            &snap(t0, 0),
            &snap(t0 + Duration::from_secs(1), 100),
            &ctx(),
        );
        assert_eq!(s.level, DiagnosticStatus::OK);
        assert_eq!(s.message, "standing");
        assert_eq!(value(&s, "achieved_rate_hz"), "100.000");
        assert_eq!(value(&s, "last_cost"), "none");
    }

    #[test]
    fn missed_ticks_and_slow_rate_warn() {
        let t0 = Instant::now();
        let mut now = snap(t0 + Duration::from_secs(1), 90);
        now.missed = 10;
        let mut c = ctx();
        c.optimising = true;
        c.last_cost = Some(1.5);
        let s = status(&snap(t0, 0), &now, &c);
        assert_eq!(s.level, DiagnosticStatus::WARN);
        assert!(
            s.message
                .starts_with("standing, optimising; 10 ticks missed"),
            "{}",
            s.message
        );
        assert_eq!(value(&s, "missed_ticks"), "10");
        assert_eq!(value(&s, "last_cost"), "1.500000");
    }

    #[test]
    fn a_stopped_recording_is_an_error_and_says_why() {
        let t0 = Instant::now();
        let now = snap(t0 + Duration::from_secs(1), 100);
        let mut s = status(&snap(t0, 0), &now, &ctx());
        add_recording(&mut s, None, (200, 0, 0));
        assert_eq!(s.level, DiagnosticStatus::OK);
        assert_eq!(value(&s, "recording"), "ok");
        let why = "recording stopped: run_0.mcap: No space left on device (os error 28)";
        add_recording(&mut s, Some(why), (200, 0, 0));
        assert_eq!(s.level, DiagnosticStatus::ERROR);
        assert_eq!(s.message, format!("standing; {why}"));
        assert!(
            s.values
                .iter()
                .any(|kv| kv.key == "recording" && kv.value == "stopped")
        );
    }

    #[test]
    fn messages_the_recorder_dropped_warn_once_and_are_counted() {
        let t0 = Instant::now();
        let now = snap(t0 + Duration::from_secs(1), 100);
        let mut s = status(&snap(t0, 0), &now, &ctx());
        add_recording(&mut s, None, (1000, 40, 40));
        assert_eq!(s.level, DiagnosticStatus::WARN);
        assert!(
            s.message
                .ends_with("; 40 messages not recorded: the bag writer fell behind (a slow disk)"),
            "{}",
            s.message
        );
        assert_eq!(value(&s, "recorded"), "1000");
        assert_eq!(value(&s, "record_dropped"), "40");
        // The next status with no new drops is OK again; the count stays.
        let mut s = status(&snap(t0, 0), &now, &ctx());
        add_recording(&mut s, None, (1100, 40, 0));
        assert_eq!(s.level, DiagnosticStatus::OK);
        assert_eq!(value(&s, "record_dropped"), "40");
    }

    #[test]
    fn held_limits_are_an_error() {
        let t0 = Instant::now();
        let mut now = snap(t0 + Duration::from_secs(1), 100);
        now.clamped = 3;
        assert_eq!(
            status(&snap(t0, 0), &now, &ctx()).level,
            DiagnosticStatus::ERROR
        );
    }

    #[test]
    fn a_held_stream_is_an_error_and_a_recovered_one_a_warning() {
        let t0 = Instant::now();
        let prev = snap(t0, 0);
        let mut now = snap(t0 + Duration::from_secs(1), 100);
        now.faults.guard_trips = 1;
        now.faults.holding = true;
        now.faults.last = "stream held: joint 'x' would move".into();
        let s = status(&prev, &now, &ctx());
        assert_eq!(s.level, DiagnosticStatus::ERROR);
        assert!(s.message.contains("joint 'x'"), "{}", s.message);
        assert_eq!(value(&s, "guard_trips"), "1");
        now.faults.holding = false;
        let s = status(&prev, &now, &ctx());
        assert_eq!(s.level, DiagnosticStatus::WARN);
        assert!(s.message.contains("tripped and recovered"), "{}", s.message);
        // The next window, with nothing new, is OK again.
        let mut later = snap(t0 + Duration::from_secs(2), 200);
        later.faults = now.faults.clone();
        assert_eq!(status(&now, &later, &ctx()).level, DiagnosticStatus::OK);
    }

    #[test]
    fn a_panic_and_dropped_commands_are_reported() {
        let t0 = Instant::now();
        let mut now = snap(t0 + Duration::from_secs(1), 100);
        now.faults.expired = 2;
        let s = status(&snap(t0, 0), &now, &ctx());
        assert_eq!(s.level, DiagnosticStatus::WARN);
        assert!(s.message.contains("2 commands dropped"), "{}", s.message);
        now.faults.panic = Some("boom".into());
        let s = status(&snap(t0, 0), &now, &ctx());
        assert_eq!(s.level, DiagnosticStatus::ERROR);
        assert!(s.message.contains("panicked (boom)"), "{}", s.message);
    }

    fn sim_snap(at: Instant, ticks: u64, readings: u64, ns: i64) -> Snapshot {
        let mut s = snap(at, ticks);
        s.clock.readings = readings;
        s.clock.ns = ns;
        s
    }

    fn sim_ctx() -> Context {
        Context {
            sim_time: true,
            ..ctx()
        }
    }

    #[test]
    fn on_sim_time_the_rate_follows_the_clock_and_no_clock_warns() {
        let t0 = Instant::now();
        let t1 = t0 + Duration::from_secs(1);
        // Half real time: 50 ticks in a wall second is right, not a slow rate.
        let s = status(
            &sim_snap(t0, 0, 1, 0),
            &sim_snap(t1, 50, 51, 500_000_000),
            &sim_ctx(),
        );
        assert_eq!(s.level, DiagnosticStatus::OK, "{}", s.message);
        assert_eq!(value(&s, "time_source"), "sim (/clock)");
        assert_eq!(value(&s, "real_time_factor"), "0.500");
        assert_eq!(value(&s, "sim_time_s"), "0.500");
        // The same window on the system clock warns about the rate.
        let s = status(&snap(t0, 0), &snap(t1, 50), &ctx());
        assert_eq!(s.level, DiagnosticStatus::WARN);
        assert_eq!(value(&s, "time_source"), "system");
        // No reading yet, then none for a window.
        let s = status(&sim_snap(t0, 0, 0, 0), &sim_snap(t1, 0, 0, 0), &sim_ctx());
        assert_eq!(s.level, DiagnosticStatus::WARN);
        assert!(
            s.message.contains("waiting for the first /clock"),
            "{}",
            s.message
        );
        let s = status(
            &sim_snap(t0, 7, 7, 70_000_000),
            &sim_snap(t1, 7, 7, 70_000_000),
            &sim_ctx(),
        );
        assert_eq!(s.level, DiagnosticStatus::WARN);
        assert!(
            s.message
                .contains("no /clock for 1.0 s (the last at 0.070 s)"),
            "{}",
            s.message
        );
    }

    #[test]
    fn a_clock_going_back_warns_once() {
        let t0 = Instant::now();
        let prev = sim_snap(t0, 100, 100, 1_000_000_000);
        let mut now = sim_snap(t0 + Duration::from_secs(1), 120, 120, 100_000_000);
        now.clock.resets = 1;
        now.clock.reset_from_ns = 1_100_000_000;
        let s = status(&prev, &now, &sim_ctx());
        assert_eq!(s.level, DiagnosticStatus::WARN);
        assert!(
            s.message.contains("the clock went back from 1.100 s"),
            "{}",
            s.message
        );
        assert_eq!(value(&s, "clock_resets"), "1");
        let mut later = sim_snap(t0 + Duration::from_secs(2), 220, 220, 1_100_000_000);
        later.clock.resets = 1;
        assert_eq!(status(&now, &later, &sim_ctx()).level, DiagnosticStatus::OK);
    }

    #[test]
    fn an_untrusted_imu_warns_while_the_loop_is_open_and_no_imu_is_fine() {
        let t0 = Instant::now();
        let t1 = t0 + Duration::from_secs(1);
        let prev = snap(t0, 0);
        let mut now = snap(t1, 100);
        now.fall.loop_reason = "no IMU reading".into();
        let s = status(&prev, &now, &ctx());
        assert_eq!(s.level, DiagnosticStatus::OK, "{}", s.message);
        assert_eq!(value(&s, "loop"), "open");
        assert_eq!(value(&s, "loop_reason"), "no IMU reading");
        now.fall.sensor_faults = 1;
        now.fall.sensor_fault = "the IMU reported NaN or infinity".into();
        now.fall.loop_reason = now.fall.sensor_fault.clone();
        let s = status(&prev, &now, &ctx());
        assert_eq!(s.level, DiagnosticStatus::WARN);
        assert!(
            s.message
                .contains("open loop: the IMU reported NaN or infinity"),
            "{}",
            s.message
        );
        // Closed again within the window: still said once; the next window is OK.
        now.fall.loop_closed = true;
        now.fall.loop_reason = "the IMU's readings are trusted".into();
        let s = status(&prev, &now, &ctx());
        assert_eq!(s.level, DiagnosticStatus::WARN);
        assert!(s.message.contains("went wrong"), "{}", s.message);
        assert_eq!(value(&s, "loop"), "closed");
        let mut later = snap(t1 + Duration::from_secs(1), 200);
        later.fall = now.fall.clone();
        assert_eq!(status(&now, &later, &ctx()).level, DiagnosticStatus::OK);
    }

    #[test]
    fn a_fall_is_an_error_and_an_early_status_does_not_judge_the_rate() {
        let t0 = Instant::now();
        let mut now = snap(t0 + Duration::from_millis(200), 5);
        now.fall.fallen = true;
        now.fall.falls = 1;
        now.fall.cause = "torso tilt 0.510 rad past node.fall.tilt_rad = 0.5 rad".into();
        now.fall.stamp_ns = 12_340_000_000;
        let before = status(&snap(t0, 0), &snap(t0, 0), &ctx());
        assert_eq!(value(&before, "fall_stamp"), "none");
        let s = status(&snap(t0, 0), &now, &ctx());
        assert_eq!(s.level, DiagnosticStatus::ERROR);
        assert!(
            s.message.contains("the robot fell (torso tilt 0.510"),
            "{}",
            s.message
        );
        assert!(!s.message.contains(" Hz of "), "{}", s.message);
        assert_eq!(value(&s, "fallen"), "true");
        assert_eq!(value(&s, "fall_stamp"), "12.340000000");
    }
}
