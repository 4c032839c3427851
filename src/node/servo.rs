//! The servo loop: on its own thread, once per tick at absolute deadlines
//! (`start + k / servo_rate_hz`, so there is no drift), it takes the commands waiting for it,
//! advances the [`Walker`], samples the setpoint at the tick and at each look-ahead point, puts
//! the message through the last guard ([`super::guard`]: the URDF limits, then each joint's
//! change per tick against its velocity limit), and publishes `/joint_trajectory` and `/zmp` with
//! one stamp, the tick's nominal time (ROS time at the start plus k periods). The messages are
//! allocated once and refilled in place; a publish never waits (`WhenFull::Fail`: a full send
//! window drops the sample and counts it). Between ticks the
//! thread waits on its command channel, so `/walk` and gait changes take effect promptly at any
//! rate; a command whose asker has stopped waiting is dropped, never carried out late.
//! Everything it reports goes through atomics (and, for the rare fault message, a lock it only
//! tries); it never logs. A panic on the thread is caught and handed to the node, which reports
//! it and exits non-zero.

use super::clock::{Due, Schedule};
use super::guard::{Guard, Mode as GuardMode};
use crate::gait::stabilise::{Attitude, CopReading, Reading};
use crate::gait::touchdown::{TouchdownInput, lower_sole};
use crate::gait::walk::Walk;
use crate::gait::walker::{TickSamples, shift_duration};
use crate::gait::{GaitPlan, Setpoint, WalkState, Walker};
use crate::model::{JointLimits, Side};
use crate::msgs::{
    Duration as WireDuration, JointTrajectory, JointTrajectoryPoint, Time, ZmpState,
};
use ros2_client::Publisher;
use serde::{Serialize, Serializer};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicBool, AtomicI64, AtomicU8, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TryRecvError};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// A message shared with the publisher for the length of one `publish`: the writer serializes it
/// and drops its handle before returning, so the loop gets it back with [`Arc::get_mut`] and
/// refills it without allocating.
pub(crate) struct Shared<T>(pub Arc<T>);

impl<T: Serialize> Serialize for Shared<T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.0.serialize(s)
    }
}

/// A change to the walker made on the servo thread between two ticks, given the time (s since the
/// loop started) it takes effect and whether it may start walking (false when the operator asked
/// to stop after the change was requested). Supplied by the optimiser for `apply`. It runs on the
/// servo thread, so it should only move prebuilt data in: whatever it replaces is freed there
/// too, unless it sends that back to another thread.
pub type WalkerChange = Box<dyn FnOnce(&mut Walker, f64, bool) -> Result<(), String> + Send>;

/// What other threads ask of the loop. Each carries the deadline of the answer its asker waits
/// for (past it the command is dropped and counted, not carried out) and where to send the answer
/// (a channel of capacity 1 that the loop fills with `try_send`, so it never waits on the asker).
pub(crate) enum ServoCommand {
    /// `/walk`: walk (true) or stop at the next double support (false).
    Walk {
        /// The request.
        walk: bool,
        /// Carry it out only before this.
        deadline: Instant,
        /// The outcome and the state right after it.
        reply: SyncSender<(Result<(), String>, WalkState)>,
    },
    /// Apply a gait (from `/optimize_gait` with `apply`).
    Change {
        /// The change.
        change: WalkerChange,
        /// [`ServoStats::stops`] when the optimisation was requested: a `/walk false` served
        /// since then keeps the robot standing.
        stops_before: u64,
        /// Carry it out only before this.
        deadline: Instant,
        /// Its outcome: whether the robot walks with the new gait.
        reply: SyncSender<Result<bool, String>>,
    },
    /// `/reset`: leave the fallen state if the robot stands again.
    Reset {
        /// Carry it out only before this.
        deadline: Instant,
        /// What follows, or why not.
        reply: SyncSender<Result<String, String>>,
    },
    /// A `/clock` reading, ns of simulated time (with `use_sim_time`; see [`super::clock`]).
    Clock(i64),
}

