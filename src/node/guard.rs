//! The last guard before the wire: the servo loop's check of every message it is about to
//! publish, after the limit clamp ([`super::servo::fill_point`]).
//!
//! Every joint's commanded position may change by at most its URDF velocity limit times the time
//! between two points: from the point published last tick to this tick's first point, and from
//! each point of a message to the next. A message that breaks the rule, or a tick the walker has
//! no setpoint for (its kinematics failed), trips the guard: the loop streams the last good
//! position, still, stops the walker, and reports ERROR. Once the walker stands and
//! [`HOLD_S`] have passed, the guard brings the stream back to the walker's stand, all joints
//! together along the straight line in joint space, the tightest at [`RETURN_SHARE`] of its
//! velocity limit, and then lets the walker's setpoints through again.
//! A continuous joint (no position limits) is held to the same rate rule.

use crate::model::JointLimits;
use crate::msgs::JointTrajectoryPoint;

/// How long the guard holds the last good position before it returns to the stand, s.
pub(crate) const HOLD_S: f64 = 0.5;

/// Share of each joint's velocity limit the return to the stand moves at.
pub(crate) const RETURN_SHARE: f64 = 0.25;

/// Slack on the rate rule for rounding (relative, and absolute in rad).
const REL_SLACK: f64 = 1e-9;
const ABS_SLACK_RAD: f64 = 1e-12;

/// What the guard is doing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Mode {
    /// Letting the walker's setpoints through.
    Pass,
    /// Streaming the last good position, still, since the time given (s).
    Hold {
        /// When the guard tripped.
        since: f64,
    },
    /// Moving from the held position to the walker's setpoints at [`RETURN_SHARE`] of the
    /// velocity limits.
    Return,
}

/// The guard's memory: the last position it let through and when it was due.
#[derive(Clone, Debug)]
pub(crate) struct Guard {
    rate: Vec<f64>,
    last: Vec<f64>,
    last_t: f64,
    mode: Mode,
}

impl Guard {
    /// A guard for joints with `limits`, whose last published position is `seed` (the stand) due
    /// at `t`.
    pub(crate) fn new(limits: &[JointLimits], seed: &[f64], t: f64) -> Guard {
        Guard {
            rate: limits.iter().map(|l| l.velocity).collect(),
            last: seed.to_vec(),
            last_t: t,
            mode: Mode::Pass,
        }
    }

    /// What it is doing.
    pub(crate) fn mode(&self) -> Mode {
        self.mode
    }

    /// The time the rate rule allows between the last position let through and a first point
    /// due at `t0`, with points `period` apart, s.
    pub(crate) fn first_step_s(&self, t0: f64, period: f64) -> f64 {
        (t0 - self.last_t).max(period)
    }

    /// The last position let through.
    pub(crate) fn last(&self) -> &[f64] {
        &self.last
    }

    /// Check the message whose first point is due at `t0`, points `period` s apart. `None` when
    /// it may go out (and it becomes the reference for the next one); otherwise what is wrong,
    /// naming the joint, the change and the bound.
    pub(crate) fn check(
        &mut self,
        points: &[JointTrajectoryPoint],
        t0: f64,
        period: f64,
        names: &[String],
    ) -> Option<String> {
        let first_dt = self.first_step_s(t0, period);
        let mut prev: &[f64] = &self.last;
        for (k, p) in points.iter().enumerate() {
            let dt = if k == 0 { first_dt } else { period };
            for (j, (&a, &b)) in prev.iter().zip(&p.positions).enumerate() {
                let bound = self.rate[j] * dt;
                let change = (b - a).abs();
                // NaN is never within.
                let within = change <= bound * (1.0 + REL_SLACK) + ABS_SLACK_RAD;
                if !within {
                    let name = names.get(j).map_or("?", String::as_str);
                    return Some(format!(
                        "joint '{name}' would move {change:.6} rad in {:.2} ms at point {k} \
                         (its velocity limit allows {bound:.6} rad)",
                        dt * 1e3
                    ));
                }
            }
            prev = &p.positions;
        }
        if let Some(p) = points.first() {
            self.last.copy_from_slice(&p.positions);
            self.last_t = t0;
        }
        None
    }

