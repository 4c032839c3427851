//! The node's side of falls: the IMU's readings reach the servo loop through a slot the loop
//! only tries to lock ([`ImuSlot`]); each tick the loop asks the pure detector
//! ([`crate::gait::fall`]) whether the robot is falling ([`FallWatch`]). A fall stops the walk at
//! once and, with `node.fall.response: crouch`, streams the crouch, reached through the last
//! guard's rate-limited return ([`super::guard`]); with `limp` the stream stops (position servos
//! hold the last setpoint). `/walk true` and gait changes are refused until the robot stands
//! again (tilt under `node.fall.upright_rad`) and `/reset` (`std_srvs/Trigger`) is called; the
//! stream then returns to the stand through the same guard.

use super::feed::{Feed, Latest};
use super::services::{SERVO_ANSWER_TIMEOUT, wait_servo};
use super::servo::{ServoCommand, ServoStats};
use crate::app::params::FallResponse;
use crate::gait::fall::{FallCause, FallLimits, SensorFault, reading_fault, tilt_rad};
use crate::msgs::{Imu, TriggerResponse};
use ros2_client::Subscription;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::sync::mpsc::{self, Sender};
use std::time::Instant;

/// One IMU reading, as the loop uses it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ImuReading {
    /// `[x, y, z, w]`.
    pub(crate) orientation: [f64; 4],
    /// Body angular velocity, rad/s.
    pub(crate) rate: [f64; 3],
    /// The message's stamp, s.
    pub(crate) stamp_s: f64,
}

/// The latest reading and its number, written by the IMU's feed and read by the servo loop
/// without waiting.
pub(crate) type ImuSlot = Latest<ImuReading>;

/// Read the IMU's topic into `slot` on a thread of its own, counting in `stats`.
pub(crate) fn feed(
    sub: Subscription<Imu>,
    slot: Arc<ImuSlot>,
    stats: Arc<ServoStats>,
) -> std::io::Result<Feed> {
    let bad = Arc::clone(&stats);
    Feed::spawn(
        "re_gait imu",
        sub,
        move |m: Imu| {
            let q = m.orientation;
            let w = m.angular_velocity;
            slot.put(ImuReading {
                orientation: [q.x, q.y, q.z, q.w],
                rate: [w.x, w.y, w.z],
                stamp_s: m.header.stamp.to_nanos() as f64 * 1e-9,
            });
            stats.imu_readings.fetch_add(1, Ordering::Relaxed);
            true
        },
        move || {
            bad.bad_imu.fetch_add(1, Ordering::Relaxed);
        },
    )
}

/// When the IMU's readings are trusted.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ImuLimits {
    /// No reading for longer than this is a stopped IMU, s.
    pub(crate) timeout_s: f64,
    /// An orientation turning faster than this between two readings is a jump, rad/s.
    pub(crate) max_rate_rad_s: f64,
    /// Trusted readings for this long close the loop again after a fault, s.
    pub(crate) recover_s: f64,
}

/// Why the loop is open.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Open {
    /// No IMU reading yet (or no IMU).
    NoImu,
    /// The readings went wrong.
    Fault(SensorFault),
}

/// What a tick's look at the IMU found.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Seen {
    /// The robot has just fallen.
    pub(crate) fell: Option<FallCause>,
    /// The IMU has just gone wrong (the loop opened).
    pub(crate) fault: Option<SensorFault>,
    /// The loop opened or closed.
    pub(crate) changed: bool,
}

/// The servo loop's watch over the IMU and falls.
pub(crate) struct FallWatch {
    limits: FallLimits,
    imu: ImuLimits,
    response: FallResponse,
    /// The crouch, in URDF joint order.
    crouch: Vec<f64>,
    slot: Option<Arc<ImuSlot>>,
    /// The number of the last reading taken.
    seq: u64,
    /// Loop time of the last new reading, s.
    new_at: Option<f64>,
    /// The last reading a jump is judged against (orientation, stamp).
    reference: Option<([f64; 4], f64)>,
    /// The last trusted reading.
    last: Option<ImuReading>,
    /// `None`: closed loop.
    open: Option<Open>,
    /// Since when the readings have been trusted again, loop time, s.
    good_since: Option<f64>,
    fallen: Option<FallCause>,
    /// The loop opened or closed and the stats do not say so yet.
    loop_news: bool,
}

impl FallWatch {
    /// A watch with these thresholds and response, reading `slot` (`None`: no IMU, open loop,
    /// never falls).
    pub(crate) fn new(
        limits: FallLimits,
        imu: ImuLimits,
        response: FallResponse,
        crouch: Vec<f64>,
        slot: Option<Arc<ImuSlot>>,
    ) -> FallWatch {
        FallWatch {
            limits,
            imu,
            response,
            crouch,
            slot,
            seq: 0,
            new_at: None,
            reference: None,
            last: None,
            open: Some(Open::NoImu),
            good_since: None,
            fallen: None,
            loop_news: true,
        }
    }

