//! The node's side of falls: the IMU's readings reach the servo loop through a slot the loop
//! only tries to lock ([`ImuSlot`]); each tick the loop asks the pure detector
//! ([`crate::gait::fall`]) whether the robot is falling ([`FallWatch`]). A fall stops the walk at
//! once and, with `node.fall.response: crouch`, streams the crouch, reached through the last
//! guard's rate-limited return ([`super::guard`]); with `limp` the stream stops (position servos
//! hold the last setpoint). `/walk true` and gait changes are refused until the robot stands
//! again (tilt under `node.fall.upright_rad`) and `/reset` (`std_srvs/Trigger`) is called; the
//! stream then returns to the stand through the same guard.

use super::feed::Feed;
use super::services::{SERVO_ANSWER_TIMEOUT, wait_servo};
use super::servo::{ServoCommand, ServoStats};
use crate::app::params::FallResponse;
use crate::gait::fall::{FallCause, FallLimits, tilt_rad};
use crate::msgs::{Imu, TriggerResponse};
use ros2_client::Subscription;
use std::sync::atomic::Ordering;
use std::sync::mpsc::{self, Sender};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Instant;

/// One IMU reading, as the loop uses it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ImuReading {
    /// `[x, y, z, w]`.
    pub(crate) orientation: [f64; 4],
    /// Body angular velocity, rad/s.
    pub(crate) rate: [f64; 3],
}

/// The latest reading, written by the IMU's feed and read by the servo loop without waiting.
#[derive(Debug, Default)]
pub(crate) struct ImuSlot {
    latest: Mutex<Option<ImuReading>>,
}

impl ImuSlot {
    fn put(&self, r: ImuReading) {
        *self.latest.lock().unwrap_or_else(PoisonError::into_inner) = Some(r);
    }

    /// The latest reading, unless the feed holds the lock this instant.
    fn try_get(&self) -> Option<ImuReading> {
        self.latest.try_lock().ok().and_then(|g| *g)
    }
}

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
            });
            stats.imu_readings.fetch_add(1, Ordering::Relaxed);
            true
        },
        move || {
            bad.bad_imu.fetch_add(1, Ordering::Relaxed);
        },
    )
}

/// The servo loop's watch over falls.
pub(crate) struct FallWatch {
    limits: FallLimits,
    response: FallResponse,
    /// The crouch, in URDF joint order.
    crouch: Vec<f64>,
    slot: Option<Arc<ImuSlot>>,
    last: Option<ImuReading>,
    fallen: Option<FallCause>,
}

impl FallWatch {
    /// A watch with these thresholds and response, reading `slot` (`None`: no IMU, never
    /// falls).
    pub(crate) fn new(
        limits: FallLimits,
        response: FallResponse,
        crouch: Vec<f64>,
        slot: Option<Arc<ImuSlot>>,
    ) -> FallWatch {
        FallWatch {
            limits,
            response,
            crouch,
            slot,
            last: None,
            fallen: None,
        }
    }

    /// Take the latest reading; the cause when the robot has just fallen.
    pub(crate) fn check(&mut self) -> Option<FallCause> {
        self.refresh();
        if self.fallen.is_some() {
            return None;
        }
        let r = self.last?;
        let cause = self.limits.falling(r.orientation, r.rate)?;
        self.fallen = Some(cause);
        Some(cause)
    }

    /// Take the latest reading, if the feed is not writing it this instant.
    fn refresh(&mut self) {
        if let Some(r) = self.slot.as_ref().and_then(|s| s.try_get()) {
            self.last = Some(r);
        }
    }

    /// Why the robot is down, while it is.
    pub(crate) fn fallen(&self) -> Option<FallCause> {
        self.fallen
    }

    /// Forget a fall (the simulated robot was put back).
    pub(crate) fn forget(&mut self) {
        self.fallen = None;
    }

    /// The pose to stream while down: the crouch, or `None` to stream nothing (limp).
    pub(crate) fn safe_pose(&self) -> Option<&[f64]> {
        match self.response {
            FallResponse::Crouch => Some(&self.crouch),
            FallResponse::Limp => None,
        }
    }

    /// The latest tilt, rad (NaN without a reading).
    pub(crate) fn tilt_rad(&self) -> f64 {
        self.last.map_or(f64::NAN, |r| tilt_rad(r.orientation))
    }

    /// `/reset`: leave the fallen state if the robot stands again. The message says what
    /// follows, or why not.
    pub(crate) fn reset(&mut self) -> Result<String, String> {
        if self.fallen.is_none() {
            return Ok("the robot has not fallen: nothing to reset".into());
        }
        self.refresh();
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

    /// A pitch of `a` rad.
    fn pitched(a: f64) -> ImuReading {
        ImuReading {
            orientation: [0.0, (a / 2.0).sin(), 0.0, (a / 2.0).cos()],
            rate: [0.0; 3],
        }
    }

    impl ImuSlot {
        fn put_for_test(&self, r: ImuReading) {
            self.put(r);
        }
    }

    #[test]
    fn a_fall_is_reported_once_refuses_walking_and_resets_only_upright() {
        let slot = Arc::new(ImuSlot::default());
        let mut w = FallWatch::new(LIMITS, FallResponse::Crouch, vec![0.1], Some(slot.clone()));
        assert_eq!(w.check(), None, "no reading: no fall");
        slot.put_for_test(pitched(0.2));
        assert_eq!(w.check(), None);
        assert!(w.refusal().is_none());
        assert_eq!(
            w.reset().expect("nothing to reset"),
            "the robot has not fallen: nothing to reset"
        );
        slot.put_for_test(pitched(0.7));
        assert!(matches!(w.check(), Some(FallCause::Tilt { .. })));
        assert_eq!(w.check(), None, "reported once");
        assert!(w.fallen().is_some());
        assert_eq!(w.safe_pose(), Some(&[0.1][..]));
        assert!(w.refusal().expect("refused").contains("call /reset"));
        // Leaning back under the fall threshold is not yet upright.
        slot.put_for_test(pitched(0.3));
        w.check();
        assert!(w.reset().expect_err("not upright").contains("not upright"));
        slot.put_for_test(pitched(0.05));
        w.check();
        assert!((w.tilt_rad() - 0.05).abs() < 1e-12);
        assert!(w.reset().expect("upright").starts_with("reset:"));
        assert!(w.fallen().is_none() && w.refusal().is_none());
    }

    #[test]
    fn without_an_imu_it_never_falls_and_limp_streams_nothing() {
        let mut w = FallWatch::new(LIMITS, FallResponse::Limp, vec![0.0], None);
        assert_eq!(w.check(), None);
        assert!(w.tilt_rad().is_nan());
        assert_eq!(w.safe_pose(), None);
    }
}
