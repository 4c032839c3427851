//! Falls, from the torso IMU: the torso's tilt (the angle between its z axis and the world's
//! vertical, from the IMU's orientation quaternion) and its tilting rate (the roll and pitch
//! rates, the body-frame angular velocity without its yaw part) against two thresholds. Past
//! either the robot is taken to be falling; it counts as standing again once its tilt is back
//! under a smaller one. Pure: the node supplies the readings.
//!
//! The thresholds follow the kid-size practice (Bit-Bots' walk declares a fall past 45 degrees
//! of roll or pitch): a walk tilts the torso a few degrees, so the defaults leave a wide margin
//! below the tilt at which a 0.6 m robot can no longer catch itself.

/// The thresholds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FallLimits {
    /// Tilt past which the robot is falling, rad.
    pub tilt_rad: f64,
    /// Tilting rate (roll and pitch) past which it is falling, rad/s.
    pub rate_rad_s: f64,
    /// Tilt under which it stands again, rad.
    pub upright_rad: f64,
}

/// Why a reading says the robot is falling.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FallCause {
    /// The tilt passed its threshold.
    Tilt {
        /// The tilt, rad.
        tilt_rad: f64,
        /// The threshold, rad.
        limit_rad: f64,
    },
    /// The tilting rate passed its threshold.
    Rate {
        /// The rate, rad/s.
        rate_rad_s: f64,
        /// The threshold, rad/s.
        limit_rad_s: f64,
    },
}

impl std::fmt::Display for FallCause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FallCause::Tilt {
                tilt_rad,
                limit_rad,
            } => write!(
                f,
                "torso tilt {tilt_rad:.3} rad past node.fall.tilt_rad = {limit_rad} rad"
            ),
            FallCause::Rate {
                rate_rad_s,
                limit_rad_s,
            } => write!(
                f,
                "torso tilting at {rate_rad_s:.3} rad/s, past node.fall.rate_rad_s = \
                 {limit_rad_s} rad/s"
            ),
        }
    }
}

/// The tilt of a body whose orientation is the quaternion `[x, y, z, w]` (any non-zero norm),
/// rad in [0, pi]: the angle between its z axis and the world's. NaN for a zero or non-finite
/// quaternion.
pub fn tilt_rad([x, y, z, w]: [f64; 4]) -> f64 {
    let n2 = x * x + y * y + z * z + w * w;
    if n2 <= 0.0 || !n2.is_finite() {
        return f64::NAN;
    }
    // The body's z axis in the world: the third column of the rotation matrix.
    let zx = 2.0 * (x * z + w * y) / n2;
    let zy = 2.0 * (y * z - w * x) / n2;
    let zz = 1.0 - 2.0 * (x * x + y * y) / n2;
    zx.hypot(zy).atan2(zz)
}

/// The tilting rate of a body-frame angular velocity `[wx, wy, wz]`, rad/s: the size of its roll
/// and pitch part (a turn about the torso's own vertical is no fall).
pub fn tilting_rate_rad_s([wx, wy, _]: [f64; 3]) -> f64 {
    wx.hypot(wy)
}

impl FallLimits {
    /// Why the reading (orientation `[x, y, z, w]`, body angular velocity) says the robot is
    /// falling, if it does. A reading with non-finite values says nothing (it is a sensor fault,
    /// not a fall).
    pub fn falling(&self, orientation: [f64; 4], rate: [f64; 3]) -> Option<FallCause> {
        let tilt = tilt_rad(orientation);
        let r = tilting_rate_rad_s(rate);
        if tilt.is_finite() && tilt > self.tilt_rad {
            return Some(FallCause::Tilt {
                tilt_rad: tilt,
                limit_rad: self.tilt_rad,
            });
        }
        if r.is_finite() && r > self.rate_rad_s {
            return Some(FallCause::Rate {
                rate_rad_s: r,
                limit_rad_s: self.rate_rad_s,
            });
        }
        None
    }

    /// Whether the orientation says the robot stands again (tilt under [`Self::upright_rad`]).
    pub fn upright(&self, orientation: [f64; 4]) -> bool {
        tilt_rad(orientation) < self.upright_rad
    }
}

/// Why the IMU's readings are not to be trusted (the node then runs open loop).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SensorFault {
    /// No reading for longer than the timeout.
    Stopped {
        /// Since the last reading, s.
        for_s: f64,
    },
    /// A reading with NaN or an infinity in its orientation or angular velocity.
    NotFinite,
    /// The orientation turned faster than a body can between two readings.
    Jump {
        /// The turn, rad.
        angle_rad: f64,
        /// Between the readings' stamps, s.
        dt_s: f64,
        /// The bound, rad/s.
        limit_rad_s: f64,
    },
}