    /// Trip at time `t`: from now the stream holds the last good position.
    pub(crate) fn trip(&mut self, t: f64) {
        self.mode = Mode::Hold { since: t };
    }

    /// Start the return to the walker's setpoints when the hold has lasted [`HOLD_S`] and the
    /// walker stands (`standing`).
    pub(crate) fn may_return(&mut self, t: f64, standing: bool) {
        if let Mode::Hold { since } = self.mode
            && standing
            && t - since >= HOLD_S
        {
            self.mode = Mode::Return;
        }
    }

    /// Move back to the walker's setpoints from where the stream is, as after a hold (the
    /// robot stood up again after a fall).
    pub(crate) fn start_return(&mut self) {
        self.mode = Mode::Return;
    }

    /// Fill `points` with the held position, still, due from `t0`.
    pub(crate) fn fill_hold(&mut self, points: &mut [JointTrajectoryPoint], t0: f64) {
        for p in points.iter_mut() {
            p.positions.copy_from_slice(&self.last);
            p.velocities.fill(0.0);
            p.accelerations.fill(0.0);
        }
        self.last_t = t0;
    }

    /// One message of the return: each point moves from the one before towards `target(k)` (the
    /// walker's setpoint for point `k`, written into the point's positions by the caller) along
    /// the straight line in joint space, as far as the joint that has the furthest to go (for
    /// its limit) may move in `period` at [`RETURN_SHARE`] of its velocity limit: all joints move
    /// together and arrive together. A joint moving alone at its own rate would bend the pose
    /// on the way (a knee still straightening after the hip and ankle have arrived pitches the
    /// torso); on the straight line every relation linear in the angles holds throughout when it
    /// holds at both ends, as a sole parallel to the pelvis does (the sum of a leg's parallel
    /// pitch joints, and of its roll joints). When the first point has reached its target the
    /// guard lets the walker's setpoints through again (true).
    pub(crate) fn fill_return(
        &mut self,
        points: &mut [JointTrajectoryPoint],
        t0: f64,
        period: f64,
    ) -> bool {
        let first_dt = self.first_step_s(t0, period);
        let mut prev = self.last.clone();
        let mut arrived = true;
        for (k, p) in points.iter_mut().enumerate() {
            let dt = if k == 0 { first_dt } else { period };
            // The share of the way left that this point covers: 1, or what the tightest joint
            // allows.
            let mut share: f64 = 1.0;
            for (j, from) in prev.iter().enumerate() {
                let gap = (p.positions[j] - from).abs();
                let step = RETURN_SHARE * self.rate[j] * dt;
                if gap > step {
                    share = share.min(step / gap);
                }
            }
            if k == 0 && share < 1.0 {
                arrived = false;
            }
            for (j, from) in prev.iter_mut().enumerate() {
                let d = (p.positions[j] - *from) * share;
                *from += d;
                p.positions[j] = *from;
                p.velocities[j] = d / dt;
                p.accelerations[j] = 0.0;
            }
            if k == 0 {
                self.last.copy_from_slice(&p.positions);
            }
        }
        self.last_t = t0;
        if arrived {
            self.mode = Mode::Pass;
        }
        arrived
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> Vec<JointLimits> {
        vec![
            JointLimits {
                lower: -1.0,
                upper: 1.0,
                velocity: 2.0,
                effort: 1.0,
            },
            JointLimits {
                lower: f64::NEG_INFINITY,
                upper: f64::INFINITY,
                velocity: 1.0,
                effort: 1.0,
            },
        ]
    }

    fn points(qs: &[[f64; 2]]) -> Vec<JointTrajectoryPoint> {
        qs.iter()
            .map(|q| JointTrajectoryPoint {
                positions: q.to_vec(),
                velocities: vec![0.0; 2],
                accelerations: vec![0.0; 2],
                ..Default::default()
            })
            .collect()
    }

    fn names() -> Vec<String> {
        vec!["a".into(), "wheel".into()]
    }

    #[test]
    fn changes_within_the_velocity_limits_pass() {
        let mut g = Guard::new(&limits(), &[0.0, 0.0], 0.0);
        // 10 ms apart: joint a may move 0.02 rad, the wheel 0.01 rad.
        let p = points(&[[0.02, -0.01], [0.04, -0.02]]);
        assert_eq!(g.check(&p, 0.01, 0.01, &names()), None);
        assert_eq!(g.last(), &[0.02, -0.01]);
    }

    #[test]
    fn a_jump_is_named_with_its_joint_and_bound() {
        let mut g = Guard::new(&limits(), &[0.0, 0.0], 0.0);
        let why = g
            .check(&points(&[[0.021, 0.0]]), 0.01, 0.01, &names())
            .expect("0.021 rad in 10 ms exceeds 2 rad/s");
        assert!(
            why.contains("joint 'a'") && why.contains("0.020000"),
            "{why}"
        );
        // Nothing was let through: the reference stays.
        assert_eq!(g.last(), &[0.0, 0.0]);
        // The continuous joint is held to its rate too, and so is a later point of the message.
        let why = g
            .check(&points(&[[0.0, 0.01], [0.0, 0.03]]), 0.01, 0.01, &names())
            .expect("the wheel's second point jumps");
        assert!(why.contains("'wheel'") && why.contains("point 1"), "{why}");
        // NaN is never a permitted change.
        assert!(
            g.check(&points(&[[f64::NAN, 0.0]]), 0.01, 0.01, &names())
                .is_some()
        );
    }

    #[test]
    fn after_missed_ticks_the_allowed_change_grows_with_the_time() {
        let mut g = Guard::new(&limits(), &[0.0, 0.0], 0.0);
        assert_eq!(g.check(&points(&[[0.05, 0.0]]), 0.03, 0.01, &names()), None);
    }

    #[test]
    fn a_trip_holds_then_returns_slowly_to_the_target() {
        let mut g = Guard::new(&limits(), &[0.3, 0.0], 0.0);
        g.trip(0.0);
        let mut p = points(&[[0.9, 0.9], [0.9, 0.9]]);
        g.fill_hold(&mut p, 0.01);
        assert_eq!(p[1].positions, vec![0.3, 0.0]);
        g.may_return(0.2, true);
        assert_eq!(g.mode(), Mode::Hold { since: 0.0 }, "too early");
        g.may_return(1.0, false);
        assert!(matches!(g.mode(), Mode::Hold { .. }), "not standing yet");
        g.fill_hold(&mut p, 1.0);
        g.may_return(1.0, true);
        assert_eq!(g.mode(), Mode::Return);
        let mut t = 1.0;
        let mut ticks = 0;
        loop {
            t += 0.01;
            ticks += 1;
            let before = g.last().to_vec();
            let mut p = points(&[[0.0, 0.1], [0.0, 0.1]]);
            let done = g.fill_return(&mut p, t, 0.01);
            // Each step at most a quarter of the limit's: 0.005 rad (a) and 0.0025 rad (wheel).
            assert!((p[0].positions[0] - before[0]).abs() <= 0.005 + 1e-12);
            assert!((p[0].positions[1] - before[1]).abs() <= 0.0025 + 1e-12);
            assert!((p[1].positions[0] - p[0].positions[0]).abs() <= 0.005 + 1e-12);
            // On the straight line from (0.3, 0) to (0, 0.1): the wheel is at a third of a's way.
            for q in [&p[0].positions, &p[1].positions] {
                assert!(
                    (q[1] - (0.3 - q[0]) / 3.0).abs() < 1e-12,
                    "{q:?} off the line"
                );
            }
            if done {
                break;
            }
            assert!(ticks < 1000, "never arrived");
        }
        assert_eq!(g.mode(), Mode::Pass);
        assert!((g.last()[0]).abs() < 1e-12 && (g.last()[1] - 0.1).abs() < 1e-12);
        // 0.3 rad at 0.005 rad a tick: 60 ticks (61 if rounding leaves a sliver); the wheel's
        // 0.1 rad, which alone would take 40 at 0.0025, goes at a's pace and arrives with it.
        assert!((60..=61).contains(&ticks), "{ticks} ticks");
    }
}
