//! The stabiliser: closes the loop on the torso's attitude. The IMU measures the base link's
//! roll and pitch; the gait planned them (the base that keeps the stance sole still). Their
//! difference, with the difference of the measured and planned roll and pitch rates, gives a
//! correction (proportional and derivative gains per axis, one pair for the ankles and one for
//! the hips) that is added to the ankle and hip roll and pitch commands of every leg on the
//! floor: both in double support and while standing, the stance leg in single support. The
//! swing leg gets none (its foot would be turned against the floor it is about to land on).
//!
//! The sign of each joint's share follows from its axis: with the sole fixed on the floor, a
//! leg joint turned by `d` about its axis `a` (in the base frame) turns the base by `-d a`, so a
//! base attitude error `e` is taken back by `d = u / a_k`, `u` the correction about the base's
//! x (roll) or y (pitch) axis and `a_k` the axis's component there, read from the URDF at the
//! stand. A joint whose axis lies mostly elsewhere (`|a_k| < 0.5`) is not used.
//!
//! Every correction is bounded (`max_correction_rad`) and rate-limited (`max_rate_rad_s`): a
//! change of target (the loop opening on a sensor fault, a foot lifting off, a noisy reading)
//! moves the commands at most that fast, so the stream never jumps. Pure: the node supplies the
//! readings and the plan, and applies the result through its last guard like every setpoint.

use super::setpoint::Phase;
use crate::model::roles::RobotRoles;
use crate::model::{JointLimits, Robot, Side};
use nalgebra::Matrix3;

/// Index of the hip pitch joint in a leg's slots ([`crate::model::roles::LEG_SLOTS`]).
const HIP_PITCH: usize = 2;
/// Index of the ankle pitch joint.
const ANKLE_PITCH: usize = 4;
/// Index of the ankle roll joint.
const ANKLE_ROLL: usize = 5;

/// Proportional and derivative gains of one axis at one place, rad of correction per rad of
/// attitude error and per rad/s of rate error.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Gains {
    /// Per rad of attitude error.
    pub p: f64,
    /// Per rad/s of rate error.
    pub d: f64,
}

/// The stabiliser's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StabiliserSettings {
    /// Pitch corrections at the ankles and the hips.
    pub pitch_ankle: Gains,
    /// Pitch at the hips.
    pub pitch_hip: Gains,
    /// Roll at the ankles.
    pub roll_ankle: Gains,
    /// Roll at the hips.
    pub roll_hip: Gains,
    /// Largest correction of one joint, rad.
    pub max_correction_rad: f64,
    /// Fastest change of a correction, rad/s.
    pub max_rate_rad_s: f64,
    /// Attitude errors within this are not corrected (the rest of a larger one is), rad: the
    /// plan and the robot always differ a little, and a walk that is going well is left alone.
    pub deadband_rad: f64,
    /// The stance ankle's compliance in roll: rad/s of sole turn per m of the measured centre
    /// of pressure beside the plan's (0: none).
    pub cop_roll_gain_rad_s_per_m: f64,
    /// In pitch: per m ahead of the plan's.
    pub cop_pitch_gain_rad_s_per_m: f64,
    /// Differences within this are not fed back (the excess of a larger one is), m.
    pub cop_deadband_m: f64,
    /// Its return to no turn: time constant, s.
    pub cop_leak_s: f64,
    /// Its largest turn, rad.
    pub cop_max_rad: f64,
}

/// The stance foot's centre of pressure, measured and planned, in its sole's frame (x forward,
/// y left, on the sole), m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CopReading {
    /// From the foot's contact wrench: (-My / Fz, Mx / Fz).
    pub measured: [f64; 2],
    /// The plan's ZMP in the planned stance sole's frame.
    pub planned: [f64; 2],
}

/// Roll and pitch of the base and their rates.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Attitude {
    /// Roll about the world's x after yaw, rad.
    pub roll: f64,
    /// Pitch, rad.
    pub pitch: f64,
    /// Roll rate (the body's x angular velocity), rad/s.
    pub roll_rate: f64,
    /// Pitch rate (the body's y angular velocity), rad/s.
    pub pitch_rate: f64,
}