/// What the loop reports, readable at any time from any thread.
#[derive(Debug, Default)]
pub(crate) struct ServoStats {
    /// Ticks published.
    pub(crate) ticks: AtomicU64,
    /// Ticks skipped because the loop woke more than one period late.
    pub(crate) missed: AtomicU64,
    /// Publishes refused because a send window was full.
    pub(crate) publish_failures: AtomicU64,
    /// Setpoint values held inside the URDF limits by the loop's last-line guard (should stay 0).
    pub(crate) clamped: AtomicU64,
    /// Largest wake-up lateness since last taken, ns.
    pub(crate) max_late_ns: AtomicU64,
    /// Longest tick (sample, fill, publish) since last taken, ns.
    pub(crate) max_tick_ns: AtomicU64,
    /// ZMP margin of the last tick, m (f64 bits).
    pub(crate) margin_bits: AtomicU64,
    /// [`WalkState`] of the last tick, as [`state_code`].
    pub(crate) state: AtomicU8,
    /// `/walk false` requests carried out.
    pub(crate) stops: AtomicU64,
    /// Commands dropped because their asker had stopped waiting.
    pub(crate) expired: AtomicU64,
    /// Times the rate guard tripped (a jump or a tick without a setpoint).
    pub(crate) guard_trips: AtomicU64,
    /// Walks that could not start again after a stop (a pending restart or gait change).
    pub(crate) restart_failures: AtomicU64,
    /// The guard holds the stream or brings it back to the stand.
    pub(crate) holding: AtomicBool,
    /// The last fault, in words (guard trip or failed restart).
    pub(crate) fault: Mutex<String>,
    /// Set when the servo thread panicked: the panic's message.
    pub(crate) panic: Mutex<Option<String>>,
    /// `/clock` readings taken (with `use_sim_time`).
    pub(crate) clocks: AtomicU64,
    /// The last `/clock` reading, ns.
    pub(crate) clock_ns: AtomicI64,
    /// Times the clock went back and the stream restarted.
    pub(crate) clock_resets: AtomicU64,
    /// The reading before the last time the clock went back, ns.
    pub(crate) reset_from_ns: AtomicI64,
    /// `/clock` messages that could not be read.
    pub(crate) bad_clocks: AtomicU64,
    /// IMU readings received.
    pub(crate) imu_readings: AtomicU64,
    /// IMU messages that could not be read.
    pub(crate) bad_imu: AtomicU64,
    /// Foot wrench readings received (both feet).
    pub(crate) foot_wrenches: AtomicU64,
    /// Foot wrench messages that could not be read.
    pub(crate) bad_foot_wrenches: AtomicU64,
    /// Falls detected.
    pub(crate) falls: AtomicU64,
    /// The robot is down (fallen, not yet reset).
    pub(crate) fallen: AtomicBool,
    /// The last fall's cause, in words.
    pub(crate) fall_cause: Mutex<String>,
    /// The stamp of the tick that detected the last fall, ns of ROS time (0: none yet).
    pub(crate) fall_stamp_ns: AtomicI64,
    /// The torso's tilt at the last tick, rad (f64 bits; NaN without an IMU reading).
    pub(crate) tilt_bits: AtomicU64,
    /// The IMU's readings are trusted: closed loop.
    pub(crate) loop_closed: AtomicBool,
    /// Times the IMU's readings went wrong (stopped, jumped, NaN).
    pub(crate) sensor_faults: AtomicU64,
    /// Why the loop is open or closed, in words.
    pub(crate) loop_reason: Mutex<String>,
    /// The last sensor fault, in words.
    pub(crate) sensor_fault: Mutex<String>,
    /// The stabiliser's largest joint correction at the last tick, rad (f64 bits).
    pub(crate) correction_bits: AtomicU64,
    /// Its largest since the start, rad (f64 bits).
    pub(crate) max_correction_bits: AtomicU64,
    /// Early and late footfalls the touchdown timing answered.
    pub(crate) touchdowns_early: AtomicU64,
    pub(crate) touchdowns_late: AtomicU64,
    /// The walk clock's total lead over real time from the touchdown timing, s (f64 bits).
    pub(crate) touchdown_shift_bits: AtomicU64,
    /// The larger sole offset now (lowered or raised), m (f64 bits).
    pub(crate) touchdown_extension_bits: AtomicU64,
    /// Look-ahead points whose sole lowering the leg could not reach (streamed without it).
    pub(crate) touchdown_unreachable: AtomicU64,
}

impl ServoStats {
    /// The last tick's ZMP margin, m.
    pub(crate) fn margin(&self) -> f64 {
        f64::from_bits(self.margin_bits.load(Ordering::Relaxed))
    }

    /// The last tick's walker state.
    pub(crate) fn state(&self) -> WalkState {
        state_from_code(self.state.load(Ordering::Relaxed))
    }

    /// The last fault message.
    pub(crate) fn fault(&self) -> String {
        self.fault
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }

    /// The servo thread's panic, if it panicked.
    pub(crate) fn panicked(&self) -> Option<String> {
        self.panic
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }

    /// Note a fault from the servo thread (dropped if a reader holds the lock this instant: the
    /// counters still tell).
    fn note(&self, what: String) {
        if let Ok(mut f) = self.fault.try_lock() {
            *f = what;
        }
    }
}

/// A compact code for a walker state.
pub(crate) fn state_code(s: WalkState) -> u8 {
    match s {
        WalkState::Standing => 0,
        WalkState::Walking => 1,
        WalkState::Stopping => 2,
    }
}

fn state_from_code(c: u8) -> WalkState {
    match c {
        1 => WalkState::Walking,
        2 => WalkState::Stopping,
        _ => WalkState::Standing,
    }
}

/// Faults the tests make happen on the servo thread, from the environment variable
/// `RE_GAIT_FAULT_INJECTION` (`panic@S`, `ik@S`, `jump@S`, `stall@S`, `freeze@S`,
/// comma-separated; S: seconds after the walk began). Read only by debug builds (the test
/// profile's); a release build has no hook.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Injection {
    /// Panic on the servo thread.
    pub(crate) panic_at: Option<f64>,
    /// Make every sample from then on fail, as an IK failure does.
    pub(crate) ik_at: Option<f64>,
    /// Move the setpoints of the joint with the widest range by 0.5 rad (towards its farther
    /// limit from the stand) from then on.
    pub(crate) jump_at: Option<f64>,
    /// Overload: every tick from then on takes 1.5 periods longer.
    pub(crate) stall_at: Option<f64>,
    /// One tick at that time takes 2 s.
    pub(crate) freeze_at: Option<f64>,
}