impl std::fmt::Display for SensorFault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SensorFault::Stopped { for_s } => {
                write!(f, "the IMU stopped: no reading for {for_s:.3} s")
            }
            SensorFault::NotFinite => write!(f, "the IMU reported NaN or infinity"),
            SensorFault::Jump {
                angle_rad,
                dt_s,
                limit_rad_s,
            } => write!(
                f,
                "the IMU's orientation jumped {angle_rad:.3} rad in {:.1} ms, past \
                 node.imu_max_rate_rad_s = {limit_rad_s} rad/s",
                dt_s * 1e3
            ),
        }
    }
}

/// The angle of the rotation from orientation `a` to `b` (quaternions `[x, y, z, w]` of any
/// non-zero norm), rad in [0, pi].
pub fn rotation_between(a: [f64; 4], b: [f64; 4]) -> f64 {
    let n = |q: [f64; 4]| q.iter().map(|v| v * v).sum::<f64>().sqrt();
    let dot: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
    // q and -q are one rotation.
    let c = (dot.abs() / (n(a) * n(b))).min(1.0);
    2.0 * c.acos()
}

/// The shortest time between two readings a jump is judged over, s: readings with equal or
/// backward stamps are taken this far apart.
pub const MIN_READING_DT_S: f64 = 1e-3;