impl Attitude {
    /// Roll and pitch of the rotation `r` (body to world) in the z-y-x convention, with body
    /// rates `rate` (x, y).
    pub fn of_rotation(r: &Matrix3<f64>, rate: [f64; 2]) -> Attitude {
        Attitude {
            roll: r[(2, 1)].atan2(r[(2, 2)]),
            pitch: (-r[(2, 0)]).clamp(-1.0, 1.0).asin(),
            roll_rate: rate[0],
            pitch_rate: rate[1],
        }
    }

    /// The same from a unit quaternion `[x, y, z, w]` (body to world).
    pub fn of_quaternion(q: [f64; 4], rate: [f64; 2]) -> Attitude {
        let [x, y, z, w] = q;
        let n = (x * x + y * y + z * z + w * w).sqrt();
        let (x, y, z, w) = (x / n, y / n, z / n, w / n);
        let r20 = 2.0 * (x * z - w * y);
        let r21 = 2.0 * (y * z + w * x);
        let r22 = 1.0 - 2.0 * (x * x + y * y);
        Attitude {
            roll: r21.atan2(r22),
            pitch: (-r20).clamp(-1.0, 1.0).asin(),
            roll_rate: rate[0],
            pitch_rate: rate[1],
        }
    }
}

/// Which axis a joint corrects.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Axis {
    Roll,
    Pitch,
}

/// One joint the stabiliser moves.
#[derive(Clone, Debug, PartialEq)]
struct Entry {
    joint: usize,
    side: Side,
    axis: Axis,
    hip: bool,
    /// `1 / a_k`: the joint's turn per rad of base correction.
    factor: f64,
}

/// The stabiliser's state: which joints it moves and their corrections now.
#[derive(Clone, Debug)]
pub struct Stabiliser {
    settings: StabiliserSettings,
    entries: Vec<Entry>,
    /// The correction of each entry, rad.
    offsets: Vec<f64>,
    /// The compliance's sole turn of each entry about its axis, rad (ankles only).
    turns: Vec<f64>,
    /// The gyro's roll and pitch bias, rad/s.
    gyro_bias: [f64; 2],
}

/// What one tick feeds back.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reading {
    /// The IMU's attitude.
    pub measured: Attitude,
    /// The plan's for the base at this tick.
    pub planned: Attitude,
    /// The planned support phase.
    pub phase: Phase,
    /// The robot stands still (the walker stands): the gyro's bias is learnt.
    pub standing: bool,
    /// The stance foot's centre of pressure in single support, when its wrench is read.
    pub cop: Option<CopReading>,
}

/// Time constant of the gyro bias estimate while standing, s: a standing robot's rates are
/// zero, so what the gyro reads then is its bias (an uncalibrated MPU-6050's is up to 20 deg/s,
/// which the rate gain would otherwise turn into a steady correction).
pub const GYRO_BIAS_TIME_S: f64 = 1.0;

impl Stabiliser {
    /// The stabiliser of `robot` with `roles`, its joint axes read at the stand `stand_q`. Legs
    /// without ankle or hip roll or pitch joints simply have fewer entries.
    pub fn new(
        robot: &Robot,
        roles: &RobotRoles,
        stand_q: &[f64],
        settings: StabiliserSettings,
    ) -> Stabiliser {
        let mut entries = Vec::new();
        for side in Side::BOTH {
            for (slot, axis, hip) in [
                (crate::model::roles::HIP_ROLL, Axis::Roll, true),
                (HIP_PITCH, Axis::Pitch, true),
                (ANKLE_PITCH, Axis::Pitch, false),
                (ANKLE_ROLL, Axis::Roll, false),
            ] {
                let Some(joint) = roles.leg_joint(robot, side, slot) else {
                    continue;
                };
                let Some(a) = axis_in_root(robot, joint, stand_q) else {
                    continue;
                };
                let k = match axis {
                    Axis::Roll => a[0],
                    Axis::Pitch => a[1],
                };
                if k.abs() >= 0.5 {
                    entries.push(Entry {
                        joint,
                        side,
                        axis,
                        hip,
                        factor: 1.0 / k,
                    });
                }
            }
        }
        let n = entries.len();
        Stabiliser {
            settings,
            entries,
            offsets: vec![0.0; n],
            turns: vec![0.0; n],
            gyro_bias: [0.0; 2],
        }
    }