    /// A tick at loop time `t`, stamped `stamp_ns` (ROS time; a fall records it): [`Self::check`],
    /// and what it found put into `stats` (the
    /// messages only when their lock is free this instant, else at a later tick). True when
    /// the robot has just fallen: the caller stops the walk.
    pub(crate) fn tick(&mut self, t: f64, stamp_ns: i64, stats: &ServoStats) -> bool {
        let seen = self.check(t);
        if let Some(fault) = seen.fault {
            if let Ok(mut f) = stats.sensor_fault.try_lock() {
                *f = fault.to_string();
            }
            stats.sensor_faults.fetch_add(1, Ordering::Relaxed);
        }
        self.loop_news |= seen.changed;
        if self.loop_news {
            let (closed, why) = self.loop_state();
            stats.loop_closed.store(closed, Ordering::Relaxed);
            if let Ok(mut r) = stats.loop_reason.try_lock() {
                *r = why;
                self.loop_news = false;
            }
        }
        stats
            .tilt_bits
            .store(self.tilt_rad().to_bits(), Ordering::Relaxed);
        let Some(cause) = seen.fell else {
            return false;
        };
        stats.falls.fetch_add(1, Ordering::Relaxed);
        stats.fallen.store(true, Ordering::Relaxed);
        stats.fall_stamp_ns.store(stamp_ns, Ordering::Relaxed);
        if let Ok(mut c) = stats.fall_cause.try_lock() {
            *c = cause.to_string();
        }
        true
    }

    /// Take the latest reading at loop time `t` (s): judge it, and, on closed loop, whether the
    /// robot has just fallen.
    pub(crate) fn check(&mut self, t: f64) -> Seen {
        let mut seen = self.observe(t);
        if self.open.is_none()
            && self.fallen.is_none()
            && let Some(r) = self.last
            && let Some(cause) = self.limits.falling(r.orientation, r.rate)
        {
            self.fallen = Some(cause);
            seen.fell = Some(cause);
        }
        seen
    }

    /// The loop's health after the reading waiting at `t`, if any.
    fn observe(&mut self, t: f64) -> Seen {
        let fresh = self
            .slot
            .as_ref()
            .and_then(|s| s.try_get())
            .filter(|(seq, _)| *seq != self.seq);
        let Some((seq, r)) = fresh else {
            return match self.new_at {
                Some(at) if t - at > self.imu.timeout_s => {
                    self.fault(SensorFault::Stopped { for_s: t - at })
                }
                _ => Seen::default(),
            };
        };
        self.seq = seq;
        self.new_at = Some(t);
        let fault = reading_fault(
            self.reference,
            r.orientation,
            r.rate,
            r.stamp_s,
            self.imu.max_rate_rad_s,
        );
        if fault != Some(SensorFault::NotFinite) {
            self.reference = Some((r.orientation, r.stamp_s));
        }
        if let Some(f) = fault {
            return self.fault(f);
        }
        self.last = Some(r);
        self.trusted(t)
    }

    /// A trusted reading at `t`: close the loop at the first reading, or after
    /// [`ImuLimits::recover_s`] of them following a fault.
    fn trusted(&mut self, t: f64) -> Seen {
        let close = match self.open {
            None => return Seen::default(),
            Some(Open::NoImu) => true,
            Some(Open::Fault(_)) => t - *self.good_since.get_or_insert(t) >= self.imu.recover_s,
        };
        if close {
            self.open = None;
            self.good_since = None;
        }
        Seen {
            changed: close,
            ..Seen::default()
        }
    }

    /// The readings went wrong: open the loop (a fault on an open loop is not news, a change of
    /// kind is).
    fn fault(&mut self, f: SensorFault) -> Seen {
        self.good_since = None;
        let news = !matches!(self.open, Some(Open::Fault(g)) if std::mem::discriminant(&g) == std::mem::discriminant(&f));
        self.open = Some(Open::Fault(f));
        Seen {
            fault: news.then_some(f),
            changed: news,
            ..Seen::default()
        }
    }

    /// Whether the loop is closed, and if not why, in words.
    pub(crate) fn loop_state(&self) -> (bool, String) {
        match self.open {
            None => (true, "the IMU's readings are trusted".into()),
            Some(Open::NoImu) => (false, "no IMU reading".into()),
            Some(Open::Fault(f)) => (false, f.to_string()),
        }
    }

    /// Forget a fall (the simulated robot was put back).
    pub(crate) fn forget(&mut self) {
        self.fallen = None;
    }

    /// Why the robot is down, while it is.
    pub(crate) fn fallen(&self) -> Option<FallCause> {
        self.fallen
    }

