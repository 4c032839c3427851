//! The servo loop: on its own thread, once per tick at absolute deadlines
//! (`start + k / servo_rate_hz`, so there is no drift), it advances the [`Walker`], samples the
//! setpoint at the tick and at each look-ahead point, and publishes `/joint_trajectory` and
//! `/zmp` with one stamp. The messages are allocated once and refilled in place; a publish never
//! waits (reliable, keep-last, volatile, `WhenFull::Fail`: a full send window drops the sample
//! and counts it). Between ticks the thread waits on its command channel, so `/walk` and gait
//! changes take effect promptly at any rate. Everything it reports goes through atomics; it never
//! takes a lock another thread can hold for long, and never logs.

use crate::gait::walker::WalkError;
use crate::gait::{Setpoint, WalkState, Walker};
use crate::model::JointLimits;
use crate::msgs::{
    Duration as WireDuration, JointTrajectory, JointTrajectoryPoint, Time, ZmpState,
};
use ros2_client::Publisher;
use serde::{Serialize, Serializer};
use std::sync::Arc;
use std::sync::atomic::{AtomicU8, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender};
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
/// loop started) it takes effect. Supplied by the optimiser for `apply`. It runs on the servo
/// thread, so it should only move prebuilt data in: whatever it replaces is freed there too,
/// unless it sends that back to another thread.
pub type WalkerChange = Box<dyn FnOnce(&mut Walker, f64) -> Result<(), String> + Send>;

/// What other threads ask of the loop. Each carries where to send the answer (a channel of
/// capacity 1 that the loop fills with `try_send`, so it never waits on the asker).
pub(crate) enum ServoCommand {
    /// `/walk`: walk (true) or stop at the next double support (false).
    Walk {
        /// The request.
        walk: bool,
        /// The outcome and the state right after it.
        reply: SyncSender<(Result<(), WalkError>, WalkState)>,
    },
    /// Apply a gait (from `/optimize_gait` with `apply`).
    Change {
        /// The change.
        change: WalkerChange,
        /// Its outcome.
        reply: SyncSender<Result<(), String>>,
    },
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

/// Everything the loop needs, built on the node's thread and moved onto the servo thread.
pub(crate) struct Servo {
    /// What is streamed.
    pub(crate) walker: Walker,
    /// Tick rate, Hz.
    pub(crate) rate_hz: f64,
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
                Loop::new(self).run()
            })?;
        let rt = rx
            .recv()
            .unwrap_or_else(|_| Err("the servo thread ended at once".into()));
        Ok((handle, rt))
    }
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

/// The running loop and its preallocated buffers.
struct Loop {
    s: Servo,
    period_ns: u64,
    period_s: f64,
    start: Instant,
    now_sample: Setpoint,
    ahead_sample: Setpoint,
    trajectory: Arc<JointTrajectory>,
    zmp: Arc<ZmpState>,
}

impl Loop {
    fn new(s: Servo) -> Loop {
        let period_ns = (1e9 / s.rate_hz).round() as u64;
        let period_s = period_ns as f64 * 1e-9;
        let dof = s.joint_names.len();
        let points = (0..s.lookahead_points)
            .map(|k| JointTrajectoryPoint {
                positions: vec![0.0; dof],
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
        Loop {
            now_sample: Setpoint::new(dof),
            ahead_sample: Setpoint::new(dof),
            s,
            period_ns,
            period_s,
            start: Instant::now(),
            trajectory: Arc::new(trajectory),
            zmp: Arc::new(zmp),
        }
    }

    fn due(&self, k: u64) -> Instant {
        self.start + Duration::from_nanos(k.saturating_mul(self.period_ns))
    }

    fn run(mut self) {
        self.start = Instant::now();
        let mut k: u64 = 0;
        loop {
            if !self.wait_until(self.due(k)) {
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
            self.tick(k as f64 * self.period_s);
            let took = began.elapsed().as_nanos() as u64;
            self.s.stats.max_tick_ns.fetch_max(took, Ordering::Relaxed);
            k += 1;
        }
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
                    let t = now.saturating_duration_since(self.start).as_secs_f64();
                    self.serve(cmd, t);
                }
                Err(RecvTimeoutError::Timeout) => return true,
                Err(RecvTimeoutError::Disconnected) => return false,
            }
        }
    }

    fn serve(&mut self, cmd: ServoCommand, t: f64) {
        match cmd {
            ServoCommand::Walk { walk, reply } => {
                let r = self.s.walker.request_walk(walk, t);
                // The asker may have given up; then there is no one to tell.
                let _ = reply.try_send((r, self.s.walker.state()));
            }
            ServoCommand::Change { change, reply } => {
                let r = change(&mut self.s.walker, t);
                let _ = reply.try_send(r);
            }
        }
    }

    fn tick(&mut self, t: f64) {
        let walker = &mut self.s.walker;
        walker.update(t);
        walker.sample(t, &mut self.now_sample);
        let stamp = Time::now();
        let Some(traj) = Arc::get_mut(&mut self.trajectory) else {
            // Unreachable while the writer drops its handle in `publish`; never block on it.
            self.s
                .stats
                .publish_failures
                .fetch_add(1, Ordering::Relaxed);
            return;
        };
        traj.header.stamp = stamp;
        let mut clamped = 0;
        for (k, point) in traj.points.iter_mut().enumerate() {
            let tk = t + (k as f64 + 1.0) * self.period_s;
            walker.sample(tk, &mut self.ahead_sample);
            clamped += fill_point(point, &self.ahead_sample, &self.s.limits);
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
            .store(state_code(walker.state()), Ordering::Relaxed);
        st.ticks.fetch_add(1, Ordering::Relaxed);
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
    fn state_codes_round_trip() {
        for s in [WalkState::Standing, WalkState::Walking, WalkState::Stopping] {
            assert_eq!(state_from_code(state_code(s)), s);
        }
    }
}