    /// One tick of `dt` s: with `reading` move the corrections towards the feedback's;
    /// without one (the loop is open) towards none. Either way at most `max_rate_rad_s` and
    /// within `max_correction_rad`.
    pub fn step(&mut self, reading: Option<Reading>, dt: f64) {
        let s = self.settings;
        let dt = dt.max(0.0);
        let step = s.max_rate_rad_s * dt;
        // The gyro's bias, learnt while the robot stands still (its rates are then the plan's,
        // zero), kept while it walks.
        if let Some(r) = reading.filter(|r| r.standing) {
            let k = (dt / GYRO_BIAS_TIME_S).clamp(0.0, 1.0);
            let seen = [
                r.measured.roll_rate - r.planned.roll_rate,
                r.measured.pitch_rate - r.planned.pitch_rate,
            ];
            for (b, x) in self.gyro_bias.iter_mut().zip(seen) {
                if x.is_finite() {
                    *b += k * (x - *b);
                }
            }
        }
        let band = |x: f64| x.signum() * (x.abs() - s.deadband_rad).max(0.0);
        for ((e, off), turn) in self
            .entries
            .iter()
            .zip(self.offsets.iter_mut())
            .zip(self.turns.iter_mut())
        {
            // The stance ankle's compliance: where the measured centre of pressure is ahead of
            // the plan's (towards the toes, or an edge), that side of the sole carries more than
            // planned; turning the sole to lift it (toes up: a turn about -y; the left edge up: a
            // turn about +x) lets the sole follow the floor and moves the pressure back. It
            // integrates the difference and leaks back to none.
            let turn_rate = match reading.and_then(|r| r.cop.map(|c| (r.phase, c))) {
                Some((phase, c)) if !e.hip && phase.stance() == Some(e.side) => {
                    let band = |x: f64| x.signum() * (x.abs() - s.cop_deadband_m).max(0.0);
                    let d = [
                        band(c.measured[0] - c.planned[0]),
                        band(c.measured[1] - c.planned[1]),
                    ];
                    match e.axis {
                        Axis::Pitch => -s.cop_pitch_gain_rad_s_per_m * d[0],
                        Axis::Roll => s.cop_roll_gain_rad_s_per_m * d[1],
                    }
                }
                _ => 0.0,
            };
            let next = *turn + (turn_rate - *turn / s.cop_leak_s) * dt;
            *turn = if next.is_finite() {
                next.clamp(-s.cop_max_rad, s.cop_max_rad)
            } else {
                0.0
            };
            // A joint turned by `d` about its axis turns the sole by `d a_k` about the base's
            // axis k: the sole's turn is `turn * factor` of the joint.
            let compliance = *turn * e.factor;
            let target = compliance
                + match reading {
                    Some(r) if on_floor(e.side, r.phase) => {
                        let (m, p) = (r.measured, r.planned);
                        let (err, rate) = match e.axis {
                            Axis::Roll => (
                                m.roll - p.roll,
                                m.roll_rate - self.gyro_bias[0] - p.roll_rate,
                            ),
                            Axis::Pitch => (
                                m.pitch - p.pitch,
                                m.pitch_rate - self.gyro_bias[1] - p.pitch_rate,
                            ),
                        };
                        let g = match (e.axis, e.hip) {
                            (Axis::Pitch, false) => s.pitch_ankle,
                            (Axis::Pitch, true) => s.pitch_hip,
                            (Axis::Roll, false) => s.roll_ankle,
                            (Axis::Roll, true) => s.roll_hip,
                        };
                        let u = g.p * band(err) + g.d * rate;
                        u * e.factor
                    }
                    _ => 0.0,
                };
            let target = target.clamp(-s.max_correction_rad, s.max_correction_rad);
            // A non-finite target (never from trusted readings) is no target.
            let target = if target.is_finite() { target } else { 0.0 };
            *off += (target - *off).clamp(-step, step);
        }
    }