impl Injection {
    /// Parse `panic@S,ik@S,jump@S` (any subset).
    pub(crate) fn parse(s: &str) -> Result<Injection, String> {
        let mut out = Injection::default();
        for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let (what, at) = part
                .split_once('@')
                .ok_or_else(|| format!("fault '{part}': write what@seconds"))?;
            let at: f64 = at
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite() && *v >= 0.0)
                .ok_or_else(|| format!("fault '{part}': seconds must be a number >= 0"))?;
            match what {
                "panic" => out.panic_at = Some(at),
                "ik" => out.ik_at = Some(at),
                "jump" => out.jump_at = Some(at),
                "stall" => out.stall_at = Some(at),
                "freeze" => out.freeze_at = Some(at),
                _ => {
                    return Err(format!(
                        "fault '{part}': one of panic, ik, jump, stall, freeze"
                    ));
                }
            }
        }
        Ok(out)
    }

    /// The faults asked for in the environment (none in a release build).
    pub(crate) fn from_env() -> Result<Injection, String> {
        if !cfg!(debug_assertions) {
            return Ok(Injection::default());
        }
        match std::env::var("RE_GAIT_FAULT_INJECTION") {
            Ok(s) => Injection::parse(&s).map_err(|e| format!("RE_GAIT_FAULT_INJECTION: {e}")),
            Err(_) => Ok(Injection::default()),
        }
    }
}

/// Everything the loop needs, built on the node's thread and moved onto the servo thread.
pub(crate) struct Servo {
    /// What is streamed.
    pub(crate) walker: Walker,
    /// Tick rate, Hz.
    pub(crate) rate_hz: f64,
    /// Tick on the `/clock` readings sent as [`ServoCommand::Clock`], not the monotonic clock.
    pub(crate) use_sim_time: bool,
    /// SCHED_FIFO priority to ask for (0: normal scheduling).
    pub(crate) priority: u32,
    /// Points per trajectory message.
    pub(crate) lookahead_points: usize,
    /// Joint names in URDF order.
    pub(crate) joint_names: Vec<String>,
    /// Joint limits in URDF order.
    pub(crate) limits: Vec<JointLimits>,
    /// `/joint_trajectory`.
    pub(crate) trajectory: Publisher<Shared<JointTrajectory>>,
    /// `/zmp`.
    pub(crate) zmp: Publisher<Shared<ZmpState>>,
    /// Shared counters.
    pub(crate) stats: Arc<ServoStats>,
    /// Requests; the loop ends when every sender is gone.
    pub(crate) commands: Receiver<ServoCommand>,
    /// The recorder's line, when recording: each tick's two messages are serialised into its
    /// preallocated buffers and handed over without waiting (a full pool drops and counts).
    pub(crate) record: Option<crate::bag::Tap>,
    /// Faults to make happen (tests only).
    pub(crate) inject: Injection,
    /// Falls: the IMU's slot, the thresholds and the safe pose.
    pub(crate) fall: super::fall::FallWatch,
    /// The feet's contact wrenches, for the stabiliser's ankle compliance.
    pub(crate) feet: super::feet::FeetWatch,
    /// The stabiliser (`None`: `node.stabiliser.enabled` false, open loop always).
    pub(crate) stabiliser: Option<crate::gait::stabilise::Stabiliser>,
    /// The touchdown timing (`None`: `node.touchdown.enabled` false or no foot topics).
    pub(crate) touchdown: Option<crate::gait::touchdown::Touchdown>,
    /// Called on the servo thread when a fall is detected (wakes the node's thread, which
    /// reports it at once).
    pub(crate) on_fall: Box<dyn Fn() + Send>,
    /// Called once when the thread ends: with the panic's message if it panicked.
    pub(crate) on_exit: Box<dyn FnOnce(Option<String>) + Send>,
}

impl Servo {
    /// Start the loop on a thread of its own. Also says whether the thread got the real-time
    /// priority it asked for (`Err` with the reason when not).
    pub(crate) fn spawn(self) -> std::io::Result<(JoinHandle<()>, Result<(), String>)> {
        let (tx, rx) = std::sync::mpsc::sync_channel(1);
        let handle = std::thread::Builder::new()
            .name("re_gait servo".into())
            .spawn(move || {
                let _ = tx.send(set_realtime(self.priority));
                let stats = Arc::clone(&self.stats);
                let mut servo = self;
                let on_exit = std::mem::replace(&mut servo.on_exit, Box::new(|_| {}));
                let outcome = catch_unwind(AssertUnwindSafe(move || Loop::new(servo).run()));
                let panic = outcome.err().map(|p| panic_message(p.as_ref()));
                if let Some(m) = &panic {
                    *stats.panic.lock().unwrap_or_else(PoisonError::into_inner) = Some(m.clone());
                }
                on_exit(panic);
            })?;
        let rt = rx
            .recv()
            .unwrap_or_else(|_| Err("the servo thread ended at once".into()));
        Ok((handle, rt))
    }
}

/// The message a panic was raised with.
pub(crate) fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown cause".into())
}

/// Ask for SCHED_FIFO at `priority` for the calling thread (0: leave it as it is).
fn set_realtime(priority: u32) -> Result<(), String> {
    if priority == 0 {
        return Ok(());
    }
    let param = libc::sched_param {
        sched_priority: priority as libc::c_int,
    };
    // SAFETY: pthread_self() is the calling thread, and `param` outlives the call.
    let rc = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
    if rc == 0 {
        Ok(())
    } else {
        Err(format!(
            "SCHED_FIFO priority {priority}: {}",
            std::io::Error::from_raw_os_error(rc)
        ))
    }
}