/// Whether the reading (`orientation`, `rate`, stamped `t_s`) is to be trusted after the
/// accepted reading `prev` (orientation, stamp): finite, and turned from `prev` no faster than
/// `max_rate_rad_s`.
pub fn reading_fault(
    prev: Option<([f64; 4], f64)>,
    orientation: [f64; 4],
    rate: [f64; 3],
    t_s: f64,
    max_rate_rad_s: f64,
) -> Option<SensorFault> {
    let finite = orientation.iter().chain(&rate).all(|v| v.is_finite());
    if !finite || orientation.iter().all(|v| *v == 0.0) {
        return Some(SensorFault::NotFinite);
    }
    let (q0, t0) = prev?;
    let dt = (t_s - t0).max(MIN_READING_DT_S);
    let angle = rotation_between(q0, orientation);
    (angle > max_rate_rad_s * dt).then_some(SensorFault::Jump {
        angle_rad: angle,
        dt_s: dt,
        limit_rad_s: max_rate_rad_s,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A rotation by `angle` about the unit axis `[ax, ay, az]`, as `[x, y, z, w]`.
    fn about(axis: [f64; 3], angle: f64) -> [f64; 4] {
        let s = (angle / 2.0).sin();
        [axis[0] * s, axis[1] * s, axis[2] * s, (angle / 2.0).cos()]
    }

    const LIMITS: FallLimits = FallLimits {
        tilt_rad: 0.5,
        rate_rad_s: 3.0,
        upright_rad: 0.15,
    };

    #[test]
    fn the_tilt_of_a_rotation_about_a_horizontal_axis_is_its_angle() {
        for angle in [0.0, 0.1, 0.5, 1.2, 3.0] {
            for axis in [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.6, 0.8, 0.0]] {
                let t = tilt_rad(about(axis, angle));
                assert!((t - angle).abs() < 1e-12, "{axis:?} {angle}: {t}");
            }
        }
    }

    #[test]
    fn yaw_does_not_tilt_and_the_norm_does_not_matter() {
        assert!(tilt_rad(about([0.0, 0.0, 1.0], 2.0)).abs() < 1e-12);
        // Yaw then pitch 0.3: still 0.3 of tilt.
        let [x, y, z, w] = about([0.0, 1.0, 0.0], 0.3);
        let [a, b, c, d] = about([0.0, 0.0, 1.0], 1.0);
        // Hamilton product (yaw first in the world, then the pitch in the body).
        let q = [
            d * x + a * w + b * z - c * y,
            d * y - a * z + b * w + c * x,
            d * z + a * y - b * x + c * w,
            d * w - a * x - b * y - c * z,
        ];
        assert!((tilt_rad(q) - 0.3).abs() < 1e-12);
        let scaled = q.map(|v| 3.0 * v);
        assert!((tilt_rad(scaled) - 0.3).abs() < 1e-12);
        assert!(tilt_rad([0.0; 4]).is_nan());
        assert!(tilt_rad([f64::NAN, 0.0, 0.0, 1.0]).is_nan());
    }

    #[test]
    fn past_a_threshold_it_falls_and_says_which() {
        let still = [0.0; 3];
        assert_eq!(LIMITS.falling(about([1.0, 0.0, 0.0], 0.4), still), None);
        match LIMITS.falling(about([1.0, 0.0, 0.0], 0.6), still) {
            Some(FallCause::Tilt { tilt_rad, .. }) => assert!((tilt_rad - 0.6).abs() < 1e-12),
            other => panic!("{other:?}"),
        }
        let up = about([0.0, 0.0, 1.0], 0.0);
        // 3 rad/s of pitch and 0.5 of roll: sqrt(9.25) > 3; yaw alone never.
        match LIMITS.falling(up, [0.5, 3.0, 0.0]) {
            Some(FallCause::Rate { rate_rad_s, .. }) => {
                assert!((rate_rad_s - 9.25f64.sqrt()).abs() < 1e-12)
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(LIMITS.falling(up, [0.0, 0.0, 50.0]), None);
        assert_eq!(LIMITS.falling([f64::NAN; 4], [f64::NAN; 3]), None);
        let why = LIMITS
            .falling(about([0.0, 1.0, 0.0], 1.0), still)
            .expect("falls")
            .to_string();
        assert!(why.contains("node.fall.tilt_rad = 0.5"), "{why}");
    }

    #[test]
    fn upright_again_only_under_the_smaller_threshold() {
        assert!(LIMITS.upright(about([0.0, 1.0, 0.0], 0.1)));
        assert!(!LIMITS.upright(about([0.0, 1.0, 0.0], 0.3)));
        assert!(!LIMITS.upright([0.0; 4]));
    }

    #[test]
    fn the_rotation_between_two_orientations_is_the_relative_angle() {
        let a = about([0.0, 1.0, 0.0], 0.2);
        let b = about([0.0, 1.0, 0.0], 0.5);
        assert!((rotation_between(a, b) - 0.3).abs() < 1e-12);
        // The sign and the norm of a quaternion do not matter.
        let minus_b = b.map(|v| -2.0 * v);
        assert!((rotation_between(a, minus_b) - 0.3).abs() < 1e-12);
        assert!(rotation_between(a, a).abs() < 1e-6);
    }

    #[test]
    fn a_reading_is_faulty_when_not_finite_or_turning_beyond_the_bound() {
        let up = about([1.0, 0.0, 0.0], 0.0);
        assert_eq!(reading_fault(None, up, [0.0; 3], 0.0, 20.0), None);
        assert_eq!(
            reading_fault(None, [f64::NAN, 0.0, 0.0, 1.0], [0.0; 3], 0.0, 20.0),
            Some(SensorFault::NotFinite)
        );
        assert_eq!(
            reading_fault(None, up, [0.0, f64::INFINITY, 0.0], 0.0, 20.0),
            Some(SensorFault::NotFinite)
        );
        assert_eq!(
            reading_fault(None, [0.0; 4], [0.0; 3], 0.0, 20.0),
            Some(SensorFault::NotFinite)
        );
        // 0.15 rad in 10 ms is 15 rad/s: within 20; 0.8 rad is 80 rad/s: a jump.
        let prev = Some((up, 1.0));
        let q = about([0.0, 1.0, 0.0], 0.15);
        assert_eq!(reading_fault(prev, q, [0.0; 3], 1.01, 20.0), None);
        let q = about([0.0, 1.0, 0.0], 0.8);
        match reading_fault(prev, q, [0.0; 3], 1.01, 20.0) {
            Some(SensorFault::Jump {
                angle_rad, dt_s, ..
            }) => {
                assert!((angle_rad - 0.8).abs() < 1e-12);
                assert!((dt_s - 0.01).abs() < 1e-9);
            }
            other => panic!("{other:?}"),
        }
        // A repeated stamp is judged over MIN_READING_DT_S.
        let q = about([0.0, 1.0, 0.0], 0.01);
        assert_eq!(reading_fault(prev, q, [0.0; 3], 1.0, 20.0), None);
        let q = about([0.0, 1.0, 0.0], 0.03);
        assert!(reading_fault(prev, q, [0.0; 3], 1.0, 20.0).is_some());
        let why = SensorFault::Stopped { for_s: 0.25 }.to_string();
        assert_eq!(why, "the IMU stopped: no reading for 0.250 s");
    }
}