    /// The gyro's roll and pitch bias learnt so far, rad/s.
    pub fn gyro_bias(&self) -> [f64; 2] {
        self.gyro_bias
    }

    /// Add the corrections to joint commands `q` (URDF order).
    pub fn apply(&self, q: &mut [f64]) {
        for (e, off) in self.entries.iter().zip(&self.offsets) {
            q[e.joint] += off;
        }
    }

    /// Cut the corrections so that this tick's first command, the plan `plan` (URDF order) plus
    /// its correction, moves from `last` (the command let through last) by at most `room(j)`
    /// (joint `j`'s velocity limit times the time between them): the corrections' own rate then
    /// never makes the last guard trip on a plan that keeps its rate. A plan that moves by more
    /// than its room on its own keeps its correction (the guard deals with the plan). The cut
    /// correction is the stabiliser's from now on, so the rate limit counts from it.
    pub fn fit_change(&mut self, plan: &[f64], last: &[f64], room: impl Fn(usize) -> f64) {
        for (e, off) in self.entries.iter().zip(self.offsets.iter_mut()) {
            let (p, l, r) = (plan[e.joint], last[e.joint], room(e.joint));
            if (p - l).abs() <= r && off.is_finite() {
                *off = off.clamp(l - r - p, l + r - p);
            }
        }
    }

    /// [`Stabiliser::apply`], each correction cut to the joint's room to its position limits
    /// (`limits` in URDF order): a correction never takes a command past a limit the plan keeps,
    /// so it can never make the last guard hold it there; a plan already past a limit is left
    /// as it is (the guard deals with it) rather than pulled back. Where a correction is cut,
    /// the command rests at the limit, so the cut adds no speed to the plan's.
    pub fn apply_within(&self, q: &mut [f64], limits: &[JointLimits]) {
        for (e, off) in self.entries.iter().zip(&self.offsets) {
            let (v, l) = (q[e.joint], &limits[e.joint]);
            let down = (l.lower - v).min(0.0);
            let up = (l.upper - v).max(0.0);
            if off.is_finite() {
                q[e.joint] = v + off.clamp(down, up);
            }
        }
    }

    /// The largest correction now, rad.
    pub fn largest(&self) -> f64 {
        self.offsets.iter().fold(0.0, |m, o| m.max(o.abs()))
    }

    /// Whether every correction is back to zero.
    pub fn is_idle(&self) -> bool {
        self.offsets.iter().all(|o| *o == 0.0)
    }

    /// Drop every correction at once (the stream restarts at the stand); the gyro bias
    /// learnt is kept.
    pub fn reset(&mut self) {
        self.offsets.fill(0.0);
        self.turns.fill(0.0);
    }
}

/// Whether the leg of `side` is on the floor in `phase`.
fn on_floor(side: Side, phase: Phase) -> bool {
    phase.stance().is_none_or(|s| s == side)
}