/// Share of the period a walking tick's sampling may take: the rest is left for filling,
/// publishing, recording and the machine's wake-up latency.
pub(crate) const TICK_BUDGET_SHARE: f64 = 0.5;

/// The time a walking tick of `points` look-ahead points takes to sample on this machine, for
/// `plan`, when none of its samples are held from the tick before (the first tick after the
/// motion changed: [`TickSamples`] evaluates `points + 3` ticks then, one in a steady walk): the
/// fastest of ticks spread across a start and two steps. The fastest, because it is the work
/// itself: on a busy machine the others also hold the time spent waiting for a core, which says
/// how busy the machine was at start, not whether the configuration fits. `None` when the plan
/// cannot be walked.
pub(crate) fn walking_tick_time(
    walker: &Walker,
    plan: &Arc<GaitPlan>,
    points: usize,
    period_s: f64,
) -> Option<Duration> {
    let motion = Walk::new(plan.clone(), 0.0, shift_duration(plan)).ok()?;
    let span = shift_duration(plan) + 2.0 * plan.spec().step_period_s;
    let mut sp = Setpoint::new(walker.dof());
    let mut give = vec![0.0; walker.dof()];
    const TICKS: usize = 21;
    let took: Vec<Duration> = (0..TICKS)
        .map(|i| {
            let t = span * i as f64 / TICKS as f64;
            let began = Instant::now();
            for k in 0..TickSamples::span(points) {
                let u = t + k as f64 * period_s;
                let _ = walker.sample_walk_plain(&motion, u, &mut sp, &mut give);
            }
            began.elapsed()
        })
        .collect();
    took.into_iter().min()
}

/// The running loop and its preallocated buffers.
struct Loop {
    s: Servo,
    period_ns: u64,
    period_s: f64,
    start: Instant,
    /// ROS time (ns) at `start`: tick k is stamped `start_ns + k x period_ns`.
    start_ns: i64,
    now_sample: Setpoint,
    ahead_sample: Setpoint,
    /// Each tick's setpoint, evaluated once for the tick itself and the look-ahead points of the
    /// ticks before it.
    ticks: TickSamples,
    trajectory: Arc<JointTrajectory>,
    zmp: Arc<ZmpState>,
    guard: Guard,
    /// Loop time the current walk began (for the injected faults).
    walk_began: Option<f64>,
    /// The injected jump: which joint, by how much (rad).
    jump: (usize, f64),
    /// A point's positions before its soles are lowered (kept when the leg cannot reach).
    unlowered: Vec<f64>,
}

/// Commands taken in one tick at most (the rest wait for the next).
const COMMANDS_PER_TICK: usize = 64;

impl Loop {
    fn new(s: Servo) -> Loop {
        let period_ns = (1e9 / s.rate_hz).round() as u64;
        let period_s = period_ns as f64 * 1e-9;
        let dof = s.joint_names.len();
        // Every value starts at the walker's first setpoint (the stand), so a value that is ever
        // held (non-finite) holds the stand, never zero.
        let mut first = Setpoint::new(dof);
        if !s.walker.sample(0.0, &mut first) {
            first.positions.clone_from(&s.walker.stand().q);
        }
        let points = (0..s.lookahead_points)
            .map(|k| JointTrajectoryPoint {
                positions: first.positions.clone(),
                velocities: vec![0.0; dof],
                accelerations: vec![0.0; dof],
                effort: Vec::new(),
                time_from_start: WireDuration::from_nanos((k as u64 + 1) as i64 * period_ns as i64),
            })
            .collect();
        let trajectory = JointTrajectory {
            joint_names: s.joint_names.clone(),
            points,
            ..Default::default()
        };
        let mut zmp = ZmpState::default();
        zmp.header.frame_id = "world".into();
        let jump = s
            .limits
            .iter()
            .enumerate()
            .filter(|(_, l)| (l.upper - l.lower).is_finite())
            .max_by(|a, b| (a.1.upper - a.1.lower).total_cmp(&(b.1.upper - b.1.lower)))
            .map_or((0, 0.5), |(j, l)| {
                let q = first.positions[j];
                let room = (l.upper - q).max(q - l.lower);
                let size = 0.5_f64.min(0.5 * room);
                (
                    j,
                    if l.upper - q >= q - l.lower {
                        size
                    } else {
                        -size
                    },
                )
            });
        Loop {
            jump,
            unlowered: vec![0.0; dof],
            guard: Guard::new(&s.limits, &first.positions, 0.0),
            now_sample: first.clone(),
            ahead_sample: first,
            ticks: TickSamples::new(dof, period_s, s.lookahead_points),
            s,
            period_ns,
            period_s,
            start: Instant::now(),
            start_ns: Time::now().to_nanos(),
            trajectory: Arc::new(trajectory),
            zmp: Arc::new(zmp),
            walk_began: None,
        }
    }

    fn due(&self, k: u64) -> Instant {
        self.start + Duration::from_nanos(k.saturating_mul(self.period_ns))
    }