    /// The pose to stream while down: the crouch, or `None` to stream nothing (limp).
    pub(crate) fn safe_pose(&self) -> Option<&[f64]> {
        match self.response {
            FallResponse::Crouch => Some(&self.crouch),
            FallResponse::Limp => None,
        }
    }

    /// The latest reading, when the loop is closed and the robot up: what the stabiliser feeds
    /// back.
    pub(crate) fn feedback(&self) -> Option<ImuReading> {
        if self.open.is_none() && self.fallen.is_none() {
            self.last
        } else {
            None
        }
    }

    /// The latest trusted tilt, rad (NaN without one).
    pub(crate) fn tilt_rad(&self) -> f64 {
        self.last.map_or(f64::NAN, |r| tilt_rad(r.orientation))
    }

    /// `/reset` at loop time `t`: leave the fallen state if the robot stands again (by a
    /// trusted reading). The message says what follows, or why not.
    pub(crate) fn reset(&mut self, t: f64) -> Result<String, String> {
        if self.fallen.is_none() {
            return Ok("the robot has not fallen: nothing to reset".into());
        }
        self.observe(t);
        if let Some(Open::Fault(f)) = self.open {
            return Err(format!(
                "refused: the IMU is not trusted ({f}), so it cannot tell that the robot stands"
            ));
        }
        let Some(r) = self.last else {
            return Err("refused: no IMU reading to tell that the robot stands".into());
        };
        if !self.limits.upright(r.orientation) {
            return Err(format!(
                "refused: the robot is not upright (torso tilt {:.3} rad, node.fall.upright_rad \
                 = {} rad); stand it up first",
                tilt_rad(r.orientation),
                self.limits.upright_rad
            ));
        }
        self.fallen = None;
        Ok("reset: returning to the stand; /walk true is accepted once it stands".into())
    }

    /// The refusal of `/walk true` or a gait change while the robot is down.
    pub(crate) fn refusal(&self) -> Option<String> {
        self.fallen
            .map(|c| format!("refused: the robot has fallen ({c}); stand it up and call /reset"))
    }
}

