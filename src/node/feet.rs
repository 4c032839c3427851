//! The feet's contact wrenches (`node.left_foot_wrench_topic`, `node.right_foot_wrench_topic`:
//! geometry_msgs/WrenchStamped in each sole's frame, the floor's force on the foot and its moment
//! about the sole frame's origin). Each topic's feed puts the latest reading, as a normal force
//! and a centre of pressure, in a slot the servo loop only tries to lock ([`FootSlot`]); each tick
//! the loop takes the stance foot's centre of pressure from them ([`FeetWatch`]) for the
//! stabiliser's ankle compliance ([`crate::gait::stabilise`]).

use super::feed::{Feed, Latest};
use super::servo::ServoStats;
use crate::model::Side;
use crate::msgs::WrenchStamped;
use ros2_client::Subscription;
use std::sync::Arc;
use std::sync::atomic::Ordering;

/// One foot's reading.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct FootReading {
    /// The floor's normal force on the foot, N (along the sole's z).
    pub(crate) fz: f64,
    /// The centre of pressure in the sole's frame, m: (-My / Fz, Mx / Fz).
    pub(crate) cop: [f64; 2],
}

impl FootReading {
    /// From a wrench in the sole's frame (moment about its origin); `None` when the foot
    /// carries no weight (Fz not positive) or a value is not finite.
    pub(crate) fn of(m: &WrenchStamped) -> Option<FootReading> {
        let (f, t) = (m.wrench.force, m.wrench.torque);
        let r = FootReading {
            fz: f.z,
            cop: [-t.y / f.z, t.x / f.z],
        };
        (f.z > 0.0 && r.cop.iter().all(|c| c.is_finite())).then_some(r)
    }
}

/// The latest reading of one foot and its number (`None` inside: the foot is unloaded or the
/// reading unusable).
pub(crate) type FootSlot = Latest<Option<FootReading>>;

/// Read one foot's topic into `slot` on a thread of its own, counting in `stats`.
pub(crate) fn feed(
    side: Side,
    sub: Subscription<WrenchStamped>,
    slot: Arc<FootSlot>,
    stats: Arc<ServoStats>,
) -> std::io::Result<Feed> {
    let bad = Arc::clone(&stats);
    let name = match side {
        Side::Left => "re_gait left foot",
        Side::Right => "re_gait right foot",
    };
    Feed::spawn(
        name,
        sub,
        move |m: WrenchStamped| {
            slot.put(FootReading::of(&m));
            stats.foot_wrenches.fetch_add(1, Ordering::Relaxed);
            true
        },
        move || {
            bad.bad_foot_wrenches.fetch_add(1, Ordering::Relaxed);
        },
    )
}

/// The servo loop's view of both feet.
pub(crate) struct FeetWatch {
    /// Left, right (`None`: no topic).
    slots: [Option<Arc<FootSlot>>; 2],
    /// Per foot: the number of the last reading taken, the loop time it was taken (s), and it.
    seen: [(u64, Option<f64>, Option<FootReading>); 2],
    /// A reading older than this is not used, s.
    timeout_s: f64,
    /// A foot carrying less is not used, N.
    min_force_n: f64,
}

impl FeetWatch {
    /// A watch of `slots` (left, right); readings older than `timeout_s` or under `min_force_n`
    /// are not used.
    pub(crate) fn new(
        slots: [Option<Arc<FootSlot>>; 2],
        timeout_s: f64,
        min_force_n: f64,
    ) -> FeetWatch {
        FeetWatch {
            slots,
            seen: [(0, None, None); 2],
            timeout_s,
            min_force_n,
        }
    }

    /// Take the new readings at loop time `t` (s).
    pub(crate) fn observe(&mut self, t: f64) {
        for (slot, seen) in self.slots.iter().zip(self.seen.iter_mut()) {
            if let Some((n, r)) = slot.as_ref().and_then(|s| s.try_get())
                && n != seen.0
            {
                *seen = (n, Some(t), r);
            }
        }
    }