    fn run(mut self) {
        if self.s.use_sim_time {
            return self.run_on_clock();
        }
        // One mapping from the monotonic clock to ROS time, taken once: the stamps are exactly
        // periodic, whatever the wake-ups do.
        self.start = Instant::now();
        self.start_ns = Time::now().to_nanos();
        let mut k: u64 = 0;
        loop {
            if !self.wait_until(self.due(k)) {
                return;
            }
            // A late wake-up returns before reading: take what waits now, every tick.
            if !self.drain() {
                return;
            }
            let late = Instant::now().saturating_duration_since(self.due(k));
            let late_ns = late.as_nanos() as u64;
            self.s
                .stats
                .max_late_ns
                .fetch_max(late_ns, Ordering::Relaxed);
            if late_ns >= self.period_ns {
                // Too late for this tick's setpoint to matter: skip to the latest one due.
                let skip = late_ns / self.period_ns;
                self.s.stats.missed.fetch_add(skip, Ordering::Relaxed);
                k += skip;
            }
            let began = Instant::now();
            self.tick(k);
            let took = began.elapsed().as_nanos() as u64;
            self.s.stats.max_tick_ns.fetch_max(took, Ordering::Relaxed);
            k += 1;
        }
    }

    /// The loop with `use_sim_time`: wait for commands and `/clock` readings (never for a
    /// deadline: without a clock nothing is streamed, and commands are still served at once),
    /// and make the ticks each reading makes due ([`super::clock::Schedule`]).
    fn run_on_clock(mut self) {
        let mut schedule = Schedule::new(self.period_ns);
        while let Ok(cmd) = self.s.commands.recv() {
            let ServoCommand::Clock(ns) = cmd else {
                self.serve(cmd, schedule.now_s());
                continue;
            };
            let st = &self.s.stats;
            st.clock_ns.store(ns, Ordering::Relaxed);
            st.clocks.fetch_add(1, Ordering::Relaxed);
            let (first, last) = match schedule.on_clock(ns) {
                Due::Nothing => continue,
                Due::Ticks {
                    first,
                    last,
                    skipped,
                } => {
                    st.missed.fetch_add(skipped, Ordering::Relaxed);
                    (first, last)
                }
                Due::Restart { from_ns, .. } => {
                    st.reset_from_ns.store(from_ns, Ordering::Relaxed);
                    st.clock_resets.fetch_add(1, Ordering::Relaxed);
                    self.restart();
                    (0, 0)
                }
            };
            self.start_ns = schedule.start_ns().unwrap_or(ns);
            for k in first..=last {
                let began = Instant::now();
                self.tick(k);
                let took = began.elapsed().as_nanos() as u64;
                self.s.stats.max_tick_ns.fetch_max(took, Ordering::Relaxed);
            }
        }
    }

    /// Start the stream over at the stand, as at start: the walk and any fault are forgotten
    /// (the simulated robot was put back).
    fn restart(&mut self) {
        self.s.walker.reset();
        let mut first = Setpoint::new(self.s.walker.dof());
        if !self.s.walker.sample(0.0, &mut first) {
            first.positions.clone_from(&self.s.walker.stand().q);
        }
        self.guard = Guard::new(&self.s.limits, &first.positions, 0.0);
        self.walk_began = None;
        if let Some(st) = self.s.stabiliser.as_mut() {
            st.reset();
        }
        self.s.fall.forget();
        self.s.stats.holding.store(false, Ordering::Relaxed);
        self.s.stats.fallen.store(false, Ordering::Relaxed);
    }

    fn now_s(&self) -> f64 {
        Instant::now()
            .saturating_duration_since(self.start)
            .as_secs_f64()
    }

    /// Serve commands until `deadline`; false when the loop is to end.
    fn wait_until(&mut self, deadline: Instant) -> bool {
        loop {
            let now = Instant::now();
            if now >= deadline {
                return true;
            }
            match self.s.commands.recv_timeout(deadline - now) {
                Ok(cmd) => {
                    let t = self.now_s();
                    self.serve(cmd, t);
                }
                Err(RecvTimeoutError::Timeout) => return true,
                Err(RecvTimeoutError::Disconnected) => return false,
            }
        }
    }

    /// Serve the commands waiting now (at most [`COMMANDS_PER_TICK`]); false when the loop is
    /// to end.
    fn drain(&mut self) -> bool {
        for _ in 0..COMMANDS_PER_TICK {
            match self.s.commands.try_recv() {
                Ok(cmd) => {
                    let t = self.now_s();
                    self.serve(cmd, t);
                }
                Err(TryRecvError::Empty) => return true,
                Err(TryRecvError::Disconnected) => return false,
            }
        }
        true
    }

    fn serve(&mut self, cmd: ServoCommand, t: f64) {
        let held = self.guard.mode() != GuardMode::Pass;
        let stats = &self.s.stats;
        match cmd {
            ServoCommand::Walk { deadline, .. }
            | ServoCommand::Change { deadline, .. }
            | ServoCommand::Reset { deadline, .. }
                if Instant::now() > deadline =>
            {
                // Its asker has been told it timed out: carrying it out now would surprise them.
                stats.expired.fetch_add(1, Ordering::Relaxed);
            }
            ServoCommand::Walk { walk, reply, .. } => {
                let r = if let (true, Some(why)) = (walk, self.s.fall.refusal()) {
                    Err(why)
                } else if walk && held {
                    Err(HELD.to_string())
                } else {
                    self.s
                        .walker
                        .request_walk(walk, t)
                        .map_err(|e| e.to_string())
                };
                if !walk {
                    stats.stops.fetch_add(1, Ordering::Relaxed);
                }
                // The asker may have given up; then there is no one to tell.
                let _ = reply.try_send((r, self.s.walker.state()));
            }
            // Only the clock-driven loop takes readings.
            ServoCommand::Clock(_) => {}
            ServoCommand::Reset { reply, .. } => {
                let was = self.s.fall.fallen().is_some();
                let r = self.s.fall.reset(t);
                if was && r.is_ok() {
                    // Back to the stand from the safe pose, through the guard.
                    self.guard.start_return();
                    stats.holding.store(true, Ordering::Relaxed);
                    stats.fallen.store(false, Ordering::Relaxed);
                }
                let _ = reply.try_send(r);
            }
            ServoCommand::Change {
                change,
                stops_before,
                reply,
                ..
            } => {
                let r = if let Some(why) = self.s.fall.refusal() {
                    Err(why)
                } else if held {
                    Err(HELD.to_string())
                } else {
                    let walk = stats.stops.load(Ordering::Relaxed) == stops_before;
                    change(&mut self.s.walker, t, walk).map(|()| walk)
                };
                let _ = reply.try_send(r);
            }
        }
    }