/// The axis of actuated joint `joint`, in the root link's frame at joint positions `q`.
fn axis_in_root(robot: &Robot, joint: usize, q: &[f64]) -> Option<nalgebra::Vector3<f64>> {
    let link = robot.joints().get(joint)?.link;
    let axis = robot.links()[link].joint.as_ref()?.axis;
    Some(robot.pose_in_root(link, q).rot * axis)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gait::StandPose;
    use crate::model::Placement;

    const SETTINGS: StabiliserSettings = StabiliserSettings {
        pitch_ankle: Gains { p: 0.5, d: 0.05 },
        pitch_hip: Gains { p: 0.25, d: 0.0 },
        roll_ankle: Gains { p: 0.5, d: 0.05 },
        roll_hip: Gains { p: 0.25, d: 0.0 },
        max_correction_rad: 0.1,
        max_rate_rad_s: 1.0,
        deadband_rad: 0.0,
        cop_roll_gain_rad_s_per_m: 20.0,
        cop_pitch_gain_rad_s_per_m: 20.0,
        cop_deadband_m: 0.0,
        cop_leak_s: 0.5,
        cop_max_rad: 0.1,
    };

    fn reading(measured: Attitude, phase: Phase) -> Option<Reading> {
        Some(Reading {
            measured,
            planned: Attitude::default(),
            phase,
            standing: false,
            cop: None,
        })
    }

    /// The checked-in robot, its roles and its stand (the pelvis 0.03 m down, the params' default).
    fn robot() -> (Robot, RobotRoles, Vec<f64>) {
        let robot = Robot::from_urdf_str(include_str!("../../urdf/robo_erectus.urdf"))
            .expect("the checked-in URDF");
        let roles = RobotRoles::default();
        let zero = vec![0.0; robot.dof()];
        let stand = StandPose::compute(&robot, &roles, &zero, 0.03).expect("the stand");
        (robot, roles, stand.q)
    }

    /// The base's rotation in the world with the sole of `side` fixed where it is at `q0`,
    /// for joint positions `q`.
    fn base_with_sole_fixed(
        robot: &Robot,
        roles: &RobotRoles,
        side: Side,
        q: &[f64],
    ) -> Matrix3<f64> {
        let sole = roles.sole_link(robot, side).expect("sole");
        let sole_in_base: Placement = robot.pose_in_root(sole, q);
        // World = the sole's frame: the base is the sole's pose inverted.
        sole_in_base.rot.transpose()
    }

    /// The stance ankle's compliance lifts the side of the sole that carries more than planned:
    /// with the measured centre of pressure 20 mm ahead of the plan's (towards the toes, the
    /// heel, the left or the right edge), the sole's point on that side rises relative to the
    /// base (the kinematics of the corrected joints), the swing foot's ankle and the hips are not
    /// moved, the turn grows at the gain (20 rad/s/m x 0.02 m = 0.4 rad/s, less its leak) up to
    /// its bound, and leaks back with its time constant once the difference is gone.
    #[test]
    fn the_compliance_lifts_the_loaded_side_of_the_stance_sole() {
        let (robot, roles, stand) = robot();
        let no_attitude = StabiliserSettings {
            pitch_ankle: Gains::default(),
            pitch_hip: Gains::default(),
            roll_ankle: Gains::default(),
            roll_hip: Gains::default(),
            ..SETTINGS
        };
        let cop = |d: [f64; 2]| CopReading {
            measured: [0.01 + d[0], -0.005 + d[1]],
            planned: [0.01, -0.005],
        };
        for side in Side::BOTH {
            let phase = match side {
                Side::Left => Phase::LeftStance,
                Side::Right => Phase::RightStance,
            };
            let sole = roles.sole_link(&robot, side).expect("sole");
            for (d, point) in [
                ([0.02, 0.0], [0.05, 0.0]),
                ([-0.02, 0.0], [-0.05, 0.0]),
                ([0.0, 0.02], [0.0, 0.03]),
                ([0.0, -0.02], [0.0, -0.03]),
            ] {
                let mut st = Stabiliser::new(&robot, &roles, &stand, no_attitude);
                let held = Reading {
                    measured: Attitude::default(),
                    planned: Attitude::default(),
                    phase,
                    standing: false,
                    cop: Some(cop(d)),
                };
                let r = Some(held);
                // 0.1 s: the turn is 0.4 rad/s integrated with its leak, 0.04 rad at most.
                for _ in 0..10 {
                    st.step(r, 0.01);
                }
                let mut q = stand.clone();
                st.apply(&mut q);
                let p = nalgebra::Point3::new(point[0], point[1], 0.0);
                let rise = robot.pose_in_root(sole, &q).transform_point(&p).z
                    - robot.pose_in_root(sole, &stand).transform_point(&p).z;
                // A turn of about 0.037 rad lifts a point 50 (30) mm out by about 1.9 (1.1) mm.
                let arm = point[0].abs().max(point[1].abs());
                assert!(
                    rise > 0.03 * arm && rise < 0.045 * arm,
                    "{side:?} stance, CoP {d:?} off: the sole at {point:?} rose {:.2} mm",
                    rise * 1e3
                );
                for (e, off) in st.entries.iter().zip(&st.offsets) {
                    if e.hip || e.side != side {
                        assert_eq!(*off, 0.0, "{e:?} moved");
                    }
                }
                // Held: the turn saturates at the bound, 0.1 rad (the rate limit of 1 rad/s and
                // the correction bound of 0.1 rad let it through).
                for _ in 0..300 {
                    st.step(r, 0.01);
                }
                assert!((st.largest() - 0.1).abs() < 1e-9, "bound: {}", st.largest());
                // Gone (double support: no reading of a stance foot): the turn leaks back.
                let gone = Some(Reading {
                    cop: None,
                    phase: Phase::DoubleStance,
                    ..held
                });
                for _ in 0..50 {
                    st.step(gone, 0.01);
                }
                let want = 0.1 * (1.0 - 0.01 / 0.5_f64).powi(50);
                assert!(
                    (st.largest() - want).abs() < 1e-9,
                    "leak: {} against {want}",
                    st.largest()
                );
            }
        }
    }

    /// With the sole on the floor, the correction turns the base against its error: the sign of
    /// every joint's share, checked by the kinematics (the base's attitude with that leg's sole
    /// held still, before and after the correction), for both legs, both axes, ankle and hip.
    #[test]
    fn each_correction_turns_the_base_back_with_the_sole_fixed() {
        let (robot, roles, stand) = robot();
        for (axis, err) in [
            (Axis::Pitch, 0.04),
            (Axis::Pitch, -0.04),
            (Axis::Roll, 0.04),
            (Axis::Roll, -0.04),
        ] {
            for side in Side::BOTH {
                for hip in [false, true] {
                    let mut st = Stabiliser::new(&robot, &roles, &stand, SETTINGS);
                    assert_eq!(st.entries.len(), 8, "four joints a leg");
                    st.entries
                        .retain(|e| e.side == side && e.hip == hip && e.axis == axis);
                    assert_eq!(st.entries.len(), 1);
                    st.offsets = vec![0.0];
                    let measured = match axis {
                        Axis::Pitch => Attitude {
                            pitch: err,
                            ..Attitude::default()
                        },
                        Axis::Roll => Attitude {
                            roll: err,
                            ..Attitude::default()
                        },
                    };
                    let phase = match side {
                        Side::Left => Phase::LeftStance,
                        Side::Right => Phase::RightStance,
                    };
                    for _ in 0..100 {
                        st.step(reading(measured, phase), 0.01);
                    }
                    let mut q = stand.clone();
                    st.apply(&mut q);
                    let before = Attitude::of_rotation(
                        &base_with_sole_fixed(&robot, &roles, side, &stand),
                        [0.0; 2],
                    );
                    let after = Attitude::of_rotation(
                        &base_with_sole_fixed(&robot, &roles, side, &q),
                        [0.0; 2],
                    );
                    let (b, a) = match axis {
                        Axis::Pitch => (before.pitch, after.pitch),
                        Axis::Roll => (before.roll, after.roll),
                    };
                    let turn = a - b;
                    let gain = if hip {
                        SETTINGS.pitch_hip.p
                    } else {
                        SETTINGS.pitch_ankle.p
                    };
                    // The base turns by minus the correction (gain x error), first order.
                    assert!(
                        (turn + gain * err).abs() < 0.1 * gain * err.abs(),
                        "{side:?} {axis:?} hip {hip}: error {err} turned the base by {turn}"
                    );
                }
            }
        }
    }

    /// A correction is cut to what the velocity limit leaves of the plan's own move since the
    /// last command: with the plan moving 0.9 of its room, a correction stepping 0.02 rad on is
    /// cut to 0.1 of the room, one stepping back is kept whole, and a plan moving more than its
    /// room on its own keeps its correction.
    #[test]
    fn a_correction_never_adds_more_speed_than_the_velocity_limit_leaves() {
        let (robot, roles, stand) = robot();
        let stab = Stabiliser::new(&robot, &roles, &stand, SETTINGS);
        let j = stab.entries[0].joint;
        let room = 0.005;
        let last = vec![0.0; robot.dof()];
        for (plan, off, want) in [
            (0.9 * room, 0.02, 0.1 * room),
            (0.9 * room, -0.002, -0.002),
            (-0.9 * room, -0.02, -0.1 * room),
            (1.5 * room, 0.02, 0.02),
        ] {
            let mut st = stab.clone();
            st.offsets.fill(0.0);
            st.offsets[0] = off;
            let mut q = vec![0.0; robot.dof()];
            q[j] = plan;
            st.fit_change(&q, &last, |_| room);
            assert!(
                (st.offsets[0] - want).abs() < 1e-15,
                "plan {plan}, correction {off}: {} not {want}",
                st.offsets[0]
            );
        }
    }

    /// A correction is cut at the joint's position limits: with the plan 0.01 rad inside its
    /// upper limit, a +0.05 rad correction ends exactly at the limit and a -0.05 rad one is
    /// added whole; a plan already past a limit is not pulled back by the cut.
    #[test]
    fn a_correction_never_takes_a_command_past_a_limit() {
        let (robot, roles, stand) = robot();
        let stab = Stabiliser::new(&robot, &roles, &stand, SETTINGS);
        let e = stab.entries[0].clone();
        let limits: Vec<JointLimits> = robot.joints().iter().map(|j| j.limits).collect();
        let l = limits[e.joint];
        for (off, plan, want) in [
            (0.05, l.upper - 0.01, l.upper),
            (-0.05, l.upper - 0.01, l.upper - 0.06),
            (-0.05, l.lower + 0.01, l.lower),
            (0.05, l.upper + 0.02, l.upper + 0.02),
            (-0.05, l.upper + 0.02, l.upper - 0.03),
        ] {
            let mut st = stab.clone();
            st.offsets.fill(0.0);
            st.offsets[0] = off;
            let mut q = vec![0.0; robot.dof()];
            q[e.joint] = plan;
            st.apply_within(&mut q, &limits);
            assert!(
                (q[e.joint] - want).abs() < 1e-12,
                "correction {off} on plan {plan}: {} not {want}",
                q[e.joint]
            );
        }
    }

    /// Bounded, rate-limited, only on legs on the floor, and back to none when the loop opens.
    #[test]
    fn corrections_are_bounded_rate_limited_and_fade_when_the_loop_opens() {
        let (robot, roles, stand) = robot();
        let mut st = Stabiliser::new(&robot, &roles, &stand, SETTINGS);
        let tilted = Attitude {
            pitch: 1.0,
            roll: -1.0,
            ..Attitude::default()
        };
        st.step(reading(tilted, Phase::LeftStance), 0.01);
        assert!(
            (st.largest() - 0.01).abs() < 1e-15,
            "one tick at 1 rad/s: {}",
            st.largest()
        );
        for (e, o) in st.entries.iter().zip(&st.offsets) {
            assert_eq!(*o == 0.0, e.side == Side::Right, "{e:?} {o}");
        }
        for _ in 0..50 {
            st.step(reading(tilted, Phase::LeftStance), 0.01);
        }
        assert!(
            (st.largest() - 0.1).abs() < 1e-12,
            "bounded: {}",
            st.largest()
        );
        let mut prev = st.offsets.clone();
        let mut ticks = 0;
        while !st.is_idle() {
            st.step(None, 0.01);
            for (o, p) in st.offsets.iter().zip(&prev) {
                assert!((o - p).abs() <= 0.01 + 1e-15);
            }
            prev = st.offsets.clone();
            ticks += 1;
            assert!(
                ticks <= 11,
                "0.1 rad at 1 rad/s is 10 ticks (and one for rounding)"
            );
        }
        assert!(ticks >= 10, "faster than the rate limit: {ticks} ticks");
        // A NaN reading moves nothing but towards zero.
        let nan = Attitude {
            pitch: f64::NAN,
            ..Attitude::default()
        };
        st.step(reading(nan, Phase::DoubleStance), 0.01);
        assert!(st.is_idle());
    }

    /// Within the deadband nothing; beyond it the excess. A gyro bias read while standing is
    /// learnt (to 1 - 1/e in one time constant) and no longer corrected for.
    #[test]
    fn the_deadband_and_the_gyro_bias_are_left_uncorrected() {
        let (robot, roles, stand) = robot();
        let banded = StabiliserSettings {
            deadband_rad: 0.02,
            ..SETTINGS
        };
        let mut st = Stabiliser::new(&robot, &roles, &stand, banded);
        let pitch = |a: f64| Attitude {
            pitch: a,
            ..Attitude::default()
        };
        for _ in 0..50 {
            st.step(reading(pitch(0.015), Phase::DoubleStance), 0.01);
        }
        assert!(st.is_idle(), "inside the deadband: {}", st.largest());
        for _ in 0..50 {
            st.step(reading(pitch(0.05), Phase::DoubleStance), 0.01);
        }
        // The ankle's share of the 0.03 rad beyond the band.
        assert!(
            (st.largest() - 0.5 * 0.03).abs() < 1e-12,
            "{}",
            st.largest()
        );

        let mut st = Stabiliser::new(&robot, &roles, &stand, SETTINGS);
        let spinning = Attitude {
            pitch_rate: 0.3,
            ..Attitude::default()
        };
        let still = |a| {
            Some(Reading {
                measured: a,
                planned: Attitude::default(),
                phase: Phase::DoubleStance,
                standing: true,
                cop: None,
            })
        };
        for _ in 0..100 {
            st.step(still(spinning), 0.01);
        }
        let learnt = st.gyro_bias()[1];
        let want = 0.3 * (1.0 - (1.0 - 0.01_f64).powi(100));
        assert!((learnt - want).abs() < 1e-12, "{learnt} against {want}");
        for _ in 0..2000 {
            st.step(still(spinning), 0.01);
        }
        assert!((st.gyro_bias()[1] - 0.3).abs() < 1e-6);
        // Walking, the biased gyro alone moves nothing.
        for _ in 0..50 {
            st.step(reading(spinning, Phase::LeftStance), 0.01);
        }
        assert!(st.largest() < 1e-6, "{}", st.largest());
    }

    #[test]
    fn attitude_of_a_quaternion_is_that_of_its_rotation() {
        for (roll, pitch, yaw) in [(0.1, -0.2, 0.7), (-0.3, 0.05, -2.0), (0.0, 0.0, 0.0)] {
            let r = nalgebra::Rotation3::from_euler_angles(roll, pitch, yaw);
            let q = nalgebra::UnitQuaternion::from_rotation_matrix(&r);
            let a = Attitude::of_quaternion([q.i, q.j, q.k, q.w], [0.0; 2]);
            let b = Attitude::of_rotation(r.matrix(), [0.0; 2]);
            assert!(
                (a.roll - roll).abs() < 1e-12 && (a.pitch - pitch).abs() < 1e-12,
                "{a:?}"
            );
            assert!(
                (b.roll - roll).abs() < 1e-12 && (b.pitch - pitch).abs() < 1e-12,
                "{b:?}"
            );
        }
    }
}