    /// The normal force on the foot of `side` at loop time `t`, N (0 when its last reading
    /// found it unloaded), when its last reading is recent; `None` without one.
    pub(crate) fn load(&self, side: Side, t: f64) -> Option<f64> {
        self.recent(side, t).map(|r| r.map_or(0.0, |r| r.fz))
    }

    /// The centre of pressure of the foot of `side` at loop time `t`, when its last reading
    /// is recent and the foot carries at least the minimum force.
    pub(crate) fn cop(&self, side: Side, t: f64) -> Option<[f64; 2]> {
        let r = self.recent(side, t)??;
        (r.fz >= self.min_force_n).then_some(r.cop)
    }

    /// The last reading of the foot of `side` (`None` inside: unloaded), when it was taken
    /// within the timeout of loop time `t`.
    fn recent(&self, side: Side, t: f64) -> Option<Option<FootReading>> {
        let (_, at, r) = self.seen[side as usize];
        (t - at? <= self.timeout_s).then_some(r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::{Header, Vector3, Wrench};

    fn wrench(f: [f64; 3], t: [f64; 3]) -> WrenchStamped {
        let v = |a: [f64; 3]| Vector3 {
            x: a[0],
            y: a[1],
            z: a[2],
        };
        WrenchStamped {
            header: Header::default(),
            wrench: Wrench {
                force: v(f),
                torque: v(t),
            },
        }
    }

    /// 40 N pressing at (0.02, -0.01) on the sole: its moment about the origin is
    /// r x F = (y Fz, -x Fz, 0) = (-0.4, -0.8, 0) N m, and back.
    #[test]
    fn the_centre_of_pressure_of_a_wrench_is_where_its_moment_vanishes() {
        let r = FootReading::of(&wrench([0.0, 0.0, 40.0], [-0.4, -0.8, 0.0])).expect("loaded");
        assert!((r.cop[0] - 0.02).abs() < 1e-12 && (r.cop[1] + 0.01).abs() < 1e-12);
        assert_eq!(r.fz, 40.0);
        assert_eq!(FootReading::of(&wrench([0.0; 3], [0.0; 3])), None);
        assert_eq!(
            FootReading::of(&wrench([0.0, 0.0, 10.0], [f64::NAN, 0.0, 0.0])),
            None
        );
    }

    #[test]
    fn a_stale_light_or_missing_reading_is_not_used() {
        let left = Arc::new(FootSlot::default());
        let mut w = FeetWatch::new([Some(Arc::clone(&left)), None], 0.1, 5.0);
        w.observe(0.0);
        assert_eq!(w.cop(Side::Left, 0.0), None, "no reading yet");
        left.put(FootReading::of(&wrench(
            [0.0, 0.0, 40.0],
            [-0.4, -0.8, 0.0],
        )));
        w.observe(1.0);
        assert!(w.cop(Side::Left, 1.05).is_some());
        assert_eq!(w.cop(Side::Left, 1.2), None, "older than the timeout");
        assert_eq!(w.cop(Side::Right, 1.05), None, "no topic");
        assert_eq!(w.load(Side::Left, 1.05), Some(40.0));
        assert_eq!(w.load(Side::Left, 1.2), None, "older than the timeout");
        assert_eq!(w.load(Side::Right, 1.05), None, "no topic");
        left.put(FootReading::of(&wrench([0.0, 0.0, 2.0], [0.0; 3])));
        w.observe(2.0);
        assert_eq!(w.cop(Side::Left, 2.0), None, "under the minimum force");
        assert_eq!(w.load(Side::Left, 2.0), Some(2.0));
        left.put(FootReading::of(&wrench([0.0; 3], [0.0; 3])));
        w.observe(3.0);
        assert_eq!(
            w.load(Side::Left, 3.0),
            Some(0.0),
            "a fresh reading of no load"
        );
    }
}