    /// Whether the injected fault `at` (s after the walk began) is due at `t`.
    fn injected(&self, at: Option<f64>, t: f64) -> bool {
        matches!((at, self.walk_began), (Some(at), Some(began)) if t - began >= at)
    }

    /// The stamp of tick `k`: its nominal time.
    fn stamp(&self, k: u64) -> Time {
        Time::from_nanos(
            self.start_ns
                .saturating_add(k.saturating_mul(self.period_ns) as i64),
        )
    }

    /// Tick `k`, due `k` periods after the start.
    fn tick(&mut self, k: u64) {
        let t = k as f64 * self.period_s;
        if let Err(e) = self.s.walker.update(t) {
            self.s
                .stats
                .restart_failures
                .fetch_add(1, Ordering::Relaxed);
            self.s.stats.note(format!(
                "the walk could not start again after the stop: {e}"
            ));
        }
        match (self.s.walker.state(), self.walk_began) {
            (WalkState::Standing, _) => self.walk_began = None,
            (_, None) => self.walk_began = Some(t),
            _ => {}
        }
        if self.injected(self.s.inject.panic_at, t) {
            panic!("injected fault: servo thread panic");
        }
        if self.injected(self.s.inject.stall_at, t) {
            std::thread::sleep(Duration::from_secs_f64(1.5 * self.period_s));
        }
        if self.injected(self.s.inject.freeze_at, t) {
            self.s.inject.freeze_at = None;
            std::thread::sleep(Duration::from_secs(2));
        }
        if self.s.fall.tick(t, self.stamp(k).to_nanos(), &self.s.stats) {
            self.s.walker.halt();
            (self.s.on_fall)();
        }
        let ik = self.injected(self.s.inject.ik_at, t);
        let jump = self.injected(self.s.inject.jump_at, t);
        let stamp = self.stamp(k);
        let walker = &mut self.s.walker;
        let ticks = &mut self.ticks;
        let sampled = ticks.setpoint(walker, k, &mut self.now_sample) && !ik;
        let Some(traj) = Arc::get_mut(&mut self.trajectory) else {
            // Unreachable while the writer drops its handle in `publish`; never block on it.
            self.s
                .stats
                .publish_failures
                .fetch_add(1, Ordering::Relaxed);
            return;
        };
        traj.header.stamp = stamp;
        let t0 = t + self.period_s;
        let mut clamped = 0;
        let mode = self.guard.mode();
        let down = self.s.fall.fallen().is_some();
        if down {
            let Some(pose) = self.s.fall.safe_pose() else {
                // Limp: nothing is streamed; the servos hold their last setpoint.
                self.s
                    .stats
                    .state
                    .store(state_code(walker.state()), Ordering::Relaxed);
                return;
            };
            for p in traj.points.iter_mut() {
                p.positions.copy_from_slice(pose);
            }
            self.guard.fill_return(&mut traj.points, t0, self.period_s);
        } else if mode == GuardMode::Pass {
            let mut trouble = (!sampled).then(|| format!("no setpoint at {t:.3} s"));
            self.s.feet.observe(t);
            if let Some(td) = self.s.touchdown.as_mut() {
                // Standing (no landing foot), the soles' offsets are taken back at their rate:
                // a drop at once would jump the stream.
                let force = td.settings().contact_force_n;
                let input = TouchdownInput {
                    landing: self.now_sample.landing.filter(|_| sampled),
                    contact: Side::BOTH.map(|s| self.s.feet.load(s, t).map(|f| f >= force)),
                    max_clock_rate: clock_room(&self.now_sample.velocities, &self.s.limits),
                };
                let rate = td.step(&input, self.period_s);
                walker.retime((rate - 1.0) * self.period_s);
            }
            if let Some(st) = self.s.stabiliser.as_mut() {
                let standing = walker.state() == WalkState::Standing;
                let cop = (self.now_sample.phase.stance())
                    .and_then(|side| self.s.feet.cop(side, t))
                    .zip(self.now_sample.stance_zmp)
                    .map(|(measured, planned)| CopReading { measured, planned });
                let reading = self.s.fall.feedback().filter(|_| sampled).map(|r| Reading {
                    measured: Attitude::of_quaternion(r.orientation, [r.rate[0], r.rate[1]]),
                    planned: self.now_sample.base_attitude,
                    phase: self.now_sample.phase,
                    standing,
                    cop,
                });
                st.step(reading, self.period_s);
            }
            for (i, point) in (k + 1..).zip(traj.points.iter_mut()) {
                if trouble.is_some() {
                    break;
                }
                let tk = ticks.time(i);
                if !ticks.setpoint(walker, i, &mut self.ahead_sample) || ik {
                    trouble = Some(format!(
                        "no setpoint at {tk:.3} s (the walk's kinematics failed)"
                    ));
                    break;
                }
                if let Some((td, ctx)) = self.s.touchdown.as_ref().zip(walker.context()) {
                    for side in Side::BOTH {
                        let dz = td.extension()[side as usize];
                        if dz == 0.0 {
                            continue;
                        }
                        let q = &mut self.ahead_sample.positions;
                        self.unlowered.clone_from(q);
                        if lower_sole(ctx, side, dz, q).is_err() {
                            q.clone_from(&self.unlowered);
                            let n = &self.s.stats.touchdown_unreachable;
                            n.fetch_add(1, Ordering::Relaxed);
                        }
                    }
                }
                if jump {
                    self.ahead_sample.positions[self.jump.0] += self.jump.1;
                }
                if let Some(st) = self.s.stabiliser.as_mut() {
                    if i == k + 1 {
                        let dt = self.guard.first_step_s(t0, self.period_s);
                        let limits = &self.s.limits;
                        st.fit_change(&self.ahead_sample.positions, self.guard.last(), |j| {
                            limits[j].velocity * dt
                        });
                    }
                    st.apply_within(&mut self.ahead_sample.positions, &self.s.limits);
                }
                clamped += fill_point(point, &self.ahead_sample, &self.s.limits);
            }
            let trouble = trouble.or_else(|| {
                self.guard
                    .check(&traj.points, t0, self.period_s, &self.s.joint_names)
            });
            if let Some(why) = trouble {
                // Where in the walk it happened, for whoever reads the report.
                let why = format!(
                    "{why}; the walker {} at walk time {:.3} s",
                    walker.state().name(),
                    self.now_sample.gait_time
                );
                self.guard.trip(t);
                self.guard.fill_hold(&mut traj.points, t0);
                let st = &self.s.stats;
                st.guard_trips.fetch_add(1, Ordering::Relaxed);
                st.holding.store(true, Ordering::Relaxed);
                st.note(format!(
                    "stream held at its last good setpoint and the walk stopped: {why}"
                ));
                if walker.request_walk(false, t).is_err() {
                    walker.halt();
                }
            }
        } else {
            self.guard
                .may_return(t, walker.state() == WalkState::Standing);
            if self.guard.mode() == GuardMode::Return {
                for (i, point) in (k + 1..).zip(traj.points.iter_mut()) {
                    if ticks.setpoint(walker, i, &mut self.ahead_sample) {
                        clamped += fill_point(point, &self.ahead_sample, &self.s.limits);
                    }
                }
                if self.guard.fill_return(&mut traj.points, t0, self.period_s) {
                    self.s.stats.holding.store(false, Ordering::Relaxed);
                }
            } else {
                self.guard.fill_hold(&mut traj.points, t0);
            }
        }
        if down || self.guard.mode() != GuardMode::Pass {
            // The hold, the return and the safe pose stream no correction; after them the
            // corrections start again from none.
            if let Some(st) = self.s.stabiliser.as_mut() {
                st.reset();
            }
            // Nor a retiming or a sole lowering.
            if let Some(td) = self.s.touchdown.as_mut() {
                td.reset();
            }
        }
        if let Some(td) = self.s.touchdown.as_ref() {
            let st = &self.s.stats;
            let (early, late) = td.counts();
            st.touchdowns_early.store(early, Ordering::Relaxed);
            st.touchdowns_late.store(late, Ordering::Relaxed);
            st.touchdown_shift_bits
                .store(td.shifted_s().to_bits(), Ordering::Relaxed);
            let e = td.extension();
            st.touchdown_extension_bits
                .store(e[0].abs().max(e[1].abs()).to_bits(), Ordering::Relaxed);
        }
        if let Some(st) = self.s.stabiliser.as_ref() {
            // Non-negative floats order as their bits do.
            let c = st.largest().to_bits();
            self.s.stats.correction_bits.store(c, Ordering::Relaxed);
            self.s
                .stats
                .max_correction_bits
                .fetch_max(c, Ordering::Relaxed);
        }
        if let Some(z) = Arc::get_mut(&mut self.zmp) {
            fill_zmp(z, &self.now_sample, stamp);
        }
        let failures = u64::from(
            self.s
                .trajectory
                .publish(Shared(Arc::clone(&self.trajectory)))
                .is_err(),
        ) + u64::from(self.s.zmp.publish(Shared(Arc::clone(&self.zmp))).is_err());
        if let Some(tap) = self.s.record.as_mut() {
            let ns = stamp.to_nanos().max(0) as u64;
            tap.record(super::recording::TRAJECTORY, ns, &*self.trajectory);
            tap.record(super::recording::ZMP, ns, &*self.zmp);
        }
        let st = &self.s.stats;
        st.publish_failures.fetch_add(failures, Ordering::Relaxed);
        st.clamped.fetch_add(clamped, Ordering::Relaxed);
        st.margin_bits
            .store(self.now_sample.margin.to_bits(), Ordering::Relaxed);
        st.state
            .store(state_code(self.s.walker.state()), Ordering::Relaxed);
        st.ticks.fetch_add(1, Ordering::Relaxed);
    }
}