/// Answer `/reset`.
pub(crate) fn reset(servo: &Sender<ServoCommand>) -> TriggerResponse {
    let (reply, answer) = mpsc::sync_channel(1);
    let deadline = Instant::now() + SERVO_ANSWER_TIMEOUT;
    let sent = servo
        .send(ServoCommand::Reset { deadline, reply })
        .map_err(|_| "the servo loop has stopped".to_string());
    let (success, message) = match sent.and_then(|()| wait_servo(&answer, deadline)) {
        Ok(Ok(m)) => (true, m),
        Ok(Err(e)) | Err(e) => (false, e),
    };
    TriggerResponse { success, message }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIMITS: FallLimits = FallLimits {
        tilt_rad: 0.5,
        rate_rad_s: 3.0,
        upright_rad: 0.15,
    };

    const IMU: ImuLimits = ImuLimits {
        timeout_s: 0.1,
        max_rate_rad_s: 20.0,
        // Between whole numbers of the 10 ms readings, so no rounding decides.
        recover_s: 0.495,
    };

    /// A pitch of `a` rad stamped `t` s.
    fn pitched(a: f64, t: f64) -> ImuReading {
        ImuReading {
            orientation: [0.0, (a / 2.0).sin(), 0.0, (a / 2.0).cos()],
            rate: [0.0; 3],
            stamp_s: t,
        }
    }

    fn watch(response: FallResponse) -> (FallWatch, Arc<ImuSlot>) {
        let slot = Arc::new(ImuSlot::default());
        let w = FallWatch::new(LIMITS, IMU, response, vec![0.1], Some(slot.clone()));
        (w, slot)
    }

    /// Tilt from `from` to `to` rad in `n` readings 10 ms apart from `t`, a tick after each;
    /// what the ticks saw, and the time after.
    fn ramp(
        w: &mut FallWatch,
        slot: &ImuSlot,
        from: f64,
        to: f64,
        n: usize,
        t: f64,
    ) -> (Vec<Seen>, f64) {
        let mut seen = Vec::new();
        let mut t = t;
        for k in 1..=n {
            t += 0.01;
            slot.put(pitched(from + (to - from) * k as f64 / n as f64, t));
            seen.push(w.check(t));
        }
        (seen, t)
    }

    #[test]
    fn a_fall_is_reported_once_refuses_walking_and_resets_only_upright() {
        let (mut w, slot) = watch(FallResponse::Crouch);
        assert_eq!(w.check(0.0), Seen::default(), "no reading: no fall");
        assert!(!w.loop_state().0);
        let (seen, t) = ramp(&mut w, &slot, 0.0, 0.2, 2, 0.0);
        assert!(seen[0].changed, "the first reading closes the loop");
        assert!(w.loop_state().0);
        assert!(w.refusal().is_none());
        assert_eq!(
            w.reset(t).expect("nothing to reset"),
            "the robot has not fallen: nothing to reset"
        );
        // Falling at 2 rad/s (within the rate threshold): reading k of the ramp tilts
        // 0.2 + 0.61 k / 30 rad, past 0.5 first at k = 15 (0.505 rad; 0.485 at k = 14).
        let (seen, t) = ramp(&mut w, &slot, 0.2, 0.81, 30, t);
        let fell: Vec<usize> = (0..30).filter(|&k| seen[k].fell.is_some()).collect();
        assert_eq!(
            fell,
            vec![14],
            "reported once, at the first reading past 0.5 rad"
        );
        assert!(matches!(seen[14].fell, Some(FallCause::Tilt { .. })));
        assert_eq!(w.safe_pose(), Some(&[0.1][..]));
        assert!(w.refusal().expect("refused").contains("call /reset"));
        // Leaning back under the fall threshold is not yet upright.
        let (_, t) = ramp(&mut w, &slot, 0.81, 0.3, 25, t);
        assert!(w.reset(t).expect_err("not upright").contains("not upright"));
        let (_, t) = ramp(&mut w, &slot, 0.3, 0.05, 13, t);
        assert!((w.tilt_rad() - 0.05).abs() < 1e-12);
        assert!(w.reset(t).expect("upright").starts_with("reset:"));
        assert!(w.fallen().is_none() && w.refusal().is_none());
    }

    #[test]
    fn without_an_imu_it_never_falls_and_limp_streams_nothing() {
        let mut w = FallWatch::new(LIMITS, IMU, FallResponse::Limp, vec![0.0], None);
        assert_eq!(w.check(0.0), Seen::default());
        assert_eq!(w.loop_state(), (false, "no IMU reading".into()));
        assert!(w.tilt_rad().is_nan());
        assert_eq!(w.safe_pose(), None);
    }

    #[test]
    fn a_jump_opens_the_loop_instead_of_a_fall_and_trusted_readings_close_it() {
        let (mut w, slot) = watch(FallResponse::Crouch);
        let (_, mut t) = ramp(&mut w, &slot, 0.0, 0.0, 3, 0.0);
        // 0.8 rad in 10 ms: beyond physics, not a fall.
        t += 0.01;
        slot.put(pitched(0.8, t));
        let seen = w.check(t);
        assert_eq!(seen.fell, None);
        assert!(
            matches!(seen.fault, Some(SensorFault::Jump { .. })),
            "{seen:?}"
        );
        let (closed, why) = w.loop_state();
        assert!(!closed && why.contains("jumped 0.800 rad"), "{why}");
        // Steady readings at the new orientation close it after recover_s (0.495 s: the
        // reading 0.50 s after the first trusted one, index 50), and only then is the tilt
        // believed (a fall).
        let (seen, _) = ramp(&mut w, &slot, 0.8, 0.8, 60, t);
        let closed_at = seen.iter().position(|s| s.changed).expect("closes again");
        assert_eq!(closed_at, 50, "after recover_s of trusted readings");
        assert!(seen[closed_at].fell.is_some());
        assert!(seen.iter().all(|s| s.fault.is_none()));
    }

    #[test]
    fn a_nan_or_a_silence_opens_the_loop_once() {
        let (mut w, slot) = watch(FallResponse::Crouch);
        let (_, t) = ramp(&mut w, &slot, 0.0, 0.0, 3, 0.0);
        let mut nan = pitched(0.0, t + 0.01);
        nan.rate[1] = f64::NAN;
        slot.put(nan);
        assert_eq!(w.check(t + 0.01).fault, Some(SensorFault::NotFinite));
        assert!(w.tilt_rad().abs() < 1e-12, "the last trusted tilt stays");
        let (_, t) = ramp(&mut w, &slot, 0.0, 0.0, 60, t + 0.01);
        assert!(w.loop_state().0, "closed again");
        // Silence: within the timeout nothing, past it one fault, then nothing new.
        assert_eq!(w.check(t + 0.05), Seen::default());
        let seen = w.check(t + 0.11);
        assert!(
            matches!(seen.fault, Some(SensorFault::Stopped { .. })),
            "{seen:?}"
        );
        assert_eq!(w.check(t + 0.2).fault, None);
        assert!(w.loop_state().1.contains("the IMU stopped"));
        // While the IMU is not trusted a reset is refused.
        w.fallen = Some(FallCause::Tilt {
            tilt_rad: 1.0,
            limit_rad: 0.5,
        });
        assert!(
            w.reset(t + 0.3)
                .expect_err("untrusted")
                .contains("not trusted")
        );
    }
}