/// The answer to a walk or a gait while the guard holds the stream.
const HELD: &str = "refused: the stream holds after a fault (see /diagnostics) and returns to \
                    the stand by itself; ask again when it stands";

/// Share of the joints' velocity limits the touchdown timing may use when it runs the walk's
/// clock faster.
const CLOCK_ROOM_SHARE: f64 = 0.9;

/// The fastest the walk's clock may run with the joints at `velocities` (the planned rates) for
/// them to stay within [`CLOCK_ROOM_SHARE`] of their limits (at least 1: the plan itself is
/// within them).
fn clock_room(velocities: &[f64], limits: &[JointLimits]) -> f64 {
    let used = velocities
        .iter()
        .zip(limits)
        .map(|(v, l)| v.abs() / l.velocity)
        .fold(0.0, f64::max);
    if used > 0.0 {
        (CLOCK_ROOM_SHARE / used).max(1.0)
    } else {
        f64::INFINITY
    }
}

/// Copy a setpoint into a trajectory point, holding every value inside the URDF limits (a
/// non-finite value keeps the previous tick's). Returns how many values had to be held.
pub(crate) fn fill_point(
    point: &mut JointTrajectoryPoint,
    sp: &Setpoint,
    limits: &[JointLimits],
) -> u64 {
    let mut held = 0;
    for (j, lim) in limits.iter().enumerate() {
        held += put(
            &mut point.positions[j],
            sp.positions[j],
            lim.lower,
            lim.upper,
        );
        held += put(
            &mut point.velocities[j],
            sp.velocities[j],
            -lim.velocity,
            lim.velocity,
        );
        let a = sp.accelerations[j];
        if a.is_finite() {
            point.accelerations[j] = a;
        } else {
            held += 1;
        }
    }
    held
}

fn put(slot: &mut f64, v: f64, lo: f64, hi: f64) -> u64 {
    if !v.is_finite() {
        return 1;
    }
    if v < lo {
        *slot = lo;
        1
    } else if v > hi {
        *slot = hi;
        1
    } else {
        *slot = v;
        0
    }
}

/// Copy the balance part of a setpoint into a `/zmp` message.
pub(crate) fn fill_zmp(z: &mut ZmpState, sp: &Setpoint, stamp: Time) {
    z.header.stamp = stamp;
    [z.zmp_x, z.zmp_y] = sp.zmp;
    [z.desired_x, z.desired_y] = sp.desired_zmp;
    [z.com_x, z.com_y, z.com_z] = sp.com;
    z.margin = sp.margin;
    z.phase = sp.phase as u8;
    z.gait_time = sp.gait_time;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lim() -> Vec<JointLimits> {
        vec![
            JointLimits {
                lower: -1.0,
                upper: 1.0,
                velocity: 2.0,
                effort: 3.0,
            };
            2
        ]
    }

    #[test]
    fn a_point_stays_inside_the_limits() {
        let mut sp = Setpoint::new(2);
        sp.positions = vec![0.5, 1.5];
        sp.velocities = vec![-3.0, 1.0];
        sp.accelerations = vec![4.0, f64::NAN];
        let mut p = JointTrajectoryPoint {
            positions: vec![0.0; 2],
            velocities: vec![0.0; 2],
            accelerations: vec![7.0; 2],
            ..Default::default()
        };
        let held = fill_point(&mut p, &sp, &lim());
        assert_eq!(held, 3);
        assert_eq!(p.positions, vec![0.5, 1.0]);
        assert_eq!(p.velocities, vec![-2.0, 1.0]);
        assert_eq!(p.accelerations, vec![4.0, 7.0]);
    }

    #[test]
    fn zmp_message_carries_the_setpoint() {
        let mut sp = Setpoint::new(1);
        sp.zmp = [0.1, 0.2];
        sp.desired_zmp = [0.3, 0.4];
        sp.com = [0.5, 0.6, 0.7];
        sp.margin = 0.02;
        sp.phase = crate::gait::Phase::RightStance;
        sp.gait_time = 1.5;
        let mut z = ZmpState::default();
        fill_zmp(&mut z, &sp, Time::new(5, 6));
        assert_eq!(z.header.stamp, Time::new(5, 6));
        assert_eq!(
            (z.zmp_x, z.zmp_y, z.desired_x, z.desired_y),
            (0.1, 0.2, 0.3, 0.4)
        );
        assert_eq!((z.com_x, z.com_y, z.com_z), (0.5, 0.6, 0.7));
        assert_eq!((z.margin, z.phase, z.gait_time), (0.02, 1, 1.5));
    }

    #[test]
    fn injected_faults_parse_and_bad_ones_are_named() {
        let i = Injection::parse("panic@2.5, jump@1").expect("parse");
        assert_eq!(i.panic_at, Some(2.5));
        assert_eq!(i.jump_at, Some(1.0));
        assert_eq!(i.ik_at, None);
        assert_eq!(Injection::parse("").expect("empty"), Injection::default());
        assert!(
            Injection::parse("melt@1")
                .expect_err("kind")
                .contains("one of")
        );
        assert!(
            Injection::parse("ik@-1")
                .expect_err("time")
                .contains(">= 0")
        );
        assert!(
            Injection::parse("ik")
                .expect_err("form")
                .contains("what@seconds")
        );
    }

    #[test]
    fn state_codes_round_trip() {
        for s in [WalkState::Standing, WalkState::Walking, WalkState::Stopping] {
            assert_eq!(state_from_code(state_code(s)), s);
        }
    }
}
